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
margin: the result is ``infeasible`` (a typed result, not an exception).

Only a few rows are active at the optimum, so the LP is solved on a subset of rows and the
most violated remaining rows are added until none is violated (exactly the full optimum).

For a purely quadratic template, ``W = x^T P x``; when ``P`` is not positive definite the
eigenvector ``v`` of its smallest eigenvalue gives the cutting plane ``phi(v) . c >= eps |v|^2``
(``phi(v) . c = v^T P v``), and the LP is solved again.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

import highspy
import numpy as np

from ..template.basis import Template


@dataclass(frozen=True, eq=False)
class LPResult:
    status: str                  # "optimal", "infeasible" or "failed" (solver gave no answer)
    coefficients: np.ndarray | None
    margin: float
    rows: int
    seconds: float
    cuts: int = 0
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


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


def set_rowwise(lp: highspy.HighsLp, A: np.ndarray) -> None:
    """Store the dense constraint matrix ``A`` in ``lp`` in HiGHS's row-wise sparse format."""
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    nz = A != 0
    lp.a_matrix_.start_ = np.r_[0, np.cumsum(nz.sum(axis=1))].astype(np.int32)
    lp.a_matrix_.index_ = np.nonzero(nz)[1].astype(np.int32)
    lp.a_matrix_.value_ = A[nz]


def _solve(A_ub: np.ndarray, b_ub: np.ndarray, m: int) -> tuple[str, np.ndarray, float]:
    """max t  s.t.  A_ub [c; t] <= b_ub, -1 <= c <= 1 (t is bounded through c)."""
    h = _new_highs()
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = m + 1, A_ub.shape[0]
    lp.col_cost_ = np.r_[np.zeros(m), 1.0]
    lp.col_lower_ = np.r_[-np.ones(m), -1.0]
    lp.col_upper_ = np.r_[np.ones(m), highspy.kHighsInf]
    lp.row_lower_ = np.full(A_ub.shape[0], -highspy.kHighsInf)
    lp.row_upper_ = b_ub
    lp.sense_ = highspy.ObjSense.kMaximize
    set_rowwise(lp, A_ub)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        return h.modelStatusToString(status), np.zeros(m), -np.inf
    x = np.asarray(h.getSolution().col_value)
    return "optimal", x[:m], float(x[m])


def _solve_active_set(A_ub: np.ndarray, b_ub: np.ndarray, m: int, start: int = 600,
                      add: int = 600) -> tuple[str, np.ndarray, float]:
    """Solve on a subset of rows, add the most violated of the others, repeat.

    With a handful of unknowns and thousands of trace rows only a few rows are active; the
    subset optimum is the full optimum once no other row is violated (it is a relaxation).
    """
    rows = A_ub.shape[0]
    if rows <= start + add:
        return _solve(A_ub, b_ub, m)
    rng = np.random.default_rng(0)
    active = np.zeros(rows, bool)
    active[rng.choice(rows, start, replace=False)] = True
    while True:
        status, c, t = _solve(A_ub[active], b_ub[active], m)
        if status != "optimal":
            return status, c, t
        slack = A_ub @ np.r_[c, t] - b_ub
        tol = 1e-9 * (1.0 + np.abs(b_ub))
        bad = np.flatnonzero(~active & (slack > tol))
        if not len(bad):
            return status, c, t
        active[bad[np.argsort(-slack[bad])[:add]]] = True


def solve_lp(template: Template, points: np.ndarray, scale: np.ndarray, epsilon: float,
             decrease_weights: np.ndarray | None = None, max_cuts: int = 20,
             factor=None) -> LPResult:
    """Fit ``W`` to trace points (see module docstring).

    Parameters
    ----------
    points : (N, n) trace points (finite, inside the domain)
    scale : (n,) half-widths of the domain, for the scaled norm ``s_k``
    epsilon : the positivity constant and the smallest acceptable margin
    decrease_weights : optional (N,) nonnegative weights replacing ``s_k`` in the decrease
        rows (0 drops a point's decrease row, e.g. inside ``X0``)
    factor : optional network factor, to evaluate the controller by its matrix forward pass
    """
    t0 = time.perf_counter()
    phi, lie = template.rows(points, factor)
    s = np.sum((points / scale) ** 2, axis=1)
    wdec = s if decrease_weights is None else decrease_weights
    dec = wdec > 0
    keep = np.all(np.isfinite(phi), axis=1) & np.all(np.isfinite(lie), axis=1)
    A = [np.c_[lie[keep & dec], wdec[keep & dec]], np.c_[-phi[keep], np.zeros(keep.sum())]]
    b = [np.zeros((keep & dec).sum()), -epsilon * s[keep]]
    cuts = 0
    while True:
        A_ub, b_ub = np.vstack(A), np.concatenate(b)
        status, c, t = _solve_active_set(A_ub, b_ub, template.size)
        if status != "optimal" or t <= epsilon:
            if status == "optimal":
                kind, msg = "infeasible", (f"best decrease margin {t:.3g} <= epsilon "
                                           f"{epsilon:g}: no W of this template decreases "
                                           "along all traces")
            elif status == "Infeasible":
                kind, msg = "infeasible", "the LP is infeasible"
            else:   # HiGHS gave no answer (numerical trouble): say so, do not call it infeasible
                kind, msg = "failed", f"HiGHS returned model status '{status}'"
            return LPResult(kind, None, t, len(b_ub), time.perf_counter() - t0, cuts, msg)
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
    return LPResult("optimal", c, t, len(b_ub), time.perf_counter() - t0, cuts)


