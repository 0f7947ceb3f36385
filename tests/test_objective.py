"""The six terms of the objective (§5.1) on hand-made data with known values, and on a real rollout."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from workbench import objective as obj
from workbench.birds import load_bird
from workbench.errors import ParameterError
from workbench.path import FlightPath, desired_orientation
from workbench.simulate import beat_parameters, build
from workbench.skeleton import TREE_DOFS
from workbench.wingbeat import WingbeatParams


def quat_z(angle):
    return np.array([0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)])


# --- building blocks ------------------------------------------------------------------------


def test_ramp():
    np.testing.assert_array_equal(obj.ramp(np.array([-2.0, 0.0, 3.5])), [0.0, 0.0, 3.5])


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.3, 2.0, math.pi - 1e-9])
def test_rotation_angle_known(angle):
    assert obj.rotation_angle(quat_z(0.4), quat_z(0.4 + angle)) == pytest.approx(angle, abs=1e-15, rel=1e-12)


def test_rotation_angle_q_and_minus_q_are_the_same_orientation():
    q = np.array([0.1, -0.3, 0.2, 0.9])
    assert obj.rotation_angle(q, -q) == pytest.approx(0.0, abs=1e-7)
    assert obj.rotation_angle(q / np.linalg.norm(q), q) == pytest.approx(0.0, abs=1e-7)


def test_rotation_angle_rejects_zero_quaternion():
    with pytest.raises(ParameterError, match="quaternion"):
        obj.rotation_angle([0, 0, 0, 0], [0, 0, 0, 1])


# --- the terms, hand-made ---------------------------------------------------------------------


def test_position_and_velocity_terms():
    assert obj.position_term([1.0, 2.0, 3.0], [1.0, 2.0, 2.0]) == 1.0
    assert obj.position_term([0.0, 0.0, 0.0], [3.0, 4.0, 0.0]) == 25.0  # squared, not the distance
    assert obj.velocity_term([12.0, 0.0, -1.0], [11.0, 0.0, 0.0]) == 2.0


def test_orientation_term():
    assert obj.orientation_term(quat_z(0.1), quat_z(0.4)) == pytest.approx(0.09, rel=1e-12)


def test_angular_velocity_term_constant_spin():
    t = np.linspace(0.0, 1.0, 11)
    w = np.tile([0.0, 0.0, 1.0], (11, 1))
    # 0.5 * 1 + 0.5 * 1 * 1 - 0.2 = 0.8
    assert obj.angular_velocity_term(t, w, start_angle=0.2) == pytest.approx(0.64, rel=1e-12)
    # the turn the attitude needs is free: nothing beyond it, nothing to pay (the ramp)
    assert obj.angular_velocity_term(t, w, start_angle=2.0) == 0.0


def test_angular_velocity_term_trapezoid_and_peak():
    t = np.linspace(0.0, 2.0, 5)
    w = np.column_stack([t, np.zeros(5), np.zeros(5)])  # |w| = t: integral 2 (exact by trapezoids), max 2
    expected = (0.5 * 2.0 + 0.5 * 2.0 * 2.0 - 0.5) ** 2
    assert obj.angular_velocity_term(t, w, 0.5) == pytest.approx(expected, rel=1e-12)
    # gamma = 1: the integral only
    assert obj.angular_velocity_term(t, w, 0.5, gamma=1.0) == pytest.approx(1.5**2, rel=1e-12)


def test_upstroke_torque_term_known():
    t = np.linspace(0.0, 1.0, 11)  # 10 steps of 0.1 s
    tau = np.full((10, 2), 2.0)
    up = np.arange(10) >= 5  # upstroke over the second half
    mass, alpha = 2.0, 0.5
    per_dof = 0.1 / (alpha * 1.0) * (4.0 * 0.5) + 0.9 * 4.0  # integral of tau² over the upstroke = 4 * 0.5 s
    assert obj.upstroke_torque_term(t, tau, up, mass, alpha) == pytest.approx(2 * per_dof / mass**2, rel=1e-12)
    # torque only in the downstroke costs nothing
    assert obj.upstroke_torque_term(t, tau * (~up)[:, None], up, mass, alpha) == 0.0


@pytest.mark.parametrize("alpha", [0.3, 0.7])
def test_upstroke_torque_term_normalised_by_u_alpha_dt_as_printed(alpha):
    """§5.1 divides the upstroke integral by u_α Δt (NOTES.md §5.1: kept as printed), not by (1 - u_α) Δt."""
    t = np.linspace(0.0, 2.0, 11)  # 10 steps of 0.2 s, Δt = 2 s
    tau = np.column_stack([np.full(10, 2.0), np.linspace(0.0, 1.0, 10)])
    up = np.arange(10) >= 6  # the last 4 steps, 0.8 s
    mass = 3.0
    sq = tau**2 * up[:, None]
    integral = (sq * 0.2).sum(axis=0)  # [4 * 0.8, sum of the squares of the last four ramp values * 0.2]
    np.testing.assert_allclose(integral[0], 3.2)
    want = np.sum(0.1 / (alpha * 2.0) * integral + 0.9 * sq.max(axis=0)) / mass**2
    assert obj.upstroke_torque_term(t, tau, up, mass, alpha) == pytest.approx(want, rel=1e-12)
    assert obj.upstroke_torque_term(t, tau, up, mass, alpha, gamma=1.0) == pytest.approx(np.sum(integral) / (alpha * 2.0) / mass**2, rel=1e-12)
    assert obj.upstroke_torque_term(t, tau, up, mass, alpha, gamma=0.0) == pytest.approx(np.sum(sq.max(axis=0)) / mass**2, rel=1e-12)


def test_feather_term_time_average():
    t = np.linspace(0.0, 1.0, 11)
    assert obj.feather_term(t, np.full(10, 9.0)) == pytest.approx(9.0)
    b = np.where(np.arange(10) < 5, 9.0, 0.0)
    assert obj.feather_term(t, b) == pytest.approx(4.5)


def test_terms_reject_bad_shapes_and_values():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ParameterError, match="angular_velocity.shape"):
        obj.angular_velocity_term(t, np.zeros((10, 3)), 0.0)
    with pytest.raises(ParameterError, match="times"):
        obj.feather_term(t[::-1], np.zeros(10))
    with pytest.raises(ParameterError, match="backward_sq"):
        obj.feather_term(t, -np.ones(10))
    with pytest.raises(ParameterError, match="mass"):
        obj.upstroke_torque_term(t, np.zeros((10, 2)), np.ones(10, bool), 0.0, 0.5)
    with pytest.raises(ParameterError, match="gamma"):
        obj.angular_velocity_term(t, np.zeros((11, 3)), 0.0, gamma=1.5)
    with pytest.raises(ParameterError, match="position_end"):
        obj.position_term([1.0, np.nan, 0.0], [0.0, 0.0, 0.0])


def test_upstroke_mask_fraction_and_start():
    beat = WingbeatParams(alpha=0.55, duration=0.4)
    t = np.linspace(0.0, 0.4, 4001)[:-1]
    up = obj.upstroke_mask(t, [beat], [0.0])
    assert up[0]  # a beat starts at mid-upstroke (§4.3)
    assert up.mean() == pytest.approx(1 - 0.55, abs=1e-3)
    # the downstroke runs from a quarter (1 - alpha)/2 of the beat in, for alpha of the beat
    first_down = np.flatnonzero(~up)[0]
    assert t[first_down] == pytest.approx(0.4 * (1 - 0.55) / 2, abs=2e-4)


def test_weighted_sum_uses_every_weight():
    terms = obj.ObjectiveTerms(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    w = {"w_p": 1000, "w_v": 10, "w_r": 300, "w_w": 2, "w_u": 1, "w_f": 100}
    assert obj.weighted_sum(terms, w) == 1000 + 20 + 900 + 8 + 5 + 600
    assert terms.weighted(w)["E_r"] == 900
    with pytest.raises(ParameterError, match="weights"):
        obj.weighted_sum(terms, {"w_p": 1})


# --- on a real rollout ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def eagle_rollout():
    bird = load_bird("eagle")
    sim = build(bird)
    beat = bird.default_wingbeat()
    x0 = sim.initial_state()
    traj = sim.rollout(beat_parameters(beat, start=0.0), x0, 0.0, float(beat.duration))
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]), np.array([11.9, 11.9]))
    return bird, beat, traj, path


def _window(traj, k0):
    """The judged window of a trajectory from sample ``k0``: times, position, velocity, quaternion, ω, steps, length."""
    t = np.asarray(traj.times)[k0:]
    return t, traj.position[k0:], traj.velocity[k0:], traj.quaternion[k0:], traj.angular_velocity[k0:], np.diff(t), t[-1] - t[0]


def hand_angle(a, b):
    """The rotation angle between two orientations, written out: 2 acos |<a, b>| of the unit quaternions."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return 2.0 * math.acos(min(1.0, abs(float(a @ b))))


