"""Figures and apps of optimizers on the same wingbeats: annealing against gradients (lesson 11, ``workbench compare``).

:func:`plot_comparison` draws a :class:`workbench.comparison.Comparison`: for
every beat, the best E found against the wall time the optimizer had spent on
that beat (one line per optimizer, log scale); below, the flights' joint
angles side by side.

Lesson 11 asks why the authors annealed (§5.2) and what a gradient-based
solver does with the same beat. Its pieces, all on one real beat (the first
beat of a scenario, :func:`workbench.synthesis.first_beat_problem`):

* **E along its parameters**: :func:`beat_slices` (1-D slices along two
  parameters and the 2-D slice between them, the exact E of §5.1 and the
  smooth E of :class:`workbench.objective.Smoothing` at several
  sharpnesses), drawn live by :func:`explore_slices`.
* **Where the exact terms mislead a gradient**: :func:`explore_smoothing`
  (the ramp, the maximum and the upstroke indicator on the beat's own
  samples, exact and smooth, with their derivatives by CasADi's AD) and
  :func:`beat_gradients` / :func:`plot_beat_gradients` (dE/du of the whole
  beat: AD of the exact and of the smooth E, and finite differences of the
  numpy judge).
* **Annealing against IPOPT**: :func:`run_optimizers` runs optimizers of
  :mod:`workbench.optimize` from the same start (:class:`OptimizerRuns`,
  kept as JSON by :func:`save_runs` / :func:`load_runs`);
  :func:`plot_optimizer_traces` draws every evaluation against wall time,
  :func:`runs_table` tabulates them, :func:`explore_optimizers` runs them
  behind a button.
* **Single against multiple shooting on a small problem**: :func:`swing_up`
  (a pendulum swung up by IPOPT, every iterate kept) and
  :func:`explore_shooting` (the iterates, the continuity defects closing).
* **The trim beat**: :func:`load_trim` (a periodic cruise beat from
  :mod:`workbench.optimize.periodic` beside an annealed one, as written by
  ``scripts/make_lesson11_data.py``), :func:`plot_trim_comparison`,
  :func:`animate_beats` (both birds side by side over one beat).

The apps are built with :mod:`workbench.viz.apps` (moving artists blitted
over a kept picture; steady axis ranges).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy

from workbench.errors import ParameterError, SimulationDiverged
from workbench.objective import TERMS
from workbench.optimize.base import IterationCallback
from workbench.wingbeat import WingbeatParams
from workbench.viz.apps import fast_mode  # the lesson calls vo.fast_mode() too

__all__ = [
    "OPTIMIZER_COLOURS",
    "plot_comparison",
    # lesson 11: E along the beat's parameters
    "SLICE_SHARPNESS",
    "SliceValues",
    "BeatSlices",
    "beat_slices",
    "explore_slices",
    # where the exact terms mislead a gradient
    "explore_smoothing",
    "BeatGradients",
    "beat_gradients",
    "plot_beat_gradients",
    # annealing against IPOPT
    "OptimizerRuns",
    "run_optimizers",
    "save_runs",
    "load_runs",
    "runs_table",
    "plot_optimizer_traces",
    "explore_optimizers",
    # single against multiple shooting
    "ShootingRun",
    "swing_up",
    "explore_shooting",
    # the trim beat
    "TrimData",
    "load_trim",
    "plot_trim_comparison",
    "animate_beats",
]

#: One colour per optimizer, the same in every figure.
OPTIMIZER_COLOURS = {"anneal": "tab:blue", "ipopt": "tab:orange", "ipopt-ms": "tab:green", "hybrid": "tab:red"}

_ANGLES = (("shoulder_dihedral_left", "dihedral"), ("shoulder_sweep_left", "sweep"), ("elbow_bend_left", "elbow"), ("wrist_bend_left", "wrist"))


def _colour(name, i):
    return OPTIMIZER_COLOURS.get(name, f"C{(i + 4) % 10}")


def plot_comparison(comparison, max_beats: int = 6):
    """E against wall time per beat and optimizer, and the flights' joint angles side by side (a Figure)."""
    import matplotlib.pyplot as plt

    from workbench.comparison import Comparison

    if not isinstance(comparison, Comparison):
        raise ParameterError("comparison", type(comparison).__name__, "a workbench.comparison.Comparison (compare_optimizers)")
    names = list(comparison.flights)
    n_beats = min(max(len(f.beats) for f in comparison.flights.values()), max_beats)
    cols = max(n_beats, len(names), 1)
    fig = plt.figure(figsize=(3.0 * cols, 6.4), layout="constrained")
    grid = fig.add_gridspec(2, cols)
    fig.suptitle(f"{comparison.bird} on {comparison.scenario}: optimizers on the same first beats (seed {comparison.seed})")
    for k in range(n_beats):
        ax = fig.add_subplot(grid[0, k])
        for i, name in enumerate(names):
            beats = comparison.flights[name].beats
            if k >= len(beats):
                continue
            b = beats[k]
            t = numpy.asarray(b.history_wall_times, dtype=float)
            v = numpy.asarray(b.history_values, dtype=float)
            if t.size and v.size:
                best = numpy.minimum.accumulate(numpy.where(numpy.isfinite(v), v, numpy.inf))
                ax.step(t, best, where="post", color=_colour(name, i), label=name)
            ax.plot([t[-1] if t.size else 0.0], [b.value], "o", color=_colour(name, i), ms=4)
        ax.set_yscale("log")
        ax.set_xlabel("wall time on the beat (s)")
        ax.set_title(f"beat {k}", fontsize=10)
        if k == 0:
            ax.set_ylabel("best E so far (§5.1)")
            ax.legend(fontsize=8)
    for i, name in enumerate(names):
        ax = fig.add_subplot(grid[1, i])
        flight = comparison.flights[name]
        traj = flight.trajectory
        for dof, label in _ANGLES:
            ax.plot(traj.times, numpy.degrees(traj[dof]), lw=1, label=label)
        for b in flight.beats:
            ax.axvline(b.start, color="0.8", lw=0.6, zorder=0)
        ax.set_title(f"{name}: E {sum(b.value for b in flight.beats):.3g} over {len(flight.beats)} beats", fontsize=9)
        ax.set_xlabel("t (s)")
        if i == 0:
            ax.set_ylabel("left wing joint angle (deg)")
            ax.legend(fontsize=7, ncols=2)
    return fig


# =====================================================================================
# E along the beat's parameters: slices, exact and smooth (lesson 11)
# =====================================================================================

#: Sharpnesses of :class:`workbench.objective.Smoothing` at which :func:`beat_slices` judges (IPOPT's default is 20).
SLICE_SHARPNESS = (2.0, 5.0, 20.0, 100.0)


@dataclasses.dataclass(frozen=True)
class SliceValues:
    """The weighted terms ``w_k E_k`` of §5.1 at the points of a slice, exact and smoothed (NaN where the rollout diverged).

    ``exact`` has shape ``points + (6,)``, ``smooth`` ``(sharpnesses,) + points + (6,)``
    (:data:`workbench.objective.TERMS` order); E is their sum.
    """

    exact: numpy.ndarray
    smooth: numpy.ndarray

    def total(self, smooth_index: int | None = None, term: str | None = None) -> numpy.ndarray:
        """E (or one weighted term, ``term`` in TERMS) exact, or smooth at sharpness number ``smooth_index``."""
        values = self.exact if smooth_index is None else self.smooth[smooth_index]
        return values.sum(axis=-1) if term is None else values[..., TERMS.index(term)]


@dataclasses.dataclass(frozen=True, eq=False)
class BeatSlices:
    """E of one beat along two of its parameters and on the plane between them (:func:`beat_slices`).

    ``axes[i]`` are the values of parameter ``names[i]`` (1-D slice ``i``
    varies it alone from the start beat, which it contains); ``grid`` varies
    both, ``grid.exact[j, i]`` at ``(axes_2d[0][i], axes_2d[1][j])``.
    """

    label: str  #: bird, scenario: which beat
    names: tuple  #: the two parameters
    start: numpy.ndarray  #: their values at the start beat
    axes: tuple  #: the two 1-D slices' values
    lines: tuple  #: their SliceValues
    axes_2d: tuple  #: the grid's values along each parameter
    grid: SliceValues
    sharpness: tuple  #: the smooth E's sharpnesses
    value_start: float  #: the exact E of the start beat
    seconds: float  #: what the rollouts and judgements took


def _judged(problem, x, sharpness):
    """``(exact (6,), smooth (k, 6))`` weighted terms of candidate ``x``: one rollout, judged exactly and at each sharpness."""
    from workbench.objective import Smoothing, evaluate

    w = problem.objective_weights
    weights = numpy.array([w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f])
    try:
        traj = problem.simulate(x)
    except SimulationDiverged:
        return numpy.full(6, numpy.nan), numpy.full((len(sharpness), 6), numpy.nan)
    beat = problem.beat(x)
    beats, starts = ([problem.prev, beat], [problem.prev_start, problem.T]) if problem.prev is not None else ([beat], [problem.T])
    exact = problem.evaluate(x, traj).terms.as_array() * weights
    smooth = [
        evaluate(traj, problem.path, w, float(problem.bird.mass), beats, starts, s_hint=0.0, window=problem.window,
                 previous_forward=problem.forward, smoothing=Smoothing(k), flare=problem.flare).terms.as_array() * weights
        for k in sharpness
    ]  # fmt: skip
    return exact, numpy.array(smooth)


def free_parameters(problem) -> list[str]:
    """The names of ``problem``'s parameters its optimizers may move (``upper > lower``; a symmetric beat pins u7)."""
    return [n for n, lo, hi in zip(problem.names, problem.lower, problem.upper) if hi > lo]


def _slice_axis(problem, name, points, include_start=True):
    i = problem.names.index(name)
    values = numpy.linspace(float(problem.lower[i]), float(problem.upper[i]), int(points))
    if include_start:
        values = numpy.unique(numpy.append(values, float(problem.x_start[i])))
    return values


def beat_slices(problem, names=("uT", "u1_d"), points: int = 21, grid: int = 11, sharpness=SLICE_SHARPNESS, progress=None) -> BeatSlices:
    """E of ``problem``'s start beat along two parameters and on the plane between them, exact and smooth.

    Each point is one rollout of the compiled simulator, judged by the exact
    E of §5.1 (:meth:`BeatProblem.evaluate`, as annealing sees it) and by the
    smooth E (:class:`workbench.objective.Smoothing`) at every ``sharpness``,
    the one a gradient method minimizes. The other parameters stay at the
    start beat's values; each parameter spans its bounds (Table 1, u_T
    narrowed by the synthesis).

    Parameters
    ----------
    problem : workbench.synthesis.BeatProblem
    names : (str, str)
        Two of ``problem.names`` the beat may change (:func:`free_parameters`; default the duration u_T and the downstroke dihedral u1_d: the stroke's amplitude).
    points : int
        Values on each 1-D slice (plus the start beat's).
    grid : int
        Values along each parameter of the 2-D slice (``grid²`` rollouts).
    sharpness : sequence of float
        The smooth E's sharpnesses.
    progress : callable, optional
        ``progress(done, total)`` after each rollout.
    """
    names = tuple(names)
    free = free_parameters(problem)
    if len(names) != 2 or names[0] == names[1] or any(n not in free for n in names):
        raise ParameterError("names", names, f"two different parameters the beat may change, of {', '.join(free)}")
    for label, n, least in (("points", points, 2), ("grid", grid, 2)):
        if isinstance(n, bool) or int(n) != n or n < least:
            raise ParameterError(label, n, f"a whole number ≥ {least}")
    sharpness = tuple(float(k) for k in sharpness)
    if not sharpness:
        raise ParameterError("sharpness", sharpness, "at least one sharpness > 0")
    started = time.perf_counter()
    axes = tuple(_slice_axis(problem, n, points) for n in names)
    axes_2d = tuple(_slice_axis(problem, n, grid, include_start=False) for n in names)
    total = sum(a.size for a in axes) + axes_2d[0].size * axes_2d[1].size
    done = [0]

    def judge(**values):
        out = _judged(problem, problem.vector(**values), sharpness)
        done[0] += 1
        if progress is not None:
            progress(done[0], total)
        return out

    lines = []
    for n, values in zip(names, axes):
        judged = [judge(**{n: v}) for v in values]
        lines.append(SliceValues(numpy.array([e for e, _ in judged]), numpy.stack([s for _, s in judged], axis=1)))
    cells = [[judge(**{names[0]: a, names[1]: b}) for a in axes_2d[0]] for b in axes_2d[1]]
    grid_values = SliceValues(numpy.array([[e for e, _ in row] for row in cells]), numpy.stack([numpy.stack([s for _, s in row], axis=1) for row in cells], axis=1))
    start = numpy.array([problem.x_start[problem.names.index(n)] for n in names], dtype=float)
    label = f"{problem.bird.name}, {problem.scenario.name}: first beat"
    return BeatSlices(label, names, start, axes, tuple(lines), axes_2d, grid_values, sharpness, float(problem.objective(problem.x_start)[0]), time.perf_counter() - started)


