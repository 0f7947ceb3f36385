"""Wingbeat parameterization, phase transform and blending (§4.1–4.3).

A wingbeat is a handful of numbers ``u`` (Table 1). Two composite functions
``g1``, ``g2`` turn a pair of them into a cyclic pattern over the phase, a
phase transform ``h`` makes downstroke and upstroke last different times, and
the joint limits scale the pattern into desired joint angles ``q*`` and
velocities ``q̇*`` for the PD controller of §3. Consecutive beats are blended
near their transition so that the PD targets stay C1 (§4.3).

Every function evaluates on floats, numpy arrays and CasADi symbols through
:mod:`workbench.np`.

Readings of the paper taken here (see also ``shared/paper/NOTES.md``):

* All ``u`` except the duration lie in ``[0, 1]``; 0 maps onto a DOF's lower
  limit, 1 onto its upper limit (§4.1).
* ``h`` is the piecewise cubic Hermite through ``(0, 0)``, ``(2πu, π)``,
  ``(2π, 2π)`` with slope 1 at all three knots. It reduces to
  ``h(φ) = φ + (π - 2πu) w(φ)``, with ``w`` a smoothstep bump rising from 0 to
  1 over the downstroke and falling back over the upstroke; it is C1 and
  strictly increasing for every ``u`` in (0, 1). The allowed range is
  :data:`DOWNSTROKE_FRACTION_RANGE`.
* The g2 DOFs are offset by ``δ = π (u_α - u_β)`` in phase: then the time
  midpoints of their downstroke and upstroke (``π u_β`` and ``π (1 + u_β)``
  in their own phase) fall on those of the g1 DOFs (``π u_α``,
  ``π (1 + u_α)``) -- one shift aligns both, because in each pattern the two
  midpoints are exactly half a cycle apart.
* A beat starts and ends at mid-upstroke, phase ``π (1 + u_α)`` (§4.3).
* The arm-twist limits shrink linearly with the instantaneous wing spread:
  at spread 1 they are ``shoulder_twist``, at spread 0 ``shoulder_twist_folded``
  (§4.1, "we linearly decrease the bounds for the arm twist").
* The blend weight is the quintic smoothstep ``6x⁵ - 15x⁴ + 10x³`` (C2), so the
  blended ``q*`` is C2 and ``q̇*`` C1 wherever the beats themselves are.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterator, NamedTuple

import numpy as _numpy

from workbench import np
from workbench.errors import ParameterError

TWO_PI = 2.0 * math.pi

#: Allowed downstroke fraction ``u_α``, ``u_β`` (a downstroke/upstroke ratio
#: from 1:4 to 4:1, wider than any bird in the reference data, 0.5–0.6).
DOWNSTROKE_FRACTION_RANGE = (0.2, 0.8)

#: Allowed wingbeat duration ``uT`` in seconds (50 Hz down to 0.5 Hz).
DURATION_RANGE = (0.02, 2.0)


# --- §4.1 composite functions -------------------------------------------------


def g1(ud, uu, phi):
    """Composite function g1 (§4.1): a cosine from ``uu`` through ``ud`` and back.

    ``g1 = (uu - ud) (1 + cos φ) / 2 + ud``: ``uu`` at φ = 0 and 2π (top of the
    stroke), ``ud`` at φ = π. Used for arm dihedral and tail bend.

    Parameters
    ----------
    ud, uu : float, array or CasADi
        Downstroke and upstroke parameters, in [0, 1].
    phi : float, array or CasADi
        Phase in radians; values outside [0, 2π) wrap.
    """
    phi = np.mod(phi, TWO_PI)
    return (uu - ud) * (1.0 + np.cos(phi)) / 2.0 + ud


def g1_dphi(ud, uu, phi):
    """Derivative of :func:`g1` with respect to the phase."""
    phi = np.mod(phi, TWO_PI)
    return -(uu - ud) * np.sin(phi) / 2.0


def g2(ud, uu, phi):
    """Composite function g2 (§4.1): hold ``ud`` all downstroke, a bump on the upstroke.

    ``g2 = ud`` for 0 ≤ φ < π, ``(uu - ud) (1 - cos 2φ) / 2 + ud`` for
    π ≤ φ < 2π: it reaches ``uu`` at φ = 3π/2 and returns to ``ud``. Used for
    arm sweep, arm and forearm twist and the wing spread. C1 in φ.

    Parameters are as for :func:`g1`.
    """
    phi = np.mod(phi, TWO_PI)
    upstroke = (uu - ud) * (1.0 - np.cos(2.0 * phi)) / 2.0 + ud
    return np.where(phi < math.pi, ud + 0.0 * phi, upstroke)


def g2_dphi(ud, uu, phi):
    """Derivative of :func:`g2` with respect to the phase."""
    phi = np.mod(phi, TWO_PI)
    return np.where(phi < math.pi, 0.0 * phi, (uu - ud) * np.sin(2.0 * phi))


# --- §4.2 phase transform -----------------------------------------------------


def check_downstroke_fraction(u, name="u") -> None:
    """Raise :class:`ParameterError` unless ``u`` lies in :data:`DOWNSTROKE_FRACTION_RANGE`.

    Symbolic (CasADi SX/MX) values cannot be checked and pass through.
    """
    if np.is_symbolic(u):
        return
    lo, hi = DOWNSTROKE_FRACTION_RANGE
    values = _numpy.asarray(u, dtype=float)
    if not (_numpy.all(_numpy.isfinite(values)) and _numpy.all((values >= lo) & (values <= hi))):
        raise ParameterError(name, u, f"a downstroke fraction in [{lo}, {hi}]")


def _smoothstep(x):
    return x * x * (3.0 - 2.0 * x)


def _smoothstep_dx(x):
    return 6.0 * x * (1.0 - x)


def _bump(phi, u):
    """w(φ) of the phase transform and dw/dφ: 0 → 1 over [0, 2πu], 1 → 0 after."""
    psi = np.mod(phi, TWO_PI)
    a = TWO_PI * u
    b = TWO_PI - a
    down = psi < a
    x_down = psi / a
    x_up = (psi - a) / b
    w = np.where(down, _smoothstep(x_down), 1.0 - _smoothstep(x_up))
    dw = np.where(down, _smoothstep_dx(x_down) / a, -_smoothstep_dx(x_up) / b)
    return w, dw


def phase_transform(phi, u):
    """Phase transform h(φ) of §4.2 with downstroke fraction ``u``.

    ``h(0) = 0``, ``h(2πu) = π``, ``h(2π) = 2π``, ``h'(0) = h'(2π) = 1``;
    C1 and strictly increasing. Outside [0, 2π) it continues as
    ``h(φ + 2πk) = h(φ) + 2πk``.

    Parameters
    ----------
    phi : float, array or CasADi
        Real phase in radians (time over the beat duration, times 2π).
    u : float or CasADi
        Downstroke fraction in :data:`DOWNSTROKE_FRACTION_RANGE`.

    Returns
    -------
    Transformed phase φ', to be used in place of φ in ``g1`` / ``g2``.
    """
    check_downstroke_fraction(u)
    w, _ = _bump(phi, u)
    return phi + (math.pi - TWO_PI * u) * w


def phase_transform_derivative(phi, u):
    """dh/dφ of :func:`phase_transform` (1 at φ = 0, 2πu and 2π; always > 0)."""
    check_downstroke_fraction(u)
    _, dw = _bump(phi, u)
    return 1.0 + (math.pi - TWO_PI * u) * dw


# --- §4.1 the parameter vector (Table 1) -----------------------------------------


class Stroke(NamedTuple):
    """A down/upstroke pair of parameters (``u_d``, ``u_u``), each in [0, 1]."""

    down: object
    up: object


def _stroke(value, name) -> Stroke:
    if isinstance(value, Stroke):
        return value
    try:
        down, up = value
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a (down, up) pair") from None
    return Stroke(down, up)


#: One wing's parameters, in Table 1 order, with the paper's symbol of each.
WING_FIELDS = (
    ("dihedral", "u1", "arm dihedral (g1)"),
    ("sweep", "u2", "arm sweep (g2)"),
    ("arm_twist", "u3", "arm twist (g2)"),
    ("forearm_twist", "u4", "forearm twist (g2)"),
    ("spread", "u5", "wing spread extent (g2): elbow and wrist bend"),
)


@dataclasses.dataclass(frozen=True)
class WingParams:
    """One wing's stroke parameters u1..u5 (Table 1), each a :class:`Stroke`."""

    dihedral: Stroke
    sweep: Stroke
    arm_twist: Stroke
    forearm_twist: Stroke
    spread: Stroke

    def __post_init__(self):
        for name, _, _ in WING_FIELDS:
            object.__setattr__(self, name, _stroke(getattr(self, name), name))

    def strokes(self) -> Iterator[tuple[str, Stroke]]:
        for name, _, _ in WING_FIELDS:
            yield name, getattr(self, name)


