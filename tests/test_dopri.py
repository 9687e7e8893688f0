"""lcw.sim.dopri and lcw.kernels.laws: the compiled segment integrator against the tableau's order conditions,
closed forms, Pinocchio, and the SciPy path of lcw.sim.simulate; the RHC's tracking law in both forms."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from checks import assert_same_run

import lcw
from lcw.errors import ControllerError, ModelError
from lcw.kernels.laws import closed_loop, feedback_scale
from lcw.model import LIMITS as DEFAULT_LIMITS
from lcw.model import PhysicalLimits
from lcw.model.point_mass import point_mass_model
from lcw.model.variants import sloped_walker, walker_with
from lcw.planning.reference import Reference
from lcw.planning.tracking import Tracker, TrackingLaw, TrackingLimits, TrackingSettings
from lcw.sim import FunctionController, SimulationOptions, dopri, simulate
from lcw.walks import WalkOptions, run_walk

# Both integrators hold the local error of every step at the 1e-10 level (rad, rad/s); a walk takes some
# 10^3 steps, so the two solutions may drift apart by at most ~1e3 x 1e-10 = 1e-7 (the closed loop is
# contracting: the tracking error decays at 30 rad/s and the RHC corrects the torso every step). The RHC's
# decisions see states that differ at that level and solve their QPs to ProxSuite's eps_abs = 1e-9, so the
# plans (reference coefficients) agree to ~1e-8; the torques are the reference's acceleration through a
# mass matrix of some 10 kg m^2 (eta^-2 ~ 150 1/s^2 at the last decision) plus the PD terms (Kp = 900 1/s^2
# on 1e-7 rad): ~1e-5 N m at most, and the stance force the same through M_F.
STATE_TOL = 1e-7  # rad, rad/s, s
EFFORT_TOL = 1e-5  # N m, N


# ---------------------------------------------------------------------------------------- the tableau
def _trees(order: int) -> list[tuple]:
    """Rooted trees with ``order`` vertices, each as the sorted tuple of its children's trees."""
    if order == 1:
        return [()]
    out: set[tuple] = set()

    def forests(n: int, largest: tuple | None) -> list[list[tuple]]:
        # multisets of trees with n vertices in total, in non-increasing order (no duplicates)
        if n == 0:
            return [[]]
        result = []
        for k in range(n, 0, -1):
            for t in _trees(k):
                if largest is not None and (k, t) > largest:
                    continue
                for rest in forests(n - k, (k, t)):
                    result.append([(k, t), *rest])
        return result

    for forest in forests(order - 1, None):
        out.add(tuple(sorted(t for _, t in forest)))
    return sorted(out)


def _size(tree: tuple) -> int:
    return 1 + sum(_size(c) for c in tree)


def _gamma(tree: tuple) -> int:
    return _size(tree) * math.prod(_gamma(c) for c in tree)


def _phi(tree: tuple, A: list[list[Fraction]]) -> list[Fraction]:
    """Internal-stage weights of the tree: Phi_i = prod over the children u of sum_j a_ij Phi_j(u)."""
    s = len(A)
    out = [Fraction(1)] * s
    for child in tree:
        pc = _phi(child, A)
        for i in range(s):
            out[i] *= sum((A[i][j] * pc[j] for j in range(s)), Fraction(0))
    return out


def _order_residuals(b: tuple[Fraction, ...], order: int) -> list[Fraction]:
    A = [list(row) + [Fraction(0)] * (7 - len(row)) for row in dopri.TABLEAU_A]
    return [
        sum((bi * p for bi, p in zip(b, _phi(t, A), strict=True)), Fraction(0)) - Fraction(1, _gamma(t))
        for t in _trees(order)
    ]


def test_tree_count():
    # the number of rooted trees with 1..6 vertices (OEIS A000081): the order conditions to check
    assert [len(_trees(n)) for n in range(1, 7)] == [1, 1, 2, 4, 9, 20]


def test_tableau_order_conditions():
    A, c = dopri.TABLEAU_A, dopri.TABLEAU_C
    for i, row in enumerate(A):
        assert sum(row, Fraction(0)) == c[i]  # c_i = sum_j a_ij
    assert tuple(A[6]) + (Fraction(0),) == dopri.TABLEAU_B5  # first same as last
    # 5th-order weights: all 17 conditions up to order 5, exactly, and not all of order 6
    for n in range(1, 6):
        assert all(r == 0 for r in _order_residuals(dopri.TABLEAU_B5, n)), n
    assert any(r != 0 for r in _order_residuals(dopri.TABLEAU_B5, 6))
    # embedded weights: order 4 exactly, not 5
    for n in range(1, 5):
        assert all(r == 0 for r in _order_residuals(dopri.TABLEAU_B4, n)), n
    assert any(r != 0 for r in _order_residuals(dopri.TABLEAU_B4, 5))


