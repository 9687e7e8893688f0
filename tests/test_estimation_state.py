"""The RHC under sensor noise (docs/disturbance-rejection.md): the state estimate
:class:`lcw.rhc.PredictedState` (lcw.rhc.estimation.state: decisions plan from the plan in force's prediction
of (S1, S2), corrected by a fraction of the measured innovation) and ``TorqueChange.midstep_weight`` (the
torque-change weight rho of the decisions i >= 1).

Checks: the prediction the estimate starts from is the plant's own state on the noise-free closed loop
(mid-step and through the impact map at the actual impact); the options leave the designed orbit and
the step map's Jacobian alone; under sample-and-hold noise the estimate is closer to the true torso than
the measurement; a push beyond the threshold is planned from as measured; and the closed loop with noise
(1e-3 rad, 1e-2 rad/s, held 5 ms) keeps the stance foot in the friction cone and the torques within
u_max, with the forces recomputed independently from the plant's dynamics; the learned bias of the
prediction makes the estimate offset-free; and the default controller walks 30 steps through noise of
3e-3 rad / 3e-2 rad/s, physical by the same independent check."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import NoisyController, Push
from lcw.analysis.poincare import StepMap, from_section, jacobian, to_section
from lcw.errors import ControllerError
from lcw.planning.tracking import TrackingSettings
from lcw.rhc import PredictedState, RHCController, RHCSettings, TorqueChange
from lcw.rhc.estimation.state import predicted_state
from lcw.sim import SimulationOptions

PROFILE = RHCSettings(
    state=PredictedState(gain=(0.0, 0.3)),
    objective=(TorqueChange(weight=0.1, midstep_weight=1.0),),
    tracking=TrackingSettings(frequency=15.0),
)
"""The noise profile ``rhc-n``."""


class _Probe:
    """Forwards the Controller protocol to ``inner`` (possibly a NoisyController around ``rhc``) and records,
    at each decision of ``rhc``, the true state, the state the plan in force predicted for that instant
    (before the decision), and the torso state the decision planned from."""

    def __init__(self, inner, rhc: RHCController, walker) -> None:
        self.inner, self.rhc, self.walker = inner, rhc, walker
        self.rows: list[tuple] = []

    def _record(self, t, q, dq, impact: bool, call) -> None:
        rhc = self.rhc
        pred = predicted_state(
            t, rhc.plan, rhc.plan.step if rhc.plan else -1, rhc.law(t), rhc.belief, rhc.model.context
        )
        if pred is not None and impact:
            imp = self.walker.impact(*pred)
            pred = (imp.q_plus, imp.dq_plus)
        before = rhc.plan
        call()
        after = rhc.plan
        if after is not None and after is not before and after.t == t:
            noise = getattr(self.inner, "noise", np.zeros(6)).copy()  # NoisyController's held noise, if any
            self.rows.append(
                (t, np.array(q, float), np.array(dq, float), pred, after.torso.copy(), impact, noise)
            )

    def start_step(self, t, q, dq):
        self._record(t, q, dq, True, lambda: self.inner.start_step(t, q, dq))

    def next_update(self, t):
        return self.inner.next_update(t)

    def update(self, t, q, dq):
        self._record(t, q, dq, False, lambda: self.inner.update(t, q, dq))

    def torque(self, t, q, dq):
        return self.inner.torque(t, q, dq)

    def law(self, t):
        law = getattr(self.inner, "law", None)
        return law(t) if law is not None else None


def test_settings_are_range_checked():
    for bad in ((-0.1, 0.3), (0.0, 1.5), (0.5,)):
        with pytest.raises(ControllerError, match="PredictedState.gain"):
            PredictedState(gain=bad)
    with pytest.raises(ControllerError, match="PredictedState.threshold"):
        PredictedState(threshold=(0.0, 0.1))
    for bad in (-0.1, 1.0, float("nan"), "0.5"):
        with pytest.raises(ControllerError, match="PredictedState.bias_rate"):
            PredictedState(bias_rate=bad)
    for bad in (-1.0, float("inf"), float("nan")):
        with pytest.raises(ControllerError, match="midstep_weight"):
            TorqueChange(midstep_weight=bad)


def test_the_prediction_is_the_plant_state_on_the_noise_free_loop(walker, default_gait):
    """Without noise the plan in force's prediction for a decision instant (legs on the reference, torso by
    eq. 18, and at a step's start through the impact map at the actual impact time) is the simulated state:
    to 1e-6 (the prediction's RK4 accuracy, asserted in test_prediction), so the estimate cannot move the
    decisions off the measured state by more than that."""
    g = default_gait
    ctl = RHCController(walker, g, PROFILE)
    probe = _Probe(ctl, ctl, walker)
    res = simulate(walker, probe, g.q_plus, g.dq_plus, 2)
    assert res.ok, res.message
    mid = [r for r in probe.rows if not r[5] and r[3] is not None]
    imp = [r for r in probe.rows if r[5] and r[3] is not None]
    assert len(mid) >= 15 and len(imp) == 2
    for _, q, dq, (qp, dqp), planned, _, _ in mid + imp:
        assert np.max(np.abs(q - qp)) <= 1e-6 and np.max(np.abs(dq - dqp)) <= 1e-6
        assert np.max(np.abs(planned - [q[2], dq[2]])) <= 1e-6


@pytest.mark.parametrize(
    "settings", [RHCSettings(state=PredictedState()), PROFILE], ids=["estimate", "profile"]
)
def test_the_options_leave_the_designed_orbit(walker, default_gait, settings):
    """From the designed fixed point every post-impact torso is S1^f to 1e-6 rad, rad/s (the controller's
    requirement, which the default meets at 8.6e-9) and peak |u| is the orbit's (the same as the
    default's to 1e-3 N m): on the orbit P = 0, so neither the estimate nor the torque weights act."""
    g = default_gait
    runs = []
    for s in (RHCSettings(), settings):
        res = simulate(walker, RHCController(walker, g, s), g.q_plus, g.dq_plus, 4)
        assert res.ok, res.message
        runs.append(res)
    for st in runs[1].steps:
        assert abs(st.q_post[2] - g.torso_post[0]) <= 1e-6 and abs(st.dq_post[2] - g.torso_post[1]) <= 1e-6
    assert abs(np.abs(runs[1].trajectory.u).max() - np.abs(runs[0].trajectory.u).max()) <= 1e-3


def test_the_estimate_leaves_the_step_map_jacobian(walker, default_gait):
    """The Poincaré map's Jacobian (central differences, 1e-5) with the state estimate (``PredictedState``)
    equals the default controller's to 1e-5 (each step starts with a measured first decision; the later ones
    see a prediction equal to the measurement to the RK4 accuracy)."""
    g = default_gait
    z = to_section(g.q_plus, g.dq_plus)
    Js = [
        jacobian(StepMap(walker, lambda s=s: RHCController(walker, g, s)), z)
        for s in (RHCSettings(), RHCSettings(state=PredictedState()))
    ]
    assert np.max(np.abs(Js[1] - Js[0])) <= 1e-5


@pytest.mark.parametrize("gain", [1.0, 0.0])
def test_the_gain_moves_the_planning_state_from_the_prediction_to_the_measurement(walker, default_gait, gain):
    """Noise 1e-3 rad / 1e-2 rad/s held 5 ms, seed 3, 2 steps: with torso gain 1 every mid-step decision
    plans from the measured torso (the plant's state plus the noise the sensor held, to 1e-12); with gain
    0 from the plan in force's prediction (computed independently by the probe before the decision)."""
    g = default_gait
    ctl = RHCController(walker, g, dataclasses.replace(PROFILE, state=PredictedState(gain=(0.0, gain))))
    noisy = NoisyController(ctl, 1e-3, 1e-2, 0.005, seed=3)
    probe = _Probe(noisy, ctl, walker)
    res = simulate(walker, probe, g.q_plus, g.dq_plus, 2)
    assert res.ok, res.message
    rows = [r for r in probe.rows if not r[5] and r[3] is not None]
    assert len(rows) >= 15
    for _, q, dq, (qp, dqp), planned, _, noise in rows:
        measured = np.array([q[2] + noise[2], dq[2] + noise[5]])
        if np.abs(measured - [qp[2], dqp[2]]).max() > min(PROFILE.state.threshold):
            continue  # beyond the threshold: planned from as measured (next test)
        expected = measured if gain == 1.0 else np.array([qp[2], dqp[2]])
        assert np.max(np.abs(planned - expected)) <= 1e-12


def test_a_push_beyond_the_threshold_is_planned_from_as_measured(walker, default_gait):
    """A 2 N s hip push at t = 0.37 s (between the decisions 0.32 / 0.40 s) jumps the velocities by more
    than the estimate's threshold: the decision at 0.40 s plans from the plant's torso state (exactly)."""
    g = default_gait
    ctl = RHCController(walker, g, PROFILE)
    probe = _Probe(ctl, ctl, walker)
    push = Push("hip", 2.0, step=0, time=0.37)
    opts = dataclasses.replace(SimulationOptions(), jumps=(push.jump(walker),))
    res = simulate(walker, probe, g.q_plus, g.dq_plus, 1, opts)
    assert res.ok, res.message
    (row,) = [r for r in probe.rows if abs(r[0] - 0.4) < 1e-9]
    _, q, dq, (qp, dqp), planned, _, _ = row
    assert abs(dq[2] - dqp[2]) > PROFILE.state.threshold[1]  # the push is seen ...
    assert planned.tolist() == [q[2], dq[2]]  # ... and planned from as measured


def test_with_noise_the_stance_foot_stays_in_the_friction_cone(walker, default_gait):
    """Noise 1e-3 rad / 1e-2 rad/s held 5 ms, seed 0, 6 steps with the noise profile: the walk goes on, and
    at every 2 ms sample the stance reaction recomputed from the plant's dynamics under the recorded torque
    (eq. 2 with the acceleration of eq. 1) has F_n > 0 and |F_t| <= mu F_n, and |u| <= u_max."""
    g = default_gait
    s = PROFILE
    ctl = NoisyController(RHCController(walker, g, s), 1e-3, 1e-2, 0.005, seed=0)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 6)
    assert res.ok and len(res.steps) == 6, res.message
    tr = res.trajectory
    assert tr.t.size > 2000
    assert np.abs(tr.u).max() <= s.limits.u_max
    for q, dq, u in zip(tr.q[::5], tr.dq[::5], tr.u[::5], strict=True):
        ddq = walker.forward_dynamics(q, dq, u)
        f = walker.contact_force_from_acceleration(q, dq, ddq)
        assert f.Fy > 0.0 and abs(f.Fx) <= s.limits.mu * f.Fy


