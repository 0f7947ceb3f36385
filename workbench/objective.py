"""The objective E of one wingbeat: six terms and their weighted sum (§5.1).

A wingbeat's motion is judged over its window ``[t0, t1]`` (``Δt = t1 - t0``)
against the path it should follow (the merging path ``p'``, ``v'`` of §6):

=====  =======================================================================
E_p    ``|q_p(t1) - p(s1)|²``: the trunk's end position against the path
       point closest to it, ``s1``.
E_v    ``|q̇_p(t1) - v(s1)|²``: the end velocity against the desired velocity.
E_r    ``ψ(q_r(t1), q*_r(s1))²``: the end orientation against the desired one
       (Appendix B, :func:`workbench.path.desired_orientation`).
E_w    ``R(γ_w ∫|ω| dt + (1 - γ_w) max|ω| Δt - Δψ)²``, ``Δψ = ψ(q_r(t0), q*_r(s1))``:
       turning more, or more abruptly, than the attitude change asks for.
E_u    ``(1/m²) Σ_j (γ_u / (u_α Δt) ∫ τ_j² υ dt + (1 - γ_u) max τ_j² υ)``: the
       two forearm twists' torque during the upstroke (``υ = 1``).
E_f    ``(1/Δt) ∫ max_j b_j² dt``: feathers moving backward through the air.
=====  =======================================================================

``E = w_p E_p + w_v E_v + w_r E_r + w_w E_w + w_u E_u + w_f E_f`` with the
bird file's weights (Table 2), ``γ_w = 0.5``, ``γ_u = 0.1``. ``R`` is the
ramp ``max(x, 0)`` (eq. 2), ``ψ(a, b)`` the angle of the rotation from ``a``
to ``b``.

Quadrature: the simulator records states at the step boundaries
(``n + 1`` samples) and the torques and feather speeds at each step's start
(``n`` samples, held over the step). Integrals of state quantities (``|ω|``)
use the trapezoidal rule, integrals of per-step quantities the rectangle
rule with the step's own length, i.e. exactly the values the dynamics used.

The term functions take plain arrays, so lessons and assignments can call
them on hand-made data; :func:`evaluate` takes a
:class:`workbench.simulate.Trajectory` and a path and returns every term.

Two evaluators, and a smooth variant
------------------------------------
Each term is written once, with :mod:`workbench.np` (DESIGN.md, "One
equation set, two evaluators"): the functions above validate numpy input and
call it; :func:`window_terms` calls the same code on CasADi expressions of a
symbolic rollout (:mod:`workbench.optimize.shooting`, for exact gradients).
On numpy the operations are exactly the numpy ones they always were, so E is
unchanged to the bit.

E is not smooth: the ramp ``R`` has a kink at 0, the maxima over time switch
from one sample to another, and the upstroke indicator ``υ`` jumps where the
phase crosses ``2π u_α``. The exact terms keep that meaning (every optimizer
is judged on them). :class:`Smoothing` replaces the three operations by
smooth ones of a given sharpness for gradient methods: softplus for the
ramp, a time-weighted power mean for the maxima, a logistic step for ``υ``.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as _numpy

from workbench import np
from workbench.errors import ParameterError
from workbench.wingbeat import TWO_PI, WingbeatParams, start_phase

__all__ = [
    "GAMMA_W",
    "GAMMA_U",
    "TERMS",
    "TWIST_DOFS",
    "ramp",
    "Smoothing",
    "smooth_ramp",
    "smooth_max",
    "upstroke_indicator",
    "beat_phase_at",
    "rotation_angle",
    "position_term",
    "velocity_term",
    "orientation_term",
    "angular_velocity_term",
    "upstroke_torque_term",
    "feather_term",
    "upstroke_mask",
    "ObjectiveTerms",
    "Evaluation",
    "weighted_sum",
    "evaluate",
    "window_terms",
]

#: γ_w of E_w: weight of the integrated against the peak angular speed (§5.1, Table 2 caption).
GAMMA_W = 0.5
#: γ_u of E_u: weight of the integrated against the peak upstroke torque (§5.1).
GAMMA_U = 0.1
#: The terms, in the paper's order; also the fields of :class:`ObjectiveTerms`.
TERMS = ("E_p", "E_v", "E_r", "E_w", "E_u", "E_f")
#: The DOFs of E_u's set V: "the two elbow twist DOFs", the forearm twists that turn the hand.
TWIST_DOFS = ("forearm_twist_left", "forearm_twist_right")


def _array(name, value, shape_tail=None):
    a = _numpy.asarray(value, dtype=float)
    if shape_tail is not None and a.shape[-len(shape_tail) :] != shape_tail:
        raise ParameterError(f"{name}.shape", a.shape, f"(..., {', '.join(map(str, shape_tail))})")
    if not _numpy.all(_numpy.isfinite(a)):
        raise ParameterError(name, "non-finite values", "finite numbers")
    return a


def _times(times, n_min=2):
    t = _array("times", times).reshape(-1)
    if t.size < n_min or not _numpy.all(_numpy.diff(t) > 0):
        raise ParameterError("times", f"<{t.size} values>", f"at least {n_min} strictly increasing times (s)")
    return t


# --- building blocks ---------------------------------------------------------------------


def ramp(x):
    """The ramp function ``R(x) = max(x, 0)`` (eq. 2)."""
    return _numpy.maximum(x, 0.0)


@dataclasses.dataclass(frozen=True)
class Smoothing:
    """A smooth stand-in for E's three non-smooth operations, for gradient methods (not in the paper).

    ``sharpness`` ``k`` (> 0) sets how closely each follows the exact one:

    * the ramp ``R(x)`` -> softplus ``max(x, 0) + log(1 + e^(-k|x|)) / k``
      (above ``R`` by at most ``log 2 / k`` at 0; ``x`` in its own unit: rad
      for E_w's excess, m/s for Appendix B's braking);
    * ``max_t x(t)`` of a series ``x ≥ 0`` -> the time-weighted power mean
      ``(∫ x^k dt / Δt)^(1/k)`` (below the max, by a factor between
      ``(peak's share of Δt)^(1/k)`` and 1; scale-free, so one ``k`` serves
      angular speeds and torques);
    * the upstroke indicator ``υ`` -> ``σ(k d)``, ``σ`` the logistic function
      and ``d`` the signed phase distance (rad) into the upstroke
      ``[2π u_α, 2π)``, continuous across the wrap at ``2π``.

    As ``k`` grows each tends to the exact operation; ``None`` wherever a
    ``smoothing`` is asked for means the exact E. ``sharpness`` may be a
    CasADi symbol (one compiled objective for every sharpness).
    """

    sharpness: float = 20.0

    def __post_init__(self):
        k = self.sharpness
        if not np.is_casadi(k) and not (isinstance(k, (int, float, _numpy.number)) and _numpy.isfinite(k) and k > 0):
            raise ParameterError("sharpness", k, "a finite number > 0 (None for the exact E)")


def smooth_ramp(x, smoothing: Smoothing | None = None):
    """``R(x)`` (eq. 2), or its softplus stand-in (:class:`Smoothing`); numpy or CasADi."""
    if smoothing is None:
        return np.maximum(x, 0.0)
    k = smoothing.sharpness
    return np.maximum(x, 0.0) + np.log(1.0 + np.exp(-k * np.abs(x))) / k


def smooth_max(x, weights, smoothing: Smoothing | None = None):
    """``max_t x`` over the first axis (time), or its power-mean stand-in (:class:`Smoothing`).

    ``x`` (n,) or (n, J) ≥ 0 (CasADi: (n, 1) or (n, J)); ``weights`` (n,) the
    samples' shares of the window (numpy: shaped to broadcast against ``x``),
    used only by the smooth variant. The power mean is computed relative to
    the exact max, which cancels from its value and its derivative.
    """
    if smoothing is None:
        return np.column_max(x)
    if np.is_casadi(x) and x.shape[1] > 1:  # CasADi broadcasts columns, not rows: one column at a time
        return np.join_columns([smooth_max(x[:, j], weights, smoothing) for j in range(x.shape[1])])
    peak = np.column_max(x)
    k = smoothing.sharpness
    m = np.maximum(peak, 1e-300)
    mean = np.column_sum((x / m) ** k * weights) / np.total(weights)
    return m * np.maximum(mean, 1e-300) ** (1.0 / k)


def upstroke_indicator(phase, alpha, smoothing: Smoothing | None = None):
    """``υ`` at a wrapped phase ``φ ∈ [0, 2π)``: the upstroke is ``φ ≥ 2π u_α`` (§4.2, §5.1).

    Exact: a boolean (numpy) or 0/1 (CasADi). Smooth: ``σ(k d)`` with ``d``
    the signed distance (rad) of ``φ`` into the upstroke, measured to its
    nearer end (``2π u_α``, or ``2π`` = 0 where the downstroke starts).
    """
    up = TWO_PI * alpha
    if smoothing is None:
        return phase >= up
    inside = np.where(phase >= up, np.minimum(phase - up, TWO_PI - phase), -np.minimum(phase, up - phase))
    return 0.5 * (1.0 + np.tanh(0.5 * smoothing.sharpness * inside))


def beat_phase_at(t, start, duration, alpha):
    """The wrapped phase ``φ mod 2π`` at absolute time ``t`` of a beat started at ``start`` (mid-upstroke, §4.3)."""
    return np.mod(start_phase(alpha) + TWO_PI * (t - start) / duration, TWO_PI)


def rotation_angle(qa, qb):
    """``ψ(a, b)``: the angle (rad, in [0, π]) of the rotation taking orientation ``a`` to ``b``.

    Quaternions ``(x, y, z, w)``, shape (..., 4), normalised here. ``q`` and
    ``-q`` are the same orientation, so the angle uses ``|⟨a, b⟩|``; it is
    computed as ``2 atan2(|vec(a⁻¹ b)|, |w(a⁻¹ b)|)``, accurate near 0 and π
    (``2 acos`` loses half the digits near 0).
    """
    a = _array("qa", qa, (4,))
    b = _array("qb", qb, (4,))
    na, nb = _numpy.linalg.norm(a, axis=-1), _numpy.linalg.norm(b, axis=-1)
    if _numpy.any(na == 0) or _numpy.any(nb == 0):
        raise ParameterError("quaternion", "zero norm", "unit quaternions (x, y, z, w)")
    return _rotation_angle(a, b)


def _rotation_angle(a, b):
    """:func:`rotation_angle` on the shim: ``(..., 4)`` numpy, or CasADi rows ``(n, 4)``."""
    a = a / np.row_norm(a, keepdims=True)
    b = b / np.row_norm(b, keepdims=True)
    # r = a* b: w = a·b, vec = a_w b_v - b_w a_v - a_v × b_v
    w = np.row_sum(a * b)
    av, bv = np.take_last(a, slice(0, 3)), np.take_last(b, slice(0, 3))
    vec = np.take_last(a, slice(3, 4)) * bv - np.take_last(b, slice(3, 4)) * av - np.cross(av, bv)
    # |vec| has no derivative at 0 (equal orientations); ψ² has (zero): the safe root gives it on CasADi.
    size = np.safe_sqrt(np.row_sum(vec * vec)) if np.is_casadi(vec) else np.row_norm(vec)
    return 2.0 * np.arctan2(size, np.abs(w))


# --- the six terms -----------------------------------------------------------------------
# Each term: a public numpy function that checks its input, and a core on the shim
# (_name) that both evaluators share.


def position_term(position_end, path_point):
    """``E_p = |q_p(t1) - p(s1)|²`` (m²): trunk position at the beat's end against the closest path point."""
    return _squared_distance(_array("position_end", position_end, (3,)), _array("path_point", path_point, (3,)))


def _squared_distance(a, b):
    d = a - b
    return np.scalar(np.inner_product(d, d))


def velocity_term(velocity_end, path_velocity):
    """``E_v = |q̇_p(t1) - v(s1)|²`` (m²/s²): trunk velocity at the beat's end against the desired velocity."""
    return _squared_distance(_array("velocity_end", velocity_end, (3,)), _array("path_velocity", path_velocity, (3,)))


def orientation_term(quaternion_end, quaternion_desired):
    """``E_r = ψ(q_r(t1), q*_r(s1))²`` (rad²): trunk orientation at the beat's end against the desired one."""
    return float(rotation_angle(quaternion_end, quaternion_desired)) ** 2


def angular_velocity_term(times, angular_velocity, start_angle, gamma=GAMMA_W, *, smoothing: Smoothing | None = None):
    """``E_w = R(γ ∫|ω| dt + (1 - γ) max|ω| Δt - Δψ)²`` (rad²).

    Parameters
    ----------
    times : (n + 1,)
        Sample times over the window ``[t0, t1]``, s.
    angular_velocity : (n + 1, 3)
        The trunk's angular velocity at ``times`` (any frame: only its norm counts), rad/s.
    start_angle : float
        ``Δψ = ψ(q_r(t0), q*_r(s1))``: how far the attitude must turn in this beat, rad.
    gamma : float
        ``γ_w`` (default 0.5, §5.1).
    smoothing : Smoothing, optional
        The smooth variant of ``R`` and ``max`` (default: the exact term).

    ``∫|ω| dt`` by the trapezoidal rule. The turn the beat needs, ``Δψ``, is
    free; only rotation beyond it (as an average, and as the peak rate held
    over the beat) is penalized.
    """
    t = _times(times)
    w = _array("angular_velocity", angular_velocity, (3,))
    if w.shape != (t.size, 3):
        raise ParameterError("angular_velocity.shape", w.shape, f"({t.size}, 3), one row per time")
    _check_gamma(gamma)
    return _angular_velocity(t, w, float(start_angle), gamma, smoothing)


def _trapezoid_weights(dt):
    """Each sample's share of a window of steps ``dt``: half of each step it bounds."""
    return np.join_series([0.5 * dt[:1], 0.5 * (dt[1:] + dt[:-1]), 0.5 * dt[-1:]])


def _angular_velocity(t, w, start_angle, gamma, smoothing=None):
    speed = np.row_norm(w)
    dt = t[1:] - t[:-1]
    integral = np.scalar(np.total(0.5 * (speed[1:] + speed[:-1]) * dt))
    weights = _trapezoid_weights(dt) if smoothing is not None else None
    peak = np.scalar(smooth_max(speed, weights, smoothing))
    excess = gamma * integral + (1.0 - gamma) * peak * (t[-1] - t[0]) - start_angle
    return np.scalar(smooth_ramp(excess, smoothing)) ** 2


def upstroke_torque_term(times, torques, upstroke, mass, alpha, gamma=GAMMA_U, *, smoothing: Smoothing | None = None):
    """``E_u = (1/m²) Σ_j (γ/(u_α Δt) ∫ τ_j² υ dt + (1 - γ) max_t τ_j² υ)`` ((N m / kg)²).

    Parameters
    ----------
    times : (n + 1,)
        Step boundaries over the window, s.
    torques : (n, J)
        Torques of the DOFs of V (the two forearm twists) during each step, N m.
    upstroke : (n,) bool, or floats in [0, 1]
        ``υ``: True for the steps in an upstroke (a smooth indicator,
        :func:`upstroke_indicator`, gives weights in between).
    mass : float
        The bird's mass ``m``, kg.
    alpha : float
        ``u_α``, the beat's downstroke fraction.
    gamma : float
        ``γ_u`` (default 0.1).
    smoothing : Smoothing, optional
        The smooth variant of ``max`` (default: the exact term).

    The integral uses each step's torque over the step (rectangle rule).
    Note: the paper normalizes the integral by ``u_α Δt`` although the
    upstroke lasts ``(1 - u_α) Δt``; the printed form is kept (NOTES.md §5.1).
    """
    return _checked_upstroke_torque(times, torques, upstroke, mass, alpha, gamma, smoothing)


def _checked_upstroke_torque(times, torques, upstroke, mass, alpha, gamma, smoothing):
    t = _times(times)
    tau = _array("torques", torques)
    if tau.ndim == 1:
        tau = tau[:, None]
    up = _numpy.asarray(upstroke).reshape(-1)
    up = up.astype(bool) if smoothing is None else up.astype(float)
    if tau.shape[0] != t.size - 1 or up.size != t.size - 1:
        raise ParameterError("torques.shape", tau.shape, f"({t.size - 1}, J) and upstroke ({t.size - 1},): one row per step")
    if not (mass > 0):
        raise ParameterError("mass", mass, "a positive mass (kg)")
    if not (0.0 < alpha < 1.0):
        raise ParameterError("alpha", alpha, "a downstroke fraction in (0, 1)")
    _check_gamma(gamma)
    return _upstroke_torque(t, tau, up, mass, alpha, gamma, smoothing)


def _upstroke_torque(t, tau, up, mass, alpha, gamma, smoothing=None):
    dt = t[1:] - t[:-1]
    sq = tau**2 * np.as_column(up)
    integral = np.column_sum(sq * np.as_column(dt))
    if np.is_casadi(sq) or sq.size:
        peak = smooth_max(sq, np.as_column(dt), smoothing)
    else:
        peak = _numpy.zeros(tau.shape[1])
    per_dof = gamma / (alpha * (t[-1] - t[0])) * integral + (1.0 - gamma) * peak
    return np.scalar(np.total(per_dof)) / mass**2


def feather_term(times, backward_sq):
    """``E_f = (1/Δt) ∫ max_j b_j² dt`` (m²/s²): the time average of the worst backward feather motion.

    ``backward_sq`` (n,): ``max_j b_j²`` during each step (the simulator's
    ``Trajectory.feather_backward_sq``), held over the step.
    """
    t = _times(times)
    b = _array("backward_sq", backward_sq).reshape(-1)
    if b.size != t.size - 1:
        raise ParameterError("backward_sq.shape", b.shape, f"({t.size - 1},): one value per step")
    if _numpy.any(b < 0):
        raise ParameterError("backward_sq", "negative values", "squared speeds ≥ 0")
    return _feather(t, b)


def _feather(t, b):
    dt = t[1:] - t[:-1]
    return np.scalar(np.inner_product(b, dt)) / (t[-1] - t[0])


def _check_gamma(gamma):
    if not (0.0 <= gamma <= 1.0):
        raise ParameterError("gamma", gamma, "a weight in [0, 1]")


def upstroke_mask(times, beats, starts, *, smoothing: Smoothing | None = None):
    """``υ`` at each time: True in an upstroke of the beat in force at that time.

    ``beats``: consecutive WingbeatParams, ``starts``: the absolute start time
    of each (s). A beat starts at mid-upstroke (``φ = π (1 + u_α)``, §4.3), so
    its upstroke is where ``φ mod 2π ≥ 2π u_α`` (the phase transform maps the
    downstroke onto ``[0, 2π u_α)``, §4.2). Before the first start the first
    beat is extended backward. With ``smoothing``, the smooth indicator
    (floats in [0, 1], :func:`upstroke_indicator`).
    """
    t = _numpy.asarray(times, dtype=float).reshape(-1)
    beats = list(beats)
    starts = _numpy.asarray(starts, dtype=float).reshape(-1)
    if len(beats) != starts.size or not beats:
        raise ParameterError("starts", starts, "one start time per beat")
    which = _numpy.clip(_numpy.searchsorted(starts, t, side="right") - 1, 0, len(beats) - 1)
    out = _numpy.zeros(t.size, dtype=bool if smoothing is None else float)
    for i, beat in enumerate(beats):
        sel = which == i
        alpha = float(beat.alpha)
        phi = beat_phase_at(t[sel], starts[i], float(beat.duration), alpha)
        out[sel] = upstroke_indicator(phi, alpha, smoothing)
    return out


# --- the whole objective ------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ObjectiveTerms:
    """The six unweighted terms of §5.1."""

    E_p: float
    E_v: float
    E_r: float
    E_w: float
    E_u: float
    E_f: float

    def as_array(self) -> _numpy.ndarray:
        """The terms as (6,), :data:`TERMS` order."""
        return _numpy.array([getattr(self, k) for k in TERMS])

    def as_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in TERMS}

    def weighted(self, weights) -> dict:
        """Each term times its weight (``weights``: ObjectiveWeights or a mapping w_p ... w_f)."""
        w = _weights(weights)
        return {k: float(getattr(self, k)) * w[i] for i, k in enumerate(TERMS)}


