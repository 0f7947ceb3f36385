"""The six terms of the objective (§5.1) on hand-made data with known values, and on a real rollout."""

from __future__ import annotations

import math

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


def test_evaluate_matches_the_terms_by_hand(eagle_rollout):
    bird, beat, traj, path = eagle_rollout
    ev = obj.evaluate(traj, path, bird.weights, bird.mass, [beat], [0.0])
    end = traj.position[-1]
    s1 = path.closest(end)
    assert ev.s_end == pytest.approx(end[0])
    assert ev.terms.E_p == pytest.approx(end[1] ** 2 + end[2] ** 2, rel=1e-9)
    assert ev.terms.E_v == pytest.approx(np.sum((traj.velocity[-1] - [11.9, 0.0, 0.0]) ** 2), rel=1e-9)
    speeds = np.linalg.norm(traj.velocity, axis=1)
    q_star = desired_orientation(path, s1, speeds[0], speeds[-1], traj.times[-1])
    assert ev.terms.E_r == pytest.approx(obj.rotation_angle(traj.quaternion[-1], q_star) ** 2, rel=1e-9)
    twist = [TREE_DOFS.index(d) for d in obj.TWIST_DOFS]
    up = obj.upstroke_mask(traj.times[:-1], [beat], [0.0])
    assert ev.terms.E_u == pytest.approx(obj.upstroke_torque_term(traj.times, traj.joint_torques[:, twist], up, bird.mass, beat.alpha))
    assert ev.terms.E_f == pytest.approx(obj.feather_term(traj.times, traj.feather_backward_sq))
    w = bird.weights
    assert ev.total == pytest.approx(
        w.w_p * ev.terms.E_p + w.w_v * ev.terms.E_v + w.w_r * ev.terms.E_r + w.w_w * ev.terms.E_w + w.w_u * ev.terms.E_u + w.w_f * ev.terms.E_f
    )
    assert all(np.isfinite(ev.terms.as_array())) and all(v >= 0 for v in ev.terms.as_array())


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
