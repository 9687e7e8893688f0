"""lcw.studies.comparison_table: the reduction of the suite's cases into the table, its pass counts, the
README's compact table and the figure's numbers, on a tiny configuration (two push rows of two phases, the
persistent, noise and combination rows, three controllers) with the cases' results given."""

from __future__ import annotations

import pytest

from lcw.studies.comparison import SuiteSettings, suite_rows
from lcw.studies.comparison_table import phase_verdicts, reduce_cases

SETTINGS = SuiteSettings(
    kinds=("push", "mass", "noise", "speed-push", "double-push", "push-train"),
    push_points=("hip",),
    push_directions=("forward", "backward"),
    push_times=(0.2, 0.6),
    torso_masses=(8.0, 12.0),
    noise_levels=((1e-3, 1e-2),),
    seeds=1,
    speed_changes=((0.8, 1.2),),
    speed_pushes=(("hip", 5.0),),
    double_pushes=((("torso", -12.0), ("hip", 15.0)),),
    train_pushes=(("hip", 8.0),),
)
ROWS = suite_rows(SETTINGS, 10.0)
NAMES = ["hzd", "rhc", "new"]


def _push(name, key, values, exact=(True, True), unlimited=None, failure="slipped in step 2"):
    phases = []
    for i, v in enumerate(values):
        p = {"time_s": SETTINGS.push_times[i], "value_Ns": v, "exact": exact[i], "failure": failure}
        p["failed_at_Ns"] = v + 0.5 if exact[i] else None
        if unlimited is not None:
            p.update(unlimited_Ns=unlimited[i], unlimited_exact=True, unlimited_failure="")
        phases.append(p)
    low = min(range(len(values)), key=lambda i: values[i])
    out = {"controller": name, "row": key, "kind": "push", "value_Ns": values[low], "phase": low}
    if unlimited is not None:
        top = min(range(len(values)), key=lambda i: unlimited[i])
        out.update(unlimited_value_Ns=unlimited[top], unlimited_phase=top)
    return {**out, "phases": phases, "nominal_times_s": list(SETTINGS.push_times), "passed": None}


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
    fwd, back, m8, m12, noise, speed, speed_after, double, train = (r.key for r in ROWS)
    return [
        _push("hzd", fwd, [1.0, 0.5]),
        _push("hzd", back, [27.5, 1.0]),
        _push("rhc", fwd, [2.5, 3.0]),
        _push("rhc", back, [30.0, 0.5]),  # above the HZD's least, but below it at 0.6 s
        _push("new", fwd, [1.0, 0.5]),  # equal at every phase passes
        _push("new", back, [30.0, 1.0]),
        _other("hzd", m8, "mass", False, peak=152.0),
        _other("hzd", m12, "mass", True),
        _other("hzd", noise, "noise", True),
        {**_other("hzd", speed, "speed-push", None, status="no speed command")},
        {**_other("hzd", speed_after, "speed-push", None, status="no speed command")},
        _other("hzd", double, "double-push", False, status="slipped"),
        _other("hzd", train, "push-train", True),
        _other("rhc", m8, "mass", False, status="slipped"),
        _other("rhc", m12, "mass", False, settled=False),
        _other("rhc", noise, "noise", False, status="slipped"),
        _other("rhc", speed, "speed-push", False, speed=1.0, speed_ok=False),
        _other("rhc", speed_after, "speed-push", True, speed=1.2),
        _other("rhc", double, "double-push", False, status="lifted_off"),
        _other("rhc", train, "push-train", False, peak=160.0),
        _other("new", m8, "mass", False, speed_ok=False, speed=0.6),
        _other("new", m12, "mass", True),
        _other("new", noise, "noise", True),
        _other("new", speed, "speed-push", True, speed=1.2),
        _other("new", speed_after, "speed-push", True, speed=1.2),
        _other("new", double, "double-push", True),
        _other("new", train, "push-train", True),
    ]


