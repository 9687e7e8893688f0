"""The paper's figures for one run, as PNG files (matplotlib, Agg; no display needed).

- :func:`phase_portrait`: Fig. 2 of the paper, the torso (unactuated coordinate z1 = q3 of eq. 11) in the
  phase plane (q3, dq3) over the run, impacts marked, the designed limit cycle overlaid.
- :func:`joint_trajectories`: Fig. 3, joint angles and velocities against time, impacts marked.
- :func:`torque_history`: Fig. 4, the applied torques u = (u1, u2) of eq. (1) against time, with the limit.
- :func:`contact_history`: the stance-foot reaction lambda = (F_t, F_n) of eq. (2) and the friction ratio
  |F_t| / F_n against time, with mu; the impulse ratio of each impact (eq. 7) as markers.
- :func:`convergence_history`: the torso error after each impact against the step number (log scale).
- :func:`ground_profile`: the walk from the side, the ground as steps (:class:`lcw.model.ground.Ground`),
  the swing foot's path over it and the footfalls.

Every function takes explicit arrays/records, validates them (an empty run raises ValueError saying so)
and returns a :class:`matplotlib.figure.Figure`; :func:`save_figure` writes it. The object-oriented
matplotlib API is used (no pyplot state), so this works in any thread and with any configured backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from lcw.analysis.section import torso_error
from lcw.model.ground import Ground
from lcw.sim import StepRecord, Trajectory

FIGSIZE = (9.0, 5.6)
"""Figure size in inches; at :data:`DPI` this is 1080 x 672 pixels."""
DPI = 120
OUTSIDE_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 8, "borderaxespad": 0.0}
IMPACT_STYLE = {"color": "0.55", "linewidth": 0.8, "linestyle": ":", "zorder": 0}
LEG_NAMES = ("q1 (stance leg)", "q2 (swing leg)", "q3 (torso)")
TIME_ROUNDOFF = 1e-9
"""Sample times may step back by this much (s): roundoff where a segment's end meets a sample time."""
ERROR_FLOOR = 1e-16
"""Errors of exactly zero are drawn at this value on the log axis (and the legend says so)."""


# ---------------------------------------------------------------------------------------------- checks
def _trajectory_arrays(trajectory: Trajectory, what: str) -> dict[str, np.ndarray]:
    """The trajectory's arrays, checked: non-empty, one row per sample, finite."""
    t = np.asarray(trajectory.t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"{what}: the run is empty (no trajectory samples); nothing to plot")
    if t.size < 2:
        raise ValueError(f"{what}: the run has a single sample at t = {t[0]} s; need at least two to plot")
    n = t.size
    out = {"t": t}
    for name, width in (("q", 3), ("dq", 3), ("u", 2), ("force", 2), ("step", 0)):
        arr = np.asarray(getattr(trajectory, name), dtype=float)
        shape = (n, width) if width else (n,)
        if arr.shape != shape:
            raise ValueError(f"{what}: trajectory.{name} has shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{what}: trajectory.{name} contains non-finite values")
        out[name] = arr
    if np.any(np.diff(t) < -TIME_ROUNDOFF):
        raise ValueError(f"{what}: trajectory.t must be non-decreasing (s)")
    return out


def _impact_times(steps: Sequence[StepRecord]) -> np.ndarray:
    return np.array([s.t_start + s.duration for s in steps], dtype=float)


def _mark_impacts(ax, times: np.ndarray, label: bool = True) -> None:  # noqa: ANN001
    for i, ti in enumerate(times):
        ax.axvline(ti, label="impact" if (label and i == 0) else None, **IMPACT_STYLE)


