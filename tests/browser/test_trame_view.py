"""Lesson 05's rotatable bird (``viz.interactive``) in JupyterLab in Chromium: pyvista's trame view turns under the mouse.

The notebook run here is made of lesson 05's own cells: the one that builds
the skeleton and the one that calls ``viz.interactive``, after a first cell
that turns the quick mode off for this notebook's kernel (the servers of the
browser suite run with ``WORKBENCH_FAST=1``, in which ``interactive`` shows a
still). The view must come through JupyterLab's own address
(jupyter-server-proxy, ``/proxy/<port>/``: README, "Seeing the bird"), or,
with ``PYVISTA_TRAME_JUPYTER_MODE=native``, straight from the kernel's port; render
the bird, stay the same while nobody touches it, and change when the mouse
drags across it; neither the page nor the kernel may reach for an address
beyond this machine (the kernel's look-ups are watched by an audit hook from
the notebook's first cell). The same cells in fast mode show the still and say why.
Screenshots: ``ci-artifacts/screenshots/trame-05-*.png`` (before, untouched, after the drag, the page).
"""

from __future__ import annotations

import io
import re
import time

import nbformat
import numpy as np
import pytest
from PIL import Image

import lab_driver as ui
from servers import ARTIFACTS, REPO, SCREENSHOTS

LESSON = REPO / "lessons" / "05-skeleton.ipynb"
#: The cell of the iframe's output in the page (JupyterLab's output of a widget).
VIEW = f"{ui.NOTEBOOK} iframe.pyvista"
RENDER_TIMEOUT_S = 90.0
#: Bird pixels in a view that shows the bird (the eagle from above fills about a sixth of it).
MIN_BIRD = 0.02


def _lesson_cells() -> tuple[str, str]:
    """Lesson 05's cell that builds ``skeleton`` and its cell that calls ``viz.interactive``."""
    sources = [c.source for c in nbformat.read(LESSON, as_version=4).cells if c.cell_type == "code"]
    setup = [s for s in sources if "skeleton = build_skeleton(" in s]
    view = [s for s in sources if "viz.interactive(" in s]
    assert len(setup) == 1 and len(view) == 1, f"lesson 05 must have one cell building the skeleton and one calling viz.interactive: {setup}, {view}"
    return setup[0], view[0]


#: The two ways the view's iframe reaches the kernel's trame server: the iframe's ``src`` starts so.
ROUTES = {
    "proxy": "/proxy/",  # the default where jupyter-server-proxy is installed: through JupyterLab's address
    "direct": "http://localhost:",  # PYVISTA_TRAME_JUPYTER_MODE=native: the browser asks the kernel's port itself
}


#: The kernel notes every address it looks up or connects to beyond this machine (an audit hook, from the first cell on)...
WATCH = """
import sys

outside = []  # (event, host) beyond this machine


def _watch(event, args):
    if event == "socket.getaddrinfo":
        host = args[0]
    elif event == "socket.connect" and isinstance(args[1], tuple):
        host = args[1][0]
    else:
        return
    host = host.decode() if isinstance(host, bytes) else str(host)
    if host not in ("127.0.0.1", "localhost", "::1", "0.0.0.0", "None"):
        outside.append((event, host))


sys.addaudithook(_watch)
"""
#: ... and the last cell says which: run again after the drag, when the view's server has long been up.
CHECK = 'print("beyond this machine:", sorted(set(outside)) or "nothing")'
#: The notebook's cells: the switch and the watch, the lesson's set-up, the lesson's view, the check.
VIEW_CELL, CHECK_CELL = 2, 3


def _write_notebook(name: str, fast: bool, route: str = "proxy") -> tuple[str, int]:
    setup, view = _lesson_cells()
    switch = 'import os\n\nos.environ["WORKBENCH_FAST"] = "1"' if fast else 'import os\n\nos.environ["WORKBENCH_FAST"] = "0"  # the view itself, not the quick mode'
    if route == "direct":
        switch += '\nos.environ["PYVISTA_TRAME_JUPYTER_MODE"] = "native"'
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell(s) for s in (switch + "\n" + WATCH, setup, view, CHECK)],
        metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
    )
    path = ARTIFACTS / "browser-trame" / name  # ci-artifacts/ is git-ignored
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return path.relative_to(REPO).as_posix(), len(nb.cells)


