"""A bird file from a handful of numbers: mass, span, wing area and (optionally) cruise speed (§4, Table 2).

``make_bird("gull", mass=0.28, span=0.963, wing_area=0.0986)`` returns the
text of a complete bird file (``birds/<name>.toml`` format, see
:mod:`workbench.birds`) that loads, passes the model's consistency checks
(:func:`workbench.model.check_consistency`) and flies; :func:`write_bird`
writes it. ``workbench new-bird`` is the command line of it.

Every number in the file carries its source. The inputs carry the source the
caller gives (``sources=``); everything else is either a published
regression or scaled from the three shipped birds (``birds/eagle.toml``,
``raven.toml``, ``sparrow.toml``, whose own sources state the rules their
numbers follow), and then says so and how:

* masses: one wing ``0.0706 M^1.098`` (van den Berg & Rayner 1995), split
  45/20/15/20 % between its links as in the shipped birds; the tail 0.8 % +
  1.2 % of the body; the trunk the rest;
* lengths: the trunk isometric from the eagle's 0.30 m, ``(M/3.7)^(1/3)``;
  the shoulder half-width ``0.0225 M^0.37`` (Nudds & Rayner); the arm
  skeleton 0.46 of the wing's length from the shoulder, split 36/41/23 %
  (humerus, ulna, carpometacarpus: the shipped birds' bones' mean); the tail
  ``0.20 M^(1/3)`` (the shipped birds: 0.196-0.217);
* feathers: the shipped birds' layout (10 primaries, 12 rectrices, fan and
  incidence angles, widths relative to lengths); the longest primary and the
  secondaries' length are solved for so that the modelled spread wing has
  the given span and area (:func:`workbench.model.spread_pose`); their
  stiffnesses by the shipped birds' rule (the cruise wing loading bends the
  tip segment 3 deg, 2 deg);
* inertias: uniform boxes and an ellipsoid, as in the shipped birds;
* time step: ``1 / (300 f)`` with ``f`` Pennycuick 1996's wingbeat frequency
  (Table 2's steps give the shipped birds 290-340 steps per such beat);
* PD gains: ``k1 = omega^2 I`` with ``omega = 0.4 / dt`` about each joint's
  effective inertia ``I`` and ``k2 = 2 zeta sqrt(k1 I)``, ``zeta = 0.5``,
  as the shipped birds' sources say; the tail at 1/50 of the shoulder's
  gain (Table 2's ranges span a factor 50);
* lift and drag points and the objective weights: Table 2's, of the paper
  bird nearest in mass;
* cruise speed, if not given: Alerstam et al. 2007's regression
  ``Ue = 4.3 (Mg/S)^0.31``; the source names Pennycuick's minimum-power
  speed beside it.

This module writes files only; it imports no user interface.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from workbench.birds import Bird, load_bird, parse_bird, wing_mass_regression
from workbench.errors import ParameterError
from workbench.extra_drag import BODY_DRAG_COEFFICIENT, INDUCED_POWER_FACTOR, body_frontal_area
from workbench.skeleton import box_inertia

__all__ = [
    "AIR_DENSITY",
    "GRAVITY",
    "pennycuick_frequency",
    "minimum_power_speed",
    "alerstam_cruise_speed",
    "make_bird",
    "write_bird",
]

#: Sea-level air density (kg/m³) and gravity (m/s²) of the formulas below.
AIR_DENSITY = 1.225
GRAVITY = 9.81

#: The paper's birds (Table 2 masses, kg): the generator takes Table 2's
#: aerodynamic points and weights from the one nearest in mass.
PAPER_BIRDS = {"eagle": 3.7, "raven": 0.5, "sparrow": 0.025}

#: Accepted inputs: hummingbird to swan, and the range of real wings
#: (aspect ratio b²/S, wing loading Mg/S).
MASS_RANGE = (0.003, 15.0)
ASPECT_RATIO_RANGE = (3.0, 20.0)
WING_LOADING_RANGE = (5.0, 250.0)
SPEED_RANGE = (3.0, 30.0)

#: Time steps per Pennycuick wingbeat (Table 2: eagle 1 ms at 2.9 Hz = 345, raven 0.7 ms at 4.7 Hz = 304, sparrow 0.25 ms at 13.4 Hz = 299).
STEPS_PER_BEAT = 300

#: PD bandwidth times the time step, and damping ratio (the shipped birds' rule).
OMEGA_DT = 0.4
ZETA = 0.5

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")


# --- published formulas ---------------------------------------------------------------------


def pennycuick_frequency(mass: float, span: float, area: float) -> float:
    """Wingbeat frequency (Hz), Pennycuick 1996 (J Exp Biol 199:1613): ``f = m^(3/8) g^(1/2) b^(-23/24) S^(-1/3) rho^(-3/8)``."""
    return float(mass ** (3 / 8) * GRAVITY**0.5 * span ** (-23 / 24) * area ** (-1 / 3) * AIR_DENSITY ** (-3 / 8))


def minimum_power_speed(mass: float, span: float) -> float:
    """Minimum-power speed (m/s) of Pennycuick 2008's power curve (induced and parasite power).

    ``V_mp = 0.807 k^(1/4) (m g)^(1/2) / (rho^(1/2) b^(1/2) (S_b C_Db)^(1/4))``
    with the induced-power factor ``k = 1.2``, the body's frontal area
    ``S_b = 0.00813 m^0.666`` and its drag coefficient ``C_Db = 0.1``
    (Pennycuick 2008, Modelling the flying bird); 0.807 = (4 / (3 pi))^(1/4)
    from minimising ``2 k (mg)² / (pi rho b² V) + rho V³ S_b C_Db / 2``.
    """
    k, frontal, cdb = 1.2, 0.00813 * mass**0.666, 0.1
    return float(0.807 * k**0.25 * math.sqrt(mass * GRAVITY) / (math.sqrt(AIR_DENSITY * span) * (frontal * cdb) ** 0.25))


def alerstam_cruise_speed(mass: float, area: float) -> float:
    """Cruising airspeed (m/s) from the wing loading: Alerstam et al. 2007, ``Ue = 4.3 (Mg/S)^0.31`` (138 species, radar)."""
    return float(4.3 * (mass * GRAVITY / area) ** 0.31)


# --- the file's numbers ----------------------------------------------------------------------


class _Q:
    """One quantity of the file: a value and its source."""

    __slots__ = ("value", "source")

    def __init__(self, value, source: str):
        self.value, self.source = value, source


def _sig(x: float, digits: int = 4) -> float:
    """``x`` rounded to ``digits`` significant digits (what the file holds)."""
    return float(f"{x:.{digits}g}")


def _round_down(x: float, digits: int = 2) -> float:
    """``x`` rounded down to ``digits`` significant digits."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.floor(x / scale * (1 + 1e-12)) * scale


