"""``python -m workbench.grading.worker``: grades submissions with ``otter run``, inside the sandbox.

The grader (:mod:`workbench.grading.grader`) starts one worker per
submission, in a sandbox of its own (:mod:`workbench.grading.sandbox`). The
worker runs ``otter run`` (:func:`otter.run.main`, the same code as the
command line) for each job it reads from standard input, one JSON object a
line::

    {"submission": PATH, "autograder": ZIP, "output_dir": DIR}

and answers each with one line on standard output, ``MARKER`` then JSON::

    {"ok": true, "record": [...], "cell_errors": [...], "cells_stopped": N,
     "cells_raised": N, "processes_killed": N}       the tests' calls, and what went wrong in cells
    {"ok": false, "error": "..."}                    otter failed; why

``record`` is what the kernel wrote while otter ran the tests there: per
test case, the calls of the notebook's functions with their arguments and
results, as plain data (:mod:`workbench.grading.record`). The scores otter
computes in the kernel are not sent: the referee
(:mod:`workbench.grading.referee`) scores the record outside the sandbox.

Everything else the worker and its kernels print goes to standard error.
The grader owns the time limit: it kills the sandbox of a job that runs too
long. Everything here runs beside the student's code and is trusted for
nothing: the answer is only data, read as JSON with a size limit, never a
file or a pickle the grader would load.
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import sys

from workbench.grading.kernel import LEFTOVER_MARKER, failure_answer, send_answer

MARKER = "@@workbench-grading@@ "

#: The environment variable naming the record file, for the grader's setup cell in the kernel.
RECORD_ENV = "WORKBENCH_GRADING_RECORD"

#: Tag of the time-limit cell the grader puts on top of each submission.
SETUP_TAG = "workbench_grading_setup"

# Cells otter adds to the notebook it runs (its set-up and its results export).
_OTTER_CELL_MARKERS = ("from otter import Notebook as notebook_", "from otter.execute import Checker", "import sys\nsys.path.append(")


def _student_cells(executed):
    """The code cells of the executed notebook that are the student's (not otter's, not ours)."""
    for cell in getattr(executed, "cells", None) or []:
        if cell.get("cell_type") != "code" or SETUP_TAG in cell.get("metadata", {}).get("tags", []):
            continue
        source = cell.get("source", "")
        if not any(marker in source for marker in _OTTER_CELL_MARKERS):
            yield cell


def _first_line(cell) -> str:
    return next((line.strip() for line in cell.get("source", "").splitlines() if line.strip()), "(empty cell)")[:70]


def cell_errors(executed) -> list[str]:
    """One line per student cell of the executed notebook that ended in an error or left processes running."""
    lines = []
    for cell in _student_cells(executed):
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                evalue = " ".join(str(output.get("evalue", "")).split())
                lines.append(f"the cell starting `{_first_line(cell)}` raised {output.get('ename')}: {evalue[:300]}")
            elif output.get("output_type") == "stream":
                for line in str(output.get("text", "")).splitlines():
                    if line.startswith(LEFTOVER_MARKER):
                        lines.append(f"the cell starting `{_first_line(cell)}`: {line[len(LEFTOVER_MARKER):].strip()[:300]}")
    return lines


def cell_counts(executed) -> dict[str, int]:
    """How many student cells were stopped at the time limit, raised, and how many processes were killed."""
    stopped = raised = killed = 0
    for cell in _student_cells(executed):
        for output in cell.get("outputs", []):
            text = ""
            if output.get("output_type") == "error":
                if output.get("ename") == "GradingTimeout":
                    stopped += 1
                else:
                    raised += 1
                text = str(output.get("evalue", ""))
            elif output.get("output_type") == "stream":
                text = "\n".join(line for line in str(output.get("text", "")).splitlines() if line.startswith(LEFTOVER_MARKER))
            killed += sum(int(n) for n in re.findall(r"(\d+) process(?:es)? \(", text))
    return {"cells_stopped": stopped, "cells_raised": raised, "processes_killed": killed}


#: Output kept per cell of the executed notebook; past it, outputs are dropped and the cell says so.
CELL_OUTPUT_CHARS = 1 << 20
#: Characters kept of an error's message and of each line of its traceback.
ERROR_CHARS = 2000


def _content_size(content: dict) -> int:
    return sum(len(value) if isinstance(value, str) else len(str(value)) for value in content.values())


def cap_cell_outputs() -> None:
    """Keep at most :data:`CELL_OUTPUT_CHARS` of each cell's outputs in the notebook otter executes.

    A cell printing hundreds of megabytes would otherwise fill the worker's
    memory and the executed notebook (past the sandbox's file-size limit,
    and otter fails). Errors always pass, shortened, so that a stopped cell
    is still reported.
    """
    from nbclient.client import NotebookClient

    original = NotebookClient.output
    if getattr(original, "__name__", "") == "_capped_output":
        return

    def _capped_output(self, outs, msg, display_id, cell_index):
        content = msg.get("content", {})
        if msg.get("msg_type") == "error":
            content["evalue"] = str(content.get("evalue", ""))[:ERROR_CHARS]
            content["traceback"] = [str(line)[:ERROR_CHARS] for line in content.get("traceback", [])[-30:]]
            return original(self, outs, msg, display_id, cell_index)
        sizes = self.__dict__.setdefault("_workbench_output_chars", {})
        size = sizes.get(cell_index, 0) + _content_size(content)
        if size > CELL_OUTPUT_CHARS:
            if sizes.get(cell_index, 0) <= CELL_OUTPUT_CHARS:
                from nbformat.v4 import new_output

                text = f"{LEFTOVER_MARKER} this cell printed more than {CELL_OUTPUT_CHARS >> 20} MiB: the rest of its output was dropped\n"
                outs.append(new_output("stream", name="stderr", text=text))
            sizes[cell_index] = CELL_OUTPUT_CHARS + 1
            return None
        sizes[cell_index] = size
        return original(self, outs, msg, display_id, cell_index)

    NotebookClient.output = _capped_output


#: Characters of the record file sent back, at most (the grader reads at most 16 MiB of the answer).
RECORD_CHARS = 12 << 20


def read_record(path: pathlib.Path) -> list:
    """The test records the kernel wrote (one JSON line per test case run); lines that do not parse are dropped."""
    if not path.is_file():
        return []
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read(RECORD_CHARS)
    record = []
    for line in text.splitlines():
        try:
            record.append(json.loads(line))
        except (json.JSONDecodeError, RecursionError):
            continue  # a line cut at the size limit, or one the notebook wrote
    return record


def main() -> int:
    # Answers go to a private copy of stdout; fd 1 itself (inherited by the
    # kernels otter starts) and sys.stdout point to stderr from here on.
    answers = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)
    sys.stdout = sys.stderr

    import otter.run

    cap_cell_outputs()

    # The kernels import the autograder's own copy of the package (its files/workbench,
    # which otter puts beside the submission), as on Gradescope: not the one this worker runs from.
    os.environ.pop("PYTHONPATH", None)

    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            job = json.loads(line)
            output_dir = pathlib.Path(job["output_dir"])
            output_dir.mkdir(parents=True, exist_ok=True)
            record_file = output_dir / "record.jsonl"
            record_file.unlink(missing_ok=True)
            os.environ[RECORD_ENV] = str(record_file)  # the kernels otter starts inherit it (the grader's setup cell reads it)
            results = otter.run.main(job["submission"], autograder=job["autograder"], output_dir=str(output_dir), no_logo=True)
            executed = getattr(results, "notebook", None)
            answer = {"ok": True, "record": read_record(record_file), "cell_errors": cell_errors(executed), **cell_counts(executed)}
        except BaseException as err:  # noqa: BLE001 -- a submission must never end the worker
            answer = failure_answer(err)
        send_answer(answers, MARKER, answer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
