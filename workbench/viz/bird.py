"""Figures and widget apps for the skeleton (§4, Figure 2) and the flight feathers (§4, §4.4, Figures 3 and 7).

Static figures (return a :class:`matplotlib.figure.Figure`):

* :func:`plot_skeleton` -- Figure 2: the 11 links, the 14 joints and their
  axes, the trunk and the feather outlines of a bird in one pose, in 3D, as a
  three-view (top, front, side), or both, with a gauge of every DOF against
  its joint limits.
* :func:`plot_feather_bending` -- one feather held in a stream, side view:
  the steady bend of its vane segments on a downstroke (air from below) and
  an upstroke (air from above), §4.
* :func:`plot_primary_twist` -- Figure 3: the primaries' twist about their
  shafts on both strokes, and a cut across the hand wing showing the slots it
  opens between neighbouring primaries.
* :func:`plot_overlap_areas` -- Figure 7: the polygons joining the roots and
  tips of adjacent feathers, their areas ``a_p``, ``a_s`` and the overlap
  scales ``s`` of §4.4.

Widget apps (a :class:`workbench.viz.wingbeat.WidgetAppBox`, an ``ipywidgets.VBox``):
:func:`explore_skeleton` (every DOF on a slider whose ends are the bird's
joint limits) and :func:`explore_feathers` (air speed, stream angle and wing
spread).

Nothing here is physics: poses come from :mod:`workbench.skeleton`, feather
geometry, bending and twist from :class:`workbench.feathers.FeatherModel`.
The steady state of the feather law is found from the model's own rates
(:meth:`FeatherModel.wrenches`, traced once per bird with CasADi for its
exact Jacobian): see :func:`feather_steady_state`.

As in the other viz modules, each figure is drawn by a "panel" that creates
its artists once and then moves their data; the apps re-render one figure to
PNG on every change. Angles are given in radians to the functions and shown
in degrees on sliders and labels.
"""

from __future__ import annotations

import math
import os
from typing import Mapping, NamedTuple

import numpy as np

from workbench.errors import ParameterError, WorkbenchError
from workbench.wingbeat import CONTROLLED_DOFS

#: The trunk's rotations (the skeleton's DOF names), shown on sliders as roll, pitch, yaw.
TRUNK_ROTATIONS = ("trunk_roll", "trunk_pitch", "trunk_yaw")

#: Figure resolution of the apps: low enough that a redraw stays near 0.1 s.
APP_DPI = 72

# Colours: bones by segment of the limb, feathers by row.
BONE_COLORS = {"trunk": "0.25", "upper_arm": "#8c2d04", "forearm_1": "#d94801", "forearm_2": "#fd8d3c", "hand": "#6a51a3",
               "tail_1": "#238b45", "tail_2": "#41ab5d"}
ROW_COLORS = {"primaries": "#9ecae1", "secondaries": "#c7e9c0", "rectrices": "#fdd0a2"}
ROW_EDGES = {"primaries": "#3182bd", "secondaries": "#31a354", "rectrices": "#e6550d"}
#: One colour per joint kind (side-less), for the joint axes.
AXIS_COLORS = {
    "shoulder_dihedral": "#e41a1c",
    "shoulder_sweep": "#377eb8",
    "shoulder_twist": "#4daf4a",
    "elbow_bend": "#984ea3",
    "forearm_twist": "#ff7f00",
    "wrist_bend": "#a65628",
    "tail_bend": "#f781bf",
    "tail_twist": "#17becf",
}
DOWNSTROKE_COLOR = "tab:blue"
UPSTROKE_COLOR = "tab:orange"
REST_COLOR = "0.55"
TRUNK_COLOR = "#bdb6a8"


# --- the models of a bird, built once -----------------------------------------------------


class BirdModels(NamedTuple):
    """A bird and the models built from it (:mod:`workbench.skeleton`, :mod:`workbench.feathers`)."""

    bird: object
    skeleton: object
    feathers: object


_MODELS_BY_NAME: dict = {}
_MODELS_BY_OBJECT: dict = {}


def bird_models(bird="eagle") -> BirdModels:
    """The :class:`BirdModels` of a bird, cached (a bundled name, a file path or a :class:`workbench.birds.Bird`).

    Building the skeleton and the feathers takes a few tens of milliseconds;
    the apps ask for them on every bird change, so they are built once per
    bird (a file again when it changes). A ``Bird`` object is cached by
    identity (it is immutable).
    """
    from workbench.birds import Bird, load_bird
    from workbench.feathers import build_feathers
    from workbench.skeleton import build_skeleton

    if isinstance(bird, BirdModels):
        return bird
    if isinstance(bird, Bird):
        key, cache = id(bird), _MODELS_BY_OBJECT
    elif isinstance(bird, str) or hasattr(bird, "__fspath__"):
        # A file is re-read when it changes (a student editing a bird file sees the edit).
        path = os.fspath(bird)
        key, cache = (path, os.stat(path).st_mtime_ns if os.path.isfile(path) else None), _MODELS_BY_NAME
    else:
        raise ParameterError("bird", bird, "a bundled bird name, a bird file path or a workbench.birds.Bird")
    if key not in cache:
        b = bird if isinstance(bird, Bird) else load_bird(bird)
        skeleton = build_skeleton(b)
        if len(cache) >= 8:
            cache.pop(next(iter(cache)))
        cache[key] = BirdModels(b, skeleton, build_feathers(b, skeleton))
    return cache[key]


def _bird_names():
    from workbench.birds import available_birds

    return available_birds()


# --- poses ------------------------------------------------------------------------------


def rest_angles(bird="eagle") -> np.ndarray:
    """The pose drawn when none is given: the 15 controlled angles (rad), ordered as CONTROLLED_DOFS.

    Every DOF at the value nearest zero that its joint limits allow (zero is
    the skeleton's reference: wings straight out, tail straight back, §4), so
    the wings are fully spread (elbow and wrist bend at their upper limits);
    the tail spread half way through its range.
    """
    sk = bird_models(bird).skeleton
    angles = np.clip(0.0, sk.q_lo, sk.q_hi)
    i = CONTROLLED_DOFS.index("tail_spread")
    angles[i] = 0.5 * (sk.q_lo[i] + sk.q_hi[i])
    return angles


def pose_angles(bird, angles=None, check_limits=True) -> np.ndarray:
    """The 15 controlled angles (rad) of a pose given as ``None``, a partial mapping or a full array.

    Parameters
    ----------
    bird : str, Bird or BirdModels
    angles : None, mapping or array (15,)
        ``None``: :func:`rest_angles`. A mapping ``{dof: angle}`` (names of
        :data:`workbench.wingbeat.CONTROLLED_DOFS`, rad) changes those DOFs
        of the rest pose. An array gives all 15 in CONTROLLED_DOFS order.
    check_limits : bool
        Refuse angles outside the bird's joint limits ``[q_lo, q_hi]`` (§4.1).

    Raises
    ------
    ParameterError
        An unknown DOF name, a wrong length, a non-finite angle, or (with
        ``check_limits``) an angle outside its limits.
    """
    sk = bird_models(bird).skeleton
    if angles is None:
        out = rest_angles(bird)
    elif isinstance(angles, Mapping):
        out = rest_angles(bird)
        for dof, value in angles.items():
            if dof not in CONTROLLED_DOFS:
                raise ParameterError("angles", dof, f"DOF names from {CONTROLLED_DOFS}")
            out[CONTROLLED_DOFS.index(dof)] = _finite(value, f"angles[{dof!r}]")
    else:
        out = np.array(angles, dtype=float).reshape(-1)
        if out.size != len(CONTROLLED_DOFS):
            raise ParameterError("angles.shape", np.shape(angles), f"({len(CONTROLLED_DOFS)},) ordered as CONTROLLED_DOFS")
        if not np.all(np.isfinite(out)):
            raise ParameterError("angles", angles, "finite angles in radians")
    if check_limits:
        for i, dof in enumerate(CONTROLLED_DOFS):
            lo, hi = sk.q_lo[i], sk.q_hi[i]
            if not lo - 1e-9 <= out[i] <= hi + 1e-9:
                raise ParameterError(
                    f"angles[{dof!r}]", out[i],
                    f"an angle within the joint limits [{math.degrees(lo):.1f}°, {math.degrees(hi):.1f}°] "
                    f"= [{lo:.4f}, {hi:.4f}] rad (§4.1)",
                )
    return out


def _finite(value, name) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a number") from None
    if not math.isfinite(x):
        raise ParameterError(name, value, "a finite number")
    return x


def trunk_quaternion(roll=0.0, pitch=0.0, yaw=0.0) -> np.ndarray:
    """The trunk's orientation ``(x, y, z, w)`` for roll, pitch, yaw (rad): ``R = R_z(yaw) R_y(pitch) R_x(roll)``.

    Roll about the trunk's forward axis x, pitch about its left axis y
    (positive pitches the nose down, as ``trunk_pitch`` of
    :data:`workbench.skeleton.TRUNK_DOFS`), yaw about the up axis z
    (positive turns left).
    """
    from workbench.spatial import rotation_about_axis, rotation_to_quat

    roll, pitch, yaw = (_finite(a, n) for a, n in ((roll, "roll"), (pitch, "pitch"), (yaw, "yaw")))
    R = rotation_about_axis((0, 0, 1), yaw) @ rotation_about_axis((0, 1, 0), pitch) @ rotation_about_axis((1, 0, 0), roll)
    return rotation_to_quat(R)


class BirdPose(NamedTuple):
    """Everything drawn of one pose, world frame (m), numpy.

    Attributes
    ----------
    angles : (15,)
        The controlled angles (rad), CONTROLLED_DOFS order.
    q : (21,)
        The tree's configuration.
    bones : (11, 2, 3)
        Each link of :data:`workbench.skeleton.LINKS` from its joint to its tip.
    joints : (14, 3)
        Joint positions, tree order (= CONTROLLED_DOFS without tail spread).
    joint_axes : (14, 3)
        The joints' unit axes.
    joint_dofs : tuple of 14 str
        Each joint's DOF name.
    trunk : (M, 4, 3)
        Quads of a schematic trunk and head (an ellipsoid of the trunk's
        length, as the bird files size its inertia).
    feathers : workbench.feathers.FeatherGeometry
        The feathers, unloaded (all bend and twist angles zero).
    """

    angles: np.ndarray
    q: np.ndarray
    bones: np.ndarray
    joints: np.ndarray
    joint_axes: np.ndarray
    joint_dofs: tuple
    trunk: np.ndarray
    feathers: object


