"""Lesson 04's whole-bird app: the edited characteristic points on the glide polar, a tethered beat and a short flight (§4.4).

:func:`explore_bird_polar` follows a :class:`workbench.viz.aero.LiftDragExplorer`:
every time its points move, the bird's glide ratio and glide polar
(:func:`workbench.polar.glide_polar`) and the default beat's tethered lift and
thrust (:func:`workbench.polar.tethered_forces`) are redrawn for the edited
curves beside the bird's own. A button flies a few re-annealed beats with the
edited curves and the same beats with the original ones
(:func:`short_flight`, :func:`workbench.synthesis.synthesize`).
"""

from __future__ import annotations

import dataclasses
import html
import time

import numpy

from workbench.errors import WorkbenchError
from workbench.polar import glide_polar, tethered_forces
from workbench.viz.apps import fast_mode

__all__ = ["FlightNumbers", "short_flight", "explore_bird_polar", "flight_settings"]

#: The app's figure resolution: 840 px wide, so JupyterLab shows it at its own size; 11-point text reads as 9.2 points (workbench.viz.apps.display_points).
APP_DPI = 80
_FONT = 11.0
_EDITED, _ORIGINAL = "#1f5fa8", "#8c8c8c"


@dataclasses.dataclass(frozen=True)
class FlightNumbers:
    """What :func:`short_flight` reports of a flight: per beat and on average.

    Attributes
    ----------
    status : str
        How the synthesis ended (``"max_beats"``, ``"reached_end"``, ...).
    deviations, speed_errors, frequencies : tuple of float
        Per beat: distance from the path at the beat's end (m), speed error
        (m/s) and wingbeat frequency (Hz) (:class:`workbench.synthesis.BeatRecord`).
    mean_speed : float
        The trunk's mean speed over the flight, m/s.
    seconds : float
        Wall time: building the simulator (a first compile of edited curves included) and annealing.
    """

    status: str
    deviations: tuple
    speed_errors: tuple
    frequencies: tuple
    mean_speed: float
    seconds: float

    @property
    def final_deviation(self) -> float:
        return float(self.deviations[-1]) if self.deviations else float("nan")

    @property
    def mean_frequency(self) -> float:
        return float(numpy.mean(self.frequencies)) if self.frequencies else float("nan")


def flight_settings() -> dict:
    """The short flight's size: 4 beats of 40 iterations (fast mode: 2 of 3, interpreted: no compile)."""
    if fast_mode():
        return {"beats": 2, "iterations": 3, "mode": "interpreted"}
    return {"beats": 4, "iterations": 40, "mode": "auto"}


def short_flight(bird, scenario=None, *, beats=4, iterations=40, seed=0, mode="auto") -> FlightNumbers:
    """A few beats of ``bird`` re-annealed along its cruise path (§6), for comparing curves (§4.4).

    ``bird`` is a Bird (e.g. ``Bird.with_curves(...)``) or a name; ``scenario``
    defaults to ``"<bird>-cruise"``. One worker, so the result does not
    depend on the machine; the first flight of newly edited curves compiles
    their step (10–20 s with ``mode="auto"``), later ones reuse it.
    """
    from workbench.birds import Bird, load_bird
    from workbench.simulate import build
    from workbench.synthesis import synthesize

    bird = bird if isinstance(bird, Bird) else load_bird(bird)
    started = time.perf_counter()
    result = synthesize(
        bird, scenario or f"{bird.name}-cruise", iterations=int(iterations), max_beats=int(beats), seed=int(seed), workers=1, simulator=build(bird, mode=mode)
    )
    seconds = time.perf_counter() - started
    speeds = numpy.linalg.norm(numpy.asarray(result.trajectory.velocity, dtype=float), axis=-1)
    return FlightNumbers(
        result.status,
        tuple(float(d) for d in result.deviations()),
        tuple(float(e) for e in result.speed_errors()),
        tuple(float(f) for f in result.frequencies()),
        float(speeds.mean()),
        seconds,
    )