def _new_figure(nrows: int = 1, sharex: bool = True) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _step_segments(x: np.ndarray, y: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Line segments between consecutive samples of the same step (no line across an impact's jump)."""
    pts = np.column_stack([x, y])
    keep = step[1:] == step[:-1]
    segs = np.stack([pts[:-1], pts[1:]], axis=1)[keep]
    return segs, np.flatnonzero(keep)


# ---------------------------------------------------------------------------------------------- figures
def phase_portrait(
    trajectory: Trajectory,
    steps: Sequence[StepRecord],
    *,
    designed_cycle: Trajectory | None = None,
    torso_target: Sequence[float] | None = None,
) -> Figure:
    """Fig. 2: the torso's phase portrait (q3 in rad, dq3 in rad/s) over the run.

    The run is coloured by time; each impact's jump of dq3 (eq. 7; q3 is continuous) is a dashed segment
    from the pre-impact (x) to the post-impact (o) state. The designed one-period cycle, if given, is drawn
    in black with its own impact jump, and ``torso_target`` = (q3^f, dq3^f), the designed post-impact
    torso state, as a star.
    """
    d = _trajectory_arrays(trajectory, "phase portrait")
    q3, dq3, step = d["q"][:, 2], d["dq"][:, 2], d["step"]
    fig, (ax,) = _new_figure()
    segs, idx = _step_segments(q3, dq3, step)
    # an (n, 2, 2) array of segments: matplotlib's stubs accept only a sequence of them
    lc = LineCollection(segs, cmap="viridis", linewidths=1.6, zorder=2)  # type: ignore[arg-type]
    lc.set_array(d["t"][idx])
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="time (s)")
    ax.plot([q3[0]], [dq3[0]], "^", color="tab:green", mec="black", markersize=9, label="start", zorder=5)
    if steps:
        pre = np.array([(s.q_pre[2], s.dq_pre[2]) for s in steps])
        post = np.array([(s.q_post[2], s.dq_post[2]) for s in steps])
        for a, b in zip(pre, post, strict=True):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:red", linestyle="--", linewidth=0.8, zorder=3)
        ax.plot(
            pre[:, 0], pre[:, 1], "x", color="tab:red", markersize=7, label="just before impact", zorder=4
        )
        ax.plot(
            post[:, 0],
            post[:, 1],
            "o",
            mfc="none",
            color="tab:red",
            markersize=6,
            label="just after impact",
            zorder=4,
        )
    if designed_cycle is not None:
        c = _trajectory_arrays(designed_cycle, "phase portrait (designed cycle)")
        # Drawn on top, dashed, so that it stays visible where the run has converged onto it.
        ax.plot(
            c["q"][:, 2],
            c["dq"][:, 2],
            color="black",
            linewidth=1.3,
            linestyle=(0, (5, 3)),
            label="designed cycle",
            zorder=3,
        )
        ax.plot(
            [c["q"][-1, 2], c["q"][0, 2]],
            [c["dq"][-1, 2], c["dq"][0, 2]],
            color="black",
            linewidth=1.0,
            linestyle=(0, (1, 2)),
            zorder=3,
        )
    if torso_target is not None:
        tq, tdq = (float(v) for v in torso_target)
        if not (math.isfinite(tq) and math.isfinite(tdq)):
            raise ValueError(
                f"phase portrait: torso_target must be finite (rad, rad/s), got {torso_target!r}"
            )
        ax.plot(
            [tq],
            [tdq],
            "*",
            color="gold",
            mec="black",
            markersize=15,
            label="target post-impact state",
            zorder=5,
        )
    ax.autoscale_view()
    ax.set_xlabel("torso angle q3 (rad)")
    ax.set_ylabel("torso angular velocity dq3 (rad/s)")
    ax.set_title("Fig. 2 - phase portrait of the unactuated coordinate (torso)")
    ax.legend(loc="best", fontsize=9)
    return fig


def joint_trajectories(trajectory: Trajectory, steps: Sequence[StepRecord]) -> Figure:
    """Fig. 3: joint angles q (rad) and velocities dq (rad/s) against time, impacts marked.

    Angles are the paper's absolute angles from the upward vertical; q1 is always the stance leg, so the
    physical legs exchange curves at each impact (eq. 8).
    """
    d = _trajectory_arrays(trajectory, "joint trajectories")
    fig, (ax_q, ax_dq) = _new_figure(2)
    times = _impact_times(steps)
    for i in range(3):
        ax_q.plot(d["t"], d["q"][:, i], label=LEG_NAMES[i], linewidth=1.3)
        ax_dq.plot(d["t"], d["dq"][:, i], label="d" + LEG_NAMES[i], linewidth=1.3)
    for ax in (ax_q, ax_dq):
        _mark_impacts(ax, times)
        ax.legend(**OUTSIDE_LEGEND)
    ax_q.set_ylabel("angle (rad)")
    ax_dq.set_ylabel("angular velocity (rad/s)")
    ax_dq.set_xlabel("time (s)")
    ax_q.set_title("Fig. 3 - joint angles and velocities")
    return fig


def torque_history(trajectory: Trajectory, steps: Sequence[StepRecord], u_max: float) -> Figure:
    """Fig. 4: the applied torques u1 (torso-stance leg) and u2 (torso-swing leg) in N m, with +/- u_max."""
    d = _trajectory_arrays(trajectory, "torques")
    if not (math.isfinite(u_max) and u_max > 0.0):
        raise ValueError(f"torques: u_max must be a positive torque limit in N m, got {u_max}")
    fig, (ax,) = _new_figure()
    ax.plot(d["t"], d["u"][:, 0], label="u1 (torso - stance leg)", linewidth=1.3)
    ax.plot(d["t"], d["u"][:, 1], label="u2 (torso - swing leg)", linewidth=1.3)
    for sign in (1.0, -1.0):
        ax.axhline(
            sign * u_max,
            color="tab:red",
            linestyle="--",
            linewidth=1.2,
            label=f"torque limit +/-{u_max:g} N m" if sign > 0 else None,
        )
    _mark_impacts(ax, _impact_times(steps))
    peak = float(np.max(np.abs(d["u"])))
    top = max(1.1 * u_max, 1.05 * peak)
    ax.set_ylim(-top, top)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("torque (N m)")
    ax.set_title(f"Fig. 4 - applied torques (peak |u| = {peak:.1f} N m)")
    ax.legend(**OUTSIDE_LEGEND)
    return fig


def contact_history(trajectory: Trajectory, steps: Sequence[StepRecord], mu: float) -> Figure:
    """Stance-foot reaction (eq. 2) in N and the friction ratio |F_t| / F_n against time, with mu.

    The ratio of each impact's impulse (eq. 7) is marked at its impact time.
    """
    d = _trajectory_arrays(trajectory, "contact forces")
    if not (math.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"contact forces: mu must be a non-negative friction coefficient, got {mu}")
    fig, (ax_f, ax_r) = _new_figure(2)
    t, ft, fn = d["t"], d["force"][:, 0], d["force"][:, 1]
    ax_f.plot(t, fn, label="normal F_n", linewidth=1.3, color="tab:green")
    ax_f.plot(t, ft, label="tangential F_t", linewidth=1.3, color="tab:purple")
    ax_f.axhline(0.0, color="black", linewidth=0.6)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(fn > 0.0, np.abs(ft) / fn, np.nan)
    ax_r.plot(t, ratio, label="stance |F_t| / F_n", linewidth=1.3, color="tab:blue")
    ax_r.axhline(
        mu, color="tab:red", linestyle="--", linewidth=1.2, label=f"friction coefficient mu = {mu:g}"
    )
    times = _impact_times(steps)
    if steps:
        ax_r.plot(
            times,
            [s.impulse_friction_ratio for s in steps],
            "D",
            color="tab:orange",
            markersize=5,
            label="impact impulse |I_t| / I_n",
        )
    for ax in (ax_f, ax_r):
        _mark_impacts(ax, times)
        ax.legend(**OUTSIDE_LEGEND)
    finite = ratio[np.isfinite(ratio)]
    top = max(1.25 * mu, 1.05 * float(finite.max()) if finite.size else 0.0, 0.1)
    ax_r.set_ylim(0.0, top)
    ax_f.set_ylabel("stance-foot force (N)")
    ax_r.set_ylabel("friction ratio (-)")
    ax_r.set_xlabel("time (s)")
    ax_f.set_title(f"Contact - stance-foot reaction (min F_n = {float(fn.min()):.1f} N) and friction use")
    return fig


def convergence_history(
    torso_errors: ArrayLike, tolerance: float | None = None, initial_error: float | None = None
) -> Figure:
    """Torso error after each impact (the larger of |q3+ - q3^f| in rad and |dq3+ - dq3^f| in rad/s)
    against the step number, on a log scale; ``tolerance`` (same units) as a horizontal line, and the
    error of the initial state (the start's offset from the target) at step 0.
    """
    e = np.asarray(torso_errors, dtype=float)
    if e.ndim != 1 or e.size == 0:
        raise ValueError("convergence: no torso errors (the run has no completed step); nothing to plot")
    if not np.all(np.isfinite(e)) or np.any(e < 0.0):
        raise ValueError(f"convergence: torso errors must be finite and >= 0, got {e.tolist()}")
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0.0):
        raise ValueError(f"convergence: tolerance must be positive, got {tolerance}")
    fig, (ax,) = _new_figure()
    k = np.arange(1, e.size + 1)
    zero = e == 0.0
    label = "torso error after the impact" + (f" (0 drawn at {ERROR_FLOOR:g})" if zero.any() else "")
    ax.semilogy(k, np.maximum(e, ERROR_FLOOR), "o-", linewidth=1.3, markersize=5, label=label)
    if initial_error is not None:
        if not (math.isfinite(initial_error) and initial_error >= 0.0):
            raise ValueError(f"convergence: initial error must be finite and >= 0, got {initial_error}")
        e0 = max(initial_error, ERROR_FLOOR)
        ax.semilogy([0], [e0], "s", mfc="none", color="tab:blue", markersize=7, label="initial state")
        ax.plot([0, 1], [e0, max(e[0], ERROR_FLOOR)], ":", color="tab:blue")
    if tolerance is not None:
        ax.axhline(
            tolerance, color="tab:red", linestyle="--", linewidth=1.2, label=f"tolerance {tolerance:g}"
        )
    ax.set_xlabel("step number (error just after its impact)")
    ax.set_ylabel("max(|q3+ - q3f| (rad), |dq3+ - dq3f| (rad/s))")
    ax.set_title("Convergence to the limit cycle - torso error after each impact")
    ax.set_xlim(-0.5 if initial_error is not None else 0.5, e.size + 0.5)
    ax.legend(loc="upper right", fontsize=9)
    return fig


