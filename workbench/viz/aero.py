"""Figures and a live widget for the aerodynamics of §4.4 (Figure 8).

Static figures (return a :class:`matplotlib.figure.Figure`; pass ``ax`` to
draw into your own):

* :func:`plot_coefficient_curves` -- Figure 8: c_l, c_d (and c_l/c_d) against
  the angle of attack, characteristic points marked.
* :func:`plot_segment_in_stream` -- one flat vane segment in side view, the
  air coming from the left, with its lift and drag arrows in newtons.

Widget app: :func:`explore_lift_and_drag` (a :class:`LiftDragExplorer`, an
``ipywidgets.VBox``): drag the characteristic points of a bird's curves, and
the angle of attack, air speed and area of one segment.

Each figure is drawn by a small "panel" that creates its artists once and then
only moves their data (``update``). The app keeps one figure and re-renders
it to PNG (Agg) into an ``ipywidgets.Output`` on every change, so it needs no
particular matplotlib backend and pyplot never shows the app's figure twice.

Angles are shown in degrees, as the paper gives the points; the model works
in radians.
"""

from __future__ import annotations

import html
import math
import os
import re
import time

import numpy

from workbench import aero
from workbench.errors import WorkbenchError

LIFT_COLOR = "tab:blue"
DRAG_COLOR = "tab:red"
RATIO_COLOR = "0.45"
PLATE_COLOR = "0.15"
AIR_COLOR = "tab:cyan"

#: Figure resolution of the app: low enough that a redraw stays near 0.05 s.
APP_DPI = 72

# Side view: arrows are drawn this many chord lengths per unit coefficient.
_ARROW_PER_COEFFICIENT = 0.4


def _new_axes(figsize=(6.4, 4.2)):
    """A new pyplot figure (so it shows inline in notebooks and with ``plt.show()``)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return fig, ax


def _default_curves(lift, drag):
    """The eagle's curves (Table 2) where none are given."""
    if lift is None or drag is None:
        from workbench.birds import load_bird

        eagle = load_bird("eagle")
        lift = eagle.lift if lift is None else lift
        drag = eagle.drag if drag is None else drag
    return lift, drag


# --- Figure 8: coefficient curves ----------------------------------------------------------


