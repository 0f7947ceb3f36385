"""Mutation testing of the physics modules (issue 16), with mutmut (pinned).

A mutant is a copy of one module with one small change (``+`` -> ``-``, a
number +1, a keyword argument dropped, ...). A test suite that tells the
truth fails on it ("killed"); a mutant that passes every relevant test
"survived" and shows physics nothing checks. This script runs mutmut on one
physics module at a time, in a scratch copy of the package (your checkout is
never mutated), with the fast test files that exercise that module, on ONE
worker process, and prints the score per module and every survivor.

Install the pinned tool and run (it takes a while: minutes to an hour per
module on the 2-core machine; run it in the background)::

    python -m pip install -e ".[mutation]"
    python benchmarks/mutation.py                      # all seven modules
    python benchmarks/mutation.py aero objective       # some of them
    python benchmarks/mutation.py --report             # re-print the last results
    python benchmarks/mutation.py --show aero          # the diff of each survivor

Score = killed / checked mutants, where "killed" counts a failing test, a
crash and a timeout (an infinite loop is caught wrong physics too); an
interrupted run reports the mutants it checked. Raised errors' arguments (the
messages) are not mutated (``NOT_MUTATED``); the conditions that raise are.
Mutants that can never change a result (equivalent mutants) still count as
survivors here; ``benchmarks/mutation-equivalents.md`` lists and explains
each of them, and the score with them set aside.

Not part of the default test run (``python -m pytest`` never starts it).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Each physics module and the test files that exercise it quickly. The slow
# simulator tests (test_simulate, the compiled path) are left out on purpose:
# a mutant would recompile a C library (5-10 s of gcc) per run.
TESTS_BY_MODULE = {
    "aero": ["tests/test_aero.py", "tests/test_physics_refs.py"],
    "wingbeat": ["tests/test_wingbeat.py"],
    "objective": ["tests/test_objective.py", "tests/test_physics_refs.py"],
    "feathers": ["tests/test_feathers.py", "tests/test_physics_refs.py"],
    "dynamics": ["tests/test_dynamics.py"],
    "spatial": ["tests/test_spatial.py", "tests/test_dynamics.py", "tests/test_skeleton.py"],
    "skeleton": ["tests/test_skeleton.py"],
}

# Tests left out of the mutation runs because they take tens of seconds each
# (every surviving mutant would rerun them); the default test run keeps them.
SLOW_TESTS = {
    "dynamics": ["free_flight_conserves_momentum_and_energy", "gravity_conserves_total_energy"],
    "spatial": ["free_flight_conserves_momentum_and_energy", "gravity_conserves_total_energy"],
    "feathers": ["gliding_lift"],
    "skeleton": ["any_accepted_skeleton_builds_a_tree"],
}

KILLED = {"killed", "timeout", "segfault"}

# Lines whose expressions are not mutated: the arguments of a raised error
# (its message). The condition that raises it is mutated like any code.
NOT_MUTATED = r"^\s*raise \w+\("


def default_workdir() -> Path:
    return Path(os.environ.get("WORKBENCH_MUTATION_DIR", "/tmp/workbench-mutation"))


def prepare(module: str, workdir: Path) -> Path:
    """A scratch copy of the package with mutmut's configuration for ``module``."""
    scratch = workdir / module
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("workbench", "birds", "tests"):
        shutil.copytree(ROOT / folder, scratch / folder, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", scratch / "pyproject.toml")
    tests = [t for t in TESTS_BY_MODULE[module] if (ROOT / t).exists()]
    pytest_args = ["-p", "no:cacheprovider"]
    if SLOW_TESTS.get(module):
        pytest_args += ["-k", " and ".join(f"not {name}" for name in SLOW_TESTS[module])]
    lines = [
        "[mutmut]",
        "source_paths = workbench/",
        f"only_mutate = workbench/{module}.py",
        "also_copy =",
        "    birds/",
        "do_not_mutate_patterns =",
        f"    {NOT_MUTATED}",
        "pytest_add_cli_args_test_selection =",
        *(f"    {t}" for t in tests),
        "pytest_add_cli_args =",
        *(f"    {a}" for a in pytest_args),
    ]
    (scratch / "setup.cfg").write_text("\n".join(lines) + "\n")
    return scratch


def run(module: str, workdir: Path) -> None:
    scratch = prepare(module, workdir)
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # mutmut puts the mutated copy first on sys.path
    env["WORKBENCH_CACHE"] = str(scratch / "compiled-cache")
    env.setdefault("OMP_NUM_THREADS", "1")
    log = scratch / "mutmut.log"
    print(f"[{module}] mutmut run in {scratch} (log: {log})", flush=True)
    with open(log, "w") as out:
        subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", "1"],
                       cwd=scratch, env=env, stdout=out, stderr=subprocess.STDOUT, check=False)


