"""Write the committed typical-mistake submissions from the student notebooks.

Each submission is the student notebook of its assignment (as ``otter
assign`` makes it) with every answer cell filled in: the correct answer,
except for one plausible mistake. Three more per assignment are broken on
purpose: one raises, one loops forever, one is not valid notebook JSON.
``expected.toml`` beside this file holds the score each one must get;
``tests/test_assignments.py`` grades them all.

After changing a master notebook, rebuild and rewrite them::

    python lessons/assignments/submissions/make_submissions.py
    python lessons/assignments/submissions/make_submissions.py 05-objective-terms   # that one only

(then check the scores in ``expected.toml`` with ``python -m pytest tests/test_assignments.py``).
"""

from __future__ import annotations

import argparse
import copy
import pathlib
import re
import sys
import tempfile
from textwrap import dedent

HERE = pathlib.Path(__file__).resolve().parent


def _code(source: str) -> str:
    return dedent(source).strip("\n")


# --- 01: composite functions and the phase transform -------------------------------------

G1 = _code("""
def g1(ud, uu, phi):
    return (uu - ud) * (1 + np.cos(phi)) / 2 + ud
""")
G2 = _code("""
def g2(ud, uu, phi):
    phi = np.mod(phi, 2 * np.pi)
    upstroke = (uu - ud) * (1 - np.cos(2 * phi)) / 2 + ud
    return np.where(phi < np.pi, ud, upstroke)
""")
H = _code("""
def phase_transform(phi, u):
    a = 2 * np.pi * u
    b = 2 * np.pi - a
    s = lambda x: x * x * (3 - 2 * x)
    w = np.where(phi < a, s(phi / a), 1 - s((phi - a) / b))
    return phi + (np.pi - a) * w
""")
A1 = dict(g1=G1, g2=G2, phase_transform=H)

# --- 02: aerodynamics of one vane segment -------------------------------------------------------

AOA = _code("""
def angle_of_attack(v_air, n):
    v_air = np.asarray(v_air, dtype=float)
    n_hat = np.asarray(n, dtype=float) / np.linalg.norm(n)
    v_normal = v_air @ n_hat
    v_tangential = v_air - v_normal * n_hat
    return np.arctan2(v_normal, np.linalg.norm(v_tangential))
""")
DIRECTIONS = _code("""
def lift_drag_directions(v_air, n):
    v_air = np.asarray(v_air, dtype=float)
    d = v_air / np.linalg.norm(v_air)
    side = np.cross(d, n)
    return np.cross(side / np.linalg.norm(side), d), d
""")
FORCES = _code("""
def segment_forces(v_air, n, area, scale, rho, cl, cd):
    speed2 = float(np.dot(v_air, v_air))
    if speed2 == 0.0:
        return np.zeros(3), np.zeros(3)
    theta = angle_of_attack(v_air, n)
    l, d = lift_drag_directions(v_air, n)
    dynamic = 0.5 * rho * speed2 * scale * area   # newtons
    return dynamic * cl(theta) * l, dynamic * cd(theta) * d
""")
A2 = dict(angle_of_attack=AOA, lift_drag_directions=DIRECTIONS, segment_forces=FORCES)

# --- 03: coefficient curves ----------------------------------------------------------------------

SLOPES = _code("""
def pchip_slopes(x, y):
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    h = np.diff(x)
    delta = np.diff(y) / h
    m = np.zeros_like(x)
    for k in range(1, len(x) - 1):
        if np.sign(delta[k - 1]) == np.sign(delta[k]) and delta[k] != 0:
            w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
            m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
    m[0] = end_slope(h[0], h[1], delta[0], delta[1])
    m[-1] = end_slope(h[-1], h[-2], delta[-1], delta[-2])
    return m
""")
CURVE = _code("""
def coefficient_curve(points, theta):
    x = np.radians([a for a, _ in points])
    y = np.array([c for _, c in points], dtype=float)
    m = pchip_slopes(x, y)
    theta = np.clip(theta, x[0], x[-1])
    k = np.clip(np.searchsorted(x, theta, side="right") - 1, 0, len(x) - 2)
    h = x[k + 1] - x[k]
    t = (theta - x[k]) / h
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * y[k] + h10 * h * m[k] + h01 * y[k + 1] + h11 * h * m[k + 1]
""")
OVERSHOOT = _code("""
def overshoot(curve, points):
    worst = 0.0
    for (a0, c0), (a1, c1) in zip(points, points[1:]):
        values = curve(np.linspace(np.radians(a0), np.radians(a1), 1001))
        worst = max(worst, np.max(min(c0, c1) - values), np.max(values - max(c0, c1)))
    return worst
""")
A3 = dict(pchip_slopes=SLOPES, coefficient_curve=CURVE, overshoot=OVERSHOOT)


