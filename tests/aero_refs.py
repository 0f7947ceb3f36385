"""Aerodynamic references written out for the tests (issue 16): the standard atmosphere and
§4.4's ½ ρ a c |v|² for one flat vane segment, from its corners, independent of workbench.aero."""

from __future__ import annotations

import math

import numpy
from scipy.interpolate import PchipInterpolator

#: ISA sea level (ICAO Doc 7488/3, ISO 2533:1975): p0 = 101325 Pa, T0 = 288.15 K (15 °C),
#: R = 287.05287 J/(kg K) for dry air, ρ0 = p0 / (R T0) = 1.2250 kg/m³.
ISA_P0, ISA_T0, ISA_R = 101325.0, 288.15, 287.05287
ISA_RHO = 1.225


def curve(points_deg):
    """An independent PCHIP through a coefficient curve's characteristic points (degrees), as a function of radians."""
    x, y = numpy.array(points_deg, dtype=float).T
    f = PchipInterpolator(x, y)
    return lambda theta: float(f(math.degrees(theta)))


def segment_by_hand(corners, v_air, scale, cl, cd, rho=ISA_RHO, up=(0.0, 0.0, 1.0)):
    """Lift and drag of one flat vane segment from its corners (root-outer, tip-outer, tip-inner, root-inner), §4.4.

    ``a`` the rectangle's area, ``n`` its dorsal (upward) normal, ``θ = asin(v̂·n)``,
    ``f_l = ½ ρ s a c_l(θ) |v|² l`` with ``l ⊥ v`` toward ``n``, ``f_d = ½ ρ s a c_d(θ) |v|² v̂``.
    """
    c0, c1, _, c3 = corners
    along, across = c1 - c0, c3 - c0
    area = numpy.linalg.norm(along) * numpy.linalg.norm(across)
    n = numpy.cross(along, across)
    n = n / numpy.linalg.norm(n)
    assert abs(n @ up) > 0.2, "a segment nearly edge-on to the trunk's up axis: its dorsal side is ambiguous here"
    if n @ up < 0:
        n = -n  # dorsal: the side of the trunk's back (up)
    speed = numpy.linalg.norm(v_air)
    d = v_air / speed
    theta = math.asin(float(d @ n))
    l = n - (n @ d) * d
    l = l / numpy.linalg.norm(l)
    q = 0.5 * rho * scale * area * speed**2
    return q * cl(theta) * l, q * cd(theta) * d, theta


def scale_key(group):
    return "rectrices" if group.startswith("rectrices") else group
