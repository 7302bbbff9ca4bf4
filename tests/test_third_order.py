"""Soundness of the third-order remainder bound (symbarrier/verifiers/third_order.py and its
arb twin): ``R3 >= G'''(xi)[d, d, d] / 6`` for sampled ``xi`` in the box and ``d`` in
``box - c``, with the reference computed by CasADi's exact AD (in floats) of the closed-loop
goal with the network expanded, on random tanh networks and the quadrotor's Lie query."""

from __future__ import annotations

import itertools
from pathlib import Path

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.verifiers import third_order as to
from symbarrier.verifiers.third_order import ThirdOrder

from .test_second_order_network import _problem

SETTINGS = dict(derandomize=True, deadline=None)
ROOT = Path(__file__).resolve().parents[1]


def third_along(goal: ca.SX, cons: list[ca.SX], x: ca.SX) -> ca.Function:
    """``(xi, d, tau) -> (goal - sum_j tau_j c_j)'''(xi)[d, d, d] / 6`` by CasADi AD in ``t``
    of ``x = xi + t d`` at ``t = 0``."""
    n = int(x.numel())
    xi, d, t = ca.SX.sym("xi", n), ca.SX.sym("d", n), ca.SX.sym("t")
    tau = ca.SX.sym("tau", max(len(cons), 1))
    G = goal - sum((tau[j] * c for j, c in enumerate(cons)), ca.SX(0))
    g = ca.substitute(G, x, xi + t * d)
    g3 = ca.jacobian(ca.jacobian(ca.jacobian(g, t), t), t)
    return ca.Function("g3", [xi, d, tau], [ca.substitute(g3, t, 0) / 6])


def samples(rng, lo, hi, c, count):
    """``(xi, d)`` pairs: ``xi`` uniform in the box and at its vertices, ``d`` at the
    vertices of ``box - c`` (where a cubic form of one sign pattern peaks) and uniform."""
    n = len(lo)
    V = np.array(list(itertools.product([0.0, 1.0], repeat=n)))
    xi = np.concatenate([lo + (hi - lo) * rng.uniform(size=(count, n)), lo + (hi - lo) * V])
    dv = lo - c + (hi - lo) * V
    d = np.concatenate([dv[rng.integers(len(dv), size=len(xi))],
                        lo - c + (hi - lo) * rng.uniform(size=(len(xi), n))])
    return np.concatenate([xi, xi]), d


#: layer activations of the random networks: a linear hidden layer exercises the pass-through
ACTS = (("tansig", "tanh", "purelin"), ("purelin", "tanh", "tanh"))


def _query(rng, n, scale, m, band, acts=ACTS[0]):
    x, u, factor, goal_xu, _, net, y = _problem(rng, n, list(acts), scale, m)
    a = rng.normal(size=3)       # plant terms nonlinear in x and coupled with u
    goal_xu = (goal_xu + a[0] * u[0] * ca.sin(x[0]) * x[1] + a[1] * ca.cos(x[1] * u[-1])
               + a[2] * x[2] ** 3 * u[0])
    goal = ca.substitute(goal_xu, u, net.sx(y))
    band_sx = {"none": None, "quadratic": ca.sumsqr(x) - 1.0,
               "quartic": x[0] ** 4 + ca.sin(x[1]) * x[2] - 0.5}[band]
    q = Query("q", x, goal, ((-np.ones(n), np.ones(n)),), band_sx=band_sx,
              factor=factor, u=u, goal_xu_sx=goal_xu)
    return q, x, goal, ([] if band_sx is None else [band_sx])


@settings(max_examples=40, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-4, -2, -1, 0]), m=st.sampled_from([1, 2]),
       band=st.sampled_from(["none", "quadratic", "quartic"]), acts=st.sampled_from(ACTS))
