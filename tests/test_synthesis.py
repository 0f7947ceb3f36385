"""The §6 loop: timing of restarts, results files, determinism, checkpoints and resuming after kill -9."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from workbench import synthesis
from workbench.birds import load_bird
from workbench.path import load_scenario, quaternion_to_matrix
from workbench.simulate import build, schedule_parameters

ITER = 8  # a few annealing iterations per beat: the loop's logic, not the optimum


@pytest.fixture(scope="module")
def eagle_sim():
    return build(load_bird("eagle"))


@pytest.fixture(scope="module")
def short_run(eagle_sim):
    return synthesis.synthesize("eagle", "eagle-cruise", iterations=ITER, seed=4, max_beats=3, simulator=eagle_sim)


def test_beats_restart_inside_the_blend_window(short_run):
    """Beat k starts at T_k = T_{k-1} + u_T; its simulation restarts at T_k - tb, tb a quarter of the previous beat (§4.3)."""
    beats = short_run.beats
    assert len(beats) == 3 and short_run.status == "max_beats"
    assert beats[0].start == 0.0 and beats[0].restart == 0.0
    for prev, b in zip(beats, beats[1:]):
        assert b.start == pytest.approx(prev.start + prev.duration)
        assert b.restart == pytest.approx(b.start - 0.25 * prev.duration, abs=short_run.reference["time_step_s"])
    t = short_run.trajectory.times
    dt = short_run.reference["time_step_s"]
    np.testing.assert_allclose(np.diff(t), dt, rtol=1e-6)  # one continuous rollout, no gaps or repeats
    period = 1.0 / load_bird("eagle").reference.wingbeat_frequency
    for b in beats:
        assert 0.5 * period - 1e-12 <= b.duration <= 1.5 * period + 1e-12


def test_the_committed_flight_is_the_simulation_of_the_chosen_beats(short_run, eagle_sim):
    """Re-simulating each committed stretch from its restart state with the chosen beats gives the same states."""
    traj, beats = short_run.trajectory, short_run.beats
    for i, b in enumerate(beats[1:], start=1):
        prev = beats[i - 1]
        k0 = int(np.argmin(np.abs(traj.times - b.restart)))
        p = schedule_parameters(prev.beat, b.beat, prev.start, b.start)
        again = eagle_sim.rollout(p, traj.states[k0], traj.times[k0], 0.05)
        n = len(again.times)
        np.testing.assert_array_equal(again.states, traj.states[k0 : k0 + n])


def test_each_beat_keeps_the_best_candidate_and_improves_on_its_start(short_run):
    """The chosen beat is the best of the start and every candidate, its E is its terms' weighted sum,
    and with this seed annealing found a better beat than the start each time (a real improvement)."""
    from workbench.objective import ObjectiveTerms, weighted_sum

    weights = load_bird("eagle").weights
    for b in short_run.beats:
        assert b.history_values.shape == (ITER,) and b.history_terms.shape == (ITER, 6)
        assert np.isfinite(b.value)
        best = int(np.argmin(b.history_values))
        assert b.value == min(b.value_start, b.history_values[best])
        assert b.value < b.value_start  # measured: 1640 < 2288, 18549 < 19959, 37313 < 38248
        np.testing.assert_array_equal(b.terms, b.history_terms[best])
        assert b.value == pytest.approx(weighted_sum(ObjectiveTerms(*b.terms), weights), rel=1e-12)
        np.testing.assert_array_equal(b.history_values, [weighted_sum(ObjectiveTerms(*t), weights) for t in b.history_terms])


def test_results_files_round_trip(short_run, tmp_path):
    npz, js = short_run.save(tmp_path, every=5)
    arrays, summary = synthesis.load_result(tmp_path)
    assert summary["format_version"] == synthesis.FORMAT_VERSION == int(arrays["format_version"])
    assert summary["bird"] == "eagle" and summary["scenario"] == "eagle-cruise" and summary["beats"] == 3
    assert len(summary["per_beat"]) == 3
    for key in ("final_deviation_m", "rms_speed_error_m_per_s", "cruise_wingbeat_frequency_hz", "wall_time_s"):
        assert np.isfinite(summary[key])
    assert summary["reference"]["pennycuick_1996_hz"] == pytest.approx(2.86, abs=0.01)
    n = len(arrays["times"])
    assert arrays["states"].shape[0] == n and arrays["targets"].shape == (n, 15)
    assert np.all(np.isfinite(arrays["targets"]))
    assert arrays["joint_torques"].shape[1] == 14 and arrays["beat_params"].shape == (3, 27)
    assert arrays["history_values"].shape == (3, ITER) and arrays["history_terms"].shape == (3, ITER, 6)
    np.testing.assert_array_equal(arrays["beat_terms"][1], short_run.beats[1].terms)
    json.loads(js.read_text())  # valid JSON
    (tmp_path / "summary.json").write_text(json.dumps({**summary, "format_version": 99}))
    with pytest.raises(synthesis.ParameterError, match="format_version"):
        synthesis.load_result(tmp_path)


def test_feather_forces_in_results(short_run, eagle_sim, tmp_path):
    short_run.save(tmp_path, every=10, feather_forces_every=100, simulator=eagle_sim)
    arrays, _ = synthesis.load_result(tmp_path)
    F = len(eagle_sim.feathers.feather_names)
    assert arrays["feather_lift"].shape[1:] == (F, 3) and arrays["feather_drag"].shape == arrays["feather_lift"].shape
    assert len(arrays["feather_force_times"]) == arrays["feather_lift"].shape[0]


def test_same_seed_same_flight_other_seed_another(short_run, eagle_sim):
    again = synthesis.synthesize("eagle", "eagle-cruise", iterations=ITER, seed=4, max_beats=3, simulator=eagle_sim, workers=1)
    assert again.trajectory.states.tobytes() == short_run.trajectory.states.tobytes()  # workers do not change it either
    other = synthesis.synthesize("eagle", "eagle-cruise", iterations=ITER, seed=5, max_beats=1, simulator=eagle_sim)
    assert not np.array_equal(other.beats[0].params, short_run.beats[0].params)


def test_progress_hands_out_each_beats_problem_and_it_replays_the_beat(short_run, eagle_sim):
    """The ``beat_start`` event carries the BeatProblem the beat is chosen on: optimizing it again gives the run's beat, bit for bit."""
    problems = []
    synthesis.synthesize(
        "eagle", "eagle-cruise", iterations=ITER, seed=4, max_beats=3, simulator=eagle_sim,
        progress=lambda event, **info: problems.append(info["problem"]) if event == "beat_start" else None,
    )  # fmt: skip
    assert [type(p) for p in problems] == [synthesis.BeatProblem] * 3
    settings = synthesis.SynthesisSettings(iterations=ITER, seed=4)
    for k, (problem, record) in enumerate(zip(problems, short_run.beats)):
        again = settings.make_optimizer().optimize(problem, seed=np.random.SeedSequence([4, k]))
        assert problem.beat(again.x).to_vector().tobytes() == record.params.tobytes() and again.value == record.value
        assert problem.T == record.start and problem.t_s == record.restart
    # each problem starts where the previous beat's commit ended (projected onto symmetric flight: rounding apart, the same)
    for before, after, record in zip(problems, problems[1:], short_run.beats):
        np.testing.assert_allclose(after.x0, before.commit(record.beat).states[-1], rtol=1e-12, atol=1e-12)
        assert after.prev == record.beat


