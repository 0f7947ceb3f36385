"""The bird in 3D with pyvista: links, bent and twisted feathers, wing-tip trails (§4, Figure 9).

One call per picture, as in a lesson cell::

    from workbench import simulate, viz
    sim = simulate.build("raven", mode="numpy")
    viz.render_bird(sim, sim.initial_state(), "raven.png")          # a still (PNG)
    traj = sim.simulate(sim.bird.default_wingbeat())
    viz.animate_flight(sim, traj, "raven.mp4", slowdown=4)           # MP4 or GIF by suffix
    viz.interactive(sim, traj.states[-1])                            # JupyterLab: rotatable with trame, else a PNG saying why

What is drawn
-------------
* The **links** of :meth:`workbench.skeleton.Skeleton.link_poses`: each
  wing and tail link as a tube along its bone, of the link's mass and length
  at the density of water (so a heavy link looks thick); the trunk as an
  ellipsoid of its length and mass, with a head and a beak in front. Head and
  beak are drawing only: the model has no such links.
* The **feathers** of :meth:`workbench.feathers.FeatherModel.geometry`: every
  vane segment as a quad, in world coordinates, with the first-order bend of
  each segment and the twist of each primary already in the corners (§4,
  Figure 3). Coloured by row (primaries darkest), by each segment's bend
  angle, or by a per-segment load.
* **Trails** (Figure 9: "the color lines represent the wing tip trajectories
  over time"): the wing tip, the (bent) tip of the primary that reaches
  farthest from the shoulder with the wing spread (the neutral pose), and
  the trunk's centre of mass, as coloured lines that grow as the animation
  plays.

Rendering is off-screen (VTK through EGL on a machine without a display;
Debian's ``libegl1 libegl-mesa0 libgl1-mesa-dri``, installed by
``scripts/install-system.sh``). MP4 goes through imageio-ffmpeg's bundled
ffmpeg, GIF through imageio and Pillow: nothing is downloaded at run time.

``bird`` arguments take a :class:`workbench.simulate.Simulator` (its skeleton
and feathers), a :class:`workbench.skeleton.Skeleton`, a
:class:`workbench.birds.Bird`, a bundled bird name or a bird file path.
``state`` arguments take a simulator state ``x`` (layout in
:mod:`workbench.simulate`) or only the tree's configuration ``q`` (21,), the
tail then at its most closed and the feathers unloaded.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from functools import lru_cache
from pathlib import Path
from typing import Mapping

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.model import BirdModel, bird_model
from workbench.spatial import rotation_matrices

__all__ = [
    "ROW_COLORS",
    "TRAIL_COLORS",
    "LINK_COLORS",
    "DESIRED_PATH_COLOR",
    "VIEWS",
    "COLOR_MODES",
    "bird_meshes",
    "link_shapes",
    "bird_scene",
    "render_bird",
    "wingtip_paths",
    "animate_flight",
    "interactive_backend",
    "interactive",
    "show_animation",
]

#: Feather colours per row: dark flight feathers, lighter tail (an eagle-ish brown).
ROW_COLORS: Mapping[str, str] = {"primaries": "#2b2118", "secondaries": "#5b3f2a", "rectrices": "#7a5634"}

#: Trail colours: left wing tip warm, right wing tip cool, the trunk's path dark.
TRAIL_COLORS: Mapping[str, str] = {"wingtip_left": "#e8491d", "wingtip_right": "#1f6fd6", "trunk": "#303030"}

_TRUNK_COLOR = "#6e4b2e"
_BONE_COLOR = "#d8c7a8"
_BEAK_COLOR = "#e0a526"
_SKY = ("#f4f7fb", "#8fb8e0")  # bottom, top of the background gradient

#: The links' colours: the trunk (and head), the beak, every wing and tail bone (for other renderers: workbench.export).
LINK_COLORS: Mapping[str, str] = {"trunk": _TRUNK_COLOR, "beak": _BEAK_COLOR, "bone": _BONE_COLOR}

#: Camera directions (from the bird toward the camera) in the bird's heading
#: frame: forward, left, up.
VIEWS: Mapping[str, tuple[float, float, float]] = {
    "three_quarter": (-0.55, 0.75, 0.62),
    "side": (0.0, 1.0, 0.12),
    "top": (-0.05, 0.0, 1.0),
    "front": (1.0, 0.25, 0.35),
    "behind": (-1.0, 0.3, 0.45),
}

#: ``color_by`` choices: row colours, segment bend angle (deg), or a given per-segment load.
COLOR_MODES = ("row", "bend", "load")

_WATER_DENSITY = 1000.0  # kg/m³, for drawing the links' thickness

#: Camera distance over the bird's reach that just holds it in a 30° view angle: 1 / sin(15°).
_FIT = 1.0 / math.sin(math.radians(15.0))


# --- the bird's models and states -----------------------------------------------------


def _models(bird) -> BirdModel:
    """The bird, skeleton and feathers of a Simulator, BirdModel, Skeleton, Bird, bundled name or path (:mod:`workbench.model`)."""
    from workbench.feathers import build_feathers
    from workbench.simulate import Simulator
    from workbench.skeleton import Skeleton

    if isinstance(bird, Simulator):
        return bird.model
    if isinstance(bird, Skeleton):
        return BirdModel(bird.bird, bird, build_feathers(bird.bird, bird))
    try:
        return bird_model(bird)
    except ParameterError:
        raise ParameterError("bird", bird, "a Simulator, BirdModel, Skeleton, Bird, bundled bird name or bird file path") from None


def _split_state(models: BirdModel, state, name: str = "state"):
    """``(q (21,), tail_spread, feather_state (n_f,))`` of a full state ``x`` or a configuration ``q``."""
    from workbench.wingbeat import CONTROLLED_DOFS

    x = _numpy.asarray(state, dtype=float)
    nq = models.skeleton.nq
    if x.ndim != 1 or x.size not in (models.n_x, nq):
        raise ParameterError(f"{name}.shape", x.shape, f"a simulator state ({models.n_x},) or a configuration q ({nq},) of {models.skeleton.bird.name}")
    if not _numpy.all(_numpy.isfinite(x)):
        raise ParameterError(f"{name}[{int(_numpy.flatnonzero(~_numpy.isfinite(x))[0])}]", "non-finite", "a finite state")
    if x.size == nq:
        closed = float(models.skeleton.q_lo[CONTROLLED_DOFS.index("tail_spread")])
        return x, closed, models.feathers.initial_state()
    q, _, spread, feathers = models.layout.split(x)
    return q, float(spread), feathers


# --- meshes ----------------------------------------------------------------------------


def _pv():
    """pyvista, set up for drawing without a display."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        # No X server: ask VTK for its EGL window straight away instead of
        # trying X first (which fails with a logged warning, then falls back).
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista

    return pyvista


