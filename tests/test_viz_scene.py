"""The pyvista scene of the bird (workbench.viz.scene): meshes that follow the model, pictures that show a bird.

Rendering runs off-screen through EGL (``scripts/install-system.sh``). Where
it cannot, these tests are skipped, except under CI (``CI=true``), where
they fail: CI must never pass by skipping its pictures.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image  # imageio's dependency

from workbench import simulate
from workbench.errors import ParameterError
from workbench.skeleton import LINKS, neutral_state
from workbench.viz import scene
from workbench.wingbeat import targets

BIRDS = ("eagle", "raven", "sparrow")

_PROBE = "import pyvista as pv; p = pv.Plotter(off_screen=True, window_size=[64, 64]); p.add_mesh(pv.Sphere()); p.screenshot({path!r}); p.close()"


@pytest.fixture(scope="module")
def can_render(tmp_path_factory):
    """Off-screen rendering works here (probed in a child process: a missing EGL can crash VTK)."""
    path = tmp_path_factory.mktemp("probe") / "sphere.png"
    env = {**os.environ, "VTK_DEFAULT_OPENGL_WINDOW": os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")}
    result = subprocess.run([sys.executable, "-c", _PROBE.format(path=str(path))], capture_output=True, text=True, timeout=120, env=env)
    if result.returncode != 0 or not path.is_file():
        message = f"off-screen rendering does not work here (run `bash scripts/install-system.sh`): {result.stderr[-500:]}"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture(scope="module")
def sims():
    return {name: simulate.build(name, mode="numpy") for name in BIRDS}


def beat_state(sim, fraction):
    """The state on the default beat's pattern at ``fraction`` of the beat, at cruise speed."""
    beat = sim.bird.default_wingbeat()
    return sim.initial_state(angles=targets(beat, fraction * beat.duration, sim.bird.limits).q)


def bird_pixels(path):
    """A mask of the pixels that are bird, not sky: the bird is brown/beige (red > blue), the sky blue-white (blue > red)."""
    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=int)
    return rgb[..., 0] > rgb[..., 2] + 12, rgb


# --- meshes ---------------------------------------------------------------------------------


def test_feather_meshes_are_the_feather_models_corners_bent_and_twisted(sims):
    sim = sims["raven"]
    x = beat_state(sim, 0.3)
    x[42:] = np.random.default_rng(1).uniform(-0.2, 0.2, sim.feathers.n_states)  # bent and twisted
    q, spread = x[:21], x[41]
    geometry = sim.feathers.geometry(q, spread, x[42:])
    meshes = scene.bird_meshes(sim, x, color_by="bend")
    for group, corners in geometry.corners.items():
        F, K = corners.shape[:2]
        mesh = meshes[group]
        assert mesh.n_cells == F * K
        np.testing.assert_allclose(mesh.points, corners.reshape(-1, 3), atol=1e-6)
        # The first quad is the root segment of the first feather, corners in FeatherGeometry's order.
        np.testing.assert_allclose(mesh.get_cell(0).points, corners[0, 0], atol=1e-6)
    # "bend" colours each segment by its own bend angle, read back from the state's names.
    names = sim.feathers.state_names
    i = names.index("primary_3_left.bend_2")
    F, K = geometry.corners["primaries_left"].shape[:2]
    assert meshes["primaries_left"].cell_data["value"][2 * K + 1] == pytest.approx(math.degrees(x[42 + i]))
    # A straight (unloaded) feather state gives other corners: the bend is in the picture.
    straight = scene.bird_meshes(sim, np.concatenate([x[:42], np.zeros(sim.feathers.n_states)]))
    assert np.abs(straight["primaries_left"].points - meshes["primaries_left"].points).max() > 1e-3


