"""The skeleton and feather figures and apps (workbench.viz.bird): what is drawn is the model's, and it moves.

Figure 2 (the skeleton, its joint limits on the sliders), the steady bend and
twist of the feathers (§4, Figure 3) and the overlap polygons (§4.4,
Figure 7). Each check reads the drawn data back from the figure's artists
and compares it with the physics modules, computed independently here.
"""

from __future__ import annotations

import math
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from widget_checks import assert_slider_tracks  # noqa: E402
from workbench import aero  # noqa: E402
from workbench.birds import available_birds, load_bird  # noqa: E402
from workbench.errors import ParameterError  # noqa: E402
from workbench.skeleton import LINKS  # noqa: E402
from workbench.viz import bird as vb  # noqa: E402
from workbench.viz import bird_pose, feather_states  # noqa: E402
from workbench.wingbeat import CONTROLLED_DOFS, joint_drive  # noqa: E402

BIRDS = available_birds()
HAND_LEFT = LINKS.index("hand_left") - 1  # drawn bones leave out the trunk
HAND_RIGHT = LINKS.index("hand_right") - 1


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _top_view_bones(panels):
    """The bones drawn in the three-view's first panel (top view), as (n, 2, 2) arrays."""
    _, _, bones, _, _, _, _ = panels["three"].items[0]
    return np.array(bones.get_segments())


def _front_view_bones(panels):
    _, _, bones, _, _, _, _ = panels["three"].items[1]
    return np.array(bones.get_segments())


#: Every public name of workbench.viz.bird before it was split by concern (lessons and users import them from there).
BIRD_NAMES = (
    "APP_DPI AXIS_COLORS BONE_COLORS DOWNSTROKE_COLOR REST_COLOR ROW_COLORS ROW_EDGES TRUNK_COLOR TRUNK_ROTATIONS "
    "UPSTROKE_COLOR BendingPanel BirdModels BirdPose FeatherScene FeatherStream LimitsPanel OverlapPanel ScaleCurvePanel "
    "SectionPanel SectionPlane Skeleton3DPanel SteadyFeathers ThreeViewPanel TwistBarsPanel bird_models explore_feathers "
    "explore_skeleton feather_choices feather_scene feather_steady_state feather_stream overlap_scale_curve "
    "plot_feather_bending plot_overlap_areas plot_primary_twist plot_skeleton pose_angles primary_sections rest_angles "
    "section_plane skeleton_pose stream_pose stream_velocity trunk_quaternion"
).split()


def test_the_bird_module_keeps_every_public_name():
    assert sorted(vb.__all__) == sorted(BIRD_NAMES)
    missing = [name for name in BIRD_NAMES if not hasattr(vb, name)]
    assert not missing, missing


# --- Figure 2 ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_skeleton_figure_draws_the_models_pose(name):
    fig = vb.plot_skeleton(name, view="both")
    panels = fig.bird_panels
    assert set(panels) == {"3d", "limits", "three"}
    models = vb.bird_models(name)
    pose = vb.skeleton_pose(name)
    # Top view: (-y, x) of every bone but the trunk, from the skeleton's forward kinematics.
    poses = models.skeleton.link_poses(pose.q)
    expected = np.array([[[-p.origin[1], p.origin[0]], [-p.tip[1], p.tip[0]]] for n, p in poses.items() if n != "trunk"])
    np.testing.assert_allclose(_top_view_bones(panels), expected, atol=1e-12)
    # Every vane segment of the bird is drawn, in 3D and in each view.
    fig.canvas.draw()  # projects the 3D collections
    n_segments = models.feathers.n_segments
    assert sum(len(c.get_paths()) for c in panels["3d"].rows.values()) == n_segments
    for rows, *_ in panels["three"].items:
        assert sum(len(c.get_paths()) for c in rows.values()) == n_segments
    # 14 joints, each with a unit axis.
    assert pose.joints.shape == (14, 3)
    np.testing.assert_allclose(np.linalg.norm(pose.joint_axes, axis=1), 1.0)


