"""The LP of the paper's §3, solved with HiGHS (``highspy``) directly.

Unknowns: template coefficients ``c`` (``m``) and a decrease margin ``t``.  For each trace
point ``x_k`` with scaled squared norm ``s_k = |x_k / r|^2`` (``r`` the domain half-widths)::

    maximise  t
    s.t.      lie_basis(x_k) . c + t s_k <= 0        (W decreases: grad W . f <= -t s_k)
              phi(x_k) . c >= eps s_k               (W positive away from the origin)
              -1 <= c_i <= 1                         (normalisation: the LP is bounded)

Decrease uses the derivative form ``grad W(x_k) . f(x_k)`` rather than the difference
``W(x_{k+1}) - W(x_k)``: the row is then the very condition the verifier proves, evaluated on
the same CasADi graph, and it does not depend on the integrator's step size.
If the optimum has ``t <= epsilon`` no template function decreases on all points with a
margin: the result is ``INFEASIBLE`` (a typed result, not an exception).

Only a few rows are active at the optimum, so the LP is solved on a subset of rows and the
most violated remaining rows are added until none is violated (exactly the full optimum).

For a purely quadratic template, ``W = x^T P x``; when ``P`` is not positive definite the
eigenvector ``v`` of its smallest eigenvalue gives the cutting plane ``phi(v) . c >= eps |v|^2``
(``phi(v) . c = v^T P v``), and the LP is solved again.

The module has one result type (:class:`LPResult`, whose :class:`LPStatus` is derived from
HiGHS's model status: a solve that stops for any other reason than a proof of infeasibility
is never called infeasible), one HiGHS setup (:func:`highs_solve`), and one active-set loop
(:func:`active_set`) for this LP and the level-set LP (:func:`solve_level_lp`).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import StrEnum

import highspy
import numpy as np

from ..template.basis import Template

#: rows solved first by the active set, and rows added per round (:func:`active_set`)
ACTIVE_START, ACTIVE_ADD = 600, 600


class LPStatus(StrEnum):
    """How an LP ended, derived from HiGHS's ``HighsModelStatus`` (:func:`lp_status`).

    Only ``OPTIMAL`` carries a solution.  ``INFEASIBLE`` is HiGHS's proof of infeasibility,
    or (:func:`solve_lp`) an optimum whose margin is not above ``epsilon``; every other value
    says the LP gave no answer, and must not be reported as infeasible.
    """

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    INFEASIBLE_OR_UNBOUNDED = "infeasible_or_unbounded"   # presolve could not tell which
    TIME_LIMIT = "time_limit"
    ITERATION_LIMIT = "iteration_limit"
    OTHER_LIMIT = "other_limit"        # objective bound/target, solution or memory limit
    INTERRUPTED = "interrupted"
    SOLVER_ERROR = "solver_error"      # HiGHS's load, model, presolve, solve, postsolve error
    UNKNOWN = "unknown"                # not set, unknown, or an empty model (rows unchecked)


_BY_HIGHS_NAME = {
    "kOptimal": LPStatus.OPTIMAL, "kInfeasible": LPStatus.INFEASIBLE,
    "kUnbounded": LPStatus.UNBOUNDED, "kUnboundedOrInfeasible": LPStatus.INFEASIBLE_OR_UNBOUNDED,
    "kTimeLimit": LPStatus.TIME_LIMIT, "kIterationLimit": LPStatus.ITERATION_LIMIT,
    "kObjectiveBound": LPStatus.OTHER_LIMIT, "kObjectiveTarget": LPStatus.OTHER_LIMIT,
    "kSolutionLimit": LPStatus.OTHER_LIMIT, "kMemoryLimit": LPStatus.OTHER_LIMIT,
    "kInterrupt": LPStatus.INTERRUPTED, "kHighsInterrupt": LPStatus.INTERRUPTED,
    "kLoadError": LPStatus.SOLVER_ERROR, "kModelError": LPStatus.SOLVER_ERROR,
    "kPresolveError": LPStatus.SOLVER_ERROR, "kSolveError": LPStatus.SOLVER_ERROR,
    "kPostsolveError": LPStatus.SOLVER_ERROR,
    "kNotset": LPStatus.UNKNOWN, "kUnknown": LPStatus.UNKNOWN, "kModelEmpty": LPStatus.UNKNOWN,
}


def lp_status(model_status: highspy.HighsModelStatus) -> LPStatus:
    """The :class:`LPStatus` of a HiGHS model status (by name; a status that a later HiGHS
    adds is ``UNKNOWN``, never ``OPTIMAL`` or ``INFEASIBLE``)."""
    return _BY_HIGHS_NAME.get(model_status.name, LPStatus.UNKNOWN)


@dataclass(frozen=True, eq=False)
class LPResult:
    """The outcome of :func:`solve_lp` or :func:`solve_level_lp`.

    ``coefficients`` (``None`` unless ``ok``) define ``W = c . phi``; ``margin`` is the LP's
    decrease margin (see each solver).  ``rows`` counts the constraint rows of the last model
    HiGHS solved (the active set's rows, cutting planes and fixed rows), ``rounds`` the HiGHS
    solves (active-set rounds over all cutting planes), ``iterations`` their simplex
    iterations.  ``highs_status`` is HiGHS's text for the last solve's model status.
    ``slack`` and ``penalty`` belong to the level-set LP (``None`` and 0 otherwise).
    """

    status: LPStatus
    coefficients: np.ndarray | None
    margin: float
    rows: int
    seconds: float
    message: str = ""
    rounds: int = 0
    iterations: int = 0
    cuts: int = 0
    highs_status: str = ""
    slack: np.ndarray | None = None
    penalty: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status is LPStatus.OPTIMAL


# -- HiGHS: one setup for every LP ----------------------------------------------------------
Rows = tuple[np.ndarray, np.ndarray, np.ndarray]   # row-wise sparse: (start, index, value)


@dataclass(frozen=True, eq=False)
class Solution:
    """One HiGHS solve: ``x`` (empty unless ``OPTIMAL``), HiGHS's status text, counts."""

    status: LPStatus
    text: str
    x: np.ndarray
    rows: int
    iterations: int

    @property
    def ok(self) -> bool:
        return self.status is LPStatus.OPTIMAL


_BANNER_SHOWN = False


def _new_highs() -> highspy.Highs:
    """A silent HiGHS instance.  HiGHS prints a banner from C++ on the first construction in a
    process, before options can be set; stdout's file descriptor is muted around it so that
    ``symbarrier verify --json`` prints only JSON."""
    global _BANNER_SHOWN
    if _BANNER_SHOWN:
        h = highspy.Highs()
    else:
        sys.stdout.flush()
        saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        try:
            h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)
        _BANNER_SHOWN = True
    h.setOptionValue("output_flag", False)
    return h


