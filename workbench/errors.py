"""Typed errors: each names what was wrong, where, and what was expected."""

from __future__ import annotations

import math


class WorkbenchError(Exception):
    """Base class of every error the workbench raises on purpose."""


class ParameterError(WorkbenchError, ValueError):
    """A function argument or model parameter is outside what the model allows.

    Attributes
    ----------
    parameter : str
        The parameter's name, as the caller spells it.
    value : object
        The offending value.
    expected : str
        What would have been accepted.
    """

    def __init__(self, parameter: str, value, expected: str):
        self.parameter = parameter
        self.value = value
        self.expected = expected
        super().__init__(f"{parameter} = {value!r}: expected {expected}")


class DataFileError(WorkbenchError, ValueError):
    """A data file (a bird, a scenario, a sweep spec: :mod:`workbench.files`) is malformed.

    Attributes
    ----------
    path : str
        The file that was read.
    field : str
        The dotted name of the offending field (``"lift.points"``), or ``""``
        when the file as a whole is unreadable.
    expected : str
        What the loader expected to find there.
    found : object
        What it found (None when the field is missing).
    """

    def __init__(self, path, field: str, expected: str, found=None):
        self.path = str(path)
        self.field = field
        self.expected = expected
        self.found = found
        where = f"{self.path}: {field}" if field else self.path
        tail = "" if found is None else f", found {found!r}"
        super().__init__(f"{where}: expected {expected}{tail}")


class BirdFileError(DataFileError):
    """A bird file is malformed (the attributes of :class:`DataFileError`).

    :class:`workbench.path.PathFileError` (a scenario file) is one too, so
    ``except BirdFileError`` catches both kinds of file a flight reads.
    """


class SweepSpecError(DataFileError):
    """A sweep spec (``workbench sweep SPEC.toml``, :mod:`workbench.sweep`) is malformed.

    The attributes of :class:`DataFileError`: ``path`` (the spec file),
    ``field`` (the dotted field, ``"parameters.lift.x3_deg"``; ``""`` for the
    file as a whole), ``expected`` and ``found``.
    """


class CompilationError(WorkbenchError, RuntimeError):
    """The chunk Function could not be compiled or loaded and ``mode="compiled"`` was asked for."""


class CompilationWarning(UserWarning):
    """``mode="auto"`` fell back to CasADi's interpreter; the message says why."""


class SimulationDiverged(WorkbenchError, RuntimeError):
    """A rollout produced a non-finite state or one beyond the caller's bound.

    Attributes
    ----------
    step : int
        Row of the trajectory holding the first bad state: the number of
        steps taken when it appeared (1 = after the first step).
    time : float
        Time of that state (s): ``t0 + step dt``.
    index : int
        First bad entry of that state.
    name : str or None
        Its name, from the caller's ``state_names``.
    value : float
        Its value (NaN, infinite, or beyond ``bound``).
    bound : float
        The bound it was checked against (``inf``: only finiteness).
    indices : list of int
        Every bad entry of that state.
    last_time : float
        Time of the last good state (s).
    last_state : ndarray (n_x,)
        The last good state (finite and within the bound).
    trajectory : ndarray (step, n_x)
        The good part of the trajectory, rows 0 to ``step - 1``.
    """

    def __init__(self, step, time, index, name, value, bound, indices, last_time, last_state, trajectory):
        self.step = step
        self.time = time
        self.index = index
        self.name = name
        self.value = value
        self.bound = bound
        self.indices = list(indices)
        self.last_time = last_time
        self.last_state = last_state
        self.trajectory = trajectory
        label = f"x[{index}]" + (f" ({name})" if name else "")
        what = "is not finite" if not math.isfinite(value) else f"exceeds the bound {bound:g} in magnitude"
        more = f" (bad entries: {self.indices})" if len(self.indices) > 1 else ""
        super().__init__(
            f"simulation diverged at t = {time:.6g} s (step {step}): {label} = {value:g} {what}{more}; "
            f"last good state at t = {last_time:.6g} s"
        )
