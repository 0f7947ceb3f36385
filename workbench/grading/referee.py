"""``python -m workbench.grading.referee``: score a submission from its record, without running it.

The student's sandbox sends back, for every test case, the calls the test
made of the notebook's functions, as plain data (:mod:`workbench.grading.record`,
:mod:`workbench.grading.values`). The referee runs every test of the
autograder zip again, in a process that never imports or runs student code:
the tests compute their reference values here, with a fresh numpy and the
autograder zip's copy of workbench (the grader runs the referee from it),
and compare here; each student function is a :class:`Replay`
that answers a call with the recorded result for the same arguments (and
repeats the calls the student's function made into functions the test gave
it, and the changes it made to array arguments). A call the record lacks
fails the test. So whatever the notebook patched in its own process (numpy,
``workbench.grading.checks``, the test module, the recorder, ``json``), the
most it can send is numbers for the arguments the tests chose, which is what
a function returning those numbers would have earned.

One job on standard input, one JSON object::

    {"autograder": ZIP, "record": [test records], "timeout": SECONDS}

one answer on standard output, ``MARKER`` then JSON::

    {"ok": true, "tests": [{"name": "q1", "score": 2.0, "possible": 2.0, "output": "..."}, ...]}
    {"ok": false, "error": "..."}

Everything the tests print goes to standard error. The grader runs the
referee in a sandbox of its own (no student files in it), see
:mod:`workbench.grading.grader`.
"""

from __future__ import annotations

import builtins
import collections
import dataclasses
import inspect
import json
import os
import re
import signal
import sys
import types
import zipfile

from workbench.grading.kernel import GradingTimeout, failure_answer, send_answer
from workbench.grading.values import BadRecord, Opaque, decode, key_of

__all__ = ["MARKER", "NotReplayed", "Replay", "referee"]

MARKER = "@@workbench-referee@@ "


class NotReplayed(Exception):
    """A test called a student function with arguments the record has no (more) result for."""


def _exception(error: dict) -> Exception:
    """An exception like the one the student's code raised: a builtin of that name, else one made for it."""
    if not isinstance(error, dict):
        return BadRecord("malformed error in the record")
    name, message = str(error.get("type", "Exception"))[:100], str(error.get("message", ""))[:2000]
    if name == "GradingTimeout":
        return GradingTimeout(message)
    known = getattr(builtins, name, None)
    if isinstance(known, type) and issubclass(known, Exception):
        try:
            return known(message)
        except Exception:
            pass
    safe = re.sub(r"\W", "_", name) or "Error"
    if safe[0].isdigit():
        safe = "_" + safe
    return type(safe, (Exception,), {"__module__": "notebook"})(message)


def _short(key: str, limit: int = 160) -> str:
    return key if len(key) <= limit else key[: limit - 3] + "..."


class Replay:
    """A student function, answered from the record of its calls in the student's process."""

    def __init__(self, name: str, described: dict, calls: list, record: dict):
        self.__name__ = name
        self.__qualname__ = str(described.get("qualname") or name)
        self.__module__ = str(described.get("module") or "__main__")
        self._record = record
        self._queues: dict[str, collections.deque] = collections.defaultdict(collections.deque)
        for call in calls:
            if isinstance(call, dict) and call.get("name") == name and isinstance(call.get("key"), str):
                self._queues[call["key"]].append(call)

    def _missing(self, key: str) -> Exception:
        outcome = self._record.get("outcome")
        if isinstance(outcome, dict):
            return _exception(outcome)  # the test stopped there in the student's process too (a timeout, say)
        if self._record.get("truncated"):
            return NotReplayed(f"the test made more calls of {self.__name__} than the grader records: this one was not kept")
        return NotReplayed(
            f"{self.__name__} was called with {_short(key)}, a call it never received when the tests ran beside the notebook "
            "(did the notebook change numpy, the tests or the grader?)"
        )

    def __call__(self, *args, **kwargs):
        key = key_of(args, kwargs)
        queue = self._queues.get(key)
        if not queue:
            raise self._missing(key)
        call = queue.popleft()
        self._call_back(call.get("callbacks") or [], args, kwargs)
        self._write_back(call.get("after") or {}, args)
        if "raised" in call:
            raise _exception(call["raised"])
        return decode(call.get("returned"))

    @staticmethod
    def _call_back(callbacks: list, args: tuple, kwargs: dict) -> None:
        """Call the test's own functions as the student's function did (a test may count or check those calls)."""
        for entry in callbacks:
            if not isinstance(entry, dict):
                raise BadRecord("malformed callback in the record")
            where = str(entry.get("arg"))
            func = args[int(where)] if where.isdigit() and int(where) < len(args) else kwargs.get(where)
            call = decode(entry.get("call"))
            if not callable(func) or not isinstance(call, dict) or not isinstance(call.get("args"), tuple) or not isinstance(call.get("kwargs"), dict):
                raise BadRecord("malformed callback in the record")
            func(*call["args"], **call["kwargs"])

    @staticmethod
    def _write_back(after: dict, args: tuple) -> None:
        """Apply the in-place changes the student's function made to its array arguments."""
        import numpy

        for where, data in after.items():
            if not str(where).isdigit() or int(where) >= len(args) or not isinstance(args[int(where)], numpy.ndarray):
                raise BadRecord("malformed in-place change in the record")
            target, value = args[int(where)], numpy.asarray(decode(data))
            if value.shape != target.shape:
                raise BadRecord("an in-place change of the wrong shape in the record")
            target[...] = value