CHILD = textwrap.dedent(
    """
    import sys, time
    from workbench import synthesis
    def slow(event, **info):  # slows the run down so the parent can kill it mid-beat; changes nothing else
        if event == "iteration":
            time.sleep(0.02)
    synthesis.synthesize("eagle", "eagle-cruise", iterations={iterations}, seed=11, max_beats={beats}, out=sys.argv[1], progress=slow)
    """
)


def _beats_in_checkpoint(path: Path) -> int:
    try:
        with np.load(path) as d:
            return int(d["n_beats"])
    except Exception:  # noqa: BLE001 - not there yet
        return -1


def test_resume_after_kill_minus_9_gives_the_uninterrupted_result(tmp_path, eagle_sim):
    beats = 4
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(iterations=ITER, beats=beats), str(tmp_path)], start_new_session=True)
    checkpoint = tmp_path / "checkpoint.npz"
    deadline = time.monotonic() + 240
    try:
        while _beats_in_checkpoint(checkpoint) < 2:
            assert child.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no checkpoint with two beats in time"
            time.sleep(0.05)
        os.killpg(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    done = _beats_in_checkpoint(checkpoint)
    assert 2 <= done < beats
    resumed = synthesis.synthesize("eagle", "eagle-cruise", iterations=ITER, seed=11, max_beats=beats, out=tmp_path, resume=True, simulator=eagle_sim)
    straight = synthesis.synthesize("eagle", "eagle-cruise", iterations=ITER, seed=11, max_beats=beats, simulator=eagle_sim)
    assert len(resumed.beats) == len(straight.beats) == beats
    assert resumed.trajectory.states.tobytes() == straight.trajectory.states.tobytes()
    assert resumed.trajectory.times.tobytes() == straight.trajectory.times.tobytes()
    for a, b in zip(resumed.beats, straight.beats):
        assert a.params.tobytes() == b.params.tobytes()
        assert a.history_values.tobytes() == b.history_values.tobytes()


def test_resume_refuses_another_run(tmp_path, eagle_sim):
    synthesis.synthesize("eagle", "eagle-cruise", iterations=3, seed=1, max_beats=1, out=tmp_path, simulator=eagle_sim)
    with pytest.raises(synthesis.CheckpointError, match="seed|settings"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=3, seed=2, max_beats=1, out=tmp_path, resume=True, simulator=eagle_sim)
    with pytest.raises(synthesis.CheckpointError, match="no checkpoint"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=3, out=tmp_path / "empty", resume=True, simulator=eagle_sim)
    (tmp_path / "checkpoint.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(synthesis.CheckpointError, match="unreadable"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=3, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=eagle_sim)


def test_resume_refuses_a_bird_edited_in_memory(tmp_path, eagle_sim):
    """Bird.with_curves keeps the file's path (and hash): the checkpoint must still tell the edited bird apart."""
    synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, simulator=eagle_sim)
    points = list(eagle_sim.bird.lift_points_deg)
    points[3] = (points[3][0] - 3.0, points[3][1])  # x3 three degrees earlier
    edited = build(eagle_sim.bird.with_curves(lift=points), mode="numpy")
    with pytest.raises(synthesis.CheckpointError, match="bird_edited"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=edited)
    again = synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=eagle_sim)
    assert len(again.beats) == 1, "the unedited bird still resumes its own checkpoint"