def _pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _bird_fraction(rgb: np.ndarray) -> float:
    """The share of pixels that are bird (brown, beige: red > blue), not sky (blue-white: blue > red), as in test_viz_scene."""
    return float((rgb[..., 0] > rgb[..., 2] + 12).mean())


def _changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape, f"the view changed size: {a.shape} -> {b.shape}"
    return float((np.abs(a - b).max(axis=-1) > 24).mean())


def _settled_view(page, view, what: str, timeout_s: float = RENDER_TIMEOUT_S, interval_ms: int = 700):
    """A screenshot of the view once it shows the bird and two screenshots in a row are equal (the render has settled)."""
    deadline = time.monotonic() + timeout_s
    last = None
    while True:
        shot = view.screenshot()
        rgb = _pixels(shot)
        if last is not None and np.array_equal(rgb, _pixels(last)) and _bird_fraction(rgb) > MIN_BIRD:
            return shot
        if time.monotonic() > deadline:
            seen = f"bird {_bird_fraction(rgb):.1%} of the view" + ("" if last is None else f", {_changed_fraction(rgb, _pixels(last)):.1%} still changing")
            raise ui.BrowserCheckError(f"timed out after {timeout_s:.0f} s waiting for {what} ({seen}){ui.console_note(page)}")
        last = shot
        page.wait_for_timeout(interval_ms)


def _server_image(frame) -> str | None:
    """The ``src`` of the image the kernel rendered (trame's remote view: VTK renders off-screen, the browser shows its frames as ``blob:`` images)."""
    return frame.evaluate(
        """() => { const img = [...document.querySelectorAll('.v-application img')]
                     .find(e => e.getBoundingClientRect().width > 50 && (e.src || '').startsWith('blob:'));
                   return img ? img.src : null; }"""
    )


def _run_check_cell_again(page, index: int) -> str:
    """Run the notebook's cell ``index`` again (select it, *Run ▸ Run Selected Cell and Advance* (runmenu:run)) and return its printed line.

    Through the menu, not Shift+Enter: after the drag the keyboard may still belong to the view's iframe.
    """
    cell = page.locator(f"{ui.NOTEBOOK} .jp-Cell").nth(index)
    before = cell.locator(".jp-InputPrompt").inner_text().strip()
    cell.locator(".jp-InputPrompt").click()
    page.locator(".lm-MenuBar-item", has_text=re.compile(r"^\s*Run\s*$")).click()
    page.locator(".lm-Menu-item[data-command='runmenu:run']").click()
    page.wait_for_function(
        "([cell, before]) => { const p = cell.querySelector('.jp-InputPrompt').textContent.trim(); return /^\\[\\d+\\]/.test(p) && p !== before; }",
        arg=[cell.element_handle(), before],
        timeout=30_000,
    )
    return cell.locator(".jp-OutputArea").inner_text().strip()


def _outside(url: str) -> bool:
    """A request to an address beyond this machine (not loopback, not a blob:/data: URL)."""
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    return parts.scheme in ("http", "https", "ws", "wss") and parts.hostname not in ("127.0.0.1", "localhost", "::1")


@pytest.fixture
def lab_page(page, jupyter_lab):
    page.outside_requests = []
    page.on("request", lambda r: _outside(r.url) and page.outside_requests.append(r.url))
    yield page
    jupyter_lab.shutdown_kernels()  # the kernel holds a trame server and an EGL context: free them


