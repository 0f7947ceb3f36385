"""Flight synthesis: wingbeat after wingbeat along a path (§6), with checkpoints.

The loop of §6::

    q0 <- p(0), q̇0 <- v(0), u0 <- null
    repeat
        build p', v' from q0                                (merging path, §6)
        u1 <- argmin_u E(S(q0, q̇0, F, τ_b(u0, u), t), p', v')  (annealing, §5.2)
        [q0, q̇0] <- S(q0, q̇0, F, τ_b(u0, u1), uT - tb)
        u0 <- u1
    until q0 reaches the end of p

Timing (§4.3). Beat ``k`` starts at its transition ``T_k`` (``T_0 = 0``) and
lasts ``u_T``. Its PD targets blend out of the previous beat over
``[T_k - tb, T_k + tb]``, so the committed state of the loop sits at
``t_s = T_k - tb``, where the blend starts: every candidate's simulation
restarts there, and E judges the window ``[t_s, T_k + u_T]`` (the whole
stretch the candidate shapes). The accepted beat is then committed up to
the next beat's restart ``T_{k+1} - tb'``: for the first beat ``u_T - tb'``
as §6 prints it; later beats commit ``u_T`` from their own restart.

Choices the paper leaves open (arguments of :class:`SynthesisSettings`):

* ``tb`` of a transition is a quarter of the previous beat
  (:func:`workbench.wingbeat.default_blend_half_width` needs both beats, but
  the restart time must be known before the next beat is chosen); the next
  beat is then kept at least ``2 tb`` long, as a blend requires.
* The beat duration is searched in ``duration_range`` times the bird's
  reference wingbeat period (default 0.5-1.5: up to twice the cruise
  frequency, which takeoffs use). With Table 1's whole range (20 ms - 2 s)
  annealing drives ``u_T`` to 20 ms: E, measured at the end of the beat, is
  smallest for the shortest window (measured: eagle cruise, E 3781 -> 17
  with ``u_T`` = 20 ms). With 0.7-1.4 the eagle's takeoff beats sat at the
  upper frequency bound and fell 2.7 m behind the path in 8 beats; with
  0.5-1.5 it lags by 0.75 m at most and catches up.
* Symmetric beats (17 parameters) for planar scenarios without side wind,
  asymmetric (27) otherwise (turns, gusts).
* A run stops when the bird's closest path point is within ``end_margin``
  of the path's end: "reached_end" when the bird is then within
  ``lost_distance`` of the path, "ended_off_path" when it is farther; when the flight time passes
  ``time_limit_factor`` times the path's nominal time ("time_limit"), or when
  no candidate of a beat can be simulated ("diverged"). A bird that cannot
  follow keeps flying as well as it can; its deviation is recorded per beat
  and beats farther than ``lost_distance`` from the path are reported.

Beyond the paper, opt-in (the defaults are the paper's): ``weights``
replacing Table 2's, ``power_weight`` (a mechanical power term,
:meth:`BeatProblem.power_term`), ``time_step_multiple`` (a larger step) and
``flare``: Appendix B's tangential deceleration ``a_t`` taken as the braking
the path asks for, from the bird's speed at the window's start to the path's
speed at ``s1``, instead of the bird's own slowing down
(:func:`workbench.path.desired_orientation`). With the paper's reading a
candidate that does not brake is never asked to pitch up, so E_r does not
tell a landing bird to flare; with ``flare`` a bird faster than its path is.
``braking_speed_weight``: w_v times that factor in the windows where the
path slows down (:func:`path_braking`; Table 2's w_v where it does not), so a
landing is judged on its speed more firmly than the rest of the flight.
``braking_lookahead``: in those windows a candidate is judged that many of
its own periods past its end, its beat continued, instead of at its end
(§5.1 judges a beat where it ends): a beat that brakes now but leaves the
bird pitched or spinning where the next beat cannot brake is charged for it.

Determinism and checkpoints: beat ``k`` anneals with the seed
``SeedSequence([seed, k])``, and the loop's whole state is written after
every beat (``checkpoint.npz``, atomically). A run killed at any moment
(even ``kill -9``) and resumed from its checkpoint ends with the same
result, bit for bit, as an uninterrupted run with the same seed.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import logging
import math
import os
import time
from pathlib import Path
from typing import Callable

import numpy as _numpy

from workbench import results
from workbench.anneal import STEP, TEMPERATURE_SCALE
from workbench.birds import Bird, ObjectiveWeights, load_bird
from workbench.errors import CompilationError, ParameterError, SimulationDiverged, WorkbenchError
from workbench.feasibility import GRAVITY
from workbench.objective import TERMS, evaluate
from workbench.optimize import Annealing, make_optimizer
from workbench.path import FlightPath, Scenario, desired_orientation, load_scenario, merging_path
from workbench.results import FORMAT_VERSION, flight_trajectory
from workbench.results import load as load_result
from workbench.simulate import N_Y, Simulator, Trajectory, build, schedule_parameters
from workbench.spatial import rotation_matrices
from workbench.state import StateLayout
from workbench.symmetry import MirrorCoordinates
from workbench.wind import Wind
from workbench.wingbeat import WingbeatParams, half_width_after

__all__ = [
    "FORMAT_VERSION",
    "SynthesisSettings",
    "BeatRecord",
    "FlightResult",
    "CheckpointError",
    "synthesize",
    "synthesis_simulator",
    "TIME_STEP_MULTIPLE",
    "MAX_TIME_STEP_MULTIPLE",
    "BeatProblem",
    "first_beat_problem",
    "load_result",
    "flight_trajectory",
    "initial_flight_state",
    "pennycuick_frequency",
    "path_braking",
    "BRAKING_ONSET_G",
    "BRAKING_LOOKAHEAD_PERIODS",
    "MAX_BRAKING_LOOKAHEAD",
]

log = logging.getLogger(__name__)

#: :attr:`SynthesisSettings.time_step_multiple`'s default: the synthesis steps at Table 2's time step (the README's
#: "A larger step" has what 2 and 3 measured: full paths about twice as fast, landings that scatter more).
TIME_STEP_MULTIPLE = 1.0
#: The largest step multiple accepted: beyond it the paper's explicit PD would leave its stability bound for the
#: bundled birds' gains (``model.check_consistency``: omega dt = 0.4 times the multiple, against 1.24).
MAX_TIME_STEP_MULTIPLE = 3.0

#: :func:`path_braking`: the braking (in g) from which a window takes :attr:`SynthesisSettings.braking_speed_weight`
#: whole (less braking: a share in proportion). Only the path's slowing down counts, not gravity's pull along a
#: descent at constant speed; the shipped landings ask 0.6-0.9 g of it, so they take the whole factor from their onset.
BRAKING_ONSET_G = 0.25
#: :func:`path_braking` looks this many reference wingbeat periods of travel ahead: the beat judged and the next.
BRAKING_LOOKAHEAD_PERIODS = 2.0
#: The largest :attr:`SynthesisSettings.braking_lookahead`, in the candidate's own periods: a few beats ahead; further,
#: a beat continued unchanged says little about the flight the next beats will make.
MAX_BRAKING_LOOKAHEAD = 3.0

_CHECKPOINT = "checkpoint.npz"
#: Version of the checkpoint's layout (part of its fingerprint). Still 1: the optimizer's fields of a beat
#: were added as optional entries, so checkpoints written before them resume.
CHECKPOINT_VERSION = 1


class CheckpointError(WorkbenchError, RuntimeError):
    """A checkpoint cannot be resumed: unreadable, or written by a different bird, path or setting."""


@dataclasses.dataclass(frozen=True)
class SynthesisSettings:
    """How a flight is synthesized (see the module docstring for each choice)."""

    iterations: int = 1000  #: annealing iterations per wingbeat (§5.2)
    seed: int = 0
    workers: int = 2  #: candidates evaluated at once (exact speculative annealing, :mod:`workbench.anneal`)
    step: float = STEP
    temperature_scale: float = TEMPERATURE_SCALE
    duration_range: tuple = (0.5, 1.5)  #: beat duration bounds, times the bird's reference period
    symmetric: bool | None = None  #: None: symmetric beats for planar scenarios without side wind
    time_limit_factor: float = 1.6
    end_margin: float | None = None  #: m; default a quarter of a reference beat's travel at the end speed
    lost_distance: float | None = None  #: m; default 3 wing spans
    max_beats: int | None = None
    start_beat: tuple | None = None  #: the first beat's annealing start (27 or 17 values); default the bird's default beat
    optimizer: str = "anneal"  #: which optimizer chooses each beat (workbench.optimize.OPTIMIZERS)
    optimizer_options: tuple = ()  #: its options as (name, value) pairs (annealing's are the fields above)
    weights: tuple | None = None  #: objective weights replacing the bird file's (§5.1), as (name, value) pairs or a mapping, e.g. ``{"w_v": 100}``; None: the file's (Table 2)
    power_weight: float = 0.0  #: w_P of the mechanical power term added to E (beyond the paper; :meth:`BeatProblem.power_term`; a beat's recorded value includes it, its terms do not); 0: the paper's E
    #: The simulator's step, times the bird file's ``time_step_s`` (Table 2); None: :data:`TIME_STEP_MULTIPLE` when
    #: :func:`synthesize` builds the simulator, a given simulator's own (:meth:`time_step`, :func:`synthesis_simulator`).
    time_step_multiple: float | None = None
    #: Appendix B's braking toward the path's speed, so a bird faster than its path is asked to pitch up and brake
    #: (beyond the paper, :func:`workbench.path.desired_orientation`); False: the paper's, the bird's own slowing down.
    flare: bool = False
    #: w_v times this in the windows where the path brakes, in proportion up to :data:`BRAKING_ONSET_G` (beyond the paper,
    #: :func:`path_braking`, :meth:`window_weights`); 1: Table 2's w_v everywhere.
    braking_speed_weight: float = 1.0
    #: In the windows where the path brakes (:func:`path_braking` > 0), a candidate is judged this many of its own
    #: periods past its beat's end, the beat continued (beyond the paper, :meth:`window_lookahead`,
    #: :attr:`BeatProblem.lookahead`); 0: at its end, as §5.1. Annealing's judge only.
    braking_lookahead: float = 0.0

    def __post_init__(self):
        options = self.optimizer_options.items() if isinstance(self.optimizer_options, dict) else self.optimizer_options
        object.__setattr__(self, "optimizer_options", tuple(sorted((str(k), v) for k, v in options)))
        self.make_optimizer()  # an unknown optimizer or option fails here, before any simulation
        if self.weights is not None:
            object.__setattr__(self, "weights", _weight_overrides(self.weights))
        if self.start_beat is not None:
            vec = self.start_beat.to_vector() if isinstance(self.start_beat, WingbeatParams) else self.start_beat
            object.__setattr__(self, "start_beat", tuple(float(v) for v in WingbeatParams.from_vector(vec).to_vector()))
        if int(self.iterations) != self.iterations or self.iterations < 0:
            raise ParameterError("iterations", self.iterations, "a whole number ≥ 0")
        if int(self.workers) != self.workers or self.workers < 1:
            raise ParameterError("workers", self.workers, "a whole number ≥ 1")
        lo, hi = self.duration_range
        if not (0 < lo < hi):
            raise ParameterError("duration_range", self.duration_range, "(lo, hi) with 0 < lo < hi, times the reference period")
        if self.max_beats is not None and self.max_beats < 1:
            raise ParameterError("max_beats", self.max_beats, "a positive number of beats")
        if isinstance(self.power_weight, bool) or not isinstance(self.power_weight, (int, float)) or not (math.isfinite(self.power_weight) and self.power_weight >= 0):
            raise ParameterError("power_weight", self.power_weight, "a finite number >= 0 (0: the paper's E)")
        if self.power_weight and self.optimizer != "anneal":
            raise ParameterError("power_weight", self.power_weight, f"0 with optimizer {self.optimizer!r} (the power term is annealing's; the gradient optimizers judge §5.1's E)")
        object.__setattr__(self, "power_weight", float(self.power_weight))
        if not isinstance(self.flare, (bool, _numpy.bool_)):
            raise ParameterError("flare", self.flare, "True or False (False: the paper's Appendix B)")
        object.__setattr__(self, "flare", bool(self.flare))
        k = self.braking_speed_weight
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not (math.isfinite(k) and k > 0):
            raise ParameterError("braking_speed_weight", k, "a finite number > 0, times w_v where the path brakes (1: Table 2's w_v everywhere)")
        object.__setattr__(self, "braking_speed_weight", float(k))
        look = self.braking_lookahead
        if isinstance(look, bool) or not isinstance(look, (int, float)) or not (math.isfinite(look) and 0 <= look <= MAX_BRAKING_LOOKAHEAD):
            raise ParameterError("braking_lookahead", look, f"a number in [0, {MAX_BRAKING_LOOKAHEAD:g}]: the candidate's own periods judged past its end where the path brakes (0: at its end, §5.1)")
        if look and self.optimizer != "anneal":
            raise ParameterError("braking_lookahead", look, f"0 with optimizer {self.optimizer!r} (the look-ahead is annealing's judge; the gradient optimizers judge the beat's own window)")
        object.__setattr__(self, "braking_lookahead", float(look))
        m = self.time_step_multiple
        if m is not None:
            if isinstance(m, bool) or not isinstance(m, (int, float)) or not (math.isfinite(m) and 0 < m <= MAX_TIME_STEP_MULTIPLE):
                raise ParameterError("time_step_multiple", m, f"a number in (0, {MAX_TIME_STEP_MULTIPLE:g}], times the bird file's time step (None: {TIME_STEP_MULTIPLE:g})")
            object.__setattr__(self, "time_step_multiple", float(m))

    def fingerprint(self) -> dict:
        """The settings that change the result (``workers`` does not; the optimizer only when it is not annealing)."""
        d = dataclasses.asdict(self)
        d.pop("workers")
        d["duration_range"] = list(d["duration_range"])
        d["start_beat"] = list(d["start_beat"]) if d["start_beat"] is not None else None
        if self.optimizer == "anneal" and not self.optimizer_options:  # as runs before the optimizer seam: their checkpoints resume
            d.pop("optimizer"), d.pop("optimizer_options")
        else:
            d["optimizer_options"] = {k: v for k, v in self.optimizer_options}
        if self.weights is None:  # the bird file's: as runs before this field, whose checkpoints resume
            d.pop("weights")
        else:
            d["weights"] = dict(self.weights)
        if not self.power_weight:  # the paper's E: as runs before this field
            d.pop("power_weight")
        if not self.flare:  # the paper's Appendix B: as runs before this field
            d.pop("flare")
        if self.braking_speed_weight == 1.0:  # Table 2's w_v throughout: as runs before this field
            d.pop("braking_speed_weight")
        if not self.braking_lookahead:  # judged at the beat's end: as runs before this field
            d.pop("braking_lookahead")
        if d["time_step_multiple"] in (None, 1.0):  # Table 2's step: as runs before this field (the simulator's dt is in the key anyway)
            d.pop("time_step_multiple")
        return d

    def time_step(self, bird: Bird) -> float:
        """The step (s) :func:`synthesize` builds its simulator with: :attr:`time_step_multiple` (default :data:`TIME_STEP_MULTIPLE`) times the bird file's."""
        multiple = TIME_STEP_MULTIPLE if self.time_step_multiple is None else self.time_step_multiple
        return float(bird.time_step) * multiple

    def objective_weights(self, bird: Bird) -> ObjectiveWeights:
        """The weights the beats are judged with: the bird file's (Table 2), with :attr:`weights` replacing some."""
        return bird.weights if self.weights is None else dataclasses.replace(bird.weights, **dict(self.weights))

    def window_weights(self, bird: Bird, path: FlightPath, s: float) -> ObjectiveWeights:
        """The weights of the window starting at arc length ``s`` of ``path``: :meth:`objective_weights`, w_v times the braking share.

        The share is ``min(1, path_braking / BRAKING_ONSET_G)``: w_v grows from
        its value to :attr:`braking_speed_weight` times it as the path's
        braking ahead grows to :data:`BRAKING_ONSET_G`.
        """
        weights = self.objective_weights(bird)
        if self.braking_speed_weight == 1.0:
            return weights
        share = min(1.0, path_braking(path, s, 1.0 / float(bird.reference.wingbeat_frequency)) / BRAKING_ONSET_G)
        return dataclasses.replace(weights, w_v=weights.w_v * (1.0 + (self.braking_speed_weight - 1.0) * share))

    def window_lookahead(self, bird: Bird, path: FlightPath, s: float) -> float:
        """The look-ahead of the window starting at arc length ``s`` of ``path``: :attr:`braking_lookahead` where the path brakes ahead (:func:`path_braking` > 0), else 0."""
        if not self.braking_lookahead:
            return 0.0
        return self.braking_lookahead if path_braking(path, s, 1.0 / float(bird.reference.wingbeat_frequency)) > 0.0 else 0.0

    def annealing(self) -> Annealing:
        """The annealing these settings describe (§5.2): the default optimizer, and the fallback of the others."""
        return Annealing(self.iterations, self.step, self.temperature_scale, self.workers)

    def make_optimizer(self):
        """The optimizer of each beat (:func:`workbench.optimize.make_optimizer`); the others get :meth:`annealing` to start from or fall back to."""
        if self.optimizer == "anneal":
            if self.optimizer_options:
                raise ParameterError("optimizer_options", dict(self.optimizer_options), "none for anneal (its options are iterations, step, temperature_scale)")
            return self.annealing()
        return make_optimizer(self.optimizer, annealing=self.annealing(), **dict(self.optimizer_options))


