"""The feather model (§4, §4.4): attachment, bending and twist laws, aerodynamic wrenches.

Numbers reported by the feather issue are checked here: counts per row, wing
areas and spans against the reference data, the cruise-glide lift, the bend
equilibria and the explicit-integration bound of the feather law.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy
import pytest

from workbench.birds import available_birds, load_bird
from workbench.dynamics import forward_dynamics, integrate_configuration
from workbench.errors import ParameterError
from workbench.feathers import build_feathers, link_velocities
from workbench.skeleton import build_skeleton
from workbench.wingbeat import CONTROLLED_DOFS

BIRDS = available_birds()
G = 9.81

#: Counts per row (primaries and secondaries per wing), from the reference notes.
COUNTS = {"eagle": (10, 17, 12), "raven": (10, 10, 12), "sparrow": (10, 9, 12)}


@pytest.fixture(scope="module", params=BIRDS)
def model(request):
    bird = load_bird(request.param)
    skeleton = build_skeleton(bird)
    return build_feathers(bird, skeleton)


def _pose(model, elbow=None, wrist=None, shoulder=None, seed=None):
    """A tree q with elbow/wrist (rad) on both wings; random other joints if seed given."""
    sk = model.skeleton
    angles = numpy.zeros(len(CONTROLLED_DOFS))
    if seed is not None:
        rng = numpy.random.default_rng(seed)
        angles = rng.uniform(sk.q_lo, sk.q_hi)
    for side in ("left", "right"):
        if elbow is not None:
            angles[CONTROLLED_DOFS.index(f"elbow_bend_{side}")] = elbow
        if wrist is not None:
            angles[CONTROLLED_DOFS.index(f"wrist_bend_{side}")] = wrist
    return numpy.asarray(sk.configuration(angles), dtype=float)


def _wind(speed, alpha):
    """Still trunk, the air coming at angle of attack alpha (from ahead and below)."""
    return speed * numpy.array([-math.cos(alpha), 0.0, math.sin(alpha)])


def _relax(model, q, wind, spread=math.radians(30), steps=250):
    """Integrate the feather law (trunk fixed) to its equilibrium with explicit Euler at the bird's step."""
    x = model.initial_state()
    v = numpy.zeros(model.skeleton.nv)
    dt = model.bird.time_step
    for _ in range(steps):
        f, rate = model.wrenches(q, v, spread, x, wind)
        x = x + dt * rate
    return x, f, rate


# --- interface ---------------------------------------------------------------------------


def test_interface_shapes(model):
    sk = model.skeleton
    assert model.n_states == len(model.state_names) == len(set(model.state_names))
    x = model.initial_state()
    assert x.shape == (model.n_states,) and not x.any()
    q = _pose(model)
    f, rate = model.wrenches(q, numpy.zeros(sk.nv), 0.5, x, numpy.array([-10.0, 0.0, 1.0]))
    assert f.shape == (sk.tree.n_bodies, 6) and rate.shape == (model.n_states,)
    # Only the feathered links carry a wrench; the massless shoulder bodies none.
    carrying = {sk.tree.index(n) for n in ("hand_left", "hand_right", "forearm_2_left", "forearm_2_right", "tail_2")}
    for i in range(sk.tree.n_bodies):
        assert bool(numpy.any(f[i] != 0)) == (i in carrying), sk.tree.names[i]
    # f_ext plugs into the dynamics.
    vdot = forward_dynamics(sk.tree, q, numpy.zeros(sk.nv), numpy.zeros(sk.nv), f)
    assert numpy.all(numpy.isfinite(vdot))
    p, s, r = COUNTS[model.bird.name]
    K = model.segments
    assert "primary_3_left.bend_1" in model.state_names and "primary_3_left.twist" in model.state_names
    assert "secondary_1_right.bend_%d" % K in model.state_names and "rectrix_6_right.bend_1" in model.state_names
    assert model.n_states == 2 * (p * (K + 1) + s * K) + r * K
    assert model.n_segments == 2 * (p + s) * K + r * K


