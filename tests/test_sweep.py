"""Sweeps on Dask (issue 15, ``workbench.sweep``): the spec's checks, the cases' keys, a killed worker, a rerun, a failing case, the CLI.

The cases are the eagle's first cruise beat with a handful of annealing
iterations: what is tested is the sweep's bookkeeping, not the flight.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
import tomllib
from pathlib import Path

import numpy
import pytest

from workbench import cli, sweep
from workbench.errors import DataFileError, SweepSpecError

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

ROOT = Path(__file__).resolve().parents[1]


def _spec(tmp_path, body: str, name: str = "spec") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(body)
    return path


HEAD = 'format_version = 1\nbird = "eagle"\nscenario = "eagle-cruise"\nmax_beats = 1\n'


def _records(out) -> dict:
    return {p.stem: json.loads(p.read_text()) for p in sorted((Path(out) / "cases").glob("*.json"))}


# --- the spec -------------------------------------------------------------------------------


def test_the_example_spec_ships_and_varies_x3_and_w_v_over_the_first_cruise_beat():
    assert "eagle-cruise-x3-wv" in sweep.bundled_specs()
    spec = sweep.load_spec("eagle-cruise-x3-wv")
    assert spec.varied == ("lift.x3_deg", "w_v") and spec.scenario == "eagle-cruise" and spec.max_beats == 1
    assert spec.values("lift.x3_deg") == (10.0, 12.5, 15.0, 20.0) and 15.0 in spec.values("lift.x3_deg")  # Table 2's eagle: 15 deg
    assert len(sweep.cases(spec)) == spec.n_cases == 12
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "sweeps/*.toml" in package_data["workbench.bird_files"]
    # The case flies the eagle with x3 moved, every other point as the file has it.
    case = sweep.cases(spec)[0]
    bird = sweep.case_bird(case)
    assert bird.lift_points_deg[3] == (10.0, 1.8)
    from workbench.birds import load_bird

    assert bird.lift_points_deg[:3] == load_bird("eagle").lift_points_deg[:3] and bird.drag_points_deg == load_bird("eagle").drag_points_deg


def test_values_lists_scalars_and_ranges(tmp_path):
    spec = sweep.load_spec(
        _spec(
            tmp_path,
            HEAD
            + '[parameters]\n"lift.x3_cl" = [1.5, 1.8]\nlift.x3_deg = { start = 10, stop = 20, num = 3 }\n'
            + "w_v = { start = 0.1, stop = 0.3, step = 0.1 }\nseed = { start = 0, stop = 4, step = 2 }\niterations = 5\nextra_drag = [false, true]\noptimizer = \"anneal\"\n",
        )
    )
    values = dict(spec.parameters)
    assert values["lift.x3_cl"] == (1.5, 1.8) and values["lift.x3_deg"] == (10.0, 15.0, 20.0)
    assert values["w_v"] == (0.1, 0.2, 0.3) and values["seed"] == (0, 2, 4) and values["iterations"] == (5,)
    assert values["extra_drag"] == (False, True) and values["optimizer"] == ("anneal",)
    assert spec.n_cases == 2 * 3 * 3 * 3 * 2 and spec.name == "spec"
    assert spec.varied == ("lift.x3_cl", "lift.x3_deg", "w_v", "seed", "extra_drag")
    case = sweep.cases(spec)[-1]
    assert case.settings().seed == 4 and dict(case.settings().weights) == {"w_v": 0.3} and case.settings().workers == 1
    assert sweep.case_bird(case).extra_drag is not None and sweep.case_bird(sweep.cases(spec)[0]).extra_drag is None
    assert case.settings().time_step_multiple is None  # not swept: the synthesis's default step


def test_the_step_multiple_is_a_parameter_and_its_simulator_steps_at_it(tmp_path):
    spec = sweep.load_spec(_spec(tmp_path, HEAD + "[parameters]\ntime_step_multiple = [1, 2]\niterations = 2\n"))
    one, two = sweep.cases(spec)
    assert one.settings().time_step_multiple == 1.0 and two.settings().time_step_multiple == 2.0
    bird = sweep.case_bird(two)
    assert sweep._simulator(bird, two.mode, two.settings()).dt == pytest.approx(2 * bird.time_step, rel=1e-15)
    assert sweep._simulator(bird, one.mode, one.settings()).dt == bird.time_step


@pytest.mark.parametrize(
    "body, field, words",
    [
        ("[parameters]\nlift.x3_stall = [10]\n", "parameters.lift.x3_stall", "a sweep parameter"),  # unknown parameter
        ("[parameters]\nw_q = [1]\n", "parameters.w_q", "did you mean"),
        ("[parameters]\nw_v = ['ten']\n", "parameters.w_v[0]", "a finite number"),  # wrong type
        ("[parameters]\nseed = [1.5]\n", "parameters.seed[0]", "an integer"),
        ("[parameters]\nextra_drag = [1]\n", "parameters.extra_drag[0]", "true or false"),
        ("[parameters]\noptimizer = ['newton']\n", "parameters.optimizer[0]", "anneal"),
        ("[parameters]\nw_v = []\n", "parameters.w_v", "the list is empty"),  # empty values
        ("[parameters]\nw_v = [10, 10]\n", "parameters.w_v", "distinct"),
        ("[parameters]\nw_v = { start = 1, stop = 2 }\n", "parameters.w_v", "one of num and step"),
        ("[parameters]\nw_v = { start = 3, stop = 2, num = 2 }\n", "parameters.w_v", "start <= stop"),
        ("[parameters]\nseed = { start = 0, stop = 1, num = 3 }\n", "parameters.seed", "whole numbers"),
        ("[parameters]\nw_v = { start = 1, stop = 2, count = 2 }\n", "parameters.w_v.count", "a known key"),
        ("[parameters]\nw_v = [-1]\n", "parameters.w_v[0]", ">= 0"),
        ("[parameters]\nlift.x3_deg = [95]\n", "parameters.lift.x3_deg[0]", "in [-90, 90]"),
        ("[parameters]\nlift.x3_deg = [-10]\n", "parameters.lift.x3_deg", "increasing angle order"),  # below x2's -5 deg
        ("[parameters]\noptimizer = ['ipopt']\npower_weight = [10]\n", "parameters.power_weight", "annealing"),
        ("[parameters]\ntime_step_multiple = [0, 2]\n", "parameters.time_step_multiple", "times the bird file's time step"),
        ("[parameters]\ntime_step_multiple = [4]\n", "parameters.time_step_multiple[0]", "in [0, 3]"),
        ("[parameters]\nw_v = { start = 0, stop = 1e6, step = 1 }\nseed = [0, 1]\n", "parameters.w_v", "at most"),
        ("colour = 'red'\n", "colour", "a known key"),
    ],
)
def test_a_malformed_spec_names_the_file_and_the_field(tmp_path, body, field, words):
    path = _spec(tmp_path, HEAD + body)
    with pytest.raises(SweepSpecError) as caught:
        sweep.load_spec(path)
    error = caught.value
    assert isinstance(error, DataFileError) and error.field == field, str(error)
    assert str(path) in str(error) and words in str(error)


@pytest.mark.parametrize(
    "head, field, words",
    [
        ('format_version = 1\nbird = "condor"\nscenario = "eagle-cruise"\n', "bird", "eagle, raven, sparrow"),  # unknown bird
        ('format_version = 1\nbirds = ["eagle", "kite.toml"]\nscenario = "eagle-cruise"\n', "birds[1]", "a bird file that loads"),
        ('format_version = 1\nbirds = []\nscenario = "eagle-cruise"\n', "birds", "non-empty list"),
        ('format_version = 1\nbird = "eagle"\nscenario = "eagle-cruse"\n', "scenario", "did you mean 'eagle-cruise'"),  # unknown scenario
        ('format_version = 1\nbird = "eagle"\nscenario = "eagle-cruise"\nmax_beats = 0\n', "max_beats", "an integer in [1,"),
        ('format_version = 1\nbird = "eagle"\nscenario = "eagle-cruise"\nmode = "fast"\n', "mode", "interpreted"),
        ('bird = "eagle"\nscenario = "eagle-cruise"\n', "format_version", "the field is missing"),
        ('format_version = 1\nbird = "eagle"\nbirds = ["raven"]\nscenario = "eagle-cruise"\n', "birds", "not both"),
    ],
)
def test_a_spec_whose_birds_or_scenario_do_not_load_is_refused(tmp_path, head, field, words):
    path = _spec(tmp_path, head)
    with pytest.raises(SweepSpecError) as caught:
        sweep.load_spec(path)
    assert caught.value.field == field and words in str(caught.value) and str(path) in str(caught.value), str(caught.value)


def test_a_bird_named_twice_under_two_names_is_refused(tmp_path):
    (tmp_path / "copy.toml").write_bytes((ROOT / "birds" / "eagle.toml").read_bytes())
    spec = sweep.load_spec(_spec(tmp_path, 'format_version = 1\nbirds = ["eagle", "copy.toml"]\nscenario = "eagle-cruise"\n'))
    assert spec.bird_files[1] == str(tmp_path / "copy.toml")  # relative paths are read from the spec's folder
    with pytest.raises(SweepSpecError, match="the same file"):
        sweep.cases(spec)


def test_the_case_key_follows_the_files_and_the_parameters_not_the_spelling(tmp_path):
    body = "[parameters]\nw_v = [1, 10]\n"
    a = sweep.cases(sweep.load_spec(_spec(tmp_path, HEAD + body, "a")))
    b = sweep.cases(sweep.load_spec(_spec(tmp_path, HEAD + "# another comment\n" + body.replace("[1, 10]", "{ start = 1, stop = 10, num = 2 }"), "b")))
    assert [c.key for c in a] == [c.key for c in b] and len({c.key for c in a}) == 2
    # Another bird file's bytes (a copy with one source string changed) give new keys.
    text = (ROOT / "birds" / "eagle.toml").read_text()
    (tmp_path / "eagle2.toml").write_text(text.replace('name = "eagle"', 'name = "eagle2"'))
    c = sweep.cases(sweep.load_spec(_spec(tmp_path, HEAD.replace('"eagle"', '"eagle2.toml"') + body, "c")))
    assert not {x.key for x in c} & {x.key for x in a}
    assert re.fullmatch(r"[0-9a-f]{20}", a[0].key) and len(sweep.physics_digest()) == 64


def test_import_workbench_sweep_does_not_import_dask_pandas_or_matplotlib():
    import subprocess
    import sys

    code = "import sys, workbench, workbench.sweep; print(sorted(m for m in ('dask', 'distributed', 'pandas', 'pyarrow', 'matplotlib') if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert result.stdout.strip() == "[]"


# --- running ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def process_client():
    """A LocalCluster of 2 worker processes, one thread each (as run_sweep starts by default)."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0")
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_a_killed_worker_s_case_is_retried_and_the_table_has_one_row_per_case(tmp_path, process_client):
    client = process_client
    # Six cases of about a second or two each (the interpreted simulator: no gcc, slower steps) on 2 workers.
    path = _spec(tmp_path, HEAD + 'mode = "interpreted"\n[parameters]\nw_v = [1, 10, 100]\nseed = [0, 1]\niterations = 12\n')
    spec = sweep.load_spec(path)
    pids = client.run(os.getpid)
    killed = {}

    def kill_a_busy_worker(record, finished, total):
        if killed:
            return
        for _ in range(200):  # the worker that finished gets its next case at once; wait until one is busy
            busy = {addr: keys for addr, keys in client.processing().items() if keys and addr in pids}
            if busy:
                addr, keys = next(iter(busy.items()))
                killed.update(pid=pids[addr], keys=[str(k) for k in keys])
                os.kill(pids[addr], signal.SIGKILL)
                return
            time.sleep(0.02)

    lines = []
    frame = sweep.run_sweep(spec, tmp_path / "out", client, progress=lines.append, on_record=kill_a_busy_worker, plots=False)
    assert killed, "no worker was busy after the first case"
    assert len(frame) == 6 and frame["case"].is_unique and (frame["status"] == "ok").all(), frame[["case", "status", "error_type", "error_message"]]
    assert sorted(frame["case"]) == sorted(c.key for c in sweep.cases(spec))
    records = _records(tmp_path / "out")
    assert set(records) == set(frame["case"])
    for key in killed["keys"]:  # the killed worker's case was run again, by another process
        record = records[key.removeprefix("sweep-case-")]
        assert record["status"] == "ok" and not record["worker"].endswith(f":{killed['pid']}")
    # One progress line per case, numbered, after the count.
    assert lines[0].startswith("sweep spec: 6 cases, 0 finished before, 6 to run")
    numbered = [line for line in lines if line.startswith("[")]
    assert len(numbered) == 6 and numbered[-1].startswith("[6/6] eagle") and "Hz" in numbered[-1]
    # The table on disk is the one returned.
    import pandas

    on_disk = pandas.read_parquet(tmp_path / "out" / "sweep.parquet")
    assert list(on_disk["case"]) == list(frame["case"]) and len(pandas.read_csv(tmp_path / "out" / "sweep.csv")) == 6