#: assignment -> submission name -> the answer cells that differ from the correct ones.
SUBMISSIONS: dict[str, tuple[dict, dict[str, dict[str, str]]]] = {
    "01-composite-functions": (A1, {
        "g1-swapped": {"g1": _code("""
            def g1(ud, uu, phi):
                # top of the stroke at phi = 0
                return (ud - uu) * (1 + np.cos(phi)) / 2 + uu
            """)},
        "g2-cos-phi": {"g2": _code("""
            def g2(ud, uu, phi):
                phi = np.mod(phi, 2 * np.pi)
                upstroke = (uu - ud) * (1 - np.cos(phi)) / 2 + ud
                return np.where(phi < np.pi, ud, upstroke)
            """)},
        "g2-no-hold": {"g2": _code("""
            def g2(ud, uu, phi):
                return (uu - ud) * (1 - np.cos(2 * phi)) / 2 + ud
            """)},
        "h-piecewise-linear": {"phase_transform": _code("""
            def phase_transform(phi, u):
                # straight lines through (0, 0), (2 pi u, pi) and (2 pi, 2 pi)
                a = 2 * np.pi * u
                return np.where(phi < a, phi * np.pi / a, np.pi + (phi - a) * np.pi / (2 * np.pi - a))
            """)},
        "h-sign-slip": {"phase_transform": H.replace(
            "    return phi + (np.pi - a) * w",
            "    return phi - (np.pi - a) * w   # the bump taken away",
        )},
        "h-knot-at-u": {"phase_transform": H.replace(
            "    a = 2 * np.pi * u\n",
            "    a = u   # the end of the downstroke\n",
        )},
        "raises": {
            "g2": _code("""
            def g2(ud, uu, phi):
                phi = np.mod(phi, 2 * math.pi)   # math was never imported
                upstroke = (uu - ud) * (1 - np.cos(2 * phi)) / 2 + ud
                return np.where(phi < np.pi, ud, upstroke)
            """),
            "phase_transform": "print(\"h at the knot:\", phase_transform(2 * np.pi * 0.6, 0.6))   # called before it is defined\n\n" + H,
        },
        "loops-forever": {"g2": _code("""
            def g2(ud, uu, phi):
                phi = np.asarray(phi, dtype=float)
                while np.any(phi >= 2 * np.pi):
                    phi - 2 * np.pi          # meant phi = phi - 2 * np.pi: loops forever once phi >= 2 pi
                upstroke = (uu - ud) * (1 - np.cos(2 * phi)) / 2 + ud
                return np.where(phi < np.pi, ud, upstroke)
            """)},
    }),
    "02-vane-segment-aerodynamics": (A2, {
        "aoa-degrees": {"angle_of_attack": _code("""
            def angle_of_attack(v_air, n):
                n_hat = np.asarray(n, dtype=float) / np.linalg.norm(n)
                v_normal = np.dot(v_air, n_hat)
                v_tangential = np.linalg.norm(v_air - v_normal * n_hat)
                return np.degrees(np.arctan2(v_normal, v_tangential))
            """)},
        "lift-sign-flipped": {"lift_drag_directions": _code("""
            def lift_drag_directions(v_air, n):
                v_air = np.asarray(v_air, dtype=float)
                d = v_air / np.linalg.norm(v_air)
                side = np.cross(d, n)
                return np.cross(d, side / np.linalg.norm(side)), d
            """)},
        "forces-no-half": {"segment_forces": _code("""
            def segment_forces(v_air, n, area, scale, rho, cl, cd):
                speed2 = float(np.dot(v_air, v_air))
                if speed2 == 0.0:
                    return np.zeros(3), np.zeros(3)
                theta = angle_of_attack(v_air, n)
                l, d = lift_drag_directions(v_air, n)
                dynamic = rho * speed2 * scale * area
                return dynamic * cl(theta) * l, dynamic * cd(theta) * d
            """)},
        "cl-degrees": {"segment_forces": _code("""
            def segment_forces(v_air, n, area, scale, rho, cl, cd):
                speed2 = float(np.dot(v_air, v_air))
                if speed2 == 0.0:
                    return np.zeros(3), np.zeros(3)
                theta = np.degrees(angle_of_attack(v_air, n))   # Table 2 is in degrees
                l, d = lift_drag_directions(v_air, n)
                dynamic = 0.5 * rho * speed2 * scale * area
                return dynamic * cl(theta) * l, dynamic * cd(theta) * d
            """)},
        "raises": {
            "angle_of_attack": _code("""
            import math

            def angle_of_attack(v_air, n):
                n_hat = np.asarray(n, dtype=float) / np.linalg.norm(n)
                v_normal = np.dot(v_air, n_hat)
                v_tangential = v_air - v_normal * n_hat        # a vector: its norm is missing
                return math.atan2(v_normal, v_tangential)
            """),
            "segment_forces": FORCES + "\n\nprint(segment_forces(v, n, 1e-4, 1.0, AIR_DENSITY, cl, cd))   # v and n are not defined here",
        },
        "loops-forever": {"lift_drag_directions": _code("""
            # where is the lift coefficient largest?
            theta, best = -np.pi / 2, -np.pi / 2
            while theta < np.pi / 2:
                if cl(theta) > cl(best):
                    best = theta
                # forgot: theta += 0.01

            """) + "\n\n" + DIRECTIONS},
    }),
    "03-coefficient-curves": (A3, {
        "slopes-arithmetic-mean": {"pchip_slopes": _code("""
            def pchip_slopes(x, y):
                x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
                h = np.diff(x)
                delta = np.diff(y) / h
                m = np.zeros_like(x)
                m[1:-1] = (delta[:-1] + delta[1:]) / 2     # the average of the neighbouring secants
                m[0] = end_slope(h[0], h[1], delta[0], delta[1])
                m[-1] = end_slope(h[-1], h[-2], delta[-1], delta[-2])
                return m
            """)},
        "curve-degrees": {"coefficient_curve": CURVE.replace("x = np.radians([a for a, _ in points])", "x = np.array([a for a, _ in points], dtype=float)")},
        "curve-no-clamp": {"coefficient_curve": CURVE.replace("    theta = np.clip(theta, x[0], x[-1])\n", "")},
        "overshoot-global-band": {"overshoot": _code("""
            def overshoot(curve, points):
                lo, hi = min(c for _, c in points), max(c for _, c in points)
                theta = np.linspace(np.radians(points[0][0]), np.radians(points[-1][0]), 5001)
                values = curve(theta)
                return max(0.0, np.max(lo - values), np.max(values - hi))
            """)},
        "raises": {"coefficient_curve": CURVE.replace(
            "    k = np.clip(np.searchsorted(x, theta, side=\"right\") - 1, 0, len(x) - 2)\n",
            "    k = np.searchsorted(x, theta, side=\"right\") - 1   # IndexError below at the last point\n",
        )},
        "loops-forever": {"pchip_slopes": _code("""
            def pchip_slopes(x, y):
                x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
                h = np.diff(x)
                delta = np.diff(y) / h
                m = np.zeros_like(x)
                k = 1
                while k < len(x) - 1:
                    if delta[k - 1] * delta[k] > 0:
                        w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
                        m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
                    # forgot: k += 1
                m[0] = end_slope(h[0], h[1], delta[0], delta[1])
                m[-1] = end_slope(h[-1], h[-2], delta[-1], delta[-2])
                return m
            """)},
    }),
}

