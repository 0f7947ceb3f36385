"""Grade a folder of submitted notebooks locally with ``otter run`` (no Docker), each in a sandbox.

**Isolation.** Every submission is graded by ``otter run`` in a worker
process (:mod:`workbench.grading.worker`) inside a bubblewrap sandbox of its
own (:mod:`workbench.grading.sandbox`): an unprivileged uid of its own (when
the grader runs as root; the caller's uid in a user namespace otherwise), no
capabilities, no network, its own pid namespace, everything read-only but a
size-limited throwaway ``/tmp``, and rlimits on CPU time, address space,
processes and file size. The worker is the Jupyter client; the student's
code runs in the kernel, which the worker starts in a second sandbox inside
the first (:func:`workbench.grading.sandbox.kernel_command`): a user and a
pid namespace of its own, no ``/proc``, none of the worker's files, its own
``/tmp``. From there the student's code cannot see, signal or trace the
worker, nor write to its output. At its wall-clock limit the whole sandbox
is killed, every process in it. Without bubblewrap :func:`grade` raises
:class:`SandboxUnavailable` unless called with ``unsafe_no_sandbox=True``.
For a fully isolated container per submission, otter's own ``otter grade``
runs each one in Docker.

**Scores are computed outside the student's process.** In the student's
sandbox otter runs the notebook and its tests, but what the tests decide
there is thrown away: the kernel records every call a test makes of the
notebook's functions, arguments and result, as plain JSON
(:mod:`workbench.grading.record`, :mod:`workbench.grading.values`), and
only that record comes back, on a pipe the grader reads with a size limit.
Then the referee (:mod:`workbench.grading.referee`), in a second sandbox
that holds no student file and runs no student code, runs every test again
with a fresh numpy and the autograder zip's copy of ``workbench`` (the one
the kernel used): the reference values are computed and compared there, and each student function is a replay that
answers the recorded calls with the recorded results. Patching numpy, the
grader's helpers, builtins, the tests or the recorder in the student's
process changes only the data it sends: values the tests did not ask for
fail the tests, lying objects arrive as the numbers they held or as opaque
stand-ins that refuse to be read as numbers, and nothing is unpickled. The
record is trusted for nothing but "this function returned this for these
arguments", which is what a student's function is graded on.

**The cell flags are the worker's own observation** (:mod:`workbench.grading.watch`):
the worker times every cell on its own clock, stops it from outside at its
budget, lists and kills the processes the kernel started (it sees the
kernel's pid namespace in ``/proc``) and counts them. ``cells_stopped`` and
``processes_killed`` are therefore what happened, whatever the notebook
prints, patches or forges; ``cells_raised`` counts the error outputs the
kernel sent, as sent (a notebook can hide its own error, as ``try`` /
``except`` would; it cannot make a cell look stopped sooner than the limit,
nor invent processes). Without the sandbox (``unsafe_no_sandbox``) the kernel
runs as the grader's user, beside the worker: the flags are then as
trustworthy as that user.

Nothing one submission does can stop the batch:

* **a cell or a test that loops forever** is stopped after ``timeout``
  seconds: first by a timer in the kernel (:mod:`workbench.grading.kernel`,
  installed by one cell put at the top of the copy that is graded), which
  stops a Python loop with a readable ``GradingTimeout``; and if that timer
  was turned off or cannot act (a wait for a child process, a loop in
  compiled code), by the worker at the cell's budget (``timeout`` plus one
  ``timeout`` per test the cell runs, plus a second): it kills the
  processes the kernel started, interrupts the kernel, and as a last resort
  kills the kernel and starts a new one, in which the cells before that one
  are run again (what the stopped cell defined is lost). That cell or test
  counts as an error; every other test still counts. Processes a cell
  leaves running are killed when it ends. The CSV counts them
  (``cells_stopped``, ``cells_raised``, ``processes_killed``) and the
  feedback names them;
* **a cell that raises** is recorded and grading goes on (otter runs the
  notebook with errors allowed): the questions that need what it failed to
  define get 0, with the error in the feedback;
* **a file that is not a valid notebook** (broken JSON, not nbformat) gets 0
  on every question and a message, without starting otter;
* **anything else**, otter failing on the submission, its kernel dying (a
  crash, ``os._exit``, or a resource limit), or a notebook still running
  after the wall-clock limit ``notebook_timeout`` (the last bound, for what
  the per-cell budgets do not catch), gets 0 on every question and a message
  naming what happened; the batch goes on.

* **a record the referee cannot score** (it timed out or died on it) gets 0
  on every question and a message.

The result is one CSV (one row per student, one column per question, the
total) and one feedback file per student (:func:`write_report`): per
question its score and, for each failed test, the test's name and message
(not its source lines).
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import json
import os
import pathlib
import re
import shutil
import sys
import tempfile
import textwrap
import threading
import time
import zipfile

from workbench.grading import sandbox
from workbench.grading.sandbox import Limits, SandboxUnavailable
from workbench.grading import referee as referee_module
from workbench.grading.worker import MARKER, RECORD_ENV, SETUP_TAG, STUDENT_TAG

__all__ = ["DEFAULT_TIMEOUT", "Limits", "Question", "Result", "SandboxUnavailable", "check_sandbox", "grade", "questions_of", "submissions_in", "write_report"]

#: The ``workbench`` package the sandbox sees (read-only) and runs the worker from.
PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[1]

#: Seconds each cell and each test case of a submission may run.
DEFAULT_TIMEOUT = 10.0

#: Seconds for starting a worker, a kernel and otter, on top of the per-cell budget.
STARTUP_ALLOWANCE = 90.0

SETUP_SOURCE = """\
# Added by workbench.grading for grading only: a time limit for every cell and every test, and a record of the tests' calls.
import os as _workbench_os
from workbench.grading.kernel import install_time_limits as _workbench_time_limits
_workbench_time_limits({seconds!r}, record_to=_workbench_os.environ.get({record_env!r}))
del _workbench_time_limits, _workbench_os"""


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
    cells_stopped: int = 0  # student cells stopped at the per-cell time limit
    cells_raised: int = 0  # student cells that ended in another error
    processes_killed: int = 0  # processes the notebook started that the grader killed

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


def _check_records_calls(autograder: pathlib.Path) -> None:
    """ValueError unless the zip's copy of ``workbench`` records the tests' calls (zips built before the referee do not)."""
    with zipfile.ZipFile(autograder) as zf:
        if "files/workbench/grading/record.py" not in zf.namelist():
            raise ValueError(
                f"{autograder} was built by an older workbench, whose kernel does not record the tests' calls for the referee: "
                "rebuild it (python -m workbench.grading build NAME)"
            )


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
    """The copy of the notebook to grade: its code cells tagged as the student's, the time-limit cell on top, the standard kernel.

    The worker tells the student's cells from otter's and the grader's by
    the tag alone (:data:`STUDENT_TAG`); tags a submission gave its own cells
    to pass for the grader's are removed.
    """
    import nbformat

    for cell in nb.cells:
        tags = [t for t in cell.get("metadata", {}).get("tags", []) if t not in (SETUP_TAG, STUDENT_TAG)]
        if cell.cell_type == "code":
            tags.append(STUDENT_TAG)
        if tags or "tags" in cell.get("metadata", {}):
            cell.metadata["tags"] = tags
    setup = nbformat.v4.new_code_cell(SETUP_SOURCE.format(seconds=float(seconds), record_env=RECORD_ENV))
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


# --- running one job ---------------------------------------------------------------------------


class _Runner:
    """Runs the worker for one job at a time: in a sandbox of its own (slot ``slot``), or bare if unsafe."""

    def __init__(self, slot: int, sandboxed: bool = True, limits: Limits | None = None):
        self.slot = slot
        self.sandboxed = sandboxed
        self.limits = limits
        self.bwrap = sandbox.find_bwrap() if sandboxed else None

    def _command(self, job_dir: pathlib.Path, limits: Limits, module: str, python_path: str | None) -> tuple[list[str], dict | None]:
        worker = [sys.executable, "-m", module]
        extra = {"PYTHONPATH": python_path} if python_path else {}
        if not self.sandboxed:
            return worker, dict(os.environ, PYTHONWARNINGS="ignore", MPLBACKEND="Agg", **extra)
        env = sandbox.sandbox_env(extra)
        command = sandbox.sandbox_command(worker, bwrap=self.bwrap, package_dir=str(PACKAGE_DIR), job_dir=str(job_dir), env=env, limits=limits, slot=self.slot)
        return command, None

    def job(self, job_dir: pathlib.Path, notebook: str, timeout: float = DEFAULT_TIMEOUT, tests: dict[str, int] | None = None) -> dict:
        """The job line for a submission ``job_dir/submission/notebook``, in the paths the worker sees.

        ``timeout`` is the per-cell (and per-test) limit the worker enforces,
        ``tests`` the number of test cases of each question (a cell that
        checks a question gets that many more limits).
        """
        if self.sandboxed:
            inside, out = sandbox.JOB_DIR, f"{sandbox.TMP_DIR}/out"
        else:
            inside, out = str(job_dir), str(job_dir / "out")
        limits = self.limits or Limits(cpu_seconds=1)
        return {
            "submission": f"{inside}/submission/{notebook}",
            "autograder": f"{inside}/autograder.zip",
            "output_dir": out,
            "timeout": float(timeout),
            "tests": dict(tests or {}),
            "isolate_kernel": self.sandboxed,
            "kernel_tmp_bytes": int(limits.tmp_bytes) // 2,
        }

    def _start(self, module: str, job_dir: pathlib.Path, stdin: bytes, wall_seconds: float, marker: str, python_path: str | None = None):
        """Run ``python -m module`` on ``stdin``; ``(state, answer, detail)`` read from its ``marker`` line.

        ``python_path`` (a folder of the job, as the process sees it) replaces
        the grader's package on the module path.
        """
        limits = self.limits or Limits(cpu_seconds=wall_seconds)
        command, env = self._command(job_dir, limits, module, python_path)
        finished = sandbox.run(command, stdin, wall_seconds, limits, env=env, sandboxed=self.sandboxed)
        if finished.state != "exited":
            return finished.state, None, ""
        for raw in reversed(finished.stdout.decode("utf-8", errors="replace").splitlines()):
            if raw.startswith(marker):
                try:
                    answer = json.loads(raw[len(marker) :])
                except (json.JSONDecodeError, RecursionError):
                    break
                if isinstance(answer, dict):
                    return "done", answer, ""
                break
        bwrap_lines = [line for line in finished.stderr_tail.splitlines() if line.startswith(("bwrap:", "setpriv:", "prlimit:"))]
        return "died", None, (bwrap_lines[-1] if bwrap_lines else f"exit code {finished.returncode}")

    def run(self, job_dir: pathlib.Path, notebook: str, wall_seconds: float, timeout: float = DEFAULT_TIMEOUT, tests: dict[str, int] | None = None):
        """Run one prepared job's notebook and tests in the student's sandbox; ``(state, answer, detail)``.

        ``state`` is "done", "timeout", "output-limit" or "died"; ``answer``
        the worker's data: the record of the tests' calls (the kernel's,
        untrusted: the referee scores it) and what the worker saw of the
        cells (its own clock and process listing, see :mod:`workbench.grading.watch`).
        """
        line = (json.dumps(self.job(job_dir, notebook, timeout, tests)) + "\n").encode("utf-8")
        return self._start("workbench.grading.worker", job_dir, line, wall_seconds, MARKER)

    def referee(self, autograder: pathlib.Path, record: list, timeout: float, wall_seconds: float):
        """Score ``record`` with the autograder's tests in a sandbox of its own, where no student code runs.

        The referee runs from the autograder zip's own copy of ``workbench``
        (with its bird files), the copy the tests ran against in the
        student's kernel.
        """
        with tempfile.TemporaryDirectory(prefix="workbench-referee-") as tmp:
            job_dir = pathlib.Path(tmp)
            shutil.copyfile(autograder, job_dir / "autograder.zip")
            _extract_package(job_dir / "autograder.zip", job_dir / "files")
            for p in [job_dir, *job_dir.joinpath("files").rglob("*")]:
                p.chmod(0o755 if p.is_dir() else 0o644)
            (job_dir / "autograder.zip").chmod(0o644)
            inside = sandbox.JOB_DIR if self.sandboxed else str(job_dir)
            job = {"autograder": f"{inside}/autograder.zip", "record": record, "timeout": timeout}
            line = json.dumps(job).encode("utf-8")
            return self._start("workbench.grading.referee", job_dir, line, wall_seconds, referee_module.MARKER, python_path=f"{inside}/files")


def _extract_package(autograder: pathlib.Path, into: pathlib.Path) -> None:
    """The zip's ``files/workbench/`` (the package and its bird files) into ``into/workbench/``."""
    with zipfile.ZipFile(autograder) as zf:
        for name in zf.namelist():
            parts = pathlib.PurePosixPath(name).parts
            if len(parts) < 3 or parts[:2] != ("files", "workbench") or ".." in parts or name.endswith("/"):
                continue
            target = into.joinpath(*parts[1:])
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(zf.read(name))