# ---------------------------------------------------------------------------------------- the closed loop
COEF = np.array(
    [[-0.35, 0.7, 0.05, -0.1, 0.02, 0.01, -0.005], [0.35, -0.9, 0.3, 0.1, -0.05, 0.02, 0.004]]
)  # a smooth leg reference in s (rad)


FADES = (math.inf, 0.0, 0.01)
"""The reference's continuations past its end (s): the end acceleration kept, the end velocity held at once,
the end acceleration faded (lcw.kernels.polynomial)."""


def _gains(limits=None, fade=math.inf) -> TrackingSettings:
    return TrackingSettings(limits=limits, end_fade=fade)


def _reference(coef=COEF, t0=0.0, eta=0.4) -> Reference:
    return Reference(t0, eta, coef, np.zeros((2, coef.shape[1], 0)), np.zeros(0))


def _law(
    model, coef=COEF, t0=0.0, eta=0.4, fade=math.inf, limits=None, physical=DEFAULT_LIMITS
) -> TrackingLaw:
    """The tracking law in its compiled form only (no Pinocchio tracker)."""
    return TrackingLaw(_reference(coef, t0, eta), _gains(limits, fade), physical, None, model)


def _reference_state(ref: Reference, t: float, fade: float):
    """(z, dz, ddz) of the reference as the RHC tracks it (lcw.planning.TrackingLaw.reference_state): past
    its end, the end acceleration a_e kept (fade inf, Reference.evaluate's own continuation), or
    a_e exp(-h / fade) and its integrals."""
    if math.isinf(fade) or t <= ref.t_end:
        return ref.evaluate(t)
    z_end, v_end, a_end = ref.evaluate(ref.t_end)
    h = t - ref.t_end
    if fade == 0.0:
        return z_end + v_end * h, v_end, np.zeros(2)
    e = math.exp(-h / fade)
    return z_end + v_end * h + a_end * fade * (h - fade * (1 - e)), v_end + a_end * fade * (1 - e), a_end * e


@pytest.fixture(scope="module")
def heavy_torso(walker, tmp_path_factory):
    """A controller model with the torso mass off by +20% (as in the disturbance tests)."""
    params = walker.params.replace(MT=walker.params.MT * 1.2)
    return walker_with(params, str(tmp_path_factory.mktemp("heavy")))


def test_closed_loop_matches_pinocchio(walker, heavy_torso, rng):
    # u from lcw.planning.Tracker on the controller's Pinocchio model, ddq and the stance reaction from
    # the plant's Pinocchio model: the compiled right-hand side must give the same, also after the
    # reference's end (constant-acceleration continuation, the end velocity held, the end acceleration faded).
    plant, _ = point_mass_model(walker)
    for ctrl_walker in (walker, heavy_torso):
        model, reason = point_mass_model(ctrl_walker)
        assert model is not None, reason
        tracker = Tracker(ctrl_walker, _gains())
        for fade in FADES:
            law = _law(model, fade=fade)
            ref = law.reference
            C, L = law.kernel_args()
            for _ in range(6):
                t = float(rng.uniform(0.0, 0.6))
                x = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-2.0, 2.0, 3)])
                z, v, a = _reference_state(ref, t, fade)
                u = tracker.torque(x[:3], x[3:], z, v, a)
                ddq = walker.forward_dynamics(x[:3], x[3:], u)
                f = walker.contact_force_from_acceleration(x[:3], x[3:], ddq)
                dx, u_c, f_c = closed_loop(plant.args, C, L, t, x)
                np.testing.assert_allclose(u_c, u, rtol=1e-10, atol=1e-9)
                np.testing.assert_allclose(dx[3:], ddq, rtol=1e-10, atol=1e-9)
                np.testing.assert_allclose(dx[:3], x[3:], rtol=0, atol=0)
                np.testing.assert_allclose(f_c, [f.Fx, f.Fy], rtol=1e-10, atol=1e-8)


TIGHT = (TrackingLimits(friction_margin=0.1, min_normal_force=200.0), PhysicalLimits(u_max=30.0, mu=0.4))
"""Limits that the feedforward itself often violates (lambda = 0 rows) near the reference."""
LIMITS = (TrackingLimits(), PhysicalLimits())


