"""Aerodynamics of the feather segments (§4.4): coefficient curves, angle of
attack, lift and drag directions and forces, wing area and overlap scale.

Each defining property is checked on Python floats, numpy arrays and CasADi
symbols (SX, some MX), the CasADi graphs evaluated at the same numbers and
compared to ≤ 1e-12. The curves are also checked against an independent
oracle (scipy's PchipInterpolator) and contrasted with a cubic spline, which
overshoots on the paper's lift points.
"""

from __future__ import annotations

import math

import casadi
import numpy
import pytest
from evaluators import assert_evaluators_agree
from scipy.interpolate import CubicSpline, PchipInterpolator

from workbench import aero
from workbench.aero import AIR_DENSITY, CoefficientCurve
from workbench.errors import ParameterError

# Table 2 of the paper (degrees, coefficient).
TABLE2_LIFT = {
    "eagle": [(-90, -0.5), (-10, -1.26), (-5, 0), (15, 1.8), (90, 0.5)],
    "raven": [(-90, -0.5), (-10, -0.8), (-5, 0), (15, 1.6), (90, 0.5)],
    "sparrow": [(-90, -1), (-15, -2.4), (-5, 0), (15, 3.0), (90, 1)],
}
TABLE2_DRAG = {
    "eagle": [(-90, 2), (0, 0.02), (90, 2)],
    "raven": [(-90, 2), (0, 0.02), (90, 2)],
    "sparrow": [(-90, 1), (0, 0.01), (90, 1)],
}
ALL_POINTS = [pytest.param(p, id=f"{b}-lift") for b, p in TABLE2_LIFT.items()] + [
    pytest.param(p, id=f"{b}-drag") for b, p in TABLE2_DRAG.items()
]

EAGLE_CL = CoefficientCurve(TABLE2_LIFT["eagle"], name="cl")
EAGLE_CD = CoefficientCurve(TABLE2_DRAG["eagle"], name="cd")
# An odd lift curve (points symmetric through the origin) for the n -> -n test.
ODD_CL = CoefficientCurve([(-90, -0.5), (-15, -1.5), (0, 0), (15, 1.5), (90, 0.5)], name="cl_odd")

RAD = math.pi / 180.0


def casadi_eval(fn, *arrays, kind=casadi.SX):
    """Evaluate ``fn`` on CasADi symbols shaped like the 2-D (or scalar) ``arrays``.

    1-D arrays become columns (N, 1). Returns numpy arrays.
    """
    arrays = [numpy.asarray(a, dtype=float) for a in arrays]
    shaped = [a.reshape(-1, 1) if a.ndim < 2 else a for a in arrays]
    symbols = [kind.sym(f"x{i}", *a.shape) for i, a in enumerate(shaped)]
    out = fn(*symbols)
    outs = list(out) if isinstance(out, tuple) else [out]
    f = casadi.Function("f", symbols, outs)
    values = f(*shaped)
    values = values if isinstance(values, (tuple, list)) else (values,)
    return tuple(numpy.array(v) for v in values)


def pitched_wing(alpha, speed=12.0):
    """A wing moving forward (+x) through still air with its nose pitched up by alpha."""
    v_air = numpy.array([-speed, 0.0, 0.0])
    n = numpy.array([-math.sin(alpha), 0.0, math.cos(alpha)])
    return v_air, n


def random_segments(count, seed=0):
    rng = numpy.random.default_rng(seed)
    v = rng.normal(size=(count, 3)) * 8.0
    n = rng.normal(size=(count, 3))
    n /= numpy.linalg.norm(n, axis=1, keepdims=True)
    area = rng.uniform(1e-4, 5e-3, size=count)
    return v, n, area


# --- coefficient curves ----------------------------------------------------------------


@pytest.mark.parametrize("points", ALL_POINTS)
def test_curve_passes_through_every_point(points):
    curve = CoefficientCurve(points)
    angles = numpy.radians([p[0] for p in points])
    values = numpy.array([p[1] for p in points], dtype=float)
    got = assert_evaluators_agree(curve, angles)
    numpy.testing.assert_allclose(got, values, atol=1e-13, err_msg="the curve must pass through its points")
    for angle, value in points:
        assert curve(math.radians(angle)) == pytest.approx(value, abs=1e-13), f"at the point ({angle}°, {value})"


@pytest.mark.parametrize("points", ALL_POINTS)
def test_curve_matches_scipy_pchip(points):
    """Independent oracle: scipy's PCHIP on the same points in degrees."""
    curve = CoefficientCurve(points)
    deg = numpy.linspace(-90, 90, 721)
    oracle = PchipInterpolator([p[0] for p in points], [p[1] for p in points])
    got = assert_evaluators_agree(curve, numpy.radians(deg))
    numpy.testing.assert_allclose(got, oracle(deg), atol=1e-12)
    slope = assert_evaluators_agree(curve.derivative, numpy.radians(deg))
    numpy.testing.assert_allclose(slope, oracle.derivative()(deg) / RAD, atol=1e-10, err_msg="derivative per radian")


def test_curves_take_lists_of_angles_like_arrays():
    angles = [-0.5, 0.0, 0.1, 1.2]
    for f in (EAGLE_CL, EAGLE_CL.derivative, EAGLE_CD, EAGLE_CD.derivative):
        got = f(angles)
        assert isinstance(got, numpy.ndarray) and got.shape == (4,)
        numpy.testing.assert_array_equal(got, f(numpy.array(angles)))


