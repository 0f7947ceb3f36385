"""Figures and live widgets for the wingbeat module (§4.1–4.3, Figures 5 and 6).

Static figures (return a :class:`matplotlib.figure.Figure`; pass ``ax`` /
``axes`` to draw into your own):

* :func:`plot_composite_functions` -- Figure 5(a): g1 and g2 over one cycle.
* :func:`plot_phase_transform` -- Figure 5(b): h(φ) for several downstroke fractions.
* :func:`plot_targets` -- q*(t) and q̇*(t) of chosen DOFs over one beat.
* :func:`plot_blend` -- Figure 6: two beats blended around their transition.

Widget apps (return a :class:`workbench.viz.apps.WidgetAppBox`, an ``ipywidgets.VBox``):
:func:`explore_composite_functions`, :func:`explore_phase_transform`,
:func:`explore_blending`.

Each figure is drawn by a small "panel" object that creates its artists once
and then only moves their data (``update``). The static functions draw a
panel once; the apps keep one figure and call ``update`` on every slider move,
then re-render that one figure to PNG inside an ``ipywidgets.Output``, with
the toolkit of :mod:`workbench.viz.apps` (its docstring shows how to build
an app of your own).

Angles are shown in degrees and rates in degrees per second; the model
works in radians (DESIGN.md, "Names, units, comments").
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import ipywidgets as widgets
import numpy

from workbench import wingbeat as wb
from workbench.errors import WorkbenchError
from workbench.viz.apps import (  # noqa: F401 -- WidgetAppBox and content_artists stay importable from here
    WidgetAppBox,
    app_figure,
    CSS_DPI,
    MIN_SLIDER_TRACK_PX,
    MIN_TEXT_PT,
    content_artists,
    enlarge_small_texts,
    error_html,
    fit_ylim,
    make_app,
    set_span,
    slider,
    steady_ylim,
)

TWO_PI = 2.0 * math.pi

# Colours: one per composite function so that a DOF's curve says which g drives it.
G1_COLOR = "tab:blue"
G2_COLOR = "tab:orange"
CONSTANT_COLOR = "tab:gray"
DOWNSTROKE_COLOR = "#dbe8f5"
UPSTROKE_COLOR = "#f7eadb"
FIRST_COLOR = "tab:blue"
SECOND_COLOR = "tab:green"
BLEND_COLOR = "tab:red"

#: Figure resolution of the apps: low enough that a redraw stays well under 0.3 s.
APP_DPI = 80


# --- which parameter and composite function drives each DOF (Table 1, §4.1) -------


# The mapping µ(i) lives in workbench.wingbeat; the figures use it for colours,
# shading and labels.
Joint = wb.JointDrive
JOINTS = wb.JOINT_DRIVES

_COLORS = {"g1": G1_COLOR, "g2": G2_COLOR, "constant": CONSTANT_COLOR}

#: DOFs shown by :func:`plot_targets` by default: one of each kind of pattern.
DEFAULT_TARGET_DOFS = ("shoulder_dihedral_left", "shoulder_sweep_left", "elbow_bend_left")


joint_of = wb.joint_drive


def dof_label(dof: str) -> str:
    """A readable name: ``"shoulder_dihedral_left"`` -> ``"shoulder dihedral (left)"``."""
    for side in ("left", "right"):
        if dof.endswith("_" + side):
            return f"{dof.removesuffix('_' + side).replace('_', ' ')} ({side})"
    return dof.replace("_", " ")


def downstroke_interval(params: wb.WingbeatParams, dof: str) -> tuple[float, float]:
    """Start and end time (s, since the beat's start) of the downstroke of one DOF.

    A beat starts at mid-upstroke, real phase π(1 + u) (§4.3), so its
    downstroke -- real phase 2π to 2π(1 + u) -- runs from ``T (1 - u) / 2`` to
    ``T (1 + u) / 2``: every beat is centred on its mid-downstroke. ``u`` is
    ``u_β`` for the g2 DOFs (their phase offset gives them the same form) and
    ``u_α`` otherwise.
    """
    u = params.beta if joint_of(dof).function == "g2" else params.alpha
    return 0.5 * params.duration * (1.0 - u), 0.5 * params.duration * (1.0 + u)


def _pi_ticks(axis):
    """Ticks at multiples of π/2 from 0 to 2π."""
    axis.set_ticks([0, math.pi / 2, math.pi, 3 * math.pi / 2, TWO_PI])
    axis.set_ticklabels(["0", "π/2", "π", "3π/2", "2π"])


def _new_axes(nrows=1, figsize=(6.4, 4.0), sharex=False):
    """A new pyplot figure (so it shows inline in notebooks and with ``plt.show()``)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, 1, figsize=figsize, sharex=sharex, layout="constrained", squeeze=False)
    return fig, list(axes[:, 0])


# --- Figure 5(a): composite functions -----------------------------------------------


