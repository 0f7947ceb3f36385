"""One equation set, two evaluators: a thin numpy/CasADi shim.

Physics modules write ``from workbench import np`` and use it like numpy.
Everything numpy has is re-exported unchanged; the few functions below are
overridden so that, given a CasADi value (``SX``, ``MX`` or ``DM``), they
build the CasADi expression instead. The same source line then evaluates on
Python floats, numpy arrays (vectorized, broadcasting) and CasADi symbols,
and gives the same numbers (DESIGN.md, "One equation set, two evaluators").

Conventions
-----------
* Scalars and arrays broadcast as in numpy. CasADi matrices are 2-D; CasADi
  broadcasts a column against a matrix of the same height, which is all the
  physics needs.
* 3-vectors live on the **last** axis: numpy shape ``(..., 3)``, CasADi
  shape ``(N, 3)`` (one row per vector). ``components`` and ``vector`` split
  and assemble them; ``dot``, ``cross`` and ``norm`` work row-wise.
* Branches on values go through ``where`` (CasADi ``if_else``), never a
  Python ``if``, so that traced graphs stay correct for every input.
"""

from __future__ import annotations

import builtins as _builtins

import casadi as _ca
import numpy as _np
from numpy import *  # noqa: F401,F403  (re-export: ``np.pi``, ``np.linspace`` ...)

__all__ = [name for name in dir(_np) if not name.startswith("_")]

_CASADI_TYPES = (_ca.SX, _ca.MX, _ca.DM)


def is_casadi(*values) -> bool:
    """True if any argument is a CasADi value (SX, MX or DM)."""
    return _builtins.any(isinstance(v, _CASADI_TYPES) for v in values)


def is_symbolic(*values) -> bool:
    """True if any argument is a CasADi symbol (SX or MX), not a number."""
    return _builtins.any(isinstance(v, (_ca.SX, _ca.MX)) for v in values)


def _unary(np_fn, ca_fn):
    def fn(x):
        return ca_fn(x) if is_casadi(x) else np_fn(x)

    fn.__name__ = np_fn.__name__
    fn.__doc__ = f"``numpy.{np_fn.__name__}``, or CasADi's equivalent on CasADi input."
    return fn


sin = _unary(_np.sin, _ca.sin)
cos = _unary(_np.cos, _ca.cos)
tan = _unary(_np.tan, _ca.tan)
arcsin = _unary(_np.arcsin, _ca.asin)
arccos = _unary(_np.arccos, _ca.acos)
arctan = _unary(_np.arctan, _ca.atan)
tanh = _unary(_np.tanh, _ca.tanh)
sqrt = _unary(_np.sqrt, _ca.sqrt)
exp = _unary(_np.exp, _ca.exp)
log = _unary(_np.log, _ca.log)
abs = _unary(_np.abs, _ca.fabs)  # noqa: A001
fabs = abs
floor = _unary(_np.floor, _ca.floor)
sign = _unary(_np.sign, _ca.sign)


def total(x):
    """Sum of all entries: a float for numpy input, a CasADi ``(1, 1)`` for CasADi input."""
    if is_casadi(x):
        return _ca.sum1(_ca.sum2(x))
    return _np.sum(x)


def arctan2(y, x):
    """Four-quadrant arctangent; ``arctan2(0, 0) == 0`` on both evaluators."""
    if is_casadi(y, x):
        return _ca.atan2(y, x)
    return _np.arctan2(y, x)


def where(condition, if_true, if_false):
    """``numpy.where``, or CasADi ``if_else`` (both branches are evaluated)."""
    if is_casadi(condition, if_true, if_false):
        return _ca.if_else(condition, if_true, if_false)
    return _np.where(condition, if_true, if_false)


def maximum(a, b):
    """Element-wise maximum (``fmax`` on CasADi input)."""
    if is_casadi(a, b):
        return _ca.fmax(a, b)
    return _np.maximum(a, b)


def minimum(a, b):
    """Element-wise minimum (``fmin`` on CasADi input)."""
    if is_casadi(a, b):
        return _ca.fmin(a, b)
    return _np.minimum(a, b)


def clip(x, lo, hi):
    """Element-wise clamp of ``x`` into ``[lo, hi]``."""
    return minimum(maximum(x, lo), hi)


def mod(x, period):
    """``x`` wrapped into ``[0, period)`` (Python/numpy sign convention).

    CasADi's ``fmod`` keeps the sign of ``x``; shifting by one period makes it
    agree with numpy for negative ``x``.
    """
    if is_casadi(x, period):
        r = _ca.fmod(x, period)
        return _ca.if_else(r < 0, r + period, r)
    return _np.mod(x, period)


# --- 3-vectors on the last axis ------------------------------------------------


def components(v):
    """Split vectors ``(..., 3)`` (CasADi ``(N, 3)``) into their x, y, z parts."""
    if is_casadi(v):
        if v.shape[1] != 3 and v.shape[0] == 3:
            v = v.T  # a single column 3-vector
        if v.shape[1] != 3:
            raise ValueError(f"expected CasADi vectors of shape (N, 3), got {v.shape}")
        return v[:, 0], v[:, 1], v[:, 2]
    v = _np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"expected vectors of shape (..., 3), got {v.shape}")
    return v[..., 0], v[..., 1], v[..., 2]


