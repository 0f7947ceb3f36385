"""``python -m workbench.grading.worker``: grades submissions with ``otter run``, inside the sandbox.

The grader (:mod:`workbench.grading.grader`) starts one worker per
submission, in a sandbox of its own (:mod:`workbench.grading.sandbox`). The
worker runs ``otter run`` (:func:`otter.run.main`, the same code as the
command line) for each job it reads from standard input, one JSON object a
line::

    {"submission": PATH, "autograder": ZIP, "output_dir": DIR,
     "timeout": SECONDS, "tests": {"q1": N, ...}, "isolate_kernel": true, "kernel_tmp_bytes": N}

and answers each with one line on standard output, ``MARKER`` then JSON::

    {"ok": true, "record": [...], "cell_errors": [...], "cells_stopped": N,
     "cells_raised": N, "processes_killed": N}       the tests' calls, and what went wrong in cells
    {"ok": false, "error": "..."}                    otter failed; why

The worker is the Jupyter client; the student's code runs in the kernel.
With ``isolate_kernel`` every kernel starts in a sandbox of its own, inside
the worker's (:func:`workbench.grading.sandbox.kernel_command`, through
``jupyter_client``'s kernel command line, whatever the notebook's kernel
name): its own user and pid namespaces, no ``/proc``, none of the worker's
files. The kernel cannot see or signal the worker, and the worker's answers
go to a copy of its standard output that no other process holds (the
kernel's standard output and error are the worker's standard error, which
the grader does not read for answers).

``record`` is what the kernel wrote while otter ran the tests there: per
test case, the calls of the notebook's functions with their arguments and
results, as plain data (:mod:`workbench.grading.record`), read from the one
directory the kernel may write to that the worker reads (no symlink, no
FIFO). It is the kernel's data, trusted for nothing: the referee
(:mod:`workbench.grading.referee`) scores it outside the sandbox. The scores
otter computes in the kernel are not sent, and the worker never unpickles
anything the kernel made (otter's log server and its results pickle are cut
off: :func:`_no_pickles_from_the_kernel`).

``cells_stopped``, ``processes_killed`` and ``cell_errors`` are the worker's
own observation (:mod:`workbench.grading.watch`): its clock, its kills, its
listing of the kernel's processes; ``cells_raised`` counts the error outputs
the kernel sent. Without ``isolate_kernel`` (``--unsafe-no-sandbox``) the
kernel is a plain child of the worker, the same user: the same accounting
runs, as trustworthy as that user.

Everything else the worker and its kernels print goes to standard error.
The grader owns the notebook's wall-clock limit: it kills the sandbox of a
job that runs too long. The answer is read by the grader as JSON with a
size limit, never a file or a pickle it would load.
"""

from __future__ import annotations

import json
import os
import pathlib
import socket
import stat
import sys

from workbench.grading import sandbox, watch
from workbench.grading.kernel import LEFTOVER_MARKER, failure_answer, send_answer
from workbench.grading.watch import SETUP_TAG, STUDENT_TAG

MARKER = "@@workbench-grading@@ "

#: The environment variable naming the record file, for the grader's setup cell in the kernel.
RECORD_ENV = "WORKBENCH_GRADING_RECORD"

__all__ = ["MARKER", "RECORD_ENV", "SETUP_TAG", "STUDENT_TAG", "cap_cell_outputs", "main", "read_record"]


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
    try:  # the kernel writes this file: a symlink or a FIFO in its place is not followed or waited on
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return []
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return []
        text = f.read(RECORD_CHARS).decode("utf-8", errors="replace")
    record = []
    for line in text.splitlines():
        try:
            record.append(json.loads(line))
        except (json.JSONDecodeError, RecursionError):
            continue  # a line cut at the size limit, or one the notebook wrote
    return record


def _no_pickles_from_the_kernel() -> None:
    """Cut the two ways otter's client side unpickles what the kernel sends.

    ``otter run`` starts a TCP server that unpickles the kernel's log records,
    and loads the results pickle that its last cell writes: either would run
    the kernel's code in the worker. The worker uses neither (the record is
    JSON, the referee scores it), so the server is never started (the kernel's
    logging handler finds nothing listening and drops its records) and the
    results pickle is never read (otter carries on "without results").
    """
    import otter.execute

    def no_server():
        with socket.socket() as s:  # a port nothing listens on
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        return ("127.0.0.1", port), lambda: None

    class _NoPickle:
        @staticmethod
        def load(*args, **kwargs):
            raise RuntimeError("the worker does not unpickle what the kernel wrote")

        dump = staticmethod(lambda *args, **kwargs: None)

    otter.execute.start_server = no_server
    otter.execute.pickle = _NoPickle


def _isolate_kernels(bwrap: str, record_dir: pathlib.Path, tmp_bytes: int) -> None:
    """Start every kernel in a sandbox of its own (:func:`workbench.grading.sandbox.kernel_command`)."""
    from jupyter_client.manager import KernelManager

    original = getattr(KernelManager.format_kernel_cmd, "__wrapped__", KernelManager.format_kernel_cmd)
    overlay = sandbox.overlay_works(bwrap)

    def _isolated_kernel_cmd(self, extra_arguments=None):
        command = [sandbox.KERNEL_CONNECTION_FILE if arg == self.connection_file else arg for arg in original(self, extra_arguments)]
        work_dir = os.getcwd()  # otter's copy of the submission, where it starts the kernel
        return sandbox.kernel_command(
            command, bwrap=bwrap, connection_file=self.connection_file, work_dir=work_dir, record_dir=str(record_dir), tmp_bytes=tmp_bytes, overlay=overlay
        )

    _isolated_kernel_cmd.__wrapped__ = original

    KernelManager.format_kernel_cmd = _isolated_kernel_cmd


def main() -> int:
    # Answers go to a private copy of stdout (not inherited: os.dup makes it close-on-exec);
    # fd 1 itself (inherited by the kernels otter starts) and sys.stdout point to stderr from here on.
    answers = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)
    sys.stdout = sys.stderr

    import otter.run

    cap_cell_outputs()
    _no_pickles_from_the_kernel()
    processes = watch.KernelProcesses(isolated=False)
    watch.install(processes)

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
            record_dir = output_dir / "record"
            record_dir.mkdir(exist_ok=True)
            record_file = record_dir / "record.jsonl"
            record_file.unlink(missing_ok=True)
            os.environ[RECORD_ENV] = str(record_file)  # the kernels otter starts inherit it (the grader's setup cell reads it)
            processes.isolated = bool(job.get("isolate_kernel"))
            if processes.isolated:
                _isolate_kernels(sandbox.find_bwrap(), record_dir, int(job.get("kernel_tmp_bytes", 256 << 20)))
            else:
                watch.become_subreaper()  # detached processes stay the worker's descendants
            with watch.watching(processes, float(job.get("timeout", 10.0)), dict(job.get("tests", {}))) as seen:
                otter.run.main(job["submission"], autograder=job["autograder"], output_dir=str(output_dir), no_logo=True)
            answer = {"ok": True, "record": read_record(record_file), "cell_errors": seen.lines(), **seen.counts()}
        except BaseException as err:  # noqa: BLE001 -- a submission must never end the worker
            answer = failure_answer(err)
        send_answer(answers, MARKER, answer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
