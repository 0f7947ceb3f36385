"""Figures and apps of the objective, the annealing and synthesized flights (§5–§7; lessons 08–10).

The flight figures take a :class:`workbench.synthesis.FlightResult` (a run in
memory) or the ``(arrays, summary)`` pair of
:func:`workbench.synthesis.load_result` (a run's files, e.g. the shipped
results of lesson 10), and return a matplotlib Figure.

One wingbeat as the synthesis sets it up (:func:`beat_problem`, the first
beat of a scenario) feeds lesson 08 (:func:`explore_objective`: the six terms,
re-weighted live) and lesson 09 (:func:`explore_annealing`: annealing it
behind a button). Lesson 10 reads the shipped results
(:func:`load_flights`, :func:`flights_table`, :func:`explore_flights`) and
measures §7's behaviours on them (:func:`feather_bends`,
:func:`stroke_angles`, :func:`beat_asymmetry`, :func:`bank_angle`,
:func:`drag_along_motion`). The apps are built with the toolkit of
:mod:`workbench.viz.apps` (:class:`~workbench.viz.apps.WidgetAppBox`, moving
artists blitted over a kept picture of the figure, steady axis ranges).
"""

from __future__ import annotations

import dataclasses
import math

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy

from workbench.errors import ParameterError
from workbench.results import flight_segment
from workbench.state import StateLayout
from workbench.objective import TERMS
from workbench.viz.apps import fast_mode  # noqa: F401 -- lessons call vs.fast_mode()
from workbench.viz.apps import set_span, steady_ylim

__all__ = [
    "flight_data",
    "plot_flight_path",
    "plot_flight_speed",
    "beat_frequency_steps",
    "plot_objective_terms",
    "plot_annealing",
    "plot_flight_summary",
    # lessons 08-10
    "beat_problem",
    "Integrands",
    "objective_integrands",
    "plot_weighted_terms",
    "plot_objective_integrands",
    "plot_duration_sweep",
    "explore_objective",
    "explore_annealing",
    "flight_directories",
    "load_flights",
    "flights_table",
    "flight_segment",
    "feather_bends",
    "stroke_angles",
    "beat_asymmetry",
    "bank_angle",
    "drag_along_motion",
    "explore_flights",
]

_TERM_COLOURS = dict(zip(TERMS, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")))


@dataclasses.dataclass(frozen=True)
class FlightData:
    """What the figures need from a run, from memory or from its files."""

    bird: str
    scenario: str
    status: str
    times: numpy.ndarray  #: (n,) s
    position: numpy.ndarray  #: (n, 3) m
    velocity: numpy.ndarray  #: (n, 3) m/s, world
    path_samples: numpy.ndarray  #: (m, 3)
    path_points: numpy.ndarray
    path_speeds: numpy.ndarray
    beat_starts: numpy.ndarray  #: (b,) s
    beat_terms: numpy.ndarray  #: (b, 6)
    beat_values: numpy.ndarray
    beat_durations: numpy.ndarray
    weights: numpy.ndarray  #: (6,) w_p ... w_f
    history_values: numpy.ndarray  #: (b, iterations)
    history_accepted: numpy.ndarray
    history_temperature: numpy.ndarray
    deviation: numpy.ndarray  #: (b,) m
    pennycuick_hz: float
    beat_value_start: numpy.ndarray = dataclasses.field(default_factory=lambda: numpy.zeros(0))  #: (b,) E of each beat's annealing start
    cruise_hz: float = float("nan")  #: the cruise beats' median frequency (summary.json)
    strouhal: float = float("nan")  #: their Strouhal number f A / U (summary.json; NaN in files written before it)


def flight_data(run) -> FlightData:
    """What the figures draw of a run: a FlightResult, a results folder or a loaded ``(arrays, summary)`` pair (:func:`workbench.results.as_flight`)."""
    from workbench.results import as_flight

    if isinstance(run, FlightData):
        return run
    flight = as_flight(run)
    a, summary = flight
    return FlightData(
        flight.bird,
        flight.scenario,
        flight.status,
        flight.times,
        flight.position,
        flight.velocity,
        a["path_samples"],
        a["path_points"],
        a["path_speeds"],
        flight.beat_starts,
        a["beat_terms"],
        a["beat_values"],
        flight.beat_durations,
        flight.weights,
        a["history_values"],
        a["history_accepted"],
        a["history_temperature"],
        a["beat_deviation"],
        float(summary["reference"]["pennycuick_1996_hz"]),
        numpy.array([float(b.get("E_start", numpy.inf)) for b in summary.get("per_beat", [])]),
        float(summary.get("cruise_wingbeat_frequency_hz") or float("nan")),
        float(summary.get("strouhal_number") or float("nan")),
    )


def plot_flight_path(run, axes=None):
    """Path against flight: top view (x–y) and side view (x–z), the desired path dashed (§7, Figure 9)."""
    d = flight_data(run)
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    else:
        fig = axes[0].figure
    for ax, (i, j, label) in zip(axes, ((0, 1, "y (m)"), (0, 2, "z (m)"))):
        ax.plot(d.path_samples[:, i], d.path_samples[:, j], "k--", lw=1.2, label="path p(s)")
        ax.plot(d.position[:, i], d.position[:, j], color="tab:blue", lw=1.6, label="flown (trunk)")
        starts = numpy.searchsorted(d.times, d.beat_starts)
        starts = starts[starts < len(d.times)]
        ax.plot(d.position[starts, i], d.position[starts, j], "o", ms=3, color="tab:blue", label="beat starts")
        ax.set_xlabel("x (m)")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].set_title("top view")
    axes[1].set_title("side view")
    axes[0].legend(loc="best", fontsize=8)
    final = f"{d.deviation[-1]:.2f} m" if d.deviation.size else "n/a"
    fig.suptitle(f"{d.bird}, {d.scenario}: {len(d.beat_starts)} beats, {d.status}; final deviation {final}")
    return fig


def beat_frequency_steps(run) -> tuple:
    """``(edges, frequencies)``: each beat's frequency ``1 / u_T`` held from its start to the next beat's (§6).

    ``edges`` has one more entry than ``frequencies``: the last beat runs to
    the end of the flight (or, if the saved states stop at its start, for its
    own duration), so a step line drawn through them shows every beat, the
    last one included (issue 14: ``step(starts, f, where="post")`` ended the
    line at the last beat's start and left that beat out).
    """
    d = flight_data(run)
    starts = numpy.asarray(d.beat_starts, dtype=float)
    frequencies = 1.0 / numpy.asarray(d.beat_durations, dtype=float)
    if not starts.size:
        return numpy.zeros(1), numpy.zeros(0)
    end = float(d.times[-1]) if len(d.times) else starts[-1]
    if end <= starts[-1]:
        end = starts[-1] + float(d.beat_durations[-1])
    return numpy.append(starts, end), frequencies


def plot_flight_speed(run, ax=None):
    """Trunk speed against the path's desired speed at the closest point, and the wingbeat frequency (§7)."""
    from workbench.path import FlightPath

    d = flight_data(run)
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 3.4), layout="constrained")
    else:
        fig = ax.figure
    path = FlightPath(d.path_points, d.path_speeds)
    every = max(1, len(d.times) // 300)
    t, pos = d.times[::every], d.position[::every]
    s, desired = [], []
    hint = 0.0
    for p in pos:
        hint = path.closest(p, s_hint=hint, window=0.25 * path.length + 1.0)
        s.append(hint)
        desired.append(float(path.speed(hint)))
    ax.plot(d.times, numpy.linalg.norm(d.velocity, axis=1), color="tab:blue", lw=1.2, label="|q̇_p| flown")
    ax.plot(t, desired, "k--", lw=1.2, label="v(s) desired at the closest point")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed (m/s)")
    ax.grid(alpha=0.3)
    if d.beat_durations.size:
        twin = ax.twinx()
        edges, frequencies = beat_frequency_steps(d)
        twin.stairs(frequencies, edges, color="tab:red", lw=1.0, baseline=None, label="wingbeat frequency")
        twin.axhline(d.pennycuick_hz, color="tab:red", ls=":", lw=1.0, label=f"Pennycuick 1996: {d.pennycuick_hz:.2f} Hz")
        twin.set_ylabel("frequency (Hz)", color="tab:red")
        twin.set_ylim(0, 2.0 * max(d.pennycuick_hz, float(numpy.max(1.0 / d.beat_durations))))
        twin.legend(loc="lower right", fontsize=8)
    ax.legend(loc="lower left", fontsize=8)
    cruise = f"; cruise {d.cruise_hz:.2f} Hz (Pennycuick 1996 {d.pennycuick_hz:.2f} Hz)" if numpy.isfinite(d.cruise_hz) else ""
    strouhal = f", Strouhal {d.strouhal:.2f} (birds 0.2-0.4)" if numpy.isfinite(d.strouhal) else ""
    ax.set_title(f"{d.bird}, {d.scenario}: speed{cruise}{strouhal}")
    return fig


def plot_objective_terms(run, ax=None, weighted=True):
    """The six terms of E per beat, weighted by the bird's weights (§5.1), log scale, stacked in time."""
    d = flight_data(run)
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    else:
        fig = ax.figure
    values = d.beat_terms * (d.weights if weighted else 1.0)
    x = numpy.arange(len(values))
    for i, k in enumerate(TERMS):
        ax.semilogy(x, numpy.maximum(values[:, i], 1e-8), "o-", ms=3, lw=1, color=_TERM_COLOURS[k], label=(f"w·{k}" if weighted else k))
    ax.semilogy(x, numpy.maximum(d.beat_values, 1e-8), "k-", lw=2, label="E")
    ax.set_xlabel("wingbeat")
    ax.set_ylabel("weighted term" if weighted else "term")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax.set_title(f"{d.bird}, {d.scenario}: the objective of each chosen beat")
    return fig


def plot_annealing(history_or_run, beat: int | None = None, axes=None):
    """Annealing one wingbeat (§5.2): E of every candidate, the current and best E, the temperature, accepted moves.

    ``history_or_run``: an :class:`workbench.anneal.AnnealHistory`, an
    :class:`AnnealResult`, or a run (then ``beat``, default the first).
    """
    from workbench.anneal import AnnealHistory, AnnealResult

    h = history_or_run.history if isinstance(history_or_run, AnnealResult) else history_or_run
    if isinstance(h, AnnealHistory):
        values, accepted, temps, current, best = h.values, h.accepted, h.temperatures, h.current, h.best
    else:
        d = flight_data(history_or_run)
        b = 0 if beat is None else int(beat)
        if not 0 <= b < len(d.history_values):
            raise ParameterError("beat", beat, f"a beat index in [0, {len(d.history_values) - 1}]")
        values, accepted, temps = d.history_values[b], d.history_accepted[b].astype(bool), d.history_temperature[b]
        keep = numpy.isfinite(temps)
        values, accepted, temps = values[keep], accepted[keep], temps[keep]
        current = numpy.empty_like(values)
        start = float(d.beat_value_start[b]) if b < len(d.beat_value_start) else numpy.inf  # E of the annealing's start beat
        cur = start
        for i, (v, a) in enumerate(zip(values, accepted)):
            cur = v if a else cur
            current[i] = cur
        best = numpy.minimum.accumulate(numpy.where(accepted, values, numpy.inf))
        best = numpy.minimum(best, start)
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained", height_ratios=(3, 1))
    else:
        fig = axes[0].figure
    k = numpy.arange(len(values))
    finite = numpy.isfinite(values)
    axes[0].semilogy(k[finite & ~accepted], values[finite & ~accepted], ".", ms=2, color="0.6", label="rejected candidate")
    axes[0].semilogy(k[accepted], values[accepted], ".", ms=3, color="tab:green", label="accepted")
    axes[0].semilogy(k, current, color="tab:blue", lw=1, label="current E")
    axes[0].semilogy(k, best, color="k", lw=1.5, label="best E")
    axes[0].set_ylabel("E")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].grid(alpha=0.3, which="both")
    rate = accepted.mean() if accepted.size else 0.0
    title = f"simulated annealing: {len(values)} iterations, {rate:.0%} accepted"
    if not isinstance(h, AnnealHistory):  # a run's beat: say whose and which
        title = f"{d.bird}, {d.scenario}: beat {b} (of beats 0-{len(d.beat_starts) - 1}), starting at t = {d.beat_starts[b]:.2f} s\n{title}"
    axes[0].set_title(title)
    axes[1].plot(k, temps, color="tab:red")
    axes[1].set_ylabel("temperature")
    axes[1].set_xlabel("iteration")
    axes[1].grid(alpha=0.3)
    return fig


