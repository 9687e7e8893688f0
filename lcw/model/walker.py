"""The walker model: Pinocchio dynamics of ``robots/threelink.urdf`` in the paper's coordinates.

State layout (documented once, used everywhere in lcw)
------------------------------------------------------
Single support (eq. 1), stance foot pinned at the origin::

    q  = (q1, q2, q3)     q1 stance leg, q2 swing leg, q3 torso                      [rad]
    dq = (dq1, dq2, dq3)                                                              [rad/s]
    u  = (u1, u2)         u1 between torso and stance leg, u2 between torso and swing leg  [N m]

Angles are absolute, measured from the upward vertical, positive toward the walking direction +x.
The hip is at r (sin q1, cos q1) from the stance foot; the swing foot at r (sin q1 - sin q2,
cos q1 - cos q2); the torso mass at the hip + l (sin q3, cos q3). S = [[1, 0], [0, 1], [-1, -1]].

Extended coordinates (eq. 3): ``qe = (q1, q2, q3, x_f, y_f)`` with (x_f, y_f) the stance-foot position.

Pinocchio coordinates of the 5-DOF model (telescopes locked at nominal length by buildReducedModel)
are ``(x_f, y_f, q1, q2 - q1, q3 - q1)``: a constant linear map ``T`` from the paper's coordinates,
so ``M = T^T M_pin T`` and ``N + G = T^T nle_pin`` exactly.
"""

from __future__ import annotations

import importlib.resources
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from lcw.errors import ModelError
from lcw.model.impact import RELABEL, ImpactResult, constrained_impact
from lcw.model.parameters import WalkerParameters
from lcw.model.urdf import check_urdf

ACTUATED_JOINTS = ("swing_hip", "torso_hip")
TELESCOPE_JOINTS = ("stance_telescope", "swing_telescope")
BASE_JOINTS = ("base_x", "base_z")


def default_urdf_path() -> Path:
    """Path of the packaged ``robots/threelink.urdf``.

    An installed lcw ships it as the package data ``lcw.robots``; a source tree on ``sys.path`` (without
    an install) has it at ``<root>/robots``.
    """
    try:
        resource = importlib.resources.files("lcw.robots") / "threelink.urdf"
        path = Path(str(resource))
    except ModuleNotFoundError:
        path = Path(__file__).resolve().parent.parent / "robots" / "threelink.urdf"
    if not path.is_file():
        raise ModelError(f"the packaged URDF is missing: {path} (reinstall lcw)")
    return path


def _as_vector(x: np.ndarray | list[float] | tuple[float, ...], n: int, what: str) -> np.ndarray:
    v = np.asarray(x, dtype=float)
    if v.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},), got {v.shape}")
    return v


@dataclass(frozen=True)
class ContactForce:
    """Ground reaction on the stance foot (eq. 2): tangential F_x and normal F_y in N."""

    Fx: float
    Fy: float

    def friction_ratio(self) -> float:
        """|F_x| / F_y, or inf when the normal force does not push up."""
        return abs(self.Fx) / self.Fy if self.Fy > 0.0 else float("inf")


