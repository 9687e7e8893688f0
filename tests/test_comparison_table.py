"""lcw.studies.comparison_table: the reduction of the suite's cases into the table, its pass counts, the
README's compact table and the figure's numbers, on a tiny configuration (two push rows and three others,
three controllers) with the cases' results given."""

from __future__ import annotations

import math

import pytest

from lcw.studies.comparison import SuiteSettings, suite_rows
from lcw.studies.comparison_table import reduce_cases

SETTINGS = SuiteSettings(
    kinds=("push", "mass", "noise"),
    push_points=("hip",),
    push_directions=("forward", "backward"),
    push_times=(0.4,),
    torso_masses=(8.0, 12.0),
    noise_levels=((1e-3, 1e-2),),
    seeds=1,
)
ROWS = suite_rows(SETTINGS, 10.0)
NAMES = ["hzd", "rhc", "new"]


def _push(name, key, value):
    return {"controller": name, "row": key, "kind": "push", "value_Ns": value, "passed": None}


def _other(name, key, kind, passed, status="walking", peak=120.0, settled=True, speed_ok=True, speed=0.9):
    return {
        "controller": name,
        "row": key,
        "kind": kind,
        "passed": passed,
        "status": status,
        "steps_taken": 30,
        "peak_torque_Nm": peak,
        "within_torque_limit": peak <= 150.0,
        "settled": settled,
        "speed_ok": speed_ok,
        "speed_m_per_s": speed,
        "message": "",
    }


def _results():
    fwd, back, m8, m12, noise = (r.key for r in ROWS)
    return [
        _push("hzd", fwd, 1.0),
        _push("hzd", back, 27.5),
        _push("rhc", fwd, 2.5),
        _push("rhc", back, 2.0),
        _push("new", fwd, 1.0),
        _push("new", back, 30.0),
        _other("hzd", m8, "mass", False, peak=152.0),
        _other("hzd", m12, "mass", True),
        _other("hzd", noise, "noise", True),
        _other("rhc", m8, "mass", False, status="slipped"),
        _other("rhc", m12, "mass", False, settled=False),
        _other("rhc", noise, "noise", False, status="slipped"),
        _other("new", m8, "mass", False, speed_ok=False, speed=0.6),
        _other("new", m12, "mass", True),
        _other("new", noise, "noise", True),
    ]


def test_rows_of_the_tiny_configuration():
    assert [r.kind for r in ROWS] == ["push", "push", "mass", "mass", "noise"]
    assert ROWS[0].point == "hip" and ROWS[0].direction == 1.0 and ROWS[1].direction == -1.0
    assert ROWS[2].disturbances.plant_torso_mass == 8.0 and ROWS[4].disturbances.noise.sigma_q == 1e-3
    assert len({r.key for r in ROWS}) == len(ROWS)


def test_the_reduction_counts_and_compares_with_the_reference():
    table = reduce_cases(_results(), ROWS, NAMES, {n: n for n in NAMES})
    fwd, back = ROWS[0], ROWS[1]
    # push rows: at least the HZD's impulse passes (equal passes), the HZD's own count as neither
    assert table.passed(fwd, "rhc") and not table.passed(back, "rhc")
    assert table.passed(fwd, "new") and table.passed(back, "new")
    assert table.passed(fwd, "hzd") is None
    assert table.counts("hzd") == {"push": (0, 0), "mass": (1, 2), "noise": (1, 1)}
    assert table.counts("rhc") == {"push": (1, 2), "mass": (0, 2), "noise": (0, 1)}
    assert table.counts("new") == {"push": (2, 2), "mass": (1, 2), "noise": (1, 1)}
    lines = table.summary_lines()
    assert lines[0] == "hzd: 2 of 3 cases passed (pushes: the reference; torso mass 1/2; noise 1/1)"
    assert lines[1] == "rhc: 1 of 5 cases passed (pushes 1/2; torso mass 0/2; noise 0/1)"
    assert lines[2] == "new: 4 of 5 cases passed (pushes 2/2; torso mass 1/2; noise 1/1)"
    # each failure says why
    assert table.cell(ROWS[2], "hzd") == "✗ peak 152 N m"
    assert table.cell(ROWS[2], "rhc") == "✗ slipped in step 30"
    assert table.cell(ROWS[3], "rhc") == "✗ no periodic orbit"
    assert table.cell(ROWS[2], "new") == "✗ speed 0.60 m/s"
    assert table.cell(ROWS[3], "new") == "✓ orbit 0.90 m/s, 120 N m"
    assert table.cell(back, "rhc") == "2.0 ✗" and table.cell(back, "hzd") == "27.5"
    md = table.markdown()
    assert md.count("\n| ") == len(ROWS) and "| push hip backward at 0.4 s | 27.5 | 2.0 ✗ | 30.0 ✓ |" in md
    compact = table.compact_markdown()
    assert (
        "| largest push within the torque limit (N s), hip forward, at 0.4 s | 1.0 | 2.5 | 1.0 |" in compact
    )
    assert "| torso mass: passed | 1 of 2 | 0 of 2 | 1 of 2 |" in compact
    assert "| all cases passed (pushes: at least the HZD's) | 2 of 3 | 1 of 5 | 4 of 5 |" in compact
    pushes, values, others, verdicts = table.figure_data()
    assert pushes == ["hip fwd 0.4 s", "hip back 0.4 s"] and values["rhc"] == [2.5, 2.0]
    assert others == ["torso 8 kg", "torso 12 kg", "noise 0.001 #0"] and verdicts["new"] == [
        False,
        True,
        True,
    ]


def test_cases_reduce_alike_in_any_order_and_missing_ones_show():
    results = _results()
    a = reduce_cases(results, ROWS, NAMES, {n: n for n in NAMES})
    b = reduce_cases(results[::-1], ROWS, NAMES, {n: n for n in NAMES})
    assert a.as_dict() == b.as_dict()
    # without the reference, push rows count as neither; a case not run shows as "-"
    c = reduce_cases(results[2:], ROWS, NAMES[1:], {n: n for n in NAMES}, reference="hzd")
    assert c.reference is None and c.counts("rhc")["push"] == (0, 0)
    d = reduce_cases([r for r in results if r["row"] != ROWS[4].key], ROWS, NAMES, {n: n for n in NAMES})
    assert d.cell(ROWS[4], "new") == "-" and d.counts("new")["noise"] == (0, 0)
    e = reduce_cases(
        [r for r in results if (r["row"], r["controller"]) != (ROWS[0].key, "new")],
        ROWS,
        NAMES,
        {n: n for n in NAMES},
    )
    assert math.isnan(e.figure_data()[1]["new"][0]) and e.passed(ROWS[0], "new") is None


@pytest.mark.parametrize("bad", [{"kinds": ("pushes",)}, {"steps": 1}, {"push_times": (0.9,)}, {"seeds": 0}])
def test_bad_settings_are_rejected(bad):
    from lcw.errors import DisturbanceError

    with pytest.raises(DisturbanceError, match=next(iter(bad))):
        SuiteSettings(**bad)
