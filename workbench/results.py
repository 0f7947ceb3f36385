"""Flight results: the files a flight leaves, read and written in one place, and the §7 analysis of a flight.

A synthesized flight (:class:`workbench.synthesis.FlightResult`) is written as
two files in one folder (:func:`write`):

* ``flight.npz`` — arrays: the states at the saved samples and their names,
  the per-step aerodynamic force, joint torques, largest squared feather
  backward speed and wind, the PD targets, every beat's parameters, start,
  terms, E, deviation and speed error, every annealing iteration's E,
  acceptance and temperature (and terms), the path; optionally per-feather
  lift and drag;
* ``summary.json`` — the numbers a reader wants first (:func:`summarize`):
  how the run ended, deviation, speed error, the cruise wingbeat frequency
  beside Pennycuick 1996's, wall time beside Table 2's, one entry per beat.

Both carry :data:`FORMAT_VERSION`. :func:`load` reads every version this
code knows (a newer file or an unknown version is a clear error) into a
:class:`Flight`: the ``(arrays, summary)`` pair, with named views
(``flight.position``, ``flight.path``, ``flight.trajectory()``) and the
analysis of §7 (:meth:`Flight.feather_bends`, :meth:`Flight.stroke_angles`,
:meth:`Flight.bank_angle`, :meth:`Flight.beat_asymmetry`,
:meth:`Flight.drag_along_motion`). Figures, lessons, exports and sweeps read
flights through it.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import NamedTuple

import numpy as _numpy

from workbench.errors import ParameterError
from workbench.objective import TERMS
from workbench.spatial import rotation_matrices
from workbench.state import StateLayout

__all__ = [
    "FORMAT_VERSION",
    "READABLE_VERSIONS",
    "Flight",
    "as_flight",
    "load",
    "write",
    "summarize",
    "flight_arrays",
    "flight_trajectory",
    "flight_segment",
    "cruise_frequency",
    "positive_joint_work",
    "Goal",
    "fidelity_goals",
    "LandingBudget",
    "landing_speed_budget",
]

#: Version of the results files this code writes (``flight.npz`` + ``summary.json``).
#: 2 added the optimizer of each beat and its generic history (wall time and kind of every evaluation).
FORMAT_VERSION = 2
#: Versions :func:`load` reads (a version-1 file reads as annealed beats with unknown evaluation times).
READABLE_VERSIONS = (1, 2)

#: ``history_kinds`` codes in ``flight.npz``: an evaluation of E alone, of E and its gradient; padding.
KIND_CODES = {"value": 0, "gradient": 1}

FLIGHT_FILE, SUMMARY_FILE = "flight.npz", "summary.json"


# --- the flight, from memory or from files --------------------------------------------------


class Flight(NamedTuple):
    """A flight's arrays and summary (what :func:`load` reads, what :func:`write` writes), with named views.

    It unpacks as the pair it is (``arrays, summary = flight``), so code that
    takes ``(arrays, summary)`` takes a Flight.
    """

    arrays: dict
    summary: dict

    # -- what it is -------------------------------------------------------------------

    @property
    def bird(self) -> str:
        return self.summary["bird"]

    @property
    def scenario(self) -> str:
        return self.summary["scenario"]

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def weights(self) -> _numpy.ndarray:
        """The objective weights ``w_p ... w_f`` the beats were judged with (6,)."""
        if "weights" in self.summary:
            return _numpy.array([self.summary["weights"][f"w_{k[2:]}"] for k in TERMS], dtype=float)
        from workbench.birds import load_bird  # files written before the weights were stored

        w = load_bird(self.summary.get("bird_file") or self.bird).weights
        return _numpy.array([w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f])

    # -- the states ---------------------------------------------------------------------

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(str(n) for n in self.arrays["names"])

    @property
    def layout(self) -> StateLayout:
        return StateLayout.of(self.names)

    @property
    def times(self) -> _numpy.ndarray:
        return _numpy.asarray(self.arrays["times"], dtype=float)

    @property
    def states(self) -> _numpy.ndarray:
        return _numpy.asarray(self.arrays["states"], dtype=float)

    @property
    def position(self) -> _numpy.ndarray:
        """Trunk position at the saved samples, world (n, 3), m."""
        return self.layout.position(self.states)

    @property
    def quaternion(self) -> _numpy.ndarray:
        return self.layout.quaternion(self.states)

    @property
    def velocity(self) -> _numpy.ndarray:
        """Trunk velocity at the saved samples, world (n, 3), m/s."""
        states = self.states
        return _numpy.einsum("nij,nj->ni", rotation_matrices(self.layout.quaternion(states)), self.layout.linear_velocity(states))

    def trajectory(self):
        """The flight as a :class:`workbench.simulate.Trajectory` (:func:`flight_trajectory`)."""
        return flight_trajectory(self.arrays)

    # -- the beats ------------------------------------------------------------------------

    @property
    def beat_params(self) -> _numpy.ndarray:
        """(b, 27) WingbeatParams vectors."""
        return _numpy.asarray(self.arrays["beat_params"], dtype=float)

    @property
    def beat_starts(self) -> _numpy.ndarray:
        return _numpy.asarray(self.arrays["beat_starts"], dtype=float)

    @property
    def beat_durations(self) -> _numpy.ndarray:
        from workbench.wingbeat import WingbeatParams

        p = self.beat_params
        return p[:, WingbeatParams.names().index("uT")] if p.size else _numpy.zeros(0)

    def beats(self) -> list:
        """The beats as :class:`workbench.wingbeat.WingbeatParams`."""
        from workbench.wingbeat import WingbeatParams

        return [WingbeatParams.from_vector(p) for p in self.beat_params]

    @property
    def path(self):
        """The scenario's path (:class:`workbench.path.FlightPath`, rebuilt from its control points)."""
        from workbench.path import FlightPath

        return FlightPath(_numpy.asarray(self.arrays["path_points"], dtype=float), _numpy.asarray(self.arrays["path_speeds"], dtype=float), self.scenario)

    @property
    def beat_optimizers(self) -> tuple[str, ...]:
        """Who chose each beat (``"anneal"`` in files written before format version 2)."""
        if "beat_optimizer" in self.arrays:
            return tuple(str(o) for o in self.arrays["beat_optimizer"])
        return ("anneal",) * len(self.beat_starts)

    def history(self, beat: int):
        """The optimizer history of one beat (:class:`workbench.optimize.OptimizerHistory`; NaN wall times before version 2)."""
        from workbench.optimize.base import OptimizerHistory

        values = _numpy.asarray(self.arrays["history_values"][beat], dtype=float)
        n = int((~_numpy.isnan(values)).sum())  # a beat's evaluations, then NaN padding (a diverged candidate is inf)
        kinds, wall = _numpy.full(n, "value"), _numpy.full(n, _numpy.nan)
        if "history_kinds" in self.arrays:  # beats resumed from an older checkpoint have none: "value", unknown times
            codes = _numpy.asarray(self.arrays["history_kinds"][beat])[:n]
            times = _numpy.asarray(self.arrays["history_wall_times"][beat], dtype=float)[:n]
            kinds[: len(codes)] = _numpy.where(codes == KIND_CODES["gradient"], "gradient", "value")
            wall[: len(times)] = times
        return OptimizerHistory(values[:n], wall, kinds.astype(str))

    # -- §7, measured ------------------------------------------------------------------------

    def feather_bends(self, row: str = "primary"):
        """Total bend of each feather of a row (deg, its segments' bends summed) at the feather samples.

        ``row``: ``"primary"``, ``"secondary"`` or ``"rectrix"``. Returns
        ``(times, names, bends (n_times, n_feathers))``; empty arrays when the
        file has no feather samples (``write(..., feather_forces_every=...)``).
        """
        a = self.arrays
        if "feather_states" not in a or "feather_force_times" not in a:
            return _numpy.zeros(0), [], _numpy.zeros((0, 0))
        names = [n.removeprefix("feather:") for n in self.names[self.layout.FEATHERS]]
        states = _numpy.asarray(a["feather_states"], dtype=float)
        feathers = sorted({n.split(".")[0] for n in names if n.startswith(row) and ".bend_" in n}, key=lambda f: (f.split("_")[-1], int(f.split("_")[1])))
        bends = _numpy.zeros((states.shape[0], len(feathers)))
        for j, f in enumerate(feathers):
            cols = [i for i, n in enumerate(names) if n.startswith(f + ".bend_")]
            bends[:, j] = states[:, cols].sum(axis=1)
        return _numpy.asarray(a["feather_force_times"], dtype=float), feathers, _numpy.degrees(bends)

    def stroke_angles(self, dofs=("shoulder_sweep_left", "elbow_bend_left", "wrist_bend_left")) -> dict:
        """Mean joint angle (deg) of each DOF over the downstrokes and over the upstrokes: ``{dof: (down, up)}``.

        The strokes from the beats' schedule (``υ`` of E_u, :func:`workbench.objective.upstroke_mask`).
        """
        from workbench.objective import upstroke_mask

        if not len(self.beat_starts):
            return {}
        up = upstroke_mask(self.times, self.beats(), self.beat_starts)
        states, names = self.states, self.names
        out = {}
        for dof in dofs:
            q = _numpy.degrees(states[:, names.index(dof)])
            out[dof] = (float(q[~up].mean()) if (~up).any() else float("nan"), float(q[up].mean()) if up.any() else float("nan"))
        return out

    def beat_asymmetry(self) -> _numpy.ndarray:
        """Per beat, the largest difference between the left and right wing's parameters (Table 1 units; 0 = symmetric)."""
        p = self.beat_params
        return _numpy.abs(p[:, 0:10] - p[:, 10:20]).max(axis=1) if p.size else _numpy.zeros(0)

    def bank_angle(self) -> _numpy.ndarray:
        """The trunk's bank about its flight path (deg, left wing up positive, :func:`bank_angles`) at every saved sample."""
        return bank_angles(self.quaternion, self.velocity)

    def drag_along_motion(self) -> tuple:
        """``(step times, aerodynamic force backward along the trunk's velocity (N))``: positive brakes the bird."""
        n = len(self.arrays["aero_force"])
        v = self.velocity[:n]
        speed = _numpy.linalg.norm(v, axis=1)
        unit = v / _numpy.where(speed > 1e-9, speed, 1.0)[:, None]
        force = _numpy.asarray(self.arrays["aero_force"], dtype=float)
        return _numpy.asarray(self.arrays["step_times"], dtype=float)[:n], -(force * unit).sum(axis=1)


