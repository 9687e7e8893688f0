"""The figure of the metastability study: the mean first passage time against the disturbance's level, one
line per controller, a panel per disturbance (``scripts/metastability.py``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lcw.analysis.metastability import PassageEstimate


@dataclass(frozen=True)
class MfptSeries:
    """One controller under one disturbance over its levels.

    Attributes:
        label: the controller's name (one colour per label across the panels).
        disturbance: the level's axis label, e.g. "sensor noise sigma_q (rad)" (one panel per axis label).
        levels: the levels (increasing).
        walks: the Monte Carlo estimate at each level (None: not measured).
        mesh: the step-to-step chain's expected steps from the orbit at each level (nan: not measured; inf:
            no fall reachable on the mesh).
    """

    label: str
    disturbance: str
    levels: Sequence[float]
    walks: Sequence[PassageEstimate | None]
    mesh: Sequence[float]


def plot_mfpt(series: Sequence[MfptSeries], path: str | Path, title: str = "") -> Path:
    """MFPT (steps, log scale) against the level (log scale too where a panel's levels span a decade or
    more, the chain's points then beside the walks'): the walks' maximum-likelihood estimate with its interval
    (a walk set without a fall: its lower bound, a triangle pointing up), the chain's estimate dashed (an
    infinite one at the panel's top, a triangle pointing up)."""
    panels = list(dict.fromkeys(s.disturbance for s in series))
    labels = list(dict.fromkeys(s.label for s in series))
    colours = {label: f"C{i % 10}" for i, label in enumerate(labels)}
    fig = Figure(figsize=(5.2 * max(1, len(panels)), 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(1, max(1, len(panels))))
    finite = [
        v
        for s in series
        for v in [*(w.low for w in s.walks if w), *(w.mfpt for w in s.walks if w), *s.mesh]
        if math.isfinite(v) and v > 0
    ]
    top = 3.0 * max(finite) if finite else 10.0
    for ax, panel in zip(axes, panels, strict=False):
        ticks = sorted({float(v) for s in series if s.disturbance == panel for v in s.levels})
        log = bool(ticks) and ticks[0] > 0.0 and ticks[-1] >= 10.0 * ticks[0]  # levels over a decade or more
        for s in (s for s in series if s.disturbance == panel):
            c, x = colours[s.label], np.asarray(s.levels, dtype=float)
            est = [(xi, w) for xi, w in zip(x, s.walks, strict=True) if w is not None]
            fell = [(xi, w) for xi, w in est if w.falls]
            if fell:
                xs = np.array([xi for xi, _ in fell])
                mid = np.array([w.mfpt for _, w in fell])
                lo = mid - np.array([w.low for _, w in fell])
                hi = np.array([min(w.high, top) for _, w in fell]) - mid
                ax.errorbar(xs, mid, yerr=[lo, hi], color=c, marker="o", capsize=3, label=f"{s.label}: walks")
            bounds = [(xi, w.low) for xi, w in est if not w.falls]
            if bounds:
                ax.scatter(
                    *zip(*bounds, strict=True),
                    edgecolors=c,
                    marker="^",
                    facecolors="none",
                    s=50,
                    label=f"{s.label}: walks, no fall (lower end)",
                )
            m = np.asarray(s.mesh, dtype=float)
            shown = np.isfinite(m)
            x = x * 1.08 if log else x  # the chain's points beside the walks' intervals
            if shown.any():
                ax.plot(x[shown], m[shown], color=c, ls="--", marker="x", label=f"{s.label}: chain")
            if np.isinf(m).any():
                inf = np.isinf(m)
                ax.scatter(
                    x[inf],
                    np.full(int(inf.sum()), top),
                    color=c,
                    marker="^",
                    s=50,
                    label=f"{s.label}: chain, inf",
                )
        if log:
            ax.set_xscale("log")
            ax.minorticks_off()
        ax.set_xticks(ticks, [f"{v:g}" for v in ticks], rotation=45 if log and len(ticks) > 5 else 0)
        ax.set_yscale("log")
        ax.set_ylim(0.8, top * 1.5)
        ax.set_xlabel(panel)
        ax.set_ylabel("mean first passage time (steps)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return Path(path)


__all__ = ["MfptSeries", "plot_mfpt"]