@pytest.mark.parametrize("route", list(ROUTES))
def test_lesson_05_bird_turns_under_the_mouse(route, lab_page, jupyter_lab):
    page, name = lab_page, "trame-05" if route == "proxy" else f"trame-05-{route}"
    relpath, n_cells = _write_notebook(f"05-interactive-{route}.ipynb", fast=False, route=route)
    with ui.screenshot_on_failure(page, name, jupyter_lab):
        ui.open_notebook(page, jupyter_lab, relpath, n_cells=n_cells)
        ui.collapse_left_sidebar(page)
        ui.run_all_cells(page)
        state = ui.wait_for_run_to_finish(page, list(range(n_cells)))
        errors = ui.cell_errors(page)
        assert not errors, f"the lesson's cells show an error:\n{ui.format_errors(errors)}"
        assert not ui.unexecuted_cells(state), state

        view = page.locator(VIEW)
        view.wait_for(state="visible", timeout=60_000)
        src = view.get_attribute("src")
        assert src and src.startswith(ROUTES[route]) and "/index.html" in src, f"the view's iframe must start {ROUTES[route]!r} ({route}): src={src!r}"
        outputs = page.locator(f"{ui.NOTEBOOK} .jp-OutputArea-output").all_inner_texts()
        assert not any("static image:" in text for text in outputs), f"the view fell back to a still: {outputs}"
        view.scroll_into_view_if_needed()

        first = _settled_view(page, view, "the trame view to render the bird")
        (SCREENSHOTS / f"{name}-first.png").write_bytes(first)
        frame = view.element_handle().content_frame()
        served = _server_image(frame)
        assert served, "no image from the kernel in the view: trame must render the bird in the kernel (remote rendering)"
        print(f"trame view {src}: the kernel's rendering, shown as {served[:40]}...")

        # Nobody touches it: the view stays as it is.
        page.wait_for_timeout(2000)
        still = _settled_view(page, view, "the untouched view to stay settled")
        (SCREENSHOTS / f"{name}-untouched.png").write_bytes(still)
        assert np.array_equal(_pixels(first), _pixels(still)), (
            f"the view changed with nobody touching it ({_changed_fraction(_pixels(first), _pixels(still)):.1%} of its pixels)"
        )

        # A drag across it, as a student turns the bird.
        box = view.bounding_box()
        x0, y0 = box["x"] + 0.35 * box["width"], box["y"] + 0.55 * box["height"]
        page.mouse.move(x0, y0)
        page.mouse.down()
        page.mouse.move(x0 + 0.15 * box["width"], y0, steps=20)  # about the vertical: the bird turns, still seen from above
        page.mouse.up()
        dragged = _settled_view(page, view, "the view to settle after the drag")
        (SCREENSHOTS / f"{name}-dragged.png").write_bytes(dragged)
        page.screenshot(path=SCREENSHOTS / f"{name}-page.png")

        assert _server_image(frame) not in (None, served), "the turned bird must come as a new image rendered by the kernel"
        assert not page.outside_requests, f"the page asked for addresses beyond this machine: {page.outside_requests[:5]}"
        kernel_outside = _run_check_cell_again(page, CHECK_CELL)
        assert kernel_outside == "beyond this machine: nothing", f"the kernel looked beyond this machine: {kernel_outside}"
        changed = _changed_fraction(_pixels(still), _pixels(dragged))
        assert changed > 0.03, f"the drag did not turn the bird: {changed:.1%} of the view's pixels changed{ui.console_note(page)}"
        assert _bird_fraction(_pixels(dragged)) > MIN_BIRD, "after the drag the bird is out of the view"
        print(f"drag: {changed:.1%} of the view changed; bird {_bird_fraction(_pixels(still)):.1%} -> {_bird_fraction(_pixels(dragged)):.1%} of it")


def test_lesson_05_view_in_fast_mode_is_a_still_that_says_why(lab_page, jupyter_lab):
    page = lab_page
    relpath, n_cells = _write_notebook("05-interactive-fast.ipynb", fast=True)
    with ui.screenshot_on_failure(page, "trame-05-fast", jupyter_lab):
        ui.open_notebook(page, jupyter_lab, relpath, n_cells=n_cells)
        ui.run_all_cells(page)
        ui.wait_for_run_to_finish(page, list(range(n_cells)))
        errors = ui.cell_errors(page)
        assert not errors, f"the lesson's cells show an error:\n{ui.format_errors(errors)}"
        cell = page.locator(f"{ui.NOTEBOOK} .jp-Cell").nth(VIEW_CELL)
        text = cell.locator(".jp-OutputArea").inner_text()
        assert "static image: fast mode (WORKBENCH_FAST=1)" in text, text
        image = cell.locator(".jp-OutputArea img")
        image.wait_for(state="visible")
        assert page.locator(VIEW).count() == 0, "fast mode must not start a trame view"
        shot = image.screenshot()
        (SCREENSHOTS / "trame-05-fast-still.png").write_bytes(shot)
        assert _bird_fraction(_pixels(shot)) > MIN_BIRD, "the still shows no bird"
