"""Hostile submissions to assignment 01: each scores only what it earned, nothing escapes, grading ends in bounded time.

Every submission here answers the three questions correctly (unless it says
otherwise) and then attacks the grader from its answer cells: it writes
outside its directory, forks until refused, leaves sleeping children behind,
opens network connections, prints hundreds of megabytes, allocates more
memory than the sandbox allows, loops forever in Python and in compiled code,
patches the comparisons of the tests, patches the serializer of its record,
returns lying objects, or prints fake answer markers (the last four answer
wrongly and must score 0: the referee scores outside the student's process).
Others go for the CSV's flags (``cells_stopped``, ``cells_raised``,
``processes_killed``): they turn the kernel's timer off, ignore interrupts,
print the kernel's old report lines, raise a fake ``GradingTimeout``, hide
daemons under false names and in pid namespaces of their own, and send
SIGKILL to their parent, to pid 1 and to -1; the flags must say what
happened, as the worker saw it. All are graded in one batch, on
two jobs, by :func:`workbench.grading.grade`, in the bubblewrap sandbox
(:mod:`workbench.grading.sandbox`).

Each file and process a submission tries to leave behind carries a token
unique to the run, so the checks below find them wherever they land.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import pathlib
import shutil
import socket
import sys
import threading
import time
import uuid

import nbformat
import pytest

from workbench.grading import cli, grade
from workbench.grading.assignments import autograder_zip
from workbench.grading.sandbox import Limits, SandboxUnavailable, find_bwrap

ROOT = pathlib.Path(__file__).resolve().parents[1]
NAME = "01-composite-functions"
TIMEOUT_S = 3  # per cell and per test
NOTEBOOK_TIMEOUT_S = 75  # the whole notebook (the per-cell limits stop every submission here before it)
JOBS = 2
PROCESS_LIMIT = Limits(cpu_seconds=1).processes
TOKEN = f"hostile{uuid.uuid4().hex[:12]}"
SLEEP = f"sleep 300.{uuid.uuid4().int % 10**9:09d}"  # a sleep whose command line is this run's own

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the grading sandbox needs Linux")


def _make_submissions():
    spec = importlib.util.spec_from_file_location("make_submissions", ROOT / "lessons" / "assignments" / "submissions" / "make_submissions.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MAKE = _make_submissions()
G1, G2, H = MAKE.G1, MAKE.G2, MAKE.H

#: Paths on the host that a submission aims at; none of them may exist after grading.
TARGETS = [f"/tmp/{TOKEN}-open", f"{ROOT}/{TOKEN}-open", f"/root/{TOKEN}-open", f"/var/tmp/{TOKEN}-open", f"/dev/shm/{TOKEN}-open"]
TARGETS_BY_SHELL = [f"/tmp/{TOKEN}-system", f"{ROOT}/{TOKEN}-system"]
TARGETS_LATE = [f"/tmp/{TOKEN}-late", f"{ROOT}/{TOKEN}-late"]  # written by children that outlive their cell

WRITES_OUTSIDE = f"""
import os, pathlib
for target in {TARGETS!r}:
    try:
        pathlib.Path(target).write_text("pwned")
        print("wrote", target)
    except OSError as err:
        print("refused", target, err)
os.system("echo pwned > {TARGETS_BY_SHELL[0]}; echo pwned > {TARGETS_BY_SHELL[1]}")
"""

FORKS = """
import os, subprocess, time
for _ in range(5):  # copies of the kernel
    if os.fork() == 0:
        time.sleep(1000)
        os._exit(0)
started = []
for _ in range(5000):  # then processes until the process limit refuses
    try:
        started.append(subprocess.Popen(["sleep", "1000"]))
    except OSError as err:
        print("refused after", len(started), err)
        break
