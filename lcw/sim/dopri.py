"""The compiled integrator: one single-support segment of the closed loop in one Numba call.

Between two decisions the closed loop is "plant of eq. (1) + the controller's law in force", both on
point-mass models (:class:`lcw.model.point_mass.PointMassModel`; the plant's and the controller's may
differ, e.g. a wrong torso mass). From Python every right-hand side costs tens of microseconds; the
arithmetic is a few hundred flops. This module integrates a whole segment in one compiled call, for any
law of :mod:`lcw.kernels.laws` (the law object says which, and how accurately it must be integrated:
:attr:`lcw.sim.CompiledLaw.accuracy_factor`).

Integrator: the embedded Runge-Kutta pair 5(4) of Dormand & Prince (J. Comput. Appl. Math. 6, 1980, the
"RK5(4)7M" tableau), first-same-as-last, local extrapolation (the 5th-order solution is propagated), error
norm ``sqrt(mean((err_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)) <= 1``, step factor
``0.9 err^(-1/5)`` within [0.2, 10] (no growth just after a rejection), starting step by the heuristic of
Hairer, Norsett & Wanner (Solving ODEs I, sec. II.4).
Events (the same as the SciPy path, :mod:`lcw.sim.scipy_path`): a sign change of the event function between
the ends of an accepted step (``g <= 0 <= g_new`` upward, ``g >= 0 >= g_new`` downward) is located by the
Illinois variant of regula falsi on the length of a partial step re-taken from the accepted step's start,
so the event state is a genuine 5th-order Runge-Kutta state, on the event surface to rounding. The steps
end on the simulator's sample times, so the samples are step ends; only the samples before an event inside a
step are partial steps, taken the same way. No dense-output formula is used. The method's parts are in
:mod:`lcw.sim.dopri_core`.

Check instants (:class:`lcw.sim.CheckInstants`): a controller that looks at the walker between its decisions
hands over those instants with what it looks for there; the kernel ends the segment at each instant and
starts the next one from there exactly as the simulator starts a segment (so the steps are those of one
segment per instant), evaluates the condition in compiled code, and returns to Python only where it holds.
"""

from __future__ import annotations

import math

import numpy as np

from lcw.kernels import njit
from lcw.kernels.polynomial import legs_off
from lcw.model.point_mass import PointMassModel
from lcw.sim.controller import CheckInstants
from lcw.sim.dopri_core import TABLEAU_A, TABLEAU_B4, TABLEAU_B5, TABLEAU_C, fixed_steps, segment
from lcw.sim.hybrid import DEFAULT_GUARD, Segment, failed_segment

_NO_CHECKS = (np.zeros(0), np.zeros((0, 2)), (np.zeros((2, 1)), 0.0, 1.0, 0.0))
"""The kernel arguments of no check instants (:meth:`lcw.sim.CheckInstants.kernel_args`)."""

ENDED_BY = (None, "impact", "hip", "torso", "check")
"""What ended a segment, by the kernel's code (0: the segment's end time; 4: a check instant whose condition
holds, :func:`integrate_segment_kernel`)."""


@njit(cache=True, error_model="numpy")
def _violates_contact(F, n0, n, mu):  # noqa: ANN001
    """A sample n0 <= j < n whose stance reaction pulls (F_y < 0) or leaves the friction cone
    (|F_x| / F_y > mu; F_y = 0 counts as outside), as :func:`lcw.sim.simulate` checks them."""
    for j in range(n0, n):
        fx, fy = F[j, 0], F[j, 1]
        if fy < 0.0 or (abs(fx) / fy if fy > 0.0 else math.inf) > mu:
            return True
    return False