#: A plausible cruise beat (an estimate, not an optimization result): wings high
#: at the top of the upstroke and low at the bottom, swept forward on the
#: downstroke, flexed and swept back on the upstroke.
DEFAULT_WING = WingParams(
    dihedral=Stroke(0.15, 0.85),
    sweep=Stroke(0.6, 0.35),
    arm_twist=Stroke(0.45, 0.7),
    forearm_twist=Stroke(0.5, 0.6),
    spread=Stroke(0.95, 0.55),
)


@dataclasses.dataclass(frozen=True)
class WingbeatParams:
    """The wingbeat parameters ``u`` of Table 1.

    Attributes
    ----------
    left, right : WingParams
        u1..u5 of each wing; a beat with ``left != right`` is asymmetric and
        turns the bird.
    tail_bend : Stroke
        u6 (g1).
    tail_twist, tail_spread : float
        u7, u8: constant over the beat.
    duration : float
        uT, seconds, in :data:`DURATION_RANGE`.
    alpha, beta : float
        u_α, u_β: downstroke fractions of the g1 and the g2 DOFs (§4.2).

    All values except the duration lie in [0, 1]. Values may be CasADi
    symbols (then they are not range-checked).
    """

    left: WingParams = DEFAULT_WING
    right: WingParams = DEFAULT_WING
    tail_bend: Stroke = Stroke(0.5, 0.5)
    tail_twist: object = 0.5
    tail_spread: object = 0.3
    duration: object = 0.34
    alpha: object = 0.55
    beta: object = 0.55

    def __post_init__(self):
        object.__setattr__(self, "tail_bend", _stroke(self.tail_bend, "tail_bend"))
        lower, upper = self.bounds()
        for name, value, lo, hi in zip(self.names(), self._flat(), lower, upper):
            if np.is_symbolic(value):
                continue
            try:
                ok = lo <= float(value) <= hi
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ParameterError(name, value, f"a number in [{lo}, {hi}]")

    # -- construction ------------------------------------------------------------

    @classmethod
    def symmetric(cls, wing: WingParams = DEFAULT_WING, **kwargs) -> "WingbeatParams":
        """A beat with the same parameters on both wings (straight flight)."""
        return cls(left=wing, right=wing, **kwargs)

    @classmethod
    def asymmetric(cls, left: WingParams, right: WingParams, **kwargs) -> "WingbeatParams":
        """A beat with different wings (a turning beat)."""
        return cls(left=left, right=right, **kwargs)

    @property
    def is_symmetric(self) -> bool:
        """True when both wings carry the same numbers."""
        return all(
            not np.is_symbolic(a, b) and _numpy.allclose(a, b, rtol=0, atol=0)
            for (_, sa), (_, sb) in zip(self.left.strokes(), self.right.strokes())
            for a, b in zip(sa, sb)
        )

    def mirrored(self) -> "WingbeatParams":
        """The same beat with left and right wings exchanged (the mirror turn)."""
        return dataclasses.replace(self, left=self.right, right=self.left)

    def replace(self, **changes) -> "WingbeatParams":
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # -- flat vectors for optimizers ---------------------------------------------

    @staticmethod
    def names(symmetric: bool = False) -> tuple[str, ...]:
        """Names of the entries of :meth:`to_vector`, in the paper's symbols.

        27 entries (``u1_d_left`` ... ``u5_u_right``, ``u6_d``, ``u6_u``,
        ``u7``, ``u8``, ``uT``, ``u_alpha``, ``u_beta``); 17 when
        ``symmetric`` (one wing, no side suffix).
        """
        sides = ("",) if symmetric else ("_left", "_right")
        wing = [f"{sym}_{k}{side}" for side in sides for _, sym, _ in WING_FIELDS for k in ("d", "u")]
        return tuple(wing + ["u6_d", "u6_u", "u7", "u8", "uT", "u_alpha", "u_beta"])

    @staticmethod
    def bounds(symmetric: bool = False) -> tuple[_numpy.ndarray, _numpy.ndarray]:
        """Lower and upper bounds of every entry of :meth:`to_vector`."""
        n_unit = len(WingbeatParams.names(symmetric)) - 3
        lo = [0.0] * n_unit + [DURATION_RANGE[0]] + [DOWNSTROKE_FRACTION_RANGE[0]] * 2
        hi = [1.0] * n_unit + [DURATION_RANGE[1]] + [DOWNSTROKE_FRACTION_RANGE[1]] * 2
        return _numpy.array(lo), _numpy.array(hi)

    def _flat(self, symmetric: bool = False) -> list:
        wings = (self.left,) if symmetric else (self.left, self.right)
        values = [v for wing in wings for _, stroke in wing.strokes() for v in stroke]
        return values + [*self.tail_bend, self.tail_twist, self.tail_spread, self.duration, self.alpha, self.beta]

    def to_vector(self, symmetric: bool = False):
        """The parameters as a flat vector, ordered as :meth:`names`.

        ``symmetric=True`` gives the 17-entry vector of a symmetric beat and
        raises :class:`ParameterError` if the wings differ. With CasADi
        values inside, a CasADi column is returned.
        """
        if symmetric and not self.is_symmetric:
            raise ParameterError("symmetric", True, "a beat whose left and right wings are equal")
        values = self._flat(symmetric)
        if np.is_casadi(*values):
            import casadi

            return casadi.vertcat(*values)
        return _numpy.array(values, dtype=float)

    @classmethod
    def from_vector(cls, vector, symmetric: bool | None = None) -> "WingbeatParams":
        """Inverse of :meth:`to_vector`; 17 entries mean a symmetric beat, 27 an asymmetric one.

        ``vector`` may be a sequence, a numpy array or a CasADi column.
        """
        if np.is_casadi(vector):
            values = [vector[i] for i in range(vector.numel())]
        else:
            values = list(_numpy.asarray(vector, dtype=float).ravel())
        n = len(values)
        if symmetric is None:
            symmetric = n == len(cls.names(True))
        expected = len(cls.names(symmetric))
        if n != expected:
            raise ParameterError("vector", f"<{n} values>", f"{expected} values ordered as WingbeatParams.names({symmetric})")

        def wing(offset):
            pairs = [Stroke(values[offset + 2 * i], values[offset + 2 * i + 1]) for i in range(len(WING_FIELDS))]
            return WingParams(*pairs)

        left = wing(0)
        right = left if symmetric else wing(2 * len(WING_FIELDS))
        rest = values[-7:]
        return cls(
            left=left,
            right=right,
            tail_bend=Stroke(rest[0], rest[1]),
            tail_twist=rest[2],
            tail_spread=rest[3],
            duration=rest[4],
            alpha=rest[5],
            beta=rest[6],
        )


