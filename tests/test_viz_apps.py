"""The lessons' widget-app toolkit (workbench.viz.apps): blitting that shows the whole figure, one fast mode, apps that report errors.

The blitting checks count how often each artist is drawn and compare the
blitted picture with a full ``savefig`` of the same figure.
"""

from __future__ import annotations

import ast
import io
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from workbench.errors import ParameterError  # noqa: E402
from workbench.viz import apps  # noqa: E402

VIZ = Path(apps.__file__).parent
WORKBENCH = VIZ.parent


def _pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"), dtype=int)


def _full_picture(fig, moving) -> np.ndarray:
    """The whole figure drawn by savefig, every artist in it (none animated)."""
    for artist in moving:
        artist.set_animated(False)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    for artist in moving:
        artist.set_animated(True)
    return _pixels(buffer.getvalue())


def _share_differing(a, b) -> float:
    assert a.shape == b.shape
    return float((np.abs(a - b).max(axis=-1) > 0).mean())


def _count_draws(artist, counts, name):
    """Wrap ``artist.draw`` so that ``counts[name]`` grows by one per draw."""
    draw = artist.draw
    counts[name] = 0

    def counted(renderer):
        counts[name] += 1
        return draw(renderer)

    artist.draw = counted


@pytest.fixture
def two_lines():
    """A figure with a fixed sine and a moving cosine, and a title."""
    fig = apps.app_figure((4.0, 3.0))
    ax = fig.add_subplot()
    t = np.linspace(0.0, 1.0, 100)
    (still,) = ax.plot(t, np.sin(2 * np.pi * t), color="tab:blue")
    (moving,) = ax.plot(t, np.cos(2 * np.pi * t), color="tab:red", lw=2)
    ax.set_ylim(-1.2, 1.2)
    ax.set_title("before")
    return fig, ax, t, still, moving


# --- fast_mode: the one switch -------------------------------------------------------------


@pytest.mark.parametrize(("value", "expected"), [(None, False), ("", False), ("0", False), (" 0 ", False), ("1", True), (" 1\n", True), ("yes", True)])
def test_fast_mode_reads_workbench_fast(monkeypatch, value, expected):
    if value is None:
        monkeypatch.delenv("WORKBENCH_FAST", raising=False)
    else:
        monkeypatch.setenv("WORKBENCH_FAST", value)
    assert apps.fast_mode() is expected


def test_every_module_asks_the_one_fast_mode():
    """Only apps.fast_mode reads WORKBENCH_FAST; the lessons' names for it are the same function."""
    from workbench.viz import flight
    from workbench.viz import synthesis as vs

    assert flight.fast_mode is apps.fast_mode and vs.fast_mode is apps.fast_mode
    readers = [p.relative_to(WORKBENCH).as_posix() for p in WORKBENCH.rglob("*.py") if re.search(r"environ[^\n]*WORKBENCH_FAST", p.read_text(encoding="utf-8"))]
    assert readers == ["viz/apps.py"], readers


# --- Blitter ---------------------------------------------------------------------------------


def test_blitter_redraws_only_the_moving_artists(two_lines):
    fig, ax, t, still, moving = two_lines
    blitter = apps.Blitter(fig, [moving])
    counts = {}
    _count_draws(still, counts, "still")
    _count_draws(moving, counts, "moving")
    blitter.draw()
    assert counts == {"still": 1, "moving": 1} and blitter.full_draws == 1
    for k in range(3):
        moving.set_ydata(np.cos(2 * np.pi * t + 0.1 * (k + 1)))
        blitter.draw()
    assert counts == {"still": 1, "moving": 4}, "the fixed line stays in the kept picture"
    assert blitter.full_draws == 1
    # What it shows is the whole figure with the moving line where it is now.
    assert _share_differing(_pixels(blitter.png()), _full_picture(fig, [moving])) < 2e-3  # anti-aliased edges, drawn in another order


@pytest.mark.parametrize(
    "change",
    [
        lambda ax: ax.set_ylim(-2.0, 2.0),
        lambda ax: ax.set_xlim(0.0, 0.5),
        lambda ax: ax.set_title("after"),
        lambda ax: ax.set_xlabel("a new axis label"),
        lambda ax: ax.figure.suptitle("a figure title"),
    ],
    ids=["ylim", "xlim", "title", "xlabel", "suptitle"],
)
def test_blitter_draws_the_whole_figure_again_after_a_range_or_text_change(two_lines, change):
    fig, ax, t, still, moving = two_lines
    blitter = apps.Blitter(fig, [moving])
    blitter.draw()
    before = _pixels(blitter.png())
    change(ax)
    moving.set_ydata(0.5 * np.cos(2 * np.pi * t))
    after = _pixels(blitter.png())
    assert blitter.full_draws == 2
    assert _share_differing(after, before) > 1e-3, "the change is in the picture"
    assert _share_differing(after, _full_picture(fig, [moving])) < 2e-3


