"""The lift-off rows of the decision problem (:class:`lcw.rhc.LiftOffRows`, lcw.rhc.constraints).

Checks: range checks, and the part in a settings file and under ``--set``; the window of decisions it holds
at; the row's linearization in P
against central differences of the full nonlinear map (the horizon's prediction to the planned pre-impact
state, then Pinocchio's impact map of eq. (7) with the relabeling (8)-(10)); the velocity it constrains
against the simulator's own lift-off check on a walk (the trailing foot's velocity the simulator records
just after the impact, on the controller's own model); and a plant whose impact the rows change: with the
plant's torso at 12.5 kg (the model's 10 kg) the default without the rows does not lift its trailing foot
off at the first impact, the default (with them) does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Disturbances
from lcw.config import with_overrides
from lcw.controllers import load_settings, rhc_controller, write_settings
from lcw.errors import ControllerError
from lcw.model.point_mass import COMPILED_TOLERANCE
from lcw.rhc import (
    ContactRows,
    FreeStepEnd,
    GuardRows,
    LiftOffRows,
    RHCController,
    RHCSettings,
    TorqueRows,
)
from lcw.rhc.constraints import MAX_LIFT_OFF_MARGIN
from lcw.walks import WalkOptions, run_walk

ROWS = (TorqueRows(), ContactRows(), GuardRows(), LiftOffRows(margin=0.05))


def test_the_margin_is_range_checked():
    for bad in (-0.01, math.nan, math.inf, MAX_LIFT_OFF_MARGIN, True, "0.1"):
        with pytest.raises(ControllerError, match="LiftOffRows.margin"):
            LiftOffRows(margin=bad)  # type: ignore[arg-type]
    assert LiftOffRows(margin=0.0).margin == 0.0
    for bad in (0.0, -1.0, math.nan, True):
        with pytest.raises(ControllerError, match="LiftOffRows.window"):
            LiftOffRows(window=bad)  # type: ignore[arg-type]


def test_the_rows_are_a_part_of_settings_files_and_overrides(tmp_path):
    settings = RHCSettings(constraints=ROWS)
    back = load_settings(write_settings(settings, tmp_path / "lift.toml")).settings
    assert back == settings
    moved = with_overrides(settings, ["lift_off.margin=0.08"])
    assert moved.part("lift_off") == LiftOffRows(margin=0.08)
    with pytest.raises(ControllerError, match="LiftOffRows.margin"):
        with_overrides(settings, ["lift_off.margin=-1"])


def _first_problem(walker, gait, settings, torso_offset):
    """The decision problem of the first decision of a step from the orbit's post-impact state with the torso
    ``torso_offset`` (rad, rad/s) off."""
    c = RHCController(walker, gait, settings)
    problems = []
    c.on_decision.append(lambda problem, P: problems.append(problem))
    c.start_step(0.0, gait.q_plus + [0.0, 0.0, torso_offset[0]], gait.dq_plus + [0.0, 0.0, torso_offset[1]])
    return problems[0]


def test_the_row_is_the_derivative_of_the_impact_of_the_prediction(walker, default_gait):
    """D of the row = central differences in P of v_y+ of Pinocchio's impact map at the predicted pre-impact
    state, at a plan with bumps and a moved step end; its value is the impact's."""
    settings = RHCSettings(step_end=FreeStepEnd(weight=0.3), constraints=ROWS)
    problem = _first_problem(walker, default_gait, settings, (0.03, 0.2))
    n = problem.horizon.dimension
    P = np.linspace(-0.02, 0.03, n)
    plan = problem.predict(P)
    [(D, value, lower, upper)] = LiftOffRows(margin=0.05).rows(plan, P, problem)
    assert (lower, upper) == (0.05, math.inf)

    def v_y(P: np.ndarray) -> float:
        one = problem.predict(P).steps[0]
        return float(walker.impact(one.q_minus, one.dq_minus).trailing_foot_velocity[1])

    assert value[0] == pytest.approx(v_y(P), abs=COMPILED_TOLERANCE)  # the compiled impact is Pinocchio's
    h = 1e-6
    fd = np.array([(v_y(P + h * e) - v_y(P - h * e)) / (2 * h) for e in np.eye(n)])
    assert np.abs(fd).max() > 0.1  # the step end moves the lift-off: a real test of the derivative
    np.testing.assert_allclose(D[0], fd, rtol=1e-5, atol=1e-6)


def test_the_row_holds_within_its_window_only(walker, default_gait):
    """At a step's first decision the planned impact is the step time ahead: a shorter window leaves the
    plan without the row, a longer one has it."""
    problem = _first_problem(walker, default_gait, RHCSettings(constraints=ROWS), (0.03, 0.2))
    P = np.zeros(problem.horizon.dimension)
    plan = problem.predict(P)
    eta = plan.references[0].eta
    assert eta == pytest.approx(default_gait.step_time)
    assert LiftOffRows(window=0.9 * eta).rows(plan, P, problem) == []
    assert len(LiftOffRows(window=1.1 * eta).rows(plan, P, problem)) == 1


def test_the_constrained_velocity_is_the_simulators(walker, default_gait):
    """On the controller's own model the lift-off the last plan of a step predicts is the trailing foot's
    velocity the simulator records after the impact (the plan tracks within the tracking's error)."""
    settings = RHCSettings(constraints=ROWS)
    c = RHCController(walker, default_gait, settings)
    problems = []
    c.on_decision.append(lambda problem, P: problems.append(problem))
    g = default_gait
    res = simulate(walker, c, g.q_plus + [0.0, 0.0, 0.03], g.dq_plus + [0.0, 0.0, 0.2], 1)
    assert res.status == "walking" and len(problems) == len(c.decisions)
    k = max(i for i, d in enumerate(c.decisions) if d.step == 0)  # the last decision of the step
    plan = problems[k].predict(c.decisions[k].p)
    predicted, _ = LiftOffRows.lift_off(plan.steps[0], walker.params.r)
    actual = float(res.impacts[0].trailing_foot_velocity[1])
    assert actual > 0.05
    assert predicted == pytest.approx(actual, abs=1e-7)  # the RK4 prediction agrees with the simulator


def test_the_rows_lift_the_trailing_foot_of_a_heavier_plant(walker):
    """The default on a plant with a 12.5 kg torso (its model's is 10 kg), from the orbit: without the rows
    its first impact does not lift the trailing foot off; with them (0.05 m/s at the last three decisions)
    it does."""
    options = WalkOptions(
        steps=1, torso_offset=0.0, torso_rate=0.0, disturbances=Disturbances(plant_torso_mass=12.5)
    )
    default = RHCSettings.recommended()
    assert default.part("lift_off") == LiftOffRows(margin=0.05, window=0.25)
    without = with_overrides(default, ["lift_off=none"])
    before = run_walk(rhc_controller(without, walker), walker, options)
    after = run_walk(rhc_controller(default, walker), walker, options)
    assert before.result.status == "no_liftoff"
    assert before.result.impacts[0].trailing_foot_velocity[1] <= 0.0
    assert after.result.status == "walking"
    assert after.result.impacts[0].trailing_foot_velocity[1] > 0.0