def _ellipsoid_quads(center, semi_axes, n_around=12, n_along=7):
    """Quads (n, 4, 3) of an ellipsoid whose long axis is x, in the trunk frame."""
    u = np.linspace(0.0, math.pi, n_along + 1)  # along x
    v = np.linspace(0.0, 2 * math.pi, n_around + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    pts = np.stack([-np.cos(U) * semi_axes[0], np.sin(U) * np.cos(V) * semi_axes[1], np.sin(U) * np.sin(V) * semi_axes[2]], axis=-1)
    pts = pts + np.asarray(center)
    quads = np.stack([pts[:-1, :-1], pts[1:, :-1], pts[1:, 1:], pts[:-1, 1:]], axis=2)
    return quads.reshape(-1, 4, 3)


def _trunk_shape(length):
    """Schematic trunk (ellipsoid, semi-axes L/2, L/4, L/4), head and beak, in the trunk frame."""
    body = _ellipsoid_quads((0.0, 0.0, 0.0), (0.5 * length, 0.25 * length, 0.25 * length))
    r = 0.14 * length
    head_c = np.array([0.5 * length + 0.6 * r, 0.0, 0.12 * length])
    head = _ellipsoid_quads(head_c, (r, 0.9 * r, 0.9 * r), n_around=8, n_along=5)
    tip = head_c + np.array([2.2 * r, 0.0, -0.3 * r])
    base = [head_c + np.array([0.8 * r, 0.0, 0.35 * r]), head_c + np.array([0.8 * r, 0.35 * r, -0.2 * r]),
            head_c + np.array([0.8 * r, -0.35 * r, -0.2 * r])]
    beak = np.array([[base[i], base[(i + 1) % 3], tip, tip] for i in range(3)])
    return np.concatenate([body, head, beak])


def skeleton_pose(bird="eagle", angles=None, trunk=(0.0, 0.0, 0.0), check_limits=True) -> BirdPose:
    """The :class:`BirdPose` of a bird at controlled ``angles`` and trunk ``(roll, pitch, yaw)`` (rad).

    The trunk's centre of mass sits at the world origin. See
    :func:`pose_angles` for the forms ``angles`` may take.
    """
    from workbench.dynamics import forward_kinematics
    from workbench.skeleton import LINKS

    models = bird_models(bird)
    sk, fm = models.skeleton, models.feathers
    a = pose_angles(models, angles, check_limits)
    if len(trunk) != 3:
        raise ParameterError("trunk", trunk, "(roll, pitch, yaw) in radians")
    quat = trunk_quaternion(*trunk)
    q = np.asarray(sk.configuration(a, quaternion=quat), dtype=float)
    poses = sk.link_poses(q)
    bones = np.array([[poses[n].origin, poses[n].tip] for n in LINKS])
    bones[0, 0] = 2 * poses["trunk"].origin - poses["trunk"].tip  # the trunk: tail end to front end
    R, p = forward_kinematics(sk.tree, q)
    dofs, positions, axes = [], [], []
    for i, dof in enumerate(CONTROLLED_DOFS):
        j = sk.tree_joint[i]
        if j < 0:
            continue
        body = j + 1
        dofs.append(dof)
        positions.append(np.asarray(p[body], dtype=float))
        axes.append(np.asarray(R[body], dtype=float) @ np.asarray(sk.tree.bodies[body].axis, dtype=float))
    Rt = np.asarray(poses["trunk"].rotation, dtype=float)
    trunk_quads = _trunk_shape(sk.lengths["trunk"]) @ Rt.T + np.asarray(poses["trunk"].origin)
    tail_spread = a[CONTROLLED_DOFS.index("tail_spread")]
    geometry = fm.geometry(q, tail_spread, fm.initial_state())
    return BirdPose(a, q, bones, np.array(positions), np.array(axes), tuple(dofs), trunk_quads, geometry)


def _reach(models) -> float:
    """Radius around the trunk's centre that holds the bird in every pose, m."""
    sk, params = models.skeleton, models.bird.feathers
    bones = sum(sk.lengths[f"{link}_left"] for link in ("upper_arm", "forearm_1", "forearm_2", "hand"))
    wing = float(np.linalg.norm(sk.bird.skeleton.trunk.shoulder)) + bones
    wing += max(params.row("primaries").lengths)
    tail = float(np.linalg.norm(sk.bird.skeleton.trunk.tail_root)) + sk.lengths["tail_1"] + sk.lengths["tail_2"]
    return 1.05 * max(wing, tail, 0.7 * sk.lengths["trunk"])


def _dof_label(dof: str) -> str:
    for side in ("left", "right"):
        if dof.endswith("_" + side):
            return f"{dof.removesuffix('_' + side).replace('_', ' ')} ({side[0].upper()})"
    return dof.replace("_", " ")


def _joint_kind(dof: str) -> str:
    return dof.removesuffix("_left").removesuffix("_right")


def _feather_rows(geometry):
    """Segment quads (n, 4, 3) per row, both sides (and both tail halves) together."""
    rows = {}
    for name, corners in geometry.corners.items():
        row = name.rsplit("_", 1)[0]
        rows.setdefault(row, []).append(corners.reshape(-1, 4, 3))
    return {row: np.concatenate(parts) for row, parts in rows.items()}


# --- Figure 2 panels -------------------------------------------------------------------------


def _bone_kind(link: str) -> str:
    return link.removesuffix("_left").removesuffix("_right")


def _bone_colors():
    from workbench.skeleton import LINKS

    return [BONE_COLORS[_bone_kind(n)] for n in LINKS[1:]]


class Skeleton3DPanel:
    """Figure 2 in 3D: trunk, feathers (unloaded), bones, joints and joint axes (orthographic view).

    ``moving`` lists the artists an update changes (for blitting: the axes,
    panes and ticks stay, as the limits are fixed per bird).
    """

    def __init__(self, ax, models, show_axes=True, elev=24.0, azim=-122.0):
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

        self.ax = ax
        ax.set_proj_type("ortho")
        ax.view_init(elev=elev, azim=azim)
        ax.computed_zorder = False  # drawn in the order below: body, feathers, bones, axes, joints
        self.trunk = Poly3DCollection([], facecolor=TRUNK_COLOR, edgecolor="#8c8577", linewidths=0.25)
        self.rows = {row: Poly3DCollection([], facecolor=ROW_COLORS[row], edgecolor=ROW_EDGES[row], linewidths=0.35, alpha=0.6)
                     for row in ("rectrices", "secondaries", "primaries")}
        self.bones = Line3DCollection([], linewidths=3.4, capstyle="round", colors=_bone_colors())
        self.show_axes = show_axes
        self.axes_lines = Line3DCollection([], linewidths=2.0)
        for artist in (*self.rows.values(), self.trunk, self.bones, self.axes_lines):
            ax.add_collection3d(artist, autolim=False)
        (self.joints,) = ax.plot([], [], [], "o", color="k", ms=3.5)
        self.moving = [*self.rows.values(), self.trunk, self.bones] + ([self.axes_lines] if show_axes else []) + [self.joints]
        for axis, label in zip("xyz", ("x forward", "y left", "z up")):
            getattr(ax, f"set_{axis}label")(f"{label} (m)", fontsize=7, labelpad=-7)
        ax.tick_params(labelsize=6, pad=-3)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_pane_color((0.97, 0.97, 0.97, 1.0))
            axis._axinfo["grid"]["linewidth"] = 0.3
        self.set_bird(models)

    def set_bird(self, models):
        """Fit the axes to a bird (fixed limits, so the view does not jump as the DOFs move)."""
        r = _reach(models)
        self.ax.set_xlim(-0.8 * r, 0.8 * r)
        self.ax.set_ylim(-r, r)
        self.ax.set_zlim(-0.6 * r, 0.6 * r)
        self.ax.set_box_aspect((0.8, 1.0, 0.6), zoom=1.45)
        self.axis_length = 0.8 * models.skeleton.lengths["trunk"]

    def update(self, pose: BirdPose):
        self.trunk.set_verts(list(pose.trunk))
        for row, quads in _feather_rows(pose.feathers).items():
            self.rows[row].set_verts(list(quads))
        self.bones.set_segments(list(pose.bones[1:]))  # the trunk is drawn as a body
        self.joints.set_data_3d(*pose.joints.T)
        if self.show_axes:
            L = self.axis_length
            self.axes_lines.set_segments([np.array([p, p + L * a]) for p, a in zip(pose.joints, pose.joint_axes)])
            self.axes_lines.set_color([AXIS_COLORS[_joint_kind(d)] for d in pose.joint_dofs])


#: The three orthographic views: (title, horizontal axis, its sign, vertical axis, x label, y label).
_VIEWS = (
    ("top (from above)", 1, -1.0, 0, "← left wing     y (m)     right wing →", "x forward (m)"),
    ("front (facing the bird)", 1, 1.0, 2, "← right wing     y (m)     left wing →", "z up (m)"),
    ("side (from the right)", 0, 1.0, 2, "x (m), forward →", "z up (m)"),
)


class ThreeViewPanel:
    """Orthographic top, front and side views of a pose (2D: cheap to redraw, true lengths)."""

    def __init__(self, axes, models, views=(0, 1, 2)):
        from matplotlib.collections import LineCollection, PolyCollection

        self.axes = list(axes)
        self.views = [_VIEWS[v] for v in views]
        self.items = []
        self.moving = []
        for ax, (title, h, sign, v, xlabel, ylabel) in zip(self.axes, self.views):
            rows = {row: PolyCollection([], facecolor=ROW_COLORS[row], edgecolor=ROW_EDGES[row], linewidths=0.3, alpha=0.55)
                    for row in ("rectrices", "secondaries", "primaries")}
            trunk = PolyCollection([], facecolor=TRUNK_COLOR, edgecolor="none")
            bones = LineCollection([], linewidths=2.6, capstyle="round", colors=_bone_colors())
            for artist in (*rows.values(), trunk, bones):
                ax.add_collection(artist, autolim=False)
            (joints,) = ax.plot([], [], "o", color="k", ms=2.5)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel(xlabel, fontsize=7)
            ax.set_ylabel(ylabel, fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_aspect("equal", adjustable="box")
            ax.grid(True, lw=0.3, alpha=0.5)
            self.items.append((rows, trunk, bones, joints, h, sign, v))
            self.moving += [*rows.values(), trunk, bones, joints]
        self.set_bird(models)

    def set_bird(self, models):
        r = _reach(models)
        for ax, (_, h, sign, v, *_rest) in zip(self.axes, self.views):
            ax.set_xlim(-r, r)
            ax.set_ylim((-0.6 * r, 0.6 * r) if v == 2 else (-r, r))

    def update(self, pose: BirdPose):
        rows3 = _feather_rows(pose.feathers)
        for rows, trunk, bones, joints, h, sign, v in self.items:
            project = lambda a: np.stack([sign * a[..., h], a[..., v]], axis=-1)  # noqa: E731
            for row, quads in rows3.items():
                rows[row].set_verts(list(project(quads)))
            trunk.set_verts(list(project(pose.trunk)))
            bones.set_segments(list(project(pose.bones[1:])))
            joints.set_data(*project(pose.joints).T)


class LimitsPanel:
    """Every controlled DOF against its joint limits (§4.1): grey bar ``[q_lo, q_hi]``, dot at the angle, degrees.

    ``extra`` names free DOFs (the trunk's rotations), drawn against ±180°.
    With ``show_values`` the angle is printed in a column at the right.
    """

    def __init__(self, ax, models, extra=(), show_values=True):
        from matplotlib.collections import LineCollection
        from matplotlib.transforms import blended_transform_factory

        self.ax = ax
        self.extra = tuple(extra)
        labels = [_dof_label(d) for d in CONTROLLED_DOFS] + [d.replace("_", " ") for d in self.extra]
        n = len(labels)
        self.y = np.arange(n)[::-1].astype(float)
        self.bars = LineCollection([], linewidths=6, colors="0.82", capstyle="butt")
        ax.add_collection(self.bars, autolim=False)
        ax.axvline(0.0, color="0.6", lw=0.6)
        (self.dots,) = ax.plot([], [], "o", color="k", ms=4.5, zorder=4)
        self.ends = [(ax.text(0, y, "", fontsize=6, va="center", ha="right", color="0.3"),
                      ax.text(0, y, "", fontsize=6, va="center", ha="left", color="0.3")) for y in self.y]
        right = blended_transform_factory(ax.transAxes, ax.transData)
        self.values = [ax.text(1.02, y, "", fontsize=7, va="center", ha="left", transform=right) for y in self.y] if show_values else []
        if show_values:
            ax.text(1.02, n - 0.2, "angle", fontsize=7, ha="left", va="bottom", transform=right, weight="bold")
        ax.set_yticks(self.y)
        ax.set_yticklabels(labels, fontsize=7)
        ax.set_xlim(-215, 215)
        ax.set_xticks(np.arange(-180, 181, 90))
        ax.set_ylim(-0.7, n - 0.3)
        ax.tick_params(axis="x", labelsize=7)
        ax.set_xlabel("degrees; grey bar = joint limits [$q_{lo}$, $q_{hi}$]", fontsize=7)
        ax.set_title("DOFs and joint limits (§4.1)", fontsize=9)
        self.moving = [self.dots, *self.values]
        self.set_bird(models)

    def set_bird(self, models):
        sk = models.skeleton
        free = len(self.extra)
        self.lo = np.concatenate([np.degrees(sk.q_lo), np.full(free, -180.0)])
        self.hi = np.concatenate([np.degrees(sk.q_hi), np.full(free, 180.0)])
        self.bars.set_segments([np.array([[a, y], [b, y]]) for a, b, y in zip(self.lo, self.hi, self.y)])
        for k, ((left, right), a, b, y) in enumerate(zip(self.ends, self.lo, self.hi, self.y)):
            left.set_position((a - 4, y))
            right.set_position((b + 4, y))
            is_free = k >= len(CONTROLLED_DOFS)
            left.set_text("" if is_free else f"{a:.0f}")
            right.set_text("free" if is_free else f"{b:.0f}")

    def update(self, angles, extra=()):
        deg = np.degrees(np.concatenate([np.asarray(angles, float).reshape(-1), np.asarray(extra, float).reshape(-1)]))
        self.dots.set_data(deg, self.y[: len(deg)])
        for text, d in zip(self.values, deg):
            text.set_text(f"{d:+.0f}°")


def _axes_legend(ax):
    """A legend of the joint-axis colours."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=2.0, label=k.replace("_", " ")) for k, c in AXIS_COLORS.items()]
    ax.legend(handles=handles, title="joint axes", fontsize=6, title_fontsize=7, loc="upper left", frameon=False,
              bbox_to_anchor=(-0.02, 1.02), handlelength=1.2)


def plot_skeleton(bird="eagle", angles=None, trunk=(0.0, 0.0, 0.0), view="both", show_axes=True, fig=None):
    """Figure 2: a bird's skeleton, joints, joint axes and feathers in one pose (§4).

    Parameters
    ----------
    bird : str, path, Bird or BirdModels
        A bundled bird (``"eagle"``, ``"raven"``, ``"sparrow"``) or a bird file.
    angles : None, mapping or array (15,)
        The controlled DOFs, rad (see :func:`pose_angles`); the rest pose
        (wings spread) when omitted. Angles outside the joint limits are refused.
    trunk : (roll, pitch, yaw)
        The trunk's orientation, rad (:func:`trunk_quaternion`).
    view : {"3d", "three", "both"}
        An orthographic 3D view with the gauge of every DOF against its
        limits, the top/front/side three-view, or both (3D and gauge above,
        the three-view below).
    show_axes : bool
        Draw each joint's axis (unit vector from the joint, coloured by joint).
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; a new pyplot figure otherwise.

    Returns
    -------
    matplotlib.figure.Figure
        Its panels are at ``fig.bird_panels`` (keys ``"3d"``, ``"limits"``, ``"three"``).
    """
    if view not in ("3d", "three", "both"):
        raise ParameterError("view", view, '"3d", "three" or "both"')
    models = bird_models(bird)
    pose = skeleton_pose(models, angles, trunk)
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(12.0, {"both": 9.0, "3d": 5.4, "three": 4.0}[view]))
    panels = _skeleton_layout(fig, models, view, show_axes)
    _update_skeleton_panels(panels, pose, trunk)
    fig.suptitle(f"Figure 2: the {models.bird.name}'s skeleton — 11 links, 21 DOFs (§4)", fontsize=11)
    fig.bird_panels = panels
    return fig


def _skeleton_layout(fig, models, view, show_axes, show_values=True):
    panels = {}
    ax3 = axl = None
    three = []
    if view == "both":
        grid = fig.add_gridspec(2, 1, height_ratios=[1.45, 1.0], left=0.05, right=0.925, top=0.94, bottom=0.06, hspace=0.16)
        top = grid[0].subgridspec(1, 2, width_ratios=[1.75, 1.0], wspace=0.25)
        ax3, axl = fig.add_subplot(top[0, 0], projection="3d"), fig.add_subplot(top[0, 1])
        bottom = grid[1].subgridspec(1, 3, wspace=0.25)
        three = [fig.add_subplot(bottom[0, i]) for i in range(3)]
    elif view == "3d":
        grid = fig.add_gridspec(1, 2, width_ratios=[1.75, 1.0], left=0.02, right=0.93, top=0.9, bottom=0.1, wspace=0.25)
        ax3, axl = fig.add_subplot(grid[0, 0], projection="3d"), fig.add_subplot(grid[0, 1])
    else:
        grid = fig.add_gridspec(1, 3, left=0.06, right=0.98, top=0.84, bottom=0.14, wspace=0.25)
        three = [fig.add_subplot(grid[0, i]) for i in range(3)]
    if ax3 is not None:
        panels["3d"] = Skeleton3DPanel(ax3, models, show_axes=show_axes)
        if show_axes:
            _axes_legend(ax3)
        panels["limits"] = LimitsPanel(axl, models, extra=TRUNK_ROTATIONS, show_values=show_values)
    if three:
        panels["three"] = ThreeViewPanel(three, models)
    return panels


def _update_skeleton_panels(panels, pose, trunk):
    if "3d" in panels:
        panels["3d"].update(pose)
        panels["limits"].update(pose.angles, trunk)
    if "three" in panels:
        panels["three"].update(pose)


# --- widget apps ------------------------------------------------------------------------------

_APP_CLASS = None


def _app_class():
    """:class:`BirdAppBox`, made on first use (it needs ipywidgets)."""
    global _APP_CLASS
    if _APP_CLASS is None:
        from workbench.viz.wingbeat import WidgetAppBox

        class BirdAppBox(WidgetAppBox):
            """A :class:`workbench.viz.wingbeat.WidgetAppBox` that also blits 3D artists.

            The figure's fixed parts (axes, ticks, panes, labels: most of the
            drawing time) are drawn once per bird and cached; each refresh
            draws only ``moving`` artists over them, projecting 3D ones first.

            Attributes
            ----------
            panels : dict
                The figure's panels by name (besides WidgetAppBox's attributes).
            models : BirdModels
                The bird shown.
            """

            def invalidate(self):
                """Redraw the cached background at the next refresh (after the axes changed)."""
                self._background = None

            def set_moving(self, artists):
                """Replace the artists redrawn on every refresh (a new bird or feather adds or drops some)."""
                for artist in artists:
                    artist.set_animated(True)
                self._moving = list(artists)
                self.invalidate()

            def _blit(self):
                from PIL import Image as PILImage

                canvas = self.figure.canvas
                if self._background is None:
                    canvas.draw()  # skips the animated (moving) artists
                    self._background = canvas.copy_from_bbox(self.figure.bbox)
                canvas.restore_region(self._background)
                for artist in self._moving:
                    if hasattr(artist, "do_3d_projection"):
                        artist.do_3d_projection()  # Axes3D.draw does this for the artists it draws itself
                    self.figure.draw_artist(artist)
                return PILImage.fromarray(np.asarray(canvas.buffer_rgba()))

        _APP_CLASS = BirdAppBox
    return _APP_CLASS


def _make_bird_app(figure, controls, update, rows, moving, triggers=None, error_note=""):
    app = _app_class()(figure, controls, update, rows, moving, error_note)
    for name in controls if triggers is None else triggers:
        controls[name].observe(app.refresh, names="value")
    return app


def _app_figure(figsize):
    from workbench.viz.wingbeat import _app_figure as new_figure

    fig = new_figure(figsize)
    fig.set_dpi(APP_DPI)
    return fig


def _degree_slider(description, value, lo, hi, step=1.0, width="375px"):
    import ipywidgets as widgets

    return widgets.FloatSlider(
        value=value, min=lo, max=hi, step=step, description=description, readout_format=".0f",
        continuous_update=True, style={"description_width": "165px"}, layout={"width": width},
    )


def _set_slider(slider, lo, hi, value):
    """Give a slider a new range and value without ipywidgets clamping on the way."""
    slider.min, slider.max = min(slider.min, lo), max(slider.max, hi)
    slider.value = value
    slider.min, slider.max = lo, hi


def _short_name(dof: str) -> str:
    """A slider's name: the joint without its side (the column says it), "shoulder" shortened."""
    return _joint_kind(dof).replace("shoulder_", "sh. ").replace("_", " ")


