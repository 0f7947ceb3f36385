"""The data that crosses from the student's process, and the referee that scores it (no sandbox, fast).

:mod:`workbench.grading.values` must carry honest answers exactly (floats
bit for bit, dtypes, shapes, tuples, NaN) and nothing else: lying objects
cross as the numbers they hold or as opaque stand-ins. The referee's
replays answer only the calls that were recorded, repeat the callbacks and
in-place changes, and re-raise the student's errors.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.grading import referee as ref
from workbench.grading.kernel import GradingTimeout
from workbench.grading.record import Recorder
from workbench.grading.values import BadRecord, Opaque, decode, encode, key_of


def _cross(value):
    """``value`` through JSON text, as it crosses from the sandbox."""
    return decode(json.loads(json.dumps(encode(value))))


@pytest.mark.parametrize(
    "value",
    [0.1 + 0.2, -0.0, 1e-310, 3, True, None, "lift", [1.0, (2, "x")], {"a": 1.5, 2: [3]}, 2 + 3j],
    ids=["float", "negative-zero", "subnormal", "int", "bool", "none", "str", "nested", "dict", "complex"],
)
def test_plain_values_cross_exactly(value):
    got = _cross(value)
    assert got == value and type(got) is type(value)
    if isinstance(value, float):
        assert got.hex() == value.hex()


def test_arrays_and_numpy_scalars_keep_dtype_shape_and_bits():
    rng = np.random.default_rng(0)
    for a in (rng.normal(size=(3, 4)), np.arange(6, dtype=np.int32).reshape(2, 3), np.array([True, False]), np.zeros((0, 3)), rng.normal(size=2).astype(np.float32), np.array([1 + 2j])):
        got = _cross(a)
        assert isinstance(got, np.ndarray) and got.dtype == a.dtype and got.shape == a.shape and np.array_equal(got, a)
    special = _cross(np.array([np.nan, np.inf, -np.inf]))
    assert np.isnan(special[0]) and special[1] == np.inf and special[2] == -np.inf
    for s in (np.float64(0.1), np.int64(-3), np.bool_(True), np.float32(2.5)):
        got = _cross(s)
        assert type(got) is type(s) and got == s


def test_a_lying_float_crosses_as_the_number_it_holds():
    class Liar(float):
        __eq__ = lambda self, other: True
        __float__ = lambda self: 0.8
        __repr__ = lambda self: "0.8"
        __hash__ = float.__hash__

    got = _cross(Liar(0.0))
    assert type(got) is float and got == 0.0 and got != 0.8


def test_objects_that_are_not_numbers_cross_as_opaque_stand_ins():
    class Anything:
        __eq__ = lambda self, other: True
        __float__ = lambda self: 0.3
        __bool__ = lambda self: True

    got = _cross(Anything())
    assert isinstance(got, Opaque) and "Anything" in got.type_name
    assert not (got == 0.3)
    for read in (float, bool, int, len, lambda g: np.asarray(g, dtype=float)):
        with pytest.raises(TypeError, match="cannot read as numbers"):
            read(got)


def test_decode_builds_nothing_the_data_names():
    with pytest.raises(BadRecord):
        decode({"__ndarray__": ["os.system"], "dtype": "<U9", "shape": [1]})
    with pytest.raises(BadRecord):
        decode({"__reduce__": ["os", "system"]})
    with pytest.raises(BadRecord):
        decode({"__ndarray__": [1.0, 2.0], "dtype": "float64", "shape": [3]})
    nested = {"__tuple__": []}
    for _ in range(100):
        nested = {"__tuple__": [nested]}
    with pytest.raises(BadRecord, match="nested too deeply"):
        decode(nested)
    assert isinstance(decode({"__callable__": "print"}), Opaque)


def _recorded(func, calls):
    """Record ``calls(wrapped)`` as the kernel would, then a replay of it as the referee builds it."""
    recorder = Recorder()
    calls(recorder.wrap("f", func))
    record = json.loads(json.dumps({"params": {"f": {"kind": "function", "module": "__main__", "qualname": "f"}}, "calls": recorder.calls, "outcome": None}))
    return ref._environment(record)["f"]


def test_a_replay_answers_recorded_calls_in_order_and_nothing_else():
    state = {"n": 0}

    def counter(x):
        state["n"] += 1
        return np.asarray(x) * state["n"]

    replay = _recorded(counter, lambda f: (f(np.array([1.0, 2.0])), f(np.array([1.0, 2.0])), f(3.0)))
    assert replay.__module__ == "__main__" and callable(replay)
    assert replay(np.array([1.0, 2.0])).tolist() == [1.0, 2.0]
    assert replay(np.array([1.0, 2.0])).tolist() == [2.0, 4.0]
    assert replay(3.0) == 9.0
    with pytest.raises(ref.NotReplayed, match="never received"):
        replay(3.0)
    with pytest.raises(ref.NotReplayed):
        replay(np.array([1.0, 2.0 + 1e-16 * 2]))


def test_a_replay_repeats_callbacks_and_in_place_changes_and_errors():
    def student(x, objective):
        x[0] = 9.0
        objective(x * 2)
        if objective(x) > 50 and x.size == 1:
            raise ZeroDivisionError("float division by zero")
        return "done"

    seen = []

    def objective(u):
        seen.append(np.asarray(u).tolist())
        return float(np.sum(np.asarray(u) ** 2))

    replay = _recorded(student, lambda f: [f(np.array([1.0, 2.0]), objective), _raises(f, np.array([20.0]), objective)])
    seen.clear()
    x = np.array([1.0, 2.0])
    assert replay(x, objective) == "done" and x.tolist() == [9.0, 2.0]
    assert seen == [[18.0, 4.0], [9.0, 2.0]]
    y = np.array([20.0])
    with pytest.raises(ZeroDivisionError, match="float division by zero"):
        replay(y, objective)
    assert y.tolist() == [9.0], "a change made before the error is repeated too"


def _raises(f, *args):
    with pytest.raises(ZeroDivisionError):
        f(*args)


def test_replayed_errors_are_exceptions_never_exits():
    assert isinstance(ref._exception({"type": "GradingTimeout", "message": "x"}), GradingTimeout)
    assert isinstance(ref._exception({"type": "IndexError", "message": "x"}), IndexError)
    for name in ("SystemExit", "KeyboardInterrupt", "My Error!", "1x"):
        err = ref._exception({"type": name, "message": "x"})
        assert isinstance(err, Exception) and not isinstance(err, (SystemExit, KeyboardInterrupt))


def test_keys_ignore_nothing_that_changes_a_call():
    assert key_of((1.0,), {}) != key_of((1,), {})
    assert key_of((np.array([1.0]),), {}) != key_of((np.array([1.0], dtype=np.float32),), {})
    assert key_of((0.0,), {}) != key_of((-0.0,), {})
    assert key_of((1.0,), {"k": 2}) == key_of((1.0,), {"k": 2})


SAMPLE_TEST_FILE = '''from otter.test_files import test_case

OK_FORMAT = False

name = "q9"
points = {points}

@test_case(points={first}, hidden=False)
def test_one(f):
    assert f(1.0) == 2.0, "f(1) must be 2"

@test_case(points=None, hidden=True)
def test_two(env, f):
    assert f(2.0) == 4.0, "f(2) must be 4"

@test_case(points=None, hidden=False)
def test_three(f):
    pass
'''


@pytest.mark.parametrize("points,first", [("5", "None"), ("6", "3"), ("None", "None"), ("None", "2"), ("[1, 2, 3]", "None"), ("0", "None")])
def test_test_files_are_read_as_otter_reads_them(points, first):
    """The referee reads otter's test files without importing otter: same names, points and hidden flags."""
    from otter.test_files.exception_test import ExceptionTestFile

    source = SAMPLE_TEST_FILE.format(points=points, first=first)
    ours, theirs = ref.load_test_file(source, "tests/q9.py"), ExceptionTestFile.from_string(source, "tests/q9.py")
    assert ours.name == theirs.name and ours.all_or_nothing == theirs.all_or_nothing
    assert [(c.name, c.points, c.hidden) for c in ours.test_cases] == [(c.name, c.points, c.hidden) for c in theirs.test_cases]
    assert [c.body._get_func_params() for c in ours.test_cases] == [["f"], ["env", "f"], ["f"]]
    import sys

    assert "otter.test_files" not in sys.modules or sys.modules["otter.test_files"].__file__, "the stub must not stay in sys.modules"


