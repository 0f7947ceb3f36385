"""A flight in the browser: one self-contained web page that plays the flight's GLB (``workbench view``).

``workbench view RESULT_DIR [--out FILE] [--rate HZ]`` reads a results folder
the way ``workbench export`` does (``fly``'s of every format version,
``simulate``'s, or a shipped one) and writes ``flight.html``
(:func:`write_viewer`):

* the GLB :func:`workbench.export.write_glb` writes for the same flight and
  rate, embedded as a base64 ``data:model/gltf-binary`` URI (the page turns
  it into a blob URL itself: nothing is requested, and no URL length limit
  applies to a long flight);
* Google's ``<model-viewer>`` (:data:`MODEL_VIEWER_VERSION`, three.js
  inside), vendored in ``workbench/viewer_assets/`` (how it was obtained:
  its README.md) and inlined into the page;
* the page (``viewer_assets/flight.html``): the flight's title (bird, path,
  duration), the animation autoplaying and looping, play/pause (also the
  space bar), a time slider with a readout, the playback speed (slow motion
  by default: a wingbeat lasts 87-170 ms), the camera orbiting with the
  mouse and following the trunk (its track from the GLB, in the page's
  data) or framing the whole flight.

The page needs no network and no server: opened from disk it loads nothing
but itself. Its only ``http`` strings are inside the inlined bundle (XML
namespaces, license texts, and the CDN defaults of decoders for compressed
models, which the page points elsewhere and this GLB never needs).
"""

from __future__ import annotations

import base64
import html
import json
import re
import tempfile
from importlib import resources
from pathlib import Path

from workbench.errors import ParameterError

__all__ = ["MODEL_VIEWER_VERSION", "MODEL_VIEWER_SHA256", "SPEEDS", "DEFAULT_SPEED", "asset", "view_flight", "write_viewer", "viewer_html", "trunk_track", "bird_size"]

#: The vendored ``@google/model-viewer`` (npm), inlined into every page.
MODEL_VIEWER_VERSION = "4.4.0"
#: sha256 of ``viewer_assets/model-viewer.min.js``, byte for byte the npm package's ``dist/model-viewer.min.js``.
MODEL_VIEWER_SHA256 = "18b2e711035aa4705ee281530a55dc2338ff05eed3d70ae16d54105282a75ed5"

#: Playback speeds the page offers (times real time).
SPEEDS = (1.0, 0.5, 0.25, 0.1, 0.05)
#: The speed the page starts at: a wingbeat of 87-170 ms lasts about half a second.
DEFAULT_SPEED = 0.25

#: The camera's start: azimuth and elevation (model-viewer's spherical coordinates about the GLB's y up): behind the bird, above it, on its right (the GLB's +z is the bird's right at the start).
CAMERA_ANGLES = "-35deg 70deg"
#: The camera's distance from the trunk, in bird sizes (the diagonal of the first pose's node origins: 1.3 m for the eagle).
CAMERA_DISTANCE_PER_SIZE = 3.4

_ASSETS = "viewer_assets"
_FIELD = re.compile(r"\{\{(\w+)\}\}")


def asset(name: str) -> bytes:
    """A file of the package's ``viewer_assets`` folder (importlib.resources: works in an installed copy too)."""
    return resources.files("workbench").joinpath(_ASSETS, name).read_bytes()


def _model_viewer_script() -> str:
    """The vendored bundle, ready to inline: its source-map comment dropped (nothing to fetch), ``</script`` impossible."""
    text = asset("model-viewer.min.js").decode("utf-8")
    text = re.sub(r"^//# sourceMappingURL=.*$", "", text, flags=re.M)
    return text.replace("</script", "<\\/script")  # the bundle has none; in a JS string both are the same


def trunk_track(glb: bytes) -> dict:
    """The trunk's translation channel of a GLB written by :func:`workbench.export.write_glb`: ``{"times": [...], "positions": [[x, y, z], ...]}`` (s, m, y up)."""
    import numpy
    import pygltflib

    gltf = pygltflib.GLTF2.load_from_bytes(glb)
    blob = gltf.binary_blob()

    def read(index: int) -> numpy.ndarray:
        accessor = gltf.accessors[index]
        view = gltf.bufferViews[accessor.bufferView]
        width = {"SCALAR": 1, "VEC3": 3}[accessor.type]
        start = view.byteOffset + (accessor.byteOffset or 0)
        return numpy.frombuffer(blob, dtype=numpy.float32, count=accessor.count * width, offset=start).reshape(accessor.count, width)

    (animation,) = gltf.animations
    (channel,) = [c for c in animation.channels if c.target.node == 0 and c.target.path == "translation"]
    sampler = animation.samplers[channel.sampler]
    return {"times": [round(float(t), 6) for t in read(sampler.input)[:, 0]], "positions": [[round(float(v), 5) for v in p] for p in read(sampler.output)]}


def bird_size(flight, model) -> float:
    """The bird's size (m): the diagonal of the box around its links' and vane segments' origins in the flight's first state."""
    import numpy

    from workbench.export import node_origins

    origins = node_origins(model, flight.states[:1])[0]
    return float(numpy.linalg.norm(numpy.ptp(origins, axis=0)))


