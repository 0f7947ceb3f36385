"""workbench.export: the GLB and BVH files read back (pygltflib, a small BVH reader), against the model's poses (§4)."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from workbench import cli, export, results
from workbench.errors import ParameterError
from workbench.model import bird_model
from workbench.skeleton import LINKS

pygltflib = pytest.importorskip("pygltflib", reason="workbench export --format glb needs pygltflib (a dependency of the package)")

FLIGHTS = Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights"
CRUISE = FLIGHTS / "eagle-cruise"  # format version 1: an old format, as every shipped flight today


@pytest.fixture(scope="module")
def flight():
    return results.load(CRUISE)


@pytest.fixture(scope="module")
def model():
    return bird_model("eagle")


@pytest.fixture(scope="module")
def glb_at_saved_rate(tmp_path_factory, flight):
    """The cruise exported at its saved rate, 100 Hz: every sample is a saved state."""
    return export.write_glb(flight, tmp_path_factory.mktemp("glb") / "cruise.glb", rate=100.0)


# --- reading a GLB back ---------------------------------------------------------------


def _accessor(gltf, index) -> np.ndarray:
    a = gltf.accessors[index]
    view = gltf.bufferViews[a.bufferView]
    dtype = {pygltflib.FLOAT: np.float32, pygltflib.UNSIGNED_INT: np.uint32}[a.componentType]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a.type]
    start = view.byteOffset + (a.byteOffset or 0)
    data = np.frombuffer(gltf.binary_blob(), dtype=dtype, count=a.count * width, offset=start)
    return data.reshape(a.count, width)


def _tracks(gltf) -> dict:
    """``{(node, "rotation"|"translation"): (times, values)}`` of the one animation."""
    (animation,) = gltf.animations
    out = {}
    for channel in animation.channels:
        sampler = animation.samplers[channel.sampler]
        out[(channel.target.node, channel.target.path)] = (_accessor(gltf, sampler.input)[:, 0], _accessor(gltf, sampler.output).astype(float))
    return out


def _world(gltf, sample: int) -> list[np.ndarray]:
    """Every node's world matrix (4, 4) at one animation sample, composed from the file's TRS and channels."""
    tracks = _tracks(gltf)
    parent = {child: k for k, node in enumerate(gltf.nodes) for child in (node.children or [])}
    local = []
    for k, node in enumerate(gltf.nodes):
        rotation = tracks[(k, "rotation")][1][sample] if (k, "rotation") in tracks else (node.rotation or [0, 0, 0, 1])
        translation = tracks[(k, "translation")][1][sample] if (k, "translation") in tracks else (node.translation or [0, 0, 0])
        m = np.eye(4)
        m[:3, :3] = Rotation.from_quat(rotation).as_matrix()
        m[:3, 3] = translation
        local.append(m)
    world = [None] * len(gltf.nodes)

    def of(k):
        if world[k] is None:
            world[k] = local[k] if k not in parent else of(parent[k]) @ local[k]
        return world[k]

    return [of(k) for k in range(len(gltf.nodes))]


def test_the_glb_has_a_node_per_link_and_per_vane_segment_in_the_tree(glb_at_saved_rate, model):
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    names = [n.name for n in gltf.nodes]
    segments = model.feathers.n_segments
    assert segments == 198
    assert len(names) == len(LINKS) + segments + 1, "links + segments + the paths node"
    assert names[: len(LINKS)] == list(LINKS) and names[-1] == "paths"
    parent = {child: gltf.nodes[k].name for k, node in enumerate(gltf.nodes) for child in (node.children or [])}
    by_name = {n: k for k, n in enumerate(names)}
    assert parent[by_name["hand_left"]] == "forearm_2_left" and parent[by_name["upper_arm_right"]] == "trunk" and parent[by_name["tail_2"]] == "tail_1"
    assert parent[by_name["primary_3_left.segment_1"]] == "hand_left"
    assert parent[by_name["primary_3_left.segment_2"]] == "primary_3_left.segment_1"
    assert parent[by_name["secondary_1_right.segment_1"]] == "forearm_2_right"
    assert parent[by_name["rectrix_2_left.segment_1"]] == "tail_2"
    assert set(gltf.scenes[gltf.scene].nodes) == {by_name["trunk"], by_name["paths"]}
    assert all(gltf.nodes[k].mesh is not None for k in range(len(names)))


def test_the_glb_channels_span_the_flight_on_one_rising_clock(glb_at_saved_rate, flight):
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    tracks = _tracks(gltf)
    (clock,) = {s.input for s in gltf.animations[0].samplers}  # one clock for every channel
    times = _accessor(gltf, clock)[:, 0]
    assert np.all(np.diff(times) > 0)
    assert times[0] == 0.0 and times[-1] == pytest.approx(flight.times[-1] - flight.times[0], abs=1e-6)
    assert len(times) == len(flight.times)  # 100 Hz: the saved samples, the end included
    rotations = [k for k, path in tracks if path == "rotation"]
    translations = [k for k, path in tracks if path == "translation"]
    assert sorted(rotations) == list(range(len(gltf.nodes) - 1))  # every node but the paths
    assert translations == [0]  # the trunk moves; every other offset from its parent is fixed


def test_every_accessor_states_its_true_bounds(glb_at_saved_rate):
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    assert len(gltf.accessors) > 300  # the clock, 210 channels, the meshes
    for index, a in enumerate(gltf.accessors):
        data = _accessor(gltf, index)
        assert a.min is not None and a.max is not None, index
        assert np.array_equal(np.asarray(a.min, dtype=data.dtype), data.min(axis=0)), index
        assert np.array_equal(np.asarray(a.max, dtype=data.dtype), data.max(axis=0)), index
    for mesh in gltf.meshes:
        for primitive in mesh.primitives:
            assert _accessor(gltf, primitive.indices).max() < gltf.accessors[primitive.attributes.POSITION].count


def test_the_meshes_normals_are_on_the_side_their_triangles_face(glb_at_saved_rate):
    """glTF lights the side a normal is on, and a counter-clockwise triangle faces it: the two agree on every triangle mesh."""
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    checked = 0
    for mesh in gltf.meshes:
        for primitive in mesh.primitives:
            if primitive.mode == pygltflib.LINES:
                continue
            points = _accessor(gltf, primitive.attributes.POSITION).astype(float)
            normals = _accessor(gltf, primitive.attributes.NORMAL).astype(float)
            triangles = _accessor(gltf, primitive.indices).reshape(-1, 3)
            facing = np.cross(points[triangles[:, 1]] - points[triangles[:, 0]], points[triangles[:, 2]] - points[triangles[:, 0]])
            # Smooth normals: each vertex's against the area-weighted facing of the triangles around it.
            around = np.stack([sum(np.bincount(triangles[:, i], weights=facing[:, d], minlength=len(points)) for i in range(3)) for d in range(3)], axis=1)
            assert np.all(np.sum(around * normals, axis=1) >= 0), mesh.name
            checked += 1
    assert checked > 60


@pytest.mark.parametrize("sample", [0, 57, 110])  # of the 116 saved states
def test_the_glb_poses_are_the_models_links_and_feather_corners(glb_at_saved_rate, flight, model, sample):
    """Node world matrices (composed from the file) against link_poses and FeatherGeometry, through the y-up axes."""
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    world = _world(gltf, sample)
    names = [n.name for n in gltf.nodes]
    x = flight.states[sample]
    q, _, spread, feathers = model.layout.split(x)
    poses = model.skeleton.link_poses(q)
    to_world = export.TO_Y_UP.T  # file -> world
    for link in LINKS:
        m = world[names.index(link)]
        np.testing.assert_allclose(to_world @ m[:3, 3], poses[link].origin, atol=2e-6, err_msg=link)
        np.testing.assert_allclose(to_world @ m[:3, :3], poses[link].rotation, atol=2e-6, err_msg=link)
    geometry = model.feathers.geometry(q, spread, feathers)
    largest = 0.0
    for group, corners in geometry.corners.items():
        row, side = group.rsplit("_", 1)
        label = {"primaries": "primary", "secondaries": "secondary", "rectrices": "rectrix"}[row]
        for f in range(corners.shape[0]):
            for j in range(corners.shape[1]):
                k = names.index(f"{label}_{f + 1}_{side}.segment_{j + 1}")
                local = _accessor(gltf, gltf.meshes[gltf.nodes[k].mesh].primitives[0].attributes.POSITION).astype(float)
                placed = (world[k][:3, :3] @ local.T).T + world[k][:3, 3]
                error = np.abs(placed @ to_world.T - corners[f, j]).max()
                largest = max(largest, error)
    assert largest < 5e-6


def test_a_segment_node_turns_on_its_parent_by_its_own_bend(glb_at_saved_rate, flight, model):
    """A segment after the first: its rotation relative to the one before is its bend θ_j about the vane's cross axis (§4)."""
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    tracks = _tracks(gltf)
    names = [n.name for n in gltf.nodes]
    sample = 100
    x = flight.states[sample]
    feathers = model.layout.feather_states(x)
    state_names = model.feathers.state_names
    checked = 0
    for name in ("primary_1_left", "primary_10_right", "secondary_9_left", "rectrix_6_right"):
        for j in (2, 3):
            k = names.index(f"{name}.segment_{j}")
            bend = feathers[state_names.index(f"{name}.bend_{j}")]
            rotvec = Rotation.from_quat(tracks[(k, "rotation")][1][sample]).as_rotvec()
            assert abs(bend) > 1e-4, "a bent segment, so the test can see the bend"
            assert np.linalg.norm(rotvec) == pytest.approx(abs(bend), abs=2e-6)
            assert abs(rotvec[1]) == pytest.approx(abs(bend), abs=2e-6), "about the segment's cross axis (its local y, the outer side)"
            checked += 1
    assert checked == 8


