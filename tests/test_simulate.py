"""Rollouts (workbench.simulate): evaluators agree, invariants hold, divergence is reported (§3, §4).

The simulators run with each bird's real feathers. Where a test needs the
dynamics without aerodynamics (free fall, PD tracking, integrator orders) or a
simple known force (the Galilean wind check), it uses a stand-in with the
FeatherModel interface: a zero wrench, or a linear drag on the trunk.
"""

from __future__ import annotations

import math

import casadi
import numpy
import pytest

from workbench.birds import available_birds
from workbench.errors import ParameterError, SimulationDiverged
from workbench.feathers import NoFeathers
from workbench.simulate import Gust, Wind, beat_parameters, build
from workbench.skeleton import build_skeleton
from workbench.wingbeat import CONTROLLED_DOFS, targets

BIRDS = available_birds()


class ZeroFeathers(NoFeathers):
    """No aerodynamics (tests only): the public NoFeathers model."""


class TrunkDrag(NoFeathers):
    """Linear drag ``-c (v_air)`` on the trunk, ``v_air`` = trunk velocity minus wind (tests only)."""

    c = 0.3

    def wrenches(self, q, v, tail_spread, feather_state, wind_w):
        from workbench.spatial import mm, quat_to_rotation

        R = quat_to_rotation(q[3:7])
        air_b = v[0:3] - mm(R.T, wind_w)
        if isinstance(q, (casadi.SX, casadi.MX)):
            rows = [casadi.horzcat(-self.c * air_b.T, casadi.SX.zeros(1, 3))] + [casadi.SX.zeros(1, 6)] * (self.n_bodies - 1)
            return casadi.vertcat(*rows), casadi.SX(0, 1)
        f = numpy.zeros((self.n_bodies, 6))
        f[0, 0:3] = -self.c * air_b
        return f, numpy.zeros(0)


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("workbench-cache")


@pytest.fixture(scope="session")
def skeletons():
    return {name: build_skeleton(name) for name in BIRDS}


@pytest.fixture(scope="session")
def compiled(skeletons, cache):
    """One compiled simulator per bird, with its real feathers."""
    return {n: build(s, mode="compiled", cache_dir=cache) for n, s in skeletons.items()}


def rel(a, b):
    a, b = numpy.asarray(a), numpy.asarray(b)
    return numpy.abs(a - b).max() / max(1.0, numpy.abs(b).max())


def start_state(sim, beat):
    """Cruise speed, joints on the beat's pattern at its start."""
    return sim.initial_state(angles=targets(beat, 0.0, sim.bird.limits).q)


# --- two evaluators, same numbers ---------------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_numpy_compiled_interpreted_agree_over_a_beat(name, skeletons, compiled):
    sim_c = compiled[name]
    sk = skeletons[name]
    beat = sk.bird.default_wingbeat()
    x0 = start_state(sim_c, beat)
    want = build(sk, feathers=sim_c.feathers, mode="numpy").simulate(beat, x0)
    got_c = sim_c.simulate(beat, x0)
    got_i = build(sk, feathers=sim_c.feathers, mode="interpreted").simulate(beat, x0)
    assert sim_c.mode == "compiled"
    assert len(want.times) > 200
    for got, what in ((got_c, "compiled"), (got_i, "interpreted")):
        assert rel(got.states, want.states) <= 1e-9, what
        assert rel(got.aero_force, want.aero_force) <= 1e-9, what


def test_blended_schedule_agrees_and_is_continuous(skeletons, compiled):
    sk = skeletons["eagle"]
    sim = compiled["eagle"]
    b1 = sk.bird.default_wingbeat()
    b2 = b1.__class__(duration=0.9 * float(b1.duration))  # a faster second beat
    x0 = start_state(sim, b1)
    want = build(sk, feathers=sim.feathers, mode="numpy").simulate([b1, b2], x0)
    got = sim.simulate([b1, b2], x0)
    assert rel(got.states, want.states) <= 1e-9
    assert numpy.all(numpy.abs(numpy.diff(got["shoulder_dihedral_left"])) < 0.05)


