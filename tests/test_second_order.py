"""Soundness of the second-order box test (symbarrier/verifiers/second_order.py and
symbarrier/interval/quadratic.py): the bound is never below the true maximum, the eigenvalue
certificate never accepts a matrix that is not positive definite, and multipliers never
prove a region that holds a violating point."""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.interval.quadratic import _ldl_positive_arb, lambda_upper, ldl_positive
from symbarrier.system.sets import Ball, Box, Inequalities, OutsideBox, Union
from symbarrier.verifiers.second_order import SecondOrder

SETTINGS = dict(derandomize=True, deadline=None)


def _goal(rng: np.random.Generator, x: ca.SX, n: int, kind: str, scale: float,
          cond: float) -> ca.SX:
    """A random goal: quadratic with a Hessian of condition ``cond`` (indefinite when
    ``kind`` says so), plus cubic or tanh terms, times ``scale``."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    eig = np.geomspace(1.0, cond, n) * rng.choice([-1.0, 1.0], n)
    if kind == "concave":
        eig = -np.abs(eig)
    H = Q @ np.diag(eig) @ Q.T
    e = 0.5 * ca.mtimes([x.T, ca.DM(H), x]) + ca.dot(ca.DM(rng.normal(size=n)), x) \
        + float(rng.normal())
    if kind == "cubic":
        e += ca.dot(ca.DM(rng.normal(size=n)), x ** 3)
    if kind == "tanh":
        W = rng.normal(size=(4, n)) * 2
        e += ca.dot(ca.DM(rng.normal(size=4)), ca.tanh(ca.mtimes(ca.DM(W), x)
                                                      + ca.DM(rng.normal(size=4))))
    return scale * e


def _query(x, goal, lo, hi, **kw) -> Query:
    return Query("q", x, goal, ((lo, hi),), **kw)


def _samples(rng, lo, hi, count=4000):
    n = lo.size
    corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
    return np.concatenate([rng.uniform(lo, hi, size=(count, n)),
                           np.where(corners == 0, lo, hi)])


@settings(max_examples=60, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(2, 5),
       kind=st.sampled_from(["concave", "indefinite", "cubic", "tanh"]),
       log_scale=st.sampled_from([-12, -3, 0, 3, 12]), log_cond=st.sampled_from([0, 3, 8]),
       log_width=st.sampled_from([-6, -2, 0, 1]))
def test_bound_is_above_the_sampled_maximum(seed, n, kind, log_scale, log_cond, log_width):
    """float and arb: ``bound >= max G`` on random boxes (dense samples and the corners),
    and ``proves_arb`` only where every sample is negative."""
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", n)
    goal = _goal(rng, x, n, kind, 10.0 ** log_scale, 10.0 ** log_cond)
    c = rng.normal(size=n)
    w = 10.0 ** log_width * rng.uniform(0.1, 1.0, n)
    lo, hi = c - w, c + w
    test = SecondOrder.of(_query(x, goal, lo, hi), min_states=1)
    f = ca.Function("g", [x], [goal])
    X = _samples(rng, lo, hi)
    top = float(np.max(np.asarray(f(X.T))))
    ub = test.bound(lo[None], hi[None])[0]
    assert ub >= top
    if test.proves_arb(lo, hi):
        assert top < 0


@settings(max_examples=40, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(2, 5))
def test_bound_is_tight_for_a_concave_quadratic(seed, n):
    """Not a test that cannot fail the other way: on a concave quadratic whose maximum is at
    the centre the bound is within a small factor of the true maximum (here G(c) < 0)."""
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", n)
    A = rng.normal(size=(n, n))
    H = -(A @ A.T + np.eye(n))
    goal = 0.5 * ca.mtimes([x.T, ca.DM(H), x]) - 1.0
    test = SecondOrder.of(_query(x, goal, -np.ones(n), np.ones(n)), min_states=1)
    ub = test.bound(-np.ones((1, n)), np.ones((1, n)))[0]
    assert -1.0 <= ub < -1.0 + 1e-6


def _sym(rng, n, eig):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    M = Q @ np.diag(eig) @ Q.T
    return 0.5 * (M + M.T)


def _exact_pd(M: np.ndarray) -> bool:
    """Exact LDL^T in fractions (the reference)."""
    A = [[Fraction(float(v)) for v in row] for row in M]
    n = len(A)
    for k in range(n):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / A[k][k]
            for j in range(k, n):
                A[i][j] -= f * A[k][j]
    return True


@settings(max_examples=80, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 8),
       neg=st.sampled_from([-1.0, -1e-6, -1e-12, 0.0]), log_scale=st.integers(-20, 20))
def test_ldl_certificate_rejects_matrices_that_are_not_positive_definite(seed, n, neg,
                                                                        log_scale):
    """A matrix with an eigenvalue ``<= 0`` (up to rounding of its entries: the exact
    fraction LDL^T decides) is never certified, in float or in arb; a clearly positive
    definite one is."""
    rng = np.random.default_rng(seed)
    s = 10.0 ** log_scale
    eig = np.concatenate([[neg], rng.uniform(0.5, 2.0, n - 1)]) * s
    M = _sym(rng, n, eig)
    exact = _exact_pd(M)
    from flint import arb
    got_f = bool(ldl_positive(M[None])[0])
    got_a = _ldl_positive_arb([[arb(float(v)) for v in row] for row in M])
    if not exact:
        assert not got_f and not got_a
    P = _sym(rng, n, rng.uniform(0.5, 2.0, n) * s)
    assert ldl_positive(P[None])[0] and _ldl_positive_arb([[arb(float(v)) for v in r]
                                                            for r in P])


def test_ldl_rejects_singular_and_indefinite_integer_matrices():
    for M in ([[1.0, 1.0], [1.0, 1.0]], [[0.0, 0.0], [0.0, 1.0]], [[1.0, 2.0], [2.0, 1.0]],
              [[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 0.0]]):
        A = np.array(M)
        assert not ldl_positive(A[None])[0]


@settings(max_examples=60, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 7), log_rad=st.sampled_from([-12, -3, 0]),
       log_scale=st.sampled_from([-8, 0, 8]))
def test_lambda_upper_covers_every_matrix_of_the_interval(seed, n, log_rad, log_scale):
    rng = np.random.default_rng(seed)
    s = 10.0 ** log_scale
    C = _sym(rng, n, rng.normal(size=n) * s)
    R = np.abs(_sym(rng, n, rng.normal(size=n))) * s * 10.0 ** log_rad
    R = 0.5 * (R + R.T)
    lo, hi = C - R, C + R
    lam = lambda_upper(lo[None], hi[None])[0]
    from flint import arb

    from symbarrier.verifiers.second_order_arb import scaled_lambdas
    got = scaled_lambdas([[arb(0.5 * (a + b), 0.5 * (b - a)) for a, b in zip(r1, r2)]
                          for r1, r2 in zip(lo, hi)], -np.ones(n), np.ones(n))   # s = 1
    lam_a = np.inf if got is None else float(got[0])
    for _ in range(200):
        E = rng.uniform(-1, 1, size=(n, n))
        M = C + R * 0.5 * (E + E.T)
        M = np.clip(0.5 * (M + M.T), lo, hi)
        top = np.linalg.eigvalsh(M)[-1]
        assert lam >= top - 1e-12 * s and lam_a >= top - 1e-12 * s
    # and on the corner matrices C +- R (symmetric)
    for sign in (-1.0, 1.0):
        top = np.linalg.eigvalsh(C + sign * R)[-1]
        assert lam >= top - 1e-12 * s


# -- the region constraints and the multipliers ----------------------------------------------
def test_smooth_constraints_hold_on_the_set_or_its_complement():
    rng = np.random.default_rng(0)
    x = ca.SX.sym("x", 3)
    g = ca.Function("g", [x], [ca.vertcat(x[0] ** 2 + x[1] - 0.3)])
    sets = [Ball(np.array([0.1, -0.2, 0.3]), 0.7), Box(np.array([-0.5, -1, -np.inf]),
                                                         np.array([0.5, 1, 0.2])),
            OutsideBox(Box(-0.4 * np.ones(3), 0.6 * np.ones(3))),
            Inequalities(("x0^2 + x1 - 0.3 <= 0",), g, (False,))]
    sets.append(Union((sets[0], sets[2])))
    X = rng.uniform(-2, 2, size=(20000, 3))
    for s in sets:
        for inside in (True, False):
            rows = s.smooth_constraints(x, inside)
            if not rows:
                continue
            f = ca.Function("c", [x], [ca.vertcat(*rows)])
            C = np.asarray(f(X.T))
            pick = s.contains(X) if inside else ~s.contains(X)
            assert pick.any()
            assert np.all(C[:, pick] <= 0), (s.kind, inside)
    # the ball's radius squared (not a double) is rounded outward in the exact constants
    b = Ball(np.zeros(3), 0.1)
    (c_in,) = b.smooth_constraints(x, True)
    (c_out,) = b.smooth_constraints(x, False)
    zero = ca.DM.zeros(3)
    up, down = -float(ca.substitute(c_in, x, zero)), float(ca.substitute(c_out, x, zero))
    assert Fraction(down) <= Fraction(0.1) ** 2 <= Fraction(up) and down < up


def _band_problem(rng, n):
    """A band ``W = 1`` (random PD quadratic), a goal and a point ``p`` of the band where the
    goal is ``+delta > 0`` (a real violation)."""
    x = ca.SX.sym("x", n)
    P = _sym(rng, n, rng.uniform(0.2, 3.0, n))
    W = ca.mtimes([x.T, ca.DM(P), x])
    d = rng.normal(size=n)
    p = d / np.sqrt(d @ P @ d)
    goal = _goal(rng, x, n, rng.choice(["indefinite", "cubic", "tanh"]), 1.0, 10.0)
    f = ca.Function("g", [x], [goal])
    delta = 10.0 ** rng.uniform(-6, 0)
    goal = goal - float(f(p)) + delta
    return x, W - 1.0, goal, p, delta


@settings(max_examples=60, **SETTINGS)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 5),
       log_width=st.sampled_from([-8, -4, -1, 0, 1]))
def test_multipliers_never_prove_a_box_with_a_violating_point(seed, n, log_width):
    """Band (any tau), an exclude ball (tau >= 0) the point is outside of and an include
    ball it is inside: every box containing the violating point ``p`` gets a bound
    ``>= goal(p) > 0`` (float), and arb does not prove it."""
    rng = np.random.default_rng(seed)
    x, band, goal, p, delta = _band_problem(rng, n)
    far = p + 3.0 * (1 + np.abs(p))
    include = Ball(p + 0.01 * rng.normal(size=n), 0.5)
    exclude = Ball(far, 0.5)
    w = 10.0 ** log_width * rng.uniform(0.2, 1.0, n)
    off = rng.uniform(-1, 1, n) * w
    lo, hi = p + off - w, p + off + w
    lo, hi = np.minimum(lo, p), np.maximum(hi, p)
    q = Query("lie", x, goal, ((lo, hi),), (include,), (exclude,), band)
    assert q.in_sets(p[None])[0]
    test = SecondOrder.of(q)
    assert test.kinds == ("eq", "le", "le")
    ub = test.bound(lo[None], hi[None])[0]
    assert ub >= delta * (1 - 1e-9) - 1e-15
    assert not test.proves_arb(lo, hi)


def test_verifier_and_recheck_do_not_prove_a_band_query_with_a_violation():
    """End to end: the branch-and-prune and the arb re-check keep a 3-state band query with
    a real violation unproved."""
    from symbarrier.model.spec import VerifierBudget
    from symbarrier.verdicts import Verdict
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune
    from symbarrier.verifiers.recheck import recheck_query
    rng = np.random.default_rng(3)
    x, band, goal, p, delta = _band_problem(rng, 3)
    q = Query("lie", x, goal, ((-2.0 * np.ones(3), 2.0 * np.ones(3)),), band_sx=band)
    r = BranchAndPrune().check(q, VerifierBudget(max_boxes=20000, seconds=20))
    assert r.verdict is not Verdict.PROVED
    assert not recheck_query(q, max_boxes=300).ok


def test_band_multiplier_proves_a_stable_linear_chain_in_one_box():
    """What the test buys: ``grad W . f + gamma`` on ``{W = 1}`` for a stable linear
    system and its Lyapunov ``W`` is proved on the whole box at once (float and arb), which
    the first-order forms cannot do."""
    from scipy.linalg import solve_continuous_lyapunov
    A = np.array([[0.0, 1, 0], [0, 0, 1], [-6, -11, -6]])
    P = solve_continuous_lyapunov(A.T, -np.eye(3))
    x = ca.SX.sym("x", 3)
    W = ca.mtimes([x.T, ca.DM(P), x])
    lie = ca.dot(ca.gradient(W, x), ca.mtimes(ca.DM(A), x)) + 1e-3
    lo, hi = -5.0 * np.ones(3), 5.0 * np.ones(3)
    q = Query("lie", x, lie, ((lo, hi),), band_sx=W - 1.0)
    test = SecondOrder.of(q)
    assert test.bound(lo[None], hi[None])[0] < 0
    assert test.proves_arb(lo, hi)
    # without the band the goal is positive at the centre side: not provable on the box
    q0 = Query("lie", x, lie, ((lo, hi),))
    assert not SecondOrder.of(q0).bound(lo[None], hi[None])[0] < 0


def test_no_second_order_where_the_goal_may_not_be_c1():
    """``fabs`` at 0 (CasADi's Hessian there is 0): the box gets no bound from the test."""
    x = ca.SX.sym("x", 3)
    goal = -ca.fabs(x[0]) * 0 + ca.fabs(x[0]) - 0.5
    q = Query("q", x, goal, ((-np.ones(3), np.ones(3)),))
    test = SecondOrder.of(q)
    assert test.bound(-np.ones((1, 3)), np.ones((1, 3)))[0] == np.inf
    assert not test.proves_arb(-np.ones(3), np.ones(3))
    # away from the kink the test applies
    lo, hi = np.array([0.1, -1, -1]), np.array([0.2, 1, 1])
    assert test.bound(lo[None], hi[None])[0] < 0


@pytest.mark.parametrize("n", [3, 4])
def test_search_path_uses_the_test(n):
    """The branch-and-prune proves the chain query in very few boxes."""
    from scipy.linalg import solve_continuous_lyapunov

    from symbarrier.model.spec import VerifierBudget
    from symbarrier.verdicts import Verdict
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune
    A = np.diag(np.ones(n - 1), 1)
    A[-1] = -np.arange(1, n + 1)
    A = A - 2 * np.eye(n) * (np.max(np.linalg.eigvals(A).real) >= 0)
    P = solve_continuous_lyapunov(A.T, -np.eye(n))
    x = ca.SX.sym("x", n)
    W = ca.mtimes([x.T, ca.DM(P), x])
    lie = ca.dot(ca.gradient(W, x), ca.mtimes(ca.DM(A), x)) + 1e-4
    q = Query("lie", x, lie, ((-3.0 * np.ones(n), 3.0 * np.ones(n)),), band_sx=W - 1.0)
    r = BranchAndPrune().check(q, VerifierBudget(max_boxes=1000))
    assert r.verdict is Verdict.PROVED and r.boxes <= 50


def test_ball_rigorous_classification_is_as_tight_as_the_float_one():
    """A box that straddles the centre in one coordinate and is far away in another is
    outside the ball in arb too (``x**2`` of a ball straddling 0 had a negative lower end,
    so the re-check explored 300x the float verifier's boxes on hi_ord_6's unsafe query)."""
    b = Ball(np.zeros(3), 0.4)
    lo, hi = np.array([-1.0, 2.0, -1.0]), np.array([1.0, 3.0, 1.0])
    assert b.classify(lo[None], hi[None])[1][0]
    assert b.classify_rigorous(lo, hi) == (False, True)
    inside = (np.array([-0.1, -0.1, -0.1]), np.array([0.1, 0.1, 0.1]))
    assert b.classify_rigorous(*inside) == (True, False)
