"""Wingbeat parameterization (§4.1), phase transform (§4.2) and blending (§4.3).

Each defining property is checked on floats, numpy arrays and CasADi SX/MX
(``evaluators.assert_evaluators_agree``); derivatives against central finite
differences.
"""

from __future__ import annotations

import dataclasses
import math

import casadi
import numpy
import pytest
from evaluators import assert_evaluators_agree
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench import wingbeat as wb
from workbench.errors import ParameterError

PI = math.pi
PHASES = numpy.linspace(-2 * PI, 4 * PI, 61)


def central_difference(fn, x, h=1e-6):
    return (fn(x + h) - fn(x - h)) / (2 * h)


# --- §4.1 composite functions ------------------------------------------------------


@pytest.mark.parametrize("ud, uu", [(0.2, 0.9), (0.8, 0.1), (0.5, 0.5)])
def test_g1_key_phases(ud, uu):
    values = assert_evaluators_agree(wb.g1, ud, uu, numpy.array([0, PI / 2, PI, 3 * PI / 2, 2 * PI]))
    numpy.testing.assert_allclose(values, [uu, (uu + ud) / 2, ud, (uu + ud) / 2, uu], atol=1e-15)


@pytest.mark.parametrize("ud, uu", [(0.2, 0.9), (0.8, 0.1)])
def test_g2_holds_down_value_all_downstroke_and_peaks_mid_upstroke(ud, uu):
    downstroke = numpy.linspace(0, PI, 50, endpoint=False)
    numpy.testing.assert_array_equal(assert_evaluators_agree(wb.g2, ud, uu, downstroke), ud)
    values = assert_evaluators_agree(wb.g2, ud, uu, numpy.array([PI, 5 * PI / 4, 3 * PI / 2, 7 * PI / 4, 2 * PI]))
    numpy.testing.assert_allclose(values, [ud, (ud + uu) / 2, uu, (ud + uu) / 2, ud], atol=1e-15)


@pytest.mark.parametrize("g", [wb.g1, wb.g2])
def test_composite_functions_wrap(g):
    base = numpy.linspace(0, 2 * PI, 40, endpoint=False)
    for k in (-2, -1, 1, 3):
        numpy.testing.assert_allclose(g(0.3, 0.7, base + 2 * PI * k), g(0.3, 0.7, base), atol=1e-12)


@pytest.mark.parametrize("g, dg", [(wb.g1, wb.g1_dphi), (wb.g2, wb.g2_dphi)])
def test_composite_derivatives_match_finite_differences(g, dg):
    phi = PHASES[(numpy.abs(numpy.mod(PHASES, PI)) > 1e-3)]  # g2 is C1 but not C2 at 0 and π
    exact = assert_evaluators_agree(dg, 0.25, 0.85, phi)
    numpy.testing.assert_allclose(exact, central_difference(lambda x: g(0.25, 0.85, x), phi), atol=1e-7)


def test_g2_is_c1_at_the_stroke_switches():
    for switch in (PI, 2 * PI):
        left, right = wb.g2_dphi(0.1, 0.9, switch - 1e-9), wb.g2_dphi(0.1, 0.9, switch + 1e-9)
        assert abs(left) < 1e-7 and abs(right) < 1e-7, "g2's slope must vanish on both sides of φ = π and 2π"


# --- §4.2 phase transform --------------------------------------------------------------

FRACTIONS = [0.2, 0.3, 0.45, 0.5, 0.55, 0.7, 0.8]


@pytest.mark.parametrize("u", FRACTIONS)
def test_phase_transform_conditions(u):
    knots = numpy.array([0.0, 2 * PI * u, 2 * PI])
    numpy.testing.assert_allclose(assert_evaluators_agree(wb.phase_transform, knots, u), [0, PI, 2 * PI], atol=1e-14)
    slopes = assert_evaluators_agree(wb.phase_transform_derivative, numpy.array([0.0, 2 * PI]), u)
    numpy.testing.assert_allclose(slopes, [1.0, 1.0], atol=1e-14)


@pytest.mark.parametrize("u", FRACTIONS)
def test_phase_transform_is_c1_and_strictly_increasing(u):
    phi = numpy.linspace(0, 2 * PI, 20001)
    slope = wb.phase_transform_derivative(phi, u)
    assert slope.min() > 0, f"h must be strictly increasing for u = {u}"
    assert numpy.all(numpy.diff(wb.phase_transform(phi, u)) > 0)
    knot = 2 * PI * u
    left, right = (wb.phase_transform_derivative(knot + s * 1e-9, u) for s in (-1, 1))
    assert left == pytest.approx(right, abs=1e-6), "h' must be continuous at the stroke switch"
    interior = phi[(numpy.abs(phi - knot) > 1e-3) & (phi > 1e-3) & (phi < 2 * PI - 1e-3)]
    numpy.testing.assert_allclose(
        wb.phase_transform_derivative(interior, u),
        central_difference(lambda x: wb.phase_transform(x, u), interior),
        atol=1e-6,
    )


