"""The induced and body drag beyond the paper's feather model (workbench.extra_drag, issue 12).

Checked against momentum theory's own equation and its two limits, against
the textbook induced drag ``k L² / (½ ρ V² π b²)`` of fast flight, against
Pennycuick's parasite drag, numpy against CasADi (values and finite
derivatives at rest), through the bird file's ``[extra_drag]`` table, in the
simulator (numpy against the compiled step, the force it adds), and in the
glide polar against real birds' glide ratios.
"""

from __future__ import annotations

import dataclasses
import math

import casadi
import numpy
import pytest

from workbench.aero import AIR_DENSITY
from workbench.birds import load_bird, parse_bird
from workbench.errors import BirdFileError, ParameterError
from workbench.extra_drag import BODY_DRAG_COEFFICIENT, INDUCED_POWER_FACTOR, ExtraDrag, body_frontal_area, induced_speed
from workbench.polar import glide_polar
from workbench.simulate import Simulator
from workbench.spatial import quat_to_rotation

EAGLE = load_bird("eagle")
SPAN = EAGLE.reference.span
DRAG = ExtraDrag(span=SPAN, body_frontal_area=body_frontal_area(EAGLE.mass), body_drag_coefficient=BODY_DRAG_COEFFICIENT)

TABLE = """
[extra_drag]
induced_power_factor = { value = 1.2, source = "Pennycuick 2008, ch. 3" }
body_frontal_area_m2 = { value = 0.0194, source = "Pennycuick 2008, ch. 3: 0.00813 m^0.666" }
body_drag_coefficient = { value = 0.1, source = "Pennycuick 2008, ch. 3" }
"""


def eagle_with(table: str = TABLE):
    with open(EAGLE.path, encoding="utf-8") as file:
        return parse_bird(file.read() + table, path="eagle-extra-drag.toml")


# --- momentum theory --------------------------------------------------------------------------


@pytest.mark.parametrize("lift, speed", [(36.0, 0.0), (36.0, 2.5), (36.0, 12.0), (5.0, 30.0), (0.0, 10.0)])
def test_the_induced_speed_solves_momentum_theory(lift, speed):
    area = 0.25 * math.pi * SPAN**2
    w = float(induced_speed(lift, speed, area))
    c = lift / (2.0 * AIR_DENSITY * area)
    assert w**2 * (speed**2 + w**2) == pytest.approx(c**2, rel=1e-9, abs=1e-12)
    assert w >= 0.0


def test_the_induced_speed_has_the_hover_and_fast_flight_limits():
    area = 0.25 * math.pi * SPAN**2
    c = 36.0 / (2.0 * AIR_DENSITY * area)
    assert float(induced_speed(36.0, 0.0, area)) == pytest.approx(math.sqrt(c), rel=1e-12)
    assert float(induced_speed(36.0, 200.0, area)) == pytest.approx(c / 200.0, rel=1e-6)


def test_fast_flight_gets_the_textbook_induced_drag():
    """Lift 36 N across a 40 m/s stream: the drag is k L² / (½ ρ V² π b²) within 0.1 %, and the lift barely changes."""
    induced = ExtraDrag(span=SPAN)
    speed, lift = 40.0, 36.0
    extra = induced.force(numpy.array([0.0, 0.0, lift]), numpy.array([speed, 0.0, 0.0]))
    textbook = INDUCED_POWER_FACTOR * lift**2 / (0.5 * AIR_DENSITY * speed**2 * math.pi * SPAN**2)
    assert -extra[0] == pytest.approx(textbook, rel=1e-3)
    assert abs(extra[2]) < 1e-3 * lift
    assert extra[1] == 0.0


def test_the_lift_is_tilted_back_not_grown():
    """Rotating F⊥ by ε keeps its magnitude: the extra force adds no energy across the stream."""
    induced = ExtraDrag(span=SPAN)
    for speed in (2.0, 6.0, 12.0):
        force = numpy.array([0.0, 3.0, 36.0])
        tilted = force + induced.force(force, numpy.array([speed, 0.0, 0.0]))
        assert numpy.linalg.norm(tilted) == pytest.approx(numpy.linalg.norm(force), rel=1e-12)
        assert tilted[0] < 0.0  # a drag


