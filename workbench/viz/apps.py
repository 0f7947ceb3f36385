"""The toolkit of the lessons' widget apps: controls above one figure that is redrawn in place.

Every ``explore_*`` app of :mod:`workbench.viz` is built from these parts, and
so can yours: an exercise, a new knob of the model, a figure of your own.

Building an app
---------------
1. Make the figure with :func:`app_figure` (it lives outside pyplot, so the
   notebook does not show it a second time) and draw on it once, keeping
   the artists that will move (lines, texts, patches).
2. Make the controls: :func:`slider`, or any ``ipywidgets`` widget, in a
   dict by name.
3. Write ``update(app)``: read ``app.controls[name].value`` and move the
   artists' data (``line.set_ydata(...)``); numbers for the reader may go to
   ``app.readout.value`` (HTML). Raise a :class:`workbench.errors.WorkbenchError`
   (``ParameterError`` ...) for an invalid combination: the app shows its
   message and keeps the last valid figure.
4. ``app = make_app(figure, controls, update, moving=[...])`` and leave
   ``app`` as the cell's last line.

A complete app::

    import numpy
    from workbench.viz.apps import app_figure, make_app, slider

    fig = app_figure((6.0, 3.0))
    ax = fig.add_subplot()
    t = numpy.linspace(0.0, 1.0, 200)
    (line,) = ax.plot(t, numpy.sin(2 * numpy.pi * t))
    ax.set_ylim(-1.1, 1.1)  # a fixed range: only the line is redrawn
    controls = {"f": slider("frequency (Hz)", 1.0, 0.5, 5.0)}

    def update(app):
        line.set_ydata(numpy.sin(2 * numpy.pi * app.controls["f"].value * t))

    app = make_app(fig, controls, update, moving=[line])
    app

Drive it from code as a student would with the mouse
(``app.controls["f"].value = 2.0``); ``app.png`` is the picture shown,
``app.update_seconds`` the time of every refresh.

Beyond the example: ``rows=[widgets.HBox([...]), ...]`` lays the controls
out; ``triggers=`` names the controls that refresh the app, for a control
you handle yourself, such as a bird dropdown (:func:`bird_names`) that puts
the bird's ranges on the sliders (:func:`set_slider_range`) inside
``with app.hold():``, one refresh for all of them. An app that keeps more
state subclasses :class:`WidgetAppBox` and may extend its ``render``
(:class:`workbench.viz.flight.WingbeatApp` does).

Fast redraws (blitting)
-----------------------
An app that names its ``moving`` artists draws the rest of the figure (axes,
ticks, labels, legends) once and keeps that picture; each refresh then
draws only the moving artists over it (:class:`Blitter`), several times
faster than a whole figure. The kept picture is drawn again by itself when
an axis range, title or axis label changes, so the figure shown is always
the whole figure. Keep ranges steady (:func:`steady_ylim`) to stay on the
fast path; call :meth:`WidgetAppBox.invalidate` after changing anything
else that is not moving (a fixed curve's data, a legend).
``moving=content_artists(fig)`` moves everything inside the axes.
Without ``moving`` every refresh draws the whole figure.

The figure reaches the notebook as a PNG rendered by Agg, so the apps need
no particular matplotlib backend (no ipympl).

Lessons under test
------------------
:func:`fast_mode` says whether the lessons run in the test suite's quick
mode (``WORKBENCH_FAST=1``): fewer iterations, no 3D animations.
"""

from __future__ import annotations

import contextlib
import html
import io
import os
import struct
import time
import zlib

import ipywidgets as widgets
import numpy

from workbench.errors import WorkbenchError

__all__ = [
    "DEFAULT_DPI",
    "Blitter",
    "WidgetAppBox",
    "app_figure",
    "bird_names",
    "content_artists",
    "error_html",
    "fast_mode",
    "fit_ylim",
    "make_app",
    "MIN_SLIDER_TRACK_PX",
    "MIN_TEXT_PT",
    "display_points",
    "small_texts",
    "enlarge_small_texts",
    "set_slider_range",
    "set_span",
    "show_png",
    "slider",
    "steady_ylim",
]

