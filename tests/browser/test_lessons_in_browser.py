"""Every lesson in a real browser: JupyterLab in Debian's Chromium, driven by Playwright.

For each top-level notebook in ``lessons/`` (a lesson added later is covered
with no change here; ``lessons/assignments/`` is not a lesson): open it, *Run ▸
Run All Cells*, check that no cell shows an error, focus the first slider,
press an arrow key a few times and check that the figure changes each time.
The time from the key press to the changed figure on screen is printed per
lesson (and kept in ``ci-artifacts/browser-latency.json``); its median over the
presses must stay within the lesson's budget (:data:`LATENCY_BUDGETS_S`: 0.5 s
for lesson 07, whose slider re-simulates a whole wingbeat; every other lesson
0.3 s, :data:`LATENCY_TARGET_S`). Under CI (or with
``WORKBENCH_STRICT_LATENCY=1``) a miss fails the test; elsewhere, where the two
cores are shared with other work, it is a warning (lab_driver.latency_is_judged).
A screenshot per lesson goes to ``ci-artifacts/screenshots/``.

One lesson also runs as a standalone Voilà app (test_voila_app.py).
"""

from __future__ import annotations

import re

import nbformat
import pytest

import lab_driver as ui
from servers import ARTIFACTS, REPO, SCREENSHOTS

LESSONS = REPO / "lessons"
LESSON_FILES = sorted(LESSONS.glob("*.ipynb"))
#: Target of issue 3 for the lessons 01–04: key press to updated figure.
LATENCY_TARGET_S = 0.3
#: Budget of each judged lesson (by its number): key press to updated figure, median, s.
#: Lesson 07's slider re-simulates one wingbeat (issue 4: within 0.5 s on the fast path).
#: Lesson 11's first slider picks the sharpness of slices computed when its cell ran
#: (viz.optimize.explore_slices): a blitted redraw of five artists, no simulation, so the target holds.
#: Lesson 12's first slider rings one case of the shipped sweep's table (viz.sweep.explore_sweep): the ring
#: and a label are blitted over the kept plot, no simulation, so the target holds too.
LATENCY_BUDGETS_S = {"07": 0.5, "11": LATENCY_TARGET_S, "12": LATENCY_TARGET_S}  # lessons not listed: LATENCY_TARGET_S
PRESSES = 5


def latency_budget(name: str) -> float:
    """The latency budget of lesson ``name`` (``"07-one-wingbeat.ipynb"``), s."""
    number = re.match(r"^(\d+)-", name)
    return LATENCY_BUDGETS_S.get(number.group(1), LATENCY_TARGET_S) if number else LATENCY_TARGET_S


@pytest.fixture
def lab_page(page, jupyter_lab):
    yield page
    # Free the two cores for the next lesson: the page is gone, its kernel need not stay.
    jupyter_lab.shutdown_kernels()


@pytest.mark.parametrize("path", LESSON_FILES, ids=lambda p: p.stem)
def test_lesson_in_jupyterlab(path, lab_page, jupyter_lab, latency_report):
    page, name = lab_page, path.name
    sources, code_cells = ui.lesson_cells(path)
    committed = path.read_bytes()
    relpath = path.relative_to(REPO).as_posix()
    target = latency_budget(name)
    shot = SCREENSHOTS / f"{path.stem}.png"

    with ui.screenshot_on_failure(page, path.stem, jupyter_lab):
        ui.open_notebook(page, jupyter_lab, relpath, n_cells=len(sources))
        ui.collapse_left_sidebar(page)
        ui.run_all_cells(page)
        state = ui.wait_for_run_to_finish(page, code_cells)

        errors = ui.cell_errors(page)
        assert not errors, f"{name}: after Run All Cells, a cell shows an error:\n{ui.format_errors(errors, sources)}"
        skipped = ui.unexecuted_cells(state)
        assert not skipped, f"{name}: code cells {skipped} did not run (prompts {state['prompts']}){ui.console_note(page)}"

        slider = ui.find_slider(page)
        ui.scroll_cell_to_top(page, ui.NOTEBOOK, slider["cell"])
        run = ui.move_slider(page, ui.NOTEBOOK, slider, presses=PRESSES, wait_idle=ui.lab_kernel_idle(page))
        page.screenshot(path=shot)
        latency_report.add(ui.report_entry("jupyterlab", path.stem, run, target, shot))
        print(f"{name}: slider {run.label!r}: {ui.describe_run(run)}")

        errors = ui.cell_errors(page)
        assert not errors, f"{name}: after moving slider {run.label!r}, a cell shows an error:\n{ui.format_errors(errors, sources)}"
        ui.check_slider_run(name, run, page, target)

    assert path.read_bytes() == committed, f"{name} changed on disk while it ran in JupyterLab (autosave must stay off)"


# --- the checks above must see a failing cell: a self-test on a deliberately broken notebook ---


def test_a_failing_cell_is_reported(lab_page, jupyter_lab):
    broken = ARTIFACTS / "browser-selftest" / "a-failing-cell.ipynb"  # ci-artifacts/ is git-ignored
    broken.parent.mkdir(parents=True, exist_ok=True)
    nb = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_markdown_cell("A cell in the middle fails; the browser checks must say which and why."),
            nbformat.v4.new_code_cell('print("before")'),
            nbformat.v4.new_code_cell('raise ValueError("deliberate failure of the browser self-test")'),
            nbformat.v4.new_code_cell('print("after")'),
        ],
        metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
    )
    nbformat.write(nb, broken)
    sources = [c.source for c in nb.cells]
    page = lab_page
    with ui.screenshot_on_failure(page, "selftest-a-failing-cell", jupyter_lab):
        ui.open_notebook(page, jupyter_lab, broken.relative_to(REPO).as_posix(), n_cells=len(sources))
        ui.run_all_cells(page)
        state = ui.wait_for_run_to_finish(page, [1, 2, 3])
        errors = ui.cell_errors(page)
        assert [e["cell"] for e in errors] == [2], f"expected one error, in cell 2; found:\n{ui.format_errors(errors, sources)}"
        assert "ValueError" in errors[0]["text"] and "deliberate failure" in errors[0]["text"], errors[0]["text"]
        assert ui.unexecuted_cells(state) == [3], f"cell 3 must be reported as not run: {state['prompts']}"
        report = ui.format_errors(errors, sources)
        assert "cell 2 ('raise ValueError" in report, report
