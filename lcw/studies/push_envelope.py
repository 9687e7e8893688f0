"""A push row of the disturbance comparison (:mod:`lcw.studies.comparison`): the push envelope of one point
and direction over the suite's phases (:func:`lcw.analysis.envelope.scan_envelope`), within the torque limit
and, optionally, at any torque.

Every walk starts on the controller's orbit and is pushed once, at a phase of step ``push_step``
(:func:`lcw.analysis.recovery.run_push`): recovered when back within ``tol`` of the orbit, every step
physical; within the torque limit when its peak |u| is too. The same walks serve both envelopes: the one
without the limit reuses the runs of the one with it and goes on from where the limit stopped a phase. The
walks run on lcw's simulator or on a given engine (:class:`lcw.engines.Engine`), which applies the same
pushes its own way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from lcw.analysis.disturbances import ControllerBuilder, Push
from lcw.analysis.envelope import PhaseFigure, envelope_minimum, scan_envelope
from lcw.analysis.recovery import Outcome, run_push
from lcw.model.parameters import within_torque_limit
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions

if TYPE_CHECKING:
    from lcw.engines import Engine


def failure_text(o: Outcome, torque_limit: float | None) -> str:
    """How a push run failed: the simulator's status and step, a peak above ``torque_limit`` (N m), or no
    return to the orbit."""
    if o.status != "walking":
        return f"{o.status} in step {o.steps_taken}"
    if torque_limit is not None and not within_torque_limit(o.peak_torque, torque_limit):
        return f"peak {o.peak_torque:.0f} N m"
    return f"not back on the orbit in {o.steps_taken} steps"


def push_envelope(
    walker: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    point: str,
    direction: float,
    times: Sequence[float],
    *,
    step: int,
    steps: int,
    tol: float,
    torque_limit: float,
    resolution: float,
    max_push: float,
    stop_at_minimum: bool = False,
    unlimited: bool = False,
    options: SimulationOptions | None = None,
    engine: Engine | None = None,
    step_time: float | None = None,
) -> dict:
    """The envelope of pushes on ``point`` in ``direction`` (+1 forward) at ``times`` (s after the actual
    start of ``step``), JSON-ready: "value_Ns" and "phase" (the minimum over the phases and the index of its
    phase), "phases" (per phase: "time_s", "value_Ns", "exact", "failed_at_Ns", "failure", "runs", and the
    walk at the figure: "peak_torque_Nm", "steps_to_recover"; with ``unlimited`` also "unlimited_Ns",
    "unlimited_exact", "unlimited_failure"), with ``unlimited`` "unlimited_value_Ns" and "unlimited_phase",
    and "runs" (the walks run). With ``engine`` the walks run on it (``step_time``: the orbit's step
    duration, s; :func:`lcw.analysis.recovery.run_push`)."""
    memo: dict[tuple[int, float], Outcome] = {}

    def walk(i: int, impulse: float) -> Outcome:
        key = (i, round(impulse, 9))
        if key not in memo:
            memo[key] = run_push(
                walker,
                builder,
                z_star,
                Push(point, direction * impulse, step, times[i]),
                steps=steps,
                tol=tol,
                options=options,
                engine=engine,
                step_time=step_time,
            )
        return memo[key]

    def limited(i: int, impulse: float) -> bool:
        o = walk(i, impulse)
        return o.recovered and within_torque_limit(o.peak_torque, torque_limit)

    def free(i: int, impulse: float) -> bool:
        return walk(i, impulse).recovered

    scans: list[tuple[str, list[PhaseFigure], float | None]] = [
        (
            "",
            scan_envelope(limited, len(times), resolution, max_push, stop_at_minimum=stop_at_minimum),
            torque_limit,
        )
    ]
    if unlimited:
        scans.append(
            (
                "unlimited_",
                scan_envelope(free, len(times), resolution, max_push, stop_at_minimum=stop_at_minimum),
                None,
            )
        )
    phases: list[dict] = [{"time_s": t} for t in times]
    out: dict = {}
    for prefix, figures, limit in scans:
        low = envelope_minimum(figures)
        out[f"{prefix}value_Ns"] = low.value
        out[f"{prefix}phase"] = low.phase
        for f, entry in zip(figures, phases, strict=True):
            failure = "" if f.failed_at is None else failure_text(walk(f.phase, f.failed_at), limit)
            if prefix:
                entry.update(unlimited_Ns=f.value, unlimited_exact=f.exact, unlimited_failure=failure)
                continue
            best = walk(f.phase, f.value) if f.value > 0.0 else None
            entry.update(
                value_Ns=f.value,
                exact=f.exact,
                failed_at_Ns=f.failed_at,
                failure=failure,
                peak_torque_Nm=best.peak_torque if best else math.nan,
                steps_to_recover=best.steps_to_recover if best else -1,
            )
    for i, entry in enumerate(phases):
        entry["runs"] = sum(1 for k in memo if k[0] == i)
    out["phases"] = phases
    out["runs"] = len(memo)
    return out
