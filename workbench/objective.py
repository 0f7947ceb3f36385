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
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.wingbeat import TWO_PI, WingbeatParams, start_phase

__all__ = [
    "GAMMA_W",
    "GAMMA_U",
    "TERMS",
    "TWIST_DOFS",
    "ramp",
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
    a = a / na[..., None]
    b = b / nb[..., None]
    # r = a* b: w = a·b, vec = a_w b_v - b_w a_v - a_v × b_v
    w = _numpy.sum(a * b, axis=-1)
    vec = a[..., 3:4] * b[..., :3] - b[..., 3:4] * a[..., :3] - _numpy.cross(a[..., :3], b[..., :3])
    return 2.0 * _numpy.arctan2(_numpy.linalg.norm(vec, axis=-1), _numpy.abs(w))


# --- the six terms -----------------------------------------------------------------------


def position_term(position_end, path_point):
    """``E_p = |q_p(t1) - p(s1)|²`` (m²): trunk position at the beat's end against the closest path point."""
    d = _array("position_end", position_end, (3,)) - _array("path_point", path_point, (3,))
    return float(d @ d)


def velocity_term(velocity_end, path_velocity):
    """``E_v = |q̇_p(t1) - v(s1)|²`` (m²/s²): trunk velocity at the beat's end against the desired velocity."""
    d = _array("velocity_end", velocity_end, (3,)) - _array("path_velocity", path_velocity, (3,))
    return float(d @ d)


def orientation_term(quaternion_end, quaternion_desired):
    """``E_r = ψ(q_r(t1), q*_r(s1))²`` (rad²): trunk orientation at the beat's end against the desired one."""
    return float(rotation_angle(quaternion_end, quaternion_desired)) ** 2


def angular_velocity_term(times, angular_velocity, start_angle, gamma=GAMMA_W):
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

    ``∫|ω| dt`` by the trapezoidal rule. The turn the beat needs, ``Δψ``, is
    free; only rotation beyond it (as an average, and as the peak rate held
    over the beat) is penalized.
    """
    t = _times(times)
    w = _array("angular_velocity", angular_velocity, (3,))
    if w.shape != (t.size, 3):
        raise ParameterError("angular_velocity.shape", w.shape, f"({t.size}, 3), one row per time")
    _check_gamma(gamma)
    speed = _numpy.linalg.norm(w, axis=1)
    integral = float(_numpy.sum(0.5 * (speed[1:] + speed[:-1]) * _numpy.diff(t)))
    excess = gamma * integral + (1.0 - gamma) * float(speed.max()) * (t[-1] - t[0]) - float(start_angle)
    return float(ramp(excess)) ** 2


def upstroke_torque_term(times, torques, upstroke, mass, alpha, gamma=GAMMA_U):
    """``E_u = (1/m²) Σ_j (γ/(u_α Δt) ∫ τ_j² υ dt + (1 - γ) max_t τ_j² υ)`` ((N m / kg)²).

    Parameters
    ----------
    times : (n + 1,)
        Step boundaries over the window, s.
    torques : (n, J)
        Torques of the DOFs of V (the two forearm twists) during each step, N m.
    upstroke : (n,) bool
        ``υ``: True for the steps in an upstroke.
    mass : float
        The bird's mass ``m``, kg.
    alpha : float
        ``u_α``, the beat's downstroke fraction.
    gamma : float
        ``γ_u`` (default 0.1).

    The integral uses each step's torque over the step (rectangle rule).
    Note: the paper normalizes the integral by ``u_α Δt`` although the
    upstroke lasts ``(1 - u_α) Δt``; the printed form is kept (NOTES.md §5.1).
    """
    t = _times(times)
    tau = _array("torques", torques)
    if tau.ndim == 1:
        tau = tau[:, None]
    up = _numpy.asarray(upstroke, dtype=bool).reshape(-1)
    if tau.shape[0] != t.size - 1 or up.size != t.size - 1:
        raise ParameterError("torques.shape", tau.shape, f"({t.size - 1}, J) and upstroke ({t.size - 1},): one row per step")
    if not (mass > 0):
        raise ParameterError("mass", mass, "a positive mass (kg)")
    if not (0.0 < alpha < 1.0):
        raise ParameterError("alpha", alpha, "a downstroke fraction in (0, 1)")
    _check_gamma(gamma)
    dt = _numpy.diff(t)
    sq = tau**2 * up[:, None]
    integral = (sq * dt[:, None]).sum(axis=0)
    peak = sq.max(axis=0) if sq.size else _numpy.zeros(tau.shape[1])
    per_dof = gamma / (alpha * (t[-1] - t[0])) * integral + (1.0 - gamma) * peak
    return float(per_dof.sum()) / mass**2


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
    return float(b @ _numpy.diff(t)) / (t[-1] - t[0])


def _check_gamma(gamma):
    if not (0.0 <= gamma <= 1.0):
        raise ParameterError("gamma", gamma, "a weight in [0, 1]")


def upstroke_mask(times, beats, starts):
    """``υ`` at each time: True in an upstroke of the beat in force at that time.

    ``beats``: consecutive WingbeatParams, ``starts``: the absolute start time
    of each (s). A beat starts at mid-upstroke (``φ = π (1 + u_α)``, §4.3), so
    its upstroke is where ``φ mod 2π ≥ 2π u_α`` (the phase transform maps the
    downstroke onto ``[0, 2π u_α)``, §4.2). Before the first start the first
    beat is extended backward.
    """
    t = _numpy.asarray(times, dtype=float).reshape(-1)
    beats = list(beats)
    starts = _numpy.asarray(starts, dtype=float).reshape(-1)
    if len(beats) != starts.size or not beats:
        raise ParameterError("starts", starts, "one start time per beat")
    which = _numpy.clip(_numpy.searchsorted(starts, t, side="right") - 1, 0, len(beats) - 1)
    out = _numpy.zeros(t.size, dtype=bool)
    for i, beat in enumerate(beats):
        sel = which == i
        alpha = float(beat.alpha)
        phi = _numpy.mod(start_phase(alpha) + TWO_PI * (t[sel] - starts[i]) / float(beat.duration), TWO_PI)
        out[sel] = phi >= TWO_PI * alpha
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


def evaluate(trajectory, path, weights, mass, beats, starts, *, t0=None, s_hint=0.0, window=None, previous_forward=None) -> Evaluation:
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
    """
    from workbench.path import desired_orientation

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
    q_star = desired_orientation(path, s1, speed_start, speed_end, t[-1] - t[0], wind=wind_end, previous_forward=previous_forward)
    start_angle = float(rotation_angle(quat[0], q_star))

    from workbench.skeleton import TREE_DOFS

    twist = [TREE_DOFS.index(d) for d in TWIST_DOFS]
    torques = _numpy.asarray(trajectory.joint_torques)[k0:, twist]
    up = upstroke_mask(t[:-1], beats, starts)
    terms = ObjectiveTerms(
        E_p=position_term(position[-1], point),
        E_v=velocity_term(velocity[-1], desired_v),
        E_r=orientation_term(quat[-1], q_star),
        E_w=angular_velocity_term(t, omega, start_angle),
        E_u=upstroke_torque_term(t, torques, up, mass, float(beats[-1].alpha)),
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