def test_link_meshes_sit_on_the_link_poses(sims):
    sim = sims["eagle"]
    x = beat_state(sim, 0.6)
    poses = sim.skeleton.link_poses(x[:21])
    meshes = scene.bird_meshes(sim, x)
    assert set(LINKS) <= set(meshes) and {"head", "beak"} <= set(meshes)
    for link in LINKS[1:]:
        pose, mesh = poses[link], meshes[link]
        # Every point of the tube lies within its radius of the bone segment origin -> tip.
        d = pose.tip - pose.origin
        s = np.clip((mesh.points - pose.origin) @ d / (d @ d), 0.0, 1.0)
        distance = np.linalg.norm(mesh.points - (pose.origin + s[:, None] * d), axis=1)
        radius = distance.max()
        assert 0 < radius < 0.3 * np.linalg.norm(d) + 0.02, link
        assert np.linalg.norm(mesh.points - pose.tip, axis=1).min() < 1.01 * radius  # reaches the tip
    trunk = meshes["trunk"]
    np.testing.assert_allclose(trunk.points.mean(axis=0), x[:3], atol=0.02 * sim.skeleton.lengths["trunk"])


def test_load_colouring_uses_the_given_per_segment_loads(sims):
    sim = sims["sparrow"]
    x = beat_state(sim, 0.1)
    corners = sim.feathers.geometry(x[:21], x[41], x[42:]).corners
    rng = np.random.default_rng(2)
    loads = {g: rng.normal(size=c.shape[:2] + (3,)) for g, c in corners.items()}
    meshes = scene.bird_meshes(sim, x, color_by="load", loads=loads)
    for g in corners:
        np.testing.assert_allclose(meshes[g].cell_data["value"], np.linalg.norm(loads[g], axis=-1).ravel())
    # The feather model's own per-segment loads colour each segment by its whole force |lift + drag|.
    segment_loads = sim.feathers.segment_loads(x[:21], x[21:41], x[41], x[42:], (0.0, 0.0, 0.0))
    meshes = scene.bird_meshes(sim, x, color_by="load", loads=segment_loads)
    for g, load in segment_loads.items():
        np.testing.assert_allclose(meshes[g].cell_data["value"], np.linalg.norm(load.lift + load.drag, axis=-1).ravel())
    assert max(m.cell_data["value"].max() for g, m in meshes.items() if g in corners) > 0
    del loads["rectrices_right"]
    with pytest.raises(ParameterError, match=r"loads\['rectrices_right'\]"):
        scene.bird_meshes(sim, x, color_by="load", loads=loads)


def test_wing_tip_paths_are_the_outermost_primaries_and_mirror_each_other(sims):
    sim = sims["eagle"]
    traj = sim.simulate(sim.bird.default_wingbeat(), x0=beat_state(sim, 0.0), duration=12 * sim.dt)
    paths = scene.wingtip_paths(sim, traj, every=5)
    np.testing.assert_allclose(paths["times"], traj.times[[0, 5, 10, 12]])
    left, right = paths["wingtip_left"], paths["wingtip_right"]
    np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-9)  # a symmetric beat
    np.testing.assert_allclose(paths["trunk"], traj.position[[0, 5, 10, 12]])
    # The wing tip is the feather tip farthest from the shoulder with the wing spread, the same feather all along.
    q, _, spread = neutral_state(sim.skeleton)
    spread_tips = sim.feathers.geometry(q, spread, sim.feathers.initial_state()).tips
    shoulder = sim.skeleton.link_poses(q)["upper_arm_left"].origin
    reach = {g: np.linalg.norm(spread_tips[g] - shoulder, axis=1) for g in ("primaries_left", "secondaries_left")}
    tip = int(np.argmax(reach["primaries_left"]))
    assert reach["primaries_left"][tip] > max(np.delete(reach["primaries_left"], tip).max(), reach["secondaries_left"].max())
    for row, k in enumerate([0, 5, 10, 12]):
        tips = sim.feathers.geometry(traj.q[k], traj.states[k, 41], traj.feather_states[k]).tips
        np.testing.assert_allclose(left[row], tips["primaries_left"][tip])


# --- pictures ----------------------------------------------------------------------------------


