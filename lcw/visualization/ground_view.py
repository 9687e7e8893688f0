"""The ground in the MeshCat replay (:func:`draw_ground`): tiles of alternating shade, cut at the edges of a
ground of blocks and topped at their heights, so that the faces show."""

from __future__ import annotations

import math

import meshcat
import meshcat.geometry as mg
import numpy as np

from lcw.model.ground import Ground

SHADES = (0xB4ADA2, 0x8F887E)
"""The two shades of the replay's ground tiles."""
APRON_SHADE = 0xA29B91
THICKNESS = 0.04
"""The level ground's thickness in the replay (m); a ground of blocks reaches this far below its lowest."""
APRON = 40.0
"""Length of the plain aprons beyond the tiles (m), so that no end of the ground shows in the view."""


def _box(
    node: meshcat.Visualizer,
    x: tuple[float, float],
    y: tuple[float, float],
    z: tuple[float, float],
    shade: int,
) -> None:
    node.set_object(mg.Box([x[1] - x[0], y[1] - y[0], z[1] - z[0]]), mg.MeshLambertMaterial(color=shade))
    T = np.eye(4)
    T[:3, 3] = ((x[0] + x[1]) / 2, (y[0] + y[1]) / 2, (z[0] + z[1]) / 2)
    node.set_transform(T)


def shade(colour: int, height: float) -> int:
    """``colour`` (0xRRGGBB) lightened for a block above 0 and darkened below, by 3 % per cm (within -40 %
    and +30 %), so that the blocks' heights show from the replay's camera."""
    factor = min(max(1.0 + 3.0 * height, 0.6), 1.3)
    channels = [min(255, int(round(((colour >> s) & 0xFF) * factor))) for s in (16, 8, 0)]
    return (channels[0] << 16) | (channels[1] << 8) | channels[2]


def draw_ground(
    node: meshcat.Visualizer,
    ground: Ground | None,
    span: tuple[float, float],
    tile: float,
    across: tuple[float, float],
) -> None:
    """Tiles of alternating shade, ``tile`` m long, over the world x range ``span`` (m, widened to whole
    tiles), ``across`` = (near, far) y of the view (m), and a plain apron beyond each end, under ``node``.
    On level ground (``ground`` None or level) the tiles are :data:`THICKNESS` thick with their tops at 0;
    on a ground of blocks each tile is cut at the blocks' edges, each piece reaching from :data:`THICKNESS`
    below the lowest block up to its block's height, in a shade of its height (:func:`shade`)."""
    k0, k1 = math.floor(span[0] / tile), math.ceil(span[1] / tile)
    if ground is None or ground.level:
        for k in range(k0, k1):
            _box(
                node[f"tile{k - k0:04d}"],
                ((k * tile), (k + 1) * tile),
                across,
                (-THICKNESS, 0.0),
                SHADES[k % 2],
            )
        bottom, tops = -THICKNESS, (0.0, 0.0)
    else:
        bottom = min(ground.heights) - THICKNESS
        i = 0
        for k in range(k0, k1):
            lo, hi = k * tile, (k + 1) * tile
            cuts = [lo, *(e for e in ground.edges if lo < e < hi), hi]
            for a, b in zip(cuts[:-1], cuts[1:], strict=True):
                top = ground.height_at(0.5 * (a + b))
                _box(node[f"tile{i:05d}"], (a, b), across, (bottom, top), shade(SHADES[k % 2], top))
                i += 1
        tops = (ground.height_at(k0 * tile), ground.height_at(k1 * tile))
    _box(node["apron_back"], (k0 * tile - APRON, k0 * tile), across, (bottom, tops[0]), APRON_SHADE)
    _box(node["apron_front"], (k1 * tile, k1 * tile + APRON), across, (bottom, tops[1]), APRON_SHADE)


__all__ = ["APRON", "SHADES", "THICKNESS", "draw_ground", "shade"]
