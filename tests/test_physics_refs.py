"""The assembled simulator's aerodynamics against references written here (issue 16).

Each quantity is computed in the test from first principles (the standard
atmosphere, ``½ ρ a c |v|²`` per vane segment, a strip-theory sum over the
wing) from the simulator's own geometry, and compared with what the built
simulator (``simulate.build``) feeds its dynamics. ρ appears on one side
only, as the ISA number, so a wrong ``AIR_DENSITY`` or a lost ``½`` cannot
cancel out.
"""

from __future__ import annotations

import math

import numpy
import pytest
from aero_refs import ISA_P0, ISA_R, ISA_RHO, ISA_T0, curve, scale_key, segment_by_hand

from workbench import aero
from workbench.simulate import build
from workbench.wingbeat import targets


def test_air_density_is_the_isa_sea_level_value():
    assert ISA_P0 / (ISA_R * ISA_T0) == pytest.approx(ISA_RHO, abs=5e-5)
    assert aero.AIR_DENSITY == pytest.approx(ISA_RHO, abs=5e-4)


@pytest.fixture(scope="module")
def eagle():
    return build("eagle", mode="numpy")


def glide_state(sim, glide_deg, phase=None, sideslip_deg=0.0):
    """A level trunk moving ``glide_deg`` below the horizon (and ``sideslip_deg`` to the left), joints at rest.

    The pose: neutral (straight, spread wings), or the default beat's at ``phase`` (a fraction of the beat),
    whose dihedral, sweep and twists turn every link frame away from the trunk's.
    """
    angles = None
    if phase is not None:
        beat = sim.bird.default_wingbeat()
        angles = targets(beat, phase * float(beat.duration), sim.bird.limits).q
    x = sim.initial_state(angles=angles)
    speed = sim.bird.reference.cruise_speed
    g, b = math.radians(glide_deg), math.radians(sideslip_deg)
    x[21:24] = speed * numpy.array([math.cos(g) * math.cos(b), math.cos(g) * math.sin(b), -math.sin(g)])  # trunk frame = world
    x[24:27] = 0.0  # no trunk rotation: every point moves with the trunk
    return x


def test_coefficient_curves_are_pchip_through_the_points(eagle):
    """The hand references below use scipy's PCHIP; the bird's curves must be that interpolant."""
    bird = eagle.bird
    for c in (bird.lift, bird.drag):
        ref = curve(c.points)
        for deg in (-80, -30, -7.5, -2, 0, 4, 11, 14.9, 40, 85):
            assert float(c(math.radians(deg))) == pytest.approx(ref(math.radians(deg)), rel=1e-9, abs=1e-12), (c.name, deg)


@pytest.mark.parametrize("phase", [None, 0.4])
@pytest.mark.parametrize("group, feather, segment", [("primaries_left", 3, 0), ("secondaries_right", 8, 2), ("rectrices_left", 1, 1)])
def test_one_segment_force_in_the_assembled_simulator_is_half_rho_a_c_v_squared(eagle, group, feather, segment, phase):
    sim = eagle
    x = glide_state(sim, 4.0, phase, sideslip_deg=0.0 if phase is None else 7.0)
    q, v, spread, f = sim.layout.split(x)
    geometry = sim.feathers.geometry(q, spread, f)
    corners = geometry.corners[group][feather, segment]
    v_air = -x[21:24]  # still air; the whole bird translates (no rotation, joints at rest)
    lift, drag, theta = segment_by_hand(corners, v_air, geometry.scales[scale_key(group)], curve(sim.bird.lift.points), curve(sim.bird.drag.points))
    got = sim.feathers.segment_loads(q, v, spread, f, numpy.zeros(3))[group]
    numpy.testing.assert_allclose(got.lift[feather, segment], lift, rtol=1e-9, atol=1e-12)
    numpy.testing.assert_allclose(got.drag[feather, segment], drag, rtol=1e-9, atol=1e-12)
    assert got.angle_of_attack[feather, segment] == pytest.approx(theta, rel=1e-9)
    assert numpy.linalg.norm(lift) > 1e-3  # a real load, not an empty comparison


@pytest.mark.parametrize("glide_deg, phase, sideslip_deg", [(3.0, None, 0.0), (8.0, None, 0.0), (5.0, 0.4, -6.0)])
def test_whole_bird_lift_at_a_glide_angle_is_the_strip_theory_sum(eagle, glide_deg, phase, sideslip_deg):
    """Sum ½ ρ s a c(θ) |v|² over every vane segment (strip theory, written here) = the force the simulator applies.

    The simulator's force is ``Trajectory.aero_force`` of its first step: the
    sum of the wrenches its dynamics receives.
    """
    sim = eagle
    x = glide_state(sim, glide_deg, phase, sideslip_deg)
    q, v, spread, f = sim.layout.split(x)
    geometry = sim.feathers.geometry(q, spread, f)
    v_air = -x[21:24]
    cl, cd = curve(sim.bird.lift.points), curve(sim.bird.drag.points)
    lift = numpy.zeros(3)
    drag = numpy.zeros(3)
    for group, corners in geometry.corners.items():
        scale = geometry.scales[scale_key(group)]
        for seg in corners.reshape(-1, 4, 3):
            fl, fd, _ = segment_by_hand(seg, v_air, scale, cl, cd)
            lift += fl
            drag += fd
    traj = sim.simulate(sim.bird.default_wingbeat(), x, duration=sim.dt)
    got = traj.aero_force[0]
    numpy.testing.assert_allclose(got, lift + drag, rtol=1e-9, atol=1e-9)
    # lift is the part across the flight direction; it carries a good part of the weight
    d = v_air / numpy.linalg.norm(v_air)
    assert got @ d == pytest.approx(drag @ d + lift @ d, rel=1e-9)
    weight = sim.skeleton.total_mass * 9.81
    assert 0.3 < numpy.linalg.norm(lift) / weight < 3.0
