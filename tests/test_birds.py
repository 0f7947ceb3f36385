"""Bird files and their loader (§4, Table 2; DESIGN.md "Data as files").

Every bundled file is tested (parameterised over ``available_birds()``, so a
new file is covered automatically), and so are many broken variants of a
valid file: each must raise :class:`BirdFileError` naming the file and the
field, never another exception.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import tempfile
import tomllib
from importlib import resources
from pathlib import Path

import numpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench import wingbeat
from workbench.birds import (
    FEATHER_ROW_SCHEMA,
    FEATHER_ROWS,
    GAIN_FIELDS,
    OPTIONAL_QUANTITIES,
    RESERVED_TABLES,
    SCHEMA,
    SKELETON_JOINTS,
    SKELETON_SCHEMA,
    TEXT_FIELDS,
    Bird,
    FeatherParams,
    FeatherRowParams,
    JointGains,
    LinkParams,
    ObjectiveWeights,
    ReferenceData,
    SkeletonParams,
    TrunkParams,
    available_birds,
    bundled_folder,
    load_bird,
)
from workbench.errors import BirdFileError

BUNDLED = available_birds()
TABLE2_SOURCE = "Wu & Popović 2003, Table 2"

#: Table 2 of Wu & Popović 2003, as restated in shared/paper/NOTES.md §7
#: (checked against the paper's text). Exact values: the files must hold them.
TABLE2 = {
    "eagle": dict(
        time_step=0.001,
        flight_time=6.7,
        optimization_time_min=218,
        mass=3.7,
        k1=(20, 1000),
        k2=(0.02, 2),
        lift=((-90, -0.5), (-10, -1.26), (-5, 0), (15, 1.8), (90, 0.5)),
        drag=((-90, 2), (0, 0.02), (90, 2)),
        weights=(1000, 10, 300, 2, 1, 100),
    ),
    "raven": dict(
        time_step=0.0007,
        flight_time=5.2,
        optimization_time_min=232,
        mass=0.5,
        k1=(2, 100),
        k2=(2e-3, 0.2),
        lift=((-90, -0.5), (-10, -0.8), (-5, 0), (15, 1.6), (90, 0.5)),
        drag=((-90, 2), (0, 0.02), (90, 2)),
        weights=(1000, 10, 300, 2, 1, 100),
    ),
    "sparrow": dict(
        time_step=0.00025,
        flight_time=3.8,
        optimization_time_min=324,
        mass=0.025,
        k1=(0.01, 0.5),
        k2=(1e-5, 1e-3),
        lift=((-90, -1), (-15, -2.4), (-5, 0), (15, 3.0), (90, 1)),
        drag=((-90, 1), (0, 0.01), (90, 1)),
        weights=(10000, 100, 300, 2, 1, 100),  # the sparrow's w_p, w_v differ
    ),
}

#: Every quantity of a bird file, as a dotted field.
QUANTITIES = [f"{table}.{key}" for table, keys in SCHEMA.items() for key in keys]

#: Every quantity of the [skeleton] table (§4): bodies, then the gains of each joint.
SKELETON_QUANTITIES = [f"skeleton.{part}.{key}" for part, keys in SKELETON_SCHEMA.items() for key in keys] + [
    f"skeleton.gains.{joint}.{key}" for joint in SKELETON_JOINTS for key in GAIN_FIELDS
]

#: Quantities Table 2 gives; the others come from the literature or are estimates.
TABLE2_FIELDS = [f for f in QUANTITIES if not f.startswith(("joint_limits_deg.", "reference."))] + [
    "reference.flight_time_s",
    "reference.optimization_time_min",
]


# --- helpers ----------------------------------------------------------------------


def bundled_text(name: str) -> str:
    return (resources.files("workbench.bird_files") / f"{name}.toml").read_text(encoding="utf-8")


def eagle_data() -> dict:
    return tomllib.loads(bundled_text("eagle"))


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)  # repr of inf / nan is TOML's inf / nan
    if isinstance(value, str):
        return json.dumps(value).replace("\x7f", "\\u007f")  # JSON escapes are TOML escapes
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(value)


def dumps(data: dict) -> str:
    """A small TOML writer for bird files: top-level values, then one [table] per dict."""
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, content in data.items():
        if isinstance(content, dict):
            lines.append(f"\n[{json.dumps(table)}]")
            lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in content.items()]
    return "\n".join(lines) + "\n"


def write(tmp_path: Path, data_or_text, name="broken.toml") -> Path:
    path = tmp_path / name
    text = data_or_text if isinstance(data_or_text, str) else dumps(data_or_text)
    path.write_text(text, encoding="utf-8")
    return path


def set_field(data: dict, dotted: str, value) -> dict:
    """``data`` with the value at ``dotted`` (e.g. ``"body.mass_kg.value"``) replaced."""
    data = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = data
    for part in parents:
        node = node[part]
    node[last] = value
    return data


def delete_field(data: dict, dotted: str) -> dict:
    data = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    node = data
    for part in parents:
        node = node[part]
    del node[last]
    return data


def assert_error(path: Path, field: str, match: str | None = None) -> BirdFileError:
    """Loading ``path`` raises a BirdFileError naming the file and ``field``."""
    with pytest.raises(BirdFileError) as info:
        load_bird(path)
    error = info.value
    assert error.path == str(path)
    assert error.field == field, str(error)
    assert str(path) in str(error) and field in str(error)
    if match is not None:
        assert re.search(match, str(error)), str(error)
    return error


# --- the bundled birds ------------------------------------------------------------


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_bird_loads(name):
    bird = load_bird(name)
    assert isinstance(bird, Bird)
    assert bird.name == name
    assert Path(bird.path).name == f"{name}.toml"
    assert bird.species.strip() and bird.description.strip()
    with pytest.raises(dataclasses.FrozenInstanceError):
        bird.mass = 1.0


@pytest.mark.parametrize("name", sorted(TABLE2))
def test_values_equal_table_2(name):
    """Wu & Popović 2003, Table 2, exactly (source: the paper via shared/paper/NOTES.md §7)."""
    expected = TABLE2[name]
    bird = load_bird(name)
    assert bird.time_step == expected["time_step"]
    assert bird.mass == expected["mass"]
    assert bird.k1_range == expected["k1"]
    assert bird.k2_range == expected["k2"]
    assert bird.lift_points_deg == expected["lift"]
    assert bird.drag_points_deg == expected["drag"]
    assert bird.weights == ObjectiveWeights(*expected["weights"])
    assert bird.reference.flight_time == expected["flight_time"]
    assert bird.reference.optimization_time_min == expected["optimization_time_min"]
    # The curves are built from the same points.
    assert bird.lift.points == expected["lift"]
    assert bird.drag.points == expected["drag"]


def test_table_2_covers_every_bundled_paper_bird():
    assert {"eagle", "raven", "sparrow"} <= set(BUNDLED)


#: The quantities of the [feathers] table (§4).
FEATHER_QUANTITIES = ["feathers.segments_per_feather"] + [
    f"feathers.{row}.{key}" for row, keys in FEATHER_ROW_SCHEMA.items() for key in keys
]


@pytest.mark.parametrize("name", BUNDLED)
def test_every_field_has_a_source(name):
    bird = load_bird(name)
    assert set(bird.sources) == set(QUANTITIES) | set(SKELETON_QUANTITIES) | set(FEATHER_QUANTITIES)
    year = re.compile(r"\b(19|20)\d\d\b")
    for field, source in bird.sources.items():
        assert source.strip(), field
        # A value names its reference (with a year) or says it is an estimate.
        assert source.startswith("Estimate:") or year.search(source), (field, source)
    if name in TABLE2:
        for field in TABLE2_FIELDS:
            assert TABLE2_SOURCE in bird.sources[field], field


@pytest.mark.parametrize("name", BUNDLED)
def test_every_quantity_in_the_file_is_value_and_source(name):
    """The regular structure a student copies: each quantity is {value, source}."""
    data = tomllib.loads(bundled_text(name))
    for table, keys in SCHEMA.items():
        assert set(data[table]) == set(keys)
        for key in keys:
            assert set(data[table][key]) == {"value", "source"}, f"{table}.{key}"
    assert set(data["skeleton"]) == {*SKELETON_SCHEMA, "gains"}
    for field in SKELETON_QUANTITIES:
        node = data
        for part in field.split("."):
            node = node[part]
        assert set(node) == {"value", "source"}, field


@pytest.mark.parametrize("name", BUNDLED)
def test_consistency(name):
    bird = load_bird(name)
    assert 0 < bird.time_step <= 0.01
    assert bird.mass > 0
    for lo, hi in (bird.k1_range, bird.k2_range):
        assert 0 < lo <= hi
    assert all(w >= 0 for w in dataclasses.astuple(bird.weights))
    assert all(v > 0 for v in dataclasses.astuple(bird.reference))
    assert isinstance(bird.reference, ReferenceData)
    # Joint limits: ordered, within ±π, the folded arm twist inside the full range.
    for field, (lo, hi) in ((f, getattr(bird.limits, f)) for f in wingbeat.LIMIT_FIELDS):
        assert -math.pi <= lo < hi <= math.pi, field
    (flo, fhi), (lo, hi) = bird.limits.shoulder_twist_folded, bird.limits.shoulder_twist
    assert lo <= flo < fhi <= hi
    # DEFAULT_LIMITS' sign conventions: bends from the straight wing are negative
    # (folded), dihedral spans depressed to elevated, the tail fans from >= 0.
    degrees = bird.limits.degrees()
    assert degrees["elbow_bend"][1] <= 0 and degrees["wrist_bend"][1] <= 0
    assert degrees["shoulder_dihedral"][0] < 0 < degrees["shoulder_dihedral"][1]
    assert degrees["tail_spread"][0] >= 0
    # The curves pass through their characteristic points (angles in radians).
    for curve, points in ((bird.lift, bird.lift_points_deg), (bird.drag, bird.drag_points_deg)):
        for angle, value in points:
            assert curve(math.radians(angle)) == pytest.approx(value, abs=1e-12)
    # Minimum drag at zero angle of attack, maximum lift at x3 (Figure 8).
    assert min(v for _, v in bird.drag_points_deg) == bird.drag_points_deg[1][1]
    assert max(v for _, v in bird.lift_points_deg) == bird.lift_points_deg[3][1]


@pytest.mark.parametrize("name", BUNDLED)
def test_default_wingbeat_is_valid(name):
    bird = load_bird(name)
    params = bird.default_wingbeat()
    assert isinstance(params, wingbeat.WingbeatParams)
    assert params.duration == pytest.approx(1.0 / bird.reference.wingbeat_frequency, rel=1e-15)
    lo, hi = wingbeat.DURATION_RANGE
    assert lo <= params.duration <= hi
    assert params.alpha == wingbeat.WingbeatParams().alpha  # other fields keep their defaults
    t = numpy.linspace(0.0, params.duration, 50)
    q, qdot = wingbeat.targets(params, t, bird.limits)
    assert numpy.all(numpy.isfinite(q)) and numpy.all(numpy.isfinite(qdot))


def test_raven_file_says_it_is_crow_sized():
    bird = load_bird("raven")
    assert bird.mass == 0.5
    assert "crow" in bird.species.lower() and "crow" in bird.description.lower()
    assert "crow" in bundled_text("raven").lower().split("name =")[0]  # said in the header too


def test_available_birds_of_the_installed_package():
    names = available_birds()
    assert isinstance(names, tuple) and list(names) == sorted(names)
    assert {"eagle", "raven", "sparrow"} <= set(names)
    package = resources.files("workbench.bird_files")
    for name in names:
        assert (package / f"{name}.toml").is_file()


def test_unknown_bird_name_lists_the_available_birds():
    with pytest.raises(BirdFileError) as info:
        load_bird("eagel")
    message = str(info.value)
    assert all(name in message for name in BUNDLED)
    assert "did you mean 'eagle'" in message


# --- user files -----------------------------------------------------------------------


def test_user_written_bird_file_loads_by_path(tmp_path):
    text = bundled_text("eagle").replace(
        'mass_kg = { value = 3.7, source = "Wu & Popović 2003, Table 2',
        'mass_kg = { value = 4.07, source = "Alerstam et al. 2007, Table S1',
    )
    path = write(tmp_path, text.replace('name = "eagle"', 'name = "heavy_eagle"'), "heavy_eagle.toml")
    for argument in (path, str(path)):
        bird = load_bird(argument)
        assert bird.name == "heavy_eagle" and bird.mass == 4.07
        assert bird.path == str(path)
        assert bird.sources["body.mass_kg"].startswith("Alerstam")
        assert bird.time_step == load_bird("eagle").time_step


def test_the_test_writer_round_trips(tmp_path):
    """``dumps`` (used by every broken-file test) writes a file that loads the same."""
    original = load_bird("eagle")
    copy_ = load_bird(write(tmp_path, eagle_data(), "eagle.toml"))
    assert dataclasses.replace(copy_, path=original.path, lift=original.lift, drag=original.drag) == original


def test_reserved_tables_are_ignored(tmp_path):
    # [skeleton] and [feathers] were reserved until their issues (§4) defined them.
    assert RESERVED_TABLES == ()


def test_feathers_table_must_be_a_table(tmp_path):
    assert_error(write(tmp_path, {**eagle_data(), "feathers": 3}), "feathers", "table")


# --- the feathers table (§4) ------------------------------------------------------------


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_feathers_load(name):
    bird = load_bird(name)
    f = bird.feathers
    assert isinstance(f, FeatherParams) and f.segments >= 1
    for row in FEATHER_ROWS:
        r = f.row(row)
        assert isinstance(r, FeatherRowParams) and r.name == row
        n = r.count // 2 if row == "rectrices" else r.count
        assert len(r.lengths) == len(r.widths) == n
        for key in FEATHER_ROW_SCHEMA[row]:
            assert bird.sources[f"feathers.{row}.{key}"].strip()
    assert f.primaries.twist_stiffness > 0 and f.secondaries.twist_stiffness is None
    # the longest primary reaches about the AVONET wing beyond the hand
    assert max(f.primaries.lengths) < 0.9 * bird.reference.span / 2


def test_a_file_without_feathers_is_rejected(tmp_path):
    data = eagle_data()
    del data["feathers"]
    assert_error(write(tmp_path, data), "feathers", "missing")


FEATHER_CASES = [
    ("feathers.segments_per_feather.value", 0, "feathers.segments_per_feather", "integer"),
    ("feathers.segments_per_feather.value", 2.5, "feathers.segments_per_feather", "integer"),
    ("feathers.primaries.count.value", 1, "feathers.primaries.count", "integer"),
    ("feathers.primaries.count.value", True, "feathers.primaries.count", "integer"),
    ("feathers.rectrices.count.value", 11, "feathers.rectrices.count", "even"),
    ("feathers.primaries.lengths_m.value", [0.4] * 9, "feathers.primaries.lengths_m", "10 numbers"),
    ("feathers.secondaries.widths_m.value", [0.08] * 16 + [-0.01], "feathers.secondaries.widths_m", "entry 16"),
    ("feathers.rectrices.lengths_m.value", [0.3] * 12, "feathers.rectrices.lengths_m", "6 numbers"),
    ("feathers.primaries.root_fraction.value", [0.1], "feathers.primaries.root_fraction", "pair"),
    ("feathers.secondaries.fan_spread_deg.value", [0, 200], "feathers.secondaries.fan_spread_deg", "fan angle"),
    ("feathers.primaries.incidence_spread_deg.value", [0, 60], "feathers.primaries.incidence_spread_deg", "incidence"),
    ("feathers.primaries.outer_vane_fraction.value", 0.7, "feathers.primaries.outer_vane_fraction", "outer side"),
    ("feathers.primaries.bend_stiffness_N_m_per_rad.value", 0, "feathers.primaries.bend_stiffness_N_m_per_rad", "> 0"),
    ("feathers.secondaries.bend_stiffening_deg.value", "15", "feathers.secondaries.bend_stiffening_deg", "number"),
    ("feathers.rectrices.bend_time_constant_s.value", 0.0015, "feathers.rectrices.bend_time_constant_s", "time steps"),
    ("feathers.primaries.twist_time_constant_s.value", -1, "feathers.primaries.twist_time_constant_s", "time constant"),
    ("feathers.rectrices.root_halfwidth_m.value", -0.01, "feathers.rectrices.root_halfwidth_m", r"in \[0"),
    ("feathers.primaries.count.source", "", "feathers.primaries.count.source", "source"),
]


@pytest.mark.parametrize("field, value, error_field, match", FEATHER_CASES)
def test_broken_feather_fields_are_rejected(tmp_path, field, value, error_field, match):
    assert_error(write(tmp_path, set_field(eagle_data(), field, value)), error_field, match)


@pytest.mark.parametrize(
    "field",
    ["feathers.segments_per_feather", "feathers.primaries", "feathers.primaries.twist_stiffness_N_m_per_rad", "feathers.rectrices.root_halfwidth_m"],
)
def test_missing_feather_fields_are_rejected(tmp_path, field):
    assert_error(write(tmp_path, delete_field(eagle_data(), field)), field)


def test_unknown_feather_keys_are_rejected(tmp_path):
    data = eagle_data()
    data["feathers"]["secondaries"]["twist_stiffness_N_m_per_rad"] = {"value": 1.0, "source": "x"}
    assert_error(write(tmp_path, data), "feathers.secondaries.twist_stiffness_N_m_per_rad", "known key")
    data = eagle_data()
    data["feathers"]["tertials"] = {}
    assert_error(write(tmp_path, data), "feathers.tertials", "known key")


# --- the skeleton table (§4) ------------------------------------------------------------


@pytest.mark.parametrize("name", BUNDLED)
def test_skeleton_is_loaded_into_frozen_dataclasses(name):
    bird = load_bird(name)
    sk = bird.skeleton
    assert isinstance(sk, SkeletonParams) and isinstance(sk.trunk, TrunkParams)
    for link in ("upper_arm", "forearm_1", "forearm_2", "hand", "tail_1", "tail_2"):
        params = sk.link(link)
        assert isinstance(params, LinkParams) and params is getattr(sk, link)
        assert params.length > 0 and params.mass > 0 and min(params.inertia) > 0
        assert len(params.com) == 3
    assert set(sk.gains) == set(SKELETON_JOINTS) == set(wingbeat.JOINT_DRIVES)
    assert all(isinstance(g, JointGains) for g in sk.gains.values())
    # The trunk takes the rest: the skeleton weighs exactly the bird's mass.
    assert sk.total_mass == pytest.approx(bird.mass, rel=1e-12)
    assert sk.trunk.mass == pytest.approx(bird.mass - 2 * sk.wing_mass - sk.tail_mass, rel=1e-12)
    assert sk.trunk.shoulder[1] > 0 and sk.trunk.tail_root[1] == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sk.hand.mass = 1.0
    with pytest.raises(TypeError):
        sk.gains["elbow_bend"] = JointGains(1, 1)  # read-only mapping


@pytest.mark.parametrize("name", BUNDLED)
def test_skeleton_gains_lie_in_the_table_2_ranges(name):
    bird = load_bird(name)
    for joint, gains in bird.skeleton.gains.items():
        assert bird.k1_range[0] <= gains.k1 <= bird.k1_range[1], joint
        assert bird.k2_range[0] <= gains.k2 <= bird.k2_range[1], joint


def test_a_skeleton_is_required(tmp_path):
    data = eagle_data()
    del data["skeleton"]
    assert_error(write(tmp_path, data), "skeleton", "the table is missing")


SKELETON_BROKEN = [
    # (dotted field to set, value, field the error names, message fragment)
    ("skeleton.hand.mass_kg.value", 0, "skeleton.hand.mass_kg", "> 0"),
    ("skeleton.hand.mass_kg.value", -0.05, "skeleton.hand.mass_kg", "> 0"),
    ("skeleton.upper_arm.length_m.value", 0.0, "skeleton.upper_arm.length_m", r"\(0, 10\]"),
    ("skeleton.upper_arm.length_m.value", 190, "skeleton.upper_arm.length_m", r"\(0, 10\]"),  # mm for m
    ("skeleton.forearm_1.com_m.value", [0.0, 0.05], "skeleton.forearm_1.com_m", "3 numbers"),
    ("skeleton.forearm_1.com_m.value", [0.0, math.nan, 0.0], "skeleton.forearm_1.com_m", "finite"),
    ("skeleton.forearm_2.inertia_kg_m2.value", [1e-4, 1e-4, 0.0], "skeleton.forearm_2.inertia_kg_m2", "Izz"),
    ("skeleton.forearm_2.inertia_kg_m2.value", [1e-4, -1e-4, 1e-4], "skeleton.forearm_2.inertia_kg_m2", "Iyy"),
    ("skeleton.forearm_2.inertia_kg_m2.value", [1e-4, 1e-4, 3e-4], "skeleton.forearm_2.inertia_kg_m2", "triangle"),
    ("skeleton.trunk.inertia_kg_m2.value", [0.1, 0.01, 0.01], "skeleton.trunk.inertia_kg_m2", "triangle"),
    ("skeleton.trunk.inertia_kg_m2.value", 0.01, "skeleton.trunk.inertia_kg_m2", r"\[Ixx, Iyy, Izz\]"),
    ("skeleton.trunk.shoulder_m.value", [0.045, -0.0365, 0.0375], "skeleton.trunk.shoulder_m", "LEFT shoulder"),
    ("skeleton.trunk.shoulder_m.value", [0.045, 0.0, 0.0375], "skeleton.trunk.shoulder_m", "y > 0"),
    ("skeleton.trunk.tail_root_m.value", [-0.15, 0.01, 0.0], "skeleton.trunk.tail_root_m", "plane of symmetry"),
    ("skeleton.gains.shoulder_dihedral.k1_N_m_per_rad.value", 1001, "skeleton.gains.shoulder_dihedral.k1_N_m_per_rad", r"\[20, 1000\]"),
    ("skeleton.gains.tail_twist.k1_N_m_per_rad.value", 19.9, "skeleton.gains.tail_twist.k1_N_m_per_rad", "control.k1_N_m_per_rad"),
    ("skeleton.gains.elbow_bend.k2_N_m_s_per_rad.value", 0.01, "skeleton.gains.elbow_bend.k2_N_m_s_per_rad", r"\[0.02, 2\]"),
    ("skeleton.gains.elbow_bend.k2_N_m_s_per_rad.value", "0.5", "skeleton.gains.elbow_bend.k2_N_m_s_per_rad", None),
    ("skeleton.upper_arm.mass_kg.value", 1.7, "skeleton", "positive mass"),  # 2 wings > 3.7 kg
    ("skeleton.hand", 3, "skeleton.hand", "table"),
    ("skeleton.gains", [], "skeleton.gains", "table"),
    (
        "skeleton.gains.tail_spread",
        {"k1_N_m_per_rad": {"value": 20, "source": "x"}},
        "skeleton.gains.tail_spread.k2_N_m_s_per_rad",
        "missing",
    ),
    ("skeleton.humerus", {"length_m": {"value": 0.19, "source": "x"}}, "skeleton.humerus", "upper_arm"),
    ("skeleton.hand.mass_g", {"value": 59, "source": "x"}, "skeleton.hand.mass_g", "mass_kg"),
    ("skeleton.gains.wrist", {}, "skeleton.gains.wrist", "wrist_bend"),
    ("skeleton.gains.wrist_bend.k3", {"value": 1, "source": "x"}, "skeleton.gains.wrist_bend.k3", "k1_N_m_per_rad"),
    ("skeleton.trunk.mass_kg", {"value": 3.0, "source": "x"}, "skeleton.trunk.mass_kg", "length_m"),  # the trunk's mass is derived
]


@pytest.mark.parametrize(("field", "value", "error_field", "match"), SKELETON_BROKEN)
def test_broken_skeleton(tmp_path, field, value, error_field, match):
    assert_error(write(tmp_path, set_field(eagle_data(), field, value)), error_field, match)


def test_a_flat_plate_is_a_valid_inertia(tmp_path):
    """The triangle inequality holds with equality for a flat plate: accepted."""
    data = set_field(eagle_data(), "skeleton.hand.inertia_kg_m2.value", [3e-4, 1e-4, 4e-4])
    assert load_bird(write(tmp_path, data)).skeleton.hand.inertia == (3e-4, 1e-4, 4e-4)


# --- broken files -------------------------------------------------------------------

# Table 2's paper-only items may be left out (OPTIONAL_QUANTITIES); their value and source may not.
MISSING = [*TEXT_FIELDS, *SCHEMA, *(q for q in QUANTITIES if q not in OPTIONAL_QUANTITIES), *(f"{q}.value" for q in QUANTITIES), *(f"{q}.source" for q in QUANTITIES)]
MISSING += [
    "skeleton",
    *(f"skeleton.{part}" for part in (*SKELETON_SCHEMA, "gains")),
    *(f"skeleton.gains.{joint}" for joint in SKELETON_JOINTS),
    *SKELETON_QUANTITIES,
    *(f"{q}.value" for q in SKELETON_QUANTITIES),
    *(f"{q}.source" for q in SKELETON_QUANTITIES),
]


@pytest.mark.parametrize("field", MISSING)
def test_missing_field(tmp_path, field):
    assert_error(write(tmp_path, delete_field(eagle_data(), field)), field)


WRONG_TYPES = [
    ("name", 3),
    ("species", ""),
    ("description", ["a", "list"]),
    ("simulation", 0.001),
    ("simulation.time_step_s", 0.001),  # a bare number: no source
    ("simulation.time_step_s.value", "0.001"),
    ("body.mass_kg.value", True),  # bool is not a number
    ("body.mass_kg.value", [3.7]),
    ("body.mass_kg.value", {"kg": 3.7}),
    ("control.k1_N_m_per_rad.value", 20),
    ("control.k1_N_m_per_rad.value", [20, "1000"]),
    ("control.k2_N_m_s_per_rad.value", [0.02, 2, 3]),
    ("lift.points_deg.value", "x0..x4"),
    ("lift.points_deg.value", [[-90, -0.5], [-10, -1.26], [-5], [15, 1.8], [90, 0.5]]),
    ("lift.points_deg.value", [[-90, -0.5], [-10, -1.26], [-5, False], [15, 1.8], [90, 0.5]]),
    ("drag.points_deg.value", [-90, 0, 90]),
    ("weights.w_p.value", "1000"),
    ("weights.w_f.value", False),
    ("joint_limits_deg.elbow_bend.value", -140),
    ("joint_limits_deg.elbow_bend.value", ["-140", "-20"]),
    ("reference.span_m.value", "2.03 m"),
    ("body.mass_kg.source", 42),
    ("body.mass_kg.source", "   "),
]


@pytest.mark.parametrize(("field", "value"), WRONG_TYPES)
def test_wrong_type(tmp_path, field, value):
    expected = field.removesuffix(".value")
    assert_error(write(tmp_path, set_field(eagle_data(), field, value)), expected)


OUT_OF_RANGE = [
    ("simulation.time_step_s", 0, r"\(0, 0\.01\]"),
    ("simulation.time_step_s", -0.001, None),
    ("simulation.time_step_s", 0.02, None),
    ("simulation.time_step_s", math.nan, "finite"),
    ("body.mass_kg", 0, None),
    ("body.mass_kg", -3.7, None),
    ("body.mass_kg", math.inf, "finite"),
    ("body.mass_kg", 10**400, "finite"),  # too large for a float
    ("control.k1_N_m_per_rad", [0, 1000], None),
    ("control.k1_N_m_per_rad", [-20, 1000], None),
    ("control.k1_N_m_per_rad", [1000, 20], "lo <= hi"),
    ("control.k2_N_m_s_per_rad", [0.02, math.inf], "finite"),
    ("weights.w_p", -1, None),
    ("weights.w_u", math.nan, "finite"),
    ("lift.points_deg", [[-90, -0.5], [-10, -1.26], [-5, 0], [15, 1000], [90, 0.5]], "cl of x3"),
    ("lift.points_deg", [[-90, -0.5], [-10, math.nan], [-5, 0], [15, 1.8], [90, 0.5]], "finite"),
    ("lift.points_deg", [[-100, -0.5], [-10, -1.26], [-5, 0], [15, 1.8], [90, 0.5]], "angle of x0"),
    ("lift.points_deg", [[-80, -0.5], [-10, -1.26], [-5, 0], [15, 1.8], [90, 0.5]], "-90"),
    ("drag.points_deg", [[-90, 2], [0, -0.02], [90, 2]], "cd of y1"),
    ("drag.points_deg", [[-90, 2], [0, 0.02], [95, 2]], "angle of y2"),
    ("drag.points_deg", [[-90, 2], [0, 0.02], [80, 2]], "90"),
    ("joint_limits_deg.shoulder_dihedral", [70, -50], "lo < hi"),
    ("joint_limits_deg.shoulder_dihedral", [10, 10], "lo < hi"),
    ("joint_limits_deg.shoulder_sweep", [-190, 40], r"\[-180, 180\]"),
    ("joint_limits_deg.tail_spread", [5, 200], r"\[-180, 180\]"),
    ("joint_limits_deg.wrist_bend", [-160, math.nan], "finite"),
    ("joint_limits_deg.shoulder_twist_folded", [-60, 0], "inside shoulder_twist"),
    ("joint_limits_deg.shoulder_twist_folded", [-50, 60], "inside shoulder_twist"),
    ("reference.wingbeat_frequency_hz", 0, None),
    ("reference.wingbeat_frequency_hz", 100, None),  # its period is shorter than WingbeatParams allows
    ("reference.span_m", 0, None),
    ("reference.cruise_speed_m_per_s", -11.9, None),
    ("reference.flight_time_s", math.inf, "finite"),
]


@pytest.mark.parametrize(("field", "value", "match"), OUT_OF_RANGE)
def test_out_of_range(tmp_path, field, value, match):
    data = set_field(eagle_data(), f"{field}.value", value)
    assert_error(write(tmp_path, data), field, match)


BAD_POINTS = [
    ("lift.points_deg", [[-90, -0.5], [-5, 0], [-10, -1.26], [15, 1.8], [90, 0.5]], "x1 < x2"),  # unordered
    ("lift.points_deg", [[-90, -0.5], [-10, -1.26], [-10, 0], [15, 1.8], [90, 0.5]], "x1 < x2"),  # duplicate angle
    ("drag.points_deg", [[90, 2], [0, 0.02], [-90, 2]], "y0 < y1"),  # reversed
    ("lift.points_deg", [[-90, -0.5], [-10, -1.26], [15, 1.8], [90, 0.5]], "5 points"),  # wrong counts
    ("lift.points_deg", [[-90, -0.5], [-10, -1.26], [-5, 0], [10, 1], [15, 1.8], [90, 0.5]], "5 points"),
    ("drag.points_deg", [[-90, 2], [90, 2]], "3 points"),
    ("drag.points_deg", [[-90, 2], [-45, 1], [0, 0.02], [90, 2]], "3 points"),
    ("drag.points_deg", [], "3 points"),
]


@pytest.mark.parametrize(("field", "points", "match"), BAD_POINTS)
def test_bad_characteristic_points(tmp_path, field, points, match):
    assert_error(write(tmp_path, set_field(eagle_data(), f"{field}.value", points)), field, match)


UNKNOWN_KEYS = [
    ("colour", "red", None),
    ("wieghts", {"w_p": {"value": 1, "source": "x"}}, "did you mean 'weights'"),
    ("weights.w_q", {"value": 1, "source": TABLE2_SOURCE}, "one of w_p, w_v"),
    ("body.mass_g", {"value": 3700, "source": TABLE2_SOURCE}, "mass_kg"),
    ("body.mass_kg.sorce", "a typo", "did you mean 'source'"),
    ("reference.wingbeat_frequency_hz.note", "an extra key", None),
]


@pytest.mark.parametrize(("field", "value", "match"), UNKNOWN_KEYS)
def test_unknown_key(tmp_path, field, value, match):
    assert_error(write(tmp_path, set_field(eagle_data(), field, value)), field, match)


def test_invalid_toml_names_the_line(tmp_path):
    text = bundled_text("eagle").replace("w_v = { value = 10,", "w_v = { value = 10 ,,")
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("w_v"))
    error = assert_error(write(tmp_path, text), "", "valid TOML")
    assert f"line {line}" in str(error)


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(bundled_text("eagle").encode("utf-8").replace("ć".encode("utf-8"), b"\xe6"))
    assert_error(path, "", "UTF-8")


def test_duplicate_key_is_invalid_toml(tmp_path):
    text = bundled_text("eagle").replace("[body]\n", '[body]\nmass_kg = { value = 1, source = "x" }\n')
    assert_error(write(tmp_path, text), "", "valid TOML")


@pytest.mark.parametrize("kind", ["missing", "directory"])
def test_unreadable_file(tmp_path, kind):
    path = tmp_path / "nothing.toml"
    if kind == "directory":
        path.mkdir()
    assert_error(path, "", "readable")


# --- fuzzing: any mutation loads or raises BirdFileError ---------------------------------

toml_scalars = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.booleans()
    | st.text(max_size=8)
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.sampled_from(["value", "source", "x"]), inner, max_size=3),
    max_leaves=12,
)


def _slots(node, prefix=()):
    """Every place in the parsed file a value sits: dict keys and list items."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        yield (*prefix, key)
        yield from _slots(child, (*prefix, key))