def _transform(points, rotation, origin):
    return _numpy.asarray(points) @ _numpy.asarray(rotation, dtype=float).T + _numpy.asarray(origin, dtype=float)


@lru_cache(maxsize=16)
def _local_shapes(models: BirdModel):
    """Link meshes in their own frames (built once per bird): ``{link: PolyData}``; the trunk includes head and beak."""
    from workbench.skeleton import BONE_AXES, LINKS

    pv = _pv()
    bird = models.skeleton.bird
    sk = bird.skeleton
    shapes = {}
    # Trunk: an ellipsoid of the trunk's length holding its mass at water density.
    a = 0.5 * sk.trunk.length
    bc = sk.trunk.mass / _WATER_DENSITY / (4.0 / 3.0 * math.pi * a)
    b, c = 1.1 * math.sqrt(bc), 0.9 * math.sqrt(bc)
    trunk = pv.ParametricEllipsoid(a, b, c, u_res=40, v_res=30, w_res=20)
    head_r = 0.75 * c
    head = pv.Sphere(radius=head_r, center=(a + 0.35 * head_r, 0.0, 0.45 * c), theta_resolution=24, phi_resolution=16)
    beak = pv.Cone(center=(a + 1.55 * head_r, 0.0, 0.3 * c), direction=(1.0, 0.0, -0.35), height=1.1 * head_r, radius=0.38 * head_r, resolution=20)
    shapes["trunk"] = (trunk.extract_surface(algorithm=None).triangulate(), head.triangulate(), beak.triangulate())
    for link in LINKS[1:]:
        length = models.skeleton.lengths[link]
        mass = models.skeleton.tree.bodies[models.skeleton.links[link]].mass
        radius = math.sqrt(mass / (_WATER_DENSITY * math.pi * length))
        bone = _numpy.array(BONE_AXES[link])
        tube = pv.Cylinder(center=0.5 * length * bone, direction=bone, radius=radius, height=length, resolution=16, capping=True)
        cap = pv.Sphere(radius=radius, center=length * bone, theta_resolution=12, phi_resolution=8)  # a round joint
        shapes[link] = (tube.triangulate().merge(cap.triangulate()),)
    # Smooth point normals computed once here and rotated with each pose:
    # pyvista's smooth_shading would copy the mesh and break in-place updates.
    return {link: tuple(part.compute_normals(cell_normals=False, split_vertices=False, auto_orient_normals=True) for part in parts) for link, parts in shapes.items()}


def link_shapes(bird) -> dict[str, tuple]:
    """Each link's meshes in its own frame, as :func:`bird_meshes` places them: ``{link: (PolyData, ...)}``.

    Triangulated, with smooth point normals (``point_data["Normals"]``); the
    trunk's are ``(trunk, head, beak)``. For other renderers (:mod:`workbench.export`).
    """
    return _local_shapes(_models(bird))


def _segment_bends(models: BirdModel, feather_state) -> dict[str, _numpy.ndarray]:
    """Each vane segment's own bend angle θ_j (deg) per group (F, K), from the feather state's names (§4)."""
    index = _bend_index(models)
    x = _numpy.degrees(_numpy.asarray(feather_state, dtype=float))
    return {group: x[idx] for group, idx in index.items()}


@lru_cache(maxsize=16)
def _bend_index(models: BirdModel) -> dict[str, _numpy.ndarray]:
    """Per group, the feather-state index of each segment's bend (F, K), read from ``state_names``."""
    from workbench.feathers import ROW_LABELS

    labels = {label: row for row, label in ROW_LABELS.items()}
    pattern = re.compile(r"(\w+?)_(\d+)_(left|right)\.bend_(\d+)$")
    entries: dict[str, dict[tuple[int, int], int]] = {}
    for i, name in enumerate(models.feathers.state_names):
        match = pattern.match(name)
        if match:
            label, feather, side, segment = match.groups()
            entries.setdefault(f"{labels[label]}_{side}", {})[(int(feather) - 1, int(segment) - 1)] = i
    index = {}
    for group, cells in entries.items():
        shape = tuple(max(k[d] for k in cells) + 1 for d in (0, 1))
        table = _numpy.zeros(shape, dtype=int)
        for (f, j), i in cells.items():
            table[f, j] = i
        index[group] = table
    return index


