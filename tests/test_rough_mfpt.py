"""Rough ground drawn from the run's seed (lcw.analysis.rough): the ground of a run is rough_ground of the
seed derived on its own stream, the same for the same seed whatever else is disturbed, and leaves the noise
and the random pushes as they were; the Monte Carlo walks on it are the single walks of the same seeds and
count the steps on it; the chain's state on it puts the trailing foot at the last height change, its steps
walk their own ground drawn from the seed, and its MFPT lies within the walks' interval where both are cheap;
bad values are refused naming the field; scripts/metastability.py --rough-ground parses, runs both ways and
rejects bad options."""

from __future__ import annotations

import importlib.util
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import lcw
from lcw.analysis.disturbances import Disturbances, RandomPushes, SensorNoise
from lcw.analysis.rough import RoughGround, from_rough_section, ground_seed
from lcw.analysis.section import from_section, to_section
from lcw.controllers import ControllerRef
from lcw.errors import DisturbanceError
from lcw.model.ground import ROUGH_PER_STEP, ROUGH_START, rough_ground, step_edges
from lcw.sim import SimulationOptions, simulate
from lcw.sim.blocks import swing_foot
from lcw.studies.mfpt import ChainStep, MeshSettings, Scenario, passages, step_chains
from lcw.sweeps import Sweep, SweepOptions

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "metastability.py"


@pytest.fixture(scope="module")
def sweep():
    with Sweep(SweepOptions(progress=False)) as s:
        yield s


def test_the_ground_of_a_run_is_rough_ground_of_its_seed():
    rough = RoughGround(0.01, 0.3)
    start = rough.start(5)
    assert ROUGH_START <= start < ROUGH_START + 0.3 and start != rough.start(6)
    starts = [rough.start(seed) - ROUGH_START for seed in range(200)]  # every phase of the blocks
    assert min(starts) < 0.03 and max(starts) > 0.27 and np.mean(starts) == pytest.approx(0.15, abs=0.02)
    by_hand = rough_ground(0.01, 0.3, ground_seed(5), length=ROUGH_PER_STEP * 12, start=start)
    assert rough.draw(5, 12) == by_hand == RoughGround(0.01, 0.3).draw(5, 12)
    assert len(by_hand.edges) == math.ceil(ROUGH_PER_STEP * 12 / 0.3 - 1e-9)
    assert rough.draw(6, 12) != by_hand
    # the seed alone: the other disturbances of the run do not change its ground
    noisy = Disturbances(noise=SensorNoise(1e-3, 1e-2), random_pushes=RandomPushes(2.0), rough=rough, seed=5)
    assert noisy.walked_ground(12) == by_hand == Disturbances(rough=rough, seed=5).walked_ground(12)
    # a shorter run walks the start of a longer one's ground
    longer = rough.draw(5, 20)
    assert longer.edges[: len(by_hand.edges)] == by_hand.edges
    assert longer.heights[: len(by_hand.heights)] == by_hand.heights
    # its own stream: not the heights that the run's seed itself would give
    assert by_hand.heights != rough_ground(0.01, 0.3, 5, length=ROUGH_PER_STEP * 12).heights


def test_the_stream_leaves_the_noise_and_the_pushes_as_they_were(walker):
    d = Disturbances(noise=SensorNoise(1e-3, 1e-2), random_pushes=RandomPushes(2.0, "torso"), seed=4)
    rough = replace(d, rough=RoughGround(0.005))
    assert rough.drawn_pushes(15, 0.8) == d.drawn_pushes(15, 0.8)
    inner = lcw.controller("hzd", walker).build(walker)
    plain, other = d.measured(inner), rough.measured(inner)
    for _ in range(5):
        np.testing.assert_array_equal(plain.noise, other.noise)
        plain._redraw()
        other._redraw()


