"""Figures and a live app of one simulated wingbeat (§3, §4, §4.4; Table 1).

A :class:`workbench.simulate.Trajectory` of one beat, seen four ways:

* :func:`plot_trunk_path` -- the trunk's path, side view (x–z) and top view
  (x–y), downstroke and upstroke in their own colours.
* :func:`plot_joint_tracking` -- each controlled joint's angle against its PD
  target ``q*(t)`` (§3: ``τ = k1 (q* - q) + k2 (q̇* - q̇)``), the targets
  being those the simulator uses, :func:`workbench.wingbeat.targets`.
* :func:`plot_aero_forces` -- the aerodynamic force (§4.4) over the beat:
  the whole bird's lift and drag against its weight, then per link and
  per feather.
* :func:`shipped_cruise_beat` -- the first beat the synthesis chose in a
  shipped cruise flight, to set beside the bird's default beat.
* :func:`plot_bird_pose` and :func:`animate_wingbeat` -- the bird (bones and
  vane segments) at one instant, and as an animation over the beat, with
  the wing-tip paths of Figure 9.

Widget app: :func:`explore_wingbeat` -- a bird and one slider per Table 1
parameter of a symmetric beat; every change re-simulates the beat and
redraws the path, the tracking and the forces in place.

Lift and drag of the bird, a link, a feather
--------------------------------------------
§4.4 defines lift and drag per vane segment, relative to the air that
segment meets (which the flapping turns: on the downstroke a segment's lift
leans forward and gives thrust). The figures sum a feather's, a link's or
the whole bird's segment forces (world frame) and split the sum along two
directions of flight mechanics instead:

* **lift** = the component along world up (against gravity), the part that
  holds the bird up; its time average is compared with the weight ``m g``;
* **drag** = the component backward along the trunk's horizontal direction
  of flight (its velocity projected on the horizontal plane); negative drag
  is thrust.

The split is linear, so feathers add up to their link and links to the
bird. :class:`FlightForces` holds it; :func:`flight_forces` computes it
from a trajectory.

The app uses the simulator's fast path (:func:`flight_simulator`); under
``WORKBENCH_FAST=1`` (the lesson tests) it runs CasADi's interpreter on the
same traced step instead of compiling it first (a compile takes minutes
the first time; the numbers are equal to the last bit).
"""

from __future__ import annotations

import dataclasses
import html
import math
import time
from types import MappingProxyType
from typing import Mapping

import numpy

from workbench import wingbeat as wb
from workbench.errors import ParameterError, WorkbenchError
from workbench.viz.apps import fast_mode  # noqa: F401 -- lessons call flight.fast_mode()
from workbench.viz.apps import WidgetAppBox, app_figure, bird_names, set_span, slider
from workbench.viz.wingbeat import DOWNSTROKE_COLOR, dof_label, downstroke_interval

LIFT_COLOR = "tab:blue"
DRAG_COLOR = "tab:red"
WEIGHT_COLOR = "k"
SIMULATED_COLOR = "tab:blue"
TARGET_COLOR = "k"
DOWN_PATH_COLOR = "tab:blue"
UP_PATH_COLOR = "tab:orange"

#: Colour of each feather-carrying link (and of its feather row) in the force and pose figures.
LINK_COLORS = MappingProxyType({"hand": "tab:purple", "forearm_2": "tab:green", "tail_2": "tab:brown", "trunk": "0.4"})

#: What each feather-carrying link carries (§4: rows of flight feathers).
LINK_ROWS = MappingProxyType({"hand": "primaries", "forearm_2": "secondaries", "tail_2": "rectrices"})

#: DOFs shown by :func:`plot_joint_tracking` by default: the left wing's six joints and the tail bend.
DEFAULT_TRACKING_DOFS = (
    "shoulder_dihedral_left",
    "shoulder_sweep_left",
    "shoulder_twist_left",
    "elbow_bend_left",
    "forearm_twist_left",
    "wrist_bend_left",
    "tail_bend",
)

#: DOFs the app shows (fewer panels keep the redraw fast).
APP_TRACKING_DOFS = ("shoulder_dihedral_left", "shoulder_sweep_left", "elbow_bend_left")

#: Figure resolution of the app: a full redraw of its seven panels stays well under 0.5 s.
APP_DPI = 72

