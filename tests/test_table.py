"""lcw.sweeps.table: rows of several kinds go to one Parquet table and come back as they were (NaN,
null, lists, text); the key of a case is its kind and parameters."""

from __future__ import annotations

import math

import pytest

from lcw.errors import SweepError
from lcw.sweeps import read_rows, write_rows
from lcw.sweeps.table import case_key, check_path, normalize, revision


def test_rows_come_back_as_written(tmp_path):
    rows = [
        {
            "kind": "a",
            "case_key": "k1",
            "x": 0.1,
            "errors": [0.5, math.nan],
            "status": "walking",
            "fault": None,
        },
        {
            "kind": "b",
            "case_key": "k2",
            "y": 3,
            "note": "slipped at t = 0.4 s",
            "status": "error",
            "fault": "boom",
        },
    ]
    path = tmp_path / "t.parquet"
    write_rows(path, rows)
    back = read_rows(path)
    assert [list(r) for r in back] == [
        ["kind", "case_key", "x", "errors", "y", "note", "status", "fault"]
    ] * 2
    assert back[0]["x"] == 0.1 and back[0]["errors"][0] == 0.5 and math.isnan(back[0]["errors"][1])
    assert back[0]["y"] is None and back[1]["x"] is None and back[1]["y"] == 3 and back[1]["fault"] == "boom"
    assert normalize(rows)[1] == back[1]
    assert not (tmp_path / "t.parquet.partial").exists()


def test_keys_and_checks(tmp_path):
    assert case_key("basin", {"b": 1.0, "a": [0.1, 2]}) == '{"a":[0.1,2],"b":1.0,"kind":"basin"}'
    assert case_key("basin", {"a": [0.1, 2], "b": 1.0}) == case_key("basin", {"b": 1.0, "a": [0.1, 2]})
    assert revision().startswith("0.")
    with pytest.raises(SweepError, match="ends in .parquet"):
        check_path(tmp_path / "t.csv")
    with pytest.raises(SweepError, match="mixes values of types"):
        normalize([{"case_key": "1", "v": "text"}, {"case_key": "2", "v": 2.0}])
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"kind": ["a"]}), tmp_path / "other.parquet")
    with pytest.raises(SweepError, match="not a sweep table"):
        read_rows(tmp_path / "other.parquet")
