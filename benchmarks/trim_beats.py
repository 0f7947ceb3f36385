"""Trim wingbeats (issue 11): each bird's periodic cruise beat by multiple shooting and IPOPT, beside the annealed cruise beats.

    python benchmarks/trim_beats.py                           # the three birds, torque objective (tens of minutes each)
    python benchmarks/trim_beats.py --birds eagle --objective work
    python benchmarks/trim_beats.py --json > trim.json        # the whole comparison as JSON
    python benchmarks/trim_beats.py --table trim.json         # the table of a saved run

For each bird (:func:`workbench.optimize.periodic.trim_beat`): how IPOPT
ended and in how long; the trim beat's frequency beside Pennycuick 1996's,
the reference frequency and the annealed cruise beats' (the cruise beat of
``<bird>-full``, and of ``eagle-cruise``, from ``lessons/data/flights/``);
the mean positive joint power (W/kg); lift/weight (the periodic flight, the
same beat at the bird's own step, and held level in the stream); the exact
E of §5.1 as the first beat of ``<bird>-cruise``, the annealed beats'
measure (:func:`workbench.optimize.periodic.compare_with_annealed`). The
machine's load moves the times by tens of percent.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from workbench.optimize.periodic import OBJECTIVES, compare_with_annealed, trim_beat
from workbench.simulate import build

ROOT = Path(__file__).resolve().parents[1]
FLIGHTS = ROOT / "lessons" / "data" / "flights"
BIRDS = ("eagle", "raven", "sparrow")


def flights_of(bird: str) -> list[Path]:
    """The shipped flights with a cruise stretch: ``<bird>-full`` and ``<bird>-cruise`` where they exist."""
    return [FLIGHTS / f"{bird}-{kind}" for kind in ("full", "cruise") if (FLIGHTS / f"{bird}-{kind}" / "summary.json").is_file()]


def one_bird(bird: str, args) -> dict:
    sim = build(bird)
    trim = trim_beat(sim, objective=args.objective, knots=args.knots, steps=args.steps, max_iter=args.max_iter, max_wall_time=args.max_wall_time, verbose=args.verbose)
    return {"trim": trim.summary(), "comparisons": [compare_with_annealed(trim, f, simulator=sim) for f in flights_of(bird)]}


def rows(result: dict) -> list[dict]:
    t = result["trim"]
    out = [
        {
            "bird": t["bird"],
            "beat": f"trim ({t['objective']})",
            "ipopt": f"{t['ipopt_status']} ({t['iterations']} it, {t['wall_time_s'] / 60:.1f} min)",
            "f_hz": t["frequency_hz"],
            "pennycuick_hz": t["pennycuick_1996_hz"],
            "P_w_per_kg": t["power_w_per_kg"],
            "L/W_flight": t["lift_to_weight"],
            "L/W_bird_step": t["bird_step_lift_to_weight"],
            "L/W_tethered": t["tethered_lift_to_weight"],
            "E": t["E"],
        }
    ]
    for c in result["comparisons"]:
        a = c["annealed"]
        out.append(
            {
                "bird": t["bird"],
                "beat": f"annealed {c['flight']}[{c['annealed_beat']}]",
                "ipopt": "-",
                "f_hz": a["frequency_hz"],
                "pennycuick_hz": c["pennycuick_1996_hz"],
                "P_w_per_kg": a["in_flight"]["power_w_per_kg"],
                "L/W_flight": a["in_flight"]["lift_to_weight"],
                "L/W_bird_step": math.nan,
                "L/W_tethered": a["tethered_lift_to_weight"],
                "E": a["first_beat"]["E"],
            }
        )
    return out


def table(all_rows: list[dict]) -> str:
    keys = list(all_rows[0])
    cell = lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)
    lines = [" | ".join(keys)] + [" | ".join(cell(r[k]) for k in keys) for r in all_rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--birds", nargs="*", default=list(BIRDS), choices=BIRDS)
    parser.add_argument("--objective", default="torque", choices=OBJECTIVES)
    parser.add_argument("--knots", type=int, default=4)
    parser.add_argument("--steps", type=int, default=None, help="steps per beat (default: the bird's Table 2 step)")
    parser.add_argument("--max-iter", type=int, default=500)
    parser.add_argument("--max-wall-time", type=float, default=3600.0, help="IPOPT's limit per bird, s")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    parser.add_argument("--table", metavar="FILE", help="print the table of a run saved with --json (no solving)")
    parser.add_argument("--verbose", action="store_true", help="IPOPT's iteration log on stdout (not with --json)")
    args = parser.parse_args(argv)
    if args.table:
        saved = json.loads(Path(args.table).read_text())
        load, cores, results = saved["load_average"], saved["cores"], saved["birds"]
    else:
        load, cores = os.getloadavg()[0], os.cpu_count()
        results = [one_bird(b, args) for b in args.birds]
    if args.json:
        json.dump({"load_average": load, "cores": cores, "birds": results}, sys.stdout, indent=1)
        print()
        return 0
    print(f"load average at start: {load:.2f}; {cores} cores\n")
    print("P: mean positive joint power. L/W: lift/weight in the beat's own flight (the trim's periodic one; the annealed")
    print("beat where the synthesis flew it, from the file's samples), the trim beat at the bird's own step, held level.")
    print("E: the exact E of §5.1 as the first beat of <bird>-cruise.\n")
    print(table([r for res in results for r in rows(res)]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
