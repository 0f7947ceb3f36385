"""What a path asks of a bird: the lift and the along-track force of flying it at its desired speeds (beyond the paper).

The paper's paths (§3, §7) give a curve and speeds; nothing says whether a
bird can fly them. This module answers the first half of that question the
way flight mechanics does for an aircraft, as a point mass flying the path
exactly at its desired speed ``v(s)``:

* the acceleration the path asks for is ``a = v v'(s) t + v² κ n``
  (along the tangent ``t``, and toward the centre of curvature ``n``);
* the air must then give the force ``F = m (a - g)``, ``g = (0, 0, -9.81)``
  m/s². Its part across the motion is lift, ``L = |F - (F·t) t|``, the load
  factor ``n_z = L / (m g)``; its part along the motion ``F_t = F·t`` is
  thrust the wings must make (``F_t > 0``, on top of the drag) or braking
  (``F_t < 0``);
* a gliding wing gives at most ``½ ρ v² S c_l,max`` of lift (the bird's lift
  curve, §4.4, at its highest point; ``S`` the wing area of the bird file's
  reference) and at most ``½ ρ v² S c_d,max`` of drag. So where ``v`` is below
  the stall speed ``v_s = sqrt(2 m g n_z / (ρ S c_l,max))``, or the braking
  asked for exceeds that drag, gliding cannot fly the path: the beats must
  make the rest (for a large bird, near-hovering).

It is a bound, not a simulation: flapping can do more than gliding (a beat's
tethered lift, lesson 07), and the point mass ignores the body's rotation.
Its use is to tell a path a bird cannot plausibly fly from a synthesis that
fails: the shipped landings ask an eagle for level flight at 2.5 m/s, a
third of its 7.4 m/s stall speed, where gliding gives a ninth of its weight.

The power a real bird needs
---------------------------
:func:`power_required` is the yardstick for a synthesized flight's effort:
Pennycuick's flight-mechanics power curve (Pennycuick 2008, *Modelling the
Flying Bird*, ch. 3; the model of his program Flight), the mechanical power
of steady level flapping flight at speed ``V``:

* induced power ``P_ind = 2 k (m g)² / (π b² ρ V)`` (an actuator disc of the
  span's diameter, induced-power factor ``k = 1.2``);
* parasite power ``P_par = ½ ρ V³ S_b C_Db``, the body's frontal area
  ``S_b = 0.00813 m^0.666`` m² and its drag coefficient ``C_Db = 0.1``;
* profile power ``P_pro = (C_pro / AR) P_am``, ``C_pro = 8.4``, ``AR = b²/S``
  and ``P_am`` the least ``P_ind + P_par`` over speed (at the minimum-power
  speed ``V_mp = (2 k (m g)² / (3 π b² ρ² S_b C_Db / 2))^(1/4)``).

It holds for forward flight well above the hovering range (``V ≳ V_mp / 2``)
and leaves out the inertial power of flapping, which Pennycuick takes to be
recovered elastically. :func:`workbench.results.beat_mechanical_power` is the
model's counterpart: the positive work of its joint torques per second.

:func:`path_demands` prices the path with it (``PathDemands.power``): the
curve at the desired speed, its induced part times ``n_z²`` (lift beyond the
weight in a turn or a pull-up costs induced power as its square), plus the
along-track force's power ``F_t v`` (accelerating and climbing cost it,
braking and descending give it back, down to 0: gliding). Its ratio to the
curve's least, ``P_min`` at ``V_mp``, is ``summary()``'s
``max_power_over_minimum_power``, taken where the curve holds (``v ≥ V_mp /
2``). Steady cruise asks about 1; the bundled full paths' takeoffs ask 6-11.
"""

from __future__ import annotations

import dataclasses
import math

import numpy

from workbench.aero import AIR_DENSITY
from workbench.birds import Bird, load_bird
from workbench.errors import ParameterError
from workbench.extra_drag import BODY_DRAG_COEFFICIENT, INDUCED_POWER_FACTOR, body_frontal_area  # one set of Pennycuick's constants
from workbench.path import FlightPath, Scenario, load_scenario

__all__ = [
    "GRAVITY",
    "PathDemands",
    "coefficient_maximum",
    "stall_speed",
    "path_demands",
    "INDUCED_POWER_FACTOR",
    "BODY_DRAG_COEFFICIENT",
    "PROFILE_POWER_CONSTANT",
    "body_frontal_area",
    "PowerRequired",
    "power_required",
    "minimum_power_speed",
]

#: m/s², the standard gravity the synthesis uses (:data:`workbench.dynamics.GRAVITY` points down with it).
GRAVITY = 9.81


def coefficient_maximum(curve) -> float:
    """The largest value of a coefficient curve over its angles (a PCHIP's extrema lie at its points, §4.4)."""
    return float(max(value for _, value in curve.points))


