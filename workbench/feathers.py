"""Flight feathers: attachment, first-order bending and twist, aerodynamic wrenches (§4, §4.4).

Built once from a bird's ``[feathers]`` table (:class:`workbench.birds.FeatherParams`)
and its skeleton, a :class:`FeatherModel` gives, at a state of the bird, the
aerodynamic wrench of every vane segment on the link that carries it and the
rates of the feather states. Everything that takes a state evaluates on numpy
arrays and, through :mod:`workbench.np`, on CasADi ``SX``/``MX`` symbols with
the same numbers, so the simulator can trace and compile it.

The model
---------
* **Rows** (§4). Per wing (the LEFT one described in the bird file, the
  right one its mirror image across the trunk's x-z plane, like the
  skeleton): the primaries rooted along the hand link (carpometacarpus and,
  for fractions beyond 1, the digits), the secondaries (tertials included)
  rooted along the ulna but carried by ``forearm_2``, the forearm's twist
  link, so they twist with it (roots at negative ``y`` of that frame lie on
  ``forearm_1``'s bone, which the twist axis continues). The rectrices are
  rooted across the end of ``tail_1`` and carried by ``tail_2``; the tail is
  two mirror-image halves. Their roots sit evenly across the tail's base
  (``2 root_halfwidth`` wide), at the centres of equal strips: rectrix ``k``
  of a half (0 = central) at ``root_halfwidth (k + 1/2) / n`` from the
  centre line, ``n`` rectrices a half.
* **Attachment** (§4: 2-DOF joints driven kinematically by the wing's
  joints). Each feather's shaft lies in its link's x-y plane at the **fan
  angle** ``φ`` from the growth direction (-x) toward the bone (+y outward):
  ``e = (-cos φ, sin φ, 0)``; the vane is then rotated about the shaft by the
  **incidence** ``ι`` (leading, outer-vane side up). Both interpolate between
  a folded and a spread layout with the wing's spread
  ``σ = smoothstep(clip(((q_e - lo_e)/(hi_e - lo_e) + (q_w - lo_w)/(hi_w - lo_w)) / 2, 0, 1))``,
  the mean of the elbow and wrist bends relative to their limits
  (``bird.limits.elbow_bend``, ``wrist_bend``; the same linkage that lets u5
  drive both, §4.1). The smoothstep ``3σ² - 2σ³`` makes the clip C1. Rectrix
  ``k`` of a half (0 = central) fans to ``tail_spread * (k + 1/2) / (n - 1/2)``:
  **the tail spread is the outermost rectrix's angle from the centre line**,
  the rectrices evenly spaced in angle.
* **Vane segments**: each feather's vane is cut into ``K`` equal segments
  along the shaft (``segments_per_feather``), flat rectangles of the
  feather's width. A primary's vane lies ``outer_vane_fraction * width`` on
  the outer (leading) side of the shaft, the rest behind it; the others are
  centred on the shaft.
* **Bending** (§4). Segment ``j`` bends about an axis at its root, across the
  shaft in the vane plane, by ``θ_j`` (positive = dorsal/up), cumulative
  along the feather: segment ``j``'s shaft is ``e`` rotated by
  ``θ_0 + ... + θ_j`` toward the dorsal normal. Massless and fully damped:
  ``c_j θ̇_j = τ_j - k_j (1 + (θ_j/θ_ref)²) θ_j``, ``τ_j`` the aerodynamic
  moment about that axis of the forces on segment ``j`` and all segments
  outboard of it.
  ``k_j = k0 * (w l²)/(w l²)_ref * (K - j)²``: under a uniform pressure every
  segment of every feather of a row then bends by the same angle (the moment
  about segment ``j``'s root grows as the square of the outboard length,
  times ``w``), the bird file's ``k0`` being the tip segment's of the row's
  largest feather. ``c_j = τ_b k_j``: one time constant ``τ_b`` per row.
* **Twist** of the primaries about the shaft (§4, Figure 3): the
  aerodynamic centre (a quarter of the vane width behind its leading edge)
  lies ``lever = (outer_vane_fraction - 1/4) * width`` ahead of the shaft
  (negative: behind it, for the bundled birds' narrow outer vanes), so the
  normal force ``N`` twists the feather: ``τ_ψ = lever * Σ_j N_j``,
  ``c_t ψ̇ = τ_ψ - k_t (1 + (ψ/ψ_ref)²) ψ`` (positive = leading edge up),
  ``k_t`` scaled by ``w² l`` like ``k_j``. With the centre behind the shaft,
  the downstroke's upward load twists the leading edge down and the
  upstroke's downward load twists it up: both unload the vane, and on the
  upstroke the primaries rotate like the slats of a blind, opening gaps
  between them and cutting the drag (Figure 3, Norberg 1990).
* **Aerodynamics** (§4.4) per segment: the velocity of its aerodynamic centre
  (the link's velocity at that point; the bending and twist rates'
  contribution is neglected: the feathers are massless and follow the load
  within a few milliseconds), air velocity = wind - that velocity, the
  segment's dorsal normal after incidence, twist and bend,
  :func:`workbench.aero.forces_from_components` (the kernel of :func:`workbench.aero.segment_forces`) with the bird's ``lift`` / ``drag``
  curves and the overlap scale of the segment's row,
  :func:`workbench.aero.overlap_scale` of the current (bent) roots and tips,
  so it changes as the wing folds and the tail fans. The rectrices are one
  row across both halves. The forces act at the aerodynamic centres; each
  link's wrench is summed in its frame about its origin (the ``f_ext``
  convention of :mod:`workbench.dynamics`).

Stiffness and the time step
---------------------------
The feather law's local rate is ``(k_eff + k_aero) / c`` with
``k_eff = k0 (1 + 3 (θ/θ_ref)²)`` and ``k_aero`` the aerodynamic stiffness
(bending up unloads a segment, adding to ``k``; of order ``c_l' θ / c_l``
times ``k``, about 0.5 at cruise). The simulator's semi-implicit Euler steps
the springs implicitly (:meth:`FeatherModel.evaluate` gives ``k_eff / c``),
so only the aerodynamic part is explicit; RK4 steps the whole law
explicitly, stable for ``dt * rate`` up to about 2.8. The bundled birds use
``τ_b = c/k0 = 10 dt``, so ``dt k0/c = 0.1`` (tests check the spectral radius
of the feather Jacobian times ``dt`` at cruise, :meth:`FeatherModel.feather_jacobian`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from types import MappingProxyType
from typing import Mapping, Protocol, runtime_checkable

import casadi as _ca
import numpy as _numpy

from workbench import np
from workbench.aero import AIR_DENSITY, forces_from_components, overlap_scale, wing_area
from workbench.birds import FEATHER_ROWS, Bird, FeatherParams
from workbench.dynamics import forward_kinematics
from workbench.errors import ParameterError
from workbench.spatial import mm, rotation_about_axis, skew

__all__ = ["ROW_LINKS", "ROW_LABELS", "FeatherModelProtocol", "FeatherModel", "NoFeathers", "FeatherGeometry", "SegmentLoads", "build_feathers", "link_velocities", "wing_spread"]

#: The link each row hangs on (side-less).
ROW_LINKS: Mapping[str, str] = MappingProxyType({"primaries": "hand", "secondaries": "forearm_2", "rectrices": "tail_2"})

#: Singular labels used in state names ("primary_3_left.bend_1").
ROW_LABELS: Mapping[str, str] = MappingProxyType({"primaries": "primary", "secondaries": "secondary", "rectrices": "rectrix"})

_SIDES = ("left", "right")


# --- small shim helpers -----------------------------------------------------------


def _smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


# --- kinematics ---------------------------------------------------------------------


def link_velocities(tree, q, v):
    """Each body's origin velocity and angular velocity, both in the body's own frame.

    The recursion ``ω_i = Eᵀ ω_p + a_i q̇_i``, ``u_i = Eᵀ (u_p + ω_p × t_i)``
    (``E`` the joint rotation parent -> body, ``t_i`` the joint's position in
    the parent frame, ``a_i`` its axis), starting from the trunk's ``v[:3]``,
    ``v[3:6]`` (trunk frame, :mod:`workbench.dynamics`).

    Returns
    -------
    list of (u, w) per body: numpy (3,) or CasADi (3, 1).
    """
    sym = np.is_casadi(q, v)
    col = (lambda x: x) if not sym else (lambda x: x if np.is_casadi(x) else _ca.DM(_numpy.asarray(x, dtype=float).reshape(-1, 1)))
    if sym:  # a numpy one beside a CasADi one becomes a DM column; CasADi rows are read as columns
        q, v = (a if a.shape[1] == 1 else a.T for a in (col(q), col(v)))
    else:
        q = _numpy.asarray(q, dtype=float).reshape(-1)
        v = _numpy.asarray(v, dtype=float).reshape(-1)
    out = [(v[0:3], v[3:6])]
    for i in range(1, tree.n_bodies):
        b = tree.bodies[i]
        E = mm(_numpy.array(b.rotation), rotation_about_axis(b.axis, q[6 + i]))
        u_p, w_p = out[b.parent]
        ET = E.T
        w = mm(ET, w_p) + col(_numpy.array(b.axis)) * v[5 + i]
        u = mm(ET, u_p + mm(skew(w_p), _numpy.array(b.translation)))
        out.append((u, w))
    return out


def wing_spread(q, skeleton, side):
    """The wing's spread ``σ`` in [0, 1] (smoothstep of the mean relative elbow and wrist bend; 1 = spread)."""
    from workbench.wingbeat import CONTROLLED_DOFS

    lim = skeleton.bird.limits
    parts = []
    for joint, (lo, hi) in (("elbow_bend", lim.elbow_bend), ("wrist_bend", lim.wrist_bend)):
        j = skeleton.tree_joint[CONTROLLED_DOFS.index(f"{joint}_{side}")]
        parts.append((q[7 + j] - lo) / (hi - lo))
    return _smoothstep(0.5 * (parts[0] + parts[1]))