class CompositePanel:
    """Figure 5(a) on one axes: g1 and g2 over a cycle, strokes shaded, ``ud``/``uu`` marked."""

    def __init__(self, ax, n=721):
        from matplotlib.transforms import blended_transform_factory

        self.ax = ax
        self.phi = numpy.linspace(0.0, TWO_PI, n)
        ax.axvspan(0.0, math.pi, color=DOWNSTROKE_COLOR, lw=0, label="downstroke")
        ax.axvspan(math.pi, TWO_PI, color=UPSTROKE_COLOR, lw=0, label="upstroke")
        (self.g1_line,) = ax.plot([], [], color=G1_COLOR, lw=2.2, label=r"$g_1$: dihedral, tail bend")
        (self.g2_line,) = ax.plot([], [], color=G2_COLOR, lw=2.2, label=r"$g_2$: sweep, twists, spread")
        self.ud_line = ax.axhline(0.0, color="0.35", lw=0.8, ls="--")
        self.uu_line = ax.axhline(0.0, color="0.35", lw=0.8, ls=":")
        # The paper's checkpoints: g1 = uu at 0 and 2π, ud at π; g2 = ud at π/2, uu at 3π/2.
        (self.g1_points,) = ax.plot([], [], "o", color=G1_COLOR, ms=5, mec="k", mew=0.6, clip_on=False, zorder=3)
        (self.g2_points,) = ax.plot([], [], "s", color=G2_COLOR, ms=5, mec="k", mew=0.6, clip_on=False, zorder=3)
        right_edge = blended_transform_factory(ax.transAxes, ax.transData)
        self.ud_text = ax.text(1.01, 0.0, "", transform=right_edge, va="center", fontsize=9)
        self.uu_text = ax.text(1.01, 0.0, "", transform=right_edge, va="center", fontsize=9)
        ax.set_xlim(0.0, TWO_PI)
        ax.set_ylim(-0.05, 1.05)
        _pi_ticks(ax.xaxis)
        ax.set_xlabel(r"phase $\varphi$ (rad); 0 = start of the downstroke")
        ax.set_ylabel(r"$g_k$   (0 → $q_{lo}$, 1 → $q_{hi}$)")
        ax.set_title("Figure 5(a): composite functions (§4.1)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8, frameon=False)

    def update(self, ud, uu, highlight=None):
        """Redraw for parameters ``ud``, ``uu``; ``highlight`` ("g1"/"g2") thickens one curve."""
        phi = self.phi
        self.g1_line.set_data(phi, wb.g1(ud, uu, phi))
        self.g2_line.set_data(phi, wb.g2(ud, uu, phi))
        self.g1_line.set_linewidth(3.5 if highlight == "g1" else 2.2)
        self.g2_line.set_linewidth(3.5 if highlight == "g2" else 2.2)
        self.g1_points.set_data([0.0, math.pi, TWO_PI], [uu, ud, uu])
        self.g2_points.set_data([math.pi / 2, 3 * math.pi / 2], [ud, uu])
        self.ud_line.set_ydata([ud, ud])
        self.uu_line.set_ydata([uu, uu])
        # Side labels sit a little apart when ud and uu (nearly) coincide.
        nudge = 0.04 if abs(uu - ud) < 0.08 else 0.0
        low_is_ud = ud <= uu
        self.ud_text.set_position((1.01, ud - (nudge if low_is_ud else -nudge)))
        self.uu_text.set_position((1.01, uu + (nudge if low_is_ud else -nudge)))
        self.ud_text.set_text(f"$u^d$ = {ud:.2f}")
        self.uu_text.set_text(f"$u^u$ = {uu:.2f}")


def plot_composite_functions(ud=0.2, uu=0.8, ax=None):
    """Figure 5(a): the composite functions g1 and g2 over one cycle (§4.1).

    Parameters
    ----------
    ud, uu : float
        Downstroke and upstroke parameters, in [0, 1].
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Lines: g1, g2, the ``ud`` and ``uu`` levels, the checkpoints of g1
        (uu at 0 and 2π, ud at π) and of g2 (ud at π/2, uu at 3π/2).
    """
    if ax is None:
        _, (ax,) = _new_axes(figsize=(6.4, 4.4))
    CompositePanel(ax).update(ud, uu)
    return ax.figure


# --- Figure 5(b): phase transform ---------------------------------------------------


class PhasePanel:
    """Figure 5(b) on one axes: h(φ) for a fixed number of downstroke fractions."""

    def __init__(self, ax, n_curves, n=721, colors=None):
        self.ax = ax
        self.phi = numpy.linspace(0.0, TWO_PI, n)
        ax.plot([0.0, TWO_PI], [0.0, TWO_PI], color="0.6", lw=1, ls=":", label=r"$h(\varphi) = \varphi$ ($u = 0.5$)")
        ax.axhline(math.pi, color="0.6", lw=0.8, ls="--")
        colors = colors or [f"C{i}" for i in range(n_curves)]
        self.curves, self.drops, self.points = [], [], []
        for color in colors[:n_curves]:
            (curve,) = ax.plot([], [], color=color, lw=2)
            # Dotted drop from the knot to the axis: where the downstroke ends in real phase.
            (drop,) = ax.plot([], [], color=color, lw=0.8, ls=":")
            (point,) = ax.plot([], [], "o", color=color, mec="k", mew=0.6, ms=6)
            self.curves.append(curve)
            self.drops.append(drop)
            self.points.append(point)
        ax.set_xlim(0.0, TWO_PI)
        ax.set_ylim(0.0, TWO_PI)
        ax.set_aspect("equal")
        _pi_ticks(ax.xaxis)
        _pi_ticks(ax.yaxis)
        ax.set_xlabel(r"real phase $\varphi$ (rad) = $2\pi\, t / u_T$ from the downstroke's start")
        ax.set_ylabel(r"transformed phase $\varphi' = h(\varphi)$ (rad)")
        ax.set_title("Figure 5(b): phase transform (§4.2)")
        ax.text(
            0.97,
            0.03,
            "h(0) = 0,  h(2πu) = π,  h(2π) = 2π\nh'(0) = h'(2π) = 1",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            multialignment="left",
            fontsize=8,
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"},
        )

    def update(self, fractions, labels=None):
        """Redraw for the downstroke fractions ``fractions`` (one per curve).

        ``labels`` name the curves in the legend (default: their values).
        """
        labels = labels or [f"u = {u:.2f}: h(2π·{u:.2f}) = π" for u in fractions]
        for u, curve, drop, point in zip(fractions, self.curves, self.drops, self.points):
            knot = TWO_PI * u
            curve.set_data(self.phi, wb.phase_transform(self.phi, u))
            drop.set_data([knot, knot], [0.0, math.pi])
            point.set_data([knot], [math.pi])
        # The legend is rebuilt only when its labels change, so an app may keep it static.
        if [c.get_label() for c in self.curves] != list(labels):
            for curve, label in zip(self.curves, labels):
                curve.set_label(label)
            self.ax.legend(loc="upper left", fontsize=8)


def plot_phase_transform(fractions=(0.3, 0.5, 0.7), ax=None):
    """Figure 5(b): the phase transform h(φ) for several downstroke fractions (§4.2).

    Parameters
    ----------
    fractions : sequence of float
        Downstroke fractions ``u`` in :data:`~workbench.wingbeat.DOWNSTROKE_FRACTION_RANGE`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure is made when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Lines: the diagonal h(φ) = φ, the level h = π, then per fraction the
        curve, a dotted drop at φ = 2πu and the knot (2πu, π).

    Raises
    ------
    ParameterError
        If a fraction lies outside the allowed range.
    """
    fractions = [float(u) for u in fractions]
    for u in fractions:
        wb.check_downstroke_fraction(u, "fractions")
    if ax is None:
        _, (ax,) = _new_axes(figsize=(5.6, 5.6))
    PhasePanel(ax, len(fractions)).update(fractions)
    return ax.figure


# --- q*(t), q̇*(t) over a beat ------------------------------------------------------


class TargetsPanel:
    """q* and q̇* of a list of DOFs over one beat, on two axes, downstrokes shaded."""

    def __init__(self, ax_q, ax_qdot, dofs, n=401):
        self.ax_q, self.ax_qdot = ax_q, ax_qdot
        self.n = n
        self.spans = []
        for ax in (ax_q, ax_qdot):
            plain = ax.axvspan(0, 1, color=DOWNSTROKE_COLOR, lw=0, label="downstroke")
            hatched = ax.axvspan(0, 1, fc="none", ec=G2_COLOR, hatch="///", lw=0, alpha=0.5)
            self.spans.append((ax, plain, hatched))
            ax.grid(True, lw=0.4, alpha=0.6)
        self.q_lines = [ax_q.plot([], [], lw=2)[0] for _ in dofs]
        self.qdot_lines = [ax_qdot.plot([], [], lw=2)[0] for _ in dofs]
        ax_q.set_ylabel(r"$q^*$ (deg)")
        ax_qdot.set_ylabel(r"$\dot q^*$ (deg/s)")
        ax_qdot.set_xlabel("time since the beat's start (s); a beat starts and ends at mid-upstroke")
        self.set_dofs(dofs)

    def set_dofs(self, dofs):
        """Show other DOFs (as many as the panel was built with); call :meth:`update` next."""
        if len(dofs) != len(self.q_lines):
            raise wb.ParameterError("dofs", dofs, f"{len(self.q_lines)} DOF names, as when the panel was built")
        self.dofs = tuple(dofs)
        self.rows = [wb.CONTROLLED_DOFS.index(d) for d in self.dofs]
        functions = [joint_of(d).function for d in self.dofs]
        # The plain span shows the downstroke of the first DOF driven by u_α (g1 or
        # constant), else of the first g2 DOF; with both kinds shown, the hatched
        # span adds the g2 DOFs' own (u_β) downstroke.
        alpha_dofs = [d for d, f in zip(self.dofs, functions) if f != "g2"]
        beta_dofs = [d for d, f in zip(self.dofs, functions) if f == "g2"]
        self.plain_dof = (alpha_dofs or beta_dofs)[0]
        self.hatched_dof = beta_dofs[0] if alpha_dofs and beta_dofs else None
        for _, _, hatched in self.spans:
            hatched.set_visible(self.hatched_dof is not None)
            hatched.set_label(r"downstroke of $g_2$ DOFs ($u_\beta$)" if self.hatched_dof else "_hidden")
        for i, (dof, function) in enumerate(zip(self.dofs, functions)):
            color = f"C{i}" if len(self.dofs) > 1 else _COLORS[function]
            for line in (self.q_lines[i], self.qdot_lines[i]):
                line.set_color(color)
                line.set_label(f"{dof_label(dof)} [{function}]")
        self.ax_q.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)

    def update(self, params, limits=wb.DEFAULT_LIMITS):
        """Recompute the curves of beat ``params`` with joint limits ``limits``; returns the Targets."""
        t = numpy.linspace(0.0, params.duration, self.n)
        tg = wb.targets(params, t, limits)
        q, qdot = numpy.degrees(tg.q[self.rows]), numpy.degrees(tg.qdot[self.rows])
        for line, y in zip(self.q_lines, q):
            line.set_data(t, y)
        for line, y in zip(self.qdot_lines, qdot):
            line.set_data(t, y)
        for ax, plain, hatched in self.spans:
            set_span(plain, *downstroke_interval(params, self.plain_dof))
            if self.hatched_dof is not None:
                set_span(hatched, *downstroke_interval(params, self.hatched_dof))
            ax.set_xlim(0.0, params.duration)
        fit_ylim(self.ax_q, q)
        fit_ylim(self.ax_qdot, qdot)
        self.ax_q.set_title(
            f"desired joint angles over one beat: $u_T$ = {params.duration:.3f} s, "
            f"$u_\\alpha$ = {params.alpha:.2f}, $u_\\beta$ = {params.beta:.2f}",
            fontsize=10,
        )
        return tg


