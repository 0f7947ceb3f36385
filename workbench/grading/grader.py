"""Grade a folder of submitted notebooks locally with ``otter run`` (no Docker).

Each submission is graded on its own by ``otter run``, in a worker process
(:mod:`workbench.grading.worker`) that imports otter once for many
submissions, and nothing one submission does can stop the batch:

* **a cell or a test that loops forever** is stopped after ``timeout``
  seconds (:mod:`workbench.grading.kernel`, installed by one cell put at the
  top of the copy that is graded). That cell or test counts as an error;
  every other test still counts;
* **a cell that raises** is recorded and grading goes on (otter runs the
  notebook with errors allowed): the questions that need what it failed to
  define get 0, with the error in the feedback;
* **a file that is not a valid notebook** (broken JSON, not nbformat) gets 0
  on every question and a message, without starting otter;
* **anything else**, otter failing on the submission or a notebook still
  running after the wall-clock limit ``notebook_timeout`` (a loop in compiled
  code that the per-cell limit cannot stop), gets 0 on every question and a
  message naming what happened; the worker is replaced and the batch goes on.

The result is one CSV (one row per student, one column per question, the
total) and one feedback file per student (:func:`write_report`).
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import json
import os
import pathlib
import re
import select
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import zipfile

from workbench.grading.worker import MARKER, SETUP_TAG

__all__ = ["DEFAULT_TIMEOUT", "Question", "Result", "grade", "questions_of", "submissions_in", "write_report"]

#: Seconds each cell and each test case of a submission may run.
DEFAULT_TIMEOUT = 10.0

#: Seconds for starting a worker, a kernel and otter, on top of the per-cell budget.
STARTUP_ALLOWANCE = 90.0

SETUP_SOURCE = """\
# Added by workbench.grading for grading only: a time limit for every cell and every test.
from workbench.grading.kernel import install_time_limits as _workbench_time_limits
_workbench_time_limits({seconds!r})
del _workbench_time_limits"""


@dataclasses.dataclass(frozen=True)
class Question:
    name: str
    points: float
    tests: int  # number of test cases


@dataclasses.dataclass
class Result:
    """The grade of one submission."""

    student: str
    path: pathlib.Path
    scores: dict[str, float]
    status: str  # "graded", "invalid", "timeout" or "error"
    note: str = ""  # one line for the CSV; "" when graded normally
    outputs: dict[str, str] = dataclasses.field(default_factory=dict)  # otter's report per question
    cell_errors: list[str] = dataclasses.field(default_factory=list)
    seconds: float = 0.0

    @property
    def total(self) -> float:
        return float(sum(self.scores.values()))


# --- the autograder's questions ------------------------------------------------------


def questions_of(autograder: str | os.PathLike) -> list[Question]:
    """The questions of an autograder zip, with their points and numbers of test cases."""
    from otter.test_files import create_test_file

    questions = []
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(autograder) as zf:
        for name in sorted(n for n in zf.namelist() if n.startswith("tests/") and n.endswith(".py")):
            test_file = create_test_file(zf.extract(name, tmp), None)
            questions.append(Question(test_file.name, float(test_file.possible), len(test_file.test_cases)))
    if not questions:
        raise ValueError(f"{autograder} holds no tests/*.py: not an otter autograder zip")
    return questions


# --- preparing a submission -------------------------------------------------------------


def _read_notebook(path: pathlib.Path):
    """The submission as a validated nbformat v4 notebook; raises ValueError saying why not."""
    import nbformat

    if path.suffix == ".zip":  # what otter's export cell makes: the notebook (and a log)
        try:
            with zipfile.ZipFile(path) as zf:
                notebooks = [n for n in zf.namelist() if n.endswith(".ipynb") and not n.startswith("__MACOSX")]
                if len(notebooks) != 1:
                    raise ValueError(f"a zip file holding {len(notebooks)} notebooks (it must hold exactly one)")
                raw = zf.read(notebooks[0])
        except zipfile.BadZipFile as err:
            raise ValueError(f"not a valid zip file ({err})") from None
    else:
        raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError("not a text file (a notebook is UTF-8 JSON)") from None
    try:
        json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"not valid notebook JSON ({err.msg}: line {err.lineno}, column {err.colno})") from None
    try:
        nb = nbformat.reads(text, as_version=4)
        nbformat.validate(nb)
    except Exception as err:  # nbformat's NotJSONError, ValidationError, ...
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise ValueError(f"JSON but not a Jupyter notebook ({first})") from None
    return nb


def _prepare(nb, seconds: float):
    """The copy of the notebook to grade: the time-limit cell on top, the standard kernel."""
    import nbformat

    setup = nbformat.v4.new_code_cell(SETUP_SOURCE.format(seconds=float(seconds)))
    setup.metadata["tags"] = [SETUP_TAG]
    nb.cells.insert(0, setup)
    # A submission may name a kernel this machine lacks; grade it with the standard one.
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}
    return nb


def _notebook_file_name(nb, path: pathlib.Path) -> str:
    """The file name the notebook's otter init cell expects (``otter.Notebook("NAME.ipynb")``).

    In grading mode otter reads the notebook under that name, so the copy
    must carry it whatever the student called the file.
    """
    for cell in nb.cells:
        if cell.cell_type == "code":
            found = re.search(r"otter\.Notebook\(\s*[\"']([^\"'/\\]+\.ipynb)[\"']", cell.source)
            if found:
                return found.group(1)
    return path.with_suffix(".ipynb").name


# --- workers ------------------------------------------------------------------------------


def _descendants(pid: int) -> list[int]:
    """Process ids of all descendants of ``pid``, children first (Linux ``/proc``; [] elsewhere).

    A kernel stuck in compiled code holds the GIL, so it cannot notice that
    its parent is gone and exit by itself: it must be killed too.
    """
    children: dict[int, list[int]] = {}
    for entry in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            stat = entry.read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[-1].split()  # after "pid (command)": state, ppid, ...
        children.setdefault(int(fields[1]), []).append(int(entry.parent.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


class _Worker:
    """One ``python -m workbench.grading.worker`` process, started on first use and after a kill."""

    def __init__(self):
        self.process: subprocess.Popen | None = None

    def _start(self):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "workbench.grading.worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            bufsize=0,  # unbuffered: what select() sees ready is all there is to read
            start_new_session=True,  # a Ctrl-C meant for the grader does not hit it: the grader ends it
            env=dict(os.environ, PYTHONWARNINGS="ignore", MPLBACKEND="Agg"),
        )

    def kill(self):
        """End the worker and every process it started (its kernel runs in a session of its own)."""
        if self.process is not None:
            for pid in [*_descendants(self.process.pid), self.process.pid]:
                try:
                    os.kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            self.process.wait()
            self.process = None

    def close(self):
        if self.process is not None:
            try:
                self.process.stdin.close()
                self.process.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                pass
            self.kill()

    def run(self, job: dict, wall_seconds: float):
        """Send one job; ``("done", answer)``, ``("timeout", None)`` or ``("died", None)``."""
        if self.process is None or self.process.poll() is not None:
            self._start()
        try:
            self.process.stdin.write((json.dumps(job) + "\n").encode("utf-8"))
        except OSError:
            self.kill()
            return "died", None
        deadline = time.monotonic() + wall_seconds
        stdout = self.process.stdout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.kill()
                return "timeout", None
            ready, _, _ = select.select([stdout], [], [], remaining)
            if not ready:
                continue
            line = stdout.readline().decode("utf-8", errors="replace")
            if not line:  # end of file: the worker died
                self.kill()
                return "died", None
            if line.startswith(MARKER):
                return "done", json.loads(line[len(MARKER) :])


#: How often a submission is graded again when its kernel dies before replying (a start failure).
KERNEL_START_RETRIES = 2
_KERNEL_START_FAILURE = "Kernel died before replying to kernel_info"


def _grade_one(path: pathlib.Path, autograder: pathlib.Path, questions, timeout, notebook_timeout, worker: _Worker) -> Result:
    start = time.perf_counter()
    student = path.stem
    zeros = {q.name: 0.0 for q in questions}

    def finish(result: Result) -> Result:
        result.seconds = time.perf_counter() - start
        return result

    try:
        nb = _read_notebook(path)
    except ValueError as err:
        return finish(Result(student, path, zeros, "invalid", f"{path.name} is {err}: 0 on every question"))

    import nbformat

    nb = _prepare(nb, timeout)
    code_cells = sum(cell.cell_type == "code" for cell in nb.cells)
    wall = notebook_timeout or STARTUP_ALLOWANCE + timeout * (code_cells + 2 * sum(q.tests for q in questions))
    with tempfile.TemporaryDirectory(prefix="workbench-grading-") as tmp:
        workdir = pathlib.Path(tmp)
        copy = workdir / "submission" / _notebook_file_name(nb, path)
        copy.parent.mkdir()
        nbformat.write(nb, copy)
        job = {"submission": str(copy), "autograder": str(autograder), "output_dir": str(workdir)}
        for _ in range(1 + KERNEL_START_RETRIES):
            state, answer = worker.run(job, wall)
            # A kernel that dies before its first reply has run none of the submission: a
            # machine hiccup (seen under load), not the student's doing. Grade it again.
            if not (state == "done" and not answer.get("ok") and _KERNEL_START_FAILURE in str(answer.get("error"))):
                break
        if state == "timeout":
            return finish(Result(student, path, zeros, "timeout", f"grading stopped after {wall:g} s (the notebook never finished): 0 on every question"))
        if state == "died":
            return finish(Result(student, path, zeros, "error", "the grading process died on this submission: 0 on every question"))
        if not answer.get("ok"):
            return finish(Result(student, path, zeros, "error", f"otter could not grade it ({answer.get('error')}): 0 on every question"))
        report = json.loads((workdir / "results.json").read_text(encoding="utf-8"))

    scores, outputs = dict(zeros), {}
    for test in report.get("tests", []):
        if test.get("name") in scores:
            scores[test["name"]] = float(test.get("score") or 0.0)
            outputs[test["name"]] = test.get("output", "")
    return finish(Result(student, path, scores, "graded", outputs=outputs, cell_errors=answer.get("cell_errors", [])))


# --- the batch ----------------------------------------------------------------------------


def submissions_in(folder: str | os.PathLike) -> list[pathlib.Path]:
    """The ``*.ipynb`` and ``*.zip`` files directly in ``folder``, sorted by name."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"no submissions folder {folder}")
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix in (".ipynb", ".zip"))


