"""The op table against CasADi, the instruction reader, and soundness of compiled programs."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier import interval as iv
from symbarrier.errors import UnsupportedOperatorError
from symbarrier.graph.instructions import read
from symbarrier.graph.ops import OP_NAMES, OPS, STRUCTURAL
from symbarrier.graph.program import compile_function
from symbarrier.interval import rigorous as rg

#: CasADi ops that cannot appear in an expanded scalar SX graph of the grammar, or that we
#: refuse on purpose (each raises UnsupportedOperatorError if it ever shows up)
NOT_SUPPORTED = {
    "OP_CALL", "OP_FIND", "OP_LOW", "OP_MAP", "OP_MTIMES", "OP_SOLVE", "OP_TRANSPOSE",
    "OP_DETERMINANT", "OP_INVERSE", "OP_DOT", "OP_BILIN", "OP_RANK1", "OP_HORZCAT",
    "OP_VERTCAT", "OP_DIAGCAT", "OP_HORZSPLIT", "OP_VERTSPLIT", "OP_DIAGSPLIT", "OP_RESHAPE",
    "OP_SUBREF", "OP_SUBASSIGN", "OP_GETNONZEROS", "OP_GETNONZEROS_PARAM", "OP_ADDNONZEROS",
    "OP_ADDNONZEROS_PARAM", "OP_SETNONZEROS", "OP_SETNONZEROS_PARAM", "OP_PROJECT",
    "OP_ASSERTION", "OP_MONITOR", "OP_NORM2", "OP_NORM1", "OP_NORMINF", "OP_NORMF", "OP_MMIN",
    "OP_MMAX", "OP_HORZREPMAT", "OP_HORZREPSUM", "OP_ERFINV", "OP_PRINTME", "OP_LIFT",
    "OP_EINSTEIN", "OP_BSPLINE", "OP_CONVEXIFY", "OP_SPARSITY_CAST", "OP_LOGSUMEXP",
    "OP_REMAINDER", "OP_FMOD", "OP_DUMP", "OP_KRON", "OP_KRON_CONTRACT", "OP_COPYSIGN",
}


def test_op_table_covers_every_casadi_op():
    names = {OP_NAMES[c] for c in OPS} | {OP_NAMES[c] for c in STRUCTURAL}
    every = set(OP_NAMES.values())
    assert names.isdisjoint(NOT_SUPPORTED)
    unknown = every - names - NOT_SUPPORTED
    assert not unknown, f"CasADi ops the table does not classify: {sorted(unknown)}"
    for info in OPS.values():
        assert info.rule in iv.RULES and info.rule in rg.RULES
        assert iv.ARITY[info.rule] == info.arity


def test_unknown_op_is_refused_by_name():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.erfinv(x)])
    with pytest.raises(UnsupportedOperatorError, match="OP_ERFINV"):
        read(f)


def test_mx_function_is_refused():
    x = ca.MX.sym("x")
    with pytest.raises(TypeError, match="SX Function"):
        read(ca.Function("f", [x], [ca.sin(x)]))


def test_affine_merging_is_exact_and_cancels():
    x = ca.SX.sym("x", 2)
    e = (x[0] + 0.1 * x[1]) - x[0] + 3 * (x[1] - x[1])     # = 0.1 x1
    p = compile_function(ca.Function("f", [x], [e]))
    lo, hi = p.interval([np.array([[-1e3], [1.0]])], [np.array([[1e3], [2.0]])])[0]
    assert lo[0, 0] <= 0.1 and hi[0, 0] >= 0.2 and hi[0, 0] - lo[0, 0] < 0.11


UNARY = [("sin", ca.sin), ("cos", ca.cos), ("tanh", ca.tanh), ("exp", ca.exp),
         ("atan", ca.atan), ("sq", lambda a: a * a), ("abs", ca.fabs), ("neg", lambda a: -a),
         ("sigmoid", lambda a: 1 / (1 + ca.exp(-a))), ("sqrt1", lambda a: ca.sqrt(a * a + 1)),
         ("log1", lambda a: ca.log(a * a + 1)), ("relu", lambda a: ca.fmax(a, 0)),
         ("softplus", lambda a: ca.log(1 + ca.exp(a))), ("cube", lambda a: a ** 3),
         ("twice", lambda a: 2 * a)]
BINARY = [("+", lambda a, b: a + b), ("-", lambda a, b: a - b), ("*", lambda a, b: a * b),
          ("/", lambda a, b: a / b), ("min", ca.fmin), ("max", ca.fmax),
          ("atan2", ca.atan2), ("c*", lambda a, b: 0.3 * a - 1.7 * b + 0.1)]


@st.composite
def graphs(draw):
    """A random SX graph over x (3 states) with shared subexpressions."""
    x = ca.SX.sym("x", 3)
    pool = [x[0], x[1], x[2], ca.SX(draw(st.floats(-2, 2)))]
    for _ in range(draw(st.integers(1, 10))):
        if draw(st.booleans()):
            _, f = draw(st.sampled_from(UNARY))
            pool.append(f(draw(st.sampled_from(pool))))
        else:
            _, f = draw(st.sampled_from(BINARY))
            pool.append(f(draw(st.sampled_from(pool)), draw(st.sampled_from(pool))))
    outs = [pool[-1], pool[draw(st.integers(0, len(pool) - 1))]]
    return ca.Function("g", [x], [ca.vertcat(*outs)]), x


@settings(derandomize=True, max_examples=150, deadline=None)
@given(graphs(), st.integers(0, 2**31 - 1), st.sampled_from([0.0, 1e-9, 0.1, 1.0, 5.0]))
def test_program_encloses_point_values(g, seed, width):
    f, _ = g
    rng = np.random.default_rng(seed)
    B = 16
    c = rng.uniform(-3, 3, size=(3, B))
    w = width * rng.uniform(0, 1, size=(3, B))
    lo, hi = c - w, c + w
    prog = compile_function(f)
    (olo, ohi), = prog.interval([lo], [hi])
    assert not np.isnan(olo).any() and not np.isnan(ohi).any()
    for _ in range(20):
        P = lo + (hi - lo) * rng.uniform(size=lo.shape)
        v = np.asarray(f(P)).reshape(2, B)
        ok = np.isfinite(v)
        assert np.all(olo[ok] <= v[ok]) and np.all(v[ok] <= ohi[ok])
        # a NaN/inf point value must not sit inside a finite enclosure
        assert np.all(~np.isfinite(olo[~ok]) | ~np.isfinite(ohi[~ok]))


@settings(derandomize=True, max_examples=40, deadline=None)
@given(graphs(), st.integers(0, 2**31 - 1))
def test_rigorous_program_encloses_point_values(g, seed):
    f, _ = g
    rng = np.random.default_rng(seed)
    c = rng.uniform(-3, 3, 3)
    w = rng.uniform(0, 0.5, 3)
    prog = compile_function(f)
    out = prog.rigorous([list(zip(c - w, c + w))])[0]
    P = c - w + 2 * w * rng.uniform(size=(50, 3))
    V = np.asarray(f(P.T)).reshape(2, -1)
    for k in range(2):
        lo, hi = rg.from_arb(out[k])
        vk = V[k][np.isfinite(V[k])]
        assert np.all(lo <= vk) and np.all(vk <= hi)


@settings(derandomize=True, max_examples=500, deadline=None)
@given(st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False),
       st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False))
def test_merged_coefficient_errors_are_bounds(a, b):
    from fractions import Fraction

    from symbarrier.graph.program import _exact_add, _exact_mul
    p, e = _exact_mul(a, b)
    if np.isfinite(p):
        assert abs(Fraction(a) * Fraction(b) - Fraction(p)) <= Fraction(e)
    s, e = _exact_add(a, b)
    if np.isfinite(s):
        assert abs(Fraction(a) + Fraction(b) - Fraction(s)) <= Fraction(e)
