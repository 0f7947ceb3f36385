"""workbench.viewer: flight.html holds the flight's GLB and the vendored model-viewer, and asks the network for nothing.

The page in a real browser (it loads, plays, pauses, requests nothing) is
tests/browser/test_flight_viewer.py.
"""

from __future__ import annotations

import base64
import hashlib
import html.parser
import json
import re
import shutil
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from workbench import cli, export, results, viewer
from workbench.errors import ParameterError

pytest.importorskip("pygltflib", reason="workbench view embeds a GLB, written with pygltflib (a dependency of the package)")

ROOT = Path(__file__).resolve().parents[1]
CRUISE = ROOT / "lessons" / "data" / "flights" / "eagle-cruise"
GLB_URI = re.compile(r'<script type="text/plain" id="flight-glb">data:model/gltf-binary;base64,([A-Za-z0-9+/=]+)</script>')
FLIGHT_DATA = re.compile(r'<script type="application/json" id="flight-data">(.*?)</script>', re.S)


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> tuple[Path, str]:
    """The cruise's page at the default rate (87 Hz), and its text."""
    path = viewer.write_viewer(CRUISE, tmp_path_factory.mktemp("view") / "cruise.html")
    return path, path.read_text(encoding="utf-8")


def _embedded_glb(text: str) -> bytes:
    (data,) = GLB_URI.findall(text)
    return base64.b64decode(data, validate=True)


def _template_part(text: str) -> str:
    """The page without the inlined model-viewer bundle and the embedded GLB: what workbench.viewer wrote itself."""
    bundle = viewer._model_viewer_script()
    assert bundle in text
    return GLB_URI.sub("", text.replace(bundle, ""))


class _Links(html.parser.HTMLParser):
    """Every element's tag and attributes, and the text of every script and style."""

    def __init__(self):
        super().__init__()
        self.elements, self.code, self._in_code = [], [], False

    def handle_starttag(self, tag, attrs):
        self.elements.append((tag, dict(attrs)))
        self._in_code = tag in ("script", "style")

    def handle_endtag(self, tag):
        self._in_code = False

    def handle_data(self, data):
        if self._in_code:
            self.code.append(data)


# --- the vendored bundle -------------------------------------------------------------------


def test_the_vendored_model_viewer_ships_with_the_package_as_npm_published_it():
    bundle = resources.files("workbench").joinpath("viewer_assets", "model-viewer.min.js")
    data = bundle.read_bytes()
    assert hashlib.sha256(data).hexdigest() == viewer.MODEL_VIEWER_SHA256 and len(data) == 1_069_272
    assert b'customElements.define("model-viewer"' in data and b'Three.js Authors' in data and b'const pt="183"' in data  # three.js r183 inside
    assert "Apache License" in resources.files("workbench").joinpath("viewer_assets", "LICENSE").read_text()
    provenance = resources.files("workbench").joinpath("viewer_assets", "README.md").read_text()
    assert f"npm pack @google/model-viewer@{viewer.MODEL_VIEWER_VERSION}" in provenance and viewer.MODEL_VIEWER_SHA256 in provenance
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["workbench"]
    for name in ("model-viewer.min.js", "LICENSE", "README.md", "flight.html"):
        assert f"viewer_assets/{name}" in package_data, f"{name} would be missing from an installed copy"
        assert viewer.asset(name), name


# --- the page ------------------------------------------------------------------------------


def test_the_page_embeds_exactly_the_glb_write_glb_writes(page, tmp_path):
    _, text = page
    flight = results.load(CRUISE)
    rate = export.export_rate(flight)
    assert rate == 87.0
    assert _embedded_glb(text) == export.write_glb(flight, tmp_path / "cruise.glb", rate).read_bytes()


def test_a_given_rate_is_the_embedded_glbs(tmp_path):
    path = viewer.write_viewer(CRUISE, tmp_path / "cruise.html", rate=25)
    assert _embedded_glb(path.read_text()) == export.write_glb(CRUISE, tmp_path / "cruise.glb", 25).read_bytes()


def test_nothing_in_the_page_would_load_from_the_network(page):
    _, text = page
    parser = _Links()
    parser.feed(text)
    tags = [tag for tag, _ in parser.elements]
    assert "link" not in tags and "iframe" not in tags and "img" not in tags
    scripts = [attrs for tag, attrs in parser.elements if tag == "script"]
    assert len(scripts) == 5 and not [s for s in scripts if "src" in s], "every script is inline"
    for tag, attrs in parser.elements:
        for name, value in attrs.items():
            assert not re.match(r"\s*(https?:)?//", value or ""), f"<{tag} {name}={value!r}> would be fetched"
    code = "\n".join(parser.code)
    assert not re.search(r"""\bimport\s*(\(\s*)?["'`]\s*(https?:)?//|\bfrom\s*["'`]\s*(https?:)?//|url\(\s*["']?\s*(https?:)?//|@import""", code)
    assert "sourceMappingURL" not in text  # devtools would fetch the map
    assert not re.search(r"https?://", _template_part(text)), "the page's own parts hold no URL at all"
    for location in ("dracoDecoderLocation", "ktx2TranscoderLocation", "lottieLoaderLocation"):  # the bundle's CDN defaults, for compressed models
        assert f'{location}: "offline:"' in text


