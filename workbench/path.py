"""Flight paths: arc-length splines, merging paths, desired orientation, scenario files (§3, §6, App. B).

The animator's input (§3) is a path ``p(s)``, a 3D curve parametrised by arc
length ``s``, with a desired speed ``|v(s)|`` along it; the desired velocity is
``v(s) = |v(s)| t(s)``, ``t`` the unit tangent. The objective (§5.1) reads the
path at ``s1``, the arc length of the path point closest to the bird at the
end of a wingbeat:

* :class:`FlightPath` — the spline ``p(s)``, its tangent, curvature, principal
  normal, the speed profile, and the closest point;
* :func:`merging_path` — the path ``p'`` of §6 that starts at a bird that has
  drifted off ``p`` and rejoins it gradually;
* :func:`desired_orientation` — the trunk orientation ``q*_r`` of Appendix B
  (and :func:`desired_orientation_from_frame`, the same on the numpy/CasADi
  shim for a symbolic objective; the path itself as an expression is
  :mod:`workbench.path_window`);
* :class:`Scenario`, :func:`load_scenario` — the bundled scenario files
  ``birds/paths/<name>.toml`` (a path, the bird it is made for, the speed at
  the start, the wind and its gusts).

Frames and units: SI, radians; world z up, gravity ``(0, 0, -9.81)`` m/s²;
trunk frame x forward, y left, z up; quaternions ``(x, y, z, w)`` body to world
(as :mod:`workbench.spatial`).

This module sits at layer 1 (DESIGN.md): it uses numpy and scipy (and the
numpy/CasADi shim for Appendix B's symbolic form,
:func:`desired_orientation_from_frame`), never :mod:`workbench.simulate`
(which sits above it) nor any plotting library.
"""

from __future__ import annotations

import dataclasses
import difflib
import math

import casadi
import numpy
from scipy.interpolate import CubicSpline

from workbench import np
from workbench.birds import available_birds
from workbench.errors import BirdFileError, ParameterError
from workbench.files import DataFileReader, is_path, load_data_file
from workbench.spatial import quat_to_rotation
from workbench.wind import Gust, Wind

__all__ = [
    "FlightPath",
    "merging_path",
    "desired_orientation",
    "frame_to_quaternion",
    "desired_orientation_from_frame",
    "axes_to_quaternion",
    "facing_fallback",
    "quaternion_to_matrix",
    "GustSpec",
    "Scenario",
    "PathFileError",
    "available_scenarios",
    "load_scenario",
    "FORMAT_VERSION",
]

#: Gravity of the world frame (m/s²), the same as :data:`workbench.dynamics.GRAVITY`
#: (not imported: dynamics sits above this module).
GRAVITY = (0.0, 0.0, -9.81)

#: Below this curvature (1/m) a path is straight there: its normal is zero.
STRAIGHT_CURVATURE = 1e-9

#: Sub-intervals per spline interval of the arc-length table; with 8-point
#: Gauss-Legendre on each, the arc length is exact to rounding for any path
#: whose control points are not absurdly far apart.
_TABLE_SUBDIVISIONS = 16
_GAUSS_X, _GAUSS_W = numpy.polynomial.legendre.leggauss(8)

# --- the path ---------------------------------------------------------------------


def _as_points(points, name: str) -> numpy.ndarray:
    try:
        array = numpy.array(points, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, points, "an array (n, 3) of control points in m") from None
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 2:
        raise ParameterError(name, points, "an array (n, 3) of control points in m, n >= 2")
    if not numpy.all(numpy.isfinite(array)):
        raise ParameterError(name, points, "finite control points (m)")
    return array