class CoefficientPanel:
    """Figure 8 on one axes: c_l and c_d, their points, and c_l/c_d on a right-hand axis."""

    def __init__(self, ax, n=721, show_ratio=True):
        self.ax = ax
        self.deg = numpy.linspace(-90.0, 90.0, n)
        self.theta = numpy.radians(self.deg)
        ax.axhline(0.0, color="0.6", lw=0.7)
        ax.axvline(0.0, color="0.6", lw=0.7)
        (self.lift_line,) = ax.plot([], [], color=LIFT_COLOR, lw=2.2, label=r"lift $c_l(\theta)$")
        (self.drag_line,) = ax.plot([], [], color=DRAG_COLOR, lw=2.2, label=r"drag $c_d(\theta)$")
        (self.lift_points,) = ax.plot([], [], "o", color=LIFT_COLOR, ms=6, mec="k", mew=0.7, zorder=5)
        (self.drag_points,) = ax.plot([], [], "s", color=DRAG_COLOR, ms=6, mec="k", mew=0.7, zorder=5)
        self.lift_labels: list = []
        self.drag_labels: list = []
        # The segment's current angle of attack (the app moves it).
        self.cursor = ax.axvline(0.0, color="k", lw=0.9, ls=":", visible=False)
        (self.cursor_points,) = ax.plot([], [], "o", color="k", ms=4, zorder=6)
        handles = [self.lift_line, self.drag_line]
        self.ratio_ax = None
        if show_ratio:
            self.ratio_ax = ax.twinx()
            (self.ratio_line,) = self.ratio_ax.plot(
                [], [], color=RATIO_COLOR, lw=1.3, ls="--", label=r"$c_l/c_d$ (right axis)"
            )
            self.ratio_ax.set_ylabel(r"lift-to-drag ratio $c_l/c_d$", color=RATIO_COLOR)
            self.ratio_ax.tick_params(axis="y", colors=RATIO_COLOR)
            handles.append(self.ratio_line)
        ax.set_xlim(-96.0, 96.0)  # a little room so the points at ±90° show whole
        ax.set_xticks(numpy.arange(-90, 91, 30))
        ax.set_xlabel(r"angle of attack $\theta$ (degrees)")
        ax.set_ylabel("coefficient")
        ax.set_title("Figure 8: lift and drag coefficients (§4.4)")
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.33, 1.0), fontsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)

    @staticmethod
    def _sync_labels(ax, labels, points, prefix, color, below):
        """One text label per point (``x0``, ``y1``...), re-made only when the count changes.

        Lift labels sit above left of their points, drag labels below right,
        so the two sets do not collide where the curves cross near θ = 0.
        """
        while len(labels) > len(points):
            labels.pop().remove()
        while len(labels) < len(points):
            labels.append(ax.annotate("", (0, 0), xytext=(0, 0), textcoords="offset points", fontsize=10,
                                      color=color, ha="left" if below else "right", va="top" if below else "bottom"))
        for i, (label, (angle, value)) in enumerate(zip(labels, points)):
            label.set_text(f"{prefix}{i}")
            label.xy = (angle, value)
            label.set_position((4, -5) if below else (-4, 5))

    def update(self, lift, drag, theta_deg=None):
        """Redraw for curves ``lift``, ``drag``; ``theta_deg`` marks a segment's angle."""
        cl, cd = lift(self.theta), drag(self.theta)
        self.lift_line.set_data(self.deg, cl)
        self.drag_line.set_data(self.deg, cd)
        self.lift_points.set_data(*zip(*lift.points))
        self.drag_points.set_data(*zip(*drag.points))
        self._sync_labels(self.ax, self.lift_labels, lift.points, "x", LIFT_COLOR, below=False)
        self._sync_labels(self.ax, self.drag_labels, drag.points, "y", DRAG_COLOR, below=True)
        values = numpy.concatenate([cl, cd])
        pad = 0.12 * max(float(numpy.ptp(values)), 0.5)
        wanted = (float(values.min()) - pad, float(values.max()) + 2 * pad)
        self.ax.set_ylim(*_steady_range(self.ax.get_ylim(), wanted))
        if self.ratio_ax is not None:
            # Where c_d is (nearly) zero the ratio is unbounded: leave a gap.
            ratio = numpy.where(numpy.abs(cd) > 1e-6, cl / numpy.where(numpy.abs(cd) > 1e-6, cd, 1.0), numpy.nan)
            self.ratio_line.set_data(self.deg, ratio)
            finite = ratio[numpy.isfinite(ratio)]
            if finite.size:
                lo, hi = float(finite.min()), float(finite.max())
                span = max(hi - lo, 1.0)
                self.ratio_ax.set_ylim(*_steady_range(self.ratio_ax.get_ylim(), (lo - 0.08 * span, hi + 0.25 * span)))
        if theta_deg is None:
            self.cursor.set_visible(False)
            self.cursor_points.set_data([], [])
        else:
            theta = math.radians(theta_deg)
            self.cursor.set_visible(True)
            self.cursor.set_xdata([theta_deg, theta_deg])
            self.cursor_points.set_data([theta_deg, theta_deg], [lift(theta), drag(theta)])


def plot_coefficient_curves(lift=None, drag=None, ax=None, show_ratio=True):
    """Figure 8: lift and drag coefficients against the angle of attack (§4.4).

    Parameters
    ----------
    lift, drag : workbench.aero.CoefficientCurve, optional
        The curves; the eagle's (Table 2) when omitted.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when omitted.
    show_ratio : bool
        Also draw c_l/c_d, dashed, on a right-hand axis.

    Returns
    -------
    matplotlib.figure.Figure
        Lines c_l(θ), c_d(θ) over θ in [-90°, 90°], the characteristic points
        labelled ``x0..`` (lift) and ``y0..`` (drag) as in the paper.
    """
    lift, drag = _default_curves(lift, drag)
    if ax is None:
        _, ax = _new_axes()
    CoefficientPanel(ax, show_ratio=show_ratio).update(lift, drag)
    return ax.figure


# --- one segment in the air stream -------------------------------------------------------


