"""lcw.api, the front door: its names are attributes of ``lcw`` too, loaded on first use (``import lcw``
alone loads the model and the simulator only), and the README's Python example walks."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import lcw
import lcw.api

ROOT = Path(__file__).resolve().parent.parent


def test_every_name_of_the_front_door_is_an_attribute_of_lcw():
    for name in lcw.api.__all__:
        assert getattr(lcw, name) is getattr(lcw.api, name), name
        assert name in dir(lcw) and name in lcw.__all__, name
    assert lcw.controller is lcw.controllers.controller and lcw.run_walk is lcw.walks.run_walk
    with pytest.raises(AttributeError, match="module 'lcw' has no attribute 'no_such_name'"):
        lcw.no_such_name  # noqa: B018


def test_import_lcw_stays_light():
    """``import lcw`` loads lcw's model and simulator layers only; the first use of a front-door name loads
    lcw.api (and the controllers with it)."""
    code = (
        "import sys, lcw\n"
        "print(sorted(m for m in sys.modules if m.startswith('lcw')))\n"
        "lcw.WalkOptions\n"
        "print('lcw.api' in sys.modules, 'lcw.controllers' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.splitlines()
    loaded = ast.literal_eval(out[0])
    light = ("lcw.errors", "lcw.version", "lcw.kernels", "lcw.model", "lcw.sim")
    heavy = [m for m in loaded if m != "lcw" and not m.startswith(light)]
    assert not heavy, heavy
    assert out[1] == "True True"


def test_the_readme_example_walks(capsys):
    """The README's Python example, as written there."""
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    assert len(blocks) == 1
    names: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), names)
    report = names["report"]
    assert isinstance(report, lcw.WalkReport) and not report.fell and len(report.rows) == 10
    assert capsys.readouterr().out.startswith("walked 10 steps")