def test_phase_transform_continues_periodically_and_is_identity_for_equal_strokes():
    phi = numpy.linspace(0, 2 * PI, 33)
    numpy.testing.assert_allclose(wb.phase_transform(phi + 2 * PI, 0.3), wb.phase_transform(phi, 0.3) + 2 * PI, atol=1e-12)
    numpy.testing.assert_allclose(wb.phase_transform(phi, 0.5), phi, atol=1e-15)


@given(st.floats(*wb.DOWNSTROKE_FRACTION_RANGE), st.floats(0, 2 * math.pi))
def test_phase_transform_properties_hold_over_the_whole_range(u, phi):
    assert wb.phase_transform_derivative(phi, u) > 0
    assert 0 <= wb.phase_transform(phi, u) <= 2 * PI + 1e-12


@pytest.mark.parametrize("u", [0.19, 0.81, -0.1, 1.0, float("nan")])
def test_phase_transform_rejects_fractions_outside_the_range(u):
    with pytest.raises(ParameterError, match=r"u = .*downstroke fraction in \[0.2, 0.8\]"):
        wb.phase_transform(1.0, u)


# --- §4.1 parameters (Table 1) ---------------------------------------------------------


def turning_beat():
    left = wb.WingParams(dihedral=(0.1, 0.9), sweep=(0.7, 0.3), arm_twist=(0.4, 0.8), forearm_twist=(0.3, 0.6), spread=(0.9, 0.4))
    right = wb.WingParams(dihedral=(0.3, 0.8), sweep=(0.5, 0.4), arm_twist=(0.5, 0.6), forearm_twist=(0.5, 0.5), spread=(1.0, 0.6))
    return wb.WingbeatParams.asymmetric(left, right, tail_bend=(0.4, 0.6), tail_twist=0.6, tail_spread=0.2, duration=0.3, alpha=0.62, beta=0.45)


def test_parameter_names_follow_table_1():
    names = wb.WingbeatParams.names()
    assert len(names) == 27 and len(set(names)) == 27
    assert names[:2] == ("u1_d_left", "u1_u_left") and names[10:12] == ("u1_d_right", "u1_u_right")
    assert names[-7:] == ("u6_d", "u6_u", "u7", "u8", "uT", "u_alpha", "u_beta")
    assert len(wb.WingbeatParams.names(symmetric=True)) == 17
    lo, hi = wb.WingbeatParams.bounds()
    assert lo.shape == hi.shape == (27,) and numpy.all(lo < hi)
    assert (lo[-2], hi[-2]) == wb.DOWNSTROKE_FRACTION_RANGE


def test_vector_round_trip_asymmetric_symmetric_and_casadi():
    beat = turning_beat()
    assert not beat.is_symmetric
    assert wb.WingbeatParams.from_vector(beat.to_vector()) == beat
    symmetric = wb.WingbeatParams.symmetric(beat.left, duration=0.25)
    assert symmetric.is_symmetric
    vector17 = symmetric.to_vector(symmetric=True)
    assert vector17.shape == (17,)
    assert wb.WingbeatParams.from_vector(vector17) == symmetric
    assert beat.mirrored().left == beat.right and beat.mirrored().mirrored() == beat
    symbols = casadi.SX.sym("u", 27)
    rebuilt = wb.WingbeatParams.from_vector(symbols).to_vector()
    assert casadi.Function("f", [symbols], [rebuilt])(beat.to_vector()).full().ravel().tolist() == beat.to_vector().tolist()


def test_bad_parameters_name_themselves():
    with pytest.raises(ParameterError, match="u1_d_left"):
        wb.WingbeatParams.from_vector(numpy.r_[1.5, turning_beat().to_vector()[1:]])
    with pytest.raises(ParameterError, match="uT"):
        turning_beat().replace(duration=0.0)
    with pytest.raises(ParameterError, match="u_beta"):
        turning_beat().replace(beta=0.9)
    with pytest.raises(ParameterError, match="17 values"):
        wb.WingbeatParams.from_vector(numpy.zeros(5), symmetric=True)
    with pytest.raises(ParameterError, match="symmetric"):
        turning_beat().to_vector(symmetric=True)
    with pytest.raises(ParameterError, match="spread"):
        wb.WingParams(dihedral=(0, 1), sweep=(0, 1), arm_twist=(0, 1), forearm_twist=(0, 1), spread=0.5)