def test_closed_loop_with_limits_matches_the_tracker(walker, heavy_torso, rng):
    # With TrackingLimits the compiled right-hand side must give Tracker.torque's u and feedback scale
    # lambda (Pinocchio: RNEA + CRBA of the extended model, lcw.planning.Tracker.affine / feedback_scale) on
    # the controller's model, and the plant's ABA accelerations and stance reaction: near the reference
    # (small feedback, lambda = 1), farther (0 < lambda < 1), and with a feedforward that violates a limit
    # (lambda = 0; beyond the torque bound, the torque saturated at it; outside the contact's limits, the
    # nearest torque within them), before and after the reference's end, with and without the end velocity
    # held.
    plant, _ = point_mass_model(walker)
    P = plant.args
    seen = {"one": 0, "partial": 0, "zero": 0, "saturated": 0, "projected": 0}
    for ctrl_walker in (walker, heavy_torso):
        model, reason = point_mass_model(ctrl_walker)
        assert model is not None, reason
        for limits, physical in (LIMITS, TIGHT):
            tracker = Tracker(ctrl_walker, TrackingSettings(limits=limits), physical)
            for fade in FADES:
                law = _law(model, fade=fade, limits=limits, physical=physical)
                assert law.kernel_args()[1][6]  # limited
                ref = law.reference
                C, L = law.kernel_args()
                for k in range(12):
                    t = float(rng.uniform(0.0, 0.6))
                    z, v, a = _reference_state(ref, t, fade)
                    sq, sv = ((0.002, 0.02), (0.02, 0.3), (0.1, 1.0))[k % 3]  # rad, rad/s off the reference
                    x = np.concatenate(
                        [
                            z + rng.normal(0, sq, 2),
                            [rng.uniform(-0.3, 0.3)],
                            v + rng.normal(0, sv, 2),
                            [rng.uniform(-1, 1)],
                        ]
                    )
                    u = tracker.torque(x[:3], x[3:], z, v, a)
                    lam = tracker.last_scale
                    ddq = walker.forward_dynamics(x[:3], x[3:], u)
                    f = walker.contact_force_from_acceleration(x[:3], x[3:], ddq)
                    dx, u_c, f_c = closed_loop(P, C, L, t, x)
                    lam_c = feedback_scale(P, C, L, t, x)
                    assert lam_c == pytest.approx(lam, rel=0, abs=1e-9)
                    np.testing.assert_allclose(u_c, u, rtol=1e-10, atol=1e-9)
                    np.testing.assert_allclose(dx[3:], ddq, rtol=1e-10, atol=1e-9)
                    np.testing.assert_allclose(f_c, [f.Fx, f.Fy], rtol=1e-10, atol=1e-8)
                    seen["one" if lam == 1.0 else "zero" if lam == 0.0 else "partial"] += 1
                    # the actuators saturate: never beyond u_max, and exactly at it when the
                    # feedforward is beyond it
                    assert np.all(np.abs(u) <= physical.u_max)
                    seen["saturated"] += int(np.any(np.abs(u) == physical.u_max))
                    # the contact-feasible torque nearest the command: not the command's clip
                    aff = tracker.affine(x[:3], x[3:])
                    d = tracker.gains.kd * (v - x[3:5]) + tracker.gains.kp * (z - x[:2])
                    u_cmd = aff.u0 + aff.U @ (a + lam * d)
                    clip = np.clip(u_cmd, -physical.u_max, physical.u_max)
                    seen["projected"] += int(np.max(np.abs(u - clip)) > 1e-6)
    assert min(seen.values()) >= 10, seen  # every case was exercised


def test_observed_order_on_closed_form_legs(walker):
    # With the controller's model equal to the plant the legs obey e'' + Kd e' + Kp e = 0 exactly (eq. 11),
    # critically damped (Kd = 2w, Kp = w^2): z2(t) = z_ref(t) + (e0 + (de0 + w e0) t) exp(-w t). The global
    # error of fixed-step Dormand-Prince must fall as h^5, and its embedded error estimate as h^5 per step.
    pm, _ = point_mass_model(walker)
    law = _law(pm)
    C, L = law.kernel_args()
    P = pm.args
    ref = law.reference
    w = _gains().frequency
    e0 = np.array([0.05, -0.03])
    z0, v0, _ = ref.evaluate(0.0)
    x0 = np.array([*(z0 + e0), 0.1, *v0, 0.2])
    T = 0.2
    z_T = ref.evaluate(T)[0] + (e0 + w * e0 * T) * math.exp(-w * T)
    errors, estimates, hs = [], [], []
    for n in (20, 40, 80, 160):
        h = T / n
        x, _ = dopri.fixed_steps(P, C, L, 0.0, x0, h, n)
        _, est = dopri.fixed_steps(P, C, L, 0.0, x0, h, 1)
        errors.append(float(np.max(np.abs(x[:2] - z_T))))
        estimates.append(float(np.max(np.abs(est))))
        hs.append(h)
    order = np.diff(np.log(errors)) / np.diff(np.log(hs))
    est_order = np.diff(np.log(estimates)) / np.diff(np.log(hs))
    assert np.all((order > 4.7) & (order < 5.3)), order
    assert np.all((est_order > 4.6) & (est_order < 5.4)), est_order