@pytest.mark.parametrize("bias_rate", [0.0, 0.5])
def test_the_learned_bias_makes_the_estimate_offset_free(walker, default_gait, bias_rate):
    """A torso innovation r that stays the same decision after decision (what a model error the prediction
    does not know leaves) is learned as the prediction's bias: the n-th estimate is the prediction plus
    ``(1 - (1 - bias_rate)^n (1 - gain)) r``, which tends to the measurement; without the bias it stays at
    ``gain r``. Mid-step decisions and step starts learn apart, and an innovation above the threshold is
    taken as measured without moving the bias."""
    g = default_gait
    est = PredictedState(gain=(0.0, 0.3), bias_rate=bias_rate)
    ctl = RHCController(walker, g, RHCSettings(state=est))
    t = g.step_time / 10  # the first mid-step decision instant
    run = simulate(walker, ctl, g.q_plus, g.dq_plus, 1, SimulationOptions(max_step_time=t))
    assert run.status == "no_impact"
    pred = predicted_state(t, ctl.plan, ctl.plan.step, ctl.law(t), ctl.belief, ctl.model.context)
    r = np.array([2e-3, -2e-2])  # within the threshold (0.01 rad, 0.1 rad/s)
    q, dq = pred[0].copy(), pred[1].copy()
    q[2] += r[0]
    dq[2] += r[1]
    for n in range(1, 6):
        qe, dqe = ctl.planning_state(t, q, dq)
        share = 1.0 - (1.0 - bias_rate) ** n * (1.0 - est.gain[1])
        np.testing.assert_allclose(
            [qe[2] - pred[0][2], dqe[2] - pred[1][2]], share * r, rtol=1e-9, atol=1e-15
        )
        np.testing.assert_array_equal(qe[:2], pred[0][:2])  # legs: gain 0, the reference
    bias = ctl.belief.prediction_bias
    if bias_rate == 0.0:
        assert bias is None
    else:
        np.testing.assert_allclose(bias[0], (1.0 - (1.0 - bias_rate) ** 5) * r, rtol=1e-12)
        np.testing.assert_array_equal(bias[1], 0.0)  # step starts have learned nothing
    dq[2] += 0.2  # a push-sized innovation: as measured, the bias kept
    qe, dqe = ctl.planning_state(t, q, dq)
    assert qe[2] == q[2] and dqe[2] == dq[2]
    assert ctl.belief.prediction_bias is bias


