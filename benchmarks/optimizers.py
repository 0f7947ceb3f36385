"""Optimizers on the same wingbeats (§5.2 and beyond): E and wall time of each, per bird, on cruise and landing.

    python benchmarks/optimizers.py                          # the three birds, cruise and landing, 5 beats each
    python benchmarks/optimizers.py --birds eagle --paths landing --beats 3 --json
    python benchmarks/optimizers.py --landing-end            # also fly eagle-landing to its end with each optimizer

Every optimizer flies the first beats of the path from the same start and
seed (:func:`workbench.comparison.compare_optimizers`); annealing takes the
paper's 1000 iterations per beat. Printed per optimizer: the exact E of each
beat (§5.1), the sum, evaluations (with gradient), the wall time (the first
run of a gradient method includes its compilation, once per bird: printed
apart), the time to reach annealing's E on the first beat, and the distance
from the path after the last beat. The time to reach annealing's E is read
off each optimizer's history, which holds the E it minimizes (IPOPT's is
smooth); for IPOPT it is also measured on the exact E (:func:`exact_reach`).
The machine's load moves the times by
tens of percent: compare figures from one run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy

from workbench import comparison, synthesis
from workbench.optimize import OPTIMIZERS
from workbench.simulate import simulator

BIRDS = ("eagle", "raven", "sparrow")
PATHS = ("cruise", "landing")


def time_to_reach(beat, target: float) -> float | None:
    """Seconds into a beat's optimization when its best E first reached ``target`` (None: never)."""
    values = numpy.asarray(beat.history_values, dtype=float)
    times = numpy.asarray(beat.history_wall_times, dtype=float)
    hit = numpy.flatnonzero(numpy.minimum.accumulate(numpy.where(numpy.isfinite(values), values, numpy.inf)) <= target)
    return float(times[hit[0]]) if hit.size and times.size > hit[0] else None


def compare(bird: str, path: str, beats: int, iterations: int, optimizers) -> dict:
    sim = simulator(bird)
    warm = {}
    for name in optimizers:  # compile each gradient method's libraries first, so the table times the optimization
        if name != "anneal":
            started = time.perf_counter()
            synthesis.synthesize(bird, f"{bird}-{path}", iterations=2, max_beats=1, simulator=sim, optimizer=name, optimizer_options={})
            warm[name] = time.perf_counter() - started
    c = comparison.compare_optimizers(bird, f"{bird}-{path}", beats=beats, iterations=iterations, optimizers=optimizers, simulator=sim)
    table = c.table()
    target = c.flights["anneal"].beats[0].value if "anneal" in c.flights and c.flights["anneal"].beats else None
    if target is not None and "ipopt" in optimizers:
        table["ipopt"]["first_beat_exact_reach"] = exact_reach(bird, path, target)
    for name, row in table.items():
        row["first_run_with_compile_s"] = warm.get(name)
        first = c.flights[name].beats[0] if c.flights[name].beats else None
        row["first_beat_time_to_anneal_E_s"] = time_to_reach(first, target) if first is not None and target is not None else None
        row["first_beat_anneal_time_s"] = float(c.flights["anneal"].beats[0].history_wall_times[-1]) if target is not None else None
    return table


def exact_reach(bird: str, path: str, target: float, budgets=(1, 2, 3, 4, 6, 8, 12, 16, 24, 30)) -> dict:
    """Wall time for IPOPT to reach ``target`` (annealing's E of the first beat) on the EXACT E.

    The optimizers' histories record the E they minimize, which for IPOPT is
    the smooth one (:class:`workbench.objective.Smoothing`): a time read off
    it compares two measures. Here IPOPT runs again on the first beat with a
    growing iteration budget, each result judged as the synthesis judges it
    (the exact E of the numpy rollout), and the first budget whose result
    reaches ``target`` gives the time (judging included; compiled libraries
    already loaded). None: not within the default 30 iterations.
    """
    from workbench.optimize import Ipopt

    problem = synthesis.first_beat_problem(simulator(bird), f"{bird}-{path}")
    for budget in budgets:
        started = time.perf_counter()
        result = Ipopt(iterations=budget, passes=1).optimize(problem)
        elapsed = time.perf_counter() - started
        if result.value <= target:
            return {"iterations": budget, "time_s": elapsed, "E": result.value}
    return {"iterations": None, "time_s": None, "E": result.value}


def landing_end(optimizers) -> dict:
    """Each optimizer flies eagle-landing to its end: the speed there against the path's end speed."""
    out = {}
    sim = simulator("eagle")
    for name in optimizers:
        r = synthesis.synthesize("eagle", "eagle-landing", simulator=sim, optimizer=name)
        end_speed = float(numpy.linalg.norm(r.trajectory.velocity[-1]))
        out[name] = {"status": r.status, "speed_at_end_m_per_s": end_speed, "path_end_speed_m_per_s": float(r.path.speed(r.path.length)), "beats": len(r.beats)}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--birds", default=",".join(BIRDS))
    parser.add_argument("--paths", default=",".join(PATHS), help="scenario kinds: cruise, landing, ...")
    parser.add_argument("--beats", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--optimizers", default=",".join(OPTIMIZERS))
    parser.add_argument("--landing-end", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    optimizers = [o for o in args.optimizers.split(",") if o]
    if "anneal" not in optimizers:
        optimizers.insert(0, "anneal")  # the reference every row is measured against
    results = {}
    for bird in args.birds.split(","):
        for path in args.paths.split(","):
            results[f"{bird}-{path}"] = compare(bird, path, args.beats, args.iterations, optimizers)
            if not args.json:
                print(f"\n{bird}-{path}: first {args.beats} beats")
                for name, row in results[f"{bird}-{path}"].items():
                    reach = row["first_beat_time_to_anneal_E_s"]
                    print(
                        f"  {name:9s} E {' '.join(f'{e:8.3g}' for e in row['E'])}  sum {sum(row['E']):8.3g}  {row['evaluations']:5d} evals "
                        f"({row['gradient_evaluations']} grad)  {row['optimization_time_s']:6.1f} s"
                        + (f"  (first run with compile {row['first_run_with_compile_s']:.0f} s)" if row["first_run_with_compile_s"] else "")
                        + f"  annealing's E on beat 0 after {'never' if reach is None else f'{reach:.1f} s'}"
                        + (f" (annealing's beat 0: {row['first_beat_anneal_time_s']:.1f} s)" if row["first_beat_anneal_time_s"] is not None else "")
                        + f"  off the path {row['deviation_m']:.2f} m"
                    )
                    if "first_beat_exact_reach" in row:
                        r = row["first_beat_exact_reach"]
                        print(f"  {'':9s} on the exact E: annealing's E on beat 0 " + ("not within 30 IPOPT iterations" if r["time_s"] is None else f"after {r['iterations']} IPOPT iterations, {r['time_s']:.1f} s"))
    if args.landing_end:
        results["eagle-landing to its end"] = landing_end(optimizers)
        if not args.json:
            for name, row in results["eagle-landing to its end"].items():
                print(f"  {name:9s} eagle-landing: {row['status']}, {row['speed_at_end_m_per_s']:.2f} m/s at the end (path: {row['path_end_speed_m_per_s']:.2f})")
    if args.json:
        print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
