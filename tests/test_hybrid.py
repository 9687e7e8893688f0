"""lcw.sim.hybrid: the switching surfaces a controller may declare (the stance-angle surface of the 2001 HZD
controller) and the simulator's check that a step ends with the swing foot on the ground."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw.baselines.hzd import HZDController
from lcw.errors import ControllerError
from lcw.sim import FootContact, SimulationOptions, StanceAngle, simulate, swing_foot_height

THETA = math.pi / 8


def _mirror(q1: float, y2: float = 0.0) -> np.ndarray:
    """A configuration with the swing leg y2 (rad) off the stance leg's mirror image, torso upright."""
    return np.array([q1, -q1 + y2, 0.0])


def test_swing_foot_height_is_the_geometry(walker, rng):
    for _ in range(5):
        q = rng.uniform(-0.5, 0.5, 3)
        hip = walker.hip_position(q)
        # the swing foot hangs a leg length r below the hip along the swing leg's angle q2
        expected = hip[1] - walker.params.r * math.cos(q[1])
        assert swing_foot_height(q, walker.params.r) == pytest.approx(expected, abs=1e-12)
        np.testing.assert_allclose(walker.swing_foot_position(q)[1], expected, atol=1e-12)


def test_stance_angle_surface_has_the_three_ways_to_end_a_step():
    g, r = StanceAngle(THETA, tolerance=1e-3), 1.0
    # on the zero dynamics (the foot at the ground's level): negative until q1 = theta, zero there, then
    # positive, so the step ends at q1 = theta
    assert g.value(_mirror(0.1), r) < 0.0
    assert g.value(_mirror(THETA), r) == pytest.approx(0.0, abs=1e-15)
    assert g.value(_mirror(THETA + 1e-6), r) > 0.0
    # past theta with the foot 2 mm up: not yet; within 1 mm (0.8 mm): the late touchdown
    y_up = -2e-3 / math.sin(THETA + 0.01)  # q1 + q2 that lifts the foot ~2 mm at q1 = theta + 0.01
    assert swing_foot_height(_mirror(THETA + 0.01, y_up), r) == pytest.approx(2e-3, rel=1e-2)
    assert g.value(_mirror(THETA + 0.01, y_up), r) < 0.0
    assert g.value(_mirror(THETA + 0.01, 0.4 * y_up), r) > 0.0
    # before theta with the foot 2 mm below the ground's level: the early touchdown
    assert g.value(_mirror(0.2, 2e-3 / math.sin(0.2)), r) > 0.0
    assert g.value(_mirror(0.2, 0.5e-3 / math.sin(0.2)), r) < 0.0
    # the default guard is the swing foot's crossing of the ground, q1 + q2
    assert FootContact().value(_mirror(0.2, 0.01), r) == pytest.approx(0.01)
    for bad in ({"angle": 0.0}, {"angle": THETA, "tolerance": 0.0}, {"angle": math.nan}):
        with pytest.raises(ControllerError, match="StanceAngle"):
            StanceAngle(**{"angle": THETA, **bad})


class StanceAngleOnly(HZDController):
    """The HZD law with a surface q1 = 0.2 rad that ignores the foot (and has no compiled form)."""

    class Surface:
        tolerance = 1e-6

        def value(self, q, r):
            return q[0] - 0.2

        def kernel_args(self):
            return None

    @property
    def guard(self):
        return self.Surface()


def test_a_step_never_ends_with_the_foot_off_the_ground(walker):
    # The swing leg 0.05 rad short of its mirror image (the foot ~1 cm up at q1 = 0.2): a surface that ends
    # the step there anyway is stopped by the simulator, on the SciPy path (the surface has no compiled form).
    q, dq = _mirror(-0.1, -0.05), np.array([1.5, -1.5, 0.0])
    q[2] = math.pi / 6
    res = simulate(walker, StanceAngleOnly(walker), q, dq, 1, SimulationOptions(check_contact=False))
    assert res.status == "off_ground", res.message
    assert "swing foot" in res.message and res.stats["compiled_segments"] == 0
    assert not res.steps and res.trajectory.q[-1, 0] == pytest.approx(0.2, abs=1e-9)
