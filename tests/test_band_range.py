"""Soundness of the band range test (symbarrier/verifiers/band_range.py): a box is pruned
only when the band ``W - l`` has one strict sign on all of it (dense samples, the corners
and the float minimiser never meet or cross 0), for convex quadratics of any conditioning
(the constant-Hessian path) and for non-quadratic bands (the general second-order path);
and the test does prune boxes that the naive interval of the band keeps."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.verifiers.band_range import BandRange

SETTINGS = dict(derandomize=True, deadline=None)


def _band(rng, x, n: int, kind: str, log_cond: int) -> ca.SX:
    """``W - l``: a convex quadratic of condition ``10^log_cond`` with a random centre
    (``kind = quadratic``), plus a quartic or a tanh term (``quartic``, ``tanh``)."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    P = Q @ np.diag(np.geomspace(1.0, 10.0 ** log_cond, n)) @ Q.T
    x0 = rng.normal(size=n) * 0.3
    d = x - ca.DM(x0)
    W = ca.mtimes([d.T, ca.DM(P), d])
    if kind == "quartic":
        W += ca.dot(ca.DM(rng.uniform(0, 1, n)), x ** 4) + 0.3 * x[0] * x[1] ** 3
    if kind == "tanh":
        W += ca.dot(ca.DM(rng.normal(size=n)), ca.tanh(ca.mtimes(ca.DM(rng.normal(size=(n, n))),
                                                                  x)))
    return W - float(rng.uniform(0.2, 3.0)) * 10.0 ** (log_cond / 2)


def _check(test: BandRange, f: ca.Function, grad: ca.Function, rng, lo: np.ndarray,
           hi: np.ndarray) -> np.ndarray:
    """``misses`` on the boxes, asserting that every pruned box has one sign of the band at
    its corners, at 3000 uniform points and at its float minimiser (projected gradient)."""
    miss = test.misses(lo, hi)
    k = np.flatnonzero(miss)
    if not len(k):
        return miss
    n = lo.shape[1]
    L, H = lo[k], hi[k]
    y = 0.5 * (L + H)
    for _ in range(150):             # projected gradient descent to each box's minimum
        g = np.asarray(grad(y.T)).reshape(n, -1).T
        y = np.clip(y - 1e-2 * g / (1e-300 + np.max(np.abs(g), axis=1, keepdims=True))
                    * (H - L), L, H)
    corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
    X = np.concatenate([rng.uniform(size=(3000, len(k), n)) * (H - L) + L,
                        np.where(corners[:, None, :] == 0, L, H), y[None]])   # (S, K, n)
    vals = np.asarray(f(X.reshape(-1, n).T)).reshape(len(X), len(k))
    one_sign = np.all(vals > 0, axis=0) | np.all(vals < 0, axis=0)
    assert one_sign.all(), (L[~one_sign][0], H[~one_sign][0])
    return miss


@settings(max_examples=25, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 6),
       kind=st.sampled_from(["quadratic", "quartic", "tanh"]), log_cond=st.sampled_from([0, 2, 4]),
       log_width=st.sampled_from([-3, -1, 0]))
def test_a_pruned_box_never_meets_the_band(seed, n, kind, log_cond, log_width):
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", n)
    band = _band(rng, x, n, kind, log_cond)
    top = 2.0 * np.ones(n)
    test = BandRange(Query("q", x, band, ((-top, top),), band_sx=band))
    assert (test.convex is not None) == (kind == "quadratic")
    f, grad = ca.Function("b", [x], [band]), ca.Function("g", [x], [ca.gradient(band, x)])
    c = rng.uniform(-1.5, 1.5, (40, n))
    w = 10.0 ** log_width * rng.uniform(0.05, 0.5, (40, n))
    _check(test, f, grad, rng, np.clip(c - w, -top, top), np.clip(c + w, -top, top))


