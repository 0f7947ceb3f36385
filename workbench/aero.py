"""Simplified aerodynamics of the feather segments (§4.4).

Each vane segment is a flat plate. Given the air velocity ``v`` relative to
the segment (wind minus the segment's own velocity) and the segment's dorsal
unit normal ``n``, §4.4 defines

* the angle of attack ``θ = atan((v · n) / |v_t|)``, ``v_t`` the part of ``v``
  tangential to the plate (:func:`angle_of_attack`);
* the drag direction ``d = v / |v|`` and the lift direction
  ``l = normalize(d × n) × d`` (:func:`lift_drag_directions`);
* the forces ``f_l = ½ c_l(θ) ρ s a |v|² l`` and ``f_d = ½ c_d(θ) ρ s a |v|² d``
  (:func:`segment_forces`), with ``a`` the segment's area and ``s`` the
  feather-overlap scale ``s = a_p / Σ a_i`` (:func:`overlap_scale`, Figure 7);
* the coefficient curves ``c_l``, ``c_d``: smooth curves through a few
  characteristic points given in degrees (Figure 8, Table 2)
  (:class:`CoefficientCurve`).

Everything evaluates on Python floats, numpy arrays (vectors on the last
axis, ``(..., 3)``) and CasADi symbols (``(N, 3)``, one row per segment)
through :mod:`workbench.np`, and gives the same numbers on each.

Readings of the paper taken here (see also ``shared/paper/NOTES.md`` §4.4):

* The coefficient curves pass through every characteristic point and have
  their extrema at the points: a shape-preserving piecewise cubic Hermite
  interpolant (PCHIP, Fritsch & Carlson 1980, with the slopes of Fritsch &
  Butland 1984 as in ``scipy.interpolate.PchipInterpolator``). It is C1. An
  ordinary cubic spline is smooth too but overshoots: through the eagle's
  lift points it dips below ``x1`` and rises above ``x3``.
* Outside the outermost characteristic points a curve holds its end value.
  Table 2's points span the whole range of θ, [-90°, 90°], so for them this is
  just the clamp of θ into [-π/2, π/2]; the curve is C1 everywhere inside.
* ``n`` is the dorsal (upper) normal. The side matters: ``c_l`` is not odd
  (Table 2), so flipping ``n`` changes the lift.
* Where ``v = 0`` or ``v ∥ n`` the lift direction is undefined; it is taken
  as the zero vector (no lift), never NaN. Drag is still ``c_d(±90°)`` along
  ``v`` when ``v ∥ n``. (Table 2 gives ``c_l(±90°) ≠ 0``, a lift whose
  direction a plate square to the flow cannot define: near ``v ∥ n`` the lift
  keeps its magnitude and swings around ``d``.)
"""

from __future__ import annotations

import builtins as _builtins
import math
from typing import Iterable

import numpy as _numpy

from workbench import np
from workbench.errors import ParameterError

#: Air density at sea level, kg/m³: the International Standard Atmosphere
#: (ISO 2533:1975; also the U.S. Standard Atmosphere 1976), 15 °C, 101 325 Pa.
AIR_DENSITY = 1.225

_HALF_PI = math.pi / 2.0

# |d × n|² below this counts as "v parallel to n": the lift direction is then
# rounding noise (sin of the angle between them < 1e-12), so no lift.
_PARALLEL_TINY = 1e-24


# --- coefficient curves (Figure 8, Table 2) -------------------------------------


def _pchip_slopes(x, y):
    """Slopes of the shape-preserving cubic Hermite interpolant through (x, y).

    Interior: 0 where the neighbouring secants differ in sign or one is 0 (a
    local extremum or a flat piece, so extrema stay at the points), else their
    weighted harmonic mean (Fritsch & Butland 1984). Ends: the one-sided
    three-point formula, limited so that the end interval stays monotone.
    Matches ``scipy.interpolate.PchipInterpolator``.
    """
    h = _numpy.diff(x)
    delta = _numpy.diff(y) / h
    n = len(x)
    if n == 2:
        return _numpy.array([delta[0], delta[0]])
    m = _numpy.zeros(n)
    for k in range(1, n - 1):
        if delta[k - 1] * delta[k] > 0.0:
            w1 = 2.0 * h[k] + h[k - 1]
            w2 = h[k] + 2.0 * h[k - 1]
            m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
    m[0] = _pchip_end_slope(h[0], h[1], delta[0], delta[1])
    m[-1] = _pchip_end_slope(h[-1], h[-2], delta[-1], delta[-2])
    return m


