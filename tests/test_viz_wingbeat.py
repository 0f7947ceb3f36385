"""The wingbeat figures and widget apps (workbench.viz.wingbeat): right data, live updates, clear errors."""

from __future__ import annotations

import html
import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from widget_checks import assert_slider_tracks
from workbench import wingbeat as wb  # noqa: E402
from workbench.errors import ParameterError  # noqa: E402
from workbench.viz import wingbeat as viz  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _ydata(fig):
    """Every line's y data in the figure, in a fixed order."""
    return [np.asarray(line.get_ydata(), dtype=float) for ax in fig.axes for line in ax.lines]


def _changed(before, after):
    return len(before) != len(after) or any(
        a.shape != b.shape or not np.allclose(a, b, equal_nan=True) for a, b in zip(before, after)
    )


# --- static figures ---------------------------------------------------------------


def test_composite_functions_figure_follows_the_paper():
    ud, uu = 0.2, 0.8
    fig = viz.plot_composite_functions(ud, uu)
    (ax,) = fig.axes
    assert len(ax.lines) == 6  # g1, g2, ud and uu levels, g1 and g2 checkpoints
    g1_line, g2_line = ax.lines[0], ax.lines[1]
    phi, g1 = g1_line.get_data()
    _, g2 = g2_line.get_data()
    at = lambda x: np.argmin(np.abs(phi - x))  # noqa: E731
    assert g1[at(0.0)] == pytest.approx(uu) and g1[at(2 * math.pi)] == pytest.approx(uu)
    assert g1[at(math.pi)] == pytest.approx(ud)
    assert np.allclose(g2[phi < math.pi], ud)  # held over the downstroke
    assert phi[np.argmax(g2)] == pytest.approx(1.5 * math.pi, abs=0.01) and g2.max() == pytest.approx(uu)


def test_phase_transform_figure_passes_through_the_knots():
    fractions = (0.3, 0.5, 0.7)
    fig = viz.plot_phase_transform(fractions)
    (ax,) = fig.axes
    assert len(ax.lines) == 2 + 3 * len(fractions)  # diagonal, h = pi, and per u: curve, drop, knot
    panel_lines = ax.lines[2:]
    for k, u in enumerate(fractions):
        curve, _, knot = panel_lines[3 * k : 3 * k + 3]
        phi, h = curve.get_data()
        assert np.interp(2 * math.pi * u, phi, h) == pytest.approx(math.pi, abs=1e-3)
        assert h[0] == pytest.approx(0.0) and h[-1] == pytest.approx(2 * math.pi)
        assert tuple(np.ravel(knot.get_data())) == pytest.approx((2 * math.pi * u, math.pi))


def test_phase_transform_figure_refuses_a_bad_fraction():
    with pytest.raises(ParameterError, match="fractions"):
        viz.plot_phase_transform((0.05,))


def test_targets_figure_shows_the_model_in_degrees():
    params = wb.WingbeatParams(alpha=0.6, beta=0.45)
    dofs = ("shoulder_dihedral_left", "shoulder_sweep_left", "tail_spread")
    fig = viz.plot_targets(params, wb.DEFAULT_LIMITS, dofs)
    ax_q, ax_qdot = fig.axes
    assert len(ax_q.lines) == len(dofs) and len(ax_qdot.lines) == len(dofs)
    t, q_line = ax_q.lines[0].get_data()
    q, qdot = wb.targets(params, t).of(dofs[0])
    assert np.allclose(q_line, np.degrees(q))
    assert np.allclose(ax_qdot.lines[0].get_ydata(), np.degrees(qdot))
    assert t[0] == 0.0 and t[-1] == pytest.approx(params.duration)


@pytest.mark.parametrize("alpha", [0.3, 0.55, 0.75])
def test_downstroke_interval_is_where_the_dihedral_falls(alpha):
    params = wb.WingbeatParams(alpha=alpha)
    start, end = viz.downstroke_interval(params, "shoulder_dihedral_left")
    t = np.linspace(0.0, params.duration, 4001)
    _, qdot = wb.targets(params, t).of("shoulder_dihedral_left")
    inside = (t > start + 1e-6) & (t < end - 1e-6)
    outside = (t < start - 1e-6) | (t > end + 1e-6)
    assert np.all(qdot[inside] < 0) and np.all(qdot[outside] > 0)


def test_blend_figure_equals_each_beat_outside_the_blend_region():
    first, second = wb.WingbeatParams(), viz._default_second_beat()
    tb = 0.07
    fig = viz.plot_blend(first, second, wb.DEFAULT_LIMITS, "shoulder_dihedral_left", half_width=tb)
    ax_q, ax_qdot = fig.axes
    assert len(ax_q.lines) == 8 and len(ax_qdot.lines) == 8  # blended, A, A extended, B extended, B, ts/tT/te
    t_transition = first.duration
    ts, te = t_transition - tb, t_transition + tb
    for ax in (ax_q, ax_qdot):
        blended, a_own, _, _, b_own = ax.lines[:5]
        t, y = blended.get_data()
        before, after = t < ts, t > te
        assert np.allclose(y[before], a_own.get_ydata()[before])
        assert np.allclose(y[after], b_own.get_ydata()[after])
        marks = [line.get_xdata()[0] for line in ax.lines[5:]]
        assert marks == pytest.approx([ts, t_transition, te])


