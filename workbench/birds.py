"""Bird files: load and validate ``birds/<name>.toml`` into a frozen :class:`Bird` (§4, Table 2).

A bird file holds everything Table 2 of the paper gives for one bird (time
step, mass, PD gain ranges, lift and drag characteristic points, objective
weights, flight and optimization times) plus what the paper leaves out and the
workbench needs: joint limits of the controllable DOFs and reference flight
data of the real bird (cruise airspeed, wingbeat frequency, span, wing area).

File format (the header of ``birds/eagle.toml`` explains it for students):

* top-level strings ``name``, ``species``, ``description``;
* the tables of :data:`SCHEMA`, every quantity an inline table
  ``key = { value = ..., source = "..." }``, the unit in the key's name
  (``mass_kg``) or the table's (``[joint_limits_deg]``);
* the table ``[skeleton]`` (§4, Figure 2): the sub-tables of
  :data:`SKELETON_SCHEMA` (the trunk and the links of the LEFT wing and the
  tail; the right wing is built as the mirror image of the left, so a bird is
  symmetric by construction) and ``[skeleton.gains.<joint>]`` with the PD
  gains of each joint of :data:`SKELETON_JOINTS` (:data:`GAIN_FIELDS`), every
  quantity again ``{ value = ..., source = "..." }``. The trunk's mass is not
  given: it is ``body.mass_kg`` minus the wings and the tail, so that the
  skeleton always weighs Table 2's mass. :mod:`workbench.skeleton` turns it
  into the articulated tree;
* the table ``[feathers]`` (§4): ``segments_per_feather`` and one
  sub-table per feather row of :data:`FEATHER_ROWS` (primaries on the hand,
  secondaries on the forearm, rectrices on the tail) with the fields of
  :data:`FEATHER_ROW_SCHEMA`, every quantity ``{ value = ..., source = "..." }``;
  :func:`workbench.feathers.build_feathers` turns it into the feather model.
* tables :data:`RESERVED_TABLES` are reserved for later issues (none now);
  any other unknown key is an error, so that a misspelling never passes
  silently.

Every quantity is required but :data:`OPTIONAL_QUANTITIES` (Table 2's
paper-only flight and optimization times, which a bird the paper does not
have cannot give; read as ``None``).

Beyond types and ranges the loader checks what the file's numbers alone can
tell about the physics: the wing and tail links against the body mass
(:meth:`_Reader.check_link_masses`: a factor-10 typo fails). The checks that
need the built skeleton and feathers (the modelled span and wing area, the
PD modes against the time step) run when the model is built,
:func:`workbench.model.check_consistency` (this module sits below the
skeleton and cannot import it).

Every problem raises :class:`workbench.errors.BirdFileError` naming the file,
the dotted field (``"body.mass_kg"``) and what was expected.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Mapping

from workbench.errors import BirdFileError, ParameterError
from workbench.extra_drag import ExtraDrag
from workbench.files import DataFileReader, load_data_file
from workbench.wingbeat import DURATION_RANGE, JOINT_DRIVES, LIMIT_FIELDS, JointLimits, WingbeatParams

if TYPE_CHECKING:  # aero sits beside birds, not below it: imported lazily where it is used
    from workbench.aero import CoefficientCurve

#: The tables of a bird file and the quantities each must hold (all required).
SCHEMA: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "simulation": ("time_step_s",),
        "body": ("mass_kg",),
        "control": ("k1_N_m_per_rad", "k2_N_m_s_per_rad"),
        "lift": ("points_deg",),
        "drag": ("points_deg",),
        "weights": ("w_p", "w_v", "w_r", "w_w", "w_u", "w_f"),
        "joint_limits_deg": LIMIT_FIELDS,
        "reference": (
            "flight_time_s",
            "optimization_time_min",
            "cruise_speed_m_per_s",
            "wingbeat_frequency_hz",
            "span_m",
            "wing_area_m2",
        ),
    }
)

#: Quantities of :data:`SCHEMA` that a file may leave out: Table 2's paper-only
#: numbers (the paper's flight and optimization times exist only for its three
#: birds). Read as ``None`` when absent.
OPTIONAL_QUANTITIES: tuple[str, ...] = ("reference.flight_time_s", "reference.optimization_time_min")

#: Tables a bird file may leave out, and the quantities each then holds (all
#: required once the table is there). ``[extra_drag]``: the induced and body
#: drag beyond the paper's feather model (:mod:`workbench.extra_drag`); without
#: it the bird flies the paper's model.
OPTIONAL_TABLES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"extra_drag": ("induced_power_factor", "body_frontal_area_m2", "body_drag_coefficient")}
)

#: Top-level strings that describe the bird (not literature values: no source).
TEXT_FIELDS = ("name", "species", "description")

#: Tables a later issue will define; tolerated now. (``[feathers]`` was
#: reserved until the feather issue (§4) defined it.)
RESERVED_TABLES: tuple[str, ...] = ()

#: The feather rows of ``[feathers]`` (§4): primaries (on the hand), secondaries
#: (on the forearm's twist link, tertials included), rectrices (on tail_2).
FEATHER_ROWS = ("primaries", "secondaries", "rectrices")

_WING_ROW_FIELDS = (
    "count",
    "lengths_m",
    "widths_m",
    "root_fraction",
    "fan_folded_deg",
    "fan_spread_deg",
    "incidence_folded_deg",
    "incidence_spread_deg",
    "bend_stiffness_N_m_per_rad",
    "bend_stiffening_deg",
    "bend_time_constant_s",
)
_TWIST_FIELDS = ("outer_vane_fraction", "twist_stiffness_N_m_per_rad", "twist_stiffening_deg", "twist_time_constant_s")

#: The quantities of each feather row (all required). Wing rows describe the
#: LEFT wing (the right one is its mirror image), feather by feather from the
#: wrist outward (primaries) or from the wrist inward (secondaries); the
#: rectrices' lists describe the left half of the tail from the central pair outward.
FEATHER_ROW_SCHEMA: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "primaries": _WING_ROW_FIELDS + _TWIST_FIELDS,
        "secondaries": _WING_ROW_FIELDS,
        "rectrices": (
            "count",
            "lengths_m",
            "widths_m",
            "root_halfwidth_m",
            "bend_stiffness_N_m_per_rad",
            "bend_stiffening_deg",
            "bend_time_constant_s",
        ),
    }
)

#: Largest number of feathers in one row and of vane segments per feather.
MAX_FEATHERS_PER_ROW = 40
MAX_SEGMENTS_PER_FEATHER = 10

#: A feather's bend/twist time constant must be at least this many time steps:
#: the first-order law is integrated explicitly at the bird's time step.
MIN_TIME_CONSTANT_STEPS = 2.0

#: The links a bird file describes, beside the trunk: one wing (the left) and
#: the tail (§4, Figure 2). The forearm and the tail are two links each (bend,
#: then twist).
WING_LINKS = ("upper_arm", "forearm_1", "forearm_2", "hand")
TAIL_LINKS = ("tail_1", "tail_2")
SKELETON_LINKS = WING_LINKS + TAIL_LINKS

#: The quantities of one link: its length (joint to the next joint, or to the
#: bone's tip), mass, centre of mass in the link frame and principal moments of
#: inertia about the centre of mass along the link-frame axes.
LINK_FIELDS = ("length_m", "mass_kg", "com_m", "inertia_kg_m2")

#: The trunk's quantities: its length (for drawing), principal moments about
#: its centre of mass (the trunk frame's origin), the LEFT shoulder joint and
#: the tail's root joint in the trunk frame. Its mass is the rest of the bird's.
TRUNK_FIELDS = ("length_m", "inertia_kg_m2", "shoulder_m", "tail_root_m")

#: The sub-tables of ``[skeleton]`` that describe bodies, and their quantities.
SKELETON_SCHEMA: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"trunk": TRUNK_FIELDS, **{link: LINK_FIELDS for link in SKELETON_LINKS}}
)

#: The joints with PD gains, ``[skeleton.gains.<joint>]`` (side-less: both wings
#: share them), in the order of :data:`workbench.wingbeat.JOINT_DRIVES`.
SKELETON_JOINTS = tuple(JOINT_DRIVES)

#: The PD gains of one joint (§3): ``tau = k1 (q* - q) + k2 (q̇* - q̇)``.
GAIN_FIELDS = ("k1_N_m_per_rad", "k2_N_m_s_per_rad")

#: Largest length, position or centre-of-mass coordinate accepted (m): beyond
#: it a value is a typo (millimetres for metres), not a bird.
MAX_SIZE_M = 10.0

#: Names of the characteristic points, as in Table 2 and Figure 8.
LIFT_POINTS = ("x0", "x1", "x2", "x3", "x4")
DRAG_POINTS = ("y0", "y1", "y2")

#: Largest |coefficient| accepted: Table 2 goes up to 3, measured wings to ~1.6;
#: a value beyond this is a typo, not a wing.
MAX_COEFFICIENT = 10.0

#: Largest simulation time step (s): Table 2 uses 0.25-1 ms; beyond 10 ms the
#: PD-controlled wing is no longer resolved.
MAX_TIME_STEP = 0.01

#: One wing's mass may lie within this factor of van den Berg & Rayner 1995's
#: regression (:func:`wing_mass_regression`): measured wings scatter about it by
#: less than 1.5x (rook 1.4x, osprey 1.3x); a factor-10 typo falls far outside.
WING_MASS_BAND = (0.5, 2.0)

#: The bundled birds' split of one wing's mass between its links (flight
#: muscles proximal, primaries on the hand), used to say which link a wrong
#: wing mass most likely comes from.
WING_MASS_SPLIT: Mapping[str, float] = MappingProxyType({"upper_arm": 0.45, "forearm_1": 0.20, "forearm_2": 0.15, "hand": 0.20})

#: Largest share of the body mass the tail's links may have (the bundled birds': 2 %).
MAX_TAIL_FRACTION = 0.05


def wing_mass_regression(mass: float) -> float:
    """One wing's mass (kg) for a bird of ``mass`` kg: van den Berg & Rayner 1995, ``0.0706 M^1.098``."""
    return 0.0706 * float(mass) ** 1.098


