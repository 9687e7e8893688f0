"""The RHC on a ground slope unknown to it (docs/disturbance-rejection.md): the disturbance observer's shifted
first start, median filter and slope forces (lcw.rhc.DisturbanceObserver), the disturbance-aware first guess
(lcw.rhc.guesses).

The plant walks in the slope's frame (gravity tilted, lcw.model.variants.sloped_walker); the controller's
model is the flat-ground walker. Checks: with no disturbance the options leave the designed orbit alone; the
first guess's disturbance direction is the derivative of the prediction (finite differences); 1 deg downhill
the 1-step RHC with the observer settles on a new orbit with the stance foot in the friction cone, and its
estimate is the tilted gravity's torque about the stance foot computed independently from the two models'
gravity vectors; with that torque known, 2 deg downhill is walked, and the 2-step RHC learns it and settles
there; a push (a velocity jump) does not move the median-filtered estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_torso_on_target

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.analysis.poincare import to_section
from lcw.errors import ControllerError
from lcw.model.variants import sloped_walker
from lcw.rhc import (
    DisturbanceObserver,
    FreeStepEnd,
    RHCController,
    RHCSettings,
    TwoStepHorizon,
)
from lcw.rhc.constraints import ContactRows
from lcw.sim import SimulationOptions

SLOPE = {"estimators": (DisturbanceObserver(shifted_start=True),)}
TWO_STEP = {"horizon": TwoStepHorizon(), "step_end": FreeStepEnd()}


def _tilted_torque(model, plant, q: np.ndarray) -> np.ndarray:
    """a^T (G_model - G_plant)(q) at each configuration (N m): what the flat-ground model misses in the
    angular-momentum balance about the stance foot (a = (1, 1, 1); the inertial terms are the same)."""
    return np.array([(model.gravity(x) - plant.gravity(x)).sum() for x in q])


def _in_friction_cone(traj, mu: float) -> None:
    fx, fy = traj.force[:, 0], traj.force[:, 1]
    assert np.all(fy > 0.0)  # N: the stance foot is pressed on the ground
    assert np.all(np.abs(fx) <= mu * fy)


def test_without_a_disturbance_the_slope_options_leave_the_orbit_alone(walker, default_gait):
    g = default_gait
    settings = RHCSettings(estimators=(DisturbanceObserver(shifted_start=True, median=True, rate=math.inf),))
    ctl = RHCController(walker, g, settings)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert max(abs(d.disturbance) for d in ctl.decisions) < 1e-6  # N m
    assert_torso_on_target(res, g.torso_post)
    assert not any(d.failed for d in ctl.decisions)


def test_the_first_guess_disturbance_direction_is_the_derivative_of_psi_plus(walker, default_gait):
    """d psi+ / d delta on the designed orbit (used by the delta-aware first guess) against central
    differences of the prediction in delta (h = 1e-3 N m)."""
    g = default_gait
    ctl = RHCController(walker, g, RHCSettings(estimators=(DisturbanceObserver(),)))
    J = ctl.model.linearization.disturbance()
    base = ctl.model.family.build(
        0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
    )
    h = 1e-3
    plus, minus = (
        ctl.belief.predictor.predict(base, g.torso_post, sensitivity=False, include_start=True, disturbance=d)
        for d in (h, -h)
    )
    fd = (plus.torso_plus - minus.torso_plus) / (2 * h)
    assert np.allclose(J, fd, rtol=1e-5, atol=1e-8)
    assert J[1] > 0.0  # a forward torque on the torso speeds it up at the next impact


def test_one_degree_downhill_the_observer_finds_the_tilted_gravity_torque(walker, default_gait):
    g = default_gait
    slope = math.radians(1.0)
    plant = sloped_walker(slope)
    ctl = RHCController(walker, g, RHCSettings(**SLOPE))
    res = simulate(plant, ctl, g.q_plus, g.dq_plus, 6)
    assert res.ok, res.message
    tr = res.trajectory
    _in_friction_cone(tr, ctl.settings.limits.mu)
    # a new periodic orbit: the post-impact section state stops moving
    z = np.array([to_section(s.q_post, s.dq_post) for s in res.steps])
    assert np.abs(np.diff(z[-3:], axis=0)).max() <= 1e-3
    last = tr.step == tr.step.max()
    r = _tilted_torque(walker, plant, tr.q[last])
    # the independent value, and its closed form for point masses: M g sin(gamma) y_c (y_c ~ 0.97 m)
    p = walker.params
    assert r.mean() == pytest.approx(p.total_mass * p.g * math.sin(slope) * 0.97, rel=0.05)
    # the estimate is that torque, less what the legs' tracking error absorbs (~10 %, docs/estimation.md)
    est = ctl.decisions[-1].disturbance
    assert abs(est - r.mean()) <= 0.15 * abs(r.mean())
    assert abs(ctl.decisions[-1].disturbance - ctl.decisions[-11].disturbance) < 0.05  # settled (N m)


def test_with_the_slope_torque_known_two_degrees_downhill_are_walked(walker, default_gait):
    """The 1-step family holds an orbit 2 deg downhill with the designed targets
    (docs/disturbance-rejection.md); from the first decision on, with delta = the tilted gravity's torque at
    the designed post-impact posture, the controller walks onto it."""
    g = default_gait
    plant = sloped_walker(math.radians(2.0))
    known = float(_tilted_torque(walker, plant, [g.q_plus])[0])
    assert known > 10.0  # N m
    ctl = RHCController(
        walker, g, RHCSettings(estimators=(DisturbanceObserver(shifted_start=True, initial=known),))
    )
    res = simulate(plant, ctl, g.q_plus, g.dq_plus, 4)
    assert res.ok, res.message
    _in_friction_cone(res.trajectory, ctl.settings.limits.mu)
    first = [d for d in ctl.decisions if d.index == 0]
    assert all(d.predicted_error < 1e-2 for d in first[1:])  # each step's first plan reaches S1^f


def test_two_degrees_downhill_the_two_step_rhc_settles_with_the_observer(walker, default_gait):
    """The 2-step RHC with free step end, the observer (default rate limit) and its shifted start, started on
    the flat-ground orbit at the foot of a 2 deg downhill slope: a new periodic orbit within 7 steps, the
    stance foot in the friction cone throughout, the estimate within 15 % of the tilted gravity's torque."""
    g = default_gait
    plant = sloped_walker(math.radians(2.0))
    ctl = RHCController(walker, g, RHCSettings(**SLOPE, **TWO_STEP))
    res = simulate(plant, ctl, g.q_plus, g.dq_plus, 7)
    assert res.ok, res.message
    tr = res.trajectory
    _in_friction_cone(tr, ctl.settings.limits.mu)
    z = np.array([to_section(s.q_post, s.dq_post) for s in res.steps])
    assert np.abs(np.diff(z[-3:], axis=0)).max() <= 1e-3
    r = _tilted_torque(walker, plant, tr.q[tr.step == tr.step.max()])
    assert r.min() > 10.0  # N m
    assert abs(ctl.belief.disturbance - r.mean()) <= 0.15 * r.mean()


