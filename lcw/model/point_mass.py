"""The walker as point masses: the input of the compiled kernels (:mod:`lcw.kernels.point_mass`), and the
check that a walker is one.

The walker of the paper is four point masses on three massless links; its URDF carries each mass with a
negligible rotational inertia (:data:`lcw.model.urdf.POINT_INERTIA`). :func:`point_mass_model` builds the
point-mass description of a walker from its parameters and accepts it only if the compiled dynamics reproduce
Pinocchio's on that walker, so a compiled path is never used on a walker it does not describe (e.g. a URDF
whose links carry real rotational inertia). A ground slope is part of the model (gravity tilted in the
slope's frame, :attr:`lcw.model.Walker.slope`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from lcw.kernels import AVAILABLE
from lcw.kernels.point_mass import impact, rows
from lcw.model.dynamics import StanceDynamics
from lcw.model.walker import Walker


@dataclass(frozen=True)
class PointMassModel:
    """The walker as point masses.

    Attributes:
        mass: (n,) the point masses (kg).
        lever: (n, 3) L[i, k]: the mass i sits at ``p_f + sum_k L[i, k] (sin q_k, cos q_k)`` (m).
        swing_foot: (3,) the swing foot sits at ``p_f + sum_k swing_foot[k] (sin q_k, cos q_k)`` (m).
        g: the magnitude of gravity (m/s^2).
        slope: the ground slope gamma (rad, + downhill): gravity is ``(g sin gamma, -g cos gamma)`` in the
            slope's frame, where the ground is flat (0: level ground, gravity along -y).
    """

    mass: np.ndarray
    lever: np.ndarray
    swing_foot: np.ndarray
    g: float
    slope: float = 0.0

    @cached_property
    def args(self) -> tuple[float, ...]:
        """The model as the kernels take it (:mod:`lcw.kernels.point_mass`), 15 numbers: the upper triangle
        (W00, W01, W02, W11, W12, W22) of ``W = L^T diag(m) L`` (kg m^2), ``G = L^T m`` (kg m), the total
        mass (kg) (:attr:`inertia`), g cos(slope) (m/s^2), the swing foot's levers (m) and g sin(slope)
        (m/s^2)."""
        gc, gs = (
            (self.g, 0.0)
            if self.slope == 0.0
            else (self.g * math.cos(self.slope), self.g * math.sin(self.slope))
        )
        return (*self.inertia, float(gc), *np.asarray(self.swing_foot, dtype=float).tolist(), float(gs))

    @cached_property
    def inertia(self) -> tuple[float, ...]:
        """The first ten of :attr:`args`, the part that does not depend on gravity: the upper triangle of
        ``W = L^T diag(m) L`` (kg m^2), ``G = L^T m`` (kg m) and the total mass (kg)."""
        m = np.asarray(self.mass, dtype=float)
        L = np.asarray(self.lever, dtype=float)
        W = (L.T @ (m[:, None] * L)).tolist()
        G = (L.T @ m).tolist()
        return (W[0][0], W[0][1], W[0][2], W[1][1], W[1][2], W[2][2], *G, float(np.sum(m)))

    def same(self, other: PointMassModel) -> bool:
        """Whether ``other`` holds the same numbers in every field (and so the same :attr:`args`)."""

        def equal(a: np.ndarray, b: np.ndarray) -> bool:
            return a is b or np.array_equal(a, b)

        return self is other or (
            self.g == other.g
            and self.slope == other.slope
            and equal(self.mass, other.mass)
            and equal(self.lever, other.lever)
            and equal(self.swing_foot, other.swing_foot)
        )

    def varies(self, base: PointMassModel, index: int, mass: float, slope: float) -> bool:
        """Whether this model is ``base.with_mass(index, mass).with_slope(slope)`` by its numbers, sharing
        ``base``'s levers (a quick sufficient check of :meth:`same` against that model, without building
        it: False may still be the same numbers)."""
        m, b = self.mass, base.mass
        return (
            self.lever is base.lever
            and self.swing_foot is base.swing_foot
            and self.g == base.g
            and self.slope == slope
            and np.shape(m) == np.shape(b)
            and m[index] == mass
            and all(m[i] == b[i] for i in range(len(b)) if i != index)
        )

    def with_mass(self, index: int, mass: float) -> PointMassModel:
        """The same model with point mass ``index`` (0 stance leg, 1 hip, 2 swing leg, 3 torso) set to
        ``mass`` (kg)."""
        masses = np.array(self.mass, dtype=float)
        masses[index] = mass
        return PointMassModel(masses, self.lever, self.swing_foot, self.g, self.slope)

    def with_slope(self, slope: float) -> PointMassModel:
        """The same walker on a ground inclined by ``slope`` (rad, + downhill); it shares this model's
        :attr:`inertia` (the same masses and levers) once that is computed."""
        model = PointMassModel(self.mass, self.lever, self.swing_foot, self.g, float(slope))
        if "inertia" in self.__dict__:  # a cached_property's value, kept in the instance's __dict__
            model.__dict__["inertia"] = self.inertia
        return model


TORSO = 3
"""Index of the torso mass in :func:`three_link`'s layout."""