def grade(
    submissions: str | os.PathLike | list,
    autograder: str | os.PathLike,
    out: str | os.PathLike | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    notebook_timeout: float | None = None,
    jobs: int = 2,
    progress=None,
    assignment: str = "",
) -> list[Result]:
    """Grade every submission with the autograder zip; write the report to ``out`` (if given).

    Parameters
    ----------
    submissions : folder or list of paths
        A folder of ``.ipynb`` (or exported ``.zip``) files, one per student,
        named after the student; or a list of such files.
    autograder : path
        The autograder zip of the assignment (:func:`workbench.grading.assignments.autograder_zip`).
    out : folder, optional
        Where :func:`write_report` puts ``scores.csv`` and ``feedback/``.
    timeout : float
        Seconds each cell and each test case may run.
    notebook_timeout : float, optional
        Wall-clock seconds for a whole notebook; by default enough for every
        cell and test to use its full ``timeout``, plus the start-up.
    jobs : int
        Submissions graded at the same time (one worker process each).
    progress : callable, optional
        Called with each :class:`Result`, in submission order.
    assignment : str
        The assignment's name, for the feedback files.

    Returns
    -------
    list of Result, in the order of the submissions.
    """
    if isinstance(submissions, (str, os.PathLike)):
        paths = submissions_in(submissions)
    else:
        paths = [pathlib.Path(p) for p in submissions]
    autograder = pathlib.Path(autograder).resolve()
    questions = questions_of(autograder)
    local, workers, lock = threading.local(), [], threading.Lock()

    def task(path):
        worker = getattr(local, "worker", None)
        if worker is None:
            worker = local.worker = _Worker()
            with lock:
                workers.append(worker)
        return _grade_one(path, autograder, questions, timeout, notebook_timeout, worker)

    results = []
    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            for result in pool.map(task, paths):
                results.append(result)
                if progress is not None:
                    progress(result)
    finally:
        for worker in workers:
            worker.close()
    if out is not None:
        write_report(results, questions, out, assignment)
    return results