def check_sandbox(sandboxed: bool = True) -> None:
    """Start one empty sandbox; :class:`SandboxUnavailable` with bubblewrap's complaint if it cannot start."""
    if not sandboxed:
        return
    bwrap = sandbox.find_bwrap()
    limits = Limits(cpu_seconds=60)
    with tempfile.TemporaryDirectory(prefix="workbench-grading-check-") as tmp:
        os.chmod(tmp, 0o755)
        probe = [sys.executable, "-c", "import os, workbench.grading.worker; open('/tmp/probe', 'w').close(); print('ok', os.getuid())"]
        command = sandbox.sandbox_command(probe, bwrap=bwrap, package_dir=str(PACKAGE_DIR), job_dir=tmp, env=sandbox.sandbox_env(), limits=limits)
        finished = sandbox.run(command, b"", 60, limits)
    if finished.state != "exited" or finished.returncode != 0 or not finished.stdout.startswith(b"ok "):
        tail = finished.stderr_tail.strip().splitlines()[-3:]
        raise SandboxUnavailable(f"the grading sandbox does not start here ({finished.state}, exit code {finished.returncode}): {' | '.join(tail) or 'no message'}")


#: How often a submission is graded again when its kernel dies before replying (a start failure).
KERNEL_START_RETRIES = 2
_KERNEL_START_FAILURE = "Kernel died before replying to kernel_info"