def _check_inputs(name, mass, span, wing_area, cruise_speed):
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ParameterError("name", name, "a short name of letters, digits, '-' and '_' (it names the file)")
    for parameter, value in (("mass", mass), ("span", span), ("wing_area", wing_area), ("cruise_speed", cruise_speed)):
        if value is None and parameter == "cruise_speed":
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ParameterError(parameter, value, "a positive finite number (SI units: kg, m, m², m/s)")
    lo, hi = MASS_RANGE
    if not lo <= mass <= hi:
        raise ParameterError("mass", mass, f"a bird's mass in kg, {lo:g}-{hi:g} (a hummingbird to a swan)")
    aspect = span**2 / wing_area
    lo, hi = ASPECT_RATIO_RANGE
    if not lo <= aspect <= hi:
        raise ParameterError("wing_area", wing_area, f"an area giving an aspect ratio span²/area in {lo:g}-{hi:g} (real wings); got {aspect:.3g} for span {span:g} m")
    loading = mass * GRAVITY / wing_area
    lo, hi = WING_LOADING_RANGE
    if not lo <= loading <= hi:
        raise ParameterError("wing_area", wing_area, f"an area giving a wing loading mass g / area in {lo:g}-{hi:g} N/m² (real birds); got {loading:.3g} for mass {mass:g} kg")
    if cruise_speed is not None:
        lo, hi = SPEED_RANGE
        if not lo <= cruise_speed <= hi:
            raise ParameterError("cruise_speed", cruise_speed, f"a cruising airspeed in m/s, {lo:g}-{hi:g}")
    if span / 2 < 4 * 0.0225 * mass**0.37:
        raise ParameterError("span", span, f"a span of at least {8 * 0.0225 * mass**0.37:.3g} m for a {mass:g} kg bird (8 shoulder half-widths)")


def _nearest_paper_bird(mass: float) -> str:
    return min(PAPER_BIRDS, key=lambda name: abs(math.log(mass / PAPER_BIRDS[name])))


