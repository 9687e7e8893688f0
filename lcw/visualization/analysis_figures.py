"""Figures of the analyses: basin heat maps, disturbance rejection (largest pushes, an example push, the
comparison suite)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lcw.analysis.basin import BasinResult
from lcw.sim import SimulationResult


def plot_basin(basin: BasinResult, path: str, title: str = "") -> None:
    """Two heat maps side by side: steps to converge (white: not converged) and peak |u| (N m)."""
    fig = Figure(figsize=(11, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    extent = (basin.rates[0], basin.rates[-1], basin.offsets[0], basin.offsets[-1])
    settle = np.where(basin.converged, basin.settle_step, np.nan).astype(float)
    im0 = axes[0].imshow(
        settle, origin="lower", aspect="auto", extent=extent, cmap="viridis", interpolation="nearest"
    )
    fig.colorbar(im0, ax=axes[0], label=f"steps until |z - z*| <= {basin.tol:.0e}")
    axes[0].set_title("converged (colour) / not (white)")
    peak = np.where(np.isfinite(basin.peak_torque), basin.peak_torque, np.nan)
    im1 = axes[1].imshow(
        peak, origin="lower", aspect="auto", extent=extent, cmap="magma", interpolation="nearest"
    )
    fig.colorbar(im1, ax=axes[1], label="peak |u| over the run (N m)")
    if basin.torque_limit is not None:
        bad = basin.converged & (basin.peak_torque > basin.torque_limit)
        ii, jj = np.nonzero(bad)
        axes[1].scatter(
            basin.rates[jj],
            basin.offsets[ii],
            marker="x",
            color="cyan",
            s=18,
            label=f"converged but |u| > {basin.torque_limit:g} N m",
        )
        if len(ii):
            axes[1].legend(loc="upper right", fontsize=8)
    ii, jj = np.nonzero(~basin.converged)
    axes[1].scatter(basin.rates[jj], basin.offsets[ii], marker=".", color="white", s=10)
    for ax in axes:
        ax.set_xlabel("torso rate perturbation d(dq3) (rad/s)")
        ax.set_ylabel("torso angle perturbation d(q3) (rad)")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)


def push_example(
    runs: Sequence[tuple[str, SimulationResult]], torque_limit: float, title: str, path: Path
) -> Path:
    """Torso angle and the larger hip torque over time after the same push, one line per controller
    (``runs``: (label, simulation)); the torque limit dashed."""
    fig = Figure(figsize=(9, 6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 1, sharex=True)
    for label, res in runs:
        tr = res.trajectory
        axes[0].plot(tr.t, tr.q[:, 2], label=f"{label}: {'walks' if res.ok else res.status}")
        axes[1].plot(tr.t, np.abs(tr.u).max(axis=1), label=label)
    axes[0].set_ylabel("torso angle q3 (rad)")
    axes[1].axhline(torque_limit, color="gray", ls="--", lw=0.8)
    axes[1].set_ylabel("max(|u1|, |u2|) (N m)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    fig.savefig(path, dpi=110)
    return Path(path)


def push_bars(
    largest: dict[str, dict[str, float]],
    keys: Sequence[str],
    variants: Sequence[tuple[str, str | None, str]],
    path: Path,
) -> Path:
    """Bars of the largest recovered push (N s) per direction (``keys``, e.g. "hip_forward") and controller
    (``largest[label][key + suffix]``); ``variants``: (suffix, hatch, label suffix), e.g. the runs within the
    torque limit."""
    fig = Figure(figsize=(9, 4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    bars = [
        (label + extra, [rows.get(k + suffix, np.nan) for k in keys], hatch)
        for label, rows in largest.items()
        for suffix, hatch, extra in variants
    ]
    _grouped_bars(ax, [k.replace("_", " ") for k in keys], bars)
    fig.savefig(path, dpi=110)
    return Path(path)


def _grouped_bars(ax, groups: Sequence[str], bars: Sequence[tuple[str, Sequence[float], str | None]]) -> None:  # noqa: ANN001
    """A group of bars per entry of ``groups``, one bar per (label, values, hatch) of ``bars``."""
    width = 0.8 / max(len(bars), 1)
    x = np.arange(len(groups))
    for i, (label, values, hatch) in enumerate(bars):
        ax.bar(x + (i - 0.5 * len(bars) + 0.5) * width, values, width, label=label, hatch=hatch)
    ax.set_xticks(x, groups)
    ax.set_ylabel("largest recovered impulse (N s)")
    ax.legend(fontsize=8)


def comparison_figure(
    envelopes: dict[str, dict[str, tuple[Sequence[float], Sequence[float], Sequence[bool]]]],
    other_labels: Sequence[str],
    verdicts: dict[str, Sequence[bool | None]],
    path: Path,
    title: str = "",
    reference: str | None = None,
) -> Path:
    """The comparison of the disturbance suite: a panel per push row (a point and a direction) with each
    controller's envelope, the largest impulse recovered within the torque limit (N s) against the push's
    phase in the step (s) (``envelopes``: row label -> controller label -> (phases, figures, exact); a lower
    bound is an open marker, the ``reference`` controller's line dashed), and a pass/fail matrix of the other
    rows (``verdicts``: label -> True, False or None per row)."""
    rows = (1 if envelopes else 0) + (1 if other_labels else 0)
    fig = Figure(
        figsize=(max(10.0, 0.3 * len(other_labels)), 3.6 * max(rows, 1) + 0.4),
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(max(rows, 1), max(len(envelopes), 1))
    if envelopes:
        for k, (label, lines) in enumerate(envelopes.items()):
            ax = fig.add_subplot(grid[0, k])
            for j, (name, (times, values, exact)) in enumerate(lines.items()):
                t, v = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
                closed = np.asarray(exact, dtype=bool)
                color = f"C{j}"
                ax.plot(t, v, "--" if name == reference else "-", color=color, linewidth=1.3, label=name)
                ax.plot(t[closed], v[closed], "o", color=color, markersize=4)
                ax.plot(t[~closed], v[~closed], "o", color=color, markersize=5, markerfacecolor="none")
            ax.set_title(label, fontsize=9)
            ax.set_xlabel("push phase (s after the step's start)", fontsize=8)
            if k == 0:
                ax.set_ylabel("largest push recovered (N s)", fontsize=8)
                ax.legend(fontsize=7, loc="best")
            ax.set_ylim(bottom=0.0)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
    if other_labels:
        ax = fig.add_subplot(grid[rows - 1, :])
        names = list(verdicts)
        code = {True: 1.0, False: 0.0, None: np.nan}
        cells = np.array([[code[v] for v in verdicts[n]] for n in names], dtype=float)
        ax.imshow(cells, cmap="RdYlGn", vmin=-0.2, vmax=1.2, aspect="auto", interpolation="nearest")
        for (i, j), v in np.ndenumerate(cells):
            ax.text(j, i, "-" if np.isnan(v) else ("✓" if v else "✗"), ha="center", va="center", fontsize=7)
        ax.set_yticks(range(len(names)), names, fontsize=8)
        ax.set_xticks(range(len(other_labels)), other_labels, rotation=70, ha="right", fontsize=6)
        ax.set_title("persistent disturbances, noise and combinations", fontsize=9)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return Path(path)


def plot_gait_family(
    speeds: Sequence[float],
    series: Sequence[tuple[str, Sequence[float], str]],
    path: Path,
    title: str = "The gait family",
    limits: Sequence[tuple[int, float, str]] = (),
) -> Path:
    """One panel per ``(label, values, unit)`` of ``series`` against the walking speed (m/s), e.g. the cost
    of transport, the peak torque and the unstable multiplier of the uncontrolled step map along the gait
    family; ``limits``: horizontal lines ``(panel, value, label)`` (a bound)."""
    v = np.asarray(speeds, dtype=float)
    fig = Figure(figsize=(7.5, 2.2 * len(series) + 0.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, values, unit) in zip(axes, series, strict=True):
        ax.plot(v, np.asarray(values, dtype=float), "o-", markersize=4, linewidth=1.3)
        ax.set_ylabel(f"{label}" + (f" ({unit})" if unit else ""))
        ax.grid(True, alpha=0.3)
    for panel, value, label in limits:
        axes[panel].axhline(value, color="tab:red", linestyle="--", linewidth=1.0, label=label)
        axes[panel].legend(loc="best", fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("walking speed (m/s)")
    path = Path(path)
    fig.savefig(path, format="png")
    return path
