"""The figures and apps of lessons 08-10 (workbench.viz.synthesis): the objective's numbers, annealing, shipped flights.

The simulator is the interpreted evaluator (``mode="interpreted"``): the same
traced step as the compiled fast path, equal to the last bit, without a C
compile. Flights are synthesized here with a handful of iterations and saved
in the shipped format, so the tests do not depend on ``lessons/data``.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench import synthesis  # noqa: E402
from workbench.errors import ParameterError  # noqa: E402
from workbench.objective import TERMS, evaluate  # noqa: E402
from workbench.viz import flight  # noqa: E402
from workbench.viz import synthesis as vs  # noqa: E402

MODE = "interpreted"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def sim():
    return flight.flight_simulator("eagle", MODE)


@pytest.fixture(scope="module")
def problem(sim):
    return vs.beat_problem(sim, "eagle-cruise")


@pytest.fixture(scope="module")
def start(problem):
    traj = problem.simulate(problem.x_start)
    return traj, problem.evaluate(problem.x_start, traj)


@pytest.fixture(scope="module")
def flights_dir(tmp_path_factory, sim):
    """Two tiny flights in the shipped format (one directory each), plus a directory that is not a result."""
    root = tmp_path_factory.mktemp("flights")
    for name in ("eagle-cruise", "eagle-turn-left"):
        result = synthesis.synthesize("eagle", name, iterations=4, max_beats=2, simulator=sim)
        result.save(root / name, every=10, feather_forces_every=40, simulator=sim, history_terms=False, single=True)
    (root / "not-a-result").mkdir()
    return root


# --- one beat as the synthesis sets it up -------------------------------------------------------


def test_beat_problem_is_the_synthesis_first_beat(sim, problem):
    """The same start beat, bounds and E as the synthesis's first beat with zero iterations."""
    result = synthesis.synthesize("eagle", "eagle-cruise", iterations=0, max_beats=1, simulator=sim)
    value, terms = problem.objective(problem.x_start)
    assert value == pytest.approx(result.beats[0].value_start, rel=1e-9)
    assert value == pytest.approx(result.beats[0].value, rel=1e-9)
    i_T = problem.names.index("uT")
    period = 1.0 / sim.bird.reference.wingbeat_frequency
    lo, hi = synthesis.SynthesisSettings().duration_range
    assert problem.lower[i_T] == pytest.approx(lo * period)
    assert problem.upper[i_T] == pytest.approx(hi * period)
    assert terms.shape == (6,)


def test_vector_replaces_by_name_and_clips(problem):
    x = problem.vector(uT=10.0)
    assert x[problem.names.index("uT")] == problem.upper[problem.names.index("uT")]
    assert problem.vector(clip=False, uT=0.02)[problem.names.index("uT")] == 0.02
    with pytest.raises(ParameterError, match="u99"):
        problem.vector(u99=1.0)


def test_integrands_reproduce_the_terms(problem, start):
    """∫ b² / Δt is E_f; the rotation budget minus Δψ, ramped and squared, is E_w; the mask is the upstroke."""
    traj, ev = start
    d = vs.objective_integrands(traj, [problem.beat(problem.x_start)], [0.0], ev.start_angle)
    dt = np.diff(traj.times)
    assert float(d.backward_sq @ dt) / (traj.times[-1] - traj.times[0]) == pytest.approx(ev.terms.E_f, rel=1e-12)
    assert max(d.rotation_budget - ev.start_angle, 0.0) ** 2 == pytest.approx(ev.terms.E_w, rel=1e-12)
    assert 0.2 < d.upstroke.mean() < 0.8  # both strokes present
    assert np.all(d.masked_torque_sq[~d.upstroke] == 0) and np.any(d.masked_torque_sq[d.upstroke] > 0)


def test_weighted_terms_bars_are_the_weighted_terms(start):
    _, ev = start
    fig = vs.plot_weighted_terms(ev)
    bars = fig.axes[0].patches
    expected = [ev.weighted[k] for k in TERMS] + [ev.total]
    tops = [b.get_y() + b.get_height() for b in bars]
    np.testing.assert_allclose(tops, expected, rtol=1e-9)


def test_integrands_figure_draws_masked_torques(problem, start):
    traj, ev = start
    fig = vs.plot_objective_integrands(traj, problem.beat(problem.x_start), ev)
    ax_w, ax_u, ax_f = fig.axes[:3]
    (omega,) = [line for line in ax_w.lines if line.get_label() == "|ω| trunk"]
    np.testing.assert_allclose(omega.get_ydata(), np.linalg.norm(traj.angular_velocity, axis=1))
    (mean,) = [line for line in ax_f.lines if line.get_label() == "its mean = E_f"]
    assert mean.get_ydata()[0] == pytest.approx(ev.terms.E_f)
    (left,) = [line for line in ax_u.lines if line.get_label() == "τ² υ, forearm twist left"]
    shown = np.asarray(left.get_ydata(), float)
    assert np.isnan(shown).any() and np.nanmax(shown) > 0  # the downstroke left out, the upstroke drawn


