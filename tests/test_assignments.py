"""The otter-grader assignments build, hide their solutions, and grade as intended.

For every assignment in ``lessons/assignments/``: ``otter assign`` builds it
(through ``python -m workbench.grading build``); the student notebook holds no
solution code, no otter markers and no hidden test; the master solution
scores full marks; and each committed submission in
``lessons/assignments/submissions/ASSIGNMENT/`` (typical mistakes, one that
raises, one that loops forever, one that is not valid notebook JSON) gets the
score and the feedback that ``submissions/expected.toml`` names, all graded
in one batch per assignment by ``python -m workbench.grading grade``.

The grading time of every submission is printed at the end (the last test).

Building and grading are the expensive part (minutes): the fixtures build and
grade only the assignments that the run's selected tests ask for
(``-k 01-composite`` builds and grades one), all of them in one call so that
a full run keeps the instructor command's parallel jobs.
"""

from __future__ import annotations

import csv
import json
import pathlib
import re
import shutil
import subprocess
import sys
import tomllib

import nbformat
import pytest

from workbench.grading import assignment_names, autograder_zip, cli

ROOT = pathlib.Path(__file__).resolve().parents[1]
ASSIGNMENTS = ROOT / "lessons" / "assignments"
SUBMISSIONS = ASSIGNMENTS / "submissions"
EXPECTED = tomllib.loads((SUBMISSIONS / "expected.toml").read_text(encoding="utf-8"))
NAMES = assignment_names(ASSIGNMENTS)
TIMEOUT_S = 3  # per cell and per test: short, so that the looping submissions cost little
BROKEN = ("raises", "loops-forever", "invalid-json")
OTTER_MARKERS = ("# ASSIGNMENT CONFIG", "# BEGIN QUESTION", "# END QUESTION", "# BEGIN SOLUTION", "# END SOLUTION", "# BEGIN TESTS", "# END TESTS", "BEGIN TEST CONFIG")

TIMINGS: dict[str, list[tuple[str, float, str]]] = {}


def _mistakes():
    return [(name, student) for name in NAMES for student in EXPECTED.get(name, {})]


def _selected(request, fixture: str) -> list[str]:
    """The assignments that this run's selected tests need ``fixture`` for: a test without a ``name`` needs all of them."""
    names = set()
    for item in request.session.items:  # after -k / -m deselection
        if item.module is not request.module or fixture not in item.fixturenames:
            continue
        callspec = getattr(item, "callspec", None)
        if callspec is None or "name" not in callspec.params:
            return list(NAMES)
        names.add(callspec.params["name"])
    return [name for name in NAMES if name in names]


# --- building -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dist(request, tmp_path_factory):
    """The selected assignments built once by the instructor command (solutions are graded below, not by otter assign)."""
    out = tmp_path_factory.mktemp("dist")
    names = _selected(request, "dist")
    assert cli.main(["build", *names, "--out", str(out), "--no-run-tests", "--masters", str(ASSIGNMENTS)]) == 0
    return out


def _built(dist, name):
    return dist / name / "student" / f"{name}.ipynb", dist / name / "autograder" / f"{name}.ipynb", autograder_zip(name, dist)


@pytest.mark.parametrize("name", NAMES)
def test_master_is_committed_without_outputs(name):
    nb = nbformat.read(ASSIGNMENTS / name / f"{name}.ipynb", as_version=4)
    nbformat.validate(nb)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not dirty, f"{name}: code cells {dirty} carry outputs; clear them before committing"


@pytest.mark.parametrize("name", NAMES)
def test_otter_assign_builds(dist, name):
    student, solution, autograder = _built(dist, name)
    assert student.is_file() and solution.is_file(), f"otter assign wrote no student or solutions notebook for {name}"
    import zipfile

    with zipfile.ZipFile(autograder) as zf:
        files = set(zf.namelist())
    assert {"run_autograder", "setup.sh", "otter_config.json"} <= files, f"{autograder.name} is not a Gradescope autograder zip: {sorted(files)}"
    assert any(f.startswith("tests/") for f in files), f"{autograder.name} holds no tests"


def _solution_lines(master) -> set[str]:
    """Lines between the in-code ``# BEGIN/END SOLUTION`` markers of the master's solution cells."""
    lines, inside = set(), False
    for cell in master.cells:
        if cell.cell_type != "code":
            continue
        for line in cell.source.splitlines():
            stripped = line.strip()
            if stripped.endswith("# END SOLUTION"):
                inside = False
            elif inside and len(stripped) >= 10:
                lines.add(stripped)
            elif stripped.endswith("# BEGIN SOLUTION"):
                inside = True
    return lines


