"""The walker in MuJoCo: ``robots/threelink.urdf`` loaded by MuJoCo's own URDF parser and completed by an
edit of its ``MjSpec`` (a ground plane, sphere feet, friction, the two hip motors, the telescope servos).

Nothing of the model is written by hand: the links, masses and joints are the URDF's, read by MuJoCo. The
edit adds only what a URDF cannot say:

- a ground plane at height ``-foot_radius`` and a sphere of radius ``foot_radius`` centred on each leg end,
  so that a foot resting on the ground has its leg end at height 0, where lcw's point foot is;
  the feet collide with the ground only (not with each other), friction ``mu``. On a ground of blocks
  (:class:`lcw.model.ground.Ground`) the plane is a box per block instead, its top ``foot_radius`` below the
  block's height (the first and the last block reach 1 km beyond the outermost edges), so that a foot on a
  block's top has its leg end at the block's height; a foot can also strike a box's side face;
- the paper's two hip motors, u1 between the torso and leg A and u2 between the torso and leg B while leg A
  is the stance leg (the roles swap with the legs), as MuJoCo motors on fixed tendons: the URDF's hip is
  rigid with leg A, so ``angle(leg) - angle(torso)`` is ``-torso_hip`` for leg A and
  ``swing_hip - torso_hip`` for leg B; each motor is bounded by ``u_max``;
- a position servo on each telescope (stiffness and damping of the settings);
- the URDF's massless base links get 1e-9 kg and the point inertia of :data:`lcw.model.urdf.POINT_INERTIA`
  (``compiler.boundmass``/``boundinertia``), which MuJoCo needs for a moving body.

Coordinates. MuJoCo's joints are the URDF's: ``base_x, base_z`` (leg A's end), ``stance_pivot`` (leg A's
absolute angle), the telescopes (retraction, m) and ``swing_hip``, ``torso_hip`` (relative angles). The
paper's coordinates (:mod:`lcw.model.walker`) are the absolute angles of the stance leg, the swing leg and
the torso: with leg A in stance ``q = (a, a + swing_hip, a + torso_hip)``, with leg B in stance the first
two swap. :meth:`MujocoWalker.pinned_dynamics` gives MuJoCo's mass matrix and bias in the paper's
coordinates (feet pinned, telescopes at full length), which must equal eq. (1) of lcw's Pinocchio model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from lcw.engines.impact_law import IMPACT_LAWS, ImpactLaw, TorsoServo
from lcw.errors import EngineError
from lcw.kernels.telescope import clearance_retraction
from lcw.model.ground import FLAT, Ground
from lcw.model.parameters import LIMITS
from lcw.model.urdf import POINT_INERTIA
from lcw.model.walker import Walker

if TYPE_CHECKING:  # MuJoCo is optional: imported only when a model is built
    from mujoco import MjData

BOUND_MASS = 1e-9
"""Mass (kg) MuJoCo gives the URDF's massless base links (``compiler.boundmass``)."""

INTEGRATORS = {
    "Euler": "mjINT_EULER",
    "implicit": "mjINT_IMPLICIT",
    "implicitfast": "mjINT_IMPLICITFAST",
    "RK4": "mjINT_RK4",
}
"""MuJoCo's integrators by the names of its documentation."""

LEGS = ("A", "B")
"""The physical legs: A is the URDF's stance chain (the stance leg at t = 0), B its swing chain."""


def import_mujoco():  # noqa: ANN201 - the module, or a clear error
    """The ``mujoco`` module, or :class:`lcw.errors.EngineError` saying how to install it."""
    try:
        import mujoco
    except ImportError as exc:
        raise EngineError(
            'the MuJoCo engine needs the mujoco package: pip install -e ".[mujoco]" (or pip install mujoco)'
        ) from exc
    return mujoco


