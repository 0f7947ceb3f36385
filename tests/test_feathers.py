"""The feather model (§4, §4.4): attachment, bending and twist laws, aerodynamic wrenches.

Numbers reported by the feather issue are checked here: counts per row, wing
areas and spans against the reference data, the cruise-glide lift, the bend
equilibria and the explicit-integration bound of the feather law.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import casadi as ca
import numpy
import pytest

from workbench.birds import available_birds, load_bird
from workbench.dynamics import forward_dynamics, integrate_configuration
from workbench.errors import ParameterError
from workbench.feathers import build_feathers, link_velocities, wing_spread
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


def test_feather_names_are_the_state_names_feathers_and_the_casadi_function_is_named(model):
    """One name per feather, numbered from 1 like the state names; casadi_function's names are the protocol's."""
    from_states = tuple(dict.fromkeys(n.split(".")[0] for n in model.state_names))
    assert model.feather_names == from_states
    assert model.feather_names[0] == "primary_1_left" and "rectrix_1_right" in model.feather_names
    fn = model.casadi_function()
    assert fn is model.casadi_function()  # built once
    assert fn.name() == "feather_wrenches"
    assert fn.name_in() == ["q", "v", "tail_spread", "feather_state", "wind_w"]
    assert fn.name_out() == ["f_ext", "feather_rate", "feather_stiffness", "backward_speed_sq_max"]


def test_feather_counts(model):
    p, s, r = COUNTS[model.bird.name]
    assert dict(model.feather_count) == {"primaries": p, "secondaries": s, "rectrices": r}
    K = model.bird.feathers.segments
    assert dict(model.segment_count) == {"primaries": p * K, "secondaries": s * K, "rectrices": r * K}
    name = model.bird.name
    assert repr(model) == f"FeatherModel({name!r}: primaries {p}, secondaries {s}, rectrices {r}; {model.n_segments} segments, {model.n_states} states)"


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


def _state_args(model, seed):
    """Keyword arguments of evaluate / wrenches / backward_speeds: a random pose, motion, feather state and wind."""
    sk = model.skeleton
    rng = numpy.random.default_rng(seed)
    q = _pose(model, seed=seed)
    quat = rng.normal(size=4)
    q[3:7] = quat / numpy.linalg.norm(quat)
    v = rng.normal(size=sk.nv)
    v[0] -= 8.0
    return dict(q=q, v=v, tail_spread=rng.uniform(0.2, 1.0), feather_state=rng.normal(scale=0.05, size=model.n_states), wind_w=rng.normal(scale=3.0, size=3))


def _symbol_like(name, value):
    return ca.SX.sym(name) if numpy.ndim(value) == 0 else ca.SX.sym(name, numpy.size(value))


@pytest.mark.parametrize("symbolic", ["q", "v", "tail_spread", "feather_state", "wind_w"])
def test_evaluate_traces_when_any_one_input_is_symbolic(model, symbolic):
    """One CasADi argument (the rest numpy) makes evaluate trace: three CasADi outputs with the numpy path's numbers."""
    args = _state_args(model, seed=4)
    f_np, rate_np, stiffness_np = model.evaluate(**args)
    sym = _symbol_like(symbolic, args[symbolic])
    out = model.evaluate(**dict(args, **{symbolic: sym}))
    assert len(out) == 3 and all(isinstance(o, ca.SX) for o in out), [type(o) for o in out]
    f_ca, rate_ca, stiffness_ca = ca.Function("evaluate", [sym], list(out))(args[symbolic])
    scale_f, scale_r = max(1.0, numpy.abs(f_np).max()), max(1.0, numpy.abs(rate_np).max())
    assert numpy.abs(numpy.asarray(f_ca) - f_np).max() <= 1e-12 * scale_f
    assert numpy.abs(numpy.asarray(rate_ca).ravel() - rate_np).max() <= 1e-12 * scale_r
    numpy.testing.assert_allclose(numpy.asarray(stiffness_ca).ravel(), stiffness_np, rtol=1e-12)
    assert numpy.all(stiffness_np > 0)
    # wrenches alike: two CasADi outputs with the numpy numbers
    f_w, rate_w = model.wrenches(**dict(args, **{symbolic: sym}))
    assert isinstance(f_w, ca.SX) and isinstance(rate_w, ca.SX), (type(f_w), type(rate_w))
    f_ca, rate_ca = ca.Function("wrenches", [sym], [f_w, rate_w])(args[symbolic])
    assert numpy.abs(numpy.asarray(f_ca) - f_np).max() <= 1e-12 * scale_f
    assert numpy.abs(numpy.asarray(rate_ca).ravel() - rate_np).max() <= 1e-12 * scale_r


