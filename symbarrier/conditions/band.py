"""Points on a band ``{x : band(x) = 0}`` (the level set ``W(x) = l``) for counterexamples.

A box that meets the band has its centre projected onto ``band = 0`` by Newton steps along
the gradient, ``x <- x - band(x) grad / |grad|^2`` (the minimum-norm Newton step).  The
projected point counts as lying on the band when ``|band(x)| <= tol (1 + |x|_inf) |grad|``
(:func:`~.query.near_band`, a distance in ``x``) after the steps and it is inside one of the
query's search boxes (:meth:`Query.in_search`); it is then a candidate counterexample like
any other point (its goal is re-evaluated in floating point, and the set test
:meth:`Query.in_sets` is applied by the caller).

:func:`sample_band` uses the same projection to draw many points of a level set at once
(random points of a box, projected), which the level-set synthesis loop uses as a cheap
falsifier and as a source of decrease rows.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .query import Query, near_band


def band_and_gradient(x: ca.SX, band_sx: ca.SX) -> ca.Function:
    """``x -> (band(x), grad band(x))`` as a named CasADi Function."""
    return ca.Function("band_grad", [x], [band_sx, ca.gradient(band_sx, x)], ["x"],
                       ["band", "grad"])


def newton_project(f: ca.Function, X: np.ndarray, steps: int = 8,
                   tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """``(points, converged)``: the rows of ``X`` moved by Newton steps towards ``band = 0``.

    ``f`` is ``x -> (band, grad band)`` (:func:`band_and_gradient`).  ``converged`` is
    :func:`~.query.near_band`: ``|band(P)| <= tol (1 + |P|_inf) |grad band(P)|``, finite.
    Points where the gradient vanishes do not move.
    """
    P = np.array(X, float, ndmin=2)
    if not len(P):
        return P, np.zeros(0, bool)
    n = P.shape[1]
    for _ in range(steps):
        b, g = f(P.T)
        b, g = np.asarray(b).ravel(), np.asarray(g).reshape(n, -1).T
        if near_band(b, g, P, tol).all():
            break
        with np.errstate(all="ignore"):     # b g / |g|^2 with g scaled by max |g_i|
            m = np.max(np.abs(g), axis=1)
            gs = g / np.where(m > 0, m, 1.0)[:, None]
            step = (b / np.where(m > 0, m, 1.0))[:, None] * gs / np.sum(gs * gs, axis=1)[:, None]
            ok = (m > 0) & np.all(np.isfinite(step), axis=1)
        P = P - np.where(ok[:, None], step, 0.0)
    b, g = f(P.T)
    return P, near_band(np.asarray(b).ravel(), np.asarray(g).reshape(n, -1).T, P, tol)


def project_to_band(query: Query, f: ca.Function, X: np.ndarray, steps: int = 8,
                    tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """``(points, on_band)``: ``X`` moved onto the band of ``query`` where Newton converges,
    and inside one of the query's search boxes.  ``f`` is :func:`band_and_gradient` of the
    query's ``x`` and ``band_sx`` (built once by the caller)."""
    P, on = newton_project(f, X, steps, tol)
    return P, on & query.in_search(P)


def sample_band(f: ca.Function, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator,
                count: int, steps: int = 12, tol: float = 1e-9) -> np.ndarray:
    """Up to ``count`` points of ``{band = 0}`` inside the box ``[lo, hi]``: uniform random
    points of the box, projected by :func:`newton_project`; those that converge inside the
    box are returned (fewer than ``count`` when the band meets little of the box)."""
    X = rng.uniform(lo, hi, size=(count, lo.size))
    P, on = newton_project(f, X, steps, tol)
    on &= np.all((P >= lo) & (P <= hi), axis=1)
    return P[on]
