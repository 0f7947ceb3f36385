"""Optimizers beside annealing (issue 11): E on the shim, the path as an expression, exact gradients, IPOPT, the hybrid.

The compiled models are built once per session (and cached on disk, so a
second session loads them): the eagle's first beat of eagle-cruise,
symmetric, single shooting and two-segment multiple shooting.
"""

from __future__ import annotations

import math

import casadi
import numpy
import pytest

from workbench import synthesis
from workbench.errors import ParameterError
from workbench.objective import Smoothing, evaluate, smooth_max, smooth_ramp, upstroke_indicator
from workbench.optimize import OPTIMIZERS, Annealing, Hybrid, Ipopt, IpoptMultipleShooting, make_optimizer
from workbench.optimize import shooting
from workbench.path import desired_orientation, desired_orientation_from_frame, facing_fallback, load_scenario, merging_path
from workbench.path_window import PathWindow
from workbench.simulate import build

from beats import next_beat

#: Symbolic against numpy E on the judge's own steps: the same equations, evaluated by compiled C
#: against numpy (other operation orders, libm against numpy's transcendental functions): rounding only.
SAME_STEPS_RTOL = 1e-9


@pytest.fixture(scope="session")
def eagle_sim():
    return build("eagle")


@pytest.fixture(scope="session")
def first_beat(eagle_sim):
    return synthesis.first_beat_problem(eagle_sim, "eagle-cruise")


@pytest.fixture(scope="session")
def second_beat(first_beat):
    """The beat after the first one's start beat, as the loop would set it up: blended out of it, restarted at T - tb."""
    return next_beat(first_beat, first_beat.beat(first_beat.x_start))


@pytest.fixture(scope="session")
def model(eagle_sim, first_beat):
    return shooting.beat_model(eagle_sim, first_beat.symmetric, shooting.horizon_for(first_beat))


def on_grid(problem, x):
    """``x`` with u_T moved so the beat's window is a whole number of the judge's steps (then the symbolic steps are exactly dt)."""
    x = numpy.array(x, dtype=float)
    i = problem.names.index("uT")
    n = shooting.steps_for(problem, x[i])
    x[i] = n * problem.simulator.dt - (problem.T - problem.t_s)
    return x, n


# --- the path window and Appendix B as expressions ------------------------------------------


@pytest.mark.parametrize("scenario", ["eagle-cruise", "eagle-turn-left", "eagle-landing", "sparrow-landing"])
def test_path_window_gives_the_closest_point_and_frame_of_the_path(scenario):
    """PathWindow (spline pieces as data) agrees with FlightPath on s1, p, t, κ n and |v|, in numpy and in CasADi."""
    route = synthesis._extended(load_scenario(scenario).path, 25.0)
    path = merging_path(route, route.point(3.0) + numpy.array([0.3, 0.4, -0.5]), 3.0)  # a merge: curved, then the path
    window = PathWindow.sample(path, 20.0)
    rng = numpy.random.default_rng(0)
    V, X = casadi.MX.sym("v", PathWindow.size()), casadi.MX.sym("x", 3)
    s_expr, p_expr, t_expr, k_expr, v_expr = PathWindow.from_vector(V).closest(X)
    symbolic = casadi.Function("closest", [V, X], [s_expr, p_expr, t_expr, k_expr, v_expr, casadi.jacobian(s_expr, X)])
    for s in rng.uniform(0.0, window.length, 25):
        x = path.point(s) + 0.3 * rng.normal(size=3)
        s1 = path.closest(x, s_hint=0.0, window=20.0)
        tangent, curvature, normal = path.frame(s1)
        expected = (s1, path.point(s1), tangent, curvature * normal, path.speed(s1))
        for got in (window.closest(x), symbolic(window.vector(), x)[:5]):
            for a, b in zip(got, expected):
                numpy.testing.assert_allclose(numpy.asarray(a, dtype=float).ravel(), numpy.ravel(b), atol=1e-10)
    x = path.point(5.0) + numpy.array([0.1, 0.2, 0.3])
    ad = numpy.asarray(symbolic(window.vector(), x)[5]).ravel()
    h = 1e-6
    fd = [(window.closest(x + h * e)[0] - window.closest(x - h * e)[0]) / (2 * h) for e in numpy.eye(3)]
    numpy.testing.assert_allclose(ad, fd, atol=1e-7)  # ds1/dx: the implicit function's (the unrolled Newton steps)