def _weights(weights) -> _numpy.ndarray:
    keys = ("w_p", "w_v", "w_r", "w_w", "w_u", "w_f")
    if isinstance(weights, Mapping):
        missing = [k for k in keys if k not in weights]
        if missing:
            raise ParameterError("weights", dict(weights), f"a mapping with {', '.join(keys)}")
        values = [weights[k] for k in keys]
    elif all(hasattr(weights, k) for k in keys):
        values = [getattr(weights, k) for k in keys]
    else:
        values = list(_numpy.asarray(weights, dtype=float).reshape(-1))
        if len(values) != 6:
            raise ParameterError("weights", weights, "ObjectiveWeights, a mapping w_p..w_f, or 6 numbers")
    w = _numpy.asarray(values, dtype=float)
    if not _numpy.all(_numpy.isfinite(w)) or _numpy.any(w < 0):
        raise ParameterError("weights", w.tolist(), "finite weights ≥ 0")
    return w


def weighted_sum(terms: ObjectiveTerms, weights) -> float:
    """``E = w_p E_p + w_v E_v + w_r E_r + w_w E_w + w_u E_u + w_f E_f``."""
    return float(terms.as_array() @ _weights(weights))


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """One wingbeat judged (:func:`evaluate`): the terms, the total and what they were measured against."""

    total: float
    terms: ObjectiveTerms
    weighted: Mapping[str, float]
    s_end: float  #: ``s1``, arc length on the (merging) path closest to the end position
    path_point: _numpy.ndarray  #: ``p(s1)``
    path_velocity: _numpy.ndarray  #: ``v(s1)``
    desired_orientation: _numpy.ndarray  #: ``q*_r(s1)`` (x, y, z, w)
    start_angle: float  #: ``Δψ``


