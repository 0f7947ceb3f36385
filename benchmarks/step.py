"""µs per simulation step per bird: numpy, interpreted, compiled, beside Pinocchio's ``aba``.

Printed figures, not a timed test (DESIGN.md)::

    python benchmarks/step.py            # a table
    python benchmarks/step.py --json     # one JSON object (issue 13's yardstick)
    python benchmarks/step.py --birds eagle --repeat 9
    python benchmarks/step.py --json --clock cpu   # thread CPU time: on a machine other jobs load

Pinocchio (``pip install pin``) runs ``aba`` on the same tree
(``to_pinocchio`` imported from tests/test_dynamics.py) with the same
external forces argument, in the same process, right after the bird's
compiled step: ``ratio_to_pinocchio`` compares two figures of one run, which
is what to compare between runs (timings move by tens of percent with the
machine's load; the load average is printed beside them).

JSON: ``{"load_average_start": [1, 5, 15 min], "load_average_end": [...],
"cpus": n, "clock": "wall" or "cpu", "birds": {name: {"step_us", "pinocchio_aba_us",
"ratio_to_pinocchio", "feather_kernel", "casadi_kernel_step_us",
"casadi_kernel_ratio_to_pinocchio", "numpy_step_us", "interpreted_step_us",
"steps_per_beat", "beat_ms", "compile_s", "aerodynamics"}},
"eagle_400_steps_ms": ...}``. ``step_us`` is the compiled step with the
feathers (the default beat's rollout divided by its steps, fastest of
``--repeat`` beats in each of :data:`ROUNDS` rounds alternating with
Pinocchio's timing, which is the fastest of 5 x 5000 calls a round), with
the hand-written C feather kernel (:mod:`workbench.feather_kernel`) where
it compiles; ``casadi_kernel_step_us`` is the same step with the CasADi
kernel (the step before issue 13's kernel), timed in the same rounds.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the Pinocchio tree builder of the dynamics tests

from workbench.birds import available_birds  # noqa: E402
from workbench.feathers import build_feathers  # noqa: E402
from workbench.simulate import build  # noqa: E402
from workbench.skeleton import build_skeleton  # noqa: E402
from workbench.wingbeat import targets  # noqa: E402
from test_dynamics import to_pinocchio  # noqa: E402


CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
"""``--clock``: wall time, or this thread's CPU time (what a step costs when other jobs share the cores)."""

_clock = CLOCKS["wall"]


def best(fn, repeat=5):
    """The fastest of ``repeat`` timed calls of ``fn`` (s): the least disturbed by other jobs."""
    times = []
    for _ in range(repeat):
        t = _clock()
        fn()
        times.append(_clock() - t)
    return min(times)


ROUNDS = 3
"""Alternations of the compiled step's and Pinocchio's timings per bird."""


def pinocchio_us(sk, x, repeat=5):
    """µs per ``pinocchio.aba`` call from Python on the bird's tree (NaN without Pinocchio)."""
    try:
        import pinocchio as pin
    except ImportError:
        return float("nan")
    model = to_pinocchio(pin, sk.tree)
    data = model.createData()
    q, v = x[:21].copy(), x[21:41].copy()
    tau = numpy.zeros(20)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    n = 5000

    def run():
        for _ in range(n):
            pin.aba(model, data, q, v, tau, fext)

    return best(run, repeat) / n * 1e6