class Walker:
    """The three-link telescopic-leg walker, loaded from its URDF into Pinocchio.

    The Pinocchio models are built once and never changed. Each method evaluates at the given state in
    this object's own ``pin.Data`` workspaces, so a Walker is not meant to be shared between threads.

    Attributes:
        urdf_path: the URDF it was loaded from.
        params: the point-mass parameters read from the URDF (m, MH, MT, r, l) and g.
        full_model: all 7 joints (base x, base z, stance pivot, 2 telescopes, swing hip, torso hip): the
            replay's kinematics.
        model: the paper's 5-DOF model, telescopes locked at nominal length (eq. 3).
        stance_model: the 3-DOF single-support model, stance foot fixed at the origin (eq. 1).
        slope: the ground slope (rad, + downhill) the walker walks on. The walker then lives in the slope's
            frame (x along the ground, y along its normal), where the ground is flat and gravity is
            ``(g sin slope, -g cos slope)``: its angles are measured from the ground normal, which is what a
            walker without an inertial sensor measures (it sees the ground through its feet). 0: level ground.
    """

    def __init__(self, urdf_path: str | Path | None = None, g: float = 9.81, slope: float = 0.0) -> None:
        path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        summary = check_urdf(path, g=g)
        self.urdf_path = path
        self.params: WalkerParameters = summary.params
        self.telescope_retraction = summary.telescope_retraction
        try:
            full = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises RuntimeError/ValueError with C++ messages
            raise ModelError(f"Pinocchio cannot build a model from {path}: {exc}") from exc
        if not (math.isfinite(slope) and abs(slope) < math.pi / 4):
            raise ModelError(f"the ground slope must be in (-pi/4, pi/4) rad, got {slope} rad")
        self.slope = float(slope)
        if slope == 0.0:
            full.gravity = pin.Motion(np.array([0.0, 0.0, -g, 0.0, 0.0, 0.0]))
        else:  # the slope's frame: x along the ground, forward and down for slope > 0
            full.gravity = pin.Motion(
                np.array([g * math.sin(slope), 0.0, -g * math.cos(slope), 0.0, 0.0, 0.0])
            )
        self.full_model = full
        q_ref = pin.neutral(full)
        lock = [full.getJointId(n) for n in TELESCOPE_JOINTS]
        self.model = pin.buildReducedModel(full, lock, q_ref)
        lock_base = lock + [full.getJointId(n) for n in BASE_JOINTS]
        self.stance_model = pin.buildReducedModel(full, lock_base, q_ref)
        for model in (self.model, self.stance_model):
            model.gravity = full.gravity
        self._data = self.model.createData()
        self._stance_data = self.stance_model.createData()
        self._swing_foot_frame = self.model.getFrameId("swing_foot")
        self._hip_frame = self.model.getFrameId("hip")
        self._torso_frame = self.model.getFrameId("torso")
        self._iv_base_x = self.model.idx_vs[self.model.getJointId("base_x")]
        self._iv_base_z = self.model.idx_vs[self.model.getJointId("base_z")]
        # T: paper coordinates -> Pinocchio coordinates, for the 5-DOF and 3-DOF models.
        self._T5 = self._coordinate_map(self.model, extended=True)
        self._T3 = self._coordinate_map(self.stance_model, extended=False)
        self._T3_inv = np.linalg.inv(self._T3)  # exact: T3 is unimodular with entries 0, +-1
        self._lower3 = np.tril_indices(3, -1)
        self._lower5 = np.tril_indices(5, -1)
        # Joint torques of the actuated joints as a function of u (see input_matrix).
        B = np.zeros((self.stance_model.nv, 2))
        iv_swing = self.stance_model.idx_vs[self.stance_model.getJointId("swing_hip")]
        iv_torso = self.stance_model.idx_vs[self.stance_model.getJointId("torso_hip")]
        # Virtual work u1 d(q1 - q3) + u2 d(q2 - q3) = tau_swing d(q2 - q1) + tau_torso d(q3 - q1)
        # gives tau_swing = u2, tau_torso = -u1 - u2.
        B[iv_swing] = (0.0, 1.0)
        B[iv_torso] = (-1.0, -1.0)
        self._B = B
        self._S = self._T3.T @ B
        self._S.setflags(write=False)

    # ------------------------------------------------------------------ coordinates
    @staticmethod
    def _coordinate_map(model: pin.Model, extended: bool) -> np.ndarray:
        """Constant T with v_pin = T v_paper; paper order (q1, q2, q3[, x_f, y_f])."""
        n = 5 if extended else 3
        T = np.zeros((model.nv, n))

        def iv(name: str) -> int:
            return model.idx_vs[model.getJointId(name)]

        T[iv("stance_pivot"), 0] = 1.0
        T[iv("swing_hip"), [0, 1]] = (-1.0, 1.0)
        T[iv("torso_hip"), [0, 2]] = (-1.0, 1.0)
        if extended:
            T[iv("base_x"), 3] = 1.0
            T[iv("base_z"), 4] = 1.0
        if model.nv != n or abs(np.linalg.det(T)) < 0.5:
            raise ModelError(f"unexpected reduced model with nv = {model.nv} (expected {n})")
        return T

    def _q3(self, q: np.ndarray) -> np.ndarray:
        return self._T3 @ _as_vector(q, 3, "q")

    def _qe(self, q: np.ndarray, foot: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        return self._T5 @ np.concatenate([_as_vector(q, 3, "q"), foot])

    def pinocchio_configuration(self, q: np.ndarray, foot: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Configuration of :attr:`model` (5-DOF) for paper angles q and stance-foot position (m)."""
        return self._qe(q, foot)

    def full_configuration(
        self,
        q: np.ndarray,
        foot: tuple[float, float] = (0.0, 0.0),
        retraction: tuple[float, float] = (0.0, 0.0),
    ) -> np.ndarray:
        """Configuration of :attr:`full_model` with the telescopes retracted by (stance, swing) in m."""
        qe = self._qe(q, foot)
        qf = pin.neutral(self.full_model)
        for name in ("base_x", "base_z", "stance_pivot", "swing_hip", "torso_hip"):
            jf = self.full_model.getJointId(name)
            jr = self.model.getJointId(name)
            qf[self.full_model.idx_qs[jf]] = qe[self.model.idx_qs[jr]]
        for name, value in zip(TELESCOPE_JOINTS, retraction, strict=True):
            if not 0.0 <= value <= self.telescope_retraction + 1e-12:
                raise ValueError(
                    f"telescope retraction {value} m outside [0, {self.telescope_retraction}] m for {name}"
                )
            qf[self.full_model.idx_qs[self.full_model.getJointId(name)]] = value
        return qf

    # ------------------------------------------------------------------ eq. (1)
    def input_matrix(self) -> np.ndarray:
        """S of eq. (1), 3x2: generalized forces S u of the hip torques u = (u1, u2) (read-only)."""
        return self._S

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) of eq. (1), 3x3 in kg m^2 (Pinocchio CRBA, symmetrized)."""
        M = pin.crba(self.stance_model, self._stance_data, self._q3(q)).copy()
        M[self._lower3] = M.T[self._lower3]  # CRBA fills the upper triangle
        return self._T3.T @ M @ self._T3

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """N(q, dq) + G(q) of eq. (1) in N m (Pinocchio nonLinearEffects)."""
        h = pin.nonLinearEffects(
            self.stance_model, self._stance_data, self._q3(q), self._T3 @ _as_vector(dq, 3, "dq")
        )
        return self._T3.T @ h

    def output_decoupling(
        self, H: np.ndarray, q: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(H M^-1 S, -H M^-1 (N + G)) of eq. (1) for outputs y with dy = H dq (H: (2, 3)): the outputs'
        acceleration is ``ddy = H M^-1 S u - H M^-1 (N + G) + dH/dt dq``, affine in the hip torques u."""
        M = self.mass_matrix(q)
        X = np.linalg.solve(M, np.column_stack([self._S, self.bias(q, dq)]))
        return H @ X[:, :2], -H @ X[:, 2]

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) of eq. (1) in N m (Pinocchio computeGeneralizedGravity)."""
        return self._T3.T @ pin.computeGeneralizedGravity(self.stance_model, self._stance_data, self._q3(q))

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """M ddq + N + G in N m (Pinocchio RNEA): the generalized force that produces ddq."""
        tau = pin.rnea(
            self.stance_model,
            self._stance_data,
            self._q3(q),
            self._T3 @ _as_vector(dq, 3, "dq"),
            self._T3 @ _as_vector(ddq, 3, "ddq"),
        )
        return self._T3.T @ tau

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ddq of eq. (1) in single support (rad/s^2), by Pinocchio's ABA on the stance model."""
        tau = self._B @ _as_vector(u, 2, "u")
        a = pin.aba(
            self.stance_model, self._stance_data, self._q3(q), self._T3 @ _as_vector(dq, 3, "dq"), tau
        )
        return self._T3_inv @ a

    def stance_force(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> ContactForce:
        """Ground reaction (F_x, F_y) on the stance foot in N, the lambda of eq. (2).

        With ddq from eq. (1), the extended model's RNEA at ddqe = (ddq, 0, 0) gives, on its base
        prismatic joints, exactly the force the ground must apply to keep the foot still.
        """
        ddq = self.forward_dynamics(q, dq, u)
        return self._stance_reaction(q, dq, ddq)

    def _stance_reaction(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> ContactForce:
        zeros = np.zeros(2)
        tau = pin.rnea(
            self.model,
            self._data,
            self._qe(q),
            self._T5 @ np.concatenate([dq, zeros]),
            self._T5 @ np.concatenate([ddq, zeros]),
        )
        return ContactForce(float(tau[self._iv_base_x]), float(tau[self._iv_base_z]))

    def contact_force_from_acceleration(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> ContactForce:
        """Stance-foot reaction (N) for a given acceleration ddq (rad/s^2) of the single-support motion."""
        return self._stance_reaction(
            _as_vector(q, 3, "q"), _as_vector(dq, 3, "dq"), _as_vector(ddq, 3, "ddq")
        )

    # ------------------------------------------------------------------ eq. (3) and the impact
    def extended_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_e of eq. (3), 5x5, at stance foot (0, 0), in the order (q1, q2, q3, x_f, y_f)."""
        M = pin.crba(self.model, self._data, self._qe(q)).copy()
        M[self._lower5] = M.T[self._lower5]  # CRBA fills the upper triangle
        return self._T5.T @ M @ self._T5

    def swing_foot_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_2 of eq. (4), 2x5: (x, y) velocity of the swing foot per extended velocity (m/rad, 1)."""
        qe = self._qe(q)
        J = pin.computeFrameJacobian(
            self.model, self._data, qe, self._swing_foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return J[[0, 2], :] @ self._T5

    def swing_foot_position(self, q: np.ndarray) -> np.ndarray:
        """(x, y) of the swing foot relative to the stance foot, in m (Pinocchio forward kinematics)."""
        return self._frame_position(q, self._swing_foot_frame)

    def hip_position(self, q: np.ndarray) -> np.ndarray:
        """(x, y) of the hip relative to the stance foot, in m."""
        return self._frame_position(q, self._hip_frame)

    def torso_mass_position(self, q: np.ndarray) -> np.ndarray:
        """(x, y) of the torso point mass relative to the stance foot, in m."""
        hip = self.hip_position(q)
        q3 = float(_as_vector(q, 3, "q")[2])
        return hip + self.params.l * np.array([np.sin(q3), np.cos(q3)])

    def _frame_position(self, q: np.ndarray, frame: int) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self._data, self._qe(q))
        p = self._data.oMf[frame].translation
        return np.array([p[0], p[2]])

    def impact(self, q: np.ndarray, dq: np.ndarray) -> ImpactResult:
        """The impact map Delta of eqs. (7)-(10) at a pre-impact state (q, dq), stance foot at rest.

        Applies eq. (7) with M_e and J_2 at q, then the relabeling R of eq. (8). The impulse is the
        ground's impulse on the landing foot (N s); the trailing foot's velocity is the old stance foot's
        (x_f, y_f) velocity just after impact (m/s).
        """
        q = _as_vector(q, 3, "q")
        dqe_minus = np.concatenate([_as_vector(dq, 3, "dq"), np.zeros(2)])
        dqe_plus, impulse = constrained_impact(
            self.extended_mass_matrix(q), self.swing_foot_jacobian(q), dqe_minus
        )
        return ImpactResult(
            q_minus=q.copy(),
            dq_minus=dqe_minus[:3].copy(),
            q_plus=RELABEL @ q,
            dq_plus=RELABEL @ dqe_plus[:3],
            dqe_plus=dqe_plus,
            impulse=impulse,
            trailing_foot_velocity=dqe_plus[3:].copy(),
        )

    # ------------------------------------------------------------------ physical quantities
    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Kinetic energy in J (Pinocchio computeKineticEnergy, independent of the M assembly)."""
        return float(
            pin.computeKineticEnergy(
                self.stance_model, self._stance_data, self._q3(q), self._T3 @ _as_vector(dq, 3, "dq")
            )
        )

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy in J, zero at the ground (Pinocchio computePotentialEnergy)."""
        return float(pin.computePotentialEnergy(self.stance_model, self._stance_data, self._q3(q)))

    def energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Total mechanical energy in J."""
        return self.kinetic_energy(q, dq) + self.potential_energy(q)

    def momentum_row(self, q: np.ndarray) -> np.ndarray:
        """Row a^T M(q) with a = (1, 1, 1): angular momentum about the stance foot is (a^T M) dq (kg m^2/s).

        a spans the left null space of S (a^T S = 0): the combination of eq. (1) that the inputs do not
        enter, ``a^T (M ddq + N + G) = 0``.
        """
        return self.unactuated_direction @ self.mass_matrix(q)

    @cached_property
    def unactuated_direction(self) -> np.ndarray:
        """a with a^T S = 0, scaled so that a[2] = 1 (it is (1, 1, 1) for this walker)."""
        _, _, vt = np.linalg.svd(self._S.T)
        a = vt[-1]
        return a / a[2]


def load_walker(urdf_path: str | Path | None = None, g: float = 9.81, slope: float = 0.0) -> Walker:
    """Load the walker from ``urdf_path`` (default: the packaged ``robots/threelink.urdf``), with gravity
    ``g`` (m/s^2) tilted by a ground ``slope`` (rad, + downhill; see :class:`Walker`).

    Raises :class:`lcw.errors.ModelError` with a message naming the problem for a URDF that is not the
    three-link walker (missing link or joint, wrong joint type, negative mass, bad inertia).
    """
    return Walker(urdf_path, g=g, slope=slope)