def _quads(corners) -> tuple[_numpy.ndarray, _numpy.ndarray]:
    """Points (F K 4, 3) and VTK faces of the quads of one group's (F, K, 4, 3) corners."""
    points = _numpy.asarray(corners, dtype=float).reshape(-1, 3)
    n = points.shape[0] // 4
    faces = _numpy.column_stack([_numpy.full(n, 4), _numpy.arange(4 * n).reshape(n, 4)]).ravel()
    return points, faces


def _group_values(group, shape, color_by, bends, loads):
    """Per-segment scalars (F, K) of one group for ``color_by`` "bend" or "load"; None for "row"."""
    if color_by == "bend":
        return bends[group]
    if color_by == "load":
        value = loads.get(group)
        if hasattr(value, "lift") and hasattr(value, "drag"):  # FeatherModel.segment_loads: the segment's whole force
            value = _numpy.asarray(value.lift) + _numpy.asarray(value.drag)
        value = None if value is None else _numpy.asarray(value, dtype=float)
        if value is None or value.shape[:2] != shape:
            raise ParameterError(f"loads[{group!r}]", None if value is None else value.shape, f"per-segment loads of shape {shape} or {shape + (3,)}")
        return _numpy.linalg.norm(value, axis=-1) if value.ndim == 3 else value
    return None


def bird_meshes(bird, state, *, color_by: str = "row", loads=None) -> dict[str, object]:
    """The bird at one state as pyvista meshes in world coordinates (§4).

    Parameters
    ----------
    bird : Simulator, Skeleton, Bird, bundled name or bird file path
    state : (n_x,) or (21,)
        A simulator state, or a configuration ``q`` (see the module docstring).
    color_by : {"row", "bend", "load"}
        ``"bend"`` puts each segment's own bend angle θ_j (deg, positive =
        dorsal) in the feathers' ``"value"`` cell data; ``"load"`` the
        magnitude of ``loads``.
    loads : mapping group -> (F, K) or (F, K, 3), optional
        Per-segment loads (e.g. N) keyed like ``FeatherGeometry.corners``
        (``"primaries_left"``, ..., ``"rectrices_right"``); vectors are
        coloured by their norm. :meth:`workbench.feathers.FeatherModel.segment_loads`
        may be passed as it is: each segment then shows ``|lift + drag|`` (N).
        Needed for ``color_by="load"``.

    Returns
    -------
    dict
        ``"trunk"``, ``"head"``, ``"beak"``, one entry per other link
        (:data:`workbench.skeleton.LINKS`), and one per feather group
        (``"primaries_left"``, ...) with the cell data ``"row"`` and, unless
        ``color_by="row"``, ``"value"``.
    """
    pv = _pv()
    if color_by not in COLOR_MODES:
        raise ParameterError("color_by", color_by, f"one of {COLOR_MODES}")
    if color_by == "load" and not isinstance(loads, Mapping):
        raise ParameterError("loads", loads, 'a mapping group -> per-segment loads (F, K) or (F, K, 3) for color_by="load"')
    models = _models(bird)
    q, spread, feather_state = _split_state(models, state)
    meshes = {}
    poses = models.skeleton.link_poses(q)
    for link, parts in _local_shapes(models).items():
        pose = poses[link]
        names = ("trunk", "head", "beak") if link == "trunk" else (link,)
        for name, part in zip(names, parts):
            mesh = part.copy()
            mesh.points = _transform(part.points, pose.rotation, pose.origin)
            mesh.point_data["Normals"] = _transform(part.point_data["Normals"], pose.rotation, (0.0, 0.0, 0.0))
            mesh.point_data.active_normals_name = "Normals"
            meshes[name] = mesh
    geometry = models.feathers.geometry(q, spread, feather_state)
    bends = _segment_bends(models, feather_state) if color_by == "bend" else None
    for group, corners in geometry.corners.items():
        points, faces = _quads(corners)
        mesh = pv.PolyData(points, faces)
        row = group.rsplit("_", 1)[0]
        mesh.cell_data["row"] = _numpy.full(mesh.n_cells, list(ROW_COLORS).index(row))
        values = _group_values(group, corners.shape[:2], color_by, bends, loads)
        if values is not None:
            mesh.cell_data["value"] = _numpy.asarray(values, dtype=float).reshape(-1)
        meshes[group] = mesh
    return meshes


# --- one still -----------------------------------------------------------------------------


def _heading_frame(forward) -> _numpy.ndarray:
    """Columns forward, left, up of a heading: ``forward`` projected on the ground (+x if vertical)."""
    forward = _numpy.array(forward, dtype=float)
    forward[2] = 0.0
    norm = _numpy.linalg.norm(forward)
    forward = forward / norm if norm > 1e-6 else _numpy.array([1.0, 0.0, 0.0])
    up = _numpy.array([0.0, 0.0, 1.0])
    return _numpy.column_stack([forward, _numpy.cross(up, forward), up])


def _view_direction(view, heading) -> _numpy.ndarray:
    if isinstance(view, str):
        if view not in VIEWS:
            raise ParameterError("view", view, f"one of {tuple(VIEWS)} or a direction (3,) in the bird's heading frame")
        view = VIEWS[view]
    d = _numpy.asarray(view, dtype=float).reshape(-1)
    if d.size != 3 or not _numpy.all(_numpy.isfinite(d)) or _numpy.linalg.norm(d) == 0:
        raise ParameterError("view", view, "a non-zero direction (3,) in the bird's heading frame (forward, left, up)")
    return heading @ (d / _numpy.linalg.norm(d))