def plot_targets(params=None, limits=wb.DEFAULT_LIMITS, dofs=DEFAULT_TARGET_DOFS, axes=None):
    """q*(t) and q̇*(t) of chosen DOFs over one beat (§4.1–4.2), in degrees.

    Parameters
    ----------
    params : WingbeatParams, optional
        The beat; the module's default beat when omitted.
    limits : JointLimits
        Joint limits (``bird.limits``).
    dofs : sequence of str
        Names from :data:`~workbench.wingbeat.CONTROLLED_DOFS`.
    axes : pair of Axes, optional
        ``(ax_q, ax_qdot)`` to draw into; a new two-panel figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        One line per DOF on each of the two axes. The downstroke is shaded;
        when g1 and g2 DOFs are shown together, the g2 DOFs' own downstroke
        (``u_β``) is hatched.
    """
    params = wb.WingbeatParams() if params is None else params
    for dof in dofs:
        joint_of(dof)
    if axes is None:
        _, axes = _new_axes(2, figsize=(8.0, 5.6), sharex=True)
    TargetsPanel(axes[0], axes[1], dofs).update(params, limits)
    return axes[0].figure


# --- Figure 6: blending ---------------------------------------------------------------


def _half_width(first, second, half_width):
    """tb: as given, else wingbeat.blend's default (a quarter of the shorter beat)."""
    return wb.default_blend_half_width(first, second) if half_width is None else float(half_width)


class BlendJumps(NamedTuple):
    """How continuous the PD targets are at a transition (radians, rad/s), per DOF.

    Attributes
    ----------
    unblended_q, unblended_qdot : ndarray, shape (15,)
        ``|q*_B(tT) - q*_A(tT)|`` and the same of q̇*: the jumps if the second
        beat simply started at ``tT``.
    blended_q, blended_qdot : ndarray, shape (15,)
        The largest jump of the blended q*, q̇* across ``ts``, ``tT`` and ``te``
        (the only places where the blended curve could break), measured as
        ``|f(t + ε) - f(t - ε)|``. Continuity means these are of order ε times
        the next derivative.
    """

    unblended_q: numpy.ndarray
    unblended_qdot: numpy.ndarray
    blended_q: numpy.ndarray
    blended_qdot: numpy.ndarray