def test_path_window_refuses_too_many_pieces():
    path = load_scenario("eagle-cruise").path
    with pytest.raises(ParameterError, match="pieces"):
        PathWindow.sample(path, 16.0, pieces=4)


@pytest.mark.parametrize("flare", [False, True])
@pytest.mark.parametrize("scenario", ["eagle-cruise", "eagle-turn-left", "eagle-landing"])
def test_desired_orientation_on_the_shim_is_appendix_b(scenario, flare):
    """desired_orientation_from_frame (numpy and CasADi, the flare a bool or a symbol) gives desired_orientation's quaternion."""
    path = load_scenario(scenario).path
    rng = numpy.random.default_rng(1)
    T, K, S, F = casadi.MX.sym("t", 3), casadi.MX.sym("k", 3), casadi.MX.sym("s", 4), casadi.MX.sym("flare")
    for s1 in rng.uniform(0.0, path.length, 12):
        v0, v1 = rng.uniform(2.0, 15.0, 2)
        wind, previous = rng.normal(size=3), rng.normal(size=3)
        expected = desired_orientation(path, s1, v0, v1, 0.3, wind=wind, previous_forward=previous, flare=flare)
        tangent, curvature, normal = path.frame(s1)
        fallback = facing_fallback(path, s1, previous)
        got = desired_orientation_from_frame(tangent, curvature * normal, path.speed(s1), v0, v1, 0.3, wind=wind, fallback_heading=fallback, flare=flare)
        numpy.testing.assert_allclose(got, expected, atol=1e-14)
        for symbol, value in ((flare, []), (F, [float(flare)])):
            q = desired_orientation_from_frame(T, K, S[0], S[1], S[2], S[3], wind=wind, fallback_heading=fallback, flare=symbol)
            f = casadi.Function("q", [T, K, S] + ([F] if value else []), [q])
            numpy.testing.assert_allclose(numpy.asarray(f(tangent, curvature * normal, [path.speed(s1), v0, v1, 0.3], *value)).ravel(), expected, atol=1e-14)


def test_desired_orientation_on_the_shim_falls_back_on_a_vertical_path():
    path = synthesis.FlightPath(numpy.array([[0.0, 0, 0], [0, 0, 5], [0, 0, 10]]), [3.0, 3.0, 3.0])
    for previous in (None, (0.0, 1.0, 0.0)):
        expected = desired_orientation(path, 5.0, 3.0, 3.0, 0.3, previous_forward=previous)
        tangent, curvature, normal = path.frame(5.0)
        got = desired_orientation_from_frame(tangent, curvature * normal, 3.0, 3.0, 3.0, 0.3, fallback_heading=facing_fallback(path, 5.0, previous))
        numpy.testing.assert_allclose(got, expected, atol=1e-14)


# --- the smooth variant ---------------------------------------------------------------------


def test_smoothing_bounds_the_exact_operations_and_tends_to_them():
    x = numpy.linspace(-0.3, 0.3, 61)
    series = numpy.abs(numpy.sin(numpy.linspace(0.0, 3.0, 200))) + 0.1
    weights = numpy.full(200, 1.0 / 200)
    gaps = []
    for k in (10.0, 100.0, 1000.0):
        s = Smoothing(k)
        soft = smooth_ramp(x, s)
        assert numpy.all(soft >= numpy.maximum(x, 0.0)) and numpy.all(soft - numpy.maximum(x, 0.0) <= math.log(2.0) / k + 1e-15)
        peak = float(smooth_max(series, weights, s))
        assert peak <= series.max() + 1e-12
        gaps.append(series.max() - peak)
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-2 * series.max()
    with pytest.raises(ParameterError):
        Smoothing(0.0)


def test_smooth_upstroke_indicator_is_continuous_across_the_wrap():
    alpha = 0.55
    phases = numpy.array([2 * math.pi - 1e-9, 0.0, 1e-9, 2 * math.pi * alpha - 1e-9, 2 * math.pi * alpha + 1e-9])
    smooth = upstroke_indicator(phases, alpha, Smoothing(50.0))
    assert abs(smooth[0] - smooth[1]) < 1e-6 and abs(smooth[1] - smooth[2]) < 1e-6 and abs(smooth[3] - smooth[4]) < 1e-6
    assert smooth[1] == pytest.approx(0.5) and smooth[3] == pytest.approx(0.5, abs=1e-6)
    exact = upstroke_indicator(phases, alpha)
    assert exact.tolist() == [True, False, False, False, True]


# --- E as an expression of the rollout ------------------------------------------------------


