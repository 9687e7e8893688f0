"""The MuJoCo engine's control ticks between two calls of the controller, compiled.

Between its decisions a controller that hands over a law with a compiled form (:class:`lcw.sim.LawController`,
:mod:`lcw.kernels.laws`) is a function of the state, and so is everything else a tick of
:mod:`lcw.engines.mujoco_engine` does: read the state, the feet's contacts and the hip's height, apply the
law's torque and the swing telescope's retraction, record the tick, step MuJoCo. :func:`plain_ticks` does
these ticks in one compiled call, with MuJoCo's C functions called by address (:mod:`lcw.kernels.ccall`) on
the raw memory of the ``mjData`` the Python bindings hand out, and the same operations as the Python tick in
the same order (the swing clearance is the same compiled kernel in both, :mod:`lcw.kernels.telescope`), so
the run is the same to the bit. It returns to Python at the start of the first tick that is not a plain one:
one where the controller must be called (a decision instant, or a check instant whose condition holds,
:class:`lcw.sim.CheckInstants`), a touchdown, a fall, a slip, a flight, the step's deadline, a state or torque
that is not finite; Python then does that tick.

:class:`RawData` finds what the compiled ticks read in the ``mjData`` (the number of contacts, the time, the
contacts' array and its fields) and checks it against the bindings' own view; on a MuJoCo whose layout it does
not recognize it says why, and the engine runs every tick in Python. On a ground of blocks
(:mod:`lcw.model.ground`) every tick runs in Python too: the compiled ticks watch neither a trip on a block's
face nor the stance foot's height.
"""

from __future__ import annotations

import ctypes
import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from lcw.engines.mujoco_contacts import TouchdownDetector
from lcw.engines.mujoco_model import MujocoWalker
from lcw.kernels import AVAILABLE, njit
from lcw.kernels.laws import closed_loop_rhs
from lcw.kernels.polynomial import legs_off
from lcw.kernels.telescope import clearance_retraction
from lcw.sim import Controller, SimulationOptions

if AVAILABLE:
    from lcw.kernels.ccall import call_pp, call_ppip

if TYPE_CHECKING:  # MuJoCo is optional: imported only when a model is built
    from mujoco import MjData

ROW = 14
"""Floats of a recorded tick: t, q (3), dq (3), u (2), the stance force (2), the stance foot's x, the
telescopes' retractions (stance, swing)."""
STATE = 19
"""Floats of the loop's state (:func:`plain_ticks`)."""
MAX_CONTACTS = 16
"""Contacts the compiled ticks read at most (more: Python does the tick)."""


def _address(function: Any) -> int:
    value = ctypes.cast(function, ctypes.c_void_p).value
    assert value is not None  # a function of a loaded library has an address
    return int(value)


def _view(address: int, ctype: Any, count: int) -> np.ndarray:
    return np.ctypeslib.as_array((ctype * count).from_address(address))


