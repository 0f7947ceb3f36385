"""Flight paths, merging paths, desired orientation and scenario files (§3, §6, App. B).

Known answers (a line, a circle sampled by many control points, the closest
point on both), the arc-length parametrisation, the §6 merging path (starts at
the bird, joins p smoothly, keeps |v|), Appendix B's desired orientation
(level flight upright, banking into a turn by atan(v²κ/g), facing the
airspeed, the vertical fallback, pitching back when braking), every bundled
scenario, and broken scenario files (a typed error naming file and field).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy
import pytest

from workbench.birds import load_bird
from workbench.errors import BirdFileError, ParameterError
from workbench.path import (
    FlightPath,
    GustSpec,
    PathFileError,
    Scenario,
    available_scenarios,
    desired_orientation,
    frame_to_quaternion,
    load_scenario,
    merging_path,
    quaternion_to_matrix,
)

G = 9.81


def circle_arc(radius=10.0, fraction=0.5, n=120, speed=10.0, z=0.0):
    """A counter-clockwise (left-turning) arc about the origin, from (R, 0, z)."""
    theta = numpy.linspace(0.0, 2.0 * math.pi * fraction, n)
    points = numpy.column_stack([radius * numpy.cos(theta), radius * numpy.sin(theta), numpy.full(n, z)])
    return FlightPath(points, numpy.full(n, speed), name="circle")


def hairpin():
    """Out along +x for 20 m, a U-turn of radius 1 m, back along y = 2: a path that comes back near itself."""
    out = [(x, 0.0, 0.0) for x in numpy.arange(0.0, 20.0, 0.25)]
    turn = [(20.0 + math.sin(a), 1.0 - math.cos(a), 0.0) for a in numpy.linspace(0.0, math.pi, 25)]
    back = [(x, 2.0, 0.0) for x in numpy.arange(19.75, -0.01, -0.25)]
    points = numpy.array(out + turn + back)
    return FlightPath(points, numpy.full(len(points), 5.0), name="hairpin")


# --- the spline -------------------------------------------------------------------------


def test_straight_line():
    path = FlightPath([[1.0, 2.0, 3.0], [4.0, 6.0, 3.0]], [5.0, 7.0])
    assert path.length == pytest.approx(5.0, abs=1e-12)
    s = numpy.linspace(0.0, 5.0, 11)
    numpy.testing.assert_allclose(path.tangent(s), numpy.tile([0.6, 0.8, 0.0], (11, 1)), atol=1e-12)
    numpy.testing.assert_allclose(path.curvature(s), 0.0, atol=1e-12)
    numpy.testing.assert_array_equal(path.normal(s), 0.0)  # documented: zeros where straight
    numpy.testing.assert_allclose(path.point(2.5), [2.5, 4.0, 3.0], atol=1e-12)
    assert path.point(2.5).shape == (3,) and path.point(s).shape == (11, 3)
    # s is clipped to [0, length]
    numpy.testing.assert_allclose(path.point(-1.0), [1.0, 2.0, 3.0], atol=1e-12)
    numpy.testing.assert_allclose(path.point(99.0), [4.0, 6.0, 3.0], atol=1e-12)
    assert path.at_end(5.0) and path.at_end(5.0 - 1e-7) and not path.at_end(4.9)
    assert path.sample(7).shape == (7, 3)


def test_collinear_points_stay_straight():
    path = FlightPath([[0, 0, 0], [1, 0, 0], [3, 0, 0], [7, 0, 0]], [1, 1, 1, 1])
    s = numpy.linspace(0.0, path.length, 50)
    numpy.testing.assert_allclose(path.curvature(s), 0.0, atol=1e-9)
    numpy.testing.assert_allclose(path.point(s)[:, 0], s, atol=1e-9)


@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.9])
def test_circle_curvature_normal_length(fraction):
    R = 10.0
    path = circle_arc(R, fraction, n=160)
    assert path.length == pytest.approx(2.0 * math.pi * R * fraction, rel=1e-6)
    s = numpy.linspace(0.0, path.length, 500)
    numpy.testing.assert_allclose(path.curvature(s) * R, 1.0, rtol=1e-3)  # the ends included
    points = path.point(s)
    to_centre = -points / numpy.linalg.norm(points, axis=1, keepdims=True)
    numpy.testing.assert_allclose(path.normal(s), to_centre, atol=1e-3)
    numpy.testing.assert_allclose(numpy.sum(path.normal(s) * path.tangent(s), axis=1), 0.0, atol=1e-12)
    numpy.testing.assert_allclose(numpy.linalg.norm(points, axis=1), R, atol=1e-4)


def test_arc_length_parametrisation():
    # An uneven, twisting path: chord length is not arc length, so the re-parametrisation is tested.
    points = [[0, 0, 0], [3, 1, 0], [4, 5, 1], [8, 6, 3], [9, 2, 4], [13, 0, 4]]
    path = FlightPath(points, [1, 2, 3, 4, 5, 6])
    h = 1e-5
    s = numpy.linspace(2 * h, path.length - 2 * h, 400)
    derivative = (path.point(s + h) - path.point(s - h)) / (2 * h)
    numpy.testing.assert_allclose(numpy.linalg.norm(derivative, axis=1), 1.0, atol=1e-6)
    numpy.testing.assert_allclose(derivative, path.tangent(s), atol=1e-6)
    # The path passes through its control points, at arc lengths path.knots.
    numpy.testing.assert_allclose(path.point(path.knots), points, atol=1e-9)
    # Curvature against finite differences of the tangent: |dt/ds| = κ, dt/ds = κ n.
    h = 1e-4
    s = numpy.linspace(2 * h, path.length - 2 * h, 400)
    dt = (path.tangent(s + h) - path.tangent(s - h)) / (2 * h)
    numpy.testing.assert_allclose(numpy.linalg.norm(dt, axis=1), path.curvature(s), atol=1e-5)
    numpy.testing.assert_allclose(dt, path.curvature(s)[:, None] * path.normal(s), atol=1e-5)


def test_speed_interpolation_and_velocity():
    path = FlightPath([[0, 0, 0], [10, 0, 0], [10, 10, 0]], [2.0, 12.0, 4.0])
    k = path.knots
    assert path.speed(0.0) == pytest.approx(2.0)
    assert path.speed(k[1]) == pytest.approx(12.0)
    assert path.speed(0.5 * k[1]) == pytest.approx(7.0)  # linear in s
    assert path.speed(k[1] + 0.25 * (k[2] - k[1])) == pytest.approx(10.0)
    assert path.speed(path.length + 5.0) == pytest.approx(4.0)
    s = numpy.linspace(0.0, path.length, 30)
    v = path.velocity(s)
    numpy.testing.assert_allclose(numpy.linalg.norm(v, axis=1), path.speed(s), atol=1e-12)
    numpy.testing.assert_allclose(v, path.speed(s)[:, None] * path.tangent(s), atol=1e-12)
    # Travel time of a linear speed ramp: Δs ln(v1/v0)/(v1 - v0).
    ramp = FlightPath([[0, 0, 0], [12, 0, 0]], [2.0, 10.0])
    assert ramp.travel_time() == pytest.approx(12.0 * math.log(5.0) / 8.0, rel=1e-12)


@pytest.mark.parametrize(
    "points, speeds, parameter",
    [
        ([[0, 0, 0]], [1.0], "points"),
        ([[0, 0], [1, 1]], [1.0, 1.0], "points"),
        ([[0, 0, 0], [numpy.nan, 0, 0]], [1.0, 1.0], "points"),
        ([[0, 0, 0], [1, 0, 0], [1, 0, 0]], [1.0, 1.0, 1.0], "points"),
        ([[0, 0, 0], [1, 0, 0]], [1.0], "speeds"),
        ([[0, 0, 0], [1, 0, 0]], [1.0, -1.0], "speeds"),
        ([[0, 0, 0], [1, 0, 0]], [1.0, numpy.inf], "speeds"),
    ],
)
def test_flight_path_validation(points, speeds, parameter):
    with pytest.raises(ParameterError) as info:
        FlightPath(points, speeds)
    assert info.value.parameter == parameter


# --- the closest point ------------------------------------------------------------------


def test_closest_on_a_line():
    path = FlightPath([[0, 0, 0], [10, 0, 0]], [1, 1])
    assert path.closest([3.3, 2.0, -1.0]) == pytest.approx(3.3, abs=1e-9)
    assert path.closest([-4.0, 1.0, 0.0]) == 0.0
    assert path.closest([14.0, 1.0, 0.0]) == pytest.approx(10.0, abs=1e-12)
    # A window clips the answer to its range.
    assert path.closest([8.0, 1.0, 0.0], s_hint=2.0, window=3.0) == pytest.approx(5.0, abs=1e-12)


def test_closest_on_a_circle_is_exact():
    R = 10.0
    path = circle_arc(R, 0.5, n=160)
    for angle in numpy.linspace(0.2, 2.9, 10):
        x = numpy.array([2.5 * R * math.cos(angle), 2.5 * R * math.sin(angle), 0.7])
        s = path.closest(x)
        assert math.isfinite(s)
        assert s == pytest.approx(R * angle, abs=1e-4)  # the spline is a circle to ~1e-5
        # Exact on the spline itself: p(s) - x is perpendicular to the tangent ...
        assert abs(numpy.dot(path.point(s) - x, path.tangent(s))) < 1e-9
        # ... and no nearby s is closer.
        nearby = s + numpy.linspace(-1e-3, 1e-3, 201)
        assert numpy.linalg.norm(path.point(s) - x) <= numpy.min(numpy.linalg.norm(path.point(nearby) - x, axis=1)) + 1e-12


def test_closest_with_a_hint_does_not_jump():
    path = hairpin()
    back_start = 20.0 + math.pi  # arc length where the return leg begins (approximately)
    x = [5.0, 1.2, 0.0]  # 1.2 m from the outward leg, 0.8 m from the return leg
    s_free = path.closest(x)
    assert s_free == pytest.approx(back_start + 15.0, abs=0.05)
    s_hinted = path.closest(x, s_hint=4.0, window=3.0)
    assert s_hinted == pytest.approx(5.0, abs=1e-6)
    assert abs(numpy.dot(path.point(s_hinted) - x, path.tangent(s_hinted))) < 1e-9
    assert path.closest(x, s_hint=4.0) == pytest.approx(s_free, abs=1e-9)  # no window: the whole path


# --- the merging path (§6) ----------------------------------------------------------------


def bent_path():
    """A lead-in then a 90-degree left arc of radius 30 m, speeds rising 8 -> 12 m/s."""
    theta = numpy.linspace(0.0, math.pi / 2, 30)
    arc = numpy.column_stack([30.0 * numpy.sin(theta), 30.0 * (1 - numpy.cos(theta)), numpy.zeros(30)])
    points = numpy.vstack([[[-20.0, 0.0, 0.0], [-10.0, 0.0, 0.0]], arc])
    return FlightPath(points, numpy.linspace(8.0, 12.0, 32), name="bent")


def angle(a, b):
    return math.acos(min(1.0, max(-1.0, float(numpy.dot(a, b)))))


@pytest.mark.parametrize("position", [[5.0, -2.0, 1.0], [-12.0, 1.5, -0.5], [20.0, 12.0, 2.0]])
def test_merging_path_joins_smoothly(position):
    path = bent_path()
    x = numpy.array(position)
    s_c = path.closest(x)
    deviation = numpy.linalg.norm(x - path.point(s_c))
    merged = merging_path(path, x)
    assert merged.name == "bent'"
    # It starts at the bird, along p's tangent at the closest point.
    numpy.testing.assert_allclose(merged.point(0.0), x, atol=1e-12)
    assert angle(merged.tangent(0.0), path.tangent(s_c)) < 1e-4
    # The default merge length: max(0.1 length clipped to [2, 10] m, 4 deviation).
    L = max(min(max(0.1 * path.length, 2.0), 10.0), 4.0 * deviation)
    s_m = min(s_c + L, path.length)
    join = merged.closest(path.point(s_m))
    numpy.testing.assert_allclose(merged.point(join), path.point(s_m), atol=1e-6)
    # C1 (and close to C2) at the join.
    for ds in (-0.02, 0.0, 0.02):
        assert angle(merged.tangent(join + ds), path.tangent(s_m + ds)) < 2e-3
    assert merged.curvature(join) == pytest.approx(path.curvature(s_m), abs=3e-3)
    # After the join p' is p (to well under 1 mm).
    for s in numpy.linspace(s_m, path.length, 60):
        y = path.point(s)
        assert numpy.linalg.norm(merged.point(merged.closest(y)) - y) < 1e-3
    assert merged.length - join == pytest.approx(path.length - s_m, abs=1e-3)
    # |v'| = |v| at corresponding points; v' is along p'.
    assert merged.speed(0.0) == pytest.approx(path.speed(s_c), rel=1e-9)
    for s in numpy.linspace(join, merged.length, 20):
        assert merged.speed(s) == pytest.approx(path.speed(path.closest(merged.point(s))), abs=1e-3)
    s = numpy.linspace(0.0, merged.length, 50)
    v = merged.velocity(s)
    numpy.testing.assert_allclose(numpy.linalg.norm(v, axis=1), merged.speed(s), atol=1e-12)
    numpy.testing.assert_allclose(numpy.cross(v, merged.tangent(s)), 0.0, atol=1e-9)
    speeds = merged.speed(s)
    assert numpy.all((speeds >= 8.0 - 1e-9) & (speeds <= 12.0 + 1e-9))


def test_merging_path_on_the_path_is_the_path():
    path = bent_path()
    s_c = 12.0
    merged = merging_path(path, path.point(s_c))
    assert merged.length == pytest.approx(path.length - s_c, abs=1e-6)
    s = numpy.linspace(0.0, merged.length, 300)
    numpy.testing.assert_allclose(merged.point(s), path.point(s + s_c), atol=1e-6)
    numpy.testing.assert_allclose(merged.speed(s), path.speed(s + s_c), atol=1e-9)


def test_merging_path_past_the_end_and_explicit_length():
    path = bent_path()
    x = path.point(path.length - 1.0) + numpy.array([0.0, 0.0, 2.0])
    merged = merging_path(path, x, merge_length=50.0)
    numpy.testing.assert_allclose(merged.point(merged.length), path.point(path.length), atol=1e-9)
    numpy.testing.assert_allclose(merged.point(0.0), x, atol=1e-12)
    # An explicit merge length sets the join.
    x = numpy.array([0.0, -1.0, 0.0])
    merged = merging_path(path, x, s_closest=20.0, merge_length=6.0)
    assert merged.closest(path.point(26.0)) == pytest.approx(merged.length - (path.length - 26.0), abs=1e-3)
    with pytest.raises(ParameterError):
        merging_path(path, [numpy.nan, 0.0, 0.0])
    with pytest.raises(ParameterError):
        merging_path(path, x, merge_length=-1.0)


# --- desired orientation (Appendix B) ---------------------------------------------------


def axes(q):
    R = quaternion_to_matrix(q)
    return R[:, 0], R[:, 1], R[:, 2]


def test_level_straight_flight_is_upright():
    path = FlightPath([[0, 0, 10], [50, 0, 10]], [12.0, 12.0])
    q = desired_orientation(path, 20.0, 12.0, 12.0, 0.3)
    numpy.testing.assert_allclose(q, [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    # Heading along another horizontal direction: a pure yaw.
    path = FlightPath([[0, 0, 10], [0, 50, 10]], [12.0, 12.0])
    forward, left, up = axes(desired_orientation(path, 20.0, 12.0, 12.0, 0.3))
    numpy.testing.assert_allclose(forward, [0, 1, 0], atol=1e-12)
    numpy.testing.assert_allclose(left, [-1, 0, 0], atol=1e-12)
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("speed", [8.0, 12.0])
def test_level_turn_banks_toward_the_centre(speed):
    R = 25.0
    path = circle_arc(R, 0.5, n=160, speed=speed, z=10.0)
    s1 = 0.5 * path.length
    q = desired_orientation(path, s1, speed, speed, 0.3)
    forward, left, up = axes(q)
    bank = math.atan(speed**2 * path.curvature(s1) / G)
    assert bank == pytest.approx(math.atan(speed**2 / (R * G)), rel=2e-3)
    assert angle(up, [0.0, 0.0, 1.0]) == pytest.approx(bank, abs=1e-9)
    # The tilt is toward the centre (the turn's inside, left for a counter-clockwise turn).
    normal = path.normal(s1)
    assert numpy.dot(up, normal) == pytest.approx(math.sin(bank), abs=1e-9)
    numpy.testing.assert_allclose(forward, path.tangent(s1), atol=1e-9)  # level and along the path
    assert numpy.dot(left, normal) > 0.0
    numpy.testing.assert_allclose(numpy.cross(up, forward), left, atol=1e-12)


def test_heading_follows_the_airspeed_with_wind():
    path = FlightPath([[0, 0, 10], [50, 0, 10]], [10.0, 10.0])
    wind = (0.0, 5.0, 0.0)  # from the right, blowing toward +y: the bird crabs into it
    forward, _, up = axes(desired_orientation(path, 10.0, 10.0, 10.0, 0.3, wind=wind))
    numpy.testing.assert_allclose(forward, numpy.array([10.0, -5.0, 0.0]) / math.hypot(10.0, 5.0), atol=1e-12)
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    # A climbing path: the heading is the horizontal airspeed; forward stays horizontal (up is vertical).
    climb = FlightPath([[0, 0, 0], [30, 30, 10]], [10.0, 10.0])
    forward, _, _ = axes(desired_orientation(climb, 5.0, 10.0, 10.0, 0.3))
    numpy.testing.assert_allclose(forward, [math.sqrt(0.5), math.sqrt(0.5), 0.0], atol=1e-12)


def test_vertical_path_falls_back_to_previous_forward():
    path = FlightPath([[0, 0, 0], [0, 0, 10]], [3.0, 3.0])
    q = desired_orientation(path, 5.0, 3.0, 3.0, 0.3, previous_forward=(0.0, 2.0, 0.5))
    assert numpy.all(numpy.isfinite(q)) and numpy.linalg.norm(q) == pytest.approx(1.0)
    forward, _, up = axes(q)
    numpy.testing.assert_allclose(forward, [0, 1, 0], atol=1e-12)
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    # Without a previous direction: +x; a path that turns vertical: its last heading.
    forward, _, _ = axes(desired_orientation(path, 5.0, 3.0, 3.0, 0.3))
    numpy.testing.assert_allclose(forward, [1, 0, 0], atol=1e-12)
    bent = FlightPath([[0, 0, 0], [0, 5, 0], [0, 5.001, 10], [0, 5.001, 20]], [3.0] * 4)
    q = desired_orientation(bent, bent.length, 3.0, 3.0, 0.3)
    assert numpy.all(numpy.isfinite(q))
    assert axes(q)[0][1] > 0.9
    # A wind that cancels the airspeed, and free fall along the path: still finite.
    level = FlightPath([[0, 0, 10], [50, 0, 10]], [10.0, 10.0])
    assert numpy.all(numpy.isfinite(desired_orientation(level, 5.0, 10.0, 10.0, 0.3, wind=(10.0, 0.0, 0.0))))
    q = desired_orientation(level, 5.0, 10.0, 10.0, 0.3, gravity=(0.0, 0.0, 0.0))
    numpy.testing.assert_allclose(q, [0, 0, 0, 1], atol=1e-12)


def test_braking_tilts_the_up_axis_back():
    path = FlightPath([[0, 0, 10], [50, 0, 10]], [10.0, 10.0])
    forward, _, up = axes(desired_orientation(path, 10.0, 12.0, 10.0, 0.5))  # slowing at 4 m/s²
    pitch = math.atan(4.0 / G)
    numpy.testing.assert_allclose(up, [-math.sin(pitch), 0.0, math.cos(pitch)], atol=1e-12)
    numpy.testing.assert_allclose(forward, [math.cos(pitch), 0.0, math.sin(pitch)], atol=1e-12)  # nose up
    # Speeding up is ignored (the paper's R(.)): upright.
    _, _, up = axes(desired_orientation(path, 10.0, 8.0, 10.0, 0.5))
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)


def test_a_flare_brakes_toward_the_paths_speed():
    """flare=True: a_t from the bird's start speed to the path's, whatever the bird's own end speed; the paper's reading uses that."""
    path = FlightPath([[0, 0, 10], [50, 0, 10]], [9.0, 9.0])
    pitch = math.atan((12.0 - 9.0) / 0.5 / G)  # 12 m/s down to the path's 9 m/s within the 0.5 s window
    for v_end in (12.0, 10.0, 7.0):  # not slowing, slowing less than the path asks, and more: the flare asks the same
        _, _, up = axes(desired_orientation(path, 10.0, 12.0, v_end, 0.5, flare=True))
        numpy.testing.assert_allclose(up, [-math.sin(pitch), 0.0, math.cos(pitch)], atol=1e-12)
    _, _, up = axes(desired_orientation(path, 10.0, 12.0, 12.0, 0.5))  # the paper's: a bird that does not slow stays upright
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    _, _, up = axes(desired_orientation(path, 10.0, 8.0, 8.0, 0.5, flare=True))  # slower than the path: upright (R(.))
    numpy.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    with pytest.raises(ParameterError, match="flare"):
        desired_orientation(path, 10.0, 12.0, 12.0, 0.5, flare="yes")


def test_bank_and_pitch_keep_the_heading():
    # Braking in a turn: up tilts inward and back; the heading stays the airspeed's.
    path = circle_arc(20.0, 0.5, n=160, speed=10.0, z=10.0)
    s1 = 0.3 * path.length
    forward, left, up = axes(desired_orientation(path, s1, 13.0, 10.0, 0.5))
    heading = path.tangent(s1)[:2] / numpy.linalg.norm(path.tangent(s1)[:2])
    numpy.testing.assert_allclose(forward[:2] / numpy.linalg.norm(forward[:2]), heading, atol=1e-12)
    assert abs(numpy.dot(forward, up)) < 1e-12


def test_frame_to_quaternion_round_trip():
    rng = numpy.random.default_rng(3)
    rotations = [numpy.diag([1.0, -1.0, -1.0]), numpy.diag([-1.0, 1.0, -1.0]), numpy.diag([-1.0, -1.0, 1.0])]
    for _ in range(50):
        q = rng.normal(size=4)
        rotations.append(quaternion_to_matrix(q / numpy.linalg.norm(q)))
    for R in rotations:
        q = frame_to_quaternion(R[:, 0], R[:, 1], R[:, 2])
        assert q[3] >= 0.0 and numpy.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        numpy.testing.assert_allclose(quaternion_to_matrix(q), R, atol=1e-12)
    with pytest.raises(ParameterError):
        frame_to_quaternion([1, 0, 0], [0, -1, 0], [0, 0, 1])  # left-handed


# --- bundled scenarios ---------------------------------------------------------------


BIRDS = ("eagle", "raven", "sparrow")
KINDS = ("takeoff", "perch", "cruise", "descent", "turn-left", "turn-right", "landing", "full")


def test_every_scenario_is_bundled():
    names = available_scenarios()
    assert names == tuple(sorted(names))
    expected = {f"{bird}-{kind}" for bird in BIRDS for kind in KINDS} | {"eagle-gust"}
    assert expected <= set(names)


@pytest.mark.parametrize("name", available_scenarios())
def test_bundled_scenario_is_sane(name):
    scenario = load_scenario(name)
    assert isinstance(scenario, Scenario) and scenario.name == name
    path = scenario.path
    bird = load_bird(scenario.bird)
    assert name.startswith(bird.name)
    assert path.length > 1.0
    assert numpy.all(path.speeds[1:-1] > 0.0) and numpy.all(path.speeds >= 0.0)
    assert scenario.start_speed == pytest.approx(path.speed(0.0), abs=0.5)
    time = scenario.flight_time
    if name.endswith("-full"):
        assert 3.0 < time < 8.5
    elif name.endswith("-gust"):
        assert 2.0 < time < 4.0
    elif name.endswith("-perch"):  # a dive, a speed-up and a level cruise: tens of wingbeats
        assert 3.0 < time < 7.6 and 20 <= time * bird.reference.wingbeat_frequency <= 50
    else:  # a few wingbeats
        assert 1.0 <= time <= 1.6
        assert 3.5 <= time * bird.reference.wingbeat_frequency <= 25
    # Followable: the path's acceleration v²κ stays below 0.8 g, and speeds within 60 % of cruise above.
    s = numpy.linspace(0.0, path.length, 2000)
    assert numpy.max(path.speed(s) ** 2 * path.curvature(s)) < 0.8 * G
    assert numpy.max(path.speeds) <= 1.6 * bird.reference.cruise_speed
    # The orientation Appendix B asks for is defined all along.
    for s1 in numpy.linspace(0.0, path.length, 25):
        q = desired_orientation(path, s1, path.speed(s1), path.speed(s1), 1.0 / bird.reference.wingbeat_frequency)
        assert numpy.all(numpy.isfinite(q))
    assert all(source.strip() for source in scenario.sources.values())


@pytest.mark.parametrize("bird", BIRDS)
def test_full_flight_time_matches_table_2(bird):
    scenario = load_scenario(f"{bird}-full")
    table_2 = load_bird(bird).reference.flight_time
    assert scenario.flight_time == pytest.approx(table_2, rel=0.25)


@pytest.mark.parametrize("bird", BIRDS)
def test_scenario_shapes(bird):
    cruise = load_bird(bird).reference.cruise_speed
    takeoff = load_scenario(f"{bird}-takeoff").path
    assert takeoff.point(takeoff.length)[2] > takeoff.point(0.0)[2] + 0.5  # climbs
    assert numpy.all(numpy.diff(takeoff.speeds) > 0) and takeoff.speeds[0] <= 3.0
    landing = load_scenario(f"{bird}-landing").path
    assert landing.point(landing.length)[2] == pytest.approx(0.0, abs=1e-9)
    assert numpy.all(numpy.diff(landing.speeds) < 0) and 1.5 <= landing.speeds[-1] <= 3.0
    descent = load_scenario(f"{bird}-descent").path
    dive = math.degrees(math.asin(-descent.tangent(descent.length)[2]))
    assert 15.0 <= dive <= 25.0
    assert numpy.allclose(descent.speeds, cruise)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        turn = load_scenario(f"{bird}-turn-{side}").path
        end = turn.point(turn.length)
        assert sign * end[1] > 0.5 and abs(end[2] - turn.point(0.0)[2]) < 1e-9  # level, toward ±y
        kappa = numpy.max(turn.curvature(numpy.linspace(0.0, turn.length, 500)))
        bank = math.degrees(math.atan(cruise**2 * kappa / G))
        assert 20.0 <= bank <= 35.0
    full = load_scenario(f"{bird}-full")
    assert full.start_speed <= 3.0 and full.path.speeds[-1] <= 3.0
    assert numpy.max(full.path.speeds) == pytest.approx(cruise, rel=0.05)


def test_gust_scenario():
    scenario = load_scenario("eagle-gust")
    assert len(scenario.gusts) == 1
    gust = scenario.gusts[0]
    assert isinstance(gust, GustSpec)
    assert abs(gust.vector[1]) > 3.0 and gust.vector[0] == 0.0  # from the side
    assert 0.0 < gust.start and gust.start + gust.duration < scenario.flight_time  # it stops before the end
    assert 0.0 <= gust.ramp <= 0.5 * gust.duration


def test_load_scenario_by_path_and_unknown_name():
    name = "eagle-cruise"
    bundled = load_scenario(name)
    again = load_scenario(Path(bundled.source))
    numpy.testing.assert_array_equal(again.path.points, bundled.path.points)
    with pytest.raises(PathFileError, match="eagle-cruise"):
        load_scenario("eagle-cruse")  # did you mean ...?


# --- broken files --------------------------------------------------------------------

VALID = '''\
format_version = 1
name = "broken"
description = "a test scenario"
bird = "eagle"

[start]
speed_m_per_s = { value = 10.0, source = "test" }

[path]
source = "test"
points_m = [[0, 0, 0], [5, 0, 0], [10, 1, 0]]
speeds_m_per_s = [10.0, 10.0, 10.0]

[wind]
constant_m_per_s = [0.0, 0.0, 0.0]
source = "test"

[[wind.gusts]]
start_s = 0.2
duration_s = 0.5
vector_m_per_s = [0.0, 4.0, 0.0]
ramp_s = 0.1
source = "test"
'''


def write(tmp_path, text, name="broken"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_valid_template_loads(tmp_path):
    scenario = load_scenario(write(tmp_path, VALID))
    assert scenario.name == "broken" and scenario.bird == "eagle"
    assert scenario.gusts == (GustSpec(0.2, 0.5, (0.0, 4.0, 0.0), 0.1),)
    assert scenario.sources["path"] == "test" and scenario.sources["start.speed_m_per_s"] == "test"
    # [wind] is optional.
    bare = load_scenario(write(tmp_path, VALID.split("[wind]")[0]))
    assert bare.wind == (0.0, 0.0, 0.0) and bare.gusts == ()


BROKEN = [
    ("unknown top-level key", lambda t: 'colour = "red"\n' + t, "colour"),
    ("missing bird", lambda t: t.replace('bird = "eagle"\n', ""), "bird"),
    ("unknown bird", lambda t: t.replace('bird = "eagle"', 'bird = "eagel"'), "bird"),
    ("format version", lambda t: t.replace("format_version = 1", "format_version = 2"), "format_version"),
    ("name not the file's", lambda t: t.replace('name = "broken"', 'name = "other"'), "name"),
    ("missing start", lambda t: re.sub(r"\[start\]\n.*\n", "", t), "start"),
    ("start without source", lambda t: t.replace('value = 10.0, source = "test"', "value = 10.0"), "start.speed_m_per_s.source"),
    ("negative start speed", lambda t: t.replace("value = 10.0", "value = -1.0"), "start.speed_m_per_s"),
    ("one control point", lambda t: t.replace("[[0, 0, 0], [5, 0, 0], [10, 1, 0]]", "[[0, 0, 0]]"), "path.points_m"),
    ("a 2D point", lambda t: t.replace("[5, 0, 0]", "[5, 0]"), "path.points_m"),
    ("a non-finite point", lambda t: t.replace("[5, 0, 0]", "[5, nan, 0]"), "path.points_m"),
    ("repeated point", lambda t: t.replace("[10, 1, 0]", "[5, 0, 0]"), "path.points_m"),
    ("wrong speed count", lambda t: t.replace("[10.0, 10.0, 10.0]", "[10.0, 10.0]"), "path.speeds_m_per_s"),
    ("negative speed", lambda t: t.replace("[10.0, 10.0, 10.0]", "[10.0, -10.0, 10.0]"), "path.speeds_m_per_s"),
    ("infinite speed", lambda t: t.replace("[10.0, 10.0, 10.0]", "[10.0, inf, 10.0]"), "path.speeds_m_per_s"),
    ("speed as text", lambda t: t.replace("[10.0, 10.0, 10.0]", '[10.0, "fast", 10.0]'), "path.speeds_m_per_s"),
    ("path without source", lambda t: t.replace('[path]\nsource = "test"\n', "[path]\n"), "path.source"),
    ("unknown path key", lambda t: t.replace("[path]\n", "[path]\nspline = 3\n"), "path.spline"),
    ("wind vector of 2", lambda t: t.replace("constant_m_per_s = [0.0, 0.0, 0.0]", "constant_m_per_s = [0.0, 0.0]"), "wind.constant_m_per_s"),
    ("gust ramp too long", lambda t: t.replace("ramp_s = 0.1", "ramp_s = 0.4"), "wind.gusts[0].ramp_s"),
    ("gust of zero duration", lambda t: t.replace("duration_s = 0.5", "duration_s = 0.0"), "wind.gusts[0].duration_s"),
    ("gust unknown key", lambda t: t.replace("ramp_s = 0.1", "ramp_s = 0.1\nstrength = 2"), "wind.gusts[0].strength"),
    ("gust without source", lambda t: t[: t.rindex('source = "test"')], "wind.gusts[0].source"),
    ("gust missing start", lambda t: t.replace("start_s = 0.2\n", ""), "wind.gusts[0].start_s"),
]


@pytest.mark.parametrize("label, mutate, field", BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_scenario_names_file_and_field(tmp_path, label, mutate, field):
    path = write(tmp_path, mutate(VALID))
    with pytest.raises(PathFileError) as info:
        load_scenario(path)
    error = info.value
    assert isinstance(error, BirdFileError)
    assert error.path == str(path) and error.field == field, str(error)
    assert error.expected and str(path) in str(error)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(PathFileError) as info:
        load_scenario(tmp_path / "missing.toml")
    assert info.value.field == "" and "readable" in info.value.expected
    path = write(tmp_path, "format_version = = 1\n")
    with pytest.raises(PathFileError) as info:
        load_scenario(path)
    assert info.value.field == "" and info.value.expected == "valid TOML"