@pytest.mark.parametrize("bird", BIRDS)
def test_a_still_shows_the_bird_in_the_middle_and_changes_with_the_state(can_render, sims, tmp_path, bird):
    sim = sims[bird]
    up, down = tmp_path / "upstroke.png", tmp_path / "downstroke.png"
    assert scene.render_bird(sim, beat_state(sim, 0.0), up, window_size=(400, 300)) == up
    scene.render_bird(sim, beat_state(sim, 0.4), down, window_size=(400, 300))
    mask, rgb = bird_pixels(up)
    assert rgb.shape == (300, 400, 3)
    # The sky is blue-white everywhere the bird is not.
    assert (rgb[~mask][:, 2] >= rgb[~mask][:, 0]).mean() > 0.99
    share = mask.mean()
    assert 0.03 < share < 0.6, f"bird covers {share:.1%} of the picture"
    rows, cols = np.nonzero(mask)
    assert abs(rows.mean() - 150) < 60 and abs(cols.mean() - 200) < 80, "the bird is not in the middle"
    assert mask[100:200, 130:270].any(), "nothing of the bird in the centre"
    # Dark flight feathers and the lighter bones are both there.
    bird_rgb = rgb[mask]
    assert (bird_rgb.sum(axis=1) < 200).mean() > 0.1 and (bird_rgb.sum(axis=1) > 450).any()
    other, _ = bird_pixels(down)
    assert (mask != other).mean() > 0.01, "two different wing poses gave the same picture"


def test_bend_colouring_adds_a_colour_bar(can_render, sims, tmp_path):
    sim = sims["raven"]
    x = beat_state(sim, 0.3)
    x[42:] = 0.1
    plain, bent = tmp_path / "plain.png", tmp_path / "bent.png"
    scene.render_bird(sim, x, plain, window_size=(400, 300))
    scene.render_bird(sim, x, bent, window_size=(400, 300), color_by="bend")
    a = np.asarray(Image.open(plain).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(bent).convert("RGB"), dtype=int)
    assert np.abs(a - b).sum(axis=2).astype(bool).mean() > 0.01


@pytest.fixture(scope="module")
def short_flight(sims):
    """40 numpy steps of the eagle's default beat from cruise."""
    sim = sims["eagle"]
    return sim, sim.simulate(sim.bird.default_wingbeat(), x0=beat_state(sim, 0.0), duration=40 * sim.dt)


def test_a_gif_has_one_frame_per_every_steps_and_shows_the_trails(can_render, short_flight, tmp_path):
    sim, traj = short_flight
    path = scene.animate_flight(sim, traj, tmp_path / "flight.gif", every=8, fps=10, window_size=(320, 240))
    gif = Image.open(path)
    assert gif.n_frames == math.ceil(len(traj.times) / 8) == 6
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"), dtype=int)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=int)
    assert np.abs(first - last).sum(axis=2).astype(bool).mean() > 0.01

    def near(rgb, color):
        target = np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)])
        return (np.abs(rgb - target).sum(axis=2) < 60).sum()

    # The wing tips' trails grow: their colours appear by the last frame.
    for key in ("wingtip_left", "wingtip_right"):
        assert near(last, scene.TRAIL_COLORS[key]) > near(first, scene.TRAIL_COLORS[key]) + 20, key


def test_frames_follow_the_wing_pose(can_render, sims, tmp_path):
    """A bird flapping in place (trunk fixed, so the camera stands still; no trails): only the wings change the frames."""
    sim = sims["raven"]
    states = np.array([beat_state(sim, f) for f in (0.0, 0.4, 0.0)])  # (a GIF merges identical consecutive frames)
    traj = simulate.Trajectory(np.arange(3) * sim.dt, states, sim.names, np.zeros((2, 3)))
    gif = Image.open(scene.animate_flight(sim, traj, tmp_path / "flap.gif", every=1, trails=False, window_size=(320, 240)))
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=int)[30:])  # below the time label
    assert len(frames) == 3
    changed = lambda a, b: (np.abs(a - b).sum(axis=2) > 60).mean()  # noqa: E731  (beyond the GIF palette's noise)
    assert changed(frames[0], frames[2]) < 0.005, "the same state drew two different frames"
    assert changed(frames[0], frames[1]) > 0.02, "the wings did not move"


def test_an_mp4_has_the_right_frame_count(can_render, short_flight, tmp_path):
    import imageio_ffmpeg  # a runtime dependency, like pyvista: missing is a failure, not a skip

    sim, traj = short_flight
    path = scene.animate_flight(sim, traj, tmp_path / "flight.mp4", every=5, fps=20, window_size=(320, 240))
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == math.ceil(len(traj.times) / 5) == 9
    assert seconds == pytest.approx(9 / 20, abs=0.06)


