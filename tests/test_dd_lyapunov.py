"""The cut-free DD Lyapunov LP candidate (synth/dd_lyapunov.py): what it returns is a
Lyapunov P that separates the samples, checked independently of the module's own checks."""

from __future__ import annotations

import numpy as np

from symbarrier.synth.dd_lyapunov import dd_lyapunov


def _chain(coeffs):
    n = len(coeffs)
    A = np.zeros((n, n))
    A[np.arange(n - 1), np.arange(1, n)] = 1.0
    A[-1] = -np.asarray(coeffs, float)
    return A


def _ball(rng, c, r, count):
    v = rng.normal(size=(count, len(c)))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return np.asarray(c, float) + r * rng.uniform(0, 1, (count, 1)) ** (1 / len(c)) * v


def test_dd_candidate_is_a_separating_lyapunov_matrix():
    rng = np.random.default_rng(0)
    A = _chain([6, 11, 6])                       # eigenvalues -1, -2, -3
    inner = _ball(rng, [0.5, 0.5, 0.5], 0.2, 400)
    outer = _ball(rng, [-3, -3, -3], 0.3, 400)
    lo, hi = np.full(3, -20.0), np.full(3, 20.0)
    got = dd_lyapunov(A, np.zeros(3), hi, inner, outer, (lo, hi), 1.0)
    assert got is not None
    P, ratio = got
    assert np.allclose(P, P.T)
    assert np.min(np.linalg.eigvalsh(P)) > 0
    assert np.max(np.linalg.eigvalsh(A.T @ P + P @ A)) < 0
    w = lambda X: np.einsum("ni,ij,nj->n", X, P, X)    # noqa: E731
    assert ratio > 1.0
    assert np.min(w(outer)) / np.max(w(inner)) >= ratio * (1 - 1e-9)   # faces may lower it
    inv = np.diag(np.linalg.inv(P))                     # face minima (b^2 / (P^-1)_ii) too
    assert np.min(hi ** 2 / inv) / np.max(w(inner)) >= ratio * (1 - 1e-9)


def test_dd_candidate_none_without_separation_or_stability():
    rng = np.random.default_rng(1)
    A = _chain([6, 11, 6])
    inner = _ball(rng, [0, 0, 0], 2.0, 300)
    outer = _ball(rng, [0, 0, 0], 0.5, 300)      # inside the inner samples: no level set
    box = (np.full(3, -20.0), np.full(3, 20.0))
    assert dd_lyapunov(A, np.zeros(3), np.full(3, 20.0), inner, outer, box, 1.0) is None
    unstable = _chain([-1, 11, 6])               # a positive real eigenvalue
    far = _ball(rng, [-3, -3, -3], 0.3, 300)
    assert dd_lyapunov(unstable, np.zeros(3), np.full(3, 20.0), outer, far, box, 1.0) is None
