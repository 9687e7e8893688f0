"""The cases of ``scripts/disturb.py --suite`` (:mod:`lcw.studies.comparison`) on the sweep engine
(:mod:`lcw.sweeps.campaign`): one :class:`SuiteCase` per controller and disturbance row.

A case's parameters are the controller's columns (name, ``--set`` overrides), the row's key and kind (``row``,
``row_kind``), the engine's (``engine``, ``control_rate_Hz``,
:meth:`lcw.studies.suite_settings.SuiteEngine.columns`) and the suite's settings as canonical JSON
(``settings``: a row's disturbance is a function of its key and the settings); its outcome is
:func:`lcw.studies.comparison.run_case`'s result, flat, with ``result_columns`` naming its keys. A push row's
``status`` is "scanned" (the verdict comes from the reduction), the other rows' the simulator's.
:func:`case_result` gives the result back from a row, for the reduction
(:func:`lcw.studies.comparison_table.reduce_cases`); a case without a result gives its fault (``status`` and
``fault``), which the table shows as a failed cell.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

from lcw.controllers import ControllerRef
from lcw.studies.comparison import Case, Row, SuiteEngine, SuiteSettings, run_case, suite_context
from lcw.sweeps import FAULTS, flat

MOVED = ("controller", "row", "kind", "engine", "wall_time_s")
"""Keys of a case result that are parameters or bookkeeping of its row."""


def settings_text(settings: SuiteSettings) -> str:
    """The settings as canonical JSON (sorted keys; floats exactly)."""
    return json.dumps(dataclasses.asdict(settings), sort_keys=True, separators=(",", ":"), default=str)


@dataclass(frozen=True)
class SuiteCase:
    """One controller on one row of the suite, on an engine, with the suite's settings (module doc)."""

    kind: ClassVar[str] = "suite"
    controller: ControllerRef
    row: Row
    settings: SuiteSettings
    engine: SuiteEngine = dataclasses.field(default_factory=SuiteEngine)

    def parameters(self) -> dict:
        return flat(
            {
                **self.controller.columns(),
                "row": self.row.key,
                "row_kind": self.row.kind,
                **self.engine.columns(),
                "settings": settings_text(self.settings),
            }
        )

    def prepare(self) -> None:
        suite_context(self.controller)

    def run(self) -> dict:
        result = run_case(Case(self.controller, self.row, self.engine), self.settings)
        out = {k: v for k, v in result.items() if k not in MOVED}
        columns = list(out)
        return {"status": out.pop("status", "scanned"), **out, "result_columns": columns}


def sweep_cases(cases: Sequence[Case], settings: SuiteSettings) -> list[SuiteCase]:
    """The :class:`SuiteCase` of each of :func:`lcw.studies.comparison.suite_cases`' cases."""
    return [SuiteCase(c.controller, c.row, settings, c.engine) for c in cases]


def case_result(row: dict) -> dict:
    """The :func:`lcw.studies.comparison.run_case` result of a suite row (module doc); a case without a
    result: its ``status`` and ``fault``, no verdict, a push row's impulse NaN."""
    head = {
        "controller": row["controller"],
        "row": row["row"],
        "kind": row["row_kind"],
        "engine": row.get("engine") or "lcw",
    }
    if row["status"] in FAULTS:
        fault = {"passed": False, "status": row["status"], "fault": row["fault"]}
        return {
            **head,
            **fault,
            **({"value_Ns": math.nan} if row["row_kind"] == "push" else {}),
            "wall_time_s": row["wall_time_s"],
        }
    return {**head, **{k: row[k] for k in row["result_columns"]}, "wall_time_s": row["wall_time_s"]}
