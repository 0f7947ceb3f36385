"""Articulated-body dynamics: Pinocchio as an independent oracle, physics invariants, errors.

Oracle: Pinocchio (pip package ``pin``, test-only; tested with 4.1.0) builds
the same trees programmatically; ``aba``, ``rnea``, ``crba``, energies and
``integrate`` must agree to 1e-9 relative. Invariants: momentum (no gravity)
and energy (with gravity) under RK4, with the integrator's 4th order; mirror
symmetry. The numpy and CasADi evaluators must agree to 1e-12 relative.
"""

from __future__ import annotations

import os

import casadi
import numpy
import pytest

from workbench.dynamics import (
    ArticulatedTree,
    Body,
    forward_dynamics,
    forward_kinematics,
    integrate_configuration,
    configuration_derivative,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    neutral_configuration,
    potential_energy,
    rk4_step,
    spatial_momentum,
)
from workbench.errors import ParameterError
from workbench.spatial import rotation_about_axis, rotation_to_quat

MIRROR = numpy.diag([1.0, -1.0, 1.0])  # reflection y -> -y (x forward, y left, z up)


# --- trees -------------------------------------------------------------------------


def _random_rotation(rng):
    axis = rng.normal(size=3)
    return rotation_about_axis(axis / numpy.linalg.norm(axis), rng.uniform(-numpy.pi, numpy.pi))


def _random_inertia(rng, scale):
    # Principal moments in [1, 2] obey the triangle inequality.
    R = _random_rotation(rng)
    return scale * R @ numpy.diag(rng.uniform(1.0, 2.0, 3)) @ R.T


def random_tree(seed, n_joints=8, massless=(2,)):
    """A random depth-first tree (Pinocchio's CRBA wants subtrees contiguous)."""
    rng = numpy.random.default_rng(seed)
    bodies = [Body("trunk", -1, 1.5, com=rng.normal(size=3) * 0.05, inertia=_random_inertia(rng, 0.02))]
    path = [0]  # ancestors of the last body, root first
    for i in range(1, n_joints + 1):
        # A massless body (an intermediate of a multi-DOF joint) gets the next body as a child.
        parent = i - 1 if (i - 1) in massless else path[int(rng.integers(0, len(path)))]
        path = path[: path.index(parent) + 1] + [i]
        axis = rng.normal(size=3)
        light = i in massless
        bodies.append(
            Body(
                f"link{i}",
                parent,
                0.0 if light else rng.uniform(0.1, 1.0),
                com=numpy.zeros(3) if light else rng.normal(size=3) * 0.1,
                inertia=numpy.zeros((3, 3)) if light else _random_inertia(rng, 0.01),
                axis=axis / numpy.linalg.norm(axis),
                translation=rng.normal(size=3) * 0.2,
                rotation=_random_rotation(rng),
            )
        )
    return ArticulatedTree(bodies)


def _rod(mass, length, along, radius=0.02):
    """Inertia about the COM of a solid rod of ``length`` along axis ``along`` (0, 1, 2)."""
    moments = numpy.full(3, mass * (3 * radius**2 + length**2) / 12.0)
    moments[along] = 0.5 * mass * radius**2
    return numpy.diag(moments)