def test_feather_counts(model):
    p, s, r = COUNTS[model.bird.name]
    assert dict(model.feather_count) == {"primaries": p, "secondaries": s, "rectrices": r}
    K = model.bird.feathers.segments
    assert dict(model.segment_count) == {"primaries": p * K, "secondaries": s * K, "rectrices": r * K}


def test_numpy_and_casadi_agree(model):
    sk = model.skeleton
    q_s, v_s = ca.SX.sym("q", sk.nq), ca.SX.sym("v", sk.nv)
    ts, x_s, w_s = ca.SX.sym("ts"), ca.SX.sym("x", model.n_states), ca.SX.sym("w", 3)
    f_s, r_s = model.wrenches(q_s, v_s, ts, x_s, w_s)
    fn = ca.Function("feathers", [q_s, v_s, ts, x_s, w_s], [f_s, r_s])
    rng = numpy.random.default_rng(3)
    for seed in range(3):
        q = _pose(model, seed=seed)
        quat = rng.normal(size=4)
        q[3:7] = quat / numpy.linalg.norm(quat)
        v = rng.normal(size=sk.nv)
        x = rng.normal(scale=0.1, size=model.n_states)
        wind = rng.normal(scale=5.0, size=3)
        spread = rng.uniform(0.1, 1.2)
        f_np, r_np = model.wrenches(q, v, spread, x, wind)
        f_ca, r_ca = fn(q, v, spread, x, wind)
        scale_f = max(1.0, numpy.abs(f_np).max())
        scale_r = max(1.0, numpy.abs(r_np).max())
        assert numpy.abs(numpy.asarray(f_ca) - f_np).max() <= 1e-12 * scale_f
        assert numpy.abs(numpy.asarray(r_ca).ravel() - r_np).max() <= 1e-12 * scale_r


def test_segment_loads_add_up_to_the_wrenches(model):
    """segment_loads (world, per segment) rotated back and summed per link is wrenches' f_ext."""
    from workbench.dynamics import forward_kinematics

    sk = model.skeleton
    rng = numpy.random.default_rng(11)
    q = _pose(model, seed=5)
    quat = rng.normal(size=4)
    q[3:7] = quat / numpy.linalg.norm(quat)
    v = rng.normal(size=sk.nv)
    v[0] += 10.0
    x = rng.normal(scale=0.05, size=model.n_states)
    wind = rng.normal(scale=2.0, size=3)
    f_ext, _ = model.wrenches(q, v, 0.6, x, wind)
    loads = model.segment_loads(q, v, 0.6, x, wind)
    R, p = forward_kinematics(sk.tree, q)
    want = numpy.zeros_like(f_ext)
    for g in model.groups:
        load = loads[g.name]
        assert load.lift.shape == (g.count, g.segments, 3) and load.angle_of_attack.shape == (g.count, g.segments)
        Rb, pb = numpy.asarray(R[g.body]), numpy.asarray(p[g.body]).reshape(3)
        force = load.force.reshape(-1, 3)
        r = load.centres.reshape(-1, 3) - pb
        want[g.body, :3] += Rb.T @ force.sum(axis=0)
        want[g.body, 3:] += Rb.T @ numpy.cross(r, force).sum(axis=0)
        # lift is perpendicular to the segment's air velocity, drag along it: lift . drag = 0
        assert numpy.abs(numpy.einsum("fki,fki->fk", load.lift, load.drag)).max() <= 1e-9 * max(1.0, numpy.abs(load.force).max()) ** 2
    numpy.testing.assert_allclose(want, f_ext, rtol=1e-10, atol=1e-12 * max(1.0, numpy.abs(f_ext).max()))
    assert len(model.feather_names) == sum(g.count for g in model.groups)
    with pytest.raises(ParameterError):
        model.segment_loads(q, v, 0.6, x[:-1], wind)


