"""Figure 2: a bird's skeleton, joints, joint axes and feathers in one pose (§4).

:func:`plot_skeleton` draws it (in 3D, as a top/front/side three-view, or
both, with a gauge of every DOF against its joint limits). Each part is a
"panel" that creates its artists once and then moves their data
(``update``), so that the skeleton app (:func:`workbench.viz.bird_apps.explore_skeleton`)
redraws the same figure in place; ``panel.moving`` lists the artists an
update changes.
"""

from __future__ import annotations

import numpy

from workbench.errors import ParameterError
from workbench.viz.bird_pose import TRUNK_ROTATIONS, BirdPose, bird_models, bird_reach, skeleton_pose
from workbench.viz.bird_style import AXIS_COLORS, ROW_COLORS, ROW_EDGES, TRUNK_COLOR, bone_colors, compact_dof_label, joint_kind
from workbench.wingbeat import CONTROLLED_DOFS


def _feather_rows(geometry):
    """Segment quads (n, 4, 3) per row, both sides (and both tail halves) together."""
    rows = {}
    for name, corners in geometry.corners.items():
        row = name.rsplit("_", 1)[0]
        rows.setdefault(row, []).append(corners.reshape(-1, 4, 3))
    return {row: numpy.concatenate(parts) for row, parts in rows.items()}


# --- Figure 2 panels -------------------------------------------------------------------------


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
        self.bones = Line3DCollection([], linewidths=3.4, capstyle="round", colors=bone_colors())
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
        r = bird_reach(models)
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
            self.axes_lines.set_segments([numpy.array([p, p + L * a]) for p, a in zip(pose.joints, pose.joint_axes)])
            self.axes_lines.set_color([AXIS_COLORS[joint_kind(d)] for d in pose.joint_dofs])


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
            bones = LineCollection([], linewidths=2.6, capstyle="round", colors=bone_colors())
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
        r = bird_reach(models)
        for ax, (_, h, sign, v, *_rest) in zip(self.axes, self.views):
            ax.set_xlim(-r, r)
            ax.set_ylim((-0.6 * r, 0.6 * r) if v == 2 else (-r, r))

    def update(self, pose: BirdPose):
        rows3 = _feather_rows(pose.feathers)
        for rows, trunk, bones, joints, h, sign, v in self.items:
            project = lambda a: numpy.stack([sign * a[..., h], a[..., v]], axis=-1)  # noqa: E731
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
        labels = [compact_dof_label(d) for d in CONTROLLED_DOFS] + [d.replace("_", " ") for d in self.extra]
        n = len(labels)
        self.y = numpy.arange(n)[::-1].astype(float)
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
        ax.set_xticks(numpy.arange(-180, 181, 90))
        ax.set_ylim(-0.7, n - 0.3)
        ax.tick_params(axis="x", labelsize=7)
        ax.set_xlabel("degrees; grey bar = joint limits [$q_{lo}$, $q_{hi}$]", fontsize=7)
        ax.set_title("DOFs and joint limits (§4.1)", fontsize=9)
        self.moving = [self.dots, *self.values]
        self.set_bird(models)

    def set_bird(self, models):
        sk = models.skeleton
        free = len(self.extra)
        self.lo = numpy.concatenate([numpy.degrees(sk.q_lo), numpy.full(free, -180.0)])
        self.hi = numpy.concatenate([numpy.degrees(sk.q_hi), numpy.full(free, 180.0)])
        self.bars.set_segments([numpy.array([[a, y], [b, y]]) for a, b, y in zip(self.lo, self.hi, self.y)])
        for k, ((left, right), a, b, y) in enumerate(zip(self.ends, self.lo, self.hi, self.y)):
            left.set_position((a - 4, y))
            right.set_position((b + 4, y))
            is_free = k >= len(CONTROLLED_DOFS)
            left.set_text("" if is_free else f"{a:.0f}")
            right.set_text("free" if is_free else f"{b:.0f}")

    def update(self, angles, extra=()):
        deg = numpy.degrees(numpy.concatenate([numpy.asarray(angles, float).reshape(-1), numpy.asarray(extra, float).reshape(-1)]))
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
    panels = skeleton_layout(fig, models, view, show_axes)
    update_skeleton_panels(panels, pose, trunk)
    fig.suptitle(f"Figure 2: the {models.bird.name}'s skeleton — 11 links, 21 DOFs (§4)", fontsize=11)
    fig.bird_panels = panels
    return fig


def skeleton_layout(fig, models, view, show_axes, show_values=True) -> dict:
    """The panels of Figure 2 on an empty figure, by name (``"3d"``, ``"limits"``, ``"three"``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    models : BirdModels
    view : {"3d", "three", "both"}
        As for :func:`plot_skeleton`.
    show_axes : bool
        Draw the joint axes (and their legend).
    show_values : bool
        Print each angle beside the limits gauge.
    """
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


def update_skeleton_panels(panels, pose: BirdPose, trunk):
    """Move the panels of :func:`skeleton_layout` to ``pose``; ``trunk`` is its (roll, pitch, yaw), rad."""
    if "3d" in panels:
        panels["3d"].update(pose)
        panels["limits"].update(pose.angles, trunk)
    if "three" in panels:
        panels["three"].update(pose)
