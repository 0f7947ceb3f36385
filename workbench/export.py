"""A flight into the tools animators use: glTF 2.0 binary (GLB) and BVH (the bird of §4: skeleton and feathers).

``workbench export RESULT_DIR --format glb|bvh [--rate HZ] [--out FILE]``
reads a results folder (``workbench fly``'s or a shipped one, every format
version :func:`workbench.results.load` reads, or ``workbench simulate``'s
``trajectory.npz``) and writes the flight's motion:

* **GLB** (:func:`write_glb`, written with pygltflib): one node per link of
  §4's skeleton (Figure 2: the trunk, per wing the upper arm, the two forearm
  links and the hand, the tail's two links), in their tree, and one node per
  vane segment of every feather (§4, Figure 3): the first segment of a
  feather hangs on the link that carries it, each next one on the segment
  before, so a segment node's own rotation is its bend relative to the
  segment before (the first: its fan angle, incidence, twist and bend on the
  link). Meshes: the links as the 3D scene draws them
  (:func:`workbench.viz.scene.link_shapes`: tubes with round joints, the
  trunk an ellipsoid with head and beak), every vane segment as a quad; the
  scene's colours. The animation: a rotation channel per node and a
  translation channel for the trunk (every other node's offset from its
  parent is fixed), sampled at :func:`export_rate`. One more node, "paths",
  holds the desired path and the trunk's flown path as line primitives.
* **BVH** (:func:`write_bvh`): the 11 links, the trunk the root with its
  translation, every link a joint with three rotation channels; no feathers.

Rate
----
The saved states are sampled at ``rate`` Hz from the flight's start: by
default :data:`SAMPLES_PER_BEAT` samples per the flight's shortest wingbeat
(rounded up to a whole Hz), so the wing-tip paths are not aliased, or the
saved sample rate when that is lower (the shipped flights are saved at
100 Hz: the sparrow's 27 Hz beats get fewer than 4 samples each, and the
command says so). Between saved states the trunk's orientation is
interpolated by slerp and every other state entry linearly: a joint angle
or a feather bend drives a rotation about one fixed axis, whose slerp is the
linear interpolation of its angle. The poses are the model's forward
kinematics of the interpolated state (:meth:`workbench.skeleton.Skeleton.link_poses`,
:meth:`workbench.feathers.FeatherModel.geometry`). The GLB also holds the
flight's last state when it falls between two samples; the BVH, whose frames
are evenly spaced ``1 / rate`` apart, ends at the last whole frame.

Axes and units
--------------
The workbench's world is z up, x forward at the start of the flights (the
trunk's x forward, y left, z up). Both files are y up, as glTF requires and
BVH readers expect: a world point ``(x, y, z)`` is written ``(x, z, -y)``
(:data:`TO_Y_UP`). Blender's importers undo it with their defaults (glTF:
always; BVH: forward -Z, up Y), so in Blender the bird flies in the
workbench's axes: Blender's z up, x forward. Lengths are metres in both
files (BVH: Blender's scale 1), times seconds, BVH angles degrees.

BVH's Euler angles follow its CHANNELS lines, the rotation being the product
of the listed rotations in that order (``R = R_1 R_2 R_3``, intrinsic; the
BVH convention, Blender's Euler order reversed). The trunk's order is
``Yrotation Zrotation Xrotation`` (heading, pitch, bank in the y-up axes);
every other joint lists the axes of its own revolute joints first, in the
tree's order (§4, Figure 2), so each channel is one joint angle of the model
up to its sign: a shoulder ``X Y Z`` (dihedral, sweep, twist), an elbow or a
wrist ``Y X Z``, a forearm twist or the tail's bend ``Z X Y``, the tail's
twist ``X Y Z`` (:func:`euler_order`). The angles run on from frame to frame
(no 360° jumps, and of Euler's two solutions the one nearer the last frame).
"""

from __future__ import annotations

import math
import numbers
import warnings
from pathlib import Path

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.feathers import ROW_LABELS, ROW_LINKS
from workbench.model import bird_model
from workbench.results import Flight, as_flight, load
from workbench.skeleton import BONE_AXES, LINKS

