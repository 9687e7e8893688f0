"""The horizon of a decision: the present step, or the present step and the next ("multi-step").

Eq. (20) predicts one impact ahead. With the step end fixed (S2^f), the leg paths are a weak, costly lever
on the torso: they act only through the gravity torque. Letting the present step end elsewhere (the end
parameters of :class:`lcw.planning.ReferenceFamily`: step angle and final leg velocities, which eq. (12)
calls a design parameter) is a strong and cheap lever (the impact map transfers the final leg velocities
to the torso), but then the post-impact leg state is off the orbit too, so the prediction must look one
step further: the next step starts at the predicted post-impact state, follows the next family (bumps only,
ending at the nominal S2^f) and the decision targets the torso after *that* impact (Chemori and Alamir's
"multi-step limit cycle generation"). Reaching S1^f with the legs at S2^f puts the whole state back on the
orbit.

:class:`HorizonPredictor` stacks the decision vector ``P = (p_now, p_next)`` and returns, for the QP, the
torso after each impact of the horizon with its Jacobian in P, and the constraint samples of every step
with theirs. The chain rule through the first impact uses the full post-impact state derivative of
:class:`lcw.planning.Prediction` and the exact start-state directions of the next reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.planning.prediction import Prediction, TorsoPredictor
from lcw.planning.reference import Reference, ReferenceFamily


@dataclass(frozen=True)
class HorizonPrediction:
    """Prediction over the horizon for one decision vector P.

    Attributes:
        steps: the per-step predictions (1 or 2), in their own directions.
        references: the leg references of those steps (the first is the plan to track now).
        torso_plus: (m, 2) torso state just after each impact of the horizon (rad, rad/s).
        jacobians: (m, 2, n) derivatives of ``torso_plus`` in P.
        sample_u, sample_du, sample_force, sample_dforce, sample_q, sample_dz2: constraint samples of all
            steps (see :class:`lcw.planning.Prediction`), derivatives in P.
        sample_last: (k,) True at the last sample of each step (the planned impact).
        end_rate, d_end_rate: dq1 + dq2 at the present step's planned impact (rad/s) and its derivative
            (n,): the swing foot must come down, ``dq1 + dq2 > 0``.
        fell: the torso falls somewhere in the horizon.
    """

    steps: list[Prediction]
    references: list[Reference]
    torso_plus: np.ndarray
    jacobians: np.ndarray
    sample_u: np.ndarray
    sample_du: np.ndarray
    sample_force: np.ndarray
    sample_dforce: np.ndarray
    sample_q: np.ndarray
    sample_dz2: np.ndarray
    sample_last: np.ndarray
    end_rate: float
    d_end_rate: np.ndarray
    fell: bool


class HorizonPredictor:
    """Predict one or two steps ahead for a decision vector ``P = (p_now, p_next)``.

    Args:
        predictor: the one-step prediction.
        family: the family of the present step (may have end parameters).
        steps: 1 (eq. 20 as written) or 2.
        z2_final, dz2_final: the nominal S2^f (end of the next step).
        step_time: t_f, the nominal duration of the next step (s).
    """

    def __init__(
        self,
        predictor: TorsoPredictor,
        family: ReferenceFamily,
        steps: int,
        z2_final: np.ndarray,
        dz2_final: np.ndarray,
        step_time: float,
    ) -> None:
        if steps not in (1, 2):
            raise ValueError(f"the horizon must be 1 or 2 steps, got {steps}")
        self.predictor = predictor
        self.family = family
        self.steps = steps
        self.next_family = (
            ReferenceFamily(bump_joints=family.bump_joints, end_parameters=False) if steps == 2 else None
        )
        self.z2_final = np.asarray(z2_final, dtype=float)
        self.dz2_final = np.asarray(dz2_final, dtype=float)
        self.step_time = float(step_time)
        self.n_now = family.dimension
        self.n_next = self.next_family.dimension if self.next_family is not None else 0

    def with_predictor(self, predictor: TorsoPredictor) -> HorizonPredictor:
        """The same horizon predicting with another one-step predictor (e.g. another torso mass)."""
        return HorizonPredictor(
            predictor, self.family, self.steps, self.z2_final, self.dz2_final, self.step_time
        )

    @property
    def dimension(self) -> int:
        """Entries of P."""
        return self.n_now + self.n_next

    def samples_per_horizon(self) -> int:
        """Upper bound of the number of constraint samples over the horizon (see
        :meth:`lcw.planning.TorsoPredictor.max_samples`)."""
        return self.steps * self.predictor.max_samples(self.step_time)

    def split(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p_now, p_next)."""
        return P[: self.n_now], P[self.n_now :]

    def predict(
        self,
        base: Reference,
        P: np.ndarray,
        torso: np.ndarray,
        first: bool,
        steps: int | None = None,
        disturbance: float = 0.0,
    ) -> HorizonPrediction:
        """Predict for decision vector P; ``base`` is the present step's p = 0 member.

        ``first``: the present decision is the first of its step (then the present acceleration depends
        on p and the start instant is a constraint sample). ``steps`` = 1 predicts only the present step
        even for a 2-step horizon (P keeps its size; p_next then has no effect); other than 1 to the horizon's
        steps it raises ValueError. ``disturbance``: the
        torque delta (N m) on the unactuated row in every step of the horizon (a persistent model error,
        :meth:`lcw.planning.TorsoPredictor.predict`; 0: none).
        """
        n_steps = self.steps if steps is None else steps
        if not 1 <= n_steps <= self.steps:
            raise ValueError(f"steps must be 1 to the horizon's {self.steps}, got {steps}")
        n = self.dimension
        p_now, p_next = self.split(np.asarray(P, dtype=float))
        ref_now = base.with_parameters(p_now)
        one = self.predictor.predict(ref_now, torso, include_start=first, disturbance=disturbance)
        pad = np.zeros((2, n - self.n_now))
        if one.fell:
            return self._fallen([one], [ref_now], n, n_steps)
        pad3 = np.zeros(one.sample_du.shape[:2] + (self.n_next,))
        last1 = np.zeros(one.sample_t.shape[0], bool)
        last1[-1] = True
        end_rate = float(one.dq_minus[0] + one.dq_minus[1])
        d_end_rate = np.concatenate([one.sample_dv2[-1, 0] + one.sample_dv2[-1, 1], np.zeros(self.n_next)])
        if n_steps == 1:
            return HorizonPrediction(
                steps=[one],
                references=[ref_now],
                torso_plus=one.torso_plus[None],
                jacobians=np.hstack([one.d_torso_plus, pad])[None],
                sample_u=one.sample_u,
                sample_du=np.concatenate([one.sample_du, pad3], axis=2),
                sample_force=one.sample_force,
                sample_dforce=np.concatenate([one.sample_dforce, pad3], axis=2),
                sample_q=one.sample_q,
                sample_dz2=np.concatenate([one.sample_dz2, pad3], axis=2),
                sample_last=last1,
                end_rate=end_rate,
                d_end_rate=d_end_rate,
                fell=False,
            )
        imp, next_family = one.impact, self.next_family
        # not fallen: the step ends in an impact; two steps: a two-step horizon, which has a next family
        assert imp is not None and next_family is not None
        ref_next = next_family.build(
            one.t_end,
            self.step_time,
            imp.q_plus[:2],
            imp.dq_plus[:2],
            None,
            self.z2_final,
            self.dz2_final,
            np.concatenate([p_next, np.zeros(4)]),
            start_directions=True,
        )
        torso_next = np.array([imp.q_plus[2], imp.dq_plus[2]])
        two = self.predictor.predict(
            ref_next, torso_next, initial_sensitivity=True, include_start=True, disturbance=disturbance
        )
        if two.fell:
            return self._fallen([one, two], [ref_now, ref_next], n, n_steps)
        # Directions of the second prediction: (p_next, start z2, start dz2, start q3, start dq3).
        D = np.zeros((self.n_next + 6, n))
        D[: self.n_next, self.n_now :] = np.eye(self.n_next)
        D[self.n_next : self.n_next + 4, : self.n_now] = one.d_post[[0, 1, 3, 4]]
        D[self.n_next + 4 :, : self.n_now] = one.d_post[[2, 5]]
        J1 = np.hstack([one.d_torso_plus, pad])
        J2 = two.d_torso_plus @ D
        du1 = np.concatenate([one.sample_du, pad3], axis=2)
        dF1 = np.concatenate([one.sample_dforce, pad3], axis=2)
        dz1 = np.concatenate([one.sample_dz2, pad3], axis=2)
        du2 = np.einsum("kid,dn->kin", two.sample_du, D)
        dF2 = np.einsum("kid,dn->kin", two.sample_dforce, D)
        dz2 = np.einsum("kid,dn->kin", two.sample_dz2, D)
        last2 = np.zeros(two.sample_t.shape[0], bool)
        last2[-1] = True
        return HorizonPrediction(
            steps=[one, two],
            references=[ref_now, ref_next],
            torso_plus=np.vstack([one.torso_plus, two.torso_plus]),
            jacobians=np.stack([J1, J2]),
            sample_u=np.vstack([one.sample_u, two.sample_u]),
            sample_du=np.concatenate([du1, du2]),
            sample_force=np.vstack([one.sample_force, two.sample_force]),
            sample_dforce=np.concatenate([dF1, dF2]),
            sample_q=np.vstack([one.sample_q, two.sample_q]),
            sample_dz2=np.concatenate([dz1, dz2]),
            sample_last=np.concatenate([last1, last2]),
            end_rate=end_rate,
            d_end_rate=d_end_rate,
            fell=False,
        )

    def _fallen(self, steps: list[Prediction], refs: list[Reference], n: int, m: int) -> HorizonPrediction:
        return HorizonPrediction(
            steps=steps,
            references=refs,
            torso_plus=np.full((m, 2), np.nan),
            jacobians=np.full((m, 2, n), np.nan),
            sample_u=np.zeros((0, 2)),
            sample_du=np.zeros((0, 2, n)),
            sample_force=np.zeros((0, 2)),
            sample_dforce=np.zeros((0, 2, n)),
            sample_q=np.zeros((0, 3)),
            sample_dz2=np.zeros((0, 2, n)),
            sample_last=np.zeros(0, bool),
            end_rate=math.nan,
            d_end_rate=np.zeros(n),
            fell=True,
        )
