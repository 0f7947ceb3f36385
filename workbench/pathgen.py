"""Scenario files for any bird: cruise, takeoff, a departure from a perch, turns, descent, landing and the paper's full flight (§6, §7).

``make_path("kestrel.toml", "cruise", name="kestrel-cruise")`` returns the
text of a scenario file (``birds/paths/README.md`` gives the format) scaled to
the bird; :func:`write_path` writes it (``workbench new-path`` is the command
line of it). The paths are made as the shipped ones were: smooth heading,
flight-path-angle and speed profiles integrated in time, then sampled every
0.8-1.2 m. What is scaled per bird, and how:

* the speeds come from the bird file's ``reference.cruise_speed_m_per_s``;
* durations, the takeoff's acceleration and jump speed and the landing's
  touchdown speed are interpolated on a log-mass scale between the shipped
  sparrow's (25 g) and eagle's (3.7 kg) scenarios (clamped outside), e.g.
  cruise 1.1-1.35 s, takeoff acceleration 7.0-3.5 m/s²;
* a turn's radius is ``v² / (g tan bank)``, the coordinated turn at the
  bank (25 deg; the full flight's turn 30 deg);
* the full flight (takeoff, level-off, left turn, descent, landing) is
  scaled like the short ones; it ends on the ground (z = 0);
* a departure from a perch starts at the bird's gliding stall speed
  (:func:`workbench.feasibility.stall_speed`) in a shallow dive: the way a
  large bird leaves a height, which asks far less thrust than the jump
  takeoff.

Every number has a source, or says "Estimate:" and how it was chosen.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy

from workbench.birds import Bird, load_bird
from workbench.errors import ParameterError
from workbench.files import is_path
from workbench.path import FORMAT_VERSION, FlightPath

__all__ = ["KINDS", "make_path", "write_path", "path_profile"]

#: The kinds of scenario :func:`make_path` writes.
KINDS = ("cruise", "takeoff", "perch", "turn-left", "turn-right", "descent", "landing", "full")

GRAVITY = 9.81

#: The shipped scenarios' masses: the small (sparrow) and large (eagle) end of the interpolation, kg.
SMALL, LARGE = 0.025, 3.7

#: Integration step of the profiles (s).
STEP = 0.001


def _scale(mass: float, upper: float = LARGE) -> float:
    """0 at the sparrow's mass, 1 at ``upper`` (the eagle's), linear in log mass, clamped."""
    return min(1.0, max(0.0, math.log(mass / SMALL) / math.log(upper / SMALL)))


def _lerp(mass: float, small: float, large: float, upper: float = LARGE) -> float:
    return small + (large - small) * _scale(mass, upper)


def _smoothstep(x):
    x = numpy.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


class _Plan:
    """The per-bird numbers of the scenarios, each with its source."""

    def __init__(self, bird: Bird, bird_label: str):
        m = bird.mass
        self.bird, self.label = bird, bird_label
        self.v = float(bird.reference.cruise_speed)
        self.f = float(bird.reference.wingbeat_frequency)
        self.cruise_time = _lerp(m, 1.1, 1.35)
        self.turn_time = _lerp(m, 1.1, 1.4)
        self.pushover = _lerp(m, 0.8, 1.0)
        self.takeoff_time = _lerp(m, 1.1, 1.5)
        self.landing_time = _lerp(m, 1.2, 1.5)
        self.jump = _lerp(m, 1.8, 2.5, upper=0.5)
        self.touchdown = _lerp(m, 2.0, 2.5, upper=0.5)
        self.accel = 7.0 * (m / SMALL) ** (math.log(3.5 / 7.0) / math.log(LARGE / SMALL))
        self.accel = min(7.0, max(3.5, self.accel))
        self.interp = "interpolated on log mass between the shipped sparrow's (25 g) and eagle's (3.7 kg) scenarios"

    @property
    def speed_source(self) -> str:
        src = self.bird.sources.get("reference.cruise_speed_m_per_s", "")
        head = src.split(";")[0].split(" (")[0][:80]
        return f"bird file {Path(self.bird.path).name} [reference] cruise_speed_m_per_s ({head})"

    @property
    def jump_source(self) -> str:
        return (
            f"Estimate: the speed at the end of the leg thrust of a jump take-off, {self.jump:.2f} m/s: 1.8 m/s (25 g) to 2.5 m/s "
            f"(0.5 kg and up) as the shipped scenarios, on log mass; no measurement for this species used (in ground take-offs "
            f"the legs give most of the initial speed: Earls 2000, J Exp Biol, starling and quail)"
        )


def path_profile(kind: str, plan: _Plan):
    """``(times, heading rate (rad/s), flight-path angle (rad), speed (m/s), start z, description, path source, start speed, its source)``."""
    v = plan.v
    if kind == "cruise":
        T = plan.cruise_time
        t = numpy.arange(0.0, T + STEP / 2, STEP)
        desc = f"Straight level cruise at the bird's cruise airspeed, {v:.1f} m/s, for {T:.2f} s: steady flapping flight."
        src = f"Estimate: a straight level line at 10 m height, {T:.2f} s ({plan.interp}); speed from the {plan.speed_source}"
        return t, 0 * t, 0 * t, v + 0 * t, 10.0, desc, src, v, plan.speed_source
    if kind in ("turn-left", "turn-right"):
        T, bank = plan.turn_time, math.radians(25.0)
        radius = v * v / (GRAVITY * math.tan(bank))
        t = numpy.arange(0.0, T + STEP / 2, STEP)
        sign = 1.0 if kind == "turn-left" else -1.0
        rate = sign * (v / radius) * _smoothstep((t - 0.2) / 0.35)
        side = "left (toward +y)" if sign > 0 else "right (toward -y)"
        desc = (
            f"Level {kind.split('-')[1]} turn at cruise speed {v:.1f} m/s: after 0.2 s straight the path curves {side} into a horizontal "
            f"arc of radius {radius:.0f} m = v^2/(g tan 25 deg), a coordinated 25-degree bank, for {T:.2f} s in all. The bird has to "
            f"bank and beat asymmetrically (paper, section 7)."
        )
        src = (
            f"Estimate: bank 25 deg (radius v^2/(g tan 25 deg) = {radius:.1f} m), the turn rate rising by smoothstep over 0.35 s after "
            f"0.2 s straight, as the shipped scenarios; {T:.2f} s ({plan.interp}); speed from the {plan.speed_source}"
        )
        return t, rate, 0 * t, v + 0 * t, 10.0, desc, src, v, plan.speed_source
    if kind == "descent":
        Tp, dive = plan.pushover, math.radians(18.0)
        t = numpy.arange(0.0, Tp + 0.4 + STEP / 2, STEP)
        gamma = -dive * _smoothstep(t / Tp)
        desc = (
            f"Rapid descent: from level flight at {v:.1f} m/s the path pushes over into an 18-degree dive in {Tp:.2f} s and holds it "
            f"for 0.4 s, the desired speed staying at cruise: the bird must brake with its wings not to speed up."
        )
        src = f"Estimate: flight-path angle 0 -> -18 deg (smoothstep over {Tp:.2f} s, {plan.interp}), then -18 deg for 0.4 s; speed from the {plan.speed_source}"
        return t, 0 * t, gamma, v + 0 * t, 20.0, desc, src, v, plan.speed_source
    if kind == "takeoff":
        T, a, v0 = plan.takeoff_time, plan.accel, plan.jump
        t = numpy.arange(0.0, T + STEP / 2, STEP)
        speed = numpy.minimum(v0 + a * t, v)
        gamma = numpy.radians(20.0 - 10.0 * _smoothstep(t / T))
        desc = (
            f"Takeoff from a standing jump: the bird leaves the ground at {v0:.1f} m/s climbing at 20 degrees and accelerates at "
            f"{a:.1f} m/s^2 to {speed[-1]:.1f} m/s in {T:.1f} s, the climb flattening to 10 degrees. The first beats of a takeoff, "
            f"with the largest strokes and the strongest feather bending (paper, section 7)."
        )
        src = (
            f"Estimate: climb angle 20 -> 10 deg (smoothstep in time), constant acceleration {a:.1f} m/s^2 from the jump speed "
            f"(7.0 m/s^2 at 25 g to 3.5 m/s^2 at 3.7 kg as the shipped scenarios, a power law in mass: larger birds accelerate more "
            f"slowly), at most the cruise speed; {T:.2f} s ({plan.interp})"
        )
        return t, 0 * t, gamma, speed, 0.0, desc, src, v0, plan.jump_source
    if kind == "landing":
        T, vt = plan.landing_time, plan.touchdown
        t = numpy.arange(0.0, T + STEP / 2, STEP)
        speed = v + (vt - v) * t / T
        gamma = numpy.radians(-10.0 + 10.0 * _smoothstep(t / T))
        desc = (
            f"Landing approach: from cruise at {v:.1f} m/s the bird descends at 10 degrees, flattening out, and brakes at "
            f"{(v - vt) / T:.1f} m/s^2 to {vt:.1f} m/s at the ground (z = 0) in {T:.1f} s: drag of the spread wings and beats "
            f"against the motion (paper, section 7)."
        )
        src = (
            f"Estimate: flight-path angle -10 -> 0 deg (smoothstep), constant deceleration to a touchdown speed of {vt:.1f} m/s "
            f"(2.0 m/s at 25 g to 2.5 m/s at 0.5 kg and up, as the shipped scenarios); {T:.2f} s ({plan.interp}); speed at the "
            f"start from the {plan.speed_source}"
        )
        return t, 0 * t, gamma, speed, None, desc, src, v, plan.speed_source
    if kind == "perch":
        return _perch(plan)
    if kind == "full":
        return _full(plan)
    raise ParameterError("--kind", kind, f"one of {', '.join(KINDS)}")


def _perch(plan: _Plan):
    from workbench.feasibility import stall_speed

    m, v = plan.bird.mass, plan.v
    v0 = min(stall_speed(plan.bird), 0.9 * v)
    T = [_lerp(m, small, large) for small, large in ((0.8, 1.5), (1.5, 3.5), (1.1, 2.5))]  # dive, speed-up, level cruise
    starts = numpy.cumsum([0.0] + T)
    t = numpy.arange(0.0, starts[-1] + STEP / 2, STEP)
    dive = math.radians(10.0)
    gamma = -dive * (1.0 - _smoothstep(t / T[0]))
    a = (v - v0) / (T[0] + T[1])
    speed = numpy.minimum(v0 + a * t, v)
    desc = (
        f"Departure from a perch: the bird drops off at {v0:.1f} m/s, its gliding stall speed, in a 10-degree dive that levels "
        f"off in {T[0]:.1f} s, speeds up at {a:.2f} m/s^2 to its cruise speed {v:.1f} m/s by {starts[2]:.1f} s and cruises level "
        f"for {T[2]:.1f} s: a departure that asks little thrust, to see the bird's own wingbeat (issue 12)."
    )
    src = (
        f"Estimate: flight-path angle -10 -> 0 deg (smoothstep over {T[0]:.2f} s), constant acceleration from the stall speed to "
        f"cruise over {T[0] + T[1]:.2f} s, then {T[2]:.2f} s level (durations {plan.interp} as 0.8/1.5/1.1 s to 1.5/3.5/2.5 s); "
        f"speed from the {plan.speed_source}"
    )
    source = (
        f"the gliding stall speed sqrt(2 m g / (rho S c_l,max)) of the bird file's mass, wing area and lift curve "
        f"(workbench.feasibility.stall_speed), at most 0.9 of cruise"
    )
    return t, 0 * t, gamma, speed, 10.0, desc, src, v0, source


def _full(plan: _Plan):
    m, v = plan.bird.mass, plan.v
    T = [_lerp(m, small, large) for small, large in ((0.9, 1.8), (0.4, 0.7), (1.0, 1.7), (0.6, 1.0), (1.0, 1.6))]
    starts = numpy.cumsum([0.0] + T)
    t = numpy.arange(0.0, starts[-1] + STEP / 2, STEP)
    v0, a, vt = plan.jump, plan.accel, plan.touchdown
    bank = math.radians(30.0)
    radius = v * v / (GRAVITY * math.tan(bank))
    speed = numpy.empty_like(t)
    gamma = numpy.zeros_like(t)
    rate = numpy.zeros_like(t)
    s = [(t >= starts[i]) & (t < starts[i + 1] + (STEP if i == 4 else 0.0)) for i in range(5)]
    local = [t - starts[i] for i in range(5)]
    v1 = min(v, v0 + a * T[0])
    speed[s[0]] = numpy.minimum(v0 + a * local[0][s[0]], v)
    gamma[s[0]] = numpy.radians(20.0 - 12.0 * _smoothstep(local[0][s[0]] / T[0]))
    speed[s[1]] = v1 + (v - v1) * local[1][s[1]] / T[1]
    gamma[s[1]] = numpy.radians(8.0 - 8.0 * _smoothstep(local[1][s[1]] / T[1]))
    speed[s[2]] = v
    ramp = numpy.minimum(_smoothstep(local[2][s[2]] / 0.4), _smoothstep((T[2] - local[2][s[2]]) / 0.4))
    rate[s[2]] = (v / radius) * ramp
    speed[s[3]] = v
    gamma[s[3]] = -numpy.radians(15.0) * _smoothstep(local[3][s[3]] / T[3])
    speed[s[4]] = v + (vt - v) * local[4][s[4]] / T[4]
    gamma[s[4]] = numpy.radians(-15.0 + 15.0 * _smoothstep(local[4][s[4]] / T[4]))
    total = float(starts[-1])
    turned = math.degrees(float(numpy.sum(rate) * STEP))
    desc = (
        f"The paper's full flight (section 7), scaled to this bird: takeoff from a jump at {v0:.1f} m/s, climbing and accelerating "
        f"to {v1:.1f} m/s in {T[0]:.1f} s; leveling off at the cruise speed {v:.1f} m/s; a {turned:.0f}-degree left turn at a "
        f"30-degree bank; a rapid descent at 15 degrees; and a landing that brakes to {vt:.1f} m/s on the ground (z = 0), "
        f"{total:.1f} s in all."
    )
    src = (
        f"Estimate: segments takeoff {T[0]:.1f} s (climb 20 -> 8 deg, {a:.1f} m/s^2), level-off {T[1]:.1f} s, left turn {T[2]:.1f} s "
        f"(bank 30 deg, 0.4 s ramps), descent {T[3]:.1f} s (0 -> -15 deg), landing {T[4]:.1f} s (-15 -> 0 deg), as the shipped "
        f"full flights (Wu & Popovic 2003, section 7), durations {plan.interp}; speeds from the {plan.speed_source}"
    )
    return t, rate, gamma, speed, None, desc, src, v0, plan.jump_source


def _integrate(t, rate, gamma, speed, z0):
    """Positions (n, 3) of a point moving at ``speed`` along heading ``∫ rate`` and flight-path angle ``gamma``."""
    heading = numpy.concatenate([[0.0], numpy.cumsum(rate[:-1]) * STEP])
    velocity = numpy.stack([numpy.cos(gamma) * numpy.cos(heading), numpy.cos(gamma) * numpy.sin(heading), numpy.sin(gamma)], axis=1)
    velocity *= speed[:, None]
    steps = 0.5 * (velocity[1:] + velocity[:-1]) * STEP
    p = numpy.concatenate([numpy.zeros((1, 3)), numpy.cumsum(steps, axis=0)])
    p[:, 2] += z0 if z0 is not None else -p[-1, 2]  # None: end on the ground
    return p


def _sample(points, speeds, spacing):
    """Every ``spacing`` metres of arc length along the integrated curve, and its end."""
    arc = numpy.concatenate([[0.0], numpy.cumsum(numpy.linalg.norm(numpy.diff(points, axis=0), axis=1))])
    marks = numpy.arange(0.0, arc[-1], spacing)
    if arc[-1] - marks[-1] < 0.3 * spacing and len(marks) > 1:
        marks = marks[:-1]
    marks = numpy.append(marks, arc[-1])
    idx = numpy.searchsorted(arc, marks).clip(0, len(arc) - 1)
    return points[idx], speeds[idx]


def make_path(bird, kind: str, *, name: str | None = None) -> str:
    """The text of a scenario file of ``kind`` (one of :data:`KINDS`) for ``bird`` (a bundled name, a bird file path or a Bird).

    ``name`` is the scenario's name, which must be the file's name without
    ``.toml`` (default ``<bird>-<kind>``).
    """
    if kind not in KINDS:
        raise ParameterError("--kind", kind, f"one of {', '.join(KINDS)}")
    label = bird.path if isinstance(bird, Bird) else str(bird)
    bird = bird if isinstance(bird, Bird) else load_bird(bird)
    if not is_path(label):
        label = bird.name
    name = name or f"{bird.name}-{kind}"
    plan = _Plan(bird, label)
    t, rate, gamma, speed, z0, desc, src, start, start_source = path_profile(kind, plan)
    dense = _integrate(t, rate, gamma, speed, z0)
    spacing = min(1.2, max(0.8, 0.08 * plan.v))
    points, speeds = _sample(dense, speed, spacing)
    path = FlightPath(points, speeds, name)
    kappa = numpy.asarray(path.curvature(numpy.linspace(0.0, path.length, 400)), dtype=float)
    v_s = numpy.asarray(path.speed(numpy.linspace(0.0, path.length, 400)), dtype=float)
    accel = float(numpy.max(v_s**2 * kappa))
    time = path.travel_time()
    lines = [
        f"# Scenario file: {bird.name} {kind}, generated by workbench new-path (workbench.pathgen)",
        "#",
        "# HOW THIS FILE WORKS: birds/paths/README.md. Load it with",
        f"#   workbench.path.load_scenario(\"path/to/{name}.toml\")",
        "# * Every number has a source; a number not taken from one says \"Estimate:\".",
        "# * Generated from smooth heading, pitch and speed profiles (stated in path.source)",
        f"#   integrated in time, then sampled every ~{spacing:.1f} m.",
        f"#   Flight time at the desired speeds: {time:.2f} s ({time * plan.f:.1f} wingbeats at {plan.f:.3g} Hz);",
        f"#   length {path.length:.1f} m; largest path acceleration v^2 kappa {accel:.1f} m/s^2 ({accel / GRAVITY:.2f} g).",
        "",
        f"format_version = {FORMAT_VERSION}",
        f"name = {json.dumps(name)}",
        f"bird = {json.dumps(label)}",
        f"description = {json.dumps(desc, ensure_ascii=False)}",
        "",
        "[start]",
        "# Speed along the path's tangent at s = 0.",
        f"speed_m_per_s = {{ value = {start:.2f}, source = {json.dumps(start_source, ensure_ascii=False)} }}",
        "",
        "[path]",
        f"source = {json.dumps(src, ensure_ascii=False)}",
        "points_m = [",
        *(f"    [{x:.3f}, {y:.3f}, {z:.3f}]," for x, y, z in points),
        "]",
        "speeds_m_per_s = [",
        *("    " + ", ".join(f"{s:.2f}" for s in speeds[i : i + 10]) + "," for i in range(0, len(speeds), 10)),
        "]",
        "",
        "[wind]",
        "# Steady wind (m/s, world); gusts add to it.",
        "constant_m_per_s = [0.0, 0.0, 0.0]",
        'source = "Estimate: still air, so that the maneuver alone is seen"',
    ]
    return "\n".join(lines) + "\n"


def write_path(bird, kind: str, out, *, force: bool = False) -> Path:
    """Write :func:`make_path`'s scenario to ``out`` (its name is the file's stem); refuses to overwrite unless ``force``."""
    out = Path(out)
    if out.suffix != ".toml":
        raise ParameterError("--out", str(out), "a .toml file path")
    if out.exists() and not force:
        raise ParameterError("--out", str(out), "a file that does not exist yet (add --force to overwrite it)")
    text = make_path(bird, kind, name=out.stem)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out
