"""Soundness of the fast re-check (issue 14): the fast arb rules, the program slices, the arb
network Hessian and the float triage never let a wrong certificate through.

* the fast rules of ``interval/_arb_fast.py`` contain every endpoint product/square/value and
  are as tight as the endpoint rules of ``interval/rigorous.py``;
* ``graph/arb_eval.py`` encloses the value at sampled points of the box and flags the same
  kinks as ``Program.rigorous_kinks``;
* ``second_order_arb.network_tape`` and ``network_curvature`` contain the true network
  value, Jacobian and Hessian (also weighted by balls of output weights) and are not wider
  than the float enclosure (its looseness once cost the cart-pole 15 000 boxes);
* a lying float triage (every box claimed provable, or outside the region) changes no
  verdict: only arb decides;
* wrong certificates (a ``W`` whose Lie condition fails, a level that does not separate)
  are not re-proved, with one worker or two.
"""

from __future__ import annotations

import json
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
from flint import arb
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.conditions.query import Query
from symbarrier.graph.arb_eval import ArbEval
from symbarrier.graph.program import compile_function
from symbarrier.interval import _arb_fast as fast
from symbarrier.interval import rigorous as rg
from symbarrier.system.enclosures_arb import NetworkArb
from symbarrier.verifiers import network_hessian as nh
from symbarrier.verifiers import recheck_parallel, recheck_triage
from symbarrier.verifiers.recheck import recheck_certificate, recheck_query
from symbarrier.verifiers.second_order_arb import _tanh_dd, network_curvature, network_tape

from .conftest import MODELS
from .test_second_order import _band_problem
from .test_second_order_network import _problem, network_derivatives

SETTINGS = dict(derandomize=True, deadline=None)
_mid = st.floats(-1e3, 1e3, allow_nan=False)
_rad = st.sampled_from([0.0, 1e-30, 1e-9, 1e-3, 0.5, 2.0, 1e3])


def _frac(x: arb) -> Fraction:
    man, exp = x.man_exp()
    return Fraction(int(man)) * Fraction(2) ** int(exp)


def _ends(x: arb) -> tuple[Fraction, Fraction]:
    return _frac(x.lower()), _frac(x.upper())


def _inside(v: Fraction, x: arb) -> bool:
    lo, hi = _ends(x)
    return lo <= v <= hi


def _points(x: arb) -> list[Fraction]:
    lo, hi = _ends(x)
    return [lo, hi, (lo + hi) / 2, lo + (hi - lo) / 3]


@settings(max_examples=300, **SETTINGS)
@given(ma=_mid, ra=_rad, mb=_mid, rb=_rad)
def test_fast_mul_sq_contain_the_exact_results_and_are_tight(ma, ra, mb, rb):
    a, b = arb(ma, ra), arb(mb, rb)
    p, s = fast.mul(a, b), fast.sq(a)
    for x in _points(a):
        assert _inside(x * x, s)
        for y in _points(b):
            assert _inside(x * y, p)
    ref_p, ref_s = rg.mul(a, b), rg.sq(a)
    # no wider than the endpoint rules (up to the 30-bit radius of a ball)
    for got, ref in ((p, ref_p), (s, ref_s)):
        (lo, hi), (rlo, rhi) = _ends(got), _ends(ref)
        slack = (rhi - rlo) * Fraction(1, 2 ** 20) + Fraction(1, 10 ** 300)
        assert rlo - slack <= lo and hi <= rhi + slack


@settings(max_examples=200, **SETTINGS)
@given(ma=_mid, ra=_rad, mb=_mid, rb=_rad)
def test_fast_div_and_tanh_contain_the_exact_results(ma, ra, mb, rb):
    a, b = arb(ma, ra), arb(mb, rb)
    q, t = fast.div(a, b), fast.tanh(a)
    lo_b, hi_b = _ends(b)
    if lo_b <= 0 <= hi_b:
        assert not q.is_finite()
    else:
        for x in _points(a):
            for y in _points(b):
                assert _inside(x / y, q)
    for x in _points(a):
        with_prec = (arb(x.numerator) / x.denominator).tanh()
        assert t.overlaps(with_prec) and t.upper() >= with_prec.lower()