EAGLE = eagle_data()
SLOTS = list(_slots(EAGLE))
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _load_or_bird_file_error(data_or_text):
    with tempfile.TemporaryDirectory() as folder:
        path = write(Path(folder), data_or_text)
        try:
            return load_bird(path)
        except BirdFileError as error:
            assert error.path == str(path)
            return error


@FUZZ
@given(slot=st.sampled_from(SLOTS), value=toml_values)
def test_mutated_value_loads_or_raises_bird_file_error(slot, value):
    data = copy.deepcopy(EAGLE)
    node = data
    for key in slot[:-1]:
        node = node[key]
    node[slot[-1]] = value
    _load_or_bird_file_error(data)


@FUZZ
@given(slot=st.sampled_from([s for s in SLOTS if isinstance(s[-1], str) and ".".join(s) not in OPTIONAL_QUANTITIES]))
def test_deleted_key_names_its_field(slot):
    data = copy.deepcopy(EAGLE)
    node = data
    for key in slot[:-1]:
        node = node[key]
    del node[slot[-1]]
    result = _load_or_bird_file_error(data)
    assert isinstance(result, BirdFileError)
    assert result.field == ".".join(slot)


@FUZZ
@given(st.data())
def test_mutated_text_loads_or_raises_bird_file_error(data):
    text = bundled_text("eagle")
    start = data.draw(st.integers(0, len(text)))
    end = data.draw(st.integers(start, min(len(text), start + 20)))
    insert = data.draw(st.text(alphabet=st.sampled_from(list('[]{}=",.-+0123456789aeinfx_ \n')), max_size=10))
    _load_or_bird_file_error(text[:start] + insert + text[end:])


