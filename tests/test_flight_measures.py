"""The summary's flight measures (issue 12): bank, which beats are cruise, beats at a duration bound, cruise frequency.

Each against an independent reference: scipy's Euler angles for the bank, the
path's own speed, curvature and slope for the cruise beats, hand-made beat
records for the counts.
"""

import math
from pathlib import Path
from types import SimpleNamespace

import numpy
import pytest
from scipy.spatial.transform import Rotation

from workbench import results
from workbench.errors import ParameterError
from workbench.path import load_scenario


@pytest.fixture(scope="module")
def full_path():
    return load_scenario("eagle-full").path


def test_bank_is_the_roll_of_yaw_pitch_roll_angles():
    rng = numpy.random.default_rng(3)
    yaw = rng.uniform(-180, 180, 50)
    pitch = rng.uniform(-80, 80, 50)
    roll = rng.uniform(-179, 179, 50)
    quats = Rotation.from_euler("ZYX", numpy.column_stack([yaw, pitch, roll]), degrees=True).as_quat()  # (x, y, z, w)
    assert numpy.allclose(results.bank_angles(quats), roll, atol=1e-9)
    # left wing up is positive: a roll about the forward axis x raises +y (the left wing)
    assert results.bank_angles(Rotation.from_euler("x", 30, degrees=True).as_quat()) == pytest.approx(30.0)


def test_bank_about_the_flight_path_ignores_a_nose_up_flare():
    """With the velocity, the bank is the lean of the trunk's up axis seen along the motion: a pitch about the
    lateral axis does not change it (the yaw-pitch-roll roll of a 77° nose-up, 20°-banked trunk is not 20°)."""
    rng = numpy.random.default_rng(5)
    for _ in range(30):
        bank, pitch, heading = rng.uniform(-170, 170), rng.uniform(-85, 85), rng.uniform(-180, 180)
        # pitch about the trunk's lateral axis, then bank about the velocity (world x), then turn the whole to a heading
        turn = Rotation.from_euler("z", heading, degrees=True)
        trunk = turn * Rotation.from_euler("x", bank, degrees=True) * Rotation.from_euler("y", pitch, degrees=True)
        velocity = turn.apply([7.0, 0.0, 0.0])
        assert results.bank_angles(trunk.as_quat(), velocity) == pytest.approx(bank, abs=1e-9)
    flare = Rotation.from_euler("x", 20, degrees=True) * Rotation.from_euler("y", -77, degrees=True)
    assert abs(results.bank_angles(flare.as_quat()) - 20.0) > 5.0  # the yaw-pitch-roll reading is off at that pitch
    inverted = Rotation.from_euler("x", 180, degrees=True).as_quat()
    assert abs(results.bank_angles(inverted, [5.0, 0.0, 0.0])) == pytest.approx(180.0)
    hover = Rotation.from_euler("ZX", [40, 25], degrees=True).as_quat()  # no velocity: the trunk's forward axis stands in
    assert results.bank_angles(hover, [0.0, 0.0, 0.0]) == pytest.approx(25.0)
    stack = numpy.stack([flare.as_quat(), inverted])
    assert results.bank_angles(stack, [[5.0, 0, 0], [5.0, 0, 0]]).shape == (2,)