def plot_flight_summary(run):
    """Path, speed and objective terms in one figure (the command line's summary plot).

    The speed panel's two legends (speeds; frequencies on the twin axis) become
    one row under the panel, so that no curve is covered.
    """
    fig = plt.figure(figsize=(11, 8.4), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    plot_flight_path(run, axes=(fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])))
    speed = fig.add_subplot(grid[1, :])
    plot_flight_speed(run, ax=speed)
    panels = [speed] + [ax for ax in fig.axes if ax is not speed and ax.get_shared_x_axes().joined(ax, speed)]  # with its twin
    handles, labels = [], []
    for ax in panels:
        h, l = ax.get_legend_handles_labels()
        handles, labels = handles + h, labels + l
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    speed.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=len(labels), fontsize=8, frameon=False)
    plot_objective_terms(run, ax=fig.add_subplot(grid[2, :]))
    return fig


# =====================================================================================
# One wingbeat as the synthesis judges and anneals it (lessons 08 and 09)
# =====================================================================================

#: Colours of the start beat and the annealed beat (lesson 09).
START_COLOR = "tab:orange"
BEST_COLOR = "tab:blue"
PATH_COLOR = "k"
UPSTROKE_SHADE = "#f7eadb"


def beat_problem(sim, scenario=None, settings=None):
    """The first beat of ``scenario`` (default: the bird's cruise) as the synthesis anneals it.

    :func:`workbench.synthesis.first_beat_problem`, the object the loop itself
    builds for every beat (:class:`workbench.synthesis.BeatProblem`): an
    annealing run on it is the synthesis's first beat.
    """
    from workbench.synthesis import first_beat_problem

    return first_beat_problem(sim, scenario or "", settings)


@dataclasses.dataclass(frozen=True)
class Integrands:
    """What E_w, E_u and E_f integrate over one beat (§5.1), from a rollout.

    ``times`` (n + 1,) s since the beat's start; ``omega`` (n + 1,) ``|ω|`` rad/s;
    ``step_times`` (n,) the steps' starts; ``upstroke`` (n,) ``υ``;
    ``torque_sq`` (n, 2) ``τ_j²`` of the two forearm twists (unmasked, N² m²);
    ``backward_sq`` (n,) ``max_j b_j²`` (m²/s²); ``start_angle`` ``Δψ`` (rad).
    """

    times: numpy.ndarray
    omega: numpy.ndarray
    step_times: numpy.ndarray
    upstroke: numpy.ndarray
    torque_sq: numpy.ndarray
    backward_sq: numpy.ndarray
    start_angle: float

    @property
    def masked_torque_sq(self) -> numpy.ndarray:
        """``τ_j² υ(t)``: what E_u sees."""
        return self.torque_sq * self.upstroke[:, None]

    @property
    def rotation_budget(self) -> float:
        """``γ_w ∫|ω| dt + (1 - γ_w) max|ω| Δt`` (rad), the quantity E_w compares with ``Δψ``."""
        from workbench.objective import GAMMA_W

        t, w = self.times, self.omega
        integral = float(numpy.sum(0.5 * (w[1:] + w[:-1]) * numpy.diff(t)))
        return GAMMA_W * integral + (1.0 - GAMMA_W) * float(w.max()) * float(t[-1] - t[0])


