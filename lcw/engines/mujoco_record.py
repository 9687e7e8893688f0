"""The per-tick record of a MuJoCo run (:mod:`lcw.engines.mujoco_engine`), turned into a
:class:`lcw.sim.Trajectory`."""

from __future__ import annotations

import numpy as np

from lcw.sim import Trajectory


class TickRecord:
    """The per-tick record of a MuJoCo run (module doc), turned into a :class:`lcw.sim.Trajectory`: the ticks
    done in Python one by one, those done compiled in blocks (:mod:`lcw.engines.mujoco_ticks`)."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self.blocks: list[tuple[np.ndarray, ...]] = []

    def add(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        u: np.ndarray,
        f: np.ndarray,
        step: int,
        foot_x: float,
        rho: tuple[float, float],
        foot_y: float = 0.0,
    ) -> None:
        self.rows.append((t, q, dq, u, f, step, foot_x, rho, foot_y))

    def add_block(self, rows: np.ndarray, steps: np.ndarray, foot_y: float = 0.0) -> None:
        """Compiled ticks: rows (n, :data:`lcw.engines.mujoco_ticks.ROW`) and their steps (n,), all on a
        stance foot at height ``foot_y`` (m)."""
        self._flush()
        r = rows.copy()
        self.blocks.append(
            (
                r[:, 0],
                r[:, 1:4],
                r[:, 4:7],
                r[:, 7:9],
                r[:, 9:11],
                steps.copy(),
                r[:, 11],
                r[:, 12:14],
                np.full(len(r), foot_y),
            )
        )

    def _flush(self) -> None:
        if self.rows:
            cols = list(zip(*self.rows, strict=True))
            self.blocks.append(
                (
                    np.array(cols[0]),
                    np.array(cols[1]),
                    np.array(cols[2]),
                    np.array(cols[3]),
                    np.array(cols[4]),
                    np.array(cols[5], dtype=int),
                    np.array(cols[6]),
                    np.array(cols[7]),
                    np.array(cols[8]),
                )
            )
            self.rows = []

    def trajectory(self) -> Trajectory:
        self._flush()
        if not self.blocks:
            z = np.zeros((0, 3))
            return Trajectory(
                np.zeros(0),
                z,
                z,
                np.zeros((0, 2)),
                np.zeros((0, 2)),
                np.zeros(0, dtype=int),
                np.zeros(0),
                np.zeros((0, 2)),
                np.zeros(0),
            )
        return Trajectory(*(np.concatenate(col) for col in zip(*self.blocks, strict=True)))
