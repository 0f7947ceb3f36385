"""A bird from a handful of numbers (workbench.birdgen) and its paths (workbench.pathgen); issue 12.

The strong check: the generator given the eagle's own mass, span and area
reproduces the shipped eagle's main numbers within stated tolerances. Every
generated file loads, every number has a source, the built model passes the
consistency checks and the shipped birds' physics tests (PD modes against the
time step, one wing's inertia against van den Berg & Rayner 1995), and bad
inputs are rejected by name. The example birds in ``birds/examples/`` load
and their scenario files are what their kinds say.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy
import pytest
from test_birds import FEATHER_QUANTITIES, QUANTITIES, SKELETON_QUANTITIES

from workbench import birdgen, pathgen
from workbench.birds import OPTIONAL_QUANTITIES, WING_LINKS, load_bird, parse_bird, wing_mass_regression
from workbench.errors import ParameterError
from workbench.model import bird_model, spread_pose
from workbench.path import load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "birds" / "examples").glob("*.toml"))

#: The eagle's inputs (birds/eagle.toml: Table 2's mass, Alerstam et al. 2007's span and area).
EAGLE = dict(mass=3.7, span=2.03, wing_area=0.597)

#: Tolerances of the generated eagle against the shipped one (relative). The
#: masses follow the same regressions (exact up to rounding); the bones are the
#: shipped birds' mean proportions, not the eagle's own (its humerus is 15 %
#: longer than the mean's); the primaries make up for the shorter arm.
TOLERANCE = {"mass": 0.01, "time_step": 0.15, "bone": 0.20, "tail": 0.05, "primary": 0.15, "secondary": 0.10, "wing_inertia": 0.30, "gain": 0.45}


@pytest.fixture(scope="module")
def eagle_text() -> str:
    return birdgen.make_bird("eagle-copy", **EAGLE, species="Golden eagle (Aquila chrysaetos), regenerated")


@pytest.fixture(scope="module")
def generated(eagle_text):
    return parse_bird(eagle_text, "eagle-copy.toml")


def _wing_inertia(bird) -> float:
    """One wing's inertia about the shoulder's dihedral axis (x), straight wing: sum of m (y_com² + z²) + Ixx."""
    sk = bird.skeleton
    y0, total = 0.0, 0.0
    for name in WING_LINKS:
        link = sk.link(name)
        y = y0 + link.com[1]
        total += link.mass * (y * y + link.com[2] ** 2) + link.inertia[0]
        y0 += link.length
    return total


def test_the_eagle_regenerated_has_the_eagles_main_numbers(generated):
    eagle = load_bird("eagle")
    g, e = generated, eagle
    assert g.mass == e.mass
    assert g.time_step == pytest.approx(e.time_step, rel=TOLERANCE["time_step"])
    assert g.skeleton.trunk.mass == pytest.approx(e.skeleton.trunk.mass, rel=TOLERANCE["mass"])
    assert g.skeleton.wing_mass == pytest.approx(e.skeleton.wing_mass, rel=TOLERANCE["mass"])
    assert g.skeleton.tail_mass == pytest.approx(e.skeleton.tail_mass, rel=TOLERANCE["mass"])
    assert g.skeleton.trunk.length == pytest.approx(e.skeleton.trunk.length, rel=TOLERANCE["mass"])
    for link in WING_LINKS:
        assert g.skeleton.link(link).mass == pytest.approx(e.skeleton.link(link).mass, rel=TOLERANCE["mass"]), link
        assert g.skeleton.link(link).length == pytest.approx(e.skeleton.link(link).length, rel=TOLERANCE["bone"]), link
    assert g.skeleton.tail_2.length == pytest.approx(e.skeleton.tail_2.length, rel=TOLERANCE["tail"])
    assert max(g.feathers.primaries.lengths) == pytest.approx(max(e.feathers.primaries.lengths), rel=TOLERANCE["primary"])
    assert max(g.feathers.secondaries.lengths) == pytest.approx(max(e.feathers.secondaries.lengths), rel=TOLERANCE["secondary"])
    assert _wing_inertia(g) == pytest.approx(_wing_inertia(e), rel=TOLERANCE["wing_inertia"])
    for joint in ("shoulder_dihedral", "shoulder_sweep", "shoulder_twist", "elbow_bend", "forearm_twist", "wrist_bend"):
        assert g.skeleton.gains[joint].k1 == pytest.approx(e.skeleton.gains[joint].k1, rel=TOLERANCE["gain"]), joint
    assert g.reference.span == e.reference.span and g.reference.wing_area == e.reference.wing_area
    assert g.reference.wingbeat_frequency == pytest.approx(e.reference.wingbeat_frequency, rel=0.02)  # both Pennycuick 1996
    assert (g.lift_points_deg, g.drag_points_deg, g.weights) == (e.lift_points_deg, e.drag_points_deg, e.weights)  # the nearest paper bird
    assert g.reference.flight_time is None and g.reference.optimization_time_min is None


def test_every_number_of_a_generated_bird_has_a_source(generated, eagle_text):
    expected = (set(QUANTITIES) - set(OPTIONAL_QUANTITIES)) | set(SKELETON_QUANTITIES) | set(FEATHER_QUANTITIES)
    assert set(generated.sources) == expected
    year = re.compile(r"\b(19|20)\d\d\b")
    for field, source in generated.sources.items():
        assert "provisional" not in source, field
        given = field in ("body.mass_kg", "reference.span_m", "reference.wing_area_m2")
        assert given or source.startswith("Estimate:") or year.search(source), (field, source)
    assert generated.sources["body.mass_kg"].startswith("Given to workbench new-bird")
    assert "van den Berg & Rayner 1995" in generated.sources["skeleton.upper_arm.mass_kg"]
    assert "Alerstam et al. 2007" in generated.sources["reference.cruise_speed_m_per_s"]
    assert "Pennycuick 1996" in generated.sources["reference.wingbeat_frequency_hz"]
    assert "Table 2" in generated.sources["lift.points_deg"]
    assert "workbench new-bird" in eagle_text.splitlines()[0]


def test_given_sources_are_stored(tmp_path):
    path = birdgen.write_bird(tmp_path / "jackdaw.toml", "jackdaw", 0.215, 0.67, 0.0652, 12.0, sources={"mass": "afpt example (Klein Heerenbrink 2015)", "cruise_speed": "a guess"})
    bird = load_bird(path)
    assert bird.sources["body.mass_kg"] == "afpt example (Klein Heerenbrink 2015)"
    assert bird.sources["reference.cruise_speed_m_per_s"].startswith("a guess")
    assert bird.reference.cruise_speed == 12.0
    with pytest.raises(ParameterError, match="--force"):
        birdgen.write_bird(path, "jackdaw", 0.215, 0.67, 0.0652)


def test_extra_drag_writes_pennycuicks_table(tmp_path):
    """new-bird --extra-drag: an [extra_drag] table that loads as ExtraDrag.pennycuick of the bird, each value sourced; without it, none."""
    from workbench.extra_drag import ExtraDrag

    path = birdgen.write_bird(tmp_path / "jackdaw.toml", "jackdaw", 0.215, 0.67, 0.0652, 12.0, extra_drag=True)
    bird = load_bird(path)
    expected = ExtraDrag.pennycuick(bird.mass, bird.reference.span)
    assert bird.extra_drag.induced_power_factor == expected.induced_power_factor
    assert bird.extra_drag.body_frontal_area == pytest.approx(expected.body_frontal_area, rel=1e-3)
    assert bird.extra_drag.body_drag_coefficient == expected.body_drag_coefficient
    assert all("Pennycuick 2008" in bird.sources[f"extra_drag.{k}"] for k in ("induced_power_factor", "body_frontal_area_m2", "body_drag_coefficient"))
    assert load_bird(birdgen.write_bird(tmp_path / "plain.toml", "plain", 0.215, 0.67, 0.0652, 12.0)).extra_drag is None


@pytest.mark.parametrize("mass, span, area", [(0.012, 0.2, 0.0085), (0.3, 0.9, 0.1), (2.5, 1.7, 0.4)])
def test_generated_birds_are_consistent_and_scale_sensibly(tmp_path, mass, span, area):
    path = birdgen.write_bird(tmp_path / "b.toml", "b", mass, span, area)
    model = bird_model(path)  # runs workbench.model.check_consistency
    bird, skeleton, feathers = model
    q, spread = spread_pose(skeleton)
    g = feathers.geometry(q, spread, feathers.initial_state())
    assert g.span() == pytest.approx(span, rel=0.01) and g.wing_area == pytest.approx(area, rel=0.01)
    assert skeleton.total_mass == pytest.approx(mass, rel=1e-9)
    assert bird.skeleton.wing_mass == pytest.approx(wing_mass_regression(mass), rel=0.01)
    # The shipped birds' physics tests (tests/test_skeleton.py): PD modes and one wing's inertia.
    for mode in skeleton.pd_modes():
        assert mode.omega_dt <= 0.5 and 0.1 <= mode.zeta <= 1.0, mode
    # van den Berg & Rayner 1995's inertia 0.00194 M^1.953 is for their wing length 0.528 M^0.396: I ~ m L², so
    # a longer wing than the regression's scales it by (L / L_regression)².
    length = span / 2 - bird.skeleton.trunk.shoulder[1]
    expected = 0.00194 * mass**1.953 * (length / (0.528 * mass**0.396)) ** 2
    assert _wing_inertia(bird) == pytest.approx(expected, rel=0.3)
    # About 300 steps per Pennycuick wingbeat.
    assert 280 <= 1.0 / (bird.time_step * birdgen.pennycuick_frequency(mass, span, area)) <= 340
    assert bird.reference.cruise_speed == pytest.approx(birdgen.alerstam_cruise_speed(mass, area), rel=0.01)


def test_published_formulas_give_the_reference_notes_numbers():
    """shared/reference/birds.md: Pennycuick 1996 gives the eagle 2.9 Hz, the crow-sized raven 4.7 Hz, the sparrow 13.4 Hz."""
    assert birdgen.pennycuick_frequency(3.7, 2.0, 0.60) == pytest.approx(2.9, abs=0.05)
    assert birdgen.pennycuick_frequency(0.5, 0.91, 0.138) == pytest.approx(4.7, abs=0.05)
    assert birdgen.pennycuick_frequency(0.025, 0.235, 0.0103) == pytest.approx(13.4, abs=0.05)
    # V_mp: the power curve's minimum (induced + parasite power), found numerically.
    m, b, k, sb = 0.5, 0.91, 1.2, 0.00813 * 0.5**0.666
    power = lambda v: 2 * k * (m * 9.81) ** 2 / (math.pi * 1.225 * b * b * v) + 0.5 * 1.225 * v**3 * sb * 0.1  # noqa: E731
    best = min((v / 100 for v in range(300, 3000)), key=power)
    assert birdgen.minimum_power_speed(m, b) == pytest.approx(best, abs=0.02)


@pytest.mark.parametrize(
    "kwargs, parameter",
    [
        (dict(mass=-1.0), "mass"),
        (dict(mass=37.0), "mass"),
        (dict(mass=float("nan")), "mass"),
        (dict(wing_area=0.02), "wing_area"),  # aspect ratio 206
        (dict(wing_area=5.0), "wing_area"),  # wing loading 7 N/m2 but aspect ratio 0.8
        (dict(span=0.05, wing_area=0.0008), "wing_area"),  # wing loading 45000 N/m2
        (dict(cruise_speed=100.0), "cruise_speed"),
        (dict(name="../eagle"), "name"),
    ],
)
def test_bad_input_is_rejected_by_name(kwargs, parameter):
    args = dict(name="x", **EAGLE) | kwargs
    with pytest.raises(ParameterError) as info:
        birdgen.make_bird(**args)
    assert info.value.parameter == parameter


# --- paths -------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", pathgen.KINDS)
def test_the_eagles_generated_paths_are_the_shipped_ones(tmp_path, kind):
    """The shipped scenarios were made by the same rules: lengths, flight times and speeds agree."""
    shipped = load_scenario(f"eagle-{kind}")
    made = load_scenario(pathgen.write_path("eagle", kind, tmp_path / f"eagle-{kind}.toml"))
    assert made.name == f"eagle-{kind}" and made.bird == "eagle"
    assert made.path.length == pytest.approx(shipped.path.length, rel=0.01)
    assert made.flight_time == pytest.approx(shipped.flight_time, rel=0.01)
    assert made.start_speed == pytest.approx(shipped.start_speed, abs=0.01)
    end, shipped_end = made.path.length, shipped.path.length
    assert float(made.path.speed(end)) == pytest.approx(float(shipped.path.speed(shipped_end)), abs=0.01)
    assert made.path.point(end) == pytest.approx(shipped.path.point(shipped_end), abs=0.05)


@pytest.mark.parametrize("kind", pathgen.KINDS)
def test_paths_of_a_new_bird_do_what_their_kind_says(tmp_path, kind):
    bird_file = birdgen.write_bird(tmp_path / "jackdaw.toml", "jackdaw", 0.215, 0.67, 0.0652)
    bird = load_bird(bird_file)
    scenario = load_scenario(pathgen.write_path(str(bird_file), kind, tmp_path / f"jackdaw-{kind}.toml"))
    assert scenario.bird == str(bird_file)
    path, v = scenario.path, bird.reference.cruise_speed
    start, end = path.point(0.0), path.point(path.length)
    v_end = float(path.speed(path.length))
    if kind in ("cruise", "turn-left", "turn-right", "descent"):
        assert scenario.start_speed == pytest.approx(v) and v_end == pytest.approx(v)
        assert 1.0 <= scenario.flight_time <= 1.5
    if kind == "cruise":
        assert path.length == pytest.approx(v * scenario.flight_time, rel=1e-3) and end[1] == pytest.approx(0) and end[2] == pytest.approx(start[2])
    if kind.startswith("turn"):
        assert (end[1] > 0.5) == (kind == "turn-left") and (end[1] < -0.5) == (kind == "turn-right")
        radius = v * v / (9.81 * math.tan(math.radians(25)))
        assert 1.0 / radius == pytest.approx(float(path.curvature(0.9 * path.length)), rel=0.05)
    if kind == "descent":
        assert end[2] < start[2] - 1.0
    if kind == "takeoff":
        assert start[2] == pytest.approx(0.0) and end[2] > 1.0
        assert 1.8 <= scenario.start_speed <= 2.5 and scenario.start_speed < v_end <= v
    if kind == "perch":  # a drop at the gliding stall speed, a 10-degree dive levelling off, then cruise
        from workbench.feasibility import stall_speed

        assert scenario.start_speed == pytest.approx(min(stall_speed(bird), 0.9 * v), abs=0.005) and v_end == pytest.approx(v)
        assert end[2] < start[2] - 0.2 and end[1] == pytest.approx(0.0)
        tangent = numpy.asarray(path.tangent(0.0), dtype=float).reshape(-1)
        assert math.degrees(math.asin(-tangent[2])) == pytest.approx(10.0, abs=1.0), "starts in a 10-degree dive"
        assert abs(float(numpy.asarray(path.tangent(path.length), dtype=float).reshape(-1)[2])) < 1e-3, "ends level"
        assert 3.0 <= scenario.flight_time <= 7.6
    if kind in ("landing", "full"):
        assert end[2] == pytest.approx(0.0, abs=1e-3) and 2.0 <= v_end <= 2.5
    if kind == "full":
        assert 1.8 <= scenario.start_speed <= 2.5 and path.length > 3 * v
        assert float(path.speed(0.5 * path.length)) == pytest.approx(v)


def test_a_bad_kind_is_rejected():
    with pytest.raises(ParameterError, match="cruise, takeoff"):
        pathgen.make_path("eagle", "loop")


# --- the example birds -----------------------------------------------------------------------


def test_the_example_birds_are_generated_and_load():
    assert {p.stem for p in EXAMPLES} == {"black-headed-gull", "starling"}
    for path in EXAMPLES:
        bird = bird_model(path).bird
        assert "workbench new-bird" in path.read_text(encoding="utf-8").splitlines()[0]
        assert "Pennycuick 2001" in bird.sources["body.mass_kg"]
        for kind in pathgen.KINDS:
            scenario = load_scenario(ROOT / "birds" / "examples" / "paths" / f"{path.stem}-{kind}.toml")
            assert Path(scenario.bird).name == path.name


def test_a_flight_of_a_bird_the_paper_does_not_have_is_shown_without_its_numbers():
    """Table 2's paper-only items are None in such a bird's summary: the lesson's caption and table cope."""
    from workbench.viz import synthesis as viz

    summary = {
        "bird": "starling", "scenario": "starling-cruise", "status": "reached_end", "beats": 17, "flight_time_s": 1.17,
        "settings": {"iterations": 300}, "wall_time_s": 204.0, "final_deviation_m": 0.05, "max_deviation_m": 0.06,
        "final_speed_error_m_per_s": -0.32, "rms_speed_error_m_per_s": 0.23, "cruise_wingbeat_frequency_hz": 13.7, "message": "",
        "reference": {"paper_optimization_time_min": None, "paper_flight_time_s": None, "pennycuick_1996_hz": 9.99},
    }
    assert "the paper has no such bird" in viz._flight_html(summary)
    table = viz.flights_table({"starling-cruise": ({}, summary)})
    assert table.loc["starling-cruise", "paper's optimization (min)"] is None
