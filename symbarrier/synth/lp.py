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
    status: str                  # "optimal" or "infeasible"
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
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    nz = A_ub != 0
    lp.a_matrix_.start_ = np.r_[0, np.cumsum(nz.sum(axis=1))].astype(np.int32)
    lp.a_matrix_.index_ = np.nonzero(nz)[1].astype(np.int32)
    lp.a_matrix_.value_ = A_ub[nz]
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
             decrease_weights: np.ndarray | None = None, max_cuts: int = 20) -> LPResult:
    """Fit ``W`` to trace points (see module docstring).

    Parameters
    ----------
    points : (N, n) trace points (finite, inside the domain)
    scale : (n,) half-widths of the domain, for the scaled norm ``s_k``
    epsilon : the positivity constant and the smallest acceptable margin
    decrease_weights : optional (N,) nonnegative weights replacing ``s_k`` in the decrease
        rows (0 drops a point's decrease row, e.g. inside ``X0``)
    """
    t0 = time.perf_counter()
    phi, lie = template.rows(points)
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
            msg = (f"LP {status}" if status != "optimal" else
                   f"best decrease margin {t:.3g} <= epsilon {epsilon:g}: no W of this template "
                   "decreases along all traces")
            return LPResult("infeasible", None, t, len(b_ub), time.perf_counter() - t0, cuts,
                            msg)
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
