"""Every lesson notebook runs top to bottom, is committed clean, and shows a widget.

Parameterised over ``lessons/**/*.ipynb``, so a lesson added later is covered
with no change here. Assignments (``lessons/assignments/``, once it exists)
are graded by their own tests and skipped here.
"""

from __future__ import annotations

import datetime
import os
import pathlib
import re

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

LESSONS = pathlib.Path(__file__).resolve().parent.parent / "lessons"
ASSIGNMENTS = LESSONS / "assignments"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
CELL_TIMEOUT_S = 120
#: A predict-then-verify cell (tagged "verify") answers a prediction at once: within this many seconds in fast mode.
VERIFY_CELL_BUDGET_S = 1.0
ANSI_COLOUR = re.compile(r"\x1b\[[0-9;]*m")


def _lesson_files():
    files = []
    for path in sorted(LESSONS.glob("**/*.ipynb")):
        if ".ipynb_checkpoints" in path.parts:
            continue
        if ASSIGNMENTS.is_dir() and ASSIGNMENTS in path.parents:
            continue
        files.append(path)
    return files


LESSON_FILES = _lesson_files()


def _ids(path):
    return str(path.relative_to(LESSONS))


def _kernel_env():
    """The kernel's environment: fast mode on, and matplotlib's default (inline) backend as a student gets it.

    ``tests/conftest.py`` sets ``MPLBACKEND=Agg`` for this process; passed on,
    it would make the kernel's figures silently not display.
    """
    env = dict(os.environ, WORKBENCH_FAST="1")
    env.pop("MPLBACKEND", None)
    return env


def _first_error(nb):
    """``(cell index, ename, evalue)`` of the first code cell with an error output, or None."""
    for index, cell in enumerate(nb.cells):
        for output in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if output.get("output_type") == "error":
                return index, output.get("ename"), output.get("evalue")
    return None


@pytest.mark.parametrize("path", LESSON_FILES, ids=_ids)
def test_lesson_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [
        index
        for index, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count") is not None)
    ]
    assert not dirty, (
        f"{path.name}: code cells {dirty} carry outputs or execution counts; "
        "clear them before committing (JupyterLab: Edit > Clear Outputs of All Cells)"
    )


@pytest.mark.parametrize("path", LESSON_FILES, ids=_ids)
def test_lesson_runs_and_shows_a_widget(path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(LESSONS)}},  # the kernel's cwd: lessons/
    )
    try:
        client.execute(env=_kernel_env())
    except CellExecutionError as err:
        # nbclient's message holds the cell source and the traceback; strip the terminal colours.
        found = _first_error(nb)
        where = f"cell {found[0]} raised {found[1]}: {found[2]}" if found else "a cell failed"
        pytest.fail(f"{path.name}: {where}\n{ANSI_COLOUR.sub('', str(err))}", pytrace=False)
    views = [
        index
        for index, cell in enumerate(nb.cells)
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if WIDGET_VIEW in output.get("data", {})
    ]
    assert views, f"{path.name}: no cell displayed a widget ({WIDGET_VIEW}); every lesson must respond to widgets"
    times = {cell["id"]: round(seconds, 3) for cell, seconds in _verify_cell_times(nb)}
    print(f"{path.name}: predict-then-verify cells, s: {times}")
    slow = {cell: seconds for cell, seconds in times.items() if seconds > VERIFY_CELL_BUDGET_S}
    assert not slow, f"{path.name}: predict-then-verify cells over {VERIFY_CELL_BUDGET_S} s: {slow}"


def _verify_cell_times(nb):
    """``(cell, seconds)`` of every code cell tagged "verify", from the timing nbclient records in its metadata."""
    for cell in nb.cells:
        if cell.cell_type != "code" or "verify" not in cell.metadata.get("tags", []):
            continue
        timing = cell.metadata.get("execution", {})
        start, end = timing.get("iopub.execute_input"), timing.get("shell.execute_reply")
        assert start and end, f"cell {cell['id']}: nbclient recorded no timing"
        seconds = (datetime.datetime.fromisoformat(end.replace("Z", "+00:00")) - datetime.datetime.fromisoformat(start.replace("Z", "+00:00"))).total_seconds()
        yield cell, seconds