def test_the_primary_twist_is_in_the_first_segment_on_the_hand(flight, model):
    """Twisting a primary turns its first segment on the hand about the shaft and leaves the others' own rotations."""
    x = flight.states[100].copy()
    twisted = x.copy()
    i = model.layout.FEATHERS.start + model.feathers.state_names.index("primary_4_left.twist")
    twisted[i] += 0.1
    names = None
    rotations = []
    for state in (x, twisted):
        poses = export._Poses(model, state[None, :])
        names = poses.names
        rotations.append(poses.local()[0][0])
    relative = [Rotation.from_matrix(rotations[0][k].T @ rotations[1][k]).magnitude() for k in range(len(names))]
    moved = {names[k] for k in range(len(names)) if relative[k] > 1e-9}
    assert moved == {"primary_4_left.segment_1"}
    assert relative[names.index("primary_4_left.segment_1")] == pytest.approx(0.1, abs=1e-9)


def test_the_glb_holds_the_paths_as_lines_in_the_scenes_colours(glb_at_saved_rate, flight):
    gltf = pygltflib.GLTF2.load(str(glb_at_saved_rate))
    paths = gltf.meshes[gltf.nodes[-1].mesh]
    assert [p.mode for p in paths.primitives] == [pygltflib.LINES, pygltflib.LINES]
    desired = _accessor(gltf, paths.primitives[0].attributes.POSITION).astype(float) @ export.TO_Y_UP
    np.testing.assert_allclose(desired, flight.arrays["path_samples"], atol=1e-5)
    flown = _accessor(gltf, paths.primitives[1].attributes.POSITION).astype(float) @ export.TO_Y_UP
    np.testing.assert_allclose(flown, flight.position, atol=1e-5)
    from workbench.viz.scene import ROW_COLORS

    colours = {m.name: m.pbrMetallicRoughness.baseColorFactor for m in gltf.materials}
    expected = export._linear_rgba(ROW_COLORS["primaries"])
    np.testing.assert_allclose(colours["feather_primaries"], expected)
    assert expected[0] < int(ROW_COLORS["primaries"][1:3], 16) / 255  # sRGB hex -> linear: darker numbers