@pytest.mark.parametrize("which", ["first_beat", "second_beat"])
def test_symbolic_exact_E_is_the_judges_E_on_its_steps(request, model, which):
    """With u_T on the judge's grid the symbolic steps are exactly dt: E and every term equal problem.objective's."""
    problem = request.getfixturevalue(which)
    x, n = on_grid(problem, problem.x_start)
    evaluator = shooting.BeatEvaluator(model, problem, n, x[problem.names.index("uT")], None)
    E, terms = evaluator.exact(x)
    expected, expected_terms = problem.objective(x)
    assert E == pytest.approx(expected, rel=SAME_STEPS_RTOL)
    numpy.testing.assert_allclose(terms, expected_terms, rtol=SAME_STEPS_RTOL, atol=1e-12)


def test_symbolic_smooth_E_is_the_numpy_smooth_E(model, second_beat):
    """The smooth variant is also written once: the compiled smooth E equals objective.evaluate(..., smoothing)."""
    problem, smoothing = second_beat, Smoothing(20.0)
    x, n = on_grid(problem, problem.x_start)
    evaluator = shooting.BeatEvaluator(model, problem, n, x[problem.names.index("uT")], smoothing)
    beat = problem.beat(x)
    expected = evaluate(
        problem.simulate(x), problem.path, problem.bird.weights, float(problem.bird.mass), [problem.prev, beat], [problem.prev_start, problem.T],
        window=problem.window, previous_forward=problem.forward, smoothing=smoothing,
    )  # fmt: skip
    assert evaluator.value(x) == pytest.approx(expected.total, rel=SAME_STEPS_RTOL)
    assert expected.total != pytest.approx(problem.objective(x)[0], rel=1e-6)  # and it is another function than the exact E


@pytest.mark.parametrize("sharpness", [None, 20.0])
def test_gradient_of_a_whole_beat_matches_central_differences(model, second_beat, sharpness):
    """Reverse-mode AD through the compiled rollout against central differences of the same E, u_T included."""
    problem = second_beat
    x = problem.x_start
    i_T = problem.names.index("uT")
    evaluator = shooting.BeatEvaluator(model, problem, shooting.steps_for(problem, x[i_T]), x[i_T], None if sharpness is None else Smoothing(sharpness))
    _, gradient = evaluator.value_and_gradient(x)
    for name in ("u1_d", "u2_u", "u4_u", "uT", "u_alpha"):
        i = problem.names.index(name)
        h = 1e-6 * max(1.0, abs(x[i]))
        e = numpy.zeros_like(x)
        e[i] = h
        fd = (evaluator.value(x + e) - evaluator.value(x - e)) / (2.0 * h)
        assert abs(gradient[i]) > 1.0, name  # a parameter that matters, so the relative test means something
        assert gradient[i] == pytest.approx(fd, rel=1e-5), name


# --- the optimizers -------------------------------------------------------------------------


def test_the_registry_names_every_optimizer():
    assert OPTIMIZERS == ("anneal", "ipopt", "ipopt-ms", "hybrid")
    assert isinstance(make_optimizer("ipopt", annealing=Annealing()), Ipopt)
    assert isinstance(make_optimizer("ipopt-ms", segments=3), IpoptMultipleShooting)
    assert isinstance(make_optimizer("hybrid", anneal_iterations=10), Hybrid)
    with pytest.raises(ParameterError, match="did you mean 'ipopt'"):
        make_optimizer("ipop")
    with pytest.raises(ParameterError, match="ipopt options"):
        synthesis.SynthesisSettings(optimizer="ipopt", optimizer_options={"bogus": 1})
    with pytest.raises(ParameterError):
        Ipopt(sharpness=-1.0)


@pytest.fixture(scope="session")
def ipopt_result(first_beat, model):
    return Ipopt(iterations=10, passes=2).optimize(first_beat)


def test_ipopt_improves_a_first_beat_and_is_judged_on_the_exact_E(first_beat, ipopt_result):
    r = ipopt_result
    assert r.status in ("ok", "Maximum_Iterations_Exceeded") and not r.failed
    assert r.value < 0.05 * r.value_start  # measured: 2288 -> ~1 in 10 iterations
    value, terms = first_beat.objective(r.x)
    assert (r.value, r.terms.tolist()) == (value, terms.tolist())
    assert numpy.all(r.x >= first_beat.lower) and numpy.all(r.x <= first_beat.upper)
    h = r.history
    assert r.gradient_evaluations == h.gradient_evaluations > 5 and set(h.kinds) == {"value", "gradient"}
    assert numpy.all(numpy.diff(h.wall_times) >= 0) and r.evaluations >= len(h)


