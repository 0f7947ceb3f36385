"""What the characteristic points do to the whole bird (§4.4): its glide polar and a tethered wingbeat.

Lesson 04 edits the lift and drag points x0..x4, y0..y2 of Figure 8; this
module carries the edit from one vane segment to the bird:

* :func:`glide_polar`: the bird held with its wings spread
  (:func:`workbench.model.spread_pose`) in a stream at its cruise speed,
  pitched through a range of angles of attack: lift, drag, the glide ratio
  L/D and the steady glide's speed and sink;
* :func:`tethered_forces`: the bird held level in the stream while its joints
  follow a wingbeat (as :meth:`workbench.simulate.Simulator.tethered_beat`):
  the lift and thrust over the beat.

Both hold the feathers unloaded (bend and twist zero) and the pose given, so
every vane segment's angle of attack θ, its ``q = ½ ρ s a |v|²`` and its lift
and drag directions do not depend on the coefficient curves: §4.4's forces
``f_l = q c_l(θ) l``, ``f_d = q c_d(θ) d`` are linear in the curves' values.
:class:`AeroBasis` keeps ``θ``, ``q l`` and ``q d`` of every segment at every
pose, computed once by the feather model itself with the curves set to 1;
any other curves then cost one evaluation of c_l and c_d per segment
(:meth:`AeroBasis.forces`), fast enough to redraw on every slider move.
``with_curves`` on a result gives the same quantities for edited curves.

A bird with the induced and body drag beyond the paper (:mod:`workbench.extra_drag`,
``Bird.with_extra_drag()``) gets them too: the tethered beat's feathers meet
the downwash of the bird's weight at the stream's speed (as in the
simulator), and the glide polar tilts the whole lift back by the wake's angle
at each angle's own glide speed (:meth:`ExtraDrag.force`, the rigid wing's
closed form, which holds for any curves); both add the body's drag.

The glide's speed and sink (:attr:`GlidePolar.glide_speed`, :attr:`GlidePolar.sink_speed`)
are the steady-glide balance of flight mechanics (the force equals the weight),
beyond the paper, which synthesizes flapping flight only.

Frames: the world's x forward (the bird flies toward +x through still air),
z up. Lift is the force's z component, drag minus its x component (glide),
thrust its x component (beat).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as _numpy

from workbench.aero import CoefficientCurve
from workbench.birds import Bird
from workbench.dynamics import GRAVITY
from workbench.errors import ParameterError
from workbench.feathers import FeatherModel, build_feathers
from workbench.model import BirdModel, bird_model, spread_pose
from workbench.wingbeat import CONTROLLED_DOFS, WingbeatParams, targets

__all__ = ["AeroBasis", "GlidePolar", "TetheredForces", "aero_basis", "glide_polar", "tethered_forces", "DEFAULT_GLIDE_ANGLES_DEG"]

#: The angles of attack of :func:`glide_polar` by default, degrees: below zero lift to past the stall.
DEFAULT_GLIDE_ANGLES_DEG = tuple(float(a) for a in range(-10, 31))

_UNIT = CoefficientCurve([(-90.0, 1.0), (90.0, 1.0)], name="one")
_TAIL_SPREAD = CONTROLLED_DOFS.index("tail_spread")


@dataclasses.dataclass(frozen=True, eq=False)
class AeroBasis:
    """Every vane segment's θ and force per unit coefficient at P fixed poses (§4.4).

    Attributes
    ----------
    angle_of_attack : ndarray (P, S)
        θ of each of the S segments, rad.
    lift_per_cl, drag_per_cd : ndarray (P, S, 3)
        ``q l`` and ``q d``, world frame, N: the segment's lift for ``c_l = 1``
        and drag for ``c_d = 1`` (overlap scale included).
    """

    angle_of_attack: _numpy.ndarray
    lift_per_cl: _numpy.ndarray
    drag_per_cd: _numpy.ndarray

    def forces(self, lift, drag) -> _numpy.ndarray:
        """The bird's total force at each pose for curves ``lift``, ``drag`` (P, 3), N: ``Σ c_l(θ) q l + c_d(θ) q d``."""
        cl = _numpy.asarray(lift(self.angle_of_attack), dtype=float)
        cd = _numpy.asarray(drag(self.angle_of_attack), dtype=float)
        return _numpy.einsum("ps,psk->pk", cl, self.lift_per_cl) + _numpy.einsum("ps,psk->pk", cd, self.drag_per_cd)


@functools.lru_cache(maxsize=8)
def _unit_feathers(model: BirdModel) -> FeatherModel:
    """The model's feathers with c_l = c_d = 1: their lift and drag are ``q l`` and ``q d``."""
    return build_feathers(dataclasses.replace(model.bird, lift=_UNIT, drag=_UNIT), model.skeleton)