# --- invariants ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_symmetric_beat_no_roll_yaw_or_sideways_drift(name, compiled):
    sim = compiled[name]
    beat = sim.bird.default_wingbeat()
    tr = sim.simulate(beat, start_state(sim, beat), duration=2 * float(beat.duration))
    for entry in ("trunk_y", "trunk_qx", "trunk_qz", "trunk_vy", "trunk_roll_rate", "trunk_yaw_rate"):
        assert numpy.abs(tr[entry]).max() <= 1e-9, entry
    assert numpy.abs(tr.aero_force[:, 1]).max() <= 1e-9 * max(1.0, numpy.abs(tr.aero_force).max())
    # the wings really moved, and the air really pushed on them
    assert numpy.ptp(tr["shoulder_dihedral_left"]) > 0.5
    assert numpy.abs(tr.aero_force[:, 2]).max() > 0.2 * sim.skeleton.total_mass * 9.81


def test_free_fall_matches_half_g_t_squared(skeletons):
    sk = skeletons["eagle"]
    sim = build(sk, feathers=ZeroFeathers(sk), integrator="rk4", mode="interpreted")
    beat = sk.bird.default_wingbeat()
    x0 = start_state(sim, beat)
    x0[0:3] = (0.0, 0.0, 10.0)
    x0[21] = 2.0
    tr = sim.simulate(beat, x0, duration=0.2)
    com = numpy.array([sk.center_of_mass(q) for q in tr.q])
    t = tr.times
    # Internal (PD) forces do not move the centre of mass: it falls freely.
    want_z = com[0, 2] - 0.5 * 9.81 * t**2
    assert numpy.abs(com[:, 2] - want_z).max() < 1e-6  # of a 0.2 m drop (RK4's error; PD transients are stiff)
    vx0 = (com[1, 0] - com[0, 0]) / (t[1] - t[0])
    assert numpy.abs(com[:, 0] - com[0, 0] - 2.0 * t).max() < 1e-2 * abs(vx0) + 1e-3


def test_pd_tracking_without_gravity_or_aero(skeletons):
    sk = skeletons["eagle"]
    sim = build(sk, feathers=ZeroFeathers(sk), gravity=(0, 0, 0), mode="interpreted")
    beat = sk.bird.default_wingbeat()
    x0 = start_state(sim, beat)
    x0[41] = sk.q_lo[CONTROLLED_DOFS.index("tail_spread")]  # start the tail spread away from its target
    T = float(beat.duration)
    tr = sim.simulate(beat, x0, duration=T)
    want = targets(beat, tr.times, sk.bird.limits).q
    got = tr.joint_angles.T
    # tree joints: follow the pattern with a small lag (errors well below the stroke)
    settled = tr.times > 0.1 * T
    for i, dof in enumerate(CONTROLLED_DOFS[:-1]):
        stroke = numpy.ptp(want[i])
        err = numpy.abs(got[i] - want[i])[settled]
        assert err.max() < 0.1, dof  # rad
        if stroke > 0.5:
            assert err.max() < 0.15 * stroke, dof
    # tail spread: the first-order lag of time constant k2/k1 (backward Euler of it)
    i = CONTROLLED_DOFS.index("tail_spread")
    a, dt = sk.k1[i] / sk.k2[i], sim.dt
    n = numpy.arange(len(tr.times))
    gap = (x0[41] - want[i][0]) * (1 + a * dt) ** (-n.astype(float))
    assert numpy.abs(got[i] - want[i] - gap).max() < 1e-12
    assert abs(gap[-1] - (x0[41] - want[i][0]) * math.exp(-a * T)) < 0.01 * abs(gap[0])


# --- integrators ----------------------------------------------------------------------------