def test_bank_is_the_lift_axis_roll_whatever_the_angle_of_attack_and_sideslip():
    """The wind-axes bank μ: a trunk turned from its wind axes by a sideslip β (about z) and an angle of attack α
    (about y), even past 90° nose up, reads the μ its wind axes were banked by. The trunk's up axis seen along the
    velocity does not: at α = 74°, β = 12° it is 20° away."""
    rng = numpy.random.default_rng(11)
    for _ in range(40):
        bank, alpha, beta = rng.uniform(-175, 175), rng.uniform(-110, 110), rng.uniform(-60, 60)
        climb, heading = rng.uniform(-60, 60), rng.uniform(-180, 180)
        wind_axes = Rotation.from_euler("ZYX", [heading, -climb, bank], degrees=True)  # x along the velocity, banked by μ
        trunk = wind_axes * Rotation.from_euler("z", beta, degrees=True) * Rotation.from_euler("y", -alpha, degrees=True)
        velocity = wind_axes.apply([9.0, 0.0, 0.0])
        assert results.bank_angles(trunk.as_quat(), velocity) == pytest.approx(bank, abs=1e-7)
    flare = Rotation.from_euler("x", 5, degrees=True) * Rotation.from_euler("z", 12, degrees=True) * Rotation.from_euler("y", -74, degrees=True)
    up = flare.apply([0.0, 0.0, 1.0])  # the earlier reading: the up axis's lean seen along the velocity (world x)
    assert abs(numpy.degrees(numpy.arctan2(-up[1], up[2])) - 5.0) > 15.0
    assert results.bank_angles(flare.as_quat(), [9.0, 0.0, 0.0]) == pytest.approx(5.0, abs=1e-9)
    sideways = Rotation.from_euler("x", 30, degrees=True)  # flying along its own lateral axis: the up axis stands in
    assert results.bank_angles(sideways.as_quat(), sideways.apply([0.0, 4.0, 0.0])) == pytest.approx(0.0, abs=1e-9)


def _beats(s_values, frequencies=None, bounds=None):
    frequencies = frequencies if frequencies is not None else [3.0] * len(s_values)
    bounds = bounds if bounds is not None else [(0.1, 1.0)] * len(s_values)
    return [SimpleNamespace(s=s, frequency=f, duration=1.0 / f, duration_bounds=b) for s, f, b in zip(s_values, frequencies, bounds)]


def test_cruise_beats_are_fast_straight_and_level(full_path):
    # eagle-full: s = 2 climbs at 4.5 m/s, 18 is the level cruise at 11.9 m/s before the turn,
    # 30 is in the 30° turn (radius v²/(g tan 30°) = 25 m: curvature 0.04 /m), 50 is in the 15° descent
    beats = _beats([2.0, 18.0, 30.0, 50.0])
    assert results.cruise_beats(full_path, beats).tolist() == [False, True, False, False]
    s = numpy.linspace(0, full_path.length, 300)
    by_hand = (
        (numpy.asarray(full_path.speed(s)) >= 0.9 * 11.9)
        & (numpy.asarray(full_path.curvature(s)) < 0.02)
        & (numpy.abs(numpy.asarray(full_path.tangent(s))[:, 2]) < 0.1)
    )
    assert results.cruise_beats(full_path, _beats(list(s))).tolist() == by_hand.tolist()
    assert results.cruise_beats(full_path, []).size == 0


def test_cruise_frequency_is_the_median_of_the_cruise_beats(full_path):
    beats = _beats([2.0, 17.8, 18.0, 18.2, 50.0], frequencies=[9.0, 3.0, 4.0, 8.0, 9.0])
    assert results.cruise_frequency(full_path, beats) == 4.0
    # without cruise beats, every beat's median
    assert results.cruise_frequency(full_path, _beats([2.0, 50.0], frequencies=[2.0, 6.0])) == 4.0


def test_beats_at_a_duration_bound_count_only_cruise_beats(full_path):
    lo, hi = 0.1724, 0.5172
    durations = [lo, hi, 0.3, lo * 1.0005, lo]  # the last is a climbing beat
    beats = [
        SimpleNamespace(s=s, frequency=1.0 / d, duration=d, duration_bounds=(lo, hi))
        for s, d in zip([18.0, 18.1, 18.2, 18.3, 2.0], durations)
    ]
    run = SimpleNamespace(beats=beats, path=full_path)
    assert results._at_bounds(run) == 3  # at lo, at hi, and within 0.1 % of lo; not 0.3 s, not the climb


