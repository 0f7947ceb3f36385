"""Compiled rollouts: many steps of a CasADi step Function per Python call.

DESIGN.md, "One equation set, two evaluators": the fast path traces one step
with CasADi, wraps ``chunk`` steps with ``Function.mapaccum``, compiles that
with the system C compiler and caches the shared library on disk; where no
compiler works, CasADi's interpreter runs the very same Function. A Python
call into a CasADi Function costs tens of µs, so :func:`rollout` makes one
call per chunk, never one per step, through CasADi's ``FunctionBuffer``
(0.1 µs; about 6 µs per chunk with binding the arrays and checking the
states, against 35-55 µs for ``Function.__call__``), and the chunk writes
its states straight into the result array.

This module knows nothing about birds: any one-step Function will do.

The step
--------
``x_next = step(x, p, t)`` or ``x_next = step(x, p, t, u)``, optionally with a
second output ``y`` (per-step diagnostics such as forces), all columns:

* ``x`` (n_x, 1): the state.
* ``p`` (n_p, 1): parameters held constant over a rollout (gains, wingbeat
  parameters).
* ``t`` (1, 1): the time at the start of the step (s), ``t0 + k dt`` for
  step ``k``.
* ``u`` (n_u, 1): a per-step input, row ``k`` of the caller's schedule.

A PD target schedule can thus be computed inside the step from ``p`` and
``t``, or computed outside and supplied per step as ``u``.

The chunk Function
------------------
``chunk(x0, p, t, u, n) -> (xf, x, y)``: ``t`` (1, chunk) the steps' start
times, ``u`` (n_u, chunk), ``n`` the number of active steps. Steps
``k >= n`` run through a CasADi conditional (``Function.if_else``) that skips
the step entirely and keeps the state, so the last, partial chunk of a
rollout computes no padding step: none can diverge, make NaN or cost time.
``x`` (n_x, chunk) holds the state after each step, ``xf`` the final one,
``y`` (n_y, chunk) the step's second output (zero for skipped steps).

The cache
---------
One shared library per chunk Function in ``$WORKBENCH_CACHE/compiled/``
(default ``~/.cache/bird-flight-workbench/compiled/``), named
``<name>-<key>.so`` with a JSON sidecar. The key is a SHA-256 of the
generated C source (which contains the whole step graph, the chunk size and
the wrapper), the caller's ``cache_key``, CasADi's version, the compiler
(path and ``--version``), its flags, the machine (and the CPU when the flags
say ``native``) and :data:`CODE_VERSION`. Libraries are built in a private
temporary directory and moved into place with an atomic rename, so
concurrent builders never see half a file; the sidecar records the
library's SHA-256, and a library that does not match it or does not load
is rebuilt.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import logging
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from functools import lru_cache
from pathlib import Path

import casadi as _ca
import numpy as _numpy

from workbench.errors import CompilationError, CompilationWarning, ParameterError, SimulationDiverged  # noqa: F401  (re-exported)

__all__ = [
    "CODE_VERSION",
    "DEFAULT_FLAGS",
    "CompilationError",
    "CompilationWarning",
    "SimulationDiverged",
    "Stepper",
    "CompiledFunction",
    "NativeFunction",
    "cache_directory",
    "compile_function",
    "compile_rollout",
    "compile_source",
    "rollout",
]

log = logging.getLogger(__name__)

CODE_VERSION = "compiled-1"
"""Part of every cache key: bump it when the chunk wrapper or the build recipe changes."""

DEFAULT_FLAGS = ("-O1", "-fno-math-errno", "-ffp-contract=off")
"""C compiler flags for the chunk library (``-shared -fPIC`` are added).