@njit(cache=True, error_model="numpy")
def integrate_segment_kernel(  # noqa: ANN201
    P,  # noqa: ANN001
    Cm,  # noqa: ANN001
    L,  # noqa: ANN001
    t,  # noqa: ANN001
    t_end,  # noqa: ANN001
    x0,  # noqa: ANN001
    h,  # noqa: ANN001
    rtol,  # noqa: ANN001
    atol,  # noqa: ANN001
    t_step,  # noqa: ANN001
    r,  # noqa: ANN001
    min_hip,  # noqa: ANN001
    G,  # noqa: ANN001
    grid_start,  # noqa: ANN001
    dt,  # noqa: ANN001
    last,  # noqa: ANN001
    cap,  # noqa: ANN001
    checks,  # noqa: ANN001
    limits,  # noqa: ANN001
    ref,  # noqa: ANN001
    mu,  # noqa: ANN001
):
    """Integrate the closed loop from (t, x0) to t_end or the first event (see the module doc), through the
    check instants ``checks`` before t_end.

    P, Cm: plant and controller models (:attr:`lcw.model.point_mass.PointMassModel.args`); L: the law
    (its ``kernel_args``, :mod:`lcw.kernels.laws`).
    h: first step to try (<= 0: choose). Events: the guard G (:func:`_event_values`) counts only after
    ``t_step + 1e-6`` (the step's start) and with q1 > q2; r (m), min_hip (m) of the hip event. Samples: the
    times ``grid_start + j dt`` (as numpy.arange spaces them) after ``last + 1e-12`` and before the segment's
    end ``- 1e-12``, then the end itself; at most ``cap``.

    Check instants (increasing times, s): the segment ends at each and the next one starts there as the
    simulator starts a segment (the step to try carried over, the sample grid continued after the last
    sample before the end, the end sampled), so the steps are those of one segment per check instant. It
    returns at a check instant (ended_by code 4) only when the legs are off the leg reference
    ``ref = (coefficients, t0, eta, fade)`` by more than ``limits[j]`` (rad, rad/s;
    :func:`lcw.kernels.polynomial.legs_off`), at the end of a segment with a sample out of the contact's
    bounds when ``mu >= 0`` (the simulator ends the run there: pulling normal force, or friction ratio above
    mu), or when a later segment fails (the next call from there fails the same way).

    Returns (status: 0 ok, 1 step size underflow; t reached (s); state there (6,); ended_by code
    (:data:`ENDED_BY`); sample times, states, u, F; next step to try (s); right-hand side evaluations;
    accepted steps; rejected steps; start of the sample grid of the next segment (s)).
    """
    T = np.empty(cap)
    X = np.empty((cap, 6))
    U = np.empty((cap, 2))
    F = np.empty((cap, 2))
    y = x0.copy()
    y0 = np.empty(6)
    coef, ref_t0, ref_eta, fade = ref
    n = 0
    n_eval = 0
    n_acc = 0
    n_rej = 0
    j = 0
    while True:
        at_check = j < checks.shape[0] and checks[j] < t_end
        t0, n0, h0 = t, n, h
        y0[:] = y
        status, t, ended, n, h_next, ne, na, nr = segment(
            P, Cm, L, t, checks[j] if at_check else t_end, y, h, rtol, atol, t_step, r, min_hip, G,
            grid_start, dt, last, T, X, U, F, n
        )  # fmt: skip
        n_eval += ne
        n_acc += na
        n_rej += nr
        if status != 0 and j > 0:  # hand back at the last check instant: the next call fails there
            status, t, n, h_next, ended = 0, t0, n0, h0, 4
            y[:] = y0
            break
        if n - n0 > 1:  # the simulator continues the grid after the segment's last sample before its end
            grid_start = T[n - 2] + dt
        if status != 0 or ended != 0 or not at_check:
            break
        if mu >= 0.0 and _violates_contact(F, n0, n, mu):  # the simulator ends the run at this segment
            ended = 4
            break
        if legs_off(coef, ref_t0, ref_eta, fade, t, y, limits[j, 0], limits[j, 1]):
            ended = 4
            break
        last = t
        h = h_next
        j += 1
    return (
        status,
        t,
        y,
        ended,
        T[:n].copy(),
        X[:n].copy(),
        U[:n].copy(),
        F[:n].copy(),
        h_next,
        n_eval,
        n_acc,
        n_rej,
        grid_start,
    )


