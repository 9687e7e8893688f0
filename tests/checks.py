"""Shared checks of the tests: two simulations are the same run; a walk stays on the designed orbit; a script
rejects bad options with a usage error."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import lcw


def assert_same_run(
    a: lcw.SimulationResult,
    b: lcw.SimulationResult,
    *,
    state_tol: float,
    effort_tol: float,
    sample_tol: float | None = None,
    time_tol: float | None = None,
    same_message: bool = False,
) -> None:
    """Same status and steps; per step the same duration and pre/post-impact states (``state_tol``, s, rad,
    rad/s), impulse, peak torque and least normal force (``effort_tol``, N s, N m, N); the same sample grid
    (times to ``time_tol``, default ``state_tol``), samples of q, dq (``sample_tol``, default ``state_tol``)
    and of u, F (``effort_tol``). ``same_message``: the status messages are equal too."""
    sample_tol = state_tol if sample_tol is None else sample_tol
    time_tol = state_tol if time_tol is None else time_tol
    assert a.status == b.status and len(a.steps) == len(b.steps)
    if same_message:
        assert a.message == b.message
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sa.duration == pytest.approx(sb.duration, abs=state_tol)
        for name in ("q_pre", "dq_pre", "q_post", "dq_post"):
            np.testing.assert_allclose(
                getattr(sa, name), getattr(sb, name), rtol=0, atol=state_tol, err_msg=name
            )
        np.testing.assert_allclose(sa.impulse, sb.impulse, rtol=0, atol=effort_tol)
        np.testing.assert_allclose(sa.max_abs_torque, sb.max_abs_torque, rtol=0, atol=effort_tol)
        assert sa.min_normal_force == pytest.approx(sb.min_normal_force, abs=effort_tol)
    ta, tb = a.trajectory, b.trajectory
    assert ta.t.shape == tb.t.shape and np.array_equal(ta.step, tb.step)
    np.testing.assert_allclose(ta.t, tb.t, rtol=0, atol=time_tol)
    np.testing.assert_allclose(ta.q, tb.q, rtol=0, atol=sample_tol)
    np.testing.assert_allclose(ta.dq, tb.dq, rtol=0, atol=sample_tol)
    np.testing.assert_allclose(ta.u, tb.u, rtol=0, atol=effort_tol)
    np.testing.assert_allclose(ta.force, tb.force, rtol=0, atol=effort_tol)


def assert_torso_on_target(result: lcw.SimulationResult, torso_post: np.ndarray, tol: float = 1e-8) -> None:
    """Every step of ``result`` ends with the post-impact torso at ``torso_post`` = S1^f (rad, rad/s) to
    ``tol``."""
    for s in result.steps:
        assert abs(s.q_post[2] - torso_post[0]) <= tol and abs(s.dq_post[2] - torso_post[1]) <= tol


def load_script(name: str) -> ModuleType:
    """The script ``scripts/<name>`` as a module (its ``main(argv)`` can run in the test's process)."""
    path = Path(__file__).resolve().parents[1] / "scripts" / name
    spec = importlib.util.spec_from_file_location(Path(name).stem + "_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_usage_error(main: Callable[[list[str]], int], argv: list[str], message: str, capsys) -> None:
    """``main(argv)`` exits with status 2 and a message on stderr containing ``message``, no traceback."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def torso_errors(gait, result: lcw.SimulationResult) -> list[float]:
    """Each step's post-impact torso error against the gait's S1^f (the larger of rad and rad/s)."""
    return [
        max(abs(s.q_post[2] - gait.torso_post[0]), abs(s.dq_post[2] - gait.torso_post[1]))
        for s in result.steps
    ]


def assert_physical(result: lcw.SimulationResult, u_max: float = 150.0, mu: float = 0.8) -> None:
    """Every step of ``result`` physical: pressed on the ground within the friction cone, an impulse pushing
    up within it, the trailing foot lifting off, |u| <= u_max."""
    for s in result.steps:
        assert s.min_normal_force > 0.0
        assert s.max_friction_ratio <= mu
        assert s.impulse[1] > 0 and s.impulse_friction_ratio <= mu
        assert s.trailing_foot_velocity[1] > 0.0
        assert np.all(s.max_abs_torque <= u_max)


def hip_push(
    walker, gait, ctl, impulse: float, time: float, steps: int = 3, **options
) -> lcw.SimulationResult:
    """``ctl`` from the gait's post-impact state, pushed on the hip by ``impulse`` N s at ``time`` s of step
    0 (``options``: more simulation options)."""
    from lcw.analysis.disturbances import Push
    from lcw.sim import SimulationOptions

    opts = SimulationOptions(jumps=(Push("hip", impulse, step=0, time=time).jump(walker),), **options)
    return lcw.simulate(walker, ctl, gait.q_plus, gait.dq_plus, steps, opts)