def aero_basis(bird, states, wind=(0.0, 0.0, 0.0)) -> AeroBasis:
    """:class:`AeroBasis` of ``bird`` at ``states``, each ``(q, v, tail_spread)`` (tree configuration, velocity, rad).

    The feathers are unloaded (their initial state); ``wind`` (world, m/s)
    is the air they meet, the same at every state (default still air).
    """
    model = bird_model(bird)
    feathers = _unit_feathers(model)
    x_f = feathers.initial_state()
    wind = _numpy.asarray(wind, dtype=float).reshape(3)
    thetas, lifts, drags = [], [], []
    for q, v, tail_spread in states:
        loads = feathers.segment_loads(q, v, tail_spread, x_f, wind).values()
        thetas.append(_numpy.concatenate([s.angle_of_attack.reshape(-1) for s in loads]))
        lifts.append(_numpy.concatenate([s.lift.reshape(-1, 3) for s in loads]))
        drags.append(_numpy.concatenate([s.drag.reshape(-1, 3) for s in loads]))
    if not thetas:
        raise ParameterError("states", states, "at least one (q, v, tail_spread)")
    return AeroBasis(_numpy.array(thetas), _numpy.array(lifts), _numpy.array(drags))


def _weight(model: BirdModel) -> float:
    return float(model.skeleton.total_mass * _numpy.linalg.norm(GRAVITY))


def _speed(model: BirdModel, speed) -> float:
    speed = model.bird.reference.cruise_speed if speed is None else speed
    try:
        value = float(speed)
    except (TypeError, ValueError):
        value = float("nan")
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError("speed", speed, "an airspeed > 0 (m/s)")
    return value


def _pitched(q, pitch):
    """``q`` with the trunk pitched nose up by ``pitch`` (rad), and the trunk's body-frame velocity for flying +x at 1 m/s."""
    half = -0.5 * float(pitch)  # a rotation about +y by -pitch raises the nose (x forward, z up)
    q = _numpy.array(q, dtype=float)
    q[3:7] = (0.0, math.sin(half), 0.0, math.cos(half))
    forward = _numpy.array([math.cos(pitch), 0.0, -math.sin(pitch)])  # world +x in the trunk frame
    return q, forward


def _curves(bird: Bird, lift, drag):
    """The curves to evaluate: the bird's, or edited ones checked by :meth:`Bird.with_curves`."""
    edited = bird.with_curves(lift=lift, drag=drag)
    return edited.lift, edited.drag


# --- the glide polar -----------------------------------------------------------------------------


class _OnBasis:
    """What :class:`GlidePolar` and :class:`TetheredForces` share: their poses' forces for curves that can be swapped."""

    def with_curves(self, lift=None, drag=None):
        """The same poses for other curves (or points; :meth:`Bird.with_curves` checks them); ``None`` keeps this one's."""
        lift = self.lift_curve if lift is None else lift
        drag = self.drag_curve if drag is None else drag
        lift, drag = _curves(self.bird, lift, drag)
        return dataclasses.replace(self, lift_curve=lift, drag_curve=drag)

    @functools.cached_property
    def feather_force(self) -> _numpy.ndarray:
        """The feathers' aerodynamic force at each pose (an angle of the polar, a sample of the beat), (n, 3), world, N (§4.4)."""
        return self.basis.forces(self.lift_curve, self.drag_curve)

    @functools.cached_property
    def force(self) -> _numpy.ndarray:
        """Total aerodynamic force at each pose, (n, 3), world, N: the feathers' and, if the bird has them, the induced and body drag."""
        return self.feather_force + self._extra_force(self.feather_force)


def _airspeed(speed, shape):
    """The trunk's airspeed, world: +x at ``speed`` (a number or one per row) through still air, rows of ``shape``."""
    return _numpy.broadcast_to(_numpy.asarray(speed, dtype=float)[..., None] * _numpy.array([1.0, 0.0, 0.0]), shape)


def _glide_extra(bird: Bird, feather_force, speed):
    """:mod:`workbench.extra_drag`'s rigid-wing form on a bird gliding +x at ``speed`` (zero without ``[extra_drag]``)."""
    if bird.extra_drag is None:
        return _numpy.zeros_like(feather_force)
    return bird.extra_drag.force(feather_force, _airspeed(speed, feather_force.shape))


