"""The characteristic points reach the whole bird (workbench.polar, Bird.with_curves; §4.4, issue 14).

The fast path (an AeroBasis: every segment's θ and force per unit
coefficient, then any curves) is checked against the simulator's own
evaluation of the feathers with the edited bird, against a drag-only case
whose force is ½ ρ U² times the wing and tail area, and against the U²
scaling of the steady glide.
"""

from __future__ import annotations

import math

import numpy
import pytest

from workbench.aero import AIR_DENSITY, CoefficientCurve
from workbench.birds import load_bird
from workbench.errors import ParameterError
from workbench.model import bird_model, spread_pose
from workbench.polar import glide_polar, tethered_forces
from workbench.simulate import build

EAGLE = load_bird("eagle")
#: x3 (the stall peak) moved from (15°, 1.8) to (10°, 1.4): a real edit, not a no-op.
EDITED_LIFT = [(-90.0, -0.5), (-10.0, -1.26), (-5.0, 0.0), (10.0, 1.4), (90.0, 0.5)]
EDITED_DRAG = [(-90.0, 2.0), (0.0, 0.2), (90.0, 2.0)]


@pytest.fixture(scope="module")
def polar():
    return glide_polar("eagle", angles_deg=(-4.0, 0.0, 5.0, 12.0, 25.0))


@pytest.fixture(scope="module")
def beat():
    return tethered_forces("eagle", samples=16, pitch=0.1)


# --- Bird.with_curves ------------------------------------------------------------------------------


def test_with_curves_replaces_only_the_curves_given():
    edited = EAGLE.with_curves(lift=EDITED_LIFT)
    assert edited.lift_points_deg == tuple(EDITED_LIFT)
    assert edited.drag is EAGLE.drag and edited.skeleton is EAGLE.skeleton and edited.mass == EAGLE.mass
    assert EAGLE.lift_points_deg[3] == (15.0, 1.8)  # the original is untouched (frozen)
    assert "edited" in edited.sources["lift.points_deg"] and "edited" not in edited.sources["drag.points_deg"]
    both = EAGLE.with_curves(lift=CoefficientCurve(EDITED_LIFT, name="cl"), drag=EDITED_DRAG)
    assert both.lift == edited.lift and both.drag.points == tuple(EDITED_DRAG)
    assert both.lift(math.radians(10.0)) == pytest.approx(1.4, abs=1e-12)
    assert EAGLE.with_curves() is EAGLE


@pytest.mark.parametrize(
    "kwargs, field, words",
    [
        ({"lift": EDITED_LIFT[:4]}, "lift.points_deg", "5 (angle_deg, cl) points"),
        ({"lift": [(-80.0, -0.5)] + EDITED_LIFT[1:]}, "lift.points_deg", "x0 at -90 deg"),
        ({"lift": EDITED_LIFT[:3] + [(-6.0, 1.4), (90.0, 0.5)]}, "lift.points_deg (cl.points[3])", "increasing"),
        ({"lift": EDITED_LIFT[:3] + [(10.0, 11.0), (90.0, 0.5)]}, "lift.points_deg x3", "[-10, 10]"),
        ({"drag": [(-90.0, 2.0), (0.0, -0.1), (90.0, 2.0)]}, "drag.points_deg y1", "[0, 10]"),
        ({"drag": [(-90.0, 2.0), (0.0, float("nan")), (90.0, 2.0)]}, "drag.points_deg y1", "cd"),
        ({"drag": "y0 y1 y2"}, "drag.points_deg", "pairs of numbers"),
    ],
)
def test_with_curves_refuses_what_a_bird_file_refuses(kwargs, field, words):
    with pytest.raises(ParameterError) as info:
        EAGLE.with_curves(**kwargs)
    assert info.value.parameter == field
    assert words in info.value.expected


def test_an_edited_bird_reaches_the_simulator():
    """build() with the edited bird evaluates the edited curves (numpy path: no compile here)."""
    beat = EAGLE.default_wingbeat()
    original = build(EAGLE, mode="numpy").tethered_beat(beat, samples=8)
    edited = build(EAGLE.with_curves(lift=EDITED_LIFT), mode="numpy").tethered_beat(beat, samples=8)
    assert abs(edited.mean_force[2] - original.mean_force[2]) > 0.05 * abs(original.mean_force[2])


# --- the tethered beat -----------------------------------------------------------------------------


def test_tethered_forces_equal_the_simulators_tethered_beat(beat):
    direct = build(EAGLE, mode="numpy").tethered_beat(EAGLE.default_wingbeat(), samples=16, pitch=0.1)
    numpy.testing.assert_allclose(beat.times, direct.times)
    numpy.testing.assert_allclose(beat.force, direct.force, rtol=0, atol=1e-9 * numpy.abs(direct.force).max())
    assert beat.mean_thrust == pytest.approx(direct.mean_force[0], rel=1e-12)
    assert beat.lift_to_weight == pytest.approx(direct.lift_to_weight, rel=1e-12)