def _environment(record: dict | None) -> dict:
    """The notebook's names as the test saw them: replays of its functions, decoded values, None for missing."""
    env: dict = {}
    if record is None:
        return env
    params, calls = record.get("params"), record.get("calls")
    if not isinstance(params, dict) or not isinstance(calls, list):
        raise BadRecord("malformed test record")
    for name, described in params.items():
        kind = described.get("kind") if isinstance(described, dict) else None
        if kind == "missing":
            env[name] = None
        elif kind == "function":
            env[name] = Replay(name, described, calls, record)
        elif kind == "value":
            env[name] = decode(described.get("value"))
        else:
            raise BadRecord(f"malformed description of {name[:40]!r} in the record")
    return env


def _message(err: BaseException) -> str:
    text = str(err).strip().strip("'")  # as otter shows it
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


class _TimeLimit:
    """SIGALRM after ``seconds``: a test of replayed data that runs too long fails, the others still count."""

    def __init__(self, seconds: float, what: str):
        self.seconds, self.what = seconds, what

    def _fire(self, signum, frame):
        raise GradingTimeout(f"{self.what} did not finish within {self.seconds:g} s in the grader")

    def __enter__(self):
        signal.signal(signal.SIGALRM, self._fire)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)

    def __exit__(self, *exc):
        signal.setitimer(signal.ITIMER_REAL, 0)
        return False


def _run_case(test_case, record: dict | None, timeout: float) -> tuple[bool, str]:
    """``(passed, message)`` of one test case run against the replayed notebook."""
    what = getattr(test_case.body.test_func, "__name__", test_case.name)
    if record is None:
        return False, "this test left no record beside the notebook (the notebook's kernel stopped before it ran): 0 for it"
    try:
        env = _environment(record)
        params = test_case.body._get_func_params()
        kwargs = {p: (env if p == "env" else env.get(p)) for p in params}
        with _TimeLimit(timeout, what):
            test_case.body.test_func(**kwargs)
    except Exception as err:  # noqa: BLE001 -- any failure of a test is a failed test
        return False, _message(err)
    return True, ""


def _summary(name: str, results: list) -> str:
    """The feedback of one question: its failed test cases and their messages (no source lines)."""
    if all(passed for _, passed, _ in results):
        return f"{name} results: All test cases passed!"
    lines = [f"{name} results:"]
    for case, passed, message in results:
        label = f"{getattr(case.body.test_func, '__name__', case.name)}{' (hidden)' if case.hidden else ''}"
        if passed:
            lines.append(f"    {label}: passed")
        else:
            lines.append(f"    {label}: failed")
            lines += [f"        {line}" for line in message.splitlines() or [""]]
    return "\n".join(lines)


class _TestCaseDecorator:
    """otter's ``test_case`` decorator as the test files use it: its arguments and the function."""

    def __init__(self, name=None, points=None, hidden=False, success_message=None, failure_message=None):
        self.name, self.points, self.hidden = name, points, bool(hidden)
        self.test_func = None

    def __call__(self, test_func):
        self.test_func = test_func
        return self

    def _get_func_params(self) -> list[str]:
        return list(inspect.signature(self.test_func).parameters)


