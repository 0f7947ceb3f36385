"""Simulated annealing (§5.2): the schedule, Metropolis's rule, bounds, determinism and the exact parallel variant."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from workbench import anneal as sa
from workbench.errors import ParameterError


def bowl(x):
    """A deterministic objective with terms: a shifted quadratic bowl plus a ripple (local minima)."""
    d = np.asarray(x) - 0.3
    terms = np.array([float(d @ d), float(0.01 * np.sum(np.sin(20 * d) ** 2))])
    return float(terms.sum()), terms


LO, HI = np.zeros(5), np.ones(5)
X0 = np.full(5, 0.9)


def test_temperature_schedule_is_geometric_every_100_iterations():
    k = np.arange(1000)
    T = sa.temperature(k, 2.0)
    assert np.all(T[:100] == 2.0)
    assert T[100] == pytest.approx(1.8)
    assert T[999] == pytest.approx(2.0 * 0.9**9)
    assert sa.temperature(250, 1.0, factor=0.5, every=100) == 0.25
    with pytest.raises(ParameterError, match="every"):
        sa.temperature(3, 1.0, every=0)
    with pytest.raises(ParameterError, match="factor"):
        sa.temperature(3, 1.0, factor=1.5)


def test_metropolis_rule():
    assert sa.metropolis_accept(-1.0, 0.0, 0.99)  # downhill: always
    assert sa.metropolis_accept(0.0, 0.0, 0.99)  # level: always
    assert not sa.metropolis_accept(1e-12, 0.0, 0.0)  # uphill at T = 0: never
    p = math.exp(-2.0 / 4.0)
    assert sa.metropolis_accept(2.0, 4.0, p - 1e-9)
    assert not sa.metropolis_accept(2.0, 4.0, p + 1e-9)
    assert not sa.metropolis_accept(math.nan, 10.0, 0.0)
    assert not sa.metropolis_accept(math.inf, 10.0, 0.0)


def test_propose_moves_one_entry_and_clips():
    x = np.array([0.5, 0.5, 0.5])
    y = sa.propose(x, 1, 0.8, np.zeros(3), np.ones(3))
    np.testing.assert_array_equal(y, [0.5, 1.0, 0.5])
    assert x[1] == 0.5  # a copy


def test_anneal_finds_the_bowl_and_respects_bounds():
    r = sa.anneal(bowl, X0, LO, HI, iterations=1000, seed=1)
    assert r.value < 0.02 * r.value_start
    h = r.history
    assert h.candidates.shape == (1000, 5) and h.terms.shape == (1000, 2)
    assert np.all(h.candidates >= LO) and np.all(h.candidates <= HI)
    # each candidate differs from the point it came from in at most the one entry picked
    assert np.all(np.isin(h.indices, np.arange(5)))
    np.testing.assert_array_equal(h.temperatures, sa.temperature(np.arange(1000), r.initial_temperature))
    assert r.value == pytest.approx(h.best[-1]) and r.value == pytest.approx(bowl(r.x)[0])
    assert r.evaluations == 1001


def test_same_seed_bit_identical_other_seed_different():
    a = sa.anneal(bowl, X0, LO, HI, iterations=300, seed=7)
    b = sa.anneal(bowl, X0, LO, HI, iterations=300, seed=7)
    c = sa.anneal(bowl, X0, LO, HI, iterations=300, seed=8)
    np.testing.assert_array_equal(a.history.candidates, b.history.candidates)
    np.testing.assert_array_equal(a.history.values, b.history.values)
    assert a.x.tobytes() == b.x.tobytes()
    assert not np.array_equal(a.history.candidates, c.history.candidates)


@pytest.mark.parametrize("workers", [2, 3])
def test_parallel_variant_gives_the_sequential_result(workers):
    seq = sa.anneal(bowl, X0, LO, HI, iterations=400, seed=3)
    threads = set()

    def tracked(x):
        threads.add(threading.get_ident())
        return bowl(x)

    par = sa.anneal(tracked, X0, LO, HI, iterations=400, seed=3, workers=workers)
    for field in ("candidates", "values", "terms", "accepted", "current", "best", "indices"):
        np.testing.assert_array_equal(getattr(par.history, field), getattr(seq.history, field), err_msg=field)
    assert par.x.tobytes() == seq.x.tobytes()
    assert len(threads) >= 2  # really evaluated on several threads
    assert par.evaluations >= seq.evaluations  # speculative candidates are wasted when a move is accepted


def corner(x):
    """A bowl whose minimum is outside the box, beyond the upper bound of every entry: the search pushes against the bounds."""
    d = np.asarray(x) - 1.3
    return float(d @ d), np.array([float(d @ d)])


def near_the_bound(x):
    """A bowl whose minimum, 0.95 in every entry, is just inside the upper bound: moves clipped to 1 are all worse."""
    d = np.asarray(x) - 0.95
    return float(d @ d), np.array([float(d @ d)])


def _new_per_point(history, x0):
    """The proposals a run must judge: per point, its distinct candidates other than the point; and the moves made."""
    point, seen, new, moves = x0.tobytes(), set(), 0, 0
    for c, ok in zip(history.candidates, history.accepted):
        key = c.tobytes()
        if key != point and key not in seen:
            seen.add(key)
            new += 1
        if ok and key != point:
            point, seen, moves = key, set(), moves + 1
    return new, moves


def _judging_every_proposal(objective, x0, iterations, seed, T0):
    """§5.2's loop written out plainly, every proposal simulated, from the same random numbers drawn in anneal's order: the accepted flags."""
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, x0.size, size=iterations)
    offsets = rng.uniform(-sa.STEP, sa.STEP, size=iterations) * (HI - LO)[picks]
    uniforms = rng.random(size=iterations)
    x, value = x0, objective(x0)[0]
    temps = sa.temperature(np.arange(iterations), sa.TEMPERATURE_SCALE * abs(value) if T0 is None else T0)
    accepted = []
    for j in range(iterations):
        y = sa.propose(x, picks[j], offsets[j], LO, HI)
        v = objective(y)[0]
        accepted.append(sa.metropolis_accept(v - value, temps[j], uniforms[j]))
        if accepted[-1]:
            x, value = y, v
    return np.array(accepted), x


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize(
    "objective, x0, T0",
    [(corner, X0, None), (near_the_bound, np.full(5, 0.95), 0.0)],
    ids=["the point clipped onto itself", "rejected clipped candidates again"],
)
def test_a_candidate_already_judged_from_its_point_is_not_judged_again(objective, x0, T0, workers):
    """Moves clipped at a bound give the point itself, or a rejected candidate again: no call, its value, the run unchanged."""
    calls = []

    def counted(x):
        calls.append(np.array(x))
        return objective(x)

    r = sa.anneal(counted, x0, LO, HI, iterations=600, seed=4, workers=workers, initial_temperature=T0)
    h = r.history
    new, moves = _new_per_point(h, x0)
    assert 600 - new > 100  # a sixth of the proposals or more were judged already
    assert r.evaluations == len(calls)
    if workers == 1:
        assert len(calls) == 1 + new
    else:  # each move that changes the point wastes at most one speculative candidate
        assert 1 + new <= len(calls) <= 1 + new + moves
    # every value is the objective's at its candidate, as if each had been judged
    np.testing.assert_array_equal(h.values, [objective(c)[0] for c in h.candidates])
    np.testing.assert_array_equal(h.terms[:, 0], h.values)
    seq = sa.anneal(objective, x0, LO, HI, iterations=600, seed=4, initial_temperature=T0)
    for field in ("candidates", "values", "accepted", "current", "best"):
        np.testing.assert_array_equal(getattr(h, field), getattr(seq.history, field), err_msg=field)
    assert r.x.tobytes() == seq.x.tobytes()
    accepted, last = _judging_every_proposal(objective, x0, 600, 4, T0)
    np.testing.assert_array_equal(h.accepted, accepted)  # the same walk as the loop that simulates every proposal
    np.testing.assert_array_equal(h.candidates[h.accepted][-1] if h.accepted.any() else x0, last)  # and the same last point


def test_non_finite_candidates_are_rejected():
    def sometimes_diverges(x):
        return (math.inf, np.array([math.inf])) if x[0] > 0.95 else (float(np.sum((x - 0.2) ** 2)), np.array([0.0]))

    r = sa.anneal(sometimes_diverges, X0, LO, HI, iterations=300, seed=0, step=0.3)
    h = r.history
    assert np.any(~np.isfinite(h.values))
    assert not np.any(h.accepted & ~np.isfinite(h.values))
    assert np.isfinite(r.value)


def test_free_mask_and_callback():
    seen = []
    free = np.array([True, False, True, False, False])
    r = sa.anneal(bowl, X0, LO, HI, iterations=50, seed=0, free=free, callback=lambda k, *rest: seen.append(k))
    assert seen == list(range(50))
    assert set(np.unique(r.history.indices)) <= {0, 2}
    np.testing.assert_array_equal(r.x[[1, 3, 4]], X0[[1, 3, 4]])


def test_bad_arguments():
    with pytest.raises(ParameterError, match="x0"):
        sa.anneal(bowl, np.full(5, 2.0), LO, HI)
    with pytest.raises(ParameterError, match="bounds"):
        sa.anneal(bowl, X0, LO[:3], HI)
    with pytest.raises(ParameterError, match="workers"):
        sa.anneal(bowl, X0, LO, HI, workers=0)
    with pytest.raises(ParameterError, match="initial_temperature"):
        sa.anneal(lambda x: math.inf, X0, LO, HI)


def test_parallel_annealing_of_a_real_beat_is_exact():
    """Threads share one compiled simulator: the speculative variant must give the sequential result exactly."""
    from workbench.birds import load_bird
    from workbench.simulate import beat_parameters, build
    from workbench.wingbeat import WingbeatParams

    bird = load_bird("sparrow")
    sim = build(bird)
    x0 = sim.initial_state()
    lo, hi = WingbeatParams.bounds(True)
    i_T = WingbeatParams.names(True).index("uT")
    lo[i_T] = hi[i_T] = 1.0 / bird.reference.wingbeat_frequency

    def height_and_speed(vec):
        beat = WingbeatParams.from_vector(vec)
        traj = sim.rollout(beat_parameters(beat, start=0.0), x0, 0.0, float(beat.duration))
        end = traj.states[-1]
        return float(end[2] ** 2 + (traj.velocity[-1][0] - 10.5) ** 2), np.array([end[2], traj.velocity[-1][0]])

    start = np.clip(bird.default_wingbeat().to_vector(True), lo, hi)
    seq = sa.anneal(height_and_speed, start, lo, hi, iterations=40, seed=5)
    par = sa.anneal(height_and_speed, start, lo, hi, iterations=40, seed=5, workers=2)
    np.testing.assert_array_equal(par.history.values, seq.history.values)
    assert par.x.tobytes() == seq.x.tobytes()
    assert seq.value < seq.value_start