class _Generator:
    """The numbers of one generated bird; :meth:`tables` gives them with their sources."""

    def __init__(self, name, mass, span, wing_area, cruise_speed, species, description, sources, extra_drag=False):
        self.name, self.M, self.b, self.S = name, float(mass), float(span), float(wing_area)
        self.with_extra_drag = bool(extra_drag)
        self.given = sources
        self.species = species or name
        self.description = description
        self.f = pennycuick_frequency(self.M, self.b, self.S)
        self.dt = _round_down(1.0 / (STEPS_PER_BEAT * self.f))
        self.V = float(cruise_speed) if cruise_speed is not None else _sig(alerstam_cruise_speed(self.M, self.S), 3)
        self.speed_given = cruise_speed is not None
        M = self.M
        self.wing = wing_mass_regression(M)
        self.tail_masses = (0.008 * M, 0.012 * M)
        self.trunk_length = 0.30 * (M / 3.7) ** (1 / 3)
        self.shoulder_y = 0.0225 * M**0.37
        self.wing_length = self.b / 2 - self.shoulder_y
        arm = 0.46 * self.wing_length
        self.humerus, self.ulna, self.cmc = 0.36 * arm, 0.41 * arm, 0.23 * arm
        self.tail = 0.20 * M ** (1 / 3)
        # Starting guesses (the shipped birds' ratios); solved for span and area in make_bird.
        self.secondary = 1.26 * self.S / self.b
        self.primary = 0.56 * self.wing_length
        self.n_secondaries = int(min(25, max(9, round(self.ulna / (0.18 * 0.23 * self.secondary)) + 1)))
        self.paper = _nearest_paper_bird(M)
        # Filled in after a first build: gains and feather stiffnesses.
        self.inertias = None
        self.scales = None

    # -- geometry ------------------------------------------------------------------

    def primary_lengths(self):
        first = min(self.secondary / self.primary, 1.0)
        rising = [first + (1.0 - first) * i / 6 for i in range(7)]
        return [self.primary * r for r in rising + [1.0, 0.95, 0.75]]

    def primary_widths(self):
        return [self.primary * w for w in (0.19, 0.19, 0.19, 0.18, 0.17, 0.16, 0.15, 0.14, 0.13, 0.12)]

    def secondary_lengths(self):
        n = self.n_secondaries
        return [self.secondary] * (n - 3) + [self.secondary * r for r in (0.9, 0.8, 0.7)]

    def rectrix_lengths(self):
        return [self.tail * r for r in (1.0, 0.99, 0.98, 0.96, 0.93, 0.90)]

    # -- the tables -------------------------------------------------------------------

    def tables(self) -> dict:
        return {
            "simulation": self.simulation(),
            "body": {"mass_kg": self.input("mass", self.M, "--mass")},
            "control": self.control(),
            "lift": {"points_deg": self.paper_value("lift")},
            "drag": {"points_deg": self.paper_value("drag")},
            "weights": {key: self.paper_value(f"weights.{key}") for key in ("w_p", "w_v", "w_r", "w_w", "w_u", "w_f")},
            "joint_limits_deg": self.joint_limits(),
            "reference": self.reference(),
            **self.skeleton(),
            **self.feathers(),
            **({"extra_drag": self.extra_drag()} if self.with_extra_drag else {}),
        }

    def extra_drag(self):
        """The optional ``[extra_drag]`` table with Pennycuick 2008's values (:mod:`workbench.extra_drag`)."""
        area = body_frontal_area(self.M)
        return {
            "induced_power_factor": _Q(INDUCED_POWER_FACTOR, "Pennycuick 2008, Modelling the Flying Bird, ch. 3 (his program Flight's default)"),
            "body_frontal_area_m2": _Q(_sig(area), f"Pennycuick 2008, ch. 3: S_b = 0.00813 m^0.666 with m = {_sig(self.M)} kg"),
            "body_drag_coefficient": _Q(BODY_DRAG_COEFFICIENT, "Pennycuick 2008, ch. 3 (Flight's default since 2008)"),
        }

    def input(self, key, value, option):
        source = self.given.get(key) or f"Given to workbench new-bird ({option}); the user's number, no source stated"
        return _Q(value, source)

    def simulation(self):
        return {
            "time_step_s": _Q(
                self.dt,
                f"Estimate: 1/(300 f) rounded down, f = {self.f:.3g} Hz the Pennycuick 1996 frequency of [reference]: "
                f"Table 2's steps (Wu & Popović 2003: eagle 1 ms, raven 0.7 ms, sparrow 0.25 ms) give the paper's birds "
                f"300-345 steps per such wingbeat",
            )
        }

    def paper_value(self, field):
        bird = load_bird(self.paper)
        table, _, key = field.partition(".")
        if table == "lift":
            value = [list(p) for p in bird.lift_points_deg]
        elif table == "drag":
            value = [list(p) for p in bird.drag_points_deg]
        else:
            value = getattr(bird.weights, key)
        masses = " / ".join(f"{n} {m:g} kg" for n, m in PAPER_BIRDS.items())
        return _Q(value, f"Wu & Popović 2003, Table 2: the {self.paper}'s, the paper bird nearest in mass on a log scale ({masses})")

    def joint_limits(self):
        eagle = load_bird("eagle")
        degrees = eagle.limits.degrees()
        out = {}
        for key, (lo, hi) in degrees.items():
            out[key] = _Q([_sig(lo), _sig(hi)], eagle.sources[f"joint_limits_deg.{key}"] + " (as in the shipped birds, whose limits are all the same)")
        return out

    def reference(self):
        M, b, S = self.M, self.b, self.S
        vmp = minimum_power_speed(M, b)
        if self.speed_given:
            speed = self.input("cruise_speed", self.V, "--cruise-speed")
            speed.source += f" (Alerstam et al. 2007's regression gives {alerstam_cruise_speed(M, S):.3g} m/s; Pennycuick 2008's minimum-power speed {vmp:.3g} m/s)"
        else:
            speed = _Q(
                self.V,
                f"Estimate: Alerstam et al. 2007's regression of cruising airspeed on wing loading, Ue = 4.3 (Mg/S)^0.31 "
                f"with Mg/S = {M * GRAVITY / S:.3g} N/m2 (138 species, tracking radar); Pennycuick 2008's minimum-power speed "
                f"of this bird: {vmp:.3g} m/s",
            )
        return {
            "cruise_speed_m_per_s": speed,
            "wingbeat_frequency_hz": _Q(
                _sig(self.f, 3),
                f"Estimate: Pennycuick 1996 formula (J Exp Biol 199:1613) with m = {M:g} kg, b = {b:g} m, S = {S:g} m2",
            ),
            "span_m": self.input("span", b, "--span"),
            "wing_area_m2": self.input("wing_area", S, "--wing-area"),
        }

    def control(self):
        k1, k2 = self.gains_values()
        values1, values2 = [v for v in k1.values()], [v for v in k2.values()]
        note = (
            "Estimate: the range spanned by this file's gains ([skeleton.gains]); Table 2 gives ranges only for the "
            "paper's three birds (Wu & Popović 2003), spanning a factor 50 in k1 as the tail's gains do here"
        )
        return {"k1_N_m_per_rad": _Q([min(values1), max(values1)], note), "k2_N_m_s_per_rad": _Q([min(values2), max(values2)], note)}

    def gains_values(self):
        """k1, k2 per joint (3 significant digits), by the shipped birds' rules."""
        if self.inertias is None:  # the first build: any gains; the inertias do not depend on them
            joints = ("shoulder_dihedral", "shoulder_sweep", "shoulder_twist", "elbow_bend", "forearm_twist", "wrist_bend", "tail_bend", "tail_twist", "tail_spread")
            return {j: 1.0 for j in joints}, {j: 1.0 for j in joints}
        omega = OMEGA_DT / self.dt
        k1, k2 = {}, {}
        for joint, inertia in self.inertias.items():
            if not joint.startswith("tail"):
                k1[joint] = _sig(omega**2 * inertia, 3)
        top = max(k1.values())
        soft = _sig(top / 50.0, 3)
        for joint in ("tail_bend", "tail_twist"):
            k1[joint] = min(soft, _sig(omega**2 * self.inertias[joint], 3))
        for joint, inertia in self.inertias.items():
            k2[joint] = _sig(2.0 * ZETA * math.sqrt(k1[joint] * inertia), 3)
        k1["tail_spread"], k2["tail_spread"] = soft, _sig(0.1 * soft, 3)
        return k1, k2

    def gains(self):
        k1, k2 = self.gains_values()
        omega = OMEGA_DT / self.dt
        out = {}
        for joint in k1:
            I = None if self.inertias is None else self.inertias.get(joint)
            if joint == "tail_spread":
                s1 = "Estimate: the tail's gain, 1/50 of the shoulder's (Table 2's k1 ranges span a factor 50, Wu & Popović 2003). The spread moves no mass: its PD law is a first-order lag with time constant k2/k1 = 0.1 s, as in the paper's three birds (Table 2's extremes)"
                s2 = "Estimate: k2 = 0.1 s x k1, the time constant of the paper's three birds' tail spread (Table 2's range ends, Wu & Popović 2003)"
            elif I is None:
                s1 = s2 = "Estimate: provisional"
            elif joint.startswith("tail"):
                s1 = (
                    f"Estimate: 1/50 of the shoulder's gain (the tail the softest joint, as Table 2's minimum in the shipped birds; "
                    f"Table 2's k1 ranges span a factor 50, Wu & Popović 2003), at most omega^2 I with omega = 0.4/dt: natural "
                    f"frequency sqrt(k1/I) = {math.sqrt(k1[joint] / I):.3g} rad/s with I = {I:.3g} kg m2, this joint's effective inertia "
                    f"1/(M^-1)_ii in the neutral pose (trunk and all other joints free)"
                )
                s2 = f"Estimate: k2 = 2 zeta sqrt(k1 I) with damping ratio zeta = 0.5 (as the shipped birds); I = {I:.3g} kg m2 as for k1"
            else:
                s1 = (
                    f"Estimate: k1 = omega^2 I with omega = 0.4/dt = {omega:.4g} rad/s (the shipped birds' rule: the same bandwidth "
                    f"for every wing joint, as high as the time step allows) and I = {I:.3g} kg m2, this joint's effective inertia "
                    f"1/(M^-1)_ii in the neutral pose (trunk and all other joints free: the local mode an explicit step must resolve)"
                )
                s2 = f"Estimate: k2 = 2 zeta sqrt(k1 I) with damping ratio zeta = 0.5 (as the shipped birds); I = {I:.3g} kg m2 as for k1"
            out[f"skeleton.gains.{joint}"] = {"k1_N_m_per_rad": _Q(k1[joint], s1), "k2_N_m_s_per_rad": _Q(k2[joint], s2)}
        return out

    def skeleton(self):
        M, L = self.M, self.trunk_length
        trunk_mass = M - 2 * self.wing - sum(self.tail_masses)
        a, c = L / 2, L / 4
        trunk = {
            "length_m": _Q(_sig(L), "Estimate: the eagle's 0.30 m trunk (Wu & Popović 2003's 3.7 kg bird; project reference notes) scaled isometrically, (M/3.7)^(1/3)"),
            "inertia_kg_m2": _Q(
                [_sig(trunk_mass * 2 * c * c / 5), _sig(trunk_mass * (a * a + c * c) / 5), _sig(trunk_mass * (a * a + c * c) / 5)],
                f"Estimate: uniform ellipsoid of the trunk's mass ({trunk_mass:.4g} kg = body.mass_kg minus wings and tail), semi-axes "
                f"{a:.4g} x {c:.4g} x {c:.4g} m (length/2, length/4, length/4; as the shipped birds): I = m (b2 + c2)/5 etc.",
            ),
            "shoulder_m": _Q(
                [_sig(0.3 * a), _sig(self.shoulder_y), _sig(0.5 * c)],
                f"Estimate: y = half the shoulder width 0.045 M^0.37 = {2 * self.shoulder_y:.3g} m (Nudds & Rayner, the formula used in the "
                f"AvInertia code; project reference notes 'Formulas'); x, z: 0.3 and 0.5 of the ellipsoid's semi-axes forward and up, as the shipped birds",
            ),
            "tail_root_m": _Q([_sig(-a), 0.0, 0.0], "Estimate: the rear end of the trunk ellipsoid, on the plane of symmetry (as the shipped birds)"),
        }
        out = {"skeleton.trunk": trunk}
        sec = self.secondary
        split = {"upper_arm": 0.45, "forearm_1": 0.20, "forearm_2": 0.15, "hand": 0.20}
        wing_note = (
            f"one wing = 0.0706 M^1.098 = {self.wing:.4g} kg ({100 * self.wing / M:.1f} % of M; van den Berg & Rayner 1995 regression); "
            f"the shipped birds' split 45/20/15/20 % (upper arm / forearm bend link / forearm twist link / hand)"
        )
        bones = (
            f"the arm skeleton (humerus + ulna + carpometacarpus) 0.46 of the wing's length from the shoulder "
            f"({self.wing_length:.4g} m = span/2 - shoulder half-width), split 36/41/23 %: the shipped birds' mean (eagle, Fisher 1946; "
            f"Hawaiian crow, James & Olson 1991; chaffinch, Bjarnason 2021; via Brinkworth et al. 2023 and the project reference notes)"
        )
        boxes = {
            "upper_arm": (self.humerus, (sec / 4, self.humerus, sec / 16), f"{self.humerus:.4g} m along the bone x {sec / 4:.4g} m behind it (a quarter of the secondaries' length) x {sec / 16:.4g} m thick"),
            "forearm_1": (self.ulna / 2, (sec / 2, self.ulna / 2, sec / 8), f"{self.ulna / 2:.4g} m along the bone x {sec / 2:.4g} m behind it (half the secondaries' length) x {sec / 8:.4g} m thick"),
            "forearm_2": (self.ulna / 2, (sec / 2, self.ulna / 2, sec / 8), f"{self.ulna / 2:.4g} m along the bone x {sec / 2:.4g} m behind it (half the secondaries' length) x {sec / 8:.4g} m thick"),
        }
        hand_box = self.cmc + 0.5 * self.primary
        boxes["hand"] = (self.cmc, (sec / 2, hand_box, sec / 8), f"{hand_box:.4g} m along the bone (the carpometacarpus plus half the longest primary beyond it) x {sec / 2:.4g} m behind it x {sec / 8:.4g} m thick")
        lengths = {"upper_arm": (self.humerus, "the humerus"), "forearm_1": (self.ulna / 2, "half the ulna"), "forearm_2": (self.ulna / 2, "half the ulna"), "hand": (self.cmc, "the carpometacarpus")}
        for link, share in split.items():
            m = share * self.wing
            length, (dx, dy, dz), words = lengths[link][0], boxes[link][1], boxes[link][2]
            out[f"skeleton.{link}"] = {
                "length_m": _Q(_sig(length), f"Estimate: {lengths[link][1]}; {bones}"),
                "mass_kg": _Q(_sig(m), f"Estimate: {100 * share:.0f} % of {wing_note}"),
                "com_m": _Q([_sig(-dx / 2), _sig(dy / 2), 0.0], "Estimate: the centre of the box of inertia_kg_m2: the link extended toward the trailing edge, in the direction of feather growth (Wu & Popović 2003, §4)"),
                "inertia_kg_m2": _Q([_sig(v) for v in box_inertia(m, (dx, dy, dz))], f"Estimate: uniform box (workbench.skeleton.box_inertia) {words}, as the shipped birds"),
            }
        T = self.tail
        tail_note = f"the tail (longest rectrix) 0.20 M^(1/3) = {T:.4g} m (the shipped birds: 0.196-0.217 M^(1/3), AVONET tails, Tobias et al. 2022)"
        m1, m2 = self.tail_masses
        out["skeleton.tail_1"] = {
            "length_m": _Q(_sig(0.15 * T), f"Estimate: the pygostyle and the rectrices' bases, 0.15 of {tail_note}"),
            "mass_kg": _Q(_sig(m1), "Estimate: 0.8 % of body mass (tail muscles, pygostyle, coverts), as the shipped birds; no measured value found"),
            "com_m": _Q([_sig(-0.075 * T), 0.0, 0.0], "Estimate: the centre of the box of inertia_kg_m2"),
            "inertia_kg_m2": _Q([_sig(v) for v in box_inertia(m1, (0.15 * T, 0.3 * T, 0.1 * T))], "Estimate: uniform box (workbench.skeleton.box_inertia) 0.15, 0.3 and 0.1 of the tail length long, wide and high, as the shipped birds"),
        }
        out["skeleton.tail_2"] = {
            "length_m": _Q(_sig(T), f"Estimate: {tail_note}"),
            "mass_kg": _Q(_sig(m2), "Estimate: 1.2 % of body mass (12 rectrices), as the shipped birds; no measured value found"),
            "com_m": _Q([_sig(-T / 4), 0.0, 0.0], "Estimate: the centre of the box of inertia_kg_m2, extended backward in the direction of feather growth (Wu & Popović 2003, §4)"),
            "inertia_kg_m2": _Q([_sig(v) for v in box_inertia(m2, (T / 2, 0.6 * T, 0.05 * T))], "Estimate: uniform box (workbench.skeleton.box_inertia) half the tail long, 0.6 of it wide, 0.05 of it thick (a partly spread tail), as the shipped birds"),
        }
        out.update(self.gains())
        return out

    def feathers(self):
        tau = min(0.01, 20 * self.dt)
        tau_note = (
            f"Estimate: c/k0 = {tau:g} s = {tau / self.dt:.0f} time steps ({self.dt:g} s): 0.01 s, or 20 steps if shorter, as the shipped "
            f"birds: fully damped and fast against the wingbeat, and dt k0/c <= 0.1 keeps the explicit step well inside its stability bound"
        )
        stiff = "Estimate: the spring doubles its stiffness at 15 deg per segment (as the shipped birds): keeps extreme loads from folding a feather over"
        load = self.M * GRAVITY / self.S
        K = 3
        prim_l, prim_w = self.primary_lengths(), self.primary_widths()
        sec_l = self.secondary_lengths()
        sec_w = [0.23 * x for x in sec_l]
        rec_l = self.rectrix_lengths()
        rec_w = [0.24 * self.tail] * 6

        def bend(row, lengths, widths, degrees):
            if self.scales is None:
                return _Q(1.0, "Estimate: provisional")
            scale = self.scales[row]
            i = max(range(len(lengths)), key=lambda j: widths[j] * lengths[j] ** 2)
            k0 = load * scale * widths[i] * (lengths[i] / K) ** 2 / (2 * math.radians(degrees))
            return _Q(
                _sig(k0),
                f"Estimate: the shipped birds' rule: the cruise wing loading (weight / reference wing area = {load:.3g} N/m2, times the row's "
                f"overlap scale {scale:.3g} of the straight spread wing) on the tip segment of the row's largest feather bends it {degrees} deg "
                f"(a uniform load bends every segment as much). No measurement of feather stiffness used",
            )

        def twist(lengths, widths):
            if self.scales is None:
                return _Q(1.0, "Estimate: provisional")
            i = max(range(len(lengths)), key=lambda j: widths[j] ** 2 * lengths[j])
            kt = 0.05 * load * self.scales["primaries"] * widths[i] ** 2 * lengths[i] / math.radians(3.0)
            return _Q(_sig(kt), "Estimate: the shipped birds' rule: the cruise wing loading (as for bend_stiffness) on the aerodynamic centre, 0.05 width behind the shaft, twists the largest primary 3 deg")

        shape = "a generic wing tip between the eagle's (p10 0.8 of the longest) and the raven's (0.63)"
        sized = f"sized so that the modelled spread wing spans the reference span {self.b:g} m (workbench.model.spread_pose)"
        area = f"sized so that the modelled spread wing has the reference wing area {self.S:g} m2 (the overlap polygons, Wu & Popović 2003, §4.4)"
        out = {
            "feathers": {"segments_per_feather": _Q(K, "Estimate: 3 segments per vane (a root, middle and tip part) resolve the bending, as the shipped birds")},
            "feathers.primaries": {
                "count": _Q(10, "Estimate: 10 primaries, as most birds and the shipped birds (project reference notes)"),
                "lengths_m": _Q([_sig(x) for x in prim_l], f"Estimate: longest primary (p7-p8) {self.primary:.4g} m, {sized}; p1 the secondaries' length rising to p7, p9 0.95 and p10 0.75 of the longest: {shape}"),
                "widths_m": _Q([_sig(x) for x in prim_w], "Estimate: 0.19 of the longest primary's length narrowing to 0.12 at p10, as the eagle's and raven's; they set the overlap and the load sharing, not the wing area"),
                "root_fraction": _Q([0.15, 1.35], "Estimate: p1 just beyond the wrist, p10 on the tip of the digits, as the shipped birds"),
                "fan_folded_deg": _Q([78, 88], "Estimate: folded, the primaries lie stacked nearly along the hand (as the shipped birds)"),
                "fan_spread_deg": _Q([8, 85], "Estimate: spread, they fan from about straight back to nearly along the leading edge, as the eagle's (photographs of gliding birds)"),
                "incidence_folded_deg": _Q([0, 0], "Estimate: no incidence in the folded wing"),
                "incidence_spread_deg": _Q([0, -4], "Estimate: a few degrees of washout toward the wing tip, as the shipped birds"),
                "bend_stiffness_N_m_per_rad": bend("primaries", prim_l, prim_w, 3),
                "bend_stiffening_deg": _Q(15, stiff),
                "bend_time_constant_s": _Q(_sig(tau), tau_note),
                "outer_vane_fraction": _Q(0.2, "Estimate: the narrow outer vane of a primary, a fifth of the width (Norberg 1990), as the shipped birds"),
                "twist_stiffness_N_m_per_rad": twist(prim_l, prim_w),
                "twist_stiffening_deg": _Q(15, "Estimate: as bend_stiffening_deg"),
                "twist_time_constant_s": _Q(_sig(tau), tau_note),
            },
            "feathers.secondaries": {
                "count": _Q(self.n_secondaries, "Estimate: secondaries and 3 tertials spaced 0.18 of their width along the ulna, as in the shipped birds (eagle 17, raven 10, sparrow 9: 0.15-0.20 widths)"),
                "lengths_m": _Q([_sig(x) for x in sec_l], f"Estimate: secondaries {self.secondary:.4g} m, {area}; the 3 tertials 0.9, 0.8, 0.7 of them, as the shipped birds"),
                "widths_m": _Q([_sig(x) for x in sec_w], "Estimate: 0.23 of their length (the shipped birds: 0.22-0.24)"),
                "root_fraction": _Q([1.0, 0.0], "Estimate: s1 at the wrist, the innermost tertial at the elbow, evenly along the ulna"),
                "fan_folded_deg": _Q([-40, -75], "Estimate: folded, the secondaries swing back toward the body, the tertials most (as the shipped birds)"),
                "fan_spread_deg": _Q([5, -35], "Estimate: spread, the secondaries point straight back and the tertials fan back-inward over the upper arm (as the shipped birds)"),
                "incidence_folded_deg": _Q([0, 0], "Estimate: no incidence in the folded wing"),
                "incidence_spread_deg": _Q([3, 3], "Estimate: the arm wing a few degrees above the hand wing, as the shipped birds"),
                "bend_stiffness_N_m_per_rad": bend("secondaries", sec_l, sec_w, 2),
                "bend_stiffening_deg": _Q(15, stiff),
                "bend_time_constant_s": _Q(_sig(tau), tau_note),
            },
            "feathers.rectrices": {
                "count": _Q(12, "Estimate: 12 rectrices, as most birds and the shipped birds (project reference notes)"),
                "lengths_m": _Q([_sig(x) for x in rec_l], f"Estimate: central rectrix = the tail 0.20 M^(1/3) = {self.tail:.4g} m (as [skeleton.tail_2]); a slightly rounded tail, the outer pair 0.9 of it"),
                "widths_m": _Q([_sig(x) for x in rec_w], "Estimate: a quarter of the tail length (the shipped birds: 0.21-0.26)"),
                "root_halfwidth_m": _Q(_sig(0.1 * self.tail), "Estimate: the rectrices' bases span 0.2 of the tail length across the pygostyle (the shipped birds: 0.17-0.21)"),
                "bend_stiffness_N_m_per_rad": bend("rectrices", rec_l, rec_w, 2),
                "bend_stiffening_deg": _Q(15, stiff),
                "bend_time_constant_s": _Q(_sig(tau), tau_note),
            },
        }
        return out


