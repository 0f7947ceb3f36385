"""Spatial-vector algebra (workbench.spatial) against independent references, numpy and CasADi.

References: scipy's Rotation for rotations and quaternions (same (x, y, z, w)
order), numpy's own block / outer / solve / cross, and Featherstone's (2008)
identities (Ch. 2) checked numerically: ``X* = X^{-T}``, ``crf(m) = -crm(m)^T``,
``crm(m) n = m x n`` written out, the spatial inertia giving the body's momentum.
"""

from __future__ import annotations

import math
import warnings

import casadi
import numpy
import pytest
from scipy.spatial.transform import Rotation

from workbench import spatial as sp
from workbench.errors import ParameterError

RNG = numpy.random.default_rng(7)


def vec(n):
    return RNG.normal(size=n)


def unit_quat():
    q = vec(4)
    return q / numpy.linalg.norm(q)


def evaluate(fun, *numeric, kind=casadi.SX):
    """``fun`` traced on CasADi ``kind`` columns of the inputs' shapes, evaluated at ``numeric``."""
    syms = [kind.sym(f"a{i}", *(numpy.shape(a) if numpy.ndim(a) == 2 else (numpy.size(a), 1))) for i, a in enumerate(numeric)]
    f = casadi.Function("f", syms, [fun(*syms)])
    return numpy.array(f(*[numpy.asarray(a, dtype=float).reshape(s.shape) for a, s in zip(numeric, syms)]))


@pytest.mark.parametrize("kind", [casadi.SX, casadi.MX])
def test_as_vector_entries_and_block(kind):
    x = vec(3)
    assert sp.as_vector([[1.0], [2.0], [3.0]]).shape == (3,)
    col = sp.as_vector(kind.sym("r", 1, 3))
    assert col.shape == (3, 1)
    assert sp.as_vector(kind.sym("c", 3, 1)).shape == (3, 1)
    A, B, C = vec((2, 3)), vec((2, 2)), vec((3, 2))
    want = numpy.block([[A, B], [numpy.zeros((3, 3)), C]])
    numpy.testing.assert_array_equal(sp.block([[A, B], [None, C]]), want)
    numpy.testing.assert_array_equal(sp.block([[1.0, x[None, :]], [x[:, None], None]]), numpy.block([[1.0, x[None, :]], [x[:, None], numpy.zeros((3, 3))]]))
    got = evaluate(lambda a, b, c: sp.block([[a, b], [None, c]]), A, B, C, kind=kind)
    numpy.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    got = evaluate(lambda a: sp.block([[None, a], [a.T, None]]), A, kind=kind)
    numpy.testing.assert_allclose(got, numpy.block([[numpy.zeros((2, 2)), A], [A.T, numpy.zeros((3, 3))]]), atol=1e-15)
    # a numpy block next to a CasADi one
    got = evaluate(lambda c: sp.block([[A, None], [None, c]]), C, kind=kind)
    numpy.testing.assert_allclose(got, numpy.block([[A, numpy.zeros((2, 2))], [numpy.zeros((3, 3)), C]]), atol=1e-15)


def test_mm_outer_solve_skew():
    A, b, c = vec((3, 3)) + 3 * numpy.eye(3), vec(3), vec(3)
    numpy.testing.assert_array_equal(sp.mm(A, b), A @ b)
    numpy.testing.assert_allclose(evaluate(lambda a: sp.mm(a, b), A), (A @ b)[:, None], atol=1e-14)
    numpy.testing.assert_allclose(evaluate(lambda v: sp.mm(b, v), c), [[b @ c]], atol=1e-14)  # 1-D numpy on the left: a row
    numpy.testing.assert_allclose(evaluate(lambda a: sp.mm(a, A), A), A @ A, atol=1e-13)
    numpy.testing.assert_array_equal(sp.outer(b, c), numpy.outer(b, c))
    numpy.testing.assert_allclose(evaluate(lambda v: sp.outer(v, v), b), numpy.outer(b, b), atol=1e-14)
    numpy.testing.assert_allclose(sp.solve(A, b), numpy.linalg.solve(A, b), rtol=1e-12)
    numpy.testing.assert_allclose(evaluate(lambda v: sp.solve(A, v), b), numpy.linalg.solve(A, b)[:, None], rtol=1e-10)
    numpy.testing.assert_allclose(sp.skew(b) @ c, numpy.cross(b, c), rtol=1e-14)
    numpy.testing.assert_allclose(evaluate(sp.skew, b), sp.skew(b), atol=0)
    numpy.testing.assert_allclose(evaluate(lambda v: sp.skew(v), b, kind=casadi.MX), sp.skew(b), atol=0)


