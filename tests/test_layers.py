"""The layout of lcw: imports go one way between the subpackages, modules stay small, scripts are front ends."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "lcw"

BELOW: dict[str, set[str]] = {
    "version": set(),
    "errors": set(),
    "kernels": {"errors"},
    "model": {"errors", "kernels"},
    "sim": {"errors", "kernels", "model"},
    "engines": {"errors", "kernels", "model", "sim"},
    "planning": {"errors", "kernels", "model", "sim"},
    "gait": {"version", "errors", "kernels", "model", "sim", "planning"},
    "rhc": {"errors", "kernels", "model", "sim", "planning", "gait"},
    "baselines": {"errors", "kernels", "model", "sim"},
    "analysis": {"errors", "model", "sim"},
    "visualization": {"errors", "model", "sim", "analysis"},
    "controllers": {"errors", "kernels", "model", "sim", "planning", "gait", "rhc", "baselines", "analysis"},
    "walks": {
        "errors",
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
        "controllers",
    },
    "sweeps": {"version", "errors"},
    "studies": {
        "errors",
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
        "controllers",
        "walks",
        "sweeps",
    },
    "cli": {
        "version",
        "errors",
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
        "controllers",
        "walks",
        "sweeps",
        "studies",
    },
}
"""What each subpackage may import: the layers below it (analysis is generic over the controllers, so it
imports none of them; the RHC and the HZD baseline know nothing of each other)."""


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _imports(path: Path) -> set[str]:
    """The lcw subpackages a module imports (anywhere in it, also inside functions)."""
    tree = ast.parse(path.read_text(), str(path))
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names if node.module == "lcw"]
        for name in names:
            parts = name.split(".")
            if parts[0] == "lcw" and len(parts) > 1:
                found.add(parts[1])
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p != PACKAGE / "__init__.py")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_go_one_way(path):
    layer = _layer(path)
    assert layer in BELOW, f"{path}: a module outside the known subpackages"
    wrong = _imports(path) - BELOW[layer] - {layer}
    assert not wrong, f"{path.relative_to(ROOT)} ({layer}) imports {sorted(wrong)}: not below it"


def test_modules_hold_one_concept_each():
    """Every module under about 500 lines."""
    long = {str(p.relative_to(ROOT)): n for p in MODULES if (n := len(p.read_text().splitlines())) > 520}
    assert not long, long


def test_scripts_are_front_ends():
    """The scripts import the library only (no shared code of their own behind a sys.path change)."""
    for script in sorted((ROOT / "scripts").glob("*.py")):
        text = script.read_text()
        assert "sys.path" not in text, script.name
        assert "argparse" in text, script.name


def test_every_subpackage_is_installed():
    """pyproject.toml lists every subpackage (a wheel built from it has them all)."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.relative_to(ROOT).parent.parts) for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
