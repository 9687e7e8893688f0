"""One decision (lcw.rhc.decision.decide) is a function of the model, a state and a request: the same inputs
give the same outcome, the state it was made from is left as it was, and the controller's walk is the fold of
its decisions over the states they return (lcw.rhc.model, lcw.rhc.state)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcw import simulate
from lcw.errors import ControllerError
from lcw.rhc import RHCController, RHCSettings, RHCState
from lcw.rhc.decision import decide


def _mid_step(walker, gait, settings):
    """A controller one step into a walk from the torso off the orbit, and the request of its next decision
    instant from a measured state a little off its plan."""
    ctl = RHCController(walker, gait, settings)
    q, dq = gait.q_plus.copy(), gait.dq_plus.copy()
    q[2] += 0.02
    ctl.start_step(0.0, q, dq)
    t = gait.step_time / 10
    q1, dq1 = gait.q_plus.copy(), gait.dq_plus.copy()
    dq1[2] += 0.05
    state, request = ctl.request(dataclasses.replace(ctl.state, i=1), t, q1, dq1)
    return ctl, state, request


@pytest.mark.parametrize(
    "settings", [RHCSettings.paper(), RHCSettings.recommended()], ids=["paper", "default"]
)
def test_a_decision_is_a_function_of_the_model_the_state_and_the_request(walker, default_gait, settings):
    ctl, state, request = _mid_step(walker, default_gait, settings)
    frozen = dataclasses.replace(state)
    a = decide(ctl.model, state, request)
    b = decide(ctl.model, state, request)
    assert a.record is not None and b.record is not None
    assert np.array_equal(a.record.p, b.record.p) and a.record.predicted_error == b.record.predicted_error
    assert a.state.plan is not state.plan and np.array_equal(a.state.plan.P, b.state.plan.P)
    assert state.plan is frozen.plan and state.belief is frozen.belief  # the state decided from is unchanged
    assert a.before is state and a.state.planned_error == a.record.predicted_error
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.step = 3  # type: ignore[misc]


def test_the_walk_is_the_fold_of_its_decisions(walker, default_gait):
    """The controller's log holds, step after step, the records of the decisions its states led to: a second
    controller fed the same measurements makes the same decisions, bit for bit."""
    g = default_gait
    q, dq = g.q_plus.copy(), g.dq_plus.copy()
    q[2] += 0.01
    a = RHCController(walker, g, RHCSettings.recommended())
    simulate(walker, a, q, dq, 2)
    b = RHCController(walker, g, RHCSettings.recommended())
    simulate(walker, b, q, dq, 2)
    assert len(a.log.decisions) == len(b.log.decisions) > 10
    for x, y in zip(a.log.decisions, b.log.decisions, strict=True):
        assert np.array_equal(x.p, y.p) and x.t == y.t and x.predicted_error == y.predicted_error


def test_a_step_starts_afresh_and_a_rescue_drops_the_plan(walker, default_gait):
    ctl = RHCController(walker, default_gait)
    state = dataclasses.replace(
        ctl.state, step=2, t_k=1.6, i=7, retargeted=True, step_time=1.0, planned_error=0.1
    )
    nxt = state.next_step(2.4)
    assert (nxt.step, nxt.t_k, nxt.i, nxt.transition, nxt.retargeted) == (3, 2.4, 0, True, False)
    assert nxt.step_time is None and nxt.planned_error is None and nxt.rescue is None
    assert isinstance(nxt, RHCState) and nxt.belief is state.belief


def test_retarget_and_retime_make_other_models(walker, default_gait):
    ctl = RHCController(walker, default_gait)
    model = ctl.model
    assert model.retimed(1.0).step_time == 1.0 and model.step_time == default_gait.step_time
    assert model.retarget(default_gait) is model.retarget(default_gait)  # built once per gait
    with pytest.raises(ControllerError, match="step time of a step must be in"):
        model.retimed(0.0)
