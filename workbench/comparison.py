"""Optimizers compared on the same wingbeats: every optimizer flies the first beats of one path from the same start.

Why did the authors anneal (§5.2), and what does a gradient-based
optimal-control solver do with the same problem? :func:`compare_optimizers`
runs the synthesis loop of §6 once per optimizer (:mod:`workbench.optimize`)
for the first ``beats`` wingbeats of a scenario, from the same initial state,
seed and settings, and gathers per optimizer: the exact E of each beat
(§5.1), the evaluations (and how many carried a gradient), the wall time and
how far from the path the bird is after the last beat.
:meth:`Comparison.as_json` is what ``workbench compare`` writes to
``comparison.json``; :func:`workbench.viz.optimize.plot_comparison` draws it.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Callable

from workbench.errors import ParameterError
from workbench.optimize import OPTIMIZERS

__all__ = ["Comparison", "compare_optimizers"]

#: Version of ``comparison.json``.
FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True, eq=False)
class Comparison:
    """The flights of several optimizers over the same first beats (:func:`compare_optimizers`)."""

    bird: str
    scenario: str
    beats: int  #: beats asked for (a flight may end earlier, at the path's end)
    iterations: int  #: annealing iterations per beat (anneal, and the hybrid's start)
    seed: int
    flights: dict  #: optimizer name -> workbench.synthesis.FlightResult
    wall_times: dict  #: optimizer name -> s, the whole run (compilation included)

    def table(self) -> dict:
        """Per optimizer: ``E`` (a list, per beat), ``evaluations``, ``gradient_evaluations``, ``wall_time_s``, ``deviation_m``, ..."""
        out = {}
        for name, flight in self.flights.items():
            beats = flight.beats
            out[name] = {
                "E": [float(b.value) for b in beats],
                "E_start": [float(b.value_start) for b in beats],
                "evaluations": int(sum(b.evaluations for b in beats)),
                "gradient_evaluations": int(sum(b.gradient_evaluations for b in beats)),
                "wall_time_s": float(self.wall_times[name]),
                "optimization_time_s": float(sum(b.wall_time for b in beats)),
                "deviation_m": float(beats[-1].deviation) if beats else None,
                "speed_error_m_per_s": float(beats[-1].speed_error) if beats else None,
                "frequency_hz": [float(b.frequency) for b in beats],
                "status": [b.optimizer_status for b in beats],
            }
        return out

    def as_json(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "bird": self.bird,
            "scenario": self.scenario,
            "beats": self.beats,
            "iterations": self.iterations,
            "seed": self.seed,
            "optimizers": self.table(),
        }

    def save(self, out) -> Path:
        """Write ``comparison.json`` into ``out``; returns its path."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        path = out / "comparison.json"
        path.write_text(json.dumps(self.as_json(), indent=1, allow_nan=True))
        return path


def compare_optimizers(
    bird,
    scenario,
    *,
    beats: int = 5,
    iterations: int = 1000,
    seed: int = 0,
    optimizers=None,
    workers: int = 2,
    simulator=None,
    progress: Callable | None = None,
) -> Comparison:
    """Fly the first ``beats`` wingbeats of ``scenario`` once per optimizer, from the same start (§5.2, §6).

    Parameters
    ----------
    bird, scenario
        As :func:`workbench.synthesis.synthesize` takes them.
    beats : int
        Wingbeats per flight.
    iterations : int
        Annealing iterations per beat (the paper's 1000; the hybrid's start uses its own option).
    optimizers : sequence of str, optional
        Default every one of :data:`workbench.optimize.OPTIMIZERS`.
    progress : callable, optional
        ``progress(optimizer, event, **info)``: the synthesis' progress events, tagged with the optimizer.
    """
    from workbench import synthesis
    from workbench.model import bird_model
    from workbench.path import Scenario, load_scenario
    from workbench.simulate import simulator as cached_simulator

    names = tuple(OPTIMIZERS if optimizers is None else optimizers)
    unknown = [n for n in names if n not in OPTIMIZERS]
    if unknown or not names:
        raise ParameterError("optimizers", list(names), f"one or more of {', '.join(OPTIMIZERS)}")
    if int(beats) != beats or beats < 1:
        raise ParameterError("beats", beats, "a whole number of wingbeats >= 1")
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    model = bird_model(bird)
    sim = cached_simulator(model) if simulator is None else simulator
    flights, walls = {}, {}
    for name in names:
        report = (lambda event, _name=name, **info: progress(_name, event, **info)) if progress is not None else None
        started = time.perf_counter()
        flights[name] = synthesis.synthesize(
            model.bird, scenario, simulator=sim, progress=report, iterations=iterations, seed=seed, workers=workers, max_beats=int(beats), optimizer=name
        )
        walls[name] = time.perf_counter() - started
    return Comparison(model.bird.name, scenario.name, int(beats), int(iterations), int(seed), flights, walls)