def test_duration_sweep_measures_e_at_each_duration(problem):
    durations = [0.02, float(problem.x_start[problem.names.index("uT")])]
    fig = vs.plot_duration_sweep(problem, durations)
    assert fig.values[1] == pytest.approx(problem.objective(problem.x_start)[0], rel=1e-9)
    (line,) = [line for line in fig.axes[0].lines if line.get_label() == "E"]
    np.testing.assert_allclose(line.get_ydata(), fig.values)


# --- lesson 08's app -------------------------------------------------------------------------------


def test_objective_app_reweights_without_simulating(problem):
    app = vs.explore_objective("eagle", "eagle-cruise", mode=MODE)
    first = next(iter(app.controls))
    assert first == "w_p", "the browser test moves the first slider: it must be a weight (instant)"
    terms = app.evaluation.terms.as_array()
    traj = app.trajectory
    png = app.png
    app.controls["w_p"].value = 10 * app.controls["w_p"].value
    assert app.trajectory is traj, "a weight slider must not re-simulate"
    assert app.png != png
    heights = [b.get_y() + b.get_height() for b in app.figure.axes[0].patches]
    w = app.weights
    assert w[0] == pytest.approx(10 * 1000.0)
    np.testing.assert_allclose(heights[:6], terms * w, rtol=1e-9)
    assert heights[6] == pytest.approx(float(terms @ w))
    assert "E_p" in app.readout.value


def test_objective_app_beat_slider_resimulates(problem):
    app = vs.explore_objective("eagle", "eagle-cruise", mode=MODE)
    before = app.evaluation.total
    app.controls["uT"].value = float(problem.lower[problem.names.index("uT")])
    assert len(app.trajectory.times) - 1 == round(app.controls["uT"].value / 0.001)
    expected = problem.evaluate(problem.vector(uT=app.controls["uT"].value))
    assert app.evaluation.total == pytest.approx(expected.total, rel=1e-9)
    assert app.evaluation.total != pytest.approx(before)
    app.controls["w_f"].value = 1.0
    app.children[1].click()  # "Table 2 weights"
    assert app.controls["w_f"].value == pytest.approx(100.0)


# --- lesson 09's app --------------------------------------------------------------------------------


def test_annealing_app_plans_then_runs(problem, monkeypatch):
    monkeypatch.setenv("WORKBENCH_FAST", "1")
    app = vs.explore_annealing("eagle", "eagle-cruise", mode=MODE)
    assert list(app.controls)[0] == "temperature_scale"
    assert app.controls["iterations"].value == 30
    planned = [line for line in app.figure.axes[1].lines if line.get_label().startswith("planned")][0]
    T0 = planned.get_ydata()[0]
    assert T0 == pytest.approx(1e-3 * app.start_value, rel=1e-9)
    png = app.png
    app.controls["temperature_scale"].value = 1e-2
    assert planned.get_ydata()[0] == pytest.approx(1e-2 * app.start_value, rel=1e-9)
    assert app.png != png, "the first slider must change the figure"
    assert app.result is None
    app.controls["iterations"].value = 12
    result = app.anneal()
    assert len(result.history.values) == 12 and result.value <= result.value_start
    best = [line for line in app.figure.axes[0].lines if line.get_label() == "best E"][0]
    np.testing.assert_allclose(best.get_ydata(), result.history.best)
    start_ev, best_ev = app.evaluations
    assert best_ev.total == pytest.approx(result.value, rel=1e-9)
    assert start_ev.total == pytest.approx(result.value_start, rel=1e-9)
    assert "E " in app.readout.value and "accepted" in app.readout.value


# --- lesson 10 -----------------------------------------------------------------------------------------


def test_flights_are_listed_and_tabled(flights_dir):
    flights = vs.load_flights(flights_dir)
    assert list(flights) == ["eagle-cruise", "eagle-turn-left"]  # the stray directory is not a result
    table = vs.flights_table(flights)
    s = flights["eagle-cruise"][1]
    row = table.loc["eagle-cruise"]
    assert row["final deviation (m)"] == pytest.approx(s["final_deviation_m"])
    assert row["Pennycuick 1996 (Hz)"] == pytest.approx(s["reference"]["pennycuick_1996_hz"])
    assert row["frequency / Pennycuick"] == pytest.approx(s["cruise_wingbeat_frequency_hz"] / s["reference"]["pennycuick_1996_hz"])
    assert row["paper's optimization (min)"] == 218.0
    assert vs.load_flights(flights_dir / "missing") == {}


