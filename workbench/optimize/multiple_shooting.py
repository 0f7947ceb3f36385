"""Multiple shooting of one wingbeat with IPOPT (beyond §5.2): ``"ipopt-ms"``.

The beat's rollout is cut into ``K`` segments at knots; the bird's state at
each interior knot becomes a decision variable beside the beat ``u``, and
continuity constraints ``x(end of segment j) = s_{j+1}`` tie them together.
The objective is the same E (:mod:`workbench.optimize.shooting`: the same
steps, step count, stretched step length and path window; each segment is a
gated rollout from its own knot, and the segments' samples, concatenated,
are the beat's). At a feasible point it is single shooting's E; in between
the segments need not join, and IPOPT may move through such points.

The price is the constraints' Jacobian: a segment's end depends on its knot
state, all ``n_x`` entries of it (260 for the eagle), so each Jacobian
costs ``n_x`` forward sweeps over every segment but the first (which starts
from the beat's own start state and needs only the ``len(u)`` directions of
the beat). With ``K = 2`` (the default) that is the first segment's 17 or 27
directions: cheap. More segments buy robustness (a diverging second half of
a beat no longer spoils the first's gradient) for about ``n_x`` rollouts per
iteration.

The beat is judged like single shooting's: the final ``u`` and the best
evaluated ``u`` whose segments join (defects below ``continuity``) are
rolled out in one piece by the numpy judge, and the best of them and the
start is returned.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import casadi as _ca
import numpy as _numpy

from workbench.errors import ParameterError
from workbench.optimize.ipopt import Ipopt, _Cached, _solve, _Value
from workbench.optimize.shooting import BeatModel, horizon_for, segment_bounds

__all__ = ["MultipleShootingModel", "IpoptMultipleShooting", "multiple_shooting_model"]


class MultipleShootingModel(BeatModel):
    """The beat of :class:`BeatModel` over ``segments`` segments with the interior knot states as variables.

    Functions of ``w = [u, s_1, ..., s_{K-1}]`` and ``P``:

    * ``value(w, P) -> (E, E_exact, terms, g)``, ``g`` the defects (n_x (K - 1));
    * ``gradient(w, P) -> (E, dE/dw)``;
    * ``jacobian(w, P) -> (g, dg/dw)`` (sparse).
    """

    def __init__(self, simulator, symmetric: bool, horizon: int, segments: int = 2, *, mode: str = "auto"):
        if int(segments) != segments or segments < 2:
            raise ParameterError("segments", segments, "a whole number ≥ 2 (1 is single shooting)")
        self.segments = int(segments)
        super().__init__(simulator, symmetric, horizon, mode=mode)
        self.jacobian = self.compiled["jacobian"]

    @property
    def n_w(self) -> int:
        return self.d + self.simulator.n_x * (self.segments - 1)

    def functions(self) -> dict:
        n_x, K, M = self.simulator.n_x, self.segments, self.layout.segment_steps
        w = _ca.MX.sym("w", self.n_w)
        P = _ca.MX.sym("P", self.layout.size)
        u = w[: self.d]
        knots = [w[self.d + j * n_x : self.d + (j + 1) * n_x] for j in range(K - 1)]
        rollout = self.rollout(u, P, knots)
        E, E_exact, terms = self.rollout_objective(u, P, rollout)
        X = rollout[0]
        g = _ca.vertcat(*[X[:, (j + 1) * M] - knots[j] for j in range(K - 1)])  # column (j + 1) M: segment j's end
        return {
            "value": _ca.Function("ms_value", [w, P], [E, E_exact, terms, g], ["w", "P"], ["E", "E_exact", "terms", "g"]),
            "gradient": _ca.Function("ms_gradient", [w, P], [E, _ca.gradient(E, w)], ["w", "P"], ["E", "grad"]),
            "jacobian": _ca.Function("ms_jacobian", [w, P], [g, _ca.jacobian(g, w)], ["w", "P"], ["g", "jac"]),
        }


_MODELS: dict = {}


def multiple_shooting_model(simulator, symmetric: bool, horizon: int, segments: int, mode: str = "auto") -> MultipleShootingModel:
    """The :class:`MultipleShootingModel`, built (compiled, or from the disk cache) once per process."""
    key = (id(simulator), simulator.cache_key, bool(symmetric), int(horizon), int(segments), mode)
    model = _MODELS.get(key)
    if model is None or model.simulator is not simulator:
        model = _MODELS[key] = MultipleShootingModel(simulator, symmetric, horizon, segments, mode=mode)
    return model


class _Evaluator:
    """E, the defects and their derivatives at ``w`` for one beat; the last point's values cached, every evaluation recorded."""

    def __init__(self, model: MultipleShootingModel, problem, n_steps, uT_ref, smoothing, recorder, callback, fallback, continuity):
        self.model, self.d = model, model.d
        self.P = model.parameters(problem, n_steps=n_steps, uT_ref=uT_ref, smoothing=smoothing, fallback=fallback)
        self.recorder, self.callback, self.continuity = recorder, callback, continuity
        self.best_x, self.best_exact = None, math.inf
        self.w = self.g = self.E = None
        self.jacobians = 0

    def _record(self, w, E, E_exact, g, kind):
        E, E_exact = float(E), float(E_exact)
        joined = g is not None and float(_numpy.max(_numpy.abs(g), initial=0.0)) <= self.continuity
        if joined and math.isfinite(E_exact) and E_exact < self.best_exact:
            self.best_x, self.best_exact = _numpy.array(w[: self.d]), E_exact
        self.recorder.record(E if math.isfinite(E) else math.inf, kind)
        if self.callback is not None:
            self.callback(len(self.recorder.values) - 1, self.recorder.values[-1], min(self.recorder.values))

    def _values(self, w):
        if self.w is None or not _numpy.array_equal(self.w, w):
            E, E_exact, _, g = self.model.value.function(w, self.P)
            self.w, self.E, self.g = w.copy(), float(E), _numpy.asarray(g, dtype=float).reshape(-1)
            self._record(w, E, E_exact, self.g, "value")
        return self.E, self.g

    def value(self, w):
        return self._values(w)[0]

    def constraints(self, w):
        return self._values(w)[1]

    def value_and_gradient(self, w):
        E, grad = self.model.gradient.function(w, self.P)
        self.recorder.record(float(E) if math.isfinite(float(E)) else math.inf, "gradient")
        if self.callback is not None:
            self.callback(len(self.recorder.values) - 1, self.recorder.values[-1], min(self.recorder.values))
        return float(E), _numpy.asarray(grad, dtype=float).reshape(-1)

    def jacobian(self, w):
        _, J = self.model.jacobian.function(w, self.P)
        self.jacobians += 1
        return J


