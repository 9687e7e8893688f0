"""The cases of the disturbance suite (:mod:`lcw.studies.disturbance_suite`), one per run of
:mod:`lcw.analysis.recovery`, each from the controller's orbit ``centre`` (its post-impact section state).

- :class:`PushSearch`: the largest recovered push on a point in a direction (a whole bisection, several
  runs, :func:`lcw.analysis.recovery.largest_push`); its row holds the magnitude and the outcomes at it
  and at the smallest failure, their columns prefixed ``at_largest.`` and ``smallest_failure.``;
- :class:`ModelError`: the controller's torso mass off by a factor;
- :class:`Slope`: ground inclined (rad, + downhill);
- :class:`Noise`: sampled Gaussian noise on the measured state, with its seed.

A row's outcome columns are those of :meth:`lcw.analysis.recovery.Outcome.as_dict` (:func:`outcome_of`
gives the dict back); the parameters are named apart from them.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from typing import ClassVar

from lcw.analysis import recovery
from lcw.controllers import ControllerRef, shared_walker
from lcw.sim import SimulationOptions
from lcw.sweeps import CaseFields

BOOKKEEPING = ("kind", "case_key", "fault", "revision", "wall_time_s")
"""Row columns that are neither parameters nor outcome."""


def _options(integrator: str | None) -> SimulationOptions | None:
    return None if integrator is None else SimulationOptions(integrator=integrator)


def prefixed(outcome: recovery.Outcome | None, prefix: str) -> dict:
    """The outcome's columns with ``prefix`` (none for no outcome)."""
    return {} if outcome is None else {f"{prefix}{k}": v for k, v in outcome.as_dict().items()}


def outcome_of(case: CaseFields, row: dict, prefix: str = "") -> dict | None:
    """The outcome dict of ``case``'s row (columns with ``prefix``, without it), or None if it has none: the
    row's columns that are not the case's parameters nor :data:`BOOKKEEPING`, null ones left out."""
    params = case.parameters()
    out = {}
    for k, v in row.items():
        if v is None or k in params or k in BOOKKEEPING or not k.startswith(prefix):
            continue
        name = k[len(prefix) :]
        if "." not in name:
            out[name] = v
    return out if "scenario" in out else None


@dataclass(frozen=True)
class _Disturbance(CaseFields):
    """What every disturbance case has: the controller, its orbit's post-impact state (rad, rad/s), the
    steps of a run and the simulator's integrator (None: its default)."""

    controller: ControllerRef
    centre: tuple[float, ...]
    steps: int = 15
    integrator: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", tuple(float(v) for v in self.centre))

    def prepare(self) -> None:
        self.controller.warm()


@dataclass(frozen=True)
class PushSearch(_Disturbance):
    """The largest recovered push (N s) on ``point`` ("torso", "hip") in ``direction`` ("forward",
    "backward") at ``time`` s of step ``step``, within ``torque_limit`` N m (None: any torque), bisected to
    ``resolution`` N s from ``start`` N s up to ``max_impulse`` N s; recovery tolerance ``tol``
    (rad, rad/s)."""

    kind: ClassVar[str] = "push_search"
    point: str = "torso"
    direction: str = "forward"
    torque_limit: float | None = None
    step: int = 0
    time: float = 0.4
    tol: float = 1e-3
    resolution: float = 0.5
    start: float = 2.0
    max_impulse: float = 100.0

    def run(self) -> dict:
        spec = self.controller.spec()
        mag, best, fail = recovery.largest_push(
            shared_walker(),
            spec.build,
            self.centre,
            self.point,
            1.0 if self.direction == "forward" else -1.0,
            step=self.step,
            time=self.time,
            steps=self.steps,
            tol=self.tol,
            torque_limit=self.torque_limit,
            resolution=self.resolution,
            start=self.start,
            max_impulse=self.max_impulse,
            options=_options(self.integrator),
        )
        return {
            "status": fail.status if fail else "walking",
            "largest_recovered_Ns": mag,
            **prefixed(best, "at_largest."),
            **prefixed(fail, "smallest_failure."),
        }


@dataclass(frozen=True)
class ModelError(_Disturbance):
    """The controller's model with the torso mass times ``mass_factor``; settling tolerance ``tol``."""

    kind: ClassVar[str] = "model_error"
    mass_factor: float = 1.0
    tol: float = 1e-3

    def run(self) -> dict:
        with tempfile.TemporaryDirectory(prefix="lcw_model_") as tmp:
            o = recovery.run_model_error(
                shared_walker(),
                self.controller.spec().build,
                self.centre,
                self.mass_factor,
                tmp,
                steps=self.steps,
                tol=self.tol,
                options=_options(self.integrator),
            )
        return o.as_dict()


@dataclass(frozen=True)
class Slope(_Disturbance):
    """The plant on a slope of ``slope`` rad (+ downhill), unknown to the controller; tolerance ``tol``."""

    kind: ClassVar[str] = "slope"
    slope: float = 0.0
    tol: float = 1e-3

    def run(self) -> dict:
        o = recovery.run_slope(
            self.controller.spec().build,
            self.centre,
            self.slope,
            model=shared_walker(),
            steps=self.steps,
            tol=self.tol,
            options=_options(self.integrator),
        )
        return o.as_dict()


@dataclass(frozen=True)
class Noise(_Disturbance):
    """Noise of std ``sigma_q`` rad and ``sigma_dq`` rad/s on the measured state, from ``noise_seed``."""

    kind: ClassVar[str] = "noise"
    sigma_q: float = 1e-3
    sigma_dq: float = 1e-2
    noise_seed: int = 0

    def run(self) -> dict:
        o = recovery.run_noise(
            shared_walker(),
            self.controller.spec().build,
            self.centre,
            self.sigma_q,
            self.sigma_dq,
            steps=self.steps,
            seed=self.noise_seed,
            options=_options(self.integrator),
        )
        return o.as_dict()
