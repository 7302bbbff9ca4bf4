"""Soundness of the second-order test on factored network queries: the matrix-form network
Hessian (symbarrier/verifiers/network_hessian.py) contains the true one, and the bounds of
the ``chain`` and ``split`` modes (and the chain mode's first-order forms, ``bound_first``)
are never below the sampled maximum."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.system.enclosures import NetworkFactor
from symbarrier.system.network import Layer, Network
from symbarrier.system.sets import Ball
from symbarrier.verifiers import network_hessian as nh
from symbarrier.verifiers.second_order import SecondOrder

SETTINGS = dict(derandomize=True, deadline=None)


def _net(rng, acts, sizes, scale, n_in):
    layers = tuple(Layer(rng.normal(0, scale, (sizes[k + 1], sizes[k])),
                         rng.normal(0, scale, sizes[k + 1]), acts[k])
                   for k in range(len(sizes) - 1))
    m = sizes[-1]
    return Network(tuple(f"y{i}" for i in range(n_in)), tuple(f"u{i}" for i in range(m)),
                   layers, rng.normal(0, 0.3, n_in), rng.uniform(0.5, 2, n_in),
                   rng.uniform(-2, 2, m), rng.normal(0, 1, m))


def _problem(rng, n, acts, scale, m=1):
    x = ca.SX.sym("x", n)
    M = rng.normal(size=(n, n))
    y = ca.mtimes(ca.DM(M), x) + ca.DM(rng.normal(size=n))          # affine inputs
    net = _net(rng, acts, (n, 5, 4, m), scale, n)
    factor = NetworkFactor(net, x, y)
    u = ca.SX.sym("u", m)
    Q = rng.normal(size=(n, n))
    a = rng.normal(size=(m, n))
    goal_xu = (-0.5 * ca.sumsqr(ca.mtimes(ca.DM(Q), x)) + ca.dot(u, ca.mtimes(ca.DM(a), x))
               + ca.sum1(ca.sin(u)) + ca.sum1(u ** 2) * 0.1 + float(rng.normal()))
    goal = ca.substitute(goal_xu, u, net.sx(y))
    return x, u, factor, goal_xu, goal, net, y


def network_derivatives(seed: int, scale: float, m: int, n: int = 3):
    """``(rng, factor, f)``: a random 3-layer tanh network of :func:`_problem` and
    ``f = x -> (u, du/dx, d2u_k/dx2 for each output k)`` in CasADi, for enclosure tests."""
    rng = np.random.default_rng(seed)
    x, u, factor, _, _, net, y = _problem(rng, n, ["tansig", "tanh", "purelin"], scale, m)
    u_sx = net.sx(y)
    f = ca.Function("f", [x], [u_sx, ca.jacobian(u_sx, x)]
                    + [ca.hessian(u_sx[k], x)[0] for k in range(m)])
    return rng, factor, f


@settings(max_examples=40, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-6, -2, -1, 0]), m=st.sampled_from([1, 2]))
def test_network_hessian_contains_the_true_one(seed, scale, log_width, m):
    n = 3
    rng, factor, f = network_derivatives(seed, scale, m, n)
    B = 6
    c = rng.uniform(-2, 2, (B, n))
    w = 10.0 ** log_width * rng.uniform(0.1, 1, (B, n))
    (ulo, uhi), (Jlo, Jhi), (Tlo, Thi), kink = nh.enclose2(factor, c - w, c + w)
    assert not kink.any()
    for _ in range(20):
        P = c - w + 2 * w * rng.uniform(size=c.shape)
        for b in range(B):
            vals = [np.asarray(v) for v in f(P[b])]
            assert np.all(ulo[b] <= vals[0].ravel()) and np.all(vals[0].ravel() <= uhi[b])
            assert np.all(Jlo[b] <= vals[1]) and np.all(vals[1] <= Jhi[b])
            for k in range(m):
                assert np.all(Tlo[b, k] <= vals[2 + k]) and np.all(vals[2 + k] <= Thi[b, k])


@settings(max_examples=60, **SETTINGS)
@given(lo=st.floats(-30, 30), width=st.floats(0, 30))
def test_tanh_second_derivative_rule(lo, width):
    z = np.linspace(lo, lo + width, 2001)
    t = np.tanh(z)
    dd = -2 * t * (1 - t * t)
    a, b = nh._tanh_dd((np.array([np.tanh(lo)]), np.array([np.tanh(lo + width)])))
    assert a[0] <= dd.min() + 1e-15 and dd.max() - 1e-15 <= b[0]


@settings(max_examples=50, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-4, -1, 0]),
       acts=st.sampled_from([("tansig", "tanh", "purelin"), ("relu", "tanh", "purelin"),
                             ("sigmoid", "tanh", "purelin")]))
def test_factored_bound_is_above_the_sampled_maximum(seed, scale, log_width, acts):
    """``chain`` mode (tanh/linear) and ``split`` mode (relu, sigmoid): float bound >= the
    sampled maximum of the true goal (the expanded graph) on random boxes; arb proves only
    where every sample is negative."""
    rng = np.random.default_rng(seed)
    n = 3
    x, u, factor, goal_xu, goal, _, _ = _problem(rng, n, list(acts), scale)
    c = rng.uniform(-1, 1, n)
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    lo, hi = c - w, c + w
    q = Query("q", x, goal, ((lo, hi),), factor=factor, u=u, goal_xu_sx=goal_xu)
    test = SecondOrder.of(q)
    assert test.mode == ("chain" if acts[0] == "tansig" else "split")
    f = ca.Function("g", [x], [goal])
    X = np.concatenate([rng.uniform(lo, hi, size=(3000, n)), c[None]])
    top = float(np.max(np.asarray(f(X.T))))
    assert test.bound(lo[None], hi[None])[0] >= top
    if test.mode == "chain":   # the first-order forms of the same evaluation (the search's)
        ub1, sens, ub = test.bound_first(lo[None], hi[None])
        assert ub1[0] >= top and ub[0] >= top
        assert np.all(np.isfinite(sens)) and np.all(sens >= 0)
    if test.mode == "chain":   # the split mode is a valid bound too
        test.mode = "split"
        assert test.bound(lo[None], hi[None])[0] >= top
    if test.proves_arb(lo, hi):
        assert top < 0


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10**6), log_width=st.sampled_from([-6, -2, 0]))
def test_factored_multipliers_never_prove_a_box_with_a_violating_point(seed, log_width):
    """A band ``|x|^2 = 1`` and an exclude ball: the box holding a violating point ``p`` of
    the band is never proved (float and arb, both modes)."""
    rng = np.random.default_rng(seed)
    n = 3
    x, u, factor, goal_xu, goal, _, _ = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    d = rng.normal(size=n)
    p = d / np.linalg.norm(d)
    g_at_p = float(ca.Function("g", [x], [goal])(p))
    delta = 10.0 ** rng.uniform(-6, 0)
    shift = -g_at_p + delta
    goal, goal_xu = goal + shift, goal_xu + shift
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    lo, hi = p - w * rng.uniform(0, 1, n), p + w * rng.uniform(0, 1, n)
    q = Query("lie", x, goal, ((lo, hi),), (), (Ball(p + 5.0, 0.5),), ca.sumsqr(x) - 1.0,
              factor=factor, u=u, goal_xu_sx=goal_xu)
    test = SecondOrder.of(q)
    ub1, _, ub = test.bound_first(lo[None], hi[None])
    assert min(ub1[0], ub[0]) >= delta * (1 - 1e-9) - 1e-12
    for mode in ("chain", "split"):
        test.mode = mode
        assert test.bound(lo[None], hi[None])[0] >= delta * (1 - 1e-9) - 1e-12
    assert not test.proves_arb(lo, hi)


def test_search_batch_grows_only_for_small_second_order_queries():
    """The batch is raised (up to 4x) for a query with the second-order test and small
    network Hessian arrays, and left alone below ``MIN_STATES`` states and for wide layers."""
    from symbarrier.model.spec import VerifierBudget
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune
    from symbarrier.verifiers.search import _Compiled, _Search
    rng = np.random.default_rng(0)
    owner = BranchAndPrune(batch=512)
    sizes = {}
    for n, width in ((2, 5), (3, 5), (3, 400)):
        x = ca.SX.sym("x", n)
        net = _net(rng, ["tanh", "purelin"], (n, width, 1), 1.0, n)
        factor = NetworkFactor(net, x, ca.mtimes(ca.DM(np.eye(n)), x))
        u = ca.SX.sym("u", 1)
        goal_xu = ca.sumsqr(x) * u[0] - 1.0
        q = Query("q", x, ca.substitute(goal_xu, u, net.sx(x)), ((-np.ones(n), np.ones(n)),),
                  factor=factor, u=u, goal_xu_sx=goal_xu)
        sizes[(n, width)] = _Search(owner, _Compiled(q), VerifierBudget(), 1, 0.0).batch
    assert sizes == {(2, 5): 512, (3, 5): 2048, (3, 400): 512}


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10**6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-4, -2, -1, 0]))
def test_third_order_bound_is_above_the_sampled_maximum(seed, scale, log_width):
    """The third-order form (point Hessian at the centre + the cubic remainder) bounds
    ``G = goal - tau band`` on the whole box for any ``tau`` (float, and arb with the same
    terms); on small boxes it is within a few times the box's own range of the maximum, so
    a goal shifted to be negative there is proved (float and arb)."""
    rng = np.random.default_rng(seed)
    n = 3
    x, u, factor, goal_xu, goal, _, _ = _problem(rng, n, ["tansig", "tanh", "purelin"], scale)
    band = ca.sumsqr(x) - 1.0
    c = rng.uniform(-1, 1, n)
    w = 10.0 ** log_width * rng.uniform(0.2, 1, n)
    lo, hi = c - w, c + w
    q = Query("lie", x, goal, ((lo, hi),), (), (), band, factor=factor, u=u,
              goal_xu_sx=goal_xu)
    test = SecondOrder.of(q)
    assert test.third() is not None and test.kinds == ("eq",)
    tau = rng.normal(size=(1, 1)) * 3
    G = ca.Function("G", [x], [goal - float(tau[0, 0]) * band])
    X = np.concatenate([rng.uniform(lo, hi, size=(4000, n)), c[None],
                        np.where(rng.uniform(size=(64, n)) < 0.5, lo, hi)])
    top = float(np.max(np.asarray(G(X.T))))
    ub3 = test.third_bound(lo[None], hi[None], c[None], tau)[0]
    assert ub3 >= top
    ar = test.arb()
    terms = ar.box_terms(c, c)
    arb_ub = ar.bound(terms, lo, hi, c, tau[0]) + test.third().remainder_arb(lo, hi, c, tau[0])
    assert arb_ub.is_finite() and float(arb_ub.upper()) >= top
    if log_width <= -2:     # strength: proves a goal whose maximum here is -|range|
        shift = -top - 0.5 * (top - float(np.min(np.asarray(G(X.T)))))
        q2 = Query("lie", x, goal + shift, ((lo, hi),), (), (), band, factor=factor, u=u,
                   goal_xu_sx=goal_xu + shift)
        t2 = SecondOrder.of(q2)
        assert t2.third_bound(lo[None], hi[None], c[None], tau)[0] < 0
        assert t2.arb().proves_third(lo, hi, tau[0])


def test_network_inputs_with_a_jump_never_use_the_chain_forms():
    """``y = (10 floor(x0), x1, x2)`` has a structurally zero Hessian but jumps at ``x0 = 0``:
    the chain-mode bounds (second order, the mean-value form of ``bound_first``, the third
    order) must not treat the enclosures as derivatives there (found by review: the
    second-order bound was -1.5 where the goal reaches -0.5)."""
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(10 * ca.floor(x[0]), x[1], x[2])
    net = Network(("y0", "y1", "y2"), ("u",),
                  (Layer(np.eye(3), np.zeros(3), "tanh"),
                   Layer(np.array([[1.0, 0.0, 0.0]]), np.zeros(1), "purelin")),
                  np.zeros(3), np.ones(3), np.ones(1), np.zeros(1))
    factor = NetworkFactor(net, x, y)
    u = ca.SX.sym("u", 1)
    goal_xu = u[0] - 0.5 - 0.01 * ca.sumsqr(x)
    goal = ca.substitute(goal_xu, u, net.sx(y))
    lo, hi = np.array([-0.15, -0.1, -0.1]), np.array([0.05, 0.1, 0.1])
    q = Query("q", x, goal, ((lo, hi),), factor=factor, u=u, goal_xu_sx=goal_xu)
    test = SecondOrder.of(q)
    assert test.mode == "chain"
    rng = np.random.default_rng(0)
    X = rng.uniform(lo, hi, size=(4000, 3))
    top = float(np.max(np.asarray(ca.Function("g", [x], [goal])(X.T))))
    assert top > -0.51
    assert test.bound(lo[None], hi[None])[0] >= top
    ub1, _, ub = test.bound_first(lo[None], hi[None])
    assert ub1[0] >= top and ub[0] >= top
    tau = np.zeros((1, len(test.kinds)))
    c = 0.5 * (lo + hi)
    assert test.third_bound(lo[None], hi[None], c[None], tau)[0] >= top
    shifted = Query("q", x, goal - top - 0.1, ((lo, hi),), factor=factor, u=u,
                    goal_xu_sx=goal_xu - top - 0.1)
    t2 = SecondOrder.of(shifted)        # the arb chain terms refuse the box too
    assert t2.arb().box_terms(lo, hi) is None


@pytest.mark.parametrize("n", [1, 2])
def test_third_order_form_in_one_and_two_states(n):
    """The monomial tables of 1 and 2 states have empty slots (found by review: they were
    float arrays and indexing with them raised); the bound is finite and above the samples."""
    rng = np.random.default_rng(0)
    x, u, factor, goal_xu, goal, _, _ = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    q = Query("q", x, goal, ((-np.ones(n), np.ones(n)),), factor=factor, u=u,
              goal_xu_sx=goal_xu)
    lo = np.full((1, n), 0.1)
    hi = lo + 0.05
    so = SecondOrder.of(q, min_states=1)
    ub3 = so.third_bound(lo, hi, 0.5 * (lo + hi), np.zeros((1, 0)))[0]
    X = rng.uniform(lo[0], hi[0], size=(3000, n))
    top = float(np.max(np.asarray(ca.Function("g", [x], [goal])(X.T))))
    assert np.isfinite(ub3) and ub3 >= top