class RawData:
    """What the compiled ticks read and write in one ``mjData`` of a :class:`MujocoWalker`, as numpy views of
    its memory, and the addresses of the C functions they call.

    Build it with :meth:`of`, which checks every offset it finds against the bindings (None and the reason if
    one does not hold). ``data`` must be in contact with the ground (a contact gives the contacts' layout).
    """

    def __init__(self, mw: MujocoWalker, data: MjData) -> None:
        mj = mw.mujoco
        base = int(data._address)
        timer = data.timer.duration
        counts = base + (timer.ctypes.data - base) + len(timer) * timer.strides[0]  # ncon, ne, nf, nl, nefc
        self.counts = _view(counts, ctypes.c_int32, 5)
        aligned = counts - counts % 8
        saved, data.time = data.time, 98765.4321  # a value to find
        window = _view(aligned, ctypes.c_double, 64)
        found = np.flatnonzero(window == 98765.4321)
        data.time = saved
        if len(found) != 1:
            raise LookupError("the simulation time is not where it is expected in mjData")
        self.time = _view(aligned + 8 * int(found[0]), ctypes.c_double, 1)
        contacts = data.contact
        self.contact_base = int(contacts.dist.ctypes.data)
        stride = int(contacts.dist.strides[0])
        self.stride = stride
        offsets = (contacts.geom1.ctypes.data, contacts.geom2.ctypes.data, contacts.frame.ctypes.data)
        g1, g2, frame = (int(a) - self.contact_base for a in offsets)
        if stride % 8 or g1 % 4 or g2 % 4 or frame % 8:
            raise LookupError("mjContact's fields are not aligned as expected")
        self.contact_i32 = _view(self.contact_base, ctypes.c_int32, MAX_CONTACTS * stride // 4)
        self.contact_f64 = _view(self.contact_base, ctypes.c_double, MAX_CONTACTS * stride // 8)
        self.layout = np.array([stride // 4, g1 // 4, g2 // 4, stride // 8, frame // 8], dtype=np.int64)
        self.warnings = data.warning.number
        self.badqacc = int(mj.mjtWarning.mjWARN_BADQACC)
        lib = ctypes.CDLL(_library(mj))
        self.functions = np.array([_address(lib.mj_step), _address(lib.mj_contactForce)], dtype=np.uint64)
        self.model, self.data = int(mw.model._address), base
        self.views = (
            data.qpos,
            data.qvel,
            data.ctrl,
            data.xpos,
            data.xipos,
            data.site_xpos,
            self.warnings,
            self.counts,
            self.time,
            self.contact_i32,
            self.contact_f64,
        )
        self._data = data  # the memory viewed lives as long as this

    @classmethod
    def of(cls, mw: MujocoWalker, data: MjData) -> tuple[RawData | None, str]:
        """The raw views of ``data``, checked, or (None, why not)."""
        if not AVAILABLE:
            return None, "numba is not installed"
        if data.ncon < 1:
            return None, "no contact to read the contacts' layout from"
        try:
            raw = cls(mw, data)
        except (LookupError, OSError, AttributeError) as exc:
            return None, f"this MuJoCo's mjData is not laid out as expected: {exc}"
        if not raw.matches(data):
            return None, "this MuJoCo's mjData is not laid out as expected: its counts or time differ"
        return raw, ""

    def matches(self, data: MjData) -> bool:
        """The raw views read what the bindings read: the counts, the time, the contacts' geoms and frames
        (the contacts' array where it was)."""
        counts = (data.ncon, data.ne, data.nf, data.nl, data.nefc)
        if tuple(int(c) for c in self.counts) != counts or self.time[0] != data.time:
            return False
        if data.ncon == 0:
            return True
        c = data.contact
        if int(c.dist.ctypes.data) != self.contact_base or data.ncon > MAX_CONTACTS:
            return False
        s, g1, g2, fs, fr = (int(x) for x in self.layout)
        for i in range(data.ncon):
            if (self.contact_i32[i * s + g1], self.contact_i32[i * s + g2]) != (c.geom1[i], c.geom2[i]):
                return False
            if not np.array_equal(self.contact_f64[i * fs + fr : i * fs + fr + 9], c.frame[i]):
                return False
        return True


def _library(mj: Any) -> str:
    """The MuJoCo library the bindings load (in the package's directory)."""
    folder = os.path.dirname(mj.__file__)
    names = sorted(
        n for n in os.listdir(folder) if n.startswith("libmujoco.so") or n.startswith("mujoco.dll")
    )
    names += sorted(n for n in os.listdir(folder) if n.startswith("libmujoco") and n.endswith(".dylib"))
    if not names:
        raise LookupError(f"no MuJoCo library in {folder}")
    return os.path.join(folder, names[0])


@njit(cache=True, error_model="numpy")
def _contact_forces(fn, m, d, con_i, con_f, layout, ncon, geoms, floor, f6, force, touch):  # noqa: ANN001
    """The world (F_x, F_z) on each foot summed over its contacts with the floor, as
    :class:`lcw.engines.FootContacts` sums them (``mj_contactForce``, rotated by the contact's frame, the
    sign of the foot's side): force (2, 2) by leg A, B; touch[leg] 1 if it touches."""
    s, o1, o2, fs, fr = layout[0], layout[1], layout[2], layout[3], layout[4]
    for i in range(ncon):
        g1 = con_i[i * s + o1]
        g2 = con_i[i * s + o2]
        for leg in range(2):
            geom = geoms[leg]
            if (geom == g1 or geom == g2) and (floor == g1 or floor == g2):
                call_ppip(fn[1], m, d, i, f6.ctypes.data)
                b = i * fs + fr
                x = f6[0] * con_f[b] + f6[1] * con_f[b + 3] + f6[2] * con_f[b + 6]
                z = f6[0] * con_f[b + 2] + f6[1] * con_f[b + 5] + f6[2] * con_f[b + 8]
                if geom != g2:
                    x = -x
                    z = -z
                if touch[leg]:
                    force[leg, 0] = force[leg, 0] + x
                    force[leg, 1] = force[leg, 1] + z
                else:
                    force[leg, 0] = x
                    force[leg, 1] = z
                    touch[leg] = 1


@njit(cache=True, error_model="numpy")
def plain_ticks(  # noqa: ANN201
    fn,  # noqa: ANN001
    m,  # noqa: ANN001
    d,  # noqa: ANN001
    views,  # noqa: ANN001
    index,  # noqa: ANN001
    params,  # noqa: ANN001
    C,  # noqa: ANN001
    L,  # noqa: ANN001
    times,  # noqa: ANN001
    limits,  # noqa: ANN001
    ref,  # noqa: ANN001
    until,  # noqa: ANN001
    state,  # noqa: ANN001
    ints,  # noqa: ANN001
    rows,  # noqa: ANN001
    steps,  # noqa: ANN001
):
    """The plain ticks from the present one (module doc), at most ``len(rows)``; returns (0: the rows are
    full, 1: Python must do the present tick; the ticks done).

    fn: addresses of mj_step and mj_contactForce; m, d: of the mjModel and the mjData; views: of
    :class:`RawData`. index: qpos (3) and dof (3) addresses of the angles, hip and torso bodies, feet sites
    (A, B), feet geoms (A, B), floor, motors (A, B), servos (A, B), telescopes' qpos (A, B), substeps, the
    BADQACC warning, the contacts' layout (:attr:`RawData.layout`). params: tick, min hip height, max
    flight, max step time, max slip, foot radius, leg length, planned step length, the swing clearance's
    clearance, the telescopes' range, its lead (:class:`lcw.engines.SwingClearance`), then E of
    legs A and B in stance (2 x 9, :meth:`lcw.engines.MujocoWalker.paper_state`). (C, L): the law's
    kernel arguments; times, limits, ref: the check instants after the last instant the controller was
    called at, and until: the next instant it must be (:class:`lcw.sim.CheckInstants`). state: t, t_dec,
    t_step, flight, min_fn, max_ratio, max_u (2), slip, slip_ref, the last tick's q (3) and dq (3), the
    motors' torques of legs A and B (updated), where the swing foot started the step (m ahead of the stance
    foot); ints: k, stance (0 A, 1 B), lifted, scuffs, the next check
    instant's index, instants passed, MuJoCo steps, ticks (updated). rows (n, ROW) and steps (n,): the
    ticks' records.
    """
    qpos, qvel, ctrl, xpos, xipos, sites, warnings, counts, clock, con_i, con_f = views
    sub = index[19]
    f6 = np.zeros(6)
    force = np.zeros((2, 2))
    touch = np.zeros(2, dtype=np.int64)
    x = np.empty(6)
    dx = np.empty(6)
    ws = np.zeros(5)
    a = np.empty(3)
    v = np.empty(3)
    n = 0
    while n < rows.shape[0]:
        t = state[0]
        s = ints[1]
        w = 1 - s
        for i in range(3):
            a[i] = qpos[index[i]]
            v[i] = qvel[index[3 + i]]
        e = 11 + 9 * s
        for r in range(3):
            x[r] = params[e + 3 * r] * a[0] + params[e + 3 * r + 1] * a[1] + params[e + 3 * r + 2] * a[2]
            x[3 + r] = params[e + 3 * r] * v[0] + params[e + 3 * r + 1] * v[1] + params[e + 3 * r + 2] * v[2]
        for i in range(6):
            if not math.isfinite(x[i]):
                return 1, n
        if warnings[index[20]] != 0:
            return 1, n
        hip = xpos[index[6], 2]
        if hip < params[1] or xipos[index[7], 2] < hip:
            return 1, n
        ncon = counts[0]
        if ncon > MAX_CONTACTS:
            return 1, n
        touch[0] = 0
        touch[1] = 0
        _contact_forces(fn, m, d, con_i, con_f, index[21:26], ncon, index[10:12], index[12], f6, force, touch)
        flight = 0.0 if (touch[0] or touch[1]) else state[3] + params[0]
        if flight > params[2] or t - state[2] > params[3]:
            return 1, n
        lifted, scuffs = ints[2], ints[3]  # the touchdown detector
        if not touch[w]:
            lifted = 1
        else:
            if lifted and sites[index[8 + w], 0] > sites[index[8 + s], 0]:
                return 1, n  # the touchdown
            if lifted:
                scuffs += 1
            lifted = 0
        # the instants due (t_dec < t_next <= t + 1e-9): checks passed, or Python calls the controller
        t_dec, j, passed = state[1], ints[4], 0
        t_next = times[j] if j < times.shape[0] else until
        while t_dec < t_next <= t + 1e-9:
            if j >= times.shape[0]:
                return 1, n  # the next decision instant
            if legs_off(ref[0], ref[1], ref[2], ref[3], t_next, x, limits[j, 0], limits[j, 1]):
                return 1, n  # a check instant whose condition holds
            passed += 1
            t_dec = t_next
            j += 1
            t_next = times[j] if j < times.shape[0] else until
        closed_loop_rhs(C, C, L, t, x, dx, ws)
        u0, u1 = ws[0], ws[1]
        if not (math.isfinite(u0) and math.isfinite(u1)):
            return 1, n
        rho = clearance_retraction(
            x[0], x[1], x[3], x[4], params[10], qpos[index[17 + s]], state[18], params[7], params[8],
            params[6], params[9],
        )  # fmt: skip
        fx, fz = (force[s, 0], force[s, 1]) if touch[s] else (0.0, 0.0)
        max_ratio, min_fn = state[5], state[4]
        if fz > 0.0:
            ratio = abs(fx) / fz
            if ratio > max_ratio:
                max_ratio = ratio
        if fz < min_fn:
            min_fn = fz
        slip = abs((sites[index[8 + s], 0] - params[5] * x[0]) - state[9])
        slip = slip if slip > state[8] else state[8]
        if slip > params[4]:
            return 1, n
        # the tick is plain: record it, set the commands, step
        state[1], state[3], state[4], state[5], state[8] = t_dec, flight, min_fn, max_ratio, slip
        state[6] = abs(u0) if abs(u0) > state[6] else state[6]
        state[7] = abs(u1) if abs(u1) > state[7] else state[7]
        state[10:16] = x
        state[16 + s], state[16 + w] = u0, u1
        ints[2], ints[3], ints[4], ints[5] = lifted, scuffs, j, ints[5] + passed
        row = rows[n]
        row[0] = t
        row[1:7] = x
        row[7], row[8], row[9], row[10] = u0, u1, fx, fz
        row[11] = sites[index[8 + s], 0]
        row[12], row[13] = qpos[index[17 + s]], qpos[index[17 + w]]
        steps[n] = ints[0]
        motor_s, motor_w = index[13 + s], index[13 + w]
        ctrl[motor_s] = u0
        ctrl[motor_w] = u1
        ctrl[index[15 + s]] = 0.0
        ctrl[index[15 + w]] = rho
        for _ in range(sub):
            call_pp(fn[0], m, d)
        ints[6] += sub
        ints[7] += 1
        state[0] = clock[0]
        n += 1
    return 0, n


class CompiledTicks:
    """The compiled ticks of one run of the MuJoCo engine (:func:`plain_ticks`): the raw views of its data,
    the constant arguments and the buffers. ``raw`` is None, and ``reason`` says why, when the data's layout
    is not the one :class:`RawData` knows (every tick then runs in Python).

    Args:
        mw, data: the MuJoCo walker and the run's data (settled: the stance foot touches the ground).
        options: the run's :class:`lcw.sim.SimulationOptions` (``min_hip_height``, ``max_step_time``).
        length: the orbit's step length (m), where the swing leg is back at full length
            (:class:`lcw.engines.SwingClearance`); each :meth:`run` is given the controller's.
    """

    ROWS = 4096
    """Ticks per call at most."""

    def __init__(self, mw: MujocoWalker, data: MjData, options: SimulationOptions, length: float) -> None:
        s = mw.settings
        self.data = data
        self.raw, self.reason = RawData.of(mw, data)
        angles = [mw.qpos[n] for n in ("stance_pivot", "swing_hip", "torso_hip")]
        dofs = [mw.dof[n] for n in ("stance_pivot", "swing_hip", "torso_hip")]
        legs = ("A", "B")
        index = [*angles, *dofs, mw.hip_body, mw.torso_body, *(mw.foot_site[g] for g in legs)]
        index += [*(mw.foot_geom[g] for g in legs), mw.floor, *(mw.motor[g] for g in legs)]
        index += [*(mw.servo[g] for g in legs), *(mw.qpos[mw.telescope[g]] for g in legs), s.substeps]
        self.index = np.array(index + [0, *([0] * 5)], dtype=np.int64)
        if self.raw is not None:
            self.index[20] = self.raw.badqacc
            self.index[21:26] = self.raw.layout
        o, r = options, s.retraction
        params = [s.tick, o.min_hip_height, s.max_flight, o.max_step_time, s.max_slip, s.foot_radius]
        params += [mw.walker.params.r, length, r.clearance, mw.walker.telescope_retraction, r.lead]
        E = mw.paper_maps
        self.params = np.array(params + list(E["A"].ravel()) + list(E["B"].ravel()), dtype=float)
        self.rows = np.empty((self.ROWS, ROW))
        self.steps = np.empty(self.ROWS, dtype=np.int64)

    def run(
        self,
        controller: Controller,
        loop: tuple[float, ...],
        k: int,
        stance: str,
        detector: TouchdownDetector,
        start: float,
        length: float,
    ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The plain ticks from the loop's state ``loop`` (t, t_dec, t_step, flight, min_fn, max_ratio, max_u
        (2), slip, slip_ref) in step k with ``stance`` ("A" or "B") in stance, the step started with the swing
        foot ``start`` (m) ahead of the stance foot and ``length`` (m) its planned step length (the
        swing clearance's), if the controller's law has a
        compiled form: (the rows were full, the state after them (:data:`STATE`), the counts (ints of
        :func:`plain_ticks`), the ticks' rows and steps); None otherwise (and when the data's contacts moved:
        ``raw`` is None from then on). The detector is updated."""
        raw = self.raw
        if raw is None:
            return None
        law_of = getattr(controller, "law", None)
        law = law_of(loop[0]) if callable(law_of) else None
        args = law.kernel_args() if law is not None else None
        if args is None:
            return None
        if not raw.matches(self.data):
            self.raw, self.reason = None, "mjData's contacts moved"
            return None
        t_dec = loop[1]
        checks_of = getattr(controller, "checks", None)
        checks = checks_of(t_dec) if callable(checks_of) else None
        if checks is not None:
            times, limits, reference = checks.kernel_args()
            until = checks.until
        else:
            times, limits, reference = np.zeros(0), np.zeros((0, 2)), (np.zeros((2, 1)), 0.0, 1.0, 0.0)
            upcoming = controller.next_update(t_dec)
            until = math.inf if upcoming is None else float(upcoming)
        self.params[7] = length
        state = np.zeros(STATE)
        state[:10] = loop
        state[18] = start
        ints = np.array(
            [k, 0 if stance == "A" else 1, detector.lifted, detector.scuffs, 0, 0, 0, 0], dtype=np.int64
        )
        C, L = args
        code, n = plain_ticks(
            raw.functions, raw.model, raw.data, raw.views, self.index, self.params, C, L, times, limits,
            reference, float(until), state, ints, self.rows, self.steps,
        )  # fmt: skip
        detector.lifted, detector.scuffs = bool(ints[2]), int(ints[3])
        return code == 0, state, ints, self.rows[:n], self.steps[:n]