#: assignment -> how its not-valid-JSON submission is broken (a copy of its "raises" notebook's text).
INVALID_JSON = {
    "01-composite-functions": "cut in half (an upload that stopped)",
    "02-vane-segment-aerodynamics": "a git merge conflict",
    "03-coefficient-curves": "empty (a save that failed)",
}

# --- 04: PD control of a joint and the bending of a feather -------------------------------------

PD = _code("""
def pd_torques(q, qdot, q_star, qdot_star, k1, k2):
    return k1 * (np.asarray(q_star) - q) + k2 * (np.asarray(qdot_star) - qdot)
""")
MODE = _code("""
def pd_mode(inertia, k1, k2):
    return np.sqrt(k1 / inertia), k2 / (2 * np.sqrt(k1 * inertia))
""")
STEP = _code("""
def largest_stable_step(inertia, k1, k2, integrator):
    omega, zeta = pd_mode(inertia, k1, k2)
    if integrator == "explicit_euler":
        if zeta < 1:
            return 2 * zeta / omega                     # |1 + lambda dt| = 1 for the complex roots
        return 2 / (omega * (zeta + np.sqrt(zeta**2 - 1)))   # the faster real root
    return 2 * (np.sqrt(1 + zeta**2) - zeta) / omega   # tr A = -(1 + det A)
""")
RATE = _code("""
def bend_rate(theta, tau, k, c, theta_ref):
    return (tau - k * (1 + (theta / theta_ref) ** 2) * theta) / c
""")
STEADY = _code("""
def steady_bend(tau, k, theta_ref):
    roots = np.roots([k / theta_ref**2, 0, k, -tau])
    return float(roots[np.argmin(abs(roots.imag))].real)
""")
LIMIT = _code("""
def bend_step_limit(theta, k, c, theta_ref):
    k_eff = k * (1 + 3 * (theta / theta_ref) ** 2)   # d/dtheta of k (1 + (theta/theta_ref)^2) theta
    return 2 * c / k_eff
""")
A4 = dict(pd_torques=PD, pd_mode=MODE, largest_stable_step=STEP, bend_rate=RATE, steady_bend=STEADY, bend_step_limit=LIMIT)

