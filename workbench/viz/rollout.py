"""Plots of a rollout of several beats (matplotlib): the wing tips' paths (Figure 9) and the trunk's motion.

Each function takes a :class:`workbench.simulate.Trajectory` and returns a
matplotlib Figure; ``workbench simulate`` saves them as PNG files beside
:mod:`workbench.viz.flight`'s trunk path and joint tracking.
"""

from __future__ import annotations

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.viz.scene import TRAIL_COLORS  # cheap: the scene imports pyvista only when it draws

__all__ = ["plot_wingtip_paths", "plot_trunk_motion"]

_TIP_COLORS = {key: TRAIL_COLORS[key] for key in ("wingtip_left", "wingtip_right")}


def _figure(rows, cols, size):
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, layout="constrained")
    return figure, axes


def _check(trajectory):
    for name in ("times", "states"):
        if not hasattr(trajectory, name):
            raise ParameterError("trajectory", type(trajectory).__name__, "a workbench.simulate.Trajectory")
    if len(trajectory.times) < 2:
        raise ParameterError("trajectory.times", len(trajectory.times), "at least two states to plot")


def plot_wingtip_paths(trajectory, tips, title: str = "Wing-tip and trunk paths"):
    """Side view (x–z) and top view (x–y), to scale, of the trunk's path and the wing tips' (Figure 9's coloured lines).

    Parameters
    ----------
    trajectory : Trajectory
    tips : dict
        :func:`workbench.viz.scene.wingtip_paths` of the same rollout.
    """
    _check(trajectory)
    if not isinstance(tips, dict) or not {"wingtip_left", "wingtip_right"} <= set(tips):
        raise ParameterError("tips", type(tips).__name__, "workbench.viz.scene.wingtip_paths(sim, trajectory) of the same rollout")
    p = trajectory.position
    figure, axes = _figure(2, 1, (8.0, 6.0))
    for ax, (j, label) in zip(axes[:, 0], ((2, "altitude z (m)"), (1, "lateral y (m)"))):
        for (key, color), width in zip(_TIP_COLORS.items(), (1.8, 0.8)):  # left wider: a symmetric beat's tips coincide side-on
            ax.plot(tips[key][:, 0], tips[key][:, j], color=color, lw=width, label=key.replace("_", " "))
        ax.plot(p[:, 0], p[:, j], color=TRAIL_COLORS["trunk"], lw=2, label="trunk")
        ax.plot(p[0, 0], p[0, j], "o", color=TRAIL_COLORS["trunk"], ms=5)
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title("side view")
    axes[1, 0].set_title("top view")
    axes[1, 0].set_xlabel("forward x (m)")
    axes[0, 0].legend(loc="best", fontsize=8)
    figure.suptitle(title)
    return figure


def plot_trunk_motion(trajectory, weight: float | None = None, title: str = "Trunk motion"):
    """Speed, pitch and the total aerodynamic force over time (the last over the weight, if given).

    Parameters
    ----------
    trajectory : Trajectory
    weight : float, optional
        The bird's weight (N); the force panel then shows ``F / weight``, so 1 on
        the vertical component is what level flight needs on average.
    """
    _check(trajectory)
    t = trajectory.times
    figure, axes = _figure(3, 1, (8.0, 7.0))
    speed = _numpy.linalg.norm(trajectory.velocity, axis=1)
    axes[0, 0].plot(t, speed, color="#303030")
    axes[0, 0].set_ylabel("speed (m/s)")
    pitch = _numpy.degrees(trajectory.euler[:, 1])
    axes[1, 0].plot(t, -pitch, color="#7a5634")  # euler pitch > 0 is nose down (ZYX); show nose up as positive
    axes[1, 0].set_ylabel("pitch, nose up (deg)")
    force = _numpy.asarray(trajectory.aero_force, dtype=float)
    scale = 1.0 if weight is None else float(weight)
    for i, (name, color) in enumerate((("forward x", "#1b9e77"), ("lateral y", "#7570b3"), ("vertical z", "#d95f02"))):
        axes[2, 0].plot(t[: len(force)], force[:, i] / scale, color=color, lw=0.8, label=name)
    if weight is not None:
        axes[2, 0].axhline(1.0, color="#d95f02", ls="--", lw=0.8, label="weight")
    axes[2, 0].set_ylabel("aero force / weight" if weight is not None else "aero force (N)")
    axes[2, 0].legend(loc="best", fontsize=8, ncols=4)
    axes[2, 0].set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    figure.suptitle(title)
    return figure
