"""Simulated annealing of one wingbeat's parameters (§5.2).

The paper's optimizer (Kirkpatrick et al. 1983): each iteration picks one
parameter of ``u`` at random, offsets it by a random amount, simulates, and
accepts or rejects the new beat by the Metropolis rule; 1000 iterations per
wingbeat; geometric cooling, the temperature times 0.9 every 100 iterations.

Choices the paper leaves open, made here and exposed as arguments:

* the offset is uniform in ``±step`` times the parameter's range
  (``step = 0.1``), and the result is clipped to the bounds;
* the initial temperature is ``temperature_scale`` (0.001) times the
  starting objective unless given: it makes the first uphill moves of a few
  percent of E likely and scales with the path's difficulty (E's size
  differs by orders of magnitude between a beat on the path and one far off);
* the best point visited is returned (the argmin of §6), not the last one;
* a candidate whose objective is not finite (a diverged simulation) is rejected.

Determinism: every iteration draws its three random numbers (which
parameter, the offset, the Metropolis uniform) from one seeded
``numpy.random.Generator`` in a fixed order, whether or not the move is
accepted. So the same seed gives bit-identical results, and so the
**speculative parallel variant** (``workers > 1``) is exact: it evaluates the
next ``workers`` candidates at once, each from the current point (as if the
ones before it were rejected, the common case at low temperature), keeps them
up to and including the first accepted one, and discards the rest. The
sequence of accepted points, and the result, are those of ``workers=1``; the
speed-up is at most ``1 + (1 - acceptance rate)`` on two cores, less the part
of each evaluation that runs Python and holds the GIL (the measured figures
are in the README and ``benchmarks/synthesis.py``). Threads suffice: the
synthesis's objective (:meth:`workbench.synthesis.BeatProblem.objective`)
judges a candidate in one compiled call made through ``ctypes``, which
releases the GIL while it runs (:class:`workbench.compiled.NativeFunction`),
so no Python holding the GIL is left between the threads' candidates
(before, the Python objective and path look-ups were a third of each).

A candidate already judged from the current point is not judged again:
E is deterministic, so its value is known. That is a move clipped at a
bound its parameter already sits on (the candidate is the point itself,
and Metropolis's level move leaves the point where it was), or clipped to
the bound a rejected candidate was clipped to. The speculative batch skips
over such proposals, and a level move does not end it. The result is the
one that judges every proposal, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as _numpy

from workbench.errors import ParameterError

__all__ = [
    "ITERATIONS",
    "COOLING_FACTOR",
    "COOLING_EVERY",
    "STEP",
    "TEMPERATURE_SCALE",
    "temperature",
    "metropolis_accept",
    "propose",
    "AnnealHistory",
    "AnnealResult",
    "anneal",
]

#: Iterations per wingbeat (§5.2).
ITERATIONS = 1000
#: The temperature is multiplied by this ("reduced by 10 %") ...
COOLING_FACTOR = 0.9
#: ... every this many iterations (§5.2).
COOLING_EVERY = 100
#: Offsets are uniform in ±STEP times the parameter's range (a choice: the paper gives none).
STEP = 0.1
#: Default initial temperature as a fraction of the starting objective (a choice: the paper gives none).
TEMPERATURE_SCALE = 0.001


def temperature(iteration, initial, factor=COOLING_FACTOR, every=COOLING_EVERY):
    """The geometric cooling schedule: ``T_k = T_0 · factor^⌊k / every⌋`` (§5.2).

    ``iteration`` counts from 0; iterations 0 ... every-1 run at ``T_0``.
    """
    if every < 1 or int(every) != every:
        raise ParameterError("every", every, "a positive whole number of iterations")
    if not (0.0 < factor <= 1.0):
        raise ParameterError("factor", factor, "a cooling factor in (0, 1]")
    if initial < 0:
        raise ParameterError("initial", initial, "a temperature ≥ 0")
    k = _numpy.asarray(iteration)
    if _numpy.any(k < 0):
        raise ParameterError("iteration", iteration, "iterations counted from 0")
    out = initial * factor ** (k // int(every))
    return float(out) if out.ndim == 0 else out


def metropolis_accept(delta, temperature, uniform) -> bool:
    """Metropolis's rule: accept a change ``delta = E_new - E_current`` if it is downhill, or with probability ``exp(-delta / T)``.

    ``uniform`` is a number drawn uniformly in [0, 1). At ``T = 0`` only
    downhill (or level) moves pass; a non-finite ``delta`` (NaN, +inf: a
    diverged candidate) never does.
    """
    delta = float(delta)
    if math.isnan(delta):
        return False
    if delta <= 0.0:
        return True
    if temperature <= 0.0 or math.isinf(delta):
        return False
    return bool(uniform < math.exp(-delta / temperature))


def propose(x, index, offset, lower, upper):
    """The candidate: ``x`` with entry ``index`` moved by ``offset``, clipped to ``[lower, upper]``."""
    y = _numpy.array(x, dtype=float, copy=True)
    y[index] = min(max(y[index] + offset, lower[index]), upper[index])
    return y


@dataclasses.dataclass(frozen=True)
class AnnealHistory:
    """Every iteration of a run, for plots (row ``k`` is iteration ``k``).

    ``candidates`` (n, d) the proposed parameters; ``values`` (n,) their
    objective; ``terms`` (n, m) its terms (empty columns if the objective gives
    none); ``accepted`` (n,) bool; ``temperatures`` (n,); ``indices`` (n,) the
    parameter moved; ``current`` (n,) the objective of the current point after
    the iteration; ``best`` (n,) the best so far.
    """

    candidates: _numpy.ndarray
    values: _numpy.ndarray
    terms: _numpy.ndarray
    accepted: _numpy.ndarray
    temperatures: _numpy.ndarray
    indices: _numpy.ndarray
    current: _numpy.ndarray
    best: _numpy.ndarray

    @property
    def acceptance_rate(self) -> float:
        return float(self.accepted.mean()) if self.accepted.size else 0.0


@dataclasses.dataclass(frozen=True)
class AnnealResult:
    """The outcome of :func:`anneal`."""

    x: _numpy.ndarray  #: the best parameters visited
    value: float  #: their objective
    terms: _numpy.ndarray  #: their objective's terms
    x_start: _numpy.ndarray
    value_start: float
    terms_start: _numpy.ndarray
    initial_temperature: float
    history: AnnealHistory
    evaluations: int  #: objective calls, speculative ones included (a candidate already judged from the same point is not judged again)


def _next_proposals(x, k, workers, picks, offsets, lower, upper, judged):
    """Iterations ``k, k+1, ...`` proposed from ``x``, up to ``workers`` new ones to judge.

    Returns the iterations, their proposals, and the new proposals to judge
    by their bytes (each once). ``judged`` maps the bytes of the candidates
    already judged from ``x`` (``x`` itself among them) to their ``(E,
    terms)``: a proposal found there is not judged again (E is
    deterministic). That is a move clipped at a bound its parameter already
    sits on (the proposal is ``x``), or clipped to the bound a rejected
    candidate was clipped to.
    """
    batch, proposals, judge = [], [], {}
    for j in range(k, picks.size):
        if len(judge) == workers:
            break
        y = propose(x, picks[j], offsets[j], lower, upper)
        key = y.tobytes()
        if key not in judged:
            judge.setdefault(key, y)
        batch.append(j)
        proposals.append(y)
    return batch, proposals, judge


def _split(result):
    """An objective's return: a number, or ``(number, terms)``."""
    if isinstance(result, tuple):
        value, terms = result
        return float(value), _numpy.asarray(terms, dtype=float).reshape(-1)
    return float(result), _numpy.zeros(0)