def _cells_note(result: Result, timeout: float) -> str:
    """One line naming the cells that were stopped, raised or left processes (``""`` if none)."""
    parts = []
    if result.cells_stopped:
        parts.append(f"{result.cells_stopped} cell{'s' if result.cells_stopped != 1 else ''} stopped at the {timeout:g} s limit")
    if result.cells_raised:
        parts.append(f"{result.cells_raised} cell{'s' if result.cells_raised != 1 else ''} raised an error")
    if result.processes_killed:
        parts.append(f"{result.processes_killed} process{'es' if result.processes_killed != 1 else ''} the notebook started killed")
    return "; ".join(parts)


def _failure_note(state: str, answer: dict | None, detail: str, wall: float, limits: Limits | None) -> tuple[str, str]:
    """``(status, note)`` of a submission that could not be graded."""
    if state == "timeout":
        return "timeout", f"grading stopped after {wall:g} s (the notebook never finished); its sandbox and every process in it were killed: 0 on every question"
    if state == "output-limit":
        return "error", f"the grading of this notebook printed more than {(limits or Limits(1)).output_bytes >> 20} MiB and was killed: 0 on every question"
    if state == "died":
        return "error", f"the grading process died on this submission ({detail}): 0 on every question"
    error = str(answer.get("error"))
    if "DeadKernelError" in error or "Kernel died" in error:
        memory = (limits or Limits(1)).memory_bytes / 2**30
        return "error", (
            f"the kernel running the notebook died (a crash, os._exit, or a limit: {memory:g} GiB of memory, "
            f"{wall:g} s of CPU): 0 on every question ({error[:200]})"
        )
    return "error", f"otter could not grade it ({error}): 0 on every question"