#: Wingbeat frequencies (Hz) whose period :class:`WingbeatParams` accepts.
FREQUENCY_RANGE = (1.0 / DURATION_RANGE[1], 1.0 / DURATION_RANGE[0])



@dataclasses.dataclass(frozen=True)
class ObjectiveWeights:
    """Weights of the six terms of the objective E (§5.1, Table 2).

    ``E = w_p E_p + w_v E_v + w_r E_r + w_w E_w + w_u E_u + w_f E_f``: path
    position, velocity, orientation, angular motion, upstroke torque and
    feather ruffling. All are >= 0.
    """

    w_p: float
    w_v: float
    w_r: float
    w_w: float
    w_u: float
    w_f: float


@dataclasses.dataclass(frozen=True)
class ReferenceData:
    """Reference numbers to compare a synthesized flight with (Table 2 and literature).

    Attributes
    ----------
    flight_time : float or None
        Length of the paper's full flight path for this bird, s (Table 2);
        None for a bird the paper does not have (optional in the file).
    optimization_time_min : float or None
        The paper's optimization time for that path, minutes on a 2.8 GHz
        Pentium 4 (Table 2); None for a bird the paper does not have.
    cruise_speed : float
        Cruise airspeed of the real bird, m/s.
    wingbeat_frequency : float
        Wingbeat frequency, Hz.
    span : float
        Full wing span, m.
    wing_area : float
        Area of both wings, m².
    """

    flight_time: float | None
    optimization_time_min: float | None
    cruise_speed: float
    wingbeat_frequency: float
    span: float
    wing_area: float


@dataclasses.dataclass(frozen=True)
class LinkParams:
    """One rigid link of the skeleton as a bird file gives it (§4), left wing or tail.

    Link frame: origin at the link's joint; at zero joint angles its axes are
    parallel to the trunk's (x forward, y left, z up). A wing link's bone runs
    along +y (outward, left wing), a tail link's along -x (backward).

    Attributes
    ----------
    length : float
        Joint to the next joint (or to the bone's tip for the hand and the
        last tail link), m.
    mass : float
        kg, > 0.
    com : tuple of 3 floats
        Centre of mass in the link frame, m (left wing).
    inertia : tuple of 3 floats
        Principal moments of inertia about the centre of mass along the
        link-frame axes ``(Ixx, Iyy, Izz)``, kg·m², > 0, obeying the triangle
        inequality.
    """

    length: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class TrunkParams:
    """The trunk (§4): the floating base, its frame's origin at its centre of mass.

    Attributes
    ----------
    length : float
        Trunk length (head excluded), m; used for drawing.
    mass : float
        kg: ``body.mass_kg`` minus both wings and the tail (not in the file).
    inertia : tuple of 3 floats
        Principal moments about the centre of mass along the trunk axes (x
        forward, y left, z up), kg·m².
    shoulder : tuple of 3 floats
        The LEFT shoulder joint in the trunk frame, m (``y > 0``); the right
        one is its mirror image ``(x, -y, z)``.
    tail_root : tuple of 3 floats
        The tail-bend joint in the trunk frame, m, on the plane of symmetry (``y = 0``).
    """

    length: float
    mass: float
    inertia: tuple[float, float, float]
    shoulder: tuple[float, float, float]
    tail_root: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class JointGains:
    """PD gains of one joint (§3): ``tau = k1 (q* - q) + k2 (q̇* - q̇)``.

    ``k1`` in N·m/rad and ``k2`` in N·m·s/rad, inside the bird's Table 2 ranges.
    """

    k1: float
    k2: float