def stall_speed(bird, load_factor: float = 1.0, rho: float = AIR_DENSITY) -> float:
    """The lowest speed (m/s) at which the gliding wing lifts ``load_factor`` times the weight: ``sqrt(2 m g n / (ρ S c_l,max))``."""
    bird = _bird(bird)
    if not (load_factor >= 0 and math.isfinite(load_factor)):
        raise ParameterError("load_factor", load_factor, "a finite number ≥ 0 (lift over weight)")
    area = float(bird.reference.wing_area)
    return math.sqrt(2.0 * float(bird.mass) * GRAVITY * load_factor / (rho * area * coefficient_maximum(bird.lift)))


@dataclasses.dataclass(frozen=True)
class PathDemands:
    """Per sample ``s`` along a path: what flying it at its desired speed asks (see the module docstring)."""

    bird: str
    path: str
    s: numpy.ndarray  #: m, arc length
    time: numpy.ndarray  #: s, when the path's speeds reach ``s``
    speed: numpy.ndarray  #: m/s, the desired speed v(s)
    load_factor: numpy.ndarray  #: lift over weight, n_z
    along_force_per_weight: numpy.ndarray  #: F_t / (m g): > 0 thrust on top of drag, < 0 braking
    lift_coefficient_needed: numpy.ndarray  #: 2 L / (ρ v² S)
    lift_coefficient_max: float
    drag_per_weight_max: numpy.ndarray  #: ½ ρ v² S c_d,max / (m g): the most braking a gliding wing gives
    stall_speed: numpy.ndarray  #: m/s, at that sample's load factor
    power: numpy.ndarray  #: W, Pennycuick's power curve at v (induced power times n_z²) plus F_t v, at least 0
    minimum_power: float  #: W, the curve's least, at the minimum-power speed V_mp
    power_curve_holds: numpy.ndarray  #: where v ≥ V_mp / 2: the curve is a forward-flight model (below it, near-hovering)

    @property
    def beyond_gliding_lift(self) -> numpy.ndarray:
        """Where the gliding wing cannot lift what the path asks (below the stall speed at its load factor)."""
        return self.lift_coefficient_needed > self.lift_coefficient_max

    @property
    def beyond_gliding_braking(self) -> numpy.ndarray:
        """Where the path brakes harder than the wing's largest drag can."""
        return -self.along_force_per_weight > self.drag_per_weight_max

    @property
    def power_over_minimum(self) -> numpy.ndarray:
        """:attr:`power` over :attr:`minimum_power`: how many times the least power of steady flight the path asks."""
        return self.power / self.minimum_power

    def time_beyond_gliding(self) -> float:
        """Seconds of the path (at its speeds) where gliding cannot give the lift or the braking asked for."""
        beyond = self.beyond_gliding_lift | self.beyond_gliding_braking
        dt = numpy.diff(self.time)
        return float(dt[beyond[:-1] | beyond[1:]].sum())

    def summary(self) -> dict:
        """The numbers as a JSON-ready dict: the extremes and the time gliding cannot fly."""
        gliding_lift = numpy.minimum(self.lift_coefficient_max / numpy.maximum(self.lift_coefficient_needed, 1e-12), 1.0)
        return {
            "bird": self.bird,
            "path": self.path,
            "flight_time_s": float(self.time[-1]),
            "lowest_speed_over_stall_speed": float((self.speed / numpy.maximum(self.stall_speed, 1e-12)).min()),
            "max_load_factor": float(self.load_factor.max()),
            "max_thrust_per_weight": float(max(self.along_force_per_weight.max(), 0.0)),
            "max_braking_per_weight": float(max(-self.along_force_per_weight.min(), 0.0)),
            "least_gliding_lift_fraction": float(gliding_lift.min()),
            "time_beyond_gliding_s": self.time_beyond_gliding(),
            "max_power_over_minimum_power": float(self.power_over_minimum[self.power_curve_holds].max()) if self.power_curve_holds.any() else None,
        }