def test_non_finite_balls_stay_non_finite():
    whole, nan = arb(0, float("inf")), arb("nan")
    for f in (fast.mul, fast.div):
        for x, y in ((arb(0), whole), (whole, arb(2)), (nan, arb(1)), (arb(1), nan)):
            assert not (f(x, y) < 0) and not (f(x, y) > 0)
    for f in (fast.sq, fast.tanh):
        assert not f(nan).is_finite() or not (f(nan) < 0)


def _programs():
    x = ca.SX.sym("x", 3)
    fs = [x[0] * x[1] - x[2] ** 2 + 3 * x[0] / (2 + x[1] ** 2),
          ca.tanh(x[0] * x[2]) * x[1] + ca.sin(x[1]) - ca.exp(0.3 * x[2]),
          ca.fabs(x[0] - x[1]) + ca.sqrt(1 + x[2] ** 2) * x[0]]
    return x, [compile_function(ca.Function("f", [x], [f, ca.gradient(f, x)])) for f in fs], \
        [ca.Function("p", [x], [f]) for f in fs]


@settings(max_examples=40, **SETTINGS)
@given(seed=st.integers(0, 10 ** 6), log_w=st.sampled_from([-8, -3, -1, 0]))
def test_arb_eval_encloses_sampled_values_and_flags_the_same_kinks(seed, log_w):
    rng = np.random.default_rng(seed)
    _, progs, points = _programs()
    c = rng.uniform(-2, 2, 3)
    w = 10.0 ** log_w * rng.uniform(0.1, 1, 3)
    lo, hi = c - w, c + w
    box = [rg.to_arb(a, b) for a, b in zip(lo, hi)]
    for prog, f in zip(progs, points):
        (val, grad), kinks = ArbEval.of(prog, checks="kinks")([box])
        _, ref_kinks = prog.rigorous_kinks([list(zip(lo, hi))])
        assert kinks == ref_kinks
        (val0,), _ = ArbEval.of(prog, [0])([box])
        assert val0[0].overlaps(val[0])
        for p in rng.uniform(lo, hi, (30, 3)):
            v = float(f(p))
            tol = 1e-12 * (1 + abs(v))
            assert val[0].lower() - tol <= v <= val[0].upper() + tol


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10 ** 6), scale=st.sampled_from([0.3, 1.0, 3.0]),
       log_width=st.sampled_from([-6, -2, -1, 0]), m=st.sampled_from([1, 2]))
def test_arb_network_hessian_contains_the_true_one_and_is_tight(seed, scale, log_width, m):
    n = 3
    rng, factor, f = network_derivatives(seed, scale, m, n)
    c = rng.uniform(-2, 2, n)
    w = 10.0 ** log_width * rng.uniform(0.1, 1, n)
    net = NetworkArb(factor)
    U, Ju, tape, _ = network_tape(net, [rg.to_arb(a, b) for a, b in zip(c - w, c + w)])
    Tu = [network_curvature(net, tape, [arb(int(j == k)) for j in range(m)], n)
          for k in range(m)]
    # weights that are balls (d goal/du over a box): sum_k w_k T_k for every w in them
    wlo = rng.normal(size=m)
    whi = wlo + rng.uniform(0, 2, m)
    C = network_curvature(net, tape, [rg.to_arb(a, b) for a, b in zip(wlo, whi)], n)
    (ulo, uhi), (Jlo, Jhi), (Tlo, Thi), _ = nh.enclose2(factor, (c - w)[None], (c + w)[None])
    for p in c - w + 2 * w * rng.uniform(size=(20, n)):
        vals = [np.asarray(v) for v in f(p)]
        tol = 1e-12
        for k in range(m):
            assert U[k].lower() - tol <= vals[0].ravel()[k] <= U[k].upper() + tol
            for i in range(n):
                assert Ju[k][i].lower() - tol <= vals[1][k, i] <= Ju[k][i].upper() + tol
                for j in range(n):
                    t = vals[2 + k][i, j]
                    assert Tu[k][i][j].lower() - tol <= t <= Tu[k][i][j].upper() + tol
        for wt in np.concatenate([[wlo, whi], rng.uniform(wlo, whi, (4, m))]):
            S = sum(wt[k] * vals[2 + k] for k in range(m))
            for i in range(n):
                for j in range(n):
                    assert C[i][j].lower() - 1e-11 <= S[i, j] <= C[i][j].upper() + 1e-11
    for k in range(m):   # the adjoint's dependencies differ from the float forward mode's:
        # per entry it is 0.7-1.8x as wide, in total at most 1.53x (measured); see also
        # test_arb_network_hessian_is_as_tight_as_the_float_one_on_small_boxes
        width = sum(float(Tu[k][i][j].upper() - Tu[k][i][j].lower())
                    for i in range(n) for j in range(n))
        assert width <= 1.6 * float(np.sum(Thi[0, k] - Tlo[0, k])) + 1e-12


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10 ** 6), log_width=st.sampled_from([-300, -6, -2, 0]),
       m=st.sampled_from([1, 2]))
