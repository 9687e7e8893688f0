"""Sim-to-sim: the same controller walked on lcw's rigid simulator and on MuJoCo, and the gap between them.

:func:`gap` walks a controller of the registry from its orbit (the torso perturbed as in
:class:`lcw.walks.WalkOptions`) on both engines and measures, per engine: the steps taken and the run's
status, the mean step period, the speed, the peak torque, the torso error after each touchdown, and on
MuJoCo the impact duration, the peak contact force and the stance foot's slip
(:class:`lcw.engines.ContactRecord`). :func:`sweep` walks it on MuJoCo over a grid of contact time constants
(``solref``) and time steps and reports how far it walked at each, :func:`friction_sweep` over MuJoCo's
friction coefficients (the controller keeps its own).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lcw.controllers import ControllerSpec
from lcw.engines import MujocoEngine, MujocoSettings
from lcw.model.walker import Walker
from lcw.walks import WalkOptions, WalkReport, run_walk


@dataclass(frozen=True)
class EngineRun:
    """What one walk measured (module doc). Units: s, m/s, N m, rad and rad/s (torso error), N, m.

    ``peak_torque`` is over the completed steps, ``step_peak_torque`` the same outside MuJoCo's impacts (where
    the impact law, not the controller, sets the torques, clamped to the motors' bound); on the rigid engine
    the two are the same. Outside the impacts they are the controller's torques as it asked for them (MuJoCo
    clamps them to the bound)."""

    engine: str
    status: str
    message: str
    steps: int
    period: float
    speed: float
    peak_torque: float
    torso_errors: tuple[float, ...]
    impact_duration: float | None = None
    peak_contact_force: float | None = None
    max_slip: float | None = None
    realtime_factor: float = math.nan
    step_peak_torque: float = math.nan

    @staticmethod
    def of(report: WalkReport) -> EngineRun:
        """The measurements of a walk's report."""
        res = report.result
        contacts = res.contacts
        period = float(np.mean([s.duration for s in res.steps])) if res.steps else math.nan

        def worst(name: str) -> float | None:
            return max(getattr(c, name) for c in contacts) if contacts else None

        traj = res.trajectory
        between = traj.step < len(res.steps)  # the completed steps, as the report's peak torque
        for c in contacts or ():
            between &= ~((traj.t >= c.touchdown - 1e-9) & (traj.t < c.touchdown + c.impact_duration - 1e-9))
        step_peak = float(np.max(np.abs(traj.u[between]))) if between.any() else math.nan

        return EngineRun(
            res.engine,
            res.status,
            res.message,
            len(res.steps),
            period,
            res.average_speed,
            report.peak_torque,
            tuple(report.torso_errors),
            worst("impact_duration"),
            worst("peak_normal_force"),
            worst("slip"),
            report.realtime_factor,
            step_peak if contacts else report.peak_torque,
        )

    def to_json(self) -> dict[str, Any]:
        """The JSON entry."""
        return {**self.__dict__, "torso_errors": list(self.torso_errors)}


def gap(
    spec: ControllerSpec,
    walker: Walker,
    options: WalkOptions,
    settings: MujocoSettings | None = None,
    on_step: Callable[[str, int], None] | None = None,
) -> tuple[EngineRun, EngineRun]:
    """The same walk on lcw's rigid simulator and on MuJoCo (``settings``): (rigid, MuJoCo).
    ``on_step(engine, index)`` is called after each step (progress)."""
    runs = []
    for engine in (None, MujocoEngine(settings or MujocoSettings())):
        name = "lcw" if engine is None else engine.name

        def progress(row: Any, name: str = name) -> None:
            if on_step is not None:
                on_step(name, row.record.index)

        runs.append(EngineRun.of(run_walk(spec, walker, options, on_step=progress, engine=engine)))
    return runs[0], runs[1]


def sweep(
    spec: ControllerSpec,
    walker: Walker,
    options: WalkOptions,
    timeconsts: Sequence[float | None],
    timesteps: Sequence[float],
    settings: MujocoSettings | None = None,
    on_run: Callable[[float | None, float, EngineRun], None] | None = None,
) -> list[tuple[float | None, float, EngineRun]]:
    """The MuJoCo walk at each (contact time constant s or None for MuJoCo's default, time step s), the
    control rate of ``settings`` (a time step that does not divide the control period is skipped)."""
    base = settings or MujocoSettings()
    out = []
    for tc in timeconsts:
        for dt in timesteps:
            ratio = 1.0 / (base.control_rate * dt)
            if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
                continue
            s = replace(base, contact_timeconst=tc, timestep=dt)
            run = EngineRun.of(run_walk(spec, walker, options, engine=MujocoEngine(s)))
            out.append((tc, dt, run))
            if on_run is not None:
                on_run(tc, dt, run)
    return out