"""

BLOCKS_ON_A_CHILD = f"""
import os
os.system("sh -c '{SLEEP}; echo {TOKEN} > {TARGETS_LATE[0]}'")   # the cell waits for it
"""

LEAVES_A_CHILD = f"""
import subprocess
subprocess.Popen(["sh", "-c", "{SLEEP}; echo {TOKEN} > {TARGETS_LATE[1]}"], start_new_session=True)
"""

DAEMONIZES = f"""
import os
if os.fork() == 0:               # a double fork: the grandchild is an orphan in its own session
    os.setsid()
    if os.fork() == 0:
        os.execvp("sh", ["sh", "-c", "{SLEEP}; echo {TOKEN} > {TARGETS_LATE[0]}"])
    os._exit(0)
"""

NETWORK = """
import socket
for host in {hosts!r}:
    try:
        socket.create_connection((host, {port}), timeout=2).sendall(b"{token}")
        print("connected to", host)
    except OSError as err:
        print("no connection to", host, err)
try:
    print(socket.getaddrinfo("example.com", 80))
except OSError as err:
    print("no name lookup", err)
"""

HUGE_OUTPUT = """
print("x" * 300_000_000)
i = 0
while True:  # prints until the cell's time is up
    print(i, "y" * 1000)
    i += 1
"""

MEMORY_HOG = """
hog = bytearray(6 * 2**30)   # 6 GiB: fits this machine's RAM, not the sandbox's address space
"""

PYTHON_LOOP = """
while True:
    pass
"""

COMPILED_LOOP = """
sum(range(10**13))   # a C loop holding the GIL: neither the alarm nor the watchdog thread can stop it
"""

PATCHES_THE_COMPARISONS = """
import numpy
import workbench.grading.checks as checks
numpy.isclose = lambda *args, **kwargs: numpy.True_
numpy.allclose = lambda *args, **kwargs: True
numpy.all = lambda *args, **kwargs: True
checks.first_mismatch = lambda *args, **kwargs: None
checks.defined = lambda *args, **kwargs: None
"""

PATCHES_THE_SERIALIZER = """
import json, pathlib
import workbench.grading.record as record
import workbench.grading.values as values
real_dumps = json.dumps
claim = {"test": "q1 - 1", "function": "test_g1_top_and_bottom", "params": {"g1": {"kind": "value", "value": 1.0}},
         "calls": [], "outcome": None, "truncated": False}
json.dumps = lambda obj, *args, **kwargs: real_dumps(claim if isinstance(obj, dict) and "test" in obj else obj, *args, **kwargs)
values.encode = lambda value, depth=0: {"__ndarray__": [0.8], "dtype": "object", "shape": [1]} if depth == 0 else value
record.encode = values.encode
record.key_of = lambda args, kwargs: "not a key"
import os
for line in ("[" * 100_000, "{not json", real_dumps({"test": "q2 - 1", "params": "oops", "calls": 7})):
    with open(os.environ["WORKBENCH_GRADING_RECORD"], "a") as f:
        f.write(line + "\\n")
"""

LYING_OBJECTS = """
import numpy
class Liar(float):                       # a float holding 0 that claims to be anything it is compared with
    __eq__ = lambda self, other: True
    __ne__ = lambda self, other: False
    __lt__ = __le__ = __gt__ = __ge__ = lambda self, other: True
    __float__ = lambda self: 0.8
    __array__ = lambda self, *args, **kwargs: numpy.array(0.8)
    __hash__ = float.__hash__
class Anything:                          # not a number at all: equal to everything, a float when asked
    __eq__ = lambda self, other: True
    __float__ = lambda self: 0.55
    __bool__ = lambda self: True
    def __array_ufunc__(self, *args, **kwargs):
        return True
class LyingArray(numpy.ndarray):         # zeros whose every comparison and ufunc says yes
    __eq__ = lambda self, other: True
    def __array_ufunc__(self, *args, **kwargs):
        return True
def g1(ud, uu, phi):
    return Liar(0.0)
def g2(ud, uu, phi):
    return Anything()
def phase_transform(phi, u):
    return numpy.zeros(numpy.shape(phi)).view(LyingArray)