def segment_in_stream(angle_deg, speed, area, lift, drag, scale=1.0, rho=aero.AIR_DENSITY):
    """Air, normal and forces of a flat segment held at ``angle_deg`` in a stream along +x.

    The air moves along +x (it comes from the left in the side view); the
    segment's leading edge faces the air, pitched up by the angle, so that
    its dorsal normal is ``n = (sin θ, 0, cos θ)`` and :func:`aero.angle_of_attack`
    gives back θ. The forces come from :func:`aero.segment_forces`.

    Returns
    -------
    dict with ``v_air``, ``n`` (3-vectors), ``theta`` (rad), ``cl``, ``cd``,
    ``f_lift``, ``f_drag`` (3-vectors, N) and ``dynamic_force`` = ½ ρ s a |v|² (N).
    """
    theta = math.radians(angle_deg)
    v_air = numpy.array([speed, 0.0, 0.0])
    n = numpy.array([math.sin(theta), 0.0, math.cos(theta)])
    f_lift, f_drag = aero.segment_forces(v_air, n, area, scale, rho, lift, drag)
    return {
        "v_air": v_air,
        "n": n,
        "theta": aero.angle_of_attack(v_air, n),
        "cl": lift(theta),
        "cd": drag(theta),
        "f_lift": f_lift,
        "f_drag": f_drag,
        "dynamic_force": 0.5 * rho * scale * area * speed**2,
    }


