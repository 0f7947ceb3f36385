"""Why the full paths' beats flap fast: one beat judged again at fixed wingbeat frequencies (issue 12).

    python benchmarks/frequency_terms.py                        # the first cruise beat of each bird's full path
    python benchmarks/frequency_terms.py --birds eagle --beat 27 --factors 1 1.2
    python benchmarks/frequency_terms.py --json

For each bird it flies ``<bird>-full`` as the shipped flight was flown (seed
0, 1000 iterations per beat, Table 2's step) up to the beat, takes the
:class:`workbench.synthesis.BeatProblem` the synthesis chooses that beat on
(the ``beat_start`` progress event), and anneals it again with the same
budget and seed: once as the synthesis does (every parameter free), and once
per factor with the duration u_T held at 1 / (factor × Pennycuick 1996's
frequency), clipped to the search's duration bounds, from two starts (the
previous beat, and the same with its dihedral stroke widened so that the
Strouhal number is kept; the lower E is kept). Per run it prints E of
§5.1, its six weighted terms, the beat's mean positive joint power
(:func:`workbench.results.positive_joint_work`), and the speed error and the
distance from the path at the beat's end: which terms make a slower beat
lose. The default beat is the first cruise beat of the shipped flight
(:func:`workbench.results.cruise_beats`); ``--beat`` picks another.

A few minutes on this 2-core machine (the flight up to the beat, then a
thousand candidates per row). ``--iterations`` sets both budgets (the flight
up to the beat then differs from the shipped one).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from workbench import results, synthesis
from workbench.objective import TERMS
from workbench.path import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BIRDS = ("eagle", "raven", "sparrow")
FACTORS = (1.0, 1.4, 2.0)


class _Stop(Exception):
    """Raised by the progress callback once it holds the beat's problem."""


def first_cruise_beat(bird: str) -> int:
    """The first cruise beat of the shipped ``<bird>-full`` flight (its summary's beats, the path's level, straight, fast stretch)."""
    summary = json.loads((ROOT / "lessons" / "data" / "flights" / f"{bird}-full" / "summary.json").read_text())
    beats = [SimpleNamespace(s=b["s_m"]) for b in summary["per_beat"]]
    cruise = np.flatnonzero(results.cruise_beats(load_scenario(f"{bird}-full").path, beats))
    return int(cruise[0]) if cruise.size else 0


def beat_problem(bird: str, beat: int, iterations: int) -> synthesis.BeatProblem:
    """The problem beat ``beat`` of ``<bird>-full`` is chosen on, flying the beats before it (seed 0)."""
    held = {}

    def progress(event, **info):
        if event == "beat_start" and info["index"] == beat:
            held["problem"] = info["problem"]
            raise _Stop

    try:
        synthesis.synthesize(bird, f"{bird}-full", iterations=iterations, seed=0, progress=progress)
    except _Stop:
        return held["problem"]
    raise SystemExit(f"{bird}-full ended before beat {beat}")


def judged(problem: synthesis.BeatProblem, x) -> dict:
    """E, its weighted terms, the joint power and the state at the end of candidate ``x``'s beat."""
    trajectory = problem.simulate(x)
    evaluation = problem.evaluate(x, trajectory=trajectory)
    end = trajectory.states[-1][:3]
    s = float(problem.route.closest(end, s_hint=problem.s_start, window=problem.window))
    power = float(results.positive_joint_work(trajectory).sum()) / float(trajectory.times[-1] - trajectory.times[0])
    return {
        "frequency_hz": 1.0 / float(x[problem.names.index("uT")]),
        "E": float(evaluation.total),
        "weighted_terms": {k: float(evaluation.weighted[k]) for k in TERMS},
        "joint_power_w": power,
        "speed_error_m_per_s": float(np.linalg.norm(trajectory.velocity[-1]) - problem.route.speed(s)),
        "deviation_m": float(np.linalg.norm(end - np.asarray(problem.route.point(s), dtype=float))),
    }


