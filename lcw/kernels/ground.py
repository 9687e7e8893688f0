"""The swing foot over a ground of blocks, in compiled code (the compiled integrator's guard on such a
ground, :mod:`lcw.sim.dopri_core`; the reference implementation is :class:`lcw.model.ground.LocalGround`).

The blocks within reach of the stance foot, relative to it, are packed in one array from index ``at``:
``n, b, x_0 .. x_{n-1}, H_0 .. H_n`` (:meth:`lcw.model.ground.LocalGround.kernel_args`): n edges, the
stance foot's block b, the edges and the heights. Block i is the column between its edges x_{i-1} and x_i
(block 0 unbounded behind, block n ahead) below its top H_i; a point's depth in a column is the smallest of
its height under the top and its distances from the two faces (positive inside, zero on the boundary,
negative outside).
"""

from __future__ import annotations

import math

from lcw.kernels import njit


@njit(cache=True, error_model="numpy")
def clearance(x, y, G, at, skip):  # noqa: ANN001, ANN201
    """Clearance (m) of the point (x, y) (m, relative to the stance foot) over the blocks packed in G from
    index ``at`` (module doc), block ``skip`` left out (-1: none): minus the largest depth over the
    columns; continuous, zero exactly on the surface (tops and faces), positive above it."""
    n = int(G[at])
    e0 = at + 2
    h0 = at + 2 + n
    best = -math.inf
    for i in range(n + 1):
        if i == skip:
            continue
        depth = G[h0 + i] - y
        if i > 0:
            depth = min(depth, x - G[e0 + i - 1])
        if i < n:
            depth = min(depth, G[e0 + i] - x)
        best = max(best, depth)
    return -best


@njit(cache=True, error_model="numpy")
def within_stance_block(x, depth, G, at):  # noqa: ANN001, ANN201
    """``depth`` (m; the stance block's own top term) limited by the distances of x (m) from the stance
    block's two faces: its column's depth with that top term (module doc)."""
    n = int(G[at])
    b = int(G[at + 1])
    e0 = at + 2
    if b > 0:
        depth = min(depth, x - G[e0 + b - 1])
    if b < n:
        depth = min(depth, G[e0 + b] - x)
    return depth


__all__ = ["clearance", "within_stance_block"]