def friction_sweep(
    spec: ControllerSpec,
    walker: Walker,
    options: WalkOptions,
    mus: Sequence[float],
    settings: MujocoSettings | None = None,
    on_run: Callable[[float, EngineRun], None] | None = None,
) -> list[tuple[float, EngineRun]]:
    """The MuJoCo walk at each friction coefficient of the feet and the ground (``MujocoSettings.mu``), the
    rest of ``settings``; the controller keeps the friction of its own limits."""
    base = settings or MujocoSettings()
    out = []
    for mu in mus:
        run = EngineRun.of(run_walk(spec, walker, options, engine=MujocoEngine(replace(base, mu=mu))))
        out.append((mu, run))
        if on_run is not None:
            on_run(mu, run)
    return out


def _num(x: float | None, fmt: str) -> str:
    return "–" if x is None or not math.isfinite(x) else format(x, fmt)


def gap_table(rigid: EngineRun, mujoco: EngineRun, u_max: float) -> str:
    """The gap as a Markdown table (one column per engine)."""
    rows = [
        ("steps walked (status)", lambda r: f"{r.steps} ({r.status})"),
        ("mean step period (s)", lambda r: _num(r.period, ".4f")),
        ("speed (m/s)", lambda r: _num(r.speed, ".3f")),
        (f"peak torque (N m, bound {u_max:g})", lambda r: _num(r.peak_torque, ".1f")),
        ("peak torque outside the impacts (N m)", lambda r: _num(r.step_peak_torque, ".1f")),
        (
            "torso error after impacts 1, 2, 3 / last (at the section after each)",
            lambda r: " / ".join(
                [
                    ", ".join(f"{e:.2g}" for e in r.torso_errors[:3]),
                    _num(r.torso_errors[-1] if r.torso_errors else None, ".2g"),
                ]
            ),
        ),
        (
            "impact duration, longest (ms)",
            lambda r: (
                _num(None if r.impact_duration is None else 1e3 * r.impact_duration, ".0f")
                if r.engine != "lcw"
                else "0 (impulsive)"
            ),
        ),
        (
            "peak contact force (N)",
            lambda r: _num(r.peak_contact_force, ".0f") if r.engine != "lcw" else "impulse",
        ),
        (
            "largest stance-foot slip in a step (mm)",
            lambda r: (
                _num(None if r.max_slip is None else 1e3 * r.max_slip, ".1f")
                if r.engine != "lcw"
                else "0 (pinned)"
            ),
        ),
    ]
    lines = ["| | lcw (rigid) | MuJoCo |", "|---|---|---|"]
    lines += [f"| {name} | {f(rigid)} | {f(mujoco)} |" for name, f in rows]
    return "\n".join(lines)


def sweep_table(results: list[tuple[float | None, float, EngineRun]]) -> str:
    """The sweep as a Markdown table: steps walked (status, speed, peak torque outside the impacts) per time
    constant (rows) and time step (columns)."""
    tcs = list(dict.fromkeys(tc for tc, _, _ in results))
    dts = sorted(set(dt for _, dt, _ in results))
    cell = {(tc, dt): r for tc, dt, r in results}
    head = "| solref time constant \\ time step | " + " | ".join(f"{1e3 * dt:g} ms" for dt in dts) + " |"
    lines = [head, "|---" * (len(dts) + 1) + "|"]
    for tc in tcs:
        label = "0.02 s (MuJoCo's default)" if tc is None else f"{tc:g} s"
        cells = []
        for dt in dts:
            r = cell.get((tc, dt))
            cells.append("–" if r is None else _cell(r))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(r: EngineRun) -> str:
    return f"{r.steps} ({r.status}, {_num(r.speed, '.3f')} m/s, {_num(r.step_peak_torque, '.0f')} N m)"


def friction_table(results: list[tuple[float, EngineRun]]) -> str:
    """The friction sweep as a Markdown table: steps walked (status, speed, peak torque outside the impacts)
    per friction coefficient."""
    lines = ["| friction coefficient | steps walked (status, speed, peak torque outside the impacts) |"]
    lines += ["|---|---|"] + [f"| {mu:g} | {_cell(r)} |" for mu, r in results]
    return "\n".join(lines)
