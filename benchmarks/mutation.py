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
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Each physics module and the test files that exercise it quickly. The slow
# simulator tests (test_simulate, the compiled path) are left out on purpose:
# a mutant would recompile a C library (5-10 s of gcc) per run.
TESTS_BY_MODULE = {
    "aero": ["tests/test_aero.py", "tests/test_physics_refs.py"],
    "wingbeat": ["tests/test_wingbeat.py"],
    "objective": ["tests/test_objective.py", "tests/test_physics_refs.py"],
    # test_feather_kernel compiles C (~20 s a run), but it is the only test of the C kernel's builder
    # (FeatherModel._build_c_casadi, _kernel_plan, c_kernel_function): without it their mutants have no test.
    "feathers": ["tests/test_feathers.py", "tests/test_physics_refs.py", "tests/test_feather_kernel.py"],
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

# mutmut runs a mutant against the tests that called the mutated function in its
# "stats" run. A module- or session-scoped fixture (a bird's skeleton, feather model or
# simulator, built once for many tests) runs during its first test only, so the
# functions it calls would be credited to that one test and their mutants run
# against it alone: most tests that check what the fixture built would never see
# them. This pytest plugin, loaded for the stats run only, rebuilds every fixture
# of the tests folder for each test; the mutant runs keep the fixtures' scopes.
STATS_PLUGIN = """\
import pytest


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    for defs in getattr(item, "_fixtureinfo").name2fixturedefs.values():
        for fixturedef in defs:
            code = getattr(fixturedef.func, "__code__", None)
            if fixturedef.scope != "function" and code is not None and "/tests/" in code.co_filename:
                fixturedef.cached_result = None  # built again, inside this test
"""

# Seconds added to each mutant's time limit, (tests' time + this) x 15: the tests'
# time counts their calls, not the fixtures they build (a simulator takes seconds), and
# the machine is shared, so the default 1 s would call slow but correct runs timeouts.
TIMEOUT_CONSTANT = 20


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
        "pytest_add_cli_args_stats_run =",
        "    -p",
        "    mutation_stats_plugin",
        f"timeout_constant = {TIMEOUT_CONSTANT}",
    ]
    (scratch / "setup.cfg").write_text("\n".join(lines) + "\n")
    (scratch / "plugins").mkdir()
    (scratch / "plugins" / "mutation_stats_plugin.py").write_text(STATS_PLUGIN)
    return scratch


def run(module: str, workdir: Path) -> None:
    scratch = prepare(module, workdir)
    env = dict(os.environ)
    # mutmut puts the mutated copy first on sys.path; the stats plugin comes from its own folder
    env["PYTHONPATH"] = str(scratch / "plugins")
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

    for _ in range(20):  # a running mutmut rewrites the file as it goes: retry a torn read
        try:
            codes = json.loads(meta.read_text())["exit_code_by_key"]
            break
        except json.JSONDecodeError:
            time.sleep(0.5)
    else:
        raise RuntimeError(f"cannot read {meta}")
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


class _InScratch:
    """Run mutmut's own functions in a module's scratch folder (its configuration is read from the cwd)."""

    def __init__(self, scratch: Path):
        self.scratch = scratch

    def __enter__(self):
        self.cwd = os.getcwd()
        os.chdir(self.scratch)
        return self

    def __exit__(self, *exc):
        os.chdir(self.cwd)


def diff_of(module: str, key: str, workdir: Path) -> str:
    """The unified diff of one mutant (what ``mutmut show KEY`` prints)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    with _InScratch(workdir / module):
        return get_diff_for_mutant(key, path=Path("workbench") / f"{module}.py")


def mutated_source(module: str, key: str, workdir: Path) -> str:
    """The module's source (as mutmut mutated it) with mutant ``key`` applied (``mutmut apply``, in memory)."""
    import libcst as cst
    from mutmut.mutation.diff_apply import find_function, read_functions_from_index, read_mutant_function, read_mutants_module, read_orig_module
    from mutmut.utils.format_utils import orig_function_and_class_names_from_key

    path = Path("workbench") / f"{module}.py"
    with _InScratch(workdir / module):
        name, class_name = orig_function_and_class_names_from_key(key)
        name = name.rpartition(".")[-1]
        orig = read_orig_module(path)
        original = find_function(orig, name, class_name)
        found = read_functions_from_index(key, path)
        mutant = found[1] if found is not None else read_mutant_function(read_mutants_module(path), key)
        return orig.deep_replace(original, mutant.with_changes(name=cst.Name(name))).code