def _as_vector(x, name: str, what: str = "a finite world vector (3,)") -> numpy.ndarray:
    try:
        v = numpy.array(x, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(name, x, what) from None
    if v.size != 3 or not numpy.all(numpy.isfinite(v)):
        raise ParameterError(name, x, what)
    return v


def _finite_scalar(x, name: str, what: str = "a finite number") -> float:
    try:
        value = float(x)
    except (TypeError, ValueError):
        raise ParameterError(name, x, what) from None
    if not math.isfinite(value):
        raise ParameterError(name, x, what)
    return value


@dataclasses.dataclass(frozen=True, eq=False)
class FlightPath:
    """A path ``p(s)`` by arc length ``s`` with a desired speed ``|v(s)|`` (§3, §5.1).

    The control points are interpolated by a cubic spline in the cumulative
    chord length ``u`` with SciPy's ``"not-a-knot"`` end conditions, then
    re-parametrised by arc length. Not-a-knot rather than "natural": a natural
    spline forces zero curvature at both ends, so a path that starts or ends
    in a turn (a circle's arc, the end of a turn scenario) would lose its
    curvature there and Appendix B would ask for no bank; not-a-knot
    reproduces any cubic exactly and leaves the end curvature to the data.
    Two control points give a straight line, three a parabola.

    Parameters
    ----------
    points : array_like (n, 3)
        Control points, m, world frame; n >= 2, finite, no two consecutive
        points equal.
    speeds : array_like (n,)
        Desired speed at each control point, m/s, finite and >= 0. Between
        control points the speed is linear in arc length.
    name : str
        A label (scenario name; a merging path is ``name + "'"``).

    Attributes
    ----------
    length : float
        Total arc length, m.
    knots : ndarray (n,)
        Arc length of each control point, m (``knots[0] = 0``, ``knots[-1] = length``).

    Notes
    -----
    Every method takes ``s`` as a float (returning one value) or an array
    ``(k,)`` (returning ``k`` values), clipped to ``[0, length]``. The map
    ``s -> u`` is a dense table refined by Newton's method on the arc-length
    integral (8-point Gauss-Legendre), so ``|dp/ds| = 1`` to rounding and the
    tangent, curvature and normal are those of the spline itself.
    """

    points: numpy.ndarray
    speeds: numpy.ndarray
    name: str = ""
    length: float = dataclasses.field(init=False)
    knots: numpy.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self):
        points = _as_points(self.points, "points")
        try:
            speeds = numpy.array(self.speeds, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ParameterError("speeds", self.speeds, "an array (n,) of speeds in m/s") from None
        if speeds.size != points.shape[0]:
            raise ParameterError("speeds", self.speeds, f"one speed per control point ({points.shape[0]} values, m/s)")
        if not numpy.all(numpy.isfinite(speeds)) or numpy.any(speeds < 0):
            raise ParameterError("speeds", self.speeds, "finite speeds >= 0 (m/s)")
        chords = numpy.linalg.norm(numpy.diff(points, axis=0), axis=1)
        if not numpy.all(chords > 0):
            i = int(numpy.argmin(chords))
            raise ParameterError("points", self.points, f"no two consecutive control points equal (points {i} and {i + 1} are)")
        u = numpy.concatenate(([0.0], numpy.cumsum(chords)))
        spline = CubicSpline(u, points, bc_type="not-a-knot", axis=0)
        d1, d2 = spline.derivative(1), spline.derivative(2)

        # Arc-length table: s at dense u nodes, integrated per sub-interval.
        m = _TABLE_SUBDIVISIONS
        table_u = numpy.concatenate([numpy.linspace(a, b, m + 1)[:-1] for a, b in zip(u[:-1], u[1:])] + [u[-1:]])
        lo, hi = table_u[:-1], table_u[1:]
        half = 0.5 * (hi - lo)
        nodes = (lo + half)[:, None] + half[:, None] * _GAUSS_X[None, :]
        rates = numpy.linalg.norm(d1(nodes.reshape(-1)), axis=1).reshape(nodes.shape)
        table_s = numpy.concatenate(([0.0], numpy.cumsum(half * (rates @ _GAUSS_W))))

        for key, value in (("points", points), ("speeds", speeds)):
            value.setflags(write=False)
            object.__setattr__(self, key, value)
        knots = table_s[::m].copy()
        knots.setflags(write=False)
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "length", float(table_s[-1]))
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "_spline", spline)
        object.__setattr__(self, "_d1", d1)
        object.__setattr__(self, "_d2", d2)
        object.__setattr__(self, "_table_u", table_u)
        object.__setattr__(self, "_table_s", table_s)
        # Table points for the coarse stage of closest(): no inversion needed.
        object.__setattr__(self, "_table_p", spline(table_u))

    # -- the parameter map s -> u ----------------------------------------------------

    def _arc(self, u, j) -> numpy.ndarray:
        """Arc length (m) at spline parameters ``u`` (k,) inside table intervals ``j`` (k,)."""
        u0 = self._table_u[j]
        half = 0.5 * (u - u0)
        nodes = (u0 + half)[:, None] + half[:, None] * _GAUSS_X[None, :]
        rates = numpy.linalg.norm(self._d1(nodes.reshape(-1)), axis=1).reshape(nodes.shape)
        return self._table_s[j] + half * (rates @ _GAUSS_W)

    def _s(self, u) -> numpy.ndarray:
        """Arc length (m) of spline parameters ``u`` (k,)."""
        tu = self._table_u
        j = numpy.clip(numpy.searchsorted(tu, u, side="right") - 1, 0, tu.size - 2)
        return self._arc(u, j)

    def _u(self, s) -> numpy.ndarray:
        """Spline parameter u (chord length) of arc lengths ``s`` (k,), by Newton on the table."""
        ts, tu = self._table_s, self._table_u
        s = numpy.clip(s, 0.0, self.length)
        j = numpy.clip(numpy.searchsorted(ts, s, side="right") - 1, 0, ts.size - 2)
        u0, u1, s0, s1 = tu[j], tu[j + 1], ts[j], ts[j + 1]
        u = u0 + (u1 - u0) * (s - s0) / (s1 - s0)
        tolerance = 1e-14 * max(1.0, self.length)
        for _ in range(6):  # quadratic convergence from a table interval: 2-3 steps
            error = self._arc(u, j) - s
            if numpy.all(numpy.abs(error) <= tolerance):
                break
            rate = numpy.maximum(numpy.linalg.norm(self._d1(u), axis=1), 1e-12)
            u = numpy.clip(u - error / rate, u0, u1)
        return u

    def _eval(self, s):
        """``(scalar?, u, p', p'')`` at ``s``, derivatives in the chord parameter u."""
        scalar = numpy.ndim(s) == 0
        s = numpy.atleast_1d(numpy.asarray(s, dtype=float))
        if not numpy.all(numpy.isfinite(s)):
            raise ParameterError("s", s, "finite arc lengths (m)")
        u = self._u(s)
        return scalar, u, self._d1(u), self._d2(u)

    # -- the spline itself (for models of the path elsewhere, e.g. workbench.path_window) --

    @property
    def pieces(self) -> tuple[numpy.ndarray, numpy.ndarray]:
        """The cubic pieces of the spline in the chord parameter ``u``: ``(breaks (n,), coefficients (n - 1, 4, 3))``.

        On piece ``j``, ``p(u) = Σ_k c[j, k] (u - breaks[j])^(3 - k)``; the
        control points sit at ``breaks`` (``u`` at them: cumulative chord
        lengths), their arc lengths are :attr:`knots`.
        """
        return self._spline.x.copy(), numpy.moveaxis(self._spline.c, 1, 0).copy()

    def parameter(self, s) -> numpy.ndarray:
        """The spline parameter ``u`` (chord length) of arc lengths ``s`` (k,), clipped to the path."""
        return self._u(numpy.atleast_1d(numpy.asarray(s, dtype=float)))

    # -- geometry ------------------------------------------------------------------------

    def point(self, s):
        """Path point ``p(s)``, m: ``(3,)`` for a float ``s``, ``(k, 3)`` for ``(k,)``; ``s`` clipped to ``[0, length]``."""
        scalar = numpy.ndim(s) == 0
        s = numpy.atleast_1d(numpy.asarray(s, dtype=float))
        if not numpy.all(numpy.isfinite(s)):
            raise ParameterError("s", s, "finite arc lengths (m)")
        p = self._spline(self._u(s))
        return p[0] if scalar else p

    def tangent(self, s):
        """Unit tangent ``t(s) = dp/ds``: ``(3,)`` or ``(k, 3)``."""
        scalar, _, d1, _ = self._eval(s)
        t = d1 / numpy.linalg.norm(d1, axis=1, keepdims=True)
        return t[0] if scalar else t

    def curvature(self, s):
        """Curvature ``κ(s) = |d²p/ds²| = |p' × p''| / |p'|³``, 1/m: float or ``(k,)``."""
        scalar, _, d1, d2 = self._eval(s)
        speed = numpy.linalg.norm(d1, axis=1)
        kappa = numpy.linalg.norm(numpy.cross(d1, d2), axis=1) / speed**3
        return float(kappa[0]) if scalar else kappa

    def normal(self, s):
        """Principal normal ``n(s)``, unit, toward the centre of curvature: ``(3,)`` or ``(k, 3)``.

        Zeros where the curvature is below :data:`STRAIGHT_CURVATURE` (a
        straight stretch has no normal; ``κ n`` is then zero either way).
        """
        scalar, _, d1, d2 = self._eval(s)
        speed = numpy.linalg.norm(d1, axis=1, keepdims=True)
        t = d1 / speed
        # d²p/ds² = (p'' - (p''·t) t) / |p'|²: the part of p'' across the tangent.
        across = (d2 - numpy.sum(d2 * t, axis=1, keepdims=True) * t) / speed**2
        size = numpy.linalg.norm(across, axis=1, keepdims=True)
        n = numpy.where(size >= STRAIGHT_CURVATURE, across / numpy.maximum(size, 1e-300), 0.0)
        return n[0] if scalar else n

    def frame(self, s: float) -> tuple[numpy.ndarray, float, numpy.ndarray]:
        """``(tangent (3,), curvature (1/m), normal (3,))`` at one ``s``, from one evaluation."""
        _, _, d1, d2 = self._eval(numpy.array([float(s)]))
        d1, d2 = d1[0], d2[0]
        speed = float(numpy.linalg.norm(d1))
        t = d1 / speed
        across = (d2 - float(numpy.dot(d2, t)) * t) / speed**2
        kappa = float(numpy.linalg.norm(numpy.cross(d1, d2))) / speed**3
        size = float(numpy.linalg.norm(across))
        n = across / size if size >= STRAIGHT_CURVATURE else numpy.zeros(3)
        return t, kappa, n

    def speed(self, s):
        """Desired speed ``|v(s)|``, m/s, linear in ``s`` between control points: float or ``(k,)``."""
        value = numpy.interp(numpy.clip(s, 0.0, self.length), self.knots, self.speeds)
        return float(value) if numpy.ndim(s) == 0 else value

    def velocity(self, s):
        """Desired velocity ``v(s) = |v(s)| t(s)``, m/s, world: ``(3,)`` or ``(k, 3)``."""
        speed = self.speed(s)
        return (speed * self.tangent(s)) if numpy.ndim(s) == 0 else speed[:, None] * self.tangent(s)

    def at_end(self, s, tolerance: float = 1e-6) -> bool:
        """Whether ``s`` (m) has reached the end of the path (within ``tolerance``, m)."""
        return bool(float(s) >= self.length - tolerance)

    def sample(self, n: int = 200) -> numpy.ndarray:
        """``n`` points evenly spaced in arc length, ``(n, 3)`` m (for plots)."""
        if int(n) < 2:
            raise ParameterError("n", n, "an integer >= 2")
        return self.point(numpy.linspace(0.0, self.length, int(n)))

    def travel_time(self) -> float:
        """Time to fly the path at its desired speeds, s: ``∫ ds / |v(s)|`` (inf if a speed is 0 inside).

        Exact for the piecewise-linear speed profile: over an interval of
        length ``Δs`` from ``v0`` to ``v1`` it takes ``Δs ln(v1/v0) / (v1 - v0)``.
        """
        total = 0.0
        for ds, v0, v1 in zip(numpy.diff(self.knots), self.speeds[:-1], self.speeds[1:]):
            if min(v0, v1) <= 0.0:
                return math.inf
            total += ds / v0 if abs(v1 - v0) < 1e-12 * v0 else ds * math.log(v1 / v0) / (v1 - v0)
        return total

    # -- the closest point ----------------------------------------------------------

    def closest(self, position, s_hint=None, window=None) -> float:
        """Arc length (m) of the path point closest to ``position`` (§5.1: ``s1``).

        Parameters
        ----------
        position : array_like (3,)
            A world point, m.
        s_hint : float, optional
            A guess (the bird's previous ``s``). With it, only
            ``[s_hint - window, s_hint + window]`` is searched, so that a
            path which comes back near itself does not make the bird jump
            ahead (or back) along it.
        window : float, optional
            Half-width of that search interval, m; default: the whole path.

        Returns
        -------
        float
            ``s`` in ``[0, length]`` (in the window), exact to rounding for an
            interior minimum: a coarse search over the dense arc-length table
            (16 samples per control-point interval), then Newton's method,
            safeguarded by bisection, on ``(p - x) · dp/du = 0`` between the
            best sample's neighbours.
        """
        x = _as_vector(position, "position", "a finite world point (3,), m")
        lo, hi = 0.0, self.length
        if s_hint is not None:
            hint = _finite_scalar(s_hint, "s_hint", "a finite arc length (m)")
            if window is not None:
                w = _finite_scalar(window, "window", "a half-width >= 0 (m)")
                if w < 0:
                    raise ParameterError("window", window, "a half-width >= 0 (m)")
                lo, hi = max(0.0, hint - w), min(self.length, hint + w)
                if lo > hi:  # a hint far beyond the path: the nearer end's neighbourhood
                    lo = hi = min(max(hint, 0.0), self.length)
        if hi - lo <= 0.0:
            return float(lo)

        # Work in the spline parameter u, where p and its derivatives need no
        # inversion; the answer is turned into arc length at the end.
        u_lo, u_hi = self._u(numpy.array([lo, hi]))
        spline, d1, d2 = self._spline, self._d1, self._d2

        def gradient(u):  # (p(u) - x) · p'(u): half the derivative of |p - x|² in u
            return float(numpy.dot(spline(u) - x, d1(u)))

        def dist2(u):
            r = spline(u) - x
            return float(numpy.dot(r, r))

        # Coarse: the table samples inside the window, plus its two ends.
        tu = self._table_u
        inside = (tu > u_lo) & (tu < u_hi)
        cand_u = numpy.concatenate(([u_lo], tu[inside], [u_hi]))
        cand_p = numpy.concatenate((spline(numpy.array([u_lo])), self._table_p[inside], spline(numpy.array([u_hi]))))
        i = int(numpy.argmin(numpy.sum((cand_p - x) ** 2, axis=1)))
        best = cand_u[i]
        a, b = cand_u[max(i - 1, 0)], cand_u[min(i + 1, cand_u.size - 1)]
        g_a, g_b = gradient(a), gradient(b)
        if g_a < 0.0 < g_b:
            # Safeguarded Newton (bisection when a step leaves the bracket) on
            # the gradient, which changes sign across the minimum.
            u = best if a < best < b else 0.5 * (a + b)
            for _ in range(60):
                r, t1, t2 = spline(u) - x, d1(u), d2(u)
                g = float(numpy.dot(r, t1))
                if g == 0.0:
                    break
                if g < 0.0:
                    a = u
                else:
                    b = u
                slope = float(numpy.dot(t1, t1) + numpy.dot(r, t2))
                step = g / slope if slope > 0.0 else math.inf
                trial = u - step
                if not a < trial < b:
                    trial = 0.5 * (a + b)
                if abs(trial - u) <= 1e-15 * max(1.0, abs(u)) or b - a <= 1e-15 * max(1.0, abs(u)):
                    u = trial
                    break
                u = trial
            if dist2(u) <= dist2(best):
                best = u
        elif g_a >= 0.0 and dist2(a) < dist2(best):  # the distance grows from a: a window end
            best = a
        elif g_b <= 0.0 and dist2(b) < dist2(best):
            best = b
        if best <= u_lo:
            return float(lo)
        if best >= u_hi:
            return float(hi)
        return float(min(max(self._s(numpy.array([best]))[0], lo), hi))