def test_a_climb_too_steep_is_reported_not_a_crash(tmp_path, eagle_sim):
    """§7: a bird asked to climb steeply at speed loses speed and altitude; the run says so and ends normally."""
    text = (Path(load_scenario("eagle-cruise").source)).read_text()
    steep = tmp_path / "eagle-steep.toml"
    steep.write_text(
        textwrap.dedent(
            """
            format_version = 1
            name = "eagle-steep"
            description = "a 60 degree climb at 12 m/s: beyond an eagle"
            bird = "eagle"
            [start]
            speed_m_per_s = { value = 12.0, source = "test" }
            [path]
            points_m = [[0, 0, 10], [4, 0, 13], [8, 0, 20], [11, 0, 26]]
            speeds_m_per_s = [12, 12, 12, 12]
            source = "test"
            """
        )
    )
    assert "format_version" in text  # the test file follows the bundled format
    result = synthesis.synthesize("eagle", steep, iterations=4, seed=0, simulator=eagle_sim)
    summary = result.summary()
    assert result.status in ("reached_end", "time_limit")
    z_path = np.asarray(result.path.point(np.array([b.s for b in result.beats])))[:, 2]
    z_bird = np.array([result.trajectory.position[np.searchsorted(result.trajectory.times, b.restart)][2] for b in result.beats])
    assert summary["max_deviation_m"] > 1.0
    assert np.any(z_bird < z_path - 1.0)  # it stays below the climb
    # the summary's largest sink below the path, against a brute-force nearest point on a dense sampling of it
    traj = result.trajectory
    picks = np.searchsorted(traj.times, np.arange(traj.times[0], traj.times[-1], 0.01))
    dense = np.asarray(result.path.point(np.linspace(0.0, result.path.length, 20001)))
    bird = traj.position[np.append(picks, len(traj.times) - 1)]
    nearest = dense[np.argmin(((bird[:, None, :] - dense[None, :, :]) ** 2).sum(axis=2), axis=1)]
    assert summary["max_sink_below_path_m"] == pytest.approx(max(0.0, float((nearest[:, 2] - bird[:, 2]).max())), abs=2e-3)
    assert summary["max_sink_below_path_m"] > 1.0
    # each beat's joint power from the joints' angle steps τ·Δq (semi-implicit Euler: Δq = q̇_new dt), not their rates
    from workbench.state import StateLayout

    work = np.maximum(traj.joint_torques * np.diff(traj.states[:, StateLayout.JOINT_ANGLES], axis=0), 0.0).sum(axis=1)
    for b, row in zip(result.beats, summary["per_beat"]):
        steps = (traj.times[:-1] >= b.start - 1e-9) & (traj.times[:-1] < b.start + b.duration - 1e-9)
        assert row["mechanical_power_w"] == pytest.approx(work[steps].sum() / b.duration, rel=1e-6)
    assert summary["cruise_power_over_pennycuick"] == pytest.approx(summary["cruise_mechanical_power_w"] / summary["pennycuick_power_w"])
    # each beat's trunk turn (∫|ω| dt) against the angles between successive attitudes, from the quaternions alone
    q = traj.quaternion
    step_angle = np.degrees(2 * np.arccos(np.clip(np.abs((q[1:] * q[:-1]).sum(axis=1)), 0.0, 1.0)))
    ends = [b.restart for b in result.beats[1:]] + [traj.times[-1]]
    starts = [traj.times[0]] + ends[:-1]
    for lo, hi, row in zip(starts, ends, summary["per_beat"]):
        steps = (traj.times[1:] > lo + 1e-9) & (traj.times[1:] <= hi + 1e-9)
        assert row["trunk_turn_deg"] == pytest.approx(step_angle[steps].sum(), rel=0.01)
    assert summary["max_trunk_turn_per_beat_deg"] == max(row["trunk_turn_deg"] for row in summary["per_beat"])