def test_arb_network_vjp_contains_the_true_one(seed, log_width, m):
    """``NetworkArb.vjp`` (the adjoint gradient the second-order bound takes at its point)
    contains ``w^T du/dx`` for every point of the box and every ``w`` of the weight balls,
    and at a point it overlaps the forward Jacobian's ``w^T Ju``."""
    n = 3
    rng, factor, f = network_derivatives(seed, 1.0, m, n)
    net = NetworkArb(factor)
    c = rng.uniform(-2, 2, n)
    w = 10.0 ** log_width * rng.uniform(0.1, 1, n)
    wlo = rng.normal(size=m)
    whi = wlo + rng.uniform(0, 1, m)
    u, tape = net.value_tape([rg.to_arb(a, b) for a, b in zip(c - w, c + w)])
    g = net.vjp(tape, [rg.to_arb(a, b) for a, b in zip(wlo, whi)])
    for p in np.concatenate([c[None], c - w + 2 * w * rng.uniform(size=(10, n))]):
        vals = [np.asarray(v) for v in f(p)]
        for k in range(m):
            assert u[k].lower() - 1e-12 <= vals[0].ravel()[k] <= u[k].upper() + 1e-12
        for wt in np.concatenate([[wlo, whi], rng.uniform(wlo, whi, (3, m))]):
            true = wt @ vals[1]
            for i in range(n):
                assert g[i].lower() - 1e-11 <= true[i] <= g[i].upper() + 1e-11
    point = [arb(float(v)) for v in c]
    _, Ju, _ = net.enclose_balls(point)
    wp = [arb(float(v)) for v in wlo]
    ref = [sum((wp[k] * Ju[k][i] for k in range(m)), arb(0)) for i in range(n)]
    assert all(a.overlaps(b) for a, b in zip(net.vjp(net.value_tape(point)[1], wp), ref))


def test_arb_network_hessian_is_as_tight_as_the_float_one_on_small_boxes():
    """Over 30 random networks on boxes of half width up to 1e-2 (where the re-check proves
    boxes), the median total width of the adjoint ``u_k''`` is within 5 % of the float
    forward-mode enclosure's (measured: 0.997; the forward arb recursion it replaced was
    1.000, at 4.6x the cost on the quadrotor's network)."""
    ratios = []
    for seed in range(30):
        rng, factor, _ = network_derivatives(seed, [0.3, 1.0, 3.0][seed % 3], 2, 3)
        c = rng.uniform(-2, 2, 3)
        w = 1e-2 * rng.uniform(0.1, 1, 3)
        net = NetworkArb(factor)
        _, _, tape, _ = network_tape(net, [rg.to_arb(a, b) for a, b in zip(c - w, c + w)])
        _, _, (Tlo, Thi), _ = nh.enclose2(factor, (c - w)[None], (c + w)[None])
        for k in range(2):
            T = network_curvature(net, tape, [arb(int(j == k)) for j in range(2)], 3)
            width = sum(float(e.upper() - e.lower()) for row in T for e in row)
            ratios.append(width / float(np.sum(Thi[0, k] - Tlo[0, k])))
    assert np.median(ratios) <= 1.05