# ---------------------------------------------------------------------------------------- test controllers
class PolynomialTracking:
    """Tracks one fixed polynomial leg reference per step (started at each step's start) with the project's
    tracker (lcw.planning.tracking on Pinocchio) through ``torque``, and offers the same law compiled."""

    def __init__(
        self, walker: lcw.Walker, coef: np.ndarray, eta: float, gains: TrackingSettings, period=None
    ):
        self.tracker = Tracker(walker, gains)
        self.coef, self.eta, self.gains, self.period = coef, eta, gains, period
        self.model = point_mass_model(walker)[0]
        self.ref: Reference | None = None

    def start_step(self, t, q, dq):
        self.ref = Reference(t, self.eta, self.coef, np.zeros((2, self.coef.shape[1], 0)), np.zeros(0))

    def next_update(self, t):
        return None if self.period is None else (math.floor(t / self.period + 1e-9) + 1) * self.period

    def update(self, t, q, dq):
        pass

    def torque(self, t, q, dq):
        z, v, a = self.ref.evaluate(t)
        return self.tracker.torque(q, dq, z, v, a)

    def law(self, t):
        return TrackingLaw(self.ref, self.gains, PhysicalLimits(), self.tracker, self.model)


class NoLaw(PolynomialTracking):
    def law(self, t):
        return None


ALPHA, T_STEP, CURV = math.pi / 8, 0.4, 1.0


def _guard_reference() -> np.ndarray:
    """q1 = -a + 2a s, q2 = a - 2a s + c T^2 s (s - 1) with s = t / T: q1 + q2 = c T^2 s (s - 1) crosses 0
    upward at s = 1 with q1 = a > q2 = -a (the construction of tests/test_hybrid.py)."""
    a, cT2 = ALPHA, CURV * T_STEP**2
    coef = np.zeros((2, 7))
    coef[0, :2] = (-a, 2 * a)
    coef[1, :3] = (a, -2 * a - cT2, cT2)
    return coef


def test_guard_event_on_the_guard(walker):
    # Started on the reference with the exact model, the legs follow it exactly: the impact is at T with
    # q = (a, -a), and the event state is on the guard to rounding.
    ctl = PolynomialTracking(walker, _guard_reference(), T_STEP, _gains(), period=0.05)
    q0 = np.array([-ALPHA, ALPHA, 0.2])
    dq0 = np.array([2 * ALPHA / T_STEP, (-2 * ALPHA - CURV * T_STEP**2) / T_STEP, 0.0])
    res = simulate(walker, ctl, q0, dq0, 1, SimulationOptions(check_contact=False, integrator="compiled"))
    assert res.ok, res.message
    assert res.stats["compiled_segments"] >= 8 and res.stats["scipy_segments"] == 0
    step = res.steps[0]
    assert step.duration == pytest.approx(T_STEP, abs=1e-9)
    np.testing.assert_allclose(step.q_pre[:2], [ALPHA, -ALPHA], atol=1e-9)
    assert abs(step.q_pre[0] + step.q_pre[1]) < 1e-14
    assert step.dq_pre[0] + step.dq_pre[1] == pytest.approx(CURV * T_STEP, abs=1e-8)  # d(q1+q2)/dt at s = 1
    tr = res.trajectory
    assert tr.t[-1] == step.duration and np.all(np.diff(tr.t) > 0)
    assert np.all(tr.q[1:-1, 0] + tr.q[1:-1, 1] < 0)  # starts and ends on the guard, no impact between


