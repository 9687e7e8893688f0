"""lcw.studies.mfpt: the metastability study's cases are walks of the walker under the scenario's
disturbance, one seed each; the Monte Carlo rows reduce to the estimate of their counts; the mesh spans the
pilot's spread; the chain is assembled from the cases' rows, deterministic; and scripts/metastability.py
runs, writes its JSON and figure, and rejects bad options."""

from __future__ import annotations

import importlib.util
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import lcw
from lcw.analysis.disturbances import Disturbances, Push, RandomPushes, SensorNoise
from lcw.analysis.metastability import first_passage
from lcw.analysis.section import to_section
from lcw.controllers import ControllerRef
from lcw.errors import SweepError
from lcw.studies.mfpt import (
    ChainStep,
    MeshSettings,
    PassageWalk,
    Scenario,
    disturbance_columns,
    passage_of,
    passages,
    principal_mesh,
    step_chains,
)
from lcw.sweeps import Sweep, SweepOptions

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "metastability.py"


@pytest.fixture(scope="module")
def hzd_noise():
    return Scenario.of(ControllerRef.named("hzd"), Disturbances(noise=SensorNoise(1e-3, 1e-2)), "hzd")


@pytest.fixture(scope="module")
def sweep():
    with Sweep(SweepOptions(progress=False)) as s:
        yield s


def test_a_chain_step_is_the_walk_of_its_seed(walker, hzd_noise):
    # The case's step is run_walk's first step from the orbit under the same disturbance and seed.
    d = replace(hzd_noise.disturbances, seed=7)
    case = ChainStep(hzd_noise.controller, hzd_noise.centre, hzd_noise.step_time, d, point=2, draw=1)
    row = case.run()
    spec = lcw.controller("hzd", walker)
    report = lcw.run_walk(
        spec, walker, lcw.WalkOptions(steps=1, torso_offset=0, torso_rate=0, disturbances=d)
    )
    step = report.result.steps[0]
    assert row["status"] == "walking" == report.result.status
    np.testing.assert_allclose(row["next_state"], to_section(step.q_post, step.dq_post), atol=1e-9)
    params = case.parameters()
    assert params["controller"] == "hzd" and params["disturbances.seed"] == 7
    assert params["disturbances.noise.sigma_q"] == 1e-3 and params["point"] == 2 and params["draw"] == 1
    other = ChainStep(hzd_noise.controller, hzd_noise.centre, hzd_noise.step_time, replace(d, seed=8), 2, 1)
    assert not np.allclose(other.run()["next_state"], row["next_state"])


def test_disturbance_columns_are_flat():
    d = Disturbances(pushes=(Push("hip", 2.0, 1, 0.4),), random_pushes=RandomPushes(1.5, "torso"), seed=3)
    columns = disturbance_columns(d)
    assert columns["disturbances.random_pushes.sigma"] == 1.5
    assert columns["disturbances.random_pushes.point"] == "torso"
    assert columns["disturbances.noise"] is None and columns["disturbances.seed"] == 3
    assert columns["disturbances.pushes"] == ["push +2 N s on the hip at 0.400 s of step 1"]


def test_walks_reduce_to_the_estimate_of_their_counts(sweep, hzd_noise):
    # The RHC of the paper under heavy noise falls within a few steps; the rows give the walks' counts.
    rhc = Scenario.of(ControllerRef.named("rhc"), Disturbances(noise=SensorNoise(5e-3, 5e-2)), "rhc")
    (result,) = passages(sweep, [rhc], seeds=[0, 1], steps=3)
    walked = [r["steps_walked"] for r in result.rows]
    fell = [r["fell"] for r in result.rows]
    assert [r["disturbances.seed"] for r in result.rows] == [0, 1] and all(fell)
    assert result.estimate == first_passage(walked, fell) and result.faults == 0
    assert result.as_dict()["walks"][0] == {
        "seed": 0,
        "steps_walked": walked[0],
        "status": result.rows[0]["status"],
    }
    # a fault row is left out and counted
    faulted = passage_of(rhc, [*result.rows, {**result.rows[0], "status": "timeout", "wall_time_s": None}])
    assert faulted.faults == 1 and faulted.estimate == result.estimate
    case = PassageWalk(hzd_noise.controller, hzd_noise.centre, hzd_noise.step_time, hzd_noise.disturbances, 2)
    row = case.run()
    assert row["status"] == "walking" and row["steps_walked"] == 2 and not row["fell"]


