"""The trim wingbeat (workbench.optimize.periodic): a periodic cruise beat by multiple shooting of the simulator's step.

Most tests use the eagle with a 15 ms step (numpy mode: nothing is compiled
for the simulator itself) and 24 steps per beat in 2 intervals of 12: the
trim's compiled interval is then one pair of libraries (built once, 1-3 min
of gcc on a cold cache, then cached). Its steps are several times the
bird's Table 2 step: these tests check the machinery (the discrete step, its
derivatives, the constraints), not the physics of a trim beat
(benchmarks/trim_beats.py). The tests marked slow share one IPOPT solve
(about 40 iterations: 30-80 s, with the machine's load).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import ParameterError
from workbench.optimize import periodic
from workbench.optimize.periodic import (
    MirrorCoordinates,
    TrimBeat,
    annealed_cruise_beat,
    compare_with_annealed,
    trim_beat,
)
from workbench.results import load
from workbench.simulate import build
from workbench.state import StateLayout
from workbench.wingbeat import WingbeatParams

FLIGHTS = Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights"
STEPS, KNOTS = 24, 2
NAMES = WingbeatParams.names(symmetric=True)
#: The trim test's free parameters (dihedral, duration, tail bend: lift, thrust, pitch); the rest held.
FREE = ("u1_d", "u1_u", "uT", "u6_d")
#: Its start: the default beat with these values, near the trim this problem has (found from the default
#: beat in 182 IPOPT iterations, 5 min; from here about 40, so the test takes about a minute).
NEAR = {"u1_d": 0.46, "u1_u": 0.48, "uT": 0.062, "u6_d": 0.52}


@pytest.fixture(scope="module")
def coarse():
    return build("eagle", dt=0.015, mode="numpy")


def start_vector(sim):
    w = sim.bird.default_wingbeat().to_vector(symmetric=True)
    for name, value in NEAR.items():
        w[NAMES.index(name)] = value
    return w


@pytest.fixture(scope="module")
def interval(coarse):
    mirror = MirrorCoordinates(coarse)
    eps = periodic._work_smoothing(coarse, coarse.bird.reference.cruise_speed)  # as trim_beat: one library for both
    return mirror, periodic._Interval(coarse, mirror, STEPS // KNOTS, eps, "auto")


# --- the symmetric half of the state --------------------------------------------------------


def test_the_symmetric_half_round_trips_and_names_the_lateral_entries(coarse):
    mirror = MirrorCoordinates(coarse)
    lateral = {coarse.names[i] for i in mirror.lateral}
    assert lateral == {"trunk_y", "trunk_qx", "trunk_qz", "trunk_vy", "trunk_roll_rate", "trunk_yaw_rate", "tail_twist", "tail_twist_rate"}
    assert mirror.n == 1 + 3 + 7 + 7 + 1 + coarse.n_f // 2
    rng = np.random.default_rng(1)
    z = rng.normal(size=mirror.n) * 0.3
    x = mirror.expand(z, (1.0, 0.0, -2.0))
    assert mirror.asymmetry(mirror.expand(z, (1.0, 0.5, -2.0))) == 0.5  # a sideways drift
    np.testing.assert_allclose(mirror.reduce(x), z, rtol=0, atol=1e-15)
    assert mirror.asymmetry(x) == 0.0
    np.testing.assert_allclose(np.linalg.norm(x[StateLayout.QUATERNION]), 1.0, rtol=0, atol=1e-15)
    x[coarse.names.index("trunk_roll_rate")] = 0.25
    assert mirror.asymmetry(x) == 0.25


def test_a_symmetric_beat_from_a_symmetric_state_stays_symmetric():
    """Why the knots may hold only the left half: the right side and the lateral motion follow exactly."""
    sim = build("eagle")
    mirror = MirrorCoordinates(sim)
    beat = sim.bird.default_wingbeat()
    x0 = periodic._on_pattern(sim, beat, sim.bird.reference.cruise_speed)
    assert mirror.asymmetry(x0) == 0.0
    traj = sim.simulate(beat, x0=x0, duration=2 * beat.duration)
    assert max(mirror.asymmetry(x) for x in traj.states) < 1e-12


# --- the compiled interval --------------------------------------------------------------------


def test_the_interval_rolls_out_the_simulators_own_step(coarse, interval):
    """The trim's interval is Simulator.simulate's step at dt = u_T / steps, evaluated by compiled C against numpy."""
    mirror, iv = interval
    w = start_vector(coarse)
    beat = WingbeatParams.from_vector(w, symmetric=True)
    x0 = periodic._on_pattern(coarse, beat, 11.9)
    out = iv.rollout(mirror.reduce(x0), w, [0, STEPS])
    states = np.asarray(out[3]).T
    reference = build("eagle", dt=float(beat.duration) / STEPS, mode="numpy").simulate(beat, x0=x0, duration=(STEPS // KNOTS) * float(beat.duration) / STEPS)
    assert reference.states.shape == states.shape
    # Two evaluators of one discrete step: numpy against CasADi's C; over 12 steps they agree to roundoff.
    np.testing.assert_allclose(states, reference.states, rtol=0, atol=1e-9 * np.abs(reference.states).max())
    np.testing.assert_allclose(np.asarray(out[4]).T[:, :3], reference.aero_force, rtol=0, atol=1e-8 * np.abs(reference.aero_force).max())


def test_the_interval_sensitivities_match_central_differences(coarse, interval):
    mirror, iv = interval
    w = start_vector(coarse)
    z = mirror.reduce(periodic._on_pattern(coarse, WingbeatParams.from_vector(w, symmetric=True), 11.9))
    timing = [STEPS // KNOTS, STEPS]
    blocks = iv.sensitivities(z, w, timing)
    value = lambda zz, ww: np.concatenate([np.asarray(o).ravel() for o in iv.rollout(zz, ww, timing)[:3]])
    J_z = np.vstack([blocks[0], blocks[3], blocks[6]])
    J_w = np.vstack([blocks[1], blocks[4], blocks[7]])
    for i in (0, 1, mirror.names.index("elbow_bend_left"), mirror.names.index("shoulder_dihedral_left_rate"), mirror.n - 1):
        h = 1e-6 * max(1.0, abs(z[i]))
        e = np.zeros_like(z)
        e[i] = h
        fd = (value(z + e, w) - value(z - e, w)) / (2 * h)
        np.testing.assert_allclose(J_z[:, i], fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())
    for name in ("u1_d", "uT", "u6_d"):
        i = NAMES.index(name)
        h = 1e-6
        e = np.zeros_like(w)
        e[i] = h
        fd = (value(z, w + e) - value(z, w - e)) / (2 * h)
        np.testing.assert_allclose(J_w[:, i], fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())


# --- a solved trim beat -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def solved(coarse):
    fixed = [n for n in NAMES if n not in FREE and n != "u7"]
    return trim_beat(coarse, steps=STEPS, knots=KNOTS, start=start_vector(coarse), fixed=fixed, tol=1e-4, evaluate=False)


@pytest.mark.slow  # one IPOPT solve of a small trim: about 40 iterations, 30-80 s
def test_the_trim_beat_is_periodic_to_the_constraint_tolerance(solved):
    assert solved.success, solved.status
    # IPOPT's constr_viol_tol is 1e-9 on the scaled defects (entries scaled by their range over the beat, <= ~30).
    assert solved.continuity_defect < 1e-7
    assert solved.periodicity_defect < 1e-7
    assert solved.iterations == len(solved.history) - 1
    assert np.all(np.isfinite(solved.history.values))


@pytest.mark.slow
def test_the_trim_beat_keeps_its_bounds_speed_and_level(solved, coarse):
    lower, upper = WingbeatParams.bounds(symmetric=True)
    w = solved.beat.to_vector(symmetric=True)
    assert np.all(w >= lower) and np.all(w <= upper)
    start = start_vector(coarse)
    held = [i for i, n in enumerate(NAMES) if n not in FREE]
    lo, hi = coarse.bird.limits.tail_twist
    start[NAMES.index("u7")] = -lo / (hi - lo)
    np.testing.assert_array_equal(w[held], start[held])
    assert w[NAMES.index("uT")] <= 1.5 * STEPS * coarse.dt  # max_step
    p = solved.trajectory.position
    np.testing.assert_allclose((p[-1, 0] - p[0, 0]) / solved.duration, coarse.bird.reference.cruise_speed, rtol=1e-8)
    assert abs(p[-1, 2] - p[0, 2]) < 1e-7
    assert solved.speed == coarse.bird.reference.cruise_speed
    assert abs(solved.lift_to_weight - 1.0) < 0.05  # a level periodic flight carries its weight (to O(dt))


@pytest.mark.slow
def test_the_ordinary_simulator_reproduces_the_nlp_end_state(solved):
    """Simulator.simulate with dt = u_T / steps, from the trim's start state, for one beat."""
    sim = build("eagle", dt=solved.dt, mode="numpy")
    traj = sim.simulate(solved.beat, x0=solved.start_state)
    assert len(traj.times) == STEPS + 1
    scale = np.abs(solved.trajectory.states).max()
    # The same discrete step, numpy against compiled C from the same state: roundoff only (measured 2e-14 at a scale of 120).
    np.testing.assert_allclose(traj.states, solved.trajectory.states, rtol=0, atol=1e-12 * scale)
    # The NLP's own end rolls the last interval out from its knot, which differs from the previous interval's
    # end by the continuity defect (~3e-9); an interval carries that error to its end amplified by its
    # sensitivity to the knot (measured: 0.3x here). Allowed: 100x the defect.
    np.testing.assert_allclose(traj.states[-1], solved.end_state, rtol=0, atol=100 * solved.continuity_defect + 1e-12 * scale)