# --- the rate ----------------------------------------------------------------------------


def test_the_default_rate_gives_every_beat_its_samples_unless_the_saved_states_are_sparser(flight):
    shortest = float(flight.beat_durations.min())
    rate = export.export_rate(flight)
    # the shipped eagle-cruise (regenerated 2026-12-24): its shortest beat lasts 278 ms
    assert rate == math.ceil(export.SAMPLES_PER_BEAT / shortest) == 87 and rate * shortest >= export.SAMPLES_PER_BEAT
    sparrow = results.load(FLIGHTS / "sparrow-full")
    assert export.SAMPLES_PER_BEAT / float(sparrow.beat_durations.min()) > 600
    assert export.export_rate(sparrow) == pytest.approx(100.0)  # its saved rate, the most it has
    assert export.export_rate(flight, 250) == 250.0 and export.export_rate(flight, np.int64(60)) == 60.0


@pytest.mark.parametrize("rate", [0, -30.0, float("nan"), float("inf"), "fast", True])
def test_a_rate_that_is_not_positive_is_refused(rate, flight):
    with pytest.raises(ParameterError, match="rate"):
        export.export_rate(flight, rate)


def test_the_default_glb_samples_at_the_default_rate_and_ends_at_the_flights_end(tmp_path, flight, model):
    path = export.write_glb(CRUISE, tmp_path / "cruise.glb")  # a results folder
    gltf = pygltflib.GLTF2.load(str(path))
    times = _accessor(gltf, gltf.animations[0].samplers[0].input)[:, 0].astype(float)
    duration = flight.times[-1] - flight.times[0]
    np.testing.assert_allclose(times[:-1], np.arange(int(duration * 87) + 1) / 87, atol=1e-6)
    assert times[-1] == pytest.approx(duration, abs=1e-6)
    # Between saved states: the trunk's orientation slerped, the joints' angles linear (checked against scipy's Slerp).
    k = 7
    t = flight.times[0] + times[k]
    i = int(np.searchsorted(flight.times, t)) - 1
    assert flight.times[i] < t < flight.times[i + 1]
    quaternion = model.layout.QUATERNION
    expected = Slerp(flight.times[i : i + 2], Rotation.from_quat(flight.states[i : i + 2, quaternion]))([t]).as_quat()[0]
    state = export.states_at(flight, [t])[0]
    assert abs(np.dot(state[quaternion], expected)) == pytest.approx(1.0, abs=1e-12)
    s = (t - flight.times[i]) / (flight.times[i + 1] - flight.times[i])
    np.testing.assert_allclose(state[7:21], (1 - s) * flight.states[i, 7:21] + s * flight.states[i + 1, 7:21], atol=1e-12)
    world = _world(gltf, k)
    poses = model.skeleton.link_poses(model.layout.q(state))
    for link in LINKS:
        np.testing.assert_allclose(export.TO_Y_UP.T @ world[LINKS.index(link)][:3, 3], poses[link].origin, atol=2e-6, err_msg=link)