def test_trunk_turn_is_the_angle_turned_over_each_committed_stretch():
    """∫|ω| dt by hand: |ω| = 2 + 4t rad/s (about a tilted axis, only the norm counts) over [0, 1] s, beats
    committed from their restarts 0.3 and 0.7 s (the first from the flight's start)."""
    from workbench.state import N_RIGID, StateLayout

    times = numpy.linspace(0.0, 1.0, 101)
    states = numpy.zeros((times.size, N_RIGID))
    states[:, StateLayout.ANGULAR_VELOCITY] = (2.0 + 4.0 * times)[:, None] * numpy.array([0.6, 0.0, -0.8])
    beats = [SimpleNamespace(restart=0.0), SimpleNamespace(restart=0.3), SimpleNamespace(restart=0.7)]
    run = SimpleNamespace(trajectory=SimpleNamespace(times=times, states=states), beats=beats)
    expected = numpy.degrees([0.6 + 2 * 0.3**2, 0.8 + 2 * (0.7**2 - 0.3**2), 0.6 + 2 * (1.0 - 0.7**2)])
    assert results.trunk_turns(run) == pytest.approx(expected, rel=1e-9)
    assert results.trunk_turns(SimpleNamespace(trajectory=run.trajectory, beats=[])).size == 0


def _power_result(torques, rates, times, beats, velocity):
    """A hand-made result: joint torques per step, joint rates per state (the first state's rates unused)."""
    from workbench.state import N_RIGID, StateLayout

    states = numpy.zeros((len(times), N_RIGID))
    states[:, StateLayout.JOINT_RATES] = rates
    traj = SimpleNamespace(times=numpy.asarray(times, float), states=states, joint_torques=numpy.asarray(torques, float), velocity=numpy.asarray(velocity, float))
    return SimpleNamespace(trajectory=traj, beats=beats)


def test_beat_power_is_the_positive_joint_work_per_second():
    """τ·q̇ of the new rate, positive part per joint, summed over a beat's steps and divided by its length."""
    from workbench.skeleton import TREE_DOFS

    times = numpy.arange(0.0, 1.0001, 0.1)  # 10 steps of 0.1 s
    torques = numpy.zeros((10, len(TREE_DOFS)))
    rates = numpy.zeros((11, len(TREE_DOFS)))
    torques[:, 0], rates[1:, 0] = 2.0, 3.0  # joint 0: +6 W throughout
    torques[:, 5], rates[1:, 5] = 4.0, -1.0  # joint 5: -4 W, absorbed, counts 0
    torques[5:, 7], rates[6:, 7] = -1.0, -5.0  # joint 7: +5 W in the second half only
    rates[0, :] = 100.0  # the first state's rates never multiply a torque
    velocity = numpy.zeros((11, 3))
    velocity[:, 0] = numpy.linspace(10.0, 12.0, 11)
    beats = [SimpleNamespace(start=0.0, duration=0.5), SimpleNamespace(start=0.5, duration=0.5)]
    power, speed = results.beat_mechanical_power(_power_result(torques, rates, times, beats, velocity))
    assert power == pytest.approx([6.0, 11.0], rel=1e-12)
    assert speed == pytest.approx([numpy.mean(velocity[1:6, 0]), numpy.mean(velocity[6:11, 0])], rel=1e-12)
    empty = results.beat_mechanical_power(_power_result(torques, rates, times, [], velocity))
    assert empty[0].size == 0 and empty[1].size == 0


# --- issue 12's goals on a summary ---------------------------------------------------------


def _goal_summary(**changes):
    summary = {
        "scenario": "eagle-full", "status": "reached_end", "beats": 30, "beats_off_path": 0, "cruise_beats": 10,
        "cruise_beats_at_a_duration_bound": 1, "cruise_wingbeat_frequency_hz": 3.0, "reference": {"pennycuick_1996_hz": 2.857},
        "strouhal_number": 0.25, "final_speed_error_m_per_s": 0.9, "max_sink_below_path_m": 0.8, "max_bank_error_deg": 19.0,
        "max_bank_deg": 45.0, "max_trunk_turn_per_beat_deg": 60.0,
    }  # fmt: skip
    return summary | changes