def blend_jumps(first, second, limits=wb.DEFAULT_LIMITS, half_width=None, eps=1e-9, weight="quintic") -> BlendJumps:
    """Measure the C0/C1 jumps of the PD targets at a transition, with and without blending (§4.3).

    Parameters
    ----------
    first, second : WingbeatParams
        Consecutive beats; the transition is at ``tT = first.duration``.
    limits : JointLimits
    half_width : float, optional
        ``tb`` (s); default as :func:`workbench.wingbeat.blend`.
    eps : float
        Half the gap (s) across which a jump is measured.
    weight : str
        The blend weight, a name of :data:`workbench.wingbeat.BLEND_WEIGHTS`
        (``"linear"``: q̇* jumps at ``ts`` and ``te``).

    Raises
    ------
    ParameterError
        If ``half_width`` is not allowed (see :func:`workbench.wingbeat.blend`).
    """
    tb = _half_width(first, second, half_width)
    t_transition = first.duration
    end_of_first = wb.targets(first, t_transition, limits)
    start_of_second = wb.targets(second, 0.0, limits)
    knots = numpy.array([t_transition - tb, t_transition, t_transition + tb])
    t = numpy.ravel(numpy.column_stack([knots - eps, knots + eps]))
    blended = wb.blend(first, second, t, limits, half_width=tb, weight=weight)
    return BlendJumps(
        numpy.abs(start_of_second.q - end_of_first.q),
        numpy.abs(start_of_second.qdot - end_of_first.qdot),
        numpy.abs(blended.q[:, 1::2] - blended.q[:, 0::2]).max(axis=1),
        numpy.abs(blended.qdot[:, 1::2] - blended.qdot[:, 0::2]).max(axis=1),
    )


class BlendPanel:
    """Figure 6 on two axes: q* and q̇* of one DOF across the transition of two beats."""

    def __init__(self, ax_q, ax_qdot, n=801, steady=False):
        # steady: keep the y-ranges under small changes (steady_ylim), for a blitting app
        self.steady = steady
        self.ax_q, self.ax_qdot, self.n = ax_q, ax_qdot, n
        self.title_size = 10.0  #: the title's font size (points), kept across updates; an app raises it to read at 9 pt
        self.lines = {}
        for ax in (ax_q, ax_qdot):
            region = ax.axvspan(0, 1, color="0.93", lw=0)
            # Blended curve first and thick, so the thin beat curves show on top of it.
            blended = ax.plot([], [], color=BLEND_COLOR, lw=5, alpha=0.55, solid_capstyle="butt", label="blended (PD target)")[0]
            a_own = ax.plot([], [], color=FIRST_COLOR, lw=1.4, label="beat A")[0]
            a_ext = ax.plot([], [], color=FIRST_COLOR, lw=1.4, ls=":", label="beat A, extended")[0]
            b_ext = ax.plot([], [], color=SECOND_COLOR, lw=1.4, ls=":", label="beat B, extended")[0]
            b_own = ax.plot([], [], color=SECOND_COLOR, lw=1.4, label="beat B")[0]
            marks = [ax.axvline(0, color="0.3", lw=0.9, ls=ls) for ls in ("--", "-", "--")]
            self.lines[ax] = (region, blended, a_own, a_ext, b_ext, b_own, marks)
        self.mark_texts = [
            ax_q.text(0, 1.01, name, transform=ax_q.get_xaxis_transform(), ha="center", va="bottom", fontsize=9)
            for name in ("$t_s$", "$t_T$", "$t_e$")
        ]
        ax_q.set_ylabel(r"$q^*$ (deg)")
        ax_qdot.set_ylabel(r"$\dot q^*$ (deg/s)")
        ax_qdot.set_xlabel("time since the start of beat A (s)")
        ax_q.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)

    def update(self, first, second, limits=wb.DEFAULT_LIMITS, dof="shoulder_dihedral_left", half_width=None, weight="quintic"):
        """Recompute for beats ``first`` (A) then ``second`` (B); raises ParameterError on a bad ``half_width`` or ``weight``."""
        joint_of(dof)  # a clear error for an unknown name
        row = wb.CONTROLLED_DOFS.index(dof)
        tb = _half_width(first, second, half_width)
        t_transition = first.duration
        ts, te = t_transition - tb, t_transition + tb
        end = first.duration + second.duration
        # The grid contains the knots so that each piece ends exactly on its mark.
        t = numpy.union1d(numpy.linspace(0.0, end, self.n), [ts, t_transition, te])
        blended = wb.blend(first, second, t, limits, half_width=tb, weight=weight)  # validates tb and weight first
        a = wb.targets(first, t, limits)
        b = wb.targets(second, t - t_transition, limits)
        pieces = {
            "a_own": t <= t_transition,
            "a_ext": (t >= t_transition) & (t <= te),
            "b_ext": (t >= ts) & (t <= t_transition),
            "b_own": t >= t_transition,
        }
        for ax, values in ((self.ax_q, "q"), (self.ax_qdot, "qdot")):
            region, blended_line, a_own, a_ext, b_ext, b_own, marks = self.lines[ax]
            ya, yb = numpy.degrees(getattr(a, values)[row]), numpy.degrees(getattr(b, values)[row])
            y_blend = numpy.degrees(getattr(blended, values)[row])
            blended_line.set_data(t, y_blend)
            for line, y, mask in ((a_own, ya, "a_own"), (a_ext, ya, "a_ext"), (b_ext, yb, "b_ext"), (b_own, yb, "b_own")):
                line.set_data(t, numpy.where(pieces[mask], y, numpy.nan))
            for mark, x in zip(marks, (ts, t_transition, te)):
                mark.set_xdata([x, x])
            set_span(region, ts, te)
            ax.set_xlim(0.0, end)
            shown = (y_blend, numpy.where(pieces["a_own"] | pieces["a_ext"], ya, numpy.nan), numpy.where(pieces["b_own"] | pieces["b_ext"], yb, numpy.nan))
            steady_ylim(ax, ax.get_ylim(), *shown) if self.steady else fit_ylim(ax, *shown)
        for text, x in zip(self.mark_texts, (ts, t_transition, te)):
            text.set_x(x)
        self.ax_q.set_title(f"Figure 6: blending two beats (§4.3), {dof_label(dof)}, $t_b$ = {tb:.3f} s, {weight} weight", fontsize=self.title_size, pad=16)
        return blended