def anneal(
    objective: Callable,
    x0,
    lower,
    upper,
    *,
    iterations: int = ITERATIONS,
    seed=0,
    initial_temperature: float | None = None,
    temperature_scale: float = TEMPERATURE_SCALE,
    step: float = STEP,
    factor: float = COOLING_FACTOR,
    every: int = COOLING_EVERY,
    free=None,
    workers: int = 1,
    callback: Callable | None = None,
    start=None,
) -> AnnealResult:
    """Minimize ``objective`` from ``x0`` by simulated annealing (§5.2).

    Parameters
    ----------
    objective : callable
        ``objective(x) -> E`` or ``-> (E, terms)``; must be deterministic (and
        thread-safe when ``workers > 1``). Non-finite E rejects the candidate.
    x0, lower, upper : (d,)
        Start and bounds.
    iterations : int
        Default 1000 (§5.2).
    seed : int or numpy.random.SeedSequence
        Same seed, same result, bit for bit (also across ``workers``).
    initial_temperature : float, optional
        ``T_0``; default ``temperature_scale · E(x0)``.
    step : float
        Offsets are uniform in ``±step · (upper - lower)``.
    factor, every : float, int
        Cooling: ``T × factor`` every ``every`` iterations (0.9, 100).
    free : (d,) bool, optional
        Which parameters may move (default all with ``upper > lower``).
    workers : int
        Candidates evaluated at once (threads): the exact speculative variant
        of the module docstring. 1 is the paper's sequential loop.
    callback : callable, optional
        ``callback(k, candidate, value, accepted, temperature, best_value)``
        after each iteration ``k`` (for progress bars and live plots).
    start : (E, terms), optional
        The objective at ``x0`` if already known (saves one evaluation).
    """
    x0 = _numpy.asarray(x0, dtype=float).reshape(-1)
    lower = _numpy.asarray(lower, dtype=float).reshape(-1)
    upper = _numpy.asarray(upper, dtype=float).reshape(-1)
    d = x0.size
    if lower.shape != (d,) or upper.shape != (d,):
        raise ParameterError("bounds", (lower.shape, upper.shape), f"lower and upper of shape ({d},) like x0")
    if not (_numpy.all(lower <= upper) and _numpy.all(lower <= x0) and _numpy.all(x0 <= upper)):
        raise ParameterError("x0", x0.tolist(), "a start inside [lower, upper]")
    if int(iterations) != iterations or iterations < 0:
        raise ParameterError("iterations", iterations, "a whole number ≥ 0")
    if int(workers) != workers or workers < 1:
        raise ParameterError("workers", workers, "a whole number ≥ 1")
    if not (step > 0):
        raise ParameterError("step", step, "a positive fraction of each parameter's range")
    free = (upper > lower) if free is None else (_numpy.asarray(free, dtype=bool).reshape(-1) & (upper > lower))
    if free.shape != (d,) or not free.any():
        raise ParameterError("free", free, f"({d},) booleans, at least one parameter free with upper > lower")
    movable = _numpy.flatnonzero(free)
    span = upper - lower
    iterations, workers = int(iterations), int(workers)

    value0, terms0 = _split(objective(x0) if start is None else start)
    T0 = temperature_scale * abs(value0) if initial_temperature is None else float(initial_temperature)
    if not math.isfinite(T0) or T0 < 0:
        raise ParameterError("initial_temperature", T0, "a finite temperature ≥ 0 (is E(x0) finite?)")
    rng = _numpy.random.default_rng(seed)
    # All random numbers of a run, drawn up front in a fixed order: the run does not depend on acceptance.
    picks = movable[rng.integers(0, movable.size, size=iterations)] if iterations else _numpy.zeros(0, int)
    offsets = rng.uniform(-step, step, size=iterations) * span[picks] if iterations else _numpy.zeros(0)
    uniforms = rng.random(size=iterations)
    temps = temperature(_numpy.arange(iterations), T0, factor, every) if iterations else _numpy.zeros(0)

    n_terms = terms0.size
    cand = _numpy.empty((iterations, d))
    values = _numpy.empty(iterations)
    terms = _numpy.empty((iterations, n_terms))
    accepted = _numpy.zeros(iterations, dtype=bool)
    current_hist = _numpy.empty(iterations)
    best_hist = _numpy.empty(iterations)

    x, value = x0.copy(), value0
    best_x, best_value, best_terms = x0.copy(), value0, terms0
    judged = {x.tobytes(): (value0, terms0)}  # the candidates judged from the current point, by their bytes
    evaluations = 0 if start is not None else 1
    pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        k = 0
        while k < iterations:
            batch, proposals, judge = _next_proposals(x, k, workers, picks, offsets, lower, upper, judged)
            new = list(judge.values())
            if pool is None or len(new) == 1:
                results = [_split(objective(y)) for y in new]
            else:
                results = [_split(r) for r in pool.map(objective, new)]
            evaluations += len(new)
            for key, (v, tm) in zip(judge, results):
                if tm.size != n_terms:
                    raise ParameterError("objective", f"{tm.size} terms", f"{n_terms} terms every call, as at x0")
                judged[key] = (v, tm)
            x_key = x.tobytes()
            for j, y in zip(batch, proposals):
                key = y.tobytes()
                v, tm = judged[key]
                cand[j], values[j], terms[j] = y, v, tm
                ok = metropolis_accept(v - value, temps[j], uniforms[j])
                accepted[j] = ok
                moved = ok and key != x_key  # a level move to the point itself leaves it where it was
                if moved:
                    x, value = y, v
                    if v < best_value:
                        best_x, best_value, best_terms = y.copy(), v, tm
                current_hist[j], best_hist[j] = value, best_value
                if callback is not None:
                    callback(j, y, v, ok, temps[j], best_value)
                k = j + 1
                if moved:  # the later speculative candidates started from the old point: discard them
                    judged = {key: (v, tm)}
                    break
    finally:
        if pool is not None:
            pool.shutdown(wait=True)

    history = AnnealHistory(cand, values, terms, accepted, temps, picks, current_hist, best_hist)
    return AnnealResult(best_x, float(best_value), best_terms, x0, float(value0), terms0, float(T0), history, evaluations)