def _pchip_end_slope(h0, h1, delta0, delta1):
    d = ((2.0 * h0 + h1) * delta0 - h0 * delta1) / (h0 + h1)
    if _numpy.sign(d) != _numpy.sign(delta0):
        return 0.0
    if _numpy.sign(delta0) != _numpy.sign(delta1) and abs(d) > 3.0 * abs(delta0):
        return 3.0 * delta0
    return d


def _as_input(theta):
    """CasADi values pass through; anything else becomes a float array."""
    return theta if np.is_casadi(theta) else _numpy.asarray(theta, dtype=float)


def _as_output(value, like):
    """A Python float for scalar numeric input, else the array / CasADi value."""
    if not np.is_casadi(value) and _numpy.ndim(like) == 0 and not np.is_casadi(like):
        return float(value)
    return value


class CoefficientCurve:
    """A lift or drag coefficient as a function of the angle of attack (§4.4, Figure 8).

    A C1, shape-preserving piecewise cubic (PCHIP) through characteristic
    points: it passes through every point and, between two neighbouring
    points, stays between their values, so its extrema lie at the points.

    Parameters
    ----------
    points : sequence of (angle_deg, value) pairs
        At least 2 points, angles in degrees in [-90, 90], strictly
        increasing, all numbers finite. Table 2 gives 5 lift points
        ``x0..x4`` and 3 drag points ``y0..y2`` per bird.
    name : str
        A label for messages and plots (``"cl"``, ``"cd"``).

    Raises
    ------
    ParameterError
        Naming the offending point and what was expected.

    Notes
    -----
    Call it with the angle of attack θ in **radians** (float, numpy array of
    any shape, or CasADi SX/MX); the result has the shape of θ (a float for a
    float). θ outside the points' angle range is clamped into it: with points
    at ±90° that is the clamp into [-π/2, π/2] that §4.4's θ never leaves.

    Examples
    --------
    >>> cl = CoefficientCurve([(-90, -0.5), (-10, -1.26), (-5, 0), (15, 1.8), (90, 0.5)], name="cl")
    >>> round(cl(math.radians(15)), 12)
    1.8
    """

    def __init__(self, points: Iterable, name: str = "c"):
        self.name = str(name)
        self.points = self._validated(points, self.name)
        angles = _numpy.radians([p[0] for p in self.points])
        values = _numpy.array([p[1] for p in self.points])
        slopes = _pchip_slopes(angles, values)  # per radian
        self._lo = float(angles[0])
        self._hi = float(angles[-1])
        self._knots = tuple(float(a) for a in angles)
        # Each interval as a cubic in (θ - θ_k): c0 + c1 t + c2 t² + c3 t³.
        coefficients = []
        for k in range(len(angles) - 1):
            h = angles[k + 1] - angles[k]
            delta = (values[k + 1] - values[k]) / h
            m0, m1 = slopes[k], slopes[k + 1]
            coefficients.append(
                (
                    float(values[k]),
                    float(m0),
                    float((3.0 * delta - 2.0 * m0 - m1) / h),
                    float((m0 + m1 - 2.0 * delta) / h**2),
                )
            )
        self._coefficients = tuple(coefficients)

    @staticmethod
    def _validated(points, name) -> tuple[tuple[float, float], ...]:
        try:
            raw = [tuple(p) for p in points]
        except TypeError:
            raise ParameterError(f"{name}.points", points, "a sequence of (angle_deg, value) pairs") from None
        if len(raw) < 2:
            raise ParameterError(f"{name}.points", points, "at least 2 (angle_deg, value) points")
        out = []
        for i, p in enumerate(raw):
            label = f"{name}.points[{i}]"
            if len(p) != 2:
                raise ParameterError(label, p, "an (angle_deg, value) pair")
            try:
                angle, value = float(p[0]), float(p[1])
            except (TypeError, ValueError):
                raise ParameterError(label, p, "an (angle_deg, value) pair of numbers") from None
            if not (math.isfinite(angle) and math.isfinite(value)):
                raise ParameterError(label, p, "finite numbers (no NaN or infinity)")
            if not -90.0 <= angle <= 90.0:
                raise ParameterError(label, p, "an angle of attack in [-90, 90] degrees")
            if out and angle == out[-1][0]:
                raise ParameterError(
                    label, p, f"an angle different from point {i - 1}'s {out[-1][0]:g}° (duplicate angle)"
                )
            if out and angle < out[-1][0]:
                raise ParameterError(
                    label,
                    p,
                    f"an angle greater than point {i - 1}'s {out[-1][0]:g}° (points must be in increasing angle order)",
                )
            out.append((angle, value))
        return tuple(out)

    # -- evaluation -----------------------------------------------------------------

    def __call__(self, theta):
        """The coefficient at angle of attack ``theta`` (radians); shape of ``theta``."""
        theta = _as_input(theta)
        t = np.clip(theta, self._lo, self._hi)
        # Select the interval by a where-chain (CasADi if_else on symbols):
        # start from the last interval and let each earlier one take over
        # below its right knot.
        value = self._cubic(len(self._coefficients) - 1, t)
        for k in range(len(self._coefficients) - 2, -1, -1):
            value = np.where(t < self._knots[k + 1], self._cubic(k, t), value)
        return _as_output(value, theta)

    def derivative(self, theta):
        """dc/dθ at ``theta`` (radians), per radian; 0 where θ is clamped."""
        theta = _as_input(theta)
        t = np.clip(theta, self._lo, self._hi)
        slope = self._cubic_slope(len(self._coefficients) - 1, t)
        for k in range(len(self._coefficients) - 2, -1, -1):
            slope = np.where(t < self._knots[k + 1], self._cubic_slope(k, t), slope)
        # The clamped curve is flat outside the points' range.
        slope = np.where(theta < self._lo, 0.0, np.where(theta > self._hi, 0.0, slope))
        return _as_output(slope, theta)

    def _cubic(self, k, t):
        c0, c1, c2, c3 = self._coefficients[k]
        x = t - self._knots[k]
        return c0 + x * (c1 + x * (c2 + x * c3))

    def _cubic_slope(self, k, t):
        _, c1, c2, c3 = self._coefficients[k]
        x = t - self._knots[k]
        return c1 + x * (2.0 * c2 + x * 3.0 * c3)

    # -- editing and display ----------------------------------------------------------

    def with_point(self, i: int, angle_deg=None, value=None) -> "CoefficientCurve":
        """A new curve with point ``i`` moved (``None`` keeps that coordinate).

        Raises :class:`ParameterError` if the moved point breaks the rules of
        the constructor (order, range, finiteness) or ``i`` is out of range.
        """
        n = len(self.points)
        if not isinstance(i, (int, _numpy.integer)) or not -n <= i < n:
            raise ParameterError(f"{self.name} point index", i, f"an integer in [0, {n - 1}]")
        i = int(i) % n
        old_angle, old_value = self.points[i]
        points = list(self.points)
        points[i] = (
            old_angle if angle_deg is None else angle_deg,
            old_value if value is None else value,
        )
        return CoefficientCurve(points, name=self.name)

    def __repr__(self) -> str:
        # Shortest round-trip digits (repr), without a trailing ".0" on whole numbers.
        def num(x):
            return str(int(x)) if x.is_integer() else repr(x)

        pts = ", ".join(f"({num(a)}, {num(v)})" for a, v in self.points)
        return f"CoefficientCurve([{pts}], name={self.name!r})"

    def __eq__(self, other):
        if not isinstance(other, CoefficientCurve):
            return NotImplemented
        return self.points == other.points and self.name == other.name

    def __hash__(self):
        return hash((self.points, self.name))