def test_the_mesh_spans_the_pilot_spread():
    # Outcomes along a known direction (in coordinates scaled by their rms) with a little noise: the first
    # principal direction is that one and holds nearly all of the spread.
    rng = np.random.default_rng(1)
    centre = np.array([0.4, 0.6, 0.8, -0.2, 2.9])
    direction = np.array([1.0, -2.0, 0.5, 0.0, 3.0])
    outcomes = centre + np.outer(rng.normal(size=200), direction) * 0.01 + rng.normal(size=(200, 5)) * 1e-5
    mesh, directions, explained, scale = principal_mesh(centre, list(outcomes), MeshSettings(directions=2))
    assert mesh.dim == 2 and mesh.shape == (5, 5) and explained > 0.999
    first = np.array(list(directions[0]["components"].values())) * scale
    assert abs(first @ direction) == pytest.approx(
        np.linalg.norm(first) * np.linalg.norm(direction), rel=1e-6
    )
    np.testing.assert_allclose(mesh.points()[mesh.size // 2], centre)
    single, none, zero, _ = principal_mesh(centre, [centre + 0.1], MeshSettings())
    assert single.size == 1 and none == [] and zero == 0.0


def test_the_chain_of_a_scenario(sweep, hzd_noise):
    settings = MeshSettings(directions=1, points=3, draws=1, pilot=3, seed=2)
    (chain,) = step_chains(sweep, [hzd_noise], settings)
    mc = chain.mesh_chain
    assert mc.mesh.shape == (3,) and chain.centre == 1
    assert mc.draws.tolist() == [1, 3, 1] and chain.faults == 0 and len(chain.rows) == 5
    np.testing.assert_allclose(mc.chain.matrix.sum(axis=1), 1.0)
    pilot = [r for r in chain.rows if r["point"] == -1]
    assert len(pilot) == 3 and len({r["disturbances.seed"] for r in chain.rows}) == 5
    assert 0.0 <= chain.lambda2 <= 1.0 and chain.expected_steps >= 1.0
    record = chain.as_dict()
    assert record["draws"] == 5 and record["directions"][0]["rms"] > 0 and 0 < record["explained"] <= 1
    # each row is its case's: the case of the last row, run again, ends where the row says
    row = chain.rows[-1]
    d = replace(hzd_noise.disturbances, seed=row["disturbances.seed"])
    case = ChainStep(hzd_noise.controller, row["start"], hzd_noise.step_time, d, row["point"], row["draw"])
    np.testing.assert_array_equal(case.run()["next_state"], row["next_state"])
    np.testing.assert_allclose(row["start"], mc.mesh.points()[row["point"]])


@pytest.mark.parametrize(
    "field, value", [("points", 4), ("directions", 0), ("width", 0.0), ("pilot", 1), ("outside", "wrap")]
)
def test_bad_mesh_settings_are_refused(field, value):
    with pytest.raises(SweepError, match=field):
        MeshSettings(**{field: value})


def test_bad_scenarios_are_refused():
    ref = ControllerRef.named("hzd")
    with pytest.raises(SweepError, match="5 finite numbers"):
        Scenario(ref, (0.0, 1.0), 0.8, Disturbances())
    with pytest.raises(SweepError, match="step time"):
        Scenario(ref, (0.0,) * 5, 0.0, Disturbances())


def _script():
    spec = importlib.util.spec_from_file_location("metastability_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_script_writes_its_json_and_figure(tmp_path, capsys):
    out = tmp_path / "m.json"
    argv = ["--controller", "rhc", "--noise", "--push-sigma", "1", "--walks", "1", "--steps", "2"]
    argv += ["--directions", "1", "--points", "3", "--draws", "1", "--pilot", "2"]
    argv += ["--json", str(out), "--figure", str(tmp_path / "m.png"), "--table", str(tmp_path / "m.parquet")]
    assert _script().main(argv) == 0
    text = capsys.readouterr().out
    assert "rhc        push 1 N s" in text and "mesh directions" in text
    data = json.loads(out.read_text())
    (scenario,) = data["scenarios"]
    assert scenario["controller"] == "rhc" and scenario["disturbance"] == "random_push"
    assert scenario["level"] == 1.0 and scenario["disturbances"]["random_pushes"]["sigma_Ns"] == 1.0
    assert scenario["walks"]["estimate"]["walks"] == 1 and 2 <= scenario["chain"]["draws"] <= 4
    assert data["machine"]["cpu"] and (tmp_path / "m.png").stat().st_size > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--points", "4"], "argument --points: 4 must be odd"),
        (["--noise", "--push-sigma"], "give at least one disturbance level"),
        (["--noise", "-0.001"], "argument --noise: -0.001 must be > 0.0"),
        (["--push-sigma", "0"], "argument --push-sigma"),
        (["--no-walks", "--no-mesh"], "nothing left to do"),
        (["--controller", "pid"], "argument --controller"),
        (["--json", "/proc/lcw-not-writable/m.json"], "cannot write"),
    ],
)
def test_the_script_rejects_bad_options(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        _script().main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
