"""Does the flight look like a bird's? Issue 12's goals over scenarios and seeds (``results.fidelity_goals``).

    python benchmarks/fidelity.py eagle-cruise eagle-perch --seeds 0 1 2
    python benchmarks/fidelity.py eagle-perch --f-ref-scale 0.7 1 1.3       # does f follow the file's reference?
    python benchmarks/fidelity.py raven-landing --weight w_v=100 --iterations 300
    python benchmarks/fidelity.py eagle-full --json > fidelity.jsonl
    python benchmarks/fidelity.py eagle-cruise raven-cruise --extra-drag    # with the induced and body drag
    python benchmarks/fidelity.py eagle-perch --power-weight 10             # E plus a mechanical power term
    python benchmarks/fidelity.py eagle-landing --flare --seeds 0 1 2       # Appendix B braking toward the path's speed
    python benchmarks/fidelity.py raven-full --flare --braking-speed-weight 10  # and w_v ten times where the path brakes
    python benchmarks/fidelity.py raven-full --flare --braking-speed-weight 10 --braking-lookahead 1  # judged a period further there

Each run is a real synthesis (the paper's E unless ``--weight`` replaces
weights, 1000 iterations per beat, both cores); a scenario takes 1-6 minutes
on this 2-core machine. Per run it prints the goals, each with its number
and ``ok`` / ``MISS`` (``-`` where the goal does not apply to that path),
then one line per goal: how many runs met it. ``--f-ref-scale`` scales the
bird file's reference wingbeat frequency (which sets the default beat's
duration and the search's duration bounds, 0.5-1.5 periods): issue 12 asks
that ±30 % move the cruise frequency by at most 10 %. ``--json`` prints one
JSON object per run instead (the summary's figures and the goals).
``--extra-drag`` flies each bird with Pennycuick's induced and body drag
(``Bird.with_extra_drag()``, :mod:`workbench.extra_drag`), beyond the paper;
``--power-weight`` adds the power term (``SynthesisSettings.power_weight``),
``--flare`` Appendix B's braking toward the path's speed
(``SynthesisSettings.flare``), ``--braking-speed-weight K`` w_v times K
where the path brakes (``SynthesisSettings.braking_speed_weight``), ``--braking-lookahead L``
each candidate judged L of its own periods past its end there (``SynthesisSettings.braking_lookahead``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from workbench import results, synthesis
from workbench.birds import load_bird
from workbench.path import load_scenario
from workbench.simulate import build


def _bird(scenario, scale: float, extra_drag: bool = False):
    bird = load_bird(scenario.bird)
    bird = bird.with_extra_drag() if extra_drag else bird
    if scale == 1.0:
        return bird
    reference = dataclasses.replace(bird.reference, wingbeat_frequency=scale * bird.reference.wingbeat_frequency)
    return dataclasses.replace(bird, reference=reference)


def run(name: str, seed: int, scale: float, iterations: int, weights: dict | None, extra_drag: bool = False, power_weight: float = 0.0, flare: bool = False, braking_speed_weight: float = 1.0,
        braking_lookahead: float = 0.0) -> dict:
    scenario = load_scenario(name)
    bird = _bird(scenario, scale, extra_drag)
    started = time.perf_counter()
    result = synthesis.synthesize(bird, scenario, iterations=iterations, seed=seed, weights=weights, power_weight=power_weight, flare=flare, braking_speed_weight=braking_speed_weight,
                                   braking_lookahead=braking_lookahead, simulator=build(bird))
    summary = result.summary()
    goals = results.fidelity_goals(summary)
    return {
        "scenario": name, "seed": seed, "f_ref_scale": scale, "f_ref_hz": float(bird.reference.wingbeat_frequency),
        "iterations": iterations, "weights": weights, "extra_drag": extra_drag, "power_weight": power_weight, "flare": flare, "braking_speed_weight": braking_speed_weight, "braking_lookahead": braking_lookahead, "wall_s": round(time.perf_counter() - started, 1),
        "cruise_wingbeat_frequency_hz": summary["cruise_wingbeat_frequency_hz"], "pennycuick_1996_hz": summary["reference"]["pennycuick_1996_hz"],
        "frequencies_hz": [round(float(f), 3) for f in result.frequencies()],
        "goals": [g._asdict() for g in goals],
    }  # fmt: skip


def _mark(goal) -> str:
    return "-" if goal["met"] is None else "ok" if goal["met"] else "MISS"


def _value(goal) -> str:
    v = goal["value"]
    return "n/a" if v is None else f"{v:.3g}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenarios", nargs="+")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--f-ref-scale", type=float, nargs="+", default=[1.0], metavar="X")
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--weight", action="append", default=[], metavar="w_x=VALUE", help="replace an objective weight (as workbench fly)")
    parser.add_argument("--power-weight", type=float, default=0.0, metavar="W_P", help="the power term's weight (as workbench fly)")
    parser.add_argument("--extra-drag", action="store_true", help="add Pennycuick's induced and body drag (workbench.extra_drag)")
    parser.add_argument("--flare", action="store_true", help="Appendix B's braking toward the path's speed (as workbench fly)")
    parser.add_argument("--braking-speed-weight", type=float, default=1.0, metavar="K", help="w_v times K where the path brakes (as workbench fly)")
    parser.add_argument("--braking-lookahead", type=float, default=0.0, metavar="L", help="judge candidates L periods past their end where the path brakes (as workbench fly)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    weights = None
    if args.weight:
        try:
            weights = {k.strip(): float(v) for k, v in (w.split("=", 1) for w in args.weight)}
        except ValueError:
            parser.error(f"--weight takes w_x=VALUE, got {args.weight}")
    runs = []
    for name in args.scenarios:
        for scale in args.f_ref_scale:
            for seed in args.seeds:
                r = run(name, seed, scale, args.iterations, weights, args.extra_drag, args.power_weight, args.flare, args.braking_speed_weight,
                        args.braking_lookahead)
                runs.append(r)
                if args.json:
                    print(json.dumps(r), flush=True)
                    continue
                f, f_p = r["cruise_wingbeat_frequency_hz"], r["pennycuick_1996_hz"]
                print(f"{name}, seed {seed}, f_ref {r['f_ref_hz']:.3g} Hz: cruise {f:.2f} Hz (Pennycuick {f_p:.2f}), {r['wall_s']:.0f} s", flush=True)
                for g in r["goals"]:
                    print(f"    {_mark(g):4s} {g['name']:36s} {_value(g):>8s}   ({g['target']})", flush=True)
    if not args.json and len(runs) > 1:
        print("goals met (of the runs they apply to):")
        for i, g in enumerate(runs[0]["goals"]):
            applies = [r["goals"][i]["met"] for r in runs if r["goals"][i]["met"] is not None]
            print(f"    {g['name']:36s} {sum(applies)} of {len(applies)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
