"""Synthesis speed (§5.2, §6, Table 2): one annealed wingbeat per bird, and full paths beside the paper.

    python benchmarks/synthesis.py                 # one beat of 1000 iterations per bird, 1 and 2 workers
    python benchmarks/synthesis.py --full          # also every bird's full path (minutes each)
    python benchmarks/synthesis.py --full --json --no-beat   # only the full paths, one JSON object
    python benchmarks/synthesis.py --full --json --iterations 50 --birds eagle   # a short try
    python benchmarks/synthesis.py --shipped       # the full paths' figures from lessons/data/flights/
    python benchmarks/synthesis.py --full --json --no-beat --time-step-multiple 2   # at twice Table 2's step

Flags: ``--iterations N`` annealing iterations per beat (default 1000, as
Table 2's runs; the speed-ups beside the paper mean something only then);
``--birds`` which birds; ``--time-step-multiple M`` the full paths'
simulator steps at M times the bird file's step (default: the synthesis's,
:data:`workbench.synthesis.TIME_STEP_MULTIPLE`); ``--workers`` candidates at once in the full paths
(default 2, the synthesis's default); ``--no-beat`` skips the one-beat
section; ``--json`` prints one JSON object instead of tables:
``{"load_average_start", "load_average_end", "cpus", "iterations",
"one_beat": {bird: ...}, "full": {bird: {"wall_time_s", "cpu_time_s",
"cpu_per_wall", "speedup_vs_table2", "max_deviation_m",
"final_speed_error_m_per_s", "evaluations", ...}}, "shipped": {...}}``
(``evaluations``: the simulations annealing made over the path, the
speculative ones included; a candidate already judged from its point is
not simulated again, :mod:`workbench.anneal`). ``cpu_time_s`` is
the process's CPU time (all threads) over the run: ``cpu_per_wall`` near 2
means both cores were busy.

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


def full_path(bird: str, iterations: int, workers: int = 2, time_step_multiple: float | None = None) -> dict:
    """Fly ``<bird>-full`` now: its summary's figures, wall and CPU time beside Table 2's optimization time."""
    settings = synthesis.SynthesisSettings(iterations=iterations, workers=workers, time_step_multiple=time_step_multiple)
    sim = synthesis.synthesis_simulator(bird, settings)  # compiled (or found in the cache) before the clock starts
    synthesis.first_beat_problem(sim, f"{bird}-full")._candidate_objective  # so is the candidate objective (CandidateModel)
    load = os.getloadavg()
    start, cpu = time.perf_counter(), time.process_time()
    r = synthesis.synthesize(bird, f"{bird}-full", settings, simulator=sim)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    row = _figures(r.summary(), wall)
    row.update(iterations=iterations, workers=workers, time_step_s=sim.dt, time_step_multiple=r.settings.time_step_multiple, cpu_time_s=cpu, cpu_per_wall=cpu / wall, load_average_start=list(load), load_average_end=list(os.getloadavg()))
    return row


def _figures(s: dict, wall: float | None = None) -> dict:
    wall = s["wall_time_s"] if wall is None else wall
    paper_s = s["reference"]["paper_optimization_time_min"] * 60
    return {
        "scenario": s["scenario"],
        "status": s["status"],
        "beats": s["beats"],
        "flight_s": s["flight_time_s"],
        "final_deviation_m": s["final_deviation_m"],
        "max_deviation_m": s["max_deviation_m"],
        "rms_speed_error_m_s": s["rms_speed_error_m_per_s"],
        "final_speed_error_m_per_s": s["final_speed_error_m_per_s"],
        "cruise_hz": s["cruise_wingbeat_frequency_hz"],
        "pennycuick_hz": s["reference"]["pennycuick_1996_hz"],
        "wall_time_s": wall,
        "wall_min": wall / 60,
        "paper_min": s["reference"]["paper_optimization_time_min"],
        "speedup_vs_table2": paper_s / wall,
        # the simulations annealing made, speculative ones included (a candidate already judged from its point is not simulated again)
        "evaluations": int(sum(b["evaluations"] for b in s["per_beat"])),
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
    parser.add_argument("--workers", type=int, default=2, help="candidates at once in the full paths (default 2)")
    parser.add_argument("--time-step-multiple", type=float, default=None, help="the full paths' step, times the bird file's (default: the synthesis's)")
    parser.add_argument("--no-beat", action="store_true", help="skip the one-beat section")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error("--iterations must be at least 1")
    out = {"load_average_start": list(os.getloadavg()), "cpus": os.cpu_count(), "iterations": args.iterations}
    say = (lambda *a: None) if args.json else print
    say(f"load average at start: {out['load_average_start'][0]:.2f}; {out['cpus']} cores\n")
    if not args.no_beat:
        out["one_beat"] = {b: one_beat(b, args.iterations) for b in args.birds}
        say(f"one annealed wingbeat ({args.iterations} iterations, the bird's cruise path):")
        if not args.json:
            _table(list(out["one_beat"].values()))
    if args.full:
        out["full"] = {}
        for b in args.birds:
            out["full"][b] = full_path(b, args.iterations, args.workers, args.time_step_multiple)
        say(f"full paths (synthesized now, {args.iterations} iterations per beat):")
        if not args.json:
            _table([{k: v for k, v in r.items() if not k.startswith("load")} for r in out["full"].values()])
    if args.shipped:
        out["shipped"] = {}
        for b in args.birds:
            f = ROOT / "lessons" / "data" / "flights" / f"{b}-full" / "summary.json"
            if f.is_file():
                out["shipped"][b] = _figures(json.loads(f.read_text()))
        say("full paths (shipped results, lessons/data/flights/):")
        if not args.json:
            _table(list(out["shipped"].values()))
    out["load_average_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"load average at end: {out['load_average_end'][0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
