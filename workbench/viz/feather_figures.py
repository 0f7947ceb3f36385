"""Figures of the flight feathers held in a stream (§4, §4.4; Figures 3 and 7).

* :func:`plot_feather_bending` -- one feather in side view: its steady bend
  on a downstroke (air from below) and an upstroke (air from above).
* :func:`plot_primary_twist` -- Figure 3: the primaries' twist on both
  strokes, and a cut across the hand wing showing the slots it opens.
* :func:`plot_overlap_areas` -- Figure 7: the overlap polygons of adjacent
  feathers, their areas ``a_p``, ``a_s`` and the overlap scales ``s``.

The numbers come from :mod:`workbench.viz.feather_states`. Each part of a
figure is a "panel" that creates its artists once and moves their data
(``update``), so that the feather app
(:func:`workbench.viz.bird_apps.explore_feathers`) redraws one figure in
place; ``panel.moving`` lists the artists an update changes.
"""

from __future__ import annotations

import math

import numpy

from workbench.viz.bird_pose import bird_models, bird_reach, rest_angles
from workbench.viz.bird_style import DOWNSTROKE_COLOR, REST_COLOR, ROW_COLORS, ROW_EDGES, UPSTROKE_COLOR
from workbench.viz.feather_states import (
    feather_angles,
    feather_length,
    feather_scene,
    locate_feather,
    overlap_scale_curve,
    primary_width,
    section_views,
    side_frame,
    stream_pose,
)
from workbench.wingbeat import CONTROLLED_DOFS

# --- bending panel ----------------------------------------------------------------------------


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
            t = self.ax.text(0, 0, "", fontsize=9, ha="center")
            self.labels.append(t)
            self.moving.append(t)
        for t in self.labels[2 * segments:]:
            t.set_text("")
        return changed

    def update(self, rest, down, up, models, feather):
        """Draw feather ``feather`` from three :class:`FeatherGeometry` (unloaded, downstroke, upstroke) and the states."""
        group, row, i = locate_feather(models, feather)
        root, e, n = side_frame(rest, group, i)
        K = models.feathers.segments
        coords = lambda g: 100.0 * (g.shafts[group][i] - root) @ numpy.stack([e, n], axis=1)  # noqa: E731
        self.rest.set_data(*coords(rest).T)
        lines = []
        for line, steady, color, va in ((self.down, down, DOWNSTROKE_COLOR, "bottom"), (self.up, up, UPSTROKE_COLOR, "top")):
            pts = coords(steady.geometry)
            line.set_data(*pts.T)
            bends, twist = feather_angles(models, steady.state, feather)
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
        reach = 1.15 * max(numpy.abs(pd[:, 1]).max(), numpy.abs(pu[:, 1]).max()) + 0.06 * self.length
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
    need = max(minimum, float(numpy.nanmax(numpy.abs(values))) * pad if numpy.size(values) else minimum)
    lo, hi = getattr(ax, f"get_{attr}")()
    if need <= hi and hi <= 3 * need:
        return False
    top = float(numpy.ceil(need / 5.0) * 5.0)
    getattr(ax, f"set_{attr}")(-top, top)
    return True


# --- Figure 3: the twist and the cut across the hand wing -------------------------------------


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
        i = numpy.arange(1, n + 1)
        self.down = self.ax.bar(i - 0.2, numpy.zeros(n), width=0.4, color=DOWNSTROKE_COLOR, label="downstroke")
        self.up = self.ax.bar(i + 0.2, numpy.zeros(n), width=0.4, color=UPSTROKE_COLOR, label="upstroke")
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
            psi = numpy.degrees([steady.state[models.feathers.state_names.index(f"primary_{k}_left.twist")] for k in range(1, n + 1)])
            for bar, v in zip(bars, psi):
                bar.set_height(v)
            values.append(psi)
        return _fix_range(self.ax, numpy.concatenate(values))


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
            t = self.ax.text(0, 0, "", fontsize=9, ha="center", **style)
            pool.append(t)
            self.moving.append(t)
        for t in pool[n:]:
            t.set_text("")
        return pool[:n]

    def update(self, rest_sections, rest_slots, sections, slots, shafts, plane):
        """Draw the sections (cm); ``shafts`` maps feather index -> the shaft's point in the plane (u, v), m."""
        self.rest.set_segments([100.0 * s for s in rest_sections.values()])
        self.loaded.set_segments([100.0 * s for s in sections.values()])
        pts = numpy.array([100.0 * p for p in shafts.values()]) if shafts else numpy.zeros((0, 2))
        self.shafts.set_data(*(pts.T if len(pts) else ([], [])))
        xlim = self.ax.get_xlim()
        inside = {i: s for i, s in sections.items() if xlim[0] < 100.0 * s.mean(axis=0)[0] < xlim[1]}
        for t, (i, s) in zip(self._texts(self.names, len(inside), color=self.color), inside.items()):
            top = 100.0 * s[numpy.argmax(s[:, 1])]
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
            f"slots between neighbours (mm, black): mean {numpy.mean(widths):.1f}, max {numpy.max(widths):.1f}\n"
            f"unloaded (dashed): mean {numpy.mean(rest):.1f} mm" if widths and rest else "no neighbours cut"
        )
        self.info.set_text(self.summary)
        self.ax.set_title(f"{self.title}: cut across p{plane.feather + 1} at mid-length", fontsize=9)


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
        r = bird_reach(models)
        self.ax.set_xlim(-1.02 * r, 0.05 * r)
        self.ax.set_ylim(-0.62 * r, 0.3 * r)

    def update(self, geometry):
        """Draw the left wing of a :class:`FeatherGeometry` from above (world x-y, the left wing at the left)."""
        top = lambda a: numpy.stack([-a[..., 1], a[..., 0]], axis=-1)  # noqa: E731
        lines = []
        roots, tips = [], []
        for row, symbol, sym_sum in (("primaries", "a_p", "Σa_i"), ("secondaries", "a_s", "Σa_j")):
            key = f"{row}_left"
            r, t = geometry.roots[key], geometry.tips[key]
            quads = numpy.stack([r[:-1], t[:-1], t[1:], r[1:]], axis=1)
            self.polygons[row].set_verts(list(top(quads)))
            self.vanes[row].set_verts(list(top(geometry.corners[key].reshape(-1, 4, 3))))
            roots.append(r)
            tips.append(t)
            area, scale = geometry.areas[key], geometry.scales[key]
            lines.append(f"{symbol} = {area:.4f} m²  {sym_sum} = {area / scale:.4f} m²  s = {scale:.3f}")
        self.roots.set_data(*top(numpy.concatenate(roots)).T)
        self.tips.set_data(*top(numpy.concatenate(tips)).T)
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
        self.ax.set_ylim(0, 1.1 * max(1e-3, max(numpy.max(s_p), numpy.max(s_s))))

    def update(self, spread, geometry):
        self.cursor.set_xdata([spread, spread])
        self.now.set_data([spread, spread], [geometry.scales["primaries_left"], geometry.scales["secondaries_left"]])


# --- the feather figures -----------------------------------------------------------------------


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
    locate_feather(models, feather)
    scene = feather_scene(models, speed, angle_deg, spread, feather)
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(8.0, 4.6), layout="constrained")
    panel = BendingPanel(ax)
    panel.set_feather(feather_length(models, feather), models.feathers.segments)
    panel.update(scene.rest, scene.down, scene.up, models, feather)
    ax.figure.bird_panels = {"bending": panel}
    return ax.figure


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
        panel.set_plane(primary_width(models, scene.plane.feather))
        panel.update(*section_views(scene)[k], scene.plane)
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