def _reach(models: BirdModel) -> float:
    """Half the bird's largest extent in its reference pose (spread wings), m: sets the camera distance."""
    from workbench.skeleton import neutral_state

    q, _, spread = neutral_state(models.skeleton)
    g = models.feathers.geometry(q, spread, models.feathers.initial_state())
    points = _numpy.concatenate([c.reshape(-1, 3) for c in g.corners.values()])
    return 0.5 * float(_numpy.max(points.max(axis=0) - points.min(axis=0)))


def _check_window(window_size):
    try:
        w, h = (int(s) for s in window_size)
    except (TypeError, ValueError):
        raise ParameterError("window_size", window_size, "(width, height) in pixels") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ParameterError("window_size", window_size, "(width, height) between 16 and 8192 pixels")
    return w, h


def _new_plotter(window_size, off_screen=True):
    pv = _pv()
    plotter = pv.Plotter(off_screen=off_screen, window_size=list(_check_window(window_size)))
    plotter.set_background(_SKY[0], top=_SKY[1])
    return plotter


def _add_bird(plotter, meshes, color_by, clim=None, scalar_title=None):
    """Add the meshes of :func:`bird_meshes` to a plotter: ``{name: actor}``."""
    actors = {}
    for name, mesh in meshes.items():
        if name in ("trunk", "head"):
            actors[name] = plotter.add_mesh(mesh, color=_TRUNK_COLOR, specular=0.15)
        elif name == "beak":
            actors[name] = plotter.add_mesh(mesh, color=_BEAK_COLOR, specular=0.3)
        elif name in ROW_COLORS or name.rsplit("_", 1)[0] in ROW_COLORS:
            style = {"show_edges": True, "edge_color": "#120c07", "line_width": 0.6, "specular": 0.1, "lighting": True}
            if color_by == "row":
                actors[name] = plotter.add_mesh(mesh, color=ROW_COLORS[name.rsplit("_", 1)[0]], **style)
            else:
                bar = {"title": scalar_title, "vertical": True, "position_x": 0.86, "position_y": 0.2, "height": 0.6, "color": "black"}
                first = not any(n.rsplit("_", 1)[0] in ROW_COLORS for n in actors)
                cmap = "coolwarm" if color_by == "bend" else "inferno"
                actors[name] = plotter.add_mesh(
                    mesh, scalars="value", preference="cell", cmap=cmap, clim=clim, show_scalar_bar=first, scalar_bar_args=bar, **style
                )
        else:
            actors[name] = plotter.add_mesh(mesh, color=_BONE_COLOR, specular=0.2)
    return actors


def _color_limits(meshes, color_by):
    if color_by == "row":
        return None
    values = _numpy.concatenate([m.cell_data["value"] for n, m in meshes.items() if "value" in m.cell_data.keys()])
    if color_by == "bend":
        top = max(float(_numpy.abs(values).max()), 1e-3)
        return (-top, top)
    return (0.0, max(float(values.max()), 1e-12))


def _place_camera(plotter, focus, direction, distance):
    plotter.camera.focal_point = tuple(focus)
    plotter.camera.position = tuple(_numpy.asarray(focus) + distance * direction)
    plotter.camera.up = (0.0, 0.0, 1.0)
    plotter.camera.view_angle = 30.0
    plotter.renderer.reset_camera_clipping_range()


def bird_scene(
    bird,
    state,
    *,
    plotter=None,
    color_by: str = "row",
    loads=None,
    view="three_quarter",
    zoom: float = 1.2,
    window_size=(1024, 768),
    label: str | None = None,
    off_screen: bool = True,
):
    """A pyvista Plotter showing the bird at one state, the camera on the bird (§4).

    Parameters
    ----------
    bird : Simulator, Skeleton, Bird, bundled name or bird file path
    state : (n_x,) or (21,)
        See :func:`bird_meshes`.
    plotter : pyvista.Plotter, optional
        Draw into this one (no background or camera change); default a new
        off-screen plotter of ``window_size``.
    color_by, loads
        See :func:`bird_meshes`; "bend" and "load" add a colour bar.
    view : str or (3,)
        A name of :data:`VIEWS` or a direction toward the camera in the
        bird's heading frame (forward, left, up).
    zoom : float
        Magnification of the view that just holds the bird's bounding
        sphere; > 1 brings the camera closer.
    label : str, optional
        Text in the upper left corner; default the bird's name.
    off_screen : bool
        False for an on-screen or notebook plotter (:func:`interactive`).

    Returns
    -------
    pyvista.Plotter
    """
    if not (isinstance(zoom, (int, float)) and math.isfinite(zoom) and zoom > 0):
        raise ParameterError("zoom", zoom, "a positive number")
    models = _models(bird)
    meshes = bird_meshes(models, state, color_by=color_by, loads=loads)
    q, _, _ = _split_state(models, state)
    heading = _heading_frame(models.skeleton.link_poses(q)["trunk"].rotation[:, 0])
    direction = _view_direction(view, heading)
    own = plotter is None
    if own:
        plotter = _new_plotter(window_size, off_screen)
    title = {"bend": "segment bend (deg)", "load": "segment load (N)"}.get(color_by)
    _add_bird(plotter, meshes, color_by, _color_limits(meshes, color_by), title)
    if own:
        plotter.add_text(models.skeleton.bird.name if label is None else label, position="upper_left", font_size=12, color="black")
        # Fit the bird's bounding sphere from the chosen direction, then zoom.
        _place_camera(plotter, q[:3], direction, 1.0)
        plotter.reset_camera()
        plotter.camera.zoom(zoom)
        plotter.enable_anti_aliasing("ssaa")
    return plotter


