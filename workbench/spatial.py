"""Spatial-vector algebra for the articulated-body dynamics (§3, §4).

Rotations, quaternions, 6D motion and force transforms, the spatial cross
operators and the spatial inertia of a rigid body, after Featherstone (2008),
*Rigid Body Dynamics Algorithms*, Ch. 2 (spatial vector algebra).

Written once through the shim (DESIGN.md, "One equation set, two
evaluators"): every function evaluates on numpy arrays and on CasADi
``SX``/``MX``. Matrices are assembled with :func:`block`, never by assigning
into an array, so that possibly-symbolic entries stay legal.

Conventions
-----------
* **Order of spatial vectors: linear first, then angular**, as in Pinocchio
  (Featherstone's book puts angular first; his formulas are permuted here
  accordingly). A motion vector is ``[v; w]`` (velocity of the body point at
  the frame origin, angular velocity), a force vector ``[f; n]`` (force,
  moment about the frame origin).
* Shapes: numpy 3-vectors ``(3,)``, 6-vectors ``(6,)``, matrices ``(3, 3)``
  and ``(6, 6)``; CasADi vectors are columns ``(3, 1)``, ``(6, 1)``.
* A placement ``(R, p)`` of frame B in frame A: ``R`` (3x3) rotates B
  coordinates into A coordinates, ``p`` (3,) is B's origin in A coordinates.
* Quaternions are stored **(x, y, z, w)** (Pinocchio's order; Hamilton
  product, ``R(q)`` maps body to world).
"""

from __future__ import annotations

import casadi as _ca
import numpy as _numpy

from workbench import np
from workbench.errors import ParameterError

__all__ = [
    "as_vector",
    "block",
    "skew",
    "mm",
    "outer",
    "solve",
    "rotation_about_axis",
    "quat_to_rotation",
    "rotation_matrices",
    "quat_multiply",
    "quat_exp",
    "rotation_to_quat",
    "motion_transform",
    "force_transform",
    "crm",
    "crf",
    "spatial_inertia",
]


# --- shim-aware helpers ----------------------------------------------------------
# Candidates for workbench/np.py once another module needs them.


def as_vector(x):
    """A numpy ``(n,)`` array for numeric input, a CasADi column ``(n, 1)`` otherwise."""
    if np.is_casadi(x):
        return x if x.shape[1] == 1 else x.T
    return _numpy.asarray(x, dtype=float).reshape(-1)


def _entries(x):
    """Entries of a numpy or CasADi vector as a Python list (symbolic entries stay symbolic)."""
    if np.is_casadi(x):
        return [x[i] for i in range(x.numel())]
    return list(_numpy.asarray(x).reshape(-1))


def block(rows):
    """Assemble a matrix from a nested list of blocks (``numpy.block`` or CasADi cat).

    Parameters
    ----------
    rows : list of list of array_like
        Blocks row by row; ``None`` is a zero block (structurally zero on
        CasADi, so traced graphs skip it). Every row must hold at least one
        non-``None`` block fixing its height, every column one fixing its width.
    """
    kind = _casadi_kind(*[b for row in rows for b in row if b is not None])
    heights = [next(_shape(b)[0] for b in row if b is not None) for row in rows]
    widths = [next(_shape(row[j])[1] for row in rows if row[j] is not None) for j in range(len(rows[0]))]
    if kind is not None:
        return _ca.vertcat(
            *[
                _ca.horzcat(*[kind(h, w) if b is None else b for b, w in zip(row, widths)])
                for row, h in zip(rows, heights)
            ]
        )
    # Numbers only: fill a preallocated array (numpy.block is ~10x slower at this size).
    out = _numpy.zeros((sum(heights), sum(widths)))
    r = 0
    for row, h in zip(rows, heights):
        c = 0
        for b, w in zip(row, widths):
            if b is not None:
                out[r : r + h, c : c + w] = _numpy.reshape(b, (h, w))
            c += w
        r += h
    return out


def _casadi_kind(*values):
    """The CasADi type (MX, SX or DM) that combining ``values`` gives; None for numbers."""
    for kind in (_ca.MX, _ca.SX, _ca.DM):
        if any(isinstance(v, kind) for v in values):
            return kind
    return None


def _shape(b):
    shape = getattr(b, "shape", ())  # numpy and CasADi values; Python floats are 1 x 1
    return shape if len(shape) == 2 else (int(_numpy.prod(shape)), 1)


