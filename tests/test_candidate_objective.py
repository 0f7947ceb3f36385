"""The annealing objective in one compiled call (issue 13): equal to the Python judge, its fallbacks, the GIL released.

``BeatProblem.objective`` judges a candidate through
:class:`workbench.optimize.shooting.CandidateModel` (rollout, path look-up
and the six terms of §5.1 in C) where the simulator is compiled, and through
``BeatProblem.python_objective`` (the reference) otherwise. The compiled
libraries are built once per bird and symmetry (7-15 s each) and cached on
disk (``$WORKBENCH_CACHE``), so later sessions load them.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import math
import os
import threading
import time

import numpy
import pytest

from workbench import synthesis
from workbench.compiled import NativeFunction
from workbench.optimize import shooting
from workbench.simulate import build

from beats import next_beat

#: The compiled E against the Python one: the same equations and the same compiled step, the path's closest
#: point by PathWindow (~1e-12 of FlightPath.closest), numpy against C for the first beat's start pose.
RTOL = 1e-9


@pytest.fixture(scope="module")
def eagle_sim():
    return build("eagle")


def candidates(problem, count, seed=0, spread=0.1):
    """The start vector and ``count - 1`` moves around it within the bounds, as annealing proposes them."""
    rng = numpy.random.default_rng(seed)
    span = problem.upper - problem.lower
    out = [problem.x_start]
    out += [numpy.clip(problem.x_start + spread * rng.uniform(-1, 1, span.size) * span, problem.lower, problem.upper) for _ in range(count - 1)]
    out.append(problem.vector(uT=problem.upper[problem.names.index("uT")]))  # a bound: its step count from a clipped u_T
    return out


def assert_same_judgement(problem, vectors):
    judge = problem._candidate_objective
    assert judge is not None, "the compiled objective should apply"
    for v in vectors:
        got, want = problem.objective(v), problem.python_objective(v)
        assert judge(v) is not None  # the value came from the compiled call
        if math.isinf(want[0]):
            assert got[0] == math.inf and numpy.all(numpy.isinf(got[1]))
            continue
        numpy.testing.assert_allclose(got[0], want[0], rtol=RTOL, atol=0)
        numpy.testing.assert_allclose(got[1], want[1], rtol=RTOL, atol=1e-300)


@pytest.mark.parametrize("bird", ["eagle", "raven", "sparrow"])
def test_the_compiled_candidate_is_the_python_judge_on_first_beats(bird, eagle_sim):
    sim = eagle_sim if bird == "eagle" else build(bird)
    problem = synthesis.first_beat_problem(sim, f"{bird}-cruise")
    assert_same_judgement(problem, candidates(problem, 6))


def test_a_later_beat_of_a_full_path_blending_out_of_the_previous_one(eagle_sim):
    """Beat 3 of eagle-full: x0 mid-flight, restarted inside the blend of beat 2 into it (§4.3), a merging path."""
    p = synthesis.first_beat_problem(eagle_sim, "eagle-full")
    for _ in range(3):
        p = next_beat(p, p.beat(p.x_start))
    assert p.prev is not None and p.t_s < p.T
    assert_same_judgement(p, candidates(p, 6, seed=3))


def test_asymmetric_beats_of_a_turn(eagle_sim):
    p = synthesis.first_beat_problem(eagle_sim, "eagle-turn-left")
    assert not p.symmetric
    p = next_beat(p, p.beat(p.x_start))
    assert_same_judgement(p, candidates(p, 4, seed=5))


def test_the_power_term_joins_the_compiled_e(eagle_sim):
    """SynthesisSettings.power_weight > 0: E + w_P P̄ / (m g U_max), P̄ the rollout's mean positive joint power, computed in the call."""
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-cruise", synthesis.SynthesisSettings(power_weight=10.0))
    plain = dataclasses.replace(problem, power_weight=0.0)
    vectors = candidates(problem, 4, seed=2)
    assert_same_judgement(problem, vectors)
    for v in vectors:
        assert problem.objective(v)[0] > plain.objective(v)[0] + 0.1  # the power term counts (w_P P̄ / (m g U_max) ~ 1 here)