def hand_evaluation(traj, path, weights, mass, beat, k0=0, wind_end=(0.0, 0.0, 0.0)):
    """Every §5.1 term of one window, written out with numpy here (none of workbench.objective's functions).

    ``beat`` starts at t = 0 and is the only one in force; the window starts at sample ``k0``.
    """
    t, pos, vel, quat, omega, dt, span = _window(traj, k0)
    s1 = path.closest(pos[-1])
    speeds = np.linalg.norm(vel, axis=1)
    q_star = desired_orientation(path, s1, speeds[0], speeds[-1], span, wind=np.asarray(wind_end))

    E_p = float(np.sum((pos[-1] - path.point(s1)) ** 2))
    E_v = float(np.sum((vel[-1] - path.velocity(s1)) ** 2))
    E_r = hand_angle(quat[-1], q_star) ** 2
    dpsi = hand_angle(quat[0], q_star)
    w = np.linalg.norm(omega, axis=1)
    E_w = max(0.5 * np.sum(0.5 * (w[1:] + w[:-1]) * dt) + 0.5 * w.max() * span - dpsi, 0.0) ** 2
    # υ: the beat starts at mid-upstroke φ = π (1 + u_α); downstroke while φ mod 2π < 2π u_α
    a = float(beat.alpha)
    phi = np.mod(math.pi * (1 + a) + 2 * math.pi * t[:-1] / float(beat.duration), 2 * math.pi)
    up = phi >= 2 * math.pi * a
    twist = [TREE_DOFS.index("forearm_twist_left"), TREE_DOFS.index("forearm_twist_right")]
    tau_sq = np.asarray(traj.joint_torques)[k0:, twist] ** 2 * up[:, None]
    E_u = float(np.sum(0.1 / (a * span) * (tau_sq * dt[:, None]).sum(axis=0) + 0.9 * tau_sq.max(axis=0))) / mass**2
    E_f = float(np.sum(np.asarray(traj.feather_backward_sq)[k0:] * dt) / span)
    terms = {"E_p": E_p, "E_v": E_v, "E_r": E_r, "E_w": E_w, "E_u": E_u, "E_f": E_f}
    wv = [weights.w_p, weights.w_v, weights.w_r, weights.w_w, weights.w_u, weights.w_f]
    total = sum(wk * terms[k] for wk, k in zip(wv, obj.TERMS))
    return terms, total, dict(s1=s1, q_star=q_star, dpsi=dpsi, point=path.point(s1), velocity=path.velocity(s1))


