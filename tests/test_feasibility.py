"""What a path asks of a bird (workbench.feasibility): point-mass flight mechanics checked by hand."""

import math

import numpy
import pytest

from workbench import feasibility
from workbench.birds import load_bird
from workbench.errors import ParameterError
from workbench.path import FlightPath

RHO = 1.225  # kg/m³, the standard atmosphere at sea level
G = 9.81


@pytest.fixture(scope="module")
def eagle():
    return load_bird("eagle")


def test_stall_speed_by_hand(eagle):
    # eagle.toml: 3.7 kg, 0.597 m², lift curve's highest point 1.8 (Table 2's x3)
    assert feasibility.coefficient_maximum(eagle.lift) == 1.8
    assert feasibility.stall_speed(eagle) == pytest.approx(math.sqrt(2 * 3.7 * G / (RHO * 0.597 * 1.8)), rel=1e-12)
    assert feasibility.stall_speed(eagle, load_factor=4.0) == pytest.approx(2 * feasibility.stall_speed(eagle), rel=1e-12)


def test_level_cruise_asks_the_weight_and_no_thrust(eagle):
    d = feasibility.path_demands(eagle, "eagle-cruise")
    v = 11.9
    assert numpy.allclose(d.speed, v)
    assert numpy.allclose(d.load_factor, 1.0, atol=1e-6)
    assert numpy.allclose(d.along_force_per_weight, 0.0, atol=1e-6)
    assert numpy.allclose(d.lift_coefficient_needed, 2 * 3.7 * G / (RHO * v**2 * 0.597), rtol=1e-6)
    assert d.summary()["time_beyond_gliding_s"] == 0.0
    assert d.time[-1] == pytest.approx(d.s[-1] / v, rel=1e-9)


def test_climb_asks_sin_gamma_along_and_cos_gamma_across(eagle):
    gamma, v = math.radians(20.0), 10.0
    path = FlightPath([[0, 0, 0], [20 * math.cos(gamma), 0, 20 * math.sin(gamma)]], [v, v], name="climb")
    d = feasibility.path_demands(eagle, path, samples=11)
    assert numpy.allclose(d.along_force_per_weight, math.sin(gamma), atol=1e-9)
    assert numpy.allclose(d.load_factor, math.cos(gamma), atol=1e-9)


def test_the_power_a_path_asks_by_hand(eagle):
    """PathDemands.power: the power curve at v, its induced part times n_z², plus F_t v (never below 0)."""
    cruise = feasibility.path_demands(eagle, "eagle-cruise")
    curve = feasibility.power_required(eagle, 11.9)
    numpy.testing.assert_allclose(cruise.power, curve.total, rtol=1e-5)  # level, steady: the curve itself
    least = feasibility.power_required(eagle, feasibility.minimum_power_speed(eagle)).total
    assert cruise.minimum_power == pytest.approx(float(least), rel=1e-12)
    assert cruise.summary()["max_power_over_minimum_power"] == pytest.approx(float(curve.total / least), rel=1e-5)
    gamma, v = math.radians(20.0), 10.0  # a climb: m g v sin(γ) on top, with the induced power of cos(γ) of the weight
    path = FlightPath([[0, 0, 0], [20 * math.cos(gamma), 0, 20 * math.sin(gamma)]], [v, v], name="climb")
    climb = feasibility.path_demands(eagle, path, samples=11)
    at_v = feasibility.power_required(eagle, v)
    want = at_v.induced * math.cos(gamma) ** 2 + at_v.parasite + at_v.profile + 3.7 * G * v * math.sin(gamma)
    numpy.testing.assert_allclose(climb.power, want, rtol=1e-9)
    dive = FlightPath([[0, 0, 20], [20 * math.cos(gamma), 0, 20 - 20 * math.sin(gamma)]], [v, v], name="dive")
    assert numpy.all(feasibility.path_demands(eagle, dive, samples=11).power == 0.0)  # gravity gives more than the curve asks: gliding
    # The shipped full path's takeoff asks six times the least power of steady flight, cruise about once.
    full = feasibility.path_demands(eagle, "eagle-full")
    assert full.summary()["max_power_over_minimum_power"] > 5.0
    assert not full.power_curve_holds[0]  # the jump's 2.5 m/s is below V_mp / 2: near-hovering, beyond the curve