def dense_rows(A: np.ndarray) -> Rows:
    """The dense matrix ``A`` in HiGHS's row-wise sparse format (its nonzeros, row by row)."""
    nz = A != 0
    return (np.r_[0, np.cumsum(nz.sum(axis=1))].astype(np.int32),
            np.nonzero(nz)[1].astype(np.int32), A[nz])


def block_rows(blocks: list[tuple[np.ndarray, np.ndarray]]) -> Rows:
    """Row-wise arrays of the stacked dense blocks ``(A, cols)`` (``cols`` = the column index
    of each column of ``A``)."""
    starts, index, value = [np.zeros(1, np.int64)], [], []
    offset = 0
    for A, cols in blocks:
        A = np.asarray(A, float).reshape(-1, len(cols))
        nz = A != 0
        r, k = np.nonzero(nz)
        index.append(np.asarray(cols)[k])
        value.append(A[r, k])
        starts.append(offset + np.cumsum(nz.sum(axis=1)))
        offset += int(nz.sum())
    return (np.concatenate(starts).astype(np.int32), np.concatenate(index).astype(np.int32),
            np.concatenate(value))


def highs_solve(cost: np.ndarray, col_lo: np.ndarray, col_hi: np.ndarray, rows: Rows,
                row_lo: np.ndarray, row_hi: np.ndarray, *, maximize: bool = False,
                time_limit: float = math.inf, threads: int | None = None,
                options: Mapping[str, object] | None = None) -> Solution:
    """``min`` (or ``max``) ``cost . x``  s.t.  ``row_lo <= A x <= row_hi``,
    ``col_lo <= x <= col_hi`` (``A`` row-wise in ``rows``; ``±inf`` = no bound), on a silent
    HiGHS instance.  ``time_limit`` (seconds), ``threads`` (``None``: HiGHS's default) and any
    further HiGHS ``options`` are set before the solve."""
    h = _new_highs()
    if math.isfinite(time_limit):
        h.setOptionValue("time_limit", max(float(time_limit), 0.0))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    for key, value in (options or {}).items():
        h.setOptionValue(key, value)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = len(cost), len(rows[0]) - 1
    lp.col_cost_ = np.asarray(cost, float)
    lp.col_lower_, lp.col_upper_ = np.asarray(col_lo, float), np.asarray(col_hi, float)
    lp.row_lower_, lp.row_upper_ = np.asarray(row_lo, float), np.asarray(row_hi, float)
    lp.sense_ = highspy.ObjSense.kMaximize if maximize else highspy.ObjSense.kMinimize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = rows
    h.passModel(lp)
    h.run()
    model_status = h.getModelStatus()
    status = lp_status(model_status)
    x = np.asarray(h.getSolution().col_value) if status is LPStatus.OPTIMAL else np.zeros(0)
    return Solution(status, h.modelStatusToString(model_status), x, lp.num_row_,
                    max(int(h.getInfo().simplex_iteration_count), 0))


