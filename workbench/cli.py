"""The workbench's command line: fly synthesizes a flight along a path, simulate flies a bird's
default wingbeats, figures draws the paper's building blocks. (Plain text: it is the help.)

  workbench fly eagle --path eagle-cruise --out results/eagle/eagle-cruise

synthesizes the flight (section 6): each wingbeat is annealed (5.2) against
the objective (5.1) along the scenario's path, committed, and the next one
follows, until the bird reaches the path's end. A checkpoint is written after
every wingbeat; --resume continues an interrupted run (even one killed with
kill -9) to the same result. It writes flight.npz and summary.json
(workbench.synthesis), summary plots (path against flight, speed, the
objective per beat, the annealing of the first beat) and an animation with
the desired path and the wing-tip trails (MP4, GIF).

  workbench simulate eagle --beats 6 --out results/eagle/flight

forward-simulates the bird's default wingbeat (Table 1) repeated --beats
times from cruise (sections 3, 4) and writes the trajectory (.npz), a
summary.json, plots of the trunk's path and motion and of the joints against
their PD targets, an animation with wing-tip trails (MP4 and a small GIF,
Figure 9) and a still of the bird.

  workbench figures eagle --out results/eagle

renders Figure 5 (composite functions, phase transform), the bird's default
wingbeat as PD targets, Figure 6 (blending two beats) and Figure 8 (lift and
drag).

  workbench export results/eagle/eagle-cruise --format glb

writes the flight as glTF binary (flight.glb: every link and feather segment
as a node, the motion sampled without aliasing the wingbeat, the paths as
lines, y up, metres) or, with --format bvh, the 11 links as BVH (flight.bvh);
both import into Blender with its default options (workbench.export).

  workbench view results/eagle/eagle-cruise

writes flight.html, one self-contained web page that plays the flight in a
browser: the same GLB and Google's model-viewer (vendored, with three.js)
inlined, so it works offline, opened from disk; play/pause, a time slider,
slow motion, the camera orbiting with the mouse (workbench.viewer).

  workbench new-bird gull --mass 0.28 --span 0.963 --wing-area 0.0986 --out gull.toml
  workbench new-path gull.toml --kind cruise --out gull-cruise.toml

write a complete bird file from a handful of numbers (every other number
scaled from the shipped birds or published regressions, each with its
source; workbench.birdgen) and the bird's scenario files (cruise, takeoff,
perch, turn-left, turn-right, descent, landing, full; workbench.pathgen).

  workbench sweep eagle-cruise-x3-wv --workers 2 --out results/sweeps/x3-wv

runs every case of a sweep spec (birds times parameter values: characteristic
points, weights, seeds, iterations, optimizer, extra drag) as a synthesis on
Dask, a local cluster unless --scheduler names one; each finished case is
kept, so a rerun skips it; writes sweep.parquet, sweep.csv and plots
(workbench.sweep).

Every command takes the bird as BIRD or as --bird (fly: default the bird the
scenario is made for; simulate, figures: default eagle). fly and simulate
refuse to write into a folder that holds a previous run (summary.json or
checkpoint.npz) unless told: --resume (fly) continues it, --force starts
afresh over it.

Exit codes: 0 done; 2 bad input (a bird file, an option), with a one-line
message; 3 the simulation diverged: the message names the DOF and the time,
and everything up to the last good state is written. sweep: 3 when some of
its cases failed (each with its error in the table).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from workbench.errors import SimulationDiverged, WorkbenchError

#: Format version of the files ``workbench simulate`` writes.
FLIGHT_FORMAT_VERSION = 1


def render_figures(bird_name: str, out_dir: Path) -> list[Path]:
    """Render Figures 5, 6 and 8 and the default beat's targets of one bird to PNG files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from workbench import wingbeat
    from workbench.birds import load_bird
    from workbench.viz import aero as aero_viz
    from workbench.viz import wingbeat as wingbeat_viz

    bird = load_bird(bird_name)
    beat = bird.default_wingbeat()
    # A second, different beat (a stronger, slower downstroke) to show the blend.
    stronger = beat.replace(
        left=wingbeat.WingParams(**{**beat.left.__dict__, "dihedral": wingbeat.Stroke(0.0, 1.0)}),
        right=wingbeat.WingParams(**{**beat.right.__dict__, "dihedral": wingbeat.Stroke(0.0, 1.0)}),
        duration=1.2 * beat.duration,
        alpha=0.6,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {
        "fig5a-composite-functions.png": wingbeat_viz.plot_composite_functions(0.2, 0.8),
        "fig5b-phase-transform.png": wingbeat_viz.plot_phase_transform(),
        "wingbeat-targets.png": wingbeat_viz.plot_targets(beat, bird.limits),
        "fig6-blending.png": wingbeat_viz.plot_blend(beat, stronger, bird.limits, "shoulder_dihedral_left", 0.25 * beat.duration),
        "fig8-lift-and-drag.png": aero_viz.plot_coefficient_curves(bird.lift, bird.drag),
    }
    written = []
    for name, figure in figures.items():
        figure = getattr(figure, "figure", figure)  # an Axes -> its Figure
        figure.suptitle(f"{figure.get_suptitle()}  [{bird.name}]".strip())
        path = out_dir / name
        figure.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(figure)
        written.append(path)
    summary = {
        "format_version": 1,
        "bird": bird.name,
        "bird_file": bird.path,
        "wingbeat": dict(zip(beat.names(), beat.to_vector().tolist())),
        "figures": [p.name for p in written],
    }
    summary_path = out_dir / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    return written + [summary_path]


# --- workbench simulate ----------------------------------------------------------------


def _say(message: str) -> None:
    print(f"workbench: {message}", flush=True)


def _partial_trajectory(sim, error: SimulationDiverged, times):
    """The good part of a diverged rollout as a Trajectory; its aerodynamic force was not kept (NaN)."""
    import numpy

    from workbench.simulate import Trajectory

    states = error.trajectory
    n = len(states)
    return Trajectory(times[:n], states, sim.names, numpy.full((max(n - 1, 0), 3), numpy.nan))


def _mid_downstroke(beat, limits, dt):
    """Time (s) in the first beat where the left wing's dihedral target falls fastest: the middle of the downstroke."""
    import numpy

    from workbench.wingbeat import CONTROLLED_DOFS, targets

    t = numpy.arange(0.0, float(beat.duration), dt)
    rate = numpy.asarray(targets(beat, t, limits).qdot)[CONTROLLED_DOFS.index("shoulder_dihedral_left")]
    return float(t[int(numpy.argmin(numpy.broadcast_to(rate, t.shape)))])


def flight_summary(sim, trajectory, beat, beats, timings, diverged=None) -> dict:
    """The numbers of one flight (JSON-ready): what was flown and what came out.

    ``mean_aero_force_over_weight`` is the time-averaged total aerodynamic force
    (world) over the bird's weight: level flight needs about (0, 0, 1) on average.
    """
    import numpy

    p = trajectory.position
    weight = sim.weight
    force = trajectory.aero_force
    mean_force = force.mean(axis=0) if len(force) and numpy.all(numpy.isfinite(force)) else None
    speed = numpy.linalg.norm(trajectory.velocity, axis=1)
    pitch_up = -numpy.degrees(trajectory.euler[:, 1])
    return {
        "format_version": FLIGHT_FORMAT_VERSION,
        "bird": sim.bird.name,
        "bird_file": sim.bird.path,
        "beats": beats,
        "beat_duration_s": float(beat.duration),
        "wingbeat": dict(zip(beat.names(), beat.to_vector().tolist())),
        "mode": sim.mode,
        "integrator": sim.integrator,
        "dt_s": sim.dt,
        "steps": int(len(trajectory.times) - 1),
        "simulated_time_s": float(trajectory.times[-1] - trajectory.times[0]),
        "wall_time_s": {k: round(v, 3) for k, v in timings.items()},
        "mass_kg": float(sim.skeleton.total_mass),
        "weight_n": weight,
        "initial_speed_m_s": float(speed[0]),
        "final_speed_m_s": float(speed[-1]),
        "mean_aero_force_n": None if mean_force is None else mean_force.tolist(),
        "mean_aero_force_over_weight": None if mean_force is None else (mean_force / weight).tolist(),
        "distance_flown_m": float(numpy.linalg.norm(p[-1, :2] - p[0, :2])),
        "altitude_change_m": float(p[-1, 2] - p[0, 2]),
        "pitch_nose_up_deg": {"min": float(pitch_up.min()), "max": float(pitch_up.max()), "final": float(pitch_up[-1])},
        "diverged": diverged,
    }


def simulate_default_beats(
    bird_name: str,
    beats: int,
    out_dir: Path,
    mode: str = "auto",
    dt: float | None = None,
    slowdown: float = 4.0,
    plain_pd: bool = False,
    force: bool = False,
) -> tuple[list[Path], bool]:
    """Fly ``beats`` default wingbeats of a bird from cruise and write the results (``workbench simulate``; module docstring).

    ``force``: write into ``out_dir`` even if it holds a previous run.
    Returns the files written and whether the flight went the whole way (False: it diverged).
    """
    from workbench.birds import load_bird
    from workbench.errors import ParameterError
    from workbench.viz import scene

    if not (isinstance(beats, int) and beats >= 1):
        raise ParameterError("--beats", beats, "a whole number of wingbeats >= 1")
    if not (math.isfinite(slowdown) and slowdown > 0):
        raise ParameterError("--slowdown", slowdown, "a positive factor")
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise ParameterError("--dt", dt, "a positive time step (s)")
    _check_out(out_dir, resume=False, force=force, can_resume=False)
    bird = load_bird(bird_name)
    beat = bird.default_wingbeat()
    timings: dict[str, float] = {}
    sim, trajectory, diverged = _rollout(bird, beat, beats, mode, dt, timings, plain_pd)

    out_dir.mkdir(parents=True, exist_ok=True)
    written = [_write_trajectory(out_dir / "trajectory.npz", trajectory, beat)]
    start = time.perf_counter()
    _say("plotting")
    tips = scene.wingtip_paths(sim, trajectory, every=max(1, len(trajectory.times) // 600))  # about 600 points per path
    written += _write_plots(out_dir, sim, trajectory, beat, tips)
    timings["plots"] = time.perf_counter() - start
    start = time.perf_counter()
    still = min(int(round(_mid_downstroke(beat, bird.limits, sim.dt) / sim.dt)), len(trajectory.times) - 1)
    written.append(scene.render_bird(sim, trajectory.states[still], out_dir / "bird.png", label=f"{bird.name}, t = {trajectory.times[still]:.3f} s"))
    _say(f"rendering the animation ({len(trajectory.times)} states, {slowdown:g}x slower than real time)")
    written.append(scene.animate_flight(sim, trajectory, out_dir / "flight.mp4", fps=30, slowdown=slowdown, trails=tips))
    written.append(scene.animate_flight(sim, trajectory, out_dir / "flight.gif", fps=12, slowdown=slowdown / 2, window_size=(480, 272), trails=tips))
    timings["render"] = time.perf_counter() - start

    summary = flight_summary(sim, trajectory, beat, beats, timings, diverged)
    summary["still_time_s"] = float(trajectory.times[still])
    summary["files"] = [p.name for p in written] + ["summary.json"]
    path = out_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    written.append(path)
    ratio = summary["mean_aero_force_over_weight"]
    lift = "n/a (diverged)" if ratio is None else f"{ratio[2]:+.2f}"
    _say(
        f"flew {summary['distance_flown_m']:.2f} m, altitude change {summary['altitude_change_m']:+.2f} m, "
        f"mean vertical aero force / weight {lift}, final speed {summary['final_speed_m_s']:.2f} m/s"
    )
    return written, diverged is None


def _build_simulator(bird, **options):
    """``simulate.build`` with a line before and one after that says what the build cost (and whether gcc ran)."""
    from workbench.simulate import build

    _say(f"building the {bird.name} simulator (mode {options.get('mode', 'auto')})")
    start = time.perf_counter()
    sim = build(bird, **options)
    _say(_build_note(sim, time.perf_counter() - start))
    return sim


def _build_note(sim, seconds: float) -> str:
    """What the build did: mention gcc only when the step was compiled now, not when its library came from the cache."""
    stepper = sim.stepper
    if stepper is None or stepper.mode != "compiled":
        return f"built the simulator in {_duration(seconds)} ({sim.mode})"
    if stepper.cache_hit or stepper.compile_seconds is None:
        return f"built the simulator in {_duration(seconds)} (compiled step from the cache)"
    return f"built the simulator in {_duration(seconds)}, {_duration(stepper.compile_seconds)} of it in gcc (cached for later runs)"


def _duration(seconds: float) -> str:
    """A wall time for a person: seconds below a minute, else minutes (``"42.3 s"``, ``"9.1 min"``)."""
    return f"{seconds:.1f} s" if seconds < 59.95 else f"{seconds / 60:.1f} min"


def _rollout(bird, beat, beats, mode, dt, timings, plain_pd=False):
    """Build the simulator and fly the beats from cruise: ``(sim, trajectory, diverged dict or None)``."""
    import numpy

    from workbench.wingbeat import targets

    start = time.perf_counter()
    options = {"mode": mode} if dt is None else {"mode": mode, "dt": dt}
    if plain_pd:
        options["stable_pd"] = False  # the paper's explicit PD (§3)
    sim = _build_simulator(bird, **options)
    timings["build"] = time.perf_counter() - start
    duration = beats * float(beat.duration)
    steps = int(round(duration / sim.dt))
    _say(f"simulating {beats} default wingbeat(s) of {float(beat.duration):.4g} s: {duration:.4g} s, {steps} steps of {sim.dt:g} s ({sim.mode})")
    x0 = sim.initial_state(angles=targets(beat, 0.0, bird.limits).q)  # cruise speed, on the beat's pattern
    start = time.perf_counter()
    diverged = None
    try:
        trajectory = sim.simulate([beat] * beats, x0=x0)
    except SimulationDiverged as error:
        trajectory = _partial_trajectory(sim, error, sim.dt * numpy.arange(steps + 1))
        diverged = {"time_s": error.time, "step": error.step, "dof": error.name, "value": error.value, "bound": error.bound, "message": str(error)}
        what = f"exceeds {error.bound:g}" if math.isfinite(error.value) else "is not finite"
        others = f" (and {len(error.indices) - 1} other entries)" if len(error.indices) > 1 else ""
        _say(
            f"the simulation DIVERGED at t = {error.time:.6g} s (step {error.step}): {error.name} = {error.value:g} {what}{others}; "
            f"writing the {len(trajectory.times)} states up to t = {error.last_time:.6g} s"
        )
    timings["simulate"] = time.perf_counter() - start
    return sim, trajectory, diverged


def _write_trajectory(path: Path, trajectory, beat) -> Path:
    import numpy

    numpy.savez_compressed(
        path, times=trajectory.times, states=trajectory.states, names=numpy.array(trajectory.names), aero_force=trajectory.aero_force, wingbeat=beat.to_vector()
    )
    return path


def _write_plots(out_dir: Path, sim, trajectory, beat, tips) -> list[Path]:
    """Trunk path, wing-tip paths, trunk motion and joint tracking as PNG files (none for a single state)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy

    from workbench.viz import flight as flight_viz
    from workbench.viz import rollout as rollout_viz

    if len(trajectory.times) < 2:
        return []
    name = sim.bird.name
    weight = sim.weight
    figures = {
        "trunk-path.png": flight_viz.plot_trunk_path(trajectory, beat),
        "wingtip-paths.png": rollout_viz.plot_wingtip_paths(trajectory, tips, title=f"{name}: trunk and wing-tip paths (Figure 9)"),
        "trunk-motion.png": rollout_viz.plot_trunk_motion(trajectory, weight, title=f"{name}: trunk motion"),
        "joint-tracking.png": flight_viz.plot_joint_tracking(trajectory, beat, sim.bird.limits),
    }
    written = []
    for file_name, figure in figures.items():
        figure.savefig(out_dir / file_name, dpi=110)
        plt.close(figure)
        written.append(out_dir / file_name)
    return written


# --- the command line --------------------------------------------------------------------


#: The files that mark a folder as holding a run: the guard of ``--resume`` / ``--force``.
RUN_FILES = ("summary.json", "checkpoint.npz")


def _check_out(out_dir: Path, *, resume: bool, force: bool, can_resume: bool = True) -> None:
    """Refuse to overwrite a previous run without --resume or --force; refuse --resume without a checkpoint (before any work)."""
    from workbench.errors import ParameterError

    found = [name for name in RUN_FILES if (out_dir / name).is_file()]
    if resume and force:
        raise ParameterError("--force", force, "not with --resume: --resume continues the run in --out, --force starts afresh over it")
    if resume and "checkpoint.npz" not in found:
        raise ParameterError("--resume", str(out_dir), "a folder with the checkpoint.npz of a run to continue (run without --resume to start)")
    if found and not (resume or force):
        options = "--resume to continue it, --force to start afresh over it" if can_resume else "--force to overwrite it"
        raise ParameterError("--out", str(out_dir), f"a folder without a previous run; it holds {' and '.join(found)}: add {options}, or choose another --out")


def _time_to_fly(path, s0: float, s1: float) -> float:
    """Nominal time (s) to fly the path from arc length ``s0`` to ``s1`` at its desired speeds (floored at 0.5 m/s, as the synthesis does)."""
    import numpy

    if s1 <= s0:
        return 0.0
    s = numpy.linspace(s0, s1, 201)
    v = numpy.maximum(numpy.asarray(path.speed(s), dtype=float), 0.5)
    return float(numpy.trapezoid(1.0 / v, s))


class _Progress:
    """Two tqdm bars: wingbeats (the path's arc length flown) and the current beat's iterations.

    The path bar's ETA is not tqdm's (metres per second since the bar
    appeared): a takeoff covers few metres per wingbeat and a cruise many, so
    that rate put the ETA after the first beat at hours. A beat's annealing
    costs about the same per second of flight, whatever the speed, so the ETA
    is the wall time so far times the ratio of the nominal flight time (at the
    path's desired speeds) still ahead to the nominal flight time flown: a
    running average over every beat of this session. It shows from the end of
    the session's first beat on.
    """

    def __init__(self, iterations: int, path, clock=time.perf_counter):
        from tqdm import tqdm

        self._tqdm = tqdm
        self.iterations = iterations
        self.path = path
        self.clock = clock
        self.path_bar = None
        self.beat_bar = None
        self.length = None  #: arc length of the path's end, m (from the first event)
        self.beats_started = 0  #: wingbeats begun in this session (0: a resumed run had nothing left to do)
        self._start = None  #: (wall clock, arc length) at the session's first beat
        self._beat = ""
        self._eta = ""

    def __call__(self, event, **info):
        if event == "beat_start":
            self._on_beat_start(info)
        elif event == "iteration" and self.beat_bar is not None:
            self.beat_bar.total = info["iterations"]  # the optimizer's budget (annealing's iterations)
            self.beat_bar.n = info["k"]
            self.beat_bar.set_postfix_str(f"best E {info['best']:.4g}")
            self.beat_bar.refresh()
        elif event == "beat_end":
            self._on_beat_end(info["record"])
        elif event == "fallback":
            self._tqdm.write(f"beat {info['index']}: {info['optimizer']} failed ({info['status']}); annealing the beat instead", file=sys.stderr)

    def _on_beat_start(self, info):
        self.beats_started += 1
        length = info["length"]
        if self.path_bar is None:
            self.length = length
            self._start = (self.clock(), min(info["s"], length))
            self.path_bar = self._tqdm(
                total=round(length, 1), desc="path", unit="m", position=0, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} m [{elapsed}{postfix}]",
            )
        self._set_s(info["s"])
        self._beat = f"beat {info['index']}, t = {info['time']:.2f} s"
        self.path_bar.set_postfix_str(self._beat + self._eta, refresh=False)
        # disable=None: the iteration bar only on a terminal (a log gets the per-beat lines)
        self.beat_bar = self._tqdm(
            total=self.iterations, desc=f"beat {info['index']}", unit="it", position=1, leave=False, dynamic_ncols=True, disable=None, mininterval=0.2
        )

    def _on_beat_end(self, r):
        if self.beat_bar is not None:
            self.beat_bar.close()
        self._tqdm.write(
            f"beat {r.index}: {1 / r.duration:.2f} Hz, E {r.value_start:.4g} -> {r.value:.4g}, "
            f"off the path {r.deviation:.2f} m, speed error {r.speed_error:+.2f} m/s ({_duration(r.wall_time)})",
            file=sys.stderr,
        )
        s = self._set_s(r.s)
        wall0, s0 = self._start
        flown, ahead = _time_to_fly(self.path, s0, s), _time_to_fly(self.path, s, self.length)
        if flown > 0:
            eta = (self.clock() - wall0) * ahead / flown
            self._eta = f", ETA {self._tqdm.format_interval(eta)}"
        self.path_bar.set_postfix_str(self._beat + self._eta)  # refreshes

    def _set_s(self, s: float) -> float:
        """Put the path bar at arc length ``s``, clamped to the path: the last beat may end past its end."""
        s = min(max(float(s), 0.0), self.length)
        self.path_bar.n = min(round(s, 1), self.path_bar.total)
        return s

    def close(self):
        for bar in (self.beat_bar, self.path_bar):
            if bar is not None:
                bar.close()


def _bird_warning(bird, scenario) -> str | None:
    """A warning when the scenario is made for another bird (its ``bird`` field), else None."""
    made_for = {scenario.bird, Path(scenario.bird).stem}
    flying = {bird.name, Path(str(bird.path)).stem}
    if made_for & flying:
        return None
    return (
        f"warning: the scenario {scenario.name} is made for the bird {scenario.bird!r}, not {bird.name!r}: its path's "
        f"scale and speeds may not suit this bird (bundled scenarios: {bird.name}-cruise, {bird.name}-full, ...; see birds/paths/)"
    )


def fly_path(
    bird_name: str | None,
    path_name: str,
    out_dir: Path | None = None,
    *,
    seed: int = 0,
    iterations: int = 1000,
    resume: bool = False,
    force: bool = False,
    workers: int = 2,
    animation: bool = True,
    slowdown: float = 2.0,
    max_beats: int | None = None,
    optimizer: str = "anneal",
    optimizer_options: dict | None = None,
    weights: dict | None = None,
    extra_drag: bool = False,
    power_weight: float = 0.0,
    time_step_multiple: float | None = None,
    flare: bool = False,
    braking_speed_weight: float = 1.0,
    braking_lookahead: float = 0.0,
) -> list[Path]:
    """Synthesize a flight along a scenario's path and write results, plots and animation (``workbench fly``; module docstring).

    ``extra_drag``: fly the bird with Pennycuick's induced and body drag
    (:meth:`Bird.with_extra_drag`) unless its file has an ``[extra_drag]`` table of its own.
    ``time_step_multiple``: the simulator's step times the bird file's (None:
    the synthesis's default, :data:`workbench.synthesis.TIME_STEP_MULTIPLE`).
    ``flare``: Appendix B's braking toward the path's speed (``SynthesisSettings.flare``).
    ``braking_speed_weight``: w_v times this where the path brakes (``SynthesisSettings.braking_speed_weight``).
    ``braking_lookahead``: where the path brakes, judge each candidate this many of its periods past its end (``SynthesisSettings.braking_lookahead``).
    ``bird_name`` None: the bird the scenario is made for. ``out_dir`` None:
    ``results/<bird>/<scenario>``. A folder holding a previous run is refused
    unless ``resume`` (continue its checkpoint) or ``force`` (start afresh;
    its checkpoint and summary are removed first). Every option is checked
    before the simulator is built.
    """
    from workbench.birds import load_bird
    from workbench.errors import ParameterError
    from workbench.path import load_scenario

    whole = (
        ("--iterations", iterations, "annealing iterations per wingbeat"),
        ("--workers", workers, "candidates evaluated at once"),
        ("--max-beats", max_beats, "wingbeats"),
    )
    for option, value, what in whole:
        if value is not None and not (isinstance(value, int) and value >= 1):
            raise ParameterError(option, value, f"a whole number of {what} >= 1")
    if not (math.isfinite(slowdown) and slowdown > 0):
        raise ParameterError("--slowdown", slowdown, "a positive factor")
    settings = _settings(iterations, seed, workers, max_beats, optimizer, optimizer_options, weights, power_weight, time_step_multiple, flare, braking_speed_weight, braking_lookahead)
    scenario = load_scenario(path_name)
    bird = load_bird(bird_name if bird_name is not None else scenario.bird)
    if extra_drag and bird.extra_drag is None:
        bird = bird.with_extra_drag()
    out_dir = Path(out_dir) if out_dir is not None else Path("results") / Path(str(bird_name or scenario.bird)).stem / Path(path_name).stem
    _check_out(out_dir, resume=resume, force=force)
    warning = _bird_warning(bird, scenario)
    if warning:
        print(f"workbench: {warning}", file=sys.stderr, flush=True)
    if force:
        for name in RUN_FILES:  # a run killed before its first checkpoint must not leave the old one to resume
            (out_dir / name).unlink(missing_ok=True)
    return _synthesize_and_write(bird, scenario, out_dir, settings, resume, animation, slowdown)


def _settings(
    iterations, seed, workers, max_beats, optimizer, options, weights=None, power_weight=0.0, time_step_multiple=None, flare=False, braking_speed_weight=1.0,
    braking_lookahead=0.0,
):
    """The synthesis settings of the command line, checked (an unknown optimizer or option is exit 2)."""
    from workbench.errors import ParameterError
    from workbench.synthesis import SynthesisSettings

    try:
        return SynthesisSettings(
            iterations=iterations, seed=seed, workers=workers, max_beats=max_beats, optimizer=optimizer, optimizer_options=options or {}, weights=weights or None,
            power_weight=power_weight, time_step_multiple=time_step_multiple, flare=flare, braking_speed_weight=braking_speed_weight,
            braking_lookahead=braking_lookahead,
        )
    except ParameterError as e:
        name = "weight" if e.parameter.startswith("weights") else e.parameter.replace("_", "-")
        raise ParameterError(f"--{name}", e.value, e.expected) from None


def _optimizer_options(pairs) -> dict:
    """``--optimizer-option KEY=VALUE`` pairs; a VALUE that reads as JSON (a number, true) is that, else a string."""
    from workbench.errors import ParameterError

    options = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ParameterError("--optimizer-option", pair, "KEY=VALUE, e.g. max_iterations=40")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    return options


def _weights(pairs) -> dict:
    """``--weight NAME=VALUE`` pairs (``w_v=100``) as a mapping; the names and numbers are checked by SynthesisSettings."""
    from workbench.errors import ParameterError

    weights = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        try:
            weights[key] = float(value) if sep and key else None
        except ValueError:
            weights[key] = None
        if weights[key] is None:
            raise ParameterError("--weight", pair, "NAME=NUMBER with NAME one of w_p, w_v, w_r, w_w, w_u, w_f, e.g. w_v=100")
    return weights


def _synthesize_and_write(bird, scenario, out_dir, settings, resume, animation, slowdown) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from workbench import synthesis
    from workbench.viz import scene
    from workbench.viz import synthesis as synthesis_viz

    sim = _build_simulator(bird, dt=settings.time_step(bird))
    doing = f"resuming {scenario.name} from the checkpoint in {out_dir}" if resume else f"synthesizing {scenario.name}"
    how = f"{settings.iterations} annealing iterations per wingbeat" if settings.optimizer == "anneal" else f"optimizer {settings.optimizer}"
    _say(
        f"{doing}: {scenario.path.length:.1f} m, {scenario.flight_time:.1f} s nominal, "
        f"{how}, seed {settings.seed}, {settings.workers} worker(s); checkpoints in {out_dir}"
    )
    progress = _Progress(settings.iterations, scenario.path)
    try:
        result = synthesis.synthesize(bird, scenario, settings, out=out_dir, resume=resume, simulator=sim, progress=progress)
    finally:
        progress.close()
    if resume and progress.beats_started == 0:
        _say(
            f"--resume: the checkpoint in {out_dir} already holds the whole run ({result.status}, {len(result.beats)} wingbeats): "
            "nothing left to anneal; writing its results and plots" + (" and the animation" if animation else "") + " again from the checkpoint"
        )
    npz, summary_path = result.save(out_dir, feather_forces_every=max(1, int(round(0.02 / sim.dt))), simulator=sim)
    written = [npz, summary_path]
    figures = {
        "flight-summary.png": synthesis_viz.plot_flight_summary(result),
        "annealing-first-beat.png": synthesis_viz.plot_annealing(result, beat=0),
    }
    for name, fig in figures.items():
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        written.append(out_dir / name)
    if animation and len(result.trajectory.times) > 1:
        traj = result.trajectory
        tips = scene.wingtip_paths(sim, traj, every=max(1, len(traj.times) // 600))
        _say(f"rendering the animation ({len(traj.times)} states, {slowdown:g}x slower than real time)")
        for name, options in (("flight.mp4", {"fps": 30}), ("flight.gif", {"fps": 10, "window_size": (480, 272)})):
            written.append(scene.animate_flight(sim, traj, out_dir / name, slowdown=slowdown, trails=tips, desired_path=result.path, **options))
    s = result.summary()
    paper_min = s["reference"].get("paper_optimization_time_min")
    paper = "the paper has no such bird" if paper_min is None else f"paper: {paper_min:.0f} min for its full path"
    _say(
        f"{_STATUS.get(s['status'], s['status'])} ({s['beats_off_path']} of {s['beats']} wingbeats farther than {result.settings.lost_distance:.1f} m from the path): "
        f"{s['beats']} wingbeats, {s['flight_time_s']:.2f} s of flight in {_duration(s['wall_time_s'])} "
        f"({paper}); final deviation "
        f"{s['final_deviation_m']:.2f} m, rms speed error {s['rms_speed_error_m_per_s']:.2f} m/s; cruise wingbeat "
        f"{s['cruise_wingbeat_frequency_hz']:.2f} Hz (Pennycuick 1996: {s['reference']['pennycuick_1996_hz']:.2f} Hz), Strouhal number "
        f"{s['strouhal_number']:.2f} (cruising birds 0.2-0.4), largest bank {s['max_bank_deg'] or 0:.0f} deg, "
        f"largest sink below the path {s['max_sink_below_path_m']:.2f} m"
        + _power_words(s)
    )
    tumble = _tumble_words(s)
    if tumble:
        _say(tumble)
    if s["message"]:
        _say(s["message"])
    return written


def _tumble_words(summary) -> str:
    """What the command says when a beat tumbles (its trunk turns 180 deg or more, results.trunk_turns), else ""."""
    from workbench.results import TUMBLE_DEG

    turn = summary.get("max_trunk_turn_per_beat_deg")
    if turn is None or turn < TUMBLE_DEG:
        return ""
    worst = max(summary["per_beat"], key=lambda b: b["trunk_turn_deg"])
    tumbling = sum(b["trunk_turn_deg"] >= TUMBLE_DEG for b in summary["per_beat"])
    return (
        f"the bird tumbles: its trunk turns {turn:.0f} deg within wingbeat {worst['index']} (t = {worst['start_s']:.2f} s), "
        f"{TUMBLE_DEG:.0f} deg or more in {tumbling} of {len(summary['per_beat'])} wingbeats; a bird's turns a few tens"
    )


def _power_words(summary) -> str:
    """The cruise beats' joint power beside Pennycuick's power curve, for the command's last line."""
    power, needed = summary.get("cruise_mechanical_power_w"), summary.get("pennycuick_power_w")
    if power is None or needed is None:
        return ""
    return f"; cruise joint power {power:.3g} W, {power / needed:.1f}x Pennycuick's {needed:.2g} W"


#: How the command names a run's status (summary.json's ``status``).
_STATUS = {
    "reached_end": "reached the path's end on the path",
    "ended_off_path": "reached the path's end OFF the path",
    "time_limit": "did not reach the path's end in time",
    "max_beats": "stopped after --max-beats",
    "diverged": "diverged",
}


def compare_optimizers(bird_name, path_name, out_dir=None, *, beats=5, iterations=1000, seed=0, optimizers=None) -> list[Path]:
    """``workbench compare``: every optimizer on the same first beats (:func:`workbench.comparison.compare_optimizers`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from workbench import comparison
    from workbench.birds import load_bird
    from workbench.errors import ParameterError
    from workbench.optimize import OPTIMIZERS
    from workbench.path import load_scenario
    from workbench.viz.optimize import plot_comparison

    for option, value in (("--beats", beats), ("--iterations", iterations)):
        if not (isinstance(value, int) and value >= 1):
            raise ParameterError(option, value, "a whole number >= 1")
    names = list(OPTIMIZERS) if optimizers is None else optimizers
    unknown = [n for n in names if n not in OPTIMIZERS]
    if unknown or not names:
        raise ParameterError("--optimizers", ",".join(names), f"comma-separated names from {', '.join(OPTIMIZERS)}")
    scenario = load_scenario(path_name)
    bird = load_bird(bird_name if bird_name is not None else scenario.bird)
    out_dir = Path(out_dir) if out_dir is not None else Path("results") / Path(str(bird_name or scenario.bird)).stem / f"{Path(path_name).stem}-compare"
    sim = _build_simulator(bird)

    def progress(name, event, **info):
        if event == "beat_end":
            r = info["record"]
            print(f"{name} beat {r.index}: E {r.value_start:.4g} -> {r.value:.4g} in {_duration(r.wall_time)} ({r.evaluations} evaluations)", file=sys.stderr, flush=True)

    _say(f"comparing {', '.join(names)} on the first {beats} wingbeats of {scenario.name} (seed {seed}, {iterations} annealing iterations per beat)")
    result = comparison.compare_optimizers(bird, scenario, beats=beats, iterations=iterations, seed=seed, optimizers=names, simulator=sim, progress=progress)
    written = [result.save(out_dir)]
    fig = plot_comparison(result)
    fig.savefig(out_dir / "comparison.png", dpi=110)
    plt.close(fig)
    written.append(out_dir / "comparison.png")
    for name, row in result.table().items():
        _say(f"{name}: E per beat {', '.join(f'{e:.4g}' for e in row['E'])}; {row['evaluations']} evaluations ({row['gradient_evaluations']} with gradient), {_duration(row['wall_time_s'])}; {row['deviation_m']:.2f} m off the path")
    return written


def new_bird(name, out, *, mass, span, wing_area, cruise_speed=None, species=None, source=None, force=False, extra_drag=False) -> list[Path]:
    """``workbench new-bird``: write a bird file from mass, span, wing area (:func:`workbench.birdgen.write_bird`)."""
    from workbench.birdgen import write_bird
    from workbench.errors import ParameterError

    sources = {key: source for key, value in (("mass", mass), ("span", span), ("wing_area", wing_area), ("cruise_speed", cruise_speed)) if source and value is not None}
    words = [f"workbench new-bird {name} --mass {mass:g} --span {span:g} --wing-area {wing_area:g}"]
    if cruise_speed is not None:
        words.append(f"--cruise-speed {cruise_speed:g}")
    if extra_drag:
        words.append("--extra-drag")
    try:
        path = write_bird(out, name, mass, span, wing_area, cruise_speed, force=force, species=species, sources=sources, command=" ".join(words), extra_drag=extra_drag)
    except ParameterError as e:  # the library's names -> the command line's options
        option = {"mass": "--mass", "span": "--span", "wing_area": "--wing-area", "cruise_speed": "--cruise-speed", "name": "NAME"}.get(e.parameter, e.parameter)
        raise ParameterError(option, e.value, e.expected) from None
    _say(f"wrote the bird file {path}; fly it with: workbench new-path {path} --kind cruise --out <name>-cruise.toml, then workbench fly {path} --path <name>-cruise.toml")
    return [path]


def new_path(bird, kind, out, *, force=False) -> list[Path]:
    """``workbench new-path``: write one of the bird's scenario files (:func:`workbench.pathgen.write_path`)."""
    from workbench.pathgen import write_path

    path = write_path(bird, kind, out, force=force)
    _say(f"wrote the {kind} scenario {path} for the bird {bird}")
    return [path]


def export_module_samples() -> int:
    """The export's default samples per wingbeat (:data:`workbench.export.SAMPLES_PER_BEAT`), for the help."""
    from workbench.export import SAMPLES_PER_BEAT

    return SAMPLES_PER_BEAT


def export_flight(result_dir, fmt, out=None, rate=None) -> list[Path]:
    """``workbench export``: one GLB or BVH file of a results folder's flight (:func:`workbench.export.export_flight`)."""
    from workbench.export import export_flight as export

    path, what = export(result_dir, fmt, out, rate)
    _say(f"wrote {path}: {what}")
    return [path]


def view_flight(result_dir, out=None, rate=None) -> list[Path]:
    """``workbench view``: the self-contained web page of a results folder's flight (:func:`workbench.viewer.view_flight`)."""
    from workbench.viewer import view_flight as view

    path, what = view(result_dir, out, rate)
    _say(f"wrote {path}: {what}")
    return [path]


def sweep_command(spec, out=None, *, scheduler=None, workers=None, retry_failed=False) -> int:
    """``workbench sweep``: every case of a sweep spec on Dask (:func:`workbench.sweep.run_sweep`); prints the files, returns the exit code.

    0 when every case is ok, 3 when some failed (each with its error in the
    table; the others are written), 2 (by the caller) for a bad spec or option.
    """
    from workbench import sweep
    from workbench.errors import ParameterError

    if workers is not None and scheduler is not None:
        raise ParameterError("--workers", workers, "no --workers with --scheduler (the cluster has its own workers)")
    if workers is not None and workers < 1:
        raise ParameterError("--workers", workers, "a whole number of local worker processes >= 1")
    loaded = sweep.load_spec(spec)
    out_dir = Path(out) if out is not None else Path("results") / "sweeps" / loaded.name
    table = sweep.run_sweep(loaded, out_dir, workers=workers or 2, scheduler=scheduler, retry_failed=retry_failed, progress=_say)
    for path in table.attrs["files"]:
        print(path)
    failed = int((table["status"] != "ok").sum())
    if failed:
        print(f"workbench: {failed} of {len(table)} cases failed (status, error_type, error_message in the table); rerun with --retry-failed to run them again", file=sys.stderr)
        return 3
    return 0


def _add_bird(command, default: str | None, default_text: str) -> None:
    """BIRD as a positional argument and as --bird, on every command (:func:`_bird`)."""
    what = "a bundled bird name (eagle, raven, sparrow) or the path of a bird file"
    command.add_argument("bird", nargs="?", default=None, metavar="BIRD", help=f"{what} (default: {default_text}); or give it as --bird")
    command.add_argument("--bird", dest="bird_option", default=None, metavar="BIRD", help="the same as BIRD")
    command.set_defaults(bird_default=default)


def _add_result_dir(command, rate_what: str, out_help: str) -> None:
    """RESULT_DIR, --rate and --out, as export and view take them."""
    command.add_argument("result_dir", type=Path, metavar="RESULT_DIR", help="a results folder: workbench fly's or simulate's --out, or a shipped flight (lessons/data/flights/...)")
    command.add_argument(
        "--rate", type=float, default=None, metavar="HZ",
        help=f"{rate_what} (default: {export_module_samples()} per the shortest wingbeat, or the saved states' rate if lower)",
    )
    command.add_argument("--out", type=Path, default=None, metavar="FILE", help=out_help)


def _bird(args) -> str | None:
    """The bird of the command line, given as BIRD or --bird (the same one if both)."""
    from workbench.errors import ParameterError

    if args.bird is not None and args.bird_option is not None and args.bird != args.bird_option:
        raise ParameterError("--bird", args.bird_option, f"the same bird as BIRD ({args.bird!r}), or only one of the two")
    return args.bird or args.bird_option or args.bird_default


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="workbench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    force_help = "write into --out even if it holds a previous run (summary.json, checkpoint.npz)"

    fly_help = "synthesize a flight along a path (section 6): anneal every wingbeat; results, plots, animation"
    fly_cmd = commands.add_parser("fly", help=fly_help, description=fly_help)
    _add_bird(fly_cmd, None, "the bird the scenario is made for")
    fly_cmd.add_argument("--path", required=True, help="a bundled scenario (e.g. eagle-cruise, eagle-full; see birds/paths/) or a scenario file")
    fly_cmd.add_argument("--seed", type=int, default=0, help="annealing seed; the same seed gives the same flight (default: 0)")
    fly_cmd.add_argument("--iterations", type=int, default=1000, help="annealing iterations per wingbeat (default: 1000, section 5.2)")
    fly_cmd.add_argument("--out", type=Path, default=None, help="output folder (default: results/<bird>/<path>)")
    start = fly_cmd.add_mutually_exclusive_group()
    start.add_argument("--resume", action="store_true", help="continue the run whose checkpoint is in --out (interrupted or finished)")
    start.add_argument("--force", action="store_true", help=f"{force_help}: start afresh, discarding its checkpoint")
    fly_cmd.add_argument("--workers", type=int, default=2, help="candidates evaluated at once; the result does not depend on it (default: 2)")
    fly_cmd.add_argument("--max-beats", type=int, default=None, help="stop after this many wingbeats (default: at the path's end)")
    fly_cmd.add_argument("--no-animation", action="store_true", help="skip the MP4/GIF")
    fly_cmd.add_argument(
        "--optimizer", default="anneal", help="who chooses each wingbeat: anneal (section 5.2, the default), ipopt, ipopt-ms or hybrid (see workbench compare)"
    )
    fly_cmd.add_argument("--optimizer-option", action="append", metavar="KEY=VALUE", help="an option of the optimizer (repeatable), e.g. max_iterations=40")
    fly_cmd.add_argument(
        "--weight", action="append", metavar="NAME=VALUE", help="an objective weight replacing the bird file's (section 5.1; repeatable), e.g. w_v=100"
    )
    fly_cmd.add_argument(
        "--power-weight", type=float, default=0.0, metavar="W_P",
        help="add W_P times the mean joint power per weight and top speed to E (beyond the paper; annealing only; default 0: the paper's E)",
    )
    fly_cmd.add_argument(
        "--time-step-multiple", type=float, default=None, metavar="M",
        help="simulate at M times the bird file's time step (Table 2), at most 3 (the README's \"A larger step\": about twice as fast at 2, landings scatter more); default: 1",
    )
    fly_cmd.add_argument(
        "--extra-drag", action="store_true", help="add the induced and body drag the paper's feather model lacks (Pennycuick 2008; workbench.extra_drag)"
    )
    fly_cmd.add_argument(
        "--flare", action="store_true",
        help="Appendix B's desired orientation brakes toward the path's speed: a bird faster than its path is asked to pitch up (beyond the paper)",
    )
    fly_cmd.add_argument(
        "--braking-speed-weight", type=float, default=1.0, metavar="K",
        help="judge the speed K times more firmly (w_v times K) where the path brakes, fully from 0.25 g on (beyond the paper; what it does to the landings: "
        "the README's issue 12); default 1: Table 2's w_v everywhere",
    )
    fly_cmd.add_argument(
        "--braking-lookahead", type=float, default=0.0, metavar="L",
        help="where the path brakes, judge each candidate L of its own periods past its end, its beat continued (beyond the paper; at most 3; "
        "the README's issue 12); default 0: at the beat's end, as the paper",
    )

    compare_help = "fly the first wingbeats of a path once per optimizer from the same start; comparison.json and comparison.png"
    compare = commands.add_parser("compare", help=compare_help, description=compare_help)
    _add_bird(compare, None, "the bird the scenario is made for")
    compare.add_argument("--path", required=True, help="a bundled scenario (e.g. eagle-cruise, eagle-landing) or a scenario file")
    compare.add_argument("--beats", type=int, default=5, help="wingbeats each optimizer flies (default: 5)")
    compare.add_argument("--iterations", type=int, default=1000, help="annealing iterations per wingbeat (default: 1000)")
    compare.add_argument("--seed", type=int, default=0, help="the seed of every run (default: 0)")
    compare.add_argument("--optimizers", default=None, help="comma-separated names (default: all of them)")
    compare.add_argument("--out", type=Path, default=None, help="output folder (default: results/<bird>/<path>-compare)")

    simulate_help = "fly a bird's default wingbeats; write trajectory, plots, animation"
    simulate = commands.add_parser("simulate", help=simulate_help, description=simulate_help)
    _add_bird(simulate, "eagle", "eagle")
    simulate.add_argument("--beats", type=int, default=6, help="number of default wingbeats to fly (default: 6)")
    simulate.add_argument("--out", type=Path, default=None, help="output folder (default: results/<bird>/flight)")
    simulate.add_argument("--force", action="store_true", help=f"{force_help}: overwrite it")
    simulate.add_argument(
        "--mode", choices=("auto", "compiled", "interpreted", "numpy"), default="auto", help="simulator path (default: auto = compiled, else interpreted)"
    )
    simulate.add_argument("--dt", type=float, default=None, help="time step in s (default: the bird file's Table 2 step)")
    simulate.add_argument("--slowdown", type=float, default=4.0, help="play the MP4 this many times slower than real time (default: 4)")
    simulate.add_argument(
        "--plain-pd", action="store_true", help="the paper's explicit PD (section 3) instead of the default stable PD; it needs the Table 2 step"
    )

    new_bird_help = "write a bird file from mass, span and wing area: every other number scaled from the shipped birds and published regressions, each with its source"
    nb = commands.add_parser("new-bird", help=new_bird_help, description=new_bird_help)
    nb.add_argument("name", metavar="NAME", help="the bird's short name (letters, digits, - and _)")
    nb.add_argument("--mass", type=float, required=True, metavar="KG", help="body mass, kg")
    nb.add_argument("--span", type=float, required=True, metavar="M", help="full wing span, m")
    nb.add_argument("--wing-area", type=float, required=True, metavar="M2", help="area of both wings, m2")
    nb.add_argument("--cruise-speed", type=float, default=None, metavar="M/S", help="cruising airspeed, m/s (default: Alerstam et al. 2007's regression on the wing loading)")
    nb.add_argument("--species", default=None, help="the file's species string (default: NAME)")
    nb.add_argument("--source", default=None, help="where the numbers given come from (a reference); stored as their source")
    nb.add_argument("--extra-drag", action="store_true", help="write an [extra_drag] table: Pennycuick 2008's induced and body drag, beyond the paper (default: the paper's model)")
    nb.add_argument("--out", type=Path, required=True, metavar="FILE", help="the bird file to write (.toml)")
    nb.add_argument("--force", action="store_true", help="overwrite FILE if it exists")

    new_path_help = "write a scenario file (a path to fly) scaled to a bird: cruise, takeoff, perch, turn-left, turn-right, descent, landing or full"
    npth = commands.add_parser("new-path", help=new_path_help, description=new_path_help)
    _add_bird(npth, None, "required")
    npth.add_argument("--kind", required=True, help="cruise, takeoff, perch (a departure from a perch at the stall speed), turn-left, turn-right, descent, landing or full")
    npth.add_argument("--out", type=Path, required=True, metavar="FILE", help="the scenario file to write (.toml; its name is the scenario's)")
    npth.add_argument("--force", action="store_true", help="overwrite FILE if it exists")

    export_help = "write a results folder's flight as glTF binary (GLB: links, feather segments, paths) or BVH (the 11 links), for Blender and the web"
    export = commands.add_parser("export", help=export_help, description=export_help)
    _add_result_dir(export, "samples per second", "the file to write (default: RESULT_DIR/flight.glb or flight.bvh)")
    export.add_argument("--format", required=True, help="glb or bvh")

    view_help = "write flight.html: a self-contained web page that plays a results folder's flight (its GLB and model-viewer inlined; works offline)"
    view = commands.add_parser("view", help=view_help, description=view_help)
    _add_result_dir(view, "samples per second of the embedded GLB", "the page to write (default: RESULT_DIR/flight.html)")

    sweep_help = "run a sweep spec's cases (birds x parameter values, each a synthesis) on Dask; sweep.parquet, sweep.csv and plots"
    sweep_cmd = commands.add_parser("sweep", help=sweep_help, description=sweep_help)
    sweep_cmd.add_argument("spec", metavar="SPEC", help="a sweep spec (.toml; see workbench.sweep), or a bundled one's name (e.g. eagle-cruise-x3-wv)")
    sweep_cmd.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    sweep_cmd.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes of the local cluster, one thread each (default: 2)")
    sweep_cmd.add_argument("--out", type=Path, default=None, help="output folder (default: results/sweeps/<spec name>); a rerun skips its finished cases")
    sweep_cmd.add_argument("--retry-failed", action="store_true", help="run the cases recorded as failed again")
    sweep_cmd.set_defaults(bird=None, bird_option=None, bird_default=None)

    figures_help = "render Figures 5, 6 and 8 for one bird to PNG files"
    figures = commands.add_parser("figures", help=figures_help, description=figures_help)
    _add_bird(figures, "eagle", "eagle")
    figures.add_argument("--out", type=Path, default=None, help="output folder (default: results/<bird>)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        bird = None if args.command in ("new-bird", "export", "view") else _bird(args)
        if args.command == "new-bird":
            written, complete = new_bird(
                args.name, args.out, mass=args.mass, span=args.span, wing_area=args.wing_area, cruise_speed=args.cruise_speed,
                species=args.species, source=args.source, force=args.force, extra_drag=args.extra_drag,
            ), True
        elif args.command == "new-path":
            if bird is None:
                from workbench.errors import ParameterError

                raise ParameterError("BIRD", None, "the bird to scale the path to: a bundled bird name or a bird file path")
            written, complete = new_path(bird, args.kind, args.out, force=args.force), True
        elif args.command == "fly":
            written = fly_path(
                bird, args.path, args.out, seed=args.seed, iterations=args.iterations, resume=args.resume, force=args.force, workers=args.workers,
                animation=not args.no_animation, max_beats=args.max_beats, optimizer=args.optimizer, optimizer_options=_optimizer_options(args.optimizer_option),
                weights=_weights(args.weight), extra_drag=args.extra_drag, power_weight=args.power_weight,
                time_step_multiple=args.time_step_multiple, flare=args.flare, braking_speed_weight=args.braking_speed_weight,
                braking_lookahead=args.braking_lookahead,
            )
            complete = True
        elif args.command == "compare":
            names = [n.strip() for n in args.optimizers.split(",")] if args.optimizers else None
            written, complete = compare_optimizers(bird, args.path, args.out, beats=args.beats, iterations=args.iterations, seed=args.seed, optimizers=names), True
        elif args.command == "sweep":
            return sweep_command(args.spec, args.out, scheduler=args.scheduler, workers=args.workers, retry_failed=args.retry_failed)
        elif args.command == "export":
            written, complete = export_flight(args.result_dir, args.format, args.out, args.rate), True
        elif args.command == "view":
            written, complete = view_flight(args.result_dir, args.out, args.rate), True
        elif args.command == "simulate":
            out = args.out or Path("results") / Path(bird).stem / "flight"
            written, complete = simulate_default_beats(
                bird, args.beats, out, mode=args.mode, dt=args.dt, slowdown=args.slowdown, plain_pd=args.plain_pd, force=args.force
            )
        else:
            written, complete = render_figures(bird, args.out or Path("results") / Path(bird).stem), True
        for path in written:
            print(path)
    except WorkbenchError as error:
        print(f"workbench: {error}", file=sys.stderr)
        return 2
    if not complete:
        print("workbench: the flight diverged (see above); partial results written", file=sys.stderr)
        return 3
    return 0