def test_the_page_names_the_vendored_model_viewer_and_the_flight(page):
    _, text = page
    assert f'<meta name="generator" content="workbench.viewer; @google/model-viewer {viewer.MODEL_VIEWER_VERSION}">' in text
    assert f"&lt;model-viewer&gt; {viewer.MODEL_VIEWER_VERSION}, offline" in text
    assert "<title>eagle: eagle-cruise, 1.14 s</title>" in text and "<h1>eagle: eagle-cruise, 1.14 s</h1>" in text
    assert 'animation-name="flight" autoplay camera-controls' in text
    assert '<option value="0.25" selected>0.25×</option>' in text


def test_the_page_data_follow_the_glbs_trunk(page):
    _, text = page
    (data,) = FLIGHT_DATA.findall(text)
    data = json.loads(data)
    glb = _embedded_glb(text)
    assert data["trunk"] == viewer.trunk_track(glb)
    times, positions = np.array(data["trunk"]["times"]), np.array(data["trunk"]["positions"])
    flight = results.load(CRUISE)
    assert times[0] == 0.0 and times[-1] == pytest.approx(data["duration"]) and data["duration"] == pytest.approx(flight.times[-1] - flight.times[0])
    start = flight.position[0]
    assert positions[0] == pytest.approx([start[0], start[2], -start[1]], abs=1e-4)  # y up
    assert data["camera"]["distance"] == "4.55m"  # 3.4 eagle sizes of 1.34 m


def test_a_simulate_folder_has_a_page_too(tmp_path):
    flight = results.load(CRUISE)
    folder = tmp_path / "simulated"
    folder.mkdir()
    np.savez_compressed(folder / "trajectory.npz", times=flight.times, states=flight.states, names=flight.arrays["names"], aero_force=flight.arrays["aero_force"])
    (folder / "summary.json").write_text(json.dumps({"format_version": 1, "bird": "eagle", "beats": 4, "beat_duration_s": 0.25}))
    path = viewer.write_viewer(folder)
    assert path == folder / "flight.html"
    assert "<title>eagle: 4 default wingbeats, 1.14 s</title>" in path.read_text()


# --- bad input, and the command ---------------------------------------------------------------


@pytest.mark.parametrize("rate", [0, -5, float("nan"), float("inf"), True, "fast"])
def test_a_rate_that_is_not_positive_is_refused_before_the_folder_is_read(rate, tmp_path):
    with pytest.raises(ParameterError, match="rate"):
        viewer.write_viewer(tmp_path / "no-such-folder", tmp_path / "x.html", rate=rate)
    assert not (tmp_path / "x.html").exists()


def test_a_folder_without_a_flight_is_named(tmp_path):
    with pytest.raises(ParameterError, match=re.escape(str(tmp_path / "missing"))):
        viewer.write_viewer(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ParameterError, match="empty.*flight.npz"):
        viewer.write_viewer(tmp_path / "empty")
    with pytest.raises(ParameterError, match="out"):
        viewer.write_viewer(results.load(CRUISE))  # a Flight has no folder to write into
    with pytest.raises(ParameterError, match="--out"):
        viewer.write_viewer(CRUISE, tmp_path / "empty")  # a folder, not a file
    assert not list((tmp_path / "empty").iterdir())


def test_the_command_writes_the_page_into_the_folder_and_says_what_it_holds(tmp_path, capsys):
    copy = tmp_path / "eagle-cruise"
    shutil.copytree(CRUISE, copy)
    assert cli.main(["view", str(copy)]) == 0
    out = capsys.readouterr().out
    assert (copy / "flight.html").is_file() and str(copy / "flight.html") in out
    assert "eagle: eagle-cruise, 1.14 s (GLB at 87 Hz" in out and "model-viewer> 4.4.0 inlined: works offline" in out
    assert cli.main(["view", str(CRUISE), "--rate", "30", "--out", str(tmp_path / "page" / "cruise.html")]) == 0
    assert "GLB at 30 Hz" in capsys.readouterr().out and (tmp_path / "page" / "cruise.html").is_file()


@pytest.mark.parametrize(
    "argv, named",
    [
        (["view", "no/such/folder"], "no/such/folder"),
        (["view", str(ROOT / "lessons" / "data")], "lessons/data"),
        (["view", str(CRUISE), "--rate", "0"], "rate"),
        (["view", str(CRUISE), "--rate", "-5"], "rate"),
    ],
)
def test_bad_input_is_refused_in_one_line(tmp_path, capsys, argv, named):
    assert cli.main(argv + ["--out", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert named in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x.html").exists()


def test_the_help_reads_as_plain_text(capsys):
    with pytest.raises(SystemExit):
        cli.main(["view", "--help"])
    text = capsys.readouterr().out
    assert "usage: workbench view" in text and "--rate HZ" in text and "RESULT_DIR/flight.html" in text
    assert not re.search(r"``|:(mod|func|class|meth):|§", text)
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    assert "workbench view results/eagle/eagle-cruise" in capsys.readouterr().out