def test_rows_of_the_tiny_configuration():
    kinds = [r.kind for r in ROWS]
    assert kinds == ["push", "push", "mass", "mass", "noise", "speed-push", "speed-push", "double-push"] + [
        "push-train"
    ]
    assert ROWS[0].point == "hip" and ROWS[0].direction == 1.0 and ROWS[1].direction == -1.0
    assert ROWS[2].disturbances.plant_torso_mass == 8.0 and ROWS[4].disturbances.noise.sigma_q == 1e-3
    assert len({r.key for r in ROWS}) == len(ROWS)


def test_the_reduction_compares_the_envelopes_phase_by_phase():
    table = reduce_cases(_results(), ROWS, NAMES, {n: n for n in NAMES})
    fwd, back = ROWS[0], ROWS[1]
    # at no phase below the HZD's: equal passes; a larger minimum does not save a phase below the HZD's
    assert table.passed(fwd, "rhc") and table.passed(fwd, "new") and table.passed(back, "new")
    assert table.passed(back, "rhc") is False
    assert table.below_reference(back, "rhc") == ["0.6 s: 0.5 < 1.0 N s (1.0 N s: slipped in step 2)"]
    assert table.passed(fwd, "hzd") is None
    assert table.cell(back, "rhc") == "0.5 at 0.6 s ✗" and table.cell(back, "hzd") == "1.0 at 0.6 s"
    assert table.counts("hzd") == {
        "push": (0, 0),
        "mass": (1, 2),
        "noise": (1, 1),
        "speed-push": (0, 0),
        "double-push": (0, 1),
        "push-train": (1, 1),
    }
    assert table.counts("rhc")["push"] == (1, 2) and table.counts("rhc")["speed-push"] == (1, 2)
    assert sum(p for p, _ in table.counts("new").values()) == 8
    lines = table.summary_lines()
    assert lines[0].startswith("hzd: 3 of 5 cases passed (pushes: the reference; torso mass 1/2;")
    assert "push in a speed change 0/0" in lines[0]
    assert lines[1].startswith("rhc: 2 of 9 cases passed (pushes 1/2;")
    # each failure says why
    assert table.cell(ROWS[2], "hzd") == "✗ peak 152 N m"
    assert table.cell(ROWS[5], "hzd") == "n/a (no speed command)"
    assert table.cell(ROWS[5], "rhc") == "✗ speed 1.00 m/s"
    assert table.cell(ROWS[6], "rhc") == "✓ orbit 1.20 m/s, 120 N m"
    assert table.cell(ROWS[7], "rhc") == "✗ lifted_off in step 30"
    assert table.cell(ROWS[8], "rhc") == "✗ peak 160 N m"
    failures = table.failures("rhc")
    assert failures[0] == (
        "push hip backward: below the reference at 0.6 s: 0.5 < 1.0 N s (1.0 N s: slipped in step 2)"
    )
    assert len(failures) == 1 + 3 + 1 + 2 and table.failures("new") == [
        "plant torso mass 8 kg: ✗ speed 0.60 m/s"
    ]
    md = table.markdown()
    assert md.count("\n| ") == len(ROWS) and "| push hip backward | 1.0 at 0.6 s | 0.5 at 0.6 s ✗ |" in md
    envelopes = table.envelope_markdown()
    assert "| push hip backward | rhc | 30.0 | 0.5 |" in envelopes
    compact = table.compact_markdown()
    assert (
        "| push hip forward: least over the phases (N s) | 0.5 at 0.6 s | 2.5 at 0.2 s | 0.5 at 0.6 s |"
        in (compact)
    )
    assert "| torso mass: passed | 1 of 2 | 0 of 2 | 1 of 2 |" in compact
    assert "| push in a speed change: passed | - | 1 of 2 | 2 of 2 |" in compact
    assert "| all cases passed (pushes: at no phase below the HZD's) | 3 of 5 | 2 of 9 | 8 of 9 |" in compact
    envelopes, others, verdicts = table.figure_data()
    assert envelopes["push hip backward"]["rhc"] == ([0.2, 0.6], [30.0, 0.5], [True, True])
    assert len(others) == len(ROWS) - 2 and verdicts["new"][:3] == [False, True, True]
    assert verdicts["hzd"][3] is None