def test_the_default_frame_step_plays_slowdown_times_slower(can_render, short_flight, tmp_path):
    sim, traj = short_flight  # 41 states of 1 ms: at 20 fps and slowdown 5, one frame per 10 steps
    path = scene.animate_flight(sim, traj, tmp_path / "slow.gif", fps=20, slowdown=5, window_size=(160, 128), trails=False)
    assert Image.open(path).n_frames == 5


def test_the_desired_path_is_drawn_from_the_first_frame(can_render, short_flight, tmp_path):
    from workbench.path import FlightPath

    sim, traj = short_flight
    start, end = traj.position[0], traj.position[-1]
    ahead = (end - start) / np.linalg.norm(end - start)
    points = start + np.outer(np.linspace(-3.0, 12.0, 6), ahead)  # a straight path through the flight and far ahead
    desired = FlightPath(points, np.full(len(points), 10.0))

    def first_frame(name, **options):
        gif = Image.open(scene.animate_flight(sim, traj, tmp_path / name, every=40, trails=False, window_size=(320, 240), **options))
        return np.asarray(gif.convert("RGB"), dtype=int)[30:]  # below the time label

    def dark(rgb):
        return (rgb.sum(axis=2) < 3 * 0x40).sum()

    plain, with_path = first_frame("plain.gif"), first_frame("path.gif", desired_path=desired)
    assert dark(with_path) > dark(plain) + 30, "the dashed path added no dark pixels"
    assert dark(first_frame("points.gif", desired_path=desired.sample(50))) > dark(plain) + 30  # points work too
    with pytest.raises(ParameterError, match="desired_path"):
        scene.animate_flight(sim, traj, tmp_path / "bad.gif", desired_path=np.zeros((5, 2)))


# --- bad input -----------------------------------------------------------------------------------


def test_bad_input_names_the_parameter(sims, tmp_path):
    sim = sims["eagle"]
    x = beat_state(sim, 0.0)
    traj = simulate.Trajectory(np.array([0.0]), x[None], sim.names, np.zeros((0, 3)))
    cases = [
        (lambda: scene.bird_meshes(sim, x[:-1]), "state.shape"),
        (lambda: scene.bird_meshes(sim, np.where(np.arange(x.size) == 5, np.nan, x)), r"state\[5\]"),
        (lambda: scene.bird_meshes(sim, x, color_by="speed"), "color_by"),
        (lambda: scene.bird_meshes(sim, x, color_by="load"), "loads"),
        (lambda: scene.bird_meshes(42, x), "bird"),
        (lambda: scene.render_bird(sim, x, tmp_path / "bird.jpg"), "path"),
        (lambda: scene.bird_scene(sim, x, view="under"), "view"),
        (lambda: scene.bird_scene(sim, x, zoom=0), "zoom"),
        (lambda: scene.bird_scene(sim, x, window_size=(10, 10)), "window_size"),
        (lambda: scene.animate_flight(sim, traj, tmp_path / "flight.avi"), "path"),
        (lambda: scene.animate_flight(sim, traj, tmp_path / "flight.mp4", window_size=(330, 240)), "window_size"),
        (lambda: scene.animate_flight(sim, traj, tmp_path / "flight.gif", every=0), "every"),
        (lambda: scene.animate_flight(sim, traj, tmp_path / "flight.gif", fps=-1), "fps"),
        (lambda: scene.animate_flight(sim, traj, tmp_path / "flight.gif", trails="yes"), "trails"),
        (lambda: scene.animate_flight(sim, type("T", (), {"times": [0.0], "states": [x[:-3]]})(), tmp_path / "f.gif"), "trajectory.states.shape"),
        (lambda: scene.interactive(sim, x, backend="vnc"), "backend"),
        (lambda: scene.show_animation(tmp_path / "missing.mp4"), "path"),
    ]
    for call, parameter in cases:
        with pytest.raises(ParameterError, match=parameter):
            call()
    assert not list(tmp_path.iterdir()), "a rejected call wrote a file"


def test_a_configuration_alone_draws_unloaded_feathers(sims):
    sim = sims["eagle"]
    x = beat_state(sim, 0.2)
    full = scene.bird_meshes(sim, x)  # feathers unloaded in x too
    alone = scene.bird_meshes(sim, x[:21])
    np.testing.assert_allclose(alone["secondaries_right"].points, full["secondaries_right"].points)