#: Legends to the right of their axes (the figures); the app puts the path's inside its top view.
OUTSIDE_LEGEND = MappingProxyType({"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 8, "frameon": False})
INSIDE_LEGEND = MappingProxyType({"loc": "lower right", "ncol": 2, "fontsize": 7, "framealpha": 0.8})

#: A sticky axis range (the app's) stays while the data fit inside and fill at least this share of it.
STICKY_FILL = 0.5

#: The issue's budget for one slider change of the app: re-simulate and redraw (s).
APP_BUDGET_S = 0.5


# --- checks ------------------------------------------------------------------------------


def _check_trajectory(trajectory):
    from workbench.simulate import Trajectory

    if not isinstance(trajectory, Trajectory):
        raise ParameterError("trajectory", type(trajectory).__name__, "a workbench.simulate.Trajectory (Simulator.simulate)")
    if len(trajectory.times) < 2:
        raise ParameterError("trajectory", f"<{len(trajectory.times)} states>", "a rollout of at least one step")
    return trajectory


def _check_simulator(sim):
    from workbench.simulate import Simulator

    if not isinstance(sim, Simulator):
        raise ParameterError("sim", type(sim).__name__, "a workbench.simulate.Simulator (workbench.simulate.build)")
    return sim


def _check_beat(beat):
    if beat is not None and not isinstance(beat, wb.WingbeatParams):
        raise ParameterError("beat", type(beat).__name__, "a WingbeatParams or None")
    return beat


def _check_dofs(dofs):
    dofs = tuple(dofs)
    if not dofs:
        raise ParameterError("dofs", dofs, f"one or more names of {wb.CONTROLLED_DOFS}")
    for dof in dofs:
        wb.joint_drive(dof)  # ParameterError naming the DOF
    return dofs


def _new_figure(nrows, ncols=1, figsize=(8.0, 5.0), **kwargs):
    """A new pyplot figure (so it shows inline in notebooks and with ``plt.show()``)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, layout="constrained", squeeze=False, **kwargs)
    return fig, list(axes.ravel())


def _fit_range(ax, *arrays, pad=0.08, axis="y", sticky=False):
    """Fit an axis range to the finite values of ``arrays``.

    A ``sticky`` range is kept while the values stay inside it and fill at
    least :data:`STICKY_FILL` of it, and is refitted with a wider margin when
    not: the app's axes, and so its ticks and labels, then rarely change and
    a slider move redraws only the data over a cached picture of the rest.
    """
    values = numpy.concatenate([numpy.ravel(numpy.asarray(a, dtype=float)) for a in arrays])
    values = values[numpy.isfinite(values)]
    lo, hi = (values.min(), values.max()) if values.size else (0.0, 1.0)
    get, set_ = (ax.get_ylim, ax.set_ylim) if axis == "y" else (ax.get_xlim, ax.set_xlim)
    if sticky:
        a, b = get()
        if a <= lo and hi <= b and hi - lo >= STICKY_FILL * (b - a):
            return
        pad += 0.12
    margin = pad * (hi - lo) if hi > lo else max(1.0, abs(hi)) * 0.1
    set_(lo - margin, hi + margin)


def _set_time_range(ax, start, end):
    """Set the x range to ``[start, end]`` unless it is that already (keeps a cached background valid)."""
    if tuple(ax.get_xlim()) != (start, end):
        ax.set_xlim(start, end)


def _stroke_masks(trajectory_times, beat, t0, dof="shoulder_dihedral_left"):
    """Boolean masks (downstroke, upstroke) of the times, by the g1 DOFs' downstroke (periodic in the beat)."""
    start, end = downstroke_interval(beat, dof)
    phase_t = numpy.mod(numpy.asarray(trajectory_times) - t0, float(beat.duration))
    down = (phase_t >= start) & (phase_t <= end)
    return down, ~down


def _shade_downstrokes(spans, beat, t0, t_end):
    """Move ``spans`` (one per beat) onto the g1 DOFs' downstrokes in ``[t0, t_end]``; hide them without a beat."""
    if beat is None:
        for span in spans:
            span.set_visible(False)
        return
    start, end = downstroke_interval(beat, "shoulder_dihedral_left")
    T = float(beat.duration)
    for k, span in enumerate(spans):
        a, b = t0 + k * T + start, t0 + k * T + end
        set_span(span, a, min(b, t_end), visible=a < t_end)


# --- trunk path ---------------------------------------------------------------------------


def nose_up_angle(trajectory):
    """The trunk's nose-up angle (n + 1,), rad: elevation of its x axis above the horizontal."""
    R = _check_trajectory(trajectory).rotation
    return numpy.arcsin(numpy.clip(R[:, 2, 0], -1.0, 1.0))


class TrunkPathPanel:
    """The trunk's path on two axes: side view (x forward, z up) and top view (x forward, y left)."""

    def __init__(self, ax_side, ax_top, legend=OUTSIDE_LEGEND, legend_in="side", sticky=False, numbers_in_titles=True):
        self.ax_side, self.ax_top, self.sticky = ax_side, ax_top, sticky
        self.numbers_in_titles = numbers_in_titles
        ax_side.set_title("side view (axes not to scale)", fontsize=9)
        ax_top.set_title("top view", fontsize=9)
        self.lines = {}
        for ax, name in ((ax_side, "side"), (ax_top, "top")):
            whole = ax.plot([], [], color="0.6", lw=1.0)[0]
            down = ax.plot([], [], color=DOWN_PATH_COLOR, lw=2.4, label="downstroke")[0]
            up = ax.plot([], [], color=UP_PATH_COLOR, lw=2.4, label="upstroke")[0]
            start = ax.plot([], [], "o", color="k", ms=5, label="start")[0]
            end = ax.plot([], [], "s", color="k", mfc="white", ms=5, label="end")[0]
            self.lines[name] = (whole, down, up, start, end)
            ax.grid(True, lw=0.4, alpha=0.6)
        ax_side.set_ylabel("height z (m)")
        ax_top.set_ylabel("sideways y (m, left +)")
        ax_top.set_xlabel("forward x (m)")
        (ax_top if legend_in == "top" else ax_side).legend(**legend)

    def update(self, trajectory, beat=None, t0=None):
        """Redraw for ``trajectory``; with ``beat``, colour its downstrokes and upstrokes."""
        p = trajectory.position
        t0 = trajectory.times[0] if t0 is None else t0
        if beat is not None:
            down, up = _stroke_masks(trajectory.times, beat, t0)
        else:
            down, up = numpy.zeros(len(p), bool), numpy.zeros(len(p), bool)
        for name, axis in (("side", 2), ("top", 1)):
            whole, down_line, up_line, start, end = self.lines[name]
            x, y = p[:, 0], p[:, axis]
            whole.set_data(x, y)
            # Each stroke's segment includes its neighbour's first point so the colours join.
            down_line.set_data(x, numpy.where(down | numpy.roll(down, 1), y, numpy.nan))
            up_line.set_data(x, numpy.where(up | numpy.roll(up, 1), y, numpy.nan))
            start.set_data([x[0]], [y[0]])
            end.set_data([x[-1]], [y[-1]])
            ax = self.ax_side if name == "side" else self.ax_top
            _fit_range(ax, x, pad=0.03, axis="x", sticky=self.sticky)
            # A straight path would zoom into rounding noise: show at least ±5 % of the distance flown.
            half = max(0.5 * numpy.ptp(y), 0.05 * numpy.ptp(x), 0.01)
            mid = 0.5 * (y.max() + y.min())
            _fit_range(ax, y, [mid - half, mid + half], pad=0.1, sticky=self.sticky)
        if self.numbers_in_titles:
            self.ax_side.set_title(f"side view (axes not to scale): {path_summary(trajectory)}", fontsize=9)
            self.ax_top.set_title(f"top view: sideways drift {p[-1, 1] - p[0, 1]:+.2g} m", fontsize=9)

    def artists(self):
        """What :meth:`update` changes but the axes ranges, in drawing order."""
        titles = [self.ax_side.title, self.ax_top.title] if self.numbers_in_titles else []
        return [*(line for lines in self.lines.values() for line in lines), *titles]


def path_summary(trajectory, sep="\n") -> str:
    """Height change, speed and the trunk's nose-up angle over a rollout, as text."""
    p = trajectory.position
    speed = numpy.linalg.norm(trajectory.velocity, axis=1)
    pitch = numpy.degrees(nose_up_angle(trajectory))
    return (
        f"height {p[-1, 2] - p[0, 2]:+.3f} m, speed {speed[0]:.2f} → {speed[-1]:.2f} m/s{sep}"
        f"trunk nose up {pitch[0]:+.0f}° → {pitch[-1]:+.0f}° (between {pitch.min():+.0f}° and {pitch.max():+.0f}°)"
    )


def plot_trunk_path(trajectory, beat=None, axes=None):
    """The trunk's path over a rollout: side view (x–z) and top view (x–y) (§3).

    The trunk's position is the state's ``q_p`` (its centre of mass, world
    frame, m); the objective of §5.1 compares it with the flight path.

    Parameters
    ----------
    trajectory : Trajectory
        From :meth:`workbench.simulate.Simulator.simulate`.
    beat : WingbeatParams, optional
        The beat that was simulated, starting at ``trajectory.times[0]``:
        its downstrokes are drawn in blue, its upstrokes in orange.
    axes : pair of Axes, optional
        ``(ax_side, ax_top)`` to draw into; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Per view: the whole path (grey), its downstroke and upstroke parts,
        start (dot) and end (square). The side view's title gives the height
        change, the speed and the nose-up angle at start and end.

    Raises
    ------
    ParameterError
        If ``trajectory`` is not a Trajectory or ``beat`` not a WingbeatParams.
    """
    _check_trajectory(trajectory)
    _check_beat(beat)
    if axes is None:
        _, axes = _new_figure(2, figsize=(8.5, 5.2), sharex=True)
    TrunkPathPanel(*axes).update(trajectory, beat)
    return axes[0].figure


# --- joint tracking ---------------------------------------------------------------------------


def pd_targets(trajectory, beat, limits, t0=None):
    """The PD targets ``(q*, q̇*)`` (15, n + 1) of one beat at the trajectory's times (§3, §4.1–4.2).

    :meth:`Simulator.simulate` of a single beat starting at ``t0`` steers
    every controlled DOF to ``targets(beat, t - t0, limits)`` (its blend
    weight toward a next beat is exactly 0): the same numbers, in
    :data:`~workbench.wingbeat.CONTROLLED_DOFS` order, rad and rad/s.

    Parameters
    ----------
    trajectory : Trajectory
    beat : WingbeatParams
    limits : JointLimits
        The simulated bird's limits (``sim.bird.limits``).
    t0 : float, optional
        The beat's start time; default ``trajectory.times[0]``.
    """
    _check_trajectory(trajectory)
    if not isinstance(beat, wb.WingbeatParams):
        raise ParameterError("beat", type(beat).__name__, "the WingbeatParams that was simulated")
    t0 = trajectory.times[0] if t0 is None else float(t0)
    return wb.targets(beat, trajectory.times - t0, limits)


class TrackingPanel:
    """Simulated joint angle and PD target of several DOFs, one axes each, downstrokes shaded."""

    def __init__(self, axes, dofs, sticky=False):
        self.axes, self.dofs, self.sticky = list(axes), _check_dofs(dofs), sticky
        self.rows = [wb.CONTROLLED_DOFS.index(d) for d in self.dofs]
        self.spans, self.simulated, self.target, self.texts = [], [], [], []
        for ax, dof in zip(self.axes, self.dofs):
            self.spans.append([ax.axvspan(0, 1, color=DOWNSTROKE_COLOR, lw=0) for _ in range(3)])
            self.target.append(ax.plot([], [], color=TARGET_COLOR, lw=1.3, ls="--", label="q* (PD target)")[0])
            self.simulated.append(ax.plot([], [], color=SIMULATED_COLOR, lw=2.0, label="q (simulated)")[0])
            self.texts.append(ax.text(0.99, 0.95, "", transform=ax.transAxes, ha="right", va="top", fontsize=8))
            ax.set_ylabel(f"{dof_label(dof)}\n(deg)", fontsize=8)
            ax.tick_params(labelsize=8)
            ax.grid(True, lw=0.4, alpha=0.6)
        self.spans[0][0].set_label("downstroke")
        self.axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=3, fontsize=8, frameon=False)
        self.axes[-1].set_xlabel("time (s); the beat starts and ends at mid-upstroke")

    def update(self, trajectory, beat, limits, t0=None):
        """Redraw; returns the :class:`~workbench.wingbeat.Targets` drawn (all 15 DOFs)."""
        t = trajectory.times
        t0 = t[0] if t0 is None else t0
        tg = pd_targets(trajectory, beat, limits, t0)
        q = trajectory.joint_angles.T
        for i, (ax, row) in enumerate(zip(self.axes, self.rows)):
            target, simulated = numpy.degrees(tg.q[row]), numpy.degrees(q[row])
            self.target[i].set_data(t, target)
            self.simulated[i].set_data(t, simulated)
            _shade_downstrokes(self.spans[i], beat, t0, t[-1])
            rms = math.sqrt(numpy.mean((simulated - target) ** 2))
            self.texts[i].set_text(f"rms q − q* = {rms:.1f}°")
            _set_time_range(ax, t[0], t[-1])
            _fit_range(ax, target, simulated, pad=0.12, sticky=self.sticky)
        return tg

    def artists(self):
        """What :meth:`update` changes but the axes ranges and the downstroke spans, in drawing order."""
        return [*self.target, *self.simulated, *self.texts]


def plot_joint_tracking(trajectory, beat, limits, dofs=DEFAULT_TRACKING_DOFS, t0=None, axes=None):
    """Joint angles against their PD targets over a simulated beat (§3, §4.1).

    The PD controller of §3 pulls every controlled DOF toward
    ``q*(t)`` with torque ``τ = k1 (q* - q) + k2 (q̇* - q̇)``; the air loads,
    the inertia of the wing and the trunk's own motion keep it from getting
    there exactly. Each panel shows ``q*`` (dashed, :func:`pd_targets`) and the
    simulated ``q`` (solid), in degrees, with the rms difference.

    Parameters
    ----------
    trajectory : Trajectory
    beat : WingbeatParams
        The simulated beat (starting at ``t0``).
    limits : JointLimits
        The bird's joint limits (``sim.bird.limits``).
    dofs : sequence of str
        Names of :data:`~workbench.wingbeat.CONTROLLED_DOFS`, one panel each.
    t0 : float, optional
        The beat's start; default ``trajectory.times[0]``.
    axes : sequence of Axes, optional
        One per DOF; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Per DOF axes: the line ``"q* (PD target)"`` and the line ``"q (simulated)"``.

    Raises
    ------
    ParameterError
        On an unknown DOF, a wrong number of axes, or a trajectory/beat of the wrong type.
    """
    dofs = _check_dofs(dofs)
    pd_targets(trajectory, beat, limits, t0)  # checks the inputs before drawing
    if axes is None:
        _, axes = _new_figure(len(dofs), figsize=(8.0, 1.5 + 1.25 * len(dofs)), sharex=True)
    elif len(axes) != len(dofs):
        raise ParameterError("axes", f"<{len(axes)} axes>", f"one axes per DOF ({len(dofs)})")
    TrackingPanel(axes, dofs).update(trajectory, beat, limits, t0)
    return axes[0].figure


# --- aerodynamic forces -------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class FlightForces:
    """Aerodynamic forces over a rollout, world frame (§4.4), and their split into lift and drag.

    Attributes
    ----------
    times : ndarray (n,)
        Start time of each step (the forces act over it), s.
    total_w : ndarray (n, 3)
        The whole bird's aerodynamic force, N (``trajectory.aero_force``).
    links_w : Mapping[str, ndarray (n, 3)]
        Per link that feels air (``"hand_left"``, ``"forearm_2_left"``, ...,
        ``"tail_2"``), the sum of its vane segments' forces, N. They add up
        to ``total_w``.
    up : ndarray (3,)
        World up (against gravity).
    backward : ndarray (n, 3)
        Unit vector opposite the trunk's horizontal direction of flight.
    weight : float
        ``m g`` of the whole bird, N.
    feathers : FeatherForces or None
        Every feather's force (:func:`feather_forces`), when asked for.
    """

    times: numpy.ndarray
    total_w: numpy.ndarray
    links_w: Mapping[str, numpy.ndarray]
    up: numpy.ndarray
    backward: numpy.ndarray
    weight: float
    feathers: "FeatherForces | None" = None

    def lift(self, force_w):
        """Component of ``force_w`` (n, ..., 3) along world up (n, ...), N."""
        return numpy.asarray(force_w) @ self.up

    def drag(self, force_w, steps=slice(None)):
        """Component of ``force_w`` (n, ..., 3) backward along the flight direction (n, ...), N; negative = thrust.

        ``steps`` picks the rows of :attr:`backward` that ``force_w``'s rows belong to.
        """
        force_w = numpy.asarray(force_w)
        backward = self.backward[steps].reshape((-1,) + (1,) * (force_w.ndim - 2) + (3,))
        return (force_w * backward).sum(axis=-1)

    def feather_split(self):
        """``(lift, drag)`` of every feather, each (m, n_feathers), N (requires :attr:`feathers`)."""
        if self.feathers is None:
            raise ParameterError("feathers", None, "forces computed with flight_forces(..., feathers=True)")
        force = self.feathers.force_w
        return self.lift(force), self.drag(force, self.feathers.steps)

    @property
    def mean_force_w(self):
        """Time average of the whole bird's force (3,), N: equals ``trajectory.mean_aero_force()``."""
        return self.total_w.mean(axis=0)

    @property
    def mean_lift(self) -> float:
        """Time average of the lift, N."""
        return float(self.mean_force_w @ self.up)

    @property
    def mean_drag(self) -> float:
        """Time average of the drag, N (negative: net thrust)."""
        return float(self.drag(self.total_w).mean())

    @property
    def lift_to_weight(self) -> float:
        """Mean lift over weight: 1 holds the bird up on average; negative pulls it down."""
        return self.mean_lift / self.weight


_LINK_FORCE_FUNCTIONS: dict = {}


def _link_force_function(sim):
    """A CasADi Function ``(q, v, s, f, wind) -> (3 n_links,)`` of every link's aerodynamic force, world.

    Traced once per simulator from the public ``sim.feathers.wrenches``
    (per-body wrench, body frame) and the link rotations of
    :func:`workbench.dynamics.forward_kinematics`, so a whole rollout costs
    one interpreted call (a few tens of ms) instead of hundreds of numpy ones.
    """
    key = id(sim)
    cached = _LINK_FORCE_FUNCTIONS.get(key)
    if cached is not None and cached[0] is sim:
        return cached[1], cached[2]
    import casadi as ca

    from workbench.dynamics import forward_kinematics
    from workbench.spatial import mm

    tree = sim.tree
    q, v, s = ca.SX.sym("q", tree.nq), ca.SX.sym("v", tree.nv), ca.SX.sym("s")
    f, w = ca.SX.sym("f", sim.n_f), ca.SX.sym("wind", 3)
    fext, _ = sim.feathers.wrenches(q, v, s, f, w)
    fext = ca.SX(fext)
    R, _ = forward_kinematics(tree, q)
    names = tuple(sim.skeleton.links)
    forces = [mm(R[i], fext[i, 0:3].T) for i in sim.skeleton.links.values()]
    fn = ca.Function("link_forces_w", [q, v, s, f, w], [ca.vertcat(*forces)])
    _LINK_FORCE_FUNCTIONS[key] = (sim, fn, names)
    return fn, names


def _winds(trajectory):
    """The wind of every step (n, 3), world, m/s: as the rollout recorded it, else still air."""
    wind = getattr(trajectory, "wind", None)
    n = len(trajectory.times) - 1
    return numpy.zeros((n, 3)) if wind is None else numpy.asarray(wind, dtype=float).reshape(n, 3)


def link_forces(sim, trajectory):
    """Each link's aerodynamic force (world, N) at the start of every step of ``trajectory`` (§4.4).

    A link's force is the sum over the vane segments it carries (§4.4);
    links without feathers get none. Computed from the state the step
    started from and in the wind it recorded, as the simulator does, so the
    links add up to ``trajectory.aero_force``. One CasADi call for the
    whole rollout (:func:`_link_force_function`): fast enough for the app.

    Parameters
    ----------
    sim : Simulator
        The simulator that produced ``trajectory``.
    trajectory : Trajectory

    Returns
    -------
    dict of str -> ndarray (n, 3)
        Keyed by link name (:data:`workbench.skeleton.LINKS`), only the links
        that feel a force.
    """
    _check_simulator(sim)
    _check_trajectory(trajectory)
    states = trajectory.states[:-1]
    if states.shape[1] != sim.n_x:
        raise ParameterError("trajectory.states.shape", trajectory.states.shape, f"(n, {sim.n_x}) states of this simulator")
    winds = _winds(trajectory)
    fn, names = _link_force_function(sim)
    q, v, spread, feathers = sim.layout.split(states)
    out = numpy.asarray(fn(q.T, v.T, spread[None, :], feathers.T, winds.T))
    per_link = out.reshape(len(names), 3, -1).transpose(0, 2, 1)
    return {name: per_link[i] for i, name in enumerate(names) if numpy.any(per_link[i] != 0.0)}


def _flight_directions(trajectory, gravity):
    """World up (3,) and the backward horizontal unit vector per step (n, 3)."""
    g = numpy.asarray(gravity, dtype=float)
    up = -g / numpy.linalg.norm(g) if numpy.linalg.norm(g) > 0 else numpy.array([0.0, 0.0, 1.0])
    v = trajectory.velocity[:-1]
    heading = trajectory.rotation[:-1, :, 0]  # the trunk's x axis: fallback when hovering
    horizontal = v - numpy.outer(v @ up, up)
    slow = numpy.linalg.norm(horizontal, axis=1) < 1e-6
    horizontal[slow] = (heading - numpy.outer(heading @ up, up))[slow]
    norm = numpy.linalg.norm(horizontal, axis=1, keepdims=True)
    return up, -horizontal / numpy.where(norm > 0, norm, 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class FeatherForces:
    """Every feather's aerodynamic force over a rollout, world frame (§4.4).

    Attributes
    ----------
    steps : ndarray (m,) of int
        The steps sampled (every ``every``-th, from 0).
    times : ndarray (m,)
        Their start times, s.
    names : tuple of str (n_feathers,)
        ``"primary_1_left"``, ..., ``"rectrix_6_right"`` (as ``FeatherModel.feather_names``).
    force_w : ndarray (m, n_feathers, 3)
        The feather's lift + drag (§4.4, summed over its vane segments), N.
        A link's feathers add up to its force in :func:`link_forces`.
    """

    steps: numpy.ndarray
    times: numpy.ndarray
    names: tuple
    force_w: numpy.ndarray


def feather_forces(sim, trajectory, every=1) -> FeatherForces:
    """Each feather's aerodynamic force (world, N) at the start of every ``every``-th step (§4.4).

    From :meth:`workbench.simulate.Simulator.aero_breakdown` (numpy: it
    re-evaluates every vane segment's lift and drag, about 10 ms per sampled
    step for the eagle, so a whole beat takes seconds; ``every`` trades
    resolution for time).

    Parameters
    ----------
    sim : Simulator
        The simulator that produced ``trajectory``.
    trajectory : Trajectory
    every : int
        Sample every ``every``-th step (1: all).
    """
    _check_simulator(sim)
    _check_trajectory(trajectory)
    if isinstance(every, bool) or not isinstance(every, (int, numpy.integer)) or every < 1:
        raise ParameterError("every", every, "a positive integer (sample every n-th step)")
    breakdown = sim.aero_breakdown(trajectory, every=int(every))
    steps = numpy.arange(0, len(trajectory.times) - 1, int(every))
    return FeatherForces(steps, breakdown.times, tuple(breakdown.feather_names), breakdown.feather_lift + breakdown.feather_drag)


def flight_forces(sim, trajectory, feathers=False, every=1) -> FlightForces:
    """The aerodynamic force of a rollout, whole bird and per link, with its lift/drag split (§4.4).

    Parameters
    ----------
    sim : Simulator
        The simulator that produced ``trajectory``.
    trajectory : Trajectory
    feathers : bool
        Also compute every feather's force (:func:`feather_forces`: numpy, seconds per beat).
    every : int
        The feathers' sampling (every ``every``-th step).

    Returns
    -------
    FlightForces
    """
    links = link_forces(sim, trajectory)
    up, backward = _flight_directions(trajectory, sim.gravity)
    weight = float(sim.skeleton.total_mass * numpy.linalg.norm(sim.gravity))
    per_feather = feather_forces(sim, trajectory, every) if feathers else None
    return FlightForces(trajectory.times[:-1], numpy.asarray(trajectory.aero_force), links, up, backward, weight, per_feather)


def _link_style(link):
    """``(colour, line style, label)`` of a link's curve: right wing dashed."""
    base = link.removesuffix("_left").removesuffix("_right")
    side = "left" if link.endswith("_left") else "right" if link.endswith("_right") else ""
    row = LINK_ROWS.get(base, "no feathers")
    label = f"{base.replace('_', ' ')} ({row}{', ' + side + ' wing' if side else ''})"
    return LINK_COLORS.get(base, "0.3"), "--" if side == "right" else "-", label


class AeroPanel:
    """Whole-bird lift and drag against the weight (one axes), and lift and drag per link (two axes)."""

    def __init__(self, ax_total, ax_link_lift=None, ax_link_drag=None, legend=OUTSIDE_LEGEND, sticky=False, numbers_in_titles=True):
        self.ax_total, self.ax_link_lift, self.ax_link_drag = ax_total, ax_link_lift, ax_link_drag
        self.sticky, self.numbers_in_titles = sticky, numbers_in_titles
        ax_total.set_title("whole bird (§4.4)", fontsize=9)
        self.legend = dict(legend)
        ax = ax_total
        self.spans = {a: [a.axvspan(0, 1, color=DOWNSTROKE_COLOR, lw=0) for _ in range(3)] for a in self._axes}
        self.spans[ax][0].set_label("downstroke")
        for a in self._axes:
            a.axhline(0.0, color="0.5", lw=0.7)
            a.grid(True, lw=0.4, alpha=0.6)
            a.tick_params(labelsize=8)
        self.weight_line = ax.axhline(0.0, color=WEIGHT_COLOR, lw=1.4, label="weight m g")
        (self.lift_line,) = ax.plot([], [], color=LIFT_COLOR, lw=2.0, label="lift (up)")
        (self.drag_line,) = ax.plot([], [], color=DRAG_COLOR, lw=1.6, label="drag (back; < 0: thrust)")
        self.mean_lift_line = ax.axhline(0.0, color=LIFT_COLOR, lw=1.4, ls=":", label="mean lift")
        ax.set_ylabel("whole bird (N)", fontsize=9)
        ax.legend(**self.legend)
        self.link_lines = {}  # (axes, link) -> line
        self._links = ()

    @property
    def _axes(self):
        return [a for a in (self.ax_total, self.ax_link_lift, self.ax_link_drag) if a is not None]

    def _ensure_link_lines(self, links):
        """One line per link on each per-link axes (rebuilt only when the set of links changes)."""
        if tuple(links) == self._links:
            return
        for line in self.link_lines.values():
            line.remove()
        self.link_lines = {}
        for ax in (self.ax_link_lift, self.ax_link_drag):
            if ax is None:
                continue
            for link in links:
                color, ls, label = _link_style(link)
                self.link_lines[ax, link] = ax.plot([], [], color=color, ls=ls, lw=1.6, label=label)[0]
        first = self.ax_link_lift or self.ax_link_drag
        if first is not None:
            first.legend(**self.legend)
        self._links = tuple(links)

    def update(self, forces: FlightForces, beat=None, t0=None):
        """Redraw for ``forces``; with ``beat``, shade its downstrokes."""
        t = forces.times
        t0 = t[0] if t0 is None else t0
        t_end = t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0)
        lift, drag = forces.lift(forces.total_w), forces.drag(forces.total_w)
        self.lift_line.set_data(t, lift)
        self.drag_line.set_data(t, drag)
        self.weight_line.set_ydata([forces.weight] * 2)
        self.mean_lift_line.set_ydata([forces.mean_lift] * 2)
        if self.numbers_in_titles:
            self.ax_total.set_title(f"whole bird (§4.4): {force_summary(forces)}", fontsize=9)
        for a in self._axes:
            _set_time_range(a, t[0], t_end)
            _shade_downstrokes(self.spans[a], beat, t0, t_end)
        _fit_range(self.ax_total, lift, drag, [forces.weight, 0.0], pad=0.1, sticky=self.sticky)
        self._ensure_link_lines(forces.links_w)
        for (ax, link), line in self.link_lines.items():
            split = forces.lift if ax is self.ax_link_lift else forces.drag
            line.set_data(t, split(forces.links_w[link]))
        for ax, what in ((self.ax_link_lift, "lift"), (self.ax_link_drag, "drag")):
            if ax is not None:
                ys = [line.get_ydata() for (a, _), line in self.link_lines.items() if a is ax]
                _fit_range(ax, *(ys or [[0.0]]), pad=0.1, sticky=self.sticky)
                ax.set_ylabel(f"{what} per link (N)", fontsize=9)

    def artists(self):
        """What :meth:`update` changes but the axes ranges and the downstroke spans, in drawing order."""
        lines = [self.weight_line, self.lift_line, self.drag_line, self.mean_lift_line, *self.link_lines.values()]
        return [*lines, *([self.ax_total.title] if self.numbers_in_titles else [])]


def force_summary(forces: FlightForces, sep="\n") -> str:
    """The mean force vector, the mean lift against the weight and the mean drag, as text."""
    fx, fy, fz = numpy.round(forces.mean_force_w, 2) + 0.0  # + 0.0: no "-0.00" from rounding noise
    verdict = "" if forces.mean_lift > 0 else " (it points DOWN)"
    return (
        f"mean force (world) ({fx:.2f}, {fy:.2f}, {fz:.2f}) N{sep}"
        f"mean lift {forces.mean_lift:.2f} N = {forces.lift_to_weight:+.2f} × weight ({forces.weight:.2f} N){verdict}{sep}"
        f"mean drag {forces.mean_drag:+.2f} N"
    )


class FeatherPanel:
    """Lift and drag of every feather over time as two colour maps (feather × time), zero white."""

    def __init__(self, ax_lift, ax_drag):
        self.ax_lift, self.ax_drag = ax_lift, ax_drag

    def update(self, forces: FlightForces, beat=None, rows=None):
        """Draw the maps of ``forces.feathers``; with ``beat``, mark its downstrokes (dashed).

        ``rows`` picks the feathers shown, by name (default :func:`_map_rows`).
        """
        from matplotlib.colors import TwoSlopeNorm

        feathers = forces.feathers
        names = list(feathers.names)
        rows = _map_rows(names) if rows is None else list(rows)
        index = [names.index(n) for n in rows]
        lift, drag = forces.feather_split()
        t = feathers.times
        dt = t[1] - t[0] if len(t) > 1 else 1.0
        fig = self.ax_lift.figure
        for ax, values, what in ((self.ax_lift, lift[:, index].T, "lift"), (self.ax_drag, drag[:, index].T, "drag")):
            bound = max(float(numpy.nanmax(numpy.abs(values))), 1e-9)
            image = ax.imshow(
                values,
                aspect="auto",
                origin="lower",
                interpolation="nearest",
                cmap="RdBu_r" if what == "lift" else "PuOr_r",
                norm=TwoSlopeNorm(0.0, -bound, bound),
                extent=(t[0], t[-1] + dt, -0.5, len(rows) - 0.5),
            )
            # The colour bar sits right of the axes, where the panels above have their legends: the time axes stay aligned.
            fig.colorbar(image, cax=ax.inset_axes([1.02, 0.0, 0.025, 1.0])).set_label(f"{what} (N)", fontsize=8)
            ticks = _row_ticks(rows)
            ax.set_yticks([i for i, _ in ticks], [label for _, label in ticks], fontsize=7)
            for i in range(1, len(rows)):  # a thin line between the rows of feathers
                if rows[i].split("_")[0] != rows[i - 1].split("_")[0]:
                    ax.axhline(i - 0.5, color="k", lw=0.8)
            if beat is not None:
                start, end = downstroke_interval(beat, "shoulder_dihedral_left")
                for x in (start, end):
                    ax.axvline(t[0] + x, color="k", lw=0.8, ls="--")
        self.ax_lift.set_title("lift (up) of each feather's force (its segments' §4.4 lift + drag): left wing and tail; dashed: downstroke", fontsize=9)
        self.ax_drag.set_title("drag (back; < 0: thrust) of each feather's force", fontsize=9)


def _map_rows(names):
    """The left wing's feathers (primaries, secondaries), then the whole tail from its left edge to its right."""
    left = [n for n in names if n.endswith("_left") and not n.startswith("rectrix")]
    tail_left = [n for n in names if n.startswith("rectrix") and n.endswith("_left")][::-1]  # outer -> centre
    tail_right = [n for n in names if n.startswith("rectrix") and n.endswith("_right")]
    return left + tail_left + tail_right


def _row_ticks(rows):
    """``(position, label)`` at the middle of each row of feathers: ``"primaries 1-10 (left)"``."""
    from workbench.feathers import ROW_LABELS

    plural = {label: row for row, label in ROW_LABELS.items()}
    ticks, start = [], 0
    for i in range(1, len(rows) + 1):
        if i == len(rows) or rows[i].split("_")[0] != rows[start].split("_")[0]:
            kind = rows[start].split("_")[0]
            numbers = [int(n.split("_")[1]) for n in rows[start:i]]
            where = "" if kind == "rectrix" else f" ({rows[start].split('_')[-1]})"
            span = f"{min(numbers)}–{max(numbers)}" if kind != "rectrix" else "left → right"
            ticks.append((0.5 * (start + i - 1), f"{plural.get(kind, kind)}{where}\n{span}"))
            start = i
    return ticks


def plot_aero_forces(sim, trajectory, beat=None, feathers=True, feather_every=1, axes=None):
    """Lift and drag over a simulated beat: the whole bird against its weight, per link, per feather (§4.4).

    The top panel is the sum of every vane segment's force (§4.4), split
    into lift (world up) and drag (backward along the flight direction; see
    the module docstring), with the bird's weight and the beat's mean lift.
    A bird that holds its height over a beat needs mean lift ≈ weight. The
    title gives the mean force vector (``trajectory.mean_aero_force()``).
    The next panels split lift and drag over the links that carry feathers
    (the right wing dashed), and two colour maps over the feathers
    (:func:`feather_forces`), with the same split.

    Parameters
    ----------
    sim : Simulator
        The simulator that produced ``trajectory``.
    trajectory : Trajectory
    beat : WingbeatParams, optional
        The simulated beat, to shade its downstrokes.
    feathers : bool
        Draw the per-feather maps (seconds per beat: numpy).
    feather_every : int
        Their sampling: every ``feather_every``-th step.
    axes : sequence of Axes, optional
        3 axes (total, per-link lift, per-link drag), or 5 with the feather maps.

    Returns
    -------
    matplotlib.figure.Figure
        On the first axes: the lines ``"lift (up)"``, ``"drag (back; < 0: thrust)"``
        and the horizontal lines ``"weight m g"`` and ``"mean lift"``.

    Raises
    ------
    ParameterError
        On inputs of the wrong type or a trajectory of another simulator.
    """
    _check_beat(beat)
    forces = flight_forces(sim, trajectory, feathers=bool(feathers), every=feather_every)
    n_axes = 5 if feathers else 3
    if axes is None:
        fig, axes = _new_figure(n_axes, figsize=(9.5, 2.4 * n_axes + 0.8), sharex=True)
    elif len(axes) != n_axes:
        raise ParameterError("axes", f"<{len(axes)} axes>", f"{n_axes} axes (total, link lift, link drag{', two feather maps' if feathers else ''})")
    AeroPanel(*axes[:3]).update(forces, beat)
    if feathers:
        FeatherPanel(axes[3], axes[4]).update(forces, beat)
    axes[-1].set_xlabel("time (s)")
    return axes[0].figure


# --- the bird at one instant; the animation ------------------------------------------------------

ROW_COLORS = MappingProxyType({"primaries": LINK_COLORS["hand"], "secondaries": LINK_COLORS["forearm_2"], "rectrices": LINK_COLORS["tail_2"]})

#: Most states sampled by :func:`wing_tip_paths`.
TIP_PATH_POINTS = 90

#: The links drawn as bones, in chain order per side.
_BONE_CHAINS = (
    ("upper_arm_left", "forearm_1_left", "hand_left"),
    ("upper_arm_right", "forearm_1_right", "hand_right"),
    ("tail_1", "tail_2"),
)


def _frame_index(trajectory, k):
    n = len(trajectory.times)
    if isinstance(k, bool) or not isinstance(k, (int, numpy.integer)) or not -n <= k < n:
        raise ParameterError("k", k, f"a state index in [-{n}, {n - 1}]")
    return int(k) % n


def _pose(sim, trajectory, k):
    """``(feather polygons by row, bone polylines, trunk outline)`` at state ``k``, trunk-centred, m."""
    x = trajectory.states[k]
    q, _, spread, feathers = sim.layout.split(x)
    centre = sim.layout.position(x)
    geometry = sim.feathers.geometry(q, spread, feathers)
    polygons = {}
    for group, corners in geometry.corners.items():
        row = group.split("_")[0]
        polygons.setdefault(row, []).extend(list(corners.reshape(-1, 4, 3) - centre))
    poses = sim.skeleton.link_poses(q)
    trunk = poses["trunk"]
    bones = [numpy.array([trunk.origin] + [poses[name].origin for name in chain] + [poses[chain[-1]].tip]) - centre for chain in _BONE_CHAINS]
    trunk_line = numpy.array([2 * trunk.origin - trunk.tip, trunk.tip]) - centre
    return polygons, bones, trunk_line


def wing_tip_paths(sim, trajectory):
    """The left and right wing tips (the outermost primary's tip) over the rollout, trunk-centred (m, 3) each, m.

    ``m = min(n + 1, TIP_PATH_POINTS)`` evenly spaced states, the first and the last included.

    Figure 9 of the paper draws these paths as coloured lines.
    """
    _check_simulator(sim)
    _check_trajectory(trajectory)
    out = {"left": [], "right": []}
    n = len(trajectory.states)
    # At most TIP_PATH_POINTS states: one geometry costs milliseconds, and the path is smooth.
    for x in trajectory.states[numpy.unique(numpy.linspace(0, n - 1, min(n, TIP_PATH_POINTS)).round().astype(int))]:
        q, _, spread, feathers = sim.layout.split(x)
        tips = sim.feathers.geometry(q, spread, feathers).tips
        centre = sim.layout.position(x)
        for side in out:
            tip = tips[f"primaries_{side}"]
            out[side].append(tip[numpy.argmax(numpy.linalg.norm(tip - centre, axis=1))] - centre)
    return {side: numpy.array(points) for side, points in out.items()}


class BirdPosePanel:
    """The bird in 3-D at one state: vane segments coloured by row, bones, trunk, wing-tip paths."""

    def __init__(self, ax, extent):
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        self.ax = ax
        self.polys = {}
        from matplotlib.patches import Patch

        handles = []
        for row, color in ROW_COLORS.items():
            collection = Poly3DCollection([], facecolor=color, edgecolor="k", linewidths=0.2, alpha=0.55)
            ax.add_collection3d(collection)
            self.polys[row] = collection
            handles.append(Patch(facecolor=color, edgecolor="k", alpha=0.55, label=row))
        self.bones = [ax.plot([], [], [], color="k", lw=2.0)[0] for _ in _BONE_CHAINS]
        (self.trunk,) = ax.plot([], [], [], color="0.25", lw=6.0, solid_capstyle="round")
        self.tips = {side: ax.plot([], [], [], color=c, lw=1.2, label=f"{side} wing-tip path")[0]
                     for side, c in (("left", "tab:red"), ("right", "tab:cyan"))}
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-extent, extent)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x fwd (m)", fontsize=8)
        ax.set_ylabel("y left (m)", fontsize=8)
        ax.set_zlabel("z up (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.view_init(elev=15, azim=-50)  # from the front right, a little above
        ax.legend(handles=handles + list(self.tips.values()), loc="upper left", fontsize=7, frameon=False)

    def set_tip_paths(self, paths):
        for side, line in self.tips.items():
            p = paths[side]
            line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])

    def update(self, sim, trajectory, k):
        polygons, bones, trunk = _pose(sim, trajectory, k)
        for row, collection in self.polys.items():
            collection.set_verts(polygons.get(row, []))
        for line, points in zip(self.bones, bones):
            line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
        self.trunk.set_data_3d(trunk[:, 0], trunk[:, 1], trunk[:, 2])
        self.ax.set_title(f"t = {trajectory.times[k]:.3f} s (trunk-centred, world axes)", fontsize=9)
        return [*self.polys.values(), *self.bones, self.trunk]