# --- the merging path (§6) --------------------------------------------------------

#: Bounds of the default shortest merge, m (see :func:`merging_path`).
MIN_MERGE_LENGTH_M = 2.0
MAX_MERGE_LENGTH_M = 10.0

#: Below this distance (m) from the path the bird is on it.
ON_PATH_M = 1e-9

#: Samples of the merge segment, and largest spacing of the samples of p
#: after the merge point (m); p's own control points are kept too.
_MERGE_SAMPLES = 32
_REST_SPACING_M = 0.5


def _quintic_hermite(p0, t0, k0, p1, t1, k1, scale, tau):
    """Quintic Hermite curve (k, 3) at ``tau`` (k,) in [0, 1].

    Ends ``p0``, ``p1``; first derivatives ``scale t0``, ``scale t1``; second
    derivatives ``scale² k0``, ``scale² k1`` (in tau). With unit tangents and
    curvature vectors ``k = d²p/ds²``, the curve leaves ``p0`` along ``t0``
    curving by ``k0`` and arrives at ``p1`` along ``t1`` curving by ``k1``: C2
    (in arc length) with whatever it joins.
    """
    t = tau[:, None]
    t2, t3, t4, t5 = t * t, t**3, t**4, t**5
    h0 = 1 - 10 * t3 + 15 * t4 - 6 * t5
    h1 = t - 6 * t3 + 8 * t4 - 3 * t5
    h2 = 0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5
    h3 = 0.5 * t3 - t4 + 0.5 * t5
    h4 = -4 * t3 + 7 * t4 - 3 * t5
    h5 = 10 * t3 - 15 * t4 + 6 * t5
    return (
        h0 * p0 + h1 * (scale * t0) + h2 * (scale**2 * k0) + h3 * (scale**2 * k1) + h4 * (scale * t1) + h5 * p1
    )