def objective_integrands(trajectory, beats, starts, start_angle=0.0) -> Integrands:
    """The per-step integrands of E_w, E_u, E_f over a rollout (see :class:`Integrands`); times from the first sample."""
    from workbench.objective import TWIST_DOFS, upstroke_mask
    from workbench.skeleton import TREE_DOFS

    t = numpy.asarray(trajectory.times, dtype=float)
    twist = [TREE_DOFS.index(d) for d in TWIST_DOFS]
    tau = numpy.asarray(trajectory.joint_torques, dtype=float)[:, twist]
    up = upstroke_mask(t[:-1], beats, starts)
    return Integrands(
        t - t[0],
        numpy.linalg.norm(trajectory.angular_velocity, axis=1),
        t[:-1] - t[0],
        up,
        tau**2,
        numpy.asarray(trajectory.feather_backward_sq, dtype=float),
        float(start_angle),
    )


def _runs(mask):
    """``[(i0, i1), ...]``: the index ranges where ``mask`` is True (i1 exclusive)."""
    m = numpy.concatenate([[False], numpy.asarray(mask, bool), [False]])
    edges = numpy.flatnonzero(numpy.diff(m.astype(int)))
    return list(zip(edges[0::2], edges[1::2]))


def _steady_log_ylim(ax, values, fill=0.4, margin=3.0, floor=1e-9):
    """A log y-range that stays while the positive ``values`` lie inside and span ``fill`` of its decades."""
    v = numpy.asarray(values, dtype=float).ravel()
    v = v[numpy.isfinite(v) & (v > floor)]
    if not v.size:
        return
    lo, hi = ax.get_ylim()
    if lo > 0 and lo <= v.min() and v.max() <= hi and numpy.log10(v.max() / v.min()) >= fill * numpy.log10(hi / lo) - 1.0:
        return
    ax.set_ylim(v.min() / margin, v.max() * margin)


def _fit_steady(ax, *arrays, pad=0.1):
    """A linear y-range that stays while the data stay inside and fill half of it (apps.steady_ylim)."""
    before = ax.get_ylim()
    values = numpy.concatenate([numpy.ravel(numpy.asarray(a, dtype=float)) for a in arrays])
    values = values[numpy.isfinite(values)]
    if not values.size:
        return
    lo, hi = values.min(), values.max()
    if not (before[0] <= lo and hi <= before[1] and hi - lo >= 0.5 * (before[1] - before[0])):
        margin = pad * (hi - lo) if hi > lo else max(abs(hi), 1e-9) * 0.1
        ax.set_ylim(lo - margin, hi + margin)
    else:
        steady_ylim(ax, before, values)


class TermsPanel:
    """The six weighted terms ``w_k E_k`` and their sum E as bars on a log axis (§5.1)."""

    def __init__(self, ax, title="weighted terms of E (§5.1)"):
        self.ax = ax
        x = numpy.arange(len(TERMS) + 1)
        colours = [_TERM_COLOURS[k] for k in TERMS] + ["k"]
        self.bars = ax.bar(x, numpy.ones(len(x)), color=colours, width=0.7, log=True)
        self.labels = [ax.text(i, 1.0, "", ha="center", va="bottom", fontsize=8) for i in x]
        ax.set_xticks(x, [f"$E_{{{k[2]}}}$" for k in TERMS] + ["E"])
        ax.set_ylabel("$w_k E_k$ (log)", fontsize=9)
        ax.set_ylim(1e-2, 1e4)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y", which="major")

    def update(self, weighted):
        """``weighted``: (6,) ``w_k E_k``; the seventh bar is their sum."""
        values = numpy.append(numpy.asarray(weighted, dtype=float), float(numpy.sum(weighted)))
        _steady_log_ylim(self.ax, values)
        bottom = self.ax.get_ylim()[0]
        for bar, text, v in zip(self.bars, self.labels, values):
            h = max(v, bottom)
            bar.set_y(bottom)
            bar.set_height(h - bottom)
            text.set_position((bar.get_x() + 0.5 * bar.get_width(), h))
            text.set_text(f"{v:.3g}")
        return values

    def artists(self):
        return [*self.bars, *self.labels]


class IntegrandsPanel:
    """What E_w, E_u and E_f integrate over one beat, on three axes, the upstroke (υ = 1) shaded (§5.1)."""

    def __init__(self, ax_w, ax_u, ax_f, duration_max=None):
        self.axes = (ax_w, ax_u, ax_f)
        self.spans = [[ax.axvspan(0, 0, color=UPSTROKE_SHADE, lw=0, label="upstroke (υ = 1)" if i == 0 else None) for i in range(3)] for ax in self.axes]
        (self.omega,) = ax_w.plot([], [], color=_TERM_COLOURS["E_w"], lw=1.6, label="|ω| trunk")
        (self.omega_max,) = ax_w.plot([], [], color=_TERM_COLOURS["E_w"], lw=0.9, ls=":", label="max |ω|")
        self.tau_raw = [ax_u.plot([], [], color="0.65", lw=0.8, label="τ² in the downstroke (ignored)" if i == 0 else None)[0] for i in range(2)]
        self.tau = [
            ax_u.plot([], [], color=c, lw=lw, ls=ls, label=f"τ² υ, forearm twist {side}")[0]
            for c, side, lw, ls in ((_TERM_COLOURS["E_u"], "left", 2.4, "-"), ("tab:pink", "right", 1.2, "--"))
        ]
        (self.b,) = ax_f.plot([], [], color=_TERM_COLOURS["E_f"], lw=1.5, label="max_j b_j²")
        (self.b_mean,) = ax_f.plot([], [], color=_TERM_COLOURS["E_f"], lw=0.9, ls="--", label="its mean = E_f")
        box = {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85}
        self.texts = [ax.text(0.99, 0.95, "", transform=ax.transAxes, ha="right", va="top", fontsize=8, bbox=box) for ax in self.axes]
        ax_w.set_ylabel("|ω| (rad/s)", fontsize=9)
        ax_u.set_ylabel("τ² (N² m²)", fontsize=9)
        ax_f.set_ylabel("b² (m²/s²)", fontsize=9)
        ax_f.set_xlabel("time since the beat's start (s); a beat starts at mid-upstroke")
        ax_w.set_title("per-step integrands of E_w, E_u, E_f over the beat", fontsize=10)
        for ax in self.axes:
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=8)
            # outside the axes: the shaded spans move and would be drawn over a legend inside
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
            ax.set_ylim(0, 1)
            if duration_max is not None:
                ax.set_xlim(0, duration_max)
        for ax in self.axes[:-1]:
            ax.tick_params(labelbottom=False)

    def update(self, integrands: Integrands, terms=None):
        d = integrands
        runs = _runs(d.upstroke)
        edges = numpy.append(d.step_times, d.times[-1])
        for spans, ax in zip(self.spans, self.axes):
            for k, span in enumerate(spans):
                if k < len(runs):
                    set_span(span, edges[runs[k][0]], edges[runs[k][1]])
                else:
                    span.set_visible(False)
        self.omega.set_data(d.times, d.omega)
        self.omega_max.set_data([d.times[0], d.times[-1]], [d.omega.max()] * 2)
        # steps: each step's value is held over the step
        ts = numpy.repeat(edges, 2)[1:-1]
        for raw, line, j in zip(self.tau_raw, self.tau, range(2)):
            raw.set_data(ts, numpy.repeat(numpy.where(d.upstroke, numpy.nan, d.torque_sq[:, j]), 2))
            line.set_data(ts, numpy.repeat(numpy.where(d.upstroke, d.torque_sq[:, j], numpy.nan), 2))
        self.b.set_data(ts, numpy.repeat(d.backward_sq, 2))
        mean_b = float(d.backward_sq @ numpy.diff(edges)) / float(edges[-1] - edges[0])
        self.b_mean.set_data([edges[0], edges[-1]], [mean_b] * 2)
        _fit_steady(self.axes[0], d.omega, [0.0])
        _fit_steady(self.axes[1], d.masked_torque_sq, [0.0])
        _fit_steady(self.axes[2], d.backward_sq, [0.0])
        excess = d.rotation_budget - d.start_angle
        self.texts[0].set_text(f"γ∫|ω|dt + (1−γ)max|ω|Δt = {d.rotation_budget:.3f} rad, Δψ = {d.start_angle:.3f} rad → R(·) = {max(excess, 0.0):.3f}")
        if terms is not None:
            self.texts[1].set_text(f"E_u = {terms.E_u:.3g} (N m/kg)²")
            self.texts[2].set_text(f"E_f = {terms.E_f:.3g} m²/s²")

    def artists(self):
        return [*(s for spans in self.spans for s in spans), self.omega, self.omega_max, *self.tau_raw, *self.tau, self.b, self.b_mean, *self.texts]