@dataclass(frozen=True)
class SwingClearance:
    """The clearance the engine keeps under the swing foot: each tick, the swing telescope's retraction is
    computed from the measured joint state by the legs' kinematics (:mod:`lcw.kernels.telescope`) so that
    the swing foot stays at least ``clearance sin(pi s)`` above the stance foot's level, s the
    swing foot's progress from where the step started towards the planned step length (its distance ahead
    of the stance foot on full-length legs, ``r (sin q1 - sin q2)``). From s = 1, the planned touchdown, the
    leg is at full length, so that the foot lands on a full-length leg; the controller, blind to the
    ground, needs to know nothing of it. The telescope's servo lags its command by about its damping over its
    stiffness; the full length is asked for once the angles ``lead`` ahead (``q + lead dq``) reach the
    planned step length, so that the leg is back at full length when the foot does.

    Attributes:
        clearance: the profile's height in mid-step (m), in [0, 0.2].
        lead: how far ahead the angles are taken (s), in [0, 0.1]; 0.02 s is the default servo's lag
            (``MujocoSettings``' telescope damping over its stiffness).
    """

    clearance: float = 0.05
    lead: float = 0.02

    def __post_init__(self) -> None:
        if not (isinstance(self.clearance, (int, float)) and 0.0 <= self.clearance <= 0.2):
            raise EngineError(f"SwingClearance.clearance must be in [0, 0.2] m, got {self.clearance!r} m")
        if not (isinstance(self.lead, (int, float)) and 0.0 <= self.lead <= 0.1):
            raise EngineError(f"SwingClearance.lead must be in [0, 0.1] s, got {self.lead!r} s")

    def retraction(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        rho_stance: float,
        start: float,
        length: float,
        r: float,
        rho_max: float,
    ) -> float:
        """The swing telescope's retraction (m) in [0, rho_max] in the paper's state (q, dq) (rad, rad/s),
        leg length r (m), the stance telescope retracted by ``rho_stance`` (m), the step started with the
        swing foot ``start`` (m) ahead of the stance foot and planned to end ``length`` (m) ahead of it
        (:func:`lcw.kernels.telescope.clearance_retraction`)."""
        return float(
            clearance_retraction(
                q[0], q[1], dq[0], dq[1], self.lead, rho_stance, start, length, self.clearance, r, rho_max
            )
        )  # fmt: skip


