"""psi, psi+ (eqs. 17-19), one conformance suite run against both backends (lcw.planning.prediction): the
prediction equals a closed-loop simulation under ideal tracking, RK4 converges at fourth order, the
forward-sensitivity Jacobian equals finite differences, the disturbance is an external torque on the torso,
a hopeless torso falls; and the two backends agree field by field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lcw import FunctionController, SimulationOptions, simulate
from lcw.errors import ControllerError
from lcw.model.point_mass import TORSO
from lcw.planning.prediction import PredictorSettings, make_predictor
from lcw.planning.reference import ReferenceFamily
from lcw.planning.tracking import Tracker


def _reference(gait, p, family=None):
    family = family or ReferenceFamily()
    return family.build(
        0.0, gait.step_time, gait.q_plus[:2], gait.dq_plus[:2], None, gait.z2_final, gait.dz2_final, p
    )


BACKENDS = ["compiled", "pinocchio"]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("p", [np.zeros(4), np.array([0.02, -0.03, 0.2, -0.1])])
def test_prediction_equals_closed_loop_simulation_under_ideal_tracking(walker, default_gait, p, backend):
    g = default_gait
    ref = _reference(g, p)
    torso = np.array([g.q_plus[2] + 0.01, g.dq_plus[2] - 0.05])
    pred = make_predictor(walker, PredictorSettings(max_step=0.005, backend=backend)).predict(
        ref, torso, sensitivity=False
    )
    tracker = Tracker(walker)
    ctl = FunctionController(lambda t, q, dq: tracker.torque(q, dq, *ref.evaluate(t)))
    q0 = np.array([g.q_plus[0], g.q_plus[1], torso[0]])
    dq0 = np.array([g.dq_plus[0], g.dq_plus[1], torso[1]])
    res = simulate(walker, ctl, q0, dq0, 1, SimulationOptions(check_contact=False))
    assert res.ok
    step = res.steps[0]
    assert step.duration == pytest.approx(ref.eta, abs=1e-7)  # the impact comes when the plan says
    np.testing.assert_allclose(pred.torso_minus, [step.q_pre[2], step.dq_pre[2]], atol=1e-6)
    np.testing.assert_allclose(pred.torso_plus, [step.q_post[2], step.dq_post[2]], atol=1e-6)
    # the planned torques and forces are those of the simulation at the sample instants
    traj = res.trajectory
    for t, u, f in zip(pred.sample_t[:-1], pred.sample_u[:-1], pred.sample_force[:-1], strict=True):
        i = int(np.argmin(np.abs(traj.t - t)))
        if abs(traj.t[i] - t) < 1e-9:
            np.testing.assert_allclose(traj.u[i], u, atol=1e-4)
            np.testing.assert_allclose(traj.force[i], f, atol=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rk4_converges_at_fourth_order(walker, default_gait, backend):
    g = default_gait
    ref = _reference(g, np.array([0.02, -0.03, 0.2, -0.1]))
    torso = np.array([g.q_plus[2], g.dq_plus[2]])
    fine = make_predictor(walker, PredictorSettings(max_step=0.0005, backend=backend)).predict(
        ref, torso, sensitivity=False
    )
    errs, steps = [], []
    for h in (0.02, 0.01):
        pr = make_predictor(walker, PredictorSettings(max_step=h, backend=backend)).predict(
            ref, torso, sensitivity=False
        )
        errs.append(np.max(np.abs(pr.torso_minus - fine.torso_minus)))
        steps.append(pr.rk4_steps)
    expected = (steps[1] / steps[0]) ** 4  # error ~ h^4
    assert 0.7 * expected < errs[0] / errs[1] < 1.3 * expected


@pytest.mark.parametrize("delta", [0.0, -3.0])
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "family", [ReferenceFamily(), ReferenceFamily(bump_joints=(0,), end_parameters=True)]
)
def test_sensitivities_match_finite_differences(walker, default_gait, family, backend, delta, rng):
    """delta (N m) != 0: with a disturbance torque on the unactuated row, and its direction (last)."""
    g = default_gait
    p = rng.normal(0.0, 0.05, family.dimension)
    ref = _reference(g, p, family)
    torso = np.array([g.q_plus[2] + 0.01, g.dq_plus[2] + 0.05])
    pr = make_predictor(walker, PredictorSettings(max_step=0.005, backend=backend))
    with_delta = delta != 0.0
    pred = pr.predict(
        ref,
        torso,
        sensitivity=True,
        initial_sensitivity=True,
        include_start=True,
        disturbance=delta,
        disturbance_sensitivity=with_delta,
    )
    assert not pred.fell
    n = family.dimension
    for j in range(n + 2 + with_delta):
        h = 1e-6 if j < n + 2 else 1e-4  # rad, rad/s; N m
        dp = np.zeros(n)
        dx = np.zeros(2)
        dd = 0.0
        if j < n:
            dp[j] = h
        elif j < n + 2:
            dx[j - n] = h
        else:
            dd = h
        plus = pr.predict(
            ref.with_parameters(p + dp),
            torso + dx,
            sensitivity=False,
            include_start=True,
            disturbance=delta + dd,
        )
        minus = pr.predict(
            ref.with_parameters(p - dp),
            torso - dx,
            sensitivity=False,
            include_start=True,
            disturbance=delta - dd,
        )
        fd = lambda a, b, h=h: (a - b) / (2 * h)  # noqa: E731
        np.testing.assert_allclose(
            pred.d_torso_minus[:, j], fd(plus.torso_minus, minus.torso_minus), rtol=1e-5, atol=1e-6
        )
        np.testing.assert_allclose(
            pred.d_torso_plus[:, j], fd(plus.torso_plus, minus.torso_plus), rtol=1e-5, atol=1e-6
        )
        np.testing.assert_allclose(
            pred.d_post[:, j],
            fd(
                np.concatenate([plus.impact.q_plus, plus.impact.dq_plus]),
                np.concatenate([minus.impact.q_plus, minus.impact.dq_plus]),
            ),
            rtol=1e-5,
            atol=1e-6,
        )
        np.testing.assert_allclose(
            pred.sample_du[:, :, j], fd(plus.sample_u, minus.sample_u), rtol=1e-5, atol=1e-4
        )
        np.testing.assert_allclose(
            pred.sample_dforce[:, :, j], fd(plus.sample_force, minus.sample_force), rtol=1e-5, atol=1e-4
        )


@pytest.mark.parametrize("delta", [0.0, -3.0])
@pytest.mark.parametrize("first", [True, False])
@pytest.mark.parametrize(
    "family", [ReferenceFamily(), ReferenceFamily(bump_joints=(0, 1), end_parameters=True)]
)
def test_compiled_backend_equals_the_pinocchio_reference_implementation(
    walker, default_gait, family, first, delta, rng
):
    """The Numba loop on point masses (lcw.planning.prediction.compiled) and the Python loop on Pinocchio give
    the same prediction, field by field (delta != 0: with a disturbance torque (N m) and its direction)."""
    g = default_gait
    a0 = None if first else np.array([1.5, -2.0])  # rad/s^2: a later decision continues an acceleration
    ref = family.build(
        0.1,
        g.step_time - 0.1,
        g.q_plus[:2],
        g.dq_plus[:2],
        a0,
        g.z2_final,
        g.dz2_final,
        rng.normal(0.0, 0.05, family.dimension),
    )
    torso = np.array([g.q_plus[2] - 0.02, g.dq_plus[2] + 0.1])
    preds = {}
    for backend in ("compiled", "pinocchio"):
        pr = make_predictor(walker, PredictorSettings(max_step=0.01, backend=backend))
        assert pr.backend == backend
        preds[backend] = pr.predict(
            ref,
            torso,
            initial_sensitivity=True,
            include_start=first,
            disturbance=delta,
            disturbance_sensitivity=delta != 0.0,
        )
    fast, slow = preds["compiled"], preds["pinocchio"]
    assert fast.rk4_steps == slow.rk4_steps and not fast.fell and not slow.fell
    for f in dataclasses.fields(slow):
        a, b = getattr(fast, f.name), getattr(slow, f.name)
        if not isinstance(b, np.ndarray):
            continue
        assert a.shape == b.shape, f.name
        # d_post and d_torso_plus (rows of d_post) go through central differences (step 1e-6) of the
        # impact map: their round-off (~1e-16 / 1e-6 relative) is the only difference there
        tol = 1e-7 if f.name in ("d_post", "d_torso_plus") else 1e-9
        np.testing.assert_allclose(a, b, rtol=tol, atol=tol, err_msg=f.name)
    for name in ("dqe_plus", "impulse", "trailing_foot_velocity", "dq_plus"):
        np.testing.assert_allclose(
            getattr(fast.impact, name), getattr(slow.impact, name), rtol=1e-10, atol=1e-12
        )


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_disturbance_is_an_external_torque_on_the_torso(walker, default_gait, backend):
    """delta is a pure torque on the torso body: in the paper's absolute angles the generalized force
    (0, 0, delta), so ``a^T (M ddq + N + G) = delta`` (a = (1, 1, 1)). Independent integration (SciPy
    DOP853 on the model's M and N + G): the legs exactly on the reference, the hip torques u and ddq3
    solved from ``M ddq + N + G = S u + (0, 0, delta)``. The prediction's torso, its hip torques at the
    samples and :meth:`TorsoPredictor.torso_at` mid-step must equal it."""
    g = default_gait
    ref = _reference(g, np.array([0.02, -0.03, 0.2, -0.1]))
    torso = np.array([g.q_plus[2], g.dq_plus[2]])
    delta = 6.0  # N m
    S = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])

    def solve(t, y):  # (u1, u2, ddq3) with the legs on the reference
        z, v, acc = ref.evaluate(t)
        q, dq = np.array([z[0], z[1], y[0]]), np.array([v[0], v[1], y[1]])
        M = walker.mass_matrix(q)
        rhs = np.array([0.0, 0.0, delta]) - walker.bias(q, dq) - M[:, :2] @ acc
        return np.linalg.solve(np.column_stack([-S, M[:, 2]]), rhs)

    sol = solve_ivp(
        lambda t, y: [y[1], solve(t, y)[2]],
        (ref.t0, ref.t_end),
        torso,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        dense_output=True,
    )
    assert sol.success
    pr = make_predictor(walker, PredictorSettings(max_step=0.005, backend=backend))
    pred = pr.predict(ref, torso, sensitivity=False, disturbance=delta)
    np.testing.assert_allclose(pred.torso_minus, sol.y[:, -1], atol=1e-6)  # rad, rad/s
    free = pr.predict(ref, torso, sensitivity=False)
    assert np.max(np.abs(free.torso_minus - pred.torso_minus)) > 1e-2  # the torque matters
    for t, u in zip(pred.sample_t, pred.sample_u, strict=True):
        np.testing.assert_allclose(u, solve(t, sol.sol(t))[:2], atol=1e-4)  # N m
    t_mid = ref.t0 + 0.37 * ref.eta
    x, J = pr.torso_at(ref, torso, ref.t0, t_mid, delta)
    np.testing.assert_allclose(x, sol.sol(t_mid), atol=1e-6)
    h = 1e-3  # N m
    xp, _ = pr.torso_at(ref, torso, ref.t0, t_mid, delta + h)
    xm, _ = pr.torso_at(ref, torso, ref.t0, t_mid, delta - h)
    np.testing.assert_allclose(J, (xp - xm) / (2 * h), rtol=1e-6, atol=1e-12)
    # from a later start on the same reference: the same state at the end
    t_a = ref.t0 + 0.2 * ref.eta
    x_a, _ = pr.torso_at(ref, torso, ref.t0, t_a, delta)
    x_end, _ = pr.torso_at(ref, x_a, t_a, ref.t_end, delta)
    np.testing.assert_allclose(x_end, sol.y[:, -1], atol=1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_hopeless_torso_is_predicted_to_fall(walker, default_gait, backend):
    g = default_gait
    pr = make_predictor(walker, PredictorSettings(max_step=0.005, backend=backend))
    pred = pr.predict(_reference(g, np.zeros(4)), np.array([g.q_plus[2], g.dq_plus[2] + 5.0]))
    assert pred.fell
    assert pred.impact is None


def test_settings_are_validated():
    with pytest.raises(ControllerError, match="max_step"):
        PredictorSettings(max_step=0.0)
    with pytest.raises(ControllerError, match="samples"):
        PredictorSettings(samples=0)


def test_torso_states_at_equals_torso_at_on_each_model_bit_for_bit(walker, default_gait):
    """The estimate's fast path (one compiled call for several point-mass models,
    :meth:`CompiledPredictor.torso_states_at`) against its plain reference, one :meth:`torso_at` per model:
    the same numbers exactly, a fall where that model falls (over the whole step the 7 kg torso does),
    nothing outside the reference."""
    g = default_gait
    pr = make_predictor(walker, PredictorSettings(backend="compiled"))
    base = pr.model
    models = [
        base,
        base.with_slope(0.03),
        base.with_mass(TORSO, 12.5).with_slope(-0.02),
        base.with_mass(TORSO, 7.0),
    ]
    ref = _reference(g, np.array([0.02, -0.03, 0.2, -0.1]))
    torso = np.array([g.q_plus[2] + 0.01, g.dq_plus[2] - 0.05])
    t_a = ref.t0 + 0.2 * ref.eta
    later = pr.torso_at(ref, torso, ref.t0, t_a)[0]
    fell = []
    for x0, t0, t1, delta in (
        (torso, ref.t0, ref.t0 + 0.37 * ref.eta, 0.0),
        (later, t_a, ref.t_end, 2.0),
        (torso, ref.t0, ref.t_end, -3.0),
    ):
        states = pr.torso_states_at(models, ref, x0, t0, t1, delta)
        for model, state in zip(models, states, strict=True):
            plain = pr.with_model(model).torso_at(ref, x0, t0, t1, delta)
            assert (state is None) == (plain is None)
            if plain is not None:
                np.testing.assert_array_equal(state, plain[0])
            fell.append(plain is None)
    assert fell == [False] * 11 + [True]
    assert pr.torso_states_at(models, ref, torso, ref.t0, ref.t_end + 0.1) == [None] * len(models)


@pytest.mark.parametrize("backend", BACKENDS)
def test_torso_state_at_is_the_state_of_torso_at_bit_for_bit(walker, default_gait, backend):
    """The state estimate's fast path (:meth:`torso_state_at`, on the compiled backend one model of
    :meth:`torso_states_at`) against its plain reference, the state :meth:`torso_at` gives: the same numbers
    exactly, None where that falls or the interval is outside the reference."""
    g = default_gait
    pr = make_predictor(walker, PredictorSettings(backend=backend))
    ref = _reference(g, np.array([0.02, -0.03, 0.2, -0.1]))
    torso = np.array([g.q_plus[2] + 0.01, g.dq_plus[2] - 0.05])
    for t0, t1, delta in (
        (ref.t0, ref.t0 + 0.1, 0.0),
        (ref.t0 + 0.3, ref.t0 + 0.42, 1.5),
        (ref.t0, ref.t_end, -3.0),
    ):
        plain = pr.torso_at(ref, torso, t0, t1, delta)
        fast = pr.torso_state_at(ref, torso, t0, t1, delta)
        assert plain is not None and fast is not None
        np.testing.assert_array_equal(fast, plain[0])
    assert pr.torso_state_at(ref, np.array([g.q_plus[2], g.dq_plus[2] + 5.0]), ref.t0, ref.t_end) is None
    assert pr.torso_state_at(ref, torso, ref.t0, ref.t_end + 0.1) is None