# --- joint limits -----------------------------------------------------------------

#: The controllable DOFs, in the order of the rows of :func:`targets`.
CONTROLLED_DOFS = tuple(
    f"{joint}_{side}"
    for side in ("left", "right")
    for joint in ("shoulder_dihedral", "shoulder_sweep", "shoulder_twist", "elbow_bend", "forearm_twist", "wrist_bend")
) + ("tail_bend", "tail_twist", "tail_spread")

class JointDrive(NamedTuple):
    """How one controllable joint is driven (Table 1, §4.1): the mapping µ(i).

    Attributes
    ----------
    symbol : str
        The paper's parameter symbol (``"u1"`` ... ``"u8"``).
    function : str
        ``"g1"``, ``"g2"`` or ``"constant"``.
    limit_field : str
        The :class:`JointLimits` field of its range.
    param_field : str
        The :class:`WingParams` field (wing joints) or the
        :class:`WingbeatParams` field (tail joints) that drives it.
    """

    symbol: str
    function: str
    limit_field: str
    param_field: str


#: µ(i) of §4.1 per joint (side-less names; both wings alike). Elbow and wrist
#: bend share u5 (the wing linkage); the arm twist also depends on u5 through
#: its sliding limits (see :func:`targets`).
JOINT_DRIVES = {
    "shoulder_dihedral": JointDrive("u1", "g1", "shoulder_dihedral", "dihedral"),
    "shoulder_sweep": JointDrive("u2", "g2", "shoulder_sweep", "sweep"),
    "shoulder_twist": JointDrive("u3", "g2", "shoulder_twist", "arm_twist"),
    "elbow_bend": JointDrive("u5", "g2", "elbow_bend", "spread"),
    "forearm_twist": JointDrive("u4", "g2", "forearm_twist", "forearm_twist"),
    "wrist_bend": JointDrive("u5", "g2", "wrist_bend", "spread"),
    "tail_bend": JointDrive("u6", "g1", "tail_bend", "tail_bend"),
    "tail_twist": JointDrive("u7", "constant", "tail_twist", "tail_twist"),
    "tail_spread": JointDrive("u8", "constant", "tail_spread", "tail_spread"),
}


