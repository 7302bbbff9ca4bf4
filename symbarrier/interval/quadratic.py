"""Rigorous concave-quadratic (second-order) upper bounds on boxes in float64 (the arb forms
of the re-check: :mod:`symbarrier.verifiers.second_order_arb`).

For a C^2 function ``G`` on a box ``B = [lo, hi]``, an expansion point ``x0`` in ``B`` and a
number ``lam`` with ``lam >= lambda_max(H)`` for every Hessian ``H = G''(x)``, x in B,
Taylor's theorem with the integral remainder gives, with ``d = x - x0``::

    G(x) <= G(x0) + g . d + lam/2 |d|^2 = G(x0) + sum_i (g_i d_i + lam/2 d_i^2),  g = G'(x0)

(``d^T H d <= lam |d|^2`` along the whole segment, which lies in ``B``).  The right side is
separable: :func:`separable_max` bounds ``max_{d_i in [a_i, b_i]} g_i d_i + lam/2 d_i^2``
per coordinate exactly (for ``lam >= 0`` at an endpoint; for ``lam < 0`` at the vertex
``g_i/|lam|`` when it may lie in ``[a_i, b_i]``, else at the nearer endpoint), with ``g_i``
an interval (the worst end is taken: ``g d`` is linear in ``g``).

In practice the Hessian is first scaled by the box's half widths (:func:`scaled_lambdas`:
``d^T H d <= sum_i lam_i d_i^2`` with ``lam_i = lambda_max(S [H] S) / s_i^2``), which keeps
the bound independent of the units of the coordinates; the separable maximum then takes a
``lam_i`` per coordinate.

``lam`` (:func:`lambda_upper`): with the interval Hessian ``[Hc - Hr, Hc + Hr]`` (symmetric
``Hc``), Weyl's inequality gives ``lambda_max(H) <= lambda_max(Hc) + ||H - Hc||_2 <=
mu + ||Hr||_F`` once ``mu > lambda_max(Hc)`` is certified: ``mu I - Hc`` positive definite,
shown by an LDL^T factorisation in interval arithmetic (:func:`ldl_positive`: if every
pivot interval is positive, the exact factorisation has positive pivots, so the matrix is
positive definite).  ``mu`` is numpy's ``eigvalsh`` maximum plus a small margin.  Every float
step rounds outward (:mod:`symbarrier.interval.core` rules, ``rd``/``ru``).
"""

from __future__ import annotations

import numpy as np

from . import core as iv
from ._base import EPS, ru

#: relative margins tried for ``mu = lambda_max(Hc) + margin * (||Hc||_F + 1e-300)``
MARGINS = (1e-9, 1e-6, 1e-3)


def ldl_positive(M: np.ndarray) -> np.ndarray:
    """``(B,)``: True only where the symmetric point matrices ``M`` ``(B, n, n)`` are
    certainly positive definite (interval LDL^T without pivoting, all pivots > 0)."""
    B, n, _ = M.shape
    ok = np.all(np.isfinite(M.reshape(B, -1)), axis=1)
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    with np.errstate(all="ignore"):
        for k in range(n):
            d = iv.const(M[:, k, k])
            for j in range(k):
                d = iv.sub(d, iv.mul(iv.sq(L[k][j]), D[j]))
            ok &= d[0] > 0
            D[k] = (np.where(ok, d[0], 1.0), np.where(ok, d[1], 1.0))
            for i in range(k + 1, n):
                e = iv.const(M[:, i, k])
                for j in range(k):
                    e = iv.sub(e, iv.mul(iv.mul(L[i][j], L[k][j]), D[j]))
                L[i][k] = iv.div(e, D[k])
    return ok


def symmetric_mid_rad(Hlo: np.ndarray, Hhi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Hc, Hr)``: a symmetric float centre and an upper-rounded radius with
    ``[Hlo, Hhi] ∩ [Hlo, Hhi]^T ⊆ [Hc - Hr, Hc + Hr]`` (both enclose the same symmetric
    Hessian, so they may be intersected)."""
    lo = np.maximum(Hlo, np.swapaxes(Hlo, -1, -2))
    hi = np.minimum(Hhi, np.swapaxes(Hhi, -1, -2))
    with np.errstate(all="ignore"):
        Hc = 0.5 * lo + 0.5 * hi
        Hc = 0.5 * (Hc + np.swapaxes(Hc, -1, -2))        # exactly symmetric
        Hr = np.maximum(ru(hi - Hc), ru(Hc - lo))
    bad = ~(np.isfinite(Hc) & np.isfinite(Hr)) | (lo > hi)
    return np.where(bad, 0.0, Hc), np.where(bad, np.inf, Hr)


def frobenius_up(R: np.ndarray) -> np.ndarray:
    """Upper bounds of ``||R||_F`` for ``(B, n, n)`` nonnegative ``R``."""
    with np.errstate(all="ignore"):
        sq = ru(R * R).reshape(len(R), -1)
        k = sq.shape[1]
        s = ru(np.sum(sq, axis=1) * (1.0 + 2.0 * k * EPS))   # float sum error <= (k-1) u
        return ru(np.sqrt(s))


def lambda_upper(Hlo: np.ndarray, Hhi: np.ndarray) -> np.ndarray:
    """``(B,)`` upper bounds of ``lambda_max`` of every symmetric matrix in the interval
    matrices ``[Hlo, Hhi]`` ``(B, n, n)`` (``inf`` where not certified)."""
    Hc, Hr = symmetric_mid_rad(Hlo, Hhi)
    out = np.full(len(Hc), np.inf)
    finite = np.all(np.isfinite(Hr.reshape(len(Hr), -1)), axis=1)
    if not finite.any():
        return out
    idx = np.flatnonzero(finite)
    C = Hc[idx]
    top = np.linalg.eigvalsh(C)[:, -1]
    scale = np.sqrt(np.sum(C * C, axis=(1, 2))) + 1e-300
    n = C.shape[1]
    mu = np.full(len(idx), np.inf)
    todo = np.ones(len(idx), bool)
    for margin in MARGINS:
        if not todo.any():
            break
        t = np.flatnonzero(todo)
        m = ru(top[t] + margin * scale[t])
        ok = ldl_positive(m[:, None, None] * np.eye(n) - C[t])
        mu[t[ok]] = m[ok]
        todo[t[ok]] = False
    with np.errstate(all="ignore"):
        out[idx] = ru(mu + frobenius_up(Hr[idx]))
    return out


def box_scales(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Positive per-coordinate scales: the half widths (1 for a zero width)."""
    w = 0.5 * (hi - lo)
    return np.where(w > 0, w, 1.0)