@dataclasses.dataclass(frozen=True)
class SkeletonParams:
    """The skeleton of a bird file (§4, Figure 2): trunk, one wing, tail, gains.

    Both wings are built from the left-wing links by mirroring (see
    :mod:`workbench.skeleton`), so a skeleton is symmetric by construction.

    Attributes
    ----------
    trunk : TrunkParams
    upper_arm, forearm_1, forearm_2, hand : LinkParams
        The left wing, shoulder to tip. ``forearm_1`` follows the elbow bend,
        ``forearm_2`` the forearm twist.
    tail_1, tail_2 : LinkParams
        ``tail_1`` follows the tail bend, ``tail_2`` the tail twist.
    gains : Mapping[str, JointGains]
        Keyed by the side-less joint names :data:`SKELETON_JOINTS`
        (``"shoulder_dihedral"`` ... ``"tail_spread"``); both wings share them.
    """

    trunk: TrunkParams
    upper_arm: LinkParams
    forearm_1: LinkParams
    forearm_2: LinkParams
    hand: LinkParams
    tail_1: LinkParams
    tail_2: LinkParams
    gains: Mapping[str, JointGains]

    def link(self, name: str) -> LinkParams:
        """A link by its file name (one of :data:`SKELETON_LINKS`)."""
        if name not in SKELETON_LINKS:
            raise ParameterError("name", name, f"one of {', '.join(SKELETON_LINKS)}")
        return getattr(self, name)

    @property
    def wing_mass(self) -> float:
        """Mass of one wing, kg."""
        return sum(self.link(name).mass for name in WING_LINKS)

    @property
    def tail_mass(self) -> float:
        """Mass of the tail, kg."""
        return sum(self.link(name).mass for name in TAIL_LINKS)

    @property
    def total_mass(self) -> float:
        """Trunk, two wings and tail, kg: equals the bird's ``mass``."""
        return self.trunk.mass + 2.0 * self.wing_mass + self.tail_mass


@dataclasses.dataclass(frozen=True)
class FeatherRowParams:
    """One row of flight feathers of a bird file's ``[feathers]`` (§4), angles in radians.

    Attributes
    ----------
    name : str
        ``"primaries"``, ``"secondaries"`` or ``"rectrices"``.
    count : int
        Feathers in the row: per wing for the wing rows, the whole tail for
        the rectrices (even).
    lengths, widths : tuple of float
        Shaft length and vane width (chord across the shaft) of each feather,
        m. Wing rows: ``count`` entries, primaries from the wrist outward
        (p1..), secondaries from the wrist inward (s1.., tertials last).
        Rectrices: ``count // 2`` entries, the left half from the central
        pair outward (the right half is the mirror image).
    root_fraction : (first, last) or None
        Wing rows: where the first and last feathers are rooted (the rest
        evenly between), as a fraction along the bone: of the hand link from
        the wrist for the primaries (beyond 1: on the digits), of the ulna
        (forearm_1 + forearm_2) from the elbow for the secondaries.
    root_halfwidth : float or None
        Rectrices: half the width of the tail's base, m. The ``count`` roots
        sit evenly across it, at the centres of ``count`` equal strips:
        rectrix ``k`` of a half (0 = central) at ``root_halfwidth (k + 1/2) / n``
        from the centre line (``n = count // 2``), the outermost half a strip
        inside the edge.
    fan_folded, fan_spread : (first, last) or None
        Fan angle of the first and last feathers (the rest interpolated
        linearly) in the wing plane, measured from the link's growth direction
        (backward, -x) toward its bone (outward), rad: with the wing folded
        and with it spread.
    incidence_folded, incidence_spread : (first, last) or None
        Rotation of each feather about its own shaft, leading (outer-vane)
        side up positive, rad, folded and spread.
    outer_vane_fraction : float or None
        Primaries: share of the vane width on the outer (leading) side of the
        shaft, in (0, 0.5]; the aerodynamic centre (a quarter of the width
        behind the leading edge) lies ``(outer_vane_fraction - 0.25) * width``
        ahead of the shaft and twists the feather.
    bend_stiffness : float
        ``k0`` of the tip segment of the row's largest feather (largest
        ``width * length**2``), N·m/rad; other segments scale (see
        :mod:`workbench.feathers`).
    bend_stiffening : float
        ``theta_ref`` of ``k(θ) = k0 (1 + (θ / θ_ref)²)``, rad.
    bend_time_constant : float
        ``c / k0``, s.
    twist_stiffness, twist_stiffening, twist_time_constant : float or None
        Primaries: the same for the twist about the shaft (largest
        ``width**2 * length`` feather), N·m/rad, rad, s.
    """

    name: str
    count: int
    lengths: tuple[float, ...]
    widths: tuple[float, ...]
    root_fraction: tuple[float, float] | None
    root_halfwidth: float | None
    fan_folded: tuple[float, float] | None
    fan_spread: tuple[float, float] | None
    incidence_folded: tuple[float, float] | None
    incidence_spread: tuple[float, float] | None
    outer_vane_fraction: float | None
    bend_stiffness: float
    bend_stiffening: float
    bend_time_constant: float
    twist_stiffness: float | None = None
    twist_stiffening: float | None = None
    twist_time_constant: float | None = None


