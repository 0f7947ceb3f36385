"""IPOPT on one wingbeat with exact gradients (beyond §5.2): single shooting, ``"ipopt"``.

The paper anneals each beat (§5.2); this optimizer hands the same problem to
an interior-point method. The objective and its gradient are the compiled
single-shooting model of :mod:`workbench.optimize.shooting` (E of §5.1 as a
CasADi expression of the rollout, reverse-mode AD); the Hessian is IPOPT's
limited-memory (L-BFGS) approximation (an exact one would cost a forward
sweep per parameter on top); the bounds are the problem's (Table 1's,
narrowed by the synthesis's duration range).

By default IPOPT minimizes the smooth E (:class:`workbench.objective.Smoothing`,
``sharpness``); ``sharpness=None`` gives it the exact E, whose kinks and
jumps (the ramp, the maxima, the upstroke indicator) L-BFGS tolerates
poorly. Either way the result is judged on the exact E of the numpy rollout
(:meth:`BeatProblem.objective`): the final iterate and the evaluated point of
least symbolic exact E are judged, and the best of them and the start is
returned, so the result is never worse than the start.

Each pass keeps the step count ``n`` fixed (:mod:`workbench.optimize.shooting`
on u_T); when the result's duration asks for another ``n`` the next pass
starts from it with that ``n`` (``passes``).

Failures: the result's status is ``"failed: <IPOPT's status>"`` only when
nothing usable came out (IPOPT stopped on an error, a NaN or an exception,
and no judged point beats the start); the synthesis then anneals the beat
(:func:`workbench.synthesis._one_beat`). An iteration limit is not a failure.

Deterministic: the same problem gives the same result, bit for bit (IPOPT,
MUMPS and the compiled functions are; no time limits are used).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, ClassVar

import casadi as _ca
import numpy as _numpy

from workbench.errors import ParameterError, SimulationDiverged, WorkbenchError
from workbench.objective import TERMS, Smoothing
from workbench.path import facing_fallback
from workbench.optimize.annealing import Annealing
from workbench.optimize.base import HistoryRecorder, OptimizerResult
from workbench.optimize.shooting import BeatEvaluator, beat_model, horizon_for, steps_for

__all__ = ["Ipopt", "USABLE_STATUSES"]

#: IPOPT return statuses that end a solve normally: its last iterate is a point like any other.
USABLE_STATUSES = (
    "Solve_Succeeded",
    "Solved_To_Acceptable_Level",
    "Maximum_Iterations_Exceeded",
    "Search_Direction_Becomes_Too_Small",
    "Feasible_Point_Found",
    "Maximum_CpuTime_Exceeded",
    "Maximum_WallTime_Exceeded",
)


def _options(options) -> tuple:
    items = options.items() if isinstance(options, dict) else options
    try:
        return tuple(sorted((str(k), v) for k, v in items))
    except (TypeError, ValueError):
        raise ParameterError("ipopt_options", options, "IPOPT options as a mapping or (name, value) pairs") from None


def _distinct(vectors):
    """The vectors without repeats, in order."""
    out = []
    for v in vectors:
        if not any(_numpy.array_equal(v, w) for w in out):
            out.append(v)
    return out


class _Value(_ca.Callback):
    """E(u) for IPOPT, through a Python function; its reverse derivative is :class:`_Gradient`."""

    def __init__(self, name, n, value, gradient):
        _ca.Callback.__init__(self)
        self.n, self.fn = n, value
        self.reverse = _Gradient(f"{name}_reverse", n, gradient)
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return _ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i):
        return _ca.Sparsity.dense(1, 1)

    def eval(self, arg):
        return [self.fn(_numpy.array(arg[0], dtype=float).reshape(-1))]

    def has_reverse(self, nadj):
        return nadj == 1

    def get_reverse(self, nadj, name, inames, onames, opts):
        return self.reverse


class _Gradient(_ca.Callback):
    """The reverse derivative of :class:`_Value`: ``(u, E, seed) -> seed dE/du``."""

    def __init__(self, name, n, gradient):
        _ca.Callback.__init__(self)
        self.n, self.fn = n, gradient
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return _ca.Sparsity.dense(self.n, 1) if i == 0 else _ca.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i):
        return _ca.Sparsity.dense(self.n, 1)

    def eval(self, arg):
        g = self.fn(_numpy.array(arg[0], dtype=float).reshape(-1))
        return [float(arg[2]) * g]


class _Cached:
    """Value and gradient evaluations of an evaluator, the last point's E cached.

    CasADi computes IPOPT's gradient as the value at the point (already
    known from the line search) plus the reverse sweep; the cache makes that
    value free, so each gradient evaluation costs one compiled gradient call.
    """

    def __init__(self, evaluator: BeatEvaluator):
        self.evaluator = evaluator
        self.x, self.E = None, None

    def _hit(self, x):
        return self.x is not None and _numpy.array_equal(self.x, x)

    def value(self, x):
        if not self._hit(x):
            self.x, self.E = x.copy(), self.evaluator.value(x)
        return self.E

    def gradient(self, x):
        E, g = self.evaluator.value_and_gradient(x)
        self.x, self.E = x.copy(), E
        return g


def _solve(f, x0, lower, upper, iterations: int, tolerance: float, memory: int, extra: tuple, g=None):
    """One IPOPT run on ``f`` (a :class:`_Value`; ``g`` constraints ``= 0``): ``(x, return status, iterations)``.

    An exception (an invalid option, an error in a callback) is the status ``"exception: ..."``.
    """
    n = x0.size
    u = _ca.MX.sym("u", n)
    nlp = {"x": u, "f": f(u)}
    bounds = {}
    if g is not None:
        nlp["g"] = g(u)
        bounds = {"lbg": 0.0, "ubg": 0.0}
    options = {
        "hessian_approximation": "limited-memory",
        "limited_memory_max_history": int(memory),
        "max_iter": int(iterations),
        "tol": float(tolerance),
        "print_level": 0,
        "sb": "yes",
    }
    options.update(dict(extra))
    try:
        solver = _ca.nlpsol("beat", "ipopt", nlp, {"ipopt": options, "print_time": False, "error_on_fail": False})
        out = solver(x0=x0, lbx=lower, ubx=upper, **bounds)
        stats = solver.stats()
        x = _numpy.array(out["x"], dtype=float).reshape(-1)
        return x, str(stats.get("return_status", "unknown")), int(stats.get("iter_count", 0))
    except RuntimeError as e:  # an invalid option, an error inside a callback, ...
        text = str(e).strip().splitlines()
        return None, "exception: " + (text[-1] if text else type(e).__name__), 0


@dataclasses.dataclass(frozen=True)
class Ipopt:
    """IPOPT with exact gradients on one beat, single shooting (module docstring).

    Parameters
    ----------
    annealing : Annealing, optional
        Given by the synthesis (its fallback); single shooting does not use it.
    iterations : int
        IPOPT's ``max_iter`` per pass.
    sharpness : float or None
        :class:`workbench.objective.Smoothing` of the optimized E; None: the exact E.
    passes : int
        Runs with a re-chosen step count (1: one run).
    tolerance : float
        IPOPT's ``tol``.
    memory : int
        L-BFGS history (``limited_memory_max_history``).
    ipopt_options : mapping or (name, value) pairs
        Further IPOPT options (``{"linear_solver": "ma27"}``, ...).
    mode : str
        How the model's functions run: ``"auto"``, ``"compiled"`` or ``"interpreted"`` (workbench.compiled).
    """

    annealing: Annealing | None = None
    iterations: int = 30
    sharpness: float | None = 20.0
    passes: int = 2
    tolerance: float = 1e-8
    memory: int = 8
    ipopt_options: tuple = ()
    mode: str = "auto"

    name: ClassVar[str] = "ipopt"

    def __post_init__(self):
        for field in ("iterations", "passes", "memory"):
            value = getattr(self, field)
            if int(value) != value or value < (0 if field == "iterations" else 1):
                raise ParameterError(field, value, "a whole number ≥ 1" if field != "iterations" else "a whole number ≥ 0")
        if self.sharpness is not None:
            Smoothing(self.sharpness)
        if not (self.tolerance > 0):
            raise ParameterError("tolerance", self.tolerance, "a positive number")
        object.__setattr__(self, "ipopt_options", _options(self.ipopt_options))

    @property
    def budget(self) -> int:
        """IPOPT iterations a beat takes at most (for progress bars; an iteration evaluates E 2-4 times)."""
        return int(self.iterations) * int(self.passes)

    @property
    def smoothing(self) -> Smoothing | None:
        return None if self.sharpness is None else Smoothing(self.sharpness)

    def fingerprint(self) -> dict:
        """The options that change the result (``mode`` does not)."""
        return {
            "optimizer": self.name,
            "iterations": int(self.iterations),
            "sharpness": None if self.sharpness is None else float(self.sharpness),
            "passes": int(self.passes),
            "tolerance": float(self.tolerance),
            "memory": int(self.memory),
            "ipopt_options": {k: v for k, v in self.ipopt_options},
        }

    def optimize(self, problem, *, seed=None, callback: Callable | None = None, x_start=None, recorder: HistoryRecorder | None = None) -> OptimizerResult:
        """IPOPT from ``x_start`` (default ``problem.x_start``) within the problem's bounds; judged on the exact E.

        ``seed`` is not used (IPOPT is deterministic); ``recorder`` continues
        another optimizer's history (the hybrid's).
        """
        recorder = HistoryRecorder() if recorder is None else recorder
        x_start = _numpy.array(problem.x_start if x_start is None else x_start, dtype=float)
        try:
            start = problem.evaluate(x_start)
            value_start, terms_start, s_end = start.total, start.terms.as_array(), start.s_end
        except SimulationDiverged:
            value_start, terms_start, s_end = math.inf, _numpy.full(len(TERMS), math.inf), 0.0
        best = (value_start, x_start, terms_start)
        judged, statuses, iterations, counts = 1, [], 0, {}
        try:
            model = self._model(problem)
            fallback = facing_fallback(problem.path, s_end, problem.forward)
            x, n_steps = x_start, None
            for _ in range(int(self.passes)):
                n_next = min(steps_for(problem, x[problem.names.index("uT")]), model.horizon)
                if n_next == n_steps:  # the result's duration keeps the step count: done
                    break
                n_steps = n_next
                candidates, status, its, pass_counts = self._pass(problem, model, x, n_steps, recorder, callback, fallback)
                statuses.append(status)
                iterations += its
                for key, count in pass_counts.items():
                    counts[key] = counts.get(key, 0) + count
                for c in _distinct(candidates):
                    c = _numpy.clip(c, problem.lower, problem.upper)
                    value, terms = problem.objective(c)
                    judged += 1
                    if value < best[0]:
                        best = (value, c, _numpy.asarray(terms))
                if status not in USABLE_STATUSES or not math.isfinite(best[0]):
                    break
                x = best[1]
        except WorkbenchError as e:  # a path window too long for the model, a model that cannot be built, ...
            statuses.append(f"{type(e).__name__}: {e}")
        value, x_best, terms = best
        last = statuses[-1] if statuses else "no pass"
        if value < value_start or last in USABLE_STATUSES:
            status = "ok" if last in ("Solve_Succeeded", "Solved_To_Acceptable_Level") else last
        else:
            status = f"failed: {last}"
        history = recorder.history()
        extras = {"ipopt_status": ";".join(statuses), "ipopt_iterations": iterations, "judged": judged, "passes": len(statuses), **counts}
        return OptimizerResult(self.name, x_best, float(value), terms, float(value_start), history, len(history) + judged, status, ";".join(statuses), extras)

    # -- one pass (multiple shooting overrides these) -------------------------------------

    def _model(self, problem):
        return beat_model(problem.simulator, problem.symmetric, horizon_for(problem), self.mode)

    def _pass(self, problem, model, x, n_steps, recorder, callback, fallback):
        """IPOPT from ``x`` with ``n_steps`` steps: ``(candidate vectors to judge, IPOPT's status, iterations, counts for the extras)``."""
        evaluator = BeatEvaluator(model, problem, n_steps, float(x[problem.names.index("uT")]), self.smoothing, recorder, callback, fallback)
        cached = _Cached(evaluator)
        f = _Value("beat_E", x.size, cached.value, cached.gradient)
        x_end, status, its = _solve(f, x, problem.lower, problem.upper, self.iterations, self.tolerance, self.memory, self.ipopt_options)
        return [c for c in (x_end, evaluator.best_x) if c is not None], status, its, {}