def test_joint_limits_validate():
    with pytest.raises(ParameterError, match="elbow_bend"):
        wb.JointLimits(**{**wb.DEFAULT_LIMITS.__dict__, "elbow_bend": (0.5, 0.1)})
    with pytest.raises(ParameterError, match="shoulder_twist_folded"):
        wb.JointLimits(**{**wb.DEFAULT_LIMITS.__dict__, "shoulder_twist_folded": (-2.0, 0.0)})
    with pytest.raises(ParameterError, match="radians"):
        wb.JointLimits.from_degrees(**{**wb.DEFAULT_LIMITS.degrees(), "tail_bend": (-200, 30)})


# --- §4.1–4.2 targets ---------------------------------------------------------------------

LIMITS = wb.DEFAULT_LIMITS
ROW = {name: i for i, name in enumerate(wb.CONTROLLED_DOFS)}


def fraction(limits, q):
    lo, hi = limits
    return (q - lo) / (hi - lo)


def test_target_rows_and_shapes():
    beat = turning_beat()
    assert len(wb.CONTROLLED_DOFS) == 15
    t = numpy.linspace(0, beat.duration, 7)
    result = wb.targets(beat, t, LIMITS)
    assert result.q.shape == result.qdot.shape == (15, 7)
    assert wb.targets(beat, 0.1, LIMITS).q.shape == (15,)
    q, qdot = result.of("elbow_bend_right")
    numpy.testing.assert_array_equal(q, result.q[ROW["elbow_bend_right"]])
    with pytest.raises(ParameterError, match="dof"):
        result.of("knee")


def test_beat_starts_at_mid_upstroke_and_dihedral_hits_its_extremes():
    beat = turning_beat()
    T, a = beat.duration, beat.alpha
    assert wb.beat_phase(beat, 0.0) == pytest.approx(PI * (1 + a))
    start_of_downstroke, bottom = T * (1 - a) / 2, T * (1 + a) / 2
    q = wb.targets(beat, numpy.array([start_of_downstroke, bottom]), LIMITS).q
    dihedral = fraction(LIMITS.shoulder_dihedral, q[ROW["shoulder_dihedral_left"]])
    numpy.testing.assert_allclose(dihedral, [beat.left.dihedral.up, beat.left.dihedral.down], atol=1e-12)
    tail = fraction(LIMITS.tail_bend, q[ROW["tail_bend"]])
    numpy.testing.assert_allclose(tail, [beat.tail_bend.up, beat.tail_bend.down], atol=1e-12)


def test_g2_mid_strokes_coincide_with_g1_mid_strokes():
    """§4.2: the g2 DOFs' hold (downstroke) is centred on the g1 DOFs' mid-downstroke."""
    beat = turning_beat()  # alpha != beta
    T, a = beat.duration, beat.alpha
    t = numpy.linspace(0, 2 * T, 200001)
    sweep = fraction(LIMITS.shoulder_sweep, wb.targets(beat, t, LIMITS).q[ROW["shoulder_sweep_left"]])
    held = numpy.abs(sweep - beat.left.sweep.down) < 1e-12
    edges = numpy.flatnonzero(numpy.diff(held.astype(int)))
    start, end = t[edges[0] + 1], t[edges[1]]
    g1_mid_downstroke = T * (1 - a) / 2 + a * T / 2
    assert (start + end) / 2 == pytest.approx(g1_mid_downstroke, abs=2 * T / 200000)
    assert end - start == pytest.approx(beat.beta * T, abs=2 * T / 200000), "g2's downstroke lasts u_beta of the beat"
    # The beat starts at the g1 DOFs' mid-upstroke, where g2 reaches u_u.
    assert sweep[0] == pytest.approx(beat.left.sweep.up, abs=1e-12), "g2 peaks at the g1 DOFs' mid-upstroke"


def test_elbow_and_wrist_follow_the_same_spread_and_arm_twist_bounds_shrink():
    beat = turning_beat()
    t = numpy.linspace(0, beat.duration, 101)
    q = wb.targets(beat, t, LIMITS).q
    for side in ("left", "right"):
        elbow = fraction(LIMITS.elbow_bend, q[ROW[f"elbow_bend_{side}"]])
        wrist = fraction(LIMITS.wrist_bend, q[ROW[f"wrist_bend_{side}"]])
        numpy.testing.assert_allclose(elbow, wrist, atol=1e-12, err_msg="u5 drives elbow AND wrist bend")
    folded_wing = wb.WingParams(dihedral=(0.2, 0.8), sweep=(0.5, 0.5), arm_twist=(0.0, 1.0), forearm_twist=(0.5, 0.5), spread=(0.0, 0.0))
    folded = wb.targets(wb.WingbeatParams.symmetric(folded_wing), t, LIMITS).q[ROW["shoulder_twist_left"]]
    assert folded.min() == pytest.approx(LIMITS.shoulder_twist_folded[0], abs=1e-9)
    assert folded.max() == pytest.approx(LIMITS.shoulder_twist_folded[1], abs=1e-6)
    open_wing = wb.WingParams(**{**folded_wing.__dict__, "spread": (1.0, 1.0)})
    opened = wb.targets(wb.WingbeatParams.symmetric(open_wing), t, LIMITS).q[ROW["shoulder_twist_left"]]
    assert opened.max() == pytest.approx(LIMITS.shoulder_twist[1], abs=1e-6)