@dataclasses.dataclass(frozen=True)
class FeatherParams:
    """The ``[feathers]`` table of a bird file (§4): vane segments per feather and the three rows."""

    segments: int
    primaries: FeatherRowParams
    secondaries: FeatherRowParams
    rectrices: FeatherRowParams

    def row(self, name: str) -> FeatherRowParams:
        """A row by name (one of :data:`FEATHER_ROWS`)."""
        if name not in FEATHER_ROWS:
            raise ParameterError("name", name, f"one of {', '.join(FEATHER_ROWS)}")
        return getattr(self, name)


@dataclasses.dataclass(frozen=True)
class Bird:
    """One bird's model parameters, validated (§4, Table 2).

    Attributes
    ----------
    name, species, description : str
        Short name (``"eagle"``), species, and a free description.
    path : str
        The file this bird was read from.
    time_step : float
        Simulation time step, s (Table 2).
    mass : float
        Total mass, kg (Table 2).
    k1_range : tuple of float
        ``(lo, hi)`` of the PD stiffness gains k1, N·m/rad (§3, Table 2).
    k2_range : tuple of float
        ``(lo, hi)`` of the PD damping gains k2, N·m·s/rad (§3, Table 2).
    lift, drag : workbench.aero.CoefficientCurve
        The curves cl(θ), cd(θ) through the characteristic points x0..x4 and
        y0..y2 (§4.4, Figure 8, Table 2); :attr:`lift_points_deg`,
        :attr:`drag_points_deg` are those points as ``(angle_deg, coefficient)``.
    weights : ObjectiveWeights
        Objective weights (§5.1, Table 2).
    limits : workbench.wingbeat.JointLimits
        Joint limits of the controllable DOFs, radians (§4.1).
    reference : ReferenceData
        Flight and optimization times of the paper, and real-bird flight data.
    skeleton : SkeletonParams
        Link sizes, masses, inertias and per-joint PD gains (§4);
        :func:`workbench.skeleton.build_tree` makes the articulated tree.
    feathers : FeatherParams
        The flight feathers (§4) (``None`` only for a Bird built by hand);
        :func:`workbench.feathers.build_feathers` makes the feather model.
    extra_drag : workbench.extra_drag.ExtraDrag or None
        The induced and body drag beyond the paper (the file's optional
        ``[extra_drag]`` table); ``None``: the paper's feather-only model.
    sources : Mapping[str, str]
        Source of every quantity, keyed by its dotted field in the file
        (``sources["body.mass_kg"]``, ``sources["skeleton.hand.mass_kg"]``).
    """

    name: str
    species: str
    description: str
    path: str
    time_step: float
    mass: float
    k1_range: tuple[float, float]
    k2_range: tuple[float, float]
    lift: CoefficientCurve
    drag: CoefficientCurve
    weights: ObjectiveWeights
    limits: JointLimits
    reference: ReferenceData
    skeleton: SkeletonParams
    sources: Mapping[str, str]
    feathers: FeatherParams | None = None
    extra_drag: ExtraDrag | None = None

    @property
    def lift_points_deg(self) -> tuple[tuple[float, float], ...]:
        """The lift curve's characteristic points x0..x4, ``(angle_deg, cl)`` (Table 2)."""
        return self.lift.points

    @property
    def drag_points_deg(self) -> tuple[tuple[float, float], ...]:
        """The drag curve's characteristic points y0..y2, ``(angle_deg, cd)`` (Table 2)."""
        return self.drag.points

    def with_curves(self, lift=None, drag=None) -> "Bird":
        """This bird with other lift and/or drag characteristic points (§4.4, Figure 8, Table 2).

        Parameters
        ----------
        lift, drag : CoefficientCurve or sequence of (angle_deg, coefficient), optional
            The new curve, or its points: 5 lift points x0..x4 or 3 drag
            points y0..y2, first at -90° and last at 90°, angles strictly
            increasing, |c_l| <= :data:`MAX_COEFFICIENT`, 0 <= c_d <=
            :data:`MAX_COEFFICIENT` (a bird file's rules). ``None`` keeps the
            bird's curve.

        Returns
        -------
        Bird
            A new, frozen bird; everything else is shared with this one, and
            ``sources`` says the points were edited. Give it to
            :func:`workbench.simulate.build` or
            :func:`workbench.synthesis.synthesize` to fly the edited curves.
            (The compiled step hashes its C source, curves included, so an
            edited bird compiles its own library once.)

        Raises
        ------
        ParameterError
            Naming ``"lift.points_deg"`` or ``"drag.points_deg"`` (or the
            offending point) and what was expected.
        """
        changes, sources = {}, dict(self.sources)
        for field, value, names, coefficient, lo in (
            ("lift", lift, LIFT_POINTS, "cl", -MAX_COEFFICIENT),
            ("drag", drag, DRAG_POINTS, "cd", 0.0),
        ):
            if value is None:
                continue
            changes[field] = _edited_curve(f"{field}.points_deg", value, names, coefficient, lo)
            sources[f"{field}.points_deg"] = f"edited (Bird.with_curves) from: {self.sources.get(f'{field}.points_deg', 'the bird file')}"
        if not changes:
            return self
        return dataclasses.replace(self, sources=MappingProxyType(sources), **changes)

    def with_extra_drag(self, extra_drag="pennycuick") -> "Bird":
        """This bird with the induced and body drag beyond the paper (:mod:`workbench.extra_drag`), or without it.

        Parameters
        ----------
        extra_drag : "pennycuick", ExtraDrag or None
            ``"pennycuick"`` (default): :meth:`ExtraDrag.pennycuick` for this
            bird's mass and ``reference.span_m`` (what an ``[extra_drag]``
            table with Pennycuick 2008's values gives); an :class:`ExtraDrag`
            as it is; ``None``: the paper's feather-only model.

        Returns
        -------
        Bird
            A new, frozen bird (``sources`` notes the edit), for
            :func:`workbench.simulate.build`, :func:`workbench.synthesis.synthesize`
            or :func:`workbench.polar.glide_polar`.
        """
        if isinstance(extra_drag, str) and extra_drag == "pennycuick":
            extra_drag = ExtraDrag.pennycuick(self.mass, self.reference.span)
        elif extra_drag is not None and not isinstance(extra_drag, ExtraDrag):
            raise ParameterError("extra_drag", extra_drag, '"pennycuick", a workbench.extra_drag.ExtraDrag or None')
        sources = {k: v for k, v in self.sources.items() if not k.startswith("extra_drag.")}
        if extra_drag is not None:
            note = "edited (Bird.with_extra_drag): "
            sources["extra_drag.induced_power_factor"] = note + f"k = {extra_drag.induced_power_factor:g} (Pennycuick 2008, ch. 3: 1.2)"
            sources["extra_drag.body_frontal_area_m2"] = note + f"S_b = {extra_drag.body_frontal_area:.4g} m² (Pennycuick 2008, ch. 3: 0.00813 m^0.666)"
            sources["extra_drag.body_drag_coefficient"] = note + f"C_Db = {extra_drag.body_drag_coefficient:g} (Pennycuick 2008, ch. 3: 0.1)"
        return dataclasses.replace(self, extra_drag=extra_drag, sources=MappingProxyType(sources))

    def default_wingbeat(self) -> WingbeatParams:
        """A plausible cruise beat lasting one period of the reference frequency.

        ``uT = 1 / reference.wingbeat_frequency``; every other parameter keeps
        the :class:`WingbeatParams` default (an estimate, not an optimum).
        """
        return WingbeatParams(duration=1.0 / self.reference.wingbeat_frequency)