def _weight_overrides(weights) -> tuple:
    """``weights`` (a mapping, (name, value) pairs or ObjectiveWeights) as sorted (name, value) pairs, each checked."""
    names = [f.name for f in dataclasses.fields(ObjectiveWeights)]
    if isinstance(weights, ObjectiveWeights):
        weights = dataclasses.asdict(weights)
    try:
        pairs = dict(weights.items() if hasattr(weights, "items") else weights)
    except (TypeError, ValueError):
        raise ParameterError("weights", weights, f"a mapping of some of {', '.join(names)} to numbers") from None
    out = []
    for name, value in sorted(pairs.items()):
        if name not in names:
            raise ParameterError("weights", name, f"one of {', '.join(names)}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"weights.{name}", value, "a finite number >= 0") from None
        if not (math.isfinite(number) and number >= 0):
            raise ParameterError(f"weights.{name}", value, "a finite number >= 0")
        out.append((str(name), number))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class BeatRecord:
    """One synthesized wingbeat: the chosen beat, its exact E, where it left the bird, and how it was found.

    The ``history_*`` arrays are the optimizer's evaluations in order
    (:class:`workbench.optimize.OptimizerHistory`): E, wall time and kind of
    each; annealing's own (terms, acceptance, temperature, the parameter
    moved, the candidate) are empty for the other optimizers.
    """

    index: int
    start: float  #: ``T_k``, s
    restart: float  #: ``t_s``, the state the optimization started from, s
    params: _numpy.ndarray  #: (27,) WingbeatParams.to_vector()
    symmetric: bool
    value: float  #: the exact E of the chosen beat (§5.1)
    terms: _numpy.ndarray  #: (6,) E_p ... E_f
    value_start: float  #: E of the beat the optimization started from
    deviation: float  #: m, distance of the trunk from p at the end of the committed stretch
    speed_error: float  #: m/s, |q̇_p| - v(s) there
    s: float  #: arc length of the closest path point there
    acceptance_rate: float  #: annealing's (0 for the other optimizers)
    evaluations: int
    wall_time: float  #: s
    history_values: _numpy.ndarray  #: (n,) E of every evaluation
    history_terms: _numpy.ndarray  #: (n, 6) annealing's candidates' terms
    history_accepted: _numpy.ndarray  #: (n,) bool, annealing
    history_temperature: _numpy.ndarray  #: (n,) annealing
    history_index: _numpy.ndarray  #: (n,) parameter moved, annealing
    history_candidates: _numpy.ndarray  #: (n, d) annealing
    optimizer: str = "anneal"  #: who chose the beat (workbench.optimize.OPTIMIZERS)
    history_wall_times: _numpy.ndarray = dataclasses.field(default_factory=lambda: _numpy.zeros(0))  #: (n,) s since the beat's optimization started
    history_kinds: _numpy.ndarray = dataclasses.field(default_factory=lambda: _numpy.zeros(0, dtype=str))  #: (n,) "value" or "gradient"
    gradient_evaluations: int = 0
    optimizer_status: str = "ok"  #: "ok", or what went wrong (and what the loop did: "fell back to annealing: ...")
    duration_bounds: tuple = (math.nan, math.nan)  #: s, the bounds the beat's duration was searched in

    @property
    def beat(self) -> WingbeatParams:
        return WingbeatParams.from_vector(self.params)

    @property
    def duration(self) -> float:
        return float(self.params[WingbeatParams.names().index("uT")])

    @property
    def frequency(self) -> float:
        return 1.0 / self.duration


# --- physics helpers -----------------------------------------------------------------------


def pennycuick_frequency(mass, span, area, gravity=9.81, rho=1.225) -> float:
    """Pennycuick 1996's wingbeat frequency ``f = m^(3/8) g^(1/2) b^(-23/24) S^(-1/3) ρ^(-3/8)`` (Hz).

    ``span`` the full span (m), ``area`` both wings (m²); J Exp Biol 199:1613
    (the formula of ``shared/reference/birds.md``).
    """
    return float(mass ** (3 / 8) * gravity**0.5 * span ** (-23 / 24) * area ** (-1 / 3) * rho ** (-3 / 8))


def path_braking(path: FlightPath, s: float, period: float) -> float:
    """The braking the path asks ahead of arc length ``s``, in g: ``max(0, v0² - v1²) / (2 L g)`` (beyond the paper).

    ``v0`` is the desired speed at ``s``, ``v1`` at ``s + L``, ``L`` the travel
    of :data:`BRAKING_LOOKAHEAD_PERIODS` periods ``period`` (s) at ``v0``, cut
    at the path's end: the mean deceleration a bird on schedule needs over
    the coming beats. 0 where the path keeps or gains speed, and at its end.
    """
    length = float(path.length)
    s0 = min(max(float(s), 0.0), length)
    v0 = float(path.speed(s0))
    ahead = min(v0 * BRAKING_LOOKAHEAD_PERIODS * float(period), length - s0)
    if ahead <= 0.0:
        return 0.0
    v1 = float(path.speed(s0 + ahead))
    return max(0.0, v0 * v0 - v1 * v1) / (2.0 * ahead * GRAVITY)


def initial_flight_state(sim: Simulator, path: FlightPath, speed: float, wind=(0.0, 0.0, 0.0)) -> _numpy.ndarray:
    """``q0 <- p(0)``, ``q̇0 <- v(0)`` (§6): the bird at the path's start, flying along its tangent at ``speed``.

    The trunk takes Appendix B's desired orientation there (level flight:
    upright, facing the horizontal airspeed); its velocity is ``speed`` along
    the path's tangent; wings and feathers in the neutral pose.
    """
    x = _numpy.array(sim.initial_state(speed, position=tuple(path.point(0.0))), dtype=float)
    q = desired_orientation(path, 0.0, speed, speed, 1.0, wind=wind)
    x[StateLayout.QUATERNION] = q
    v_world = speed * _numpy.asarray(path.tangent(0.0), dtype=float)
    x[StateLayout.LINEAR_VELOCITY] = rotation_matrices(q).T @ v_world
    return x


def _on_pattern(x, beat: WingbeatParams, limits) -> _numpy.ndarray:
    """``x`` with the wing and tail joints on ``beat``'s PD targets at its start (angles and rates).

    The first beat's candidates start in their own pose: from the neutral
    pose (straight wings, outside the beat's ranges) the PD law would first
    snap the joints over, a transient no beat chose.
    """
    from workbench.skeleton import TREE_DOFS
    from workbench.wingbeat import CONTROLLED_DOFS, targets

    tg = targets(beat, 0.0, limits)
    q, qd = _numpy.asarray(tg.q, dtype=float).reshape(-1), _numpy.asarray(tg.qdot, dtype=float).reshape(-1)
    y = _numpy.array(x, dtype=float, copy=True)
    layout = StateLayout.of(y)
    for dof in TREE_DOFS:
        i = CONTROLLED_DOFS.index(dof)
        y[layout.joint_angle(dof)], y[layout.joint_rate(dof)] = q[i], qd[i]
    y[layout.TAIL_SPREAD] = q[CONTROLLED_DOFS.index("tail_spread")]
    return y


def _is_planar(scenario: Scenario) -> bool:
    """A path in one vertical plane through its start heading, with no wind across it."""
    pts = _numpy.asarray(scenario.path.points, dtype=float)
    t0 = _numpy.asarray(scenario.path.tangent(0.0), dtype=float)
    side = _numpy.cross([0.0, 0.0, 1.0], t0)
    if _numpy.linalg.norm(side) < 1e-9:
        return False
    side /= _numpy.linalg.norm(side)
    off = _numpy.abs((pts - pts[0]) @ side).max()
    winds = [scenario.wind] + [g.vector for g in scenario.gusts]
    return bool(off < 1e-9 and all(abs(_numpy.dot(w, side)) < 1e-12 for w in winds))


def _mirror_plane(sim: Simulator, scenario: Scenario, symmetric: bool):
    """``(MirrorCoordinates, y)`` for symmetric beats along a path in the world's x-z plane at ``y``, else None.

    Symmetric beats cannot correct a sideways drift, and the bird's lateral
    motion is unstable: the rounding of the two sides' sums alone would grow
    into a roll (:mod:`workbench.symmetry`), so such a flight's state is
    projected back onto symmetric flight after every beat.
    """
    points = _numpy.asarray(scenario.path.points, dtype=float)
    if not symmetric or not _is_planar(scenario) or _numpy.ptp(points[:, 1]) > 1e-9:
        return None
    return MirrorCoordinates(sim), float(points[0, 1])


def _nominal_time(path: FlightPath) -> float:
    s = _numpy.linspace(0.0, path.length, 401)
    v = _numpy.maximum(_numpy.asarray(path.speed(s), dtype=float), 0.5)
    return float(_numpy.trapezoid(1.0 / v, s))


def _extended(path: FlightPath, length: float) -> FlightPath:
    """``path`` continued straight along its end tangent for ``length`` m at its end speed."""
    end, tangent = _numpy.asarray(path.point(path.length), dtype=float), _numpy.asarray(path.tangent(path.length), dtype=float)
    extra = end + _numpy.outer([0.5 * length, length], tangent)
    speeds = _numpy.append(path.speeds, [path.speeds[-1]] * 2)
    return FlightPath(_numpy.vstack([path.points, extra]), speeds, path.name)


def _file_hash(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16] if path and Path(path).is_file() else ""


def _edit_digest(bird: Bird) -> str:
    """A digest of ``bird`` when it is not what its file says (edited in memory, e.g. :meth:`Bird.with_curves`), else ``""``."""
    try:
        same = repr(load_bird(bird.path)) == repr(bird)
    except Exception:  # noqa: BLE001 - no readable file behind it (a Bird built by hand): only its contents identify it
        same = False
    return "" if same else hashlib.sha256(repr(bird).encode()).hexdigest()[:16]


# --- the result --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class FlightResult:
    """A synthesized flight: the whole trajectory, every beat, and how the run ended."""

    bird: str
    scenario: str
    settings: SynthesisSettings
    trajectory: Trajectory
    beats: tuple
    status: str  #: "reached_end" (on the path), "ended_off_path", "time_limit", "max_beats" or "diverged"
    wall_time: float  #: s, annealing and simulation (a resumed run adds its parts)
    path: FlightPath
    reference: dict  #: the bird's mass, span, area, reference frequency and the Pennycuick prediction
    message: str = ""
    limits: object = None  #: the bird's JointLimits, for the PD targets in the results file
    bird_file: str = ""  #: the bird file read (a user's own file is named by its path)
    weights: tuple | None = None  #: the objective weights w_p ... w_f the beats were judged with

    @property
    def reached_end(self) -> bool:
        return self.status == "reached_end"

    def deviations(self) -> _numpy.ndarray:
        """Per beat, the trunk's distance from the path at the end of its committed stretch (m)."""
        return _numpy.array([b.deviation for b in self.beats])

    def speed_errors(self) -> _numpy.ndarray:
        return _numpy.array([b.speed_error for b in self.beats])

    def frequencies(self) -> _numpy.ndarray:
        return _numpy.array([b.frequency for b in self.beats])

    def cruise_frequency(self) -> float:
        """Median wingbeat frequency of the beats flown near the path's top speed, on straight, level stretches (Hz)."""
        return results.cruise_frequency(self.path, self.beats)

    def as_flight(self) -> results.Flight:
        """The flight as :mod:`workbench.results` reads files: arrays (every sample, no PD targets) and summary."""
        return results.Flight(results.flight_arrays(self, targets=False), self.summary())

    def summary(self) -> dict:
        """The JSON summary (format :data:`FORMAT_VERSION`, :func:`workbench.results.summarize`), computed once."""
        if "_summary" not in self.__dict__:  # the Strouhal number re-evaluates feather geometry: seconds
            object.__setattr__(self, "_summary", results.summarize(self))
        return self.__dict__["_summary"]

    def save(
        self, out, *, every: int = 1, feather_forces_every: int | None = None, simulator: Simulator | None = None, history_terms: bool = True, single: bool = False
    ) -> tuple[Path, Path]:
        """Write ``flight.npz`` (arrays) and ``summary.json`` into ``out``; returns both paths (:func:`workbench.results.write`)."""
        return results.write(self, out, every=every, feather_forces_every=feather_forces_every, simulator=simulator, history_terms=history_terms, single=single)


# --- the loop ----------------------------------------------------------------------------


def _bounds(bird: Bird, settings: SynthesisSettings, symmetric: bool, min_duration: float):
    lo, hi = WingbeatParams.bounds(symmetric)
    i = WingbeatParams.names(symmetric).index("uT")
    period = 1.0 / bird.reference.wingbeat_frequency
    lo[i] = max(lo[i], settings.duration_range[0] * period, min_duration)
    hi[i] = max(lo[i], min(hi[i], settings.duration_range[1] * period))
    if symmetric:  # a twisted tail would roll and yaw the bird out of its plane, beyond a symmetric beat's reach
        j = WingbeatParams.names(symmetric).index("u7")
        lo[j] = hi[j] = bird.limits.straight_tail()
    return lo, hi


def _start_vector(prev: WingbeatParams | None, bird: Bird, symmetric: bool, lo, hi, start_beat=None):
    if prev is None:
        beat = bird.default_wingbeat() if start_beat is None else WingbeatParams.from_vector(start_beat)
    else:
        beat = prev
    if symmetric:
        beat = beat.replace(right=beat.left)
    return _numpy.clip(beat.to_vector(symmetric), lo, hi)


class _Loop:
    """The loop's state between beats: what a checkpoint holds."""

    def __init__(self, x, t_s, T):
        self.x, self.t_s, self.T = x, t_s, T
        self.prev: WingbeatParams | None = None
        self.prev_start = 0.0
        self.s_hint = 0.0
        self.forward = None
        self.times = [_numpy.array([t_s])]
        self.states = [x[None, :].copy()]
        self.outputs = [_numpy.zeros((0, N_Y))]
        self.winds = [_numpy.zeros((0, 3))]
        self.beats: list[BeatRecord] = []
        self.wall = 0.0
        self.status = ""
        self.message = ""


def synthesis_simulator(bird, settings: SynthesisSettings | None = None, **options) -> Simulator:
    """The simulator :func:`synthesize` builds for ``bird`` under ``settings``: :func:`workbench.simulate.build` at :meth:`SynthesisSettings.time_step`.

    ``options`` are :func:`~workbench.simulate.build`'s (``mode``, ``cache_dir``,
    ...; not ``dt``, which the settings give).
    """
    if "dt" in options:
        raise ParameterError("dt", options["dt"], "no dt here: the step is SynthesisSettings.time_step_multiple times the bird file's")
    bird = bird if isinstance(bird, Bird) else load_bird(bird)
    return build(bird, dt=(settings or SynthesisSettings()).time_step(bird), **options)


def _synthesis_simulator(bird: Bird, settings: SynthesisSettings, simulator):
    """``(simulator, settings)`` of a run: the given simulator, or one built at the settings' step; the settings then name the step multiple it has."""
    if simulator is None:
        sim = synthesis_simulator(bird, settings)
    else:
        sim = simulator
        multiple = float(sim.dt) / float(bird.time_step)
        if settings.time_step_multiple is not None and not math.isclose(multiple, settings.time_step_multiple, rel_tol=1e-9):
            raise ParameterError(
                "simulator", f"{sim!r} (a step {multiple:.6g} times the bird file's {bird.time_step:g} s)",
                f"a simulator at time_step_multiple = {settings.time_step_multiple:g} times it (synthesis_simulator builds one), or time_step_multiple=None",
            )  # fmt: skip
        settings = dataclasses.replace(settings, time_step_multiple=round(multiple, 12))
    return sim, dataclasses.replace(settings, time_step_multiple=settings.time_step_multiple or TIME_STEP_MULTIPLE)


def synthesize(
    bird,
    scenario,
    settings: SynthesisSettings | None = None,
    *,
    out=None,
    resume: bool = False,
    simulator: Simulator | None = None,
    progress: Callable | None = None,
    **overrides,
) -> FlightResult:
    """Synthesize a flight of ``bird`` along ``scenario`` (§6): anneal each wingbeat, commit it, go on.

    Parameters
    ----------
    bird : str, path or Bird
    scenario : str, path or Scenario
        A bundled scenario name (``"eagle-full"``), a scenario file, or a Scenario.
    settings : SynthesisSettings, optional
        Or give its fields as keyword arguments (``iterations=200, seed=3``).
    out : path, optional
        Directory for ``checkpoint.npz`` (written after every beat). Without
        it the run keeps no checkpoint.
    resume : bool
        Continue from ``out``'s checkpoint (:class:`CheckpointError` if it was
        written for another bird, scenario or settings).
    simulator : Simulator, optional
        A built simulator of the bird (default :func:`synthesis_simulator`:
        ``workbench.simulate.build(bird)`` at the settings' step). Its ``dt``
        is the run's step: ``settings.time_step_multiple``, if given, must
        match it, and the result's settings record it.
    progress : callable, optional
        ``progress(event, **info)``: ``("beat_start", index, time, s, length,
        problem)``, ``problem`` the :class:`BeatProblem` the beat is about
        to be chosen on (to judge other candidates of it:
        ``benchmarks/frequency_terms.py``),
        ``("iteration", index, k, iterations, value, best)``,
        ``("beat_end", record)``.
    """
    if settings is None:
        settings = SynthesisSettings(**overrides)
    elif overrides:
        settings = dataclasses.replace(settings, **overrides)
    bird = bird if isinstance(bird, Bird) else load_bird(bird)
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sim, settings = _synthesis_simulator(bird, settings, simulator)
    wind = scenario.wind_field
    mass = float(bird.mass)
    f_ref = float(bird.reference.wingbeat_frequency)
    settings, symmetric, window, path = _setup(bird, scenario, settings)
    mirror = _mirror_plane(sim, scenario, symmetric)
    end_margin = settings.end_margin
    time_limit = settings.time_limit_factor * _nominal_time(scenario.path) + 2.0 / f_ref
    path_end = float(path.closest(scenario.path.point(scenario.path.length)))
    reference = {
        "mass_kg": mass,
        "span_m": float(bird.reference.span),
        "wing_area_m2": float(bird.reference.wing_area),
        "wingbeat_frequency_hz": f_ref,
        "pennycuick_1996_hz": pennycuick_frequency(mass, float(bird.reference.span), float(bird.reference.wing_area)),
        # Table 2's paper-only numbers: None for a bird the paper does not have.
        "paper_optimization_time_min": None if bird.reference.optimization_time_min is None else float(bird.reference.optimization_time_min),
        "paper_flight_time_s": None if bird.reference.flight_time is None else float(bird.reference.flight_time),
        "time_step_s": float(sim.dt),
        # The induced and body drag beyond the paper (workbench.extra_drag), None for the paper's model.
        "extra_drag": None if sim.bird.extra_drag is None else dataclasses.asdict(sim.bird.extra_drag),
    }
    fingerprint = json.dumps(
        {
            "format_version": CHECKPOINT_VERSION,
            "bird": bird.name,
            "bird_file": _file_hash(bird.path),
            "scenario": scenario.name,
            "scenario_file": _file_hash(scenario.source),
            "settings": settings.fingerprint(),
            # The C feather kernel's last bits differ from the traced one's: a run resumes on the kernel it began with.
            "simulator": sim.cache_key + ("|feather_kernel=c" if getattr(sim, "feather_kernel", "casadi") == "c" else ""),
        }
        # A bird edited in memory (its file's hash unchanged) flies another flight; only then is the key added,
        # so checkpoints of file birds written before it stay resumable.
        | ({"bird_edited": digest} if out is not None and (digest := _edit_digest(sim.bird)) else {}),
        sort_keys=True,
    )
    out = Path(out) if out is not None else None
    loop = _resume(out, fingerprint) if resume else None
    if resume and loop is None:
        raise CheckpointError(f"{out}: no {_CHECKPOINT} to resume (run without --resume to start)")
    if loop is None:
        x0 = initial_flight_state(sim, path, float(scenario.start_speed), wind.at(0.0))
        loop = _Loop(x0, 0.0, 0.0)

    def report(event, **info):
        if progress is not None:
            progress(event, **info)

    while not loop.status:
        position = loop.x[:3]
        s_c = float(path.closest(position, s_hint=loop.s_hint, window=window))
        k = len(loop.beats)
        if s_c >= path_end - end_margin:
            off = float(_numpy.linalg.norm(position - _numpy.asarray(path.point(s_c), dtype=float)))
            if off <= settings.lost_distance:
                loop.status = "reached_end"
            else:  # the closest path point is at the end, but the bird is not on the path there
                loop.status = "ended_off_path"
                loop.message = f"at the path's end the bird is {off:.2f} m from it (more than {settings.lost_distance:.2f} m): it did not follow the path"
            break
        if loop.t_s >= time_limit:
            loop.status, loop.message = "time_limit", f"not at the path's end after {loop.t_s:.2f} s (limit {time_limit:.2f} s): the bird cannot keep up"
            break
        if settings.max_beats is not None and k >= settings.max_beats:
            loop.status = "max_beats"
            break
        started = time.perf_counter()
        problem = _problem(sim, bird, scenario, path, wind, loop, s_c, settings, symmetric, window)
        report("beat_start", index=k, time=loop.t_s, s=s_c, length=path_end, problem=problem)
        record, committed = _one_beat(problem, k, settings, report)
        loop.wall += time.perf_counter() - started
        if record is None:
            loop.status, loop.message = "diverged", committed
            break
        traj = committed
        if k == 0:  # the first beat started on its own pattern (_on_pattern)
            loop.states[0] = traj.states[:1].copy()
        loop.times.append(traj.times[1:])
        loop.states.append(traj.states[1:])
        loop.outputs.append(_numpy.column_stack([traj.aero_force, traj.joint_torques, traj.feather_backward_sq]))
        loop.winds.append(traj.wind)
        loop.beats.append(dataclasses.replace(record, wall_time=time.perf_counter() - started))
        loop.prev_start, loop.prev = loop.T, record.beat
        loop.T = loop.T + record.duration
        loop.x, loop.t_s = traj.states[-1].copy(), float(traj.times[-1])
        if mirror is not None:  # rounding must not grow into a roll that no symmetric beat can undo
            loop.x = mirror[0].symmetrize(loop.x, mirror[1])
            loop.states[-1][-1] = loop.x
        loop.s_hint = record.s
        loop.forward = _numpy.asarray(path.tangent(record.s), dtype=float)
        report("beat_end", record=loop.beats[-1])
        if out is not None:
            _write_checkpoint(out, fingerprint, loop)

    traj = Trajectory(
        _numpy.concatenate(loop.times),
        _numpy.concatenate(loop.states),
        sim.names,
        _numpy.concatenate(loop.outputs)[:, 0:3],
        _numpy.concatenate(loop.winds),
        _numpy.concatenate(loop.outputs)[:, 3 : N_Y - 1],
        _numpy.concatenate(loop.outputs)[:, N_Y - 1],
    )
    w = settings.objective_weights(bird)
    result = FlightResult(
        bird.name, scenario.name, settings, traj, tuple(loop.beats), loop.status, loop.wall, scenario.path, reference, loop.message, bird.limits,
        bird_file=str(bird.path), weights=(w.w_p, w.w_v, w.w_r, w.w_w, w.w_u, w.w_f),
    )
    if out is not None:
        _write_checkpoint(out, fingerprint, loop)
    return result


@dataclasses.dataclass(frozen=True, eq=False)
class BeatProblem:
    """One wingbeat's optimization as the loop sets it up (§5, §6): what annealing minimizes.

    The bird's state ``x0`` at the restart ``t_s`` (``T - tb``, or 0 for the
    first beat); the previous beat ``prev`` (None for the first) it blends out
    of; the beat being chosen starts at ``T``. A candidate ``u`` (a vector in
    ``WingbeatParams`` order, 17 entries when ``symmetric``) is simulated
    from ``t_s`` to the end of its beat and judged by the six terms of §5.1
    against the merging path ``path`` (``p'``).
    """

    simulator: Simulator
    scenario: Scenario
    path: FlightPath  #: the merging path p' the beat is judged on
    x0: _numpy.ndarray  #: the state at the restart
    t_s: float
    T: float
    prev: WingbeatParams | None
    prev_start: float
    lower: _numpy.ndarray
    upper: _numpy.ndarray
    x_start: _numpy.ndarray  #: where annealing starts: the previous beat, or the first beat's start
    symmetric: bool
    window: float  #: how far along the path (m) the closest point is searched
    wind: Wind
    route: FlightPath  #: the scenario's path (continued straight past its end) progress is measured on
    s_start: float  #: arc length on ``route`` closest to the bird at the restart
    forward: _numpy.ndarray | None = None  #: facing to keep on vertical path stretches (Appendix B)
    weights: ObjectiveWeights | None = None  #: the objective's weights (``SynthesisSettings.window_weights``: the file's with the overrides, w_v firmer where the path brakes); None: the bird file's
    power_weight: float = 0.0  #: w_P of :meth:`power_term` in :meth:`objective` (``SynthesisSettings.power_weight``)
    flare: bool = False  #: Appendix B's braking toward the path's speed (``SynthesisSettings.flare``, beyond the paper)
    compiled_objective: bool = True  #: judge candidates in one compiled call where the simulator is compiled (:meth:`objective`)
    #: A candidate is simulated and judged this many of its own periods past its beat's end, the beat continued
    #: (``SynthesisSettings.braking_lookahead`` where the path brakes; beyond the paper); 0: at its end (§5.1).
    lookahead: float = 0.0

    @property
    def objective_weights(self) -> ObjectiveWeights:
        """The weights a candidate is judged with: :attr:`weights`, or the bird file's (Table 2)."""
        return self.bird.weights if self.weights is None else self.weights

    @property
    def sim(self) -> Simulator:
        return self.simulator

    @property
    def bird(self) -> Bird:
        return self.simulator.bird

    @property
    def names(self) -> tuple:
        return WingbeatParams.names(self.symmetric)

    def beat(self, vector) -> WingbeatParams:
        """The WingbeatParams of a candidate vector."""
        return WingbeatParams.from_vector(_numpy.asarray(vector, dtype=float), symmetric=self.symmetric)

    def vector(self, base=None, clip=True, **values) -> _numpy.ndarray:
        """``base`` (default ``x_start``) with entries replaced by name (``vector(uT=0.3)``), clipped to the bounds unless ``clip=False``."""
        x = _numpy.array(self.x_start if base is None else base, dtype=float)
        for name, value in values.items():
            if name not in self.names:
                raise ParameterError("name", name, f"one of {self.names}")
            x[self.names.index(name)] = value
        return _numpy.clip(x, self.lower, self.upper) if clip else x

    def default_start(self) -> _numpy.ndarray:
        """The bird's default beat (:meth:`Bird.default_wingbeat`) as a vector within the bounds.

        A start for when the previous beat, continued from here, no longer
        flies (its simulation diverges, so E is infinite and annealing has no
        temperature to start at).
        """
        return _start_vector(None, self.bird, self.symmetric, self.lower, self.upper)

    def start_state(self, beat: WingbeatParams) -> _numpy.ndarray:
        """The state a candidate starts from: ``x0``; for the first beat with the joints on its own pattern (:func:`_on_pattern`)."""
        return self.x0 if self.prev is not None else _on_pattern(self.x0, beat, self.bird.limits)

    def packed(self, beat: WingbeatParams) -> _numpy.ndarray:
        """The simulator's parameter vector: the previous beat blended into ``beat`` at ``T`` (§4.3)."""
        return schedule_parameters(self.prev, beat, self.prev_start, self.T)

    def simulate(self, vector) -> Trajectory:
        """Roll a candidate out from the restart to the end of its beat (raises SimulationDiverged).

        With a :attr:`lookahead` the rollout runs on ``lookahead`` of the
        beat's periods past its end, the beat continued (its pattern is
        periodic), and the candidate is judged there.
        """
        beat = vector if isinstance(vector, WingbeatParams) else self.beat(vector)
        end = self.T + (1.0 + self.lookahead) * float(beat.duration)
        return self.simulator.rollout(self.packed(beat), self.start_state(beat), self.t_s, end - self.t_s, self.wind)

    def evaluate(self, vector, trajectory=None, weights=None):
        """The :class:`workbench.objective.Evaluation` of a candidate (simulated here unless ``trajectory`` is given)."""
        beat = vector if isinstance(vector, WingbeatParams) else self.beat(vector)
        traj = self.simulate(beat) if trajectory is None else trajectory
        beats, starts = ([self.prev, beat], [self.prev_start, self.T]) if self.prev is not None else ([beat], [self.T])
        w = self.objective_weights if weights is None else weights
        return evaluate(traj, self.path, w, float(self.bird.mass), beats, starts, s_hint=0.0, window=self.window, previous_forward=self.forward, flare=self.flare)

    def power_term(self, trajectory: Trajectory) -> float:
        """The candidate's mean positive joint power over its rollout, per weight and the path's top speed (beyond the paper).

        ``P̄ / (m g U_max)``: a cost of transport at a fixed speed, so a slow
        takeoff is not charged more per watt than cruise. ``P̄`` is the
        joints' positive work (:func:`workbench.results.positive_joint_work`)
        over the rollout's time. The paper found an actuation cost "fights
        with E_p and E_v" in takeoffs (§5.1) and leaves the bird's energy
        consumption to future work (§8); Pennycuick's power curve is the
        yardstick (``summary.json``'s ``cruise_power_over_pennycuick``).
        """
        times = _numpy.asarray(trajectory.times, dtype=float)
        top_speed = float(_numpy.max(self.scenario.path.speeds))
        return float(results.positive_joint_work(trajectory).sum()) / (float(times[-1] - times[0]) * self.simulator.weight * top_speed)

    def objective(self, vector):
        """``(E + w_P power, terms)`` of a candidate, for :func:`workbench.anneal.anneal`; a diverged one is ``(inf, inf, ...)``.

        ``terms`` are §5.1's six; the power term (:meth:`power_term`) joins
        only the total, and only with a :attr:`power_weight`.

        Where the simulator is compiled (and :attr:`compiled_objective`, and
        no :attr:`lookahead`)
        the candidate is judged in one compiled call, Python nowhere between
        its vector and its E: the rollout, the path look-up, the six terms
        and the power term's mean power in C
        (:class:`workbench.optimize.shooting.CandidateModel`, §5.1), the GIL
        released, so the speculative annealing's threads (§5.2,
        :mod:`workbench.anneal`) run at once. It equals
        :meth:`python_objective`, the reference, to rounding (measured: E
        to 1e-15 relative; the path look-up, :mod:`workbench.path_window`,
        is good to ~1e-12; the tests hold it to 1e-9), a diverged candidate
        included. Otherwise, and for a candidate whose steps exceed the
        compiled horizon, :meth:`python_objective`.
        """
        judge = self._candidate_objective
        if judge is not None:
            value = judge(vector)
            if value is not None:
                return value
        return self.python_objective(vector)

    @functools.cached_property
    def _candidate_objective(self):
        """The compiled judge of this beat (:class:`workbench.optimize.shooting.CandidateObjective`), or None where it does not apply."""
        sim = self.simulator
        if not self.compiled_objective or self.lookahead or sim.stepper is None or sim.stepper.mode != "compiled":
            return None  # the compiled graph judges a beat at its own end: a look-ahead is judged in Python
        from workbench.optimize import shooting

        try:
            model = shooting.candidate_model(sim, self.symmetric, shooting.horizon_for(self))
            return shooting.CandidateObjective(model, self)
        except (CompilationError, ParameterError) as e:  # no compiler, or a window with more spline pieces than the graph holds
            log.info("beat at t = %.3f s judged in Python: %s", self.t_s, e)
            return None

    def python_objective(self, vector):
        """:meth:`objective` in Python: :meth:`simulate` (the compiled or numpy step), :meth:`evaluate` and :meth:`power_term`; the reference."""
        try:
            traj = self.simulate(vector) if self.power_weight else None
            ev = self.evaluate(vector, trajectory=traj)
        except SimulationDiverged:
            return math.inf, _numpy.full(len(TERMS), math.inf)
        power = self.power_weight * self.power_term(traj) if self.power_weight else 0.0
        return ev.total + power, ev.terms.as_array()

    def commit(self, beat: WingbeatParams) -> Trajectory:
        """The chosen beat simulated up to the next beat's restart, ``T + u_T - u_T / 4`` (§6)."""
        tb_next = half_width_after(beat)
        return self.simulator.rollout(self.packed(beat), self.start_state(beat), self.t_s, self.T + float(beat.duration) - tb_next - self.t_s, self.wind)


def _problem(sim, bird, scenario, path, wind, loop: _Loop, s_c, settings, symmetric, window) -> BeatProblem:
    prev = loop.prev
    tb = half_width_after(prev) if prev is not None else 0.0
    lo, hi = _bounds(bird, settings, symmetric, 2.0 * tb)
    return BeatProblem(
        sim,
        scenario,
        merging_path(path, loop.x[:3], s_c),
        loop.x,
        loop.t_s,
        loop.T,
        prev,
        loop.prev_start,
        lo,
        hi,
        _start_vector(prev, bird, symmetric, lo, hi, settings.start_beat),
        symmetric,
        window,
        wind,
        path,
        s_c,
        loop.forward,
        settings.window_weights(bird, path, s_c),
        settings.power_weight,
        settings.flare,
        lookahead=settings.window_lookahead(bird, path, s_c),
    )


def _setup(bird: Bird, scenario: Scenario, settings: SynthesisSettings):
    """What the loop derives from the bird, scenario and settings: symmetry, margins, limits, the judged path."""
    f_ref = float(bird.reference.wingbeat_frequency)
    symmetric = _is_planar(scenario) if settings.symmetric is None else bool(settings.symmetric)
    end_speed = float(scenario.path.speed(scenario.path.length))
    end_margin = settings.end_margin if settings.end_margin is not None else max(0.5 * end_speed / f_ref, 1e-3 * scenario.path.length)
    lost = settings.lost_distance if settings.lost_distance is not None else 3.0 * float(bird.reference.span)
    settings = dataclasses.replace(settings, end_margin=float(end_margin), lost_distance=float(lost))
    window = 4.0 * float(_numpy.max(scenario.path.speeds)) * settings.duration_range[1] / f_ref + 1.0
    # The path the beats are judged on runs on straight past the end, so the last beat is
    # not pulled back toward the end point; the run stops half a beat before it.
    path = _extended(scenario.path, window)
    return settings, symmetric, window, path


def first_beat_problem(simulator: Simulator, scenario="", settings: SynthesisSettings | None = None) -> BeatProblem:
    """The first wingbeat of ``scenario`` (default the bird's cruise) exactly as :func:`synthesize` anneals it.

    For lessons and experiments: ``anneal(problem.objective, problem.x_start, problem.lower, problem.upper)``
    is the synthesis's first beat.
    """
    bird = simulator.bird
    scenario = scenario or f"{bird.name}-cruise"
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    settings, symmetric, window, path = _setup(bird, scenario, SynthesisSettings() if settings is None else settings)
    wind = scenario.wind_field
    x0 = initial_flight_state(simulator, scenario.path, float(scenario.start_speed), wind.at(0.0))
    loop = _Loop(x0, 0.0, 0.0)
    s_c = float(path.closest(x0[:3], s_hint=0.0, window=window))
    return _problem(simulator, bird, scenario, path, wind, loop, s_c, settings, symmetric, window)


def _one_beat(problem: BeatProblem, k, settings, report):
    """Optimize beat ``k`` (falling back to annealing when the optimizer fails); ``(record, committed trajectory)`` or ``(None, message)``."""
    optimizer = settings.make_optimizer()
    seed = _numpy.random.SeedSequence([int(settings.seed), k])
    result = _optimize(optimizer, problem, k, seed, report)
    status = result.status
    if result.failed:
        # A gradient method may fail (infeasible, iteration limit, NaN): the beat is annealed instead, and the record says so.
        report("fallback", index=k, optimizer=optimizer.name, status=result.status, message=result.message)
        fallback = _optimize(settings.annealing(), problem, k, seed, report)
        status = f"fell back to annealing: {result.status}" + (f" ({result.message})" if result.message else "")
        result = fallback
    if not math.isfinite(result.value):
        return None, f"beat {k} at t = {problem.t_s:.3f} s: every candidate diverged"
    best = problem.beat(result.x)
    committed = problem.commit(best)
    path = problem.route
    end = committed.states[-1]
    s_end = float(path.closest(end[:3], s_hint=problem.s_start, window=problem.window))
    speed = float(_numpy.linalg.norm(committed.velocity[-1]))
    h = result.history
    d = len(problem.x_start)
    extra = lambda key, empty: _numpy.asarray(h.extras[key]) if key in h.extras else empty  # noqa: E731
    record = BeatRecord(
        index=k,
        start=float(problem.T),
        restart=float(problem.t_s),
        params=best.to_vector(),
        symmetric=problem.symmetric,
        value=result.value,
        terms=result.terms,
        value_start=result.value_start,
        deviation=float(_numpy.linalg.norm(end[:3] - _numpy.asarray(path.point(s_end), dtype=float))),
        speed_error=speed - float(path.speed(s_end)),
        s=s_end,
        acceptance_rate=float(result.extras.get("acceptance_rate", 0.0)),
        evaluations=result.evaluations,
        wall_time=0.0,
        history_values=h.values,
        history_terms=extra("terms", _numpy.zeros((0, len(TERMS)))),
        history_accepted=extra("accepted", _numpy.zeros(0, dtype=bool)),
        history_temperature=extra("temperatures", _numpy.zeros(0)),
        history_index=extra("indices", _numpy.zeros(0, dtype=int)),
        history_candidates=extra("candidates", _numpy.zeros((0, d))),
        optimizer=result.optimizer,
        history_wall_times=h.wall_times,
        history_kinds=_numpy.asarray(h.kinds, dtype=str),
        gradient_evaluations=result.gradient_evaluations,
        optimizer_status=status,
        duration_bounds=(float(problem.lower[problem.names.index("uT")]), float(problem.upper[problem.names.index("uT")])),
    )
    return record, committed


def _optimize(optimizer, problem, k, seed, report):
    """One optimizer on one beat, reporting progress about every hundredth of its budget."""
    budget = int(getattr(optimizer, "budget", 0)) or 1
    every = max(1, budget // 100)

    def on_evaluation(j, value, best):
        if j % every == 0 or j == budget - 1:
            report("iteration", index=k, k=j + 1, iterations=budget, value=value, best=best)

    return optimizer.optimize(problem, seed=seed, callback=on_evaluation)


# --- checkpoints -------------------------------------------------------------------------

# A checkpoint's beats: arrays by name, scalars as one JSON list in this order (names added later
# come last, so a checkpoint written before them resumes with their defaults).
_RECORD_ARRAYS = (
    "params", "terms", "history_values", "history_terms", "history_accepted", "history_temperature", "history_index", "history_candidates",
    "history_wall_times", "history_kinds",
)  # fmt: skip
_RECORD_SCALARS = (
    "index", "start", "restart", "symmetric", "value", "value_start", "deviation", "speed_error", "s", "acceptance_rate", "evaluations", "wall_time",
    "optimizer", "gradient_evaluations", "optimizer_status", "duration_bounds",
)  # fmt: skip


def _write_checkpoint(out: Path, fingerprint: str, loop: _Loop) -> None:
    """The loop's whole state, written to a temporary file and renamed: a kill leaves the old or the new one."""
    out.mkdir(parents=True, exist_ok=True)
    arrays = {
        "fingerprint": _numpy.array(fingerprint),
        "x": loop.x,
        "scalars": _numpy.array([loop.t_s, loop.T, loop.prev_start, loop.s_hint, loop.wall]),
        "prev": loop.prev.to_vector() if loop.prev is not None else _numpy.zeros(0),
        "forward": loop.forward if loop.forward is not None else _numpy.zeros(0),
        "times": _numpy.concatenate(loop.times),
        "states": _numpy.concatenate(loop.states),
        "outputs": _numpy.concatenate(loop.outputs),
        "winds": _numpy.concatenate(loop.winds),
        "status": _numpy.array(json.dumps([loop.status, loop.message])),
        "n_beats": _numpy.array(len(loop.beats)),
    }
    for i, b in enumerate(loop.beats):
        for name in _RECORD_ARRAYS:
            arrays[f"beat{i}_{name}"] = getattr(b, name)
        arrays[f"beat{i}_scalars"] = _numpy.array([json.dumps([getattr(b, n) for n in _RECORD_SCALARS], default=float)])
    tmp = out / (_CHECKPOINT + ".tmp.npz")
    with open(tmp, "wb") as fh:
        _numpy.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, out / _CHECKPOINT)


def _resume(out: Path | None, fingerprint: str) -> _Loop | None:
    if out is None:
        raise ParameterError("out", None, "the directory of the checkpoint to resume")
    path = out / _CHECKPOINT
    if not path.is_file():
        return None
    try:
        data = _numpy.load(path, allow_pickle=False)
        saved = str(data["fingerprint"])
    except Exception as e:  # noqa: BLE001 - any unreadable file is the same error to the user
        raise CheckpointError(f"{path}: unreadable checkpoint ({e})") from None
    if saved != fingerprint:
        old, new = json.loads(saved), json.loads(fingerprint)
        diff = sorted(k for k in new if old.get(k) != new.get(k))
        raise CheckpointError(f"{path}: written for a different run (differs in {', '.join(diff)}); use another --out or start afresh")
    t_s, T, prev_start, s_hint, wall = (float(v) for v in data["scalars"])
    loop = _Loop(data["x"].copy(), t_s, T)
    loop.prev_start, loop.s_hint, loop.wall = prev_start, s_hint, wall
    loop.prev = WingbeatParams.from_vector(data["prev"]) if data["prev"].size else None
    loop.forward = data["forward"].copy() if data["forward"].size else None
    loop.times, loop.states = [data["times"].copy()], [data["states"].copy()]
    loop.outputs, loop.winds = [data["outputs"].copy()], [data["winds"].copy()]
    loop.status, loop.message = json.loads(str(data["status"]))
    for i in range(int(data["n_beats"])):
        scalars = dict(zip(_RECORD_SCALARS, json.loads(str(data[f"beat{i}_scalars"][0]))))
        scalars["index"], scalars["evaluations"], scalars["symmetric"] = int(scalars["index"]), int(scalars["evaluations"]), bool(scalars["symmetric"])
        if "gradient_evaluations" in scalars:
            scalars["gradient_evaluations"] = int(scalars["gradient_evaluations"])
        if "duration_bounds" in scalars:
            scalars["duration_bounds"] = tuple(scalars["duration_bounds"])
        arrays = {n: data[f"beat{i}_{n}"].copy() for n in _RECORD_ARRAYS if f"beat{i}_{n}" in data.files}
        loop.beats.append(BeatRecord(**scalars, **arrays))
    return loop
