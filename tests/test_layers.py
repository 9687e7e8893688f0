"""The layout of lcw: imports go one way between the subpackages and close no circle, no module imports the
package's root, modules stay small, and the scripts are thin front ends over the library."""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "lcw"

LOWER = {
    "version",
    "errors",
    "config",
    "kernels",
    "model",
    "sim",
    "engines",
    "planning",
    "gait",
    "rhc",
    "baselines",
    "analysis",
    "visualization",
}
"""The layers of the walker, its simulation and its controllers."""

BELOW: dict[str, set[str]] = {
    "version": set(),
    "errors": set(),
    "config": {"errors"},
    "kernels": {"errors"},
    "model": {"errors", "kernels"},
    "sim": {"errors", "kernels", "model"},
    "engines": {"errors", "kernels", "model", "sim"},
    "planning": {"errors", "kernels", "model", "sim"},
    "gait": {"version", "errors", "kernels", "model", "sim", "planning"},
    "rhc": {"errors", "config", "kernels", "model", "sim", "planning", "gait"},
    "baselines": {"errors", "config", "kernels", "model", "sim"},
    "analysis": {"errors", "model", "sim"},
    "visualization": {"errors", "model", "sim", "analysis"},
    "controllers": LOWER,
    "walks": LOWER | {"controllers"},
    "sweeps": {"version", "errors"},
    "studies": LOWER | {"controllers", "walks", "sweeps"},
    "cli": LOWER | {"controllers", "walks", "sweeps", "studies"},
    "api": LOWER | {"controllers", "walks", "sweeps", "studies", "cli"},
}
"""What each subpackage (or top-level module) may import: the layers before it (analysis is generic over
the controllers, so it imports none of them; the RHC and the HZD baseline know nothing of each other; the
sweep engine is generic too: it knows no walker and no controller, its cases name their own)."""

SLIMMING = {"bench.py": "being slimmed to a front end over library modules (its measurements move out)"}
"""Scripts exempt from the size limit for now, with why (to be removed when that lands)."""

SCRIPT_LINES = 300
"""The most lines a script has: an argparse front end, its work in the library."""

DEPENDENCIES = {
    "dask",
    "distributed",
    "example_robot_data",
    "matplotlib",
    "meshcat",
    "mujoco",
    "numba",
    "numpy",
    "pinocchio",
    "platformdirs",
    "proxsuite",
    "pyarrow",
    "scipy",
    "yourdfpy",
}
"""The import names of lcw's dependencies (pyproject.toml), which a script may import besides lcw and the
standard library."""


# ---------------------------------------------------------------------------------------- the import graph
def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    return ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)


PATHS = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
"""Every module of lcw by name; a package is its ``__init__`` (the root package is ``lcw``)."""


def _edges(tree: ast.AST, name: str, is_package: bool, modules: Iterable[str]) -> set[str]:
    """The lcw modules the module ``name`` (its syntax ``tree``) imports, anywhere in it (inside functions and
    under TYPE_CHECKING too): ``import lcw.a.b`` and ``from lcw.a.b import x`` are edges to ``lcw.a.b``;
    ``from lcw.a import b`` is an edge to the module ``lcw.a.b`` if there is one, else to ``lcw.a``."""
    modules = set(modules)
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, one level up per dot after the first
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            found.update(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names)
    return {m for m in found if m in modules and m != name}


def _graph() -> dict[str, set[str]]:
    return {
        name: _edges(ast.parse(path.read_text(), str(path)), name, path.name == "__init__.py", PATHS)
        for name, path in PATHS.items()
    }


def _circles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The import circles of ``graph``: its strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _circle_text(graph: dict[str, set[str]], component: frozenset[str]) -> str:
    """One circle through ``component``, ``a -> b -> a`` (the shortest from its first module), and all of its
    modules."""
    start = min(component)
    paths = {start: [start]}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in sorted(graph[v] & component):
            if w == start:
                return " -> ".join([*paths[v], start]) + f" (modules {sorted(component)})"
            if w not in paths:
                paths[w] = [*paths[v], w]
                todo.append(w)
    raise AssertionError(f"{sorted(component)} is not a circle")