class BeatPathPanel:
    """Side view (x–z) of the trunk over a beat against the path: E_p is the squared gap at the end (§5.1)."""

    def __init__(self, ax, labels=("trunk q_p(t)",), colours=(BEST_COLOR,)):
        self.ax = ax
        (self.path,) = ax.plot([], [], "--", color=PATH_COLOR, lw=1.0, label="path p(s)")
        self.trunks = [ax.plot([], [], color=c, lw=1.8, label=lab)[0] for lab, c in zip(labels, colours)]
        self.ends = [ax.plot([], [], "o", color=c, ms=5)[0] for c in colours]
        self.gaps = [ax.plot([], [], color=c, lw=1.0, ls=":")[0] for c in colours]
        (self.target,) = ax.plot([], [], "x", color=PATH_COLOR, ms=7, mew=2, label="p(s₁), closest to the end")
        ax.set_xlabel("forward x (m)", fontsize=9)
        ax.set_ylabel("height z (m)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
        ax.legend(loc="lower left", fontsize=7, framealpha=0.8)

    def set_path(self, path, x_range):
        s = numpy.linspace(0.0, path.length, 400)
        p = numpy.asarray(path.point(s), dtype=float).reshape(-1, 3)
        keep = (p[:, 0] >= x_range[0] - 1.0) & (p[:, 0] <= x_range[1] + 1.0)
        self.path.set_data(p[keep, 0], p[keep, 2])

    def update(self, trajectories, evaluations):
        zs = []
        for traj, ev, line, end, gap in zip(trajectories, evaluations, self.trunks, self.ends, self.gaps):
            if traj is None:
                line.set_data([], [])
                end.set_data([], [])
                gap.set_data([], [])
                continue
            p = traj.position
            line.set_data(p[:, 0], p[:, 2])
            end.set_data([p[-1, 0]], [p[-1, 2]])
            gap.set_data([p[-1, 0], ev.path_point[0]], [p[-1, 2], ev.path_point[2]])
            self.target.set_data([ev.path_point[0]], [ev.path_point[2]])
            zs.append(p[:, 2])
            zs.append([ev.path_point[2]])
        if zs:
            z = numpy.concatenate([numpy.ravel(a) for a in zs])
            mid, half = 0.5 * (z.max() + z.min()), max(0.5 * numpy.ptp(z), 0.15)
            _fit_steady(self.ax, [mid - 1.3 * half, mid + 1.3 * half], pad=0.0)

    def artists(self):
        return [self.path, *self.trunks, *self.ends, *self.gaps, self.target]


def _weights_array(bird):
    w = bird.weights
    return numpy.array([w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f], dtype=float)


def plot_weighted_terms(evaluation, weights=None, ax=None):
    """Bars of the six weighted terms ``w_k E_k`` and E of one :class:`~workbench.objective.Evaluation` (§5.1).

    ``weights``: six numbers w_p ... w_f (default: those the evaluation was made with).
    """
    terms = evaluation.terms.as_array()
    w = numpy.array([evaluation.weighted[k] for k in TERMS]) / numpy.where(terms != 0, terms, 1.0) if weights is None else numpy.asarray(weights, dtype=float)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.5, 3.8), layout="constrained")
    TermsPanel(ax).update(terms * w)
    return ax.figure


def plot_objective_integrands(trajectory, beat, evaluation, t0=0.0, axes=None):
    """The per-step integrands of E_w, E_u and E_f over one beat, upstroke shaded (§5.1).

    ``|ω|`` with its peak; ``τ_j²`` of the two forearm twists, solid where the
    upstroke mask ``υ(t)`` keeps it, grey where it is ignored; ``max_j b_j²`` and
    its mean, which is E_f.
    """
    if axes is None:
        fig, axes = plt.subplots(3, 1, figsize=(8, 6.2), sharex=True, layout="constrained")
    panel = IntegrandsPanel(*axes)
    panel.update(objective_integrands(trajectory, [beat], [t0], evaluation.start_angle), evaluation.terms)
    for ax in axes:
        ax.set_xlim(0, trajectory.times[-1] - trajectory.times[0])
    return axes[0].figure


def _log_slider(description, value, spread=2.0):
    import ipywidgets as widgets

    centre = math.log10(value) if value > 0 else 0.0
    return widgets.FloatLogSlider(
        value=value,
        base=10,
        min=centre - spread,
        max=centre + spread,
        step=0.1,
        description=description,
        readout_format=".3g",
        continuous_update=True,
        style={"description_width": "initial"},
        layout={"width": "320px"},
    )


