"""The quadratic program of eq. (20), solved with ProxSuite's dense ProxQP.

One Gauss-Newton step of the decision linearizes psi+ around the current p_k,
``psi+(p) ~ r_k + J (p - p_k)`` with ``r_k = psi+(p_k) - S1^f`` (:mod:`lcw.planning.prediction`), and solves::

    min_p   || r_k + J (p - p_k) ||_Q^2 + (other least-squares rows) + || p ||_R^2
    s.t.    l <= C p <= u       (trust region and bounds on p: hard;
                                 linearized torque / contact constraints: hard or softened by one slack)

This module is the generic weighted least-squares QP with linear inequalities; the decision problem
(:mod:`lcw.rhc.problem`) fills in the rows. One :class:`proxsuite.proxqp.dense.QP` object is built at the
first solve and reused with ``update`` + ``solve`` for every later decision; the problem size is fixed at
construction. By default every solve starts from ProxQP's equality-constrained initial guess (see
``warm_start``). A solve that does not reach PROXQP_SOLVED is repeated (same object) from the cold start if it
was warm started, then once with the other column scaling (``retries`` counts these); only a solve that fails
every way is a failure.

Conditioning: the constraint rows mix N m, N and rad, so every row is normalized to unit norm before
ProxQP's own equilibration (without it ProxQP often ran out of iterations on the controller's problems).
Jacobi scaling of the unknowns (``column_scaling``) is available but off: combined with the row
normalization it made ProxQP report spurious infeasibility on narrow feasible sets (10 of 300 random
problems). Rows that do not depend on x at all are dropped from the solve (bounds relaxed): no decision
can change them; the caller checks them on the nonlinear prediction.

Polishing (``polish``, on by default without soft rows): ProxQP first solves to a loose tolerance
(``polish_eps``), which it reaches in few iterations; the rows its duals mark active are then taken as
equalities and the KKT system of that equality-constrained least-squares problem is solved directly; while
a row is violated (the most violated one is added) or a multiplier has the wrong sign (it is dropped), the
active set is corrected and the system solved again (at most 2 n + 10 times). The result is accepted only if
it satisfies every KKT condition of the original problem (stationarity, all rows within their bounds,
multipliers of the right sign, to 1e-9 relative): the exact optimum of a convex QP. Otherwise ProxQP solves
again to ``eps_abs``. On ill-conditioned problems
(the 2-step horizon: 11 unknowns, Hessian condition 1e10) ProxQP alone at 1e-9 can take thousands of
iterations (1.3 s measured); polishing answers the same problem in milliseconds.

Soft rows (``soft``, :class:`SoftRows`): the rows marked soft may be violated by one shared slack
``sigma >= 0``, in the units of the unit-normalized rows (the unknowns' units), penalized by
``linear sigma + quadratic sigma^2``. The QP is then feasible whenever the hard rows are, and returns the
least-violating solution when the soft rows cannot all be met; :attr:`QPResult.max_violation` reports it. The
linear part makes the penalty *exact*: if the problem with every row hard is feasible and ``linear`` is
larger than the sum of the absolute values of its soft rows' multipliers (unit-normalized rows), its
solution is the soft problem's, with sigma = 0 (the slack's optimality condition at sigma = 0 is
``linear - sum |z_i| >= 0``, whatever ``quadratic``). A purely quadratic penalty is never exact: it violates
every active row by a little.
"""

from __future__ import annotations

import math
import os
import sys
import types
import warnings
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError, check_fields