def test_fall_is_a_fall(walker):
    # No leg feedback and no leg acceleration commanded (Kp = Kd = 0, z_ref = 0): the legs keep their rates,
    # the swing foot stays above the ground (q1 + q2 = -0.5 rad), and the hip drops below 0.5 m when
    # r cos q1 = 0.5, at t = acos(0.5 / r) / dq1: both integrators must stop there with "fell".
    gains = TrackingSettings(frequency=1e-9, damping=1.0, end_fade=math.inf)  # kp, kd ~ 0
    q0, dq0 = np.array([0.0, -0.5, 0.0]), np.array([3.0, -3.0, 0.0])
    t_fall = math.acos(0.5 / walker.params.r) / 3.0
    out = {}
    for integ in ("scipy", "compiled"):
        ctl = PolynomialTracking(walker, np.zeros((2, 7)), 1.0, gains)
        res = simulate(walker, ctl, q0, dq0, 1, SimulationOptions(check_contact=False, integrator=integ))
        assert res.status == "fell", res.message
        assert "hip below 0.50 m" in res.message
        assert res.trajectory.t[-1] == pytest.approx(t_fall, abs=1e-8)
        assert walker.params.r * math.cos(res.trajectory.q[-1, 0]) == pytest.approx(0.5, abs=1e-10)
        out[integ] = res
    np.testing.assert_allclose(
        out["compiled"].trajectory.q[-1], out["scipy"].trajectory.q[-1], atol=STATE_TOL
    )


# ---------------------------------------------------------------------------------------- against SciPy
def _compare(a: lcw.SimulationResult, b: lcw.SimulationResult) -> None:
    assert_same_run(a, b, state_tol=STATE_TOL, effort_tol=EFFORT_TOL)


def test_rhc_walk_agrees_with_scipy(walker, rhc_spec):
    reps = {}
    for integ in ("scipy", "compiled"):
        opts = WalkOptions(steps=3, torso_offset=0.03, torso_rate=0.2)
        reps[integ] = run_walk(rhc_spec, walker, opts, simulation=SimulationOptions(integrator=integ))
    a, b = reps["scipy"].result, reps["compiled"].result
    assert a.ok and b.ok, (a.message, b.message)
    assert a.stats["compiled_segments"] == 0 and b.stats["scipy_segments"] == 0
    _compare(a, b)
    da, db = reps["scipy"].controller.decisions, reps["compiled"].controller.decisions
    assert len(da) == len(db)
    for x, y in zip(da, db, strict=True):
        np.testing.assert_allclose(x.p, y.p, rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    ("torso_mass_factor", "offset", "push", "status"),
    [(1.05, 0.02, 0.3, "walking"), (0.9, 0.0, 0.0, "fell")],
)
def test_wrong_model_runs_agree_with_scipy(
    walker, tmp_path, default_gait, torso_mass_factor, offset, push, status
):
    # The controller plans and tracks on a walker whose torso mass is off; the plant is the nominal one
    # (plus a push on the torso rate mid-step). "auto" must choose the compiled path, and agree with SciPy
    # on the run, on how it ends and where.
    from lcw.rhc import RHCController

    model = walker_with(walker.params.replace(MT=walker.params.MT * torso_mass_factor), str(tmp_path))
    g = default_gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += offset

    def kick(q, dq):
        return dq + np.array([0.0, 0.0, push])

    jumps = (lcw.VelocityJump(step=0, time=0.21, apply=kick),) if push else ()
    out = {}
    for integ in ("scipy", "auto"):
        ctl = RHCController(model, g)
        out[integ] = simulate(walker, ctl, q0, dq0, 2, SimulationOptions(integrator=integ, jumps=jumps))
    assert out["auto"].stats["compiled_segments"] > 0 and out["auto"].stats["scipy_segments"] == 0
    assert out["scipy"].status == status, out["scipy"].message
    assert out["auto"].message == out["scipy"].message
    _compare(out["scipy"], out["auto"])


@pytest.mark.parametrize(
    ("impulse", "push_time", "steps", "status"), [(4.5, 0.4, 1, "walking"), (4.0, 0.3, 3, "fell")]
)
def test_rhc_with_limits_after_a_push_agrees_with_scipy(
    walker, default_gait, impulse, push_time, steps, status
):
    # rhc2 with the contact- and torque-aware tracking and the end velocity held (the "hold limits" variant
    # of docs/ablations.md), pushed forward at the hip by 4.5 N s at 0.4 s or 4 N s at 0.3 s: the feedback is
    # scaled down after the push (lambda < 1, recorded on the SciPy run's tracker; at 0.3 s down to 0, and the
    # walker falls in step 1, its stance foot held by the contact-feasible torque). The compiled integrator
    # must take every segment and give the same steps, samples and end as SciPy. (Not 4 N s at 0.4 s: there
    # the impact comes 1e-13 s before 0.8 s in one run and after it in the other, and their sample grids
    # differ by one sample; and 3 steps on, the decision at 1.52 s is on the edge between a new plan and
    # "kept previous plan", see docs/concepts/reproducibility.md.)
    from lcw.analysis.disturbances import Push
    from lcw.rhc import FreeStepEnd, RHCController, RHCSettings, TwoStepHorizon

    settings = RHCSettings(
        horizon=TwoStepHorizon(), step_end=FreeStepEnd(), tracking=TrackingSettings(limits=TrackingLimits())
    )
    g = default_gait
    jumps = (Push("hip", impulse, step=0, time=push_time).jump(walker),)
    out, scales = {}, []
    for integ in ("scipy", "compiled"):
        ctl = RHCController(walker, g, settings)
        if integ == "scipy":
            inner = ctl.model.shared.tracker.feedback_scale

            def recorded(*args, _inner=inner):
                scales.append(_inner(*args))
                return scales[-1]

            ctl.model.shared.tracker.feedback_scale = (
                recorded  # an instance attribute: the tracker's type is unchanged
            )
        out[integ] = simulate(
            walker, ctl, g.q_plus, g.dq_plus, steps, SimulationOptions(integrator=integ, jumps=jumps)
        )
    a, b = out["scipy"], out["compiled"]
    assert a.status == status, a.message
    assert b.message == a.message
    assert min(scales) < 0.95 and max(scales) == 1.0  # the scaling was active on part of the run
    assert b.stats["compiled_segments"] > 0 and b.stats["scipy_segments"] == 0
    assert a.stats["compiled_segments"] == 0
    _compare(a, b)