def joint_drive(dof: str) -> JointDrive:
    """The :class:`JointDrive` of a DOF of :data:`CONTROLLED_DOFS` (``"elbow_bend_left"``)."""
    if dof not in CONTROLLED_DOFS:
        raise ParameterError("dof", dof, f"one of {CONTROLLED_DOFS}")
    return JOINT_DRIVES[dof.removesuffix("_left").removesuffix("_right")]


LIMIT_FIELDS = (
    "shoulder_dihedral",
    "shoulder_sweep",
    "shoulder_twist",
    "shoulder_twist_folded",
    "elbow_bend",
    "forearm_twist",
    "wrist_bend",
    "tail_bend",
    "tail_twist",
    "tail_spread",
)


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Joint limits ``(q_lo, q_hi)`` in radians of the controllable DOFs (§4.1).

    The parameter value 0 maps onto ``q_lo`` and 1 onto ``q_hi``: dihedral
    from depressed to elevated, sweep from swept back to forward, twists
    from pronated (leading edge down) to supinated, elbow and wrist bend from
    folded to spread (angles from the straight wing, negative = folded), tail
    bend from down to up, tail spread from closed to fanned. Both wings share
    one set (the bird is left/right symmetric).

    ``shoulder_twist_folded`` is the arm-twist range when the wing is fully
    folded (spread parameter 0); it lies inside ``shoulder_twist``.
    """

    shoulder_dihedral: tuple[float, float]
    shoulder_sweep: tuple[float, float]
    shoulder_twist: tuple[float, float]
    shoulder_twist_folded: tuple[float, float]
    elbow_bend: tuple[float, float]
    forearm_twist: tuple[float, float]
    wrist_bend: tuple[float, float]
    tail_bend: tuple[float, float]
    tail_twist: tuple[float, float]
    tail_spread: tuple[float, float]

    def __post_init__(self):
        for name in LIMIT_FIELDS:
            value = getattr(self, name)
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise ParameterError(name, value, "a (lo, hi) pair of angles in radians") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParameterError(name, value, "finite limits with lo < hi")
            if max(abs(lo), abs(hi)) > math.pi:
                raise ParameterError(name, value, "angles in radians within [-pi, pi]")
            object.__setattr__(self, name, (lo, hi))
        (flo, fhi), (lo, hi) = self.shoulder_twist_folded, self.shoulder_twist
        if flo < lo or fhi > hi:
            raise ParameterError(
                "shoulder_twist_folded", self.shoulder_twist_folded, f"a range inside shoulder_twist {self.shoulder_twist}"
            )

    @classmethod
    def from_degrees(cls, **limits_deg) -> "JointLimits":
        """Build from ``(lo, hi)`` pairs in degrees, one keyword per field."""
        return cls(**{k: tuple(math.radians(float(v)) for v in pair) for k, pair in limits_deg.items()})

    def degrees(self) -> dict[str, tuple[float, float]]:
        """The limits as a dict of ``(lo, hi)`` pairs in degrees."""
        return {name: tuple(math.degrees(v) for v in getattr(self, name)) for name in LIMIT_FIELDS}

    def straight_tail(self) -> float:
        """u7 of an untwisted tail (§4.1: ``q* = lo + (hi - lo) u7 = 0``).

        Symmetric flight needs it: a twisted tail rolls and yaws the bird, and
        a symmetric beat has no way to correct the drift.
        """
        lo, hi = self.tail_twist
        if not lo < 0.0 < hi:
            raise ParameterError("tail_twist", self.tail_twist, "a range that contains 0 (a straight tail, for symmetric flight)")
        return -lo / (hi - lo)


#: Joint ranges of ``shared/reference/birds.md`` ("Kinematics and joint
#: ranges", estimates), used when no bird is given.
DEFAULT_LIMITS = JointLimits.from_degrees(
    shoulder_dihedral=(-50, 70),
    shoulder_sweep=(-40, 40),
    shoulder_twist=(-50, 50),
    shoulder_twist_folded=(-50, 0),
    elbow_bend=(-140, -20),
    forearm_twist=(-30, 30),
    wrist_bend=(-160, -5),
    tail_bend=(-30, 30),
    tail_twist=(-30, 30),
    tail_spread=(5, 70),
)


# --- §4.1–4.3 desired joint patterns ----------------------------------------------


class Targets(NamedTuple):
    """Desired joint angles and velocities of the :data:`CONTROLLED_DOFS`.

    ``q`` and ``qdot`` have one row per DOF (shape ``(15, *t.shape)`` for
    numpy input; a CasADi ``(15, N)`` matrix for CasADi time ``(N, 1)``).
    """

    q: object
    qdot: object

    def of(self, dof: str):
        """``(q*, q̇*)`` of one DOF by name, e.g. ``targets.of("elbow_bend_left")``."""
        try:
            i = CONTROLLED_DOFS.index(dof)
        except ValueError:
            raise ParameterError("dof", dof, f"one of {CONTROLLED_DOFS}") from None
        return self.q[i], self.qdot[i]


def start_phase(alpha):
    """Real phase at which a beat starts and ends: mid-upstroke, ``π (1 + u_α)`` (§4.3)."""
    return math.pi * (1.0 + alpha)


def beat_phase(params: WingbeatParams, t):
    """Real phase φ(t) of the g1 DOFs at time ``t`` (s) since the beat's start."""
    return start_phase(params.alpha) + TWO_PI * t / params.duration