def _import_proxsuite() -> types.ModuleType:
    """ProxSuite with its portable (SSE2) build rather than its AVX2 / AVX-512 one, for bit-reproducible runs.

    ProxSuite picks the widest vector build the CPU supports. Those builds keep the LDLT factor in a buffer
    aligned to 16 bytes only (``SimdAlignedSystemAlloc::min_align = min(alignof(max_align_t), vector
    bytes)`` in proxsuite/linalg/dense/ldlt.hpp), so its address modulo 32 depends on the heap's history and
    the factorization's rounding with it: the same problem solved on two QP objects, or in two processes,
    gave solutions a few ulps apart, which an ill-conditioned decision (the 2-step horizon) amplified into a
    different plan. The 16-byte vectors of the portable build are always aligned, and it is as fast on these
    small problems. ProxSuite's own choice is made from ``proxsuite.instructionset``; a stand-in that reports
    no AVX makes it load the portable module. ``LCW_PROXSUITE_SIMD=1`` keeps ProxSuite's choice.
    """
    keep_choice = os.environ.get("LCW_PROXSUITE_SIMD") == "1"
    if "proxsuite" in sys.modules or keep_choice:
        import proxsuite

        if not keep_choice and _build_name(proxsuite) != "proxsuite_pywrap":
            warnings.warn(
                f"proxsuite was imported before lcw and uses {_build_name(proxsuite)}: "
                "QP solutions may differ in the last bits between runs (heap alignment); "
                "import lcw first for bit-reproducible runs",
                RuntimeWarning,
                stacklevel=3,
            )
        return proxsuite
    stand_in = types.ModuleType("proxsuite.instructionset")
    vars(stand_in).update(has_AVX2=lambda: False, has_AVX512F=lambda: False)
    sys.modules["proxsuite.instructionset"] = stand_in
    try:
        import proxsuite
    finally:
        if sys.modules.get("proxsuite.instructionset") is stand_in:
            del sys.modules["proxsuite.instructionset"]
    return proxsuite


def _build_name(module: types.ModuleType) -> str:
    return getattr(getattr(module, "_submodule", None), "__name__", "?").rsplit(".", 1)[-1]


proxsuite = _import_proxsuite()
PROXSUITE_BUILD = _build_name(proxsuite)
"""The ProxSuite extension in use: ``proxsuite_pywrap`` (portable, bit-reproducible), or a vector build
(``proxsuite_pywrap_avx2`` / ``_avx512``, whose solutions depend on heap alignment in their last bits)."""


@dataclass(frozen=True)
class SoftRows:
    """The penalty of the slack of the soft rows (module doc).

    Attributes:
        linear: weight of sigma (the objective's units per unit of slack), >= 0; above the sum of the soft
            rows' multipliers the penalty is exact.
        quadratic: weight of sigma^2, >= 0. At least one of the two is > 0.
    """

    linear: float = 0.0
    quadratic: float = 0.0

    def __post_init__(self) -> None:
        def weight(x: float) -> bool:
            return x >= 0 and math.isfinite(x)

        ok = weight(self.linear) and weight(self.quadratic)
        check_fields(self, {"linear": ok and self.linear + self.quadratic > 0, "quadratic": ok})


@dataclass(frozen=True)
class QPResult:
    """Outcome of one solve.

    Attributes:
        x: the solution (meaningful only if ``ok``).
        ok: ProxSuite reported PROXQP_SOLVED and the result is finite.
        status: ProxSuite's status name.
        iterations: ProxSuite iterations.
        objective: value of the least-squares objective (without the slack penalty) at x.
        max_violation: largest violation ``max(l - Cx, Cx - u, 0)`` over the rows that depend on x, in the
            rows' own units.
        slack: the slack sigma (0 without soft rows).
        polished: the solution is the polished one (exact KKT point of the guessed active set).
    """

    x: np.ndarray
    ok: bool
    status: str
    iterations: int
    objective: float
    max_violation: float
    slack: float
    polished: bool = False