@dataclasses.dataclass(frozen=True, eq=False)
class GlidePolar(_OnBasis):
    """The whole bird's lift and drag with its wings spread, over the angle of attack (:func:`glide_polar`).

    Attributes
    ----------
    angles_deg : ndarray (P,)
        The trunk's angle of attack (pitch against the stream), degrees.
    speed : float
        The stream's speed the forces are computed at, m/s.
    weight : float
        The bird's weight, N.
    lift_curve, drag_curve : CoefficientCurve
        The coefficient curves used (§4.4).
    basis : AeroBasis
    """

    angles_deg: _numpy.ndarray
    speed: float
    weight: float
    lift_curve: CoefficientCurve
    drag_curve: CoefficientCurve
    basis: AeroBasis
    bird: Bird

    def _extra_force(self, feather_force):
        """The wake's lift tilt and the body's drag in the stream at :attr:`speed` (:meth:`ExtraDrag.force`, a rigid wing)."""
        return _glide_extra(self.bird, feather_force, self.speed)

    @property
    def lift(self) -> _numpy.ndarray:
        """Lift, perpendicular to the stream (upward), N."""
        return self.force[:, 2]

    @property
    def drag(self) -> _numpy.ndarray:
        """Drag, along the stream (backward), N."""
        return -self.force[:, 0]

    @functools.cached_property
    def _glide(self) -> tuple[_numpy.ndarray, _numpy.ndarray]:
        """``(U_glide (P,), total force there (P, 3))``: the airspeed at which the force equals the weight.

        The feathers' force grows as ``U²``: ``F(U_g) = F(U) (U_g / U)²``. The
        induced and body drag do not (:mod:`workbench.extra_drag`), so with them
        ``U_g`` is found by fixed-point iteration on ``|F(U_g)| = W``.
        """
        magnitude = _numpy.linalg.norm(self.feather_force, axis=1)
        glide = self.speed * _numpy.sqrt(self.weight / _numpy.where(magnitude > 0.0, magnitude, _numpy.nan))
        for _ in range(30 if self.bird.extra_drag is not None else 0):
            feathers = self.feather_force * ((glide / self.speed) ** 2)[:, None]
            total = _numpy.linalg.norm(feathers + _glide_extra(self.bird, feathers, glide), axis=1)
            glide = glide * (self.weight / total) ** 0.25  # a damped step toward |F| = W
        feathers = self.feather_force * ((glide / self.speed) ** 2)[:, None]
        return glide, feathers + _glide_extra(self.bird, feathers, glide)

    @property
    def glide_ratio(self) -> _numpy.ndarray:
        """L / D: metres flown forward per metre of height lost in a steady glide at each angle (§4.4's forces)."""
        force = self._glide[1]
        return force[:, 2] / -force[:, 0]

    @property
    def glide_speed(self) -> _numpy.ndarray:
        """Airspeed of the steady glide at each angle, m/s: where the force equals the weight (``U √(W / |F|)`` for the feathers alone)."""
        return self._glide[0]

    @property
    def sink_speed(self) -> _numpy.ndarray:
        """Sink rate of the steady glide, m/s: ``U_glide sin γ``, ``tan γ = D / L`` (NaN where L <= 0: no glide)."""
        glide, force = self._glide
        lift, drag = force[:, 2], -force[:, 0]
        return _numpy.where(lift > 0.0, glide * drag / _numpy.hypot(lift, drag), _numpy.nan)

    def best_glide(self) -> tuple[float, float]:
        """``(angle_deg, L/D)`` of the largest glide ratio among the angles (lift > 0)."""
        ratio = _numpy.where(self._glide[1][:, 2] > 0.0, self.glide_ratio, -_numpy.inf)
        k = int(_numpy.argmax(ratio))
        return float(self.angles_deg[k]), float(ratio[k])


def glide_polar(bird="eagle", angles_deg=DEFAULT_GLIDE_ANGLES_DEG, speed=None) -> GlidePolar:
    """The bird's glide polar: held with its wings spread in a stream, pitched through ``angles_deg`` (§4.4).

    Parameters
    ----------
    bird : str, path, Bird or BirdModel
        Its coefficient curves are the polar's; :meth:`GlidePolar.with_curves`
        gives the polar of edited ones at almost no cost.
    angles_deg : sequence of float
        Angles of attack of the trunk against the stream, degrees, in (-90, 90).
    speed : float, optional
        The stream's speed, m/s; default the bird's cruise speed (``reference.cruise_speed_m_per_s``).

    The pose is :func:`workbench.model.spread_pose` (joints mid-range, elbow
    and wrist spread), the feathers unloaded, the air still and the bird
    moving forward at ``speed``.
    """
    model = bird_model(bird)
    angles = _numpy.atleast_1d(_numpy.asarray(angles_deg, dtype=float))
    if angles.ndim != 1 or angles.size == 0 or not _numpy.all(_numpy.isfinite(angles)) or _numpy.any(_numpy.abs(angles) >= 90.0):
        raise ParameterError("angles_deg", angles_deg, "angles of attack in (-90, 90) degrees")
    speed = _speed(model, speed)
    q0, tail_spread = spread_pose(model.skeleton)
    states = []
    for angle in angles:
        q, forward = _pitched(q0, math.radians(angle))
        v = _numpy.zeros(model.skeleton.tree.nv)
        v[0:3] = speed * forward
        states.append((q, v, tail_spread))
    basis = aero_basis(model, states)
    return GlidePolar(angles, speed, _weight(model), model.bird.lift, model.bird.drag, basis, model.bird)


