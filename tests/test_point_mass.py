"""The compiled point-mass kernels (lcw.kernels.point_mass, lcw.model.point_mass) against Pinocchio on
the URDF: inverse dynamics with its derivatives, the impact map of eq. (7) and its Jacobian, and the check
that refuses a walker that is not made of point masses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw.errors import ControllerError, ModelError
from lcw.kernels import point_mass as kernels
from lcw.model import load_walker, point_mass
from lcw.model.dynamics import StanceDynamics
from lcw.model.parameters import PAPER
from lcw.model.urdf import walker_urdf
from lcw.planning.prediction import PredictorSettings, make_predictor


@pytest.fixture(scope="module")
def point_masses(walker):
    pm, reason = point_mass.point_mass_model(walker)
    assert pm is not None, reason
    return pm


SLOPES = (0.05, -0.05, 0.3)
"""Ground slopes (rad, + downhill) the kernels are checked on besides level ground."""


@pytest.fixture(scope="module", params=SLOPES, ids=lambda s: f"slope{s:+g}")
def sloped(request):
    """(walker on the slope, its point-mass model): gravity tilted in the slope's frame."""
    w = load_walker(slope=request.param)
    pm, reason = point_mass.point_mass_model(w)
    assert pm is not None, reason
    return w, pm


def test_inverse_dynamics_and_derivatives_equal_pinocchio_rnea_derivatives(walker, point_masses, rng):
    pm = point_masses
    dyn = StanceDynamics(walker)
    tau, d_q, d_v, d_a, sc = (
        np.zeros(5),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((2, 3)),
    )
    for _ in range(50):
        q, dq, ddq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-4, 4, 3), rng.uniform(-50, 50, 3)
        ref = dyn.derivatives(q, dq, ddq)
        kernels.rows(pm.args, q, dq, ddq, tau, d_q, d_v, d_a, True, sc)
        np.testing.assert_allclose(tau, ref.tau, rtol=1e-10, atol=1e-9)  # N m, N
        np.testing.assert_allclose(d_q, ref.d_q, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(d_v, ref.d_dq, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(d_a, ref.d_ddq, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(d_a[:3], walker.mass_matrix(q), rtol=1e-10, atol=1e-9)  # kg m^2


def test_inverse_dynamics_on_a_slope_equal_pinocchio_with_tilted_gravity(sloped, rng):
    w, pm = sloped
    assert pm.slope == w.slope
    dyn = StanceDynamics(w)
    tau, d_q, d_v, d_a, sc = (
        np.zeros(5),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((2, 3)),
    )
    F = np.zeros((3, 3))
    for _ in range(20):
        q, dq, ddq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-4, 4, 3), rng.uniform(-50, 50, 3)
        ref = dyn.derivatives(q, dq, ddq)
        kernels.rows(pm.args, q, dq, ddq, tau, d_q, d_v, d_a, True, sc)
        for mine, theirs in ((tau, ref.tau), (d_q, ref.d_q), (d_v, ref.d_dq), (d_a, ref.d_ddq)):
            np.testing.assert_allclose(mine, theirs, rtol=1e-10, atol=1e-9)  # N m, N and their partials
        kernels.unactuated_partials(pm.args, q, dq, ddq, F, sc)
        for row, d in zip(F, (ref.d_q, ref.d_dq, ref.d_ddq), strict=True):
            np.testing.assert_allclose(row, d[:3].sum(axis=0), rtol=1e-10, atol=1e-9)


def test_a_slope_is_level_ground_with_every_angle_turned_by_it(sloped, point_masses, rng):
    """Closed form: angles are measured from the ground normal, so on a slope gamma the joint rows at q are
    the level-ground rows at q + gamma (the inertial terms depend on angle differences only), and the ground
    reaction is the level-ground one expressed in the slope's frame."""
    w, pm = sloped
    g = w.slope
    turn = np.array([[np.cos(g), -np.sin(g)], [np.sin(g), np.cos(g)]])  # level-frame components -> slope's
    a, b = np.zeros(5), np.zeros(5)
    d, sc = np.zeros((5, 3)), np.zeros((2, 3))
    for _ in range(20):
        q, dq, ddq = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-30, 30, 3)
        kernels.rows(pm.args, q, dq, ddq, a, d, d.copy(), d.copy(), False, sc)
        kernels.rows(point_masses.args, q + g, dq, ddq, b, d, d.copy(), d.copy(), False, sc)
        np.testing.assert_allclose(a[:3], b[:3], rtol=1e-12, atol=1e-10)  # N m
        np.testing.assert_allclose(a[3:], turn @ b[3:], rtol=1e-12, atol=1e-9)  # N


def test_unactuated_row_and_its_partials_are_the_sum_of_the_first_three_rows(walker, point_masses, rng):
    """The torso prediction's row a^T (M ddq + N + G) (a = (1, 1, 1)): its value at ddq3 = 0, its slope in
    ddq3 and its partials are those of Pinocchio's RNEA summed over the three joint rows."""
    pm = point_masses
    dyn = StanceDynamics(walker)
    F, sc = np.zeros((3, 3)), np.zeros((2, 3))
    for _ in range(30):
        q, dq, ddq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-4, 4, 3), rng.uniform(-50, 50, 3)
        at_zero = dyn.derivatives(q, dq, np.array([ddq[0], ddq[1], 0.0]))
        f0, slope = kernels.unactuated(pm.args, q, dq, ddq[0], ddq[1])
        assert f0 == pytest.approx(at_zero.tau[:3].sum(), rel=1e-10, abs=1e-9)  # N m
        assert slope == pytest.approx(walker.mass_matrix(q)[:, 2].sum(), rel=1e-10)  # kg m^2
        ref = dyn.derivatives(q, dq, ddq)
        kernels.unactuated_partials(pm.args, q, dq, ddq, F, sc)
        for row, d in zip(F, (ref.d_q, ref.d_dq, ref.d_ddq), strict=True):
            np.testing.assert_allclose(row, d[:3].sum(axis=0), rtol=1e-10, atol=1e-9)