def _errors_against_rk4(sk, configs):
    """``{(name, k): relative end-state error}`` of 40 Table 2 steps of the sparrow's default beat without aerodynamics,
    each ``configs[name]`` (build options) at ``dt / k`` for k = 1, 2, against RK4 at ``dt / 8``."""
    fm = ZeroFeathers(sk)
    beat = sk.bird.default_wingbeat()
    dt0 = sk.bird.time_step
    duration = 40 * dt0
    x0 = start_state(build(sk, feathers=fm, mode="numpy"), beat)
    ref = build(sk, feathers=fm, integrator="rk4", dt=dt0 / 8, mode="interpreted").simulate(beat, x0, duration=duration).states[-1]
    err = {}
    for name, options in configs.items():
        for k in (1, 2):
            sim = build(sk, feathers=fm, dt=dt0 / k, mode="interpreted", **options)
            err[name, k] = rel(sim.simulate(beat, x0, duration=duration).states[-1], ref)
    return err


@pytest.mark.parametrize("stable_pd, agreement", [(False, 1e-2), (True, 5e-2)])
def test_semi_implicit_euler_first_order_rk4_far_better(skeletons, stable_pd, agreement):
    """Both PD schemes are first order; stable PD's implicit spring-damper costs accuracy (4.2e-2 vs 0.9e-2 here)."""
    err = _errors_against_rk4(skeletons["sparrow"], {"semi_implicit_euler": {"stable_pd": stable_pd}, "rk4": {"integrator": "rk4"}})
    ratio = err["semi_implicit_euler", 1] / err["semi_implicit_euler", 2]
    assert 1.6 < ratio < 2.6, err  # first order
    assert err["rk4", 1] / err["rk4", 2] > 8, err  # high order (the g2 targets are only C1)
    assert err["rk4", 1] < 0.05 * err["semi_implicit_euler", 1], err
    assert err["semi_implicit_euler", 1] < agreement, err  # close to RK4 at the paper's step


@pytest.mark.parametrize("name", ["eagle", "sparrow"])
def test_stable_pd_survives_a_step_where_plain_pd_explodes(name, skeletons):
    sk = skeletons[name]
    fm = ZeroFeathers(sk)
    beat = sk.bird.default_wingbeat()
    dt = 8 * sk.bird.time_step
    plain = build(sk, feathers=fm, dt=dt, stable_pd=False, mode="interpreted")
    x0 = start_state(plain, beat)
    with pytest.raises(SimulationDiverged) as info:
        plain.simulate(beat, x0, duration=2 * float(beat.duration))
    e = info.value
    assert e.name in plain.names and e.time > 0 and numpy.all(numpy.isfinite(e.last_state))
    assert e.name in str(e)
    stable = build(sk, feathers=fm, dt=dt, stable_pd=True, mode="interpreted")
    tr = stable.simulate(beat, x0, duration=2 * float(beat.duration))
    want = targets(beat, tr.times, sk.bird.limits).q
    i = CONTROLLED_DOFS.index("shoulder_dihedral_left")
    assert numpy.abs(tr.joint_angles[:, i] - want[i]).max() < 0.5 * numpy.ptp(want[i])
    # and at the paper's step stable PD stays close to plain PD
    a = build(sk, feathers=fm, stable_pd=False, mode="interpreted").simulate(beat, x0, duration=0.05)
    b = build(sk, feathers=fm, stable_pd=True, mode="interpreted").simulate(beat, x0, duration=0.05)
    assert build(sk, feathers=fm, mode="numpy").stable_pd and not build(sk, feathers=fm, integrator="rk4", mode="numpy").stable_pd
    assert numpy.abs(a.joint_angles - b.joint_angles).max() < 0.05