def _write_job(nb, path: pathlib.Path, autograder: pathlib.Path, job_dir: pathlib.Path) -> str:
    """The prepared notebook and a copy of the autograder in ``job_dir``, readable by the sandbox's user; the notebook's name."""
    import nbformat

    name = _notebook_file_name(nb, path)
    (job_dir / "submission").mkdir()
    nbformat.write(nb, job_dir / "submission" / name)
    shutil.copyfile(autograder, job_dir / "autograder.zip")
    for p in (job_dir, job_dir / "submission"):
        p.chmod(0o755)
    for p in (job_dir / "submission" / name, job_dir / "autograder.zip"):
        p.chmod(0o644)
    return name


def _grade_one(path: pathlib.Path, autograder: pathlib.Path, questions, timeout, notebook_timeout, runner: _Runner) -> Result:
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

    nb = _prepare(nb, timeout)
    code_cells = sum(cell.cell_type == "code" for cell in nb.cells)
    wall = notebook_timeout or STARTUP_ALLOWANCE + timeout * (code_cells + 2 * sum(q.tests for q in questions))
    with tempfile.TemporaryDirectory(prefix="workbench-grading-") as tmp:
        job_dir = pathlib.Path(tmp)
        notebook = _write_job(nb, path, autograder, job_dir)
        for _ in range(1 + KERNEL_START_RETRIES):
            state, answer, detail = runner.run(job_dir, notebook, wall, timeout=timeout, tests={q.name: q.tests for q in questions})
            # A kernel that dies before its first reply has run none of the submission: a
            # machine hiccup (seen under load), not the student's doing. Grade it again.
            if not (state == "done" and not answer.get("ok") and _KERNEL_START_FAILURE in str(answer.get("error"))):
                break
    if state != "done" or not answer.get("ok"):
        status, note = _failure_note(state, answer, detail, wall, getattr(runner, "limits", None))
        return finish(Result(student, path, zeros, status, note))

    record = answer.get("record")
    referee_wall = STARTUP_ALLOWANCE + timeout * sum(q.tests for q in questions)
    state, verdict, detail = runner.referee(autograder, record if isinstance(record, list) else [], timeout, referee_wall)
    if state != "done" or not verdict.get("ok"):
        why = verdict.get("error") if state == "done" else (detail or state)
        return finish(Result(student, path, zeros, "error", f"the referee could not score this notebook's record ({str(why)[:300]}): 0 on every question"))

    scores, outputs = dict(zeros), {}
    possible = {q.name: q.points for q in questions}
    for test in verdict.get("tests", []):
        if test.get("name") in scores:
            scores[test["name"]] = min(float(test.get("score") or 0.0), possible[test["name"]])
            outputs[test["name"]] = str(test.get("output", ""))
    result = Result(
        student,
        path,
        scores,
        "graded",
        outputs=outputs,
        cell_errors=[str(e)[:1000] for e in _list(answer.get("cell_errors"))[:200]],
        cells_stopped=_count(answer.get("cells_stopped")),
        cells_raised=_count(answer.get("cells_raised")),
        processes_killed=_count(answer.get("processes_killed")),
    )
    result.note = _cells_note(result, timeout)
    return finish(result)