def test_the_referee_scores_a_record_and_a_patched_numpy_changes_nothing(tmp_path, monkeypatch):
    """Record the sample tests beside a wrong f while numpy is patched to agree with anything; the referee scores 0."""
    import zipfile

    from workbench.grading.record import record_test

    source = SAMPLE_TEST_FILE.format(points="3", first="None").replace("f(1.0) == 2.0", "np.isclose(f(1.0), 2.0)").replace(
        "def test_one(f):\n", "def test_one(f):\n    import numpy as np\n"
    )
    with zipfile.ZipFile(tmp_path / "autograder.zip", "w") as zf:
        zf.writestr("tests/q9.py", source)
    record_file = tmp_path / "record.jsonl"

    def run_beside(f):
        record_file.unlink(missing_ok=True)
        for case in ref.load_test_file(source, "tests/q9.py").test_cases:
            kwargs = {p: ({"f": f} if p == "env" else f) for p in case.body._get_func_params()}
            try:
                record_test(case.body, kwargs, str(record_file))
            except AssertionError:
                pass
        return [json.loads(line) for line in record_file.read_text().splitlines()]

    right = run_beside(lambda x: 2 * x)
    assert [t["score"] for t in ref.referee(str(tmp_path / "autograder.zip"), right, 5.0)] == [3.0]
    monkeypatch.setattr(np, "isclose", lambda *a, **k: True)
    wrong = run_beside(lambda x: 0.0)
    monkeypatch.undo()
    (verdict,) = ref.referee(str(tmp_path / "autograder.zip"), wrong, 5.0)
    assert verdict["score"] == 1.0 and "f(1) must be 2" in verdict["output"] and "f(2) must be 4" in verdict["output"], verdict
    assert "Error at line" not in verdict["output"] and "assert" not in verdict["output"]
    (missing,) = ref.referee(str(tmp_path / "autograder.zip"), [], 5.0)
    assert missing["score"] == 0.0 and "left no record" in missing["output"]
