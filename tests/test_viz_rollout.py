"""Plots of a rollout (workbench.viz.rollout): the lines carry the rollout's own numbers."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench import simulate  # noqa: E402
from workbench.errors import ParameterError  # noqa: E402
from workbench.viz import rollout, scene  # noqa: E402
from workbench.wingbeat import targets  # noqa: E402


@pytest.fixture(scope="module")
def flight():
    sim = simulate.build("raven", mode="interpreted")
    beat = sim.bird.default_wingbeat()
    x0 = sim.initial_state(angles=targets(beat, 0.0, sim.bird.limits).q)
    return sim, sim.simulate(beat, x0=x0)


def test_wingtip_paths_plot_draws_the_tips_and_the_trunk(flight):
    sim, traj = flight
    tips = scene.wingtip_paths(sim, traj, every=10)
    figure = rollout.plot_wingtip_paths(traj, tips)
    side, top = figure.axes[:2]
    lines = {line.get_label(): line for line in side.lines}
    np.testing.assert_allclose(lines["trunk"].get_xydata(), traj.position[:, [0, 2]])
    np.testing.assert_allclose(lines["wingtip left"].get_xydata(), tips["wingtip_left"][:, [0, 2]])
    top_lines = {line.get_label(): line for line in top.lines}
    np.testing.assert_allclose(top_lines["wingtip right"].get_xydata(), tips["wingtip_right"][:, [0, 1]])
    plt.close(figure)
    with pytest.raises(ParameterError, match="tips"):
        rollout.plot_wingtip_paths(traj, None)


def test_trunk_motion_plot_shows_speed_pitch_and_force_over_weight(flight):
    sim, traj = flight
    weight = sim.skeleton.total_mass * 9.81
    figure = rollout.plot_trunk_motion(traj, weight)
    speed, pitch, force = figure.axes[:3]
    np.testing.assert_allclose(speed.lines[0].get_ydata(), np.linalg.norm(traj.velocity, axis=1))
    np.testing.assert_allclose(pitch.lines[0].get_ydata(), -np.degrees(traj.euler[:, 1]))
    vertical = next(line for line in force.lines if line.get_label() == "vertical z")
    np.testing.assert_allclose(vertical.get_ydata(), traj.aero_force[:, 2] / weight)
    plt.close(figure)
    with pytest.raises(ParameterError, match="trajectory"):
        rollout.plot_trunk_motion(object())