def _hidden_test_names(master) -> list[str]:
    return [
        re.search(r"def (test_\w+)", cell.source).group(1)
        for cell in master.cells
        if cell.cell_type == "code" and "BEGIN TEST CONFIG" in cell.source and re.search(r"hidden:\s*true", cell.source)
    ]


@pytest.mark.parametrize("name", NAMES)
def test_student_notebook_hides_the_solutions(dist, name):
    master = nbformat.read(ASSIGNMENTS / name / f"{name}.ipynb", as_version=4)
    student_path, _, _ = _built(dist, name)
    student = nbformat.read(student_path, as_version=4)
    code = "\n".join(cell.source for cell in student.cells)
    solution_lines = _solution_lines(master)
    assert len(solution_lines) >= 3, f"{name}: found only {len(solution_lines)} solution lines in the master"
    leaked = sorted(line for line in solution_lines if line in code)
    assert not leaked, f"{name}: the student notebook shows solution lines {leaked}"
    markers = [(i, m) for i, cell in enumerate(student.cells) for m in OTTER_MARKERS if m in cell.source]
    assert not markers, f"{name}: otter markers left in the student notebook: {markers}"
    assert not [c for c in student.cells if c.cell_type == "raw"], f"{name}: raw cells left in the student notebook"
    answers = [c for c in student.cells if "otter_answer_cell" in c.metadata.get("tags", [])]
    assert answers and all("..." in c.source for c in answers), f"{name}: every answer cell must show ... for the student to fill in"
    text = json.dumps(student.metadata)
    hidden = _hidden_test_names(master)
    assert hidden, f"{name}: the master has no hidden tests"
    shown = [t for t in hidden if t in text or t in code]
    assert not shown, f"{name}: hidden tests {shown} are in the student notebook"
    assert "def test_" in text, f"{name}: the public tests are missing from the student notebook's metadata"


@pytest.mark.parametrize("name", NAMES)
def test_committed_submissions_are_copies_of_the_student_notebook(dist, name):
    student_path, _, _ = _built(dist, name)
    student = nbformat.read(student_path, as_version=4)
    reference = [(c.cell_type, c.source) for c in student.cells if "otter_answer_cell" not in c.metadata.get("tags", [])]
    for path in sorted((SUBMISSIONS / name).glob("*.ipynb")):
        if path.stem == "invalid-json":
            continue
        nb = nbformat.read(path, as_version=4)
        others = [(c.cell_type, c.source) for c in nb.cells if "otter_answer_cell" not in c.metadata.get("tags", [])]
        assert others == reference, (
            f"{path.relative_to(ROOT)} differs from the student notebook outside its answer cells: "
            "rewrite the submissions with python lessons/assignments/submissions/make_submissions.py"
        )


# --- grading --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graded(request, dist, tmp_path_factory):
    """Each selected assignment's solution and committed submissions graded in one batch by the instructor command.

    ``{name: (rows of scores.csv by student, feedback folder)}``.
    """
    results = {}
    for name in _selected(request, "graded"):
        folder = tmp_path_factory.mktemp(f"submitted-{name}")
        for path in (SUBMISSIONS / name).glob("*.ipynb"):
            shutil.copy(path, folder / path.name)
        shutil.copy(dist / name / "autograder" / f"{name}.ipynb", folder / "solution.ipynb")
        out = tmp_path_factory.mktemp(f"grades-{name}")
        command = ["grade", str(folder), "--assignment", name, "--build", str(dist), "--timeout", str(TIMEOUT_S), "--out", str(out)]
        assert cli.main(command) == 0, f"grading {name} failed"
        with open(out / "scores.csv", newline="", encoding="utf-8") as f:
            rows = {row["student"]: row for row in csv.DictReader(f)}
        TIMINGS[name] = [(student, float(row["seconds"]), row["status"]) for student, row in rows.items()]
        results[name] = rows, out / "feedback"
    return results


@pytest.mark.parametrize("name", NAMES)
def test_the_solution_scores_full_marks(graded, name):
    rows, feedback = graded[name]
    row = rows["solution"]
    assert row["status"] == "graded" and float(row["total"]) == float(row["possible"]), (
        f"{name}: the master solution scored {row['total']} / {row['possible']}:\n{(feedback / 'solution.txt').read_text()}"
    )


