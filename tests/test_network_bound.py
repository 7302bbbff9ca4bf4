"""Matrix-form network enclosures contain the point values and Jacobians; the factored Lie
query and the scalar-graph query agree."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.system.activations import ACTIVATIONS
from symbarrier.system.enclosures import NetworkFactor, affine
from symbarrier.system.network import Layer, Network


def _net(rng, acts, sizes, scale):
    layers = tuple(Layer(rng.normal(0, scale, (sizes[k + 1], sizes[k])),
                         rng.normal(0, scale, sizes[k + 1]), acts[k])
                   for k in range(len(sizes) - 1))
    return Network(("y1", "y2"), ("u",), layers, rng.normal(0, 0.3, 2), rng.uniform(0.5, 2, 2),
                   rng.uniform(-2, 2, 1), rng.normal(0, 1, 1))


@settings(derandomize=True, max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from(sorted(ACTIVATIONS)),
       st.sampled_from([0.3, 1.0, 3.0]), st.sampled_from([0.0, 1e-6, 0.05, 0.5]))
def test_enclosures_contain_values_and_jacobians(seed, act, scale, width):
    rng = np.random.default_rng(seed)
    net = _net(rng, [act, "tansig", "purelin"], (2, 6, 4, 1), scale)
    x = ca.SX.sym("x", 2)
    y = ca.vertcat(x[0] + 0.5 * ca.sin(x[1]), x[1] * x[0])     # outputs g(x), not the states
    factor = NetworkFactor(net, x, y)
    u_sx = net.sx(y)
    u_f = ca.Function("u", [x], [u_sx, ca.jacobian(u_sx, x)])
    B = 12
    c = rng.uniform(-2, 2, (B, 2))
    w = width * rng.uniform(0, 1, (B, 2))
    lo, hi = c - w, c + w
    (ulo, uhi), (Jlo, Jhi) = factor.enclose(lo, hi)
    for _ in range(25):
        P = lo + (hi - lo) * rng.uniform(size=lo.shape)
        for b in range(B):
            u, J = (np.asarray(v) for v in u_f(P[b]))
            assert ulo[b, 0] <= u[0, 0] <= uhi[b, 0]
            assert np.all(Jlo[b] <= J + 0) and np.all(J <= Jhi[b])
    np.testing.assert_allclose(factor.point(c)[:, 0],
                               [float(u_f(ci)[0]) for ci in c], rtol=1e-12, atol=1e-12)


def test_affine_rounding_is_outward():
    rng = np.random.default_rng(0)
    W = rng.normal(size=(50, 400)) * 10.0 ** rng.integers(-3, 3, size=(50, 400))
    b = rng.normal(size=50)
    v = rng.normal(size=(3, 400))
    lo, hi = affine(W, b, (v, v))
    from fractions import Fraction
    for r in range(3):
        for i in range(0, 50, 7):
            exact = sum(Fraction(W[i, j]) * Fraction(v[r, j]) for j in range(400)) + Fraction(b[i])
            assert Fraction(lo[r, i]) <= exact <= Fraction(hi[r, i])


def test_factored_and_scalar_queries_agree():
    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.model.loader import load_model
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune

    from .conftest import MODELS
    spec = load_model(MODELS / "dubins/dubins_small_net.yaml")
    loop = build_closed_loop(spec)
    t = build_template(spec, loop)
    for c, want in (([0.2752341, 0.5484741, 1.0], "proved"), ([1.0, 0.0, -0.2], "counterexample")):
        q = lie_condition(loop, t, np.array(c), 1e-6)
        assert q.factor is not None
        r1 = BranchAndPrune().check(q)
        r2 = BranchAndPrune().check(dataclasses.replace(q, factor=None))
        assert r1.verdict.value == r2.verdict.value == want
        if want == "counterexample":
            g = np.asarray(q.goal()(r1.counterexamples.T)).ravel()   # full scalar graph
            assert np.all(g >= 0)


@pytest.mark.parametrize("presample", [0, 2048])
def test_factored_corpus_counterexamples_are_real(presample):
    """A destabilising network: every counterexample violates the full-graph goal."""
    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.model.loader import load_model
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune

    from .conftest import MODELS
    spec = load_model(MODELS / "dubins/dubins_small_net.yaml")
    loop = build_closed_loop(spec)
    q = lie_condition(loop, build_template(spec, loop), np.array([0.3, -0.9, 0.4]), 1e-6)
    r = BranchAndPrune(presample=presample).check(q, want=5)
    assert r.verdict.value == "counterexample"
    g = np.asarray(q.goal()(r.counterexamples.T)).ravel()
    assert np.all(~(g < 0))


@settings(derandomize=True, max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from(sorted(ACTIVATIONS)),
       st.sampled_from([0.0, 1e-6, 0.3]))
def test_rigorous_network_enclosures_contain_values_and_jacobians(seed, act, width):
    from symbarrier.interval import rigorous as rg
    from symbarrier.system.enclosures_arb import NetworkArb
    rng = np.random.default_rng(seed)
    net = _net(rng, [act, "tansig", "purelin"], (2, 5, 3, 1), 1.0)
    x = ca.SX.sym("x", 2)
    y = ca.vertcat(x[0] + 0.5 * ca.sin(x[1]), x[1] * x[0])
    u_sx = net.sx(y)
    u_f = ca.Function("u", [x], [u_sx, ca.jacobian(u_sx, x)])
    c = rng.uniform(-2, 2, 2)
    w = width * rng.uniform(0, 1, 2)
    u, Ju = NetworkArb(NetworkFactor(net, x, y)).enclose(list(zip(c - w, c + w)))
    def tol(v):   # the reference is a float evaluation, a few ulps from the exact value
        return 64 * np.finfo(float).eps * (1 + abs(v))

    for _ in range(30):
        p = c - w + 2 * w * rng.uniform(size=2)
        uv, J = (np.asarray(v) for v in u_f(p))
        lo, hi = rg.from_arb(u[0])
        assert lo - tol(uv[0, 0]) <= uv[0, 0] <= hi + tol(uv[0, 0])
        for i in range(2):
            lo, hi = rg.from_arb(Ju[0][i])
            assert lo - tol(J[0, i]) <= J[0, i] <= hi + tol(J[0, i])


def test_recheck_factored_and_scalar_agree():
    import dataclasses as dc

    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.model.loader import load_model
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    from symbarrier.verifiers.recheck import recheck_query

    from .conftest import MODELS
    spec = load_model(MODELS / "dubins/dubins_small_net.yaml")
    loop = build_closed_loop(spec)
    t = build_template(spec, loop)
    for c, ok in (([0.2752341, 0.5484741, 1.0], True), ([1.0, 0.0, -0.2], False)):
        q = lie_condition(loop, t, np.array(c), 1e-6)
        assert recheck_query(q, max_boxes=20000).ok == ok
        assert recheck_query(dc.replace(q, factor=None), max_boxes=20000).ok == ok


def test_affine_has_an_absolute_underflow_term():
    """Eight products that underflow to 0 (true sum ~1.8e-323) are enclosed by the layer
    bound (without an absolute term the result was about +-5e-324)."""
    from fractions import Fraction
    W = np.full((1, 8), 0.45)
    v = np.full((1, 8), 5e-324)
    lo, hi = affine(W, np.zeros(1), (v, v))
    exact = sum(Fraction(float(w)) * Fraction(float(a)) for w, a in zip(W[0], v[0]))
    assert Fraction(float(lo[0, 0])) <= exact <= Fraction(float(hi[0, 0]))
    assert hi[0, 0] - lo[0, 0] < 1e-320