@pytest.mark.slow
def test_a_trim_beat_compares_with_the_annealed_cruise_beat(solved):
    c = compare_with_annealed(solved, FLIGHTS / "eagle-cruise")
    flight = load(FLIGHTS / "eagle-cruise")
    assert c["annealed_beat"] == annealed_cruise_beat(flight)
    assert c["annealed"]["frequency_hz"] == pytest.approx(1 / flight.beat_durations[c["annealed_beat"]])
    assert c["trim"]["frequency_hz"] == pytest.approx(solved.frequency)
    for side in ("trim", "annealed"):
        first = c[side]["first_beat"]
        assert set(first) >= {"E", "E_p", "E_f", "power_w", "lift_to_weight"}
        assert math.isfinite(c[side]["tethered_lift_to_weight"])
    # The annealed beat's E as the first beat of eagle-cruise: what the synthesis judged beat 0 by, for beat 0.
    c0 = compare_with_annealed(solved, flight, beat=0)
    assert c0["annealed"]["first_beat"]["E"] == pytest.approx(flight.summary["per_beat"][0]["E"], rel=1e-9)


@pytest.mark.slow
def test_a_trim_beat_warm_starts_the_same_problem_at_its_solution(solved, coarse):
    fixed = [n for n in NAMES if n not in FREE and n != "u7"]
    again = trim_beat(coarse, steps=STEPS, knots=KNOTS, start=solved, fixed=fixed, tol=1e-4, evaluate=False)
    assert again.success and again.iterations <= 5, (again.status, again.iterations)
    np.testing.assert_allclose(again.beat.to_vector(symmetric=True), solved.beat.to_vector(symmetric=True), rtol=0, atol=1e-4)


