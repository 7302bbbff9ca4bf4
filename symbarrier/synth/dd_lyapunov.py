"""A Lyapunov candidate by LP without cutting planes: ``P = Lyap(Q)`` with ``Q`` diagonally
dominant in an iterated basis (basis pursuit, Ahmadi and Hall).

The cone LP of :mod:`~symbarrier.synth.candidates` constrains ``P`` through Kelley cuts on
``A^T P + P A <= 0``; in 8 states 100 phase-2 rounds leave ``A^T P + P A`` indefinite and ``P``
indefinite (hi_ord_8), so it gives no candidate.  Here ``P`` is linear in ``Q``:
``P = sum_k q_k P_k`` with ``A^T P_k + P_k A = -L E_k L^T`` (``E_k`` the symmetric unit
matrices), and ``Q' = sum_k q_k E_k`` diagonally dominant with nonnegative diagonal
(``q'_ii >= sum_j |q'_ij| + mu``) is positive semidefinite, so ``Q = L Q' L^T`` is too and
every LP point is a Lyapunov ``P`` for Hurwitz ``A`` — no cuts.  The LP maximises the sampled
separation ``t`` (``W <= 1`` on ``inner``, ``W >= t`` on ``outer``), then, with
``t >= keep t*``, the dominance margin ``mu`` (so ``Q`` is not singular).  Each round the
basis becomes ``L = chol(Q)`` (``Q' = I`` is then feasible: the next ``t*`` is at least the
previous ``P``'s ratio on the same rows), the face minimisers of ``W`` and the worst
left-out samples join the rows.

Nothing here is trusted: ``P > 0`` and ``A^T P + P A < 0`` are checked at the end and the
verifier proves (or not) the candidate like any other.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.linalg
import scipy.optimize

from .faces import face_points, thin

log = logging.getLogger(__name__)

DD_ROUNDS = 25      # basis changes at most
KEEPS = (0.95, 0.9, 0.8)  # phase 2 keeps t >= keep t* while it maximises the dominance margin:
                          # one basis pursuit per value (measured on hi_ord_8: each stalls at
                          # a sample-dependent ratio 0.9-1.6), the best ratio is kept
GOOD_RATIO = 1.3         # ... and no further value is tried once one reaches this ratio
WORST = 100         # worst left-out samples of each side added per round
POINTS = 600        # sample points of each side in the first round
STALL = 3           # rounds without a better ratio on all samples before it stops


def _rows(A: np.ndarray, L: np.ndarray, idx: list[tuple[int, int]]) -> np.ndarray:
    """``P_k`` with ``A^T P_k + P_k A = -L E_k L^T`` for the upper-triangle units ``E_k``."""
    n = len(A)
    out = []
    for i, j in idx:
        E = np.zeros((n, n))
        E[i, j] = E[j, i] = 1.0
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -(L @ E @ L.T))
        out.append(0.5 * (P + P.T))
    return np.array(out)


def _dd_lp(Ps: np.ndarray, Zi: np.ndarray, Zo: np.ndarray, idx: list[tuple[int, int]],
           keep: float) -> tuple[np.ndarray, float] | None:
    """``(q, t*)``: the two-phase LP of the module docstring on the rows ``Zi``/``Zo``."""
    n, m = Zi.shape[1], len(idx)
    off = [k for k, (i, j) in enumerate(idx) if i != j]
    no, N = len(off), m + len(off) + 2            # q, |q_off|, t, mu
    Ri = np.einsum("ni,kij,nj->nk", Zi, Ps, Zi)
    Ro = np.einsum("ni,kij,nj->nk", Zo, Ps, Zo)
    ab = np.zeros((2 * no, N))                    # +-q_k - a_k <= 0
    for r, k in enumerate(off):
        ab[2 * r, [k, m + r]] = [1.0, -1.0]
        ab[2 * r + 1, [k, m + r]] = [-1.0, -1.0]
    dd = np.zeros((n, N))                         # -q_ii + sum_j a_ij + mu <= 0
    for i in range(n):
        dd[i, idx.index((i, i))] = -1.0
        dd[i, N - 1] = 1.0
        for r, k in enumerate(off):
            if i in idx[k]:
                dd[i, m + r] = 1.0
    A_ub = np.vstack([np.hstack([Ri, np.zeros((len(Ri), no + 2))]),
                      np.hstack([-Ro, np.zeros((len(Ro), no)), np.ones((len(Ro), 1)),
                                 np.zeros((len(Ro), 1))]), ab, dd])
    b_ub = np.concatenate([np.ones(len(Ri)), np.zeros(len(Ro) + 2 * no + n)])
    t = 0.0
    for phase in (1, 2):
        cost = np.zeros(N)
        cost[N - 2 if phase == 1 else N - 1] = -1.0
        bounds = ([(None, None)] * m + [(0, None)] * no
                  + [(keep * t if phase == 2 else 0.0, None), (0, None if phase == 2 else 0)])
        res = scipy.optimize.linprog(cost, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if res.status != 0:
            log.info("DD Lyapunov LP: phase %d status %d (%s)", phase, res.status, res.message)
            return None
        if phase == 1:
            t = float(res.x[N - 2])
    return res.x[:m], t


def dd_lyapunov(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, inner: np.ndarray,
                outer: np.ndarray, box: tuple[np.ndarray, np.ndarray],
                min_ratio: float) -> tuple[np.ndarray, float] | None:
    """``(P, ratio)`` by the basis-pursuit DD LP (module docstring), ``ratio = min W(outer ∪
    face minimisers) / max W(inner)`` on all samples, or ``None`` when it stays
    ``<= min_ratio``.  Starts from ``L = diag(1/r)``."""
    if not len(inner) or not len(outer) or np.max(np.linalg.eigvals(A).real) >= 0:
        return None
    best = None
    for keep in KEEPS:
        got = _pursuit(A, x_star, r, inner, outer, box, keep)
        if got is not None and (best is None or got[1] > best[1]):
            best = got
        if best is not None and best[1] >= GOOD_RATIO:
            break
    if best is None:
        return None
    P, ratio = best
    log.info("DD Lyapunov LP: separation ratio %.4g on all samples", ratio)
    if (ratio <= min_ratio or np.min(np.linalg.eigvalsh(P)) <= 0
            or np.max(np.linalg.eigvalsh(A.T @ P + P @ A)) >= 0):
        return None
    return P, ratio


def _pursuit(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, inner: np.ndarray,
             outer: np.ndarray, box: tuple[np.ndarray, np.ndarray],
             keep: float) -> tuple[np.ndarray, float] | None:
    """One basis pursuit from ``L = diag(1/r)``: the best ``(P, ratio)`` of its rounds."""
    n = len(x_star)
    idx = [(i, j) for i in range(n) for j in range(i, n)]
    Zi, Zo = inner - x_star, outer - x_star
    Ii, Io = thin(len(Zi), POINTS), thin(len(Zo), POINTS)
    L, best, stall = np.diag(1.0 / r), None, 0
    for _ in range(DD_ROUNDS):
        Ps = _rows(A, L, idx)
        got = _dd_lp(Ps, Zi[Ii], Zo[Io], idx, keep)
        if got is None:
            break
        q, t = got
        P = np.tensordot(q, Ps, 1)
        Qp = np.zeros((n, n))
        for v, (i, j) in zip(q, idx):
            Qp[i, j] = Qp[j, i] = v
        Q = L @ Qp @ L.T
        F, fm = face_points(P, x_star, *box)
        F = F - x_star
        Io = np.concatenate([Io, len(Zo) + np.arange(len(F))])
        Zo = np.concatenate([Zo, F])
        Wi = np.einsum("ni,ij,nj->n", Zi, P, Zi)
        Wo = np.einsum("ni,ij,nj->n", Zo, P, Zo)
        ratio = float(min(np.min(Wo), np.min(fm) if len(fm) else np.inf) / np.max(Wi))
        log.debug("DD Lyapunov LP: sampled t* %.4g, ratio %.4g on all samples", t, ratio)
        if best is None or ratio > best[1] * (1 + 1e-3):
            best, stall = (P, ratio), 0
        else:
            stall += 1
            if stall >= STALL:                  # no more progress
                break
        Ii = np.union1d(Ii, np.argsort(-Wi)[:WORST])
        Io = np.union1d(Io, np.argsort(Wo)[:WORST])
        try:
            L = np.linalg.cholesky(0.5 * (Q + Q.T))
        except np.linalg.LinAlgError:
            break
    return best