def _pose_extent(sim, trajectory):
    """Half-width of a cube that holds the bird at every state (its wing span)."""
    q, _, spread, feathers = sim.layout.split(trajectory.states[0])
    geometry = sim.feathers.geometry(q, spread, feathers)
    corners = numpy.concatenate([c.reshape(-1, 3) for c in geometry.corners.values()]) - sim.layout.position(trajectory.states[0])
    return 1.05 * float(numpy.abs(corners).max())


def plot_bird_pose(sim, trajectory, k=0, tip_paths=True, ax=None):
    """The bird at state ``k`` of a rollout, in 3-D: bones, vane segments and wing-tip paths (§4, Figure 9).

    Drawn in a frame that moves with the trunk (world axes, origin at the
    trunk's centre of mass), from the front-left.

    Parameters
    ----------
    sim : Simulator
    trajectory : Trajectory
    k : int
        State index (negative counts from the end).
    tip_paths : bool
        Draw both wing tips' paths over the whole rollout.
    ax : 3-D Axes, optional

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        On a state index out of range or inputs of the wrong type.
    """
    _check_simulator(sim)
    k = _frame_index(_check_trajectory(trajectory), k)
    if ax is None:
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(6.0, 5.6), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    panel = BirdPosePanel(ax, _pose_extent(sim, trajectory))
    if tip_paths:
        panel.set_tip_paths(wing_tip_paths(sim, trajectory))
    panel.update(sim, trajectory, k)
    return ax.figure