def test_behaviour_measures(flights_dir):
    flights = vs.load_flights(flights_dir)
    arrays, _ = flights["eagle-cruise"]
    times, feathers, bends = vs.feather_bends(arrays)
    assert bends.shape == (len(times), len(feathers)) and len(feathers) == 20  # 10 primaries per wing
    names = [str(n) for n in arrays["names"]]
    cols = [i for i, n in enumerate(names) if n.startswith("feather:primary_3_left.bend_")]
    np.testing.assert_allclose(bends[:, feathers.index("primary_3_left")], np.degrees(arrays["feather_states"][:, np.array(cols) - 42].sum(axis=1)), rtol=1e-5)
    angles = vs.stroke_angles(arrays)
    assert set(angles) == {"shoulder_sweep_left", "elbow_bend_left", "wrist_bend_left"}
    assert all(np.isfinite(v).all() for v in angles.values())
    assert np.all(vs.beat_asymmetry(arrays) == 0)  # a planar flight: symmetric beats
    turned = arrays["beat_params"].copy()
    turned[1, 10 + 3] += 0.25  # u2_u of the right wing (the left wing's block comes first)
    np.testing.assert_allclose(vs.beat_asymmetry({"beat_params": turned}), [0.0, 0.25])
    assert np.abs(vs.bank_angle(arrays)).max() < 1e-3
    t, drag = vs.drag_along_motion(arrays)
    assert t.shape == drag.shape == (len(arrays["aero_force"]),)


def test_flight_segment_cuts_one_beat(flights_dir):
    arrays, _ = vs.load_flights(flights_dir)["eagle-cruise"]
    traj = synthesis.flight_trajectory(arrays)
    a, b = arrays["beat_starts"][0], arrays["beat_starts"][1]
    seg = vs.flight_segment(traj, a, b)
    assert seg.times[0] <= a + 1e-9 and seg.times[-1] >= b - 0.011
    assert len(seg.aero_force) == len(seg.times) - 1


def test_flights_app_beat_slider_moves_only_the_marks(flights_dir):
    app = vs.explore_flights(flights_dir)
    assert list(app.controls) == ["beat", "flight"]
    assert app.controls["flight"].options == ("eagle-cruise", "eagle-turn-left")
    data = app.panel.data
    png = app.png
    app.controls["beat"].value = 1
    assert app.png != png
    assert app.panel.marks[0].get_xdata()[0] == pytest.approx(data.beat_starts[1])
    accepted = data.history_accepted[1].astype(bool)
    np.testing.assert_allclose(app.panel.accepted.get_ydata(), data.history_values[1][accepted])
    ranges = [ax.get_ylim() for ax in app.figure.axes]
    app.controls["beat"].value = 0
    assert [ax.get_ylim() for ax in app.figure.axes] == ranges, "the beat slider keeps every axis range (blitting)"
    app.controls["flight"].value = "eagle-turn-left"
    assert app.panel.data.scenario == "eagle-turn-left" and app.controls["beat"].value == 0
    assert "eagle-turn-left" in app.readout.value


def test_flights_app_without_results_says_where_they_come_from(tmp_path):
    with pytest.raises(ParameterError, match="make_flight_results"):
        vs.explore_flights(tmp_path)


def test_evaluate_matches_objective_module(problem, start):
    traj, ev = start
    again = evaluate(traj, problem.path, problem.bird.weights, problem.bird.mass, [problem.beat(problem.x_start)], [0.0], window=problem.window)
    assert again.total == pytest.approx(ev.total, rel=1e-12)


def test_frequency_steps_draw_the_last_beat(flights_dir):
    """Lesson 10: the step line holds every beat's frequency over its own stretch, the last one to the flight's end."""
    run = vs.load_flights(flights_dir)["eagle-cruise"]
    d = vs.flight_data(run)
    edges, frequencies = vs.beat_frequency_steps(run)
    assert len(edges) == len(frequencies) + 1 == len(d.beat_starts) + 1
    np.testing.assert_allclose(edges[:-1], d.beat_starts)
    np.testing.assert_allclose(frequencies, 1.0 / d.beat_durations)
    assert edges[-1] == pytest.approx(d.times[-1]) and edges[-1] > edges[-2]
    fig = vs.plot_flight_speed(run)
    twin = fig.axes[-1]
    (steps,) = [p for p in twin.patches if p.get_label() == "wingbeat frequency"]
    drawn = steps.get_path().vertices  # the line ends with the last beat's tread, from its start to the flight's end
    drawn = drawn[np.r_[True, np.any(np.diff(drawn, axis=0) != 0, axis=1)]]  # without repeated vertices
    np.testing.assert_allclose(drawn[-2:], [[edges[-2], frequencies[-1]], [edges[-1], frequencies[-1]]])