# -- the level-set LP (symbarrier.synth.level_loop); additive, the LP above is unchanged ----
@dataclass(frozen=True, eq=False)
class LevelLPResult:
    """Solution of :func:`solve_level_lp`: ``W = c . phi`` normalised to the level 1.

    ``slack[k]`` is how much decrease row ``k`` is violated (``0`` = satisfied with the
    margin ``t m_k``), ``penalty`` the weighted sum of the slacks.
    """

    status: str                  # "optimal" or "infeasible"
    coefficients: np.ndarray | None
    margin: float
    rows: int
    seconds: float
    slack: np.ndarray | None = None
    penalty: float = 0.0
    message: str = ""
    cuts: int = 0                # no cutting planes here (same fields as LPResult)

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


def _sparse_rows(blocks: list[tuple[np.ndarray, np.ndarray]]):
    """Row-wise CSR arrays ``(start, index, value)`` from dense ``(A, cols)`` blocks
    (``cols`` = the column index of each column of ``A``)."""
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


def solve_level_lp(template: Template, inner: np.ndarray, outer: np.ndarray,
                   decrease: np.ndarray, weights: np.ndarray, margins: np.ndarray, *,
                   level: float = 1.0, delta: float = 0.1, epsilon: float = 0.05,
                   regularization: float = 1e-4, coef_bound: float = 1e4,
                   extra: tuple | None = None) -> LevelLPResult:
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
    The separation rows are handled by an active set, as in :func:`solve_lp` (solve on a
    subset, add the violated rows, repeat: the final optimum is the full one).  Infeasible
    separation rows give ``status == "infeasible"`` (a typed result).  ``margin`` is the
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
    active = np.zeros(len(b_h), bool)
    if len(b_h) <= 1200:
        active[:] = True
    else:
        active[np.random.default_rng(0).choice(len(b_h), 600, replace=False)] = True
    while True:
        status, x = _level_lp(A_h[active], b_h[active], lie, -epsilon * mar, wts, sigma,
                              lam, coef_bound, extra)
        if status != "optimal":
            return LevelLPResult("infeasible", None, -np.inf, int(active.sum()) + len(lie),
                                 time.perf_counter() - t0,
                                 message=f"LP {status}: no W of this template separates "
                                 "the reach tube of X0 from U and the faces")
        viol = A_h @ x[:m] - b_h
        bad = np.flatnonzero(~active & (viol > 1e-9 * (1.0 + np.abs(b_h))))
        if not len(bad):
            break
        active[bad[np.argsort(-viol[bad])[:600]]] = True
    K = len(lie)
    c = x[:m]
    v = np.maximum(x[2 * m: 2 * m + K], 0.0)
    v_full = np.full(len(decrease), np.nan)
    v_full[np.flatnonzero(use)[ok]] = v
    ratio = -(lie @ c) / np.where(mar > 0, mar, np.inf)
    margin = float(np.min(ratio)) if K else np.inf
    return LevelLPResult("optimal", c, margin, int(active.sum()) + K,
                         time.perf_counter() - t0, v_full, float(np.dot(wts, v)))


def _level_lp(A_h: np.ndarray, b_h: np.ndarray, lie: np.ndarray, b_dec: np.ndarray,
              wts: np.ndarray, sigma: np.ndarray, lam: float, coef_bound: float,
              extra: tuple | None) -> tuple[str, np.ndarray]:
    """One HiGHS solve of the level-set LP; columns ``c (m) | a (m) | v (K) | aux``, where
    ``a_i >= |c_i|`` carries the L1 term."""
    m, K = A_h.shape[1], len(lie)
    n_aux = 0 if extra is None else int(extra[3])
    inf = highspy.kHighsInf
    c_cols, a_cols = np.arange(m), m + np.arange(m)
    eye = np.eye(m)
    blocks = [(A_h, c_cols), (lie, c_cols),
              (np.c_[eye, -eye], np.r_[c_cols, a_cols]), (np.c_[-eye, -eye], np.r_[c_cols, a_cols])]
    lo_rows = [np.full(len(b_h), -inf), np.full(K, -inf), np.full(2 * m, -inf)]
    hi_rows = [b_h, b_dec, np.zeros(2 * m)]
    if extra is not None:
        blocks.append((np.asarray(extra[0], float), np.r_[c_cols, 2 * m + K + np.arange(n_aux)]))
        lo_rows.append(np.asarray(extra[1], float))
        hi_rows.append(np.asarray(extra[2], float))
    start, index, value = _sparse_rows(blocks)
    if K:   # splice the -v_k entries into the decrease rows (after each row's entries)
        counts = np.diff(start)
        rows_k = len(b_h) + np.arange(K)
        ins = start[rows_k + 1]
        index = np.insert(index, ins, 2 * m + np.arange(K)).astype(np.int32)
        value = np.insert(value, ins, -1.0)
        counts[rows_k] += 1
        start = np.r_[0, np.cumsum(counts)].astype(np.int32)
    h = _new_highs()
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = 2 * m + K + n_aux, len(start) - 1
    lp.col_cost_ = np.r_[np.zeros(m), lam * sigma, wts, np.zeros(n_aux)]
    lp.col_lower_ = np.r_[-coef_bound / sigma, np.zeros(m), np.zeros(K),
                          np.full(n_aux, -inf) if extra is None else extra[4]]
    lp.col_upper_ = np.r_[coef_bound / sigma, coef_bound / sigma, np.full(K, inf),
                          np.full(n_aux, inf) if extra is None else extra[5]]
    lp.row_lower_ = np.concatenate(lo_rows)
    lp.row_upper_ = np.concatenate(hi_rows)
    lp.sense_ = highspy.ObjSense.kMinimize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = start, index, value
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        return h.modelStatusToString(status), np.zeros(0)
    return "optimal", np.asarray(h.getSolution().col_value)
