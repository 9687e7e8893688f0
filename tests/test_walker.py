"""lcw.model: the Pinocchio model equals the closed-form three-link walker and obeys mechanics."""

from __future__ import annotations

import numpy as np
import pytest

import lcw
from lcw.model.closed_form import ClosedFormWalker
from lcw.model.urdf import walker_urdf

N_STATES = 150
TOL = 1e-9


def random_states(rng: np.random.Generator, n: int = N_STATES):
    for _ in range(n):
        yield rng.uniform(-1.2, 1.2, 3), rng.uniform(-4.0, 4.0, 3), rng.uniform(-150.0, 150.0, 2)


def test_packaged_urdf_is_the_generated_one():
    assert lcw.default_urdf_path().read_text() == walker_urdf(lcw.PAPER)


def test_parameters_read_from_urdf(walker):
    assert walker.params == lcw.PAPER
    assert walker.params.total_mass == pytest.approx(35.0)


def test_dynamics_equal_closed_form(walker, closed_form, rng):
    worst = dict.fromkeys(("M", "h", "G", "Me", "J2", "ddq"), 0.0)
    for q, dq, u in random_states(rng):
        worst["M"] = max(worst["M"], np.abs(walker.mass_matrix(q) - closed_form.mass_matrix(q)).max())
        worst["h"] = max(worst["h"], np.abs(walker.bias(q, dq) - closed_form.bias(q, dq)).max())
        worst["G"] = max(worst["G"], np.abs(walker.gravity(q) - closed_form.gravity(q)).max())
        worst["Me"] = max(
            worst["Me"], np.abs(walker.extended_mass_matrix(q) - closed_form.extended_mass_matrix(q)).max()
        )
        worst["J2"] = max(
            worst["J2"], np.abs(walker.swing_foot_jacobian(q) - closed_form.swing_foot_jacobian(q)).max()
        )
        # ddq is M^-1 (...): compare the residual of eq. (1) in N m rather than accelerations.
        ddq = walker.forward_dynamics(q, dq, u)
        residual = closed_form.mass_matrix(q) @ ddq + closed_form.bias(q, dq) - closed_form.input_matrix() @ u
        worst["ddq"] = max(worst["ddq"], np.abs(residual).max())
    assert max(worst.values()) < TOL, worst


def test_input_matrix_and_unactuated_direction(walker, closed_form):
    S = walker.input_matrix()
    np.testing.assert_array_equal(S, closed_form.input_matrix())
    a = walker.unactuated_direction
    np.testing.assert_allclose(a, [1.0, 1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(a @ S, 0.0, atol=1e-12)


def test_mass_matrix_symmetric_positive_definite(walker, rng):
    for q, _, _ in random_states(rng, 100):
        M = walker.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0.1  # kg m^2; smallest is the swing leg's m r^2 / 4 scale
        Me = walker.extended_mass_matrix(q)
        assert np.linalg.eigvalsh(Me).min() > 0.0


def test_inverse_dynamics_consistent_with_forward(walker, rng):
    for q, dq, u in random_states(rng, 30):
        ddq = walker.forward_dynamics(q, dq, u)
        np.testing.assert_allclose(walker.inverse_dynamics(q, dq, ddq), walker.input_matrix() @ u, atol=1e-9)


def _point_masses(p: lcw.WalkerParameters, q: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """(mass, position) of the four point masses, stance foot at the origin, from plain geometry."""
    hip = p.r * np.array([np.sin(q[0]), np.cos(q[0])])
    return [
        (p.m, hip / 2),
        (p.MH, hip),
        (p.m, hip - p.r / 2 * np.array([np.sin(q[1]), np.cos(q[1])])),
        (p.MT, hip + p.l * np.array([np.sin(q[2]), np.cos(q[2])])),
    ]


def _com(p: lcw.WalkerParameters, q: np.ndarray) -> np.ndarray:
    return sum(mass * x for mass, x in _point_masses(p, q)) / p.total_mass


def test_stance_force_is_momentum_rate_plus_weight(walker, rng):
    """Newton on the whole body: F = M_tot (ddc + g e_y), ddc by central differences of the COM."""
    p = walker.params
    h = 1e-4
    for q, dq, u in random_states(rng, 20):
        ddq = walker.forward_dynamics(q, dq, u)
        com = [_com(p, q + dq * t + 0.5 * ddq * t * t) for t in (-h, 0.0, h)]
        ddc = (com[0] - 2 * com[1] + com[2]) / h**2
        expected = p.total_mass * (ddc + np.array([0.0, p.g]))
        force = walker.stance_force(q, dq, u)
        np.testing.assert_allclose([force.Fx, force.Fy], expected, atol=2e-4 * p.total_mass * p.g)


def test_kinematics_match_geometry(walker, rng):
    p = walker.params
    for q, _, _ in random_states(rng, 20):
        hip = p.r * np.array([np.sin(q[0]), np.cos(q[0])])
        np.testing.assert_allclose(walker.hip_position(q), hip, atol=1e-12)
        swing = hip - p.r * np.array([np.sin(q[1]), np.cos(q[1])])
        np.testing.assert_allclose(walker.swing_foot_position(q), swing, atol=1e-12)
        np.testing.assert_allclose(walker.torso_mass_position(q), _point_masses(p, q)[3][1], atol=1e-12)


def test_energy_is_that_of_the_point_masses(walker, rng):
    p = walker.params
    for q, dq, _ in random_states(rng, 20):
        h = 1e-6
        kinetic = 0.0
        for (mass, x1), (_, x0) in zip(
            _point_masses(p, q + h * dq), _point_masses(p, q - h * dq), strict=True
        ):
            v = (x1 - x0) / (2 * h)
            kinetic += 0.5 * mass * v @ v
        potential = sum(mass * p.g * x[1] for mass, x in _point_masses(p, q))
        assert walker.kinetic_energy(q, dq) == pytest.approx(kinetic, rel=1e-7, abs=1e-7)
        assert walker.potential_energy(q) == pytest.approx(potential, rel=1e-12, abs=1e-9)


def test_full_model_telescope_retracts_swing_foot(walker):
    import pinocchio as pin

    q = np.array([0.1, -0.2, 0.4])
    data = walker.full_model.createData()
    fid = walker.full_model.getFrameId("swing_foot")
    for retraction in (0.0, 0.1, 0.25):
        qf = walker.full_configuration(q, foot=(2.0, 0.0), retraction=(0.0, retraction))
        pin.framesForwardKinematics(walker.full_model, data, qf)
        foot = data.oMf[fid].translation[[0, 2]]
        hip = np.array([2.0, 0.0]) + walker.hip_position(q)
        length = np.linalg.norm(foot - hip)
        assert length == pytest.approx(walker.params.r - retraction, abs=1e-12)
    with pytest.raises(ValueError, match="retraction"):
        walker.full_configuration(q, retraction=(0.0, 0.9))


def test_other_parameters_through_urdf(tmp_path):
    """A URDF written for other masses gives the closed-form model of those masses."""
    params = lcw.PAPER.replace(MT=12.0, l=0.6, m=4.0)
    path = tmp_path / "heavy_torso.urdf"
    path.write_text(walker_urdf(params))
    w = lcw.load_walker(path)
    assert w.params == params
    q = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(w.mass_matrix(q), ClosedFormWalker(params).mass_matrix(q), atol=1e-9)


def test_bad_vector_shapes_are_rejected(walker):
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        walker.mass_matrix([0.1, 0.2])
    with pytest.raises(ValueError, match=r"u must have shape \(2,\)"):
        walker.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3))
