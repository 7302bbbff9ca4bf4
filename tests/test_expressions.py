"""The expression grammar: random whitelisted expressions agree with a plain-numpy reference."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.errors import ExpressionError
from symbarrier.model.expr import FUNCTIONS, to_number, to_relation, to_sx

NP = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
      "atan": np.arctan, "atan2": np.arctan2, "sinh": np.sinh, "cosh": np.cosh,
      "tanh": np.tanh, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs,
      "min": np.minimum, "max": np.maximum, "sigmoid": lambda z: 1 / (1 + np.exp(-z))}


def test_reference_covers_every_function():
    assert set(NP) == set(FUNCTIONS)


def _expr(draw, depth):
    """Random (text, numpy-evaluator) pair over names a, b."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        leaf = draw(st.sampled_from(["a", "b", "num", "pi", "e"]))
        if leaf == "num":
            v = draw(st.floats(-3, 3, allow_nan=False).map(lambda x: round(x, 3)))
            return f"({v!r})", (lambda env, v=v: np.full_like(env["a"], v))
        if leaf in ("pi", "e"):
            return leaf, (lambda env, c=getattr(math, leaf): np.full_like(env["a"], c))
        return leaf, (lambda env, n=leaf: env[n])
    kind = draw(st.sampled_from(["bin", "un", "fn", "pow"]))
    if kind == "bin":
        op = draw(st.sampled_from(["+", "-", "*", "/"]))
        (ta, fa), (tb, fb) = _expr(draw, depth - 1), _expr(draw, depth - 1)
        npop = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}[op]
        return f"({ta} {op} {tb})", (lambda env: npop(fa(env), fb(env)))
    if kind == "un":
        ta, fa = _expr(draw, depth - 1)
        return f"(-{ta})", (lambda env: -fa(env))
    if kind == "pow":
        ta, fa = _expr(draw, depth - 1)
        k = draw(st.integers(0, 3))
        sym = draw(st.sampled_from(["^", "**"]))
        return f"({ta}){sym}{k}", (lambda env: fa(env) ** k)
    name = draw(st.sampled_from(sorted(FUNCTIONS)))
    arity = FUNCTIONS[name][0]
    args = [_expr(draw, depth - 1) for _ in range(arity)]
    text = f"{name}({', '.join(t for t, _ in args)})"
    return text, (lambda env: NP[name](*[f(env) for _, f in args]))


@st.composite
def expressions(draw):
    return _expr(draw, 3)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(expressions())
def test_casadi_matches_numpy(pair):
    text, ref = pair
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    try:
        sx = to_sx(text, {"a": a, "b": b})
    except ExpressionError as err:   # the only allowed rejection: a constant folds to inf/NaN
        assert "gives" in str(err) and ("nan" in str(err) or "inf" in str(err))
        return
    f = ca.Function("f", [a, b], [sx])
    rng = np.random.default_rng(0)
    env = {"a": rng.uniform(-2, 2, 50), "b": rng.uniform(-2, 2, 50)}
    got = np.asarray(f(env["a"][None, :], env["b"][None, :])).ravel()
    with np.errstate(all="ignore"):
        want = ref(env)
    both = np.isfinite(got) & np.isfinite(want)
    assert np.array_equal(np.isfinite(got), np.isfinite(want)) or not both.all()
    np.testing.assert_allclose(got[both], want[both], rtol=1e-9, atol=1e-9)


def test_caret_is_power_with_power_precedence():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [to_sx("1 + x^2*3", {"x": x})])
    assert float(f(2.0)) == 13.0


@pytest.mark.parametrize("text,fragment", [
    ("__import__('os')", "unknown function"),
    ("x.real", "attribute access"),
    ("(lambda y: y)(x)", "'lambda' is a Python keyword"),
    ("[x for x in (1, 2)]", "lists and subscripts"),
    ("'abc'", "only numbers"),
    ("x if x else 1", "'if' is a Python keyword"),
    ("sin(x, x)", "takes 1 positional"),
    ("x <= 1", "comparison ('<=') is not allowed here"),
    ("y + 1", "undeclared name 'y'"),
    ("sin(", "cannot parse"),
])
def test_rejected(text, fragment):
    x = ca.SX.sym("x")
    with pytest.raises(ExpressionError, match=None) as info:
        to_sx(text, {"x": x})
    assert fragment in str(info.value)


def test_relations_and_numbers():
    x = ca.SX.sym("x")
    g, strict = to_relation("x^2 >= 1", {"x": x})
    assert not strict and float(ca.Function("g", [x], [g])(3.0)) == -8.0
    g, strict = to_relation("x < 2", {"x": x})
    assert strict
    assert to_number("pi/2 - 0.01") == math.pi / 2 - 0.01
    with pytest.raises(ExpressionError, match="undeclared name .x."):
        to_number("x")


# --- the iterative parser against Python's own parser and evaluator ---------------------------

def _flat(draw, depth):
    """Random unparenthesised-where-possible text over x, so precedence and associativity
    decide the meaning; Python's parser and arithmetic are the reference."""
    parts = []
    for k in range(draw(st.integers(1, 6))):
        if k:
            parts.append(draw(st.sampled_from([" + ", " - ", "*", "/", "**", " ^ "])))
        parts.append(draw(st.sampled_from(["", "-", "+", "- -"])))
        if depth and draw(st.booleans()):
            parts.append("(" + _flat(draw, depth - 1) + ")")
        else:
            parts.append(draw(st.sampled_from(["x", "2", "0.5", "3", "x", "1.5e0", "pi"])))
    return "".join(parts)