def test_ipopt_is_deterministic(first_beat, ipopt_result):
    again = Ipopt(iterations=10, passes=2).optimize(first_beat)
    assert again.x.tobytes() == ipopt_result.x.tobytes()
    assert again.history.values.tobytes() == ipopt_result.history.values.tobytes()


def test_multiple_shooting_improves_a_first_beat(eagle_sim, first_beat):
    r = IpoptMultipleShooting(iterations=6, passes=1).optimize(first_beat)
    assert not r.failed and r.value < 0.2 * r.value_start
    assert (r.value, r.terms.tolist()) == (first_beat.objective(r.x)[0], first_beat.objective(r.x)[1].tolist())


def test_hybrid_anneals_then_polishes(first_beat, model):
    seed = numpy.random.SeedSequence([0, 0])
    hybrid = Hybrid(annealing=Annealing(workers=1), anneal_iterations=12, iterations=4, passes=1)
    r = hybrid.optimize(first_beat, seed=seed)
    annealed = Annealing(iterations=12, workers=1).optimize(first_beat, seed=numpy.random.SeedSequence([0, 0]))
    n = len(annealed.history)
    h = r.history
    assert h.values[:n].tobytes() == annealed.history.values.tobytes() and set(h.kinds[:n]) == {"value"}
    assert "gradient" in set(h.kinds[n:]) and numpy.all(numpy.diff(h.wall_times) >= 0)
    assert r.value <= annealed.value and r.value_start == annealed.value_start and r.optimizer == "hybrid"


def test_a_failing_ipopt_falls_back_to_annealing_and_says_so(eagle_sim):
    """An IPOPT that cannot run (an absent linear solver) fails; the loop anneals the beat and records why."""
    result = synthesis.synthesize(
        "eagle", "eagle-cruise", iterations=4, max_beats=1, simulator=eagle_sim, optimizer="ipopt",
        optimizer_options={"ipopt_options": {"linear_solver": "ma57"}, "passes": 1},
    )  # fmt: skip
    beat = result.beats[0]
    assert beat.optimizer == "anneal" and beat.optimizer_status.startswith("fell back to annealing: failed: Invalid_Option")
    assert len(beat.history_values) == 4


class _Stop(Exception):
    pass


def test_resume_gives_the_same_flight_with_ipopt(tmp_path, eagle_sim, model):
    """A run stopped after its first beat and resumed from the checkpoint flies the uninterrupted run's flight, bit for bit."""
    run = dict(iterations=4, seed=3, max_beats=2, simulator=eagle_sim, optimizer="ipopt", optimizer_options={"iterations": 3, "passes": 1})
    straight = synthesis.synthesize("eagle", "eagle-cruise", **run)

    def stop_at_second_beat(event, **info):
        if event == "beat_start" and info["index"] == 1:
            raise _Stop

    with pytest.raises(_Stop):
        synthesis.synthesize("eagle", "eagle-cruise", out=tmp_path, progress=stop_at_second_beat, **run)
    resumed = synthesis.synthesize("eagle", "eagle-cruise", out=tmp_path, resume=True, **run)
    assert [b.optimizer for b in resumed.beats] == ["ipopt", "ipopt"]
    assert resumed.trajectory.states.tobytes() == straight.trajectory.states.tobytes()
    for a, b in zip(resumed.beats, straight.beats):
        assert a.params.tobytes() == b.params.tobytes() and a.history_values.tobytes() == b.history_values.tobytes()
        assert list(a.history_kinds) == list(b.history_kinds) and a.gradient_evaluations == b.gradient_evaluations > 0


def test_compile_function_compiles_caches_and_agrees(tmp_path):
    from workbench.compiled import compile_function

    x = casadi.MX.sym("x", 3)
    f = casadi.Function("f", [x], [casadi.sin(x) * casadi.sumsqr(x), casadi.gradient(casadi.sumsqr(casadi.sin(x)), x)])
    built = compile_function(f, "test fn", "k", "compiled", cache_dir=tmp_path)
    again = compile_function(f, "test fn", "k", "compiled", cache_dir=tmp_path)
    assert built.mode == again.mode == "compiled" and not built.cache_hit and again.cache_hit and built.library == again.library
    value = numpy.array([0.3, -1.2, 2.0])
    for a, b in zip(built.function(value), f(value)):
        assert numpy.array_equal(numpy.asarray(a), numpy.asarray(b))
    assert compile_function(f, "test fn", mode="interpreted").function is f
