"""``python -m workbench.grading``: build the assignments and grade submissions.

    python -m workbench.grading build [NAME ...] [--out dist/assignments] [--no-run-tests]
    python -m workbench.grading grade SUBMISSIONS_DIR --assignment NAME [--timeout S] [--out DIR] [--unsafe-no-sandbox]
    python -m workbench.grading list
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

from workbench.grading import assignments as build_module
from workbench.grading import grader as grade_module


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m workbench.grading",
        description="Build the otter-grader assignments of lessons/assignments/ and grade submissions locally.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    b = sub.add_parser("build", help="run otter assign on the master notebooks: student notebooks and autograder zips")
    b.add_argument("names", nargs="*", metavar="NAME", help="assignments to build (default: all)")
    b.add_argument("--out", default="dist/assignments", help="output folder (default: %(default)s)")
    b.add_argument("--masters", default=str(build_module.ASSIGNMENTS_DIR), help="folder of the master notebooks (default: this checkout's lessons/assignments)")
    b.add_argument("--no-run-tests", action="store_true", help="skip otter's check that the solutions score full marks")
    b.add_argument("--jobs", type=int, default=2, help="assignments built at the same time (default: %(default)s)")

    g = sub.add_parser("grade", help="grade a folder of submitted notebooks with otter run (no Docker)")
    g.add_argument("submissions", metavar="SUBMISSIONS_DIR", help="folder of STUDENT.ipynb (or exported STUDENT.zip) files")
    g.add_argument("--assignment", required=True, metavar="NAME", help="the assignment, e.g. 01-composite-functions")
    g.add_argument("--build", default="dist/assignments", help="where build wrote the autograder zips (default: %(default)s)")
    g.add_argument("--autograder", help="the autograder zip to use (default: the newest one built for NAME)")
    g.add_argument("--out", help="folder for scores.csv and feedback/ (default: dist/grades/NAME)")
    g.add_argument("--timeout", type=float, default=grade_module.DEFAULT_TIMEOUT, help="seconds each cell and each test may run (default: %(default)s)")
    g.add_argument("--notebook-timeout", type=float, help="wall-clock seconds for a whole notebook (default: enough for every cell and test)")
    g.add_argument("--jobs", type=int, default=2, help="submissions graded at the same time (default: %(default)s)")
    g.add_argument(
        "--unsafe-no-sandbox",
        action="store_true",
        help="run submissions without the bubblewrap sandbox: as you, with your files and network (trusted notebooks only)",
    )

    sub.add_parser("list", help="list the assignments")
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            for name in build_module.assignment_names():
                print(name)
            return 0
        if args.command == "build":
            return _build(args)
        return _grade(args)
    except (FileNotFoundError, ValueError, build_module.BuildError, grade_module.SandboxUnavailable) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


def _build(args) -> int:
    names = args.names or build_module.assignment_names(pathlib.Path(args.masters))
    for name in names:
        build_module.master_notebook(name, pathlib.Path(args.masters))  # a typo fails before any work
    print(f"building {', '.join(names)} into {args.out} ...", flush=True)
    for r in build_module.build(names, out=args.out, masters=args.masters, run_tests=not args.no_run_tests, jobs=args.jobs):
        print(f"{r.name} ({r.seconds:.0f} s)")
        print(f"  student notebook: {r.student}")
        print(f"  solutions:        {r.solution}")
        print(f"  autograder zip:   {r.autograder}   (for grade, and for Gradescope)")
    return 0


def _grade(args) -> int:
    grade_module.check_sandbox(sandboxed=not args.unsafe_no_sandbox)  # before anything: a missing bwrap says so first
    autograder = pathlib.Path(args.autograder) if args.autograder else build_module.autograder_zip(args.assignment, pathlib.Path(args.build))
    out = pathlib.Path(args.out or f"dist/grades/{args.assignment}")
    questions = grade_module.questions_of(autograder)
    possible = sum(q.points for q in questions)
    where = "UNSANDBOXED, as you (--unsafe-no-sandbox)" if args.unsafe_no_sandbox else "each in a bubblewrap sandbox"
    print(f"grading {args.submissions} with {autograder} (timeout {args.timeout:g} s per cell and per test, {where})", flush=True)
    start = time.perf_counter()

    def progress(r):
        note = f"  [{r.status}: {r.note}]" if r.note else ""
        print(f"  {r.student}: {r.total:g} / {possible:g} in {r.seconds:.1f} s{note}", flush=True)

    results = grade_module.grade(
        args.submissions,
        autograder,
        out=out,
        timeout=args.timeout,
        notebook_timeout=args.notebook_timeout,
        jobs=args.jobs,
        progress=progress,
        assignment=args.assignment,
        unsafe_no_sandbox=args.unsafe_no_sandbox,
    )
    print(f"{len(results)} submissions in {time.perf_counter() - start:.0f} s: scores in {out / 'scores.csv'}, feedback in {out / 'feedback'}")
    return 0