def test_limits_gauge_shows_the_bird_files_limits():
    bird = load_bird("eagle")
    fig = vb.plot_skeleton(bird, view="3d")
    gauge = fig.bird_panels["limits"]
    bars = gauge.bars.get_segments()
    for i, dof in enumerate(CONTROLLED_DOFS):
        lo, hi = getattr(bird.limits, joint_drive(dof).limit_field)
        assert bars[i][:, 0] == pytest.approx([math.degrees(lo), math.degrees(hi)])
    # The rest pose: elbow and wrist at their upper (spread) limits, shown by the dots.
    dots_x, _ = gauge.dots.get_data()
    i = CONTROLLED_DOFS.index("elbow_bend_left")
    assert dots_x[i] == pytest.approx(math.degrees(bird.limits.elbow_bend[1]))


def test_skeleton_refuses_bad_input():
    with pytest.raises(ParameterError, match="elbow_bend_left"):
        vb.plot_skeleton("eagle", angles={"elbow_bend_left": 0.0})  # straight: outside [-140, -20] deg
    with pytest.raises(ParameterError, match="DOF names"):
        vb.plot_skeleton("eagle", angles={"knee": 0.1})
    with pytest.raises(ParameterError, match="angles.shape"):
        vb.skeleton_pose("eagle", angles=np.zeros(14))
    with pytest.raises(ParameterError, match="view"):
        vb.plot_skeleton("eagle", view="4d")
    with pytest.raises(ParameterError, match="roll"):
        vb.trunk_quaternion(float("nan"))
    with pytest.raises(ParameterError, match="bird"):
        vb.bird_models(42)


def test_shoulder_slider_moves_the_wing_tip_and_nothing_else():
    app = vb.explore_skeleton("eagle")
    before_top, before_front = _top_view_bones(app.panels), _front_view_bones(app.panels)
    before_3d = np.array(app.panels["3d"].bones._segments3d)
    png = app.png
    app.controls["shoulder_dihedral_left"].value = 40.0
    front = _front_view_bones(app.panels)
    # The left hand rises (front view: vertical = z); the right wing stays where it was.
    assert front[HAND_LEFT, 1, 1] > before_front[HAND_LEFT, 1, 1] + 0.1
    np.testing.assert_allclose(front[HAND_RIGHT], before_front[HAND_RIGHT])
    after_3d = np.array(app.panels["3d"].bones._segments3d)
    assert after_3d[HAND_LEFT, 1, 2] > before_3d[HAND_LEFT, 1, 2] + 0.1
    # The tip moves on a circle about the shoulder's dihedral axis (x): its distance from that axis is kept.
    shoulder = np.array(load_bird("eagle").skeleton.trunk.shoulder)
    r = lambda tip: np.hypot(*(tip - shoulder)[1:])  # noqa: E731
    assert r(after_3d[HAND_LEFT, 1]) == pytest.approx(r(before_3d[HAND_LEFT, 1]), rel=1e-9)
    assert not np.allclose(_top_view_bones(app.panels), before_top)
    assert app.png != png and app.status.value == ""
    # The gauge's dot follows the slider.
    dots_x, _ = app.panels["limits"].dots.get_data()
    assert dots_x[CONTROLLED_DOFS.index("shoulder_dihedral_left")] == pytest.approx(40.0)


def test_trunk_sliders_rotate_the_whole_bird():
    app = vb.explore_skeleton("eagle")
    before = np.array(app.panels["3d"].bones._segments3d)
    app.controls["trunk_yaw"].value = 90.0  # turn left by a quarter: forward (x) becomes left (y)
    after = np.array(app.panels["3d"].bones._segments3d)
    rotate = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(after, before @ rotate.T, atol=1e-9)


def test_slider_ranges_are_the_bird_files_joint_limits(tmp_path):
    """A bird file with its own limits: every slider's ends are that file's numbers."""
    with open(load_bird("eagle").path, encoding="utf-8") as file:
        text = file.read()
    text = text.replace("shoulder_dihedral = { value = [-50, 70]", "shoulder_dihedral = { value = [-45, 65]")
    text = text.replace("wrist_bend = { value = [-160, -5]", "wrist_bend = { value = [-150, -10]")
    path = tmp_path / "narrow.toml"
    path.write_text(text)
    bird = load_bird(path)
    app = vb.explore_skeleton(path)
    for dof in CONTROLLED_DOFS:
        lo, hi = getattr(bird.limits, joint_drive(dof).limit_field)
        slider = app.controls[dof]
        assert (slider.min, slider.max) == pytest.approx((math.degrees(lo), math.degrees(hi))), dof
        assert f"[{math.degrees(lo):.0f}°, {math.degrees(hi):.0f}°]" in slider.description
    assert app.controls["shoulder_dihedral_left"].min == pytest.approx(-45.0)
    assert app.controls["wrist_bend_right"].max == pytest.approx(-10.0)
    for dof in vb.TRUNK_ROTATIONS:
        assert (app.controls[dof].min, app.controls[dof].max) == (-180.0, 180.0)


