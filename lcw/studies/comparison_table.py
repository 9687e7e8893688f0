"""The reduction of the comparison's cases (:mod:`lcw.studies.comparison`) into one table: a row per
disturbance, a column per controller, a pass count per controller, the README's compact table and the
numbers of the figure (:func:`lcw.visualization.comparison_figure`).

A push row passes for a controller when its largest recovered impulse (within the torque limit) is at least
the reference controller's (the HZD's); the reference's own push rows, and every push row when the reference
is not in the run, count as neither. The other rows carry their own verdict
(:func:`lcw.studies.comparison.run_case`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from lcw.studies.comparison import KINDS, Row

KIND_NAMES = {
    "push": "pushes",
    "slope": "slopes",
    "mass": "torso mass",
    "noise": "noise",
    "mixture": "mixtures",
}


@dataclass
class ComparisonTable:
    """The reduced suite.

    Attributes:
        controllers: the column names (registry names), labels: their table labels.
        rows: the disturbance rows, in order; results: ``(row key, controller) -> case result``.
        reference: the controller push rows are compared with ("hzd"), or None.
    """

    controllers: list[str]
    labels: dict[str, str]
    rows: list[Row]
    results: dict[tuple[str, str], dict]
    reference: str | None

    def result(self, row: Row, name: str) -> dict | None:
        """The case result of ``name`` on ``row`` (None if the case was not run)."""
        return self.results.get((row.key, name))

    def passed(self, row: Row, name: str) -> bool | None:
        """The verdict of a cell (module doc); None when it counts as neither."""
        r = self.result(row, name)
        if r is None:
            return None
        if row.kind != "push":
            return bool(r["passed"])
        ref = self.result(row, self.reference) if self.reference and name != self.reference else None
        return None if ref is None else r["value_Ns"] >= ref["value_Ns"] - 1e-12

    def counts(self, name: str) -> dict[str, tuple[int, int]]:
        """Per row kind: (cases passed, cases counted)."""
        out = {}
        for kind in KINDS:
            verdicts = [self.passed(r, name) for r in self.rows if r.kind == kind]
            counted = [v for v in verdicts if v is not None]
            if verdicts:
                out[kind] = (sum(counted), len(counted))
        return out

    def cell(self, row: Row, name: str) -> str:
        """The table's text of a cell (:func:`cell_text`)."""
        r = self.result(row, name)
        return "-" if r is None else cell_text(row, r, self.passed(row, name))

    def summary_lines(self) -> list[str]:
        """A line per controller: cases passed of the total, and per row kind."""
        lines = []
        for name in self.controllers:
            counts = self.counts(name)
            passed = sum(p for p, _ in counts.values())
            total = sum(n for _, n in counts.values())
            parts = []
            for kind, (p, n) in counts.items():
                if kind == "push" and name == self.reference:
                    parts.append("pushes: the reference")
                elif kind == "push" and n == 0:
                    parts.append("pushes: no reference")
                else:
                    parts.append(f"{KIND_NAMES[kind]} {p}/{n}")
            lines.append(f"{self.labels[name]}: {passed} of {total} cases passed ({'; '.join(parts)})")
        return lines

    def markdown(self) -> str:
        """The full table (a row per disturbance) and the summary lines."""
        head = "| disturbance | " + " | ".join(self.labels[n] for n in self.controllers) + " |"
        out = [head, "|---" * (len(self.controllers) + 1) + "|"]
        for row in self.rows:
            out.append(f"| {row.label} | " + " | ".join(self.cell(row, n) for n in self.controllers) + " |")
        return "\n".join(out + [""] + [f"- {line}" for line in self.summary_lines()])

    def compact_markdown(self) -> str:
        """The README's table: the pushes per point and direction (at the suite's times), the pass counts of
        the other row kinds, the totals."""
        head = "| | " + " | ".join(self.labels[n] for n in self.controllers) + " |"
        out = [head, "|---" * (len(self.controllers) + 1) + "|"]
        groups: dict[tuple[str, float], list[Row]] = {}
        for row in self.rows:
            if row.kind == "push":
                groups.setdefault((row.point, row.direction), []).append(row)
        for (point, direction), rows in groups.items():
            times = " / ".join(f"{r.time:g}" for r in rows)
            label = (
                f"largest push within the torque limit (N s), {point} "
                f"{'forward' if direction > 0 else 'backward'}, at {times} s"
            )
            cells = [" / ".join(self._value(r, n) for r in rows) for n in self.controllers]
            out.append(f"| {label} | " + " | ".join(cells) + " |")
        for kind in KINDS[1:]:
            if any(r.kind == kind for r in self.rows):
                cells = []
                for n in self.controllers:
                    p, total = self.counts(n).get(kind, (0, 0))
                    cells.append(f"{p} of {total}")
                out.append(f"| {KIND_NAMES[kind]}: passed | " + " | ".join(cells) + " |")
        totals = []
        for n in self.controllers:
            c = self.counts(n)
            totals.append(f"{sum(p for p, _ in c.values())} of {sum(k for _, k in c.values())}")
        out.append("| all cases passed (pushes: at least the HZD's) | " + " | ".join(totals) + " |")
        return "\n".join(out)

    def _value(self, row: Row, name: str) -> str:
        r = self.result(row, name)
        return "-" if r is None else f"{r['value_Ns']:.1f}"

    def figure_data(
        self,
    ) -> tuple[list[str], dict[str, list[float]], list[str], dict[str, list[bool | None]]]:
        """(push row labels, largest recovered impulse per controller label, the other rows' labels, their
        verdict per controller label) for :func:`lcw.visualization.comparison_figure`."""
        pushes = [r for r in self.rows if r.kind == "push"]
        others = [r for r in self.rows if r.kind != "push"]
        values = {
            self.labels[n]: [(self.result(r, n) or {}).get("value_Ns", math.nan) for r in pushes]
            for n in self.controllers
        }
        verdicts = {self.labels[n]: [self.passed(r, n) for r in others] for n in self.controllers}
        return [r.short for r in pushes], values, [r.short for r in others], verdicts

    def as_dict(self) -> dict:
        """JSON-ready: every cell's text and verdict, and the summary."""
        return {
            "controllers": self.controllers,
            "reference": self.reference,
            "rows": [
                {
                    "key": r.key,
                    "kind": r.kind,
                    "label": r.label,
                    "cells": {
                        n: {"text": self.cell(r, n), "passed": self.passed(r, n)} for n in self.controllers
                    },
                }
                for r in self.rows
            ],
            "counts": {n: {k: list(v) for k, v in self.counts(n).items()} for n in self.controllers},
            "summary": self.summary_lines(),
        }