def plot_blend(first=None, second=None, limits=wb.DEFAULT_LIMITS, dof="shoulder_dihedral_left", half_width=None, axes=None, weight="quintic"):
    """Figure 6: blending the PD targets of two consecutive beats (§4.3).

    Each beat's q* is drawn solid over its own beat and dotted where it is
    extended into the blend region; the blended curve is the thick red line;
    ``ts = tT - tb``, ``tT``, ``te = tT + tb`` are marked. The lower panel shows
    q̇*, which the blend keeps continuous (C1 of q*).

    Parameters
    ----------
    first, second : WingbeatParams, optional
        Beats A and B (defaults: the module's default beat, and a wider,
        faster one).
    limits : JointLimits
    dof : str
        A name from :data:`~workbench.wingbeat.CONTROLLED_DOFS`.
    half_width : float, optional
        ``tb`` (s); default as :func:`workbench.wingbeat.blend`.
    axes : pair of Axes, optional
        ``(ax_q, ax_qdot)`` to draw into.
    weight : str
        ``"quintic"`` (the workbench's C2 blend) or ``"linear"`` (w = x), see
        :data:`workbench.wingbeat.BLEND_WEIGHTS`.

    Returns
    -------
    matplotlib.figure.Figure
        On each axes: the blended curve, beat A solid and extended, beat B
        extended and solid, and three vertical marks (8 lines).

    Raises
    ------
    ParameterError
        If ``half_width`` is larger than half the shorter beat (or not positive).
    """
    first = wb.WingbeatParams() if first is None else first
    second = _default_second_beat() if second is None else second
    if axes is None:
        _, axes = _new_axes(2, figsize=(8.5, 6.0), sharex=True)
    BlendPanel(axes[0], axes[1]).update(first, second, limits, dof, half_width, weight)
    return axes[0].figure


def _default_second_beat():
    """A second beat unlike the default one: wider and higher dihedral, shorter, longer downstroke.

    Its dihedral's mid-upstroke (neutral) angle differs from the first beat's,
    so q* itself jumps at the transition, not only q̇*.
    """
    wing = dataclasses.replace(wb.DEFAULT_WING, dihedral=wb.Stroke(0.1, 1.0))
    return wb.WingbeatParams.symmetric(wing, duration=0.28, alpha=0.6, beta=0.6)


# --- widget apps (built with the toolkit, workbench.viz.apps) ---------------------------


def _bird_choices():
    """Dropdown options ``(label, name)``: the built-in default limits, then every bird file."""
    choices = [("default limits (reference estimates)", "")]
    try:
        from workbench import birds
    except ImportError:  # birds.py is optional here: the default limits still work
        return choices
    return choices + [(name, name) for name in birds.available_birds()]


def _load_bird(name):
    """``(limits, duration)`` of a bird, or the defaults for ``name == ""``."""
    if not name:
        return wb.DEFAULT_LIMITS, wb.WingbeatParams().duration
    from workbench import birds

    bird = birds.load_bird(name)
    return bird.limits, bird.default_wingbeat().duration


def _with_stroke(joint: Joint, ud, uu, **beat):
    """A symmetric beat with the parameter of ``joint`` set to ``(ud, uu)`` (``ud`` alone for a constant)."""
    if joint.param_field in {field for field, _, _ in wb.WING_FIELDS}:
        wing = dataclasses.replace(wb.DEFAULT_WING, **{joint.param_field: wb.Stroke(ud, uu)})
        return wb.WingbeatParams.symmetric(wing, **beat)
    value = wb.Stroke(ud, uu) if joint.function == "g1" else ud
    return wb.WingbeatParams.symmetric(**{joint.param_field: value}, **beat)