@pytest.mark.parametrize("integrator", ["compiled", "scipy"])
def test_grazing_touchdown_is_an_impact(walker, tmp_path, default_gait, integrator):
    # With the torso mass 5% light in the controller's model and the torso 0.02 rad off, the swing foot
    # grazes the ground at the planned step end: q1 + q2 (q1 > q2) rises to ~+3e-4 rad for ~4 ms and falls
    # back. That touchdown is an impact. (SciPy's DOP853 steps of ~10 ms straddle it and see no sign change
    # at their ends; the SciPy path finds it at the 2 ms samples. Without that check the run went on with
    # the foot ~0.1 mm under the ground and slipped at t = 0.822 s.)
    from lcw.rhc import RHCController

    model = walker_with(walker.params.replace(MT=walker.params.MT * 0.95), str(tmp_path))
    g = default_gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += 0.02
    res = simulate(walker, RHCController(model, g), q0, dq0, 1, SimulationOptions(integrator=integrator))
    assert res.ok, res.message
    assert res.stats[f"{integrator}_segments"] > 0
    step = res.steps[0]
    assert abs(step.q_pre[0] + step.q_pre[1]) < 1e-12 and step.q_pre[0] > step.q_pre[1]
    assert step.dq_pre[0] + step.dq_pre[1] > 0  # coming down
    # on the final approach (from when the foot ahead is first above the ground: it passes the ground
    # level after mid-stance, retracted) it stays above the ground until the impact
    tr = res.trajectory
    height = tr.q[:, 0] + tr.q[:, 1]  # < 0: above the ground, when ahead (q1 > q2)
    first = np.flatnonzero((tr.q[:, 0] > tr.q[:, 1]) & (height < 0.0))[0]
    assert tr.t[-1] - tr.t[first] > 0.2
    assert np.all(height[first:-1] < 0.0) and np.all(tr.q[first:, 0] > tr.q[first:, 1])


# ---------------------------------------------------------------------------------------- choosing the path
def test_function_controllers_use_scipy(walker):
    res = simulate(
        walker, lcw.passive(), [-0.3, 0.3, 0.0], [1.5, -1.0, 0.0], 1, SimulationOptions(check_contact=False)
    )
    assert res.stats["scipy_segments"] >= 1 and res.stats["compiled_segments"] == 0


def test_compiled_without_a_law_is_an_error(walker):
    ctl = FunctionController(lambda t, q, dq: np.zeros(2))
    with pytest.raises(ControllerError, match="hands over its law"):
        simulate(walker, ctl, [-0.3, 0.3, 0.0], [1.5, -1.0, 0.0], 1, SimulationOptions(integrator="compiled"))
    none = NoLaw(walker, _guard_reference(), T_STEP, _gains())
    with pytest.raises(ControllerError, match="gave no law with a compiled form"):
        simulate(
            walker, none, [-0.3, 0.3, 0.0], [1.5, -1.0, 0.0], 1, SimulationOptions(integrator="compiled")
        )
    # "auto" falls back to SciPy for such a controller
    res = simulate(
        walker, none, [-ALPHA, ALPHA, 0.2], [2.0, -2.0, 0.0], 1, SimulationOptions(check_contact=False)
    )
    assert res.stats["compiled_segments"] == 0 and res.stats["scipy_segments"] >= 1


