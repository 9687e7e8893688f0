"""lcw.analysis.disturbances and the simulator's velocity-jump hook: pushes obey impulse mechanics and act at
their time after the actual start of their step, the sloped plant is the flat one seen in a rotated frame,
noise is sampled and held, model error goes through URDF, random pushes are drawn from their distribution and
the run's seed; the Disturbances of a run check their values and make the plant, the simulation options and
the measured state."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lcw
from lcw.analysis.disturbances import (
    Disturbances,
    NoisyController,
    Push,
    RandomPushes,
    SensorNoise,
    point_jacobian,
    point_position,
    push_effect,
)
from lcw.baselines.hzd import build_hzd, initial_guess
from lcw.errors import DisturbanceError, ModelError
from lcw.model.variants import sloped_walker, walker_with
from lcw.sim import SimulationOptions, VelocityJump, simulate


def point_masses(params, q):
    """(mass, position) of the four point masses, written from the geometry (independent of Pinocchio)."""
    r, l = params.r, params.l
    hip = r * np.array([math.sin(q[0]), math.cos(q[0])])
    return [
        (params.m, 0.5 * hip),
        (params.MH, hip),
        (params.m, hip - 0.5 * r * np.array([math.sin(q[1]), math.cos(q[1])])),
        (params.MT, hip + l * np.array([math.sin(q[2]), math.cos(q[2])])),
    ]


def linear_momentum(params, q, dq, h=1e-7):
    total = np.zeros(2)
    for i, (m, _) in enumerate(point_masses(params, q)):
        vel = (point_masses(params, q + h * dq)[i][1] - point_masses(params, q - h * dq)[i][1]) / (2 * h)
        total += m * vel
    return total


@pytest.mark.parametrize("point", ["torso", "hip"])
def test_push_obeys_impulse_mechanics(walker, rng, point):
    for _ in range(10):
        q = rng.uniform(-0.4, 0.4, 3)
        dq = rng.uniform(-1.5, 1.5, 3)
        P = rng.uniform(-20.0, 20.0, 2)
        eff = push_effect(walker, q, dq, point, P)
        # angular momentum about the stance foot (a^T M dq, a = (1,1,1), clockwise-positive like the
        # angles) jumps by the moment of P about the foot: y_p P_x - x_p P_y
        x_p, y_p = point_masses(walker.params, q)[3 if point == "torso" else 1][1]
        dH = walker.momentum_row(q) @ (eff.dq_plus - dq)
        assert dH == pytest.approx(y_p * P[0] - x_p * P[1], abs=1e-8)
        # linear momentum: the push plus the ground's impulse
        dp = linear_momentum(walker.params, q, eff.dq_plus) - linear_momentum(walker.params, q, dq)
        np.testing.assert_allclose(dp, P + eff.ground_impulse, atol=1e-6)
        # the point's own velocity jump is J_p M^-1 J_p^T P, along P
        J = point_jacobian(walker, q, point)
        assert (J @ (eff.dq_plus - dq)) @ P > 0.0


def test_point_positions_are_the_masses(walker, rng):
    for _ in range(5):
        q = rng.uniform(-0.5, 0.5, 3)
        masses = point_masses(walker.params, q)
        np.testing.assert_allclose(point_position(walker, q, "hip"), masses[1][1], atol=1e-12)
        np.testing.assert_allclose(point_position(walker, q, "torso"), masses[3][1], atol=1e-12)
    with pytest.raises(ValueError, match="push point"):
        Push("knee", 1.0)


def test_sloped_walker_is_the_flat_walker_in_a_rotated_frame(walker, rng):
    # In the slope frame the angles are q' = q_abs - gamma; the dynamics are frame-independent, so the
    # accelerations, and the ground reaction rotated into the slope frame, must agree.
    gamma = math.radians(2.0)
    sloped = sloped_walker(gamma)
    c, s = math.cos(gamma), math.sin(gamma)
    to_slope = np.array([[c, -s], [s, c]])  # world (x, y) -> slope (x', y') components
    for _ in range(10):
        q = rng.uniform(-0.4, 0.4, 3)
        dq = rng.uniform(-1.5, 1.5, 3)
        u = rng.uniform(-50.0, 50.0, 2)
        np.testing.assert_allclose(
            sloped.forward_dynamics(q, dq, u), walker.forward_dynamics(q + gamma, dq, u), atol=1e-10
        )
        f_s = sloped.stance_force(q, dq, u)
        f_w = walker.stance_force(q + gamma, dq, u)
        np.testing.assert_allclose([f_s.Fx, f_s.Fy], to_slope @ [f_w.Fx, f_w.Fy], atol=1e-9)
    # the packaged walker is untouched
    np.testing.assert_allclose(lcw.load_walker().stance_model.gravity.linear, [0.0, 0.0, -9.81])
    with pytest.raises(ModelError, match="slope"):
        sloped_walker(1.0)


def test_model_error_walker_through_urdf(walker, tmp_path):
    params = walker.params.replace(MT=12.0)
    w = walker_with(params, str(tmp_path))
    assert w.params == params
    q = np.array([0.1, -0.2, 0.4])
    # only the torso terms of M change, by the torso mass ratio
    dM = w.mass_matrix(q) - walker.mass_matrix(q)
    assert dM[2, 2] == pytest.approx(2.0 * params.l**2)
    assert dM[1, 1] == pytest.approx(0.0, abs=1e-12)


def test_velocity_jump_equals_stopping_and_restarting(walker):
    # The hook must be the same as: simulate up to T, change the velocity, simulate on. HZD is a
    # static feedback, so restarting it is harmless.
    q0, dq0 = initial_guess(walker)
    T = 0.3

    def kick(q, dq):
        return dq + np.array([0.05, -0.1, 0.2])

    with_jump = simulate(
        walker, build_hzd(walker), q0, dq0, 1, SimulationOptions(jumps=(VelocityJump(0, T, kick),))
    )
    first = simulate(walker, build_hzd(walker), q0, dq0, 1, SimulationOptions(max_step_time=T))
    assert first.status == "no_impact"
    q_T, dq_T = first.trajectory.q[-1], first.trajectory.dq[-1]
    assert first.trajectory.t[-1] == pytest.approx(T)
    second = simulate(walker, build_hzd(walker), q_T, kick(q_T, dq_T), 1)
    assert with_jump.ok and second.ok
    np.testing.assert_allclose(with_jump.steps[0].q_pre, second.steps[0].q_pre, atol=1e-8)
    np.testing.assert_allclose(with_jump.steps[0].dq_post, second.steps[0].dq_post, atol=1e-7)
    assert with_jump.steps[0].duration == pytest.approx(T + second.steps[0].duration, abs=1e-8)
    # an identity jump changes nothing
    plain = simulate(walker, build_hzd(walker), q0, dq0, 1)
    ident = simulate(
        walker,
        build_hzd(walker),
        q0,
        dq0,
        1,
        SimulationOptions(jumps=(VelocityJump(0, T, lambda q, dq: dq),)),
    )
    np.testing.assert_allclose(ident.steps[0].dq_post, plain.steps[0].dq_post, atol=1e-8)


def test_noise_is_sampled_and_held(walker):
    inner = build_hzd(walker)
    c = NoisyController(inner, 1e-3, 1e-2, period=0.01, seed=3)
    q = np.array([-0.3, 0.3, 0.5])
    dq = np.array([1.0, -0.5, 0.2])
    assert c.next_update(0.0) == pytest.approx(0.01)
    u1 = c.torque(0.002, q, dq)
    u2 = c.torque(0.008, q, dq)
    np.testing.assert_array_equal(u1, u2)  # held within the period
    noise = c.noise.copy()
    np.testing.assert_allclose(u1, inner.torque(0.0, q + noise[:3], dq + noise[3:]))
    c.update(0.01, q, dq)  # the tick redraws it
    assert not np.array_equal(c.noise, noise)
    # zero noise: the same closed loop as the bare controller
    q0, dq0 = initial_guess(walker)
    bare = simulate(walker, build_hzd(walker), q0, dq0, 1)
    quiet = simulate(walker, NoisyController(build_hzd(walker), 0.0, 0.0, period=0.02), q0, dq0, 1)
    np.testing.assert_allclose(quiet.steps[0].dq_post, bare.steps[0].dq_post, atol=1e-8)


@pytest.mark.parametrize(
    ("make", "field", "message"),
    [
        (lambda: Push("knee", 1.0), "pushes", "push point"),
        (lambda: Push("hip", math.inf), "pushes", "N s"),
        (lambda: Push("hip", 1.0, step=-1), "pushes", "step"),
        (lambda: Push("hip", 1.0, time=0.0), "pushes", "> 0 s"),
        (lambda: Disturbances(slope=math.radians(10.5)), "slope", r"10.5 deg is beyond \+-10 deg"),
        (lambda: Disturbances(plant_torso_mass=-1.0), "plant_torso_mass", "-1.0 kg"),
        (lambda: SensorNoise(1e-3, -1.0), "noise", "sigma_dq must be >= 0 rad/s"),
        (lambda: Disturbances(seed=-2), "seed", "seed"),
        (
            lambda: Disturbances(pushes=(Push("hip", 1.0, 1, 0.9),)).check_step_time(0.8),
            "pushes",
            "past the step",
        ),
        (lambda: RandomPushes(0.0), "random_pushes", "sigma must be > 0 N s"),
        (lambda: RandomPushes(math.nan), "random_pushes", "sigma must be > 0 N s"),
        (lambda: RandomPushes(1.0, "knee"), "random_pushes", "random push point"),
        (lambda: RandomPushes(1.0).draw(0, 3, 0.0), "random_pushes", "step duration"),
        (lambda: Disturbances(random_pushes=2.0), "random_pushes", "RandomPushes"),
        (
            lambda: Disturbances(random_pushes=RandomPushes(1.0)).simulation(None, SimulationOptions()),
            "random_pushes",
            "steps and its orbit's step duration",
        ),
    ],
)
def test_bad_disturbances_name_their_field(make, field, message):
    with pytest.raises(DisturbanceError, match=message) as exc:
        make()
    assert exc.value.field == field


def test_disturbances_make_the_plant_the_options_and_the_measurement(walker):
    d = Disturbances(
        pushes=(Push("torso", -2.0, 1, 0.3),),
        slope=math.radians(2.0),
        plant_torso_mass=12.0,
        noise=SensorNoise(1e-3, 1e-2, hold=0.01),
        seed=4,
    )
    plant = d.plant(walker)
    assert plant.params == walker.params.replace(MT=12.0) and plant.slope == pytest.approx(math.radians(2.0))
    assert Disturbances().plant(walker) is walker and Disturbances().none and not d.none
    base = SimulationOptions(mu=0.7)
    opts = d.simulation(plant, base)
    assert opts.mu == 0.7 and len(opts.jumps) == 1 and (opts.jumps[0].step, opts.jumps[0].time) == (1, 0.3)
    measured = d.measured(build_hzd(walker))
    assert isinstance(measured, NoisyController) and measured.period == 0.01
    assert (measured.sigma_q, measured.sigma_dq) == (1e-3, 1e-2)
    # the seed is the noise's: the same draws as a NoisyController seeded alike
    np.testing.assert_array_equal(
        measured.noise, NoisyController(build_hzd(walker), 1e-3, 1e-2, 0.01, 4).noise
    )
    # the push stays horizontal on the slope: rotated back from the slope's frame it is (P, 0)
    c, s = math.cos(plant.slope), math.sin(plant.slope)
    np.testing.assert_allclose(
        np.array([[c, s], [-s, c]]) @ d.pushes[0].vector(plant), [-2.0, 0.0], atol=1e-15
    )
    record = d.as_dict(walker)
    assert record["slope_deg"] == pytest.approx(2.0) and record["plant_torso_mass_kg"] == 12.0
    assert record["model_torso_mass_kg"] == walker.params.MT and record["seed"] == 4
    assert "plant torso mass 12 kg" in d.describe(walker) and Disturbances().describe(walker) == "none"


def test_push_acts_after_the_actual_start_of_its_step(walker):
    # Started off the orbit, the HZD's steps are shorter than its orbit's 0.828 s: the push of step 1 acts
    # 0.3 s after that step's actual start, and the record says so; a push in a step the run never reaches
    # does not act, and the record says why.
    q0, dq0 = initial_guess(walker, pre_impact_rate=2.0)
    d = Disturbances(pushes=(Push("hip", 0.5, 1, 0.3), Push("hip", 0.5, 5, 0.3)))
    opts = d.simulation(walker, SimulationOptions())
    res = simulate(walker, build_hzd(walker), q0, dq0, 2, opts)
    assert res.ok, res.message
    assert abs(res.steps[0].duration - 0.828) > 1e-2
    (jump,) = res.jumps
    assert jump.index == 0 and jump.step == 1
    assert jump.t == pytest.approx(res.steps[0].duration + 0.3, abs=1e-12)
    effect = push_effect(walker, jump.q, jump.dq_before, "hip", (0.5, 0.0))
    np.testing.assert_allclose(jump.dq_after, effect.dq_plus, atol=1e-12)
    first, second = d.push_records(walker, res, opts)
    assert first["applied"] and first["at_s"] == jump.t
    np.testing.assert_allclose(first["ground_impulse_Ns"], effect.ground_impulse)
    assert not second["applied"] and "before step 5" in second["why"]


def test_random_pushes_follow_their_distribution_from_the_seed():
    pushes = RandomPushes(2.5, "torso")
    drawn = pushes.draw(seed=4, steps=4000, step_time=0.8)
    impulses = np.array([p.impulse for p in drawn])
    times = np.array([p.time for p in drawn])
    assert [p.step for p in drawn] == list(range(4000)) and {p.point for p in drawn} == {"torso"}
    # N(0, 2.5^2) N s and uniform in (0, 0.8] s: the sample's moments within 4 standard errors
    assert abs(impulses.mean()) <= 4 * 2.5 / math.sqrt(4000)
    assert impulses.std() == pytest.approx(2.5, abs=4 * 2.5 / math.sqrt(2 * 4000))
    assert 0.0 < times.min() and times.max() <= 0.8
    assert times.mean() == pytest.approx(0.4, abs=4 * 0.8 / math.sqrt(12 * 4000))
    # the same seed the same draws, step by step: a shorter run walks the first steps of a longer one
    assert pushes.draw(4, 10, 0.8) == drawn[:10]
    assert pushes.draw(5, 10, 0.8) != drawn[:10]


def test_random_pushes_act_on_every_step_and_leave_the_noise_as_it_was(walker):
    q0, dq0 = initial_guess(walker)
    noisy = Disturbances(noise=SensorNoise(1e-4, 1e-3), seed=3)
    both = Disturbances(noise=SensorNoise(1e-4, 1e-3), seed=3, random_pushes=RandomPushes(0.5, "hip"))
    assert not both.none and "random pushes N(0, (0.5 N s)^2) on the hip" in both.describe(walker)
    np.testing.assert_array_equal(
        both.measured(build_hzd(walker)).noise, noisy.measured(build_hzd(walker)).noise
    )
    fixed = Disturbances(pushes=(Push("hip", 0.2, 0, 0.1),), random_pushes=RandomPushes(0.5, "hip"), seed=3)
    opts = fixed.simulation(walker, SimulationOptions(), 2, 0.828)
    assert len(opts.jumps) == 3
    res = simulate(walker, build_hzd(walker), q0, dq0, 2, opts)
    assert res.ok, res.message
    drawn = RandomPushes(0.5, "hip").draw(3, 2, 0.828)
    (push,) = fixed.push_records(walker, res, opts, 2, 0.828)
    assert push["applied"] and push["at_s"] == pytest.approx(0.1, abs=1e-12)
    records = fixed.random_push_records(walker, res, opts, 2, 0.828)
    starts = [0.0, res.steps[0].duration]
    for record, p, start in zip(records, drawn, starts, strict=True):
        assert record["impulse_Ns"] == p.impulse and record["step"] == p.step
        if p.time < res.steps[p.step].duration:
            assert record["applied"] and record["at_s"] == pytest.approx(start + p.time, abs=1e-12)
        else:
            assert not record["applied"] and "ended after" in record["why"]
    assert fixed.as_dict(walker)["random_pushes"] == {"sigma_Ns": 0.5, "point": "hip"}


def test_the_ground_is_a_disturbance_of_the_run(walker):
    from lcw.model.ground import FLAT, step_edges

    ground = step_edges([(1.0, -0.01)])
    d = Disturbances(slope=math.radians(1.0), ground=ground)
    plant = d.plant(walker)
    # on a slope the blocks are in the slope's frame: the simulation takes the ground as it is
    assert d.simulation(plant, SimulationOptions()).ground == ground and not d.none
    assert Disturbances().simulation(walker, SimulationOptions(ground=ground)).ground == ground
    assert Disturbances().as_dict(walker)["ground"] == FLAT.to_json() == {"edges_m": [], "heights_m": [0.0]}
    assert d.as_dict(walker)["ground"] == ground.to_json()
    assert "ground: -1 cm at x = 1 m" in d.describe(walker) and "slope +1 deg" in d.describe(walker)
    with pytest.raises(DisturbanceError, match="ground must be a") as exc:
        Disturbances(ground={"edges_m": []})
    assert exc.value.field == "ground"
    # a walk on the slope with the step down: the sloped plant steps onto the lower block
    hzd = build_hzd(walker)
    q0, dq0 = initial_guess(walker)
    res = simulate(plant, hzd, q0, dq0, 2, SimulationOptions(ground=step_edges([(0.5, 0.0005)])))
    assert res.steps and res.steps[0].step_height == 0.0005, res.message