def test_blend_figure_refuses_a_too_wide_blend():
    with pytest.raises(ParameterError, match="half_width"):
        viz.plot_blend(half_width=0.5)


def test_blend_jumps_vanish_with_blending():
    first, second = wb.WingbeatParams(), viz._default_second_beat()
    jumps = viz.blend_jumps(first, second, half_width=0.07)
    i = wb.CONTROLLED_DOFS.index("shoulder_dihedral_left")
    assert jumps.unblended_q[i] > math.radians(1) and jumps.unblended_qdot[i] > math.radians(100)
    assert jumps.blended_q.max() < 1e-6 and jumps.blended_qdot.max() < 1e-4


# --- widget apps --------------------------------------------------------------------

APP_MOVES = [
    (viz.explore_composite_functions, "ud", 0.45),
    (viz.explore_composite_functions, "uu", 0.3),
    (viz.explore_composite_functions, "limits", (-20.0, 40.0)),
    (viz.explore_composite_functions, "dof", "elbow_bend_left"),
    (viz.explore_composite_functions, "dof", "tail_spread"),
    (viz.explore_phase_transform, "u_alpha", 0.7),
    (viz.explore_phase_transform, "u_beta", 0.3),
    (viz.explore_blending, "A_dihedral_up", 0.95),
    (viz.explore_blending, "B_dihedral_down", 0.3),
    (viz.explore_blending, "A_duration", 0.5),
    (viz.explore_blending, "B_alpha", 0.4),
    (viz.explore_blending, "tb", 0.1),
    (viz.explore_blending, "dof", "elbow_bend_right"),
]


@pytest.mark.parametrize("factory, control, value", APP_MOVES, ids=lambda x: getattr(x, "__name__", str(x)))
def test_app_redraws_its_figure_when_a_control_moves(factory, control, value):
    app = factory()
    assert app.status.value == "" and app.png
    figure, before, png = app.figure, _ydata(app.figure), app.png
    app.controls[control].value = value
    assert app.status.value == "", app.status.value
    assert app.figure is figure  # one figure, updated in place
    assert _changed(before, _ydata(app.figure)), f"moving {control} did not change the figure's data"
    assert app.png != png


def test_composite_app_puts_the_new_dofs_limits_on_the_slider():
    app = viz.explore_composite_functions()
    app.controls["dof"].value = "wrist_bend_left"
    lo, hi = (math.degrees(v) for v in wb.DEFAULT_LIMITS.wrist_bend)
    assert app.controls["limits"].value == pytest.approx((lo, hi), abs=0.1)
    q = app.figure.axes[1].lines[0].get_ydata()
    assert lo - 1e-9 <= q.min() and q.max() <= hi + 1e-9


def test_composite_app_loads_a_birds_limits_and_duration():
    from workbench import birds

    name = birds.available_birds()[-1]
    bird = birds.load_bird(name)
    app = viz.explore_composite_functions()
    app.controls["bird"].value = name
    assert app.status.value == ""
    t = app.figure.axes[1].lines[0].get_xdata()
    assert t[-1] == pytest.approx(bird.default_wingbeat().duration)
    lo, hi = (math.degrees(v) for v in bird.limits.shoulder_dihedral)
    assert app.controls["limits"].value == pytest.approx((lo, hi), abs=0.1)


@pytest.mark.parametrize(
    "factory, control, value, expected",
    [
        (viz.explore_blending, "tb", 0.3, "half_width"),
        (viz.explore_composite_functions, "limits", (10.0, 10.0), "lo < hi"),
    ],
)
def test_app_shows_the_error_of_an_invalid_combination(factory, control, value, expected):
    app = factory()
    before = _ydata(app.figure)
    app.controls[control].value = value  # must not raise
    message = html.unescape(app.status.value)
    assert expected in message and "expected" in message
    assert not _changed(before, _ydata(app.figure))  # the last valid figure stays
    app.controls[control].value = app.controls[control].min if control == "tb" else (-30.0, 30.0)
    assert app.status.value == ""


def test_phase_app_reports_the_ratio():
    app = viz.explore_phase_transform()
    app.controls["u_alpha"].value = 0.6
    assert "1.50" in app.readout.value  # 0.6 / 0.4


def test_blending_app_reports_continuity():
    app = viz.explore_blending()
    assert "no blending" in app.readout.value and "blended" in app.readout.value