def render_bird(bird, state, path, **options) -> Path:
    """Render the bird at one state off-screen to a PNG file (§4).

    Parameters
    ----------
    bird, state
        See :func:`bird_scene`.
    path : str or Path
        A ``.png`` file; its folder is created.
    **options
        Of :func:`bird_scene`: ``color_by``, ``loads``, ``view``, ``zoom``,
        ``window_size``, ``label``.

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ParameterError("path", str(path), "a file name ending in .png")
    plotter = bird_scene(bird, state, **options)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        plotter.screenshot(str(path))
    finally:
        plotter.close()
    return path


# --- trails and animation ----------------------------------------------------------------------


def _trajectory_arrays(models: BirdModel, trajectory):
    times = _numpy.asarray(getattr(trajectory, "times", None), dtype=float)
    states = _numpy.asarray(getattr(trajectory, "states", None), dtype=float)
    if times.ndim != 1 or states.ndim != 2 or states.shape != (times.size, models.n_x) or times.size == 0:
        shape = getattr(states, "shape", None)
        raise ParameterError("trajectory.states.shape", shape, f"(n, {models.n_x}) states of {models.skeleton.bird.name} with n times, n >= 1")
    return times, states


def wingtip_paths(bird, trajectory, every: int = 1) -> dict[str, _numpy.ndarray]:
    """The paths of the wing tips and of the trunk over a rollout (Figure 9's coloured lines).

    The wing tip is the (bent) tip of the primary that reaches farthest from
    the shoulder with the wing spread (:func:`workbench.skeleton.neutral_state`),
    the same feather all along the path (mirror images on the two wings).

    Parameters
    ----------
    bird : Simulator, Skeleton, Bird, bundled name or bird file path
    trajectory : workbench.simulate.Trajectory
        Or any object with ``times`` (n,) and ``states`` (n, n_x).
    every : int
        Take every ``every``-th state (the last one is always included).

    Returns
    -------
    dict
        ``"times"`` (m,), s, and ``"wingtip_left"``, ``"wingtip_right"``,
        ``"trunk"`` (m, 3), world, m.
    """
    if not (isinstance(every, (int, _numpy.integer)) and every >= 1):
        raise ParameterError("every", every, "a positive whole number of steps")
    models = _models(bird)
    times, states = _trajectory_arrays(models, trajectory)
    rows = _sample(times.size, int(every), include_last=True)
    tip = _wingtip_index(models)
    left, right = [], []
    for k in rows:
        q, spread, feather_state = _split_state(models, states[k], f"trajectory.states[{k}]")
        tips = models.feathers.geometry(q, spread, feather_state).tips
        left.append(tips["primaries_left"][tip])
        right.append(tips["primaries_right"][tip])
    return {"times": times[rows], "wingtip_left": _numpy.array(left), "wingtip_right": _numpy.array(right), "trunk": states[rows, :3].copy()}


@lru_cache(maxsize=16)
def _wingtip_index(models: BirdModel) -> int:
    """The primary whose tip lies farthest from the shoulder in the neutral pose (wings spread): the wing tip."""
    from workbench.skeleton import neutral_state

    q, _, spread = neutral_state(models.skeleton)
    tips = models.feathers.geometry(q, spread, models.feathers.initial_state()).tips["primaries_left"]
    shoulder = models.skeleton.link_poses(q)["upper_arm_left"].origin
    return int(_numpy.argmax(_numpy.linalg.norm(tips - shoulder, axis=1)))


def _sample(n: int, every: int, include_last: bool) -> _numpy.ndarray:
    rows = _numpy.arange(0, n, every)
    if include_last and rows[-1] != n - 1:
        rows = _numpy.append(rows, n - 1)
    return rows


def _smoothed(values, window: int):
    """Centred moving average along axis 0 (edges use the shorter window): a camera that does not bob with each beat."""
    values = _numpy.asarray(values, dtype=float)
    if window <= 1 or values.shape[0] < 3:
        return values.copy()
    half = window // 2
    padded = _numpy.concatenate([_numpy.repeat(values[:1], half, 0), values, _numpy.repeat(values[-1:], half, 0)])
    kernel = _numpy.ones(2 * half + 1) / (2 * half + 1)
    return _numpy.stack([_numpy.convolve(padded[:, i], kernel, mode="valid") for i in range(values.shape[1])], axis=1)


def _ground(pv, points, reach):
    """A wireframe ground grid under the whole flight: a cue for motion and altitude."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    spacing = 2.0 * reach
    margin = 6.0 * reach
    size_x = (hi[0] - lo[0]) + 2 * margin
    size_y = (hi[1] - lo[1]) + 2 * margin
    center = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2] - 1.5 * reach)
    return pv.Plane(center=center, direction=(0, 0, 1), i_size=size_x, j_size=size_y, i_resolution=max(1, int(size_x / spacing)), j_resolution=max(1, int(size_y / spacing)))


def _writer_open(plotter, path: Path, fps: float):
    if path.suffix.lower() == ".mp4":
        # macro_block_size=16 (imageio's default) wants window sides that are multiples of 16: checked by the caller.
        plotter.open_movie(str(path), framerate=fps, quality=7)
    else:
        plotter.open_gif(str(path), fps=fps, loop=0, palettesize=128)