def test_remainder_is_above_the_sampled_third_derivative(seed, scale, log_width, m, band,
                                                         acts):
    rng = np.random.default_rng(seed)
    n = 3
    q, x, goal, cons = _query(rng, n, scale, m, band, acts)
    test = ThirdOrder.of(q)
    assert test.kinds == (() if band == "none" else ("eq",))
    assert test.active == ([0] if band == "quartic" else [])   # a quadratic band is skipped
    B = 4
    cen = rng.uniform(-1, 1, (B, n))
    w = 10.0 ** log_width * rng.uniform(0.2, 1, (B, n))
    lo, hi = cen - w, cen + w
    c = np.where(rng.uniform(size=(B, 1)) < 0.5, cen, lo + (hi - lo) * rng.uniform(size=(B, n)))
    tau = rng.normal(0, 2, (B, len(test.kinds)))
    r3 = test.remainder(lo, hi, c, tau)
    assert np.all(np.isfinite(r3)) and np.all(r3 >= 0)
    f = third_along(goal, cons, x)
    for b in range(B):
        xi, d = samples(rng, lo[b], hi[b], c[b], 60)
        t = np.resize(tau[b], max(len(cons), 1))
        ref = np.asarray(f(xi.T, d.T, t)).ravel()
        assert ref.max() <= r3[b], (ref.max(), r3[b])


@settings(max_examples=60, **SETTINGS)
@given(lo=st.floats(-20, 20), width=st.floats(0, 20))
def test_tanh_taylor_factors_contain_the_true_ranges(lo, width):
    """``tanh^(k)(z) / k!`` for ``k = 1, 2, 3`` on a dense grid of ``[lo, lo + width]`` lie in
    :func:`tanh_taylor` of the interval ``tanh([lo, lo + width])``."""
    z = np.linspace(lo, lo + width, 4001)
    t = np.tanh(z)
    true = (1 - t * t, t ** 3 - t, (-6 * t ** 4 + 8 * t * t - 2) / 6)
    got = to.tanh_taylor((np.array([np.tanh(lo)]), np.array([np.tanh(lo + width)])))
    for (a, b), v in zip(got, true):
        assert a[0] <= v.min() + 1e-15 and v.max() - 1e-15 <= b[0]


def test_tanh_taylor_turning_values_are_outward():
    """The extreme values used at the turning points bound the exact ones (mpmath)."""
    import mpmath
    mpmath.mp.dps = 40
    s2 = 2 / (3 * mpmath.sqrt(3))
    assert mpmath.mpf(to._S2_TOP) >= s2 and mpmath.mpf(to._S3x6_EXT["max"]) >= mpmath.mpf(2) / 3


@settings(max_examples=25, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-3, -1, 0]), acts=st.sampled_from(ACTS))
def test_network_taylor_contains_the_true_coefficients(seed, scale, log_width, acts):
    """The network's coefficient intervals hold CasADi's ``du``, ``d2u / fact`` and ``d3u /
    fact`` at sampled points of the box (monomial coefficients of the Taylor polynomial)."""
    rng = np.random.default_rng(seed)
    n, m = 3, 2
    q, x, goal, _ = _query(rng, n, scale, m, "none", acts)
    fac = q.factor
    mono = to.Monomials(n)
    usx = fac.network.sx(fac.y_sx)
    outs = [usx, ca.jacobian(usx, x)]
    for k in range(m):
        H = ca.hessian(usx[k], x)[0]
        outs.append(ca.vertcat(*[H[i, j] * (0.5 if i == j else 1.0) for i, j in mono.pairs]))
        outs.append(ca.vertcat(*to.third_derivatives(usx[k], x, mono.triples)) / mono.fact)
    f = ca.Function("f", [x], outs)
    cen = rng.uniform(-1, 1, n)
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    (u0, c1, c2, c3), bad = to.network_taylor(fac, mono, (cen - w)[None], (cen + w)[None])
    assert not bad[0]
    for _ in range(40):
        v = [np.asarray(a) for a in f(cen + w * rng.uniform(-1, 1, n))]
        assert np.all(u0[0][0] <= v[0].ravel()) and np.all(v[0].ravel() <= u0[1][0])
        assert np.all(c1[0][0] <= v[1]) and np.all(v[1] <= c1[1][0])
        for k in range(m):
            for got, ref in ((c2, v[2 + 2 * k]), (c3, v[3 + 2 * k])):
                ref = ref.ravel()
                assert np.all(got[0][0, k] <= ref) and np.all(ref <= got[1][0, k])