def bird_like_tree():
    """An eagle-like 11-link tree (6 + 14 = 20 DOFs of dynamics), mirror-symmetric.

    x forward, y left, z up; total mass 3.7 kg, each arm 0.3 kg. Shoulder:
    dihedral (x), sweep (z), twist (y) through two massless bodies; elbow bend
    (z); forearm twist (y); wrist bend (z); tail bend (y), tail twist (x).
    The right side is the mirror image: placements ``M R M``, centres ``M c``,
    inertias ``M J M`` and axes as pseudovectors ``-M a``, so equal angles on
    both sides give mirror-image poses. (The bird's 21st joint DOF, tail
    spread, moves only massless feathers and is not part of the tree.)
    """
    bodies = [
        Body("trunk", -1, 3.0, com=(0.0, 0.0, -0.01), inertia=numpy.diag([0.0055, 0.0205, 0.0218])),
    ]

    def add(name, parent, mass, com, inertia, axis, translation):
        bodies.append(Body(name, parent, mass, com=com, inertia=inertia, axis=axis, translation=translation))
        return len(bodies) - 1

    for side, s in (("left", 1.0), ("right", -1.0)):
        M = numpy.diag([1.0, s, 1.0])

        def ax(a):  # pseudovector mirror for the right side
            return tuple(numpy.asarray(a) if s > 0 else -(MIRROR @ numpy.asarray(a)))

        zero = numpy.zeros((3, 3))
        p = add(f"{side}_shoulder_dihedral", 0, 0.0, (0, 0, 0), zero, ax((1, 0, 0)), M @ (0.08, 0.06, 0.04))
        p = add(f"{side}_shoulder_sweep", p, 0.0, (0, 0, 0), zero, ax((0, 0, 1)), (0, 0, 0))
        p = add(f"{side}_upper_arm", p, 0.15, M @ (0.0, 0.10, 0.0), M @ _rod(0.15, 0.20, 1) @ M, ax((0, 1, 0)), (0, 0, 0))
        p = add(f"{side}_forearm_1", p, 0.05, M @ (0.0, 0.03, 0.0), M @ _rod(0.05, 0.06, 1) @ M, ax((0, 0, 1)), M @ (0, 0.20, 0))
        p = add(f"{side}_forearm_2", p, 0.04, M @ (0.0, 0.07, 0.0), M @ _rod(0.04, 0.14, 1) @ M, ax((0, 1, 0)), M @ (0, 0.06, 0))
        # The hand carries the primaries: its mass sits behind the leading edge.
        hand_J = M @ (_rod(0.06, 0.25, 1) + numpy.diag([0.0, 2e-4, 2e-4])) @ M
        add(f"{side}_hand", p, 0.06, M @ (-0.04, 0.12, 0.0), hand_J, ax((0, 0, 1)), M @ (0, 0.14, 0))
    t = add("tail_1", 0, 0.06, (-0.03, 0.0, 0.0), _rod(0.06, 0.06, 0, radius=0.04), (0, 1, 0), (-0.18, 0.0, 0.0))
    add("tail_2", t, 0.04, (-0.08, 0.0, 0.0), _rod(0.04, 0.16, 0, radius=0.05), (1, 0, 0), (-0.06, 0.0, 0.0))
    return ArticulatedTree(bodies)


TREES = {f"random{seed}": (lambda seed=seed: random_tree(seed)) for seed in range(4)}
TREES["chain"] = lambda: random_tree(7, n_joints=5, massless=())
TREES["bird"] = bird_like_tree


def random_state(tree, seed, speed=1.0):
    rng = numpy.random.default_rng(seed)
    quat = rng.normal(size=4)
    q = numpy.concatenate([rng.normal(size=3), quat / numpy.linalg.norm(quat), rng.uniform(-1.5, 1.5, tree.n_joints)])
    v = speed * rng.normal(size=tree.nv)
    tau = numpy.concatenate([numpy.zeros(6), rng.normal(size=tree.n_joints)])
    f_ext = rng.normal(size=(tree.n_bodies, 6))
    return q, v, tau, f_ext


# --- the Pinocchio oracle ------------------------------------------------------------


@pytest.fixture(scope="module")
def pin():
    """Pinocchio (pip ``pin``, in the ``test`` extra). In CI its absence is a failure, not a skip."""
    if os.environ.get("CI"):
        import pinocchio

        return pinocchio
    return pytest.importorskip("pinocchio")


def to_pinocchio(pin, tree, gravity=(0.0, 0.0, -9.81)):
    """The same tree as a ``pinocchio.Model``; body i is joint i + 1 (0 is the universe)."""
    model = pin.Model()
    model.gravity = pin.Motion(numpy.asarray(gravity, dtype=float), numpy.zeros(3))
    joint_ids = []
    for b in tree.bodies:
        if b.parent < 0:
            jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), b.name)
        else:
            placement = pin.SE3(numpy.array(b.rotation), numpy.array(b.translation))
            jid = model.addJoint(joint_ids[b.parent], pin.JointModelRevoluteUnaligned(numpy.array(b.axis)), placement, b.name)
        model.appendBodyToJoint(jid, pin.Inertia(b.mass, numpy.array(b.com), numpy.array(b.inertia)), pin.SE3.Identity())
        joint_ids.append(jid)
    return model


def pin_forces(pin, f_ext):
    return [pin.Force.Zero()] + [pin.Force(numpy.asarray(f, dtype=float)) for f in f_ext]


def assert_rel(got, want, rtol, what):
    got, want = numpy.asarray(got, dtype=float).ravel(), numpy.asarray(want, dtype=float).ravel()
    scale = max(1.0, numpy.abs(want).max())
    err = numpy.abs(got - want).max() / scale
    assert err <= rtol, f"{what}: max error {err:.3e} (relative to {scale:.3g}) > {rtol:g}"