def _limit_text(lo_deg, hi_deg):
    return f"[{lo_deg:.0f}°, {hi_deg:.0f}°]"


def explore_skeleton(bird="eagle"):
    """Live Figure 2: every DOF of the bird on a slider whose ends are its joint limits (§4, §4.1).

    One slider per controlled DOF (left wing, right wing, tail; degrees), its
    range the bird's ``[q_lo, q_hi]`` (printed in the slider's name), and
    the trunk's roll, pitch and yaw (free DOFs, ±180°). The figure shows the
    bird in 3D with its joint axes, the gauge of every DOF against its
    limits, and the top, front and side views; the feathers fan as the
    wings fold (they hang on 2-DOF joints driven by the wing's joints, §4).
    A bird dropdown loads another bird (and its limits); "mirror" moves the
    right wing with the left.

    Parameters
    ----------
    bird : str
        Initial bird, one of :func:`workbench.birds.available_birds`.

    Returns
    -------
    BirdAppBox
        ``.controls``: one slider per name of CONTROLLED_DOFS and
        TRUNK_ROTATIONS (degrees), ``bird`` (dropdown), ``mirror`` (checkbox);
        ``.pose`` is the last :class:`BirdPose` drawn.
    """
    import ipywidgets as widgets

    models = bird_models(bird)
    fig = _app_figure((12.0, 8.6))
    panels = _skeleton_layout(fig, models, "both", show_axes=True, show_values=False)
    title = fig.suptitle("", fontsize=11)

    controls = {}
    for i, dof in enumerate(CONTROLLED_DOFS):
        lo, hi = math.degrees(models.skeleton.q_lo[i]), math.degrees(models.skeleton.q_hi[i])
        value = math.degrees(rest_angles(models)[i])
        controls[dof] = _degree_slider(f"{_short_name(dof)} {_limit_text(lo, hi)}", value, lo, hi)
    for dof in TRUNK_ROTATIONS:
        controls[dof] = _degree_slider(f"{dof.replace('_', ' ')} [free]", 0.0, -180.0, 180.0)
    names = list(_bird_names())
    if models.bird.name not in names:
        names.append(models.bird.name)
    controls["bird"] = widgets.Dropdown(options=names, value=models.bird.name, description="bird")
    controls["mirror"] = widgets.Checkbox(value=False, description="mirror: the right wing follows the left", indent=False)
    state = {"models": models}

    def update(app):
        m = state["models"]
        angles = np.radians([controls[d].value for d in CONTROLLED_DOFS])
        trunk = tuple(math.radians(controls[d].value) for d in TRUNK_ROTATIONS)
        pose = skeleton_pose(m, angles, trunk)
        _update_skeleton_panels(panels, pose, trunk)
        title.set_text(f"Figure 2: the {m.bird.name}'s skeleton — 11 links, 21 DOFs (§4)")
        app.pose, app.models = pose, m

    def column(header, dofs):
        return widgets.VBox([widgets.HTML(f"<b>{header}</b>")] + [controls[d] for d in dofs])

    wing = lambda side: [d for d in CONTROLLED_DOFS if d.endswith("_" + side)]  # noqa: E731
    rows = [
        widgets.HBox([
            column("left wing", wing("left")),
            column("right wing", wing("right")),
            column("tail and trunk", [d for d in CONTROLLED_DOFS if d.startswith("tail")] + list(TRUNK_ROTATIONS)),
        ]),
        widgets.HBox([controls["bird"], controls["mirror"]]),
    ]
    moving = [a for p in panels.values() for a in p.moving] + [title]
    dof_names = list(CONTROLLED_DOFS) + list(TRUNK_ROTATIONS)
    note = "Each slider's ends are the bird file's joint limits ([joint_limits_deg])."
    app = _make_bird_app(fig, controls, update, rows, moving, triggers=dof_names, error_note=note)
    app.panels = panels

    def on_bird(change):
        try:
            m = bird_models(change.new)
        except WorkbenchError as err:
            from workbench.viz.wingbeat import _error_html

            app.status.value = _error_html(err, "Check the bird file named in the message.")
            return
        state["models"] = m
        rest = np.degrees(rest_angles(m))
        with app.hold():
            for i, dof in enumerate(CONTROLLED_DOFS):
                lo, hi = math.degrees(m.skeleton.q_lo[i]), math.degrees(m.skeleton.q_hi[i])
                _set_slider(controls[dof], lo, hi, float(rest[i]))
                controls[dof].description = f"{_short_name(dof)} {_limit_text(lo, hi)}"
            for p in panels.values():
                p.set_bird(m)
            app.invalidate()

    def on_left(change):
        if controls["mirror"].value:
            right = change.owner.dof.replace("_left", "_right")
            controls[right].value = change.new

    def on_mirror(change):
        for dof in wing("right"):
            controls[dof].disabled = change.new
        if change.new:
            with app.hold():
                for dof in wing("left"):
                    controls[dof.replace("_left", "_right")].value = controls[dof].value

    for dof in wing("left"):
        controls[dof].dof = dof
        controls[dof].observe(on_left, names="value")
    controls["bird"].observe(on_bird, names="value")
    controls["mirror"].observe(on_mirror, names="value")
    app.refresh()
    return app