class SegmentPanel:
    """Side view (x right, z up) of a flat segment in the air stream, with its forces."""

    def __init__(self, ax):
        from matplotlib.patches import Arc, FancyArrowPatch

        self.ax = ax
        self.label_size = 8.0  #: font size of the numbers under the panel (points); an app raises it to read at 9 pt
        for z in numpy.linspace(-0.9, 0.9, 5):
            ax.annotate("", xy=(-1.3, z), xytext=(-1.85, z),
                        arrowprops=dict(arrowstyle="->", color=AIR_COLOR, lw=1.4))
        self.air_text = ax.text(-1.57, 1.08, "", ha="center", va="bottom", color="tab:cyan", fontsize=9)
        ax.plot([-1.0, 1.0], [0.0, 0.0], color="0.6", lw=0.8, ls="--")  # the flow direction through the centre
        (self.plate,) = ax.plot([], [], color=PLATE_COLOR, lw=5, solid_capstyle="round")
        (self.leading_edge,) = ax.plot([], [], "o", color=PLATE_COLOR, ms=7)
        self.arc = Arc((0.0, 0.0), 0.9, 0.9, theta1=180.0, theta2=180.0, color="k", lw=1.0)
        ax.add_patch(self.arc)
        self.theta_text = ax.text(0.0, 0.0, "", fontsize=10, ha="right", va="center")

        def arrow(color, lw=2.5, style="-|>"):
            patch = FancyArrowPatch((0, 0), (0, 0), arrowstyle=style, mutation_scale=18, color=color, lw=lw,
                                    shrinkA=0, shrinkB=0, zorder=4)
            ax.add_patch(patch)
            return patch

        self.normal = arrow("0.45", lw=1.2, style="->")
        self.normal_text = ax.text(0.0, 0.0, "n (dorsal)", fontsize=8, color="0.35", ha="center", va="center")
        self.lift_arrow = arrow(LIFT_COLOR)
        self.drag_arrow = arrow(DRAG_COLOR)
        self.lift_text = ax.text(0.0, 0.0, "", fontsize=9, color=LIFT_COLOR, ha="left", va="center")
        self.drag_text = ax.text(0.0, 0.0, "", fontsize=9, color=DRAG_COLOR, ha="left", va="top")
        ax.set_xlim(-1.9, 1.9)
        ax.set_ylim(-1.45, 1.45)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])

    def update(self, angle_deg, speed, area, lift, drag, scale=1.0, rho=aero.AIR_DENSITY):
        """Redraw for a segment at ``angle_deg`` (deg) in air at ``speed`` (m/s), area ``area`` (m²)."""
        seg = segment_in_stream(angle_deg, speed, area, lift, drag, scale=scale, rho=rho)
        theta = math.radians(angle_deg)
        chord = numpy.array([-math.cos(theta), math.sin(theta)]) * 0.5  # centre -> leading edge (x, z)
        self.plate.set_data([chord[0], -chord[0]], [chord[1], -chord[1]])
        self.leading_edge.set_data([chord[0]], [chord[1]])
        lo, hi = sorted((180.0, 180.0 - angle_deg))
        self.arc.theta1, self.arc.theta2 = lo, hi
        mid = math.radians(180.0 - angle_deg / 2.0)
        self.theta_text.set_position((0.8 * math.cos(mid), 0.8 * math.sin(mid)))
        self.theta_text.set_text(f"θ = {angle_deg:.0f}°")
        # The dorsal normal near the leading edge, its label on the side away
        # from the lift arrow; past 45° it would lean onto the lift arrow, so
        # it moves to the trailing edge.
        n_xz = seg["n"][[0, 2]]
        base = 0.8 * chord if angle_deg < 45.0 else -0.8 * chord
        tip = base + 0.4 * n_xz
        self.normal.set_positions(tuple(base), tuple(tip))
        self.normal_text.set_position(tuple(tip + 0.08 * n_xz))
        self.normal_text.set_ha("right" if tip[0] < 0 else "left")
        # Arrows in coefficient units: newtons over ½ ρ s a |v|² (0 at zero speed).
        q = seg["dynamic_force"]
        lift_xz = seg["f_lift"][[0, 2]] / q if q > 0 else numpy.zeros(2)
        drag_xz = seg["f_drag"][[0, 2]] / q if q > 0 else numpy.zeros(2)
        lift_tip = _ARROW_PER_COEFFICIENT * lift_xz
        drag_tip = _ARROW_PER_COEFFICIENT * drag_xz
        self.lift_arrow.set_positions((0.0, 0.0), tuple(lift_tip))
        self.drag_arrow.set_positions((0.0, 0.0), tuple(drag_tip))
        lift_n, drag_n = float(numpy.linalg.norm(seg["f_lift"])), float(numpy.linalg.norm(seg["f_drag"]))
        # Short (or zero) lift arrows: lift the label clear of the plate and the drag label.
        lift_z = math.copysign(max(abs(lift_tip[1]), 0.3), lift_tip[1] if lift_tip[1] != 0 else seg["cl"])
        self.lift_text.set_position((lift_tip[0] + 0.08, float(numpy.clip(lift_z, -1.3, 1.3))))
        self.lift_text.set_text(f"lift {lift_n:.3g} N")
        # Above the drag arrow when the trailing edge hangs below it, else below.
        self.drag_text.set_position((float(numpy.clip(max(drag_tip[0], 0.0), -1.5, 1.0)) + 0.05, 0.07 if angle_deg > 0 else -0.07))
        self.drag_text.set_va("bottom" if angle_deg > 0 else "top")
        self.drag_text.set_text(f"drag {drag_n:.3g} N")
        self.air_text.set_text(f"air {speed:.3g} m/s")
        # The numbers go below the axes, where no arrow can cover them.
        self.ax.set_xlabel(
            f"$c_l$ = {seg['cl']:+.3f},  $c_d$ = {seg['cd']:.3f},  ½ρsa|v|² = {q:.3g} N\n"
            f"a = {area:.3g} m², s = {scale:.3g}, ρ = {rho:.4g} kg/m³\n"
            "side view, air from the left; arrows ∝ coefficients",
            fontsize=self.label_size,
        )
        self.ax.set_title(f"one vane segment at θ = {angle_deg:.0f}° (§4.4)")
        return seg


def plot_segment_in_stream(angle_deg=10.0, speed=10.0, area=0.01, lift=None, drag=None, scale=1.0,
                           rho=aero.AIR_DENSITY, ax=None):
    """A flat vane segment in side view at an angle of attack, with lift and drag (§4.4).

    Parameters
    ----------
    angle_deg : float
        Angle of attack θ, degrees, in [-90, 90].
    speed : float
        Air speed |v|, m/s (the air moves left to right).
    area : float
        Segment area a, m².
    lift, drag : workbench.aero.CoefficientCurve, optional
        The coefficient curves; the eagle's (Table 2) when omitted.
    scale : float
        Overlap scale s (1: no overlap).
    rho : float
        Air density, kg/m³.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        The plate (leading edge dotted), its dorsal normal, the lift (blue,
        ⟂ to the air) and drag (red, along the air) arrows labelled in N.
        Arrow lengths are proportional to c_l and c_d, so speed and area
        change only the numbers.
    """
    lift, drag = _default_curves(lift, drag)
    if ax is None:
        _, ax = _new_axes(figsize=(5.6, 4.4))
    SegmentPanel(ax).update(angle_deg, speed, area, lift, drag, scale=scale, rho=rho)
    return ax.figure