def test_constant_dofs_and_symmetry():
    beat = wb.WingbeatParams.symmetric(turning_beat().left, tail_twist=0.25, tail_spread=0.75)
    result = wb.targets(beat, numpy.linspace(0, beat.duration, 11), LIMITS)
    numpy.testing.assert_allclose(result.q[ROW["tail_twist"]], LIMITS.tail_twist[0] + 0.25 * numpy.ptp(LIMITS.tail_twist))
    numpy.testing.assert_allclose(result.q[ROW["tail_spread"]], LIMITS.tail_spread[0] + 0.75 * numpy.ptp(LIMITS.tail_spread))
    numpy.testing.assert_array_equal(result.qdot[ROW["tail_spread"]], 0.0)
    numpy.testing.assert_array_equal(result.q[:6], result.q[6:12], err_msg="a symmetric beat drives both wings alike")
    turning = wb.targets(turning_beat(), numpy.linspace(0, 0.3, 11), LIMITS).q
    assert numpy.abs(turning[:6] - turning[6:12]).max() > 0.05


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=24, max_size=24), st.floats(0.05, 1.0), st.floats(0.2, 0.8), st.floats(0.2, 0.8))
def test_targets_stay_inside_the_joint_limits(units, duration, alpha, beta):
    beat = wb.WingbeatParams.from_vector(units + [duration, alpha, beta])
    q = wb.targets(beat, numpy.linspace(0, duration, 97), LIMITS).q
    for name, row in ROW.items():
        field = name.removesuffix("_left").removesuffix("_right")
        lo, hi = getattr(LIMITS, field)
        assert lo - 1e-12 <= q[row].min() and q[row].max() <= hi + 1e-12, name


def test_target_velocity_is_the_exact_time_derivative():
    beat = turning_beat()
    t = numpy.linspace(0.001, 2 * beat.duration, 3001)
    exact = wb.targets(beat, t, LIMITS).qdot
    numeric = central_difference(lambda x: wb.targets(beat, x, LIMITS).q, t, h=1e-7)
    numpy.testing.assert_allclose(exact, numeric, atol=2e-5 * numpy.abs(exact).max())


def test_a_beat_repeats_smoothly():
    beat = turning_beat()
    start, end = wb.targets(beat, 0.0, LIMITS), wb.targets(beat, beat.duration, LIMITS)
    numpy.testing.assert_allclose(start.q, end.q, atol=1e-12)
    numpy.testing.assert_allclose(start.qdot, end.qdot, atol=1e-9)


def test_targets_agree_on_every_evaluator_including_symbolic_parameters():
    beat = turning_beat()
    times = numpy.linspace(0, beat.duration, 13)
    reference = wb.targets(beat, times, LIMITS)
    for kind in (casadi.SX, casadi.MX):
        t = kind.sym("t", 13, 1)
        u = kind.sym("u", 27)
        symbolic = wb.targets(wb.WingbeatParams.from_vector(u), t, LIMITS)
        f = casadi.Function("targets", [u, t], [symbolic.q, symbolic.qdot])
        q, qdot = (numpy.array(v) for v in f(beat.to_vector(), times))
        numpy.testing.assert_allclose(q, reference.q, rtol=1e-12, atol=1e-12)
        numpy.testing.assert_allclose(qdot, reference.qdot, rtol=1e-12, atol=1e-12)
    floats = numpy.stack([wb.targets(beat, float(t), LIMITS).q for t in times], axis=1)
    numpy.testing.assert_allclose(floats, reference.q, atol=1e-14)


# --- §4.3 blending ----------------------------------------------------------------------


def two_beats():
    first = turning_beat()
    second = wb.WingbeatParams.symmetric(
        wb.WingParams(dihedral=(0.0, 1.0), sweep=(0.4, 0.2), arm_twist=(0.6, 0.3), forearm_twist=(0.2, 0.8), spread=(0.7, 0.2)),
        tail_bend=(0.7, 0.3),
        duration=0.4,
        alpha=0.4,
        beta=0.6,
    )
    return first, second