@pytest.mark.parametrize("name", list(TREES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forward_dynamics_matches_pinocchio_aba(pin, name, seed):
    tree = TREES[name]()
    model = to_pinocchio(pin, tree)
    data = model.createData()
    q, v, tau, f_ext = random_state(tree, seed)
    want = pin.aba(model, data, q, v, tau, pin_forces(pin, f_ext))
    assert_rel(forward_dynamics(tree, q, v, tau, f_ext), want, 1e-9, "aba with f_ext")
    want = pin.aba(model, data, q, v, tau)
    assert_rel(forward_dynamics(tree, q, v, tau), want, 1e-9, "aba without f_ext")


def test_custom_gravity_matches_pinocchio(pin):
    tree = bird_like_tree()
    gravity = (0.3, -1.0, -3.7)
    model = to_pinocchio(pin, tree, gravity)
    q, v, tau, f_ext = random_state(tree, 5)
    want = pin.aba(model, model.createData(), q, v, tau, pin_forces(pin, f_ext))
    assert_rel(forward_dynamics(tree, q, v, tau, f_ext, gravity=gravity), want, 1e-9, "aba, custom gravity")


@pytest.mark.parametrize("name", list(TREES))
def test_inverse_dynamics_mass_matrix_energies_match_pinocchio(pin, name):
    tree = TREES[name]()
    model = to_pinocchio(pin, tree)
    data = model.createData()
    q, v, tau, f_ext = random_state(tree, 11)
    a = numpy.random.default_rng(3).normal(size=tree.nv)
    assert_rel(inverse_dynamics(tree, q, v, a, f_ext), pin.rnea(model, data, q, v, a, pin_forces(pin, f_ext)), 1e-9, "rnea")
    M_pin = pin.crba(model, data, q)
    M_pin = numpy.triu(M_pin) + numpy.triu(M_pin, 1).T
    assert_rel(mass_matrix(tree, q), M_pin, 1e-9, "mass matrix")
    assert_rel(kinetic_energy(tree, q, v), pin.computeKineticEnergy(model, data, q, v), 1e-9, "kinetic energy")
    assert_rel(potential_energy(tree, q), pin.computePotentialEnergy(model, data, q), 1e-9, "potential energy")
    pin.forwardKinematics(model, data, q)
    R, p = forward_kinematics(tree, q)
    for i in range(tree.n_bodies):
        assert_rel(R[i], data.oMi[i + 1].rotation, 1e-12, f"R of body {i}")
        assert_rel(p[i], data.oMi[i + 1].translation, 1e-12, f"p of body {i}")


def test_integrate_configuration_matches_pinocchio(pin):
    tree = bird_like_tree()
    model = to_pinocchio(pin, tree)
    q, v, _, _ = random_state(tree, 4, speed=3.0)
    for dt in (0.3, 1e-3, 1e-9, 0.0):
        assert_rel(integrate_configuration(q, v, dt), pin.integrate(model, q, v * dt), 1e-12, f"integrate dt={dt}")


@pytest.mark.parametrize("theta", [9e-11 ** 0.5, 0.5, 1.3])
def test_integrate_configuration_on_both_sides_of_its_series_branch_matches_pinocchio(pin, theta):
    """The trunk's SE(3) exponential at rotation angles below (θ² < 1e-10: the series) and above the branch,
    with a 1 m translation so the series' (1 - cos θ)/θ² and (θ - sin θ)/θ³ terms show, against Pinocchio."""
    tree = bird_like_tree()
    model = to_pinocchio(pin, tree)
    q, v, _, _ = random_state(tree, 8)
    dt = 0.01
    v[3:6] = numpy.array([0.48, -0.6, 0.64]) * theta / dt
    v[0:3] = numpy.array([60.0, -30.0, 70.0]) / 100.0 / dt  # |v dt| about 1 m
    assert_rel(integrate_configuration(q, v, dt), pin.integrate(model, q, v * dt), 2e-15, f"integrate theta={theta}")


def test_integrate_configuration_renormalises_the_quaternion(pin):
    tree = bird_like_tree()
    q, v, _, _ = random_state(tree, 9)
    q[3:7] *= 1.001  # drifted off the unit sphere
    got = integrate_configuration(q, v, 0.01)
    assert numpy.linalg.norm(got[3:7]) == pytest.approx(1.0, abs=1e-15)
    unit = q.copy()
    unit[3:7] /= numpy.linalg.norm(unit[3:7])
    numpy.testing.assert_allclose(got, integrate_configuration(unit, v, 0.01), atol=1e-12)


@pytest.mark.parametrize("name", ["bird", "random1"])
def test_spatial_momentum_matches_pinocchios_centroidal_momentum_moved_to_the_origin(pin, name):
    """[L; H_origin] = [h_G.linear; h_G.angular + c x h_G.linear] (Pinocchio's momentum about the COM c); zero at rest."""
    tree = TREES[name]()
    model = to_pinocchio(pin, tree)
    data = model.createData()
    q, v, _, _ = random_state(tree, 12, speed=2.0)
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    c = data.com[0]
    want = numpy.concatenate([hg.linear, hg.angular + numpy.cross(c, hg.linear)])
    assert_rel(spatial_momentum(tree, q, v), want, 1e-10, "spatial momentum")
    assert not numpy.asarray(spatial_momentum(tree, q, numpy.zeros(tree.nv))).any()


def test_bad_sizes_name_the_argument():
    tree = bird_like_tree()
    q, v, _, _ = random_state(tree, 1)
    for call, name in (
        (lambda: inverse_dynamics(tree, q[:-1], v, v), "q"),
        (lambda: inverse_dynamics(tree, q, v[:-1], v), "v"),
        (lambda: inverse_dynamics(tree, q, v, v[:-1]), "vdot"),
        (lambda: kinetic_energy(tree, q[:-1], v), "q"),
        (lambda: kinetic_energy(tree, q, v[:-1]), "v"),
        (lambda: spatial_momentum(tree, q[:-1], v), "q"),
        (lambda: spatial_momentum(tree, q, v[:-1]), "v"),
        (lambda: forward_kinematics(tree, q[:-1]), "q"),
    ):
        with pytest.raises(ParameterError, match=rf"^{name}\.shape = "):
            call()


# --- numpy and CasADi: one equation set, two evaluators ------------------------------


@pytest.mark.parametrize("kind", [casadi.SX, casadi.MX])
@pytest.mark.parametrize("name", ["bird", "random1"])
def test_numpy_and_casadi_evaluators_agree(name, kind):
    tree = TREES[name]()
    Q, V, T = kind.sym("q", tree.nq), kind.sym("v", tree.nv), kind.sym("tau", tree.nv)
    F = kind.sym("f", tree.n_bodies, 6)
    fd = casadi.Function("fd", [Q, V, T, F], [forward_dynamics(tree, Q, V, T, F)])
    step = casadi.Function("step", [Q, V, T], list(rk4_step(tree, Q, V, T, 1e-3)))
    extras = casadi.Function(
        "extras",
        [Q, V],
        [kinetic_energy(tree, Q, V), potential_energy(tree, Q), spatial_momentum(tree, Q, V), integrate_configuration(Q, V, 0.01)],
    )
    for seed in range(3):
        q, v, tau, f_ext = random_state(tree, seed)
        assert_rel(fd(q, v, tau, f_ext), forward_dynamics(tree, q, v, tau, f_ext), 1e-12, "forward dynamics")
        q1, v1 = step(q, v, tau)
        q2, v2 = rk4_step(tree, q, v, tau, 1e-3)
        assert_rel(q1, q2, 1e-12, "rk4 q")
        assert_rel(v1, v2, 1e-12, "rk4 v")
        want = (kinetic_energy(tree, q, v), potential_energy(tree, q), spatial_momentum(tree, q, v), integrate_configuration(q, v, 0.01))
        for got, w, what in zip(extras(q, v), want, ("kinetic", "potential", "momentum", "integrate")):
            assert_rel(got, w, 1e-12, what)


def test_inverse_dynamics_inverts_forward_dynamics():
    tree = bird_like_tree()
    q, v, tau, f_ext = random_state(tree, 9)
    a = forward_dynamics(tree, q, v, tau, f_ext)
    assert_rel(inverse_dynamics(tree, q, v, a, f_ext), tau, 1e-11, "rnea(aba(tau))")
    M = mass_matrix(tree, q)
    assert numpy.allclose(M, M.T, atol=1e-14)
    assert numpy.linalg.eigvalsh(M).min() > 0


# --- physics invariants ---------------------------------------------------------------


def _rollout(tree, q, v, tau, dt, duration, gravity):
    for _ in range(int(round(duration / dt))):
        q, v = rk4_step(tree, q, v, tau, dt, gravity=gravity)
    return q, v


def test_free_flight_conserves_momentum_and_energy_to_fourth_order():
    tree = bird_like_tree()
    q, v, _, _ = random_state(tree, 2, speed=2.0)
    zero, no_gravity = numpy.zeros(tree.nv), (0.0, 0.0, 0.0)
    h0, e0 = spatial_momentum(tree, q, v), kinetic_energy(tree, q, v)
    errors = []
    for dt in (2e-3, 1e-3):
        q1, v1 = _rollout(tree, q, v, zero, dt, 0.5, no_gravity)
        h1 = spatial_momentum(tree, q1, v1)
        assert_rel(h1[:3], h0[:3], 1e-9, f"linear momentum, dt={dt}")
        assert_rel(h1[3:], h0[3:], 1e-9, f"angular momentum, dt={dt}")
        errors.append(abs(kinetic_energy(tree, q1, v1) - e0))
    assert errors[1] < 1e-7 * e0
    assert 10.0 < errors[0] / errors[1] < 25.0, f"energy error ratio {errors[0] / errors[1]:.1f}, expected ~16 (RK4)"


def test_momentum_rate_equals_external_wrench_exactly():
    """d/dt of the world momentum (exact, by CasADi derivatives) = gravity + external wrenches."""
    tree = bird_like_tree()
    Q, V = casadi.SX.sym("q", tree.nq), casadi.SX.sym("v", tree.nv)
    h = spatial_momentum(tree, Q, V)
    dQ, dV = casadi.SX.sym("dq", tree.nq), casadi.SX.sym("dv", tree.nv)
    rate = casadi.Function("rate", [Q, V, dQ, dV], [casadi.jtimes(h, casadi.vertcat(Q, V), casadi.vertcat(dQ, dV))])
    gravity = numpy.array([0.0, 0.0, -9.81])
    for seed in range(3):
        q, v, tau, f_ext = random_state(tree, seed)
        vdot = forward_dynamics(tree, q, v, tau, f_ext, gravity=gravity)
        got = numpy.array(rate(q, v, configuration_derivative(q, v), vdot)).ravel()
        R, p = forward_kinematics(tree, q)
        want = numpy.zeros(6)
        for b, Ri, pi, f in zip(tree.bodies, R, p, f_ext):
            com = pi + Ri @ numpy.array(b.com)
            f_w, n_w = Ri @ f[:3], Ri @ f[3:] + numpy.cross(pi, Ri @ f[:3])
            want += numpy.concatenate([f_w + b.mass * gravity, n_w + numpy.cross(com, b.mass * gravity)])
        # The trunk wrench tau[:6] is zero and joint torques are internal.
        assert_rel(got, want, 1e-11, "momentum rate")


def test_gravity_conserves_total_energy_to_fourth_order():
    tree = bird_like_tree()
    q, v, _, _ = random_state(tree, 6, speed=2.0)
    zero = numpy.zeros(tree.nv)

    def energy(q, v):
        return kinetic_energy(tree, q, v) + potential_energy(tree, q)

    e0 = energy(q, v)
    errors = [abs(energy(*_rollout(tree, q, v, zero, dt, 0.5, (0.0, 0.0, -9.81))) - e0) for dt in (4e-3, 2e-3)]
    assert errors[1] < 1e-6 * abs(e0)
    assert 10.0 < errors[0] / errors[1] < 25.0, f"energy error ratio {errors[0] / errors[1]:.1f}, expected ~16 (RK4)"


def test_mirror_tree_is_mirror_symmetric():
    tree = bird_like_tree()
    left = [i for i, n in enumerate(tree.names) if n.startswith("left")]
    right = [tree.index(tree.names[i].replace("left", "right")) for i in left]
    tail_twist = tree.index("tail_2")
    rng = numpy.random.default_rng(1)
    # The mirror leaves the trunk's body axes x and z and a rotation about y in place.
    angles = numpy.zeros(tree.n_joints)
    rates = numpy.zeros(tree.n_joints)
    torques = numpy.zeros(tree.n_joints)
    for values in (angles, rates, torques):
        values[[i - 1 for i in left]] = rng.uniform(-1.0, 1.0, len(left))
        values[[i - 1 for i in right]] = values[[i - 1 for i in left]]
        values[tree.index("tail_1") - 1] = rng.uniform(-0.5, 0.5)
    pitch = 0.3
    q = numpy.concatenate([(0.4, 0.0, 2.0), rotation_to_quat(rotation_about_axis((0, 1, 0), pitch)), angles])
    v = numpy.concatenate([(8.0, 0.0, -0.5), (0.0, 0.7, 0.0), rates])
    tau = numpy.concatenate([numpy.zeros(6), 0.5 * torques])
    mirrored = (q[1], q[3], q[5], v[1], v[3], v[5])  # y, quat x, quat z, v_y, roll rate, yaw rate
    assert max(map(abs, mirrored)) == 0.0
    for _ in range(100):
        q, v = rk4_step(tree, q, v, tau, 2e-3)
    assert numpy.abs([q[1], q[3], q[5], v[1], v[3], v[5]]).max() <= 1e-9
    assert abs(q[6 + tail_twist]) <= 1e-9
    assert numpy.abs(q[[6 + i for i in left]] - q[[6 + i for i in right]]).max() <= 1e-9
    # Something did move: the test is not trivially satisfied.
    assert numpy.abs(q[[6 + i for i in left]] - angles[[i - 1 for i in left]]).max() > 1e-2
    R, p = forward_kinematics(tree, q)
    for i, j in zip(left, right):
        assert numpy.allclose(MIRROR @ p[i], p[j], atol=1e-9)
        assert numpy.allclose(MIRROR @ R[i] @ MIRROR, R[j], atol=1e-9)


def test_free_body_falls_with_gravity():
    tree = ArticulatedTree([Body("trunk", -1, 2.0, com=(0.1, 0, 0), inertia=numpy.diag([1e-2, 2e-2, 2e-2]))])
    q = neutral_configuration(tree)
    vdot = forward_dynamics(tree, q, numpy.zeros(6), numpy.zeros(6))
    assert numpy.allclose(vdot, [0, 0, -9.81, 0, 0, 0], atol=1e-15)


# --- errors ---------------------------------------------------------------------------


def _trunk(**kw):
    args = dict(name="trunk", parent=-1, mass=1.0, inertia=numpy.diag([1.0, 1.0, 1.0]))
    args.update(kw)
    return Body(**args)


def _link(**kw):
    args = dict(name="wing", parent=0, mass=1.0, inertia=numpy.diag([1.0, 1.0, 1.0]), axis=(0, 0, 1))
    args.update(kw)
    return Body(**args)


@pytest.mark.parametrize(
    "bodies, field",
    [
        ([_trunk(parent=0)], "bodies[0] (trunk).parent"),
        ([_trunk(), _link(parent=1)], "bodies[1] (wing).parent"),
        ([_trunk(), _link(axis=(0, 0, 2))], "bodies[1] (wing).axis"),
        ([_trunk(), _link(rotation=numpy.diag([1.0, 1.0, -1.0]))], "bodies[1] (wing).rotation"),
        ([_trunk(), _link(mass=-1.0)], "bodies[1] (wing).mass"),
        ([_trunk(), _link(inertia=numpy.diag([1.0, 1.0, 0.0]))], "bodies[1] (wing).inertia"),
        ([_trunk(), _link(inertia=numpy.diag([1.0, 1.0, 3.0]))], "bodies[1] (wing).inertia"),
        ([_trunk(), _link(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])], "bodies[1] (wing).inertia"),
        ([_trunk(), _link(mass=0.0, inertia=numpy.zeros((3, 3)))], "bodies[1] (wing).mass"),
        ([_trunk(), _link(), _link()], "bodies[2] (wing).name"),
    ],
)
def test_invalid_trees_name_body_and_field(bodies, field):
    with pytest.raises(ParameterError) as info:
        ArticulatedTree(bodies)
    assert info.value.parameter == field


def test_invalid_body_field_shape():
    with pytest.raises(ParameterError, match=r"wing\.com"):
        _link(com=(0.0, 1.0))


@pytest.mark.parametrize("argument, index", [("q", 3), ("v", 7), ("tau", 9)])
def test_non_finite_state_is_named(argument, index):
    tree = bird_like_tree()
    q, v, tau, _ = random_state(tree, 0)
    state = {"q": q, "v": v, "tau": tau}
    state[argument][index] = numpy.nan
    with pytest.raises(ParameterError) as info:
        forward_dynamics(tree, state["q"], state["v"], state["tau"])
    assert info.value.parameter == f"{argument}[{index}]"


def test_non_finite_external_force_and_wrong_size_are_named():
    tree = bird_like_tree()
    q, v, tau, f_ext = random_state(tree, 0)
    f_ext[3, 4] = numpy.inf
    with pytest.raises(ParameterError, match=r"f_ext\[3, 4\] \(left_upper_arm\)"):
        forward_dynamics(tree, q, v, tau, f_ext)
    with pytest.raises(ParameterError, match=r"tau\.shape"):
        forward_dynamics(tree, q, v, tau[6:])


# --- what mutation testing showed unchecked (benchmarks/mutation.py) ---------------------


def _eagle_state(seed=11):
    from workbench.skeleton import build_tree

    tree = build_tree("eagle")
    rng = numpy.random.default_rng(seed)
    q = neutral_configuration(tree)
    q[7:] = rng.uniform(-0.5, 0.5, tree.nq - 7)
    v = rng.normal(size=tree.nv)
    tau = numpy.concatenate([numpy.zeros(6), rng.normal(size=tree.nv - 6)])
    return tree, q, v, tau, rng


def test_armature_adds_to_the_joint_diagonal_of_the_mass_matrix():
    """(M + diag(0, a)) v̇ = τ - C(q, v): the armature of each joint, written out with M and the bias by RNEA."""
    tree, q, v, tau, rng = _eagle_state()
    a = rng.uniform(1e-4, 1e-3, tree.n_joints)
    M = mass_matrix(tree, q) + numpy.diag(numpy.concatenate([numpy.zeros(6), a]))
    bias = inverse_dynamics(tree, q, v, numpy.zeros(tree.nv))
    numpy.testing.assert_allclose(forward_dynamics(tree, q, v, tau, armature=a), numpy.linalg.solve(M, tau - bias), rtol=1e-9, atol=1e-9)
    numpy.testing.assert_allclose(forward_dynamics(tree, q, v, tau, armature=numpy.zeros(tree.n_joints)), forward_dynamics(tree, q, v, tau), rtol=1e-12, atol=1e-12)
    for bad in (a[:-1], numpy.concatenate([a[:-1], [-1e-3]]), numpy.concatenate([a[:-1], [numpy.nan]])):
        with pytest.raises(ParameterError, match="armature"):
            forward_dynamics(tree, q, v, tau, armature=bad)


def test_external_forces_as_a_list_with_casadi_entries_and_gaps():
    tree, q, v, tau, rng = _eagle_state(12)
    f = rng.normal(size=(tree.n_bodies, 6))
    f[3] = 0.0
    want = forward_dynamics(tree, q, v, tau, f_ext=f)
    sym = casadi.SX.sym("f", 6)
    listed = [None if i == 3 else (sym if i == 5 else f[i]) for i in range(tree.n_bodies)]
    out = forward_dynamics(tree, q, v, tau, f_ext=listed)
    got = numpy.array(casadi.Function("fd", [sym], [out])(f[5])).ravel()
    numpy.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert neutral_configuration(tree)[6] == 1.0 and numpy.all(neutral_configuration(tree)[[3, 4, 5]] == 0.0)


def test_a_casadi_armature_gives_the_numeric_armatures_accelerations():
    """A symbolic armature (a symbolic step length makes stable PD's armature symbolic) traces the same v̇."""
    tree, q, v, tau, rng = _eagle_state(13)
    a = rng.uniform(1e-4, 1e-3, tree.n_joints)
    sym = casadi.SX.sym("a", tree.n_joints)
    out = forward_dynamics(tree, q, v, tau, armature=sym)
    got = numpy.array(casadi.Function("fd", [sym], [out])(a)).ravel()
    want = forward_dynamics(tree, q, v, tau, armature=a)
    numpy.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    assert not numpy.allclose(want, forward_dynamics(tree, q, v, tau), rtol=1e-6)  # the armature matters here
    numpy.testing.assert_array_equal(forward_dynamics(tree, q, v, tau, armature=a.reshape(-1, 1)), want)
    with pytest.raises(ParameterError, match="^armature"):
        forward_dynamics(tree, q, v, tau, armature=casadi.SX.sym("a", tree.n_joints - 1))


def test_rk4_step_matches_a_tight_dop853_solution_to_fifth_order():
    """One RK4 step (dt = 0.5 ms: the random tree's accelerations reach 5e4) against scipy's DOP853 at rtol 1e-12 on the same ODE, dq/dt = configuration_derivative,
    dv/dt = forward_dynamics, with torques, external forces and a custom gravity; halving dt cuts the error ~32x."""
    from scipy.integrate import solve_ivp

    tree = bird_like_tree()
    q, v, tau, f_ext = random_state(tree, 21)
    gravity = (0.4, -0.2, -9.0)

    def rhs(_, y):
        return numpy.concatenate([configuration_derivative(y[: tree.nq], y[tree.nq :]), forward_dynamics(tree, y[: tree.nq], y[tree.nq :], tau, f_ext, gravity)])

    errors = []
    for dt in (5e-4, 2.5e-4):
        ref = solve_ivp(rhs, (0.0, dt), numpy.concatenate([q, v]), method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        ref[3:7] /= numpy.linalg.norm(ref[3:7])
        q1, v1 = rk4_step(tree, q, v, tau, dt, f_ext, gravity)
        errors.append(numpy.abs(numpy.concatenate([q1, v1]) - ref).max())
    assert errors[0] < 1e-4, errors
    assert errors[0] / errors[1] > 16.0, errors  # fifth-order local error: 2^5 = 32


_UNIT_INERTIA = ((0.02, 0.0, 0.0), (0.0, 0.03, 0.0), (0.0, 0.0, 0.04))


def test_bodies_store_plain_floats_and_tuples_and_the_tree_its_frozen_transforms():
    from workbench.spatial import motion_transform

    body = Body("link", 0, 2, com=numpy.array([0.1, 0.0, 0.0]), inertia=numpy.array(_UNIT_INERTIA), translation=[0.0, 0.2, 0.0])
    assert type(body.mass) is float and body.mass == 2.0
    assert all(type(row) is tuple for row in body.inertia) and all(isinstance(x, float) for row in body.inertia for x in row)
    assert body.inertia == _UNIT_INERTIA
    assert body.com == (0.1, 0.0, 0.0) and hash(body) == hash(Body("link", 0, 2.0, com=(0.1, 0.0, 0.0), inertia=_UNIT_INERTIA, translation=(0.0, 0.2, 0.0)))
    tree = bird_like_tree()
    assert isinstance(tree.bodies, tuple) and len(tree.bodies) == tree.n_bodies
    for b, X in zip(tree.bodies, tree.X_tree):
        numpy.testing.assert_array_equal(X, motion_transform(numpy.array(b.rotation), numpy.array(b.translation)))
        assert not X.flags.writeable
    assert not tree.I[1].flags.writeable


def _two_bodies(trunk=None, child=None):
    trunk = trunk or Body("trunk", -1, 1.0, inertia=_UNIT_INERTIA)
    return [trunk, child or Body("child", 0, 0.5, inertia=_UNIT_INERTIA, translation=(0.0, 0.3, 0.0))]


def test_tree_validation_at_its_tolerances():
    """What the tree accepts and rejects, at the 1e-9 tolerances of its checks."""
    # the trunk's axis is ignored
    ArticulatedTree(_two_bodies(trunk=Body("trunk", -1, 1.0, inertia=_UNIT_INERTIA, axis=(0.0, 0.0, 0.0))))
    # a joint rotation 5e-9 off orthonormal is rejected (tolerance 1e-9, tighter than allclose's default)
    R = numpy.eye(3)
    R[0, 1] = 5e-9
    with pytest.raises(ParameterError, match=r"rotation"):
        ArticulatedTree(_two_bodies(child=Body("child", 0, 0.5, inertia=_UNIT_INERTIA, rotation=R)))
    # an inertia 1.5e-9 off symmetric is rejected (atol 1e-9 max(1, |J|))
    J = numpy.array(_UNIT_INERTIA)
    J[0, 1] = J[1, 0] = 0.01
    J[0, 1] += 1.5e-9  # an absolute tolerance: no relative slack on the 0.01
    with pytest.raises(ParameterError, match=r"symmetric"):
        ArticulatedTree(_two_bodies(child=Body("child", 0, 0.5, inertia=J)))
    # the symmetry tolerance grows with a large inertia: 5e-9 off on a 10 kg m^2 body is accepted
    J = numpy.diag([10.0, 10.0, 15.0])
    J[0, 1] = 5e-9
    ArticulatedTree(_two_bodies(child=Body("child", 0, 0.5, inertia=J)))
    # a massless body must have no inertia at all, and the bodies after it are still checked
    with pytest.raises(ParameterError, match=r"zero inertia"):
        ArticulatedTree(_two_bodies(child=Body("child", 0, 0.0, inertia=numpy.diag([0.5, 0.5, 0.5]))))
    bad_after = _two_bodies(child=Body("child", 0, 0.0)) + [Body("grandchild", 1, 0.5, inertia=numpy.diag([0.01, 0.01, 0.05]))]
    with pytest.raises(ParameterError, match=r"triangle inequality"):
        ArticulatedTree(bad_after)
    # principal moments at the triangle limit within 1e-9 relative are accepted
    ArticulatedTree(_two_bodies(child=Body("child", 0, 0.5, inertia=numpy.diag([1.0, 1.0, 2.0 * (1 + 0.5e-9)]))))
    # mass only at the end of a chain, or only below a massless trunk, is enough
    ArticulatedTree(_two_bodies(child=Body("child", 0, 0.0)) + [Body("tip", 1, 0.5, inertia=_UNIT_INERTIA)])
    ArticulatedTree(_two_bodies(trunk=Body("trunk", -1, 0.0)))


def test_columns_and_lists_of_numpy_rows_read_like_flat_arrays():
    tree = bird_like_tree()
    q, v, tau, f_ext = random_state(tree, 14)
    want = forward_dynamics(tree, q, v, tau, f_ext)
    got = forward_dynamics(tree, q.reshape(-1, 1), v.reshape(-1, 1), tau.reshape(-1, 1), [row for row in f_ext])
    assert isinstance(got, numpy.ndarray) and got.shape == want.shape
    numpy.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