def test_stable_pd_at_the_midpoint_is_closer_to_rk4_and_stays_stable(skeletons):
    """pd_point θ: the stable PD law at t + θ dt, armature θ (dt k2 + dt² k1). θ = 1/2 errs less than Tan et al.'s θ = 1, survives 8 steps' length."""
    sk = skeletons["sparrow"]
    err = _errors_against_rk4(sk, {theta: {"pd_point": theta} for theta in (1.0, 0.5)})
    assert err[0.5, 1] < 0.75 * err[1.0, 1] and err[0.5, 2] < 0.75 * err[1.0, 2], err  # measured: 0.6x
    assert 1.6 < err[0.5, 1] / err[0.5, 2] < 2.6, err  # still first order: semi-implicit Euler
    fm, beat, dt0 = ZeroFeathers(sk), sk.bird.default_wingbeat(), sk.bird.time_step
    duration = 40 * dt0
    x0 = start_state(build(sk, feathers=fm, mode="numpy"), beat)
    mid = build(sk, feathers=fm, pd_point=0.5, mode="numpy")
    assert mid.armature == pytest.approx(0.5 * build(sk, feathers=fm, mode="numpy").armature, rel=1e-15)
    interpreted = build(sk, feathers=fm, pd_point=0.5, mode="interpreted")
    a, b = mid.simulate(beat, x0, duration=duration), interpreted.simulate(beat, x0, duration=duration)
    assert rel(a.states[-1], b.states[-1]) < 1e-9  # one equation set for numpy and CasADi
    coarse = build(sk, feathers=fm, dt=8 * dt0, pd_point=0.5, mode="interpreted")  # where the explicit PD explodes
    tr = coarse.simulate(beat, x0, duration=2 * float(beat.duration))
    assert numpy.all(numpy.isfinite(tr.states))
    assert build(sk, feathers=fm, mode="numpy").pd_point == 1.0  # the default: Tan, Liu & Turk 2011
    for bad in (0.0, 1.5, True, "half"):
        with pytest.raises(ParameterError, match="pd_point"):
            build(sk, feathers=fm, pd_point=bad, mode="numpy")
    with pytest.raises(ParameterError, match="pd_point"):
        build(sk, feathers=fm, pd_point=0.5, stable_pd=False, mode="numpy")


@pytest.mark.parametrize("name", BIRDS)
def test_default_step_does_not_ring(name, compiled):
    """No step-to-step sign alternation in the joint rates (the explicit-PD artefact; module docstring)."""
    sim = compiled[name]
    beat = sim.bird.default_wingbeat()
    tr = sim.simulate(beat, start_state(sim, beat))
    for dof in ("forearm_twist_left", "shoulder_twist_left"):
        rate = tr[f"{dof}_rate"]
        ringing = numpy.abs(numpy.diff(rate, 2)).mean() / numpy.abs(rate).mean()
        print(f"{name} {dof}: mean |second difference| / mean |rate| = {ringing:.3f}")
        assert ringing < 0.1, (dof, ringing)


def test_feathers_step_linearly_implicitly_in_their_springs(skeletons):
    """f⁺ = f + dt ḟ / (1 + dt κ) (FeatherModel.evaluate): the springs' stiffness never limits the step."""
    sk = skeletons["eagle"]
    sim = build(sk, mode="numpy")
    beat = sk.bird.default_wingbeat()
    x = start_state(sim, beat)
    x[42:] = numpy.random.default_rng(2).normal(scale=0.3, size=sim.n_f)  # stiffened springs (θ ~ θ_ref)
    p = beat_parameters(beat)
    x1, _ = sim.step(x, p, 0.0)
    q, v, s, f = sim.layout.split(x)
    _, rate, kappa = sim.feathers.evaluate(q, v, s, f, numpy.zeros(3))
    assert numpy.all(kappa > 0)
    numpy.testing.assert_allclose(x1[42:], f + sim.dt * rate / (1.0 + sim.dt * kappa), rtol=1e-12, atol=1e-15)
    # A step as long as the feathers' time constant (10 ms): explicit Euler blew up within 8 steps
    # (primary 1's tip segment), this stays within the 1 ms rollout's bends (max 0.20 rad).
    x0 = start_state(sim, beat)
    tr = build(sk, mode="numpy", dt=0.01).simulate(beat, x0)
    assert numpy.abs(tr.feather_states).max() < 0.3


# --- divergence is reported -----------------------------------------------------------------