# --- BVH -----------------------------------------------------------------------------------


def _read_bvh(path: Path):
    """A small BVH reader: joints ``[(name, parent, offset, channels)]``, end sites, frame count, frame time, motion."""
    tokens = path.read_text().split()
    assert tokens[0] == "HIERARCHY"
    joints, end_sites, stack, k = [], 0, [], 1
    while tokens[k] != "MOTION":
        word = tokens[k]
        if word in ("ROOT", "JOINT"):
            joints.append([tokens[k + 1], stack[-1] if stack else None, None, None])
            k += 2
        elif word == "End":
            end_sites += 1
            joints.append(["<end>", stack[-1], None, []])
            k += 2
        elif word == "{":
            stack.append(len(joints) - 1)
            k += 1
        elif word == "}":
            stack.pop()
            k += 1
        elif word == "OFFSET":
            joints[stack[-1]][2] = np.array([float(v) for v in tokens[k + 1 : k + 4]])
            k += 4
        elif word == "CHANNELS":
            n = int(tokens[k + 1])
            joints[stack[-1]][3] = tokens[k + 2 : k + 2 + n]
            k += 2 + n
        else:
            raise AssertionError(f"unexpected BVH token {word!r}")
    assert tokens[k + 1] == "Frames:" and tokens[k + 3] == "Frame" and tokens[k + 4] == "Time:"
    frames, frame_time = int(tokens[k + 2]), float(tokens[k + 5])
    motion = np.array([float(v) for v in tokens[k + 6 :]])
    return joints, end_sites, frames, frame_time, motion.reshape(frames, -1)


