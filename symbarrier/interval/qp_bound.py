"""Rigorous upper bounds of a quadratic model over a box by Shor's dual (float64).

For ``q(d) = g . d + d^T M d / 2`` on the box ``a <= d <= b`` (``a <= 0 <= b``: the
expansion point lies in the box), ``g`` an interval vector and ``M`` an interval symmetric
matrix, split ``M = Mc + E`` with ``|E| <= Mr`` (:func:`symmetric_mid_rad`).  Then
``d^T E d / 2 <= |d|^T Mr |d| / 2 <= sb^T Mr sb / 2`` with ``sb_i = max(-a_i, b_i)``, and for
any diagonal ``D >= 0``, since ``(d_i - a_i)(d_i - b_i) <= 0`` on the box, i.e.
``d_i^2 <= (a_i + b_i) d_i - a_i b_i``::

    g . d + d^T Mc d / 2 <= -d^T K d / 2 + gt . d - sum_i D_i a_i b_i / 2,
    K = D - Mc,   gt = g + D (a + b) / 2,

whose maximum over all ``d`` is ``gt^T K^-1 gt / 2 - sum D_i a_i b_i / 2`` when ``K`` is
positive definite.  For any vector ``y`` and ``0 < mu <= lambda_min(K)``::

    gt^T K^-1 gt / 2 = gt . y - y^T K y / 2 + r^T K^-1 r / 2 <= gt . y - y^T K y / 2
                       + |r|^2 / (2 mu),   r = gt - K y,

so the bound needs no exact inverse: ``y`` is a float solve, ``mu`` is certified by an
interval LDL^T of ``Kc - mu0 I`` (its diagonal rounded down) and Weyl's inequality
(``lambda_min(K) >= lambda_min(Kc) - ||Kr||_F``), and every sum and product is evaluated in
outward-rounded interval arithmetic (:mod:`symbarrier.interval.core`).  Any ``D >= 0`` with
``K`` positive definite gives a valid bound; the float search (:func:`choose_shifts`, a
projected Newton method on the convex dual function ``phi(D)``, whose gradient is
``-(y_i - a_i)(y_i - b_i) / 2`` at ``y = K^-1 gt``) only makes it small.

Against the separable bound of :mod:`.quadratic` (``d^T M d <= lambda_max |d|^2`` in the
box's scaled coordinates): that one pays the largest eigenvalue in every direction, this one
follows the model's shape (a strongly concave direction costs nothing); at the optimal ``D``
it is the Shor (SDP) relaxation of the box-constrained QP.  Measured: docs/verifier.md.
"""

from __future__ import annotations

import numpy as np

from . import core as iv
from ._base import EPS, rd, ru
from .quadratic import frobenius_up, ldl_positive, symmetric_mid_rad

#: projected Newton steps of the float search for ``D``
NEWTON_STEPS = 3
#: step lengths tried by the line search of each Newton step
STEPS = (1.0, 0.5, 0.25, 0.0625)


def _dual(gs, Ms, al, be, D):
    """Float ``(phi, y, ok)`` of the dual function at shifts ``D`` ``(B, n)`` (scaled data)."""
    K = D[:, :, None] * np.eye(D.shape[1]) - Ms
    gt = gs + D * 0.5 * (al + be)
    with np.errstate(all="ignore"):
        ev = np.linalg.eigvalsh(np.where(np.isfinite(K), K, 0.0))[:, 0]
        ok = (ev > 1e-12 * (1.0 + np.abs(D).max(axis=1))) & np.all(np.isfinite(K), axis=(1, 2))
        Ks = np.where(ok[:, None, None], K, np.eye(D.shape[1]))
        y = np.linalg.solve(Ks, gt[:, :, None])[:, :, 0]
        phi = 0.5 * np.einsum("bi,bi->b", gt, y) - 0.5 * np.sum(D * al * be, axis=1)
    return np.where(ok & np.isfinite(phi), phi, np.inf), y, ok, Ks