def test_annealing_finds_a_cruise_beat_that_flies(eagle_sim):
    """The default beat tumbles in free flight (tests/test_simulate.py's strict xfail); §5's annealing fixes that.

    One annealed wingbeat on the cruise path: the trunk stays on the path and
    upright, and the wings carry the weight over the beat.
    """
    result = synthesis.synthesize("eagle", "eagle-cruise", iterations=300, seed=0, max_beats=1, simulator=eagle_sim)
    beat, traj = result.beats[0], result.trajectory
    assert beat.value < 0.05 * beat.value_start
    assert beat.deviation < 0.1 and abs(beat.speed_error) < 1.5
    # Upright: the default beat pitches the trunk 59° nose down over this beat (lesson 07). The annealed one
    # stays within 20°: 16° nose down at worst since symmetric beats keep the tail straight (2026-12-24; 10° before).
    pitch = np.degrees(traj.euler[:, 1])
    assert np.abs(pitch).max() < 20.0
    weight = float(load_bird("eagle").mass) * 9.81
    lift = traj.aero_force[:, 2].mean() / weight
    assert 0.8 < lift < 1.3, lift


def test_the_power_term_joins_e_and_is_fingerprinted(eagle_sim):
    """SynthesisSettings.power_weight: a candidate's value is E + w_P P̄ / (m g U_max), P̄ its rollout's mean positive joint power."""
    settings = synthesis.SynthesisSettings(power_weight=10.0)
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-cruise", settings)
    plain = synthesis.first_beat_problem(eagle_sim, "eagle-cruise")
    x = problem.x_start
    traj = problem.simulate(x)
    dt = np.diff(traj.times)
    rates = traj.states[1:, eagle_sim.layout.JOINT_RATES]
    power = float((np.maximum(traj.joint_torques * rates, 0.0).sum(axis=1) * dt).sum() / dt.sum())
    weight = float(eagle_sim.skeleton.total_mass) * 9.81
    expected = power / (weight * float(np.max(problem.scenario.path.speeds)))
    assert problem.power_term(traj) == pytest.approx(expected, rel=1e-3)  # g = 9.81 against the simulator's 9.80665
    assert 0.005 < expected < 1.0  # a flapping eagle: some watts per (36 N x 12 m/s)
    value, terms = problem.objective(x)
    value0, terms0 = plain.objective(x)
    np.testing.assert_array_equal(terms, terms0)
    assert value == pytest.approx(value0 + 10.0 * problem.power_term(traj), rel=1e-12)
    assert settings.fingerprint()["power_weight"] == 10.0 and "power_weight" not in synthesis.SynthesisSettings().fingerprint()
    for bad in (-1.0, float("nan"), "10", True):
        with pytest.raises(synthesis.ParameterError, match="power_weight"):
            synthesis.SynthesisSettings(power_weight=bad)
    with pytest.raises(synthesis.ParameterError, match="annealing"):
        synthesis.SynthesisSettings(power_weight=1.0, optimizer="ipopt")


