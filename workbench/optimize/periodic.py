"""Each bird's trim wingbeat: a periodic cruise beat by multiple shooting of the discrete step, with IPOPT (issue 11, beyond the paper).

§5.2 anneals each beat against the path; here one symmetric beat is asked to
repeat forever in still air instead. Find the beat ``u`` (Table 1) and the
state ``x0`` at its start (mid-upstroke, §4.3) such that the state after one
beat is ``x0`` moved forward by the beat's travel, at a mean speed ``V``, while
the joint torques are as small as possible:

    minimise    J(u, x0)          mean over the beat's steps of Σ_j τ_j²        ("torque", N² m²)
                                  or of Σ_j |τ_j q̇_j| (smoothed)              ("work", W)
    subject to  x_{n+1} = step(x_n, u, t_n, dt)      n = 0 .. N-1, dt = u_T / N  (the simulator's step)
                x_N = x0 + (V u_T, 0, 0) in position, equal in everything else   (periodic, level)
                u within Table 1's bounds (u_T included)

The discrete step is the simulator's own (:meth:`Simulator.casadi_step` with
``variable_dt=True``): the beat's ``N`` steps stretch with ``u_T``, so the
beat is simulated exactly as :meth:`Simulator.simulate` would simulate it
with ``dt = u_T / N`` (tested). ``dt`` is kept at most ``max_step`` (1.5)
times the bird's Table 2 step: given long steps, IPOPT finds "trim beats"
that fly on integration error, and :attr:`TrimBeat.bird_step_lift_to_weight`
checks every result at the bird's own step.

Transcription: multiple shooting
--------------------------------
The ``N`` steps are cut into ``knots`` intervals of ``N / knots`` steps. The
state at the start of each interval is a decision variable; each interval is
rolled out from its knot by the compiled step, and its end must equal the
next knot (the last one's end: the first knot, shifted). ``knots=1`` is
single shooting of the whole beat, ``knots=N`` direct transcription (every
step a defect constraint). A few knots (the default 4) keep the rollouts
short enough that an unstable trunk mode cannot blow a guess up (on a
coarse eagle test problem, 24 steps in two knots converged in 41 iterations;
12 steps in one knot, from the same start, had not in 300), and the
problem small: the cost of the constraint
Jacobian does not depend on the number of knots (every step's sensitivity
to its interval's start is needed either way), while IPOPT's linear algebra
grows with it.

Derivatives: each interval's Jacobian (with respect to its knot, the beat and
its timing) comes from CasADi's forward mode, :data:`DIRECTIONS` directions
per sweep and the sweeps a loop in C, compiled with gcc and cached
(:func:`workbench.compiled.compile_function`). It is the interval's
``custom_jacobian``, memoized, so at each iterate IPOPT's constraint
Jacobian and objective gradient share one evaluation per interval. The
Hessian is IPOPT's limited-memory (L-BFGS) approximation: second derivatives
of a whole beat of the feathered bird would cost far more than they save.
A Gauss-Newton Hessian of the torque objective (which leaves out the
dynamics' curvature) was tried and needed more iterations than L-BFGS.

The state: the symmetric half
-----------------------------
A symmetric beat from a symmetric state stays symmetric: the right wing's
joints and feathers mirror the left's, and the trunk neither rolls, yaws nor
slides sideways (measured to 1e-14 over two beats). The knots therefore hold
only the symmetric half ``z`` (:class:`MirrorCoordinates`): trunk pitch,
forward and vertical velocity (trunk frame), pitch rate, the left wing's six
joints and the tail bend (angles and rates), the tail spread, and the left
half's feather states. The tail twist u7 is held at zero twist (any other
value rolls the bird). The trunk's position does not enter the dynamics
(uniform gravity, still air): each interval starts at the origin and returns
its displacement, and the periodicity asks the displacements to add up to
``(V u_T, 0, 0)``: level flight at the mean speed ``V``.

The feathers
------------
The feather states (bend and twist of every vane segment, massless and fully
damped, ``τ_b = c / k = 10 dt`` for the bundled birds) are states like the
others: they are in every knot and in the periodicity constraint, so the
trim beat is exactly periodic in them too. That is most of the state (109 of
128 entries for the eagle) and so most of the Jacobian's cost; the
alternatives were worse. Leaving them out of the periodicity (they forget
their start within a beat, by ``(1 + dt/τ_b)^-N ≈ 1e-14``) is exact for the
feathers' own memory but not for the trunk, which keeps the impulse a
different start bend gave it; fixing them from a previous solve and iterating
makes the result feasible but optimal only for frozen start bends.

Objectives
----------
``"torque"``: the mean over the beat's steps of ``Σ_j τ_j²`` over the 14 tree
joints' applied torques (the PD law's, stable PD's implicit torque included,
as :attr:`Trajectory.joint_torques`), N² m². ``"work"``: the mean of
``Σ_j (sqrt((τ_j q̇_j)² + ε²) - ε)``, the joints' mechanical power counted
positive whether the muscle does work or absorbs it, smoothed at ``|P| ≈ ε``
with ``ε = 10⁻³ m g V`` (W); ``q̇_j`` is the rate at the step's end, so
``τ_j q̇_j dt`` is the discrete step's work exactly.

What a :class:`TrimBeat` reports: the beat and its frequency, the start
state and the states over the beat, the mean mechanical power (positive,
absolute and net; W and W/kg), lift/weight over the periodic beat (≈ 1 by
construction: a periodic free flight carries its weight) and on the bird
held level in the stream (:meth:`Simulator.tethered_beat`), how IPOPT ended,
and the six exact terms of §5.1 when the beat is flown as the first beat of
``<bird>-cruise`` (:func:`workbench.synthesis.first_beat_problem`), the
annealed beats' measure. :func:`compare_with_annealed` sets it beside an
annealed cruise beat of a shipped flight.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as _ca
import numpy as _numpy

from workbench.compiled import compile_function
from workbench.errors import ParameterError, SimulationDiverged
from workbench.optimize.base import HistoryRecorder, IterationCallback, OptimizerHistory
from workbench.simulate import N_BEAT, Simulator, Trajectory, beat_parameters, build
from workbench.skeleton import TREE_DOFS
from workbench.symmetry import MirrorCoordinates  # defined there, for the synthesis too; public here as before
from workbench.wingbeat import CONTROLLED_DOFS, WingbeatParams, targets

__all__ = ["OBJECTIVES", "MirrorCoordinates", "TrimBeat", "annealed_cruise_beat", "compare_with_annealed", "trim_beat"]

#: What a trim beat may minimise (module docstring).
OBJECTIVES = ("torque", "work")

#: The step's outputs ``y`` (:data:`workbench.simulate.N_Y`): aerodynamic force (world), then the tree joints' torques.
_FORCE = slice(0, 3)
_TORQUES = slice(3, 3 + len(TREE_DOFS))

_SYMMETRIC_NAMES = WingbeatParams.names(symmetric=True)
_N_W = len(_SYMMETRIC_NAMES)
_UT = _SYMMETRIC_NAMES.index("uT")
_U7 = _SYMMETRIC_NAMES.index("u7")

#: Bounds on the trunk at every knot ("free within reason"): pitch (rad) and forward speed (times V).
PITCH_BOUND = math.radians(60.0)
FORWARD_SPEED_RANGE = (0.2, 3.0)

#: The smoothing of |τ q̇| in the "work" objective, times m g V (W).
WORK_SMOOTHING = 1e-3

#: Forward-mode directions per sweep of an interval's Jacobian. Each sweep re-evaluates the nominal
#: steps, so more directions per sweep cost less per direction (8 ran the eagle's 148 directions 2-3x
#: faster than 1), but the C to compile (once, cached) grows with them (8: about 6 MB, a minute of gcc).
DIRECTIONS = 8


# --- the compiled interval ------------------------------------------------------------------


def _work_smoothing(sim: Simulator, speed: float) -> float:
    """ε of the work objective's ``sqrt(P² + ε²) - ε``: :data:`WORK_SMOOTHING` m g V, W."""
    return WORK_SMOOTHING * float(sim.skeleton.total_mass) * float(_numpy.linalg.norm(sim.gravity)) * speed