SMOOTH_COLOUR = "tab:purple"
EXACT_COLOUR = "k"
_QUANTITIES = ("E",) + TERMS


def _quantity_label(quantity):
    return "E" if quantity == "E" else f"w_{quantity[2]} {quantity}"


def _floor(values, floor=1e-6):
    return numpy.where(numpy.isfinite(values), numpy.maximum(values, floor), numpy.nan)


def _log_limits(*arrays, floor=1e-6):
    values = numpy.concatenate([numpy.ravel(_floor(a, floor)) for a in arrays])
    values = values[numpy.isfinite(values)]
    if not values.size:
        return 1e-3, 1.0
    lo, hi = values.min(), values.max()
    return lo / 1.6, hi * 1.6 if hi > lo else hi * 10.0


class _SlicesFigure:
    """The slices' panels: E along each parameter (exact and smooth), the exact E on the plane, and what smoothing changes there."""

    def __init__(self, fig):
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.0), left=0.065, right=0.93, bottom=0.09, top=0.92, wspace=0.32, hspace=0.42)
        self.fig = fig
        self.ax_lines = [fig.add_subplot(grid[i, 0]) for i in range(2)]
        self.ax_map, self.ax_diff = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
        self.exact, self.smooth, self.start = [], [], []
        for ax in self.ax_lines:
            (exact,) = ax.plot([], [], "-", color=EXACT_COLOUR, lw=1.6, marker=".", ms=4, label="exact E (annealing's)")
            (smooth,) = ax.plot([], [], "-", color=SMOOTH_COLOUR, lw=1.3, marker=".", ms=3, label="smooth E (IPOPT's)")
            (start,) = ax.plot([], [], "o", ms=7, mfc="none", mec="tab:red", mew=1.5, label="start beat", zorder=5)
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            self.exact.append(exact), self.smooth.append(smooth), self.start.append(start)
        self.ax_lines[0].legend(fontsize=7, loc="best")
        self.mesh = self.diff = None
        self.markers = []

    def set_slices(self, s: BeatSlices, quantity: str):
        """Draw what does not move with the sharpness: the exact curves and map, axes and colour scales."""
        from matplotlib.colors import LogNorm

        label = _quantity_label(quantity)
        for ax, name, values, line_values, exact, start, x0 in zip(self.ax_lines, s.names, s.axes, s.lines, self.exact, self.start, s.start):
            y = line_values.total(term=None if quantity == "E" else quantity)
            exact.set_data(values, _floor(y))
            i0 = int(numpy.argmin(numpy.abs(values - x0)))
            start.set_data([values[i0]], [_floor(y)[i0]])
            smooth_all = [line_values.total(j, None if quantity == "E" else quantity) for j in range(len(s.sharpness))]
            ax.set_xlim(values[0], values[-1])
            ax.set_ylim(*_log_limits(y, *smooth_all))
            ax.set_xlabel(name)
            ax.set_ylabel(label)
            ax.set_title(f"{label} along {name}, the rest at the start beat", fontsize=9)
        (a, b), term = s.axes_2d, None if quantity == "E" else quantity
        z = s.grid.total(term=term)
        for artist in (self.mesh, self.diff, *self.markers):
            if artist is not None:
                artist.remove()
        for ax in (self.ax_map, self.ax_diff):
            for image in list(ax.collections):
                image.remove()
        self.mesh = self.ax_map.pcolormesh(a, b, _floor(z), shading="nearest", cmap="viridis", norm=LogNorm(*_log_limits(z)))
        if not hasattr(self, "colorbar"):
            self.colorbar = self.fig.colorbar(self.mesh, ax=self.ax_map, pad=0.02)
        else:
            self.colorbar.update_normal(self.mesh)
        self.colorbar.set_label(f"exact {label}", fontsize=8)
        share = numpy.array([(s.grid.total(j, term) - z) / s.grid.total() for j in range(len(s.sharpness))])
        limit = float(numpy.nanmax(numpy.abs(share))) * 100 if numpy.isfinite(share).any() else 1.0
        self.diff = self.ax_diff.pcolormesh(a, b, share[0] * 100, shading="nearest", cmap="RdBu_r", vmin=-max(limit, 1e-9), vmax=max(limit, 1e-9))
        if not hasattr(self, "diffbar"):
            self.diffbar = self.fig.colorbar(self.diff, ax=self.ax_diff, pad=0.02)
        else:
            self.diffbar.update_normal(self.diff)
        self.diffbar.set_label("% of exact E", fontsize=8)
        self.share = share
        self.markers = []
        for ax in (self.ax_map, self.ax_diff):
            self.markers += ax.plot([s.start[0]], [s.start[1]], "*", color="w", mec="k", ms=11, zorder=5)
            self.markers += [ax.axvline(s.start[0], color="w", lw=0.6, ls="--"), ax.axhline(s.start[1], color="w", lw=0.6, ls="--")]
            ax.set_xlabel(s.names[0])
            ax.set_ylabel(s.names[1])
        self.ax_map.set_title(f"exact {label} on the plane ({a.size}×{b.size} beats)", fontsize=9)

    def set_sharpness(self, s: BeatSlices, quantity: str, j: int):
        """Move what the sharpness changes: the smooth curves and the map of (smooth − exact)."""
        term = None if quantity == "E" else quantity
        for values, line_values, smooth in zip(s.axes, s.lines, self.smooth):
            smooth.set_data(values, _floor(line_values.total(j, term)))
        self.diff.set_array(self.share[j].ravel() * 100)
        self.ax_diff.set_title(f"smooth − exact {_quantity_label(quantity)}, sharpness {s.sharpness[j]:g}", fontsize=9)

    @property
    def moving(self):
        return [*self.smooth, self.diff, self.ax_diff.title]


def _slices_html(s: BeatSlices, quantity: str, j: int) -> str:
    term = None if quantity == "E" else quantity
    rows = []
    for name, values, line_values, x0 in zip(s.names, s.axes, s.lines, s.start):
        exact, smooth = line_values.total(term=term), line_values.total(j, term)
        i0 = int(numpy.argmin(numpy.abs(values - x0)))
        best_e, best_s = int(numpy.nanargmin(exact)), int(numpy.nanargmin(smooth))
        rows.append(
            f"<tr><td>{name}</td><td>{exact[i0]:.4g}</td><td>{smooth[i0]:.4g}</td>"
            f"<td>{values[best_e]:.3f} ({exact[best_e]:.4g})</td><td>{values[best_s]:.3f} ({smooth[best_s]:.4g})</td></tr>"
        )
    return (
        f"<b>{s.label}</b>, {_quantity_label(quantity)} with sharpness {s.sharpness[j]:g} "
        f"({s.lines[0].exact.shape[0] + s.lines[1].exact.shape[0] + s.grid.exact[..., 0].size} beats, computed in {s.seconds:.1f} s)"
        "<table style='font-size:90%'><tr><th>slice</th><th>exact at the start</th><th>smooth at the start</th>"
        "<th>exact minimum at</th><th>smooth minimum at</th></tr>" + "".join(rows) + "</table>"
    )