@dataclass(frozen=True)
class MujocoSettings:
    """The MuJoCo engine: its model (contact, feet, servos) and its control loop.

    Attributes:
        timestep: MuJoCo's time step (s), in (0, 0.01].
        control_rate: control ticks per second (Hz): the controller reads the state and sets the torques at
            each tick, held over ``1 / (control_rate timestep)`` MuJoCo steps, an integer >= 1.
        contact_timeconst: the contacts' ``solref`` time constant (s), > 0; None: MuJoCo's default (0.02 s).
            MuJoCo raises a time constant below 2 timesteps to 2 timesteps.
        contact_dampratio: the contacts' ``solref`` damping ratio, > 0; None: MuJoCo's default (1).
        foot_radius: radius of the sphere feet (m), in (0, 0.1].
        mu: friction coefficient of feet and ground, > 0.
        u_max: bound of each hip motor (N m), > 0 (MuJoCo clamps the command to it).
        telescope_stiffness: the telescope servos' stiffness (N/m), > 0.
        telescope_damping: the telescope servos' damping (N s/m), >= 0.
        integrator: MuJoCo's integrator, one of :data:`INTEGRATORS`.
        retraction: the clearance the swing telescope keeps (:class:`SwingClearance`).
        impact_law: the hip torques while an impact lasts (:mod:`lcw.engines.impact_law`); default the
            :class:`lcw.engines.TorsoServo` to the rigid impact map's post-impact state. On the command
            line (``--engine-set``) one of :data:`lcw.engines.impact_law.IMPACT_LAWS` by name,
            ``impact_law=hold``.
        rest_speed: the impact ends when the landing foot sinks slower than this (m/s), > 0 (and not before
            the impact law's ``min_duration``).
        max_slip: a stance foot that slides farther than this in one step ends the run as "slipped" (m), > 0.
        max_flight: no foot on the ground for longer than this ends the run as "lifted_off" (s), > 0.
        compiled_ticks: between two calls of the controller, run the ticks compiled when its law has a
            compiled form (:mod:`lcw.engines.mujoco_ticks`: the same ticks, with the law's compiled torque);
            False: every tick in Python, with the controller's ``torque``.
    """

    timestep: float = 0.001
    control_rate: float = 1000.0
    contact_timeconst: float | None = None
    contact_dampratio: float | None = None
    foot_radius: float = 0.02
    mu: float = LIMITS.mu
    u_max: float = LIMITS.u_max
    telescope_stiffness: float = 2e5
    telescope_damping: float = 4e3
    integrator: str = "implicitfast"
    retraction: SwingClearance = field(default_factory=SwingClearance)
    impact_law: ImpactLaw = field(default_factory=TorsoServo, metadata={"kinds": IMPACT_LAWS})
    rest_speed: float = 0.02
    max_slip: float = 0.05
    max_flight: float = 0.05
    compiled_ticks: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.compiled_ticks, bool):
            raise EngineError(
                f"MujocoSettings.compiled_ticks must be True or False, got {self.compiled_ticks!r}"
            )
        ranges = {  # name: (low, high, low open, unit)
            "timestep": (0.0, 0.01, True, "s"),
            "control_rate": (0.0, 1e5, True, "Hz"),
            "contact_timeconst": (0.0, 1.0, True, "s"),
            "contact_dampratio": (0.0, 100.0, True, ""),
            "foot_radius": (0.0, 0.1, True, "m"),
            "mu": (0.0, 10.0, True, ""),
            "u_max": (0.0, 1e4, True, "N m"),
            "telescope_stiffness": (0.0, 1e9, True, "N/m"),
            "telescope_damping": (0.0, 1e7, False, "N s/m"),
            "rest_speed": (0.0, 10.0, True, "m/s"),
            "max_slip": (0.0, 10.0, True, "m"),
            "max_flight": (0.0, 10.0, True, "s"),
        }
        for name, (lo, hi, open_lo, unit) in ranges.items():
            value = getattr(self, name)
            if value is None and name.startswith("contact_"):
                continue
            ok = isinstance(value, (int, float)) and math.isfinite(value) and value <= hi
            ok = ok and (value > lo if open_lo else value >= lo)
            if not ok:
                bracket = "(" if open_lo else "["
                raise EngineError(
                    f"MujocoSettings.{name} must be in {bracket}{lo}, {hi}] {unit}, got {value!r} {unit}"
                )
        if self.integrator not in INTEGRATORS:
            raise EngineError(
                f"MujocoSettings.integrator must be one of {', '.join(INTEGRATORS)}, got {self.integrator!r}"
            )
        if not isinstance(self.retraction, SwingClearance):
            raise EngineError(f"MujocoSettings.retraction must be a SwingClearance, got {self.retraction!r}")
        if not callable(getattr(self.impact_law, "begin", None)):
            raise EngineError(
                f"MujocoSettings.impact_law must be an impact law (e.g. TorsoServo(), HeldTorques()), got "
                f"{self.impact_law!r}"
            )
        ratio = 1.0 / (self.control_rate * self.timestep)
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise EngineError(
                f"MujocoSettings: a control tick (1 / {self.control_rate:g} Hz) must be a whole number of "
                f"MuJoCo steps of {self.timestep:g} s, got {ratio:.4g}"
            )

    @property
    def substeps(self) -> int:
        """MuJoCo steps per control tick."""
        return int(round(1.0 / (self.control_rate * self.timestep)))

    @property
    def tick(self) -> float:
        """Control period (s)."""
        return self.substeps * self.timestep