def animate_wingbeat(sim, trajectory, frames=24, interval_ms=None, dpi=72):
    """An animation of the bird over a rollout (a :class:`matplotlib.animation.FuncAnimation`).

    Show it in a notebook with ``IPython.display.HTML(anim.to_jshtml())``.
    The figure is made outside pyplot (nothing is shown twice).

    Parameters
    ----------
    sim : Simulator
    trajectory : Trajectory
    frames : int
        Number of evenly spaced states shown (at least 2).
    interval_ms : float, optional
        Delay between frames; default: real time slowed down 10 times.
    dpi : int

    Raises
    ------
    ParameterError
        If ``frames`` is not an integer of at least 2.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    _check_simulator(sim)
    _check_trajectory(trajectory)
    if isinstance(frames, bool) or not isinstance(frames, (int, numpy.integer)) or frames < 2:
        raise ParameterError("frames", frames, "an integer of at least 2")
    n = len(trajectory.times)
    indices = numpy.unique(numpy.linspace(0, n - 1, int(frames)).round().astype(int))
    if interval_ms is None:
        interval_ms = 10 * 1000.0 * (trajectory.times[-1] - trajectory.times[0]) / max(1, len(indices) - 1)
    fig = Figure(figsize=(6.0, 5.4), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    panel = BirdPosePanel(fig.add_subplot(projection="3d"), _pose_extent(sim, trajectory))
    panel.set_tip_paths(wing_tip_paths(sim, trajectory))
    return FuncAnimation(fig, lambda i: panel.update(sim, trajectory, int(indices[i])), frames=len(indices), interval=interval_ms)


# --- the simulator of the app, and the app ---------------------------------------------------------

def default_mode() -> str:
    """The app's evaluator: ``"auto"``, the compiled fast path (5-10 s of gcc once per bird, then
    cached), or CasADi's interpreter running the same step where no C compiler works."""
    return "auto"


