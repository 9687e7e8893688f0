"""lcw.sweeps.campaign: the same sweep in this process and on 2 local worker processes (lcw.sweeps.local)
gives the same rows; a case that raises or runs past its limit gets a fault row and the sweep goes on, and so
does one whose worker process dies; resume skips the rows already in the table."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import ClassVar

import pytest

from lcw.controllers import ControllerRef
from lcw.errors import SweepError
from lcw.studies.grids import BasinCase, basin_cases
from lcw.sweeps import FAULTS, CaseFields, Sweep, SweepOptions, read_rows, summary

HZD = ControllerRef("hzd")


@pytest.fixture(scope="module")
def centre(hzd_spec):
    """The HZD's guess of its orbit (a centre for 1-step cells; the orbit itself is not needed here)."""
    return tuple(hzd_spec.z_guess)


def _cases(centre):
    """Four 1-step cells, one that raises in its setup (an unknown setting), one that raises in its run (a
    start that is not finite), one that walks far longer than the limit."""
    return [
        *basin_cases(HZD, centre, [0.0, 0.02], [-0.1, 0.1], steps=1, tol=1e-2),
        BasinCase(ControllerRef("hzd", overrides=("wings=1",)), centre, 0.0, 0.0, steps=1),
        BasinCase(HZD, centre, math.inf, 0.0, steps=1),
        BasinCase(HZD, centre, 0.0, 0.0, steps=100_000),
    ]


def _without_wall_times(rows):
    return json.dumps([{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows], sort_keys=True)


def test_two_workers_give_the_rows_of_one(centre, tmp_path):
    cases = _cases(centre)
    rows = {}
    for workers in (1, 2):
        options = SweepOptions(
            workers=workers, timeout=1.5, table=tmp_path / f"w{workers}.parquet", progress=False
        )
        with Sweep(options) as sweep:
            assert (sweep.local is None) == (workers == 1) and sweep.threads == workers
            rows[workers] = sweep.run(cases)
            if workers == 2:  # two worker processes ran the cases, each still there for the next run
                assert len({p.process.pid for p in sweep.local.processes}) == 2
        assert _without_wall_times(read_rows(options.table)) == _without_wall_times(rows[workers])
    assert _without_wall_times(rows[1]) == _without_wall_times(rows[2])
    got = rows[1]
    assert [r["status"] for r in got[:4]] == ["walking"] * 4
    assert all(r["fault"] is None and r["steps_taken"] == 1 for r in got[:4])
    bad_setting, bad_start, too_long = got[4:]
    assert bad_setting["status"] == "error" and "ControllerError" in bad_setting["fault"]
    assert "wings" in bad_setting["fault"]
    assert bad_start["status"] == "error" and "initial state must be two finite" in bad_start["fault"]
    assert (
        too_long["status"] == "timeout" and "its run took longer than the limit of 1.5 s" in too_long["fault"]
    )
    assert too_long["steps_taken"] is None
    assert summary(got) == "7 cases: 4 with a result, 2 error, 1 timeout"
    assert {r["revision"] for r in got} == {got[0]["revision"]} and got[0]["revision"].startswith("0.")


def test_resume_runs_only_the_missing_cases(centre, tmp_path):
    table = tmp_path / "basin.parquet"
    first = basin_cases(HZD, centre, [0.0], [-0.1, 0.1], steps=1, tol=1e-2)
    with Sweep(SweepOptions(table=table, progress=False)) as sweep:
        before = sweep.run(first)
    # a row lost with its worker is run again on resume; the others are kept as they are
    rows = read_rows(table)
    rows[1]["status"] = "lost"
    from lcw.sweeps import write_rows

    write_rows(table, rows)
    more = first + basin_cases(HZD, centre, [0.02], [0.1], steps=1, tol=1e-2)
    with Sweep(SweepOptions(table=table, resume=True, progress=False)) as sweep:
        after = sweep.run(more)
        assert sweep.resumed == 1
    assert after[0] == before[0]  # the same row, wall time included: not run again
    assert after[1]["status"] == "walking" and after[1]["wall_time_s"] != before[1]["wall_time_s"]
    assert len(read_rows(table)) == 3 and not any(r["status"] in FAULTS for r in after)


def test_options_are_checked(tmp_path):
    for kwargs, message in [
        ({"workers": 0}, "workers must be an integer >= 1"),
        ({"scheduler": "localhost"}, "tcp://HOST:8786"),
        ({"timeout": 0.0}, "timeout must be > 0 s"),
        ({"resume": True}, "resume needs a table"),
        ({"table": tmp_path / "rows.csv"}, "ends in .parquet"),
    ]:
        with pytest.raises(SweepError, match=message):
            SweepOptions(**kwargs)
    (tmp_path / "x.parquet").write_text("not a table")
    with pytest.raises(SweepError, match="cannot read the sweep table"):
        Sweep(SweepOptions(table=tmp_path / "x.parquet", resume=True))


@dataclasses.dataclass(frozen=True)
class _KillsItsWorker(CaseFields):
    """A case whose run ends its process at once (as a crash or an out-of-memory kill would)."""

    kind: ClassVar[str] = "kills_its_worker"
    label: str = "dies"

    def prepare(self) -> None:
        pass

    def run(self) -> dict:
        os._exit(3)


def test_a_case_that_kills_its_worker_is_lost_and_the_sweep_goes_on(centre):
    # On 2 local workers: the dying case is run again once (retries=1) on a new process, dies again and gets
    # a "lost" row; every other case has its result.
    cases = [*basin_cases(HZD, centre, [0.0, 0.02], [-0.1, 0.1], steps=1, tol=1e-2), _KillsItsWorker()]
    with Sweep(SweepOptions(workers=2, retries=1, chunk=1, progress=False)) as sweep:
        rows = sweep.run(cases)
        more = sweep.run(basin_cases(HZD, centre, [0.01], [0.0, 0.05], steps=1, tol=1e-2))  # on those left
    assert [r["status"] for r in rows] == ["walking"] * 4 + ["lost"]
    assert "worker process died (exit code 3) 2 times" in rows[-1]["fault"]
    assert summary(rows) == "5 cases: 4 with a result, 1 lost"
    assert [r["status"] for r in more] == ["walking"] * 2