@settings(max_examples=60, **SETTINGS)
@given(lo=st.floats(-30, 30), width=st.floats(0, 30))
def test_arb_tanh_second_derivative_rule(lo, width):
    z = np.linspace(lo, lo + width, 2001)
    t = np.tanh(z)
    dd = -2 * t * (1 - t * t)
    ball = _tanh_dd(rg.to_arb(np.tanh(lo), np.tanh(lo + width)))
    assert float(ball.lower()) <= dd.min() + 1e-15 and dd.max() - 1e-15 <= float(ball.upper())


def _lying(kind: str, seed: int = 0):
    """A ``Triage.plan`` that claims, on every box, a random test (``kind='prove'``) or that
    the box misses the region (``kind='outside'``)."""
    real = recheck_triage.Triage.plan
    rng = np.random.default_rng(seed)
    tests = [recheck_triage.NAIVE, recheck_triage.MEAN_VALUE, recheck_triage.SECOND_C,
             recheck_triage.SECOND_X1]

    def plan(self, lo, hi):
        p = real(self, lo, hi)
        if kind == "outside":
            p.outside = np.ones(len(lo), bool)
        else:
            p.test = [tests[k] for k in rng.integers(0, len(tests), len(lo))]
            for i, h in enumerate(p.hint):
                if h is None and self.second is not None:
                    p.hint[i] = self.second.hints(lo[i:i + 1], hi[i:i + 1])[0]
        return p
    return plan


@pytest.mark.parametrize("kind", ["prove", "outside"])
def test_a_lying_triage_never_proves_a_violated_band_query(kind, monkeypatch):
    """The 3-state band query with a real violation (test_second_order.py): with every box
    claimed provable, or claimed outside the region, arb still decides: no proof."""
    rng = np.random.default_rng(3)
    x, band, goal, p, _ = _band_problem(rng, 3)
    q = Query("lie", x, goal, ((-2.0 * np.ones(3), 2.0 * np.ones(3)),), band_sx=band)
    monkeypatch.setattr(recheck_triage.Triage, "plan", _lying(kind))
    r = recheck_query(q, max_boxes=400)
    assert not r.ok
    if r.outcome == "counterexample":
        assert r.value is not None and not r.value < 0


def test_a_lying_triage_never_proves_a_violated_network_query(monkeypatch):
    """The same for a factored network query (chain mode of the second-order test): a band
    through a point ``p`` where ``goal(p) > 0``."""
    rng = np.random.default_rng(11)
    n = 3
    x, u, factor, goal_xu, goal, _, _ = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    d = rng.normal(size=n)
    p = d / np.linalg.norm(d)
    shift = -float(ca.Function("g", [x], [goal])(p)) + 1e-3
    q = Query("lie", x, goal + shift, ((p - 0.3, p + 0.3),), band_sx=ca.sumsqr(x) - 1.0,
              factor=factor, u=u, goal_xu_sx=goal_xu + shift)
    assert not recheck_query(q, max_boxes=300).ok
    monkeypatch.setattr(recheck_triage.Triage, "plan", _lying("prove", 1))
    assert not recheck_query(q, max_boxes=300).ok


@pytest.fixture(scope="module")
def hi_ord_4(tmp_path_factory):
    path = tmp_path_factory.mktemp("recheckfast") / "hi_ord_4.json"
    model = MODELS / "benchmarks/hi_ord_4.yaml"
    assert symbarrier.verify(model, certificate=path).safe
    return model, path, json.loads(path.read_text())


def _tampered(tmp_path, data, change) -> Certificate:
    doc = json.loads(json.dumps(data))
    change(doc)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(doc))
    return Certificate.load(path)


def test_hi_ord_4_rechecks_and_a_lying_triage_does_not_change_that(hi_ord_4, monkeypatch):
    from symbarrier.api import model_spec
    model, path, _ = hi_ord_4
    spec = model_spec(model)
    assert recheck_certificate(spec, Certificate.load(path)).ok
    monkeypatch.setattr(recheck_triage.Triage, "plan", _lying("outside"))
    assert recheck_certificate(spec, Certificate.load(path)).ok    # arb falls back


