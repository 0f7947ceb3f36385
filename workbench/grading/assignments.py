"""Build the assignments: ``otter assign`` on every master notebook.

For a master ``lessons/assignments/NAME/NAME.ipynb`` this writes, under the
output folder (``dist/assignments`` by default)::

    NAME/student/NAME.ipynb            the notebook to hand out (no solutions, public tests only)
    NAME/autograder/NAME.ipynb         the solutions notebook
    NAME/autograder/NAME-autograder_<time>.zip
                                       the autograder: all tests with the hidden ones; give it to
                                       ``grade`` (local) or upload it to Gradescope as is

The tests compare with the workbench, so each autograder zip carries a copy
of the ``workbench`` package (``files/workbench/``, which otter puts beside
the submission) and installs its runtime dependencies (the master's
``requirements``): Gradescope's image needs nothing else.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import os
import pathlib
import shutil
import subprocess
import sys
import time
import zipfile

__all__ = ["ASSIGNMENTS_DIR", "BuildResult", "assignment_names", "autograder_zip", "build", "master_notebook"]

#: The master notebooks of a source checkout: ``lessons/assignments/NAME/NAME.ipynb``.
ASSIGNMENTS_DIR = pathlib.Path(__file__).resolve().parents[2] / "lessons" / "assignments"


class BuildError(RuntimeError):
    """``otter assign`` failed on a master notebook (its output is in the message)."""


@dataclasses.dataclass(frozen=True)
class BuildResult:
    name: str
    out: pathlib.Path  # OUT/NAME
    student: pathlib.Path  # the student notebook
    solution: pathlib.Path  # the solutions notebook
    autograder: pathlib.Path  # the autograder zip
    seconds: float


def assignment_names(masters: pathlib.Path = ASSIGNMENTS_DIR) -> list[str]:
    """Names of all assignments: the folders ``NAME`` holding a ``NAME.ipynb``, sorted."""
    masters = pathlib.Path(masters)
    if not masters.is_dir():
        raise FileNotFoundError(f"no assignments folder {masters}: pass --masters DIR (a checkout's lessons/assignments)")
    return sorted(p.name for p in masters.iterdir() if (p / f"{p.name}.ipynb").is_file())


def master_notebook(name: str, masters: pathlib.Path = ASSIGNMENTS_DIR) -> pathlib.Path:
    path = pathlib.Path(masters) / name / f"{name}.ipynb"
    if not path.is_file():
        known = ", ".join(assignment_names(masters)) or "none"
        raise FileNotFoundError(f"no master notebook {path} (assignments: {known})")
    return path


def autograder_zip(name: str, out: pathlib.Path) -> pathlib.Path:
    """The newest autograder zip that :func:`build` wrote for ``name`` under ``out``."""
    zips = sorted((pathlib.Path(out) / name / "autograder").glob(f"{name}-autograder_*.zip"))
    if not zips:
        raise FileNotFoundError(
            f"no autograder zip for {name} in {pathlib.Path(out) / name / 'autograder'}: "
            "build it first (python -m workbench.grading build)"
        )
    return zips[-1]  # the names end in a sortable time stamp


def _build_one(name: str, masters: pathlib.Path, out: pathlib.Path, run_tests: bool) -> BuildResult:
    master = master_notebook(name, masters)
    target = pathlib.Path(out).resolve() / name
    if target.exists():
        shutil.rmtree(target)  # otter assign refuses nothing, but stale zips would confuse autograder_zip
    command = [sys.executable, "-m", "otter", "assign", "-v", str(master), str(target)]
    if not run_tests:
        command.append("--no-run-tests")
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ, PYTHONWARNINGS="ignore"))
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-25:])
        raise BuildError(f"otter assign failed on {master} (exit {done.returncode}):\n{tail}")
    zip_path = autograder_zip(name, out)
    _add_workbench(zip_path)
    for notebook in (target / "student" / f"{name}.ipynb", target / "autograder" / f"{name}.ipynb"):
        quiet_export_cell(notebook)
    return BuildResult(
        name=name,
        out=target,
        student=target / "student" / f"{name}.ipynb",
        solution=target / "autograder" / f"{name}.ipynb",
        autograder=zip_path,
        seconds=seconds,
    )


EXPORT_CALL = "grader.export(pdf=False, run_tests=True)"

#: The export cell's call, with the one warning its check always prints filtered out.
QUIET_EXPORT = """\
import warnings
with warnings.catch_warnings():  # the check's own kernel says it talks over TCP (this machine's loopback): noise
    warnings.filterwarnings("ignore", message=r"{pattern}", category=RuntimeWarning)
    {call}"""

#: The whole text of that warning (ipykernel's log line) and nothing else: any other output still shows.
TCP_WARNING = r"\s*\[IPKernelApp\] WARNING \| Kernel is running over TCP without encryption\.[^\n]*\s*\Z"


def quiet_export_cell(notebook: pathlib.Path) -> None:
    """Filter the kernel's "running over TCP" warning out of the export cell that otter assign wrote.

    ``grader.export(run_tests=True)`` checks the submission in a kernel of its
    own and re-raises whatever that kernel printed as a ``RuntimeWarning``;
    ipykernel always logs that it talks over TCP without encryption, so every
    student saw that warning under the export cell. Only a warning that is
    exactly that line is filtered.
    """
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    changed = False
    for cell in nb.cells:
        if cell.cell_type == "code" and EXPORT_CALL in cell.source and "warnings.catch_warnings" not in cell.source:
            cell.source = cell.source.replace(EXPORT_CALL, QUIET_EXPORT.format(pattern=TCP_WARNING, call=EXPORT_CALL))
            changed = True
    if changed:
        nbformat.write(nb, notebook)


def _add_workbench(zip_path: pathlib.Path) -> None:
    """Copy the ``workbench`` package (and its bird files) into the autograder zip, under ``files/``."""
    package = pathlib.Path(__file__).resolve().parents[1]
    with zipfile.ZipFile(zip_path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(package.rglob("*.py")):
            if "__pycache__" not in path.parts:
                zf.write(path, arcname=f"files/workbench/{path.relative_to(package).as_posix()}")
        from workbench.birds import bundled_folder

        birds = bundled_folder()
        for entry in sorted(birds.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".toml"):
                zf.writestr(f"files/workbench/bird_files/{entry.name}", entry.read_bytes())


def build(
    names: list[str] | None = None,
    out: str | os.PathLike = "dist/assignments",
    masters: str | os.PathLike = ASSIGNMENTS_DIR,
    run_tests: bool = True,
    jobs: int = 2,
) -> list[BuildResult]:
    """Run ``otter assign`` for each assignment (all of them by default), ``jobs`` at a time.

    With ``run_tests`` (the default) otter also grades the solutions notebook
    and fails the build unless it scores full marks.

    Raises
    ------
    BuildError
        For the first assignment whose build failed, with otter's output.
    """
    masters = pathlib.Path(masters)
    names = list(names) if names else assignment_names(masters)
    for name in names:
        master_notebook(name, masters)  # fail early on a typo
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(_build_one, name, masters, pathlib.Path(out), run_tests) for name in names]
        return [f.result() for f in futures]