SUBMISSIONS["04-pd-control-and-feather-bending"] = (A4, {
    "pd-sign-flipped": {"pd_torques": _code("""
        def pd_torques(q, qdot, q_star, qdot_star, k1, k2):
            # the error is how far the joint is from its target
            return k1 * (q - np.asarray(q_star)) + k2 * (qdot - np.asarray(qdot_star))
        """)},
    "pd-gains-swapped": {"pd_torques": _code("""
        def pd_torques(q, qdot, q_star, qdot_star, k1, k2):
            return k2 * (np.asarray(q_star) - q) + k1 * (np.asarray(qdot_star) - qdot)
        """)},
    "step-undamped-bound": {"largest_stable_step": STEP.replace(
        "    return 2 * (np.sqrt(1 + zeta**2) - zeta) / omega   # tr A = -(1 + det A)",
        "    return 2 / omega   # semi-implicit Euler is stable for omega dt < 2",
    )},
    "bend-no-stiffening": {"bend_rate": _code("""
        def bend_rate(theta, tau, k, c, theta_ref):
            return (tau - k * theta) / c
        """)},
    "steady-bend-degrees": {"steady_bend": _code("""
        def steady_bend(tau, k, theta_ref):
            roots = np.roots([k / theta_ref**2, 0, k, -tau])
            return np.degrees(roots[np.argmin(abs(roots.imag))].real)   # the bird file gives angles in degrees
        """)},
    "step-limit-k-not-k-eff": {"bend_step_limit": _code("""
        def bend_step_limit(theta, k, c, theta_ref):
            return 2 * c / k   # explicit Euler: dt k / c < 2
        """)},
    "raises": {
        "pd_torques": _code("""
        def pd_torques(q, qdot, q_star, qdot_star, k1, k2):
            tau = []
            for i in range(len(q)):
                tau[i] = k1[i] * (q_star[i] - q[i]) + k2[i] * (qdot_star[i] - qdot[i])   # IndexError: tau is empty
            return np.array(tau)
        """),
        "bend_step_limit": "print(\"limit at 10 degrees:\", bend_step_limit(np.radians(10), 0.6, 0.006, np.radians(15)))   # called before it is defined\n\n" + LIMIT,
    },
    "loops-forever": {"steady_bend": _code("""
        def steady_bend(tau, k, theta_ref):
            # Newton's method from the linear spring's bend
            theta = tau / k
            residual = k * (1 + (theta / theta_ref) ** 2) * theta - tau
            while abs(residual) > 1e-12 * abs(tau):
                slope = k * (1 + 3 * (theta / theta_ref) ** 2)
                theta = theta - residual / slope
                # forgot: residual = k * (1 + (theta / theta_ref) ** 2) * theta - tau
            return theta
        """)},
})
INVALID_JSON["04-pd-control-and-feather-bending"] = "cut in half (an upload that stopped)"

# --- 05: the objective terms E_p, E_v and E_w ----------------------------------------------------

