"""lcw.analysis.poincare and lcw.analysis.basin: the step-to-step map, its fixed point, multipliers and the
basin scan."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import lcw
from lcw.analysis.basin import BasinCell, BasinResult, basin_scan
from lcw.analysis.poincare import StepMap, find_fixed_point, jacobian, multipliers
from lcw.analysis.section import from_section, to_section
from lcw.baselines.hzd import build_hzd
from lcw.errors import StepMapError
from lcw.visualization import plot_basin


class AffineMap:
    """z -> A (z - z*) + z*, a stand-in for the walker's map with a known fixed point and spectrum."""

    def __init__(self, A, z_star):
        self.A, self.z_star, self.evaluations = np.asarray(A), np.asarray(z_star), 0

    def step(self, z):
        self.evaluations += 1
        z = np.asarray(z, dtype=float)
        rec = SimpleNamespace(
            duration=0.7,
            step_length=0.6,
            max_abs_torque=np.array([1.0, 2.0]),
            min_normal_force=200.0,
            max_friction_ratio=0.3,
        )
        return self.A @ (z - self.z_star) + self.z_star, rec

    def __call__(self, z):
        return self.step(z)[0]


def test_section_coordinates_round_trip(rng):
    for _ in range(10):
        q1 = rng.uniform(-0.5, 0.0)
        q = np.array([q1, -q1, rng.uniform(0.0, 1.0)])
        dq = rng.uniform(-2.0, 2.0, 3)
        q2, dq2 = from_section(to_section(q, dq))
        np.testing.assert_array_equal(q2, q)
        np.testing.assert_array_equal(dq2, dq)
    with pytest.raises(ValueError, match="shape"):
        from_section([0.0, 1.0])


def test_central_differences_are_exact_on_quadratic_maps(rng):
    # Central differences have no truncation error on polynomials of degree <= 2.
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 5))
    z0 = rng.normal(size=5)

    def f(z):
        return A @ z + 0.5 * (B @ z) ** 2

    J = jacobian(f, z0, h=1e-3)
    np.testing.assert_allclose(J, A + np.diag(B @ z0) @ B, atol=1e-9)


def test_multipliers_sorted_by_modulus():
    lam = multipliers(np.diag([0.1, -0.9, 0.5]))
    np.testing.assert_allclose(np.abs(lam), [0.9, 0.5, 0.1])


def test_fixed_point_of_an_affine_map_with_an_unstable_direction(rng):
    # Newton finds the fixed point even when plain iteration diverges, and the spectrum is A's.
    Q, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    eig = np.array([1.8, 0.6, -0.3, 0.05, 0.0])
    A = Q @ np.diag(eig) @ Q.T
    z_star = rng.normal(size=5)
    m = AffineMap(A, z_star)
    orbit = find_fixed_point(m, z_star + 0.01 * rng.normal(size=5), iterations=2, tol=1e-12)
    np.testing.assert_allclose(orbit.z, z_star, atol=1e-10)
    np.testing.assert_allclose(np.sort(orbit.multipliers.real), np.sort(eig), atol=1e-7)
    assert orbit.dominant == pytest.approx(1.8, abs=1e-7)
    assert not orbit.stable
    assert orbit.speed == pytest.approx(0.6 / 0.7)


def test_step_map_error_names_the_failure(walker):
    # The passive walker (u = 0) from the HZD section state falls: the map reports it.
    m = StepMap(walker, lcw.passive)
    q = np.array([-math.pi / 8, math.pi / 8, math.pi / 6])
    with pytest.raises(StepMapError, match="fell|slipped|lifted_off|no_impact"):
        m(to_section(q, np.array([0.9, -0.3, 2.0])))


def test_hzd_map_jacobian_consistent_across_steps(walker, hzd_orbit):
    # The finite-difference Jacobian does not depend on the difference step (smooth map), and it
    # predicts the map's response to a small finite perturbation.
    m = StepMap(walker, lambda: build_hzd(walker))
    J2 = jacobian(m, hzd_orbit.z, h=1e-4)
    np.testing.assert_allclose(J2, hzd_orbit.jacobian, atol=2e-3)
    dz = np.array([0.0, 0.002, 0.003, -0.002, 0.01])
    np.testing.assert_allclose(m(hzd_orbit.z + dz) - hzd_orbit.z, hzd_orbit.jacobian @ dz, atol=2e-4)


def test_basin_scan_small_grid(walker, hzd_orbit, tmp_path):
    basin = basin_scan(
        walker,
        lambda: build_hzd(walker),
        hzd_orbit.z,
        [0.0, 0.05],
        [-3.0, 0.0],
        steps=4,
        tol=1e-2,
        settled_tol=1e-6,
        torque_limit=150.0,
    )
    # on the orbit: settled at once; the torso thrown back at 3 rad/s makes the stance foot slip
    assert basin.converged[0, 1] and basin.settle_step[0, 1] == 0
    assert basin.status[0, 1] == "walking"
    assert not basin.converged[0, 0] and basin.status[0, 0] == "slipped"
    assert basin.converged[1, 1] and basin.settle_step[1, 1] >= 1
    assert basin.peak_torque[1, 1] > hzd_orbit.peak_torque.max()
    d = basin.as_dict()
    assert d["converged_fraction"] == pytest.approx(basin.converged.mean())
    assert d["converged_within_torque_limit_fraction"] == pytest.approx(
        (basin.converged & (basin.peak_torque <= 150.0)).mean()
    )
    path = tmp_path / "basin.png"
    plot_basin(basin, str(path), "HZD")
    from PIL import Image

    with Image.open(path) as img:
        assert img.format == "PNG" and img.size[0] > 500


def test_largest_box_is_the_largest_all_converged_centred_box():
    offsets = np.linspace(-0.2, 0.2, 5)
    rates = np.linspace(-1.0, 1.0, 5)
    ok = np.zeros((5, 5), dtype=bool)
    ok[1:4, 0:5] = True  # |offset| <= 0.1 for every rate
    ok[0, 2] = ok[4, 2] = True  # and |offset| <= 0.2 at zero rate

    def result(ok):
        cells = [
            [BasinCell(o, r, "walking", (0.0,), 0 if ok[i, j] else -1, 0.0) for j, r in enumerate(rates)]
            for i, o in enumerate(offsets)
        ]
        return BasinResult(offsets, rates, cells, 5, 1e-3)

    assert result(ok).largest_box() == pytest.approx((0.1, 1.0))
    ok[2, 2] = False
    assert result(ok).largest_box() == (0.0, 0.0)
