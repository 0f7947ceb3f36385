"""Time limits inside the grading kernel: one looping cell or test case costs only itself.

``otter run`` executes a submission in a Jupyter kernel with no time limit:
a ``while`` loop that never ends hangs the whole grading run. The grader
(:mod:`workbench.grading.grader`) therefore puts one cell at the top of the
copy of each submission it grades::

    import workbench.grading.kernel
    workbench.grading.kernel.install_time_limits(10.0)

From then on, in that kernel,

* every cell of the submission may run for at most ``seconds``: past that a
  :class:`GradingTimeout` stops it, the error is recorded like any other, and
  execution goes on with the next cell (otter runs submissions with errors
  allowed);
* every test case (otter's exception-based ``@test_case`` functions) may run
  for at most ``seconds`` of its own: a test that calls a student function
  that never returns fails with the timeout message and the other tests of
  the question still count.

The limit is a ``SIGALRM`` timer, so it stops Python code (any loop written
in a notebook) with a readable ``GradingTimeout``, but not a single long
call into compiled code, nor a wait for a child process. It is the first,
friendly stop only: the grader does not rely on it. The worker, the Jupyter
client outside the kernel's sandbox, times every cell on its own clock and
stops it from there when this timer did not (it was turned off, or could not
act), and it lists, kills and counts the processes the kernel started
(:mod:`workbench.grading.watch`). A ``GradingTimeout`` counts as a stopped
cell only when the worker's clock says the cell ran the whole limit, so a
notebook that patches or imitates this module cannot change the CSV's
flags; it only loses the friendly message.
The kernel only reaps its children that have ended before and after each
cell (the worker kills them, a process that was not waited for would stay a
zombie). :data:`LEFTOVER_MARKER` starts the lines the worker adds to a
cell's output (a cell that printed too much).

With a record file, each test case also runs under
:func:`workbench.grading.record.record_test`, which writes down the test's
calls of the notebook's functions for the referee (:mod:`workbench.grading.referee`).

The sandbox (:mod:`workbench.grading.sandbox`) is what bounds the time, the
processes and the files of a hostile submission, the worker what reports
on them, and the referee, outside it, what scores it. Only the grader
imports this module, in the grading kernel (and :func:`descendants` in the
worker and the grader); physics modules never do.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import sys

__all__ = ["LEFTOVER_MARKER", "GradingTimeout", "command_line", "descendants", "failure_answer", "install_time_limits", "send_answer"]

#: Start of the lines the worker adds to a cell's output.
LEFTOVER_MARKER = "[workbench grading]"


def descendants(pid: int) -> list[int]:
    """Process ids of all live descendants of ``pid``, children first (Linux ``/proc``; [] elsewhere).

    Zombies (killed, not yet reaped) are left out.
    """
    children: dict[int, list[int]] = {}
    zombies = set()
    for entry in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            stat = entry.read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[-1].split()  # after "pid (command)": state, ppid, ...
        child = int(entry.parent.name)
        children.setdefault(int(fields[1]), []).append(child)
        if fields[0] in ("Z", "X"):
            zombies.add(child)
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return [p for p in found if p not in zombies]


def command_line(pid: int) -> str:
    """The command line of process ``pid``, short (for messages); ``?`` if it is gone."""
    try:
        raw = pathlib.Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "?"
    argv = raw.decode("utf-8", errors="replace").split("\0")
    return " ".join(" ".join([argv[0].rsplit("/", 1)[-1], *argv[1:]]).split())[:60] or "?"


def _reap() -> None:
    """Reap this process's children that have ended (killed by the worker, or done); never blocks."""
    while True:
        try:
            reaped, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if reaped == 0:
            return


class GradingTimeout(Exception):
    """A cell or a test case ran past the grading time limit.

    An ``Exception`` (not a ``BaseException`` like ``KeyboardInterrupt``), so
    that otter records it as a failed test case and carries on.
    """