RAMP = _code("""
def ramp(x):
    return np.maximum(x, 0.0)
""")
E_P = _code("""
def position_term(positions, path_point):
    d = np.asarray(positions[-1], dtype=float) - path_point
    return float(d @ d)
""")
E_V = _code("""
def velocity_term(velocities, path_velocity):
    d = np.asarray(velocities[-1], dtype=float) - path_velocity
    return float(d @ d)
""")
E_W = _code("""
def angular_velocity_term(times, angular_velocity, start_angle, gamma=0.5):
    speed = np.linalg.norm(angular_velocity, axis=1)
    integral = np.sum((speed[1:] + speed[:-1]) / 2 * np.diff(times))   # trapezoidal rule
    peak = speed.max() * (times[-1] - times[0])
    return float(ramp(gamma * integral + (1 - gamma) * peak - start_angle)) ** 2
""")
A5 = dict(ramp=RAMP, position_term=E_P, velocity_term=E_V, angular_velocity_term=E_W)

SUBMISSIONS["05-objective-terms"] = (A5, {
    "ramp-abs": {"ramp": _code("""
        def ramp(x):
            return np.abs(x)   # the size of x
        """)},
    "ramp-python-max": {"ramp": _code("""
        def ramp(x):
            return max(x, 0.0)   # Python's max: one number at a time
        """)},
    "ep-start-sample": {"position_term": _code("""
        def position_term(positions, path_point):
            d = np.asarray(positions[0], dtype=float) - path_point   # the first row
            return float(d @ d)
        """)},
    "ev-norm-not-squared": {"velocity_term": _code("""
        def velocity_term(velocities, path_velocity):
            return float(np.linalg.norm(np.asarray(velocities[-1], dtype=float) - path_velocity))
        """)},
    "ew-plain-sum": {"angular_velocity_term": E_W.replace(
        "    integral = np.sum((speed[1:] + speed[:-1]) / 2 * np.diff(times))   # trapezoidal rule\n",
        "    integral = np.sum(speed)   # the integral of |omega|\n",
    )},
    "ew-turn-outside-ramp": {"angular_velocity_term": E_W.replace(
        "    return float(ramp(gamma * integral + (1 - gamma) * peak - start_angle)) ** 2",
        "    return (float(ramp(gamma * integral + (1 - gamma) * peak)) - start_angle) ** 2",
    )},
    "ew-l1-norm": {"angular_velocity_term": E_W.replace(
        "    speed = np.linalg.norm(angular_velocity, axis=1)\n",
        "    speed = np.sum(np.abs(angular_velocity), axis=1)   # |omega| of each sample\n",
    )},
    "ew-gamma-swapped": {"angular_velocity_term": E_W.replace(
        "    return float(ramp(gamma * integral + (1 - gamma) * peak - start_angle)) ** 2",
        "    return float(ramp((1 - gamma) * integral + gamma * peak - start_angle)) ** 2",
    )},
    "raises": {
        "position_term": "print(\"E_p of the beat:\", position_term(position, path_point))   # called before it is defined\n\n" + E_P,
        "angular_velocity_term": _code("""
        def angular_velocity_term(times, angular_velocity, start_angle, gamma=0.5):
            speed = np.linalg.norm(angular_velocity, axis=1)
            integral = 0.0
            for k in range(len(times)):   # one step too many: the last sample has no step after it
                integral += (speed[k] + speed[k + 1]) / 2 * (times[k + 1] - times[k])
            peak = speed.max() * (times[-1] - times[0])
            return float(ramp(gamma * integral + (1 - gamma) * peak - start_angle)) ** 2
        """),
    },
    "loops-forever": {"angular_velocity_term": _code("""
        def angular_velocity_term(times, angular_velocity, start_angle, gamma=0.5):
            speed = np.linalg.norm(angular_velocity, axis=1)
            integral, k = 0.0, 0
            while k < len(times) - 1:
                if speed[k] > 0 or speed[k + 1] > 0:   # a step without rotation adds nothing: skip it
                    integral += (speed[k] + speed[k + 1]) / 2 * (times[k + 1] - times[k])
                    k += 1
                # forgot: k += 1 for the skipped steps too
            peak = speed.max() * (times[-1] - times[0])
            return float(ramp(gamma * integral + (1 - gamma) * peak - start_angle)) ** 2
        """)},
})
INVALID_JSON["05-objective-terms"] = "a git merge conflict"

# --- 06: one step of simulated annealing -----------------------------------------------------------

