"""Optimizers of one wingbeat (§5.2 and beyond): one protocol, several methods, compared on the same beats.

The synthesis loop (§6, :mod:`workbench.synthesis`) asks an optimizer for
each beat (:class:`~workbench.optimize.base.Optimizer`). :func:`make_optimizer`
builds one by name, :data:`OPTIMIZERS` lists the names:

``"anneal"``
    The paper's simulated annealing (§5.2, :class:`~workbench.optimize.annealing.Annealing`).
``"ipopt"``
    IPOPT on the beat's E with exact gradients: single shooting through the
    compiled rollout, reverse-mode AD, L-BFGS (:class:`~workbench.optimize.ipopt.Ipopt`,
    the model in :mod:`workbench.optimize.shooting`).
``"ipopt-ms"``
    The same by multiple shooting: knot states as variables, continuity
    constraints (:class:`~workbench.optimize.multiple_shooting.IpoptMultipleShooting`).
``"hybrid"``
    A short annealing for a start, IPOPT to polish (:class:`~workbench.optimize.hybrid.Hybrid`).

Every optimizer is judged on the exact E of §5.1 (the numpy rollout), and
returns a result never worse than its start. The gradient-based ones may
fail (``status`` ``"failed: ..."``); the loop then anneals the beat.
"""

from __future__ import annotations

import difflib

from workbench.errors import ParameterError
from workbench.optimize.annealing import Annealing
from workbench.optimize.base import KINDS, HistoryRecorder, Optimizer, OptimizerHistory, OptimizerResult
from workbench.optimize.hybrid import Hybrid
from workbench.optimize.ipopt import Ipopt
from workbench.optimize.multiple_shooting import IpoptMultipleShooting

__all__ = [
    "OPTIMIZERS",
    "make_optimizer",
    "Annealing",
    "Ipopt",
    "IpoptMultipleShooting",
    "Hybrid",
    "Optimizer",
    "OptimizerHistory",
    "OptimizerResult",
    "HistoryRecorder",
    "KINDS",
]


def _registry() -> dict:
    return {"anneal": Annealing, "ipopt": Ipopt, "ipopt-ms": IpoptMultipleShooting, "hybrid": Hybrid}


#: The optimizers by name, as ``workbench fly --optimizer`` and results files call them.
OPTIMIZERS = tuple(_registry())


def make_optimizer(name: str, **options):
    """The optimizer called ``name`` (one of :data:`OPTIMIZERS`) with its options (e.g. ``iterations=1000``).

    Raises :class:`ParameterError` naming the unknown optimizer or option.
    """
    registry = _registry()
    if name not in registry:
        close = difflib.get_close_matches(str(name), list(registry), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ParameterError("optimizer", name, f"one of {', '.join(registry)}{hint}")
    cls = registry[name]
    try:
        return cls(**options)
    except TypeError as e:
        raise ParameterError(f"{name} options", sorted(options), f"options of {cls.__name__} ({e})") from None