def mm(a, b):
    """Matrix product ``a @ b`` for numpy (1-D vectors allowed) and CasADi operands."""
    if type(a) is _numpy.ndarray and type(b) is _numpy.ndarray:  # the common numeric case, fast
        return a @ b
    if np.is_casadi(a, b):
        # numpy's reading of 1-D operands: a row on the left, a column on the right.
        if isinstance(a, _numpy.ndarray) and a.ndim == 1:
            a = a.reshape(1, -1)
        if isinstance(b, _numpy.ndarray) and b.ndim == 1:
            b = b.reshape(-1, 1)
        return _ca.mtimes(a, b)
    return a @ b


def outer(a, b):
    """Outer product ``a b^T`` of two vectors: ``(n, m)``."""
    if np.is_casadi(a, b):  # a numpy operand as a DM column: a 1-D array's .T would stay 1-D
        a, b = (as_vector(x) if np.is_casadi(x) else _ca.DM(as_vector(x)) for x in (a, b))
        return _ca.mtimes(a, b.T)
    return _numpy.outer(a, b)


def solve(A, b):
    """Solve ``A x = b`` for a small dense ``A`` (``numpy.linalg.solve`` or ``casadi.solve``)."""
    if np.is_casadi(A, b):
        return _ca.solve(A, b)
    return _numpy.linalg.solve(A, b)


def skew(v):
    """Cross-product matrix ``[v]x`` with ``[v]x u = v x u``: ``(3, 3)``."""
    x, y, z = _entries(v)
    if np.is_casadi(v):
        zero = _casadi_kind(v)(1, 1)
        return _ca.vertcat(
            _ca.horzcat(zero, -z, y),
            _ca.horzcat(z, zero, -x),
            _ca.horzcat(-y, x, zero),
        )
    return _numpy.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# --- rotations and quaternions -------------------------------------------------


def rotation_about_axis(axis, angle):
    """Rotation by ``angle`` (rad) about the unit ``axis`` (3,), Rodrigues' formula: ``(3, 3)``.

    ``axis`` is a numeric constant (a joint axis); ``angle`` may be symbolic.
    """
    K = skew(_numpy.asarray(axis, dtype=float))
    return _numpy.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def _rotation_rows(x, y, z, w, s):
    """The rotation matrix of ``(x, y, z, w)`` as three rows of entries, ``s`` = 2 / |q|² (the one formula)."""
    return [
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ]


def quat_to_rotation(quat):
    """Rotation matrix ``(3, 3)`` of the quaternion ``(x, y, z, w)`` (body to world); numpy or CasADi.

    The quaternion need not be exactly unit: the formula divides by its
    squared norm, so RK4 stages slightly off the unit sphere stay rotations.
    """
    x, y, z, w = _entries(quat)
    return block(_rotation_rows(x, y, z, w, 2.0 / (x * x + y * y + z * z + w * w)))


