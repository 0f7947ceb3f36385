"""Issue 14's readability, measured where the student sees it: slider tracks and figures in JupyterLab in Chromium.

For the lessons whose apps were hard to use (02: slider tracks squeezed to
about 10 px by long labels, small-multiple ticks of 6 pt; 05 and 06: text of
about 5 pt): after *Run All*, every slider's track (the noUiSlider element a
mouse drags) must be at least ``MIN_SLIDER_TRACK_PX`` wide, and every app
figure must be shown at its own size (one image pixel per CSS pixel), which
is what ``workbench.viz.apps.small_texts`` assumes when it checks that every
text of the figure reads at 9 pt or more (tests/test_viz_*.py).
"""

from __future__ import annotations

import pytest

import lab_driver as ui
from servers import REPO, SCREENSHOTS
from workbench.viz.apps import MIN_SLIDER_TRACK_PX

LAYOUT_LESSONS = ["02-phase-transform", "03-wingbeat-blending", "04-lift-and-drag", "05-skeleton", "06-feathers"]

#: Every slider track's width and every app figure's shown and natural width (the figures are the PNGs in widget outputs).
_LAYOUT_JS = """(scope) => {
  const root = document.querySelector(scope);
  const tracks = [...root.querySelectorAll('.widget-slider .noUi-target')].map((track) => {
    const slider = track.closest('.widget-slider');
    return {label: (slider.querySelector('.widget-label') || {innerText: ''}).innerText.trim(), width: track.getBoundingClientRect().width};
  });
  const figures = [...root.querySelectorAll('.widget-output img')].map((img) => ({shown: img.getBoundingClientRect().width, natural: img.naturalWidth}));
  return {tracks, figures};
}"""


@pytest.fixture
def lab_page(page, jupyter_lab):
    yield page
    jupyter_lab.shutdown_kernels()


@pytest.mark.parametrize("stem", LAYOUT_LESSONS)
def test_sliders_are_draggable_and_figures_shown_at_their_size(stem, lab_page, jupyter_lab):
    page, path = lab_page, REPO / "lessons" / f"{stem}.ipynb"
    sources, code_cells = ui.lesson_cells(path)
    with ui.screenshot_on_failure(page, f"layout-{stem}", jupyter_lab):
        ui.open_notebook(page, jupyter_lab, path.relative_to(REPO).as_posix(), n_cells=len(sources))
        ui.collapse_left_sidebar(page)
        ui.run_all_cells(page)
        ui.wait_for_run_to_finish(page, code_cells)
        page.wait_for_selector(".widget-output img", state="attached", timeout=60_000)
        layout = page.evaluate(_LAYOUT_JS, ui.NOTEBOOK)
        page.screenshot(path=SCREENSHOTS / f"layout-{stem}.png")
    tracks = [(t["label"], round(t["width"])) for t in layout["tracks"]]
    print(f"{stem}: slider tracks (px) {tracks}; figures shown/natural (px) {[(round(f['shown']), f['natural']) for f in layout['figures']]}")
    assert tracks, f"{stem}: no slider found"
    narrow = [t for t in tracks if t[1] < MIN_SLIDER_TRACK_PX]  # 05's 18 sliders were 114 px in three columns; two columns now
    assert not narrow, f"{stem}: slider tracks under {MIN_SLIDER_TRACK_PX} px: {narrow}"
    shrunk = [f for f in layout["figures"] if f["natural"] and f["shown"] < 0.98 * f["natural"]]
    assert not shrunk, f"{stem}: app figures shown smaller than their pixels, so their text is smaller than 9 pt: {shrunk}"