def test_the_flare_is_a_fingerprinted_setting_of_every_beats_judge(eagle_sim):
    """SynthesisSettings.flare reaches BeatProblem and its judge: on a landing the desired orientation pitches up, only E_r and E_w move."""
    settings = synthesis.SynthesisSettings(flare=True)
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-landing", settings)
    paper = synthesis.first_beat_problem(eagle_sim, "eagle-landing")
    assert problem.flare and not paper.flare
    x = problem.x_start
    traj = problem.simulate(x)
    flared, plain = problem.evaluate(x, traj), paper.evaluate(x, traj)
    nose_up = [float(np.degrees(np.arctan2(-R[0, 2], R[2, 2]))) for R in (quaternion_to_matrix(e.desired_orientation) for e in (flared, plain))]
    assert nose_up[0] > nose_up[1] + 5.0  # the path slows from 11.9 m/s within the beat; the start beat slows less
    for name in ("E_p", "E_v", "E_u", "E_f"):
        assert getattr(flared.terms, name) == getattr(plain.terms, name)
    assert flared.terms.E_r != plain.terms.E_r
    assert problem.python_objective(x)[0] == pytest.approx(flared.total, rel=1e-12)
    assert settings.fingerprint()["flare"] is True and "flare" not in synthesis.SynthesisSettings().fingerprint()
    for bad in ("yes", 1, None):
        with pytest.raises(synthesis.ParameterError, match="flare"):
            synthesis.SynthesisSettings(flare=bad)


def test_path_braking_is_the_mean_deceleration_the_path_asks_ahead():
    """path_braking: (v0² - v1²) / (2 L g), L two periods' travel cut at the path's end; 0 where the speed holds or grows."""
    from workbench.path import FlightPath

    slowing = FlightPath(np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0]]), np.array([12.0, 7.0, 2.0]))  # v(s) = 12 - s / 2
    # from s = 0: L = 12 m/s x 2 x 0.25 s = 6 m, v1 = 9 m/s
    assert synthesis.path_braking(slowing, 0.0, 0.25) == pytest.approx((144.0 - 81.0) / (2 * 6.0 * 9.81), rel=1e-9)
    # from s = 19 (v0 = 2.5): 1.25 m ahead would pass the end; cut at 1 m, v1 = 2
    assert synthesis.path_braking(slowing, 19.0, 0.25) == pytest.approx((6.25 - 4.0) / (2 * 1.0 * 9.81), rel=1e-9)
    assert synthesis.path_braking(slowing, 20.0, 0.25) == 0.0
    rising = FlightPath(np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0]]), np.array([2.0, 7.0, 12.0]))
    assert synthesis.path_braking(rising, 5.0, 0.25) == 0.0
    assert synthesis.path_braking(load_scenario("eagle-cruise").path, 3.0, 0.35) == 0.0
    landing = load_scenario("eagle-landing").path
    assert 0.5 < synthesis.path_braking(landing, 0.0, 1.0 / 2.9) < 1.0  # 11.9 -> 2.5 m/s in 12 m