def _rest_of(path: FlightPath, s_from: float) -> numpy.ndarray:
    """Arc lengths (m) sampling ``path`` from ``s_from`` to its end, ``(k,)``, first ``s_from``.

    p's own knots are kept and samples added between them, at most
    :data:`_REST_SPACING_M` and a quarter of a knot interval apart, so that a
    spline through the sampled points reproduces p (the test holds it to 1 mm).
    """
    s = [s_from]
    knots = path.knots
    edges = numpy.concatenate(([s_from], knots[knots > s_from + 1e-9]))
    if edges[-1] < path.length - 1e-9:
        edges = numpy.append(edges, path.length)
    for a, b in zip(edges[:-1], edges[1:]):
        n = max(4, int(math.ceil((b - a) / _REST_SPACING_M)))
        s.extend(numpy.linspace(a, b, n + 1)[1:])
    return numpy.array(s)


def merging_path(
    path: FlightPath,
    position,
    s_closest=None,
    *,
    merge_length=None,
    min_merge_length=None,
    ahead_factor: float = 4.0,
) -> FlightPath:
    """The merging path ``p'`` from a bird that drifted off ``p`` back to ``p`` (§6).

    ``p'`` starts AT ``position``, leaving it along p's tangent at the closest
    point ``s_c``, and rejoins ``p`` at ``p(s_m)``, ``s_m = s_c + L``, along
    p's tangent and with p's curvature there (a quintic Hermite segment: C2 at
    the join); after it, ``p'`` is the rest of ``p``, sampled densely enough
    that its spline reproduces ``p`` to well under a millimetre. Its speeds are
    p's at the corresponding ``s`` (linear in the segment's parameter), so
    ``|v'| = |v|`` while ``v' = |v| t'`` follows ``p'``.

    Parameters
    ----------
    path : FlightPath
        The path ``p``.
    position : array_like (3,)
        The bird's position (trunk centre of gravity), m, world.
    s_closest : float, optional
        ``s_c``, when the caller already has it (from ``path.closest`` with a
        hint); default ``path.closest(position)``.
    merge_length : float, optional
        ``L`` (m, > 0). Default ``max(min_merge_length, ahead_factor * deviation)``,
        ``deviation = |position - p(s_c)|``: the further off, the gentler the return.
    min_merge_length : float, optional
        Shortest default ``L``, m. Default ``0.1 * path.length`` clipped to
        ``[2 m, 10 m]``: a tenth of a bundled full flight is 3-7 m, one to two
        eagle wingbeats (4 m each) and four to eight sparrow beats (0.8 m);
        the floor keeps a short scenario's merge from turning sharply, the
        cap keeps a long path's merge from wandering.
    ahead_factor : float
        ``L`` per metre of deviation (> 0): 4 keeps the return within ~15 deg
        of the path's direction.

    Returns
    -------
    FlightPath
        ``p'``, named ``path.name + "'"``. If ``s_m`` passes the end of ``p``
        the segment ends at p's end. If the bird is on ``p`` (deviation below
        :data:`ON_PATH_M`), ``p'`` is ``p`` from ``s_c`` on.
    """
    if not isinstance(path, FlightPath):
        raise ParameterError("path", path, "a FlightPath")
    x = _as_vector(position, "position", "a finite world point (3,), m")
    if s_closest is None:
        s_c = path.closest(x)
    else:
        s_c = min(max(_finite_scalar(s_closest, "s_closest", "a finite arc length (m)"), 0.0), path.length)
    factor = _finite_scalar(ahead_factor, "ahead_factor", "a number > 0")
    if factor <= 0:
        raise ParameterError("ahead_factor", ahead_factor, "a number > 0")
    name = path.name + "'"
    on = path.point(s_c)
    deviation = float(numpy.linalg.norm(x - on))

    if deviation < ON_PATH_M:
        s = _rest_of(path, s_c)
        if s[-1] - s[0] < 1e-6:  # at the very end: a short straight continuation
            t = path.tangent(path.length)
            return FlightPath(numpy.array([x, x + 1e-3 * t]), [path.speed(path.length)] * 2, name)
        pts = path.point(s)
        pts[0] = x
        return FlightPath(pts, path.speed(s), name)

    if merge_length is not None:
        L = _finite_scalar(merge_length, "merge_length", "a merge length > 0 (m)")
        if L <= 0:
            raise ParameterError("merge_length", merge_length, "a merge length > 0 (m)")
    else:
        if min_merge_length is None:
            floor = min(max(0.1 * path.length, MIN_MERGE_LENGTH_M), MAX_MERGE_LENGTH_M)
        else:
            floor = _finite_scalar(min_merge_length, "min_merge_length", "a length >= 0 (m)")
            if floor < 0:
                raise ParameterError("min_merge_length", min_merge_length, "a length >= 0 (m)")
        L = max(floor, factor * deviation)
    s_m = min(s_c + L, path.length)

    target = path.point(s_m)
    chord = float(numpy.linalg.norm(target - x))
    if chord < 1e-6:  # the bird is (nearly) at p's end already
        t = path.tangent(path.length)
        return FlightPath(numpy.array([x, x + 1e-3 * t]), [path.speed(path.length)] * 2, name)
    t0, t1 = path.tangent(s_c), path.tangent(s_m)
    k0 = path.curvature(s_c) * path.normal(s_c)  # keep turning as p turns there
    k1 = path.curvature(s_m) * path.normal(s_m)
    # Samples crowded toward both ends (Chebyshev-Lobatto): the spline of p'
    # then leaves the bird and meets p with the segment's own tangents
    # (uniform samples leave ~0.05 deg of error at the ends, these ~1e-4 deg).
    tau = 0.5 - 0.5 * numpy.cos(numpy.pi * numpy.linspace(0.0, 1.0, _MERGE_SAMPLES + 1))
    # The chord as the derivative scale: the usual choice that keeps a Hermite
    # segment free of loops for end tangents within 90 deg of the chord.
    segment = _quintic_hermite(x, t0, k0, target, t1, k1, chord, tau)
    seg_speeds = path.speed(s_c + tau * (s_m - s_c))
    if s_m >= path.length - 1e-9:
        return FlightPath(segment, seg_speeds, name)
    rest = _rest_of(path, s_m)[1:]
    return FlightPath(
        numpy.concatenate((segment, path.point(rest))),
        numpy.concatenate((seg_speeds, path.speed(rest))),
        name,
    )