def flight_simulator(bird="eagle", mode=None):
    """The :class:`~workbench.simulate.Simulator` of ``bird``, built once per (bird, mode) and kept (:func:`workbench.simulate.simulator`).

    ``build(bird, mode=mode)`` with every other option at its default, so
    the compiled library is the one every default build shares (a compile
    takes 5-10 s the first time, then loads from the on-disk cache).

    Parameters
    ----------
    bird : str or path
        A bundled bird (``"eagle"``, ``"raven"``, ``"sparrow"``) or a bird file.
    mode : {"compiled", "interpreted", "numpy", "auto"}, optional
        Default :func:`default_mode`.

    Raises
    ------
    ParameterError
        On an unknown mode. A bad bird raises the loader's BirdFileError.
    """
    from workbench.simulate import simulator

    mode = default_mode() if mode is None else mode
    if mode not in ("compiled", "interpreted", "numpy", "auto"):
        raise ParameterError("mode", mode, '"compiled", "interpreted", "numpy" or "auto"')
    return simulator(bird, mode)


def start_on_pattern(sim, beat, speed=None):
    """Initial state for one beat: cruise speed (or ``speed``), joints on the beat's targets at its start."""
    return sim.initial_state(speed=speed, angles=wb.targets(beat, 0.0, sim.bird.limits).q)