# --- angle of attack, lift and drag directions ---------------------------------------


def angle_of_attack(v_air, n):
    """Angle of attack ``θ = atan((v · n) / |v_t|)`` of each segment, radians (§4.4).

    Computed as ``arctan2(v · n, |v_t|)``, which lies in [-π/2, π/2] because
    ``|v_t| ≥ 0``, and is 0 (not NaN) for ``v = 0``.

    Parameters
    ----------
    v_air : array (..., 3) or CasADi (N, 3)
        Air velocity relative to the surface (wind minus the surface's own
        velocity), m/s.
    n : array (..., 3) or CasADi (N, 3)
        Dorsal (upper) normal of the surface; normalized here.

    Returns
    -------
    theta : array (...) or CasADi (N, 1); a float for a single vector
        Positive when the air strikes the lower (ventral) side. A wing moving
        forward (+x) through still air with its nose pitched up by α,
        ``n = (-sin α, 0, cos α)``, has ``v_air = (-U, 0, 0)`` and θ = α.
    """
    n_hat, _ = np.safe_normalize(n)
    v_normal = np.dot(v_air, n_hat)
    # |v_t| = |v × n̂| has no cancellation, unlike sqrt(|v|² - (v·n)²).
    v_cross_n = np.cross(v_air, n_hat)
    v_tangential = np.safe_sqrt(np.dot(v_cross_n, v_cross_n))
    # arctan2(0, 0) is 0 but its derivative is NaN, and a NaN derivative at
    # zero air speed would poison a CasADi gradient of the (zero) force there:
    # feed arctan2 a harmless point instead.
    defined = v_normal * v_normal + v_tangential * v_tangential > 1e-300
    theta = np.where(
        defined,
        np.arctan2(np.where(defined, v_normal, 0.0), np.where(defined, v_tangential, 1.0)),
        0.0,
    )
    return _as_output(theta, v_normal)