# --- optional paper-only items; physical consistency (issue 12) -----------------------------


@pytest.mark.parametrize("field", OPTIONAL_QUANTITIES)
def test_table_2_paper_only_items_are_optional(tmp_path, field):
    """A bird the paper does not have leaves out its flight and optimization times: they read as None."""
    bird = load_bird(write(tmp_path, delete_field(eagle_data(), field)))
    attribute = {"reference.flight_time_s": "flight_time", "reference.optimization_time_min": "optimization_time_min"}[field]
    assert getattr(bird.reference, attribute) is None
    assert field not in bird.sources
    # Present, they are still checked.
    assert_error(write(tmp_path, set_field(eagle_data(), f"{field}.value", -1)), field, "> 0")


@pytest.mark.parametrize("field", ["body.mass_kg.value", "skeleton.upper_arm.mass_kg.value", "skeleton.hand.mass_kg.value"])
def test_a_tenfold_mass_typo_fails_naming_the_field(tmp_path, field):
    data = eagle_data()
    *path, _ = field.split(".")
    node = data
    for part in path:
        node = node[part]
    named = field.removesuffix(".value")
    error = assert_error(write(tmp_path, set_field(data, field, 10 * node["value"])), named, "van den Berg & Rayner 1995")
    assert "typo" in str(error)


