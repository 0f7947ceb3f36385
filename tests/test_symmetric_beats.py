"""A symmetric beat must keep a symmetric bird in its plane: its tail may not twist (found and fixed 2026-12-24, issue 12).

The synthesis anneals planar scenarios with symmetric beats (17 numbers, both wings alike), and the 17 hold u7,
the tail twist (§4.1, Table 1). A twisted tail rolls and yaws the bird: eagle-cruise's first annealed beat with
u7 = 0.444 ended 2.5 mm sideways with a 0.013 rad roll after one beat, and the shipped planar flights drifted
sideways (eagle-takeoff 0.21 m, eagle-cruise 0.10 m; an 8 s planar path 2.5 m), which a symmetric beat has no way
to correct. With u7 at a straight tail the same beat stays in its plane to 1e-21 m, so the synthesis pins u7 there
in symmetric beats (:meth:`JointLimits.straight_tail`), as the periodic trim beat does.

Rounding breaks the symmetry too: the two sides' sums round differently and the bird's lateral motion is
unstable, so over raven-perch's 46 beats a 1e-16 asymmetry grew into a 10.8 deg bank. The synthesis therefore
projects the state onto symmetric flight after every beat (:mod:`workbench.symmetry`; the last two tests).
"""

import dataclasses

import numpy
import pytest

from workbench.errors import ParameterError
from workbench.simulate import build
from workbench.synthesis import SynthesisSettings, first_beat_problem, synthesize
from workbench.wingbeat import DEFAULT_LIMITS, WingbeatParams


@pytest.fixture(scope="module")
def cruise_problem():
    return first_beat_problem(build("eagle"), "eagle-cruise")


def _straight_tail(limits) -> float:
    lo, hi = limits.tail_twist
    return -lo / (hi - lo)  # §4.1: q* = lo + (hi - lo) u7 = 0


def test_straight_tail_maps_onto_zero_twist():
    assert DEFAULT_LIMITS.straight_tail() == pytest.approx(0.5)  # ±30°
    lopsided = dataclasses.replace(DEFAULT_LIMITS, tail_twist=(-0.1, 0.3))
    u7 = lopsided.straight_tail()
    assert u7 == pytest.approx(0.25)
    assert -0.1 + 0.4 * u7 == pytest.approx(0.0, abs=1e-15)


def test_straight_tail_needs_a_range_through_zero():
    with pytest.raises(ParameterError, match="tail_twist.*contains 0"):
        dataclasses.replace(DEFAULT_LIMITS, tail_twist=(0.05, 0.5)).straight_tail()


def test_a_straight_tail_keeps_a_symmetric_beat_in_its_plane(cruise_problem):
    p = cruise_problem
    x = p.x_start.copy()
    x[p.names.index("u7")] = _straight_tail(p.bird.limits)
    traj = p.simulate(x)
    assert numpy.abs(traj.position[:, 1] - traj.position[0, 1]).max() < 1e-12
    assert numpy.abs(traj.quaternion[:, [0, 2]]).max() < 1e-12  # no roll, no yaw
    x[p.names.index("u7")] = 0.3  # a twisted tail: the same beat leaves its plane
    assert numpy.abs(p.simulate(x).quaternion[:, [0, 2]]).max() > 1e-4


def test_the_synthesis_pins_the_tail_straight_in_symmetric_beats(cruise_problem):
    p = cruise_problem
    assert p.symmetric
    i = p.names.index("u7")
    assert p.lower[i] == p.upper[i] == pytest.approx(_straight_tail(p.bird.limits))
    assert p.x_start[i] == p.lower[i]


def test_a_synthesized_planar_flight_stays_in_its_plane():
    twisted = build("eagle").bird.default_wingbeat().replace(tail_twist=0.3)  # a start the synthesis must straighten
    settings = SynthesisSettings(iterations=12, max_beats=2, start_beat=tuple(twisted.to_vector().tolist()))
    result = synthesize("eagle", "eagle-cruise", settings)
    assert len(result.beats) == 2
    traj = result.trajectory
    assert numpy.abs(traj.position[:, 1] - traj.position[0, 1]).max() < 1e-9
    assert numpy.abs(traj.quaternion[:, [0, 2]]).max() < 1e-9  # no roll, no yaw
    for b in result.beats:
        beat = WingbeatParams.from_vector(b.params)
        assert beat.is_symmetric and beat.tail_twist == pytest.approx(DEFAULT_LIMITS.straight_tail())


def test_asymmetric_beats_keep_the_tail_twist_free():
    p = first_beat_problem(build("eagle"), "eagle-turn-left")
    assert not p.symmetric
    i = p.names.index("u7")
    assert p.lower[i] == 0.0 and p.upper[i] == 1.0


def test_symmetrize_removes_a_lateral_disturbance_and_keeps_the_rest(cruise_problem):
    from workbench.symmetry import MirrorCoordinates

    sim = cruise_problem.simulator
    mirror = MirrorCoordinates(sim)
    x = cruise_problem.simulate(cruise_problem.x_start).states[-1].copy()  # a symmetric state after one beat
    assert mirror.asymmetry(x) < 1e-12
    disturbed = x.copy()
    layout = sim.layout
    disturbed[layout.LINEAR_VELOCITY.start + 1] += 1e-3  # sideways motion
    disturbed[layout.joint_angle("shoulder_dihedral_right")] += 1e-3  # one wing off its mirror
    disturbed[1] += 0.2  # 0.2 m sideways
    assert mirror.asymmetry(disturbed) > 1e-4
    fixed = mirror.symmetrize(disturbed, y=x[1])
    assert mirror.asymmetry(fixed) < 1e-15
    assert numpy.allclose(fixed, x, rtol=0, atol=1e-15), "back to the symmetric state the disturbance left"


def test_a_long_planar_flight_is_projected_onto_symmetric_flight_after_every_beat():
    """Rounding alone grew into a 10.8 deg bank on raven-perch (46 beats, 2026-12-24): each beat now starts symmetric."""
    from workbench.symmetry import MirrorCoordinates

    sim = build("raven")
    result = synthesize("raven", "raven-cruise", SynthesisSettings(iterations=6, max_beats=4), simulator=sim)
    mirror, traj = MirrorCoordinates(sim), result.trajectory
    for b in result.beats[1:]:
        k = int(numpy.argmin(numpy.abs(traj.times - b.restart)))
        x = traj.states[k]
        assert abs(traj.times[k] - b.restart) < 1e-9
        lateral = [i for i in mirror.lateral if i != 1]  # sideways position: the path's plane, y = 0 here
        assert numpy.all(x[lateral] == 0.0) and x[1] == 0.0, "exactly symmetric, not merely to rounding"
        assert mirror.asymmetry(x) < 1e-15, "the right side mirrors the left"
