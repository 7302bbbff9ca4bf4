"""Soundness of the arb band range test (symbarrier/verifiers/band_range_arb.py), the
re-check's twin of the verifier's band region test: a box is removed only when the band
``b = W - l`` has one strict sign on all of it, the sign claimed (dense samples, the corners
and a projected-gradient minimiser or maximiser never meet or cross 0), for convex and
indefinite quadratics (the constant-Hessian path) and non-quadratic bands (the per-box
path), at huge and tiny scales, on zero-width and non-finite boxes, with any float hint;
a band with a kink is never pruned by the second-order form where the kink may lie; and the
re-check uses it (fewer boxes, same verdicts, a lying float prediction proves nothing)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.verifiers import band_range as br
from symbarrier.verifiers import recheck_search
from symbarrier.verifiers.band_range import BandRange
from symbarrier.verifiers.band_range_arb import BandRangeArb
from symbarrier.verifiers.recheck import recheck_query

from .test_band_range import ill_conditioned_ellipsoid
from .test_second_order import _band_problem

SETTINGS = dict(derandomize=True, deadline=None)


def _band(rng, x, n: int, kind: str) -> ca.SX:
    """``W - l``: a convex quadratic (``convex``), an indefinite one (``indefinite``), a
    convex one plus a quartic or a tanh term (``quartic``, ``tanh``)."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    eig = np.geomspace(1.0, 100.0, n)
    if kind == "indefinite":
        eig = eig * np.where(np.arange(n) % 2, -1.0, 1.0)
    d = x - ca.DM(rng.normal(size=n) * 0.3)
    W = ca.mtimes([d.T, ca.DM(Q @ np.diag(eig) @ Q.T), d])
    if kind == "quartic":
        W += ca.dot(ca.DM(rng.uniform(0, 1, n)), x ** 4) + 0.3 * x[0] * x[1] ** 3
    if kind == "tanh":
        W += ca.dot(ca.DM(rng.normal(size=n)), ca.tanh(ca.mtimes(ca.DM(rng.normal(size=(n, n))),
                                                                  x)))
    return W - float(rng.uniform(0.2, 3.0)) * 10.0


def _samples(f, grad, rng, lo, hi, count=2000) -> np.ndarray:
    """``(S, K)``: ``b`` on the boxes ``[lo, hi]`` ``(K, n)`` at ``count`` uniform points,
    the corners and a projected-gradient minimiser and maximiser of each."""
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    K, n = lo.shape
    corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
    X = [rng.uniform(size=(count, K, n)) * (hi - lo) + lo,
         np.where(corners[:, None, :] == 0, lo, hi)]
    for sign in (1.0, -1.0):
        y = 0.5 * (lo + hi)
        for _ in range(100):
            g = np.asarray(grad(y.T)).reshape(n, -1).T
            step = g / (1e-300 + np.max(np.abs(g), axis=1, keepdims=True))
            y = np.clip(y - sign * 1e-2 * step * (hi - lo), lo, hi)
        X.append(y[None])
    X = np.concatenate(X)
    return np.asarray(f(X.reshape(-1, n).T)).reshape(len(X), K)


def _assert_sound(arb_test: BandRangeArb, f, grad, rng, lo, hi, ys=None) -> np.ndarray:
    """``arb_test.misses`` on the boxes ``(K, n)`` (hints ``ys``); where it claims a miss,
    every sample has the strict sign of ``b`` at the centre."""
    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    ys = [None] * len(lo) if ys is None else ys
    miss = np.array([arb_test.misses(a, b, y) for a, b, y in zip(lo, hi, ys)], bool)
    k = np.flatnonzero(miss)
    if len(k):
        vals = _samples(f, grad, rng, lo[k], hi[k])
        sign = np.sign(np.asarray(f((0.5 * (lo[k] + hi[k])).T)).reshape(-1))
        ok = (sign != 0) & np.all(sign * vals > 0, axis=0)
        assert ok.all(), (lo[k][~ok][0], hi[k][~ok][0])
    return miss


