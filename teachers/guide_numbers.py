"""Every number the teacher's guide quotes, computed by the workbench (teachers/answers.md says which section).

Run from the repository's root, all sections or some:

    python teachers/guide_numbers.py            # all (about 6 minutes on 2 cores: annealing and IPOPT runs)
    python teachers/guide_numbers.py L05 L09    # the numbers of lessons 05 and 09

Each line names what it measured. The simulations use the compiled fast path
of the lessons (``viz.flight.flight_simulator``), the first cruise beat is
the one lessons 08, 09 and 11 use (``viz.synthesis.beat_problem``), and the
annealing runs are seeded: the same numbers come out every time.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re
import sys
import tempfile

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
LESSONS = REPO / "lessons"
sys.path.insert(0, str(REPO))  # this checkout's workbench, not an installed copy


def _sim(bird="eagle"):
    from workbench.viz import flight

    return flight.flight_simulator(bird)


def _problem(settings=None):
    from workbench.viz import synthesis as vs

    return vs.beat_problem(_sim("eagle"), "eagle-cruise", settings)


def lesson_01():
    from workbench import wingbeat as wb
    from workbench.birds import load_bird
    from workbench.viz.bird import bird_models, stream_pose

    beat = load_bird("eagle").default_wingbeat()
    ud, uu = beat.left.spread.down, beat.left.spread.up
    phi = np.linspace(0.0, math.pi, 4001)
    print(f"eagle default spread u5: down {ud}, up {uu}")
    print(f"mean spread over the downstroke: g2 {np.mean(wb.g2(ud, uu, phi[:-1])):.3f}, g1 {np.mean(wb.g1(ud, uu, phi)):.3f}")
    up = phi + math.pi
    print(f"mean spread over the upstroke: g2 {np.mean(wb.g2(ud, uu, up[:-1])):.3f}, g1 {np.mean(wb.g1(ud, uu, up)):.3f}")
    print(f"g1 at the downstroke's start, middle, end (phi 0, pi/2, pi): {np.round(wb.g1(ud, uu, np.array([0.0, math.pi / 2, math.pi])), 3)}")
    _, _, model = bird_models("eagle")
    for spread in (1.0, 0.95, 0.75, 0.5, 0.0):
        g = model.geometry(stream_pose("eagle", spread), 0.5, model.initial_state())
        a_p, a_s = g.areas["primaries_left"], g.areas["secondaries_left"]
        print(f"wing spread {spread:.2f}: a_p + a_s = {a_p + a_s:.4f} m² per wing (a_p {a_p:.4f}, a_s {a_s:.4f})")


def lesson_02():
    from workbench import wingbeat as wb

    for u in (0.2, 0.5, 0.8):
        peak = wb.phase_transform_derivative(np.linspace(0.0, 2 * math.pi, 20001), u).max()
        p = wb.WingbeatParams(alpha=u, beta=u)
        t = np.linspace(0.0, p.duration, 20001)
        _, qdot = wb.targets(p, t).of("shoulder_dihedral_left")
        print(f"u = {u}: largest h' = {peak:.3f}; peak |q̇*| of the dihedral (default beat) {np.degrees(np.abs(qdot).max()):.0f} deg/s")
    print(f"formula 1 + 3/4 (1 - 2u)/u at u = 0.1: {1 + 0.75 * 0.8 / 0.1:.2f}; DOWNSTROKE_FRACTION_RANGE = {wb.DOWNSTROKE_FRACTION_RANGE}")
    sk = _sim("eagle").skeleton
    for m in sk.pd_modes():
        if m.dof == "shoulder_dihedral_left":
            print(f"eagle shoulder dihedral PD: k1 {m.k1}, k2 {m.k2}, natural frequency {m.omega:.0f} rad/s, damping ratio {m.zeta:.2f}")


def lesson_03():
    import dataclasses as dc

    from workbench import wingbeat as wb
    from workbench.viz.wingbeat import blend_jumps

    first = wb.WingbeatParams()
    second = wb.WingbeatParams.symmetric(dc.replace(wb.DEFAULT_WING, dihedral=wb.Stroke(0.1, 1.0)), duration=0.28, alpha=0.6, beta=0.6)
    i = wb.CONTROLLED_DOFS.index("shoulder_dihedral_left")
    for weight in ("quintic", "linear"):
        for tb in (0.07, 0.14):
            j = blend_jumps(first, second, wb.DEFAULT_LIMITS, half_width=tb, weight=weight)
            print(f"lesson 03's beats, {weight} weight, t_b = {tb}: dihedral q̇* jump {math.degrees(j.blended_qdot[i]):.3g} deg/s "
                  f"(unblended: {math.degrees(j.unblended_qdot[i]):.0f} deg/s)")
    sk = _sim("eagle").skeleton
    k2 = sk.k2[i]
    print(f"eagle shoulder dihedral k2 = {k2} N m s/rad: a 113 deg/s step of q̇* is a torque step of {k2 * math.radians(113.36):.2f} N m")
    print(f"BLEND_FRACTION (t_b / previous beat) = {wb.BLEND_FRACTION}; the largest allowed: 0.5 of the shorter beat")


def lesson_04():
    from workbench import aero
    from workbench.birds import load_bird

    eagle = load_bird("eagle")
    for deg in (45, 60, 80, 89, 90):
        print(f"eagle c_l({deg}°) = {float(eagle.lift(math.radians(deg))):.3f}, c_d = {float(eagle.drag(math.radians(deg))):.3f}")
    points = list(eagle.lift.points)
    flat = aero.CoefficientCurve([(-90.0, 0.0), *points[1:-1], (90.0, 0.0)])  # x0, x4 moved to zero lift
    for deg in (30, 45, 60, 80):
        print(f"x0, x4 at c_l = 0: c_l({deg}°) = {float(flat(math.radians(deg))):.3f} (today {float(eagle.lift(math.radians(deg))):.3f})")
    for deg in (89.0, 89.9, 90.0):
        a = math.radians(deg)
        v = np.array([-12.0 * math.cos(a), 0.0, -12.0 * math.sin(a)])  # 12 m/s, from below at deg
        n = np.array([0.0, 0.0, 1.0])
        lift, drag = aero.segment_forces(v, n, 0.005, 1.0, aero.AIR_DENSITY, eagle.lift, eagle.drag)
        print(f"a 5 cm x 10 cm segment at 12 m/s, |θ| = {deg}°: |lift| {np.linalg.norm(lift):.3f} N, |drag| {np.linalg.norm(drag):.3f} N")
    from workbench.polar import glide_polar, tethered_forces

    polar, beat = glide_polar("eagle"), tethered_forces("eagle")
    print(f"Q2: best glide {polar.best_glide()[1]:.1f} at {polar.best_glide()[0]:.0f}°, tethered thrust {beat.mean_thrust:.2f} N, lift/weight {beat.lift_to_weight:.3f}")
    for y1 in (0.04, 0.06, 0.08):  # the minimum drag y1, today 0.02
        drag = eagle.drag.with_point(1, value=y1)
        angle, ratio = polar.with_curves(drag=drag).best_glide()
        edited = beat.with_curves(drag=drag)
        print(f"Q2: y1 = {y1}: best glide {ratio:.1f} at {angle:.0f}°, tethered thrust {edited.mean_thrust:.2f} N, lift/weight {edited.lift_to_weight:.3f}")
    real = load_bird("eagle").with_extra_drag()  # section 7: the wake's and the body's drag
    print(f"Q2: with the extra drag: best glide {glide_polar(real).best_glide()[1]:.1f} at {glide_polar(real).best_glide()[0]:.0f}°, "
          f"tethered thrust {tethered_forces(real).mean_thrust:.2f} N")
    for name, p in (("y1 = 0.08", polar.with_curves(drag=load_bird("eagle").drag.with_point(1, value=0.08))), ("extra drag", glide_polar(real))):
        rows = [(a, p.glide_speed[list(p.angles_deg).index(a)], p.glide_ratio[list(p.angles_deg).index(a)]) for a in (0.0, 10.0, 20.0)]
        print(f"Q2: {name}: " + ", ".join(f"{a:.0f}° {u:.1f} m/s L/D {r:.1f}" for a, u, r in rows))


def lesson_05():
    from workbench import wingbeat as wb

    sim = _sim("eagle")
    for m in sim.skeleton.pd_modes():
        if m.dof.endswith("_left") or m.dof.startswith("tail"):
            print(f"PD mode {m.dof:22s} inertia {m.inertia:.2e} kg m², omega {m.omega:5.0f} rad/s, omega*dt {m.omega_dt:.2f}")
    print(f"time step {sim.bird.time_step} s; tail spread lag time constant k2/k1 = 2 / 20 = 0.1 s (bird file)")
    beat = sim.bird.default_wingbeat()
    lo, hi = sim.bird.limits.shoulder_dihedral
    du = math.radians(10.0) / (hi - lo)
    left = dataclasses.replace(beat.left, dihedral=wb.Stroke(beat.left.dihedral.down + du, beat.left.dihedral.up + du))
    for name, b in (("symmetric default beat", beat), ("left dihedral +10°", beat.replace(left=left))):
        held = sim.tethered_beat(b)
        m, f = held.moment.mean(axis=0), held.force.mean(axis=0)
        print(f"held level at cruise, {name}: mean moment (x roll, y pitch, z yaw) {np.round(m, 3)} N m, mean side force {f[1]:+.2f} N")


def lesson_06():
    from workbench.viz import bird as vb
    from workbench.viz.bird import bird_models, feather_steady_state

    src = (REPO / "birds" / "eagle.toml").read_text()
    copy = re.sub(r"outer_vane_fraction = \{ value = 0.2,", "outer_vane_fraction = { value = 0.35,", src)
    assert copy != src, "eagle.toml's outer_vane_fraction line changed: update this script"
    path = pathlib.Path(tempfile.mkdtemp()) / "eagle-ahead.toml"
    path.write_text(copy)
    for bird in ("eagle", str(path)):
        m = bird_models(bird)
        names = m.feathers.state_names
        label = "eagle" if bird == "eagle" else "eagle, outer_vane_fraction 0.35"
        for stroke, angle in (("downstroke", 20.0), ("upstroke", -20.0)):
            s = feather_steady_state(bird, angle_deg=angle)
            twist = math.degrees(s.state[names.index("primary_7_left.twist")])
            bend = math.degrees(sum(s.state[names.index(f"primary_7_left.bend_{j + 1}")] for j in range(m.feathers.segments)))
            print(f"{label}, {stroke} at 20°: primary 7 twist {twist:+.2f}°, total bend {bend:+.2f}°")
    from workbench import aero

    _, _, model = bird_models("eagle")
    names = model.state_names
    twist = np.array([n.endswith(".twist") for n in names])

    def middle_angle_of_attack(steady, state, feather=6):  # lesson 06's cell: primary 7's middle segment
        quad = model.geometry(steady.q, steady.tail_spread, state).corners["primaries_left"][feather, model.segments // 2]
        normal = np.cross(quad[0] - quad[3], quad[1] - quad[0])
        return math.degrees(aero.angle_of_attack(steady.wind, normal / np.linalg.norm(normal)))

    for stroke, angle in (("downstroke", 20.0), ("upstroke", -20.0)):
        s = feather_steady_state("eagle", angle_deg=angle)
        print(f"eagle, {stroke} at 20°: primary 7's middle segment meets the air at {middle_angle_of_attack(s, s.state):+.1f}° "
              f"with its twist, {middle_angle_of_attack(s, np.where(twist, 0.0, s.state)):+.1f}° without")
    app = vb.explore_feathers("eagle")
    for angle in (10.0, 20.0, 40.0):
        app.controls["angle"].value = angle
        down, up = (app.panels[k].summary.splitlines()[0] for k in ("down", "up"))
        print(f"stream angle {angle:.0f}°: downstroke {down}; upstroke {up}")
    print(f"bend time constant c/k0 = 0.01 s (bird file); default beat {1000 * app.models.bird.default_wingbeat().duration:.0f} ms")


def lesson_07():
    from workbench import wingbeat as wb
    from workbench.viz import flight

    def run(sim, beat):
        trajectory = sim.simulate(beat, flight.start_on_pattern(sim, beat))
        forces = flight.flight_forces(sim, trajectory)
        targets = flight.pd_targets(trajectory, beat, sim.bird.limits)
        error = np.degrees(np.abs(trajectory.joint_angles.T - targets.q)).max(axis=1)
        return trajectory, forces, dict(zip(wb.CONTROLLED_DOFS, error))

    for bird in ("eagle", "raven", "sparrow"):
        sim = _sim(bird)
        b = sim.bird
        trajectory, forces, error = run(sim, b.default_wingbeat())
        worst = max((e, d) for d, e in error.items())
        print(f"{bird}: mass {sim.skeleton.total_mass:g} kg, wing area {b.reference.wing_area} m², span {b.reference.span} m, cruise {b.reference.cruise_speed} m/s, "
              f"f_ref {b.reference.wingbeat_frequency} Hz; default beat lift/weight {forces.lift_to_weight:+.2f}; largest tracking error {worst[0]:.1f}° ({worst[1]})")
        if bird != "eagle":
            continue
        beat = b.default_wingbeat()
        for alpha in (0.4, 0.6):
            _, f, _ = run(sim, beat.replace(alpha=alpha, beta=alpha))
            print(f"eagle, u_alpha = u_beta = {alpha}: lift/weight {f.lift_to_weight:+.2f}, mean drag {f.mean_drag:+.2f} N")
        for u5u in (0.55, 0.3):
            wing = dataclasses.replace(beat.left, spread=wb.Stroke(beat.left.spread.down, u5u))
            _, f, e = run(sim, beat.replace(left=wing, right=wing))
            print(f"eagle, u5_u = {u5u}: lift/weight {f.lift_to_weight:+.2f}; tracking errors (deg) "
                  + ", ".join(f"{d.removesuffix('_left')} {v:.1f}" for d, v in e.items() if d.endswith("_left")))
        for m in sim.skeleton.pd_modes():
            if m.dof in ("forearm_twist_left", "shoulder_dihedral_left", "elbow_bend_left"):
                print(f"{m.dof}: k1 {m.k1} N m/rad, inertia {m.inertia:.2e} kg m²")
        from workbench.viz.bird import stream_pose

        for spread in (1.0, 0.0):
            modes = {m.dof: m for m in sim.skeleton.pd_modes(stream_pose("eagle", spread))}
            print(f"wing spread {spread}: shoulder dihedral inertia {modes['shoulder_dihedral_left'].inertia:.2e} kg m², "
                  f"sweep {modes['shoulder_sweep_left'].inertia:.2e} kg m²")
        print(f"feather states: eagle {sim.feathers.n_states}, sparrow {_sim('sparrow').feathers.n_states}")
        src = (REPO / "birds" / "eagle.toml").read_text()
        stiff = re.sub(r"(\[skeleton\.gains\.forearm_twist\]\nk1_N_m_per_rad = \{ value = )76\.6", r"\g<1>153.2", src)
        assert stiff != src, "eagle.toml's forearm twist gain changed: update this script"
        path = pathlib.Path(tempfile.mkdtemp()) / "eagle-stiff-forearm.toml"
        path.write_text(stiff)
        stiff_sim = flight.flight_simulator(str(path))
        _, f, e = run(stiff_sim, stiff_sim.bird.default_wingbeat())
        print(f"forearm twist k1 doubled to 153.2: its largest tracking error {e['forearm_twist_left']:.1f}° (was {error['forearm_twist_left']:.1f}°), "
              f"lift/weight {f.lift_to_weight:+.2f}")


def lesson_08():
    from workbench.birds import load_bird
    from workbench.viz import synthesis as vs

    problem = _problem()
    ev = problem.evaluate(problem.x_start)
    print("weighted terms of the start beat:", {k: round(float(v), 2) for k, v in ev.weighted.items()}, f"E = {float(ev.total):.1f}")
    for b in ("eagle", "sparrow"):
        bird = load_bird(b)
        r = bird.reference
        print(f"{b}: w_p {bird.weights.w_p:g}, w_v {bird.weights.w_v:g}; span {r.span} m, cruise {r.cruise_speed} m/s, beat {1000 / r.wingbeat_frequency:.0f} ms")
    for u in (0.55, 0.3, 0.1):
        e = problem.evaluate(problem.vector(u5_u=u))
        print(f"u5_u = {u}: E_u {e.terms.E_u:.3g}, E_f {e.terms.E_f:.3g} (unweighted), E {float(e.total):.4g}")
    for T in (0.345, 0.2, 0.15):
        e = problem.evaluate(problem.vector(clip=False, uT=T))
        print(f"u_T = {T} s: weighted", {k: round(float(v), 1) for k, v in e.weighted.items()})
    trajectory = problem.simulate(problem.x_start)
    integrands = vs.objective_integrands(trajectory, [problem.beat(problem.x_start)], [0.0], ev.start_angle)
    print(f"rotation budget {integrands.rotation_budget:.3f} rad, Δψ {ev.start_angle:.3f} rad, E_w {ev.terms.E_w:.3f}")


def lesson_09():
    from workbench import anneal
    from workbench.synthesis import SynthesisSettings

    problem = _problem()
    names = problem.names
    E0, _ = problem.objective(problem.x_start)
    for scale in (0.1, 0.001, 0.00001):
        r = anneal.anneal(problem.objective, problem.x_start, problem.lower, problem.upper, iterations=300, seed=0, temperature_scale=scale)
        print(f"T0 = {scale:g} E(start), 300 iterations, seed 0: best E {r.value:.4g}, {r.history.acceptance_rate:.0%} accepted")
    runs = {}
    for seed in (0, 1):
        r = runs[seed] = anneal.anneal(problem.objective, problem.x_start, problem.lower, problem.upper, iterations=1000, seed=seed)
        accepted = np.asarray(r.history.accepted, bool)
        moves = np.bincount(np.asarray(r.history.indices)[accepted], minlength=len(names))
        proposed = np.bincount(np.asarray(r.history.indices), minlength=len(names))
        print(f"   accepted / proposed: " + ", ".join(f"{n} {moves[names.index(n)]}/{proposed[names.index(n)]}" for n in ("u8", "uT", "u5_u", "u_beta")))
        top = sorted(((int(c), n) for n, c in zip(names, moves)), reverse=True)[:4]
        print(f"seed {seed}, 1000 iterations: E {r.value_start:.4g} -> {r.value:.4g}, {r.history.acceptance_rate:.0%} accepted "
              f"({accepted[-200:].mean():.0%} of the last 200), u_T {1000 * r.x[names.index('uT')]:.0f} ms; most accepted moves {top}")
        weighted = problem.evaluate(r.x).weighted
        print(f"   its weighted terms {({k: round(float(v), 2) for k, v in weighted.items()})}; u5_u {r.x[names.index('u5_u')]:.2f}")
    T_end = anneal.temperature(999, anneal.TEMPERATURE_SCALE * E0)
    print(f"T at iteration 999 = {T_end:.3f} = {0.9 ** 9:.3f} T0; against the best E of seed 0 ({runs[0].value:.3g}): T / E = {T_end / runs[0].value:.2f}")
    free = np.flatnonzero(problem.upper > problem.lower)  # u7 is pinned straight in a symmetric beat
    spread = np.abs(runs[0].x - runs[1].x)[free] / (problem.upper - problem.lower)[free]
    print(f"seeds 0 and 1: the {free.size} free parameters differ by a median {np.median(spread):.2f} and up to {spread.max():.2f} of their range "
          f"({', '.join(names[free[i]] for i in np.argsort(spread)[-3:])})")
    f = problem.bird.reference.wingbeat_frequency
    wide = _problem(SynthesisSettings(duration_range=(0.02 * f, 2.0 * f)))  # Table 1's whole range, 20 ms to 2 s
    r = anneal.anneal(wide.objective, wide.x_start, wide.lower, wide.upper, iterations=1000, seed=0)
    print(f"u_T free in [20, 2000] ms, seed 0: E {r.value_start:.4g} -> {r.value:.4g} at u_T = {1000 * r.x[wide.names.index('uT')]:.0f} ms")


def lesson_10():
    from workbench.viz import synthesis as vs

    flights = vs.load_flights(LESSONS / "data" / "flights")
    for name, (arrays, s) in flights.items():
        d = vs.flight_data((arrays, s))
        lo, hi = s["settings"]["duration_range"]
        period = 1.0 / s["reference"]["wingbeat_frequency_hz"]
        at_low = int(np.sum(np.isclose(d.beat_durations, lo * period, rtol=1e-3)))
        v = d.beat_values
        j = int(np.argmax(v[1:] / v[:-1])) + 1 if len(v) > 1 else 0
        print(f"{name}: {s['status']}, {s['beats']} beats, {s['flight_time_s']:.2f} s flown in {s['wall_time_s']:.0f} s "
              f"({s['wall_time_s'] / s['beats']:.1f} s per beat, {s['wall_time_s'] / s['flight_time_s']:.0f} s per second flown); "
              f"final/max deviation {s['final_deviation_m']:.2f}/{s['max_deviation_m']:.2f} m, final speed error {s['final_speed_error_m_per_s']:+.2f} m/s; "
              f"{at_low} of {len(d.beat_durations)} beats at the lower u_T bound; largest E rise: beat {j - 1} ({v[j - 1]:.3g}) -> beat {j} ({v[j]:.3g})")


    from workbench import feasibility

    for name in ("eagle-landing", "eagle-full", "eagle-takeoff"):
        d = feasibility.path_demands("eagle", name).summary()
        print(f"{name}: slowest {d['lowest_speed_over_stall_speed']:.2f} x stall speed, beyond gliding {d['time_beyond_gliding_s']:.2f} of "
              f"{d['flight_time_s']:.2f} s, braking up to {d['max_braking_per_weight']:.2f} x weight, thrust up to {d['max_thrust_per_weight']:.2f} x weight")


def lesson_11():
    from workbench.viz import optimize as vo

    shipped = vo.load_runs(LESSONS / "data" / "optimizers" / "eagle-cruise-first-beat.json")
    target = shipped.results["anneal"].value
    for name, r in shipped.results.items():
        h = r.history
        reached = np.nonzero(np.asarray(h.best) <= target)[0]
        when = f"first at or below annealing's final E after {h.wall_times[reached[0]]:.1f} s (evaluation {reached[0] + 1})" if reached.size else "never at annealing's final E"
        print(f"{name}: exact E {r.value:.4g}, own E down to {h.best[-1]:.4g}; {len(h)} evaluations ({r.gradient_evaluations} with gradient) "
              f"in {h.wall_times[-1]:.1f} s + setup {shipped.setup_seconds[name]:.1f} s; {when}")
    from workbench.optimize import make_optimizer

    problem = _problem()
    for sharpness in (2.0, 20.0, 200.0):  # question 5: IPOPT's defaults (30 iterations, 2 passes), only the sharpness changed
        r = make_optimizer("ipopt", sharpness=sharpness).optimize(problem, seed=0)
        print(f"IPOPT, sharpness {sharpness:g}: exact E {r.value:.4g} ({r.status}, {len(r.history)} evaluations)")
    # the pendulum of section 4 (vo.explore_shooting's defaults: 40 intervals, 3 s, 8 segments), and a 6 s horizon
    for limit, duration in ((8.0, 3.0), (5.0, 3.0), (4.0, 3.0), (3.0, 3.0), (3.0, 6.0)):
        for segments in (1, 8):
            run = vo.swing_up(segments=segments, torque_limit=limit, duration=duration)
            print(f"pendulum, torque limit {limit:g} N m, {duration:g} s, {run.method}: {run.status} after {run.iterations} iterations, "
                  f"largest defect {run.defects[-1]:.1e}, ∫u² {run.objective[-1]:.3g}")
    trim = vo.load_trim(LESSONS / "data" / "optimizers" / "eagle-trim.npz")
    s = trim.summary
    print(f"trim beat: {s['frequency_hz']:.2f} Hz (Pennycuick {s['pennycuick_1996_hz']:.2f}), IPOPT {s['iterations']} iterations, "
          f"E {s['E']:.0f} of which w_f E_f {100 * s['E_f']:.0f}, tethered lift/weight {s['tethered_lift_to_weight']:.2f}")
    for label, trajectory in trim.trajectories.items():
        pitch = np.degrees(trajectory.euler[:, 1])
        vz = trajectory.velocity[:, 2]
        print(f"{label}: trunk pitch {pitch.min():+.1f}° to {pitch.max():+.1f}°, vertical velocity {vz.min():+.2f} to {vz.max():+.2f} m/s")


def lesson_12():
    import json

    from workbench.polar import tethered_forces
    from workbench.viz.sweep import load_sweep

    folder = LESSONS / "data" / "sweeps" / "eagle-cruise-x3-wv-seeds"
    t = load_sweep(folder)
    made = t.attrs.get("made", {})
    print(f"shipped sweep: {len(t)} cases, {int((t['status'] == 'ok').sum())} ok, made {made.get('date')} at {made.get('commit')} "
          f"on {made.get('workers')} worker(s) in {made.get('wall_time_s')} s; median case {t['wall_time_s'].median():.1f} s")
    f = "cruise_wingbeat_frequency_hz"
    for w_v, g in t.groupby("w_v"):
        print(f"w_v {w_v:g}: frequency mean {g[f].mean():.2f} Hz (min {g[f].min():.2f}, max {g[f].max():.2f}); joint power mean "
              f"{g['cruise_mechanical_power_w'].mean():.0f} W (min {g['cruise_mechanical_power_w'].min():.0f}, max {g['cruise_mechanical_power_w'].max():.0f}); "
              f"final speed error mean {g['final_speed_error_m_per_s'].mean():.2f} m/s; mean E {g['mean_E'].mean():.2f}; largest deviation {g['max_deviation_m'].max():.3f} m")
    for x3, g in t.groupby("lift.x3_deg"):
        print(f"x3 {x3:g} deg: frequency mean {g[f].mean():.2f} Hz, joint power mean {g['cruise_mechanical_power_w'].mean():.0f} W")
    per_setting = t.groupby(["lift.x3_deg", "w_v"])[f]
    spread = per_setting.max() - per_setting.min()
    sd = float(np.sqrt((per_setting.std() ** 2).mean()))
    print(f"spread of the frequency over the 3 seeds of a setting: median {spread.median():.2f} Hz, largest {spread.max():.2f} Hz "
          f"(x3 {spread.idxmax()[0]:g}, w_v {spread.idxmax()[1]:g}); pooled standard deviation {sd:.2f} Hz")
    fastest = t.nlargest(2, f)
    rest = t.drop(fastest.index)
    print("the two fastest cases: " + "; ".join(f"x3 {r['lift.x3_deg']:g} w_v {r['w_v']:g} seed {r['seed']}: {r[f]:.2f} Hz" for _, r in fastest.iterrows())
          + f"; every other case {rest[f].min():.2f}-{rest[f].max():.2f} Hz; at w_v 1 without them {rest[rest['w_v'] == 1][f].min():.2f}-{rest[rest['w_v'] == 1][f].max():.2f} Hz")
    records = {p.stem: json.loads(p.read_text()) for p in (folder / "cases").glob("*.json")}
    at_bound, terms = [], {}
    for row in t.to_dict("records"):
        summary = records[row["case"]]["summary"]
        beat = summary["per_beat"][0]
        lo, hi = beat["duration_bounds_s"]
        if summary["cruise_beats_at_a_duration_bound"]:
            at_bound.append(f"x3 {row['lift.x3_deg']:g} w_v {row['w_v']:g} seed {row['seed']}: {1 / beat['duration_s']:.2f} Hz")
        weights = summary["weights"]
        for term in ("E_p", "E_v", "E_r", "E_w", "E_u", "E_f"):
            terms.setdefault(row["w_v"], {}).setdefault(term, []).append(weights["w" + term[1:]] * beat[term])
    print(f"beat duration bounds {lo:.3f}-{hi:.3f} s: frequencies {1 / hi:.2f}-{1 / lo:.2f} Hz; cases at a bound: {at_bound}")
    for w_v, by_term in terms.items():
        print(f"w_v {w_v:g}: mean weighted terms " + ", ".join(f"{k} {np.mean(v):.3f}" for k, v in by_term.items()))
    beat = tethered_forces("eagle")
    eagle_lift = load_bird_lift()
    for x3 in (10.0, 12.5, 15.0, 20.0):
        print(f"default beat tethered at cruise speed, x3 {x3:g} deg: lift/weight {beat.with_curves(lift=eagle_lift.with_point(3, angle_deg=x3)).lift_to_weight:.2f}")
    steady = t[t["w_v"] > 1].groupby(["lift.x3_deg", "w_v"])[f].std()
    sd_steady = float(np.sqrt((steady**2).mean()))
    for label, sigma in ((f"all settings, sd {sd:.2f} Hz", sd), (f"w_v 10 and 100 only, sd {sd_steady:.2f} Hz", sd_steady)):
        for effect in (0.1, 0.2):
            n = math.ceil(2 * (1.96 + 0.84) ** 2 * sigma**2 / effect**2)  # two means apart by `effect`, 5 % significance, 80 % power
            cases = 4 * 3 * n
            hours = cases * t["wall_time_s"].median() / 3600
            print(f"to tell two settings' mean frequencies {effect} Hz apart ({label}; 5 % level, 80 % power): {n} seeds per setting, "
                  f"{cases} cases for this grid: {hours:.1f} h on one core, {hours / 2:.1f} h on two, {60 * hours / 32:.0f} min on 32 workers")


def load_bird_lift():
    from workbench.birds import load_bird

    return load_bird("eagle").lift


SECTIONS = {f"L{n:02d}": f for n, f in enumerate(
    (lesson_01, lesson_02, lesson_03, lesson_04, lesson_05, lesson_06, lesson_07, lesson_08, lesson_09, lesson_10, lesson_11, lesson_12), start=1)}


def main(argv):
    unknown = [a for a in argv if a not in SECTIONS]
    if unknown:
        raise SystemExit(f"unknown section(s) {unknown}; choose from {', '.join(SECTIONS)}")
    for key in argv or SECTIONS:
        print(f"== {key}")
        SECTIONS[key]()


if __name__ == "__main__":
    main(sys.argv[1:])