def explore_slices(problem, slices: BeatSlices | None = None, points: int | None = None, grid: int | None = None, sharpness=SLICE_SHARPNESS):
    """E of one beat along two parameters and on the plane between them, exact against smooth, live (lesson 11).

    The first slider picks the sharpness of the smooth E (precomputed, so
    the figure follows at once); *show* picks E or one weighted term; the two
    parameter menus and *slice* compute new slices (a few seconds: one
    rollout per point). Left: the 1-D slices, exact (annealing's E) and smooth
    (the E IPOPT minimizes). Right: the exact E on the plane, and how much the
    smoothing changes it there (percent of the exact E).

    Parameters
    ----------
    problem : workbench.synthesis.BeatProblem
    slices : BeatSlices, optional
        Computed already (:func:`beat_slices`); default computed here with
        ``points`` and ``grid`` (default 15 and 9, under ``WORKBENCH_FAST=1``
        7 and 5).

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``sharpness``, ``show``, ``a``, ``b``, ``slice``; ``.slices`` (the BeatSlices shown).
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure

    fast = fast_mode()
    points = (7 if fast else 15) if points is None else points
    grid = (5 if fast else 9) if grid is None else grid
    state = {"slices": slices if slices is not None else beat_slices(problem, points=points, grid=grid, sharpness=sharpness), "drawn": None}
    s = state["slices"]
    fig = app_figure((13.5, 6.4))
    panels = _SlicesFigure(fig)
    options = [(f"{k:g}", j) for j, k in enumerate(s.sharpness)]
    default = min(range(len(s.sharpness)), key=lambda j: abs(s.sharpness[j] - 20.0))
    controls = {
        "sharpness": widgets.SelectionSlider(options=options, value=default, description="sharpness k", continuous_update=True, style={"description_width": "initial"}),
        "show": widgets.Dropdown(options=[(_quantity_label(q), q) for q in _QUANTITIES], value="E", description="show", layout={"width": "200px"}),
        "a": widgets.Dropdown(options=free_parameters(problem), value=s.names[0], description="parameters", layout={"width": "220px"}),
        "b": widgets.Dropdown(options=free_parameters(problem), value=s.names[1], layout={"width": "120px"}),
        "slice": widgets.Button(description="slice", icon="refresh", tooltip="compute the slices along the chosen parameters (one rollout per point)"),
    }

    def update(app):
        s = state["slices"]
        key = (id(s), controls["show"].value)
        if state["drawn"] != key:
            panels.set_slices(s, controls["show"].value)
            state["drawn"] = key
            app.set_moving(panels.moving)  # a new map: new moving artists, the kept picture drawn again
            app.invalidate()
        panels.set_sharpness(s, controls["show"].value, controls["sharpness"].value)
        app.slices = s
        app.readout.value = _slices_html(s, controls["show"].value, controls["sharpness"].value)

    rows = [widgets.HBox([controls["sharpness"], controls["show"]]), widgets.HBox([controls["a"], controls["b"], controls["slice"]])]
    panels.set_slices(s, controls["show"].value)
    state["drawn"] = (id(s), controls["show"].value)
    app = WidgetAppBox(fig, controls, update, rows, moving=panels.moving)
    for name in ("sharpness", "show"):
        controls[name].observe(app.refresh, names="value")

    def on_slice(_=None):
        a, b = controls["a"].value, controls["b"].value
        if a == b:
            app.status.value = "<p style='color:#b00020'>Choose two different parameters.</p>"
            return
        controls["slice"].disabled = True
        try:
            def progress(done, total):
                if done % 10 == 0:
                    app.readout.value = f"slicing along {a} and {b}… {done} / {total} beats"
            state["slices"] = beat_slices(problem, (a, b), points=points, grid=grid, sharpness=s.sharpness, progress=progress)
        finally:
            controls["slice"].disabled = False
        app.refresh()

    controls["slice"].on_click(on_slice)
    app.slice = on_slice
    app.refresh()
    return app


# =====================================================================================
# Where the exact terms mislead a gradient: the ramp, the max, the upstroke (lesson 11)
# =====================================================================================


#: The sharpness slider's range in :func:`explore_smoothing`.
SHARPNESS_RANGE = (0.5, 1000.0)


class _BeatSmoothing:
    """The three non-smooth operations of §5.1 on one beat's own samples, exact and smooth, with derivatives by CasADi's AD.

    The sharpness is a CasADi symbol, so one Function per operation serves every slider position.
    """

    def __init__(self, problem, trajectory=None):
        import casadi as ca

        from workbench.objective import GAMMA_W, TWIST_DOFS, Smoothing, beat_phase_at, smooth_max, smooth_ramp, upstroke_indicator
        from workbench.skeleton import TREE_DOFS

        self.problem = problem
        x = problem.x_start
        self.trajectory = traj = problem.simulate(x) if trajectory is None else trajectory
        self.evaluation = ev = problem.evaluate(x, traj)
        beat = problem.beat(x)
        t = numpy.asarray(traj.times, dtype=float)
        self.t = t - t[0]
        speed = numpy.linalg.norm(traj.angular_velocity, axis=1)
        dt = numpy.diff(t)
        weights = numpy.concatenate([[0.5 * dt[0]], 0.5 * (dt[1:] + dt[:-1]), [0.5 * dt[-1]]])
        self.speed, self.duration = speed, float(t[-1] - t[0])
        integral = float(numpy.sum(0.5 * (speed[1:] + speed[:-1]) * dt))
        self.excess = GAMMA_W * integral + (1 - GAMMA_W) * float(speed.max()) * self.duration - ev.start_angle
        twist = [TREE_DOFS.index(d) for d in TWIST_DOFS]
        self.torque_sq = numpy.asarray(traj.joint_torques, dtype=float)[:, twist] ** 2
        self.alpha, self.T, self.uT = float(beat.alpha), float(problem.T), float(beat.duration)

        k = ca.SX.sym("k")
        smooth = Smoothing(k)
        r = ca.SX.sym("r")
        self.ramp = ca.Function("ramp", [r, k], [smooth_ramp(r), ca.gradient(smooth_ramp(r), r), smooth_ramp(r, smooth), ca.gradient(smooth_ramp(r, smooth), r)])
        s = ca.SX.sym("s", speed.size)
        w = ca.DM(weights)
        peak, mean = smooth_max(s, w), smooth_max(s, w, smooth)
        self.max = ca.Function("max", [s, k], [peak, ca.gradient(peak, s), mean, ca.gradient(mean, s)])
        a = ca.SX.sym("alpha")
        phase = beat_phase_at(ca.DM(t[:-1]), self.T, self.uT, a)
        up, up_smooth = upstroke_indicator(phase, a), upstroke_indicator(phase, a, smooth)
        self.upstroke = ca.Function("upstroke", [a, k], [up, ca.jacobian(up, a), up_smooth, ca.jacobian(up_smooth, a)])
        self.r = numpy.linspace(-1.5, 1.5, 301) * max(abs(self.excess), 0.2)
        self.ramp_map = self.ramp.map(self.r.size)

    def at(self, sharpness: float) -> dict:
        """Every curve at ``sharpness`` (numpy)."""
        from workbench.objective import Smoothing, angular_velocity_term

        flat = lambda v: numpy.asarray(v, dtype=float).reshape(-1)  # noqa: E731
        ramp = [flat(v) for v in self.ramp_map(self.r[None, :], sharpness)]
        peak, grad_peak, mean, grad_mean = (flat(v) for v in self.max(self.speed, sharpness))
        up, dup, up_s, dup_s = (flat(v) for v in self.upstroke(self.alpha, sharpness))
        traj, ev = self.trajectory, self.evaluation
        E_w = [angular_velocity_term(traj.times, traj.angular_velocity, ev.start_angle, smoothing=s) for s in (None, Smoothing(sharpness))]
        return {"ramp": ramp, "max": (float(peak[0]), grad_peak, float(mean[0]), grad_mean), "upstroke": (up, dup, up_s, dup_s), "E_w": E_w}


def explore_smoothing(problem, trajectory=None):
    """Where E's exact terms mislead a gradient, on one beat's own samples; the smooth stand-ins beside them (lesson 11).

    Three panels, each an operation of §5.1 that has no useful derivative,
    with its smooth variant (:class:`workbench.objective.Smoothing`) at the
    slider's sharpness and both derivatives by CasADi's AD of the workbench's
    own functions (:func:`~workbench.objective.smooth_ramp`,
    :func:`~workbench.objective.smooth_max`,
    :func:`~workbench.objective.upstroke_indicator`):

    * the ramp R of E_w (eq. 2): its derivative is 0 below the kink, so a beat
      that turns less than it needs gets no gradient from E_w at all;
    * the maximum of |ω| over the beat (E_w; E_u takes the maximum of the
      upstroke torques the same way): its gradient is 1 at the peak sample
      and 0 everywhere else, and jumps when another sample becomes the peak;
    * the upstroke indicator υ of E_u: a step in the phase, whose derivative
      with respect to u_α is 0 wherever it exists.

    Returns
    -------
    WidgetAppBox
        ``.controls["sharpness"]``; ``.curves`` (the numbers drawn: ``"ramp"``
        on the grid ``.ramp_x`` of excess turns, ``"max"``, ``"upstroke"``,
        ``"E_w"``), ``.excess`` (the beat's E_w excess turn, rad).
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure

    data = _BeatSmoothing(problem, trajectory)
    fig = app_figure((13.5, 4.4))
    grid = fig.add_gridspec(1, 3, left=0.05, right=0.95, bottom=0.14, top=0.86, wspace=0.45)
    ax_r, ax_m, ax_u = (fig.add_subplot(grid[0, i]) for i in range(3))
    twins = [ax.twinx() for ax in (ax_r, ax_m, ax_u)]
    first = data.at(20.0)

    # the ramp
    ax_r.plot(data.r, first["ramp"][0], color=EXACT_COLOUR, lw=1.6, label="R(x) = max(x, 0)")
    (r_s,) = ax_r.plot([], [], color=SMOOTH_COLOUR, lw=1.4, label="softplus")
    twins[0].plot(data.r, first["ramp"][1], color=EXACT_COLOUR, lw=1.0, ls="--", label="dR/dx (AD)")
    (dr_s,) = twins[0].plot([], [], color=SMOOTH_COLOUR, lw=1.0, ls="--", label="d softplus/dx (AD)")
    ax_r.axvline(data.excess, color="tab:red", lw=1.0)
    ax_r.text(data.excess, 0.98, " this beat", color="tab:red", fontsize=7, va="top", transform=ax_r.get_xaxis_transform())
    ax_r.set_xlabel("x: E_w's excess turn (rad)")
    ax_r.set_ylabel("R(x)")
    twins[0].set_ylim(-0.05, 1.15)
    ax_r.set_ylim(-0.05 * data.r.max(), 1.05 * data.r.max())
    ax_r.set_title("the ramp of E_w: no slope below 0", fontsize=9)

    # the max
    t = data.t
    ax_m.plot(t, data.speed, color="0.5", lw=1.0, label="|ω(t)| of the beat")
    ax_m.axhline(first["max"][0], color=EXACT_COLOUR, lw=1.2, label="max |ω|")
    (mean_line,) = ax_m.plot([], [], color=SMOOTH_COLOUR, lw=1.2, label="power mean")
    twins[1].plot(t, first["max"][1], color=EXACT_COLOUR, lw=1.0, ls="--", label="∂max/∂|ω_k| (AD)")
    (g_smooth,) = twins[1].plot([], [], color=SMOOTH_COLOUR, lw=1.0, ls="--", label="∂mean/∂|ω_k| (AD)")
    ax_m.set_xlabel("time in the beat (s)")
    ax_m.set_ylabel("|ω| (rad/s)")
    ax_m.set_ylim(0, 1.15 * float(data.speed.max()))
    twins[1].set_yscale("symlog", linthresh=1e-3)
    twins[1].set_ylim(0, 1.5)
    ax_m.set_title("the max of E_w: all the gradient on one sample", fontsize=9)

    # the upstroke indicator
    ts = t[:-1]
    ax_u.step(ts, first["upstroke"][0], where="post", color=EXACT_COLOUR, lw=1.4, label="υ exact")
    (u_s,) = ax_u.plot([], [], color=SMOOTH_COLOUR, lw=1.2, label="υ smooth")
    twins[2].plot(ts, first["upstroke"][1], color=EXACT_COLOUR, lw=1.0, ls="--", label="∂υ/∂u_α (AD)")
    (du_s,) = twins[2].plot([], [], color=SMOOTH_COLOUR, lw=1.0, ls="--", label="∂υ_smooth/∂u_α (AD)")
    ax_u.set_xlabel("time in the beat (s)")
    ax_u.set_ylabel("υ: in the upstroke")
    ax_u.set_ylim(-0.05, 1.3)
    steepest = float(numpy.max(numpy.abs(data.at(SHARPNESS_RANGE[1])["upstroke"][3])))
    twins[2].set_yscale("symlog", linthresh=1.0)  # one fixed range for every sharpness: the slider only blits
    twins[2].set_ylim(-1.5 * steepest, 1.5 * steepest)
    ax_u.set_title("the upstroke of E_u: a step in the phase", fontsize=9)
    for ax, twin in zip((ax_r, ax_m, ax_u), twins):
        twin.set_ylabel("derivative", fontsize=8)
        twin.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        ax.legend(handles=handles, fontsize=6.5, loc="best")
    fig.suptitle(f"{problem.bird.name}, {problem.scenario.name}, first beat: the exact operations of §5.1 and their smooth stand-ins", fontsize=10)

    controls = {"sharpness": widgets.FloatLogSlider(value=20.0, base=10, min=math.log10(SHARPNESS_RANGE[0]), max=math.log10(SHARPNESS_RANGE[1]), step=0.05, description="sharpness k", readout_format=".3g", continuous_update=True, style={"description_width": "initial"})}

    def update(app):
        k = float(controls["sharpness"].value)
        c = data.at(k)
        r, dr, rs, drs = c["ramp"]
        r_s.set_data(data.r, rs)
        dr_s.set_data(data.r, drs)
        peak, grad_peak, mean, grad_mean = c["max"]
        mean_line.set_data([t[0], t[-1]], [mean, mean])
        g_smooth.set_data(t, grad_mean)
        _, _, up_smooth, dup_smooth = c["upstroke"]
        u_s.set_data(ts, up_smooth)
        du_s.set_data(ts, dup_smooth)
        ex, sm = c["E_w"]
        x0 = data.excess
        i0 = int(numpy.argmin(numpy.abs(data.r - x0)))
        app.curves = c
        app.readout.value = (
            f"<b>sharpness k = {k:.3g}</b>: E_w's excess turn x = {x0:+.3f} rad: R(x) = {r[i0]:.4f}, softplus {rs[i0]:.4f} "
            f"(slopes {dr[i0]:.2f} and {drs[i0]:.3f}); max |ω| = {peak:.3f} rad/s, power mean {mean:.3f} "
            f"(the gradient on the peak sample: {grad_peak.max():.2f} exact, {grad_mean.max():.3f} smooth, "
            f"spread over {int(numpy.sum(grad_mean > 0.01 * grad_mean.max()))} samples); "
            f"E_w of this beat: exact {ex:.4g}, smooth {sm:.4g} rad²."
        )

    app = WidgetAppBox(fig, controls, update, moving=[r_s, dr_s, mean_line, g_smooth, u_s, du_s])
    app.ramp_x, app.excess = data.r, data.excess
    controls["sharpness"].observe(app.refresh, names="value")
    app.refresh()
    return app


@dataclasses.dataclass(frozen=True, eq=False)
class BeatGradients:
    """dE/du of one beat three ways (:func:`beat_gradients`)."""

    label: str
    names: tuple
    exact: numpy.ndarray  #: reverse-mode AD of the exact E (the compiled single-shooting model)
    smooth: numpy.ndarray  #: reverse-mode AD of the smooth E at ``sharpness``
    finite: numpy.ndarray  #: central differences of the numpy judge (annealing's E), step ``steps``
    steps: numpy.ndarray
    value: float  #: the judge's exact E
    value_model: float  #: the model's exact E (equal to ``value`` to rounding)
    value_smooth: float
    sharpness: float
    mode: str  #: how the model ran ("compiled" or "interpreted")
    seconds: dict  #: one value, one gradient (the model's), one rollout and judgement (numpy judge), the model's build
    durations: numpy.ndarray  #: u_T close to the start beat's (s)
    durations_judge: numpy.ndarray  #: the judge's exact E there (the bird's step, the step count rounded)
    durations_model: numpy.ndarray  #: the model's exact E there (the start's step count, stretched steps)


def beat_gradients(problem, sharpness: float = 20.0, mode: str = "auto", relative_step: float = 1e-4, zoom_points: int = 25, zoom_steps: float = 3.0) -> BeatGradients:
    """The gradient of the start beat's E with respect to its parameters: AD of the exact E, AD of the smooth E, finite differences.

    The AD gradients come from the compiled single-shooting model of
    :mod:`workbench.optimize.shooting` (E of §5.1 as a CasADi expression of
    the rollout, reverse mode), with the start beat's step count; the
    finite differences are central, of :meth:`BeatProblem.objective` (the
    numpy judge that annealing uses), with a step of ``relative_step`` times
    each parameter's range (Table 1's for one the beat pins, u7 of a
    symmetric beat). They differ in u_T by construction: the model
    stretches its steps with u_T, the judge keeps the bird's step and
    rounds the step count. To show it, E is also evaluated both ways at
    ``zoom_points`` durations within ``zoom_steps`` of the bird's steps of
    the start beat's u_T.
    """
    from workbench.objective import Smoothing
    from workbench.optimize.shooting import BeatEvaluator, beat_model, horizon_for, steps_for

    x = numpy.array(problem.x_start, dtype=float)
    i_T = problem.names.index("uT")
    started = time.perf_counter()
    model = beat_model(problem.simulator, problem.symmetric, horizon_for(problem), mode)
    seconds = {"build": time.perf_counter() - started}
    n = steps_for(problem, x[i_T])
    exact = BeatEvaluator(model, problem, n, float(x[i_T]), None)
    smooth = BeatEvaluator(model, problem, n, float(x[i_T]), Smoothing(float(sharpness)))
    started = time.perf_counter()
    E_model = exact.value(x)
    seconds["value"] = time.perf_counter() - started
    started = time.perf_counter()
    _, g_exact = exact.value_and_gradient(x)
    seconds["gradient"] = time.perf_counter() - started
    E_smooth, g_smooth = smooth.value_and_gradient(x)
    started = time.perf_counter()
    E = float(problem.objective(x)[0])
    seconds["judge"] = time.perf_counter() - started
    # A pinned parameter (u7 of a symmetric beat) still has a derivative: step it within Table 1's range.
    table_lo, table_hi = WingbeatParams.bounds(problem.symmetric)
    pinned = numpy.asarray(problem.upper) <= numpy.asarray(problem.lower)
    lower = numpy.where(pinned, table_lo, problem.lower)
    upper = numpy.where(pinned, table_hi, problem.upper)
    steps = relative_step * (upper - lower)
    finite = numpy.empty(x.size)
    for i, h in enumerate(steps):
        up, down = x.copy(), x.copy()
        up[i], down[i] = min(x[i] + h, upper[i]), max(x[i] - h, lower[i])
        finite[i] = (problem.objective(up)[0] - problem.objective(down)[0]) / (up[i] - down[i])
    durations = x[i_T] + zoom_steps * problem.simulator.dt * numpy.linspace(-1.0, 1.0, int(zoom_points))
    judge = numpy.array([problem.objective(problem.vector(uT=T))[0] for T in durations])
    stretched = numpy.array([exact.value(problem.vector(uT=T)) for T in durations])
    label = f"{problem.bird.name}, {problem.scenario.name}: first beat"
    return BeatGradients(
        label, tuple(problem.names), g_exact, g_smooth, finite, steps, E, float(E_model), float(E_smooth), float(sharpness), model.value.mode, seconds,
        durations, judge, stretched,
    )  # fmt: skip


def plot_beat_gradients(gradients: BeatGradients, axes=None):
    """dE/du_i of the start beat per parameter three ways, and E near the start's u_T both ways (a Figure).

    Left: AD of the exact E, AD of the smooth E, finite differences of the
    judge (annealing's E). Right: the judge's E against u_T (the bird's
    step, the step count rounded: a staircase) and the model's (the start's
    step count, stretched steps: smooth), with the slope each gradient sees.
    """
    import matplotlib.pyplot as plt

    g = gradients
    if axes is None:
        fig = plt.figure(figsize=(13.0, 3.9), layout="constrained")
        grid = fig.add_gridspec(1, 2, width_ratios=(2.6, 1.0))
        axes = (fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]))
    ax, zoom = axes
    x = numpy.arange(len(g.names))
    for dx, values, colour, label in (
        (-0.27, g.finite, "0.55", "finite differences of the judge (annealing's E)"),
        (0.0, g.exact, EXACT_COLOUR, "AD of the exact E"),
        (0.27, g.smooth, SMOOTH_COLOUR, f"AD of the smooth E (k = {g.sharpness:g})"),
    ):
        ax.bar(x + dx, values, width=0.26, color=colour, label=label)
    ax.set_yscale("symlog", linthresh=max(1.0, 1e-3 * float(numpy.nanmax(numpy.abs(g.exact)))))
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xticks(x, g.names, fontsize=8)
    ax.set_ylabel("∂E/∂u_i")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8, loc="lower right")
    ratio = g.seconds["gradient"] / g.seconds["judge"]
    ax.set_title(
        f"{g.label}, E = {g.value:.4g} (the model's {g.value_model:.4g})\none gradient {g.seconds['gradient'] * 1000:.0f} ms "
        f"({g.mode}), one rollout and judgement {g.seconds['judge'] * 1000:.0f} ms: {ratio:.1f}×",
        fontsize=9,
    )
    i_T = g.names.index("uT")
    T0 = g.durations[len(g.durations) // 2]
    ms = (g.durations - T0) * 1000.0
    zoom.step(ms, g.durations_judge, where="mid", color="0.55", lw=1.4, label="judge: bird's step, step count rounded")
    zoom.plot(ms, g.durations_model, color=EXACT_COLOUR, lw=1.4, label="model: the start's step count, stretched")
    E0 = g.value_model
    for slope, colour, ls in ((g.finite[i_T], "0.55", "--"), (g.exact[i_T], EXACT_COLOUR, ":")):
        zoom.plot(ms, E0 + slope * (g.durations - T0), color=colour, lw=1.0, ls=ls)
    zoom.set_xlabel(f"u_T − {T0 * 1000:.1f} ms (ms)")
    zoom.set_ylabel("exact E")
    zoom.grid(alpha=0.3)
    zoom.legend(fontsize=7, loc="upper left")
    zoom.set_title("E near the start's u_T: the judge's staircase\n(dashed: the finite-difference slope, dotted: the AD slope)", fontsize=9)
    return ax.figure


# =====================================================================================
# Annealing against IPOPT on one beat (lesson 11)
# =====================================================================================

#: Version of the JSON that :func:`save_runs` writes.
RUNS_FORMAT = 1

#: Per-evaluation arrays of an optimizer's history that :func:`save_runs` keeps (annealing's; the candidates are left out).
_KEPT_EXTRAS = ("accepted", "temperatures", "indices")


@dataclasses.dataclass(frozen=True, eq=False)
class OptimizerRuns:
    """Optimizers run on one beat from the same start (:func:`run_optimizers`, :func:`load_runs`).

    ``results`` maps each optimizer's name to its
    :class:`~workbench.optimize.base.OptimizerResult` (judged on the exact E
    of §5.1; the history holds every evaluation with its wall time since the
    optimizer started). ``setup_seconds`` is the time spent before that
    clock started: building the gradient libraries (compiling them the first
    time, then loading them from the disk cache), 0 for annealing.
    """

    bird: str
    scenario: str
    names: tuple  #: the beat's parameter names (Table 1)
    x_start: numpy.ndarray  #: where every optimizer started
    lower: numpy.ndarray
    upper: numpy.ndarray
    results: dict  #: optimizer name -> OptimizerResult
    setup_seconds: dict  #: optimizer name -> s of building, compiling or loading its libraries
    settings: dict  #: what ran (iterations, IPOPT's iterations and sharpness, seed, mode, ...)
    note: str = ""  #: where the runs come from

    @property
    def value_start(self) -> float:
        """The exact E of the start beat."""
        return float(next(iter(self.results.values())).value_start) if self.results else math.nan

    def at_bound(self, name: str, parameter: str = "uT", tolerance: float = 1e-3) -> str:
        """``"lower"``, ``"upper"`` or ``""``: whether optimizer ``name``'s beat has ``parameter`` at a bound (within ``tolerance`` of its range)."""
        i = self.names.index(parameter)
        x, lo, hi = float(self.results[name].x[i]), float(self.lower[i]), float(self.upper[i])
        span = hi - lo
        return "lower" if x - lo <= tolerance * span else "upper" if hi - x <= tolerance * span else ""


def _optimizer(name, iterations, ipopt_iterations, sharpness, passes, mode, workers, anneal_iterations):
    from workbench.optimize import Annealing, make_optimizer

    if name == "anneal":
        return make_optimizer("anneal", iterations=int(iterations), workers=int(workers))
    gradient = {"iterations": int(ipopt_iterations), "sharpness": sharpness, "passes": int(passes), "mode": mode}
    if name == "hybrid":
        return make_optimizer("hybrid", annealing=Annealing(workers=int(workers)), anneal_iterations=int(anneal_iterations), **gradient)
    return make_optimizer(name, **gradient)


def _prepare(problem, optimizer, mode) -> float:
    """Build (compile, or load from the disk cache) the libraries a gradient optimizer needs: the seconds it took."""
    from workbench.optimize.multiple_shooting import multiple_shooting_model
    from workbench.optimize.shooting import beat_model, horizon_for

    started = time.perf_counter()
    if optimizer.name in ("ipopt", "hybrid"):
        beat_model(problem.simulator, problem.symmetric, horizon_for(problem), mode)
    elif optimizer.name == "ipopt-ms":
        multiple_shooting_model(problem.simulator, problem.symmetric, horizon_for(problem), optimizer.segments, mode)
    else:
        return 0.0
    return time.perf_counter() - started


def run_optimizers(
    problem,
    optimizers=("anneal", "ipopt"),
    *,
    iterations: int = 1000,
    ipopt_iterations: int = 30,
    sharpness: float | None = 20.0,
    passes: int = 2,
    anneal_iterations: int = 200,
    seed: int = 0,
    mode: str = "auto",
    workers: int = 2,
    callback=None,
) -> OptimizerRuns:
    """Run optimizers of :mod:`workbench.optimize` on one beat, each from the problem's start (§5.2 and beyond).

    Parameters
    ----------
    problem : workbench.synthesis.BeatProblem
        The beat (:func:`workbench.synthesis.first_beat_problem`).
    optimizers : sequence of str
        Names of :data:`workbench.optimize.OPTIMIZERS`.
    iterations : int
        Annealing's iterations (§5.2: 1000).
    ipopt_iterations, sharpness, passes : int, float or None, int
        IPOPT's ``max_iter`` per pass, the :class:`~workbench.objective.Smoothing`
        of the E it minimizes (None: the exact E) and its passes
        (:class:`workbench.optimize.Ipopt`); the same for ``"ipopt-ms"`` and
        the hybrid's polish.
    anneal_iterations : int
        The hybrid's annealing before IPOPT.
    seed : int
        Annealing's seed: ``SeedSequence([seed, 0])``, the synthesis's for its first beat.
    mode : {"auto", "compiled", "interpreted"}
        How the gradient libraries run (:mod:`workbench.compiled`): compiled
        (about 40 s of gcc per bird the first time, then cached on disk) or
        CasADi's interpreter (no compiler, several times slower per call).
    workers : int
        Annealing's threads (the same result for any number).
    callback : callable, optional
        ``callback(name, k, value, best)`` after every evaluation.

    Returns
    -------
    OptimizerRuns
        The libraries are built before each optimizer's clock starts, so the
        histories time the optimization alone; ``setup_seconds`` says what the
        build cost.
    """
    from workbench.optimize import OPTIMIZERS

    names = tuple(optimizers)
    unknown = [n for n in names if n not in OPTIMIZERS]
    if unknown or not names:
        raise ParameterError("optimizers", list(names), f"one or more of {', '.join(OPTIMIZERS)}")
    results, setup = {}, {}
    for name in names:
        optimizer = _optimizer(name, iterations, ipopt_iterations, sharpness, passes, mode, workers, anneal_iterations)
        setup[name] = _prepare(problem, optimizer, mode)
        report = None if callback is None else (lambda k, value, best, _name=name: callback(_name, k, value, best))
        results[name] = optimizer.optimize(problem, seed=numpy.random.SeedSequence([int(seed), 0]), callback=report)
    settings = {
        "iterations": int(iterations),
        "ipopt_iterations": int(ipopt_iterations),
        "sharpness": None if sharpness is None else float(sharpness),
        "passes": int(passes),
        "anneal_iterations": int(anneal_iterations),
        "seed": int(seed),
        "mode": mode,
        "workers": int(workers),
    }
    return OptimizerRuns(
        problem.bird.name, problem.scenario.name, tuple(problem.names), numpy.array(problem.x_start, dtype=float),
        numpy.array(problem.lower, dtype=float), numpy.array(problem.upper, dtype=float), results, setup, settings, "run here",
    )  # fmt: skip


def _jsonable(value):
    if isinstance(value, (numpy.floating, numpy.integer, numpy.bool_)):
        return value.item()
    if isinstance(value, numpy.ndarray):
        return value.tolist()
    return value


def save_runs(runs: OptimizerRuns, path, note: str = "") -> Path:
    """Write ``runs`` as JSON to ``path`` (every evaluation's E, wall time and kind; annealing's acceptance); returns the path."""
    out = {
        "format_version": RUNS_FORMAT,
        "bird": runs.bird,
        "scenario": runs.scenario,
        "names": list(runs.names),
        "x_start": runs.x_start.tolist(),
        "lower": runs.lower.tolist(),
        "upper": runs.upper.tolist(),
        "setup_seconds": runs.setup_seconds,
        "settings": runs.settings,
        "note": note or runs.note,
        "results": {},
    }
    for name, r in runs.results.items():
        h = r.history
        out["results"][name] = {
            "x": numpy.asarray(r.x, dtype=float).tolist(),
            "value": float(r.value),
            "terms": numpy.asarray(r.terms, dtype=float).tolist(),
            "value_start": float(r.value_start),
            "evaluations": int(r.evaluations),
            "status": r.status,
            "message": r.message,
            "extras": {k: _jsonable(v) for k, v in r.extras.items() if isinstance(_jsonable(v), (int, float, str, bool, type(None)))},
            "history": {
                "values": numpy.asarray(h.values, dtype=float).tolist(),
                "wall_times": numpy.asarray(h.wall_times, dtype=float).tolist(),
                "kinds": [str(k) for k in h.kinds],
                "extras": {k: numpy.asarray(h.extras[k]).tolist() for k in _KEPT_EXTRAS if k in h.extras},
            },
        }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=None, allow_nan=True))
    return path


