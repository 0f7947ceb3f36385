"""The only thing that crosses from a student's process to the grader: values as plain JSON.

A submission is graded in two processes (see :mod:`workbench.grading.grader`).
In the student's sandbox the notebook runs and the tests call its functions;
every call of a student function by a test is recorded, arguments and
result, with :func:`encode`. The referee (:mod:`workbench.grading.referee`),
a process that never runs student code, reads the record with
:func:`decode` and runs the tests again, with the student's functions
replaced by replays of the recorded calls.

:func:`encode` turns a value into JSON-able data: ``None``, booleans,
integers, floats, strings, lists, and tagged objects for tuples, dicts,
numpy arrays and numpy scalars. Anything else becomes an *opaque* entry that
carries only its type's name. :func:`decode` builds plain values back:
Python numbers and strings, lists, tuples, dicts, numpy arrays of numeric
dtypes, numpy scalars, and :class:`Opaque` stand-ins that refuse to be read
as numbers. It never imports, calls or builds anything the data names, so an
object that lies (``__eq__`` always true, a ``__float__`` that changes its
mind) never reaches a test: at most the numbers it gave when it was encoded
do. Subclasses of ``float``, ``int`` and ``str`` are read through the base
type's own slots, so overriding their methods changes nothing either.

The student's side is not trusted to use this module honestly: whatever it
sends is only data, checked by :func:`decode` (:class:`BadRecord` for
anything malformed).
"""

from __future__ import annotations

import json
import math

import numpy

__all__ = ["BadRecord", "Opaque", "decode", "encode", "key_of"]

#: Dtypes an encoded array may have (numbers and booleans; no objects, strings or records).
ARRAY_DTYPES = frozenset(
    ["bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "float16", "float32", "float64", "complex64", "complex128"]
)
#: Entries of one encoded array, at most.
MAX_ARRAY_SIZE = 1 << 22
#: Nesting of lists, tuples and dicts, at most.
MAX_DEPTH = 32


class BadRecord(ValueError):
    """Data from the student's process that is not what :func:`encode` writes."""


def _float(x: float):
    """A float as JSON: a number, or a tag for the values JSON has no number for."""
    x = float.__float__(x)  # the stored value, whatever a subclass overrides
    if math.isfinite(x):
        return x
    return {"__float__": "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")}


def _complex_parts(a: numpy.ndarray) -> list:
    return [[_float(float(z.real)), _float(float(z.imag))] for z in a.ravel().tolist()]


def _array(a: numpy.ndarray, depth: int):
    a = numpy.asarray(a)
    if a.dtype.name in ARRAY_DTYPES:
        if a.dtype.kind == "c":
            flat = _complex_parts(a)
        elif a.dtype.kind == "f":
            flat = [_float(x) for x in a.ravel().tolist()]
        else:
            flat = a.ravel().tolist()
        return {"__ndarray__": flat, "dtype": a.dtype.name, "shape": list(a.shape)}
    if a.dtype.kind == "O":
        return {"__ndarray__": [encode(x, depth + 1) for x in a.ravel().tolist()], "dtype": "object", "shape": list(a.shape)}
    return _opaque(a)


def _opaque(value) -> dict:
    kind = type(value)
    return {"__opaque__": f"{getattr(kind, '__module__', '?')}.{getattr(kind, '__qualname__', '?')}"[:200]}


def encode(value, depth: int = 0):
    """``value`` as JSON-able data that :func:`decode` reads back (see the module docstring)."""
    if depth > MAX_DEPTH:
        return {"__opaque__": "too deeply nested"}
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, Opaque):
        return {"__opaque__": value.type_name}
    if isinstance(value, numpy.generic):
        if value.dtype.name in ARRAY_DTYPES:
            return {"__npscalar__": _array(numpy.asarray(value), depth)["__ndarray__"][0], "dtype": value.dtype.name}
        return _opaque(value)
    if isinstance(value, int):
        return int.__int__(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, complex):
        return {"__complex__": [_float(value.real), _float(value.imag)]}
    if isinstance(value, str):
        return str.__str__(value)
    if isinstance(value, numpy.ndarray):
        return _array(value, depth)
    if isinstance(value, tuple):
        return {"__tuple__": [encode(x, depth + 1) for x in value]}
    if isinstance(value, list):
        return [encode(x, depth + 1) for x in value]
    if isinstance(value, dict):
        return {"__dict__": [[encode(k, depth + 1), encode(v, depth + 1)] for k, v in value.items()]}
    if callable(value):
        return {"__callable__": str(getattr(value, "__qualname__", type(value).__qualname__))[:200]}
    if hasattr(value, "__array__"):  # a casadi DM, a pandas Series, ...: its numbers
        try:
            converted = numpy.asarray(value)
        except Exception:
            return _opaque(value)
        if converted.dtype.name in ARRAY_DTYPES:
            return _array(converted, depth)
    return _opaque(value)


