"""A step that outlasts its plan: past the planned impact without a touchdown, the posture is held.

The RHC's plans end at the planned impact, on the controller's model of the ground. When the swing foot
reaches the ground later (a step down the controller was not told of, an uphill slope, a push that slowed
the step), the legs follow the plan's extrapolation
(:attr:`lcw.planning.TrackingSettings.end_fade`) and nothing holds the torso: a 2 cm step down
lands 98 ms late with the torso pitched on from 1.1 to 3.5 rad/s, and the trailing foot cannot lift off
after the impact. :class:`OverdueStep` asks for an instant ``delay`` s
past the planned impact and, if the step is still on, hands its rest to :class:`lcw.planning.virtual.PathLaw`
on the path that holds the posture it finds (:meth:`lcw.planning.virtual.OrbitPath.held`): the torso at its
angle and the swing leg turning back towards the vertical at ``retraction`` times the stance leg's rate
(swing-leg retraction, Hobbelen & Wisse 2008), so that the swing foot comes down to whatever ground is there
and the torso keeps its lean. The law's feedback is scaled to the RHC's contact limits, as the rescue's
(:class:`lcw.rhc.PathRescue`); the next step starts with an ordinary decision. A step that ends by its planned
impact never meets it: on the orbit nothing changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lcw.errors import check_fields
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.rhc.supervisors.base import NEVER, Outcome, Planner, Request, SupervisorBase, Watch


@dataclass(frozen=True)
class OverdueStep(SupervisorBase):
    """The posture held through a step that outlasts its plan (module doc).

    Attributes:
        delay: how long past the planned impact the step may go on before the posture is held (s), in
            (0, 0.05]: a touchdown that late is a touchdown on the plan. Sensor noise of 3e-3 rad / 3e-2
            rad/s delays the default's touchdowns by up to 6 ms (5 seeds, 30 steps each); the default 8 ms
            leaves those alone (with 2 ms the posture was held 7-11 times in each such walk, and one of them
            slipped in step 29) and still catches a 2 cm step down (with 2 ms, 3 cm).
        retraction: the swing leg's rate back towards the vertical, in units of the stance leg's rate, in
            [0, 5] (0: the swing leg holds its angle).
        frequency: natural frequency w of the outputs' critically damped error (rad/s), > 0.
        torque_limit: saturation of |u_i| (N m), > 0, or None: the plans' bound,
            :attr:`lcw.model.PhysicalLimits.u_max` of the controller's limits.
    """

    name: ClassVar[str] = "overdue"

    delay: float = 0.008
    retraction: float = 1.0
    frequency: float = 15.0
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        def number(x: object) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

        limit = self.torque_limit
        check_fields(
            self,
            {
                "delay": number(self.delay) and 0.0 < self.delay <= 0.05,
                "retraction": number(self.retraction) and 0.0 <= self.retraction <= 5.0,
                "frequency": number(self.frequency) and self.frequency > 0.0,
                "torque_limit": limit is None or (number(limit) and limit > 0.0),
            },
        )

    def overdue_delay(self) -> float:
        """:attr:`delay`: the instant past the planned impact at which :meth:`between` is asked."""
        return self.delay

    def watch(self) -> Watch:
        """:data:`lcw.rhc.supervisors.NEVER`: it acts at its own instant past the planned impact, where the
        simulator calls the controller anyway, never at a check instant."""
        return NEVER

    def between(self, rhc: Planner, *, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """Past the planned impact by :attr:`delay` or more, in a step no supervisor's law holds yet: the
        rest of the step under the held posture (module doc), logged in :attr:`lcw.rhc.RHCLog.overdue`."""
        s, model = rhc.state, rhc.model
        if s.law is None or s.rescue is not None or t < s.t_k + rhc.step_time + self.delay - 1e-9:
            return None
        limit = model.u_max if self.torque_limit is None else self.torque_limit
        path = OrbitPath.held(q, self.retraction)
        law = PathLaw(model.walker, path, self.frequency, limit, model.tracker)
        request = Request(t, np.asarray(q, float), np.asarray(dq, float), False, (q, dq))
        return Outcome(request, s, s.rescued(law), None, kept=False)