def shipped_cruise_beat(bird_name: str, directory) -> wb.WingbeatParams:
    """The first wingbeat the synthesis chose (§5.2, §6) in a shipped ``<bird>-cruise`` flight under ``directory``.

    That beat was annealed from nearly the state :func:`start_on_pattern`
    gives: level at the cruise speed, the joints on the beat's first pose (the
    synthesis also starts them at the pattern's rates,
    :func:`workbench.synthesis.initial_flight_state`). Simulated from there it
    is a beat that carries the bird, to set beside the bird's default one. ``directory``: a folder of flights such as
    ``lessons/data/flights``. A bird without such a flight gets a
    :class:`ParameterError` that says how to make one.
    """
    from pathlib import Path

    from workbench.results import load

    folder = Path(directory) / f"{bird_name}-cruise"
    if not (folder / "summary.json").is_file():
        raise ParameterError(
            "bird_name", bird_name,
            f"a bird with a shipped cruise flight in {folder.parent} (make one with: workbench fly {bird_name} --path {bird_name}-cruise --out {folder})",
        )  # fmt: skip
    flight = load(folder)
    if not len(flight.beat_params):
        raise ParameterError("directory", str(folder), "a flight with at least one beat")
    return wb.WingbeatParams.from_vector(flight.beat_params[0])