def test_primary_twist_unloads_the_vane_on_both_strokes(model):
    """§4, Figure 3: the aerodynamic centre behind the shaft twists the leading edge against the load."""
    bird = model.bird
    q = _pose(model)
    v = numpy.zeros(model.skeleton.nv)
    twist = numpy.array([n.startswith("primary_") and n.endswith(".twist") for n in model.state_names])
    lever = numpy.concatenate([g.lever for g in model.groups if g.twist])
    assert numpy.all(lever < 0)  # the bundled birds' narrow outer vanes
    for alpha, sign in ((math.radians(8), -1.0), (math.radians(-8), 1.0)):  # air from below (downstroke), from above
        _, rate = model.wrenches(q, v, 0.5, model.initial_state(), _wind(bird.reference.cruise_speed, alpha))
        assert numpy.all(sign * rate[twist] > 0), (alpha, rate[twist])


def test_link_velocities_match_finite_differences(model):
    sk = model.skeleton
    rng = numpy.random.default_rng(7)
    q = _pose(model, seed=11)
    v = rng.normal(size=sk.nv)
    h = 1e-6
    poses_p = sk.link_poses(integrate_configuration(q, v, h))
    poses_m = sk.link_poses(integrate_configuration(q, v, -h))
    poses = sk.link_poses(q)
    twists = link_velocities(sk.tree, q, v)
    for name, i in sk.links.items():
        R = poses[name].rotation
        u, w = twists[i]
        v_fd = (poses_p[name].origin - poses_m[name].origin) / (2 * h)
        numpy.testing.assert_allclose(R @ u, v_fd, atol=1e-6)
        dR = (poses_p[name].rotation - poses_m[name].rotation) / (2 * h)
        W = R.T @ dR  # skew(ω) in the body frame
        numpy.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-6)


# --- geometry -------------------------------------------------------------------------------


def test_spread_wing_area_and_span_match_reference(model):
    bird = model.bird
    g = model.geometry(_pose(model), math.radians(30), model.initial_state())
    assert g.wing_area == pytest.approx(bird.reference.wing_area, rel=0.25)
    assert g.span() == pytest.approx(bird.reference.span, rel=0.10)
    for key, s in g.scales.items():
        assert 0.0 < s <= 1.0, key


def test_folding_fans_feathers_in_and_shrinks_the_wing(model):
    lim = model.bird.limits
    x = model.initial_state()
    results = []
    for u in (1.0, 0.5, 0.0):  # spread -> folded
        q = _pose(model, elbow=lim.elbow_bend[0] + u * (lim.elbow_bend[1] - lim.elbow_bend[0]), wrist=lim.wrist_bend[0] + u * (lim.wrist_bend[1] - lim.wrist_bend[0]))
        g = model.geometry(q, math.radians(30), x)
        roots, tips = g.roots["primaries_left"], g.tips["primaries_left"]
        d_first = (tips[0] - roots[0]) / numpy.linalg.norm(tips[0] - roots[0])
        d_last = (tips[-1] - roots[-1]) / numpy.linalg.norm(tips[-1] - roots[-1])
        fan = math.degrees(math.acos(numpy.clip(d_first @ d_last, -1, 1)))
        results.append((fan, g.wing_area, g.scales["primaries_left"], g.scales["secondaries_left"]))
        for key, s in g.scales.items():
            assert 0.0 < s <= 1.0, (u, key)
    fans, areas = [r[0] for r in results], [r[1] for r in results]
    assert fans[0] > fans[1] > fans[2]
    assert areas[0] > areas[1] > areas[2]
    assert results[0][2] > results[2][2] and results[0][3] > results[2][3]  # more overlap when folded


def test_tail_spread_fans_rectrices(model):
    q, x = _pose(model), model.initial_state()
    areas = [model.geometry(q, math.radians(a), x).areas["rectrices"] for a in (5, 30, 70)]
    assert areas[0] < areas[1] < areas[2]
    g = model.geometry(q, math.radians(70), x)
    tips = g.tips["rectrices_left"]
    assert numpy.all(numpy.diff(tips[:, 1]) > 0)  # fanned outward in order on the left half


