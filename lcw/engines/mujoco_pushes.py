"""Pushes on the MuJoCo engine: each push (a :class:`lcw.sim.VelocityJump` with its point and impulse, as
:meth:`lcw.analysis.disturbances.Push.jump` makes it) acts as a constant force over a short window.

lcw's rigid simulator jumps the velocity by the push's impulse P (N s) in an instant. MuJoCo's contacts are
compliant, so an instantaneous jump has no meaning there; instead the engine applies the force
``F = P / window`` through MuJoCo's applied forces (``mjData.xfrc_applied``) on the pushed body, for
:data:`PUSH_WINDOW` s rounded to whole control ticks (at least one): the torso body for "torso" (at its centre
of mass, the torso mass point of :func:`lcw.analysis.disturbances.point_position`), the hip body for "hip"
(at the hip joint; a force off a body's centre of mass gets its moment, so that it acts at the point). The
force times the window's length is the impulse exactly.

The window starts at the first control tick at or after the push's time after the actual start of its step
(step 0 starts at the run's start, step k at the touchdown that ends step k - 1, the start of
:class:`lcw.sim.StepRecord`), the timing rule of lcw's simulator; a push whose step ends sooner does not act.
A window runs to its end once begun, even across a touchdown, so the whole impulse is delivered unless the
run ends first. Over the window MuJoCo is stepped one of its steps at a time and the ground's impulse on the
feet (the stance foot's alone in single support) is summed at each, from the contact forces MuJoCo applied
in that step.

A run with pushes runs every tick in Python: the compiled ticks (:mod:`lcw.engines.mujoco_ticks`) know
neither the windows nor the applied forces, and turning them off is the simplest way that is right.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from lcw.engines.mujoco_contacts import FootContacts
from lcw.engines.mujoco_model import MujocoWalker
from lcw.errors import EngineError
from lcw.sim import JumpRecord, VelocityJump

if TYPE_CHECKING:  # MuJoCo is optional: imported only when a model is built
    from mujoco import MjData

PUSH_WINDOW = 0.005
"""How long the MuJoCo engine applies a push's force (s), rounded to whole control ticks: short against a
step (about 0.8 s) and the walker's motion, long against MuJoCo's step (1 ms ticks by default)."""


def _jumps(jumps: tuple[VelocityJump, ...]) -> None:
    for i, j in enumerate(jumps):
        if j.point is None or j.impulse is None:
            raise EngineError(
                f"SimulationOptions.jumps[{i}] has no point and impulse: the MuJoCo engine applies a push "
                "as a force, and a velocity jump given only as a function of the state has none (make it "
                "with lcw.analysis.disturbances.Push.jump, or use the rigid engine)"
            )


@dataclass
class _Window:
    """A push's force being applied."""

    index: int
    step: int
    t: float
    q: np.ndarray
    dq: np.ndarray
    body: int
    point: str
    force: np.ndarray  # (F_x, F_z) in MuJoCo's frame (N)
    ticks: int  # ticks to go
    done: int = 0  # ticks done
    ground: np.ndarray = field(default_factory=lambda: np.zeros(2))


class PushForces:
    """The pushes of one MuJoCo run (module doc).

    Args:
        mw: the MuJoCo walker; jumps: the run's :attr:`lcw.sim.SimulationOptions.jumps`, each with its point
            and impulse (else :class:`lcw.errors.EngineError`).

    Attributes:
        ticks: control ticks per window.
        window: the window (s), a whole number of ticks.
        force_scale: 1 / window (1/s), the force per unit impulse.
        records: the applied pushes, as :class:`lcw.sim.JumpRecord` (``t`` the window's start, ``dq_after``
            at its end, ``window`` and the measured ``ground_impulse``), in the order their windows ended.
    """

    def __init__(self, mw: MujocoWalker, jumps: tuple[VelocityJump, ...]) -> None:
        _jumps(jumps)
        self.mw, self.jumps = mw, jumps
        tick = mw.settings.tick
        self.ticks = max(1, int(round(PUSH_WINDOW / tick)))
        self.window = self.ticks * tick
        self.force_scale = 1.0 / self.window
        self.pending = sorted(range(len(jumps)), key=lambda i: (jumps[i].step, jumps[i].time))
        self.active: list[_Window] = []
        self.records: list[JumpRecord] = []

    @property
    def idle(self) -> bool:
        """No push to come and none acting."""
        return not self.pending and not self.active

    def tick(self, data: MjData, k: int, t: float, t_step: float, q: np.ndarray, dq: np.ndarray) -> None:
        """At the control tick at ``t`` (s) of step ``k``, which started at ``t_step`` (s), with the measured
        state (q, dq): close the windows that are over (their ``dq_after`` is ``dq``), open those whose time
        has come, and set ``data.xfrc_applied`` for the tick. A push of an earlier step is dropped."""
        for w in [w for w in self.active if w.ticks == 0]:
            self.active.remove(w)
            self._record(w, dq)
        self.pending = [i for i in self.pending if self.jumps[i].step >= k]
        while self.pending:
            j = self.jumps[self.pending[0]]
            if j.step != k or t < t_step + j.time - 1e-9:
                break
            assert j.point is not None and j.impulse is not None  # checked by _jumps
            body = self.mw.torso_body if j.point == "torso" else self.mw.hip_body
            force = np.asarray(j.impulse, dtype=float) * self.force_scale
            self.active.append(
                _Window(self.pending.pop(0), k, t, q.copy(), dq.copy(), body, j.point, force, self.ticks)
            )
        self._apply(data)

    def _apply(self, data: MjData) -> None:
        xfrc = data.xfrc_applied
        for body in (self.mw.torso_body, self.mw.hip_body):
            xfrc[body] = 0.0
        for w in self.active:
            if w.ticks == 0:
                continue
            f = np.array([w.force[0], 0.0, w.force[1]])
            point = data.xipos[w.body] if w.point == "torso" else data.xpos[w.body]
            xfrc[w.body, :3] += f
            xfrc[w.body, 3:] += np.cross(point - data.xipos[w.body], f)

    def step(self, data: MjData) -> None:
        """Step MuJoCo over one control tick: in one call without a window acting, else one MuJoCo step at a
        time, adding the ground's impulse on the feet in each to the acting windows."""
        mw, s = self.mw, self.mw.settings
        live = [w for w in self.active if w.ticks > 0]
        if not live:
            mw.mujoco.mj_step(mw.model, data, nstep=s.substeps)
            return
        for _ in range(s.substeps):
            mw.mujoco.mj_step(mw.model, data)
            contacts = FootContacts(mw, data)  # the contact forces MuJoCo applied over that step
            f = contacts.on("A") + contacts.on("B")
            for w in live:
                w.ground += f * s.timestep
        for w in live:
            w.ticks -= 1
            w.done += 1

    def close(self, data: MjData, dq: np.ndarray) -> None:
        """The run ends: record the windows still acting with the ticks they did (``dq`` the last measured
        velocity, rad/s) and clear the applied forces."""
        for w in self.active:
            if w.done:
                self._record(w, dq)
        self.active = []
        for body in (self.mw.torso_body, self.mw.hip_body):
            data.xfrc_applied[body] = 0.0

    def _record(self, w: _Window, dq: np.ndarray) -> None:
        self.records.append(
            JumpRecord(
                w.index,
                w.step,
                w.t,
                w.q,
                w.dq,
                np.asarray(dq, dtype=float).copy(),
                w.done * self.mw.settings.tick,
                w.ground.copy(),
            )
        )


__all__ = ["PUSH_WINDOW", "PushForces"]
