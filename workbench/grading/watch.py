"""In the worker, outside the student's kernel: the per-cell time limit and the process count, by the worker's own clock and eyes.

The worker (:mod:`workbench.grading.worker`) is the Jupyter *client*:
``otter run`` executes the notebook through nbclient, and the student's
code runs in a kernel that, in the sandbox, is a sandbox of its own inside
the worker's (:func:`workbench.grading.sandbox.kernel_command`: its own user
and pid namespaces, no ``/proc``, none of the worker's files). From there
the kernel cannot see, signal or trace the worker, nor write to its output.
What this module reports about the cells is therefore the worker's own
observation, not what the kernel says:

* **the time limit.** Every cell gets a budget on the worker's clock: the
  per-cell ``timeout``, plus ``timeout`` for each test case the cell may run
  (a ``grader.check("q1")`` cell, otter's final cell that runs every test),
  plus a margin (:data:`MARGIN_S`). The kernel's own timer
  (:mod:`workbench.grading.kernel`) normally stops a Python loop first, at
  ``timeout``, with a readable ``GradingTimeout``. When the budget runs out
  the worker itself acts: it kills every process the kernel started (a cell
  waiting in ``os.system`` then returns), then, if the cell has still not
  finished, interrupts the kernel (``SIGINT``), and if it has not finished
  :data:`GRACE_S` later (the timer and the interrupt were disabled, or a
  loop in compiled code holds the interpreter), kills the kernel and every
  process in its sandbox and starts a new kernel. In that kernel the
  grading set-up cells and the cells before the stopped one (all but those
  stopped) are run again, quietly (their outputs and errors are not kept or
  counted again, the processes they leave are killed and counted); then
  the cells after it run there. What the stopped cell itself defined is
  lost, so the questions that need it fail (their tests run again in the
  new kernel, and the last run of a test is the one scored). A cell run
  again that does not finish in its budget ends the replay: the kernel is
  replaced once more, with the set-up cells only.
* **cells_stopped** counts the student's cells the worker had to act on,
  and those that ended in a ``GradingTimeout`` after running at least
  ``timeout`` seconds by the worker's clock (the kernel's friendly stop). A
  ``GradingTimeout`` raised sooner is an ordinary error, and a cell cannot
  hide from the worker's budget.
* **processes_killed** counts the processes the kernel started that the
  worker killed: after every cell it lists, in ``/proc`` (it sees the
  kernel's pid namespace from outside), every process of the kernel's
  sandbox but the kernel and bubblewrap's two, kills them until none is
  left, and counts them; plus those it killed at a budget's end. Detaching
  (``setsid``, a double fork) does not hide a process: it is still in the
  kernel's pid namespace, a descendant of the kernel's bubblewrap.
* **cells_raised** counts the student's cells that ended with an error
  output, as the kernel sent it: a notebook can hide its own errors (as a
  ``try``/``except`` would), not invent the other two counts.

A kernel can still answer for a cell early and go on computing in a thread:
the cell then counts as finished (it did reply within its budget), and
the computation runs on, bounded by the notebook's wall-clock limit and the
sandbox's CPU limit.

Without the sandbox (``--unsafe-no-sandbox``) the kernel is a plain child of
the worker, which makes itself a child subreaper so that detached processes
are still its descendants; the same accounting runs, but the kernel is the
instructor's user, able to signal or trace the worker: the counts are then as
trustworthy as that user.
"""

from __future__ import annotations

import asyncio
import copy
import ctypes
import dataclasses
import os
import pathlib
import re
import signal
import time

from workbench.grading.kernel import command_line, descendants

#: Seconds past a cell's budget before the worker acts (the kernel's own timer normally stops a loop first).
MARGIN_S = 1.0
#: Seconds a cell gets to finish after its processes were killed, before the worker interrupts the kernel.
SETTLE_S = 0.5
#: Seconds a cell gets to finish after the interrupt, before the worker kills its kernel.
GRACE_S = 3.0
#: Extra seconds for the grading set-up cells (importing otter and the package in a fresh kernel).
SETUP_ALLOWANCE_S = 60.0

#: Tag of the time-limit cell the grader puts on top of each submission.
SETUP_TAG = "workbench_grading_setup"
#: Tag the grader gives every code cell of the submission (and takes from any other cell): the student's cells.
STUDENT_TAG = "workbench_grading_student"

_CHECKS = re.compile(r"\.check\(\s*[\"']([^\"']+)[\"']")