GRAPH = _graph()


def test_the_graph_follows_the_rules_of_the_import_statement():
    """The edges and the circles the checks below rely on, on small examples."""
    modules = {"lcw", "lcw.a", "lcw.a.b", "lcw.c"}
    source = (
        "import lcw.a.b\nfrom lcw.a import b, x\nfrom lcw import c\nfrom . import c\n"
        "if TYPE_CHECKING:\n    from lcw.c import Y\ndef f():\n    import lcw\n"
    )
    assert _edges(ast.parse(source), "lcw.a.d", False, modules) == {"lcw", "lcw.a", "lcw.a.b", "lcw.c"}
    assert _edges(ast.parse("from lcw import a\nimport numpy"), "lcw.c", False, modules) == {"lcw.a"}
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _circles(graph) == [frozenset({"a", "b", "c"})]
    assert _circle_text(graph, frozenset({"a", "b", "c"})).startswith("a -> b -> c -> a")
    assert _circles({"a": {"b"}, "b": set()}) == []


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _layers_imported(name: str) -> set[str]:
    """The subpackages (or top-level modules) of lcw that the module ``name`` imports."""
    return {m.split(".")[1] for m in GRAPH[name] if m != "lcw"}


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p != PACKAGE / "__init__.py")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_go_one_way(path):
    layer = _layer(path)
    assert layer in BELOW, f"{path}: a module outside the known subpackages"
    wrong = _layers_imported(_module_name(path)) - BELOW[layer] - {layer}
    assert not wrong, f"{path.relative_to(ROOT)} ({layer}) imports {sorted(wrong)}: not below it"


def test_no_import_circles():
    """No module imports, through others, itself (every import counts, also inside functions and under
    TYPE_CHECKING)."""
    circles = list(_circles(GRAPH))
    assert not circles, "import circles:\n" + "\n".join(_circle_text(GRAPH, c) for c in circles)


def test_nothing_imports_the_package_root():
    """``lcw/__init__.py`` stays the top: no module of lcw imports it (``import lcw``, ``from lcw import X``
    of a name that is not a module)."""
    importers = sorted(name for name, edges in GRAPH.items() if "lcw" in edges)
    assert not importers, importers


def test_modules_hold_one_concept_each():
    """Every module under about 500 lines."""
    long = {str(p.relative_to(ROOT)): n for p in MODULES if (n := len(p.read_text().splitlines())) > 520}
    assert not long, long


# ---------------------------------------------------------------------------------------- the scripts
SCRIPTS = sorted((ROOT / "scripts").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_scripts_are_thin_front_ends(script):
    """An argparse front end of at most :data:`SCRIPT_LINES` lines (but :data:`SLIMMING`) that imports lcw,
    the standard library and lcw's dependencies only: no code of its own shared through a ``sys.path`` change,
    a sibling script or a relative import."""
    text = script.read_text()
    assert "argparse" in text and "sys.path" not in text
    lines = len(text.splitlines())
    assert lines <= SCRIPT_LINES or script.name in SLIMMING, f"{script.name}: {lines} lines"
    outside = set()
    for node in ast.walk(ast.parse(text, str(script))):
        if isinstance(node, ast.ImportFrom) and node.level:
            outside.add("." * node.level + (node.module or ""))
            continue
        if isinstance(node, ast.Import):
            tops = {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            tops = {node.module.split(".")[0]}
        else:
            continue
        outside |= {
            t for t in tops if t != "lcw" and t not in sys.stdlib_module_names and t not in DEPENDENCIES
        }
    assert not outside, f"{script.name} imports {sorted(outside)}"


def test_every_subpackage_is_installed():
    """pyproject.toml lists every subpackage (a wheel built from it has them all), and none that is gone."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    found = {".".join(p.relative_to(ROOT).parent.parts) for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
    assert listed - set(setuptools["package-dir"]) <= found, sorted(listed - found)