def assert_matches_hand(ev, hand, weights):
    terms, total, other = hand
    for k in obj.TERMS:
        assert getattr(ev.terms, k) == pytest.approx(terms[k], rel=1e-9, abs=1e-12), k
        assert terms[k] > 0, f"{k} is 0 here: the check would not see a wrong formula"
    assert ev.total == pytest.approx(total, rel=1e-9)
    wv = dict(zip(obj.TERMS, [weights.w_p, weights.w_v, weights.w_r, weights.w_w, weights.w_u, weights.w_f]))
    assert ev.weighted == pytest.approx({k: wv[k] * terms[k] for k in obj.TERMS}, rel=1e-9)
    assert ev.s_end == pytest.approx(other["s1"], rel=1e-12)
    assert ev.start_angle == pytest.approx(other["dpsi"], rel=1e-9)
    np.testing.assert_allclose(ev.desired_orientation, other["q_star"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ev.path_point, other["point"], rtol=1e-12)
    np.testing.assert_allclose(ev.path_velocity, other["velocity"], rtol=1e-12)


def test_evaluate_matches_the_terms_by_hand(eagle_rollout):
    bird, beat, traj, path = eagle_rollout
    assert beat.alpha != 0.5  # E_u's u_α normalisation must show
    ev = obj.evaluate(traj, path, bird.weights, bird.mass, [beat], [0.0])
    end = traj.position[-1]
    assert ev.s_end == pytest.approx(end[0])
    assert ev.terms.E_p == pytest.approx(end[1] ** 2 + end[2] ** 2, rel=1e-9)
    assert ev.terms.E_v == pytest.approx(np.sum((traj.velocity[-1] - [11.9, 0.0, 0.0]) ** 2), rel=1e-9)
    assert_matches_hand(ev, hand_evaluation(traj, path, bird.weights, bird.mass, beat), bird.weights)
    # a window cut later by t0 is judged from there on
    k0 = 100
    ev = obj.evaluate(traj, path, bird.weights, bird.mass, [beat], [0.0], t0=traj.times[k0])
    assert_matches_hand(ev, hand_evaluation(traj, path, bird.weights, bird.mass, beat, k0=k0), bird.weights)


def made_up_trajectory(seed=3, n=40, duration=0.3):
    """A Trajectory stand-in with every field evaluate reads: smooth, turning, in a wind."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n + 1)
    position = np.column_stack([10.0 * t, 0.3 * np.sin(7 * t), -0.5 * t**2]) + [0.0, 0.2, 0.1]
    velocity = np.column_stack([10.0 + 3 * t, 2.1 * np.cos(7 * t), -t])
    yaw, pitch = 0.2 + 0.8 * t, -0.1 + 0.5 * t
    quaternion = np.column_stack([np.zeros_like(t), np.sin(pitch / 2), np.sin(yaw / 2), np.cos(yaw / 2) + np.cos(pitch / 2)])
    quaternion /= np.linalg.norm(quaternion, axis=1)[:, None]
    omega = np.column_stack([3 * np.sin(9 * t), 10 * np.cos(5 * t), 6.0 + t])
    return types.SimpleNamespace(
        times=t,
        position=position,
        velocity=velocity,
        quaternion=quaternion,
        angular_velocity=omega,
        joint_torques=rng.normal(size=(n, len(TREE_DOFS))),
        feather_backward_sq=rng.uniform(0.0, 4.0, n),
        wind=np.column_stack([1.0 + t[:-1], -2.0 + 0 * t[:-1], 0.5 - 2 * t[:-1]]),
    )


def test_evaluate_on_a_made_up_trajectory_every_term_by_hand():
    """u_α = 0.3, a wind, a curved path, a window cut by t0: each term and the total against hand values."""
    bird = load_bird("eagle")
    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [6.0, 0.0, -0.2]]), np.array([10.0, 11.0, 12.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    for k0 in (0, 7):
        t0 = None if k0 == 0 else traj.times[k0]
        ev = obj.evaluate(traj, path, bird.weights, 0.7, [beat], [0.0], t0=t0)
        assert_matches_hand(ev, hand_evaluation(traj, path, bird.weights, 0.7, beat, k0=k0, wind_end=traj.wind[-1]), bird.weights)


def test_torques_and_feather_speeds_recorded_match_the_numpy_reference(eagle_rollout):
    """The compiled step's extra outputs (applied torques, max b²) equal the numpy step's and the feather model's."""
    bird, beat, traj, _ = eagle_rollout
    ref = build(bird, mode="numpy")
    p = beat_parameters(beat, start=0.0)
    k = 40
    x1, y = ref.step(traj.states[k], p, traj.times[k], outputs=True)
    np.testing.assert_allclose(x1, traj.states[k + 1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(y[3:17], traj.joint_torques[k], rtol=1e-9, atol=1e-12)
    sim_state = traj.states[k]
    b = ref.feathers.backward_speeds(sim_state[:21], sim_state[21:41], sim_state[41], sim_state[42:], np.zeros(3))
    assert traj.feather_backward_sq[k] == pytest.approx(float(np.max(b**2)), rel=1e-9, abs=1e-12)
    # the applied torque is the PD law acting: with stable PD, the end-of-step law (q + dt v⁺)
    v1 = traj.states[k + 1][21:41]
    from workbench.simulate import _pd_targets

    qs, qds = _pd_targets(p, traj.times[k] + ref.dt, bird.limits)
    sk = ref.skeleton
    q_pred = np.concatenate([traj.states[k][:7], traj.states[k][7:21] + ref.dt * v1[6:]])
    tau_end = sk.pd_torques(q_pred, v1, qs, qds)[6:]
    np.testing.assert_allclose(traj.joint_torques[k], tau_end, rtol=1e-7, atol=1e-9)


def test_backward_speed_is_the_shaft_component_of_the_tip_segment_motion():
    """A feather moving along its shaft (root to tip) through still air has b = that speed; against it, 0."""
    bird = load_bird("eagle")
    sim = build(bird, mode="numpy")
    x = sim.initial_state(speed=0.0)
    f = sim.feathers
    names = f.feather_names
    # still bird in a head wind of 5 m/s (air moving backward, -x): the tail's shafts point backward (-x),
    # so the rectrices move forward through the air, against their shafts: b = 0 for them
    b = f.backward_speeds(x[:21], x[21:41], x[41], x[42:], np.array([-5.0, 0.0, 0.0]))
    tail = [i for i, n in enumerate(names) if n.startswith("rectrix")]
    assert tail and np.all(b[tail] == 0.0)
    # a tail wind (+x, air overtaking the bird): the tail moves backward through the air along its shafts
    b = f.backward_speeds(x[:21], x[21:41], x[41], x[42:], np.array([5.0, 0.0, 0.0]))
    assert np.all(b[tail] > 3.0) and np.all(b[tail] <= 5.0 + 1e-12)


# --- what mutation testing showed unchecked (benchmarks/mutation.py) ---------------------


def random_quaternions(n, seed):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_rotation_angle_of_general_rotations_and_batches():
    a, b = random_quaternions(5, 1), random_quaternions(5, 2)
    want = [2 * math.acos(min(1.0, abs(float(x @ y)))) for x, y in zip(a, b)]
    np.testing.assert_allclose(obj.rotation_angle(a, b), want, rtol=1e-9)  # (5, 4) in, (5,) out
    np.testing.assert_allclose(obj.rotation_angle(3.0 * a, 0.2 * b), want, rtol=1e-9)  # normalised inside
    assert obj.rotation_angle(a[0], b[0]) == pytest.approx(want[0], rel=1e-9)
    with pytest.raises(ParameterError, match="quaternion"):
        obj.rotation_angle([0, 0, 0, 1], [0, 0, 0, 0])


ZERO3 = [0.0, 0.0, 0.0]
T11 = np.linspace(0.0, 1.0, 11)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: obj.rotation_angle([0, 0, 1], [0, 0, 0, 1]), "qa.shape"),
        (lambda: obj.rotation_angle([0, 0, 0, 1], [0, 0, 1]), "qb.shape"),
        (lambda: obj.rotation_angle([0, 0, np.inf, 1], [0, 0, 0, 1]), "qa"),
        (lambda: obj.position_term([1.0, 2.0], ZERO3), "position_end.shape"),
        (lambda: obj.position_term(ZERO3, [1.0, 2.0]), "path_point.shape"),
        (lambda: obj.position_term(ZERO3, [np.nan, 0, 0]), "path_point"),
        (lambda: obj.velocity_term([1.0, 2.0], ZERO3), "velocity_end.shape"),
        (lambda: obj.velocity_term(ZERO3, [1.0, 2.0]), "path_velocity.shape"),
        (lambda: obj.velocity_term([np.nan, 0, 0], ZERO3), "velocity_end"),
        (lambda: obj.velocity_term(ZERO3, [np.nan, 0, 0]), "path_velocity"),
        (lambda: obj.angular_velocity_term(T11, np.zeros((11, 2)), 0.0), "angular_velocity.shape"),
        (lambda: obj.angular_velocity_term(T11, np.full((11, 3), np.nan), 0.0), "angular_velocity"),
        (lambda: obj.angular_velocity_term([0.0, np.nan], np.zeros((2, 3)), 0.0), "times"),
        (lambda: obj.upstroke_torque_term(T11, np.full((10, 2), np.inf), np.ones(10, bool), 1.0, 0.5), "torques"),
        (lambda: obj.upstroke_torque_term(T11, np.zeros((9, 2)), np.ones(10, bool), 1.0, 0.5), "torques.shape"),
        (lambda: obj.upstroke_torque_term(T11, np.zeros((10, 2)), np.ones(9, bool), 1.0, 0.5), "torques.shape"),
        (lambda: obj.feather_term(T11, np.full(10, np.nan)), "backward_sq"),
        (lambda: obj.feather_term(T11, np.zeros(9)), "backward_sq.shape"),
    ],
)
def test_each_bad_argument_is_named(call, name):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == name