# --- feathers in a stream: the steady state of the §4 laws -----------------------------------


def stream_velocity(speed, angle_deg) -> np.ndarray:
    """World air velocity (m/s) of a stream at ``speed`` meeting the level bird at ``angle_deg``.

    ``speed * (-cos α, 0, sin α)``: the air comes from ahead and, for
    ``α > 0``, from below (what a wing feels on the downstroke), for
    ``α < 0`` from above (the upstroke).
    """
    speed = _finite(speed, "speed")
    if speed < 0:
        raise ParameterError("speed", speed, "an air speed >= 0 m/s")
    angle_deg = _finite(angle_deg, "angle_deg")
    if not -90.0 <= angle_deg <= 90.0:
        raise ParameterError("angle_deg", angle_deg, "a stream angle in [-90, 90] degrees")
    a = math.radians(angle_deg)
    return speed * np.array([-math.cos(a), 0.0, math.sin(a)])


def stream_pose(bird, spread=1.0) -> np.ndarray:
    """The tree ``q`` of a bird held in the stream: level trunk, the rest pose with both wings at ``spread``.

    ``spread`` in [0, 1] sets the elbow and wrist bend of both wings to
    ``q_lo + spread (q_hi - q_lo)`` (the linkage of §4.1 that lets u5 drive
    both): 1 is the fully spread wing, 0 fully folded. The feathers' fan
    follows (:func:`workbench.feathers.wing_spread`).
    """
    models = bird_models(bird)
    spread = _finite(spread, "spread")
    if not 0.0 <= spread <= 1.0:
        raise ParameterError("spread", spread, "a wing spread in [0, 1] (0 folded, 1 spread)")
    sk = models.skeleton
    angles = rest_angles(models)
    for i, dof in enumerate(CONTROLLED_DOFS):
        if dof.startswith(("elbow_bend", "wrist_bend")):
            angles[i] = sk.q_lo[i] + spread * (sk.q_hi[i] - sk.q_lo[i])
    return np.asarray(sk.configuration(angles), dtype=float)


class SteadyFeathers(NamedTuple):
    """The feathers' steady state in a uniform stream, the bird held still (§4).

    Attributes
    ----------
    state : (n_states,)
        Bend and twist angles, rad, ordered as ``FeatherModel.state_names``.
    q : (21,)
        The pose (:func:`stream_pose`).
    tail_spread : float
        rad.
    wind : (3,)
        World air velocity, m/s.
    residual : float
        ``max |d(state)/dt|`` of the model's law at ``state``, rad/s.
    geometry : workbench.feathers.FeatherGeometry
        The bent feathers.
    """

    state: np.ndarray
    q: np.ndarray
    tail_spread: float
    wind: np.ndarray
    residual: float
    geometry: object


class FeatherStream:
    """Steady states of a bird's feather laws in a stream (§4), from the model's own rates.

    The bend and twist laws ``c θ̇ = τ(θ) - k (1 + (θ/θ_ref)²) θ`` (and the
    same for the primaries' twist ψ) are first order, so their steady state
    is ``rate(x) = 0`` with ``rate`` from :meth:`FeatherModel.wrenches`
    (the body held still: ``v = 0``). ``wrenches`` is traced once with
    CasADi symbols (an interpreted CasADi Function: the same numbers, fast
    to call, with the exact sparse Jacobian ``J``). The solver follows the
    law's own relaxation from the unloaded feathers, explicit Euler at the
    bird's time step as the simulator integrates it (100 steps per call),
    and lets Newton's method ``J Δx = -rate`` finish once the rates are
    small. Where the law has several equilibria (strong loads, small
    stream angles), this is the one that unloaded feathers settle to.
    """

    def __init__(self, models: BirdModels):
        import casadi as ca

        self.models = models
        fm, sk = models.feathers, models.skeleton
        q, ts, x, w = ca.SX.sym("q", sk.nq), ca.SX.sym("tail_spread"), ca.SX.sym("x", fm.n_states), ca.SX.sym("wind", 3)
        _, rate = fm.wrenches(q, ca.DM.zeros(sk.nv), ts, x, w)
        jac = ca.jacobian(rate, x)
        # The Jacobian's nonzeros as one dense column, and its pattern once: a cheap scipy CSC matrix per call.
        colind, row = jac.sparsity().get_ccs()
        self._pattern = (np.asarray(row), np.asarray(colind), jac.shape)
        self._rate_jac = ca.Function("feather_rate_jacobian", [q, ts, x, w], [rate, ca.vertcat(*jac.nonzeros())])
        self._rate = ca.Function("feather_rate", [q, ts, x, w], [rate])
        dt = models.bird.time_step
        step = ca.Function("feather_euler", [x, ca.vertcat(q, ts, w)], [x + dt * rate])
        self._explicit = step.mapaccum(self._CHUNK)
        self.n = fm.n_states

    _CHUNK = 100
    #: Steady when every rate is below this, rad/s (the angles then move by < 1e-8 rad per time constant).
    TOLERANCE = 1e-7
    #: Rates (rad/s) below which the relaxation hands over to Newton's method.
    NEWTON_FROM = 1e-4
    #: Chunks of explicit steps tried before giving up (each :attr:`_CHUNK` steps of the bird's time step).
    MAX_CHUNKS = 60

    def rate(self, q, tail_spread, x, wind) -> np.ndarray:
        """``d(state)/dt`` of the feather laws, rad/s (the model's numbers, via the traced function)."""
        return np.asarray(self._rate(q, tail_spread, x, wind)).ravel()

    def _jacobian(self, nonzeros):
        import scipy.sparse as sparse

        row, colind, shape = self._pattern
        return sparse.csc_matrix((np.asarray(nonzeros).ravel(), row, colind), shape=shape)

    def _evaluate(self, q, tail_spread, x, wind):
        r, nz = self._rate_jac(q, tail_spread, x, wind)
        return np.asarray(r).ravel(), self._jacobian(nz)

    def solve(self, q, tail_spread, wind, x0=None):
        """``(state, residual)``: the steady state the law relaxes to from the unloaded feathers (or from ``x0``).

        ``x0``, a nearby steady state (the app's previous one), is continued
        from with Newton's method; on failure the solve starts over.

        Raises
        ------
        ParameterError
            If the feathers do not settle (no stable steady state found).
        """
        q, wind = np.asarray(q, dtype=float), np.asarray(wind, dtype=float)
        tail_spread = float(tail_spread)
        if x0 is not None:
            found = self._newton(q, tail_spread, wind, np.asarray(x0, dtype=float), iterations=6)
            if found is not None:
                return found
        return self._relax(q, tail_spread, wind)

    def _newton(self, q, tail_spread, wind, x, iterations):
        """Newton's method from ``x``: ``(state, residual)``, or None if it does not converge monotonically."""
        import scipy.sparse.linalg as linalg

        previous = math.inf
        for _ in range(iterations + 1):
            r, J = self._evaluate(q, tail_spread, x, wind)
            residual = float(np.abs(r).max())
            if residual < self.TOLERANCE:
                return x, residual
            if not residual < previous:
                return None
            previous = residual
            x = x - linalg.spsolve(J, r)
        return None

    def _relax(self, q, tail_spread, wind):
        """Explicit Euler of the law at the bird's time step from unloaded feathers (the simulator's path), then Newton.

        Newton takes over only once every rate is below :attr:`NEWTON_FROM`:
        that close, the state is in the basin of the equilibrium the
        relaxation is heading for, and Newton ends there.
        """
        p = np.concatenate([q, [tail_spread], wind])
        x = np.zeros(self.n)
        for _ in range(self.MAX_CHUNKS):
            x = np.asarray(self._explicit(x, p))[:, -1]
            r = self.rate(q, tail_spread, x, wind)
            if not np.all(np.isfinite(r)):
                break
            if np.abs(r).max() < self.NEWTON_FROM:
                found = self._newton(q, tail_spread, wind, x, iterations=12)
                if found is not None:
                    return found  # else relax further
        raise ParameterError(
            "speed", float(np.linalg.norm(wind)),
            "a stream in which the feathers settle: the bend and twist laws found no stable steady state "
            "(an aeroelastic divergence of the model at this load); lower the speed or change the angle",
        )


