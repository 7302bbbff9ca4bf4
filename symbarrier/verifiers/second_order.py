"""The second-order (concave-quadratic) box test with multipliers for the region constraints.

For a query "goal < 0 on the region" and a box ``B``, :class:`SecondOrder` bounds

    G(x) = goal(x) - sum_j tau_j c_j(x)

on ``B`` by :func:`symbarrier.interval.quadratic.quadratic_bound`: ``G(x0)`` and ``G'(x0)``
at the centre ``x0`` (intervals), and ``lam >= lambda_max`` of every Hessian in the interval
Hessian enclosure ``[G''](B)`` (certified, :func:`~symbarrier.interval.quadratic.lambda_upper`).
The constraints ``c_j`` come from :meth:`Query.constraints`: the band ``W - l = 0`` (any
real ``tau``) and ``c <= 0`` from the include sets and the complements of the exclude sets
(``tau >= 0``), so ``G >= goal`` on the region and ``G < 0`` on ``B`` proves ``goal < 0`` on
``B ∩ region``, whatever ``tau`` is (it is chosen by a cheap float search,
:func:`choose_multipliers`; only its sign class matters for soundness).  Affine constraints
(the faces of box sets) are left out: their Hessian is zero, and near a face the search box
already does their job.

The test needs ``G`` to be C^2 on ``B``: it is skipped (bound ``+inf``) on a box where a
point at which some op of the goal, its gradient or its Hessian graph is not C^1 may lie
(:meth:`Program.interval_kinks`: jumps, ``fabs`` at 0, ``fmin``/``fmax`` ties ...); every
other op of the op table is analytic where it is defined, and an unbounded derivative gives
an infinite enclosure, hence no proof.

The Hessian is CasADi's ``hessian`` of the full ``goal_sx`` graph (the truth of the query,
also for a factored network), compiled by :func:`~symbarrier.graph.program.compile_function`
once per query; the same program gives the arb balls of the re-check
(:meth:`SecondOrder.proves_arb`).

What was tried, and what each bought (measured, see ``docs/verifier.md`` for the numbers):

* first-order forms only (the naive and mean-value bounds of :mod:`.search`): on the
  level-set band the number of boxes grows like ``(n cond)^(n-1)``: no benchmark of
  ``models/benchmarks/`` certified within 2 million boxes;
* the quadratic bound without multipliers (``tau = 0``): valid but weak on the band, where the
  Lie derivative is indefinite across the band's thickness;
* with the band multiplier: a stable linear chain's band query ``L + gamma - tau (W - l)`` is
  a concave quadratic for a suitable ``tau``, so the whole domain is one box;
* the initial query ``W - l`` on an ``X0`` ball gets ``tau >= lambda_max(P)`` from the ball
  and is concave (one box); the faces query ``l - W`` is concave without a multiplier.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import interval as iv
from ..conditions.query import Query
from ..graph.program import Program, compile_function
from ..interval.quadratic import (box_scales, quadratic_bound, quadratic_bound_arb,
                                  scaled_lambdas, scaled_lambdas_arb)

#: the test runs on queries with at least this many states (the 2-state Dubins models of
#: Table 1 are proved fast by the first-order forms)
MIN_STATES = 3
#: golden-section steps per multiplier (the interval shrinks by 0.618 per step)
GOLDEN_STEPS = 18


def _is_affine(c: ca.SX, x: ca.SX) -> bool:
    return ca.hessian(c, x)[0].nnz() == 0


class SecondOrder:
    """The second-order test of one query (module docstring); build with :meth:`of`."""

    def __init__(self, query: Query) -> None:
        x, n = query.x, query.n
        self.n = n
        cons = [(k, c) for k, c in query.constraints() if not _is_affine(c, x)]
        self.kinds = tuple(k for k, _ in cons)
        outs = []
        for e in (query.goal_sx, *(c for _, c in cons)):
            H, g = ca.hessian(e, x)
            outs += [e, g, ca.reshape(ca.densify(H), n * n, 1)]
        self.program: Program = compile_function(ca.Function("second_order", [x], outs))

    @classmethod
    def of(cls, query: Query, min_states: int = MIN_STATES) -> SecondOrder | None:
        """The test, or ``None`` for a query with fewer than ``min_states`` states (there the
        first-order forms are fast and the test would only cost time)."""
        return cls(query) if query.n >= max(min_states, 1) else None

    # -- float ------------------------------------------------------------------------------
    def _split(self, outs, B: int):
        """Per function (goal, then the constraints): value and gradient intervals at the
        centres (columns B:), Hessian intervals on the boxes (columns :B)."""
        n, parts = self.n, []
        for f in range(len(self.kinds) + 1):
            (vlo, vhi), (glo, ghi), (hlo, hhi) = outs[3 * f: 3 * f + 3]
            H = (hlo[:, :B].T.reshape(B, n, n), hhi[:, :B].T.reshape(B, n, n))
            parts.append(((vlo[0, B:], vhi[0, B:]), (glo[:, B:].T, ghi[:, B:].T), H))
        return parts

    def bound(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(B,)`` rigorous upper bounds of the goal on ``box ∩ region`` (``inf`` where
        the test does not apply)."""
        B = len(lo)
        c = 0.5 * (lo + hi)
        outs, kink = self.program.interval_kinks([np.concatenate([lo, c]).T],
                                                 [np.concatenate([hi, c]).T])
        parts = self._split(outs, B)
        tau = choose_multipliers(self.kinds, parts, lo - c, hi - c)
        (v, g, H) = parts[0]
        for j, (cv, cg, cH) in enumerate(parts[1:]):
            t = iv.const(tau[:, j])
            v = iv.sub(v, iv.mul(t, cv))
            g = iv.sub(g, iv.mul((t[0][:, None], t[1][:, None]), cg))
            H = iv.sub(H, iv.mul((t[0][:, None, None], t[1][:, None, None]), cH))
        lam = scaled_lambdas(*H, box_scales(lo, hi))
        ub = quadratic_bound(v[1], g[0], g[1], lo, hi, c, lam)
        return np.where(kink[:B] | kink[B:], np.inf, ub)

    # -- arb --------------------------------------------------------------------------------
    def proves_arb(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Whether the test proves ``goal < 0`` on ``box ∩ region`` in arb arithmetic."""
        from flint import arb

        from ..interval import rigorous as rg
        n, m = self.n, len(self.kinds)
        c = 0.5 * (lo + hi)
        at_box, kink = self.program.rigorous_kinks([list(zip(lo, hi))])
        if kink:
            return False
        at_c, kink_c = self.program.rigorous_kinks([list(zip(c, c))])
        if kink_c:
            return False
        # the multipliers from the same float search, on the balls' double bounds
        parts = []
        for f in range(m + 1):
            v = np.array([rg.from_arb(b) for b in at_c[3 * f]]).T[:, :1]
            g = np.array([rg.from_arb(b) for b in at_c[3 * f + 1]])
            H = np.array([rg.from_arb(b) for b in at_box[3 * f + 2]])
            parts.append(((v[0], v[1]), (g[None, :, 0], g[None, :, 1]),
                          (H[:, 0].reshape(1, n, n), H[:, 1].reshape(1, n, n))))
        tau = choose_multipliers(self.kinds, parts, (lo - c)[None], (hi - c)[None])[0]
        value = at_c[0][0]
        grad = list(at_c[1])
        hess = [list(at_box[2][i * n:(i + 1) * n]) for i in range(n)]
        for j in range(m):
            t = arb(float(tau[j]))
            value = value - t * at_c[3 * j + 3][0]
            grad = [gi - t * ci for gi, ci in zip(grad, at_c[3 * j + 4])]
            cH = at_box[3 * j + 5]
            hess = [[hess[i][k] - t * cH[i * n + k] for k in range(n)] for i in range(n)]
        if not (value.is_finite() and all(gi.is_finite() for gi in grad)):
            return False
        lam = scaled_lambdas_arb(hess, box_scales(lo, hi))
        return bool(quadratic_bound_arb(value, grad, lo, hi, c, lam) < 0)


# -- the multipliers: a cheap float search (any value is sound) ------------------------------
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