def _pattern(g, g_dphi, stroke: Stroke, phi, u, dphi_dt):
    """A composite function through the phase transform, and its time derivative."""
    phi_t = phase_transform(phi, u)
    value = g(stroke.down, stroke.up, phi_t)
    rate = g_dphi(stroke.down, stroke.up, phi_t) * phase_transform_derivative(phi, u) * dphi_dt
    return value, rate


def _scaled(limits, value, rate):
    lo, hi = limits
    return lo + (hi - lo) * value, (hi - lo) * rate


def _wing_targets(wing: WingParams, limits: JointLimits, phi1, phi2, params, dphi_dt):
    g1_pattern = lambda stroke: _pattern(g1, g1_dphi, stroke, phi1, params.alpha, dphi_dt)  # noqa: E731
    g2_pattern = lambda stroke: _pattern(g2, g2_dphi, stroke, phi2, params.beta, dphi_dt)  # noqa: E731

    dihedral = _scaled(limits.shoulder_dihedral, *g1_pattern(wing.dihedral))
    sweep = _scaled(limits.shoulder_sweep, *g2_pattern(wing.sweep))
    spread, spread_rate = g2_pattern(wing.spread)

    # Arm twist: its limits slide from the folded range (spread 0) to the full
    # range (spread 1) as the wing spreads -- the wing linkage of §4.1.
    (flo, fhi), (lo, hi) = limits.shoulder_twist_folded, limits.shoulder_twist
    twist_lo, twist_lo_rate = flo + (lo - flo) * spread, (lo - flo) * spread_rate
    twist_hi, twist_hi_rate = fhi + (hi - fhi) * spread, (hi - fhi) * spread_rate
    twist, twist_rate = g2_pattern(wing.arm_twist)
    arm_twist = (
        twist_lo + (twist_hi - twist_lo) * twist,
        twist_lo_rate + (twist_hi_rate - twist_lo_rate) * twist + (twist_hi - twist_lo) * twist_rate,
    )

    elbow = _scaled(limits.elbow_bend, spread, spread_rate)
    forearm = _scaled(limits.forearm_twist, *g2_pattern(wing.forearm_twist))
    wrist = _scaled(limits.wrist_bend, spread, spread_rate)
    return [dihedral, sweep, arm_twist, elbow, forearm, wrist]