def test_the_body_drag_is_pennycuicks_parasite_drag():
    """No wing force: only ½ ρ V² S_b C_Db, against the airspeed, in any direction."""
    airspeed = numpy.array([8.0, -3.0, 2.0])
    extra = DRAG.force(numpy.zeros(3), airspeed)
    v = numpy.linalg.norm(airspeed)
    expected = -0.5 * AIR_DENSITY * v * body_frontal_area(EAGLE.mass) * BODY_DRAG_COEFFICIENT * airspeed
    numpy.testing.assert_allclose(extra, expected, rtol=1e-12)


def test_numpy_and_casadi_agree_and_stay_finite_at_rest():
    f, u = casadi.SX.sym("f", 1, 3), casadi.SX.sym("u", 1, 3)
    out = DRAG.force(f, u)
    fn = casadi.Function("extra", [f, u], [out, casadi.jacobian(out, casadi.horzcat(f, u))])
    for force, air in [((1.0, 0.5, 30.0), (11.0, 0.2, -1.0)), ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.0, 0.0, 36.0), (0.0, 0.0, 0.0))]:
        value, jac = fn(numpy.array([force]), numpy.array([air]))
        numpy.testing.assert_allclose(numpy.array(value).ravel(), DRAG.force(numpy.array(force), numpy.array(air)), rtol=1e-12, atol=1e-12)
        assert numpy.all(numpy.isfinite(numpy.array(jac)))


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="span"):
        ExtraDrag(span=0.0)
    with pytest.raises(ParameterError, match="induced_power_factor"):
        ExtraDrag(span=1.0, induced_power_factor=-1.0)
    with pytest.raises(ParameterError, match="body_drag_coefficient"):
        ExtraDrag(span=1.0, body_drag_coefficient=math.nan)


# --- the bird file ----------------------------------------------------------------------------


def test_a_bird_without_the_table_flies_the_paper_model():
    for name in ("eagle", "raven", "sparrow"):
        assert load_bird(name).extra_drag is None


def test_the_table_is_read_with_its_sources():
    bird = eagle_with()
    assert bird.extra_drag == ExtraDrag(span=SPAN, induced_power_factor=1.2, body_frontal_area=0.0194, body_drag_coefficient=0.1)
    assert bird.sources["extra_drag.induced_power_factor"] == "Pennycuick 2008, ch. 3"


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("value = 1.2,", "value = -1,", "extra_drag.induced_power_factor"),
        ("value = 0.0194,", 'value = "big",', "extra_drag.body_frontal_area_m2"),
        ('body_drag_coefficient = { value = 0.1, source = "Pennycuick 2008, ch. 3" }\n', "", "extra_drag.body_drag_coefficient"),
        ("induced_power_factor =", "induced_power_factr =", "extra_drag.induced_power_factr"),
    ],
)
def test_a_broken_table_names_its_field(old, new, field):
    with pytest.raises(BirdFileError) as caught:
        eagle_with(TABLE.replace(old, new))
    assert caught.value.field == field
    assert "eagle-extra-drag.toml" in str(caught.value)


def test_with_extra_drag_gives_the_tables_bird():
    """Pennycuick's values through Bird.with_extra_drag equal a file's [extra_drag] table with them; None gives the paper's model back."""
    edited = EAGLE.with_extra_drag()
    assert edited.extra_drag == ExtraDrag.pennycuick(EAGLE.mass, SPAN) == DRAG
    assert edited.extra_drag == dataclasses.replace(eagle_with().extra_drag, body_frontal_area=body_frontal_area(EAGLE.mass))
    assert "Bird.with_extra_drag" in edited.sources["extra_drag.body_frontal_area_m2"]
    assert edited.with_extra_drag(None).extra_drag is None
    assert "extra_drag.induced_power_factor" not in edited.with_extra_drag(None).sources
    custom = ExtraDrag(span=1.0, induced_power_factor=1.0)
    assert EAGLE.with_extra_drag(custom).extra_drag is custom
    with pytest.raises(ParameterError, match="extra_drag"):
        EAGLE.with_extra_drag("textbook")


# --- the simulator and the polar --------------------------------------------------------------


@pytest.fixture(scope="module")
def simulators():
    bird = eagle_with()
    return Simulator(bird, mode="numpy"), Simulator(bird, mode="compiled")


def test_the_compiled_step_runs_the_same_equations(simulators):
    numpy_sim, compiled = simulators
    beat = EAGLE.default_wingbeat()
    a, b = numpy_sim.simulate(beat, duration=0.03), compiled.simulate(beat, duration=0.03)
    numpy.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)
    numpy.testing.assert_allclose(a.aero_force, b.aero_force, rtol=0, atol=1e-9)