# --- loads and the feather law ------------------------------------------------------------


def test_uniform_stream_lifts_and_bends_feathers_up(model):
    bird, sk = model.bird, model.skeleton
    q = _pose(model)
    wind = _wind(bird.reference.cruise_speed, math.radians(6))
    f, rate = model.wrenches(q, numpy.zeros(sk.nv), math.radians(30), model.initial_state(), wind)
    poses = sk.link_poses(q)
    total = sum(poses[n].rotation @ f[i, :3] for n, i in sk.links.items())
    assert total[2] > 0
    bends = numpy.array(["bend" in n for n in model.state_names])
    wing = numpy.array(["rectrix" not in n for n in model.state_names])
    assert numpy.all(rate[bends & wing] > 0)  # at 6 deg every wing segment is lifted
    x, f, rate = _relax(model, q, wind)
    assert numpy.abs(rate).max() < 1e-3  # settled
    names = model.state_names
    K = model.segments
    tip = math.degrees(sum(x[names.index(f"primary_7_left.bend_{j + 1}")] for j in range(K)))
    assert 0.0 < tip < 30.0  # up, by a few degrees (tens at most)
    # At rest the tip segment's spring k (1 + (θ/θ_ref)²) θ balances the moment of the segment's
    # aerodynamic force about its root edge, computed here from the world-frame load and geometry.
    # k of the tip segment: the row's k0 scaled by the feather's w l² against the row's largest.
    rp = bird.feathers.row("primaries")
    wl2 = numpy.array(rp.widths) * numpy.array(rp.lengths) ** 2
    i = 6  # primary 7
    k_tip = rp.bend_stiffness * wl2[i] / wl2.max()
    theta = x[names.index(f"primary_7_left.bend_{K}")]
    spread = math.radians(30)
    load = model.segment_loads(q, numpy.zeros(sk.nv), spread, x, wind)["primaries_left"]
    c0, c1, _, c3 = model.geometry(q, spread, x).corners["primaries_left"][i, K - 1]
    e = (c1 - c0) / numpy.linalg.norm(c1 - c0)  # the bent tip segment's shaft
    n = numpy.cross(e, c3 - c0)
    n = numpy.sign(n[2]) * n / numpy.linalg.norm(n)  # its dorsal normal (up: a spread, level wing)
    axis = numpy.cross(e, n)  # bending by +θ turns the shaft toward the dorsal side
    force = load.force[i, K - 1]
    moment = numpy.cross(load.centres[i, K - 1] - c0, force) @ axis
    assert theta > 0 and moment > 0
    assert k_tip * (1 + (theta / rp.bend_stiffening) ** 2) * theta == pytest.approx(moment, rel=1e-3)


def test_mirror_symmetry(model):
    bird, sk = model.bird, model.skeleton
    q = _pose(model, elbow=-0.6, wrist=-0.4)
    x, f, _ = _relax(model, q, _wind(bird.reference.cruise_speed, math.radians(4)), steps=50)
    names = model.state_names
    for i, n in enumerate(names):
        if "_left." in n:
            assert x[i] == pytest.approx(x[names.index(n.replace("_left.", "_right."))], abs=1e-12)
    poses = sk.link_poses(q)
    F = numpy.zeros(3)
    M = numpy.zeros(3)
    origin = poses["trunk"].origin
    for n, i in sk.links.items():
        R, p = poses[n].rotation, poses[n].origin
        fw, mw = R @ f[i, :3], R @ f[i, 3:]
        F += fw
        M += mw + numpy.cross(p - origin, fw)
    scale = numpy.abs(F).max()
    assert abs(F[1]) < 1e-10 * scale
    assert abs(M[0]) < 1e-10 * scale and abs(M[2]) < 1e-10 * scale