def as_flight(run) -> Flight:
    """A :class:`Flight` from a FlightResult (in memory), a results folder, an ``(arrays, summary)`` pair or a Flight."""
    if isinstance(run, Flight):
        return run
    if callable(getattr(run, "as_flight", None)):  # a FlightResult (workbench.synthesis, a layer above)
        return run.as_flight()
    if isinstance(run, tuple) and len(run) == 2 and isinstance(run[0], dict) and isinstance(run[1], dict):
        return Flight(*run)
    if isinstance(run, (str, os.PathLike)):
        return load(run)
    raise ParameterError("run", type(run).__name__, "a FlightResult, a results folder, a Flight or the (arrays, summary) pair of workbench.results.load")


# --- reading ---------------------------------------------------------------------------


def load(directory) -> Flight:
    """The arrays and summary a run wrote (:func:`write`), as a :class:`Flight`.

    Raises :class:`ParameterError` naming the file when it is missing, not
    readable, or of a format version this code does not read.
    """
    directory = Path(directory)
    npz, js = directory / FLIGHT_FILE, directory / SUMMARY_FILE
    for f in (npz, js):
        if not f.is_file():
            raise ParameterError("directory", str(directory), f"a results directory with {f.name} (workbench fly --out)")
    try:
        summary = json.loads(js.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ParameterError(str(js), f"unreadable ({e})", "a summary.json written by workbench fly") from None
    version = summary.get("format_version")
    if version not in READABLE_VERSIONS:
        newer = isinstance(version, int) and version > FORMAT_VERSION
        hint = " (written by a newer workbench: update it)" if newer else ""
        raise ParameterError(f"{js}: format_version", version, f"one of {READABLE_VERSIONS}{hint}")
    with _numpy.load(npz, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return Flight(arrays, summary)


def flight_trajectory(arrays):
    """The (possibly decimated) flight of a results file as a :class:`workbench.simulate.Trajectory`.

    ``arrays`` from :func:`load` (or a :class:`Flight`). The per-step
    quantities (force, torques, feather speeds, wind) are the samples at the
    kept steps.
    """
    from workbench.simulate import Trajectory

    if isinstance(arrays, Flight):
        arrays = arrays.arrays
    times, states = arrays["times"], _numpy.asarray(arrays["states"], dtype=float)
    n = len(times) - 1
    cut = lambda a: _numpy.asarray(a, dtype=float)[:n]  # noqa: E731 - the kept steps start at the kept samples
    return Trajectory(
        times, states, tuple(str(x) for x in arrays["names"]), cut(arrays["aero_force"]), cut(arrays["wind"]), cut(arrays["joint_torques"]), cut(arrays["feather_backward_sq"])
    )


def flight_segment(trajectory, start, end):
    """The part of a Trajectory between times ``start`` and ``end`` (s), e.g. one beat of a flight."""
    from workbench.simulate import Trajectory

    t = trajectory.times
    i0 = int(_numpy.clip(_numpy.searchsorted(t, start, side="right") - 1, 0, len(t) - 2))
    i1 = int(_numpy.clip(_numpy.searchsorted(t, end, side="left"), i0 + 1, len(t) - 1))
    cut = lambda a: None if a is None else _numpy.asarray(a)[i0:i1]  # noqa: E731
    return Trajectory(
        t[i0 : i1 + 1], trajectory.states[i0 : i1 + 1], trajectory.names, cut(trajectory.aero_force), cut(trajectory.wind), cut(trajectory.joint_torques), cut(trajectory.feather_backward_sq)
    )


# --- measures of a flight (§7, and the real birds') ---------------------------------------


def bank_angles(quaternions, velocities=None) -> _numpy.ndarray:
    """Bank (deg, left wing up positive) of trunk orientations (..., 4).

    With ``velocities`` (..., 3, world): the wind-axes bank angle μ about the
    flight path (the wind axes' heading χ, climb γ and bank μ of flight
    mechanics, e.g. Stevens, Lewis & Johnson, *Aircraft Control and
    Simulation*), the angle, seen along the velocity, of the lift axis from the
    vertical plane through the velocity. The lift axis is the direction in
    the trunk's plane of symmetry perpendicular to the velocity, ``v × y``
    (``y`` the trunk's lateral axis). So neither the angle of attack nor the
    sideslip changes it: a bird pitched nose up to brake, past 90° to its
    velocity in a steep flare, reads its roll, and a bird on its back reads
    180°. (The trunk's up axis seen along the velocity, the reading before
    2026-12-25, is μ only at zero angle of attack: raven-full's landing
    flare, 74° nose up with some sideslip, read 51° for a μ of 17°.) Where
    a velocity is ~0 the trunk's forward axis stands in for it; where the
    lateral axis lies along the velocity (a bird flying sideways) the up
    axis stands in for the lift axis. Without: the roll of yaw-pitch-roll
    (ZYX) angles, the same for level flight, but arbitrary as the pitch
    nears ±90° (a 77° nose-up flare can read as a 93° roll).
    """
    q = _numpy.asarray(quaternions, dtype=float)
    x, y, z, w = _numpy.moveaxis(q, -1, 0)
    if velocities is None:
        return _numpy.degrees(_numpy.arctan2(2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
    R = rotation_matrices(q.reshape(-1, 4))
    v = _numpy.asarray(velocities, dtype=float).reshape(-1, 3)
    speed = _numpy.linalg.norm(v, axis=1, keepdims=True)
    along = _numpy.where(speed > 1e-6, v / _numpy.where(speed > 1e-6, speed, 1.0), R[:, :, 0])
    left = _numpy.cross([0.0, 0.0, 1.0], along)
    size = _numpy.linalg.norm(left, axis=1, keepdims=True)
    left = _numpy.where(size > 1e-9, left / _numpy.where(size > 1e-9, size, 1.0), R[:, :, 1])  # a vertical path: the trunk's own left
    up = _numpy.cross(along, left)
    lift = _numpy.cross(along, R[:, :, 1])  # cos(sideslip) times the lift axis
    sideways = _numpy.linalg.norm(lift, axis=1, keepdims=True) < 1e-6
    lift = _numpy.where(sideways, R[:, :, 2], lift)
    bank = _numpy.degrees(_numpy.arctan2(-(lift * left).sum(axis=1), (lift * up).sum(axis=1)))
    return bank.reshape(q.shape[:-1])


def _committed_ends(result) -> list[float]:
    """Where each beat's committed stretch ends: the next beat's restart, and the flight's end for the last beat."""
    return [b.restart for b in result.beats[1:]] + [float(result.trajectory.times[-1])]


def beat_end_states(result) -> _numpy.ndarray:
    """The state at the end of each beat's committed stretch (where its deviation and speed error are measured), (b, n_x)."""
    traj = result.trajectory
    ends = _committed_ends(result)
    return traj.states[_numpy.clip(_numpy.searchsorted(traj.times, _numpy.array(ends) - 1e-9), 0, len(traj.times) - 1)]


def bank_errors(result) -> tuple[_numpy.ndarray, _numpy.ndarray]:
    """Per beat, at the end of its committed stretch: the trunk's bank and Appendix B's desired bank there (deg).

    The desired orientation of the scenario's path at the closest point, for
    steady flight at the bird's speed (:func:`workbench.path.desired_orientation`).
    """
    from workbench.path import desired_orientation

    if not result.beats:
        return _numpy.zeros(0), _numpy.zeros(0)
    ends = beat_end_states(result)
    layout = StateLayout.of(ends)
    velocity = _numpy.einsum("nij,nj->ni", rotation_matrices(layout.quaternion(ends)), layout.linear_velocity(ends))
    desired = []
    for b, v in zip(result.beats, velocity):
        s_end = min(float(b.s), float(result.path.length))
        speed = float(_numpy.linalg.norm(v))
        desired.append(bank_angles(desired_orientation(result.path, s_end, speed, speed, 1.0), result.path.tangent(s_end)))
    return bank_angles(layout.quaternion(ends), velocity), _numpy.array(desired, dtype=float)


def cruise_beats(path, beats) -> _numpy.ndarray:
    """Which beats are cruise: flown near the path's top speed on straight, level stretches (bool per beat)."""
    if not beats:
        return _numpy.zeros(0, dtype=bool)
    s = _numpy.array([b.s for b in beats])
    speed = _numpy.asarray(path.speed(s), dtype=float)
    kappa = _numpy.asarray(path.curvature(s), dtype=float)
    slope = _numpy.abs(_numpy.asarray(path.tangent(s), dtype=float).reshape(-1, 3)[:, 2])
    return (speed >= 0.9 * float(_numpy.max(path.speeds))) & (kappa < 0.02) & (slope < 0.1)


def _cruise_or_all(path, beats) -> _numpy.ndarray:
    """:func:`cruise_beats`, or every beat when none is cruise (what the cruise measures are taken over)."""
    cruise = cruise_beats(path, beats)
    return cruise if cruise.any() else _numpy.ones_like(cruise)


def sink_below_path(result, every_s: float = 0.01) -> float:
    """The largest height (m) the trunk flew below the scenario path's closest point, sampled every ``every_s`` seconds (0 if never below).

    "Below" is the vertical part of the deviation, ``p_z(s) - z``: what a
    takeoff loses when the beats cannot lift the bird up the path (issue 12's
    goal: never more than 1 m).
    """
    traj = result.trajectory
    times = _numpy.asarray(traj.times, dtype=float)
    if times.size == 0:
        return 0.0
    picks = _numpy.unique(_numpy.searchsorted(times, _numpy.arange(times[0], times[-1], every_s)).clip(0, times.size - 1))
    picks = _numpy.append(picks, times.size - 1) if picks[-1] != times.size - 1 else picks
    path, s, worst = result.path, 0.0, 0.0
    for position in _numpy.asarray(traj.position, dtype=float)[picks]:
        s = float(path.closest(position, s_hint=s))
        worst = max(worst, float(_numpy.asarray(path.point(s), dtype=float)[2] - position[2]))
    return worst


#: A beat whose trunk turns this far (deg, :func:`trunk_turns`) tumbles: a roll-over or a somersault.
TUMBLE_DEG = 180.0


def trunk_turns(result) -> _numpy.ndarray:
    """Per beat, how far the trunk turned over its committed stretch: ``∫|ω| dt`` (deg), from its restart to the next's.

    §5.1 judges a beat's attitude at the window's end (E_r); in between only
    E_w (Table 2's small w_w) sees it, so a beat can tumble and still end
    near the desired attitude. A bird's trunk turns a few tens of degrees in
    a beat (pitching to and fro within the stroke, plus the turn the path
    asks for); a somersault or a roll-over is 180° or more.
    """
    traj = result.trajectory
    times = _numpy.asarray(traj.times, dtype=float)
    if not result.beats or times.size < 2:
        return _numpy.zeros(len(result.beats))
    rate = _numpy.linalg.norm(StateLayout.of(traj.states).angular_velocity(traj.states), axis=1)
    turned = _numpy.concatenate([[0.0], _numpy.cumsum(0.5 * (rate[1:] + rate[:-1]) * _numpy.diff(times))])  # trapezoids
    bounds = [times[0]] + _committed_ends(result)
    at = _numpy.interp(bounds, times, turned)
    return _numpy.degrees(_numpy.diff(at))


def wingtip_heights(model, states) -> _numpy.ndarray:
    """The left wing tip's height above the trunk's centre (m) at each state (the outermost primary's tip)."""
    layout = model.layout
    out = _numpy.empty(len(states))
    for i, x in enumerate(states):
        q, _, spread, feathers = layout.split(x)
        tips = model.feathers.geometry(q, spread, feathers).tips["primaries_left"]
        centre = layout.position(x)
        tip = tips[_numpy.argmax(_numpy.linalg.norm(tips - centre, axis=1))]
        out[i] = tip[2] - centre[2]
    return out


def strouhal_number(result, samples_per_beat: int = 24) -> float:
    """The cruise Strouhal number ``St = f A / U`` (Taylor, Nudds & Thomas 2003, Nature 425:707): median over cruise beats.

    ``f`` the beat's frequency, ``A`` the wing tip's peak-to-peak vertical
    excursion relative to the trunk over the beat, ``U`` the trunk's mean
    speed. Cruising birds, bats and fish flap at 0.2-0.4. NaN without
    cruise beats (all beats when none is cruise, as :func:`cruise_frequency`).
    """
    from workbench.model import bird_model

    beats = result.beats
    if not beats:
        return float("nan")
    chosen = [b for b, c in zip(beats, _cruise_or_all(result.path, beats)) if c]
    model = bird_model(result.bird_file or result.bird)
    traj = result.trajectory
    values = []
    for b in chosen:
        t = _numpy.linspace(b.start, b.start + b.duration, samples_per_beat)
        if t[-1] > traj.times[-1] or t[0] < traj.times[0]:
            continue
        k = _numpy.clip(_numpy.searchsorted(traj.times, t), 0, len(traj.times) - 1)
        heights = wingtip_heights(model, traj.states[k])
        speed = float(_numpy.linalg.norm(traj.velocity[k], axis=1).mean())
        values.append(b.frequency * float(heights.max() - heights.min()) / max(speed, 1e-9))
    return float(_numpy.median(values)) if values else float("nan")


def positive_joint_work(trajectory) -> _numpy.ndarray:
    """The joints' positive work in each step of ``trajectory`` (J, ``(n_steps,)``): ``Σ_j max(τ_j q̇_j(k+1), 0) dt``.

    The torque is held over the step and semi-implicit Euler moves ``q``
    with the new rate; only the positive part counts, as a muscle does not
    take work back (no elastic storage).
    """
    rates = _numpy.asarray(trajectory.states, dtype=float)[1:, StateLayout.JOINT_RATES]
    power = _numpy.maximum(_numpy.asarray(trajectory.joint_torques, dtype=float) * rates, 0.0).sum(axis=1)
    return power * _numpy.diff(_numpy.asarray(trajectory.times, dtype=float))


def beat_mechanical_power(result) -> tuple[_numpy.ndarray, _numpy.ndarray]:
    """Each beat's mean positive joint power (W) and mean speed (m/s), from its committed steps.

    The positive joint work of the beat's steps ``[start, start + duration)``
    (:func:`positive_joint_work`), divided by the duration. The counterpart
    of :func:`workbench.feasibility.power_required`, which has no inertial
    power: a flight at a few times Pennycuick's power flaps harder than a
    bird would.
    """
    traj, beats = result.trajectory, result.beats
    times = _numpy.asarray(traj.times, dtype=float)
    if not beats or times.size < 2 or traj.joint_torques is None:
        return _numpy.zeros(0), _numpy.zeros(0)
    work = positive_joint_work(traj)
    speed = _numpy.linalg.norm(_numpy.asarray(traj.velocity, dtype=float), axis=1)
    power, speeds = [], []
    for b in beats:
        steps = (times[:-1] >= b.start - 1e-9) & (times[:-1] < b.start + b.duration - 1e-9)
        power.append(float(work[steps].sum()) / b.duration if steps.any() else _numpy.nan)
        speeds.append(float(speed[1:][steps].mean()) if steps.any() else _numpy.nan)
    return _numpy.array(power), _numpy.array(speeds)


def cruise_power(result) -> dict:
    """The cruise beats' median mechanical power (W) beside Pennycuick's power at their median speed (None without beats)."""
    from workbench.feasibility import power_required

    power, speed = beat_mechanical_power(result)
    if power.size == 0 or not _numpy.isfinite(power).any():
        return {"cruise_mechanical_power_w": None, "pennycuick_power_w": None, "cruise_power_over_pennycuick": None}
    pick = _cruise_or_all(result.path, result.beats)
    p, v = float(_numpy.nanmedian(power[pick])), float(_numpy.nanmedian(speed[pick]))
    bird = result.bird_file or result.bird
    needed = float(power_required(bird, max(v, 1e-3)).total) if v > 0 else _numpy.nan
    return {"cruise_mechanical_power_w": p, "pennycuick_power_w": needed, "cruise_power_over_pennycuick": p / needed}


# --- writing ---------------------------------------------------------------------------


def cruise_frequency(path, beats) -> float:
    """Median wingbeat frequency (Hz) of the beats flown near the path's top speed on straight, level stretches.

    ``beats``: records with ``s`` (arc length reached) and ``frequency``
    (:class:`workbench.synthesis.BeatRecord`). All beats when none qualifies.
    """
    if not beats:
        return float("nan")
    f = _numpy.array([b.frequency for b in beats])
    return float(_numpy.median(f[_cruise_or_all(path, beats)]))


def _at_bounds(result) -> int:
    """How many cruise beats have a duration at (within 0.1 % of) a bound of their search."""
    n = 0
    for b, c in zip(result.beats, cruise_beats(result.path, result.beats)):
        lo, hi = b.duration_bounds
        if c and (abs(b.duration - lo) <= 1e-3 * lo or abs(b.duration - hi) <= 1e-3 * hi):
            n += 1
    return n


class LandingBudget(NamedTuple):
    """Where a landing's speed error comes from, in ``v²`` (:func:`landing_speed_budget`). Speeds in m/s."""

    onset_m: float  #: arc length where the path's last braking begins (its speed falls from there to the end)
    length_m: float  #: that braking stretch's length, to the path's end
    path_speed_in: float  #: the path's speed at the onset
    path_speed_out: float  #: the path's speed at its end
    speed_in: float  #: the bird's, at the last beat end at or before the onset (at the start, if the braking begins there)
    speed_out: float  #: the bird's, at the last beat's end
    braking_made_g: float  #: ``(speed_in² − speed_out²) / (2 L g)``: the mean braking the bird made
    braking_asked_g: float  #: ``(path_speed_in² − path_speed_out²) / (2 L g)``
    carried_in_error: float  #: the end error braking exactly as asked leaves: ``√(path_speed_out² + speed_in² − path_speed_in²) − path_speed_out``

    @property
    def end_error(self) -> float:
        """``speed_out − path_speed_out``: the flight's final speed error."""
        return self.speed_out - self.path_speed_out

    def entry_tolerance(self, within: float = 1.0) -> float:
        """How much faster than the path a bird may come into the braking and still end within ``within`` m/s of its end speed.

        Braking exactly as asked keeps the onset's excess ``v² − v_path²``
        (:attr:`carried_in_error`), so the largest excess is ``(v_end +
        within)² − v_end²`` and the entry tolerance ``√(v_in² + that) −
        v_in``: a property of the path alone. Where the path ends slow it is
        small: a raven landing from 13.5 to 2.5 m/s ends within issue 12's
        1 m/s only if it comes in within 0.22 m/s (or brakes harder than
        asked).
        """
        if not (math.isfinite(within) and within > 0):
            raise ParameterError("within", within, "a finite speed > 0 (m/s)")
        v_in, v_out = self.path_speed_in, self.path_speed_out
        excess = (v_out + within) ** 2 - v_out**2
        return float(excess / (math.sqrt(v_in**2 + excess) + v_in))  # √(v_in² + excess) − v_in without the cancellation


def landing_speed_budget(run) -> LandingBudget | None:
    """The landing's speed error split into what the bird brought into the braking and how hard it braked (None if the path does not end braking).

    Braking at the rate a path asks, the *kinetic energy* per unit mass a
    bird has too much when the braking begins stays too much: an excess
    ``v_bird² − v_path²`` at the onset leaves ``√(v_end² + excess) − v_end``
    at the end, several m/s where the path ends slow. :attr:`LandingBudget.carried_in_error`
    is that share; the rest of the final error is braking short of the
    path's (:attr:`braking_made_g` against :attr:`braking_asked_g`, mean
    decelerations over the stretch). The bird's speeds are read at the
    beats' ends (``per_beat`` ``s_m`` and ``speed_error_m_per_s`` of the
    summary), so the onset speed is that of up to one beat before the onset.

    ``run``: a FlightResult, a results folder or a :class:`Flight`.
    """
    from workbench.feasibility import GRAVITY

    flight = as_flight(run)
    path, beats = flight.path, flight.summary.get("per_beat") or []
    knots, speeds = _numpy.asarray(path.knots, dtype=float), _numpy.asarray(path.speeds, dtype=float)
    k = len(speeds) - 1
    while k > 0 and speeds[k - 1] > speeds[k] + 1e-9:
        k -= 1
    if k == len(speeds) - 1 or not beats:
        return None  # the path does not end braking, or no beat was flown
    v_in, v_out = float(speeds[k]), float(speeds[-1])
    before = [b for b in beats if b["s_m"] <= knots[k] + 1e-9]
    if before:
        bird_in = v_in + float(before[-1]["speed_error_m_per_s"])
    elif k == 0:  # a path that brakes from its start (a landing scenario): the bird comes in at its start speed
        bird_in = float(_numpy.linalg.norm(flight.velocity[0]))
    else:
        return None  # no beat ended before the onset to read the bird's speed at
    bird_out = v_out + float(beats[-1]["speed_error_m_per_s"])
    length = float(knots[-1] - knots[k])
    per_g = 1.0 / (2.0 * length * GRAVITY)
    return LandingBudget(
        onset_m=float(knots[k]), length_m=length, path_speed_in=v_in, path_speed_out=v_out, speed_in=bird_in, speed_out=bird_out,
        braking_made_g=(bird_in**2 - bird_out**2) * per_g, braking_asked_g=(v_in**2 - v_out**2) * per_g,
        carried_in_error=_carried_in(bird_in**2 - v_in**2, v_out),
    )


def _carried_in(excess, v_out) -> float:
    """``√(v_out² + excess) − v_out`` (0 if the bird could stop first), written as ``(a² − b²) / (a + b)``: exactly 0 for no excess."""
    a = math.sqrt(max(v_out**2 + excess, 0.0))
    return float((a * a - v_out**2) / (a + v_out)) if a + v_out > 0 else 0.0


def summarize(result) -> dict:
    """The JSON summary of a :class:`workbench.synthesis.FlightResult` (format :data:`FORMAT_VERSION`)."""
    dev, err = result.deviations(), result.speed_errors()
    traj = result.trajectory
    lost = result.settings.lost_distance
    bank, desired_bank = bank_errors(result)
    power, _ = beat_mechanical_power(result)
    turns = trunk_turns(result)
    summary = {
        "format_version": FORMAT_VERSION,
        "bird": result.bird,
        "scenario": result.scenario,
        "status": result.status,
        "message": result.message,
        "reached_end": result.reached_end,
        "settings": result.settings.fingerprint() | {"workers": result.settings.workers},
        "optimizer": result.settings.optimizer,
        "beats": len(result.beats),
        "flight_time_s": float(traj.times[-1] - traj.times[0]),
        "path_length_m": float(result.path.length),
        "wall_time_s": float(result.wall_time),
        "final_deviation_m": float(dev[-1]) if dev.size else None,
        "max_deviation_m": float(dev.max()) if dev.size else None,
        "mean_deviation_m": float(dev.mean()) if dev.size else None,
        "beats_off_path": int((dev > lost).sum()) if dev.size and lost else 0,
        "final_speed_error_m_per_s": float(err[-1]) if err.size else None,
        "rms_speed_error_m_per_s": float(_numpy.sqrt((err**2).mean())) if err.size else None,
        "cruise_wingbeat_frequency_hz": result.cruise_frequency(),
        "cruise_beats": int(cruise_beats(result.path, result.beats).sum()),
        "cruise_beats_at_a_duration_bound": _at_bounds(result),
        "strouhal_number": strouhal_number(result),
        "max_bank_deg": float(_numpy.abs(bank_angles(traj.quaternion, traj.velocity)).max()) if len(traj.times) else None,  # every sample
        "max_bank_error_deg": float(_numpy.abs(bank - desired_bank).max()) if bank.size else None,
        "max_sink_below_path_m": sink_below_path(result),
        "max_trunk_turn_per_beat_deg": float(turns.max()) if turns.size else None,
        **cruise_power(result),
        "reference": result.reference,
        "per_beat": [
            {
                "index": b.index,
                "start_s": b.start,
                "duration_s": b.duration,
                "duration_bounds_s": [float(v) for v in b.duration_bounds],
                "symmetric": b.symmetric,
                "E": b.value,
                "E_start": b.value_start,
                **{k: float(v) for k, v in zip(TERMS, b.terms)},
                "deviation_m": b.deviation,
                "speed_error_m_per_s": b.speed_error,
                "s_m": b.s,
                "acceptance_rate": b.acceptance_rate,
                "evaluations": b.evaluations,
                "wall_time_s": b.wall_time,
                "optimizer": b.optimizer,
                "gradient_evaluations": b.gradient_evaluations,
                "optimizer_status": b.optimizer_status,
                "bank_deg": float(bank[i]),
                "desired_bank_deg": float(desired_bank[i]),
                "trunk_turn_deg": float(turns[i]),
                "mechanical_power_w": float(power[i]),
            }
            for i, b in enumerate(result.beats)
        ],
    }
    # Which bird file and weights judged the beats: a reader needs them for a user's own bird file.
    if result.bird_file:
        summary["bird_file"] = result.bird_file
    if result.weights is not None:
        summary["weights"] = {f"w_{k[2:]}": float(w) for k, w in zip(TERMS, result.weights)}
    return summary


class Goal(NamedTuple):
    """One of issue 12's goals for a flight that looks like a bird's, checked on a summary."""

    name: str
    value: float | None  #: the measured number (None when the summary lacks it)
    target: str  #: what the goal asks, in words
    met: bool | None  #: None when the goal does not apply to this flight


#: Suffixes of the scenario names each path-specific goal applies to.
_LANDING_KINDS = ("-landing", "-full")
_TAKEOFF_KINDS = ("-takeoff", "-full", "-perch")


def fidelity_goals(summary: dict) -> list[Goal]:
    """Issue 12's goals checked on a flight's summary (:func:`summarize`, or a ``summary.json`` read back).

    The frequency goals (0.8-1.25x Pennycuick 1996, at most 10 % of the
    cruise beats at a duration bound, Strouhal 0.2-0.4) apply where the flight
    has cruise beats (:func:`cruise_beats`); the landing's end speed (within 1 m/s of the path's) to
    scenarios named ``*-landing`` and ``*-full``; the sink below the path
    (at most 1 m) to takeoffs, perch departures and full paths; the path
    followed (the end reached, no beat off the path) and the bank (within
    20 deg of the path's, never past 90 deg) to every flight. Beyond the
    issue's list, also to every flight: no beat tumbles, its trunk turning
    less than 180 deg (:func:`trunk_turns`; a roll-over or a somersault
    within a beat that still ends near the desired attitude, which §5.1's
    end-point E_r does not see and bank alone misses in a planar flight).
    """
    name = str(summary.get("scenario", ""))
    cruise = int(summary.get("cruise_beats") or 0)

    def number(key):
        v = summary.get(key)
        return None if v is None or not math.isfinite(float(v)) else float(v)

    def check(goal, value, target, ok, applies=True):
        return Goal(goal, value, target, None if not applies or value is None else bool(ok(value)))

    f, f_p = number("cruise_wingbeat_frequency_hz"), (summary.get("reference") or {}).get("pennycuick_1996_hz")
    ratio = f / float(f_p) if f is not None and f_p else None
    at_bound = int(summary.get("cruise_beats_at_a_duration_bound") or 0) / cruise if cruise else None
    end_error = number("final_speed_error_m_per_s")
    bank, bank_error = number("max_bank_deg"), number("max_bank_error_deg")
    return [
        check("on the path", float(summary.get("beats_off_path") or 0), "reached the end, no beat off the path",
              lambda v: summary.get("status") == "reached_end" and v == 0),
        check("cruise frequency / Pennycuick 1996", ratio, "0.8-1.25", lambda v: 0.8 <= v <= 1.25, cruise > 0),
        check("cruise beats at a duration bound", at_bound, "at most 10 %", lambda v: v <= 0.1, cruise > 0),
        check("cruise Strouhal number", number("strouhal_number"), "0.2-0.4", lambda v: 0.2 <= v <= 0.4, cruise > 0),
        check("end speed - path's (m/s)", end_error, "within 1 m/s", lambda v: abs(v) <= 1.0, name.endswith(_LANDING_KINDS)),
        check("sink below the path (m)", number("max_sink_below_path_m"), "at most 1 m", lambda v: v <= 1.0, name.endswith(_TAKEOFF_KINDS)),
        check("bank - path's (deg)", bank_error, "within 20 deg", lambda v: v <= 20.0),
        check("bank (deg)", bank, "below 90 deg", lambda v: v < 90.0),
        check("trunk turn in a beat (deg)", number("max_trunk_turn_per_beat_deg"), f"below {TUMBLE_DEG:.0f} deg (no tumbling)", lambda v: v < TUMBLE_DEG),
    ]


def _stack(rows, fill=None):
    """Per-beat arrays of different lengths as one (beats, longest, ...) array, padded (NaN, False or ``fill``)."""
    if not rows:
        return _numpy.zeros((0, 0))
    n = max(len(r) for r in rows)
    tail = rows[0].shape[1:]
    if fill is None:
        fill = _numpy.nan if rows[0].dtype != bool else False
    out = _numpy.full((len(rows), n) + tail, fill, dtype=rows[0].dtype)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def _targets(result, times) -> _numpy.ndarray:
    """The PD targets q* (15, CONTROLLED_DOFS order) at ``times`` from the beat schedule (§4.3)."""
    from workbench.simulate import pd_targets, schedule_parameters

    limits = result.limits
    out = _numpy.full((len(times), 15), _numpy.nan)
    if limits is None or not result.beats:
        return out
    beats = result.beats
    for i, b in enumerate(beats):
        prev = beats[i - 1] if i else None
        p = schedule_parameters(prev.beat if prev else None, b.beat, prev.start if prev else b.start, b.start)
        lo = b.restart if i else -math.inf
        hi = beats[i + 1].restart if i + 1 < len(beats) else math.inf
        sel = (times >= lo) & (times < hi) if i + 1 < len(beats) else (times >= lo)
        for k in _numpy.flatnonzero(sel):
            q, _ = pd_targets(p, float(times[k]), limits)
            out[k] = _numpy.asarray(q, dtype=float).reshape(-1)
    return out


def flight_arrays(result, *, every: int = 1, history_terms: bool = True, targets: bool = True) -> dict:
    """The arrays of ``flight.npz`` for a FlightResult (see :func:`write`; ``targets=False`` skips the PD targets)."""
    traj = result.trajectory
    idx = _numpy.arange(0, traj.times.size, max(1, int(every)))
    if idx[-1] != traj.times.size - 1:
        idx = _numpy.append(idx, traj.times.size - 1)
    step_idx = idx[idx < traj.times.size - 1]
    beats = result.beats
    arrays = {
        "format_version": _numpy.array(FORMAT_VERSION),
        "times": traj.times[idx],
        "states": traj.states[idx],
        "names": _numpy.array(traj.names),
        "step_times": traj.times[step_idx],
        "aero_force": traj.aero_force[step_idx],
        "joint_torques": traj.joint_torques[step_idx],
        "feather_backward_sq": traj.feather_backward_sq[step_idx],
        "wind": traj.wind[step_idx],
        "beat_params": _numpy.array([b.params for b in beats]).reshape(len(beats), -1),
        "beat_starts": _numpy.array([b.start for b in beats]),
        "beat_terms": _numpy.array([b.terms for b in beats]).reshape(len(beats), len(TERMS)),
        "beat_values": _numpy.array([b.value for b in beats]),
        "beat_deviation": result.deviations(),
        "beat_speed_error": result.speed_errors(),
        "history_values": _stack([b.history_values for b in beats]),
        "history_terms": _stack([b.history_terms for b in beats]) if history_terms else _numpy.zeros((0, 0, len(TERMS))),
        "history_accepted": _stack([b.history_accepted for b in beats]),
        "history_temperature": _stack([b.history_temperature for b in beats]),
        "history_wall_times": _stack([_numpy.asarray(b.history_wall_times, dtype=float) for b in beats]),
        "history_kinds": _stack([_numpy.array([KIND_CODES[str(k)] for k in b.history_kinds], dtype=_numpy.int8) for b in beats], fill=-1),
        "beat_optimizer": _numpy.array([b.optimizer for b in beats], dtype=str),
        "path_points": result.path.points,
        "path_speeds": result.path.speeds,
        "path_samples": result.path.sample(400),
    }
    if targets:
        arrays["targets"] = _targets(result, traj.times[idx])
    return arrays


def write(result, out, *, every: int = 1, feather_forces_every: int | None = None, simulator=None, history_terms: bool = True, single: bool = False) -> tuple[Path, Path]:
    """Write ``flight.npz`` (arrays) and ``summary.json`` of a FlightResult into ``out``; returns both paths.

    ``every`` keeps every n-th trajectory sample (small files for shipping).
    With ``feather_forces_every`` (and a ``simulator``), the per-feather
    aerodynamic forces are added at that sample stride (re-evaluated on
    numpy, :meth:`workbench.simulate.Simulator.aero_breakdown`: slow, so sample sparsely). ``history_terms=False`` leaves out the terms of every
    annealing candidate (the largest array of a long run); ``single``
    stores the sampled states, forces and torques as float32 (files to ship).
    The arrays file is written under a temporary name and renamed.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    traj = result.trajectory
    arrays = flight_arrays(result, every=every, history_terms=history_terms)
    # The order of the keys as the files have always had them (targets after wind).
    arrays = {k: arrays[k] for k in ("format_version", "times", "states", "names", "step_times", "aero_force", "joint_torques", "feather_backward_sq", "wind", "targets")} | arrays
    if feather_forces_every and simulator is not None:
        breakdown = simulator.aero_breakdown(traj, every=int(feather_forces_every))
        arrays["feather_force_times"] = _numpy.asarray(breakdown.times)
        arrays["feather_lift"] = _numpy.asarray(breakdown.feather_lift)
        arrays["feather_drag"] = _numpy.asarray(breakdown.feather_drag)
        arrays["feather_names"] = _numpy.array(breakdown.feather_names)
        arrays["feather_states"] = traj.feather_states[_numpy.searchsorted(traj.times, breakdown.times)]
    if single:
        for key in ("states", "aero_force", "joint_torques", "feather_backward_sq", "targets", "feather_lift", "feather_drag", "feather_states"):
            if key in arrays:
                arrays[key] = arrays[key].astype(_numpy.float32)
    npz = out / FLIGHT_FILE
    tmp = out / "flight.tmp.npz"
    _numpy.savez_compressed(tmp, **arrays)
    os.replace(tmp, npz)
    summary = out / SUMMARY_FILE
    summary.write_text(json.dumps(result.summary(), indent=1, allow_nan=True))
    return npz, summary