def _slider_label(name):
    """``"u1_d"`` -> ``"u1 dihedral ↓"``: the paper's symbol, what it drives, which stroke."""
    meaning = {sym: field.replace("_", " ") for field, sym, _ in wb.WING_FIELDS}
    meaning.update({"u6": "tail bend", "u7": "tail twist", "u8": "tail spread"})
    symbol, _, stroke = name.partition("_")
    if name == "uT":
        return "uT duration (s)"
    if name in ("u_alpha", "u_beta"):
        return {"u_alpha": "u_α downstroke (g1)", "u_beta": "u_β downstroke (g2)"}[name]
    arrow = {"d": " ↓", "u": " ↑"}.get(stroke, "")
    return f"{symbol} {meaning[symbol]}{arrow}"


def _beat_sliders(beat):
    """One slider per entry of the symmetric beat vector (Table 1), bounds from WingbeatParams.bounds."""
    names = wb.WingbeatParams.names(symmetric=True)
    lower, upper = wb.WingbeatParams.bounds(symmetric=True)
    values = beat.to_vector(symmetric=True)
    sliders = {}
    for name, lo, hi, value in zip(names, lower, upper, values):
        step, fmt = (0.005, ".3f") if name == "uT" else (0.01, ".2f")
        sliders[name] = slider(_slider_label(name), float(numpy.clip(value, lo, hi)), float(lo), float(hi), step=step, fmt=fmt)
        sliders[name].layout.width = "300px"
    return sliders


