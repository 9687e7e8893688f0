"""lcw.planning.virtual: the orbit's path in the stance angle, fitted from the orbit's prediction and checked
against the simulated orbit, and the path law's input-output linearization checked against the forward
dynamics of eq. (1); its compiled form (lcw.kernels.laws) against its Python form, and steps under it on
both integrators."""

from __future__ import annotations

import numpy as np
import pytest
from checks import assert_same_run

from lcw.analysis.section import from_section
from lcw.controllers import DEFAULT_CONTROLLER, controller
from lcw.errors import ControllerError
from lcw.kernels.laws import closed_loop
from lcw.model.point_mass import point_mass_model
from lcw.model.variants import walker_with
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.sim import SimulationOptions, simulate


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


def _contact(walker, margin=0.05, f_min=20.0):
    from lcw.planning import Tracker, TrackingLimits, TrackingSettings

    return Tracker(walker, TrackingSettings(limits=TrackingLimits(margin, f_min)))


def test_within_the_contact_limits_the_feedback_is_scaled_to_keep_the_stance_foot(walker, orbit_path, rng):
    """Off the path, the plain law's torque can make the stance foot slip; with the tracking's contact limits
    the feedback is scaled (lambda < 1) so that the controller model's reaction stays within (mu - margin)
    F_y wherever the part that keeps the outputs' rates (lambda = 0) does, and lambda = 1 (the plain law,
    to rounding) far from the limits. The reaction is the Pinocchio model's (forward dynamics and contact
    force), independent of the law's affine form."""
    _, q, dq, _, path = orbit_path
    plain, limited = PathLaw(walker, path, 15.0), PathLaw(walker, path, 15.0, contact=_contact(walker))
    mu = limited.contact.limits.mu - 0.05

    def ratio(x, v, u):
        f = walker.contact_force_from_acceleration(x, v, walker.forward_dynamics(x, v, u))
        return abs(f.Fx) / f.Fy, f.Fy

    scaled = 0
    for k in rng.integers(0, len(q), 40):
        x, v = q[k] + rng.normal(0, 0.06, 3), dq[k] + rng.normal(0, 0.8, 3)
        u = limited.torque(0.0, x, v)
        lam = limited.last_scale
        if lam == 1.0:
            np.testing.assert_allclose(u, plain.torque(0.0, x, v), rtol=1e-9, atol=1e-8)
            continue
        scaled += 1
        fed = PathLaw(walker, path, 1e-9, contact=_contact(walker)).torque(0.0, x, v)  # the rates kept
        r_ff, fy_ff = ratio(x, v, fed)
        r, fy = ratio(x, v, u)
        if r_ff <= mu and fy_ff >= 20.0 and np.max(np.abs(fed)) <= 150.0:
            assert r <= mu + 1e-6 and fy >= 20.0 - 1e-6 and np.max(np.abs(u)) <= 150.0 + 1e-6
    assert scaled >= 5  # the limits were exercised


def test_the_compiled_law_within_the_contact_limits_is_the_laws_torque(walker, orbit_path, rng):
    """The compiled path law with contact limits (lambda on the point-mass rows) against PathLaw.torque
    (lambda on the Pinocchio tracker's affine stance), torque and lambda, at states where it scales."""
    _, q, dq, _, path = orbit_path
    plant = point_mass_model(walker)[0].args
    law = PathLaw(walker, path, 15.0, 150.0, contact=_contact(walker))
    C, L = law.kernel_args()
    scaled = 0
    for k in rng.integers(0, len(q), 40):
        x = np.concatenate([q[k] + rng.normal(0, 0.06, 3), dq[k] + rng.normal(0, 0.8, 3)])
        u = law.torque(0.0, x[:3], x[3:])
        dx, u_c, _ = closed_loop(plant, C, L, 0.0, x)
        np.testing.assert_allclose(u_c, u, rtol=1e-9, atol=1e-8)
        scaled += law.last_scale < 1.0
    assert scaled >= 5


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