def is_student_cell(cell) -> bool:
    """A code cell of the submission, as the grader tagged it (otter's cells and the grader's set-up cell have no such tag).

    The tag, not the cell's source, decides: a student's cell that imitates
    otter's cells is still the student's, and the grader removes the tags a
    submission gave its own cells.
    """
    return cell.get("cell_type") == "code" and STUDENT_TAG in cell.get("metadata", {}).get("tags", [])


def first_line(cell) -> str:
    return next((line.strip() for line in cell.get("source", "").splitlines() if line.strip()), "(empty cell)")[:70]


def _processes(names: list[str]) -> str:
    count = f"{len(names)} process{'es' if len(names) != 1 else ''}"
    shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
    return f"{count} ({shown})"


def _nspid(pid: int) -> list[str]:
    """The pid of ``pid`` in each pid namespace from this ``/proc``'s down to its own ([] if gone)."""
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("NSpid:"):
                return line.split()[1:]
    except OSError:
        pass
    return []


def become_subreaper() -> None:
    """Orphaned descendants are reparented to this process (Linux ``PR_SET_CHILD_SUBREAPER``)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


class KernelProcesses:
    """The processes of the kernel that ``km`` (a jupyter_client kernel manager) started, seen from the worker."""

    def __init__(self, isolated: bool):
        self.isolated = isolated
        self.km = None

    def _launched(self):
        process = getattr(getattr(self.km, "provisioner", None), "process", None)
        return process if process is not None and process.returncode is None else None

    def tree(self) -> tuple[int | None, set[int], list[int]]:
        """``(kernel pid, the kernel's own processes, every other process it started)``.

        Isolated, the kernel manager started bubblewrap, whose pid namespace
        holds bubblewrap's init (pid 1 there), the kernel (pid 2) and
        whatever the kernel started, however detached. Unsandboxed, the
        kernel is the started process and the rest are the worker's other
        descendants (orphans come to the worker, a subreaper).
        """
        process = self._launched()
        if process is None:
            return None, set(), []
        if not self.isolated:
            return process.pid, {process.pid}, [p for p in descendants(os.getpid()) if p != process.pid]
        own_ns = _nspid(os.getpid())
        if not own_ns:
            raise RuntimeError("the kernel's processes cannot be told apart here: /proc/PID/status has no NSpid (Linux 4.1 or later)")
        depth = len(own_ns) + 1
        own, kernel, others = {process.pid}, None, []
        for pid in descendants(process.pid):
            ns = _nspid(pid)
            if len(ns) == depth and ns[-1] in ("1", "2"):
                own.add(pid)
                kernel = pid if ns[-1] == "2" else kernel
            else:
                others.append(pid)
        return kernel, own, others

    def _kill(self, pids) -> None:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

    def _reap(self, pids) -> None:
        """Reap those of ``pids`` that are the worker's own children (orphans it adopted, unsandboxed)."""
        for pid in pids:
            try:
                os.waitpid(pid, os.WNOHANG)
            except (ChildProcessError, OSError):
                pass

    def kill_others(self) -> list[str]:
        """Kill every process the kernel started, in rounds until none is left; their command lines."""
        killed: dict[int, str] = {}
        for _ in range(50):
            _, _, others = self.tree()
            fresh = [p for p in others if p not in killed]
            if not others:
                break
            for pid in fresh:
                killed[pid] = command_line(pid)
            self._kill(others)
            time.sleep(0.05)
            self._reap(others)
        return list(killed.values())

    def interrupt(self) -> None:
        kernel, _, _ = self.tree()
        if kernel is not None:
            try:
                os.kill(kernel, signal.SIGINT)
            except (ProcessLookupError, PermissionError):
                pass

    def kill_all(self) -> list[str]:
        """Kill the kernel and everything in its sandbox; the command lines of the processes it had started."""
        names = self.kill_others()
        for _ in range(50):
            kernel, own, others = self.tree()
            if not own and not others:
                break
            names += [command_line(p) for p in others]
            self._kill([*others, *own])
            time.sleep(0.05)
            self._reap(others)
        return names


@dataclasses.dataclass
class CellReport:
    """What the worker saw of one executed cell."""

    index: int
    student: bool
    line: str
    seconds: float = 0.0
    stopped: bool = False  # the worker's budget ran out, or a GradingTimeout after the full limit
    acted: bool = False  # the worker's budget ran out: it killed the cell's processes
    interrupted: bool = False  # ... then interrupted the kernel
    restarted: bool = False  # ... then killed the kernel and started a new one
    killed_at_limit: list[str] = dataclasses.field(default_factory=list)
    left_running: list[str] = dataclasses.field(default_factory=list)
    left_by_replay: list[str] = dataclasses.field(default_factory=list)  # by the cells run again in the new kernel
    error: str = ""  # "Name: message" of the cell's first error output


class Watch:
    """The per-cell budget, the kills and the reports of one job (one notebook)."""

    def __init__(self, processes: KernelProcesses, timeout: float, tests: dict[str, int]):
        self.processes = processes
        self.timeout = float(timeout)
        self.tests = {str(k): int(v) for k, v in tests.items()}
        self.reports: list[CellReport] = []

    def _tests_in(self, source: str) -> int:
        if "check_all(" in source or "Checker.check_if_not_already_checked" in source:
            return sum(self.tests.values())
        return sum(self.tests.get(name, 0) for name in _CHECKS.findall(source))

    def budget(self, cell, setup: bool) -> float:
        seconds = self.timeout * (1 + self._tests_in(cell.get("source", "")))
        return seconds + (SETUP_ALLOWANCE_S if setup else 0.0)

    async def execute(self, original, client, cell, cell_index, execution_count=None, store_history=True):
        """Run nbclient's ``async_execute_cell`` under the worker's budget, then kill and count what the cell left."""
        from nbclient.exceptions import DeadKernelError

        self.processes.km = client.km
        setup_index = _setup_index(client.nb)
        report = CellReport(cell_index, is_student_cell(cell), first_line(cell))
        self.reports.append(report)
        budget = self.budget(cell, setup=setup_index is None or cell_index <= setup_index)
        start = time.monotonic()
        task = asyncio.ensure_future(original(client, cell, cell_index, execution_count, store_history))
        done, _ = await asyncio.wait({task}, timeout=budget + MARGIN_S)
        if not done:
            report.acted = report.stopped = True
            report.killed_at_limit += self.processes.kill_others()
            done, _ = await asyncio.wait({task}, timeout=SETTLE_S)
            if not done:
                report.interrupted = True
                self.processes.interrupt()
                done, _ = await asyncio.wait({task}, timeout=GRACE_S)
            if not done:
                report.restarted = True
                report.killed_at_limit += self.processes.kill_all()
                done, _ = await asyncio.wait({task}, timeout=5.0)  # nbclient notices the dead kernel within a second
                if not done:
                    task.cancel()
                try:
                    await task
                except (DeadKernelError, asyncio.CancelledError, Exception):
                    pass
        report.seconds = time.monotonic() - start
        if not report.restarted:
            result = task.result()  # a kernel that died by itself (os._exit, a crash) ends the notebook: DeadKernelError
            report.left_running = self.processes.kill_others()
        else:
            result = cell
            report.left_by_replay = await self._restart(original, client, setup_index, cell_index)
            from nbformat.v4 import new_output

            message = (
                f"the cell did not stop within {budget:g} s, even when interrupted: its kernel was killed and a new one started, "
                "in which the cells before it were run again; the cells after it run there, without what this cell defined"
            )
            cell.setdefault("outputs", []).append(new_output("error", ename="GradingKernelRestarted", evalue=message, traceback=[message]))
            client.nb["cells"][cell_index] = cell
        errors = [o for o in cell.get("outputs", []) if o.get("output_type") == "error"]
        if errors and not report.restarted:
            evalue = " ".join(str(errors[0].get("evalue", "")).split())
            report.error = f"{errors[0].get('ename')}: {evalue[:300]}"
            if errors[0].get("ename") == "GradingTimeout" and report.seconds >= self.timeout:
                report.stopped = True
        return result

    async def _run_quietly(self, original, client, index: int, seconds: float) -> None:
        """Run cell ``index`` again in the current kernel, keeping the executed notebook's outputs as they were."""
        kept = client.nb.cells[index]
        try:
            await asyncio.wait_for(original(client, copy.deepcopy(kept), index, None, False), seconds)
        finally:
            client.nb.cells[index] = kept

    async def _new_kernel(self, original, client, setup_index: int | None) -> None:
        """A new kernel, with the grading set-up cells (otter's and the time limits) run again."""
        from jupyter_core.utils import ensure_async

        await ensure_async(client.km.restart_kernel(now=True))
        await ensure_async(client.kc.wait_for_ready(timeout=SETUP_ALLOWANCE_S))
        for index in range(0 if setup_index is None else setup_index + 1):
            cell = client.nb.cells[index]
            if cell.get("cell_type") == "code" and cell.get("source", "").strip():
                await self._run_quietly(original, client, index, SETUP_ALLOWANCE_S + self.timeout)

    async def _restart(self, original, client, setup_index: int | None, stopped_index: int) -> list[str]:
        """A new kernel in which the cells before ``stopped_index`` that were not stopped are run again; the processes they left.

        Their outputs are not kept, nor counted again. If one of them does not
        finish within its budget this time, the kernel is replaced once more
        and the replay given up: the later cells then run without it.
        """
        from nbclient.exceptions import DeadKernelError

        await self._new_kernel(original, client, setup_index)
        killed = self.processes.kill_others()
        stopped = {r.index for r in self.reports if r.stopped}
        first = 0 if setup_index is None else setup_index + 1
        for index in range(first, stopped_index):
            cell = client.nb.cells[index]
            if cell.get("cell_type") != "code" or not cell.get("source", "").strip() or index in stopped:
                continue
            try:
                await self._run_quietly(original, client, index, self.budget(cell, setup=False) + MARGIN_S)
            except (asyncio.TimeoutError, DeadKernelError):
                killed += self.processes.kill_all()
                await self._new_kernel(original, client, setup_index)
                break
            finally:
                killed += self.processes.kill_others()
        return killed

    # --- the answer ------------------------------------------------------------------------------

    def counts(self) -> dict[str, int]:
        student = [r for r in self.reports if r.student]
        return {
            "cells_stopped": sum(r.stopped for r in student),
            "cells_raised": sum(bool(r.error) and not r.stopped for r in student),
            "processes_killed": sum(len(r.killed_at_limit) + len(r.left_running) + len(r.left_by_replay) for r in self.reports),
        }

    def lines(self) -> list[str]:
        """One line per cell that was stopped, raised, or left processes running (for the feedback)."""
        lines = []
        for r in self.reports:
            what = f"the cell starting `{r.line}`" if r.student else "the grading cell running the tests"
            if r.stopped:
                text = f"{what} was stopped at the {self.timeout:g} s limit"
                if r.error and not r.acted:  # the kernel's own stop, with its message (after the worker acted, it would mislead)
                    text += f": it raised {r.error}"
                if r.killed_at_limit:
                    text += f"; the {_processes(r.killed_at_limit)} it had started were killed"
                if r.restarted:
                    text += (
                        "; it did not stop when the grader interrupted it, so its kernel was killed and a new one started, "
                        "in which the cells before it were run again: the cells after it ran without what this cell defined"
                    )
                elif r.interrupted:
                    text += "; the grader interrupted it (it had turned the time limit off, or was stuck)"
                lines.append(text)
            elif r.error and r.student:
                lines.append(f"{what} raised {r.error}")
            if r.left_running:
                lines.append(f"{what} left {_processes(r.left_running)} running: killed when the cell ended")
            if r.left_by_replay:
                lines.append(f"the cells run again after {what} left {_processes(r.left_by_replay)} running: killed")
        return lines


def _setup_index(nb) -> int | None:
    for index, cell in enumerate(nb.cells):
        if SETUP_TAG in cell.get("metadata", {}).get("tags", []):
            return index
    return None


_CURRENT: list[Watch] = []


def install(processes: KernelProcesses) -> None:
    """Route every cell nbclient executes in this process through the current :class:`Watch` (:func:`watching`)."""
    from nbclient.client import NotebookClient

    original = NotebookClient.async_execute_cell
    if getattr(original, "__name__", "") == "_watched_execute_cell":
        return

    async def _watched_execute_cell(self, cell, cell_index, execution_count=None, store_history=True):
        if not _CURRENT or cell.get("cell_type") != "code" or not cell.get("source", "").strip():
            return await original(self, cell, cell_index, execution_count, store_history)
        return await _CURRENT[-1].execute(original, self, cell, cell_index, execution_count, store_history)

    NotebookClient.async_execute_cell = _watched_execute_cell
    NotebookClient.execute_cell = _run_sync(_watched_execute_cell)


def _run_sync(coro):
    from jupyter_core.utils import run_sync

    return run_sync(coro)


class watching:
    """``with watching(processes, timeout, tests) as watch:`` every cell run meanwhile is watched by ``watch``."""

    def __init__(self, processes: KernelProcesses, timeout: float, tests: dict[str, int]):
        self.watch = Watch(processes, timeout, tests)

    def __enter__(self) -> Watch:
        _CURRENT.append(self.watch)
        return self.watch

    def __exit__(self, *exc):
        _CURRENT.remove(self.watch)
        return False