def _rows(values, like):
    """Stack per-DOF values into rows, broadcasting constants to the shape of ``like``."""
    if np.is_casadi(like, *values):
        import casadi

        n = like.shape[0] if np.is_casadi(like) else 1
        cols = [v if np.is_casadi(v) else casadi.DM(_numpy.broadcast_to(v, (n,))) for v in values]
        cols = [casadi.repmat(c, n, 1) if c.shape[0] == 1 and n > 1 else c for c in cols]
        return casadi.horzcat(*cols).T
    shape = _numpy.shape(like)
    return _numpy.stack([_numpy.broadcast_to(_numpy.asarray(v, dtype=float), shape) for v in values])


def targets(params: WingbeatParams, t, limits: JointLimits = DEFAULT_LIMITS) -> Targets:
    """Desired state ``q*``, ``q̇*`` of every controllable DOF (§4.1–4.2).

    ``q*_i = q_lo + (q_hi - q_lo) g_k(u_d, u_u, h(φ))``, constant DOFs
    ``q*_i = q_lo + (q_hi - q_lo) u``; ``q̇*`` is the exact time derivative
    (chain rule through h and φ(t) = π(1 + u_α) + 2π t / uT).

    Parameters
    ----------
    params : WingbeatParams
        The beat.
    t : float, array or CasADi column
        Time in seconds since the beat's start (mid-upstroke). Times outside
        ``[0, uT]`` continue the beat periodically (used by :func:`blend`).
    limits : JointLimits
        The bird's joint limits (``bird.limits``).

    Returns
    -------
    Targets
        Rows ordered as :data:`CONTROLLED_DOFS`.
    """
    dphi_dt = TWO_PI / params.duration
    phi1 = beat_phase(params, t)
    phi2 = phi1 - math.pi * (params.alpha - params.beta)  # aligns g2 mid-strokes with g1's
    rows = _wing_targets(params.left, limits, phi1, phi2, params, dphi_dt)
    rows += _wing_targets(params.right, limits, phi1, phi2, params, dphi_dt)
    rows.append(_scaled(limits.tail_bend, *_pattern(g1, g1_dphi, params.tail_bend, phi1, params.alpha, dphi_dt)))
    for lim, u in ((limits.tail_twist, params.tail_twist), (limits.tail_spread, params.tail_spread)):
        rows.append((lim[0] + (lim[1] - lim[0]) * u, 0.0))
    return Targets(_rows([q for q, _ in rows], t), _rows([qd for _, qd in rows], t))


