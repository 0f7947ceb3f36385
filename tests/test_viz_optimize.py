"""The figures and apps of lesson 11 (workbench.viz.optimize): slices, smoothing, gradients, optimizers, shooting, the trim beat.

The simulator and the gradient model run on CasADi's interpreter
(``mode="interpreted"``): the same traced graph as the compiled fast path,
without a C compile. The shipped runs and trim beat of ``lessons/data/optimizers``
are checked for what the lesson relies on.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from pathlib import Path  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench.errors import ParameterError  # noqa: E402
from workbench.objective import TERMS  # noqa: E402
from workbench.optimize import OPTIMIZERS  # noqa: E402
from workbench.viz import flight  # noqa: E402
from workbench.viz import optimize as vo  # noqa: E402
from workbench.viz import synthesis as vs  # noqa: E402

MODE = "interpreted"
DATA = Path(__file__).resolve().parents[1] / "lessons" / "data" / "optimizers"
RUNS = DATA / "eagle-cruise-first-beat.json"
TRIM = DATA / "eagle-trim.npz"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def problem():
    return vs.beat_problem(flight.flight_simulator("eagle", MODE), "eagle-cruise")


@pytest.fixture(scope="module")
def slices(problem):
    return vo.beat_slices(problem, ("uT", "u1_d"), points=4, grid=2, sharpness=(5.0, 100.0))


@pytest.fixture(scope="module")
def shipped():
    return vo.load_runs(RUNS)


# --- slices ----------------------------------------------------------------------------------


def test_slices_hold_the_start_beat_and_judge_it_like_annealing(problem, slices):
    E_start = problem.objective(problem.x_start)[0]
    assert slices.names == ("uT", "u1_d") and slices.value_start == E_start
    for axis, values, x0 in zip(slices.axes, slices.lines, slices.start):
        assert axis.size == 5 and np.any(axis == x0), "4 points across the bounds plus the start beat's value"
        assert values.exact.shape == (5, len(TERMS)) and values.smooth.shape == (2, 5, len(TERMS))
        i = int(np.flatnonzero(axis == x0)[0])
        assert values.total()[i] == pytest.approx(E_start, rel=1e-12)
    assert slices.grid.exact.shape == (2, 2, len(TERMS)) and slices.grid.smooth.shape == (2, 2, 2, len(TERMS))
    i_T = problem.names.index("uT")
    assert slices.axes_2d[0][[0, -1]].tolist() == [problem.lower[i_T], problem.upper[i_T]]


def test_the_smooth_slices_approach_the_exact_one_as_the_sharpness_grows(slices):
    exact = slices.lines[0].total()
    gap = [np.max(np.abs(slices.lines[0].total(j) - exact) / exact) for j in range(len(slices.sharpness))]
    assert gap[1] < gap[0] and gap[1] < 0.01, f"relative gaps at sharpness {slices.sharpness}: {gap}"
    assert slices.lines[0].total(0, "E_p") == pytest.approx(slices.lines[0].total(term="E_p")), "E_p has no smoothed operation"


def test_slices_reject_bad_parameters(problem):
    with pytest.raises(ParameterError, match="names"):
        vo.beat_slices(problem, ("uT", "uT"))
    with pytest.raises(ParameterError, match="names"):
        vo.beat_slices(problem, ("uT", "wingspan"))
    with pytest.raises(ParameterError, match="names"):
        vo.beat_slices(problem, ("uT", "u7"))  # a symmetric beat's tail is pinned straight: nothing to slice
    assert "u7" not in vo.free_parameters(problem) and "u8" in vo.free_parameters(problem)
    with pytest.raises(ParameterError, match="grid"):
        vo.beat_slices(problem, grid=1)


def test_the_sharpness_slider_redraws_only_the_smooth_curves(problem, slices):
    app = vo.explore_slices(problem, slices)
    smooth_line = app.figure.axes[0].lines[1]
    before = np.array(smooth_line.get_ydata(), dtype=float)
    draws = app.blitter.full_draws
    assert app.controls["sharpness"].value == 0, "the sharpness nearest IPOPT's 20 first"
    app.controls["sharpness"].value = 1
    assert app.blitter.full_draws == draws, "a sharpness change keeps every axis range: blit only"
    assert not np.allclose(np.array(smooth_line.get_ydata(), dtype=float), before)
    assert "sharpness 100" in app.readout.value and app.status.value == ""
    app.controls["show"].value = "E_w"
    assert app.blitter.full_draws == draws + 1, "another quantity: new ranges, one full redraw"
    assert "w_w E_w" in app.figure.axes[0].get_ylabel()


# --- where the exact terms mislead a gradient ----------------------------------------------------


def test_smoothing_app_shows_the_exact_and_smooth_derivatives(problem):
    app = vo.explore_smoothing(problem)
    curves = app.curves
    r, dr, rs, drs = curves["ramp"]
    x = app.ramp_x
    assert np.all(dr[x < 0] == 0.0) and np.all(dr[x > 0] == 1.0), "the ramp has no slope below its kink, slope 1 above"
    k = 20.0
    assert np.all((rs >= r) & (rs <= r + np.log(2.0) / k + 1e-12)) and np.all((drs > 0) & (drs <= 1)) and np.all(np.diff(drs) >= 0)
    peak, grad_peak, mean, grad_mean = curves["max"]
    assert grad_peak.max() == 1.0 and np.count_nonzero(grad_peak) == 1, "the exact max puts all its gradient on the peak sample"
    assert mean < peak and np.count_nonzero(grad_mean > 1e-3 * grad_mean.max()) > 1
    up, dup, _, dup_smooth = curves["upstroke"]
    assert set(np.unique(up)) == {0.0, 1.0} and np.all(dup == 0.0), "the exact indicator is a step with no derivative"
    assert np.any(dup_smooth != 0.0)
    draws = app.blitter.full_draws
    app.controls["sharpness"].value = 200.0
    assert app.blitter.full_draws == draws, "the slider only blits"
    assert app.curves["max"][2] > mean, "a sharper power mean is closer to the max"


def test_beat_gradients_agree_with_finite_differences_except_where_the_judge_is_a_staircase(problem):
    g = vo.beat_gradients(problem, mode=MODE, zoom_points=5)
    assert g.value == pytest.approx(g.value_model, rel=1e-9), "the model's exact E is the judge's at the start"
    others = [i for i, n in enumerate(g.names) if n != "uT"]  # u7 too: pinned in a symmetric beat, stepped in Table 1's range
    rel = np.abs(g.exact[others] - g.finite[others]) / np.maximum(np.abs(g.finite[others]), 1.0)
    assert rel.max() < 1e-3, dict(zip([g.names[i] for i in others], rel))
    i_T = g.names.index("uT")
    assert abs(g.exact[i_T] - g.finite[i_T]) > 0.1 * abs(g.exact[i_T]), "the judge's u_T derivative sees a tread of its staircase"
    assert np.ptp(np.diff(g.durations_judge)) > np.ptp(np.diff(g.durations_model)), "the judge's E in u_T jumps, the model's does not"
    fig = vo.plot_beat_gradients(g)
    assert len(fig.axes) == 2


# --- annealing against IPOPT -----------------------------------------------------------------------


def test_shipped_runs_are_every_optimizer_from_this_problems_start(problem, shipped):
    assert set(shipped.results) == set(OPTIMIZERS)
    np.testing.assert_array_equal(shipped.x_start, problem.x_start)
    np.testing.assert_array_equal(shipped.lower, problem.lower)
    np.testing.assert_array_equal(shipped.upper, problem.upper)
    assert shipped.settings["iterations"] == 1000 and shipped.settings["mode"] == "auto"
    for name, r in shipped.results.items():
        assert r.value <= r.value_start and np.all((r.x >= shipped.lower) & (r.x <= shipped.upper)), name
        assert len(r.history.values) == len(r.history.wall_times) and np.all(np.diff(r.history.wall_times) >= 0), name
    assert len(shipped.results["anneal"].history.extras["accepted"]) == 1000


def test_shipped_runs_start_at_the_current_exact_E(problem, shipped):
    E = problem.objective(problem.x_start)[0]
    assert shipped.value_start == pytest.approx(E, rel=1e-9), (
        "the objective changed since the shipped runs were made: run python scripts/make_lesson11_data.py optimizers"
    )


def test_runs_round_trip_through_json(problem, tmp_path):
    runs = vo.run_optimizers(problem, ["anneal"], iterations=4, workers=1, mode=MODE)
    r = runs.results["anneal"]
    assert runs.setup_seconds == {"anneal": 0.0} and len(r.history) == 4
    loaded = vo.load_runs(vo.save_runs(runs, tmp_path / "runs.json", note="a test"))
    back = loaded.results["anneal"]
    assert loaded.note == "a test" and loaded.names == runs.names
    np.testing.assert_array_equal(back.x, r.x)
    np.testing.assert_array_equal(back.history.values, r.history.values)
    np.testing.assert_array_equal(back.history.extras["accepted"], r.history.extras["accepted"])
    assert back.value == r.value and back.status == r.status and list(back.history.kinds) == list(r.history.kinds)


def test_bad_runs_and_files_are_refused(problem, tmp_path):
    with pytest.raises(ParameterError, match="optimizers"):
        vo.run_optimizers(problem, ["simplex"])
    bad = tmp_path / "bad.json"
    bad.write_text('{"format_version": 99}')
    with pytest.raises(ParameterError, match="format_version"):
        vo.load_runs(bad)
    with pytest.raises(ParameterError, match="path"):
        vo.load_runs(tmp_path / "missing.json")


def test_traces_and_table_of_the_shipped_runs(shipped):
    table = vo.runs_table(shipped)
    assert list(table.index) == list(shipped.results) and (table["E (exact)"] <= table["E of the start"]).all()
    for name, r in shipped.results.items():  # the history's length and the calls made are different counts (speculative, skipped)
        assert table.loc[name, "candidates judged"] == len(r.history) and table.loc[name, "simulations"] == r.evaluations
    assert table.loc["anneal", "simulations"] != table.loc["anneal", "candidates judged"]
    fig = vo.plot_optimizer_traces(shipped)
    assert len(fig.axes) == 2
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == list(shipped.results), "one legend entry per optimizer"


def test_optimizers_app_runs_from_the_same_start(problem, shipped):
    app = vo.explore_optimizers(problem, shipped, iterations=10, mode=MODE)
    assert "shipped runs" in app.readout.value
    app.controls["ipopt"].value = False
    runs = app.run()
    assert list(runs.results) == ["anneal"] and len(runs.results["anneal"].history) == 10
    assert runs.results["anneal"].value_start == pytest.approx(problem.objective(problem.x_start)[0])
    assert "this run" in app.readout.value and app.png


# --- single against multiple shooting ---------------------------------------------------------------


def test_single_and_multiple_shooting_find_the_same_swing_up():
    single, multiple = vo.swing_up(1), vo.swing_up(8)
    assert single.converged and multiple.converged
    assert multiple.objective[-1] == pytest.approx(single.objective[-1], rel=1e-6)
    assert single.defects[-1] < 1e-8 and multiple.defects[-1] < 1e-8
    assert multiple.defects[0] > 0.1, "the straight-line knots do not obey the dynamics: the defects start open"
    assert multiple.iterations < single.iterations
    pieces = multiple.pieces(0)
    assert len(pieces) == 8 and pieces[0][1][0] == 0.0
    assert len(single.pieces(single.iterations)) == 1
    end = single.pieces(single.iterations)[0]
    assert end[1][-1] == pytest.approx(np.pi, abs=1e-6) and end[2][-1] == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ParameterError, match="segments"):
        vo.swing_up(7)


def test_shooting_app_steps_through_the_iterates():
    app = vo.explore_shooting()
    draws = app.blitter.full_draws
    app.controls["iteration"].value = 3
    assert app.blitter.full_draws == draws and "iterate 3" in app.readout.value
    single, multiple = app.runs
    assert multiple.segments == 8 and single.segments == 1
    app.controls["segments"].value = 4
    assert app.runs[1].segments == 4 and app.controls["iteration"].value == 0


# --- the trim beat -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def trim():
    return vo.load_trim(TRIM)


@pytest.fixture(scope="module")
def cruise():
    from workbench.results import as_flight

    return as_flight(DATA.parent / "flights" / "eagle-cruise")


def _beat_of(summary):
    from workbench.wingbeat import WingbeatParams

    names = WingbeatParams.names(symmetric=True)
    return WingbeatParams.from_vector(np.array([summary["beat"][n] for n in names]), symmetric=True)


def test_shipped_trim_beat_against_the_annealed_one(trim):
    assert len(trim.trajectories) == 2 and set(trim.durations) == set(trim.trajectories)
    for label, traj in trim.trajectories.items():
        assert traj.states.shape[1] == len(traj.names) and len(traj.times) > 10, label
    assert trim.summary["bird"] == "eagle" and trim.comparison["bird"] == "eagle"
    rows = trim.table()
    assert rows[0][0] == "frequency (Hz)" and all(np.isfinite(r[1]) for r in rows if "synthesis judged" not in r[0])
    assert "trim" in trim.text() and trim.summary["ipopt_status"] in trim.text()
    assert "make_lesson11_data.py" in trim.note
    assert len(vo.plot_trim_comparison(trim).axes) == 8
    animation = vo.animate_beats(flight.flight_simulator("eagle", MODE), trim.trajectories, frames=2, durations=trim.durations)
    assert "<img" in animation.to_jshtml() or "data:image" in animation.to_jshtml()


def test_shipped_trim_beat_is_a_converged_periodic_level_beat(trim):
    s = trim.summary
    assert s["ipopt_status"] == "Solve_Succeeded" and s["success"], "the lesson presents a converged trim beat"
    assert s["objective"] == "torque" and s["speed_m_per_s"] == pytest.approx(11.9)  # the eagle file's cruise speed
    assert s["periodicity_defect"] < 1e-6 and s["continuity_defect"] < 1e-6
    traj, duration = next(iter(trim.trajectories.values())), next(iter(trim.durations.values()))
    assert duration == pytest.approx(s["duration_s"], rel=1e-12) == pytest.approx(s["beat"]["uT"], rel=1e-12)
    assert traj.times[0] == 0.0 and traj.times[-1] == pytest.approx(duration, rel=1e-12)
    # The saved beat, flown interval after interval from its start, ends where it began, moved by one beat's travel.
    shift = np.zeros(len(traj.names))
    shift[traj.names.index("trunk_x")] = s["speed_m_per_s"] * duration
    assert np.abs(traj.states[-1] - traj.states[0] - shift).max() < 1e-6
    assert s["lift_to_weight"] == pytest.approx(1.0, abs=1e-3)
    # At the bird's own 1 ms step instead of u_T / steps it still carries its weight: no flight on integration error.
    assert s["bird_step_lift_to_weight"] == pytest.approx(1.0, abs=0.05) and s["bird_step_drift_m"] < 0.02
    values, times = trim.history
    assert len(values) == s["iterations"] + 1 and np.all(np.diff(times) >= 0)
    assert values[-1] == pytest.approx(s["objective_value"], rel=1e-6)


def test_shipped_annealed_beat_is_a_whole_beat_of_the_cruise_flight(trim, cruise):
    c = trim.comparison
    index = c["annealed_beat"]
    start, duration = float(cruise.beat_starts[index]), float(cruise.beat_durations[index])
    assert start + duration <= cruise.times[-1] + 1e-9, "the annealed beat was flown to its end"
    label = list(trim.trajectories)[1]
    traj = trim.trajectories[label]
    assert label.endswith(f"beat {index}") and trim.durations[label] == pytest.approx(duration, rel=1e-12)
    assert c["annealed"]["frequency_hz"] == pytest.approx(1.0 / duration, rel=1e-12)
    sample = float(np.diff(cruise.times).max())
    assert -sample < traj.times[0] <= 0.0 and duration <= traj.times[-1] < duration + sample
    first = int(np.argmin(np.abs(cruise.times - (start + traj.times[0]))))
    np.testing.assert_array_equal(traj.states[0], cruise.states[first])
    # Of the beats flown to their end, the one nearest the flight's cruise frequency.
    complete = [i for i in range(len(cruise.beat_durations)) if cruise.beat_starts[i] + cruise.beat_durations[i] <= cruise.times[-1] + 1e-9]
    nearest = min(complete, key=lambda i: abs(1.0 / cruise.beat_durations[i] - c["flight_cruise_frequency_hz"]))
    assert index == nearest
    assert c["annealed"]["in_flight"]["E"] == pytest.approx(cruise.summary["per_beat"][index]["E"])


def test_shipped_trim_numbers_are_the_current_exact_E_of_both_beats(problem, trim, cruise):
    c = trim.comparison
    E_trim = problem.objective(_beat_of(trim.summary))[0]
    E_annealed = problem.objective(cruise.beats()[c["annealed_beat"]])[0]
    message = "the objective or the simulator changed since the trim beat was made: run python scripts/make_lesson11_data.py trim"
    assert c["trim"]["first_beat"]["E"] == pytest.approx(E_trim, rel=1e-9) == pytest.approx(trim.summary["E"], rel=1e-9), message
    assert c["annealed"]["first_beat"]["E"] == pytest.approx(E_annealed, rel=1e-9), message
    assert c["pennycuick_1996_hz"] == pytest.approx(2.86, abs=0.005)  # Pennycuick 1996 for the eagle file's m, b, S (README)


def test_trim_table_and_weighted_terms_read_the_comparison(trim):
    from workbench.simulate import build

    c, s = trim.comparison, trim.summary
    rows = {name: (t, a) for name, t, a in trim.table()}
    assert rows["frequency (Hz)"] == (c["trim"]["frequency_hz"], c["annealed"]["frequency_hz"])
    assert rows["frequency (Hz)"][0] == pytest.approx(s["frequency_hz"]) == pytest.approx(1.0 / s["duration_s"])
    assert rows["mean positive joint power (W/kg), in its own flight"] == (s["power_w_per_kg"], c["annealed"]["in_flight"]["power_w_per_kg"])
    assert rows["lift / weight, in its own flight"][0] == s["lift_to_weight"]
    assert rows["lift / weight, held level in the stream"] == (c["trim"]["tethered_lift_to_weight"], c["annealed"]["tethered_lift_to_weight"])
    assert np.isnan(rows["E where the synthesis judged it"][0])
    weights = build("eagle", mode="numpy").bird.weights
    terms = trim.weighted_terms(weights)
    assert list(terms["trim"]) == list(TERMS) and terms["trim"]["E_f"] == pytest.approx(weights.w_f * c["trim"]["first_beat"]["E_f"])
    for side in ("trim", "annealed"):
        assert sum(terms[side].values()) == pytest.approx(c[side]["first_beat"]["E"], rel=1e-9), side


def test_what_lesson_11_says_about_the_trim_beat(trim, cruise):
    """Section 5's "what the numbers say" reads these off the data: a regenerated file that changes one must change the text."""
    from workbench.simulate import build

    c, s = trim.comparison, trim.summary
    t, a = c["trim"], c["annealed"]
    assert s["bird_step_drift_m"] < 0.01, "ends millimetres from the periodic beat's end"
    assert t["frequency_hz"] > a["frequency_hz"] > c["pennycuick_1996_hz"], "both beat faster than Pennycuick's eagle, the trim beat fastest"
    assert t["first_beat"]["power_w_per_kg"] < a["first_beat"]["power_w_per_kg"], "a fraction of the power as the first beat"
    assert a["in_flight"]["power_w_per_kg"] > 2.0 * s["power_w_per_kg"], "the annealed beat: more than twice the trim's power in its flight"
    limits = build("eagle", mode="numpy").bird.limits
    traj = next(iter(trim.trajectories.values()))
    sweep, elbow, dihedral = (np.degrees(traj[n]) for n in ("shoulder_sweep_left", "elbow_bend_left", "shoulder_dihedral_left"))
    assert np.ptp(dihedral) > 30.0 and np.ptp(sweep) < 2.0 and np.ptp(elbow) < 2.0, "it flaps, the sweep and the elbow held"
    assert sweep.min() > np.degrees(limits.shoulder_sweep[1]) - 1.0, "swept forward (positive sweep, skeleton.py) to the limit"
    assert elbow.max() < np.degrees(limits.elbow_bend[0]) + 1.0, "the elbow bent to its limit"
    annealed = cruise.beats()[c["annealed_beat"]].to_vector(symmetric=True)
    default = build("eagle", mode="numpy").bird.default_wingbeat().to_vector(symmetric=True)
    assert s["beat"]["u1_u"] < s["beat"]["u1_d"] and annealed[1] > annealed[0] and default[1] > default[0], "u1_u < u1_d for the trim beat alone"
    terms = trim.weighted_terms(build("eagle", mode="numpy").bird.weights)
    E_trim, E_annealed = sum(terms["trim"].values()), sum(terms["annealed"].values())
    assert E_trim > 100 * E_annealed, "by annealing's measure the trim beat is over a hundred times worse"
    assert terms["trim"]["E_f"] > 0.99 * E_trim and terms["annealed"]["E_f"] < 0.2 * E_annealed, "almost all of that the feather term"
    rest = {k: v for k, v in terms["trim"].items() if k != "E_f"}
    assert max(rest, key=rest.get) == "E_r" and rest["E_r"] > 0.5 * sum(rest.values()), "the rest mostly E_r"
    # Question 10: held level, a beat lifts less than its weight; free, it carries it (both beats since the u7 fix)
    assert t["tethered_lift_to_weight"] < 0.9 and abs(t["periodic"]["lift_to_weight"] - 1.0) < 0.01, "the trim beat: tethered below its weight, free all of it"
    assert a["tethered_lift_to_weight"] < 1.0 < a["in_flight"]["lift_to_weight"], "the annealed beat: the same"