def test_the_work_objective_and_a_free_speed_run(coarse):
    """Two IPOPT iterations (not a solve): the work objective is the mean smoothed |τ q̇| (W), the speed what the beat flew."""
    fixed = [n for n in NAMES if n not in FREE and n != "u7"]
    r = trim_beat(coarse, "free", "work", steps=STEPS, knots=KNOTS, start=start_vector(coarse), fixed=fixed, max_iter=2, evaluate=False)
    assert r.objective == "work" and r.iterations == 2 and not r.success
    # sqrt(P² + ε²) - ε lies within ε below |P| per joint and step: the objective is the absolute power, to 14 ε.
    eps = periodic._work_smoothing(coarse, coarse.bird.reference.cruise_speed)
    assert r.power_absolute - 14 * eps <= r.objective_value <= r.power_absolute
    # A free speed is what the NLP's knots flew: their displacement over the beat.
    assert r.speed == pytest.approx((r.end_state[0] - r.start_state[0]) / r.duration, rel=1e-12)
    assert math.isnan(r.E) and math.isnan(r.tethered_lift_to_weight)


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "options, parameter",
    [
        ({"objective": "lift"}, "objective"),
        ({"knots": 0}, "knots"),
        ({"knots": 2.5}, "knots"),
        ({"steps": 25, "knots": 2}, "steps"),
        ({"steps": 0}, "steps"),
        ({"speed": -3.0}, "speed"),
        ({"speed": "fast"}, "speed"),
        ({"fixed": ["u9"]}, "fixed"),
        ({"fixed": ["u7"]}, "fixed"),
        ({"fixed": {"uT": 5.0}}, "fixed['uT']"),
        ({"duration_range": (0.5, 0.1)}, "duration_range"),
        ({"duration_range": "short"}, "duration_range"),
        ({"start": [0.5, 0.5]}, "start"),
        ({"start": "default"}, "start"),
        ({"max_step": 0.0}, "max_step"),
        ({"max_iter": 0}, "max_iter"),
        ({"tol": -1.0}, "tol"),
        ({"mode": "fast"}, "mode"),
    ],
)
def test_bad_input_is_a_parameter_error_naming_it(coarse, options, parameter):
    with pytest.raises(ParameterError) as e:
        trim_beat(coarse, **options)
    assert e.value.parameter == parameter