def _edited_curve(field, value, names, coefficient, lo):
    """A :class:`CoefficientCurve` for :meth:`Bird.with_curves`, checked by a bird file's rules (§4.4)."""
    from workbench.aero import CoefficientCurve  # lazily: aero sits beside birds, not below it

    points = value.points if isinstance(value, CoefficientCurve) else value
    try:
        points = [tuple(float(c) for c in p) for p in points]
    except (TypeError, ValueError):
        raise ParameterError(field, value, f"{len(names)} (angle_deg, {coefficient}) pairs of numbers {names[0]}..{names[-1]}") from None
    if len(points) != len(names) or any(len(p) != 2 for p in points):
        raise ParameterError(field, value, f"{len(names)} (angle_deg, {coefficient}) points {names[0]}..{names[-1]} (Table 2)")
    if points[0][0] != -90.0 or points[-1][0] != 90.0:
        raise ParameterError(field, value, f"{names[0]} at -90 deg and {names[-1]} at 90 deg (the full range of the angle of attack)")
    for name, (_, c) in zip(names, points):
        if not lo <= c <= MAX_COEFFICIENT:  # NaN fails too
            raise ParameterError(f"{field} {name}", c, f"a {coefficient} in [{lo:g}, {MAX_COEFFICIENT:g}]")
    try:
        return CoefficientCurve(points, name=coefficient)
    except ParameterError as error:  # order, finiteness: name the bird's field and the point
        raise ParameterError(f"{field} ({error.parameter})", error.value, error.expected) from None


# --- finding files --------------------------------------------------------------


def bundled_folder():
    """The folder of the bundled bird files (``birds/``), the one beside the imported package.

    From a source checkout (``birds/`` next to ``workbench/`` and
    ``pyproject.toml``) that checkout's own ``birds/``: an editable install
    maps ``workbench.bird_files`` to the checkout it was installed from, so a
    test run from another copy (a worktree, ``PYTHONPATH``) would otherwise
    read the other copy's files. Installed from a wheel, the package
    ``workbench.bird_files``.
    """
    root = Path(__file__).resolve().parent.parent
    if (root / "birds" / "__init__.py").is_file() and (root / "pyproject.toml").is_file():
        return root / "birds"
    return resources.files("workbench.bird_files")


def available_birds() -> tuple[str, ...]:
    """Names of the bird files shipped with the workbench, sorted (``("eagle", ...)``)."""
    return tuple(sorted(p.name[: -len(".toml")] for p in bundled_folder().iterdir() if p.name.endswith(".toml")))


def load_bird(name_or_path) -> Bird:
    """Load and validate a bird file (§4, Table 2).

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A bundled bird's name (one of :func:`available_birds`), or the path
        of a ``.toml`` bird file.

    Returns
    -------
    Bird

    Raises
    ------
    BirdFileError
        If the name is unknown, the file unreadable or not TOML, or any field
        missing, of the wrong type, out of range, unsourced or unknown. The
        error names the file, the dotted field and what was expected.
    """
    path, _, data = load_data_file(name_or_path, bundled_folder(), available_birds(), "bird", BirdFileError)
    return _Reader(path, data).bird()


def parse_bird(text: str, path: str = "<text>") -> Bird:
    """A :class:`Bird` from the text of a bird file (as :func:`load_bird`; ``path`` names it in errors)."""
    from workbench.files import parse_toml

    return _Reader(str(path), parse_toml(str(path), text.encode("utf-8"), BirdFileError)).bird()


# --- reading and validating ------------------------------------------------------