def _query(x, band, top) -> Query:
    return Query("q", x, band, ((-top, top),), band_sx=band)


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 5),
       kind=st.sampled_from(["convex", "indefinite", "quartic", "tanh"]),
       log_width=st.sampled_from([-3, -1, 0]))
def test_a_removed_box_never_meets_the_band(seed, n, kind, log_width):
    """Random boxes of random bands: every box the arb test removes has one strict sign (the
    one of ``b(c)``) at 2000 samples, its corners and its extremes; the float hint is the
    float test's, and a random hint is only a worse expansion point."""
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", n)
    band = _band(rng, x, n, kind)
    top = 2.0 * np.ones(n)
    test = BandRange(_query(x, band, top))
    arb_test = BandRangeArb(test, _query(x, band, top))
    assert (arb_test.constant is not None) == (kind in ("convex", "indefinite"))
    f, grad = ca.Function("b", [x], [band]), ca.Function("g", [x], [ca.gradient(band, x)])
    c = rng.uniform(-1.5, 1.5, (12, n))
    w = 10.0 ** log_width * rng.uniform(0.05, 0.5, (12, n))
    lo, hi = np.clip(c - w, -top, top), np.clip(c + w, -top, top)
    float_miss, y = test.misses_at(lo, hi)
    arb_miss = _assert_sound(arb_test, f, grad, rng, lo, hi, y)
    _assert_sound(arb_test, f, grad, rng, lo, hi, rng.uniform(-1e3, 1e3, (12, n)))
    _assert_sound(arb_test, f, grad, rng, lo, hi, np.full((12, n), np.nan))
    # arb is never stronger than the float test it follows by more than rounding
    assert arb_miss.sum() <= float_miss.sum() + 1


def test_it_removes_what_the_float_test_prunes():
    """The ill-conditioned ellipsoid of test_band_range.py on a 6^4 grid: of the boxes the
    float band range test prunes, arb removes (soundly) nearly all."""
    rng, x, band, top, P = ill_conditioned_ellipsoid()
    n = 4
    test = BandRange(_query(x, band, top))
    arb_test = BandRangeArb(test, _query(x, band, top))
    assert arb_test.constant is not None
    edges = np.linspace(-1, 1, 7)
    grid = np.array(np.meshgrid(*[np.arange(6)] * n, indexing="ij")).reshape(n, -1).T
    lo, hi = edges[grid], edges[grid + 1]
    miss, y = test.misses_at(lo, hi)
    f, grad = ca.Function("b", [x], [band]), ca.Function("g", [x], [ca.gradient(band, x)])
    k = np.flatnonzero(miss)
    assert len(k) > 300
    got = _assert_sound(arb_test, f, grad, rng, lo[k], hi[k], y[k]).sum()
    assert got >= 0.98 * len(k), (got, len(k))
    # a box around a point of the band is never removed
    d = rng.normal(size=(30, n))
    pts = d / np.sqrt(np.einsum("bi,ij,bj->b", d, P, d))[:, None]
    assert not any(arb_test.misses(p - 1e-6, p + 1e-6) for p in pts)


@settings(max_examples=24, **SETTINGS)
@given(log_s=st.sampled_from([-150, -60, 0, 60, 150]),
       log_t=st.sampled_from([-150, -60, 0, 60, 150]), seed=st.integers(0, 10**6))