def test_not_applicable_and_kinks():
    """``of`` is None without a factor, for a relu network and for non-affine inputs; a
    plant with ``fabs`` gives ``inf`` on a box where its kink may lie, finite elsewhere."""
    rng = np.random.default_rng(3)
    n = 3
    x, u, factor, goal_xu, goal, net, y = _problem(rng, n, ["relu", "tanh", "purelin"], 1.0)
    box = ((-np.ones(n), np.ones(n)),)
    assert ThirdOrder.of(Query("q", x, goal, box, factor=factor, u=u,
                               goal_xu_sx=goal_xu)) is None
    assert ThirdOrder.of(Query("q", x, goal, box)) is None
    x, u, factor, goal_xu, goal, net, y = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    from symbarrier.system.enclosures import NetworkFactor
    curved = NetworkFactor(net, x, ca.sin(x))
    assert ThirdOrder.of(Query("q", x, goal, box, factor=curved, u=u,
                               goal_xu_sx=goal_xu)) is None
    kinked = goal_xu + ca.fabs(x[0] - 0.5) * x[1] ** 3
    test = ThirdOrder.of(Query("q", x, goal, box, factor=factor, u=u, goal_xu_sx=kinked))
    lo = np.array([[0.4, 0.0, 0.0], [-0.5, 0.0, 0.0]])
    hi = lo + 0.2
    r3 = test.remainder(lo, hi, 0.5 * (lo + hi), np.zeros((2, 0)))
    assert r3[0] == np.inf and np.isfinite(r3[1])


def quadrotor_query():
    """The band Lie query ``grad W . f < -gamma`` on ``{W = 1}`` of the quadrotor benchmark,
    ``W = x^T P x`` with a fixed positive definite ``P`` (quadratic template)."""
    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.model.loader import load_model
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    spec = load_model(ROOT / "models/benchmarks/quadrotor2d_tanh.yaml")
    loop = build_closed_loop(spec)
    template = build_template(spec, loop)
    h = np.array([0.46, 0.47, 0.41, 1.0, 0.79, 2.8])
    P = np.diag(1 / h ** 2) + 0.1 * np.outer(1 / h, 1 / h) * np.array(
        [[0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 1, 0], [1, 0, 0, 0, 0, 1],
         [0, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]])
    c = []
    for e in template.exponents:
        i, j = [k for k, p in enumerate(e) for _ in range(p)]
        c.append(P[i, i] if i == j else 2 * P[i, j])
    return lie_condition(loop, template, np.array(c), 1e-6, 1.0, "level_set"), h


def test_quadrotor_remainder_is_above_the_sampled_third_derivative():
    """The real model (6 states, 64 x 64 tanh network, sin/cos plant): on boxes of half
    width ``h / 16`` and ``h / 4`` around points of the band, ``R3`` is above the AD
    reference at 1528 sampled ``(xi, d)`` pairs per box, and the arb bound of one box is above
    them too and within 2% of the float one.  (Not a tightness test: this network's output
    cancels strongly: R3 is 17-51x above the samples at ``h / 16``, 120-190x at ``h / 4``.)"""
    q, h = quadrotor_query()
    test = ThirdOrder.of(q)
    assert test.kinds == ("eq",) and test.active == []
    f = third_along(q.goal_sx, [], q.x)
    rng = np.random.default_rng(0)
    for frac in (1 / 16, 1 / 4):
        E = rng.normal(size=(3, 6))
        cen = E / np.linalg.norm(E / h, axis=1, keepdims=True)
        lo, hi = cen - frac * h, cen + frac * h
        r3 = test.remainder(lo, hi, cen, rng.normal(size=(3, 1)))
        for b in range(3):
            xi, d = samples(rng, lo[b], hi[b], cen[b], 700)
            ref = np.asarray(f(xi.T, d.T, 0.0)).ravel()
            assert ref.max() <= r3[b], (ref.max(), r3[b])
            if frac < 0.1 and b == 0:       # the arb twin: above the samples, near the float
                a = test.remainder_arb(lo[b], hi[b], cen[b], [0.3])
                assert a.is_finite() and ref.max() <= float(a.upper())
                assert abs(float(a.upper()) - r3[b]) <= 0.02 * r3[b]


@settings(max_examples=12, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-3, -1, 0]), m=st.sampled_from([1, 2]),
       band=st.sampled_from(["none", "quartic"]), acts=st.sampled_from(ACTS))
