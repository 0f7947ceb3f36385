"""Figures of optimizers compared on the same wingbeats (:mod:`workbench.comparison`, ``workbench compare``).

:func:`plot_comparison`: for every beat, the best E found against the wall
time the optimizer had spent on that beat (one line per optimizer, log
scale); below, the flights' joint angles side by side, one panel per
optimizer, with the beats' boundaries.
"""

from __future__ import annotations

import numpy

from workbench.errors import ParameterError

__all__ = ["OPTIMIZER_COLOURS", "plot_comparison"]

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