# --- a tethered wingbeat --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class TetheredForces(_OnBasis):
    """A wingbeat's aerodynamic force on the bird held in the stream (:func:`tethered_forces`), world frame.

    Attributes
    ----------
    times : ndarray (n,)
        Sample times within the beat, s.
    beat : WingbeatParams
    speed, pitch : float
        The stream's speed (m/s) and the trunk's pitch (rad, nose up).
    weight : float
        N.
    lift_curve, drag_curve : CoefficientCurve
    basis : AeroBasis
    """

    times: _numpy.ndarray
    beat: WingbeatParams
    speed: float
    pitch: float
    weight: float
    lift_curve: CoefficientCurve
    drag_curve: CoefficientCurve
    basis: AeroBasis
    bird: Bird

    def _extra_force(self, feather_force):
        """The body's drag at :attr:`speed` (the feathers met the weight's downwash already: :func:`tethered_forces`)."""
        if self.bird.extra_drag is None:
            return _numpy.zeros_like(feather_force)
        return self.bird.extra_drag.parasite(_airspeed(self.speed, feather_force.shape))

    @property
    def lift(self) -> _numpy.ndarray:
        """Upward force at each sample, N."""
        return self.force[:, 2]

    @property
    def thrust(self) -> _numpy.ndarray:
        """Forward force at each sample, N (negative: net drag)."""
        return self.force[:, 0]

    @property
    def mean_lift(self) -> float:
        """Beat-averaged upward force, N."""
        return float(self.lift.mean())

    @property
    def mean_thrust(self) -> float:
        """Beat-averaged forward force, N."""
        return float(self.thrust.mean())

    @property
    def lift_to_weight(self) -> float:
        return self.mean_lift / self.weight


def tethered_forces(bird="eagle", beat: WingbeatParams | None = None, speed=None, samples: int = 64, pitch: float = 0.0) -> TetheredForces:
    """A wingbeat's lift and thrust on the bird held in a steady stream (§4.4; "tethered flight").

    The trunk is held at ``pitch`` (rad, nose up) and moves forward at
    ``speed`` (default the cruise speed) through still air; the joints follow
    the beat's PD targets exactly; the feathers are unloaded. The same setting
    as :meth:`workbench.simulate.Simulator.tethered_beat`, sampled at
    ``samples`` phases of one beat (default beat: ``bird.default_wingbeat()``),
    for any curves through :meth:`TetheredForces.with_curves`.
    """
    model = bird_model(bird)
    beat = model.bird.default_wingbeat() if beat is None else beat
    if not isinstance(beat, WingbeatParams):
        raise ParameterError("beat", beat, "a WingbeatParams")
    if not (isinstance(samples, (int, _numpy.integer)) and samples >= 2):
        raise ParameterError("samples", samples, "an integer >= 2")
    if not (isinstance(pitch, (int, float)) and abs(float(pitch)) < 0.5 * math.pi):
        raise ParameterError("pitch", pitch, "a trunk pitch in (-π/2, π/2) rad")
    speed = _speed(model, speed)
    sk = model.skeleton
    joints = [i for i, j in enumerate(sk.tree_joint) if j >= 0]
    times = float(beat.duration) * _numpy.arange(samples) / samples
    states = []
    for t in times:
        tg = targets(beat, float(t), model.bird.limits)
        qa, qd = _numpy.asarray(tg.q, dtype=float).reshape(-1), _numpy.asarray(tg.qdot, dtype=float).reshape(-1)
        q, forward = _pitched(_numpy.asarray(sk.configuration(qa), dtype=float).reshape(-1), float(pitch))
        v = _numpy.zeros(sk.tree.nv)
        v[0:3] = speed * forward
        v[6:] = qd[joints]
        states.append((q, v, float(qa[_TAIL_SPREAD])))
    wind = _numpy.zeros(3)
    if model.bird.extra_drag is not None:  # the downwash of the weight at this speed (held level: straight down)
        wind = model.bird.extra_drag.downwash(_numpy.array([speed, 0.0, 0.0]), _numpy.array([0.0, 0.0, 1.0]), _weight(model))
    basis = aero_basis(model, states, wind)
    return TetheredForces(times, beat, speed, float(pitch), _weight(model), model.bird.lift, model.bird.drag, basis, model.bird)
