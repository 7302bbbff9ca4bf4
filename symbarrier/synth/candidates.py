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
   ``Q = I``; ``P`` must come out symmetric positive definite; tried first, when the level
   loop gives its ``X0`` and ``U``/face samples: the **separation SDP** of :mod:`.sdp`
   (Clarabel), a Lyapunov ``P`` for ``A`` that separates ``X0`` from ``U`` and the domain
   faces as well as a quadratic can, with a decrease margin (it replaced a cutting-plane
   cone LP and a diagonally-dominant LP, which did not converge or reached less in 8
   states; see that module for what each bought);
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
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..system.closed_loop import ClosedLoop
from ..template.basis import Template
from .faces import face_points
from .sdp import from_spec, lyapunov_sdp

log = logging.getLogger(__name__)

MIN_RATIO = 1.0         # the SDP must separate the samples by at least this ratio
ROOT_TOL = 1e-9         # accepted |f(x*)|, relative to 1 + the scale of f on the domain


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
    """The candidates of steps 1-4 (unscaled), the SDP's first when ``inner`` (points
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
        with np.errstate(all="ignore"):     # huge or tiny sets: inf/0 there give no candidate
            con = from_spec(loop.spec, x_star, inner, outer)
            got = lyapunov_sdp(A, x_star, r, con, (inner, outer), (D.lo, D.hi), MIN_RATIO)
        if got is not None:
            found.insert(0, ("Lyapunov SDP", got[0]))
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
