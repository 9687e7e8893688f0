"""The stability certificate: the step-to-step (Poincaré) map on the post-impact section.

Generic over the controller: everything takes a *controller factory*, a callable returning a fresh
:class:`lcw.sim.Controller`, so that the same analysis certifies the HZD baseline
(:mod:`lcw.baselines.hzd`) and the RHC. The section is that of :mod:`lcw.analysis.section`.

**Map.** ``P(z)``: one closed-loop step from the post-impact state z, through the impact map of
eqs. (7)-(10), to the next post-impact state, simulated by :func:`lcw.sim.simulate` with all its
physical checks; a step that falls or is not physical raises :class:`StepMapError`.

**Certificate.** A fixed point z* = P(z*) (Newton on P(z) - z), the Jacobian DP(z*) by central
differences, and its eigenvalues, the Poincaré multipliers: the orbit is locally exponentially stable
iff all have modulus < 1, and the dominant modulus is the per-step contraction factor of errors.
A basin scan (:mod:`lcw.analysis.basin`) runs many steps from a grid of torso perturbations of z* and
records which converge.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike

from lcw.analysis.section import SECTION_NAMES, from_section, to_section
from lcw.errors import StepMapError
from lcw.model.walker import Walker
from lcw.sim import Controller, SimulationOptions, SimulationResult, StepRecord, simulate

ControllerFactory = Callable[[], Controller]
"""A callable returning a fresh controller (called once per simulated run)."""


def run_from_section(
    walker: Walker,
    factory: ControllerFactory,
    z: ArrayLike,
    steps: int,
    options: SimulationOptions | None = None,
    on_step: Callable[[StepRecord], bool | None] | None = None,
) -> SimulationResult:
    """``steps`` closed-loop steps from the post-impact state z with one fresh controller."""
    q, dq = from_section(z)
    return simulate(walker, factory(), q, dq, steps, options, on_step)


class StepMap:
    """P: post-impact section -> post-impact section, one closed-loop step (see the module doc)."""

    def __init__(
        self, walker: Walker, factory: ControllerFactory, options: SimulationOptions | None = None
    ) -> None:
        self.walker = walker
        self.factory = factory
        self.options = options or SimulationOptions()
        self.evaluations = 0

    def step(self, z: ArrayLike) -> tuple[np.ndarray, StepRecord]:
        """(P(z), the step's record); raises :class:`StepMapError` if the step is not physical."""
        self.evaluations += 1
        res = run_from_section(self.walker, self.factory, z, 1, self.options)
        if not res.ok:
            raise StepMapError(
                f"step from z = {np.round(np.asarray(z), 6).tolist()}: {res.status}: {res.message}"
            )
        rec = res.steps[0]
        return to_section(rec.q_post, rec.dq_post), rec

    def __call__(self, z: ArrayLike) -> np.ndarray:
        return self.step(z)[0]


def jacobian(step_map: Callable[[np.ndarray], np.ndarray], z: ArrayLike, h: float = 1e-5) -> np.ndarray:
    """DP(z) by central differences, column i = (P(z + h e_i) - P(z - h e_i)) / (2 h); 2 n evaluations."""
    z = np.asarray(z, dtype=float)
    n = z.size
    J = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        J[:, i] = (step_map(z + e) - step_map(z - e)) / (2.0 * h)
    return J


def multipliers(J: np.ndarray) -> np.ndarray:
    """Eigenvalues of the Jacobian of the Poincaré map, sorted by decreasing modulus."""
    lam = np.linalg.eigvals(J)
    return lam[np.argsort(-np.abs(lam), kind="stable")]


@dataclass(frozen=True)
class PeriodicOrbit:
    """A fixed point of the step-to-step map and its certificate.

    Attributes:
        z: section coordinates of the post-impact state (rad, rad/s); q_post, dq_post the full state.
        residual: max |P(z) - z| at the returned z.
        period: step duration (s); step_length (m); speed = step_length / period (m/s).
        peak_torque: max (|u1|, |u2|) over the step (N m); min_normal_force (N); max_friction_ratio.
        jacobian: DP(z) by central differences with step ``fd_step``.
        multipliers: its eigenvalues, by decreasing modulus; dominant: the largest modulus.
        map_evaluations: number of one-step simulations spent.
    """

    z: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    residual: float
    period: float
    step_length: float
    speed: float
    peak_torque: np.ndarray
    min_normal_force: float
    max_friction_ratio: float
    jacobian: np.ndarray
    multipliers: np.ndarray
    dominant: float
    fd_step: float
    map_evaluations: int

    @property
    def stable(self) -> bool:
        """True if every multiplier lies strictly inside the unit circle."""
        return self.dominant < 1.0

    def as_dict(self) -> dict:
        """JSON-ready summary (complex multipliers as [re, im])."""
        return {
            "fixed_point": self.z.tolist(),
            "section_coordinates": list(SECTION_NAMES),
            "q_post": self.q_post.tolist(),
            "dq_post": self.dq_post.tolist(),
            "residual": self.residual,
            "period_s": self.period,
            "step_length_m": self.step_length,
            "speed_m_per_s": self.speed,
            "peak_torque_Nm": self.peak_torque.tolist(),
            "min_normal_force_N": self.min_normal_force,
            "max_friction_ratio": self.max_friction_ratio,
            "jacobian": self.jacobian.tolist(),
            "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
            "multiplier_moduli": [float(abs(m)) for m in self.multipliers],
            "dominant": self.dominant,
            "fd_step": self.fd_step,
            "map_evaluations": self.map_evaluations,
        }


class NewtonOptions(TypedDict, total=False):
    """The keyword options of :func:`find_fixed_point`, for the functions that pass them on."""

    iterations: int
    tol: float
    max_newton: int
    fd_step: float


def find_fixed_point(
    step_map: StepMap,
    z0: ArrayLike,
    *,
    iterations: int = 3,
    tol: float = 1e-9,
    max_newton: int = 8,
    fd_step: float = 1e-5,
) -> PeriodicOrbit:
    """The periodic orbit through the post-impact section near z0, with its multipliers.

    First ``iterations`` plain iterations z <- P(z) (they approach a stable orbit and do no harm near
    an unstable one), then Newton steps ``z <- z - (DP - I)^-1 (P(z) - z)`` with DP by central
    differences, until max |P(z) - z| <= tol. The Jacobian returned is evaluated at the final z.
    Raises :class:`StepMapError` if no such orbit is found.
    """
    z = np.asarray(z0, dtype=float).copy()
    for _ in range(iterations):
        z = step_map(z)
    pz = step_map(z)
    res = float(np.max(np.abs(pz - z)))
    J = None
    for _ in range(max_newton):
        if res <= tol:
            break
        J = jacobian(step_map, z, fd_step)
        dz = np.linalg.solve(J - np.eye(z.size), -(pz - z))
        z = z + dz
        pz = step_map(z)
        res = float(np.max(np.abs(pz - z)))
    if not res <= tol:
        raise StepMapError(
            f"no fixed point: residual {res:.3e} after {max_newton} Newton steps (tol {tol:.1e})"
        )
    J = jacobian(step_map, z, fd_step)
    _, rec = step_map.step(z)
    lam = multipliers(J)
    q, dq = from_section(z)
    return PeriodicOrbit(
        z=z,
        q_post=q,
        dq_post=dq,
        residual=res,
        period=rec.duration,
        step_length=rec.step_length,
        speed=rec.step_length / rec.duration,
        peak_torque=rec.max_abs_torque.copy(),
        min_normal_force=rec.min_normal_force,
        max_friction_ratio=rec.max_friction_ratio,
        jacobian=J,
        multipliers=lam,
        dominant=float(np.abs(lam).max()),
        fd_step=fd_step,
        map_evaluations=step_map.evaluations,
    )


__all__ = [
    "ControllerFactory",
    "PeriodicOrbit",
    "SECTION_NAMES",
    "StepMap",
    "StepMapError",
    "find_fixed_point",
    "from_section",
    "jacobian",
    "multipliers",
    "run_from_section",
    "to_section",
]