def explore_objective(bird="eagle", scenario=None, mode=None):
    """The six terms of E on one simulated beat, live (§5.1).

    The first beat of ``scenario`` (default the bird's cruise) is simulated as
    the synthesis does it (:func:`beat_problem`). Six log sliders set the
    weights ``w_p ... w_f`` around the bird's Table 2 values (a factor 100 each
    way): they only re-weight the cached terms, so they respond at once. Three
    beat sliders (``u_T``, the forearm twist ``u4`` on the upstroke, the wing
    spread ``u5`` on the upstroke) re-simulate the beat on the compiled path
    and recompute the terms. The figure: the weighted terms and E as bars, the
    trunk's path over the beat against the path (E_p's gap), and the per-step
    integrands of E_w, E_u and E_f.

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``w_p`` ... ``w_f``, ``uT``, ``u4_u``, ``u5_u``; ``.problem``
        (the :class:`workbench.synthesis.BeatProblem`), ``.evaluation`` (the last), ``.trajectory``.
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure, content_artists, slider
    from workbench.viz.flight import flight_simulator

    sim = flight_simulator(bird, mode)
    problem = beat_problem(sim, scenario)
    names = problem.names
    i_T = names.index("uT")
    fig = app_figure((13.5, 6.4))
    grid = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.35), left=0.06, right=0.82, bottom=0.09, top=0.93, wspace=0.18, hspace=0.42)
    terms_panel = TermsPanel(fig.add_subplot(grid[0:2, 0]))
    path_panel = BeatPathPanel(fig.add_subplot(grid[2, 0]))
    integrands = IntegrandsPanel(*(fig.add_subplot(grid[i, 1]) for i in range(3)), duration_max=float(problem.upper[i_T]))
    x_end = float(problem.x0[0] + problem.upper[i_T] * numpy.linalg.norm(problem.x0[StateLayout.LINEAR_VELOCITY]))
    path_panel.set_path(problem.path, (float(problem.x0[0]), x_end))
    path_panel.ax.set_xlim(float(problem.x0[0]) - 0.3, x_end + 0.3)
    path_panel.ax.set_title("the trunk over the beat: E_p = |q_p(t₁) − p(s₁)|²", fontsize=10)

    w0 = _weights_array(sim.bird)
    weight_names = tuple(f"w_{k[2]}" for k in TERMS)
    controls = {n: _log_slider(f"{n} (E_{n[2]})", w, 2.0) for n, w in zip(weight_names, w0)}
    beat_names = ("uT", "u4_u", "u5_u")
    labels = {"uT": "u_T duration (s)", "u4_u": "u4 forearm twist ↑", "u5_u": "u5 wing spread ↑"}
    for n in beat_names:
        i = names.index(n)
        step, fmt = (0.005, ".3f") if n == "uT" else (0.01, ".2f")
        controls[n] = slider(labels[n], float(problem.x_start[i]), float(problem.lower[i]), float(problem.upper[i]), step=step, fmt=fmt)
        controls[n].layout.width = "320px"
    reset = widgets.Button(description="Table 2 weights", tooltip="put the weights back to the bird's (Table 2)")
    cache = {}

    def update(app):
        vector = problem.vector(**{n: controls[n].value for n in beat_names})
        key = tuple(vector)
        if cache.get("key") != key:
            traj = problem.simulate(vector)  # SimulationDiverged: message shown, figure kept
            ev = problem.evaluate(vector, traj)
            cache.update(key=key, traj=traj, ev=ev, integrands=objective_integrands(traj, [problem.beat(vector)], [0.0], ev.start_angle))
            path_panel.update([traj], [ev])
            integrands.update(cache["integrands"], ev.terms)
        ev = cache["ev"]
        w = numpy.array([controls[n].value for n in weight_names])
        values = terms_panel.update(ev.terms.as_array() * w)
        app.problem, app.evaluation, app.trajectory, app.weights = problem, ev, cache["traj"], w
        app.readout.value = _terms_html(ev.terms.as_array(), w, values[-1])

    rows = [
        widgets.HBox([widgets.VBox([controls[n] for n in weight_names[:3]]), widgets.VBox([controls[n] for n in weight_names[3:]]), widgets.VBox([controls[n] for n in beat_names])]),
        reset,
    ]
    note = "A beat the simulator cannot follow shows its message; the figure keeps the last beat."
    # The spans are drawn over the cached axes: draw the frames again on top of them.
    spines = [spine for ax in integrands.axes for spine in ax.spines.values()]
    app = WidgetAppBox(fig, controls, update, rows, moving=content_artists(fig) + spines, error_note=note)
    for c in controls.values():
        c.observe(app.refresh, names="value")

    def on_reset(_):
        with app.hold():
            for n, w in zip(weight_names, w0):
                controls[n].value = float(w)

    reset.on_click(on_reset)
    app.refresh()
    return app


def _terms_html(terms, weights, total) -> str:
    rows = "".join(
        f"<tr><td>{k}</td><td>{t:.4g}</td><td>{w:.3g}</td><td>{t * w:.4g}</td><td>{(t * w / total if total > 0 else 0):.0%}</td></tr>"
        for k, t, w in zip(TERMS, terms, weights)
    )
    return (
        "<table style='font-size:90%'><tr><th>term</th><th>E_k</th><th>w_k</th><th>w_k E_k</th><th>share of E</th></tr>"
        f"{rows}<tr><td><b>E</b></td><td></td><td></td><td><b>{total:.4g}</b></td><td></td></tr></table>"
    )


# --- annealing one beat (lesson 09) ------------------------------------------------------------


def _nose_up(quaternions):
    """Elevation of the trunk's x axis above the horizontal (deg), quaternions (x, y, z, w)."""
    x, y, z, w = numpy.asarray(quaternions, dtype=float).reshape(-1, 4).T
    r20 = 2 * (x * z - y * w)
    return numpy.degrees(numpy.arcsin(numpy.clip(r20, -1.0, 1.0)))


def plot_duration_sweep(problem, durations=None, ax=None):
    """E of the start beat against its duration ``u_T`` over Table 1's whole range, the annealing bounds shaded.

    Why the synthesis bounds ``u_T`` to a range around the bird's reference
    period (``SynthesisSettings.duration_range``): every term of E is measured at the end of the beat's own window,
    and a shorter window leaves the bird less time to drift from the path.
    """
    from workbench.errors import SimulationDiverged
    from workbench.wingbeat import WingbeatParams

    i_T = problem.names.index("uT")
    if durations is None:
        lo, hi = WingbeatParams.bounds(problem.symmetric)
        durations = numpy.geomspace(max(lo[i_T], 0.02), min(hi[i_T], 4.0 * problem.upper[i_T]), 14)
    durations = numpy.asarray(durations, dtype=float)
    values, terms = [], []
    for T in durations:
        x = problem.vector(clip=False, uT=float(T))
        try:
            ev = problem.evaluate(x)
            values.append(ev.total)
            terms.append([ev.weighted[k] for k in TERMS])
        except SimulationDiverged:
            values.append(numpy.nan)
            terms.append([numpy.nan] * len(TERMS))
    values, terms = numpy.array(values), numpy.array(terms)
    if ax is None:
        fig, ax = plt.subplots(figsize=(9.0, 3.8), layout="constrained")
    period = 1.0 / problem.bird.reference.wingbeat_frequency
    ax.axvspan(problem.lower[i_T], problem.upper[i_T], color="#dbe8f5", lw=0, label=f"annealing bounds ({problem.lower[i_T] / period:.2g}–{problem.upper[i_T] / period:.2g} × reference period)")
    for j, k in enumerate(TERMS):
        ax.loglog(durations, numpy.maximum(terms[:, j], 1e-6), ".-", lw=0.8, ms=3, color=_TERM_COLOURS[k], label=f"w·{k}")
    ax.loglog(durations, values, "o-", color="k", lw=2, ms=4, label="E")
    ax.axvline(1.0 / problem.bird.reference.wingbeat_frequency, color="0.3", ls=":", lw=1, label="reference period")
    ax.set_xlabel("beat duration $u_T$ (s), Table 1's range")
    ax.set_ylabel("E and its weighted terms")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(f"{problem.bird.name}, {problem.scenario.name}: E of the start beat at other durations", fontsize=10)
    ax.figure.durations, ax.figure.values = durations, values  # for the lesson and the tests
    ax.figure.terms = {k: terms[:, j] for j, k in enumerate(TERMS)}  # the weighted terms, per duration
    return ax.figure


class AnnealPanel:
    """E of every candidate (rejected grey, accepted green), the current and best E, and the temperature (§5.2)."""

    def __init__(self, ax_e, ax_t):
        self.ax_e, self.ax_t = ax_e, ax_t
        (self.rejected,) = ax_e.plot([], [], ".", ms=3, color="0.6", label="candidate, rejected")
        (self.accepted,) = ax_e.plot([], [], "o", ms=4, color="tab:green", zorder=4, label="candidate, accepted")
        (self.current,) = ax_e.plot([], [], color=START_COLOR, lw=1.2, label="current E")
        (self.best,) = ax_e.plot([], [], color="k", lw=1.8, label="best E")
        (self.start,) = ax_e.plot([], [], color="0.3", lw=0.8, ls="--", label="E of the start beat")
        (self.planned,) = ax_t.plot([], [], color="tab:red", lw=1.0, ls="--", label="planned: T₀·0.9^⌊k/100⌋")
        (self.used,) = ax_t.plot([], [], color="tab:red", lw=2.0, label="used")
        ax_e.set_yscale("log")
        ax_t.set_yscale("log")
        for ax in (ax_e, ax_t):  # decade labels only: the minor ones crowd a narrow log range
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax_e.set_ylabel("E")
        ax_t.set_ylabel("temperature T")
        ax_t.set_xlabel("iteration k")
        ax_e.set_title("simulated annealing of one wingbeat (§5.2)", fontsize=10)
        ax_e.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        ax_t.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        ax_e.tick_params(labelbottom=False)
        for ax in (ax_e, ax_t):
            ax.grid(alpha=0.3, which="both")
            ax.set_ylim(1, 10)

    def set_plan(self, iterations, initial_temperature, value_start):
        from workbench.anneal import temperature

        k = numpy.arange(max(int(iterations), 1))
        T = temperature(k, initial_temperature) if initial_temperature > 0 else numpy.full(k.size, numpy.nan)
        self.planned.set_data(k, T)
        self.start.set_data([0, k[-1]], [value_start] * 2)
        for ax in (self.ax_e, self.ax_t):
            if tuple(ax.get_xlim()) != (0.0, float(k[-1])):
                ax.set_xlim(0.0, float(max(k[-1], 1)))
        _steady_log_ylim(self.ax_t, numpy.concatenate([T, self.used.get_ydata()]), fill=0.3, margin=2.0)

    def update(self, values, accepted, temperatures, current, best, value_start=None):
        values, accepted = numpy.asarray(values, dtype=float), numpy.asarray(accepted, dtype=bool)
        k = numpy.arange(values.size)
        finite = numpy.isfinite(values)
        self.rejected.set_data(k[finite & ~accepted], values[finite & ~accepted])
        self.accepted.set_data(k[accepted], values[accepted])
        self.current.set_data(k, current)
        self.best.set_data(k, best)
        self.used.set_data(k, temperatures)
        shown = numpy.concatenate([values[finite], numpy.asarray(best, float), [] if value_start is None else [value_start]])
        _steady_log_ylim(self.ax_e, shown, fill=0.3, margin=1.5)
        _steady_log_ylim(self.ax_t, numpy.concatenate([numpy.asarray(temperatures, float), self.planned.get_ydata()]), fill=0.3, margin=2.0)