@pytest.mark.parametrize("mode", ["numpy", "compiled"])
def test_broken_state_raises_named_divergence(mode, skeletons, compiled):
    sk = skeletons["eagle"]
    sim = compiled["eagle"] if mode == "compiled" else build(sk, feathers=compiled["eagle"].feathers, mode="numpy")
    beat = sk.bird.default_wingbeat()
    x0 = sim.initial_state()
    x0[3:7] = 0.0  # a zero quaternion: its normalisation makes NaN
    with pytest.raises(SimulationDiverged) as info:
        sim.simulate(beat, x0, t0=0.5, duration=0.05)
    e = info.value
    assert e.step == 1 and e.time == pytest.approx(0.5 + sim.dt)
    assert e.name == sim.names[e.index] and e.name in str(e)
    assert {"trunk_qx", "trunk_qw"} <= {sim.names[i] for i in e.indices}
    assert numpy.array_equal(e.last_state, x0)
    x0 = sim.initial_state()
    x0[25] = numpy.nan
    with pytest.raises(ParameterError):
        sim.simulate(beat, x0, duration=0.01)


# --- wind ------------------------------------------------------------------------------------------


def test_constant_wind_equals_moving_the_bird(skeletons, cache):
    sk = skeletons["raven"]
    sim = build(sk, feathers=TrunkDrag(sk), mode="compiled", cache_dir=cache)
    beat = sk.bird.default_wingbeat()
    w = numpy.array([2.0, -1.0, 0.5])
    xa = start_state(sim, beat)
    xb = xa.copy()
    xb[21:24] += w  # trunk level at t0: body frame = world frame
    a = sim.simulate(beat, xa, duration=0.1)
    b = sim.simulate(beat, xb, duration=0.1, wind=Wind(constant=w))
    # The aerodynamic input sees only the air velocity: equal to rounding at the same state.
    assert rel(b.aero_force[0], a.aero_force[0]) < 1e-13
    # Afterwards the discrete trajectories differ at O(dt): the SE(3) position update
    # p + R V(w dt) v dt is not exactly Galilean invariant for a rotating trunk.
    assert rel(b.aero_force, a.aero_force) < 2e-3
    assert rel(b.joint_angles, a.joint_angles) < 1e-4
    assert numpy.abs(b.velocity - a.velocity - w).max() < 1e-2
    assert numpy.abs(b.position - a.position - numpy.outer(b.times - b.times[0], w)).max() < 1e-4
    assert numpy.abs(a.aero_force).max() > 0.1  # the drag stand-in did act


def test_gust_ramps_smoothly_and_traces():
    g = Gust(start=1.0, duration=2.0, vector=(0, 0, 3.0), ramp=0.5)
    wind = Wind(constant=(1.0, 0, 0), gusts=(g,))
    t = numpy.linspace(0, 4, 4001)
    w = wind.at(t)
    assert numpy.allclose(w[t < 1.0], [1, 0, 0]) and numpy.allclose(w[(t > 1.5) & (t < 2.5)], [1, 0, 3])
    assert numpy.allclose(w[t > 3.0], [1, 0, 0])
    dz = numpy.diff(w[:, 2]) / numpy.diff(t)
    assert numpy.abs(dz).max() < 1.9 * 3.0 / 0.5  # quintic smoothstep: peak slope 15/8 of the mean
    assert numpy.abs(numpy.diff(dz)).max() < 0.1  # no jump in the slope
    ts = casadi.SX.sym("t")
    f = casadi.Function("w", [ts], [wind.at(ts)])
    for tk in (0.3, 1.2, 2.0, 2.8, 3.5):
        assert numpy.allclose(numpy.array(f(tk)).ravel(), wind.at(tk), rtol=0, atol=1e-14)
    with pytest.raises(ParameterError):
        Gust(start=0, duration=1, vector=(0, 0, 1), ramp=0.8)


def test_beat_parameters_layout(skeletons):
    beat = skeletons["eagle"].bird.default_wingbeat()
    p = beat_parameters(beat, beat, start=1.0)
    assert p.shape == (57,) and p[-3] == 1.0 and p[-2] == pytest.approx(1.0 + float(beat.duration))