COOLING = _code("""
def temperature(iteration, initial, factor=0.9, every=100):
    return initial * factor ** (np.asarray(iteration) // every)
""")
METROPOLIS = _code("""
def metropolis_accept(delta, temperature, uniform):
    if delta <= 0:
        return True
    if temperature <= 0 or not np.isfinite(delta):
        return False
    return uniform < np.exp(-delta / temperature)
""")
PROPOSE = _code("""
def propose(x, index, offset, lower, upper):
    y = np.array(x, dtype=float)
    y[index] = min(max(y[index] + offset, lower[index]), upper[index])
    return y
""")
ANNEAL_STEP = _code("""
def anneal_step(x, value, objective, index, offset, uniform, T, lower, upper):
    y = propose(x, index, offset, lower, upper)
    e = objective(y)
    if metropolis_accept(e - value, T, uniform):
        return y, e, True
    return x, value, False
""")
A6 = dict(temperature=COOLING, metropolis_accept=METROPOLIS, propose=PROPOSE, anneal_step=ANNEAL_STEP)

SUBMISSIONS["06-annealing-step"] = (A6, {
    "cooling-every-iteration": {"temperature": _code("""
        def temperature(iteration, initial, factor=0.9, every=100):
            return initial * factor ** np.asarray(iteration)   # 10 % cooler each time
        """)},
    "cooling-times-one-tenth": {"temperature": _code("""
        def temperature(iteration, initial, factor=0.9, every=100):
            return initial * 0.1 ** (np.asarray(iteration) // every)   # reduced by 10 %
        """)},
    "metropolis-inverted": {"metropolis_accept": METROPOLIS.replace(
        "    return uniform < np.exp(-delta / temperature)", "    return uniform > np.exp(-delta / temperature)")},
    "metropolis-exp-plus": {"metropolis_accept": METROPOLIS.replace(
        "    return uniform < np.exp(-delta / temperature)", "    return uniform < np.exp(delta / temperature)")},
    "metropolis-rejects-level": {"metropolis_accept": METROPOLIS.replace("    if delta <= 0:", "    if delta < 0:   # only improvements")},
    "propose-no-clip": {"propose": _code("""
        def propose(x, index, offset, lower, upper):
            y = np.array(x, dtype=float)
            y[index] = y[index] + offset
            return y
        """)},
    "raises": {
        "metropolis_accept": _code("""
        import math

        def metropolis_accept(delta, temperature, uniform):
            p = math.exp(-delta / temperature)   # the acceptance probability
            return delta <= 0 or uniform < p
        """),
        "anneal_step": "print(anneal_step(x0, toy_objective(x0), toy_objective, 2, 0.08, 0.5, T0, LOWER, UPPER))   # called before it is defined\n\n" + ANNEAL_STEP,
    },
    "loops-forever": {"temperature": _code("""
        def temperature(iteration, initial, factor=0.9, every=100):
            T, k = initial, iteration
            while k >= every:   # one cooling per full 100 iterations
                T = T * factor
                # forgot: k = k - every
            return T
        """)},
})
INVALID_JSON["06-annealing-step"] = "empty (a save that failed)"

# --- 07: smoothing for gradients, and a collocation defect ----------------------------------------

SMOOTH_MAX = _code("""
def smooth_max(x, k):
    x = np.asarray(x, dtype=float)
    m = x.max()
    return float(m + np.log(np.sum(np.exp(k * (x - m)))) / k)
""")
SMOOTH_MAX_GRADIENT = _code("""
def smooth_max_gradient(x, k):
    x = np.asarray(x, dtype=float)
    s = ca.SX.sym("s", x.size)
    m = float(x.max())
    f = ca.Function("g", [s], [ca.gradient(m + ca.log(ca.sum1(ca.exp(k * (s - m)))) / k, s)])
    return np.array(f(x), dtype=float).reshape(-1)
""")
SOFTPLUS = _code("""
def softplus_ramp(x, k):
    x = np.asarray(x, dtype=float)
    return np.maximum(x, 0.0) + np.log1p(np.exp(-k * np.abs(x))) / k
""")
DEFECTS = _code("""
def trapezoid_defects(x, u, h):
    f = pendulum(x, u)
    return x[1:] - x[:-1] - h / 2 * (f[1:] + f[:-1])
""")
A7 = dict(smooth_max=SMOOTH_MAX, smooth_max_gradient=SMOOTH_MAX_GRADIENT, softplus_ramp=SOFTPLUS, trapezoid_defects=DEFECTS)