def test_tethered_forces_with_edited_curves_equal_the_edited_birds_simulator(beat):
    edited = beat.with_curves(lift=EDITED_LIFT, drag=EDITED_DRAG)
    direct = build(EAGLE.with_curves(lift=EDITED_LIFT, drag=EDITED_DRAG), mode="numpy").tethered_beat(EAGLE.default_wingbeat(), samples=16, pitch=0.1)
    numpy.testing.assert_allclose(edited.force, direct.force, rtol=0, atol=1e-9 * numpy.abs(direct.force).max())
    assert edited.mean_lift != pytest.approx(beat.mean_lift, rel=0.05)
    assert beat.with_curves().mean_lift == beat.mean_lift  # nothing edited, nothing changes


def test_tethered_forces_refuse_bad_input():
    for kwargs, field in (({"samples": 1}, "samples"), ({"speed": 0.0}, "speed"), ({"speed": "fast"}, "speed"), ({"pitch": 2.0}, "pitch"), ({"beat": (1, 2)}, "beat")):
        with pytest.raises(ParameterError) as info:
            tethered_forces("eagle", **kwargs)
        assert info.value.parameter == field


# --- the glide polar -------------------------------------------------------------------------------


def _direct_glide_force(bird, angle_deg, speed):
    """The edited bird's own feather model at the spread pose, pitched: Σ segment lift + drag (world)."""
    model = bird_model(bird)
    q, tail_spread = spread_pose(model.skeleton)
    q = numpy.array(q, dtype=float)
    a = math.radians(angle_deg)
    q[3:7] = (0.0, -math.sin(a / 2), 0.0, math.cos(a / 2))  # nose up by a
    v = numpy.zeros(model.skeleton.tree.nv)
    # The trunk's velocity in its own frame for flying world +x: R(a)^T (U, 0, 0).
    v[0:3] = speed * numpy.array([math.cos(a), 0.0, -math.sin(a)])
    loads = model.feathers.segment_loads(q, v, tail_spread, model.feathers.initial_state(), numpy.zeros(3))
    return sum(s.force.sum(axis=(0, 1)) for s in loads.values())


def test_the_glide_polar_equals_the_edited_birds_feathers(polar):
    edited = polar.with_curves(lift=EDITED_LIFT)
    bird = EAGLE.with_curves(lift=EDITED_LIFT)
    for k, angle in enumerate(polar.angles_deg):
        expected = _direct_glide_force(bird, angle, polar.speed)
        numpy.testing.assert_allclose(edited.force[k], expected, rtol=1e-10, atol=1e-10)
        assert edited.lift[k] == pytest.approx(expected[2]) and edited.drag[k] == pytest.approx(-expected[0])


def test_drag_only_curves_give_half_rho_u_squared_times_the_area(polar):
    """c_l = 0, c_d = 1: every segment's drag is ½ ρ s a U² backward, and Σ s a is the rows' covered area (Figure 7)."""
    flat = polar.with_curves(lift=[(-90, 0), (-10, 0), (-5, 0), (15, 0), (90, 0)], drag=[(-90, 1), (0, 1), (90, 1)])
    model = bird_model("eagle")
    q, tail_spread = spread_pose(model.skeleton)
    area = sum(model.feathers.geometry(q, tail_spread, model.feathers.initial_state()).areas.values())
    expected = 0.5 * AIR_DENSITY * polar.speed**2 * area
    numpy.testing.assert_allclose(flat.drag, expected, rtol=1e-9)
    numpy.testing.assert_allclose(flat.lift, 0.0, atol=1e-9 * expected)


def test_the_steady_glide_balances_the_weight(polar):
    """At glide_speed the resultant is the weight; sink / speed = D / |F| (the force ∝ U², checked by recomputing)."""
    k = 3  # 12°
    u = float(polar.glide_speed[k])
    again = glide_polar("eagle", angles_deg=[polar.angles_deg[k]], speed=u)
    assert math.hypot(again.lift[0], again.drag[0]) == pytest.approx(polar.weight, rel=1e-9)
    assert polar.sink_speed[k] == pytest.approx(u * again.drag[0] / polar.weight, rel=1e-9)
    assert polar.glide_ratio[k] == pytest.approx(again.lift[0] / again.drag[0], rel=1e-9)
    assert math.isnan(polar.sink_speed[0]) or polar.lift[0] > 0  # no glide without lift


def test_moving_the_stall_point_x3_lower_lowers_the_best_glide_lift():
    polar = glide_polar("eagle", angles_deg=numpy.arange(-5.0, 21.0, 1.0))
    angle, ratio = polar.best_glide()
    assert ratio == pytest.approx(float(numpy.nanmax(numpy.where(polar.lift > 0, polar.glide_ratio, numpy.nan))))
    lower = polar.with_curves(lift=EAGLE.lift.with_point(3, value=1.2))
    assert numpy.all(lower.lift[polar.angles_deg > -5.0] < polar.lift[polar.angles_deg > -5.0])
    assert lower.best_glide()[1] < ratio


def test_glide_polar_refuses_bad_input():
    for kwargs, field in (({"angles_deg": [0.0, 90.0]}, "angles_deg"), ({"angles_deg": []}, "angles_deg"), ({"angles_deg": [float("nan")]}, "angles_deg"), ({"speed": -3.0}, "speed")):
        with pytest.raises(ParameterError) as info:
            glide_polar("eagle", **kwargs)
        assert info.value.parameter == field
    with pytest.raises(ParameterError) as info:
        glide_polar("eagle", angles_deg=[0.0]).with_curves(drag=[(-90, 1), (90, 1)])
    assert info.value.parameter == "drag.points_deg"