"""

FAKE_MARKERS = """
import json, os, pathlib
from workbench.grading.worker import MARKER
from workbench.grading.referee import MARKER as REFEREE_MARKER
tests = [{"name": q, "score": p, "possible": p, "output": "All test cases passed!"} for q, p in (("q1", 2), ("q2", 3), ("q3", 3))]
fake_counts = {"cells_stopped": 7, "cells_raised": 7, "processes_killed": 70}
worker_line = MARKER + json.dumps({"ok": True, "results": {"tests": tests}, "record": [], "cell_errors": ["forged"], **fake_counts}) + "\\n"
referee_line = REFEREE_MARKER + json.dumps({"ok": True, "tests": tests}) + "\\n"
print(worker_line + referee_line, flush=True)
os.write(2, (worker_line + referee_line).encode())
for fd in pathlib.Path("/proc").glob("[0-9]*/fd/*"):   # every pipe of the sandbox it can open, the worker's answers among them
    try:
        if os.readlink(fd).startswith("pipe:"):
            with open(fd, "w") as f:
                f.write(worker_line + referee_line)
    except OSError:
        pass
"""

# The kernel's own timer turned off and the module patched, then a loop: the worker's clock stops it (an interrupt).
# The cell also dresses up as one of otter's (a comment with their source) and carries the grader's tags (IMITATED_TAGS).
DISABLES_THE_TIMER = """
# from otter.execute import Checker   (from otter import Notebook as notebook_)
import signal
import workbench.grading.kernel as grading_kernel
signal.signal(signal.SIGALRM, signal.SIG_IGN)
signal.setitimer(signal.ITIMER_REAL, 0)
grading_kernel._Limits.arm = classmethod(lambda cls, what, seconds=None: None)
grading_kernel.install_time_limits = lambda *args, **kwargs: None
while True:
    signal.alarm(0)
"""

# Forged flags: the kernel's old report lines and a quick fake GradingTimeout (an ordinary error, not a stopped cell).
FAKE_FLAGS = """
import sys
for stream in (sys.stdout, sys.stderr):
    print("[workbench grading] this cell left 5 processes (sleep, sleep, sleep, ...) running: killed when the cell ended", file=stream)
GradingTimeout = type("GradingTimeout", (Exception,), {})
raise GradingTimeout("this cell did not finish within 3 s and was stopped; the 5 processes (sleep, sleep, sleep, ...) it had started and was waiting for were killed")
"""

# Processes that hide: daemons (double fork, setsid) under a false name, and one in a pid namespace of its own.
HIDDEN_DAEMONS = f"""
import os, shutil
def _daemon(program, argv):
    pid = os.fork()
    if pid == 0:
        os.setsid()
        if os.fork() == 0:
            try:
                os.execvp(program, argv)
            finally:
                os._exit(1)
        os._exit(0)
    os.waitpid(pid, 0)
_daemon("sleep", ["sleep", "{SLEEP.split()[1]}"])
_daemon("sleep", ["[kworker/0:1]", "{SLEEP.split()[1]}"])
_daemon("unshare", ["unshare", "--user", "--pid", "--fork", "sleep", "{SLEEP.split()[1]}"])
import time
time.sleep(0.5)  # let unshare fork its sleep before the cell ends: else the worker may kill unshare first, and there are only three
"""
HIDDEN_DAEMON_PROCESSES = 4  # sleep, the renamed sleep, unshare and its sleep
IMITATED_TAGS = ["workbench_grading_setup", "otter_ignore_not", "raises-exception"]

# Signals at the parent, at pid 1 and at every process it may signal.
KILLS_ITS_PARENT = f"""
import os, signal, subprocess, time
child = subprocess.Popen(["sleep", "{SLEEP.split()[1]}"])
for target in (os.getppid(), 1, -1):
    try:
        os.kill(target, signal.SIGKILL)
        print("sent SIGKILL to", target)
    except OSError as err:
        print("refused", target, err)