def animate_flight(
    bird,
    trajectory,
    path,
    *,
    fps: float = 30.0,
    every: int | None = None,
    slowdown: float = 1.0,
    trails=True,
    view="three_quarter",
    zoom: float = 0.9,
    window_size=(960, 544),
    color_by: str = "row",
    label: str | None = None,
    desired_path=None,
) -> Path:
    """Write an animation of a rollout, MP4 or GIF by the file's suffix, with growing wing-tip trails (Figure 9).

    Frames show the states ``0, every, 2 every, ...`` of the trajectory (the
    last state is not added when it falls between frames): ``ceil(n /
    every)`` frames for ``n`` states (a GIF writer merges identical
    consecutive frames into one longer frame). The camera follows the trunk's path,
    smoothed over one default wingbeat so the bird's bob within a beat stays
    visible, from ``view`` relative to the (smoothed) heading; the distance
    is fixed, so the bird keeps its size. A ground grid under the whole
    flight shows the motion and the altitude.

    Parameters
    ----------
    bird : Simulator, Skeleton, Bird, bundled name or bird file path
    trajectory : workbench.simulate.Trajectory
        Or any object with ``times`` (n,) and ``states`` (n, n_x).
    path : str or Path
        ``.mp4`` (H.264 through imageio-ffmpeg) or ``.gif``; its folder is created.
    fps : float
        Frames per second of the file.
    every : int, optional
        Simulation steps per frame; default the value that plays the flight
        ``slowdown`` times slower than real time at ``fps``.
    slowdown : float
        Playback slower than real time by this factor (used when ``every`` is None).
    trails : bool or dict
        Draw the wing tips' and the trunk's paths up to each frame
        (:data:`TRAIL_COLORS`); a dict is :func:`wingtip_paths` of this
        trajectory, computed once by the caller (default: at most about
        600 points per path).
    view, zoom, color_by, label
        As for :func:`bird_scene` (``color_by`` "row" or "bend"); ``label``
        defaults to the bird's name, and the time is appended on each frame.
    window_size : (int, int)
        Pixels; for MP4 both must be multiples of 16.
    desired_path : FlightPath or array_like (m, 3), optional
        The path the flight should follow (``workbench.path.FlightPath``, or
        its points, m): drawn whole from the first frame as a thin dashed
        line, like the dashed ``p(s)`` of the flight plots.

    Returns
    -------
    Path
        The file written.
    """
    pv = _pv()
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ParameterError("path", str(path), "a file name ending in .mp4 or .gif")
    w, h = _check_window(window_size)
    if suffix == ".mp4" and (w % 16 or h % 16):
        raise ParameterError("window_size", window_size, "for MP4, a width and height that are multiples of 16")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 120):
        raise ParameterError("fps", fps, "frames per second in (0, 120]")
    if not (isinstance(slowdown, (int, float)) and math.isfinite(slowdown) and slowdown > 0):
        raise ParameterError("slowdown", slowdown, "a positive factor")
    if color_by not in ("row", "bend"):
        raise ParameterError("color_by", color_by, '"row" or "bend" for an animation')
    models = _models(bird)
    times, states = _trajectory_arrays(models, trajectory)
    dt = float(_numpy.median(_numpy.diff(times))) if times.size > 1 else 1.0
    if every is None:
        every = max(1, int(round(1.0 / (fps * slowdown * dt))))
    if not (isinstance(every, (int, _numpy.integer)) and every >= 1):
        raise ParameterError("every", every, "a positive whole number of steps per frame")
    frames = _sample(times.size, int(every), include_last=False)
    for k in frames:  # check every drawn state before opening the file
        _split_state(models, states[k], f"trajectory.states[{k}]")

    reach = _reach(models)
    beat_steps = max(1, int(round(float(models.skeleton.bird.default_wingbeat().duration) / dt)))
    focus = _smoothed(states[:, :3], beat_steps)
    headings = _path_headings(focus, rotation_matrices(models.layout.quaternion(states[0]))[:, 0])
    paths = _trail_paths(models, trajectory, trails)
    desired = None if desired_path is None else _dashed_path(pv, desired_path, reach)

    plotter = _new_plotter((w, h))
    name = models.skeleton.bird.name if label is None else label
    try:
        first = bird_meshes(models, states[frames[0]], color_by=color_by)
        clim = None
        if color_by == "bend":
            top = max(float(_numpy.abs(_numpy.degrees(models.layout.feather_states(states[frames]))).max()), 1e-3)
            clim = (-top, top)
        actors = _add_bird(plotter, first, color_by, clim, "segment bend (deg)")
        meshes = {n: a.mapper.dataset for n, a in actors.items()}
        plotter.add_mesh(_ground(pv, states[:, :3], reach), style="wireframe", color="#7d8a96", line_width=1, lighting=False)
        if desired is not None:
            plotter.add_mesh(desired, color=_DESIRED_PATH_COLOR, line_width=2, lighting=False)
        trail_meshes = {}
        if paths is not None:
            for key, color in TRAIL_COLORS.items():
                trail_meshes[key] = pv.PolyData(paths[key][:1].copy())
                plotter.add_mesh(trail_meshes[key], color=color, line_width=4 if key != "trunk" else 3, lighting=False)
        text = plotter.add_text(name, position="upper_left", font_size=12, color="black")
        path.parent.mkdir(parents=True, exist_ok=True)
        _writer_open(plotter, path, fps)
        for k in frames:
            fresh = bird_meshes(models, states[k], color_by=color_by)
            for n, mesh in fresh.items():
                meshes[n].copy_from(mesh)
            if paths is not None:
                upto = int(_numpy.searchsorted(paths["times"], times[k], side="right"))
                for key, mesh in trail_meshes.items():
                    mesh.copy_from(_polyline(pv, paths[key][: max(upto, 1)]))
            text.SetText(2, f"{name}   t = {times[k]:.3f} s")
            heading = _heading_frame(headings[k])
            _place_camera(plotter, focus[k], _view_direction(view, heading), _FIT * reach / zoom)
            plotter.write_frame()
    finally:
        plotter.close()
    return path