def test_end_slopes_use_the_end_intervals_own_widths():
    """Unevenly spaced end knots (30° then 60°, 10° then 80°) where PCHIP's three-point end formula is not clipped:
    the curve and its slope match scipy's PCHIP, which weighs each end interval by its own width."""
    points = [(-90, 0.0), (-60, 0.9), (0, 1.2), (10, 1.25), (90, 2.0)]
    curve = CoefficientCurve(points)
    oracle = PchipInterpolator([p[0] for p in points], [p[1] for p in points])
    deg = numpy.array([-89.0, -80.0, -70.0, -61.0, 11.0, 40.0, 80.0, 89.0])
    got = assert_evaluators_agree(curve, numpy.radians(deg))
    numpy.testing.assert_allclose(got, oracle(deg), atol=1e-12)
    slope = assert_evaluators_agree(curve.derivative, numpy.radians([-90.0, 90.0]))
    numpy.testing.assert_allclose(slope, oracle.derivative()([-90.0, 90.0]) / RAD, rtol=1e-12)


@pytest.mark.parametrize("points", ALL_POINTS)
def test_curve_stays_between_neighbouring_points(points):
    """Extrema lie at the points: between two points the curve stays within their values."""
    curve = CoefficientCurve(points)
    for (a0, v0), (a1, v1) in zip(points, points[1:]):
        between = numpy.radians(numpy.linspace(a0, a1, 401))
        values = assert_evaluators_agree(curve, between)
        lo, hi = min(v0, v1), max(v0, v1)
        assert values.min() >= lo - 1e-12 and values.max() <= hi + 1e-12, (
            f"between ({a0}°, {v0}) and ({a1}°, {v1}) the curve spans "
            f"[{values.min():.4f}, {values.max():.4f}], outside [{lo}, {hi}]"
        )


def test_a_cubic_spline_would_overshoot_the_eagle_lift_points():
    """The contrast that motivates PCHIP: the same check fails for a cubic spline."""
    points = TABLE2_LIFT["eagle"]
    spline = CubicSpline([p[0] for p in points], [p[1] for p in points])
    deg = numpy.linspace(-90, 90, 1801)
    assert spline(deg).min() < -1.26 - 0.1, "a cubic spline dips below x1 on the eagle's lift points"
    assert EAGLE_CL(numpy.radians(deg)).min() == pytest.approx(-1.26, abs=1e-12)
    assert EAGLE_CL(numpy.radians(deg)).max() == pytest.approx(1.8, abs=1e-12)


def test_local_extremum_points_have_zero_slope():
    for curve, angles in ((EAGLE_CL, (-10, 15)), (EAGLE_CD, (0,))):
        for angle in angles:
            assert curve.derivative(math.radians(angle)) == 0.0, f"{curve.name} at {angle}° is an extremum"


@pytest.mark.parametrize("points", ALL_POINTS)
def test_curve_is_c1_at_the_knots(points):
    curve = CoefficientCurve(points)
    eps = 1e-9
    for angle, _ in points[1:-1]:
        x = math.radians(angle)
        assert curve(x - eps) == pytest.approx(curve(x + eps), abs=1e-7), f"value jumps at {angle}°"
        assert curve.derivative(x - eps) == pytest.approx(curve.derivative(x + eps), abs=1e-6), f"slope jumps at {angle}°"


@pytest.mark.parametrize("points", ALL_POINTS)
def test_derivative_matches_finite_differences_and_casadi_jacobian(points):
    curve = CoefficientCurve(points)
    knots = numpy.radians([p[0] for p in points])
    theta = numpy.linspace(-1.55, 1.55, 157)
    theta = theta[numpy.min(numpy.abs(theta[:, None] - knots[None, :]), axis=1) > 1e-4]
    h = 1e-6
    fd = (curve(theta + h) - curve(theta - h)) / (2 * h)
    numpy.testing.assert_allclose(curve.derivative(theta), fd, atol=1e-6)
    t = casadi.SX.sym("t")
    jac = casadi.Function("j", [t], [casadi.jacobian(curve(t), t)])
    numpy.testing.assert_allclose([float(jac(x).full().item()) for x in theta], curve.derivative(theta), atol=1e-12)


def test_curve_is_vectorized_and_keeps_shapes():
    theta = numpy.radians(numpy.linspace(-90, 90, 24)).reshape(2, 3, 4)
    values = EAGLE_CL(theta)
    assert values.shape == (2, 3, 4)
    numpy.testing.assert_array_equal(values, numpy.vectorize(EAGLE_CL)(theta))
    assert isinstance(EAGLE_CL(0.1), float), "a float in gives a float out"
    (sx,) = casadi_eval(EAGLE_CL, theta.reshape(6, 4))
    numpy.testing.assert_allclose(sx, values.reshape(6, 4), atol=1e-12)


def test_angles_beyond_the_points_are_clamped():
    beyond = numpy.array([-3.0, -math.pi / 2 - 1e-3, math.pi / 2 + 1e-3, 3.0])
    got = assert_evaluators_agree(EAGLE_CL, beyond)
    numpy.testing.assert_allclose(got, [-0.5, -0.5, 0.5, 0.5], atol=1e-13)
    numpy.testing.assert_array_equal(assert_evaluators_agree(EAGLE_CL.derivative, beyond), 0.0)
    narrow = CoefficientCurve([(-20, 0.1), (30, 0.7)])
    assert narrow(math.radians(-60)) == pytest.approx(0.1) and narrow(math.radians(80)) == pytest.approx(0.7)


def test_two_points_give_a_straight_line():
    line = CoefficientCurve([(-90, -1.0), (90, 3.0)])
    theta = numpy.linspace(-math.pi / 2, math.pi / 2, 11)
    numpy.testing.assert_allclose(line(theta), 1.0 + 4.0 * theta / math.pi, atol=1e-14)


def test_paper_drag_is_even_and_lift_is_not_odd():
    theta = numpy.linspace(0, math.pi / 2, 19)
    numpy.testing.assert_allclose(EAGLE_CD(theta), EAGLE_CD(-theta), atol=1e-14)
    numpy.testing.assert_allclose(ODD_CL(theta), -ODD_CL(-theta), atol=1e-14)
    assert numpy.max(numpy.abs(EAGLE_CL(theta) + EAGLE_CL(-theta))) > 0.5, "the eagle's cl is far from odd"


