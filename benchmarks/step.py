"""µs per simulation step per bird: numpy, interpreted, compiled, beside Pinocchio's ``aba``.

Printed figures, not a timed test (DESIGN.md). Run ``python benchmarks/step.py``.
Pinocchio (``pip install pin``) runs ``aba`` on the
same tree (``to_pinocchio`` imported from tests/test_dynamics.py) with the same external
forces argument, in the same process.
"""

from __future__ import annotations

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

def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def pinocchio_us(sk, x):
    try:
        import pinocchio as pin
    except ImportError:
        return float("nan")
    model = to_pinocchio(pin, sk.tree)
    data = model.createData()
    q, v = x[:21].copy(), x[21:41].copy()
    tau = numpy.zeros(20)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    n = 20000
    def run():
        for _ in range(n):
            pin.aba(model, data, q, v, tau, fext)
    return best(run, 3) / n * 1e6


def main():
    cache = Path(os.environ.get("BENCH_CACHE") or tempfile.mkdtemp(prefix="workbench-bench-"))
    # Timings on a shared machine scale with its load: say what it was.
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"{'bird':8s} {'steps/beat':>10s} {'numpy µs':>10s} {'interp µs':>10s} {'compiled µs':>12s} {'pin aba µs':>11s} "
          f"{'ratio':>6s} {'beat ms':>8s} {'compile s':>9s}")
    for name in available_birds():
        sk = build_skeleton(name)
        fm = build_feathers(sk.bird, sk)
        print(f"{name}: aerodynamics {fm!r}")
        beat = sk.bird.default_wingbeat()
        t = time.perf_counter()
        comp = build(sk, feathers=fm, mode="compiled", cache_dir=cache)
        compile_s = time.perf_counter() - t
        interp = build(sk, feathers=fm, mode="interpreted")
        npy = build(sk, feathers=fm, mode="numpy")
        x0 = comp.initial_state(angles=targets(beat, 0.0, sk.bird.limits).q)
        steps = int(round(float(beat.duration) / comp.dt))
        beat_s = best(lambda: comp.simulate(beat, x0))
        interp_s = best(lambda: interp.simulate(beat, x0, duration=50 * interp.dt), 3) / 50
        npy_s = best(lambda: npy.simulate(beat, x0, duration=10 * npy.dt), 2) / 10
        pin_us = pinocchio_us(sk, x0)
        comp_us = beat_s / steps * 1e6
        print(f"{name:8s} {steps:10d} {npy_s * 1e6:10.0f} {interp_s * 1e6:10.1f} {comp_us:12.2f} {pin_us:11.2f} "
              f"{comp_us / pin_us:6.2f} {beat_s * 1e3:8.2f} {compile_s:9.1f}")
    sk = build_skeleton("eagle")
    fm = build_feathers(sk.bird, sk)
    comp = build(sk, feathers=fm, mode="compiled", cache_dir=cache)
    beat = sk.bird.default_wingbeat()
    x0 = comp.initial_state(angles=targets(beat, 0.0, sk.bird.limits).q)
    s = best(lambda: comp.simulate(beat, x0, duration=400 * comp.dt), 10)
    print(f"eagle, 400-step beat (compiled): {s * 1e3:.2f} ms (target <= 8 ms)")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