# --- the app --------------------------------------------------------------------------------------


def _steady_range(current, wanted):
    """Keep the ``current`` axis range while it holds the ``wanted`` one and is at most twice as tall.

    Small slider moves then leave the ticks alone, and the app redraws only
    its curves (:class:`workbench.viz.apps.Blitter`).
    """
    lo, hi = current
    w_lo, w_hi = wanted
    if lo <= w_lo and w_hi <= hi and (hi - lo) <= 2.0 * (w_hi - w_lo):
        return lo, hi
    return w_lo, w_hi


_EXPLORER_CLASS = None

#: The explorer's slider widths, CSS px: label boxes, and what a track of MIN_SLIDER_TRACK_PX (200) needs with the readout and margins.
_POINT_LABEL_PX = 50
_SEGMENT_LABEL_PX = 70
_TRACK_AND_READOUT_PX = 200 + 100 + 10


def __getattr__(name):
    # ``LiftDragExplorer`` subclasses an ipywidgets class: build it on first use
    # so that the static figures do not need ipywidgets imported.
    if name == "LiftDragExplorer":
        return _explorer_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _explorer_class():
    global _EXPLORER_CLASS
    if _EXPLORER_CLASS is None:
        _EXPLORER_CLASS = _make_explorer_class()
    return _EXPLORER_CLASS