def test_huge_and_tiny_scales(log_s, log_t, seed):
    """``b(t z) = s (z^T P z - 1)`` with ``s, t`` from 1e-150 to 1e150: a removed box has one
    sign (sampled in ``z``), and the boxes of the unit problem that are far from the band
    (distance over 10 % of the box) are still removed where the float hints stay finite."""
    rng = np.random.default_rng(seed)
    n = 3
    s, t = 10.0 ** log_s, 10.0 ** log_t
    x = ca.SX.sym("x", n)
    P = np.diag([1.0, 3.0, 10.0])
    band = s * (ca.mtimes([(x / t).T, ca.DM(P), x / t]) - 1.0)
    top = 2.0 * t * np.ones(n)
    arb_test = BandRangeArb(BandRange(_query(x, band, top)), _query(x, band, top))
    z = ca.SX.sym("z", n)
    unit = ca.mtimes([z.T, ca.DM(P), z]) - 1.0
    f, grad = ca.Function("b", [z], [unit]), ca.Function("g", [z], [ca.gradient(unit, z)])
    removed = 0
    for _ in range(10):
        c = rng.uniform(-1.5, 1.5, n)
        w = rng.uniform(0.01, 0.1, n)
        lo, hi = np.clip(c - w, -2, 2), np.clip(c + w, -2, 2)
        vals = _samples(f, grad, rng, lo, hi, 500)[:, 0]
        if arb_test.misses(lo * t, hi * t):
            assert np.all(vals > 0) or np.all(vals < 0)
            removed += 1
        elif abs(log_s) < 100 and abs(log_t) < 100:
            assert not (vals.min() > 0.1 * vals.max() > 0 or vals.max() < 0.1 * vals.min() < 0)
    assert removed > 0 or abs(log_s) >= 100 or abs(log_t) >= 100


def test_degenerate_and_non_finite_boxes():
    """Zero-width boxes: a point off the band is removed, a point on it (exactly, in
    doubles) is not; boxes with infinite or NaN ends, and bands that are NaN on the box
    (``log`` of a negative number), are never removed."""
    n = 3
    x = ca.SX.sym("x", n)
    band = ca.sumsqr(x) - 1.0
    top = 2.0 * np.ones(n)
    arb_test = BandRangeArb(BandRange(_query(x, band, top)), _query(x, band, top))
    p = np.array([1.0, 0.0, 0.0])
    assert not arb_test.misses(p, p)
    assert arb_test.misses(0.5 * p, 0.5 * p) and arb_test.misses(1.5 * p, 1.5 * p)
    # zero width in one coordinate, off the band
    assert arb_test.misses(np.array([0.0, 0.1, 0.1]), np.array([0.0, 0.2, 0.2]))
    assert not arb_test.misses(np.array([0.0, 0.0, 0.9]), np.array([0.0, 0.0, 1.1]))
    for bad in (np.inf, -np.inf, np.nan):
        lo, hi = np.array([1.5, 1.5, 1.5]), np.array([1.6, 1.6, bad])
        assert not arb_test.misses(lo, hi)
        assert not arb_test.misses(np.minimum(lo, hi), np.maximum(lo, hi))
    logband = ca.log(x[0]) + ca.sumsqr(x) - 10.0
    q = _query(x, logband, top)
    arb_log = BandRangeArb(BandRange(q), q)
    assert not arb_log.misses(np.array([-1.0, 0.1, 0.1]), np.array([-0.5, 0.2, 0.2]))
    assert arb_log.misses(np.array([0.5, 0.1, 0.1]), np.array([0.6, 0.2, 0.2]))