# --- §4.3 blending ------------------------------------------------------------------


def blend_weight(t, start, end):
    """Quintic smoothstep weight from 0 at ``start`` to 1 at ``end``, and its time derivative."""
    width = end - start
    x = np.clip((t - start) / width, 0.0, 1.0)
    w = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    dw = 30.0 * x * x * (1.0 - x) * (1.0 - x) / width
    return w, dw


def linear_blend_weight(t, start, end):
    """A straight ramp from 0 at ``start`` to 1 at ``end``, ``w = x``, and its time derivative: the C0 foil of §4.3.

    Not what the synthesis blends with (:func:`blend_weight` is): lesson 03
    switches to it to show what the paper's "smooth" blend avoids. ``q*``
    stays continuous, but ``ẇ`` jumps from 0 to ``1 / (end - start)`` at
    ``start`` and back at ``end``, so ``q̇*`` (through ``ẇ (q*_B − q*_A)``)
    jumps there.
    """
    width = end - start
    x = np.clip((t - start) / width, 0.0, 1.0)
    inside = (t - start) * (end - t) > 0.0  # strictly between the ends: the ramp's slope
    dw = np.where(inside, 1.0 / width, 0.0)
    return x, dw


#: The blend weights :func:`blend` takes by name: the workbench's C2 quintic (the default) and the C0 ramp.
BLEND_WEIGHTS = {"quintic": blend_weight, "linear": linear_blend_weight}


