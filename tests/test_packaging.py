"""The set-up stays honest: dependency lists agree, data ships, CI runs the README's command."""

from __future__ import annotations

import importlib.resources
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: PyPI name -> conda-forge name, where they differ.
CONDA_NAMES: dict[str, str] = {"pin": "pinocchio", "playwright": "playwright-python"}


def _requirement(text: str) -> tuple[str, str]:
    match = re.fullmatch(r"\s*([A-Za-z0-9_.\-]+)\s*(.*?)\s*", text)
    assert match, f"cannot read requirement {text!r}"
    return match.group(1).lower().replace("_", "-"), match.group(2).replace(" ", "")


def pyproject_requirements() -> dict[str, str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    lines = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        lines += extra
    requirements = dict(_requirement(line) for line in lines)
    return {CONDA_NAMES.get(name, name): spec for name, spec in requirements.items()}


def environment_requirements(path: Path = ROOT / "environment.yml") -> dict[str, str]:
    """The conda dependencies of environment.yml (a flat list; no YAML library needed)."""
    requirements = {}
    in_dependencies = False
    for line in path.read_text().splitlines():
        stripped = line.split("#", 1)[0].rstrip()
        if not stripped:
            continue
        if not line.startswith(" "):
            in_dependencies = stripped == "dependencies:"
            continue
        if in_dependencies and stripped.lstrip().startswith("- "):
            name, spec = _requirement(stripped.lstrip()[2:])
            requirements[name] = spec
    requirements.pop("pip", None)
    requirements.pop("python", None)
    return requirements


def test_environment_yml_lists_the_same_dependencies_as_pyproject():
    conda, pip = environment_requirements(), pyproject_requirements()
    assert conda == pip, f"only in environment.yml: {set(conda.items()) - set(pip.items())}; only in pyproject.toml: {set(pip.items()) - set(conda.items())}"


def test_the_dependency_comparison_sees_a_drift(tmp_path):
    text = (ROOT / "environment.yml").read_text()
    assert "  - casadi>=3.6\n" in text
    drifted = tmp_path / "environment.yml"
    drifted.write_text(text.replace("  - casadi>=3.6\n", "  - casadi>=3.5\n"))
    assert environment_requirements(drifted) != pyproject_requirements()
    drifted.write_text(text.replace("  - casadi>=3.6\n", ""))
    assert "casadi" not in environment_requirements(drifted)


def test_bird_files_ship_with_the_package():
    bundled = importlib.resources.files("workbench.bird_files")
    names = {p.name for p in bundled.iterdir()}
    assert {"eagle.toml", "raven.toml", "sparrow.toml"} <= names
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "*.toml" in package_data["workbench.bird_files"]
    assert "paths/*.toml" in package_data["workbench.bird_files"]  # the scenario files ship too


def readme_command(heading: str) -> str:
    """The first shell line of the fenced block after the README line containing ``heading``."""
    text = (ROOT / "README.md").read_text()
    start = text.index(heading)
    block = re.search(r"```(?:bash|sh)?\n(.*?)```", text[start:], re.S)
    assert block, f"no command block after {heading!r} in README.md"
    return next(line for line in block.group(1).splitlines() if line.strip() and not line.startswith("#"))


def test_ci_runs_the_readme_test_command():
    command = readme_command("Run the tests")
    assert command.strip() in (ROOT / ".ci" / "run").read_text(), f".ci/run must call the README's test command: {command}"


def test_physics_modules_never_import_plotting_or_widgets():
    physics = ["np", "errors", "wingbeat", "aero", "birds"]
    code = "import sys; import " + ", ".join(f"workbench.{m}" for m in physics) + "; print(sorted(m for m in ('matplotlib', 'ipywidgets', 'pyvista') if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", f"physics modules imported {result.stdout.strip()}"


def test_viz_reexports_one_call_figures_lazily():
    code = (
        "import sys, workbench.viz as viz; assert 'matplotlib' not in sys.modules, 'import workbench.viz must stay cheap'; "
        "missing = [n for n in viz.__all__ if not callable(getattr(viz, n))]; assert not missing, missing; print(len(viz.__all__))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout) >= 10


def test_both_readme_commands_install_the_system_packages_first():
    """System packages come from the project's script, not by hand: EGL for off-screen pyvista, Chromium for the browser tests."""
    main, tests = readme_command("Run the main job"), readme_command("Run the tests")
    assert main.startswith("bash scripts/install-system.sh &&") and "workbench fly " in main and "--path" in main
    assert tests.startswith("bash scripts/install-system.sh --browser &&")
    script = (ROOT / "scripts" / "install-system.sh").read_text()
    for package in ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "bubblewrap", "chromium", "fonts-dejavu-core"):
        assert package in script, package
    subprocess.run(["bash", "-n", str(ROOT / "scripts" / "install-system.sh")], check=True)
    bad = subprocess.run(["bash", str(ROOT / "scripts" / "install-system.sh"), "--no-such-flag"], capture_output=True, text=True)
    assert bad.returncode == 2 and "usage" in bad.stderr
    # The old entry point still works and delegates to the script with --browser.
    wrapper = (ROOT / "tests" / "browser" / "install-chromium.sh").read_text()
    assert "scripts/install-system.sh\" --browser" in wrapper
