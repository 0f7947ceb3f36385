"""The exported GLB and BVH in real Blender (the bpy wheel): the links where the model puts them (§4), to 1e-4 m.

Blender's importers turn the files' y-up axes back into Blender's z up
(glTF: always; BVH: with its default forward -Z, up Y), so Blender's world is
the workbench's (x forward at the start, z up, metres) and the link poses of
:meth:`workbench.skeleton.Skeleton.link_poses` are compared as they are.

bpy comes from the ``blender`` extra, in a venv of its own (its Python 3.11
wheels pin numpy<2): ``pip install -e ".[blender]"``, as ``.ci/run`` does
after the main run, where this file is skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

bpy = pytest.importorskip("bpy", reason="Blender as a Python module imports the exported files: pip install -e \".[blender]\" in a venv of its own (bpy pins numpy<2)")

from workbench import export, results  # noqa: E402 - after the skip
from workbench.model import bird_model  # noqa: E402
from workbench.skeleton import LINKS  # noqa: E402

CRUISE = Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights" / "eagle-cruise"
TOLERANCE = 1e-4  # m


@pytest.fixture(scope="module")
def flight():
    return results.load(CRUISE)


@pytest.fixture(scope="module")
def model():
    return bird_model("eagle")


def _fresh_scene(fps: int):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0  # glTF times become frames at the scene's rate
    return scene


def _expected(flight, model, times, rate):
    """The model's link poses at the sample times: the saved states when sampled at their own rate, else interpolated."""
    if rate == 100.0:
        assert np.allclose(times, flight.times[: len(times)], atol=1e-9)
        states = flight.states[: len(times)]
    else:  # interpolated here, independently of workbench.export: scipy's slerp for the trunk, linear for the rest
        states = np.column_stack([np.interp(times, flight.times, column) for column in flight.states.T])
        quaternion = model.layout.QUATERNION
        states[:, quaternion] = Slerp(flight.times, Rotation.from_quat(flight.states[:, quaternion]))(times).as_quat()
    return states


@pytest.mark.parametrize("rate", [None, 100.0], ids=["default rate", "saved rate"])
def test_blender_imports_the_glb_with_every_link_and_segment_in_place(tmp_path, flight, model, rate):
    path = export.write_glb(flight, tmp_path / "cruise.glb", rate=rate)
    rate = export.export_rate(flight, rate)
    assert rate == int(rate), "a whole number of frames per second for Blender"
    scene = _fresh_scene(int(rate))
    bpy.ops.import_scene.gltf(filepath=str(path))
    objects = bpy.data.objects
    times = export.sample_times(flight, rate)
    states = _expected(flight, model, times, rate)
    assert len([o for o in objects if o.name in LINKS]) == len(LINKS)
    for k in (1, len(times) // 2, len(times) - 2):
        scene.frame_set(k)  # sample k at t = k / rate: frame k
        q, _, spread, feathers = model.layout.split(states[k])
        poses = model.skeleton.link_poses(q)
        for link in LINKS:
            position = np.array(objects[link].matrix_world.translation)
            assert np.linalg.norm(position - poses[link].origin) < TOLERANCE, (link, k)
        shafts = model.feathers.geometry(q, spread, feathers).shafts
        worst = 0.0
        for group, points in shafts.items():
            row, side = group.rsplit("_", 1)
            label = {"primaries": "primary", "secondaries": "secondary", "rectrices": "rectrix"}[row]
            for f in range(points.shape[0]):
                for j in range(points.shape[1] - 1):
                    position = np.array(objects[f"{label}_{f + 1}_{side}.segment_{j + 1}"].matrix_world.translation)
                    worst = max(worst, float(np.linalg.norm(position - points[f, j])))
        assert worst < TOLERANCE, (k, worst)


@pytest.mark.parametrize("rate", [None, 100.0], ids=["default rate", "saved rate"])
def test_blender_imports_the_bvh_with_every_bone_head_on_its_link(tmp_path, flight, model, rate):
    path = export.write_bvh(flight, tmp_path / "cruise.bvh", rate=rate)
    rate = export.export_rate(flight, rate)
    scene = _fresh_scene(int(rate))
    bpy.ops.import_anim.bvh(filepath=str(path), frame_start=1)  # Blender's default axes: forward -Z, up Y; scale 1 (metres)
    (armature,) = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    assert sorted(b.name for b in armature.pose.bones) == sorted(LINKS)
    times = export.sample_times(flight, rate)
    states = _expected(flight, model, times, rate)
    for k in (0, len(times) // 2, len(times) - 1):
        scene.frame_set(1 + k)  # BVH frame k at scene frame frame_start + k
        poses = model.skeleton.link_poses(model.layout.q(states[k]))
        for link in LINKS:
            head = np.array(armature.matrix_world @ armature.pose.bones[link].head)
            assert np.linalg.norm(head - poses[link].origin) < TOLERANCE, (link, k)
