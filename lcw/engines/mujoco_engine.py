"""The controller in the loop on MuJoCo: any :class:`lcw.sim.Controller` walks the MuJoCo walker of
:mod:`lcw.engines.mujoco_model`, with the same step records and trajectory as lcw's rigid simulator.

At every control tick (``MujocoSettings.control_rate``) the engine

1. reads MuJoCo's state and maps it to the paper's coordinates with the stance leg of the contacts (the leg
   whose foot touched down last);
2. detects the touchdown (:class:`lcw.engines.TouchdownDetector`, on the contacts of
   :mod:`lcw.engines.mujoco_contacts`): a new contact of the swing foot (after it has left the ground) ahead
   of the stance foot; the legs are relabeled there (eq. 8);
3. calls the controller as lcw's simulator does: ``update`` at each decision instant (at the first tick at
   or after it, with the instant's time), ``torque`` at every tick, held over the tick's MuJoCo steps;
   ``start_step`` with the measured, relabeled state once the impact is over (and, if the controller has
   one, ``touchdown`` at the touchdown with the last state before it, e.g.
   :meth:`lcw.rhc.RHCController.touchdown`);
4. sets the telescope servos: the stance leg at full length, the swing leg retracted by the clearance the
   engine keeps (:class:`lcw.engines.SwingClearance`): computed from the measured joint state, it holds the
   swing foot above a clearance profile until the foot reaches the planned step length (``step_angle``, the
   orbit's), and gives the full length from there, so that the foot lands on a full-length leg where the
   controller planned its touchdown.

The impact is not instantaneous: it lasts from the touchdown until the landing foot stops sinking into the
ground (slower than ``rest_speed``), and at least the impact law's ``min_duration``. Meanwhile the hip torques
are those of ``MujocoSettings.impact_law`` (:mod:`lcw.engines.impact_law`: by default a servo of the torso
and the new swing leg to the post-impact state of the controller's rigid impact map), clamped to ``u_max``;
then the next step starts, with its post-impact state measured. A step's duration is from touchdown to
touchdown, so it includes the impact: the controller's step starts at the impact's end.

Each :class:`lcw.sim.StepRecord` has the pre-impact state of the tick before the touchdown, the state
measured at the end of the impact as the post-impact state, the impulse of the ground on the landing foot
over the impact (N s), and the contact forces that MuJoCo computed on the stance foot; the
:class:`lcw.engines.ContactRecord` of each step has what the rigid model does not have (impact duration, peak
force, slip). The run ends with a status like the rigid simulator's: "fell" (hip below
``SimulationOptions.min_hip_height`` or torso below the hip), "no_impact" (no touchdown within
``max_step_time``), "slipped" (a stance foot slid farther than ``max_slip``), "lifted_off" (no foot on the
ground for longer than ``max_flight``), "diverged" (MuJoCo's state not finite, or its accelerations unstable),
and on a ground of blocks (``SimulationOptions.ground``, built into the MuJoCo model as boxes) "tripped": the
swing foot touched a block's side face during its swing (a contact normal more than 45 deg from the vertical,
:class:`lcw.engines.FootContacts`). The records carry the stance foot's block height and each touchdown's
height change (the block whose top the landing foot touched), the hip's height is measured from the stance
foot's block. Pushes (``SimulationOptions.jumps``) act as constant forces over a short window
(:mod:`lcw.engines.mujoco_pushes`); a run with pushes does every tick in Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from lcw.engines.impact_law import ImpactPhase
from lcw.engines.mujoco_contacts import OTHER, ContactRecord, FootContacts, TouchdownDetector
from lcw.engines.mujoco_model import MujocoSettings, MujocoWalker
from lcw.engines.mujoco_pushes import PushForces
from lcw.engines.mujoco_record import TickRecord
from lcw.engines.mujoco_ticks import CompiledTicks
from lcw.errors import EngineError
from lcw.model.ground import FLAT, Ground
from lcw.model.walker import Walker
from lcw.sim import Controller, SimulationOptions, SimulationResult, StepRecord


def simulate_mujoco(
    mujoco_walker: MujocoWalker,
    controller: Controller,
    q0: ArrayLike,
    dq0: ArrayLike,
    steps: int,
    step_angle: float,
    options: SimulationOptions | None = None,
    on_step: Callable[[StepRecord], bool | None] | None = None,
    model: Walker | None = None,
) -> SimulationResult:
    """Walk ``steps`` steps on MuJoCo from the single-support state (q0, dq0), leg A in stance at the origin
    (module doc).

    Args:
        step_angle: the stance angle at the planned touchdowns (rad), in (0, pi/2): the swing leg is at full
            length once its foot is ``2 r sin(step_angle)`` ahead of the stance foot
            (:class:`lcw.engines.SwingClearance`).
        options: ``max_step_time`` and ``min_hip_height`` as for lcw's simulator; ``jumps`` (pushes) act as
            forces over a short window (:mod:`lcw.engines.mujoco_pushes`; a jump without its point and
            impulse is an error), in ``result.jumps`` when they acted; the contact checks are MuJoCo's
            physics here, and ``mu`` is ``MujocoSettings.mu``; ``ground`` must be the MuJoCo walker's
            (:attr:`MujocoWalker.ground`).
        on_step: called with each step's record as soon as its impact is over; True ends the run.
        model: the controller's rigid model, which the impact law uses (default: ``mujoco_walker.walker``).
    """
    opts = options or SimulationOptions()
    if steps < 0:
        raise EngineError(f"steps must be >= 0, got {steps}")
    if opts.ground != mujoco_walker.ground:
        raise EngineError(
            "SimulationOptions.ground is not the ground of the MuJoCo model: build the model on it, "
            "MujocoWalker(walker, settings, ground)"
        )
    if not (isinstance(step_angle, (int, float)) and 0.0 < step_angle < math.pi / 2):
        raise EngineError(f"step_angle must be in (0, pi/2) rad, got {step_angle!r} rad")
    q = np.asarray(q0, dtype=float).copy()
    dq = np.asarray(dq0, dtype=float).copy()
    if q.shape != (3,) or dq.shape != (3,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
        raise EngineError(f"initial state must be two finite 3-vectors, got q0={q0!r}, dq0={dq0!r}")
    pushes = PushForces(mujoco_walker, opts.jumps) if opts.jumps else None
    loop = _Loop(mujoco_walker, controller, step_angle, opts, on_step, model or mujoco_walker.walker, pushes)
    return loop.run(q, dq, steps)


class _Loop:
    """One run of :func:`simulate_mujoco`: the tick loop and its bookkeeping."""

    def __init__(
        self,
        mw: MujocoWalker,
        controller: Controller,
        step_angle: float,
        opts: SimulationOptions,
        on_step: Callable[[StepRecord], bool | None] | None,
        model: Walker,
        pushes: PushForces | None = None,
    ) -> None:
        self.pushes, self.stance = pushes, "A"
        self.mw, self.controller, self.opts, self.on_step = mw, controller, opts, on_step
        self.r, self.rho_max = mw.walker.params.r, mw.walker.telescope_retraction
        self.length = 2.0 * self.r * math.sin(step_angle)  # the planned step length (m)
        self.model = model
        self.mj, self.s = mw.mujoco, mw.settings
        self.data = mw.new_data()
        self.run_rows = TickRecord()
        self.records: list[StepRecord] = []
        self.contacts: list[ContactRecord] = []
        self.stats = {"mujoco_steps": 0, "control_ticks": 0, "decisions": 0, "compiled_ticks": 0}
        self.ticks: CompiledTicks | None = None
        self.foot_y = mw.ground.height_at(0.0)  # the stance foot's block height (m)

    # ------------------------------------------------------------------ measurements
    def _site(self, leg: str) -> np.ndarray:
        return self.data.site_xpos[self.mw.foot_site[leg]][[0, 2]].copy()

    def _site_velocity(self, leg: str) -> np.ndarray:
        v = np.zeros(6)
        self.mj.mj_objectVelocity(
            self.mw.model, self.data, self.mj.mjtObj.mjOBJ_SITE, self.mw.foot_site[leg], v, 0
        )
        return v[[3, 5]]

    def _rolling(self, leg: str, q1: float) -> float:
        """Foot centre x less its rolling: constant while the stance foot rolls without sliding (m)."""
        return float(self._site(leg)[0] - self.s.foot_radius * q1)

    def _at_rest(self, leg: str, q1: float) -> bool:
        """The landing foot has stopped: its contact point slides slower than ``rest_speed`` and it no longer
        sinks faster than that (the centre of a rolling sphere moves at ``foot_radius`` times its rate)."""
        v = self._site_velocity(leg)
        dq1 = float(self.mw.paper_state(self.data, leg)[1][0])
        return abs(v[0] - self.s.foot_radius * dq1) < self.s.rest_speed and v[1] > -self.s.rest_speed

    def _retraction(self) -> dict[str, float]:
        return {leg: float(self.data.qpos[self.mw.qpos[self.mw.telescope[leg]]]) for leg in ("A", "B")}

    def _ahead(self, q: np.ndarray) -> float:
        """The swing foot's distance ahead of the stance foot on full-length legs (m)."""
        return self.r * (math.sin(q[0]) - math.sin(q[1]))

    def planned_length(self, t: float) -> float:
        """The step length the controller plans at t (m): the swing foot's distance ahead at the end of its
        law's leg reference (``end_legs``, e.g. :meth:`lcw.planning.TrackingLaw.end_legs`: the RHC's free step
        end moves it), or, for a law without one, the orbit's ``2 r sin(step_angle)``."""
        law_of = getattr(self.controller, "law", None)
        law = law_of(t) if callable(law_of) else None
        end_legs = getattr(law, "end_legs", None)
        if callable(end_legs):
            z = end_legs()
            length = self.r * (math.sin(z[0]) - math.sin(z[1]))
            if length > 0.0:
                return length
        return self.length

    def _swing(self, t: float, q: np.ndarray, dq: np.ndarray, stance: str, start: float) -> float:
        """The swing telescope's command (m): the clearance the engine keeps (:class:`SwingClearance`) up
        to the planned step length, in a step that started with the swing foot ``start`` (m) ahead of the
        stance foot."""
        rho_stance = float(self.data.qpos[self.mw.qpos[self.mw.telescope[stance]]])
        length = self.planned_length(t)
        return self.s.retraction.retraction(q, dq, rho_stance, start, length, self.r, self.rho_max)

    def _fell(self) -> str | None:
        hip = self.data.xpos[self.mw.hip_body][2] - self.foot_y
        torso = self.data.xipos[self.mw.torso_body][2] - self.foot_y
        if hip < self.opts.min_hip_height:
            return f"hip below {self.opts.min_hip_height:.2f} m"
        if torso < hip:
            return "torso below the hip"
        return None

    # ------------------------------------------------------------------ the compiled ticks
    def _compiled(
        self, loop: tuple[float, ...], k: int, stance: str, detector: TouchdownDetector, start: float
    ) -> tuple[bool, int, np.ndarray] | None:
        """The plain ticks from the loop's state ``loop`` compiled (:meth:`CompiledTicks.run`), recorded and
        counted: (the rows were full, ticks done, the loop's state after them); None if the controller's law
        has no compiled form. The detector is updated."""
        assert self.ticks is not None  # called only with compiled ticks
        out = self.ticks.run(self.controller, loop, k, stance, detector, start, self.planned_length(loop[0]))
        if out is None:
            if self.ticks.raw is None:
                self.ticks = None
            return None
        full, state, ints, rows, steps = out
        if len(rows):
            self.run_rows.add_block(rows, steps, self.foot_y)
        for key, value in (("decisions", ints[5]), ("mujoco_steps", ints[6]), ("control_ticks", ints[7])):
            self.stats[key] += int(value)
        self.stats["compiled_ticks"] += int(ints[7])
        return full, len(rows), state

    # ------------------------------------------------------------------ the loop
    def finish(self, status: str, message: str) -> SimulationResult:
        jumps = []
        if self.pushes is not None:
            self.pushes.close(self.data, self.mw.paper_state(self.data, self.stance)[1])
            jumps = self.pushes.records
        return SimulationResult(
            status,
            message,
            self.records,
            self.run_rows.trajectory(),
            [],
            self.stats,
            jumps,
            engine="mujoco",
            contacts=self.contacts,
        )

    def run(self, q: np.ndarray, dq: np.ndarray, steps: int) -> SimulationResult:
        mj, mw, s, d, ctrl = self.mj, self.mw, self.s, self.data, self.controller
        mw.set_state(d, q, dq)
        stance, k = "A", 0
        t = 0.0
        ctrl.start_step(t, q, dq)
        motors = mw.motor_commands(np.asarray(ctrl.torque(t, q, dq), dtype=float), stance)
        for leg in ("A", "B"):
            d.ctrl[mw.motor[leg]] = motors[leg]
        mw.settle(d)
        start = self._ahead(q)  # where the swing foot started the step (m, ahead of the stance foot)
        t_dec = t_step = 0.0  # the last decision instant, the step's start (its touchdown)
        q_start, dq_start = q.copy(), dq.copy()
        foot_x = float(self._site("A")[0])
        slip_ref, slip = self._rolling("A", q[0]), 0.0
        min_fn, max_ratio, max_u = math.inf, 0.0, np.zeros(2)
        detector, flight = TouchdownDetector(), 0.0
        impact: dict | None = None  # the impact in progress: touchdown time, pre state, impulse, peak force
        phase: ImpactPhase | None = None  # the impact law's torques meanwhile
        prev = (q.copy(), dq.copy())
        if steps == 0:
            return self.finish("walking", "took 0 steps")
        # the compiled ticks know no blocks (no trip on a face, no stance foot above the floor) and no pushes
        if s.compiled_ticks and mw.ground == FLAT and self.pushes is None:
            self.ticks = CompiledTicks(mw, d, self.opts, self.length)
        while True:
            if impact is None and self.ticks is not None:
                loop = (t, t_dec, t_step, flight, min_fn, max_ratio, *max_u, slip, slip_ref)
                ran = self._compiled(loop, k, stance, detector, start)
                if ran is not None:
                    full, n, state = ran
                    if n:
                        t, t_dec, flight, min_fn, max_ratio = (float(x) for x in state[[0, 1, 3, 4, 5]])
                        max_u, slip = state[6:8].copy(), float(state[8])
                        prev = (state[10:13].copy(), state[13:16].copy())
                        motors = {"A": float(state[16]), "B": float(state[17])}
                    if full:
                        continue
            q, dq = mw.paper_state(d, stance)
            if (
                not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq)))
                or d.warning[mj.mjtWarning.mjWARN_BADQACC].number
            ):
                return self.finish("diverged", f"step {k}: MuJoCo's state diverged at t = {t:.4f} s")
            fell = self._fell()
            if fell is not None:
                return self.finish(
                    "fell", f"step {k}: fell ({fell}) at t = {t:.4f} s, q = {np.round(q, 4).tolist()} rad"
                )
            contacts = FootContacts(mw, d)
            swing = OTHER[stance]
            flight = 0.0 if contacts.touching("A") or contacts.touching("B") else flight + s.tick
            if flight > s.max_flight:
                return self.finish(
                    "lifted_off", f"step {k}: no foot on the ground for {flight:.3f} s at t = {t:.4f} s"
                )
            if impact is None and contacts.side[swing]:
                x, z = self._site(swing)
                return self.finish(
                    "tripped",
                    f"step {k}: the swing foot struck a block's side face at x = {x:.4f} m, its centre "
                    f"{z - self.foot_y:.4f} m above the stance foot's block, at t = {t:.4f} s",
                )
            if t - t_step > self.opts.max_step_time:
                what = "no touchdown" if impact is None else "the landing foot did not come to rest"
                return self.finish("no_impact", f"step {k}: {what} within {self.opts.max_step_time} s")
            if impact is None:
                if detector.update(contacts.touching(swing), self._site(swing)[0] > self._site(stance)[0]):
                    step_length = float(self._site(swing)[0] - foot_x)
                    impact = {
                        "t": t,
                        "pre": prev,
                        "impulse": np.zeros(2),
                        "peak": 0.0,
                        "liftoff": None,
                        "length": step_length,
                        "foot_x": foot_x,
                        "foot_y": self.foot_y,
                        "slip": slip,
                        "scuffs": detector.scuffs,
                        "stats": (min_fn, max_ratio, max_u),
                    }
                    stance, swing = swing, stance
                    q, dq = mw.paper_state(d, stance)
                    start = self._ahead(q)
                    foot_x = float(self._site(stance)[0])
                    top = contacts.top[stance]
                    self.foot_y = mw.ground.height_at(foot_x) if top is None else top
                    impact["landing"] = self.foot_y
                    slip_ref, slip = self._rolling(stance, q[0]), 0.0
                    min_fn, max_ratio, max_u = math.inf, 0.0, np.zeros(2)
                    k += 1
                    t_step = t
                    held = np.array([motors[stance], motors[swing]])
                    phase = s.impact_law.begin(self.model, t, *prev, held, bound=s.u_max)
                    seen = getattr(ctrl, "touchdown", None)
                    if callable(seen):  # the impact lasts: a controller may learn from it
                        seen(t, *prev)
            if impact is not None:
                assert phase is not None  # begun with the impact
                f = contacts.on(stance)
                impact["impulse"] += f * s.tick
                impact["peak"] = max(impact["peak"], float(f[1]))
                if impact["liftoff"] is None and not contacts.touching(swing):
                    impact["liftoff"] = t - impact["t"]
                if self._at_rest(stance, q[0]) and t - impact["t"] >= phase.min_duration - 1e-9:  # it is over
                    stop = self._end_impact(impact, stance, t, q, dq, k, q_start, dq_start)
                    if stop is not None:
                        return stop
                    impact = None
                    if k >= steps:
                        return self.finish("walking", f"took {steps} steps")
                    ctrl.start_step(t, q, dq)
                    t_dec = t
                    q_start, dq_start = q.copy(), dq.copy()
                    detector = TouchdownDetector(lifted=not contacts.touching(swing))
            if impact is None:
                t_next = ctrl.next_update(t_dec)
                while t_next is not None and t_dec < t_next <= t + 1e-9:
                    ctrl.update(t_next, q, dq)
                    self.stats["decisions"] += 1
                    t_dec, t_next = t_next, ctrl.next_update(t_next)
                u = np.asarray(ctrl.torque(t, q, dq), dtype=float)
                if u.shape != (2,) or not np.all(np.isfinite(u)):
                    raise EngineError(
                        f"the controller's torque at t = {t:.4f} s is not two finite numbers: {u!r}"
                    )
                motors = mw.motor_commands(u, stance)
            else:
                assert phase is not None  # begun with the impact
                u = np.asarray(phase.torque(t, q, dq), dtype=float)
                if u.shape != (2,) or not np.all(np.isfinite(u)):
                    raise EngineError(
                        f"the impact law's torque at t = {t:.4f} s is not two finite numbers: {u!r}"
                    )
                u = np.clip(u, -s.u_max, s.u_max)
                motors = mw.motor_commands(u, stance)
            rho = self._swing(t, q, dq, stance, start)
            f_st = contacts.on(stance)
            if f_st[1] > 0:
                max_ratio = max(max_ratio, abs(f_st[0]) / f_st[1])
            min_fn = min(min_fn, float(f_st[1]))
            max_u = np.maximum(max_u, np.abs(u))
            slip = max(slip, abs(self._rolling(stance, q[0]) - slip_ref))
            if slip > s.max_slip:
                return self.finish(
                    "slipped",
                    f"step {k}: the stance foot slid {slip:.3f} m > {s.max_slip} m at t = {t:.4f} s",
                )
            retr = self._retraction()
            self.run_rows.add(
                t, q, dq, u, f_st, k, float(self._site(stance)[0]), (retr[stance], retr[swing]), self.foot_y
            )
            for leg in ("A", "B"):
                d.ctrl[mw.motor[leg]] = motors[leg]
            d.ctrl[mw.servo[stance]] = 0.0
            d.ctrl[mw.servo[swing]] = rho
            prev = (q, dq)
            if self.pushes is None:
                mj.mj_step(mw.model, d, nstep=s.substeps)
            else:  # the pushes' forces over the tick (lcw.engines.mujoco_pushes)
                self.stance = stance
                self.pushes.tick(d, k, t, t_step, q, dq)
                self.pushes.step(d)
            self.stats["mujoco_steps"] += s.substeps
            self.stats["control_ticks"] += 1
            t = float(d.time)

    def _end_impact(
        self,
        impact: dict,
        stance: str,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        k: int,
        q_start: np.ndarray,
        dq_start: np.ndarray,
    ) -> SimulationResult | None:
        """Record step k - 1 at the end of the impact that ends it; a result if the run ends here."""
        q_pre, dq_pre = impact["pre"]
        min_fn, max_ratio, max_u = impact["stats"]
        impulse = impact["impulse"].copy()
        trailing = self._site_velocity(OTHER[stance])
        t0 = self.records[-1].t_start + self.records[-1].duration if self.records else 0.0
        record = StepRecord(
            index=k - 1,
            t_start=t0,
            duration=impact["t"] - t0,
            q_start=q_start,
            dq_start=dq_start,
            q_pre=np.asarray(q_pre, dtype=float),
            dq_pre=np.asarray(dq_pre, dtype=float),
            q_post=q.copy(),
            dq_post=dq.copy(),
            impulse=impulse,
            impulse_friction_ratio=abs(impulse[0] / impulse[1]) if impulse[1] > 0 else math.inf,
            trailing_foot_velocity=trailing,
            min_normal_force=min_fn,
            max_friction_ratio=max_ratio,
            max_abs_torque=max_u,
            stance_foot_x=impact["foot_x"],
            step_length=impact["length"],
            stance_foot_y=impact["foot_y"],
            step_height=impact["landing"] - impact["foot_y"],
        )
        self.records.append(record)
        self.contacts.append(
            ContactRecord(
                impact["t"],
                t - impact["t"],
                impact["peak"],
                impact["slip"],
                impact["liftoff"],
                impact["scuffs"],
            )
        )
        stop = bool(self.on_step(record)) if self.on_step is not None else False
        if stop:
            return self.finish("walking", f"stopped after {k} steps (on_step)")
        return None