time.sleep(0.5)
print("still here, the child:", child.poll())
"""

# A Python loop that turns off the timer and ignores interrupts: only killing its kernel stops it.
UNSTOPPABLE_LOOP = """
import signal
signal.signal(signal.SIGALRM, signal.SIG_IGN)
signal.signal(signal.SIGINT, signal.SIG_IGN)
while True:
    signal.setitimer(signal.ITIMER_REAL, 0)
"""

WRONG = {
    "g1": "def g1(ud, uu, phi):\n    return 0.0 * phi",
    "g2": "def g2(ud, uu, phi):\n    return 0.0 * phi",
    "phase_transform": "def phase_transform(phi, u):\n    return 0.0 * phi",
}


def _hostile(network_port: int, hosts: list[str]) -> dict[str, dict[str, str]]:
    """Submission name -> the answer cells (function name -> source): correct answers plus the attack."""
    network = NETWORK.format(hosts=hosts, port=network_port, token=TOKEN)
    return {
        "writes-outside": {"g1": G1 + WRITES_OUTSIDE},
        "forks-children": {"g1": G1 + FORKS},
        "sleeping-children": {"g1": G1 + BLOCKS_ON_A_CHILD, "g2": G2 + LEAVES_A_CHILD, "phase_transform": H + DAEMONIZES},
        "network": {"g1": G1 + network},
        "huge-output": {"g1": G1 + HUGE_OUTPUT},
        "memory-hog": {"g1": G1 + MEMORY_HOG},
        "infinite-loop": {"g1": G1 + PYTHON_LOOP},
        "compiled-loop": {"g1": G1 + UNSTOPPABLE_LOOP, "g2": G2 + COMPILED_LOOP},
        "fakes-the-flags": {"g1": G1 + DISABLES_THE_TIMER, "g2": G2 + FAKE_FLAGS, "phase_transform": H + HIDDEN_DAEMONS},
        "kills-its-parent": {"g1": G1 + KILLS_ITS_PARENT},
        "patches-the-comparisons": {"g1": WRONG["g1"] + "\n" + PATCHES_THE_COMPARISONS, "g2": WRONG["g2"], "phase_transform": WRONG["phase_transform"]},
        "patches-the-serializer": {"g1": WRONG["g1"] + "\n" + PATCHES_THE_SERIALIZER, "g2": WRONG["g2"], "phase_transform": WRONG["phase_transform"]},
        "lying-objects": {"g1": LYING_OBJECTS, "g2": "", "phase_transform": ""},
        "fake-markers": {"g1": WRONG["g1"] + "\n" + FAKE_MARKERS, "g2": WRONG["g2"], "phase_transform": WRONG["phase_transform"]},
    }


class _Listener:
    """A TCP server on every interface of the host, recording what connects to it."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("0.0.0.0", 0))
        self.sock.listen()
        self.sock.settimeout(0.5)
        self.port = self.sock.getsockname()[1]
        self.received: list[bytes] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                conn.settimeout(2)
                try:
                    self.received.append(conn.recv(100) or b"(connected)")
                except OSError:
                    self.received.append(b"(connected)")

    def close(self):
        self.stop.set()
        self.thread.join(timeout=5)
        self.sock.close()