class _Constraints(_ca.Callback):
    """The defects ``g(w)`` for IPOPT, with their sparse Jacobian from the compiled model."""

    def __init__(self, name, evaluator: _Evaluator, n_w, n_g, sparsity):
        _ca.Callback.__init__(self)
        self.evaluator, self.n_w, self.n_g, self.sparsity = evaluator, n_w, n_g, sparsity
        self.jac = _Jacobian(f"{name}_jacobian", evaluator, n_w, n_g, sparsity)
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return _ca.Sparsity.dense(self.n_w, 1)

    def get_sparsity_out(self, i):
        return _ca.Sparsity.dense(self.n_g, 1)

    def eval(self, arg):
        return [self.evaluator.constraints(_numpy.array(arg[0], dtype=float).reshape(-1))]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        return self.jac

    def has_jac_sparsity(self, oind, iind):
        return True

    def get_jac_sparsity(self, oind, iind, symmetric):
        return self.sparsity


class _Jacobian(_ca.Callback):
    """``(w, g) -> dg/dw`` (the compiled model's sparse Jacobian)."""

    def __init__(self, name, evaluator, n_w, n_g, sparsity):
        _ca.Callback.__init__(self)
        self.evaluator, self.n_w, self.n_g, self.sparsity = evaluator, n_w, n_g, sparsity
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return _ca.Sparsity.dense(self.n_w, 1) if i == 0 else _ca.Sparsity.dense(self.n_g, 1)

    def get_sparsity_out(self, i):
        return self.sparsity

    def eval(self, arg):
        return [self.evaluator.jacobian(_numpy.array(arg[0], dtype=float).reshape(-1))]


@dataclasses.dataclass(frozen=True)
class IpoptMultipleShooting(Ipopt):
    """IPOPT on one beat by multiple shooting (module docstring); the options of :class:`Ipopt` and:

    Parameters
    ----------
    segments : int
        ``K`` ≥ 2: the beat's rollout in ``K`` pieces, ``K - 1`` knot states as variables.
    continuity : float
        Largest defect (state units) of a point the judge may take as a joined trajectory.
    """

    segments: int = 2
    continuity: float = 1e-6

    name: ClassVar[str] = "ipopt-ms"

    def __post_init__(self):
        super().__post_init__()
        if int(self.segments) != self.segments or self.segments < 2:
            raise ParameterError("segments", self.segments, "a whole number ≥ 2")
        if not (self.continuity > 0):
            raise ParameterError("continuity", self.continuity, "a positive defect (state units)")

    def fingerprint(self) -> dict:
        return {**super().fingerprint(), "segments": int(self.segments), "continuity": float(self.continuity)}

    def _model(self, problem):
        return multiple_shooting_model(problem.simulator, problem.symmetric, horizon_for(problem), self.segments, self.mode)

    def _pass(self, problem, model, x, n_steps, recorder, callback, fallback):
        i_T = problem.names.index("uT")
        evaluator = _Evaluator(model, problem, n_steps, float(x[i_T]), self.smoothing, recorder, callback, fallback, self.continuity)
        try:  # the knots' first guess: the start vector's rollout (a joined trajectory)
            states = problem.simulate(x).states
        except Exception:  # noqa: BLE001 - a diverging start: the restart state at every knot
            states = _numpy.repeat(problem.x0[None, :], n_steps + 1, axis=0)
        bounds = segment_bounds(n_steps, self.segments)
        w0 = _numpy.concatenate([x] + [states[min(b, len(states) - 1)] for b in bounds[1:-1]])
        n_x = problem.simulator.n_x
        lower = _numpy.concatenate([problem.lower, _numpy.full(n_x * (self.segments - 1), -_numpy.inf)])
        upper = _numpy.concatenate([problem.upper, _numpy.full(n_x * (self.segments - 1), _numpy.inf)])
        cached = _Cached(evaluator)
        f = _Value("ms_E", model.n_w, evaluator.value, cached.gradient)
        sparsity = model.jacobian.function.sparsity_out(1)
        g = _Constraints("ms_g", evaluator, model.n_w, n_x * (self.segments - 1), sparsity)
        w_end, status, its = _solve(f, w0, lower, upper, self.iterations, self.tolerance, self.memory, self.ipopt_options, g=g)
        candidates = [] if w_end is None else [w_end[: model.d]]
        if evaluator.best_x is not None:
            candidates.append(evaluator.best_x)
        return candidates, status, its, {"jacobian_evaluations": evaluator.jacobians}
