"""Sensor noise: the controller sees ``(q + n_q, dq + n_dq)``, Gaussian, redrawn every ``hold`` s and held in
between (a sampled sensor), with a fixed seed. :class:`SensorNoise` says how much, :class:`NoisyController`
is the controller as the run drives it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import DisturbanceError
from lcw.sim import Controller


class NoisyController:
    """Wraps a controller so that it sees a noisy measured state (sample-and-hold Gaussian noise).

    The noise (std ``sigma_q`` rad on q, ``sigma_dq`` rad/s on dq) is redrawn at multiples of ``period``
    (s) and held in between; those instants are decision instants for the simulator, so that the
    closed loop stays piecewise smooth. The inner controller's own decision instants are kept.

    Attributes:
        noise: the noise held now, (q, dq) offsets (rad, rad/s).
    """

    def __init__(
        self, inner: Controller, sigma_q: float, sigma_dq: float, period: float = 0.005, seed: int = 0
    ) -> None:
        if not (sigma_q >= 0 and sigma_dq >= 0 and math.isfinite(sigma_q + sigma_dq) and period > 0):
            raise DisturbanceError(
                f"noise needs sigma_q >= 0 rad, sigma_dq >= 0 rad/s and period > 0 s, got {sigma_q}, "
                f"{sigma_dq}, {period}",
                "noise",
            )
        self.inner = inner
        self.sigma_q, self.sigma_dq, self.period = sigma_q, sigma_dq, period
        self.rng = np.random.default_rng(seed)
        self.noise = np.zeros(6)
        self._inner_next: float | None = None
        self._tick_next = 0.0
        self._redraw()

    def _redraw(self) -> None:
        self.noise = np.concatenate(
            [self.rng.normal(0.0, self.sigma_q, 3), self.rng.normal(0.0, self.sigma_dq, 3)]
        )

    def _noisy(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(q) + self.noise[:3], np.asarray(dq) + self.noise[3:]

    @property
    def guard(self) -> object:
        """The inner controller's switching surface (:class:`lcw.sim.hybrid.Guard`), if it has one: the step
        ends on the true state, the noise is in the measurement only."""
        return getattr(self.inner, "guard", None)

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        self.inner.start_step(t, *self._noisy(q, dq))

    def touchdown(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """An engine's touchdown (:meth:`lcw.rhc.RHCController.touchdown`), seen with the noise, if the inner
        controller takes it."""
        hook = getattr(self.inner, "touchdown", None)
        if callable(hook):
            hook(t, *self._noisy(q, dq))

    def next_update(self, t: float) -> float | None:
        self._inner_next = self.inner.next_update(t)
        self._tick_next = (math.floor(t / self.period + 1e-9) + 1) * self.period
        if self._inner_next is None:
            return self._tick_next
        return min(self._tick_next, self._inner_next)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        if abs(t - self._tick_next) <= 1e-12:
            self._redraw()
        if self._inner_next is not None and abs(t - self._inner_next) <= 1e-12:
            self.inner.update(t, *self._noisy(q, dq))

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self.inner.torque(t, *self._noisy(q, dq))


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise on the measured state, drawn every ``hold`` s and held in between
    (:class:`NoisyController`).

    Attributes:
        sigma_q: standard deviation on q (rad), >= 0; sigma_dq: on dq (rad/s), >= 0; hold: s, > 0.
    """

    sigma_q: float
    sigma_dq: float
    hold: float = 0.005

    def __post_init__(self) -> None:
        for name, unit in (("sigma_q", "rad"), ("sigma_dq", "rad/s")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise DisturbanceError(f"noise {name} must be >= 0 {unit}, got {value} {unit}", "noise")
        if not (math.isfinite(self.hold) and self.hold > 0.0):
            raise DisturbanceError(f"noise hold must be > 0 s, got {self.hold} s", "noise")