def active_set(solve: Callable[[np.ndarray], Solution], A: np.ndarray, b: np.ndarray,
               start: int = ACTIVE_START, add: int = ACTIVE_ADD
               ) -> tuple[Solution, np.ndarray, int, int]:
    """Solve an LP whose candidate rows ``A x[:k] <= b`` (``k`` = ``A``'s columns) are many
    but few are active: ``solve(mask)`` solves the LP with the rows ``mask`` of them (and the
    LP's fixed rows).  Start from ``start`` random rows (all if ``len(b) <= start + add``),
    add the ``add`` most violated others, repeat.  A subset gives a relaxation, so its optimum
    is the full optimum once no other row is violated (beyond ``1e-9 (1 + |b|)``).
    Returns ``(last solution, mask, solves, simplex iterations)``."""
    n = len(b)
    active = np.zeros(n, bool)
    if n <= start + add:
        active[:] = True
    else:
        active[np.random.default_rng(0).choice(n, start, replace=False)] = True
    rounds = iterations = 0
    while True:
        sol = solve(active)
        rounds, iterations = rounds + 1, iterations + sol.iterations
        if sol.status is not LPStatus.OPTIMAL:
            return sol, active, rounds, iterations
        viol = A @ sol.x[:A.shape[1]] - b
        bad = np.flatnonzero(~active & (viol > 1e-9 * (1.0 + np.abs(b))))
        if not len(bad):
            return sol, active, rounds, iterations
        active[bad[np.argsort(-viol[bad])[:add]]] = True


def _failure(sol: Solution, what: str) -> str:
    if sol.status is LPStatus.INFEASIBLE:
        return f"the LP is infeasible (HiGHS: '{sol.text}'): {what}"
    return f"the LP gave no answer: HiGHS model status '{sol.text}' ({sol.status.value})"


