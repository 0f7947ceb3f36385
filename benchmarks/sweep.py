"""How well does a sweep use the cores? One 16-case sweep on 1 Dask worker, then on 2, side by side (issue 15).

    python benchmarks/sweep.py                     # 16 single cruise beats of the eagle, 1000 iterations each (Table 2)
    python benchmarks/sweep.py --iterations 300    # shorter
    python benchmarks/sweep.py --workers 1 2 --json

The cases are the eagle's first cruise beat (``eagle-cruise``, ``max_beats =
1``) with seeds 0-7 and w_v 10 and 100: one bird file, so one compiled
library (built here first, so gcc is not timed). For each worker count a
fresh LocalCluster (one thread per worker process) is started and warmed
(every worker imports the workbench and builds the eagle's simulator), then
:func:`workbench.sweep.run_sweep` runs the 16 cases into a fresh folder and
is timed. It prints the wall time per worker count, the cases' own time
summed (wall and CPU), and the parallel efficiency ``T_1 / (n T_n)`` (issue 15's target:
at least 0.8 on 2 workers), with the load average at the start and end: on
a shared machine the other jobs take cores too, and the figure says as much
about them as about the sweep.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

SPEC = """format_version = 1
name = "benchmark"
bird = "eagle"
scenario = "eagle-cruise"
max_beats = 1

[parameters]
seed = {{ start = 0, stop = 7, step = 1 }}
w_v = [10, 100]
iterations = {iterations}
"""


def _warm() -> int:
    """On a worker: import the workbench and build the eagle's simulator (the compiled library is on disk already)."""
    from workbench import sweep
    from workbench.birds import load_bird

    sweep._simulator(load_bird("eagle"), "auto")
    return os.getpid()


def run(workers: int, spec, folder: Path) -> dict:
    import logging

    from distributed import Client, LocalCluster

    from workbench import sweep

    started = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster:
        with Client(cluster) as client:
            client.run(_warm)
            start_s = time.perf_counter() - started
            load_before = os.getloadavg()
            t0 = time.perf_counter()
            table = sweep.run_sweep(spec, folder / f"workers-{workers}", client, plots=False, progress=None)
            wall = time.perf_counter() - t0
    return {
        "workers": workers,
        "cases": len(table),
        "ok": int((table["status"] == "ok").sum()),
        "wall_s": round(wall, 2),
        "cases_wall_sum_s": round(float(table["wall_time_s"].sum()), 2),
        "cases_cpu_sum_s": round(float(table["cpu_time_s"].sum()), 2),
        "cluster_start_and_warm_s": round(start_s, 2),
        "load_average_before": [round(v, 2) for v in load_before],
        "load_average_after": [round(v, 2) for v in os.getloadavg()],
        "cruise_frequency_hz": [round(float(f), 4) for f in table["cruise_wingbeat_frequency_hz"]],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=1000, help="annealing iterations per case (default: 1000, Table 2)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to time, the first the baseline (default: 1 2)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the lines")
    args = parser.parse_args(argv)

    from workbench import simulate, sweep

    simulate.build("eagle")  # gcc, if the library is not cached yet, before any timing
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "benchmark.toml").write_text(SPEC.format(iterations=args.iterations))
        spec = sweep.load_spec(folder / "benchmark.toml")
        runs = []
        for n in args.workers:
            runs.append(run(n, spec, folder))
            if not args.json:
                r = runs[-1]
                print(
                    f"{n} worker(s): {r['cases']} cases ({r['ok']} ok) in {r['wall_s']:.1f} s wall, the cases' own time {r['cases_wall_sum_s']:.1f} s wall, {r['cases_cpu_sum_s']:.1f} s CPU "
                    f"(cluster start and warm-up {r['cluster_start_and_warm_s']:.1f} s, not counted); load average {r['load_average_before']} -> {r['load_average_after']}",
                    flush=True,
                )
    base = runs[0]
    for r in runs:
        r["efficiency"] = round(base["wall_s"] * base["workers"] / (r["wall_s"] * r["workers"]), 3)
        r["same_results_as_baseline"] = r["cruise_frequency_hz"] == base["cruise_frequency_hz"]
    result = {"iterations": args.iterations, "cases": base["cases"], "cpu_count": os.cpu_count(), "load_average_start": [round(v, 2) for v in load_start], "runs": runs}
    if args.json:
        print(json.dumps(result))
    else:
        for r in runs[1:]:
            print(
                f"parallel efficiency on {r['workers']} workers: T_{base['workers']} / ({r['workers']} T_{r['workers']}) = "
                f"{base['wall_s']:.1f} / ({r['workers']} x {r['wall_s']:.1f}) = {r['efficiency']:.2f} (target >= 0.8); "
                f"same numbers as on {base['workers']}: {r['same_results_as_baseline']}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