_STREAMS: dict = {}


def feather_stream(bird="eagle") -> FeatherStream:
    """The :class:`FeatherStream` of a bird, built once (tracing takes about a second)."""
    models = bird_models(bird)
    key = id(models)
    if key not in _STREAMS:
        if len(_STREAMS) >= 8:
            _STREAMS.pop(next(iter(_STREAMS)))
        _STREAMS[key] = (models, FeatherStream(models))  # keeps models alive, so the id stays unique
    return _STREAMS[key][1]


def feather_steady_state(bird="eagle", speed=None, angle_deg=10.0, spread=1.0, start=None) -> SteadyFeathers:
    """The feathers' steady bend and twist with the bird held still in a stream (§4).

    Parameters
    ----------
    bird : str, path, Bird or BirdModels
    speed : float, optional
        Air speed, m/s; the bird's cruise speed (``reference.cruise_speed``) by default.
    angle_deg : float
        Stream angle, degrees: > 0 air from below (a downstroke), < 0 from above (an upstroke).
    spread : float
        Wing spread in [0, 1] (:func:`stream_pose`).
    start : SteadyFeathers, optional
        A steady state at nearby conditions to continue from (what a slider
        sweep does: the feathers follow the stream quasi-statically); by
        default the feathers start unloaded.

    Returns
    -------
    SteadyFeathers
        Its ``residual`` (the largest rate of the law there) is below
        :attr:`FeatherStream.TOLERANCE`.
    """
    models = bird_models(bird)
    speed = models.bird.reference.cruise_speed if speed is None else speed
    wind = stream_velocity(speed, angle_deg)
    q = stream_pose(models, spread)
    tail_spread = float(rest_angles(models)[CONTROLLED_DOFS.index("tail_spread")])
    x0 = None if start is None else start.state
    x, residual = feather_stream(models).solve(q, tail_spread, wind, x0)
    geometry = models.feathers.geometry(q, tail_spread, x)
    return SteadyFeathers(x, q, tail_spread, wind, residual, geometry)


# --- naming one feather ------------------------------------------------------------------------

_ROW_OF_LABEL = {"primary": "primaries", "secondary": "secondaries", "rectrix": "rectrices"}


def feather_choices(bird="eagle") -> list:
    """``(label, name)`` pairs of the left wing's primaries and secondaries and the left tail half's rectrices."""
    models = bird_models(bird)
    out = []
    for label, row in _ROW_OF_LABEL.items():
        n = models.feathers.feather_count[row] // (2 if row == "rectrices" else 1)
        for i in range(1, n + 1):
            note = {("primary", n): " (outermost)", ("primary", 1): " (at the wrist)", ("secondary", 1): " (at the wrist)",
                    ("rectrix", 1): " (central)", ("rectrix", n): " (outer)"}.get((label, i), "")
            out.append((f"{label} {i}{note}", f"{label}_{i}"))
    return out


def _default_feather(models) -> str:
    """The primary the feather app starts with: the 7th (a long one of the hand wing), or the last."""
    return f"primary_{min(7, models.feathers.feather_count['primaries'])}"


def _feather_index(models, feather):
    """``(group name, row, index)`` of a feather named ``"primary_10"`` (left side; 1-based)."""
    names = [name for _, name in feather_choices(models)]
    if feather not in names:
        raise ParameterError("feather", feather, f"one of {names[0]!r} ... (see feather_choices), left wing or tail half")
    label, number = feather.rsplit("_", 1)
    row = _ROW_OF_LABEL[label]
    return f"{row}_left", row, int(number) - 1


def _feather_angles(models, x, feather):
    """Bend angles (K,) and twist (or None) of one feather in state ``x``, rad."""
    fm = models.feathers
    K = fm.segments
    bends = np.array([x[fm.state_names.index(f"{feather}_left.bend_{j + 1}")] for j in range(K)])
    twist_name = f"{feather}_left.twist"
    twist = x[fm.state_names.index(twist_name)] if twist_name in fm.state_names else None
    return bends, twist


def _default_speed(models):
    return float(models.bird.reference.cruise_speed)


# --- bending panel ----------------------------------------------------------------------------


def _side_frame(geometry, group, i):
    """Root, unit shaft and unit dorsal normal of feather ``i`` of a left group, from its first segment."""
    c = geometry.corners[group][i, 0]  # root-outer, tip-outer, tip-inner, root-inner
    root = geometry.shafts[group][i, 0]
    e = geometry.shafts[group][i, -1] - root
    e = e / np.linalg.norm(e)
    n = np.cross(c[0] - c[3], c[1] - c[0])
    n = n - (n @ e) * e
    return root, e, n / np.linalg.norm(n)