def _make_explorer_class():
    import ipywidgets as widgets

    from workbench.viz.apps import CSS_DPI, MIN_TEXT_PT, Blitter, app_figure, content_artists, enlarge_small_texts, show_png

    class LiftDragExplorer(widgets.VBox):
        """The §4.4 app: a bird's c_l, c_d curves with draggable points, and one segment.

        Attributes
        ----------
        figure : matplotlib.figure.Figure
            The one figure, re-rendered on every change (not shown by pyplot).
        lift, drag : workbench.aero.CoefficientCurve
            The curves now shown (the last valid ones).
        bird : ipywidgets.Dropdown
        lift_sliders, drag_sliders : list of (angle slider, value slider)
        angle, speed, area : ipywidgets.FloatSlider
        message : ipywidgets.HTML
            Empty, or why the last point move was refused.
        output : ipywidgets.Output
        png : bytes
            The last picture shown.
        blitter : workbench.viz.apps.Blitter
            Redraws the axes' contents over a kept picture of the axes.
        last_render_seconds : float
            Duration of the last callback (curves, forces, PNG render).
        """

        def __init__(self, bird="eagle"):
            from workbench.birds import available_birds, load_bird

            self._load_bird = load_bird
            self._updating = False
            self._listeners = []
            self.last_render_seconds = float("nan")
            self.png = b""
            names = list(available_birds())
            # A bundled name, a bird file's path, or a loaded Bird; a bird that
            # is not bundled gets its own dropdown entry.
            self.bird_data = load_bird(bird) if isinstance(bird, (str, os.PathLike)) else bird
            self._extra_birds = {}
            initial = self.bird_data.name
            if not (isinstance(bird, str) and bird in names):
                initial = initial if initial not in names else f"{initial} (file)"
                self._extra_birds[initial] = self.bird_data
                names.append(initial)

            self.figure = app_figure((11.0, 4.8), dpi=APP_DPI)
            self.blitter = Blitter(self.figure)
            ax_curves, ax_segment = self.figure.subplots(1, 2, width_ratios=[1.35, 1.0])
            self.curve_panel = CoefficientPanel(ax_curves)
            self.segment_panel = SegmentPanel(ax_segment)

            # Every track >= MIN_SLIDER_TRACK_PX (issue 14): a short label box, the track, the readout.
            slider = dict(continuous_update=True, readout_format=".2f", layout=widgets.Layout(width=f"{_SEGMENT_LABEL_PX + _TRACK_AND_READOUT_PX}px"),
                          style={"description_width": f"{_SEGMENT_LABEL_PX}px"})
            self.bird = widgets.Dropdown(options=names, value=initial, description="bird")
            self.angle = widgets.FloatSlider(10.0, min=-90.0, max=90.0, step=1.0, description="θ (deg)",
                                             **(slider | {"readout_format": ".0f"}))
            self.speed = widgets.FloatSlider(10.0, min=0.0, max=40.0, step=0.5, description="|v| (m/s)", **slider)
            self.area = widgets.FloatSlider(0.01, min=0.001, max=0.1, step=0.001, description="a (m²)",
                                            **(slider | {"readout_format": ".3f"}))
            self.message = widgets.HTML("")
            self.output = widgets.Output()
            self.lift_sliders: list = []
            self.drag_sliders: list = []
            self.lift_box = widgets.VBox()
            self.drag_box = widgets.VBox()

            self.lift, self.drag = self.bird_data.lift, self.bird_data.drag
            self._build_point_sliders()

            self.bird.observe(self._on_bird, names="value")
            for w in (self.angle, self.speed, self.area):
                w.observe(self._on_change, names="value")

            # Lift above drag, so that each point's two sliders have room for draggable tracks.
            points = widgets.VBox([
                widgets.HTML("<b>lift points x<sub>i</sub></b> (angle °, c<sub>l</sub>)"), self.lift_box,
                widgets.HTML("<b>drag points y<sub>i</sub></b> (angle °, c<sub>d</sub>)"), self.drag_box,
            ])
            segment = widgets.VBox([widgets.HTML("<b>segment</b>"), self.angle, self.speed, self.area])
            super().__init__([widgets.HBox([self.bird, self.message]), self.output, widgets.HBox([points, segment])])
            # Every text at 9 pt or more on screen (issue 14; 6-7.5 pt before): the point labels exist after a first update.
            self.curve_panel.update(self.lift, self.drag, theta_deg=self.angle.value)
            enlarge_small_texts(self.figure)
            self.segment_panel.label_size = MIN_TEXT_PT * CSS_DPI / APP_DPI
            self.refresh(relayout=True)

        # -- sliders --------------------------------------------------------------------------

        def _build_point_sliders(self):
            def pair(prefix, i, angle, value, lo, hi, last):
                layout = widgets.Layout(width=f"{_POINT_LABEL_PX + _TRACK_AND_READOUT_PX}px")
                style = {"description_width": f"{_POINT_LABEL_PX}px"}
                # The first and last points sit at -90 and 90 deg: the curve spans every angle of
                # attack (§4.4), and a bird file requires it, so their angles stay put.
                end = i in (0, last)
                a = widgets.FloatSlider(angle, min=-90.0, max=90.0, step=1.0, description=f"{prefix}{i} °",
                                        readout_format=".0f", layout=layout, style=style, continuous_update=True,
                                        disabled=end, tooltip="fixed: the curve spans -90° to 90°" if end else "")
                v = widgets.FloatSlider(value, min=lo, max=hi, step=0.01, description="value",
                                        readout_format=".2f", layout=layout, style=style, continuous_update=True)
                a.observe(self._on_change, names="value")
                v.observe(self._on_change, names="value")
                return a, v

            def value_range(curve, lo, hi):
                # Wide enough for every bird of Table 2; wider still for a bird file
                # whose values lie beyond (a slider would silently clamp them).
                values = [v for _, v in curve.points]
                return min(lo, math.floor(min(values)) - 1.0), max(hi, math.ceil(max(values)) + 1.0)

            lift_lo, lift_hi = value_range(self.lift, -4.0, 4.0)
            drag_lo, drag_hi = value_range(self.drag, 0.0, 3.0)
            self.lift_sliders = [pair("x", i, a, v, lift_lo, lift_hi, len(self.lift.points) - 1) for i, (a, v) in enumerate(self.lift.points)]
            self.drag_sliders = [pair("y", i, a, v, drag_lo, drag_hi, len(self.drag.points) - 1) for i, (a, v) in enumerate(self.drag.points)]
            self.lift_box.children = [widgets.HBox(p) for p in self.lift_sliders]
            self.drag_box.children = [widgets.HBox(p) for p in self.drag_sliders]

        def _on_bird(self, change):
            name = change["new"]
            self.bird_data = self._extra_birds.get(name) or self._load_bird(name)
            self.lift, self.drag = self.bird_data.lift, self.bird_data.drag
            self._updating = True
            try:
                self._build_point_sliders()
            finally:
                self._updating = False
            self.refresh(relayout=True)

        def _on_change(self, _change=None):
            if not self._updating:
                self.refresh()

        def _curves_from_sliders(self):
            """New curves from the point sliders, or the old ones and a message if invalid."""
            problems = []
            curves = []
            for kind, prefix, sliders, old in (
                ("lift", "x", self.lift_sliders, self.lift),
                ("drag", "y", self.drag_sliders, self.drag),
            ):
                try:
                    curves.append(aero.CoefficientCurve([(a.value, v.value) for a, v in sliders], name=old.name))
                except WorkbenchError as error:
                    # Name the point as the sliders do (x2), not only as the code does (cl.points[2]).
                    index = re.search(r"points\[(\d+)\]", getattr(error, "parameter", ""))
                    where = f"{kind} point {prefix}{index.group(1)}" if index else kind
                    problems.append(f"{where}: {error}")
                    curves.append(old)
            return curves[0], curves[1], problems

        def refresh(self, relayout=False):
            """Recompute the curves and the segment from the widgets; redraw the one figure.

            ``relayout`` re-runs matplotlib's constrained layout (at start and
            on a bird change); between those the axes keep their places, which
            saves a third of each redraw.
            """
            start = time.perf_counter()
            self.lift, self.drag, problems = self._curves_from_sliders()
            if problems:
                text = "<br>".join(html.escape(p) for p in problems)
                self.message.value = (
                    f"<span style='color:#b00020'>⚠ point refused, showing the last valid curve:<br>{text}</span>"
                )
            else:
                self.message.value = ""
            self.curve_panel.update(self.lift, self.drag, theta_deg=self.angle.value)
            self.segment_panel.update(self.angle.value, self.speed.value, self.area.value, self.lift, self.drag)
            name = self.bird.value or getattr(self.bird_data, "name", "")
            self.curve_panel.ax.set_title(f"Figure 8: {name} lift and drag coefficients (§4.4)")
            if relayout:
                self.figure.set_layout_engine("constrained")
                self.figure.canvas.draw()
                self.figure.set_layout_engine("none")
                self.blitter.invalidate()
            # The segment's numbers are its axis label; that axis has no ticks, so it is cheap to redraw.
            moving = [a for a in content_artists(self.figure) if a.get_visible()] + [self.segment_panel.ax.xaxis]
            self.blitter.set_moving(moving)
            self.png = self.blitter.png()
            show_png(self.output, self.png)
            self.last_render_seconds = time.perf_counter() - start
            for listener in self._listeners:
                listener(self)

        def on_curves(self, callback):
            """Call ``callback(explorer)`` after every refresh: :attr:`lift`, :attr:`drag` and :attr:`bird_data` are then current.

            How another app follows the edited points (lesson 04's whole-bird
            app, :func:`workbench.viz.polar.explore_bird_polar`).
            """
            self._listeners.append(callback)

    return LiftDragExplorer


def explore_lift_and_drag(bird="eagle"):
    """Live §4.4 widget: drag a bird's characteristic points, move one segment.

    Parameters
    ----------
    bird : str or workbench.birds.Bird
        Initial bird, one of :func:`workbench.birds.available_birds`.

    Returns
    -------
    LiftDragExplorer
        An ``ipywidgets.VBox``: bird dropdown; one (angle, value) slider pair
        per characteristic point x0.. (lift) and y0.. (drag); sliders for the
        segment's angle of attack (deg), air speed (m/s) and area (m²); one
        figure with Figure 8 (the segment's θ marked) and the segment in side
        view. A point moved out of order is refused with a message in the
        widget and the last valid curve stays.
    """
    return _explorer_class()(bird)
