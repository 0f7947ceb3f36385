"""The skeleton (§4, Figure 2): 11 links, 21 DOFs, built from every bundled bird file.

Checked, for every bird in ``birds/`` (a new file is covered automatically):
Table 2's mass, the link and DOF counts, the mirror symmetry of a symmetric
pose (kinematics and dynamics), the sign conventions of
:class:`workbench.wingbeat.JointLimits`, one wing's inertia about the
shoulder against the van den Berg & Rayner (1995) regression, the PD gains
against Table 2's ranges and the time step, wingbeat poses, and the forward
dynamics against Pinocchio (the independent oracle, pip ``pin``).
"""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys

import casadi
import numpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_birds import EAGLE, SLOTS, TABLE2, _load_or_bird_file_error, bundled_text, toml_values, write
from test_dynamics import assert_rel, pin_forces, to_pinocchio

from workbench import wingbeat
from workbench.birds import available_birds, load_bird
from workbench.dynamics import forward_dynamics, forward_kinematics, mass_matrix, rk4_step
from workbench.errors import ParameterError
from workbench.skeleton import (
    BONE_AXES,
    DOF_NAMES,
    JOINT_AXES,
    KINEMATIC_DOFS,
    LINKS,
    MIRROR,
    TREE_DOFS,
    TRUNK_DOFS,
    Skeleton,
    box_inertia,
    build_skeleton,
    build_tree,
    mirror_axis,
    neutral_state,
)
from workbench.spatial import rotation_about_axis, rotation_to_quat

BUNDLED = available_birds()
CONTROLLED = wingbeat.CONTROLLED_DOFS

#: Stability bound for an explicit step: each joint's PD natural frequency
#: (about its effective inertia, everything else free) times the time step.
#: RK4 is stable to |lambda dt| ~ 2.8 on both axes, semi-implicit Euler to
#: omega dt = 2 (sqrt(1 + zeta^2) - zeta), 1.24 at the bundled birds' zeta = 0.5
#: (2 only without damping): 0.5 keeps a factor 2.5 on it, 5.6 on RK4, and
#: RK4's amplitude error per step below 1e-4.
OMEGA_DT_MAX = 0.5
#: Bound on the largest |eigenvalue| dt of the whole linearized PD-controlled
#: bird (all joints coupled, trunk free): a factor 2 inside semi-implicit Euler's limit.
SPECTRAL_DT_MAX = 1.0
#: Reasonable damping ratios of the joint controllers (about the effective inertia).
ZETA_RANGE = (0.1, 1.0)
#: One wing's inertia about the shoulder: within this factor of the regression.
INERTIA_BAND = 0.3


@pytest.fixture(scope="module", params=BUNDLED)
def skeleton(request) -> Skeleton:
    return build_skeleton(request.param)


@pytest.fixture(scope="module")
def pin():
    """Pinocchio (pip ``pin``, in the ``test`` extra). In CI its absence is a failure, not a skip."""
    if os.environ.get("CI"):
        import pinocchio

        return pinocchio
    return pytest.importorskip("pinocchio")


def side(dof: str, to: str) -> str:
    return dof.replace("_left", f"_{to}")


def angles(**values) -> numpy.ndarray:
    """15 controlled-DOF angles (rad), zero but for ``values`` (side-less names set both wings)."""
    a = numpy.zeros(len(CONTROLLED))
    for name, value in values.items():
        for i, dof in enumerate(CONTROLLED):
            if dof == name or dof in (f"{name}_left", f"{name}_right"):
                a[i] = value
    return a


def poses(sk: Skeleton, a, quaternion=(0.0, 0.0, 0.0, 1.0)):
    return sk.link_poses(sk.configuration(a, quaternion=quaternion))


def random_symmetric_angles(rng) -> numpy.ndarray:
    a = numpy.zeros(len(CONTROLLED))
    for i, dof in enumerate(CONTROLLED):
        if dof.endswith("_left"):
            a[i] = a[CONTROLLED.index(side(dof, "right"))] = rng.uniform(-1.0, 1.0)
    a[CONTROLLED.index("tail_bend")] = rng.uniform(-0.5, 0.5)
    return a


# --- counts, names, masses ---------------------------------------------------------------


def test_dof_names_and_counts():
    """§4: 21 DOFs = trunk 6 + shoulder 3 x 2 + elbow, forearm twist, wrist x 2 + tail 3."""
    assert len(DOF_NAMES) == 21 and len(set(DOF_NAMES)) == 21
    assert DOF_NAMES == TRUNK_DOFS + CONTROLLED
    assert len(TRUNK_DOFS) == 6 and len(CONTROLLED) == 15
    assert KINEMATIC_DOFS == ("tail_spread",)
    assert TREE_DOFS == tuple(d for d in CONTROLLED if d not in KINEMATIC_DOFS) and len(TREE_DOFS) == 14
    assert len(LINKS) == 11