class _Limits:
    seconds: float = 10.0
    what: str | None = None  # what the armed timer is timing; None when disarmed
    fired: bool = False  # the timer has stopped ``what`` once already
    record_to: str | None = None  # the file each test case's record is appended to (workbench.grading.record)

    @classmethod
    def arm(cls, what: str, seconds: float | None = None) -> None:
        seconds = cls.seconds if seconds is None else seconds
        cls.what, cls.fired = what, False
        # After the first alarm, one every second until disarmed: code that
        # swallows the first GradingTimeout (``except Exception``) gets another.
        signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)

    @classmethod
    def disarm(cls) -> float:
        """Stop the timer; the seconds it had left (0 if none was running)."""
        cls.what = None
        remaining, _ = signal.setitimer(signal.ITIMER_REAL, 0)
        return remaining


def _on_alarm(signum, frame):
    what = _Limits.what
    if what is None:  # the timer ran out between two cells: nothing to stop
        return
    if _Limits.fired and sys.exc_info()[1] is not None:
        # A repeat while an exception is being handled: most likely IPython
        # still reporting the first GradingTimeout. Let it finish.
        return
    _Limits.fired = True
    raise GradingTimeout(
        f"{what} did not finish within {_Limits.seconds:g} s and was stopped: "
        "look for a loop that never ends (a while loop whose condition never changes)"
    )


def _timed_call_func(self, global_environment):
    """``otter.test_files.test_case.call_func`` under a time limit of its own.

    Same body as otter's (parameters named like notebook variables get their
    values, ``env`` gets the whole environment), with the same frame depth, so
    otter's error messages still point at the failing line of the test. With a
    record file the test runs under :func:`workbench.grading.record.record_test`
    instead (deeper frames; otter's verdict here is then not the score, the
    referee's is).
    """
    params = self._get_func_params()
    kwargs = {p: (global_environment if p == "env" else global_environment.get(p, None)) for p in params}
    cell_what = _Limits.what
    cell_left = _Limits.disarm()
    _Limits.arm(getattr(self.test_func, "__name__", "this test"))
    try:
        if _Limits.record_to is None:
            self.test_func(**kwargs)
        else:
            from workbench.grading.record import record_test

            record_test(self, kwargs, _Limits.record_to)
    finally:
        _Limits.disarm()
        if cell_what is not None:  # give the surrounding cell back the time it had left
            _Limits.arm(cell_what, max(cell_left, 1e-3))


def _forget_limits_in_child() -> None:
    """A process forked from the kernel times nothing (``os.register_at_fork``).

    A child inherits a pending alarm of its parent; raising GradingTimeout in
    it would send a copy of the kernel on through the notebook's cells.
    """
    _Limits.what, _Limits.fired = None, True
    signal.setitimer(signal.ITIMER_REAL, 0)


def _before_cell(info=None):
    _reap()
    _Limits.arm("this cell")


def _after_cell(result=None):
    _Limits.disarm()
    _reap()


def install_time_limits(seconds: float, record_to: str | None = None) -> None:
    """Limit every later cell and every test case of this kernel to ``seconds``.

    With ``record_to``, every test case also appends the record of its calls
    of the notebook's functions to that file (:mod:`workbench.grading.record`),
    for the referee that scores them outside this process.

    Call once, from a cell of the kernel that runs the submission (it needs
    IPython's cell events and the main thread, where signals are delivered).
    Calling it again only changes the limit and the record file.
    """
    from IPython import get_ipython
    from otter.test_files.exception_test import test_case

    seconds = float(seconds)
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds!r}")
    _Limits.seconds = seconds
    _Limits.record_to = None if record_to is None else str(record_to)
    if getattr(test_case.call_func, "__name__", "") != "_timed_call_func":
        signal.signal(signal.SIGALRM, _on_alarm)
        os.register_at_fork(after_in_child=_forget_limits_in_child)
        test_case.call_func = _timed_call_func
        shell = get_ipython()
        if shell is not None:
            shell.events.register("pre_run_cell", _before_cell)
            shell.events.register("post_run_cell", _after_cell)


# --- the one answer a grading process sends back ------------------------------------------------


def failure_answer(err: BaseException) -> dict:
    """The answer of a worker or referee that failed: ``{"ok": False, "error": "Type: message"}`` (one line, ≤ 500 characters)."""
    message = " ".join(str(err).split()) or type(err).__name__
    return {"ok": False, "error": f"{type(err).__name__}: {message[:500]}"}


def send_answer(stream, marker: str, answer: dict) -> None:
    """Write ``marker`` and the answer as JSON on one line, which the grader looks for in the process's output."""
    stream.write(marker + json.dumps(answer) + "\n")
    stream.flush()
