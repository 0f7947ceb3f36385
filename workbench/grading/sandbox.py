"""Run one grading job in a bubblewrap sandbox: its own user, no network, a throwaway ``/tmp``.

The grader (:mod:`workbench.grading.grader`) starts one sandbox per
submission; inside it ``python -m workbench.grading.worker`` runs ``otter
run`` and the student's notebook in a Jupyter kernel. What the sandbox gives
(`bubblewrap <https://github.com/containers/bubblewrap>`_, Debian's
``bubblewrap`` package, installed by ``scripts/install-system.sh``):

* **its own user.** Run by root, the sandbox drops to an unprivileged uid of
  its own (``SANDBOX_UID_BASE + slot``, from the range Debian reserves and
  never hands out, one per submission graded at the same time) and gid
  65534 (nogroup), with no capabilities and ``no_new_privs``, so its process
  limit counts only its own processes. Run by another user, bubblewrap maps
  uid 65534 in a user namespace onto that user.
* **a read-only world and one throwaway directory.** Only ``/usr``, ``/etc``,
  the Python installation (its prefix and site-packages), the ``workbench``
  package and the job (the prepared notebook and the autograder zip) are
  visible, all read-only. The only writable place is ``/tmp``, a tmpfs of
  ``Limits.tmp_bytes`` that vanishes with the sandbox: nothing a submission
  writes reaches the host.
* **no network**: a network namespace of its own, loopback only (otter and
  its kernel talk over it).
* **its own processes**: a pid namespace; at the time limit the grader kills
  bubblewrap and, with ``--die-with-parent``, every process inside goes with
  it, however it was started.
* **the student's kernel in a sandbox of its own** (:func:`kernel_command`,
  started by the worker, unprivileged, nested in this one): its own user
  and pid namespaces, so it cannot name, signal or trace the worker (it runs
  as the same uid outside, but sees only its own processes); no ``/proc``
  at all (a nested, unprivileged sandbox cannot mount a ``/proc`` of its own
  under this one's, whose ``/proc/sys`` and others bubblewrap covers
  read-only, and the worker's would let the kernel open the worker's file
  descriptors); the system and Python read-only, otter's copy of the
  submission as an overlay whose writes nobody else sees, one writable
  directory for the record of the tests' calls, and a ``/tmp`` of its own.
  It shares the worker's network namespace, loopback only, where the
  worker talks to it over ZMQ. From outside, the worker sees the kernel's
  processes in its ``/proc`` and kills and counts them
  (:mod:`workbench.grading.watch`).
* **resource limits** (``setrlimit``, inherited by every process inside):
  CPU seconds, address space, processes, the size of any file written, no
  core dumps; and the grader reads at most ``Limits.output_bytes`` of what
  the worker prints.

Without ``bwrap`` on the PATH, :func:`find_bwrap` raises
:class:`SandboxUnavailable`; grading never falls back to running a
submission unsandboxed unless asked to (``unsafe_no_sandbox``, the CLI's
``--unsafe-no-sandbox``: the same rlimits and process-group kill, but the
instructor's user, files and network, and a kernel that is a plain child of
the worker).

Linux only (namespaces, ``/proc``).
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import resource
import select
import shutil
import signal
import site
import subprocess
import sys
import time

__all__ = ["SANDBOX_UID_BASE", "Finished", "Limits", "SandboxUnavailable", "find_bwrap", "kernel_command", "run", "sandbox_command"]

#: Debian reserves uids 65000-65533 and never allocates them; slot k of the grader runs as 65500 + k.
SANDBOX_UID_BASE = 65500
#: Slots available for submissions graded at the same time.
MAX_SLOTS = 34
NOGROUP_GID = 65534

#: Where the sandbox sees the package, the job folder and its writable tmpfs.
PACKAGE_ROOT = "/grading/lib"
JOB_DIR = "/grading/job"
TMP_DIR = "/tmp"


class SandboxUnavailable(RuntimeError):
    """The sandbox cannot be started here (no ``bwrap``, or not Linux)."""


@dataclasses.dataclass(frozen=True)
class Limits:
    """Resource limits of one sandboxed grading job (every process in it has each of them)."""

    cpu_seconds: float  # CPU time of any one process; the grader's wall-clock limit is the other bound
    memory_bytes: int = 4 << 30  # address space of any one process (a kernel with numpy and casadi maps ~1.5 GiB)
    processes: int = 200  # processes and threads of the sandbox's user
    file_bytes: int = 64 << 20  # size of any file written
    tmp_bytes: int = 1 << 30  # the writable tmpfs, /tmp
    output_bytes: int = 16 << 20  # what the grader reads of the worker's standard output

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not value > 0:
                raise ValueError(f"Limits.{field.name} must be > 0, got {value!r}")


@dataclasses.dataclass(frozen=True)
class Finished:
    """How a sandboxed job ended: ``state`` is "exited", "timeout" or "output-limit"."""

    state: str
    stdout: bytes
    stderr_tail: str
    returncode: int | None
    seconds: float


def find_bwrap() -> str:
    """The path of bubblewrap's ``bwrap``; :class:`SandboxUnavailable` naming the package if missing."""
    if not sys.platform.startswith("linux"):
        raise SandboxUnavailable(f"the grading sandbox needs Linux (bubblewrap), not {sys.platform}; see lessons/assignments/README.md")
    path = shutil.which("bwrap")
    if path is None:
        raise SandboxUnavailable(
            "bwrap not found: grading runs every submission in a bubblewrap sandbox. Install the Debian package "
            "bubblewrap (bash scripts/install-system.sh, or apt-get install bubblewrap), or pass --unsafe-no-sandbox "
            "to run submissions as yourself, with your files and network (see lessons/assignments/README.md)"
        )
    return path


