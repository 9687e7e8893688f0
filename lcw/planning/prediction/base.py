"""The torso prediction psi and psi+ of eqs. (17)-(19), with exact forward sensitivities in p.

Under perfect tracking of a leg reference z2_ref(t) (:mod:`lcw.planning.reference`), the torso obeys the row
of eq. (1) the inputs do not enter (:mod:`lcw.model.dynamics`): ``a^T (M ddq + N + G) = 0`` with
``ddq = (ddz2_ref, ddq3)``, i.e. the angular momentum about the stance foot changes only by the gravity
torque. This is the exact form of eq. (16) for the Pinocchio model; it is affine in ddq3::

    ddq3 = -(a^T M[:, :2] ddz2_ref + a^T (N + G)) / (a^T M[:, 2]),     a^T M[:, 2] > 0.

:meth:`Predictor.predict` integrates (q3, dq3) with a fixed-step classical RK4 from the present torso
state to the planned impact time tau + eta (psi, eq. 18), then applies the impact map of eqs. (7)-(10) to
the planned pre-impact state (z2_ref, S1) (psi+, eq. 19).

Offset-free prediction (the paper's future work, docs/estimation.md): with a constant disturbance torque
delta (N m) on the unactuated row, ``a^T (M ddq + N + G) = delta``, i.e. ``ddq3 = (delta - f0) / slope``
with ``f0`` the row at ddq3 = 0 and ``slope = a^T M[:, 2]``. delta stands for whatever the controller's
model misses in the angular-momentum balance about the stance foot (a torso-mass error, a ground slope,
an external torque on the torso); delta = 0 is eq. (16) as written. delta can be one more sensitivity
direction: ``d(ddq3)/d(delta) = 1 / slope`` plus the state terms, propagated by the same RK4.

Linearization (how dpsi+/dp is computed): forward sensitivity equations of the same ODE, integrated by the
same RK4 alongside it (so they are the exact derivative of the discrete prediction), with the partials of
``a^T (M ddq + N + G)`` from Pinocchio's ``computeRNEADerivatives``; the reference is affine in p so its
partials are exact. The impact map is differentiated by central finite differences (step 1e-6)
(:meth:`Predictor.impact_jacobian`). The tests check the whole Jacobian against finite differences of
:meth:`Predictor.predict`.

Along the way the prediction records, at sample instants of the planned step, the hip torques the plan
needs (rows 0-1 of ``M ddq + N + G``, since S = [[1, 0], [0, 1], [-1, -1]]), the stance-foot reaction
(F_x, F_y) and their p-derivatives: the RHC's QP linearizes its constraints with them.

Two backends compute the same prediction behind one interface (:class:`TorsoPredictor`): the reference
implementation, a Python RK4 loop over Pinocchio's RNEA and its derivatives
(:class:`lcw.planning.prediction.pinocchio.PinocchioPredictor`), and the same arithmetic on the walker's
point masses in one Numba call (:class:`lcw.planning.prediction.compiled.CompiledPredictor`, about 50x
faster). :func:`lcw.planning.prediction.make_predictor` chooses between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.model.impact import ImpactResult
from lcw.planning.reference import Reference

BACKENDS = ("auto", "compiled", "pinocchio")
"""Values of :attr:`PredictorSettings.backend`."""


@dataclass(frozen=True)
class PredictorSettings:
    """Resolution of the prediction.

    Attributes:
        max_step: largest RK4 step (s); the step count over a horizon eta is ``samples * k`` with the
            smallest k for which ``eta / (samples k) <= max_step``. 0.01 s is the RHC's; the gait design
            finds its orbit at 0.005 s (:data:`lcw.gait.DESIGN_PREDICTION`).
        samples: number of constraint sample instants over the horizon (the last one is the planned
            impact instant).
        impact_fd_step: central finite-difference step of the impact-map derivative (rad, rad/s).
        fall_angle: a predicted torso angle beyond this magnitude (rad from vertical) stops the
            integration and marks the prediction as fallen (the simulator's fall is the torso below the
            hip, |q3| = pi/2).
        backend: ``"pinocchio"``: the reference implementation, a Python RK4 loop over Pinocchio's RNEA
            and its derivatives (:mod:`lcw.model.dynamics`) and :meth:`lcw.model.Walker.impact`;
            ``"compiled"``: the same arithmetic on the walker's point masses in one Numba call
            (:mod:`lcw.kernels.point_mass`, about 50x faster), which must agree with Pinocchio on the walker
            (checked when the predictor is built, else :class:`lcw.errors.ModelError`); ``"auto"``: compiled
            when it agrees, else Pinocchio (e.g. a URDF whose links carry rotational inertia).
    """

    max_step: float = 0.01
    samples: int = 24
    impact_fd_step: float = 1e-6
    fall_angle: float = 1.52
    backend: str = "auto"

    def __post_init__(self) -> None:
        if not (self.max_step > 0 and math.isfinite(self.max_step)):
            raise ControllerError(f"max_step must be a positive number of s, got {self.max_step}")
        if self.samples < 1:
            raise ControllerError(f"samples must be >= 1, got {self.samples}")
        if not self.impact_fd_step > 0:
            raise ControllerError(f"impact_fd_step must be > 0, got {self.impact_fd_step}")
        if not 0 < self.fall_angle < math.pi:
            raise ControllerError(f"fall_angle must be in (0, pi) rad, got {self.fall_angle}")
        if self.backend not in BACKENDS:
            raise ControllerError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")


@dataclass(frozen=True)
class Prediction:
    """psi (eq. 18), psi+ (eq. 19) and what the plan needs along the step.

    ``n`` below is the number of sensitivity directions: the n_p entries of p, then (if requested) the
    two initial torso coordinates (q3, dq3), then (if requested) the disturbance delta (N m).

    Attributes:
        t_end: planned impact time (s).
        q_minus, dq_minus: planned state just before impact (rad, rad/s).
        torso_minus: psi = (q3, dq3) just before impact; d_torso_minus: (2, n) its derivative.
        torso_plus: psi+ = (q3, dq3) just after impact (relabeled); d_torso_plus: (2, n).
        d_post: (6, n) derivative of the whole post-impact state (q+, dq+) (relabeled).
        impact: the impact map at (q_minus, dq_minus) (impulse, trailing-foot lift-off, relabeled state).
        sample_t: (k,) sample instants (s); sample_q, sample_dq, sample_ddq: (k, 3) planned state.
        sample_u: (k, 2) hip torques of the plan (N m); sample_du: (k, 2, n).
        sample_force: (k, 2) stance-foot reaction (F_x, F_y) (N); sample_dforce: (k, 2, n).
        sample_dz2, sample_dv2: (k, 2, n) derivatives of the planned leg angles and rates.
        fell: True if the predicted torso passed ``fall_angle`` (all other fields are then meaningless).
        rk4_steps: RK4 steps used.
    """

    t_end: float
    q_minus: np.ndarray
    dq_minus: np.ndarray
    torso_minus: np.ndarray
    d_torso_minus: np.ndarray
    torso_plus: np.ndarray
    d_torso_plus: np.ndarray
    d_post: np.ndarray
    impact: ImpactResult | None
    sample_t: np.ndarray
    sample_q: np.ndarray
    sample_dq: np.ndarray
    sample_ddq: np.ndarray
    sample_u: np.ndarray
    sample_du: np.ndarray
    sample_force: np.ndarray
    sample_dforce: np.ndarray
    sample_dz2: np.ndarray
    sample_dv2: np.ndarray
    fell: bool
    rk4_steps: int


class TorsoPredictor:
    """psi and psi+ of eqs. (18)-(19): the interface both backends implement (module doc).

    A backend supplies :meth:`_run` (the RK4 loop of the torso ODE and its sensitivities, with the
    constraint samples), :meth:`impact` and :meth:`impact_jacobian`; everything else is shared.

    Attributes:
        settings: the resolution of the prediction.
        backend: ``"compiled"`` or ``"pinocchio"``.
        backend_reason: why the compiled backend is not in use (empty when it is).
    """

    backend = ""
    backend_reason = ""
    """Why the compiled backend is not in use (empty when it is; set by :func:`make_predictor`)."""

    def __init__(self, settings: PredictorSettings | None = None) -> None:
        self.settings = settings or PredictorSettings()

    def max_samples(self, eta: float) -> int:
        """Largest number of constraint samples of a prediction over a horizon <= eta."""
        return self.settings.samples + self.steps_for(eta)[1]

    def steps_for(self, eta: float) -> tuple[int, int]:
        """(RK4 steps, RK4 steps per sample) for a horizon eta (s)."""
        ns = self.settings.samples
        k = max(1, math.ceil(eta / (ns * self.settings.max_step) - 1e-9))
        return ns * k, k

    def predict(
        self,
        reference: Reference,
        torso: np.ndarray,
        sensitivity: bool = True,
        initial_sensitivity: bool = False,
        include_start: bool = False,
        disturbance: float = 0.0,
        disturbance_sensitivity: bool = False,
    ) -> Prediction:
        """Predict the torso under perfect tracking of ``reference`` from torso state (q3, dq3) at its t0.

        Args:
            reference: the leg reference (its t0 is the present time, t_end the planned impact).
            torso: present (q3, dq3) (rad, rad/s).
            sensitivity: integrate the derivatives in p as well.
            initial_sensitivity: also differentiate with respect to the present (q3, dq3) (two more
                directions, after p).
            include_start: also sample the constraints at the present instant and at every RK4 node of
                the first sample interval (useful when the present acceleration depends on p, i.e. at the
                first decision of a step, where the torque has its post-impact transient).
            disturbance: constant torque delta (N m) on the unactuated row, ``a^T (M ddq + N + G) =
                delta`` (0: eq. 16 as written). The sampled hip torques (rows 0-1) and forces are those at
                the acceleration it gives.
            disturbance_sensitivity: also differentiate with respect to delta (one more direction, last).
        """
        n_p = reference.p.shape[0] if sensitivity else 0
        n0 = n_p + (2 if initial_sensitivity else 0)
        n = n0 + (1 if disturbance_sensitivity else 0)
        delta_col = n0 if disturbance_sensitivity else -1
        delta = float(disturbance)
        if not math.isfinite(delta):
            raise ValueError(f"the disturbance must be a finite torque (N m), got {disturbance}")
        x = np.asarray(torso, dtype=float).copy()
        if x.shape != (2,):
            raise ValueError(f"torso state must be (q3, dq3), got shape {x.shape}")
        S = np.zeros((2, n))
        if initial_sensitivity:
            S[:, n_p:n0] = np.eye(2)
        out = self._run(reference, x, S, n_p, include_start, delta, delta_col)
        n_steps = self.steps_for(reference.eta)[0]
        x, S, fell, _, node, sq, sdq, sddq, stau, sdtau, sZp, sVp = out
        if fell:
            return self._fallen(reference, x, n, n_steps)
        # the last sample is the planned pre-impact instant
        q_minus = sq[-1].copy()
        dq_minus = sdq[-1].copy()
        impact = self.impact(q_minus, dq_minus)
        torso_plus = np.array([impact.q_plus[2], impact.dq_plus[2]])
        # Chain rule through the impact: psi+ depends on (z2, dz2) at the end (through the reference's
        # end parameters, if any) and on psi.
        d_pre = np.vstack([sZp[-1], S[0], sVp[-1], S[1]])  # d(q-, dq-)/d directions, (6, n)
        d_post = self.impact_jacobian(q_minus, dq_minus) @ d_pre  # d(q+, dq+)/d directions, (6, n)
        d_plus = d_post[[2, 5]]
        return Prediction(
            t_end=reference.t_end,
            q_minus=q_minus,
            dq_minus=dq_minus,
            torso_minus=x,
            d_torso_minus=S,
            torso_plus=torso_plus,
            d_torso_plus=d_plus,
            d_post=d_post,
            impact=impact,
            sample_t=np.where(
                node == 2 * n_steps, reference.t_end, reference.t0 + reference.eta * node / (2 * n_steps)
            ),
            sample_q=sq,
            sample_dq=sdq,
            sample_ddq=sddq,
            sample_u=stau[:, :2],
            sample_du=sdtau[:, :2],
            sample_force=stau[:, 3:],
            sample_dforce=sdtau[:, 3:],
            sample_dz2=sZp,
            sample_dv2=sVp,
            fell=False,
            rk4_steps=n_steps,
        )

    def _run(
        self,
        reference: Reference,
        x: np.ndarray,
        S: np.ndarray,
        n_p: int,
        include_start: bool,
        delta: float,
        delta_col: int,
        steps: tuple[int, int] | None = None,
    ) -> tuple:
        """The RK4 loop: ``(x, S, fell, count, node, q, dq, ddq, tau, dtau, dz2, dv2)``, see
        :func:`lcw.planning.prediction.compiled.predict_torso`; ``steps``: (RK4 steps, steps per sample),
        None: :meth:`steps_for` the reference's horizon."""
        raise NotImplementedError

    def impact(self, q: np.ndarray, dq: np.ndarray) -> ImpactResult:
        """The impact map of eqs. (7)-(10) at a pre-impact state."""
        raise NotImplementedError

    def impact_jacobian(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """d(q+, dq+)/d(q-, dq-) of eqs. (7)-(10), (6, 6): q+ = R q- exactly, the dq+ rows by central
        differences of the impact map (step ``settings.impact_fd_step``)."""
        raise NotImplementedError

    def torso_at(
        self, reference: Reference, torso: np.ndarray, t0: float, t1: float, disturbance: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The torso state (q3, dq3) at time t1 under perfect tracking of ``reference`` from ``torso`` at t0
        (``reference.t0 <= t0 < t1 <= reference.t_end``), with the disturbance delta (N m) on the
        unactuated row, and its derivative d(q3, dq3)/d(delta) (2,) (rad/(N m), rad/(s N m)); no impact
        map. The same RK4 as :meth:`predict`, on the polynomial restricted to [t0, t1]
        (:meth:`lcw.planning.Reference.coefficients_on`), on the same grid but without the constraint
        samples. None if the torso falls on the way or the interval is not inside the reference's."""
        interval = self._interval(reference, torso, t0, t1)
        if interval is None:
            return None
        coeffs, eta, x, n = interval
        part = Reference(float(t0), eta, coeffs, np.zeros((2, coeffs.shape[1], 0)), np.zeros(0))
        out = self._run(part, x, np.zeros((2, 1)), 0, False, float(disturbance), 0, steps=(n, n))
        if out[2]:
            return None
        return out[0], out[1][:, 0].copy()

    def torso_state_at(
        self, reference: Reference, torso: np.ndarray, t0: float, t1: float, disturbance: float = 0.0
    ) -> np.ndarray | None:
        """The torso state (q3, dq3) of :meth:`torso_at`, without its derivative in delta (a backend may
        compute it faster); None where :meth:`torso_at` gives None."""
        out = self.torso_at(reference, torso, t0, t1, disturbance)
        return None if out is None else out[0]

    def _interval(
        self, reference: Reference, torso: np.ndarray, t0: float, t1: float
    ) -> tuple[np.ndarray, float, np.ndarray, int] | None:
        """:meth:`torso_at`'s interval: (the coefficients of the reference restricted to [t0, t1]
        (:meth:`lcw.planning.Reference.coefficients_on`), its length t1 - t0 (s), the torso state (2,) as a
        new array, the RK4 steps of :meth:`predict`'s grid over it), or None if the interval is empty or not
        inside the reference's."""
        eta = float(t1) - float(t0)
        tol = 1e-9
        if not (eta > 0.0 and t0 >= reference.t0 - tol and t1 <= reference.t_end + tol):
            return None
        x = np.asarray(torso, dtype=float).copy()
        if x.shape != (2,):
            raise ValueError(f"torso state must be (q3, dq3), got shape {x.shape}")
        # the grid of predict; no constraint samples but the end
        return reference.coefficients_on(float(t0), eta), eta, x, self.steps_for(eta)[0]

    def _fallen(self, reference: Reference, x: np.ndarray, n: int, n_steps: int) -> Prediction:
        nan2 = np.full(2, np.nan)
        nan3 = np.full(3, np.nan)
        empty = np.zeros((0, 2))
        return Prediction(
            t_end=reference.t_end,
            q_minus=nan3,
            dq_minus=nan3,
            torso_minus=x,
            d_torso_minus=np.full((2, n), np.nan),
            torso_plus=nan2,
            d_torso_plus=np.full((2, n), np.nan),
            d_post=np.full((6, n), np.nan),
            impact=None,
            sample_t=np.zeros(0),
            sample_q=np.zeros((0, 3)),
            sample_dq=np.zeros((0, 3)),
            sample_ddq=np.zeros((0, 3)),
            sample_u=empty,
            sample_du=np.zeros((0, 2, n)),
            sample_force=empty,
            sample_dforce=np.zeros((0, 2, n)),
            sample_dz2=np.zeros((0, 2, n)),
            sample_dv2=np.zeros((0, 2, n)),
            fell=True,
            rk4_steps=n_steps,
        )