def test_rotations_and_quaternions_against_scipy():
    axis = vec(3)
    axis /= numpy.linalg.norm(axis)
    for angle in (0.3, -2.0, 3.0):
        want = Rotation.from_rotvec(angle * axis).as_matrix()
        numpy.testing.assert_allclose(sp.rotation_about_axis(axis, angle), want, atol=1e-14)
        numpy.testing.assert_allclose(evaluate(lambda a: sp.rotation_about_axis(axis, a), angle), want, atol=1e-14)
    a, b = unit_quat(), unit_quat()
    Ra, Rb = Rotation.from_quat(a), Rotation.from_quat(b)
    numpy.testing.assert_allclose(sp.quat_to_rotation(a), Ra.as_matrix(), atol=1e-14)
    numpy.testing.assert_allclose(sp.quat_to_rotation(2.5 * a), Ra.as_matrix(), atol=1e-14)  # not unit: still a rotation
    numpy.testing.assert_allclose(evaluate(sp.quat_to_rotation, a), Ra.as_matrix(), atol=1e-14)
    ab = sp.quat_multiply(a, b)
    numpy.testing.assert_allclose(Rotation.from_quat(ab).as_matrix(), (Ra * Rb).as_matrix(), atol=1e-14)
    numpy.testing.assert_allclose(numpy.linalg.norm(ab), 1.0, rtol=1e-14)
    numpy.testing.assert_allclose(evaluate(sp.quat_multiply, a, b).ravel(), ab, atol=1e-15)
    # the Hamilton product written out: (a_w b_v + b_w a_v + a_v x b_v, a_w b_w - a_v . b_v)
    numpy.testing.assert_allclose(ab[:3], a[3] * b[:3] + b[3] * a[:3] + numpy.cross(a[:3], b[:3]), atol=1e-15)
    assert ab[3] == pytest.approx(a[3] * b[3] - a[:3] @ b[:3], abs=1e-15)
    for phi in (vec(3), 1e-7 * vec(3), numpy.zeros(3), numpy.array([0.0, 0.0, 3.1])):
        q = sp.quat_exp(phi)
        want = Rotation.from_rotvec(phi).as_quat()
        numpy.testing.assert_allclose(q * numpy.sign(q[3] * want[3] or 1.0), want, atol=1e-14)
        numpy.testing.assert_allclose(evaluate(sp.quat_exp, phi).ravel(), q, atol=1e-15)
    for q in (a, b, numpy.array([1.0, 0.0, 0.0, 0.0]), numpy.array([0.0, 0.0, 1.0, 0.0]), numpy.array([0.0, 1.0, 0.0, 0.0])):
        got = sp.rotation_to_quat(Rotation.from_quat(q).as_matrix())
        want = q if q[3] >= 0 else -q
        assert got[3] >= 0
        numpy.testing.assert_allclose(Rotation.from_quat(got).as_matrix(), Rotation.from_quat(q).as_matrix(), atol=1e-12)
        if q[3] > 1e-6:
            numpy.testing.assert_allclose(got, want, atol=1e-12)


def test_plucker_transforms_and_cross_operators():
    R = Rotation.from_quat(unit_quat()).as_matrix()
    p, m, n = vec(3), vec(6), vec(6)
    X = sp.motion_transform(R, p)
    Xf = sp.force_transform(R, p)
    # a motion [v; w] at A's origin seen at B's origin (B placed at (R, p) in A): w_B = R^T w, v_B = R^T (v + w x p)
    v, w = m[:3], m[3:]
    numpy.testing.assert_allclose(X @ m, numpy.concatenate([R.T @ (v + numpy.cross(w, p)), R.T @ w]), atol=1e-13)
    # a force [f; n_A] about A's origin, about B's: n_B = R^T (n_A - p x f)
    f, tq = n[:3], n[3:]
    numpy.testing.assert_allclose(Xf @ n, numpy.concatenate([R.T @ f, R.T @ (tq - numpy.cross(p, f))]), atol=1e-13)
    numpy.testing.assert_allclose(Xf, numpy.linalg.inv(X).T, atol=1e-12)
    numpy.testing.assert_allclose(evaluate(lambda r: sp.motion_transform(r, p), R), X, atol=1e-14)
    numpy.testing.assert_allclose(evaluate(lambda r: sp.force_transform(r, p), R), Xf, atol=1e-14)
    # m x n for motions: [w x v_n + v x w_n; w x w_n]; crf = -crm^T
    vn, wn = n[:3], n[3:]
    numpy.testing.assert_allclose(sp.crm(m) @ n, numpy.concatenate([numpy.cross(w, vn) + numpy.cross(v, wn), numpy.cross(w, wn)]), atol=1e-13)
    numpy.testing.assert_allclose(sp.crf(m), -sp.crm(m).T, atol=0)
    numpy.testing.assert_allclose(evaluate(sp.crm, m), sp.crm(m), atol=0)
    numpy.testing.assert_allclose(evaluate(sp.crf, m), sp.crf(m), atol=0)


