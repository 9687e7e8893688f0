"""The joint estimate of the ground slope and the torso mass (lcw.rhc.estimation.model) and the orbit the RHC
then aims at (lcw.rhc.retarget).

Checks against the truth of the plant, which the controller does not know: on a slope, and with the plant's
torso mass off the controller's model, the estimate moves to the plant's slope and torso mass (numbers of the
plant's URDF and gravity, independent of the estimator); on the nominal model it stays put; a push is gated
out; the believed model's predictor is the one of the plant's own walker; the settings are range-checked."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.controllers import load_settings
from lcw.errors import ControllerError
from lcw.model.variants import sloped_walker, walker_with
from lcw.planning.prediction import PredictorSettings, make_predictor
from lcw.planning.reference import ReferenceFamily
from lcw.rhc import BeliefOrbit, ModelEstimator, ReferenceLegs, RHCController, RHCSettings
from lcw.rhc.estimation import believed_predictor
from lcw.sim import SimulationOptions

ESTIMATE = RHCSettings(estimators=(ModelEstimator(),), target=BeliefOrbit())
MODEL_BELIEF = load_settings(
    "rhc-m"
).settings  # the free step end and the tracking limits keep the first steps physical


def _walk(plant, walker, gait, steps, settings=ESTIMATE, options=None):
    ctl = RHCController(walker, gait, settings)
    res = simulate(plant, ctl, gait.q_plus, gait.dq_plus, steps, options)
    return ctl, res


def test_on_the_nominal_model_the_estimate_stays_at_the_model(walker, default_gait):
    ctl, res = _walk(walker, walker, default_gait, 2)
    assert res.ok, res.message
    assert max(abs(d.slope) for d in ctl.decisions) < 1e-8  # rad; measured ~1e-12
    assert max(abs(d.torso_mass - walker.params.MT) for d in ctl.decisions) < 1e-6  # kg
    assert ctl.state.orbit.failures == 0
    np.testing.assert_array_equal(
        ctl.state.orbit.target, default_gait.torso_post
    )  # the designed orbit is kept


@pytest.mark.parametrize("degrees", [2.0, -2.0])
def test_on_a_slope_the_estimate_finds_the_slope(walker, default_gait, degrees):
    slope = math.radians(degrees)
    ctl, res = _walk(sloped_walker(slope), walker, default_gait, 4, MODEL_BELIEF)
    assert res.ok, res.message
    last = ctl.decisions[-1]
    assert last.slope == pytest.approx(slope, abs=math.radians(0.05))
    assert last.torso_mass == pytest.approx(walker.params.MT, abs=0.05)


@pytest.mark.parametrize("mass", [8.0, 12.0])
def test_with_another_torso_mass_the_estimate_finds_it(walker, default_gait, tmp_path, mass):
    plant = walker_with(walker.params.replace(MT=mass), str(tmp_path))
    ctl, res = _walk(
        plant, walker, default_gait, 6, MODEL_BELIEF
    )  # measured: 12 kg within 0.03 kg after 6 steps
    assert res.ok, res.message
    last = ctl.decisions[-1]
    assert last.torso_mass == pytest.approx(mass, abs=0.05)
    assert abs(last.slope) < math.radians(0.05)


def test_a_push_is_not_read_as_a_model_error(walker, default_gait):
    # A 3 N s hip push mid-step is a velocity jump: the interval containing it asks for a model error far
    # beyond the gate and is skipped; the other intervals see the plant as it is.
    jumps = (Push("hip", 3.0, step=0, time=0.41).jump(walker),)
    ctl, res = _walk(walker, walker, default_gait, 2, options=SimulationOptions(jumps=jumps))
    assert res.ok, res.message
    assert max(abs(d.slope) for d in ctl.decisions) < math.radians(0.2)
    assert max(abs(d.torso_mass - walker.params.MT) for d in ctl.decisions) < 0.2


def test_the_believed_model_predicts_like_the_plant_s_own_walker(walker, default_gait, tmp_path):
    """The predictor on the believed (slope, MT) is the compiled prediction on the point-mass model of a
    walker built with that slope and torso mass (its URDF and Pinocchio check)."""
    slope, mass = 0.04, 11.5
    plant = sloped_walker(slope, walker_with(walker.params.replace(MT=mass), str(tmp_path)).urdf_path)
    own = make_predictor(plant, PredictorSettings())
    ctl = RHCController(walker, default_gait, ESTIMATE)
    believed = believed_predictor(ctl.model.context, slope, mass)
    g = default_gait
    ref = ReferenceFamily().build(
        0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
    )
    a = own.predict(ref, g.torso_post)
    b = believed.predict(ref, g.torso_post)
    np.testing.assert_allclose(b.torso_minus, a.torso_minus, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.sample_force, a.sample_force, rtol=0, atol=1e-9)


def test_a_small_push_is_not_confirmed(walker, default_gait):
    # 0.5 N s on the torso early in step 1: small enough to pass the gate, the interval containing it is the
    # only one with a large residual, and the next interval does not confirm it; unconfirmed, the same push
    # moves the belief away from the plant's true model (its torso mass is the model's).
    jumps = (Push("torso", 0.5, step=1, time=0.1).jump(walker),)
    moved = {}
    for confirm in ((3.0, 1e-4), None):
        settings = dataclasses.replace(MODEL_BELIEF, estimators=(ModelEstimator(confirm=confirm),))
        ctl, res = _walk(walker, walker, default_gait, 3, settings, SimulationOptions(jumps=jumps))
        moved[confirm] = max(abs(d.torso_mass - walker.params.MT) for d in ctl.decisions)
        if confirm is not None:
            assert res.ok, res.message
    assert moved[(3.0, 1e-4)] < 1e-3 and moved[None] > 0.1  # kg; measured 2e-7 and 0.31


def test_an_interval_begun_with_the_legs_off_the_reference_is_not_used(walker, default_gait):
    # The recommended RHC planning from the reference's legs when the measured legs are near it
    # (ReferenceLegs; the default's own PredictedState does the same for the legs, and blends the torso), its
    # estimate moving up to 0.005 rad and 0.25 kg per decision (the default's 0.0025 rad would cap what an
    # unguarded push can do). A 1.5 N s backward torso push at 0.4 s of step 1 moves the legs by 0.07 rad/s,
    # within that: over the next interval the tracker pulls them back and the torso's reaction confirms the
    # push's interval, unless the legs gate drops both.
    jumps = (Push("torso", -1.5, step=1, time=0.4).jump(walker),)
    base = RHCSettings.recommended()
    model = base.part("model")  # (the default's other estimator, of the impact, learns nothing here)
    model = dataclasses.replace(model, rate=(0.005, 0.25))
    moved = {}
    for gate in ((0.003, 0.03), None):
        estimate = dataclasses.replace(model, legs_gate=gate)
        settings = dataclasses.replace(base, state=ReferenceLegs(), estimators=(estimate,))
        ctl, res = _walk(walker, walker, default_gait, 3, settings, SimulationOptions(jumps=jumps))
        assert res.ok, res.message
        moved[gate] = max(abs(d.slope) for d in ctl.decisions)
    assert moved[(0.003, 0.03)] < 1e-6 and moved[None] > math.radians(
        0.2
    )  # rad; measured 1.3e-10 and 0.38 deg


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("confirm", (0.5, 1e-4)),
        ("confirm", (3.0, 0.0)),
        ("slope_bound", 0.0),
        ("slope_bound", 1.0),
        ("mass_bounds", (1.2, 2.0)),
        ("rate", (0.0, 1.0)),
        ("memory", 1.0),
        ("prior", (0.1,)),
        ("gate", (math.inf, 1.0)),
        ("fd_steps", (1e-4, -1.0)),
        ("legs_gate", (0.0, 0.03)),
        ("legs_gate", (0.003,)),
    ],
)
def test_model_estimator_settings_are_checked(field, value):
    with pytest.raises(ControllerError, match=f"ModelEstimator.{field}"):
        ModelEstimator(**{field: value})


def test_the_model_estimate_excludes_the_torso_mass_estimate_and_retargeting_needs_it():
    from lcw.rhc import DisturbanceObserver, TorsoMassEstimator

    with pytest.raises(ControllerError, match="two estimators move the belief's torso_mass"):
        RHCSettings(estimators=(ModelEstimator(), TorsoMassEstimator()))
    with pytest.raises(ControllerError, match="needs an estimator of the slope or the torso mass"):
        RHCSettings(target=BeliefOrbit())
    with pytest.raises(ControllerError, match="needs an estimator of the slope or the torso mass"):
        RHCSettings(estimators=(DisturbanceObserver(),), target=BeliefOrbit())
    RHCSettings(estimators=(TorsoMassEstimator(), DisturbanceObserver()), target=BeliefOrbit())  # allowed


def test_the_interval_s_evidence_equals_three_plain_predictions(walker, default_gait):
    """The estimate's fast path (the three interval predictions in one compiled call, the plan's own predictor
    on the believed model) against its plain reference: one ``torso_at`` per model of :meth:`predictor_for`,
    the forward differences and weighted sums of the module doc; the same numbers exactly. The belief's
    predictor is kept when the belief does not move, and is the believed model's when it does."""
    ctl, res = _walk(sloped_walker(math.radians(2.0)), walker, default_gait, 1, MODEL_BELIEF)
    assert res.ok, res.message
    (est,), ctx, plan = MODEL_BELIEF.estimators, ctl.model.context, ctl.plan
    assert plan.belief.slope != 0.0  # the believed model is not the controller's
    t = plan.t + 0.5 * (plan.reference.t_end - plan.t)
    d = plan.belief.disturbance
    torso = plan.belief.predictor.torso_at(plan.reference, plan.torso, plan.t, t, d)[0] + np.array(
        [1e-3, 1e-2]
    )
    out = est.update(ctl.belief, plan=plan, step=plan.step, t=t, torso=torso, first=False, context=ctx)
    s, m = plan.belief.slope, plan.belief.torso_mass
    h = est.fd_steps
    x = [
        believed_predictor(ctx, *theta).torso_at(plan.reference, plan.torso, plan.t, t, d)[0]
        for theta in ((s, m), (s + h[0], m), (s, m + h[1]))
    ]
    J = np.column_stack([(x[1] - x[0]) / h[0], (x[2] - x[0]) / h[1]])
    w = ctx.weights
    r = x[0] - torso
    for got, want in zip(
        out.pending[:3], (J.T @ (w[:, None] * J), J.T @ (w * r), float(np.sqrt(r @ (w * r)))), strict=True
    ):
        np.testing.assert_array_equal(got, want)
    assert out.predictor.model.same(ModelEstimator.model_for(ctx, out.slope, out.torso_mass))
    kept = est.update(
        ctl.belief, plan=plan, step=plan.step, t=t, torso=torso, first=True, context=ctx
    )  # kept
    assert kept.predictor is ctl.belief.predictor