#: Resolution of an app's figure unless it asks for another: low enough that a redraw stays well under 0.3 s.
DEFAULT_DPI = 80
#: CSS pixels per inch: the browser shows an app's PNG one image pixel per CSS pixel (the
#: figures are narrower than JupyterLab's output area), and 1 CSS pt is 96/72 CSS px.
CSS_DPI = 96
#: Smallest text an app's figure may show, in points as the reader sees it (issue 14: 5-6 pt was unreadable).
MIN_TEXT_PT = 9.0
#: Shortest slider track, CSS px, that a mouse can drag with some precision (issue 14: 10 px was not).
MIN_SLIDER_TRACK_PX = 200


def fast_mode() -> bool:
    """True when the lessons run in the test suite's quick mode.

    The one switch is the environment variable ``WORKBENCH_FAST``: set to
    anything but ``""`` or ``"0"`` (the tests, CI and the browser tests set
    ``WORKBENCH_FAST=1``) it turns the quick mode on; unset, empty or ``"0"``
    it is off. Lessons then shorten their optimizations and skip 3D
    animations, never their cells.
    """
    return os.environ.get("WORKBENCH_FAST", "").strip() not in ("", "0")


# --- the figure ---------------------------------------------------------------------------


def display_points(fig, fontsize) -> float:
    """The size, in points on the reader's screen, of text of ``fontsize`` points in ``fig``.

    An app's PNG is ``figsize * dpi`` pixels and is shown one image pixel per
    CSS pixel, so a ``fontsize``-point text appears at ``fontsize * dpi / 96``
    CSS points: a 7-point label at 72 dpi reads as 5.25 points.
    """
    return float(fontsize) * float(fig.dpi) / CSS_DPI


def small_texts(fig, min_pt: float = MIN_TEXT_PT) -> list:
    """``(text, points on screen)`` of every visible, non-empty text of ``fig`` below ``min_pt``.

    Draws the figure first, so tick labels are the ones the reader sees.
    """
    import matplotlib.text

    fig.canvas.draw()
    found = []
    for text in fig.findobj(matplotlib.text.Text):
        if not (text.get_visible() and text.get_text().strip()):
            continue
        axes = text.axes
        if axes is not None and not axes.get_visible():
            continue
        points = display_points(fig, text.get_fontsize())
        if points < min_pt:
            found.append((text.get_text(), round(points, 2)))
    return found


def enlarge_small_texts(fig, min_pt: float = MIN_TEXT_PT) -> None:
    """Raise every text of ``fig`` smaller than ``min_pt`` on screen to ``min_pt`` (:func:`display_points`).

    Tick labels through ``tick_params``, so the ticks an axis makes later keep
    the size; the caller leaves room for the larger text (figure size, spacing).
    """
    import matplotlib.text

    least = min_pt * CSS_DPI / float(fig.dpi)  # the fontsize that shows as min_pt
    for ax in fig.axes:
        for axis in ("x", "y", "z"):
            if hasattr(ax, f"{axis}axis"):
                labels = getattr(ax, f"get_{axis}ticklabels")()
                size = labels[0].get_fontsize() if labels else matplotlib.rcParams[f"{'x' if axis == 'z' else axis}tick.labelsize"]
                if isinstance(size, str) or size < least:
                    ax.tick_params(axis=axis, labelsize=least)
        legend = ax.get_legend()
        if legend is not None and legend.get_title().get_text():
            legend.get_title().set_fontsize(max(least, legend.get_title().get_fontsize()))
    for text in fig.findobj(matplotlib.text.Text):
        if text.get_fontsize() < least:
            text.set_fontsize(least)


