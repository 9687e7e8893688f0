"""The figures: valid PNGs of sensible size, labelled with units, the limits drawn where the run's numbers
put them, impacts at the impact times of the step records, and bad input rejected with a clear error.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

import lcw
from lcw import visualization as viz
from lcw.visualization import figures

FIELDS = ("t", "q", "dq", "u", "force", "step", "stance_foot_x")


def pd_walk(walker: lcw.Walker, steps: int = 3) -> lcw.SimulationResult:
    """A few physical steps: swing leg driven to q2 = -0.45 rad, torso held at 0.1 rad (PD)."""

    def u(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        u2 = -40.0 * (q[1] + 0.45) - 10.0 * dq[1]
        torso = -300.0 * (q[2] - 0.1) - 40.0 * dq[2]
        return np.array([-u2 - torso, u2])

    result = lcw.simulate(walker, lcw.FunctionController(u), [-0.35, 0.35, 0.1], [1.5, -1.0, 0.0], steps)
    assert result.ok, result.message
    return result


def rows(tr: lcw.Trajectory, mask: np.ndarray) -> lcw.Trajectory:
    return lcw.Trajectory(*(np.asarray(getattr(tr, n))[mask] for n in FIELDS))


@pytest.fixture(scope="module")
def run(walker):
    return pd_walk(walker)


@pytest.fixture(scope="module")
def cycle(run):
    """Stand-in for the designed cycle: the last step of the run."""
    return rows(run.trajectory, run.trajectory.step == len(run.steps) - 1)


def impact_times(run) -> np.ndarray:
    return np.array([s.t_start + s.duration for s in run.steps])


def vertical_lines(ax) -> list[float]:
    return [ln.get_xdata()[0] for ln in ax.get_lines() if len(set(np.ravel(ln.get_xdata()))) == 1]


def horizontal_levels(ax) -> set[float]:
    return {float(ln.get_ydata()[0]) for ln in ax.get_lines() if len(set(np.ravel(ln.get_ydata()))) == 1}


def assert_png(path, min_size=(800, 500)):
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size[0] >= min_size[0] and im.size[1] >= min_size[1]
        px = np.asarray(im.convert("L"), dtype=float)
    assert px.std() > 5.0  # something is drawn


def test_phase_portrait(run, cycle, tmp_path):
    target = (run.steps[-1].q_post[2], run.steps[-1].dq_post[2])
    fig = figures.phase_portrait(run.trajectory, run.steps, designed_cycle=cycle, torso_target=target)
    (ax, _cbar) = fig.axes
    assert "(rad)" in ax.get_xlabel() and "(rad/s)" in ax.get_ylabel() and ax.get_title()
    labels = [ln.get_label() for ln in ax.get_lines()]
    expected = {
        "start",
        "just before impact",
        "just after impact",
        "designed cycle",
        "target post-impact state",
    }
    assert expected <= set(labels)
    start = next(ln for ln in ax.get_lines() if ln.get_label() == "start")
    np.testing.assert_allclose(start.get_xydata(), [[run.steps[0].q_start[2], run.steps[0].dq_start[2]]])
    pre = next(ln for ln in ax.get_lines() if ln.get_label() == "just before impact")
    np.testing.assert_allclose(pre.get_xydata(), [(s.q_pre[2], s.dq_pre[2]) for s in run.steps])
    # The run's curve must not be drawn across the impacts' velocity jumps.
    segs = ax.collections[0].get_segments()
    jumps = [abs(s.dq_post[2] - s.dq_pre[2]) for s in run.steps]
    assert max(abs(s[1, 1] - s[0, 1]) for s in segs) < 0.5 * min(jumps)
    assert_png(figures.save_figure(fig, tmp_path / "phase.png"))


def test_joint_trajectories_mark_the_impacts(run, tmp_path):
    fig = figures.joint_trajectories(run.trajectory, run.steps)
    ax_q, ax_dq = fig.axes
    assert (
        "(rad)" in ax_q.get_ylabel() and "(rad/s)" in ax_dq.get_ylabel() and ax_dq.get_xlabel() == "time (s)"
    )
    for ax in (ax_q, ax_dq):
        np.testing.assert_allclose(sorted(vertical_lines(ax)), impact_times(run))
        assert len([ln for ln in ax.get_lines() if len(ln.get_xdata()) == len(run.trajectory.t)]) == 3
    assert_png(figures.save_figure(fig, tmp_path / "joints.png"))


def test_torques_show_the_limit(run, tmp_path):
    fig = figures.torque_history(run.trajectory, run.steps, 150.0)
    (ax,) = fig.axes
    assert "(N m)" in ax.get_ylabel() and ax.get_xlabel() == "time (s)"
    assert {150.0, -150.0} <= horizontal_levels(ax)
    lo, hi = ax.get_ylim()
    assert lo <= -150.0 and hi >= 150.0 and hi >= np.abs(run.trajectory.u).max()
    assert_png(figures.save_figure(fig, tmp_path / "torques.png"))


def test_contact_shows_mu_and_the_impulse_ratios(run, tmp_path):
    fig = figures.contact_history(run.trajectory, run.steps, 0.8)
    ax_f, ax_r = fig.axes
    assert "(N)" in ax_f.get_ylabel() and ax_r.get_xlabel() == "time (s)"
    assert 0.8 in horizontal_levels(ax_r)
    ratio = next(ln for ln in ax_r.get_lines() if ln.get_label() == "stance |F_t| / F_n")
    fx, fy = run.trajectory.force.T
    np.testing.assert_allclose(ratio.get_ydata(), np.abs(fx) / fy)
    imp = next(ln for ln in ax_r.get_lines() if ln.get_label().startswith("impact impulse"))
    np.testing.assert_allclose(imp.get_xdata(), impact_times(run))
    np.testing.assert_allclose(imp.get_ydata(), [abs(s.impulse[0] / s.impulse[1]) for s in run.steps])
    assert_png(figures.save_figure(fig, tmp_path / "contact.png"))


def test_convergence_is_log_scale(tmp_path):
    errors = [3e-2, 4e-3, 5e-4, 0.0]
    fig = figures.convergence_history(errors, tolerance=1e-3, initial_error=0.05)
    (ax,) = fig.axes
    start = next(ln for ln in ax.get_lines() if ln.get_label() == "initial state")
    np.testing.assert_array_equal(start.get_xydata(), [[0.0, 0.05]])
    assert ax.get_yscale() == "log" and "step" in ax.get_xlabel() and "(rad)" in ax.get_ylabel()
    line = ax.get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), [1, 2, 3, 4])
    assert line.get_ydata()[-1] > 0.0 and "0 drawn at" in line.get_label()
    assert 1e-3 in horizontal_levels(ax)
    assert_png(figures.save_figure(fig, tmp_path / "conv.png"))


def test_torso_errors_from_steps(run):
    target = (0.1, 0.2)
    e = figures.torso_errors_from_steps(run.steps, target)
    for s, ek in zip(run.steps, e, strict=True):
        assert ek == max(abs(s.q_post[2] - 0.1), abs(s.dq_post[2] - 0.2))
    # q3 is continuous through an impact (eq. 7 changes velocities only; eq. 8 keeps the torso angle).
    for s in run.steps:
        assert s.q_post[2] == pytest.approx(s.q_pre[2], abs=1e-12)


def test_bad_input_is_rejected(run):
    empty = rows(run.trajectory, np.zeros(len(run.trajectory.t), dtype=bool))
    for make in (
        lambda: figures.phase_portrait(empty, []),
        lambda: figures.joint_trajectories(empty, []),
        lambda: figures.torque_history(empty, [], 150.0),
        lambda: figures.contact_history(empty, [], 0.8),
    ):
        with pytest.raises(ValueError, match="empty"):
            make()
    with pytest.raises(ValueError, match="no torso errors"):
        figures.convergence_history([])
    with pytest.raises(ValueError, match="finite"):
        figures.convergence_history([1e-3, float("nan")])
    with pytest.raises(ValueError, match="initial error"):
        figures.convergence_history([1e-3], initial_error=-1.0)
    with pytest.raises(ValueError, match="u_max"):
        figures.torque_history(run.trajectory, run.steps, -1.0)
    with pytest.raises(ValueError, match="mu"):
        figures.contact_history(run.trajectory, run.steps, -0.1)
    bad = rows(run.trajectory, np.ones(len(run.trajectory.t), dtype=bool))
    bad.q = bad.q[:, :2]
    with pytest.raises(ValueError, match="shape"):
        figures.joint_trajectories(bad, run.steps)


def test_render_run_writes_every_file(walker, run, cycle, tmp_path):
    last = run.steps[-1]
    report = SimpleNamespace(
        result=run,
        walker=walker,
        u_max=150.0,
        mu=0.8,
        designed_cycle=cycle,
        torso_target=(last.q_post[2], last.dq_post[2]),
    )
    out = viz.render_run(report, tmp_path / "out")
    assert set(out) == set(viz.OUTPUT_FILES)
    for key, path in out.items():
        assert path == tmp_path / "out" / viz.OUTPUT_FILES[key] and path.is_file()
        if path.suffix == ".png":
            assert_png(path)
    assert out["replay"].read_text(encoding="utf-8").lstrip().lower().startswith("<!doctype html>")


def test_render_run_errors_are_clear(walker, run, tmp_path):
    with pytest.raises(AttributeError, match="no attribute 'mu'"):
        viz.render_run(SimpleNamespace(result=run, walker=walker, u_max=150.0), tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    report = SimpleNamespace(result=run, walker=walker, u_max=150.0, mu=0.8)
    with pytest.raises(OSError, match="output directory"):
        viz.render_run(report, blocker / "out")


def test_walk_report_has_what_render_run_reads():
    import dataclasses

    from lcw.walks import WalkReport

    names = {f.name for f in dataclasses.fields(WalkReport)} | set(dir(WalkReport))
    wanted = set(viz.REQUIRED_REPORT_ATTRIBUTES) | set(viz.OPTIONAL_REPORT_ATTRIBUTES)
    assert wanted <= names, f"WalkReport lacks {sorted(wanted - names)}"


def test_ground_profile_draws_the_steps_and_the_footfalls(walker, tmp_path):
    from lcw.model.ground import step_edges

    ground = step_edges([(0.3, -0.02), (1.0, 0.01)])

    def u(t, q, dq):
        u2 = -40.0 * (q[1] + 0.45) - 10.0 * dq[1]
        torso = -300.0 * (q[2] - 0.1) - 40.0 * dq[2]
        return np.array([-u2 - torso, u2])

    res = lcw.simulate(
        walker,
        lcw.FunctionController(u),
        [-0.35, 0.35, 0.1],
        [1.5, -1.0, 0.0],
        3,
        lcw.SimulationOptions(ground=ground),
    )
    assert res.ok and [s.step_height for s in res.steps] == pytest.approx([-0.02, 0.01, 0.0])
    fig = figures.ground_profile(res.trajectory, res.steps, ground, walker.params.r)
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    line = lines["ground"]
    x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    # the ground as steps, in cm: vertical at the edges
    for edge, below, above in ((0.3, 0.0, -2.0), (1.0, -2.0, -1.0)):
        at = np.flatnonzero(x == edge)
        assert len(at) == 2 and list(y[at]) == pytest.approx([below, above])
    feet = lines["footfall"]
    np.testing.assert_allclose(feet.get_xdata(), [s.landing_foot[0] for s in res.steps])
    np.testing.assert_allclose(feet.get_ydata(), [100 * s.landing_foot[1] for s in res.steps])
    assert ax.get_ylabel() == "height (cm)"
    assert_png(figures.save_figure(fig, tmp_path / "ground.png"))
    with pytest.raises(ValueError, match="fewer than two samples"):
        figures.ground_profile(rows(res.trajectory, res.trajectory.t < 0.0), [], ground, 1.0)
