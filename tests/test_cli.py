"""The command line: ``workbench simulate`` flies a bird and writes its animation; ``workbench figures`` renders the paper's figures."""

from __future__ import annotations

import json

import pytest

from workbench import cli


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
    assert "synthesizing eagle-cruise" in captured.out and "max_beats: 2 wingbeats" in captured.out
    assert "beat 1:" in captured.err  # the per-beat line under the progress bars
    arrays, summary = synthesis.load_result(tmp_path)
    assert summary["beats"] == 2 and summary["settings"]["seed"] == 2 and summary["status"] == "max_beats"
    for name in ("flight-summary.png", "annealing-first-beat.png"):
        assert Image.open(tmp_path / name).size[0] >= 600, name
    assert (tmp_path / "flight.mp4").stat().st_size > 10_000 and Image.open(tmp_path / "flight.gif").n_frames >= 2
    assert arrays["feather_lift"].shape[0] >= 2
    # A finished run resumed from its checkpoint ends with the same flight.
    assert cli.main(argv + ["--resume", "--no-animation"]) == 0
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
    ],
)
def test_fly_rejects_bad_input_in_one_line(tmp_path, capsys, argv, named):
    assert cli.main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