def lift_drag_directions(v_air, n):
    """Unit lift and drag directions ``l``, ``d`` of each segment (§4.4).

    ``d = v / |v|``, ``l = normalize(d × n) × d``: ``l ⟂ d``, in the plane of
    ``v`` and ``n``, always on the dorsal side (``l · n = |d × n| ≥ 0``), so
    a positive ``c_l`` pulls the segment toward its upper side and a negative
    one toward its lower side, whatever the sign of θ.

    Parameters
    ----------
    v_air : array (..., 3) or CasADi (N, 3)
        Air velocity relative to the surface, m/s.
    n : array (..., 3) or CasADi (N, 3)
        Dorsal (upper) normal; normalized here.

    Returns
    -------
    l, d : arrays (..., 3) or CasADi (N, 3)
        Unit vectors, or zero vectors where they are undefined: both where
        ``v = 0``, ``l`` where ``v ∥ n``. Never NaN.
    """
    d, _ = np.safe_normalize(v_air)
    n_hat, _ = np.safe_normalize(n)
    side, _ = np.safe_normalize(np.cross(d, n_hat), tiny=_PARALLEL_TINY)
    lift = np.cross(side, d)
    return lift, d


# --- forces -------------------------------------------------------------------------


def _check_nonnegative(value, name, strict=False):
    """Raise unless a numeric ``value`` is finite and >= 0 (> 0 if strict); symbols pass."""
    if np.is_symbolic(value):
        return
    arr = _numpy.asarray(value.full() if np.is_casadi(value) else value, dtype=float)
    ok = _numpy.all(_numpy.isfinite(arr)) and (_numpy.all(arr > 0) if strict else _numpy.all(arr >= 0))
    if not ok:
        raise ParameterError(name, value, "finite numbers > 0" if strict else "finite numbers >= 0")


