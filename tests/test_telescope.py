"""lcw.kernels.telescope and lcw.model.telescope: the swing telescope's retraction from the legs' kinematics
against Pinocchio's forward kinematics of the full model (the telescope joints moved), the clearance law of
the MuJoCo engine (above its profile while retracting, full length at the planned touchdown, within the
telescope's range), and the replay's retraction as the same formula."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from lcw.kernels.telescope import clearance_retraction, profile, retraction, step_progress
from lcw.model import load_walker
from lcw.model.telescope import swing_retraction

CLEARANCE = 0.05


@pytest.fixture(scope="module")
def walker():
    return load_walker()


def _swing_foot_height(walker, q, rho_stance, rho_swing):
    """The swing foot's height over the stance foot (m), full model, telescopes retracted."""
    model, data = walker.full_model, walker.full_model.createData()
    qf = walker.full_configuration(q, (0.0, 0.0), (rho_stance, rho_swing))
    pin.framesForwardKinematics(model, data, qf)
    return (
        data.oMf[model.getFrameId("swing_foot")].translation[2]
        - data.oMf[model.getFrameId("stance_foot")].translation[2]
    )


def test_the_retraction_lifts_the_swing_foot_to_the_height_asked(walker):
    r, top = walker.params.r, walker.telescope_retraction
    rng = np.random.default_rng(3)
    lifted = 0
    for _ in range(200):
        q = np.array([*rng.uniform(-0.5, 0.5, 2), 0.5])
        rho_stance, height = rng.uniform(0.0, 0.01), rng.uniform(-0.05, 0.08)
        rho = retraction(q[0], q[1], rho_stance, height, r, top)
        assert 0.0 <= rho <= top
        reached = _swing_foot_height(walker, q, rho_stance, rho)
        if 0.0 < rho < top:  # the smallest retraction: exactly the height
            assert reached == pytest.approx(height, abs=1e-12)
            lifted += 1
        elif rho == 0.0:  # a full-length leg already puts it there
            assert reached >= height - 1e-12
    assert lifted > 50


def test_the_clearance_law_keeps_the_profile_until_the_planned_touchdown(walker):
    # A step on the orbit's legs, q1 from -alpha to alpha and the swing leg its mirror image (where the
    # rigid leg's end is at the stance foot's level all through the step, as on the HZD's orbit), then beyond.
    r, top, alpha = walker.params.r, walker.telescope_retraction, math.pi / 8
    length = 2.0 * r * math.sin(alpha)
    start = -length
    retracted = 0
    for q1 in np.linspace(-alpha, alpha + 0.05, 121):
        for lag in (0.0, 0.1):  # the swing leg behind its mirror image
            q = np.array([q1, -q1 + lag, 0.5])
            rho = clearance_retraction(q[0], q[1], 0.0, 0.0, 0.0, 0.0, start, length, CLEARANCE, r, top)
            assert 0.0 <= rho <= top
            s = step_progress(q[0], q[1], start, length, r)
            if s >= 1.0:  # at and after the planned touchdown: full length
                assert rho == 0.0
            elif rho < top:
                assert _swing_foot_height(walker, q, 0.0, rho) >= profile(s, CLEARANCE) - 1e-12
                retracted += rho > 0.0
    assert retracted > 100
    # the planned touchdown itself: foot at the planned step length, leg at full length
    assert step_progress(alpha, -alpha, start, length, r) == pytest.approx(1.0, abs=1e-12)
    assert clearance_retraction(alpha, -alpha, 0.0, 0.0, 0.0, 0.0, start, length, CLEARANCE, r, top) == 0


def test_the_law_leads_by_the_rates(walker):
    # 10 ms before the planned touchdown, legs moving towards it: still retracted without a lead, at full
    # length with a lead of 20 ms (the servo's lag); at rest a lead changes nothing
    r, top, alpha = walker.params.r, walker.telescope_retraction, math.pi / 8
    length = 2.0 * r * math.sin(alpha)
    dq = np.array([1.1, -1.1])
    q = np.array([alpha, -alpha]) - 0.01 * dq
    args = (0.0, -length, length, CLEARANCE, r, top)
    assert clearance_retraction(q[0], q[1], dq[0], dq[1], 0.0, *args) > 0.0
    assert clearance_retraction(q[0], q[1], dq[0], dq[1], 0.02, *args) == 0.0
    mid = (-0.05, 0.02)
    assert clearance_retraction(*mid, 0.0, 0.0, 0.02, *args) == clearance_retraction(
        *mid, 0.0, 0.0, 0.0, *args
    )


def test_the_replays_retraction_is_the_same_formula(walker):
    r, top = walker.params.r, walker.telescope_retraction
    rng = np.random.default_rng(5)
    q = np.column_stack([rng.uniform(-0.4, 0.4, (50, 2)), np.full(50, 0.5)])
    s, under = rng.uniform(-0.1, 1.1, 50), rng.uniform(-0.02, 0.02, 50)
    rho = swing_retraction(walker, q, s, CLEARANCE, under)
    expected = [
        retraction(a, b, 0.0, profile(p, CLEARANCE) + u, r, top)
        for (a, b, _), p, u in zip(q, s, under, strict=True)
    ]
    assert np.array_equal(rho, expected)
    assert swing_retraction(walker, q[0], 0.5, CLEARANCE).shape == (1,)