@pytest.mark.parametrize("kind", [ca.SX, ca.MX])
def test_wrenches_take_casadi_rows_as_well_as_columns(model, kind):
    """CasADi vectors given as rows (1, n): the traced wrenches are the numpy path's, for SX and MX alike."""
    args = _state_args(model, seed=8)
    f_np, rate_np = model.wrenches(**args)
    names = ("q", "v", "feather_state", "wind_w")
    rows = {name: kind.sym(name, 1, numpy.size(args[name])) for name in names}
    f_sym, rate_sym = model.wrenches(**dict(args, **rows))
    assert isinstance(f_sym, kind) and isinstance(rate_sym, kind), (type(f_sym), type(rate_sym))
    assert rate_sym.shape == (model.n_states, 1)
    traced = ca.Function("wrenches_of_rows", [rows[n] for n in names], [f_sym, rate_sym])
    f_ca, rate_ca = traced(*(numpy.reshape(args[n], (1, -1)) for n in names))
    scale_f, scale_r = max(1.0, numpy.abs(f_np).max()), max(1.0, numpy.abs(rate_np).max())
    assert numpy.abs(numpy.asarray(f_ca) - f_np).max() <= 1e-12 * scale_f
    assert numpy.abs(numpy.asarray(rate_ca).ravel() - rate_np).max() <= 1e-12 * scale_r
    # a matrix of the right number of entries is not a vector
    with pytest.raises(ParameterError, match=r"^q\.shape = "):
        model.wrenches(**dict(args, q=kind.sym("q", 3, 7)))


def test_the_traced_step_calls_no_numpy_function_on_casadi_values(model):
    """casadi 3.7 lets numpy functions run on CasADi values with a FutureWarning (legacy results that are to
    change): tracing the step (the overlap scales of bent tips included) must never lean on that."""
    fresh = build_feathers(model.bird, model.skeleton)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        fresh.casadi_function()


def test_numpy_columns_are_read_as_flat_vectors(model):
    """Every numpy entry point flattens its vectors: (n, 1) columns give what (n,) vectors give."""
    args = _state_args(model, seed=6)
    cols = {k: (a if k == "tail_spread" else numpy.reshape(a, (-1, 1))) for k, a in args.items()}
    for flat, col in zip(model.evaluate(**args), model.evaluate(**cols)):
        numpy.testing.assert_array_equal(col, flat)
    numpy.testing.assert_array_equal(model.backward_speeds(**cols), model.backward_speeds(**args))
    geometry_flat = model.geometry(args["q"], args["tail_spread"], args["feather_state"])
    geometry_col = model.geometry(cols["q"], cols["tail_spread"], cols["feather_state"])
    for name, want in geometry_flat.corners.items():
        numpy.testing.assert_array_equal(geometry_col.corners[name], want, err_msg=name)
    loads_flat, loads_col = model.segment_loads(**args), model.segment_loads(**cols)
    for name, want in loads_flat.items():
        for field in ("centres", "lift", "drag", "angle_of_attack"):
            numpy.testing.assert_array_equal(getattr(loads_col[name], field), getattr(want, field), err_msg=f"{name}.{field}")