# --- small vector algebra on component tuples -------------------------------------------
#
# A vector is a tuple (x, y, z) of numpy arrays (one entry per feather of a
# group) or of CasADi scalars (one feather, inside the mapped step function):
# the same kernel below then serves both evaluators.


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _mul(s, a):
    return (s * a[0], s * a[1], s * a[2])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


# --- per-feather constants --------------------------------------------------------------

#: Columns of a group's constant table (:attr:`_Group.consts`), then ``k_1 .. k_K``,
#: then, for twisting rows, :data:`_TWIST_CONSTANTS`.
_CONSTANTS = ("root_x", "root_y", "root_z", "h", "area", "fan0", "fan1", "inc0", "inc1", "mirror_y", "lever", "inv_theta_ref")
_TWIST_CONSTANTS = ("kt", "inv_psi_ref")


class _Columns:
    """Named access to a constant table: numpy (F, n) -> columns (F,); CasADi (n, 1) -> scalars."""

    def __init__(self, c, K, twist):
        names = _CONSTANTS + tuple(f"k_{j}" for j in range(K)) + (_TWIST_CONSTANTS if twist else ())
        get = (lambda i: c[i]) if np.is_casadi(c) else (lambda i: c[:, i])
        for i, name in enumerate(names):
            setattr(self, name, get(i))
        self.k = [getattr(self, f"k_{j}") for j in range(K)]


def _column(x, j):
    """Column ``j`` of a per-feather table: numpy (F, n) -> (F,); CasADi (n, 1) -> scalar."""
    return x[j] if np.is_casadi(x) else x[:, j]


# --- the feather kernel (§4): frame, bent segments, loads and state rates ---------------


def _feather_frame(c, drive, psi):
    """Shaft ``e``, vane normal ``nb``, outer side ``ob`` (link frame) and bend axis, before bending.

    The fan angle ``φ = fan0 + fan1 * drive`` and the incidence
    ``ι = inc0 + inc1 * drive`` (``drive``: the wing's spread σ, or the tail
    spread for the rectrices), the twist ``ψ`` added to the incidence.
    """
    phi = c.fan0 + c.fan1 * drive
    beta = c.inc0 + c.inc1 * drive + psi
    cp, sp = np.cos(phi), np.sin(phi)
    e = (-cp, c.mirror_y * sp, 0.0)
    ox, oy = sp, c.mirror_y * cp  # outer side in the vane plane, before incidence/twist
    cb, sb = np.cos(beta), np.sin(beta)
    ob = (cb * ox, cb * oy, sb)
    nb = (-sb * ox, -sb * oy, cb)
    return e, nb, ob, _cross(e, nb)


def _feather_segments(c, e, nb, ob, theta):
    """Per vane segment: root, tip, aerodynamic centre and dorsal normal, bends cumulative (§4)."""
    P = (c.root_x, c.root_y, c.root_z)
    Theta = 0.0
    out = []
    for j in range(len(c.k)):
        Theta = Theta + _column(theta, j)
        cT, sT = np.cos(Theta), np.sin(Theta)
        e_j = _add(_mul(cT, e), _mul(sT, nb))
        n_j = _sub(_mul(cT, nb), _mul(sT, e))
        tip = _add(P, _mul(c.h, e_j))
        ac = _add(_add(P, _mul(0.5 * c.h, e_j)), _mul(c.lever, ob))
        out.append((P, tip, ac, n_j))
        P = tip
    return out