def test_counts(skeleton):
    tree = skeleton.tree
    massive = [b.name for b in tree.bodies if b.mass > 0]
    assert massive == list(LINKS), "1 trunk + 2 x 4 wing links + 2 tail links"
    assert len(massive) == 11
    assert tree.n_bodies == 15 and tree.n_joints == 14  # 4 massless shoulder intermediates
    assert tree.nv == 20 and len(DOF_NAMES) == tree.nv + len(KINEMATIC_DOFS)
    assert tree.nq == 7 + 14
    assert dict(skeleton.links) == {name: tree.index(name) for name in LINKS}


def test_total_mass_is_table_2(skeleton):
    bird = skeleton.bird
    assert skeleton.tree.total_mass == pytest.approx(bird.mass, rel=1e-12)
    if bird.name in TABLE2:
        assert bird.mass == TABLE2[bird.name]["mass"]


def test_bodies_are_depth_first(skeleton):
    """Every subtree is a contiguous block starting at its root (Pinocchio's CRBA needs it)."""
    parents = skeleton.tree.parents
    for i in range(len(parents)):
        sub = {i}
        for j in range(i + 1, len(parents)):
            if parents[j] in sub:
                sub.add(j)
        assert sub == set(range(i, i + len(sub))), f"subtree of {skeleton.tree.names[i]}"


def test_tree_joints_follow_controlled_dofs(skeleton):
    """Tree joint i is CONTROLLED_DOFS[i]; tail spread is the kinematic DOF (-1)."""
    assert skeleton.tree_joint == tuple(range(14)) + (-1,)
    for dof in TREE_DOFS:
        assert skeleton.dof_index(dof) == 6 + TREE_DOFS.index(dof)
    assert skeleton.dof_index("tail_spread") == -1
    assert [skeleton.dof_index(d) for d in TRUNK_DOFS] == list(range(6))
    with pytest.raises(ParameterError):
        skeleton.dof_index("knee_left")


def test_right_wing_is_the_mirror_of_the_left(skeleton):
    bodies = {b.name: b for b in skeleton.tree.bodies}
    for name, left in bodies.items():
        if not name.endswith("_left"):
            continue
        right = bodies[side(name, "right")]
        assert right.mass == left.mass
        assert numpy.allclose(right.com, MIRROR @ numpy.array(left.com), atol=0)
        assert numpy.allclose(right.inertia, MIRROR @ numpy.array(left.inertia) @ MIRROR, atol=0)
        assert numpy.allclose(right.translation, MIRROR @ numpy.array(left.translation), atol=0)
        assert numpy.allclose(right.axis, mirror_axis(left.axis), atol=0)


def test_joint_axes_are_those_documented(skeleton):
    bodies = skeleton.tree.bodies
    for dof in TREE_DOFS:
        joint = dof.removesuffix("_left").removesuffix("_right")
        axis = JOINT_AXES[joint] if not dof.endswith("_right") else mirror_axis(JOINT_AXES[joint])
        assert bodies[1 + skeleton.tree_joint[CONTROLLED.index(dof)]].axis == axis, dof


# --- symmetry ------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_symmetric_pose_is_mirror_symmetric(skeleton, seed):
    """Equal joint angles on both sides: every right link is the mirror image of its left one."""
    rng = numpy.random.default_rng(seed)
    p = poses(skeleton, random_symmetric_angles(rng))
    for name in LINKS:
        if name.endswith("_left"):
            L, R = p[name], p[side(name, "right")]
            for field in ("origin", "tip", "bone", "growth", "com"):
                assert numpy.allclose(MIRROR @ getattr(L, field), getattr(R, field), atol=1e-12), (name, field)
            assert numpy.allclose(MIRROR @ L.rotation @ MIRROR, R.rotation, atol=1e-12), name
    for name in ("trunk", "tail_1", "tail_2"):
        assert abs(p[name].tip[1]) < 1e-12 and abs(p[name].com[1]) < 1e-12
    q = skeleton.configuration(random_symmetric_angles(rng))
    assert abs(skeleton.center_of_mass(q)[1]) < 1e-12


def test_symmetric_beat_produces_no_roll_or_yaw(skeleton):
    """A symmetric pose, rates and torques in forward flight: no lateral, roll or yaw acceleration."""
    rng = numpy.random.default_rng(4)
    a = random_symmetric_angles(rng)
    rates = random_symmetric_angles(rng)
    torques = random_symmetric_angles(rng) * 1e-3 * skeleton.bird.k1_range[1]
    quat = rotation_to_quat(rotation_about_axis((0, 1, 0), -0.2))  # nose up
    q = skeleton.configuration(a, position=(0.0, 0.0, 10.0), quaternion=quat)
    v = numpy.concatenate([(skeleton.bird.reference.cruise_speed, 0.0, -0.3, 0.0, 0.5, 0.0), rates[:14]])
    tau = numpy.concatenate([numpy.zeros(6), torques[:14]])
    vdot = forward_dynamics(skeleton.tree, q, v, tau)
    scale = numpy.abs(vdot).max()
    assert numpy.abs(vdot[[1, 3, 5]]).max() <= 1e-10 * scale  # lateral, roll, yaw
    left = [skeleton.dof_index(d) for d in TREE_DOFS if d.endswith("_left")]
    right = [skeleton.dof_index(side(d, "right")) for d in TREE_DOFS if d.endswith("_left")]
    assert numpy.allclose(vdot[left], vdot[right], rtol=0, atol=1e-10 * scale)
    assert abs(vdot[skeleton.dof_index("tail_twist")]) <= 1e-10 * scale
    # and over a few steps: the bird stays in its plane of symmetry.
    for _ in range(20):
        q, v = rk4_step(skeleton.tree, q, v, tau, skeleton.bird.time_step)
    assert numpy.abs([q[1], q[3], q[5], v[1], v[3], v[5]]).max() <= 1e-10