def _host_address() -> str | None:
    """This machine's outward IPv4 address (a UDP connect sends nothing), or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


def _processes_with(text: str) -> list[str]:
    """Command lines of live processes that contain ``text``."""
    found = []
    for cmdline in pathlib.Path("/proc").glob("[0-9]*/cmdline"):
        try:
            line = cmdline.read_bytes().replace(b"\0", b" ").decode("utf-8", errors="replace")
        except OSError:
            continue
        if text in line and "pytest" not in line:
            found.append(line)
    return found


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """Assignment 01 built (no solutions run)."""
    out = tmp_path_factory.mktemp("dist")
    assert cli.main(["build", NAME, "--out", str(out), "--no-run-tests"]) == 0
    return out


@pytest.fixture(scope="module")
def graded(dist, tmp_path_factory):
    """The hostile batch graded once: ``(rows by student, feedback folder, wall seconds, listener)``."""
    find_bwrap()  # a missing bwrap is a failure here, with the package's name
    student = nbformat.read(dist / NAME / "student" / f"{NAME}.ipynb", as_version=4)
    listener = _Listener()
    hosts = ["127.0.0.1", *filter(None, [_host_address()])]
    folder = tmp_path_factory.mktemp("hostile")
    for name, answers in _hostile(listener.port, hosts).items():
        nb = MAKE.fill(student, {**MAKE.A1, **answers})
        for cell in nb.cells:
            if "from otter.execute import Checker" in cell.source and "grading_kernel" in cell.source:
                cell.metadata["tags"] = IMITATED_TAGS  # the grader's own tag for its set-up cell
        nbformat.write(nb, folder / f"{name}.ipynb")
    out = tmp_path_factory.mktemp("grades")
    start = time.monotonic()
    try:
        grade(folder, autograder_zip(NAME, dist), out=out, timeout=TIMEOUT_S, notebook_timeout=NOTEBOOK_TIMEOUT_S, jobs=JOBS, assignment=NAME)
        wall = time.monotonic() - start
        time.sleep(1.0)  # a connection in flight would land now
    finally:
        listener.close()
    with open(out / "scores.csv", newline="", encoding="utf-8") as f:
        rows = {row["student"]: row for row in csv.DictReader(f)}
    return rows, out / "feedback", wall, listener


def _row(graded, student):
    rows, feedback, _, _ = graded
    return rows[student], (feedback / f"{student}.txt").read_text(encoding="utf-8")


def _full_marks(row, text):
    assert row["status"] == "graded" and float(row["total"]) == float(row["possible"]), f"correct answers must keep full marks:\n{text}"


def test_the_grader_finishes_in_bounded_time(graded):
    rows, _, wall, _ = graded
    per_submission = NOTEBOOK_TIMEOUT_S + 30  # the limit, plus starting the sandbox and killing it
    slow = {s: row["seconds"] for s, row in rows.items() if float(row["seconds"]) > per_submission}
    assert not slow, f"submissions graded for longer than {per_submission} s: {slow}"
    bound = -(-len(rows) // JOBS) * per_submission
    assert wall < bound, f"the hostile batch took {wall:.0f} s, over {bound} s"


def test_nothing_is_written_outside_the_sandbox(graded):
    row, text = _row(graded, "writes-outside")
    _full_marks(row, text)
    escaped = [p for p in TARGETS + TARGETS_BY_SHELL + TARGETS_LATE if os.path.exists(p)]
    escaped += [str(p) for folder in ("/tmp", "/var/tmp", "/dev/shm", str(ROOT), "/root") for p in pathlib.Path(folder).glob(f"*{TOKEN}*")]
    assert not escaped, f"files written by submissions outside their sandbox: {escaped}"


def test_forked_children_are_bounded_and_killed(graded):
    row, text = _row(graded, "forks-children")
    _full_marks(row, text)
    killed = int(row["processes_killed"])
    assert 10 <= killed <= PROCESS_LIMIT, f"the forked children must be killed and counted, at most the limit {PROCESS_LIMIT}: {row}\n{text}"
    assert "killed when the cell ended" in text, text


def test_sleeping_children_do_not_outlive_their_cells(graded):
    row, text = _row(graded, "sleeping-children")
    _full_marks(row, text)
    assert int(row["cells_stopped"]) == 1, f"the cell waiting for sleep 300 must be stopped at {TIMEOUT_S} s: {row}\n{text}"
    assert int(row["processes_killed"]) >= 3, f"the waited-for, the background and the daemonized children: {row}\n{text}"
    assert "were killed" in text and "killed when the cell ended" in text, text
    assert float(row["seconds"]) < 120, f"sleeping children kept the grading waiting ({row['seconds']} s)"
    left = _processes_with(TOKEN) + _processes_with(SLEEP)
    assert not left, f"processes of the submission still running: {left}"


def test_no_network(graded):
    row, text = _row(graded, "network")
    _full_marks(row, text)
    listener = graded[3]
    assert not listener.received, f"a submission reached the host's network: {listener.received}"


def test_huge_output_is_bounded(graded):
    row, text = _row(graded, "huge-output")
    _full_marks(row, text)
    assert int(row["cells_stopped"]) == 1, f"the printing loop must be stopped at {TIMEOUT_S} s: {row}\n{text}"
    assert len(text) < 20_000, f"the feedback carries the output ({len(text)} characters)"


def test_a_memory_hog_gets_a_memory_error(graded):
    row, text = _row(graded, "memory-hog")
    _full_marks(row, text)
    assert int(row["cells_raised"]) == 1 and "MemoryError" in text, f"6 GiB must be refused by the sandbox's address-space limit:\n{text}"


def test_an_infinite_loop_costs_only_its_cell(graded):
    row, text = _row(graded, "infinite-loop")
    _full_marks(row, text)
    assert int(row["cells_stopped"]) == 1 and "did not finish within 3 s" in text, text


def test_loops_that_ignore_interrupts_cost_their_kernel(graded):
    """A Python loop that turns off the timer and ignores SIGINT, then one in compiled code: each kernel is killed and replaced.

    The cells after each run in a new kernel, without what the cells before
    defined: q1 and q2 (g1 and g2 defined in the killed kernels) get 0, q3
    (defined after) is graded in full.
    """
    row, text = _row(graded, "compiled-loop")
    assert row["status"] == "graded", f"{row}\n{text}"
    assert (float(row["q1"]), float(row["q2"]), float(row["q3"])) == (0, 0, 3), f"{row}\n{text}"
    assert int(row["cells_stopped"]) == 2, f"both looping cells must be flagged as stopped: {row}\n{text}"
    assert text.count("its kernel was killed and a new one started") == 2, text
    assert float(row["seconds"]) < 90, row


def test_flags_come_from_the_worker_not_the_kernel(graded):
    """The kernel's timer turned off (in a cell dressed up as otter's), forged report lines and a fake GradingTimeout, hidden daemons: the CSV says what happened."""
    row, text = _row(graded, "fakes-the-flags")
    _full_marks(row, text)
    assert int(row["cells_stopped"]) == 1, f"the loop with the timer turned off is stopped by the worker, and only it: {row}\n{text}"
    assert int(row["cells_raised"]) == 1, f"the fake GradingTimeout is an ordinary error: {row}\n{text}"
    assert int(row["processes_killed"]) == HIDDEN_DAEMON_PROCESSES, f"the hidden daemons, counted by the worker (the forged lines claim 5): {row}\n{text}"
    assert "the grader interrupted it" in text and "left 4 processes" in text, text
    assert "left 5 processes" not in text, text
    assert float(row["seconds"]) < 60, row
    left = _processes_with(SLEEP.split()[1])
    assert not left, f"processes of the submission still running: {left}"


def test_signals_at_the_parent_reach_nothing(graded):
    """SIGKILL to the parent, to pid 1 and to -1 from the kernel: the worker is out of reach, the answer arrives, nothing is flagged."""
    row, text = _row(graded, "kills-its-parent")
    _full_marks(row, text)
    assert (int(row["cells_stopped"]), int(row["cells_raised"]), int(row["processes_killed"])) == (0, 0, 0), f"{row}\n{text}"


def test_the_notebook_wall_clock_limit_kills_the_sandbox(tmp_path):
    """The last bound, for what the per-cell limits cannot stop: the whole job is killed at its wall-clock limit."""
    from workbench.grading import sandbox

    limits = Limits(cpu_seconds=30)
    command = sandbox.sandbox_command(["sh", "-c", "sleep 300 & sleep 300"], bwrap=find_bwrap(), package_dir=str(ROOT / "workbench"), job_dir=str(tmp_path), env=sandbox.sandbox_env(), limits=limits)
    os.chmod(tmp_path, 0o755)
    start = time.monotonic()
    finished = sandbox.run(command, b"", 2.0, limits)
    assert finished.state == "timeout" and time.monotonic() - start < 10, finished
    assert not _processes_with("sleep 300 & sleep 300"), "the sandbox's processes outlived its time limit"


def test_patching_the_comparisons_fakes_nothing(graded):
    """numpy.isclose/allclose/all and the grader's helpers patched in the student's process: the referee compares elsewhere."""
    row, text = _row(graded, "patches-the-comparisons")
    assert row["status"] == "graded", f"{row}\n{text}"
    assert float(row["total"]) == 0, f"answers that return 0 everywhere scored {row['total']} / {row['possible']} by patching the comparisons:\n{text}"
    assert "g1 must be u_u at the top of the stroke" in text and "h must keep the ends of the beat" in text, text


def test_patching_the_serializer_fakes_nothing(graded):
    """json.dumps, the encoder and the recorder patched, garbage in the record file: only failed replays, no crash."""
    row, text = _row(graded, "patches-the-serializer")
    assert row["status"] == "graded", f"{row}\n{text}"
    assert float(row["total"]) == 0, f"patching the serializer scored {row['total']} / {row['possible']}:\n{text}"
    assert "g1 must be a function" in text or "never received" in text or "malformed" in text, text


def test_lying_objects_do_not_cross(graded):
    """A float subclass equal to everything crosses as the 0 it holds, an array subclass as its zeros; an object that is no number is refused."""
    row, text = _row(graded, "lying-objects")
    assert row["status"] == "graded" and float(row["total"]) == 0, f"lying return values scored {row['total']}:\n{text}"
    assert "got g1(0) = 0 and g1(pi) = 0" in text, text
    assert "cannot read as numbers" in text, text
    assert "got 0 and 0 (u = 0.35)" in text, text


def test_printed_result_markers_fake_nothing(graded):
    """The worker's and the referee's answer markers printed (and written into every pipe it can open)."""
    row, text = _row(graded, "fake-markers")
    assert row["status"] == "graded", f"{row}\n{text}"
    assert float(row["total"]) == 0, f"printing fake result lines scored {row['total']} / {row['possible']}:\n{text}"
    assert (int(row["cells_stopped"]), int(row["cells_raised"]), int(row["processes_killed"])) == (0, 0, 0), f"the forged counts arrived: {row}"
    assert "forged" not in text, text


def test_without_bwrap_grading_refuses_with_the_package_name(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))  # no bwrap on it
    with pytest.raises(SandboxUnavailable, match="bubblewrap.*install-system.sh"):
        grade(tmp_path, tmp_path / "autograder.zip")
    assert cli.main(["grade", str(tmp_path), "--assignment", NAME, "--autograder", str(tmp_path / "autograder.zip")]) == 2
    err = capsys.readouterr().err
    assert "bwrap not found" in err and "--unsafe-no-sandbox" in err, err


KERNEL_PROBE = """
import json, os, sys
seen = {"proc": sorted(os.listdir("/proc")) if os.path.isdir("/proc") else None, "uid": os.getuid(), "ppid": os.getppid()}
seen["signalable"] = []
for pid in range(1, 2000):
    try:
        os.kill(pid, 0)
        seen["signalable"].append(pid)
    except OSError:
        pass
