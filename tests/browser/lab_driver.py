"""What a student does in the browser, written once for JupyterLab and Voilà.

The selectors are JupyterLab 4's and ipywidgets 8's own class names:

* a notebook: ``.jp-NotebookPanel``, its cells ``.jp-Cell`` (all in the DOM:
  JupyterLab 4's default windowing keeps every cell, hiding off-screen ones
  with ``content-visibility``), a code cell's prompt ``.jp-InputPrompt``
  (``[ ]:`` not run, ``[*]:`` queued or running, ``[3]:`` done), the kernel
  state ``.jp-Notebook-ExecutionIndicator[data-status]``;
* error tracebacks and stderr: an output with
  ``data-mime-type="application/vnd.jupyter.stderr"``;
* a slider: ``.widget-slider``, its handle ``.noUi-handle`` (noUiSlider,
  focusable, steps one ``step`` per arrow key), its value ``.widget-readout``;
* figures: ``img`` elements (the lessons display PNGs).

Latency is measured inside the page with one clock, ``performance.now()``:
from the ``keydown`` event of the arrow key at the slider handle to the
moment the changed figure has been decoded and the next frame is drawn.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import statistics
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
import pytest

from servers import REPO, SCREENSHOTS

#: The notebook that is shown (JupyterLab hides the panels of other tabs).
NOTEBOOK = "#jp-main-dock-panel .jp-NotebookPanel:not(.lm-mod-hidden)"
STDERR_MIME = "application/vnd.jupyter.stderr"

_RUN_STATE_JS = """([scope, codeCells]) => {
  const root = document.querySelector(scope);
  if (!root) return null;
  const cells = [...root.querySelectorAll('.jp-Cell')];
  const prompts = {};
  for (const index of codeCells) {
    const prompt = cells[index] && cells[index].querySelector('.jp-InputPrompt');
    prompts[index] = prompt ? prompt.textContent.trim() : null;
  }
  const indicator = root.querySelector('.jp-Notebook-ExecutionIndicator');
  const kernelName = root.querySelector('.jp-KernelName');
  return {
    cells: cells.length,
    prompts,
    status: indicator ? indicator.dataset.status : null,
    kernel: kernelName ? kernelName.textContent.trim() : null,
    stderr: root.querySelectorAll('[data-mime-type="application/vnd.jupyter.stderr"]').length,
    dialogs: [...document.querySelectorAll('.jp-Dialog')].map(d => d.innerText.slice(0, 300)),
  };
}"""

_ERRORS_JS = """(scope) => {
  const root = document.querySelector(scope);
  const found = [];
  [...root.querySelectorAll('.jp-Cell')].forEach((cell, index) => {
    for (const out of cell.querySelectorAll('[data-mime-type="application/vnd.jupyter.stderr"]')) {
      found.push({cell: index, kind: 'error or stderr output', text: out.innerText});
    }
    for (const out of cell.querySelectorAll('[data-mime-type="application/vnd.jupyter.widget-view+json"]')) {
      const text = out.innerText || '';
      if (/Error (displaying|creating|rendering) widget|model not found/i.test(text)) {
        found.push({cell: index, kind: 'widget failed to display', text});
      }
    }
  });
  return found;
}"""

_SLIDERS_JS = """(scope) => {
  const root = document.querySelector(scope);
  return [...root.querySelectorAll('.widget-slider .noUi-handle')].map((handle, index) => {
    const slider = handle.closest('.widget-slider');
    const target = handle.closest('.noUi-target');
    const cell = handle.closest('.jp-Cell');
    const cells = [...root.querySelectorAll('.jp-Cell')];
    return {
      index,
      label: (slider.querySelector('.widget-label') || {innerText: ''}).innerText.trim(),
      disabled: target.hasAttribute('disabled') || slider.classList.contains('mod-disabled'),
      visible: handle.getClientRects().length > 0,
      cell: cell ? cells.indexOf(cell) : -1,
    };
  });
}"""

#: The slider's value, range and readout, read from the noUiSlider instance on its element.
_SLIDER_STATE_JS = """(handle) => {
  const target = handle.closest('.noUi-target');
  const slider = handle.closest('.widget-slider');
  const api = target.noUiSlider;
  const number = Number(handle.dataset.handle || 0);
  let value = api ? api.get(true) : null;
  if (Array.isArray(value)) value = value[number];
  return {
    value: value === null ? null : Number(value),
    min: api ? Number(api.options.range.min) : null,
    max: api ? Number(api.options.range.max) : null,
    readout: (slider.querySelector('.widget-readout') || {innerText: ''}).innerText.trim(),
  };
}"""

#: Arms a measurement: remembers the figures and texts of the slider's cell,
#: stamps the key's keydown, and resolves ``window.__wbMeasure`` once a figure
#: has changed, been decoded and painted (or, after the timeout, tells what did
#: change). Armed before the key press so no mutation can be missed.
_ARM_JS = """([handle, timeoutMs]) => {
  const root = handle.closest('.jp-Cell') || handle.closest('.jp-OutputArea') || document.body;
  const figures = () => [...root.querySelectorAll('img')].map(i => i.src).join('|');
  const texts = () => [...root.querySelectorAll('.widget-output, .widget-html, .widget-label')]
                      .map(e => e.innerText).join('|');
  const before = {figures: figures(), texts: texts()};
  const m = {t0: null, textChangedAt: null};
  const onKey = () => { if (m.t0 === null) m.t0 = performance.now(); };
  handle.addEventListener('keydown', onKey, {capture: true});
  m.done = new Promise((resolve) => {
    let settled = false;
    const finish = (result) => {
      if (settled) return;
      settled = true;
      observer.disconnect();
      handle.removeEventListener('keydown', onKey, {capture: true});
      resolve(Object.assign({t0: m.t0}, result));
    };
    const observer = new MutationObserver(() => {
      if (m.textChangedAt === null && texts() !== before.texts) m.textChangedAt = performance.now();
      const imgs = [...root.querySelectorAll('img')];
      if (!imgs.length || figures() === before.figures) return;  // cleared, not yet redrawn
      const swapped = performance.now();
      observer.disconnect();
      Promise.all(imgs.map(i => i.decode().catch(() => null))).then(() =>
        requestAnimationFrame(() => finish({kind: 'figure', swapped, painted: performance.now()})));
    });
    observer.observe(root, {subtree: true, childList: true, attributes: true, characterData: true});
    setTimeout(() => finish(m.textChangedAt === null
        ? {kind: 'nothing'}
        : {kind: 'text', swapped: m.textChangedAt, painted: m.textChangedAt}), timeoutMs);
  });
  window.__wbMeasure = m;
}"""


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def missing(reason: str):
    """Skip locally; fail under CI, where a skipped browser suite would hide a broken set-up."""
    if in_ci():
        pytest.fail(f"{reason} (CI is set: the browser tests must run, not skip)", pytrace=False)
    pytest.skip(reason)


def latency_is_judged() -> bool:
    """A missed latency budget fails the test under CI (the machine is CI's alone there) or with
    ``WORKBENCH_STRICT_LATENCY=1``; elsewhere a miss is a warning, because on a 2-core
    machine shared with other work the latency measures that work as much as the lesson.
    """
    return in_ci() or os.environ.get("WORKBENCH_STRICT_LATENCY", "") == "1"


class BrowserCheckError(AssertionError):
    """A check in the browser failed; the message says where and what was seen."""


@dataclass
class Press:
    key: str
    before: str
    after: str
    kind: str  # "figure", "text" or "nothing"
    dom_ms: float | None  # keydown -> changed figure in the DOM
    painted_ms: float | None  # keydown -> changed figure decoded and painted


@dataclass
class SliderRun:
    label: str
    cell: int
    presses: list[Press] = field(default_factory=list)
    load: str = ""  # the machine's load average right after the presses

    @property
    def latencies_s(self) -> list[float]:
        return [p.painted_ms / 1000.0 for p in self.presses if p.painted_ms is not None]

    @property
    def median_s(self) -> float | None:
        values = self.latencies_s
        return statistics.median(values) if values else None

    @property
    def max_s(self) -> float | None:
        values = self.latencies_s
        return max(values) if values else None


def _poll(page, check, timeout_s: float, what: str, describe=None, interval_ms: int = 100):
    """Call ``check()`` until it returns a true value; explain ``what`` did not happen on timeout.

    Waiting with ``page.wait_for_timeout`` keeps Playwright's events flowing
    between polls.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        result = check()
        if result:
            return result
        if time.monotonic() > deadline:
            seen = describe() if describe else ""
            raise BrowserCheckError(f"timed out after {timeout_s:.0f} s waiting for {what}. {seen}")
        page.wait_for_timeout(interval_ms)


# --- JupyterLab -----------------------------------------------------------------


def open_notebook(page, lab, relpath: str, n_cells: int, timeout_s: float = 90.0) -> None:
    """Open ``/lab/tree/<relpath>`` (a fresh workspace) and wait until its kernel is idle."""
    page.goto(f"{lab.url}/lab/tree/{relpath}?reset&token={lab.token}", wait_until="domcontentloaded")

    def kernel_idle_on_server():
        status, body = lab.request("/api/sessions")
        if status != 200:
            return False
        return any(s["path"] == relpath and s["kernel"]["execution_state"] == "idle" for s in json.loads(body))

    def ready():
        state = page.evaluate(_RUN_STATE_JS, [NOTEBOOK, []])
        if not state or state["dialogs"]:
            return False
        return state["cells"] == n_cells and state["status"] == "idle" and state["kernel"] and kernel_idle_on_server()

    def describe():
        state = page.evaluate(_RUN_STATE_JS, [NOTEBOOK, []])
        return f"Notebook state in the page: {state} (expected {n_cells} cells, an idle kernel)."

    _poll(page, ready, timeout_s, f"{relpath} to open with an idle kernel", describe)


def collapse_left_sidebar(page) -> None:
    """Hide the file browser, as a student does to give the lesson the width."""
    tab = page.locator(".jp-SideBar.jp-mod-left .lm-TabBar-tab.lm-mod-current")
    if tab.count():
        tab.first.click()
        page.wait_for_function("() => !document.querySelector('.jp-SideBar.jp-mod-left .lm-TabBar-tab.lm-mod-current')")


def run_all_cells(page) -> None:
    """*Run ▸ Run All Cells*, through the menu bar as the README tells students."""
    page.locator(".lm-MenuBar-item", has_text=re.compile(r"^\s*Run\s*$")).click()
    page.locator(".lm-Menu-item[data-command='runmenu:run-all']").click()


def wait_for_run_to_finish(page, code_cells: list[int], timeout_s: float = 240.0) -> dict:
    """Wait until every code cell has an execution count, or a cell failed and the rest were skipped.

    Returns the final state: ``prompts`` maps each code cell index to its prompt text.
    """
    numbered = re.compile(r"^\[\d+\]:?$")

    def finished():
        state = page.evaluate(_RUN_STATE_JS, [NOTEBOOK, code_cells])
        if not state or state["status"] != "idle":
            return None
        prompts = state["prompts"].values()
        if any(p is None or "*" in p for p in prompts):
            return None
        if all(numbered.match(p) for p in prompts) or state["stderr"]:
            return state
        return None

    def describe():
        state = page.evaluate(_RUN_STATE_JS, [NOTEBOOK, code_cells])
        return f"Kernel status {state and state['status']!r}; prompts by cell: {state and state['prompts']}."

    return _poll(page, finished, timeout_s, "Run All Cells to finish", describe, interval_ms=200)


def unexecuted_cells(state: dict) -> list[int]:
    return [int(index) for index, prompt in state["prompts"].items() if not re.match(r"^\[\d+\]:?$", prompt or "")]


# --- both -------------------------------------------------------------------------


def cell_errors(page, scope: str = NOTEBOOK) -> list[dict]:
    """Every error/stderr output and every widget that failed to display, with its cell index."""
    return page.evaluate(_ERRORS_JS, scope)


def format_errors(errors: list[dict], sources: list[str] | None = None, limit: int = 1500) -> str:
    lines = []
    for error in errors:
        where = f"cell {error['cell']}"
        if sources and 0 <= error["cell"] < len(sources):
            first = sources[error["cell"]].strip().splitlines()
            where += f" ({first[0][:80]!r})" if first else ""
        text = error["text"].strip()
        lines.append(f"- {where}: {error['kind']}:\n{text[-limit:]}")
    return "\n".join(lines)


def find_slider(page, scope: str = NOTEBOOK) -> dict:
    """The first enabled slider (its index among the page's slider handles, label and cell)."""
    sliders = page.evaluate(_SLIDERS_JS, scope)
    usable = [s for s in sliders if not s["disabled"]]
    if not usable:
        raise BrowserCheckError(f"no enabled slider (.widget-slider .noUi-handle) on the page; found {sliders}")
    return usable[0]


def scroll_cell_to_top(page, scope: str, cell: int) -> None:
    page.evaluate(
        "([scope, cell]) => document.querySelector(scope).querySelectorAll('.jp-Cell')[cell].scrollIntoView({block: 'start'})",
        [scope, cell],
    )


def move_slider(page, scope: str, slider: dict, presses: int = 5, timeout_ms: int = 10_000, wait_idle=None) -> SliderRun:
    """Focus the slider's handle and press an arrow key ``presses`` times, timing each update.

    ArrowRight, or ArrowLeft where the slider is at its maximum. Each press is
    measured alone: the next comes once the figure has changed and, when
    ``wait_idle`` is given, once it says the kernel is idle again.
    """
    handle = page.locator(f"{scope} .widget-slider .noUi-handle").nth(slider["index"])
    # The app's figure comes with the widget; give it time to show before the first press
    # (an app without any figure is still measured, by its output texts).
    try:
        page.wait_for_function(
            "(h) => !!(h.closest('.jp-Cell') || document.body).querySelector('img')", arg=handle.element_handle(), timeout=15_000
        )
    except Exception:  # noqa: BLE001 -- Playwright's TimeoutError: no figure, measure texts
        pass
    handle.scroll_into_view_if_needed()
    handle.focus()
    run = SliderRun(label=slider["label"], cell=slider["cell"])
    for _ in range(presses):
        state = handle.evaluate(_SLIDER_STATE_JS)
        at_max = state["value"] is not None and state["max"] is not None and state["value"] >= state["max"]
        key = "ArrowLeft" if at_max else "ArrowRight"
        page.evaluate(_ARM_JS, [handle.element_handle(), timeout_ms])
        page.keyboard.press(key)
        result = page.evaluate("() => window.__wbMeasure.done")
        after = handle.evaluate(_SLIDER_STATE_JS)
        if result.get("t0") is None:
            raise BrowserCheckError(
                f"the {key} key never reached the slider {slider['label']!r} (no keydown at its handle; focus was elsewhere)"
            )
        dom_ms = result["swapped"] - result["t0"] if "swapped" in result else None
        painted_ms = result["painted"] - result["t0"] if "painted" in result else None
        shown = lambda s: s["readout"] or str(s["value"])  # noqa: E731 -- a slider may hide its readout
        run.presses.append(Press(key, shown(state), shown(after), result["kind"], dom_ms, painted_ms))
        if wait_idle:
            wait_idle()
    run.load = load_note()
    return run


def lab_kernel_idle(page):
    """A ``wait_idle`` for :func:`move_slider` in JupyterLab."""

    def wait():
        page.wait_for_function(
            f"() => document.querySelector({NOTEBOOK!r} + ' .jp-Notebook-ExecutionIndicator')?.dataset.status === 'idle'",
            timeout=30_000,
        )

    return wait


def describe_run(run: SliderRun) -> str:
    parts = []
    for p in run.presses:
        ms = f"{p.painted_ms:.0f} ms" if p.painted_ms is not None else "no update"
        parts.append(f"{p.key} {p.before}→{p.after}: {p.kind} {ms}")
    return "; ".join(parts)


# --- checks shared by the JupyterLab and Voilà tests ------------------------------


def lesson_cells(path: Path):
    """``(sources of all cells, indices of the code cells that run)``."""
    nb = nbformat.read(path, as_version=4)
    sources = [cell.source for cell in nb.cells]
    code = [i for i, cell in enumerate(nb.cells) if cell.cell_type == "code" and cell.source.strip()]
    return sources, code


@contextlib.contextmanager
def screenshot_on_failure(page, name: str, server=None):
    """On a failed check: keep a picture of the page (``<name>-FAILED.png``) and print the server's log tail."""
    try:
        yield
    except BaseException:
        with contextlib.suppress(Exception):
            page.screenshot(path=SCREENSHOTS / f"{name}-FAILED.png")
        if server is not None:
            print(f"--- last lines of the {server.name} log ({server.log_path}) ---\n{server.log_tail()}")
        raise


def load_note() -> str:
    """The machine's load while measuring: latencies on 2 cores depend on it."""
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min), {five:.1f} (5 min) on {os.cpu_count()} cores"