# -- the LP of the domain loop (symbarrier.synth.domain_loop) -------------------------------
def _decrease_lp(A_ub: np.ndarray, b_ub: np.ndarray, m: int, deadline: float,
                 threads: int | None) -> Callable[[np.ndarray], Solution]:
    """``solve(mask)``: max t  s.t.  ``A_ub[mask] [c; t] <= b_ub[mask]``, ``-1 <= c <= 1``,
    ``t >= -1`` (``t`` is bounded above through the decrease rows)."""
    inf = highspy.kHighsInf
    cost = np.r_[np.zeros(m), 1.0]
    lo, hi = np.r_[-np.ones(m), -1.0], np.r_[np.ones(m), inf]

    def solve(mask: np.ndarray) -> Solution:
        A, b = A_ub[mask], b_ub[mask]
        return highs_solve(cost, lo, hi, dense_rows(A), np.full(len(b), -inf), b,
                           maximize=True, time_limit=deadline - time.perf_counter(),
                           threads=threads)
    return solve


def solve_lp(template: Template, points: np.ndarray, scale: np.ndarray, epsilon: float,
             decrease_weights: np.ndarray | None = None, max_cuts: int = 20,
             factor=None, *, time_limit: float = math.inf,
             threads: int | None = None) -> LPResult:
    """Fit ``W`` to trace points (see module docstring).

    Parameters
    ----------
    points : (N, n) trace points (finite, inside the domain)
    scale : (n,) half-widths of the domain, for the scaled norm ``s_k``
    epsilon : the positivity constant and the smallest acceptable margin
    decrease_weights : optional (N,) nonnegative weights replacing ``s_k`` in the decrease
        rows (0 drops a point's decrease row, e.g. inside ``X0``)
    factor : optional network factor, to evaluate the controller by its matrix forward pass
    time_limit : seconds for all HiGHS solves of this call (``TIME_LIMIT`` when spent)
    threads : HiGHS's ``threads`` option (``None``: HiGHS's default)
    """
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    m = template.size
    phi, lie = template.rows(points, factor)
    s = np.sum((points / scale) ** 2, axis=1)
    wdec = s if decrease_weights is None else decrease_weights
    dec = wdec > 0
    keep = np.all(np.isfinite(phi), axis=1) & np.all(np.isfinite(lie), axis=1)
    A = [np.c_[lie[keep & dec], wdec[keep & dec]], np.c_[-phi[keep], np.zeros(keep.sum())]]
    b = [np.zeros((keep & dec).sum()), -epsilon * s[keep]]
    cuts = rounds = iterations = 0
    while True:
        A_ub, b_ub = np.vstack(A), np.concatenate(b)
        sol, _, r, it = active_set(_decrease_lp(A_ub, b_ub, m, deadline, threads), A_ub, b_ub)
        rounds, iterations = rounds + r, iterations + it
        done = dict(rows=sol.rows, rounds=rounds, iterations=iterations, cuts=cuts,
                    highs_status=sol.text)
        if sol.status is not LPStatus.OPTIMAL:
            return LPResult(sol.status, None, -np.inf, seconds=time.perf_counter() - t0,
                            message=_failure(sol, "no W with |c_i| <= 1 has "
                                             "phi(x_k) . c >= epsilon s_k"), **done)
        c, t = sol.x[:m], float(sol.x[m])
        if t <= epsilon:
            return LPResult(LPStatus.INFEASIBLE, None, t, seconds=time.perf_counter() - t0,
                            message=f"best decrease margin {t:.3g} <= epsilon {epsilon:g}: "
                            "no W of this template decreases along all traces", **done)
        P = template.quadratic_matrix(c)
        if P is None or cuts >= max_cuts:
            break
        evals, evecs = np.linalg.eigh(P)
        if evals[0] > epsilon * np.max(np.abs(evals)):
            break
        v = evecs[:, 0] * scale
        prow, _ = template.rows(v[None, :])
        A.append(np.c_[-prow, [[0.0]]])
        b.append([-epsilon * np.sum((v / scale) ** 2)])
        cuts += 1
    return LPResult(LPStatus.OPTIMAL, c, t, seconds=time.perf_counter() - t0, **done)


