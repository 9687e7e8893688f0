"""The SciPy integrator of a segment: DOP853 on the controller's torque and the Pinocchio model (SciPy is
imported at the first segment it integrates: a run on the compiled path does not load it).

It works for any controller and any walker (Pinocchio's dynamics of the URDF, whatever its inertias or its
gravity), and it is the reference the compiled integrator (:mod:`lcw.sim.dopri`) is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from lcw.model.walker import Walker
from lcw.sim.controller import Controller
from lcw.sim.hybrid import DEFAULT_GUARD, Guard, Segment, failed_segment, sample_times
from lcw.sim.options import SimulationOptions


def integrate_segment_scipy(
    walker: Walker,
    controller: Controller,
    t: float,
    t_end: float,
    x: np.ndarray,
    opts: SimulationOptions,
    t_start: float,
    next_sample: float,
    last: float,
    guard: Guard = DEFAULT_GUARD,
) -> Segment:
    """Integrate [t, t_end] by SciPy's DOP853 on ``controller.torque`` and the Pinocchio model, up to the
    first event: the ``guard`` (:class:`lcw.sim.hybrid.Guard`, after ``t_start + 1e-6`` with q1 > q2; also its
    ``second_value`` if it has one, :class:`lcw.sim.BlockGuard`), the hip below ``opts.min_hip_height``, the
    torso below the hip."""
    from scipy.integrate import solve_ivp  # imported here: a third of lcw's import time

    r = walker.params.r
    second = getattr(guard, "second_value", None)
    values: list[Callable[[np.ndarray], float]] = [lambda y: guard.value(y[:3], r)]
    if callable(second) and second(x[:3], r) is not None:
        values.append(lambda y: float(second(y[:3], r)))

    def rhs(t_: float, x_: np.ndarray) -> np.ndarray:
        u = controller.torque(t_, x_[:3], x_[3:])
        return np.concatenate([x_[3:], walker.forward_dynamics(x_[:3], x_[3:], u)])

    def ev_guard(t_: float, x_: np.ndarray) -> float:
        return guard.value(x_[:3], r)

    ev_guard.direction = 1.0  # type: ignore[attr-defined]

    def ev_hip(t_: float, x_: np.ndarray) -> float:
        return r * math.cos(x_[0]) - opts.min_hip_height

    ev_hip.terminal = True  # type: ignore[attr-defined]
    ev_hip.direction = -1.0  # type: ignore[attr-defined]

    def ev_torso(t_: float, x_: np.ndarray) -> float:
        return math.cos(x_[2])

    ev_torso.terminal = True  # type: ignore[attr-defined]
    ev_torso.direction = -1.0  # type: ignore[attr-defined]

    def ev_second(t_: float, x_: np.ndarray) -> float:
        return values[1](x_)

    ev_second.direction = 1.0  # type: ignore[attr-defined]
    events = (ev_guard, ev_hip, ev_torso) + ((ev_second,) if len(values) > 1 else ())

    try:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            x,
            method="DOP853",
            rtol=opts.rtol,
            atol=opts.atol,
            events=events,
            dense_output=True,
        )
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        return failed_segment(t, x, str(exc))
    seg_end = sol.t[-1]
    ended_by = None
    impact_state = None
    for idx in (0, 3)[: len(values)]:
        for te, ye in zip(sol.t_events[idx], sol.y_events[idx], strict=True):
            if te > t_start + 1e-6 and ye[0] > ye[1]:
                if ended_by is None or te < seg_end:
                    seg_end, ended_by, impact_state = te, "impact", ye
                break
    for name, idx in (("hip", 1), ("torso", 2)):
        if len(sol.t_events[idx]) and sol.t_events[idx][0] <= seg_end:
            seg_end, ended_by = sol.t_events[idx][0], name
    # A failure of the integrator (or a non-finite state) counts only if it comes before the event
    # that ends the segment: past an impact the continuous dynamics no longer apply.
    reached = sol.t <= seg_end
    if (sol.status == -1 and ended_by is None) or not np.all(np.isfinite(sol.y[:, reached])):
        return failed_segment(sol.t[-1], x, sol.message)
    times = sample_times(next_sample, seg_end, opts.sample_dt, last)
    xs = sol.sol(times).T
    # A touchdown that dips below the ground and back within one DOP853 step (a grazing foot) shows no
    # sign change at the step ends; the samples (every sample_dt) see it: locate it on the dense output.
    grazes = [
        g for v in values if (g := _grazing_touchdown(sol.sol, t, x, times, xs, t_start, v)) is not None
    ]
    graze = min(grazes) if grazes else None
    if graze is not None:
        seg_end, ended_by, impact_state = graze, "impact", sol.sol(graze)
        times = sample_times(next_sample, seg_end, opts.sample_dt, last)
        xs = sol.sol(times).T
    us = np.zeros((times.shape[0], 2))
    fs = np.zeros((times.shape[0], 2))
    for i, ts in enumerate(times):
        us[i] = controller.torque(ts, xs[i, :3], xs[i, 3:])
        ddq = walker.forward_dynamics(xs[i, :3], xs[i, 3:], us[i])
        f = walker.contact_force_from_acceleration(xs[i, :3], xs[i, 3:], ddq)
        fs[i] = (f.Fx, f.Fy)
    x_end = impact_state if ended_by == "impact" and impact_state is not None else sol.sol(seg_end)
    return Segment(seg_end, x_end, ended_by, times, xs, us, fs, sol.nfev, len(sol.t) - 1)


def _grazing_touchdown(
    dense: Callable[[float], np.ndarray],
    t: float,
    x: np.ndarray,
    times: np.ndarray,
    xs: np.ndarray,
    t_start: float,
    value: Callable[[np.ndarray], float],
) -> float | None:
    """The first upward guard crossing (``value`` of the state through 0 with q1 > q2, after t_start + 1e-6 s)
    between consecutive samples (the segment start (t, x), then ``times``/``xs``), located by Brent's method
    on the dense output; None if the samples show none."""
    g = np.array([value(x), *(value(row) for row in xs)])
    tt = np.concatenate([[t], times])
    ahead = np.concatenate([[x[0] > x[1]], xs[:, 0] > xs[:, 1]])
    up = np.flatnonzero((g[:-1] < 0.0) & (g[1:] > 0.0) & ahead[1:] & (tt[1:] > t_start + 1e-6))
    if not up.size:
        return None
    i = int(up[0])
    from scipy.optimize import brentq

    def guard_at(s: float) -> float:
        return float(value(dense(s)))

    return float(brentq(guard_at, tt[i], tt[i + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps))