# --- solving for the span and the area; measuring the built bird ------------------------------


def _built(gen: _Generator):
    """The bird, skeleton and feather model of the generator's current numbers."""
    from workbench.feathers import build_feathers
    from workbench.skeleton import build_skeleton

    bird = parse_bird(_render(gen, gen.tables()), f"<generated {gen.name}>")
    skeleton = build_skeleton(bird)
    return bird, skeleton, build_feathers(bird, skeleton)


def _span_and_area(gen: _Generator):
    from workbench.model import spread_pose

    _, skeleton, feathers = _built(gen)
    q, spread = spread_pose(skeleton)
    g = feathers.geometry(q, spread, feathers.initial_state())
    return g.span(), g.wing_area


def _solve_wing(gen: _Generator, tolerance: float = 0.003, steps: int = 12) -> None:
    """Set the longest primary and the secondaries' length so that the modelled wing has the given span and area.

    Newton steps in the logarithms of the two lengths with a finite-difference
    Jacobian (the span follows mostly the primaries, the area both).
    """
    target = (math.log(gen.b), math.log(gen.S))

    def residual():
        span, area = _span_and_area(gen)
        return (math.log(span) - target[0], math.log(area) - target[1])

    for _ in range(steps):
        r = residual()
        if max(abs(r[0]), abs(r[1])) < tolerance:
            return
        base = (gen.primary, gen.secondary)
        columns = []
        for i in range(2):
            h = 0.02
            if i == 0:
                gen.primary = base[0] * math.exp(h)
            else:
                gen.secondary = base[1] * math.exp(h)
            rp = residual()
            gen.primary, gen.secondary = base
            columns.append(((rp[0] - r[0]) / h, (rp[1] - r[1]) / h))
        (a, c), (b, d) = columns  # J = [[a, b], [c, d]]: rows span, area; columns primary, secondary
        det = a * d - b * c
        if abs(det) < 1e-9:
            break
        dp = (d * r[0] - b * r[1]) / det
        ds = (-c * r[0] + a * r[1]) / det
        gen.primary = base[0] * math.exp(-max(-0.5, min(0.5, dp)))
        gen.secondary = base[1] * math.exp(-max(-0.5, min(0.5, ds)))
    span, area = _span_and_area(gen)
    raise ParameterError(
        "span",
        gen.b,
        f"a span and wing area the generated skeleton and feathers can make (reached {span:.3g} m and {area:.3g} m² "
        f"for {gen.b:g} m and {gen.S:g} m²)",
    )