def test_backward_speed_is_the_end_segment_speed_along_its_shaft(model):
    """§5.1's b_j, by hand: a translating bird (no rotation, joints at rest) in still air moves every point at V,
    so b_j = max(V · s_j, 0), s_j the unit shaft of feather j's end segment from :meth:`FeatherModel.geometry`."""
    sk = model.skeleton
    q, spread = _pose(model), 0.5
    x = numpy.random.default_rng(2).normal(scale=0.1, size=model.n_states)
    shafts = model.geometry(q, spread, x).shafts
    ends = numpy.concatenate([shafts[g.name][:, -1] - shafts[g.name][:, -2] for g in model.groups])
    ends /= numpy.linalg.norm(ends, axis=1, keepdims=True)
    for V in ([-6.0, 1.0, -2.0], [9.0, -3.0, 4.0], [0.5, 7.0, 0.0]):
        v = numpy.zeros(sk.nv)
        v[:3] = V  # identity trunk orientation: trunk frame = world
        want = numpy.maximum(ends @ numpy.array(V), 0.0)
        got = model.backward_speeds(q, v, spread, x, numpy.zeros(3))
        assert got.dtype == float and got.shape == (len(model.feather_names),)
        numpy.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
        assert (want > 0).any() and (want == 0).any()  # both branches of the max
        # the compiled step's fourth output is the largest b_j²
        b2 = model.casadi_function()(q, v, spread, x, numpy.zeros(3))[3]
        assert float(b2) == pytest.approx(want.max() ** 2, rel=1e-10)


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


def _check_link_velocities(model, got, want, err):
    for i, ((u, w), (u0, w0)) in enumerate(zip(got, want)):
        numpy.testing.assert_allclose(numpy.asarray(u).ravel(), u0, rtol=1e-12, atol=1e-14, err_msg=f"{err}: u of body {i}")
        numpy.testing.assert_allclose(numpy.asarray(w).ravel(), w0, rtol=1e-12, atol=1e-14, err_msg=f"{err}: w of body {i}")


def _traced_link_velocities(model, syms, values, q, v):
    twists = link_velocities(model.skeleton.tree, q, v)
    flat = [a for uw in twists for a in uw]
    assert all(isinstance(a, (ca.SX, ca.DM)) and a.shape == (3, 1) for a in flat)  # DM: the trunk's, from numeric v
    out = ca.Function("twists", syms, flat)(*values)
    return list(zip(out[0::2], out[1::2]))


def _link_velocity_state(model):
    rng = numpy.random.default_rng(9)
    q, v = _pose(model, seed=13), rng.normal(size=model.skeleton.nv)
    return q, v, link_velocities(model.skeleton.tree, q, v)


def test_link_velocities_take_casadi_rows_and_numpy_columns(model):
    """q and v as CasADi rows (1, n), or as numpy columns (n, 1): the flat numpy twists."""
    sk = model.skeleton
    q, v, want = _link_velocity_state(model)
    q_row, v_row = ca.SX.sym("q", 1, sk.nq), ca.SX.sym("v", 1, sk.nv)
    _check_link_velocities(model, _traced_link_velocities(model, [q_row, v_row], [q[None, :], v[None, :]], q_row, v_row), want, "rows")
    from_columns = link_velocities(sk.tree, q[:, None], v[:, None])
    assert all(numpy.shape(a) == (3,) for uw in from_columns for a in uw)  # numpy (3,) each, as documented
    _check_link_velocities(model, from_columns, want, "numpy columns")


def test_link_velocities_take_a_numpy_input_beside_a_casadi_one(model):
    """Either of q, v symbolic and the other numpy: the numpy twists (this raised IndexError before 2026-12-23)."""
    sk = model.skeleton
    q, v, want = _link_velocity_state(model)
    q_s, v_s = ca.SX.sym("q", sk.nq), ca.SX.sym("v", sk.nv)
    _check_link_velocities(model, _traced_link_velocities(model, [q_s], [q], q_s, v), want, "q symbolic")
    _check_link_velocities(model, _traced_link_velocities(model, [v_s], [v], q, v_s), want, "v symbolic")