# --- the command line -----------------------------------------------------------------------------


def _python_dirs() -> list[str]:
    """The Python installation the sandbox needs: prefixes and site-packages (not the checkout)."""
    candidates = [sys.base_prefix, sys.prefix, sys.exec_prefix, sys.base_exec_prefix, os.path.dirname(os.path.realpath(sys.executable))]
    candidates += site.getsitepackages()
    candidates += [p for p in sys.path if "site-packages" in p or "dist-packages" in p]
    dirs = []
    for path in sorted({os.path.realpath(p) for p in candidates if p and os.path.isdir(p)}, key=len):
        if path in ("/", "/usr", "/etc") or any(path.startswith(d.rstrip("/") + "/") for d in ["/usr", "/etc", *dirs]):
            continue
        dirs.append(path)
    return dirs


class _Mounts:
    """bwrap arguments that bind host paths read-only, creating each parent world-traversable (0755)."""

    def __init__(self):
        self.args: list[str] = []
        self.made: set[str] = {"/"}

    def _parents(self, dest: str):
        parents = []
        for parent in reversed(pathlib.PurePosixPath(dest).parents):
            p = str(parent)
            if p not in self.made:
                parents.append(p)
                self.made.add(p)
        for p in parents:
            self.args += ["--perms", "0755", "--dir", p]

    def ro(self, source: str, dest: str | None = None):
        dest = dest or source
        self._parents(dest)
        self.args += ["--ro-bind", source, dest]
        self.made.add(dest)

    def system(self, path: str):
        """A top-level system path as on the host: a symlink stays a symlink (merged /usr)."""
        if os.path.islink(path):
            self.args += ["--symlink", os.readlink(path), path]
        elif os.path.isdir(path):
            self.ro(path)


