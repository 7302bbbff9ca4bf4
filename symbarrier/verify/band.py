"""Points on a band ``{x : band(x) = 0}`` (the level set ``W(x) = l``) for counterexamples.

A box that meets the band has its centre projected onto ``band = 0`` by Newton steps along
the gradient, ``x <- x - band(x) grad / |grad|^2``.  The projected point counts as lying on
the band when ``|band(x)| <= tol`` after the steps and it is inside one of the query's search
boxes; it is then a candidate counterexample like any other point (its goal is re-evaluated
in floating point).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _band_and_gradient(comp) -> ca.Function:
    cached = getattr(comp, "_band_grad", None)
    if cached is None:
        q = comp.query
        cached = ca.Function("band_grad", [q.x], [q.band_sx, ca.gradient(q.band_sx, q.x)])
        comp._band_grad = cached
    return cached


def project_to_band(comp, X: np.ndarray, steps: int = 8, tol: float = 1e-10):
    """``(points, on_band)``: ``X`` moved onto the band where Newton converges."""
    f = _band_and_gradient(comp)
    P = np.array(X, float)
    for _ in range(steps):
        b, g = f(P.T)
        b = np.asarray(b).ravel()
        g = np.asarray(g).reshape(P.shape[1], -1).T
        norm2 = np.sum(g * g, axis=1)
        step = np.where(norm2 > 0, b / np.where(norm2 > 0, norm2, 1.0), 0.0)
        P = P - step[:, None] * g
    b = np.asarray(f(P.T)[0]).ravel()
    on = np.isfinite(b) & (np.abs(b) <= tol) & np.all(np.isfinite(P), axis=1)
    inside = np.zeros(len(P), bool)
    for lo, hi in comp.query.search:
        inside |= np.all((P >= lo) & (P <= hi), axis=1)
    return P, on & inside
