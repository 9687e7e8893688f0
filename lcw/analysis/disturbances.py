"""Disturbance rejection (the seed paper's future work): pushes, model error, slopes, sensor noise.

Every scenario runs a closed-loop walk from the nominal post-impact fixed point z* of a controller
(:mod:`lcw.analysis.poincare`) under :func:`lcw.sim.simulate` with all its physical checks, and reports
whether the walker recovers, after how many steps, and the peak torque. Generic over the controller:
a *builder* ``Walker -> Controller`` (the walker passed is the controller's model, which may differ
from the simulated plant).

- **Push**: an impulse P (N s, horizontal, + forward) on the torso mass or on the hip, mid-step. With
  the stance foot pinned, the velocity jumps by ``dq+ - dq- = M^-1 J_p^T P`` (J_p: the point's 2x3
  Jacobian), the impulsive analogue of eq. (4) with the push in place of the impact; the ground supplies
  the impulse ``Lambda = d(linear momentum) - P`` (reported, with its friction ratio: an ideal impulse
  has no time for gravity to load the foot, so the ratio says how short a push the foot would hold).
  Applied through :class:`lcw.sim.VelocityJump`.
- **Model error**: the controller's model has the torso mass MT scaled (e.g. +/-20%),
  :func:`lcw.model.variants.walker_with`; the plant is the true walker.
- **Slope**: ground inclined by gamma (rad, + downhill), :func:`lcw.model.variants.sloped_walker`: the
  plant is simulated in the slope's frame, where the ground is flat and gravity is tilted. The controller
  is unchanged: for it, the slope is an unknown tilt of gravity.
- **Noise**: the controller sees ``(q + n_q, dq + n_dq)``, Gaussian, redrawn every ``period`` s and held
  in between (a sampled sensor), with a fixed seed.

Recovery criteria (section error ``e_k = max |z_k - z*|`` after step k, in rad and rad/s):
pushes recover when ``e_k <= tol`` from some step on to the end of the run; model error and slopes move
the orbit, so they recover when the run settles on a periodic orbit, ``max |z_{k+1} - z_k| <= tol``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from lcw.analysis.section import from_section, post_impact, section_error
from lcw.model.variants import sloped_walker, walker_with
from lcw.model.walker import Walker, load_walker
from lcw.sim import Controller, SimulationOptions, SimulationResult, StepRecord, VelocityJump, simulate

ControllerBuilder = Callable[[Walker], Controller]
"""Builds a fresh controller on the given model walker."""

PUSH_POINTS = ("torso", "hip")


# ---------------------------------------------------------------------- pushes
def point_position(walker: Walker, q: np.ndarray, point: str) -> np.ndarray:
    """(x, y) of the hip or the torso mass relative to the stance foot (m)."""
    if point == "hip":
        return walker.hip_position(q)
    if point == "torso":
        return walker.torso_mass_position(q)
    raise ValueError(f"push point must be one of {PUSH_POINTS}, got {point!r}")


def point_jacobian(walker: Walker, q: np.ndarray, point: str, h: float = 1e-5) -> np.ndarray:
    """J_p = d(point position)/dq, 2x3 (m/rad), stance foot pinned, by central differences of the
    model's forward kinematics."""
    q = np.asarray(q, dtype=float)
    J = np.zeros((2, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        J[:, i] = (point_position(walker, q + e, point) - point_position(walker, q - e, point)) / (2 * h)
    return J


@dataclass(frozen=True)
class PushEffect:
    """The effect of an impulse P on the walker at (q, dq-).

    Attributes:
        dq_plus: velocity just after the push (rad/s).
        ground_impulse: (Lambda_x, Lambda_y) the ground's impulse on the stance foot (N s).
        ground_friction_ratio: |Lambda_x| / Lambda_y (inf if Lambda_y <= 0).
    """

    dq_plus: np.ndarray
    ground_impulse: np.ndarray
    ground_friction_ratio: float


def push_effect(
    walker: Walker, q: np.ndarray, dq: np.ndarray, point: str, impulse: Sequence[float]
) -> PushEffect:
    """Velocity jump ``M^-1 J_p^T P`` and the ground's reaction impulse for a push P (N s) on ``point``."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    P = np.asarray(impulse, dtype=float)
    J = point_jacobian(walker, q, point)
    ddq = np.linalg.solve(walker.mass_matrix(q), J.T @ P)
    # linear momentum of the walker = Me[3:, :3] dq (rows x_f, y_f of the extended mass matrix)
    coupling = walker.extended_mass_matrix(q)[3:, :3]
    lam = coupling @ ddq - P
    ratio = abs(lam[0]) / lam[1] if lam[1] > 0.0 else math.inf
    return PushEffect(dq + ddq, lam, ratio)


@dataclass(frozen=True)
class Push:
    """A horizontal push.

    Attributes:
        point: "torso" (the torso mass) or "hip".
        impulse: horizontal impulse (N s), + forward (walking direction), - backward.
        step: index of the step in which it acts.
        time: time after that step's start (s).
    """

    point: str
    impulse: float
    step: int = 1
    time: float = 0.4

    def __post_init__(self) -> None:
        if self.point not in PUSH_POINTS:
            raise ValueError(f"push point must be one of {PUSH_POINTS}, got {self.point!r}")
        if not (math.isfinite(self.impulse) and self.time > 0.0 and self.step >= 0):
            raise ValueError(f"push needs a finite impulse (N s), time > 0 s and step >= 0, got {self}")

    def jump(self, walker: Walker, log: list[PushEffect] | None = None) -> VelocityJump:
        """The :class:`lcw.sim.VelocityJump` of this push on ``walker`` (the plant)."""

        def apply(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
            eff = push_effect(walker, q, dq, self.point, (self.impulse, 0.0))
            if log is not None:
                log.append(eff)
            return eff.dq_plus

        return VelocityJump(self.step, self.time, apply)


# ---------------------------------------------------------------------- noise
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
        if sigma_q < 0 or sigma_dq < 0 or not period > 0:
            raise ValueError(
                f"noise needs sigma_q, sigma_dq >= 0 and period > 0 s, got {sigma_q}, {sigma_dq}, {period}"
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

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        self.inner.start_step(t, *self._noisy(q, dq))

    def next_update(self, t: float) -> float | None:  # noqa: D102
        self._inner_next = self.inner.next_update(t)
        self._tick_next = (math.floor(t / self.period + 1e-9) + 1) * self.period
        if self._inner_next is None:
            return self._tick_next
        return min(self._tick_next, self._inner_next)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        if abs(t - self._tick_next) <= 1e-12:
            self._redraw()
        if self._inner_next is not None and abs(t - self._inner_next) <= 1e-12:
            self.inner.update(t, *self._noisy(q, dq))

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:  # noqa: D102
        return self.inner.torque(t, *self._noisy(q, dq))


# ---------------------------------------------------------------------- scenarios
@dataclass
class Outcome:
    """Result of one disturbance run.

    Attributes:
        scenario: what was done (text); recovered: see the module doc; status: the simulator's.
        steps_to_recover: steps after the disturbance until the criterion holds for good (-1 if never).
        peak_torque: max |u| over the run (N m); steps_taken; final_error: last e_k or |z_{k+1} - z_k|.
        message: the simulator's message; extra: scenario-specific numbers.
    """

    scenario: str
    recovered: bool
    status: str
    steps_taken: int
    steps_to_recover: int
    peak_torque: float
    final_error: float
    message: str
    extra: dict = field(default_factory=dict)
    result: SimulationResult | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "scenario": self.scenario,
            "recovered": self.recovered,
            "status": self.status,
            "steps_taken": self.steps_taken,
            "steps_to_recover": self.steps_to_recover,
            "peak_torque_Nm": self.peak_torque,
            "final_error": self.final_error,
            "message": self.message,
            **self.extra,
        }


def _settle_index(errors: np.ndarray, tol: float) -> int:
    """Smallest k with errors[k:] <= tol (len(errors) if the last one is above tol)."""
    k = len(errors)
    while k > 0 and errors[k - 1] <= tol:
        k -= 1
    return k


def _peak(res: SimulationResult) -> float:
    return float(np.abs(res.trajectory.u).max()) if res.trajectory.u.size else math.nan


def run_push(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: Sequence[float],
    push: Push,
    *,
    steps: int = 12,
    tol: float = 1e-3,
    settled_fraction: float = 0.1,
    model: Walker | None = None,
    options: SimulationOptions | None = None,
) -> Outcome:
    """Walk from z* with ``push``; recovered when e_k <= tol from some step after the push to the end.

    The run stops early (recovered) once e_k <= tol * settled_fraction after the push: back on the
    orbit to well within the tolerance, where the orbit's own stability keeps it. ``result`` holds the
    simulation.
    """
    z_star = np.asarray(z_star, dtype=float)
    log: list[PushEffect] = []
    base = options or SimulationOptions()
    opts = SimulationOptions(**{**base.__dict__, "jumps": (push.jump(plant, log),)})
    q, dq = from_section(z_star)
    records: list[StepRecord] = []

    def on_step(rec: StepRecord) -> bool:
        records.append(rec)
        return bool(log) and rec.index >= push.step and section_error(post_impact(rec), z_star) <= tol * settled_fraction

    res = simulate(plant, builder(model or plant), q, dq, steps, opts, on_step)
    settled = res.ok and len(res.steps) < steps
    err = np.array([section_error(post_impact(r), z_star) for r in records])
    k = _settle_index(err, tol)
    walked = res.ok
    recovered = walked and bool(log) and k < len(err)
    extra = {
        "push_point": push.point,
        "push_impulse_Ns": push.impulse,
        "push_step": push.step,
        "push_time_s": push.time,
    }
    if log:
        extra["ground_impulse_Ns"] = log[0].ground_impulse.tolist()
        extra["ground_friction_ratio"] = log[0].ground_friction_ratio
    peaks = [float(np.max(r.max_abs_torque)) for r in records]
    if res.trajectory.u.size:
        peaks.append(_peak(res))
    status = res.status if log else "push_not_applied"
    return Outcome(
        scenario=f"push {push.impulse:+.2f} N s on the {push.point} at t = {push.time:.3f} s of step {push.step}",
        recovered=recovered,
        status=status,
        steps_taken=len(records),
        steps_to_recover=(k - push.step) if recovered else -1,
        peak_torque=max(peaks) if peaks else math.nan,
        final_error=float(err[-1]) if err.size else math.nan,
        message=f"back on the orbit after {len(records)} steps" if settled else res.message,
        extra=extra,
        result=res,
    )


def largest_push(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: Sequence[float],
    point: str,
    direction: float,
    *,
    step: int = 1,
    time: float = 0.4,
    steps: int = 12,
    tol: float = 1e-3,
    torque_limit: float | None = None,
    resolution: float = 0.5,
    start: float = 2.0,
    max_impulse: float = 200.0,
    options: SimulationOptions | None = None,
) -> tuple[float, Outcome | None, Outcome | None]:
    """The largest push magnitude (N s) in ``direction`` (+1 forward, -1 backward) that is recovered
    (and, with ``torque_limit``, with peak |u| <= torque_limit N m), to within ``resolution`` N s.

    Doubling from ``start`` until a failure, then bisection; assumes recovery is monotone in the
    magnitude along the bracket (a bisection cannot see isolated failing islands below it).
    Returns (magnitude, outcome at it, outcome of the smallest failure found).
    """

    def trial(mag: float) -> Outcome:
        return run_push(
            plant,
            builder,
            z_star,
            Push(point, direction * mag, step, time),
            steps=steps,
            tol=tol,
            options=options,
        )

    def ok(o: Outcome) -> bool:
        return o.recovered and (torque_limit is None or o.peak_torque <= torque_limit)

    lo, lo_out = 0.0, None
    hi, hi_out = start, trial(start)
    while ok(hi_out):
        lo, lo_out = hi, hi_out
        if hi >= max_impulse:
            return lo, lo_out, None
        hi = min(2.0 * hi, max_impulse)
        hi_out = trial(hi)
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        out = trial(mid)
        if ok(out):
            lo, lo_out = mid, out
        else:
            hi, hi_out = mid, out
    return lo, lo_out, hi_out


def _run_to_orbit(
    plant: Walker,
    controller: Controller,
    z0: np.ndarray,
    steps: int,
    tol: float,
    z_star: np.ndarray,
    options: SimulationOptions | None,
) -> tuple[SimulationResult, np.ndarray, int]:
    q, dq = from_section(z0)
    res = simulate(plant, controller, q, dq, steps, options)
    zs = np.array([post_impact(r) for r in res.steps]).reshape(-1, 5)
    change = np.abs(np.diff(np.vstack([z0, zs]), axis=0)).max(axis=1) if len(zs) else np.array([])
    return res, change, _settle_index(change, tol)


def run_orbit_shift(
    scenario: str,
    plant: Walker,
    controller: Controller,
    z_star: Sequence[float],
    *,
    steps: int = 15,
    tol: float = 1e-3,
    options: SimulationOptions | None = None,
    extra: dict | None = None,
) -> Outcome:
    """Walk from z* under a persistent disturbance (model error, slope): recovered when the run
    settles on a periodic orbit, max |z_{k+1} - z_k| <= tol from some step to the end; reports the new
    orbit's offset from z*, its period and speed."""
    z_star = np.asarray(z_star, dtype=float)
    res, change, k = _run_to_orbit(plant, controller, z_star, steps, tol, z_star, options)
    recovered = res.ok and k < len(change)
    info = dict(extra or {})
    if res.steps:
        last = res.steps[-1]
        z_last = post_impact(last)
        info.update(
            {
                "orbit_z": z_last.tolist(),
                "orbit_offset": float(np.abs(z_last - z_star).max()),
                "orbit_period_s": last.duration,
                "orbit_speed_m_per_s": last.step_length / last.duration,
            }
        )
    return Outcome(
        scenario=scenario,
        recovered=recovered,
        status=res.status,
        steps_taken=len(res.steps),
        steps_to_recover=k if recovered else -1,
        peak_torque=_peak(res),
        final_error=float(change[-1]) if change.size else math.nan,
        message=res.message,
        extra=info,
    )


def run_model_error(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: Sequence[float],
    torso_mass_factor: float,
    directory: str,
    **kwargs: float,
) -> Outcome:
    """The controller's model has MT * torso_mass_factor; the plant is ``plant``."""
    params = plant.params.replace(MT=plant.params.MT * torso_mass_factor)
    model = walker_with(params, directory)
    return run_orbit_shift(
        f"controller model with torso mass x{torso_mass_factor:g} ({params.MT:g} kg vs {plant.params.MT:g} kg)",
        plant,
        builder(model),
        z_star,
        extra={"torso_mass_factor": torso_mass_factor},
        **kwargs,
    )


def run_slope(
    builder: ControllerBuilder,
    z_star: Sequence[float],
    slope: float,
    model: Walker | None = None,
    **kwargs: float,
) -> Outcome:
    """The plant walks on a slope (rad, + downhill); the controller is built for flat ground."""
    plant = sloped_walker(slope)
    model = model or load_walker()
    return run_orbit_shift(
        f"ground slope {math.degrees(slope):+.1f} deg ({'downhill' if slope > 0 else 'uphill'})",
        plant,
        builder(model),
        z_star,
        extra={"slope_rad": slope},
        **kwargs,
    )


def run_noise(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: Sequence[float],
    sigma_q: float,
    sigma_dq: float,
    *,
    period: float = 0.005,
    seed: int = 0,
    steps: int = 15,
    tol: float = 1e-2,
    options: SimulationOptions | None = None,
) -> Outcome:
    """Noisy measurements: "recovered" = all steps walked (noise keeps the walker off z*: the errors
    e_k are reported as ``max_section_error``, ``rms_section_error`` and ``steps_within_tol`` =
    the number of post-impact states with e_k <= ``tol``)."""
    z_star = np.asarray(z_star, dtype=float)
    controller = NoisyController(builder(plant), sigma_q, sigma_dq, period, seed)
    q, dq = from_section(z_star)
    res = simulate(plant, controller, q, dq, steps, options)
    err = np.array([section_error(post_impact(r), z_star) for r in res.steps])
    recovered = res.ok
    return Outcome(
        scenario=f"state noise sigma_q = {sigma_q:g} rad, sigma_dq = {sigma_dq:g} rad/s, held {period * 1e3:g} ms"
        + (f", seed {seed}" if seed else ""),
        recovered=recovered,
        status=res.status,
        steps_taken=len(res.steps),
        steps_to_recover=0 if recovered else -1,
        peak_torque=_peak(res),
        final_error=float(err[-1]) if err.size else math.nan,
        message=res.message,
        extra={
            "steps_within_tol": int(np.sum(err <= tol)),
            "tol": tol,
            "sigma_q_rad": sigma_q,
            "sigma_dq_rad_per_s": sigma_dq,
            "noise_period_s": period,
            "seed": seed,
            "max_section_error": float(err.max()) if err.size else math.nan,
            "rms_section_error": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
        },
    )