def load_runs(path) -> OptimizerRuns:
    """The :class:`OptimizerRuns` that :func:`save_runs` wrote (raises ParameterError naming the file on another format)."""
    from workbench.optimize.base import OptimizerHistory, OptimizerResult

    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ParameterError("path", str(path), f"a JSON file written by save_runs ({e})") from None
    if not isinstance(data, dict) or data.get("format_version") != RUNS_FORMAT:
        raise ParameterError(f"{path}: format_version", data.get("format_version") if isinstance(data, dict) else None, f"{RUNS_FORMAT} (save_runs)")
    results = {}
    for name, r in data["results"].items():
        h = r["history"]
        extras = {k: numpy.asarray(v, dtype=bool if k == "accepted" else float) for k, v in h.get("extras", {}).items()}
        history = OptimizerHistory(numpy.asarray(h["values"], dtype=float), numpy.asarray(h["wall_times"], dtype=float), numpy.asarray(h["kinds"], dtype=str), extras)
        results[name] = OptimizerResult(
            name, numpy.asarray(r["x"], dtype=float), float(r["value"]), numpy.asarray(r["terms"], dtype=float), float(r["value_start"]),
            history, int(r["evaluations"]), r["status"], r.get("message", ""), r.get("extras", {}),
        )  # fmt: skip
    return OptimizerRuns(
        data["bird"], data["scenario"], tuple(data["names"]), numpy.asarray(data["x_start"], dtype=float), numpy.asarray(data["lower"], dtype=float),
        numpy.asarray(data["upper"], dtype=float), results, dict(data["setup_seconds"]), dict(data["settings"]), data.get("note", ""),
    )  # fmt: skip


