"""Parameter sweeps of the flight synthesis on Dask (issue 15): ``workbench sweep SPEC.toml``.

A **sweep spec** is a TOML file: one bird or several, a scenario (or only its
first wingbeats), and parameters, each a list of values or a range. The
cases are the Cartesian product of the parameters' values (and the birds);
each case is one :func:`workbench.synthesis.synthesize` run, a task on
``dask.distributed``::

    format_version = 1
    name = "eagle-cruise-x3-wv"            # optional: the file's name without .toml
    description = "..."                     # optional
    birds = ["eagle"]                       # or bird = "eagle"; bundled names or bird file paths
    scenario = "eagle-cruise"               # a bundled scenario or a scenario file
    max_beats = 1                           # optional: the scenario's first beat(s) only
    mode = "auto"                           # optional: the simulator's path (workbench simulate --mode)

    [parameters]
    lift.x3_deg = [10, 15, 20]              # a list of values ...
    w_v = { start = 5, stop = 50, num = 4 } # ... or a range: num values, both ends included
    seed = { start = 0, stop = 3, step = 1 }#     or start, start + step, ... up to stop
    iterations = 200                        # one value: the same in every case

Relative file paths are read from the spec's folder. The parameters (a
parameter left out keeps the bird file's value or the synthesis's default):

* ``lift.x0_deg`` ... ``lift.x4_deg``, ``lift.x0_cl`` ... ``lift.x4_cl``:
  the angle (deg) and lift coefficient of the lift curve's characteristic
  points x0..x4 (§4.4, Figure 8, Table 2; x3 is the stall point);
  ``drag.y0_deg`` ... ``drag.y2_cd`` the drag curve's y0..y2
  (:meth:`workbench.birds.Bird.with_curves` checks them as a bird file would);
* ``w_p``, ``w_v``, ``w_r``, ``w_w``, ``w_u``, ``w_f``: objective weights
  replacing the bird file's (§5.1; ``SynthesisSettings.weights``) and
  ``power_weight`` (w_P, beyond the paper);
* ``time_step_multiple``: the simulator's step, times the bird file's
  (``SynthesisSettings.time_step_multiple``; how far a larger step moves
  the flights, and how much faster it flies them);
* ``seed``, ``iterations`` (annealing iterations per wingbeat), ``optimizer``
  (one of :data:`workbench.optimize.OPTIMIZERS`, as ``fly --optimizer``);
* ``extra_drag``: true flies the bird with the induced and body drag
  (its file's ``[extra_drag]`` table, else Pennycuick's,
  :meth:`Bird.with_extra_drag`), false with the paper's feathers only.

:func:`load_spec` checks the whole spec before anything runs (every value,
every bird and scenario file, every edited curve and every setting a case
will use): a malformed spec raises :class:`workbench.errors.SweepSpecError`
naming the file, the dotted field and what was expected.

**The case's key** (:attr:`Case.key`) is a SHA-256 over the bird file's
bytes, the scenario file's bytes, ``max_beats``, ``mode``, the case's
parameters, the package version and a digest of the source of every module
the synthesis imports (:func:`physics_digest`). Each finished case is
written to ``OUT/cases/<key>.json`` (atomically: a temporary file renamed)
as soon as the client hears of it, so a rerun skips it and a killed run
resumes where it stopped; a change to the physics code or to a data file
gives new keys, and the old results are no longer read.

**Running** (:func:`run_sweep`): a ``LocalCluster`` on this machine by
default (``workers`` processes of one thread each), or any
``distributed.Client`` (a real cluster's scheduler address on the command
line). A case whose synthesis raises is recorded as ``failed`` with the
error's type and message and the others go on; a case whose worker dies is
rescheduled by the scheduler on another worker (its
``distributed.scheduler.allowed-failures``), and each case is submitted
once under its key, so no case is run twice or listed twice. A failed case
is finished too: a rerun skips it unless ``retry_failed``.

**Results**: ``OUT/sweep.parquet`` and ``OUT/sweep.csv``, one row per case
(:func:`table`: the parameters as columns, then the summary's numbers,
status and error), and ``OUT/sweep-<parameter>.png`` for each parameter
that varies, against the main numbers (:func:`plot`, :func:`write_plots`).

Dask, pandas and pyarrow are imported only inside the functions that need
them (``pip install -e ".[sweep]"``), so ``import workbench`` stays light.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
import socket
import time
import traceback
from pathlib import Path
from typing import Callable

from workbench.errors import DataFileError, ParameterError, SweepSpecError
from workbench.files import DataFileReader, is_path, parse_toml

__all__ = [
    "SPEC_FORMAT_VERSION",
    "CASE_FORMAT_VERSION",
    "PARAMETERS",
    "MAIN_NUMBERS",
    "SweepSpec",
    "Case",
    "load_spec",
    "parse_spec",
    "bundled_specs",
    "cases",
    "case_bird",
    "run_case",
    "run_sweep",
    "finished_records",
    "table",
    "plot",
    "write_plots",
    "physics_digest",
]

#: The spec format this module reads (the spec's ``format_version``).
SPEC_FORMAT_VERSION = 1
#: Version of a case's key and record layout (part of the key: a new layout runs every case again).
CASE_FORMAT_VERSION = 1
#: The most cases one spec may ask for, and the most values one range may give.
MAX_CASES = 10_000
MAX_RANGE = 10_000
#: The simulator paths a spec's ``mode`` takes (:func:`workbench.simulate.build`).
MODES = ("auto", "compiled", "interpreted", "numpy")
#: Dask's retries of a task that raised outside the case's own work (the case's own errors are recorded, not retried).
RETRIES = 2
#: How long a client waits for a given scheduler to answer (s).
SCHEDULER_TIMEOUT_S = 20
#: The numbers the plots show, one panel each.
MAIN_NUMBERS = ("cruise_wingbeat_frequency_hz", "max_deviation_m", "final_speed_error_m_per_s", "mean_E")
#: The summary numbers of a case that become the table's columns, after the parameters.
SUMMARY_NUMBERS = (
    "beats", "cruise_wingbeat_frequency_hz", "pennycuick_1996_hz", "max_deviation_m", "final_deviation_m", "final_speed_error_m_per_s",
    "total_E", "mean_E", "cruise_mechanical_power_w", "strouhal_number", "synthesis_wall_time_s",
)  # fmt: skip
#: Axis labels of the numbers and the settings.
LABELS = {
    "cruise_wingbeat_frequency_hz": "cruise wingbeat frequency (Hz)",
    "max_deviation_m": "largest distance from the path (m)",
    "final_speed_error_m_per_s": "speed error at the end (m/s)",
    "mean_E": "mean E per wingbeat",
    "total_E": "E summed over the wingbeats",
    "cruise_mechanical_power_w": "cruise joint power (W)",
    "wall_time_s": "wall time of the case (s)",
    "cpu_time_s": "CPU time of the case (s)",
}
_SPEC_KEYS = ("format_version", "name", "description", "bird", "birds", "scenario", "max_beats", "mode", "parameters")
_RANGE_KEYS = ("start", "stop", "num", "step")
_CASES = "cases"
_TABLE = "sweep"


# --- the parameters ----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ParameterKind:
    """What one sweep parameter takes: ``kind`` "number", "integer", "text" or "flag", within ``[lo, hi]`` or one of ``choices``."""

    name: str
    what: str
    kind: str
    lo: float = -math.inf
    hi: float = math.inf
    choices: tuple = ()


def _parameter_kinds() -> dict[str, ParameterKind]:
    from workbench.birds import DRAG_POINTS, LIFT_POINTS, MAX_COEFFICIENT, ObjectiveWeights
    from workbench.optimize import OPTIMIZERS
    from workbench.synthesis import MAX_TIME_STEP_MULTIPLE

    kinds = {}
    for curve, points, coefficient, lo in (("lift", LIFT_POINTS, "cl", -MAX_COEFFICIENT), ("drag", DRAG_POINTS, "cd", 0.0)):
        for point in points:
            angle, value = f"{curve}.{point}_deg", f"{curve}.{point}_{coefficient}"
            kinds[angle] = ParameterKind(angle, f"the angle of attack of the {curve} curve's point {point} (deg)", "number", -90.0, 90.0)
            kinds[value] = ParameterKind(value, f"the {coefficient} of the {curve} curve's point {point}", "number", lo, MAX_COEFFICIENT)
    for field in dataclasses.fields(ObjectiveWeights):
        kinds[field.name] = ParameterKind(field.name, f"the objective weight {field.name} (section 5.1)", "number", 0.0)
    kinds["power_weight"] = ParameterKind("power_weight", "the power term's weight w_P (0: the paper's E)", "number", 0.0)
    kinds["time_step_multiple"] = ParameterKind("time_step_multiple", "the simulator's step, times the bird file's (Table 2)", "number", 0.0, MAX_TIME_STEP_MULTIPLE)
    kinds["seed"] = ParameterKind("seed", "the annealing seed", "integer", 0, 2**32 - 1)
    kinds["iterations"] = ParameterKind("iterations", "annealing iterations per wingbeat", "integer", 1, 1_000_000)
    kinds["optimizer"] = ParameterKind("optimizer", "the optimizer of each wingbeat", "text", choices=tuple(OPTIMIZERS))
    kinds["extra_drag"] = ParameterKind("extra_drag", "whether the bird flies with the induced and body drag", "flag")
    return kinds


#: Every parameter a spec may vary, by name.
PARAMETERS: dict[str, ParameterKind] = _parameter_kinds()
_WEIGHTS = ("w_p", "w_v", "w_r", "w_w", "w_u", "w_f")


def _curve_edit(name: str) -> tuple[str, int, int] | None:
    """``("lift", point index, 0 angle / 1 coefficient)`` of a curve parameter, None for the others."""
    from workbench.birds import DRAG_POINTS, LIFT_POINTS

    curve, dot, rest = name.partition(".")
    if not dot or curve not in ("lift", "drag"):
        return None
    point, _, unit = rest.partition("_")
    names = LIFT_POINTS if curve == "lift" else DRAG_POINTS
    return curve, names.index(point), 0 if unit == "deg" else 1


# --- the spec -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A sweep spec, checked (:func:`load_spec`): birds, scenario, and each parameter's values in the file's order."""

    path: str  #: the spec file
    name: str
    description: str
    birds: tuple  #: as the spec names them (a bundled name, or a bird file's path resolved from the spec's folder)
    bird_files: tuple  #: the file each was read from
    scenario: str  #: a bundled name, or a scenario file's resolved path
    scenario_file: str  #: the file it was read from
    max_beats: int | None
    mode: str
    parameters: tuple  #: ``((name, (value, ...)), ...)``

    @property
    def varied(self) -> tuple[str, ...]:
        """The columns whose values differ between cases: the parameters with more than one value, and ``bird`` for several birds."""
        names = tuple(name for name, values in self.parameters if len(values) > 1)
        return (("bird",) if len(self.birds) > 1 else ()) + names

    def values(self, name: str) -> tuple:
        """The values of a parameter (or of ``bird``)."""
        if name == "bird":
            return tuple(_bird_label(b) for b in self.birds)
        return dict(self.parameters)[name]

    @property
    def n_cases(self) -> int:
        return len(self.birds) * math.prod(len(values) for _, values in self.parameters)


