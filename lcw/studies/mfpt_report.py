"""The metastability study's results, per controller and disturbance level (:class:`Measurement`): its
table lines, its JSON and the series of its figure (:func:`lcw.visualization.plot_mfpt`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from lcw.controllers import shared_walker
from lcw.studies.mfpt import ChainResult, PassageResult, Scenario
from lcw.visualization.metastability_figures import MfptSeries

AXES = {
    "noise": "sensor noise sigma_q (rad)",
    "random_push": "random push sigma (N s)",
    "rough_ground": "rough ground sigma (m)",
}
"""The disturbances of the study by name, and the figure's axis label of their level."""


@dataclass(frozen=True)
class Measurement:
    """The MFPT of one scenario both ways.

    Attributes:
        disturbance: a key of :data:`AXES`; level: its level (rad for noise, N s for pushes, m for
            rough ground).
        scenario: the controller under the disturbance; walks, chain: the Monte Carlo and the chain's results
            (None: not measured).
    """

    disturbance: str
    level: float
    scenario: Scenario
    walks: PassageResult | None = None
    chain: ChainResult | None = None

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "controller": self.scenario.label,
            "disturbance": self.disturbance,
            "level": self.level,
            "disturbances": self.scenario.disturbances.as_dict(shared_walker()),
            "walks": None if self.walks is None else self.walks.as_dict(),
            "chain": None if self.chain is None else self.chain.as_dict(),
        }


def _num(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:.3g}"


HEADER = (
    f"{'controller':>10} {'disturbance':>17} | {'walks: falls / steps':>20} {'MFPT':>7} "
    f"{'95 % interval':>17} | {'chain: cells draws falls':>24} {'lambda2':>8} {'1/(1-l2)':>8} "
    f"{'from z*':>7} | cost walks + chain (s)"
)
"""The head of :func:`table_line`'s table."""


def table_line(m: Measurement) -> str:
    """One line of the table under :data:`HEADER`."""
    what = {"noise": f"noise {m.level:g} rad", "random_push": f"push {m.level:g} N s"}.get(
        m.disturbance, f"rough {m.level:g} m"
    )
    line = f"{m.scenario.label:>10} {what:>17} | "
    est = None if m.walks is None else m.walks.estimate
    if est is None:
        line += f"{'-':>20} {'':>7} {'':>17} | "
    else:
        interval = f"[{_num(est.low)}, {_num(est.high)}]"
        line += f"{f'{est.falls} / {est.steps}':>20} {_num(est.mfpt):>7} {interval:>17} | "
    c = m.chain
    if c is None:
        line += f"{'-':>24} {'':>8} {'':>8} {'':>7} | "
    else:
        mc = c.mesh_chain
        counts = f"{mc.mesh.size} {int(mc.draws.sum())} {int(mc.falls.sum())}"
        line += f"{counts:>24} {c.lambda2:8.5f} {_num(c.mfpt):>8} {_num(c.expected_steps):>7} | "
    costs = [f"{r.cost_s:.0f}" if r is not None else "-" for r in (m.walks, m.chain)]
    return line + " + ".join(costs)


def direction_line(m: Measurement) -> str | None:
    """The chain's mesh directions in one line (the section coordinates with a component >= 0.3 of each),
    or None without a chain."""
    c = m.chain
    if c is None:
        return None
    parts = [
        ", ".join(f"{k} {v:+.2f}" for k, v in d["components"].items() if abs(v) >= 0.3) for d in c.directions
    ]
    return (
        f"  {m.scenario.label}, {m.scenario.disturbances.describe(shared_walker())}: mesh directions "
        f"[{'; '.join(parts) or 'none'}] hold {100 * c.explained:.0f} % of the spread; "
        f"{int(c.mesh_chain.outside.sum())} outcomes outside the mesh, residual {c.mesh_chain.residual:.2f}"
    )


def series(measurements: Sequence[Measurement]) -> list[MfptSeries]:
    """The figure's lines: one per controller and disturbance, over its levels (the chain's estimate: the
    expected steps from the orbit)."""
    out = []
    keys = dict.fromkeys((m.scenario.label, m.disturbance) for m in measurements)
    for label, disturbance in keys:
        mine = sorted(
            (m for m in measurements if (m.scenario.label, m.disturbance) == (label, disturbance)),
            key=lambda m: m.level,
        )
        out.append(
            MfptSeries(
                label,
                AXES[disturbance],
                [m.level for m in mine],
                [None if m.walks is None else m.walks.estimate for m in mine],
                [math.nan if m.chain is None else m.chain.expected_steps for m in mine],
            )
        )
    return out


__all__ = ["AXES", "HEADER", "Measurement", "direction_line", "series", "table_line"]