def _feather_loads(c, drive, theta, psi, u, w, wind_b, rho, cl, cd, twist, detail=False):
    """One feather's unscaled aerodynamic load and spring torques (§4, §4.4); numpy: a whole group.

    ``u``, ``w``: the link's origin velocity and angular velocity, ``wind_b``
    the wind, all in the link frame. The forces are linear in the row's
    overlap scale ``s`` (§4.4), which depends on every feather's tip, so they
    are computed here for ``s = 1`` together with the tip, and scaled after
    (:func:`_rate`). Returns ``(tip, force, moment about the link origin,
    load torques, spring torques, spring slopes, details, backward speed)``: per bend ``j`` the aerodynamic moment
    ``τ_j`` of segment ``j`` and all outboard of it about ``j``'s bend axis
    and ``k_j (1 + (θ_j/θ_ref)²) θ_j``, then for a twisting feather the twist's
    ``lever · Σ N`` and ``k_t (1 + (ψ/ψ_ref)²) ψ``; the slopes are those
    springs' derivatives ``k (1 + 3 (θ/θ_ref)²)``. With ``detail``, per
    segment ``(centre, lift, drag, θ)`` (unscaled, link frame). ``backward``
    is §5.1's ``b_j``: the end vane segment's speed through the air along its
    shaft (root to tip), 0 when it moves the other way.
    """
    e, nb, ob, axis = _feather_frame(c, drive, psi)
    segs = _feather_segments(c, e, nb, ob, theta)
    half_rho_a = 0.5 * rho * c.area
    forces, moments, details = [], [], []
    normal_sum = 0.0
    for P, tip, ac, n_j in segs:
        v_air = _sub(wind_b, _add(u, _cross(w, ac)))
        lift, drag, aoa = forces_from_components(v_air, n_j, half_rho_a, cl, cd)
        F = _add(lift, drag)
        forces.append(F)
        moments.append(_cross(ac, F))
        if twist:
            normal_sum = normal_sum + _dot(F, n_j)
        if detail:
            details.append((ac, lift, drag, aoa))
    # §5.1 E_f: the speed b of the end vane segment through the air along its shaft (the
    # feather's "backward", root to tip), positive when it moves that way, else 0.
    P_end, tip_end, ac_end, _ = segs[-1]
    shaft_end = _mul(1.0 / c.h, _sub(tip_end, P_end))
    v_air_end = _sub(wind_b, _add(u, _cross(w, ac_end)))
    backward = np.maximum(-_dot(v_air_end, shaft_end), 0.0)
    # Suffix sums: the load outboard of each segment's root bends it.
    load, spring, slope = [None] * len(segs), [None] * len(segs), [None] * len(segs)
    SF, SM = forces[-1], moments[-1]
    for j in range(len(segs) - 1, -1, -1):
        if j < len(segs) - 1:
            SF, SM = _add(SF, forces[j]), _add(SM, moments[j])
        load[j] = _dot(_sub(SM, _cross(segs[j][0], SF)), axis)
        th = _column(theta, j)
        r = th * c.inv_theta_ref
        spring[j] = c.k[j] * (1.0 + r * r) * th
        slope[j] = c.k[j] * (1.0 + 3.0 * r * r)  # d(spring)/dθ, for the linearly implicit step
    if twist:
        r = psi * c.inv_psi_ref
        load.append(c.lever * normal_sum)
        spring.append(c.kt * (1.0 + r * r) * psi)
        slope.append(c.kt * (1.0 + 3.0 * r * r))
    return segs[-1][1], SF, SM, load, spring, slope, details, backward


def _rate(load, spring, scale, inv_damping):
    """The massless, fully damped laws (§4): ``c θ̇ = s τ - k (1 + (θ/θ_ref)²) θ`` (twist alike)."""
    return (scale * load - spring) * inv_damping


# --- one row on one side ------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class _Group:
    """One feather row on one side: a wing's row, or one half of the tail (constants, numpy)."""

    row: str
    side: str
    body: int  # tree index of the carrying link
    mirror: bool
    roots: _numpy.ndarray  # (F, 3), link frame (mirrored on the right)
    lengths: _numpy.ndarray  # (F,)
    widths: _numpy.ndarray
    fan_a: _numpy.ndarray  # folded fan angle; the tail: per-feather fraction of the spread
    fan_b: _numpy.ndarray  # spread fan angle (unused for the tail)
    inc_a: _numpy.ndarray
    inc_b: _numpy.ndarray
    outer: _numpy.ndarray  # share of the width on the outer side of the shaft
    lever: _numpy.ndarray  # aerodynamic centre ahead of the shaft (twist lever), m
    k: _numpy.ndarray  # (F, K) bend stiffness
    theta_ref: float
    tau_b: float
    kt: _numpy.ndarray | None  # (F,) twist stiffness
    psi_ref: float | None
    tau_t: float | None
    bend_idx: _numpy.ndarray  # (F, K) state indices
    twist_idx: _numpy.ndarray | None  # (F,)
    segments: int

    @property
    def name(self) -> str:
        return f"{self.row}_{self.side}"

    @property
    def count(self) -> int:
        return len(self.lengths)

    @property
    def twist(self) -> bool:
        return self.twist_idx is not None

    @property
    def areas(self) -> _numpy.ndarray:
        """Segment areas (F, K), m²."""
        return _numpy.repeat((self.widths * self.lengths / self.segments)[:, None], self.segments, axis=1)

    @property
    def consts(self) -> _numpy.ndarray:
        """The kernel's constant table (F, n): :data:`_CONSTANTS`, ``k_j``, twist constants."""
        F = self.count
        full = lambda a: _numpy.broadcast_to(_numpy.asarray(a, dtype=float), (F,))  # noqa: E731
        tail = self.row == "rectrices"
        cols = [
            self.roots[:, 0],
            self.roots[:, 1],
            self.roots[:, 2],
            self.lengths / self.segments,
            self.widths * self.lengths / self.segments,
            full(0.0) if tail else self.fan_a,
            self.fan_a if tail else self.fan_b - self.fan_a,  # the tail fans with the spread
            self.inc_a,
            self.inc_b - self.inc_a,
            full(-1.0 if self.mirror else 1.0),
            self.lever,
            full(1.0 / self.theta_ref),
        ]
        cols += [self.k[:, j] for j in range(self.segments)]
        if self.twist:
            cols += [self.kt, full(1.0 / self.psi_ref)]
        return _numpy.column_stack([full(col) for col in cols])

    @property
    def inv_damping(self) -> _numpy.ndarray:
        """``1 / c`` per state (F, K [+ 1]): ``c = τ_b k_j`` per bend, ``τ_t k_t`` for the twist."""
        inv = 1.0 / (self.tau_b * self.k)
        if self.twist:
            inv = _numpy.column_stack([inv, 1.0 / (self.tau_t * self.kt)])
        return inv

    def states(self, x):
        """Bend angles (F, K) and twist (F,) or 0 of this group from a numpy state vector."""
        return x[self.bend_idx], (x[self.twist_idx] if self.twist else 0.0)


@dataclasses.dataclass(frozen=True)
class FeatherGeometry:
    """Feather geometry at one state, world frame (numpy), for plots and animation.

    Attributes
    ----------
    corners : Mapping[str, ndarray (F, K, 4, 3)]
        Per group (``"primaries_left"``, ..., ``"rectrices_right"`` for the
        tail's halves): each segment's corners, root-outer, tip-outer,
        tip-inner, root-inner, m.
    roots, tips : Mapping[str, ndarray (F, 3)]
        Each feather's root and (bent) tip, m.
    shafts : Mapping[str, ndarray (F, K + 1, 3)]
        Points along each (bent) shaft, m.
    areas : Mapping[str, float]
        Wing area of each row (Figure 7's ``a_p``, ``a_s``; the whole tail
        for ``"rectrices"``), m²: keys ``primaries_left``, ``primaries_right``,
        ``secondaries_left``, ``secondaries_right``, ``rectrices``.
    scales : Mapping[str, float]
        The overlap scale of each of those rows.
    """

    corners: Mapping[str, _numpy.ndarray]
    roots: Mapping[str, _numpy.ndarray]
    tips: Mapping[str, _numpy.ndarray]
    shafts: Mapping[str, _numpy.ndarray]
    areas: Mapping[str, float]
    scales: Mapping[str, float]

    @property
    def wing_area(self) -> float:
        """Both wings' area from the overlap polygons (primaries + secondaries), m²."""
        return float(sum(a for k, a in self.areas.items() if not k.startswith("rectrices")))

    def span(self) -> float:
        """Largest lateral (world y) extent of the wings' segment corners, m."""
        ys = [c[..., 1].ravel() for k, c in self.corners.items() if not k.startswith("rectrices")]
        ys = _numpy.concatenate(ys)
        return float(ys.max() - ys.min())