# -- the level-set LP (symbarrier.synth.level_loop) -----------------------------------------
def solve_level_lp(template: Template, inner: np.ndarray, outer: np.ndarray,
                   decrease: np.ndarray, weights: np.ndarray, margins: np.ndarray, *,
                   level: float = 1.0, delta: float = 0.1, epsilon: float = 0.05,
                   regularization: float = 1e-4, coef_bound: float = 1e4,
                   extra: tuple | None = None, time_limit: float = math.inf,
                   threads: int | None = None) -> LPResult:
    """Fit ``W`` whose level set ``{W = level}`` separates ``inner`` from ``outer`` points and
    along which ``W`` decreases (the LP of :mod:`symbarrier.synth.level_loop`)::

        minimise  sum_k w_k v_k + lambda sum_i sigma_i |c_i|
        s.t.      phi(x) . c <= level - delta                  x in inner  (reach tube of X0)
                  phi(x) . c >= level + delta                  x in outer  (U, faces, escapes)
                  lie_basis(x_k) . c + epsilon m_k <= v_k,  v_k >= 0     decrease points
                  sigma_i |c_i| <= coef_bound

    ``sigma_i`` is the largest ``|phi_i|`` over the inner and outer points (a column scaling).
    The decrease rows are soft: ``v_k > 0`` says where ``W`` fails to decrease with the
    margin ``epsilon m_k``, and the weights ``w_k`` say how much that matters (the loop puts
    them near the level set; rows with ``w_k = 0`` are dropped).  The margins are fixed and
    nothing rewards a steep ``W``: maximising a decrease margin instead would, since the
    level is pinned, favour indefinite, ever steeper ``W``.  The small L1 term
    (``lambda = regularization * max(1, sum_k w_k)``) picks the simplest ``W`` among the
    best ones and makes the optimum (nearly) unique.
    ``extra = (A, lo, hi, n_aux, aux_lo, aux_hi)`` adds rows ``lo <= A [c; aux] <= hi`` over
    ``c`` and ``n_aux`` auxiliary columns (e.g. the DSOS Gram matrix, :mod:`.dsos`).
    The separation rows are handled by :func:`active_set`.  Infeasible separation rows give
    ``status`` ``INFEASIBLE``; a solve that ends otherwise gives HiGHS's status.  In the
    result, ``slack[k]`` is how much decrease row ``k`` is violated (``0`` = satisfied with
    the margin, NaN = no row), ``penalty`` the weighted sum of the slacks, and ``margin`` the
    smallest ``-lie_basis(x_k) . c / m_k`` over the weighted rows.
    """
    t0 = time.perf_counter()
    m = template.size
    inner, outer, decrease = (np.zeros((0, len(template.states))) if len(a) == 0 else
                              np.atleast_2d(a) for a in (inner, outer, decrease))
    weights, margins = np.asarray(weights, float), np.asarray(margins, float)
    phi_in = template.rows(inner)[0] if len(inner) else np.zeros((0, m))
    phi_out = template.rows(outer)[0] if len(outer) else np.zeros((0, m))
    use = weights > 0
    D, wts, mar = decrease[use], weights[use], margins[use]
    lie = template.rows(D)[1] if len(D) else np.zeros((0, m))
    ok = np.all(np.isfinite(lie), axis=1) & np.isfinite(mar)
    lie, wts, mar = lie[ok], wts[ok], mar[ok]
    phi_in = phi_in[np.all(np.isfinite(phi_in), axis=1)]
    phi_out = phi_out[np.all(np.isfinite(phi_out), axis=1)]
    # hard rows as  A_h c <= b_h  (outer rows negated)
    A_h = np.vstack([phi_in, -phi_out])
    b_h = np.r_[np.full(len(phi_in), level - delta), np.full(len(phi_out), -(level + delta))]
    sigma = np.max(np.abs(np.vstack([A_h, np.zeros((1, m))])), axis=0)
    sigma = np.where(sigma > 0, sigma, 1.0)
    lam = regularization * max(1.0, float(np.sum(wts)))
    lp = _LevelLP(lie, -epsilon * mar, wts, sigma, lam, coef_bound, extra,
                  t0 + time_limit, threads)
    sol, _, rounds, iterations = active_set(lambda mask: lp.solve(A_h[mask], b_h[mask]),
                                            A_h, b_h)
    done = dict(rows=sol.rows, seconds=time.perf_counter() - t0, rounds=rounds,
                iterations=iterations, highs_status=sol.text)
    if sol.status is not LPStatus.OPTIMAL:
        return LPResult(sol.status, None, -np.inf, message=_failure(
            sol, "no W of this template separates the reach tube of X0 from U and the "
            "faces"), **done)
    x, K = sol.x, len(lie)
    c = x[:m]
    v = np.maximum(x[2 * m: 2 * m + K], 0.0)
    v_full = np.full(len(decrease), np.nan)
    v_full[np.flatnonzero(use)[ok]] = v
    ratio = -(lie @ c) / np.where(mar > 0, mar, np.inf)
    margin = float(np.min(ratio)) if K else np.inf
    return LPResult(LPStatus.OPTIMAL, c, margin, slack=v_full, penalty=float(np.dot(wts, v)),
                    **done)


