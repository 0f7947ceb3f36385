"""The package's layering: no import cycles, physics free of UI, and the README's module table agrees with the code."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "workbench"
#: Modules that never import plotting, widgets or progress bars (DESIGN.md: physics free of UI), at any depth.
PHYSICS = ("np", "errors", "files", "wingbeat", "aero", "spatial", "dynamics", "birds", "wind", "skeleton", "path", "feathers", "state", "objective", "model", "compiled", "simulate", "anneal", "optimize", "results", "synthesis")
UI = ("matplotlib", "pyvista", "ipywidgets", "tqdm", "IPython")


def _modules() -> dict:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        name = ".".join(f.with_suffix("").relative_to(ROOT).parts).removesuffix(".__init__")
        out[name] = f
    return out


def _imports(path: Path) -> set:
    """Every module a file imports, at the top or inside functions."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def _graph():
    mods = _modules()
    deps = {}
    for name, f in mods.items():
        deps[name] = {d for d in _imports(f) if d in mods and d != name and d != "workbench" and not name.startswith(d + ".")}
    return mods, deps


def _layers():
    mods, deps = _graph()
    layer = {}

    def visit(m, stack):
        if m in stack:
            raise AssertionError(f"an import cycle: {' -> '.join(stack + [m])}")
        if m not in layer:
            layer[m] = 1 + max((visit(d, stack + [m]) for d in deps[m]), default=-1)
        return layer[m]

    for m in mods:
        visit(m, [])
    return layer


def test_no_module_imports_around_a_circle():
    _layers()  # raises on a cycle


def test_physics_never_imports_a_user_interface():
    mods, _ = _graph()
    for short in PHYSICS:
        names = [n for n in mods if n == f"workbench.{short}" or n.startswith(f"workbench.{short}.")]
        assert names, short
        for name in names:
            bad = sorted(i for i in _imports(mods[name]) if i.split(".")[0] in UI)
            assert not bad, f"{name} imports {bad}"


def _readme_layers() -> dict:
    text = (ROOT / "README.md").read_text()
    table = text[text.index("| layer | module | paper | public API |") :]
    table = table[: table.index("\n\n")]
    rows = {}
    for line in table.splitlines()[2:]:
        m = re.match(r"\| (\d+) \| `workbench\.([\w.]+)` \|", line)
        if m:
            rows[m.group(2)] = int(m.group(1))
    return rows


def test_the_readme_table_gives_every_module_its_layer():
    layer = _layers()
    rows = _readme_layers()
    assert len(rows) >= 20
    for short, stated in rows.items():
        assert layer[f"workbench.{short}"] == stated, f"README says workbench.{short} is on layer {stated}; its imports put it on {layer[f'workbench.{short}']}"


@pytest.mark.parametrize("short", ["state", "model", "results", "optimize", "wind", "files", "comparison", "sweep"])
def test_the_readme_names_the_new_modules(short):
    assert short in _readme_layers()