@pytest.mark.parametrize("kink", ["fabs", "floor"])
def test_a_kink_is_never_crossed_by_the_second_order_form(kink):
    """``1 - |x_0|`` and ``floor(x_0) - 0.5`` (plus ``x_1^2, x_2^2``) have a structurally
    constant Hessian; on a box where the kink or jump lies and ``b`` changes sign, the
    expansion point ``y`` on the positive side would make the (convex) lower bound
    positive: the kink tests refuse the shortcut on the hull and on the box, so the box is
    not removed, with any hint.  Away from the kink the per-box path still removes boxes."""
    x = ca.SX.sym("x", 3)
    rest = 0.01 * (x[1] ** 2 + x[2] ** 2)
    band = (1.0 - ca.fabs(x[0]) if kink == "fabs" else ca.floor(x[0]) - 0.5) + rest
    top = 3.0 * np.ones(3)
    q = _query(x, band, top)
    arb_test = BandRangeArb(BandRange(q), q)
    assert arb_test.t.constant and arb_test.constant is None     # the hull holds the kink
    lo, hi = (np.array([-2.0, 0.0, 0.0]), np.array([0.5, 0.1, 0.1])) if kink == "fabs" else \
        (np.array([0.5, 0.0, 0.0]), np.array([1.5, 0.1, 0.1]))
    for y in (hi, 0.5 * (lo + hi), np.array([hi[0], 0.0, 0.0]), np.array([1.2, 0.05, 0.05])):
        assert not arb_test.misses(lo, hi, np.clip(y, lo, hi))
    # the same band on a hull without the kink: the constant path, and the box is removed
    q2 = Query("q", x, band, ((np.array([0.1, -1, -1]), np.array([0.9, 1, 1])),), band_sx=band)
    arb2 = BandRangeArb(BandRange(q2), q2)
    box = (np.array([0.2, 0.0, 0.0]), np.array([0.4, 0.1, 0.1]))
    assert arb2.constant is not None and arb2.misses(*box) and arb_test.misses(*box)


def _ellipsoid_query(rng, n=4):
    """A Lie-like query on the band ``x^T P x = 1`` (``P >= I``: inside the unit ball) whose
    goal ``tanh(3 (|x|^2 - 1.3)) + ...`` is negative on the band and positive in the box's
    corners (the region test must remove those boxes; no band multiplier proves them)."""
    x = ca.SX.sym("x", n)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    P = Q @ np.diag(np.geomspace(1.0, 30.0, n)) @ Q.T
    band = ca.mtimes([x.T, ca.DM(P), x]) - 1.0
    goal = ca.tanh(3 * (ca.sumsqr(x) - 1.3)) + 0.01 * ca.sin(x[0] * x[1]) + 0.01
    top = np.ones(n) * 1.2
    return Query("lie", x, goal, ((-top, top),), band_sx=band)


def test_the_recheck_removes_boxes_with_it(monkeypatch):
    """End to end on a 4-state band query: proved with and without the arb range test,
    with fewer boxes with it (measured: 647 against 3823)."""
    q = _ellipsoid_query(np.random.default_rng(5))
    with_test = recheck_query(q, max_boxes=20000)
    monkeypatch.setattr(recheck_search.Rigorous, "band_range", lambda self: None)
    without = recheck_query(q, max_boxes=20000)
    assert with_test.ok and without.ok
    assert 2 * with_test.boxes < without.boxes, (with_test.boxes, without.boxes)


@pytest.mark.parametrize("seed", [3, 8])
def test_a_lying_float_band_test_proves_nothing(seed, monkeypatch):
    """The float band range test claims every box misses the band, with random hints: the
    3-state band query with a real violation (test_second_order.py) is still not proved."""
    rng = np.random.default_rng(seed)
    x, band, goal, p, _ = _band_problem(rng, 3)
    q = Query("lie", x, goal, ((-2.0 * np.ones(3), 2.0 * np.ones(3)),), band_sx=band)

    def lying(self, lo, hi):
        return np.ones(len(lo), bool), rng.uniform(-3, 3, lo.shape)
    monkeypatch.setattr(br.BandRange, "misses_at", lying)
    r = recheck_query(q, max_boxes=400)
    assert not r.ok
    if r.outcome == "counterexample":
        assert r.value is not None and not r.value < 0