def _table(rows, head=("", "original", "edited")) -> str:
    cells = "".join(f"<th style='padding:0 10px'>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td style='padding:0 10px'>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table style='font-size:14px'><tr>{cells}</tr>{body}</table>"


def explore_bird_polar(explorer, *, flight=None):
    """The whole-bird app of lesson 04, following ``explorer``'s edited points (§4.4).

    Parameters
    ----------
    explorer : workbench.viz.aero.LiftDragExplorer
        The point editor (:func:`workbench.viz.aero.explore_lift_and_drag`).
    flight : dict, optional
        ``short_flight`` options for the button (default :func:`flight_settings`).

    Returns
    -------
    workbench.viz.apps.WidgetAppBox
        Three panels: the glide ratio L/D over the angle of attack, the steady
        glide's sink over its airspeed, and the default beat's tethered lift
        and thrust over the beat (edited solid, the bird's own grey dashed);
        a readout table (best glide, beat-averaged lift / weight and thrust);
        the button ``controls["fly"]`` (or ``app.fly()``) and
        ``app.flights = (original, edited)`` (:class:`FlightNumbers`) after it.
        ``app.glide``, ``app.beat``: the edited :class:`~workbench.polar.GlidePolar`
        and :class:`~workbench.polar.TetheredForces`.
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure, content_artists, steady_ylim

    flight = dict(flight_settings() if flight is None else flight)
    fig = app_figure((10.5, 3.7), dpi=APP_DPI)
    ax_ratio, ax_sink, ax_beat = fig.subplots(1, 3, gridspec_kw={"left": 0.065, "right": 0.99, "bottom": 0.17, "top": 0.89, "wspace": 0.36})
    lines = {}
    for key, color, style in (("original", _ORIGINAL, "--"), ("edited", _EDITED, "-")):
        (lines[f"ratio_{key}"],) = ax_ratio.plot([], [], style, color=color, lw=1.6, label=key)
        (lines[f"sink_{key}"],) = ax_sink.plot([], [], style, color=color, lw=1.6)
        (lines[f"lift_{key}"],) = ax_beat.plot([], [], style, color=color, lw=1.6, label=f"lift ({key})")
        (lines[f"thrust_{key}"],) = ax_beat.plot([], [], style, color="#c0392b" if key == "edited" else "#d9a19a", lw=1.4, label=f"thrust ({key})")
    (best,) = ax_ratio.plot([], [], "o", color=_EDITED, ms=6)
    weight_line = ax_beat.axhline(0.0, color="k", lw=0.8, ls=":")
    ax_beat.axhline(0.0, color="k", lw=0.5)
    ax_ratio.set(xlabel="angle of attack (deg)", ylabel="glide ratio L / D", title="glide: wings spread, at cruise speed")
    ax_sink.set(xlabel="glide airspeed (m/s)", ylabel="sink (m/s)", title="steady glide: sink vs airspeed")
    ax_beat.set(xlabel="time in the beat / period", ylabel="force (N)", title="beat: lift (blue), thrust (red)")
    weight_label = ax_beat.text(0.01, 0.0, "weight", fontsize=_FONT, va="bottom", transform=ax_beat.get_yaxis_transform())
    ax_ratio.legend(loc="upper right", fontsize=_FONT, frameon=False)
    for ax in (ax_ratio, ax_sink, ax_beat):
        ax.tick_params(labelsize=_FONT)
        ax.xaxis.label.set_size(_FONT)
        ax.yaxis.label.set_size(_FONT)
        ax.title.set_size(_FONT)
        ax.grid(alpha=0.3)

    button = widgets.Button(description="fly with these curves", button_style="primary", icon="play",
                            tooltip=f"re-anneal {flight['beats']} beats ({flight['iterations']} iterations each) with the edited curves and with the original ones",
                            layout=widgets.Layout(width="220px"))
    flight_box = widgets.HTML()
    state = {"bird": None, "glide0": None, "beat0": None, "flight0": {}}

    def bases(bird):
        """The bird's polar and beat (their bases are computed once per bird: about 0.7 s)."""
        if state["bird"] is not bird:
            state["bird"] = bird
            state["glide0"] = glide_polar(bird)
            state["beat0"] = tethered_forces(bird)
            flight_box.value = ""
            return True
        return False

    def update(app):
        new_bird = bases(explorer.bird_data)
        glide0, beat0 = state["glide0"], state["beat0"]
        glide = glide0.with_curves(explorer.lift, explorer.drag)
        beat = beat0.with_curves(explorer.lift, explorer.drag)
        app.glide, app.beat = glide, beat
        phase = beat0.times / beat0.beat.duration
        ratios = []
        for key, g, b in (("original", glide0, beat0), ("edited", glide, beat)):
            ok = g.lift > 0.0
            ratio = numpy.where(ok, g.glide_ratio, numpy.nan)
            lines[f"ratio_{key}"].set_data(g.angles_deg, ratio)
            fast = g.glide_speed <= 3.0 * g.speed  # past 3x cruise speed the glide is a dive
            lines[f"sink_{key}"].set_data(g.glide_speed[ok & fast], g.sink_speed[ok & fast])
            lines[f"lift_{key}"].set_data(phase, b.lift)
            lines[f"thrust_{key}"].set_data(phase, b.thrust)
            ratios.append(ratio)
        angle, top = glide.best_glide()
        best.set_data([angle], [top])
        weight_line.set_ydata([beat0.weight, beat0.weight])
        weight_label.set_y(beat0.weight)
        if new_bird:
            ax_ratio.set_xlim(glide0.angles_deg[0], glide0.angles_deg[-1])
            ax_beat.set_xlim(0.0, 1.0)
        ax_ratio.set_ylim(*_steady(ax_ratio, new_bird, steady_ylim, *ratios, [0.0]))
        if new_bird:  # fixed per bird: the post-stall branch would otherwise rescale it on every move
            ax_sink.set_xlim(0.0, 3.0 * glide0.speed)
            ax_sink.set_ylim(max(0.5, 10.0 * float(numpy.nanmin(glide0.sink_speed))), 0.0)
        ax_beat.set_ylim(*_steady(ax_beat, new_bird, steady_ylim, beat0.lift, beat0.thrust, beat.lift, beat.thrust, [beat0.weight, 0.0]))
        a0, r0 = glide0.best_glide()
        rows = [
            ("best glide ratio L/D (angle)", f"{r0:.1f} ({a0:.0f}°)", f"{top:.1f} ({angle:.0f}°)"),
            ("sink at the best glide (m/s)", f"{_at(glide0, a0, 'sink_speed'):.2f}", f"{_at(glide, angle, 'sink_speed'):.2f}"),
            ("beat: mean lift / weight", f"{beat0.lift_to_weight:.3f}", f"{beat.lift_to_weight:.3f}"),
            ("beat: mean thrust (N)", f"{beat0.mean_thrust:.2f}", f"{beat.mean_thrust:.2f}"),
        ]
        name = getattr(explorer.bird_data, "name", "")
        app.readout.value = f"<b>{html.escape(name)}</b> at {glide0.speed:g} m/s, weight {beat0.weight:.1f} N" + _table(rows)

    app = WidgetAppBox(fig, {"fly": button}, update, rows=[], moving=content_artists(fig))
    app.children = [app.status, widgets.HBox([app.readout, widgets.VBox([button, flight_box])]), app.output]
    app.flights, app.flight_box, app.flight_settings = None, flight_box, flight

    def fly(_=None):
        """Re-anneal ``flight['beats']`` beats with the edited curves and with the original ones."""
        bird = explorer.bird_data
        try:
            edited = bird.with_curves(lift=explorer.lift, drag=explorer.drag)
        except WorkbenchError as err:
            flight_box.value = f"<span style='color:#b00020'>{html.escape(str(err))}</span>"
            return None
        button.disabled = True
        flight_box.value = f"flying {flight['beats']} beats… (new curves compile their step first: 10–20 s)"
        try:
            original = state["flight0"].get(id(bird))
            if original is None:
                original = state["flight0"][id(bird)] = short_flight(bird, **flight)
            mine = short_flight(edited, **flight)
        except WorkbenchError as err:  # a bird without a bundled "<name>-cruise": pass flight={"scenario": ...}
            flight_box.value = f"<span style='color:#b00020'>the flight failed: {html.escape(str(err))}</span>"
            return None
        finally:
            button.disabled = False
        app.flights = (original, mine)
        rows = [
            ("status", original.status, mine.status),
            ("deviation at the end (m)", f"{original.final_deviation:.2f}", f"{mine.final_deviation:.2f}"),
            ("mean speed (m/s)", f"{original.mean_speed:.2f}", f"{mine.mean_speed:.2f}"),
            ("mean speed error (m/s)", f"{numpy.mean(original.speed_errors):.2f}", f"{numpy.mean(mine.speed_errors):.2f}"),
            ("wingbeat frequency (Hz)", f"{original.mean_frequency:.2f}", f"{mine.mean_frequency:.2f}"),
            ("seconds", f"{original.seconds:.1f}", f"{mine.seconds:.1f}"),
        ]
        flight_box.value = f"{len(mine.deviations)} beats, {flight['iterations']} iterations each:" + _table(rows)
        return app.flights

    app.fly = fly
    button.on_click(fly)
    explorer.on_curves(lambda _explorer: app.refresh())
    app.refresh()
    return app


def _at(polar, angle, name) -> float:
    return float(getattr(polar, name)[int(numpy.argmin(numpy.abs(polar.angles_deg - angle)))])


def _steady(ax, refit, steady_ylim, *arrays):
    """The y-range to show: steady while the data fit (only the curves redraw), fitted anew for a new bird."""
    before = ax.get_ylim()
    if refit:
        before = (numpy.inf, -numpy.inf)
    steady_ylim(ax, before, *arrays)
    return ax.get_ylim()