def vector(x, y, z):
    """Assemble x, y, z parts into vectors ``(..., 3)`` (CasADi ``(N, 3)``)."""
    if is_casadi(x, y, z):
        cols = [p if is_casadi(p) else _ca.DM(_np.atleast_1d(_np.asarray(p, dtype=float))) for p in (x, y, z)]
        n = _builtins.max(c.shape[0] for c in cols)
        cols = [_ca.repmat(c, n, 1) if c.shape[0] == 1 else c for c in cols]
        return _ca.horzcat(*cols)
    x, y, z = _np.broadcast_arrays(x, y, z)
    return _np.stack([x, y, z], axis=-1)


def dot(a, b):
    """Row-wise dot product of vectors ``(..., 3)``; shape ``(...)`` (CasADi ``(N, 1)``)."""
    ax, ay, az = components(a)
    bx, by, bz = components(b)
    return ax * bx + ay * by + az * bz


def cross(a, b):
    """Row-wise cross product of vectors ``(..., 3)``."""
    ax, ay, az = components(a)
    bx, by, bz = components(b)
    return vector(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)


def norm(v):
    """Row-wise Euclidean length of vectors ``(..., 3)``."""
    return sqrt(dot(v, v))


def safe_sqrt(x, tiny=1e-300):
    """``sqrt(x)`` that returns 0 for ``x <= tiny`` and keeps derivatives finite.

    The argument of the square root is replaced by 1 where it is (nearly)
    zero, so neither branch of the ``where`` can produce NaN or an infinite
    derivative in a CasADi graph.
    """
    positive = x > tiny
    return where(positive, sqrt(where(positive, x, 1.0)), 0.0)


def safe_normalize(v, tiny=1e-300):
    """Unit vectors along ``v`` and their lengths; zero vectors stay zero, never NaN.

    Returns ``(unit, length)`` with ``unit`` shaped like ``v`` and ``length``
    shaped like ``dot(v, v)``.
    """
    length2 = dot(v, v)
    positive = length2 > tiny
    length = where(positive, sqrt(where(positive, length2, 1.0)), 0.0)
    inv = where(positive, 1.0 / where(positive, length, 1.0), 0.0)
    x, y, z = components(v)
    return vector(x * inv, y * inv, z * inv), length


def scale(s, v):
    """Each vector of ``v`` (``(..., 3)``) times the matching scalar of ``s``."""
    x, y, z = components(v)
    return vector(s * x, s * y, s * z)


# --- reductions and reshapes with one meaning on both evaluators --------------------
# numpy arrays keep their shapes; on CasADi a 1-D series (over time) is a column
# (n, 1) and a stack of vectors a matrix with one vector per row. On numpy input
# each function is exactly the numpy operation it names, so code written with them
# gives numpy results unchanged to the bit (the objective of §5.1 relies on it).


def scalar(x):
    """``float(x)`` for numpy input; a CasADi value unchanged."""
    return x if is_casadi(x) else float(x)


def inner_product(a, b):
    """Inner product of two 1-D vectors: ``a @ b`` (numpy), ``dot`` of the CasADi columns."""
    if is_casadi(a, b):
        return _ca.dot(_ca.vec(a), _ca.vec(b))
    return a @ b


def row_norm(x, keepdims=False):
    """Euclidean length along the last axis: ``numpy.linalg.norm(x, axis=-1)``; CasADi: of each row."""
    if is_casadi(x):
        return _ca.sqrt(_ca.sum2(x * x))
    return _np.linalg.norm(x, axis=-1, keepdims=keepdims)


def row_sum(x):
    """Sum along the last axis: ``numpy.sum(x, axis=-1)``; CasADi: of each row (``sum2``)."""
    if is_casadi(x):
        return _ca.sum2(x)
    return _np.sum(x, axis=-1)


def column_sum(x):
    """Sum along the first axis (over time): ``x.sum(axis=0)``; CasADi: of each column (``sum1``)."""
    if is_casadi(x):
        return _ca.sum1(x)
    return x.sum(axis=0)


def column_max(x):
    """Largest entry along the first axis (over time): ``x.max(axis=0)``; CasADi: ``mmax`` of each column."""
    if is_casadi(x):
        return _ca.horzcat(*[_ca.mmax(x[:, j]) for j in range(x.shape[1])])
    return x.max(axis=0)


def take_last(x, index):
    """``x[..., index]`` (numpy); ``x[:, index]`` of a CasADi matrix (one vector per row)."""
    if is_casadi(x):
        return x[:, index]
    return x[..., index]


def as_column(x):
    """A 1-D numpy series as ``x[:, None]`` (to broadcast against ``(n, J)``); a CasADi column unchanged."""
    return x if is_casadi(x) else x[:, None]


def join_series(parts):
    """Series joined along the first axis: ``numpy.concatenate`` (scalars as 1-entry arrays), CasADi ``vertcat``."""
    if is_casadi(*parts):
        return _ca.vertcat(*parts)
    return _np.concatenate([_np.atleast_1d(p) for p in parts])


def join_columns(parts):
    """Columns side by side: CasADi ``horzcat``; numpy entries (scalars or 1-D) joined into one 1-D array."""
    if is_casadi(*parts):
        return _ca.horzcat(*parts)
    return _np.concatenate([_np.atleast_1d(p) for p in parts])