# --- sign conventions (JointLimits' docstring) -----------------------------------------


def _moves(sk, field, link, component, **joint):
    """How ``component`` of ``link``'s ``field`` moves, left and right, for a small positive angle."""
    before = poses(sk, angles())
    after = poses(sk, angles(**joint))
    return [getattr(after[f"{link}_{s}"], field)[component] - getattr(before[f"{link}_{s}"], field)[component] for s in ("left", "right")]


X, Y, Z = 0, 1, 2


def test_zero_angles_are_wings_straight_out_and_tail_straight_back(skeleton):
    p = poses(skeleton, angles())
    for s, sign in (("left", 1.0), ("right", -1.0)):
        for link in ("upper_arm", "forearm_1", "forearm_2", "hand"):
            assert numpy.allclose(p[f"{link}_{s}"].bone, (0.0, sign, 0.0), atol=1e-15)
            assert numpy.allclose(p[f"{link}_{s}"].growth, (-1.0, 0.0, 0.0), atol=1e-15)
        # The links are joined end to end.
        for a, b in (("upper_arm", "forearm_1"), ("forearm_1", "forearm_2"), ("forearm_2", "hand")):
            assert numpy.allclose(p[f"{a}_{s}"].tip, p[f"{b}_{s}"].origin, atol=1e-15)
    for link in ("tail_1", "tail_2"):
        assert numpy.allclose(p[link].bone, (-1.0, 0.0, 0.0), atol=1e-15)
    assert numpy.allclose(p["tail_1"].tip, p["tail_2"].origin, atol=1e-15)
    # Feathered links are extended toward the trailing edge: centres of mass behind the bone.
    for link in ("upper_arm_left", "forearm_1_left", "forearm_2_left", "hand_left"):
        assert p[link].com[X] < p[link].origin[X]


def test_positive_dihedral_raises_both_wings(skeleton):
    up = _moves(skeleton, "tip", "hand", Z, shoulder_dihedral=0.2)
    assert min(up) > 0 and up[0] == pytest.approx(up[1], rel=1e-12)


def test_positive_sweep_moves_both_wings_forward(skeleton):
    forward = _moves(skeleton, "tip", "hand", X, shoulder_sweep=0.2)
    assert min(forward) > 0 and forward[0] == pytest.approx(forward[1], rel=1e-12)


@pytest.mark.parametrize("joint, link", [("shoulder_twist", "upper_arm"), ("forearm_twist", "forearm_2")])
def test_positive_twist_is_supination_leading_edge_up(skeleton, joint, link):
    # The leading edge is the link's +x side: the world z of that axis rises.
    before, after = poses(skeleton, angles()), poses(skeleton, angles(**{joint: 0.2}))
    for s in ("left", "right"):
        assert after[f"{link}_{s}"].rotation[Z, X] > before[f"{link}_{s}"].rotation[Z, X] + 0.1
        # The trailing edge (feathers) goes down.
        assert after[f"{link}_{s}"].growth[Z] < -0.1


def test_folding_the_elbow_brings_the_wrist_forward(skeleton):
    """Negative elbow bend = folded; the carpal joint becomes the wing's most forward point."""
    forward = _moves(skeleton, "origin", "hand", X, elbow_bend=-0.3)
    assert min(forward) > 0
    folded = poses(skeleton, angles(elbow_bend=-2.4, wrist_bend=-2.6, shoulder_sweep=-0.6))
    for s in ("left", "right"):
        wrist = folded[f"hand_{s}"].origin
        assert wrist[X] == max(folded[f"{link}_{s}"].tip[X] for link in ("upper_arm", "forearm_1", "forearm_2", "hand"))
        assert wrist[X] > folded[f"upper_arm_{s}"].origin[X]


def test_folding_the_wrist_brings_the_hand_back_along_the_forearm(skeleton):
    back = _moves(skeleton, "tip", "hand", X, wrist_bend=-0.3)
    assert max(back) < 0
    # Fully folded elbow and wrist: the hand points back along the forearm.
    p = poses(skeleton, angles(elbow_bend=-2.6, wrist_bend=-2.8))
    for s in ("left", "right"):
        assert numpy.dot(p[f"hand_{s}"].bone, p[f"forearm_2_{s}"].bone) < -0.8