def scaled_lambdas(Hlo: np.ndarray, Hhi: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``(B, n)`` doubles ``lam_i`` with ``d^T H d <= sum_i lam_i d_i^2`` for every symmetric
    ``H`` in ``[Hlo, Hhi]``: with ``S = diag(s)``, ``d^T H d = y^T (S H S) y <= lam_s |y|^2``
    for ``y = d / s`` and ``lam_s >= lambda_max(S [H] S)`` (:func:`lambda_upper`), so
    ``lam_i = lam_s / s_i^2`` (rounded up).  The scaling makes the bound independent of the
    units of the coordinates."""
    si = (s[:, :, None], s[:, :, None])
    sj = (s[:, None, :], s[:, None, :])
    Hs = iv.mul(iv.mul((Hlo, Hhi), si), sj)
    lam = lambda_upper(*Hs)[:, None]
    with np.errstate(all="ignore"):
        out = iv.div((lam, lam), iv.sq(iv.const(s)))[1]
    return np.where(np.isnan(out), np.inf, out)


def separable_max(glo: np.ndarray, ghi: np.ndarray, a: np.ndarray, b: np.ndarray,
                  lam: np.ndarray) -> np.ndarray:
    """``(B,)`` upper bounds of ``sum_i max {g d + lam_i/2 d^2 : g in [glo_i, ghi_i],
    d in [a_i, b_i]}`` (arrays ``(B, n)``, ``lam`` ``(B, n)`` or ``(B, 1)``, ``a <= b``)."""
    lam = np.broadcast_to(lam, glo.shape)
    half = iv.mul(iv.const(lam), iv.const(0.5))[1]   # >= lam/2
    neg = lam < 0
    best = np.full(glo.shape, -np.inf)
    with np.errstate(all="ignore"):
        for g in (glo, ghi):
            G = iv.const(g)
            ends = [iv.add(iv.mul(G, iv.const(d)), iv.mul((half, half), iv.sq(iv.const(d))))[1]
                    for d in (a, b)]
            e = np.maximum(ends[0], ends[1])
            # lam < 0: vertex d* = g/|lam|; when it may lie in [a, b] the max is g^2/(2|lam|)
            mag = iv.neg(iv.const(lam))
            vert = iv.div(G, mag)
            inside = ~((vert[1] < a) | (vert[0] > b))
            peak = iv.div(iv.sq(G), iv.twice(mag))[1]
            q = np.where(neg, np.where(inside, peak, np.minimum(e, peak)), e)
            best = np.maximum(best, q)
        best = np.where(np.isnan(best), np.inf, best)
        total = (np.zeros(len(glo)), np.zeros(len(glo)))
        for i in range(glo.shape[1]):
            total = iv.add(total, iv.const(best[:, i]))
    return total[1]


def quadratic_bound(v_hi: np.ndarray, glo: np.ndarray, ghi: np.ndarray, lo: np.ndarray,
                    hi: np.ndarray, x0: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``(B,)`` upper bounds of ``G`` on the boxes ``[lo, hi]`` from ``G(x0) <= v_hi``,
    ``G'(x0) in [glo, ghi]`` and ``d^T G''(x) d <= sum_i lam_i d_i^2`` for all ``d`` and all
    ``x`` in the box (``lam`` ``(B, n)``, or ``(B, 1)`` for ``lam I``; module docstring);
    ``x0`` must lie in the box."""
    a = iv.sub(iv.const(lo), iv.const(x0))[0]
    b = iv.sub(iv.const(hi), iv.const(x0))[1]
    s = separable_max(glo, ghi, a, b, lam)
    with np.errstate(all="ignore"):
        ub = iv.add(iv.const(v_hi), iv.const(s))[1]
    bad = np.isnan(ub) | ~np.all(np.isfinite(np.broadcast_to(lam, glo.shape)), axis=1)
    return np.where(bad, np.inf, ub)


# -- the arb LDL^T used by the re-check's bounds (symbarrier/verifiers/second_order_arb.py) --
def _ldl_positive_arb(M: list[list]) -> bool:
    """True only when the symmetric exact matrix ``M`` (arb points) is certainly positive
    definite: every pivot of its arb LDL^T is certainly > 0."""
    n = len(M)
    L = [[None] * n for _ in range(n)]
    D = []
    for k in range(n):
        d = M[k][k] - sum((L[k][j] ** 2 * D[j] for j in range(k)), 0)
        if not d > 0:
            return False
        D.append(d)
        for i in range(k + 1, n):
            L[i][k] = (M[i][k] - sum((L[i][j] * L[k][j] * D[j] for j in range(k)), 0)) / d
    return True