def test_a_moving_axis_redraws_its_label_without_the_whole_figure(two_lines):
    fig, ax, t, still, moving = two_lines
    ax.set_xticks([])
    blitter = apps.Blitter(fig, [moving, ax.xaxis])
    ax.set_xlabel("speed 10 m/s")
    blitter.draw()
    ax.set_xlabel("speed 25 m/s")
    assert _share_differing(_pixels(blitter.png()), _full_picture(fig, [moving, ax.xaxis])) < 2e-3
    assert blitter.full_draws == 1


def test_blitter_invalidate_and_set_moving(two_lines):
    fig, ax, t, still, moving = two_lines
    blitter = apps.Blitter(fig, [moving])
    blitter.draw()
    still.set_ydata(-np.sin(2 * np.pi * t))  # not moving: the kept picture is stale until invalidated
    blitter.invalidate()
    assert _share_differing(_pixels(blitter.png()), _full_picture(fig, [moving])) < 2e-3
    assert blitter.full_draws == 2
    blitter.set_moving([moving])  # the same artists: the kept picture stays
    blitter.draw()
    assert blitter.full_draws == 2
    blitter.set_moving([still])  # the cosine leaves the moving set: it is drawn into the kept picture again
    assert still.get_animated() and not moving.get_animated()
    assert _share_differing(_pixels(blitter.png()), _full_picture(fig, [still])) < 2e-3
    assert blitter.full_draws == 3


def test_blitter_projects_3d_artists():
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    fig = apps.app_figure((4.0, 4.0))
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(-1, 1)
    bones = Line3DCollection([np.array([[0, 0, 0], [1, 0, 0]])], linewidths=3)
    ax.add_collection3d(bones, autolim=False)
    blitter = apps.Blitter(fig, [bones])
    blitter.draw()
    bones.set_segments([np.array([[0, 0, 0], [0, 0, 0.9]])])  # the bone turns up
    assert _share_differing(_pixels(blitter.png()), _full_picture(fig, [bones])) < 2e-3
    assert blitter.full_draws == 1


def test_content_artists_leave_out_frames_labels_and_legends(two_lines):
    fig, ax, t, still, moving = two_lines
    ax.legend(["sin", "cos"])
    span = ax.axvspan(0.2, 0.4)
    text = ax.text(0.5, 0.5, "x")
    content = apps.content_artists(fig)
    assert {id(a) for a in (still, moving, span, text)} <= {id(a) for a in content}
    assert ax.get_legend() not in content and ax.title not in content and ax.patch not in content


@pytest.mark.parametrize("channels", [4, 3], ids=["rgba", "rgb"])
def test_the_png_encoder_is_lossless(channels):
    """apps._png writes its own PNG: PIL must read back every byte, at every zlib level it is given."""
    pixels = np.random.default_rng(0).integers(0, 256, (37, 53, channels), dtype=np.uint8)
    pixels[10:20] = 255  # flat rows too, as a figure has
    for level in (0, 1, 9):
        back = np.asarray(Image.open(io.BytesIO(apps._png(pixels, level))))
        assert back.shape == pixels.shape and np.array_equal(back, pixels), level


def test_show_png_puts_one_image_widget_in_the_output_and_then_only_sets_its_bytes(capsys):
    import ipywidgets as widgets

    output = widgets.Output()
    first, second = apps._png(np.zeros((4, 5, 4), np.uint8)), apps._png(np.full((4, 5, 4), 255, np.uint8))
    apps.show_png(output, first)
    image = output.figure_image
    assert isinstance(image, widgets.Image) and image.format == "png" and image.value == first
    apps.show_png(output, second)
    assert output.figure_image is image and image.value == second  # the same widget: only the bytes travel


# --- the app ---------------------------------------------------------------------------------


def _module_example() -> str:
    """The complete app of the module docstring."""
    doc = apps.__doc__
    block = doc[doc.index("A complete app::") + len("A complete app::"):].split("\n\n", 1)[1]
    lines = []
    for line in block.split("\n"):
        if line and not line.startswith("    "):
            break
        lines.append(line[4:])
    return "\n".join(lines)