def test_compiled_needs_a_point_mass_plant(walker, inertia_walker):
    plant = inertia_walker
    ctl = PolynomialTracking(walker, _guard_reference(), T_STEP, _gains())
    q0, dq0 = [-ALPHA, ALPHA, 0.2], [2.0, -2.0, 0.0]
    with pytest.raises(ModelError, match="point-mass"):
        simulate(plant, ctl, q0, dq0, 1, SimulationOptions(integrator="compiled"))
    res = simulate(plant, ctl, q0, dq0, 1, SimulationOptions(check_contact=False))
    assert res.stats["compiled_segments"] == 0


@pytest.mark.parametrize("slope", [0.02, -0.02])
def test_sloped_plant_runs_compiled_and_agrees_with_scipy(walker, rhc_spec, slope):
    # On a slope the plant's gravity is tilted in the slope's frame; the point-mass kernels carry it, so
    # "auto" integrates compiled and agrees with SciPy's DOP853 on Pinocchio (the controller plans on level
    # ground: for it the slope is an unknown disturbance).
    plant = sloped_walker(slope)
    g = rhc_spec.gait
    out = {}
    for integ in ("scipy", "auto"):
        ctl = rhc_spec.build(walker)
        out[integ] = simulate(plant, ctl, g.q_plus, g.dq_plus, 2, SimulationOptions(integrator=integ))
    assert out["auto"].stats["compiled_segments"] > 0 and out["auto"].stats["scipy_segments"] == 0
    assert out["auto"].status == out["scipy"].status and out["auto"].message == out["scipy"].message
    _compare(out["scipy"], out["auto"])


def test_integrator_option_is_checked():
    with pytest.raises(ValueError, match="integrator"):
        SimulationOptions(integrator="rk4")


def test_rhc_law_is_its_torque(walker, default_gait, rng):
    # The RHC's law in its compiled form gives the RHC's own torque (Pinocchio tracker) at any state, before
    # and after the planned impact, with each continuation past the end, with and without tracker limits
    # (then also the tracker's feedback scale).
    from dataclasses import replace

    from lcw.rhc import RHCController, RHCSettings

    g = default_gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += 0.02
    plant = point_mass_model(walker)[0].args
    seen = set()
    for limits, physical in ((None, PhysicalLimits()), LIMITS, TIGHT):
        for fade in FADES:
            settings = replace(
                RHCSettings(limits=physical), tracking=TrackingSettings(limits=limits, end_fade=fade)
            )
            ctl = RHCController(walker, g, settings)
            ctl.start_step(0.0, q0, dq0)
            law = ctl.law(0.0)
            assert isinstance(law, TrackingLaw) and law.settings.end_fade == fade
            C, L = law.kernel_args()
            assert L[5] == fade and L[6] == (limits is not None)
            if limits is not None:
                assert L[7:] == (
                    physical.u_max,
                    physical.mu - limits.friction_margin,
                    limits.min_normal_force,
                    limits.projection,
                )
            for t in (0.0, 0.3, g.step_time + 0.05):
                for spread in (0.01, 0.05):
                    x = np.concatenate([q0 + rng.normal(0, spread, 3), dq0 + rng.normal(0, 10 * spread, 3)])
                    ctl.model.shared.tracker.last_scale = math.nan
                    u = ctl.torque(t, x[:3], x[3:])
                    _, u_c, _ = closed_loop(plant, C, L, t, x)
                    np.testing.assert_allclose(u_c, u, rtol=1e-10, atol=1e-9)
                    lam_c = feedback_scale(plant, C, L, t, x)
                    if limits is None:
                        assert lam_c == 1.0
                    else:
                        assert lam_c == pytest.approx(ctl.model.shared.tracker.last_scale, rel=0, abs=1e-9)
                        seen.add(lam_c == 1.0)
    assert seen == {True, False}  # the scale was active at some states, not at others


def test_tracking_law_needs_a_form(walker):
    pm = point_mass_model(walker)[0]
    ref = _reference()
    with pytest.raises(ControllerError, match="needs a Pinocchio tracker or a point-mass model"):
        TrackingLaw(ref, _gains(), PhysicalLimits(), None, None)
    only_python = TrackingLaw(ref, _gains(), PhysicalLimits(), Tracker(walker), None)
    assert only_python.kernel_args() is None
    both = TrackingLaw(ref, _gains(), PhysicalLimits(), Tracker(walker), pm)
    x = np.array([-0.3, 0.3, 0.5, 1.0, -1.0, 0.2])
    # the compiled-only law's torque is its kernel's; it equals the Pinocchio tracker's
    np.testing.assert_allclose(
        _law(pm).torque(0.1, x[:3], x[3:]), both.torque(0.1, x[:3], x[3:]), rtol=1e-10, atol=1e-9
    )