@pytest.mark.parametrize(
    "points, fragment",
    [
        ([(0, 1.0)], "at least 2"),
        ([], "at least 2"),
        ([(-90, 1), (10, 2), (5, 3)], "cl.points[2]"),
        ([(-90, 1), (10, 2), (5, 3)], "increasing angle order"),
        ([(-90, 1), (10, 2), (10, 3)], "duplicate angle"),
        ([(-90, 1), (95, 2)], "[-90, 90]"),
        ([(-100, 1), (90, 2)], "cl.points[0]"),
        ([(-90, 1), (0, float("nan")), (90, 1)], "finite"),
        ([(-90, 1), (float("inf"), 0), (90, 1)], "cl.points[1]"),
        ([(-90, 1, 3), (90, 2)], "pair"),
        ([(-90, "a lot"), (90, 2)], "numbers"),
        (5, "sequence"),
    ],
)
def test_bad_points_are_rejected_with_a_message(points, fragment):
    with pytest.raises(ParameterError) as info:
        CoefficientCurve(points, name="cl")
    assert fragment in str(info.value), f"message {str(info.value)!r} should mention {fragment!r}"


def test_with_point_moves_one_point_and_validates():
    moved = EAGLE_CL.with_point(3, value=2.2)
    assert moved.points[3] == (15.0, 2.2) and moved.points[:3] == EAGLE_CL.points[:3]
    assert moved(math.radians(15)) == pytest.approx(2.2)
    assert EAGLE_CL(math.radians(15)) == pytest.approx(1.8), "the original curve is unchanged"
    assert EAGLE_CL.with_point(-1, angle_deg=80).points[-1] == (80.0, 0.5)
    with pytest.raises(ParameterError, match=r"cl.points\[2\].*point 1's -10°"):
        EAGLE_CL.with_point(2, angle_deg=-20)
    with pytest.raises(ParameterError, match="index"):
        EAGLE_CL.with_point(7, value=0.0)


def test_curve_repr_equality_and_attributes():
    again = eval(repr(EAGLE_CL), {"CoefficientCurve": CoefficientCurve})
    assert again == EAGLE_CL and hash(again) == hash(EAGLE_CL)
    assert EAGLE_CL != EAGLE_CL.with_point(0, value=-0.4)
    assert EAGLE_CL.name == "cl" and EAGLE_CL.points[1] == (-10.0, -1.26)


def test_curve_on_casadi_mx():
    theta = numpy.radians(numpy.linspace(-95, 95, 39))
    (mx,) = casadi_eval(EAGLE_CL, theta, kind=casadi.MX)
    numpy.testing.assert_allclose(mx.ravel(), EAGLE_CL(theta), atol=1e-12)


# --- angle of attack and directions -----------------------------------------------------------


@pytest.mark.parametrize("alpha_deg", [-80, -30, -5, 0, 7, 15, 45, 89])
def test_angle_of_attack_of_a_pitched_wing_is_its_pitch(alpha_deg):
    alpha = math.radians(alpha_deg)
    v, n = pitched_wing(alpha)
    theta = aero.angle_of_attack(v, n)
    assert isinstance(theta, float)
    assert theta == pytest.approx(alpha, abs=1e-14), f"radians: expected {alpha}, got {theta}"
    (sx,) = casadi_eval(aero.angle_of_attack, v[None, :], n[None, :])
    assert sx.item() == pytest.approx(alpha, abs=1e-14)


def test_angle_of_attack_ignores_speed_and_normal_length_and_is_vectorized():
    v, n, _ = random_segments(20)
    theta = aero.angle_of_attack(v, n)
    assert theta.shape == (20,)
    numpy.testing.assert_allclose(aero.angle_of_attack(3.5 * v, 0.2 * n), theta, atol=1e-14)
    expected = numpy.arcsin(numpy.sum(v * n, axis=1) / numpy.linalg.norm(v, axis=1))
    numpy.testing.assert_allclose(theta, expected, atol=1e-12)
    (sx,) = casadi_eval(aero.angle_of_attack, v, n)
    numpy.testing.assert_allclose(sx.ravel(), theta, atol=1e-12)
    assert aero.angle_of_attack([0, 0, -4.0], [0, 0, 1.0]) == pytest.approx(-math.pi / 2)
    assert aero.angle_of_attack([0, 0, 0.0], [0, 0, 1.0]) == 0.0