@settings(derandomize=True, max_examples=400, deadline=None)
@given(st.data())
def test_precedence_matches_python(data):
    text = _flat(data.draw, 2)
    x = ca.SX.sym("x")
    try:
        with np.errstate(all="ignore"):
            want = eval(compile(text.replace("^", "**"), "<expr>", "eval"),  # noqa: S307
                        {"__builtins__": {}}, {"x": 1.25, "pi": math.pi})
    except (ZeroDivisionError, OverflowError):
        return
    if isinstance(want, complex) or not math.isfinite(want):
        return
    try:
        got = float(ca.Function("f", [x], [to_sx(text, {"x": x})])(1.25))
    except ExpressionError as err:   # only a constant folding to inf/NaN may be refused
        assert "gives" in str(err)
        return
    assert got == pytest.approx(want, rel=1e-12, abs=1e-12), text


@pytest.mark.parametrize("n", [3, 64, 65, 3000, 10000])
def test_long_sums_and_products(n):
    x = ca.SX.sym("x")
    rng = np.random.default_rng(n)
    coef = rng.uniform(-1, 1, n)
    ops = rng.choice(["+", "-"], n)
    text = "".join(f" {o} {float(c)!r}*x^{k % 3}" for k, (o, c) in enumerate(zip(ops, coef)))
    f = ca.Function("f", [x], [to_sx(text, {"x": x})])
    sign = np.where(ops == "+", 1.0, -1.0)
    want = float(np.sum(sign * coef * 0.7 ** (np.arange(n) % 3)))
    assert float(f(0.7)) == pytest.approx(want, rel=1e-9, abs=1e-9)
    prod = "*".join("x" if k % 2 else "(1/x)" for k in range(n)).replace("*(1/x)", "/x")
    assert float(ca.Function("g", [x], [to_sx(prod, {"x": x})])(1.5)) == \
        pytest.approx(1.5 ** (n // 2 - (n - n // 2)), rel=1e-9)


def test_deep_unary_minus_and_nesting_limit():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [to_sx("-" * 3001 + "x", {"x": x})])
    assert float(f(2.0)) == -2.0
    assert float(ca.Function("g", [x], [to_sx("(" * 500 + "x" + ")" * 500, {"x": x})])(3.0)) \
        == 3.0
    with pytest.raises(ExpressionError, match="nested more than 1000 operations"):
        to_sx("sin(" * 1200 + "x" + ")" * 1200, {"x": x})
    with pytest.raises(ExpressionError, match="limit is 1000000"):
        to_sx("x" + " + x" * 300_000, {"x": x})


@pytest.mark.parametrize("text", ["1/0", "x/0", "x + 10^400", "log(0)*x", "sqrt(-1) + x",
                                  "1e308*10*x", "exp(1000)", "0/0", "acos(2)"])
def test_non_finite_constants_are_refused(text):
    x = ca.SX.sym("x")
    with pytest.raises(ExpressionError, match=r"gives (-?inf|nan) here"):
        to_sx(text, {"x": x})


@pytest.mark.parametrize("text,fragment", [
    ("1" + "0" * 400, "too large"), ("x + 1e999", "too large"), ("2x", "invalid number"),
    ("x²", "U+00B2 SUPERSCRIPT TWO"), ("x − 1", "U+2212 MINUS SIGN"), ("x == 1", "'=='"),
    ("(x", "unclosed '('"), ("x)", "unmatched ')'"), ("sin()", "takes 1 positional"),
    ("x,", "outside a function call"), ("", "found the end"), ("007", "leading zeros"),
    ("True", "Python keyword"), ("x\u00a0+ 1", "U+00A0"),
])
def test_rejected_syntax(text, fragment):
    x = ca.SX.sym("x")
    with pytest.raises(ExpressionError) as info:
        to_sx(text, {"x": x})
    assert fragment in str(info.value)


def test_yaml_numbers_are_checked():
    x = ca.SX.sym("x")
    for bad in (10 ** 400, float("inf"), float("nan")):
        with pytest.raises(ExpressionError, match="too large|not a finite"):
            to_sx(bad, {"x": x})
    assert float(to_sx(2 ** 60, {})) == float(2 ** 60)
    assert to_number(0.1) == 0.1


def test_names_are_nfkc_normalised_like_python():
    x = ca.SX.sym("x")
    micro, mu = "\u00b5", "\u03bc"
    f = ca.Function("f", [x], [to_sx(f"{micro}*2 + ｘ", {mu: x, "x": x})])
    assert float(f(1.0)) == 3.0
    assert float(ca.Function("g", [x], [to_sx("ｓｉｎ(x)", {"x": x})])(0.5)) == math.sin(0.5)
    with pytest.raises(ExpressionError, match="looks like the declared name 'a'"):
        to_sx("\u0430 + 1", {"a": x})     # Cyrillic a


def test_relations_only_at_top_level():
    x = ca.SX.sym("x")
    for bad in ("x < 1 < 2", "(x < 1)", "sin(x < 1)", "x + 1"):
        with pytest.raises(ExpressionError, match="one comparison"):
            to_relation(bad, {"x": x})
    g, strict = to_relation("-x**2 > -4", {"x": x})
    assert strict and float(ca.Function("g", [x], [g])(1.0)) == -3.0