def test_a_tenth_of_the_body_mass_fails_too(tmp_path):
    """0.37 kg for the eagle's 3.7 kg: its wings would outweigh it."""
    assert_error(write(tmp_path, set_field(eagle_data(), "body.mass_kg.value", 0.37)), "skeleton", "positive mass")
    assert_error(write(tmp_path, set_field(eagle_data(), "body.mass_kg.value", 1.2)), "body.mass_kg", "0.0706 M")


def test_a_heavy_tail_fails_naming_the_tail_link(tmp_path):
    assert_error(write(tmp_path, set_field(eagle_data(), "skeleton.tail_2.mass_kg.value", 0.444)), "skeleton.tail_2.mass_kg", "tail")


def test_the_bundled_wings_sit_inside_the_mass_band():
    from workbench.birds import WING_MASS_BAND, wing_mass_regression

    for name in BUNDLED:
        bird = load_bird(name)
        ratio = bird.skeleton.wing_mass / wing_mass_regression(bird.mass)
        assert WING_MASS_BAND[0] <= ratio <= WING_MASS_BAND[1], (name, ratio)


def _model_error(path, field: str, match: str):
    """Building the model of ``path`` (workbench.model.bird_model) raises a BirdFileError naming the file and ``field``."""
    from workbench.model import bird_model

    with pytest.raises(BirdFileError) as info:
        bird_model(path)
    error = info.value
    assert error.path == str(path) and error.field == field, str(error)
    assert str(path) in str(error) and field in str(error)
    assert re.search(match, str(error)), str(error)
    return error


