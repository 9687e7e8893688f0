"""The adaptive torso mass of the RHC (lcw.rhc.estimation.torso_mass, docs/estimation.md): the torso mass
MT the predictions use is estimated from the measured torso between decisions.

Checks: on the nominal model the estimate stays at the true 10 kg and the orbit is untouched; with the
controller's model at 8 kg or 12 kg against the true 10 kg plant the estimate moves to the plant's torso
mass (an independent number: the plant's URDF), and with the tracking on the estimated model too
(``TorsoMassEstimator.adapt_tracking``) the x1.2 walk converges to the periodic orbit of the controller's
gait; the law ``torque()`` evaluates is the compiled law (both integrators give the same walk); the estimate
needs the compiled prediction backend."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_torso_on_target

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.errors import ControllerError
from lcw.gait import design_gait
from lcw.model.variants import walker_with
from lcw.planning.prediction import PredictorSettings
from lcw.rhc import FreeStepEnd, RHCController, RHCSettings, TorsoMassEstimator, TwoStepHorizon
from lcw.sim import SimulationOptions

TWO_STEP = {"horizon": TwoStepHorizon(), "step_end": FreeStepEnd()}


@pytest.fixture(scope="module")
def wrong_models(walker, tmp_path_factory):
    """{factor: (controller model walker with MT x factor, its designed gait)}."""
    d = tmp_path_factory.mktemp("adaptive")
    out = {}
    for f in (0.8, 1.2):
        m = walker_with(walker.params.replace(MT=walker.params.MT * f), str(d))
        out[f] = (m, design_gait(m))
    return out


@pytest.mark.parametrize("two_step", [False, True])
@pytest.mark.parametrize("adapt_tracking", [False, True])
def test_on_the_nominal_model_the_estimate_stays_at_the_true_mass(
    walker, default_gait, two_step, adapt_tracking
):
    g = default_gait
    settings = RHCSettings(
        estimators=(TorsoMassEstimator(adapt_tracking=adapt_tracking),), **(TWO_STEP if two_step else {})
    )
    ctl = RHCController(walker, g, settings)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert len(ctl.decisions) >= 30
    # measured: 1.9e-9 kg
    assert max(abs(d.torso_mass - walker.params.MT) for d in ctl.decisions) < 1e-6
    assert_torso_on_target(res, g.torso_post)


@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_the_estimate_moves_to_the_plants_torso_mass(walker, default_gait, wrong_models, factor):
    """Model MT = 8 or 12 kg, plant 10 kg, from the plant's orbit (1-step RHC, defaults: <= 0.5 kg per
    decision, memory 0.9): every estimate lies between the model's mass and the plant's (overshoot
    < 0.1 kg; measured 0.06 kg at x1.2, none at x0.8), and by the last decision of step 0 at least 70 %
    of the error is gone (measured: 9.548 kg at x0.8, where the walk slips late in step 0 as the plain
    RHC does (docs/estimation.md); 10.182 kg at x1.2, then within 0.19 kg of 10 kg in steps 1-2)."""
    model, gait = wrong_models[factor]
    true, m0 = walker.params.MT, model.params.MT
    ctl = RHCController(model, gait, RHCSettings(estimators=(TorsoMassEstimator(),)))
    simulate(walker, ctl, default_gait.q_plus, default_gait.dq_plus, 3)
    m = np.array([d.torso_mass for d in ctl.decisions])
    assert len(m) >= 10 and m[0] == pytest.approx(m0)
    assert np.all((m >= min(m0, true) - 0.1) & (m <= max(m0, true) + 0.1))
    assert abs(m[9] - true) <= 0.3 * abs(m0 - true)
    if factor > 1:  # it walks on: steps 1-2
        assert np.all(np.abs(m[10:] - true) < 0.2)


def test_with_adapted_tracking_the_heavy_model_converges_to_its_gaits_orbit(
    walker, default_gait, wrong_models
):
    """Model MT = 12 kg, plant 10 kg, ``adapt_tracking``: the walk converges to the periodic orbit of the
    controller's gait (its S1^f after every impact), geometrically (measured: 3.4e-1 after step 0,
    2.4e-6 after step 9, 5.9e-7 after step 11 (rad, rad/s)); the plain and the observer RHC slip in
    step 0-1 (docs/estimation.md). The estimate ends within 0.05 kg of 10 kg (measured 2.6e-6 kg)."""
    model, gait = wrong_models[1.2]
    settings = RHCSettings(estimators=(TorsoMassEstimator(adapt_tracking=True),))
    ctl = RHCController(model, gait, settings)
    res = simulate(walker, ctl, default_gait.q_plus, default_gait.dq_plus, 12)
    assert res.ok, res.message
    err = np.array([np.hypot(*(np.array([s.q_post[2], s.dq_post[2]]) - gait.torso_post)) for s in res.steps])
    assert err[0] > 0.1  # it starts far from that orbit
    assert np.all(err[9:] < 1e-5)
    assert np.all(np.diff(err[3:]) < 0)
    assert abs(ctl.decisions[-1].torso_mass - walker.params.MT) < 0.05


def test_adapted_tracking_is_the_same_law_on_both_integrators(walker, default_gait, wrong_models):
    """torque() (the SciPy integrator) evaluates the same law as its compiled form (the compiled
    integrator)."""
    model, gait = wrong_models[1.2]
    posts = []
    for integrator in ("compiled", "scipy"):
        ctl = RHCController(model, gait, RHCSettings(estimators=(TorsoMassEstimator(adapt_tracking=True),)))
        res = simulate(
            walker,
            ctl,
            default_gait.q_plus,
            default_gait.dq_plus,
            2,
            SimulationOptions(integrator=integrator),
        )
        assert res.ok, res.message
        posts.append(np.array([np.concatenate([s.q_post, s.dq_post]) for s in res.steps]))
    assert np.max(np.abs(posts[0] - posts[1])) < 1e-6


@pytest.mark.parametrize(("point", "impulse"), [("hip", 3.5), ("torso", -1.75)])
def test_a_push_is_not_read_as_a_mass_error(walker, default_gait, point, impulse):
    """Nominal model, a mid-step push (N s): the velocity jump is a huge one-interval 'mass error' (+24 kg
    for the hip push), which the gate (5 kg) rejects: the estimate stays at the true 10 kg (measured
    2e-7 kg) and the walk returns to the orbit as the plain RHC does (the largest pushes the plain RHC
    recovers from, docs/estimation.md). Without the gate the estimate moves by more than 0.2 kg (measured
    0.39 / 0.23 kg; the hip push then slips)."""
    g = default_gait
    push = Push(point, impulse, step=0, time=0.4 + 9e-14)
    opts = SimulationOptions(jumps=(push.jump(walker),))
    moved = []
    for gate in (5.0, math.inf):
        ctl = RHCController(walker, g, RHCSettings(estimators=(TorsoMassEstimator(gate=gate),)))
        res = simulate(walker, ctl, g.q_plus, g.dq_plus, 5, opts)
        moved.append(max(abs(d.torso_mass - walker.params.MT) for d in ctl.decisions))
        if gate == 5.0:
            assert res.ok, res.message
            last = res.steps[-1]
            assert np.hypot(last.q_post[2] - g.torso_post[0], last.dq_post[2] - g.torso_post[1]) < 1e-5
    assert moved[0] < 1e-5 and moved[1] > 0.2


def test_the_option_needs_the_compiled_backend(walker, default_gait):
    settings = RHCSettings(
        estimators=(TorsoMassEstimator(),), prediction=PredictorSettings(max_step=0.01, backend="pinocchio")
    )
    with pytest.raises(ControllerError, match="compiled"):
        RHCController(walker, default_gait, settings)
    with pytest.raises(TypeError):  # the adapted tracking is a part of the estimate
        RHCSettings(adapt_tracking=True)
    for name, bad in (
        ("bounds", (1.2, 2.0)),
        ("bounds", (0.0, 2.0)),
        ("rate", 0.0),
        ("gain", 1.5),
        ("fd_step", 0.0),
        ("memory", 1.0),
        ("gate", 0.0),
    ):
        with pytest.raises(ControllerError, match=f"TorsoMassEstimator.{name}"):
            TorsoMassEstimator(**{name: bad})
