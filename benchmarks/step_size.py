"""How far a larger step moves the flights (issue 13): one beat at step multiples, against a fine reference.

Printed figures, not a timed test (DESIGN.md)::

    python benchmarks/step_size.py                 # a table per bird
    python benchmarks/step_size.py --json          # one JSON object
    python benchmarks/step_size.py --birds eagle --beats 3 16 29

For each bird's shipped full flight (``lessons/data/flights/<bird>-full``)
and each chosen beat (default: a takeoff, a mid-flight and a landing beat),
the beat is flown from the flight's stored state at its start, with the
simulator of each configuration in :data:`CONFIGS` (the integrator and the
step, a multiple of the bird file's ``time_step_s``, Table 2's; and the
stable PD's ``pd_point``), and
compared at the beat's end with the reference: RK4 at a quarter of Table 2's
step, which converges to the same equations of motion (the semi-implicit
Euler's stable PD and RK4's explicit PD are two discretizations of one PD
law). Per configuration and beat: ``speed_error_m_per_s`` (|v - v_ref| at
the end, the figure to read; the end times differ by up to half a step, so
``position_error_m`` includes up to ``dt/2`` of travel), ``steps`` and
``wall_ms`` (the beat's rollout, compiled; a rough cost: one run, not the
fastest of several like ``benchmarks/step.py``). A configuration whose
simulation diverges says so. ``SynthesisSettings.time_step_multiple`` is the
synthesis's knob; the README's performance section has what it measured on
full paths.

JSON: ``{"load_average_start", "load_average_end", "reference": "rk4 x0.25",
"birds": {bird: {"time_step_s", "beats": {k: {"phase", "speed_m_per_s",
"configs": {name: {"speed_error_m_per_s", "position_error_m", "steps",
"wall_ms"} or {"diverged": message}}}}}}}``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from workbench import results
from workbench.errors import SimulationDiverged
from workbench.simulate import build

ROOT = Path(__file__).resolve().parents[1]
BIRDS = ("eagle", "raven", "sparrow")
#: (name, integrator, multiple of Table 2's step): what the synthesis runs (Euler x1), its opt-in x2, and RK4 x2.
#: (name, integrator, multiple of Table 2's step, options): what the synthesis runs (Euler x1), its opt-in x2 and x3,
#: stable PD at the step's midpoint (``pd_point=0.5``) and RK4 x2.
CONFIGS = (
    ("euler x1", "semi_implicit_euler", 1.0, {}),
    ("euler x2", "semi_implicit_euler", 2.0, {}),
    ("euler x3", "semi_implicit_euler", 3.0, {}),
    ("midpoint-pd x1", "semi_implicit_euler", 1.0, {"pd_point": 0.5}),
    ("midpoint-pd x2", "semi_implicit_euler", 2.0, {"pd_point": 0.5}),
    ("rk4 x2", "rk4", 2.0, {}),
)
REFERENCE = ("rk4 x0.25", "rk4", 0.25, {})


def default_beats(flight) -> list[int]:
    """A takeoff beat, the middle beat and the last-but-two beat (the landing's braking)."""
    n = len(flight.beat_params)
    return sorted({min(3, n - 1), n // 2, max(0, n - 3)})


def beat_errors(bird: str, beats=None) -> dict:
    flight = results.load(ROOT / "lessons" / "data" / "flights" / f"{bird}-full")
    dt = float(flight.summary["reference"]["time_step_s"])
    sims = {name: build(bird, mode="compiled", integrator=integrator, dt=dt * multiple, **options) for name, integrator, multiple, options in (REFERENCE, *CONFIGS)}
    times, states = np.asarray(flight.times), np.asarray(flight.states, dtype=float)
    schedule, starts, durations = flight.beats(), flight.beat_starts, flight.beat_durations
    beats = default_beats(flight) if beats is None else [int(k) for k in beats]
    out = {}
    for k in beats:
        i = int(np.argmin(np.abs(times - starts[k])))
        ends = {}
        for name, sim in sims.items():
            started = time.perf_counter()
            try:
                tr = sim.simulate(schedule[k], x0=states[i], t0=float(times[i]), duration=float(durations[k]))
            except SimulationDiverged as e:
                ends[name] = {"diverged": str(e)[:200]}
                continue
            ends[name] = {
                "position": np.asarray(tr.position)[-1], "velocity": np.asarray(tr.velocity)[-1],
                "steps": len(tr.times) - 1, "wall_ms": 1e3 * (time.perf_counter() - started),
            }  # fmt: skip
        ref = ends.pop(REFERENCE[0])
        configs = {}
        for name, end in ends.items():
            if "diverged" in end:
                configs[name] = end
                continue
            configs[name] = {
                "speed_error_m_per_s": float(np.linalg.norm(end["velocity"] - ref["velocity"])),
                "position_error_m": float(np.linalg.norm(end["position"] - ref["position"])),
                "steps": end["steps"], "wall_ms": end["wall_ms"],
            }  # fmt: skip
        phase = "takeoff" if k < len(schedule) // 4 else "landing" if k >= len(schedule) - 4 else "mid-flight"
        out[str(k)] = {"phase": phase, "speed_m_per_s": float(np.linalg.norm(np.asarray(flight.velocity)[i])), "configs": configs}
    return {"time_step_s": dt, "beats": out}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--birds", nargs="*", default=list(BIRDS))
    parser.add_argument("--beats", nargs="*", type=int, default=None, help="beat indices of the full flight (default: takeoff, middle, landing)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")  # compilation notes
    out = {"load_average_start": list(os.getloadavg()), "reference": REFERENCE[0], "birds": {}}
    for bird in args.birds:
        out["birds"][bird] = beat_errors(bird, args.beats)
    out["load_average_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    for bird, r in out["birds"].items():
        print(f"{bird}-full, Table 2's step {r['time_step_s'] * 1e3:g} ms; |v - v_ref| at the beat's end (m/s), against {REFERENCE[0]}:")
        names = [c[0] for c in CONFIGS]
        print("beat | phase | speed (m/s) | " + " | ".join(names))
        for k, b in r["beats"].items():
            cells = [f"{b['configs'][n]['speed_error_m_per_s']:.3f} ({b['configs'][n]['steps']} steps)" if "diverged" not in b["configs"][n] else "diverged" for n in names]
            print(f"{k} | {b['phase']} | {b['speed_m_per_s']:.2f} | " + " | ".join(cells))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