def app_figure(figsize, dpi=DEFAULT_DPI):
    """A figure for an app: outside pyplot, with its own Agg canvas.

    Parameters
    ----------
    figsize : (float, float)
        Width and height, inches.
    dpi : float
        Resolution; the figure's PNG is ``figsize * dpi`` pixels, and its
        redraw time grows with that.

    Returns
    -------
    matplotlib.figure.Figure
        pyplot never sees it, so an inline backend does not show it a second
        time below the app.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def content_artists(fig):
    """What the axes of ``fig`` draw inside them (lines, patches, texts, collections), in drawing order.

    Everything but the axes' frames, ticks, labels, titles and legends: the
    part of the figure that sliders move, as ``moving`` artists of a
    :class:`Blitter`. Legends stay in the kept picture (drawing one costs as
    much as all the curves); an app whose legend changes must call
    :meth:`Blitter.invalidate`, or list its moving artists itself.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    list of matplotlib.artist.Artist
        Axes by axes, each axes' artists by z-order.
    """
    from matplotlib.axis import Axis
    from matplotlib.legend import Legend
    from matplotlib.spines import Spine

    out = []
    for ax in fig.axes:
        fixed = {ax.patch, ax.title, ax._left_title, ax._right_title}
        children = [a for a in ax.get_children() if a not in fixed and not isinstance(a, (Axis, Spine, Legend))]
        out += sorted(children, key=lambda a: a.get_zorder())
    return out


def _png(rgba, compress_level=1) -> bytes:
    """PNG bytes of an (h, w, 4) RGBA or (h, w, 3) RGB uint8 buffer: unfiltered rows, a fast zlib level.

    Written here rather than by PIL: PIL's encoder spends most of its time
    choosing row filters, which a figure of flat colours gains little from
    (1200 x 1056 px: 17 ms against PIL's 39 ms, 239 kB against 220 kB).
    """
    pixels = numpy.asarray(rgba, dtype=numpy.uint8)
    height, width, channels = pixels.shape
    rows = numpy.zeros((height, 1 + width * channels), numpy.uint8)  # each row: filter type 0 (none), then its pixels
    rows[:, 1:] = pixels.reshape(height, width * channels)
    header = struct.pack(">IIBBBBB", width, height, 8, {4: 6, 3: 2}[channels], 0, 0, 0)  # 8 bits, RGBA (6) or RGB (2)
    return b"".join((b"\x89PNG\r\n\x1a\n", _png_chunk(b"IHDR", header),
                     _png_chunk(b"IDAT", zlib.compress(rows, compress_level)), _png_chunk(b"IEND", b"")))


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data, CRC-32 of type and data."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


class Blitter:
    """Redraws only a figure's moving artists over a kept picture of the rest (blitting).

    The first :meth:`draw` draws the whole figure but the moving artists
    (they are marked ``animated``, which a full draw skips, while ``savefig``
    still draws them) and keeps that picture; every later :meth:`draw`
    restores it and draws the moving artists over it. The picture is drawn
    again when an axis range, an axes' title or axis label (unless that
    title or ``Axis`` is itself moving) or the figure's title has changed
    (new ticks, new text), after :meth:`invalidate`, and after
    :meth:`set_moving` with other artists. 3D artists are projected before
    they are drawn.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        A figure with an Agg canvas (:func:`app_figure`).
    moving : sequence of matplotlib.artist.Artist
        The artists a refresh changes.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    moving : list of matplotlib.artist.Artist
        The artists redrawn on every :meth:`draw`.
    full_draws : int
        How many draws drew the whole figure (the others drew only ``moving``).
    """

    def __init__(self, figure, moving=()):
        self.figure = figure
        self.moving = []
        self.full_draws = 0
        self._background = None
        self._key = None  # what the kept picture was drawn with (see _picture_key)
        self.set_moving(moving)

    def set_moving(self, artists):
        """Make ``artists`` the ones redrawn every time; other artists than before redraw the kept picture.

        Artists no longer listed are drawn with the rest of the figure again.
        """
        artists = list(artists)
        if [id(a) for a in artists] == [id(a) for a in self.moving]:
            return
        listed = {id(a) for a in artists}
        for artist in self.moving:
            if id(artist) not in listed:
                artist.set_animated(False)
        for artist in artists:
            artist.set_animated(True)  # left out of the kept picture
        self.moving = artists
        self.invalidate()

    def invalidate(self):
        """Draw the kept picture again at the next :meth:`draw` (after a change of something not moving)."""
        self._background = None

    def _picture_key(self):
        """The ranges and texts the kept picture shows (a moving title or axis is redrawn anyway)."""

        def text(artist, value):
            return None if artist.get_animated() else value

        fig = self.figure
        axes = tuple(
            (ax.get_xlim(), ax.get_ylim(), text(ax.title, ax.get_title()), text(ax.xaxis, ax.get_xlabel()), text(ax.yaxis, ax.get_ylabel()))
            for ax in fig.axes
        )
        return axes, fig.get_suptitle()

    def draw(self):
        """Bring the canvas up to date; returns its RGBA buffer, shape (height, width, 4), uint8."""
        canvas = self.figure.canvas
        key = self._picture_key()
        if self._background is None or key != self._key:
            canvas.draw()  # skips the animated (moving) artists
            self._background, self._key = canvas.copy_from_bbox(self.figure.bbox), key
            self.full_draws += 1
        else:
            canvas.restore_region(self._background)
        for artist in self.moving:
            if hasattr(artist, "do_3d_projection"):
                artist.do_3d_projection()  # Axes3D.draw does this for the artists it draws itself
            self.figure.draw_artist(artist)
        return numpy.asarray(canvas.buffer_rgba())

    def png(self, compress_level=1) -> bytes:
        """:meth:`draw`, as PNG bytes."""
        return _png(self.draw(), compress_level)


# --- the app ---------------------------------------------------------------------------------


def error_html(err, note="") -> str:
    """The message of an invalid combination as HTML, with an optional hint below it."""
    note = f"<br><small>{note}</small>" if note else ""
    return f'<p style="color:#b00020"><b>Not a valid combination:</b> {html.escape(str(err))}{note}</p>'


def show_png(output, png: bytes):
    """Show PNG bytes in an ``ipywidgets.Output``, replacing what it showed (no flicker).

    The Output shows one ``ipywidgets.Image``, put there on the first call;
    later calls only set its value. The browser then gets the bytes as a
    binary message and swaps the picture's source, where displaying a new
    image would send them as base64 text and build a new output each time.
    """
    from IPython.display import display

    image = getattr(output, "figure_image", None)
    if image is None:
        image = output.figure_image = widgets.Image(format="png")
        with output:
            output.clear_output(wait=True)
            display(image)
    image.value = png


class WidgetAppBox(widgets.VBox):
    """An app: rows of controls, a status line, a readout and one figure redrawn in place.

    Made by :func:`make_app` (or subclassed); display it (it is an
    ``ipywidgets.VBox``) or drive it by setting ``app.controls[name].value``.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The app's one figure (:func:`app_figure`).
    controls : dict of str -> ipywidgets.Widget
    update : callable
        ``update(app)``: reads the controls and moves the figure's artists.
        A :class:`~workbench.errors.WorkbenchError` it raises is shown in
        ``status`` and the figure keeps its last valid state.
    rows : list of ipywidgets.Widget, optional
        The layout of the controls; one row of all of them by default.
    moving : sequence of matplotlib.artist.Artist
        The artists ``update`` changes (see :class:`Blitter`); empty: every
        refresh draws the whole figure.
    error_note : str
        A hint shown below every error message.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    controls : dict of str -> ipywidgets.Widget
        The sliders and dropdowns, by name.
    status : ipywidgets.HTML
        Empty, or the message of an invalid combination.
    readout : ipywidgets.HTML
        Numbers the app reports (ratios, jumps).
    output : ipywidgets.Output
        Where the figure is shown, as a PNG.
    png : bytes
        The last picture shown.
    update_seconds : list of float
        Wall time of every refresh (recompute, render, display), for measuring.
    blitter : Blitter
        The figure's redraws.
    """

    def __init__(self, figure, controls, update, rows=None, moving=(), error_note=""):
        super().__init__()
        self.error_note = error_note
        self.figure = figure
        self.controls = controls
        self._update = update
        self.blitter = Blitter(figure, moving)
        self.status = widgets.HTML()
        self.readout = widgets.HTML()
        self.output = widgets.Output()
        self.png = b""
        self.update_seconds = []
        self._held = 0
        rows = [widgets.HBox(list(controls.values()))] if rows is None else list(rows)
        self.children = [*rows, self.status, self.readout, self.output]

    @property
    def moving(self):
        """The artists redrawn over the kept picture on every refresh (:attr:`Blitter.moving`)."""
        return self.blitter.moving

    def set_moving(self, artists):
        """Replace the moving artists (a new bird or panel adds or drops some): :meth:`Blitter.set_moving`."""
        self.blitter.set_moving(artists)

    def invalidate(self):
        """Redraw the whole figure at the next refresh (after a change of something not moving)."""
        self.blitter.invalidate()

    @contextlib.contextmanager
    def hold(self):
        """Change several controls with a single refresh at the end."""
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1
        self.refresh()

    def refresh(self, change=None):
        """Recompute and redraw; an invalid combination shows its message instead of a traceback.

        ``change`` is ignored: the method can be passed to ``widget.observe``.
        """
        if self._held:
            return
        start = time.perf_counter()
        try:
            self._update(self)
        except WorkbenchError as err:
            # The figure keeps its last valid state; the message says what to change.
            self.status.value = error_html(err, self.error_note)
        else:
            self.status.value = ""
            self.render()
        self.update_seconds.append(time.perf_counter() - start)

    def render(self):
        """Draw the figure (blitting when there are moving artists) into :attr:`png` and show it."""
        if self.blitter.moving:
            self.png = self.blitter.png()
        else:
            buffer = io.BytesIO()
            # A fast zlib level: a somewhat larger PNG, a markedly quicker redraw.
            self.figure.savefig(buffer, format="png", pil_kwargs={"compress_level": 1})
            self.png = buffer.getvalue()
        show_png(self.output, self.png)


def make_app(figure, controls, update, rows=None, *, triggers=None, moving=(), error_note="", draw=True):
    """A :class:`WidgetAppBox` that refreshes whenever one of its ``triggers`` changes.

    Parameters
    ----------
    figure, controls, update, rows, moving, error_note
        As for :class:`WidgetAppBox`.
    triggers : iterable of str, optional
        Names of the controls whose change refreshes the app; every control
        by default. Leave out those you handle yourself (a bird dropdown that
        first resets other controls inside :meth:`WidgetAppBox.hold`).
    draw : bool
        Refresh once now; ``False`` if the caller finishes the app first
        (and refreshes it then).

    Returns
    -------
    WidgetAppBox
    """
    app = WidgetAppBox(figure, controls, update, rows, moving, error_note)
    for name in controls if triggers is None else triggers:
        controls[name].observe(app.refresh, names="value")
    if draw:
        app.refresh()
    return app


# --- controls ---------------------------------------------------------------------------------


def slider(description, value, lo, hi, step=0.01, fmt=".2f", *, width=None, label_width="initial"):
    """A float slider that updates while it is dragged.

    Parameters
    ----------
    description : str
        Its label.
    value, lo, hi, step : float
        Initial value, range and step.
    fmt : str
        Format of the value shown beside it (``".0f"`` for degrees).
    width : str, optional
        CSS width of the whole slider (``"375px"``).
    label_width : str
        CSS width of the label; ``"initial"`` fits the text.

    Returns
    -------
    ipywidgets.FloatSlider
        ``continuous_update`` is on: an app's refresh should stay well under
        0.3 s (measure it with ``app.update_seconds``).
    """
    options = {"layout": {"width": width}} if width is not None else {}
    return widgets.FloatSlider(
        value=value,
        min=lo,
        max=hi,
        step=step,
        description=description,
        readout_format=fmt,
        continuous_update=True,
        style={"description_width": label_width},
        **options,
    )


def set_slider_range(slider, lo, hi, value):
    """Give a slider a new range and value without ipywidgets clamping the value on the way."""
    slider.min, slider.max = min(slider.min, lo), max(slider.max, hi)
    slider.value = value
    slider.min, slider.max = lo, hi


def bird_names() -> list:
    """The bundled birds' names, for a bird dropdown (:func:`workbench.birds.available_birds`)."""
    from workbench.birds import available_birds

    return list(available_birds())