@pytest.mark.parametrize("what", ["level", "lie"])
def test_wrong_hi_ord_4_certificates_are_not_re_proved(hi_ord_4, tmp_path, what):
    """A level that does not separate (raised until ``{W <= l}`` reaches the unsafe set),
    and a ``W`` whose Lie condition fails (its largest quadratic coefficient scaled)."""
    from symbarrier.api import model_spec
    model, _, data = hi_ord_4
    spec = model_spec(model)
    if what == "level":
        cert = _tampered(tmp_path, data, lambda d: d.__setitem__("level", d["level"] * 50))
    else:
        def change(d):
            g = d["generator"]
            c = g["coefficients"]
            k = int(np.argmax(np.abs(c)))
            c[k] = -c[k]
            g["expression"] = " + ".join(
                f"({v!r})*" + "*".join(f"{name}^{e}" for name, e in zip(d["states"], mon) if e)
                for v, mon in zip(c, g["monomials"]))
        cert = _tampered(tmp_path, data, change)
    report = recheck_certificate(spec, cert, max_boxes=20000, seconds=60)
    assert not report.ok
    bad = [r for r in report.results if r.outcome == "counterexample"]
    assert bad and all(r.value is not None and not r.value < 0 for r in bad)


@pytest.fixture()
def eager_workers(monkeypatch):
    monkeypatch.setattr(recheck_parallel, "HANDOFF_S", 0.0)
    monkeypatch.setattr(recheck_parallel, "CHUNKS_PER_WORKER", 1)


def test_two_workers_prove_the_same_cover_and_find_the_same_violation(eager_workers):
    """``workers=2``: the Dubins Lie query (first-order forms) proved with every box
    accounted for (the same boxes as one worker), and the violated band query not proved."""
    from symbarrier.api import model_spec
    from symbarrier.conditions.from_certificate import certificate_queries
    model = MODELS / "dubins/dubins_tansig_10.yaml"
    spec = model_spec(model)
    cert = symbarrier.verify(model)
    q = [q for q in certificate_queries(spec, cert) if q.name == "lie"][0]
    one, two = recheck_query(q), recheck_query(q, workers=2)
    assert one.ok and two.ok and one.boxes == two.boxes
    rng = np.random.default_rng(3)
    x, band, goal, _, _ = _band_problem(rng, 3)
    bad = Query("lie", x, goal, ((-2.0 * np.ones(3), 2.0 * np.ones(3)),), band_sx=band)
    assert not recheck_query(bad, max_boxes=400, workers=2).ok


@pytest.mark.parametrize("tau", [-1e3, -1e-9, np.nan, np.inf, -np.inf, "shape"])
def test_arb_second_order_refuses_a_lying_multiplier(tau):
    """``G = goal - tau c >= goal`` on the region only for ``tau >= 0`` on ``c <= 0``: a
    negative (or non-finite, or mis-shaped) float hint proves nothing in arb, here on a box
    where ``goal = 1 + |x|^2 / 10 > 0`` everywhere (hostile review)."""
    from symbarrier.conditions.query import Query
    from symbarrier.system.sets import Ball
    from symbarrier.verifiers.second_order import SecondOrder
    n = 3
    x = ca.SX.sym("x", n)
    lo, hi = np.full(n, 0.5), np.full(n, 0.6)
    q = Query("q", x, 1.0 + 0.1 * ca.sumsqr(x), ((lo, hi),), (), (Ball(np.zeros(n), 0.1),))
    test = SecondOrder.of(q)
    assert test.kinds == ("le",)
    hint = np.array([1.0, 2.0]) if tau == "shape" else np.array([tau])
    assert not test.proves_arb(lo, hi, (hint, 0.5 * (lo + hi)))
    assert not test.proves_arb(lo, hi)          # the honest hint does not either


