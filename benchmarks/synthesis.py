"""Synthesis speed (§5.2, §6, Table 2): one annealed wingbeat per bird, and full paths beside the paper.

    python benchmarks/synthesis.py                 # one beat of 1000 iterations per bird, 1 and 2 workers
    python benchmarks/synthesis.py --full          # also every bird's full path (minutes each)
    python benchmarks/synthesis.py --shipped       # the full paths' figures from lessons/data/flights/

The paper's optimization times (Table 2: eagle 218, raven 232, sparrow 324
min on a 2.8 GHz Pentium 4) are for the full paths; the target here is
<= 10 min per bird on a 2-core machine (goal: 2 min). The machine's speed
moves by tens of percent with its load: compare figures from one run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path


from workbench import synthesis
from workbench.birds import load_bird
from workbench.simulate import build

ROOT = Path(__file__).resolve().parents[1]
BIRDS = ("eagle", "raven", "sparrow")


def one_beat(bird: str, iterations: int) -> dict:
    sim = build(load_bird(bird))
    out = {}
    for workers in (1, 2):
        start = time.perf_counter()
        r = synthesis.synthesize(bird, f"{bird}-cruise", iterations=iterations, max_beats=1, workers=workers, simulator=sim)
        out[workers] = (time.perf_counter() - start, r)
    same = out[1][1].trajectory.states.tobytes() == out[2][1].trajectory.states.tobytes()
    beat = out[2][1].beats[0]
    steps = int(round((beat.start + beat.duration - beat.restart) / sim.dt))
    return {
        "bird": bird,
        "steps_per_candidate": steps,
        "s_1_worker": out[1][0],
        "s_2_workers": out[2][0],
        "ms_per_candidate_1_worker": 1e3 * out[1][0] / (iterations + 2),
        "speedup": out[1][0] / out[2][0],
        "acceptance": beat.acceptance_rate,
        "identical": same,
    }


def full_path(bird: str, iterations: int) -> dict:
    start = time.perf_counter()
    r = synthesis.synthesize(bird, f"{bird}-full", iterations=iterations, simulator=build(load_bird(bird)))
    wall = time.perf_counter() - start
    return _figures(r.summary(), wall)


def _figures(s: dict, wall: float | None = None) -> dict:
    wall = s["wall_time_s"] if wall is None else wall
    return {
        "scenario": s["scenario"],
        "status": s["status"],
        "beats": s["beats"],
        "flight_s": s["flight_time_s"],
        "final_deviation_m": s["final_deviation_m"],
        "max_deviation_m": s["max_deviation_m"],
        "rms_speed_error_m_s": s["rms_speed_error_m_per_s"],
        "cruise_hz": s["cruise_wingbeat_frequency_hz"],
        "pennycuick_hz": s["reference"]["pennycuick_1996_hz"],
        "wall_min": wall / 60,
        "paper_min": s["reference"]["paper_optimization_time_min"],
        "speedup_vs_paper": s["reference"]["paper_optimization_time_min"] * 60 / wall,
    }


def _table(rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys))
    print()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--full", action="store_true", help="synthesize every bird's full path (minutes each)")
    parser.add_argument("--shipped", action="store_true", help="print the shipped full paths' figures")
    parser.add_argument("--birds", nargs="*", default=list(BIRDS))
    args = parser.parse_args(argv)
    print(f"load average at start: {os.getloadavg()[0]:.2f}; {os.cpu_count()} cores\n")
    print(f"one annealed wingbeat ({args.iterations} iterations, the bird's cruise path):")
    _table([one_beat(b, args.iterations) for b in args.birds])
    if args.full:
        print("full paths (synthesized now):")
        _table([full_path(b, args.iterations) for b in args.birds])
    if args.shipped:
        rows = []
        for b in args.birds:
            f = ROOT / "lessons" / "data" / "flights" / f"{b}-full" / "summary.json"
            if f.is_file():
                rows.append(_figures(json.loads(f.read_text())))
        print("full paths (shipped results, lessons/data/flights/):")
        _table(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
