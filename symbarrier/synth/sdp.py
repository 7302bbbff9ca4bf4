"""A Lyapunov candidate by a semidefinite program (Clarabel): the separation SDP.

Find ``W = (x - x*)^T P (x - x*)``, in the scaled coordinates ``y = (x - x*) / r`` (``r``
the domain half-widths around ``x*``, ``D = diag(r)``, ``P_y = D P D``, ``A_y = D^-1 A D``)::

    max  t  (phase 1),  then  max mu  with  t >= t*^KEEP_POWER  (phase 2)
    A_y^T P_y + P_y A_y + mu I <= 0,   mu >= 0,   P_y >= EPS I
    W <= 1 at the inner points,        W >= t at the outer points           (linear rows)
    min W on each hyperplane {x_i = b} >= t:  S P_y S - t e_i e_i^T >= 0    (S = I, S_ii = d)
    W <= 1 on a ball X0, W >= t on a ball U: S-lemma LMIs, one multiplier each

where ``d = (b - x*_i) / r_i``: ``q(w) = (d e_i + w)^T P_y (d e_i + w) - t >= 0`` for all
``w ⊥ e_i`` is exactly that matrix being PSD.  :func:`from_spec` makes the constraints
exact where the set kind allows (the vertices of a box ``X0``, the S-lemma of a ball, the
hyperplanes of the domain faces and of an ``outside_box`` ``U``) and keeps samples
otherwise; then the SDP sees what the level loop checks (max ``W`` on the ``X0`` samples,
min on the outer samples and the face minima of :mod:`.faces`), without sampling luck.
Clarabel's PSD cone takes the upper triangle column by column, the off-diagonal entries
times ``sqrt(2)`` (:func:`svec`).

Phase 2 (measured, seed 0, Lie boxes of the band query; hi_ord_* prove the Lie condition
with 1 box, so their other queries' boxes are given): phase 1's optimum has a singular
decrease matrix, whose zero directions make the band Lie query hard, so phase 2 trades
separation for margin.  ``t >= t*^0.5`` (kept): cart-pole 44 099, hi_ord_4/6 35/119 boxes,
hi_ord_8 159/155 (seeds 1/2); ``t >= 0.9 t*``: the cart-pole candidate has sampled Lie
counterexamples (its level set reaches where the tanh network saturates; the run falls
back to the trace LP, 116 253 boxes, 89 s), hi_ord_4/6 37/123, hi_ord_8 175/169;
``t >= t*^0.25``: cart-pole 44 599; ``t >= 0.5 t*``: 46 447; the relative decay form
``A^T P + P A + alpha P <= 0`` (bisection on ``alpha``, then half or 0.9 of the largest):
46 873 and 47 611.  The cart-pole's box count hardly depends on the objective (44-48 k; the
cone LP's candidates took 36.8-49.5 k on seeds 0-9).

What it replaced, and what that bought (measured on the shared machine): the Kelley
cutting-plane cone LP (cuts ``v^T (A^T P + P A + mu Q_0) v <= 0``) did not converge in 8
states (hi_ord_8, seeds 0-3: 229-340 cuts left ``A^T P + P A`` and ``P`` indefinite; ~13 s
of a 14.4 s run), and the diagonally dominant LP (basis pursuit) that stood in for it
reached only a sample-dependent ratio: 0.987 on seed 1 (no candidate), 1.43 on seed 2 with
a decrease so thin that the band Lie query timed out (19 251 boxes), so hi_ord_8 certified
on 2 of seeds 0-3, in 24-27 s.  The SDP reaches ``t* = 1.806`` on every seed (the exact
constraints do not depend on the samples); the whole candidate step takes 0.55 s on
hi_ord_8 (0.07 s on hi_ord_6, 0.01 s in 4 states) and hi_ord_8 certifies on seeds 0-3 in
2.6-2.7 s.  Both LPs were removed: Clarabel is a dependency, and a failed solve (none on
the benchmarks) leaves the Lyapunov-equation candidates as the fallback.

Nothing here is trusted: a failed or inaccurate solve gives ``None`` (never an exception),
``P > 0`` and ``A^T P + P A < 0`` are checked with ``eigvalsh`` at the end, and the verifier
proves (or not) the candidate like any other.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

try:
    import clarabel
except ImportError:     # a dependency (pyproject); without it there is just no SDP candidate
    clarabel = None

from ..system.sets import Ball, Box, OutsideBox
from .faces import face_points, thin

log = logging.getLogger(__name__)

KEEP_POWER = 0.5    # phase 2 keeps t >= t*^KEEP_POWER while it maximises the decrease margin
EPS = 1e-6          # P_y >= EPS I
SECONDS = 5.0       # Clarabel's time limit per solve
OK = ("Solved", "AlmostSolved")
POINTS = 600        # sample rows of each side in the first solve
WORST = 100         # worst left-out samples of each side added per re-solve
ROUNDS = 4          # solves at most


def svec(M: np.ndarray) -> np.ndarray:
    """Clarabel's PSD-triangle vector of a symmetric ``M``: the upper triangle column by
    column, off-diagonal entries times ``sqrt(2)`` (so ``svec(A) . svec(B) = tr(A B)``)."""
    n = len(M)
    return np.array([M[i, j] * (1.0 if i == j else np.sqrt(2.0))
                     for j in range(n) for i in range(j + 1)])


class _Problem:
    """Rows ``A x + s = b`` of the SDP, one cone after another; ``x = (p, t, mu, lambdas)``
    with ``p`` the upper triangle of ``P_y`` (``(i, j)``, ``i <= j``, plain entries)."""

    def __init__(self, n: int, n_mult: int):
        self.n = n
        self.idx = [(i, j) for i in range(n) for j in range(i, n)]
        self.m = len(self.idx)
        self.T, self.MU = self.m, self.m + 1
        self.N = self.m + 2 + n_mult
        self.rows: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.cones: list = []

    def units(self) -> list[np.ndarray]:
        """The symmetric unit matrices ``E_k`` of the entries of ``p``."""
        out = []
        for i, j in self.idx:
            E = np.zeros((self.n, self.n))
            E[i, j] = E[j, i] = 1.0
            out.append(E)
        return out

    def nonneg(self, G: np.ndarray, h: np.ndarray) -> None:
        """``G x <= h``."""
        self.rows.append(G)
        self.b.append(h)
        self.cones.append(clarabel.NonnegativeConeT(len(h)))

    def psd(self, M0: np.ndarray, Ms: dict[int, np.ndarray]) -> None:
        """``M0 + sum_k x_k Ms[k] >= 0`` (symmetric matrices of one size)."""
        k = len(M0)
        G = np.zeros((k * (k + 1) // 2, self.N))
        for col, M in Ms.items():
            G[:, col] = -svec(M)
        self.rows.append(G)
        self.b.append(svec(M0))
        self.cones.append(clarabel.PSDTriangleConeT(k))

    def solve(self, q: np.ndarray) -> np.ndarray | None:
        """``argmin q . x`` over the rows, or ``None`` unless Clarabel reports solved."""
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.time_limit = SECONDS
        try:
            solver = clarabel.DefaultSolver(
                sp.csc_matrix((self.N, self.N)), q, sp.csc_matrix(np.vstack(self.rows)),
                np.concatenate(self.b), self.cones, st)
            sol = solver.solve()
        except Exception as e:          # never an exception out of here (the verifier proves)
            log.info("Lyapunov SDP: Clarabel failed (%s: %s)", type(e).__name__, e)
            return None
        except BaseException as e:      # a Rust panic is a pyo3 PanicException(BaseException)
            if type(e).__name__ != "PanicException":
                raise
            log.info("Lyapunov SDP: Clarabel panicked (%s)", e)
            return None
        status = str(sol.status).split(".")[-1]
        if status not in OK:
            log.info("Lyapunov SDP: Clarabel status %s", status)
            return None
        x = np.asarray(sol.x, float)
        return x if np.all(np.isfinite(x)) else None


def _ball_lmi(D: np.ndarray, c: np.ndarray, rho: float) -> np.ndarray:
    """The homogenised matrix of ``g(y) = rho^2 - |D y - c|^2`` (``[y; 1]^T G [y; 1]``)."""
    n = len(D)
    G = np.zeros((n + 1, n + 1))
    G[:n, :n] = -np.diag(D ** 2)
    G[:n, n] = G[n, :n] = D * c
    with np.errstate(all="ignore"):     # huge sets: inf, and the caller skips the ball
        G[n, n] = np.float64(rho) ** 2 - c @ c
    return G


@dataclass(frozen=True)
class Constraints:
    """What the SDP must separate, in ``x``: ``W <= 1`` at the points ``inner`` and on the
    balls ``("inner", centre, radius)``; ``W >= t`` at the points ``outer``, on the balls
    ``("outer", ...)`` and on the hyperplanes ``planes`` ``(i, b)`` (``x_i = b``, whose
    minimum bounds ``W`` on a box face or on a half-space ``x_i >= b`` beyond ``x*``)."""

    inner: np.ndarray
    outer: np.ndarray
    planes: tuple[tuple[int, float], ...] = ()
    balls: tuple[tuple[str, np.ndarray, float], ...] = ()


def from_spec(spec, x_star: np.ndarray, inner: np.ndarray, outer: np.ndarray) -> Constraints:
    """Exact constraints where the set kind allows, samples otherwise: a bounded box ``X0``
    gives the vertices of ``X0 ∩ domain`` (a convex ``W`` is largest at one), a ball ``X0``
    or ``U`` its S-lemma LMI, an ``outside_box`` ``U`` with ``x*`` strictly inside its box
    the hyperplanes of its finite bounds (each point of ``U`` lies beyond one of them, away
    from ``x*``); the domain faces are always hyperplanes.  The samples of a side that is
    exact are dropped (they add nothing)."""
    D, X0, U = spec.domain, spec.initial, spec.unsafe
    planes = [(i, float(b)) for i in range(len(D.lo)) for b in (D.lo[i], D.hi[i])
              if np.isfinite(b)]
    balls = []
    if isinstance(X0, Ball):
        balls.append(("inner", np.asarray(X0.center, float), float(X0.radius)))
        inner = np.zeros((0, len(D.lo)))
    elif isinstance(X0, Box) and X0.is_bounded and len(D.lo) <= 12:
        lo, hi = np.maximum(X0.lo, D.lo), np.minimum(X0.hi, D.hi)
        if np.all(lo <= hi):
            inner = Box(lo, hi).vertices()
    if isinstance(U, Ball):
        balls.append(("outer", np.asarray(U.center, float), float(U.radius)))
        outer = np.zeros((0, len(D.lo)))
    elif isinstance(U, OutsideBox) and np.all((U.box.lo < x_star) & (x_star < U.box.hi)):
        planes += [(i, float(b)) for i in range(len(D.lo))
                   for b in (U.box.lo[i], U.box.hi[i]) if np.isfinite(b)]
        outer = np.zeros((0, len(D.lo)))
    return Constraints(inner, outer, tuple(sorted(set(planes))), tuple(balls))


def _build(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, con: Constraints) -> _Problem:
    """All rows of the SDP of the module docstring for ``con`` (phase 2 appends
    ``t >= t*^KEEP_POWER``)."""
    n = len(x_star)
    pr = _Problem(n, len(con.balls))
    E = pr.units()
    Ay = A * r[None, :] / r[:, None]                        # D^-1 A D
    Yi, Yo = (con.inner - x_star) / r, (con.outer - x_star) / r
    quad = lambda Y: np.stack([Y[:, i] * Y[:, j] * (1.0 if i == j else 2.0)  # noqa: E731
                               for i, j in pr.idx], axis=1)
    z = np.zeros
    if len(Yi):
        pr.nonneg(np.hstack([quad(Yi), z((len(Yi), pr.N - pr.m))]), np.ones(len(Yi)))
    if len(Yo):
        G = np.hstack([-quad(Yo), z((len(Yo), pr.N - pr.m))])
        G[:, pr.T] = 1.0
        pr.nonneg(G, z(len(Yo)))
    for i, bnd in con.planes:          # min of W on {y_i = d} >= t: S P_y S - t E_ii >= 0
        S = np.eye(n)
        S[i, i] = (bnd - x_star[i]) / r[i]
        Eii = z((n, n))
        Eii[i, i] = -1.0
        pr.psd(z((n, n)), {**{k: S @ Ek @ S for k, Ek in enumerate(E)}, pr.T: Eii})
    lift = lambda M: np.pad(M, ((0, 1), (0, 1)))              # noqa: E731
    corner = z((n + 1, n + 1))
    corner[n, n] = 1.0
    for k, (side, c, rho) in enumerate(con.balls):           # S-lemma, multiplier lam >= 0
        G = _ball_lmi(r, c - x_star, rho)
        if side == "inner":                                  # 1 - W - lam g >= 0
            pr.psd(corner, {**{j: -lift(Ej) for j, Ej in enumerate(E)}, pr.m + 2 + k: -G})
        else:                                                # W - t - lam g >= 0
            pr.psd(z((n + 1, n + 1)), {**{j: lift(Ej) for j, Ej in enumerate(E)},
                                       pr.T: -corner, pr.m + 2 + k: -G})
        lam = z((1, pr.N))
        lam[0, pr.m + 2 + k] = -1.0
        pr.nonneg(lam, z(1))
    pr.psd(-EPS * np.eye(n), {k: Ek for k, Ek in enumerate(E)})        # P_y >= EPS I
    mu = z((1, pr.N))
    mu[0, pr.MU] = -1.0
    pr.nonneg(mu, z(1))                                                 # mu >= 0
    pr.psd(z((n, n)), {**{k: -(Ay.T @ Ek + Ek @ Ay) for k, Ek in enumerate(E)},
                       pr.MU: -np.eye(n)})                              # decrease
    return pr


def lyapunov_sdp(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, con: Constraints,
                 samples: tuple[np.ndarray, np.ndarray], box: tuple[np.ndarray, np.ndarray],
                 min_ratio: float,
                 keep_power: float = KEEP_POWER) -> tuple[np.ndarray, float] | None:
    """``(P, ratio)`` by the two-phase SDP of the module docstring on ``con``, ``P`` in
    ``x`` coordinates and ``ratio = min W(outer samples ∪ face minima) / max W(inner
    samples)`` over ``samples = (inner, outer)``, or ``None`` when ``A`` is not Hurwitz,
    Clarabel does not solve, the ratio is not above ``min_ratio``, or the final ``P`` fails
    the eigenvalue checks.  At most :data:`POINTS` point rows of each side of ``con`` go into
    the SDP; while a left-out point violates its row (``W > 1`` inside, ``W < t`` outside),
    the worst :data:`WORST` of each side join and it is solved again."""
    con = Constraints(con.inner[np.all(np.isfinite(con.inner), axis=1)],
                      con.outer[np.all(np.isfinite(con.outer), axis=1)], con.planes, con.balls)
    if clarabel is None:
        log.info("Lyapunov SDP: clarabel is not installed (pip install clarabel)")
        return None
    if not all(np.all(np.isfinite(_ball_lmi(r, c - x_star, rho))) for _, c, rho in con.balls):
        log.info("Lyapunov SDP: a ball too large for floating point in the domain's scale")
        return None
    if (not np.all(np.isfinite(A)) or np.max(np.linalg.eigvals(A).real) >= 0
            or not (len(con.inner) or any(s == "inner" for s, _, _ in con.balls))):
        return None
    Ii, Io = thin(len(con.inner), POINTS), thin(len(con.outer), POINTS)
    for _ in range(ROUNDS):
        rows = Constraints(con.inner[Ii], con.outer[Io], con.planes, con.balls)
        got = _solve(A, x_star, r, rows, min_ratio, keep_power)
        if got is None:
            return None
        P, t, mu = got
        Wi, Wo = _w(con.inner, P, x_star), _w(con.outer, P, x_star)
        if (np.max(Wi, initial=0.0) <= 1 + 1e-6
                and np.min(Wo, initial=np.inf) >= t ** keep_power * (1 - 1e-6)):
            break                                 # no left-out point violates its row
        Ii = np.union1d(Ii, np.argsort(-Wi)[:WORST])
        Io = np.union1d(Io, np.argsort(Wo)[:WORST])
    return _checked(A, P, x_star, samples, box, min_ratio, t, mu)


def _w(X: np.ndarray, P: np.ndarray, x_star: np.ndarray) -> np.ndarray:
    Z = X - x_star
    return np.einsum("ni,ij,nj->n", Z, P, Z)


def _solve(A: np.ndarray, x_star: np.ndarray, r: np.ndarray, con: Constraints,
           min_ratio: float, keep_power: float) -> tuple[np.ndarray, float, float] | None:
    """``(P, t*, mu)``: phase 1 (max ``t``) and phase 2 (max ``mu``, ``t >= t*^keep_power``) on
    ``con``; phase 1's ``P`` when phase 2 does not solve; ``None`` when phase 1 does not,
    or ``t* <= min_ratio``."""
    n = len(x_star)
    pr = _build(A, x_star, r, con)
    q = np.zeros(pr.N)
    q[pr.T] = -1.0
    x = pr.solve(q)                                            # phase 1: max t
    if x is None:
        return None
    t = float(x[pr.T])
    if not t > min_ratio:
        log.info("Lyapunov SDP: separation t* = %.4g", t)
        return None
    G = np.zeros((1, pr.N))
    G[0, pr.T] = -1.0
    t_min = t ** keep_power
    pr.nonneg(G, np.array([-t_min]))                          # t >= t*^keep_power
    q = np.zeros(pr.N)
    q[pr.MU] = -1.0
    x2 = pr.solve(q)                                           # phase 2: max mu
    if x2 is not None:
        x = x2
    Py = np.zeros((n, n))
    for v, (i, j) in zip(x[:pr.m], pr.idx):
        Py[i, j] = Py[j, i] = v
    return Py / np.outer(r, r), t, float(x[pr.MU])


def _checked(A: np.ndarray, P: np.ndarray, x_star: np.ndarray,
             samples: tuple[np.ndarray, np.ndarray], box: tuple[np.ndarray, np.ndarray],
             min_ratio: float, t: float, mu: float) -> tuple[np.ndarray, float] | None:
    """``(P, ratio)`` when ``P > 0``, ``A^T P + P A < 0`` (eigvalsh) and the ratio on the
    samples and face minima is above ``min_ratio``."""
    P = 0.5 * (P + P.T)
    try:
        p_min = float(np.min(np.linalg.eigvalsh(P)))
        lie_max = float(np.max(np.linalg.eigvalsh(A.T @ P + P @ A)))
        fm = face_points(P, x_star, *box)[1] if p_min > 0 else np.zeros(0)
    except np.linalg.LinAlgError:
        return None
    if not (p_min > 0 and lie_max < 0):
        log.info("Lyapunov SDP: min eig P %.3g, max eig(A^T P + P A) %.3g", p_min, lie_max)
        return None
    w_in = _w(samples[0], P, x_star)
    w_out = np.concatenate([_w(samples[1], P, x_star), fm])
    lo = float(np.max(w_in)) if len(w_in) else 1.0
    ratio = float(np.min(w_out) / lo) if len(w_out) else np.inf
    log.info("Lyapunov SDP: t* %.4g, mu %.3g, separation ratio %.4g on all samples", t, mu,
             ratio)
    return (P, ratio) if ratio > min_ratio else None