def test_wing_spread_is_the_smoothstep_of_the_mean_relative_elbow_and_wrist_bend(model):
    """σ = smoothstep(clip((e + w) / 2, 0, 1)), e and w the elbow and wrist bends relative to their limits,
    smoothstep(s) = 3 s² - 2 s³: by hand at s = 0, 1/4, 1/2, 1 and beyond the limits."""
    lim = model.bird.limits
    (e_lo, e_hi), (w_lo, w_hi) = lim.elbow_bend, lim.wrist_bend
    cases = [  # (elbow fraction, wrist fraction, σ)
        (0.0, 0.0, 0.0),
        (0.5, 0.0, 0.15625),  # s = 1/4: 3/16 - 2/64
        (0.0, 1.0, 0.5),  # s = 1/2, the elbow and the wrist counted alike
        (1.0, 0.0, 0.5),
        (0.75, 0.25, 0.5),
        (1.0, 1.0, 1.0),
        (1.4, 1.4, 1.0),  # beyond the spread limits: clipped, still fully spread
        (-0.4, -0.4, 0.0),
    ]
    for fe, fw, sigma in cases:
        q = _pose(model, elbow=e_lo + fe * (e_hi - e_lo), wrist=w_lo + fw * (w_hi - w_lo))
        for side in ("left", "right"):
            assert wing_spread(q, model.skeleton, side) == pytest.approx(sigma, abs=1e-12), (fe, fw, side)


def test_a_primarys_twist_turns_its_vane_like_as_much_more_incidence(model):
    """§4, Figure 3: the twist ψ turns a primary's vane about its shaft as the incidence does, ψ added to it:
    primaries twisted by ψ are the vanes of a bird whose primaries' incidences are all ψ larger."""
    psi = 0.2
    bird = model.bird
    rp = bird.feathers.primaries
    more = dataclasses.replace(rp, incidence_folded=tuple(a + psi for a in rp.incidence_folded),
                               incidence_spread=tuple(a + psi for a in rp.incidence_spread))
    turned = build_feathers(dataclasses.replace(bird, feathers=dataclasses.replace(bird.feathers, primaries=more)), model.skeleton)
    x = model.initial_state()
    x[[i for i, name in enumerate(model.state_names) if name.startswith("primary_") and name.endswith(".twist")]] = psi
    for elbow in (None, 0.3):
        q = _pose(model, elbow=elbow)
        twisted, by_incidence = model.geometry(q, 0.5, x), turned.geometry(q, 0.5, turned.initial_state())
        for side in ("left", "right"):
            name = f"primaries_{side}"
            numpy.testing.assert_allclose(twisted.corners[name], by_incidence.corners[name], rtol=1e-12, atol=1e-15, err_msg=name)
        untwisted = model.geometry(q, 0.5, model.initial_state())
        assert numpy.abs(untwisted.corners["primaries_left"] - twisted.corners["primaries_left"]).max() > 1e-3


def test_spread_wing_area_and_span_match_reference(model):
    bird = model.bird
    g = model.geometry(_pose(model), math.radians(30), model.initial_state())
    assert g.wing_area == pytest.approx(bird.reference.wing_area, rel=0.25)
    assert g.span() == pytest.approx(bird.reference.span, rel=0.10)
    for key, s in g.scales.items():
        assert 0.0 < s <= 1.0, key


