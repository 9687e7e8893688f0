"""The reduction of the comparison's cases (:mod:`lcw.studies.comparison`) into one table: a row per
disturbance, a column per controller, a pass count per controller, the README's compact table and the
numbers of the figure (:func:`lcw.visualization.comparison_figure`).

A push row (a point and a direction) holds the envelope over the phases (:mod:`lcw.studies.push_envelope`);
its cell shows the minimum over the phases and the phase of it. It passes for a controller when at no phase
its figure is below the reference controller's (the HZD's), within the torque limit and, when the run has
them, at any torque (:func:`phase_verdicts`); the reference's own push rows, and every push row when the
reference is not in the run, count as neither. The other rows carry their own verdict
(:func:`lcw.studies.comparison.run_case`; None, a speed change of a controller that takes no speed command,
counts as neither). The table names the engine its walks ran on
(:class:`lcw.studies.suite_settings.SuiteEngine`) in the first header cell of each of its Markdown tables and
in its dict.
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
    "speed-push": "push in a speed change",
    "double-push": "two pushes",
    "push-train": "push on every step",
    "step-down": "a step down",
    "step-up": "a step up",
}

Envelope = tuple[list[float], list[float], list[bool]]
"""A controller's envelope on one push row: the nominal phases (s), the figure at each (N s) and whether it is
exact (False: a lower bound)."""


def phase_verdicts(mine: dict, reference: dict, prefix: str = "") -> list[bool | None]:
    """Per phase of two push results (:func:`lcw.studies.push_envelope.push_envelope`): True when ``mine``'s
    figure is at least the reference's, False when below it, None when a lower bound leaves it open (a scan
    stopped at the minimum); ``prefix`` "unlimited_" compares the envelopes at any torque. Results of other
    phases give no verdicts."""
    value, exact = ("unlimited_Ns", "unlimited_exact") if prefix else ("value_Ns", "exact")
    a, b = mine.get("phases", []), reference.get("phases", [])
    if len(a) != len(b) or mine.get("nominal_times_s") != reference.get("nominal_times_s"):
        return []
    out: list[bool | None] = []
    for p, q in zip(a, b, strict=True):
        if p[value] >= q[value] - 1e-12:
            out.append(True if q[exact] else None)
        else:
            out.append(False if p[exact] else None)
    return out


def _minimum_text(r: dict, prefix: str = "") -> str:
    value = r[f"{prefix}value_Ns"]
    if math.isnan(value):
        return "-"
    t = r["nominal_times_s"][r[f"{prefix}phase"]]
    return f"{value:.1f} at {t:g} s"


@dataclass
class ComparisonTable:
    """The reduced suite.

    Attributes:
        controllers: the column names (registry names), labels: their table labels.
        rows: the disturbance rows, in order; results: ``(row key, controller) -> case result``.
        reference: the controller push rows are compared with ("hzd"), or None.
        engine: the label of the engine the walks ran on
            (:attr:`lcw.studies.suite_settings.SuiteEngine.label`).
    """

    controllers: list[str]
    labels: dict[str, str]
    rows: list[Row]
    results: dict[tuple[str, str], dict]
    reference: str | None
    engine: str = "lcw"

    def result(self, row: Row, name: str) -> dict | None:
        """The case result of ``name`` on ``row`` (None if the case was not run)."""
        return self.results.get((row.key, name))

    def passed(self, row: Row, name: str) -> bool | None:
        """The verdict of a cell (module doc); None when it counts as neither."""
        r = self.result(row, name)
        if r is None:
            return None
        if r.get("fault"):
            return False
        if row.kind != "push":
            return None if r["passed"] is None else bool(r["passed"])
        ref = self.result(row, self.reference) if self.reference and name != self.reference else None
        if ref is None or ref.get("fault"):
            return None
        verdicts = phase_verdicts(r, ref, "")
        if "unlimited_value_Ns" in r and "unlimited_value_Ns" in ref:
            verdicts += phase_verdicts(r, ref, "unlimited_")
        if not verdicts or any(v is False for v in verdicts):
            return None if not verdicts else False
        return True if all(verdicts) else None

    def below_reference(self, row: Row, name: str) -> list[str]:
        """The phases of a push cell below the reference's, as text: the phase, the two figures and the first
        impulse not recovered and how, e.g. "0.35 s: 4.5 < 7.0 N s (5.0 N s: slipped in step 2)"; "at any
        torque" for the envelope without the limit."""
        r, ref = self.result(row, name), self.result(row, self.reference) if self.reference else None
        if row.kind != "push" or r is None or ref is None or r.get("fault") or ref.get("fault"):
            return []
        out = []
        for prefix, where in (("", ""), ("unlimited_", " at any torque")):
            if f"{prefix}value_Ns" not in r or f"{prefix}value_Ns" not in ref:
                continue
            key = "unlimited_Ns" if prefix else "value_Ns"
            for i, v in enumerate(phase_verdicts(r, ref, prefix)):
                if v is False:
                    p, theirs = r["phases"][i], ref["phases"][i][key]
                    failed = p[f"{prefix}failure"]
                    first = p[key] + self._resolution(r)
                    how = f" ({first:.1f} N s: {failed})" if failed else ""
                    out.append(f"{r['nominal_times_s'][i]:g} s{where}: {p[key]:.1f} < {theirs:.1f} N s{how}")
        return out

    @staticmethod
    def _resolution(r: dict) -> float:
        """The grid's spacing of a push result (its first failure above its figure at some phase)."""
        gaps = [p["failed_at_Ns"] - p["value_Ns"] for p in r["phases"] if p.get("failed_at_Ns") is not None]
        return min(gaps) if gaps else math.nan

    def counts(self, name: str) -> dict[str, tuple[int, int]]:
        """Per row kind: (cases passed, cases counted)."""
        out = {}
        for kind in KINDS:
            verdicts = [self.passed(r, name) for r in self.rows if r.kind == kind]
            counted = [v for v in verdicts if v is not None]
            if verdicts:
                out[kind] = (sum(counted), len(counted))
        return out

    def largest_step(self, kind: str, name: str) -> str:
        """The largest height (cm) of the ``kind`` rows ("step-down", "step-up") that ``name`` walked at every
        position, every smaller height walked too ("none": not even the smallest; "-": no results)."""
        rows = [r for r in self.rows if r.kind == kind and r.edge]
        verdicts = [(abs(r.edge[2]), self.passed(r, name)) for r in rows]
        if not verdicts or any(v is None for _, v in verdicts):
            return "-"
        best = None
        for h in sorted({h for h, _ in verdicts}):
            if not all(v for x, v in verdicts if x == h):
                break
            best = h
        return "none" if best is None else f"{100 * best:g} cm"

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

    def failures(self, name: str) -> list[str]:
        """A line per failed cell of ``name``: the row and how it failed (a push row: the phases below the
        reference's, :meth:`below_reference`)."""
        out = []
        for row in self.rows:
            if self.passed(row, name) is not False:
                continue
            r = self.result(row, name) or {}
            if row.kind == "push" and not r.get("fault"):
                out.append(
                    f"{row.label}: below the reference at {'; '.join(self.below_reference(row, name))}"
                )
            else:
                out.append(f"{row.label}: {self.cell(row, name)}")
        return out

    def markdown(self) -> str:
        """The full table (a row per disturbance) and the summary lines."""
        head = (
            f"| disturbance (engine: {self.engine}) | "
            + " | ".join(self.labels[n] for n in self.controllers)
            + " |"
        )
        out = [head, "|---" * (len(self.controllers) + 1) + "|"]
        for row in self.rows:
            out.append(f"| {row.label} | " + " | ".join(self.cell(row, n) for n in self.controllers) + " |")
        return "\n".join(out + [""] + [f"- {line}" for line in self.summary_lines()])

    def envelope_markdown(self) -> str:
        """The push envelopes: a row per push row and controller, a column per phase (N s; "≥" marks a lower
        bound)."""
        pushes = [r for r in self.rows if r.kind == "push"]
        times = next(
            (
                res["nominal_times_s"]
                for r in pushes
                for n in self.controllers
                if (res := self.result(r, n)) and "nominal_times_s" in res
            ),
            None,
        )
        if times is None:
            return ""
        out = [
            f"| push (engine: {self.engine}) | controller | " + " | ".join(f"{t:g} s" for t in times) + " |"
        ]
        out.append("|---" * (len(times) + 2) + "|")
        for row in pushes:
            for n in self.controllers:
                r = self.result(row, n)
                if r is None or "phases" not in r:
                    continue
                cells = []
                for p in r["phases"]:
                    text = ("" if p["exact"] else "≥ ") + f"{p['value_Ns']:.1f}"
                    if "unlimited_Ns" in p:
                        text += f" ({'' if p['unlimited_exact'] else '≥ '}{p['unlimited_Ns']:.1f})"
                    cells.append(text)
                out.append(f"| {row.label} | {self.labels[n]} | " + " | ".join(cells) + " |")
        return "\n".join(out)

    def compact_markdown(self) -> str:
        """The README's table: the push envelopes' minima per point and direction (and the phase of each), the
        pass counts of the other row kinds, the totals."""
        head = f"| engine: {self.engine} | " + " | ".join(self.labels[n] for n in self.controllers) + " |"
        out = [head, "|---" * (len(self.controllers) + 1) + "|"]
        for row in self.rows:
            if row.kind == "push":
                cells = []
                for n in self.controllers:
                    r = self.result(row, n)
                    cells.append("-" if r is None or r.get("fault") else _minimum_text(r))
                out.append(f"| {row.label}: least over the phases (N s) | " + " | ".join(cells) + " |")
        for kind in KINDS[1:]:
            if any(r.kind == kind for r in self.rows):
                cells = []
                for n in self.controllers:
                    p, total = self.counts(n).get(kind, (0, 0))
                    cells.append(f"{p} of {total}" if total else "-")
                out.append(f"| {KIND_NAMES[kind]}: passed | " + " | ".join(cells) + " |")
        for kind in ("step-down", "step-up"):
            if any(r.kind == kind for r in self.rows):
                cells = [self.largest_step(kind, n) for n in self.controllers]
                out.append(
                    f"| {KIND_NAMES[kind]}: the largest walked at every position | "
                    + " | ".join(cells)
                    + " |"
                )
        totals = []
        for n in self.controllers:
            c = self.counts(n)
            totals.append(f"{sum(p for p, _ in c.values())} of {sum(k for _, k in c.values())}")
        out.append("| all cases passed (pushes: at no phase below the HZD's) | " + " | ".join(totals) + " |")
        return "\n".join(out)

    def figure_data(
        self,
    ) -> tuple[dict[str, dict[str, Envelope]], list[str], dict[str, list[bool | None]]]:
        """(per push row's label, per controller label: its :data:`Envelope` within the torque limit; the
        other rows' labels; their verdict per controller label) for
        :func:`lcw.visualization.comparison_figure`."""
        envelopes: dict[str, dict[str, Envelope]] = {}
        for row in (r for r in self.rows if r.kind == "push"):
            lines: dict[str, Envelope] = {}
            for n in self.controllers:
                r = self.result(row, n)
                if r is not None and "phases" in r:
                    lines[self.labels[n]] = (
                        list(r["nominal_times_s"]),
                        [p["value_Ns"] for p in r["phases"]],
                        [bool(p["exact"]) for p in r["phases"]],
                    )
            envelopes[row.label] = lines
        others = [r for r in self.rows if r.kind != "push"]
        verdicts = {self.labels[n]: [self.passed(r, n) for r in others] for n in self.controllers}
        return envelopes, [r.short for r in others], verdicts

    def as_dict(self) -> dict:
        """JSON-ready: every cell's text and verdict, the summary and each controller's failures."""
        return {
            "engine": self.engine,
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
            "failures": {n: self.failures(n) for n in self.controllers},
        }


