"""lcw.experiments.grids: the basin sweep's result, put back together from its table's rows, is the basin
that lcw.analysis.basin_scan walks in one loop."""

from __future__ import annotations

import numpy as np

from lcw.analysis import basin_scan, torso_section_error
from lcw.experiments.campaign import Sweep, SweepOptions
from lcw.experiments.cases import ControllerRef, shared_walker
from lcw.experiments.grids import torso_basin


def test_basin_sweep_is_the_basin_scan(hzd_spec, tmp_path):
    offsets, rates = [0.0, 0.04], [-0.3, 0.2]
    centre = hzd_spec.z_guess
    with Sweep(SweepOptions(table=tmp_path / "basin.parquet", progress=False)) as sweep:
        swept, rows = torso_basin(sweep, ControllerRef("hzd"), centre, offsets, rates, steps=3, tol=1e-2)
    walker = shared_walker()
    plain = basin_scan(walker, hzd_spec.factory(walker), centre, offsets, rates, steps=3, tol=1e-2,
                       error=torso_section_error, settled_tol=None, torque_limit=swept.torque_limit)  # fmt: skip
    assert swept.as_dict() == plain.as_dict()
    for a, b in zip(np.ravel(swept.cells), np.ravel(plain.cells), strict=True):
        assert a.errors == b.errors and a.status == b.status and a.peak_torque == b.peak_torque
    assert [(r["offset"], r["rate"]) for r in rows] == [(o, r) for o in offsets for r in rates]
    assert {r["kind"] for r in rows} == {"basin"} and all(r["controller"] == "hzd" for r in rows)