def key_of(args: tuple, kwargs: dict) -> str:
    """The arguments of a call as one string: equal arguments give equal keys."""
    return json.dumps(encode({"args": tuple(args), "kwargs": dict(kwargs)}), sort_keys=True, allow_nan=False)


class Opaque:
    """What the student's function returned when it was not numbers, lists or arrays: only its type's name.

    Any attempt to read it as a number, a truth value, a sequence or an array
    fails with a message naming the type.
    """

    __slots__ = ("type_name",)

    def __init__(self, type_name: str):
        self.type_name = type_name

    def _refuse(self, *args, **kwargs):
        raise TypeError(f"the notebook returned a {self.type_name}, which the grader cannot read as numbers: return floats, lists or numpy arrays")

    __float__ = __int__ = __index__ = __complex__ = __bool__ = __len__ = __iter__ = __getitem__ = __array__ = _refuse

    def __repr__(self):
        return f"<a {self.type_name}>"


def _scalar(entry, dtype: str):
    if dtype.startswith("complex"):
        _check(isinstance(entry, list) and len(entry) == 2, "a complex number is [real, imag]")
        return complex(_number(entry[0]), _number(entry[1]))
    if dtype == "bool":
        _check(isinstance(entry, bool), "a boolean array holds true or false")
        return entry
    if dtype.startswith(("int", "uint")):
        _check(isinstance(entry, int) and not isinstance(entry, bool), "an integer array holds integers")
        return entry
    return _number(entry)


def _number(entry) -> float:
    if isinstance(entry, dict):
        _check(set(entry) == {"__float__"} and entry["__float__"] in ("nan", "inf", "-inf"), "a float is a number, or nan, inf, -inf")
        return float(entry["__float__"])
    _check(isinstance(entry, (int, float)) and not isinstance(entry, bool), "a float is a number")
    return float(entry)


def _check(condition: bool, what: str) -> None:
    if not condition:
        raise BadRecord(f"malformed value from the notebook: {what}")


def _decode_array(data: dict, depth: int):
    flat, dtype, shape = data.get("__ndarray__"), data.get("dtype"), data.get("shape")
    _check(set(data) == {"__ndarray__", "dtype", "shape"} and isinstance(flat, list) and isinstance(shape, list), "an array is entries, a dtype and a shape")
    _check(all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape) and len(shape) <= 32, "an array's shape is sizes >= 0")
    _check(math.prod(shape) == len(flat) <= MAX_ARRAY_SIZE, "an array's entries match its shape")
    if dtype == "object":
        out = numpy.empty(len(flat), dtype=object)
        for i, entry in enumerate(flat):
            out[i] = decode(entry, depth + 1)
        return out.reshape(shape)
    _check(dtype in ARRAY_DTYPES, f"an array of numbers (dtype {str(dtype)[:40]!r} is not one)")
    values = [_scalar(entry, dtype) for entry in flat]
    return numpy.array(values, dtype=dtype).reshape(shape)


def decode(data, depth: int = 0):
    """The plain value that :func:`encode` wrote as ``data``; :class:`BadRecord` if it is not such data."""
    if depth > MAX_DEPTH + 2:
        raise BadRecord("malformed value from the notebook: nested too deeply")
    if data is None or isinstance(data, (bool, str)):
        return data
    if isinstance(data, (int, float)):
        return data
    if isinstance(data, list):
        return [decode(x, depth + 1) for x in data]
    _check(isinstance(data, dict) and len(data) >= 1, "a value is JSON data")
    if "__ndarray__" in data:
        return _decode_array(data, depth)
    _check(len(data) <= 2, "a tagged value has one tag")
    tag = next(iter(data))
    if tag == "__float__":
        return _number(data)
    if tag == "__complex__":
        return _scalar(data[tag], "complex128")
    if tag == "__npscalar__":
        dtype = data.get("dtype")
        _check(dtype in ARRAY_DTYPES and set(data) == {"__npscalar__", "dtype"}, "a numpy scalar has a numeric dtype")
        return numpy.array([_scalar(data["__npscalar__"], dtype)], dtype=dtype)[0]
    if tag == "__tuple__":
        _check(isinstance(data[tag], list), "a tuple holds a list")
        return tuple(decode(x, depth + 1) for x in data[tag])
    if tag == "__dict__":
        _check(isinstance(data[tag], list) and all(isinstance(p, list) and len(p) == 2 for p in data[tag]), "a dict holds [key, value] pairs")
        out = {}
        for k, v in data[tag]:
            key = decode(k, depth + 1)
            _check(isinstance(key, (str, int, float, bool, tuple)) or key is None, "a dict key is a number, a string or a tuple")
            out[key] = decode(v, depth + 1)
        return out
    if tag in ("__opaque__", "__callable__"):
        _check(isinstance(data[tag], str), "a type's name is a string")
        return Opaque(("a function " if tag == "__callable__" else "") + data[tag][:200])
    raise BadRecord(f"malformed value from the notebook: unknown tag {str(tag)[:40]!r}")