def cell_text(row: Row, r: dict, verdict: bool | None = None) -> str:
    """The text of a case result: a push row's minimum over the phases and its phase (N s, s; at any torque in
    parentheses) and, with a ``verdict``, its mark; the other rows' verdict, with the speed and peak torque or
    what failed; a case without a result (its ``fault``, :mod:`lcw.studies.comparison_cases`) its status."""
    if r.get("fault"):
        return f"✗ {r['status']}"
    if row.kind == "push":
        text = _minimum_text(r) + (
            f" ({_minimum_text(r, 'unlimited_')})" if "unlimited_value_Ns" in r else ""
        )
        return text if verdict is None else text + (" ✓" if verdict else " ✗")
    if r["passed"] is None:
        return f"n/a ({r['status']})"
    if r["passed"]:
        what = "orbit" if row.kind in ("slope", "mass", "speed-push") else "walks"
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
    engine: str = "lcw",
) -> ComparisonTable:
    """The :class:`ComparisonTable` of the case results (:func:`lcw.studies.comparison.run_case`) of
    ``controllers`` on ``rows``, in any order; ``reference``: the controller push rows are compared with
    (None, or a controller not among them: push rows count as neither); ``engine``: the label of the engine
    they ran on."""
    table = {(r["row"], r["controller"]): r for r in results}
    ref = reference if reference in controllers else None
    return ComparisonTable(list(controllers), dict(labels), list(rows), table, ref, engine)
