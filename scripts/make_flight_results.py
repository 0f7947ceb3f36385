"""Regenerate the flight results shipped with lesson 10 (``lessons/data/flights/<scenario>/``).

    python scripts/make_flight_results.py                   # every shipped scenario, 1000 iterations
    python scripts/make_flight_results.py eagle-full --iterations 300

Each run is a real synthesis (:func:`workbench.synthesis.synthesize`, seed 0,
both cores); the files keep the states at 100 Hz in single precision, the
per-feather forces at 25 Hz and the annealing history of every beat (E,
accepted, temperature), so they stay small enough to commit. A run's
checkpoints go to ``results/shipping/<scenario>`` so an interrupted
regeneration resumes (``--resume``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from workbench import synthesis
from workbench.path import load_scenario

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "lessons" / "data" / "flights"
SHIPPED = ("eagle-full", "raven-full", "sparrow-full", "eagle-gust", "eagle-takeoff", "raven-takeoff", "eagle-turn-left", "eagle-landing", "eagle-cruise")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenarios", nargs="*", default=list(SHIPPED))
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args(argv)
    sims = {}
    for name in args.scenarios:
        scenario = load_scenario(name)
        sim = sims.setdefault(scenario.bird, synthesis.synthesis_simulator(scenario.bird))  # the synthesis's default step
        work = ROOT / "results" / "shipping" / name
        started = time.perf_counter()

        def progress(event, **info):
            if event == "beat_end":
                r = info["record"]
                print(f"  {name} beat {r.index}: E {r.value:.4g}, off the path {r.deviation:.2f} m ({r.wall_time:.1f} s)", flush=True)

        result = synthesis.synthesize(
            scenario.bird, scenario, iterations=args.iterations, seed=args.seed, out=work, resume=args.resume and (work / "checkpoint.npz").exists(), simulator=sim, progress=progress
        )
        every = max(1, int(round(0.01 / sim.dt)))
        result.save(OUT / name, every=every, feather_forces_every=max(1, int(round(0.04 / sim.dt))), simulator=sim, history_terms=False, single=True)
        s = result.summary()
        print(
            f"{name}: {s['status']}, {s['beats']} beats, {s['flight_time_s']:.2f} s flown in {time.perf_counter() - started:.0f} s; "
            f"final deviation {s['final_deviation_m']:.2f} m, cruise {s['cruise_wingbeat_frequency_hz']:.2f} Hz",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