class WingbeatApp(WidgetAppBox):
    """The app of :func:`explore_wingbeat`: a :class:`~workbench.viz.apps.WidgetAppBox` that keeps the last rollout.

    Its axes ranges are sticky (:func:`_fit_range`): while they and the
    downstroke spans (which move with ``u_T`` and ``u_α`` only) stay, a
    refresh draws only the data (``panels``' artists) over a kept picture
    of the axes, ticks and labels; otherwise the whole figure is drawn again.

    Attributes (besides WidgetAppBox's)
    ----------
    simulator : Simulator
        The current bird's (cached) simulator.
    beat : WingbeatParams
        The beat of the sliders.
    trajectory : Trajectory
        The last rollout.
    forces : FlightForces
        Its forces.
    simulate_seconds : list of float
        Time of every rollout with its forces (the rest of ``update_seconds`` is drawing).
    full_redraws : int
        How many refreshes drew the whole figure (the others redrew only the data).
    """

    def __init__(self, figure, controls, update, rows, panels, error_note=""):
        self.panels = list(panels)
        self.simulator = self.beat = self.trajectory = self.forces = None
        self.simulate_seconds = []
        self._timing = None  # the downstroke timing the kept picture's spans were drawn with
        super().__init__(figure, controls, update, rows, error_note=error_note)

    @property
    def full_redraws(self) -> int:
        return self.blitter.full_draws

    def render(self):
        self.set_moving([artist for panel in self.panels for artist in panel.artists()])
        timing = (float(self.beat.duration), float(self.beat.alpha))
        if timing != self._timing:  # the downstroke spans are part of the kept picture
            self._timing = timing
            self.invalidate()
        super().render()


def explore_wingbeat(bird="eagle", mode=None):
    """One simulated wingbeat, live: a bird and the 17 Table 1 parameters of a symmetric beat (§3, §4.1, §4.4).

    Every slider change re-simulates one beat on the fast path
    (:func:`flight_simulator`; the first time a bird's library is compiled,
    which takes minutes, then it loads from the cache), starting at cruise
    speed with the joints on the beat's pattern (:func:`start_on_pattern`),
    and redraws in place: the trunk's path (side and top view), three joints
    against their PD targets, the whole bird's lift and drag against its
    weight, and the lift per link. The readout gives the mean lift over the
    weight and how long the rollout and the last refresh took (the issue's
    budget: 0.5 s per change on the fast path). A beat that makes the
    simulation diverge shows the simulator's message; the figure keeps the
    last beat.

    Parameters
    ----------
    bird : str or path
        The first bird (the dropdown offers the bundled ones).
    mode : str, optional
        Evaluator (:func:`default_mode`: compiled, the interpreter where no compiler works).

    Returns
    -------
    WingbeatApp
        ``.controls``: ``u1_d`` ... ``u_beta`` (``WingbeatParams.names(symmetric=True)``, in
        that order, the first slider first) and ``bird``.

    Raises
    ------
    ParameterError
        On an unknown mode; a bad bird raises the loader's BirdFileError.
    """
    import ipywidgets as widgets

    sim = flight_simulator(bird, mode)
    names = wb.WingbeatParams.names(symmetric=True)
    fig = app_figure((16.0, 7.6), dpi=APP_DPI)
    grid = fig.add_gridspec(6, 3, left=0.045, right=0.83, bottom=0.07, top=0.93, wspace=0.22, hspace=1.5)
    # Numbers go to the readout, not into titles: text is the dearest thing to redraw.
    path = TrunkPathPanel(
        fig.add_subplot(grid[0:3, 0]), fig.add_subplot(grid[3:6, 0]), legend=INSIDE_LEGEND, legend_in="top", sticky=True, numbers_in_titles=False
    )
    tracking_axes = [fig.add_subplot(grid[2 * i : 2 * i + 2, 1]) for i in range(len(APP_TRACKING_DOFS))]
    tracking = TrackingPanel(tracking_axes, APP_TRACKING_DOFS, sticky=True)
    aero_panel = AeroPanel(fig.add_subplot(grid[0:3, 2]), fig.add_subplot(grid[3:6, 2]), sticky=True, numbers_in_titles=False)
    for ax in fig.axes:  # ticks and their grid lines are most of a full redraw's time: fewer, and no grid
        ax.grid(False)
        ax.locator_params(nbins=4)

    bird_choices = bird_names()
    if str(bird) not in bird_choices:
        bird_choices.append(str(bird))  # a bird file of the student's own
    controls = _beat_sliders(sim.bird.default_wingbeat())
    controls["bird"] = widgets.Dropdown(options=bird_choices, value=str(bird), description="bird")
    state = {"sim": sim}

    def update(app):
        sim = state["sim"]
        beat = wb.WingbeatParams.from_vector([controls[n].value for n in names], symmetric=True)
        start = time.perf_counter()
        trajectory = sim.simulate(beat, start_on_pattern(sim, beat))  # SimulationDiverged: shown, figure kept
        forces = flight_forces(sim, trajectory)
        app.simulate_seconds.append(time.perf_counter() - start)
        path.update(trajectory, beat)
        tracking.update(trajectory, beat, sim.bird.limits)
        aero_panel.update(forces, beat)
        app.simulator, app.beat, app.trajectory, app.forces = sim, beat, trajectory, forces
        app.readout.value = _app_readout(app)

    columns = [names[0:6], names[6:12], names[12:17]]
    sliders = widgets.HBox([widgets.VBox([controls[n] for n in column]) for column in columns])
    note = "Every parameter but u_T lies in [0, 1]; lesson 01 shows what each one drives."
    # The sliders come first on the page: the browser test moves the first one (u1_d).
    app = WingbeatApp(fig, controls, update, [sliders, controls["bird"]], [path, tracking, aero_panel], error_note=note)
    for name in names:
        controls[name].observe(app.refresh, names="value")

    def on_bird(change):
        try:
            state["sim"] = flight_simulator(change.new, mode)
        except WorkbenchError as err:
            app.status.value = f'<p style="color:#b00020"><b>Could not load the bird:</b> {html.escape(str(err))}</p>'
            return
        default = state["sim"].bird.default_wingbeat().to_vector(symmetric=True)
        with app.hold():  # one refresh for the new bird and its default beat
            for name, value in zip(names, default):
                controls[name].value = float(value)

    controls["bird"].observe(on_bird, names="value")
    app.refresh()
    return app


def _app_readout(app) -> str:
    sim, beat, trajectory, forces = app.simulator, app.beat, app.trajectory, app.forces
    last = f"{app.update_seconds[-1] * 1000:.0f} ms" if app.update_seconds else "–"
    return (
        f"<b>{sim.bird.name}</b>: one beat of {float(beat.duration):.3f} s = {len(trajectory.times) - 1} steps of "
        f"{sim.dt * 1000:g} ms. <b>Mean lift / weight = {forces.lift_to_weight:+.2f}</b>; "
        f"{html.escape(force_summary(forces, sep='; '))}.<br>"
        f"Trunk: {html.escape(path_summary(trajectory, sep='; '))}.<br>"
        f"<small>Rollout ({sim.mode}) and forces {app.simulate_seconds[-1] * 1000:.0f} ms; "
        f"previous refresh {last} (budget {APP_BUDGET_S * 1000:.0f} ms).</small>"
    )