# --- orientation (Appendix B) -------------------------------------------------------


def frame_to_quaternion(forward, left, up) -> numpy.ndarray:
    """Quaternion ``(x, y, z, w)``, ``w >= 0``, of the rotation whose columns are the body axes.

    Parameters
    ----------
    forward, left, up : array_like (3,)
        The body x, y, z axes in world coordinates: a right-handed frame
        (``left = up × forward``). A frame slightly off orthonormal is first
        projected onto the nearest rotation (SVD).

    Returns
    -------
    ndarray (4,)
        Unit quaternion, body to world, by Shepperd's method (the largest of
        ``w, x, y, z`` computed first, so that no division is by a small number).
    """
    R = numpy.column_stack([_as_vector(v, name, "a finite axis (3,)") for v, name in ((forward, "forward"), (left, "left"), (up, "up"))])
    U, sv, Vt = numpy.linalg.svd(R)
    if sv[-1] < 1e-9 or numpy.linalg.det(R) <= 0:
        raise ParameterError("forward, left, up", R.T.tolist(), "three independent axes forming a right-handed frame (left = up x forward)")
    R = U @ Vt
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    i = int(numpy.argmax([trace, R[0, 0], R[1, 1], R[2, 2]]))
    if i == 0:
        w = 0.5 * math.sqrt(1.0 + trace)
        f = 0.25 / w
        q = [(R[2, 1] - R[1, 2]) * f, (R[0, 2] - R[2, 0]) * f, (R[1, 0] - R[0, 1]) * f, w]
    elif i == 1:
        x = 0.5 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        f = 0.25 / x
        q = [x, (R[0, 1] + R[1, 0]) * f, (R[0, 2] + R[2, 0]) * f, (R[2, 1] - R[1, 2]) * f]
    elif i == 2:
        y = 0.5 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        f = 0.25 / y
        q = [(R[0, 1] + R[1, 0]) * f, y, (R[1, 2] + R[2, 1]) * f, (R[0, 2] - R[2, 0]) * f]
    else:
        z = 0.5 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        f = 0.25 / z
        q = [(R[0, 2] + R[2, 0]) * f, (R[1, 2] + R[2, 1]) * f, z, (R[1, 0] - R[0, 1]) * f]
    q = numpy.array(q)
    q /= numpy.linalg.norm(q)
    return -q if q[3] < 0 else q


def quaternion_to_matrix(q) -> numpy.ndarray:
    """Rotation matrix ``(3, 3)`` (body to world) of the quaternion ``(x, y, z, w)``.

    :func:`workbench.spatial.quat_to_rotation` on numpy input; its columns are
    the body axes forward, left, up in world coordinates.
    """
    quat = numpy.array(q, dtype=float).reshape(-1)
    if quat.size != 4 or not numpy.all(numpy.isfinite(quat)) or not numpy.linalg.norm(quat) > 0:
        raise ParameterError("q", q, "a finite non-zero quaternion (x, y, z, w)")
    return numpy.asarray(quat_to_rotation(quat), dtype=float)


def _horizontal(v) -> numpy.ndarray | None:
    """Unit horizontal direction of ``v`` (3,), or None when ``v`` is (near-)vertical or zero."""
    v = numpy.asarray(v, dtype=float)
    size = float(numpy.linalg.norm(v))
    h = numpy.array([v[0], v[1], 0.0])
    size_h = float(numpy.linalg.norm(h))
    if not size > 0.0 or size_h <= 1e-6 * size:
        return None
    return h / size_h


def _facing(heading: numpy.ndarray, up: numpy.ndarray) -> numpy.ndarray | None:
    """Unit forward axis perpendicular to ``up`` whose horizontal part is along ``heading``, or None.

    The direction common to the plane across ``up`` and the vertical plane
    through ``heading``: ``(z × h) × up = h up_z - z (h·up)``. Plain
    Gram-Schmidt (``h - (h·up) up``) agrees with it in a pure bank or a pure
    pitch but turns the heading when the bird both banks and pitches; this
    keeps the heading exactly, as Appendix B asks.
    """
    f = heading * up[2] - numpy.array([0.0, 0.0, 1.0]) * float(numpy.dot(heading, up))
    if up[2] < 0:  # upside down (a push-over stronger than g): still face forward
        f = -f
    size = float(numpy.linalg.norm(f))
    if size > 1e-6:
        return f / size
    # up (nearly) horizontal: the heading's part across up, if any.
    f = heading - float(numpy.dot(heading, up)) * up
    size = float(numpy.linalg.norm(f))
    return f / size if size > 1e-6 else None