def torso_errors_from_steps(steps: Sequence[StepRecord], torso_target: Sequence[float]) -> np.ndarray:
    """max(|q3+ - q3^f|, |dq3+ - dq3^f|) after each step's impact, for a target (q3^f, dq3^f)."""
    return np.array([torso_error(s.q_post, s.dq_post, torso_target) for s in steps], dtype=float)


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI` and return the path."""
    path = Path(path)
    fig.savefig(path, format="png", dpi=DPI)
    return path


def speed_history(
    steps: Sequence[StepRecord],
    target_speeds: Sequence[float] | None = None,
    planned_speeds: Sequence[float] | None = None,
) -> Figure:
    """The measured speed of each step (step length / step duration, m/s) against the step number, with the
    commanded speed and the speed of the orbit each step aimed at (the intermediate orbits of a change),
    and a 1 % band around the command."""
    if not steps:
        raise ValueError("speed: the run has no completed step; nothing to plot")
    v = np.array([s.step_length / s.duration for s in steps], dtype=float)
    k = np.arange(v.size)
    fig, (ax,) = _new_figure()
    if target_speeds is not None and np.all(np.isfinite(np.asarray(target_speeds, dtype=float))):
        t = np.asarray(target_speeds, dtype=float)[: v.size]
        ax.step(k, t, where="mid", color="tab:red", linewidth=1.3, label="commanded")
        ax.fill_between(
            k, 0.99 * t, 1.01 * t, step="mid", color="tab:red", alpha=0.15, label="commanded +/- 1 %"
        )
    if planned_speeds is not None and np.all(np.isfinite(np.asarray(planned_speeds, dtype=float))):
        ax.plot(
            k,
            np.asarray(planned_speeds, dtype=float)[: v.size],
            "x",
            color="tab:green",
            markersize=7,
            label="orbit aimed at",
        )
    ax.plot(
        k, v, "o-", color="tab:blue", linewidth=1.2, markersize=4, label="measured (step length / duration)"
    )
    ax.set_xlabel("step number")
    ax.set_ylabel("walking speed (m/s)")
    ax.set_title("Walking speed of each step")
    ax.legend(loc="best", fontsize=9)
    return fig


def ground_profile(
    trajectory: Trajectory, steps: Sequence[StepRecord], ground: Ground | None, leg_length: float
) -> Figure:
    """The walk seen from the side, heights in cm against world x (m): the ground as steps (level without
    ``ground``), the swing foot's path ahead of the stance foot (the full-length leg's end of the rigid
    model; the telescope's own length on an engine that moves it), each footfall, and where the run ended.

    Raises ValueError for a run without samples."""
    t = np.asarray(trajectory.t, dtype=float)
    if t.size < 2:
        raise ValueError("ground profile: the run has fewer than two samples; nothing to plot")
    q = np.asarray(trajectory.q, dtype=float)
    foot_x = np.asarray(trajectory.stance_foot_x, dtype=float)
    foot_y = trajectory.stance_foot_heights
    r = leg_length
    stance_len = np.full(t.size, r)
    swing_len = np.full(t.size, r)
    if trajectory.retraction is not None:
        stance_len = r - np.asarray(trajectory.retraction, dtype=float)[:, 0]
        swing_len = r - np.asarray(trajectory.retraction, dtype=float)[:, 1]
    hip_x = foot_x + stance_len * np.sin(q[:, 0])
    hip_y = foot_y + stance_len * np.cos(q[:, 0])
    swing_x = hip_x - swing_len * np.sin(q[:, 1])
    swing_y = hip_y - swing_len * np.cos(q[:, 1])
    fig, (ax,) = _new_figure()
    x_lo = float(min(foot_x.min(), swing_x.min())) - 0.3
    x_hi = float(max(foot_x.max(), swing_x.max())) + 0.3
    g = ground or Ground()
    inside = [e for e in g.edges if x_lo < e < x_hi]
    xs = np.array([x_lo, *np.repeat(inside, 2), x_hi])
    ys = np.repeat([g.height_at(x) for x in [x_lo, *inside]], 2)
    ax.fill_between(xs, 100 * ys, 100 * (min(ys) - 0.02), color="0.85", linewidth=0)
    ax.plot(xs, 100 * ys, color="0.25", linewidth=1.4, label="ground")
    ahead = swing_x > foot_x
    path_x = np.where(ahead, swing_x, np.nan)
    ax.plot(
        path_x,
        100 * np.where(ahead, swing_y, np.nan),
        color="tab:blue",
        linewidth=1.0,
        label="swing foot (ahead of the stance foot)",
    )
    if steps:
        land = np.array([s.landing_foot for s in steps])
        ax.plot(land[:, 0], 100 * land[:, 1], "v", color="tab:red", markersize=7, label="footfall")
    ax.plot([swing_x[-1]], [100 * swing_y[-1]], "x", color="black", markersize=9, label="last state")
    ax.set_xlim(x_lo, x_hi)
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("height (cm)")
    ax.set_title("The walk from the side: the ground, the swing foot's path and the footfalls")
    ax.legend(loc="best", fontsize=8)
    return fig