def test_segment_corners_are_rectangles_of_the_bird_files_lengths_and_widths(model):
    """§4: each vane segment is a flat rectangle, l/K along the (bent) shaft and the feather's width across,
    with ``outer_vane_fraction`` of the width (primaries; half for the others) on the outer side of the shaft."""
    q = _pose(model, seed=9)
    x = numpy.random.default_rng(9).normal(scale=0.1, size=model.n_states)
    g_all = model.geometry(q, 0.7, x)
    K = model.segments
    for g in model.groups:
        rp = model.bird.feathers.row(g.row)
        length, width = numpy.array(rp.lengths)[:, None] / K, numpy.array(rp.widths)[:, None]
        outer = rp.outer_vane_fraction if g.row == "primaries" else 0.5
        c = g_all.corners[g.name]  # (F, K, 4, 3): root-outer, tip-outer, tip-inner, root-inner
        shaft = g_all.shafts[g.name]  # (F, K + 1, 3)
        norm = lambda a: numpy.linalg.norm(a, axis=-1)  # noqa: E731
        for a, b, want in ((1, 0, length), (2, 3, length), (0, 3, width), (1, 2, width)):
            numpy.testing.assert_allclose(norm(c[:, :, a] - c[:, :, b]), numpy.broadcast_to(want, (g.count, K)), rtol=1e-12, err_msg=f"{g.name} {a}-{b}")
        numpy.testing.assert_allclose(c[:, :, 1] - c[:, :, 0], c[:, :, 2] - c[:, :, 3], atol=1e-14)
        assert numpy.abs(numpy.einsum("fki,fki->fk", c[:, :, 1] - c[:, :, 0], c[:, :, 3] - c[:, :, 0])).max() < 1e-14
        numpy.testing.assert_allclose(norm(c[:, :, 0] - shaft[:, :-1]), numpy.broadcast_to(outer * width, (g.count, K)), rtol=1e-12)
        numpy.testing.assert_allclose(norm(c[:, :, 1] - shaft[:, 1:]), numpy.broadcast_to(outer * width, (g.count, K)), rtol=1e-12)
        numpy.testing.assert_allclose(norm(c[:, :, 3] - shaft[:, :-1]), numpy.broadcast_to((1 - outer) * width, (g.count, K)), rtol=1e-12)


def test_span_is_the_wings_extent_even_where_the_spread_tail_is_wider(model):
    """Wings raised to the dihedral limit and folded, the tail fully spread: the tail is wider than the wings
    there, and span() still measures the wings' corners only (the tail is no part of the span)."""
    lim = model.bird.limits
    angles = numpy.zeros(len(CONTROLLED_DOFS))
    for side in ("left", "right"):
        angles[CONTROLLED_DOFS.index(f"shoulder_dihedral_{side}")] = lim.shoulder_dihedral[1]
        angles[CONTROLLED_DOFS.index(f"elbow_bend_{side}")] = lim.elbow_bend[0]
        angles[CONTROLLED_DOFS.index(f"wrist_bend_{side}")] = lim.wrist_bend[0]
    q = numpy.asarray(model.skeleton.configuration(angles), dtype=float)
    g = model.geometry(q, lim.tail_spread[1], model.initial_state())
    extent = lambda names: numpy.ptp(numpy.concatenate([g.corners[n][..., 1].ravel() for n in names]))  # noqa: E731
    wings = extent([f"{row}_{side}" for row in ("primaries", "secondaries") for side in ("left", "right")])
    assert extent(["rectrices_left", "rectrices_right"]) > 1.1 * wings
    assert g.span() == pytest.approx(wings, rel=1e-12)


def test_a_uniform_pressure_bends_every_segment_and_twists_every_primary_alike(model):
    """§4's stiffness scaling, checked by its purpose: under a uniform pressure p on the vanes the moment about
    segment j's root is p w (K - j)² h² / 2 (the outboard load p w (K - j) h at half its length), the twist torque
    lever · p w l; divided by the stiffnesses built from the bird file, every bend angle of a row is the same,
    and so is every primary's twist; the row's largest feather's tip segment has the file's k0."""
    K = model.segments
    for g in model.groups:
        rp = model.bird.feathers.row(g.row)
        h = g.lengths / K
        outboard = (K - numpy.arange(K))[None, :] * h[:, None]
        angles = 0.5 * g.widths[:, None] * outboard**2 / g.k
        numpy.testing.assert_allclose(angles, angles.flat[0], rtol=1e-12, err_msg=g.name)
        assert g.k[:, -1].max() == pytest.approx(rp.bend_stiffness, rel=1e-12)
        if g.twist:
            twists = g.lever * g.widths * g.lengths / g.kt
            numpy.testing.assert_allclose(twists, twists[0], rtol=1e-12, err_msg=g.name)
            assert g.kt.max() == pytest.approx(rp.twist_stiffness, rel=1e-12)


def test_primaries_are_rooted_along_the_hand_from_the_wrist(model):
    rp = model.bird.feathers.primaries
    n = len(rp.lengths)
    fractions = rp.root_fraction[0] + (rp.root_fraction[1] - rp.root_fraction[0]) * numpy.arange(n) / (n - 1)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        g = next(g for g in model.groups if g.name == f"primaries_{side}")
        numpy.testing.assert_allclose(g.roots, numpy.c_[numpy.zeros(n), sign * fractions * model.bird.skeleton.hand.length, numpy.zeros(n)], rtol=1e-12, atol=1e-15)


