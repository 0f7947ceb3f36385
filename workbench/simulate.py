"""Rollouts of the PD-controlled bird: numpy reference path and compiled fast path (§3, §4).

One step (§3): PD targets ``q*``, ``q̇*`` from the beat (or a blended pair of
beats, §4.3) at time ``t``; PD torques ``τ = k1 (q* - q) + k2 (q̇* - q̇)`` on
the 14 tree joints; the tail spread's first-order law; the feathers'
aerodynamic wrenches on every link (§4.4, with the wind; for a bird whose
file asks for it, the wind plus the downwash of its weight, and the body's
drag on the trunk: :mod:`workbench.extra_drag`, beyond the paper); articulated-body
forward dynamics with gravity; then the integrator. The same equations run
on numpy (:meth:`Simulator.step`, the readable reference) and, traced with
CasADi, as a compiled ``mapaccum`` chunk (:mod:`workbench.compiled`). In the
compiled chunk the feathers' kernel is hand-written C vectorized across
feathers (:mod:`workbench.feather_kernel`, equal to the traced one to about
1e-15; ``feather_kernel="casadi"`` keeps the traced one, which the
interpreter and the gradients always run).

State layout
------------
``x = [q (21), v (20), tail_spread (1), feather states (n_f)]`` with the
conventions of :mod:`workbench.dynamics` (``q = [p_w, quat xyzw, 14 angles]``,
``v = [trunk linear, angular velocity in the trunk frame, 14 rates]``);
:func:`state_names` names every entry, so a :class:`SimulationDiverged`
says which DOF blew up.

Parameters of the compiled step
-------------------------------
``p`` (:data:`N_P` = 57 values, :func:`beat_parameters`): two beats'
``WingbeatParams.to_vector()`` (27 each), the absolute start time of the
first, the absolute transition time ``tT`` and the blend half-width ``tb``.
The targets are computed inside the step from ``p`` and ``t``, so one
compiled library serves every beat. The wind (world, m/s) is the per-step
input ``u`` (3), evaluated at each step's start time by :meth:`Wind.at`
(held over the step).

Integrators
-----------
* ``"semi_implicit_euler"`` (default, one dynamics evaluation per step):
  ``v⁺ = v + dt v̇``, ``q⁺ = integrate_configuration(q, v⁺, dt)`` (symplectic
  Euler, first order); the tail spread by backward Euler of its linear law
  (unconditionally stable); the feather states linearly implicitly in their
  springs, ``f⁺ = f + dt ḟ / (1 + dt κ)`` with ``κ = k (1 + 3 (θ/θ_ref)²) / c``
  (:meth:`FeatherModel.evaluate`): backward Euler of the spring, explicit in
  the aerodynamic torque, stable for any step however stiff the spring.
* ``"rk4"``: classical Runge-Kutta 4 on the whole state (reference, four
  dynamics and aero evaluations per step; wind held over the step).
* ``stable_pd=True`` (with semi-implicit Euler; not in the paper; **the
  default**): Tan, Liu & Turk 2011. The PD law is evaluated at the end of the
  step, ``τ = k1 (q*(t+dt) - q - dt v⁺) - k2 (v⁺ - q̇*(t+dt))`` with
  ``v⁺ = v + dt v̇``; its ``v̇`` part is moved into the articulated inertia as
  the armature ``dt k2 + dt² k1`` per joint (:func:`forward_dynamics`'s
  ``armature``), which makes the spring-damper implicit: stable far above
  the paper's step. ``pd_point=θ`` (default 1) evaluates the law at
  ``t + θ dt`` instead, ``τ = k1 (q*(t+θdt) - q - θ dt v⁺) - k2 (v + θ dt v̇ - q̇*(t+θdt))``,
  with the armature ``θ (dt k2 + dt² k1)``: the implicit spring-damper's own
  damping ``θ k1 dt`` (0.4 of ``k2`` at θ = 1 and the bundled gains' ω dt =
  0.4) shrinks with θ. θ = 1/2 (the midpoint) stays stable at 8 times the
  paper's step and errs about 0.6 times as much as θ = 1 against RK4
  (tests); a shipped eagle-full beat's trunk velocity, against RK4 at a
  quarter step: 0.31 against 0.47 m/s in a landing beat at Table 2's step,
  0.57 against 0.77 at twice it (``benchmarks/step_size.py``). Smaller θ
  approach the explicit PD, and its ringing (below).
* ``stable_pd=False``: the paper's explicit PD (§3). At Table 2's step it
  rings: the aerodynamic damping of the wing's twist about its long axis
  (shoulder and forearm twist: little inertia, a large chord-wise lever) is
  explicit and at or past explicit Euler's limit, so those joint rates
  alternate sign every step (default beat, 1 ms: eagle bounded, raven
  growing -6.3, 4.8, -7.3, 6.0, -8.1 rad/s). Stable PD's armature and implicit
  damping remove it (mean |second difference| / mean |rate| of the forearm
  twist rate over the beat: eagle 0.50 -> 0.012, raven 1.40 -> 0.016,
  sparrow 0.018 -> 0.014), as do RK4 or half the step.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import weakref
from pathlib import Path

import casadi as _ca
import numpy as _numpy

from workbench import np
from workbench.compiled import DEFAULT_FLAGS, Stepper, compile_rollout, rollout
from workbench.dynamics import GRAVITY, configuration_derivative, forward_dynamics, forward_kinematics, integrate_configuration
from workbench.errors import CompilationError, ParameterError, SimulationDiverged
from workbench.model import BirdModel, bird_model
from workbench.feathers import FeatherModel, FeatherModelProtocol, build_feathers
from workbench.skeleton import TREE_DOFS, Skeleton, neutral_state
from workbench.spatial import mm, quat_to_rotation, rotation_matrices
from workbench.state import StateLayout, state_names
from workbench.wind import Gust, Wind, as_wind
from workbench.wingbeat import CONTROLLED_DOFS, WingbeatParams, blended_targets, default_blend_half_width, half_width_after, targets

__all__ = [
    "INTEGRATORS",
    "N_BEAT",
    "N_P",
    "N_Y",
    "Gust",
    "Wind",
    "Trajectory",
    "AeroBreakdown",
    "TetheredBeat",
    "Simulator",
    "build",
    "simulator",
    "beat_parameters",
    "pd_targets",
    "schedule_parameters",
    "state_names",
    "initial_state",
]

log = logging.getLogger(__name__)

INTEGRATORS = ("semi_implicit_euler", "rk4")

#: Compiler flags of the step's library when it links the C feather kernel. ``-O2``
#: rather than :data:`workbench.compiled.DEFAULT_FLAGS`' ``-O1``: with the kernel
#: out of it, the step's C is MX glue with loops over the 170-218 feather
#: states, which ``-O2`` vectorizes (eagle 10.6-11.3 -> 9.7-10.7 µs a step,
#: the same bits; gcc 12 took 14 s instead of 8 on a loaded machine, once).
C_KERNEL_STEP_FLAGS = ("-O2", "-fno-math-errno", "-ffp-contract=off")

#: Entries of one beat's parameter vector (``WingbeatParams.to_vector()``, asymmetric form).
N_BEAT = len(WingbeatParams.names(False))

#: Entries of the step's parameter vector ``p``: two beats, start, transition, half-width.
N_P = 2 * N_BEAT + 3

#: A single beat is packed as a "blend" whose transition lies this far (s) in the
#: future: the blend weight is then exactly 0, so the targets are the beat's own.
_NO_TRANSITION = 1.0e6

_TAIL_SPREAD = CONTROLLED_DOFS.index("tail_spread")

_N_TORQUES = len(TREE_DOFS)

#: Entries of the step's output ``y``: aerodynamic force (world, 3), the
#: applied joint torques (14, TREE_DOFS order) and ``max_j b_j²`` (1, §5.1 E_f).
N_Y = 3 + _N_TORQUES + 1


# --- the parameter vector ------------------------------------------------------------------


def beat_parameters(first: WingbeatParams, second: WingbeatParams | None = None, *, start=0.0, transition=None, half_width=None):
    """The step's parameter vector ``p`` (:data:`N_P`,) for one beat or a blended pair (§4.3).

    Parameters
    ----------
    first : WingbeatParams
        The beat that starts (mid-upstroke) at ``start``.
    second : WingbeatParams, optional
        The next beat. Without it, ``first`` repeats periodically.
    start : float
        Absolute time (s) of the start of ``first``.
    transition : float, optional
        Absolute time ``tT`` of the transition; default ``start + first.duration``.
    half_width : float, optional
        Blend half-width ``tb`` (s); default :func:`default_blend_half_width`.
    """
    if second is None:
        return _numpy.concatenate([first.to_vector(), first.to_vector(), [start, start + _NO_TRANSITION, 1.0]])
    tT = start + float(first.duration) if transition is None else float(transition)
    tb = default_blend_half_width(first, second) if half_width is None else float(half_width)
    shorter = min(float(first.duration), float(second.duration))
    if not 0 < tb <= 0.5 * shorter:
        raise ParameterError("half_width", half_width, f"a blend half-width in (0, {0.5 * shorter:g}] s")
    return _numpy.concatenate([first.to_vector(), second.to_vector(), [start, tT, tb]])


def schedule_parameters(previous: WingbeatParams | None, beat: WingbeatParams, previous_start: float, start: float):
    """``p`` for ``beat`` starting at ``start``, blended out of ``previous`` (started at ``previous_start``), §4.3.

    The synthesis's convention (§6): the transition's ``tb`` is
    :func:`workbench.wingbeat.half_width_after` the previous beat; without a
    previous beat, ``beat`` alone.
    """
    if previous is None:
        return beat_parameters(beat, start=start)
    return beat_parameters(previous, beat, start=previous_start, transition=start, half_width=half_width_after(previous))


def pd_targets(p, t, limits):
    """``(q*, q̇*)`` (15 each, CONTROLLED_DOFS order) at absolute time ``t`` from the packed ``p`` (§4.1–4.3).

    What the step's PD law tracks: ``p`` from :func:`beat_parameters`, ``t``
    a number or CasADi symbol, ``limits`` the bird's joint limits.
    """
    first = WingbeatParams.from_vector(p[0:N_BEAT], symmetric=False)
    second = WingbeatParams.from_vector(p[N_BEAT : 2 * N_BEAT], symmetric=False)
    start, tT, tb = p[2 * N_BEAT], p[2 * N_BEAT + 1], p[2 * N_BEAT + 2]
    return tuple(blended_targets(first, second, t, limits, start, tT, tb))


_pd_targets = pd_targets  # the name tests used before it was public


# --- names and states ---------------------------------------------------------------------


def _bound(layout: StateLayout):
    """Magnitudes beyond which a state counts as exploded (finite but meaningless)."""
    bound = _numpy.empty(layout.size)
    bound[layout.POSITION], bound[layout.QUATERNION], bound[layout.JOINT_ANGLES] = 1e6, 1.5, 100.0  # m; unit quaternion; rad (16 turns)
    bound[layout.LINEAR_VELOCITY], bound[layout.ANGULAR_VELOCITY], bound[layout.JOINT_RATES] = 1e4, 1e4, 1e5  # m/s; rad/s
    bound[layout.TAIL_SPREAD], bound[layout.FEATHERS] = 100.0, 1e3
    return bound


def _cat(parts):
    if np.is_casadi(*parts):
        return _ca.vertcat(*parts)
    return _numpy.concatenate([_numpy.atleast_1d(_numpy.asarray(x, dtype=float)).reshape(-1) for x in parts])


def initial_state(skeleton, feathers, speed=None, position=(0.0, 0.0, 0.0), angles=None):
    """A state vector ``x``: the neutral state (:func:`workbench.skeleton.neutral_state`), or ``angles``.

    Parameters
    ----------
    skeleton : Skeleton
    feathers : FeatherModel
    speed : float, optional
        Forward airspeed (m/s); default the bird's cruise speed.
    position : (3,) floats
        Trunk position, world, m.
    angles : (15,) floats, optional
        Controlled-DOF angles (CONTROLLED_DOFS order, rad), e.g. a beat's
        ``targets(beat, 0).q`` to start on the pattern; rates stay 0.
    """
    speed = skeleton.bird.reference.cruise_speed if speed is None else float(speed)
    q, v, spread = neutral_state(skeleton, speed, position)
    if angles is not None:
        angles = _numpy.asarray(angles, dtype=float).reshape(-1)
        q = skeleton.configuration(angles, position)
        spread = float(angles[_TAIL_SPREAD])
    return _cat([q, v, spread, _numpy.asarray(feathers.initial_state(), dtype=float)])


# --- the trajectory ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class Trajectory:
    """A rollout: states at ``times`` and the aerodynamic force of every step.

    Attributes
    ----------
    times : ndarray (n + 1,)
        Seconds.
    states : ndarray (n + 1, n_x)
        ``states[k]`` at ``times[k]`` (layout in the module docstring).
    names : tuple of str (n_x,)
    aero_force : ndarray (n, 3)
        Total aerodynamic force on the bird (world, N) at the start of each step.
    wind : ndarray (n, 3), optional
        The wind (world, m/s) each step was taken in.
    joint_torques : ndarray (n, 14), optional
        The torques the PD controllers applied on the tree joints during each
        step (N m, TREE_DOFS order; with stable PD the implicit law's, i.e.
        including its armature term), for §5.1's E_u and the results files.
    feather_backward_sq : ndarray (n,), optional
        ``max_j b_j²`` over the feathers at each step's start (m²/s²), §5.1's E_f
        integrand (:meth:`workbench.feathers.FeatherModel.backward_speeds`).
    """

    times: _numpy.ndarray
    states: _numpy.ndarray
    names: tuple
    aero_force: _numpy.ndarray
    wind: _numpy.ndarray | None = None
    joint_torques: _numpy.ndarray | None = None
    feather_backward_sq: _numpy.ndarray | None = None

    def __getitem__(self, name):
        """The time series of one state entry by name (``traj["elbow_bend_left"]``)."""
        return self.states[:, self.names.index(name)]

    @property
    def layout(self) -> StateLayout:
        """Where each part of a state sits (:class:`workbench.state.StateLayout`)."""
        return StateLayout.of(self.names)

    @property
    def q(self):
        return self.layout.q(self.states)

    @property
    def v(self):
        return self.layout.v(self.states)

    @property
    def position(self):
        """Trunk position, world (n + 1, 3), m."""
        return self.layout.position(self.states)

    @property
    def quaternion(self):
        """Trunk orientation (x, y, z, w), body to world (n + 1, 4)."""
        return self.layout.quaternion(self.states)

    @property
    def rotation(self):
        """Trunk rotation matrices (n + 1, 3, 3), body to world."""
        return rotation_matrices(self.quaternion)

    @property
    def euler(self):
        """Trunk roll, pitch, yaw (n + 1, 3), rad (ZYX convention about world axes)."""
        R = self.rotation
        roll = _numpy.arctan2(R[:, 2, 1], R[:, 2, 2])
        pitch = -_numpy.arcsin(_numpy.clip(R[:, 2, 0], -1, 1))
        yaw = _numpy.arctan2(R[:, 1, 0], R[:, 0, 0])
        return _numpy.stack([roll, pitch, yaw], -1)

    @property
    def velocity(self):
        """Trunk origin velocity, world (n + 1, 3), m/s."""
        return _numpy.einsum("nij,nj->ni", self.rotation, self.layout.linear_velocity(self.states))

    @property
    def angular_velocity(self):
        """Trunk angular velocity, trunk frame (n + 1, 3), rad/s."""
        return self.layout.angular_velocity(self.states)

    @property
    def joint_angles(self):
        """The 15 controlled-DOF angles (n + 1, 15), CONTROLLED_DOFS order (tail spread last), rad."""
        return _numpy.column_stack([self[d] for d in CONTROLLED_DOFS])

    @property
    def feather_states(self):
        return self.layout.feather_states(self.states)

    def mean_aero_force(self):
        """Time average of the aerodynamic force over the rollout, world (3,), N."""
        return self.aero_force.mean(axis=0)


@dataclasses.dataclass(frozen=True)
class AeroBreakdown:
    """Aerodynamic forces along a rollout, per link and per feather, world frame (:meth:`Simulator.aero_breakdown`).

    Attributes
    ----------
    times : ndarray (m,)
        The sampled steps' start times, s.
    link_names : tuple of str (n_bodies,)
    link_force : ndarray (m, n_bodies, 3)
        Lift + drag of the feathers each link carries, N (zero for links without feathers).
    feather_names : tuple of str (F,)
        ``"primary_1_left"``, ... (:attr:`FeatherModel.feather_names`).
    feather_lift, feather_drag : ndarray (m, F, 3)
        Per feather, summed over its vane segments, N.
    """

    times: _numpy.ndarray
    link_names: tuple
    link_force: _numpy.ndarray
    feather_names: tuple
    feather_lift: _numpy.ndarray
    feather_drag: _numpy.ndarray

    @property
    def total(self) -> _numpy.ndarray:
        """The bird's total aerodynamic force (m, 3), N."""
        return self.link_force.sum(axis=1)


