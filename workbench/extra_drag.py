"""The drag that §4.4's feather model leaves out: the wake's induced drag and the body's parasite drag.

Beyond the paper. §4.4 gives every vane segment a lift and drag from the air
it meets itself. No segment feels the downwash of the wake that the whole wing
sheds, so the model has no induced drag, and the trunk feels no air at all.
Its eagle glides at L/D ≈ 47 (:func:`workbench.polar.glide_polar`) where real
eagles glide at about 10–20, and it brakes poorly: a slow, lifting wing is
what costs a bird most (Pennycuick 2008, ch. 3).

:class:`ExtraDrag` adds both to the trunk as one whole-bird force, in the
world frame, from the wings' total aerodynamic force ``F`` and the trunk's
airspeed vector ``U`` (the trunk's velocity minus the wind):

* **induced** (actuator-disc momentum theory, Glauert; Pennycuick 2008,
  ch. 3). The lift ``L = |F⊥|`` (the part of ``F`` across ``U``) throws air
  down through a disc of the span ``b``, area ``S_d = π b²/4``, at the
  induced speed ``w``:

      w² (V² + w²) = (L / (2 ρ S_d))²,   V = |U|,

  so the air meets the wing tilted down by ``ε = atan(k w / V)`` and the lift
  tilts back by ``ε``: ``F⊥`` becomes ``F⊥ cos ε`` and a drag ``L sin ε``
  acts against ``U``. For ``w ≪ V`` that drag is ``k L² / (½ ρ V² π b²)``,
  the induced drag of flight mechanics; ``k`` is Pennycuick's induced power
  factor (1.2: a real wing sheds a less even wake than the ideal disc).
  Quasi-steady, as §4.4's forces: the wake follows the lift at once.
* **parasite**: ``½ ρ V² S_b C_Db`` against ``U``, with Pennycuick 2008's
  body frontal area ``S_b = 0.00813 m^0.666`` m² and ``C_Db = 0.1``
  (:data:`BODY_DRAG_COEFFICIENT`, :func:`body_frontal_area`; :mod:`workbench.feasibility`'s power curve uses the same).

The force acts at the trunk's origin: it changes the bird's speed and path,
not its pitching (the moment of the wake's drag about the trunk is small
against the wings'). A bird file turns it on with an ``[extra_drag]``
table (:mod:`workbench.birds`); without one a bird flies the paper's model.

The same formulas run on numpy and CasADi (:mod:`workbench.np`).
"""

from __future__ import annotations

import dataclasses
import math

from workbench import np
from workbench.aero import AIR_DENSITY
from workbench.errors import ParameterError

__all__ = ["BODY_DRAG_COEFFICIENT", "INDUCED_POWER_FACTOR", "ExtraDrag", "body_frontal_area", "induced_speed"]

#: ``k``, induced power over that of an ideal actuator disc (Pennycuick 2008, ch. 3; Flight's default).
INDUCED_POWER_FACTOR = 1.2
#: ``C_Db``, the body's drag coefficient on its frontal area (Pennycuick 2008, ch. 3; Flight's default since 2008).
BODY_DRAG_COEFFICIENT = 0.1


def body_frontal_area(mass: float) -> float:
    """``S_b = 0.00813 m^0.666`` (m², ``m`` in kg): the body's frontal area, Pennycuick 2008's regression on frozen bodies."""
    if not (mass > 0 and math.isfinite(mass)):
        raise ParameterError("mass", mass, "a body mass > 0 (kg)")
    return 0.00813 * float(mass) ** 0.666

_TINY = 1e-12  # m²/s², N²: below this a speed or a force counts as zero (keeps CasADi's derivatives finite)


def induced_speed(lift, speed, disc_area, rho=AIR_DENSITY):
    """Momentum theory's induced speed ``w`` (m/s) of a disc of ``disc_area`` (m²) carrying ``lift`` (N) at airspeed ``speed``.

    The root of ``w² (V² + w²) = c²``, ``c = L / (2 ρ S_d)`` (Glauert):
    ``w² = (√(V⁴ + 4 c²) − V²) / 2``; ``√c`` in hover, ``c / V`` in fast flight.
    """
    c = lift / (2.0 * rho * disc_area)
    v2 = speed * speed
    return np.safe_sqrt(0.5 * (np.sqrt(v2 * v2 + 4.0 * c * c) - v2))


@dataclasses.dataclass(frozen=True)
class ExtraDrag:
    """The induced and parasite drag of a whole bird (module docstring).

    Attributes
    ----------
    span : float
        The wake's span ``b``, m (the bird's ``reference.span_m``).
    induced_power_factor : float
        ``k`` (Pennycuick 2008: 1.2); 0 turns the induced drag off.
    body_frontal_area : float
        ``S_b``, m².
    body_drag_coefficient : float
        ``C_Db``; 0 turns the parasite drag off.
    """

    span: float
    induced_power_factor: float = INDUCED_POWER_FACTOR
    body_frontal_area: float = 0.0
    body_drag_coefficient: float = 0.0

    def __post_init__(self):
        for name, lo in (("span", 0.0), ("induced_power_factor", None), ("body_frontal_area", None), ("body_drag_coefficient", None)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and (value > 0.0 if lo is not None else value >= 0.0)):
                raise ParameterError(name, value, "a finite number > 0" if lo is not None else "a finite number >= 0")

    @property
    def disc_area(self) -> float:
        """``S_d = π b² / 4``, m²."""
        return 0.25 * math.pi * self.span**2

    @property
    def parasite_area(self) -> float:
        """``S_b C_Db``, m²: the parasite drag is ``½ ρ V² S_b C_Db``."""
        return self.body_frontal_area * self.body_drag_coefficient

    def force(self, wing_force, airspeed, rho=AIR_DENSITY):
        """The force to add to the wings' ``wing_force`` (world, N, 3) at the trunk's ``airspeed`` vector (world, m/s, 3).

        Works on one vector (numpy or a CasADi column) or on rows ``(n, 3)`` (numpy).
        """
        (ux, uy, uz), v2 = np.components(airspeed), np.dot(airspeed, airspeed)
        speed = np.safe_sqrt(v2, _TINY)
        inv = np.where(v2 > _TINY, 1.0 / np.where(v2 > _TINY, speed, 1.0), 0.0)
        along = np.dot(wing_force, airspeed) * inv  # F · Û
        fx, fy, fz = np.components(wing_force)
        px, py, pz = fx - along * ux * inv, fy - along * uy * inv, fz - along * uz * inv  # F⊥
        lift = np.safe_sqrt(px * px + py * py + pz * pz, _TINY)
        tilt_w = self.induced_power_factor * induced_speed(lift, speed, self.disc_area, rho)  # k w
        hyp = np.safe_sqrt(v2 + tilt_w * tilt_w, _TINY)
        hyp_inv = np.where(hyp > 0.0, 1.0 / np.where(hyp > 0.0, hyp, 1.0), 0.0)
        cos_minus_1 = np.where(hyp > 0.0, speed * hyp_inv - 1.0, 0.0)  # the lift's tilt: F⊥ (cos ε − 1)
        backward = lift * tilt_w * hyp_inv + 0.5 * rho * self.parasite_area * v2  # L sin ε + ½ ρ V² S_b C_Db, against Û
        return np.vector(cos_minus_1 * px - backward * ux * inv, cos_minus_1 * py - backward * uy * inv, cos_minus_1 * pz - backward * uz * inv)