# --- plausibility with the real feathers -----------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_default_beat_tethered_lift_of_the_order_of_weight(name, skeletons):
    """The plausibility check of the issue: the default beat at the reference frequency, bird held level at cruise."""
    sim = build(skeletons[name], mode="numpy")
    tb = sim.tethered_beat(sim.bird.default_wingbeat(), samples=32)
    print(f"{name}: tethered default beat: mean lift / weight = {tb.lift_to_weight:.3f}, thrust / weight = {tb.mean_force[0] / tb.weight:.3f}")
    assert 0.2 < tb.lift_to_weight < 5.0
    assert abs(tb.mean_force[1]) < 1e-9 * tb.weight and numpy.abs(tb.mean_moment[[0, 2]]).max() < 1e-9 * tb.weight  # symmetric
    # Held nose-up, the same beat lifts more (the angle of attack grows on every segment).
    assert sim.tethered_beat(sim.bird.default_wingbeat(), samples=32, pitch=math.radians(5)).lift_to_weight > tb.lift_to_weight


def test_tethered_beat_errors(skeletons):
    sim = build(skeletons["sparrow"], mode="numpy")
    with pytest.raises(ParameterError, match="samples"):
        sim.tethered_beat(sim.bird.default_wingbeat(), samples=1)
    with pytest.raises(ParameterError, match="beat"):
        sim.tethered_beat([0.5] * 17)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="diagnosed, left to the optimizer (issue 5): in FREE flight the unoptimized default beat pitches the trunk "
    "by tens of degrees within its first upstroke: the pitch reaction of folding elbows and wrists at high dihedral "
    "(no aero, no gravity: eagle pitch -30..+14 deg over one beat) and the aerodynamic pitching moment (the centre of "
    "pressure lies ~12 cm behind the eagle's COM; the tethered default beat has a 2.1 N m mean nose-down moment). "
    "Beats that hold the attitude are what §5's E_r makes the annealing find (tests/test_synthesis.py::test_annealing_finds_a_cruise_beat_that_flies). strict: this flags the day it passes.",
)
@pytest.mark.parametrize("name", BIRDS)
def test_default_beat_free_flight_lift_of_the_order_of_weight(name, compiled):
    sim = compiled[name]
    beat = sim.bird.default_wingbeat()
    tr = sim.simulate(beat, start_state(sim, beat))
    weight = sim.skeleton.total_mass * 9.81
    ratio = tr.mean_aero_force()[2] / weight
    pitch = numpy.degrees(tr.euler[:, 1])
    print(f"{name}: free flight: mean vertical aero force / weight = {ratio:.3f}, trunk pitch {pitch.min():.0f}..{pitch.max():.0f} deg")
    assert 0.2 < ratio < 5.0 and numpy.abs(pitch).max() < 30.0, (ratio, pitch.min(), pitch.max())


@pytest.mark.parametrize("name", ["raven"])
def test_aero_breakdown_adds_up_to_the_rollout_force(name, compiled):
    sim = compiled[name]
    beat = sim.bird.default_wingbeat()
    tr = sim.simulate(beat, start_state(sim, beat), duration=0.05, wind=Wind(constant=(0.0, 1.0, 0.5)))
    ab = sim.aero_breakdown(tr, every=7)
    assert ab.link_force.shape == (len(ab.times), sim.tree.n_bodies, 3)
    assert ab.feather_lift.shape == (len(ab.times), len(sim.feathers.feather_names), 3)
    numpy.testing.assert_allclose(ab.total, tr.aero_force[::7], rtol=1e-9, atol=1e-9 * sim.skeleton.total_mass)
    numpy.testing.assert_allclose((ab.feather_lift + ab.feather_drag).sum(axis=1), ab.total, rtol=1e-9, atol=1e-12)
    # Links without feathers carry nothing; a wing's hand carries its primaries.
    hand = ab.link_names.index("hand_left")
    assert numpy.abs(ab.link_force[:, 0]).max() == 0.0 and numpy.abs(ab.link_force[:, hand]).max() > 0.0
    with pytest.raises(ParameterError, match="every"):
        sim.aero_breakdown(tr, every=0)