def ill_conditioned_ellipsoid():
    """``(rng, x, band, top, P)``: ``x^T P x - 1`` in 4 states, ``P``'s eigenvalues 1 to 300
    in a random basis, on the box ``[-top, top]`` (shared with test_band_range_arb.py)."""
    rng = np.random.default_rng(3)
    x = ca.SX.sym("x", 4)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    P = Q @ np.diag([1.0, 4.0, 30.0, 300.0]) @ Q.T
    return rng, x, ca.mtimes([x.T, ca.DM(P), x]) - 1.0, np.ones(4), P


def test_it_prunes_boxes_the_naive_interval_keeps():
    """An ill-conditioned ellipsoid in 4 states: of the boxes of a 6^4 grid that the naive
    interval of ``W - l`` keeps, many miss the ellipsoid's surface; the test finds them
    (and never prunes a box that holds a sampled band point)."""
    rng, x, band, top, P = ill_conditioned_ellipsoid()
    n = 4
    q = Query("q", x, band, ((-top, top),), band_sx=band)
    test = BandRange(q)
    assert test.convex is not None
    edges = np.linspace(-1, 1, 7)
    grid = np.array(np.meshgrid(*[np.arange(6)] * n, indexing="ij")).reshape(n, -1).T
    lo, hi = edges[grid], edges[grid + 1]
    from symbarrier.graph.program import compile_function
    (nlo, nhi), = compile_function(q.band()).interval([lo.T], [hi.T])
    naive = (nlo[0] <= 0) & (nhi[0] >= 0)
    f, grad = ca.Function("b", [x], [band]), ca.Function("g", [x], [ca.gradient(band, x)])
    miss = _check(test, f, grad, rng, lo[naive], hi[naive])
    assert naive.sum() > 300 and miss.sum() > 0.2 * naive.sum()
    # a box around a point of the band is never pruned
    d = rng.normal(size=(50, n))
    pts = d / np.sqrt(np.einsum("bi,ij,bj->b", d, P, d))[:, None]
    assert not test.misses(pts - 1e-3, pts + 1e-3).any()


def test_no_constant_hessian_shortcut_through_a_kink():
    """``|x_0| + x^T x - l`` has a structurally constant Hessian but a kink: the convex
    shortcut is refused (the general path then skips boxes where the kink may lie)."""
    x = ca.SX.sym("x", 3)
    band = ca.fabs(x[0]) + ca.sumsqr(x) - 0.5
    test = BandRange(Query("q", x, band, ((-np.ones(3), np.ones(3)),), band_sx=band))
    assert test.convex is None
    lo, hi = np.array([[-0.2, 0.6, 0.6]]), np.array([[0.2, 0.9, 0.9]])
    assert not test.misses(lo, hi)[0]       # kink at x_0 = 0 inside: not decided


def test_a_singular_band_hessian_at_a_large_scale_does_not_raise():
    """Review finding: a rank-1 band Hessian at scale 1e5 made ``_newton`` take ``Hc`` as
    negative definite (its top eigenvalue a tiny negative number) and ``np.linalg.solve``
    raise "Singular matrix" in the float range test (verify's prune and the re-check's
    triage); now such a box keeps its centre as the expansion point."""
    P = np.array([[0.03318595479694595, -0.10755818634997102, -0.14323366835442677],
                  [-0.10755818634997102, 0.34860420686042, 0.4642311389477685],
                  [-0.14323366835442677, 0.4642311389477685, 0.618209838342634]])
    x0 = np.array([38335.15032669699, -41816.84732995069, -57673.409627628345])
    S = 1e5
    lo = np.array([106461.87924821503, -138344.10973840568, -156515.5130071002])
    hi = np.array([106465.31547476098, -138341.21341154422, -156514.79094791523])
    x = ca.SX.sym("x", 3)
    d = (x - ca.DM(x0)) / S
    q = Query("q", x, x[0], ((x0 - 3 * S, x0 + 3 * S),),
              band_sx=ca.mtimes([d.T, ca.DM(P), d]) - 1.0)
    miss, y = BandRange.of(q, 3).misses_at(lo[None], hi[None])
    assert miss.shape == (1,) and np.all((lo <= y[0]) & (y[0] <= hi))
