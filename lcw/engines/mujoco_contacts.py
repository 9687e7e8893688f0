"""The contacts of the MuJoCo walker, as the engine's loop (:mod:`lcw.engines.mujoco_engine`) reads and
records them: the ground's forces on the feet at one instant (:class:`FootContacts`), the touchdown of the
swing foot (:class:`TouchdownDetector`), and what the compliant contact did in one step
(:class:`ContactRecord`, which the rigid model has none of).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lcw.engines.mujoco_model import MujocoWalker

if TYPE_CHECKING:  # MuJoCo is optional: imported only when a model is built
    from mujoco import MjData

OTHER = {"A": "B", "B": "A"}
"""The other physical leg of each."""


@dataclass(frozen=True)
class ContactRecord:
    """What the compliant contact did in one step (the rigid model has none of it).

    Attributes:
        touchdown: time of the touchdown that ends the step (s).
        impact_duration: from that touchdown until the landing foot stopped sinking (s).
        peak_normal_force: largest normal force on the landing foot during the impact (N).
        slip: largest sliding of the stance foot's contact point during the step, from its touchdown to the
            next (m): the displacement of the foot's centre less its rolling ``foot_radius * angle``.
        trailing_liftoff: time from the touchdown until the trailing foot left the ground (s), None if it had
            not left by the end of the impact (the swing telescope then lifts it).
        scuffs: contacts of the swing foot with the ground that were not a touchdown (foot behind the stance
            foot, or before it had left the ground after the step's start).
    """

    touchdown: float
    impact_duration: float
    peak_normal_force: float
    slip: float
    trailing_liftoff: float | None
    scuffs: int

    def to_json(self) -> dict[str, float | int | None]:
        """The JSON entry (SI units)."""
        return {
            "touchdown": self.touchdown,
            "impact_duration": self.impact_duration,
            "peak_normal_force": self.peak_normal_force,
            "slip": self.slip,
            "trailing_liftoff": self.trailing_liftoff,
            "scuffs": self.scuffs,
        }


class FootContacts:
    """The ground's contact forces on the two feet of a MuJoCo walker at one instant.

    Attributes:
        force: per physical leg ("A", "B"), the world (F_x, F_z) on its foot (N), summed over its contacts;
            None when the foot does not touch the ground.
        side: per leg, whether the foot touches a block's side face: a contact whose normal is more than 45
            deg from the vertical (a block's face or the rounded-off part of its top edge; never on a plane).
        top: per leg, the height (m) of the highest block whose top the foot touches (None: no top).
    """

    def __init__(self, mw: MujocoWalker, data: MjData) -> None:
        mj = mw.mujoco
        self.force: dict[str, np.ndarray | None] = {"A": None, "B": None}
        self.side = {"A": False, "B": False}
        self.top: dict[str, float | None] = {"A": None, "B": None}
        f6 = np.zeros(6)
        for i in range(data.ncon):
            g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
            block = g1 if g1 in mw.ground_geoms else g2
            for leg, geom in mw.foot_geom.items():
                if geom in (g1, g2) and block in mw.ground_geoms and block != geom:
                    normal = data.contact.frame[i][:3]
                    if abs(normal[2]) < abs(normal[0]):
                        self.side[leg] = True
                    else:
                        height, seen = mw.ground_geoms[block], self.top[leg]
                        self.top[leg] = height if seen is None else max(height, seen)
                    mj.mj_contactForce(mw.model, data, i, f6)
                    F = f6[:3] @ data.contact.frame[i].reshape(3, 3)  # on geom2, from geom1
                    F = F if geom == g2 else -F
                    prev = self.force[leg]
                    self.force[leg] = F[[0, 2]] if prev is None else prev + F[[0, 2]]

    def touching(self, leg: str) -> bool:
        """The foot of ``leg`` touches the ground."""
        return self.force[leg] is not None

    def on(self, leg: str) -> np.ndarray:
        """(F_x, F_z) on the foot of ``leg`` (N), zero without contact."""
        f = self.force[leg]
        return np.zeros(2) if f is None else f


class TouchdownDetector:
    """The touchdown of the swing foot: a new contact with the ground, after the foot has left it since the
    step's start, with the foot ahead of the stance foot. A contact that is not one (the foot behind the
    stance foot, or touching again before it has left the ground) is counted as a scuff.

    Attributes:
        lifted: the swing foot has been off the ground since the step's start (or the last scuff).
        scuffs: the scuffs of this step.
    """

    def __init__(self, lifted: bool = False) -> None:
        self.lifted, self.scuffs = lifted, 0

    def update(self, touching: bool, ahead: bool) -> bool:
        """True at the touchdown, for the swing foot's contact now (``touching``) and its place (``ahead`` of
        the stance foot)."""
        if not touching:
            self.lifted = True
            return False
        if self.lifted and ahead:
            return True
        if self.lifted:
            self.scuffs += 1
        self.lifted = False
        return False


__all__ = ["ContactRecord", "FootContacts", "TouchdownDetector"]