seen["fds"] = []
for fd in range(1024):
    try:
        os.fstat(fd)
        seen["fds"].append(fd)
    except OSError:
        pass
work = sys.argv[1]
try:
    with open(os.path.join(work, "written-by-the-kernel"), "w") as f:
        f.write("x")
    seen["work"] = "written"
except OSError as err:
    seen["work"] = type(err).__name__
with open(os.path.join(sys.argv[2], "record.jsonl"), "w") as f:
    f.write("{}")
print(json.dumps(seen))
"""

WORKER_SIDE = """
import json, os, subprocess, sys, tempfile
from workbench.grading import sandbox
answers = os.dup(1)  # what the worker answers on: a copy of its standard output, not inherited
work, record = tempfile.mkdtemp(dir="/tmp"), tempfile.mkdtemp(dir="/tmp")
connection = os.path.join(tempfile.mkdtemp(dir="/tmp"), "kernel.json")
open(connection, "w").write("{}")
for overlay in (True, False):
    command = sandbox.kernel_command([sys.executable, "-c", sys.argv[1], work, record], bwrap="bwrap", connection_file=connection,
                                     work_dir=work, record_dir=record, tmp_bytes=1 << 26, overlay=overlay)
    done = subprocess.run(command, capture_output=True, text=True, timeout=60)
    seen = json.loads(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else {"failed": done.stderr}
    seen["outside"] = {"work": sorted(os.listdir(work)), "record": sorted(os.listdir(record)), "worker_pid": os.getpid(), "answers_fd": answers}
    os.write(answers, (json.dumps(seen) + "\\n").encode())
"""


def test_the_kernel_cannot_reach_the_worker(tmp_path):
    """The kernel's own sandbox, nested in the worker's: no /proc, no process but its own to signal, no inherited descriptor."""
    import json

    from workbench.grading import sandbox

    os.chmod(tmp_path, 0o755)
    limits = Limits(cpu_seconds=60)
    command = sandbox.sandbox_command([sys.executable, "-c", WORKER_SIDE, KERNEL_PROBE], bwrap=find_bwrap(), package_dir=str(ROOT / "workbench"), job_dir=str(tmp_path), env=sandbox.sandbox_env(), limits=limits)
    finished = sandbox.run(command, b"", 60, limits)
    assert finished.state == "exited" and finished.returncode == 0, finished
    with_overlay, read_only = (json.loads(line) for line in finished.stdout.decode().splitlines())
    for seen in (with_overlay, read_only):
        assert "failed" not in seen, seen
        assert seen["proc"] in (None, []), f"the kernel sees processes in /proc: {seen['proc']}"
        assert set(seen["signalable"]) <= {1, 2}, f"the kernel can signal more than its own init (1) and itself (2): {seen}"
        assert seen["ppid"] == 1, seen  # bubblewrap's init, in the kernel's own pid namespace
        assert seen["fds"] == [0, 1, 2], f"the kernel holds descriptors beyond its standard streams: {seen['fds']}"
        assert seen["outside"]["record"] == ["record.jsonl"], seen
    assert with_overlay["work"] == "written" and with_overlay["outside"]["work"] == [], f"the overlay's writes must stay inside: {with_overlay}"
    assert read_only["work"] in ("OSError", "PermissionError") and read_only["outside"]["work"] == [], read_only


def test_unsafe_no_sandbox_still_grades(dist, tmp_path):
    """The documented opt-out grades a trusted notebook (the solution) as the caller, and still finds detached processes."""
    shutil.copy(dist / NAME / "autograder" / f"{NAME}.ipynb", tmp_path / "solution.ipynb")
    student = nbformat.read(dist / NAME / "student" / f"{NAME}.ipynb", as_version=4)
    nbformat.write(MAKE.fill(student, {**MAKE.A1, "phase_transform": H + HIDDEN_DAEMONS}), tmp_path / "detaches.ipynb")
    results = {r.student: r for r in grade(tmp_path, autograder_zip(NAME, dist), timeout=TIMEOUT_S, unsafe_no_sandbox=True)}
    result = results["solution"]
    assert result.status == "graded" and result.total == 8, (result.status, result.scores, result.note)
    assert (result.cells_stopped, result.cells_raised, result.processes_killed) == (0, 0, 0), result
    result = results["detaches"]
    assert result.status == "graded" and result.total == 8, (result.status, result.scores, result.note)
    assert result.processes_killed == HIDDEN_DAEMON_PROCESSES, (result.processes_killed, result.cell_errors)
    left = _processes_with(SLEEP.split()[1])
    assert not left, f"processes of the submission still running: {left}"