def explore_composite_functions(dof="shoulder_dihedral_left", ud=0.2, uu=0.8):
    """Live Figure 5(a) and the q*(t), q̇*(t) it makes for one DOF (§4.1).

    Sliders set ``ud`` and ``uu``; a dropdown picks the DOF (left wing and
    tail: the beat is symmetric, so the right wing moves the same); a range
    slider sets that DOF's joint limits in degrees; a bird dropdown loads a
    bird's limits and beat duration (:mod:`workbench.birds`, when present).
    The phase transform is off here (``u_α = u_β = 0.5``) so that q* shows
    g1 or g2 unchanged.

    Parameters
    ----------
    dof : str
        Initial DOF, a left-wing or tail name of :data:`~workbench.wingbeat.CONTROLLED_DOFS`.
    ud, uu : float
        Initial parameters.

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``ud``, ``uu``, ``dof``, ``limits``, ``bird``.
    """
    fig = app_figure((12.5, 4.9), dpi=APP_DPI)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.25], left=0.06, right=0.8, bottom=0.24, top=0.9, wspace=0.42, hspace=0.12)
    composite = CompositePanel(fig.add_subplot(grid[:, 0]))
    ax_q = fig.add_subplot(grid[0, 1])
    ax_qdot = fig.add_subplot(grid[1, 1], sharex=ax_q)
    ax_q.tick_params(labelbottom=False)
    panel = TargetsPanel(ax_q, ax_qdot, [dof])
    limit_lines = [ax_q.axhline(0.0, color="k", lw=0.8, ls="--", label=label) for label in (r"$q_{lo}$, $q_{hi}$", None)]
    ax_q.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)

    choices = [(f"{dof_label(d)}: {joint_of(d).symbol}, {joint_of(d).function}", d) for d in wb.CONTROLLED_DOFS if not d.endswith("_right")]
    controls = {
        "ud": slider("u_d (downstroke)", ud, 0.0, 1.0),
        "uu": slider("u_u (upstroke)", uu, 0.0, 1.0),
        "dof": widgets.Dropdown(options=choices, value=dof, description="DOF"),
        "limits": widgets.FloatRangeSlider(
            value=_limits_degrees(wb.DEFAULT_LIMITS, dof),
            min=-180.0,
            max=180.0,
            step=1.0,
            description="joint limits (deg)",
            readout_format=".0f",
            continuous_update=True,
            style={"description_width": "initial"},
            layout={"width": "430px"},
        ),
        "bird": widgets.Dropdown(options=_bird_choices(), value="", description="bird"),
    }
    # The limits being edited: the bird's, with the student's slider changes on top.
    state = {"limits": wb.DEFAULT_LIMITS, "duration": wb.WingbeatParams().duration}

    def update(app):
        joint = joint_of(controls["dof"].value)
        if panel.dofs != (controls["dof"].value,):
            panel.set_dofs([controls["dof"].value])
        lo, hi = (math.radians(v) for v in controls["limits"].value)
        limits = dataclasses.replace(state["limits"], **{joint.limit_field: (lo, hi)})  # may raise: shown
        state["limits"] = limits
        constant = joint.function == "constant"
        controls["uu"].disabled = constant
        ud_value, uu_value = controls["ud"].value, controls["uu"].value
        params = _with_stroke(joint, ud_value, uu_value, duration=state["duration"], alpha=0.5, beta=0.5)
        composite.update(ud_value, uu_value, highlight=joint.function)
        qdot_range = ax_qdot.get_ylim()
        panel.update(params, limits)
        steady_ylim(ax_qdot, qdot_range, panel.qdot_lines[0].get_ydata())
        for line, value in zip(limit_lines, (lo, hi)):
            line.set_ydata([math.degrees(value)] * 2)
        fit_ylim(ax_q, panel.q_lines[0].get_ydata(), [math.degrees(lo), math.degrees(hi)])
        name = dof_label(controls["dof"].value)
        if constant:
            title = f"{name}: constant, $q^* = q_{{lo}} + (q_{{hi}} - q_{{lo}})\\,u$ ($u$ = the $u_d$ slider)"
        else:
            title = f"{name}: $q^* = q_{{lo}} + (q_{{hi}} - q_{{lo}})\\,{joint.function}(u^d, u^u, \\varphi(t))$"
        ax_q.set_title(title, fontsize=10)
        app.readout.value = _composite_readout(joint, controls["dof"].value, limits, state["duration"])

    rows = [widgets.HBox([controls["ud"], controls["uu"]]), widgets.HBox([controls["dof"], controls["limits"], controls["bird"]])]
    note = "The model states joint limits in radians (1 rad = 57.3°); the slider shows degrees."
    # The q range follows the joint limits and the q̇ range is steady (steady_ylim): a u_d / u_u
    # move redraws only these artists over the cached axes (blitting, see WidgetAppBox).
    moving = [
        composite.g1_line,
        composite.g2_line,
        composite.g1_points,
        composite.g2_points,
        composite.ud_line,
        composite.uu_line,
        composite.ud_text,
        composite.uu_text,
        *panel.q_lines,
        *panel.qdot_lines,
        *limit_lines,
    ]
    app = make_app(fig, controls, update, rows, triggers=("ud", "uu", "limits"), moving=moving, error_note=note)

    def on_dof_or_bird(change):
        # A new DOF or bird puts its limits on the range slider first, then redraws once
        # (refreshing before would write the old DOF's slider values into the new DOF).
        if change.owner is controls["bird"]:
            try:
                state["limits"], state["duration"] = _load_bird(change.new)
            except WorkbenchError as err:
                app.status.value = error_html(err, "Check the bird file named in the message.")
                return
        with app.hold():
            controls["limits"].value = _limits_degrees(state["limits"], controls["dof"].value)

    controls["dof"].observe(on_dof_or_bird, names="value")
    controls["bird"].observe(on_dof_or_bird, names="value")
    return app


def _limits_degrees(limits, dof):
    return tuple(round(math.degrees(v), 1) for v in getattr(limits, joint_of(dof).limit_field))


def _composite_readout(joint, dof, limits, duration):
    notes = {
        "spread": "Elbow and wrist bend both follow u5 (the wing linkage). ",
        "arm_twist": "The arm-twist limits shrink linearly toward <code>shoulder_twist_folded</code> as the wing folds (u5). ",
    }
    lo, hi = (math.degrees(v) for v in getattr(limits, joint.limit_field))
    return (
        f"<small>{notes.get(joint.param_field, '')}{dof_label(dof)} uses {joint.symbol} and {joint.function}; "
        f"limits [{lo:.0f}°, {hi:.0f}°]; beat duration u<sub>T</sub> = {duration:.3f} s; "
        "phase transform off (u<sub>α</sub> = u<sub>β</sub> = 0.5, see lesson 02).</small>"
    )


