"""The decision's Gauss-Newton (lcw.rhc.solver): its settings, and the violated rows softened by an exact
penalty (:attr:`lcw.rhc.GaussNewtonSettings.soft_rows`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.config import with_overrides
from lcw.errors import ControllerError
from lcw.rhc import RHCController, RHCSettings, SoftRows
from lcw.rhc.solver import GaussNewtonSettings


def test_bad_solver_settings_are_rejected():
    for kwargs in ({"iterations": 0}, {"tolerance": 0.0}, {"soft_rows": 1e3}, {"qp_eps_abs": -1.0}):
        with pytest.raises(ControllerError, match=f"GaussNewtonSettings.{next(iter(kwargs))}"):
            GaussNewtonSettings(**kwargs)


def _soft_settings(violated):
    """The recommended RHC with the violated rows ``violated``, every step lasting the orbit's t_f
    (no step extension) and no rescue (its check re-plans at once after a push, with which the relaxed rows
    recover the push below too)."""
    settings = RHCSettings.recommended()
    settings = with_overrides(settings, ["extension=none", "rescue=none", "check=none"])
    return replace(settings, solver=replace(settings.solver, soft_rows=violated))


def test_soft_violated_rows_change_nothing_where_no_row_is_violated(walker, default_gait):
    """Softened violated rows (:attr:`lcw.rhc.GaussNewtonSettings.soft_rows`) act only on a Gauss-Newton step
    from a plan that violates a sample row: a walk from a small torso error, whose plans violate none, makes
    the same decisions bit for bit with and without them."""
    runs = []
    for violated in (None, SoftRows(linear=1e3)):
        ctl = RHCController(walker, default_gait, _soft_settings(violated))
        q, dq = default_gait.q_plus.copy(), default_gait.dq_plus.copy()
        q[2] += 0.005
        dq[2] += 0.03
        res = simulate(walker, ctl, q, dq, 3)
        assert res.ok, res.message
        runs.append(ctl.decisions)
    plain, soft = runs
    assert len(plain) == len(soft)
    for a, b in zip(plain, soft, strict=True):
        assert np.array_equal(a.p, b.p) and a.predicted_error == b.predicted_error


def test_soft_violated_rows_recover_a_push_the_relaxed_rows_cannot(walker):
    """A 16 N s backward push on the hip at 0.4 s of step 1, every step lasting the orbit's t_f, without the
    rescue's check (with the step extension or the check the relaxed rows recover it too). With violated rows
    relaxed to "no worse than now", every Gauss-Newton step after the push keeps the torque rows the plan in
    force already breaks, the decisions find no physical plan and the walker slips; with the rows kept at
    their bounds as soft rows of an exact penalty, the steps trade the violation away and the walker is back
    on its orbit within 1e-3, every step physical and within 150 N m."""
    from lcw.analysis.recovery import run_push
    from lcw.controllers import controller

    spec = controller("default", walker)
    z = spec.orbit(walker).z
    outcomes = []
    for violated in (None, SoftRows(linear=1e3)):
        settings = _soft_settings(violated)
        build = lambda w, s=settings: RHCController(w, spec.gait, s)  # noqa: E731
        outcomes.append(run_push(walker, build, z, Push("hip", -16.0, step=1, time=0.4), steps=8, tol=1e-3))
    relaxed, soft = outcomes
    assert not relaxed.recovered and relaxed.status != "walking"
    assert soft.recovered and soft.status == "walking"
    assert soft.peak_torque <= 150.0 + 1e-9