def test_trim_figure_draws_the_shipped_numbers(trim):
    c = trim.comparison
    fig = vo.plot_trim_comparison(trim)
    frequency, power, lift, E = fig.axes[:4]
    assert [p.get_height() for p in frequency.patches] == pytest.approx([c["trim"]["frequency_hz"], c["annealed"]["frequency_hz"]])
    levels = sorted(line.get_ydata()[0] for line in frequency.lines)
    assert levels == pytest.approx(sorted([c["pennycuick_1996_hz"], c["reference_frequency_hz"]]))
    trim_power = [c["trim"]["periodic"]["power_w_per_kg"], c["trim"]["first_beat"]["power_w_per_kg"]]
    assert [p.get_height() for p in power.patches][:2] == pytest.approx(trim_power)
    assert [p.get_height() for p in E.patches] == pytest.approx([c["trim"]["first_beat"]["E"], c["annealed"]["first_beat"]["E"]])
    # The joints over the beat, in degrees of the saved states against the fraction of each beat's own duration
    # (from mid-upstroke, 0, to its end, 1; the annealed beat's samples reach a little past both).
    dihedral = fig.axes[4]
    assert len(dihedral.lines) == 2
    for line, (label, traj) in zip(dihedral.lines, trim.trajectories.items()):
        x, y = line.get_data()
        np.testing.assert_allclose(x, traj.times / trim.durations[label], err_msg=label)
        assert x[0] <= 1e-12 and x[-1] >= 1.0 - 1e-12 and np.all(np.diff(x) > 0), label
        np.testing.assert_allclose(y, np.degrees(traj["shoulder_dihedral_left"]))


def test_load_trim_refuses_other_files(tmp_path):
    bad = tmp_path / "trim.npz"
    np.savez(bad, format_version=np.array(7))
    with pytest.raises(ParameterError, match="format_version"):
        vo.load_trim(bad)
    with pytest.raises(ParameterError, match="path"):
        vo.load_trim(tmp_path / "missing.npz")


def test_animate_beats_refuses_a_beat_without_its_duration(trim):
    sim = flight.flight_simulator("eagle", MODE)
    first = next(iter(trim.trajectories))
    with pytest.raises(ParameterError, match="durations"):
        vo.animate_beats(sim, trim.trajectories, frames=2, durations={first: 0.2})
    with pytest.raises(ParameterError, match="durations"):
        vo.animate_beats(sim, trim.trajectories, frames=2, durations={label: -1.0 for label in trim.trajectories})