def _per_row(x, like):
    """Numeric per-segment values as a CasADi column when ``like`` is CasADi.

    numpy broadcasts ``(N,)`` against the ``(N,)`` results of the shim's
    row-wise products, CasADi needs ``(N, 1)``.
    """
    if np.is_casadi(like) and not np.is_casadi(x):
        arr = _numpy.asarray(x, dtype=float)
        return float(arr) if arr.ndim == 0 else arr.reshape(-1, 1)
    return x


def segment_forces(v_air, n, area, scale, rho, cl, cd):
    """Lift and drag on each vane segment (§4.4).

    ``f_l = ½ c_l(θ) ρ s a |v|² l`` and ``f_d = ½ c_d(θ) ρ s a |v|² d``, with θ
    from :func:`angle_of_attack` and ``l``, ``d`` from
    :func:`lift_drag_directions`.

    Parameters
    ----------
    v_air : array (..., 3) or CasADi (N, 3)
        Air velocity relative to each segment (wind minus segment velocity), m/s.
    n : array (..., 3) or CasADi (N, 3)
        Dorsal (upper) normal of each segment; normalized here.
    area : float or array (...) / (N,)
        Unscaled segment area ``a``, m².
    scale : float or array (...) / (N,)
        Overlap scale ``s`` (:func:`overlap_scale`), dimensionless; 1 for a
        segment that no other overlaps.
    rho : float
        Air density, kg/m³ (:data:`AIR_DENSITY` at sea level).
    cl, cd : CoefficientCurve or callable
        Lift and drag coefficients as functions of θ in radians.

    Returns
    -------
    f_lift, f_drag : arrays (..., 3) or CasADi (N, 3)
        Forces in newtons, in the frame of ``v_air`` and ``n``. Zero (never
        NaN) where the air speed is zero; no lift where ``v ∥ n``.

    Notes
    -----
    A link's aerodynamic force is the sum of these over its segments and its
    torque the sum of ``x × f``, ``x`` from the link's centre of mass to each
    segment's area centre (§4.4).
    """
    for value, name in ((area, "area"), (scale, "scale")):
        _check_nonnegative(value, name)
    _check_nonnegative(rho, "rho", strict=True)
    n_hat, _ = np.safe_normalize(n)
    theta_like = np.dot(v_air, n_hat)
    half_rho_sa = 0.5 * rho * _per_row(scale, theta_like) * _per_row(area, theta_like)
    lift, drag, _ = forces_from_components(np.components(v_air), np.components(n_hat), half_rho_sa, cl, cd)
    return np.vector(*lift), np.vector(*drag)