class ComparePanel:
    """The start beat against the annealed beat: the trunk in side view, its attitude over the beat, the weighted terms."""

    def __init__(self, ax_side, ax_att, ax_terms):
        self.path = BeatPathPanel(ax_side, labels=("start beat", "annealed beat"), colours=(START_COLOR, BEST_COLOR))
        self.ax_att, self.ax_terms = ax_att, ax_terms
        self.pitch = [ax_att.plot([], [], color=c, lw=1.8, label=f"nose up, {n}")[0] for c, n in ((START_COLOR, "start"), (BEST_COLOR, "annealed"))]
        self.roll = [ax_att.plot([], [], color=c, lw=1.0, ls=":", label=f"ψ(q_r(t), q*_r(s₁)), {n}")[0] for c, n in ((START_COLOR, "start"), (BEST_COLOR, "annealed"))]
        self.desired = [ax_att.plot([], [], "*", color=c, ms=9, mec="k", mew=0.5, label="q*_r(s₁) nose up" if i else None)[0] for i, c in enumerate((START_COLOR, BEST_COLOR))]
        ax_att.set_ylabel("trunk attitude (deg)", fontsize=9)
        ax_att.set_xlabel("time since the beat's start (s)", fontsize=9)
        ax_att.grid(alpha=0.3)
        ax_att.tick_params(labelsize=8)
        ax_att.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        ax_att.set_ylim(-10, 10)
        x = numpy.arange(len(TERMS) + 1)
        self.bars = [ax_terms.bar(x + dx, numpy.ones(x.size), width=0.38, color=c, log=True, label=n) for dx, c, n in ((-0.2, START_COLOR, "start"), (0.2, BEST_COLOR, "annealed"))]
        ax_terms.set_xticks(x, [f"$E_{{{k[2]}}}$" for k in TERMS] + ["E"])
        ax_terms.set_ylabel("$w_k E_k$", fontsize=9)
        ax_terms.set_ylim(1e-2, 1e4)
        ax_terms.grid(alpha=0.3, axis="y")
        ax_terms.tick_params(labelsize=8)
        ax_terms.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        ax_side.set_title("start beat against the annealed beat", fontsize=10)

    def update(self, trajectories, evaluations):
        self.path.update(trajectories, evaluations)
        angles, bars = [], []
        for i, (traj, ev) in enumerate(zip(trajectories, evaluations)):
            if traj is None:
                for line in (self.pitch[i], self.roll[i], self.desired[i]):
                    line.set_data([], [])
                bars.append(numpy.full(len(TERMS) + 1, numpy.nan))
                continue
            t = traj.times - traj.times[0]
            from workbench.objective import rotation_angle

            # the angle left to the desired orientation: E_r is its square at the end
            pitch, roll = _nose_up(traj.quaternion), numpy.degrees(rotation_angle(traj.quaternion, ev.desired_orientation[None, :]))
            desired = float(_nose_up(ev.desired_orientation)[0])
            self.pitch[i].set_data(t, pitch)
            self.roll[i].set_data(t, roll)
            self.desired[i].set_data([t[-1]], [desired])
            angles += [pitch, roll, [desired]]
            w = numpy.array([ev.weighted[k] for k in TERMS])
            bars.append(numpy.append(w, ev.total))
        if angles:
            _fit_steady(self.ax_att, *angles)
            t_max = max(traj.times[-1] - traj.times[0] for traj in trajectories if traj is not None)
            if self.ax_att.get_xlim()[1] < t_max or self.ax_att.get_xlim()[1] > 1.6 * t_max:
                self.ax_att.set_xlim(0, 1.15 * t_max)
        values = numpy.concatenate(bars)
        _steady_log_ylim(self.ax_terms, values)
        bottom = self.ax_terms.get_ylim()[0]
        for container, heights in zip(self.bars, bars):
            for bar, v in zip(container, heights):
                v = bottom if not numpy.isfinite(v) else max(v, bottom)
                bar.set_y(bottom)
                bar.set_height(v - bottom)