def desired_orientation(
    path: FlightPath,
    s1,
    speed_start,
    speed_end,
    duration,
    *,
    wind=(0.0, 0.0, 0.0),
    previous_forward=None,
    gravity=GRAVITY,
    flare: bool = False,
) -> numpy.ndarray:
    """Desired trunk orientation ``q*_r(s1)`` at the end of a wingbeat (Appendix B).

    The trunk's up axis (body z) is aligned with the desired acceleration
    ``a* = a_c + a_t - g``:

    * ``a_c = |q̇_p(t1)|² κ(s1) n(s1)``, the centripetal acceleration of
      flying the path's curve at the bird's speed (the paper prints a factor
      ``m``, which would make it a force: read without it);
    * ``a_t = -R(|q̇_p(t0)| - |q̇_p(t1)|) / (t1 - t0) · v(s1)/|v(s1)|``, the
      braking of a bird slowing down (``R(x) = max(x, 0)``; speeding up is
      ignored, as in the paper), which tilts the up axis back;
    * ``-g``, so that level straight flight holds the trunk upright.

    With ``flare`` (beyond the paper) ``a_t`` is the braking the path asks
    for instead: ``-R(|q̇_p(t0)| - |v(s1)|) / (t1 - t0) · t``, from the
    bird's speed at the start to the path's desired speed at ``s1``. The
    paper's ``a_t`` is the bird's own slowing down, so a wingbeat that does
    not brake is never asked to tilt back; with ``flare`` a bird faster than
    its path is asked to pitch up, tilting its lift back to brake (a
    landing's flare), by ``atan(|a_t| / g)`` in level flight.

    The forward axis (body x) is perpendicular to up with its horizontal part
    along the horizontal part of the desired airspeed ``v(s1) - wind``; body
    y (left) completes the frame, ``y = z × x``.

    Parameters
    ----------
    path : FlightPath
        The path the bird follows (``p'`` during a merge).
    s1 : float
        Arc length of the path point closest to the bird at ``t1``, m.
    speed_start, speed_end : float
        The bird's speed ``|q̇_p|`` at the wingbeat's start and end, m/s.
    duration : float
        ``t1 - t0``, s (> 0).
    wind : array_like (3,)
        Air velocity at the bird, m/s, world.
    previous_forward : array_like (3,), optional
        The previous facing direction (world), used where the airspeed's
        horizontal part vanishes (a vertical path, or a wind that cancels the
        bird's airspeed): Appendix B is undefined there.
    gravity : array_like (3,)
        m/s², world.
    flare : bool
        Brake toward the path's speed (above); default False, the paper's.

    Returns
    -------
    ndarray (4,)
        Unit quaternion ``(x, y, z, w)``, ``w >= 0``, body to world; never NaN.

    Notes
    -----
    Facing fallbacks, in order: ``previous_forward``'s horizontal part; the
    horizontal part of the path's tangent at the nearest ``s < s1`` where it
    is not vertical; world +x. If ``|a*|`` vanishes (free fall along the
    path) the up axis is world up. ``a_t`` uses the tangent ``t(s1)`` as
    ``v/|v|``, defined even where the desired speed is zero.
    """
    if not isinstance(path, FlightPath):
        raise ParameterError("path", path, "a FlightPath")
    s1 = _finite_scalar(s1, "s1", "a finite arc length (m)")
    v0 = _finite_scalar(speed_start, "speed_start", "a finite speed >= 0 (m/s)")
    v1 = _finite_scalar(speed_end, "speed_end", "a finite speed >= 0 (m/s)")
    for name, value, raw in (("speed_start", v0, speed_start), ("speed_end", v1, speed_end)):
        if value < 0:
            raise ParameterError(name, raw, "a finite speed >= 0 (m/s)")
    dt = _finite_scalar(duration, "duration", "a wingbeat duration > 0 (s)")
    if dt <= 0:
        raise ParameterError("duration", duration, "a wingbeat duration > 0 (s)")
    wind = _as_vector(wind, "wind", "a finite wind vector (3,), m/s")
    g = _as_vector(gravity, "gravity", "a finite gravity vector (3,), m/s²")

    if not isinstance(flare, (bool, numpy.bool_)):
        raise ParameterError("flare", flare, "True or False")
    t, kappa, n = path.frame(s1)
    a_c = v1**2 * kappa * n
    a_t = -max(v0 - (float(path.speed(s1)) if flare else v1), 0.0) / dt * t
    a_star = a_c + a_t - g
    size = float(numpy.linalg.norm(a_star))
    up = a_star / size if size > 1e-9 else numpy.array([0.0, 0.0, 1.0])

    previous = None
    if previous_forward is not None:
        previous = _as_vector(previous_forward, "previous_forward", "a finite world direction (3,)")
    candidates = (  # lazily: the search back along the path only when needed
        lambda: _horizontal(path.speed(s1) * t - wind),
        lambda: None if previous is None else _horizontal(previous),
        lambda: _recent_heading(path, s1),
        lambda: numpy.array([1.0, 0.0, 0.0]),
    )
    forward = None
    for candidate in candidates:
        heading = candidate()
        if heading is not None:
            forward = _facing(heading, up)
            if forward is not None:
                break
    if forward is None:  # up along every candidate: any axis across up
        other = numpy.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else numpy.array([0.0, 1.0, 0.0])
        forward = other - float(numpy.dot(other, up)) * up
        forward /= numpy.linalg.norm(forward)
    left = numpy.cross(up, forward)
    return frame_to_quaternion(forward, left, up)


def _recent_heading(path: FlightPath, s1: float) -> numpy.ndarray | None:
    """Horizontal heading of the path's tangent at the nearest ``s <= s1`` where it is not vertical."""
    s = numpy.linspace(min(max(s1, 0.0), path.length), 0.0, 201)
    for t in path.tangent(s):
        h = _horizontal(t)
        if h is not None:
            return h
    return None


# --- Appendix B on the shim (numpy or CasADi), for the symbolic objective -----------------------


def _shim_vector(v):
    """A 3-vector as the shim holds one: numpy (3,), CasADi a row (1, 3)."""
    if np.is_casadi(v):
        return v.T if v.shape == (3, 1) else v
    return numpy.asarray(v, dtype=float).reshape(3)


def axes_to_quaternion(forward, left, up):
    """:func:`frame_to_quaternion` on the shim: Shepperd's method with its branches as ``where``.

    ``forward``, ``left``, ``up``: an orthonormal right-handed frame (numpy
    (3,) or CasADi 3-vectors); no projection onto the nearest rotation (the
    frames of :func:`desired_orientation_from_frame` are orthonormal by
    construction). Returns ``(x, y, z, w)``, ``w >= 0``: numpy (4,) or a
    CasADi row (1, 4). Every branch stays finite for every input (square
    roots of at least 1/4), so derivatives through the unused branches are
    never NaN.
    """
    r00, r10, r20 = np.components(_shim_vector(forward))
    r01, r11, r21 = np.components(_shim_vector(left))
    r02, r12, r22 = np.components(_shim_vector(up))
    trace = r00 + r11 + r22

    def half_root(x):  # the largest of the four is >= 1 for a rotation: 1/4 only guards the others
        return 0.5 * np.sqrt(np.maximum(x, 0.25))

    w0 = half_root(1.0 + trace)
    q0 = [(r21 - r12) * 0.25 / w0, (r02 - r20) * 0.25 / w0, (r10 - r01) * 0.25 / w0, w0]
    x1 = half_root(1.0 + r00 - r11 - r22)
    q1 = [x1, (r01 + r10) * 0.25 / x1, (r02 + r20) * 0.25 / x1, (r21 - r12) * 0.25 / x1]
    y2 = half_root(1.0 - r00 + r11 - r22)
    q2 = [(r01 + r10) * 0.25 / y2, y2, (r12 + r21) * 0.25 / y2, (r02 - r20) * 0.25 / y2]
    z3 = half_root(1.0 - r00 - r11 + r22)
    q3 = [(r02 + r20) * 0.25 / z3, (r12 + r21) * 0.25 / z3, z3, (r10 - r01) * 0.25 / z3]
    first = trace >= np.maximum(r00, np.maximum(r11, r22))  # numpy.argmax's order: ties go to the earlier case
    second = r00 >= np.maximum(r11, r22)
    third = r11 >= r22
    q = [np.where(first, a, np.where(second, b, np.where(third, c, d))) for a, b, c, d in zip(q0, q1, q2, q3)]
    size = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = np.where(q[3] < 0, -1.0, 1.0)
    return np.join_columns([sign * c / size for c in q])


def _constant_like(c, like):
    """A numeric 3-vector in the form of ``like``: numpy (3,), or a CasADi row (1, 3)."""
    c = numpy.asarray(c, dtype=float).reshape(3)
    return casadi.DM(c).T if np.is_casadi(like) else c


def _shim_horizontal(v):
    """``(unit horizontal direction of v, whether it exists)`` on the shim (:func:`_horizontal`)."""
    vx, vy, vz = np.components(v)
    size = np.sqrt(vx * vx + vy * vy + vz * vz)
    size_h = np.sqrt(vx * vx + vy * vy)
    ok = size_h > 1e-6 * size
    safe = np.where(ok, size_h, 1.0)
    return np.vector(vx / safe, vy / safe, 0.0 * vz), ok