@dataclasses.dataclass(frozen=True)
class TetheredBeat:
    """One beat's aerodynamic force on a held bird (:meth:`Simulator.tethered_beat`), world frame.

    Attributes
    ----------
    times : ndarray (n,)
        Sample times within the beat, s.
    force : ndarray (n, 3)
        Total aerodynamic force, N.
    moment : ndarray (n, 3)
        Its moment about the bird's centre of mass, N m (``y`` > 0 pitches the nose down).
    weight : float
        The bird's weight, N.
    speed, pitch : float
        The stream speed (m/s) and trunk pitch (rad, nose up) it was held at.
    """

    times: _numpy.ndarray
    force: _numpy.ndarray
    moment: _numpy.ndarray
    weight: float
    speed: float
    pitch: float

    @property
    def mean_force(self) -> _numpy.ndarray:
        """Beat-averaged force (3,), N."""
        return self.force.mean(axis=0)

    @property
    def mean_moment(self) -> _numpy.ndarray:
        """Beat-averaged moment about the centre of mass (3,), N m."""
        return self.moment.mean(axis=0)

    @property
    def lift_to_weight(self) -> float:
        """Mean vertical force over the weight."""
        return float(self.mean_force[2] / self.weight)


# --- the simulator --------------------------------------------------------------------------