def test_the_compiled_law_is_the_laws_torque(walker, orbit_path, rng, tmp_path):
    # PathLaw.torque (Pinocchio M and N + G, numpy solves) against the compiled law (point-mass rows,
    # adjugate, Cramer), on the nominal and a heavier-torso controller model, free and saturated; ddq and the
    # stance reaction against the plant's Pinocchio model. The point-mass model reproduces Pinocchio's M to
    # ~2e-12 kg m^2 (the URDF's rounding): agreement to ~1e-11 relative is all there is to expect.
    _, q, dq, _, path = orbit_path
    plant = point_mass_model(walker)[0].args
    saturated = 0
    heavy = walker_with(walker.params.replace(MT=walker.params.MT * 1.2), tmp_path)
    for model in (walker, heavy):
        for limit in (None, 150.0, 60.0):
            law = PathLaw(model, path, 15.0, limit)
            C, L = law.kernel_args()
            for k in rng.integers(0, len(q), 25):
                x = np.concatenate([q[k] + rng.normal(0, 0.05, 3), dq[k] + rng.normal(0, 0.5, 3)])
                u = law.torque(0.0, x[:3], x[3:])
                ddq = walker.forward_dynamics(x[:3], x[3:], u)
                f = walker.contact_force_from_acceleration(x[:3], x[3:], ddq)
                dx, u_c, f_c = closed_loop(plant, C, L, float(rng.uniform(0, 1)), x)  # static: t is unused
                np.testing.assert_allclose(u_c, u, rtol=1e-10, atol=1e-9)
                np.testing.assert_allclose(dx[3:], ddq, rtol=1e-10, atol=1e-9)
                np.testing.assert_array_equal(dx[:3], x[3:])
                np.testing.assert_allclose(f_c, [f.Fx, f.Fy], rtol=1e-10, atol=1e-8)
                saturated += limit is not None and bool(np.any(np.abs(u) >= limit))
    assert saturated >= 5  # the saturation was exercised


def test_the_compiled_law_zeroes_the_outputs(walker, orbit_path, rng):
    # Independent of the Python law: with the controller's model the plant, the compiled closed loop's own
    # ddq gives ddy = H ddq + dH/dt dq = -w^2 y - 2 w dy (the outputs and H of OrbitPath.outputs).
    _, q, dq, _, path = orbit_path
    C, L = PathLaw(walker, path, 12.0).kernel_args()
    for k in rng.integers(0, len(q), 20):
        x = np.concatenate([q[k] + rng.normal(0, 0.03, 3), dq[k] + rng.normal(0, 0.3, 3)])
        dx, _, _ = closed_loop(C, C, L, 0.0, x)
        y, dy, H, curvature = path.outputs(x[:3], x[3:])
        np.testing.assert_allclose(H @ dx[3:] + curvature, -144.0 * y - 24.0 * dy, rtol=0, atol=1e-8)


def test_a_walker_that_is_not_a_point_mass_walker_has_no_compiled_law(inertia_walker, orbit_path):
    assert PathLaw(inertia_walker, orbit_path[-1], 15.0).kernel_args() is None


class _Held:
    """The path law holding every step (a controller with no decisions)."""

    def __init__(self, law):
        self._law = law

    def start_step(self, t, q, dq):
        pass

    def next_update(self, t):
        return None

    def update(self, t, q, dq):
        pass

    def torque(self, t, q, dq):
        return self._law.torque(t, q, dq)

    def law(self, t):
        return self._law


# Both paths hold the local error of every step at the 1e-10 level (DOP853 at rtol = atol = 1e-10, 5(4) at
# the law's accuracy_factor times that) over ~250 (DOP853) to ~950 (5(4)) steps in these two steps: their
# states after a step differ by at most ~1e3 x 1e-10 = 1e-7 (measured: 2.5e-11 free, 2.7e-10 saturated,
# where the law is only Lipschitz). DOP853's samples come from its dense output (off by up to 5.4e-9 rad/s
# measured); through the law's gains (w^2 = 225 1/s^2, ~10 kg m^2) the torque at a sample moves ~2e3 N m per
# rad: 1e-6 rad/s in the samples is 1e-4 N m, and the stance force the same through M_F.
STATE_TOL = 1e-7  # rad, rad/s, s
SAMPLE_TOL = 1e-6  # rad, rad/s
EFFORT_TOL = 1e-4  # N m, N


@pytest.mark.parametrize("limit", [150.0, 95.0])
def test_steps_under_the_law_agree_on_both_integrators(walker, orbit_path, limit):
    """Two steps under the law from the orbit's start pushed by (0.3, 0, 0.6) rad/s, SciPy's DOP853 on the
    Python law against the compiled 5(4) on its kernel; at 95 N m the torque saturates."""
    path = orbit_path[-1]
    q, dq = from_section(controller(DEFAULT_CONTROLLER, walker).orbit(walker).z)
    dq = dq + np.array([0.3, 0.0, 0.6])
    runs = {}
    for integrator in ("scipy", "compiled"):
        law = PathLaw(walker, path, 15.0, limit)
        runs[integrator] = simulate(walker, _Held(law), q, dq, 2, SimulationOptions(integrator=integrator))
    a, b = runs["scipy"], runs["compiled"]
    assert a.ok and len(a.steps) == 2 and a.stats["compiled_segments"] == 0 and b.stats["scipy_segments"] == 0
    assert_same_run(a, b, state_tol=STATE_TOL, effort_tol=EFFORT_TOL, sample_tol=SAMPLE_TOL)
    peak = max(float(np.max(s.max_abs_torque)) for s in b.steps)
    assert (peak == limit) == (limit < 100.0)  # saturated at 95 N m, not at 150