def _shim_facing(heading, up):
    """``(forward, whether it exists)`` on the shim (:func:`_facing`)."""
    hx, hy, hz = np.components(heading)
    ux, uy, uz = np.components(up)
    along = hx * ux + hy * uy + hz * uz
    sign = np.where(uz < 0, -1.0, 1.0)
    f = np.vector(sign * hx * uz, sign * hy * uz, sign * (hz * uz - along))
    size = np.norm(f)
    g = np.vector(hx - along * ux, hy - along * uy, hz - along * uz)
    size_g = np.norm(g)
    first, second = size > 1e-6, size_g > 1e-6
    f_unit = np.scale(1.0 / np.where(first, size, 1.0), f)
    g_unit = np.scale(1.0 / np.where(second, size_g, 1.0), g)
    return np.where(first, f_unit, g_unit), np.maximum(first, second)


def facing_fallback(path: FlightPath, s1: float, previous_forward=None) -> numpy.ndarray:
    """The heading :func:`desired_orientation` falls back on where the airspeed is (near-)vertical (numpy, (3,)).

    ``previous_forward``'s horizontal part, else the path's last
    non-vertical heading before ``s1``, else world +x: the 2nd to 4th of its
    facing candidates, for :func:`desired_orientation_from_frame`.
    """
    for candidate in (
        lambda: None if previous_forward is None else _horizontal(_as_vector(previous_forward, "previous_forward", "a finite world direction (3,)")),
        lambda: _recent_heading(path, float(s1)),
    ):
        heading = candidate()
        if heading is not None:
            return heading
    return numpy.array([1.0, 0.0, 0.0])


def desired_orientation_from_frame(
    tangent, curvature_vector, desired_speed, speed_start, speed_end, duration, *, wind=(0.0, 0.0, 0.0), fallback_heading=(1.0, 0.0, 0.0), gravity=GRAVITY, ramp=None, flare=False
):
    """Appendix B's ``q*_r(s1)`` from the path's frame at ``s1``, on the shim (numpy or CasADi).

    :func:`desired_orientation` for a symbolic objective: the same equations
    (``a* = a_c + a_t - g``, ``a_c = |q̇_p(t1)|² κ n``, ``a_t = -R(|q̇_p(t0)|
    - |q̇_p(t1)|) / Δt · t``; the facing along the horizontal airspeed), with
    every branch as a ``where``.

    Parameters
    ----------
    tangent : (3,)
        The path's unit tangent ``t(s1)``.
    curvature_vector : (3,)
        ``κ(s1) n(s1) = d²p/ds²`` (zero on a straight stretch).
    desired_speed : float
        ``|v(s1)|``, m/s.
    speed_start, speed_end, duration : float
        ``|q̇_p(t0)|``, ``|q̇_p(t1)|`` (m/s) and ``t1 - t0`` (s).
    wind : (3,)
        Air velocity at the bird at the end, m/s.
    fallback_heading : (3,)
        A unit horizontal heading for when the airspeed is (near-)vertical
        (:func:`facing_fallback`: what :func:`desired_orientation` would try next).
    ramp : callable, optional
        ``R`` of the braking term (default ``max(x, 0)``; a smooth one for gradients).
    flare : bool, or a CasADi 0/1
        ``a_t`` brakes toward ``desired_speed`` instead of ``speed_end``
        (:func:`desired_orientation`'s ``flare``); default False, the paper's.

    Returns
    -------
    numpy (4,) or CasADi (1, 4)
        ``(x, y, z, w)``, ``w >= 0``. On numpy input it equals
        :func:`desired_orientation` (to rounding) whenever that one's first
        or second facing candidate applies.
    """
    symbolic = np.is_casadi(tangent, curvature_vector, wind, fallback_heading, desired_speed, speed_start, speed_end, duration, flare)

    def vector(v):  # every 3-vector in one form: numpy (3,), or CasADi rows (1, 3) if anything is CasADi
        v = _shim_vector(v)
        return _constant_like(v, casadi.DM()) if symbolic and not np.is_casadi(v) else v

    t, k, wind = vector(tangent), vector(curvature_vector), vector(wind)
    target = np.where(flare, desired_speed, speed_end) if np.is_casadi(flare) else (desired_speed if flare else speed_end)
    braking = np.maximum(speed_start - target, 0.0) if ramp is None else ramp(speed_start - target)
    a_star = np.scale(speed_end**2, k) - np.scale(braking / duration, t) - _constant_like(gravity, t)
    size = np.norm(a_star)
    lifted = size > 1e-9
    up = np.where(lifted, np.scale(1.0 / np.where(lifted, size, 1.0), a_star), _constant_like((0.0, 0.0, 1.0), a_star))

    heading, has_heading = _shim_horizontal(np.scale(desired_speed, t) - wind)
    fallback = vector(fallback_heading)
    heading = np.where(has_heading, heading, fallback)
    forward, ok = _shim_facing(heading, up)
    forward_fallback, ok_fallback = _shim_facing(fallback, up)
    ux, uy, uz = np.components(up)
    other = np.where(np.abs(ux) < 0.9, _constant_like((1.0, 0.0, 0.0), up), _constant_like((0.0, 1.0, 0.0), up))
    across = other - np.scale(np.dot(other, up), up)
    across = np.scale(1.0 / np.norm(across), across)
    forward = np.where(ok, forward, np.where(ok_fallback, forward_fallback, across))
    left = np.cross(up, forward)
    return axes_to_quaternion(forward, left, up)


# --- scenarios (birds/paths/*.toml) ---------------------------------------------------

#: The scenario file format this loader reads.
FORMAT_VERSION = 1

#: Largest speed accepted (m/s): beyond it a value is a typo, not a bird.
MAX_SPEED = 60.0

#: Largest |coordinate| of a control point (m).
MAX_COORDINATE_M = 1.0e4


class PathFileError(BirdFileError):
    """A scenario file (``birds/paths/<name>.toml``) is malformed.

    A :class:`workbench.errors.BirdFileError` (so ``except BirdFileError``
    catches both kinds of data file), with the same attributes: ``path`` (the
    file), ``field`` (the dotted field, ``"path.speeds_m_per_s"``; ``""`` for
    the file as a whole), ``expected`` and ``found``.
    """


#: A gust of a scenario file: the simulator's :class:`workbench.wind.Gust` (the same thing, one class).
GustSpec = Gust


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A flight to synthesize: a path, the bird it is made for, the start and the wind (§6, §7).

    Attributes
    ----------
    name : str
        The file's name without ``.toml`` (``"eagle-full"``).
    description : str
    bird : str
        The bird the path is scaled for (a bundled bird's name, or a bird file path).
    path : FlightPath
        ``p(s)``, ``|v(s)|``.
    start_speed : float
        Initial speed along ``p``'s tangent at ``s = 0``, m/s (for a takeoff,
        the small speed of the jump).
    wind : tuple of 3 floats
        Constant wind, m/s, world.
    gusts : tuple of workbench.wind.Gust
    source : str
        The file read.
    sources : dict
        Source of each sourced entry, keyed by its dotted field.
    """

    name: str
    description: str
    bird: str
    path: FlightPath
    start_speed: float
    wind: tuple = (0.0, 0.0, 0.0)
    gusts: tuple = ()
    source: str = ""
    sources: dict = dataclasses.field(default_factory=dict, compare=False)

    @property
    def wind_field(self) -> Wind:
        """The scenario's air: its constant wind plus its gusts (:class:`workbench.wind.Wind`)."""
        return Wind(constant=tuple(self.wind), gusts=tuple(self.gusts))

    @property
    def flight_time(self) -> float:
        """Time to fly the path at its desired speeds, s (:meth:`FlightPath.travel_time`)."""
        return self.path.travel_time()


