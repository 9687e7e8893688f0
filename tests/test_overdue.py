"""lcw.rhc.supervisors.overdue: a step that outlasts its plan held by its posture. The held path against its
definition, its law's compiled form against its Python form, the settings' ranges, nothing changed on the
orbit, and a blind step down that the default without it does not walk; every walk on the full simulator
(every step physical: the simulator stops a walk at a slip, a lift-off or a trailing foot that does not lift
off)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw.controllers import DEFAULT_CONTROLLER, controller, rhc_controller
from lcw.errors import ControllerError
from lcw.kernels.laws import closed_loop
from lcw.model.ground import step_edges
from lcw.model.point_mass import point_mass_model
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.rhc import OverdueStep, RHCSettings
from lcw.sim import SimulationOptions, simulate


def test_the_held_path_holds_the_torso_and_retracts_the_swing_leg(rng):
    q = np.array([0.35, -0.41, 0.62])
    for retraction in (0.0, 1.0, 2.5):
        path = OrbitPath.held(q, retraction)
        y, dy, H, curvature = path.outputs(q, np.array([1.3, -0.9, 1.1]))
        np.testing.assert_allclose(y, 0.0, atol=1e-15)  # on the path where it starts
        np.testing.assert_allclose(curvature, 0.0)  # straight lines in q1
        # dy: the torso's rate, and the swing leg's rate less retraction times the stance leg's
        np.testing.assert_allclose(dy, [1.1, -0.9 - retraction * 1.3], atol=1e-14)
        a = 0.35 + rng.uniform(0.0, 0.3)
        on = np.array([a, -0.41 + retraction * (a - 0.35), 0.62])  # the swing leg turned back, torso held
        np.testing.assert_allclose(path.outputs(on, np.zeros(3))[0], 0.0, atol=1e-14)


def test_the_held_path_s_compiled_law_is_its_torque(walker, rng):
    """The compiled path law on a held path (straight lines in q1) against PathLaw.torque, with the RHC's
    contact limits, near the end of a step."""
    from lcw.planning import Tracker, TrackingLimits, TrackingSettings

    plant = point_mass_model(walker)[0].args
    contact = Tracker(walker, TrackingSettings(limits=TrackingLimits()))
    for _ in range(20):
        q = np.array([0.39, -0.39, 0.59]) + rng.normal(0.0, 0.03, 3)
        dq = np.array([1.4, -0.98, 1.07]) + rng.normal(0.0, 0.3, 3)
        law = PathLaw(walker, OrbitPath.held(q, 1.0), 15.0, 150.0, contact)
        C, L = law.kernel_args()
        x = np.concatenate([q + rng.normal(0.0, 0.01, 3), dq])
        u = law.torque(0.0, x[:3], x[3:])
        _, u_c, _ = closed_loop(plant, C, L, 0.0, x)
        np.testing.assert_allclose(u_c, u, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize(
    ("field", "value"),
    [("delay", 0.0), ("delay", 0.06), ("retraction", -0.5), ("retraction", math.nan), ("frequency", 0.0)],
)
def test_bad_settings_name_their_field(field, value):
    with pytest.raises(ControllerError, match=f"OverdueStep.{field}"):
        OverdueStep(**{field: value})


def _overdue(settings: RHCSettings, **fields) -> RHCSettings:
    """``settings`` with its OverdueStep replaced by one of ``fields``, or removed (``remove=True``)."""
    parts = tuple(p for p in settings.supervisors if not isinstance(p, OverdueStep))
    extra = () if fields.get("remove") else (OverdueStep(**fields),)
    return dataclasses.replace(settings, supervisors=parts + extra)


def _walk(walker, settings, steps, ground=None):
    spec = rhc_controller(settings, walker)
    rhc = spec.build(walker)
    g = spec.gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += 0.03
    dq0[2] += 0.2
    opts = SimulationOptions(mu=settings.limits.mu) if ground is None else SimulationOptions(ground=ground)
    return simulate(walker, rhc, q0, dq0, steps, opts), rhc


def test_on_the_orbit_nothing_changes(walker):
    """The default's touchdowns come at their planned impact to within microseconds: with the posture held
    past it (the default's 8 ms, or 2 ms) the walk is the same to the bit as without, and it never acts."""
    default = controller(DEFAULT_CONTROLLER, walker).settings
    assert any(isinstance(p, OverdueStep) and p.delay == 0.008 for p in default.supervisors)
    a, _ = _walk(walker, _overdue(default, remove=True), 4)
    for settings in (default, _overdue(default, delay=0.002)):
        b, rhc = _walk(walker, settings, 4)
        assert a.ok and b.ok and not rhc.log.overdue and not rhc.log.rescues
        np.testing.assert_array_equal(a.trajectory.q, b.trajectory.q)
        np.testing.assert_array_equal(a.trajectory.u, b.trajectory.u)


@pytest.mark.parametrize(("drop", "delay"), [(0.02, 0.008), (0.03, 0.002)])
def test_a_blind_step_down_lands_with_the_posture_held(walker, drop, delay):
    """A step down in the second step, unknown to the controller: without the part, the swing foot past the
    planned impact follows its plan's extrapolation and lands late with the torso pitched on, and the
    trailing foot cannot lift off after the impact; with the posture held ``delay`` s past the planned
    impact (torso angle, swing leg turning back at the stance leg's rate) it lands sooner and walks on,
    every step physical within the plans' 150 N m, integrated compiled. 2 cm with the default's 8 ms, 3 cm
    with 2 ms."""
    default = controller(DEFAULT_CONTROLLER, walker).settings
    ground = step_edges([(1.84, -drop)])
    plain, _ = _walk(walker, _overdue(default, remove=True), 8, ground)
    assert plain.status == "no_liftoff" and len(plain.steps) == 3, plain.message
    held, rhc = _walk(walker, _overdue(default, delay=delay), 8, ground)
    assert held.ok and len(held.steps) == 8, held.message
    assert held.steps[2].step_height == pytest.approx(-drop)
    (t,) = rhc.log.overdue  # once, in the step down, delay s past its planned impact
    assert t == pytest.approx(held.steps[2].t_start + 0.8 + delay, abs=1e-9)
    assert held.steps[2].duration < plain.steps[2].duration  # the swing foot came down sooner
    assert max(float(np.max(s.max_abs_torque)) for s in held.steps) <= 150.0 * (1 + 1e-12)
    assert held.stats["scipy_segments"] == 0


def test_the_walk_reports_the_step_held(walker):
    from lcw.analysis.disturbances import Disturbances
    from lcw.walks import WalkOptions, run_walk

    spec = controller(DEFAULT_CONTROLLER, walker)
    ground = step_edges([(1.84, -0.02)])
    report = run_walk(spec, walker, WalkOptions(steps=5, disturbances=Disturbances(ground=ground)))
    assert report.result.ok, report.result.message
    (held,) = report.overdue()
    assert held["step"] == 2 and not report.rescues()
    assert "overdue: step 2 outlasted its plan" in report.summary()
