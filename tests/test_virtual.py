"""lcw.planning.virtual: the orbit's path in the stance angle, fitted from the orbit's prediction and checked
against the simulated orbit, and the path law's input-output linearization checked against the forward
dynamics of eq. (1)."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.controllers import DEFAULT_CONTROLLER, controller
from lcw.errors import ControllerError
from lcw.planning.virtual import OrbitPath, PathLaw


@pytest.fixture(scope="module")
def orbit_path(walker):
    spec = controller(DEFAULT_CONTROLLER, walker)
    rhc = spec.build(walker)
    q, dq = rhc.model.linearization.path_samples()
    energy = np.array([walker.energy(a, b) for a, b in zip(q, dq, strict=True)])
    return spec.gait, q, dq, energy, OrbitPath.fit(q, energy, 10)


def test_the_path_fitted_to_the_prediction_is_the_simulated_orbits_path(walker, orbit_path):
    """The polynomials through the prediction's 25 samples against the 401 samples of the orbit simulated by
    the full simulator (the gait's verified cycle), which the fit never saw: 1.8e-4 rad measured on the torso,
    7e-7 on the swing leg; the energy along the step 0.056 J from the simulated one's (of 329-355 J)."""
    gait, q, _, energy, path = orbit_path
    assert path.fit_error < 1e-3
    cycle = gait.cycle
    q1 = cycle.q[:, 0]
    assert np.max(np.abs(path.swing(q1) - q1 - cycle.q[:, 1])) < 1e-5
    assert np.max(np.abs(path.torso(q1) - cycle.q[:, 2])) < 1e-3
    simulated = np.array([walker.energy(a, b) for a, b in zip(cycle.q, cycle.dq, strict=True)])
    assert np.max(np.abs(path.energy(q1) - simulated)) < 0.1
    assert path.stance_range == pytest.approx((-gait.params.step_angle, gait.params.step_angle), abs=1e-9)
    # the swing foot is at the ground at both ends of the step: q1 + q2 = 0 there
    assert abs(path.swing(path.stance_range[1])) < 1e-4 and abs(path.swing(path.stance_range[0])) < 1e-4


def test_on_the_orbit_the_outputs_vanish(orbit_path):
    """At the samples fitted: |y| <= 6.5e-5 rad measured; |dy| <= 2.2e-3 rad/s up to q1 = 0.3 rad, and up to
    3.7e-2 rad/s in the torso's rate at the pre-impact sample, where the polynomial's slope is least
    accurate."""
    _, q, dq, _, path = orbit_path
    for a, b in zip(q, dq, strict=True):
        y, dy, _, _ = path.outputs(a, b)
        assert np.max(np.abs(y)) < 1e-4
        assert np.max(np.abs(dy)) < (3e-3 if a[0] < 0.3 else 5e-2)


def test_the_law_makes_the_outputs_a_critically_damped_error(walker, orbit_path, rng):
    """ddy = H ddq + dH/dt dq with ddq from the forward dynamics M ddq = S u - N - G under the law's torque,
    against -w^2 y - 2 w dy, at states off the orbit; dH/dt dq is checked by finite differences of H."""
    _, q, dq, _, path = orbit_path
    law = PathLaw(walker, path, 15.0)
    S = walker.input_matrix()
    for k in rng.integers(0, len(q), 5):
        x, v = q[k] + rng.normal(0, 0.03, 3), dq[k] + rng.normal(0, 0.3, 3)
        u = law.torque(0.0, x, v)
        ddq = np.linalg.solve(walker.mass_matrix(x), S @ u - walker.bias(x, v))
        y, dy, H, curvature = path.outputs(x, v)
        h = 1e-6
        dH = (path.outputs(x + h * v, v)[2] - path.outputs(x - h * v, v)[2]) / (2 * h)
        assert np.allclose(dH @ v, curvature, atol=1e-6)
        assert np.allclose(H @ ddq + curvature, -225.0 * y - 30.0 * dy, atol=1e-7)


def test_the_law_saturates_at_its_torque_limit(walker, orbit_path):
    _, q, dq, _, path = orbit_path
    x, v = q[5].copy(), dq[5].copy()
    v[2] += 3.0  # the torso turning fast: the law asks for a large torque
    free = PathLaw(walker, path, 15.0).torque(0.0, x, v)
    assert np.max(np.abs(free)) > 150.0
    limited = PathLaw(walker, path, 15.0, 150.0).torque(0.0, x, v)
    assert np.array_equal(limited, np.clip(free, -150.0, 150.0))
    assert PathLaw(walker, path, 15.0).kernel_args() is None  # no compiled form: the simulator uses SciPy


def test_bad_paths_and_gains_are_refused(walker, orbit_path):
    _, q, _, energy, path = orbit_path
    with pytest.raises(ControllerError, match="must rise"):
        OrbitPath.fit(q[::-1], energy[::-1], 10)
    with pytest.raises(ControllerError, match="needs more than 10 samples"):
        OrbitPath.fit(q[:8], energy[:8], 10)
    with pytest.raises(ControllerError, match="needs more than"):
        OrbitPath.fit(q, energy[:-1], 10)
    with pytest.raises(ControllerError, match="frequency"):
        PathLaw(walker, path, 0.0)