class MujocoEngine:
    """MuJoCo as the simulation engine of a walk (:func:`lcw.walks.run_walk`): builds the MuJoCo model
    of each walker once, and runs :func:`simulate_mujoco` on it.

    Attributes:
        name: "mujoco"; settings: the :class:`lcw.engines.MujocoSettings`.
    """

    name = "mujoco"

    def __init__(self, settings: MujocoSettings | None = None) -> None:
        self.settings = settings or MujocoSettings()
        self._models: dict[tuple[int, Ground], tuple[Walker, MujocoWalker]] = {}

    def model(self, walker: Walker, ground: Ground = FLAT) -> MujocoWalker:
        """The MuJoCo model of ``walker`` on ``ground`` (built once)."""
        hit = self._models.get((id(walker), ground))
        if hit is None or hit[0] is not walker:
            hit = (walker, MujocoWalker(walker, self.settings, ground))
            self._models[(id(walker), ground)] = hit
        return hit[1]

    def simulate(
        self,
        walker: Walker,
        controller: Controller,
        q0: ArrayLike,
        dq0: ArrayLike,
        steps: int,
        options: SimulationOptions | None,
        on_step: Callable[[StepRecord], bool | None] | None,
        step_angle: float,
        model: Walker | None = None,
    ) -> SimulationResult:
        """:func:`simulate_mujoco` on the MuJoCo model of ``walker`` on the options' ground; ``model`` is the
        controller's rigid model (default ``walker``)."""
        ground = (options or SimulationOptions()).ground
        return simulate_mujoco(
            self.model(walker, ground), controller, q0, dq0, steps, step_angle, options, on_step, model
        )


__all__ = ["MujocoEngine", "simulate_mujoco"]