def measure(name: str, cache: Path, repeat: int = 10) -> dict:
    """One bird's figures (µs per step on each evaluator, Pinocchio's ``aba``, their ratio)."""
    sk = build_skeleton(name)
    fm = build_feathers(sk.bird, sk)
    beat = sk.bird.default_wingbeat()
    t = time.perf_counter()
    comp = build(sk, feathers=fm, mode="compiled", cache_dir=cache)
    compile_s = time.perf_counter() - t
    casadi_kernel = build(sk, feathers=fm, mode="compiled", cache_dir=cache, feather_kernel="casadi")
    interp = build(sk, feathers=fm, mode="interpreted")
    npy = build(sk, feathers=fm, mode="numpy")
    x0 = comp.initial_state(angles=targets(beat, 0.0, sk.bird.limits).q)
    steps = int(round(float(beat.duration) / comp.dt))
    comp.simulate(beat, x0)  # warm
    casadi_kernel.simulate(beat, x0)
    # Alternate the timings, fastest of each: on a shared machine they then see the same moments.
    beat_s, casadi_beat_s, pin_us = math.inf, math.inf, math.inf
    for _ in range(ROUNDS):
        beat_s = min(beat_s, best(lambda: comp.simulate(beat, x0), repeat))
        pin_us = min(pin_us, pinocchio_us(sk, x0))
        casadi_beat_s = min(casadi_beat_s, best(lambda: casadi_kernel.simulate(beat, x0), repeat))
    interp_s = best(lambda: interp.simulate(beat, x0, duration=50 * interp.dt), 3) / 50
    npy_s = best(lambda: npy.simulate(beat, x0, duration=10 * npy.dt), 2) / 10
    step_us = beat_s / steps * 1e6
    return {
        "aerodynamics": repr(fm),
        "steps_per_beat": steps,
        "step_us": step_us,
        "pinocchio_aba_us": pin_us,
        "ratio_to_pinocchio": step_us / pin_us,
        "feather_kernel": comp.feather_kernel,
        "casadi_kernel_step_us": casadi_beat_s / steps * 1e6,
        "casadi_kernel_ratio_to_pinocchio": casadi_beat_s / steps * 1e6 / pin_us,
        "numpy_step_us": npy_s * 1e6,
        "interpreted_step_us": interp_s * 1e6,
        "beat_ms": beat_s * 1e3,
        "compile_s": compile_s,
    }


def eagle_400_steps_ms(cache: Path) -> float:
    sk = build_skeleton("eagle")
    comp = build(sk, feathers=build_feathers(sk.bird, sk), mode="compiled", cache_dir=cache)
    beat = sk.bird.default_wingbeat()
    x0 = comp.initial_state(angles=targets(beat, 0.0, sk.bird.limits).q)
    return best(lambda: comp.simulate(beat, x0, duration=400 * comp.dt), 10) * 1e3


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--birds", nargs="*", default=list(available_birds()))
    parser.add_argument("--repeat", type=int, default=10, help="timed beats per bird and round; the fastest counts")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall time (default) or the thread's CPU time (on a loaded machine)")
    args = parser.parse_args(argv)
    global _clock
    _clock = CLOCKS[args.clock]
    cache = Path(os.environ.get("BENCH_CACHE") or tempfile.mkdtemp(prefix="workbench-bench-"))
    out = {"load_average_start": list(os.getloadavg()), "cpus": os.cpu_count(), "clock": args.clock, "birds": {}}
    if not args.json:
        print(f"load average at start: {out['load_average_start'][0]:.2f} on {out['cpus']} CPUs")
        print(f"{'bird':8s} {'steps/beat':>10s} {'numpy µs':>10s} {'interp µs':>10s} {'compiled µs':>12s} {'pin aba µs':>11s} "
              f"{'ratio':>6s} {'CasADi-kernel µs (ratio)':>25s} {'beat ms':>8s} {'compile s':>9s}")
    for name in args.birds:
        r = out["birds"][name] = measure(name, cache, args.repeat)
        if not args.json:
            print(f"{name}: aerodynamics {r['aerodynamics']}")
            print(f"{name:8s} {r['steps_per_beat']:10d} {r['numpy_step_us']:10.0f} {r['interpreted_step_us']:10.1f} "
                  f"{r['step_us']:12.2f} {r['pinocchio_aba_us']:11.2f} {r['ratio_to_pinocchio']:6.2f} "
                  f"{r['casadi_kernel_step_us']:17.2f} ({r['casadi_kernel_ratio_to_pinocchio']:4.2f}) {r['beat_ms']:8.2f} {r['compile_s']:9.1f}")
    out["eagle_400_steps_ms"] = eagle_400_steps_ms(cache)
    out["load_average_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"eagle, 400-step beat (compiled): {out['eagle_400_steps_ms']:.2f} ms (target <= 8 ms)")
        print(f"load average at end: {out['load_average_end'][0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