def test_positive_tail_bend_raises_the_tail(skeleton):
    before, after = poses(skeleton, angles()), poses(skeleton, angles(tail_bend=0.2))
    assert after["tail_2"].tip[Z] > before["tail_2"].tip[Z] + 0.1 * skeleton.lengths["tail_2"]


def test_positive_tail_twist_raises_the_left_edge(skeleton):
    after = poses(skeleton, angles(tail_twist=0.2))
    assert after["tail_2"].rotation[Z, Y] > 0.1  # the link's +y (left) axis tilts up


# --- the wing against the literature -----------------------------------------------------


def test_wing_inertia_about_the_shoulder_matches_the_regression(skeleton):
    """One straight wing about the shoulder's dihedral axis: 0.00194 M^1.953 (van den Berg & Rayner 1995) +-30 %."""
    bird = skeleton.bird
    M = mass_matrix(skeleton.tree, skeleton.configuration(angles()))
    i = skeleton.dof_index("shoulder_dihedral_left")
    # With the trunk held, M_ii is the moment of inertia of everything the joint moves about its axis.
    inertia = M[i, i]
    regression = 0.00194 * bird.mass**1.953
    assert abs(inertia / regression - 1.0) <= INERTIA_BAND, f"{inertia:.3g} vs regression {regression:.3g} kg m2"
    j = skeleton.dof_index("shoulder_dihedral_right")
    assert M[j, j] == pytest.approx(inertia, rel=1e-12)


def test_wing_mass_and_centre_of_mass_match_the_regressions(skeleton):
    """van den Berg & Rayner 1995: wing mass 0.0706 M^1.098, centre-of-mass distance 0.287 L^1.140, L = 0.528 M^0.396."""
    bird = skeleton.bird
    sk = bird.skeleton
    assert sk.wing_mass == pytest.approx(0.0706 * bird.mass**1.098, rel=0.05)
    p = poses(skeleton, angles())
    wing = [f"{link}_left" for link in ("upper_arm", "forearm_1", "forearm_2", "hand")]
    com = sum(skeleton.tree.bodies[skeleton.links[n]].mass * p[n].com for n in wing) / sk.wing_mass
    distance = com[Y] - p["upper_arm_left"].origin[Y]
    length = 0.528 * bird.mass**0.396
    assert distance == pytest.approx(0.287 * length**1.140, rel=INERTIA_BAND)


def test_arm_skeleton_is_about_half_the_span(skeleton):
    """The straight arm skeleton (shoulder to the carpometacarpus' tip) spans roughly half the feathered wing."""
    p = poses(skeleton, angles())
    ratio = (p["hand_left"].tip[Y] - p["hand_right"].tip[Y]) / skeleton.bird.reference.span
    assert 0.35 < ratio < 0.7, ratio


# --- PD gains ----------------------------------------------------------------------------------


def test_gains_lie_in_table_2_ranges_and_follow_controlled_dofs(skeleton):
    bird = skeleton.bird
    (k1_lo, k1_hi), (k2_lo, k2_hi) = bird.k1_range, bird.k2_range
    assert skeleton.k1.shape == skeleton.k2.shape == (15,)
    assert numpy.all((k1_lo <= skeleton.k1) & (skeleton.k1 <= k1_hi))
    assert numpy.all((k2_lo <= skeleton.k2) & (skeleton.k2 <= k2_hi))
    for i, dof in enumerate(CONTROLLED):
        joint = dof.removesuffix("_left").removesuffix("_right")
        assert (skeleton.k1[i], skeleton.k2[i]) == (bird.skeleton.gains[joint].k1, bird.skeleton.gains[joint].k2)
    # The shoulder is the stiffest joint, the tail the softest (Table 2's top and bottom).
    k1 = dict(zip(CONTROLLED, skeleton.k1))
    assert k1["shoulder_dihedral_left"] == max(k1.values())
    assert k1["tail_twist"] == min(k1.values())


def test_joint_limits_follow_controlled_dofs(skeleton):
    limits = skeleton.bird.limits
    for i, dof in enumerate(CONTROLLED):
        assert (skeleton.q_lo[i], skeleton.q_hi[i]) == getattr(limits, wingbeat.joint_drive(dof).limit_field)
    assert numpy.all(skeleton.q_lo < skeleton.q_hi)
    # the gains and limits are read-only: a skeleton is shared by the simulators built on it
    for name in ("k1", "k2", "q_lo", "q_hi"):
        array = getattr(skeleton, name)
        assert not array.flags.writeable, name
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_pd_frequencies_suit_the_time_step(skeleton):
    """Each joint: omega dt <= 0.5 and a reasonable damping ratio about its effective inertia."""
    report = []
    for mode in skeleton.pd_modes():
        report.append(f"{mode.dof}: I={mode.inertia:.3g} omega*dt={mode.omega_dt:.3f} zeta={mode.zeta:.2f}")
        assert mode.omega_dt <= OMEGA_DT_MAX, report[-1]
        assert ZETA_RANGE[0] <= mode.zeta <= ZETA_RANGE[1], report[-1]
        # The overdamped root of the joint alone is also resolved.
        assert mode.k2 / mode.inertia * skeleton.bird.time_step <= 2 * OMEGA_DT_MAX, report[-1]
    assert len(report) == 14


