"""The reference family S2_ref of eqs. (14)-(15): boundary conditions, derivatives, affinity, time
consistency."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.planning.reference import BUMPS_FIRST, BUMPS_LATER, DEGREE, ReferenceFamily

FAMILIES = [
    ReferenceFamily(bump_joints=(0,)),
    ReferenceFamily(bump_joints=(0, 1)),
    ReferenceFamily(bump_joints=(1,), end_parameters=True),
    ReferenceFamily(bump_joints=(0, 1), end_parameters=True),
]


def _random_case(rng, family, with_acc):
    t0 = rng.uniform(0.0, 3.0)
    eta = rng.uniform(0.05, 1.0)
    z0 = rng.uniform(-0.5, 0.5, 2)
    v0 = rng.uniform(-2.0, 2.0, 2)
    a0 = rng.uniform(-10.0, 10.0, 2) if with_acc else None
    alpha = rng.uniform(0.1, 0.6)
    zf = np.array([alpha, -alpha])
    vf = rng.uniform(-2.0, 2.0, 2)
    p = rng.normal(0.0, 0.3, family.dimension)
    return t0, eta, z0, v0, a0, zf, vf, p


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("with_acc", [False, True])
def test_boundary_conditions_hold_for_random_p(family, with_acc, rng):
    """Eq. (15): start at the present S2 (and acceleration), end at S2^f (moved by the end parameters)."""
    for _ in range(20):
        t0, eta, z0, v0, a0, zf, vf, p = _random_case(rng, family, with_acc)
        ref = family.build(t0, eta, z0, v0, a0, zf, vf, p)
        z, v, a = ref.evaluate(t0)
        np.testing.assert_allclose(z, z0, atol=1e-12)
        np.testing.assert_allclose(v, v0, atol=1e-11)
        if with_acc:
            np.testing.assert_allclose(a, a0, atol=1e-9)
        z1, v1, _ = ref.evaluate(t0 + eta)
        if family.end_parameters:
            d_alpha, d_v1, d_v2 = p[-3:]
            np.testing.assert_allclose(z1, zf + np.array([d_alpha, -d_alpha]), atol=1e-11)
            np.testing.assert_allclose(v1, vf + np.array([d_v1, d_v2]), atol=1e-10)
            assert abs(z1[0] + z1[1]) < 1e-11  # still on the guard q1 + q2 = 0
        else:
            np.testing.assert_allclose(z1, zf, atol=1e-11)
            np.testing.assert_allclose(v1, vf, atol=1e-10)


def test_bumps_have_unit_peak_and_vanish_at_the_ends():
    s = np.linspace(0.0, 1.0, 20001)
    powers = s[:, None] ** np.arange(DEGREE + 1)
    for bumps, flat_order in ((BUMPS_FIRST, 2), (BUMPS_LATER, 3)):
        for c in bumps:
            values = powers @ c
            assert np.max(values) == pytest.approx(1.0, abs=1e-6)
            dc = c[1:] * np.arange(1, DEGREE + 1)
            ddc = dc[1:] * np.arange(1, DEGREE)
            for coeffs in (c, dc, ddc)[:flat_order]:
                assert abs(coeffs[0]) < 1e-12  # value (slope, curvature) at s = 0
            assert abs(np.sum(c)) < 1e-12 and abs(np.sum(dc)) < 1e-12  # value and slope at s = 1


@pytest.mark.parametrize("family", FAMILIES)
def test_velocity_and_acceleration_are_the_time_derivatives(family, rng):
    t0, eta, z0, v0, a0, zf, vf, p = _random_case(rng, family, True)
    ref = family.build(t0, eta, z0, v0, a0, zf, vf, p)
    h = 1e-6
    for t in t0 + eta * rng.uniform(0.05, 0.95, 5):
        zp, vp, _ = ref.evaluate(t + h)
        zm, vm, _ = ref.evaluate(t - h)
        _, v, a = ref.evaluate(t)
        np.testing.assert_allclose((zp - zm) / (2 * h), v, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("family", FAMILIES)
def test_reference_is_affine_in_p_with_the_stated_partials(family, rng):
    t0, eta, z0, v0, a0, zf, vf, p = _random_case(rng, family, True)
    ref = family.build(t0, eta, z0, v0, a0, zf, vf, p)
    dp = rng.normal(0.0, 0.2, family.dimension)
    moved = family.build(t0, eta, z0, v0, a0, zf, vf, p + dp)
    ts = t0 + eta * np.linspace(0.0, 1.2, 7)
    for t in ts:
        Zp, Vp, Ap = ref.partials(t)
        for k, (got, jac) in enumerate(zip(moved.evaluate(t), (Zp, Vp, Ap), strict=True)):
            np.testing.assert_allclose(got, ref.evaluate(t)[k] + jac @ dp, rtol=1e-10, atol=1e-9)
    z_many, v_many, a_many = ref.evaluate_many(ts)
    for i, t in enumerate(ts):
        np.testing.assert_allclose(z_many[i], ref.evaluate(t)[0], atol=1e-12)
        np.testing.assert_allclose(a_many[i], ref.evaluate(t)[2], atol=1e-9)
    np.testing.assert_allclose(ref.partials_many(ts)[1][3], ref.partials(ts[3])[1], atol=1e-12)
    np.testing.assert_allclose(
        ref.with_parameters(p + dp).evaluate(ts[2])[0], moved.evaluate(ts[2])[0], atol=1e-12
    )


def test_start_directions_are_the_derivative_in_the_start_state(rng):
    family = ReferenceFamily()
    t0, eta, z0, v0, _, zf, vf, p = _random_case(rng, family, False)
    ref = family.build(t0, eta, z0, v0, None, zf, vf, np.concatenate([p, np.zeros(4)]), start_directions=True)
    d = rng.normal(0.0, 0.1, 4)
    moved = family.build(t0, eta, z0 + d[:2], v0 + d[2:], None, zf, vf, p)
    for t in t0 + eta * np.array([0.0, 0.3, 0.8, 1.0]):
        Zp, Vp, _ = ref.partials(t)
        np.testing.assert_allclose(moved.evaluate(t)[0], ref.evaluate(t)[0] + Zp[:, -4:] @ d, atol=1e-11)
        np.testing.assert_allclose(moved.evaluate(t)[1], ref.evaluate(t)[1] + Vp[:, -4:] @ d, atol=1e-10)


@pytest.mark.parametrize("family", FAMILIES)
def test_the_family_is_time_consistent(family, rng):
    """A plan restricted to the rest of the step is a member of the next decision's family."""
    t0, eta, z0, v0, _, zf, vf, p = _random_case(rng, family, False)
    plan = family.build(t0, eta, z0, v0, None, zf, vf, p)
    for frac in (0.1, 0.5, 0.9):
        t1 = t0 + frac * eta
        z1, v1, a1 = plan.evaluate(t1)
        base = family.build(t1, t0 + eta - t1, z1, v1, a1, zf, vf)
        p1 = family.represent(plan, base)
        again = base.with_parameters(p1)
        for t in t1 + (t0 + eta - t1) * np.linspace(0.0, 1.0, 9):
            for got, want in zip(again.evaluate(t), plan.evaluate(t), strict=True):
                np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-8 * (1 + np.max(np.abs(want))))


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="bump joint|bump_joints"):
        ReferenceFamily(bump_joints=(2,))
    with pytest.raises(ValueError, match="at least one"):
        ReferenceFamily(bump_joints=())
    fam = ReferenceFamily()
    with pytest.raises(ValueError, match="eta"):
        fam.build(0.0, 0.0, np.zeros(2), np.zeros(2), None, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        fam.build(0.0, 0.5, np.zeros(2), np.zeros(2), None, np.zeros(2), np.zeros(2), np.zeros(3))


def test_after_the_planned_impact_the_reference_keeps_its_end_acceleration(rng):
    """A late impact must not see the degree-6 polynomial run away: constant-acceleration continuation."""
    family = ReferenceFamily()
    t0, eta, z0, v0, a0, zf, vf, p = _random_case(rng, family, True)
    ref = family.build(t0, eta, z0, v0, a0, zf, vf, p)
    z_e, v_e, a_e = ref.evaluate(ref.t_end)
    for dt in (1e-3, 0.05, 0.3):
        z, v, a = ref.evaluate(ref.t_end + dt)
        np.testing.assert_allclose(z, z_e + v_e * dt + 0.5 * a_e * dt**2, atol=1e-12)
        np.testing.assert_allclose(v, v_e + a_e * dt, atol=1e-12)
        np.testing.assert_allclose(a, a_e, atol=1e-12)
    ts = np.array([ref.t0, ref.t_end, ref.t_end + 0.2])
    np.testing.assert_allclose(ref.evaluate_many(ts)[0][2], ref.evaluate(ref.t_end + 0.2)[0], atol=1e-12)
    np.testing.assert_allclose(ref.partials_many(ts)[1][2], ref.partials(ref.t_end + 0.2)[1], atol=1e-9)


def test_coefficients_on_a_sub_interval_describe_the_same_polynomial(rng):
    fam = ReferenceFamily()
    t0, eta, z0, v0, _, zf, vf, p = _random_case(rng, fam, False)
    ref = fam.build(t0, eta, z0, v0, None, zf, vf, p)
    t1, eta1 = t0 + 0.3 * eta, 0.6 * eta
    c = ref.coefficients_on(t1, eta1)
    for t in t1 + eta1 * np.linspace(0.0, 1.0, 7):
        s = (t - t1) / eta1
        np.testing.assert_allclose(c @ s ** np.arange(c.shape[1]), ref.evaluate(t)[0], rtol=1e-12, atol=1e-12)