# ---------------------------------------------------------------------------------------- check instants
class _EveryInstant:
    """A controller without its ``checks``: the simulator calls it at every instant it returns, one segment
    each (as it does a controller that does not say what it checks for)."""

    def __init__(self, inner):
        self.inner = inner

    def start_step(self, t, q, dq):
        self.inner.start_step(t, q, dq)

    def next_update(self, t):
        return self.inner.next_update(t)

    def update(self, t, q, dq):
        self.inner.update(t, q, dq)

    def torque(self, t, q, dq):
        return self.inner.torque(t, q, dq)

    def law(self, t):
        return self.inner.law(t)


@pytest.mark.parametrize(
    ("point", "impulse", "time"),
    [
        ("torso", 8.0, 0.3),  # the check finds every plan falling: the rescue holds the step
        ("hip", 10.0, 0.5),  # the check decides at once
        ("hip", -10.0, 61 * 0.005),  # on a check instant of the step (the push first, then the check)
    ],
)
def test_compiled_check_instants_take_the_steps_of_one_segment_per_instant(walker, point, impulse, time):
    # The default controller (a PlanCheck every 5 ms) after a push: its check instants passed by the compiled
    # integrator against the same walk called at every instant. The same steps exactly: every record, sample
    # and decision bit for bit, the same right-hand side evaluations and accepted steps, in far fewer calls.
    from lcw.analysis.disturbances import Push
    from lcw.analysis.section import from_section
    from lcw.controllers import controller

    spec = controller("default", walker)
    q, dq = from_section(spec.orbit(walker).z)
    opts = SimulationOptions(jumps=(Push(point, impulse, step=1, time=time).jump(walker),))
    runs = []
    for wrap in (lambda c: c, _EveryInstant):
        ctl = spec.build(walker)
        runs.append((ctl, simulate(walker, wrap(ctl), q, dq, 3, opts)))
    (ca, a), (cb, b) = runs
    assert a.status == b.status and a.message == b.message and len(a.steps) == len(b.steps) > 1
    assert len(a.jumps) == len(b.jumps) == 1
    for sa, sb in zip(a.steps, b.steps, strict=True):
        for name, value in vars(sa).items():
            assert np.array_equal(value, getattr(sb, name)), name
    for name, value in vars(a.trajectory).items():
        assert np.array_equal(value, getattr(b.trajectory, name)), name
    la, lb = ca.log, cb.log
    assert [d.t for d in la.decisions] == [d.t for d in lb.decisions]
    assert [d.t for d in la.checks] == [d.t for d in lb.checks]
    assert la.triggered == lb.triggered and la.rescues == lb.rescues
    assert [d.p.tolist() for d in la.decisions] == [d.p.tolist() for d in lb.decisions]
    assert ca.log.checks  # the compiled check fired: a check's decision was made
    for key in ("rhs_evaluations", "integration_steps", "scipy_segments"):
        assert a.stats[key] == b.stats[key], key
    assert 4 * a.stats["compiled_segments"] < b.stats["compiled_segments"]


def test_check_instants_are_checked():
    from lcw.sim import CheckInstants

    ref = (np.zeros((2, 3)), 0.0, 0.8, 0.01)
    ok = CheckInstants(np.array([0.1, 0.2]), np.array([[0.02, 0.2], [math.inf, math.inf]]), ref, 0.3)
    assert ok.times.shape == (2,) and ok.kernel_args()[2][3] == 0.01
    bad = [
        (dict(times=np.array([0.2, 0.1])), "times must be increasing"),
        (dict(times=np.array([0.1, math.nan])), "times must be increasing"),
        (dict(until=0.2), "before until"),
        (dict(thresholds=np.array([[0.02, 0.2]])), "thresholds must be"),
        (dict(thresholds=np.array([[0.02, -0.2], [0.0, 0.0]])), "thresholds must be"),
        (dict(thresholds=np.array([[0.02, math.nan], [0.0, 0.0]])), "thresholds must be"),
        (dict(reference=(np.zeros(3), 0.0, 0.8, 0.01)), "reference must be"),
        (dict(reference=(np.zeros((2, 3)), 0.0, 0.0, 0.01)), "eta > 0"),
        (dict(reference=(np.zeros((2, 3)), 0.0, 0.8, -0.01)), "end fade"),
        (dict(reference=(np.zeros((2, 3)), 0.0, 0.8, math.nan)), "end fade"),
    ]
    base = dict(times=ok.times, thresholds=ok.thresholds, reference=ref, until=0.3)
    for change, message in bad:
        with pytest.raises(ControllerError, match=f"CheckInstants.*{message}"):
            CheckInstants(**{**base, **change})