def test_a_derivative_program_that_folded_to_zero_is_refused():
    """``1e-150 ((x / 1e150)^T P (x / 1e150) - 1)``: CasADi folds the Hessian's constant
    ``2e-450`` to 0, so the upper bound at the centre of ``[-0.9, 0.9]^3 * 1e150`` would be
    ``b(0) < 0`` although ``b > 0`` at its corners; the consistency check of the derivative
    programs refuses the test for the query (and accepts the same band at unit scale)."""
    x = ca.SX.sym("x", 3)
    P = np.diag([1.0, 3.0, 10.0])
    for s, t, ok in ((1e-150, 1e150, False), (1.0, 1.0, True)):
        band = s * (ca.mtimes([(x / t).T, ca.DM(P), x / t]) - 1.0)
        q = _query(x, band, 2 * t * np.ones(3))
        arb_test = BandRangeArb(BandRange(q), q)
        assert arb_test.ok == ok
        assert not arb_test.misses(-0.9 * t * np.ones(3), 0.9 * t * np.ones(3))
        assert arb_test.misses(np.full(3, 0.01 * t), np.full(3, 0.02 * t)) == ok
    assert float(ca.hessian(1e-150 * (x[0] / 1e150) ** 2, x)[0][0, 0]) == 0.0


@pytest.mark.slow
def test_the_cartpole_certificate_rechecks_close_to_the_verify_cover(tmp_path):
    """The cart-pole's certificate (seed 0) is re-proved, and its Lie query takes at most
    10 % more boxes than verify's own cover (measured: 12 315 against 12 091; 16 725 before
    the arb band range test).  About 20 s."""
    import json

    import symbarrier
    from symbarrier.api import model_spec
    from symbarrier.certificate import Certificate
    from symbarrier.verifiers.recheck import recheck_certificate

    from .conftest import MODELS
    model = MODELS / "benchmarks/cartpole_tanh.yaml"
    path = tmp_path / "cp.json"
    assert symbarrier.verify(model, certificate=path).safe
    verify_boxes = json.loads(path.read_text())["conditions"]["lie"]["boxes"]
    report = recheck_certificate(model_spec(model), Certificate.load(path))
    assert report.ok
    lie = [r for r in report.results if r.query == "lie"][0]
    assert lie.boxes <= 1.1 * verify_boxes, (lie.boxes, verify_boxes)


def test_folded_derivative_constants_do_not_remove_a_crossed_box():
    """Review finding: CasADi folds the Hessian of ``(0.7 x0)^2`` into the double 0.98, 4.4e-18
    below ``2 * 0.7^2``; with ``l`` one ulp above half of it and a zero-width ``x1 = t``, the
    band crosses the box ``x0 in [-1, 1]`` by 1.1e-18 (exact rationals), which the arb test
    removed before the :data:`~band_range_arb.FOLD` slack."""
    from fractions import Fraction as Fr

    from symbarrier.verifiers import band_range_arb
    u = ca.SX.sym("u")
    folded = Fr(float(ca.Function("h", [u], [ca.hessian((u * 0.7) ** 2, u)[0]])(0.0))) / 2
    exact = Fr(0.7) ** 2
    assert folded < exact
    level = float(np.nextafter(float(folded), 1.0))
    t2 = (Fr(level) - exact + Fr(level) - folded) / 2      # t^2 between the two
    t = float(np.sqrt(float(t2)))
    assert Fr(level) - exact < Fr(t) ** 2 < Fr(level) - folded
    assert exact + Fr(t) ** 2 - Fr(level) > 0             # b(1, t, 0) > 0 > b(0, t, 0)
    x = ca.SX.sym("x", 3)
    band = (x[0] * 0.7) ** 2 + x[1] ** 2 + x[2] ** 2 - level
    q = _query(x, band, np.ones(3))
    arb_test = BandRangeArb(BandRange.of(q, 3), q)
    lo, hi = np.array([-1.0, t, 0.0]), np.array([1.0, t, 0.0])
    assert arb_test.constant is not None and arb_test._inside_hull(lo, hi)
    assert band_range_arb.FOLD > 0
    assert not arb_test.misses(lo, hi)
    # and the slack costs nothing where the band is clearly missed
    assert arb_test.misses(np.array([0.0, 0.9, 0.9]), np.array([0.1, 1.0, 1.0]))
