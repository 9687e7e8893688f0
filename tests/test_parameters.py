"""lcw.model.parameters: the limits are checked, and a peak torque is judged against its bound up to round-off
only (a saturated torque lands a few 1e-14 N m above the bound in floating point, not 1e-9)."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.errors import ModelError
from lcw.model.parameters import LIMITS, PhysicalLimits, within_torque_limit


def test_a_peak_on_the_bound_up_to_round_off_is_within_it():
    u = LIMITS.u_max
    assert within_torque_limit(150.00000000000003, u) and within_torque_limit(u, u)
    assert not within_torque_limit(u + 1e-9, u) and not within_torque_limit(150.5, u)
    np.testing.assert_array_equal(
        within_torque_limit(np.array([149.0, 150.00000000000006, 151.0]), u), [1, 1, 0]
    )


@pytest.mark.parametrize(("field", "value"), [("u_max", 0.0), ("mu", -0.1), ("u_max", float("nan"))])
def test_limits_are_checked(field, value):
    with pytest.raises(ModelError, match=f"PhysicalLimits.{field}"):
        PhysicalLimits(**{field: value})