def _no_cluster(*args, **kwargs):
    raise AssertionError("started a cluster: the rerun had work to do")


def test_a_rerun_does_no_work_and_a_killed_run_resumes_its_missing_cases(tmp_path, process_client, monkeypatch):
    spec = sweep.load_spec(_spec(tmp_path, HEAD + "[parameters]\nw_v = [1, 10]\nseed = [0, 1]\niterations = 5\n"))
    out = tmp_path / "out"
    first = sweep.run_sweep(spec, out, process_client, progress=None, plots=False)
    assert first.attrs["submitted"] == 4 and (first["status"] == "ok").all()
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    monkeypatch.setattr(sweep, "_start_client", _no_cluster)
    monkeypatch.setattr(sweep, "run_case", _no_cluster)
    lines = []
    again = sweep.run_sweep(spec, out, progress=lines.append, plots=False)  # no client given: it would start one if it had work
    assert again.attrs["submitted"] == 0 and "4 finished before, 0 to run" in lines[0]
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")} == stamps
    assert again.drop(columns=[]).equals(first)
    # A run killed after two cases left two records: the next run does only the other two.
    for p in sorted((out / "cases").glob("*.json"))[:2]:
        p.unlink()
    monkeypatch.undo()
    resumed = sweep.run_sweep(spec, out, process_client, progress=None, plots=False)
    assert resumed.attrs["submitted"] == 2 and len(resumed) == 4 and resumed["case"].is_unique
    assert resumed[["case", "cruise_wingbeat_frequency_hz", "mean_E"]].equals(first[["case", "cruise_wingbeat_frequency_hz", "mean_E"]])  # seeded: the same numbers


