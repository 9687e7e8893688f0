"""lcw.studies.comparison_cases: the suite's cases through the sweep engine give the results of
lcw.studies.comparison.run_case called directly, back from the table's rows; a faulty case is a failed
cell of the reduced table."""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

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
    assert [r["status"] for r in swept][0] == "scanned" and all(r["fault"] is None for r in swept)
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


COMBINATIONS = SuiteSettings(
    kinds=("speed-push", "double-push", "push-train"),
    steps=4,
    speed_changes=((0.8, 1.2),),
    speed_pushes=(("hip", 2.0),),
    double_pushes=((("torso", -2.0), ("hip", 2.0)),),
    train_pushes=(("hip", 1.0),),
    train_length=2,
)


def test_each_combination_row_is_an_independent_case_in_any_process():
    rows = suite_rows(COMBINATIONS, 10.0)
    assert [r.kind for r in rows] == ["speed-push", "speed-push", "double-push", "push-train"]
    cases = suite_cases([ControllerRef("rhc")], rows) + suite_cases([ControllerRef("hzd")], rows[:1])
    # in a fresh process (spawned: nothing inherited but the arguments), in the given order
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        elsewhere = list(pool.map(run_case, cases, [COMBINATIONS] * len(cases)))
    # here, in the reverse order
    here = [run_case(c, COMBINATIONS) for c in reversed(cases)][::-1]
    assert [_plain(r) for r in here] == [_plain(r) for r in elsewhere]
    speed, after, double, train, hzd = here
    assert speed["pushes_acted"] == after["pushes_acted"] == 1 and double["pushes_acted"] == 2
    assert train["pushes_acted"] == 2
    # the speed change is judged on the command's last speed, the others on walking their steps
    assert speed["nominal_speed_m_per_s"] == 1.2 and double["passed"] == (
        double["status"] == "walking" and double["peak_torque_Nm"] <= COMBINATIONS.torque_limit
    )
    assert speed["passed"] == (
        speed["status"] == "walking"
        and speed["within_torque_limit"]
        and speed["settled"]
        and abs(speed["speed_m_per_s"] / 1.2 - 1.0) <= COMBINATIONS.command_tolerance
    )
    # the HZD takes no speed command: the row counts as neither
    assert hzd["passed"] is None and hzd["status"] == "no speed command"
    table = reduce_cases(here, rows, ["hzd", "rhc"], {"hzd": "hzd", "rhc": "rhc"})
    assert table.counts("hzd")["speed-push"] == (0, 0) and table.cell(rows[0], "hzd").startswith("n/a")