@pytest.mark.parametrize("name", NAMES)
def test_the_batch_grades_every_submission(graded, name):
    rows, feedback = graded[name]
    committed = {p.stem for p in (SUBMISSIONS / name).glob("*.ipynb")}
    assert set(rows) == committed | {"solution"}, f"{name}: the CSV lists {sorted(rows)}"
    assert {p.stem for p in feedback.glob("*.txt")} == set(rows), f"{name}: a feedback file per student"
    assert set(EXPECTED.get(name, {})) == committed, (
        f"{name}: expected.toml and the committed submissions differ: {sorted(set(EXPECTED.get(name, {})) ^ committed)}"
    )
    mistakes = committed - set(BROKEN)
    assert len(mistakes) >= 3 and set(BROKEN) <= committed, f"{name}: needs 3 typical mistakes and {BROKEN}, has {sorted(committed)}"


@pytest.mark.parametrize("name,student", _mistakes(), ids=[f"{n}/{s}" for n, s in _mistakes()])
def test_submission_gets_the_expected_grade(graded, name, student):
    rows, feedback = graded[name]
    expected = EXPECTED[name][student]
    row = rows[student]
    text = (feedback / f"{student}.txt").read_text(encoding="utf-8")
    got = {q: float(row[q]) for q in expected["scores"]}
    assert row["status"] == expected.get("status", "graded") and got == {q: float(v) for q, v in expected["scores"].items()}, (
        f"{name}/{student}: got {got} ({row['status']}), expected {expected['scores']} ({expected.get('status', 'graded')})\n{text}"
    )
    assert float(row["total"]) == sum(got.values()), f"{name}/{student}: the total {row['total']} is not the sum of {got}"
    missing = [m for m in expected.get("messages", []) if m not in text]
    assert not missing, f"{name}/{student}: the feedback lacks {missing}:\n{text}"
    misleading = [m for m in expected.get("absent", []) if m in text]
    assert not misleading, f"{name}/{student}: the feedback names another mistake, {misleading}:\n{text}"
    if student not in BROKEN:
        assert 0 < float(row["total"]) < float(row["possible"]), f"{name}/{student}: a typical mistake must get partial marks"


@pytest.mark.parametrize("name", NAMES)
def test_feedback_shows_messages_not_test_source(graded, name):
    """Failed tests are named with their messages; the tests' source lines and kernel warnings stay out."""
    rows, feedback = graded[name]
    for student in rows:
        text = (feedback / f"{student}.txt").read_text(encoding="utf-8")
        clutter = [c for c in ("Error at line", "from workbench.grading.checks import", "defined(", "over TCP") if c in text]
        assert not clutter, f"{name}/{student}: the feedback carries {clutter}:\n{text}"


_KERNEL_WARNING: list[str] = []


def _kernel_stderr() -> str:
    """What a fresh kernel prints on standard error when nbclient starts it (as otter's export check does)."""
    if not _KERNEL_WARNING:
        code = "import nbformat, nbclient; nbclient.NotebookClient(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell('1')])).execute()"
        for _ in range(3):
            done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
            # A clean start: now and then ipykernel's shutdown races its own flush and prints a ZMQError
            # traceback ("Socket operation on non-socket") after the warning; that start says nothing of the warning.
            if "Traceback" not in done.stderr:
                break
        _KERNEL_WARNING.append(done.stderr)
    return _KERNEL_WARNING[0]


@pytest.mark.parametrize("name", NAMES)
def test_the_export_cell_hides_only_the_tcp_warning(dist, name):
    import warnings

    student_path, _, _ = _built(dist, name)
    cells = [c.source for c in nbformat.read(student_path, as_version=4).cells if "grader.export(" in c.source]
    assert len(cells) == 1 and "warnings.catch_warnings()" in cells[0], f"{name}: the export cell does not filter the kernel's warning: {cells}"
    pattern = re.search(r'message=r"(.*?)", category=RuntimeWarning', cells[0]).group(1)
    stderr = _kernel_stderr()
    assert "Kernel is running over TCP" in stderr, f"this kernel no longer prints the warning: {stderr!r}"
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", message=pattern, category=RuntimeWarning)
        warnings.warn(stderr, RuntimeWarning)  # what otter's export does with the check's stderr
        warnings.warn(stderr + "Traceback (most recent call last):\n  NameError: name 'x' is not defined\n", RuntimeWarning)
    assert [str(w.message) for w in seen] == [stderr + "Traceback (most recent call last):\n  NameError: name 'x' is not defined\n"], (
        f"{name}: the filter must hide the warning alone and keep any other output of the check"
    )