def runs_table(runs: OptimizerRuns):
    """One row per optimizer: its exact E, the wall time, the candidates judged and simulated, where u_T ended (a pandas DataFrame).

    "candidates judged" is the length of the history (every value the
    optimizer compared); "simulations" the objective calls made
    (``OptimizerResult.evaluations``): more with the speculative annealing's
    wasted candidates and IPOPT's extra judged points, fewer where annealing
    met a candidate already judged from its point and took its stored E.
    """
    import pandas

    i_T = runs.names.index("uT")
    rows = {}
    for name, r in runs.results.items():
        h = r.history
        rows[name] = {
            "E (exact)": float(r.value),
            "E of the start": float(r.value_start),
            "wall time (s)": float(h.wall_times[-1]) if len(h) else 0.0,
            "setup (s)": float(runs.setup_seconds.get(name, 0.0)),
            "candidates judged": len(h),
            "simulations": int(r.evaluations),
            "with gradient": int(r.gradient_evaluations),
            "u_T (s)": float(r.x[i_T]),
            "u_T at a bound": runs.at_bound(name) or "no",
            "status": r.status,
        }
    table = pandas.DataFrame.from_dict(rows, orient="index")
    table.index.name = f"{runs.bird}, {runs.scenario}, first beat"
    return table


def _trace(ax, name, result, x, faded, colour):
    """One optimizer's evaluations on ``ax`` against ``x`` (wall time or evaluation number); the artists drawn."""
    h = result.history
    values = numpy.asarray(h.values, dtype=float)
    kinds = numpy.asarray(h.kinds, dtype=str)
    finite = numpy.isfinite(values)
    alpha = 0.35 if faded else 1.0
    label = f"{name} (shipped)" if faded else name
    out = []
    accepted = h.extras.get("accepted") if "accepted" in h.extras else None
    annealed = numpy.zeros(values.size, dtype=bool)
    if accepted is not None:  # annealing's part: every candidate, the accepted ones marked
        annealed[: len(accepted)] = True
        acc = numpy.zeros(values.size, dtype=bool)
        acc[: len(accepted)] = numpy.asarray(accepted, dtype=bool)
        out += ax.plot(x[annealed & ~acc & finite], values[annealed & ~acc & finite], ".", ms=2, color="0.65", alpha=alpha)
        out += ax.plot(x[acc & finite], values[acc & finite], ".", ms=3.5, color=colour, alpha=alpha)
    value = (kinds == "value") & ~annealed & finite
    gradient = (kinds == "gradient") & finite
    out += ax.plot(x[value], values[value], "o", ms=3, mfc="none", mec=colour, mew=0.8, alpha=alpha)
    out += ax.plot(x[gradient], values[gradient], "o-", ms=4, lw=0.8, color=colour, alpha=alpha)
    if values.size:
        out += ax.step(x, h.best, where="post", color=colour, lw=2.0 if not faded else 1.2, ls="-" if not faded else "--", alpha=alpha, label=label)
        out += ax.plot([x[-1]], [result.value], "*", ms=12, color=colour, mec="k", mew=0.6, alpha=alpha)
    return out


class _TracesPanel:
    """Every evaluation of each optimizer against wall time and against the evaluation count, the best so far, the judged E."""

    def __init__(self, ax_time, ax_count):
        self.axes = (ax_time, ax_count)
        for ax in self.axes:
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
        ax_time.set_xlabel("wall time since the optimizer started (s)")
        ax_count.set_xlabel("evaluation")
        ax_count.set_xscale("log")
        ax_time.set_ylabel("E of each evaluation")
        ax_time.set_title("against wall time", fontsize=9)
        ax_count.set_title("against evaluations (dots: values; linked dots: with gradient, IPOPT's iterations)", fontsize=9)
        self.artists = {}

    def draw(self, runs: OptimizerRuns, faded=False):
        key = "shipped" if faded else "live"
        for artist in self.artists.pop(key, []):
            artist.remove()
        drawn = []
        for i, (name, r) in enumerate(runs.results.items()):
            colour = _colour(name, i)
            h = r.history
            drawn += _trace(self.axes[0], name, r, numpy.asarray(h.wall_times, dtype=float), faded, colour)
            drawn += _trace(self.axes[1], name, r, numpy.arange(1, len(h) + 1, dtype=float), faded, colour)
        self.artists[key] = drawn
        self._fit()

    def _fit(self):
        ys, ts, ns = [], [1.0], [1.0]
        for artist in (a for artists in self.artists.values() for a in artists):
            x, y = (numpy.asarray(v, dtype=float) for v in artist.get_data())
            ys.append(y[numpy.isfinite(y) & (y > 0)])
            (ts if artist.axes is self.axes[0] else ns).append(float(x.max()) if x.size else 1.0)
        y = numpy.concatenate(ys) if ys else numpy.array([1.0])
        if y.size:
            for ax in self.axes:
                ax.set_ylim(float(y.min()) / 2.0, float(y.max()) * 2.0)
        self.axes[0].set_xlim(0.0, 1.05 * max(ts))
        self.axes[1].set_xlim(0.8, 1.3 * max(ns))
        handles = [a for artists in self.artists.values() for a in artists if a.axes is self.axes[0] and not a.get_label().startswith("_")]
        self.axes[0].legend(handles=handles, fontsize=7, loc="upper right")