@pytest.mark.parametrize("make", ["explore_composite_functions", "explore_blending"])
def test_blitting_apps_show_the_full_figure(make, capsys):
    """A blitting app redraws only its moving artists over cached axes: the picture is the full figure."""
    import io

    from PIL import Image

    from workbench.viz import wingbeat as vw

    app = getattr(vw, make)()
    first = next(iter(app.controls.values()))
    for _ in range(3):
        first.value = first.value + 0.01  # small moves: the cached axes are reused
    full_draws = app.blitter.full_draws
    first.value = first.value + 0.01
    assert app.blitter.full_draws == full_draws and app.moving, "the fast path"
    blit = np.asarray(Image.open(io.BytesIO(app.png)).convert("RGBA"), dtype=int)
    for artist in app.moving:
        artist.set_animated(False)
    buffer = io.BytesIO()
    app.figure.savefig(buffer, format="png")
    full = np.asarray(Image.open(buffer).convert("RGBA"), dtype=int)
    differ = np.abs(blit - full).max(axis=-1) > 0
    assert differ.mean() < 2e-3, f"{differ.sum()} pixels differ"  # anti-aliased edges drawn in another order
    capsys.readouterr()


# --- issue 14: lesson 02 readable and draggable, lesson 03's linear blend -------------------------


def test_phase_app_sliders_keep_a_draggable_track():
    """A long label has a box of its own; what is left of the slider's width is the track (>= 200 px)."""
    app = viz.explore_phase_transform()
    assert_slider_tracks([app.controls[name] for name in ("u_alpha", "u_beta")], count=2)


def test_blending_app_sliders_keep_a_draggable_track(capsys):
    """Lesson 03: each slider's label box plus a track of >= 200 px (issue 14's rule; three columns left 120-160 px)."""
    assert_slider_tracks(viz.explore_blending().controls.values(), count=9)
    capsys.readouterr()


@pytest.mark.parametrize("make", ["explore_phase_transform"])
def test_phase_app_text_is_readable_on_screen(make, capsys):
    """Every text of the figure, tick labels included, shows at >= 9 points (issue 14: the ticks were 5.8)."""
    from workbench.viz.apps import MIN_TEXT_PT, small_texts

    app = getattr(viz, make)()
    assert small_texts(app.figure) == [], f"texts below {MIN_TEXT_PT} pt on screen"
    app.controls["u_alpha"].value = 0.7  # and after a move
    assert small_texts(app.figure) == []
    capsys.readouterr()


def test_blending_app_text_is_readable_on_screen(capsys):
    """Lesson 03's Figure 6 app: every text at >= 9 points on screen (issue 14: 6.7-8.3 pt), also after the title changes."""
    from workbench.viz.apps import MIN_TEXT_PT, small_texts

    app = viz.explore_blending()
    assert small_texts(app.figure) == [], f"texts below {MIN_TEXT_PT} pt on screen"
    app.controls["tb"].value = 0.1  # a new title (set_title each refresh) and marks
    app.controls["weight"].value = "linear"
    assert small_texts(app.figure) == []
    capsys.readouterr()


def test_small_texts_sees_the_too_small_text():
    """The check itself can fail: 7-point ticks at 80 dpi read as 5.8 points."""
    from workbench.viz.apps import app_figure, display_points, small_texts

    fig = app_figure((4.0, 3.0), dpi=80)
    ax = fig.add_subplot()
    ax.tick_params(labelsize=7)
    ax.set_title("big enough", fontsize=12)
    found = small_texts(fig)
    assert found and all(points == pytest.approx(7 * 80 / 96, abs=0.01) for _, points in found)
    assert "big enough" not in [text for text, _ in found]
    assert display_points(fig, 10.8) == pytest.approx(9.0)


def test_blending_app_switches_to_a_linear_weight_and_shows_the_qdot_jump():
    app = viz.explore_blending()
    quintic = _ydata(app.figure)
    assert "continuous (q* is C1)" in html.unescape(app.readout.value)
    app.controls["weight"].value = "linear"
    assert app.status.value == ""
    assert _changed(quintic, _ydata(app.figure))
    text = html.unescape(app.readout.value)
    assert "only C0" in text and "C1" not in text.replace("only C0", "")


def test_blend_jumps_with_a_linear_weight_are_wdot_times_the_gap():
    first, second = wb.WingbeatParams(), viz._default_second_beat()
    tb = 0.07
    quintic = viz.blend_jumps(first, second, half_width=tb)
    linear = viz.blend_jumps(first, second, half_width=tb, weight="linear")
    assert quintic.blended_qdot.max() < 1e-5
    assert math.degrees(linear.blended_qdot.max()) > 10.0  # deg/s: a real jump (113 deg/s for the dihedral)
    assert linear.blended_q.max() < 1e-6  # q* stays continuous