def test_mirror_makes_the_right_wing_follow_the_left():
    app = vb.explore_skeleton("eagle")
    app.controls["mirror"].value = True
    assert app.controls["elbow_bend_right"].disabled
    app.controls["elbow_bend_left"].value = -90.0
    assert app.controls["elbow_bend_right"].value == -90.0
    front = _front_view_bones(app.panels)
    # Mirror images across the x-z plane: front view (y, z) -> (-y, z).
    np.testing.assert_allclose(front[HAND_RIGHT] * [-1.0, 1.0], front[HAND_LEFT], atol=1e-12)


def test_bird_dropdown_redraws_another_bird():
    app = vb.explore_skeleton("eagle")
    eagle_span = np.ptp(_top_view_bones(app.panels)[..., 0])
    app.controls["bird"].value = "sparrow"
    sparrow_span = np.ptp(_top_view_bones(app.panels)[..., 0])
    assert app.models.bird.name == "sparrow" and sparrow_span < 0.5 * eagle_span
    assert app.panels["three"].axes[0].get_xlim()[1] == pytest.approx(bird_pose.bird_reach(vb.bird_models("sparrow")))


# --- feathers: bending ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_steady_bend_is_a_steady_state_of_the_models_law(name):
    models = vb.bird_models(name)
    steady = vb.feather_steady_state(name, angle_deg=10.0)
    # The library's own numpy rates at that state: every bend and twist rate is ~0.
    _, rate = models.feathers.wrenches(steady.q, np.zeros(models.skeleton.nv), steady.tail_spread, steady.state, steady.wind)
    assert np.abs(rate).max() < 1e-6
    assert np.abs(steady.state).max() > math.radians(0.5)  # and it is loaded, not the trivial zero
    # What the figure draws is that state's geometry.
    fig = vb.plot_feather_bending(name, feather="primary_10", angle_deg=10.0)
    panel = fig.bird_panels["bending"]
    g = models.feathers.geometry(steady.q, steady.tail_spread, steady.state)
    rest = models.feathers.geometry(steady.q, steady.tail_spread, models.feathers.initial_state())
    root, e, n = feather_states.side_frame(rest, "primaries_left", 9)
    shaft = g.shafts["primaries_left"][9]
    np.testing.assert_allclose(np.column_stack(panel.down.get_data()), 100.0 * (shaft - root) @ np.stack([e, n], axis=1), atol=1e-9)


def test_steady_state_is_where_the_law_relaxes_to():
    """Explicit Euler of the model's law from unloaded feathers (the simulator's path) ends at the solver's state."""
    models = vb.bird_models("eagle")
    steady = vb.feather_steady_state("eagle", angle_deg=10.0)
    x = models.feathers.initial_state()
    v = np.zeros(models.skeleton.nv)
    dt = models.bird.time_step
    for _ in range(300):  # 30 time constants of the feather law
        _, rate = models.feathers.wrenches(steady.q, v, steady.tail_spread, x, steady.wind)
        x = x + dt * rate
    np.testing.assert_allclose(x, steady.state, atol=1e-6)


@pytest.mark.parametrize("name", BIRDS)
def test_bend_grows_with_airspeed(name):
    models = vb.bird_models(name)
    cruise = models.bird.reference.cruise_speed
    names = models.feathers.state_names
    tips = []
    for speed in (0.0, 0.5 * cruise, cruise, 1.5 * cruise):
        x = vb.feather_steady_state(name, speed=speed, angle_deg=10.0).state
        tips.append(sum(x[names.index(f"primary_10_left.bend_{j + 1}")] for j in range(models.feathers.segments)))
    assert tips[0] == 0.0
    assert tips[1] < tips[2] < tips[3]


def test_speed_slider_bends_the_drawn_feather_further():
    app = vb.explore_feathers("eagle")
    tip = lambda: app.panels["bending"].down.get_ydata()[-1]  # noqa: E731
    before, png = tip(), app.png
    app.controls["speed"].value = app.controls["speed"].value + 3.0
    assert tip() > before + 0.2  # cm
    assert app.png != png and app.status.value == ""
    # The drawn bend is a steady state of the law at the slider's stream.
    s = app.scene.down
    assert s.wind == pytest.approx(vb.stream_velocity(app.controls["speed"].value, app.controls["angle"].value))
    models = app.models
    _, rate = models.feathers.wrenches(s.q, np.zeros(models.skeleton.nv), s.tail_spread, s.state, s.wind)
    assert np.abs(rate).max() < 1e-6