def test_the_simulation_walks_the_drawn_ground_added_to_the_fixed_one(walker):
    rough = RoughGround(0.004)
    d = Disturbances(rough=rough, seed=9)
    options = d.simulation(walker, SimulationOptions(mu=0.7), steps=6, step_time=0.8)
    assert options.ground == rough.draw(9, 6) and options.mu == 0.7
    fixed = step_edges([(2.3, 0.02)])
    both = replace(d, ground=fixed).simulation(walker, SimulationOptions(), steps=6, step_time=0.8)
    for x in np.linspace(0.0, ROUGH_START + ROUGH_PER_STEP * 6 + 1.0, 97):
        assert both.ground.height_at(x) == pytest.approx(fixed.height_at(x) + options.ground.height_at(x))
    with pytest.raises(DisturbanceError, match="rough ground needs the run's steps") as exc:
        d.simulation(walker, SimulationOptions())
    assert exc.value.field == "rough"
    record = d.as_dict(walker, steps=6)
    assert record["ground"] == rough.draw(9, 6).to_json()
    assert record["rough_ground"]["sigma_m"] == 0.004 and record["rough_ground"]["block_width_m"] == 0.25
    assert d.as_dict(walker)["ground"] == {"edges_m": [], "heights_m": [0.0]}
    assert "rough ground N(0, (0.004 m)^2) per 0.25 m block" in d.describe(walker) and "seed 9" in d.describe(
        walker
    )
    assert not d.none and Disturbances().none


def test_monte_carlo_walks_on_rough_ground_are_the_single_walks_of_their_seeds(sweep, walker):
    steps, seeds = 10, [0, 1, 2, 3]
    rough = Scenario.of(ControllerRef.named("hzd"), Disturbances(rough=RoughGround(5e-4)), "hzd")
    flat = replace(rough, disturbances=Disturbances())
    on_rough, on_flat = passages(sweep, [rough, flat], seeds, steps)
    spec = lcw.controller("hzd", walker)
    fell = 0
    for seed, row in zip(seeds, on_rough.rows, strict=True):
        d = replace(rough.disturbances, seed=seed)
        options = lcw.WalkOptions(steps=steps, torso_offset=0, torso_rate=0, disturbances=d)
        report = lcw.run_walk(spec, walker, options)
        assert row["status"] == report.result.status and row["steps_walked"] == len(report.result.steps)
        assert row["fell"] == report.fell
        # the walk's record holds the ground it walked
        assert report.ground == rough.disturbances.rough.draw(seed, steps)
        assert report.to_json()["disturbances"]["ground"] == report.ground.to_json()
        # and so does a bare simulation on the ground built by hand
        start = d.rough.start(seed)
        ground = rough_ground(5e-4, 0.25, ground_seed(seed), length=ROUGH_PER_STEP * steps, start=start)
        q, dq = from_section(rough.centre)
        res = simulate(
            walker, spec.build(walker), q, dq, steps, SimulationOptions(mu=spec.limits.mu, ground=ground)
        )
        assert (res.status, len(res.steps)) == (row["status"], row["steps_walked"])
        fell += row["fell"]
    assert on_rough.estimate.falls == fell >= 1  # the orbit's low swing foot trips on 0.5 mm blocks
    assert on_flat.estimate.falls == 0 and all(r["steps_walked"] == steps for r in on_flat.rows)
    # the steps at risk: those on the rough ground (the first, on flat ground before it, left out)
    assert all(r["flat_steps"] == min(1, r["steps_walked"]) for r in on_rough.rows)
    assert on_rough.estimate.steps == sum(r["steps_walked"] - 1 for r in on_rough.rows) + fell
    assert on_flat.estimate.steps == steps * len(seeds) and all(r["flat_steps"] == 0 for r in on_flat.rows)