@dataclasses.dataclass(frozen=True)
class SegmentLoads:
    """The aerodynamic load on every vane segment of one group at one state, world frame (numpy).

    Attributes
    ----------
    centres : ndarray (F, K, 3)
        Aerodynamic centres, m.
    lift, drag : ndarray (F, K, 3)
        Forces, N.
    angle_of_attack : ndarray (F, K)
        rad (§4.4).
    """

    centres: _numpy.ndarray
    lift: _numpy.ndarray
    drag: _numpy.ndarray
    angle_of_attack: _numpy.ndarray

    @property
    def force(self) -> _numpy.ndarray:
        """Lift + drag per segment (F, K, 3), N."""
        return self.lift + self.drag

    @property
    def feather_force(self) -> _numpy.ndarray:
        """Total force of each feather (F, 3), N."""
        return self.force.sum(axis=1)


@runtime_checkable
class FeatherModelProtocol(Protocol):
    """What the simulator asks of a feather model (§4, §4.4): :class:`FeatherModel`, :class:`NoFeathers` or your own.

    Attributes
    ----------
    n_states : int
        Feather states (bend and twist angles) the simulator integrates.
    state_names : tuple of str (n_states,)
    feather_names : tuple of str
        One per feather, for §5.1's ``b_j`` (:meth:`backward_speeds`).

    Methods (``q`` (21,), ``v`` (20,), ``tail_spread``, ``feather_state``
    (n_states,), ``wind_w`` (3,) as in :meth:`FeatherModel.wrenches`)
    -------
    initial_state()
        ``(n_states,)``, the unloaded feathers.
    evaluate(q, v, tail_spread, feather_state, wind_w)
        ``(f_ext (n_bodies, 6), feather_rate (n_states,), feather_stiffness (n_states,))``
        on numpy: each link's aerodynamic wrench in its frame, the feather
        states' rates and the springs' stiffness (:meth:`FeatherModel.evaluate`).
    backward_speeds(q, v, tail_spread, feather_state, wind_w)
        ``(len(feather_names),)``, m/s ≥ 0 (numpy).
    casadi_function()
        A CasADi Function of the same five inputs giving ``(f_ext,
        feather_rate, feather_stiffness, max_j b_j²)``: what the compiled step calls.
    """

    n_states: int
    state_names: tuple
    feather_names: tuple

    def initial_state(self): ...

    def evaluate(self, q, v, tail_spread, feather_state, wind_w): ...

    def backward_speeds(self, q, v, tail_spread, feather_state, wind_w): ...

    def casadi_function(self): ...


class NoFeathers:
    """A bird without aerodynamic surfaces: no feather states and no aerodynamic force.

    For the articulated dynamics on their own (momentum and energy checks,
    §3), and the base of a model of your own: override :meth:`wrenches` (it
    must work on numpy arrays and on CasADi SX symbols) and the rest follows
    (:class:`FeatherModelProtocol`).
    """

    n_states = 0
    state_names: tuple = ()
    feather_names: tuple = ()

    def __init__(self, skeleton):
        self.skeleton = skeleton
        self.n_bodies = skeleton.tree.n_bodies
        self._casadi = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.skeleton.bird.name!r})"

    def initial_state(self) -> _numpy.ndarray:
        return _numpy.zeros(self.n_states)

    def wrenches(self, q, v, tail_spread, feather_state, wind_w):
        """``(f_ext (n_bodies, 6), feather_rate (n_states,))``: zero here."""
        if np.is_casadi(q, v, tail_spread, feather_state, wind_w):
            return _ca.SX.zeros(self.n_bodies, 6), _ca.SX(0, 1)
        return _numpy.zeros((self.n_bodies, 6)), _numpy.zeros(0)

    def evaluate(self, q, v, tail_spread, feather_state, wind_w):
        f_ext, rate = self.wrenches(q, v, tail_spread, feather_state, wind_w)
        rate = _numpy.asarray(rate, dtype=float).reshape(-1)
        return _numpy.asarray(f_ext, dtype=float), rate, _numpy.zeros_like(rate)

    def backward_speeds(self, q, v, tail_spread, feather_state, wind_w) -> _numpy.ndarray:
        return _numpy.zeros(len(self.feather_names))

    def casadi_function(self) -> _ca.Function:
        """:meth:`wrenches` traced on SX symbols (the stiffness and ``max b²`` are zero)."""
        if self._casadi is None:
            tree, SX = self.skeleton.tree, _ca.SX
            q, v, s, f, w = SX.sym("q", tree.nq), SX.sym("v", tree.nv), SX.sym("s"), SX.sym("f", self.n_states), SX.sym("wind", 3)
            f_ext, rate = self.wrenches(q, v, s, f, w)
            rate = _ca.reshape(SX(rate), self.n_states, 1)
            self._casadi = _ca.Function(
                "feather_wrenches",
                [q, v, s, f, w],
                [SX(f_ext), rate, SX.zeros(self.n_states, 1), SX.zeros(1, 1)],
                ["q", "v", "tail_spread", "feather_state", "wind_w"],
                ["f_ext", "feather_rate", "feather_stiffness", "backward_speed_sq_max"],
            )
        return self._casadi