def sandbox_command(command: list[str], *, bwrap: str, package_dir: str, job_dir: str, env: dict[str, str], limits: Limits, slot: int = 0) -> list[str]:
    """The ``bwrap`` command line that runs ``command`` in the sandbox (see the module docstring).

    ``package_dir`` (the ``workbench`` package) is seen at ``/grading/lib/workbench``
    and ``job_dir`` at ``/grading/job``, both read-only; ``env`` is the whole
    environment inside. The process limit is set inside, after the drop to
    the sandbox's user (``prlimit``), so that it counts the sandbox's
    processes only; :func:`run` sets the other limits.
    """
    if not 0 <= slot < MAX_SLOTS:
        raise ValueError(f"slot must be in [0, {MAX_SLOTS}), got {slot}")
    mounts = _Mounts()
    for path in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/etc"):
        mounts.system(path)
    for path in _python_dirs():
        mounts.ro(path)
    mounts.ro(package_dir, f"{PACKAGE_ROOT}/workbench")
    mounts.ro(job_dir, JOB_DIR)
    args = [bwrap, "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try"]
    args += ["--die-with-parent", "--new-session", "--hostname", "grading", *mounts.args]
    args += ["--proc", "/proc", "--dev", "/dev", "--size", str(int(limits.tmp_bytes)), "--perms", "1777", "--tmpfs", TMP_DIR, "--chdir", TMP_DIR]
    args += ["--clearenv"]
    for key, value in env.items():
        args += ["--setenv", key, value]
    if os.geteuid() == 0:
        # Root on the host: drop to a uid of this slot's own, for real (not only inside a user namespace).
        uid = SANDBOX_UID_BASE + slot
        drop = ["setpriv", f"--reuid={uid}", f"--regid={NOGROUP_GID}", "--clear-groups", "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs", "--"]
    else:
        args += ["--unshare-user", "--uid", "65534", "--gid", str(NOGROUP_GID)]
        drop = []
    nproc = ["prlimit", f"--nproc={limits.processes}:{limits.processes}", "--"]
    return [*args, "--", *drop, *nproc, *command]


#: Where the kernel's sandbox sees its connection file (read-only).
KERNEL_CONNECTION_FILE = "/grading/kernel.json"


def overlay_works(bwrap: str) -> bool:
    """Whether this bubblewrap can mount a throwaway overlay here (``--tmp-overlay``: bubblewrap 0.10, Linux 5.11)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="overlay-probe-") as tmp:
        probe = [bwrap, "--unshare-user", "--ro-bind", "/", "/", "--overlay-src", tmp, "--tmp-overlay", tmp, "--", "sh", "-c", f"echo x > {tmp}/x"]
        try:
            done = subprocess.run(probe, stdin=subprocess.DEVNULL, capture_output=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return False
        return done.returncode == 0 and not os.path.exists(f"{tmp}/x")


def kernel_command(command: list[str], *, bwrap: str, connection_file: str, work_dir: str, record_dir: str, tmp_bytes: int, overlay: bool = True) -> list[str]:
    """The ``bwrap`` command line that runs the student's kernel in a sandbox of its own, inside the worker's.

    Run by the worker (:mod:`workbench.grading.worker`), as the worker's
    user. ``command`` is the kernel's command line, with the connection file
    given as :data:`KERNEL_CONNECTION_FILE`. The kernel gets a user namespace
    and a pid namespace of its own (it cannot see, signal or ptrace the
    worker, nor open its files through ``/proc``: it has no ``/proc``), the
    system and Python directories read-only, ``connection_file`` read-only,
    ``work_dir`` (otter's copy of the submission, the tests and the
    autograder's files, its working directory) as an overlay whose writes
    go to a tmpfs nobody else sees (read-only without ``overlay``, for a
    bubblewrap or a Linux that cannot: :func:`overlay_works`), ``record_dir`` writable (the record of
    the tests' calls, the only thing the worker reads back, as JSON), and a
    ``/tmp`` of its own. It shares the worker's network namespace (loopback
    only: the ZMQ sockets the worker talks to it on) and dies with the worker.
    """
    mounts = _Mounts()
    for path in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/etc"):
        mounts.system(path)
    for path in _python_dirs():
        mounts.ro(path)
    args = [bwrap, "--unshare-user", "--uid", "65534", "--gid", str(NOGROUP_GID), "--unshare-pid", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try"]
    args += ["--die-with-parent", "--new-session", "--hostname", "kernel", *mounts.args, "--dev", "/dev", "--perms", "0555", "--dir", "/proc"]
    args += ["--size", str(int(tmp_bytes)), "--perms", "1777", "--tmpfs", TMP_DIR, "--perms", "0700", "--dir", f"{TMP_DIR}/home"]
    args += ["--overlay-src", work_dir, "--tmp-overlay", work_dir] if overlay else ["--ro-bind", work_dir, work_dir]
    args += ["--bind", record_dir, record_dir]
    args += ["--ro-bind", connection_file, KERNEL_CONNECTION_FILE, "--chdir", work_dir]
    args += ["--unsetenv", "JPY_PARENT_PID", "--setenv", "HOME", f"{TMP_DIR}/home", "--setenv", "TMPDIR", TMP_DIR]
    return [*args, "--", *command]


def sandbox_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment inside the sandbox: nothing of the instructor's but what Python needs."""
    python_bin = os.path.dirname(sys.executable)
    env = {
        "PATH": f"{python_bin}:/usr/local/bin:/usr/bin:/bin",
        "HOME": f"{TMP_DIR}/home",
        "TMPDIR": TMP_DIR,
        "PYTHONPATH": PACKAGE_ROOT,
        "LANG": "C.UTF-8",
        "PYTHONWARNINGS": "ignore",
        "MPLBACKEND": "Agg",
        "OPENBLAS_NUM_THREADS": "1",  # one core per submission: the grader runs --jobs of them side by side
        "OMP_NUM_THREADS": "1",
    }
    return {**env, **(extra or {})}


def _limit_resources(limits: Limits, processes: bool):
    """A ``preexec_fn`` setting the rlimits (inherited by bwrap and everything it starts).

    The process limit only with ``processes``: for a sandbox it is set inside
    (:func:`sandbox_command`), where it counts the sandbox's own processes.
    """
    cpu = int(limits.cpu_seconds) + 1

    def apply():
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))  # SIGXCPU at the soft limit, SIGKILL at the hard one
        resource.setrlimit(resource.RLIMIT_AS, (limits.memory_bytes, limits.memory_bytes))
        resource.setrlimit(resource.RLIMIT_FSIZE, (limits.file_bytes, limits.file_bytes))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        if processes:
            resource.setrlimit(resource.RLIMIT_NPROC, (limits.processes, limits.processes))

    return apply