def rotation_matrices(quats) -> _numpy.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` ``(x, y, z, w)``, body to world (numpy).

    For stored states (a trajectory's trunk orientations), which the
    integrator keeps unit: the formula of :func:`quat_to_rotation` with
    ``|q|² = 1``.
    """
    q = _numpy.asarray(quats, dtype=float)
    if q.shape[-1:] != (4,):
        raise ParameterError("quats.shape", q.shape, "(..., 4) quaternions (x, y, z, w)")
    rows = _rotation_rows(q[..., 0], q[..., 1], q[..., 2], q[..., 3], 2.0)
    return _numpy.stack([_numpy.stack(row, -1) for row in rows], -2)


def quat_multiply(a, b):
    """Hamilton product ``a * b`` of quaternions ``(x, y, z, w)``: ``(4,)``."""
    ax, ay, az, aw = _entries(a)
    bx, by, bz, bw = _entries(b)
    parts = [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
    if np.is_casadi(a, b):
        return _ca.vertcat(*parts)
    return _numpy.array(parts, dtype=float)


def quat_exp(phi):
    """Unit quaternion ``(x, y, z, w)`` of the rotation vector ``phi`` (3,) (rad).

    ``exp(phi / 2)``: rotation by ``|phi|`` about ``phi / |phi|``; a Taylor
    branch near zero keeps value and derivatives finite on both evaluators.
    """
    x, y, z = _entries(phi)
    theta2 = x * x + y * y + z * z
    small = theta2 < 1e-12
    theta = np.sqrt(np.where(small, 1.0, theta2))
    # sin(theta/2)/theta and cos(theta/2), with their series near theta = 0.
    k = np.where(small, 0.5 - theta2 / 48.0, np.sin(0.5 * theta) / theta)
    c = np.where(small, 1.0 - theta2 / 8.0, np.cos(0.5 * theta))
    parts = [k * x, k * y, k * z, c]
    if np.is_casadi(phi):
        return _ca.vertcat(*parts)
    return _numpy.array(parts, dtype=float)


def rotation_to_quat(R):
    """Quaternion ``(x, y, z, w)`` with ``w >= 0`` of a numeric rotation matrix (numpy only).

    Shepperd's method: the largest of ``|w|, |x|, |y|, |z|`` from the
    diagonal, the other three from the off-diagonal sums and differences
    divided by it. Taking each magnitude from the diagonal and its sign from
    one difference fails where that difference vanishes (a half turn, w = 0,
    about an axis with mixed signs).
    """
    R = _numpy.asarray(R, dtype=float)
    diagonal = (
        1.0 + R[0, 0] + R[1, 1] + R[2, 2],  # 4 w²
        1.0 + R[0, 0] - R[1, 1] - R[2, 2],  # 4 x²
        1.0 - R[0, 0] + R[1, 1] - R[2, 2],  # 4 y²
        1.0 - R[0, 0] - R[1, 1] + R[2, 2],  # 4 z²
    )
    k = int(_numpy.argmax(diagonal))
    r = _numpy.sqrt(diagonal[k])  # 2 |largest|, > 1 for a rotation
    d_x, d_y, d_z = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]  # 4 w x, 4 w y, 4 w z
    s_xy, s_xz, s_yz = R[0, 1] + R[1, 0], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1]  # 4 x y, 4 x z, 4 y z
    x, y, z, w = (
        (d_x, d_y, d_z, r * r),
        (r * r, s_xy, s_xz, d_x),
        (s_xy, r * r, s_yz, d_y),
        (s_xz, s_yz, r * r, d_z),
    )[k]
    q = _numpy.array([x, y, z, w]) / (2.0 * r)
    q = q / _numpy.linalg.norm(q)
    return -q if q[3] < 0 else q


# --- Plücker transforms and cross operators (Featherstone Ch. 2) -----------------


def motion_transform(R, p):
    """Motion transform ``B_X_A`` (6, 6) from frame A to frame B, B placed at ``(R, p)`` in A.

    ``m_B = B_X_A m_A`` with, in linear-first order,
    ``B_X_A = [[R^T, -R^T [p]x], [0, R^T]]`` (Featherstone Ch. 2, coordinate transforms; permuted).
    """
    Rt = R.T
    return block([[Rt, -mm(Rt, skew(p))], [None, Rt]])


def force_transform(R, p):
    """Force transform ``B_X*_A`` (6, 6): ``f_B = B_X*_A f_A``; equals ``B_X_A^{-T}``.

    ``[[R^T, 0], [-R^T [p]x, R^T]]`` in linear-first order. To carry a force
    from B back to A use the transpose of the motion transform:
    ``A_X*_B = (B_X_A)^T``.
    """
    Rt = R.T
    return block([[Rt, None], [-mm(Rt, skew(p)), Rt]])


def crm(m):
    """Spatial cross operator for motion vectors, ``m x``: (6, 6).

    For ``m = [v; w]``: ``[[w x, v x], [0, w x]]`` (Featherstone Ch. 2, spatial cross products; permuted).
    """
    m = as_vector(m)
    v, w = m[:3], m[3:]
    W = skew(w)
    return block([[W, skew(v)], [None, W]])


def crf(m):
    """Spatial cross operator for force vectors, ``m x* = -(m x)^T``: (6, 6).

    For ``m = [v; w]``: ``[[w x, 0], [v x, w x]]`` (Featherstone Ch. 2, spatial cross products; permuted).
    """
    m = as_vector(m)
    v, w = m[:3], m[3:]
    W = skew(w)
    return block([[W, None], [skew(v), W]])


def spatial_inertia(mass, com, inertia_com):
    """Spatial inertia (6, 6) of a rigid body about its frame origin, in that frame.

    Parameters
    ----------
    mass : float
        Mass (kg).
    com : array_like, shape (3,)
        Centre of mass in the body frame (m).
    inertia_com : array_like, shape (3, 3)
        Rotational inertia about the centre of mass, body-frame axes (kg m^2).

    Returns
    -------
    ndarray, shape (6, 6)
        ``[[m 1, -m [c]x], [m [c]x, I_c - m [c]x [c]x]]`` (Featherstone Ch. 2, spatial inertia;
        permuted to linear-first order); ``I @ [v; w]`` is the body's momentum
        ``[linear; angular about the origin]``.
    """
    C = skew(_numpy.asarray(com, dtype=float))
    m = float(mass)
    return _numpy.block([[m * _numpy.eye(3), -m * C], [m * C, _numpy.asarray(inertia_com, float) - m * C @ C]])
