"""The judged stretch of a path as data, evaluated on the shim: ``s1``, ``p(s1)``, its frame and ``|v(s1)|`` (§5.1, App. B).

The objective reads the (merging) path at ``s1``, the arc length of the path
point closest to the bird at the end of a wingbeat (§5.1), searched within
``[0, window]`` of the path's start. :class:`workbench.path.FlightPath` does
that on numpy: a cubic spline in the chord parameter ``u``, a coarse search
over samples, then a safeguarded Newton search on ``(p(u) - x) · p'(u) = 0``.

For a symbolic objective (CasADi, exact gradients) :class:`PathWindow` holds
the same spline as *data*: the cubic pieces that reach into the window (their
breaks, coefficients, arc lengths and speeds at the breaks, padded to a fixed
count), so :meth:`PathWindow.vector` has one size for every beat and one
compiled objective serves them all, the window entering as parameters. Its
:meth:`PathWindow.closest` is the numpy search written as an expression: the
nearest of a few samples per piece (an index, without derivative), then
Newton steps in ``u`` unrolled, each kept within the sample's neighbours and
the window; the derivative of the result with respect to the position is the
implicit function's at convergence. Arc length is 16-point Gauss-Legendre
over the piece, the speed linear between breaks (``FlightPath.speed``'s
knots), the frame at ``u`` itself: so the window gives numpy's ``s1``,
``p(s1)``, ``t(s1)``, ``κ n`` and ``|v(s1)|`` to ~1e-12.

Every method works on numpy and on CasADi values (the numpy form is what the
tests hold equal to :class:`FlightPath`).
"""

from __future__ import annotations

import dataclasses

import casadi as _ca
import numpy as _numpy

from workbench import np
from workbench.errors import ParameterError

__all__ = ["PIECES", "SAMPLES_PER_PIECE", "NEWTON_STEPS", "PathWindow"]

#: Cubic pieces a window holds (a merging path has ~4 per metre after its merge, 32 in it).
PIECES = 256
#: Samples per piece for the coarse search of the closest point.
SAMPLES_PER_PIECE = 4
#: Newton steps after the nearest sample (quadratic convergence: ~1e-13 in u after 3).
NEWTON_STEPS = 5
#: Beyond the window's pieces: a break no parameter reaches.
_FAR = 1.0e9