def cell_text(row: Row, r: dict, verdict: bool | None = None) -> str:
    """The text of a case result: a push row's largest impulse (N s; at any torque in parentheses) and, with a
    ``verdict``, its mark; the other rows' verdict, with the speed and peak torque or what failed; a case
    without a result (its ``fault``, :mod:`lcw.studies.comparison_cases`) its status."""
    if r.get("fault"):
        return f"✗ {r['status']}"
    if row.kind == "push":
        text = f"{r['value_Ns']:.1f}" + (f" ({r['unlimited_Ns']:.1f})" if "unlimited_Ns" in r else "")
        return text if verdict is None else text + (" ✓" if verdict else " ✗")
    if r["passed"]:
        what = "orbit" if row.kind in ("slope", "mass") else "walks"
        return f"✓ {what} {r['speed_m_per_s']:.2f} m/s, {r['peak_torque_Nm']:.0f} N m"
    if r["status"] != "walking":
        why = f"{r['status']} in step {r['steps_taken']}"
    elif not r["within_torque_limit"]:
        why = f"peak {r['peak_torque_Nm']:.0f} N m"
    elif not r["settled"]:
        why = "no periodic orbit"
    else:
        why = f"speed {r['speed_m_per_s']:.2f} m/s"
    return f"✗ {why}"


def reduce_cases(
    results: Sequence[dict],
    rows: Sequence[Row],
    controllers: Sequence[str],
    labels: dict[str, str],
    reference: str | None = "hzd",
) -> ComparisonTable:
    """The :class:`ComparisonTable` of the case results (:func:`lcw.studies.comparison.run_case`) of
    ``controllers`` on ``rows``, in any order; ``reference``: the controller push rows are compared with
    (None, or a controller not among them: push rows count as neither)."""
    table = {(r["row"], r["controller"]): r for r in results}
    ref = reference if reference in controllers else None
    return ComparisonTable(list(controllers), dict(labels), list(rows), table, ref)
