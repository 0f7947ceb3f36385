"""Regenerate the precomputed runs that lesson 11 ships (``lessons/data/optimizers/``).

    python scripts/make_lesson11_data.py optimizers     # anneal, ipopt, ipopt-ms, hybrid on the eagle's first cruise beat
    python scripts/make_lesson11_data.py trim           # the eagle's periodic trim beat beside its annealed cruise beat
    python scripts/make_lesson11_data.py                # both

``optimizers``: every optimizer of :mod:`workbench.optimize` from the same
start on the first beat of ``eagle-cruise`` (:func:`workbench.viz.optimize.run_optimizers`
with the optimizers' defaults; annealing takes the paper's 1000 iterations,
seed 0), written by :func:`workbench.viz.optimize.save_runs`. The gradient
libraries are compiled (or loaded from the cache) before the clocks start.

``trim``: :func:`workbench.optimize.periodic.trim_beat` of the eagle (its
defaults: least torque, the cruise speed) and
:func:`workbench.optimize.periodic.compare_with_annealed` against an
annealed cruise beat of ``lessons/data/flights/eagle-cruise``: of the beats
the flight flew to their end, the one whose frequency is nearest the
flight's cruise frequency (:func:`workbench.optimize.periodic.annealed_cruise_beat`; a flight's last
beat stops a quarter of a beat short, at the restart of a next beat that
never comes). The numbers, IPOPT's history and both beats' states (the trim
beat's at about 60 instants, the annealed beat's as the flight saved them,
every 10 ms), with each beat's start and duration, go to
``eagle-trim.npz``, which :func:`workbench.viz.optimize.load_trim` reads
(its docstring lists the arrays).

The wall times depend on the machine and its load: the files record the
load average at the start.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "lessons" / "data" / "optimizers"
RUNS = OUT / "eagle-cruise-first-beat.json"
TRIM = OUT / "eagle-trim.npz"


def _provenance(extra: str = "") -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return f"made by scripts/make_lesson11_data.py at commit {commit}{extra} on {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, load average {load}"


def optimizers() -> None:
    from workbench.optimize import OPTIMIZERS
    from workbench.simulate import simulator
    from workbench.synthesis import first_beat_problem
    from workbench.viz.optimize import run_optimizers, save_runs

    note = _provenance()
    problem = first_beat_problem(simulator("eagle"), "eagle-cruise")

    def progress(name, k, value, best):
        if k % 100 == 0:
            print(f"  {name}: evaluation {k}, best E {best:.4g}", flush=True)

    runs = run_optimizers(problem, OPTIMIZERS, callback=progress)
    for name, r in runs.results.items():
        print(f"{name}: E {r.value_start:.4g} -> {r.value:.4g}, {len(r.history)} evaluations in {r.history.wall_times[-1]:.1f} s "
              f"(setup {runs.setup_seconds[name]:.1f} s), u_T {r.x[problem.names.index('uT')]:.3f} s, {r.status}", flush=True)
    print("wrote", save_runs(runs, RUNS, note))


def trim() -> None:
    import json

    import numpy

    from workbench.optimize.periodic import compare_with_annealed, trim_beat
    from workbench.results import as_flight, flight_segment
    from workbench.simulate import build

    import workbench

    note = _provenance(f" (the workbench imported from {Path(workbench.__file__).parent})")
    sim = build("eagle")
    flight_dir = ROOT / "lessons" / "data" / "flights" / "eagle-cruise"
    started = time.perf_counter()
    beat = trim_beat(sim)
    print(f"trim beat: {beat.status} after {beat.iterations} iterations in {time.perf_counter() - started:.0f} s; "
          f"{beat.frequency:.2f} Hz, {beat.power_per_kg:.1f} W/kg, periodicity defect {beat.periodicity_defect:.1e}", flush=True)
    print(f"  Pennycuick 1996: {beat.pennycuick_frequency:.2f} Hz; lift/weight {beat.lift_to_weight:.3f} (periodic), "
          f"{beat.bird_step_lift_to_weight:.3f} (bird's step), {beat.tethered_lift_to_weight:.3f} (tethered); "
          f"E {beat.E:.4g} as the first beat of {beat.scenario}", flush=True)
    flight = as_flight(flight_dir)
    comparison = compare_with_annealed(beat, flight, simulator=sim)
    for side in ("trim", "annealed"):
        c = comparison[side]
        print(f"  {side}: {c['frequency_hz']:.2f} Hz, first beat E {c['first_beat']['E']:.4g}, "
              f"{c['first_beat']['power_w_per_kg']:.1f} W/kg, lift/weight {c['first_beat']['lift_to_weight']:.3f}, "
              f"tethered {c['tethered_lift_to_weight']:.3f}", flush=True)
    index = int(comparison["annealed_beat"])
    start, duration = float(flight.beat_starts[index]), float(flight.beat_durations[index])
    annealed = flight_segment(flight.trajectory(), start, start + duration)
    rows = numpy.unique(numpy.linspace(0, len(beat.trajectory.times) - 1, 61).round().astype(int))
    numpy.savez_compressed(
        TRIM,
        format_version=2,
        note=note,
        summary=json.dumps(beat.summary()),
        comparison=json.dumps(comparison),
        names=numpy.array(beat.trajectory.names),
        trim_times=beat.trajectory.times[rows],
        trim_states=beat.trajectory.states[rows],
        trim_duration=beat.duration,
        annealed_label=f"annealed: eagle-cruise beat {index}",
        annealed_times=annealed.times - start,
        annealed_states=annealed.states,
        annealed_start=start,
        annealed_duration=duration,
        history_values=numpy.asarray(beat.history.values, dtype=float),
        history_wall_times=numpy.asarray(beat.history.wall_times, dtype=float),
    )
    print("wrote", TRIM)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # not choices=: Python 3.11's argparse checks an empty nargs="*" list against them and fails
    parser.add_argument("parts", nargs="*", metavar="{optimizers,trim}", help="default: both")
    args = parser.parse_args(argv)
    args.parts = args.parts or ["optimizers", "trim"]
    unknown = sorted(set(args.parts) - {"optimizers", "trim"})
    if unknown:
        parser.error(f"unknown part(s) {', '.join(unknown)}: choose from optimizers, trim")
    if "optimizers" in args.parts:
        optimizers()
    if "trim" in args.parts:
        trim()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