def test_the_feathers_meet_the_downwash_and_the_trunk_the_body_drag(simulators):
    """The step's feathers see the wind plus ExtraDrag.downwash; the trunk's body force carries ExtraDrag.parasite; nothing else changes."""
    numpy_sim, _ = simulators
    paper = Simulator("eagle", mode="numpy")
    q, v, s, f = numpy_sim.layout.split(numpy_sim.initial_state(speed=11.9))
    v = v.copy()
    v[2] = -1.0  # sinking too: the airspeed is not along the trunk
    wind = numpy.array([1.0, -0.5, 0.3])
    R = numpy.asarray(quat_to_rotation(q[3:7]))
    airspeed = R @ v[0:3] - wind
    weight = float(numpy_sim.skeleton.total_mass) * float(numpy.linalg.norm(numpy_sim.gravity))
    extra = numpy_sim.bird.extra_drag
    downwash, body = extra.downwash(airspeed, R[:, 2], weight), extra.parasite(airspeed)
    fext, _, _, force, _ = numpy_sim._aero_numpy(q, v, s, f, wind)
    fext0, _, _, force0, _ = paper._aero_numpy(q, v, s, f, wind + downwash)
    numpy.testing.assert_allclose(force, force0 + body, rtol=1e-12, atol=1e-12)
    numpy.testing.assert_allclose(fext[0, 0:3], fext0[0, 0:3] + R.T @ body, rtol=1e-12, atol=1e-12)
    numpy.testing.assert_array_equal(fext[1:], fext0[1:])
    assert abs(numpy.dot(downwash, airspeed)) < 1e-12 and downwash[2] < 0.0  # across the flight, down
    n = R[:, 2] - (R[:, 2] @ airspeed) / (airspeed @ airspeed) * airspeed  # the trunk's up across the airspeed
    held = weight * n[2] / numpy.linalg.norm(n)  # the weight's share the wing holds across the path
    assert 0.9 * weight < held < weight
    assert numpy.linalg.norm(downwash) == pytest.approx(1.2 * float(induced_speed(held, numpy.linalg.norm(airspeed), extra.disc_area)))


@pytest.mark.parametrize("gamma_deg", [0.0, 10.0, 30.0, 60.0])
def test_the_disc_carries_the_weight_across_the_path(gamma_deg):
    """A glide at γ below the horizon, trunk along the path: the disc carries W cos γ (the glide's lift), not W."""
    weight, gamma = 40.0, math.radians(gamma_deg)
    air = 15.0 * numpy.array([math.cos(gamma), 0.0, -math.sin(gamma)])
    up = numpy.array([math.sin(gamma), 0.0, math.cos(gamma)])  # the trunk's dorsal axis, perpendicular to the path
    w = numpy.linalg.norm(DRAG.downwash(air, up, weight))
    assert w == pytest.approx(DRAG.induced_power_factor * float(induced_speed(weight * math.cos(gamma), 15.0, DRAG.disc_area)), rel=1e-12)


@pytest.mark.parametrize(
    "air, up",
    [
        ([0.0, 0.0, -15.0], [1.0, 0.0, 0.0]),  # a vertical dive: no weight across the path
        ([15.0, 0.0, 0.0], [0.0, 0.0, -1.0]),  # upside down
        ([15.0, 0.0, 0.0], [0.0, 1.0, 0.0]),  # on its side, rolled 90°
        ([15.0, 0.0, 0.0], [0.0, 0.6, -0.8]),  # rolled past 90°
    ],
)
def test_no_downwash_without_weight_to_carry_on_the_trunks_side(air, up):
    """Nothing to carry on the back's side: no downwash, never an upwash that would roll the bird further."""
    assert numpy.linalg.norm(DRAG.downwash(numpy.array(air), numpy.array(up), 40.0)) == 0.0


def test_the_downwash_follows_the_simulators_gravity():
    """The world's up is against the simulator's gravity: with gravity along +x, a bird whose back faces -x carries its weight."""
    sim = Simulator(load_bird("eagle").with_extra_drag(), mode="numpy", gravity=(9.81, 0.0, 0.0))
    assert sim._vertical == (-1.0, 0.0, 0.0)
    w = DRAG.downwash(numpy.array([0.0, 0.0, 15.0]), numpy.array([-1.0, 0.0, 0.0]), 40.0, vertical=sim._vertical)
    assert w[0] > 0.0 and w[1] == 0.0 and w[2] == 0.0  # the air moves along gravity, +x