def test_the_interactive_backend_is_trame_exactly_when_it_imports():
    try:
        import trame  # noqa: F401
        import trame_pyvista  # noqa: F401 -- pyvista's trame backend since 0.48
        import trame_vtk  # noqa: F401
        import trame_vuetify  # noqa: F401

        expected = "trame"
    except ImportError:
        expected = "static"
    assert scene.interactive_backend() == expected


#: Run in a child process: trame made unimportable by a meta-path finder (as if not installed), not in fast mode.
_WITHOUT_TRAME = """
import sys
class NoTrame:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0].startswith("trame"):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden by the test)", name=name)
        return None
sys.meta_path.insert(0, NoTrame())
from workbench.skeleton import neutral_state
from workbench.viz import scene
print("backend", scene.interactive_backend())
image = scene.interactive("eagle", neutral_state("eagle").q, window_size=(320, 240))
image.save(sys.argv[1])
print("returned", type(image).__name__, image.size)
"""


def test_interactive_without_trame_returns_the_static_image_and_says_why(can_render, tmp_path):
    png = tmp_path / "static.png"
    env = {key: value for key, value in os.environ.items() if key != "WORKBENCH_FAST"}
    result = subprocess.run([sys.executable, "-c", _WITHOUT_TRAME, str(png)], capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    lines = result.stdout.splitlines()
    assert "backend static" in lines
    why = [line for line in lines if line.startswith("static image: ")]
    assert why and why[0].startswith("static image: trame is not installed (no trame, trame_vtk, trame_vuetify"), lines
    assert "pip install -e '.[lessons]'" in why[0]
    assert "returned Image (320, 240)" in lines
    bird, _ = bird_pixels(png)
    assert bird.mean() > 0.02, "the static image shows no bird"


def test_interactive_in_fast_mode_and_outside_a_kernel_says_why(can_render, monkeypatch, capsys):
    q = neutral_state("eagle").q
    monkeypatch.setenv("WORKBENCH_FAST", "1")
    image = scene.interactive("eagle", q, window_size=(320, 240))
    assert isinstance(image, Image.Image) and image.size == (320, 240)
    assert capsys.readouterr().out == "static image: fast mode (WORKBENCH_FAST=1)\n"
    assert image.info["workbench_static_reason"] == "fast mode (WORKBENCH_FAST=1)"
    monkeypatch.setenv("WORKBENCH_FAST", "0")
    monkeypatch.setattr(scene, "_missing_trame_modules", lambda: [])  # trame present, but this is no kernel
    image = scene.interactive("eagle", q, window_size=(320, 240))
    assert capsys.readouterr().out.startswith("static image: not in a Jupyter kernel")
    with pytest.raises(ParameterError, match="not in a Jupyter kernel"):
        scene.interactive("eagle", q, backend="trame")
    scene.interactive("eagle", q, backend="static", window_size=(320, 240))
    assert capsys.readouterr().out == 'static image: backend="static" was asked for\n'


def test_the_trame_view_goes_through_jupyterlab_when_the_proxy_is_installed(monkeypatch):
    import importlib.util

    for name in ("PYVISTA_TRAME_JUPYTER_MODE", "PYVISTA_TRAME_SERVER_PROXY_PREFIX"):
        monkeypatch.delenv(name, raising=False)
    proxy = importlib.util.find_spec("jupyter_server_proxy") is not None
    options = scene._trame_options()
    assert options["collapse_menu"] is True
    assert options.get("server_proxy_enabled", False) is proxy
    monkeypatch.setenv("PYVISTA_TRAME_JUPYTER_MODE", "native")  # pyvista's own switch: left to it
    assert "server_proxy_enabled" not in scene._trame_options()


def test_the_trame_server_starts_without_trame_vtklocal_and_leaves_it_importable():
    """trame-vtklocal would download VTK's WebAssembly build when the kernel's trame server starts: kept out of it, not uninstalled."""
    pytest.importorskip("trame_vtklocal")
    import importlib
    import sys

    name = "trame.widgets.vtklocal"
    if name in sys.modules:
        pytest.skip(f"{name} was imported earlier in this process: interactive leaves it alone then")
    with scene._no_vtk_wasm_download():
        with pytest.raises(ImportError):
            importlib.import_module(name)  # as trame-pyvista's launch_server imports it: skipped on ImportError
    assert name not in sys.modules
    assert importlib.import_module(name).__name__ == name