def test_rectrices_are_rooted_evenly_across_the_tail_base_of_the_files_half_width(model):
    """``root_halfwidth_m`` is half the width of the tail's base: the 2n roots of the tail sit at the centres of 2n
    equal strips across it, so rectrix k of a half (0 = central) is at h (k + 1/2) / n and the outermost half a
    strip inside the edge, h (n - 1/2) / n."""
    h = model.bird.feathers.rectrices.root_halfwidth
    n = len(model.bird.feathers.rectrices.lengths)
    # the bird files' h and the left roots in mm, by hand
    h_file, roots_mm = {
        "eagle": (0.03, [2.5, 7.5, 12.5, 17.5, 22.5, 27.5]),
        "raven": (0.015, [1.25, 3.75, 6.25, 8.75, 11.25, 13.75]),
        "sparrow": (0.006, [0.5, 1.5, 2.5, 3.5, 4.5, 5.5]),
    }[model.bird.name]
    assert h == h_file and n == len(roots_mm)
    numpy.testing.assert_allclose(1e3 * h * (numpy.arange(n) + 0.5) / n, roots_mm, rtol=1e-12)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        g = next(g for g in model.groups if g.name == f"rectrices_{side}")
        want = numpy.c_[numpy.zeros(n), sign * h * (numpy.arange(n) + 0.5) / n, numpy.zeros(n)]
        numpy.testing.assert_allclose(g.roots, want, rtol=1e-12, atol=1e-15)
        assert abs(g.roots[-1, 1]) == pytest.approx(h - h / (2 * n), rel=1e-12)
    # evenly spaced across the midline too: the central pair is one strip apart
    left, right = (next(g for g in model.groups if g.name == f"rectrices_{s}").roots[:, 1] for s in ("left", "right"))
    across = numpy.r_[right[::-1], left]
    numpy.testing.assert_allclose(numpy.diff(across), h / n, rtol=1e-12)


def test_the_outermost_rectrix_fans_to_the_tail_spread_and_the_rest_evenly(model):
    """The tail spread is the outermost rectrix's angle from the centre line, the rectrices evenly spaced in angle:
    rectrix k of a half at spread (k + 1/2) / (n - 1/2), measured here on the unbent shafts of the neutral pose."""
    spread = 0.9
    g = model.geometry(_pose(model), spread, model.initial_state())
    for side in ("left", "right"):
        shafts = g.tips[f"rectrices_{side}"] - g.roots[f"rectrices_{side}"]
        angles = numpy.arctan2(numpy.abs(shafts[:, 1]), -shafts[:, 0])
        n = len(angles)
        numpy.testing.assert_allclose(angles, spread * (numpy.arange(n) + 0.5) / (n - 0.5), rtol=1e-9)
        assert angles[-1] == pytest.approx(spread, rel=1e-9)


def test_build_feathers_from_a_bundled_name_builds_its_own_skeleton():
    by_name = build_feathers("sparrow")
    assert by_name.bird.name == "sparrow" and by_name.skeleton.bird.name == "sparrow"
    given = build_feathers(load_bird("sparrow"), build_skeleton("sparrow"))
    assert by_name.state_names == given.state_names
    args = _state_args(given, seed=1)
    for a, b in zip(by_name.evaluate(**args), given.evaluate(**args)):
        numpy.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("count", [1, 2, 3])