def test_argument_boundaries():
    up = np.ones(1, bool)
    # two times are enough; a repeated time is not
    assert obj.feather_term([0.0, 0.5], [2.0]) == 2.0
    with pytest.raises(ParameterError, match="times"):
        obj.feather_term([0.0, 0.5, 0.5], [1.0, 1.0])
    with pytest.raises(ParameterError, match="times"):
        obj.feather_term([0.0], [])
    # a light bird, any downstroke fraction strictly inside (0, 1), gamma anywhere in [0, 1]
    assert obj.upstroke_torque_term([0.0, 1.0], [[1.0, 1.0]], up, 0.5, 0.5, gamma=0.0) == pytest.approx(2.0 / 0.25)
    for alpha in (0.0, 1.0, 1.5):
        with pytest.raises(ParameterError, match="alpha"):
            obj.upstroke_torque_term([0.0, 1.0], [[1.0, 1.0]], up, 1.0, alpha)
    with pytest.raises(ParameterError, match="gamma"):
        obj.upstroke_torque_term([0.0, 1.0], [[1.0, 1.0]], up, 1.0, 0.5, gamma=-0.1)
    # one DOF given as a plain vector: a column of torques
    assert obj.upstroke_torque_term([0.0, 1.0, 2.0], [3.0, 1.0], [False, True], 1.0, 0.5) == pytest.approx(0.1 / 1.0 * 1.0 + 0.9 * 1.0)


def test_terms_over_a_window_that_does_not_start_at_zero():
    t = np.linspace(2.0, 3.0, 11)
    w = np.tile([0.0, 2.0, 0.0], (11, 1))
    assert obj.angular_velocity_term(t, w, 0.5) == pytest.approx((0.5 * 2.0 + 0.5 * 2.0 * 1.0 - 0.5) ** 2, rel=1e-12)
    assert obj.feather_term(t, np.full(10, 3.0)) == pytest.approx(3.0, rel=1e-12)
    up = np.arange(10) >= 5
    want = 2 * (0.1 / (0.4 * 1.0) * 4.0 * 0.5 + 0.9 * 4.0)
    assert obj.upstroke_torque_term(t, np.full((10, 2), 2.0), up, 1.0, 0.4) == pytest.approx(want, rel=1e-12)


def test_upstroke_mask_follows_each_beat_in_force():
    """Two beats (different u_α and durations), the second starting at 1.25 s: υ from each beat's own phase."""
    b1, b2 = WingbeatParams(alpha=0.5, duration=1.0), WingbeatParams(alpha=0.7, duration=0.4)
    starts = [0.0, 1.25]
    t = np.array([0.0, 0.2, 0.25, 0.5, 0.75, 0.9, 1.0, 1.2, 1.25, 1.3, 1.4, 1.5, 1.6])
    up = obj.upstroke_mask(t, [b1, b2], starts)

    def hand(tk):
        beat, start = (b1, 0.0) if tk < 1.25 else (b2, 1.25)  # a beat is in force from its start on
        phi = (math.pi * (1 + beat.alpha) + 2 * math.pi * (tk - start) / beat.duration) % (2 * math.pi)
        return phi >= 2 * math.pi * beat.alpha - 1e-9  # the upstroke starts at φ = 2π u_α (inclusive)

    np.testing.assert_array_equal(up, [hand(tk) for tk in t])
    assert up[0] and not up[2] and up[4] and up[8]  # at 1.25 s b2 starts mid-upstroke (b1 would be at the start of its downstroke)
    # before the first start the first beat is extended backward
    assert obj.upstroke_mask([-0.1], [b1, b2], starts)[0] == hand(-0.1) == True  # noqa: E712
    # a column of times is read as a vector
    np.testing.assert_array_equal(obj.upstroke_mask(t[:, None], [b1, b2], np.array(starts)[:, None]), up)
    with pytest.raises(ParameterError, match="starts"):
        obj.upstroke_mask(t, [b1, b2], [0.0])
    with pytest.raises(ParameterError, match="starts"):
        obj.upstroke_mask(t, [], [])