def test_reaction_rows_are_the_total_force_on_the_walker(walker, point_masses, rng):
    """Rows 3-4 are the ground reaction: total mass times (COM acceleration + g), with the COM acceleration
    from a second difference of the COM position along a smooth motion."""
    pm = point_masses
    tau, d = np.zeros(5), np.zeros((5, 3))
    sc = np.zeros((2, 3))
    q0, dq, ddq = rng.uniform(-0.5, 0.5, 3), rng.uniform(-2, 2, 3), rng.uniform(-10, 10, 3)

    def com(t):
        q = q0 + dq * t + 0.5 * ddq * t**2
        pos = np.stack([pm.lever @ np.sin(q), pm.lever @ np.cos(q)], axis=1)  # (n, 2) positions (m)
        return pm.mass @ pos / pm.mass.sum()

    h = 1e-4
    acc = (com(h) - 2 * com(0.0) + com(-h)) / h**2
    kernels.rows(pm.args, q0, dq, ddq, tau, d, d.copy(), d.copy(), False, sc)
    expected = pm.mass.sum() * (acc + np.array([0.0, pm.g]))
    np.testing.assert_allclose(tau[3:], expected, rtol=1e-6, atol=1e-5)  # N


def test_impact_equals_the_pinocchio_impact_map(walker, point_masses, rng):
    pm = point_masses
    for _ in range(30):
        q, dq = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3)
        ref = walker.impact(q, dq)
        dqe, lam = kernels.impact(pm.args, q, dq)
        np.testing.assert_allclose(dqe, ref.dqe_plus, rtol=1e-10, atol=1e-11)  # rad/s, m/s
        np.testing.assert_allclose(lam, ref.impulse, rtol=1e-10, atol=1e-11)  # N s


def test_impact_jacobian_equals_the_reference_finite_differences(walker, point_masses):
    ref = make_predictor(walker, PredictorSettings(backend="pinocchio"))
    fast = make_predictor(walker, PredictorSettings(backend="compiled"))
    q, dq = np.array([0.39, -0.39, 0.6]), np.array([0.8, -0.3, 2.0])
    # both are central differences with step 1e-6 of maps that agree to 1e-15: the difference is the
    # finite differences' round-off, ~1e-16 / 1e-6 times the velocity scale
    np.testing.assert_allclose(fast.impact_jacobian(q, dq), ref.impact_jacobian(q, dq), atol=1e-8)


