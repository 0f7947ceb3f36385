"""Inside the student's sandbox: record what the tests asked of the notebook, as data.

The grading kernel (:mod:`workbench.grading.kernel`) runs each test case with
the notebook's values wrapped by :func:`record_test`: every student function
the test receives is replaced by a recorder that passes the call on and
writes down its arguments, its result (or the error it raised), the arrays
it changed in place and the calls it made back into functions the test gave
it (``callbacks``: which argument, with what). One JSON line per test case goes to the record file::

    {"test": "q1 - 1", "function": "test_g1_top_and_bottom",
     "params": {"g1": {"kind": "function", "module": "__main__", "qualname": "g1"}},
     "calls": [{"name": "g1", "key": "...", "returned": 0.8, "after": {}, "callbacks": []}, ...],
     "outcome": null | {"type": "AssertionError", "message": "..."}, "truncated": false}

The referee (:mod:`workbench.grading.referee`) replays these calls and runs
the tests again outside the sandbox; what the tests decide here, in the
student's process, is not used for the score. Nothing in this module is
trusted by the grader: a notebook may patch it, and then its record is only
wrong data, which costs the notebook the tests whose calls it does not match.
"""

from __future__ import annotations

import functools
import json

import numpy

from workbench.grading.values import encode, key_of

__all__ = ["MAX_CALLS", "Recorder", "record_test"]

#: Calls recorded per test case; past it the record says ``truncated`` and the replay of the rest fails.
MAX_CALLS = 50_000
#: Characters of an error's message kept.
MESSAGE_CHARS = 2000


def _error(err: BaseException) -> dict:
    return {"type": type(err).__name__[:100], "message": str(err)[:MESSAGE_CHARS]}


class Recorder:
    """The calls of one test case, collected as JSON-able data."""

    def __init__(self):
        self.calls: list[dict] = []
        self.truncated = False

    def _add(self, call: dict) -> None:
        if len(self.calls) < MAX_CALLS:
            self.calls.append(call)
        else:
            self.truncated = True

    def _callback(self, func, into: list, where: str):
        """A function the test passed to the student's function (argument ``where``): its calls are recorded."""

        @functools.wraps(func)
        def callback(*args, **kwargs):
            if len(into) < MAX_CALLS:
                into.append({"arg": where, "call": encode({"args": tuple(args), "kwargs": dict(kwargs)})})
            else:
                self.truncated = True
            return func(*args, **kwargs)

        return callback

    def wrap(self, name: str, func):
        """``func`` (the notebook's ``name``) with each call recorded."""

        @functools.wraps(func)
        def recorded(*args, **kwargs):
            key = key_of(args, kwargs)
            callbacks: list = []
            wrap_arg = lambda a, where: self._callback(a, callbacks, where) if callable(a) and not isinstance(a, type) else a
            call_args = [wrap_arg(a, str(i)) for i, a in enumerate(args)]
            call_kwargs = {k: wrap_arg(v, k) for k, v in kwargs.items()}
            before = {i: numpy.array(a, copy=True) for i, a in enumerate(args) if isinstance(a, numpy.ndarray)}
            call = {"name": name, "key": key, "callbacks": callbacks}
            changed = lambda: {str(i): encode(args[i]) for i, old in before.items() if not numpy.array_equal(old, args[i], equal_nan=True)}
            try:
                out = func(*call_args, **call_kwargs)
            except BaseException as err:
                call["raised"], call["after"] = _error(err), changed()
                self._add(call)
                raise
            call["returned"], call["after"] = encode(out), changed()
            self._add(call)
            return out

        return recorded


def _describe(value) -> dict:
    """What the test received under a parameter's name: a function (wrapped), a value, or nothing."""
    if value is None:
        return {"kind": "missing"}
    if callable(value):
        return {
            "kind": "function",
            "module": str(getattr(value, "__module__", "") or "")[:200],
            "qualname": str(getattr(value, "__qualname__", "") or "")[:200],
            "type": type(value).__name__[:100],
        }
    return {"kind": "value", "value": encode(value)}


def record_test(test_case, kwargs: dict, path: str):
    """Run ``test_case.test_func(**kwargs)`` with the notebook's functions recorded; append its record to ``path``.

    The test's own exception propagates (otter in the kernel still reports
    it); the record is written whatever happens.
    """
    recorder = Recorder()
    params, call_kwargs = {}, {}
    for name, value in kwargs.items():
        if name == "env":
            call_kwargs[name] = value
            continue
        params[name] = _describe(value)
        call_kwargs[name] = recorder.wrap(name, value) if params[name]["kind"] == "function" else value
    outcome = None
    try:
        test_case.test_func(**call_kwargs)
    except BaseException as err:
        outcome = _error(err)
        raise
    finally:
        line = {
            "test": str(test_case.name),
            "function": getattr(test_case.test_func, "__name__", "?"),
            "params": params,
            "calls": recorder.calls,
            "outcome": outcome,
            "truncated": recorder.truncated,
        }
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps(line) + "\n")