class BendingPanel:
    """One feather in side view: its shaft unloaded, on a downstroke and on an upstroke, the bend per segment (§4)."""

    def __init__(self, ax):
        self.ax = ax
        (self.rest,) = ax.plot([], [], "--", color=REST_COLOR, lw=1.4, label="unloaded")
        (self.down,) = ax.plot([], [], "-o", color=DOWNSTROKE_COLOR, lw=2.4, ms=4, label="downstroke (air from below)")
        (self.up,) = ax.plot([], [], "-o", color=UPSTROKE_COLOR, lw=2.4, ms=4, label="upstroke (air from above)")
        self.labels = []
        self.info = ax.text(0.01, 0.03, "", transform=ax.transAxes, fontsize=8, va="bottom", ha="left",
                            bbox={"boxstyle": "round", "fc": "white", "ec": "0.8", "alpha": 0.9})
        ax.axhline(0.0, color="0.8", lw=0.6)
        ax.set_xlabel("along the unloaded shaft, root → tip (cm)", fontsize=8)
        ax.set_ylabel("deflection along the dorsal normal (cm)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(loc="upper left", fontsize=7, frameon=False)
        ax.grid(True, lw=0.3, alpha=0.5)
        self.moving = [self.down, self.up, self.info]
        self.length = None

    def set_feather(self, length_m, segments):
        """Fix the axes for a feather of this length (m) and segment count; returns True if they changed."""
        L = 100.0 * length_m
        changed = self.length != L
        self.length = L
        _fit_equal(self.ax, -0.04 * L, 1.08 * L, 0.4 * L)
        while len(self.labels) < 2 * segments:
            t = self.ax.text(0, 0, "", fontsize=7, ha="center")
            self.labels.append(t)
            self.moving.append(t)
        for t in self.labels[2 * segments:]:
            t.set_text("")
        return changed

    def update(self, rest, down, up, models, feather):
        """Draw feather ``feather`` from three :class:`FeatherGeometry` (unloaded, downstroke, upstroke) and the states."""
        group, row, i = _feather_index(models, feather)
        root, e, n = _side_frame(rest, group, i)
        K = models.feathers.segments
        coords = lambda g: 100.0 * (g.shafts[group][i] - root) @ np.stack([e, n], axis=1)  # noqa: E731
        self.rest.set_data(*coords(rest).T)
        lines = []
        for line, steady, color, va in ((self.down, down, DOWNSTROKE_COLOR, "bottom"), (self.up, up, UPSTROKE_COLOR, "top")):
            pts = coords(steady.geometry)
            line.set_data(*pts.T)
            bends, twist = _feather_angles(models, steady.state, feather)
            lines.append((bends, twist, pts))
        for k, (bends, twist, pts) in enumerate(lines):
            color, sign = (DOWNSTROKE_COLOR, 1) if k == 0 else (UPSTROKE_COLOR, -1)
            for j in range(K):
                mid = 0.5 * (pts[j] + pts[j + 1])
                t = self.labels[k * K + j]
                t.set_position((mid[0], mid[1] + sign * 0.06 * self.length))
                t.set_text(f"θ{j + 1} {math.degrees(bends[j]):+.1f}°")
                t.set_color(color)
                t.set_va("bottom" if sign > 0 else "top")
        (bd, twd, pd), (bu, twu, pu) = lines
        reach = 1.15 * max(np.abs(pd[:, 1]).max(), np.abs(pu[:, 1]).max()) + 0.06 * self.length
        self.rescaled = reach > self.ax.get_ylim()[1]
        if self.rescaled:  # a strong bend: widen with room to spare (the app then redraws its background)
            _fit_equal(self.ax, -0.04 * self.length, 1.08 * self.length, 1.3 * reach)
        tw = "" if twd is None else f";  twist ψ {math.degrees(twd):+.1f}° / {math.degrees(twu):+.1f}°"
        self.summary = (
            f"total bend θ1+…+θ{K}: {math.degrees(bd.sum()):+.1f}° (down) / {math.degrees(bu.sum()):+.1f}° (up){tw}\n"
            f"tip deflection {pd[-1, 1]:+.1f} / {pu[-1, 1]:+.1f} cm;  steady: max |rate| "
            f"{max(down.residual, up.residual):.0e} rad/s"
        )
        self.info.set_text(self.summary)
        label = feather.replace("_", " ")
        self.ax.set_title(f"{label} of the left wing: steady bend, c θ̇ = τ(θ) − k(1 + (θ/θ_ref)²) θ = 0 (§4)", fontsize=9)


def _fit_equal(ax, x0, x1, y_half):
    """Equal-aspect limits filling the axes' box: x at least ``[x0, x1]``, y at least ``±y_half``.

    Limits shaped like the box keep ``adjustable="box"`` from shrinking the axes.
    """
    fig = ax.get_figure()
    box = ax.get_position()
    ratio = (box.height * fig.get_figheight()) / max(box.width * fig.get_figwidth(), 1e-9)
    width = max(x1 - x0, 2.0 * y_half / ratio)
    middle = 0.5 * (x0 + x1)
    ax.set_xlim(middle - 0.5 * width, middle + 0.5 * width)
    ax.set_ylim(-0.5 * width * ratio, 0.5 * width * ratio)
    ax.set_aspect("equal", adjustable="box")


def _fix_range(ax, values, attr="ylim", minimum=5.0, pad=1.25):
    """Widen a symmetric axis range to hold ``values``; True if it changed (the cached background is then stale)."""
    need = max(minimum, float(np.nanmax(np.abs(values))) * pad if np.size(values) else minimum)
    lo, hi = getattr(ax, f"get_{attr}")()
    if need <= hi and hi <= 3 * need:
        return False
    top = float(np.ceil(need / 5.0) * 5.0)
    getattr(ax, f"set_{attr}")(-top, top)
    return True


class TwistBarsPanel:
    """Each primary's steady twist ψ about its shaft (Figure 3): downstroke vs upstroke, degrees."""

    def __init__(self, ax):
        self.ax = ax
        self.down = self.up = None
        ax.axhline(0.0, color="0.5", lw=0.7)
        ax.set_xlabel("primary (1 = at the wrist)", fontsize=8)
        ax.set_ylabel("twist ψ (degrees; + = leading edge up)", fontsize=8)
        ax.set_title("Figure 3: primaries twist about their shafts", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, axis="y", lw=0.3, alpha=0.5)
        self.moving = []

    def set_count(self, n):
        if self.down is not None and len(self.down) == n:
            return False
        for bars in (self.down, self.up):
            if bars is not None:
                bars.remove()
        i = np.arange(1, n + 1)
        self.down = self.ax.bar(i - 0.2, np.zeros(n), width=0.4, color=DOWNSTROKE_COLOR, label="downstroke")
        self.up = self.ax.bar(i + 0.2, np.zeros(n), width=0.4, color=UPSTROKE_COLOR, label="upstroke")
        self.ax.set_xticks(i)
        self.ax.set_xlim(0.4, n + 0.6)
        self.ax.set_ylim(-5, 5)
        self.ax.legend(fontsize=7, loc="upper left", frameon=False)
        self.moving = list(self.down) + list(self.up)
        return True

    def update(self, models, down, up):
        """Bars of the twist of every left primary in the two steady states; True if the y range changed."""
        n = models.feathers.feather_count["primaries"]
        values = []
        for bars, steady in ((self.down, down), (self.up, up)):
            psi = np.degrees([steady.state[models.feathers.state_names.index(f"primary_{k}_left.twist")] for k in range(1, n + 1)])
            for bar, v in zip(bars, psi):
                bar.set_height(v)
            values.append(psi)
        return _fix_range(self.ax, np.concatenate(values))


# --- Figure 3: the cut across the hand wing ------------------------------------------------------


class SectionPlane(NamedTuple):
    """A plane across the hand wing: through the middle of one primary, normal to its shaft (world, m).

    ``u`` points to the primary's outer (leading) vane, ``v`` along its
    dorsal normal; ``(u, v)`` are the section's drawing axes.
    """

    origin: np.ndarray
    normal: np.ndarray
    u: np.ndarray
    v: np.ndarray
    feather: int


def section_plane(geometry, feather_index, group="primaries_left") -> SectionPlane:
    """The :class:`SectionPlane` through the middle segment of feather ``feather_index`` (0-based) of ``group``."""
    corners = geometry.corners[group]
    if not 0 <= feather_index < corners.shape[0]:
        raise ParameterError("feather_index", feather_index, f"a feather of {group}, 0..{corners.shape[0] - 1}")
    c = corners[feather_index, corners.shape[1] // 2]
    e = (c[1] + c[2]) - (c[0] + c[3])
    e = e / np.linalg.norm(e)
    u = c[0] - c[3]
    u = u - (u @ e) * e
    u = u / np.linalg.norm(u)
    return SectionPlane(c.mean(axis=0), e, u, np.cross(u, e), feather_index)


def primary_sections(geometry, plane: SectionPlane, group="primaries_left"):
    """Where the plane cuts each feather's vane, and the slots between neighbours (Figure 3).

    Each vane segment is a flat quad; a feather's section is the chord
    where the plane crosses the first segment it cuts, in the plane's
    ``(u, v)`` coordinates. A slot is the narrowest gap between the sections
    of two neighbouring feathers: 0 where their vanes overlap in one plane
    (closed), > 0 where air can pass between them.

    Returns
    -------
    sections : dict of int -> (2, 2) array
        Feather index -> chord endpoints ``(u, v)``, m, for the feathers the plane cuts.
    slots : dict of (int, int) -> float
        Neighbouring pairs (both cut) -> slot width, m.
    """
    corners = geometry.corners[group]
    basis = np.stack([plane.u, plane.v], axis=1)
    sections = {}
    for i in range(corners.shape[0]):
        for quad in corners[i]:
            d = (quad - plane.origin) @ plane.normal
            points = []
            for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
                if (d[a] < 0.0) != (d[b] < 0.0):
                    points.append(quad[a] + d[a] / (d[a] - d[b]) * (quad[b] - quad[a]))
            if len(points) == 2:
                sections[i] = (np.array(points) - plane.origin) @ basis
                break
    slots = {(i, i + 1): _segment_distance(sections[i], sections[i + 1]) for i in sections if i + 1 in sections}
    return sections, slots


def _segment_distance(a, b) -> float:
    """Shortest distance between 2D segments ``a`` and ``b`` ((2, 2) each); 0 if they cross."""
    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    d1, d2 = cross(b[0], b[1], a[0]), cross(b[0], b[1], a[1])
    d3, d4 = cross(a[0], a[1], b[0]), cross(a[0], a[1], b[1])
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0

    def point_segment(p, s):
        t = np.clip((p - s[0]) @ (s[1] - s[0]) / max((s[1] - s[0]) @ (s[1] - s[0]), 1e-300), 0.0, 1.0)
        return float(np.linalg.norm(p - (s[0] + t * (s[1] - s[0]))))

    return min(point_segment(a[0], b), point_segment(a[1], b), point_segment(b[0], a), point_segment(b[1], a))


class SectionPanel:
    """The hand wing cut across one primary (Figure 3): the vanes' chords at rest and in one steady state, the slots."""

    def __init__(self, ax, color, title):
        from matplotlib.collections import LineCollection

        self.ax = ax
        self.color = color
        self.title = title
        self.rest = LineCollection([], colors=REST_COLOR, linewidths=1.2, linestyles="--")
        self.loaded = LineCollection([], colors=color, linewidths=2.6, capstyle="round")
        ax.add_collection(self.rest, autolim=False)
        ax.add_collection(self.loaded, autolim=False)
        (self.shafts,) = ax.plot([], [], "o", color="k", ms=2.5)
        self.names = []
        self.slot_texts = []
        self.info = ax.text(0.02, 0.03, "", transform=ax.transAxes, fontsize=7, va="bottom")
        ax.set_xlabel("u (cm): → outer vane, leading edge", fontsize=8)
        ax.set_ylabel("v (cm): dorsal ↑", fontsize=8)
        ax.text(0.99, 0.97, "from the cut primary's shaft", transform=ax.transAxes, fontsize=6, ha="right", va="top", color="0.4")
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3, alpha=0.5)
        self.moving = [self.loaded, self.shafts, self.info]

    def set_plane(self, width_m):
        """Fix the window for vanes about ``width_m`` wide."""
        w = 100.0 * width_m
        _fit_equal(self.ax, -2.4 * w, 2.4 * w, 0.75 * w)

    def _texts(self, pool, n, **style):
        while len(pool) < n:
            t = self.ax.text(0, 0, "", fontsize=7, ha="center", **style)
            pool.append(t)
            self.moving.append(t)
        for t in pool[n:]:
            t.set_text("")
        return pool[:n]

    def update(self, rest_sections, rest_slots, sections, slots, shafts, plane):
        """Draw the sections (cm); ``shafts`` maps feather index -> the shaft's point in the plane (u, v), m."""
        self.rest.set_segments([100.0 * s for s in rest_sections.values()])
        self.loaded.set_segments([100.0 * s for s in sections.values()])
        pts = np.array([100.0 * p for p in shafts.values()]) if shafts else np.zeros((0, 2))
        self.shafts.set_data(*(pts.T if len(pts) else ([], [])))
        xlim = self.ax.get_xlim()
        inside = {i: s for i, s in sections.items() if xlim[0] < 100.0 * s.mean(axis=0)[0] < xlim[1]}
        for t, (i, s) in zip(self._texts(self.names, len(inside), color=self.color), inside.items()):
            top = 100.0 * s[np.argmax(s[:, 1])]
            t.set_position((100.0 * s.mean(axis=0)[0], top[1] + 0.06 * self.ax.get_ylim()[1]))
            t.set_text(f"p{i + 1}")
            t.set_va("bottom")
        shown = {k: w for k, w in slots.items() if k[0] in inside and k[1] in inside}
        for t, ((i, j), w) in zip(self._texts(self.slot_texts, len(shown), color="k"), shown.items()):
            mid = 50.0 * (sections[i].mean(axis=0) + sections[j].mean(axis=0))
            t.set_position((mid[0], mid[1] - 0.12 * self.ax.get_ylim()[1]))
            t.set_text(f"{1000.0 * w:.0f}")
            t.set_va("top")
        widths = [1000.0 * w for w in slots.values()]
        rest = [1000.0 * w for w in rest_slots.values()]
        self.summary = (
            f"slots between neighbours (mm, black): mean {np.mean(widths):.1f}, max {np.max(widths):.1f}\n"
            f"unloaded (dashed): mean {np.mean(rest):.1f} mm" if widths and rest else "no neighbours cut"
        )
        self.info.set_text(self.summary)
        self.ax.set_title(f"{self.title}: cut across p{plane.feather + 1} at mid-length", fontsize=9)


def _shaft_points(geometry, plane, group="primaries_left"):
    """Where each shaft crosses the plane, (u, v) in m, for the feathers it crosses."""
    basis = np.stack([plane.u, plane.v], axis=1)
    out = {}
    for i, shaft in enumerate(geometry.shafts[group]):
        d = (shaft - plane.origin) @ plane.normal
        for k in range(len(d) - 1):
            if (d[k] < 0.0) != (d[k + 1] < 0.0):
                p = shaft[k] + d[k] / (d[k] - d[k + 1]) * (shaft[k + 1] - shaft[k])
                out[i] = (p - plane.origin) @ basis
                break
    return out


# --- Figure 7: overlap polygons -------------------------------------------------------------------


class OverlapPanel:
    """Figure 7, left wing from above: feathers, the polygons joining adjacent roots and tips, a_p, a_s, the scales (§4.4)."""

    def __init__(self, ax):
        from matplotlib.collections import PolyCollection

        self.ax = ax
        self.vanes = {row: PolyCollection([], facecolor="none", edgecolor=ROW_EDGES[row], linewidths=0.3, alpha=0.6)
                      for row in ("secondaries", "primaries")}
        self.polygons = {row: PolyCollection([], facecolor=ROW_COLORS[row], edgecolor=ROW_EDGES[row], linewidths=0.9, alpha=0.55)
                         for row in ("secondaries", "primaries")}
        for coll in (*self.polygons.values(), *self.vanes.values()):
            ax.add_collection(coll, autolim=False)
        (self.roots,) = ax.plot([], [], "o", color="k", ms=2.5, label="roots")
        (self.tips,) = ax.plot([], [], "^", color="k", ms=3, label="tips")
        self.info = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, va="bottom", ha="left", family="monospace",
                            bbox={"boxstyle": "round", "fc": "white", "ec": "0.8", "alpha": 0.9})
        ax.set_xlabel("← left wing tip     y (m)", fontsize=8)
        ax.set_ylabel("x forward (m)", fontsize=8)
        ax.set_title("Figure 7: overlap polygons (§4.4)", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.3, alpha=0.5)
        self.moving = [*self.polygons.values(), *self.vanes.values(), self.roots, self.tips, self.info]

    def set_bird(self, models):
        r = _reach(models)
        self.ax.set_xlim(-1.02 * r, 0.05 * r)
        self.ax.set_ylim(-0.62 * r, 0.3 * r)

    def update(self, geometry):
        """Draw the left wing of a :class:`FeatherGeometry` from above (world x-y, the left wing at the left)."""
        top = lambda a: np.stack([-a[..., 1], a[..., 0]], axis=-1)  # noqa: E731
        lines = []
        roots, tips = [], []
        for row, symbol, sym_sum in (("primaries", "a_p", "Σa_i"), ("secondaries", "a_s", "Σa_j")):
            key = f"{row}_left"
            r, t = geometry.roots[key], geometry.tips[key]
            quads = np.stack([r[:-1], t[:-1], t[1:], r[1:]], axis=1)
            self.polygons[row].set_verts(list(top(quads)))
            self.vanes[row].set_verts(list(top(geometry.corners[key].reshape(-1, 4, 3))))
            roots.append(r)
            tips.append(t)
            area, scale = geometry.areas[key], geometry.scales[key]
            lines.append(f"{symbol} = {area:.4f} m²  {sym_sum} = {area / scale:.4f} m²  s = {scale:.3f}")
        self.roots.set_data(*top(np.concatenate(roots)).T)
        self.tips.set_data(*top(np.concatenate(tips)).T)
        self.summary = "\n".join(lines)
        self.info.set_text(self.summary)