def test_spatial_inertia_gives_the_momentum_about_the_origin():
    mass, com = 1.7, vec(3)
    L = vec((3, 3))
    Ic = L @ L.T + numpy.eye(3)
    I = sp.spatial_inertia(mass, com, Ic)
    v, w = vec(3), vec(3)
    h = I @ numpy.concatenate([v, w])
    v_com = v + numpy.cross(w, com)  # velocity of the centre of mass
    numpy.testing.assert_allclose(h[:3], mass * v_com, rtol=1e-12)
    numpy.testing.assert_allclose(h[3:], Ic @ w + numpy.cross(com, mass * v_com), rtol=1e-12)
    numpy.testing.assert_allclose(I, I.T, atol=1e-14)


def test_quat_exp_on_both_sides_of_its_series_branch_against_the_exact_half_angle():
    """exp(phi / 2) = (sin(θ/2)/θ phi, cos(θ/2)): against scipy at moderate angles, and to within two ulps of
    math.sin / math.cos just below the series threshold θ² = 1e-12, where the series' terms θ²/48, θ²/8 show."""
    direction = numpy.array([0.48, -0.6, 0.64])
    for theta in (1e-5, 0.3, 0.9):
        phi = theta * direction
        want = Rotation.from_rotvec(phi).as_quat()
        numpy.testing.assert_allclose(sp.quat_exp(phi), want, rtol=1e-14, atol=1e-16)
        numpy.testing.assert_allclose(evaluate(sp.quat_exp, phi).ravel(), want, rtol=1e-14, atol=1e-16)
    for theta2 in (5e-13, 9e-13, 9.99e-13):
        theta = math.sqrt(theta2)
        phi = theta * direction
        want = numpy.r_[math.sin(0.5 * theta) / theta * phi, math.cos(0.5 * theta)]
        numpy.testing.assert_allclose(sp.quat_exp(phi), want, rtol=4e-16, atol=0)


def test_rotation_matrices_of_a_batch_match_scipy():
    quats = numpy.array([unit_quat() for _ in range(6)])
    want = Rotation.from_quat(quats).as_matrix()
    numpy.testing.assert_allclose(sp.rotation_matrices(quats), want, atol=1e-15)
    numpy.testing.assert_allclose(sp.rotation_matrices(quats.reshape(2, 3, 4)), want.reshape(2, 3, 3, 3), atol=1e-15)
    numpy.testing.assert_allclose(sp.rotation_matrices(quats[0]), want[0], atol=1e-15)
    numpy.testing.assert_allclose(sp.rotation_matrices(quats[0].tolist()), want[0], atol=1e-15)
    with pytest.raises(ParameterError, match=r"^quats\.shape = "):
        sp.rotation_matrices(numpy.zeros((3, 5)))


def test_a_numpy_operand_beside_a_casadi_one_takes_the_casadi_path():
    """solve, quat_multiply and outer with one CasADi operand trace in CasADi (never numpy's functions on CasADi
    values, which casadi 3.7 only tolerates with a FutureWarning) and give numpy's numbers."""
    A, b = vec(9).reshape(3, 3) + 3 * numpy.eye(3), vec(3)
    qa, qb = unit_quat(), unit_quat()
    cases = [  # (function, numeric operands, which operand is symbolic)
        (sp.solve, (A, b), 0),
        (sp.solve, (A, b), 1),
        (sp.quat_multiply, (qa, qb), 0),
        (sp.quat_multiply, (qa, qb), 1),
        (sp.outer, (b, vec(4)), 0),  # a CasADi column times a numpy vector's transpose (failed before)
        (sp.outer, (b, vec(4)), 1),
    ]
    for fun, numeric, k in cases:
        want = fun(*numeric)
        sym = casadi.SX.sym("s", *numpy.shape(numeric[k])) if numpy.ndim(numeric[k]) == 2 else casadi.SX.sym("s", numpy.size(numeric[k]))
        args = list(numeric)
        args[k] = sym
        with warnings.catch_warnings():
            warnings.simplefilter("error", FutureWarning)
            out = fun(*args)
        assert isinstance(out, casadi.SX), (fun.__name__, k, type(out))
        got = numpy.array(casadi.Function("f", [sym], [out])(numeric[k]))
        numpy.testing.assert_allclose(got.reshape(numpy.shape(want)), want, rtol=1e-12, atol=1e-14, err_msg=f"{fun.__name__} symbolic operand {k}")