def console_note(page) -> str:
    errors = getattr(page, "console_errors", [])
    return f"\nBrowser console errors: {errors[-8:]}" if errors else ""


def check_slider_run(name: str, run: SliderRun, page, target_s: float | None) -> None:
    """Every press changed the output; the median latency meets the target (if any)."""
    dead = [p for p in run.presses if p.kind == "nothing"]
    assert not dead, (
        f"{name}: slider {run.label!r} (cell {run.cell}): {len(dead)} of {len(run.presses)} key presses changed "
        f"neither a figure nor an output text within 10 s: {describe_run(run)}{console_note(page)}"
    )
    unmoved = [p for p in run.presses if p.before == p.after]
    assert not unmoved, f"{name}: slider {run.label!r}: the key press did not move the slider: {describe_run(run)}"
    if target_s is not None and run.median_s > target_s:
        message = (
            f"{name}: key press to updated figure takes {run.median_s * 1000:.0f} ms (median of {len(run.presses)} "
            f"presses of slider {run.label!r}), over the lesson's {target_s * 1000:.0f} ms budget: "
            f"{describe_run(run)}; {run.load}"
        )
        if latency_is_judged():
            pytest.fail(message, pytrace=False)
        warnings.warn(f"latency target missed, not judged outside CI: {message}", stacklevel=2)


def report_entry(app: str, lesson: str, run: SliderRun, target_s: float | None, screenshot: Path) -> dict:
    return {
        "app": app,
        "lesson": lesson,
        "slider": run.label,
        "presses": [
            {k: round(v, 1) if isinstance(v, float) else v for k, v in p.__dict__.items()} for p in run.presses
        ],
        "latencies_s": [round(v, 4) for v in run.latencies_s],
        "median_s": run.median_s,
        "max_s": run.max_s,
        "target_s": target_s,
        "meets_target": None if target_s is None or run.median_s is None else run.median_s <= target_s,
        "screenshot": str(screenshot.relative_to(REPO)),
        "load": run.load,
    }