def test_a_valid_certificate_scaled_to_1e_300_is_not_refuted(hi_ord_4, tmp_path):
    """``W / 1e300`` with ``l / 1e300`` (and ``gamma / 1e300``) is the same barrier; the
    equilibrium ``x* = 0`` has ``|W - l| = 1e-300`` but is far from the level set, so it is
    no counterexample (hostile review: an absolute band tolerance called it one)."""
    from symbarrier.api import model_spec
    from symbarrier.conditions.query import near_band
    model, _, data = hi_ord_4
    scale = 1e-300

    def change(d):
        g = d["generator"]
        g["coefficients"] = [v * scale for v in g["coefficients"]]
        g["expression"] = " + ".join(
            f"({v!r})*" + "*".join(f"{name}^{e}" for name, e in zip(d["states"], mon) if e)
            for v, mon in zip(g["coefficients"], g["monomials"]))
        d["level"] *= scale
        d["gamma"] *= scale

    report = recheck_certificate(model_spec(model), _tampered(tmp_path, data, change),
                                 max_boxes=20000, seconds=60)
    assert not [r for r in report.results if r.outcome == "counterexample"]
    # the criterion itself: a distance in x, whatever the scale of the band
    X = np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + 1e-6, 0.0]])
    for s in (1.0, 1e-300, 1e300):
        b = s * (X[:, 0] ** 2 + X[:, 1] ** 2 - 1.0)
        g = s * 2.0 * X
        assert near_band(b, g, X, 1e-9).tolist() == [False, True, False]


def _hard_valid_query() -> Query:
    """``goal(x, u(x)) < 0`` with a 1e-15 margin at one point (a network term keeps it from
    being a quadratic the second-order test bounds exactly): many boxes, never refuted."""
    from symbarrier.system.sets import Ball

    from .test_second_order_network import _problem
    rng = np.random.default_rng(7)
    n, K = 3, 0.003
    x, u, factor, _, _, net, y = _problem(rng, n, ["tansig", "tanh", "purelin"], 1.0)
    d = rng.normal(size=n)
    p = d / np.linalg.norm(d)
    c = np.array([0.3, -0.2, 0.25]) * 0.01
    gxu = (ca.dot(ca.DM(c), x - ca.DM(p)) - K * ca.sumsqr(x - ca.DM(p)) - float(c @ c) / (4 * K)
           + 1e-3 * (ca.sin(3 * u[0]) - 1.0) - 1e-15)
    w = np.full(n, 1.6)
    lo, hi = p - w * np.array([0.3, 0.9, 0.6]), p + w * np.array([0.8, 0.2, 0.5])
    return Query("lie", x, ca.substitute(gxu, u, net.sx(y)), ((lo, hi),), (),
                 (Ball(p + 5.0, 0.5),), None, factor=factor, u=u, goal_xu_sx=gxu)


def test_time_limit_is_kept_with_stopped_workers(monkeypatch, eager_workers):
    """``workers=2`` with both workers frozen (SIGSTOP) after 0.5 s: the re-check still
    ends at its time limit, ``undecided``, instead of waiting for their tasks (hostile
    review: ``close`` waited for the running tasks)."""
    import os
    import signal
    import threading
    import time
    pools = []
    init = recheck_parallel._Pool.__init__

    def keep(self, w):
        init(self, w)
        pools.append(self)

    monkeypatch.setattr(recheck_parallel._Pool, "__init__", keep)
    q = _hard_valid_query()
    frozen = []

    def freeze():                       # as soon as the workers run
        for _ in range(500):
            pids = pools[-1].pids() if pools else []
            if pids:
                time.sleep(0.05)
                for pid in pids:
                    os.kill(pid, signal.SIGSTOP)
                    frozen.append(pid)
                return
            time.sleep(0.01)

    def thaw():                         # a regression fails the test instead of hanging it
        time.sleep(15.0)
        for pid in frozen:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    threading.Thread(target=freeze, daemon=True).start()
    threading.Thread(target=thaw, daemon=True).start()
    t0 = time.perf_counter()
    try:
        r = recheck_query(q, max_boxes=10 ** 7, seconds=2.0, workers=2)
    finally:
        for pid in frozen:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
    took = time.perf_counter() - t0
    if not frozen:
        pytest.skip("the re-check ended before the workers could be stopped")
    assert r.outcome == "undecided" and "time limit" in r.message
    assert took < 10.0, took