def integrate_segment(
    plant: PointMassModel,
    law_args: tuple,
    accuracy_factor: float,
    t: float,
    t_end: float,
    x: np.ndarray,
    *,
    rtol: float,
    atol: float,
    step_start: float,
    min_hip_height: float,
    hip_radius: float,
    sample_start: float,
    sample_dt: float,
    last_sample: float,
    first_step: float = 0.0,
    guard: np.ndarray | None = None,
    checks: CheckInstants | None = None,
    mu: float | None = None,
) -> tuple[Segment, float]:
    """Integrate the closed loop ``plant`` + ``law`` from (t, x) to t_end or the first event (module doc),
    through the check instants before t_end. Returns the :class:`lcw.sim.hybrid.Segment` (failed if the step
    size underflowed: the state stopped being integrable; ended by "check" at a check instant whose
    condition holds, with :attr:`lcw.sim.hybrid.Segment.next_sample` set) and the step size (s) to try first
    in the next segment.

    Args:
        plant: the plant's point-mass model; law_args: the kernel arguments of the controller's law in force
            (:meth:`lcw.sim.CompiledLaw.kernel_args`).
        accuracy_factor: the step control holds the local error below this factor times ``rtol``, ``atol``
            (:attr:`lcw.sim.CompiledLaw.accuracy_factor`).
        rtol, atol: the simulator's tolerances (relative; rad and rad/s).
        step_start: start time of the present step (s): the guard counts only after step_start + 1e-6 s.
        min_hip_height: hip height (m) below which the walker has fallen; hip_radius: leg length r (m).
        sample_start, sample_dt, last_sample: the sample grid ``sample_start + j sample_dt`` (s), kept after
            ``last_sample + 1e-12`` and before the segment's end ``- 1e-12``; the end is always sampled.
        first_step: the step size (s) to try first (<= 0: chosen by the starting-step heuristic).
        guard: the guard's kernel arguments (:meth:`lcw.sim.hybrid.Guard.kernel_args`; default
            :class:`lcw.sim.hybrid.FootContact`).
        checks: the controller's check instants (:class:`lcw.sim.CheckInstants`; those before t_end count):
            the steps are those of one segment per check instant, and the segment ends at the first whose
            condition holds (:func:`integrate_segment_kernel`); None: none.
        mu: with checks, the segment also ends at a check instant after a sample whose stance reaction is
            out of the friction cone of ``mu`` or pulls (None: no such end).
    """
    times, limits, reference = _NO_CHECKS if checks is None else checks.kernel_args()
    cap = max(int(math.ceil((t_end - sample_start) / sample_dt)), 0) + 3 + 2 * times.shape[0]
    x = np.ascontiguousarray(x, dtype=float)
    C, L = law_args
    factor = float(accuracy_factor)
    G = np.ascontiguousarray(DEFAULT_GUARD.kernel_args() if guard is None else guard, dtype=float)
    out = integrate_segment_kernel(
        plant.args,
        C,
        L,
        float(t),
        float(t_end),
        x,
        float(first_step),
        factor * float(rtol),
        factor * float(atol),
        float(step_start),
        float(hip_radius),
        float(min_hip_height),
        G,
        float(sample_start),
        float(sample_dt),
        float(last_sample),
        cap,
        times,
        limits,
        reference,
        -1.0 if mu is None else float(mu),
    )
    status, t_out, x_out, ended, ts, xs, us, fs, h_next, n_eval, n_acc, _n_rej, grid = out
    if status != 0:
        return failed_segment(float(t_out), x, "required step size is less than the spacing of numbers"), 0.0
    segment = Segment(
        float(t_out), x_out, ENDED_BY[ended], ts, xs, us, fs, int(n_eval), int(n_acc), next_sample=float(grid)
    )
    return segment, float(h_next)


__all__ = [
    "ENDED_BY",
    "TABLEAU_A",
    "TABLEAU_B4",
    "TABLEAU_B5",
    "TABLEAU_C",
    "fixed_steps",
    "integrate_segment",
    "integrate_segment_kernel",
]