_DESIRED_PATH_COLOR = "#1b1b1b"
#: The desired path's colour (a thin dashed line in the animations).
DESIRED_PATH_COLOR = _DESIRED_PATH_COLOR


def _dashed_path(pv, desired_path, reach: float):
    """The desired path as dashes of half the bird's reach (gaps of a quarter of it): one line cell per short piece."""
    if hasattr(desired_path, "sample") and hasattr(desired_path, "length"):
        points = _numpy.asarray(desired_path.sample(max(2, int(float(desired_path.length) / (0.05 * reach)) + 1)), dtype=float)
    else:
        points = _numpy.asarray(desired_path, dtype=float)
    if points.ndim != 2 or points.shape[0] < 2 or points.shape[1] != 3 or not _numpy.all(_numpy.isfinite(points)):
        raise ParameterError("desired_path", getattr(points, "shape", None), "a FlightPath or finite points of shape (m >= 2, 3), m")
    s = _numpy.concatenate([[0.0], _numpy.cumsum(_numpy.linalg.norm(_numpy.diff(points, axis=0), axis=1))])
    if s[-1] < reach:
        raise ParameterError("desired_path", f"{s[-1]:.3g} m long", f"a path longer than the bird's reach ({reach:.3g} m)")
    grid = _numpy.arange(0.0, s[-1], 0.05 * reach)
    dense = _numpy.stack([_numpy.interp(grid, s, points[:, i]) for i in range(3)], axis=1)
    on = (grid % (0.75 * reach)) < 0.5 * reach
    pieces = _numpy.flatnonzero(on[:-1] & on[1:])  # segment k joins dense[k] and dense[k + 1]
    lines = _numpy.column_stack([_numpy.full(pieces.size, 2), pieces, pieces + 1]).ravel()
    return pv.PolyData(dense, lines=lines)


