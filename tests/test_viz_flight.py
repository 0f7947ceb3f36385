"""The figures and the app of one simulated wingbeat (workbench.viz.flight): the simulator's numbers, live re-simulation, clear errors.

The simulator runs on CasADi's interpreter (``mode="interpreted"``): the same
traced step as the compiled fast path, equal to the last bit
(tests/test_simulate.py), without a C compile. One eagle beat is ~350 steps.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench import wingbeat as wb  # noqa: E402
from workbench.errors import BirdFileError, ParameterError  # noqa: E402
from workbench.simulate import Trajectory, _pd_targets, beat_parameters  # noqa: E402
from workbench.viz import flight  # noqa: E402

MODE = "interpreted"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def sim():
    return flight.flight_simulator("eagle", MODE)


@pytest.fixture(scope="module")
def beat(sim):
    return sim.bird.default_wingbeat()


@pytest.fixture(scope="module")
def trajectory(sim, beat):
    return sim.simulate(beat, flight.start_on_pattern(sim, beat))


def _line(ax, label):
    (line,) = [line for line in ax.lines if line.get_label() == label]
    return line


# --- the static figures ------------------------------------------------------------------------


def test_trunk_path_draws_the_simulated_positions(trajectory, beat):
    fig = flight.plot_trunk_path(trajectory, beat)
    side, top = fig.axes
    whole_side, down, up = side.lines[0], _line(side, "downstroke"), _line(side, "upstroke")
    np.testing.assert_array_equal(whole_side.get_xdata(), trajectory.position[:, 0])
    np.testing.assert_array_equal(whole_side.get_ydata(), trajectory.position[:, 2])
    np.testing.assert_array_equal(top.lines[0].get_ydata(), trajectory.position[:, 1])
    # Every state is on the downstroke or the upstroke part (they meet at one shared point each).
    covered = np.isfinite(np.asarray(down.get_ydata(), float)) | np.isfinite(np.asarray(up.get_ydata(), float))
    assert covered.all()
    assert np.isfinite(np.asarray(down.get_ydata(), float)).sum() > 0.3 * len(trajectory.times)


def test_tracking_targets_are_the_simulators_targets(sim, beat):
    t0 = 0.25  # a beat starting later: the targets must be shifted with it
    short = sim.simulate(beat, flight.start_on_pattern(sim, beat), t0=t0, duration=0.05)
    dofs = ("shoulder_dihedral_left", "elbow_bend_right", "tail_spread")
    fig = flight.plot_joint_tracking(short, beat, sim.bird.limits, dofs=dofs)
    want = wb.targets(beat, short.times - t0, sim.bird.limits)
    simulators = _pd_targets(beat_parameters(beat, start=t0), short.times, sim.bird.limits)[0]  # what the PD law used
    for ax, dof in zip(fig.axes, dofs):
        row = wb.CONTROLLED_DOFS.index(dof)
        drawn = np.radians(_line(ax, "q* (PD target)").get_ydata())
        np.testing.assert_allclose(drawn, want.q[row], rtol=0, atol=1e-12)
        np.testing.assert_allclose(drawn, simulators[row], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.radians(_line(ax, "q (simulated)").get_ydata()), short[dof], rtol=0, atol=1e-12)


def test_tracking_is_close_but_not_exact(trajectory, beat, sim):
    """The PD controller follows the pattern; the air and the inertia keep it from following exactly (§3)."""
    tg = flight.pd_targets(trajectory, beat, sim.bird.limits)
    error = np.degrees(np.abs(trajectory.joint_angles.T - tg.q))
    dihedral = wb.CONTROLLED_DOFS.index("shoulder_dihedral_left")
    assert 0.01 < error[dihedral].max() < 20.0
    assert np.ptp(np.degrees(tg.q[dihedral])) > 30.0  # the wing really beats


def test_aero_figure_mean_is_the_trajectorys_mean(sim, trajectory, beat):
    fig = flight.plot_aero_forces(sim, trajectory, beat, feathers=False)
    total = fig.axes[0]
    mean = trajectory.mean_aero_force()
    forces = flight.flight_forces(sim, trajectory)
    np.testing.assert_array_equal(forces.mean_force_w, mean)
    np.testing.assert_allclose(forces.up, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(_line(total, "mean lift").get_ydata(), [mean[2]] * 2, rtol=1e-12)
    np.testing.assert_allclose(_line(total, "lift (up)").get_ydata(), trajectory.aero_force[:, 2], rtol=1e-12)
    np.testing.assert_allclose(_line(total, "weight m g").get_ydata(), [sim.skeleton.total_mass * 9.81] * 2, rtol=1e-12)
    shown = re.search(r"mean force \(world\) \(([-\d.]+), ([-\d.]+), ([-\d.]+)\) N", total.get_title())
    np.testing.assert_allclose([float(x) for x in shown.groups()], mean, rtol=0, atol=0.005 + 1e-12)
    # The fixed sign of the lift decides the title's verdict: it says what the simulation gives.
    assert ("DOWN" in total.get_title()) == (mean[2] <= 0)


def test_link_forces_add_up_to_the_bird(sim, trajectory):
    links = flight.link_forces(sim, trajectory)
    assert {"hand_left", "hand_right", "forearm_2_left", "forearm_2_right", "tail_2"} <= set(links)
    total = sum(links.values())
    scale = np.abs(trajectory.aero_force).max()
    np.testing.assert_allclose(total, trajectory.aero_force, rtol=0, atol=1e-9 * scale)
    # A symmetric beat: the wings mirror each other (equal lift, opposite sideways force).
    np.testing.assert_allclose(links["hand_left"][:, 2], links["hand_right"][:, 2], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(links["hand_left"][:, 1], -links["hand_right"][:, 1], rtol=0, atol=1e-9 * scale)


def test_link_and_feather_forces_agree_with_the_simulators_breakdown(sim, trajectory):
    """The fast CasADi per-link forces against the simulator's own numpy re-evaluation (aero_breakdown)."""
    every = 40
    breakdown = sim.aero_breakdown(trajectory, every=every)
    links = flight.link_forces(sim, trajectory)
    scale = np.abs(trajectory.aero_force).max()
    for name, force in links.items():
        body = breakdown.link_names.index(name)
        np.testing.assert_allclose(force[::every], breakdown.link_force[:, body], rtol=0, atol=1e-9 * scale)
    feathers = flight.feather_forces(sim, trajectory, every=every)
    primaries = [i for i, n in enumerate(feathers.names) if n.startswith("primary_") and n.endswith("_left")]
    np.testing.assert_allclose(feathers.force_w[:, primaries].sum(axis=1), links["hand_left"][feathers.steps], rtol=0, atol=1e-9 * scale)
    forces = flight.flight_forces(sim, trajectory, feathers=True, every=every)
    lift, drag = forces.feather_split()
    np.testing.assert_allclose(lift.sum(axis=1), forces.lift(trajectory.aero_force[::every]), rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(drag.sum(axis=1), forces.drag(trajectory.aero_force[::every], feathers.steps), rtol=0, atol=1e-9 * scale)


def test_link_forces_use_the_rollouts_wind(sim, beat):
    windy = sim.simulate(beat, flight.start_on_pattern(sim, beat), duration=0.03, wind=(-3.0, 1.0, 2.0))
    calm = sim.simulate(beat, flight.start_on_pattern(sim, beat), duration=0.03)
    total = sum(flight.link_forces(sim, windy).values())
    np.testing.assert_allclose(total, windy.aero_force, rtol=0, atol=1e-9 * np.abs(windy.aero_force).max())
    assert np.abs(windy.aero_force - calm.aero_force).max() > 0.1  # the wind mattered


def test_drag_is_along_the_flight_direction(sim, trajectory):
    forces = flight.flight_forces(sim, trajectory)
    v = trajectory.velocity[:-1]
    horizontal = v.copy()
    horizontal[:, 2] = 0.0
    expected = -np.einsum("ni,ni->n", trajectory.aero_force, horizontal) / np.linalg.norm(horizontal, axis=1)
    np.testing.assert_allclose(forces.drag(forces.total_w), expected, rtol=1e-12, atol=1e-12)


def test_bird_pose_and_animation_build(sim, trajectory):
    fig = flight.plot_bird_pose(sim, trajectory, k=-1)
    ax = fig.axes[0]
    fig.canvas.draw()  # a 3-D collection projects its polygons when drawn
    n_segments = sum(len(c.get_paths()) for c in ax.collections)
    assert len(ax.collections) == 3 and n_segments == sim.feathers.n_segments  # every vane segment, by row
    paths = flight.wing_tip_paths(sim, trajectory)
    assert paths["left"].shape == paths["right"].shape == (flight.TIP_PATH_POINTS, 3)
    np.testing.assert_allclose(paths["left"][:, 1], -paths["right"][:, 1], atol=1e-9)  # mirror images
    anim = flight.animate_wingbeat(sim, trajectory, frames=2)
    assert "<img" in anim.to_jshtml() or "data:image" in anim.to_jshtml()


# --- the app ---------------------------------------------------------------------------------


def test_app_resimulates_when_a_slider_moves(sim):
    app = flight.explore_wingbeat("eagle", mode=MODE)
    names = wb.WingbeatParams.names(symmetric=True)
    assert list(app.controls)[: len(names)] == list(names)  # the first slider on the page is u1_d
    first = app.trajectory
    png = app.png
    np.testing.assert_allclose(app.beat.to_vector(symmetric=True), sim.bird.default_wingbeat().to_vector(symmetric=True))

    app.controls["u1_d"].value = round(app.controls["u1_d"].value + 0.2, 2)
    assert app.trajectory is not first
    assert app.beat.left.dihedral.down == pytest.approx(app.controls["u1_d"].value)
    assert np.abs(app.trajectory["shoulder_dihedral_left"] - first["shoulder_dihedral_left"]).max() > 0.05
    assert app.png != png
    assert f"{app.forces.lift_to_weight:+.2f}" in app.readout.value
    assert len(app.update_seconds) == len(app.simulate_seconds) == 2

    app.controls["uT"].value = 0.25  # a shorter beat: fewer steps
    assert len(app.trajectory.times) == round(0.25 / sim.dt) + 1


def test_app_loads_another_bird_with_its_beat():
    app = flight.explore_wingbeat("eagle", mode=MODE)
    app.controls["bird"].value = "sparrow"
    assert app.simulator.bird.name == "sparrow"
    sparrow_beat = app.simulator.bird.default_wingbeat()
    assert app.controls["uT"].value == pytest.approx(float(sparrow_beat.duration), abs=1e-12)
    assert app.trajectory.times[1] - app.trajectory.times[0] == pytest.approx(app.simulator.dt)
    assert app.status.value == ""


# --- bad input ------------------------------------------------------------------------------


def test_bad_input_raises_typed_errors(sim, trajectory, beat):
    with pytest.raises(ParameterError, match="trajectory"):
        flight.plot_trunk_path(trajectory.states)
    with pytest.raises(ParameterError, match="dof"):
        flight.plot_joint_tracking(trajectory, beat, sim.bird.limits, dofs=["wing_flap_left"])
    with pytest.raises(ParameterError, match="beat"):
        flight.plot_joint_tracking(trajectory, beat.to_vector(), sim.bird.limits)
    with pytest.raises(ParameterError, match="k"):
        flight.plot_bird_pose(sim, trajectory, k=len(trajectory.times))
    with pytest.raises(ParameterError, match="frames"):
        flight.animate_wingbeat(sim, trajectory, frames=1)
    with pytest.raises(ParameterError, match="mode"):
        flight.flight_simulator("eagle", mode="fast")
    with pytest.raises(ParameterError, match="sim"):
        flight.plot_aero_forces("eagle", trajectory)
    other = Trajectory(trajectory.times, trajectory.states[:, :-1], trajectory.names[:-1], trajectory.aero_force)
    with pytest.raises(ParameterError, match="states"):
        flight.link_forces(sim, other)  # a trajectory of another bird's simulator
    with pytest.raises(BirdFileError):
        flight.explore_wingbeat("no-such-bird", mode=MODE)


# --- a beat the synthesis chose (lesson 07) -------------------------------------------------------

FLIGHTS = Path(__file__).resolve().parents[1] / "lessons" / "data" / "flights"


def test_the_shipped_cruise_beat_is_the_flights_first_beat_and_flies(sim, trajectory):
    from workbench.results import load

    chosen = flight.shipped_cruise_beat("eagle", FLIGHTS)
    np.testing.assert_array_equal(chosen.to_vector(), load(FLIGHTS / "eagle-cruise").beat_params[0])
    flown = flight.flight_forces(sim, sim.simulate(chosen, flight.start_on_pattern(sim, chosen)))
    default = flight.flight_forces(sim, trajectory)
    # What lesson 07 says of it: it carries the weight and pushes forward, where the default beat pushes the bird down.
    assert 0.9 < flown.lift_to_weight < 1.1, flown.lift_to_weight
    assert flown.mean_drag < 0.0 < default.mean_drag
    assert default.lift_to_weight < 0.0


def test_a_bird_without_a_shipped_cruise_flight_is_told_how_to_make_one(tmp_path):
    with pytest.raises(ParameterError, match="workbench fly raven --path raven-cruise"):
        flight.shipped_cruise_beat("raven", FLIGHTS)
    with pytest.raises(ParameterError, match="bird_name"):
        flight.shipped_cruise_beat("eagle", tmp_path)