__all__ = ["FORMATS", "SAMPLES_PER_BEAT", "TO_Y_UP", "export_flight", "export_rate", "read_flight", "node_origins", "write_glb", "write_bvh", "sample_times", "states_at", "link_parents", "euler_order"]

#: The formats ``workbench export`` writes.
FORMATS = ("glb", "bvh")

#: Default samples per the shortest wingbeat (Nyquist asks for 2; a smooth wing-tip path for about 20).
SAMPLES_PER_BEAT = 24

#: World (z up) to file (y up) coordinates: ``(x, y, z) -> (x, z, -y)``, a rotation by -90° about x.
TO_Y_UP = _numpy.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

#: ``workbench simulate``'s arrays file (a results folder of its own kind).
SIMULATION_FILE = "trajectory.npz"


# --- the flight -------------------------------------------------------------------------


def _simulation(directory: Path) -> Flight:
    """A ``workbench simulate`` folder (``trajectory.npz`` + ``summary.json``) as a Flight of its states."""
    import json

    summary_file = directory / "summary.json"
    try:
        summary = json.loads(summary_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ParameterError(str(summary_file), f"unreadable ({e})", "the summary.json of workbench simulate") from None
    if "bird" not in summary:
        raise ParameterError(f"{summary_file}: bird", None, "the name of the bird that flew")
    with _numpy.load(directory / SIMULATION_FILE, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return Flight(arrays, summary)


def _flight(source) -> Flight:
    """A Flight from a Flight, a results folder (fly's or simulate's), or what :func:`workbench.results.as_flight` takes."""
    if isinstance(source, (str, Path)):
        directory = Path(source)
        if not (directory / "flight.npz").is_file() and (directory / SIMULATION_FILE).is_file() and (directory / "summary.json").is_file():
            return _simulation(directory)
        return load(directory)
    return as_flight(source)


def _model(flight: Flight):
    """The bird model that flew (its bird file if it still exists, else the bundled bird), checked against the saved states."""
    if "bird" not in flight.summary:
        raise ParameterError("summary.json: bird", None, "the name of the bird that flew")
    bird_file = flight.summary.get("bird_file")
    model = bird_model(bird_file if bird_file and Path(bird_file).is_file() else flight.bird)
    for key in ("times", "states", "names"):
        if key not in flight.arrays:
            raise ParameterError(f"flight arrays: {key}", None, "the saved times, states and state names of a flight")
    if flight.names != model.state_names:
        raise ParameterError("flight arrays: names", f"{len(flight.names)} state names", f"the {len(model.state_names)} states of the bird {model.name} as built today")
    if len(flight.times) < 2 or not _numpy.all(_numpy.diff(flight.times) > 0):
        raise ParameterError("flight arrays: times", f"{len(flight.times)} samples", "at least two saved states at increasing times")
    return model


def _shortest_beat(flight: Flight) -> float | None:
    """The flight's shortest wingbeat (s): from its beats, or simulate's repeated beat; None if unknown."""
    if "beat_params" in flight.arrays and flight.beat_params.size:
        return float(flight.beat_durations.min())
    duration = flight.summary.get("beat_duration_s")
    return float(duration) if duration else None


def saved_rate(flight: Flight) -> float:
    """The rate the flight's states were saved at (Hz): one over the median interval."""
    return 1.0 / float(_numpy.median(_numpy.diff(flight.times)))


def read_flight(source) -> tuple[Flight, object]:
    """The flight of ``source`` (a Flight or a results folder, as :func:`export_flight` takes) and the bird model that flew it, checked against it."""
    flight = _flight(source)
    return flight, _model(flight)


def node_origins(model, states, with_feathers: bool = True) -> _numpy.ndarray:
    """World origins (n, N, 3) of the 11 links, then (``with_feathers``) every vane segment, at each of ``states`` (n, n_x)."""
    return _Poses(model, states, with_feathers).origin


def export_rate(flight, rate: float | None = None) -> float:
    """The sample rate of an export (Hz): ``rate`` if given, else the default of the module docstring.

    The default is ``ceil(SAMPLES_PER_BEAT / shortest beat)``, or the saved
    sample rate when lower (or when the flight's beats are not known).
    Raises :class:`ParameterError` for a rate that is not a positive number.
    """
    if rate is not None:
        if isinstance(rate, bool) or not isinstance(rate, numbers.Real) or not math.isfinite(rate) or rate <= 0:
            raise ParameterError("rate", rate, "a positive sample rate in Hz (e.g. 120)")
        return float(rate)
    flight = _flight(flight)
    saved = saved_rate(flight)
    beat = _shortest_beat(flight)
    return saved if beat is None else min(saved, float(math.ceil(SAMPLES_PER_BEAT / beat)))


def sample_times(flight, rate: float, *, include_end: bool = False) -> _numpy.ndarray:
    """The export's sample times (s, the flight's clock): ``t0 + k / rate`` to the end, and the end itself with ``include_end``."""
    flight = _flight(flight)
    t = flight.times
    count = int(math.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    times = t[0] + _numpy.arange(count) / rate
    if include_end and t[-1] - times[-1] > 1e-9:
        times = _numpy.append(times, t[-1])
    return times


def _slerp(q0, q1, s):
    """Spherical interpolation of unit quaternions (n, 4) by fractions s (n,), along the shorter arc."""
    dot = _numpy.sum(q0 * q1, axis=1)
    q1 = _numpy.where(dot[:, None] < 0, -q1, q1)
    dot = _numpy.abs(dot)
    angle = _numpy.arccos(_numpy.clip(dot, -1.0, 1.0))
    small = angle < 1e-9
    sin = _numpy.where(small, 1.0, _numpy.sin(angle))
    a = _numpy.where(small, 1.0 - s, _numpy.sin((1.0 - s) * angle) / sin)
    b = _numpy.where(small, s, _numpy.sin(s * angle) / sin)
    q = a[:, None] * q0 + b[:, None] * q1
    return q / _numpy.linalg.norm(q, axis=1, keepdims=True)


def states_at(flight, times) -> _numpy.ndarray:
    """The flight's states at ``times`` (s, within the flight): slerp for the trunk's orientation, linear for the rest."""
    flight = _flight(flight)
    t, states = flight.times, flight.states
    times = _numpy.asarray(times, dtype=float)
    if times.size and (times.min() < t[0] - 1e-9 or times.max() > t[-1] + 1e-9):
        raise ParameterError("times", f"[{times.min():g}, {times.max():g}] s", f"times within the flight, [{t[0]:g}, {t[-1]:g}] s")
    i = _numpy.clip(_numpy.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    s = _numpy.clip((times - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0)
    out = states[i] + s[:, None] * (states[i + 1] - states[i])
    quaternion = flight.layout.QUATERNION
    out[:, quaternion] = _slerp(states[i][:, quaternion], states[i + 1][:, quaternion], s)
    return out


# --- the poses -------------------------------------------------------------------------


def link_parents(skeleton) -> dict[str, str | None]:
    """Each link's parent link in the tree (the massless shoulder bodies skipped); the trunk's is None."""
    bodies = skeleton.tree.bodies
    by_index = {i: name for name, i in skeleton.links.items()}
    parents = {}
    for name, i in skeleton.links.items():
        j = bodies[i].parent
        while j >= 0 and j not in by_index:
            j = bodies[j].parent
        parents[name] = by_index.get(j)
    return parents


def _segment_names(geometry) -> list[tuple[str, str, int, int]]:
    """Per feather group ``(group, carrying link, feathers, segments)``, in the geometry's order."""
    out = []
    for group, corners in geometry.corners.items():
        row, side = group.rsplit("_", 1)
        link = ROW_LINKS[row] if row == "rectrices" else f"{ROW_LINKS[row]}_{side}"
        out.append((group, link, corners.shape[0], corners.shape[1]))
    return out


def _frame(x_axis, outer):
    """Right-handed frames (..., 3, 3), columns: the shaft, the outer side (made normal to it), their cross product."""
    x = x_axis / _numpy.linalg.norm(x_axis, axis=-1, keepdims=True)
    y = outer - _numpy.sum(outer * x, axis=-1, keepdims=True) * x
    y = y / _numpy.linalg.norm(y, axis=-1, keepdims=True)
    return _numpy.stack([x, y, _numpy.cross(x, y)], axis=-1)


class _Poses:
    """World frames of the links and the vane segments at the samples, and their node tree.

    ``rotation`` (n, N, 3, 3), ``origin`` (n, N, 3) per sample and node
    (the 11 links, then every segment), ``parent[k]`` the node index of
    node k's parent (-1: the root), ``names``; ``quads`` per segment the
    widths outside and inside its shaft and its length, m.
    """

    def __init__(self, model, states, with_feathers: bool = True):
        layout, skeleton, feathers = model.layout, model.skeleton, model.feathers
        parents = link_parents(skeleton)
        self.names = list(LINKS)
        self.parent = [-1 if parents[n] is None else LINKS.index(parents[n]) for n in LINKS]
        self.feather_of = [None] * len(LINKS)
        self.quads = []
        rotations, origins = [], []
        for k, x in enumerate(states):
            q, _, spread, feather_state = layout.split(x)
            poses = skeleton.link_poses(q)
            R = [poses[n].rotation for n in LINKS]
            p = [poses[n].origin for n in LINKS]
            geometry = feathers.geometry(q, spread, feather_state) if with_feathers else None  # most of the time of a GLB
            for group, link, count, segments in _segment_names(geometry) if with_feathers else ():
                shafts, corners = geometry.shafts[group], geometry.corners[group]
                R.extend(_frame(shafts[:, 1:] - shafts[:, :-1], corners[:, :, 0] - corners[:, :, 3]).reshape(-1, 3, 3))
                p.extend(shafts[:, :-1].reshape(-1, 3))
                if k == 0:
                    self._add_segments(group, link, count, segments, shafts, corners)
            rotations.append(_numpy.stack([_numpy.asarray(r, dtype=float) for r in R]))
            origins.append(_numpy.stack([_numpy.asarray(o, dtype=float).reshape(3) for o in p]))
        self.rotation, self.origin = _numpy.stack(rotations), _numpy.stack(origins)

    def _add_segments(self, group, link, count, segments, shafts, corners):
        """Names, parents and quad sizes of one group's segment nodes (from the first sample: they are rigid)."""
        row, side = group.rsplit("_", 1)
        for f in range(count):
            feather = f"{ROW_LABELS[row]}_{f + 1}_{side}"
            for j in range(segments):
                self.parent.append(LINKS.index(link) if j == 0 else len(self.names) - 1)
                self.names.append(f"{feather}.segment_{j + 1}")
                self.feather_of.append((row, feather))
                root, tip = shafts[f, j], shafts[f, j + 1]
                self.quads.append((float(_numpy.linalg.norm(corners[f, j, 0] - root)), float(_numpy.linalg.norm(corners[f, j, 3] - root)), float(_numpy.linalg.norm(tip - root))))

    def local(self):
        """Each node's rotation (n, N, 3, 3) and translation (n, N, 3) in its parent's frame (the root's: the world's)."""
        R, p = self.rotation.copy(), self.origin.copy()
        for k, parent in enumerate(self.parent):
            if parent >= 0:
                Rp = self.rotation[:, parent]
                R[:, k] = _numpy.einsum("nji,njk->nik", Rp, self.rotation[:, k])
                p[:, k] = _numpy.einsum("nji,nj->ni", Rp, self.origin[:, k] - self.origin[:, parent])
        return R, p


def _quaternions(R) -> _numpy.ndarray:
    """Unit quaternions (x, y, z, w) of rotations (n, N, 3, 3), signs kept continuous along the samples (axis 0)."""
    from scipy.spatial.transform import Rotation

    n, N = R.shape[:2]
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat().reshape(n, N, 4)
    for k in range(1, n):  # q and -q are one rotation: keep each next one on the near side for interpolation
        flip = _numpy.sum(q[k] * q[k - 1], axis=1) < 0
        q[k, flip] *= -1.0
    return q


def _prepare(source, rate, include_end, with_feathers=True):
    flight = _flight(source)
    model = _model(flight)
    rate = export_rate(flight, rate)
    times = sample_times(flight, rate, include_end=include_end)
    return flight, model, rate, times, _Poses(model, states_at(flight, times), with_feathers)


# --- GLB ----------------------------------------------------------------------------------


def _linear_rgba(color: str, alpha: float = 1.0) -> list[float]:
    """An sRGB hex colour as glTF's linear base colour factor."""
    srgb = [int(color[i : i + 2], 16) / 255.0 for i in (1, 3, 5)]
    return [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in srgb] + [alpha]


class _Buffer:
    """The GLB's one binary buffer: accessors appended with their buffer views, min and max."""

    def __init__(self, gltf):
        self.gltf, self.blob = gltf, bytearray()

    def add(self, array, kind: str, target: int | None = None, component=None) -> int:
        import pygltflib as g

        array = _numpy.ascontiguousarray(array)
        component = component or (g.UNSIGNED_INT if array.dtype.kind == "u" else g.FLOAT)
        array = array.astype(_numpy.uint32 if component == g.UNSIGNED_INT else _numpy.float32)
        while len(self.blob) % 4:
            self.blob.append(0)
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=array.nbytes, target=target))
        self.blob.extend(array.tobytes())
        rows = array.reshape(len(array), -1)
        self.gltf.accessors.append(
            g.Accessor(
                bufferView=len(self.gltf.bufferViews) - 1,
                componentType=component,
                count=len(array),
                type=kind,
                min=[v.item() for v in rows.min(axis=0)],
                max=[v.item() for v in rows.max(axis=0)],
            )
        )
        return len(self.gltf.accessors) - 1


def _material(gltf, name: str, color: str, *, double_sided=False, unlit=False) -> int:
    import pygltflib as g

    pbr = g.PbrMetallicRoughness(baseColorFactor=_linear_rgba(color), metallicFactor=0.0, roughnessFactor=0.8)
    gltf.materials.append(g.Material(name=name, pbrMetallicRoughness=pbr, doubleSided=double_sided, extensions={"KHR_materials_unlit": {}} if unlit else {}))
    return len(gltf.materials) - 1


def _facing_out(points, faces, normals) -> _numpy.ndarray:
    """Vertex normals turned to the side the triangles face (glTF: counter-clockwise is the front).

    VTK lights both sides, so the scene's smooth normals may point inward;
    glTF viewers light the side the normal is on.
    """
    a, b, c = (points[faces[:, i]] for i in range(3))
    face = _numpy.cross(b - a, c - a)
    around = _numpy.zeros_like(points)
    for i in range(3):
        _numpy.add.at(around, faces[:, i], face)
    return _numpy.where(_numpy.sum(around * normals, axis=1, keepdims=True) < 0, -normals, normals)


def _triangles(buffer, mesh, material: int):
    """A glTF primitive of a triangulated pyvista mesh: positions, normals, indices."""
    import pygltflib as g

    faces = _numpy.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    points = _numpy.asarray(mesh.points, dtype=float)
    attributes = g.Attributes(
        POSITION=buffer.add(points, g.VEC3, g.ARRAY_BUFFER),
        NORMAL=buffer.add(_facing_out(points, faces, _numpy.asarray(mesh.point_data["Normals"], dtype=float)), g.VEC3, g.ARRAY_BUFFER),
    )
    return g.Primitive(attributes=attributes, indices=buffer.add(faces.reshape(-1).astype(_numpy.uint32), g.SCALAR, g.ELEMENT_ARRAY_BUFFER), material=material)


def _link_meshes(gltf, buffer, model) -> dict[str, int]:
    """One mesh per link, the 3D scene's shapes and colours: ``{link: mesh index}``."""
    import pygltflib as g

    from workbench.viz.scene import LINK_COLORS, link_shapes

    materials = {key: _material(gltf, f"link_{key}", color) for key, color in LINK_COLORS.items()}
    out = {}
    for link, parts in link_shapes(model).items():
        kinds = ("trunk", "trunk", "beak") if link == "trunk" else ("bone",)
        gltf.meshes.append(g.Mesh(name=link, primitives=[_triangles(buffer, part, materials[kind]) for part, kind in zip(parts, kinds)]))
        out[link] = len(gltf.meshes) - 1
    return out


def _feather_meshes(gltf, buffer, poses) -> dict[str, int]:
    """One quad mesh per feather (its segments are equal), in a segment's frame: ``{feather: mesh index}``."""
    import pygltflib as g

    from workbench.viz.scene import ROW_COLORS

    materials = {row: _material(gltf, f"feather_{row}", color, double_sided=True) for row, color in ROW_COLORS.items()}
    out = {}
    indices = buffer.add(_numpy.array([0, 2, 1, 0, 3, 2], dtype=_numpy.uint32), g.SCALAR, g.ELEMENT_ARRAY_BUFFER)  # counter-clockwise about +z
    for k, owner in enumerate(poses.feather_of):
        if owner is None or owner[1] in out:
            continue
        row, feather = owner
        outer, inner, length = poses.quads[k - len(LINKS)]
        corners = [[0.0, outer, 0.0], [length, outer, 0.0], [length, -inner, 0.0], [0.0, -inner, 0.0]]  # as FeatherGeometry.corners
        attributes = g.Attributes(
            POSITION=buffer.add(_numpy.array(corners), g.VEC3, g.ARRAY_BUFFER), NORMAL=buffer.add(_numpy.tile([0.0, 0.0, 1.0], (4, 1)), g.VEC3, g.ARRAY_BUFFER)
        )
        gltf.meshes.append(g.Mesh(name=feather, primitives=[g.Primitive(attributes=attributes, indices=indices, material=materials[row])]))
        out[feather] = len(gltf.meshes) - 1
    return out


def _path_mesh(gltf, buffer, flight, poses) -> int:
    """The desired path (if the flight has one) and the trunk's flown path, as line primitives (y up)."""
    import pygltflib as g

    from workbench.viz.scene import DESIRED_PATH_COLOR, TRAIL_COLORS

    lines = []
    if "path_samples" in flight.arrays:
        lines.append(("desired", _numpy.asarray(flight.arrays["path_samples"], dtype=float), DESIRED_PATH_COLOR))
    lines.append(("flown", poses.origin[:, 0], TRAIL_COLORS["trunk"]))
    primitives = []
    for name, points, color in lines:
        segments = _numpy.column_stack([_numpy.arange(len(points) - 1), _numpy.arange(1, len(points))]).reshape(-1).astype(_numpy.uint32)
        position = buffer.add(points @ TO_Y_UP.T, g.VEC3, g.ARRAY_BUFFER)
        material = _material(gltf, f"path_{name}", color, unlit=True)
        primitives.append(g.Primitive(attributes=g.Attributes(POSITION=position), indices=buffer.add(segments, g.SCALAR, g.ELEMENT_ARRAY_BUFFER), mode=g.LINES, material=material))
    gltf.meshes.append(g.Mesh(name="paths", primitives=primitives))
    return len(gltf.meshes) - 1


def write_glb(flight, out, rate: float | None = None) -> Path:
    """Write a flight as glTF 2.0 binary (``.glb``): the nodes, meshes and animation of the module docstring.

    Parameters
    ----------
    flight : workbench.results.Flight, or a results folder
    out : str or Path
        The file to write (its folder is created).
    rate : float, optional
        Samples per second (Hz); default :func:`export_rate`.

    Returns
    -------
    Path
        The file written.
    """
    import pygltflib as g

    flight, model, rate, times, poses = _prepare(flight, rate, include_end=True)
    R, p = poses.local()
    R[:, 0] = TO_Y_UP @ R[:, 0]  # the root: world z up -> y up; its children are relative to it
    p[:, 0] = p[:, 0] @ TO_Y_UP.T
    quaternions = _quaternions(R)
    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator=f"workbench.export ({model.name}, {rate:g} Hz)"), extensionsUsed=["KHR_materials_unlit"])
    buffer = _Buffer(gltf)
    links, feathers = _link_meshes(gltf, buffer, model), _feather_meshes(gltf, buffer, poses)
    for k, name in enumerate(poses.names):
        mesh = links.get(name) if poses.feather_of[k] is None else feathers[poses.feather_of[k][1]]
        gltf.nodes.append(g.Node(name=name, mesh=mesh, translation=p[0, k].tolist(), rotation=quaternions[0, k].tolist(), children=[]))
    for k, parent in enumerate(poses.parent):
        if parent >= 0:
            gltf.nodes[parent].children.append(k)
    for node in gltf.nodes:
        node.children = node.children or None  # glTF: a children list is never empty
    gltf.nodes.append(g.Node(name="paths", mesh=_path_mesh(gltf, buffer, flight, poses)))
    gltf.scenes = [g.Scene(name=f"{model.name} {flight.summary.get('scenario', 'flight')}", nodes=[0, len(gltf.nodes) - 1])]
    gltf.scene = 0

    animation = g.Animation(name="flight", samplers=[], channels=[])
    clock = buffer.add(times - times[0], g.SCALAR)
    for k in range(len(poses.names)):
        tracks = [("rotation", quaternions[:, k], g.VEC4)]
        if k == 0 or _numpy.ptp(p[:, k], axis=0).max() > 1e-9:  # the trunk moves; other offsets are fixed
            tracks.append(("translation", p[:, k], g.VEC3))
        for path, values, kind in tracks:
            animation.samplers.append(g.AnimationSampler(input=clock, output=buffer.add(values, kind), interpolation="LINEAR"))
            animation.channels.append(g.AnimationChannel(sampler=len(animation.samplers) - 1, target=g.AnimationChannelTarget(node=k, path=path)))
    gltf.animations = [animation]
    gltf.buffers = [g.Buffer(byteLength=len(buffer.blob))]
    gltf.set_binary_blob(bytes(buffer.blob))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    gltf.save_binary(str(out))
    return out


# --- BVH ----------------------------------------------------------------------------------

#: Euler order (the CHANNELS line) of the root: heading, pitch, bank in the y-up axes.
ROOT_ORDER = "YZX"


def euler_order(skeleton, link: str) -> str:
    """A BVH joint's Euler order: the axes (y up) of the revolute joints between its parent link and it, in tree order, then the rest."""
    parents = link_parents(skeleton)
    if parents[link] is None:
        return ROOT_ORDER
    bodies, i, stop = skeleton.tree.bodies, skeleton.links[link], skeleton.links[parents[link]]
    axes = []
    while i != stop:
        axes.insert(0, "XYZ"[int(_numpy.argmax(_numpy.abs(TO_Y_UP @ _numpy.asarray(bodies[i].axis, dtype=float))))])
        i = bodies[i].parent
    order = "".join(dict.fromkeys(axes))
    return order + "".join(a for a in "XYZ" if a not in order)


def _continuous_euler(angles) -> _numpy.ndarray:
    """Tait-Bryan angles (n, 3), rad, made continuous: per frame the solution ``(a, b, c)`` or ``(a + π, π - b, c + π)``
    nearer the frame before, each angle shifted by whole turns toward it."""
    out = _numpy.array(angles, dtype=float)
    turn = 2.0 * math.pi
    for k in range(1, len(out)):
        a, b, c = out[k]
        best = None
        for candidate in (_numpy.array([a, b, c]), _numpy.array([a + math.pi, math.pi - b, c + math.pi])):
            candidate = candidate + turn * _numpy.round((out[k - 1] - candidate) / turn)
            distance = float(_numpy.abs(candidate - out[k - 1]).sum())
            if best is None or distance < best[0]:
                best = (distance, candidate)
        out[k] = best[1]
    return out


def _bvh_hierarchy(model, parents) -> list[str]:
    """The HIERARCHY section: offsets (the rest pose, every joint angle 0, y up, m) and channels."""
    skeleton = model.skeleton
    rest = skeleton.link_poses(skeleton.configuration(_numpy.zeros(15)))
    children = {n: [c for c in LINKS if parents[c] == n] for n in LINKS}
    fmt = lambda v: " ".join(f"{x:.9f}" for x in TO_Y_UP @ _numpy.asarray(v, dtype=float))  # noqa: E731
    lines = []

    def joint(name, depth):
        pad = "  " * depth
        parent = parents[name]
        offset = rest[name].origin - (rest[parent].origin if parent else rest[name].origin)
        lines.append(f"{pad}{'JOINT' if parent else 'ROOT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {fmt(offset)}")
        order = euler_order(skeleton, name)
        rotations = " ".join(f"{axis}rotation" for axis in order)
        lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {rotations}" if parent is None else f"{pad}  CHANNELS 3 {rotations}")
        for child in children[name]:
            joint(child, depth + 1)
        if not children[name]:  # the bone's end: the hand's and the tail's tips
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {fmt(skeleton.lengths[name] * _numpy.array(BONE_AXES[name]))}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint("trunk", 0)
    return lines


def _depth_first(parents) -> list[str]:
    out = []

    def visit(name):
        out.append(name)
        for child in (c for c in LINKS if parents[c] == name):
            visit(child)

    visit("trunk")
    return out


def write_bvh(flight, out, rate: float | None = None) -> Path:
    """Write a flight's 11 links as BVH (``.bvh``): the hierarchy, axes, units and Euler orders of the module docstring.

    Parameters as for :func:`write_glb`; frame time ``1 / rate``.
    """
    from scipy.spatial.transform import Rotation

    flight, model, rate, times, poses = _prepare(flight, rate, include_end=False, with_feathers=False)
    parents = link_parents(model.skeleton)
    R, p = poses.local()
    columns = []
    for name in _depth_first(parents):
        k = LINKS.index(name)
        rotation = TO_Y_UP @ R[:, k] @ TO_Y_UP.T  # the same rotation in the y-up axes of the whole file
        with warnings.catch_warnings():  # at gimbal lock scipy picks one of the equivalent solutions, and says so
            warnings.simplefilter("ignore", UserWarning)
            angles = _continuous_euler(Rotation.from_matrix(rotation).as_euler(euler_order(model.skeleton, name)))
        if parents[name] is None:
            columns.append(p[:, k] @ TO_Y_UP.T)
        columns.append(_numpy.degrees(angles))
    motion = _numpy.concatenate(columns, axis=1)
    lines = ["HIERARCHY", *_bvh_hierarchy(model, parents), "MOTION", f"Frames: {len(times)}", f"Frame Time: {1.0 / rate:.12g}"]
    lines += [" ".join(f"{v:.9f}" for v in row) for row in motion]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return out


# --- the command --------------------------------------------------------------------------


def export_flight(source, format: str, out=None, rate: float | None = None) -> tuple[Path, str]:
    """``workbench export``: write ``source``'s flight as ``format`` (:data:`FORMATS`); returns the file and a line saying what it holds.

    ``out`` defaults to ``flight.glb`` / ``flight.bvh`` in the results folder.
    Raises :class:`ParameterError` for an unknown format, a bad rate or a
    folder that is not a flight's.
    """
    if format not in FORMATS:
        raise ParameterError("--format", format, f"one of {', '.join(FORMATS)}")
    rate = export_rate(source, rate) if rate is not None else None  # checked before the folder is read
    flight = _flight(source)
    _model(flight)  # the flight's arrays checked before anything is measured on them
    rate = export_rate(flight, rate)
    if out is None:
        if not isinstance(source, (str, Path)):
            raise ParameterError("out", None, "a file to write (the flight is not a results folder)")
        out = Path(source) / f"flight.{format}"
    path = (write_glb if format == "glb" else write_bvh)(flight, out, rate)
    beat = _shortest_beat(flight)
    per_beat = f", {rate * beat:.1f} samples per its shortest wingbeat ({beat * 1000:.0f} ms)" if beat else ""
    few = beat is not None and rate * beat < SAMPLES_PER_BEAT - 1e-9
    capped = (" (the saved states' rate: the wing's motion within a beat is coarser than that)" if abs(rate - saved_rate(flight)) < 1e-6 * rate else f" (fewer than {SAMPLES_PER_BEAT})") if few else ""
    duration = float(flight.times[-1] - flight.times[0])
    return path, f"{format.upper()} of {flight.bird}'s {duration:.2f} s flight at {rate:g} Hz{per_beat}{capped}; y up, metres"
