"""Experiments across the gait family (lcw.experiments.speed) and the analysis of one of its orbits under the
RHC (scripts/analyze.py --speed), on the short family segment (0.9 and 1.0 m/s, ``speed_family``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from checks import assert_usage_error, load_script

from lcw.analysis import to_section
from lcw.experiments.speed import member_checks


def test_member_checks_simulate_every_member(walker, speed_family):
    """Each member stepped once by the full simulator: a fixed point to 1e-6, within the torque bound and the
    friction cone with the planning margins."""
    family, settings, _ = speed_family
    rows = member_checks(walker, family)
    assert [r["speed"] for r in rows] == pytest.approx([0.9, 1.0])
    lim, mg = settings.limits, settings.margins
    for r, m in zip(rows, family.members, strict=True):
        assert r["simulated"] == "walking"
        assert r["fixed_point_error"] < 1e-6
        assert r["simulated_peak_torque"] <= lim.u_max - mg.torque
        assert max(r["max_friction_ratio"], r["impulse_friction_ratio"]) <= lim.mu - mg.friction
        assert r["min_normal_force"] >= mg.normal_force and r["lift_off_speed"] >= mg.lift_off
        assert r["step_length"] / r["step_time"] == pytest.approx(m.speed, rel=1e-12)


def test_analyze_certifies_the_rhc_on_a_family_orbit(walker, speed_family, family_cache, tmp_path, capsys):
    """analyze.py --controller rhc --speed 1.0: the paper's RHC's fixed point on the Poincaré section is the family orbit's own
    post-impact state (the RHC lands on its target), walked at 1.0 m/s, and it is stable (deadbeat to a
    few 1e-5), while the same orbit without control is unstable."""
    family, _, _ = speed_family
    member = family.member_at(1.0)
    out = tmp_path / "a.json"
    code = load_script("analyze.py").main(["--controller", "rhc", "--speed", "1.0", "--no-basin", "--fixed-point-tol", "1e-8", "--json", str(out)])
    assert code == 0
    assert "gait family 0.900-1.000 m/s" in capsys.readouterr().out
    data = json.loads(out.read_text())
    z = to_section(member.gait.q_plus, member.gait.dq_plus)
    np.testing.assert_allclose(data["fixed_point"], z, atol=1e-6)
    assert data["speed_m_per_s"] == pytest.approx(1.0, rel=1e-6)
    assert data["period_s"] == pytest.approx(member.gait.step_time, rel=1e-6)
    assert data["dominant"] < 1e-3
    assert max(data["speed"]["uncontrolled_multipliers"]) == pytest.approx(member.unstable_multiplier)
    assert member.unstable_multiplier > 1.0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--speed", "1.3"], "outside the gait family: it reaches 0.900-1.000 m/s"),
        (["--speed", "0"], "--speed"),
        (["--speed", "1.0", "--controller", "hzd"], "HZD"),
    ],
)
def test_analyze_rejects_bad_speeds(family_cache, argv, message, capsys):
    assert_usage_error(load_script("analyze.py").main, argv + ["--no-basin"], message, capsys)