def widened(problem: synthesis.BeatProblem, x, duration: float) -> np.ndarray:
    """``x`` at another duration with its dihedral stroke (u1) widened about its middle by the same ratio.

    The wing tips then sweep at about the same speed, so the Strouhal number
    and the flow's angle at the wing are kept, and the twists (u3, u4) that
    set the angle of attack stay as they are.
    """
    names, x = problem.names, np.array(x, dtype=float)
    ratio = duration / x[names.index("uT")]
    for i, name in enumerate(names):
        if name.startswith("u1_d"):  # u1_d, or u1_d_left / u1_d_right; its pair is the same name with _u
            j = names.index(name.replace("_d", "_u", 1))
            middle = 0.5 * (x[i] + x[j])
            x[i], x[j] = middle + ratio * (x[i] - middle), middle + ratio * (x[j] - middle)
    x[names.index("uT")] = duration
    return np.clip(x, problem.lower, problem.upper)


def rows(problem: synthesis.BeatProblem, beat: int, factors, iterations: int, pennycuick_hz: float) -> list[dict]:
    """The beat annealed free, then with u_T held at each factor times Pennycuick's frequency.

    A held beat anneals from two starts, the previous beat at the held
    duration and the same with its dihedral stroke widened (:func:`widened`), and
    keeps the lower E: from the previous beat alone a slower beat starts
    with a stroke too short for it, and one start undersells it.
    """
    optimizer = synthesis.SynthesisSettings(iterations=iterations).make_optimizer()
    i = problem.names.index("uT")
    out = []
    for factor in (None, *factors):
        if factor is None:
            result = optimizer.optimize(problem, seed=np.random.SeedSequence([0, beat]))
        else:  # u_T held: its bounds closed on the one value
            duration = float(np.clip(1.0 / (factor * pennycuick_hz), problem.lower[i], problem.upper[i]))
            lower, upper = problem.lower.copy(), problem.upper.copy()
            lower[i] = upper[i] = duration
            starts = (np.where(np.arange(len(lower)) == i, duration, problem.x_start), widened(problem, problem.x_start, duration))
            held = [dataclasses.replace(problem, lower=lower, upper=upper, x_start=start) for start in starts]
            result = min((optimizer.optimize(h, seed=np.random.SeedSequence([0, beat])) for h in held), key=lambda r: r.value)
        out.append({"u_T": "free" if factor is None else f"{factor:g} x Pennycuick"} | judged(problem, result.x))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--birds", nargs="+", default=list(BIRDS), choices=BIRDS)
    parser.add_argument("--beat", type=int, default=None, help="the beat of <bird>-full (default its first cruise beat)")
    parser.add_argument("--factors", nargs="+", type=float, default=list(FACTORS), help="frequencies to hold, times Pennycuick 1996's")
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    args = parser.parse_args(argv)
    report = {"load_average_start": list(os.getloadavg()), "birds": {}}
    for bird in args.birds:
        started = time.perf_counter()
        beat = first_cruise_beat(bird) if args.beat is None else args.beat
        problem = beat_problem(bird, beat, args.iterations)
        m, b, S = (float(v) for v in (problem.bird.mass, problem.bird.reference.span, problem.bird.reference.wing_area))
        pennycuick = synthesis.pennycuick_frequency(m, b, S)
        table = rows(problem, beat, args.factors, args.iterations, pennycuick)
        report["birds"][bird] = {"beat": beat, "t_s": float(problem.T), "pennycuick_1996_hz": pennycuick, "rows": table, "wall_s": time.perf_counter() - started}
        if not args.json:
            print(f"\n{bird}-full beat {beat} (t = {problem.T:.2f} s; Pennycuick 1996: {pennycuick:.2f} Hz; {time.perf_counter() - started:.0f} s)")
            print(f"{'u_T':>20} {'f (Hz)':>7} {'E':>8} " + " ".join(f"{'w' + t:>7}" for t in TERMS) + f" {'P (W)':>7} {'dv (m/s)':>9} {'dev (m)':>8}")
            for r in table:
                terms = " ".join(f"{v:7.2f}" for v in r["weighted_terms"].values())
                print(f"{r['u_T']:>20} {r['frequency_hz']:7.2f} {r['E']:8.2f} {terms} {r['joint_power_w']:7.1f} {r['speed_error_m_per_s']:+9.2f} {r['deviation_m']:8.2f}")
    report["load_average_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
