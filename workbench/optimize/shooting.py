"""One wingbeat's E as a CasADi expression of a symbolic rollout, with its exact gradient (§5.1; beyond §5.2).

Single shooting: the decision is the beat ``u`` alone (17 or 27 numbers);
the rollout from the restart state is part of the expression, the compiled
step of :meth:`workbench.simulate.Simulator.casadi_step` repeated over the
beat with ``Function.mapaccum``, and the six terms of §5.1 are
:func:`workbench.objective.window_terms` on it (the same source lines as the
numpy objective), the closest path point included
(:class:`workbench.path_window.PathWindow`). CasADi's reverse mode gives the
gradient for a few times the rollout's cost, whatever the number of
parameters.

The beat's duration u_T
-----------------------
The numpy judge (:meth:`BeatProblem.objective`) rolls a candidate out with
the bird's step ``dt`` for ``n = round((T + u_T - t_s) / dt)`` steps: its E
jumps where ``n`` does. Here the step count is fixed, ``n`` of a reference
duration ``u_T0`` (the start vector's), and every step is stretched with
u_T: ``h = dt + (u_T - u_T0) / n``. The window then ends at
``t_s + n dt + (u_T - u_T0)``, moving one for one with u_T, so E is smooth
in u_T and its derivative includes the later end, the slower phase and the
longer normalizations. At ``u_T = u_T0`` the steps are the judge's own and
the symbolic exact E equals ``problem.objective`` to rounding; elsewhere the
steps differ from ``dt`` by ``|u_T - u_T0| / n`` (for a 345-step eagle
beat, 0.3% of ``dt`` per millisecond of change in u_T; measured: a beat
IPOPT shortened from 345 to 288 ms, E 0.426 on 345 stretched steps against
the judge's 0.441 on 288 steps of ``dt``), so the optimizer re-chooses ``n``
from its result and runs again (``passes``). The wind is sampled at the judge's step
times ``t_s + k dt`` (exact for a steady wind; a gust's timing is off by at
most ``k |h - dt|``).

One compiled library per bird, symmetry and horizon
---------------------------------------------------
The steps are gated (as :mod:`workbench.compiled`'s chunks): a fixed
horizon of ``N`` steps, of which the first ``n`` run and the rest keep the
state (no cost, no NaN); their time steps have length zero, so they add
nothing to any term. Everything that belongs to one beat is a parameter
(:class:`Parameters`): the restart state and time, the previous beat and
its blend, the step count and ``u_T0``, the winds, the judged path window,
the facing fallback, the weights, and the smoothing. So one library per
bird, symmetry and horizon serves every beat of every flight, and it is
cached on disk (:func:`workbench.compiled.compile_function`).

Annealing's candidate, compiled
-------------------------------
:class:`CandidateModel` is the same graph on the judge's own rollout
(steps of exactly ``dt``, their count from u_T, divergence as ``inf``), with
the exact E only: :meth:`workbench.synthesis.BeatProblem.objective` calls it
once per candidate (§5.2), through ``ctypes`` with the GIL released
(:class:`workbench.compiled.NativeFunction`).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import ClassVar

import casadi as _ca
import numpy as _numpy

from workbench.compiled import CompiledFunction, NativeFunction, compile_function
from workbench.errors import ParameterError
from workbench.objective import TWIST_DOFS, Smoothing, beat_phase_at, smooth_ramp, upstroke_indicator, window_terms
from workbench.path import desired_orientation_from_frame, facing_fallback
from workbench.path_window import PIECES, SAMPLES_PER_PIECE, PathWindow
from workbench.simulate import N_BEAT, N_P, N_Y, schedule_parameters
from workbench.skeleton import TREE_DOFS
from workbench.spatial import quat_to_rotation
from workbench.state import StateLayout
from workbench.wingbeat import CONTROLLED_DOFS, WingbeatParams, targets

__all__ = [
    "CODE_VERSION", "CANDIDATE_VERSION", "Parameters", "BeatModel", "beat_model", "CandidateModel", "candidate_model", "CandidateObjective",
    "horizon_for", "steps_for", "segment_bounds", "BeatEvaluator",
]  # fmt: skip

#: Part of the libraries' cache key: bump it when the graph below changes meaning.
CODE_VERSION = "shooting-1"

_UT = WingbeatParams.names(False).index("uT")
_ALPHA = WingbeatParams.names(False).index("u_alpha")


def horizon_for(problem, multiple: int = 32) -> int:
    """Steps enough for any beat of ``problem``'s bounds: ``1.25 u_T,max / dt`` (a blend's quarter beat before it), rounded up."""
    i = problem.names.index("uT")
    steps = math.ceil(1.25 * float(problem.upper[i]) / problem.simulator.dt) + 1
    return int(multiple * math.ceil(steps / multiple))


@dataclasses.dataclass(frozen=True)
class Parameters:
    """Where each beat-specific number sits in the parameter vector of a :class:`BeatModel`."""

    n_x: int
    horizon: int
    segments: int = 1  #: rollout pieces (multiple shooting); 1: single shooting
    pieces: int = PIECES
    samples: int = SAMPLES_PER_PIECE

    @property
    def segment_steps(self) -> int:
        """Steps each segment's gated rollout has room for."""
        return -(-self.horizon // self.segments)

    def fields(self) -> dict:
        """Name -> size, in order."""
        return {
            "x0": self.n_x,  # the state at the restart t_s
            "first": 1,  # 1 for a flight's first beat (no previous beat; the joints start on the beat's pattern)
            "previous": N_BEAT,  # the previous beat's vector (unused for the first)
            "blend": 3,  # the packed schedule's start, transition and half-width (simulate.beat_parameters)
            "t_s": 1,
            "T": 1,  # the beat's start
            "dt": 1,  # the judge's step
            "n": 1,  # steps of the window
            "uT_ref": 1,  # u_T0: the duration whose steps are exactly dt
            "segment_starts": self.segments,  # first step of each segment
            "segment_counts": self.segments,  # its steps (summing to n)
            "winds": 3 * self.segments * self.segment_steps,  # per step of each segment, world, m/s
            "wind_end": 3,  # at the last step (Appendix B's airspeed)
            "window": PathWindow.size(self.pieces, self.samples),
            "fallback": 3,  # facing heading where the airspeed is vertical (path.facing_fallback)
            "weights": 6,
            "flare": 1,  # 1: Appendix B brakes toward the path's speed (BeatProblem.flare, beyond the paper)
            "sharpness": 1,
            "smooth": 1,  # 1: the optimized E is the smooth one (objective.Smoothing), 0: the exact one
        }

    @property
    def size(self) -> int:
        return sum(self.fields().values())

    def slices(self) -> dict:
        out, a = {}, 0
        for name, size in self.fields().items():
            out[name] = slice(a, a + size)
            a += size
        return out

    def pack(self, **values) -> _numpy.ndarray:
        """The flat vector from every field by name (numpy)."""
        sizes, slices = self.fields(), self.slices()
        missing = sorted(set(sizes) - set(values))
        if missing:
            raise ParameterError("parameters", missing, "every field of Parameters.fields()")
        v = _numpy.zeros(self.size)
        for name, value in values.items():
            a = _numpy.asarray(value, dtype=float).reshape(-1)
            if a.size != sizes[name]:
                raise ParameterError(f"parameters.{name}", a.size, f"{sizes[name]} values")
            v[slices[name]] = a
        return v


def _pattern_start(x0, beat: WingbeatParams, limits, layout: StateLayout, first):
    """The start state: ``x0``, or for a first beat ``x0`` with the joints on ``beat``'s targets at its start (synthesis._on_pattern)."""
    tg = targets(beat, 0.0, limits)
    entries = [x0[i] for i in range(layout.size)]
    for dof in TREE_DOFS:
        i = CONTROLLED_DOFS.index(dof)
        a, r = layout.joint_angle(dof), layout.joint_rate(dof)
        entries[a] = _ca.if_else(first, tg.q[i], x0[a])
        entries[r] = _ca.if_else(first, tg.qdot[i], x0[r])
    spread = CONTROLLED_DOFS.index("tail_spread")
    entries[layout.TAIL_SPREAD] = _ca.if_else(first, tg.q[spread], x0[layout.TAIL_SPREAD])
    return _ca.vertcat(*entries)


def _gated_steps(step, horizon: int, n_x: int, name: str):
    """``horizon`` gated variable-length steps by mapaccum: ``(on, x0, p, t, u, dt) -> (X, Y)`` (workbench.compiled's idea)."""
    x, p, t, u, h = _ca.MX.sym("x", n_x), _ca.MX.sym("p", N_P), _ca.MX.sym("t"), _ca.MX.sym("u", 3), _ca.MX.sym("dt")
    x1, y = step(x, p, t, u, h)
    active = _ca.Function(f"{name}_step", [x, p, t, u, h], [x1, y])
    idle = _ca.Function(f"{name}_idle", [x, p, t, u, h], [x, _ca.MX.zeros(N_Y, 1)])
    gated = _ca.Function.if_else(f"{name}_gated", active, idle)
    return gated.mapaccum(f"{name}_steps", horizon, [1], [0])


class BeatModel:
    """The symbolic beat of one simulator and symmetry over a horizon: E(u; parameters) and its gradient, compiled.

    Functions (``u`` the beat vector, ``P`` from :meth:`parameters`):

    * ``value(u, P) -> (E, E_exact, terms_exact (6))``: ``E`` the optimized
      objective (smooth or exact, by ``P``), and the exact E with its terms;
    * ``gradient(u, P) -> (E, dE/du, E_exact, terms_exact)``, reverse mode.

    Built by :func:`beat_model` (cached per simulator, symmetry and horizon).
    """

    segments: ClassVar[int] = 1

    def __init__(self, simulator, symmetric: bool, horizon: int, *, mode: str = "auto", pieces: int = PIECES, samples: int = SAMPLES_PER_PIECE):
        self.simulator = simulator
        self.symmetric = bool(symmetric)
        self.horizon = int(horizon)
        self.layout = Parameters(simulator.n_x, self.horizon, self.segments, pieces, samples)
        self.d = len(WingbeatParams.names(self.symmetric))
        started = time.perf_counter()
        functions = self.functions()
        self.build_seconds = time.perf_counter() - started
        tag = f"{'sym' if self.symmetric else 'asym'}_{self.horizon}" + (f"_ms{self.segments}" if self.segments > 1 else "")
        key = "|".join([CODE_VERSION, simulator.cache_key, tag, str(pieces), str(samples)])
        self.compiled: dict[str, CompiledFunction] = {name: self._compile(fn, tag, name, key, mode) for name, fn in functions.items()}
        self.value, self.gradient = self.compiled["value"], self.compiled.get("gradient")

    def _compile(self, function, tag, name, key, mode) -> CompiledFunction:
        return compile_function(function, f"beat_{self.simulator.bird.name}_{tag}_{name}", key, mode)

    def functions(self) -> dict:
        """The CasADi Functions to compile, by name."""
        u = _ca.MX.sym("u", self.d)
        P = _ca.MX.sym("P", self.layout.size)
        E, E_exact, terms = self.expressions(u, P)
        return {
            "value": _ca.Function("beat_value", [u, P], [E, E_exact, terms], ["u", "P"], ["E", "E_exact", "terms"]),
            "gradient": _ca.Function("beat_gradient", [u, P], [E, _ca.gradient(E, u), E_exact, terms], ["u", "P"], ["E", "grad", "E_exact", "terms"]),
        }

    # -- the graph -----------------------------------------------------------------------

    def expressions(self, u, P):
        """``(E, E_exact, terms_exact)`` as CasADi expressions of the beat ``u`` and the parameters ``P``."""
        return self.rollout_objective(u, P, self.rollout(u, P))

    def _fields(self, P):
        return {name: P[s] for name, s in self.layout.slices().items()}

    def schedule(self, u, P):
        """``(beat, packed p, start state, h)`` of the candidate ``u``."""
        f = self._fields(P)
        sim = self.simulator
        beat = WingbeatParams.from_vector(u, symmetric=self.symmetric)
        vector = beat.to_vector()
        first = f["first"]
        p = _ca.vertcat(_ca.if_else(first, vector, f["previous"]), vector, f["blend"])
        x_start = _pattern_start(f["x0"], beat, sim.bird.limits, sim.layout, first)
        h = f["dt"] + (beat.duration - f["uT_ref"]) / f["n"]
        return beat, p, x_start, h

    def rollout(self, u, P, states=None):
        """``(X (n_x, K M + 1), Y (n_y, K M), times (K M + 1, 1), step starts (K M, 1), beat, p, h)``.

        Segment ``j`` runs its ``segment_counts[j]`` steps from
        ``states[j]`` (default: one segment from the start state) in a
        gated rollout of ``M`` steps; its idle steps keep its end state and
        take no time, so the concatenated samples are the beat's, in order.
        """
        f = self._fields(P)
        K, M = self.layout.segments, self.layout.segment_steps
        beat, p, x_start, h = self.schedule(u, P)
        states = [x_start] if states is None else [x_start] + list(states)
        if len(states) != K:
            raise ParameterError("states", len(states) - 1, f"{K - 1} knot states")
        steps = _gated_steps(self.simulator.casadi_step(variable_dt=True), M, self.simulator.n_x, "beat")
        k = _ca.DM(list(range(M))).T
        winds = _ca.reshape(f["winds"], 3, K * M)
        Xs, Ys, times, starts = [x_start], [], [f["t_s"]], []
        for j in range(K):
            first, count = f["segment_starts"][j], f["segment_counts"][j]
            t_steps = f["t_s"] + h * (first + k)
            X, Y = steps(k < count, states[j], _ca.repmat(p, 1, M), t_steps, winds[:, j * M : (j + 1) * M], _ca.repmat(h, 1, M))
            Xs.append(X), Ys.append(Y), starts.append(t_steps.T)
            times.append(f["t_s"] + h * (first + _ca.fmin(k.T + 1, count)))
        return _ca.horzcat(*Xs), _ca.horzcat(*Ys), _ca.vertcat(*times), _ca.vertcat(*starts), beat, p, h

    def rollout_objective(self, u, P, rollout):
        """``(E, E_exact, terms_exact)`` of a :meth:`rollout`: the smooth or the exact E (by ``P``), and the exact one with its terms."""
        f = self._fields(P)
        h = rollout[6]
        (E_exact, terms_exact), (E_smooth, _) = self.window_objective(P, rollout, f["n"] * h, f["wind_end"], (None, Smoothing(f["sharpness"])))
        return _ca.if_else(f["smooth"], E_smooth, E_exact), E_exact, terms_exact

    def window_objective(self, P, rollout, duration, wind_end, smoothings):
        """``[(E, terms (6, 1)) for each of smoothings]``: §5.1's six terms of a rollout and their weighted sum.

        ``rollout`` as :meth:`rollout` returns it (its last entry unused);
        ``duration`` the window's ``t1 - t0``; ``wind_end`` the air velocity
        at the last step (Appendix B's airspeed); a smoothing of ``None`` is
        the exact E. The path look-up is :meth:`PathWindow.closest` of the
        window in ``P``, the terms :func:`workbench.objective.window_terms`.
        """
        f = self._fields(P)
        X, Y, times, t_steps, beat, p, _ = rollout
        sim, L = self.simulator, self.simulator.layout
        x_start, x_end = X[:, 0], X[:, -1]
        q_end = x_end[L.QUATERNION]
        velocity_end = _ca.mtimes(quat_to_rotation(q_end), x_end[L.LINEAR_VELOCITY])
        speed_start, speed_end = _ca.norm_2(x_start[L.LINEAR_VELOCITY]), _ca.norm_2(x_end[L.LINEAR_VELOCITY])
        omega = X[L.ANGULAR_VELOCITY, :].T
        twist = [3 + TREE_DOFS.index(d) for d in TWIST_DOFS]
        torques = Y[twist, :].T
        backward = Y[N_Y - 1, :].T

        # υ: the previous beat before T (the first beat: its own, started at T), the new beat after.
        previous, start_prev = p[0:N_BEAT], f["blend"][0]
        new = t_steps >= f["T"]
        phase = _ca.if_else(new, beat_phase_at(t_steps, f["T"], beat.duration, beat.alpha), beat_phase_at(t_steps, start_prev, previous[_UT], previous[_ALPHA]))
        alpha = _ca.if_else(new, beat.alpha, previous[_ALPHA])

        window = PathWindow.from_vector(f["window"], self.layout.pieces, self.layout.samples)
        s1, point, tangent, curvature, speed = window.closest(x_end[L.POSITION])
        weights = f["weights"]
        out = []
        for smoothing in smoothings:
            ramp = (lambda x, sm=smoothing: smooth_ramp(x, sm)) if smoothing is not None else None
            q_star = desired_orientation_from_frame(
                tangent, curvature, speed, speed_start, speed_end, duration, wind=wind_end, fallback_heading=f["fallback"], ramp=ramp, flare=f["flare"]
            )  # fmt: skip
            terms = window_terms(
                times, x_end[L.POSITION], velocity_end, x_start[L.QUATERNION].T, q_end.T, omega, torques,
                upstroke_indicator(phase, alpha, smoothing), backward, point, speed * tangent, q_star,
                float(sim.bird.mass), beat.alpha, smoothing=smoothing,
            )  # fmt: skip
            terms = _ca.vertcat(*terms)
            out.append((_ca.dot(weights, terms), terms))
        return out

    # -- the numbers of one beat --------------------------------------------------------

    def parameters(self, problem, *, n_steps: int, uT_ref: float, smoothing: Smoothing | None, fallback=None) -> _numpy.ndarray:
        """The parameter vector of ``problem`` (a :class:`workbench.synthesis.BeatProblem`) with ``n_steps`` steps of ``dt`` at ``u_T = uT_ref``."""
        sim = problem.simulator
        if problem.symmetric != self.symmetric or sim is not self.simulator:
            raise ParameterError("problem", "another simulator or symmetry", f"a beat of {self.simulator!r}, symmetric={self.symmetric}")
        if not 1 <= n_steps <= self.horizon:
            raise ParameterError("n_steps", n_steps, f"1 ... {self.horizon} (the horizon)")
        dt = float(sim.dt)
        packed = schedule_parameters(problem.prev, problem.beat(problem.x_start), problem.prev_start, problem.T)
        K, M = self.layout.segments, self.layout.segment_steps
        bounds = segment_bounds(n_steps, K)
        times = float(problem.t_s) + dt * _numpy.arange(self.horizon + M)
        steps = _numpy.minimum(_numpy.concatenate([b + _numpy.arange(M) for b in bounds[:-1]]), n_steps - 1)
        winds = _numpy.asarray(problem.wind.at(times[steps]), dtype=float).reshape(K * M, 3)
        w = problem.objective_weights
        return self.layout.pack(
            x0=problem.x0,
            first=1.0 if problem.prev is None else 0.0,
            previous=packed[0:N_BEAT],
            blend=packed[2 * N_BEAT :],
            t_s=problem.t_s,
            T=problem.T,
            dt=dt,
            n=n_steps,
            uT_ref=uT_ref,
            segment_starts=bounds[:-1],
            segment_counts=_numpy.diff(bounds),
            winds=winds.reshape(-1),  # column-major (3, K M): step after step
            wind_end=problem.wind.at(times[n_steps - 1]),
            window=PathWindow.sample(problem.path, problem.window, self.layout.pieces, self.layout.samples).vector(),
            fallback=facing_fallback(problem.path, 0.0, problem.forward) if fallback is None else fallback,
            weights=(w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f),
            flare=1.0 if problem.flare else 0.0,
            sharpness=smoothing.sharpness if smoothing is not None else 1.0,
            smooth=0.0 if smoothing is None else 1.0,
        )


class CandidateModel(BeatModel):
    """One annealing candidate's exact E in one compiled call: ``candidate(u, P) -> (E, terms (6), power)`` (§5.1, §5.2, §6).

    What :meth:`workbench.synthesis.BeatProblem.objective` computes in
    Python, as one C function of the candidate ``u`` and the beat's numbers
    ``P`` (:class:`Parameters`, packed by :meth:`BeatModel.parameters`): the
    wingbeat's packed schedule blended out of the previous beat (§4.3), the
    first beat's start on its own pattern, the rollout, the path look-up
    (:meth:`PathWindow.closest`) and the six terms with the exact,
    non-smooth E (:meth:`BeatModel.window_objective`, the same graph the
    gradient methods use). It differs from :class:`BeatModel` in its rollout,
    which is the judge's own rather than a stretched one:

    * the step is the simulator's compiled step (``simulator.stepper.step``,
      the C feather kernel linked in, the same compiler flags), with its
      built-in ``dt``, at the judge's times ``t_s + k dt``;
    * the step count is the judge's ``n = round((T + u_T - t_s) / dt)``
      (Python's rounding, ties to even), computed in the graph: of the
      ``horizon`` gated steps the first ``n`` run and the rest are skipped by
      ``Function.if_else`` (:mod:`workbench.compiled`'s chunks), keeping the
      state and taking no time;
    * divergence: a step whose start state has a non-finite entry or one
      beyond the simulator's bound is skipped as well, so the bad state is
      kept to the end, where it makes E and the terms ``inf`` exactly where
      :meth:`Simulator.rollout` raises :class:`SimulationDiverged` (which
      the Python objective turns into ``inf``);
    * Appendix B's wind is the one at the last step, ``winds[:, n - 1]``;
    * ``power``: the window's mean positive joint power (W), for
      :meth:`BeatProblem.power_term` (:class:`CandidateObjective` scales it).

    One difference is left, as in :class:`BeatModel`: where the desired
    airspeed has no horizontal part (a vertical path, or a wind that
    cancels it) and there is no previous facing, Appendix B's facing falls
    back on the path's last non-vertical heading before ``s = 0`` (packed in
    ``P``), the Python judge on the one before ``s1``
    (:func:`workbench.path.facing_fallback`). The bundled scenarios never come
    near it: their paths stay within 21° of horizontal, and their one wind
    (eagle-gust's, sideways) is half the bird's speed.

    ``native`` calls the library through :class:`workbench.compiled.NativeFunction`,
    which releases the GIL: the speculative annealing's threads run at once.
    Built by :func:`candidate_model` (once per simulator, symmetry and horizon).
    """

    def __init__(self, simulator, symmetric: bool, horizon: int, *, mode: str = "compiled", pieces: int = PIECES, samples: int = SAMPLES_PER_PIECE):
        if simulator.stepper is None or simulator.stepper.mode != "compiled":
            raise ParameterError("simulator", simulator, "a simulator whose step is compiled (the candidate objective calls it)")
        super().__init__(simulator, symmetric, horizon, mode=mode, pieces=pieces, samples=samples)
        self.native = NativeFunction(self.value) if self.value.mode == "compiled" else None

    def _compile(self, function, tag, name, key, mode) -> CompiledFunction:
        build = self.simulator.step_build
        return compile_function(
            function, f"candidate_{self.simulator.bird.name}_{tag}", "|".join([CANDIDATE_VERSION, key]), mode,
            flags=build["flags"], extra_sources=build["extra_sources"], cache_dir=build["cache_dir"],
        )  # fmt: skip

    def functions(self) -> dict:
        u = _ca.MX.sym("u", self.d)
        P = _ca.MX.sym("P", self.layout.size)
        rollout = self.rollout(u, P)
        times, (n, diverged, winds) = rollout[2], rollout[6]
        last = _ca.DM(list(range(self.horizon))) == n - 1
        [(E, terms)] = self.window_objective(P, rollout, times[-1] - times[0], _ca.mtimes(winds, last), (None,))
        E = _ca.if_else(diverged, _ca.inf, E)
        terms = _ca.if_else(diverged, _ca.DM.inf(6, 1), terms)
        X, Y = rollout[0], rollout[1]
        L = self.simulator.layout
        # results.positive_joint_work: Σ_j max(τ_j q̇_j(k+1), 0) over each step (zero for the skipped ones), per second of the window.
        work = _ca.sum1(_ca.fmax(Y[3 : 3 + len(TREE_DOFS), :] * X[L.JOINT_RATES, 1:], 0.0))
        power = _ca.dot(work.T, times[1:] - times[:-1]) / (times[-1] - times[0])
        return {"value": _ca.Function("candidate", [u, P], [E, terms, power], ["u", "P"], ["E", "terms", "power"])}

    def rollout(self, u, P, states=None):
        """``(X (n_x, N + 1), Y (n_y, N), times (N + 1, 1), step starts (N, 1), beat, p, (n, diverged, winds (3, N)))``."""
        f = self._fields(P)
        sim, N = self.simulator, self.horizon
        beat, p, x_start, _ = self.schedule(u, P)
        dt = f["dt"]
        n = _round_half_even(((f["T"] + beat.duration) - f["t_s"]) / dt)
        k = _ca.DM(list(range(N))).T
        t_steps = f["t_s"] + dt * k  # Simulator.rollout's times, t0 + dt k, to the bit
        winds = _ca.reshape(f["winds"], 3, N)
        bound = _ca.DM(_numpy.minimum(sim.bound, _numpy.finfo(float).max))  # |x| <= bound: finite and within the bound

        x, pp, t, w, on = _ca.MX.sym("x", sim.n_x), _ca.MX.sym("p", N_P), _ca.MX.sym("t"), _ca.MX.sym("u", 3), _ca.MX.sym("on")
        step = sim.stepper.step
        x1, y = step(x, pp, t, w)
        active = _ca.Function("candidate_step", [x, pp, t, w], [_ca.densify(x1), _ca.densify(y)])
        idle = _ca.Function("candidate_idle", [x, pp, t, w], [x, _ca.MX.zeros(N_Y, 1)])
        gated = _ca.Function.if_else("candidate_gated", active, idle)
        def within(state):  # every state within the bound: a sum, where mmin compiles to n_x calls of fmin a step
            return _ca.sum1(_ca.fabs(state) <= bound) == sim.n_x

        body = _ca.Function("candidate_body", [on, x, pp, t, w], gated(on * within(x), x, pp, t, w))
        X, Y = body.mapaccum("candidate_steps", N, [1], [0])(k < n, x_start, _ca.repmat(p, 1, N), t_steps, winds)
        diverged = 1 - within(X[:, -1])
        times = f["t_s"] + dt * _ca.fmin(_ca.DM(list(range(N + 1))), n)
        return _ca.horzcat(x_start, X), Y, times, t_steps.T, beat, p, (n, diverged, winds)

    def parameters_of(self, problem) -> _numpy.ndarray:
        """``P`` of a :class:`workbench.synthesis.BeatProblem`: its numbers, the winds at every step of the horizon."""
        return self.parameters(problem, n_steps=self.horizon, uT_ref=float(problem.x_start[problem.names.index("uT")]), smoothing=None)


def _round_half_even(x):
    """Python's ``round`` (ties to even) of a CasADi value ``x >= 0``, exactly: ``x - floor(x)`` is exact."""
    whole = _ca.floor(x)
    rest = x - whole
    up = _ca.logic_or(rest > 0.5, _ca.logic_and(rest == 0.5, _ca.fmod(whole, 2) == 1))
    return whole + up


#: Part of the candidate libraries' cache key: bump it when :class:`CandidateModel`'s graph changes meaning.
CANDIDATE_VERSION = "candidate-3"

_CANDIDATES: dict = {}
_CANDIDATES_LOCK = threading.Lock()


def candidate_model(simulator, symmetric: bool, horizon: int) -> CandidateModel:
    """The :class:`CandidateModel` of ``simulator``, built (compiled, or loaded from the disk cache) once per process; thread-safe."""
    key = (id(simulator), simulator.cache_key, bool(symmetric), int(horizon))
    with _CANDIDATES_LOCK:
        model = _CANDIDATES.get(key)
        if model is None or model.simulator is not simulator:
            model = _CANDIDATES[key] = CandidateModel(simulator, symmetric, horizon)
    return model


class CandidateObjective:
    """A beat problem's annealing objective through its :class:`CandidateModel`: ``(E + w_P power, terms)`` of a candidate vector, or ``None``.

    The power term is :meth:`BeatProblem.power_term`'s: the compiled call
    returns the window's mean positive joint power ``P̄`` (W), divided here by
    ``m g U_max``. ``None`` where the compiled call does not apply and the
    caller judges in Python: a candidate whose step count is outside ``1 ...
    horizon``.
    """

    def __init__(self, model: CandidateModel, problem):
        self.model, self.problem = model, problem
        self.P = model.parameters_of(problem)
        self._T, self._t_s, self._dt = problem.T, problem.t_s, float(problem.simulator.dt)
        self._uT = problem.names.index("uT")
        self._power_weight = float(problem.power_weight)
        self._power_scale = problem.simulator.weight * float(_numpy.max(problem.scenario.path.speeds)) if self._power_weight else 1.0
        self._call = model.native if model.native is not None else (lambda u, P: [_numpy.asarray(r, dtype=float).reshape(-1) for r in model.value.function(u, P)])

    def __call__(self, vector):
        u = _numpy.ascontiguousarray(vector, dtype=float).reshape(-1)
        if u.size != self.model.d:
            raise ParameterError("vector", u.size, f"{self.model.d} beat parameters")
        n = int(round(float(self._T + float(u[self._uT]) - self._t_s) / self._dt))  # Simulator.rollout's step count
        if not 1 <= n <= self.model.horizon:
            return None
        E, terms, power = self._call(u, self.P)
        E = float(E[0])
        if self._power_weight and math.isfinite(E):
            E = E + self._power_weight * (float(power[0]) / self._power_scale)
        return E, terms


def segment_bounds(n_steps: int, segments: int) -> _numpy.ndarray:
    """The first step of each of ``segments`` near-equal segments of ``n_steps``, and ``n_steps``: ``(segments + 1,)``."""
    return _numpy.round(_numpy.arange(segments + 1) * n_steps / segments).astype(int)


_MODELS: dict = {}


def beat_model(simulator, symmetric: bool, horizon: int, mode: str = "auto") -> BeatModel:
    """The :class:`BeatModel` of ``simulator``, built (and compiled, or loaded from the disk cache) once per process."""
    key = (id(simulator), simulator.cache_key, bool(symmetric), int(horizon), mode)
    model = _MODELS.get(key)
    if model is None or model.simulator is not simulator:
        model = _MODELS[key] = BeatModel(simulator, symmetric, horizon, mode=mode)
    return model


def steps_for(problem, uT: float) -> int:
    """The judge's step count of a beat of duration ``uT``: ``round((T + u_T - t_s) / dt)`` (:meth:`Simulator.rollout`)."""
    return int(round(float(problem.T + uT - problem.t_s) / problem.simulator.dt))


class BeatEvaluator:
    """E of one beat and its gradient through a :class:`BeatModel`, with the numbers of that beat; records every evaluation.

    ``value(x)`` / ``value_and_gradient(x)`` return the optimized E (smooth
    or exact); ``best`` is the evaluated vector of least exact E (the
    symbolic one), the candidate the optimizer's judge looks at.
    """

    def __init__(self, model: BeatModel, problem, n_steps: int, uT_ref: float, smoothing, recorder=None, callback=None, fallback=None):
        self.model, self.problem = model, problem
        self.P = model.parameters(problem, n_steps=n_steps, uT_ref=uT_ref, smoothing=smoothing, fallback=fallback)
        self.recorder, self.callback = recorder, callback
        self.best_x, self.best_exact = None, math.inf
        self.count = 0

    def _note(self, x, E, E_exact, kind):
        E, E_exact = float(E), float(E_exact)
        if math.isfinite(E_exact) and E_exact < self.best_exact:
            self.best_x, self.best_exact = _numpy.array(x, dtype=float), E_exact
        if self.recorder is not None:
            self.recorder.record(E if math.isfinite(E) else math.inf, kind)
            if self.callback is not None:
                values = self.recorder.values
                self.callback(len(values) - 1, values[-1], min(values))
        self.count += 1

    def value(self, x) -> float:
        E, E_exact, _ = self.model.value.function(_numpy.asarray(x, dtype=float), self.P)
        self._note(x, E, E_exact, "value")
        return float(E)

    def value_and_gradient(self, x):
        E, g, E_exact, _ = self.model.gradient.function(_numpy.asarray(x, dtype=float), self.P)
        self._note(x, E, E_exact, "gradient")
        return float(E), _numpy.asarray(g, dtype=float).reshape(-1)

    def exact(self, x):
        """``(E_exact, terms)`` of the symbolic rollout at ``x`` (not recorded)."""
        _, E_exact, terms = self.model.value.function(_numpy.asarray(x, dtype=float), self.P)
        return float(E_exact), _numpy.asarray(terms, dtype=float).reshape(-1)