@dataclass(frozen=True, eq=False)
class _LevelLP:
    """The fixed part of the level-set LP; :meth:`solve` adds the separation rows.  Columns
    ``c (m) | a (m) | v (K) | aux``, where ``a_i >= |c_i|`` carries the L1 term."""

    lie: np.ndarray
    b_dec: np.ndarray
    wts: np.ndarray
    sigma: np.ndarray
    lam: float
    coef_bound: float
    extra: tuple | None
    deadline: float
    threads: int | None

    def solve(self, A_h: np.ndarray, b_h: np.ndarray) -> Solution:
        m, K, extra = A_h.shape[1], len(self.lie), self.extra
        n_aux = 0 if extra is None else int(extra[3])
        inf = highspy.kHighsInf
        c_cols, a_cols = np.arange(m), m + np.arange(m)
        eye = np.eye(m)
        blocks = [(A_h, c_cols), (self.lie, c_cols), (np.c_[eye, -eye], np.r_[c_cols, a_cols]),
                  (np.c_[-eye, -eye], np.r_[c_cols, a_cols])]
        lo_rows = [np.full(len(b_h), -inf), np.full(K, -inf), np.full(2 * m, -inf)]
        hi_rows = [b_h, self.b_dec, np.zeros(2 * m)]
        if extra is not None:
            blocks.append((np.asarray(extra[0], float),
                           np.r_[c_cols, 2 * m + K + np.arange(n_aux)]))
            lo_rows.append(np.asarray(extra[1], float))
            hi_rows.append(np.asarray(extra[2], float))
        start, index, value = block_rows(blocks)
        if K:   # splice the -v_k entries into the decrease rows (after each row's entries)
            counts = np.diff(start)
            rows_k = len(b_h) + np.arange(K)
            ins = start[rows_k + 1]
            index = np.insert(index, ins, 2 * m + np.arange(K)).astype(np.int32)
            value = np.insert(value, ins, -1.0)
            counts[rows_k] += 1
            start = np.r_[0, np.cumsum(counts)].astype(np.int32)
        bound = self.coef_bound / self.sigma
        cost = np.r_[np.zeros(m), self.lam * self.sigma, self.wts, np.zeros(n_aux)]
        col_lo = np.r_[-bound, np.zeros(m), np.zeros(K),
                       np.full(n_aux, -inf) if extra is None else extra[4]]
        col_hi = np.r_[bound, bound, np.full(K, inf),
                       np.full(n_aux, inf) if extra is None else extra[5]]
        return highs_solve(cost, col_lo, col_hi, (start, index, value),
                           np.concatenate(lo_rows), np.concatenate(hi_rows),
                           time_limit=self.deadline - time.perf_counter(),
                           threads=self.threads)
