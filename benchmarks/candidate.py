"""One annealing candidate's cost (§5.2): the compiled objective against the Python judge, and two threads at once (issue 13).

    python benchmarks/candidate.py                  # every bird's first cruise beat
    python benchmarks/candidate.py --json --birds eagle --calls 200

Per bird, on ``first_beat_problem(sim, "<bird>-cruise")`` and its start
vector: ``compiled_ms`` is :meth:`BeatProblem.objective` (one compiled call:
rollout, path look-up and objective, :class:`CandidateModel`),
``python_ms`` is :meth:`BeatProblem.python_objective` (the compiled rollout,
then the objective and the path's spline look-ups in Python), and
``rollout_ms`` the compiled rollout alone (:meth:`BeatProblem.simulate`);
all in CPU time of the calling thread per call (``time.thread_time``), the
least of ``--repeats`` blocks of ``--calls`` calls, the three kinds'
blocks interleaved (``*_ms_median``: the median block; on a loaded
machine the least is the steadier figure). ``two_threads``: two
threads each making ``--calls`` calls, the process's CPU time over the wall
time (near 2: both cores at work; near 1: the calls take turns, e.g. for the
GIL) and the wall time against twice one thread's. The load average is
printed beside (other jobs share the cores: the CPU-time figures are the
stable ones).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import threading
import time

from workbench import synthesis
from workbench.simulate import build

BIRDS = ("eagle", "raven", "sparrow")


def _per_call(functions: dict, calls, repeats):
    """CPU ms per call of each function: the least and the median of ``repeats`` blocks, the functions' blocks interleaved."""
    for f in functions.values():
        f()
    blocks = {name: [] for name in functions}
    for _ in range(repeats):
        for name, f in functions.items():
            cpu = time.thread_time()
            for _ in range(calls):
                f()
            blocks[name].append(1e3 * (time.thread_time() - cpu) / calls)
    return {name: {"min": min(b), "median": statistics.median(b)} for name, b in blocks.items()}


def _two_threads(f, calls):
    one = time.perf_counter()
    for _ in range(calls):
        f()
    one = time.perf_counter() - one
    pool = [threading.Thread(target=lambda: [f() for _ in range(calls)]) for _ in range(2)]
    wall, cpu = time.perf_counter(), time.process_time()
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"cpu_per_wall": cpu / wall, "wall_over_twice_one": wall / (2 * one), "load_average": list(os.getloadavg())}


def bird_figures(bird: str, calls: int, repeats: int) -> dict:
    sim = build(bird)
    problem = synthesis.first_beat_problem(sim, f"{bird}-cruise")
    v = problem.x_start
    compiled = problem._candidate_objective is not None
    out = {
        "bird": bird,
        "compiled_objective": compiled,
        "steps": int(round((problem.T + problem.beat(v).duration - problem.t_s) / sim.dt)),
        "load_average_start": list(os.getloadavg()),
    }
    timed = _per_call({"compiled": lambda: problem.objective(v), "python": lambda: problem.python_objective(v), "rollout": lambda: problem.simulate(v)}, calls, repeats)
    for name, figures in timed.items():
        out[f"{name}_ms"], out[f"{name}_ms_median"] = figures["min"], figures["median"]
    out["two_threads_compiled"] = _two_threads(lambda: problem.objective(v), calls)
    out["two_threads_python"] = _two_threads(lambda: problem.python_objective(v), calls)
    out["load_average_end"] = list(os.getloadavg())
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--birds", nargs="*", default=list(BIRDS))
    parser.add_argument("--calls", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    rows = {b: bird_figures(b, args.calls, args.repeats) for b in args.birds}
    if args.json:
        print(json.dumps({"cpus": os.cpu_count(), "birds": rows}, indent=1))
        return 0
    for r in rows.values():
        c, p = r["two_threads_compiled"], r["two_threads_python"]
        print(
            f"{r['bird']:8s} {r['steps']} steps: compiled {r['compiled_ms']:.2f} ms, python {r['python_ms']:.2f} ms, rollout {r['rollout_ms']:.2f} ms (CPU per call); "
            f"two threads CPU/wall compiled {c['cpu_per_wall']:.2f}, python {p['cpu_per_wall']:.2f}; load {r['load_average_start'][0]:.2f}-{r['load_average_end'][0]:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
