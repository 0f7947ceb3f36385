"""The drag that §4.4's feather model leaves out: the wake's induced drag and the body's parasite drag.

Beyond the paper. §4.4 gives every vane segment a lift and drag from the air
it meets itself. No segment feels the downwash of the wake that the whole wing
sheds, so the model has no induced drag, and the trunk feels no air at all.
Its eagle glides at L/D ≈ 47 (:func:`workbench.polar.glide_polar`) where real
eagles glide at about 10–20, and it brakes poorly: a slow, lifting wing is
what costs a bird most (Pennycuick 2008, ch. 3).

:class:`ExtraDrag` adds both, from actuator-disc momentum theory (Glauert;
Pennycuick 2008, ch. 3) and Pennycuick's body drag:

* **the downwash** (:meth:`ExtraDrag.downwash`). To carry its weight ``W``
  the bird throws air down through a disc of its span ``b``, area
  ``S_d = π b²/4``, at the induced speed ``w``,

      w² (V² + w²) = (W / (2 ρ S_d))²,   V = |U| (the trunk's airspeed),

  and every vane segment meets the air moving down by ``k w`` besides the
  wind, across ``U`` in the bird's plane of symmetry. Each segment's flow
  then comes from a little above, its lift tilts back, and the induced drag
  follows from §4.4's own forces, segment by segment, flapping or gliding.
  For ``w ≪ V`` it is ``k W² / (½ ρ V² π b²)``, the induced drag of flight
  mechanics; ``k`` is Pennycuick's induced power factor (1.2: a real wing
  sheds a less even wake than the ideal disc). The disc carries the weight,
  as in Pennycuick's power curve, not the lift of the moment: a pull-up's or
  a flare's extra lift makes no extra induced drag here. More exactly it
  carries the part of the weight the wing must hold across the path,
  ``W max(0, n · ẑ)``, ``n`` the trunk's up made perpendicular to ``U``:
  ``W cos γ`` in a glide at ``γ``, nothing in a vertical dive or upside down
  (the wake then has no weight to carry on that side; with the whole ``W``
  such a bird met an upwash that rolled it further, eagle-full rolled
  past 170°). Quasi-steady, as §4.4's forces.
* **parasite drag** (:meth:`ExtraDrag.parasite`): ``½ ρ V² S_b C_Db``
  against ``U`` on the trunk, with Pennycuick 2008's body frontal area
  ``S_b = 0.00813 m^0.666`` m² (:func:`body_frontal_area`) and
  ``C_Db = 0.1`` (:mod:`workbench.feasibility`'s power curve uses the same).

A rigid wing in a steady glide carries the weight, and a uniform downwash
tilts its whole lift ``L`` back by ``ε = atan(k w / V)``: :meth:`ExtraDrag.force`
gives that closed form (the lift of the moment, ``L = |F⊥|``), which the glide
polar uses for any coefficient curves (:mod:`workbench.polar`).

A bird file turns both on with an ``[extra_drag]`` table (:mod:`workbench.birds`),
``Bird.with_extra_drag()`` in code, ``workbench fly --extra-drag`` on the
command line; without them a bird flies the paper's model. The same formulas
run on numpy and CasADi (:mod:`workbench.np`).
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
        for name in ("span", "induced_power_factor", "body_frontal_area", "body_drag_coefficient"):
            value, positive = getattr(self, name), name == "span"  # the others may be 0: that part off
            if not (isinstance(value, (int, float)) and math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
                raise ParameterError(name, value, "a finite number > 0" if positive else "a finite number >= 0")

    @classmethod
    def pennycuick(cls, mass: float, span: float) -> "ExtraDrag":
        """Pennycuick 2008's defaults for a bird of ``mass`` (kg) and ``span`` (m): ``k`` 1.2, ``S_b = 0.00813 m^0.666``, ``C_Db`` 0.1."""
        return cls(span=float(span), body_frontal_area=body_frontal_area(mass), body_drag_coefficient=BODY_DRAG_COEFFICIENT)

    @property
    def disc_area(self) -> float:
        """``S_d = π b² / 4``, m²."""
        return 0.25 * math.pi * self.span**2

    @property
    def parasite_area(self) -> float:
        """``S_b C_Db``, m²: the parasite drag is ``½ ρ V² S_b C_Db``."""
        return self.body_frontal_area * self.body_drag_coefficient

    def downwash(self, airspeed, up, weight, rho=AIR_DENSITY, vertical=(0.0, 0.0, 1.0)):
        """The air's downward velocity at the wings, world, m/s: ``-k w n``, to add to the wind the feathers meet.

        ``airspeed``: the trunk's velocity through the air (world, m/s);
        ``up``: the trunk's dorsal axis (world); ``n`` is ``up`` made
        perpendicular to the airspeed (``up`` itself at rest); ``weight``: N;
        ``vertical``: the world's up, against gravity (a unit vector).

        The disc carries the share of the weight that a wing lifting along
        ``n`` must hold to keep the path against gravity, ``W max(0, n · ẑ)``
        (module docstring): all of it in level flight, ``W cos γ`` in a glide
        at ``γ``, none in a vertical dive or with the back to the ground (a
        bird upside down gets no downwash from the wrong side). A coordinated
        turn's extra lift (``W / cos φ`` against this ``W cos φ``) is left
        out, like a flare's.
        One vector (numpy ``(3,)`` or a CasADi row ``(1, 3)``) or numpy rows ``(n, 3)``.
        """
        v2 = np.dot(airspeed, airspeed)
        inv2 = np.where(v2 > _TINY, 1.0 / np.where(v2 > _TINY, v2, 1.0), 0.0)
        along = np.dot(up, airspeed) * inv2
        (ux, uy, uz), (nx, ny, nz) = np.components(airspeed), np.components(up)
        normal, _ = np.safe_normalize(np.vector(nx - along * ux, ny - along * uy, nz - along * uz), _TINY)
        vx, vy, vz = (float(c) for c in vertical)
        nx, ny, nz = np.components(normal)
        held = weight * np.maximum(nx * vx + ny * vy + nz * vz, 0.0)  # W max(0, n · ẑ)
        return np.scale(-self.induced_power_factor * induced_speed(held, np.safe_sqrt(v2, _TINY), self.disc_area, rho), normal)

    def parasite(self, airspeed, rho=AIR_DENSITY):
        """The body's drag ``-½ ρ |U| U S_b C_Db``, world, N (same shapes as :meth:`downwash`)."""
        return np.scale(-0.5 * rho * self.parasite_area * np.safe_sqrt(np.dot(airspeed, airspeed), _TINY), airspeed)

    def force(self, wing_force, airspeed, rho=AIR_DENSITY):
        """A rigid wing's closed form: the force to add to ``wing_force`` (world, N, 3) at the trunk's ``airspeed`` (world, m/s, 3).

        The lift ``L = |F⊥|`` tilted back by ``ε = atan(k w / V)``, ``w`` its
        induced speed, plus :meth:`parasite` (module docstring). Right for a
        glide, where the whole wing meets one stream; a flapping wing meets
        the downwash segment by segment (:meth:`downwash`, the simulator's).
        One vector (numpy or a CasADi row) or numpy rows ``(n, 3)``.
        """
        unit, speed = np.safe_normalize(airspeed, _TINY)
        v2 = speed * speed
        along = np.dot(wing_force, unit)  # F · Û
        perp = wing_force - np.scale(along, unit)  # F⊥
        lift = np.safe_sqrt(np.dot(perp, perp), _TINY)
        tilt_w = self.induced_power_factor * induced_speed(lift, speed, self.disc_area, rho)  # k w
        hyp = np.safe_sqrt(v2 + tilt_w * tilt_w, _TINY)
        hyp_inv = np.where(hyp > 0.0, 1.0 / np.where(hyp > 0.0, hyp, 1.0), 0.0)
        cos_minus_1 = np.where(hyp > 0.0, speed * hyp_inv - 1.0, 0.0)  # the lift's tilt: F⊥ (cos ε − 1)
        backward = lift * tilt_w * hyp_inv + 0.5 * rho * self.parasite_area * v2  # L sin ε + ½ ρ V² S_b C_Db, against Û
        return np.scale(cos_minus_1, perp) - np.scale(backward, unit)