def test_the_state_on_rough_ground_puts_the_trailing_foot_h_below(walker):
    r = walker.params.r
    for h in (-0.03, -0.004, 0.0, 0.01, 0.05):
        q, dq = from_rough_section([-0.39, 0.3, 1.2, 0.9, -0.4, h], r)
        x, y = swing_foot(q, r)
        assert y == pytest.approx(-h, abs=1e-12) and x < 0.0 and q[0] == -0.39
        np.testing.assert_array_equal(dq, [1.2, 0.9, -0.4])
    np.testing.assert_array_equal(from_rough_section([-0.39, 0.3, 1, 2, 3, 0.0], r)[0], [-0.39, 0.39, 0.3])
    with pytest.raises(DisturbanceError, match="no leg angle"):
        from_rough_section([-0.1, 0.3, 1, 2, 3, 0.05], r)


def test_a_chain_step_walks_its_own_ground_from_the_stance_foot():
    rough = RoughGround(0.004, 0.3)
    g = rough.step_ground(11, 0.02)
    assert g == rough.step_ground(11, 0.02) != rough.step_ground(12, 0.02)
    assert g.height_at(0.0) == 0.0 and g.height_at(-0.7) == -0.02 and -0.3 < g.edges[0] <= 0.0
    np.testing.assert_allclose(np.diff(g.edges), 0.3)
    assert g.edges[-1] >= ROUGH_PER_STEP - 0.3
    # N(0, sigma^2) per edge ahead, the stance foot uniformly placed on its block
    grounds = [rough.step_ground(seed, 0.0) for seed in range(200)]
    changes = np.concatenate([np.diff(g.heights[1:]) for g in grounds])
    assert np.mean(changes) == pytest.approx(0.0, abs=2e-4) and np.std(changes) == pytest.approx(
        0.004, rel=0.05
    )
    offsets = np.array([-g.edges[0] for g in grounds]) / 0.3
    assert 0.4 < np.mean(offsets) < 0.6 and offsets.min() < 0.05 and offsets.max() > 0.95


def test_a_chain_step_on_rough_ground_is_its_simulation_by_hand(walker):
    scenario = Scenario.of(ControllerRef.named("hzd"), Disturbances(rough=RoughGround(0.002)), "hzd")
    assert scenario.names[-1] == "h" and scenario.chain_centre == (*scenario.centre, 0.0)
    start = (*scenario.centre, -0.003)
    d = replace(scenario.disturbances, seed=1)  # a seed whose step lands (many trip)
    row = ChainStep(scenario.controller, start, scenario.step_time, d, point=0, draw=0).run()
    q, dq = from_rough_section(start, walker.params.r)
    ground = RoughGround(0.002).step_ground(1, -0.003)
    spec = lcw.controller("hzd", walker)
    res = simulate(walker, spec.build(walker), q, dq, 1, SimulationOptions(mu=spec.limits.mu, ground=ground))
    assert row["status"] == res.status == "walking"
    step = res.steps[0]
    np.testing.assert_allclose(row["next_state"][:5], to_section(step.q_post, step.dq_post), atol=1e-9)
    assert row["next_state"][5] == step.step_height == pytest.approx(ground.height_at(step.step_length))
    # a state whose height change no leg angles give is counted as a fall
    up = ChainStep(scenario.controller, (*scenario.centre, 0.2), scenario.step_time, d).run()
    assert up["status"] == "unreachable" and up["next_state"] is None


def test_the_chain_on_rough_ground_agrees_with_the_walks(sweep):
    # The HZD's swing foot skims the ground: on 1 mm rough ground it falls within a few steps, which both
    # estimates resolve cheaply; the chain's MFPT from the orbit lies within the walks' 95 % interval.
    rough = Scenario.of(ControllerRef.named("hzd"), Disturbances(rough=RoughGround(0.001)), "hzd")
    (walks,) = passages(sweep, [rough], range(10), 50)
    (chain,) = step_chains(sweep, [rough], MeshSettings(2, 3, 2.0, 4, 8))
    est = walks.estimate
    assert est.falls == 10 and est.low <= chain.expected_steps <= est.high
    assert chain.mesh_chain.falls.sum() > 0 and 0.0 < chain.lambda2 < 1.0
    assert all(len(r["next_state"]) == 6 for r in chain.rows if r["status"] == "walking")
    assert set(chain.directions[0]["components"]) == set(rough.names)