Measured with gcc 12 on a 20-DOF RK4 step of the ABA (25 000 SX
operations, 0.5 MB of C; benchmarks/compiled_overhead.py): ``-O1`` compiles
in 3.5-5 s of CPU, ``-O2`` in 5.5-6.5 s, ``-O3`` in 5.5-8.5 s, and all three
run the step in 6.5-8 µs: CasADi's straight-line scalar code gains nothing
from the higher levels. (A graph four times larger takes 30-40 s and 1.3 GB at any level:
gcc's time grows faster than the size of one function, so split big steps
into MX calls of SX sub-functions.) No ``-march=native``: it gains nothing
measurable and would tie cached libraries to one CPU. ``-ffp-contract=off``
forbids fused multiply-adds (gcc's default on aarch64, and on x86-64 with
``-march``), so compiled and interpreted results stay equal to the last bit.
``-fno-math-errno`` lets ``sqrt`` be the (correctly rounded, identical)
hardware instruction instead of a libm call that may set ``errno``: the
feather kernel ran 270 -> 195 ns per feather with it (gcc 12, eagle).
"""

_LIB_SUFFIX = ".dll" if sys.platform == "win32" else ".so"
_META_FORMAT = 1


# --- errors -------------------------------------------------------------------------


# The errors live in workbench.errors; re-exported here for callers of this module.


# --- the stepper ----------------------------------------------------------------------


@dataclasses.dataclass(eq=False)
class Stepper:
    """A chunk Function ready to run, compiled or interpreted: made by :func:`compile_rollout`.

    Attributes
    ----------
    function : casadi.Function
        ``chunk(x0, p, t, u, n) -> (xf, x, y)`` (module docstring).
    step : casadi.Function
        The one-step Function it was built from.
    chunk : int
        Steps per call.
    dt : float
        Step length (s): step ``k`` starts at ``t0 + k dt``.
    n_x, n_p, n_u, n_y : int
        Sizes of the state, parameters, per-step input and per-step output.
    mode : str
        ``"compiled"`` or ``"interpreted"``: which evaluator runs.
    library : Path or None
        The shared library (compiled mode).
    cache_hit : bool
        True if the library came from the cache.
    compile_seconds : float or None
        Time the C compiler took, when it ran.
    fallback_reason : str or None
        Why ``mode="auto"`` runs the interpreter.
    """

    function: _ca.Function
    step: _ca.Function
    chunk: int
    dt: float
    n_x: int
    n_p: int
    n_u: int
    n_y: int
    mode: str
    library: Path | None = None
    cache_hit: bool = False
    compile_seconds: float | None = None
    fallback_reason: str | None = None

    def __repr__(self):
        where = f", library={str(self.library)!r}" if self.library else ""
        return f"Stepper({self.function.name()!r}, mode={self.mode!r}, chunk={self.chunk}, dt={self.dt:g}{where})"


def cache_directory() -> Path:
    """Where compiled libraries live: ``$WORKBENCH_CACHE/compiled``, else ``~/.cache/bird-flight-workbench/compiled``."""
    root = os.environ.get("WORKBENCH_CACHE")
    if not root:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "bird-flight-workbench"
    return Path(root).expanduser() / "compiled"


def compile_rollout(
    step: _ca.Function,
    chunk: int,
    name: str,
    cache_key: str = "",
    mode: str = "auto",
    *,
    dt: float,
    compiler: str | None = None,
    flags=DEFAULT_FLAGS,
    cache_dir=None,
    timeout: float = 600.0,
    extra_sources=(),
) -> Stepper:
    """Build the chunk Function of ``step`` and compile it (or find it in the cache).

    Parameters
    ----------
    step : casadi.Function
        ``(x, p, t) -> x_next`` or ``(x, p, t, u) -> x_next``, optionally with
        a second output ``y``; columns (module docstring). SX gives the
        fastest interpreter; an MX step calling an SX right-hand side
        compiles several times faster than the same step inlined in SX.
    chunk : int
        Steps per call (a few tens to a few hundred: the per-call overhead
        is then negligible and a diverging run is caught within a chunk).
    name : str
        Name of the chunk Function and of its library (made a C identifier).
    cache_key : str
        The caller's label (e.g. a hash of the bird), mixed into the key.
        Correctness does not depend on it: the key hashes the C source.
    mode : {"auto", "compiled", "interpreted"}
        ``auto``: compile, falling back to the interpreter with a
        :class:`CompilationWarning` if that fails; ``compiled``: compile or
        raise :class:`CompilationError`; ``interpreted``: no compiler.
    dt : float
        Step length (s) built into ``step``; sets the times fed to it.
    compiler : str, optional
        C compiler; default ``$CC``, else ``gcc``, searched on ``PATH``.
    flags : sequence of str
        Compiler flags (:data:`DEFAULT_FLAGS`); ``-shared -fPIC`` are added.
    cache_dir : path, optional
        Default :func:`cache_directory`.
    timeout : float
        Seconds the compiler may take before the build counts as failed.
    extra_sources : sequence of (c_source, flags, libs)
        C files compiled with their own flags and linked into the library:
        the hand-written functions ``step`` calls as CasADi externals (the
        feather kernel, :mod:`workbench.feather_kernel`); ``libs`` are
        linker arguments (``"-lmvec"``). Part of the cache key.

    Returns
    -------
    Stepper
    """
    if mode not in ("auto", "compiled", "interpreted"):
        raise ParameterError("mode", mode, '"auto", "compiled" or "interpreted"')
    if int(chunk) != chunk or chunk < 1:
        raise ParameterError("chunk", chunk, "a positive integer")
    try:
        dt_s = float(dt)
    except (TypeError, ValueError):
        dt_s = math.nan
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ParameterError("dt", dt, "a positive number of seconds")
    chunk = int(chunk)
    sizes = _step_sizes(step)
    c_name = _c_identifier(name)
    stepper = dict(step=step, chunk=chunk, dt=dt_s, **sizes)

    if mode == "interpreted":
        return Stepper(_chunk_function(_for_interpreter(step), chunk, c_name, **sizes), mode="interpreted", **stepper)

    function = _chunk_function(step, chunk, c_name, **sizes)
    try:
        extra = tuple((str(src), tuple(fl), tuple(libs)) for src, fl, libs in extra_sources)
        compiled, lib, hit, seconds = _compiled(function, c_name, cache_key, compiler, tuple(flags), cache_dir, timeout, extra)
    except _BuildFailed as e:
        if mode == "compiled":
            raise CompilationError(f"could not compile {c_name!r}: {e}") from None
        warnings.warn(f"{c_name}: running CasADi's interpreter (slower): {e}", CompilationWarning, stacklevel=2)
        return Stepper(
            _chunk_function(_for_interpreter(step), chunk, c_name, **sizes), mode="interpreted", fallback_reason=str(e), **stepper
        )
    return Stepper(compiled, mode="compiled", library=lib, cache_hit=hit, compile_seconds=seconds, **stepper)


@dataclasses.dataclass(eq=False)
class CompiledFunction:
    """Any CasADi Function, compiled (or interpreted): made by :func:`compile_function`.

    ``function`` is called like the original; the other attributes are those of :class:`Stepper`.
    """

    function: _ca.Function
    mode: str
    library: Path | None = None
    cache_hit: bool = False
    compile_seconds: float | None = None
    fallback_reason: str | None = None


def compile_function(
    function: _ca.Function,
    name: str,
    cache_key: str = "",
    mode: str = "auto",
    *,
    compiler: str | None = None,
    flags=DEFAULT_FLAGS,
    cache_dir=None,
    timeout: float = 600.0,
    extra_sources=(),
) -> CompiledFunction:
    """Compile any CasADi Function with the system C compiler, through the rollout libraries' cache.

    The same build, cache (key: the generated C source, ``cache_key``, the
    compiler and its flags) and fallback as :func:`compile_rollout`, for
    functions that are not a step: an objective and its gradient over a whole
    beat (:mod:`workbench.optimize.shooting`), for example. ``name`` names
    the library and the compiled function (made a C identifier); ``mode`` is
    ``"auto"`` (the interpreter, with a :class:`CompilationWarning`, if
    compiling fails), ``"compiled"`` (or :class:`CompilationError`) or
    ``"interpreted"``. ``extra_sources`` as for :func:`compile_rollout`
    (a function that calls the C feather kernel links it in).
    """
    if mode not in ("auto", "compiled", "interpreted"):
        raise ParameterError("mode", mode, '"auto", "compiled" or "interpreted"')
    if not isinstance(function, _ca.Function):
        raise ParameterError("function", function, "a casadi.Function")
    c_name = _c_identifier(name)
    if mode == "interpreted":
        return CompiledFunction(function, "interpreted")
    inputs = function.mx_in()
    named = _ca.Function(c_name, inputs, function.call(inputs), function.name_in(), function.name_out())
    try:
        extra = tuple((str(src), tuple(fl), tuple(libs)) for src, fl, libs in extra_sources)
        compiled, lib, hit, seconds = _compiled(named, c_name, cache_key, compiler, tuple(flags), cache_dir, timeout, extra)
    except _BuildFailed as e:
        if mode == "compiled":
            raise CompilationError(f"could not compile {c_name!r}: {e}") from None
        warnings.warn(f"{c_name}: running CasADi's interpreter (slower): {e}", CompilationWarning, stacklevel=2)
        return CompiledFunction(function, "interpreted", fallback_reason=str(e))
    return CompiledFunction(compiled, "compiled", library=lib, cache_hit=hit, compile_seconds=seconds)


class NativeFunction:
    """A compiled library's function called straight through :mod:`ctypes`: the GIL is released while it runs.

    ``ctypes`` releases the GIL around a foreign call (a ``CDLL``
    function), so two threads calling a :class:`NativeFunction` run on two
    cores: the exact speculative annealing (:mod:`workbench.anneal`)
    evaluates its candidates at once. (CasADi 3.8's ``Function`` calls and
    ``FunctionBuffer`` release it too, measured: a Python thread kept
    counting through them; here it is a property of this code rather
    than of CasADi's build, and a call converts no ``DM``.) Each thread has
    its own work arrays (the generated code keeps no other state), so calls
    are thread-safe.

    ``f(*inputs)`` takes one array_like per input (its nonzeros, column-major,
    as :class:`_caller`) and returns one new 1-D numpy array per output.
    """

    def __init__(self, compiled: CompiledFunction):
        if compiled.mode != "compiled" or compiled.library is None:
            raise ParameterError("compiled", compiled.mode, "a CompiledFunction in compiled mode (a shared library)")
        f = compiled.function
        self.name = f.name()
        self.library = Path(compiled.library)
        lib = ctypes.CDLL(str(self.library))
        self._lib = lib  # keeps the library loaded
        real_p, int_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_longlong)
        if getattr(lib, f"{self.name}_casadi_int_size")() != ctypes.sizeof(ctypes.c_longlong):
            raise ParameterError("casadi_int", "not a long long", "CasADi's default integer type")
        self._eval = getattr(lib, self.name)
        self._eval.argtypes = [ctypes.c_void_p, ctypes.c_void_p, int_p, real_p, ctypes.c_int]
        self._eval.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, f"{self.name}_work")(*[ctypes.byref(v) for v in sizes])
        self._sizes = tuple(int(v.value) for v in sizes)  # sz_arg, sz_res, sz_iw, sz_w
        getattr(lib, f"{self.name}_incref")()
        self.nnz_in = tuple(f.nnz_in(i) for i in range(f.n_in()))
        self.nnz_out = tuple(f.nnz_out(i) for i in range(f.n_out()))
        self._checkout = getattr(lib, f"{self.name}_checkout")
        self._local = threading.local()

    def _work(self):
        """This thread's pointer and work arrays (made on its first call)."""
        work = getattr(self._local, "work", None)
        if work is None:
            sz_arg, sz_res, sz_iw, sz_w = self._sizes
            iw, w = _numpy.zeros(max(sz_iw, 1), dtype=_numpy.int64), _numpy.zeros(max(sz_w, 1))
            work = self._local.work = (
                (ctypes.c_void_p * max(sz_arg, 1))(),
                (ctypes.c_void_p * max(sz_res, 1))(),
                (iw, w),  # kept alive with the pointers below
                iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
                w.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                int(self._checkout()),
            )
        return work

    def __call__(self, *inputs):
        if len(inputs) != len(self.nnz_in):
            raise ParameterError("inputs", len(inputs), f"{len(self.nnz_in)} arrays")
        arg, res, _, iw, w, mem = self._work()
        kept = []
        for i, (a, nnz) in enumerate(zip(inputs, self.nnz_in)):
            a = _numpy.ascontiguousarray(a, dtype=float).reshape(-1)
            if a.size != nnz:
                raise ParameterError(f"input {i} size", a.size, f"{nnz} nonzeros")
            kept.append(a)
            arg[i] = a.ctypes.data
        outputs = [_numpy.empty(nnz) for nnz in self.nnz_out]
        for i, r in enumerate(outputs):
            res[i] = r.ctypes.data
        status = self._eval(arg, res, iw, w, mem)
        if status:
            raise RuntimeError(f"{self.name} returned {status}")
        return outputs


# --- the driver ---------------------------------------------------------------------------


def rollout(stepper: Stepper, x0, p, t0: float, n_steps: int, u=None, *, bound=_numpy.inf, state_names=None, outputs=False):
    """Advance ``x0`` by ``n_steps`` steps, one call per chunk: the trajectory as numpy.

    Parameters
    ----------
    stepper : Stepper
    x0 : array_like (n_x,)
        Initial state (finite).
    p : array_like (n_p,)
        Parameters, constant over the rollout.
    t0 : float
        Time of ``x0`` (s); step ``k`` starts at ``t0 + k dt``.
    n_steps : int
        Number of steps (any, not only multiples of the chunk).
    u : array_like (n_steps, n_u), optional
        Per-step inputs, row ``k`` for step ``k``; required when ``n_u > 0``.
    bound : float or array_like (n_x,)
        A state entry beyond ``bound`` in magnitude counts as divergence, as
        does any non-finite entry; ``inf`` checks finiteness only.
    state_names : sequence of str (n_x,), optional
        Names of the state entries, for the error message.
    outputs : bool
        Also return the per-step outputs ``y``.

    Returns
    -------
    x : ndarray (n_steps + 1, n_x)
        ``x[0] = x0``; ``x[k]`` is the state at ``t0 + k dt``.
    y : ndarray (n_steps, n_y)
        Only if ``outputs``: row ``k`` from step ``k``.

    Raises
    ------
    SimulationDiverged
        After the chunk in which the first bad state appeared, naming its
        step, time, entry and the last good state.
    ParameterError
        Wrong sizes, a non-finite ``x0`` or ``p``, names of the wrong length.
    """
    s = stepper
    x0 = _vector("x0", x0, s.n_x)
    p = _vector("p", p, s.n_p)
    if int(n_steps) != n_steps or n_steps < 0:
        raise ParameterError("n_steps", n_steps, "a non-negative integer")
    n_steps = int(n_steps)
    if state_names is not None and len(state_names) != s.n_x:
        raise ParameterError("state_names", state_names, f"{s.n_x} names")
    try:
        bound = _numpy.broadcast_to(_numpy.asarray(bound, dtype=float), (s.n_x,))
    except ValueError:
        raise ParameterError("bound", bound, f"a number or {s.n_x} numbers") from None
    if not (bound > 0).all():
        raise ParameterError("bound", bound, "positive bounds (inf: check finiteness only)")
    bounded = bool(_numpy.isfinite(bound).any())
    t0 = float(t0)

    n_chunks = -(-n_steps // s.chunk)
    n_pad = n_chunks * s.chunk
    times = t0 + s.dt * _numpy.arange(n_pad, dtype=float)
    # Row-major (steps, n) arrays hold, step after step, the nonzeros of the
    # chunk's column-major (n, chunk) inputs and outputs: the chunk reads and
    # writes slices of their flat views in place.
    X = _numpy.empty((n_pad + 1, s.n_x))
    X[0] = x0
    Y = _numpy.zeros((n_pad, s.n_y))
    U = _schedule(u, n_steps, n_pad, s.n_u)
    x_flat, y_flat, u_flat = X.reshape(-1), Y.reshape(-1), U.reshape(-1)
    count = _numpy.empty(1)

    call = _caller(s.function)
    call.bind_arg(1, p)
    for c in range(n_chunks):
        k, end = c * s.chunk, (c + 1) * s.chunk
        m = min(s.chunk, n_steps - k)
        count[0] = m
        call.bind_arg(0, x_flat[k * s.n_x : (k + 1) * s.n_x])
        call.bind_arg(2, times[k:end])
        call.bind_arg(3, u_flat[k * s.n_u : end * s.n_u])
        call.bind_arg(4, count)
        call.bind_res(1, x_flat[(k + 1) * s.n_x : (end + 1) * s.n_x])
        call.bind_res(2, y_flat[k * s.n_y : end * s.n_y])
        call()
        new = X[k + 1 : k + 1 + m]
        if not _numpy.isfinite(new).all() or (bounded and (_numpy.abs(new) > bound).any()):
            _raise_diverged(X, k, m, t0, s.dt, bound, state_names)
    X = X[: n_steps + 1]
    return (X, Y[:n_steps]) if outputs else X


def _raise_diverged(X, k, m, t0, dt, bound, names):
    block = X[k + 1 : k + 1 + m]
    bad = ~_numpy.isfinite(block) | (_numpy.abs(block) > bound)
    row = int(_numpy.flatnonzero(bad.any(axis=1))[0])
    step = k + 1 + row
    indices = _numpy.flatnonzero(bad[row]).tolist()
    i = indices[0]
    raise SimulationDiverged(
        step=step,
        time=t0 + step * dt,
        index=i,
        name=None if names is None else str(names[i]),
        value=float(X[step, i]),
        bound=float(bound[i]),
        indices=indices,
        last_time=t0 + (step - 1) * dt,
        last_state=X[step - 1].copy(),
        trajectory=X[:step].copy(),
    )


def _vector(name, value, size):
    a = _numpy.ascontiguousarray(value, dtype=float).reshape(-1)
    if a.size != size:
        raise ParameterError(f"{name}.shape", _numpy.shape(value), f"({size},)")
    bad = _numpy.flatnonzero(~_numpy.isfinite(a))
    if bad.size:
        raise ParameterError(f"{name}[{bad[0]}]", a[bad[0]], "finite values")
    return a


def _schedule(u, n_steps, n_pad, n_u):
    """Per-step inputs padded to whole chunks, C order: the memory layout of the chunk's ``u`` input."""
    U = _numpy.zeros((n_pad, n_u))
    if n_u == 0:
        return U
    if u is None:
        raise ParameterError("u", None, f"per-step inputs of shape ({n_steps}, {n_u})")
    u = _numpy.asarray(u, dtype=float)
    if u.shape != (n_steps, n_u):
        raise ParameterError("u.shape", u.shape, f"({n_steps}, {n_u})")
    U[:n_steps] = u
    if n_steps:
        U[n_steps:] = u[-1]  # skipped steps; any finite value would do
    return U


class _caller:
    """Evaluate a Function on numpy arrays in place: ``FunctionBuffer`` when available, else ``call``.

    Arrays are 1-D and contiguous, holding the nonzeros in column-major
    order; an (n, m) CasADi matrix is a C-ordered (m, n) numpy array.
    The bound arrays must stay alive until the call.
    """

    def __init__(self, function):
        self.function = function
        self.args = [None] * function.n_in()
        self.res = [None] * function.n_out()
        try:
            self.buffer, self.evaluate = function.buffer()
        except (AttributeError, NotImplementedError, RuntimeError):  # CasADi without FunctionBuffer
            self.buffer = None

    def bind_arg(self, i, a):
        self.args[i] = a
        if self.buffer is not None and a.size:
            self.buffer.set_arg(i, a)

    def bind_res(self, i, a):
        self.res[i] = a
        if self.buffer is not None and a.size:
            self.buffer.set_res(i, a)

    def __call__(self):
        if self.buffer is not None:
            self.evaluate()
            return
        f = self.function  # the slower, always available path
        args = [_ca.DM(f.sparsity_in(i), a) for i, a in enumerate(self.args)]
        for i, r in enumerate(f.call(args)):
            if self.res[i] is not None and self.res[i].size:
                self.res[i][:] = r.nonzeros()


# --- building the chunk Function ----------------------------------------------------------


def _step_sizes(step):
    if not isinstance(step, _ca.Function):
        raise ParameterError("step", step, "a casadi.Function")
    if step.n_in() not in (3, 4) or step.n_out() not in (1, 2):
        raise ParameterError(
            "step", step, "a casadi.Function (x, p, t) or (x, p, t, u) -> x_next, optionally with a second output y"
        )

    def column(kind, i, what):
        rows, cols = step.size_in(i) if kind == "in" else step.size_out(i)
        if cols != 1 and rows * cols:
            raise ParameterError(f"step {kind}put {i} ({what}) shape", (rows, cols), "a column (n, 1)")
        return rows * cols

    n_x = column("in", 0, "x")
    n_p = column("in", 1, "p")
    if step.size_in(2) != (1, 1):
        raise ParameterError("step input 2 (t) shape", step.size_in(2), "(1, 1)")
    n_u = column("in", 3, "u") if step.n_in() == 4 else 0
    if column("out", 0, "x_next") != n_x:
        raise ParameterError("step output 0 (x_next) shape", step.size_out(0), f"({n_x}, 1) like x")
    n_y = column("out", 1, "y") if step.n_out() == 2 else 0
    if n_x == 0:
        raise ParameterError("step input 0 (x) shape", step.size_in(0), "at least one state")
    return dict(n_x=n_x, n_p=n_p, n_u=n_u, n_y=n_y)


def _chunk_function(step, chunk, name, n_x, n_p, n_u, n_y):
    """``chunk(x0, p, t, u, n) -> (xf, x, y)``: ``chunk`` gated steps by ``mapaccum`` (module docstring)."""
    x, p, t, u = _ca.MX.sym("x", n_x), _ca.MX.sym("p", n_p), _ca.MX.sym("t"), _ca.MX.sym("u", n_u)
    out = step.call([x, p, t, u] if step.n_in() == 4 else [x, p, t])
    y = _ca.densify(out[1]) if n_y else _ca.MX(0, 1)
    active = _ca.Function(f"{name}_step", [x, p, t, u], [_ca.densify(out[0]), y])
    idle = _ca.Function(f"{name}_idle", [x, p, t, u], [x, _ca.MX.zeros(n_y, 1)])
    gated = _ca.Function.if_else(f"{name}_gated", active, idle)  # (on, x, p, t, u) -> (x_next, y)
    steps = gated.mapaccum(f"{name}_steps", chunk, [1], [0])

    x0, pc, n = _ca.MX.sym("x0", n_x), _ca.MX.sym("p", n_p), _ca.MX.sym("n")
    times, inputs = _ca.MX.sym("t", 1, chunk), _ca.MX.sym("u", n_u, chunk)
    on = _ca.DM(list(range(chunk))).T < n
    X, Y = steps(on, x0, _ca.repmat(pc, 1, chunk), times, inputs)
    return _ca.Function(name, [x0, pc, times, inputs, n], [X[:, -1], X, Y], ["x0", "p", "t", "u", "n"], ["xf", "x", "y"])


def _for_interpreter(step):
    """An SX version of an MX step where possible: CasADi's SX virtual machine is the faster interpreter."""
    if step.is_a("MXFunction"):
        try:
            return step.expand()
        except RuntimeError as e:  # e.g. a call to an external function
            log.debug("keeping %s as MX for the interpreter: %s", step.name(), e)
    return step


def _c_identifier(name):
    ident = re.sub(r"\W", "_", str(name), flags=re.ASCII)
    return ident if ident and not ident[0].isdigit() else f"f_{ident}"


# --- compiling and caching ------------------------------------------------------------------


class _BuildFailed(Exception):
    """Internal: why compiling or loading failed (becomes a warning or a CompilationError)."""


def _compiled(function, name, cache_key, compiler, flags, cache_dir, timeout, extra=()):
    """The compiled ``function``, from the cache or built: ``(function, path, cache_hit, compile_seconds)``."""
    lib, hit, seconds = _build_library(function, name, cache_key, compiler, flags, cache_dir, timeout, extra=extra)
    try:
        return _load(name, lib, function), lib, hit, seconds
    except _BuildFailed as e:
        if not hit:
            raise
        log.warning("%s: rebuilding the cached library, which does not load: %s", name, e)
    lib, hit, seconds = _build_library(function, name, cache_key, compiler, flags, cache_dir, timeout, force=True, extra=extra)
    return _load(name, lib, function), lib, hit, seconds


def compile_source(source: str, name: str, *, flags=DEFAULT_FLAGS, libs=(), compiler=None, cache_dir=None, timeout: float = 600.0) -> Path:
    """A shared library from hand-written C ``source``, through the same cache: its path.

    For C functions loaded with ``casadi.external`` (the feather kernel,
    :mod:`workbench.feather_kernel`). Raises :class:`CompilationError`.
    """
    try:
        return _build_source(str(source), _c_identifier(name), "", compiler, tuple(flags), cache_dir, timeout, libs=tuple(libs))[0]
    except _BuildFailed as e:
        raise CompilationError(f"could not compile {name!r}: {e}") from None


def _build_library(function, name, cache_key, compiler, flags, cache_dir, timeout, force=False, extra=()):
    """Path of a library for ``function``, compiling it unless cached: ``(path, cache_hit, seconds)``."""
    cg = _ca.CodeGenerator(f"{name}.c", {"with_header": False})
    cg.add(function)
    return _build_source(cg.dump(), name, cache_key, compiler, flags, cache_dir, timeout, force, extra=extra)


def _build_source(source, name, cache_key, compiler, flags, cache_dir, timeout, force=False, extra=(), libs=()):
    """Path of a library of C ``source`` (and the ``extra`` (source, flags, libs) objects), unless cached."""
    cc = shutil.which(compiler or os.environ.get("CC") or "gcc")
    if cc is None:
        raise _BuildFailed(f"C compiler {compiler or os.environ.get('CC') or 'gcc'!r} not found on PATH")
    key = _cache_key(source, cache_key, cc, flags, extra, libs)
    directory = Path(cache_dir) if cache_dir is not None else cache_directory()
    lib = directory / f"{name[:64]}-{key[:24]}{_LIB_SUFFIX}"
    meta_path = lib.with_suffix(".json")

    meta = _read_meta(meta_path)
    if not force and meta is not None and meta.get("key") == key and _sha256_file(lib) == meta.get("library_sha256"):
        log.debug("%s: cached library %s", name, lib)
        return lib, True, None
    if lib.exists() or meta_path.exists():
        log.warning("%s: rebuilding the incomplete or damaged cache entry %s", name, lib)

    try:
        directory.mkdir(parents=True, exist_ok=True)
        build = Path(tempfile.mkdtemp(prefix=".build-", dir=directory))
    except OSError as e:
        raise _BuildFailed(f"cache directory {directory} is not writable ({e}); set WORKBENCH_CACHE") from None
    try:
        c_file = build / f"{name}.c"
        c_file.write_text(source)
        out = build / f"{name}{_LIB_SUFFIX}"
        start = time.perf_counter()
        objects, extra_libs = [], []
        for i, (x_source, x_flags, x_libs) in enumerate(extra):
            x_file, x_obj = build / f"extra_{i}.c", build / f"extra_{i}.o"
            x_file.write_text(x_source)
            _run_compiler([cc, *x_flags, "-fPIC", "-c", "-o", str(x_obj), str(x_file)], cc, timeout)
            objects.append(str(x_obj))
            extra_libs += [lib_ for lib_ in x_libs if lib_ not in extra_libs]
        command = [cc, *flags, "-shared", "-fPIC", "-o", str(out), str(c_file), *objects, *libs, *extra_libs, "-lm"]
        log.info("%s: compiling %.0f kB of C: %s", name, len(source) / 1e3, " ".join(command))
        _run_compiler(command, cc, timeout)
        seconds = time.perf_counter() - start
        if not out.is_file():
            raise _BuildFailed(f"{cc} exited normally but wrote no library")
        log.info("%s: compiled in %.1f s -> %s", name, seconds, lib)
        meta = {
            "format": _META_FORMAT,
            "key": key,
            "library_sha256": _sha256_file(out),
            "name": name,
            "cache_key": cache_key,
            "casadi": _ca.__version__,
            "compiler": cc,
            "compiler_version": _compiler_version(cc),
            "flags": list(flags),
            "compile_seconds": round(seconds, 3),
            "c_bytes": len(source),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        try:
            os.replace(out, lib)  # atomic: a reader sees the old file or the new one, never half
            tmp_meta = build / "meta.json"
            tmp_meta.write_text(json.dumps(meta, indent=1))
            os.replace(tmp_meta, meta_path)
        except OSError as e:
            raise _BuildFailed(f"could not write to the cache directory {directory}: {e}") from None
    finally:
        shutil.rmtree(build, ignore_errors=True)
    return lib, False, seconds


def _run_compiler(command, cc, timeout):
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise _BuildFailed(f"{cc} took more than {timeout:g} s") from None
    except OSError as e:
        raise _BuildFailed(f"could not run {cc}: {e}") from None
    if done.returncode != 0:
        tail = "\n".join((done.stderr or done.stdout).strip().splitlines()[-15:])
        raise _BuildFailed(f"{cc} failed with exit status {done.returncode}:\n{tail}")


def _load(fname, lib, function):
    """``casadi.external`` of the library, checked against the Function it was built from."""
    try:
        f = _ca.external(fname, str(lib))
    except RuntimeError as e:
        raise _BuildFailed(f"could not load {lib}: {str(e).strip().splitlines()[-1]}") from None
    same = f.n_in() == function.n_in() and f.n_out() == function.n_out()
    same = same and all(f.sparsity_in(i) == function.sparsity_in(i) for i in range(f.n_in()))
    same = same and all(f.sparsity_out(i) == function.sparsity_out(i) for i in range(f.n_out()))
    if not same:
        raise _BuildFailed(f"{lib} does not hold the expected function {function}")
    return f


def _cache_key(source, cache_key, cc, flags, extra=(), libs=()):
    parts = {
        "code_version": CODE_VERSION,
        "casadi": _ca.__version__,
        "compiler": cc,
        "compiler_version": _compiler_version(cc),
        "flags": list(flags),
        "platform": [sys.platform, platform.machine()],
        "cpu": _cpu_fingerprint() if any("native" in f for f in flags) else "",
        "cache_key": cache_key,
        "source_sha256": hashlib.sha256(source.encode()).hexdigest(),
    }
    if extra or libs:  # (absent before extra sources existed: older cache entries keep their keys)
        parts["libs"] = list(libs)
        parts["extra"] = [[hashlib.sha256(src.encode()).hexdigest(), list(fl), list(lb)] for src, fl, lb in extra]
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


@lru_cache(maxsize=None)
def _compiler_version(cc):
    try:
        done = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return (done.stdout or done.stderr).strip().splitlines()[0]
    except (OSError, subprocess.SubprocessError, IndexError):
        return "unknown"


@lru_cache(maxsize=None)
def _cpu_fingerprint():
    """The CPU model and feature flags (what ``-march=native`` compiles for)."""
    try:
        info = Path("/proc/cpuinfo").read_text()
        fields = dict(re.findall(r"^(model name|flags|Features|CPU part)\s*:\s*(.*)$", info, flags=re.MULTILINE))
        return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()
    except OSError:
        return platform.processor() or platform.machine()


def _read_meta(path):
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) and meta.get("format") == _META_FORMAT else None


def _sha256_file(path):
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None