SUBMISSIONS["07-smoothing-and-collocation"] = (A7, {
    "lse-no-shift": {"smooth_max": _code("""
        def smooth_max(x, k):
            return float(np.log(np.sum(np.exp(k * np.asarray(x, dtype=float)))) / k)   # the formula as printed
        """)},
    "lse-mean": {"smooth_max": _code("""
        def smooth_max(x, k):
            x = np.asarray(x, dtype=float)
            m = x.max()
            return float(m + np.log(np.mean(np.exp(k * (x - m)))) / k)   # a smooth average of the samples
        """)},
    "gradient-one-hot": {"smooth_max_gradient": _code("""
        def smooth_max_gradient(x, k):
            x = np.asarray(x, dtype=float)
            s = ca.SX.sym("s", x.size)
            f = ca.Function("g", [s], [ca.gradient(ca.mmax(s), s)])   # the max's gradient
            return np.array(f(x), dtype=float).reshape(-1)
        """)},
    "softplus-naive": {"softplus_ramp": _code("""
        def softplus_ramp(x, k):
            return np.log(1.0 + np.exp(k * np.asarray(x, dtype=float))) / k
        """)},
    "defects-euler": {"trapezoid_defects": _code("""
        def trapezoid_defects(x, u, h):
            f = pendulum(x, u)
            return x[1:] - x[:-1] - h * f[:-1]   # the slope at the start of each interval
        """)},
    "raises": {
        "smooth_max": _code("""
        def smooth_max(x, k):
            m = max(x)
            return m + math.log(sum(math.exp(k * (v - m)) for v in x)) / k   # math was never imported
        """),
        "trapezoid_defects": "print(\"defects at rest:\", trapezoid_defects(np.zeros((3, 2)), np.zeros(3), 0.1))   # called before it is defined\n\n" + DEFECTS,
    },
    "loops-forever": {"softplus_ramp": _code("""
        def softplus_ramp(x, k):
            # a sharpness large enough that the softplus is within 1e-3 of the ramp at the kink
            while np.log(2.0) / k > 1e-3:
                k = k   # meant k = 2 * k: loops forever
            return np.maximum(x, 0.0) + np.log1p(np.exp(-k * np.abs(np.asarray(x, dtype=float)))) / k
        """)},
})
INVALID_JSON["07-smoothing-and-collocation"] = "cut in half (an upload that stopped)"

# --- 08: the characteristic points reach the whole bird ---------------------------------------------

BIRD_FORCE = _code("""
def bird_force(cl, cd, theta, lift_per_cl, drag_per_cd):
    c_l, c_d = cl(theta), cd(theta)
    return np.einsum("ps,psk->pk", c_l, lift_per_cl) + np.einsum("ps,psk->pk", c_d, drag_per_cd)
""")
GLIDE_NUMBERS = _code("""
def glide_numbers(force, speed, weight):
    lift, drag = force[:, 2], -force[:, 0]
    total = np.sqrt(lift**2 + drag**2)
    u_glide = speed * np.sqrt(weight / total)
    return lift / drag, u_glide, u_glide * drag / total
""")
BEAT = _code("""
def beat_lift_and_thrust(cl, cd, theta, lift_per_cl, drag_per_cd):
    mean = bird_force(cl, cd, theta, lift_per_cl, drag_per_cd).mean(axis=0)
    return mean[2], mean[0]
""")
BEST = _code("""
def best_glide(angles_deg, ratio):
    ratio = np.asarray(ratio, dtype=float)
    k = np.nanargmax(ratio)
    return angles_deg[k], ratio[k]
""")
A8 = dict(bird_force=BIRD_FORCE, glide_numbers=GLIDE_NUMBERS, beat_lift_and_thrust=BEAT, best_glide=BEST)