def test_level_turn_load_factor(eagle):
    radius, v = 15.0, 10.0
    angles = numpy.linspace(0.0, math.pi / 2, 25)
    points = numpy.column_stack([radius * numpy.sin(angles), radius * (1 - numpy.cos(angles)), numpy.zeros_like(angles)])
    d = feasibility.path_demands(eagle, FlightPath(points, numpy.full(len(points), v), name="turn"), samples=41)
    expected = math.hypot(1.0, v**2 / (G * radius))  # lift balances weight and the centripetal force
    assert numpy.allclose(d.load_factor[5:-5], expected, rtol=2e-3)
    assert numpy.allclose(d.stall_speed[5:-5], feasibility.stall_speed(eagle, expected), rtol=2e-3)


def test_braking_against_the_wings_largest_drag(eagle):
    # level, 12 -> 3 m/s over 10 m with the speed linear in s: dv/ds = -0.9 /s, so the along-track force is m v dv/ds
    path = FlightPath([[0, 0, 0], [10, 0, 0]], [12.0, 3.0], name="brake")
    d = feasibility.path_demands(eagle, path, samples=21)
    assert numpy.allclose(d.along_force_per_weight, d.speed * (-0.9) / G, rtol=1e-9)
    drag_max = 0.5 * RHO * d.speed**2 * 0.597 * 2.0 / (3.7 * G)  # eagle.toml's drag curve tops out at 2 (±90°)
    assert numpy.allclose(d.drag_per_weight_max, drag_max, rtol=1e-12)
    assert numpy.array_equal(d.beyond_gliding_braking, d.speed * 0.9 / G > drag_max)
    assert d.beyond_gliding_braking[-1] and not d.beyond_gliding_braking[0]


def test_the_shipped_landing_ends_far_below_stall(eagle):
    s = feasibility.path_demands(eagle, "eagle-landing").summary()
    # 2.5 m/s at the end against a 7.43 m/s stall speed: gliding lifts (2.5 / 7.43)² of the weight
    assert s["lowest_speed_over_stall_speed"] == pytest.approx(2.5 / feasibility.stall_speed(eagle), rel=0.05)
    assert s["least_gliding_lift_fraction"] < 0.15
    assert s["time_beyond_gliding_s"] > 0.5


def test_bad_input_is_named(eagle):
    with pytest.raises(ParameterError, match="samples"):
        feasibility.path_demands(eagle, "eagle-cruise", samples=2)
    with pytest.raises(ParameterError, match="path"):
        feasibility.path_demands(eagle, 42)
    with pytest.raises(ParameterError, match="load_factor"):
        feasibility.stall_speed(eagle, -1.0)


def test_power_curve_by_hand_and_its_minimum_found_numerically(eagle):
    """Pennycuick's three parts with the eagle's numbers typed in; V_mp and P_am found by scipy, not the formula."""
    from scipy.optimize import minimize_scalar

    m, b, S, rho, g = 3.7, 2.03, 0.597, 1.225, 9.81
    assert (float(eagle.mass), float(eagle.reference.span), float(eagle.reference.wing_area)) == (m, b, S)
    speeds = numpy.array([6.0, 11.9, 20.0])
    p = feasibility.power_required(eagle, speeds)
    induced = 2 * 1.2 * (m * g) ** 2 / (math.pi * b**2 * rho * speeds)
    parasite = 0.5 * rho * speeds**3 * 0.00813 * m**0.666 * 0.1
    assert p.induced == pytest.approx(induced, rel=1e-12)
    assert p.parasite == pytest.approx(parasite, rel=1e-12)
    least = minimize_scalar(lambda v: 2 * 1.2 * (m * g) ** 2 / (math.pi * b**2 * rho * v) + 0.5 * rho * v**3 * 0.00813 * m**0.666 * 0.1, bounds=(1, 40), method="bounded", options={"xatol": 1e-9})
    assert p.minimum_power_speed == pytest.approx(least.x, rel=1e-6)
    assert feasibility.minimum_power_speed(eagle) == pytest.approx(least.x, rel=1e-6)
    assert p.profile == pytest.approx(8.4 / (b**2 / S) * least.fun, rel=1e-9)
    assert p.total == pytest.approx(induced + parasite + p.profile, rel=1e-12)
    # an eagle cruising at 11.9 m/s needs about 40 W (Pennycuick's curve), a sparrow a fraction of a watt
    assert 30 < float(feasibility.power_required(eagle, 11.9).total) < 50
    assert float(feasibility.power_required("sparrow", 9.0).total) < 1.0


def test_power_curve_refuses_what_it_cannot_answer(eagle):
    for bad in (0.0, -3.0, float("nan"), []):
        with pytest.raises(ParameterError, match="speed"):
            feasibility.power_required(eagle, bad)
    with pytest.raises(ParameterError, match="rho"):
        feasibility.power_required(eagle, 10.0, rho=0.0)
    with pytest.raises(ParameterError, match="mass"):
        feasibility.body_frontal_area(0.0)