def verify(module: str, keys: list[str], workdir: Path, pytest_args: list[str]) -> int:
    """Apply each mutant by hand to a copy of the package and run the given tests on it: they must fail.

    The copy takes the module's source from its last mutmut run and the tests
    (and everything else) from this checkout. The tests are first run on that
    source unmutated, which must pass (else no mutant is judged). Returns the
    number of mutants the tests did NOT kill.
    """
    copy = workdir / f"verify-{module}"
    if copy.exists():
        shutil.rmtree(copy)
    copy.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("workbench", "birds", "tests"):
        shutil.copytree(ROOT / folder, copy / folder, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", copy / "pyproject.toml")
    target = copy / "workbench" / f"{module}.py"
    original = (workdir / module / "workbench" / f"{module}.py").read_text()
    env = dict(os.environ, PYTHONPATH=str(copy), WORKBENCH_CACHE=str(copy / "compiled-cache"))
    env.setdefault("OMP_NUM_THREADS", "1")

    def run_tests():
        proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *pytest_args],
                              cwd=copy, env=env, capture_output=True, text=True, check=False)
        return proc, (proc.stdout.strip().splitlines() or [""])[-1]

    # A failing test on the unmutated source would "kill" every mutant: the run's source must pass first
    # (it differs from this checkout's if the module changed since the run).
    target.write_text(original)
    proc, last = run_tests()
    if proc.returncode != 0:
        print(f"the tests fail on {module}.py as the run left it, unmutated ({last}): no verdicts", flush=True)
        return len(keys)
    print(f"unmutated: passes ({last})", flush=True)
    alive = 0
    for key in keys:
        target.write_text(mutated_source(module, key, workdir))
        proc, last = run_tests()
        verdict = "killed" if proc.returncode == 1 else ("SURVIVED" if proc.returncode == 0 else f"error {proc.returncode}")
        alive += proc.returncode == 0
        print(f"{key}: {verdict} ({last})", flush=True)
    target.write_text(original)
    return alive


def show(module: str, workdir: Path, brief: bool = False) -> None:
    """Print the diff of every mutant of ``module`` not killed; ``brief``: one line each."""
    statuses = results(module, workdir) or {}
    for key, status in statuses.items():
        if status in KILLED | {"skipped", "not checked"}:
            continue
        diff = diff_of(module, key, workdir)
        if not brief:
            print(f"# {key}: {status}\n{diff}")
            continue
        old = [line[1:].strip() for line in diff.splitlines() if line.startswith("-") and not line.startswith("---")]
        new = [line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]
        print(f"{key.split('.')[-1]} ({status}): {' / '.join(old)}  =>  {' / '.join(new)}")


def main(argv=None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    pytest_args = argv[argv.index("--") + 1 :] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help=f"some of {', '.join(TESTS_BY_MODULE)} (default: all); with --verify, mutant names")
    parser.add_argument("--workdir", type=Path, default=default_workdir(),
                        help="scratch folder for the mutated copies (default %(default)s)")
    parser.add_argument("--report", action="store_true", help="only print the results of the last run")
    parser.add_argument("--show", action="store_true", help="print the diff of every survivor")
    parser.add_argument("--brief", action="store_true", help="with --show: one line per survivor")
    parser.add_argument("--verify", metavar="MODULE",
                        help="apply each named mutant of MODULE's last run by hand and run the tests after '--' on it")
    args = parser.parse_args(argv)
    if args.verify:
        if args.verify not in TESTS_BY_MODULE or not args.modules or not pytest_args:
            parser.error("usage: --verify MODULE MUTANT... -- TEST-FILE [pytest options]")
        keys = [k if k.startswith("workbench.") else f"workbench.{args.verify}.{k}" for k in args.modules]
        sys.exit(1 if verify(args.verify, keys, args.workdir, pytest_args) else 0)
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
