"""lcw.engines.mujoco_contacts: touchdown detection on a scripted drop (against free fall), the feet's contact
forces carrying the walker's weight, and a scuff that is not a touchdown."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.engines import FootContacts, MujocoSettings, MujocoWalker, TouchdownDetector
from lcw.model import load_walker


@pytest.fixture(scope="module")
def walker():
    return load_walker()


def test_touchdown_on_a_scripted_drop(walker):
    """The walker, legs spread and at rest, dropped from h: both feet touch down at the free-fall time
    sqrt(2 h / g), the swing foot's touchdown is detected then, and the feet then carry the walker's weight.
    After a step, MuJoCo's contacts are those it found at the step's start: the detection comes at most two
    time steps after the free-fall time (and no earlier than one before it: semi-implicit Euler falls a bit
    faster)."""
    import mujoco

    mw = MujocoWalker(walker, MujocoSettings(timestep=0.0005, control_rate=2000))
    data = mw.new_data()
    alpha, h = math.pi / 8, 0.05
    mw.set_state(data, np.array([alpha, -alpha, 0.0]), np.zeros(3))  # pre-impact posture: foot B ahead
    data.qpos[mw.qpos["base_z"]] = h
    mujoco.mj_forward(mw.model, data)
    detector = TouchdownDetector()
    touchdown = None
    for _ in range(2000):
        contacts = FootContacts(mw, data)
        ahead = data.site_xpos[mw.foot_site["B"]][0] > data.site_xpos[mw.foot_site["A"]][0]
        if detector.update(contacts.touching("B"), ahead) and touchdown is None:
            touchdown = data.time
            assert contacts.touching("A")  # both feet land together
        mujoco.mj_step(mw.model, data)
    t_fall = math.sqrt(2.0 * h / walker.params.g)
    dt = mw.settings.timestep
    assert touchdown is not None and t_fall - dt <= touchdown <= t_fall + 2 * dt + 1e-9
    assert detector.scuffs == 0
    contacts = FootContacts(mw, data)
    weight = mw.total_mass * walker.params.g
    assert contacts.on("A")[1] + contacts.on("B")[1] == pytest.approx(weight, rel=0.01)


def test_a_scuff_is_not_a_touchdown():
    d = TouchdownDetector(lifted=False)
    assert not d.update(True, True)  # still on the ground since the step's start: not a touchdown
    assert not d.update(False, False)
    assert not d.update(True, False) and d.scuffs == 1  # behind the stance foot
    assert not d.update(False, True)
    assert d.update(True, True)