def test_arb_remainder_is_above_the_samples_and_near_the_float_one(seed, scale, log_width, m,
                                                                   band, acts):
    """The arb bound of one box is above every sampled ``G'''[d, d, d] / 6`` and near the
    float bound: the same sums in another order (the arb network coefficients go through
    each output's adjoint), within 2 % on small boxes and 0.8-1.5x on wide ones (measured
    0.99-1.01 and 0.84-1.44)."""
    rng = np.random.default_rng(seed)
    n = 3
    q, x, goal, cons = _query(rng, n, scale, m, band, acts)
    test = ThirdOrder.of(q)
    cen = rng.uniform(-1, 1, n)
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    lo, hi = cen - w, cen + w
    c = lo + (hi - lo) * rng.uniform(size=n)
    tau = rng.normal(0, 2, len(test.kinds))
    a = test.remainder_arb(lo, hi, c, tau)
    r3 = test.remainder(lo[None], hi[None], c[None], tau[None])[0]
    assert a.is_finite()
    xi, d = samples(rng, lo, hi, c, 100)
    ref = np.asarray(third_along(goal, cons, x)(xi.T, d.T, np.resize(tau, 1))).ravel()
    assert ref.max() <= float(a.upper())
    if log_width <= -3:
        assert abs(float(a.upper()) - r3) <= 0.02 * abs(r3) + 1e-300
    else:
        assert 0.8 * r3 <= float(a.upper()) <= 1.5 * r3


@settings(max_examples=60, **SETTINGS)
@given(lo=st.floats(-20, 20), width=st.floats(0, 20))
def test_arb_tanh_taylor_factors_contain_the_true_ranges(lo, width):
    from flint import arb

    from symbarrier.interval import _arb_fast as fast
    from symbarrier.verifiers.third_order_arb import tanh_taylor_arb
    z = np.linspace(lo, lo + width, 4001)
    t = np.tanh(z)
    s2, s3 = tanh_taylor_arb(fast.tanh(arb(lo).union(arb(lo + width))))
    for ball, v in ((s2, t ** 3 - t), (s3, (-6 * t ** 4 + 8 * t * t - 2) / 6)):
        assert float(ball.lower()) <= v.min() + 1e-15 and v.max() - 1e-15 <= float(ball.upper())


def test_arb_not_applicable():
    """A kink of the plant in the box, or multipliers of the wrong shape or not finite, give
    a non-finite arb bound (never a proof)."""
    rng = np.random.default_rng(3)
    n = 3
    x, u, factor, goal_xu, goal, net, y = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    box = ((-np.ones(n), np.ones(n)),)
    kinked = goal_xu + ca.fabs(x[0] - 0.5) * x[1] ** 3
    test = ThirdOrder.of(Query("q", x, goal, box, factor=factor, u=u, goal_xu_sx=kinked))
    lo, hi = np.array([0.4, 0.0, 0.0]), np.array([0.6, 0.2, 0.2])
    assert not test.remainder_arb(lo, hi, 0.5 * (lo + hi), []).is_finite()
    lo, hi = lo - 1.0, hi - 1.0
    assert test.remainder_arb(lo, hi, 0.5 * (lo + hi), []).is_finite()
    assert not test.remainder_arb(lo, hi, 0.5 * (lo + hi), [1.0]).is_finite()
    q, *_ = _query(rng, n, 1.0, 1, "quartic")
    test = ThirdOrder.of(q)
    assert not test.remainder_arb(lo, hi, 0.5 * (lo + hi), [np.nan]).is_finite()
    assert test.remainder_arb(lo, hi, 0.5 * (lo + hi), [2.0]).is_finite()


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-3, -2, -1]), m=st.sampled_from([1, 2]))
def test_both_plant_forms_contain_the_true_third_derivatives(seed, scale, log_width, m):
    """The box form and the centred form of :meth:`ThirdOrder.plant_forms` each hold
    CasADi's third derivatives of the expanded goal at sampled points of the box (float and
    arb: :meth:`ThirdOrderArb.coefficients` with the centred form alone)."""
    rng = np.random.default_rng(seed)
    n = 3
    q, x, goal, _ = _query(rng, n, scale, m, "none")
    test = ThirdOrder.of(q)
    f = ca.Function("d3", [x], [ca.vertcat(*to.third_derivatives(goal, x, test.mono.triples))])
    cen = rng.uniform(-1, 1, (2, n))
    w = 10.0 ** log_width * rng.uniform(0.2, 1, (2, n))
    box, centred, bad = test.plant_forms(cen - w, cen + w)
    assert not bad.any()
    P = cen[:, None] + w[:, None] * rng.choice([-1.0, 1.0, 0.3], size=(2, 40, n))
    for b in range(2):
        ref = np.asarray(f(P[b].T)).T                      # (40, 56)
        for lo_, hi_ in (box, centred):
            assert np.all(lo_[b] <= ref) and np.all(ref <= hi_[b])
    arb_test = test.arb()
    from symbarrier.interval import rigorous as rg
    balls = [rg.to_arb(a, c) for a, c in zip(cen[0] - w[0], cen[0] + w[0])]
    C, bad = arb_test.coefficients(balls, [rg.to_arb(v, v) for v in cen[0]], [],
                                   meet=False)
    got = [float(c.lower()) for c in C], [float(c.upper()) for c in C]
    ref = np.asarray(f(P[0].T)).T / test.mono.fact
    assert not bad and np.all(got[0] <= ref) and np.all(ref <= got[1])