def test_the_documented_example_builds_a_blitting_app(capsys):
    namespace = {}
    exec(compile(_module_example(), "apps-docstring-example", "exec"), namespace)  # noqa: S102 -- our own docstring
    app = namespace["app"]
    assert isinstance(app, apps.WidgetAppBox) and app.moving == [namespace["line"]]
    png = app.png
    app.controls["f"].value = 2.0
    assert app.png != png and app.status.value == ""
    assert app.blitter.full_draws == 1, "a fixed range: only the line is redrawn"
    assert np.allclose(namespace["line"].get_ydata(), np.sin(2 * np.pi * 2.0 * namespace["t"]))
    assert len(app.update_seconds) == 2
    capsys.readouterr()  # outside a kernel the Output widget prints its display() calls


def test_an_invalid_combination_shows_its_message_and_keeps_the_figure(two_lines, capsys):
    fig, ax, t, still, moving = two_lines
    controls = {"a": apps.slider("amplitude", 1.0, -1.0, 1.0), "b": apps.slider("offset", 0.0, -1.0, 1.0)}

    def update(app):
        if controls["a"].value <= 0:
            raise ParameterError("amplitude", controls["a"].value, "a positive amplitude")
        moving.set_ydata(controls["a"].value * np.cos(2 * np.pi * t) + controls["b"].value)

    app = apps.make_app(fig, controls, update, moving=[moving], error_note="Try the other slider.")
    png = app.png
    controls["a"].value = -0.5
    assert "positive amplitude" in app.status.value and "Try the other slider." in app.status.value
    assert app.png == png, "the last valid figure stays"
    controls["a"].value = 0.5
    assert app.status.value == "" and app.png != png
    with app.hold():
        controls["a"].value = 0.7
        controls["b"].value = 0.2
    assert len(app.update_seconds) == 4, "one refresh for the two changes in hold()"
    assert np.allclose(moving.get_ydata(), 0.7 * np.cos(2 * np.pi * t) + 0.2)
    capsys.readouterr()


def test_an_app_without_moving_artists_draws_the_whole_figure(two_lines, capsys):
    fig, ax, t, still, moving = two_lines
    controls = {"a": apps.slider("amplitude", 1.0, 0.1, 1.0)}
    app = apps.make_app(fig, controls, lambda app: moving.set_ydata(controls["a"].value * np.cos(2 * np.pi * t)))
    controls["a"].value = 0.3
    assert not app.moving and app.blitter.full_draws == 0
    assert _share_differing(_pixels(app.png), _full_picture(fig, [])) == 0.0
    capsys.readouterr()


def test_slider_and_its_range():
    s = apps.slider("angle (deg)", 10.0, -30.0, 30.0, step=1.0, fmt=".0f", width="300px", label_width="120px")
    assert (s.value, s.min, s.max, s.step, s.readout_format) == (10.0, -30.0, 30.0, 1.0, ".0f")
    assert s.continuous_update and s.layout.width == "300px" and s.style.description_width == "120px"
    apps.set_slider_range(s, 50.0, 90.0, 70.0)  # a range that does not hold the old value
    assert (s.min, s.max, s.value) == (50.0, 90.0, 70.0)


def test_error_html_escapes_the_message():
    text = apps.error_html(ParameterError("x", "<b>", "a number"), note="see §4")
    assert "&lt;b&gt;" in text and "see §4" in text


# --- one toolkit for the whole viz package ----------------------------------------------------


def test_no_viz_module_imports_another_modules_private_names():
    found = []
    for path in sorted(VIZ.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("workbench"):
                found += [f"{path.name}: from {node.module} import {a.name}" for a in node.names if a.name.startswith("_")]
    assert not found, found


def test_only_the_toolkit_blits():
    """Every blitting app goes through apps.Blitter: no other module keeps or restores a background."""
    blitting = [p.name for p in sorted(VIZ.glob("*.py")) if re.search(r"copy_from_bbox|restore_region", p.read_text(encoding="utf-8"))]
    assert blitting == ["apps.py"], blitting


def test_names_moved_to_the_toolkit_stay_importable_where_they_were():
    from workbench.viz import wingbeat

    assert wingbeat.WidgetAppBox is apps.WidgetAppBox and wingbeat.content_artists is apps.content_artists