def evaluate(
    trajectory, path, weights, mass, beats, starts, *, t0=None, s_hint=0.0, window=None, previous_forward=None, smoothing: Smoothing | None = None,
    flare: bool = False,
) -> Evaluation:
    """Judge a rollout over one wingbeat window (§5.1): every term, weighted and summed.

    Parameters
    ----------
    trajectory : workbench.simulate.Trajectory
        The rollout; its first sample is ``t0`` and its last ``t1`` unless
        ``t0`` cuts it later. It must carry ``joint_torques`` and
        ``feather_backward_sq`` (every :meth:`Simulator.simulate` and
        :meth:`Simulator.rollout` result does).
    path : workbench.path.FlightPath
        The path to follow: in the synthesis the merging path ``p'`` (§6).
    weights : ObjectiveWeights or mapping
        ``w_p ... w_f`` (the bird file's ``[weights]``, Table 2).
    mass : float
        The bird's mass (kg), for E_u.
    beats, starts : sequences
        The beats in force over the window and their absolute start times, for
        the upstroke indicator of E_u; the last beat's ``u_α`` normalizes E_u.
    t0 : float, optional
        Start of the judged window (default the trajectory's first time).
    s_hint, window : float
        Where on ``path`` to look for ``s1`` (see ``FlightPath.closest``).
    previous_forward : (3,), optional
        Facing direction to keep on (near-)vertical path segments (Appendix B).
    smoothing : Smoothing, optional
        Judge with the smooth variant instead (:class:`Smoothing`; also the
        braking ramp of Appendix B). Default: the exact E of §5.1.
    flare : bool
        Appendix B's braking toward the path's speed (beyond the paper;
        :func:`workbench.path.desired_orientation`). Default False.
    """
    from workbench.path import desired_orientation, desired_orientation_from_frame, facing_fallback

    times = _numpy.asarray(trajectory.times, dtype=float)
    k0 = 0 if t0 is None else int(_numpy.searchsorted(times, float(t0) - 1e-12))
    if times.size - k0 < 2:
        raise ParameterError("t0", t0, f"a time before the trajectory's end {times[-1]:g} s")
    if trajectory.joint_torques is None or trajectory.feather_backward_sq is None:
        raise ParameterError("trajectory", "no joint_torques / feather_backward_sq", "a Trajectory from Simulator.simulate or Simulator.rollout")
    t = times[k0:]
    position = trajectory.position[k0:]
    velocity = trajectory.velocity[k0:]
    quat = trajectory.quaternion[k0:]
    omega = trajectory.angular_velocity[k0:]
    beats = list(beats)
    if not beats or not all(isinstance(b, WingbeatParams) for b in beats):
        raise ParameterError("beats", beats, "a non-empty sequence of WingbeatParams")

    s1 = float(path.closest(position[-1], s_hint=s_hint, window=window))
    point, desired_v = path.point(s1), path.velocity(s1)
    speed_start, speed_end = float(_numpy.linalg.norm(velocity[0])), float(_numpy.linalg.norm(velocity[-1]))
    wind_end = trajectory.wind[-1] if trajectory.wind is not None and len(trajectory.wind) else _numpy.zeros(3)
    if smoothing is None:
        q_star = desired_orientation(path, s1, speed_start, speed_end, t[-1] - t[0], wind=wind_end, previous_forward=previous_forward, flare=flare)
    else:
        tangent, curvature, normal = path.frame(s1)
        q_star = desired_orientation_from_frame(
            tangent, curvature * normal, path.speed(s1), speed_start, speed_end, t[-1] - t[0], wind=wind_end,
            fallback_heading=facing_fallback(path, s1, previous_forward), ramp=lambda x: smooth_ramp(x, smoothing), flare=bool(flare),
        )  # fmt: skip
    start_angle = float(rotation_angle(quat[0], q_star))

    from workbench.skeleton import TREE_DOFS

    twist = [TREE_DOFS.index(d) for d in TWIST_DOFS]
    torques = _numpy.asarray(trajectory.joint_torques)[k0:, twist]
    up = upstroke_mask(t[:-1], beats, starts, smoothing=smoothing)
    terms = ObjectiveTerms(
        E_p=position_term(position[-1], point),
        E_v=velocity_term(velocity[-1], desired_v),
        E_r=orientation_term(quat[-1], q_star),
        E_w=angular_velocity_term(t, omega, start_angle, smoothing=smoothing),
        E_u=upstroke_torque_term(t, torques, up, mass, float(beats[-1].alpha), smoothing=smoothing),
        E_f=feather_term(t, _numpy.asarray(trajectory.feather_backward_sq)[k0:]),
    )
    return Evaluation(
        total=weighted_sum(terms, weights),
        terms=terms,
        weighted=terms.weighted(weights),
        s_end=s1,
        path_point=_numpy.asarray(point, dtype=float),
        path_velocity=_numpy.asarray(desired_v, dtype=float),
        desired_orientation=_numpy.asarray(q_star, dtype=float),
        start_angle=start_angle,
    )