class ScaleCurvePanel:
    """The overlap scales of both wing rows against the wing spread (unloaded feathers), the current spread marked."""

    def __init__(self, ax):
        self.ax = ax
        (self.p,) = ax.plot([], [], color=ROW_EDGES["primaries"], lw=1.6, label="$s_p$ primaries")
        (self.s,) = ax.plot([], [], color=ROW_EDGES["secondaries"], lw=1.6, label="$s_s$ secondaries")
        (self.now,) = ax.plot([], [], "o", color="k", ms=4)
        self.cursor = ax.axvline(1.0, color="k", lw=0.7, ls=":")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("wing spread (0 folded, 1 spread)", fontsize=7)
        ax.set_ylabel("overlap scale s", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=6, loc="lower right", frameon=False)
        ax.grid(True, lw=0.3, alpha=0.5)
        self.moving = [self.now, self.cursor]

    def set_curve(self, spreads, s_p, s_s):
        self.p.set_data(spreads, s_p)
        self.s.set_data(spreads, s_s)
        self.ax.set_ylim(0, 1.1 * max(1e-3, max(np.max(s_p), np.max(s_s))))

    def update(self, spread, geometry):
        self.cursor.set_xdata([spread, spread])
        self.now.set_data([spread, spread], [geometry.scales["primaries_left"], geometry.scales["secondaries_left"]])


def overlap_scale_curve(bird="eagle", spreads=None):
    """``(spreads, s_p, s_s)``: the left wing's overlap scales (§4.4) of the unloaded feathers against the spread.

    Straight from :meth:`FeatherModel.geometry` at :func:`stream_pose` for each spread.
    """
    models = bird_models(bird)
    spreads = np.linspace(0.0, 1.0, 21) if spreads is None else np.asarray(spreads, dtype=float)
    fm = models.feathers
    tail_spread = float(rest_angles(models)[CONTROLLED_DOFS.index("tail_spread")])
    s_p, s_s = [], []
    for s in spreads:
        g = fm.geometry(stream_pose(models, float(s)), tail_spread, fm.initial_state())
        s_p.append(g.scales["primaries_left"])
        s_s.append(g.scales["secondaries_left"])
    return spreads, np.array(s_p), np.array(s_s)


# --- the feather figures -----------------------------------------------------------------------


class FeatherScene(NamedTuple):
    """One stream on both strokes: what the feather figures draw.

    ``rest`` is the unloaded geometry at the spread, ``down`` and ``up`` the
    steady states with the air from below (``+angle_deg``) and from above
    (``-angle_deg``), ``plane`` the cut across the hand wing.
    """

    models: BirdModels
    speed: float
    angle_deg: float
    spread: float
    rest: object
    down: SteadyFeathers
    up: SteadyFeathers
    plane: SectionPlane


def _cut_index(models, feather):
    """The primary the section cuts across: the chosen one if it is a primary, else the fourth from the tip."""
    n = models.feathers.feather_count["primaries"]
    if feather is not None and feather.startswith("primary_"):
        return int(feather.rsplit("_", 1)[1]) - 1
    return max(0, n - 4)


def feather_scene(bird="eagle", speed=None, angle_deg=10.0, spread=1.0, feather="primary_7", previous=None) -> FeatherScene:
    """Steady feathers on a downstroke (air from below at ``|angle_deg|``) and an upstroke (from above), §4.

    Parameters as :func:`feather_steady_state`; ``angle_deg`` is the
    stream angle's size, in [0, 90]. ``feather`` (``"primary_7"``...)
    chooses the primary the hand wing is cut across. ``previous``, a
    scene of the same bird at nearby conditions, is continued from
    (``start`` of :func:`feather_steady_state`).
    """
    models = bird_models(bird)
    angle_deg = _finite(angle_deg, "angle_deg")
    if not 0.0 <= angle_deg <= 90.0:
        raise ParameterError("angle_deg", angle_deg, "the stream angle's size in [0, 90] degrees (the sign is the stroke's)")
    speed = _default_speed(models) if speed is None else speed
    if feather is not None:
        _feather_index(models, feather)
    same = previous is not None and previous.models is models
    down = feather_steady_state(models, speed, angle_deg, spread, start=previous.down if same else None)
    up = feather_steady_state(models, speed, -angle_deg, spread, start=previous.up if same else None)
    fm = models.feathers
    rest = previous.rest if same and previous.spread == float(spread) else fm.geometry(down.q, down.tail_spread, fm.initial_state())
    plane = section_plane(rest, _cut_index(models, feather))
    return FeatherScene(models, float(speed), angle_deg, float(spread), rest, down, up, plane)


def _feather_length(models, feather):
    _, row, i = _feather_index(models, feather)
    return models.bird.feathers.row(row).lengths[i]


def plot_feather_bending(bird="eagle", feather="primary_10", speed=None, angle_deg=10.0, spread=1.0, ax=None):
    """One feather held in a stream, side view: its steady bend on a downstroke and an upstroke (§4).

    The bird is held still and level in air at ``speed`` coming from ahead
    and below at ``angle_deg`` (downstroke), then from above (upstroke).
    Each vane segment bends about an axis at its root until its angular
    spring balances the aerodynamic moment, the steady state of
    ``c θ̇ = τ(θ) - k (1 + (θ/θ_ref)²) θ`` (:func:`feather_steady_state`).

    Parameters
    ----------
    bird : str, path, Bird or BirdModels
    feather : str
        ``"primary_1"`` .. (left wing), ``"secondary_1"`` .., ``"rectrix_1"`` .. (left tail half):
        see :func:`feather_choices`.
    speed : float, optional
        m/s; the bird's cruise speed by default.
    angle_deg : float
        The stream angle's size, degrees, in [0, 90].
    spread : float
        Wing spread in [0, 1].
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        Lines: unloaded shaft (dashed), downstroke, upstroke (cm, along the
        unloaded shaft and its dorsal normal, true proportions); each
        segment's bend angle θ_j is written beside it.
    """
    models = bird_models(bird)
    _feather_index(models, feather)
    scene = feather_scene(models, speed, angle_deg, spread, feather)
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(8.0, 4.6), layout="constrained")
    panel = BendingPanel(ax)
    panel.set_feather(_feather_length(models, feather), models.feathers.segments)
    panel.update(scene.rest, scene.down, scene.up, models, feather)
    ax.figure.bird_panels = {"bending": panel}
    return ax.figure


def _section_views(scene):
    """Per stroke: the sections at rest and loaded, each relative to where the cut feather's own shaft crosses the plane.

    The whole hand wing bends up (or down) by centimetres; measured from the
    cut feather's shaft, what is left is how the neighbours sit against it:
    their twist and their bend relative to it.
    """
    def relative(geometry):
        sections, slots = primary_sections(geometry, scene.plane)
        shafts = _shaft_points(geometry, scene.plane)
        origin = shafts.get(scene.plane.feather, np.zeros(2))
        return ({i: s - origin for i, s in sections.items()}, slots, {i: p - origin for i, p in shafts.items()})

    rest_sections, rest_slots, _ = relative(scene.rest)
    out = []
    for steady in (scene.down, scene.up):
        sections, slots, shafts = relative(steady.geometry)
        out.append((rest_sections, rest_slots, sections, slots, shafts))
    return out


