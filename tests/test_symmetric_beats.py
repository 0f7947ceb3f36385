"""A symmetric beat must keep a symmetric bird in its plane: its tail may not twist (found 2026-12-24, issue 12).

The synthesis anneals planar scenarios with symmetric beats (17 numbers, both wings alike), but the 17 still hold
u7, the tail twist (§4.1, Table 1), free in [0, 1]. A twisted tail rolls and yaws the bird: eagle-cruise's first
annealed beat (u7 = 0.444) ends 2.5 mm sideways with a 0.013 rad roll after one beat, and the shipped planar flights
drift sideways (eagle-takeoff 0.21 m, eagle-cruise 0.10 m; an 8 s planar path 2.5 m), which a symmetric beat has no
way to correct. With u7 at a straight tail the same beat stays in its plane to 1e-21 m. The periodic trim beat
(workbench.optimize.periodic) already pins u7 there; the synthesis does not yet.
"""

import numpy
import pytest

from workbench.simulate import build
from workbench.synthesis import first_beat_problem


@pytest.fixture(scope="module")
def cruise_problem():
    return first_beat_problem(build("eagle"), "eagle-cruise")


def _straight_tail(limits) -> float:
    lo, hi = limits.tail_twist
    return -lo / (hi - lo)  # §4.1: q* = lo + (hi - lo) u7 = 0


def test_a_straight_tail_keeps_a_symmetric_beat_in_its_plane(cruise_problem):
    p = cruise_problem
    x = p.x_start.copy()
    x[p.names.index("u7")] = _straight_tail(p.bird.limits)
    traj = p.simulate(x)
    assert numpy.abs(traj.position[:, 1] - traj.position[0, 1]).max() < 1e-12
    assert numpy.abs(traj.quaternion[:, [0, 2]]).max() < 1e-12  # no roll, no yaw
    x[p.names.index("u7")] = 0.3  # a twisted tail: the same beat leaves its plane
    assert numpy.abs(p.simulate(x).quaternion[:, [0, 2]]).max() > 1e-4


@pytest.mark.xfail(strict=True, reason="the synthesis leaves u7 (tail twist) free in symmetric beats: planar flights drift sideways (issue 12, 2026-12-24)")
def test_the_synthesis_pins_the_tail_straight_in_symmetric_beats(cruise_problem):
    p = cruise_problem
    assert p.symmetric
    i = p.names.index("u7")
    assert p.lower[i] == p.upper[i] == pytest.approx(_straight_tail(p.bird.limits))