class LeastSquaresQP:
    """``min ||A x - b||_W^2 + ||x||_R^2  s.t.  l <= C x <= u`` with a reusable ProxSuite dense QP.

    Args:
        n: number of unknowns.
        n_in: number of inequality rows of C (fixed for the object's lifetime).
        eps_abs: ProxSuite absolute tolerance (ProxSuite's own default 1e-5 is too loose for a deadbeat
            torso target).
        max_iter: ProxSuite iteration limit.
        soft: the penalty of the soft rows' slack (:class:`SoftRows`); None makes every row hard.
        column_scaling: also solve in Jacobi-scaled unknowns (unit Hessian diagonal).
        warm_start: start ProxQP from the previous result (``WARM_START_WITH_PREVIOUS_RESULT``) instead of
            its equality-constrained initial guess. Off by default: each Gauss-Newton step is a new
            linearization, and warm starts from the previous one occasionally sent ProxQP into ~10^5 inner
            iterations (18 s for one 4-variable QP) or a spurious infeasibility; cold solves take < 1 ms.
        polish: solve to ``polish_eps`` first and polish (module doc); only without ``soft``.
        polish_eps: ProxSuite absolute tolerance of the solve before polishing.
    """

    def __init__(
        self,
        n: int,
        n_in: int,
        eps_abs: float = 1e-9,
        max_iter: int = 300,
        soft: SoftRows | None = None,
        column_scaling: bool = False,
        warm_start: bool = False,
        polish: bool = True,
        polish_eps: float = 1e-6,
    ) -> None:
        if n < 1 or n_in < 0:
            raise ControllerError(f"QP needs n >= 1 unknowns and n_in >= 0 rows, got n = {n}, n_in = {n_in}")
        if soft is not None and not isinstance(soft, SoftRows):
            raise ControllerError(f"soft must be a SoftRows penalty or None, got {soft!r}")
        for name, eps in (("eps_abs", eps_abs), ("polish_eps", polish_eps)):
            if not (eps > 0 and np.isfinite(eps)):
                raise ControllerError(f"ProxQP tolerance {name} must be a positive number, got {eps}")
        self.n = n
        self.n_in = n_in
        self.soft = soft
        self.column_scaling = column_scaling
        self.warm_start = warm_start
        self.polish = polish and soft is None
        self.polish_eps = polish_eps
        self.eps_abs = eps_abs
        self.polished = 0
        n_var = n + (1 if soft is not None else 0)
        n_rows = 2 * n_in + 1 if soft is not None else n_in
        self._qp = proxsuite.proxqp.dense.QP(n_var, 0, n_rows)
        self._qp.settings.eps_abs = eps_abs
        self._qp.settings.eps_rel = 0.0
        self._qp.settings.max_iter = max_iter
        self._qp.settings.max_iter_in = 200
        self._qp.settings.verbose = False
        self._initialized = False
        self.solves = 0
        self.failures = 0
        self.retries = 0

    def solve(
        self,
        A: np.ndarray,
        b: np.ndarray,
        weights: np.ndarray,
        regularization: np.ndarray | float,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        soft: np.ndarray | None = None,
    ) -> QPResult:
        """Solve the problem.

        Args:
            A, b, weights: the least-squares rows and the diagonal of W (>= 0).
            regularization: diagonal of R (>= 0), scalar or (n,).
            C, lower, upper: the inequality rows (n_in of them); a bound may be -inf or +inf (one-sided).
            soft: boolean mask of the soft rows (only with the object's ``soft`` penalty; default: none soft).
        """
        n, m = self.n, self.n_in
        A = np.atleast_2d(np.asarray(A, dtype=float))
        b = np.asarray(b, dtype=float)
        w = np.asarray(weights, dtype=float)
        reg = np.broadcast_to(np.asarray(regularization, dtype=float), (n,))
        C = np.asarray(C, dtype=float).reshape(m, n)
        lower = np.asarray(lower, dtype=float).reshape(m)
        upper = np.asarray(upper, dtype=float).reshape(m)
        if A.shape[1] != n or b.shape != (A.shape[0],) or w.shape != b.shape:
            raise ValueError(f"shapes: A {A.shape}, b {b.shape}, weights {w.shape} for n = {n}")
        if np.any(lower > upper) or np.any(np.isnan(lower)) or np.any(np.isnan(upper)):
            raise ValueError("every lower bound must be <= its upper bound (infinite bounds are allowed)")
        Aw = A * w[:, None]
        H = Aw.T @ A + np.diag(reg)
        H = 0.5 * (H + H.T)
        g = Aw.T @ b
        soft_mask = np.zeros(m, bool) if soft is None else np.asarray(soft, bool).reshape(m)
        polished = None
        self.solves += 1
        if self.polish:
            # loose solve, Jacobi-scaled first: ill-conditioned problems converge there in few iterations
            # (a spurious infeasibility of that scaling only costs the fallback)
            info, y, d = self._proxqp(H, g, C, lower, upper, soft_mask, self.polish_eps, True)
            if info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED and np.all(np.isfinite(y)):
                polished = self.kkt_point(H, g, C, lower, upper, d * y[:n], np.array(self._qp.results.z))
        if polished is not None:
            x, ok, status, slack, finite = polished, True, "PROXQP_SOLVED", 0.0, True
            self.polished += 1
            iterations = int(self._qp.results.info.iter)
        else:
            info, y, d = self._proxqp(H, g, C, lower, upper, soft_mask, self.eps_abs)
            status = str(info.status).split(".")[-1]
            x = d * y[:n]
            slack = float(y[n]) if self.soft is not None else 0.0
            finite = bool(np.all(np.isfinite(y)))
            ok = info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED and finite
            iterations = int(info.iter)
        if not ok:
            self.failures += 1
        kept = np.linalg.norm(C, axis=1) > 1e-9 * max(
            1.0, float(np.max(np.linalg.norm(C, axis=1))) if m else 1.0
        )
        if finite:
            cx = C @ x
            viol = float(np.max(np.concatenate([(lower - cx)[kept], (cx - upper)[kept], [0.0]])))
            obj = float(np.sum(w * (A @ x - b) ** 2) + np.sum(reg * x**2))
        else:
            viol, obj = np.inf, np.inf
        return QPResult(x, ok, status, iterations, obj, viol, slack, polished is not None)

    def _proxqp(
        self,
        H: np.ndarray,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        soft_mask: np.ndarray,
        eps_abs: float,
        column_scaling: bool | None = None,
    ) -> tuple:
        """ProxQP on the problem, with the retries of the module doc, starting with ``column_scaling``
        (default: the object's); returns (info, solution y, column scale d) with x = d y."""
        qp = self._qp
        qp.settings.eps_abs = eps_abs
        solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        guess = proxsuite.proxqp.InitialGuess
        first = self.column_scaling if column_scaling is None else column_scaling
        attempts = [(first, self.warm_start)]
        if self.warm_start:
            attempts.append((first, False))
        attempts.append((not first, False))
        d = np.ones(self.n)
        for k, (column_scaling, warm) in enumerate(attempts):
            Hq, gq, Cq, lq, uq, d, _ = self._scaled(H, g, C, lower, upper, soft_mask, column_scaling)
            if not self._initialized:
                qp.init(Hq, gq, None, None, Cq, lq, uq)
                self._initialized = True
            else:
                qp.settings.initial_guess = (
                    guess.WARM_START_WITH_PREVIOUS_RESULT
                    if warm
                    else guess.EQUALITY_CONSTRAINED_INITIAL_GUESS
                )
                qp.update(Hq, gq, None, None, Cq, lq, uq, update_preconditioner=True)
            qp.solve()
            if k > 0:
                self.retries += 1
            if qp.results.info.status == solved:
                break
        return qp.results.info, np.array(qp.results.x, dtype=float), d

    def kkt_point(
        self,
        H: np.ndarray,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        x0: np.ndarray,
        z: np.ndarray,
    ) -> np.ndarray | None:
        """The exact KKT point for the active set of a loose solution x0 with row duals z (> 0 at an upper
        bound, < 0 at a lower one; any positive row scaling keeps the signs), if it is the optimum of the
        whole problem (module doc), else None. Minimizes ``x^T H x - 2 g^T x`` s.t. lower <= C x <= upper."""
        n = self.n
        norms = np.linalg.norm(C, axis=1)
        live = norms > 1e-9 * max(1.0, float(np.max(norms)) if norms.size else 1.0)
        inv = 1.0 / np.where(live, norms, 1.0)
        Cn = C * inv[:, None]  # unit rows: violations in the unknowns' units
        lo_n, up_n = lower * inv, upper * inv
        equal = live & np.isfinite(up_n) & np.isfinite(lo_n) & (up_n - lo_n <= 1e-12 * (1.0 + np.abs(up_n)))
        cx = Cn @ x0
        near = 1e-4 * (1.0 + np.abs(x0).max())
        dual = 1e-9 * max(1.0, float(np.abs(z).max()) if z.size else 1.0)
        side = np.zeros(C.shape[0], int)  # +1: at the upper bound, -1: at the lower bound
        side[live & (z > dual) & (up_n - cx < near)] = 1
        side[live & (z < -dual) & (cx - lo_n < near)] = -1
        side[equal] = 1
        scale = max(1.0, float(np.abs(2.0 * g).max()), float(np.abs(2.0 * H).max()))
        tol = 1e-9
        for _ in range(2 * n + 10):  # active-set corrections of ProxQP's guess
            act = np.flatnonzero(side)
            if act.size > n:
                return None
            E = Cn[act]
            e = np.where(side[act] > 0, up_n[act], lo_n[act])
            k = act.size
            K = np.zeros((n + k, n + k))
            K[:n, :n] = 2.0 * H
            K[:n, n:] = E.T
            K[n:, :n] = E
            try:
                sol = np.linalg.solve(K, np.concatenate([2.0 * g, e]))
            except np.linalg.LinAlgError:
                return None
            x, nu = sol[:n], sol[n:]
            if not np.all(np.isfinite(sol)):
                return None
            # min f s.t. rows: grad f + E^T nu = 0 with nu >= 0 at an upper bound, <= 0 at a lower bound
            wrong = np.where(equal[act], 0.0, side[act] * nu)
            cxn = Cn @ x
            excess = np.where(live & (side == 0), np.maximum(lo_n - cxn, cxn - up_n), -np.inf)
            worst = int(np.argmax(excess)) if excess.size else 0
            xtol = tol * (1.0 + np.abs(x).max())
            if excess.size and excess[worst] > xtol:
                side[worst] = 1 if cxn[worst] > up_n[worst] else -1  # add the most violated row
            elif wrong.size and wrong.min() < -tol * scale:
                side[act[int(np.argmin(wrong))]] = 0  # drop the multiplier of the wrong sign
            else:
                stationary = np.abs(2.0 * H @ x - 2.0 * g + E.T @ nu).max(initial=0.0) <= tol * scale
                return x if stationary else None
        return None

    def _scaled(
        self,
        H: np.ndarray,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        soft: np.ndarray,
        column_scaling: bool,
    ) -> tuple[np.ndarray, ...]:
        """ProxQP's (H, g, C, l, u) of the (optionally Jacobi-scaled, row-normalized) problem, the column
        scaling d (x = d y) and the mask of rows that do not depend on x."""
        n, m = self.n, self.n_in
        if column_scaling:
            diag = np.sqrt(np.maximum(np.diag(H), 0.0))
            d = np.where(diag > 0.0, 1.0 / np.where(diag > 0.0, diag, 1.0), 1.0)
        else:
            d = np.ones(n)
        Hs = 2.0 * (d[:, None] * H * d[None, :])
        gs = -2.0 * d * g
        Cs = C * d[None, :]
        norms = np.linalg.norm(Cs, axis=1)
        flat = norms <= 1e-9 * max(1.0, float(np.max(norms)) if m else 1.0)
        inv = 1.0 / np.where(flat, 1.0, norms)
        Cs = Cs * inv[:, None]
        Cs[flat] = 0.0
        ls = np.where(flat, -1.0, lower * inv)
        us = np.where(flat, 1.0, upper * inv)
        far = 1e20  # ProxQP takes +-1e20 as "no bound" (one-sided rows come with an infinite bound)
        ls = np.where(np.isfinite(ls), ls, -far)
        us = np.where(np.isfinite(us), us, far)
        if self.soft is None:
            return Hs, gs, Cs, ls, us, d, flat
        sig = soft.astype(float)
        Hq = np.zeros((n + 1, n + 1))
        Hq[:n, :n] = Hs
        Hq[n, n] = 2.0 * self.soft.quadratic
        gq = np.concatenate([gs, [self.soft.linear]])
        # l - sigma <= c x  and  c x <= u + sigma (the same rows twice, each relaxed on one side)
        pos = np.zeros((1, n + 1))
        pos[0, n] = 1.0
        Cq = np.vstack([np.hstack([Cs, -sig[:, None]]), np.hstack([Cs, sig[:, None]]), pos])
        lq = np.concatenate([np.full(m, -far), ls, [0.0]])
        uq = np.concatenate([us, np.full(m, far), [far]])
        return Hq, gq, Cq, lq, uq, d, flat