def test_terms_read_columns_as_vectors_and_allow_no_torque_dofs():
    t = np.linspace(0.0, 1.0, 11)
    b = np.linspace(0.0, 2.0, 10)
    assert obj.feather_term(t[:, None], b[:, None]) == pytest.approx(obj.feather_term(t, b), rel=1e-15)
    up = np.arange(10) >= 4
    tau = np.linspace(-1.0, 1.0, 20).reshape(10, 2)
    want = obj.upstroke_torque_term(t, tau, up, 2.0, 0.6)
    assert obj.upstroke_torque_term(t[:, None], tau, up[:, None], 2.0, 0.6) == pytest.approx(want, rel=1e-15)
    assert obj.upstroke_torque_term(t, np.zeros((10, 0)), up, 2.0, 0.6) == 0.0


def test_terms_as_a_dict_and_every_form_of_weights():
    terms = obj.ObjectiveTerms(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert terms.as_dict() == {"E_p": 1.0, "E_v": 2.0, "E_r": 3.0, "E_w": 4.0, "E_u": 5.0, "E_f": 6.0}
    w = [1000.0, 10.0, 300.0, 2.0, 1.0, 100.0]
    want = 1000 + 20 + 900 + 8 + 5 + 600
    assert obj.weighted_sum(terms, w) == want  # six numbers
    assert obj.weighted_sum(terms, np.array(w)[None, :]) == want
    assert obj.weighted_sum(terms, load_bird("eagle").weights) == want  # ObjectiveWeights
    assert obj.weighted_sum(terms, [0.0, 0.5, 0.0, 0.0, 0.0, 0.0]) == 1.0  # zero and fractional weights are fine
    for bad in ([1.0] * 5, [1.0] * 7, [1.0, 1.0, 1.0, 1.0, 1.0, -1.0], [1.0, 1.0, np.inf, 1.0, 1.0, 1.0]):
        with pytest.raises(ParameterError, match="weights"):
            obj.weighted_sum(terms, bad)


def test_evaluate_rejects_what_it_cannot_judge():
    bird = load_bird("eagle")
    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]]), np.array([10.0, 10.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    args = (path, bird.weights, 1.0)
    # the last two samples still make a window; the last one alone does not
    ev = obj.evaluate(traj, *args, [beat], [0.0], t0=traj.times[-2])
    assert ev.terms.E_f == pytest.approx(traj.feather_backward_sq[-1])
    with pytest.raises(ParameterError, match="t0"):
        obj.evaluate(traj, *args, [beat], [0.0], t0=traj.times[-1])
    for missing in ("joint_torques", "feather_backward_sq"):
        broken = types.SimpleNamespace(**{**vars(traj), missing: None})
        with pytest.raises(ParameterError, match="trajectory"):
            obj.evaluate(broken, *args, [beat], [0.0])
    for beats in ([], [beat.to_vector()]):
        with pytest.raises(ParameterError, match="beats"):
            obj.evaluate(traj, *args, beats, [0.0])
    # no wind recorded: still air
    calm = types.SimpleNamespace(**{**vars(traj), "wind": None})
    assert obj.evaluate(calm, *args, [beat], [0.0]).desired_orientation == pytest.approx(
        desired_orientation(path, path.closest(traj.position[-1]), *np.linalg.norm(traj.velocity[[0, -1]], axis=1), traj.times[-1])
    )


def test_evaluate_searches_s1_near_the_hint():
    """A path that comes back near itself: with s_hint and window the end is matched on the leg the bird is on."""
    bird = load_bird("eagle")
    traj = made_up_trajectory()
    end = traj.position[-1]
    # out along +x to 20 m, then back 0.5 m higher (z): the return leg passes nearer the end point
    pts = np.array([[0.0, 0.0, end[2] - 0.6], [20.0, 0.0, end[2] - 0.6], [21.0, 0.0, end[2] - 0.3], [0.0, 0.0, end[2] - 0.1]])
    path = FlightPath(pts, np.full(4, 10.0))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    free = obj.evaluate(traj, path, bird.weights, 1.0, [beat], [0.0])
    near = obj.evaluate(traj, path, bird.weights, 1.0, [beat], [0.0], s_hint=end[0], window=3.0)
    assert free.s_end > 25.0 and abs(near.s_end - end[0]) < 1.0
    assert near.s_end == pytest.approx(path.closest(end, s_hint=end[0], window=3.0))


def test_evaluate_passes_the_previous_facing_on_a_vertical_path():
    bird = load_bird("eagle")
    traj = types.SimpleNamespace(**{**vars(made_up_trajectory()), "wind": None})  # calm: the airspeed is vertical too
    end = traj.position[-1]
    path = FlightPath(np.array([end - [0.0, 0.0, 5.0], end + [0.0, 0.0, 5.0]]), np.array([10.0, 10.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    got = {}
    for forward in ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)):
        ev = obj.evaluate(traj, path, bird.weights, 1.0, [beat], [0.0], previous_forward=np.array(forward))
        speeds = np.linalg.norm(traj.velocity[[0, -1]], axis=1)
        want = desired_orientation(path, ev.s_end, *speeds, traj.times[-1], previous_forward=np.array(forward))
        np.testing.assert_allclose(ev.desired_orientation, want, rtol=1e-12, atol=1e-15)
        got[forward] = ev.desired_orientation
    assert obj.rotation_angle(*got.values()) > 0.5  # the facing kept differs


# --- the smooth E (objective.Smoothing, for gradient methods) against its formulas written out here -------


def softplus(x, k):
    """``log(1 + e^(k x)) / k``, written independently of ``smooth_ramp``'s form."""
    return np.logaddexp(0.0, k * np.asarray(x, dtype=float)) / k


def power_mean(x, weights, k):
    """``(Σ w x^k / Σ w)^(1/k)`` down the first axis (per column)."""
    x, weights = np.asarray(x, dtype=float), np.asarray(weights, dtype=float)
    weights = weights.reshape((-1,) + (1,) * (x.ndim - 1))
    return (np.sum(weights * x**k, axis=0) / np.sum(weights)) ** (1.0 / k)


def logistic_upstroke(phi, alpha, k):
    """σ(k d), d the signed phase distance into the upstroke [2π u_α, 2π), to its nearer end."""
    up = 2 * math.pi * alpha
    d = np.where(phi >= up, np.minimum(phi - up, 2 * math.pi - phi), -np.minimum(phi, up - phi))
    return 1.0 / (1.0 + np.exp(-k * d))


def test_smoothing_takes_only_a_positive_finite_sharpness():
    import casadi

    for bad in (0.0, -1.0, float("nan"), float("inf"), "20", None):
        with pytest.raises(ParameterError, match="sharpness"):
            obj.Smoothing(bad)
    assert obj.Smoothing().sharpness == 20.0
    assert obj.Smoothing(np.float64(3.5)).sharpness == 3.5 and obj.Smoothing(7).sharpness == 7
    obj.Smoothing(casadi.SX.sym("k"))  # one compiled objective for every sharpness


@pytest.mark.parametrize("k", [0.5, 4.0, 40.0])
def test_smooth_ramp_is_softplus(k):
    x = np.array([-30.0, -2.0, -0.1, 0.0, 0.05, 1.0, 25.0])
    np.testing.assert_allclose(obj.smooth_ramp(x, obj.Smoothing(k)), softplus(x, k), rtol=1e-12, atol=1e-15)  # log(1 + e^-kx) rounds below 1e-15
    np.testing.assert_array_equal(obj.smooth_ramp(x), np.maximum(x, 0.0))  # no smoothing: the ramp itself


def test_smooth_max_is_the_time_weighted_power_mean():
    x = np.array([[0.2, 3.0], [1.5, 0.1], [0.7, 2.0], [1.4, 0.0]])
    w = np.array([0.5, 2.0, 1.0, 0.25])
    for k in (1.0, 3.0, 30.0):
        got = obj.smooth_max(x, w[:, None], obj.Smoothing(k))
        np.testing.assert_allclose(got, power_mean(x, w, k), rtol=1e-12)
        np.testing.assert_allclose(obj.smooth_max(x[:, 0], w, obj.Smoothing(k)), power_mean(x[:, 0], w, k), rtol=1e-12)
    np.testing.assert_array_equal(obj.smooth_max(x, None), [1.5, 3.0])
    # all zero: 0, not NaN (the power mean is taken relative to the exact max)
    np.testing.assert_array_equal(obj.smooth_max(np.zeros((3, 2)), np.ones((3, 1)), obj.Smoothing(5.0)), [0.0, 0.0])


def test_smooth_max_on_casadi_columns_is_the_numpy_one():
    import casadi

    x = np.array([[0.2, 3.0], [1.5, 0.1], [0.7, 2.0]])
    w = np.array([0.5, 2.0, 1.0])
    X = casadi.SX.sym("x", 3, 2)
    f = casadi.Function("f", [X], [obj.smooth_max(X, casadi.DM(w), obj.Smoothing(6.0))])
    np.testing.assert_allclose(np.asarray(f(x)).reshape(-1), power_mean(x, w, 6.0), rtol=1e-12)


def test_smooth_upstroke_indicator_is_a_logistic_of_the_phase_distance():
    alpha, k = 0.3, 7.0
    phi = np.array([0.0, 0.05, 0.5, 0.59, 0.61, 0.7, 1.2, 1.9, 1.99]) * math.pi
    smooth = obj.upstroke_indicator(phi, alpha, obj.Smoothing(k))
    np.testing.assert_allclose(smooth, logistic_upstroke(phi, alpha, k), rtol=1e-12, atol=1e-15)  # tanh's and exp's roundings near 0
    assert smooth[0] == 0.5  # φ = 0 = 2π: on the downstroke's start, the upstroke's end
    assert (smooth[phi >= 0.6 * math.pi] > 0.5).all() and (smooth[1:][phi[1:] < 0.6 * math.pi] < 0.5).all()
    np.testing.assert_array_equal(obj.upstroke_indicator(phi, alpha), phi >= 0.6 * math.pi)


def test_smooth_upstroke_mask_follows_each_beat():
    beats = [WingbeatParams(alpha=0.3, duration=0.2), WingbeatParams(alpha=0.6, duration=0.1)]
    starts = [0.0, 0.2]
    t = np.linspace(-0.05, 0.35, 57)
    k = 9.0
    mask = obj.upstroke_mask(t, beats, starts, smoothing=obj.Smoothing(k))
    assert mask.dtype == float
    which = np.where(t < 0.2, 0, 1)
    a = np.array([beats[i].alpha for i in which])
    T = np.array([beats[i].duration for i in which])
    phi = np.mod(math.pi * (1 + a) + 2 * math.pi * (t - np.array(starts)[which]) / T, 2 * math.pi)
    expected = np.array([logistic_upstroke(p, ai, k) for p, ai in zip(phi, a)])
    np.testing.assert_allclose(mask, expected, rtol=1e-12, atol=1e-15)


def test_smooth_angular_velocity_term_by_hand():
    t = np.array([0.0, 0.01, 0.03, 0.04, 0.07])
    w = np.array([[1.0, 0.0, 0.0], [0.0, 3.0, 4.0], [2.0, 2.0, 1.0], [0.0, 0.0, 0.5], [6.0, 0.0, 0.0]])
    speed = np.linalg.norm(w, axis=1)
    dt = np.diff(t)
    trapezoid = np.concatenate([[dt[0] / 2], (dt[1:] + dt[:-1]) / 2, [dt[-1] / 2]])
    for k, dpsi, gamma in ((3.0, 0.05, 0.5), (12.0, 0.3, 0.2)):
        excess = gamma * np.sum(0.5 * (speed[1:] + speed[:-1]) * dt) + (1 - gamma) * power_mean(speed, trapezoid, k) * 0.07 - dpsi
        got = obj.angular_velocity_term(t, w, dpsi, gamma, smoothing=obj.Smoothing(k))
        assert got == pytest.approx(float(softplus(excess, k)) ** 2, rel=1e-12)
        assert got != pytest.approx(obj.angular_velocity_term(t, w, dpsi, gamma), rel=1e-3)  # the smooth one is another number


def test_smooth_upstroke_torque_term_by_hand():
    t = np.array([0.0, 0.02, 0.03, 0.06, 0.08])
    tau = np.array([[1.0, -2.0], [0.5, 3.0], [-4.0, 0.2], [2.0, 1.0]])
    up = np.array([0.1, 0.9, 0.6, 0.0])
    mass, alpha, gamma, k = 1.7, 0.35, 0.1, 5.0
    dt = np.diff(t)
    sq = tau**2 * up[:, None]
    per_dof = gamma / (alpha * 0.08) * (sq * dt[:, None]).sum(axis=0) + (1 - gamma) * power_mean(sq, dt, k)
    got = obj.upstroke_torque_term(t, tau, up, mass, alpha, gamma, smoothing=obj.Smoothing(k))
    assert got == pytest.approx(per_dof.sum() / mass**2, rel=1e-12)


def hand_smooth_evaluation(traj, path, weights, mass, beat, k, k0=0, wind_end=(0.0, 0.0, 0.0)):
    """The smooth E of one window, written out here: softplus ramps, power-mean maxima, the logistic upstroke."""
    from workbench.path import desired_orientation_from_frame, facing_fallback

    t, pos, vel, quat, omega, dt, span = _window(traj, k0)
    s1 = path.closest(pos[-1])
    speeds = np.linalg.norm(vel, axis=1)
    tangent, curvature, normal = path.frame(s1)
    q_star = desired_orientation_from_frame(
        tangent, curvature * normal, path.speed(s1), speeds[0], speeds[-1], span, wind=np.asarray(wind_end),
        fallback_heading=facing_fallback(path, s1), ramp=lambda x: softplus(x, k),
    )  # fmt: skip
    q_star = np.asarray(q_star, dtype=float).reshape(4)

    dpsi = hand_angle(quat[0], q_star)
    w = np.linalg.norm(omega, axis=1)
    trapezoid = np.concatenate([[dt[0] / 2], (dt[1:] + dt[:-1]) / 2, [dt[-1] / 2]])
    E_w = float(softplus(0.5 * np.sum(0.5 * (w[1:] + w[:-1]) * dt) + 0.5 * power_mean(w, trapezoid, k) * span - dpsi, k)) ** 2
    a = float(beat.alpha)
    phi = np.mod(math.pi * (1 + a) + 2 * math.pi * t[:-1] / float(beat.duration), 2 * math.pi)
    twist = [TREE_DOFS.index("forearm_twist_left"), TREE_DOFS.index("forearm_twist_right")]
    sq = np.asarray(traj.joint_torques)[k0:, twist] ** 2 * logistic_upstroke(phi, a, k)[:, None]
    E_u = float(np.sum(0.1 / (a * span) * (sq * dt[:, None]).sum(axis=0) + 0.9 * power_mean(sq, dt, k))) / mass**2
    terms = {
        "E_p": float(np.sum((pos[-1] - path.point(s1)) ** 2)),
        "E_v": float(np.sum((vel[-1] - path.velocity(s1)) ** 2)),
        "E_r": hand_angle(quat[-1], q_star) ** 2,
        "E_w": E_w,
        "E_u": E_u,
        "E_f": float(np.sum(np.asarray(traj.feather_backward_sq)[k0:] * dt) / span),
    }
    wv = [weights.w_p, weights.w_v, weights.w_r, weights.w_w, weights.w_u, weights.w_f]
    total = sum(wk * terms[key] for wk, key in zip(wv, obj.TERMS))
    return terms, total, dict(s1=s1, q_star=q_star, dpsi=dpsi, point=path.point(s1), velocity=path.velocity(s1))


def test_smooth_evaluate_on_a_made_up_trajectory_every_term_by_hand():
    """evaluate(smoothing=...) against the smooth formulas, and visibly apart from the exact E (else nothing is checked)."""
    bird = load_bird("eagle")
    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [6.0, 0.0, -0.2]]), np.array([10.0, 11.0, 12.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    k = 6.0
    for k0 in (0, 7):
        t0 = None if k0 == 0 else traj.times[k0]
        ev = obj.evaluate(traj, path, bird.weights, 0.7, [beat], [0.0], t0=t0, smoothing=obj.Smoothing(k))
        hand = hand_smooth_evaluation(traj, path, bird.weights, 0.7, beat, k, k0=k0, wind_end=traj.wind[-1])
        assert_matches_hand(ev, hand, bird.weights)
        exact = obj.evaluate(traj, path, bird.weights, 0.7, [beat], [0.0], t0=t0)
        for key in ("E_r", "E_w", "E_u"):  # what smoothing changes here: the braking ramp, the maxima, the indicator
            assert getattr(ev.terms, key) != pytest.approx(getattr(exact.terms, key), rel=1e-4), key


def test_smooth_evaluate_tends_to_the_exact_one():
    bird = load_bird("eagle")
    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [6.0, 0.0, -0.2]]), np.array([10.0, 11.0, 12.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    exact = obj.evaluate(traj, path, bird.weights, 0.7, [beat], [0.0])
    sharp = obj.evaluate(traj, path, bird.weights, 0.7, [beat], [0.0], smoothing=obj.Smoothing(1e4))
    np.testing.assert_allclose(sharp.terms.as_array(), exact.terms.as_array(), rtol=2e-3)
    np.testing.assert_allclose(sharp.desired_orientation, exact.desired_orientation, atol=1e-4)


def _window_pieces(traj, path, beat, k0, smoothing):
    """window_terms' arguments from a trajectory, the way evaluate computes them."""
    ev = obj.evaluate(traj, path, load_bird("eagle").weights, 0.7, [beat], [0.0], t0=traj.times[k0], smoothing=smoothing)
    t = np.asarray(traj.times)[k0:]
    twist = [TREE_DOFS.index("forearm_twist_left"), TREE_DOFS.index("forearm_twist_right")]
    up = obj.upstroke_mask(t[:-1], [beat], [0.0], smoothing=smoothing)
    pieces = (
        t, traj.position[-1], traj.velocity[-1], traj.quaternion[k0], traj.quaternion[-1], traj.angular_velocity[k0:],
        np.asarray(traj.joint_torques)[k0:, twist], up.astype(float), np.asarray(traj.feather_backward_sq)[k0:],
        ev.path_point, ev.path_velocity, ev.desired_orientation, 0.7, float(beat.alpha),
    )  # fmt: skip
    return ev, pieces


@pytest.mark.parametrize("sharpness", [None, 6.0])
def test_window_terms_are_evaluates_terms(sharpness):
    """The shim's six terms (the symbolic objective's) from evaluate's own pieces: the same numbers, numpy and CasADi."""
    import casadi

    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [6.0, 0.0, -0.2]]), np.array([10.0, 11.0, 12.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    smoothing = None if sharpness is None else obj.Smoothing(sharpness)
    ev, pieces = _window_pieces(traj, path, beat, 5, smoothing)
    got = obj.window_terms(*pieces, smoothing=smoothing)
    np.testing.assert_allclose([float(g) for g in got], ev.terms.as_array(), rtol=1e-11)
    # CasADi: every array a symbol of its numpy shape's CasADi form, evaluated at the same numbers
    t, p1, v1, qa, qb, w, tau, up, b, point, vel, qd, mass, alpha = pieces
    n = len(t) - 1
    syms = [casadi.SX.sym(name, *shape) for name, shape in (
        ("t", (n + 1, 1)), ("p1", (1, 3)), ("v1", (1, 3)), ("qa", (1, 4)), ("qb", (1, 4)), ("w", (n + 1, 3)),
        ("tau", (n, 2)), ("up", (n, 1)), ("b", (n, 1)), ("point", (1, 3)), ("vel", (1, 3)), ("qd", (1, 4)),
    )]  # fmt: skip
    f = casadi.Function("terms", syms, list(obj.window_terms(*syms, mass, alpha, smoothing=smoothing)))
    values = [t[:, None], p1[None], v1[None], qa[None], qb[None], w, tau, up[:, None], b[:, None], point[None], vel[None], qd[None]]
    np.testing.assert_allclose([float(x) for x in f(*values)], ev.terms.as_array(), rtol=1e-10)


def test_window_terms_take_their_gammas():
    traj = made_up_trajectory()
    path = FlightPath(np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [6.0, 0.0, -0.2]]), np.array([10.0, 11.0, 12.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    ev, pieces = _window_pieces(traj, path, beat, 0, None)
    t, w, tau, up = pieces[0], pieces[5], pieces[6], pieces[7]
    got = obj.window_terms(*pieces, gamma_w=0.2, gamma_u=0.7)
    assert float(got[3]) == pytest.approx(obj.angular_velocity_term(t, w, ev.start_angle, 0.2), rel=1e-12)
    assert float(got[4]) == pytest.approx(obj.upstroke_torque_term(t, tau, up.astype(bool), 0.7, 0.3, 0.7), rel=1e-12)
    assert float(got[3]) != pytest.approx(ev.terms.E_w, rel=1e-3) and float(got[4]) != pytest.approx(ev.terms.E_u, rel=1e-3)


def test_rotation_angle_normalises_and_rejects_any_zero_quaternion_of_a_batch():
    rng = np.random.default_rng(11)
    a, b = rng.normal(size=(5, 4)), rng.normal(size=(5, 4))
    unit = obj.rotation_angle(a / np.linalg.norm(a, axis=1)[:, None], b / np.linalg.norm(b, axis=1)[:, None])
    np.testing.assert_allclose(obj.rotation_angle(3.0 * a, 0.25 * b), unit, rtol=1e-12)  # any length: the same orientations
    np.testing.assert_allclose(obj._rotation_angle(3.0 * a, 0.25 * b), unit, rtol=1e-12)
    for zeroed in (a, b):
        bad = zeroed.copy()
        bad[2] = 0.0
        with pytest.raises(ParameterError, match="quaternion"):
            obj.rotation_angle(bad if zeroed is a else a, bad if zeroed is b else b)


def test_symbolic_rotation_angle_squared_has_a_zero_gradient_at_equal_orientations():
    """E_r = ψ² on CasADi (the gradient optimizers'): finite, zero derivative where ψ = 0, and ψ itself elsewhere."""
    import casadi

    qa, qb = casadi.SX.sym("qa", 1, 4), casadi.SX.sym("qb", 1, 4)
    psi = obj._rotation_angle(qa, qb)
    f = casadi.Function("f", [qa, qb], [psi, casadi.jacobian(psi**2, qa)])
    q = np.array([[0.1, -0.3, 0.2, 0.9]]) / np.linalg.norm([0.1, -0.3, 0.2, 0.9])
    value, grad = f(q, q)
    assert float(value) == 0.0
    assert np.all(np.isfinite(np.asarray(grad))) and np.allclose(np.asarray(grad), 0.0)
    other = np.array([[0.5, 0.1, -0.2, 0.8]])
    assert float(f(q, other)[0]) == pytest.approx(float(obj.rotation_angle(q[0], other[0])), rel=1e-12)


def test_smooth_evaluate_passes_the_previous_facing_on_a_vertical_path():
    """The smooth E's q* on a vertical path keeps the previous facing too (the exact E's test above, smoothed)."""
    bird = load_bird("eagle")
    traj = types.SimpleNamespace(**{**vars(made_up_trajectory()), "wind": None})
    end = traj.position[-1]
    path = FlightPath(np.array([end - [0.0, 0.0, 5.0], end + [0.0, 0.0, 5.0]]), np.array([10.0, 10.0]))
    beat = WingbeatParams(alpha=0.3, duration=0.12)
    got = {}
    for forward in ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)):
        facing = np.array(forward)
        smooth = obj.evaluate(traj, path, bird.weights, 1.0, [beat], [0.0], previous_forward=facing, smoothing=obj.Smoothing(1e4))
        exact = obj.evaluate(traj, path, bird.weights, 1.0, [beat], [0.0], previous_forward=facing)
        assert obj.rotation_angle(smooth.desired_orientation, exact.desired_orientation) < 1e-3
        got[forward] = smooth.desired_orientation
    assert obj.rotation_angle(*got.values()) > 0.5  # the facing kept differs