def test_lower_bounds_and_the_envelopes_at_any_torque():
    ref = _push("hzd", "k", [2.0, 4.0], unlimited=[9.0, 4.0])
    # a lower bound at or above the reference's figure passes, below it leaves the phase open
    assert phase_verdicts(_push("a", "k", [2.0, 3.0], exact=(True, False)), ref) == [True, None]
    assert phase_verdicts(_push("a", "k", [1.5, 5.0], exact=(True, False)), ref) == [False, True]
    # against a reference's lower bound nothing above it is decided
    assert phase_verdicts(ref, _push("b", "k", [2.0, 4.0], exact=(False, True))) == [None, True]
    # at any torque: compared too when both have it
    mine = _push("a", "k", [2.0, 4.0], unlimited=[5.0, 4.0])
    assert phase_verdicts(mine, ref) == [True, True] and phase_verdicts(mine, ref, "unlimited_") == [
        False,
        True,
    ]
    row = ROWS[0]
    table = reduce_cases(
        [{**ref, "row": row.key}, {**mine, "row": row.key}], [row], ["hzd", "a"], {"hzd": "hzd", "a": "a"}
    )
    assert table.passed(row, "a") is False and table.below_reference(row, "a") == [
        "0.2 s at any torque: 5.0 < 9.0 N s"
    ]
    assert table.cell(row, "a") == "2.0 at 0.2 s (4.0 at 0.6 s) ✗"
    # other phases give no verdict
    other = {**mine, "nominal_times_s": [0.1, 0.6]}
    assert (
        phase_verdicts(other, ref) == []
        and reduce_cases(
            [{**ref, "row": row.key}, {**other, "row": row.key}],
            [row],
            ["hzd", "a"],
            {"hzd": "hzd", "a": "a"},
        ).passed(row, "a")
        is None
    )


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
    assert "new" not in e.figure_data()[0]["push hip forward"] and e.passed(ROWS[0], "new") is None


@pytest.mark.parametrize(
    "bad",
    [
        {"kinds": ("pushes",)},
        {"steps": 1},
        {"push_times": (0.9,)},
        {"push_times": ()},
        {"seeds": 0},
        {"max_push": 0.25},
        {"push_scan": "bisection"},
        {"slopes_deg": (12.0,)},
        {"speed_change_step": 0},
        {"speed_pushes": (("knee", 1.0),)},
        {"train_length": 0},
        {"double_pushes": ((("hip", 1.0),),)},
        {"ground_step": 0},
        {"ground_positions": (1.5,)},
        {"step_downs": (0.3,)},
        {"step_ups": (0.0,)},
    ],
)
def test_bad_settings_are_rejected(bad):
    from lcw.errors import DisturbanceError

    with pytest.raises(DisturbanceError) as exc:
        SuiteSettings(**bad)
    assert exc.value.field == next(iter(bad))


def test_the_largest_step_walked_at_every_position_has_every_smaller_one_walked():
    s = SuiteSettings(kinds=("step-down",), step_downs=(0.01, 0.02, 0.03), ground_positions=(0.1, 0.5))
    rows = suite_rows(s, 10.0)
    # "a": walks everything up to 2 cm, and 3 cm only at 0.5 m; "b": walks 2 cm but not 1 cm at 0.1 m;
    # "c": nothing
    walked = {
        "a": {(0.01, 0.1), (0.01, 0.5), (0.02, 0.1), (0.02, 0.5), (0.03, 0.5)},
        "b": {(0.01, 0.5), (0.02, 0.1), (0.02, 0.5), (0.03, 0.1), (0.03, 0.5)},
        "c": set(),
    }
    results = [
        {"controller": n, "row": r.key, "kind": r.kind, "passed": (-r.edge[2], r.edge[1]) in ok}
        for n, ok in walked.items()
        for r in rows
    ]
    table = reduce_cases(results, rows, list(walked), {n: n for n in walked}, reference=None)
    assert [table.largest_step("step-down", n) for n in walked] == ["2 cm", "none", "none"]
    assert table.counts("a")["step-down"] == (5, 6)
    assert (
        "| a step down: the largest walked at every position | 2 cm | none | none |"
        in table.compact_markdown()
    )