def _bundled_paths():
    # Scenarios live in the bird files' paths/ folder (workbench.birds.bundled_folder).
    from workbench.birds import bundled_folder

    return bundled_folder().joinpath("paths")


def available_scenarios() -> tuple[str, ...]:
    """Names of the bundled scenario files (``birds/paths/*.toml`` without ``.toml``), sorted."""
    folder = _bundled_paths()
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_scenario(name_or_path) -> Scenario:
    """Load and validate a scenario file (§6, §7).

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A bundled scenario's name (one of :func:`available_scenarios`,
        ``"eagle-full"``) or the path of a ``.toml`` scenario file.

    Returns
    -------
    Scenario

    Raises
    ------
    PathFileError
        If the name is unknown, the file unreadable or not TOML, or any field
        missing, unknown, of the wrong type or count, non-finite, out of
        range or unsourced. The error names the file, the dotted field and
        what was expected.
    """
    path, filename, data = load_data_file(name_or_path, _bundled_paths(), available_scenarios(), "scenario", PathFileError)
    return _ScenarioReader(path, data).scenario(filename[: -len(".toml")] if filename.endswith(".toml") else filename)


_TOP_KEYS = ("format_version", "name", "description", "bird", "start", "path", "wind")
_GUST_KEYS = ("start_s", "duration_s", "vector_m_per_s", "ramp_s", "source")


class _ScenarioReader(DataFileReader):
    """Reads one parsed scenario file (the data files' reader, :mod:`workbench.files`, with the scenario schema)."""

    error = PathFileError

    def text(self, table: dict, where: str, key: str) -> str:
        return self.string(table, where, key)

    def table(self, parent: dict, where: str, key: str, allowed, required: bool = True) -> dict | None:
        return self.subtable(parent, where, key, allowed, required)

    # -- the tables ------------------------------------------------------------------

    def start(self) -> float:
        table = self.table(self.data, "", "start", ("speed_m_per_s",))
        value = self.sourced(table, "start", "speed_m_per_s")
        return self.number("start.speed_m_per_s", value, "initial speed along the path (m/s)", lo=0.0, hi=MAX_SPEED)

    def flight_path(self, name: str) -> FlightPath:
        table = self.table(self.data, "", "path", ("points_m", "speeds_m_per_s", "source"))
        self.source(table, "path")
        field = "path.points_m"
        raw = self.required(table, "path", "points_m")
        if not isinstance(raw, list) or len(raw) < 2:
            self.fail(field, "a list of at least 2 control points [x, y, z] (m)", raw)
        size = dict(lo=-MAX_COORDINATE_M, hi=MAX_COORDINATE_M)
        points = [self.vector(field, p, f"control point {i} (m)", **size) for i, p in enumerate(raw)]
        for i, (a, b) in enumerate(zip(points[:-1], points[1:])):
            if a == b:
                self.fail(field, f"no two consecutive control points equal (points {i} and {i + 1} are)", list(a))
        field = "path.speeds_m_per_s"
        raw = self.required(table, "path", "speeds_m_per_s")
        if not isinstance(raw, list) or len(raw) != len(points):
            self.fail(field, f"a list of {len(points)} speeds (m/s), one per control point", raw)
        speeds = [self.number(field, v, f"speed {i} (m/s)", lo=0.0, hi=MAX_SPEED) for i, v in enumerate(raw)]
        try:
            return FlightPath(numpy.array(points), numpy.array(speeds), name)
        except ParameterError as error:  # the checks above should already have caught it
            self.fail(f"path.{error.parameter}", error.expected, error.value)

    def wind(self) -> tuple[tuple, tuple]:
        table = self.table(self.data, "", "wind", ("constant_m_per_s", "source", "gusts"), required=False)
        if table is None:
            return (0.0, 0.0, 0.0), ()
        speed = dict(lo=-MAX_SPEED, hi=MAX_SPEED)
        constant = (0.0, 0.0, 0.0)
        if "constant_m_per_s" in table:
            constant = self.vector("wind.constant_m_per_s", table["constant_m_per_s"], "constant wind (m/s, world)", **speed)
        self.source(table, "wind")
        raw = table.get("gusts", [])
        if not isinstance(raw, list) or not all(isinstance(g, dict) for g in raw):
            self.fail("wind.gusts", "an array of tables [[wind.gusts]]", raw)
        gusts = []
        for i, entry in enumerate(raw):
            where = f"wind.gusts[{i}]"
            self.check_keys(entry, _GUST_KEYS, where)
            self.source(entry, where)
            start = self.number(f"{where}.start_s", self.required(entry, where, "start_s"), "gust start (s)", lo=0.0)
            duration = self.number(
                f"{where}.duration_s", self.required(entry, where, "duration_s"), "gust duration (s)", lo=0.0, lo_open=True
            )
            vector = self.vector(f"{where}.vector_m_per_s", self.required(entry, where, "vector_m_per_s"), "gust (m/s, world)", **speed)
            ramp = self.number(f"{where}.ramp_s", entry.get("ramp_s", 0.0), "gust rise/fall time (s)", lo=0.0, hi=0.5 * duration)
            gusts.append(Gust(start, duration, vector, ramp))
        return constant, tuple(gusts)

    def bird(self) -> str:
        bird = self.text(self.data, "", "bird")
        if not is_path(bird):
            names = available_birds()
            if bird not in names:
                close = difflib.get_close_matches(bird, names, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail("bird", f"a bundled bird, one of {', '.join(names)}{hint}, or a bird file path (.toml)", bird)
        return bird

    def scenario(self, stem: str) -> Scenario:
        self.check_keys(self.data, _TOP_KEYS)
        version = self.data.get("format_version")
        if version is None:
            self.fail("format_version", f"format_version = {FORMAT_VERSION} (the field is missing)")
        if isinstance(version, bool) or version != FORMAT_VERSION:
            self.fail("format_version", f"{FORMAT_VERSION} (the version this loader reads)", version)
        name = self.text(self.data, "", "name")
        if name != stem:
            self.fail("name", f"the file's name without .toml, {stem!r}", name)
        description = self.text(self.data, "", "description")
        bird = self.bird()
        start_speed = self.start()
        path = self.flight_path(name)
        wind, gusts = self.wind()
        return Scenario(
            name=name,
            description=description,
            bird=bird,
            path=path,
            start_speed=start_speed,
            wind=wind,
            gusts=gusts,
            source=self.path,
            sources=dict(self.sources),
        )