def explore_annealing(bird="eagle", scenario=None, iterations=None, mode=None, workers=2):
    """Anneal one wingbeat live (§5.2): the first beat of ``scenario`` exactly as the synthesis anneals it.

    Controls: the initial temperature as a fraction of the start beat's E
    (``temperature_scale``, a log slider: it redraws the planned cooling
    schedule at once), the offset ``step`` (a fraction of each parameter's
    range), the number of ``iterations``, the ``seed``; the button *anneal*
    runs :func:`workbench.anneal.anneal` on the compiled simulator with
    ``workers`` threads (the exact speculative variant) and draws the run as
    it goes: E of every candidate, accepted moves, current and best E, the
    temperature used; then the start beat against the annealed one (trunk
    path, attitude, weighted terms).

    ``iterations`` defaults to 30 under ``WORKBENCH_FAST=1``, else 1000 (§5.2).

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``temperature_scale``, ``step``, ``iterations``, ``seed``,
        ``anneal`` (the button); ``.anneal()`` runs it from code; after a run
        ``.result`` (:class:`~workbench.anneal.AnnealResult`), ``.problem``,
        ``.trajectories`` (start, annealed), ``.evaluations``.
    """
    import time

    import ipywidgets as widgets

    from workbench.anneal import STEP, TEMPERATURE_SCALE, anneal
    from workbench.viz.apps import WidgetAppBox, app_figure, content_artists, slider
    from workbench.viz.flight import flight_simulator

    sim = flight_simulator(bird, mode)
    problem = beat_problem(sim, scenario)
    start_value, start_terms = problem.objective(problem.x_start)
    start_traj = problem.simulate(problem.x_start)
    start_ev = problem.evaluate(problem.x_start, start_traj)
    if iterations is None:
        iterations = 30 if fast_mode() else 1000

    fig = app_figure((14.0, 7.0))
    grid = fig.add_gridspec(3, 2, width_ratios=(1.2, 1.0), height_ratios=(1.2, 1.0, 1.0), left=0.055, right=0.86, bottom=0.08, top=0.94, wspace=0.42, hspace=0.42)
    ax_e = fig.add_subplot(grid[0:2, 0])
    panel = AnnealPanel(ax_e, fig.add_subplot(grid[2, 0], sharex=ax_e))
    compare = ComparePanel(*(fig.add_subplot(grid[i, 1]) for i in range(3)))
    i_T = problem.names.index("uT")
    x_end = float(problem.x0[0] + problem.upper[i_T] * numpy.linalg.norm(problem.x0[StateLayout.LINEAR_VELOCITY]))
    compare.path.set_path(problem.path, (float(problem.x0[0]), x_end))
    compare.path.ax.set_xlim(float(problem.x0[0]) - 0.3, x_end + 0.3)

    controls = {
        "temperature_scale": widgets.FloatLogSlider(
            value=TEMPERATURE_SCALE, base=10, min=-5, max=-0.5, step=0.1, description="T₀ / E(start)", readout_format=".1e", continuous_update=True, style={"description_width": "initial"}
        ),
        "step": slider("step (× range)", STEP, 0.01, 0.5, step=0.01),
        "iterations": widgets.IntSlider(value=int(iterations), min=10, max=2000, step=10, description="iterations", continuous_update=False, style={"description_width": "initial"}),
        "seed": widgets.BoundedIntText(value=0, min=0, max=2**31 - 1, description="seed", layout={"width": "160px"}),
        "anneal": widgets.Button(description="anneal", button_style="primary", icon="play", tooltip="run the annealing with these settings"),
    }
    state = {"result": None, "live": None}

    def update(app):
        T0 = controls["temperature_scale"].value * abs(start_value)
        panel.set_plan(controls["iterations"].value, T0, start_value)
        live = state["live"]
        if live is not None:
            panel.update(*live, value_start=start_value)
        best = app.trajectories[1] if app.trajectories else None
        compare.update([start_traj, best], [start_ev, app.evaluations[1] if app.evaluations else None])
        if state["result"] is None and live is None:
            app.readout.value = (
                f"<b>{sim.bird.name}, {problem.scenario.name}</b>, first beat: E of the start beat = {start_value:.4g}; "
                f"T₀ = {controls['temperature_scale'].value:.1e} × E = {T0:.3g}: an uphill move of ΔE = T₀ passes with probability 1/e ≈ 37 %. "
                f"Press <i>anneal</i> ({controls['iterations'].value} iterations, {workers} workers)."
            )

    rows = [
        widgets.HBox([controls["temperature_scale"], controls["step"]]),
        widgets.HBox([controls["iterations"], controls["seed"], controls["anneal"]]),
    ]
    app = WidgetAppBox(fig, controls, update, rows, moving=content_artists(fig))
    app.problem, app.result, app.trajectories, app.evaluations = problem, None, None, None
    app.start_value = start_value
    for name in ("temperature_scale", "iterations"):
        controls[name].observe(app.refresh, names="value")

    def run(_=None):
        n = int(controls["iterations"].value)
        every = max(1, n // 20)
        hist = {"values": [], "accepted": [], "temps": [], "current": [], "best": []}
        current = [start_value]
        started = time.perf_counter()

        def callback(k, candidate, value, accepted, temperature, best_value):
            if accepted:
                current[0] = value
            hist["values"].append(value)
            hist["accepted"].append(accepted)
            hist["temps"].append(temperature)
            hist["current"].append(current[0])
            hist["best"].append(best_value)
            if (k + 1) % every == 0 and k + 1 < n:
                state["live"] = (hist["values"], hist["accepted"], hist["temps"], hist["current"], hist["best"])
                app.readout.value = f"annealing… iteration {k + 1} / {n}, best E {best_value:.4g} ({time.perf_counter() - started:.1f} s)"
                app.refresh()

        controls["anneal"].disabled = True
        state["result"] = None
        try:
            result = anneal(
                problem.objective,
                problem.x_start,
                problem.lower,
                problem.upper,
                iterations=n,
                seed=int(controls["seed"].value),
                temperature_scale=float(controls["temperature_scale"].value),
                step=float(controls["step"].value),
                workers=int(workers),
                callback=callback,
                start=(start_value, start_terms),
            )
        finally:
            controls["anneal"].disabled = False
        seconds = time.perf_counter() - started
        best_traj = problem.simulate(result.x)
        best_ev = problem.evaluate(result.x, best_traj)
        h = result.history
        state["result"], state["live"] = result, (h.values, h.accepted, h.temperatures, h.current, h.best)
        app.result, app.trajectories, app.evaluations = result, (start_traj, best_traj), (start_ev, best_ev)
        app.anneal_seconds = seconds
        app.refresh()
        app.readout.value = _anneal_html(problem, result, seconds, workers)
        return result

    controls["anneal"].on_click(run)
    app.anneal = run
    app.refresh()
    return app


def _anneal_html(problem, result, seconds, workers) -> str:
    names = problem.names
    moved = [(n, a, b) for n, a, b in zip(names, result.x_start, result.x) if abs(a - b) > 1e-12]
    changes = ", ".join(f"{n} {a:.3f}→{b:.3f}" for n, a, b in moved) or "none"
    h = result.history
    return (
        f"<b>E {result.value_start:.4g} → {result.value:.4g}</b> ({result.value / result.value_start:.1%} of the start) in "
        f"{len(h.values)} iterations, {h.acceptance_rate:.0%} accepted, {result.evaluations} simulations "
        f"({workers} workers) in {seconds:.1f} s; T₀ = {result.initial_temperature:.3g}.<br>"
        f"<small>Parameters changed: {changes}.</small>"
    )


# --- shipped flights (lesson 10) -----------------------------------------------------------------


def flight_directories(directory) -> list:
    """The result directories (with ``flight.npz`` and ``summary.json``) under ``directory``, sorted by name."""
    from pathlib import Path

    root = Path(directory)
    if not root.is_dir():
        return []
    return sorted(d for d in root.iterdir() if (d / "flight.npz").is_file() and (d / "summary.json").is_file())


def load_flights(directory) -> dict:
    """``{scenario directory name: Flight}`` of every result under ``directory`` (:func:`workbench.results.load`; a Flight is the ``(arrays, summary)`` pair)."""
    from workbench.results import load

    return {d.name: load(d) for d in flight_directories(directory)}


def flights_table(flights):
    """One row per flight (a :class:`pandas.DataFrame`): how it ended, deviation, speed error, frequency, wall time.

    ``flights``: the mapping of :func:`load_flights` (or a directory). The
    cruise wingbeat frequency is set against Pennycuick 1996's prediction, the
    run's wall time against the paper's optimization time (Table 2; a 2.8 GHz
    Pentium 4, for the bird's whole flight of Table 2, not this scenario's).
    """
    import pandas as pd

    if not isinstance(flights, dict):
        flights = load_flights(flights)
    rows = []
    for name, (_, s) in flights.items():
        ref = s["reference"]
        f, fp = s.get("cruise_wingbeat_frequency_hz"), ref.get("pennycuick_1996_hz")
        rows.append(
            {
                "flight": name,
                "bird": s["bird"],
                "status": s["status"],
                "beats": s["beats"],
                "iterations / beat": s["settings"]["iterations"],
                "flown (s)": s["flight_time_s"],
                "final deviation (m)": s["final_deviation_m"],
                "max deviation (m)": s["max_deviation_m"],
                "final speed error (m/s)": s["final_speed_error_m_per_s"],
                "rms speed error (m/s)": s["rms_speed_error_m_per_s"],
                "cruise frequency (Hz)": f,
                "Pennycuick 1996 (Hz)": fp,
                "frequency / Pennycuick": (f / fp) if f and fp else float("nan"),
                "wall time (min)": s["wall_time_s"] / 60.0,
                "paper's optimization (min)": ref.get("paper_optimization_time_min"),
            }
        )
    return pd.DataFrame(rows).set_index("flight") if rows else pd.DataFrame()


# §7's behaviours measured on a flight: workbench.results owns the analysis; these take the arrays of a results file.


def _flight(arrays):
    from workbench.results import Flight, as_flight

    return Flight(arrays, {}) if isinstance(arrays, dict) else as_flight(arrays)


def feather_bends(arrays, row="primary"):
    """:meth:`workbench.results.Flight.feather_bends` of a results file's arrays: ``(times, names, bends (deg))``."""
    return _flight(arrays).feather_bends(row)


def stroke_angles(arrays, dofs=("shoulder_sweep_left", "elbow_bend_left", "wrist_bend_left")) -> dict:
    """:meth:`workbench.results.Flight.stroke_angles`: mean angle (deg) of each DOF over the down- and upstrokes."""
    return _flight(arrays).stroke_angles(dofs)


def beat_asymmetry(arrays) -> numpy.ndarray:
    """:meth:`workbench.results.Flight.beat_asymmetry`: per beat, the largest left-right parameter difference."""
    return _flight(arrays).beat_asymmetry()


def bank_angle(arrays) -> numpy.ndarray:
    """:meth:`workbench.results.Flight.bank_angle`: the trunk's bank (deg) at every saved sample."""
    return _flight(arrays).bank_angle()


def drag_along_motion(arrays) -> tuple:
    """:meth:`workbench.results.Flight.drag_along_motion`: ``(step times, braking force (N))``."""
    return _flight(arrays).drag_along_motion()


class FlightsPanel:
    """Lesson 10's figure: path (top and side view), speed, E per beat, annealing of one beat."""

    def __init__(self, fig):
        grid = fig.add_gridspec(3, 2, left=0.06, right=0.86, bottom=0.07, top=0.93, hspace=0.5, wspace=0.42)
        self.fig = fig
        self.ax_top, self.ax_side = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
        self.ax_speed = fig.add_subplot(grid[1, :])
        self.ax_terms, self.ax_anneal = fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[2, 1])
        self.base = [self.ax_top, self.ax_side, self.ax_speed, self.ax_terms, self.ax_anneal]
        self.data = None

    def set_flight(self, run):
        for ax in list(self.fig.axes):
            if ax not in self.base:  # the speed plot's frequency axis
                self.fig.delaxes(ax)
        for ax in self.base:
            ax.cla()
        d = self.data = flight_data(run)
        plot_flight_path(d, axes=(self.ax_top, self.ax_side))
        self.fig.suptitle(None)
        self.ax_top.set_title(f"{d.bird}, {d.scenario}: top view", fontsize=10)
        self.ax_side.set_title(f"side view; {len(d.beat_starts)} beats, {d.status}", fontsize=10)
        plot_flight_speed(d, ax=self.ax_speed)
        plot_objective_terms(d, ax=self.ax_terms)
        self.ax_terms.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False, ncol=1)
        self.ax_terms.set_title("weighted terms of each chosen beat", fontsize=10)
        ax = self.ax_anneal
        (self.rejected,) = ax.plot([], [], ".", ms=3, color="0.6", label="rejected")
        (self.accepted,) = ax.plot([], [], "o", ms=3, color="tab:green", zorder=4, label="accepted")
        (self.best,) = ax.plot([], [], color="k", lw=1.5, label="best E")
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("iteration")
        ax.set_ylabel("E")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
        v = d.history_values[numpy.isfinite(d.history_values)] if d.history_values.size else numpy.zeros(0)
        v = v[v > 0]
        if v.size:  # one range for every beat of the flight: moving the beat slider redraws only the data
            ax.set_ylim(v.min() / 1.5, v.max() * 1.5)
            ax.set_xlim(0, d.history_values.shape[1])
        ax.set_title("annealing of the chosen beat", fontsize=10)
        self.marks = [a.axvline(0, color="tab:red", lw=1.2, alpha=0.7) for a in (self.ax_speed, self.ax_terms)]
        self.points = [a.plot([], [], "o", ms=9, mfc="none", mec="tab:red", mew=2)[0] for a in (self.ax_top, self.ax_side)]
        for a in (self.ax_top, self.ax_side):  # equal aspect sets the ranges at draw time: settle them now (blitting)
            a.apply_aspect()
        self.label = self.ax_anneal.text(0.98, 0.95, "", transform=ax.transAxes, ha="right", va="top", fontsize=8, bbox={"fc": "white", "ec": "none", "alpha": 0.85})
        return d

    def set_beat(self, b):
        d = self.data
        n = len(d.beat_starts)
        if not n:
            return
        b = int(numpy.clip(b, 0, n - 1))
        t = d.beat_starts[b]
        k = min(int(numpy.searchsorted(d.times, t)), len(d.times) - 1)
        self.marks[0].set_xdata([t, t])
        self.marks[1].set_xdata([b, b])
        self.points[0].set_data([d.position[k, 0]], [d.position[k, 1]])
        self.points[1].set_data([d.position[k, 0]], [d.position[k, 2]])
        if d.history_values.size:
            values, accepted = d.history_values[b], d.history_accepted[b].astype(bool)
            keep = numpy.isfinite(values) | ~numpy.isnan(d.history_temperature[b])
            values, accepted = values[keep], accepted[keep]
            it = numpy.arange(values.size)
            self.rejected.set_data(it[~accepted], values[~accepted])
            self.accepted.set_data(it[accepted], values[accepted])
            self.best.set_data(it, numpy.minimum.accumulate(numpy.where(accepted, values, numpy.inf)))
            rate = accepted.mean() if accepted.size else 0.0
        else:
            rate = float("nan")
        self.label.set_text(f"beat {b}: t = {t:.2f} s, u_T = {d.beat_durations[b]:.3f} s, E = {d.beat_values[b]:.3g}, {rate:.0%} accepted")

    def moving(self):
        return [*self.marks, *self.points, self.rejected, self.accepted, self.best, self.label]