def bundled_specs() -> tuple[str, ...]:
    """Names of the example specs shipped with the workbench (``birds/sweeps/*.toml``), sorted."""
    folder = _bundled_folder()
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml")))


def _bundled_folder():
    from workbench.birds import bundled_folder

    return bundled_folder().joinpath("sweeps")


def load_spec(name_or_path) -> SweepSpec:
    """Read and check a sweep spec: a bundled one's name (:func:`bundled_specs`) or a ``.toml`` file's path.

    Raises
    ------
    SweepSpecError
        For an unreadable file, an unknown key or parameter, a value of the
        wrong type or out of range, an empty list, a malformed range, a bird
        or scenario that does not load, an edited curve a bird file would not
        accept, a setting the synthesis refuses, or more than
        :data:`MAX_CASES` cases; naming the file, the field and what was expected.
    """
    if is_path(name_or_path):
        path = Path(name_or_path)
        try:
            raw = path.read_bytes()
        except OSError as e:
            raise SweepSpecError(path, "", "a readable sweep spec (.toml)", f"{type(e).__name__}: {e.strerror}") from None
        return parse_spec(parse_toml(str(path), raw, SweepSpecError), str(path))
    name = str(name_or_path)
    names = bundled_specs()
    if name not in names:
        close = difflib.get_close_matches(name, list(names), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SweepSpecError(name, "", f"a bundled sweep spec ({', '.join(names) or 'none'}){hint} or a path to a .toml file")
    resource = _bundled_folder() / f"{name}.toml"
    return parse_spec(parse_toml(str(resource), resource.read_bytes(), SweepSpecError), str(resource))


def parse_spec(data: dict, path: str = "<spec>") -> SweepSpec:
    """A :class:`SweepSpec` from a spec's parsed tables (as :func:`load_spec`; relative paths are read from ``path``'s folder)."""
    return _SpecReader(path, data).spec()


def _bird_label(bird: str) -> str:
    return Path(bird).stem if is_path(bird) else bird


class _SpecReader(DataFileReader):
    """Reads one parsed sweep spec (the data files' reader, :mod:`workbench.files`, with the spec's schema)."""

    error = SweepSpecError

    def __init__(self, path: str, data: dict):
        super().__init__(path, data)
        self.folder = Path(path).parent if path and not path.startswith("<") else Path.cwd()

    def resolve(self, name: str) -> str:
        """A bundled name as it is; a relative file path from the spec's folder."""
        if not is_path(name):
            return name
        p = Path(name)
        return str(p if p.is_absolute() else self.folder / p)

    def spec(self) -> SweepSpec:
        self.check_keys(self.data, _SPEC_KEYS)
        version = self.data.get("format_version")
        if version is None:
            self.fail("format_version", f"format_version = {SPEC_FORMAT_VERSION} (the field is missing)")
        if isinstance(version, bool) or version != SPEC_FORMAT_VERSION:
            self.fail("format_version", f"{SPEC_FORMAT_VERSION} (the version this reader reads)", version)
        stem = Path(self.path).stem
        name = self.string(self.data, "", "name") if "name" in self.data else stem
        description = self.string(self.data, "", "description") if "description" in self.data else ""
        birds, bird_objects = self.birds()
        scenario, scenario_file = self.scenario()
        max_beats = None
        if "max_beats" in self.data:
            max_beats = self.integer("max_beats", self.data["max_beats"], "wingbeats to synthesize (1: the scenario's first beat alone)", 1, 100_000)
        mode = self.string(self.data, "", "mode") if "mode" in self.data else "auto"
        if mode not in MODES:
            self.fail("mode", f"the simulator's path, one of {', '.join(MODES)}", mode)
        parameters = self.parameters()
        n = len(birds) * math.prod(len(v) for _, v in parameters)
        if n > MAX_CASES:
            self.fail("parameters", f"at most {MAX_CASES} cases (birds times every parameter's values)", n)
        self.check_curves(bird_objects, parameters)
        self.check_settings(parameters)
        return SweepSpec(
            self.path, name, description, tuple(birds), tuple(b.path for b in bird_objects), scenario, scenario_file, max_beats, mode, parameters
        )

    # -- birds and scenario ----------------------------------------------------------

    def birds(self):
        from workbench.birds import available_birds, load_bird

        if "bird" in self.data and "birds" in self.data:
            self.fail("birds", "either bird = NAME or birds = [NAME, ...], not both", self.data["birds"])
        if "bird" in self.data:
            entries, field = [(self.string(self.data, "", "bird", "a bird: a bundled name or a bird file path"), "bird")], "bird"
        else:
            raw = self.data.get("birds")
            if raw is None:
                self.fail("birds", "bird = NAME or birds = [NAME, ...]: bundled birds or bird file paths (the field is missing)")
            if not isinstance(raw, list) or not raw:
                self.fail("birds", "a non-empty list of birds: bundled names or bird file paths", raw)
            entries, field = [], "birds"
            for i, entry in enumerate(raw):
                if not isinstance(entry, str) or not entry.strip():
                    self.fail(f"birds[{i}]", "a bird: a bundled name or a bird file path", entry)
                entries.append((entry, f"birds[{i}]"))
        names, objects = [], []
        for entry, where in entries:
            resolved = self.resolve(entry)
            try:
                bird = load_bird(resolved)
            except DataFileError as e:
                if not is_path(entry):
                    self.fail(where, f"a bundled bird, one of {', '.join(available_birds())}, or a bird file path (.toml)", entry)
                self.fail(where, f"a bird file that loads ({e})", entry)
            names.append(resolved)
            objects.append(bird)
        labels = [_bird_label(n) for n in names]
        for i, label in enumerate(labels):
            if labels.index(label) != i:
                self.fail(field, f"distinct birds ({label!r} is named twice)", [e for e, _ in entries])
        return names, objects

    def scenario(self) -> tuple[str, str]:
        from workbench.path import available_scenarios, load_scenario

        entry = self.string(self.data, "", "scenario", "a scenario: a bundled name (eagle-cruise) or a scenario file path")
        resolved = self.resolve(entry)
        try:
            scenario = load_scenario(resolved)
        except DataFileError as e:
            if not is_path(entry):
                close = difflib.get_close_matches(entry, available_scenarios(), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail("scenario", f"a bundled scenario{hint} (birds/paths/) or a scenario file path (.toml)", entry)
            self.fail("scenario", f"a scenario file that loads ({e})", entry)
        return resolved, scenario.source

    # -- parameters --------------------------------------------------------------------

    def parameters(self) -> tuple:
        table = self.data.get("parameters", {})
        if not isinstance(table, dict):
            self.fail("parameters", "a table [parameters] of parameter = values", table)
        flat = []
        for key, raw in table.items():
            if key in ("lift", "drag") and isinstance(raw, dict):  # lift.x3_deg = [...] written as a dotted key
                flat += [(f"{key}.{sub}", value) for sub, value in raw.items()]
            else:
                flat.append((key, raw))
        out = []
        for name, raw in flat:
            field = f"parameters.{name}"
            if name not in PARAMETERS:
                close = difflib.get_close_matches(name, list(PARAMETERS), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                self.fail(field, f"a sweep parameter (one of {', '.join(PARAMETERS)}){hint}")
            out.append((name, self.values(field, raw, PARAMETERS[name])))
        return tuple(out)

    def values(self, field: str, raw, kind: ParameterKind) -> tuple:
        """A parameter's values: a list, one value, or a range table; distinct, each of its kind."""
        if isinstance(raw, dict):
            values = self.range(field, raw, kind)
        elif isinstance(raw, list):
            if not raw:
                self.fail(field, f"at least one value of {kind.what} (the list is empty)", raw)
            values = tuple(self.value(f"{field}[{i}]", v, kind) for i, v in enumerate(raw))
        else:
            values = (self.value(field, raw, kind),)
        for i, v in enumerate(values):
            if values.index(v) != i:
                self.fail(field, f"distinct values of {kind.name} ({v!r} is given twice)", raw)
        return values

    def value(self, field: str, raw, kind: ParameterKind):
        if kind.kind == "number":
            return self.number(field, raw, kind.what, kind.lo, kind.hi)
        if kind.kind == "integer":
            return self.integer(field, raw, kind.what, int(kind.lo), int(kind.hi))
        if kind.kind == "flag":
            if not isinstance(raw, bool):
                self.fail(field, f"{kind.what}: true or false", raw)
            return raw
        if not isinstance(raw, str) or raw not in kind.choices:
            close = difflib.get_close_matches(str(raw), list(kind.choices), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            self.fail(field, f"{kind.what}: one of {', '.join(kind.choices)}{hint}", raw)
        return raw

    def range(self, field: str, raw: dict, kind: ParameterKind) -> tuple:
        """``{start, stop, num}`` (num values, both ends included) or ``{start, stop, step}`` (start, start + step, ... up to stop)."""
        shape = "a range { start = ..., stop = ..., num = N } or { start = ..., stop = ..., step = ... }"
        if kind.kind not in ("number", "integer"):
            self.fail(field, f"a list of values of {kind.what} (a range is for numbers)", raw)
        self.check_keys(raw, _RANGE_KEYS, field)
        for key in ("start", "stop"):
            if key not in raw:
                self.fail(f"{field}.{key}", f"{shape} (the field is missing)")
        if ("num" in raw) == ("step" in raw):
            self.fail(field, f"{shape}: one of num and step", raw)
        start = self.number(f"{field}.start", raw["start"], f"{kind.what}, start")
        stop = self.number(f"{field}.stop", raw["stop"], f"{kind.what}, stop")
        if stop < start:
            self.fail(field, f"{shape} with start <= stop", raw)
        if "num" in raw:
            num = self.integer(f"{field}.num", raw["num"], "the number of values", 1, MAX_RANGE)
            values = [start] if num == 1 else [start + (stop - start) * k / (num - 1) for k in range(num)]
        else:
            step = self.number(f"{field}.step", raw["step"], "the step between values", 0.0, lo_open=True)
            count = math.floor((stop - start) / step * (1 + 1e-12) + 1e-9) + 1
            if count > MAX_RANGE:
                self.fail(field, f"{shape} giving at most {MAX_RANGE} values", count)
            values = [start + k * step for k in range(count)]
        values = [round(v, 10) for v in values]  # 0.1 + 2 * 0.1 as 0.3, for the table and the plots' labels
        if kind.kind == "integer":
            if any(v != int(v) for v in values):
                self.fail(field, f"{shape} of whole numbers ({kind.name} is an integer)", raw)
            values = [int(v) for v in values]
        return tuple(self.value(field, v, kind) for v in values)

    # -- what the cases will ask of the bird and the synthesis ---------------------------

    def check_curves(self, birds, parameters) -> None:
        """Every bird with every combination of curve values must be a curve a bird file could hold."""
        edits = [(name, values) for name, values in parameters if _curve_edit(name)]
        if not edits:
            return
        for bird in birds:
            for combination in itertools.product(*(values for _, values in edits)):
                chosen = dict(zip((n for n, _ in edits), combination))
                try:
                    _edited_bird(bird, chosen)
                except ParameterError as e:
                    names = ", ".join(f"parameters.{n}" for n in chosen)
                    self.fail(names, f"characteristic points a bird file would accept for {bird.name}: {e.expected}", chosen)

    def check_settings(self, parameters) -> None:
        """Every combination of optimizer and power weight, and every step multiple, must be one the synthesis takes."""
        from workbench.synthesis import SynthesisSettings

        given = dict(parameters)
        for multiple in given.get("time_step_multiple", ()):
            try:
                SynthesisSettings(time_step_multiple=multiple, workers=1)
            except ParameterError as e:
                self.fail("parameters.time_step_multiple", e.expected, multiple)
        optimizers, powers = given.get("optimizer", ("anneal",)), given.get("power_weight", (0.0,))
        for optimizer, power in itertools.product(optimizers, powers):
            try:
                SynthesisSettings(optimizer=optimizer, power_weight=power, workers=1)
            except ParameterError as e:
                self.fail(f"parameters.{e.parameter}", e.expected, {"optimizer": optimizer, "power_weight": power})


# --- the cases -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Case:
    """One synthesis run of a sweep: a bird, the scenario, and one value of each parameter; :attr:`key` names it."""

    bird: str  #: a bundled name, or a bird file's path
    scenario: str  #: a bundled name, or a scenario file's path
    max_beats: int | None
    mode: str
    parameters: tuple  #: ``((name, value), ...)`` in the spec's order
    key: str  #: the case's hash (module docstring)

    @property
    def bird_label(self) -> str:
        return _bird_label(self.bird)

    @property
    def scenario_label(self) -> str:
        return Path(self.scenario).stem if is_path(self.scenario) else self.scenario

    def value(self, name: str, default=None):
        return dict(self.parameters).get(name, default)

    def settings(self):
        """The :class:`workbench.synthesis.SynthesisSettings` of this case (one annealing thread: a Dask worker is one core)."""
        from workbench.synthesis import SynthesisSettings

        p = dict(self.parameters)
        weights = {w: p[w] for w in _WEIGHTS if w in p}
        return SynthesisSettings(
            iterations=p.get("iterations", SynthesisSettings.iterations), seed=p.get("seed", 0), workers=1, max_beats=self.max_beats,
            optimizer=p.get("optimizer", "anneal"), weights=weights or None, power_weight=p.get("power_weight", 0.0),
            time_step_multiple=p.get("time_step_multiple"),
        )  # fmt: skip

    def label(self, names=None) -> str:
        """``"eagle lift.x3_deg=15 w_v=10"``: the bird and the parameters named (default all)."""
        shown = [(n, v) for n, v in self.parameters if names is None or n in names]
        return " ".join([self.bird_label] + [f"{n}={_text(v)}" for n, v in shown])


def _text(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value).lower() if isinstance(value, bool) else str(value)


def _file_digest(path) -> str:
    """SHA-256 of a file's bytes (a bundled resource or a path)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _package_version() -> str:
    from workbench import __version__

    return __version__


_PHYSICS_DIGEST: str | None = None


def physics_digest() -> str:
    """SHA-256 over the source of every workbench module :mod:`workbench.synthesis` imports, at any depth (part of a case's key).

    The modules are found by reading the imports (:mod:`ast`), so the digest
    does not depend on what else a process has imported: a change to the
    physics, the objective, the optimizers or the summaries gives every case
    a new key; one to the command line, the plots or this module does not.
    """
    global _PHYSICS_DIGEST
    if _PHYSICS_DIGEST is None:
        root = Path(__file__).resolve().parent
        digest = hashlib.sha256()
        for name, path in sorted(_imported_modules("workbench.synthesis", root).items()):
            digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
        _PHYSICS_DIGEST = digest.hexdigest()
    return _PHYSICS_DIGEST


def _module_file(name: str, root: Path) -> Path | None:
    parts = name.split(".")[1:]
    if not parts:
        return None
    base = root.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_modules(start: str, root: Path) -> dict[str, Path]:
    """``{module: file}`` of ``start`` and every workbench module it imports, at the top or inside functions, at any depth."""
    seen: dict[str, Path] = {}
    todo = [start]
    while todo:
        name = todo.pop()
        path = _module_file(name, root)
        if name in seen or path is None:
            continue
        seen[name] = path
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                    module = f"{base}.{node.module}" if node.module else base
                else:
                    module = node.module or ""
                todo += [module] + [f"{module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                todo += [a.name for a in node.names]
        todo = [m for m in todo if m.startswith("workbench.")]
    return seen


def _case_key(bird_file: str, scenario_file: str, spec: SweepSpec, parameters: tuple) -> str:
    payload = {
        "case_format": CASE_FORMAT_VERSION,
        "workbench": _package_version(),
        "physics": physics_digest(),
        "bird_file_sha256": _file_digest(bird_file),
        "scenario_file_sha256": _file_digest(scenario_file),
        "max_beats": spec.max_beats,
        "mode": spec.mode,
        "parameters": {name: value for name, value in sorted(parameters)},
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]


def cases(spec: SweepSpec) -> list[Case]:
    """The spec's cases: every bird with every combination of the parameters' values (the last parameter varying fastest)."""
    names = [name for name, _ in spec.parameters]
    out, seen = [], {}
    for bird, bird_file in zip(spec.birds, spec.bird_files):
        for combination in itertools.product(*(values for _, values in spec.parameters)):
            parameters = tuple(zip(names, combination))
            key = _case_key(bird_file, spec.scenario_file, spec, parameters)
            case = Case(bird, spec.scenario, spec.max_beats, spec.mode, parameters, key)
            if key in seen:  # two names of one bird file: the same case twice
                raise SweepSpecError(spec.path, "birds", f"birds whose files differ ({seen[key].bird!r} and {bird!r} are the same file)")
            seen[key] = case
            out.append(case)
    return out


# --- one case (on a worker) ----------------------------------------------------------------


def _edited_bird(bird, parameters: dict):
    """``bird`` with the curve points and the extra drag the parameters set (the weights and settings go to the synthesis)."""
    points = {"lift": [list(p) for p in bird.lift_points_deg], "drag": [list(p) for p in bird.drag_points_deg]}
    edited = set()
    for name, value in parameters.items():
        edit = _curve_edit(name)
        if edit:
            curve, index, column = edit
            points[curve][index][column] = float(value)
            edited.add(curve)
    if edited:
        bird = bird.with_curves(**{curve: [tuple(p) for p in points[curve]] for curve in edited})
    if "extra_drag" in parameters:
        if not parameters["extra_drag"]:
            bird = bird.with_extra_drag(None)
        elif bird.extra_drag is None:
            bird = bird.with_extra_drag()
    return bird


def case_bird(case: Case):
    """The :class:`workbench.birds.Bird` a case flies: its file, with the case's curve points and extra drag."""
    from workbench.birds import load_bird

    return _edited_bird(load_bird(case.bird), dict(case.parameters))


_SIMULATORS: dict = {}


def _simulator(bird, mode: str, settings=None):
    """One simulator per bird, mode and step in a worker process (a few kept): its cases share it (:func:`workbench.synthesis.synthesis_simulator`)."""
    from workbench import synthesis

    dt = (settings or synthesis.SynthesisSettings()).time_step(bird)
    key = (hashlib.sha256(repr(bird).encode()).hexdigest(), mode, dt)
    if key not in _SIMULATORS:
        if len(_SIMULATORS) >= 8:
            _SIMULATORS.pop(next(iter(_SIMULATORS)))
        _SIMULATORS[key] = synthesis.synthesis_simulator(bird, settings, mode=mode)
    return _SIMULATORS[key]


def summary_numbers(summary: dict) -> dict:
    """The table's numbers of one synthesis summary (:func:`workbench.results.summarize`)."""
    energies = [b["E"] for b in summary.get("per_beat", [])]
    return {
        "flight_status": summary["status"],
        "beats": summary["beats"],
        "cruise_wingbeat_frequency_hz": summary["cruise_wingbeat_frequency_hz"],
        "pennycuick_1996_hz": summary["reference"]["pennycuick_1996_hz"],
        "max_deviation_m": summary["max_deviation_m"],
        "final_deviation_m": summary["final_deviation_m"],
        "final_speed_error_m_per_s": summary["final_speed_error_m_per_s"],
        "total_E": float(sum(energies)) if energies else None,
        "mean_E": float(sum(energies) / len(energies)) if energies else None,
        "cruise_mechanical_power_w": summary.get("cruise_mechanical_power_w"),
        "strouhal_number": summary.get("strouhal_number"),
        "synthesis_wall_time_s": summary["wall_time_s"],
    }


def _identity(case: Case) -> dict:
    return {
        "format_version": CASE_FORMAT_VERSION, "key": case.key, "bird": case.bird_label, "bird_file": case.bird, "scenario": case.scenario_label,
        "scenario_file": case.scenario, "max_beats": case.max_beats, "mode": case.mode, "parameters": dict(case.parameters),
    }  # fmt: skip


def run_case(case: Case) -> dict:
    """Synthesize one case and return its record (JSON-ready): status ``"ok"`` with the numbers and the summary, or ``"failed"`` with the error.

    Runs on a Dask worker. Any exception of the case's own work (reading its
    files, building the simulator, the synthesis, the summary) is caught and
    recorded: a failed case is a result, not a crash of the sweep.
    """
    from workbench import synthesis

    started, cpu_started = time.perf_counter(), time.process_time()
    record = _identity(case) | {"worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        bird = case_bird(case)
        settings = case.settings()
        result = synthesis.synthesize(bird, case.scenario, settings, simulator=_simulator(bird, case.mode, settings))
        summary = result.summary()
        record |= {"status": "ok", "error_type": None, "error_message": None, "numbers": summary_numbers(summary), "summary": summary}
    except Exception as error:  # noqa: BLE001 - every failure of the case is recorded with its type and message
        record |= {"status": "failed", "error_type": type(error).__name__, "error_message": str(error), "traceback": traceback.format_exc(limit=8)}
    record["wall_time_s"] = time.perf_counter() - started
    record["cpu_time_s"] = time.process_time() - cpu_started  # the worker process's: its one thread's case, and Dask's own chatter
    return record


def _lost_case(case: Case, error: BaseException) -> dict:
    """The record of a case whose task never returned (its workers kept dying: ``KilledWorker``, or Dask's own error)."""
    return _identity(case) | {"status": "failed", "error_type": type(error).__name__, "error_message": str(error), "wall_time_s": None, "worker": None}


# --- the records on disk --------------------------------------------------------------------


def _json_default(value):
    import numpy

    if isinstance(value, numpy.generic):
        return value.item()
    if isinstance(value, numpy.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON")


def _write_atomically(path: Path, data: bytes) -> None:
    """``data`` into ``path`` through a temporary file and a rename: a kill leaves the old file or the new one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _record_path(out: Path, key: str) -> Path:
    return Path(out) / _CASES / f"{key}.json"


def write_record(out, record: dict) -> Path:
    """A finished case's record to ``OUT/cases/<key>.json``, atomically."""
    path = _record_path(out, record["key"])
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomically(path, json.dumps(record, indent=1, allow_nan=True, default=_json_default).encode())
    return path


def finished_records(out, case_list, retry_failed: bool = False) -> dict[str, dict]:
    """``{key: record}`` of the cases already finished in ``out`` (failed ones too, unless ``retry_failed``); unreadable records do not count."""
    done = {}
    for case in case_list:
        path = _record_path(out, case.key)
        if not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if record.get("key") != case.key or record.get("status") not in ("ok", "failed"):
            continue
        if retry_failed and record["status"] == "failed":
            continue
        done[case.key] = record
    return done


# --- running ---------------------------------------------------------------------------------


def _say_line(case: Case, record: dict, names, finished: int, total: int) -> str:
    """One progress line: ``[3/8] eagle lift.x3_deg=15: 3.21 Hz, ... (4.2 s)``."""
    head = f"[{finished}/{total}] {case.label(names)}"
    if record["status"] != "ok":
        return f"{head}: FAILED, {record['error_type']}: {record['error_message']}"
    n = record["numbers"]
    words = [f"{n['cruise_wingbeat_frequency_hz']:.2f} Hz"] if n["cruise_wingbeat_frequency_hz"] is not None else []
    if n["max_deviation_m"] is not None:
        words.append(f"at most {n['max_deviation_m']:.2f} m off the path")
    if n["final_speed_error_m_per_s"] is not None:
        words.append(f"speed error {n['final_speed_error_m_per_s']:+.2f} m/s")
    if n["mean_E"] is not None:
        words.append(f"E {n['mean_E']:.4g}")
    return f"{head}: {', '.join(words)} ({n['flight_status']}; {record['wall_time_s']:.1f} s)"


def _start_client(scheduler: str | None, workers: int):
    """``(client, cluster)``: a client of the scheduler at ``scheduler``, or of a new LocalCluster (``cluster`` None for a given scheduler)."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S), None
        except (OSError, TimeoutError, ValueError) as e:
            raise ParameterError("scheduler", scheduler, f"the address of a running Dask scheduler, e.g. tcp://HOST:8786 (it did not answer: {type(e).__name__}: {e})") from None
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR
    )
    return Client(cluster), cluster


def run_sweep(
    spec: SweepSpec,
    out,
    client=None,
    workers: int = 2,
    *,
    scheduler: str | None = None,
    retry_failed: bool = False,
    plots: bool = True,
    progress: Callable[[str], None] | None = print,
    on_record: Callable[[dict, int, int], None] | None = None,
):
    """Run every unfinished case of ``spec`` on Dask and write the table (and plots) into ``out``; returns the table.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        The sweep's folder: ``cases/<key>.json`` per case, ``sweep.parquet``,
        ``sweep.csv``, ``sweep-<parameter>.png``.
    client : distributed.Client, optional
        Run on it (it is not closed). Without it: a client of ``scheduler``
        if given, else of a new LocalCluster of ``workers`` processes, one
        thread each, on 127.0.0.1; closed at the end.
    retry_failed : bool
        Run the cases recorded as failed again (default: they count as finished).
    progress : callable or None
        Gets each line to show: the count first, then one per finished case.
    on_record : callable, optional
        ``on_record(record, finished, total)`` after each case's record is written.

    Returns
    -------
    pandas.DataFrame
        :func:`table`; ``attrs["submitted"]`` is the number of cases sent to
        Dask by this call (0 when every case was finished before),
        ``attrs["files"]`` the files written (table, CSV, plots).
    """
    from workbench.errors import ParameterError

    if client is None and scheduler is None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise ParameterError("workers", workers, "a whole number of worker processes >= 1")
    say = progress or (lambda line: None)
    out = Path(out)
    (out / _CASES).mkdir(parents=True, exist_ok=True)
    case_list = cases(spec)
    records = finished_records(out, case_list, retry_failed)
    todo = [c for c in case_list if c.key not in records]
    names = spec.varied
    where = "" if not todo else f" on {'the cluster at ' + scheduler if scheduler else 'the given client' if client is not None else f'{workers} local worker process(es)'}"
    say(f"sweep {spec.name}: {len(case_list)} cases, {len(records)} finished before, {len(todo)} to run{where}")
    if todo:
        own_client, cluster = (client, None) if client is not None else _start_client(scheduler, workers)
        try:
            _run_cases(own_client, todo, out, records, names, len(case_list), say, on_record)
        finally:
            if client is None:
                own_client.close()
                if cluster is not None:
                    cluster.close()
    frame = table(case_list, records, spec)
    files = [*write_table(frame, out), *(write_plots(frame, spec, out) if plots else [])]
    failed = int((frame["status"] != "ok").sum())
    say(f"sweep {spec.name}: {len(frame) - failed} of {len(frame)} cases ok" + (f", {failed} failed (see the error columns)" if failed else "") + f"; {out / (_TABLE + '.parquet')}")
    frame.attrs["submitted"] = len(todo)
    frame.attrs["files"] = [str(f) for f in files]
    return frame


def _run_cases(client, todo, out, records, names, total, say, on_record) -> None:
    """Submit each case once under its key and write each record as its task finishes."""
    from distributed import as_completed

    futures = {client.submit(run_case, case, key=f"sweep-case-{case.key}", retries=RETRIES): case for case in todo}
    try:
        for future in as_completed(futures):
            case = futures[future]
            try:
                record = future.result()
            except Exception as error:  # noqa: BLE001 - KilledWorker (its workers kept dying) or Dask's own: recorded, the rest go on
                record = _lost_case(case, error)
            write_record(out, record)
            records[case.key] = record
            say(_say_line(case, record, names, len(records), total))
            if on_record is not None:
                on_record(record, len(records), total)
    finally:
        client.cancel([f for f in futures if not f.done()])


# --- the table -----------------------------------------------------------------------------------


def table(case_list, records: dict, spec: SweepSpec | None = None):
    """One row per case (in the spec's order) of its finished record: ``case``, ``bird``, ``scenario``, the parameters, the numbers, status, error.

    A case with no record yet has status ``"pending"``.
    """
    import pandas

    parameter_names = [name for name, _ in spec.parameters] if spec is not None else sorted({n for c in case_list for n, _ in c.parameters})
    rows = []
    for case in case_list:
        record = records.get(case.key, {})
        numbers = record.get("numbers") or {}
        row = {"case": case.key, "bird": case.bird_label, "scenario": case.scenario_label, **{n: case.value(n) for n in parameter_names}}
        row["status"] = record.get("status", "pending")
        row["flight_status"] = numbers.get("flight_status")
        for name in SUMMARY_NUMBERS:
            value = numbers.get(name)
            row[name] = math.nan if value is None else float(value)
        for name in ("wall_time_s", "cpu_time_s"):
            row[name] = math.nan if record.get(name) is None else float(record[name])
        row["error_type"] = record.get("error_type")
        row["error_message"] = record.get("error_message")
        rows.append(row)
    columns = ["case", "bird", "scenario", *parameter_names, "status", "flight_status", *SUMMARY_NUMBERS, "wall_time_s", "cpu_time_s", "error_type", "error_message"]
    return pandas.DataFrame(rows, columns=columns)


def write_table(frame, out) -> tuple[Path, Path]:
    """``sweep.parquet`` (pyarrow) and ``sweep.csv`` into ``out``, each atomically."""
    import io

    out = Path(out)
    parquet, csv = out / f"{_TABLE}.parquet", out / f"{_TABLE}.csv"
    buffer = io.BytesIO()
    frame.to_parquet(buffer, engine="pyarrow", index=False)
    _write_atomically(parquet, buffer.getvalue())
    _write_atomically(csv, frame.to_csv(index=False).encode())
    return parquet, csv


# --- plots ------------------------------------------------------------------------------------------


def _label(name: str) -> str:
    return LABELS.get(name, name)


def plot(frame, x: str, y: str, hue: str | None = None, ax=None):
    """``y`` against ``x`` for the sweep's ok cases, one line per value of ``hue``; returns the matplotlib Figure.

    Each line goes through the mean of ``y`` at each ``x`` (over the cases
    that differ in the other parameters, whose spread shows as a bar from
    the smallest to the largest); each case is a small dot. A non-numeric
    ``x`` (``optimizer``, ``extra_drag``, ``bird``) is placed at evenly spaced
    positions with its values as tick labels. ``ax``: draw into these axes.
    """
    import numpy
    import pandas
    from matplotlib.figure import Figure

    for name in (x, y) + ((hue,) if hue else ()):
        if name not in frame.columns:
            raise ParameterError("column", name, f"a column of the sweep table ({', '.join(frame.columns)})")
    if ax is None:
        ax = Figure(figsize=(6.4, 4.2), layout="constrained").add_subplot()
    ok = frame[frame["status"] == "ok"]
    numeric = pandas.api.types.is_numeric_dtype(frame[x]) and not pandas.api.types.is_bool_dtype(frame[x])
    levels = sorted(frame[x].dropna().unique().tolist(), key=lambda v: (str(type(v)), v))
    position = (lambda v: v) if numeric else (lambda v: levels.index(v))
    groups = [(None, ok)] if hue is None else [(value, ok[ok[hue] == value]) for value in sorted(frame[hue].dropna().unique().tolist(), key=lambda v: (str(type(v)), v))]
    colors = [f"C{i % 10}" for i in range(len(groups))]
    for (value, part), color in zip(groups, colors):
        part = part[numpy.isfinite(part[y].astype(float))]
        label = None if hue is None else f"{hue} = {_text(value)}"
        if part.empty:
            ax.plot([], [], color=color, label=f"{label} (no ok case)" if label else None)
            continue
        px = numpy.array([position(v) for v in part[x]], dtype=float)
        ax.scatter(px, part[y], s=12, color=color, alpha=0.45, linewidths=0)
        stats = part.assign(_x=px).groupby("_x")[y].agg(["mean", "min", "max"]).sort_index()
        ax.plot(stats.index, stats["mean"], "-o", color=color, ms=5, lw=1.6, label=label)
        if (stats["max"] > stats["min"]).any():
            ax.vlines(stats.index, stats["min"], stats["max"], color=color, lw=0.8, alpha=0.6)
    if not numeric:
        ax.set_xticks(range(len(levels)), [_text(v) for v in levels])
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    failed = int((frame["status"] != "ok").sum())
    ax.set_title(f"{_label(y)}" + (f"  ({failed} case(s) not ok left out)" if failed else ""), fontsize=10)
    ax.grid(True, alpha=0.3)
    if hue is not None:
        ax.legend(fontsize=8, title_fontsize=8, frameon=False)
    return ax.figure


def write_plots(frame, spec: SweepSpec, out) -> list[Path]:
    """``sweep-<parameter>.png`` for each column the spec varies: the main numbers (:data:`MAIN_NUMBERS`) against it.

    The lines are coloured by another varied column (the one with the
    fewest values), so a two-parameter sweep reads as a family of curves.
    """
    from matplotlib.figure import Figure

    varied = spec.varied
    Path(out).mkdir(parents=True, exist_ok=True)
    written = []
    for x in varied:
        others = sorted((o for o in varied if o != x), key=lambda o: len(spec.values(o)))
        hue = others[0] if others else None
        fig = Figure(figsize=(11, 7.5), layout="constrained")
        axes = fig.subplots(2, 2).ravel()
        for ax, y in zip(axes, MAIN_NUMBERS):
            plot(frame, x, y, hue=hue, ax=ax)
        scenario = frame["scenario"].iloc[0] if len(frame) else ""
        fig.suptitle(f"sweep {spec.name}: {scenario}, {len(frame)} cases, against {x}", fontsize=12)
        path = Path(out) / f"sweep-{x.replace('.', '-')}.png"
        buffer = _png(fig)
        _write_atomically(path, buffer)
        written.append(path)
    return written


def _png(fig) -> bytes:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()