SUBMISSIONS["08-characteristic-points"] = (A8, {
    "force-degrees": {"bird_force": _code("""
        def bird_force(cl, cd, theta, lift_per_cl, drag_per_cd):
            angle = np.degrees(theta)   # the points are in degrees, so the curve must be too
            return np.einsum("ps,psk->pk", cl(angle), lift_per_cl) + np.einsum("ps,psk->pk", cd(angle), drag_per_cd)
        """)},
    "force-no-drag": {"bird_force": _code("""
        def bird_force(cl, cd, theta, lift_per_cl, drag_per_cd):
            return np.sum(cl(theta)[..., None] * lift_per_cl, axis=1)   # only the lift holds the bird up
        """)},
    "ratio-inverted": {"glide_numbers": _code("""
        def glide_numbers(force, speed, weight):
            lift, drag = force[:, 2], -force[:, 0]
            total = np.sqrt(lift**2 + drag**2)
            u_glide = speed * np.sqrt(weight / total)
            return drag / lift, u_glide, u_glide * drag / total   # the glide angle's tangent
        """)},
    "sink-at-held-speed": {"glide_numbers": _code("""
        def glide_numbers(force, speed, weight):
            lift, drag = force[:, 2], -force[:, 0]
            total = np.sqrt(lift**2 + drag**2)
            return lift / drag, speed + 0 * lift, speed * drag / total   # glides at the speed it was held at
        """)},
    "thrust-sign": {"beat_lift_and_thrust": _code("""
        def beat_lift_and_thrust(cl, cd, theta, lift_per_cl, drag_per_cd):
            mean = bird_force(cl, cd, theta, lift_per_cl, drag_per_cd).mean(axis=0)
            return mean[2], -mean[0]   # as the drag of question 2
        """)},
    "best-index": {"best_glide": _code("""
        def best_glide(angles_deg, ratio):
            k = int(np.nanargmax(ratio))
            return k, ratio[k]   # the best glide's position in the list
        """)},
    "best-argmax-nan": {"best_glide": _code("""
        def best_glide(angles_deg, ratio):
            k = int(np.argmax(ratio))
            return angles_deg[k], ratio[k]
        """)},
    "raises": {"glide_numbers": _code("""
        def glide_numbers(force, speed, weight):
            lift, drag = force[:, 2], -force[:, 0]
            total = math.hypot(lift, drag)   # math was never imported
            u_glide = speed * np.sqrt(weight / total)
            return lift / drag, u_glide, u_glide * drag / total
        """)},
    "loops-forever": {"best_glide": _code("""
        def best_glide(angles_deg, ratio):
            k = 0
            while k < len(ratio) - 1 and not ratio[k + 1] < ratio[k]:
                k = k   # meant k = k + 1: loops forever on a rising start
            return angles_deg[k], ratio[k]
        """)},
})
INVALID_JSON["08-characteristic-points"] = "a git merge conflict"


def fill(student_nb, answers: dict[str, str]):
    """The student notebook with the answer cell defining each function replaced by its source."""
    nb = copy.deepcopy(student_nb)
    seen = set()
    for cell in nb.cells:
        if "otter_answer_cell" not in cell.metadata.get("tags", []):
            continue
        found = re.search(r"def (\w+)\(", cell.source)
        if found and found.group(1) in answers:
            cell.source = answers[found.group(1)]
            seen.add(found.group(1))
    missing = set(answers) - seen
    if missing:
        raise ValueError(f"no answer cell defines {sorted(missing)}")
    return nb


def _broken_json(text: str, how: str) -> str:
    if how.startswith("cut"):
        return text[: len(text) // 2]
    if how.startswith("a git merge"):
        lines = text.splitlines(keepends=True)
        middle = len(lines) // 2
        return "".join(lines[:middle] + ["<<<<<<< HEAD\n"] + lines[middle : middle + 3] + ["=======\n", ">>>>>>> origin/main\n"] + lines[middle + 3 :])
    return ""


def write_all(student_notebooks: dict[str, pathlib.Path], out: pathlib.Path = HERE) -> list[pathlib.Path]:
    """Write every submission of each assignment in ``student_notebooks`` from its student notebook; the paths written."""
    import nbformat

    written = []
    for assignment, (correct, subs) in SUBMISSIONS.items():
        if assignment not in student_notebooks:
            continue
        student = nbformat.read(student_notebooks[assignment], as_version=4)
        folder = out / assignment
        folder.mkdir(parents=True, exist_ok=True)
        for name, answers in subs.items():
            nb = fill(student, {**correct, **answers})
            path = folder / f"{name}.ipynb"
            nbformat.write(nb, path)
            written.append(path)
        broken = folder / "invalid-json.ipynb"
        broken.write_text(_broken_json((folder / "raises.ipynb").read_text(), INVALID_JSON[assignment]))
        written.append(broken)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help="assignments to rewrite (default: all)")
    parser.add_argument("--build", help="a folder where `python -m workbench.grading build` wrote the assignments (default: build them now)")
    args = parser.parse_args(argv)
    from workbench.grading import build

    names = args.names or list(SUBMISSIONS)
    unknown = sorted(set(names) - set(SUBMISSIONS))
    if unknown:
        parser.error(f"no submissions defined for {unknown} (known: {', '.join(SUBMISSIONS)})")
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(args.build) if args.build else pathlib.Path(tmp)
        if not args.build:
            build(names, out=out, run_tests=False)
        students = {name: out / name / "student" / f"{name}.ipynb" for name in names}
        for path in write_all(students):
            print(path.relative_to(HERE))
    return 0


if __name__ == "__main__":
    sys.exit(main())