def explore_flights(directory):
    """The shipped flights of ``directory`` (one sub-directory per scenario), live (§6, §7).

    A dropdown picks the flight (whatever results exist), a slider picks one of
    its beats: the figure shows the path against the flight (top and side view),
    the speed against the path's and the wingbeat frequency, the weighted terms of
    E of every chosen beat, and the annealing of the chosen beat; the chosen beat
    is marked everywhere. The slider redraws only the markers and the annealing
    over the cached rest.

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``beat`` (first), ``flight``; ``.flights`` the loaded results.
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure

    flights = load_flights(directory)
    if not flights:
        raise ParameterError("directory", str(directory), "a directory with result sub-directories (flight.npz + summary.json; scripts/make_flight_results.py)")
    fig = app_figure((14.0, 8.6))
    panel = FlightsPanel(fig)
    names = list(flights)
    controls = {
        "beat": widgets.IntSlider(value=0, min=0, max=max(0, flights[names[0]][1]["beats"] - 1), description="beat", continuous_update=True, style={"description_width": "initial"}, layout={"width": "420px"}),
        "flight": widgets.Dropdown(options=names, value=names[0], description="flight"),
    }
    state = {"flight": None}

    def update(app):
        name = controls["flight"].value
        if state["flight"] != name:
            panel.set_flight(flights[name])
            state["flight"] = name
            app.set_moving(panel.moving())
            app.invalidate()  # the new flight's curves are in the kept picture
        panel.set_beat(controls["beat"].value)
        s = flights[name][1]
        app.readout.value = _flight_html(s)

    app = WidgetAppBox(fig, controls, update, [widgets.HBox([controls["beat"], controls["flight"]])])
    app.flights, app.panel = flights, panel
    controls["beat"].observe(app.refresh, names="value")

    def on_flight(change):
        with app.hold():
            controls["beat"].max = max(0, flights[change.new][1]["beats"] - 1)
            controls["beat"].value = 0

    controls["flight"].observe(on_flight, names="value")
    app.refresh()
    return app


def _flight_html(s) -> str:
    ref = s["reference"]
    fmt = lambda v, spec: "–" if v is None else format(v, spec)  # noqa: E731
    return (
        f"<b>{s['bird']}, {s['scenario']}</b>: {s['status']} after {s['beats']} beats, {s['flight_time_s']:.2f} s flown "
        f"({s['settings']['iterations']} iterations per beat, {s['wall_time_s'] / 60:.1f} min wall time; "
        + (
            "the paper has no such bird). "
            if ref.get("paper_optimization_time_min") is None
            else f"the paper: {ref['paper_optimization_time_min']:.0f} min for its {fmt(ref.get('paper_flight_time_s'), 'g')} s flight). "
        )
        + f"Final deviation {fmt(s['final_deviation_m'], '.2f')} m (largest {fmt(s['max_deviation_m'], '.2f')} m), "
        f"final speed error {fmt(s['final_speed_error_m_per_s'], '+.2f')} m/s; cruise wingbeat "
        f"{fmt(s['cruise_wingbeat_frequency_hz'], '.2f')} Hz against Pennycuick 1996's {ref['pennycuick_1996_hz']:.2f} Hz."
        + (f"<br><small>{s['message']}</small>" if s.get("message") else "")
    )