def choose_shifts(g: np.ndarray, Mc: np.ndarray, a: np.ndarray, b: np.ndarray,
                  s: np.ndarray, steps: int = NEWTON_STEPS) -> np.ndarray:
    """Float diagonal shifts ``D`` ``(B, n)`` (unscaled) that make the dual bound small, for
    float data ``g`` ``(B, n)``, ``Mc`` ``(B, n, n)``, box ``[a, b]`` and scales ``s``, after
    ``steps`` Newton steps from the separable start.  A float heuristic: every ``D >= 0``
    with ``D - Mc`` positive definite is valid."""
    B, n = g.shape
    with np.errstate(all="ignore"):
        Ms = Mc * s[:, :, None] * s[:, None, :]
        gs, al, be = g * s, a / s, b / s
        fin = np.all(np.isfinite(Ms), axis=(1, 2)) & np.all(np.isfinite(gs), axis=1)
        Ms = np.where(fin[:, None, None], Ms, 0.0)
        gs = np.where(fin[:, None], gs, 0.0)
        size = np.sqrt(np.sum(Ms * Ms, axis=(1, 2))) + 1e-300
        lam = np.linalg.eigvalsh(Ms)[:, -1] + 1e-9 * size
        m = 0.5 * (al + be)
        D = _separable_start(gs, lam, al, be, m)
        phi, y, ok, K = _dual(gs, Ms, al, be, D)
        for _ in range(steps):
            grad = -0.5 * (y - al) * (y - be)
            Kinv = np.linalg.inv(K)
            w = y - m
            Hs = w[:, :, None] * Kinv * w[:, None, :] + 1e-9 * (1 + size)[:, None, None] * np.eye(n)
            # free coordinates: D_i > 0 or the gradient pushes D_i up
            free = (D > 0) | (grad < 0)
            Hs = np.where(free[:, :, None] & free[:, None, :], Hs, np.eye(n))
            p = -np.linalg.solve(Hs, np.where(free, grad, 0.0)[:, :, None])[:, :, 0]
            p = np.where(np.isfinite(p), p, 0.0)
            best_D, best_phi = D, phi
            for t in STEPS:
                Dt = np.maximum(D + t * p, 0.0)
                ph, _, okt, _ = _dual(gs, Ms, al, be, Dt)
                better = okt & (ph < best_phi)
                best_D = np.where(better[:, None], Dt, best_D)
                best_phi = np.where(better, ph, best_phi)
            D, phi = best_D, best_phi
            phi, y, ok, K = _dual(gs, Ms, al, be, D)
    D = D / (s * s)
    return np.where(np.isfinite(D) & fin[:, None], D, 0.0)


def _separable_start(gs, lam, al, be, m):
    """The shifts at which the dual bound is at most the separable bound of
    :mod:`.quadratic` with the curvature ``lam >= lambda_max`` in every (scaled) coordinate:
    per coordinate the exact 1-D dual of ``max g e + lam e^2 / 2`` on ``[al, be]``
    (``D = (g + lam e) / (e - m)`` at the maximising end ``e``, or 0 when a concave model
    peaks inside), nudged above ``lam`` so that ``D - Ms`` stays positive definite."""
    lam = lam[:, None]
    f = lambda e: gs * e + 0.5 * lam * e * e   # noqa: E731
    end = np.where(f(be) >= f(al), be, al)
    with np.errstate(all="ignore"):
        D = (gs + lam * end) / (end - m)
        vert = -gs / np.where(lam < 0, lam, -1.0)
        inside = (lam < 0) & (vert >= al) & (vert <= be)
    floor = lam + 1e-9 * (1.0 + np.abs(lam))
    D = np.where(np.isfinite(D), np.maximum(D, floor), floor)
    return np.maximum(np.where(inside, floor, D), 0.0)


def _matvec(K, y):
    """Interval ``K y`` for an interval matrix ``K`` ``(B, n, n)`` and float ``y`` ``(B, n)``."""
    prod = iv.mul(K, iv.const(y[:, None, :]))
    total = (prod[0][:, :, 0], prod[1][:, :, 0])
    for j in range(1, y.shape[1]):
        total = iv.add(total, (prod[0][:, :, j], prod[1][:, :, j]))
    return total


def _dot(u, v):
    """Interval ``sum_i u_i v_i`` over the last axis."""
    prod = iv.mul(u, v)
    total = (prod[0][:, 0], prod[1][:, 0])
    for j in range(1, prod[0].shape[1]):
        total = iv.add(total, (prod[0][:, j], prod[1][:, j]))
    return total


def _lambda_min_lower(Klo: np.ndarray, Khi: np.ndarray) -> np.ndarray:
    """``(B,)`` lower bounds of ``lambda_min`` of every symmetric matrix in ``[Klo, Khi]``
    (``-inf`` where none is certified): LDL^T of ``Kc - mu0 I`` with the diagonal rounded
    down, then Weyl with the Frobenius norm of the radius."""
    Kc, Kr = symmetric_mid_rad(Klo, Khi)
    B, n, _ = Kc.shape
    out = np.full(B, -np.inf)
    with np.errstate(all="ignore"):
        fin = np.all(np.isfinite(Kr.reshape(B, -1)), axis=1)
        ev = np.linalg.eigvalsh(np.where(fin[:, None, None], Kc, np.eye(n)))[:, 0]
        slack = frobenius_up(np.where(fin[:, None, None], Kr, 0.0))
        for frac in (0.5,):     # one LDL^T (a second one at 0.9 cost time on hi_ord_8)
            mu0 = frac * ev
            todo = fin & (mu0 > 0) & ~(out > 0)
            if not todo.any():
                continue
            shifted = Kc.copy()
            idx = np.arange(n)
            shifted[:, idx, idx] = rd(Kc[:, idx, idx] - mu0[:, None])
            good = todo & ldl_positive(np.where(todo[:, None, None], shifted, np.eye(n)))
            out = np.where(good, rd(mu0 - slack), out)
    return np.where(out > 0, out, -np.inf)


