"""lcw.studies.disturbance_suite: the suite's cases, run as a sweep, give the outcomes of the same runs of
lcw.analysis.recovery called one by one."""

from __future__ import annotations

import math

from lcw.analysis import recovery
from lcw.studies.disturbance_suite import SuiteSettings, markdown_tables, run_suite


def test_suite_through_the_sweep_is_the_direct_runs(walker, hzd_spec, hzd_orbit):
    s = SuiteSettings(
        steps=1,
        resolution=2.0,
        max_push=4.0,
        points=("hip",),
        directions=("forward",),
        limited=False,
        slope_deg=(2.0,),
    )
    lines: list[str] = []
    orbit, res = run_suite(walker, hzd_spec, ("push", "slope"), s, lines.append)
    assert orbit is hzd_orbit
    z = orbit.z
    mag, best, fail = recovery.largest_push(
        walker,
        hzd_spec.build,
        z,
        "hip",
        1.0,
        step=0,
        time=0.5 * orbit.period,
        steps=1,
        tol=s.tol,
        resolution=2.0,
        start=2.0,
        max_impulse=4.0,
    )
    push = res["push"]["hip_forward"]
    assert push["largest_recovered_Ns"] == mag
    assert push["at_largest"] == (best.as_dict() if best else None)
    assert push["smallest_failure"] == (fail.as_dict() if fail else None)
    downhill = recovery.run_slope(hzd_spec.build, z, math.radians(2.0), model=walker, steps=1).as_dict()
    assert res["slope"][0] == downhill and res["slope"][1]["slope_rad"] == -math.radians(2.0)
    assert len(lines) == 1 + 1 + 2 and lines[1].startswith("  push on the hip, forward")
    assert "| hip, forward |" in markdown_tables({"hzd": res}, [hzd_spec], ("push", "slope"), s)
