"""The rigorous arb backend (symbarrier.interval.rigorous) against mpmath and the float core."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from flint import arb, ctx
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier.interval as iv
import symbarrier.interval.rigorous as rg
from symbarrier.interval.pointwise import evaluate

try:
    from .test_interval import (
        BINARY,
        SETTINGS,
        UNARY,
        _floats,
        _trees,
        eval_point,
        interval,
        is_whole,
        points,
        regimes,
        unit_ts,
    )
except ImportError:  # tests/ not a package
    from test_interval import (
        BINARY,
        SETTINGS,
        UNARY,
        _floats,
        _trees,
        eval_point,
        interval,
        is_whole,
        points,
        regimes,
        unit_ts,
    )

INF = math.inf
MAX = np.finfo(float).max


def exact_mpf(v: arb):
    """An exact arb (a bound) as an mpf."""
    man, exp = v.man_exp()
    with mp.workprec(max(64, int(man).bit_length() + 8)):
        return mp.mpf((int(man), int(exp)))


def ball_encloses(name, ball, value, where):
    """``value`` lies in ``ball``; an undefined value requires a whole ball."""
    if rg.is_whole(ball):
        return
    assert not mp.isnan(value), f"{name}{where}: undefined at point but got {ball}"
    lo, hi = exact_mpf(ball.lower()), exact_mpf(ball.upper())
    assert lo <= value <= hi, f"{name}{where}: {mp.nstr(value, 30)} not in {ball}"


def float_encloses(lo, hi, value) -> bool:
    lo, hi = float(lo), float(hi)
    return is_whole(lo, hi) if mp.isnan(value) else mp.mpf(lo) <= value <= mp.mpf(hi)


# -- containment, and agreement with the float core ------------------------------------------


@pytest.mark.parametrize("name", UNARY)
def test_unary_rigorous_encloses_mpmath_and_core(name):
    @settings(max_examples=40, **SETTINGS)
    @given(interval(regimes(name)), unit_ts(3))
    def check(box, ts):
        ball = rg.RULES[name](rg.to_arb(*box))
        c_lo, c_hi = iv.RULES[name](box)
        for x in points(*box, ts):
            v = evaluate(name, x)
            ball_encloses(name, ball, v, (box, x))
            assert float_encloses(c_lo, c_hi, v), (name, box, x)
    check()


@pytest.mark.parametrize("name", BINARY)
def test_binary_rigorous_encloses_mpmath_and_core(name):
    @settings(max_examples=40, **SETTINGS)
    @given(interval(regimes(name, 0)), interval(regimes(name, 1)), unit_ts(3), unit_ts(3))
    def check(ba, bb, ta, tb):
        ball = rg.RULES[name](rg.to_arb(*ba), rg.to_arb(*bb))
        c_lo, c_hi = iv.RULES[name](ba, bb)
        for x, y in zip(points(*ba, ta), points(*bb, tb), strict=True):
            v = evaluate(name, x, y)
            ball_encloses(name, ball, v, (ba, bb, x, y))
            assert float_encloses(c_lo, c_hi, v), (name, ba, bb, x, y)
    check()


@settings(max_examples=100, **SETTINGS)
@given(interval(["unit", "edge", "pos", "int"]), st.integers(-7, 9), unit_ts(3))
def test_pow_int_rigorous(box, n, ts):
    ball = rg.pow_int(rg.to_arb(*box), n)
    for x in points(*box, ts):
        ball_encloses("pow_int", ball, evaluate("pow", x, float(n)), (box, n, x))


def eval_arb(tree, env):
    if isinstance(tree, str):
        return env[tree]
    if tree[0] == "c":
        return rg.const(tree[1])
    return rg.RULES[tree[0]](*[eval_arb(t, env) for t in tree[1:]])


@settings(max_examples=200, **SETTINGS)
@given(_trees(), interval(["unit", "edge", "tiny"]), interval(["unit", "mid", "int"]),
       unit_ts(), unit_ts())
def test_random_compositions_rigorous(tree, bx, by, tx, ty):
    ball = eval_arb(tree, {"x": rg.to_arb(*bx), "y": rg.to_arb(*by)})
    for x, y in zip(points(*bx, tx), points(*by, ty), strict=True):
        v = eval_point(tree, {"x": mp.mpf(x), "y": mp.mpf(y)})
        ball_encloses(str(tree), ball, v, (bx, by, x, y))


# -- conversions ---------------------------------------------------------------------------


@settings(max_examples=300, **SETTINGS)
@given(interval(["any", "unit", "tiny", "edge", "int", "big"]))
def test_to_arb_from_arb_round_trip_encloses(box):
    lo, hi = box
    ball = rg.to_arb(lo, hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        assert rg.is_whole(ball) and rg.from_arb(ball) == (-INF, INF)
        return
    assert ball.lower() <= arb(lo) and ball.upper() >= arb(hi)
    assert ball.lower() == arb(lo) or ball.upper() == arb(hi)      # one endpoint kept exact
    r_lo, r_hi = rg.from_arb(ball)
    assert arb(r_lo) <= ball.lower() and arb(r_hi) >= ball.upper()
    slack = 2 ** -26 * (hi - lo) + 4 * np.spacing(max(abs(lo), abs(hi)))
    assert lo - r_lo <= slack and r_hi - hi <= slack


def test_from_arb_rounds_outward():
    third = arb(1) / 3
    lo, hi = rg.from_arb(third)
    assert lo < 1 / 3 < hi or lo == 1 / 3 or hi == 1 / 3
    assert arb(lo) <= third.lower() and arb(hi) >= third.upper()
    assert hi == np.nextafter(lo, INF)
    lo, hi = rg.from_arb(-third)
    assert arb(lo) <= (-third).lower() and arb(hi) >= (-third).upper() and lo < hi
    assert rg.from_arb(arb(2.5)) == (2.5, 2.5)
    assert rg.from_arb(arb("1e400")) == (MAX, INF)
    assert rg.from_arb(arb("-1e400")) == (-INF, -MAX)
    lo, hi = rg.from_arb(arb("1e-400"))
    assert lo == 0.0 and 0 < hi <= 5e-324
    assert rg.from_arb(rg.WHOLE) == (-INF, INF) and rg.from_arb(arb.nan()) == (-INF, INF)


def test_const_and_precision():
    assert ctx.prec >= rg.DEFAULT_PREC == 128
    assert rg.const(0.1) == arb(0.1) and rg.const(0.1).is_exact()
    assert rg.const(np.float64(2.0)) == arb(2)
    assert rg.is_whole(rg.const(INF)) and rg.is_whole(rg.const(float("nan")))
    assert set(rg.RULES) == set(iv.RULES) and rg.ARITY == iv.ARITY


# -- domain edges, whole propagation, tightness -----------------------------------------------


def test_domain_edges_stay_defined():
    assert rg.from_arb(rg.sqrt(rg.to_arb(0.0, 0.1)))[0] == 0.0
    assert not rg.is_whole(rg.asin(rg.to_arb(-0.3, 1.0)))
    assert not rg.is_whole(rg.acos(rg.to_arb(-1.0, 0.3)))
    assert not rg.is_whole(rg.sqrt(rg.sq(rg.to_arb(-0.3, 0.7))))
    assert not rg.is_whole(rg.acosh(rg.cosh(rg.to_arb(-0.3, 0.7))))
    assert not rg.is_whole(rg.sqrt(rg.fabs(rg.to_arb(-0.3, 0.7))))
    assert not rg.is_whole(rg.log(rg.exp(rg.to_arb(-0.3, 0.7))))
    assert rg.is_whole(rg.log(rg.to_arb(0.0, 1.0))) and rg.is_whole(rg.sqrt(rg.to_arb(-1e-300, 1)))
    assert rg.is_whole(rg.div(rg.const(1.0), rg.to_arb(-1.0, 1.0)))
    assert rg.is_whole(rg.tan(rg.to_arb(1.5, 1.6)))
    assert rg.is_whole(rg.pow(rg.to_arb(-2.0, -1.0), rg.const(2.5)))
    lo, hi = rg.from_arb(rg.pow(rg.to_arb(-2.0, -1.0), rg.const(3.0)))
    assert -8.0000001 < lo <= -8.0 and -1.0 <= hi < -0.9999999


def test_atan2_signed_zero_and_branch_cut():
    for y, x in [((0.0, 1.0), (-0.0, 1.0)), ((-1.0, 0.0), (-1.0, -0.5)), ((-1.0, 1.0), (0.0, 0.0))]:
        ball = rg.atan2(rg.to_arb(*y), rg.to_arb(*x))
        c_lo, c_hi = iv.atan2(y, x)
        for sign in (1, -1):
            v = evaluate("atan2", y[0], -0.0) if x[0] == 0 else evaluate("atan2", -0.0, x[0])
            ball_encloses("atan2", ball, sign * abs(v), (y, x))
            assert float_encloses(c_lo, c_hi, sign * abs(v))


def test_whole_propagates():
    w, one, zero = rg.WHOLE, rg.const(1.0), rg.const(0.0)
    for name in UNARY + BINARY:
        args = [w] if rg.ARITY[name] == 1 else [w, one]
        r = rg.RULES[name](*args)
        lo, hi = rg.from_arb(r)
        if name == "or_":
            assert (lo, hi) == (1.0, 1.0)
        elif name in ("lt", "le", "eq", "ne", "and_", "not_", "if_else_zero"):
            assert lo == 0.0 and 1.0 <= hi < 1.0 + 1e-8, name
        else:
            assert rg.is_whole(r), name
    assert rg.if_else_zero(zero, w) == zero and rg.is_whole(rg.if_else_zero(one, w))
    assert rg.is_whole(rg.mul(zero, w)) and rg.is_whole(rg.exp(rg.const(800.0)))


_MONO = ["exp", "log", "tanh", "atan", "sigmoid", "erf", "sinh", "asinh", "sqrt", "expm1",
         "log1p", "asin", "acos", "atanh", "cosh", "sin", "cos", "tan", "sq"]


@pytest.mark.parametrize("name", _MONO)
def test_rigorous_not_looser_than_core(name):
    @settings(max_examples=25, **SETTINGS)
    @given(_floats(0.05, 0.9), st.sampled_from([0.0, 1e-12, 1e-6, 1e-3, 0.05]))
    def check(c, w):
        r_lo, r_hi = rg.from_arb(rg.RULES[name](rg.to_arb(c, c + w)))
        c_lo, c_hi = iv.RULES[name]((c, c + w))
        assert r_hi - r_lo <= (float(c_hi) - float(c_lo)) * (1 + 1e-7) + 1e-300, (name, c, w)
    check()