def test_a_row_of_one_two_or_three_feathers_runs_from_the_first_to_the_last_root_and_angle(count):
    """The bird file gives (first, last) per wing row, the rest evenly between; a single feather takes the first."""
    bird = load_bird("sparrow")
    rp = bird.feathers.secondaries
    row = dataclasses.replace(rp, count=count, lengths=rp.lengths[:count], widths=rp.widths[:count])
    bird = dataclasses.replace(bird, feathers=dataclasses.replace(bird.feathers, secondaries=row))
    model = build_feathers(bird)
    assert model.feather_count["secondaries"] == count
    between = lambda pair: {1: [pair[0]], 2: list(pair), 3: [pair[0], 0.5 * (pair[0] + pair[1]), pair[1]]}[count]  # noqa: E731
    L1, L2 = bird.skeleton.forearm_1.length, bird.skeleton.forearm_2.length
    g = next(g for g in model.groups if g.name == "secondaries_left")
    # roots along the ulna from the elbow, in forearm_2's frame (origin mid-ulna)
    numpy.testing.assert_allclose(g.roots[:, 1], [-L1 + f * (L1 + L2) for f in between(rp.root_fraction)], rtol=1e-12)
    for got, pair in ((g.fan_a, rp.fan_folded), (g.fan_b, rp.fan_spread), (g.inc_a, rp.incidence_folded), (g.inc_b, rp.incidence_spread)):
        numpy.testing.assert_allclose(got, between(pair), rtol=1e-12, atol=1e-15)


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


def test_in_still_air_the_springs_alone_set_the_rates_and_the_stiffness(model):
    """No airspeed, no aerodynamic torque: §4's fully damped law c θ̇ = -k0 (1 + (θ/θ_ref)²) θ with c = τ k0 gives
    θ̇ = -(1 + (θ/θ_ref)²) θ / τ and the stiffness -dθ̇/dθ = (1 + 3 (θ/θ_ref)²) / τ, per bend state with the row's
    bend constants and per primary twist with its twist constants (the bird file's numbers; k0 cancels)."""
    sk = model.skeleton
    q = _pose(model)
    x = numpy.random.default_rng(12).normal(scale=0.3, size=model.n_states)  # up to about 3 θ_ref: the stiffening counts
    rows = {"primary": "primaries", "secondary": "secondaries", "rectrix": "rectrices"}
    ref, tau = numpy.empty(model.n_states), numpy.empty(model.n_states)
    for i, name in enumerate(model.state_names):
        rp = model.bird.feathers.row(rows[name.split("_")[0]])
        twist = name.endswith(".twist")
        ref[i] = rp.twist_stiffening if twist else rp.bend_stiffening
        tau[i] = rp.twist_time_constant if twist else rp.bend_time_constant
    r = x / ref
    assert numpy.abs(r).max() > 2.0
    rate_want, stiffness_want = -(1.0 + r**2) * x / tau, (1.0 + 3.0 * r**2) / tau
    f, rate, stiffness = model.evaluate(q, numpy.zeros(sk.nv), 0.5, x, numpy.zeros(3))
    assert numpy.all(f == 0)
    numpy.testing.assert_allclose(rate, rate_want, rtol=1e-12)
    numpy.testing.assert_allclose(stiffness, stiffness_want, rtol=1e-12)
    f_ca, rate_ca, stiffness_ca = model.casadi_function()(q, numpy.zeros(sk.nv), 0.5, x, numpy.zeros(3))[:3]
    numpy.testing.assert_allclose(numpy.asarray(rate_ca).ravel(), rate_want, rtol=1e-12)
    numpy.testing.assert_allclose(numpy.asarray(stiffness_ca).ravel(), stiffness_want, rtol=1e-12)


@pytest.mark.parametrize("name", ["q", "v", "feather_state", "wind_w"])
def test_a_wrong_size_names_the_argument(model, name):
    args = _state_args(model, seed=3)
    short = numpy.asarray(args[name])[:-1]
    for bad in (short, ca.DM(short), ca.SX.sym(name, short.size)):
        with pytest.raises(ParameterError, match=rf"^{name}\.shape = "):
            model.wrenches(**dict(args, **{name: bad}))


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


