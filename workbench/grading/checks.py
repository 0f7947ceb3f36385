"""Small helpers for the assignments' otter tests.

The tests of ``lessons/assignments/`` import these inside their test
functions. They make a test accept any correct form of an answer: a function
written for numpy arrays or for floats only, returning a float, a numpy
scalar or an array.
"""

from __future__ import annotations

import contextlib

import numpy

from workbench.grading.kernel import GradingTimeout

__all__ = ["defined", "evaluate", "first_mismatch", "using_reference"]


def defined(func, name: str, signature: str) -> None:
    """Fail with a message that teaches when ``func`` is missing or not the student's own.

    ``func`` is what the notebook holds under ``name`` (otter passes ``None``
    for a name the notebook never defined).
    """
    assert func is not None, f"{name} is not defined: run the cell with def {signature} (and the cells above it)"
    assert callable(func), f"{name} must be a function, def {signature}, not a {type(func).__name__}"
    assert not getattr(func, "__module__", "").startswith("workbench."), (
        f"{name} is the workbench's own ({func.__module__}.{name}): write your own in numpy, "
        "the workbench is the reference the grader compares with"
    )


def evaluate(func, *args):
    """``func(*args)`` as a float array, for a ``func`` written for arrays or for floats only.

    First calls ``func`` once with the arguments as given; if that raises or
    gives the wrong shape, calls it once per element of the broadcast
    arguments (as floats). An error of the per-element calls propagates, so
    the test shows the student's own error.
    """
    arrays = [numpy.asarray(a, dtype=float) for a in args]
    shape = numpy.broadcast_shapes(*(a.shape for a in arrays))
    try:
        out = numpy.asarray(func(*args), dtype=float)
        if out.shape == shape or (out.size == 1 and not shape):
            return out.reshape(shape)
    except GradingTimeout:
        raise  # a time limit is not a reason to try again element by element
    except Exception:
        pass
    flat = [numpy.broadcast_to(a, shape).ravel() for a in arrays]
    values = [float(numpy.asarray(func(*(float(f[i]) for f in flat)), dtype=float).squeeze()) for i in range(flat[0].size if flat else 1)]
    return numpy.array(values, dtype=float).reshape(shape)


def first_mismatch(got, expected, atol: float = 1e-9, rtol: float = 1e-7):
    """Index of the first entry where ``got`` and ``expected`` differ (NaN differs), or ``None``."""
    got = numpy.asarray(got, dtype=float)
    expected = numpy.broadcast_to(numpy.asarray(expected, dtype=float), got.shape)
    bad = ~numpy.isclose(got, expected, atol=atol, rtol=rtol)
    if not bad.any():
        return None
    return tuple(int(i) for i in numpy.argwhere(bad)[0])


@contextlib.contextmanager
def using_reference(env: dict, **functions):
    """Inside the block, the notebook's ``env`` holds the given functions under those names.

    A question that builds on earlier ones is graded on its own this way: a
    student function looks up ``angle_of_attack`` (say) in the notebook when
    it runs, so with ``using_reference(env, angle_of_attack=aero.angle_of_attack)``
    it uses the workbench's, and a mistake in the earlier question does not
    cost points twice. The student's own functions are put back afterwards.
    """
    missing = object()
    saved = {name: env.get(name, missing) for name in functions}
    env.update(functions)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is missing:
                env.pop(name, None)
            else:
                env[name] = value