@pytest.mark.parametrize(
    "content,expected",
    [
        (b"", "not valid notebook JSON"),
        (b'{"cells": [', "not valid notebook JSON"),
        (b'{"hello": "world"}', "JSON but not a Jupyter notebook"),
        (b"\x89PNG\r\n\x1a\n\x00", "not a text file"),
    ],
    ids=["empty", "cut", "other-json", "binary"],
)
def test_unreadable_files_are_invalid_with_a_message(tmp_path, content, expected):
    from workbench.grading import grader

    path = tmp_path / "student.ipynb"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=re.escape(expected)):
        grader._read_notebook(path)


def test_checks_accept_float_only_and_array_answers():
    import numpy as np

    from workbench.grading.checks import evaluate, first_mismatch

    def float_only(ud, uu, phi):
        if phi < np.pi:  # fails on arrays: evaluate falls back to one call per element
            return ud
        return uu

    phi = np.array([0.0, 1.0, 4.0])
    assert evaluate(float_only, 0.2, 0.8, phi).tolist() == [0.2, 0.2, 0.8]
    assert evaluate(lambda ud, uu, p: np.where(p < np.pi, ud, uu), 0.2, 0.8, phi).tolist() == [0.2, 0.2, 0.8]
    assert evaluate(float_only, 0.2, 0.8, 5.0).shape == ()
    assert first_mismatch([1.0, 2.0, np.nan], [1.0, 2.0, 3.0]) == (2,)


def test_grading_does_not_need_otter_until_used():
    code = "import sys, workbench.grading; print('otter' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False", "import workbench.grading must not import otter"


def test_grading_time_per_submission(graded, capsys):
    """Print how long each submission took to grade (shown even without -s)."""
    lines = [f"grading time per submission (timeout {TIMEOUT_S} s per cell and per test):"]
    width = max(len(f"{name}/{student}") for name, rows in TIMINGS.items() for student, _, _ in rows)
    for name, rows in TIMINGS.items():
        for student, seconds, status in rows:
            lines.append(f"  {f'{name}/{student}':<{width}}  {seconds:5.1f} s  {status}")
    graded_times = [s for rows in TIMINGS.values() for _, s, status in rows if status == "graded"]
    lines.append(f"  {len(graded_times)} notebooks run: mean {sum(graded_times) / len(graded_times):.1f} s, max {max(graded_times):.1f} s")
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    assert max(graded_times) < 120, "a submission took over two minutes to grade"


def test_a_kernel_that_dies_before_its_first_reply_is_graded_again(tmp_path):
    """A start failure runs none of the submission: the grader tries again instead of giving 0."""
    from workbench.grading import grader

    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")])
    path = tmp_path / "student.ipynb"
    nbformat.write(notebook, path)
    (tmp_path / "autograder.zip").write_bytes(b"")

    class FlakyWorker:
        calls = 0
        limits = None

        def run(self, job_dir, notebook, wall, **settings):
            FlakyWorker.calls += 1
            if FlakyWorker.calls == 1:
                return "done", {"ok": False, "error": "RuntimeError: Kernel died before replying to kernel_info"}, ""
            assert (job_dir / "submission" / notebook).is_file() and (job_dir / "autograder.zip").is_file()
            return "done", {"ok": True, "record": []}, ""

        def referee(self, autograder, record, timeout, wall):
            return "done", {"ok": True, "tests": [{"name": "q1", "score": 2, "possible": 2, "output": ""}]}, ""

    result = grader._grade_one(path, tmp_path / "autograder.zip", [grader.Question("q1", 2, 1)], 3, 60, FlakyWorker())
    assert FlakyWorker.calls == 2 and result.status == "graded" and result.scores == {"q1": 2.0}

    class DeadKernel(FlakyWorker):
        def run(self, job_dir, notebook, wall, **settings):
            DeadKernel.calls += 1
            return "done", {"ok": False, "error": "RuntimeError: Kernel died before replying to kernel_info"}, ""

    DeadKernel.calls = 0
    result = grader._grade_one(path, tmp_path / "autograder.zip", [grader.Question("q1", 2, 1)], 3, 60, DeadKernel())
    assert DeadKernel.calls == 1 + grader.KERNEL_START_RETRIES and result.status == "error"
