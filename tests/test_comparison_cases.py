"""lcw.studies.comparison_cases: the suite's cases through the sweep engine give the results of
lcw.studies.comparison.run_case called directly, back from the table's rows; a faulty case is a failed
cell of the reduced table."""

from __future__ import annotations

import json

from lcw.controllers import ControllerRef
from lcw.studies.comparison import SuiteSettings, run_case, suite_cases, suite_rows
from lcw.studies.comparison_cases import case_result, sweep_cases
from lcw.studies.comparison_table import reduce_cases
from lcw.sweeps import Sweep, SweepOptions, read_rows

TINY = SuiteSettings(
    kinds=("push", "mass"),
    steps=3,
    push_points=("hip",),
    push_directions=("forward",),
    push_times=(0.4,),
    resolution=2.0,
    max_push=4.0,
    torso_masses=(9.0,),
)


def _plain(result):
    return json.dumps({k: v for k, v in result.items() if k != "wall_time_s"}, sort_keys=True)


def test_suite_cases_on_the_sweep_are_the_direct_runs(tmp_path):
    rows = suite_rows(TINY, 10.0)
    cases = suite_cases([ControllerRef("hzd")], rows)
    table = tmp_path / "suite.parquet"
    with Sweep(SweepOptions(table=table, progress=False)) as sweep:
        swept = sweep.run(sweep_cases(cases, TINY))
    assert [r["status"] for r in swept][0] == "bisected" and all(r["fault"] is None for r in swept)
    back = [case_result(r) for r in read_rows(table)]
    direct = [run_case(c, TINY) for c in cases]
    assert [_plain(r) for r in back] == [_plain(r) for r in direct]
    assert [list(r) for r in back] == [list(r) for r in direct]  # the keys in run_case's order
    reduced = reduce_cases(back, rows, ["hzd"], {"hzd": "hzd"})
    assert reduced.markdown() == reduce_cases(direct, rows, ["hzd"], {"hzd": "hzd"}).markdown()


def test_a_case_without_a_result_is_a_failed_cell():
    rows = suite_rows(TINY, 10.0)
    bad = sweep_cases(suite_cases([ControllerRef("hzd", overrides=("alpha=3",))], rows), TINY)
    with Sweep(SweepOptions(progress=False)) as sweep:
        got = sweep.run(bad)
    assert {r["status"] for r in got} == {"error"} and all("alpha" in r["fault"] for r in got)
    results = [case_result(r) for r in got]
    table = reduce_cases(results, rows, ["hzd"], {"hzd": "hzd"})
    assert table.cell(rows[1], "hzd") == "✗ error" and table.counts("hzd")["mass"] == (0, 1)