class Simulator:
    """Rollouts of one bird (§3, §4): see the module docstring and :func:`build`."""

    def __init__(
        self,
        bird,
        *,
        feathers=None,
        integrator="semi_implicit_euler",
        stable_pd=None,
        dt=None,
        mode="auto",
        chunk=100,
        gravity=GRAVITY,
        cache_dir=None,
        bound=None,
        feather_kernel="auto",
        pd_point=1.0,
    ):
        if integrator not in INTEGRATORS:
            raise ParameterError("integrator", integrator, f"one of {INTEGRATORS}")
        if mode not in ("auto", "compiled", "interpreted", "numpy"):
            raise ParameterError("mode", mode, '"auto", "compiled", "interpreted" or "numpy"')
        if feather_kernel not in ("auto", "c", "casadi"):
            raise ParameterError("feather_kernel", feather_kernel, '"auto", "c" or "casadi"')
        if stable_pd is None:  # the default: stable PD where it exists (see the module docstring)
            stable_pd = integrator == "semi_implicit_euler"
        if stable_pd and integrator != "semi_implicit_euler":
            raise ParameterError("stable_pd", stable_pd, 'False with integrator="rk4" (stable PD is built on semi-implicit Euler)')
        if isinstance(pd_point, bool) or not isinstance(pd_point, (int, float)) or not 0.0 < pd_point <= 1.0:
            raise ParameterError("pd_point", pd_point, "a fraction of the step in (0, 1]: where stable PD evaluates its law (1 the end, Tan et al.; 0.5 the midpoint)")
        if pd_point != 1.0 and not stable_pd:
            raise ParameterError("pd_point", pd_point, "1 without stable PD (the explicit PD evaluates its law at the step's start)")
        if isinstance(bird, Skeleton):
            feathers = build_feathers(bird.bird, bird) if feathers is None else feathers
            model = BirdModel(bird.bird, bird, feathers)
        else:  # a name, file, Bird or BirdModel: its one cached model (workbench.model)
            model = bird_model(bird)
            if feathers is not None and feathers is not model.feathers:
                model = BirdModel(model.bird, model.skeleton, feathers)
            feathers = model.feathers
        self.model = model  #: the bird, skeleton and feathers this simulator runs (workbench.model.BirdModel)
        self.skeleton = model.skeleton
        self.bird = self.skeleton.bird
        self.tree = self.skeleton.tree
        if not isinstance(feathers, FeatherModelProtocol):
            raise ParameterError("feathers", type(feathers).__name__, "a feather model (workbench.feathers.FeatherModelProtocol: FeatherModel, NoFeathers, ...)")
        self.feathers = feathers
        self.integrator = integrator
        self.stable_pd = bool(stable_pd)
        self.pd_point = float(pd_point)  #: θ: stable PD's law at t + θ dt, its armature θ (dt k2 + dt² k1) (module docstring)
        self.dt = float(self.bird.time_step if dt is None else dt)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError("dt", dt, "a positive time step (s)")
        self.gravity = tuple(float(g) for g in gravity)
        g = float(_numpy.linalg.norm(self.gravity))
        self.weight = float(self.skeleton.total_mass) * g  #: the bird's weight m|g|, N
        self._vertical = tuple(-_numpy.asarray(self.gravity) / g) if g > 0 else (0.0, 0.0, 1.0)  # the world's up, against gravity
        self.n_f = int(feathers.n_states)
        self.layout = StateLayout(self.n_f)
        self.names = state_names(tuple(feathers.state_names))
        self.n_x = self.layout.size
        self.bound = _bound(self.layout) if bound is None else _numpy.broadcast_to(_numpy.asarray(bound, dtype=float), (self.n_x,))
        joints = [i for i, j in enumerate(self.skeleton.tree_joint) if j >= 0]  # tree order = CONTROLLED_DOFS order
        self._k1 = self.skeleton.k1[joints]
        self._k2 = self.skeleton.k2[joints]
        self.armature = self._armature(self.dt) if self.stable_pd else None
        self.mode = mode
        self.stepper: Stepper | None = None
        self.feather_kernel = "casadi"  #: which feather kernel the compiled step runs: "c" (workbench.feather_kernel) or "casadi"
        #: How the stepper's library was built (``flags``, ``extra_sources``): a compiled Function calling ``stepper.step`` (the
        #: candidate objective, workbench.optimize.shooting.CandidateModel) is built alike, so it runs the very same C.
        self.step_build = {"flags": DEFAULT_FLAGS, "extra_sources": (), "cache_dir": cache_dir}
        name = f"bird_{self.bird.name}_{integrator}_{'spd' if stable_pd else 'pd'}" + (f"_theta{self.pd_point:g}".replace(".", "p") if self.pd_point != 1.0 else "")
        if mode in ("auto", "compiled") and feather_kernel in ("auto", "c") and isinstance(feathers, FeatherModel):
            try:
                self.stepper = self._c_kernel_stepper(chunk, name, cache_dir)
                self.feather_kernel = "c"
            except CompilationError as e:
                if feather_kernel == "c":
                    raise
                log.info("%s: the feather kernel stays CasADi's: %s", name, e)
        if mode != "numpy" and self.stepper is None:
            self.stepper = compile_rollout(self.casadi_step(), chunk, name, cache_key=self.cache_key, mode=mode, dt=self.dt, cache_dir=cache_dir)
        if self.stepper is not None:
            self.mode = self.stepper.mode

    def _c_kernel_stepper(self, chunk, name, cache_dir):
        """The compiled step with the hand-written feather kernel linked in (:mod:`workbench.feather_kernel`)."""
        aero, sources = self.feathers.c_kernel_function(cache_dir)
        stepper = compile_rollout(
            self.casadi_step(feathers_function=aero), chunk, name + "_ck", cache_key=self.cache_key, mode="compiled", dt=self.dt,
            cache_dir=cache_dir, extra_sources=sources, flags=C_KERNEL_STEP_FLAGS,
        )  # fmt: skip
        self.step_build = {"flags": C_KERNEL_STEP_FLAGS, "extra_sources": sources, "cache_dir": cache_dir}
        return stepper

    def __repr__(self):
        theta = f", pd_point={self.pd_point:g}" if self.pd_point != 1.0 else ""
        return f"Simulator({self.bird.name!r}, {self.integrator}, stable_pd={self.stable_pd}{theta}, dt={self.dt:g}, mode={self.mode!r})"

    @property
    def cache_key(self) -> str:
        """Bird file content hash + integrator + dt + stable_pd + gravity + feather model."""
        try:
            content = Path(self.bird.path).read_bytes()
        except (OSError, TypeError):
            content = repr(self.bird).encode()
        return "|".join(
            [
                hashlib.sha256(content).hexdigest(),
                self.integrator,
                repr(self.dt),
                f"stable_pd={self.stable_pd}" + (f"|pd_point={self.pd_point!r}" if self.pd_point != 1.0 else ""),
                repr(self.gravity),
                type(self.feathers).__module__ + "." + type(self.feathers).__qualname__,
            ]
        )

    # -- the equations of one step, evaluator-agnostic ----------------------------------

    def _step_equations(self, x, p, t, wind, fn, dt=None):
        """One step ``x -> x⁺`` from evaluator functions ``fn`` (numpy callables or CasADi Functions).

        ``fn``: ``targets(p, t) -> (q*, q̇*)``, ``aero(q, v, s, f, wind) -> (f_ext, f_rate, f_stiffness, F_w, max b²)``,
        ``rhs(q, v, tau, f_ext) -> v̇``, ``config(q, v) -> q after dt``,
        ``qdot(q, v) -> dq/dt``. Returns ``(x⁺, y)``, ``y`` = (:data:`N_Y`,):
        the aerodynamic force (world, 3), the applied joint torques (14) and
        the feathers' largest squared backward speed (1), all at the step's start.
        ``dt``: the step length, default :attr:`dt` (a CasADi symbol for :meth:`casadi_step`'s variable step).
        """
        dt = self.dt if dt is None else dt
        sk = self.skeleton
        k1s, k2s = float(sk.k1[_TAIL_SPREAD]), float(sk.k2[_TAIL_SPREAD])
        a = k1s / k2s
        q, v, s, feat = self.layout.split(x)

        if self.integrator == "rk4":

            def deriv(tk, qk, vk, sk_, fk):
                qs, qds = fn["targets"](p, tk)
                tau = sk.pd_torques(qk, vk, qs, qds)
                fext, frate, _, force, back = fn["aero"](qk, vk, sk_, fk, wind)
                return fn["qdot"](qk, vk), fn["rhs"](qk, vk, tau, fext), qds[_TAIL_SPREAD] + a * (qs[_TAIL_SPREAD] - sk_), frate, _cat([force, tau[6:], back])

            k1 = deriv(t, q, v, s, feat)
            k2 = deriv(t + dt / 2, q + dt / 2 * k1[0], v + dt / 2 * k1[1], s + dt / 2 * k1[2], feat + dt / 2 * k1[3])
            k3 = deriv(t + dt / 2, q + dt / 2 * k2[0], v + dt / 2 * k2[1], s + dt / 2 * k2[2], feat + dt / 2 * k2[3])
            k4 = deriv(t + dt, q + dt * k3[0], v + dt * k3[1], s + dt * k3[2], feat + dt * k3[3])
            new = [y + dt / 6 * (d1 + 2 * d2 + 2 * d3 + d4) for y, d1, d2, d3, d4 in zip((q, v, s, feat), k1, k2, k3, k4)]
            q1, v1, s1, f1 = new
            quat = q1[3:7]
            quat = quat / np.sqrt(quat[0] ** 2 + quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
            return _cat([q1[0:3], quat, q1[7:], v1, s1, f1]), k1[4]

        fext, frate, fstiff, force, back = fn["aero"](q, v, s, feat, wind)
        if self.stable_pd:
            # Tan, Liu & Turk 2011: the PD law at t + θ dt (θ = 1: the step's end); its v̇ terms are the armature.
            theta = self.pd_point
            qs, qds = fn["targets"](p, t + theta * dt)
            q_pred = _cat([q[0:7], q[7:] + theta * dt * v[6:]])
            tau = sk.pd_torques(q_pred, v, qs, qds)
        else:
            qs, qds = fn["targets"](p, t)
            tau = sk.pd_torques(q, v, qs, qds)
        vdot = fn["rhs"](q, v, tau, fext)
        if self.stable_pd:  # the torque the implicit law applies: its armature term moved back out
            armature = self._armature(dt) if np.is_casadi(dt) else _ca.DM(self.armature) if np.is_casadi(vdot) else _numpy.asarray(self.armature)
            tau = tau[6:] - armature * vdot[6:]
        else:
            tau = tau[6:]
        v1 = v + dt * vdot
        q1 = fn["config"](q, v1)
        # Backward Euler of the tail spread's linear first-order law: stable for any dt.
        s1 = (s + dt * (qds[_TAIL_SPREAD] + a * qs[_TAIL_SPREAD])) / (1.0 + dt * a)
        # The feathers linearly implicitly in their springs (stable for any dt, FeatherModel.evaluate).
        f1 = feat + dt * frate / (1.0 + dt * fstiff)
        return _cat([q1, v1, s1, f1]), _cat([force, tau, back])

    def _aero_numpy(self, q, v, s, feat, wind):
        air, trunk = self._air_and_body(q, v, wind)
        fext, frate, fstiff = self.feathers.evaluate(q, v, s, feat, air)
        b = _numpy.asarray(self.feathers.backward_speeds(q, v, s, feat, air), dtype=float)
        back = float(_numpy.max(b**2)) if b.size else 0.0
        fext = _numpy.array(fext, dtype=float)
        fext[0, 0:3] += trunk
        force = _numpy.asarray(self._world_force(q, fext), dtype=float).reshape(3)
        return fext, _numpy.asarray(frate, dtype=float).reshape(-1), _numpy.asarray(fstiff, dtype=float).reshape(-1), force, _numpy.array([back])

    def _extra_drag(self, q, v, wind):
        """The air the feathers meet and the body's drag (:mod:`workbench.extra_drag`); numpy or CasADi.

        ``(wind + downwash (world, 3), body drag on the trunk (trunk frame, 3))``.
        """
        R = quat_to_rotation(q[3:7])
        airspeed = _flat3(mm(R, v[0:3]) - wind)  # the trunk origin's velocity through the air, world
        extra = self.bird.extra_drag
        downwash = extra.downwash(airspeed, _flat3(R[:, 2]), self.weight, vertical=self._vertical)
        body = extra.parasite(airspeed)
        return wind + _column(downwash), mm(R.T, _column(body))

    def _air_and_body(self, q, v, wind):
        """numpy: the air the feathers meet (3,) and the trunk's body drag (trunk frame, 3,), zero without extra drag."""
        wind = _numpy.asarray(wind, dtype=float).reshape(3)
        if self.bird.extra_drag is None:
            return wind, _numpy.zeros(3)
        air, trunk = self._extra_drag(q, v, wind)
        return _numpy.asarray(air, dtype=float).reshape(3), _numpy.asarray(trunk, dtype=float).reshape(3)

    def _world_force(self, q, fext):
        """Sum of the links' aerodynamic forces rotated to the world (3,)."""
        R, _ = forward_kinematics(self.tree, q)
        total = 0.0
        for i, Ri in enumerate(R):
            total = total + mm(Ri, _numpy.asarray(fext[i, 0:3]) if not np.is_casadi(fext) else fext[i, 0:3].T)
        return total

    def _numpy_functions(self):
        return {
            "targets": lambda p, t: pd_targets(p, t, self.bird.limits),
            "aero": self._aero_numpy,
            "rhs": lambda q, v, tau, fext: forward_dynamics(self.tree, q, v, tau, fext, self.gravity, self.armature),
            "config": lambda q, v: integrate_configuration(q, v, self.dt),
            "qdot": configuration_derivative,
        }

    def step(self, x, p, t, wind=(0.0, 0.0, 0.0), outputs=False):
        """One step on numpy (the reference path): ``(x⁺ (n_x,), aero force world (3,))``.

        With ``outputs``, the second item is the whole step output ``y``
        (:data:`N_Y`,): force, applied joint torques, largest squared feather backward speed.
        """
        x = _numpy.asarray(x, dtype=float)
        p = _numpy.asarray(p, dtype=float)
        x1, y = self._step_equations(x, p, float(t), _numpy.asarray(wind, dtype=float), self._numpy_functions())
        y = _numpy.asarray(y, dtype=float).reshape(-1)
        return (x1, y) if outputs else (x1, y[:3])

    # -- the traced step -----------------------------------------------------------------

    def _armature(self, dt):
        """Stable PD's armature ``θ (dt k2 + dt² k1)`` per joint (Tan, Liu & Turk 2011: θ = 1; module docstring)."""
        theta = self.pd_point
        if np.is_casadi(dt):
            return theta * (dt * _ca.DM(self._k2) + dt**2 * _ca.DM(self._k1))
        return theta * (dt * self._k2 + dt**2 * self._k1)

    def casadi_step(self, variable_dt: bool = False, feathers_function=None) -> _ca.Function:
        """``step(x, p, t, wind) -> (x⁺, outputs)`` as an MX Function calling SX sub-functions.

        The sub-functions (targets, aerodynamics, forward dynamics, configuration
        update) are SX: each becomes one straight-line C function, called by the
        MX step, which keeps gcc's compile time low (see :mod:`workbench.compiled`).
        With ``variable_dt`` the step length is a fifth input,
        ``step(x, p, t, wind, dt)`` (for optimizers that stretch a beat's
        steps with its duration); otherwise it is :attr:`dt`, built in.
        ``feathers_function``: the feathers' aerodynamics (default
        ``self.feathers.casadi_function()``; the compiled step passes the one
        with the C kernel, :meth:`FeatherModel.c_kernel_function`).
        """
        SX = _ca.SX
        nq, nv, nf, nb = self.tree.nq, self.tree.nv, self.n_f, self.tree.n_bodies
        p, t = SX.sym("p", N_P), SX.sym("t")
        qs, qds = pd_targets(p, t, self.bird.limits)
        targets_fn = _ca.Function("targets", [p, t], [qs, qds])

        q, v = SX.sym("q", nq), SX.sym("v", nv)
        fe = SX.sym("fext", nb, 6)
        world_fn = _ca.Function("world_force", [q, fe], [self._world_force(q, fe)])
        # The feather model's own function (FeatherModel: its kernel mapped over the feathers, a loop in C).
        MX = _ca.MX
        qm, vm, sm, fm, wm = MX.sym("q", nq), MX.sym("v", nv), MX.sym("s"), MX.sym("f", nf), MX.sym("wind", 3)
        feathers_function = self.feathers.casadi_function() if feathers_function is None else feathers_function
        if self.bird.extra_drag is None:
            fext, frate, fstiff, back = feathers_function(qm, vm, sm, fm, wm)
            force = world_fn(qm, fext)
        else:  # the downwash joins the wind; the body's drag acts on the trunk (body 0): one more SX function
            ws = SX.sym("wind", 3)
            extra_fn = _ca.Function("extra_drag", [q, v, ws], list(self._extra_drag(q, v, ws)))
            air, trunk = extra_fn(qm, vm, wm)
            fext, frate, fstiff, back = feathers_function(qm, vm, sm, fm, air)
            fext = fext + _ca.vertcat(_ca.horzcat(trunk.T, _ca.MX.zeros(1, 3)), _ca.MX.zeros(nb - 1, 6))
            force = world_fn(qm, fext)
        aero_fn = _ca.Function("aero", [qm, vm, sm, fm, wm], [fext, frate, fstiff, force, back])

        tau = SX.sym("tau", nv)
        qdot_fn = _ca.Function("qdot", [q, v], [configuration_derivative(q, v)])
        if variable_dt:
            h = SX.sym("dt")
            arm = self._armature(h) if self.stable_pd else None
            rhs_h = _ca.Function("rhs", [q, v, tau, fe, h], [forward_dynamics(self.tree, q, v, tau, fe, self.gravity, arm)])
            config_h = _ca.Function("config", [q, v, h], [integrate_configuration(q, v, h)])
            DT = _ca.MX.sym("dt")
            rhs_fn = lambda q_, v_, tau_, fe_: rhs_h(q_, v_, tau_, fe_, DT)  # noqa: E731
            config_fn = lambda q_, v_: config_h(q_, v_, DT)  # noqa: E731
        else:
            rhs_fn = _ca.Function("rhs", [q, v, tau, fe], [forward_dynamics(self.tree, q, v, tau, fe, self.gravity, self.armature)])
            config_fn = _ca.Function("config", [q, v], [integrate_configuration(q, v, self.dt)])

        def call(fun):
            def wrapped(*args):
                out = fun(*args)
                return out[0] if isinstance(out, (list, tuple)) and len(out) == 1 else out

            return wrapped

        fns = {"targets": call(targets_fn), "aero": call(aero_fn), "rhs": call(rhs_fn), "config": call(config_fn), "qdot": call(qdot_fn)}
        X, P, T, U = _ca.MX.sym("x", self.n_x), _ca.MX.sym("p", N_P), _ca.MX.sym("t"), _ca.MX.sym("u", 3)
        if variable_dt:
            x1, y = self._step_equations(X, P, T, U, fns, dt=DT)
            return _ca.Function("bird_step_dt", [X, P, T, U, DT], [x1, y], ["x", "p", "t", "u", "dt"], ["x_next", "outputs"])
        x1, y = self._step_equations(X, P, T, U, fns)
        return _ca.Function("bird_step", [X, P, T, U], [x1, y], ["x", "p", "t", "u"], ["x_next", "outputs"])

    # -- looking inside a rollout (numpy) ---------------------------------------------------

    def aero_breakdown(self, trajectory: Trajectory, every: int = 1) -> "AeroBreakdown":
        """Aerodynamic force per link and lift/drag per feather along a rollout (numpy post-processing).

        Re-evaluates the feather model (:meth:`FeatherModel.segment_loads`, the
        kernel the rollout ran) at every ``every``-th step's state and wind;
        all forces in the world frame. ``link_force`` summed over links is
        ``trajectory.aero_force`` at those steps.
        """
        if not isinstance(trajectory, Trajectory) or trajectory.states.shape[1] != self.n_x:
            raise ParameterError("trajectory", type(trajectory).__name__, f"a Trajectory of this simulator ({self.n_x} state entries)")
        if not (isinstance(every, (int, _numpy.integer)) and every >= 1):
            raise ParameterError("every", every, "an integer >= 1")
        if not isinstance(self.feathers, FeatherModel):
            raise ParameterError("feathers", type(self.feathers).__name__, "a workbench.feathers.FeatherModel (per-segment loads)")
        n = len(trajectory.times) - 1
        steps = _numpy.arange(0, n, int(every))
        winds = trajectory.wind if trajectory.wind is not None else _numpy.zeros((n, 3))
        groups = self.feathers.groups
        names = self.feathers.feather_names
        link_force = _numpy.zeros((len(steps), self.tree.n_bodies, 3))
        lift = _numpy.zeros((len(steps), len(names), 3))
        drag = _numpy.zeros_like(lift)
        for i, k in enumerate(steps):
            q, v, s, f = self.layout.split(trajectory.states[k])
            air, trunk = self._air_and_body(q, v, winds[k])  # with extra drag: the downwash, the trunk's body drag
            loads = self.feathers.segment_loads(q, v, s, f, air)
            link_force[i, 0] += _numpy.asarray(quat_to_rotation(q[3:7]), dtype=float) @ trunk
            start = 0
            for g in groups:
                load = loads[g.name]
                lift[i, start : start + g.count] = load.lift.sum(axis=1)
                drag[i, start : start + g.count] = load.drag.sum(axis=1)
                link_force[i, g.body] += load.force.sum(axis=(0, 1))
                start += g.count
        link_names = tuple(b.name for b in self.tree.bodies)
        return AeroBreakdown(trajectory.times[steps], link_names, link_force, names, lift, drag)

    def tethered_beat(self, beat: WingbeatParams, speed=None, samples: int = 64, pitch: float = 0.0) -> "TetheredBeat":
        """The aerodynamic force of a beat on a bird held in a steady stream ("tethered flight", §4.4).

        The trunk is fixed at ``pitch`` (rad, nose up positive) in a stream of
        ``speed`` (default the bird's cruise speed); the joints follow the
        beat's PD targets exactly (``q*``, ``q̇*``, :func:`workbench.wingbeat.targets`);
        the feathers are unloaded (massless and fast, they would add a small
        relief). Evaluated at ``samples`` phases of one beat. This measures
        what the wingbeat does to the air independently of how the free body
        responds: the free bird's attitude changes within the beat (the PD
        torques' reactions and the aerodynamic pitching moment) and changes
        the forces with it.
        """
        if not isinstance(beat, WingbeatParams):
            raise ParameterError("beat", beat, "a WingbeatParams")
        if not (isinstance(samples, (int, _numpy.integer)) and samples >= 2):
            raise ParameterError("samples", samples, "an integer >= 2")
        speed = self.bird.reference.cruise_speed if speed is None else float(speed)
        if not math.isfinite(speed):
            raise ParameterError("speed", speed, "a finite airspeed (m/s)")
        sk = self.skeleton
        half = -0.5 * float(pitch)  # a rotation about +y by -pitch raises the nose (x forward, z up)
        quat = (0.0, math.sin(half), 0.0, math.cos(half))
        joints = [i for i, j in enumerate(sk.tree_joint) if j >= 0]
        times = float(beat.duration) * _numpy.arange(samples) / samples
        force = _numpy.zeros((samples, 3))
        moment = _numpy.zeros((samples, 3))
        x_f = self.feathers.initial_state()
        for i, t in enumerate(times):
            tg = targets(beat, float(t), self.bird.limits)
            qa, qd = _numpy.asarray(tg.q, dtype=float).reshape(-1), _numpy.asarray(tg.qdot, dtype=float).reshape(-1)
            q = _numpy.asarray(sk.configuration(qa, quaternion=quat), dtype=float).reshape(-1)
            R, p = forward_kinematics(self.tree, q)
            v = _numpy.zeros(self.tree.nv)
            v[0:3] = _numpy.asarray(R[0]).T @ _numpy.array([speed, 0.0, 0.0])
            v[6:] = qd[joints]
            air, trunk = self._air_and_body(q, v, _numpy.zeros(3))  # with extra drag: the downwash at this speed, the body's drag
            fext = _numpy.array(self.feathers.evaluate(q, v, qa[_TAIL_SPREAD], x_f, air)[0], dtype=float)
            fext[0, :3] += trunk
            com = _numpy.asarray(sk.center_of_mass(q), dtype=float).reshape(3)
            for b, (Rb, pb) in enumerate(zip(R, p)):
                Rb, pb = _numpy.asarray(Rb), _numpy.asarray(pb).reshape(3)
                f = Rb @ fext[b, :3]
                force[i] += f
                moment[i] += Rb @ fext[b, 3:] + _numpy.cross(pb - com, f)
        return TetheredBeat(times, force, moment, self.weight, speed, float(pitch))

    # -- rollouts --------------------------------------------------------------------------

    def initial_state(self, speed=None, position=(0.0, 0.0, 0.0), angles=None):
        """See :func:`initial_state`."""
        return initial_state(self.skeleton, self.feathers, speed, position, angles)

    def simulate(self, beat_or_schedule, x0=None, t0=0.0, duration=None, wind=None) -> Trajectory:
        """Roll out a beat, or a schedule of consecutive beats blended at their transitions (§4.3).

        Parameters
        ----------
        beat_or_schedule : WingbeatParams, or sequence of WingbeatParams
            One beat (repeated periodically) or consecutive beats, the first
            starting at ``t0``, each blended into the next over the default
            half-width.
        x0 : (n_x,), optional
            Initial state; default :meth:`initial_state` at cruise speed.
        t0 : float
            Time of ``x0`` and of the first beat's start (s).
        duration : float, optional
            Seconds to simulate; default the schedule's total duration.
            Rounded to whole steps.
        wind : Wind or (3,), optional

        Raises
        ------
        SimulationDiverged
            At the first non-finite or exploded state, naming its time, DOF and the last good state.
        """
        beats = [beat_or_schedule] if isinstance(beat_or_schedule, WingbeatParams) else list(beat_or_schedule)
        if not beats or not all(isinstance(b, WingbeatParams) for b in beats):
            raise ParameterError("beat_or_schedule", beat_or_schedule, "a WingbeatParams or a non-empty sequence of them")
        wind = as_wind(wind)
        x0 = self.initial_state() if x0 is None else _numpy.asarray(x0, dtype=float).reshape(-1)
        if x0.size != self.n_x:
            raise ParameterError("x0.shape", x0.shape, f"({self.n_x},)")
        if not _numpy.all(_numpy.isfinite(x0)):
            raise ParameterError(f"x0[{int(_numpy.flatnonzero(~_numpy.isfinite(x0))[0])}]", "non-finite", "a finite initial state")
        t0 = float(t0)
        starts = t0 + _numpy.concatenate([[0.0], _numpy.cumsum([float(b.duration) for b in beats])])
        if duration is None:
            duration = starts[-1] - t0
        n_steps = int(round(float(duration) / self.dt))
        segments = self._segments(beats, starts, t0, n_steps)

        times = t0 + self.dt * _numpy.arange(n_steps + 1)
        winds = wind.at(times[:-1]).reshape(n_steps, 3)
        states = _numpy.empty((n_steps + 1, self.n_x))
        states[0] = x0
        outputs = _numpy.zeros((n_steps, N_Y))
        for k0, k1, p in segments:
            if k1 > k0:
                self._run(states, outputs, times, winds, k0, k1, p)
        return self._trajectory(times, states, outputs, winds)

    def rollout(self, p, x0, t0, duration, wind=None) -> Trajectory:
        """Roll out ``duration`` seconds from ``x0`` at absolute time ``t0`` under one packed ``p``.

        The building block of the synthesis loop (§6): ``p`` from
        :func:`beat_parameters` holds the previous beat, the beat being
        optimized, their transition and blend half-width, so a rollout may
        start inside the blend window (``t0 = tT - tb``, §4.3).
        """
        p = _numpy.asarray(p, dtype=float).reshape(-1)
        if p.size != N_P:
            raise ParameterError("p.shape", p.shape, f"({N_P},) from beat_parameters")
        wind = as_wind(wind)
        x0 = _numpy.asarray(x0, dtype=float).reshape(-1)
        if x0.size != self.n_x:
            raise ParameterError("x0.shape", x0.shape, f"({self.n_x},)")
        n_steps = int(round(float(duration) / self.dt))
        if n_steps < 1:
            raise ParameterError("duration", duration, f"at least one step ({self.dt} s)")
        times = float(t0) + self.dt * _numpy.arange(n_steps + 1)
        winds = wind.at(times[:-1]).reshape(n_steps, 3)
        states = _numpy.empty((n_steps + 1, self.n_x))
        states[0] = x0
        outputs = _numpy.zeros((n_steps, N_Y))
        self._run(states, outputs, times, winds, 0, n_steps, p)
        return self._trajectory(times, states, outputs, winds)

    def _trajectory(self, times, states, outputs, winds):
        return Trajectory(times, states, self.names, outputs[:, 0:3], winds, outputs[:, 3 : 3 + _N_TORQUES], outputs[:, 3 + _N_TORQUES])

    def _segments(self, beats, starts, t0, n_steps):
        """``(first step, end step, p)`` per beat pair; switches at mid-beat, outside every blend window."""
        out, k_begin = [], 0
        for i, beat in enumerate(beats):
            if i + 1 < len(beats):
                p = beat_parameters(beat, beats[i + 1], start=starts[i])
                switch = starts[i + 1] + 0.5 * float(beats[i + 1].duration)
                k_end = min(n_steps, max(k_begin, int(math.ceil((switch - t0) / self.dt - 1e-9))))
            else:
                p = beat_parameters(beat, start=starts[i])
                k_end = n_steps
            out.append((k_begin, k_end, p))
            k_begin = k_end
        return out

    def _run(self, states, outputs, times, winds, k0, k1, p):
        if self.stepper is not None:
            try:
                X, Y = rollout(
                    self.stepper, states[k0], p, times[k0], k1 - k0, winds[k0:k1], bound=self.bound, state_names=self.names, outputs=True
                )
            except SimulationDiverged as e:
                raise self._shifted(e, states, k0) from None
            states[k0 + 1 : k1 + 1] = X[1:]
            outputs[k0:k1] = Y
            return
        fns = self._numpy_functions()
        with _numpy.errstate(all="ignore"):
            for k in range(k0, k1):
                try:
                    x1, y = self._step_equations(states[k], p, float(times[k]), winds[k], fns)
                except ParameterError:  # a non-finite intermediate (e.g. f_ext) caught by a checked input
                    x1, y = _numpy.full(self.n_x, _numpy.nan), _numpy.full(N_Y, _numpy.nan)
                states[k + 1] = x1
                outputs[k] = _numpy.asarray(y, dtype=float).reshape(N_Y)
                bad = ~_numpy.isfinite(x1) | (_numpy.abs(x1) > self.bound)
                if bad.any():
                    self._diverged(states, k + 1, bad, times)

    def _diverged(self, states, step, bad, times):
        indices = _numpy.flatnonzero(bad).tolist()
        i = indices[0]
        raise SimulationDiverged(
            step=step,
            time=float(times[step]),
            index=i,
            name=self.names[i],
            value=float(states[step, i]),
            bound=float(self.bound[i]),
            indices=indices,
            last_time=float(times[step - 1]),
            last_state=states[step - 1].copy(),
            trajectory=states[:step].copy(),
        )

    def _shifted(self, e, states, k0):
        """A segment's SimulationDiverged re-based on the whole rollout's step numbers."""
        step = k0 + e.step
        states[k0 : k0 + e.step] = e.trajectory
        return SimulationDiverged(
            step=step,
            time=e.time,
            index=e.index,
            name=e.name,
            value=e.value,
            bound=e.bound,
            indices=e.indices,
            last_time=e.last_time,
            last_state=e.last_state,
            trajectory=states[:step].copy(),
        )


_BUILT: "weakref.WeakKeyDictionary[BirdModel, dict]" = weakref.WeakKeyDictionary()


def _column(x):
    """A :mod:`workbench.np` 3-vector (numpy ``(3,)``, CasADi row) as the step's vectors are: numpy ``(3,)``, CasADi column."""
    return x.T if np.is_casadi(x) else x


def _flat3(x):
    """A 3-vector as numpy ``(3,)`` or a CasADi row ``(1, 3)`` (what :mod:`workbench.np`'s vector functions take)."""
    if np.is_casadi(x):
        return x.T if x.shape == (3, 1) else x
    return _numpy.asarray(x, dtype=float).reshape(3)


def simulator(bird, mode: str = "auto", **options) -> Simulator:
    """The :class:`Simulator` of ``bird`` (name, file, Bird or BirdModel) with these options, built once and kept.

    ``build(bird, mode=mode, **options)``, remembered per model
    (:func:`workbench.model.bird_model`) and options: the apps and lessons ask
    for the same simulator many times. (The compiled library is cached on
    disk anyway, :mod:`workbench.compiled`; this keeps the built object.)
    """
    model = bird_model(bird)
    built = _BUILT.setdefault(model, {})
    key = (mode, tuple(sorted((k, repr(v)) for k, v in options.items())))
    if key not in built:
        built[key] = Simulator(model, mode=mode, **options)
    return built[key]


def build(bird, **options) -> Simulator:
    """A :class:`Simulator` for ``bird`` (name, path, Bird, BirdModel or Skeleton).

    Options: ``feathers`` (a FeatherModel; default ``workbench.feathers.build_feathers``),
    ``integrator`` (``"semi_implicit_euler"`` or ``"rk4"``), ``stable_pd``
    (default True with semi-implicit Euler, False, the paper's explicit PD, with RK4),
    ``dt`` (default the bird's Table 2 step), ``mode`` (``"auto"``,
    ``"compiled"``, ``"interpreted"``, ``"numpy"``), ``chunk``, ``gravity``,
    ``cache_dir``, ``bound``, ``pd_point`` (stable PD's θ in (0, 1], default 1: the
    law at the step's end; module docstring), ``feather_kernel`` (``"auto"``: the compiled
    step runs the hand-written, vectorized C feather kernel,
    :mod:`workbench.feather_kernel`, where it compiles, else CasADi's;
    ``"c"``: that kernel or :class:`CompilationError`; ``"casadi"``: the
    mapped SX kernel, the interpreter's).
    """
    return Simulator(bird, **options)
