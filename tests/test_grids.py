"""lcw.studies.grids: the basin sweep's result, put back together from its table's rows, is the basin
that lcw.analysis.basin_scan walks in one loop."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from lcw.analysis import basin_scan, torso_section_error
from lcw.controllers import ControllerRef, shared_walker
from lcw.studies.grids import torso_basin
from lcw.sweeps import Sweep, SweepOptions, read_rows


def test_basin_sweep_is_the_basin_scan(hzd_spec, tmp_path):
    offsets, rates = [0.0, 0.04], [-0.3, 0.2]
    centre = hzd_spec.z_guess
    with Sweep(SweepOptions(table=tmp_path / "basin.parquet", progress=False)) as sweep:
        swept, rows = torso_basin(sweep, ControllerRef("hzd"), centre, offsets, rates, steps=3, tol=1e-2)
    walker = shared_walker()
    plain = basin_scan(
        walker,
        hzd_spec.factory(walker),
        centre,
        offsets,
        rates,
        steps=3,
        tol=1e-2,
        error=torso_section_error,
        settled_tol=None,
        torque_limit=swept.torque_limit,
    )
    assert swept.as_dict() == plain.as_dict()
    for a, b in zip(np.ravel(swept.cells), np.ravel(plain.cells), strict=True):
        assert a.errors == b.errors and a.status == b.status and a.peak_torque == b.peak_torque
    assert [(r["offset"], r["rate"]) for r in rows] == [(o, r) for o in offsets for r in rates]
    assert {r["kind"] for r in rows} == {"basin"} and all(r["controller"] == "hzd" for r in rows)


def test_basin_script_writes_its_table_and_resumes_from_it(tmp_path, capsys):
    path = Path(__file__).resolve().parents[1] / "scripts" / "basin.py"
    spec = importlib.util.spec_from_file_location("basin_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    table = tmp_path / "b.parquet"
    argv = [
        "--controller",
        "hzd",
        "--offsets",
        "0",
        "--rates",
        "-0.1",
        "0.1",
        "--steps",
        "2",
        "--check-from",
        "0",
        "--table",
        str(table),
    ]
    codes = [module.main([*argv, "--json", str(tmp_path / "first.json")])]
    first = capsys.readouterr().out
    rows = read_rows(table)
    assert [(r["offset"], r["rate"], r["steps_taken"]) for r in rows] == [(0.0, -0.1, 2), (0.0, 0.1, 2)]
    assert "2 cases: 2 with a result; table" in first and "resumed" not in first
    codes.append(module.main([*argv, "--resume", "--json", str(tmp_path / "again.json")]))
    assert "(2 resumed)" in capsys.readouterr().out and read_rows(table) == rows
    assert codes[0] == codes[1]
    assert (tmp_path / "first.json").read_text() == (tmp_path / "again.json").read_text()
