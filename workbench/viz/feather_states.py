"""The flight feathers held in a stream: their steady bend and twist, and what is measured on them (§4, §4.4).

* :func:`feather_steady_state` -- the steady state of the feathers' bend and
  twist laws with the bird held still in air at some speed and angle
  (:class:`SteadyFeathers`), from the model's own rates (:class:`FeatherStream`).
* :func:`feather_scene` -- one stream on both strokes (:class:`FeatherScene`):
  what the feather figures draw.
* :func:`section_plane`, :func:`primary_sections` -- a cut across the hand
  wing and the slots between neighbouring primaries (Figure 3).
* :func:`overlap_scale_curve` -- the overlap scales of §4.4 against the wing spread.
* :func:`feather_choices` and the helpers after it name one feather.

Nothing here draws; the figures are in :mod:`workbench.viz.feather_figures`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy

from workbench.errors import ParameterError
from workbench.viz.bird_pose import BirdModels, bird_models, finite_number, rest_angles
from workbench.wingbeat import CONTROLLED_DOFS

# --- feathers in a stream: the steady state of the §4 laws -----------------------------------


def stream_velocity(speed, angle_deg) -> numpy.ndarray:
    """World air velocity (m/s) of a stream at ``speed`` meeting the level bird at ``angle_deg``.

    ``speed * (-cos α, 0, sin α)``: the air comes from ahead and, for
    ``α > 0``, from below (what a wing feels on the downstroke), for
    ``α < 0`` from above (the upstroke).
    """
    speed = finite_number(speed, "speed")
    if speed < 0:
        raise ParameterError("speed", speed, "an air speed >= 0 m/s")
    angle_deg = finite_number(angle_deg, "angle_deg")
    if not -90.0 <= angle_deg <= 90.0:
        raise ParameterError("angle_deg", angle_deg, "a stream angle in [-90, 90] degrees")
    a = math.radians(angle_deg)
    return speed * numpy.array([-math.cos(a), 0.0, math.sin(a)])


def stream_pose(bird, spread=1.0) -> numpy.ndarray:
    """The tree ``q`` of a bird held in the stream: level trunk, the rest pose with both wings at ``spread``.

    ``spread`` in [0, 1] sets the elbow and wrist bend of both wings to
    ``q_lo + spread (q_hi - q_lo)`` (the linkage of §4.1 that lets u5 drive
    both): 1 is the fully spread wing, 0 fully folded. The feathers' fan
    follows (:func:`workbench.feathers.wing_spread`).
    """
    models = bird_models(bird)
    spread = finite_number(spread, "spread")
    if not 0.0 <= spread <= 1.0:
        raise ParameterError("spread", spread, "a wing spread in [0, 1] (0 folded, 1 spread)")
    sk = models.skeleton
    angles = rest_angles(models)
    for i, dof in enumerate(CONTROLLED_DOFS):
        if dof.startswith(("elbow_bend", "wrist_bend")):
            angles[i] = sk.q_lo[i] + spread * (sk.q_hi[i] - sk.q_lo[i])
    return numpy.asarray(sk.configuration(angles), dtype=float)


class SteadyFeathers(NamedTuple):
    """The feathers' steady state in a uniform stream, the bird held still (§4).

    Attributes
    ----------
    state : (n_states,)
        Bend and twist angles, rad, ordered as ``FeatherModel.state_names``.
    q : (21,)
        The pose (:func:`stream_pose`).
    tail_spread : float
        rad.
    wind : (3,)
        World air velocity, m/s.
    residual : float
        ``max |d(state)/dt|`` of the model's law at ``state``, rad/s.
    geometry : workbench.feathers.FeatherGeometry
        The bent feathers.
    """

    state: numpy.ndarray
    q: numpy.ndarray
    tail_spread: float
    wind: numpy.ndarray
    residual: float
    geometry: object


class FeatherStream:
    """Steady states of a bird's feather laws in a stream (§4), from the model's own rates.

    The bend and twist laws ``c θ̇ = τ(θ) - k (1 + (θ/θ_ref)²) θ`` (and the
    same for the primaries' twist ψ) are first order, so their steady state
    is ``rate(x) = 0`` with ``rate`` from :meth:`FeatherModel.wrenches`
    (the body held still: ``v = 0``). ``wrenches`` is traced once with
    CasADi symbols (an interpreted CasADi Function: the same numbers, fast
    to call, with the exact sparse Jacobian ``J``). The solver follows the
    law's own relaxation from the unloaded feathers, explicit Euler at the
    bird's time step as the simulator integrates it (100 steps per call),
    and lets Newton's method ``J Δx = -rate`` finish once the rates are
    small. Where the law has several equilibria (strong loads, small
    stream angles), this is the one that unloaded feathers settle to.
    """

    def __init__(self, models: BirdModels):
        import casadi as ca

        self.models = models
        fm, sk = models.feathers, models.skeleton
        q, ts, x, w = ca.SX.sym("q", sk.nq), ca.SX.sym("tail_spread"), ca.SX.sym("x", fm.n_states), ca.SX.sym("wind", 3)
        _, rate = fm.wrenches(q, ca.DM.zeros(sk.nv), ts, x, w)
        jac = ca.jacobian(rate, x)
        # The Jacobian's nonzeros as one dense column, and its pattern once: a cheap scipy CSC matrix per call.
        colind, row = jac.sparsity().get_ccs()
        self._pattern = (numpy.asarray(row), numpy.asarray(colind), jac.shape)
        self._rate_jac = ca.Function("feather_rate_jacobian", [q, ts, x, w], [rate, ca.vertcat(*jac.nonzeros())])
        self._rate = ca.Function("feather_rate", [q, ts, x, w], [rate])
        dt = models.bird.time_step
        step = ca.Function("feather_euler", [x, ca.vertcat(q, ts, w)], [x + dt * rate])
        self._explicit = step.mapaccum(self._CHUNK)
        self.n = fm.n_states

    _CHUNK = 100
    #: Steady when every rate is below this, rad/s (the angles then move by < 1e-8 rad per time constant).
    TOLERANCE = 1e-7
    #: Rates (rad/s) below which the relaxation hands over to Newton's method.
    NEWTON_FROM = 1e-4
    #: Chunks of explicit steps tried before giving up (each :attr:`_CHUNK` steps of the bird's time step).
    MAX_CHUNKS = 60

    def rate(self, q, tail_spread, x, wind) -> numpy.ndarray:
        """``d(state)/dt`` of the feather laws, rad/s (the model's numbers, via the traced function)."""
        return numpy.asarray(self._rate(q, tail_spread, x, wind)).ravel()

    def _jacobian(self, nonzeros):
        import scipy.sparse as sparse

        row, colind, shape = self._pattern
        return sparse.csc_matrix((numpy.asarray(nonzeros).ravel(), row, colind), shape=shape)

    def _evaluate(self, q, tail_spread, x, wind):
        r, nz = self._rate_jac(q, tail_spread, x, wind)
        return numpy.asarray(r).ravel(), self._jacobian(nz)

    def solve(self, q, tail_spread, wind, x0=None):
        """``(state, residual)``: the steady state the law relaxes to from the unloaded feathers (or from ``x0``).

        ``x0``, a nearby steady state (the app's previous one), is continued
        from with Newton's method; on failure the solve starts over.

        Raises
        ------
        ParameterError
            If the feathers do not settle (no stable steady state found).
        """
        q, wind = numpy.asarray(q, dtype=float), numpy.asarray(wind, dtype=float)
        tail_spread = float(tail_spread)
        if x0 is not None:
            found = self._newton(q, tail_spread, wind, numpy.asarray(x0, dtype=float), iterations=6)
            if found is not None:
                return found
        return self._relax(q, tail_spread, wind)

    def _newton(self, q, tail_spread, wind, x, iterations):
        """Newton's method from ``x``: ``(state, residual)``, or None if it does not converge monotonically."""
        import scipy.sparse.linalg as linalg

        previous = math.inf
        for _ in range(iterations + 1):
            r, J = self._evaluate(q, tail_spread, x, wind)
            residual = float(numpy.abs(r).max())
            if residual < self.TOLERANCE:
                return x, residual
            if not residual < previous:
                return None
            previous = residual
            x = x - linalg.spsolve(J, r)
        return None

    def _relax(self, q, tail_spread, wind):
        """Explicit Euler of the law at the bird's time step from unloaded feathers (the simulator's path), then Newton.

        Newton takes over only once every rate is below :attr:`NEWTON_FROM`:
        that close, the state is in the basin of the equilibrium the
        relaxation is heading for, and Newton ends there.
        """
        p = numpy.concatenate([q, [tail_spread], wind])
        x = numpy.zeros(self.n)
        for _ in range(self.MAX_CHUNKS):
            x = numpy.asarray(self._explicit(x, p))[:, -1]
            r = self.rate(q, tail_spread, x, wind)
            if not numpy.all(numpy.isfinite(r)):
                break
            if numpy.abs(r).max() < self.NEWTON_FROM:
                found = self._newton(q, tail_spread, wind, x, iterations=12)
                if found is not None:
                    return found  # else relax further
        raise ParameterError(
            "speed", float(numpy.linalg.norm(wind)),
            "a stream in which the feathers settle: the bend and twist laws found no stable steady state "
            "(an aeroelastic divergence of the model at this load); lower the speed or change the angle",
        )


_STREAMS: dict = {}


def feather_stream(bird="eagle") -> FeatherStream:
    """The :class:`FeatherStream` of a bird, built once (tracing takes about a second)."""
    models = bird_models(bird)
    key = id(models)
    if key not in _STREAMS:
        if len(_STREAMS) >= 8:
            _STREAMS.pop(next(iter(_STREAMS)))
        _STREAMS[key] = (models, FeatherStream(models))  # keeps models alive, so the id stays unique
    return _STREAMS[key][1]


def feather_steady_state(bird="eagle", speed=None, angle_deg=10.0, spread=1.0, start=None) -> SteadyFeathers:
    """The feathers' steady bend and twist with the bird held still in a stream (§4).

    Parameters
    ----------
    bird : str, path, Bird or BirdModels
    speed : float, optional
        Air speed, m/s; the bird's cruise speed (``reference.cruise_speed``) by default.
    angle_deg : float
        Stream angle, degrees: > 0 air from below (a downstroke), < 0 from above (an upstroke).
    spread : float
        Wing spread in [0, 1] (:func:`stream_pose`).
    start : SteadyFeathers, optional
        A steady state at nearby conditions to continue from (what a slider
        sweep does: the feathers follow the stream quasi-statically); by
        default the feathers start unloaded.

    Returns
    -------
    SteadyFeathers
        Its ``residual`` (the largest rate of the law there) is below
        :attr:`FeatherStream.TOLERANCE`.
    """
    models = bird_models(bird)
    speed = models.bird.reference.cruise_speed if speed is None else speed
    wind = stream_velocity(speed, angle_deg)
    q = stream_pose(models, spread)
    tail_spread = float(rest_angles(models)[CONTROLLED_DOFS.index("tail_spread")])
    x0 = None if start is None else start.state
    x, residual = feather_stream(models).solve(q, tail_spread, wind, x0)
    geometry = models.feathers.geometry(q, tail_spread, x)
    return SteadyFeathers(x, q, tail_spread, wind, residual, geometry)


# --- naming one feather ------------------------------------------------------------------------

_ROW_OF_LABEL = {"primary": "primaries", "secondary": "secondaries", "rectrix": "rectrices"}


def feather_choices(bird="eagle") -> list:
    """``(label, name)`` pairs of the left wing's primaries and secondaries and the left tail half's rectrices."""
    models = bird_models(bird)
    out = []
    for label, row in _ROW_OF_LABEL.items():
        n = models.feathers.feather_count[row] // (2 if row == "rectrices" else 1)
        for i in range(1, n + 1):
            note = {("primary", n): " (outermost)", ("primary", 1): " (at the wrist)", ("secondary", 1): " (at the wrist)",
                    ("rectrix", 1): " (central)", ("rectrix", n): " (outer)"}.get((label, i), "")
            out.append((f"{label} {i}{note}", f"{label}_{i}"))
    return out


def default_feather(models) -> str:
    """The primary the feather app starts with: the 7th (a long one of the hand wing), or the last."""
    return f"primary_{min(7, models.feathers.feather_count['primaries'])}"


def locate_feather(models, feather):
    """``(group name, row, index)`` of a feather named ``"primary_10"`` (left side; 1-based)."""
    names = [name for _, name in feather_choices(models)]
    if feather not in names:
        raise ParameterError("feather", feather, f"one of {names[0]!r} ... (see feather_choices), left wing or tail half")
    label, number = feather.rsplit("_", 1)
    row = _ROW_OF_LABEL[label]
    return f"{row}_left", row, int(number) - 1


def feather_angles(models, x, feather):
    """Bend angles (K,) and twist (or None) of one feather in state ``x``, rad."""
    fm = models.feathers
    K = fm.segments
    bends = numpy.array([x[fm.state_names.index(f"{feather}_left.bend_{j + 1}")] for j in range(K)])
    twist_name = f"{feather}_left.twist"
    twist = x[fm.state_names.index(twist_name)] if twist_name in fm.state_names else None
    return bends, twist


def feather_length(models, feather) -> float:
    """The length (m) of a feather named as in :func:`feather_choices`, from the bird file."""
    _, row, i = locate_feather(models, feather)
    return models.bird.feathers.row(row).lengths[i]


def primary_width(models, index) -> float:
    """The width (m) of primary ``index`` (0-based, from the wrist), from the bird file."""
    return models.bird.feathers.row("primaries").widths[index]


def cruise_speed(models) -> float:
    """The bird's cruise speed (m/s, ``reference.cruise_speed``): the feather figures' default air speed."""
    return float(models.bird.reference.cruise_speed)


def side_frame(geometry, group, i):
    """Root, unit shaft and unit dorsal normal of feather ``i`` of a left group, from its first segment."""
    c = geometry.corners[group][i, 0]  # root-outer, tip-outer, tip-inner, root-inner
    root = geometry.shafts[group][i, 0]
    e = geometry.shafts[group][i, -1] - root
    e = e / numpy.linalg.norm(e)
    n = numpy.cross(c[0] - c[3], c[1] - c[0])
    n = n - (n @ e) * e
    return root, e, n / numpy.linalg.norm(n)


# --- Figure 3: the cut across the hand wing ------------------------------------------------------


class SectionPlane(NamedTuple):
    """A plane across the hand wing: through the middle of one primary, normal to its shaft (world, m).

    ``u`` points to the primary's outer (leading) vane, ``v`` along its
    dorsal normal; ``(u, v)`` are the section's drawing axes.
    """

    origin: numpy.ndarray
    normal: numpy.ndarray
    u: numpy.ndarray
    v: numpy.ndarray
    feather: int


def section_plane(geometry, feather_index, group="primaries_left") -> SectionPlane:
    """The :class:`SectionPlane` through the middle segment of feather ``feather_index`` (0-based) of ``group``."""
    corners = geometry.corners[group]
    if not 0 <= feather_index < corners.shape[0]:
        raise ParameterError("feather_index", feather_index, f"a feather of {group}, 0..{corners.shape[0] - 1}")
    c = corners[feather_index, corners.shape[1] // 2]
    e = (c[1] + c[2]) - (c[0] + c[3])
    e = e / numpy.linalg.norm(e)
    u = c[0] - c[3]
    u = u - (u @ e) * e
    u = u / numpy.linalg.norm(u)
    return SectionPlane(c.mean(axis=0), e, u, numpy.cross(u, e), feather_index)


def primary_sections(geometry, plane: SectionPlane, group="primaries_left"):
    """Where the plane cuts each feather's vane, and the slots between neighbours (Figure 3).

    Each vane segment is a flat quad; a feather's section is the chord
    where the plane crosses the first segment it cuts, in the plane's
    ``(u, v)`` coordinates. A slot is the narrowest gap between the sections
    of two neighbouring feathers: 0 where their vanes overlap in one plane
    (closed), > 0 where air can pass between them.

    Returns
    -------
    sections : dict of int -> (2, 2) array
        Feather index -> chord endpoints ``(u, v)``, m, for the feathers the plane cuts.
    slots : dict of (int, int) -> float
        Neighbouring pairs (both cut) -> slot width, m.
    """
    corners = geometry.corners[group]
    basis = numpy.stack([plane.u, plane.v], axis=1)
    sections = {}
    for i in range(corners.shape[0]):
        for quad in corners[i]:
            d = (quad - plane.origin) @ plane.normal
            points = []
            for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
                if (d[a] < 0.0) != (d[b] < 0.0):
                    points.append(quad[a] + d[a] / (d[a] - d[b]) * (quad[b] - quad[a]))
            if len(points) == 2:
                sections[i] = (numpy.array(points) - plane.origin) @ basis
                break
    slots = {(i, i + 1): segment_distance(sections[i], sections[i + 1]) for i in sections if i + 1 in sections}
    return sections, slots


def segment_distance(a, b) -> float:
    """Shortest distance between 2D segments ``a`` and ``b`` ((2, 2) each); 0 if they cross."""
    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    d1, d2 = cross(b[0], b[1], a[0]), cross(b[0], b[1], a[1])
    d3, d4 = cross(a[0], a[1], b[0]), cross(a[0], a[1], b[1])
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0

    def point_segment(p, s):
        t = numpy.clip((p - s[0]) @ (s[1] - s[0]) / max((s[1] - s[0]) @ (s[1] - s[0]), 1e-300), 0.0, 1.0)
        return float(numpy.linalg.norm(p - (s[0] + t * (s[1] - s[0]))))

    return min(point_segment(a[0], b), point_segment(a[1], b), point_segment(b[0], a), point_segment(b[1], a))


def shaft_points(geometry, plane, group="primaries_left"):
    """Where each shaft crosses the plane, (u, v) in m, for the feathers it crosses."""
    basis = numpy.stack([plane.u, plane.v], axis=1)
    out = {}
    for i, shaft in enumerate(geometry.shafts[group]):
        d = (shaft - plane.origin) @ plane.normal
        for k in range(len(d) - 1):
            if (d[k] < 0.0) != (d[k + 1] < 0.0):
                p = shaft[k] + d[k] / (d[k] - d[k + 1]) * (shaft[k + 1] - shaft[k])
                out[i] = (p - plane.origin) @ basis
                break
    return out


# --- Figure 7: the overlap scales ------------------------------------------------------------------


def overlap_scale_curve(bird="eagle", spreads=None):
    """``(spreads, s_p, s_s)``: the left wing's overlap scales (§4.4) of the unloaded feathers against the spread.

    Straight from :meth:`FeatherModel.geometry` at :func:`stream_pose` for each spread.
    """
    models = bird_models(bird)
    spreads = numpy.linspace(0.0, 1.0, 21) if spreads is None else numpy.asarray(spreads, dtype=float)
    fm = models.feathers
    tail_spread = float(rest_angles(models)[CONTROLLED_DOFS.index("tail_spread")])
    s_p, s_s = [], []
    for s in spreads:
        g = fm.geometry(stream_pose(models, float(s)), tail_spread, fm.initial_state())
        s_p.append(g.scales["primaries_left"])
        s_s.append(g.scales["secondaries_left"])
    return spreads, numpy.array(s_p), numpy.array(s_s)


# --- one stream on both strokes: what the feather figures draw ------------------------------------


class FeatherScene(NamedTuple):
    """One stream on both strokes: what the feather figures draw.

    ``rest`` is the unloaded geometry at the spread, ``down`` and ``up`` the
    steady states with the air from below (``+angle_deg``) and from above
    (``-angle_deg``), ``plane`` the cut across the hand wing.
    """

    models: BirdModels
    speed: float
    angle_deg: float
    spread: float
    rest: object
    down: SteadyFeathers
    up: SteadyFeathers
    plane: SectionPlane


def cut_primary_index(models, feather):
    """The primary the section cuts across: the chosen one if it is a primary, else the fourth from the tip."""
    n = models.feathers.feather_count["primaries"]
    if feather is not None and feather.startswith("primary_"):
        return int(feather.rsplit("_", 1)[1]) - 1
    return max(0, n - 4)


def feather_scene(bird="eagle", speed=None, angle_deg=10.0, spread=1.0, feather="primary_7", previous=None) -> FeatherScene:
    """Steady feathers on a downstroke (air from below at ``|angle_deg|``) and an upstroke (from above), §4.

    Parameters as :func:`feather_steady_state`; ``angle_deg`` is the
    stream angle's size, in [0, 90]. ``feather`` (``"primary_7"``...)
    chooses the primary the hand wing is cut across. ``previous``, a
    scene of the same bird at nearby conditions, is continued from
    (``start`` of :func:`feather_steady_state`).
    """
    models = bird_models(bird)
    angle_deg = finite_number(angle_deg, "angle_deg")
    if not 0.0 <= angle_deg <= 90.0:
        raise ParameterError("angle_deg", angle_deg, "the stream angle's size in [0, 90] degrees (the sign is the stroke's)")
    speed = cruise_speed(models) if speed is None else speed
    if feather is not None:
        locate_feather(models, feather)
    same = previous is not None and previous.models is models
    down = feather_steady_state(models, speed, angle_deg, spread, start=previous.down if same else None)
    up = feather_steady_state(models, speed, -angle_deg, spread, start=previous.up if same else None)
    fm = models.feathers
    rest = previous.rest if same and previous.spread == float(spread) else fm.geometry(down.q, down.tail_spread, fm.initial_state())
    plane = section_plane(rest, cut_primary_index(models, feather))
    return FeatherScene(models, float(speed), angle_deg, float(spread), rest, down, up, plane)


def section_views(scene: FeatherScene) -> list:
    """Per stroke: the sections at rest and loaded, each relative to where the cut feather's own shaft crosses the plane.

    The whole hand wing bends up (or down) by centimetres; measured from the
    cut feather's shaft, what is left is how the neighbours sit against it:
    their twist and their bend relative to it.
    """
    def relative(geometry):
        sections, slots = primary_sections(geometry, scene.plane)
        shafts = shaft_points(geometry, scene.plane)
        origin = shafts.get(scene.plane.feather, numpy.zeros(2))
        return ({i: s - origin for i, s in sections.items()}, slots, {i: p - origin for i, p in shafts.items()})

    rest_sections, rest_slots, _ = relative(scene.rest)
    out = []
    for steady in (scene.down, scene.up):
        sections, slots, shafts = relative(steady.geometry)
        out.append((rest_sections, rest_slots, sections, slots, shafts))
    return out
