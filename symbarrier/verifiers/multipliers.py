"""The multipliers of the second-order test (:mod:`.second_order`): a cheap float search.

Any multipliers are sound (real ``tau`` for the band, ``tau >= 0`` for the set
constraints); this module only makes the bound small.  :func:`choose_multipliers` runs one
pass of coordinate descent, each coordinate by a golden-section search on a float estimate
of the quadratic bound, which is convex in each multiplier.
"""

from __future__ import annotations

import numpy as np

#: golden-section steps per multiplier (the interval shrinks by 0.618 per step)
GOLDEN_STEPS = 10


def _mid_rad(pair):
    lo, hi = pair
    with np.errstate(all="ignore"):
        mid = 0.5 * lo + 0.5 * hi
        rad = 0.5 * hi - 0.5 * lo
    return np.nan_to_num(mid, nan=0.0, posinf=0.0, neginf=0.0), rad


def _estimate(data, T: np.ndarray) -> np.ndarray:
    """Float estimate ``(B, K)`` of the quadratic bound for multiplier vectors ``T``
    ``(B, K, m)``; ``inf`` where it is not finite."""
    v, g, gr, A, Ar, cv, cg, C, Cr, a, b = data
    s = 0.5 * (b - a)
    s = np.where(s > 0, s, 1.0)
    ss = (s[:, :, None] * s[:, None, :])[:, None]
    with np.errstate(all="ignore"):
        vv = v[:, None] - np.einsum("bkm,bm->bk", T, cv)
        gg = g[:, None] - np.einsum("bkm,bmn->bkn", T, cg)
        HH = (A[:, None] - np.einsum("bkm,bmij->bkij", T, C)) * ss
        RR = (Ar[:, None] + np.einsum("bkm,bmij->bkij", np.abs(T), Cr)) * ss
        ok = np.all(np.isfinite(HH), axis=(2, 3)) & np.all(np.isfinite(RR), axis=(2, 3))
        HH = np.where(ok[..., None, None], HH, 0.0)
        lam = np.linalg.eigvalsh(HH)[..., -1] + np.sqrt(np.sum(RR * RR, axis=(2, 3)))
        lam = lam[..., None] / (s * s)[:, None]
        A_, B_ = a[:, None], b[:, None]
        best = np.full(gg.shape, -np.inf)
        for s in (-1.0, 1.0):
            ge = gg + s * gr[:, None]
            ends = np.maximum(ge * A_ + 0.5 * lam * A_ ** 2, ge * B_ + 0.5 * lam * B_ ** 2)
            d = np.clip(ge / np.where(lam < 0, -lam, 1.0), A_, B_)
            vert = ge * d + 0.5 * lam * d ** 2
            best = np.maximum(best, np.where(lam < 0, vert, ends))
        est = vv + np.sum(best, axis=2)
    return np.where(ok & np.isfinite(est), est, np.inf)


def choose_multipliers(kinds, parts, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(B, m)`` multipliers (``>= 0`` for ``le`` constraints) that make the float estimate of
    the quadratic bound small: one pass of coordinate descent, each coordinate by a
    golden-section search (the estimate is convex in each multiplier: ``lambda_max`` of an
    affine matrix family is convex and the separable maximum is convex and nondecreasing in
    ``lambda``) on a log-like scale ``tau = s sinh``-style (:func:`_tau_of`) spanning 1/16 of
    the smallest to 16 times the largest ratio of the goal's value, gradient and Hessian
    sizes to the constraint's."""
    B, m = len(a), len(kinds)
    tau = np.zeros((B, m))
    if not m:
        return tau
    (v, _), (g, gr), (A, Ar) = [_mid_rad(p) for p in parts[0]]
    cons = [[_mid_rad(p) for p in part] for part in parts[1:]]
    cv = np.stack([c[0][0] for c in cons], 1)
    cg, C = np.stack([c[1][0] for c in cons], 1), np.stack([c[2][0] for c in cons], 1)
    Cr = np.stack([c[2][1] for c in cons], 1)
    data = (v, g, gr, A, Ar, cv, cg, C, Cr, a, b)
    sizes = (np.abs(v), np.sqrt(np.sum(g * g, axis=1)), np.sqrt(np.sum(A * A, axis=(1, 2))))
    best = _estimate(data, tau[:, None, :])[:, 0]
    for j, kind in enumerate(kinds):
        with np.errstate(all="ignore"):
            ratios = np.stack([sizes[0] / np.abs(cv[:, j]),
                               sizes[1] / np.sqrt(np.sum(cg[:, j] ** 2, axis=1)),
                               sizes[2] / np.sqrt(np.sum(C[:, j] ** 2, axis=(1, 2)))], 1)
            ok = np.isfinite(ratios) & (ratios > 0)
            top = np.log2(np.max(np.where(ok, ratios, 1e-300), axis=1)) + 4
            bottom = np.log2(np.min(np.where(ok, ratios, 1e300), axis=1)) - 4
        known = ok.any(axis=1)
        top, bottom = np.where(known, top, 0.0), np.where(known, bottom, 0.0)
        span = top - bottom + 1.0
        u_lo = np.zeros(B) if kind == "le" else -span
        tau, best = _golden(data, tau, best, j, u_lo, span, bottom)
    return tau


def _tau_of(u: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """``sign(u) 2^bottom (2^|u| - 1)``: monotone, 0 at 0, geometric for large ``|u|``."""
    return np.sign(u) * 2.0 ** bottom * np.expm1(np.abs(u) * np.log(2.0))


def _golden(data, tau, best, j, u_lo, u_hi, bottom, steps: int = GOLDEN_STEPS):
    """Golden-section search of multiplier ``j`` over ``u in [u_lo, u_hi]`` per box; returns
    ``(tau, best)`` updated wherever a point beat the current estimate ``best``."""
    r = (np.sqrt(5.0) - 1.0) / 2.0
    lo, hi = u_lo.copy(), u_hi.copy()
    x1, x2 = hi - r * (hi - lo), lo + r * (hi - lo)

    def f(u):
        T = tau.copy()
        T[:, j] = _tau_of(u, bottom)
        return _estimate(data, T[:, None, :])[:, 0], T

    (f1, T1), (f2, T2) = f(x1), f(x2)
    tau, best = tau.copy(), best.copy()
    for k in range(steps + 1):
        for fv, T in ((f1, T1), (f2, T2)):
            better = fv < best
            tau[better], best[better] = T[better], fv[better]
        if k == steps:
            break
        left = f1 <= f2                       # then the minimum is in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        u = np.where(left, hi - r * (hi - lo), lo + r * (hi - lo))
        fn, Tn = f(u)
        L = left[:, None]
        x1, f1, T1, x2, f2, T2 = (np.where(left, u, x2), np.where(left, fn, f2),
                                  np.where(L, Tn, T2), np.where(left, x1, u),
                                  np.where(left, f1, fn), np.where(L, T1, Tn))
    return tau, best