def test_a_walker_with_rotational_inertia_is_refused(inertia_walker):
    # a torso with rotational inertia: Pinocchio's dynamics change, the point masses do not
    w = inertia_walker
    pm, reason = point_mass.point_mass_model(w)
    assert pm is None and "differs from Pinocchio" in reason
    assert make_predictor(w).backend == "pinocchio"  # auto falls back
    with pytest.raises(ModelError, match="compiled prediction backend cannot be used"):
        make_predictor(w, PredictorSettings(backend="compiled"))


def test_the_check_runs_once_per_walker_and_each_walker_gets_its_own_verdict(tmp_path, monkeypatch):
    calls = []
    check = point_mass.check_point_mass
    monkeypatch.setattr(point_mass, "check_point_mass", lambda *a: calls.append(a[0]) or check(*a))
    a = load_walker()
    heavy = tmp_path / "heavy.urdf"
    heavy.write_text(walker_urdf(dataclasses.replace(PAPER, MT=12.0)))
    b = load_walker(heavy)
    first = point_mass.point_mass_model(a)
    assert point_mass.point_mass_model(a) is first and calls == [a]  # the verdict is reused
    pm_b, _ = point_mass.point_mass_model(b)
    assert calls == [a, b]
    assert np.isclose(pm_b.mass, 12.0).sum() == 1 and not np.isclose(first[0].mass, 12.0).any()  # its own MT
    assert check(a, states=2)[0] is not None  # the uncached check, on other states


def test_backend_setting_is_checked():
    with pytest.raises(ControllerError, match="backend must be one of"):
        PredictorSettings(backend="numba")


def test_a_model_on_another_slope_shares_the_inertia_and_has_a_fresh_model_s_arguments(point_masses):
    """:meth:`PointMassModel.with_slope` carries the gravity-free part of the kernel arguments over; they are
    exactly those of a model built afresh from copies of the same numbers, and :meth:`PointMassModel.same`
    tells models apart by their numbers."""
    pm = point_masses
    pm.args  # noqa: B018 - computes (and caches) the inertia part
    for slope in (0.0, 0.05, -0.3):
        moved = pm.with_slope(slope)
        fresh = point_mass.PointMassModel(pm.mass.copy(), pm.lever.copy(), pm.swing_foot.copy(), pm.g, slope)
        assert moved.args == fresh.args
        assert moved.same(fresh) and fresh.same(moved)
        assert moved.args[10] == pm.g * math.cos(slope) and moved.args[14] == pm.g * math.sin(slope)  # m/s^2
    heavier = pm.with_mass(point_mass.TORSO, pm.mass[point_mass.TORSO] + 0.01)
    assert not heavier.same(pm) and not pm.with_slope(1e-9).same(pm)
    assert heavier.args[:10] != pm.args[:10] and heavier.args[10:] == pm.args[10:]


def test_varies_is_a_sufficient_check_of_same_against_the_varied_model(point_masses):
    """:meth:`PointMassModel.varies` (the believed predictor's quick check) against its plain reference,
    :meth:`PointMassModel.same` on the model ``base.with_mass(i, m).with_slope(s)`` built: True only where
    that is True, and True for a model varied that way from the same base."""
    pm, torso = point_masses, point_mass.TORSO
    mt = float(pm.mass[torso])
    models = [
        pm.with_mass(torso, mt + dm).with_slope(s) for dm in (0.0, 0.5, -1.0) for s in (0.0, 0.02, -0.01)
    ]
    models += [pm.with_mass(0, float(pm.mass[0]) + 0.1), pm.with_slope(0.02), pm.with_mass(torso, math.nan)]
    for model in models:
        for dm in (0.0, 0.5, -1.0, math.nan):
            for s in (0.0, 0.02, -0.01):
                quick = model.varies(pm, torso, mt + dm, s)
                assert not quick or model.same(pm.with_mass(torso, mt + dm).with_slope(s))
        assert model.varies(pm, torso, float(model.mass[torso]), model.slope) == (
            model.same(pm.with_mass(torso, float(model.mass[torso])).with_slope(model.slope))
        )