class _Interval:
    """``steps`` steps of the simulator from a symmetric half ``z``, compiled: values and sensitivities (module docstring).

    ``f(z, w, timing) -> (z_next, disp, cost)``: ``w`` the symmetric beat
    (17), ``timing = (first step, steps per beat)`` so that ``dt = u_T /
    timing[1]`` and step ``j`` starts at ``(timing[0] + j) dt``; ``disp`` the
    trunk's displacement (world, m); ``cost = (Σ τ², Σ smooth |τ q̇|)`` summed
    over the interval's steps. ``f`` is a CasADi Function whose Jacobian is
    :meth:`sensitivities` (memoized: IPOPT's constraint Jacobian and objective
    gradient at one iterate share one evaluation).
    ``rollout(z, w, timing) -> (z_next, disp, cost, states (n_x, steps + 1),
    outputs (N_Y, steps))``.
    """

    NAMES_IN = ("z", "w", "timing")
    NAMES_OUT = ("z_next", "disp", "cost")

    def __init__(self, simulator: Simulator, mirror: MirrorCoordinates, steps: int, eps: float, mode: str):
        MX = _ca.MX
        self.steps = steps
        self.n = mirror.n
        tag = f"{_c_name(simulator.bird.name)}_{steps}"
        z, w, timing = MX.sym("z", mirror.n), MX.sym("w", _N_W), MX.sym("timing", 2)
        beat = WingbeatParams.from_vector(w, symmetric=True).to_vector()
        # A single beat repeated (beat_parameters' packing: the start, a transition far away, its half-width).
        tail = _ca.DM(beat_parameters(WingbeatParams())[2 * N_BEAT :])
        p = _ca.vertcat(beat, beat, tail)
        dt = w[_UT] / timing[1]

        step = simulator.casadi_step(variable_dt=True)
        X, P, T, DT = MX.sym("x", mirror.n_x), MX.sym("p", p.shape[0]), MX.sym("t"), MX.sym("dt")
        x1, y = step(X, P, T, _ca.DM.zeros(3), DT)
        tau = y[_TORQUES]
        power = tau * x1[simulator.layout.JOINT_RATES]
        cost = _ca.vertcat(_ca.sumsqr(tau), _ca.sum1(_ca.sqrt(power**2 + eps**2) - eps))
        run = _ca.Function("trim_step", [X, P, T, DT], [x1, y, cost]).mapaccum("trim_steps", steps)
        x0 = mirror.expand(z)
        times = (timing[0] + _ca.DM(_numpy.arange(steps)).T) * dt
        Xs, Ys, C = run(x0, _ca.repmat(p, 1, steps), times, _ca.repmat(dt, 1, steps))
        end = Xs[:, -1]
        outs = [mirror.reduce(end), end[mirror.position], _ca.sum2(C)]
        names_in, names_out = list(self.NAMES_IN), list(self.NAMES_OUT)
        rollout = _ca.Function(f"trim_rollout_{tag}", [z, w, timing], outs + [_ca.horzcat(x0, Xs), Ys], names_in, names_out + ["states", "outputs"])

        # Sensitivities by forward mode, DIRECTIONS seeds per sweep, the sweeps a loop in C over every input direction.
        value = _ca.Function("trim_value", [z, w, timing], outs)
        n_in = mirror.n + _N_W + 2
        sweeps = -(-n_in // DIRECTIONS)
        seeds = _ca.DM.eye(sweeps * DIRECTIONS)[:n_in, :]
        cuts = [(0, mirror.n), (mirror.n, mirror.n + _N_W), (mirror.n + _N_W, n_in)]
        nominal = [_ca.MX(value.sparsity_out(i)) for i in range(value.n_out())]
        res = value.forward(DIRECTIONS).map(sweeps, "serial")(
            *[_ca.repmat(a, 1, sweeps) for a in (z, w, timing)], *[_ca.repmat(o, 1, sweeps) for o in nominal], *[seeds[a:b, :] for a, b in cuts]
        )
        sens = _ca.Function(f"trim_sensitivity_{tag}", [z, w, timing], [res[i][:, a:b] for i in range(3) for a, b in cuts])

        # The label of the cached libraries; the cache key hashes their C source, which holds the whole
        # step (bird, integrator, feathers) but not the simulator's own dt: the step length is an input here.
        key = f"trim interval|{simulator.bird.name}|steps={steps}"
        built = compile_function(rollout, rollout.name(), key, mode)
        self.rollout, self.mode = built.function, built.mode
        self._sens = compile_function(sens, sens.name(), key, mode).function
        self._cache: dict = {}
        self._jacobian = _IntervalJacobian(self)  # kept alive: CasADi holds Callbacks by reference
        zs, ws, ts = MX.sym("z", mirror.n), MX.sym("w", _N_W), MX.sym("timing", 2)
        options = {"custom_jacobian": self._jacobian, "jac_penalty": 0, "enable_forward": False, "enable_reverse": False, "enable_fd": False, "never_inline": True}
        self.f = _ca.Function("trim_interval", [zs, ws, ts], self.rollout(zs, ws, ts)[:3], names_in, names_out, options)

    def sensitivities(self, z, w, timing) -> list:
        """The nine Jacobian blocks (outputs by inputs, row-major) at one point."""
        args = [_numpy.asarray(a, dtype=float).reshape(-1) for a in (z, w, timing)]
        key = b"".join(a.tobytes() for a in args)
        if key not in self._cache:
            if len(self._cache) > 64:  # an iterate's intervals, a few times over
                self._cache.clear()
            self._cache[key] = [_numpy.asarray(r, dtype=float) for r in self._sens(*args)]
        return self._cache[key]


class _IntervalJacobian(_ca.Callback):
    """The interval's custom Jacobian for CasADi: :meth:`_Interval.sensitivities`' nine blocks."""

    def __init__(self, interval: _Interval):
        _ca.Callback.__init__(self)
        self.interval = interval
        n = interval.n
        self._in = [(n, 1), (_N_W, 1), (2, 1), (n, 1), (3, 1), (2, 1)]
        self._out = [(r, c) for r in (n, 3, 2) for c in (n, _N_W, 2)]
        self.construct("jac_trim_interval", {})

    def get_n_in(self):
        return len(self._in)

    def get_n_out(self):
        return len(self._out)

    def get_name_in(self, i):
        names = list(_Interval.NAMES_IN) + [f"out_{o}" for o in _Interval.NAMES_OUT]
        return names[i]

    def get_name_out(self, i):
        return [f"jac_{o}_{n}" for o in _Interval.NAMES_OUT for n in _Interval.NAMES_IN][i]

    def get_sparsity_in(self, i):
        return _ca.Sparsity.dense(*self._in[i])

    def get_sparsity_out(self, i):
        return _ca.Sparsity.dense(*self._out[i])

    def eval(self, arg):
        return [_ca.DM(b) for b in self.interval.sensitivities(arg[0], arg[1], arg[2])]


def _c_name(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in str(text))


# --- the result -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class TrimBeat:
    """A periodic cruise beat (:func:`trim_beat`) and what it costs.

    Attributes
    ----------
    bird : str
    beat : WingbeatParams
        The trim beat (symmetric; u7 = straight tail).
    speed : float
        Its mean horizontal speed, m/s (the target, or what a free-speed trim found).
    objective : str
        ``"torque"`` or ``"work"`` (module docstring).
    objective_value : float
        Its value over :attr:`trajectory`: N² m² or W.
    steps, knots : int
        Steps per beat (``dt = u_T / steps``) and shooting intervals.
    start_state : ndarray (n_x,)
        The state at the beat's start (mid-upstroke), trunk at the origin.
    end_state : ndarray (n_x,)
        The NLP's state after one beat: the last interval rolled out from its knot.
    knot_states : ndarray (knots, n)
        The symmetric halves at the knots (:class:`MirrorCoordinates`), for a warm start.
    trajectory : Trajectory
        The beat flown from ``start_state`` by the same compiled step, interval
        after interval (each from the previous one's end): states, torques and
        aerodynamic force at every step.
    periodicity_defect : float
        Largest ``|end_state - start_state moved by (speed u_T, 0, 0)|`` over the
        state's entries (m, m/s, rad, rad/s).
    continuity_defect : float
        Largest mismatch between a knot and the end of the interval before it.
    status : str
        IPOPT's return status (``"Solve_Succeeded"``, ``"Maximum_Iterations_Exceeded"``, ...).
    success : bool
    iterations : int
    wall_time, compile_time : float
        Seconds in all (building, compiling, solving, evaluating) and of those
        building and compiling (small when the libraries are cached).
    history : OptimizerHistory
        The objective (SI units) at every IPOPT iteration (kind ``"gradient"``).
    power, power_absolute, power_net : float
        Mean mechanical power of the joints over the beat, W: positive work
        only (what the muscles deliver), positive and negative, and the net
        ``Σ τ q̇`` (what the air takes).
    lift_to_weight : float
        Mean vertical aerodynamic force over the periodic beat / weight (≈ 1: it flies level).
    tethered_lift_to_weight : float
        The beat on the bird held level at ``speed`` (:meth:`Simulator.tethered_beat`).
    bird_step_lift_to_weight, bird_step_drift : float
        The beat flown from ``start_state`` at the bird's own step (Table 2)
        instead of ``u_T / steps``: its lift/weight, and how far (m) its end
        lies from where the periodic beat ends. Small when the trim does not
        lean on integration error.
    E, terms : float, ndarray (6,)
        The exact E of §5.1 and its terms when the beat is flown as the first
        beat of ``scenario`` (NaN when not evaluated).
    scenario : str
    mass, pennycuick_frequency : float
        The bird's mass (kg) and Pennycuick 1996's wingbeat frequency (Hz).
    """

    bird: str
    beat: WingbeatParams
    speed: float
    objective: str
    objective_value: float
    steps: int
    knots: int
    start_state: _numpy.ndarray
    end_state: _numpy.ndarray
    knot_states: _numpy.ndarray
    trajectory: Trajectory
    periodicity_defect: float
    continuity_defect: float
    status: str
    success: bool
    iterations: int
    wall_time: float
    compile_time: float
    history: OptimizerHistory
    power: float
    power_absolute: float
    power_net: float
    lift_to_weight: float
    tethered_lift_to_weight: float
    bird_step_lift_to_weight: float
    bird_step_drift: float
    E: float
    terms: _numpy.ndarray
    scenario: str
    mass: float
    pennycuick_frequency: float

    @property
    def duration(self) -> float:
        return float(self.beat.duration)

    @property
    def frequency(self) -> float:
        """Wingbeat frequency, Hz."""
        return 1.0 / self.duration

    @property
    def dt(self) -> float:
        """The step length, s: ``u_T / steps``."""
        return self.duration / self.steps

    @property
    def power_per_kg(self) -> float:
        return self.power / self.mass

    def summary(self) -> dict:
        """The numbers as a JSON-ready dict."""
        from workbench.objective import TERMS

        return {
            "bird": self.bird,
            "objective": self.objective,
            "objective_value": self.objective_value,
            "speed_m_per_s": self.speed,
            "frequency_hz": self.frequency,
            "pennycuick_1996_hz": self.pennycuick_frequency,
            "duration_s": self.duration,
            "beat": dict(zip(_SYMMETRIC_NAMES, self.beat.to_vector(symmetric=True).tolist())),
            "steps": self.steps,
            "knots": self.knots,
            "dt_s": self.dt,
            "power_w": self.power,
            "power_w_per_kg": self.power_per_kg,
            "power_absolute_w": self.power_absolute,
            "power_net_w": self.power_net,
            "lift_to_weight": self.lift_to_weight,
            "tethered_lift_to_weight": self.tethered_lift_to_weight,
            "bird_step_lift_to_weight": self.bird_step_lift_to_weight,
            "bird_step_drift_m": self.bird_step_drift,
            "E": self.E,
            **{k: float(v) for k, v in zip(TERMS, self.terms)},
            "scenario": self.scenario,
            "periodicity_defect": self.periodicity_defect,
            "continuity_defect": self.continuity_defect,
            "ipopt_status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "wall_time_s": self.wall_time,
            "compile_time_s": self.compile_time,
        }


# --- the problem ----------------------------------------------------------------------------


def _simulator(bird) -> Simulator:
    return bird if isinstance(bird, Simulator) else build(bird)


def _on_pattern(sim: Simulator, beat: WingbeatParams, speed: float) -> _numpy.ndarray:
    """A level trunk at ``speed`` with the joints on ``beat``'s PD targets at its start (angles and rates)."""
    tg = targets(beat, 0.0, sim.bird.limits)
    q, qd = _numpy.asarray(tg.q, dtype=float).reshape(-1), _numpy.asarray(tg.qdot, dtype=float).reshape(-1)
    x = _numpy.array(sim.initial_state(speed, angles=q), dtype=float)
    for dof in TREE_DOFS:
        x[sim.layout.joint_rate(dof)] = qd[CONTROLLED_DOFS.index(dof)]
    return x


def _start_beat(start, lower, upper) -> _numpy.ndarray:
    """The symmetric start vector (17,) of ``start`` (a beat, a vector or a TrimBeat), clipped to the bounds."""
    if isinstance(start, TrimBeat):
        start = start.beat
    if isinstance(start, WingbeatParams):
        w = start.replace(right=start.left).to_vector(symmetric=True)
    else:
        try:
            w = _numpy.asarray(start, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            w = _numpy.zeros(0)
        if w.size == len(WingbeatParams.names()) and _numpy.all(_numpy.isfinite(w)):  # an asymmetric vector: its left wing on both sides
            beat = WingbeatParams.from_vector(w)
            w = beat.replace(right=beat.left).to_vector(symmetric=True)
    if w.size != _N_W or not _numpy.all(_numpy.isfinite(w)):
        raise ParameterError("start", start, f"a WingbeatParams, a TrimBeat or {_N_W} (or 27) finite values ordered as WingbeatParams.names")
    return _numpy.clip(w, lower, upper)


def _bounds(sim: Simulator, fixed, duration_range):
    """Table 1's bounds of the symmetric vector with u7 at a straight tail, and the entries ``fixed`` pins ({index: value or None})."""
    lower, upper = WingbeatParams.bounds(symmetric=True)
    if duration_range is not None:
        try:
            lo, hi = (float(v) for v in duration_range)
        except (TypeError, ValueError):
            raise ParameterError("duration_range", duration_range, "a (lo, hi) pair of seconds") from None
        if not (lower[_UT] <= lo < hi <= upper[_UT]):
            raise ParameterError("duration_range", duration_range, f"lo < hi within Table 1's [{lower[_UT]}, {upper[_UT]}] s")
        lower[_UT], upper[_UT] = lo, hi
    lower[_U7] = upper[_U7] = sim.bird.limits.straight_tail()
    if isinstance(fixed, str):
        fixed = (fixed,)
    items = fixed.items() if isinstance(fixed, dict) else ((name, None) for name in (fixed or ()))
    pinned = {}
    for name, value in items:
        if name not in _SYMMETRIC_NAMES:
            raise ParameterError("fixed", name, f"names from WingbeatParams.names(True): {', '.join(_SYMMETRIC_NAMES)}")
        if name == "u7":
            raise ParameterError("fixed", name, "another parameter: u7 is always a straight tail (symmetric flight)")
        i = _SYMMETRIC_NAMES.index(name)
        if value is not None:
            try:
                value = float(value)
            except (TypeError, ValueError):
                value = math.nan
            if not (lower[i] <= value <= upper[i]):
                raise ParameterError(f"fixed[{name!r}]", fixed[name], f"a value in [{lower[i]}, {upper[i]}]")
        pinned[i] = value
    return lower, upper, pinned


def _positive(name, value, integer=False):
    kinds = (int, _numpy.integer) if integer else (int, float, _numpy.integer, _numpy.floating)
    if isinstance(value, bool) or not isinstance(value, kinds) or not (math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "a positive whole number" if integer else "a finite number > 0")
    return int(value) if integer else float(value)


class _Progress(IterationCallback):
    """IPOPT's iteration callback: the objective (SI units) and wall time of every iteration."""

    def __init__(self, n_x, n_g, scale, recorder: HistoryRecorder):
        self.scale, self.recorder = scale, recorder
        super().__init__("trim_progress", n_x, n_g)

    def on_iteration(self, x, f, g):
        self.recorder.record(f * self.scale, "gradient")


def trim_beat(
    bird,
    speed=None,
    objective: str = "torque",
    *,
    steps: int | None = None,
    knots: int = 4,
    start=None,
    fixed=None,
    duration_range=None,
    max_step: float = 1.5,
    max_iter: int = 300,
    tol: float = 1e-6,
    max_wall_time: float = 3600.0,
    ipopt_options: dict | None = None,
    scenario: str | None = None,
    evaluate: bool = True,
    mode: str = "auto",
    verbose: bool = False,
) -> TrimBeat:
    """The periodic cruise beat of ``bird`` minimising ``objective`` (module docstring): its trim wingbeat.

    Parameters
    ----------
    bird : str, path, Bird or Simulator
        A Simulator fixes the integrator and feather model; otherwise :func:`workbench.simulate.build`'s defaults.
    speed : float, "free" or None
        Mean horizontal speed, m/s; default the bird's cruise speed
        (``reference.cruise_speed``); ``"free"`` leaves it to the optimizer.
    objective : {"torque", "work"}
    steps : int, optional
        Steps per beat, a multiple of ``knots``; default the start beat's
        duration over the bird's Table 2 step, rounded to a multiple.
    knots : int
        Shooting intervals (1: single shooting; ``steps``: direct transcription).
    start : WingbeatParams, (17,) or (27,) values, or TrimBeat, optional
        Where IPOPT starts (made symmetric); default the bird's default beat.
        A TrimBeat also gives its states at the knots (a warm start).
    fixed : sequence of names or {name: value}, optional
        Table 1 entries (``WingbeatParams.names(True)``) held at the start
        beat's value or the given one, e.g. ``{"uT": 0.35}``.
    duration_range : (lo, hi), optional
        Bounds on u_T, s; default Table 1's.
    max_step : float
        The longest step ``u_T / steps`` allowed, times the bird's Table 2
        step (an upper bound on u_T). Given long steps, IPOPT finds "trim
        beats" that fly on integration error (measured: eagle, 40 steps,
        14 ms: level flight with 2° of flapping, which at the bird's 1 ms
        step carries 14% of its weight).
    max_iter, tol, max_wall_time :
        IPOPT's ``max_iter``, ``tol`` and ``max_wall_time`` (s).
    ipopt_options : dict, optional
        More IPOPT options by name (``{"mu_strategy": "adaptive"}``); they override the defaults.
    scenario : str, optional
        Where the exact E is measured (its first beat); default ``<bird>-cruise``.
    evaluate : bool
        Measure E, the tethered lift and the beat at the bird's step (False: the solve and the power only).
    mode : {"auto", "compiled", "interpreted"}
        How the intervals and their sensitivities run (:func:`workbench.compiled.compile_function`).
    verbose : bool
        IPOPT's iteration log on stdout.
    """
    started = time.perf_counter()
    if objective not in OBJECTIVES:
        raise ParameterError("objective", objective, f"one of {OBJECTIVES}")
    knots = _positive("knots", knots, integer=True)
    max_iter = _positive("max_iter", max_iter, integer=True)
    tol, max_wall_time, max_step = _positive("tol", tol), _positive("max_wall_time", max_wall_time), _positive("max_step", max_step)
    if mode not in ("auto", "compiled", "interpreted"):
        raise ParameterError("mode", mode, '"auto", "compiled" or "interpreted"')
    sim = _simulator(bird)
    ref = sim.bird.reference
    free_speed = isinstance(speed, str) and speed == "free"
    if not free_speed:
        if isinstance(speed, str):
            raise ParameterError("speed", speed, 'a positive speed (m/s), None (the cruise speed) or "free"')
        speed = _positive("speed", float(ref.cruise_speed) if speed is None else speed)
    v_ref = float(ref.cruise_speed) if free_speed else speed
    lower, upper, pinned = _bounds(sim, fixed, duration_range)
    w0 = _start_beat(sim.bird.default_wingbeat() if start is None else start, lower, upper)
    if steps is None:
        steps = knots * max(1, round(float(w0[_UT]) / sim.dt / knots))
    if isinstance(steps, bool) or not isinstance(steps, (int, _numpy.integer)) or steps < 1 or steps % knots:
        raise ParameterError("steps", steps, f"a positive multiple of knots = {knots}")
    steps = int(steps)
    upper[_UT] = min(upper[_UT], max_step * steps * sim.dt)
    if upper[_UT] < lower[_UT]:
        raise ParameterError("steps", steps, f"enough steps for u_T >= {lower[_UT]:g} s at most {max_step:g} x the bird's {sim.dt:g} s step")
    for i, value in pinned.items():
        value = w0[i] if value is None else value
        if not lower[i] <= value <= upper[i]:
            raise ParameterError(f"fixed[{_SYMMETRIC_NAMES[i]!r}]", value, f"a value in [{lower[i]:g}, {upper[i]:g}]")
        lower[i] = upper[i] = w0[i] = value
    w0 = _numpy.clip(w0, lower, upper)
    per = steps // knots

    mirror = MirrorCoordinates(sim)
    interval = _Interval(sim, mirror, per, _work_smoothing(sim, v_ref), mode)
    compile_time = time.perf_counter() - started

    # The initial guess: a TrimBeat's knots, or the start beat flown for one beat from a level trunk on its pattern.
    if isinstance(start, TrimBeat):
        z_guess = _knots_of(start, mirror, knots)
        reduced = _numpy.array([mirror.reduce(x) for x in start.trajectory.states])
    else:
        beat0 = WingbeatParams.from_vector(w0, symmetric=True)
        states, _, _ = _rollout(interval, mirror, mirror.reduce(_on_pattern(sim, beat0, v_ref)), w0, steps, knots)
        reduced = _numpy.array([mirror.reduce(x) for x in states])
        z_guess = reduced[:: per][:knots]
    scale = _numpy.maximum(_numpy.abs(reduced).max(axis=0), 1e-2)

    # The decision vector: [w (17), the knots' scaled halves (knots x n)]; constraints: continuity and periodicity, level, speed.
    n, MX = mirror.n, _ca.MX
    W = MX.sym("w", _N_W)
    Zhat = [MX.sym(f"z{k}", n) for k in range(knots)]
    S = _ca.DM(scale)
    Z = [S * zk for zk in Zhat]
    ends, disp, cost = [], 0, 0
    for k in range(knots):
        zk, dk, ck = interval.f(Z[k], W, _ca.vertcat(k * per, steps))
        ends.append(zk)
        disp, cost = disp + dk, cost + ck
    which = OBJECTIVES.index(objective)
    travel = v_ref / float(ref.wingbeat_frequency)  # m, a beat's travel at the reference frequency: the displacements' scale
    g = [(Z[(k + 1) % knots] - ends[k]) / S for k in range(knots)]
    g.append(disp[2] / travel)
    if not free_speed:
        g.append((disp[0] - speed * W[_UT]) / travel)
    G, X = _ca.vertcat(*g), _ca.vertcat(W, *Zhat)
    c_scale = max(abs(_objective_value(interval, z_guess, w0, steps, knots, which)), 1e-12)
    F = cost[which] / (steps * c_scale)

    z_lo, z_hi = _numpy.full(n, -_numpy.inf), _numpy.full(n, _numpy.inf)
    z_lo[0], z_hi[0] = -PITCH_BOUND, PITCH_BOUND
    vx = mirror.names.index("trunk_vx")
    z_lo[vx], z_hi[vx] = FORWARD_SPEED_RANGE[0] * v_ref, FORWARD_SPEED_RANGE[1] * v_ref
    lbx = _numpy.concatenate([lower, _numpy.tile(z_lo / scale, knots)])
    ubx = _numpy.concatenate([upper, _numpy.tile(z_hi / scale, knots)])
    x_init = _numpy.concatenate([w0, (_numpy.clip(z_guess, z_lo, z_hi) / scale).ravel()])

    recorder = HistoryRecorder()
    progress = _Progress(X.shape[0], G.shape[0], c_scale, recorder)  # a Callback: kept alive until the solve returns
    options = {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": tol,
        "ipopt.constr_viol_tol": 1e-9,
        "ipopt.max_wall_time": max_wall_time,
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": bool(verbose),
        "ipopt.sb": "yes",
        "iteration_callback": progress,
        # One forward sweep for the constraint Jacobian: each interval's sensitivities are then asked for once.
        "specific_options": {"nlp_jac_g": {"helper_options": {"max_num_dir": 1 << 20}}, "nlp_grad_f": {"helper_options": {"max_num_dir": 1 << 20}}},
    }
    options.update({f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()})
    solver = _ca.nlpsol("trim", "ipopt", {"x": X, "f": F, "g": G}, options)
    sol = solver(x0=x_init, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    x_opt = _numpy.asarray(sol["x"], dtype=float).reshape(-1)
    w_opt = _numpy.clip(x_opt[:_N_W], lower, upper)
    z_opt = x_opt[_N_W:].reshape(knots, n) * scale
    beat = WingbeatParams.from_vector(w_opt, symmetric=True)
    solved = {"status": str(stats.get("return_status", "unknown")), "success": bool(stats.get("success", False)), "iterations": int(stats.get("iter_count", len(recorder.values)))}
    return _result(sim, mirror, interval, beat, w_opt, z_opt, steps, knots, objective, None if free_speed else speed, solved, recorder, started, compile_time, scenario, evaluate)


def _knots_of(trim: TrimBeat, mirror: MirrorCoordinates, knots: int) -> _numpy.ndarray:
    """A TrimBeat's symmetric halves at ``knots`` equally spaced times of its beat (the nearest steps)."""
    if trim.trajectory.states.shape[1] != mirror.n_x:
        raise ParameterError("start", f"a TrimBeat of {trim.bird}", "a TrimBeat of the same bird and feather model")
    rows = _numpy.rint(_numpy.arange(knots) * trim.steps / knots).astype(int)
    return _numpy.array([mirror.reduce(trim.trajectory.states[i]) for i in rows])


def _rollout(interval: _Interval, mirror: MirrorCoordinates, z0, w, steps: int, knots: int):
    """One beat from the half ``z0``, interval after interval: ``(states (steps+1, n_x), outputs (steps, N_Y), cost (2,))``."""
    per = steps // knots
    states, outputs, cost = [], [], _numpy.zeros(2)
    z, position = _numpy.asarray(z0, dtype=float), _numpy.zeros(3)
    for k in range(knots):
        out = interval.rollout(z, w, [k * per, steps])
        X = _numpy.asarray(out[3], dtype=float).T
        X[:, mirror.position] += position
        if not _numpy.all(_numpy.isfinite(X)):
            raise ParameterError("start", "a beat whose rollout diverges", f"a start beat that can be flown (step {k * per + int(_numpy.flatnonzero(~_numpy.isfinite(X).all(axis=1))[0])} is not finite)")
        states.append(X if k == 0 else X[1:])
        outputs.append(_numpy.asarray(out[4], dtype=float).T)
        cost += _numpy.asarray(out[2], dtype=float).reshape(-1)
        position = X[-1, mirror.position].copy()
        z = mirror.reduce(X[-1])
    return _numpy.vstack(states), _numpy.vstack(outputs), cost


def _objective_value(interval: _Interval, z_knots, w, steps: int, knots: int, which: int) -> float:
    """The objective (SI units) of knots ``z_knots`` and beat ``w``: the mean over the beat's steps."""
    per = steps // knots
    return float(sum(float(_numpy.asarray(interval.f(z_knots[k], w, [k * per, steps])[2])[which, 0]) for k in range(knots)) / steps)


def _joint_power(sim: Simulator, traj: Trajectory):
    """``τ_j q̇_j`` per step and joint (W): the applied torque times the rate at the step's end (the discrete step's work / dt)."""
    return traj.joint_torques * sim.layout.joint_rates(traj.states[1:])


def _result(sim, mirror, interval, beat, w, z_knots, steps, knots, objective, speed, solved, recorder, started, compile_time, scenario, evaluate):
    from workbench.synthesis import first_beat_problem, pennycuick_frequency

    per = steps // knots
    mass = float(sim.skeleton.total_mass)
    weight = mass * float(_numpy.linalg.norm(sim.gravity))
    # The NLP's end: the last interval from its own knot; its continuity: every interval's end against the next knot.
    ends, displacement = [], _numpy.zeros(3)
    for k in range(knots):
        z_end, d, _ = interval.f(z_knots[k], w, [k * per, steps])
        ends.append(_numpy.asarray(z_end, dtype=float).reshape(-1))
        displacement += _numpy.asarray(d, dtype=float).reshape(-1)
    continuity = max((float(_numpy.max(_numpy.abs(ends[k] - z_knots[k + 1]))) for k in range(knots - 1)), default=0.0)
    start_state = mirror.expand(z_knots[0])
    end_state = mirror.expand(ends[-1], displacement)
    mean_speed = float(displacement[0] / beat.duration) if speed is None else speed
    shifted = start_state.copy()
    shifted[mirror.position] += (mean_speed * float(beat.duration), 0.0, 0.0)
    periodicity = float(_numpy.max(_numpy.abs(end_state - shifted)))

    states, outputs, _ = _rollout(interval, mirror, z_knots[0], w, steps, knots)
    times = (float(beat.duration) / steps) * _numpy.arange(steps + 1)
    traj = Trajectory(times, states, sim.names, outputs[:, _FORCE], _numpy.zeros((steps, 3)), outputs[:, _TORQUES], outputs[:, _TORQUES.stop])
    power = _joint_power(sim, traj)
    if objective == "torque":
        value = float((traj.joint_torques**2).sum(axis=1).mean())
    else:
        eps = _work_smoothing(sim, float(sim.bird.reference.cruise_speed) if speed is None else speed)
        value = float((_numpy.sqrt(power**2 + eps**2) - eps).sum(axis=1).mean())

    scenario = scenario or f"{sim.bird.name}-cruise"
    E, terms, tethered, bird_lift, drift = math.nan, _numpy.full(6, math.nan), math.nan, math.nan, math.nan
    if evaluate:
        E, terms = first_beat_problem(sim, scenario).objective(beat)
        tethered = sim.tethered_beat(beat, speed=mean_speed).lift_to_weight
        try:
            own = sim.simulate(beat, x0=start_state, duration=float(beat.duration))
            bird_lift = float(own.aero_force[:, 2].mean() / weight)
            drift = float(_numpy.linalg.norm(own.states[-1, mirror.position] - shifted[mirror.position]))
        except SimulationDiverged:
            bird_lift = drift = math.inf
    ref = sim.bird.reference
    return TrimBeat(
        bird=sim.bird.name,
        beat=beat,
        speed=mean_speed,
        objective=objective,
        objective_value=value,
        steps=steps,
        knots=knots,
        start_state=start_state,
        end_state=end_state,
        knot_states=_numpy.array(z_knots),
        trajectory=traj,
        periodicity_defect=periodicity,
        continuity_defect=continuity,
        wall_time=time.perf_counter() - started,
        compile_time=compile_time,
        history=recorder.history(),
        power=float(_numpy.maximum(power, 0.0).sum(axis=1).mean()),
        power_absolute=float(_numpy.abs(power).sum(axis=1).mean()),
        power_net=float(power.sum(axis=1).mean()),
        lift_to_weight=float(traj.aero_force[:, 2].mean() / weight),
        tethered_lift_to_weight=float(tethered),
        bird_step_lift_to_weight=bird_lift,
        bird_step_drift=drift,
        E=float(E),
        terms=_numpy.asarray(terms, dtype=float),
        scenario=scenario,
        mass=mass,
        pennycuick_frequency=pennycuick_frequency(mass, float(ref.span), float(ref.wing_area)),
        **solved,
    )


# --- beside the annealed cruise beat ----------------------------------------------------------


def annealed_cruise_beat(flight) -> int:
    """The index of a flight's cruise beat: among the beats flown to their end, the one whose frequency is nearest the flight's cruise frequency.

    The cruise frequency is the median over the beats flown near the path's
    top speed on straight, level stretches (:func:`workbench.results.cruise_frequency`),
    so this is the median cruise beat. The last beat is left out: the
    synthesis commits it only up to the next beat's restart
    (``T + u_T - u_T / 4``, §6), so its samples cover three quarters of it.
    ``flight``: anything :func:`workbench.results.as_flight` takes.
    """
    from workbench.results import as_flight

    flight = as_flight(flight)
    durations = flight.beat_durations
    end = float(flight.trajectory().times[-1])
    complete = _numpy.flatnonzero(flight.beat_starts + durations <= end + 1e-9)
    if not complete.size:
        raise ParameterError("flight", flight.scenario, "a flight with at least one beat flown to its end")
    f_cruise = float(flight.summary["cruise_wingbeat_frequency_hz"])
    return int(complete[_numpy.argmin(_numpy.abs(1.0 / durations[complete] - f_cruise))])


def _first_beat_metrics(problem, beat: WingbeatParams, weight: float, mass: float) -> dict:
    """E and its terms, mean power and lift/weight of ``beat`` flown as the first beat of ``problem`` (one rollout)."""
    from workbench.objective import TERMS

    try:
        traj = problem.simulate(beat)
    except SimulationDiverged:
        return {"E": math.inf, **{k: math.inf for k in TERMS}, "power_w": math.nan, "power_w_per_kg": math.nan, "lift_to_weight": math.nan}
    ev = problem.evaluate(beat, trajectory=traj)
    power = float(_numpy.maximum(_joint_power(problem.simulator, traj), 0.0).sum(axis=1).mean())
    return {
        "E": float(ev.total),
        **{k: float(v) for k, v in zip(TERMS, ev.terms.as_array())},
        "power_w": power,
        "power_w_per_kg": power / mass,
        "lift_to_weight": float(traj.aero_force[:, 2].mean() / weight),
    }


def _in_flight(flight, index: int, weight: float, mass: float) -> dict:
    """Power and lift/weight of a flight's beat from its saved samples (every ``k``-th step of the file)."""
    a = flight.arrays
    start = float(flight.beat_starts[index])
    end = start + float(flight.beat_durations[index])
    t = _numpy.asarray(a["step_times"], dtype=float)
    sel = (t >= start) & (t < end)
    states = flight.states[: len(t)][sel]
    torques = _numpy.asarray(a["joint_torques"], dtype=float)[sel]
    power = float(_numpy.maximum(torques * flight.layout.joint_rates(states), 0.0).sum(axis=1).mean()) if sel.any() else math.nan
    lift = float(_numpy.asarray(a["aero_force"], dtype=float)[sel, 2].mean() / weight) if sel.any() else math.nan
    return {"power_w": power, "power_w_per_kg": power / mass, "lift_to_weight": lift, "samples": int(sel.sum())}


def compare_with_annealed(trim: TrimBeat, flight, beat: int | None = None, simulator: Simulator | None = None) -> dict:
    """A trim beat beside an annealed cruise beat of a flight: E, frequency, power, lift/weight.

    Both beats are measured the same ways: flown as the first beat of
    ``trim.scenario`` (the exact E of §5.1 and its terms, the mean positive
    joint power and lift/weight over that rollout, from the scenario's start
    state at the bird's own step) and held level in the stream at the trim's
    speed (:meth:`Simulator.tethered_beat`). Beside them, each in its own
    flight: the trim beat's periodic flight (its :class:`TrimBeat` numbers)
    and the annealed beat where the synthesis flew it (from the results
    file's saved samples, every ``k``-th step: an estimate), with the E the
    synthesis judged it by.

    Parameters
    ----------
    trim : TrimBeat
    flight : results folder, Flight, FlightResult or (arrays, summary)
    beat : int, optional
        Which of the flight's beats; default :func:`annealed_cruise_beat`.
    simulator : Simulator, optional
        Default ``workbench.simulate.build(trim.bird)``.
    """
    from workbench.results import as_flight
    from workbench.synthesis import first_beat_problem

    if not isinstance(trim, TrimBeat):
        raise ParameterError("trim", type(trim).__name__, "a TrimBeat (workbench.optimize.periodic.trim_beat)")
    flight = as_flight(flight)
    if flight.bird != trim.bird:
        raise ParameterError("flight", f"a flight of the {flight.bird}", f"a flight of the {trim.bird}, the trim beat's bird")
    index = annealed_cruise_beat(flight) if beat is None else beat
    if isinstance(index, bool) or not isinstance(index, (int, _numpy.integer)) or not 0 <= index < len(flight.beat_durations):
        raise ParameterError("beat", beat, f"a beat index in [0, {len(flight.beat_durations)})")
    sim = build(trim.bird) if simulator is None else simulator
    annealed = flight.beats()[index]
    weight = trim.mass * float(_numpy.linalg.norm(sim.gravity))
    problem = first_beat_problem(sim, trim.scenario)
    per_beat = flight.summary["per_beat"][index]

    def measured(b: WingbeatParams) -> dict:
        return {
            "frequency_hz": 1.0 / float(b.duration),
            "first_beat": _first_beat_metrics(problem, b, weight, trim.mass),
            "tethered_lift_to_weight": float(sim.tethered_beat(b, speed=trim.speed).lift_to_weight),
        }

    trim_side = measured(trim.beat) | {
        "periodic": {
            "power_w": trim.power,
            "power_w_per_kg": trim.power_per_kg,
            "lift_to_weight": trim.lift_to_weight,
            "bird_step_lift_to_weight": trim.bird_step_lift_to_weight,
            "bird_step_drift_m": trim.bird_step_drift,
        },
        "status": trim.status,
        "objective": trim.objective,
    }
    annealed_side = measured(annealed) | {
        "in_flight": _in_flight(flight, index, weight, trim.mass) | {"E": float(per_beat["E"])},
        "symmetric": bool(annealed.is_symmetric),
    }
    return {
        "bird": trim.bird,
        "scenario": trim.scenario,
        "flight": flight.scenario,
        "annealed_beat": int(index),
        "pennycuick_1996_hz": trim.pennycuick_frequency,
        "reference_frequency_hz": float(sim.bird.reference.wingbeat_frequency),
        "flight_cruise_frequency_hz": float(flight.summary["cruise_wingbeat_frequency_hz"]),
        "trim": trim_side,
        "annealed": annealed_side,
    }