def plot_optimizer_traces(runs: OptimizerRuns, shipped: OptimizerRuns | None = None, axes=None):
    """Every evaluation of each optimizer on the beat, against wall time and against the evaluation count (a Figure).

    Annealing: every candidate (grey rejected, coloured accepted); IPOPT:
    each evaluation of the E it minimizes (the smooth one unless its
    sharpness is None; hollow: a value alone, linked: with its gradient,
    one per iteration); lines: the best so far; stars: the exact E (§5.1)
    each optimizer's result is judged by. ``shipped`` runs are drawn faded
    behind ``runs``.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        axes = plt.subplots(1, 2, figsize=(13.0, 4.4), layout="constrained", sharey=True)[1]
    panel = _TracesPanel(*axes)
    if shipped is not None:
        panel.draw(shipped, faded=True)
    panel.draw(runs)
    axes[0].figure.suptitle(f"{runs.bird}, {runs.scenario}, first beat: every optimizer from the same start (E = {runs.value_start:.4g})", fontsize=10)
    return axes[0].figure


def _merged(parts: list) -> OptimizerRuns:
    first = parts[0]
    results, setup = {}, {}
    for p in parts:
        results.update(p.results)
        setup.update(p.setup_seconds)
    return dataclasses.replace(first, results=results, setup_seconds=setup)


def _runs_html(runs: OptimizerRuns, title: str) -> str:
    i_T = runs.names.index("uT")
    rows = "".join(
        f"<tr><td>{name}</td><td><b>{r.value:.4g}</b></td><td>{r.history.wall_times[-1] if len(r.history) else 0.0:.1f}</td>"
        f"<td>{runs.setup_seconds.get(name, 0.0):.1f}</td><td>{len(r.history)}</td><td>{r.evaluations}</td><td>{r.gradient_evaluations}</td>"
        f"<td>{r.x[i_T] * 1000:.0f}{' (' + runs.at_bound(name) + ' bound)' if runs.at_bound(name) else ''}</td><td>{r.status}</td></tr>"
        for name, r in runs.results.items()
    )
    return (
        f"<b>{title}</b> (E of the start {runs.value_start:.4g}; {runs.settings.get('mode', '')}; {runs.note})"
        "<table style='font-size:90%'><tr><th>optimizer</th><th>exact E</th><th>wall time (s)</th><th>setup (s)</th>"
        f"<th>candidates judged</th><th>simulations</th><th>with gradient</th><th>u_T (ms)</th><th>status</th></tr>{rows}</table>"
    )


def explore_optimizers(problem, shipped: OptimizerRuns | None = None, iterations: int | None = None, ipopt_iterations: int | None = None, mode: str | None = None):
    """Annealing against IPOPT on one beat, from the same start, behind a button (lesson 11).

    ``shipped`` (:func:`load_runs`) is drawn faded for reference. The
    controls set annealing's iterations, IPOPT's iterations and the
    sharpness of the smooth E it minimizes, and which optimizers run;
    *run* runs them one after the other (:func:`run_optimizers`) and draws
    every evaluation against wall time and against the evaluation count
    (:func:`plot_optimizer_traces`). The readout tabulates the results.

    Under ``WORKBENCH_FAST=1`` the defaults are 20 annealing iterations, 2
    IPOPT iterations in one pass, and CasADi's interpreter for the gradient
    (``mode="interpreted"``): compiling the gradient library takes about 40 s
    per bird the first time. Otherwise 1000, 30 and ``"auto"``.

    Returns
    -------
    WidgetAppBox
        ``.controls``; ``.run()`` runs from code and returns the
        :class:`OptimizerRuns` (also ``.runs``).
    """
    import ipywidgets as widgets

    from workbench.optimize import OPTIMIZERS
    from workbench.viz.apps import WidgetAppBox, app_figure

    fast = fast_mode()
    iterations = (20 if fast else 1000) if iterations is None else int(iterations)
    ipopt_iterations = (2 if fast else 30) if ipopt_iterations is None else int(ipopt_iterations)
    mode = ("interpreted" if fast else "auto") if mode is None else mode
    passes = 1 if fast else 2
    fig = app_figure((13.5, 4.8))
    ax_time = fig.add_subplot(1, 2, 1)
    ax_count = fig.add_subplot(1, 2, 2, sharey=ax_time)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.88, wspace=0.12)
    panel = _TracesPanel(ax_time, ax_count)
    if shipped is not None:
        panel.draw(shipped, faded=True)
    fig.suptitle(f"{problem.bird.name}, {problem.scenario.name}, first beat: every optimizer from the same start", fontsize=10)
    style = {"description_width": "initial"}
    controls = {
        "iterations": widgets.IntSlider(value=iterations, min=10, max=2000, step=10, description="annealing iterations", continuous_update=False, style=style),
        "ipopt_iterations": widgets.IntSlider(value=ipopt_iterations, min=1, max=100, description="IPOPT iterations", continuous_update=False, style=style),
        "sharpness": widgets.FloatLogSlider(value=20.0, base=10, min=0, max=3, step=0.1, description="IPOPT's sharpness k", readout_format=".3g", continuous_update=False, style=style),
        **{name: widgets.Checkbox(value=name in ("anneal", "ipopt"), description=name, indent=False, layout={"width": "90px"}) for name in OPTIMIZERS},
        "run": widgets.Button(description="run", button_style="primary", icon="play", tooltip="run the chosen optimizers from the start beat"),
    }
    rows = [
        widgets.HBox([controls["iterations"], controls["ipopt_iterations"], controls["sharpness"]]),
        widgets.HBox([*(controls[n] for n in OPTIMIZERS), controls["run"]]),
    ]

    def update(app):
        runs = app.runs if app.runs is not None else shipped
        if runs is not None:
            app.readout.value = _runs_html(runs, "this run" if app.runs is not None else "shipped runs (press run for your own)")
        else:
            app.readout.value = "Press <i>run</i>."

    app = WidgetAppBox(fig, controls, update, rows)
    app.runs, app.problem = None, problem

    def run(_=None):
        names = [n for n in OPTIMIZERS if controls[n].value]
        if not names:
            app.status.value = "<p style='color:#b00020'>Tick at least one optimizer.</p>"
            return None
        controls["run"].disabled = True
        parts = []
        started = time.perf_counter()

        def progress(name, k, value, best):
            if k % 10 == 0:
                app.readout.value = f"{name}: evaluation {k}, best E {best:.4g} ({time.perf_counter() - started:.0f} s)"

        try:
            for name in names:
                app.readout.value = f"{name}: starting (building its libraries first)…" if name != "anneal" else "anneal: starting…"
                parts.append(run_optimizers(
                    problem, [name], iterations=controls["iterations"].value, ipopt_iterations=controls["ipopt_iterations"].value,
                    sharpness=float(controls["sharpness"].value), passes=passes, mode=mode, callback=progress,
                ))  # fmt: skip
                app.runs = _merged(parts)
                panel.draw(app.runs)
                app.refresh()
        finally:
            controls["run"].disabled = False
        return app.runs

    controls["run"].on_click(run)
    app.run = run
    app.refresh()
    return app


# =====================================================================================
# Single against multiple shooting on a small problem: a pendulum swung up (lesson 11)
# =====================================================================================

#: The pendulum of :func:`swing_up`: g / l (1/s²) and the damping b (1/s); m l² = 1 kg m², so the torque is an angular acceleration.
PENDULUM = {"g_over_l": 9.81, "damping": 0.1}


def _pendulum_rhs(x, u):
    import casadi as ca

    return ca.vertcat(x[1], -PENDULUM["g_over_l"] * ca.sin(x[0]) - PENDULUM["damping"] * x[1] + u)


def _rk4(x, u, h, substeps):
    for _ in range(substeps):
        k1 = _pendulum_rhs(x, u)
        k2 = _pendulum_rhs(x + 0.5 * h / substeps * k1, u)
        k3 = _pendulum_rhs(x + 0.5 * h / substeps * k2, u)
        k4 = _pendulum_rhs(x + h / substeps * k3, u)
        x = x + h / substeps / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


class _Iterates(IterationCallback):
    """Keeps IPOPT's iterate, objective and constraints, and the wall time, at every iteration."""

    def __init__(self, n_x, n_g):
        self.x, self.f, self.g, self.times = [], [], [], []
        self.started = time.perf_counter()
        super().__init__("iterates", n_x, n_g)

    def on_iteration(self, x, f, g):
        self.x.append(numpy.array(x, dtype=float).reshape(-1))
        self.f.append(f)
        self.g.append(numpy.array(g, dtype=float).reshape(-1))
        self.times.append(time.perf_counter() - self.started)


@dataclasses.dataclass(frozen=True, eq=False)
class ShootingRun:
    """A pendulum swung up by IPOPT with single or multiple shooting, every iterate kept (:func:`swing_up`).

    The controls are piecewise constant on ``intervals`` intervals of the
    horizon; ``segments`` pieces are integrated, each from its own knot (the
    first from the hanging start); ``segments == 1`` is single shooting.
    """

    segments: int
    intervals: int
    duration: float
    torque_limit: float
    controls: list  #: (intervals,) per iteration, N m
    knots: list  #: (segments + 1, 2) per iteration: the knot states (θ, ω), the start and the target included
    objective: numpy.ndarray  #: h Σ u² per iteration
    defects: numpy.ndarray  #: per iteration: the largest continuity defect (the end's miss of the target for single shooting)
    wall_times: numpy.ndarray  #: s since IPOPT started, per iteration
    status: str
    _pieces: object = dataclasses.field(repr=False, default=None)

    @property
    def method(self) -> str:
        return "single shooting" if self.segments == 1 else f"multiple shooting, {self.segments} segments"

    @property
    def iterations(self) -> int:
        return len(self.objective) - 1

    @property
    def converged(self) -> bool:
        return self.status == "Solve_Succeeded"

    def pieces(self, iteration: int):
        """Each segment at iterate ``iteration`` integrated from its knot: a list of ``(t (m,), θ (m,), ω (m,))``."""
        k = int(numpy.clip(iteration, 0, len(self.controls) - 1))
        return self._pieces(self.controls[k], self.knots[k])


