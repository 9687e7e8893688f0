"""The mesh of a step-to-step state and its chain: the points and their order, snapping (also on a few
directions of a larger state), the chain of given outcomes by hand, the chain of a stochastic map sampled
against its exact transition probabilities, and walks of maps that fall when they must."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.analysis.mesh import Mesh, chain_from_outcomes, sample_chain, sample_passages
from lcw.analysis.metastability import first_passage
from lcw.errors import MetastabilityError


def test_points_are_in_c_order_and_snap_to_themselves():
    mesh = Mesh.regular([1.0, 2.0], [3, 5])
    assert mesh.shape == (3, 5) and mesh.size == 15 and mesh.dim == 2
    points = mesh.points()
    np.testing.assert_allclose(points[:5, 0], -1.0)
    np.testing.assert_allclose(points[:5, 1], [-2.0, -1.0, 0.0, 1.0, 2.0])
    index, outside = mesh.snap(points)
    assert index.tolist() == list(range(15)) and not outside.any()


def test_snapping_takes_the_nearest_point_and_knows_the_edges():
    mesh = Mesh([[0.0, 1.0, 3.0]])
    index, outside = mesh.snap([[0.49], [0.51], [1.9], [2.1], [-0.49], [-0.51], [3.99], [4.01]])
    assert index.tolist() == [0, 1, 1, 2, 0, 0, 2, 2]
    assert outside.tolist() == [False, False, False, False, False, True, False, True]


def test_a_mesh_on_directions_of_a_larger_state():
    # A 1-D mesh along (1, 1) / scale in a 2-D state: an outcome is snapped by its weighted least-squares
    # coordinate, and its distance from the line is the residual.
    scale = np.array([1.0, 2.0])
    basis = np.array([[1.0], [2.0]])  # (1, 1) in scaled coordinates
    mesh = Mesh.regular([2.0], [5], origin=[10.0, 20.0], basis=basis, scale=scale)
    np.testing.assert_allclose(mesh.points()[3], [11.0, 22.0])
    x = np.array([[11.0 + 0.1, 22.0 - 0.2]])  # scaled offset (0.1, -0.1): orthogonal to the line
    np.testing.assert_allclose(mesh.project(x), [[1.0]], atol=1e-12)
    assert mesh.snap(x)[0].tolist() == [3]
    np.testing.assert_allclose(mesh.residual(x), [np.hypot(0.1, 0.1)], rtol=1e-12)


def test_the_chain_of_outcomes_by_hand():
    mesh = Mesh([[0.0, 1.0, 2.0]])
    outcomes = [
        [[0.1], [0.9], None, [1.2]],  # to 0, 1, fall, 1
        [[5.0], [1.0]],  # outside (snapped to 2, or a fall), 1
        [[2.0]],
    ]
    near = chain_from_outcomes(mesh, outcomes)
    np.testing.assert_allclose(
        near.chain.matrix,
        [[0.25, 0.5, 0.0, 0.25], [0.0, 0.5, 0.5, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
    )
    assert near.draws.tolist() == [4, 2, 1] and near.falls.tolist() == [1, 0, 0]
    assert near.outside.tolist() == [0, 1, 0] and near.residual == 0.0
    fall = chain_from_outcomes(mesh, outcomes, outside="fall")
    np.testing.assert_allclose(fall.chain.matrix[1], [0.0, 0.5, 0.0, 0.5])
    assert fall.as_dict()["outside"] == 1 and fall.as_dict()["draws"] == 7


class Contraction:
    """x' = c x + w, w uniform in (-h, h); a fall when |x'| > 1."""

    c, h = 0.6, 0.5

    def draw(self, rng):
        return rng.uniform(-self.h, self.h)

    def step(self, state, draw):
        x = self.c * float(state[0]) + draw
        return None if abs(x) > 1.0 else np.array([x])

    def exact(self, mesh):
        """The transition probabilities of nearest-point snapping, by the lengths of the intervals."""
        v = mesh.points()[:, 0]
        edges = np.concatenate([[-1.0], 0.5 * (v[1:] + v[:-1]), [1.0]])
        T = np.zeros((v.size + 1, v.size + 1))
        T[-1, -1] = 1.0
        for i, x in enumerate(v):
            lo, hi = self.c * x - self.h, self.c * x + self.h
            for j in range(v.size):
                T[i, j] = max(0.0, min(hi, edges[j + 1]) - max(lo, edges[j])) / (2 * self.h)
            T[i, -1] = 1.0 - T[i, :-1].sum()
        return T


def test_a_sampled_chain_has_the_exact_transition_probabilities():
    model, draws = Contraction(), 4000
    mesh = Mesh.regular([0.9], [7])
    sampled = sample_chain(model, mesh, draws, seed=5).chain.matrix
    exact = model.exact(mesh)
    tolerance = 5.0 * np.sqrt(exact * (1.0 - exact) / draws) + 1e-12
    assert np.all(np.abs(sampled - exact) <= tolerance)
    assert sample_chain(model, mesh, 10, seed=5).chain.matrix.tolist() == (
        sample_chain(model, mesh, 10, seed=5).chain.matrix.tolist()
    )


class Ladder:
    """Falls deterministically in its step ``k`` (from 1); ``k`` None: never."""

    def __init__(self, k):
        self.k = k

    def draw(self, rng):
        return rng.random()

    def step(self, state, draw):
        n = float(state[0]) + 1.0
        return None if self.k is not None and n >= self.k else np.array([n])


def test_walks_fall_when_the_map_falls():
    walked, fell = sample_passages(Ladder(3), [0.0], walks=4, length=10)
    assert walked.tolist() == [2] * 4 and fell.tolist() == [True] * 4
    assert first_passage(walked, fell).mfpt == 3.0
    walked, fell = sample_passages(Ladder(None), [0.0], walks=2, length=10)
    assert walked.tolist() == [10, 10] and not fell.any()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Mesh([]), "at least one axis"),
        (lambda: Mesh([[0.0, 0.0]]), "strictly increasing"),
        (lambda: Mesh([[0.0, 1.0]], basis=np.ones((3, 2))), "basis"),
        (lambda: Mesh([[0.0, 1.0], [0.0, 1.0]], basis=np.ones((3, 2))), "independent"),
        (lambda: Mesh([[0.0, 1.0]], origin=[0.0, 1.0]), "origin"),
        (lambda: Mesh([[0.0, 1.0]], scale=[0.0]), "scale"),
        (lambda: Mesh.regular([1.0], [0]), "points must be an integer"),
        (lambda: Mesh.regular([-1.0], [3]), "half width"),
        (lambda: chain_from_outcomes(Mesh([[0.0, 1.0]]), [[None]]), "one list per mesh point"),
        (lambda: chain_from_outcomes(Mesh([[0.0, 1.0]]), [[None], []]), "no outcome"),
        (lambda: chain_from_outcomes(Mesh([[0.0, 1.0]]), [[None], [[1.0, 2.0]]]), "states of size 1"),
        (lambda: chain_from_outcomes(Mesh([[0.0]]), [[None]], outside="wrap"), "outside must be"),
        (lambda: sample_chain(Contraction(), Mesh([[0.0]]), 0), "draws must be"),
        (lambda: sample_passages(Contraction(), [0.0], 2, 0), "length must be"),
    ],
)
def test_bad_meshes_and_outcomes_are_refused(make, message):
    with pytest.raises(MetastabilityError, match=message):
        make()