def explore_phase_transform(params=None, limits=wb.DEFAULT_LIMITS):
    """Live Figure 5(b) and what the downstroke fractions do to all 15 DOFs (§4.2).

    Sliders set ``u_α`` (g1 DOFs: dihedral, tail bend) and ``u_β`` (g2
    DOFs). The left panel shows h for both; the small multiples show q* of
    every controllable DOF over one beat (blue g1, orange g2, grey constant)
    against the same beat with ``u_α = u_β = 0.5`` (dashed), each DOF's
    downstroke shaded. The downstroke/upstroke ratios are printed.

    Parameters
    ----------
    params : WingbeatParams, optional
        The beat whose fractions the sliders replace (the default beat if omitted).
    limits : JointLimits

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``u_alpha``, ``u_beta``.
    """
    # The default beat with a moving tail, so that every g1 DOF shows the timing.
    params = wb.WingbeatParams(tail_bend=wb.Stroke(0.35, 0.65)) if params is None else params
    fig = app_figure((15.0, 8.2), dpi=APP_DPI)
    outer = fig.add_gridspec(1, 2, width_ratios=[1.0, 2.6], left=0.05, right=0.99, bottom=0.08, top=0.93, wspace=0.13)
    phase = PhasePanel(fig.add_subplot(outer[0, 0]), 2, colors=[G1_COLOR, G2_COLOR])
    cells = outer[0, 1].subgridspec(3, 6, wspace=0.5, hspace=0.55)
    t = numpy.linspace(0.0, params.duration, 241)
    reference_q = numpy.degrees(wb.targets(params.replace(alpha=0.5, beta=0.5), t, limits).q)
    small = []
    for i, dof in enumerate(wb.CONTROLLED_DOFS):
        row, col = divmod(i, 6)  # left wing, right wing, tail
        small.append(_small_multiple(fig.add_subplot(cells[row, col]), dof, t / params.duration, reference_q[i], limits, bottom=row == 2 or col >= 3))
    labels = [r"$u_\alpha$: g1 DOFs", r"$u_\beta$: g2 DOFs"]
    notes_ax = fig.add_subplot(cells[2, 3:])
    notes_ax.axis("off")
    notes = notes_ax.text(0.02, 0.98, "", va="top", fontsize=11, transform=notes_ax.transAxes)
    fig.text(0.64, 0.012, "time over the beat $t / u_T$ (a beat starts at mid-upstroke); $q^*$ in degrees, axis range = joint limits", ha="center")
    phase.update([params.alpha, params.beta], labels)  # its legend, before the text sizes are checked
    enlarge_small_texts(fig)  # ticks and labels readable at the app's size (issue 14: 6 pt was not)

    controls = {
        "u_alpha": _wide_slider("u_α (g1: dihedral, tail bend)", params.alpha, *wb.DOWNSTROKE_FRACTION_RANGE),
        "u_beta": _wide_slider("u_β (g2: sweep, twists, spread)", params.beta, *wb.DOWNSTROKE_FRACTION_RANGE),
    }

    def update(app):
        alpha, beta = controls["u_alpha"].value, controls["u_beta"].value
        beat = params.replace(alpha=alpha, beta=beta)
        phase.update([alpha, beta], labels)
        q = numpy.degrees(wb.targets(beat, t, limits).q)
        for (dof, span, _, line), q_dof in zip(small, q):
            line.set_ydata(q_dof)
            start, end = downstroke_interval(beat, dof)
            set_span(span, start / beat.duration, end / beat.duration)
        ratio_alpha, ratio_beta = alpha / (1 - alpha), beta / (1 - beta)
        offset = math.pi * (alpha - beta)
        notes.set_text(
            f"$u_\\alpha$ = {alpha:.2f}, $u_\\beta$ = {beta:.2f}; downstroke / upstroke ratio\n"
            f"   g1 DOFs  $u_\\alpha/(1-u_\\alpha)$ = {ratio_alpha:.2f}\n"
            f"   g2 DOFs  $u_\\beta/(1-u_\\beta)$ = {ratio_beta:.2f}\n"
            f"g2 phase offset $\\pi(u_\\alpha - u_\\beta)$ = {offset:+.2f} rad\n"
            "blue g1, orange g2, grey constant;\ndashed: $u_\\alpha = u_\\beta = 0.5$; shaded: downstroke"
        )
        app.readout.value = (
            f"<b>downstroke/upstroke ratio</b>: g1 DOFs u<sub>α</sub>/(1−u<sub>α</sub>) = {ratio_alpha:.2f}, "
            f"g2 DOFs u<sub>β</sub>/(1−u<sub>β</sub>) = {ratio_beta:.2f}; "
            f"g2 phase offset π(u<sub>α</sub>−u<sub>β</sub>) = {offset:+.3f} rad"
        )

    # Every axis range here is fixed, so only these artists move (blitting, see WidgetAppBox).
    moving = [*phase.curves, *phase.drops, *phase.points, notes]
    moving += [artist for _, *artists in small for artist in artists]
    rows = [widgets.HBox([controls["u_alpha"], controls["u_beta"]])]
    return make_app(fig, controls, update, rows, moving=moving)


#: CSS width of a long slider label's box, px.
WIDE_LABEL_PX = 230
#: What a slider spends besides its label and track: the readout (64 px in ipywidgets 8) and margins, px.
SLIDER_CHROME_PX = 100
#: CSS width of a slider with a long label: label, a track of at least MIN_SLIDER_TRACK_PX with room to spare, readout.
WIDE_SLIDER_PX = WIDE_LABEL_PX + MIN_SLIDER_TRACK_PX + SLIDER_CHROME_PX + 40


def _wide_slider(description, value, lo, hi):
    """A slider whose long label has a box of its own, so the track keeps its length (issue 14).

    With the label's width left to fit its text, a long label took the
    slider's whole 300 px and left a track of about 10 px; here the track
    gets the rest of :data:`WIDE_SLIDER_PX`: at least ``MIN_SLIDER_TRACK_PX``.
    """
    return slider(description, value, lo, hi, width=f"{WIDE_SLIDER_PX}px", label_width=f"{WIDE_LABEL_PX}px")


def _small_label(dof: str) -> str:
    """A small multiple's title: ``"shoulder_dihedral_left"`` -> ``"sh. dihedral L"``."""
    name = dof.replace("shoulder_", "sh. ").replace("_left", " L").replace("_right", " R")
    return name.replace("_", " ")


def _small_multiple(ax, dof, x, reference, limits, bottom):
    """One DOF's panel of :func:`explore_phase_transform`: ``(dof, span, reference line, line)``.

    The reference line does not move, but it is returned with the moving
    artists so that it is drawn after (above) the moving span.
    """
    joint = joint_of(dof)
    span = ax.axvspan(0, 1, color=DOWNSTROKE_COLOR, lw=0)
    (reference_line,) = ax.plot(x, reference, color="0.55", lw=1, ls="--")
    (line,) = ax.plot(x, reference, color=_COLORS[joint.function], lw=1.8)
    lo, hi = (math.degrees(v) for v in getattr(limits, joint.limit_field))
    # Fixed axes (the joint range): no autoscaling on every slider move.
    ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    ax.set_xlim(0.0, 1.0)
    ax.set_yticks([lo, hi])
    ax.set_xticks([0.0, 0.5, 1.0])
    ax.set_xticklabels(["0", "½", "1"])
    ax.tick_params(length=2, pad=1, labelbottom=bottom)
    ax.set_title(_small_label(dof), pad=2)
    return dof, span, reference_line, line