# --- running --------------------------------------------------------------------------------------


def _kill_group(process: subprocess.Popen) -> None:
    """SIGKILL the job's process group (bwrap, or the unsandboxed worker, leads it) and its descendants.

    Once the leader is reaped its pid may be reused: then only its group is
    killed (a group id stays reserved while a member lives).
    """
    from workbench.grading.kernel import descendants

    if process.returncode is None:
        for pid in [*descendants(process.pid), process.pid]:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run(command: list[str], stdin: bytes, wall_seconds: float, limits: Limits, env: dict[str, str] | None = None, sandboxed: bool = True) -> Finished:
    """Run ``command`` (a :func:`sandbox_command`, or a bare one) with ``stdin``, at most ``wall_seconds``.

    Standard output is kept up to ``limits.output_bytes`` (past that the job
    is killed: "output-limit"), standard error only its last 4 kB. At the
    deadline the whole job is killed ("timeout"); when the job's first
    process exits, anything it left running is killed too.
    """
    start = time.monotonic()
    deadline = start + wall_seconds
    process = subprocess.Popen(
        command,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, killed as one; a Ctrl-C for the grader does not reach it
        preexec_fn=_limit_resources(limits, processes=not sandboxed),
        env=env,
    )
    try:
        process.stdin.write(stdin)
        process.stdin.close()
    except OSError:
        pass  # it died at once; its exit is read below
    out, err = bytearray(), bytearray()
    streams = {process.stdout.fileno(): out, process.stderr.fileno(): err}
    state = "exited"
    exited_at = None
    try:
        while streams:
            now = time.monotonic()
            if now >= deadline:
                state = "timeout"
                break
            if exited_at is None and process.poll() is not None:
                exited_at = now
                _kill_group(process)  # what the job left behind (the sandbox's pid namespace is gone already)
            wait = min(deadline - now, 0.5 if exited_at is None else max(0.0, exited_at + 2.0 - now))
            if exited_at is not None and wait == 0.0:
                break  # the job exited and nobody closed its pipes within 2 s
            ready, _, _ = select.select(list(streams), [], [], wait)
            for fd in ready:
                chunk = os.read(fd, 1 << 16)
                if not chunk:
                    del streams[fd]
                    continue
                buffer = streams[fd]
                buffer += chunk
                if buffer is err and len(err) > 8192:
                    del err[:-4096]
            if len(out) > limits.output_bytes:
                state = "output-limit"
                break
    finally:
        _kill_group(process)
        process.stdout.close()
        process.stderr.close()
        returncode = process.wait()
    return Finished(state, bytes(out[: limits.output_bytes]), err[-4096:].decode("utf-8", errors="replace"), returncode, time.monotonic() - start)
