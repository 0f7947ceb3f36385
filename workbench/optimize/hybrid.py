"""Annealing for a start, IPOPT to polish (§5.2, then beyond): ``"hybrid"``.

Simulated annealing (§5.2) explores without gradients and is not fooled by
E's kinks, but converges slowly; IPOPT with exact gradients
(:class:`workbench.optimize.ipopt.Ipopt`) converges fast to the nearest
local minimum. The hybrid anneals for a few iterations from the problem's
start, then runs IPOPT from annealing's best. Its history is both parts in
order (annealing's evaluations first; wall times from the start of the
beat; the annealing extras, such as ``candidates``, describe the first
part); its result is IPOPT's judged best, never worse than annealing's.
When IPOPT fails the annealed beat is kept, so the hybrid itself does not
fail.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable, ClassVar

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.optimize.annealing import Annealing
from workbench.optimize.base import HistoryRecorder, OptimizerHistory, OptimizerResult
from workbench.optimize.ipopt import Ipopt

__all__ = ["Hybrid"]


@dataclasses.dataclass(frozen=True)
class Hybrid:
    """``anneal_iterations`` of annealing (with ``annealing``'s step and temperature), then :class:`Ipopt` (its options here)."""

    annealing: Annealing | None = None
    anneal_iterations: int = 200
    iterations: int = 20
    sharpness: float | None = 20.0
    passes: int = 2
    ipopt_options: tuple = ()
    mode: str = "auto"

    name: ClassVar[str] = "hybrid"

    def __post_init__(self):
        if int(self.anneal_iterations) != self.anneal_iterations or self.anneal_iterations < 0:
            raise ParameterError("anneal_iterations", self.anneal_iterations, "a whole number ≥ 0")
        _ = self.ipopt  # checks the IPOPT options

    @property
    def anneal(self) -> Annealing:
        base = self.annealing if self.annealing is not None else Annealing()
        return dataclasses.replace(base, iterations=int(self.anneal_iterations))

    @property
    def ipopt(self) -> Ipopt:
        return Ipopt(iterations=self.iterations, sharpness=self.sharpness, passes=self.passes, ipopt_options=self.ipopt_options, mode=self.mode)

    @property
    def budget(self) -> int:
        return self.anneal.budget + self.ipopt.budget

    def fingerprint(self) -> dict:
        return {"optimizer": self.name, "anneal": self.anneal.fingerprint(), "ipopt": self.ipopt.fingerprint()}

    def optimize(self, problem, *, seed=None, callback: Callable | None = None) -> OptimizerResult:
        started = time.perf_counter()
        first = self.anneal.optimize(problem, seed=seed, callback=callback)
        done = len(first.history)
        recorder = HistoryRecorder()
        recorder.started = started  # one clock for both parts
        best_so_far = float(_numpy.min(first.history.values, initial=first.value))

        def polish_progress(k, value, best):
            if callback is not None:
                callback(done + k, value, min(best, best_so_far))

        second = self.ipopt.optimize(problem, x_start=first.x, callback=polish_progress, recorder=recorder)
        a, b = first.history, second.history
        history = OptimizerHistory(
            _numpy.concatenate([a.values, b.values]),
            _numpy.concatenate([a.wall_times, b.wall_times]),
            _numpy.concatenate([_numpy.asarray(a.kinds, dtype=str), _numpy.asarray(b.kinds, dtype=str)]),
            dict(a.extras),
        )
        extras = {**first.extras, **second.extras, "anneal_evaluations": len(a)}  # annealing's acceptance rate, IPOPT's status, ...
        if second.failed:  # IPOPT gave nothing: annealing's beat stands
            status = f"annealed only ({second.status})"
            x, value, terms = first.x, first.value, first.terms
        else:
            status = second.status
            x, value, terms = second.x, second.value, second.terms
        return OptimizerResult(self.name, x, value, terms, first.value_start, history, first.evaluations + second.evaluations, status, second.message, extras)
