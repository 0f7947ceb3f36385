"""The skeleton and feather apps (§4, §4.4; Figures 2, 3 and 7), built with :mod:`workbench.viz.apps`.

* :func:`explore_skeleton` -- every DOF of a bird on a slider whose ends are
  the bird's joint limits, and the trunk's roll, pitch and yaw.
* :func:`explore_feathers` -- the feathers held in a stream: air speed,
  stream angle, wing spread, one feather to look at.

Both return a :class:`workbench.viz.apps.WidgetAppBox` whose figure's fixed
parts (axes, ticks, panes, labels: most of the drawing time) are drawn once
per bird and kept; each refresh draws only the panels' moving artists over
them (3D ones included).
"""

from __future__ import annotations

import math

import ipywidgets as widgets
import numpy

from workbench.errors import WorkbenchError
from workbench.viz.apps import app_figure, bird_names, enlarge_small_texts, error_html, make_app, set_slider_range, slider
from workbench.viz.bird_pose import TRUNK_ROTATIONS, bird_models, rest_angles, skeleton_pose
from workbench.viz.bird_style import DOWNSTROKE_COLOR, UPSTROKE_COLOR, joint_kind
from workbench.viz.feather_figures import BendingPanel, OverlapPanel, ScaleCurvePanel, SectionPanel, TwistBarsPanel
from workbench.viz.feather_states import (
    cruise_speed,
    cut_primary_index,
    default_feather,
    feather_choices,
    feather_length,
    feather_scene,
    feather_stream,
    overlap_scale_curve,
    primary_width,
    section_views,
)
from workbench.viz.skeleton_figure import skeleton_layout, update_skeleton_panels
from workbench.wingbeat import CONTROLLED_DOFS

#: Figure resolution of the apps: 96 dpi shows a 9-point text as 9 points (issue 14: at 72 dpi the
#: figures' 6-7 point labels read as 4.5-5 points). The price: PNGs of 1.1-1.3 Mpx, a refresh of about
#: 90 ms in the kernel instead of 67 ms (2026-12-24, this 2-core machine).
APP_DPI = 96


def _degree_slider(description, value, lo, hi, step=1.0, width="480px"):
    # 165 px label + a track of about 215 px (>= MIN_SLIDER_TRACK_PX; issue 14: 114 px was hard to drag) + readout and margins (about 100 px)
    return slider(description, value, lo, hi, step, ".0f", width=width, label_width="165px")


def _short_name(dof: str) -> str:
    """A slider's name: the joint without its side (the column says it), "shoulder" shortened."""
    return joint_kind(dof).replace("shoulder_", "sh. ").replace("_", " ")


def _limit_text(lo_deg, hi_deg):
    return f"[{lo_deg:.0f}°, {hi_deg:.0f}°]"