def test_blend_equals_each_beat_outside_the_window():
    first, second = two_beats()
    tT, tb = first.duration, 0.06
    before = numpy.linspace(0, tT - tb, 50)
    after = numpy.linspace(tT + tb, tT + second.duration, 50)
    numpy.testing.assert_array_equal(wb.blend(first, second, before, LIMITS, tb).q, wb.targets(first, before, LIMITS).q)
    numpy.testing.assert_allclose(wb.blend(first, second, after, LIMITS, tb).q, wb.targets(second, after - tT, LIMITS).q, atol=1e-15)
    numpy.testing.assert_allclose(wb.blend(first, second, after, LIMITS, tb).qdot, wb.targets(second, after - tT, LIMITS).qdot, atol=1e-12)


def test_blend_is_c1_across_the_transition():
    first, second = two_beats()
    tT, tb = first.duration, 0.06
    raw_jump = numpy.abs(wb.targets(first, tT, LIMITS).q - wb.targets(second, 0.0, LIMITS).q).max()
    assert raw_jump > 0.1, "the test needs beats that are discontinuous without blending"
    for edge in (tT - tb, tT, tT + tb):
        left, right = (wb.blend(first, second, edge + s * 1e-9, LIMITS, tb) for s in (-1, 1))
        assert numpy.abs(left.q - right.q).max() < 1e-6
        assert numpy.abs(left.qdot - right.qdot).max() < 1e-5
    t = numpy.linspace(tT - 2 * tb, tT + 2 * tb, 4001)
    blended = wb.blend(first, second, t, LIMITS, tb)
    numeric = central_difference(lambda x: wb.blend(first, second, x, LIMITS, tb).q, t, h=1e-7)
    numpy.testing.assert_allclose(blended.qdot, numeric, atol=2e-5 * numpy.abs(blended.qdot).max())


def test_blend_weight_is_smooth():
    w, dw = wb.blend_weight(numpy.array([0.0, 1.0, 2.0, 3.0, 4.0]), 1.0, 3.0)
    numpy.testing.assert_allclose(w, [0, 0, 0.5, 1, 1])
    numpy.testing.assert_allclose(dw[[0, 1, 3, 4]], 0.0)


def test_blend_rejects_a_window_wider_than_half_a_beat_and_agrees_on_casadi():
    first, second = two_beats()
    with pytest.raises(ParameterError, match="half_width"):
        wb.blend(first, second, 0.1, LIMITS, half_width=0.2)
    with pytest.raises(ParameterError, match="half_width"):
        wb.blend(first, second, 0.1, LIMITS, half_width=0.0)
    times = numpy.linspace(0.2, 0.4, 9)
    reference = wb.blend(first, second, times, LIMITS, 0.05)
    t = casadi.SX.sym("t", 9, 1)
    symbolic = wb.blend(first, second, t, LIMITS, 0.05)
    q, qdot = (numpy.array(v) for v in casadi.Function("b", [t], [symbolic.q, symbolic.qdot])(times))
    numpy.testing.assert_allclose(q, reference.q, atol=1e-12)
    numpy.testing.assert_allclose(qdot, reference.qdot, atol=1e-10)


def test_the_joint_drive_table_is_what_targets_does():
    """Changing one parameter moves exactly the DOFs that JOINT_DRIVES says it drives."""
    base = wb.WingbeatParams.symmetric(turning_beat().left)
    t = numpy.linspace(0, base.duration, 41)
    reference = wb.targets(base, t, LIMITS).q
    changes = {field: dataclasses.replace(base, left=dataclasses.replace(base.left, **{field: (0.93, 0.07)})) for field, _, _ in wb.WING_FIELDS}
    changes |= {"tail_bend": base.replace(tail_bend=(0.9, 0.1)), "tail_twist": base.replace(tail_twist=0.9), "tail_spread": base.replace(tail_spread=0.9)}
    for field, changed in changes.items():
        moved = {dof for dof, row in ROW.items() if numpy.abs(wb.targets(changed, t, LIMITS).q[row] - reference[row]).max() > 1e-9}
        driven = {dof for dof in wb.CONTROLLED_DOFS if wb.joint_drive(dof).param_field == field and not dof.endswith("_right")}
        if field == "spread":  # u5 also slides the arm-twist limits (§4.1)
            driven.add("shoulder_twist_left")
        assert moved == driven, f"{field}: moves {sorted(moved)}, table says {sorted(driven)}"
    assert wb.default_blend_half_width(base, base.replace(duration=0.2)) == pytest.approx(0.05)


# --- what mutation testing showed unchecked (benchmarks/mutation.py) ---------------------

#: Limits unlike the defaults in every respect the code distinguishes: the folded arm-twist range
#: strictly inside the full one at both ends.
ODD_LIMITS = wb.JointLimits.from_degrees(
    shoulder_dihedral=(-40, 60),
    shoulder_sweep=(-30, 35),
    shoulder_twist=(-60, 55),
    shoulder_twist_folded=(-35, 10),
    elbow_bend=(-130, -25),
    forearm_twist=(-25, 35),
    wrist_bend=(-150, -10),
    tail_bend=(-20, 25),
    tail_twist=(-15, 30),
    tail_spread=(10, 60),
)


