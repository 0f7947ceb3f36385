"""Instructor tools for the assignments: build them with otter, grade submissions locally.

``python -m workbench.grading build`` runs ``otter assign`` on every master
notebook of ``lessons/assignments/`` (student notebooks, solutions, autograder
zips ready for Gradescope); ``python -m workbench.grading grade`` grades a
folder of submitted notebooks with ``otter run`` (no Docker), each in a
bubblewrap sandbox of its own (:mod:`workbench.grading.sandbox`: its own
unprivileged user, no network, nothing writable but a throwaway ``/tmp``,
resource limits, killed whole at the time limit), robust to notebooks that
raise, loop forever, start processes or are not valid JSON, into one CSV of
scores and one feedback file per student. The sandbox bounds what a
submission can do; the score is computed outside it: only a JSON record of
the tests' calls of the student's functions leaves the sandbox, and a
referee process that runs no student code computes the reference values
and compares (:mod:`workbench.grading.referee`). The student's kernel runs
in a second sandbox inside the first, out of reach of the worker that
drives it, which times the cells and counts the kernel's processes itself
(:mod:`workbench.grading.watch`): the CSV's stopped cells and killed
processes are what happened. See ``lessons/assignments/README.md``.

Nothing here is imported by the physics modules; otter is imported only when
a command needs it.
"""

from workbench.grading.assignments import ASSIGNMENTS_DIR, assignment_names, autograder_zip, build
from workbench.grading.grader import DEFAULT_TIMEOUT, grade, questions_of, write_report
from workbench.grading.sandbox import Limits, SandboxUnavailable

__all__ = ["ASSIGNMENTS_DIR", "DEFAULT_TIMEOUT", "Limits", "SandboxUnavailable", "assignment_names", "autograder_zip", "build", "grade", "questions_of", "write_report"]