@pytest.fixture(scope="module")
def jackdaw_data() -> dict:
    """A 0.67 m bird made by the generator (0.215 kg, 0.0652 m²: the afpt package's example jackdaw)."""
    from workbench.birdgen import make_bird

    return tomllib.loads(make_bird("jackdaw", 0.215, 0.67, 0.0652))


def test_feathers_that_make_a_far_longer_span_fail_naming_the_span(tmp_path, jackdaw_data):
    """Primaries ten times too long: the modelled wing spans 3.9 m for a bird of 0.67 m."""
    lengths = jackdaw_data["feathers"]["primaries"]["lengths_m"]["value"]
    path = write(tmp_path, set_field(jackdaw_data, "feathers.primaries.lengths_m.value", [10 * x for x in lengths]))
    assert load_bird(path).reference.span == 0.67  # the file alone is well-formed: the built model is not
    error = _model_error(path, "reference.span_m", "within 10% of the span")
    assert re.search(r"make, 3\.[89]", str(error)) and "found 0.67" in str(error)


def test_a_wing_area_the_feathers_do_not_make_fails_naming_the_area(tmp_path, jackdaw_data):
    path = write(tmp_path, set_field(jackdaw_data, "reference.wing_area_m2.value", 0.04))
    _model_error(path, "reference.wing_area_m2", "within 10% of the wing area")