def _title(flight) -> str:
    """``"eagle: eagle-cruise, 1.14 s"``; a ``simulate`` folder's path is its default wingbeats."""
    summary = flight.summary
    path = summary.get("scenario") or (f"{summary['beats']} default wingbeats" if summary.get("beats") else "flight")
    return f"{flight.bird}: {path}, {float(flight.times[-1] - flight.times[0]):.2f} s"


def _subtitle(flight, rate: float, glb_size: int) -> str:
    """What the page shows and how it was made, in one line."""
    beats = flight.summary.get("beats")
    beat_text = f"{beats} wingbeats; " if isinstance(beats, int) else ""
    return (
        f"{beat_text}GLB sampled at {rate:g} Hz ({glb_size / 1e6:.1f} MB, embedded); drag to orbit, wheel to zoom; "
        f"played by <model-viewer> {MODEL_VIEWER_VERSION}, offline"
    )


def _speed_options() -> str:
    """The speed menu's ``<option>`` elements, :data:`DEFAULT_SPEED` selected."""
    return "".join(f'<option value="{s:g}"{" selected" if s == DEFAULT_SPEED else ""}>{s:g}×</option>' for s in SPEEDS)


def _script_json(value) -> str:
    """JSON safe inside a ``<script>`` element (no ``</`` can close it)."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def viewer_html(flight, glb: bytes, rate: float, size: float) -> str:
    """The page that plays ``glb`` (the GLB bytes of ``flight`` at ``rate`` Hz; the bird ``size`` m, :func:`bird_size`), everything inlined (module docstring)."""
    duration = float(flight.times[-1] - flight.times[0])
    title = _title(flight)
    distance = f"{CAMERA_DISTANCE_PER_SIZE * size:.3g}m"
    data = {"title": title, "bird": flight.bird, "duration": duration, "rate": rate, "camera": {"angles": CAMERA_ANGLES, "distance": distance}, "trunk": trunk_track(glb)}
    fields = {
        "generator": html.escape(f"workbench.viewer; @google/model-viewer {MODEL_VIEWER_VERSION}"),
        "title": html.escape(title),
        "subtitle": html.escape(_subtitle(flight, rate, len(glb))),
        "camera_orbit": f"{CAMERA_ANGLES} {distance}",
        "duration": f"{duration:.6f}",
        "speed_options": _speed_options(),
        "flight_json": _script_json(data),
        "glb_data_uri": "data:model/gltf-binary;base64," + base64.b64encode(glb).decode("ascii"),
        "model_viewer_js": _model_viewer_script(),
    }
    template = asset("flight.html").decode("utf-8")
    return _FIELD.sub(lambda m: fields[m.group(1)], template)  # one pass: nothing inserted is read again


def _glb_bytes(flight, rate: float) -> bytes:
    """The bytes :func:`workbench.export.write_glb` writes for the flight at ``rate``."""
    from workbench.export import write_glb

    with tempfile.TemporaryDirectory(prefix="workbench-view-") as folder:
        return write_glb(flight, Path(folder) / "flight.glb", rate).read_bytes()


def _out_file(source, out) -> Path:
    """Where the page goes: ``out``, or ``flight.html`` in the results folder."""
    if out is None:
        if not isinstance(source, (str, Path)):
            raise ParameterError("out", None, "a file to write (the flight is not a results folder)")
        return Path(source) / "flight.html"
    out = Path(out)
    if out.is_dir():
        raise ParameterError("--out", str(out), "the HTML file to write, not a folder")
    return out


def view_flight(source, out=None, rate: float | None = None) -> tuple[Path, str]:
    """``workbench view``: write the page of ``source``'s flight; returns the file and a line saying what it holds.

    ``source`` is a results folder (or a Flight, with ``out`` given); ``out``
    defaults to ``flight.html`` in the folder; ``rate`` (Hz) as for
    :func:`workbench.export.export_rate`. Raises :class:`ParameterError` for a
    bad rate, a folder that is not a flight's or an ``out`` that is a folder.
    """
    from workbench.export import export_rate, read_flight

    if rate is not None:
        export_rate(source, rate)  # checked before the folder is read
    flight, model = read_flight(source)  # the flight's arrays checked before anything is measured on them
    rate = export_rate(flight, rate)
    path = _out_file(source, out)
    glb = _glb_bytes(flight, rate)
    page = viewer_html(flight, glb, rate, bird_size(flight, model))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    what = f"a web page playing {_title(flight)} (GLB at {rate:g} Hz, {len(glb) / 1e6:.1f} MB, and <model-viewer> {MODEL_VIEWER_VERSION} inlined: works offline, {len(page.encode()) / 1e6:.1f} MB)"
    return path, what


def write_viewer(source, out=None, rate: float | None = None) -> Path:
    """Write ``flight.html``, the self-contained page that plays a flight (parameters as :func:`view_flight`); returns the file."""
    return view_flight(source, out, rate)[0]