def test_the_median_filter_does_not_read_a_push_as_a_torque(walker, default_gait):
    """A 1.5 N s forward push on the hip at mid-step, flat ground: the observer without a rate limit reads
    the velocity jump as a torque of several N m; with the median filter the estimate stays at zero."""
    g = default_gait
    jump = Push("hip", 1.5, step=0, time=0.4 + 1e-9).jump(walker)
    opts = SimulationOptions(jumps=(jump,))
    peaks = {}
    for median in (False, True):
        settings = RHCSettings(estimators=(DisturbanceObserver(rate=math.inf, median=median),))
        ctl = RHCController(walker, g, settings)
        res = simulate(walker, ctl, g.q_plus, g.dq_plus, 2, opts)
        assert res.ok, res.message
        peaks[median] = max(abs(d.disturbance) for d in ctl.decisions)
    assert peaks[False] > 1.0  # N m
    assert peaks[True] < 0.05


def test_slope_forces_give_the_tilted_plants_tangential_reaction(walker, default_gait, rng):
    """With delta = the tilted gravity's torque at the posture, the corrected tangential force of a sample
    is the sloped plant's reaction for the same motion (Pinocchio, in the slope frame) up to the neglected
    second-order part of the tilt, M g (1 - cos gamma) = 0.2 N (the uncorrected force misses M g sin gamma =
    12 N); the normal force differs by M g (1 - cos gamma) only."""
    from types import SimpleNamespace

    slope = math.radians(2.0)
    plant = sloped_walker(slope)
    rows = ContactRows()
    weight = walker.params.total_mass * walker.params.g
    for _ in range(5):
        q = default_gait.q_plus + rng.uniform(-0.2, 0.2, 3)
        dq, ddq = rng.uniform(-2, 2, 3), rng.uniform(-10, 10, 3)
        flat = walker.contact_force_from_acceleration(q, dq, ddq)
        tilted = plant.contact_force_from_acceleration(q, dq, ddq)
        problem = SimpleNamespace(
            disturbance=float(_tilted_torque(walker, plant, [q])[0]), slope_forces=True, params=walker.params
        )
        plan = SimpleNamespace(sample_force=np.array([[flat.Fx, flat.Fy]]), sample_q=q[None])
        fx, fy = rows.forces(plan, problem)[0]
        second_order = weight * (1 - math.cos(slope))  # N
        assert abs(fx - tilted.Fx) <= second_order
        assert abs(flat.Fx - tilted.Fx) == pytest.approx(weight * math.sin(slope), rel=1e-9)
        assert fy == flat.Fy and abs(fy - tilted.Fy) == pytest.approx(second_order, rel=1e-9)


