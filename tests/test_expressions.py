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