def test_feather_dropdown_draws_the_chosen_feather():
    app = vb.explore_feathers("eagle")
    app.controls["feather"].value = "secondary_3"
    panel = app.panels["bending"]
    length = load_bird("eagle").feathers.row("secondaries").lengths[2]
    assert panel.rest.get_xdata()[-1] == pytest.approx(100.0 * length)
    assert "secondary 3" in panel.ax.get_title()


# --- feathers: twist (Figure 3) ----------------------------------------------------------------


@pytest.mark.parametrize("name", BIRDS)
def test_primaries_twist_in_opposite_senses_on_the_two_strokes(name):
    fig = vb.plot_primary_twist(name, angle_deg=20.0)
    bars = fig.bird_panels["twist"]
    models = vb.bird_models(name)
    n = models.feathers.feather_count["primaries"]
    down = vb.feather_steady_state(name, angle_deg=20.0)
    up = vb.feather_steady_state(name, angle_deg=-20.0)
    names = models.feathers.state_names
    psi_down = np.array([down.state[names.index(f"primary_{k}_left.twist")] for k in range(1, n + 1)])
    psi_up = np.array([up.state[names.index(f"primary_{k}_left.twist")] for k in range(1, n + 1)])
    # The centre of pressure behind the shaft (§4, Figure 3): air from below twists the leading edge
    # down, air from above twists it up; both unload the vane.
    assert np.all(psi_down < 0) and np.all(psi_up > 0)
    np.testing.assert_allclose([b.get_height() for b in bars.down], np.degrees(psi_down))
    np.testing.assert_allclose([b.get_height() for b in bars.up], np.degrees(psi_up))


def test_section_slots_measure_the_gap_between_neighbouring_vanes():
    scene = vb.feather_scene("eagle", angle_deg=20.0, feather="primary_7")
    rest_sections, rest_slots = vb.primary_sections(scene.rest, scene.plane)
    sections, slots = vb.primary_sections(scene.up.geometry, scene.plane)
    # The plane cuts p7 through its middle, across its full width.
    width = load_bird("eagle").feathers.row("primaries").widths[6]
    assert np.linalg.norm(rest_sections[6][1] - rest_sections[6][0]) == pytest.approx(width, rel=1e-6)
    # Loaded (bent, twisted), the slots are not those of the unloaded vanes (which way they move at this
    # cut depends on the bends as well as the twist: the model's feathers never touch).
    assert np.abs(np.array(list(slots.values())) - np.array(list(rest_slots.values()))).max() > 1e-3
    # A slot is a distance between chords: check one by brute force.
    (i, j), w = next(iter(slots.items()))
    a, b = sections[i], sections[j]
    t = np.linspace(0.0, 1.0, 801)
    pa, pb = a[0] + t[:, None] * (a[1] - a[0]), b[0] + t[:, None] * (b[1] - b[0])
    brute = np.min(np.linalg.norm(pa[:, None] - pb[None], axis=-1))
    assert w == pytest.approx(brute, abs=2e-4)
    assert feather_states.segment_distance(np.array([[0, 0], [2, 0]]), np.array([[1, -1], [1, 1]])) == 0.0  # crossing


# --- feathers: overlap (Figure 7) ------------------------------------------------------------------


