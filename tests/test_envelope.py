"""lcw.analysis.envelope: the push envelope's rule (every grid impulse up to the figure recovered) on
synthetic recovery functions, the lockstep scan's stops and the runs it makes."""

from __future__ import annotations

import pytest

from lcw.analysis.envelope import envelope_minimum, grid_levels, scan_envelope
from lcw.errors import DisturbanceError


def _counting(recovers):
    calls: list[tuple[int, float]] = []

    def recovered(phase: int, impulse: float) -> bool:
        calls.append((phase, impulse))
        return recovers(phase, impulse)

    return recovered, calls


def test_an_isolated_success_above_a_failure_is_not_a_figure():
    # phase 0 fails at 1.5 N s but recovers 2.0-3.0 again; phase 1 recovers up to 2.5 N s
    holes = {0: {1.5}, 1: set()}
    limits = {0: 3.0, 1: 2.5}
    recovered, calls = _counting(lambda i, p: p <= limits[i] + 1e-12 and p not in holes[i])
    figures = scan_envelope(recovered, 2, 0.5, 10.0)
    assert [f.value for f in figures] == [1.0, 2.5]
    assert [f.failed_at for f in figures] == [1.5, 3.0]
    assert all(f.exact for f in figures)
    # each phase stops at its own first failure: nothing above it is run
    assert max(p for i, p in calls if i == 0) == 1.5 and max(p for i, p in calls if i == 1) == 3.0
    assert len(calls) == len(set(calls)) == figures[0].runs + figures[1].runs
    low = envelope_minimum(figures)
    assert (low.phase, low.value) == (0, 1.0)
    # a bisection between 0.5 and 10 N s would have bracketed the upper success; the grid never skips a level
    assert sorted(p for i, p in calls if i == 0) == [0.5, 1.0, 1.5]


def test_the_lockstep_stops_every_phase_at_the_smallest_first_failure():
    limits = [4.0, 1.5, 6.0, 1.5]
    recovered, calls = _counting(lambda i, p: p <= limits[i] + 1e-12)
    figures = scan_envelope(recovered, 4, 0.5, 10.0, stop_at_minimum=True)
    # the first failure is at 2.0 N s (phases 1 and 3): the others are known to recover at least 2.0
    assert [f.value for f in figures] == [2.0, 1.5, 2.0, 1.5]
    assert [f.exact for f in figures] == [False, True, False, True]
    assert [f.failed_at for f in figures] == [None, 2.0, None, 2.0]
    assert max(p for _, p in calls) == 2.0 and len(calls) == 4 * 4
    assert envelope_minimum(figures).value == min(f.value for f in scan_envelope(recovered, 4, 0.5, 10.0))


def test_the_grid_ends_at_its_largest_impulse_and_a_first_failure_is_zero():
    figures = scan_envelope(lambda i, p: i == 0, 2, 1.0, 3.0)
    assert [(f.value, f.exact, f.failed_at, f.runs) for f in figures] == [
        (3.0, True, None, 3),
        (0.0, True, 1.0, 1),
    ]
    assert grid_levels(0.5, 40.0) == 80 and grid_levels(0.3, 0.9) == 3


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((1, 0.0, 1.0), "resolution"),
        ((1, 1.0, float("inf")), "max_impulse"),
        ((1, 1.0, 0.5), "max_impulse"),
        ((0, 1.0, 2.0), "phases"),
    ],
)
def test_bad_grids_are_rejected_naming_the_field(args, field):
    with pytest.raises(DisturbanceError) as exc:
        scan_envelope(lambda i, p: True, *args)
    assert exc.value.field == field
