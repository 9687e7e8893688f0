"""The step extension (lcw.rhc.supervisors.extension): a mid-step decision whose plan does not land is
previewed with the step shortened or lengthened, and the best preview replaces it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw.analysis.disturbances import Push
from lcw.errors import ControllerError
from lcw.rhc import StepExtension


def _default_run(walker, overrides, run):
    """``run(build, z*)`` of the default controller with ``overrides`` from its orbit z*: its outcome, and the
    controller it built last (the one that walked)."""
    from lcw.controllers import controller

    spec = controller("default", walker, overrides=overrides)
    built = []

    def build(w):
        built.append(spec.build(w))
        return built[-1]

    return run(build, spec.orbit(walker).z), built[-1]


def test_a_backward_push_that_leaves_no_landing_plan_lengthens_the_step(walker):
    """An 11 N s backward push on the hip at 0.1 s of step 1 under the default controller. In the 0.7 s left
    the legs cannot reach the step end without throwing the torso back: with every step lasting the orbit's
    0.8 s the best plans miss the orbit by 0.79-0.91 and the walker slips in step 2. With the step extension
    the first decision after the push (at 0.16 s) previews longer steps and takes one that nearly lands (0.4 s
    longer, predicted error 0.011): the walker is back within 1e-3 of the orbit, within 150 N m, and the steps
    after the pushed one last the orbit's 0.8 s again."""
    from lcw.analysis.recovery import run_push

    push = Push("hip", -11.0, step=1, time=0.1)
    runs = {
        name: _default_run(
            walker, overrides, lambda build, z: run_push(walker, build, z, push, steps=8, tol=1e-3)
        )
        for name, overrides in (("fixed", ("extension=none",)), ("extended", ()))
    }
    fixed, _ = runs["fixed"]
    out, ctl = runs["extended"]
    assert not fixed.recovered
    assert out.recovered and out.peak_torque <= 150.0 + 1e-9, (out.status, out.peak_torque)
    assert isinstance(ctl.settings.part("extension"), StepExtension)
    durations = [s.duration for s in out.result.steps]
    assert durations[1] > 0.8 + 0.05
    assert durations[2:] == pytest.approx([0.8] * (len(durations) - 2), abs=0.01)
    pushed = [d for d in ctl.decisions if d.step == 1 and d.t >= durations[0] + 0.1 - 1e-9][0]
    assert (
        pushed.eta > 0.7 + 0.05 and not pushed.failed
    )  # the first decision after the push extended the step


def test_a_downhill_slope_that_tips_the_torso_forward_shortens_the_first_step(walker):
    """The default controller from its orbit onto an unknown 3 deg downhill slope (gravity tilted forward).
    With every step lasting the orbit's 0.8 s the walker falls in step 1 (the torso below the hip at 0.88 s;
    without the lift-off margin, :class:`lcw.rhc.LiftOffRows`, it slips in step 0, and without the tracking's
    contact-feasible torque it slips in step 1). With the shorter step the decision at 0.40 s, whose plan
    misses the orbit by more than the extension's threshold of 0.3, previews the step 0.1 s shorter (predicted
    error 0.011) and takes it; while the model estimate, at its rate of 0.0025 rad per decision, still lags
    the slope (1.1 deg at the end of step 2), steps 1 and 2 are shortened too, and the steps after them last
    the orbit's 0.8 s, within 150 N m (measured 144 N m). The walk settles: the post-impact state changes by
    at most 1e-3 from each step to the next over the last seven of 26 steps (the suite's rule; measured 0.64
    from step 3 to 4, 2.4e-3 from step 9 to 10, 8e-4 from step 18 to 19).
    """
    from lcw.analysis.recovery import post_impact, run_slope

    def walk(steps):
        return lambda build, z: run_slope(build, z, math.radians(3.0), model=walker, steps=steps, tol=1e-3)

    fixed, _ = _default_run(walker, ("extension.shorter=",), walk(2))
    out, ctl = _default_run(walker, (), walk(26))
    assert fixed.status == "fell" and fixed.steps_taken == 1
    assert ctl.settings.part("extension").shorter == (0.1,)
    assert out.status == "walking" and out.steps_taken == 26 and out.peak_torque <= 150.0
    durations = [s.duration for s in out.result.steps]
    assert durations[:3] == pytest.approx([0.7] * 3, abs=0.01)
    assert durations[3:] == pytest.approx([0.8] * 23, abs=0.01)
    shortened = next(d for d in ctl.decisions if d.step == 0 and d.eta < 0.8 - d.t - 0.05)
    assert shortened.t == pytest.approx(0.40) and not shortened.failed and shortened.predicted_error < 0.05
    z = np.array([post_impact(s) for s in out.result.steps])
    change = np.max(np.abs(np.diff(z, axis=0)), axis=1)
    assert np.all(change[-7:] <= 1e-3) and change[3] > 0.1


def test_the_step_extension_previews_shorter_steps_first_while_enough_remains():
    ext = StepExtension(shorter=(0.1, 0.2), min_remaining=0.1)
    assert ext.changes(0.5) == [-0.1, -0.2, 0.1, 0.2, 0.3, 0.4]
    assert ext.changes(0.25) == [-0.1, 0.1, 0.2, 0.3, 0.4]
    assert ext.changes(0.15) == [0.1, 0.2, 0.3, 0.4]
    assert StepExtension(shorter=()).changes(0.5) == [0.1, 0.2, 0.3, 0.4]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"tolerance": 0.0},
        {"tolerance": 0.5},
        {"extra": ()},
        {"extra": (0.1, -0.1)},
        {"extra": (3.0,)},
        {"shorter": (1.0,)},
        {"shorter": (-0.1,)},
        {"shorter": [0.1]},
        {"min_remaining": 0.0},
    ],
)
def test_bad_step_extension_settings_are_rejected(kwargs):
    with pytest.raises(ControllerError, match="StepExtension"):
        StepExtension(**kwargs)
