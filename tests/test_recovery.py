"""lcw.analysis.recovery: walks from a controller's orbit under disturbances, and whether the walker
recovers."""

from __future__ import annotations

from lcw.analysis.disturbances import Push
from lcw.analysis.recovery import run_push
from lcw.baselines.hzd import build_hzd, initial_guess


def test_small_push_is_rejected_by_hzd(walker):
    q0, dq0 = initial_guess(walker)
    from lcw.analysis.poincare import StepMap, find_fixed_point
    from lcw.analysis.section import to_section

    orbit = find_fixed_point(StepMap(walker, lambda: build_hzd(walker)), to_section(q0, dq0), tol=1e-6)
    out = run_push(walker, build_hzd, orbit.z, Push("hip", -3.0, step=0, time=0.4), steps=6, tol=1e-2)
    assert out.recovered, out.message
    assert out.extra["ground_impulse_Ns"][0] < 0.0  # the ground holds the foot against the push
    assert 1 <= out.steps_to_recover <= 6