def _shoelace(quad):
    x, y = quad[:, 0], quad[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("name", BIRDS)
def test_overlap_polygons_areas_and_scales_as_the_wing_folds(name):
    bird = load_bird(name)
    scales = {}
    for spread in (1.0, 0.5, 0.0):
        fig = vb.plot_overlap_areas(name, spread=spread)
        panel = fig.bird_panels["overlap"]
        for row in ("primaries", "secondaries"):
            # The drawn polygons (top view of a level wing) add up to the model's a_p / a_s ...
            drawn = sum(_shoelace(p.vertices[:4]) for p in panel.polygons[row].get_paths())
            g = vb.bird_models(name).feathers.geometry(vb.stream_pose(name, spread), 0.5, vb.bird_models(name).feathers.initial_state())
            assert drawn == pytest.approx(g.areas[f"{row}_left"], rel=1e-9)
            assert drawn == pytest.approx(aero.wing_area(g.roots[f"{row}_left"], g.tips[f"{row}_left"]), rel=1e-9)
            # ... and the scale is a / (sum of the feathers' areas, width x length from the bird file), §4.4.
            p = bird.feathers.row(row)
            total = float(np.dot(p.widths, p.lengths))
            assert g.scales[f"{row}_left"] == pytest.approx(drawn / total, rel=1e-9)
            assert f"s = {drawn / total:.3f}" in panel.summary
            scales[(row, spread)] = drawn / total
        plt.close(fig)
    # Folding slides the feathers over each other: the covered area shrinks faster than the feathers' own.
    for row in ("primaries", "secondaries"):
        assert scales[(row, 1.0)] > scales[(row, 0.5)] > scales[(row, 0.0)] > 0.0
    spreads, s_p, s_s = vb.overlap_scale_curve(name, [0.0, 0.5, 1.0])
    assert s_p == pytest.approx([scales[("primaries", s)] for s in (0.0, 0.5, 1.0)])


def test_spread_slider_redraws_figure_7():
    app = vb.explore_feathers("eagle")
    area = lambda: sum(_shoelace(p.vertices[:4]) for p in app.panels["overlap"].polygons["primaries"].get_paths())  # noqa: E731
    spread_area = area()
    app.controls["spread"].value = 0.3
    assert area() < 0.8 * spread_area
    x, y = app.panels["scales"].now.get_data()
    assert x[0] == pytest.approx(0.3) and y[0] == pytest.approx(app.scene.rest.scales["primaries_left"])
    assert re.search(r"a_p = 0\.\d{4}", app.readout.value)


def test_bird_dropdown_of_the_feather_app():
    app = vb.explore_feathers("eagle")
    app.controls["bird"].value = "raven"
    raven = load_bird("raven")
    assert app.controls["speed"].max == pytest.approx(round(2.0 * raven.reference.cruise_speed, 1))
    secondaries = [n for _, n in app.controls["feather"].options if n.startswith("secondary_")]
    assert len(secondaries) == raven.feathers.row("secondaries").count
    assert app.scene.models.bird.name == "raven" and app.status.value == ""


def test_feathers_refuse_bad_input():
    with pytest.raises(ParameterError, match="speed"):
        vb.feather_steady_state("eagle", speed=-1.0)
    with pytest.raises(ParameterError, match="angle_deg"):
        vb.feather_steady_state("eagle", angle_deg=120.0)
    with pytest.raises(ParameterError, match="spread"):
        vb.feather_steady_state("eagle", spread=1.5)
    with pytest.raises(ParameterError, match="feather"):
        vb.plot_feather_bending("eagle", feather="primary_99")
    with pytest.raises(ParameterError, match="angle_deg"):
        vb.plot_primary_twist("eagle", angle_deg=-10.0)  # the size of the angle; the strokes give the sign
    with pytest.raises(ParameterError, match="feather_index"):
        vb.section_plane(vb.feather_scene("eagle").rest, 40)


@pytest.mark.parametrize("make", ["explore_skeleton", "explore_feathers"])
def test_bird_apps_text_is_readable_on_screen(make, capsys):
    """Lessons 05 and 06: every text of the app's figure shows at >= 9 points (issue 14: they read as 4.5-5)."""
    from workbench.viz.apps import MIN_TEXT_PT, small_texts

    app = getattr(vb, make)("eagle")
    assert small_texts(app.figure) == [], f"texts below {MIN_TEXT_PT} pt on screen"
    app.controls["bird"].value = "sparrow"  # a new bird rebuilds the axes and their texts
    assert app.status.value == ""
    assert small_texts(app.figure) == []
    capsys.readouterr()


def test_feather_readout_is_readable():
    app = vb.explore_feathers("eagle")
    size = re.search(r"font-size:(\d+)px", app.readout.value)
    assert size and int(size.group(1)) * 72 / 96 >= 9.0  # CSS px to pt


def test_skeleton_app_sliders_keep_a_draggable_track(capsys):
    """Lesson 05's 18 sliders: label, a track of >= 200 px, readout (issue 14: three columns left 114 px tracks)."""
    from workbench.viz.bird import explore_skeleton

    assert_slider_tracks(explore_skeleton("eagle").controls.values(), count=18)
    capsys.readouterr()