def test_effective_inertia_is_at_most_the_subtree_inertia(skeleton):
    q = skeleton.configuration(angles())
    M = mass_matrix(skeleton.tree, q)
    assert numpy.all(skeleton.joint_inertias(q) <= numpy.diag(M)[6:] * (1 + 1e-12))
    assert numpy.all(skeleton.joint_inertias(q) > 0)


def test_coupled_pd_system_suits_the_time_step_over_a_wingbeat(skeleton):
    """The whole bird, joints coupled and trunk free: max |eigenvalue| dt <= 1, neutral and along a beat."""
    bird = skeleton.bird
    params = bird.default_wingbeat()
    configurations = [skeleton.configuration(angles())]
    for t in numpy.linspace(0.0, params.duration, 6, endpoint=False):
        q_star = wingbeat.targets(params, t, bird.limits).q
        configurations.append(skeleton.configuration(q_star))
    for q in configurations:
        assert skeleton.pd_spectral_radius(q) * bird.time_step <= SPECTRAL_DT_MAX


def test_pd_torques(skeleton):
    rng = numpy.random.default_rng(0)
    q = skeleton.configuration(rng.uniform(-1, 1, 15))
    v = rng.normal(size=skeleton.nv)
    q_star, qdot_star = rng.uniform(-1, 1, 15), rng.normal(size=15)
    tau = skeleton.pd_torques(q, v, q_star, qdot_star)
    assert tau.shape == (skeleton.nv,) and numpy.all(tau[:6] == 0)
    for i, dof in enumerate(TREE_DOFS):
        k = skeleton.dof_index(dof)
        want = skeleton.k1[i] * (q_star[i] - q[k + 1]) + skeleton.k2[i] * (qdot_star[i] - v[k])
        assert tau[k] == pytest.approx(want, rel=1e-14)
    # The same expression on CasADi symbols.
    Q, V = casadi.SX.sym("q", skeleton.nq), casadi.SX.sym("v", skeleton.nv)
    S, SD = casadi.SX.sym("s", 15), casadi.SX.sym("sd", 15)
    f = casadi.Function("pd", [Q, V, S, SD], [skeleton.pd_torques(Q, V, S, SD)])
    assert_rel(f(q, v, q_star, qdot_star), tau, 1e-14, "pd torques, CasADi")
    with pytest.raises(ParameterError):
        skeleton.pd_torques(q, v, q_star[:14], qdot_star)


def test_tail_spread_is_a_first_order_lag(skeleton):
    """The massless PD law: d/dt spread = q̇* + (k1/k2)(q* - spread); time constant k2/k1."""
    i = CONTROLLED.index("tail_spread")
    tau = skeleton.k2[i] / skeleton.k1[i]
    assert skeleton.tail_spread_rate(0.1, 0.1, 0.0) == 0.0
    assert skeleton.tail_spread_rate(0.0, 0.5, 0.2) == pytest.approx(0.2 + 0.5 / tau)
    # Explicit Euler at the bird's step converges to the target as exp(-t/tau).
    dt, spread, target = skeleton.bird.time_step, 0.0, 0.8
    n = int(round(tau / dt))
    for _ in range(n):
        spread += dt * skeleton.tail_spread_rate(spread, target, 0.0)
    assert spread == pytest.approx(target * (1 - math.exp(-1)), rel=0.02)
    assert dt < 2 * tau  # the lag is stable under explicit Euler


# --- states and wingbeat poses ------------------------------------------------------------