def test_zero_airspeed_gives_zero_wrench(model):
    sk = model.skeleton
    q = _pose(model)
    x = numpy.random.default_rng(0).normal(scale=0.1, size=model.n_states)
    f, rate = model.wrenches(q, numpy.zeros(sk.nv), 0.5, x, numpy.zeros(3))
    assert numpy.all(f == 0) and numpy.all(numpy.isfinite(rate))
    # the springs still relax the feathers toward 0
    assert numpy.all(rate * x <= 0)
    # and the CasADi graph has finite derivatives there
    x_s, w_s = ca.SX.sym("x", model.n_states), ca.SX.sym("w", 3)
    f_s, r_s = model.wrenches(ca.DM(q), ca.DM.zeros(sk.nv), 0.5, x_s, w_s)
    jac = ca.Function("j", [x_s, w_s], [ca.jacobian(ca.vertcat(ca.vec(f_s), r_s), ca.vertcat(x_s, w_s))])
    assert numpy.all(numpy.isfinite(numpy.asarray(jac(x, numpy.zeros(3)))))


def gliding_ratios(model, alphas_deg=(-4, -2, 0, 2, 4, 6)):
    """Lift (world z force) / weight at the cruise speed, straight spread wings, feathers at equilibrium."""
    bird = model.bird
    q = _pose(model)
    out = {}
    for a in alphas_deg:
        _, f, _ = _relax(model, q, _wind(bird.reference.cruise_speed, math.radians(a)), steps=150)
        poses = model.skeleton.link_poses(q)
        total = sum(poses[n].rotation @ f[i, :3] for n, i in model.skeleton.links.items())
        out[a] = total[2] / (bird.mass * G)
    return out


def test_gliding_lift_rises_with_the_angle_and_carries_the_weight_below_stall(model):
    """Below stall lift grows with the angle of attack and, at the cruise speed, reaches the weight by 6°.

    The magnitude is checked against a strip-theory sum in tests/test_physics_refs.py.
    """
    ratios = gliding_ratios(model)
    values = [ratios[a] for a in sorted(ratios)]
    assert numpy.all(numpy.diff(values) > 0.05), ratios
    assert ratios[-4] < 0.1 < 0.9 < ratios[6] < 3.0, ratios  # zero lift near -4° (cl = 0 at -5°)


def test_explicit_step_resolves_the_feather_law(model):
    """dt times the spectral radius of d(rate)/d(state) at the cruise equilibrium is well below 1."""
    bird = model.bird
    q = _pose(model)
    wind = _wind(bird.reference.cruise_speed, math.radians(2))
    x, _, _ = _relax(model, q, wind)
    J = model.feather_jacobian(q, numpy.zeros(model.skeleton.nv), math.radians(30), x, wind)
    eig = numpy.linalg.eigvals(J)
    assert eig.real.max() < 0  # stable (no aeroelastic divergence)
    assert numpy.abs(eig).max() * bird.time_step < 0.5
    for row in ("primaries", "secondaries", "rectrices"):
        rp = bird.feathers.row(row)
        assert bird.time_step / rp.bend_time_constant <= 0.1 + 1e-12
        if rp.twist_time_constant is not None:
            assert bird.time_step / rp.twist_time_constant <= 0.1 + 1e-12


# --- NoFeathers: the model without aerodynamic surfaces (FeatherModelProtocol) --------------


class _OneStateFeathers:
    """A NoFeathers subclass with one feather state (tests only): the base traces whatever wrenches gives."""

    @staticmethod
    def make(skeleton):
        from workbench.feathers import NoFeathers

        class OneState(NoFeathers):
            n_states = 1
            state_names = ("flap.bend_1",)
            feather_names = ("flap",)

            def wrenches(self, q, v, tail_spread, feather_state, wind_w):
                # trunk force (v_x, 2 s, 0), moment 0; rate 3 f - w_z (numpy and CasADi alike)
                if ca.SX in {type(a) for a in (q, v, tail_spread, feather_state, wind_w)}:
                    rows = [ca.horzcat(v[0], 2 * tail_spread, 0, 0, 0, 0)] + [ca.SX.zeros(1, 6)] * (self.n_bodies - 1)
                    return ca.vertcat(*rows), 3 * feather_state[0] - wind_w[2]
                f = numpy.zeros((self.n_bodies, 6))
                f[0, :2] = v[0], 2 * tail_spread
                return f, numpy.array([3 * feather_state[0] - wind_w[2]])

        return OneState(skeleton)