def forces_from_components(v_air, n_hat, half_rho_sa, cl, cd):
    """Lift, drag and angle of attack (§4.4) from vector components: the kernel of :func:`segment_forces`.

    With ``q = ½ ρ s a |v|²``: ``f_l = q c_l(θ) l`` and ``f_d = q c_d(θ) d``.
    Written without normalizing twice: ``N = (v·v) n̂ - (v·n̂) v`` is
    ``|v|² (n̂ - d (d·n̂))``, a positive multiple of
    ``l = normalize(d × n̂) × d`` (:func:`lift_drag_directions`), and
    ``|N| = |v| |v_t|``; so ``f_l = q c_l N / |N|``, ``f_d = ½ ρ s a c_d |v| v``
    and ``θ = arctan(|v| (v·n̂) / |N|)`` (:func:`angle_of_attack`). No lift
    where ``v ∥ n̂`` (``|N|² ≤ 10⁻²⁴ |v|⁴``), nothing at ``v = 0``, never NaN
    (also in CasADi derivatives). The feathers (:mod:`workbench.feathers`)
    call this per vane segment in their compiled step.

    Parameters
    ----------
    v_air, n_hat : tuples (x, y, z) of floats, numpy arrays or CasADi scalars/columns
        Air velocity relative to the segment (m/s) and its UNIT dorsal normal.
    half_rho_sa : like one component
        ``½ ρ s a`` (kg/m).
    cl, cd : CoefficientCurve or callable

    Returns
    -------
    lift, drag : tuples (x, y, z), N
    theta : angle of attack, rad
    """
    vx, vy, vz = v_air
    nx, ny, nz = n_hat
    vv = vx * vx + vy * vy + vz * vz
    vn = vx * nx + vy * ny + vz * nz
    Nx, Ny, Nz = vv * nx - vn * vx, vv * ny - vn * vy, vv * nz - vn * vz
    NN = Nx * Nx + Ny * Ny + Nz * Nz
    moving = vv > 1e-300
    lifting = NN > _PARALLEL_TINY * vv * vv
    speed = np.where(moving, np.sqrt(np.where(moving, vv, 1.0)), 0.0)
    N_len = np.where(lifting, np.sqrt(np.where(lifting, NN, 1.0)), 0.0)
    # θ = arctan(v·n̂ / |v_t|) with |v_t| = |N| / |v| (arctan of a quotient is about
    # twice as fast as arctan2); ±π/2 where v ∥ n̂, 0 at v = 0. The where()s feed
    # the unused branches harmless values, so no NaN derivative either.
    theta = np.where(
        lifting,
        np.arctan(vn * speed / np.where(lifting, N_len, 1.0)),
        np.where(moving, (0.5 * _numpy.pi) * np.sign(vn), 0.0),
    )
    lift_factor = np.where(lifting, half_rho_sa * cl(theta) * vv / np.where(lifting, N_len, 1.0), 0.0)
    drag_factor = half_rho_sa * cd(theta) * speed
    lift = (lift_factor * Nx, lift_factor * Ny, lift_factor * Nz)
    drag = (drag_factor * vx, drag_factor * vy, drag_factor * vz)
    return lift, drag, theta


def segment_force_total(v_air, n, area, scale, rho, cl, cd):
    """Sum of lift and drag over all segments, newtons, shape (3,) / CasADi (1, 3) (§4.4).

    Parameters are those of :func:`segment_forces`.
    """
    f_lift, f_drag = segment_forces(v_air, n, area, scale, rho, cl, cd)
    fx, fy, fz = np.components(f_lift + f_drag)
    return np.vector(_sum_all(fx), _sum_all(fy), _sum_all(fz))


# --- areas and the overlap scale (Figure 7) -------------------------------------------------


def _sum_all(x):
    """Sum of all entries of a float, numpy array, CasADi matrix or list of them."""
    if isinstance(x, (list, tuple)):
        return _builtins.sum(x) if any(np.is_casadi(v) for v in x) else float(_numpy.sum(x))
    return np.total(x)


def _xyz(points, name):
    """Split points ``(K, 2)`` or ``(K, 3)`` into x, y, z columns (z = 0 for 2-D)."""
    if np.is_casadi(points):
        shape = points.shape
    else:
        points = _numpy.asarray(points, dtype=float)
        shape = points.shape
    if len(shape) != 2 or shape[1] not in (2, 3):
        raise ParameterError(f"{name}.shape", shape, "points of shape (K, 2) or (K, 3)")
    x, y = points[:, 0], points[:, 1]
    z = points[:, 2] if shape[1] == 3 else 0.0 * x
    return x, y, z, shape


def _length(x, y, z):
    # safe_sqrt keeps a CasADi derivative finite at a degenerate (zero-area) quad.
    return np.safe_sqrt(x * x + y * y + z * z)