def _primary_width(models, index):
    return models.bird.feathers.row("primaries").widths[index]


def plot_primary_twist(bird="eagle", speed=None, angle_deg=20.0, spread=1.0, feather="primary_7", fig=None):
    """Figure 3: the primaries' twist on a downstroke and an upstroke, and the slots it opens (§4).

    Each primary's vane lies mostly behind its shaft, its aerodynamic centre
    (a quarter of the width behind the leading edge) ahead of it, so the
    normal force twists it about the shaft until the twist spring balances
    (:mod:`workbench.feathers`). Left: the steady twist ψ of every left
    primary on both strokes. Right: the hand wing cut across ``feather`` at
    mid-length, the vanes' chords at rest (dashed) and loaded, with the
    slot between neighbouring vanes in mm (0 = overlapping, closed).

    Parameters as :func:`feather_scene`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    scene = feather_scene(bird, speed, angle_deg, spread, feather)
    models = scene.models
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(12.0, 4.4))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.0, 1.15, 1.15], left=0.06, right=0.99, bottom=0.14, top=0.86, wspace=0.3)
    bars = TwistBarsPanel(fig.add_subplot(grid[0, 0]))
    bars.set_count(models.feathers.feather_count["primaries"])
    bars.update(models, scene.down, scene.up)
    panels = {"twist": bars}
    for k, (name, color, title) in enumerate((("down", DOWNSTROKE_COLOR, "downstroke"), ("up", UPSTROKE_COLOR, "upstroke"))):
        panel = SectionPanel(fig.add_subplot(grid[0, k + 1]), color, title)
        panel.set_plane(_primary_width(models, scene.plane.feather))
        panel.update(*_section_views(scene)[k], scene.plane)
        panels[name] = panel
    fig.suptitle(f"{models.bird.name}: air {scene.speed:.1f} m/s at ±{scene.angle_deg:.0f}°, wing spread {scene.spread:.2f}", fontsize=10)
    fig.bird_panels = panels
    return fig


def plot_overlap_areas(bird="eagle", spread=1.0, fig=None):
    """Figure 7: the overlap polygons of the left wing's primaries and secondaries, their areas and scales (§4.4).

    Adjacent feathers' roots and tips are joined into quadrilaterals; their
    areas add up to ``a_p`` (primaries) and ``a_s`` (secondaries), and every
    segment's area is scaled by ``s = a_p / Σ a_i`` (``a_s / Σ a_j``)
    (:meth:`FeatherModel.geometry`, unloaded feathers). Right: both scales
    against the wing spread, the current spread marked.

    Parameters
    ----------
    bird : str, path, Bird or BirdModels
    spread : float
        Wing spread in [0, 1] (:func:`stream_pose`).
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    models = bird_models(bird)
    q = stream_pose(models, spread)
    fm = models.feathers
    geometry = fm.geometry(q, float(rest_angles(models)[CONTROLLED_DOFS.index("tail_spread")]), fm.initial_state())
    if fig is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(10.0, 4.8))
    grid = fig.add_gridspec(1, 2, width_ratios=[1.7, 1.0], left=0.07, right=0.98, bottom=0.12, top=0.88, wspace=0.25)
    overlap = OverlapPanel(fig.add_subplot(grid[0, 0]))
    overlap.set_bird(models)
    overlap.update(geometry)
    curve = ScaleCurvePanel(fig.add_subplot(grid[0, 1]))
    curve.set_curve(*overlap_scale_curve(models))
    curve.update(float(spread), geometry)
    curve.ax.set_title("overlap scale as the wing folds", fontsize=9)
    fig.suptitle(f"{models.bird.name}, wing spread {float(spread):.2f}", fontsize=10)
    fig.bird_panels = {"overlap": overlap, "scales": curve}
    return fig


def explore_feathers(bird="eagle"):
    """Live feathers in a stream (§4, §4.4; Figures 3 and 7).

    The bird is held still and level; the air comes at ``speed`` from ahead
    and from below (downstroke) or above (upstroke) at the stream angle.
    Panels: the chosen feather's steady bend on both strokes (side view);
    the primaries' twist (Figure 3) and the hand wing cut across a primary,
    showing the slots the twist opens; the overlap polygons of Figure 7 with
    ``a_p``, ``a_s`` and the scales, and the scales against the spread.

    Parameters
    ----------
    bird : str
        Initial bird, one of :func:`workbench.birds.available_birds`.

    Returns
    -------
    BirdAppBox
        ``.controls``: ``speed`` (m/s), ``angle`` (degrees), ``spread``,
        ``feather`` (dropdown of :func:`feather_choices`), ``bird``;
        ``.scene`` is the last :class:`FeatherScene` drawn.
    """
    import ipywidgets as widgets

    models = bird_models(bird)
    fig = _app_figure((13.0, 8.6))
    grid = fig.add_gridspec(1, 2, width_ratios=[1.8, 1.1], left=0.05, right=0.99, bottom=0.07, top=0.93, wspace=0.16)
    left = grid[0, 0].subgridspec(3, 1, height_ratios=[1.5, 0.75, 0.75], hspace=0.55)
    right = grid[0, 1].subgridspec(2, 1, height_ratios=[1.0, 1.0], hspace=0.35)
    bending = BendingPanel(fig.add_subplot(left[0]))
    down = SectionPanel(fig.add_subplot(left[1]), DOWNSTROKE_COLOR, "downstroke")
    up = SectionPanel(fig.add_subplot(left[2]), UPSTROKE_COLOR, "upstroke")
    bars = TwistBarsPanel(fig.add_subplot(right[0]))
    corner = right[1].subgridspec(1, 2, width_ratios=[2.2, 1.0], wspace=0.4)
    overlap = OverlapPanel(fig.add_subplot(corner[0, 0]))
    curve = ScaleCurvePanel(fig.add_subplot(corner[0, 1]))
    title = fig.suptitle("", fontsize=10)
    panels = {"bending": bending, "twist": bars, "down": down, "up": up, "overlap": overlap, "scales": curve}
    for p in (bending, down, up, overlap):  # their numbers go to the readout: text is the slowest thing to draw
        p.info.set_visible(False)
        p.moving.remove(p.info)

    cruise = _default_speed(models)
    slider = lambda d, v, lo, hi, step, fmt: widgets.FloatSlider(  # noqa: E731
        value=v, min=lo, max=hi, step=step, description=d, readout_format=fmt, continuous_update=True,
        style={"description_width": "150px"}, layout={"width": "420px"})
    controls = {
        "speed": slider("air speed (m/s)", round(cruise, 1), 0.0, round(2.0 * cruise, 1), 0.1, ".1f"),
        "angle": slider("stream angle ±α (deg)", 10.0, 0.0, 60.0, 1.0, ".0f"),
        "spread": slider("wing spread (0 folded)", 1.0, 0.0, 1.0, 0.02, ".2f"),
        "feather": widgets.Dropdown(options=feather_choices(models), value=_default_feather(models), description="feather"),
        "bird": widgets.Dropdown(options=list(_bird_names()), value=models.bird.name, description="bird"),
    }
    state = {"models": models, "feather": None}

    def configure(app, m):
        """Axes that depend on the bird and the feather (then the cached background is redrawn)."""
        feather = controls["feather"].value
        bending.set_feather(_feather_length(m, feather), m.feathers.segments)
        bars.set_count(m.feathers.feather_count["primaries"])
        cut = _cut_index(m, feather)
        for p in (down, up):
            p.set_plane(_primary_width(m, cut))
        overlap.set_bird(m)
        curve.set_curve(*overlap_scale_curve(m))
        title.set_text(f"the {m.bird.name} held still in a stream: air from below (downstroke) and from above (upstroke)")
        app.set_moving([a for p in panels.values() for a in p.moving])
        state["feather"], state["models"] = feather, m

    def update(app):
        m = state["models"]
        if state["feather"] != controls["feather"].value:
            configure(app, m)
        scene = feather_scene(m, controls["speed"].value, controls["angle"].value, controls["spread"].value,
                              controls["feather"].value, previous=getattr(app, "scene", None))
        bending.update(scene.rest, scene.down, scene.up, m, controls["feather"].value)
        if bending.rescaled:
            app.invalidate()
        if bars.update(m, scene.down, scene.up):
            app.invalidate()
        for panel, view in zip((down, up), _section_views(scene)):
            panel.update(*view, scene.plane)
        overlap.update(scene.rest)
        curve.update(scene.spread, scene.rest)
        app.readout.value = _feather_readout(scene, bending, down, up, overlap)
        app.scene, app.models = scene, m

    rows = [
        widgets.HBox([controls["speed"], controls["angle"]]),
        widgets.HBox([controls["spread"], controls["feather"], controls["bird"]]),
    ]
    note = "The feathers settle only where the model's bend and twist laws have a stable steady state."
    app = _make_bird_app(fig, controls, update, rows, [], triggers=("speed", "angle", "spread", "feather"), error_note=note)
    app.panels = panels
    configure(app, models)

    def on_bird(change):
        try:
            m = bird_models(change.new)
            feather_stream(m)
        except WorkbenchError as err:
            from workbench.viz.wingbeat import _error_html

            app.status.value = _error_html(err, "Check the bird file named in the message.")
            return
        with app.hold():
            state["models"] = m
            cruise = _default_speed(m)
            _set_slider(controls["speed"], 0.0, round(2.0 * cruise, 1), round(cruise, 1))
            choices = feather_choices(m)
            keep = controls["feather"].value if controls["feather"].value in [n for _, n in choices] else _default_feather(m)
            controls["feather"].options = choices
            controls["feather"].value = keep
            configure(app, m)

    controls["bird"].observe(on_bird, names="value")
    app.refresh()
    return app


def _feather_readout(scene, bending, down, up, overlap):
    """The app's numbers as HTML (drawn by the browser, not by matplotlib)."""
    import html

    def block(title, text):
        return f"<b>{title}</b><br>" + html.escape(text).replace("\n", "<br>")

    parts = [
        block(f"air {scene.speed:.1f} m/s at ±{scene.angle_deg:.0f}°, wing spread {scene.spread:.2f}", bending.summary),
        block("downstroke cut", down.summary),
        block("upstroke cut", up.summary),
        block("Figure 7 (unloaded feathers)", overlap.summary),
    ]
    cells = "".join(f"<td style='vertical-align:top;padding-right:18px'>{p}</td>" for p in parts)
    return f"<table style='font-size:11px'><tr>{cells}</tr></table>"