def path_demands(bird, path, samples: int = 400, rho: float = AIR_DENSITY) -> PathDemands:
    """What flying ``path`` at its desired speeds asks of ``bird`` at ``samples`` points (module docstring).

    ``bird``: a Bird, a bundled name or a bird file; ``path``: a FlightPath, a
    Scenario, a bundled scenario name or a scenario file.
    """
    bird = _bird(bird)
    if isinstance(path, (str, bytes)) or hasattr(path, "__fspath__"):
        path = load_scenario(path)
    if isinstance(path, Scenario):
        path = path.path
    if not isinstance(path, FlightPath):
        raise ParameterError("path", type(path).__name__, "a FlightPath, a Scenario, a bundled scenario name or a scenario file")
    if int(samples) != samples or samples < 3:
        raise ParameterError("samples", samples, "a whole number ≥ 3")
    s = numpy.linspace(0.0, float(path.length), int(samples))
    speed = numpy.asarray(path.speed(s), dtype=float)
    tangent = numpy.asarray(path.tangent(s), dtype=float)
    kappa = numpy.asarray(path.curvature(s), dtype=float)
    normal = numpy.asarray(path.normal(s), dtype=float)
    dv_ds = numpy.gradient(speed, s)
    mass, area = float(bird.mass), float(bird.reference.wing_area)
    accel = (speed * dv_ds)[:, None] * tangent + (speed**2 * kappa)[:, None] * normal
    force = mass * (accel + numpy.array([0.0, 0.0, GRAVITY]))
    along = numpy.einsum("ij,ij->i", force, tangent)
    lift = numpy.linalg.norm(force - along[:, None] * tangent, axis=1)
    weight = mass * GRAVITY
    dynamic = 0.5 * rho * speed**2 * area  # N per unit coefficient
    cl_max = coefficient_maximum(bird.lift)
    with numpy.errstate(divide="ignore"):
        cl_needed = numpy.where(dynamic > 0, lift / numpy.where(dynamic > 0, dynamic, 1.0), numpy.inf)
    load = lift / weight
    curve = power_required(bird, numpy.maximum(speed, 1e-6), rho)
    power = numpy.maximum(curve.induced * load**2 + curve.parasite + curve.profile + along * speed, 0.0)
    v_mp = curve.minimum_power_speed
    least = power_required(bird, v_mp, rho).total
    return PathDemands(
        bird=bird.name,
        path=path.name,
        s=s,
        time=_arrival_times(s, speed),
        speed=speed,
        load_factor=load,
        along_force_per_weight=along / weight,
        lift_coefficient_needed=cl_needed,
        lift_coefficient_max=cl_max,
        drag_per_weight_max=dynamic * coefficient_maximum(bird.drag) / weight,
        stall_speed=numpy.sqrt(2.0 * weight * load / (rho * area * cl_max)),
        power=power,
        minimum_power=float(least),
        power_curve_holds=speed >= 0.5 * v_mp,
    )


# --- Pennycuick's power curve (module docstring, "The power a real bird needs") ---------------

#: ``C_pro``: profile power is ``C_pro / AR`` times the absolute minimum power (Pennycuick 2008, ch. 3).
PROFILE_POWER_CONSTANT = 8.4


@dataclasses.dataclass(frozen=True)
class PowerRequired:
    """Pennycuick's mechanical power of steady level flight at each ``speed`` (W), by its three parts."""

    speed: numpy.ndarray  #: m/s
    induced: numpy.ndarray  #: W, P_ind
    parasite: numpy.ndarray  #: W, P_par
    profile: float  #: W, P_pro (the same at every speed)
    minimum_power_speed: float  #: m/s, V_mp

    @property
    def total(self) -> numpy.ndarray:
        """``P_ind + P_par + P_pro`` (W)."""
        return self.induced + self.parasite + self.profile


def _power_constants(bird, rho):
    bird = _bird(bird)
    if not (rho > 0 and math.isfinite(rho)):
        raise ParameterError("rho", rho, "an air density > 0 (kg/m³)")
    weight = float(bird.mass) * GRAVITY
    span, area = float(bird.reference.span), float(bird.reference.wing_area)
    induced = 2.0 * INDUCED_POWER_FACTOR * weight**2 / (math.pi * span**2 * rho)  # P_ind = induced / V
    parasite = 0.5 * rho * body_frontal_area(float(bird.mass)) * BODY_DRAG_COEFFICIENT  # P_par = parasite V³
    v_mp = (induced / (3.0 * parasite)) ** 0.25  # d/dV (a/V + b V³) = 0
    p_am = induced / v_mp + parasite * v_mp**3
    return induced, parasite, v_mp, PROFILE_POWER_CONSTANT * area / span**2 * p_am


def minimum_power_speed(bird, rho: float = AIR_DENSITY) -> float:
    """``V_mp`` (m/s): the speed of least induced plus parasite power (Pennycuick 2008, ch. 3)."""
    return _power_constants(bird, rho)[2]


def power_required(bird, speed, rho: float = AIR_DENSITY) -> PowerRequired:
    """Pennycuick's power curve of ``bird`` at ``speed`` (m/s, > 0; scalar or array): module docstring."""
    v = numpy.asarray(speed, dtype=float)
    if v.size == 0 or not numpy.all(numpy.isfinite(v)) or numpy.any(v <= 0):
        raise ParameterError("speed", speed, "forward speeds > 0 (m/s)")
    induced, parasite, v_mp, profile = _power_constants(bird, rho)
    return PowerRequired(speed=v, induced=induced / v, parasite=parasite * v**3, profile=float(profile), minimum_power_speed=float(v_mp))


def _arrival_times(s, speed) -> numpy.ndarray:
    """When the path's speeds reach each sample: ``∫ ds / v`` by the trapezoid of ``1/v`` (speeds > 0 where it matters)."""
    slowness = 1.0 / numpy.maximum(speed, 1e-6)
    return numpy.concatenate([[0.0], numpy.cumsum(0.5 * (slowness[1:] + slowness[:-1]) * numpy.diff(s))])


def _bird(bird) -> Bird:
    return bird if isinstance(bird, Bird) else load_bird(bird)