def test_a_gain_past_the_stability_bound_fails_naming_the_gain(tmp_path):
    """The eagle's tail twist at k1 = 500 (inside Table 2's range): omega dt = 2.0 > 2 (sqrt(1 + zeta^2) - zeta) = 1.81."""
    path = write(tmp_path, set_field(eagle_data(), "skeleton.gains.tail_twist.k1_N_m_per_rad.value", 500))
    load_bird(path)
    error = _model_error(path, "skeleton.gains.tail_twist.k1_N_m_per_rad", "stability bound 2 \\(sqrt\\(1 \\+ zeta\\^2\\) - zeta\\) = 1.8")
    assert "omega dt = sqrt(k1 / I) dt = 2" in str(error)


def test_the_stability_bound_is_semi_implicit_eulers():
    """The bound holds exactly: just below it the explicit PD step's spectral radius is < 1, just above it > 1."""
    from workbench.model import stability_bound

    for zeta in (0.0, 0.1, 0.5, 1.0):
        for factor, stable in ((0.999, True), (1.001, False)):
            w = factor * stability_bound(zeta)  # omega dt
            a, b = w * w, 2 * zeta * w  # v+ = v - a q - b v (v in dt units), q+ = q + v+
            step = numpy.array([[1 - a, 1 - b], [-a, 1 - b]])
            radius = max(abs(numpy.linalg.eigvals(step)))
            # Undamped, the symplectic step keeps |eigenvalue| = 1 below the bound (bounded, not decaying).
            assert (radius <= 1 + 1e-9 if stable else radius > 1 + 1e-6), (zeta, factor, radius)
    assert stability_bound(0.5) == pytest.approx(1.236, abs=1e-3) and stability_bound(0.0) == 2.0


