"""Simulated annealing (§5.2) as an :class:`~workbench.optimize.base.Optimizer` of one wingbeat.

The algorithm is :func:`workbench.anneal.anneal` (the paper's: one random
parameter moved per iteration, Metropolis acceptance, geometric cooling);
this adapter runs it on a :class:`workbench.synthesis.BeatProblem` and
returns the generic result, keeping annealing's own history (candidates,
terms, acceptance, temperature, the parameter moved) as extras.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, ClassVar

import numpy as _numpy

from workbench.anneal import ITERATIONS, STEP, TEMPERATURE_SCALE, anneal
from workbench.errors import ParameterError
from workbench.optimize.base import HistoryRecorder, OptimizerResult

__all__ = ["Annealing"]


@dataclasses.dataclass(frozen=True)
class Annealing:
    """The paper's optimizer (§5.2) for one beat; ``workers`` candidates at once (same result for any number)."""

    iterations: int = ITERATIONS
    step: float = STEP
    temperature_scale: float = TEMPERATURE_SCALE
    workers: int = 2

    name: ClassVar[str] = "anneal"

    def __post_init__(self):
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ParameterError("iterations", self.iterations, "a whole number ≥ 0")
        if int(self.workers) != self.workers or self.workers < 1:
            raise ParameterError("workers", self.workers, "a whole number ≥ 1")

    @property
    def budget(self) -> int:
        """Evaluations a beat takes (for progress bars)."""
        return int(self.iterations)

    def fingerprint(self) -> dict:
        """The options that change the result (``workers`` does not)."""
        return {"optimizer": self.name, "iterations": int(self.iterations), "step": float(self.step), "temperature_scale": float(self.temperature_scale)}

    def optimize(self, problem, *, seed=None, callback: Callable | None = None, x_start=None) -> OptimizerResult:
        """Anneal ``problem`` from ``x_start`` (default ``problem.x_start``) within its bounds.

        When E is infinite at the start (the previous beat diverges from the
        bird's state), annealing starts at the bird's default beat instead
        (:meth:`BeatProblem.default_start`); when that diverges too, the
        result is ``"failed: every start diverges"`` with E infinite.
        """
        recorder = HistoryRecorder()

        def on_iteration(j, candidate, value, accepted, temperature, best):
            recorder.record(value)
            if callback is not None:
                callback(j, value, best)

        x0 = problem.x_start if x_start is None else x_start
        start = problem.objective(x0)
        evaluated = 1
        if not math.isfinite(start[0]):  # the start diverges from here: begin at the bird's default beat
            x0 = problem.default_start()
            start, evaluated = problem.objective(x0), 2
            if not math.isfinite(start[0]):
                return OptimizerResult(self.name, x0, math.inf, _numpy.asarray(start[1], dtype=float), math.inf, recorder.history(), evaluated, "failed: every start diverges")
        r = anneal(
            problem.objective,
            x0,
            problem.lower,
            problem.upper,
            iterations=self.iterations,
            seed=seed,
            temperature_scale=self.temperature_scale,
            step=self.step,
            workers=self.workers,
            callback=on_iteration,
            start=start,
        )
        h = r.history
        history = recorder.history(candidates=h.candidates, terms=h.terms, accepted=h.accepted, temperatures=h.temperatures, indices=h.indices)
        extras = {"initial_temperature": r.initial_temperature, "acceptance_rate": h.acceptance_rate}
        return OptimizerResult(self.name, r.x, r.value, r.terms, r.value_start, history, r.evaluations + evaluated, extras=extras)