def test_rotation_to_quat_of_many_random_rotations_and_of_a_scaled_one():
    """The quaternion with w >= 0 of scipy's matrix, for rotations in every octant of (x, y, z) signs; a matrix
    1e-6 off a rotation (uniformly scaled, as drift leaves it) still gives a unit quaternion of that rotation."""
    rng = numpy.random.default_rng(11)
    for _ in range(200):
        q = rng.normal(size=4)
        q *= numpy.sign(q[3]) / numpy.linalg.norm(q)
        numpy.testing.assert_allclose(sp.rotation_to_quat(Rotation.from_quat(q).as_matrix()), q, atol=1e-12)
    q = unit_quat() * 1.0
    q *= numpy.sign(q[3])
    got = sp.rotation_to_quat((1.0 + 1e-6) * Rotation.from_quat(q).as_matrix())
    assert numpy.linalg.norm(got) == pytest.approx(1.0, abs=1e-15)
    numpy.testing.assert_allclose(got, q, atol=1e-6)


@pytest.mark.parametrize("axis", [(1, -1, 0), (1, 0, -1), (0, 1, -1), (1, -1, 1), (-1, 1, 1), (1, 1, -1), (1, 2, -3)])
def test_rotation_to_quat_of_half_turns_about_mixed_sign_axes(axis):
    """w = 0: every off-diagonal difference vanishes, so no sign can come from them (Shepperd's method needed)."""
    axis = numpy.asarray(axis, dtype=float) / numpy.linalg.norm(axis)
    R = 2.0 * numpy.outer(axis, axis) - numpy.eye(3)  # a half turn, exactly symmetric: R - R^T = 0 to the bit
    got = sp.rotation_to_quat(R)
    numpy.testing.assert_allclose(Rotation.from_quat(got).as_matrix(), R, atol=1e-12)
    numpy.testing.assert_allclose(abs(got[:3] @ axis), 1.0, atol=1e-12)


def test_mm_with_one_casadi_operand_reads_1d_numpy_as_numpy_does():
    """mm: a 1-D numpy operand is a row on the left and a column on the right, beside a CasADi one as in numpy."""
    A, B, x = vec(9).reshape(3, 3), vec(12).reshape(3, 4), vec(3)
    for a, b, k in ((x, A, 1), (A, x, 0), (A, B, 1), (A, B, 0)):
        want = a @ b
        sym = casadi.SX.sym("s", *numpy.shape((a, b)[k]))
        args = [a, b]
        args[k] = sym
        with warnings.catch_warnings():
            warnings.simplefilter("error", FutureWarning)
            out = sp.mm(*args)
        got = numpy.array(casadi.Function("f", [sym], [out])((a, b)[k]))
        numpy.testing.assert_allclose(got.reshape(want.shape), want, rtol=1e-13, atol=1e-14)
    numpy.testing.assert_array_equal(sp.mm(A, x), A @ x)
    numpy.testing.assert_array_equal(sp.mm([[1.0, 2.0], [3.0, 4.0]], numpy.array([1.0, -1.0])), [-1.0, -1.0])


def test_column_vectors_are_read_like_flat_ones():
    """skew, quat_exp and quat_multiply take a numpy (n, 1) column like an (n,) vector."""
    v, q, r = vec(3), unit_quat(), unit_quat()
    col = lambda a: a.reshape(-1, 1)  # noqa: E731
    for got, want in (
        (sp.skew(col(v)), sp.skew(v)),
        (sp.quat_exp(col(v)), sp.quat_exp(v)),
        (sp.quat_multiply(col(q), col(r)), sp.quat_multiply(q, r)),
    ):
        assert numpy.shape(got) == numpy.shape(want)
        numpy.testing.assert_array_equal(got, want)


def test_block_reads_a_1d_block_as_a_column_and_a_float_as_1_by_1():
    got = sp.block([[numpy.eye(2), numpy.array([5.0, 6.0])], [None, 7.0]])
    numpy.testing.assert_array_equal(got, [[1.0, 0.0, 5.0], [0.0, 1.0, 6.0], [0.0, 0.0, 7.0]])