def test_the_observers_options_are_parts_of_the_observer():
    """The median filter, the shifted start and the slope forces act only with the observer: they are its
    fields, so the settings cannot ask for them without it."""
    for name in ("disturbance_median", "best_first_start", "slope_forces", "median", "shifted_start"):
        with pytest.raises(TypeError):
            RHCSettings(**{name: True})
    with pytest.raises(ControllerError, match="DisturbanceObserver.initial"):
        DisturbanceObserver(initial=20.0)


def test_a_mid_step_start_that_falls_after_a_push_is_continued_in_the_torso_state(walker, default_gait):
    """A 7 N s backward push on the torso at 0.1 s of step 1 under the default controller, every step lasting
    the orbit's t_f and the model estimate moving up to 0.005 rad and 0.25 kg per decision (at the default's
    0.0025 rad the push's trace in the estimate fades more slowly than the 10 steps of the test), and without
    the rescue (whose check re-plans within 5 ms of the push, before the decision looked at here). From the
    measured state the plan in force is predicted to fall before the impact, so
    Gauss-Newton has no gradient to follow (the decision kept the plan in force, and the walker slipped in
    step 2). The torso continuation
    plans from the state the plan predicted, moved to the measured one by quarters of the way (halved where
    a part-way state falls): the decision makes a plan that stands, and the walker is back within 1e-3 of
    the orbit."""
    from lcw.analysis.recovery import run_push
    from lcw.controllers import controller

    spec = controller(
        "default", walker, overrides=("extension=none", "model.rate=0.005,0.25", "rescue=none", "check=none")
    )
    z = spec.orbit(walker).z
    built = []

    def build(w):
        built.append(spec.build(w))
        return built[-1]

    out = run_push(walker, build, z, Push("torso", -7.0, step=1, time=0.1), steps=10, tol=1e-3)
    assert out.recovered and out.peak_torque <= 150.0 + 1e-9, (out.status, out.peak_torque)
    ctl = built[-1]
    step1 = [d for d in ctl.decisions if d.step == ctl.decisions[0].step + 1]
    after = next(d for d in step1 if d.t - step1[0].t > 0.1)
    assert math.isinf(after.initial_error)  # the warm start falls from the measured state
    assert after.iterations >= 1 and math.isfinite(after.predicted_error) and not after.failed