def test_too_few_steps_for_the_shortest_beat_is_a_parameter_error(coarse):
    with pytest.raises(ParameterError, match="steps"):
        trim_beat(coarse, steps=1, knots=1, max_step=1.0)  # u_T <= 15 ms < Table 1's 20 ms


def test_comparing_needs_a_trim_beat_and_a_flight_of_its_bird(coarse):
    with pytest.raises(ParameterError, match="trim"):
        compare_with_annealed("eagle", FLIGHTS / "eagle-cruise")
    fake = TrimBeat.__new__(TrimBeat)
    object.__setattr__(fake, "bird", "eagle")
    with pytest.raises(ParameterError, match="raven"):
        compare_with_annealed(fake, FLIGHTS / "raven-full")
    object.__setattr__(fake, "scenario", "eagle-cruise")
    with pytest.raises(ParameterError, match="beat"):
        compare_with_annealed(fake, FLIGHTS / "eagle-cruise", beat=99)


def test_the_annealed_cruise_beat_is_the_median_cruise_beat():
    flight = load(FLIGHTS / "eagle-cruise")
    i = annealed_cruise_beat(flight)
    f = 1 / flight.beat_durations
    flown = f[:-1]  # the last beat is committed only up to the next restart (§6)
    assert i < len(f) - 1
    assert abs(f[i] - flight.summary["cruise_wingbeat_frequency_hz"]) == np.abs(flown - flight.summary["cruise_wingbeat_frequency_hz"]).min()
    end = float(flight.trajectory().times[-1])
    assert flight.beat_starts[-1] + flight.beat_durations[-1] > end  # so the last one really was cut short