def test_the_braking_speed_weight_firms_w_v_only_where_the_path_brakes(eagle_sim):
    """SynthesisSettings.braking_speed_weight: w_v x K where the path brakes 0.25 g or more, a share below, Table 2's elsewhere; both judges."""
    from workbench.path import FlightPath

    table2 = load_bird("eagle").weights
    settings = synthesis.SynthesisSettings(braking_speed_weight=10)
    landing = synthesis.first_beat_problem(eagle_sim, "eagle-landing", settings)
    paper = synthesis.first_beat_problem(eagle_sim, "eagle-landing")
    cruise = synthesis.first_beat_problem(eagle_sim, "eagle-cruise", settings)
    assert landing.objective_weights == dataclasses.replace(table2, w_v=10 * table2.w_v)
    assert paper.objective_weights == table2 and cruise.objective_weights == table2
    x = landing.x_start
    (E, terms), (E0, terms0) = landing.objective(x), paper.objective(x)  # the compiled judge where there is one
    np.testing.assert_array_equal(terms, terms0)
    assert E == pytest.approx(E0 + 9 * table2.w_v * terms0[1], rel=1e-12)
    assert landing.python_objective(x)[0] == pytest.approx(E, rel=1e-9)
    gentle = FlightPath(np.array([[0.0, 0, 0], [50.0, 0, 0], [100.0, 0, 0]]), np.array([12.0, 10.0, 8.0]))
    share = synthesis.path_braking(gentle, 0.0, 1.0 / 2.9) / synthesis.BRAKING_ONSET_G
    assert 0.05 < share < 1.0
    assert settings.window_weights(load_bird("eagle"), gentle, 0.0).w_v == pytest.approx(table2.w_v * (1 + 9 * share), rel=1e-12)
    assert settings.fingerprint()["braking_speed_weight"] == 10.0 and "braking_speed_weight" not in synthesis.SynthesisSettings().fingerprint()
    for bad in (0.0, -1.0, float("inf"), "10", True):
        with pytest.raises(synthesis.ParameterError, match="braking_speed_weight"):
            synthesis.SynthesisSettings(braking_speed_weight=bad)


def test_the_braking_lookahead_judges_a_landing_candidate_a_period_past_its_beat(eagle_sim):
    """SynthesisSettings.braking_lookahead: where the path brakes, a candidate is rolled on, its beat continued, and judged there; in Python."""
    settings = synthesis.SynthesisSettings(braking_lookahead=1.0)
    landing = synthesis.first_beat_problem(eagle_sim, "eagle-landing", settings)
    paper = synthesis.first_beat_problem(eagle_sim, "eagle-landing")
    cruise = synthesis.first_beat_problem(eagle_sim, "eagle-cruise", settings)
    assert (landing.lookahead, paper.lookahead, cruise.lookahead) == (1.0, 0.0, 0.0)
    x = landing.x_start
    duration, dt = float(landing.beat(x).duration), eagle_sim.dt
    short, long = paper.simulate(x), landing.simulate(x)
    assert short.times[-1] == pytest.approx(landing.T + duration, abs=dt) and long.times[-1] == pytest.approx(landing.T + 2 * duration, abs=dt)
    n = short.times.size
    np.testing.assert_array_equal(long.states[:n], short.states)  # the same beat, continued: its first part is the short rollout, bit for bit
    assert landing._candidate_objective is None  # the compiled graph judges at the beat's end
    E, terms = landing.objective(x)
    reference = paper.evaluate(x, trajectory=long)  # the paper's judge, on the continued rollout
    assert E == reference.total and np.array_equal(terms, reference.terms.as_array())
    assert abs(E - paper.objective(x)[0]) > 1e-3 * abs(E)
    assert settings.fingerprint()["braking_lookahead"] == 1.0 and "braking_lookahead" not in synthesis.SynthesisSettings().fingerprint()
    for bad in (-0.5, 3.5, float("inf"), float("nan"), "1", True):
        with pytest.raises(synthesis.ParameterError, match="braking_lookahead"):
            synthesis.SynthesisSettings(braking_lookahead=bad)
    with pytest.raises(synthesis.ParameterError, match="braking_lookahead"):
        synthesis.SynthesisSettings(braking_lookahead=1.0, optimizer="ipopt")