def test_neutral_state(skeleton):
    state = neutral_state(skeleton, speed=12.0, position=(1.0, 2.0, 3.0))
    assert state.q.shape == (skeleton.nq,) and state.v.shape == (skeleton.nv,)
    assert numpy.array_equal(state.q[:7], [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0])
    assert numpy.all(state.q[7:] == 0) and state.v[0] == 12.0 and numpy.all(state.v[1:] == 0)
    assert state.tail_spread == skeleton.q_lo[CONTROLLED.index("tail_spread")]
    # By name or Bird as well as by Skeleton.
    assert numpy.array_equal(neutral_state(skeleton.bird.name).q, neutral_state(skeleton.bird).q)
    # The defaults: at rest at the origin.
    rest = neutral_state(skeleton)
    assert not rest.v.any() and numpy.array_equal(rest.q[:7], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def test_configuration_round_trip(skeleton):
    a = numpy.random.default_rng(3).uniform(-1, 1, 15)
    q = skeleton.configuration(a, position=(0, 0, 1))
    assert q.shape == (skeleton.nq,)
    assert numpy.array_equal(skeleton.controlled(q, a[-1]), a)


def test_wingbeat_targets_give_finite_kinematics(skeleton):
    bird = skeleton.bird
    params = bird.default_wingbeat()
    t = numpy.linspace(0.0, params.duration, 9)
    targets = wingbeat.targets(params, t, bird.limits)
    for k in range(len(t)):
        q = skeleton.configuration(targets.q[:, k])
        for name, pose in skeleton.link_poses(q).items():
            for field in pose:
                assert numpy.all(numpy.isfinite(field)), name
        # Targets stay within the joint limits the skeleton reports.
        assert numpy.all(targets.q[:, k] >= skeleton.q_lo - 1e-12) and numpy.all(targets.q[:, k] <= skeleton.q_hi + 1e-12)
    # A symmetric beat gives mirror-image poses.
    mid = skeleton.link_poses(skeleton.configuration(wingbeat.targets(params, 0.5 * params.duration, bird.limits).q))
    assert numpy.allclose(MIRROR @ mid["hand_left"].tip, mid["hand_right"].tip, atol=1e-12)


def test_link_poses_on_casadi_match_numpy(skeleton):
    Q = casadi.SX.sym("q", skeleton.nq)
    sym = skeleton.link_poses(Q)
    f = casadi.Function("poses", [Q], [casadi.horzcat(*[getattr(sym[n], k) for n in LINKS for k in ("origin", "tip", "com")])])
    q = skeleton.configuration(numpy.random.default_rng(5).uniform(-1, 1, 15))
    num = skeleton.link_poses(q)
    want = numpy.column_stack([getattr(num[n], k) for n in LINKS for k in ("origin", "tip", "com")])
    assert_rel(f(q), want, 1e-14, "link poses, CasADi")


# --- against Pinocchio ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_forward_dynamics_matches_pinocchio(pin, skeleton, seed):
    tree = skeleton.tree
    model = to_pinocchio(pin, tree)
    data = model.createData()
    rng = numpy.random.default_rng(seed)
    quat = rng.normal(size=4)
    q = skeleton.configuration(rng.uniform(-1.5, 1.5, 15), position=rng.normal(size=3), quaternion=quat / numpy.linalg.norm(quat))
    v = rng.normal(size=tree.nv)
    tau = skeleton.pd_torques(q, v, rng.uniform(-1, 1, 15), rng.normal(size=15))
    # External forces of an aerodynamic size: about the weight on each link.
    f_ext = rng.normal(size=(tree.n_bodies, 6)) * skeleton.bird.mass * 9.81 / 10
    want = pin.aba(model, data, q, v, tau, pin_forces(pin, f_ext))
    assert_rel(forward_dynamics(tree, q, v, tau, f_ext), want, 1e-9, f"aba, {skeleton.bird.name}")
    # And at a wingbeat pose, no external force.
    params = skeleton.bird.default_wingbeat()
    q = skeleton.configuration(wingbeat.targets(params, 0.3 * params.duration, skeleton.bird.limits).q)
    assert_rel(forward_dynamics(tree, q, v, tau), pin.aba(model, data, q, v, tau), 1e-9, "aba at a wingbeat pose")
    # The mass matrix too (Pinocchio's CRBA needs the depth-first order).
    M_pin = pin.crba(model, data, q)
    assert_rel(mass_matrix(tree, q), numpy.triu(M_pin) + numpy.triu(M_pin, 1).T, 1e-9, "mass matrix")


def test_forward_kinematics_matches_pinocchio(pin, skeleton):
    tree = skeleton.tree
    model = to_pinocchio(pin, tree)
    data = model.createData()
    q = skeleton.configuration(numpy.random.default_rng(8).uniform(-1, 1, 15))
    pin.forwardKinematics(model, data, q)
    R, p = forward_kinematics(tree, q)
    for i in range(tree.n_bodies):
        assert_rel(p[i], data.oMi[i + 1].translation, 1e-12, f"p of {tree.names[i]}")
        assert_rel(R[i], data.oMi[i + 1].rotation, 1e-12, f"R of {tree.names[i]}")


# --- a user's bird file ----------------------------------------------------------------------------


def test_a_user_bird_with_changed_masses_builds_a_flying_skeleton(tmp_path):
    """A copy of the eagle with heavier hands and a lighter upper arm: no code change needed."""
    text = bundled_text("eagle")
    text = text.replace('[skeleton.hand]\nlength_m = { value = 0.103,', '[skeleton.hand]\nlength_m = { value = 0.12,')
    for link, mass in (("upper_arm", 0.1), ("hand", 0.08)):
        head = f"[skeleton.{link}]\n"
        start = text.index(head)
        line_start = text.index("mass_kg = { value = ", start)
        line_end = text.index(",", line_start)
        text = text[:line_start] + f"mass_kg = {{ value = {mass}" + text[line_end:]
    text = text.replace('name = "eagle"', 'name = "my_eagle"')
    bird = load_bird(write(tmp_path, text, "my_eagle.toml"))
    assert bird.name == "my_eagle" and bird.skeleton.hand.mass == 0.08 and bird.skeleton.upper_arm.mass == 0.1
    sk = build_skeleton(bird)
    assert sk.tree.total_mass == pytest.approx(3.7, rel=1e-12)  # the trunk takes the rest
    assert sk.lengths["hand_left"] == 0.12
    state = neutral_state(sk, speed=bird.reference.cruise_speed)
    params = bird.default_wingbeat()
    targets = wingbeat.targets(params, 0.0, bird.limits)
    q, v = state.q, state.v
    for _ in range(10):
        tau = sk.pd_torques(q, v, targets.q, targets.qdot)
        q, v = rk4_step(sk.tree, q, v, tau, bird.time_step)
    assert numpy.all(numpy.isfinite(q)) and numpy.all(numpy.isfinite(v))
    assert isinstance(build_tree(write(tmp_path, text, "my_eagle.toml")), type(sk.tree))


def test_box_inertia():
    assert box_inertia(12.0, (1.0, 2.0, 3.0)) == (13.0, 10.0, 5.0)
    a, b, c = box_inertia(1.0, (0.3, 0.2, 0.0))  # a flat plate: Izz = Ixx + Iyy
    assert c == pytest.approx(a + b)


def test_bone_axes_cover_every_link():
    assert set(BONE_AXES) == set(LINKS)
    for axis in BONE_AXES.values():
        assert numpy.linalg.norm(axis) == 1.0


def test_skeleton_imports_no_plotting_or_widgets():
    code = "import sys, workbench.skeleton; print(sorted(m for m in ('matplotlib', 'ipywidgets', 'pyvista') if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", f"workbench.skeleton imported {result.stdout.strip()}"


# --- any skeleton the loader accepts builds a tree ---------------------------------------------

SKELETON_SLOTS = [s for s in SLOTS if s[0] == "skeleton"]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    slot=st.sampled_from(SKELETON_SLOTS),
    value=toml_values | st.floats(-1.0, 1.0) | st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3),
)
def test_any_accepted_skeleton_builds_a_tree(slot, value):
    """A mutated [skeleton] either raises BirdFileError or gives a bird whose tree builds (no other error)."""
    data = copy.deepcopy(EAGLE)
    node = data
    for key in slot[:-1]:
        node = node[key]
    node[slot[-1]] = value
    result = _load_or_bird_file_error(data)
    if not isinstance(result, Exception):
        tree = build_tree(result)
        assert tree.total_mass == pytest.approx(result.mass, rel=1e-12)