def _list(value) -> list:
    return value if isinstance(value, list) else []


def _count(value) -> int:
    """A count from the worker's answer: an int >= 0, else 0 (it crosses a pipe as data)."""
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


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
    unsafe_no_sandbox: bool = False,
    limits: Limits | None = None,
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
        Submissions graded at the same time (one sandbox each, at most
        ``sandbox.MAX_SLOTS``).
    progress : callable, optional
        Called with each :class:`Result`, in submission order.
    assignment : str
        The assignment's name, for the feedback files.
    unsafe_no_sandbox : bool
        Run submissions without the sandbox, as the calling user with its
        files and network (only the rlimits, the per-cell limits and the kill
        at the time limit remain). The kernel is then a plain child of the
        worker, as that user, and could signal or trace it: the cell flags
        are as trustworthy as the calling user. For machines without
        bubblewrap, and trusted notebooks only.
    limits : Limits, optional
        The sandbox's resource limits; by default :class:`Limits` with
        ``cpu_seconds`` the notebook's wall-clock limit.

    Returns
    -------
    list of Result, in the order of the submissions.

    Raises
    ------
    SandboxUnavailable
        Before grading anything, when bubblewrap is missing or its sandbox
        does not start (unless ``unsafe_no_sandbox``).
    """
    if isinstance(submissions, (str, os.PathLike)):
        paths = submissions_in(submissions)
    else:
        paths = [pathlib.Path(p) for p in submissions]
    if not 1 <= jobs <= sandbox.MAX_SLOTS:
        raise ValueError(f"jobs must be in [1, {sandbox.MAX_SLOTS}], got {jobs}")
    check_sandbox(sandboxed=not unsafe_no_sandbox)
    autograder = pathlib.Path(autograder).resolve()
    questions = questions_of(autograder)
    _check_records_calls(autograder)
    local, lock, slots = threading.local(), threading.Lock(), iter(range(sandbox.MAX_SLOTS))

    def task(path):
        runner = getattr(local, "runner", None)
        if runner is None:
            with lock:
                slot = next(slots)
            runner = local.runner = _Runner(slot, sandboxed=not unsafe_no_sandbox, limits=limits)
        return _grade_one(path, autograder, questions, timeout, notebook_timeout, runner)

    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        for result in pool.map(task, paths):
            results.append(result)
            if progress is not None:
                progress(result)
    if out is not None:
        write_report(results, questions, out, assignment)
    return results


# --- the report ------------------------------------------------------------------------------

#: The CSV's columns counting what went wrong in a graded notebook's cells.
CELL_COLUMNS = ("cells_stopped", "cells_raised", "processes_killed")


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
        lines += ["", "Cells that were stopped, raised an error or left processes running (grading went on after them):"]
        lines += [f"  - {line}" for line in result.cell_errors]
    return "\n".join(lines) + "\n"


def write_report(results: list[Result], questions: list[Question], out: str | os.PathLike, assignment: str = "") -> pathlib.Path:
    """Write ``out/scores.csv`` and ``out/feedback/STUDENT.txt``; returns the CSV's path.

    The CSV has one row per student: a column per question, ``total``,
    ``possible``, ``status`` (graded, invalid, timeout, error), the grading
    ``seconds``, the counts of ``cells_stopped`` (at the time limit),
    ``cells_raised`` (another error) and ``processes_killed`` (started by the
    notebook, killed by the grader), and a ``note`` saying what went wrong,
    if anything.
    """
    out = pathlib.Path(out)
    (out / "feedback").mkdir(parents=True, exist_ok=True)
    possible = sum(q.points for q in questions)
    csv_path = out / "scores.csv"
    with open(csv_path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["student", *(q.name for q in questions), "total", "possible", "status", "seconds", *CELL_COLUMNS, "note"])
        for r in results:
            scores = (_number(r.scores.get(q.name, 0.0)) for q in questions)
            cells = (getattr(r, column) for column in CELL_COLUMNS)
            writer.writerow([r.student, *scores, _number(r.total), _number(possible), r.status, f"{r.seconds:.1f}", *cells, r.note])
    for r in results:
        (out / "feedback" / f"{r.student}.txt").write_text(feedback_text(r, questions, assignment), encoding="utf-8")
    return csv_path