class _Reader(DataFileReader):
    """Reads one parsed bird file (the data files' reader, :mod:`workbench.files`, with the bird file's schema)."""

    error = BirdFileError

    def text(self, key: str) -> str:
        return self.string(self.data, "", key, "a top-level string")

    def table(self, name: str) -> dict:
        return self.subtable(self.data, "", name, SCHEMA[name])

    def child(self, parent: dict, where: str, key: str, allowed, content: str) -> dict:
        """The sub-table ``key`` of ``parent`` (at dotted ``where``), its keys checked against ``allowed``."""
        return self.subtable(parent, where, key, allowed, content=content)

    def quantity(self, table: str, key: str):
        """The ``value`` of ``[table] key = { value = ..., source = "..." }``; records its source."""
        return self.sourced(self.table(table), table, key)

    # -- values ----------------------------------------------------------------------

    def scalar(self, table: str, key: str, what: str, **bounds) -> float:
        """The number ``[table] key``, checked by :meth:`number`."""
        return self.number(f"{table}.{key}", self.quantity(table, key), what, **bounds)

    def optional_scalar(self, table: str, key: str, what: str, **bounds) -> float | None:
        """:meth:`scalar`, or None when ``[table] key`` is absent (one of :data:`OPTIONAL_QUANTITIES`)."""
        if f"{table}.{key}" in OPTIONAL_QUANTITIES and key not in self.table(table):
            return None
        return self.scalar(table, key, what, **bounds)

    def moments(self, field: str, raw, what: str) -> tuple[float, float, float]:
        """Principal moments of inertia ``[Ixx, Iyy, Izz]``: positive, obeying the triangle inequality."""
        if not isinstance(raw, list) or len(raw) != 3:
            self.fail(field, f"{what}: principal moments [Ixx, Iyy, Izz] (kg·m²)", raw)
        moments = tuple(self.number(field, v, f"{what}, I{axis}{axis}", lo=0.0, lo_open=True) for axis, v in zip("xyz", raw))
        # A rigid body's moments obey I_a <= I_b + I_c (equality: a flat plate).
        # The tolerance is workbench.dynamics.ArticulatedTree's, so that every
        # file the loader accepts builds a tree.
        a, b, c = sorted(moments)
        if a + b < c * (1.0 - 1e-9):
            self.fail(field, f"{what}: principal moments obeying the triangle inequality (each <= the sum of the other two)", raw)
        return moments

    def points(self, field: str, raw, names: tuple[str, ...], coefficient: str, lo: float) -> tuple:
        """Characteristic points ``[[angle_deg, coefficient], ...]``, strictly increasing in angle (§4.4)."""
        n = len(names)
        expected = f"{n} points [angle_deg, {coefficient}] {names[0]}..{names[-1]} (Table 2)"
        if not isinstance(raw, list) or len(raw) != n:
            self.fail(field, expected, raw)
        points = []
        for name, point in zip(names, raw):
            if not isinstance(point, list) or len(point) != 2:
                self.fail(field, f"point {name} as [angle_deg, {coefficient}]", point)
            angle = self.number(field, point[0], f"angle of {name} (deg)", -90.0, 90.0)
            value = self.number(field, point[1], f"{coefficient} of {name}", lo, MAX_COEFFICIENT)
            points.append((angle, value))
        for (name_a, (a, _)), (name_b, (b, _)) in zip(zip(names, points), zip(names[1:], points[1:])):
            if not a < b:
                self.fail(field, f"angles strictly increasing: {name_a} < {name_b}", raw)
        # The angle of attack spans [-90, 90] deg (§4.4): the points must cover it,
        # so that the curve never extrapolates.
        if points[0][0] != -90.0 or points[-1][0] != 90.0:
            self.fail(field, f"{names[0]} at -90 deg and {names[-1]} at 90 deg (the full range of the angle of attack)", raw)
        return tuple(points)

    # -- the tables ------------------------------------------------------------------

    def gain_range(self, key: str, what: str) -> tuple[float, float]:
        field = f"control.{key}"
        lo, hi = self.pair(field, self.quantity("control", key), what, lo=0.0, lo_open=True)
        if lo > hi:
            self.fail(field, f"{what}: a range [lo, hi] with 0 < lo <= hi", [lo, hi])
        return lo, hi

    def curve(self, table: str, names: tuple[str, ...], coefficient: str, lo: float):
        field = f"{table}.points_deg"
        points = self.points(field, self.quantity(table, "points_deg"), names, coefficient, lo)
        from workbench.aero import CoefficientCurve  # lazily: aero sits beside birds, not below it

        try:
            curve = CoefficientCurve(points, name=coefficient)
        except ParameterError as error:
            self.fail(field, error.expected, error.value)
        return curve

    def limits(self) -> JointLimits:
        pairs = {}
        for key in LIMIT_FIELDS:
            field = f"joint_limits_deg.{key}"
            lo, hi = self.pair(field, self.quantity("joint_limits_deg", key), f"{key} (deg)", lo=-180.0, hi=180.0)
            if not lo < hi:
                self.fail(field, f"{key} (deg): limits [lo, hi] with lo < hi", [lo, hi])
            pairs[key] = (lo, hi)
        (flo, fhi), (lo, hi) = pairs["shoulder_twist_folded"], pairs["shoulder_twist"]
        if flo < lo or fhi > hi:
            self.fail("joint_limits_deg.shoulder_twist_folded", f"a range inside shoulder_twist [{lo:g}, {hi:g}]", [flo, fhi])
        try:
            return JointLimits.from_degrees(**pairs)
        except ParameterError as error:  # the checks above should already have caught it
            self.fail(f"joint_limits_deg.{error.parameter}", error.expected, error.value)

    def reference(self) -> ReferenceData:
        positive = dict(lo=0.0, lo_open=True)
        f_lo, f_hi = FREQUENCY_RANGE
        return ReferenceData(
            flight_time=self.optional_scalar("reference", "flight_time_s", "flight time (s)", **positive),
            optimization_time_min=self.optional_scalar("reference", "optimization_time_min", "optimization time (min)", **positive),
            cruise_speed=self.scalar("reference", "cruise_speed_m_per_s", "cruise airspeed (m/s)", **positive),
            # The default beat lasts one period, so the period must be one WingbeatParams accepts.
            wingbeat_frequency=self.scalar("reference", "wingbeat_frequency_hz", "wingbeat frequency (Hz)", lo=f_lo, hi=f_hi),
            span=self.scalar("reference", "span_m", "span (m)", **positive),
            wing_area=self.scalar("reference", "wing_area_m2", "wing area (m²)", **positive),
        )

    def item(self, table: dict, where: str, key: str) -> tuple[str, object]:
        """``(dotted field, value)`` of ``key`` in ``table``: the first two arguments of the value checks."""
        return f"{where}.{key}", self.sourced(table, where, key)

    def link(self, skeleton: dict, name: str) -> LinkParams:
        where = f"skeleton.{name}"
        table = self.child(skeleton, "skeleton", name, LINK_FIELDS, f"keys {', '.join(LINK_FIELDS)}")
        size = dict(lo=-MAX_SIZE_M, hi=MAX_SIZE_M)
        return LinkParams(
            length=self.number(*self.item(table, where, "length_m"), f"{name} length (m)", lo=0.0, hi=MAX_SIZE_M, lo_open=True),
            mass=self.number(*self.item(table, where, "mass_kg"), f"{name} mass (kg)", lo=0.0, lo_open=True),
            com=self.vector(*self.item(table, where, "com_m"), f"{name} centre of mass (m, link frame)", **size),
            inertia=self.moments(*self.item(table, where, "inertia_kg_m2"), f"{name} inertia"),
        )

    def trunk(self, skeleton: dict) -> dict:
        """The trunk's fields (its mass comes later: the rest of the bird's)."""
        where = "skeleton.trunk"
        table = self.child(skeleton, "skeleton", "trunk", TRUNK_FIELDS, f"keys {', '.join(TRUNK_FIELDS)}")
        size = dict(lo=-MAX_SIZE_M, hi=MAX_SIZE_M)
        length = self.number(*self.item(table, where, "length_m"), "trunk length (m)", lo=0.0, hi=MAX_SIZE_M, lo_open=True)
        inertia = self.moments(*self.item(table, where, "inertia_kg_m2"), "trunk inertia")
        field, raw = self.item(table, where, "shoulder_m")
        shoulder = self.vector(field, raw, "left shoulder joint (m, trunk frame)", **size)
        if not shoulder[1] > 0.0:
            self.fail(field, "the LEFT shoulder, y > 0 (the right one is its mirror image)", list(shoulder))
        field, raw = self.item(table, where, "tail_root_m")
        tail_root = self.vector(field, raw, "tail root joint (m, trunk frame)", **size)
        if tail_root[1] != 0.0:
            self.fail(field, "the tail root on the plane of symmetry, y = 0", list(tail_root))
        return dict(length=length, inertia=inertia, shoulder=shoulder, tail_root=tail_root)

    def gains(self, skeleton: dict, k1_range, k2_range) -> Mapping[str, JointGains]:
        content = f"one sub-table per joint ({', '.join(SKELETON_JOINTS)})"
        table = self.child(skeleton, "skeleton", "gains", SKELETON_JOINTS, content)
        gains = {}
        for joint in SKELETON_JOINTS:
            where = f"skeleton.gains.{joint}"
            entries = self.child(table, "skeleton.gains", joint, GAIN_FIELDS, f"keys {', '.join(GAIN_FIELDS)}")
            values = []
            for key, (lo, hi), unit, control in zip(
                GAIN_FIELDS, (k1_range, k2_range), ("N·m/rad", "N·m·s/rad"), ("control.k1_N_m_per_rad", "control.k2_N_m_s_per_rad")
            ):
                what = f"{key[:2]} of {joint} ({unit}) within the bird's range {control}"
                values.append(self.number(*self.item(entries, where, key), what, lo=lo, hi=hi))
            gains[joint] = JointGains(*values)
        return MappingProxyType(gains)

    def skeleton(self, mass: float, k1_range, k2_range) -> SkeletonParams:
        content = f"sub-tables {', '.join(SKELETON_SCHEMA)}, gains"
        skeleton = self.child(self.data, "", "skeleton", (*SKELETON_SCHEMA, "gains"), content)
        trunk = self.trunk(skeleton)
        links = {name: self.link(skeleton, name) for name in SKELETON_LINKS}
        gains = self.gains(skeleton, k1_range, k2_range)
        wing = sum(links[name].mass for name in WING_LINKS)
        tail = sum(links[name].mass for name in TAIL_LINKS)
        # The trunk takes the rest, so the skeleton weighs exactly body.mass_kg.
        trunk_mass = mass - 2.0 * wing - tail
        if not trunk_mass > 0.0:
            self.fail(
                "skeleton",
                f"wing and tail links lighter than the bird, leaving the trunk a positive mass: "
                f"body.mass_kg ({mass:g} kg) - 2 x wing ({wing:g} kg) - tail ({tail:g} kg) = {trunk_mass:g} kg",
            )
        self.check_link_masses(mass, links)
        return SkeletonParams(trunk=TrunkParams(mass=trunk_mass, **trunk), gains=gains, **links)

    def check_link_masses(self, mass: float, links: Mapping[str, LinkParams]) -> None:
        """The wing and tail links against the body mass: a typo (a factor 10) fails, naming the field to look at.

        One wing's mass must lie within :data:`WING_MASS_BAND` of van den Berg
        & Rayner 1995's regression ``0.0706 M^1.098`` (its scatter among
        species: the rook 1.4x, the osprey 1.3x it), the tail within
        :data:`MAX_TAIL_FRACTION` of the body. When the wing is off, the field
        named is ``body.mass_kg`` if every wing link is off alike (the body
        mass is the odd number), else the wing link furthest from its share
        :data:`WING_MASS_SPLIT` of the regression's wing.
        """
        expected_wing = wing_mass_regression(mass)
        wing = sum(links[name].mass for name in WING_LINKS)
        lo, hi = WING_MASS_BAND
        ratio = wing / expected_wing
        if not lo <= ratio <= hi:
            offs = {name: math.log(links[name].mass / (share * expected_wing)) for name, share in WING_MASS_SPLIT.items()}
            alike = max(offs.values()) - min(offs.values()) < math.log(2.0)
            field = "body.mass_kg" if alike else f"skeleton.{max(offs, key=lambda n: abs(offs[n]))}.mass_kg"
            self.fail(
                field,
                f"one wing (upper_arm + forearm_1 + forearm_2 + hand = {wing:.4g} kg) within {lo:g}-{hi:g}x "
                f"van den Berg & Rayner 1995's 0.0706 M^1.098 = {expected_wing:.4g} kg for body.mass_kg = {mass:.4g} kg; "
                f"it is {ratio:.3g}x (a mass typo? the trunk takes the rest of the body mass)",
                links[field.split(".")[1]].mass if field != "body.mass_kg" else mass,
            )
        tail = sum(links[name].mass for name in TAIL_LINKS)
        if tail > MAX_TAIL_FRACTION * mass:
            heavier = max(TAIL_LINKS, key=lambda n: links[n].mass)
            self.fail(
                f"skeleton.{heavier}.mass_kg",
                f"the tail (tail_1 + tail_2 = {tail:.4g} kg) at most {MAX_TAIL_FRACTION:.0%} of body.mass_kg = {mass:.4g} kg "
                f"(the bundled birds' tails are 2 %; a mass typo?)",
                links[heavier].mass,
            )

    # -- feathers (§4) ---------------------------------------------------------------

    def feather_row(self, feathers: dict, name: str, time_step: float) -> FeatherRowParams:
        where = f"feathers.{name}"
        fields = FEATHER_ROW_SCHEMA[name]
        table = self.child(feathers, "feathers", name, fields, f"keys {', '.join(fields)}")
        values = {key: self.sourced(table, where, key) for key in fields}  # every field present first
        f = lambda key: f"{where}.{key}"  # noqa: E731
        positive = dict(lo=0.0, lo_open=True)
        tail = name == "rectrices"
        count = self.integer(f("count"), values["count"], f"number of {name}", 4 if tail else 2, MAX_FEATHERS_PER_ROW)
        if tail and count % 2:
            self.fail(f("count"), "an even number of rectrices (the tail is symmetric)", count)
        n = count // 2 if tail else count
        per = "per rectrix of the left half, central pair first" if tail else "per feather"
        size = dict(lo=0.0, hi=MAX_SIZE_M, lo_open=True)
        row = dict(
            name=name,
            count=count,
            lengths=self.numbers(f("lengths_m"), values["lengths_m"], n, f"shaft lengths (m) {per}", **size),
            widths=self.numbers(f("widths_m"), values["widths_m"], n, f"vane widths (m) {per}", **size),
            root_fraction=None,
            root_halfwidth=None,
            fan_folded=None,
            fan_spread=None,
            incidence_folded=None,
            incidence_spread=None,
            outer_vane_fraction=None,
            bend_stiffness=self.number(f("bend_stiffness_N_m_per_rad"), values["bend_stiffness_N_m_per_rad"], "bend stiffness k0 (N·m/rad)", **positive),
            bend_stiffening=math.radians(
                self.number(f("bend_stiffening_deg"), values["bend_stiffening_deg"], "bend stiffening angle theta_ref (deg)", lo=0.0, hi=180.0, lo_open=True)
            ),
        )
        min_tau = MIN_TIME_CONSTANT_STEPS * time_step
        tau_what = f"a time constant (s) of at least {MIN_TIME_CONSTANT_STEPS:g} time steps ({min_tau:g} s): it is integrated explicitly"
        row["bend_time_constant"] = self.number(f("bend_time_constant_s"), values["bend_time_constant_s"], tau_what, lo=min_tau, hi=10.0)
        if tail:
            row["root_halfwidth"] = self.number(f("root_halfwidth_m"), values["root_halfwidth_m"], "root half-width (m)", lo=0.0, hi=MAX_SIZE_M)
        else:
            row["root_fraction"] = self.pair(f("root_fraction"), values["root_fraction"], "root positions along the bone (fraction)", lo=0.0, hi=2.0)
            for key, what, limit in (
                ("fan_folded", "fan angle folded (deg)", 180.0),
                ("fan_spread", "fan angle spread (deg)", 180.0),
                ("incidence_folded", "incidence folded (deg)", 45.0),
                ("incidence_spread", "incidence spread (deg)", 45.0),
            ):
                lo, hi = self.pair(f(f"{key}_deg"), values[f"{key}_deg"], what, lo=-limit, hi=limit)
                row[key] = (math.radians(lo), math.radians(hi))
        if name == "primaries":
            row["outer_vane_fraction"] = self.number(
                f("outer_vane_fraction"), values["outer_vane_fraction"], "share of the vane on the outer side of the shaft", lo=0.0, hi=0.5, lo_open=True
            )
            row["twist_stiffness"] = self.number(
                f("twist_stiffness_N_m_per_rad"), values["twist_stiffness_N_m_per_rad"], "twist stiffness (N·m/rad)", **positive
            )
            row["twist_stiffening"] = math.radians(
                self.number(f("twist_stiffening_deg"), values["twist_stiffening_deg"], "twist stiffening angle (deg)", lo=0.0, hi=180.0, lo_open=True)
            )
            row["twist_time_constant"] = self.number(f("twist_time_constant_s"), values["twist_time_constant_s"], tau_what, lo=min_tau, hi=10.0)
        return FeatherRowParams(**row)

    def feathers(self, time_step: float) -> FeatherParams:
        content = f"segments_per_feather and sub-tables {', '.join(FEATHER_ROWS)}"
        feathers = self.child(self.data, "", "feathers", ("segments_per_feather", *FEATHER_ROWS), content)
        segments = self.integer(
            "feathers.segments_per_feather",
            self.sourced(feathers, "feathers", "segments_per_feather"),
            "vane segments per feather",
            1,
            MAX_SEGMENTS_PER_FEATHER,
        )
        rows = {name: self.feather_row(feathers, name, time_step) for name in FEATHER_ROWS}
        return FeatherParams(segments=segments, **rows)

    def extra_drag(self, span: float) -> ExtraDrag | None:
        table = self.subtable(self.data, "", "extra_drag", OPTIONAL_TABLES["extra_drag"], required=False)
        if table is None:
            return None

        def value(key, what, **bounds):
            return self.number(f"extra_drag.{key}", self.sourced(table, "extra_drag", key), what, **bounds)

        return ExtraDrag(
            span=span,
            induced_power_factor=value("induced_power_factor", "Pennycuick's induced power factor k (1.2; 0: no induced drag)", lo=0.0, hi=5.0),
            body_frontal_area=value("body_frontal_area_m2", "the body's frontal area S_b (m²)", lo=0.0, hi=1.0),
            body_drag_coefficient=value("body_drag_coefficient", "the body's drag coefficient C_Db (0.1; 0: no body drag)", lo=0.0, hi=2.0),
        )

    def bird(self) -> Bird:
        self.check_keys(self.data, (*TEXT_FIELDS, *SCHEMA, *OPTIONAL_TABLES, "skeleton", "feathers", *RESERVED_TABLES))
        name, species, description = (self.text(key) for key in TEXT_FIELDS)
        for key in RESERVED_TABLES:
            if key in self.data and not isinstance(self.data[key], dict):
                self.fail(key, f"a table [{key}] (reserved for a later version, ignored now)", self.data[key])
        for key in SCHEMA:  # all tables first: a missing table is reported as such
            self.table(key)

        time_step = self.scalar("simulation", "time_step_s", "time step (s)", lo=0.0, hi=MAX_TIME_STEP, lo_open=True)
        mass = self.scalar("body", "mass_kg", "mass (kg)", lo=0.0, lo_open=True)
        k1_range = self.gain_range("k1_N_m_per_rad", "k1 (N·m/rad)")
        k2_range = self.gain_range("k2_N_m_s_per_rad", "k2 (N·m·s/rad)")
        lift = self.curve("lift", LIFT_POINTS, "cl", -MAX_COEFFICIENT)
        drag = self.curve("drag", DRAG_POINTS, "cd", 0.0)  # drag never pushes forward
        weights = ObjectiveWeights(**{key: self.scalar("weights", key, f"weight {key}", lo=0.0) for key in SCHEMA["weights"]})
        reference = self.reference()
        return Bird(
            name=name,
            species=species,
            description=description,
            path=self.path,
            time_step=time_step,
            mass=mass,
            k1_range=k1_range,
            k2_range=k2_range,
            lift=lift,
            drag=drag,
            weights=weights,
            limits=self.limits(),
            reference=reference,
            skeleton=self.skeleton(mass, k1_range, k2_range),
            feathers=self.feathers(time_step),
            extra_drag=self.extra_drag(reference.span),
            sources=MappingProxyType(dict(self.sources)),
        )