def test_lift_of_the_pitched_wing_points_up_and_drag_backwards():
    v, n = pitched_wing(math.radians(10))
    lift, drag = aero.lift_drag_directions(v, n)
    numpy.testing.assert_allclose(lift, [0, 0, 1], atol=1e-15)
    numpy.testing.assert_allclose(drag, [-1, 0, 0], atol=1e-15)
    f_lift, _ = aero.segment_forces(v, n, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    assert f_lift[2] > 0 and abs(f_lift[0]) < 1e-15, "positive cl must lift the wing up"


def test_directions_are_unit_perpendicular_and_lift_is_dorsal():
    v, n, _ = random_segments(50, seed=3)
    lift, drag = aero.lift_drag_directions(v, n)
    numpy.testing.assert_allclose(numpy.linalg.norm(lift, axis=1), 1.0, atol=1e-14)
    numpy.testing.assert_allclose(numpy.linalg.norm(drag, axis=1), 1.0, atol=1e-14)
    numpy.testing.assert_allclose(numpy.sum(lift * drag, axis=1), 0.0, atol=1e-14)
    assert numpy.all(numpy.sum(lift * n, axis=1) >= 0), "l · n = |d × n| >= 0"
    # l lies in the plane of v and n.
    numpy.testing.assert_allclose(numpy.sum(lift * numpy.cross(v, n), axis=1), 0.0, atol=1e-12)
    sx_lift, sx_drag = casadi_eval(aero.lift_drag_directions, v, n)
    numpy.testing.assert_allclose(sx_lift, lift, atol=1e-12)
    numpy.testing.assert_allclose(sx_drag, drag, atol=1e-12)


def test_lift_direction_is_zero_within_rounding_of_parallel_and_a_unit_vector_beyond():
    """l = 0 where v ∥ n: |d × n̂| below 1e-12 (rounding of a parallel pair) counts as parallel; 1e-9 does not."""
    n = numpy.array([0.3, -0.4, 0.5])
    n_hat = n / numpy.linalg.norm(n)
    across = numpy.cross(n_hat, [1.0, 0.0, 0.0])
    across /= numpy.linalg.norm(across)
    for angle, parallel in ((1e-13, True), (3e-13, True), (1e-9, False)):
        v = -7.0 * (math.cos(angle) * n_hat + math.sin(angle) * across)
        lift, _ = aero.lift_drag_directions(v, n)
        if parallel:
            numpy.testing.assert_array_equal(lift, 0.0)
        else:
            assert numpy.linalg.norm(lift) == pytest.approx(1.0, abs=1e-12)


def test_degenerate_directions_are_zero_not_nan():
    v = numpy.array([[0.0, 0, 0], [0, 0, -5.0], [0, 0, 2.0]])
    n = numpy.array([[0.0, 0, 1], [0, 0, 1], [0, 0, 1]])
    for lift, drag in (aero.lift_drag_directions(v, n), casadi_eval(aero.lift_drag_directions, v, n)):
        assert numpy.all(numpy.isfinite(lift)) and numpy.all(numpy.isfinite(drag))
        numpy.testing.assert_array_equal(lift, 0.0)
        numpy.testing.assert_allclose(drag, [[0, 0, 0], [0, 0, -1], [0, 0, 1]], atol=0)


# --- forces -----------------------------------------------------------------------------------


def dynamic_force(speed, area=0.01, scale=1.0, rho=AIR_DENSITY):
    return 0.5 * rho * scale * area * speed**2


def test_forces_of_the_pitched_wing_by_hand():
    alpha, speed, area, scale = math.radians(12), 15.0, 0.02, 0.8
    v, n = pitched_wing(alpha, speed)
    f_lift, f_drag = aero.segment_forces(v, n, area, scale, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    q = dynamic_force(speed, area, scale)
    numpy.testing.assert_allclose(f_lift, [0, 0, q * EAGLE_CL(alpha)], atol=1e-13)
    numpy.testing.assert_allclose(f_drag, [-q * EAGLE_CD(alpha), 0, 0], atol=1e-13)


def test_zero_air_speed_gives_zero_force_and_finite_gradient():
    v = numpy.zeros((2, 3))
    n = numpy.array([[0, 0, 1.0], [0.6, 0, 0.8]])
    for f_lift, f_drag in (
        aero.segment_forces(v, n, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD),
        casadi_eval(lambda a, b: aero.segment_forces(a, b, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD), v, n),
    ):
        numpy.testing.assert_array_equal(f_lift, 0.0)
        numpy.testing.assert_array_equal(f_drag, 0.0)
    # The force is quadratic in v, so its gradient at v = 0 is 0, not NaN.
    vs, ns = casadi.SX.sym("v", 1, 3), casadi.SX.sym("n", 1, 3)
    f_lift, f_drag = aero.segment_forces(vs, ns, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    jac = casadi.Function("j", [vs, ns], [casadi.jacobian(casadi.horzcat(f_lift, f_drag), vs)])
    numpy.testing.assert_array_equal(numpy.array(jac([0, 0, 0], [0, 0, 1])), 0.0)


def test_air_along_the_normal_gives_drag_only_no_nan():
    v = numpy.array([0.0, 0, -6.0])  # air blowing straight down onto the top side
    f_lift, f_drag = aero.segment_forces(v, [0, 0, 1.0], 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    numpy.testing.assert_array_equal(f_lift, 0.0)
    numpy.testing.assert_allclose(f_drag, [0, 0, -dynamic_force(6.0) * 2.0], atol=1e-13)


@pytest.mark.parametrize("alpha_deg", [-60, -12, -3, 4, 10, 25, 70])
def test_flipping_the_normal_leaves_forces_unchanged_for_odd_cl(alpha_deg):
    v, n = pitched_wing(math.radians(alpha_deg))
    up = aero.segment_forces(v, n, 0.01, 1.0, AIR_DENSITY, ODD_CL, EAGLE_CD)
    down = aero.segment_forces(v, -n, 0.01, 1.0, AIR_DENSITY, ODD_CL, EAGLE_CD)
    numpy.testing.assert_allclose(down[0], up[0], atol=1e-14, err_msg="lift")
    numpy.testing.assert_allclose(down[1], up[1], atol=1e-14, err_msg="drag")


@pytest.mark.parametrize("alpha_deg", [-60, -12, 4, 10, 25, 70])
def test_flipping_the_normal_changes_the_eagle_lift_by_its_even_part(alpha_deg):
    """With n -> -n, θ -> -θ and l -> -l: the lift becomes -cl(-θ) q l instead of cl(θ) q l."""
    alpha = math.radians(alpha_deg)
    v, n = pitched_wing(alpha)
    up_lift, up_drag = aero.segment_forces(v, n, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    down_lift, down_drag = aero.segment_forces(v, -n, 0.01, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    q = dynamic_force(12.0)
    numpy.testing.assert_allclose(down_lift, [0, 0, -q * EAGLE_CL(-alpha)], atol=1e-14)
    difference = up_lift[2] - down_lift[2]
    assert difference == pytest.approx(q * (EAGLE_CL(alpha) + EAGLE_CL(-alpha)), abs=1e-14)
    assert abs(difference) > 1e-3, "the eagle's lift depends on which side is dorsal"
    numpy.testing.assert_allclose(down_drag, up_drag, atol=1e-14, err_msg="cd is even: drag unchanged")


def test_forces_scale_with_speed_squared_density_scale_and_area():
    v, n, area = random_segments(8, seed=5)
    base = aero.segment_forces(v, n, area, 0.7, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    for label, kwargs, factor in (
        ("speed x2", dict(v_air=2 * v), 4.0),
        ("rho x0.5", dict(rho=0.5 * AIR_DENSITY), 0.5),
        ("scale x3", dict(scale=2.1), 3.0),
        ("area x1.5", dict(area=1.5 * area), 1.5),
    ):
        args = dict(v_air=v, n=n, area=area, scale=0.7, rho=AIR_DENSITY, cl=EAGLE_CL, cd=EAGLE_CD) | kwargs
        got = aero.segment_forces(**args)
        for k in range(2):
            numpy.testing.assert_allclose(got[k], factor * base[k], rtol=1e-12, atol=1e-15, err_msg=label)


def test_forces_are_vectorized_and_agree_with_casadi():
    v, n, area = random_segments(12, seed=7)
    f_lift, f_drag = aero.segment_forces(v, n, area, 0.9, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    assert f_lift.shape == f_drag.shape == (12, 3)
    for i in range(12):
        one = aero.segment_forces(v[i], n[i], float(area[i]), 0.9, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
        numpy.testing.assert_allclose(one[0], f_lift[i], atol=1e-14)
        numpy.testing.assert_allclose(one[1], f_drag[i], atol=1e-14)
    batched = aero.segment_forces(v.reshape(3, 4, 3), n.reshape(3, 4, 3), area.reshape(3, 4), 0.9, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    numpy.testing.assert_allclose(batched[0].reshape(12, 3), f_lift, atol=1e-15)

    def forces(vs, ns, areas):
        return aero.segment_forces(vs, ns, areas, 0.9, AIR_DENSITY, EAGLE_CL, EAGLE_CD)

    for kind in (casadi.SX, casadi.MX):
        sx_lift, sx_drag = casadi_eval(forces, v, n, area, kind=kind)
        numpy.testing.assert_allclose(sx_lift, f_lift, atol=1e-12, err_msg=kind.__name__)
        numpy.testing.assert_allclose(sx_drag, f_drag, atol=1e-12, err_msg=kind.__name__)
    # Numeric per-segment areas beside symbolic velocities.
    sx_lift, _ = casadi_eval(lambda vs, ns: aero.segment_forces(vs, ns, area, 0.9, AIR_DENSITY, EAGLE_CL, EAGLE_CD), v, n)
    numpy.testing.assert_allclose(sx_lift, f_lift, atol=1e-12)


def test_total_force_is_the_sum_over_segments():
    v, n, area = random_segments(6, seed=11)
    f_lift, f_drag = aero.segment_forces(v, n, area, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    total = aero.segment_force_total(v, n, area, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD)
    numpy.testing.assert_allclose(total, numpy.sum(f_lift + f_drag, axis=0), atol=1e-14)
    (sx,) = casadi_eval(lambda vs, ns: aero.segment_force_total(vs, ns, area, 1.0, AIR_DENSITY, EAGLE_CL, EAGLE_CD), v, n)
    numpy.testing.assert_allclose(sx.ravel(), total, atol=1e-12)


@pytest.mark.parametrize("field, value", [("area", -0.01), ("scale", float("nan")), ("rho", 0.0)])
def test_bad_force_parameters_are_rejected(field, value):
    v, n = pitched_wing(0.1)
    args = dict(v_air=v, n=n, area=0.01, scale=1.0, rho=AIR_DENSITY, cl=EAGLE_CL, cd=EAGLE_CD) | {field: value}
    with pytest.raises(ParameterError, match=rf"^{field} = "):
        aero.segment_forces(**args)


# --- areas and the overlap scale ------------------------------------------------------------


def rotation(seed=2):
    q, _ = numpy.linalg.qr(numpy.random.default_rng(seed).normal(size=(3, 3)))
    return q


def test_polygon_area_by_hand_2d_3d_and_casadi():
    square = numpy.array([[0, 0], [2, 0], [2, 2], [0, 2.0]])
    triangle = numpy.array([[0, 0], [4, 0], [1, 3.0]])
    l_shape = numpy.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2.0]])  # non-convex
    for corners, area in ((square, 4.0), (triangle, 6.0), (l_shape, 4.0)):
        assert aero.polygon_area(corners) == pytest.approx(area, abs=1e-14)
        assert aero.polygon_area(corners[::-1]) == pytest.approx(area, abs=1e-14), "orientation does not matter"
        in_space = numpy.c_[corners, numpy.zeros(len(corners))] @ rotation().T + [1.0, -2.0, 0.5]
        assert aero.polygon_area(in_space) == pytest.approx(area, abs=1e-12)
        (sx,) = casadi_eval(aero.polygon_area, in_space)
        assert sx.item() == pytest.approx(area, abs=1e-12)


def test_polygon_area_rejects_bad_shapes():
    with pytest.raises(ParameterError, match="at least 3"):
        aero.polygon_area([[0, 0], [1, 1.0]])
    with pytest.raises(ParameterError, match=r"^vertices\.shape = .*\(K, 2\) or \(K, 3\)"):
        aero.polygon_area(numpy.zeros((4, 4)))
    # wing_area names the argument that is wrong
    with pytest.raises(ParameterError, match=r"^roots\.shape = "):
        aero.wing_area(numpy.zeros((3, 4)), TIPS)
    with pytest.raises(ParameterError, match=r"^tips\.shape = "):
        aero.wing_area(ROOTS, numpy.zeros(3))


# Three feathers, roots on the x axis 1 m apart, tips 2, 2 and 3 m out:
# a 1 x 2 rectangle (2 m²) and a trapezoid with parallel sides 2 and 3, width 1
# (2.5 m²): a_p = 4.5 m². Nine segments of 1 m² each: s = 4.5 / 9 = 0.5.
ROOTS = numpy.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
TIPS = numpy.array([[0.0, 2.0], [1.0, 2.0], [2.0, 3.0]])
SEGMENT_AREAS = numpy.ones((3, 3))


def test_wing_area_and_overlap_scale_by_hand():
    assert aero.wing_area(ROOTS, TIPS) == pytest.approx(4.5, abs=1e-14)
    assert aero.overlap_scale(ROOTS, TIPS, SEGMENT_AREAS) == pytest.approx(0.5, abs=1e-14)
    assert aero.overlap_scale(ROOTS, TIPS, [3.0, 3.0, 3.0]) == pytest.approx(0.5, abs=1e-14), "a list of areas"
    assert aero.overlap_scale(ROOTS[:2], TIPS[:2], [1.0, 1.0]) == pytest.approx(1.0), "no overlap: s = 1"
    outline = numpy.r_[ROOTS, TIPS[::-1]]
    assert aero.wing_area(ROOTS, TIPS) == pytest.approx(aero.polygon_area(outline), abs=1e-14)


def test_overlap_scale_in_space_and_on_casadi():
    lift3 = lambda p: numpy.c_[p, numpy.zeros(len(p))] @ rotation(4).T + [0.3, 0.1, -0.2]  # noqa: E731
    roots, tips = lift3(ROOTS), lift3(TIPS)
    assert aero.overlap_scale(roots, tips, SEGMENT_AREAS) == pytest.approx(0.5, abs=1e-12)
    (sx,) = casadi_eval(lambda r, t: aero.overlap_scale(r, t, SEGMENT_AREAS), roots, tips)
    assert sx.item() == pytest.approx(0.5, abs=1e-12)
    (sx,) = casadi_eval(lambda r, t, a: aero.overlap_scale(r, t, a), roots, tips, SEGMENT_AREAS)
    assert sx.item() == pytest.approx(0.5, abs=1e-12)
    # Moving feathers: the gradient exists and is finite, also for a folded (zero-area) wing.
    r, t = casadi.SX.sym("r", 3, 3), casadi.SX.sym("t", 3, 3)
    s = aero.overlap_scale(r, t, SEGMENT_AREAS)
    grad = casadi.Function("g", [r, t], [casadi.jacobian(s, casadi.vertcat(casadi.vec(r), casadi.vec(t)))])
    assert numpy.all(numpy.isfinite(numpy.array(grad(roots, tips))))
    assert numpy.all(numpy.isfinite(numpy.array(grad(roots, roots))))


def test_overlap_scale_errors():
    with pytest.raises(ParameterError, match="at least 2 feathers"):
        aero.overlap_scale(ROOTS[:1], TIPS[:1], [1.0])
    with pytest.raises(ParameterError, match="shape of roots"):
        aero.overlap_scale(ROOTS, TIPS[:2], SEGMENT_AREAS)
    with pytest.raises(ParameterError, match="shape of roots"):
        aero.overlap_scale(ROOTS, numpy.c_[TIPS, numpy.zeros(3)], SEGMENT_AREAS)
    with pytest.raises(ParameterError, match="positive sum"):
        aero.overlap_scale(ROOTS, TIPS, numpy.zeros(4))
    with pytest.raises(ParameterError, match=r"^segment_areas = .*>= 0"):
        aero.overlap_scale(ROOTS, TIPS, [2.0, -1.0])


def test_overlap_scale_takes_a_list_of_casadi_and_numeric_segment_areas():
    """A list of areas, some of them CasADi symbols: s = a_p / Σ a_i with the symbols' values."""
    a = casadi.SX.sym("a")
    s = aero.overlap_scale(ROOTS, TIPS, [a, 2.0, 3.0])
    assert isinstance(s, casadi.SX)
    value = float(casadi.Function("s", [a], [s])(1.5))
    assert value == pytest.approx(aero.wing_area(ROOTS, TIPS) / 6.5, rel=1e-14)
    assert value == pytest.approx(aero.overlap_scale(ROOTS, TIPS, [1.5, 2.0, 3.0]), rel=1e-14)


# --- figures and the widget (workbench.viz.aero) ------------------------------------------------


def test_figure8_draws_the_curves_and_labels_the_points():
    import matplotlib.pyplot as plt

    from workbench.viz.aero import CoefficientPanel, plot_coefficient_curves

    fig = plot_coefficient_curves(EAGLE_CL, EAGLE_CD)
    try:
        ax = fig.axes[0]
        lines = {line.get_label(): line for line in ax.get_lines()}
        lift_line = lines[r"lift $c_l(\theta)$"]
        deg = numpy.asarray(lift_line.get_xdata())
        numpy.testing.assert_allclose(lift_line.get_ydata(), EAGLE_CL(numpy.radians(deg)), atol=1e-14)
        assert deg.min() == -90 and deg.max() == 90 and "degrees" in ax.get_xlabel()
        texts = {t.get_text() for t in ax.texts}
        assert {"x0", "x1", "x2", "x3", "x4", "y0", "y1", "y2"} <= texts, texts
        assert len(fig.axes) == 2, "c_l/c_d on a right-hand axis"
        # Re-drawing with 3 lift points drops the extra labels instead of leaving them behind.
        panel = CoefficientPanel(ax)
        panel.update(CoefficientCurve([(-90, 0), (0, 1), (90, 0)]), EAGLE_CD)
        assert len(panel.lift_labels) == 3
    finally:
        plt.close(fig)


@pytest.mark.parametrize("angle_deg, lift_up", [(10.0, True), (-12.0, False), (15.0, True)])
def test_segment_in_stream_arrows_point_the_right_way(angle_deg, lift_up):
    import matplotlib.pyplot as plt

    from workbench.viz.aero import SegmentPanel, segment_in_stream

    seg = segment_in_stream(angle_deg, 12.0, 0.01, EAGLE_CL, EAGLE_CD)
    assert seg["theta"] == pytest.approx(math.radians(angle_deg), abs=1e-14), "the drawn plate has that angle of attack"
    fig, ax = plt.subplots()
    try:
        panel = SegmentPanel(ax)
        panel.update(angle_deg, 12.0, 0.01, EAGLE_CL, EAGLE_CD)
        (x0, z0), (x1, z1) = panel.lift_arrow._posA_posB  # matplotlib keeps the arrow's ends here
        assert (z1 > z0) == lift_up and x1 == pytest.approx(x0), "lift is vertical: the air is horizontal"
        (x0, z0), (x1, z1) = panel.drag_arrow._posA_posB
        assert x1 > x0 and z1 == pytest.approx(z0), "drag points downstream (+x)"
        assert f"{numpy.linalg.norm(seg['f_lift']):.3g} N" in panel.lift_text.get_text()
    finally:
        plt.close(fig)


def test_explorer_updates_one_figure_and_refuses_bad_points(capsys):
    from workbench.viz.aero import explore_lift_and_drag

    app = explore_lift_and_drag("eagle")
    figure = app.figure
    assert [a.value for a, _ in app.lift_sliders] == [p[0] for p in TABLE2_LIFT["eagle"]]
    app.speed.value = 20.0
    app.angle.value = 30.0
    assert app.figure is figure, "one figure, updated in place"
    assert math.isfinite(app.last_render_seconds)
    app.lift_sliders[2][0].value = -20.0  # x2 past x1 (-10°)
    assert "lift point x2" in app.message.value, app.message.value
    assert "increasing angle order" in app.message.value
    assert app.lift.points[2] == (-5.0, 0.0), "the last valid curve stays"
    app.lift_sliders[2][0].value = -6.0
    assert app.message.value == "" and app.lift.points[2] == (-6.0, 0.0)
    app.bird.value = "sparrow"
    assert [v.value for _, v in app.lift_sliders] == [p[1] for p in TABLE2_LIFT["sparrow"]]
    assert app.lift == CoefficientCurve(TABLE2_LIFT["sparrow"], name="cl")
    assert app.figure is figure
    capsys.readouterr()  # outside a kernel the Output widget prints its display() calls


def test_the_end_points_angles_stay_at_plus_minus_90(capsys):
    """x0, x4, y0, y2 span the angle of attack (§4.4; a bird file requires it): their angle sliders are fixed, the inner ones move."""
    from workbench.viz.aero import explore_lift_and_drag

    app = explore_lift_and_drag("eagle")
    for sliders in (app.lift_sliders, app.drag_sliders):
        angles = [a for a, _ in sliders]
        assert [a.disabled for a in angles] == [True] + [False] * (len(angles) - 2) + [True]
        assert (angles[0].value, angles[-1].value) == (-90.0, 90.0)
        assert not any(v.disabled for _, v in sliders)
    capsys.readouterr()


def test_explorer_blits_the_same_picture_as_a_full_redraw(capsys):
    """The app redraws only the axes' contents over a cached picture: the result is the full figure."""
    import io

    from PIL import Image

    from workbench.viz.aero import explore_lift_and_drag

    app = explore_lift_and_drag("eagle")
    for _ in range(3):
        app.lift_sliders[3][0].value += 1.0  # small moves keep the ranges: the fast path
    app.angle.value = 25.0
    full_draws = app.blitter.full_draws
    app.lift_sliders[3][0].value += 1.0
    assert app.blitter.full_draws == full_draws, "the cached axes were reused"
    app.speed.value = 25.0  # new numbers in the segment's axis label, which is redrawn with the contents
    assert app.blitter.full_draws == full_draws
    assert "½ρsa|v|² = 3.83 N" in app.segment_panel.ax.get_xlabel()
    blit = numpy.asarray(Image.open(io.BytesIO(app.png)), dtype=int)
    for artist in app.blitter.moving:
        artist.set_animated(False)
    buffer = io.BytesIO()
    app.figure.savefig(buffer, format="png")
    full = numpy.asarray(Image.open(buffer), dtype=int)
    differ = numpy.abs(blit - full).max(axis=-1) > 0
    assert differ.mean() < 1e-3, f"{differ.sum()} pixels differ"  # a few anti-aliased edges, drawn in another order
    capsys.readouterr()


def test_explorer_accepts_a_bird_that_is_not_bundled(capsys):
    import dataclasses

    from workbench.birds import load_bird
    from workbench.viz.aero import explore_lift_and_drag

    eagle = load_bird("eagle")
    steep = dataclasses.replace(eagle, name="steep eagle", lift=EAGLE_CL.with_point(3, value=5.5))
    app = explore_lift_and_drag(steep)
    assert app.bird.value == "steep eagle" and "eagle" in app.bird.options
    assert app.lift_sliders[3][1].value == 5.5, "a value beyond the usual slider range is not clamped"
    app.bird.value = "eagle"
    app.bird.value = "steep eagle"
    assert app.lift == steep.lift
    capsys.readouterr()


def test_repr_round_trips_full_precision():
    curve = CoefficientCurve([(-90, 0.1234567891234), (12.5, 1.0 / 3.0), (90, 2)], name="cd")
    assert eval(repr(curve), {"CoefficientCurve": CoefficientCurve}) == curve


# --- what mutation testing showed unchecked (benchmarks/mutation.py) ---------------------

#: Point sets the birds' curves do not exercise: monotone interior points with uneven spacing
#: (the harmonic-mean slopes), an end slope that the three-point formula points the wrong way
#: (set to 0), and one that it overshoots (limited to 3 δ).
TRICKY_POINTS = [
    [(-90, -1.0), (-20, -0.5), (0, 0.2), (30, 1.0), (90, 1.2)],
    [(-90, 0.0), (-80, 0.1), (-70, 10.1), (90, 12.0)],
    [(-90, 0.0), (-80, 1.0), (-70, -4.0), (90, -5.0)],
]


@pytest.mark.parametrize("points", TRICKY_POINTS)
def test_tricky_curves_match_scipy_pchip(points):
    curve = CoefficientCurve(points)
    deg = numpy.linspace(-90, 90, 721)
    oracle = PchipInterpolator([p[0] for p in points], [p[1] for p in points])
    numpy.testing.assert_allclose(curve(numpy.radians(deg)), oracle(deg), atol=1e-12)
    numpy.testing.assert_allclose(curve.derivative(numpy.radians(deg)), oracle.derivative()(deg) / RAD, atol=1e-10)


def test_curve_point_rules_at_their_boundaries():
    CoefficientCurve([(-90, 0.0), (90, 1.0)])  # the ends of the range are allowed
    for bad in ([(-90.5, 0.0), (90, 1.0)], [(-90, 0.0), (90.5, 1.0)], [(-90, 0.0), (0, 1.0), (0, 2.0)]):
        with pytest.raises(ParameterError):
            CoefficientCurve(bad)
    curve = CoefficientCurve([(-90, 0.0), (0, 1.0), (90, 0.5)])
    assert curve.name == "c"
    assert curve.with_point(-3, value=0.25).points[0] == (-90.0, 0.25)  # -n is the first point
    with pytest.raises(ParameterError):
        curve.with_point(3, value=0.25)
    assert repr(curve) == "CoefficientCurve([(-90, 0), (0, 1), (90, 0.5)], name='c')"


def test_forces_at_the_degenerate_air_velocities():
    """v ∥ n: no lift and θ = ±90°; v = 0: nothing and θ = 0; slow air: the same coefficients as fast air."""
    n = (0.0, 0.0, 1.0)
    lift, drag, theta = aero.forces_from_components((0.0, 0.0, 3.0), n, 0.1, lambda t: 1.0 + 0 * t, lambda t: 0.5 + 0 * t)
    assert lift == (0.0, 0.0, 0.0) and theta == pytest.approx(math.pi / 2) and drag[2] == pytest.approx(0.1 * 0.5 * 9.0)
    _, _, theta = aero.forces_from_components((0.0, 0.0, -3.0), n, 0.1, lambda t: 1.0 + 0 * t, lambda t: 0.5 + 0 * t)
    assert theta == pytest.approx(-math.pi / 2)
    # nearly parallel (|N|² below 1e-24 |v|⁴): still no lift at all
    lift, _, _ = aero.forces_from_components((1e-13, 0.0, 1.0), n, 0.1, lambda t: 1.0 + 0 * t, lambda t: 0.5 + 0 * t)
    assert lift == (0.0, 0.0, 0.0)
    lift, drag, theta = aero.forces_from_components((0.0, 0.0, 0.0), n, 0.1, lambda t: 1.0 + 0 * t, lambda t: 0.5 + 0 * t)
    assert lift == drag == (0.0, 0.0, 0.0) and theta == 0.0
    cl, cd = CoefficientCurve([(-90, -0.5), (0, 0.3), (90, 0.5)]), CoefficientCurve([(-90, 1.0), (0, 0.1), (90, 1.0)])
    for speed in (1e-7, 0.5, 12.0):
        v_air = speed * numpy.array([-0.8, 0.1, 0.6])
        lift, drag = aero.segment_forces(v_air, numpy.array(n), 0.02, 1.0, AIR_DENSITY, cl, cd)
        q = 0.5 * AIR_DENSITY * 0.02 * float(v_air @ v_air)
        theta = math.asin(0.6 / numpy.linalg.norm([-0.8, 0.1, 0.6]))
        assert aero.angle_of_attack(v_air, numpy.array(n)) == pytest.approx(theta, rel=1e-12)
        assert numpy.linalg.norm(lift) == pytest.approx(q * cl(theta), rel=1e-9), speed
        assert numpy.linalg.norm(drag) == pytest.approx(q * cd(theta), rel=1e-9), speed


@pytest.mark.parametrize("kind", [casadi.SX, casadi.MX])
def test_segment_forces_with_per_row_areas_on_casadi(kind):
    v, n, area = random_segments(4, seed=3)
    scale = numpy.array([0.5, 0.7, 0.9, 1.1])
    cl, cd = CoefficientCurve([(-90, -0.5), (0, 0.3), (90, 0.5)]), CoefficientCurve([(-90, 1.0), (0, 0.1), (90, 1.0)])
    want = aero.segment_forces(v, n, area, scale, AIR_DENSITY, cl, cd)
    vs, ns = kind.sym("v", 4, 3), kind.sym("n", 4, 3)
    got = casadi.Function("f", [vs, ns], list(aero.segment_forces(vs, ns, area, scale, AIR_DENSITY, cl, cd)))(v, n)
    for g, w in zip(got, want):
        numpy.testing.assert_allclose(numpy.array(g), w, rtol=1e-12, atol=1e-15)


def test_explorer_text_and_sliders_are_readable(capsys):
    """Lesson 04's explorer: every text at >= 9 pt on screen (was 6-7.5), every slider's track >= 200 px (was 54-74)."""
    from workbench.viz.apps import MIN_TEXT_PT, small_texts
    from workbench.viz.aero import explore_lift_and_drag
    from workbench.viz.wingbeat import SLIDER_CHROME_PX

    app = explore_lift_and_drag("eagle")
    assert small_texts(app.figure) == [], f"texts below {MIN_TEXT_PT} pt on screen"
    app.angle.value = 40.0
    app.bird.value = "sparrow"  # new sliders and a relayout
    assert small_texts(app.figure) == []
    sliders = [s for pair in app.lift_sliders + app.drag_sliders for s in pair] + [app.angle, app.speed, app.area]
    for s in sliders:
        width, label = (int(v.removesuffix("px")) for v in (s.layout.width, s.style.description_width))
        assert width - label - SLIDER_CHROME_PX >= 200, (s.description, width, label)
    capsys.readouterr()
