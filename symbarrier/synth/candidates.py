"""Candidates from the linearisation: a Lyapunov quadratic tried before the trace LP.

The trace LP alone is weak in ``n`` dimensions: a few hundred trace points pin a quadratic
``W`` with ``n (n + 1) / 2`` coefficients only loosely, and on stiff chains the LP candidate
misses the decrease condition in a thin direction for many iterations.  The linearisation
gives a candidate that does not depend on which traces were drawn:

1. **equilibrium** :func:`equilibrium`: ``f(x*) = 0`` by ``scipy.optimize.root`` (hybr, with
   the closed loop's CasADi Jacobian) from the centre of the domain and of ``X0``'s bounding
   box; a root is accepted only inside the domain with ``|f(x*)| <= 1e-9 (1 + |f|_scale)``;
2. **Jacobian** ``A = df/dx (x*)`` from the same CasADi graph (``ClosedLoop.jacobian``);
3. **Lyapunov** :func:`lyapunov_matrices`: when ``A`` is Hurwitz (``max Re eig < 0``),
   ``A^T P + P A = -Q`` (``scipy.linalg.solve_continuous_lyapunov``) for
   ``Q = diag(1 / r^2)`` (``r`` the domain half-widths: ``I`` in the domain's own scale) and
   ``Q = I``; ``P`` must come out symmetric positive definite;
4. **in the template** :func:`template_coefficients`: ``W = (x - x*)^T P (x - x*)`` written in
   the template's monomials (quadratic part ``P``, linear ``-2 P x*``, constant
   ``x*^T P x*``); a template that lacks a monomial ``W`` needs gives no candidate;
5. **level** :func:`scaled_candidate`: ``W / l`` with ``l`` between the largest sampled ``W``
   on ``X0`` and the smallest on ``U ∩ domain`` and the faces (geometric mean), so that the
   level loop's ``{W = 1}`` is the ellipsoid.

How it joins the LP (decided and measured, see docs/benchmarks.md): the level loop tries the
candidates **first**, each only after a sampling falsification finds no counterexample, with
the band Lie query and the three level queries of the ordinary loop (so a certificate from a
candidate is proved by exactly the same queries as one from the LP, and rechecked the same
way); if none proves, the run continues with the trace LP unchanged.  An extra LP column
(the fixed function ``W``) was the other option considered: it changes nothing for a
quadratic template, whose span already contains ``W`` (the LP simply does not choose it from
the traces), so "try first" is what makes the difference.  Candidate queries run with a
quarter of the verifier budget so a bad candidate cannot eat the run.

Nothing here is trusted: a wrong equilibrium, a non-Hurwitz ``A`` or a bad level only costs
time; ``proved`` comes from the verifier alone.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..system.closed_loop import ClosedLoop
from ..template.basis import Template
from .dd_lyapunov import dd_lyapunov
from .faces import face_points, thin

log = logging.getLogger(__name__)

MIN_RATIO = 1.0         # the cone LP must separate the samples by at least this ratio
CONE_ROUNDS = 100       # cutting-plane rounds of each phase of the cone LP
PHASE1_TOL = 1e-3       # phase 1 stops when max eig(A^T P + P A) <= this * max |entry|
CONE_SECONDS = 1.5      # and at most this long per phase and state beyond 3 (the verifier
                        # checks P anyway): 1.5 s for n <= 4, 4.5 s for 6, 7.5 s for 8
SAMPLE_ROUNDS = 4       # cone LP re-solves with the worst left-out samples added
CONE_POINTS = 600       # sample points of each side kept as LP rows
ROOT_TOL = 1e-9          # accepted |f(x*)|, relative to 1 + the scale of f on the domain


@dataclass(frozen=True)
class Candidate:
    """``W = (x - x*)^T P (x - x*)`` as template coefficients ``c`` (unscaled), and its label."""

    label: str
    coefficients: np.ndarray
    P: np.ndarray
    x_star: np.ndarray


def equilibrium(loop: ClosedLoop) -> np.ndarray | None:
    """A point ``x*`` inside the domain with ``f(x*) ≈ 0`` (see the module docstring), or
    ``None`` when the root finder finds none from the two starting points."""
    spec = loop.spec
    D = spec.domain
    starts = [0.5 * (D.lo + D.hi)]
    box = spec.initial.bounding_box()
    if box is not None:
        starts.append(0.5 * (box[0] + box[1]))
    starts.append(np.zeros(loop.n))
    scale = 1.0 + float(np.max(np.abs(loop(np.array(starts)))))

    def fun(x):
        return loop(x[None, :])[0]

    def jac(x):
        return np.asarray(loop.jacobian(x)).reshape(loop.n, loop.n)

    for x0 in starts:
        if not np.all(np.isfinite(x0)):
            continue
        try:
            sol = scipy.optimize.root(fun, x0, jac=jac, method="hybr")
        except (ValueError, RuntimeError, np.linalg.LinAlgError):
            continue
        x = np.asarray(sol.x, float)
        if (np.all(np.isfinite(x)) and D.contains(x[None, :])[0]
                and np.max(np.abs(fun(x))) <= ROOT_TOL * scale):
            return x
    return None


def lyapunov_matrices(A: np.ndarray, r: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """``[(label, P)]`` with ``A^T P + P A = -Q`` for ``Q = diag(1/r^2)`` and ``Q = I``, ``P``
    symmetric positive definite; empty when ``A`` is not Hurwitz."""
    if not np.all(np.isfinite(A)) or np.max(np.linalg.eigvals(A).real) >= 0:
        return []
    out = []
    for label, Q in (("Q = diag(1/r^2)", np.diag(1.0 / r ** 2)), ("Q = I", np.eye(len(r)))):
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)
        P = 0.5 * (P + P.T)
        if np.all(np.isfinite(P)) and np.min(np.linalg.eigvalsh(P)) > 0:
            out.append((label, P))
    return out


def _sym_index(n: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i, n)]


def _quad_rows(Z: np.ndarray, idx: list[tuple[int, int]]) -> np.ndarray:
    """Rows ``z^T P z`` as linear functions of the upper-triangle entries of ``P``."""
    return np.stack([Z[:, i] * Z[:, j] * (1.0 if i == j else 2.0) for i, j in idx], axis=1)


def _unpack(p: np.ndarray, n: int, idx: list[tuple[int, int]]) -> np.ndarray:
    P = np.zeros((n, n))
    for v, (i, j) in zip(p, idx):
        P[i, j] = P[j, i] = v
    return P


def cone_lp(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, inner: np.ndarray,
            outer: np.ndarray, rounds: int = CONE_ROUNDS,
            box: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, float] | None:
    """``(P, ratio)``: a Lyapunov ``P`` for ``A`` that separates the samples, by an LP with
    cutting planes, or ``None``.

    Variables: the entries of ``P`` and ``t``.  Maximise ``t`` subject to ``W <= 1`` on
    ``inner``, ``W >= t`` on ``outer`` (``W = (x - x*)^T P (x - x*)``) and the cuts
    ``v^T (A^T P + P A + mu Q_0) v <= 0`` (first for ``v = e_i, e_i ± e_j``; then, each round,
    the eigenvectors of ``A^T P + P A + mu Q_0`` with positive eigenvalues: Kelley's cutting
    planes for the Lyapunov cone), ``Q_0 = diag(1/r^2)`` scaled to ``max = 1`` on ``inner``.
    Phase 1 maximises ``t`` with ``mu = 0``; phase 2 keeps ``t >= sqrt(t*)`` and maximises
    the decrease margin ``mu`` (an LP optimum of phase 1 has a singular ``Q``, whose zero
    decrease directions make the band Lie query needlessly hard).  ``ratio`` is
    ``min W(outer) / max W(inner)`` of the final ``P``; ``t*`` must exceed :data:`MIN_RATIO`.
    Phase 1 stops at a loose tolerance (:data:`PHASE1_TOL`), phase 2 as soon as
    ``A^T P + P A + mu/2 Q_0`` is negative definite (or after :data:`CONE_SECONDS` per state
    beyond 3).
    The LP sees :data:`CONE_POINTS` of each side; when the ratio on *all* samples is not
    above :data:`MIN_RATIO`, the worst left-out samples join and it is solved again (up to
    :data:`SAMPLE_ROUNDS` times); with ``box`` (the domain) the face minimisers of each
    solution's ``W`` join the outer samples too (face samples miss them in 6+ states).
    ``A^T P + P A`` negative definite and ``P`` positive definite are checked at the end."""
    if not len(inner) or not len(outer) or np.max(np.linalg.eigvals(A).real) >= 0:
        return None
    Ii, Io = thin(len(inner), CONE_POINTS), thin(len(outer), CONE_POINTS)
    for _ in range(SAMPLE_ROUNDS):       # add the worst samples left out, then re-solve
        got = _cone_lp(A, x_star, r, inner[Ii], outer[Io], rounds)
        if got is None:
            return None
        P = got[0]
        if box is not None:   # the face minimisers of this P join the outer samples
            F = face_points(P, x_star, *box)[0]
            Io = np.concatenate([Io, len(outer) + np.arange(len(F))])
            outer = np.concatenate([outer, F])
        Wi = np.einsum("ni,ij,nj->n", inner - x_star, P, inner - x_star)
        Wo = np.einsum("ni,ij,nj->n", outer - x_star, P, outer - x_star)
        ratio = float(np.min(Wo) / np.max(Wi))
        if ratio > MIN_RATIO:
            log.info("linearisation cone LP: separation ratio %.4g on all samples", ratio)
            return P, ratio
        Ii = np.union1d(Ii, np.argsort(-Wi)[:CONE_POINTS // 6])
        Io = np.union1d(Io, np.argsort(Wo)[:CONE_POINTS // 6])
    return None


def _cone_lp(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, inner: np.ndarray,
             outer: np.ndarray, rounds: int) -> tuple[np.ndarray, float] | None:
    """One solve of :func:`cone_lp` on the given rows."""
    n = len(x_star)
    idx = _sym_index(n)
    Zi, Zo = inner - x_star, outer - x_star
    t_end = time.perf_counter() + CONE_SECONDS * max(1, n - 3)
    Ri, Ro = _quad_rows(Zi, idx), _quad_rows(Zo, idx)
    m = len(idx)

    def lie_row(v):                     # v^T (A^T P + P A) v = 2 (A v)^T P v, linear in P
        Av = A @ v
        return np.array([2 * (Av[i] * v[j] + (Av[j] * v[i] if i != j else 0.0))
                         for i, j in idx])

    cuts = [np.eye(n)[i] for i in range(n)]
    cuts += [np.eye(n)[i] + sg * np.eye(n)[j]
             for i in range(n) for j in range(i + 1, n) for sg in (1.0, -1.0)]
    Q0 = np.diag(1.0 / r ** 2)
    Q0 = Q0 / np.max(Ri @ np.array([Q0[i, j] for i, j in idx]))
    P, t = None, None
    for phase in (1, 2):                 # 1: maximise t; 2: maximise mu with t >= sqrt(t*)
        for _ in range(rounds):
            C = np.array([np.append(lie_row(v), 0.0 if phase == 1 else v @ Q0 @ v)
                          for v in cuts])
            rows = [np.hstack([Ri, np.zeros((len(Ri), 2))]),
                    np.hstack([-Ro, np.ones((len(Ro), 1)), np.zeros((len(Ro), 1))]),
                    np.hstack([C[:, :m], np.zeros((len(C), 1)), C[:, m:]])]
            cost = np.zeros(m + 2)
            cost[m if phase == 1 else m + 1] = -1.0
            lo_t = 0.0 if phase == 1 else np.sqrt(t)
            res = scipy.optimize.linprog(
                cost, A_ub=np.vstack(rows),
                b_ub=np.concatenate([np.ones(len(Ri)), np.zeros(len(Ro)), np.zeros(len(C))]),
                bounds=[(None, None)] * m + [(lo_t, None), (0, None if phase == 2 else 0)],
                method="highs")
            if res.status != 0:
                log.info("linearisation cone LP: phase %d LP status %d (%s)", phase,
                         res.status, res.message)
                return None
            P = _unpack(res.x[:m], n, idx)
            mu = res.x[m + 1]
            M = A.T @ P + P @ A + mu * Q0
            ev, V = np.linalg.eigh(M)
            if phase == 1:   # only t matters here: a loose tolerance
                done = ev[-1] <= PHASE1_TOL * np.max(np.abs(M))
            else:            # done once the decrease is strict: half of mu is kept
                done = np.max(np.linalg.eigvalsh(M - 0.5 * mu * Q0)) < 0
            if done or time.perf_counter() > t_end:
                break
            cuts += [V[:, k] for k in range(n) if ev[k] > 0]
        if phase == 1:
            t = float(res.x[m])
            if not t > MIN_RATIO:
                log.info("linearisation cone LP: sampled separation ratio %.4g", t)
                return None
    lie_max = float(np.max(np.linalg.eigvalsh(A.T @ P + P @ A)))
    p_min = float(np.min(np.linalg.eigvalsh(P)))
    if lie_max >= 0 or p_min <= 0:   # the cuts did not converge (round or time cap)
        log.info("linearisation cone LP: no Lyapunov P after %d cuts (max eig(A^T P + P A) "
                 "%.3g, min eig P %.3g)", len(cuts), lie_max, p_min)
        return None
    p = np.array([P[i, j] for i, j in idx])
    ratio = float(np.min(Ro @ p) / np.max(Ri @ p))
    log.info("linearisation cone LP: sampled separation ratio %.4g (%d cuts)", ratio, len(cuts))
    return (P, ratio) if ratio > MIN_RATIO else None


def template_coefficients(template: Template, P: np.ndarray,
                          x_star: np.ndarray) -> np.ndarray | None:
    """Coefficients ``c`` with ``c . phi = (x - x*)^T P (x - x*)``, or ``None`` when the
    template is not polynomial or lacks a monomial with a nonzero coefficient."""
    if template.exponents is None:
        return None
    n = len(x_star)
    want: dict[tuple[int, ...], float] = {}
    for i in range(n):
        for j in range(i, n):
            e = [0] * n
            e[i] += 1
            e[j] += 1
            want[tuple(e)] = P[i, i] if i == j else 2.0 * P[i, j]
    g = -2.0 * P @ x_star
    for i in range(n):
        e = [0] * n
        e[i] = 1
        want[tuple(e)] = g[i]
    want[(0,) * n] = float(x_star @ P @ x_star)
    index = {e: k for k, e in enumerate(template.exponents)}
    big = max(abs(v) for v in want.values())
    c = np.zeros(template.size)
    for e, v in want.items():
        if e in index:
            c[index[e]] = v
        elif abs(v) > 1e-12 * big:
            return None
    return c


def lyapunov_candidates(loop: ClosedLoop, template: Template, inner: np.ndarray | None = None,
                        outer: np.ndarray | None = None) -> list[Candidate]:
    """The candidates of steps 1-4 (unscaled), the cone LP's first when ``inner`` (points
    that must lie in the level set) and ``outer`` (points outside it) are given; empty when
    any step gives nothing."""
    x_star = equilibrium(loop)
    if x_star is None:
        log.info("linearisation candidates: no equilibrium found in the domain")
        return []
    A = np.asarray(loop.jacobian(x_star)).reshape(loop.n, loop.n)
    if not np.all(np.isfinite(A)):
        log.info("linearisation candidates: the Jacobian at x* is not finite")
        return []
    D = loop.spec.domain
    r = np.maximum(np.abs(D.lo - x_star), np.abs(D.hi - x_star))
    r = np.where(r > 0, r, 1.0)
    out = []
    found = lyapunov_matrices(A, r)
    if inner is not None and outer is not None:
        cone = cone_lp(A, x_star, r, inner, outer, box=(D.lo, D.hi))
        if cone is None:   # the cuts do not converge in 8 states: the cut-free DD LP
            cone = dd_lyapunov(A, x_star, r, inner, outer, (D.lo, D.hi), MIN_RATIO)
            if cone is not None:
                found.insert(0, ("DD Lyapunov LP", cone[0]))
        else:
            found.insert(0, ("cone LP", cone[0]))
    for label, P in found:
        c = template_coefficients(template, P, x_star)
        if c is not None:
            out.append(Candidate(label, c, P, x_star))
    log.info("linearisation candidates: x* = %s, max Re eig(A) = %.3g, %d candidate(s)",
             np.round(x_star, 6).tolist(), float(np.max(np.linalg.eigvals(A).real)), len(out))
    return out


def face_minima(P: np.ndarray, x_star: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Lower bounds of ``min W`` on each face of the box ``[lo, hi]`` for ``W = (x - x*)^T P
    (x - x*)``: on the hyperplane ``x_i = b`` the minimum is ``(b - x*_i)^2 / (P^-1)_ii``
    (the face lies in it).  Face samples miss the face minima of thin ellipsoids in 6 or more
    states; these values keep the candidate's level below them."""
    try:
        return face_points(P, x_star, lo, hi)[1]
    except np.linalg.LinAlgError:
        return np.zeros(0)


def scaled_candidate(c: np.ndarray, w_inner: np.ndarray, w_outer: np.ndarray) -> np.ndarray | None:
    """``c / l`` with ``l = sqrt(max W(X0 samples) * min W(outer samples))``, or ``None`` when
    the samples leave no window (``max`` on ``X0`` not below ``min`` outside)."""
    if not len(w_inner) or not len(w_outer):
        return None
    lo, hi = float(np.max(w_inner)), float(np.min(w_outer))
    if not (0 < lo < hi and np.isfinite(hi)):
        return None
    return c / np.sqrt(lo * hi)