def _bvh_positions(joints, row) -> dict[str, np.ndarray]:
    """World positions of the BVH joints at one frame (BVH's rule: the listed rotations multiplied in order)."""
    world, column = {}, 0
    for index, (name, parent, offset, channels) in enumerate(joints):
        if name == "<end>":
            continue
        R, p = np.eye(3), offset.copy()
        for channel in channels:
            value = row[column]
            column += 1
            if channel.endswith("position"):
                p["XYZ".index(channel[0])] += value
            else:
                R = R @ Rotation.from_euler(channel[0].lower(), value, degrees=True).as_matrix()
        if parent is not None:
            R_parent, p_parent = world[joints[parent][0]]
            R, p = R_parent @ R, p_parent + R_parent @ p
        world[name] = (R, p)
    return {name: p for name, (_, p) in world.items()}


@pytest.mark.parametrize("rate", [None, 100.0])
def test_the_bvh_reads_back_as_the_models_eleven_links(tmp_path, flight, model, rate):
    path = export.write_bvh(CRUISE, tmp_path / "cruise.bvh", rate=rate)
    joints, end_sites, frames, frame_time, motion = _read_bvh(path)
    rate = rate or 87.0
    assert [j[0] for j in joints if j[0] != "<end>"] == ["trunk", "upper_arm_left", "forearm_1_left", "forearm_2_left", "hand_left",
                                                       "upper_arm_right", "forearm_1_right", "forearm_2_right", "hand_right", "tail_1", "tail_2"]
    assert end_sites == 3  # the hands' and the tail's tips
    assert joints[0][3] == ["Xposition", "Yposition", "Zposition", "Yrotation", "Zrotation", "Xrotation"]
    orders = {j[0]: "".join(c[0] for c in j[3]) for j in joints[1:] if j[0] != "<end>"}
    assert orders == {"upper_arm_left": "XYZ", "forearm_1_left": "YXZ", "forearm_2_left": "ZXY", "hand_left": "YXZ",
                      "upper_arm_right": "XYZ", "forearm_1_right": "YXZ", "forearm_2_right": "ZXY", "hand_right": "YXZ", "tail_1": "ZXY", "tail_2": "XYZ"}
    # An elbow's first channel is its bend: its axis is the wing frame's +z, the file's +Y, and its other two stay 0.
    elbow = 6 + 3 * 1  # after the root's 6 and upper_arm_left's 3
    angles = np.radians(motion[:, elbow : elbow + 3])
    bend = export.states_at(flight, flight.times[0] + np.arange(frames) / rate)[:, model.layout.joint_angle("elbow_bend_left")]
    np.testing.assert_allclose(angles[:, 0], bend, atol=1e-8)
    np.testing.assert_allclose(angles[:, 1:], 0.0, atol=1e-8)
    duration = flight.times[-1] - flight.times[0]
    assert frames == int(math.floor(duration * rate + 1e-9)) + 1
    assert frame_time == pytest.approx(1.0 / rate, rel=1e-11)
    assert motion.shape == (frames, 6 + 10 * 3)
    times = flight.times[0] + np.arange(frames) / rate
    for k in (0, frames // 3, frames - 1):
        positions = _bvh_positions(joints, motion[k])
        poses = model.skeleton.link_poses(model.layout.q(export.states_at(flight, [times[k]])[0]))
        for link in LINKS:
            np.testing.assert_allclose(export.TO_Y_UP.T @ positions[link], poses[link].origin, atol=1e-6, err_msg=f"{link} at frame {k}")


def test_the_bvh_angles_run_on_without_full_turn_jumps(tmp_path):
    _, _, _, _, motion = _read_bvh(export.write_bvh(FLIGHTS / "eagle-turn-left", tmp_path / "turn.bvh"))
    assert np.abs(np.diff(motion[:, 3:], axis=0)).max() < 90.0


# --- other folders, and bad input ----------------------------------------------------------------


def test_a_simulate_folder_exports_too(tmp_path, flight):
    """``workbench simulate``'s trajectory.npz (its own summary.json) reads as a flight of its states."""
    folder = tmp_path / "simulated"
    folder.mkdir()
    np.savez_compressed(folder / "trajectory.npz", times=flight.times, states=flight.states, names=flight.arrays["names"], aero_force=flight.arrays["aero_force"])
    (folder / "summary.json").write_text(json.dumps({"format_version": 1, "bird": "eagle", "beat_duration_s": 0.25}))
    path, what = export.export_flight(folder, "glb")
    assert path == folder / "flight.glb" and "96 Hz" in what  # ceil(24 / 0.25)
    gltf = pygltflib.GLTF2.load(str(path))
    assert len(gltf.meshes[gltf.nodes[-1].mesh].primitives) == 1  # no desired path: only the flown one


def test_the_command_writes_both_formats_and_says_what_they_hold(tmp_path, capsys):
    assert cli.main(["export", str(CRUISE), "--format", "glb", "--out", str(tmp_path / "a.glb")]) == 0
    assert cli.main(["export", str(CRUISE), "--format", "bvh", "--rate", "50", "--out", str(tmp_path / "a.bvh")]) == 0
    out = capsys.readouterr().out
    assert "87 Hz, 24.2 samples per its shortest wingbeat" in out and "50 Hz" in out and "fewer than 24" in out
    assert (tmp_path / "a.glb").stat().st_size > 100_000 and _read_bvh(tmp_path / "a.bvh")[3] == pytest.approx(0.02)
    copy = tmp_path / "sparrow"
    shutil.copytree(FLIGHTS / "sparrow-full", copy)
    assert cli.main(["export", str(copy), "--format", "bvh"]) == 0
    assert (copy / "flight.bvh").is_file() and "the saved states' rate" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, named",
    [
        (["export", "no/such/folder", "--format", "glb"], "no/such/folder"),
        (["export", str(CRUISE), "--format", "obj"], "--format"),
        (["export", str(CRUISE), "--format", "glb", "--rate", "0"], "rate"),
        (["export", str(CRUISE), "--format", "bvh", "--rate", "-5"], "rate"),
    ],
)
def test_bad_input_is_refused_in_one_line(tmp_path, capsys, argv, named):
    assert cli.main(argv + ["--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert named in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_a_flight_of_another_bird_build_is_named(tmp_path, flight):
    arrays = dict(flight.arrays, names=flight.arrays["names"][:-1], states=flight.states[:, :-1])
    with pytest.raises(ParameterError, match="names"):
        export.write_bvh(results.Flight(arrays, flight.summary), tmp_path / "x.bvh")
    arrays = {k: v for k, v in flight.arrays.items() if k != "times"}
    with pytest.raises(ParameterError, match="times"):
        export.export_flight(results.Flight(arrays, flight.summary), "glb", tmp_path / "x.glb")
    with pytest.raises(ParameterError, match="bird"):
        export.export_flight(results.Flight(flight.arrays, {"format_version": 1}), "glb", tmp_path / "x.glb")
    assert not list(tmp_path.iterdir())


def test_the_help_reads_as_plain_text(capsys):
    with pytest.raises(SystemExit):
        cli.main(["export", "--help"])
    text = capsys.readouterr().out
    assert "usage: workbench export" in text and "--rate HZ" in text
    assert not re.search(r"``|:(mod|func|class|meth):|§", text)


def test_read_flight_gives_the_flight_and_the_model_that_flew_it():
    """The public reader the viewer uses: the folder's flight and the bird it names, checked against each other."""
    flight, model = export.read_flight(CRUISE)
    assert flight.bird == model.name == "eagle"
    assert flight.names == model.state_names
    np.testing.assert_array_equal(flight.states, results.load(CRUISE).states)


def test_node_origins_puts_the_trunk_at_the_state_position_and_every_segment_on_the_bird(flight, model):
    """Node 0 is the trunk, at the state's position; the vane segments lie within the half span of it."""
    states = flight.states[[0, 50]]
    links_only = export.node_origins(model, states, with_feathers=False)
    everything = export.node_origins(model, states)
    assert links_only.shape == (2, len(LINKS), 3)
    assert everything.shape[1] > len(LINKS)
    np.testing.assert_allclose(everything[:, : len(LINKS)], links_only, atol=1e-12)
    np.testing.assert_allclose(links_only[:, 0], states[:, :3], atol=1e-12)
    reach = np.linalg.norm(everything - everything[:, :1], axis=2).max()
    half_span = 0.5 * float(model.bird.reference.span)
    assert 0.5 * half_span < reach < 1.05 * half_span, reach  # 0.62 and 0.73 of the 1.02 m half span, wings partly flexed
