"""The fast paths of the arb backend against the slow reference code they replaced.

``pack`` (exact sum tried at ``prec + 64`` bits, inlined ``_room``/``_span``), ``ends``
(lower/upper once), ``mul`` by sign cases and the per-Program compiled arb plan must give
the SAME balls as the reference code, and contain exact rational point evaluations.
"""

from __future__ import annotations

import math
import pickle
from fractions import Fraction

import casadi as ca
from flint import arb, ctx
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.graph import program as prog_mod
from symbarrier.graph.program import compile_function
from symbarrier.interval import _arb_arith as A
from symbarrier.interval import _arb_base as B
from symbarrier.interval import rigorous as rg

SETTINGS = settings(max_examples=400, deadline=None, derandomize=True)


# -- the reference code (the implementation before the fast paths) ------------------------
def _room_ref(f: float, below: bool) -> float:
    d = [f - e for e in (-1.0, 0.0, 1.0) if e <= f] if below else \
        [e - f for e in (-1.0, 0.0, 1.0) if e >= f]
    return min(d, default=math.inf)


def _pack_ref(lo: arb, hi: arb) -> arb:
    if not (lo.is_finite() and hi.is_finite()):
        return B.WHOLE
    lo, hi = lo.lower(), hi.upper()
    if lo < -B.MAX or hi > B.MAX:
        return B.WHOLE
    if lo == hi:
        return lo
    r = arb(0, (hi - lo).upper()).nonnegative_part()
    keep_lo = _room_ref(float(lo), True) <= _room_ref(float(hi), False)
    end = lo if keep_lo else -hi
    bits = B._span(end, r.mid())
    if bits > B.MAX_PACK_BITS:
        if lo >= 0:
            return arb(0, hi).nonnegative_part()
        if hi <= 0:
            return -arb(0, -lo).nonnegative_part()
        bits = ctx.prec
    with ctx.workprec(max(bits, ctx.prec)):
        return end + r if keep_lo else -(end + r)


def _ends_ref(x: arb):
    return None if B.is_whole(x) else (x.lower(), x.upper())


def _same(a: arb, b: arb) -> bool:
    """The same ball (midpoint and radius), or both non-finite."""
    if not (a.is_finite() and b.is_finite()):
        return not a.is_finite() and not b.is_finite()
    return a.mid() == b.mid() and a.rad() == b.rad()


def _frac(x: arb) -> Fraction:
    """An exact arb as a Fraction."""
    man, exp = x.man_exp()
    man, exp = int(man), int(exp)
    return Fraction(man) * 2 ** exp if exp >= 0 else Fraction(man, 2 ** -exp)


# -- endpoints: doubles of every size, exact edges, 128-bit values, huge exponents ----------
_doubles = st.floats(allow_nan=False, allow_infinity=False).map(arb)
_edges = st.sampled_from([-1.0, 0.0, 1.0, -0.0, 0.5, -0.5, 2.0 ** -1074, -(2.0 ** -1074),
                          B._DBL_MAX, -B._DBL_MAX]).map(arb)
_fine = st.tuples(st.integers(-10 ** 40, 10 ** 40), st.integers(1, 10 ** 40),
                  st.integers(-1100, 1100)).map(
    lambda t: ((arb(t[0]) / t[1]) * arb(2) ** t[2]).lower())
_near_edge = st.tuples(st.sampled_from([-1, 0, 1]), st.integers(1, 120),   # exact at 128 bits
                       st.booleans()).map(
    lambda t: arb(t[0]) + (arb(2) ** -t[1] if t[2] else -(arb(2) ** -t[1])))
ENDPOINT = st.one_of(_doubles, _edges, _fine, _near_edge)


@st.composite
def exact_pairs(draw):
    a, b = draw(ENDPOINT), draw(ENDPOINT)
    return (a, b) if a <= b else (b, a)


@SETTINGS
@given(exact_pairs())
def test_pack_equals_reference_and_keeps_contract(pair):
    lo, hi = pair
    fast, ref = B.pack(lo, hi), _pack_ref(lo, hi)
    assert _same(fast, ref), (lo, hi, fast, ref)
    if fast.is_finite():
        assert fast.lower() <= lo and fast.upper() >= hi          # contains [lo, hi]
        assert fast.lower() == lo or fast.upper() == hi            # one endpoint exact


@SETTINGS
@given(st.one_of(st.floats(allow_nan=False), st.sampled_from([-1.0, 0.0, 1.0, -0.0])))
def test_room_equals_reference(f):
    assert B._room_below(f) == _room_ref(f, True)
    assert B._room_above(f) == _room_ref(f, False)
    assert B._room(arb(f), True) == _room_ref(f, True) if math.isfinite(f) else True


@SETTINGS
@given(ENDPOINT, ENDPOINT)
def test_span2_equals_span(x, y):
    assert B._span2(x, y) == B._span(x, y)


_balls = st.one_of(exact_pairs().map(lambda p: B.pack(*p)), st.just(B.WHOLE),
                   ENDPOINT, st.floats(allow_nan=False).map(float))


@SETTINGS
@given(_balls)
def test_ends_equals_reference(x):
    fast, ref = B.ends(x), _ends_ref(B.as_arb(x))
    assert (fast is None) == (ref is None)
    if fast is not None:
        assert fast[0] == ref[0] and fast[1] == ref[1]


def _points(lo: arb, hi: arb) -> list[Fraction]:
    fl, fh = _frac(lo), _frac(hi)
    return [fl, fh, (fl + fh) / 2, fl + (fh - fl) / 3, Fraction(0) if fl <= 0 <= fh else fl]


