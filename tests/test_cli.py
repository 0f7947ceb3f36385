"""The command line: ``workbench fly`` synthesizes a flight, ``workbench simulate`` flies a bird's default beats, ``workbench figures`` renders the paper's figures."""

from __future__ import annotations

import json
import re
import types
import warnings

import pytest

from workbench import cli
from workbench.errors import WorkbenchError


@pytest.mark.parametrize("bird", ["raven"])
def test_figures_command_writes_every_figure_and_a_summary(tmp_path, bird, capsys):
    assert cli.main(["figures", "--bird", bird, "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["format_version"] == 1 and summary["bird"] == bird
    assert len(summary["wingbeat"]) == 27
    for name in summary["figures"]:
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 20_000, f"{name} looks empty"
    assert {"fig5a-composite-functions.png", "fig5b-phase-transform.png", "fig6-blending.png", "fig8-lift-and-drag.png"} <= set(summary["figures"])
    assert str(tmp_path / "summary.json") in capsys.readouterr().out


def test_figures_command_reports_a_bad_bird_without_a_traceback(tmp_path, capsys):
    broken = tmp_path / "broken.toml"
    broken.write_text("name = 'x'\n")
    assert cli.main(["figures", "--bird", str(broken), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "broken.toml" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# --- workbench simulate -----------------------------------------------------------------------


def _npz(path):
    import numpy as np

    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def test_simulate_flies_a_beat_and_writes_trajectory_plots_animation_and_summary(tmp_path, capsys):
    import math

    import imageio_ffmpeg
    import numpy as np
    from PIL import Image

    from workbench.birds import load_bird
    from workbench.simulate import build

    assert cli.main(["simulate", "--bird", "eagle", "--beats", "1", "--mode", "interpreted", "--slowdown", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "simulating 1 default wingbeat" in out and "rendering the animation" in out  # progress
    summary = json.loads((tmp_path / "summary.json").read_text())
    bird = load_bird("eagle")
    beat = bird.default_wingbeat()
    assert summary["format_version"] == cli.FLIGHT_FORMAT_VERSION and summary["bird"] == "eagle" and summary["beats"] == 1
    assert summary["mode"] == "interpreted" and summary["dt_s"] == bird.time_step and summary["diverged"] is None
    assert summary["steps"] == round(beat.duration / bird.time_step)
    assert set(summary["wall_time_s"]) == {"build", "simulate", "plots", "render"}
    for name in summary["files"]:
        assert (tmp_path / name).stat().st_size > 1000, name
        assert str(tmp_path / name) in out
    # The numbers agree with the trajectory written beside them.
    data = _npz(tmp_path / "trajectory.npz")
    p = data["states"][:, :3]
    assert data["states"].shape == (summary["steps"] + 1, len(data["names"]))
    assert summary["altitude_change_m"] == pytest.approx(p[-1, 2] - p[0, 2])
    assert summary["distance_flown_m"] == pytest.approx(np.linalg.norm(p[-1, :2] - p[0, :2]))
    weight = build(bird, mode="numpy").skeleton.total_mass * 9.81
    np.testing.assert_allclose(summary["mean_aero_force_over_weight"], data["aero_force"].mean(axis=0) / weight, rtol=1e-3)
    assert summary["initial_speed_m_s"] == pytest.approx(bird.reference.cruise_speed)
    # Plots and still are real pictures; the MP4 plays the beat in real time at 30 fps.
    for name in ("trunk-path.png", "wingtip-paths.png", "trunk-motion.png", "joint-tracking.png", "bird.png"):
        assert Image.open(tmp_path / name).size[0] >= 400, name
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "flight.mp4"))
    every = round(1 / (30 * bird.time_step))
    assert frames == math.ceil((summary["steps"] + 1) / every)
    assert Image.open(tmp_path / "flight.gif").n_frames >= 2


def test_simulate_reports_a_divergence_and_writes_what_it_has(tmp_path, capsys):
    # The paper's explicit PD needs the eagle's 1 ms step: 8 ms blows up within a few steps.
    code = cli.main(["simulate", "--bird", "eagle", "--beats", "1", "--mode", "interpreted", "--plain-pd", "--dt", "0.008", "--slowdown", "1", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 3
    summary = json.loads((tmp_path / "summary.json").read_text())
    diverged = summary["diverged"]
    assert diverged["dof"] in captured.out and f"t = {diverged['time_s']:.6g} s" in captured.out and "DIVERGED" in captured.out
    assert "diverged" in captured.err and "Traceback" not in captured.err
    data = _npz(tmp_path / "trajectory.npz")
    assert len(data["times"]) == diverged["step"] == summary["steps"] + 1  # every state before the bad one
    assert data["times"][-1] < diverged["time_s"]
    assert summary["mean_aero_force_over_weight"] is None  # not kept by a diverged rollout
    for name in ("bird.png", "flight.mp4", "flight.gif", "trunk-path.png"):
        assert (tmp_path / name).stat().st_size > 1000, name


@pytest.mark.parametrize("argv, named", [(["--beats", "0"], "--beats"), (["--slowdown", "0"], "--slowdown"), (["--dt", "-1"], "dt")])
def test_simulate_rejects_bad_options_in_one_line(tmp_path, capsys, argv, named):
    assert cli.main(["simulate", "--mode", "numpy", "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_simulate_reports_a_bad_bird_without_a_traceback(tmp_path, capsys):
    broken = tmp_path / "broken.toml"
    broken.write_text("name = 'x'\n")
    assert cli.main(["simulate", "--bird", str(broken), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "broken.toml" in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


# --- workbench fly -----------------------------------------------------------------------


def test_fly_synthesizes_writes_results_plots_animation_and_resumes(tmp_path, capsys):
    from PIL import Image

    from workbench import synthesis

    argv = ["fly", "eagle", "--path", "eagle-cruise", "--iterations", "3", "--max-beats", "2", "--seed", "2", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert "synthesizing eagle-cruise" in captured.out and "stopped after --max-beats (0 of 2 wingbeats farther than" in captured.out
    assert "beat 1:" in captured.err  # the per-beat line under the progress bars
    # A short run reports its wall time in seconds, not "0.0 min".
    assert re.search(r"s of flight in \d+\.\d s \(paper", captured.out), captured.out
    assert "TqdmWarning" not in captured.err and "warning" not in captured.err
    arrays, summary = synthesis.load_result(tmp_path)
    assert summary["beats"] == 2 and summary["settings"]["seed"] == 2 and summary["status"] == "max_beats"
    for name in ("flight-summary.png", "annealing-first-beat.png"):
        assert Image.open(tmp_path / name).size[0] >= 600, name
    assert (tmp_path / "flight.mp4").stat().st_size > 10_000 and Image.open(tmp_path / "flight.gif").n_frames >= 2
    assert arrays["feather_lift"].shape[0] >= 2
    # A finished run resumed from its checkpoint ends with the same flight, and says that there was nothing to do.
    assert cli.main(argv + ["--resume", "--no-animation"]) == 0
    out = capsys.readouterr().out
    assert "already holds the whole run (max_beats, 2 wingbeats): nothing left to anneal" in out and "resuming eagle-cruise" in out
    again, _ = synthesis.load_result(tmp_path)
    assert again["states"].tobytes() == arrays["states"].tobytes()
    # Another seed on the same folder: the checkpoint is refused, in one line.
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--iterations", "3", "--max-beats", "2", "--seed", "3", "--out", str(tmp_path), "--resume"]) == 2
    assert "differs in settings" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, named",
    [
        (["fly", "eagle", "--path", "no-such-path"], "no-such-path"),
        (["fly", "no-such-bird", "--path", "eagle-cruise"], "no-such-bird"),
        (["fly", "eagle", "--path", "eagle-cruise", "--iterations", "0"], "--iterations"),
        (["fly", "eagle", "--path", "eagle-cruise", "--max-beats", "0"], "--max-beats"),
        (["fly", "eagle", "--path", "eagle-cruise", "--workers", "0"], "--workers"),
        (["fly", "eagle", "--path", "eagle-cruise", "--resume"], "--resume"),  # no checkpoint to continue
        (["fly", "eagle", "--bird", "raven", "--path", "eagle-cruise"], "--bird"),
        (["simulate", "eagle", "--bird", "raven"], "--bird"),
        (["figures", "raven", "--bird", "eagle"], "--bird"),
        (["simulate", "--dt", "0"], "--dt"),
        (["fly", "eagle", "--path", "eagle-cruise", "--optimizer", "newton"], "--optimizer"),
        (["fly", "eagle", "--path", "eagle-cruise", "--optimizer-option", "max_iterations"], "--optimizer-option"),
        (["compare", "eagle", "--path", "eagle-cruise", "--optimizers", "anneal,newton"], "--optimizers"),
        (["compare", "eagle", "--path", "eagle-cruise", "--beats", "0"], "--beats"),
    ],
)
def test_bad_input_is_rejected_in_one_line_before_the_simulator_is_built(tmp_path, capsys, monkeypatch, argv, named):
    monkeypatch.setattr("workbench.simulate.build", _no_build)
    assert cli.main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err and "built" not in err and err.count("\n") == 1


def _no_build(*args, **options):
    raise AssertionError("built the simulator")


class _Stop(WorkbenchError):
    """Raised by a stand-in for ``simulate.build``: the checks before it have passed."""


def _stop_at_build(*args, **options):
    raise _Stop("stopped at the build")


def test_fly_warns_when_the_scenario_is_made_for_another_bird(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("workbench.simulate.build", _stop_at_build)
    assert cli.main(["fly", "sparrow", "--path", "eagle-cruise", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "warning: the scenario eagle-cruise is made for the bird 'eagle', not 'sparrow'" in err and "sparrow-cruise" in err
    assert "stopped at the build" in err  # the warning comes before any work
    assert cli.main(["fly", "--bird", "sparrow", "--path", "sparrow-cruise", "--out", str(tmp_path)]) == 2
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, bird",
    [
        (["fly", "--path", "raven-cruise"], "raven"),  # the scenario's bird
        (["fly", "raven", "--path", "raven-cruise"], "raven"),
        (["fly", "--bird", "raven", "--path", "raven-cruise"], "raven"),
        (["fly", "raven", "--bird", "raven", "--path", "raven-cruise"], "raven"),  # both, the same
        (["simulate"], "eagle"),
        (["simulate", "raven"], "raven"),
        (["simulate", "--bird", "raven"], "raven"),
    ],
)
def test_every_command_takes_the_bird_as_bird_or_as_option(tmp_path, capsys, monkeypatch, argv, bird):
    monkeypatch.setattr("workbench.simulate.build", _stop_at_build)
    assert cli.main(argv + ["--out", str(tmp_path)]) == 2
    out = capsys.readouterr().out
    assert f"building the {bird} simulator" in out


def test_figures_takes_the_bird_positionally(tmp_path):
    assert cli.main(["figures", "raven", "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "summary.json").read_text())["bird"] == "raven"


@pytest.mark.parametrize("marker", cli.RUN_FILES)
@pytest.mark.parametrize("command", [["fly", "eagle", "--path", "eagle-cruise"], ["simulate", "eagle"]])
def test_a_previous_run_is_not_overwritten_without_resume_or_force(tmp_path, capsys, monkeypatch, command, marker):
    monkeypatch.setattr("workbench.simulate.build", _no_build)
    (tmp_path / marker).write_text("a previous run")
    assert cli.main(command + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and marker in err and "--force" in err and err.count("\n") == 1
    assert ("--resume" in err) == (command[0] == "fly")
    assert (tmp_path / marker).read_text() == "a previous run"


def test_force_starts_afresh_over_a_previous_run(tmp_path, capsys):
    from workbench import synthesis

    base = ["fly", "eagle", "--path", "eagle-cruise", "--iterations", "3", "--max-beats", "1", "--no-animation", "--out", str(tmp_path)]
    assert cli.main(base) == 0
    assert cli.main(base + ["--seed", "1"]) == 2  # refused
    assert json.loads((tmp_path / "summary.json").read_text())["settings"]["seed"] == 0
    assert cli.main(base + ["--seed", "1", "--force"]) == 0
    _, summary = synthesis.load_result(tmp_path)
    assert summary["settings"]["seed"] == 1
    with pytest.raises(SystemExit):  # the two contradict: argparse says so
        cli.main(base + ["--resume", "--force"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_the_help_reads_as_plain_text(capsys):
    for argv in (["--help"], ["fly", "--help"], ["simulate", "--help"], ["figures", "--help"]):
        with pytest.raises(SystemExit):
            cli.main(argv)
        text = capsys.readouterr().out
        assert "usage: workbench" in text
        assert not re.search(r"``|:(mod|func|class|meth):|§", text), (argv, re.findall(r".*(?:``|:mod:|§).*", text))


# --- progress and messages ---------------------------------------------------------------


def _record(index, s, wall_time=1.0):
    return types.SimpleNamespace(index=index, duration=0.35, value_start=10.0, value=5.0, deviation=0.1, speed_error=0.2, s=s, wall_time=wall_time)


def test_the_progress_bar_stops_at_the_path_end_without_a_warning(capsys):
    from workbench.path import load_scenario

    path = load_scenario("eagle-cruise").path
    progress = cli._Progress(3, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm's TqdmWarning when n > total
        progress("beat_start", index=0, time=0.0, s=path.length - 1.0, length=path.length)
        progress("beat_end", record=_record(0, s=path.length + 0.7))  # the last beat ends past the end
        assert progress.path_bar.n == progress.path_bar.total == round(path.length, 1)
        progress.close()
    err = capsys.readouterr().err
    assert "beat 0:" in err and f"{round(path.length, 1)}/{round(path.length, 1)}" in err
    assert f"{round(path.length + 0.7, 1)}/" not in err and "<-" not in err


def test_the_eta_waits_for_a_beat_and_counts_flight_time_not_metres(capsys):
    from workbench.path import load_scenario

    path = load_scenario("eagle-full").path  # a takeoff from 2.5 m/s, then cruise at 11.9 m/s
    now = [0.0]
    progress = cli._Progress(3, path, clock=lambda: now[0])
    progress("beat_start", index=0, time=0.0, s=0.0, length=path.length)
    assert "ETA" not in progress.path_bar.postfix  # nothing to estimate from yet
    now[0] = 60.0
    s1 = 1.0  # a slow first metre: tqdm's metres per second would predict 60 min for the 61 m
    progress("beat_end", record=_record(0, s=s1, wall_time=60.0))
    flown, ahead = cli._time_to_fly(path, 0.0, s1), cli._time_to_fly(path, s1, path.length)
    assert ahead + flown == pytest.approx(load_scenario("eagle-full").flight_time, rel=1e-3)
    expected = 60.0 * ahead / flown
    assert expected < 0.5 * 60 * path.length  # well under the metres-based estimate
    assert progress.path_bar.postfix.endswith(f"ETA {progress._tqdm.format_interval(expected)}")
    progress.close()


def test_short_times_read_in_seconds():
    assert cli._duration(0.42) == "0.4 s" and cli._duration(42.0) == "42.0 s" and cli._duration(59.9) == "59.9 s"
    assert cli._duration(60.0) == "1.0 min" and cli._duration(546.0) == "9.1 min"


def test_gcc_is_named_only_when_the_step_was_compiled_now():
    def sim(mode, hit, seconds):
        return types.SimpleNamespace(mode=mode, stepper=types.SimpleNamespace(mode=mode, cache_hit=hit, compile_seconds=seconds))

    assert "gcc" not in cli._build_note(sim("compiled", True, None), 0.8) and "from the cache" in cli._build_note(sim("compiled", True, None), 0.8)
    assert "6.5 s of it in gcc" in cli._build_note(sim("compiled", False, 6.5), 7.2)
    assert "gcc" not in cli._build_note(sim("interpreted", False, None), 1.0)
    assert "gcc" not in cli._build_note(types.SimpleNamespace(mode="numpy", stepper=None), 0.1)


# --- workbench compare ------------------------------------------------------------------------


def test_compare_flies_each_optimizer_and_writes_the_table_and_the_figure(tmp_path, capsys):
    assert cli.main(["compare", "eagle", "--path", "eagle-cruise", "--beats", "2", "--iterations", "4", "--optimizers", "anneal", "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "comparison.json").read_text())
    assert table["bird"] == "eagle" and table["scenario"] == "eagle-cruise" and table["beats"] == 2
    row = table["optimizers"]["anneal"]
    assert len(row["E"]) == 2 and all(e <= s for e, s in zip(row["E"], row["E_start"]))
    assert row["gradient_evaluations"] == 0 and row["evaluations"] >= 8 and row["wall_time_s"] > 0 and row["deviation_m"] >= 0
    assert (tmp_path / "comparison.png").read_bytes().startswith(b"\x89PNG")
    captured = capsys.readouterr()
    assert "anneal: E per beat" in captured.out and "anneal beat 1: E" in captured.err


# --- workbench new-bird, new-path (issue 12) ------------------------------------------------------


def test_new_bird_writes_a_bird_file_that_loads_and_new_path_its_scenarios(tmp_path, capsys):
    from workbench.birds import load_bird
    from workbench.model import bird_model
    from workbench.path import load_scenario

    out = tmp_path / "jackdaw.toml"
    argv = ["new-bird", "jackdaw", "--mass", "0.215", "--span", "0.67", "--wing-area", "0.0652", "--source", "afpt example, Klein Heerenbrink et al. 2015", "--out", str(out)]
    assert cli.main(argv) == 0
    assert str(out) in capsys.readouterr().out
    bird = bird_model(out).bird
    assert bird.name == "jackdaw" and bird.mass == 0.215 and bird.reference.optimization_time_min is None
    assert bird.sources["reference.span_m"] == "afpt example, Klein Heerenbrink et al. 2015"
    assert "workbench new-bird jackdaw --mass 0.215" in out.read_text(encoding="utf-8")
    # A second run refuses to overwrite it.
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "--force" in err and err.count("\n") == 1
    path = tmp_path / "jackdaw-cruise.toml"
    assert cli.main(["new-path", str(out), "--kind", "cruise", "--out", str(path)]) == 0
    scenario = load_scenario(path)
    assert scenario.name == "jackdaw-cruise" and scenario.bird == str(out)
    assert scenario.start_speed == load_bird(out).reference.cruise_speed


@pytest.mark.parametrize(
    "argv, named",
    [
        (["new-bird", "x", "--mass", "37", "--span", "2", "--wing-area", "0.6"], "--mass"),
        (["new-bird", "x", "--mass", "3.7", "--span", "2", "--wing-area", "0.01"], "--wing-area"),
        (["new-bird", "x", "--mass", "3.7", "--span", "2", "--wing-area", "0.6", "--cruise-speed", "-3"], "--cruise-speed"),
        (["new-bird", "a/b", "--mass", "3.7", "--span", "2", "--wing-area", "0.6"], "NAME"),
        (["new-path", "eagle", "--kind", "loop"], "--kind"),
        (["new-path", "--kind", "cruise"], "BIRD"),
        (["new-path", "eagel", "--kind", "cruise"], "eagle"),
    ],
)
def test_new_bird_and_new_path_reject_bad_input_in_one_line(tmp_path, capsys, argv, named):
    out = tmp_path / "out.toml"
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("weight", ["w_v", "w_v=", "w_q=1", "w_v=-2", "w_v=fast"])
def test_fly_refuses_a_bad_weight_before_any_work(weight, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("workbench.simulate.build", _stop_at_build)
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--weight", weight, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--weight" in err and "stopped at the build" not in err


def test_fly_takes_a_weight(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("workbench.simulate.build", _stop_at_build)
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--weight", "w_v=100", "--weight", "w_p=500", "--out", str(tmp_path)]) == 2
    assert "stopped at the build" in capsys.readouterr().err  # the weights passed every check


def test_fly_takes_a_power_weight(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("workbench.simulate.build", _stop_at_build)
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--power-weight", "10", "--out", str(tmp_path / "a")]) == 2
    assert "stopped at the build" in capsys.readouterr().err
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--power-weight", "-1", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "--power-weight" in err and "stopped at the build" not in err


def test_fly_flare_reaches_the_synthesis_settings(tmp_path, capsys, monkeypatch):
    seen = []
    monkeypatch.setattr(cli, "_synthesize_and_write", lambda bird, scenario, out_dir, settings, *rest: seen.append(settings) or [])
    assert cli.main(["fly", "eagle", "--path", "eagle-landing", "--flare", "--no-animation", "--out", str(tmp_path / "a")]) == 0
    assert cli.main(["fly", "eagle", "--path", "eagle-landing", "--no-animation", "--out", str(tmp_path / "b")]) == 0
    assert [s.flare for s in seen] == [True, False]


@pytest.mark.parametrize(
    "option, value, field, default, bad",
    [("--braking-speed-weight", "10", "braking_speed_weight", 1.0, "0"), ("--braking-lookahead", "1", "braking_lookahead", 0.0, "4")],
)
def test_fly_braking_options_reach_the_synthesis_settings(tmp_path, capsys, monkeypatch, option, value, field, default, bad):
    seen = []
    monkeypatch.setattr(cli, "_synthesize_and_write", lambda bird, scenario, out_dir, settings, *rest: seen.append(settings) or [])
    assert cli.main(["fly", "eagle", "--path", "eagle-landing", option, value, "--no-animation", "--out", str(tmp_path / "a")]) == 0
    assert cli.main(["fly", "eagle", "--path", "eagle-landing", "--no-animation", "--out", str(tmp_path / "b")]) == 0
    assert [getattr(s, field) for s in seen] == [float(value), default]
    assert cli.main(["fly", "eagle", "--path", "eagle-landing", option, bad, "--no-animation", "--out", str(tmp_path / "c")]) == 2
    assert option in capsys.readouterr().err and len(seen) == 2


def test_fly_time_step_multiple_builds_the_simulator_at_it(tmp_path, capsys, monkeypatch):
    """--time-step-multiple M builds the simulator at M times the bird file's step; a multiple out of range is refused before any work."""
    built = []

    def record(bird, **options):
        built.append(options.get("dt"))
        return _stop_at_build(bird, **options)

    monkeypatch.setattr("workbench.simulate.build", record)
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--time-step-multiple", "2", "--out", str(tmp_path / "a")]) == 2
    assert "stopped at the build" in capsys.readouterr().err and built == [pytest.approx(0.002, rel=1e-15)]
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--out", str(tmp_path / "b")]) == 2
    assert built[-1] == pytest.approx(0.001, rel=1e-15)  # the default: Table 2's step
    capsys.readouterr()
    assert cli.main(["fly", "eagle", "--path", "eagle-cruise", "--time-step-multiple", "4", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "--time-step-multiple" in err and "stopped at the build" not in err and len(built) == 2


def test_fly_extra_drag_builds_the_bird_with_it(tmp_path, capsys, monkeypatch):
    """--extra-drag hands the simulator the bird with Pennycuick's induced and body drag; without it, the paper's bird."""
    built = []

    def record(bird, **options):
        built.append(bird)
        raise _Stop("stopped at the build")

    monkeypatch.setattr("workbench.simulate.build", record)
    for extra in ([], ["--extra-drag"]):
        assert cli.main(["fly", "eagle", "--path", "eagle-cruise", *extra, "--out", str(tmp_path / str(len(extra)))]) == 2
    from workbench.extra_drag import ExtraDrag

    assert built[0].extra_drag is None
    assert built[1].extra_drag == ExtraDrag.pennycuick(built[1].mass, built[1].reference.span)
    capsys.readouterr()


def test_new_bird_extra_drag_writes_the_table(tmp_path, capsys):
    out = tmp_path / "jackdaw.toml"
    assert cli.main(["new-bird", "jackdaw", "--mass", "0.215", "--span", "0.67", "--wing-area", "0.0652", "--extra-drag", "--out", str(out)]) == 0
    from workbench.birds import load_bird

    assert load_bird(out).extra_drag is not None
    assert "--extra-drag" in out.read_text().splitlines()[2]  # the header's "Made with:" line
    capsys.readouterr()


def test_fly_says_when_the_bird_tumbles():
    beats = [{"index": 0, "start_s": 0.0, "trunk_turn_deg": 40.0}, {"index": 1, "start_s": 0.3, "trunk_turn_deg": 372.0}, {"index": 2, "start_s": 0.6, "trunk_turn_deg": 181.0}]
    words = cli._tumble_words({"max_trunk_turn_per_beat_deg": 372.0, "per_beat": beats})
    assert words.startswith("the bird tumbles: its trunk turns 372 deg within wingbeat 1 (t = 0.30 s)") and "2 of 3 wingbeats" in words
    assert cli._tumble_words({"max_trunk_turn_per_beat_deg": 130.0, "per_beat": beats[:1]}) == ""
    assert cli._tumble_words({"per_beat": []}) == ""  # a summary written before the measure