@pytest.mark.parametrize(
    "sigma, width, message",
    [
        (0.0, 0.25, "sigma must be in"),
        (-0.01, 0.25, "sigma must be in"),
        (0.2, 0.25, "sigma must be in"),
        (math.nan, 0.25, "sigma must be in"),
        (0.01, 0.001, "block width must be in"),
        (0.01, 20.0, "block width must be in"),
        (0.01, math.inf, "block width must be in"),
    ],
)
def test_bad_rough_ground_is_refused(sigma, width, message):
    with pytest.raises(DisturbanceError, match=message) as exc:
        RoughGround(sigma, width)
    assert exc.value.field == "rough"


def test_bad_uses_are_refused():
    with pytest.raises(DisturbanceError) as exc:
        Disturbances(rough=0.01)  # type: ignore[arg-type]
    assert exc.value.field == "rough"
    with pytest.raises(DisturbanceError, match="steps, >= 1"):
        RoughGround(0.01).draw(0, 0)
    with pytest.raises(DisturbanceError, match="integer >= 0"):
        ground_seed(-1)


def _script():
    spec = importlib.util.spec_from_file_location("metastability_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_script_makes_rough_ground_scenarios():
    script = _script()
    p, args = script.parse(
        ["--controller", "hzd", "--noise", "--push-sigma", "--rough-ground", "0.002", "0.01"]
    )
    assert args.rough_ground == [0.002, 0.01] and args.block_width is None
    todo = script.measurements(p, args)
    assert [(m.disturbance, m.level) for m in todo] == [("rough_ground", 0.002), ("rough_ground", 0.01)]
    assert todo[1].scenario.disturbances.rough == RoughGround(0.01, 0.25)
    p, args = script.parse(["--controller", "hzd", "--rough-ground", "0.005", "--block-width", "0.4"])
    kinds = [(m.disturbance, m.scenario.disturbances.rough) for m in script.measurements(p, args)]
    assert kinds[-1] == ("rough_ground", RoughGround(0.005, 0.4)) and len(kinds) == 4  # 2 noise, 1 push


def test_the_script_measures_rough_ground_both_ways(tmp_path, capsys):
    out = tmp_path / "m.json"
    argv = ["--controller", "hzd", "--noise", "1e-3", "--push-sigma", "--rough-ground", "0.002"]
    argv += ["--walks", "2", "--steps", "3", "--directions", "1", "--points", "3", "--draws", "1"]
    argv += ["--pilot", "2", "--json", str(out), "--figure", str(tmp_path / "m.png")]
    argv += ["--table", str(tmp_path / "m.parquet")]
    assert _script().main(argv) == 0
    text = capsys.readouterr().out
    assert "hzd     rough 0.002 m |" in text
    noise, rough = json.loads(out.read_text())["scenarios"]
    assert noise["chain"] is not None and rough["chain"]["draws"] >= 2
    assert rough["disturbance"] == "rough_ground" and rough["level"] == 0.002
    assert rough["disturbances"]["rough_ground"]["sigma_m"] == 0.002
    assert [w["seed"] for w in rough["walks"]["walks"]] == [0, 1] and rough["walks"]["estimate"]["walks"] == 2
    assert (tmp_path / "m.png").stat().st_size > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--rough-ground", "0"], "argument --rough-ground: 0.0 must be > 0.0"),
        (["--rough-ground", "0.2"], "argument --rough-ground: 0.2 must be <= 0.1"),
        (["--rough-ground", "x"], "argument --rough-ground"),
        (["--rough-ground", "0.01", "--block-width", "0.001"], "argument --block-width"),
        (["--block-width", "0.3"], "argument --block-width: only rough ground has it"),
        (["--noise", "--push-sigma", "--rough-ground"], "give at least one disturbance level"),
    ],
)
def test_the_script_rejects_bad_rough_ground_options(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        _script().main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