@SETTINGS
@given(exact_pairs(), exact_pairs())
def test_mul_sign_cases_equal_four_corners(pa, pb):
    a, b = B.pack(*pa), B.pack(*pb)
    fast, ref = A.mul(a, b), A._mul_ref(a, b)
    assert _same(fast, ref), (a, b, fast, ref)
    ea, eb = B.ends(a), B.ends(b)
    if fast.is_finite() and ea is not None and eb is not None:
        lo, hi = _frac(fast.lower()), _frac(fast.upper())
        for x in _points(*ea):
            for y in _points(*eb):
                assert lo <= x * y <= hi


@SETTINGS
@given(exact_pairs(), exact_pairs())
def test_mul_ends_are_the_extreme_corners(pa, pb):
    """On exact (unpacked) endpoints: the two products chosen are the true min and max."""
    (al, ah), (bl, bh) = pa, pb
    lo, hi = A._mul_ends(al, ah, bl, bh)
    corners = [_frac(x) * _frac(y) for x in (al, ah) for y in (bl, bh)]
    assert _frac(lo) <= min(corners) and max(corners) <= _frac(hi)
    # and not looser than rounding the true extreme corner outward at ctx.prec
    assert lo >= B.amin(*[(x * y).lower() for x in (al, ah) for y in (bl, bh)])
    assert hi <= B.amax(*[(x * y).upper() for x in (al, ah) for y in (bl, bh)])


# -- the compiled per-Program plan ----------------------------------------------------------
def _program():
    x = ca.SX.sym("x", 3)
    h = ca.tanh(0.3 * x[0] - 1.7 * x[1] + 0.1) * x[2] + x[0] * x[0] - 1e-300 * x[1]
    g = ca.sqrt(ca.fabs(h) + 1) + 3.0 * h - x[2] / 7.0
    return compile_function(ca.Function("f", [x], [ca.vertcat(h, g)])), ca.Function(
        "f", [x], [ca.vertcat(h, g)])


def _values_ref(p, boxes):
    """The interpreter loop before the plan (constants and forms rebuilt per call)."""
    vals = [None] * p.n_rows
    for row, i, e in p.inputs:
        vals[row] = rg.to_arb(*boxes[i][e])
    for row, value in p.consts:
        vals[row] = rg.const(value)
    for step in p.steps:
        if isinstance(step, prog_mod._OpGroup):
            rule = rg.RULES[step.rule]
            for k, row in enumerate(step.out):
                vals[row] = rule(*[vals[a] for a in step.args[:, k]])
        else:
            for row in step.out:
                f = p.forms[row]
                acc = rg.const(f.c0) + arb(0, f.e0)
                for d, a in f.terms.items():
                    v = vals[p.index[d]]
                    acc = acc + rg.const(a) * v
                    e = f.errs.get(d, 0.0)
                    if e:
                        acc = acc + arb(0, e) * v
                vals[row] = acc
    return vals


PROG, FUN = _program()
_coord = st.tuples(st.floats(-3, 3), st.floats(0, 2)).map(lambda t: (t[0], t[0] + t[1]))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(_coord, min_size=3, max_size=3), st.floats(0, 1))
def test_plan_equals_reference_and_encloses(box, t):
    fast = PROG._rigorous_values([box])
    ref = _values_ref(PROG, [box])
    assert len(fast) == len(ref)
    assert all(_same(a, b) for a, b in zip(fast, ref))
    outs = PROG.rigorous([box])[0]
    point = [lo + t * (hi - lo) for lo, hi in box]
    for ball, y in zip(outs, FUN(point).full().ravel()):
        lo, hi = rg.from_arb(ball)
        assert lo - 1e-9 * (1 + abs(y)) <= y <= hi + 1e-9 * (1 + abs(y))


def test_plan_compiled_once_and_program_still_pickles():
    p, _ = _program()
    p._rigorous_values([[(0.0, 1.0)] * 3])
    plan = prog_mod._ARB_PLANS[p]
    p._rigorous_values([[(0.0, 2.0)] * 3])
    assert prog_mod._ARB_PLANS[p] is plan
    q = pickle.loads(pickle.dumps(p))            # arbs do not pickle: the plan stays outside
    assert q not in prog_mod._ARB_PLANS
    assert _same(q.rigorous([[(0.0, 1.0)] * 3])[0][1], p.rigorous([[(0.0, 1.0)] * 3])[0][1])


@SETTINGS
@given(exact_pairs(), exact_pairs())
def test_add_sub_sq_via_pack_exact_equal_pack(pa, pb):
    """``pack_exact`` in add/sub/sq gives the balls ``pack`` gives, containing the exact
    rational sums, differences and squares at sample points."""
    a, b = B.pack(*pa), B.pack(*pb)
    ea, eb = B.ends(a), B.ends(b)
    if ea is None or eb is None:
        assert not A.add(a, b).is_finite() and not A.sub(a, b).is_finite()
        if ea is None:
            assert not A.sq(a).is_finite()
        return
    assert _same(A.add(a, b), B.pack((ea[0] + eb[0]).lower(), (ea[1] + eb[1]).upper()))
    assert _same(A.sub(a, b), B.pack((ea[0] - eb[1]).lower(), (ea[1] - eb[0]).upper()))
    mig, mag = A._mig_mag(*ea)
    assert _same(A.sq(a), B.pack((mig * mig).lower().max(B.ZERO), (mag * mag).upper()))
    for f, op in ((A.add, lambda x, y: x + y), (A.sub, lambda x, y: x - y),
                  (lambda x, _: A.sq(x), lambda x, _: x * x)):
        r = f(a, b)
        if r.is_finite():
            lo, hi = _frac(r.lower()), _frac(r.upper())
            assert all(lo <= op(x, y) <= hi for x in _points(*ea) for y in _points(*eb))