def swing_up(segments: int = 1, intervals: int = 40, duration: float = 3.0, torque_limit: float = 8.0, max_iter: int = 300) -> ShootingRun:
    """Swing a damped pendulum from hanging to upright at rest in ``duration`` with the least ``∫ u² dt``: IPOPT, shooting.

    ``θ'' = -(g/l) sin θ - b θ' + u`` (:data:`PENDULUM`), ``|u| ≤ torque_limit``,
    ``u`` piecewise constant on ``intervals`` intervals, each integrated by
    4 steps of RK4. Single shooting (``segments = 1``): the controls are the
    only variables and the whole rollout is inside the end constraint
    ``x(T) = (π, 0)``. Multiple shooting: the states at ``segments - 1``
    knots become variables too, started on the straight line from hanging to
    upright; each segment is integrated from its own knot, and the
    continuity constraints ``x(end of segment j) = knot j+1`` (the defects)
    must close. IPOPT's iterates are recorded by an ``iteration_callback``.
    """
    import casadi as ca

    if isinstance(segments, bool) or int(segments) != segments or not 1 <= segments <= intervals or intervals % segments:
        raise ParameterError("segments", segments, f"a divisor of intervals = {intervals} (1: single shooting)")
    if not (duration > 0 and torque_limit > 0):
        raise ParameterError("duration, torque_limit", (duration, torque_limit), "positive numbers (s, N m)")
    segments, intervals = int(segments), int(intervals)
    h, per = duration / intervals, intervals // segments
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    step = ca.Function("step", [x, u], [_rk4(x, u, h, 4)])
    fine = ca.Function("fine", [x, u], [_rk4(x, u, h / 4, 1)])  # a quarter interval, for drawing
    start, target = numpy.array([0.0, 0.0]), numpy.array([numpy.pi, 0.0])
    U = ca.SX.sym("U", intervals)
    S = ca.SX.sym("S", 2 * (segments - 1))
    knots = [ca.DM(start)] + [S[2 * j : 2 * j + 2] for j in range(segments - 1)] + [ca.DM(target)]
    defects = []
    for j in range(segments):
        xj = knots[j]
        for i in range(per):
            xj = step(xj, U[j * per + i])
        defects.append(xj - knots[j + 1])
    w, g = ca.vertcat(U, S), ca.vertcat(*defects)
    recorder = _Iterates(w.numel(), g.numel())
    options = {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": int(max_iter)}, "print_time": False, "iteration_callback": recorder}
    solver = ca.nlpsol("swing_up", "ipopt", {"x": w, "f": h * ca.sumsqr(U), "g": g}, options)
    fractions = numpy.linspace(0.0, 1.0, segments + 1)[1:-1]
    guess = numpy.concatenate([numpy.zeros(intervals)] + [[numpy.pi * a, numpy.pi / duration] for a in fractions])
    inf = numpy.full(2 * (segments - 1), numpy.inf)
    solver(x0=guess, lbx=numpy.concatenate([numpy.full(intervals, -torque_limit), -inf]), ubx=numpy.concatenate([numpy.full(intervals, torque_limit), inf]), lbg=0.0, ubg=0.0)
    status = str(solver.stats()["return_status"])

    def pieces(controls, knot_states):
        out = []
        for j in range(segments):
            xs, ts = [knot_states[j]], [j * per * h]
            xj = ca.DM(knot_states[j])
            for i in range(per):
                for _ in range(4):
                    xj = fine(xj, controls[j * per + i])
                    xs.append(numpy.array(xj, dtype=float).reshape(-1))
                    ts.append(ts[-1] + h / 4)
            xs = numpy.array(xs)
            out.append((numpy.array(ts), xs[:, 0], xs[:, 1]))
        return out

    controls = [v[:intervals] for v in recorder.x]
    knot_states = [numpy.vstack([start, v[intervals:].reshape(-1, 2), target]) for v in recorder.x]
    worst = numpy.array([float(numpy.max(numpy.abs(gv))) for gv in recorder.g])
    return ShootingRun(segments, intervals, float(duration), float(torque_limit), controls, knot_states, numpy.array(recorder.f), worst, numpy.array(recorder.times), status, pieces)


_SHOOTING_COLOURS = ("tab:blue", "tab:orange")


def explore_shooting(intervals: int = 40, duration: float = 3.0, segments: int = 8, torque_limit: float = 8.0):
    """Single against multiple shooting, iterate by iterate, on a pendulum swung up (:func:`swing_up`; lesson 11).

    The *iteration* slider steps through IPOPT's iterates of both methods
    (each recorded once; the slider only redraws): top, the pendulum's angle
    over the horizon at that iterate (multiple shooting: every segment from
    its own knot, the gaps between them are the continuity defects); bottom,
    the largest defect (single shooting: the end's miss of the target) and
    the objective against the iteration. *segments* and *torque limit*
    solve both again (a fraction of a second).

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``iteration``, ``segments``, ``torque_limit``; ``.runs`` (single, multiple).
    """
    import ipywidgets as widgets

    from workbench.viz.apps import WidgetAppBox, app_figure

    fig = app_figure((13.5, 6.0))
    grid = fig.add_gridspec(2, 2, left=0.06, right=0.98, bottom=0.09, top=0.92, wspace=0.18, hspace=0.45)
    ax_ss, ax_ms = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    ax_d, ax_f = fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])
    for ax in (ax_ss, ax_ms):
        ax.set_xlim(0, duration)
        ax.set_ylim(-1.5, 4.5)
        ax.plot([0, duration], [numpy.pi, numpy.pi], ":", color="0.5", lw=0.8)
        ax.plot([duration], [numpy.pi], "*", color="k", ms=11, label="target: upright at rest")
        ax.plot([0], [0], "s", color="k", ms=6, label="start: hanging")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("θ (rad)")
        ax.grid(alpha=0.3)
    (ss_line,) = ax_ss.plot([], [], color=_SHOOTING_COLOURS[0], lw=1.6)
    ss_title = ax_ss.set_title("", fontsize=9)
    ms_title = ax_ms.set_title("", fontsize=9)
    ax_ss.legend(fontsize=7, loc="upper left")
    for ax, label in ((ax_d, "largest defect (rad, rad/s)"), (ax_f, "objective ∫u² dt")):
        ax.set_yscale("log")
        ax.set_xlabel("IPOPT iteration")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    ax_d.set_title("what is left to close: single shooting's end miss, multiple shooting's largest gap", fontsize=9)
    ax_f.set_title("the objective at each iterate", fontsize=9)
    state = {"ms_lines": [], "ms_knots": None, "history": []}
    cursors = [ax.axvline(0, color="tab:red", lw=1.0) for ax in (ax_d, ax_f)]
    options = [n for n in range(2, intervals + 1) if intervals % n == 0]
    style = {"description_width": "initial"}
    controls = {
        "iteration": widgets.IntSlider(value=0, min=0, max=1, description="iteration", continuous_update=True, style=style),
        "segments": widgets.Dropdown(options=options, value=segments if segments in options else options[-1], description="segments", layout={"width": "160px"}),
        "torque_limit": widgets.FloatSlider(value=torque_limit, min=2.0, max=12.0, step=0.5, description="torque limit (N m)", continuous_update=False, style=style),
    }

    def solve(app):
        runs = (swing_up(1, intervals, duration, controls["torque_limit"].value), swing_up(controls["segments"].value, intervals, duration, controls["torque_limit"].value))
        for line in state["history"] + state["ms_lines"]:
            line.remove()
        if state["ms_knots"] is not None:
            state["ms_knots"].remove()
        state["history"] = []
        for run, colour in zip(runs, _SHOOTING_COLOURS):
            k = numpy.arange(run.iterations + 1)
            state["history"] += ax_d.plot(k, numpy.maximum(run.defects, 1e-16), "o-", ms=3, color=colour, label=f"{run.method}: {run.iterations} iterations, {run.status}")
            state["history"] += ax_f.plot(k, numpy.maximum(run.objective, 1e-6), "o-", ms=3, color=colour, label=run.method)
        ax_d.legend(fontsize=7, loc="upper right")
        top = max(r.iterations for r in runs)
        for ax in (ax_d, ax_f):
            ax.set_xlim(-0.5, top + 0.5)
        defects = numpy.concatenate([r.defects for r in runs])
        ax_d.set_ylim(max(float(defects[defects > 0].min()) / 3, 1e-12), float(defects.max()) * 3)
        objective = numpy.concatenate([r.objective for r in runs])
        ax_f.set_ylim(max(float(objective[objective > 0].min()) / 3, 1e-3), float(objective.max()) * 3)
        state["ms_lines"] = [ax_ms.plot([], [], color=("tab:orange" if j % 2 == 0 else "tab:brown"), lw=1.6)[0] for j in range(runs[1].segments)]
        (state["ms_knots"],) = ax_ms.plot([], [], "o", ms=4, color="k", zorder=5)
        controls["iteration"].max = top
        app.runs = runs
        app.set_moving([ss_line, *state["ms_lines"], state["ms_knots"], *cursors, ss_title, ms_title])
        app.invalidate()

    def update(app):
        if app.runs is None:
            solve(app)
        k = int(controls["iteration"].value)
        single, multiple = app.runs
        (t, theta, _), = single.pieces(k)
        ss_line.set_data(t, theta)
        for line, (t, theta, _) in zip(state["ms_lines"], multiple.pieces(k)):
            line.set_data(t, theta)
        knots = multiple.knots[min(k, multiple.iterations)]
        state["ms_knots"].set_data(numpy.linspace(0, duration, multiple.segments + 1)[1:-1], knots[1:-1, 0])
        for cursor in cursors:
            cursor.set_xdata([k, k])
        ks, km = min(k, single.iterations), min(k, multiple.iterations)
        ss_title.set_text(f"single shooting, iterate {ks}: end misses the target by {single.defects[ks]:.2g}")
        ms_title.set_text(f"{multiple.method}, iterate {km}: largest gap {multiple.defects[km]:.2g}")
        app.readout.value = (
            f"iterate {k}: ∫u² dt = {single.objective[ks]:.4g} (single shooting), {multiple.objective[km]:.4g} (multiple). "
            f"IPOPT stopped after {single.iterations} iterations in {single.wall_times[-1]:.2f} s with single shooting ({single.status}), "
            f"after {multiple.iterations} in {multiple.wall_times[-1]:.2f} s with multiple shooting ({multiple.status})."
        )

    app = WidgetAppBox(fig, controls, update, [widgets.HBox(list(controls.values()))])
    app.runs = None

    def resolve(_=None):
        solve(app)
        with app.hold():
            controls["iteration"].value = 0

    controls["iteration"].observe(app.refresh, names="value")
    for name in ("segments", "torque_limit"):
        controls[name].observe(resolve, names="value")
    app.refresh()
    return app


# =====================================================================================
# The trim beat: a periodic cruise beat beside an annealed one (lesson 11)
# =====================================================================================

#: Version of ``eagle-trim.npz`` (``scripts/make_lesson11_data.py trim``). 2: beat-relative times, each beat's duration.
TRIM_FORMAT = 2