def test_no_feathers_gives_no_states_and_no_force():
    from workbench.feathers import FeatherModelProtocol, NoFeathers

    sk = build_skeleton("sparrow")
    model = NoFeathers(sk)
    assert isinstance(model, FeatherModelProtocol)
    assert repr(model) == "NoFeathers('sparrow')"
    assert model.n_states == 0 and model.state_names == () and model.feather_names == ()
    assert model.n_bodies == sk.tree.n_bodies
    assert model.initial_state().shape == (0,)
    q, v = numpy.asarray(sk.configuration(numpy.zeros(len(CONTROLLED_DOFS))), dtype=float), numpy.ones(sk.nv)
    wind = numpy.array([-3.0, 1.0, 2.0])
    f, rate = model.wrenches(q, v, 0.4, numpy.zeros(0), wind)
    assert f.shape == (sk.tree.n_bodies, 6) and not f.any() and rate.shape == (0,)
    f, rate, stiffness = model.evaluate(q, v, 0.4, numpy.zeros(0), wind)
    assert f.shape == (sk.tree.n_bodies, 6) and not f.any() and rate.shape == (0,) and stiffness.shape == (0,)
    assert model.backward_speeds(q, v, 0.4, numpy.zeros(0), wind).shape == (0,)
    f_s, rate_s = model.wrenches(ca.SX.sym("q", sk.nq), ca.SX.sym("v", sk.nv), ca.SX.sym("s"), ca.SX.sym("f", 0), ca.SX.sym("w", 3))
    assert isinstance(f_s, ca.SX) and f_s.shape == (sk.tree.n_bodies, 6) and rate_s.shape == (0, 1)
    fn = model.casadi_function()
    assert fn is model.casadi_function()  # built once
    assert fn.name() == "feather_wrenches"
    assert fn.name_in() == ["q", "v", "tail_spread", "feather_state", "wind_w"]
    assert fn.name_out() == ["f_ext", "feather_rate", "feather_stiffness", "backward_speed_sq_max"]
    out = fn(q, v, 0.4, numpy.zeros(0), wind)
    assert out[0].shape == (sk.tree.n_bodies, 6) and not numpy.asarray(out[0]).any()
    assert out[1].shape == (0, 1) and out[2].shape == (0, 1) and out[3].shape == (1, 1) and float(out[3]) == 0.0


def test_a_no_feathers_subclass_is_traced_and_evaluated_through_its_wrenches():
    sk = build_skeleton("sparrow")
    model = _OneStateFeathers.make(sk)
    assert model.initial_state().shape == (1,) and not model.initial_state().any()
    q = numpy.asarray(sk.configuration(numpy.zeros(len(CONTROLLED_DOFS))), dtype=float)
    v = numpy.arange(sk.nv, dtype=float) + 1.5
    wind = numpy.array([0.0, 0.0, 0.25])
    f, rate, stiffness = model.evaluate(q, v, 0.4, numpy.array([2.0]), wind)
    assert f[0, 0] == 1.5 and f[0, 1] == 0.8 and not f[1:].any()
    assert rate.tolist() == [5.75] and stiffness.tolist() == [0.0]
    assert model.backward_speeds(q, v, 0.4, numpy.array([2.0]), wind).tolist() == [0.0]
    f_c, rate_c, stiff_c, b2 = model.casadi_function()(q, v, 0.4, 2.0, wind)
    numpy.testing.assert_array_equal(numpy.asarray(f_c), f)
    assert rate_c.shape == (1, 1) and float(rate_c) == 5.75
    assert stiff_c.shape == (1, 1) and float(stiff_c) == 0.0 and float(b2) == 0.0