def test_feather_jacobian_matches_central_differences_of_the_rates(model):
    """feather_jacobian (exact, CasADi) against central differences of the numpy rates, at a moving bird in wind."""
    args = _state_args(model, seed=12)
    J = model.feather_jacobian(**args)
    assert J.shape == (model.n_states, model.n_states)
    twist = [i for i, n in enumerate(model.state_names) if n.endswith(".twist")]
    h = 1e-6
    for i in (0, twist[0], model.n_states - 1):
        step = numpy.zeros(model.n_states)
        step[i] = h
        plus = model.wrenches(**dict(args, feather_state=args["feather_state"] + step))[1]
        minus = model.wrenches(**dict(args, feather_state=args["feather_state"] - step))[1]
        column = (plus - minus) / (2 * h)
        numpy.testing.assert_allclose(J[:, i], column, rtol=1e-5, atol=1e-5 * numpy.abs(column).max(), err_msg=model.state_names[i])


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
                # trunk force (v_x, 2 s, q_z), moment 0; rate 3 f - w_z (numpy and CasADi alike)
                if ca.SX in {type(a) for a in (q, v, tail_spread, feather_state, wind_w)}:
                    rows = [ca.horzcat(v[0], 2 * tail_spread, q[2], 0, 0, 0)] + [ca.SX.zeros(1, 6)] * (self.n_bodies - 1)
                    return ca.vertcat(*rows), 3 * feather_state[0] - wind_w[2]
                f = numpy.zeros((self.n_bodies, 6))
                f[0, :3] = v[0], 2 * tail_spread, q[2]
                return f, numpy.array([[3 * feather_state[0] - wind_w[2]]])  # a column: evaluate flattens it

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
    assert [fn.size_in(i) for i in range(5)] == [(sk.nq, 1), (sk.nv, 1), (1, 1), (0, 1), (3, 1)]
    out = fn(q, v, 0.4, numpy.zeros(0), wind)
    assert out[0].shape == (sk.tree.n_bodies, 6) and not numpy.asarray(out[0]).any()
    assert out[1].shape == (0, 1) and out[2].shape == (0, 1) and out[3].shape == (1, 1) and float(out[3]) == 0.0


@pytest.mark.parametrize("symbolic", ["q", "v", "tail_spread", "feather_state", "wind_w"])
def test_no_feathers_traces_when_any_one_input_is_symbolic(symbolic):
    from workbench.feathers import NoFeathers

    sk = build_skeleton("sparrow")
    model = NoFeathers(sk)
    args = dict(q=numpy.asarray(sk.configuration(numpy.zeros(len(CONTROLLED_DOFS))), dtype=float), v=numpy.ones(sk.nv), tail_spread=0.4, feather_state=numpy.zeros(0), wind_w=numpy.array([-3.0, 1.0, 2.0]))
    f, rate = model.wrenches(**dict(args, **{symbolic: _symbol_like(symbolic, args[symbolic])}))
    assert isinstance(f, ca.SX) and isinstance(rate, ca.SX), (type(f), type(rate))
    assert f.shape == (sk.tree.n_bodies, 6) and rate.shape == (0, 1) and f.is_zero()


def test_a_no_feathers_subclass_is_traced_and_evaluated_through_its_wrenches():
    sk = build_skeleton("sparrow")
    model = _OneStateFeathers.make(sk)
    assert model.initial_state().shape == (1,) and not model.initial_state().any()
    q = numpy.asarray(sk.configuration(numpy.zeros(len(CONTROLLED_DOFS)), position=(0.0, 0.0, 0.75)), dtype=float)
    v = numpy.arange(sk.nv, dtype=float) + 1.5
    wind = numpy.array([0.0, 0.0, 0.25])
    f, rate, stiffness = model.evaluate(q, v, 0.4, numpy.array([2.0]), wind)
    assert f[0, 0] == 1.5 and f[0, 1] == 0.8 and f[0, 2] == 0.75 and not f[1:].any()
    assert rate.tolist() == [5.75] and stiffness.tolist() == [0.0]
    assert model.backward_speeds(q, v, 0.4, numpy.array([2.0]), wind).tolist() == [0.0]
    f_c, rate_c, stiff_c, b2 = model.casadi_function()(q, v, 0.4, 2.0, wind)
    numpy.testing.assert_array_equal(numpy.asarray(f_c), f)
    assert rate_c.shape == (1, 1) and float(rate_c) == 5.75
    assert stiff_c.shape == (1, 1) and float(stiff_c) == 0.0 and float(b2) == 0.0