def default_shifts(glo: np.ndarray, ghi: np.ndarray, Mlo: np.ndarray, Mhi: np.ndarray,
                   lo: np.ndarray, hi: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """The shifts :func:`qp_bound` uses when given none (:func:`choose_shifts` on the float
    centres of the data, the box seen from ``x0``, scaled by its half widths)."""
    a = iv.sub(iv.const(lo), iv.const(x0))[0]
    b = iv.sub(iv.const(hi), iv.const(x0))[1]
    Mc, _ = symmetric_mid_rad(Mlo, Mhi)
    with np.errstate(all="ignore"):
        s = 0.5 * (hi - lo)
        s = np.where(s > 0, s, 1.0)
        return choose_shifts(0.5 * glo + 0.5 * ghi, Mc, a, b, s)


def qp_bound(v_hi: np.ndarray, glo: np.ndarray, ghi: np.ndarray, Mlo: np.ndarray,
             Mhi: np.ndarray, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray,
             D: np.ndarray | None = None) -> np.ndarray:
    """``(B,)`` rigorous upper bounds of ``G`` on the boxes ``[lo, hi]`` from ``G(x0) <=
    v_hi``, ``G'(x0) in [glo, ghi]`` and ``G''(x) in [Mlo, Mhi]`` on the box (``x0`` in the
    box), by the dual bound of the module docstring with shifts ``D`` (``(B, n)``, chosen
    by :func:`choose_shifts` when ``None``); ``inf`` where it is not certified."""
    B, n = lo.shape
    if not B:
        return np.zeros(0)
    a = iv.sub(iv.const(lo), iv.const(x0))[0]
    b = iv.sub(iv.const(hi), iv.const(x0))[1]
    Mc, Mr = symmetric_mid_rad(Mlo, Mhi)
    with np.errstate(all="ignore"):
        if D is None:
            D = default_shifts(glo, ghi, Mlo, Mhi, lo, hi, x0)
        D = np.where(np.isfinite(D) & (D >= 0), D, 0.0)
        eye = np.eye(n, dtype=bool)
        Dm = np.where(eye, D[:, :, None], 0.0)
        K = iv.sub(iv.const(Dm), iv.const(Mc))
        half = iv.mul(iv.const(D), iv.mul(iv.add(iv.const(a), iv.const(b)), iv.const(0.5)))
        gt = iv.add((glo, ghi), half)
        mu = _lambda_min_lower(*K)
        Kc = 0.5 * K[0] + 0.5 * K[1]
        ok = mu > 0
        Ks = np.where(ok[:, None, None], Kc, np.eye(n))
        y = np.linalg.solve(Ks, (0.5 * gt[0] + 0.5 * gt[1])[:, :, None])[:, :, 0]
        y = np.where(np.isfinite(y), y, 0.0)
        Ky = _matvec(K, y)
        r = iv.sub(gt, Ky)
        t1 = _dot(gt, iv.const(y))
        t2 = iv.mul(_dot(iv.const(y), Ky), iv.const(0.5))
        rr = iv.const(ru(np.sum(iv.sq(r)[1], axis=1) * (1.0 + 2.0 * n * EPS)))
        t3 = iv.div(rr, iv.twice(iv.const(np.where(ok, mu, 1.0))))
        ab = iv.mul(iv.const(a), iv.const(b))
        t4 = iv.mul(_dot(iv.const(D), ab), iv.const(-0.5))
        sb = np.maximum(-a, b)
        rad = iv.mul(_dot(iv.const(sb), _matvec(iv.const(Mr), sb)), iv.const(0.5))
        total = iv.add(iv.add(iv.sub(t1, t2), iv.add(t3, t4)), rad)
        ub = iv.add(iv.const(v_hi), total)[1]
    good = ok & np.isfinite(ub) & np.all(np.isfinite(Mr.reshape(B, -1)), axis=1)
    return np.where(good, ub, np.inf)

