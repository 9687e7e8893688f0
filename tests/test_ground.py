"""lcw.model.ground and lcw.kernels.ground: the ground of blocks, its builders, its JSON, and the swing foot's
clearance over it (the Python reference against the compiled kernel)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lcw.errors import DisturbanceError
from lcw.kernels.ground import clearance, within_stance_block
from lcw.model.ground import FLAT, ROUGH_START, Ground, rough_ground, step_edges

STAIRS = Ground((0.4, 0.9, 1.3), (0.0, 0.03, -0.02, 0.05))


def test_blocks_stand_between_their_edges():
    assert [STAIRS.height_at(x) for x in (-5.0, 0.0, 0.399, 0.4, 0.5, 0.9, 1.2999, 1.3, 40.0)] == [
        0.0,
        0.0,
        0.0,
        0.03,  # a point on an edge stands on the block to its right
        0.03,
        -0.02,
        -0.02,
        0.05,
        0.05,
    ]
    assert FLAT.level and not STAIRS.level and Ground((), (0.2,)).level


def test_step_edges_change_the_height_at_each_x():
    g = step_edges([(1.6, -0.02), (2.0, 0.05), (1.6, 0.01), (3.0, 0.0)])
    # two changes at 1.6 m add up, a change of 0 is no edge
    assert g.edges == (1.6, 2.0)
    assert g.heights == pytest.approx((0.0, -0.01, 0.04))
    assert step_edges([]) == FLAT


def test_rough_ground_is_flat_under_the_first_steps_and_repeats_with_its_seed():
    g = rough_ground(0.02, 0.25, seed=7, length=500.0)
    assert g.edges[0] == ROUGH_START and g.height_at(ROUGH_START - 1e-9) == 0.0
    np.testing.assert_allclose(np.diff(g.edges), 0.25, atol=1e-12)
    assert len(g.edges) == 2000 and g.edges[-1] == pytest.approx(ROUGH_START + 500.0 - 0.25)
    changes = np.diff(g.heights)
    # the height changes at the edges are N(0, sigma^2): 2000 draws put the sample std within 5 %
    assert abs(np.std(changes) / 0.02 - 1.0) < 0.05 and abs(np.mean(changes)) < 4 * 0.02 / math.sqrt(2000)
    assert (
        rough_ground(0.02, 0.25, seed=7, length=500.0) == g != rough_ground(0.02, 0.25, seed=8, length=500.0)
    )
    assert rough_ground(0.0, 0.5, length=2.0).heights == (0.0,) * 5


def test_grounds_add_and_cancelling_edges_go():
    g = step_edges([(1.0, 0.02)]).plus(step_edges([(1.0, -0.02), (2.0, 0.01)]))
    assert g == Ground((2.0,), (0.0, 0.01))
    rough = rough_ground(0.01, 0.3, seed=1, length=3.0)
    both = step_edges([(0.5, 0.02)]).plus(rough)
    for x in np.linspace(-1.0, 5.0, 61):
        assert both.height_at(x) == pytest.approx(rough.height_at(x) + (0.02 if x >= 0.5 else 0.0), abs=1e-15)


def test_json_both_ways():
    for g in (FLAT, STAIRS, rough_ground(0.01, seed=3, length=4.0)):
        assert Ground.from_json(json.loads(json.dumps(g.to_json()))) == g


@pytest.mark.parametrize(
    "make, field, message",
    [
        (lambda: Ground((1.0, 0.5), (0.0, 0.1, 0.2)), "ground", "edges must increase"),
        (lambda: Ground((1.0,), (0.0,)), "ground", "one height more than edges"),
        (lambda: Ground((math.nan,), (0.0, 0.1)), "ground", "finite numbers"),
        (lambda: Ground((1.0,), (0.0, 20.0)), "ground", "within"),
        (lambda: Ground.from_json({"edges_m": [1.0]}), "ground", "heights_m must be a list"),
        (lambda: Ground.from_json({"edges_m": [], "heights_m": [0], "x": 1}), "ground", "unknown keys x"),
        (lambda: step_edges([(0.0, 0.01)]), "step_edges", "X must be > 0 m"),
        (lambda: step_edges([(1.0, 0.3)]), "step_edges", "DH must be within"),
        (lambda: rough_ground(-0.01), "rough_ground", "sigma must be in"),
        (lambda: rough_ground(0.01, width=0.0), "block_width", "block width must be in"),
        (lambda: rough_ground(0.01, seed=-1), "ground_seed", "integer >= 0"),
    ],
)
def test_bad_grounds_name_their_field(make, field, message):
    with pytest.raises(DisturbanceError, match=message) as exc:
        make()
    assert exc.value.field == field


def test_clearance_is_zero_on_the_surface_and_signed_off_it():
    local = STAIRS.local(0.0, 0.0, 2.02)
    # over a top, away from higher neighbours: the height over it
    assert local.clearance(0.2, 0.05) == pytest.approx(0.05)
    assert local.clearance(1.1, -0.05) == pytest.approx(-0.03)
    # on the tops and on the faces (between the lower and the higher top)
    for x, y in [(0.2, 0.0), (0.6, 0.03), (1.1, -0.02), (0.4, 0.01), (0.9, 0.0), (1.3, 0.0), (1.3, 0.05)]:
        assert local.clearance(x, y) == pytest.approx(0.0, abs=1e-15)
    # in front of a face (below the higher top): the distance from it; behind it: in the block
    assert local.clearance(0.39, 0.01) == pytest.approx(0.01)
    assert local.clearance(0.41, 0.01) < 0.0


def test_the_kernel_is_the_reference(rng):
    for ground in (STAIRS, rough_ground(0.03, 0.2, seed=5, length=6.0)):
        for x0 in (0.0, 0.9, 2.35):
            local = ground.local(x0, ground.height_at(x0), 2.02)
            G = np.concatenate([[2.0, 0.0, 1e-9], local.kernel_args()])
            for _ in range(200):
                x, y = rng.uniform(-2.2, 2.2), rng.uniform(-0.1, 0.1)
                for skip in (-1, local.stance):
                    assert clearance(x, y, G, 3, skip) == local.clearance(x, y, skip)
                depth = rng.uniform(-0.1, 0.1)
                assert within_stance_block(x, depth, G, 3) == local.within_stance_block(x, depth)


def test_a_foot_on_the_surface_touches_a_top_or_a_face():
    local = STAIRS.local(0.0, 0.0, 2.02)
    assert local.contact(0.2, 0.0, 1e-9) == ("top", 0)
    assert local.contact(0.6, 0.03, 1e-9) == ("top", 1)
    assert local.contact(0.4, 0.01, 1e-9) == ("face", 0)  # the face of the higher block at 0.4 m
    assert local.contact(0.9, 0.01, 1e-9) == ("face", 1)  # the higher block is behind this edge
    assert local.contact(0.4, 0.03, 1e-9) == ("top", 1)  # the corner of the higher block
    assert local.contact(0.6, 0.035, 1e-3) == ("none", -1)
    # the blocks within reach, relative to a stance foot on the second block
    up = STAIRS.local(0.6, 0.03, 0.5)
    assert up.edges == pytest.approx((-0.2, 0.3)) and up.heights == pytest.approx((-0.03, 0.0, -0.05))
    assert up.stance == 1 and not up.level and STAIRS.local(10.0, 0.05, 2.0).level