#: ``tb`` over a beat's duration: a transition blends over a quarter of a beat on either side (§4.3).
BLEND_FRACTION = 0.25


def default_blend_half_width(first: WingbeatParams, second: WingbeatParams) -> float:
    """The default ``tb`` of :func:`blend`: a quarter of the shorter beat, seconds."""
    return BLEND_FRACTION * min(float(first.duration), float(second.duration))


def half_width_after(previous: WingbeatParams) -> float:
    """``tb`` of the transition out of ``previous``: a quarter of it, seconds.

    The synthesis (§6) restarts each beat's simulation at ``tT - tb`` and must
    know that time before the next beat is chosen, so its ``tb`` depends on
    the previous beat alone (the next is then kept at least ``2 tb`` long).
    """
    return BLEND_FRACTION * float(previous.duration)


def blend(
    first: WingbeatParams,
    second: WingbeatParams,
    t,
    limits: JointLimits = DEFAULT_LIMITS,
    half_width=None,
    transition=None,
    weight="quintic",
) -> Targets:
    """PD targets across the transition from one beat to the next (§4.3).

    Each beat's ``q*`` is extended periodically past its end (the first) or
    before its start (the second), and the two are blended with a smooth
    weight over ``[t_s, t_e] = [tT - tb, tT + tb]``. The result equals the
    first beat before ``t_s``, the second after ``t_e``, and is C1 between.

    Parameters
    ----------
    first, second : WingbeatParams
        The two consecutive beats.
    t : float, array or CasADi
        Time in seconds since the start of ``first``.
    limits : JointLimits
        The bird's joint limits.
    half_width : float, optional
        ``tb`` in seconds; default a quarter of the shorter beat. At most half
        the shorter beat, so that a beat's two blends never overlap.
    transition : float, optional
        ``tT``, the time the first beat ends; default ``first.duration``.
    weight : str
        A name of :data:`BLEND_WEIGHTS`: ``"quintic"`` (C2, the workbench's
        reading of §4.3, which the synthesis uses) or ``"linear"`` (``w = x``:
        ``q*`` continuous, ``q̇*`` not, lesson 03).
    """
    if weight not in BLEND_WEIGHTS:
        raise ParameterError("weight", weight, f"one of {sorted(BLEND_WEIGHTS)}")
    shorter = min(float(first.duration), float(second.duration))
    tb = default_blend_half_width(first, second) if half_width is None else half_width
    if not (0.0 < tb <= 0.5 * shorter):
        raise ParameterError("half_width", half_width, f"a blend half-width tb in (0, {0.5 * shorter:g}] s (half the shorter beat)")
    t_transition = first.duration if transition is None else transition
    return blended_targets(first, second, t, limits, 0.0, t_transition, tb, weight=BLEND_WEIGHTS[weight])


def blended_targets(
    first: WingbeatParams, second: WingbeatParams, t, limits: JointLimits, start, transition, half_width, weight=blend_weight
) -> Targets:
    """The blend of :func:`blend` in absolute times, unchecked: the simulator's step evaluates it (§4.3).

    ``first`` starts at ``start``, ``second`` at ``transition`` (``tT``);
    ``t``, ``start``, ``transition`` and ``half_width`` (``tb``) in seconds,
    numbers or CasADi symbols (the compiled step packs them into its
    parameter vector, :func:`workbench.simulate.beat_parameters`).
    ``weight(t, t_s, t_e) -> (w, ẇ)``: :func:`blend_weight` unless a lesson asks for another.
    """
    a = targets(first, t - start, limits)
    b = targets(second, t - transition, limits)
    w, dw = weight(t, transition - half_width, transition + half_width)
    if np.is_casadi(w) and w.numel() > 1:  # CasADi time runs down a column, DOFs down the rows
        import casadi

        w, dw = (casadi.repmat(x.T, len(CONTROLLED_DOFS), 1) for x in (w, dw))
    q = a.q + w * (b.q - a.q)
    qdot = a.qdot + w * (b.qdot - a.qdot) + dw * (b.q - a.q)
    return Targets(q, qdot)
