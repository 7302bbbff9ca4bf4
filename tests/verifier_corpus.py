"""One corpus of small queries with known verdicts, run on every verifier.

Each case is ``(name, build, expected)`` where ``build()`` returns a Query and ``expected``
is ``"proved"`` or ``"counterexample"``.  Verifiers may answer ``unknown``/``timeout``/
``delta-sat`` on hard cases, but must never disagree on proved vs counterexample.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symbarrier.conditions.barrier import initial_query, lie_query, unsafe_query
from symbarrier.conditions.query import Query
from symbarrier.system.sets import Ball, Box

X = ca.SX.sym("x", 2)
DOM = Box(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
X0 = Box(np.array([-0.5, -0.5]), np.array([0.5, 0.5]))
U = Ball(np.array([1.6, 1.6]), 0.3)
W = X[0] ** 2 + X[1] ** 2


def _lie(A, w=W, gamma=1e-6):
    f = ca.mtimes(ca.DM(A), X)
    lie = ca.dot(ca.gradient(w, X), f)
    return lie_query(X, lie, gamma, DOM, X0, U)


def stable_linear():
    return _lie([[-1.0, 1.0], [-1.0, -1.0]])


def unstable_linear():
    return _lie([[0.2, 1.0], [-1.0, 0.2]])


def tanh_feedback():
    """x1' = x2, x2' = -tanh(x1 + 2 x2) with a matching W (decrease proved numerically)."""
    f = ca.vertcat(X[1], -ca.tanh(X[0] + 2 * X[1]))
    w = 0.3 * X[0] ** 2 + 0.7 * X[0] * X[1] + X[1] ** 2   # grid max of the Lie: -0.028
    return lie_query(X, ca.dot(ca.gradient(w, X), f), 1e-6, DOM, X0, U)


def tiny_corner():
    """goal < 0 everywhere except a corner triangle of legs 5e-4 at (2, 2)."""
    g = 1e-3 * (X[0] + X[1] - 3.9995)
    return Query("corner", X, g, ((DOM.lo, DOM.hi),))


def level_ok():
    return initial_query(X, W, 0.6, DOM, X0)


def level_too_low():
    return initial_query(X, W, 0.45, DOM, X0)       # corner (0.5, 0.5) has W = 0.5


def unsafe_ok():
    return unsafe_query(X, W, 2.0, DOM, U)[0]


def unsafe_broken():
    return unsafe_query(X, W, 4.5, DOM, U)[0]       # the ball U reaches W = 3.2 < 4.5


CORPUS = [
    ("stable_linear", stable_linear, "proved"),
    ("unstable_linear", unstable_linear, "counterexample"),
    ("tanh_feedback", tanh_feedback, "proved"),
    ("tiny_corner", tiny_corner, "counterexample"),
    ("level_ok", level_ok, "proved"),
    ("level_too_low", level_too_low, "counterexample"),
    ("unsafe_ok", unsafe_ok, "proved"),
    ("unsafe_broken", unsafe_broken, "counterexample"),
]


def violations(query: Query, points: int = 100_000, seed: int = 0) -> np.ndarray:
    """Points of the region (dense random sampling) where ``goal >= 0``."""
    rng = np.random.default_rng(seed)
    P = np.concatenate([rng.uniform(lo, hi, size=(points // len(query.search) + 1, lo.size))
                        for lo, hi in query.search])
    ok = np.ones(len(P), bool)
    for s in query.include:
        ok &= s.contains(P)
    for s in query.exclude:
        ok &= ~s.contains(P)
    P = P[ok]
    g = np.asarray(query.goal()(P.T)).ravel()
    return P[~(g < 0)]