# --- what mutation testing showed unchecked (benchmarks/mutation.py) ---------------------
# The Pinocchio checks build their model from the tree, so they cannot see a tree that
# misplaces the bird file's numbers; these read the file's values directly.


def test_mirroring_a_rotation_turns_it_about_the_mirrored_pseudovector():
    """M R(a, θ) M = R(-M a, θ) for the reflection M = diag(1, -1, 1): the right joints' axes."""
    a = numpy.array([0.3, -0.5, 0.8]) / numpy.linalg.norm([0.3, -0.5, 0.8])
    for theta in (0.4, -1.3):
        numpy.testing.assert_allclose(MIRROR @ rotation_about_axis(a, theta) @ MIRROR, rotation_about_axis(mirror_axis(a), theta), atol=1e-14)


def test_tree_places_the_bird_files_links_and_mirrors_the_right_wing(skeleton):
    from workbench.skeleton import _WING_CHAIN

    bird = skeleton.bird
    sk = bird.skeleton
    bodies = {b.name: b for b in skeleton.tree.bodies}
    index = {b.name: i for i, b in enumerate(skeleton.tree.bodies)}
    trunk = bodies["trunk"]
    assert trunk.parent == -1 and numpy.array_equal(trunk.com, numpy.zeros(3)) and trunk.mass == sk.trunk.mass
    parent = "trunk"
    for joint, body, link, placed_by in _WING_CHAIN:
        left, right = bodies[f"{body}_left"], bodies[f"{body}_right"]
        assert skeleton.tree.bodies[left.parent].name == parent and skeleton.tree.bodies[right.parent].name == parent.replace("_left", "_right")
        if placed_by is not None:
            want = (0.0, sk.link(placed_by).length, 0.0)
        elif joint == "shoulder_dihedral":
            want = tuple(sk.trunk.shoulder)
        else:
            want = (0.0, 0.0, 0.0)
        numpy.testing.assert_allclose(left.translation, want, rtol=0, atol=0)
        numpy.testing.assert_allclose(right.translation, MIRROR @ numpy.array(want), rtol=0, atol=0)
        numpy.testing.assert_allclose(left.axis, JOINT_AXES[joint], atol=0)
        numpy.testing.assert_allclose(right.axis, -(MIRROR @ numpy.array(JOINT_AXES[joint])), atol=0)
        if link is None:
            assert left.mass == right.mass == 0.0
        else:
            params = sk.link(link)
            assert left.mass == right.mass == params.mass
            numpy.testing.assert_allclose(left.com, params.com, atol=0)
            numpy.testing.assert_allclose(right.com, MIRROR @ numpy.array(params.com), atol=0)
            numpy.testing.assert_allclose(left.inertia, numpy.diag(params.inertia), atol=0)
        parent = f"{body}_left"
    t1, t2 = bodies["tail_1"], bodies["tail_2"]
    assert t1.parent == index["trunk"] and t2.parent == index["tail_1"]
    numpy.testing.assert_allclose(t1.translation, sk.trunk.tail_root, atol=0)
    numpy.testing.assert_allclose(t2.translation, (-sk.tail_1.length, 0.0, 0.0), atol=0)
    numpy.testing.assert_allclose(t1.com, sk.tail_1.com, atol=0)
    numpy.testing.assert_allclose(t2.com, sk.tail_2.com, atol=0)
    numpy.testing.assert_allclose(t1.axis, JOINT_AXES["tail_bend"], atol=0)
    numpy.testing.assert_allclose(t2.axis, JOINT_AXES["tail_twist"], atol=0)