def test_weights_replace_the_bird_files_and_judge_every_beat(tmp_path, eagle_sim):
    """SynthesisSettings.weights: each beat's E is the weighted sum of its own terms with the replaced weights; fingerprinted."""
    run = synthesis.synthesize("eagle", "eagle-cruise", iterations=4, seed=2, max_beats=2, weights={"w_v": 100}, out=tmp_path, simulator=eagle_sim)
    w = np.array([1000.0, 100.0, 300.0, 2.0, 1.0, 100.0])  # eagle.toml's Table 2 weights, w_v 10 -> 100
    for beat in run.beats:
        assert beat.value == pytest.approx(float(np.asarray(beat.terms) @ w), rel=1e-12)
    summary = run.summary()
    assert summary["weights"]["w_v"] == 100.0 and summary["weights"]["w_p"] == 1000.0
    assert summary["settings"]["weights"] == {"w_v": 100.0}
    assert "weights" not in synthesis.SynthesisSettings().fingerprint()  # the default keeps old checkpoints resumable
    problem = synthesis.first_beat_problem(eagle_sim, "eagle-cruise", synthesis.SynthesisSettings(weights={"w_v": 100}))
    assert problem.objective_weights.w_v == 100.0 and problem.objective_weights.w_r == 300.0
    with pytest.raises(synthesis.CheckpointError, match="settings"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=4, seed=2, max_beats=2, out=tmp_path, resume=True, simulator=eagle_sim)
    for bad, match in (({"w_q": 1.0}, "one of w_p"), ({"w_v": -1.0}, "weights.w_v"), ({"w_v": float("nan")}, "weights.w_v"), (3, "mapping")):
        with pytest.raises(synthesis.ParameterError, match=match):
            synthesis.SynthesisSettings(weights=bad)


def test_time_step_multiple_builds_the_simulator_and_is_recorded(tmp_path, eagle_sim):
    """SynthesisSettings.time_step_multiple: the built simulator steps at that times Table 2's dt; a given simulator must agree."""
    bird = load_bird("eagle")
    settings = synthesis.SynthesisSettings(iterations=3, seed=1, max_beats=1, time_step_multiple=2)
    assert settings.time_step(bird) == pytest.approx(2 * bird.time_step, rel=1e-15)
    assert synthesis.SynthesisSettings().time_step(bird) == bird.time_step * synthesis.TIME_STEP_MULTIPLE
    sim = synthesis.synthesis_simulator(bird, settings)
    assert sim.dt == pytest.approx(0.002, rel=1e-15)
    run = synthesis.synthesize(bird, "eagle-cruise", settings, out=tmp_path, simulator=sim)
    summary = run.summary()
    assert summary["reference"]["time_step_s"] == pytest.approx(0.002, rel=1e-15)
    assert summary["settings"]["time_step_multiple"] == 2.0 and run.settings.time_step_multiple == 2.0
    steps = np.diff(run.trajectory.times)  # the committed flight really steps at 2 ms
    assert len(steps) > 100 and steps == pytest.approx(0.002, rel=1e-9)
    # Table 2's step needs no entry, so checkpoints written before the field resume; a given simulator names its own multiple
    assert "time_step_multiple" not in synthesis.SynthesisSettings(time_step_multiple=1).fingerprint()
    own = synthesis.synthesize("eagle", "eagle-cruise", iterations=2, max_beats=1, simulator=eagle_sim)
    assert own.settings.time_step_multiple == 1.0
    with pytest.raises(synthesis.ParameterError, match="simulator") as e:
        synthesis.synthesize("eagle", "eagle-cruise", settings, simulator=eagle_sim)
    assert "time_step_multiple = 2" in str(e.value)
    with pytest.raises(synthesis.CheckpointError, match="settings|simulator"):  # another step is another flight
        synthesis.synthesize(bird, "eagle-cruise", iterations=3, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=eagle_sim)
    with pytest.raises(synthesis.ParameterError, match="dt"):
        synthesis.synthesis_simulator(bird, settings, dt=0.003)
    for bad in (0, -1.0, 3.5, float("nan"), True, "2"):
        with pytest.raises(synthesis.ParameterError, match="time_step_multiple"):
            synthesis.SynthesisSettings(time_step_multiple=bad)