def _trail_paths(models, trajectory, trails):
    """The trails to draw: None, the caller's :func:`wingtip_paths`, or about 600 points per path (smooth, and cheap)."""
    if trails is False or trails is None:
        return None
    if trails is True:
        n = len(trajectory.times)
        return wingtip_paths(models, trajectory, every=max(1, n // 600))
    if not isinstance(trails, Mapping) or not {"times", *TRAIL_COLORS} <= set(trails):
        raise ParameterError("trails", type(trails).__name__, "True, False, or the dict of wingtip_paths(bird, trajectory)")
    return trails


def _polyline(pv, points):
    if len(points) < 2:
        return pv.PolyData(_numpy.asarray(points, dtype=float))
    return pv.lines_from_points(_numpy.asarray(points, dtype=float))


def _path_headings(path, initial) -> _numpy.ndarray:
    """Horizontal direction of travel along a (smoothed) path (n, 3), unit; where the bird hardly moves
    horizontally, the last direction (at first ``initial``, the trunk's x axis). The path, not the trunk's
    orientation, so a tumbling trunk does not spin the camera."""
    velocity = _numpy.gradient(path, axis=0) if len(path) > 1 else _numpy.zeros_like(path)
    velocity[:, 2] = 0.0
    scale = max(float(_numpy.abs(velocity).max()), 1e-12)
    last = _numpy.array([initial[0], initial[1], 0.0])
    last = last / _numpy.linalg.norm(last) if _numpy.linalg.norm(last) > 1e-6 else _numpy.array([1.0, 0.0, 0.0])
    out = _numpy.empty_like(velocity)
    for k, v in enumerate(velocity):
        norm = _numpy.linalg.norm(v)
        if norm > 1e-3 * scale:
            last = v / norm
        out[k] = last
    return out


# --- JupyterLab ---------------------------------------------------------------------------------


#: The modules pyvista's trame backend needs; ``trame_pyvista`` holds the backend itself since pyvista 0.48.
_TRAME_MODULES = ("trame", "trame_vtk", "trame_vuetify", "trame_pyvista")

#: How to install them (the ``lessons`` extra, README "Seeing the bird").
_TRAME_INSTALL_HINT = "pip install -e '.[lessons]'"


def _missing_trame_modules() -> list[str]:
    """The modules of :data:`_TRAME_MODULES` that cannot be imported (``trame_pyvista`` only with pyvista >= 0.48)."""
    import importlib
    import importlib.metadata

    needed = list(_TRAME_MODULES)
    try:
        major, minor = (int(part) for part in importlib.metadata.version("pyvista").split(".")[:2])
        if (major, minor) < (0, 48):
            needed.remove("trame_pyvista")  # older pyvista carries its trame backend itself
    except (importlib.metadata.PackageNotFoundError, ValueError):
        pass
    missing = []
    for name in needed:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    return missing


def interactive_backend() -> str:
    """``"trame"`` when pyvista's trame backend can be imported (an interactive view in JupyterLab), else ``"static"`` (a PNG)."""
    return "static" if _missing_trame_modules() else "trame"


def _in_kernel() -> bool:
    """True inside a Jupyter kernel (where pyvista shows a plotter as a notebook widget)."""
    import scooby

    return bool(scooby.in_ipykernel())


def _static_reason(backend: str | None) -> tuple[str, str | None]:
    """``(backend, why)``: the backend :func:`interactive` uses and, for a static image, why in a few words."""
    if backend == "static":
        return "static", 'backend="static" was asked for'
    if backend is None:
        from workbench.viz.apps import fast_mode

        if fast_mode():
            return "static", "fast mode (WORKBENCH_FAST=1)"
    missing = _missing_trame_modules()
    if missing:
        return "static", f"trame is not installed (no {', '.join(missing)}; {_TRAME_INSTALL_HINT})"
    if not _in_kernel():
        return "static", "not in a Jupyter kernel (the rotatable view is a notebook widget)"
    return "trame", None


def _trame_options() -> dict:
    """Where the trame view's iframe loads from (README, "Seeing the bird").

    The kernel starts a trame server on 127.0.0.1 and a free port, which
    serves the viewer's client (vue, vuetify, vtk.js: files of the trame
    wheels, nothing from the network). With jupyter-server-proxy installed
    (the ``lessons`` extra) the iframe goes through JupyterLab's own address
    (``/proxy/<port>/``, behind its token), so the view works wherever
    JupyterLab itself is reached, through an SSH tunnel too; without it the
    iframe asks ``localhost:<port>`` directly, which works when the browser
    runs on the kernel's machine. ``PYVISTA_TRAME_SERVER_PROXY_PREFIX`` (a
    JupyterLab started with another ``base_url``), ``JUPYTERHUB_SERVICE_PREFIX``
    and ``PYVISTA_TRAME_JUPYTER_MODE`` (``native`` = direct) are pyvista's own
    switches and are left to it.
    """
    import importlib.util

    options = {"collapse_menu": True}  # the toolbar folded into one button: the bird's label stays visible
    theme = _pv().global_theme.trame
    chosen = "PYVISTA_TRAME_JUPYTER_MODE" in os.environ or "PYVISTA_TRAME_SERVER_PROXY_PREFIX" in os.environ
    if not chosen and not theme.server_proxy_enabled and importlib.util.find_spec("jupyter_server_proxy") is not None:
        options["server_proxy_enabled"] = True
    return options


def interactive(bird, state, *, backend: str | None = None, **options):
    """Show the bird at one state in a notebook: rotatable with trame, a static image otherwise.

    The rotatable view is pyvista's trame backend (``jupyter_backend="trame"``)
    rendered in the kernel, off-screen through EGL (VTK remote rendering: the
    browser shows the images the kernel renders as the mouse turns the
    camera); the view's menu switches to rendering in the browser with
    vtk.js. When it cannot be shown, a static image is returned instead, and
    a line printed says why: fast mode (``WORKBENCH_FAST=1``, the tests'
    quick run), trame not installed, or not in a Jupyter kernel.

    Parameters
    ----------
    bird, state, **options
        As for :func:`bird_scene`; in JupyterLab the view is as wide as
        ``window_size`` at most, narrower in a narrow notebook.
    backend : {"trame", "static"}, optional
        Default "trame" where it can be shown (see above), else "static".
        "trame" asks for the view even in fast mode (an error where trame is
        missing or outside a kernel); "static" for the image.

    Returns
    -------
    The trame widget (shown as the cell's output), or a PIL image of the scene.
    """
    if backend not in (None, "trame", "static"):
        raise ParameterError("backend", backend, '"trame" or "static"')
    chosen, why = _static_reason(backend)
    if backend == "trame" and chosen == "static":
        raise ParameterError("backend", backend, f"a backend that can be shown here: {why}")
    if chosen == "static":
        from PIL import Image

        plotter = bird_scene(bird, state, off_screen=True, **options)
        try:
            image = Image.fromarray(plotter.screenshot(return_img=True))
        finally:
            plotter.close()
        print(f"static image: {why}")
        image.info["workbench_static_reason"] = why
        return image
    plotter = bird_scene(bird, state, off_screen=False, **options)
    with _no_vtk_wasm_download():
        return plotter.show(jupyter_backend="trame", return_viewer=True, jupyter_kwargs=_trame_options())


@contextlib.contextmanager
def _no_vtk_wasm_download():
    """While the kernel's trame server starts: keep trame-vtklocal out of it, so that nothing is downloaded.

    trame-pyvista's ``launch_server`` sets up trame-vtklocal whenever it can
    be imported (a dependency of trame-pyvista), and trame-vtklocal then
    downloads VTK's WebAssembly build from gitlab.kitware.com for its "wasm"
    view, which the view here does not use: offline, that fails in the
    background and prints a traceback into some later cell. A ``None`` in
    ``sys.modules`` makes that import fail as if the package were missing,
    which ``launch_server`` skips; the entry is removed again once the server
    runs (it starts once per kernel), so the package stays importable for
    anyone who wants it. Where it was imported before, it is left alone.
    """
    import sys

    name = "trame.widgets.vtklocal"
    hidden = name not in sys.modules
    if hidden:
        sys.modules[name] = None
    try:
        yield
    finally:
        if hidden and name in sys.modules and sys.modules[name] is None:
            del sys.modules[name]


def show_animation(path, width: int = 720):
    """An animation file written by :func:`animate_flight`, for display in a notebook cell (MP4 as video, GIF as image)."""
    from IPython.display import Image, Video

    path = Path(path)
    if not path.is_file():
        raise ParameterError("path", str(path), "an existing .mp4 or .gif file")
    if path.suffix.lower() == ".mp4":
        return Video(str(path), embed=True, width=width, html_attributes="controls loop autoplay muted")
    if path.suffix.lower() == ".gif":
        return Image(filename=str(path), width=width)
    raise ParameterError("path", str(path), "a file name ending in .mp4 or .gif")