class FeatherModel:
    """The flight feathers of a bird (§4): constants built once by :func:`build_feathers`.

    Attributes
    ----------
    n_states : int
        Bend angles of every vane segment and the twist of every primary, both wings and the tail.
    state_names : tuple of str
        ``"primary_3_left.bend_1"`` (segment 1 = at the root), ``"primary_3_left.twist"``,
        ``"secondary_2_right.bend_3"``, ``"rectrix_1_left.bend_2"`` (rectrix 1 = central).
    feather_names : tuple of str
        ``"primary_3_left"``, ... in group order (:attr:`groups`), feathers in order within each.
    feather_count, segment_count : Mapping[str, int]
        Per row (``"primaries"``, ``"secondaries"``: per wing; ``"rectrices"``: the whole tail).
    n_segments : int
        All vane segments of the bird.
    groups : tuple
        The rows per side (internal constants).
    """

    def __init__(self, bird: Bird, skeleton, groups, names):
        self.bird = bird
        self.skeleton = skeleton
        self.groups = tuple(groups)
        self.state_names = tuple(names)
        self.n_states = len(names)
        params = bird.feathers
        self.segments = params.segments
        self.feather_count = MappingProxyType({row: params.row(row).count for row in FEATHER_ROWS})
        self.segment_count = MappingProxyType({row: params.row(row).count * params.segments for row in FEATHER_ROWS})
        self.n_segments = sum(g.count * g.segments for g in self.groups)
        self.feather_names = tuple(f"{ROW_LABELS[g.row]}_{i + 1}_{g.side}" for g in self.groups for i in range(g.count))
        self.rho = AIR_DENSITY
        self._rows = {}  # row key -> groups (the tail's two halves form one row)
        for g in self.groups:
            key = "rectrices" if g.row == "rectrices" else g.name
            self._rows.setdefault(key, []).append(g)
        self._casadi = None
        self._c_kernels = {}  # cache_dir -> (casadi Function with the C kernels, their sources)

    def __repr__(self) -> str:
        counts = ", ".join(f"{r} {n}" for r, n in self.feather_count.items())
        return f"FeatherModel({self.bird.name!r}: {counts}; {self.n_segments} segments, {self.n_states} states)"

    def initial_state(self) -> _numpy.ndarray:
        """All bend and twist angles zero (unloaded feathers), (n_states,)."""
        return _numpy.zeros(self.n_states)

    # -- pieces shared by both evaluators ------------------------------------------------

    def _drive(self, g, spreads, tail_spread):
        """What fans a group: its wing's spread σ, or the tail spread."""
        return tail_spread if g.row == "rectrices" else spreads[g.side]

    def _row_scale(self, key, tips):
        """Overlap scale of a row (§4.4, Figure 7) from its groups' tips ``{group name: (F, 3)}``."""
        gs = self._rows[key]
        roots = [g.roots for g in gs]
        tips = [tips[g.name] for g in gs]
        sym = any(np.is_casadi(t) for t in tips)
        if len(gs) == 2:  # the tail: left half outer -> centre, then right half centre -> outer
            flip = _numpy.arange(gs[0].count)[::-1].tolist()
            roots = [roots[0][flip, :], roots[1]]
            tips = [tips[0][flip, :], tips[1]]
        total = float(sum(g.areas.sum() for g in gs))
        if sym:
            return overlap_scale(_ca.vertcat(*[_ca.DM(r) for r in roots]), _ca.vertcat(*tips), total)
        return overlap_scale(_numpy.concatenate(roots), _numpy.concatenate(tips), total)

    def _row_of(self, g):
        return "rectrices" if g.row == "rectrices" else g.name

    # -- the interface --------------------------------------------------------------------

    def wrenches(self, q, v, tail_spread, feather_state, wind_w):
        """Aerodynamic wrenches of all vane segments on their links, and the feather-state rates (§4, §4.4).

        Parameters
        ----------
        q : (21,) or CasADi column
            Tree configuration (:mod:`workbench.dynamics`).
        v : (20,) or CasADi column
            Tree velocity (trunk's in its frame, then the joint rates).
        tail_spread : float or CasADi scalar
            The outermost rectrix's angle from the tail's centre line, rad.
        feather_state : (n_states,) or CasADi column
            Bend and twist angles, rad, ordered as :attr:`state_names`.
        wind_w : (3,) or CasADi
            World-frame air velocity, m/s.

        Returns
        -------
        f_ext : (n_bodies, 6) numpy or CasADi
            Per body ``[force; moment]`` in its frame, moment about its origin
            (zero rows for bodies without feathers).
        feather_rate : (n_states,) numpy or CasADi column
            ``d(feather_state)/dt`` of the first-order bend and twist laws.

        On CasADi input this calls :meth:`casadi_function` (the kernel mapped
        over the feathers), so it works on ``SX`` and ``MX`` alike.
        """
        sym = np.is_casadi(q, v, tail_spread, feather_state, wind_w)
        tree = self.skeleton.tree
        if sym:
            to_col = lambda a: a if np.is_casadi(a) else _ca.DM(_numpy.asarray(a, dtype=float).reshape(-1, 1))  # noqa: E731
            # a CasADi row is passed on as it is: a Function call reads a (1, n) vector as its (n, 1) input
            q, v, x, wind, s = (to_col(a) for a in (q, v, feather_state, wind_w, tail_spread))
            if s.numel() != 1:
                raise ParameterError("tail_spread", s.shape, "a scalar")
            args = (q, v, s, x, wind)
        else:
            q = _numpy.asarray(q, dtype=float).reshape(-1)
            v = _numpy.asarray(v, dtype=float).reshape(-1)
            x = _numpy.asarray(feather_state, dtype=float).reshape(-1)
            wind = _numpy.asarray(wind_w, dtype=float).reshape(-1)
        for name, a, n in (("q", q, tree.nq), ("v", v, tree.nv), ("feather_state", x, self.n_states), ("wind_w", wind, 3)):
            size = a.numel() if sym else a.size
            if size != n or (sym and not a.is_vector()):
                raise ParameterError(f"{name}.shape", a.shape, f"a vector of {n} entries")
        if sym:
            fext, rates = self.casadi_function()(*args)[:2]
            return fext, rates
        f_ext, rates, _ = self._numpy_wrenches(q, v, float(tail_spread), x, wind)
        return f_ext, rates

    def evaluate(self, q, v, tail_spread, feather_state, wind_w):
        """:meth:`wrenches` and the springs' stiffness per state: ``(f_ext, feather_rate, feather_stiffness)``.

        ``feather_stiffness`` (1/s, ≥ 0) is ``k (1 + 3 (θ/θ_ref)²) / c`` per
        bend and twist state: minus the derivative of its rate with respect
        to itself through the spring (the aerodynamic part left out). The
        simulator's semi-implicit Euler steps the feathers linearly implicitly
        with it, ``x⁺ = x + dt ẋ / (1 + dt κ)``, which is stable for any step
        however stiff the springs (:mod:`workbench.simulate`). Numpy or CasADi.
        """
        if np.is_casadi(q, v, tail_spread, feather_state, wind_w):
            to_col = lambda a: a if np.is_casadi(a) else _ca.DM(_numpy.asarray(a, dtype=float).reshape(-1, 1))  # noqa: E731
            return tuple(self.casadi_function()(*(to_col(a) for a in (q, v, tail_spread, feather_state, wind_w)))[:3])
        self.wrenches(q, v, tail_spread, feather_state, wind_w)  # the checks
        q, v, x, wind = (_numpy.asarray(a, dtype=float).reshape(-1) for a in (q, v, feather_state, wind_w))
        return self._numpy_wrenches(q, v, float(tail_spread), x, wind)

    def _numpy_wrenches(self, q, v, tail_spread, x, wind):
        tree = self.skeleton.tree
        loads = self._numpy_loads(q, v, tail_spread, x, wind)
        f_ext = _numpy.zeros((tree.n_bodies, 6))
        rates = _numpy.zeros(self.n_states)
        stiffness = _numpy.zeros(self.n_states)
        for g, scale, (_, force, moment, load, spring, slope, _, _) in loads:
            f_ext[g.body, :3] += scale * _numpy.sum(_numpy.stack(force, -1), axis=0)
            f_ext[g.body, 3:] += scale * _numpy.sum(_numpy.stack(moment, -1), axis=0)
            rate = _rate(_numpy.stack(load, -1), _numpy.stack(spring, -1), scale, g.inv_damping)
            kappa = _numpy.stack([_numpy.broadcast_to(k, (g.count,)) for k in slope], -1) * g.inv_damping
            for out, value in ((rates, rate), (stiffness, kappa)):
                out[g.bend_idx] = value[:, : g.segments]
                if g.twist:
                    out[g.twist_idx] = value[:, -1]
        return f_ext, rates, stiffness

    def _kinematics(self, q, v):
        """Rotations and origins of the links, per link its velocity and angular velocity (link frame), the wings' spreads."""
        tree = self.skeleton.tree
        R, p = forward_kinematics(tree, q)
        twists = link_velocities(tree, q, v)
        spreads = {side: wing_spread(q, self.skeleton, side) for side in _SIDES}
        return R, p, twists, spreads

    def _numpy_loads(self, q, v, tail_spread, x, wind, detail=False):
        """Per group ``(group, overlap scale, kernel result)`` (numpy: the kernel on whole groups)."""
        R, p, twists, spreads = self._kinematics(q, v)
        results = []
        for g in self.groups:
            c = _Columns(g.consts, g.segments, g.twist)
            theta, psi = g.states(x)
            u, w = twists[g.body]
            wind_b = tuple(_numpy.asarray(R[g.body]).T @ wind)
            drive = self._drive(g, spreads, tail_spread)
            results.append(_feather_loads(c, drive, theta, psi, tuple(u), tuple(w), wind_b, self.rho, self.bird.lift, self.bird.drag, g.twist, detail))
        tips = {g.name: _numpy.stack(_numpy.broadcast_arrays(*res[0]), -1) for g, res in zip(self.groups, results)}
        scales = {key: self._row_scale(key, tips) for key in self._rows}
        out = [(g, scales[self._row_of(g)], res) for g, res in zip(self.groups, results)]
        return (out, R, p) if detail else out

    def segment_loads(self, q, v, tail_spread, feather_state, wind_w) -> Mapping[str, SegmentLoads]:
        """Lift, drag, centre and angle of attack of every vane segment, world frame (numpy), per group.

        The same kernel as :meth:`wrenches` (the per-segment terms it sums),
        rotated to the world: for plots of lift and drag per feather.
        Keys: ``"primaries_left"``, ..., ``"rectrices_right"``.
        """
        q = _numpy.asarray(q, dtype=float).reshape(-1)
        v = _numpy.asarray(v, dtype=float).reshape(-1)
        x = _numpy.asarray(feather_state, dtype=float).reshape(-1)
        wind = _numpy.asarray(wind_w, dtype=float).reshape(-1)
        if x.size != self.n_states:
            raise ParameterError("feather_state.shape", x.shape, f"{self.n_states} entries")
        loads, R, p = self._numpy_loads(q, v, float(tail_spread), x, wind, detail=True)
        out = {}
        for g, scale, (*_, details, _) in loads:
            Rb, pb = _numpy.asarray(R[g.body]), _numpy.asarray(p[g.body]).reshape(3)
            stack = lambda vecs: _numpy.stack([_numpy.stack(vec, -1) for vec in vecs], axis=1)  # (F, K, 3)  # noqa: E731
            centres = stack([d[0] for d in details]) @ Rb.T + pb
            lift = scale * stack([d[1] for d in details]) @ Rb.T
            drag = scale * stack([d[2] for d in details]) @ Rb.T
            aoa = _numpy.stack([_numpy.broadcast_to(d[3], (g.count,)) for d in details], axis=1)
            out[g.name] = SegmentLoads(centres, lift, drag, aoa)
        return MappingProxyType(out)

    def backward_speeds(self, q, v, tail_spread, feather_state, wind_w) -> _numpy.ndarray:
        """§5.1's ``b_j`` of every feather, :attr:`feather_names` order (m/s, ≥ 0; numpy).

        The speed of the feather's end vane segment through the air along its
        shaft (root to tip: the feather's "backward"), 0 when it moves the
        other way. ``E_f`` penalizes the largest ``b_j²`` at each instant; the
        compiled step returns that maximum (``casadi_function``'s fourth output).
        """
        q, v, x, wind = (_numpy.asarray(a, dtype=float).reshape(-1) for a in (q, v, feather_state, wind_w))
        if x.size != self.n_states:
            raise ParameterError("feather_state.shape", x.shape, f"{self.n_states} entries")
        loads = self._numpy_loads(q, v, float(tail_spread), x, wind)
        return _numpy.concatenate([_numpy.broadcast_to(res[-1], (g.count,)) for g, _, res in loads])

    # -- the traced kernel -----------------------------------------------------------------

    def casadi_function(self) -> _ca.Function:
        """``aero(q, v, tail_spread, feather_state, wind_w) -> (f_ext, feather_rate)`` as a CasADi MX Function.

        The kernel of one feather (:func:`_feather_loads`, the same code the
        numpy path runs on whole groups) is an SX function **mapped** over the
        feathers (``Function.map``, a loop in generated C): the compiled step
        stays small, compiles in seconds and runs from the instruction cache.
        The tips for the overlap scale are a second, smaller mapped kernel.
        Built once per model.
        """
        if self._casadi is None:
            self._casadi = self._build_casadi()
        return self._casadi

    def c_kernel_function(self, cache_dir=None):
        """:meth:`casadi_function` with the hand-written, vectorized C kernel (:mod:`workbench.feather_kernel`).

        The same equations as the mapped SX kernel, to about 1e-15; for the
        compiled step only (an external function: no derivatives, and the
        interpreter would need the compiled kernel anyway). The kernel
        gathers its inputs itself and the sums after it are one SX function,
        so the MX glue around it is three calls. Returns ``(function,
        extra_sources)``, the second to link into the step's library
        (:func:`workbench.compiled.compile_rollout`). Raises
        :class:`~workbench.errors.CompilationError` where it cannot be built.
        """
        key = str(cache_dir)
        if key not in self._c_kernels:
            self._c_kernels[key] = self._build_c_casadi(cache_dir)
        return self._c_kernels[key]

    def _kernel_function(self, twist):
        """The SX function of one feather: :func:`_feather_loads`."""
        SX, K = _ca.SX, self.segments
        n_c = len(_CONSTANTS) + K + (len(_TWIST_CONSTANTS) if twist else 0)
        c_s, d_s, th_s, psi_s = SX.sym("c", n_c), SX.sym("drive"), SX.sym("theta", K), SX.sym("psi")
        u_s, w_s, wb_s = SX.sym("u", 3), SX.sym("w", 3), SX.sym("wind_b", 3)
        comp = lambda a: (a[0], a[1], a[2])  # noqa: E731
        tip, F, M, load, spring, slope, _, backward = _feather_loads(
            _Columns(c_s, K, twist), d_s, th_s, psi_s if twist else 0.0, comp(u_s), comp(w_s), comp(wb_s), self.rho, self.bird.lift, self.bird.drag, twist
        )
        outs = [_ca.vertcat(*tip), _ca.vertcat(*F), _ca.vertcat(*M), _ca.vertcat(*load), _ca.vertcat(*spring), _ca.vertcat(*slope), backward]
        return _ca.Function("feather_load", [c_s, d_s, th_s, psi_s, u_s, w_s, wb_s], outs)

    def _kinds(self):
        """The two kinds of feathers, each one kernel: ``(twist, groups, count)``, twisting first."""
        out = []
        for twist in (True, False):
            gs = [g for g in self.groups if g.twist == twist]
            if gs:
                out.append((twist, gs, sum(g.count for g in gs)))
        return out

    def _kinematics_function(self):
        """SX: ``(q, v, wind) -> (per carrying body u, w, wind in its frame (9 each), the wings' spreads)``, and the bodies' slots."""
        tree = self.skeleton.tree
        bodies = sorted({g.body for g in self.groups})
        slot = {b: 9 * i for i, b in enumerate(bodies)}
        q_s, v_s, w_s = _ca.SX.sym("q", tree.nq), _ca.SX.sym("v", tree.nv), _ca.SX.sym("wind", 3)
        R, _, twists, spreads = self._kinematics(q_s, v_s)
        kin_out = []
        for b in bodies:
            u, w = twists[b]
            kin_out += [u, w, mm(R[b].T, w_s)]
        kin_fn = _ca.Function("feather_kinematics", [q_s, v_s, w_s], [_ca.vertcat(*kin_out), _ca.vertcat(spreads["left"], spreads["right"])])
        return kin_fn, slot

    def _scale_function(self, kinds):
        """SX: the overlap scale of each row (§4.4, Figure 7) from the kinds' tips (3, n)."""
        tip_syms, tips = [], {}
        for _, gs, n in kinds:
            T = _ca.SX.sym("tips", 3, n)
            tip_syms.append(T)
            start = 0
            for g in gs:
                tips[g.name] = T[:, start : start + g.count].T
                start += g.count
        return _ca.Function("overlap_scales", tip_syms, [_ca.vertcat(*[self._row_scale(key, tips) for key in self._rows])])

    def _assemble(self, kinds, outs, scales):
        """The kernels' unscaled outputs scaled by their rows' overlap, summed per link, rates in state order (MX or SX)."""
        tree = self.skeleton.tree
        row_keys = list(self._rows)
        F_parts, M_parts, rate_parts, stiffness_parts, rate_index, owners = [], [], [], [], [], []
        backward_sq = []
        for (twist, gs, n), (_, Fu, Mu, load, spring, slope, backward) in zip(kinds, outs):
            backward_sq.append(_ca.mmax(backward * backward))
            per = [g for g in gs for _ in range(g.count)]
            scale = _ca.reshape(scales[[row_keys.index(self._row_of(g)) for g in per]], 1, n)
            F_parts.append(Fu * _ca.repmat(scale, 3, 1))
            M_parts.append(Mu * _ca.repmat(scale, 3, 1))
            inv = _ca.DM(_numpy.concatenate([g.inv_damping for g in gs]).T)
            rate_parts.append(_ca.vec(_rate(load, spring, _ca.repmat(scale, load.shape[0], 1), inv)))
            stiffness_parts.append(_ca.vec(slope * inv))
            idx = [_numpy.concatenate([g.bend_idx[i], [g.twist_idx[i]] if twist else []]) for g in gs for i in range(g.count)]
            rate_index.append(_numpy.concatenate(idx).astype(int))
            owners += [g.body for g in per]
        # Per-link sums: a constant 0/1 matrix (feathers -> bodies).
        S_mat = _numpy.zeros((len(owners), tree.n_bodies))
        S_mat[_numpy.arange(len(owners)), owners] = 1.0
        S_dm = _ca.sparsify(_ca.DM(S_mat))
        f_ext = _ca.horzcat(_ca.mtimes(_ca.horzcat(*F_parts), S_dm).T, _ca.mtimes(_ca.horzcat(*M_parts), S_dm).T)
        order = _numpy.argsort(_numpy.concatenate(rate_index)).tolist()
        rates = _ca.vertcat(*rate_parts)[order]
        stiffness = _ca.vertcat(*stiffness_parts)[order]
        return f_ext, rates, stiffness, _ca.mmax(_ca.vertcat(*backward_sq))

    def _wrapped(self, Q, V, S, X, W, outputs):
        return _ca.Function(
            "feather_wrenches",
            [Q, V, S, X, W],
            list(outputs),
            ["q", "v", "tail_spread", "feather_state", "wind_w"],
            ["f_ext", "feather_rate", "feather_stiffness", "backward_speed_sq_max"],
        )

    def _symbols(self):
        tree, MX = self.skeleton.tree, _ca.MX
        return MX.sym("q", tree.nq), MX.sym("v", tree.nv), MX.sym("s"), MX.sym("f", self.n_states), MX.sym("wind", 3)

    def _build_casadi(self):
        """The MX function around the SX kernel mapped over each kind's feathers (a loop in C)."""
        MX, K = _ca.MX, self.segments
        kin_fn, slot = self._kinematics_function()
        Q, V, S, X, W = self._symbols()
        kin, spread = kin_fn(Q, V, W)
        drives = _ca.vertcat(spread, S)  # left, right, tail
        kinds, outs = self._kinds(), []
        for twist, gs, n in kinds:
            per = lambda f: [f(g) for g in gs for _ in range(g.count)]  # noqa: E731
            C = _ca.DM(_numpy.concatenate([g.consts for g in gs]).T)
            D = _ca.reshape(drives[per(lambda g: 2 if g.row == "rectrices" else _SIDES.index(g.side))], 1, n)
            theta_idx = _numpy.concatenate([g.bend_idx for g in gs]).T  # (K, n)
            TH = _ca.reshape(X[theta_idx.ravel(order="F").tolist()], K, n)
            PSI = _ca.reshape(X[_numpy.concatenate([g.twist_idx for g in gs]).tolist()], 1, n) if twist else MX.zeros(1, n)
            kin_cols = [_ca.reshape(kin[[slot[b] + off + i for b in per(lambda g: g.body) for i in range(3)]], 3, n) for off in (0, 3, 6)]
            outs.append(self._kernel_function(twist).map(n, "serial")(C, D, TH, PSI, *kin_cols))
        scales = self._scale_function(kinds)(*[o[0] for o in outs])
        return self._wrapped(Q, V, S, X, W, self._assemble(kinds, outs, scales))

    def _kernel_plan(self, twist, gs, slot):
        from workbench.feather_kernel import KernelPlan

        per = lambda f: _numpy.array([f(g) for g in gs for _ in range(g.count)])  # noqa: E731
        return KernelPlan(
            segments=self.segments,
            twist=twist,
            consts=_numpy.concatenate([g.consts for g in gs]),
            drive_index=per(lambda g: 2 if g.row == "rectrices" else _SIDES.index(g.side)),
            kin_slot=per(lambda g: slot[g.body]),
            theta_index=_numpy.concatenate([g.bend_idx for g in gs]),
            psi_index=_numpy.concatenate([g.twist_idx for g in gs]) if twist else None,
            n_kin=9 * len(slot),
            n_states=self.n_states,
        )

    def _build_c_casadi(self, cache_dir):
        """:meth:`_build_casadi` with the C kernels (:mod:`workbench.feather_kernel`) and the sums as one SX function."""
        from workbench import feather_kernel

        kin_fn, slot = self._kinematics_function()
        Q, V, S, X, W = self._symbols()
        kin, spread = kin_fn(Q, V, W)
        drives = _ca.vertcat(spread, S)  # left, right, tail
        kinds, outs, sources, sym_outs = self._kinds(), [], [], []
        for twist, gs, n in kinds:
            plan = self._kernel_plan(twist, gs, slot)
            tag = hashlib.sha256(repr((plan.segments, twist, plan.consts.tolist(), plan.drive_index.tolist(), plan.kin_slot.tolist(), plan.theta_index.tolist(),
                                       None if plan.psi_index is None else plan.psi_index.tolist(), plan.n_kin, plan.n_states,
                                       self.bird.lift.points, self.bird.drag.points, self.rho)).encode()).hexdigest()[:12]
            symbol = f"wbk_feathers_{'twist' if twist else 'bend'}_{n}_{tag}"
            f, source = feather_kernel.kernel_function(symbol, plan, self.bird.lift, self.bird.drag, self.rho, cache_dir=cache_dir)
            sources.append((source, feather_kernel.KERNEL_FLAGS, feather_kernel.KERNEL_LIBS))
            outs.append(f(kin, drives, X))
            sym_outs.append([_ca.SX.sym(f"o{i}", f.size_out(i)) for i in range(f.n_out())])  # (n, rows): the kernel's layout
        scales = self._scale_function(kinds)(*[o[0].T for o in outs])
        scale_s = _ca.SX.sym("scales", len(self._rows))
        flat = [o for outs_k in sym_outs for o in outs_k]
        sums = _ca.Function("feather_sums", [*flat, scale_s], list(self._assemble(kinds, [[o.T for o in outs_k] for outs_k in sym_outs], scale_s)))
        results = sums(*[o for outs_k in outs for o in outs_k], scales)
        return self._wrapped(Q, V, S, X, W, results), tuple(sources)

    def geometry(self, q, tail_spread, feather_state) -> FeatherGeometry:
        """World-frame feather geometry at a state (numpy): segment corners, roots, tips, row areas."""
        q = _numpy.asarray(q, dtype=float).reshape(-1)
        x = _numpy.asarray(feather_state, dtype=float).reshape(-1)
        R, p = forward_kinematics(self.skeleton.tree, q)
        spreads = {side: wing_spread(q, self.skeleton, side) for side in _SIDES}
        corners, roots, tips, shafts = {}, {}, {}, {}
        for g in self.groups:
            c = _Columns(g.consts, g.segments, g.twist)
            theta, psi = g.states(x)
            e, nb, ob, _ = _feather_frame(c, self._drive(g, spreads, float(tail_spread)), psi)
            segs = _feather_segments(c, e, nb, ob, theta)
            Rb, pb = _numpy.asarray(R[g.body]), _numpy.asarray(p[g.body]).reshape(3)
            world = lambda a: a @ Rb.T + pb  # noqa: E731
            vec = lambda t: _numpy.stack(_numpy.broadcast_arrays(*t), -1)  # noqa: E731
            obv = vec(ob)
            w_out = (g.widths * g.outer)[:, None]
            w_in = (g.widths * (1.0 - g.outer))[:, None]
            cs = []
            for P, tip, ac, n_j in segs:
                P, tip = vec(P), vec(tip)
                cs.append(_numpy.stack([P + w_out * obv, tip + w_out * obv, tip - w_in * obv, P - w_in * obv], axis=1))
            corners[g.name] = world(_numpy.stack(cs, axis=1))
            shafts[g.name] = world(_numpy.stack([vec(segs[0][0])] + [vec(s[1]) for s in segs], axis=1))
            roots[g.name] = shafts[g.name][:, 0]
            tips[g.name] = shafts[g.name][:, -1]
        areas, scales = {}, {}
        for key, gs in self._rows.items():
            if len(gs) == 2:
                r = _numpy.concatenate([roots[gs[0].name][::-1], roots[gs[1].name]])
                t = _numpy.concatenate([tips[gs[0].name][::-1], tips[gs[1].name]])
            else:
                r, t = roots[gs[0].name], tips[gs[0].name]
            areas[key] = float(wing_area(r, t))
            scales[key] = areas[key] / float(sum(g.areas.sum() for g in gs))
        m = MappingProxyType
        return FeatherGeometry(m(corners), m(roots), m(tips), m(shafts), m(areas), m(scales))

    def feather_jacobian(self, q, v, tail_spread, feather_state, wind_w) -> _numpy.ndarray:
        """d(feather_rate)/d(feather_state) at a numeric state (exact, via CasADi), (n_states, n_states), 1/s."""
        x_s = _ca.MX.sym("x", self.n_states)
        f = lambda a: _ca.DM(_numpy.asarray(a, dtype=float).reshape(-1, 1))  # noqa: E731
        rate = self.casadi_function()(f(q), f(v), float(tail_spread), x_s, f(wind_w))[1]
        jac = _ca.Function("feather_jacobian", [x_s], [_ca.jacobian(rate, x_s)])
        return _numpy.asarray(jac(_numpy.asarray(feather_state, dtype=float)))