# --- Figure 2, live ---------------------------------------------------------------------------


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
    workbench.viz.apps.WidgetAppBox
        ``.controls``: one slider per name of CONTROLLED_DOFS and
        TRUNK_ROTATIONS (degrees), ``bird`` (dropdown), ``mirror`` (checkbox);
        ``.pose`` is the last :class:`BirdPose` drawn.
    """
    models = bird_models(bird)
    fig = app_figure((12.0, 8.6), dpi=APP_DPI)
    panels = skeleton_layout(fig, models, "both", show_axes=True, show_values=False)
    title = fig.suptitle("", fontsize=11)
    enlarge_small_texts(fig)

    controls = {}
    for i, dof in enumerate(CONTROLLED_DOFS):
        lo, hi = math.degrees(models.skeleton.q_lo[i]), math.degrees(models.skeleton.q_hi[i])
        value = math.degrees(rest_angles(models)[i])
        controls[dof] = _degree_slider(f"{_short_name(dof)} {_limit_text(lo, hi)}", value, lo, hi)
    for dof in TRUNK_ROTATIONS:
        controls[dof] = _degree_slider(f"{dof.replace('_', ' ')} [free]", 0.0, -180.0, 180.0)
    names = bird_names()
    if models.bird.name not in names:
        names.append(models.bird.name)
    controls["bird"] = widgets.Dropdown(options=names, value=models.bird.name, description="bird")
    controls["mirror"] = widgets.Checkbox(value=False, description="mirror: the right wing follows the left", indent=False)
    state = {"models": models}

    def update(app):
        m = state["models"]
        angles = numpy.radians([controls[d].value for d in CONTROLLED_DOFS])
        trunk = tuple(math.radians(controls[d].value) for d in TRUNK_ROTATIONS)
        pose = skeleton_pose(m, angles, trunk)
        update_skeleton_panels(panels, pose, trunk)
        title.set_text(f"Figure 2: the {m.bird.name}'s skeleton — 11 links, 21 DOFs (§4)")
        app.pose, app.models = pose, m

    def column(header, dofs):
        return widgets.VBox([widgets.HTML(f"<b>{header}</b>")] + [controls[d] for d in dofs])

    wing = lambda side: [d for d in CONTROLLED_DOFS if d.endswith("_" + side)]  # noqa: E731
    # Two columns, so that each slider is wide enough to drag (three were 114 px tracks).
    rows = [
        widgets.HBox([column("left wing", wing("left")), column("right wing", wing("right"))]),
        widgets.HBox([column("tail", [d for d in CONTROLLED_DOFS if d.startswith("tail")]), column("trunk", list(TRUNK_ROTATIONS))]),
        widgets.HBox([controls["bird"], controls["mirror"]]),
    ]
    moving = [a for p in panels.values() for a in p.moving] + [title]
    dof_names = list(CONTROLLED_DOFS) + list(TRUNK_ROTATIONS)
    note = "Each slider's ends are the bird file's joint limits ([joint_limits_deg])."
    app = make_app(fig, controls, update, rows, triggers=dof_names, moving=moving, error_note=note, draw=False)
    app.panels = panels

    def on_bird(change):
        try:
            m = bird_models(change.new)
        except WorkbenchError as err:
            app.status.value = error_html(err, "Check the bird file named in the message.")
            return
        state["models"] = m
        rest = numpy.degrees(rest_angles(m))
        with app.hold():
            for i, dof in enumerate(CONTROLLED_DOFS):
                lo, hi = math.degrees(m.skeleton.q_lo[i]), math.degrees(m.skeleton.q_hi[i])
                set_slider_range(controls[dof], lo, hi, float(rest[i]))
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


# --- the feathers in a stream, live ----------------------------------------------------------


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
    workbench.viz.apps.WidgetAppBox
        ``.controls``: ``speed`` (m/s), ``angle`` (degrees), ``spread``,
        ``feather`` (dropdown of :func:`feather_choices`), ``bird``;
        ``.scene`` is the last :class:`FeatherScene` drawn.
    """
    models = bird_models(bird)
    # Two rows instead of six panels side by side (issue 14): the bend and the two cuts on top, the
    # twist, the overlap polygons and their scales below; every text at least 9 points on screen.
    fig = app_figure((12.5, 11.0), dpi=APP_DPI)
    grid = fig.add_gridspec(2, 1, height_ratios=[1.25, 1.0], left=0.07, right=0.98, bottom=0.06, top=0.93, hspace=0.3)
    left = grid[0].subgridspec(2, 2, width_ratios=[1.35, 1.0], hspace=0.45, wspace=0.25)
    right = grid[1].subgridspec(1, 3, width_ratios=[1.2, 1.1, 0.8], wspace=0.35)
    bending = BendingPanel(fig.add_subplot(left[:, 0]))
    down = SectionPanel(fig.add_subplot(left[0, 1]), DOWNSTROKE_COLOR, "downstroke")
    up = SectionPanel(fig.add_subplot(left[1, 1]), UPSTROKE_COLOR, "upstroke")
    bars = TwistBarsPanel(fig.add_subplot(right[0]))
    overlap = OverlapPanel(fig.add_subplot(right[1]))
    curve = ScaleCurvePanel(fig.add_subplot(right[2]))
    title = fig.suptitle("", fontsize=10)
    panels = {"bending": bending, "twist": bars, "down": down, "up": up, "overlap": overlap, "scales": curve}
    for p in (bending, down, up, overlap):  # their numbers go to the readout: text is the slowest thing to draw
        p.info.set_visible(False)
        p.moving.remove(p.info)

    cruise = cruise_speed(models)
    def wide_slider(description, value, lo, hi, step, fmt):
        # 460 px: the track keeps about 210 px beside the 150 px label and the readout (issue 14: >= 200 px to drag).
        return slider(description, value, lo, hi, step, fmt, width="460px", label_width="150px")

    controls = {
        "speed": wide_slider("air speed (m/s)", round(cruise, 1), 0.0, round(2.0 * cruise, 1), 0.1, ".1f"),
        "angle": wide_slider("stream angle ±α (deg)", 10.0, 0.0, 60.0, 1.0, ".0f"),
        "spread": wide_slider("wing spread (0 folded)", 1.0, 0.0, 1.0, 0.02, ".2f"),
        "feather": widgets.Dropdown(options=feather_choices(models), value=default_feather(models), description="feather"),
        "bird": widgets.Dropdown(options=bird_names(), value=models.bird.name, description="bird"),
    }
    state = {"models": models, "feather": None}

    def configure(app, m):
        """Axes that depend on the bird and the feather (then the cached background is redrawn)."""
        feather = controls["feather"].value
        bending.set_feather(feather_length(m, feather), m.feathers.segments)
        bars.set_count(m.feathers.feather_count["primaries"])
        cut = cut_primary_index(m, feather)
        for p in (down, up):
            p.set_plane(primary_width(m, cut))
        overlap.set_bird(m)
        curve.set_curve(*overlap_scale_curve(m))
        title.set_text(f"the {m.bird.name} held still in a stream: air from below (downstroke) and from above (upstroke)")
        enlarge_small_texts(fig)  # the panels' new texts and ticks too
        app.set_moving([a for p in panels.values() for a in p.moving])
        app.invalidate()  # the axes and the fixed curves changed with the bird or the feather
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
        for panel, view in zip((down, up), section_views(scene)):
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
    app = make_app(fig, controls, update, rows, triggers=("speed", "angle", "spread", "feather"), error_note=note, draw=False)
    app.panels = panels
    configure(app, models)

    def on_bird(change):
        try:
            m = bird_models(change.new)
            feather_stream(m)
        except WorkbenchError as err:
            app.status.value = error_html(err, "Check the bird file named in the message.")
            return
        with app.hold():
            state["models"] = m
            cruise = cruise_speed(m)
            set_slider_range(controls["speed"], 0.0, round(2.0 * cruise, 1), round(cruise, 1))
            choices = feather_choices(m)
            keep = controls["feather"].value if controls["feather"].value in [n for _, n in choices] else default_feather(m)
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
    # 13 CSS px = 9.75 pt: the readout is read beside the figure (issue 14: 11 px was too small).
    return f"<table style='font-size:13px'><tr>{cells}</tr></table>"
