"""The physics figures of issue 4, printed: Pinocchio agreement, invariants, plausibility.

Run ``python benchmarks/physics_figures.py`` (needs pip ``pin``). Momentum and energy: no
gravity, no aero, no PD, RK4 at 2 ms and 1 ms over 0.3 s (the ratio of the energy
errors is 16 for a fourth-order method). The tests
assert bounds on the same quantities; this prints the values themselves, per
bird, for the closing note and the README.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_dynamics import pin_forces, to_pinocchio  # noqa: E402

from workbench.birds import available_birds  # noqa: E402
from workbench.dynamics import forward_dynamics, kinetic_energy, rk4_step, spatial_momentum  # noqa: E402
from workbench.simulate import build  # noqa: E402
from workbench.skeleton import build_skeleton  # noqa: E402
from workbench.wingbeat import targets  # noqa: E402


def pinocchio_agreement(pin, sk, seeds=10):
    """Max relative difference of joint accelerations vs ``pin.aba`` over random states, torques, link forces."""
    tree = sk.tree
    model = to_pinocchio(pin, tree)
    data = model.createData()
    worst = 0.0
    for seed in range(seeds):
        rng = numpy.random.default_rng(seed)
        quat = rng.normal(size=4)
        q = numpy.concatenate([rng.normal(size=3), quat / numpy.linalg.norm(quat), rng.uniform(-1.5, 1.5, tree.n_joints)])
        v = rng.normal(size=tree.nv) * 3
        tau = numpy.concatenate([numpy.zeros(6), rng.normal(size=tree.n_joints)])
        f_ext = rng.normal(size=(tree.n_bodies, 6))
        want = pin.aba(model, data, q, v, tau, pin_forces(pin, f_ext))
        got = forward_dynamics(tree, q, v, tau, f_ext)
        worst = max(worst, numpy.abs(got - want).max() / max(1.0, numpy.abs(want).max()))
    return worst


def free_invariants(sk, duration=0.3):
    """No gravity, no aero, no PD, RK4 at dt and dt/2 from a tumbling state: momentum drift, energy error ratio."""
    tree = sk.tree
    rng = numpy.random.default_rng(7)
    q = numpy.asarray(sk.configuration(rng.uniform(-0.5, 0.5, 15) + numpy.array([0, 0, 0, -1, 0, -1] * 2 + [0, 0, 0.5])), dtype=float)
    v = rng.normal(size=tree.nv)
    zero, no_g = numpy.zeros(tree.nv), (0.0, 0.0, 0.0)
    h0, e0 = spatial_momentum(tree, q, v), kinetic_energy(tree, q, v)
    drift, errors = 0.0, []
    for dt in (2e-3, 1e-3):
        qk, vk = q, v
        for _ in range(int(round(duration / dt))):
            qk, vk = rk4_step(tree, qk, vk, zero, dt, gravity=no_g)
        drift = max(drift, numpy.abs(spatial_momentum(tree, qk, vk) - h0).max() / numpy.abs(h0).max())
        errors.append(abs(kinetic_energy(tree, qk, vk) - e0) / e0)
    return drift, errors[1], errors[0] / errors[1]


def main():
    import pinocchio as pin

    cache = tempfile.mkdtemp(prefix="workbench-figures-")
    print(f"{'bird':8s} {'pin aba rel':>12s} {'momentum drift':>15s} {'energy err':>11s} {'ratio':>6s} {'sym roll/yaw/y':>15s} {'numpy~compiled':>15s} "
          f"{'tethered L/W':>13s} {'thrust/W':>9s} {'pitch moment N m':>17s}")
    for name in available_birds():
        sk = build_skeleton(name)
        agree = pinocchio_agreement(pin, sk)
        drift, energy, ratio = free_invariants(sk)
        sim = build(sk, mode="compiled", cache_dir=cache)
        beat = sk.bird.default_wingbeat()
        x0 = sim.initial_state(angles=targets(beat, 0.0, sk.bird.limits).q)
        tr = sim.simulate(beat, x0)
        sym = max(numpy.abs(tr[e]).max() for e in ("trunk_y", "trunk_qx", "trunk_qz", "trunk_vy", "trunk_roll_rate", "trunk_yaw_rate"))
        ref = build(sk, feathers=sim.feathers, mode="numpy").simulate(beat, x0)
        same = numpy.abs(tr.states - ref.states).max() / max(1.0, numpy.abs(ref.states).max())
        tb = sim.tethered_beat(beat)
        print(f"{name:8s} {agree:12.1e} {drift:15.1e} {energy:11.1e} {ratio:6.1f} {sym:15.1e} {same:15.1e} {tb.lift_to_weight:13.2f} "
              f"{tb.mean_force[0] / tb.weight:9.2f} {tb.mean_moment[1]:17.3f}")
        pitch = numpy.degrees(tr.euler[:, 1])
        print(f"{'':8s} free flight of the default beat: mean vertical aero force / weight {tr.mean_aero_force()[2] / tb.weight:.2f}, "
              f"trunk pitch {pitch.min():.0f}..{pitch.max():.0f} deg")


if __name__ == "__main__":
    main()
