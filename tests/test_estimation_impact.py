"""lcw.rhc.estimation.impact: the impact estimate learns nothing on lcw's engine, whose impacts are
instantaneous; on MuJoCo it is the running mean of the measured post-impact torso state less the plan's
psi+ moved on along the orbit by the landing leg's turn, recomputed by hand from MuJoCo's measured states;
bad settings are named."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.controllers import controller
from lcw.errors import ControllerError
from lcw.rhc import ImpactEstimator, RHCSettings
from lcw.sim import SimulationOptions, simulate


@pytest.fixture(scope="module")
def default_spec(walker, default_gait):
    return controller("default", walker, gait=default_gait)


BAD = [("rate", 0.0), ("rate", 1.5), ("bound", (0.1, -1.0)), ("bound", 5.0), ("bound", ("a", "b"))]


@pytest.mark.parametrize(("field", "value"), BAD)
def test_bad_settings_are_named(field, value):
    with pytest.raises(ControllerError, match=f"ImpactEstimator.{field}"):
        ImpactEstimator(**{field: value})


def test_the_default_has_it():
    assert any(isinstance(e, ImpactEstimator) for e in RHCSettings.recommended().estimators)


def test_nothing_is_learned_on_lcws_engine(walker, default_spec, default_gait):
    ctrl = default_spec.build(walker)
    res = simulate(walker, ctrl, default_gait.q_plus, default_gait.dq_plus + [0, 0, 0.2], 3)
    assert res.ok and len(res.steps) == 3
    assert ctrl.belief.impact_offset is None


class _Recorder:
    """The controller, with what each step start saw: the plan in force before it, the touchdown, the
    measured state, and the offset learned."""

    def __init__(self, inner):
        self.inner, self.starts, self.last_touchdown = inner, [], None

    def touchdown(self, t, q, dq):
        self.last_touchdown = np.asarray(q, dtype=float).copy()
        self.inner.touchdown(t, q, dq)

    def start_step(self, t, q, dq):
        plan = self.inner.state.plan
        self.inner.start_step(t, q, dq)
        offset = self.inner.belief.impact_offset
        self.starts.append((plan, self.last_touchdown, np.array(q), np.array(dq), offset))
        self.last_touchdown = None

    def __getattr__(self, name):
        return getattr(self.inner, name)


def test_on_mujoco_it_is_the_running_mean_of_the_measured_post_impacts(walker, default_spec, default_gait):
    pytest.importorskip("mujoco", reason="the MuJoCo engine needs the mujoco package")
    from lcw.engines import MujocoEngine

    rec = _Recorder(default_spec.build(walker))
    est = next(e for e in default_spec.settings.estimators if isinstance(e, ImpactEstimator))
    g, cycle = default_gait, default_gait.cycle
    res = MujocoEngine().simulate(
        walker, rec, g.q_plus, g.dq_plus + [0, 0, 0.2], 4, SimulationOptions(mu=0.8), None, g.step_time
    )
    assert res.status == "walking" and len(rec.starts) == 4  # the start and three impacts
    assert rec.starts[0][4] is None  # no impact before the first step
    b = np.zeros(2)
    for plan, touchdown, q, dq, offset in rec.starts[1:]:
        turn = q[0] - touchdown[1]  # the landing leg's turn in the impact
        at = cycle.q[0, 0] + turn
        advance = [np.interp(at, cycle.q[:, 0], cycle.q[:, 2]) - cycle.q[0, 2]]
        advance.append(np.interp(at, cycle.q[:, 0], cycle.dq[:, 2]) - cycle.dq[0, 2])
        r = np.array([q[2], dq[2]]) - plan.prediction.torso_plus[0] - advance
        b = np.clip(b + est.rate * (r - b), -np.asarray(est.bound), est.bound)
        np.testing.assert_allclose(offset, b, rtol=1e-12, atol=1e-12)
    # MuJoCo's impact leaves the torso ahead of what the rigid map and the orbit's motion give
    assert b[0] > 0.01