def three_link(
    m: float, MH: float, MT: float, r: float, l: float, g: float, slope: float = 0.0
) -> PointMassModel:
    """The point-mass layout of the three-link walker (:mod:`lcw.model`): legs r (m) with m (kg) at
    mid-leg, hip MH (kg), torso MT (kg) at l (m) above the hip; order (stance leg, hip, swing leg, torso);
    on a ground inclined by ``slope`` (rad, + downhill)."""
    mass = np.array([m, MH, m, MT], dtype=float)
    lever = np.array([[r / 2, 0.0, 0.0], [r, 0.0, 0.0], [r, -r / 2, 0.0], [r, 0.0, l]])
    return PointMassModel(mass, lever, np.array([r, -r, 0.0]), float(g), float(slope))


COMPILED_TOLERANCE = 1e-8
"""Largest disagreement (N m, N, N s and their derivatives, relative to 1 + |value|) between the compiled
point-mass model and Pinocchio on the walker at the check states for the compiled paths to be used."""


_VERDICTS: dict[int, tuple[weakref.ref, tuple[PointMassModel | None, str]]] = {}
"""point_mass_model's verdicts by walker (id -> (weak reference, verdict)); a Walker is never changed."""


def point_mass_model(walker: Walker) -> tuple[PointMassModel | None, str]:
    """The walker's point-mass model, if the compiled kernels reproduce Pinocchio on this walker.

    Returns ``(model, "")``, or ``(None, reason)`` when numba is missing or :func:`check_point_mass`
    finds a disagreement above :data:`COMPILED_TOLERANCE`. The check (1-2.5 ms) runs once per walker
    object: every simulation, predictor and controller on the same walker reuses its verdict.
    """
    if not AVAILABLE:
        return None, "numba is not installed"
    key = id(walker)
    hit = _VERDICTS.get(key)
    if hit is not None and hit[0]() is walker:
        return hit[1]
    verdict = check_point_mass(walker)
    _VERDICTS[key] = (weakref.ref(walker, lambda _ref: _VERDICTS.pop(key, None)), verdict)
    return verdict


def check_point_mass(walker: Walker, states: int = 4, seed: int = 0) -> tuple[PointMassModel | None, str]:
    """Compare the compiled inverse dynamics (5 rows and their partials in q, dq, ddq) and impact map
    (eq. 7) of the walker's point-mass layout with :class:`~lcw.model.dynamics.StanceDynamics` and
    :meth:`~lcw.model.Walker.impact` at ``states`` pseudo-random states (angles within 1 rad, rates within
    3 rad/s, accelerations within 30 rad/s^2); uncached. Returns ``(model, "")`` if the largest
    disagreement relative to ``1 + |value|`` is at most :data:`COMPILED_TOLERANCE`, else
    ``(None, reason)``."""
    p = walker.params
    pm = three_link(p.m, p.MH, p.MT, p.r, p.l, p.g, walker.slope)
    dyn = StanceDynamics(walker)
    rng = np.random.default_rng(seed)
    worst = 0.0
    tau, d_q, d_v, d_a = np.zeros(5), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3))
    sc = np.zeros((2, 3))
    for _ in range(states):
        q, dq, ddq = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-30, 30, 3)
        ref = dyn.derivatives(q, dq, ddq)
        rows(pm.args, q, dq, ddq, tau, d_q, d_v, d_a, True, sc)
        imp = walker.impact(q, dq)
        dqe, lam = impact(pm.args, q, dq)
        for mine, theirs in (
            (tau, ref.tau),
            (d_q, ref.d_q),
            (d_v, ref.d_dq),
            (d_a, ref.d_ddq),
            (dqe, imp.dqe_plus),
            (lam, imp.impulse),
        ):
            worst = max(worst, float(np.max(np.abs(mine - theirs) / (1.0 + np.abs(theirs)))))
    if not worst <= COMPILED_TOLERANCE:
        return None, (
            f"the point-mass model of {walker.urdf_path} differs from Pinocchio by {worst:.2e} (relative) "
            f"> {COMPILED_TOLERANCE:.0e}: the walker is not the point-mass walker (rotational inertia?)"
        )
    return pm, ""