@dataclasses.dataclass(frozen=True, eq=False)
class TrimData:
    """A periodic trim beat beside an annealed cruise beat, as shipped (:func:`load_trim`).

    ``summary`` is :meth:`workbench.optimize.periodic.TrimBeat.summary`,
    ``comparison`` :func:`workbench.optimize.periodic.compare_with_annealed`
    (the same measures for both beats), ``trajectories`` both beats over
    one wingbeat (label -> Trajectory: the trim beat's periodic flight, the
    annealed beat where the synthesis flew it, its saved samples from just
    before its start to just after its end), their times counted from each
    beat's start, ``durations`` each beat's duration (label -> s),
    ``history`` IPOPT's objective at every iteration with its wall time.
    """

    summary: dict
    comparison: dict
    trajectories: dict
    durations: dict
    history: tuple
    note: str

    def table(self) -> list:
        """Rows ``(measure, trim, annealed)`` of the comparison, as numbers (NaN where one side has none)."""
        c, t, a = self.comparison, self.comparison["trim"], self.comparison["annealed"]
        nan = math.nan
        return [
            ("frequency (Hz)", t["frequency_hz"], a["frequency_hz"]),
            ("E of §5.1, flown as the cruise path's first beat", t["first_beat"]["E"], a["first_beat"]["E"]),
            ("E where the synthesis judged it", nan, a["in_flight"]["E"]),
            ("mean positive joint power (W/kg), in its own flight", t["periodic"]["power_w_per_kg"], a["in_flight"]["power_w_per_kg"]),
            ("mean positive joint power (W/kg), as the first beat", t["first_beat"]["power_w_per_kg"], a["first_beat"]["power_w_per_kg"]),
            ("lift / weight, in its own flight", t["periodic"]["lift_to_weight"], a["in_flight"]["lift_to_weight"]),
            ("lift / weight, as the first beat", t["first_beat"]["lift_to_weight"], a["first_beat"]["lift_to_weight"]),
            ("lift / weight, held level in the stream", t["tethered_lift_to_weight"], a["tethered_lift_to_weight"]),
            ("Pennycuick 1996 (Hz)", c["pennycuick_1996_hz"], c["pennycuick_1996_hz"]),
        ]

    def weighted_terms(self, weights) -> dict:
        """Each beat's ``w_i E_i`` of §5.1 flown as the cruise path's first beat: ``{"trim": {"E_p": ...}, "annealed": {...}}``.

        ``weights``: the bird's :class:`workbench.birds.ObjectiveWeights`
        (``sim.bird.weights``); the six add up to the comparison's E.
        """
        from workbench.objective import TERMS

        factors = {term: float(getattr(weights, "w_" + term[2:])) for term in TERMS}
        return {side: {term: factors[term] * float(self.comparison[side]["first_beat"][term]) for term in TERMS} for side in ("trim", "annealed")}

    def text(self) -> str:
        """The comparison as aligned text lines, with how the trim beat was found."""
        s = self.summary
        head = (
            f"{s['bird']}: trim beat (least {s['objective']}, {s['speed_m_per_s']:.1f} m/s, {s['steps']} steps in {s['knots']} shooting intervals): "
            f"IPOPT {s['ipopt_status']} after {s['iterations']} iterations, {s['wall_time_s'] / 60:.1f} min; "
            f"periodicity defect {s['periodicity_defect']:.1e}, continuity defect {s['continuity_defect']:.1e}"
        )
        rows = [f"{'':52s} {'trim':>10s} {'annealed':>10s}"] + [f"{name:52s} {t:10.4g} {a:10.4g}" for name, t, a in self.table()]
        return "\n".join([head, f"beside: {self.comparison['flight']} beat {self.comparison['annealed_beat']}", *rows, f"({self.note})"])


def load_trim(path) -> TrimData:
    """The trim beat and its comparison that ``scripts/make_lesson11_data.py trim`` wrote (``.npz``).

    The file holds ``format_version``, ``note``, ``summary`` and
    ``comparison`` (JSON strings), ``names`` (the state's names),
    ``trim_times`` / ``trim_states`` / ``trim_duration`` and
    ``annealed_times`` / ``annealed_states`` / ``annealed_duration`` (one
    beat each, times from the beat's start, s), ``annealed_start`` (the
    annealed beat's start in its flight, s), ``annealed_label``, and IPOPT's
    ``history_values`` / ``history_wall_times``.
    """
    from workbench.simulate import Trajectory

    path = Path(path)
    try:
        data = numpy.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise ParameterError("path", str(path), f"an .npz written by scripts/make_lesson11_data.py trim ({e})") from None
    with data:
        version = int(data["format_version"]) if "format_version" in data else None
        if version != TRIM_FORMAT:
            raise ParameterError(f"{path}: format_version", version, f"{TRIM_FORMAT}")
        names = tuple(str(n) for n in data["names"])
        summary, comparison = json.loads(str(data["summary"])), json.loads(str(data["comparison"]))

        def trajectory(prefix):
            times, states = numpy.asarray(data[f"{prefix}_times"], dtype=float), numpy.asarray(data[f"{prefix}_states"], dtype=float)
            return Trajectory(times, states, names, numpy.zeros((len(times) - 1, 3)))

        labels = {"trim": f"trim: periodic, least {summary['objective']}", "annealed": str(data["annealed_label"])}
        trajectories = {label: trajectory(prefix) for prefix, label in labels.items()}
        durations = {label: float(data[f"{prefix}_duration"]) for prefix, label in labels.items()}
        history = (numpy.asarray(data["history_values"], dtype=float), numpy.asarray(data["history_wall_times"], dtype=float))
        return TrimData(summary, comparison, trajectories, durations, history, str(data["note"]))


_TRIM_COLOURS = ("tab:green", "tab:blue")


def _beat_fraction(trajectory, duration=None):
    """Each sample's fraction of its beat: ``t / duration`` (times from the beat's start), or over the trajectory's span."""
    t = numpy.asarray(trajectory.times, dtype=float)
    return t / duration if duration is not None else (t - t[0]) / (t[-1] - t[0])


#: What the trim's history panel is labelled with, per objective (periodic.OBJECTIVES).
_OBJECTIVE_LABELS = {"torque": "mean Σ τ² (N² m²)", "work": "mean Σ |τ q̇| (W)"}


def plot_trim_comparison(data: TrimData):
    """The trim beat beside the annealed cruise beat: frequency, power, lift/weight, E, the wing's joints over the beat (a Figure)."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13.5, 6.6), layout="constrained")
    grid = fig.add_gridspec(2, 4)
    c = data.comparison
    t, a = c["trim"], c["annealed"]
    labels = list(data.trajectories)

    def bars(ax, title, groups, log=False):
        x = numpy.arange(len(groups))
        for j, (side, colour) in enumerate(zip(("trim", "annealed"), _TRIM_COLOURS)):
            values = [g[1 + j] for g in groups]
            ax.bar(x + (j - 0.5) * 0.38, values, width=0.38, color=colour, label=side, log=log)
        ax.set_xticks(x, [g[0] for g in groups], fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, axis="y")

    ax = fig.add_subplot(grid[0, 0])
    bars(ax, "wingbeat frequency (Hz)", [("beat", t["frequency_hz"], a["frequency_hz"])])
    ax.axhline(c["pennycuick_1996_hz"], color="k", ls="--", lw=1.0, label="Pennycuick 1996")
    ax.axhline(c["reference_frequency_hz"], color="0.5", ls=":", lw=1.0, label="bird file's reference")
    ax.set_ylim(0.0, 1.6 * max(t["frequency_hz"], a["frequency_hz"], c["pennycuick_1996_hz"]))  # room for the legend above the bars
    ax.legend(fontsize=7, loc="upper center", ncol=2)
    bars(fig.add_subplot(grid[0, 1]), "mean positive joint power (W/kg)",
         [("own flight", t["periodic"]["power_w_per_kg"], a["in_flight"]["power_w_per_kg"]), ("first beat", t["first_beat"]["power_w_per_kg"], a["first_beat"]["power_w_per_kg"])])  # fmt: skip
    ax = fig.add_subplot(grid[0, 2])
    bars(ax, "lift / weight",
         [("own flight", t["periodic"]["lift_to_weight"], a["in_flight"]["lift_to_weight"]), ("first beat", t["first_beat"]["lift_to_weight"], a["first_beat"]["lift_to_weight"]),
          ("held level", t["tethered_lift_to_weight"], a["tethered_lift_to_weight"])])  # fmt: skip
    ax.axhline(1.0, color="k", lw=0.8)
    ax = fig.add_subplot(grid[0, 3])
    bars(ax, "E of §5.1 as the cruise path's first beat", [("E", t["first_beat"]["E"], a["first_beat"]["E"])], log=True)
    ax.legend(fontsize=7, loc="upper right")
    for k, (dof, name) in enumerate(_ANGLES[:3]):
        ax = fig.add_subplot(grid[1, k])
        for (label, traj), colour in zip(data.trajectories.items(), _TRIM_COLOURS):
            ax.plot(_beat_fraction(traj, data.durations[label]), numpy.degrees(traj[dof]), color=colour, lw=1.5, label=label)
        ax.set_xlabel("fraction of the beat (from mid-upstroke)")
        ax.set_ylabel(f"left {name} (deg)")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, loc="best")
    ax = fig.add_subplot(grid[1, 3])
    values, times = data.history
    ax.semilogy(numpy.arange(values.size), numpy.abs(values), color=_TRIM_COLOURS[0], lw=1.2)
    ax.set_xlabel("IPOPT iteration")
    ax.set_ylabel(_OBJECTIVE_LABELS.get(data.summary["objective"], data.summary["objective"]))
    ax.set_title(f"the trim solve: {times[-1] / 60 if times.size else 0:.1f} min", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"{c['bird']}: the periodic trim beat against {labels[1]}", fontsize=10)
    return fig


def _beat_durations(trajectories: dict, durations: dict | None) -> dict:
    """``durations`` checked against ``trajectories`` (label -> positive s), or each trajectory's span."""
    if durations is None:
        return {label: float(traj.times[-1] - traj.times[0]) for label, traj in trajectories.items()}

    def positive(label):
        try:
            return float(durations[label]) > 0.0
        except (KeyError, TypeError, ValueError):
            return False

    missing = [label for label in trajectories if not positive(label)]
    if missing:
        raise ParameterError("durations", missing, "a positive duration (s) for every trajectory's label")
    return {label: float(durations[label]) for label in trajectories}


def animate_beats(sim, trajectories: dict, frames: int = 24, interval_ms: float | None = None, dpi: int = 72, durations: dict | None = None):
    """Beats side by side over one wingbeat, each in a frame that moves with its trunk (a FuncAnimation).

    ``trajectories`` maps a label to a one-beat Trajectory; frame ``i``
    shows every beat at the same fraction ``i / (frames - 1)`` of its own
    duration (each from mid-upstroke, §4.3), with its wing tips' paths (Fig. 9).
    ``durations`` (label -> s, e.g. :attr:`TrimData.durations`): each beat's
    duration, its trajectory's times then counted from the beat's start;
    default each trajectory's first to last time.
    Show it with ``IPython.display.HTML(anim.to_jshtml())``.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from workbench.viz.flight import BirdPosePanel, wing_tip_paths

    if isinstance(frames, bool) or not isinstance(frames, (int, numpy.integer)) or frames < 2:
        raise ParameterError("frames", frames, "an integer of at least 2")
    if not trajectories:
        raise ParameterError("trajectories", trajectories, "a mapping of labels to one-beat Trajectories")
    given = durations is not None
    durations = _beat_durations(trajectories, durations)
    n = len(trajectories)
    fig = Figure(figsize=(5.2 * n, 5.0), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    extent = 0.6 * float(sim.bird.reference.span)
    panels = []
    for k, (label, traj) in enumerate(trajectories.items()):
        panel = BirdPosePanel(fig.add_subplot(1, n, k + 1, projection="3d"), extent)
        panel.set_tip_paths(wing_tip_paths(sim, traj))
        panels.append((label, traj, panel, _beat_fraction(traj, float(durations[label]) if given else None), float(durations[label])))
    fractions = numpy.linspace(0.0, 1.0, int(frames))
    if interval_ms is None:
        interval_ms = 10 * 1000.0 * max(float(d) for d in durations.values()) / (frames - 1)  # ten times slower than the slower beat

    def draw(i):
        artists = []
        for label, traj, panel, fraction, duration in panels:
            k = int(numpy.argmin(numpy.abs(fraction - fractions[i])))
            artists += panel.update(sim, traj, k)
            panel.ax.set_title(f"{label}\n{fractions[i]:.0%} of its beat ({1.0 / duration:.2f} Hz)", fontsize=9)
        return artists

    return FuncAnimation(fig, draw, frames=int(frames), interval=interval_ms)
