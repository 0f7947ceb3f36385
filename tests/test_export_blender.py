"""The exported GLB and BVH in real Blender: the links where the model puts them (§4), to 1e-4 m.

Blender runs as an external tool, the bpy wheel in a virtual environment of its
own (``bash scripts/install-blender.sh``; bpy's Python 3.11 wheels pin numpy<2,
which the workbench does not take). Its interpreter, ``$WORKBENCH_BLENDER_PYTHON``
(default ``/opt/workbench-blender/bin/python``), runs ``tests/blender_probe.py``,
which imports one file into a fresh scene and prints the link positions at some
frames; this side compares them with the simulation's link poses. Without that
interpreter the tests are skipped (under CI they fail).

Blender's importers turn the files' y-up axes back into Blender's z up (glTF:
always; BVH: with its defaults, forward -Z, up Y), so Blender's world is the
workbench's (x forward at the start, z up, metres) and
:meth:`workbench.skeleton.Skeleton.link_poses` is compared as it is.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from workbench import export, results
from workbench.model import bird_model
from workbench.skeleton import LINKS

HERE = Path(__file__).resolve().parent
CRUISE = HERE.parent / "lessons" / "data" / "flights" / "eagle-cruise"
PROBE = HERE / "blender_probe.py"
BLENDER_PYTHON = os.environ.get("WORKBENCH_BLENDER_PYTHON", "/opt/workbench-blender/bin/python")
TOLERANCE = 1e-4  # m


@pytest.fixture(scope="module")
def blender_python() -> str:
    """Blender's interpreter, checked once: it must import bpy."""
    problem = None
    if not os.access(BLENDER_PYTHON, os.X_OK):
        problem = f"no Blender interpreter at {BLENDER_PYTHON}"
    else:
        result = subprocess.run([BLENDER_PYTHON, "-c", "import bpy"], capture_output=True, text=True, timeout=120)
        if result.returncode != 0:
            problem = f"{BLENDER_PYTHON} cannot import bpy: {result.stderr.strip()[-300:]}"
    if problem:
        message = f"{problem} (run `bash scripts/install-blender.sh`, or set WORKBENCH_BLENDER_PYTHON)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return BLENDER_PYTHON


@pytest.fixture(scope="module")
def flight():
    return results.load(CRUISE)


@pytest.fixture(scope="module")
def model():
    return bird_model("eagle")


def _in_blender(python: str, request: dict) -> dict:
    """What tests/blender_probe.py answers: ``{frame: {name: position (3,)}}``."""
    result = subprocess.run([python, str(PROBE)], input=json.dumps(request), capture_output=True, text=True, timeout=120)
    answers = [line for line in result.stdout.splitlines() if line.startswith("PROBE ")]
    assert result.returncode == 0 and answers, f"Blender failed: {result.stderr[-2000:]}"
    return {int(frame): {name: np.array(p) for name, p in where.items()} for frame, where in json.loads(answers[-1][6:]).items()}


def _states(flight, model, times, rate):
    """The flight's states at the sample times: the saved ones when sampled at their own rate, else interpolated here,
    independently of workbench.export (scipy's slerp for the trunk's orientation, linear for the rest)."""
    if rate == 100.0:
        assert np.allclose(times, flight.times[: len(times)], atol=1e-9)
        return flight.states[: len(times)]
    states = np.column_stack([np.interp(times, flight.times, column) for column in flight.states.T])
    quaternion = model.layout.QUATERNION
    states[:, quaternion] = Slerp(flight.times, Rotation.from_quat(flight.states[:, quaternion]))(times).as_quat()
    return states


def _segment_names(model) -> list[str]:
    return [f"{feather}.segment_{j + 1}" for feather in model.feathers.feather_names for j in range(model.feathers.segments)]


@pytest.mark.parametrize("rate", [None, 100.0], ids=["default rate", "saved rate"])
def test_blender_imports_the_glb_with_every_link_and_segment_in_place(blender_python, tmp_path, flight, model, rate):
    path = export.write_glb(flight, tmp_path / "cruise.glb", rate=rate)
    rate = export.export_rate(flight, rate)
    assert rate == int(rate), "a whole number of frames per second for Blender"
    times = export.sample_times(flight, rate)
    samples = (1, len(times) // 2, len(times) - 2)
    segments = _segment_names(model)
    seen = _in_blender(blender_python, {"format": "glb", "file": str(path), "fps": rate, "frames": samples, "names": list(LINKS) + segments})
    states = _states(flight, model, times, rate)
    for k in samples:  # sample k at t = k / rate: frame k
        q, _, spread, feathers = model.layout.split(states[k])
        poses = model.skeleton.link_poses(q)
        for link in LINKS:
            assert np.linalg.norm(seen[k][link] - poses[link].origin) < TOLERANCE, (link, k)
        shafts = model.feathers.geometry(q, spread, feathers).shafts
        roots = np.concatenate([points[:, :-1].reshape(-1, 3) for points in shafts.values()])  # group, feather, segment order
        found = np.array([seen[k][name] for name in segments])
        assert np.linalg.norm(found - roots, axis=1).max() < TOLERANCE, k


@pytest.mark.parametrize("rate", [None, 100.0], ids=["default rate", "saved rate"])
def test_blender_imports_the_bvh_with_every_bone_head_on_its_link(blender_python, tmp_path, flight, model, rate):
    path = export.write_bvh(flight, tmp_path / "cruise.bvh", rate=rate)
    rate = export.export_rate(flight, rate)
    times = export.sample_times(flight, rate)
    samples = (0, len(times) // 2, len(times) - 1)
    seen = _in_blender(blender_python, {"format": "bvh", "file": str(path), "fps": rate, "frames": [1 + k for k in samples], "names": list(LINKS)})
    states = _states(flight, model, times, rate)
    for k in samples:  # BVH frame k at scene frame frame_start + k
        poses = model.skeleton.link_poses(model.layout.q(states[k]))
        for link in LINKS:
            assert np.linalg.norm(seen[1 + k][link] - poses[link].origin) < TOLERANCE, (link, k)