def test_the_flare_joins_the_compiled_e(eagle_sim):
    """SynthesisSettings.flare: Appendix B brakes toward the path's speed in the compiled call as in Python; on a landing only E_r moves."""
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-landing", synthesis.SynthesisSettings(flare=True))
    assert problem.flare
    paper = dataclasses.replace(problem, flare=False)
    vectors = candidates(problem, 4, seed=4)
    assert_same_judgement(problem, vectors)
    for v in vectors:
        flared, plain = problem.objective(v)[1], paper.objective(v)[1]
        assert flared[2] != plain[2]  # E_r: the path slows from 11.9 m/s; the candidates slow less, or not at all
        numpy.testing.assert_array_equal(numpy.delete(flared, [2, 3]), numpy.delete(plain, [2, 3]))  # E_w's Δψ moves with q*_r too


def test_diverging_candidates_are_infinite_where_the_rollout_raises(eagle_sim):
    """A bound on the position 3.8 m ahead of the start: the faster, longer candidates cross it (SimulationDiverged), the rest not."""
    x0 = synthesis.first_beat_problem(eagle_sim, "eagle-cruise").x0
    bound = eagle_sim.bound.copy()
    bound[0] = abs(x0[0]) + 3.8
    sim = build("eagle", bound=bound)
    problem = synthesis.first_beat_problem(sim, "eagle-cruise")
    vectors = candidates(problem, 10, seed=1, spread=0.5)
    values = [problem.python_objective(v)[0] for v in vectors]
    assert any(math.isinf(e) for e in values) and any(math.isfinite(e) for e in values), values
    assert_same_judgement(problem, vectors)


def test_the_python_judge_remains_where_the_compiled_one_does_not_apply(eagle_sim):
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-cruise")
    v = problem.x_start
    other = dataclasses.replace(problem, compiled_objective=False)
    assert other._candidate_objective is None
    assert other.objective(v)[0] == other.python_objective(v)[0]
    numpy_problem = synthesis.first_beat_problem(build("eagle", mode="numpy"), "eagle-cruise")
    assert numpy_problem._candidate_objective is None
    # A candidate longer than the compiled horizon goes to Python (here: its step count).
    judge = problem._candidate_objective
    long = problem.vector(uT=(judge.model.horizon + 5) * eagle_sim.dt, clip=False)
    assert judge(long) is None


def test_the_compiled_call_releases_the_gil(eagle_sim):
    """Structurally: a ctypes CDLL function (not PyDLL, whose calls keep the GIL); and, where a core is free, two threads run at once."""
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-cruise")
    judge = problem._candidate_objective
    native = judge.model.native
    assert isinstance(native, NativeFunction) and judge._call is native
    assert not isinstance(native._lib, ctypes.PyDLL) and not native._eval._flags_ & ctypes._FUNCFLAG_PYTHONAPI

    def cpu_over_wall(work, threads=2):
        pool = [threading.Thread(target=work) for _ in range(threads)]
        wall, cpu = time.perf_counter(), time.process_time()
        for t in pool:
            t.start()
        for t in pool:
            t.join()
        return (time.process_time() - cpu) / (time.perf_counter() - wall)

    data = os.urandom(1 << 22)
    free = cpu_over_wall(lambda: [hashlib.sha256(data).digest() for _ in range(40)])  # hashlib releases the GIL: the machine's room
    if free < 1.6:
        pytest.skip(f"no free second core now (two GIL-free threads: CPU/wall {free:.2f}, load {os.getloadavg()})")
    v = problem.x_start
    problem.objective(v)
    both = cpu_over_wall(lambda: [problem.objective(v) for _ in range(40)])
    assert both > 1.5, f"two threads judging candidates: CPU/wall {both:.2f} (GIL-free threads: {free:.2f})"