def random_beat(seed):
    rng = numpy.random.default_rng(seed)
    lo, hi = wb.WingbeatParams.bounds()
    return wb.WingbeatParams.from_vector(rng.uniform(lo, hi))


def test_g2_rate_is_zero_through_the_downstroke_including_its_start():
    assert wb.g2_dphi(0.3, 0.8, 0.0) == 0.0
    assert wb.g2(0.3, 0.8, 0.0) == 0.3


@pytest.mark.parametrize("seed", [1, 2])
def test_arm_twist_limits_slide_with_the_spread(seed):
    """q*_twist = lo(σ) + (hi(σ) - lo(σ)) g, lo(σ) = flo + (lo - flo) σ, hi(σ) = fhi + (hi - fhi) σ (§4.1), σ read off the elbow."""
    beat = random_beat(seed)
    t = numpy.linspace(0.0, float(beat.duration), 9)
    tg = wb.targets(beat, t, ODD_LIMITS)
    lim = ODD_LIMITS
    for side in ("left", "right"):
        i_elbow = wb.CONTROLLED_DOFS.index(f"elbow_bend_{side}")
        i_twist = wb.CONTROLLED_DOFS.index(f"shoulder_twist_{side}")
        spread = (tg.q[i_elbow] - lim.elbow_bend[0]) / (lim.elbow_bend[1] - lim.elbow_bend[0])
        lo = lim.shoulder_twist_folded[0] + (lim.shoulder_twist[0] - lim.shoulder_twist_folded[0]) * spread
        hi = lim.shoulder_twist_folded[1] + (lim.shoulder_twist[1] - lim.shoulder_twist_folded[1]) * spread
        wing = getattr(beat, side)
        phi2 = wb.beat_phase(beat, t) - math.pi * (beat.alpha - beat.beta)
        g = wb.g2(wing.arm_twist.down, wing.arm_twist.up, wb.phase_transform(phi2, beat.beta))
        numpy.testing.assert_allclose(tg.q[i_twist], lo + (hi - lo) * g, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", [3, 4])
def test_every_target_rate_is_the_time_derivative_with_odd_limits(seed):
    beat = random_beat(seed)
    t = numpy.linspace(0.01, float(beat.duration) - 0.01, 7)
    h = 1e-6
    tg = wb.targets(beat, t, ODD_LIMITS)
    fd = (wb.targets(beat, t + h, ODD_LIMITS).q - wb.targets(beat, t - h, ODD_LIMITS).q) / (2 * h)
    numpy.testing.assert_allclose(tg.qdot, fd, rtol=1e-5, atol=1e-5)


def test_casadi_targets_over_a_column_of_times_and_with_symbolic_parameters():
    beat = random_beat(5)
    for times in (numpy.array([0.0, 0.05, 0.11, 0.2, 0.3]), numpy.array([0.02, 0.13])):
        ts = casadi.SX.sym("t", len(times))
        tg = wb.targets(beat, ts, ODD_LIMITS)
        f = casadi.Function("f", [ts], [tg.q, tg.qdot])
        q, qd = (numpy.array(x) for x in f(times))
        want = wb.targets(beat, times, ODD_LIMITS)
        assert q.shape == (15, len(times))
        numpy.testing.assert_allclose(q, want.q, rtol=1e-12, atol=1e-12)
        numpy.testing.assert_allclose(qd, want.qdot, rtol=1e-12, atol=1e-12)
    # symbolic parameters, a numeric time: one column
    u = casadi.SX.sym("u", 27)
    sym = wb.WingbeatParams.from_vector(u)
    tg = wb.targets(sym, 0.07, ODD_LIMITS)
    assert tg.q.shape == (15, 1)
    f = casadi.Function("g", [u], [tg.q, tg.qdot])
    q, qd = (numpy.array(x).ravel() for x in f(beat.to_vector()))
    want = wb.targets(beat, 0.07, ODD_LIMITS)
    numpy.testing.assert_allclose(q, numpy.ravel(want.q), rtol=1e-12, atol=1e-12)
    numpy.testing.assert_allclose(qd, numpy.ravel(want.qdot), rtol=1e-12, atol=1e-12)
    # symbolic parameters and a column of times: constant rows repeated down the column
    for n in (2, 3):
        ts = casadi.SX.sym("t", n)
        tg = wb.targets(sym, ts, ODD_LIMITS)
        times = numpy.linspace(0.03, 0.2, n)
        q = numpy.array(casadi.Function("h", [u, ts], [tg.q])(beat.to_vector(), times))
        numpy.testing.assert_allclose(q, wb.targets(beat, times, ODD_LIMITS).q, rtol=1e-12, atol=1e-12)


def test_blend_defaults_and_limits():
    a, b = random_beat(6), random_beat(7)
    tb = wb.default_blend_half_width(a, b)
    assert tb == 0.25 * min(float(a.duration), float(b.duration))
    t = numpy.linspace(0.0, float(a.duration) + float(b.duration), 41)
    got = wb.blend(a, b, t, ODD_LIMITS)
    want = wb.blend(a, b, t, ODD_LIMITS, half_width=tb, transition=float(a.duration))
    numpy.testing.assert_array_equal(got.q, want.q)
    assert not numpy.allclose(wb.blend(a, b, t, ODD_LIMITS, half_width=0.5 * tb).q, got.q)  # tb matters
    # before the blend window the first beat with the given limits, after it the second
    early, late = t < float(a.duration) - tb, t > float(a.duration) + tb
    numpy.testing.assert_allclose(got.q[:, early], wb.targets(a, t[early], ODD_LIMITS).q, rtol=1e-12)
    numpy.testing.assert_allclose(got.q[:, late], wb.targets(b, t[late] - float(a.duration), ODD_LIMITS).q, rtol=1e-12)
    # an explicit transition moves the blend; the widest half-width allowed is half the shorter beat
    shifted = wb.blend(a, b, t, ODD_LIMITS, transition=float(a.duration) + 0.05)
    assert not numpy.allclose(shifted.q, got.q)
    wb.blend(a, b, t, ODD_LIMITS, half_width=0.5 * min(float(a.duration), float(b.duration)))
    # CasADi time column: the same numbers
    ts = casadi.SX.sym("t", len(t))
    out = wb.blend(a, b, ts, ODD_LIMITS)
    q = numpy.array(casadi.Function("f", [ts], [out.q])(t))
    numpy.testing.assert_allclose(q, got.q, rtol=1e-12, atol=1e-12)


def test_wingbeat_params_construction_checks():
    with pytest.raises(ParameterError) as info:
        wb.WingbeatParams(duration="fast")
    assert info.value.parameter == "uT"
    with pytest.raises(ParameterError) as info:
        wb.WingbeatParams(tail_bend=0.5)
    assert info.value.parameter == "tail_bend"
    # a symbolic entry is not checked, but the entries after it still are
    wing = dataclasses.replace(wb.DEFAULT_WING, dihedral=wb.Stroke(casadi.SX.sym("x"), 0.85))  # the first entry
    with pytest.raises(ParameterError) as info:
        wb.WingbeatParams(left=wing, right=wing, beta=7.0)  # the last one
    assert info.value.parameter == "u_beta"
    left, right = random_beat(9).left, random_beat(10).right
    beat = wb.WingbeatParams.asymmetric(left, right, duration=0.31)
    assert (beat.left, beat.right, beat.duration) == (left, right, 0.31)
    assert wb.WingbeatParams.names(symmetric=True)[:2] == ("u1_d", "u1_u")
    odd = random_beat(11).replace(tail_bend=wb.Stroke(0.2, 0.7), tail_twist=0.4)  # built without from_vector
    again = wb.WingbeatParams.from_vector(odd.to_vector())
    assert again == odd and again.tail_bend == odd.tail_bend


def test_joint_limits_boundaries():
    base = ODD_LIMITS.degrees()
    with pytest.raises(ParameterError, match="tail_bend"):
        wb.JointLimits.from_degrees(**{**base, "tail_bend": (10, 10)})
    wb.JointLimits(**{**{k: tuple(math.radians(v) for v in p) for k, p in base.items()}, "tail_bend": (-math.pi, math.pi)})
    same = wb.JointLimits.from_degrees(**{**base, "shoulder_twist_folded": base["shoulder_twist"]})
    assert same.shoulder_twist_folded == same.shoulder_twist


# --- the linear blend weight: the C0 foil of lesson 03 (issue 14) ---------------------------------


def test_linear_blend_weight_is_a_ramp_with_a_jumping_slope():
    t = numpy.array([0.0, 0.1, 0.15, 0.2, 0.3])
    w, dw = wb.linear_blend_weight(t, 0.1, 0.2)
    numpy.testing.assert_allclose(w, [0.0, 0.0, 0.5, 1.0, 1.0])
    numpy.testing.assert_allclose(dw, [0.0, 0.0, 10.0, 0.0, 0.0])  # 1 / (end - start) strictly inside only
    assert set(wb.BLEND_WEIGHTS) == {"quintic", "linear"}
    assert wb.BLEND_WEIGHTS["quintic"] is wb.blend_weight


def test_linear_blend_keeps_q_continuous_and_breaks_qdot_by_wdot_times_the_gap():
    first = wb.WingbeatParams()
    second = first.replace(duration=0.28, alpha=0.6, beta=0.6)
    tb, eps = 0.05, 1e-9
    ts = first.duration - tb
    t = numpy.array([ts - eps, ts + eps])
    linear = wb.blend(first, second, t, half_width=tb, weight="linear")
    quintic = wb.blend(first, second, t, half_width=tb)
    gap = wb.targets(second, ts - first.duration).q - wb.targets(first, ts).q  # q*_B - q*_A at t_s
    assert numpy.abs(numpy.diff(linear.q, axis=1)).max() < 1e-6
    numpy.testing.assert_allclose(numpy.diff(linear.qdot, axis=1)[:, 0], gap / (2 * tb), rtol=1e-5, atol=1e-6)
    assert numpy.abs(numpy.diff(quintic.qdot, axis=1)).max() < 1e-5  # the default stays C1
    assert numpy.abs(gap).max() > 1e-3  # the beats differ there, so the linear jump is real


def test_blend_rejects_an_unknown_weight_by_name():
    with pytest.raises(ParameterError, match="weight"):
        wb.blend(wb.WingbeatParams(), wb.WingbeatParams(), 0.1, weight="cubic")


def test_straight_tail_untwists_the_tail():
    """u7 = -lo / (hi - lo): the tail twist's target is 0 (§4.1's q* = lo + (hi - lo) u7)."""
    twist = wb.CONTROLLED_DOFS.index("tail_twist")
    for lo, hi in ((-30.0, 30.0), (-10.0, 50.0), (-45.0, 5.0)):
        limits = dataclasses.replace(wb.DEFAULT_LIMITS, tail_twist=(math.radians(lo), math.radians(hi)))
        u7 = limits.straight_tail()
        assert u7 == pytest.approx(-lo / (hi - lo), rel=1e-12)
        beat = dataclasses.replace(wb.WingbeatParams(), tail_twist=u7)
        assert float(numpy.ravel(wb.targets(beat, 0.03, limits).q)[twist]) == pytest.approx(0.0, abs=1e-15)
    for lo, hi in ((5.0, 30.0), (0.0, 30.0), (-30.0, 0.0), (-40.0, -5.0)):  # 0 outside, or on an end: no straight tail inside
        limits = dataclasses.replace(wb.DEFAULT_LIMITS, tail_twist=(math.radians(lo), math.radians(hi)))
        with pytest.raises(ParameterError, match="tail_twist"):
            limits.straight_tail()


def test_half_width_after_is_a_quarter_of_the_previous_beat():
    for duration in (0.1, 0.35):
        assert wb.half_width_after(wb.WingbeatParams(duration=duration)) == pytest.approx(0.25 * duration, rel=1e-15)


def test_blended_targets_in_absolute_times():
    """blended_targets: the first beat from its own start, the second from tT, blended over tT ± tb (numpy and a CasADi column)."""
    first, second = random_beat(1), random_beat(2)
    start, tb = 0.7, 0.02
    transition = start + float(first.duration)
    before = numpy.array([start + 0.001, transition - tb - 0.001])
    got = wb.blended_targets(first, second, before, ODD_LIMITS, start, transition, tb)
    numpy.testing.assert_allclose(got.q, wb.targets(first, before - start, ODD_LIMITS).q, rtol=1e-12, atol=1e-12)
    after = numpy.array([transition + tb + 0.001, transition + 0.05])
    got = wb.blended_targets(first, second, after, ODD_LIMITS, start, transition, tb)
    numpy.testing.assert_allclose(got.q, wb.targets(second, after - transition, ODD_LIMITS).q, rtol=1e-12, atol=1e-12)
    across = numpy.linspace(transition - tb, transition + tb, 7)
    want = wb.blend(first, second, across - start, ODD_LIMITS, half_width=tb)
    got = wb.blended_targets(first, second, across, ODD_LIMITS, start, transition, tb)
    numpy.testing.assert_allclose(got.q, want.q, rtol=1e-12, atol=1e-12)
    numpy.testing.assert_allclose(got.qdot, want.qdot, rtol=1e-10, atol=1e-10)
    for times in (across[2:4], across):  # a CasADi column of two times, and of seven
        ts = casadi.SX.sym("t", len(times))
        tg = wb.blended_targets(first, second, ts, ODD_LIMITS, start, transition, tb)
        q, qd = (numpy.array(x) for x in casadi.Function("f", [ts], [tg.q, tg.qdot])(times))
        ref = wb.blended_targets(first, second, times, ODD_LIMITS, start, transition, tb)
        numpy.testing.assert_allclose(q, ref.q, rtol=1e-12, atol=1e-12)
        numpy.testing.assert_allclose(qd, ref.qdot, rtol=1e-10, atol=1e-10)
