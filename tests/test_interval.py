"""Soundness and tightness of the float64 interval rules (symbarrier.interval.core).

Every rule is checked against mpmath at 60 digits (symbarrier.interval.pointwise): for
random boxes and points inside them, the exact value must lie in the enclosure, and where
the op is undefined at a point the enclosure must be the whole line.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import symbarrier.interval as iv
from symbarrier.interval.pointwise import evaluate

INF = math.inf
MAX = np.finfo(float).max
EPS = np.finfo(float).eps
UNARY = sorted(n for n, k in iv.ARITY.items() if k == 1)
BINARY = sorted(n for n, k in iv.ARITY.items() if k == 2)
SETTINGS = dict(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# -- strategies ----------------------------------------------------------------------------


def _floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _near(centers, offsets=(0.0, 1e-300, 1e-16, 1e-12, 1e-7, 1e-3, 0.25)):
    def build(args):
        c, off, s, ulps = args
        v = c + s * off
        for _ in range(ulps):
            v = float(np.nextafter(v, s * INF))
        return v
    return st.tuples(st.sampled_from(centers), st.sampled_from(offsets),
                     st.sampled_from([-1.0, 1.0]), st.integers(0, 2)).map(build)


_PI_MULTIPLES = [k * math.pi / 2 for k in range(-8, 9)] + [1e6 * math.pi, 355.0, 710.0]
VALUES = {
    "any": _floats(-1e300, 1e300),
    "unit": _floats(-4.0, 4.0),
    "mid": _floats(-60.0, 60.0),
    "big": _floats(-1e6, 1e6),
    "tiny": _floats(-1e-300, 1e-300),
    "edge": _near([-1.0, 0.0, 1.0]),
    "int": st.integers(-6, 6).map(float),
    "pos": st.one_of(_floats(0.0, 1e300), st.integers(-300, 300).map(lambda e: 10.0 ** e)),
    "expo": _floats(-40.0, 40.0),
    "pi": _near(_PI_MULTIPLES, (0.0, 1e-15, 1e-9, 1e-4, 0.3)),
    "over": _floats(700.0, 720.0),
}


@st.composite
def interval(draw, regimes):
    """``(lo, hi)`` floats: two values, a point, a narrow box, or a half-infinite box."""
    vals = VALUES[draw(st.sampled_from(regimes))]
    a = draw(vals)
    kind = draw(st.sampled_from(["two", "two", "point", "narrow", "halfinf"]))
    if kind == "point":
        return a, a
    if kind == "narrow":
        w = draw(st.sampled_from([1e-15, 1e-9, 1e-4, 0.1])) * max(1.0, abs(a))
        return a, min(a + w, MAX)
    if kind == "halfinf":
        return (-INF, a) if draw(st.booleans()) else (a, INF)
    b = draw(vals)
    return min(a, b), max(a, b)


def points(lo: float, hi: float, ts) -> list[float]:
    """The finite endpoints and interior points ``lo + t (hi - lo)`` of ``[lo, hi]``."""
    flo, fhi = max(lo, -MAX), min(hi, MAX)
    out = [flo, fhi]
    for t in ts:
        x = flo / 2 + fhi / 2 + (t - 0.5) * (fhi / 2 - flo / 2) * 2
        out.append(min(max(x, flo), fhi))
    return out


def unit_ts(n=2):
    return st.lists(_floats(0.0, 1.0), min_size=n, max_size=n)


def _mpf(x: float):
    return mp.mpf(x)


def is_whole(lo, hi) -> bool:
    return lo == -INF and hi == INF


def assert_encloses(name, lo, hi, value, where):
    """``value`` (mpf, maybe NaN) lies in ``[lo, hi]``; NaN requires the whole line."""
    lo, hi = float(lo), float(hi)
    assert not (math.isnan(lo) or math.isnan(hi)), (name, where)
    if mp.isnan(value):
        assert is_whole(lo, hi), f"{name}{where}: undefined at point but got [{lo}, {hi}]"
    else:
        assert _mpf(lo) <= value <= _mpf(hi), \
            f"{name}{where}: {mp.nstr(value, 20)} not in [{lo!r}, {hi!r}]"


def as_arrays(boxes):
    lo = np.array([b[0] for b in boxes], dtype=float)
    hi = np.array([b[1] for b in boxes], dtype=float)
    return lo, hi


UNARY_REGIMES = {
    **{n: ["unit", "mid", "big", "tiny", "any", "edge"]
       for n in ("exp", "expm1", "sinh", "cosh", "tanh", "sigmoid", "erf")},
    **{n: ["unit", "edge", "pos", "tiny", "any"] for n in ("log", "log1p", "sqrt", "acosh")},
    **{n: ["edge", "unit", "tiny"] for n in ("asin", "acos", "atanh")},
    **{n: ["unit", "mid", "big", "any", "tiny", "pi", "edge"] for n in ("sin", "cos", "tan")},
}
DEFAULT_REGIMES = ["any", "unit", "tiny", "edge", "int", "big"]
BINARY_REGIMES = {
    "pow": (["unit", "edge", "pos", "int", "any"], ["int", "unit", "edge", "expo"]),
    "constpow": (["unit", "edge", "pos", "int"], ["int", "expo", "edge"]),
    "div": (DEFAULT_REGIMES, DEFAULT_REGIMES + ["over"]),
}


def regimes(name, arg=0):
    if name in BINARY_REGIMES:
        return BINARY_REGIMES[name][arg]
    return UNARY_REGIMES.get(name, DEFAULT_REGIMES)


# -- containment of every rule ---------------------------------------------------------------


@pytest.mark.parametrize("name", UNARY)
def test_unary_rule_encloses_mpmath(name):
    @settings(max_examples=70, **SETTINGS)
    @given(st.lists(st.tuples(interval(regimes(name)), unit_ts()), min_size=1, max_size=4))
    def check(cases):
        lo, hi = iv.RULES[name](as_arrays([c[0] for c in cases]))
        for k, ((a_lo, a_hi), ts) in enumerate(cases):
            for x in points(a_lo, a_hi, ts):
                assert_encloses(name, lo[k], hi[k], evaluate(name, x), (a_lo, a_hi, x))
    check()


@pytest.mark.parametrize("name", BINARY)
def test_binary_rule_encloses_mpmath(name):
    pair = st.tuples(interval(regimes(name, 0)), interval(regimes(name, 1)),
                     unit_ts(), unit_ts())

    @settings(max_examples=70, **SETTINGS)
    @given(st.lists(pair, min_size=1, max_size=4))
    def check(cases):
        a = as_arrays([c[0] for c in cases])
        b = as_arrays([c[1] for c in cases])
        lo, hi = iv.RULES[name](a, b)
        for k, (ia, ib, ta, tb) in enumerate(cases):
            for x, y in zip(points(*ia, ta), points(*ib, tb), strict=True):
                assert_encloses(name, lo[k], hi[k], evaluate(name, x, y), (ia, ib, x, y))
            x, y = points(*ia, ta)[0], points(*ib, tb)[1]        # a mixed corner
            assert_encloses(name, lo[k], hi[k], evaluate(name, x, y), (ia, ib, x, y))
    check()


@settings(max_examples=150, **SETTINGS)
@given(interval(["unit", "edge", "pos", "int"]), st.integers(-7, 9), unit_ts(3))
def test_pow_int_encloses_mpmath(box, n, ts):
    lo, hi = iv.pow_int(box, n)
    for x in points(*box, ts):
        assert_encloses("pow_int", lo, hi, evaluate("pow", x, float(n)), (box, n, x))


# -- random compositions -----------------------------------------------------------------------

_TREE_UNARY = [n for n in UNARY if n not in ("floor", "ceil", "sign")]


def _trees():
    leaves = st.one_of(st.sampled_from(["x", "y"]),
                       st.sampled_from([0.0, 0.5, -1.0, 2.0, 3.0, 1e-3]).map(lambda c: ("c", c)))
    return st.recursive(
        leaves,
        lambda kids: st.one_of(
            st.tuples(st.sampled_from(_TREE_UNARY), kids),
            st.tuples(st.sampled_from(BINARY), kids, kids)),
        max_leaves=6)


def eval_interval(tree, env):
    if isinstance(tree, str):
        return env[tree]
    if tree[0] == "c":
        return iv.const(tree[1])
    return iv.RULES[tree[0]](*[eval_interval(t, env) for t in tree[1:]])


def eval_point(tree, env):
    if isinstance(tree, str):
        return env[tree]
    if tree[0] == "c":
        return mp.mpf(tree[1])
    return evaluate(tree[0], *[eval_point(t, env) for t in tree[1:]])


@settings(max_examples=300, **SETTINGS)
@given(_trees(), interval(["unit", "edge", "tiny"]), interval(["unit", "mid", "int"]),
       unit_ts(), unit_ts())
def test_random_compositions_enclose_mpmath(tree, bx, by, tx, ty):
    lo, hi = eval_interval(tree, {"x": bx, "y": by})
    lo, hi = float(lo), float(hi)
    with mp.workdps(60):
        for x, y in zip(points(*bx, tx), points(*by, ty), strict=True):
            v = eval_point(tree, {"x": mp.mpf(x), "y": mp.mpf(y)})
            assert_encloses(str(tree), lo, hi, v, (bx, by, x, y))


# -- NaN never escapes, shapes, vectorization ---------------------------------------------------

_SPECIAL = [-INF, -MAX, -1e300, -710.0, -2.0, -1.0, -0.5, -1e-300, -0.0, 0.0, 5e-324, 0.5,
            1.0, 1.5707963267948966, 2.0, 3.0, 710.0, 1e300, MAX, INF]


def _special_boxes():
    lo, hi = np.meshgrid(_SPECIAL, _SPECIAL, indexing="ij")
    keep = lo <= hi
    lo, hi = lo[keep], hi[keep]
    return np.append(lo, [np.nan, 1.0, np.nan]), np.append(hi, [np.nan, np.nan, 1.0])


def test_no_nan_and_ordered_on_special_values():
    lo, hi = _special_boxes()
    n = lo.size
    for name in UNARY:
        r_lo, r_hi = iv.RULES[name]((lo, hi))
        assert not np.isnan(r_lo).any() and not np.isnan(r_hi).any(), name
        assert (r_lo <= r_hi).all(), name
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = (lo[i.ravel()], hi[i.ravel()]), (lo[j.ravel()], hi[j.ravel()])
    for name in BINARY:
        r_lo, r_hi = iv.RULES[name](a, b)
        assert not np.isnan(r_lo).any() and not np.isnan(r_hi).any(), name
        assert (r_lo <= r_hi).all(), name
    for n_ in (-3, -2, 0, 1, 2, 5):
        r_lo, r_hi = iv.pow_int((lo, hi), n_)
        assert not np.isnan(r_lo).any() and (r_lo <= r_hi).all()


def test_whole_input_gives_whole_output():
    whole = (np.array([-INF]), np.array([INF]))
    one = (np.array([1.0]), np.array([1.0]))
    boolean = {"lt", "le", "eq", "ne", "and_", "or_", "not_"}
    for name in UNARY + BINARY:
        args = [whole] if iv.ARITY[name] == 1 else [whole, one]
        lo, hi = iv.RULES[name](*args)
        if name == "or_":
            assert (lo[0], hi[0]) == (1.0, 1.0)      # ... || 1 is true
        elif name in boolean:
            assert (lo[0], hi[0]) == (0.0, 1.0), name
        elif name == "if_else_zero":
            assert (lo[0], hi[0]) == (0.0, 1.0)      # condition unknown: hull(x, 0)
        else:
            assert is_whole(lo[0], hi[0]), name
    assert is_whole(*iv.if_else_zero(one, whole))
    lo, hi = iv.if_else_zero(iv.const(0.0), whole)
    assert lo[0] == 0.0 and hi[0] == 0.0


@pytest.mark.parametrize("shape", [(7,), (5, 3), (2, 3, 4)])
def test_vectorized_matches_elementwise(shape):
    rng = np.random.default_rng(sum(shape))
    a0 = rng.choice([-3.0, -1.0, 0.0, 0.5, 2.0, 1e-300, 1e300], shape)
    a0 = a0 * rng.uniform(0.5, 1.5, shape)
    a = (a0, a0 + rng.choice([0.0, 1e-9, 0.3, 4.0], shape))
    b0 = rng.uniform(-2, 2, shape)
    b = (b0, b0 + rng.choice([0.0, 0.5, 3.0], shape))
    b_int = (np.round(b0), np.round(b0))
    for name in UNARY + BINARY:
        args = [a] if iv.ARITY[name] == 1 else [a, b_int if "pow" in name else b]
        lo, hi = iv.RULES[name](*args)
        assert lo.shape == shape and hi.shape == shape, name
        for idx in np.ndindex(shape):
            e_lo, e_hi = iv.RULES[name](*[(x[0][idx], x[1][idx]) for x in args])
            assert (e_lo, e_hi) == (lo[idx], hi[idx]), (name, idx)


def test_broadcasting_and_scalars():
    lo, hi = iv.mul((np.zeros((4, 1)), np.ones((4, 1))), (np.full(3, 2.0), np.full(3, 3.0)))
    assert lo.shape == (4, 3)
    lo, hi = iv.tanh((0.5, 0.7))
    assert isinstance(lo, np.ndarray) and lo.shape == ()
    assert iv.const(2.0) == (2.0, 2.0)
    assert iv.const(np.inf) == (MAX, INF) and is_whole(*iv.const(np.nan))
    assert iv.const(np.array([1.0, 2.0]))[0].tolist() == [1.0, 2.0]
    assert set(iv.RULES) == set(iv.ARITY) and len(iv.RULES) == 46


# -- tightness: the tests must be able to fail for looseness -----------------------------------

_MONO = ["exp", "log", "tanh", "atan", "sigmoid", "erf", "sinh", "asinh", "sqrt", "expm1",
         "log1p", "asin", "acos", "atanh", "acosh", "cosh", "sin", "cos", "tan"]


def _true_range(name, lo, hi):
    vals = [evaluate(name, x) for x in np.linspace(lo, hi, 5)]
    return min(vals), max(vals)


@pytest.mark.parametrize("name", _MONO)
def test_small_boxes_are_tight(name):
    @settings(max_examples=40, **SETTINGS)
    @given(_floats(0.05, 0.9), st.sampled_from([0.0, 1e-12, 1e-6, 1e-3]),
           st.sampled_from([-1.0, 1.0]))
    def check(c, w, s):
        c = (c + 1.5) if name == "acosh" else (c if name in ("log", "sqrt") else s * c)
        lo, hi = float(iv.RULES[name]((c, c + w))[0]), float(iv.RULES[name]((c, c + w))[1])
        t_lo, t_hi = _true_range(name, c, c + w)
        slack = 40 * EPS * float(max(abs(t_lo), abs(t_hi))) + 1e-300
        assert float(t_lo) - lo <= slack and hi - float(t_hi) <= slack, (name, c, w, lo, hi)
    check()


def test_named_tight_cases():
    assert iv.sin((1.5, 1.6))[1] == 1.0 and iv.cos((-0.1, 0.2))[1] == 1.0
    lo, hi = iv.sin((1e6, 1e6 + 1e-3))
    assert hi - lo < 1.1e-3
    lo, hi = iv.tanh((-INF, 0.0))
    assert lo == -1.0 and 0 <= hi < 1e-290
    lo, hi = iv.atan((0.0, INF))
    assert lo <= 0 and abs(hi - math.pi / 2) < 1e-15
    assert iv.exp((-INF, 0.0))[0] == 0.0
    assert iv.sq((-2.0, 3.0))[0] == 0.0 and iv.fabs((-2.0, 3.0)) == (0.0, 3.0)
    assert iv.pow_int((-2.0, 1.0), 2)[0] == 0.0
    lo, hi = iv.pow_int((-2.0, -1.0), 3)
    assert -8.0000001 < lo <= -8.0 and -1.0 <= hi < -0.9999999
    lo, hi = iv.pow((-2.0, -1.0), (3.0, 3.0))
    assert -8.0000001 < lo and hi < -0.9999999
    assert is_whole(*iv.pow((-2.0, -1.0), (2.5, 2.5)))
    assert is_whole(*iv.div((1.0, 2.0), (-1.0, 1.0))) and is_whole(*iv.log((0.0, 1.0)))
    assert is_whole(*iv.tan((1.5, 1.6))) and is_whole(*iv.sqrt((-1e-300, 1.0)))
    assert is_whole(*iv.mul((0.0, 0.0), (1.0, INF)))
    lo, hi = iv.mul((2.0, 3.0), (4.0, 5.0))
    assert 8 - 1e-14 < lo <= 8 and 15 <= hi < 15 + 1e-14
    lo, hi = iv.atan2((1.0, 1.0), (1.0, 1.0))
    assert hi - lo < 1e-14
    assert iv.lt((0.0, 1.0), (2.0, 3.0)) == (1.0, 1.0)
    assert iv.lt((0.0, 2.0), (1.0, 3.0)) == (0.0, 1.0)
    assert iv.lt((2.0, 3.0), (0.0, 2.0)) == (0.0, 0.0)


@settings(max_examples=200, **SETTINGS)
@given(st.sampled_from(UNARY), _floats(-50, 50))
def test_point_intervals_are_narrow(name, x):
    lo, hi = iv.RULES[name]((x, x))
    if not is_whole(lo, hi):
        v = float(evaluate(name, x))
        assert hi - lo <= 64 * EPS * abs(v) + 1e-290, (name, x, lo, hi)


# -- huge trig arguments (issue 11, item 7a) ------------------------------------------------


_NP_SIN = np.sin


def _libm_wrong_sin(x):
    """A stand-in for an inaccurate libm: sin values ~1e5 ulp off (glibc's large-|x| case)."""
    return _NP_SIN(x) * (1 - 1e5 * EPS)


@settings(max_examples=300, **SETTINGS)
@given(st.sampled_from(["sin", "cos", "tan"]),
       st.integers(0, 308).map(lambda e: 10.0 ** e), st.floats(0.5, 1.0),
       st.sampled_from([1.0, -1.0]), st.sampled_from([0, 1, 3, 1 << 20]))
def test_huge_trig_arguments_enclose_mpmath(name, scale, frac, sign, ulps):
    """Degenerate and few-ulp boxes at magnitudes up to 1e308, against mpmath at 60 digits."""
    lo = sign * scale * frac
    hi = float(lo)
    for _ in range(min(ulps, 3)):
        hi = float(np.nextafter(hi, INF))
    if ulps == 1 << 20:
        hi = lo + abs(lo) * 1e-10
    rlo, rhi = iv.RULES[name]((np.array([lo]), np.array([hi])))
    for x in (lo, hi, 0.5 * (lo + hi)):
        assert_encloses(name, rlo[0], rhi[0], evaluate(name, x), f"({x!r})")


def test_huge_trig_arguments_do_not_trust_libm(monkeypatch):
    """Beyond HUGE the rule must not depend on libm at all (a wrong libm cannot shrink it)."""
    from symbarrier.interval import trig
    x = np.array([1.5e14, -3e15, 2.0 ** 30])
    monkeypatch.setattr(trig.np, "sin", _libm_wrong_sin)
    lo, hi = trig.sin((x, x))
    assert np.all(lo == -1.0) and np.all(hi == 1.0)
    lo, hi = trig.tan((x, x))
    assert np.all(lo == -INF) and np.all(hi == INF)
    small = np.array([0.7, 1e8])          # below the threshold the enclosure stays tight
    lo, hi = iv.cos((small, small))
    assert np.all(hi - lo < 1e-14)