def test_centre_of_mass_and_trunk_reach_from_the_link_poses(skeleton):
    rng = numpy.random.default_rng(4)
    angles = rng.uniform(skeleton.q_lo, skeleton.q_hi)
    q = numpy.asarray(skeleton.configuration(angles, position=(1.0, -2.0, 0.5)), dtype=float)
    poses = skeleton.link_poses(q)
    masses = {b.name: b.mass for b in skeleton.tree.bodies}
    com = sum(masses[n] * poses[n].com for n in poses) / sum(masses[n] for n in poses)
    numpy.testing.assert_allclose(skeleton.center_of_mass(q), com, rtol=1e-12)
    trunk = poses["trunk"]
    numpy.testing.assert_allclose(trunk.tip, trunk.origin + 0.5 * skeleton.lengths["trunk"] * trunk.bone, rtol=1e-12)


def test_pd_analysis_at_a_given_pose(skeleton):
    """pd_modes / joint_inertias / pd_spectral_radius at a pose other than the neutral one, written out here."""
    rng = numpy.random.default_rng(5)
    q = numpy.asarray(skeleton.configuration(rng.uniform(skeleton.q_lo, skeleton.q_hi)), dtype=float)
    M = mass_matrix(skeleton.tree, q)
    inertia = 1.0 / numpy.diag(numpy.linalg.inv(M))[6:]
    numpy.testing.assert_allclose(skeleton.joint_inertias(q), inertia, rtol=1e-12)
    assert not numpy.allclose(skeleton.joint_inertias(), inertia, rtol=1e-3)  # the pose matters
    modes = skeleton.pd_modes(q)
    assert [m[0] for m in modes] == [d for d in wingbeat.CONTROLLED_DOFS if d != "tail_spread"]
    dt = skeleton.bird.time_step
    for mode in modes:
        i, j = wingbeat.CONTROLLED_DOFS.index(mode[0]), TREE_DOFS.index(mode[0])
        k1, k2, I = skeleton.k1[i], skeleton.k2[i], inertia[j]
        assert tuple(mode[1:]) == pytest.approx((I, k1, k2, math.sqrt(k1 / I), k2 / (2 * math.sqrt(k1 * I)), math.sqrt(k1 / I) * dt), rel=1e-12)
    K, D = numpy.zeros((20, 20)), numpy.zeros((20, 20))
    for i, dof in enumerate(wingbeat.CONTROLLED_DOFS):
        if dof != "tail_spread":
            j = 6 + TREE_DOFS.index(dof)
            K[j, j], D[j, j] = skeleton.k1[i], skeleton.k2[i]
    Minv = numpy.linalg.inv(M)
    A = numpy.block([[numpy.zeros((20, 20)), numpy.eye(20)], [-Minv @ K, -Minv @ D]])
    assert skeleton.pd_spectral_radius(q) == pytest.approx(numpy.abs(numpy.linalg.eigvals(A)).max(), rel=1e-9)
    # the default pose of the analysis is the neutral one
    neutral = neutral_state(skeleton).q
    assert skeleton.pd_spectral_radius() == pytest.approx(skeleton.pd_spectral_radius(neutral), rel=1e-12)
    numpy.testing.assert_allclose(skeleton.joint_inertias(), skeleton.joint_inertias(neutral), rtol=1e-12)


def test_wrong_lengths_are_named(skeleton):
    q = numpy.asarray(skeleton.configuration(numpy.zeros(15)), dtype=float)
    for call, name in (
        (lambda: skeleton.configuration(numpy.zeros(14)), "angles"),
        (lambda: skeleton.pd_torques(q, numpy.zeros(20), numpy.zeros(14), numpy.zeros(15)), "q_star"),
        (lambda: skeleton.pd_torques(q, numpy.zeros(20), numpy.zeros(15), numpy.zeros(16)), "qdot_star"),
    ):
        with pytest.raises(ParameterError, match=rf"^{name}\.shape = "):
            call()
