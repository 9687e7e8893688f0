"""The rimless wheel on random slopes, the reference of the metastability estimators: its closed-form map
against the integrated pendulum, and its MFPT two ways, the mesh (exact transition probabilities, and
sampled) against Monte Carlo walks, the mesh's estimate converging as the mesh is refined."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.stats import norm

from lcw.analysis.mesh import Mesh, passage_estimate, sample_chain
from lcw.analysis.metastability import FallChain
from lcw.analysis.rimless_wheel import RimlessWheel
from lcw.errors import MetastabilityError

WHEEL = RimlessWheel(slope_sigma=0.015)
"""MFPT about 30 steps: cheap both ways."""


def integrated_step(wheel, omega, slope):
    """One step by integrating the inverted pendulum theta'' = (g / l) sin(theta) from theta = slope - alpha
    to slope + alpha, then the impact; None if the rate reaches zero first (the wheel rocks back)."""
    g_l = wheel.gravity / wheel.leg

    def ends(t, y):
        return y[0] - (slope + wheel.half_angle)

    def stops(t, y):
        return y[1]

    ends.terminal = stops.terminal = True
    stops.direction = -1
    sol = solve_ivp(
        lambda t, y: [y[1], g_l * math.sin(y[0])],
        (0.0, 20.0),
        [slope - wheel.half_angle, omega],
        events=(ends, stops),
        rtol=1e-12,
        atol=1e-12,
    )
    if sol.t_events[1].size:
        return None
    return math.cos(2.0 * wheel.half_angle) * sol.y_events[0][0][1]


@pytest.mark.parametrize("omega, slope", [(1.1, 0.08), (0.8, 0.05), (1.5, -0.05), (0.5, 0.5), (1.0, -0.45)])
def test_the_closed_form_map_is_the_integrated_pendulum(omega, slope):
    wheel = RimlessWheel()
    assert wheel.rate_after(omega, slope) == pytest.approx(integrated_step(wheel, omega, slope), rel=1e-8)


@pytest.mark.parametrize("slope", [0.08, 0.0, -0.05, -0.45])
def test_the_threshold_is_where_the_integrated_wheel_turns_back(slope):
    wheel = RimlessWheel()
    w = wheel.threshold(slope)
    assert w > 0.0
    assert wheel.rate_after(0.999 * w, slope) is None and integrated_step(wheel, 0.999 * w, slope) is None
    assert wheel.rate_after(1.001 * w, slope) is not None
    assert integrated_step(wheel, 1.001 * w, slope) is not None


def test_the_fixed_point_and_a_steep_slope():
    wheel = RimlessWheel()
    w = wheel.fixed_point()
    assert wheel.rate_after(w, wheel.slope) == pytest.approx(w, rel=1e-12)
    assert wheel.threshold(0.5) == 0.0  # the spoke starts past the vertical
    assert wheel.step([w], wheel.slope) == pytest.approx([w])


def exact_chain(wheel, mesh):
    """The chain of nearest-point snapping on ``mesh`` by the slope's normal distribution: the outcome
    rises with the slope, so each cell is an interval of slopes, and the fall the slopes below the
    threshold's."""
    v = mesh.points()[:, 0]
    a, g_l = wheel.half_angle, wheel.gravity / wheel.leg
    c, k = math.cos(2 * a), 4 * g_l * math.sin(a)
    edges = np.concatenate([[-np.inf], 0.5 * (v[1:] + v[:-1]), [np.inf]])
    falls_below = a - np.arccos(1.0 - v * v / (2.0 * g_l))  # threshold(slope) = v, for slope < alpha
    sine = ((edges[None, :] / c) ** 2 - (v * v)[:, None]) / k  # the slope of each edge from each point
    with np.errstate(invalid="ignore"):
        slopes = np.where(np.abs(sine) <= 1.0, np.arcsin(np.clip(sine, -1.0, 1.0)), np.sign(sine) * np.inf)
    slopes[:, 0], slopes[:, -1] = -np.inf, np.inf
    slopes = np.maximum(slopes, falls_below[:, None])
    cdf = norm.cdf((slopes - wheel.slope) / wheel.slope_sigma)
    T = np.zeros((v.size + 1, v.size + 1))
    T[-1, -1] = 1.0
    T[:-1, -1] = norm.cdf((falls_below - wheel.slope) / wheel.slope_sigma)
    T[:-1, :-1] = np.diff(cdf, axis=1)
    return FallChain(T)


def wheel_mesh(points):
    w = WHEEL.fixed_point()
    return Mesh.regular([0.6 * w], [points], origin=[w])


def test_the_mesh_estimate_converges_as_the_mesh_is_refined_to_the_walks():
    # Exact transition probabilities, so that only the mesh changes: each halving of the spacing changes the
    # estimates by at most half as much as the one before.
    w = WHEEL.fixed_point()
    estimates = []
    for points in (25, 49, 97, 193, 385):  # the spacing halved each time, omega* a mesh point
        mesh = wheel_mesh(points)
        chain = exact_chain(WHEEL, mesh)
        estimates.append((chain.mfpt, chain.expected_steps(points // 2)))
    changes = np.abs(np.diff(np.array(estimates), axis=0))
    assert np.all(changes[1:] <= 0.5 * changes[:-1]), estimates
    # the walks start at omega*: the chain's expected steps from there (1 / (1 - lambda_2) is the MFPT from
    # the quasi-stationary distribution, a little lower: 28.9 against 29.5 steps)
    walks = passage_estimate(WHEEL, [w], walks=5000, length=2000, seed=1)
    assert walks.falls == 5000
    assert walks.low <= estimates[-1][1] <= walks.high, (walks.describe(), estimates[-1])


def test_the_sampled_chain_is_the_exact_one():
    mesh, draws = wheel_mesh(15), 3000
    sampled = sample_chain(WHEEL, mesh, draws, seed=2).chain.matrix
    exact = exact_chain(WHEEL, mesh).matrix
    assert np.all(np.abs(sampled - exact) <= 5.0 * np.sqrt(exact * (1.0 - exact) / draws) + 1e-12)


def test_the_sampled_mesh_and_the_walks_agree():
    w = WHEEL.fixed_point()
    mesh = wheel_mesh(101)
    chain = sample_chain(WHEEL, mesh, 1000, seed=3)
    walks = passage_estimate(WHEEL, [w], walks=4000, length=2000, seed=4)
    from_orbit = chain.chain.expected_steps(int(mesh.snap([w])[0][0]))
    assert walks.low <= from_orbit <= walks.high, (walks.describe(), from_orbit)
    assert chain.outside.sum() == 0 and chain.residual == 0.0


def test_bad_wheels_are_refused():
    for field, value in (("leg", 0.0), ("half_angle", 1.0), ("slope_sigma", -0.1), ("gravity", math.nan)):
        with pytest.raises(MetastabilityError, match=field):
            RimlessWheel(**{field: value})
    with pytest.raises(MetastabilityError, match="downhill"):
        RimlessWheel().fixed_point(-0.01)
