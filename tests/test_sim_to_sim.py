"""lcw.studies.sim_to_sim: the friction sweep walks MuJoCo at each friction coefficient, and its table."""

from __future__ import annotations

import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.controllers import controller
from lcw.model import load_walker
from lcw.studies.sim_to_sim import friction_sweep, friction_table
from lcw.walks import WalkOptions


def test_the_friction_sweep_walks_each_coefficient():
    walker = load_walker()
    seen = []
    runs = friction_sweep(
        controller("hzd", walker),
        walker,
        WalkOptions(steps=1),
        (0.9, 1.2),
        on_run=lambda mu, run: seen.append((mu, run.steps)),
    )
    assert [mu for mu, _ in runs] == [0.9, 1.2] and seen == [(mu, r.steps) for mu, r in runs]
    (_, low), (_, high) = runs
    # the HZD's first step on each: the same controller, another ground, another walk
    assert low.steps == high.steps == 1 and low.period != high.period
    table = friction_table(runs).splitlines()
    assert len(table) == 4 and table[2].startswith("| 0.9 | 1 (walking") and table[3].startswith("| 1.2 |")