def test_the_downwash_makes_the_textbook_induced_drag_in_fast_flight():
    """Fast flight, w ≪ V: a 40 m/s stream gets k W² / (½ ρ V² π b²) worth of downwash angle, k w / V."""
    weight, speed = 36.0, 40.0
    w = numpy.linalg.norm(DRAG.downwash(numpy.array([speed, 0.0, 0.0]), numpy.array([0.0, 0.0, 1.0]), weight))
    textbook = INDUCED_POWER_FACTOR * weight**2 / (0.5 * AIR_DENSITY * speed**2 * math.pi * SPAN**2)
    assert weight * w / speed == pytest.approx(textbook, rel=1e-3)  # L tan ε = the induced drag


def test_the_tethered_beat_of_the_polar_is_the_simulators():
    """workbench.polar's fast path and Simulator.tethered_beat agree with the extra drag too (downwash and body drag)."""
    from workbench.polar import tethered_forces

    bird = eagle_with()
    fast = tethered_forces(bird, samples=8, pitch=0.1)
    slow = Simulator(bird, mode="numpy").tethered_beat(bird.default_wingbeat(), samples=8, pitch=0.1)
    numpy.testing.assert_allclose(fast.force, slow.force, rtol=1e-10, atol=1e-10)
    paper = tethered_forces("eagle", samples=8, pitch=0.1)
    assert fast.mean_thrust < paper.mean_thrust  # the wake and the body cost thrust


def test_the_glide_polar_comes_down_to_a_real_eagles():
    """The paper's feathers alone glide at L/D ≈ 47; with the wake and the body about 13 (golden eagles: 10-20, Pennycuick 2008)."""
    paper = glide_polar("eagle").best_glide()[1]
    extra = glide_polar(eagle_with()).best_glide()[1]
    assert paper > 40.0
    assert 10.0 <= extra <= 20.0


def _downwash_glide_ratios(bird, angles_deg):
    """L/D of the steady glide at each angle with the feathers meeting the downwash (the simulator's form), U iterated to |F| = W."""
    from workbench.model import bird_model, spread_pose
    from workbench.polar import _pitched, _weight, aero_basis

    model = bird_model(bird)
    q0, spread = spread_pose(model.skeleton)
    weight = _weight(model)
    ratios = []
    for angle in angles_deg:
        q, forward = _pitched(q0, math.radians(angle))
        speed = 10.0
        for _ in range(20):
            v = numpy.zeros(model.skeleton.tree.nv)
            v[0:3] = speed * forward
            air = numpy.array([speed, 0.0, 0.0])
            wind = bird.extra_drag.downwash(air, numpy.array([0.0, 0.0, 1.0]), weight)
            force = aero_basis(model, [(q, v, spread)], wind).forces(bird.lift, bird.drag)[0] + bird.extra_drag.parasite(air)
            speed *= (weight / numpy.linalg.norm(force)) ** 0.4
        assert numpy.linalg.norm(force) == pytest.approx(weight, rel=1e-3)
        ratios.append(force[2] / -force[0])
    return numpy.array(ratios)


def test_the_polars_closed_form_glides_as_well_as_the_downwash():
    """The rigid wing's closed form (the polar's) and the segments meeting the downwash (the simulator's) give the same best glide within 2 %.

    The downwash also lowers every segment's angle of attack (a finite wing's
    smaller lift slope), so the same L/D comes about 2° higher up the polar.
    """
    bird = eagle_with()
    angles = numpy.arange(-2.0, 12.0, 1.0)
    closed = glide_polar(bird, angles_deg=angles).best_glide()[1]
    downwash = numpy.nanmax(_downwash_glide_ratios(bird, angles))
    assert downwash == pytest.approx(closed, rel=0.02)


def test_the_steady_glide_balances_the_weight():
    polar = glide_polar(eagle_with(), angles_deg=(0.0, 5.0, 10.0))
    glide = polar._glide[1]
    numpy.testing.assert_allclose(numpy.linalg.norm(glide, axis=1), polar.weight, rtol=1e-6)
    assert numpy.all(polar.glide_speed > 0.0) and numpy.all(polar.sink_speed > 0.0)