def _met(summary):
    return {g.name: g.met for g in results.fidelity_goals(summary)}


def test_a_flight_within_every_goal_meets_them_all():
    goals = results.fidelity_goals(_goal_summary())
    assert all(g.met is True for g in goals), goals
    ratio = next(g for g in goals if g.name.startswith("cruise frequency"))
    assert ratio.value == pytest.approx(3.0 / 2.857)


@pytest.mark.parametrize(
    "change, goal",
    [
        ({"cruise_wingbeat_frequency_hz": 3.6}, "cruise frequency / Pennycuick 1996"),  # 1.26x
        ({"cruise_wingbeat_frequency_hz": 2.2}, "cruise frequency / Pennycuick 1996"),  # 0.77x
        ({"cruise_beats_at_a_duration_bound": 2}, "cruise beats at a duration bound"),  # 20 %
        ({"strouhal_number": 0.13}, "cruise Strouhal number"),
        ({"final_speed_error_m_per_s": -1.2}, "end speed - path's (m/s)"),
        ({"max_sink_below_path_m": 1.05}, "sink below the path (m)"),
        ({"max_bank_error_deg": 21.0}, "bank - path's (deg)"),
        ({"max_bank_deg": 93.0}, "bank (deg)"),
        ({"max_trunk_turn_per_beat_deg": 390.0}, "trunk turn in a beat (deg)"),  # a somersault in one beat
        ({"status": "ended_off_path"}, "on the path"),
        ({"beats_off_path": 3}, "on the path"),
    ],
)
def test_each_goal_fails_alone(change, goal):
    met = _met(_goal_summary(**change))
    assert met[goal] is False and all(v is True for k, v in met.items() if k != goal), met


def test_goals_apply_only_to_the_flights_they_are_about():
    cruise = _met(_goal_summary(scenario="eagle-cruise", final_speed_error_m_per_s=3.0, max_sink_below_path_m=5.0))
    assert cruise["end speed - path's (m/s)"] is None and cruise["sink below the path (m)"] is None
    takeoff = _met(_goal_summary(scenario="eagle-takeoff", cruise_beats=0, cruise_wingbeat_frequency_hz=5.8))
    assert takeoff["cruise frequency / Pennycuick 1996"] is None and takeoff["cruise Strouhal number"] is None
    assert takeoff["sink below the path (m)"] is True and _met(_goal_summary(scenario="eagle-perch", max_sink_below_path_m=2.0))["sink below the path (m)"] is False
    unknown = _met(_goal_summary(strouhal_number=float("nan"), max_bank_error_deg=None))
    assert unknown["cruise Strouhal number"] is None and unknown["bank - path's (deg)"] is None