def test_the_bundled_birds_pass_the_model_checks():
    from workbench.model import bird_model

    for name in BUNDLED:
        bird_model(name)


# --- the gains against the derivation their sources state (issue 16) --------------------------

_NUMBER = r"([0-9.]+(?:e-?[0-9]+)?)"


def _stated(pattern, source, what):
    found = re.search(pattern, source)
    assert found, f"{what}: the source no longer states {pattern!r}: {source!r}"
    return [float(g) for g in found.groups()]


@pytest.mark.parametrize("name", BUNDLED)
def test_every_gain_follows_the_rule_its_source_states(name):
    """Each joint's k1, k2 in the built skeleton against the derivation written in the file.

    The rules the bundled files state: ``k1 = omega^2 I`` with
    ``omega = 0.4/dt`` (clipped to Table 2's maximum where it says so), or
    Table 2's minimum with a stated natural frequency ``sqrt(k1/I)``;
    ``k2 = 2 zeta sqrt(k1 I)`` with a stated ``zeta``, or Table 2's maximum
    with a stated time constant ``k2/k1``. ``I`` is computed here from the
    built skeleton (``1/(M^-1)_ii`` at the neutral pose) and must also equal
    the value the file quotes. Values are rounded to 3 significant digits in
    the files, hence the 1% tolerance; swapping two joints' gains, or a
    rule's factor, is far outside it.
    """
    from workbench.skeleton import TREE_DOFS, build_skeleton

    bird = load_bird(name)
    skeleton = build_skeleton(bird)
    inertias = dict(zip(TREE_DOFS, skeleton.joint_inertias()))
    dt = bird.time_step
    checked = set()
    for i, dof in enumerate(wingbeat.CONTROLLED_DOFS):
        joint = dof.removesuffix("_left").removesuffix("_right")
        k1, k2 = float(skeleton.k1[i]), float(skeleton.k2[i])
        src1 = bird.sources[f"skeleton.gains.{joint}.k1_N_m_per_rad"]
        src2 = bird.sources[f"skeleton.gains.{joint}.k2_N_m_s_per_rad"]
        lo1, hi1 = _stated(rf"range \[{_NUMBER}, {_NUMBER}\]", src1, f"{dof} k1")
        lo2, hi2 = _stated(rf"range \[{_NUMBER}, {_NUMBER}\]", src2, f"{dof} k2")
        inertia = inertias.get(dof)
        if inertia is not None:
            (quoted,) = _stated(rf"I = {_NUMBER} kg m2", src1, f"{dof} k1")
            assert inertia == pytest.approx(quoted, rel=6e-3), f"{dof}: I quoted {quoted}, skeleton {inertia}"
        if "k1 = omega^2 I" in src1:
            (factor,) = _stated(r"omega = ([0-9.]+)/dt", src1, f"{dof} k1")
            want = (factor / dt) ** 2 * inertia
            if "clipped to Table 2's maximum" in src1:
                assert want > hi1, dof
                want = hi1
            assert k1 == pytest.approx(want, rel=0.01), (dof, "k1 = omega^2 I")
        elif src1.startswith("Estimate: Table 2's minimum"):
            assert k1 == lo1, dof
            if inertia is not None:
                (omega,) = _stated(rf"sqrt\(k1/I\) = {_NUMBER} rad/s", src1, f"{dof} k1")
                assert math.sqrt(k1 / inertia) == pytest.approx(omega, rel=0.01), dof
        else:
            pytest.fail(f"{name} {dof}: k1's source states no rule this test knows: {src1!r}")
        if "k2 = 2 zeta sqrt(k1 I)" in src2:
            (zeta,) = _stated(rf"zeta = {_NUMBER}", src2, f"{dof} k2")
            assert k2 == pytest.approx(2.0 * zeta * math.sqrt(k1 * inertia), rel=0.01), (dof, "k2 = 2 zeta sqrt(k1 I)")
        elif src2.startswith("Estimate: Table 2's maximum"):
            assert k2 == hi2, dof
            (tau,) = _stated(rf"time constant k2/k1 = {_NUMBER} s", src1, f"{dof} k1")
            assert k2 / k1 == pytest.approx(tau, rel=1e-9), dof
        else:
            pytest.fail(f"{name} {dof}: k2's source states no rule this test knows: {src2!r}")
        checked.add(joint)
    assert checked == set(SKELETON_JOINTS)


def test_bundled_birds_are_the_ones_beside_the_imported_package():
    """The trap of issue 16: with an editable install, ``workbench.bird_files`` points at the
    installed checkout; a run from another copy must still read its own ``birds/``."""
    import workbench

    package_root = Path(workbench.__file__).resolve().parent.parent
    folder = Path(str(bundled_folder())).resolve()
    if (package_root / "pyproject.toml").is_file():
        assert folder == package_root / "birds"
    assert folder.joinpath("eagle.toml").is_file()
    assert set(BUNDLED) == {p.stem for p in folder.glob("*.toml")}
    # load_bird reads that folder's file, not another copy's
    assert Path(load_bird("eagle").path).resolve() == folder / "eagle.toml"