def test_guards():
    """An expansion point outside the box, NaN boxes and multipliers give ``inf`` / a
    non-finite ball; no boxes give an empty result."""
    rng = np.random.default_rng(4)
    q, *_ = _query(rng, 3, 1.0, 1, "quartic")
    test = ThirdOrder.of(q)
    lo, hi = np.zeros((3, 3)), np.full((3, 3), 0.1)
    c = np.array([[0.05] * 3, [0.2, 0.05, 0.05], [0.05] * 3])
    tau = np.array([[1.0], [1.0], [np.nan]])
    r3 = test.remainder(lo, hi, c, tau)
    assert np.isfinite(r3[0]) and r3[1] == np.inf and r3[2] == np.inf
    nan_box = test.remainder(np.full((1, 3), np.nan), hi[:1], c[:1], tau[:1])
    assert nan_box[0] == np.inf
    assert test.remainder(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                          np.zeros((0, 1))).shape == (0,)
    assert test.remainder_arb(lo[0], hi[0], c[0], tau[0]).is_finite()
    assert not test.remainder_arb(lo[1], hi[1], c[1], tau[1]).is_finite()


@settings(max_examples=15, **SETTINGS)
@given(seed=st.integers(0, 10**6), log_width=st.sampled_from([-2, -1, 0]),
       band=st.sampled_from(["quadratic", "quartic"]))
def test_the_lead_s_third_order_model_is_above_the_goal(seed, log_width, band):
    """The intended use: with the point data of :meth:`SecondOrder._chain_parts` at the
    centre ``c`` and the same multipliers, ``G(c) + G'(c) d + d^T G''(c) d / 2 + R3 >=
    G(c + d)`` at sampled ``d`` (``G = goal - sum tau_j c_j``, the expanded goal)."""
    from symbarrier.verifiers.second_order import SecondOrder
    rng = np.random.default_rng(seed)
    n = 3
    q, x, goal, cons = _query(rng, n, 1.0, 2, band)
    so, test = SecondOrder.of(q), ThirdOrder.of(q)
    assert so.kinds == test.kinds
    cen = rng.uniform(-1, 1, n)
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    lo, hi = (cen - w)[None], (cen + w)[None]
    tau = rng.normal(0, 2, (1, len(test.kinds)))
    parts, bad, _ = so._chain_parts(cen[None], cen[None], cen[None])
    (v, g, H) = parts[0]
    G_c, grad, hess = v[1][0], g[1][0], H[1][0]
    for j, (cv, cg, cH) in enumerate(parts[1:]):
        G_c, grad, hess = G_c - tau[0, j] * cv[1][0], grad - tau[0, j] * cg[1][0], \
            hess - tau[0, j] * cH[1][0]
    r3 = test.remainder(lo, hi, cen[None], tau)[0]
    G = ca.Function("G", [x], [goal - sum((tau[0, j] * c for j, c in enumerate(cons)),
                                          ca.SX(0))])
    _, d = samples(rng, lo[0], hi[0], cen, 200)
    model = G_c + d @ grad + 0.5 * np.einsum("bi,ij,bj->b", d, hess, d) + r3
    true = np.asarray(G((cen + d).T)).ravel()
    assert not bad[0]
    assert np.all(true <= model + 1e-9 * (1 + np.abs(true))), np.max(true - model)
