"""Regenerate the sweep that lesson 12 ships (``lessons/data/sweeps/``).

    nice -n 10 python scripts/make_lesson12_data.py                 # the bundled spec, one worker
    python scripts/make_lesson12_data.py --workers 2                # both cores, when they are free
    python scripts/make_lesson12_data.py --iterations 200           # a quicker preview (its own folder)

The bundled spec ``birds/sweeps/eagle-cruise-x3-wv.toml`` as it is: the
eagle's first cruise beat, the lift curve's stall point x3 at 10, 12.5, 15
and 20 degrees against the speed weight w_v at 1, 10 and 100 (12 cases),
1000 annealing iterations each (Table 2's setting), seed 0, run by
:func:`workbench.sweep.run_sweep` on a ``LocalCluster`` of ``--workers``
processes (default 1: the machine is shared). It writes
``lessons/data/sweeps/eagle-cruise-x3-wv/``: ``sweep.csv`` and
``sweep.parquet`` (the table), ``cases/<key>.json`` (each case's record:
its numbers and the whole synthesis summary), ``sweep-lift-x3_deg.png`` and
``sweep-w_v.png`` (:func:`workbench.sweep.write_plots`), and ``made.json``
(the commit, the date, the cores, the load average before and after, the
workers and the wall time of the whole run).

The run resumes: a case finished before (its record in ``cases/``, under a
key that still matches the physics code, the bird file and the scenario) is
not run again. Records of other keys (left by an older physics code) are
removed at the end, so the folder holds exactly the table's cases.
``--iterations N`` runs the same grid with N iterations per case into
``eagle-cruise-x3-wv-<N>it/`` instead (the lesson reads the 1000-iteration one).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "lessons" / "data" / "sweeps"
SPEC = "eagle-cruise-x3-wv-seeds"


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _spec(name: str, iterations: int | None):
    """The bundled spec, or the same grid with another iteration count (named ``<name>-<N>it``)."""
    from workbench import sweep
    from workbench.errors import SweepSpecError
    from workbench.files import parse_toml

    spec = sweep.load_spec(name)
    if iterations is None:
        return spec
    data = parse_toml(spec.path, Path(spec.path).read_bytes(), SweepSpecError)
    data["parameters"]["iterations"] = iterations
    data["name"] = f"{spec.name}-{iterations}it"
    return sweep.parse_spec(data, spec.path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    parser.add_argument("--iterations", type=int, default=None, help="annealing iterations per case (default: the spec's, 1000)")
    parser.add_argument("--plots", action="store_true", help="also write sweep-<parameter>.png (about 200 KB each: not shipped)")
    args = parser.parse_args(argv)

    import workbench
    from workbench import sweep

    spec = _spec(SPEC, args.iterations)
    out = OUT / spec.name
    load_before = os.getloadavg()
    print(f"{spec.name}: {spec.n_cases} cases -> {out} on {args.workers} worker(s), "
          f"workbench from {Path(workbench.__file__).parent}, load average {', '.join(f'{x:.1f}' for x in load_before)}", flush=True)
    started = time.perf_counter()
    frame = sweep.run_sweep(spec, out, workers=args.workers, plots=args.plots, progress=lambda line: print(line, flush=True))
    wall = time.perf_counter() - started

    keys = set(frame["case"])
    for record in (out / "cases").glob("*.json"):
        if record.stem not in keys:
            record.unlink()
            print("removed a stale record:", record.name)
    made = {
        "made_by": "scripts/make_lesson12_data.py",
        "spec": spec.name,
        "commit": _commit(),
        "date": time.strftime("%Y-%m-%d"),
        "cores": os.cpu_count(),
        "niceness": os.nice(0),
        "workers": args.workers,
        "cases": int(len(frame)),
        "cases_run": int(frame.attrs.get("submitted", 0)),
        "wall_time_s": round(wall, 1),
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
    }
    (out / "made.json").write_text(json.dumps(made, indent=1) + "\n")
    print(f"{made['cases_run']} of {made['cases']} cases run in {wall:.0f} s; wrote {out}", flush=True)
    return 0 if (frame["status"] == "ok").all() else 3


if __name__ == "__main__":
    raise SystemExit(main())