_GAUSS_X, _GAUSS_W = _numpy.polynomial.legendre.leggauss(16)
#: Below this curvature (1/m) a path is straight (workbench.path.STRAIGHT_CURVATURE).
_STRAIGHT = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class PathWindow:
    """The pieces of a path's spline that reach into ``s ∈ [0, length]`` (numpy arrays, or CasADi values).

    Attributes
    ----------
    length : float
        The window's end ``W`` in arc length, m (``min(window, path.length)``).
    u_end : float
        The spline parameter at ``W``.
    breaks : (P + 1,)
        ``u`` at the pieces' ends (padding: :data:`_FAR`).
    coefficients : (P, 12) numpy, or CasADi (12, P)
        Per piece ``[c3 (3), c2 (3), c1 (3), c0 (3)]``: ``p(u) = c3 v³ + c2 v² + c1 v + c0``, ``v = u - break``.
    arc : (P + 1,)
        Arc length at the breaks, m.
    speeds : (P + 1,)
        Desired speed at the breaks, m/s (linear in arc length between them).
    samples, sample_u : (P S, 3) numpy or CasADi (3, P S), and (P S,)
        Points for the coarse search and their ``u``.
    """

    length: object
    u_end: object
    breaks: object
    coefficients: object
    arc: object
    speeds: object
    samples: object
    sample_u: object

    # -- building and packing ---------------------------------------------------------

    @classmethod
    def sample(cls, path, window: float, pieces: int = PIECES, samples: int = SAMPLES_PER_PIECE) -> "PathWindow":
        """The window ``[0, min(window, path.length)]`` of a :class:`workbench.path.FlightPath`.

        Raises :class:`ParameterError` if more than ``pieces`` pieces reach into it.
        """
        length = float(min(float(window), path.length))
        if not length > 0:
            raise ParameterError("window", window, "a positive search window (m) on a path of positive length")
        breaks, coefficients = path.pieces
        u_end = float(path.parameter(length)[0])
        n = int(_numpy.searchsorted(breaks, u_end, side="left"))  # pieces 0 .. n-1 reach u_end
        n = max(1, min(n, breaks.size - 1))
        if n > pieces:
            raise ParameterError("pieces", pieces, f"at least the {n} spline pieces in this {length:.1f} m window")
        b = _numpy.full(pieces + 1, _FAR)
        b[: n + 1] = breaks[: n + 1]
        c = _numpy.zeros((pieces, 12))
        c[:n] = coefficients[:n].reshape(n, 12)
        arc = _numpy.zeros(pieces + 1)
        arc[: n + 1] = path.knots[: n + 1]
        arc[n + 1 :] = arc[n]
        speeds = _numpy.zeros(pieces + 1)
        speeds[: n + 1] = path.speeds[: n + 1]
        speeds[n + 1 :] = speeds[n]
        # Coarse samples: ``samples`` per piece inside the window and its end; padding far away (never nearest).
        u = _numpy.concatenate([_numpy.linspace(b[j], b[j + 1], samples, endpoint=False) for j in range(n)])
        u = _numpy.append(u[u < u_end], u_end)
        count = u.size
        u = _numpy.concatenate([u, _numpy.full(pieces * samples - count, u_end)])
        window = cls(length, u_end, b, c, arc, speeds, _numpy.full((u.size, 3), _FAR), u)
        points = window.samples.copy()
        points[:count] = [window._piece_values(window._piece(ui), ui)[0] for ui in u[:count]]
        return dataclasses.replace(window, samples=points)

    @staticmethod
    def size(pieces: int = PIECES, samples: int = SAMPLES_PER_PIECE) -> int:
        """Entries of :meth:`vector`."""
        return 2 + 3 * (pieces + 1) + 12 * pieces + 4 * pieces * samples

    def vector(self) -> _numpy.ndarray:
        """The window as one flat numpy array (parameters of a compiled objective)."""
        parts = [[self.length, self.u_end], self.breaks, self.coefficients.reshape(-1), self.arc, self.speeds, self.samples.reshape(-1), self.sample_u]
        return _numpy.concatenate([_numpy.asarray(p, dtype=float).reshape(-1) for p in parts])

    @classmethod
    def from_vector(cls, v, pieces: int = PIECES, samples: int = SAMPLES_PER_PIECE) -> "PathWindow":
        """Inverse of :meth:`vector`; a CasADi column gives a window of CasADi values."""
        n_v = v.shape[0] if np.is_casadi(v) else _numpy.size(v)
        if n_v != cls.size(pieces, samples):
            raise ParameterError("vector", f"{n_v} entries", f"{cls.size(pieces, samples)} = PathWindow.size({pieces}, {samples})")
        symbolic = np.is_casadi(v)
        if not symbolic:
            v = _numpy.asarray(v, dtype=float).reshape(-1)
        m = pieces * samples
        sizes = (pieces + 1, 12 * pieces, pieces + 1, pieces + 1, 3 * m, m)
        a, parts = 2, []
        for size in sizes:
            parts.append(v[a : a + size])
            a += size
        b, c, arc, speeds, pts, u = parts
        c = _ca.reshape(c, 12, pieces) if symbolic else c.reshape(pieces, 12)
        pts = _ca.reshape(pts, 3, m) if symbolic else pts.reshape(m, 3)
        return cls(v[0], v[1], b, c, arc, speeds, pts, u)

    # -- evaluation ---------------------------------------------------------------------

    @property
    def pieces(self) -> int:
        return int(self.breaks.shape[0]) - 1

    def _piece(self, u):
        """The piece holding ``u``: an int on numpy, a one-hot column (P, 1) on CasADi."""
        inner = self.breaks[1:-1]
        if np.is_casadi(u, self.breaks):
            j = _ca.sum1(u >= inner)
            return _ca.DM(list(range(self.pieces))) == j
        return int(_numpy.sum(u >= inner))

    @staticmethod
    def _take(table, piece):
        """Entry (or row) ``piece`` of a numpy table; on CasADi the one-hot product with a column (P, 1) or a (k, P) table."""
        if np.is_casadi(piece):
            return _ca.dot(table, piece) if table.shape[1] == 1 else _ca.mtimes(table, piece)
        return table[piece]

    def _piece_values(self, piece, u, c=None):
        """``(p, dp/du, d²p/du², start break, coefficients)`` of ``piece`` at ``u``."""
        c = self._take(self.coefficients, piece) if c is None else c
        start = self._take(self.breaks[:-1], piece)
        c3, c2, c1, c0 = c[0:3], c[3:6], c[6:9], c[9:12]
        v = u - start
        return ((c3 * v + c2) * v + c1) * v + c0, (3.0 * c3 * v + 2.0 * c2) * v + c1, 6.0 * c3 * v + 2.0 * c2, start, c

    def closest_parameter(self, position, newton_steps: int = NEWTON_STEPS):
        """The spline parameter ``u`` of the window's point closest to ``position`` (numpy (3,) or CasADi (3, 1))."""
        m = self.sample_u.shape[0]
        if np.is_casadi(position, self.samples):
            x = _ca.reshape(position, 3, 1)
            d2 = _ca.sum1((self.samples - _ca.repmat(x, 1, m)) ** 2).T
            nearest = d2 == _ca.mmin(d2)
            count = _ca.sum1(nearest)
            u0 = _ca.dot(self.sample_u, nearest) / count
            index = _ca.dot(_ca.DM(list(range(m))), nearest) / count
            below = _ca.dot(self.sample_u, _ca.DM(list(range(m))) == _ca.fmax(index - 1, 0))
            above = _ca.dot(self.sample_u, _ca.DM(list(range(m))) == _ca.fmin(index + 1, m - 1))
        else:
            x = _numpy.asarray(position, dtype=float).reshape(3)
            i = int(_numpy.argmin(_numpy.sum((self.samples - x) ** 2, axis=1)))
            u0, below, above = self.sample_u[i], self.sample_u[max(i - 1, 0)], self.sample_u[min(i + 1, m - 1)]
        lo, hi = np.maximum(below, 0.0), np.minimum(np.where(above > u0, above, self.u_end), self.u_end)
        u = u0
        for _ in range(int(newton_steps)):
            p, d1, d2, _, _ = self._piece_values(self._piece(u), u)
            r = p - x
            slope = np.inner_product(d1, d1)
            g = np.inner_product(r, d1)
            curvature = slope + np.inner_product(r, d2)
            u = np.clip(u - g / np.maximum(curvature, 0.1 * slope), lo, hi)
        return u

    def at(self, u):
        """``(s, p, t, κ n, |v|)`` at the spline parameter ``u``: arc length, point, unit tangent, curvature vector, speed.

        ``κ n`` is zero where the curvature is below 1e-9 1/m (as ``FlightPath.normal``).
        Vectors: numpy (3,), or CasADi columns (3, 1).
        """
        piece = self._piece(u)
        p, d1, d2, start, c = self._piece_values(piece, u)
        half = 0.5 * (u - start)
        rates = [np.sqrt(np.inner_product(q, q)) for q in (self._piece_values(piece, start + half * (1.0 + g), c)[1] for g in _GAUSS_X)]
        s0, s1 = self._take(self.arc[:-1], piece), self._take(self.arc[1:], piece)
        v0, v1 = self._take(self.speeds[:-1], piece), self._take(self.speeds[1:], piece)
        s = np.minimum(s0 + half * sum(w * r for w, r in zip(_GAUSS_W, rates)), self.length)
        speed = v0 + (v1 - v0) * (s - s0) / (s1 - s0)
        size = np.sqrt(np.inner_product(d1, d1))
        t = d1 / size
        across = (d2 - np.inner_product(d2, t) * t) / size**2
        bent = np.sqrt(np.inner_product(across, across)) >= _STRAIGHT
        return s, p, t, np.where(bent, across, 0.0 * across), speed

    def closest(self, position, newton_steps: int = NEWTON_STEPS):
        """``s1`` and the path there: ``(s, p, t, κ n, |v|)`` (:meth:`at`) at the point closest to ``position``."""
        return self.at(self.closest_parameter(position, newton_steps))