def results(module: str, workdir: Path) -> dict | None:
    """Statuses of ``module``'s mutants from mutmut's meta file, or None if it never ran."""
    meta = workdir / module / "mutants" / "workbench" / f"{module}.py.meta"
    if not meta.exists():
        return None
    from mutmut.stats import status_by_exit_code

    codes = json.loads(meta.read_text())["exit_code_by_key"]
    return {key: status_by_exit_code[code] for key, code in codes.items()}


def report(modules: list[str], workdir: Path) -> None:
    print(f"{'module':<10} {'mutants':>7} {'checked':>7} {'killed':>6} {'survived':>8} {'other':>5} {'score':>6}")
    survivors = {}
    for module in modules:
        statuses = results(module, workdir)
        if statuses is None:
            print(f"{module:<10} (not run)")
            continue
        # An interrupted run leaves mutants "not checked": the score is over the checked ones.
        counted = [s for s in statuses.values() if s not in ("skipped", "not checked")]
        killed = sum(s in KILLED for s in counted)
        survived = [k for k, s in statuses.items() if s == "survived"]
        other = len(counted) - killed - len(survived)
        score = 100.0 * killed / len(counted) if counted else float("nan")
        print(f"{module:<10} {len(statuses):>7} {len(counted):>7} {killed:>6} {len(survived):>8} {other:>5} {score:>5.1f}%")
        survivors[module] = [(k, s) for k, s in statuses.items() if s not in KILLED | {"skipped", "not checked"}]
    for module, keys in survivors.items():
        if keys:
            print(f"\n{module}: {len(keys)} not killed")
            for key, status in keys:
                print(f"    {key}  ({status})")


def show(module: str, workdir: Path, brief: bool = False) -> None:
    """Print the diff of every mutant of ``module`` not killed (mutmut show); ``brief``: one line each."""
    statuses = results(module, workdir) or {}
    for key, status in statuses.items():
        if status in KILLED | {"skipped", "not checked"}:
            continue
        diff = subprocess.run([sys.executable, "-m", "mutmut", "show", key], cwd=workdir / module,
                              check=False, capture_output=True, text=True).stdout
        if not brief:
            print(diff)
            continue
        old = [line[1:].strip() for line in diff.splitlines() if line.startswith("-") and not line.startswith("---")]
        new = [line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]
        print(f"{key.split('.')[-1]} ({status}): {' / '.join(old)}  =>  {' / '.join(new)}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help=f"some of {', '.join(TESTS_BY_MODULE)} (default: all)")
    parser.add_argument("--workdir", type=Path, default=default_workdir(),
                        help="scratch folder for the mutated copies (default %(default)s)")
    parser.add_argument("--report", action="store_true", help="only print the results of the last run")
    parser.add_argument("--show", action="store_true", help="print the diff of every survivor")
    parser.add_argument("--brief", action="store_true", help="with --show: one line per survivor")
    args = parser.parse_args(argv)
    modules = args.modules or list(TESTS_BY_MODULE)
    unknown = sorted(set(modules) - set(TESTS_BY_MODULE))
    if unknown:
        parser.error(f"unknown module(s) {unknown}; expected some of {list(TESTS_BY_MODULE)}")
    if args.show:
        for module in modules:
            show(module, args.workdir, args.brief)
        return
    if not args.report:
        for module in modules:
            run(module, args.workdir)
    report(modules, args.workdir)


if __name__ == "__main__":
    main()