@dataclasses.dataclass(frozen=True)
class TestCase:
    name: str
    points: float
    hidden: bool
    body: _TestCaseDecorator


@dataclasses.dataclass(frozen=True)
class TestFile:
    name: str
    test_cases: list
    all_or_nothing: bool


def _otter_stub() -> dict:
    """``otter`` and ``otter.test_files`` with only ``test_case``: what a test file imports.

    The referee reads otter's exception-based test files without importing
    otter itself, whose import (nbconvert, the exporters) takes seconds that
    every submission would pay.
    """
    otter = types.ModuleType("otter")
    test_files = types.ModuleType("otter.test_files")
    test_files.test_case = _TestCaseDecorator
    otter.test_files = test_files
    return {"otter": otter, "otter.test_files": test_files}


def resolve_points(total, cases: list) -> list[float]:
    """Each test case's points, as otter resolves them (``TestFile.resolve_test_file_points``).

    Points given to a case are kept; the rest of the file's ``points`` is
    shared equally by the cases without; with no file total, those are worth
    0, unless no case has points, when they share 1.
    """
    given = [c.points for c in cases]
    if isinstance(total, list):
        if len(total) != len(cases):
            raise ValueError("a test file's points list has a different length than its test cases")
        given, total = list(total), None
    free = sum(p is None for p in given)
    fixed = sum(p for p in given if p is not None)
    if total is not None:
        if fixed > total:
            raise ValueError("more points given to test cases than the test file's total")
        share = (total - fixed) / free if free else 0.0
    elif fixed == 0 and all(p in (0, None) for p in given):
        share = 1 / free if free else 0.0
    else:
        share = 0.0
    return [float(p) if p is not None else float(share) for p in given]


def load_test_file(source: str, path: str) -> TestFile:
    """One of otter's exception-based test files (``tests/NAME.py`` of an autograder zip), read without otter."""
    saved = {k: sys.modules.get(k) for k in ("otter", "otter.test_files")}
    sys.modules.update(_otter_stub())
    try:
        env: dict = {}
        exec(compile(source, path, "exec"), env)
    finally:
        for k, module in saved.items():
            if module is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = module
    if "name" not in env:
        raise ValueError(f"test file {path} does not define name")
    decorated = []
    for value in env.values():
        if isinstance(value, _TestCaseDecorator):
            if value.name is None:
                value.name = f"{env['name']} - {len(decorated) + 1}"
            decorated.append(value)
    points = resolve_points(env.get("points"), decorated)
    cases = [TestCase(d.name, p, d.hidden, d) for d, p in zip(decorated, points)]
    return TestFile(str(env["name"]), cases, bool(env.get("all_or_nothing", False)))


def referee(autograder: str, record: list, timeout: float) -> list[dict]:
    """Score every question of ``autograder`` from the ``record`` of the student's process."""
    by_test: dict[str, dict] = {}
    for entry in record:
        if isinstance(entry, dict) and isinstance(entry.get("test"), str):
            by_test[entry["test"]] = entry  # a test run twice (a check cell, then the export) keeps the last
    tests = []
    with zipfile.ZipFile(autograder) as zf:
        for name in sorted(n for n in zf.namelist() if n.startswith("tests/") and n.endswith(".py")):
            test_file = load_test_file(zf.read(name).decode("utf-8"), name)
            results = []
            for case in test_file.test_cases:
                passed, message = _run_case(case, by_test.get(case.name), timeout)
                results.append((case, passed, message))
            possible = float(sum(case.points for case in test_file.test_cases))
            score = float(sum(case.points for case, passed, _ in results if passed))
            if test_file.all_or_nothing:
                score = possible if all(passed for _, passed, _ in results) else 0.0
            tests.append({"name": test_file.name, "score": score, "possible": possible, "output": _summary(test_file.name, results)})
    return tests


def main() -> int:
    answers = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)  # whatever a test prints goes to stderr, never into the answer
    sys.stdout = sys.stderr
    try:
        job = json.loads(sys.stdin.read())
        record = job["record"]
        if not isinstance(record, list):
            raise BadRecord("the record is not a list of test records")
        answer = {"ok": True, "tests": referee(job["autograder"], record, float(job.get("timeout", 10.0)))}
    except BaseException as err:  # noqa: BLE001 -- report, never crash silently
        answer = failure_answer(err)
    send_answer(answers, MARKER, answer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
