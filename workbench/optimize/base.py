"""The optimizer seam: what the synthesis loop (§6) asks of an optimizer for one wingbeat, and what it gets back.

§5.2 anneals each wingbeat's parameters; the workbench also offers
gradient-based optimizers on the same problem (CasADi and IPOPT). Every
optimizer takes a :class:`workbench.synthesis.BeatProblem` — the bird's
state at the restart, the previous beat it blends out of, the merging path,
the parameter bounds, the start vector — and returns an
:class:`OptimizerResult`: the best vector, its **exact** E and terms (the six
terms of §5.1 on the numpy rollout, whatever the optimizer minimized
internally), and a generic :class:`OptimizerHistory` (per evaluation: E, wall
time, kind). Results files and checkpoints store it, so optimizers can be
compared on the same beats (``workbench compare``).
"""

from __future__ import annotations

import dataclasses
import time
from types import MappingProxyType
from typing import Callable, Mapping, Protocol, runtime_checkable

import casadi as _ca
import numpy as _numpy

from workbench.errors import ParameterError

__all__ = ["KINDS", "OptimizerHistory", "OptimizerResult", "Optimizer", "HistoryRecorder", "IterationCallback"]

#: What an evaluation computed: E alone, or E and its gradient.
KINDS = ("value", "gradient")


@dataclasses.dataclass(frozen=True)
class OptimizerHistory:
    """Every evaluation of one beat's optimization, in order (row ``k`` is evaluation ``k``).

    Attributes
    ----------
    values : ndarray (n,)
        E of each evaluation (what the optimizer saw: the exact E for
        annealing; for a gradient method the value of its own, possibly
        smoothed, objective; ``inf`` for a diverged rollout).
    wall_times : ndarray (n,)
        Seconds since the optimization started, when the evaluation was done.
    kinds : ndarray (n,) of str
        ``"value"`` or ``"gradient"`` (:data:`KINDS`).
    extras : Mapping[str, ndarray]
        Per-evaluation arrays of one optimizer (annealing: ``candidates``,
        ``terms``, ``accepted``, ``temperatures``, ``indices``).
    """

    values: _numpy.ndarray
    wall_times: _numpy.ndarray
    kinds: _numpy.ndarray
    extras: Mapping[str, _numpy.ndarray] = dataclasses.field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self):
        n = len(self.values)
        if len(self.wall_times) != n or len(self.kinds) != n:
            raise ParameterError("history", (n, len(self.wall_times), len(self.kinds)), "values, wall_times and kinds of one length")
        bad = set(map(str, self.kinds)) - set(KINDS)
        if bad:
            raise ParameterError("history.kinds", sorted(bad), f"each one of {KINDS}")
        object.__setattr__(self, "extras", MappingProxyType(dict(self.extras)))

    def __len__(self) -> int:
        return len(self.values)

    @property
    def gradient_evaluations(self) -> int:
        return int(_numpy.sum(_numpy.asarray(self.kinds) == "gradient"))

    @property
    def best(self) -> _numpy.ndarray:
        """The best E so far after each evaluation."""
        v = _numpy.asarray(self.values, dtype=float)
        return _numpy.minimum.accumulate(_numpy.where(_numpy.isnan(v), _numpy.inf, v)) if v.size else v


@dataclasses.dataclass(frozen=True)
class OptimizerResult:
    """What an optimizer returns for one beat.

    ``x`` is judged on the exact E of §5.1 (:meth:`BeatProblem.objective`):
    ``value`` and ``terms`` are that E and its six terms, never a smoothed
    stand-in. An optimizer returns the best vector it judged, so ``value <=
    value_start``.
    """

    optimizer: str  #: the optimizer's name ("anneal", "ipopt", "hybrid", ...)
    x: _numpy.ndarray  #: the chosen vector (the problem's parameter order)
    value: float  #: its exact E
    terms: _numpy.ndarray  #: (6,) its exact E_p ... E_f
    value_start: float  #: the exact E of the start vector
    history: OptimizerHistory
    evaluations: int  #: objective evaluations (speculative ones included)
    status: str = "ok"  #: "ok", or what went wrong ("failed: ...", "iteration limit", ...)
    message: str = ""
    extras: Mapping[str, object] = dataclasses.field(default_factory=lambda: MappingProxyType({}))  #: scalars (e.g. the initial temperature)

    @property
    def gradient_evaluations(self) -> int:
        return self.history.gradient_evaluations

    @property
    def failed(self) -> bool:
        return self.status.startswith("failed")


@runtime_checkable
class Optimizer(Protocol):
    """One wingbeat's optimizer: ``optimize(problem, seed=..., callback=...) -> OptimizerResult``.

    ``seed`` (a :class:`numpy.random.SeedSequence`) for the stochastic ones;
    the same problem and seed must give the same result, bit for bit (the
    synthesis resumes from checkpoints). ``callback(k, value, best)`` after
    evaluation ``k`` (progress bars). ``name`` is how files and the command
    line call it; ``fingerprint()`` the options that change the result.
    """

    name: str

    def optimize(self, problem, *, seed=None, callback: Callable | None = None) -> OptimizerResult: ...

    def fingerprint(self) -> dict: ...


class HistoryRecorder:
    """Collects an :class:`OptimizerHistory` as evaluations happen (wall time from its creation)."""

    def __init__(self):
        self.started = time.perf_counter()
        self.values: list[float] = []
        self.wall_times: list[float] = []
        self.kinds: list[str] = []

    def record(self, value: float, kind: str = "value") -> None:
        self.values.append(float(value))
        self.wall_times.append(time.perf_counter() - self.started)
        self.kinds.append(kind)

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def history(self, **extras) -> OptimizerHistory:
        return OptimizerHistory(_numpy.array(self.values, dtype=float), _numpy.array(self.wall_times, dtype=float), _numpy.array(self.kinds, dtype=str), extras)


class IterationCallback(_ca.Callback):
    """An IPOPT ``iteration_callback`` (CasADi ``nlpsol``): :meth:`on_iteration` gets each iterate ``x``, objective ``f`` and constraints ``g``.

    Subclasses set their own attributes before calling ``__init__`` (it
    constructs the Callback) and keep the object alive until the solve
    returns: CasADi holds Callbacks by reference.
    """

    def __init__(self, name: str, n_x: int, n_g: int):
        _ca.Callback.__init__(self)
        self.n_x, self.n_g = int(n_x), int(n_g)
        self.construct(name, {})

    def get_n_in(self):
        return _ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return _ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        sizes = {"f": 1, "x": self.n_x, "lam_x": self.n_x, "g": self.n_g, "lam_g": self.n_g}
        name = _ca.nlpsol_out(i)
        return _ca.Sparsity.dense(sizes[name], 1) if name in sizes else _ca.Sparsity(0, 0)

    def eval(self, arg):
        self.on_iteration(arg[0], float(arg[1]), arg[2])
        return [0]

    def on_iteration(self, x, f: float, g) -> None:
        raise NotImplementedError