class MujocoWalker:
    """The compiled MuJoCo model of a :class:`lcw.model.Walker` (module doc), and its coordinate maps.

    Attributes:
        walker: the lcw walker whose URDF was loaded; settings: the :class:`MujocoSettings`.
        spec: the edited ``mujoco.MjSpec``; model: the compiled ``mujoco.MjModel``.
        qpos, dof: qpos and dof address of each URDF joint, by name.
        foot_geom, foot_site, leg_body: per physical leg (A, B), the foot sphere's geom id, the site at its
            centre, and the body whose frame origin is the leg end.
        hip_body, torso_body: body ids of the hip and the torso; floor: the ground plane's geom id (the first
            block's on a ground of blocks).
        ground: the :class:`lcw.model.ground.Ground`; ground_geoms: the height of the block (m) of each of the
            ground's geom ids.
        motor: actuator ids of the hip motors of legs A and B; servo: of the telescope servos of A and B.
    """

    def __init__(self, walker: Walker, settings: MujocoSettings | None = None, ground: Ground = FLAT) -> None:
        mj = import_mujoco()
        self.walker, self.settings = walker, settings or MujocoSettings()
        if not isinstance(ground, Ground):
            raise EngineError(f"the MuJoCo walker's ground must be a lcw.model.ground.Ground, got {ground!r}")
        self.ground = ground
        s = self.settings
        spec = mj.MjSpec.from_file(str(walker.urdf_path))
        spec.compiler.boundmass = BOUND_MASS
        spec.compiler.boundinertia = POINT_INERTIA
        g, slope = walker.params.g, walker.slope
        spec.option.gravity = [g * math.sin(slope), 0.0, -g * math.cos(slope)]
        spec.option.timestep = s.timestep
        spec.option.integrator = getattr(mj.mjtIntegrator, INTEGRATORS[s.integrator])
        for joint in spec.joints:  # the URDF's effort limits are not the paper's motors (see the module doc)
            joint.actfrclimited = mj.mjtLimited.mjLIMITED_FALSE
        solref = None
        if s.contact_timeconst is not None or s.contact_dampratio is not None:
            solref = [s.contact_timeconst or 0.02, s.contact_dampratio or 1.0]
        friction = [s.mu, 0.005, 0.0001]  # MuJoCo's torsional and rolling defaults (they act at condim > 3)
        blocks = []
        if ground.level:
            floor = spec.worldbody.add_geom(
                name="floor",
                type=mj.mjtGeom.mjGEOM_PLANE,
                size=[0.0, 0.0, 1.0],
                pos=[0.0, 0.0, ground.heights[0] - s.foot_radius],
                friction=friction,
                contype=2,
                conaffinity=1,
            )
            blocks.append(("floor", floor))
        else:
            bottom = min(ground.heights) - s.foot_radius - 1.0
            xs = [ground.edges[0] - 1000.0, *ground.edges, ground.edges[-1] + 1000.0]
            for i, height in enumerate(ground.heights):
                top = height - s.foot_radius
                box = spec.worldbody.add_geom(
                    name=f"block{i}",
                    type=mj.mjtGeom.mjGEOM_BOX,
                    size=[(xs[i + 1] - xs[i]) / 2, 1.0, (top - bottom) / 2],
                    pos=[(xs[i] + xs[i + 1]) / 2, 0.0, (top + bottom) / 2],
                    friction=friction,
                    contype=2,
                    conaffinity=1,
                )
                blocks.append((f"block{i}", box))
        if solref is not None:
            for _, geom in blocks:
                geom.solref = solref
        for leg, body in zip(LEGS, ("stance_leg", "swing_foot"), strict=True):
            b = spec.body(body)
            foot = b.add_geom(
                name=f"foot_{leg}",
                type=mj.mjtGeom.mjGEOM_SPHERE,
                size=[s.foot_radius, 0.0, 0.0],
                friction=friction,
                contype=1,
                conaffinity=2,
                density=0.0,
            )
            if solref is not None:
                foot.solref = solref
            b.add_site(name=f"foot_{leg}", pos=[0.0, 0.0, 0.0])
        for leg, path in (("A", (("torso_hip", -1.0),)), ("B", (("swing_hip", 1.0), ("torso_hip", -1.0)))):
            tendon = spec.add_tendon(name=f"hip_{leg}")
            for joint, coef in path:
                tendon.wrap_joint(joint, coef)
            motor = spec.add_actuator(name=f"hip_{leg}", target=f"hip_{leg}", trntype=mj.mjtTrn.mjTRN_TENDON)
            motor.set_to_motor()
            motor.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = [-s.u_max, s.u_max]
        for leg, joint in zip(LEGS, ("stance_telescope", "swing_telescope"), strict=True):
            servo = spec.add_actuator(name=f"telescope_{leg}", target=joint, trntype=mj.mjtTrn.mjTRN_JOINT)
            servo.set_to_position(kp=s.telescope_stiffness, kv=s.telescope_damping)
        try:
            model = spec.compile()
        except Exception as exc:  # MuJoCo raises ValueError with its compiler's message
            raise EngineError(f"MuJoCo cannot compile the walker of {walker.urdf_path}: {exc}") from exc
        self.spec, self.model, self.mujoco = spec, model, mj
        names = (
            "base_x",
            "base_z",
            "stance_pivot",
            "stance_telescope",
            "swing_hip",
            "swing_telescope",
            "torso_hip",
        )
        self.qpos = {n: int(model.joint(n).qposadr[0]) for n in names}
        self.dof = {n: int(model.joint(n).dofadr[0]) for n in names}
        self.foot_geom = {leg: int(model.geom(f"foot_{leg}").id) for leg in LEGS}
        self.foot_site = {leg: int(model.site(f"foot_{leg}").id) for leg in LEGS}
        self.leg_body = {"A": int(model.body("stance_leg").id), "B": int(model.body("swing_foot").id)}
        self.hip_body, self.torso_body = int(model.body("hip").id), int(model.body("torso").id)
        self.ground_geoms = {
            int(model.geom(name).id): height for (name, _), height in zip(blocks, ground.heights, strict=True)
        }
        self.floor = int(model.geom(blocks[0][0]).id)
        self.motor = {leg: int(model.actuator(f"hip_{leg}").id) for leg in LEGS}
        self.servo = {leg: int(model.actuator(f"telescope_{leg}").id) for leg in LEGS}
        self.telescope = {"A": "stance_telescope", "B": "swing_telescope"}
        # Paper velocities (stance, swing, torso) per MuJoCo angle velocities (pivot, swing_hip, torso_hip),
        # with leg A in stance: q = E (pivot, swing_hip, torso_hip); leg B in stance swaps the first two rows.
        self._E = {"A": np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 1.0]])}
        self._E["B"] = self._E["A"][[1, 0, 2]]
        self._angle_dofs = [self.dof[n] for n in ("stance_pivot", "swing_hip", "torso_hip")]
        self._angle_qpos = [self.qpos[n] for n in ("stance_pivot", "swing_hip", "torso_hip")]

    @property
    def total_mass(self) -> float:
        """Mass of all bodies (kg)."""
        return float(np.sum(self.model.body_mass))

    def new_data(self):  # noqa: ANN201 - a mujoco.MjData
        """A fresh ``mujoco.MjData`` of the model."""
        return self.mujoco.MjData(self.model)

    # ------------------------------------------------------------------ coordinates
    @property
    def paper_maps(self) -> dict[str, np.ndarray]:
        """E of :meth:`paper_state` with leg A and with leg B in stance (copies): the paper's angles per
        MuJoCo's (stance pivot, swing hip, torso hip)."""
        return {leg: E.copy() for leg, E in self._E.items()}

    def paper_state(self, data: MjData, stance: str) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq) in the paper's coordinates (rad, rad/s) with physical leg ``stance`` ("A" or "B") in
        stance."""
        E = self._E[stance]
        return E @ data.qpos[self._angle_qpos], E @ data.qvel[self._angle_dofs]

    def set_state(
        self,
        data: MjData,
        q: np.ndarray,
        dq: np.ndarray,
        foot_x: float = 0.0,
        retraction: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Put leg A in stance at rest at foot_x, on the ground there, with the paper's state (q, dq) (rad,
        rad/s), telescopes retracted by ``retraction`` (A, B) in m and at rest, and compute the derived
        quantities."""
        E = self._E["A"]
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[self._angle_qpos] = np.linalg.solve(E, np.asarray(q, dtype=float))
        data.qvel[self._angle_dofs] = np.linalg.solve(E, np.asarray(dq, dtype=float))
        data.qpos[self.qpos["base_x"]] = foot_x
        data.qpos[self.qpos["base_z"]] = self.ground.height_at(foot_x)
        for leg, rho in zip(LEGS, retraction, strict=True):
            data.qpos[self.qpos[self.telescope[leg]]] = rho
        self.mujoco.mj_forward(self.model, data)

    def settle(self, data: MjData, clearance: float = 1e-4, iterations: int = 20) -> None:
        """Load the stance foot and telescope of a state put by :meth:`set_state` (commands in ``data.ctrl``):
        sink leg A's foot into the ground and compress its telescope until both have no acceleration (Newton
        on MuJoCo's forward dynamics, finite differences), and retract leg B's telescope so that its foot
        stays ``clearance`` (m) above the ground's surface. Without it the soft contact and the servo start
        unloaded, and the walker drops for a few ms."""
        mj = self.mujoco
        unknowns = [self.qpos[n] for n in ("base_z", "stance_telescope")]
        rows = [self.dof[n] for n in ("base_z", "stance_telescope")]
        q1, q2 = self.paper_state(data, "A")[0][:2]
        swing = self.qpos["swing_telescope"]

        def residual(x: np.ndarray) -> np.ndarray:
            data.qpos[unknowns] = x
            data.qpos[swing] = (x[1] * math.cos(q1) - x[0] + clearance) / math.cos(q2)
            mj.mj_forward(self.model, data)
            return data.qacc[rows].copy()

        x = data.qpos[unknowns] + np.array([-1e-4, 0.0])  # in contact, so that the force responds
        r = residual(x)
        for _ in range(iterations):
            if np.max(np.abs(r)) < 1e-6:
                break
            J = np.empty((2, 2))
            for j in range(2):
                h = np.zeros(2)
                h[j] = 1e-6
                J[:, j] = (residual(x + h) - r) / 1e-6
            x = x - np.linalg.solve(J, r)
            r = residual(x)
        if not np.max(np.abs(r)) < 1e-3:
            raise EngineError(
                f"the initial state cannot be loaded onto the ground: residual accelerations "
                f"{np.round(r, 4).tolist()} m/s^2"
            )

    def motor_commands(self, u: np.ndarray, stance: str) -> dict[str, float]:
        """The hip motors' torques (N m) of legs A and B for the paper's u = (u1, u2) with ``stance``
        in stance: u1 acts between the torso and the stance leg, u2 between the torso and the swing leg."""
        swing = "B" if stance == "A" else "A"
        return {stance: float(u[0]), swing: float(u[1])}

    def pinned_dynamics(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's M(q) (kg m^2) and N(q, dq) + G(q) (N m) of eq. (1) in the paper's coordinates: leg A's
        foot pinned at the origin, the telescopes at full length and at rest (the rows and columns of the
        three angle joints of MuJoCo's full mass matrix and bias, mapped by the constant coordinate
        change)."""
        mj = self.mujoco
        data = self.new_data()
        self.set_state(data, q, dq)
        M = np.zeros((self.model.nv, self.model.nv))
        mj.mj_fullM(self.model, data, M)
        idx = self._angle_dofs
        Einv = np.linalg.inv(self._E["A"])  # joint velocities per paper velocities
        M3 = Einv.T @ M[np.ix_(idx, idx)] @ Einv
        h3 = Einv.T @ data.qfrc_bias[idx]
        return M3, h3


def cross_check(
    walker: Walker, mujoco_walker: MujocoWalker, states: int = 100, seed: int = 0
) -> dict[str, float]:
    """MuJoCo's pinned dynamics against lcw's Pinocchio model (eq. 1) at ``states`` random states (angles in
    [-0.6, 0.6] rad, rates in [-2, 2] rad/s): the largest absolute differences of M (kg m^2) and of the bias
    N + G (N m), and the largest entries of each for scale."""
    rng = np.random.default_rng(seed)
    worst = {"mass_matrix": 0.0, "bias": 0.0, "mass_matrix_scale": 0.0, "bias_scale": 0.0}
    for _ in range(states):
        q, dq = rng.uniform(-0.6, 0.6, 3), rng.uniform(-2.0, 2.0, 3)
        M, h = mujoco_walker.pinned_dynamics(q, dq)
        M_ref, h_ref = walker.mass_matrix(q), walker.bias(q, dq)
        worst["mass_matrix"] = max(worst["mass_matrix"], float(np.max(np.abs(M - M_ref))))
        worst["bias"] = max(worst["bias"], float(np.max(np.abs(h - h_ref))))
        worst["mass_matrix_scale"] = max(worst["mass_matrix_scale"], float(np.max(np.abs(M_ref))))
        worst["bias_scale"] = max(worst["bias_scale"], float(np.max(np.abs(h_ref))))
    return worst