def _measure(gen: _Generator) -> None:
    """Effective joint inertias (for the gains) and the rows' overlap scales (for the feather stiffnesses)."""
    from workbench.wingbeat import CONTROLLED_DOFS

    _, skeleton, feathers = _built(gen)
    inertias = skeleton.joint_inertias()
    gen.inertias = {}
    for i, dof in enumerate(CONTROLLED_DOFS):
        j = skeleton.tree_joint[i]
        joint = dof.removesuffix("_left").removesuffix("_right")
        if j >= 0 and joint not in gen.inertias:
            gen.inertias[joint] = float(inertias[j])
    q = skeleton.configuration([0.0] * len(CONTROLLED_DOFS))  # the straight spread wing
    g = feathers.geometry(q, math.radians(30.0), feathers.initial_state())
    gen.scales = {"primaries": g.scales["primaries_left"], "secondaries": g.scales["secondaries_left"], "rectrices": g.scales["rectrices"]}


# --- writing TOML ------------------------------------------------------------------------------------


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = f"{value:.6g}"
        return text if any(ch in text for ch in ".en") else text + ".0"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(value)


def _render(gen: _Generator, tables: dict, command: str | None = None) -> str:
    made = command or f"workbench.birdgen.make_bird({gen.name!r}, mass={gen.M:g}, span={gen.b:g}, wing_area={gen.S:g}" + (f", cruise_speed={gen.V:g})" if gen.speed_given else ")")
    description = gen.description or (
        f"Generated from a handful of numbers: mass {gen.M:g} kg, span {gen.b:g} m, wing area {gen.S:g} m2"
        + (f", cruise speed {gen.V:g} m/s" if gen.speed_given else "")
        + ". Every other number is scaled from the shipped birds or taken from a published regression; its source says which."
    )
    lines = [
        f"# Bird file: {gen.species}, generated by workbench new-bird (workbench.birdgen).",
        "#",
        f"# Made with: {made}",
        "# The format is that of birds/eagle.toml (its header explains it). Every number",
        "# has a source; a number the generator computed says \"Estimate:\" and how.",
        "# Edit any number by hand (and its source); `workbench fly` checks the file.",
        "",
        f"name = {_toml(gen.name)}",
        f"species = {_toml(gen.species)}",
        f"description = {_toml(description)}",
    ]
    for table, entries in tables.items():
        lines += ["", f"[{table}]"]
        for key, q in entries.items():
            lines.append(f"{key} = {{ value = {_toml(q.value)}, source = {_toml(q.source)} }}")
    return "\n".join(lines) + "\n"


