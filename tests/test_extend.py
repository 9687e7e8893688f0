"""docs/howto/extend.md: its examples of a term and a supervisor of one's own run as written (a part added to
the settings' list is all the controller needs), and they do what the page says."""

from __future__ import annotations

import re
from pathlib import Path

PAGE = Path(__file__).resolve().parent.parent / "docs" / "howto" / "extend.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(), re.S)


def test_the_objective_term_of_one_s_own_shrinks_the_swing_leg_s_bumps(capsys):
    exec(compile(_blocks()[0], str(PAGE), "exec"), {})
    plain, weighed = (line for line in capsys.readouterr().out.splitlines() if "predicted error" in line)
    swing = [abs(float(x)) for x in weighed.split("]")[0].strip("[ ").split()[2:4]]
    assert max(swing) < 1e-3 and plain != weighed


def test_the_supervisor_of_one_s_own_keeps_the_plan_late_in_the_step(capsys):
    exec(compile(_blocks()[1], str(PAGE), "exec"), {})
    out = capsys.readouterr().out.strip().splitlines()[-1]
    assert out.startswith("walking") and out.endswith("[0, 1, 2, 3, 4, 5, 6, 7]")