# --- the report ------------------------------------------------------------------------------


def _number(x: float) -> str:
    return f"{x:g}"


def feedback_text(result: Result, questions: list[Question], assignment: str = "") -> str:
    """The feedback of one student: the score of each question, what failed and why."""
    possible = sum(q.points for q in questions)
    lines = [f"{assignment or 'Assignment'}: feedback for {result.student}", f"Score: {_number(result.total)} / {_number(possible)}", ""]
    if result.note:
        lines += [result.note, ""]
    for q in questions:
        lines.append(f"{q.name}: {_number(result.scores.get(q.name, 0.0))} / {_number(q.points)}")
        output = result.outputs.get(q.name, "").strip()
        if output and "All test cases passed!" not in output.splitlines()[0]:
            lines.append(textwrap.indent(output, "    "))
    if result.cell_errors:
        lines += ["", "Cells that raised an error (grading went on after them):"]
        lines += [f"  - {line}" for line in result.cell_errors]
    return "\n".join(lines) + "\n"


def write_report(results: list[Result], questions: list[Question], out: str | os.PathLike, assignment: str = "") -> pathlib.Path:
    """Write ``out/scores.csv`` and ``out/feedback/STUDENT.txt``; returns the CSV's path.

    The CSV has one row per student: a column per question, ``total``,
    ``possible``, ``status`` (graded, invalid, timeout, error), the grading
    ``seconds`` and a ``note`` saying what went wrong, if anything.
    """
    out = pathlib.Path(out)
    (out / "feedback").mkdir(parents=True, exist_ok=True)
    possible = sum(q.points for q in questions)
    csv_path = out / "scores.csv"
    with open(csv_path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["student", *(q.name for q in questions), "total", "possible", "status", "seconds", "note"])
        for r in results:
            scores = (_number(r.scores.get(q.name, 0.0)) for q in questions)
            writer.writerow([r.student, *scores, _number(r.total), _number(possible), r.status, f"{r.seconds:.1f}", r.note])
    for r in results:
        (out / "feedback" / f"{r.student}.txt").write_text(feedback_text(r, questions, assignment), encoding="utf-8")
    return csv_path