def test_goals_read_a_shipped_summary_file():
    import json

    summary = json.loads((Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights" / "eagle-full" / "summary.json").read_text())
    goals = {g.name: g for g in results.fidelity_goals(summary)}
    ratio = goals["cruise frequency / Pennycuick 1996"]
    assert ratio.value == pytest.approx(summary["cruise_wingbeat_frequency_hz"] / summary["reference"]["pennycuick_1996_hz"])
    assert ratio.met == (0.8 <= ratio.value <= 1.25)
    assert goals["sink below the path (m)"].value == summary["max_sink_below_path_m"]
    assert all(g.met is not None for g in goals.values()), "a full path: every goal applies"


# --- the landing's speed, in v² -------------------------------------------------------------


def _straight_flight(speeds, per_beat, start_speed=10.0):
    """A Flight on a straight 30 m path (control points every metre) with the given speeds, beat ends and start speed."""

    class Straight(results.Flight):
        @property
        def velocity(self):
            return numpy.array([[start_speed, 0.0, 0.0]])

    points = numpy.column_stack([numpy.arange(31.0), numpy.zeros(31), numpy.full(31, 5.0)])
    arrays = {"path_points": points, "path_speeds": numpy.asarray(speeds, dtype=float)}
    return Straight(arrays, {"scenario": "straight", "per_beat": [{"s_m": s, "speed_error_m_per_s": e} for s, e in per_beat]})


def test_landing_budget_splits_the_end_error_into_what_was_carried_in_and_braking_short():
    speeds = [10.0] * 21 + list(numpy.linspace(10.0, 2.0, 11)[1:])  # level at 10 m/s, then braking to 2 m/s over the last 10 m
    budget = results.landing_speed_budget(_straight_flight(speeds, [(5.0, 0.2), (15.0, 0.6), (19.5, 1.0), (25.0, 2.5), (30.2, 4.0)]))
    assert budget.onset_m == pytest.approx(20.0) and budget.length_m == pytest.approx(10.0)
    assert (budget.path_speed_in, budget.path_speed_out, budget.speed_in, budget.speed_out) == pytest.approx((10.0, 2.0, 11.0, 6.0))
    assert budget.braking_asked_g == pytest.approx((100 - 4) / (2 * 10 * 9.81))
    assert budget.braking_made_g == pytest.approx((121 - 36) / (2 * 10 * 9.81))
    # Braking exactly as asked from 11 m/s: 121 - 96 = 25 m²/s² left, 5 m/s at the end, 3 m/s of the final 4.
    assert budget.carried_in_error == pytest.approx(3.0) and budget.end_error == pytest.approx(4.0)


def test_landing_entry_tolerance_is_the_excess_that_braking_as_asked_leaves_within_the_goal():
    speeds = [10.0] * 21 + list(numpy.linspace(10.0, 2.0, 11)[1:])
    budget = results.landing_speed_budget(_straight_flight(speeds, [(19.5, 1.0), (30.2, 4.0)]))
    # (2 + 1)² − 2² = 5 m²/s² of excess allowed: √(100 + 5) − 10 m/s.
    assert budget.entry_tolerance() == pytest.approx(math.sqrt(105.0) - 10.0, rel=1e-14)
    assert budget.entry_tolerance(0.5) == pytest.approx(math.sqrt(100.0 + 2.5**2 - 4.0) - 10.0, rel=1e-14)
    for within in (0.1, 1.0, 3.0):  # a bird coming in that much faster, braking as asked, ends exactly `within` fast
        excess = (10.0 + budget.entry_tolerance(within)) ** 2 - 100.0
        assert results._carried_in(excess, 2.0) == pytest.approx(within, rel=1e-12)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="within"):
            budget.entry_tolerance(bad)


def test_landing_budget_of_a_path_braking_from_its_start_uses_the_start_speed():
    speeds = list(numpy.linspace(12.0, 2.0, 31))
    budget = results.landing_speed_budget(_straight_flight(speeds, [(10.0, 0.5), (30.0, 1.0)], start_speed=12.0))
    assert budget.onset_m == 0.0 and budget.speed_in == 12.0 and budget.carried_in_error == pytest.approx(0.0, abs=1e-12)
    assert budget.speed_out == pytest.approx(3.0)


def test_no_landing_budget_where_the_path_does_not_end_braking():
    assert results.landing_speed_budget(_straight_flight([10.0] * 31, [(15.0, 0.1), (30.0, 0.2)])) is None
    assert results.landing_speed_budget(_straight_flight(list(numpy.linspace(2.0, 10.0, 31)), [(30.0, -1.0)])) is None  # a takeoff


def test_landing_budget_of_a_shipped_full_flight_ends_at_its_summary_error():
    budget = results.landing_speed_budget(Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights" / "eagle-full")
    summary = results.load(Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights" / "eagle-full").summary
    assert budget.end_error == pytest.approx(summary["final_speed_error_m_per_s"], abs=1e-12)
    assert 0.0 < budget.braking_made_g < 1.5 and 0.0 < budget.braking_asked_g < 1.5
    assert budget.path_speed_out < budget.speed_out < budget.speed_in