def window_terms(
    times,
    position_end,
    velocity_end,
    quaternion_start,
    quaternion_end,
    angular_velocity,
    twist_torques,
    upstroke,
    backward_sq,
    path_point,
    path_velocity,
    desired_quaternion,
    mass,
    alpha,
    *,
    smoothing: Smoothing | None = None,
    gamma_w=GAMMA_W,
    gamma_u=GAMMA_U,
):
    """The six terms of §5.1 from a rollout's pieces, on the shim: the same code as :func:`evaluate`'s terms.

    For a symbolic rollout (CasADi expressions, :mod:`workbench.optimize.shooting`)
    or numpy arrays. Shapes (numpy / CasADi): ``times`` (n + 1,) / (n + 1, 1);
    ``position_end``, ``velocity_end`` (world), ``path_point``,
    ``path_velocity`` 3-vectors; quaternions (4,) / rows (1, 4);
    ``angular_velocity`` (n + 1, 3); ``twist_torques`` (n, 2);
    ``upstroke`` (n,) / (n, 1), ``υ`` (:func:`upstroke_indicator`);
    ``backward_sq`` (n,) / (n, 1). ``alpha`` is the last beat's ``u_α``.
    Steps of zero length add nothing to any term: a symbolic rollout over a
    fixed horizon may end its window early by repeating its last sample
    (the exact maxima are then unchanged, the smooth ones weight by time).
    Returns the tuple ``(E_p, E_v, E_r, E_w, E_u, E_f)``.
    """
    start_angle = np.scalar(_rotation_angle(quaternion_start, desired_quaternion))
    return (
        _squared_distance(position_end, path_point),
        _squared_distance(velocity_end, path_velocity),
        np.scalar(_rotation_angle(quaternion_end, desired_quaternion)) ** 2,
        _angular_velocity(times, angular_velocity, start_angle, gamma_w, smoothing),
        _upstroke_torque(times, twist_torques, upstroke, mass, alpha, gamma_u, smoothing),
        _feather(times, backward_sq),
    )
