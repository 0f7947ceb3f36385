"""Figures of a synthesized flight (§5–§7): path against flight, speed, the objective per beat, annealing.

Every function takes a :class:`workbench.synthesis.FlightResult` (a run in
memory) or the ``(arrays, summary)`` pair of
:func:`workbench.synthesis.load_result` (a run's files, e.g. the shipped
results of lesson 10), and returns a matplotlib Figure.
"""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

from workbench.errors import ParameterError
from workbench.objective import TERMS

__all__ = ["flight_data", "plot_flight_path", "plot_flight_speed", "plot_objective_terms", "plot_annealing", "plot_flight_summary"]

_TERM_COLOURS = dict(zip(TERMS, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")))


@dataclasses.dataclass(frozen=True)
class FlightData:
    """What the figures need from a run, from memory or from its files."""

    bird: str
    scenario: str
    status: str
    times: np.ndarray  #: (n,) s
    position: np.ndarray  #: (n, 3) m
    velocity: np.ndarray  #: (n, 3) m/s, world
    path_samples: np.ndarray  #: (m, 3)
    path_points: np.ndarray
    path_speeds: np.ndarray
    beat_starts: np.ndarray  #: (b,) s
    beat_terms: np.ndarray  #: (b, 6)
    beat_values: np.ndarray
    beat_durations: np.ndarray
    weights: np.ndarray  #: (6,) w_p ... w_f
    history_values: np.ndarray  #: (b, iterations)
    history_accepted: np.ndarray
    history_temperature: np.ndarray
    deviation: np.ndarray  #: (b,) m
    pennycuick_hz: float


def _rotate(quat, vec):
    x, y, z, w = quat.T
    u = np.stack([x, y, z], -1)
    t = 2.0 * np.cross(u, vec)
    return vec + w[:, None] * t + np.cross(u, t)


def flight_data(run) -> FlightData:
    """Normalize a FlightResult or a loaded ``(arrays, summary)`` pair (:func:`load_result`)."""
    from workbench.birds import load_bird
    from workbench.synthesis import FlightResult
    from workbench.wingbeat import WingbeatParams

    i_T = WingbeatParams.names().index("uT")
    if isinstance(run, FlightData):
        return run
    if isinstance(run, FlightResult):
        traj, beats = run.trajectory, run.beats
        w = load_bird(run.bird).weights
        return FlightData(
            run.bird,
            run.scenario,
            run.status,
            traj.times,
            traj.position,
            traj.velocity,
            run.path.sample(400),
            np.asarray(run.path.points),
            np.asarray(run.path.speeds),
            np.array([b.start for b in beats]),
            np.array([b.terms for b in beats]).reshape(-1, len(TERMS)),
            np.array([b.value for b in beats]),
            np.array([b.duration for b in beats]),
            np.array([w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f]),
            _rows([b.history_values for b in beats]),
            _rows([b.history_accepted for b in beats]),
            _rows([b.history_temperature for b in beats]),
            run.deviations(),
            float(run.reference["pennycuick_1996_hz"]),
        )
    if isinstance(run, tuple) and len(run) == 2 and isinstance(run[0], dict):
        a, summary = run
        names = [str(n) for n in a["names"]]
        states = a["states"]
        quat = states[:, 3:7]
        v_body = states[:, names.index("trunk_vx") : names.index("trunk_vx") + 3]
        w = load_bird(summary["bird"]).weights
        return FlightData(
            summary["bird"],
            summary["scenario"],
            summary["status"],
            a["times"],
            states[:, 0:3],
            _rotate(quat, v_body),
            a["path_samples"],
            a["path_points"],
            a["path_speeds"],
            a["beat_starts"],
            a["beat_terms"],
            a["beat_values"],
            a["beat_params"][:, i_T] if a["beat_params"].size else np.zeros(0),
            np.array([w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f]),
            a["history_values"],
            a["history_accepted"],
            a["history_temperature"],
            a["beat_deviation"],
            float(summary["reference"]["pennycuick_1996_hz"]),
        )
    raise ParameterError("run", type(run).__name__, "a FlightResult or the (arrays, summary) pair of workbench.synthesis.load_result")


def _rows(rows):
    if not rows:
        return np.zeros((0, 0))
    n = max(len(r) for r in rows)
    out = np.full((len(rows), n), np.nan)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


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
        starts = np.searchsorted(d.times, d.beat_starts)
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
    ax.plot(d.times, np.linalg.norm(d.velocity, axis=1), color="tab:blue", lw=1.2, label="|q̇_p| flown")
    ax.plot(t, desired, "k--", lw=1.2, label="v(s) desired at the closest point")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed (m/s)")
    ax.grid(alpha=0.3)
    if d.beat_durations.size:
        twin = ax.twinx()
        twin.step(d.beat_starts, 1.0 / d.beat_durations, where="post", color="tab:red", lw=1.0, label="wingbeat frequency")
        twin.axhline(d.pennycuick_hz, color="tab:red", ls=":", lw=1.0, label=f"Pennycuick 1996: {d.pennycuick_hz:.2f} Hz")
        twin.set_ylabel("frequency (Hz)", color="tab:red")
        twin.set_ylim(0, 2.0 * max(d.pennycuick_hz, float(np.max(1.0 / d.beat_durations))))
        twin.legend(loc="lower right", fontsize=8)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(f"{d.bird}, {d.scenario}: speed")
    return fig


def plot_objective_terms(run, ax=None, weighted=True):
    """The six terms of E per beat, weighted by the bird's weights (§5.1), log scale, stacked in time."""
    d = flight_data(run)
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    else:
        fig = ax.figure
    values = d.beat_terms * (d.weights if weighted else 1.0)
    x = np.arange(len(values))
    for i, k in enumerate(TERMS):
        ax.semilogy(x, np.maximum(values[:, i], 1e-8), "o-", ms=3, lw=1, color=_TERM_COLOURS[k], label=(f"w·{k}" if weighted else k))
    ax.semilogy(x, np.maximum(d.beat_values, 1e-8), "k-", lw=2, label="E")
    ax.set_xlabel("wingbeat")
    ax.set_ylabel("weighted term" if weighted else "term")
    ax.grid(alpha=0.3, which="both")
    ax.legend(ncol=4, fontsize=8, loc="upper right")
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
        keep = np.isfinite(temps)
        values, accepted, temps = values[keep], accepted[keep], temps[keep]
        current = np.empty_like(values)
        cur = np.inf
        for i, (v, a) in enumerate(zip(values, accepted)):
            cur = v if a else cur
            current[i] = cur
        best = np.minimum.accumulate(np.where(accepted, values, np.inf))
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained", height_ratios=(3, 1))
    else:
        fig = axes[0].figure
    k = np.arange(len(values))
    finite = np.isfinite(values)
    axes[0].semilogy(k[finite & ~accepted], values[finite & ~accepted], ".", ms=2, color="0.6", label="rejected candidate")
    axes[0].semilogy(k[accepted], values[accepted], ".", ms=3, color="tab:green", label="accepted")
    axes[0].semilogy(k, current, color="tab:blue", lw=1, label="current E")
    axes[0].semilogy(k, best, color="k", lw=1.5, label="best E")
    axes[0].set_ylabel("E")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].grid(alpha=0.3, which="both")
    rate = accepted.mean() if accepted.size else 0.0
    axes[0].set_title(f"simulated annealing: {len(values)} iterations, {rate:.0%} accepted")
    axes[1].plot(k, temps, color="tab:red")
    axes[1].set_ylabel("temperature")
    axes[1].set_xlabel("iteration")
    axes[1].grid(alpha=0.3)
    return fig


def plot_flight_summary(run):
    """Path, speed and objective terms in one figure (the command line's summary plot)."""
    fig = plt.figure(figsize=(11, 8), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    plot_flight_path(run, axes=(fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])))
    plot_flight_speed(run, ax=fig.add_subplot(grid[1, :]))
    plot_objective_terms(run, ax=fig.add_subplot(grid[2, :]))
    return fig