def explore_blending(limits=wb.DEFAULT_LIMITS, dof="shoulder_dihedral_left"):
    """Live Figure 6 with a C0/C1 check of the blended PD targets (§4.3).

    Two beats, A then B, each with sliders for the arm dihedral ``u1`` (down,
    up), the duration ``uT`` and the downstroke fraction (``u_α = u_β``
    here); a slider for the blend half-width ``tb``; a DOF dropdown. The
    readout gives the jumps of q* and q̇* at the transition without blending
    and the largest jump of the blended curves across ``ts``, ``tT``, ``te``
    (:func:`blend_jumps`). A ``tb`` over half the shorter beat shows the
    model's error message.

    Parameters
    ----------
    limits : JointLimits
    dof : str
        Initial DOF, a name of :data:`~workbench.wingbeat.CONTROLLED_DOFS`.

    Returns
    -------
    WidgetAppBox
        ``.controls``: ``A_dihedral_down``, ``A_dihedral_up``, ``A_duration``,
        ``A_alpha``, the same for ``B``, ``tb``, ``dof``, ``weight`` (``"quintic"``
        or ``"linear"``: the blend weight, :data:`workbench.wingbeat.BLEND_WEIGHTS`).
    """
    fig = app_figure((11.5, 6.2), dpi=APP_DPI)
    ax_q = fig.add_subplot(2, 1, 1)
    ax_qdot = fig.add_subplot(2, 1, 2, sharex=ax_q)
    fig.subplots_adjust(left=0.08, right=0.8, bottom=0.09, top=0.9, hspace=0.1)
    ax_q.tick_params(labelbottom=False)
    panel = BlendPanel(ax_q, ax_qdot, steady=True)
    enlarge_small_texts(fig)  # legend, marks, ticks and labels at 9 pt or more on screen (issue 14: 6.7-8.3 pt)
    panel.title_size = MIN_TEXT_PT * CSS_DPI / APP_DPI

    defaults = {"A": wb.WingbeatParams(), "B": _default_second_beat()}
    controls, columns = {}, []
    for name, beat in defaults.items():
        own = {
            f"{name}_dihedral_down": _blend_slider(f"{name}: u1 down", beat.left.dihedral.down, 0.0, 1.0),
            f"{name}_dihedral_up": _blend_slider(f"{name}: u1 up", beat.left.dihedral.up, 0.0, 1.0),
            f"{name}_duration": _blend_slider(f"{name}: u_T (s)", beat.duration, 0.05, 1.0),
            f"{name}_alpha": _blend_slider(f"{name}: u_α = u_β", beat.alpha, *wb.DOWNSTROKE_FRACTION_RANGE),
        }
        controls.update(own)
        columns.append(widgets.VBox([widgets.HTML(f"<b>beat {name}</b>"), *own.values()]))
    controls["tb"] = _blend_slider("t_b (s)", 0.06, 0.005, 0.3, step=0.005, fmt=".3f")
    controls["dof"] = widgets.Dropdown(options=[(dof_label(d), d) for d in wb.CONTROLLED_DOFS], value=dof, description="DOF")
    controls["weight"] = widgets.ToggleButtons(
        options=[("quintic (C2)", "quintic"), ("linear w = x", "linear")], value="quintic", description="weight",
        tooltips=["w = 6x⁵ − 15x⁴ + 10x³: the workbench's blend", "w = x: q* continuous, q̇* jumps at t_s and t_e"],
        style={"button_width": "110px"},
    )

    def beat(name):
        value = lambda key: controls[f"{name}_{key}"].value  # noqa: E731
        wing = dataclasses.replace(wb.DEFAULT_WING, dihedral=wb.Stroke(value("dihedral_down"), value("dihedral_up")))
        return defaults[name].replace(left=wing, right=wing, duration=value("duration"), alpha=value("alpha"), beta=value("alpha"))

    def update(app):
        first, second = beat("A"), beat("B")
        tb, dof_name, weight = controls["tb"].value, controls["dof"].value, controls["weight"].value
        panel.update(first, second, limits, dof_name, tb, weight)
        app.readout.value = _jumps_html(blend_jumps(first, second, limits, tb, weight=weight), dof_name, weight)

    blend_row = widgets.VBox([widgets.HTML("<b>blend</b>"), widgets.HBox([controls["tb"], controls["dof"]]), controls["weight"]])
    # The curves, spans, marks and legends are redrawn over the cached axes (blitting, WidgetAppBox).
    # Beats A and B side by side and the blend below: three columns left 120-160 px slider tracks (issue 14).
    return make_app(fig, controls, update, [widgets.HBox(columns), blend_row], moving=content_artists(fig))


#: The blending app's sliders: a label box of BLEND_LABEL_PX, then a track of at least MIN_SLIDER_TRACK_PX.
BLEND_LABEL_PX = 110


def _blend_slider(description, value, lo, hi, step=0.01, fmt=".2f"):
    width = BLEND_LABEL_PX + MIN_SLIDER_TRACK_PX + SLIDER_CHROME_PX + 10
    return slider(description, value, lo, hi, step, fmt, width=f"{width}px", label_width=f"{BLEND_LABEL_PX}px")


def _jumps_html(jumps: BlendJumps, dof: str, weight: str = "quintic") -> str:
    i = wb.CONTROLLED_DOFS.index(dof)
    deg = math.degrees
    return (
        "<table style='font-size:90%'>"
        "<tr><th></th><th>jump of q* (deg)</th><th>jump of q̇* (deg/s)</th></tr>"
        f"<tr><td>{dof_label(dof)}, no blending (at t<sub>T</sub>)</td>"
        f"<td>{deg(jumps.unblended_q[i]):.3g}</td><td>{deg(jumps.unblended_qdot[i]):.3g}</td></tr>"
        f"<tr><td>{dof_label(dof)}, blended (largest across t<sub>s</sub>, t<sub>T</sub>, t<sub>e</sub>)</td>"
        f"<td>{deg(jumps.blended_q[i]):.2g}</td><td>{deg(jumps.blended_qdot[i]):.2g}</td></tr>"
        f"<tr><td>all 15 DOFs, blended (largest)</td>"
        f"<td>{deg(jumps.blended_q.max()):.2g}</td><td>{deg(jumps.blended_qdot.max()):.2g}</td></tr>"
        "</table><small>Blended jumps are measured across ±1 ns: of the order of 1 ns times the next "
        + (
            "derivative, i.e. no jump: q* and q̇* are continuous (q* is C1).</small>"
            if weight == "quintic"
            else "derivative for q*, which stays continuous; q̇* jumps by ẇ (q*<sub>B</sub> − q*<sub>A</sub>) at t<sub>s</sub> "
            "and t<sub>e</sub>, where the ramp's slope 1/(2 t<sub>b</sub>) starts and stops (linear weight: q* only C0).</small>"
        )
    )