def test_a_failing_case_is_recorded_with_its_error_and_the_others_finish(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from workbench import synthesis

    real = synthesis.synthesize

    def synthesize(bird, scenario, settings=None, **options):
        if settings.seed == 1:
            raise RuntimeError("no beat for seed 1")
        return real(bird, scenario, settings, **options)

    monkeypatch.setattr(synthesis, "synthesize", synthesize)  # the workers are threads of this process: they see it
    spec = sweep.load_spec(_spec(tmp_path, HEAD + "[parameters]\nseed = [0, 1, 2]\niterations = 4\n"))
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        lines = []
        frame = sweep.run_sweep(spec, out, client, progress=lines.append)
        assert list(frame["status"]) == ["ok", "failed", "ok"]
        failed = frame[frame["seed"] == 1].iloc[0]
        assert failed["error_type"] == "RuntimeError" and failed["error_message"] == "no beat for seed 1"
        assert frame[frame["status"] == "ok"]["cruise_wingbeat_frequency_hz"].notna().all()
        record = _records(out)[failed["case"]]
        assert record["status"] == "failed" and "RuntimeError: no beat for seed 1" in record["traceback"]
        assert any("FAILED, RuntimeError: no beat for seed 1" in line for line in lines) and "1 failed" in lines[-1]
        # A failed case is finished: a rerun skips it, unless asked to retry it.
        assert sweep.run_sweep(spec, out, client, progress=None).attrs["submitted"] == 0
        monkeypatch.setattr(synthesis, "synthesize", real)
        retried = sweep.run_sweep(spec, out, client, progress=None, retry_failed=True)
        assert retried.attrs["submitted"] == 1 and (retried["status"] == "ok").all()


def test_plot_draws_y_against_x_per_hue_and_takes_a_non_numeric_x(tmp_path):
    import pandas
    from matplotlib.figure import Figure

    frame = pandas.DataFrame(
        {
            "case": list("abcdef"), "status": ["ok"] * 5 + ["failed"], "lift.x3_deg": [10.0, 15.0, 20.0] * 2, "w_v": [1.0] * 3 + [10.0] * 3,
            "optimizer": ["anneal", "hybrid"] * 3, "cruise_wingbeat_frequency_hz": [2.5, 2.9, 3.1, 2.4, 2.8, float("nan")],
        }
    )  # fmt: skip
    fig = sweep.plot(frame, x="lift.x3_deg", y="cruise_wingbeat_frequency_hz", hue="w_v")
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert [line.get_label() for line in ax.get_lines()] == ["w_v = 1", "w_v = 10"]
    assert list(ax.get_lines()[1].get_ydata()) == [2.4, 2.8]  # the failed case is left out
    assert "1 case(s) not ok left out" in ax.get_title() and ax.get_xlabel() == "lift.x3_deg"
    fig = sweep.plot(frame, x="optimizer", y="cruise_wingbeat_frequency_hz")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["anneal", "hybrid"]
    with pytest.raises(Exception, match="a column of the sweep table"):
        sweep.plot(frame, x="lift.x2_deg", y="cruise_wingbeat_frequency_hz")


# --- the command line ------------------------------------------------------------------------------


def test_the_cli_runs_a_sweep_and_writes_the_table_and_the_plots(tmp_path, capsys):
    import pandas
    from PIL import Image

    spec = _spec(tmp_path, HEAD + 'mode = "interpreted"\n[parameters]\nlift.x3_deg = [12.5, 15]\nw_v = [10, 100]\niterations = 4\n', "x3-wv")
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--workers", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "workbench: sweep x3-wv: 4 cases, 0 finished before, 4 to run on 2 local worker process(es)" in captured.out
    assert len(re.findall(r"^workbench: \[\d/4\] eagle lift\.x3_deg=1\S+ w_v=\d+: \d\.\d\d Hz", captured.out, re.M)) == 4
    frame = pandas.read_parquet(out / "sweep.parquet")
    assert len(frame) == 4 and list(frame.columns[:5]) == ["case", "bird", "scenario", "lift.x3_deg", "w_v"]
    assert sorted(set(frame["lift.x3_deg"])) == [12.5, 15.0] and (frame["status"] == "ok").all() and (frame["beats"] == 1).all()
    for column in ("cruise_wingbeat_frequency_hz", "max_deviation_m", "final_speed_error_m_per_s", "total_E", "mean_E", "cruise_mechanical_power_w", "wall_time_s"):
        assert frame[column].notna().all(), column
    assert pandas.read_csv(out / "sweep.csv")["case"].tolist() == frame["case"].tolist()
    for name in ("sweep-lift-x3_deg.png", "sweep-w_v.png"):
        assert Image.open(out / name).size[0] >= 800 and str(out / name) in captured.out
    assert str(out / "sweep.parquet") in captured.out and str(out / "sweep.csv") in captured.out
    # Again: nothing to run, the same table.
    assert cli.main(["sweep", str(spec), "--out", str(out)]) == 0
    assert "4 finished before, 0 to run" in capsys.readouterr().out
    assert pandas.read_parquet(out / "sweep.parquet").equals(frame)


@pytest.mark.parametrize(
    "argv, named",
    [
        (["--workers", "0"], "--workers"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers"),
        (["--spec-body", "[parameters]\nw_v = []\n"], "parameters.w_v"),
        (["--spec-body", "[parameters]\nlift.x9_deg = [1]\n"], "parameters.lift.x9_deg"),
    ],
)
def test_the_cli_refuses_a_bad_spec_or_option_in_one_line_before_any_work(tmp_path, capsys, monkeypatch, argv, named):
    monkeypatch.setattr(sweep, "_start_client", _no_cluster)
    body = argv[1] if argv[0] == "--spec-body" else "[parameters]\nw_v = [1]\n"
    options = [] if argv[0] == "--spec-body" else argv
    spec = _spec(tmp_path, HEAD + body)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out"), *options]) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_the_sweep_help_reads_as_plain_text(capsys):
    with pytest.raises(SystemExit):
        cli.main(["sweep", "--help"])
    text = capsys.readouterr().out
    assert "usage: workbench sweep" in text and "--scheduler ADDRESS" in text and "--workers N" in text and "--retry-failed" in text
    assert not re.search(r"``|:(mod|func|class|meth):|§", text)


def test_write_plots_makes_its_folder(tmp_path):
    """write_plots called on its own: the output folder is made, one PNG per varied parameter."""
    import pandas

    spec = sweep.load_spec("eagle-cruise-x3-wv")
    rows = [dict(case=str(i), status="ok", scenario="eagle-cruise", **dict(c.parameters)) for i, c in enumerate(sweep.cases(spec))]
    frame = pandas.DataFrame(rows)
    for k, name in enumerate(sweep.MAIN_NUMBERS):
        frame[name] = numpy.arange(len(frame), dtype=float) + k
    out = tmp_path / "not" / "there"
    written = sweep.write_plots(frame, spec, out)
    assert sorted(p.name for p in written) == sorted(f"sweep-{x.replace('.', '-')}.png" for x in spec.varied)
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in written)