# --- the public functions -------------------------------------------------------------------------


def make_bird(
    name: str,
    mass: float,
    span: float,
    wing_area: float,
    cruise_speed: float | None = None,
    *,
    species: str | None = None,
    description: str | None = None,
    sources: dict | None = None,
    command: str | None = None,
    extra_drag: bool = False,
) -> str:
    """The text of a complete bird file for a bird of ``mass`` kg, ``span`` m and ``wing_area`` m² (module docstring).

    Parameters
    ----------
    name : str
        The bird's short name (letters, digits, ``-``, ``_``); the file should be ``<name>.toml``.
    mass, span, wing_area : float
        Body mass (kg), full wing span (m) and the area of both wings (m²).
    cruise_speed : float, optional
        Cruising airspeed (m/s); default Alerstam et al. 2007's regression on the wing loading.
    species, description : str, optional
        The file's ``species`` (default: ``name``) and ``description`` strings.
    sources : dict, optional
        Sources of the inputs, keys ``mass``, ``span``, ``wing_area``, ``cruise_speed``
        (default: "Given to workbench new-bird ...").
    command : str, optional
        How the file was made, for its header (the command line).
    extra_drag : bool
        Write an ``[extra_drag]`` table (Pennycuick 2008's induced and body
        drag, beyond the paper; :mod:`workbench.extra_drag`). Default: the
        paper's feather-only model, as the shipped birds.

    Raises
    ------
    ParameterError
        For an input outside what a bird can be (named, with the accepted range).
    """
    sources = dict(sources or {})
    unknown = set(sources) - {"mass", "span", "wing_area", "cruise_speed"}
    if unknown:
        raise ParameterError("sources", sorted(unknown), "keys among mass, span, wing_area, cruise_speed")
    _check_inputs(name, mass, span, wing_area, cruise_speed)
    gen = _Generator(name, mass, span, wing_area, cruise_speed, species, description, sources, extra_drag)
    _solve_wing(gen)
    _measure(gen)
    text = _render(gen, gen.tables(), command)
    _check(text, name)
    return text


def _check(text: str, name: str) -> Bird:
    """The generated file loads and builds a consistent model (else a bug here: the error says so)."""
    from workbench.model import BirdModel, check_consistency
    from workbench.feathers import build_feathers
    from workbench.skeleton import build_skeleton

    bird = parse_bird(text, f"<generated {name}>")
    skeleton = build_skeleton(bird)
    check_consistency(BirdModel(bird, skeleton, build_feathers(bird, skeleton)))
    return bird


def write_bird(path, name: str, mass: float, span: float, wing_area: float, cruise_speed: float | None = None, *, force: bool = False, **options) -> Path:
    """Write :func:`make_bird`'s file to ``path`` (refusing to overwrite a file unless ``force``); returns the path."""
    path = Path(path)
    if path.suffix != ".toml":
        raise ParameterError("--out", str(path), "a .toml file path")
    if path.exists() and not force:
        raise ParameterError("--out", str(path), "a file that does not exist yet (add --force to overwrite it)")
    text = make_bird(name, mass, span, wing_area, cruise_speed, **options)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