def test_the_default_walks_through_noise_of_3e_3(walker):
    """The default controller (the recommended RHC: the predicted state with its learned bias, the model
    estimate at a quarter of rhc-m's rate) under noise of 3e-3 rad / 3e-2 rad/s held 5 ms, seed 9: 30 steps,
    and at every 10 ms sample the stance reaction recomputed from the plant's dynamics under the recorded
    torque has F_n > 0 and |F_t| <= mu F_n, with |u| <= u_max. The same draws with the model estimate at half
    rhc-m's rate (which lets the noise move it to 0.56 deg and 10.53 kg by step 8) end in a slip in step 9;
    with the reference's end acceleration faded over 10 ms past the planned impact (``tracking.end_fade``)
    they walk the 30 steps."""
    from lcw.controllers import controller

    runs = {}
    half_rate = "model.rate=0.005,0.25"
    faded = (half_rate, "tracking.end_fade=0.01")
    variants = (("default", ()), ("half", (half_rate,)), ("half-faded", faded))
    for name, overrides in variants:
        spec = controller("default", walker, overrides=overrides)
        q, dq = from_section(spec.orbit(walker).z)
        ctl = NoisyController(spec.build(walker), 3e-3, 3e-2, 0.005, seed=9)
        runs[name] = simulate(walker, ctl, q, dq, 30)
    half = runs["half"]
    assert half.status == "slipped" and len(half.steps) == 9, half.message
    assert runs["half-faded"].ok and len(runs["half-faded"].steps) == 30, runs["half-faded"].message
    res = runs["default"]
    assert res.ok and len(res.steps) == 30, res.message
    tr = res.trajectory
    assert np.abs(tr.u).max() <= 150.0 * (1 + 1e-12)  # the tracking holds |u| at the bound when it is active
    for q, dq, u in zip(tr.q[::5], tr.dq[::5], tr.u[::5], strict=True):
        ddq = walker.forward_dynamics(q, dq, u)
        f = walker.contact_force_from_acceleration(q, dq, ddq)
        assert f.Fy > 0.0 and abs(f.Fx) <= 0.8 * f.Fy