# --- building ---------------------------------------------------------------------------------


def _lin(pair, n):
    return _numpy.linspace(pair[0], pair[1], n) if n > 1 else _numpy.array([pair[0]])


def build_feathers(bird, skeleton=None) -> FeatherModel:
    """The :class:`FeatherModel` of a bird (its ``[feathers]`` table) on its skeleton (numpy constants).

    Parameters
    ----------
    bird : Bird, or a bundled name / path
    skeleton : workbench.skeleton.Skeleton, optional
        Built from ``bird`` if not given.

    Raises
    ------
    ParameterError
        If the bird file has no ``[feathers]`` table.
    """
    from workbench.skeleton import build_skeleton

    if not isinstance(bird, Bird):
        from workbench.birds import load_bird

        bird = load_bird(bird)
    if skeleton is None:
        skeleton = build_skeleton(bird)
    params: FeatherParams | None = bird.feathers
    if params is None:
        raise ParameterError("bird.feathers", None, f"a [feathers] table in the bird file {bird.path}")
    K = params.segments
    sk = bird.skeleton
    groups, names = [], []
    index = 0
    for row in FEATHER_ROWS:
        rp = params.row(row)
        n = len(rp.lengths)
        lengths, widths = _numpy.array(rp.lengths), _numpy.array(rp.widths)
        tail = row == "rectrices"
        if tail:
            frac = (_numpy.arange(n) + 0.5) / (n - 0.5)
            roots_left = _numpy.stack([_numpy.zeros(n), rp.root_halfwidth * (_numpy.arange(n) + 0.5) / n, _numpy.zeros(n)], axis=1)
            fan_a, fan_b = frac, frac
            inc_a = inc_b = _numpy.zeros(n)
            outer = _numpy.full(n, 0.5)
            lever = _numpy.zeros(n)
            sides = _SIDES
        else:
            f = _lin(rp.root_fraction, n)
            if row == "primaries":
                y = f * sk.hand.length
            else:  # along the ulna from the elbow, in forearm_2's frame (origin mid-ulna)
                y = -sk.forearm_1.length + f * (sk.forearm_1.length + sk.forearm_2.length)
            roots_left = _numpy.stack([_numpy.zeros(n), y, _numpy.zeros(n)], axis=1)
            fan_a, fan_b = _lin(rp.fan_folded, n), _lin(rp.fan_spread, n)
            inc_a, inc_b = _lin(rp.incidence_folded, n), _lin(rp.incidence_spread, n)
            if row == "primaries":
                outer = _numpy.full(n, rp.outer_vane_fraction)
                lever = (rp.outer_vane_fraction - 0.25) * widths
            else:
                outer = _numpy.full(n, 0.5)
                lever = _numpy.zeros(n)
            sides = _SIDES
        wl2 = widths * lengths**2
        k = rp.bend_stiffness * (wl2 / wl2.max())[:, None] * ((K - _numpy.arange(K)) ** 2)[None, :]
        twist = row == "primaries"
        kt = rp.twist_stiffness * (widths**2 * lengths) / (widths**2 * lengths).max() if twist else None
        for side in sides:
            mirror = side == "right"
            roots = roots_left * _numpy.array([1.0, -1.0, 1.0]) if mirror else roots_left.copy()
            link = ROW_LINKS[row] if tail else f"{ROW_LINKS[row]}_{side}"
            label = ROW_LABELS[row]
            bend_idx = _numpy.zeros((n, K), dtype=int)
            twist_idx = _numpy.zeros(n, dtype=int) if twist else None
            for i in range(n):
                for j in range(K):
                    bend_idx[i, j] = index
                    names.append(f"{label}_{i + 1}_{side}.bend_{j + 1}")
                    index += 1
                if twist:
                    twist_idx[i] = index
                    names.append(f"{label}_{i + 1}_{side}.twist")
                    index += 1
            groups.append(
                _Group(
                    row=row,
                    side=side,
                    body=skeleton.tree.index(link),
                    mirror=mirror,
                    roots=roots,
                    lengths=lengths,
                    widths=widths,
                    fan_a=fan_a,
                    fan_b=fan_b,
                    inc_a=inc_a,
                    inc_b=inc_b,
                    outer=outer,
                    lever=lever,
                    k=k,
                    theta_ref=rp.bend_stiffening,
                    tau_b=rp.bend_time_constant,
                    kt=kt,
                    psi_ref=rp.twist_stiffening if twist else None,
                    tau_t=rp.twist_time_constant if twist else None,
                    bend_idx=bend_idx,
                    twist_idx=twist_idx,
                    segments=K,
                )
            )
    return FeatherModel(bird, skeleton, groups, names)