# --- steady axes: the fast path ---------------------------------------------------------------


def set_span(span, x0, x1, visible=True):
    """Move an ``axvspan`` rectangle to ``[x0, x1]`` (instead of making a new one)."""
    span.set_x(x0)
    span.set_width(x1 - x0)
    span.set_visible(visible)


def fit_ylim(ax, *arrays, pad=0.08):
    """Fit the y-range to the finite values of ``arrays``, with ``pad`` of their range as margin.

    Faster than ``relim``/``autoscale`` on axes with spans.
    """
    values = numpy.concatenate([numpy.ravel(a) for a in arrays])
    values = values[numpy.isfinite(values)]
    lo, hi = (values.min(), values.max()) if values.size else (0.0, 1.0)
    margin = pad * (hi - lo) if hi > lo else max(1.0, abs(hi)) * 0.1
    ax.set_ylim(lo - margin, hi + margin)


def steady_ylim(ax, before, *arrays):
    """Keep the y-range ``before`` while the data stay inside it and fill at least half of it.

    Otherwise fit it anew (:func:`fit_ylim`). Small slider moves then leave
    the ticks alone, so a blitting app redraws only its data.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    before : (float, float)
        The range to keep (``ax.get_ylim()`` before the data changed).
    *arrays : array_like
        The data now drawn.
    """
    values = numpy.concatenate([numpy.ravel(a) for a in arrays])
    values = values[numpy.isfinite(values)]
    lo, hi = before
    if values.size and lo <= values.min() and values.max() <= hi and values.max() - values.min() >= 0.5 * (hi - lo):
        ax.set_ylim(lo, hi)
    else:
        fit_ylim(ax, values)