def polygon_area(vertices):
    """Area of a planar polygon, m² (shoelace formula via the vector area).

    Parameters
    ----------
    vertices : array (K, 2) or (K, 3), or CasADi (K, 2) / (K, 3)
        The corners in order around the polygon, K >= 3, meters. For 3-D
        corners the polygon should be planar (otherwise this is the area of
        its projection onto the plane of its vector area). It must not cross
        itself.

    Returns
    -------
    float (CasADi (1, 1) on CasADi input)
        ``|½ Σ p_k × p_{k+1}|``, here as the fan ``½ Σ (p_k - p_0) × (p_{k+1} - p_0)``.
    """
    x, y, z, shape = _xyz(vertices, "vertices")
    k = shape[0]
    if k < 3:
        raise ParameterError("vertices", vertices, "at least 3 corners")
    # Edges from the first corner; the fan's cross products sum to twice the vector area.
    ax, ay, az = x[1 : k - 1] - x[0], y[1 : k - 1] - y[0], z[1 : k - 1] - z[0]
    bx, by, bz = x[2:k] - x[0], y[2:k] - y[0], z[2:k] - z[0]
    area_vector = (
        _sum_all(ay * bz - az * by),
        _sum_all(az * bx - ax * bz),
        _sum_all(ax * by - ay * bx),
    )
    return _as_output(0.5 * _length(*area_vector), 0.0)


def wing_area(roots, tips):
    """Wing area spanned by a row of feathers, m² (§4.4, Figure 7: ``a_p``, ``a_s``).

    The sum of the quadrilaterals ``root_i, tip_i, tip_{i+1}, root_{i+1}`` of
    adjacent feathers, each by its vector area ``½ (tip_{i+1} - root_i) ×
    (root_{i+1} - tip_i)`` (the shoelace formula of a quadrilateral).

    Parameters
    ----------
    roots, tips : arrays (F, 3) or (F, 2), or CasADi (F, 3) / (F, 2)
        Root and tip points of the F >= 2 feathers, in order along the wing,
        meters.

    Returns
    -------
    float (CasADi (1, 1) on CasADi input)
    """
    rx, ry, rz, r_shape = _xyz(roots, "roots")
    tx, ty, tz, t_shape = _xyz(tips, "tips")
    if tuple(r_shape) != tuple(t_shape):
        raise ParameterError("tips.shape", t_shape, f"the shape of roots, {tuple(r_shape)}")
    f = r_shape[0]
    if f < 2:
        raise ParameterError("roots", roots, "at least 2 feathers (one quadrilateral between neighbours)")
    # Diagonals of each quad: a = tip_{i+1} - root_i, b = root_{i+1} - tip_i.
    ax, ay, az = tx[1:f] - rx[0 : f - 1], ty[1:f] - ry[0 : f - 1], tz[1:f] - rz[0 : f - 1]
    bx, by, bz = rx[1:f] - tx[0 : f - 1], ry[1:f] - ty[0 : f - 1], rz[1:f] - tz[0 : f - 1]
    quad_areas = 0.5 * _length(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
    return _as_output(_sum_all(quad_areas), 0.0)


def overlap_scale(roots, tips, segment_areas):
    """Feather-overlap area scale ``s = a_p / Σ a_i`` of one feather row (§4.4, Figure 7).

    Summing the forces of overlapping feathers counts the overlapped area
    several times; scaling every segment's area by ``s`` makes the row's total
    area the wing area it actually covers. Call once for the primaries
    (``a_p``) and once for the secondaries (``a_s``).

    Parameters
    ----------
    roots, tips : arrays (F, 3) or (F, 2), or CasADi
        Root and tip points of the row's F >= 2 feathers, in order along the
        wing, meters (see :func:`wing_area`).
    segment_areas : float array of any shape, CasADi matrix, or list
        Unscaled areas ``a_i`` of all vane segments of those feathers, m².

    Returns
    -------
    s : float (CasADi (1, 1) on CasADi input)
        Dimensionless; < 1 where feathers overlap.
    """
    if isinstance(segment_areas, (list, tuple)) and not any(np.is_casadi(a) for a in segment_areas):
        segment_areas = _numpy.asarray(segment_areas, dtype=float)
    total = _sum_all(segment_areas)
    if not np.is_symbolic(total):
        if not isinstance(segment_areas, (list, tuple)):
            _check_nonnegative(segment_areas, "segment_areas")
        if not float(total) > 0.0:
            raise ParameterError("segment_areas", segment_areas, "areas with a positive sum")
    return wing_area(roots, tips) / total
