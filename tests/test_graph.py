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


# -- floating-point edge cases of merged affine nodes (issue 11, item 7) ---------------------

_COEFS = (0.1, 0.3, 1 / 3, 3.0, 7.0, 1e-5, 0.7, 1.1, 2.0 ** -30, 1e10)
X = ca.SX.sym("x", 2)


@st.composite
def _affine_trees(draw, depth=4):
    """An affine expression of ``x, y``: ``+ - neg twice`` and products by constants, with
    cancellation-prone constants."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        leaf = draw(st.sampled_from(["x", "y", "c"]))
        return ca.SX(draw(st.sampled_from(_COEFS))) if leaf == "c" else X[leaf == "y"]
    kind = draw(st.sampled_from(["scale", "add", "sub", "neg", "twice"]))
    a = draw(_affine_trees(depth - 1))
    if kind in ("add", "sub"):
        b = draw(_affine_trees(depth - 1))
        return a + b if kind == "add" else a - b
    if kind == "scale":
        return draw(st.sampled_from(_COEFS)) * draw(st.sampled_from((1.0, -1.0))) * a
    return -a if kind == "neg" else 2 * a


def _exact_graph_value(f: ca.Function, point) -> list:
    """The graph's outputs in exact rational arithmetic (the real value the program encloses)."""
    from fractions import Fraction
    g = read(f)
    val = []
    for node in g.nodes:
        if node.kind == "input":
            val.append(Fraction(point[node.payload[1]]))
        elif node.kind == "const":
            val.append(Fraction(node.payload))
        else:
            a = [val[i] for i in node.args]
            val.append({ca.OP_ADD: lambda: a[0] + a[1], ca.OP_SUB: lambda: a[0] - a[1],
                        ca.OP_MUL: lambda: a[0] * a[1], ca.OP_NEG: lambda: -a[0],
                        ca.OP_TWICE: lambda: 2 * a[0], ca.OP_SQ: lambda: a[0] * a[0]}
                       [node.code]())
    return [val[v] for v in g.outputs[0]]


def _encloses(lo, hi, exact) -> bool:
    from fractions import Fraction
    return ((not np.isfinite(lo) or Fraction(lo) <= exact)
            and (not np.isfinite(hi) or exact <= Fraction(hi)))


@settings(derandomize=True, max_examples=300, deadline=None)
@given(_affine_trees(), st.sampled_from((0.1, 1.0, 1e-3, 3.7, -2.9, 1e200, 1e-200)),
       st.sampled_from((0.3, -1.0, 7.1, 1e-7)))
def test_merged_affine_nodes_enclose_the_exact_value(sx, vx, vy):
    """The exact (rational) value of the graph is enclosed at points, also after exact
    cancellation of merged coefficients (directed rounding of the coefficient error sums)."""
    e = (sx * 0.1 + sx * 0.7) - 0.8 * sx + sx * 1.1 - (1.1 * sx - X[0] * 0.3)
    f = ca.Function("f", [X], [e])
    v = np.array([[vx], [vy]])
    (lo, hi), = compile_function(f).interval([v], [v])
    assert _encloses(lo[0, 0], hi[0, 0], _exact_graph_value(f, (vx, vy))[0])


def _exact_forms(g):
    """Exact linear forms ``{input node: coefficient, None: constant}`` of every node."""
    from fractions import Fraction
    forms = []
    for node in g.nodes:
        if node.kind == "input":
            forms.append({len(forms): Fraction(1)})          # keyed by node id, like _Affine
        elif node.kind == "const":
            forms.append({None: Fraction(node.payload)})
        else:
            a = [forms[i] for i in node.args]
            if node.code == ca.OP_MUL:
                k = [i for i, f in enumerate(a) if set(f) <= {None}]
                c, o = (a[k[0]][None] if None in a[k[0]] else 0), a[1 - k[0]]
                forms.append({v: c * w for v, w in o.items()})
            elif node.code in (ca.OP_ADD, ca.OP_SUB):
                s = 1 if node.code == ca.OP_ADD else -1
                out = dict(a[0])
                for v, w in a[1].items():
                    out[v] = out.get(v, 0) + s * w
                forms.append(out)
            else:
                s = -1 if node.code == ca.OP_NEG else 2
                forms.append({v: s * w for v, w in a[0].items()})
    return forms


@settings(derandomize=True, max_examples=300, deadline=None)
@given(_affine_trees(depth=5))
def test_merged_coefficient_error_sums_bound_the_exact_error(sx):
    """Every merged coefficient ``a_j`` and constant ``a_0`` is within its stored error bound
    of the exact rational coefficient (error sums must be rounded upward)."""
    from fractions import Fraction
    e = (sx * 0.1 + sx * 0.7) - 0.8 * sx - (X[0] * (1 / 3) - sx * 3.0) * 1.1
    f = ca.Function("f", [X], [e])
    prog = compile_function(f)
    exact = _exact_forms(prog.graph)
    for row, form in prog.forms.items():
        node = [v for v, r in prog.index.items() if r == row][0]
        ex = exact[node]
        for v, a in form.terms.items():
            assert abs(ex.get(v, 0) - Fraction(a)) <= Fraction(form.errs.get(v, 0.0))
        assert abs(ex.get(None, 0) - Fraction(form.c0)) <= Fraction(form.e0)


def test_overflowing_partial_sum_keeps_the_true_value():
    """``x0 + x1 - x2`` at 1e308: the partial sum overflows, the true value 1e308 is finite."""
    x = ca.SX.sym("x", 3)
    v = np.full((3, 1), 1e308)
    for e, true in [(x[0] + x[1] - x[2], 1e308), (0.5 * (x[0] + x[1]) - 0.5 * x[2], 5e307),
                    (x[0] + x[1] - x[2] - x[0], 0.0)]:
        (lo, hi), = compile_function(ca.Function("f", [x], [e])).interval([v], [v])
        assert lo[0, 0] <= true <= hi[0, 0], e
    (lo, hi), = compile_function(ca.Function("f", [x], [x[0] + x[1]])).interval([v], [v])
    assert lo[0, 0] >= 1.7e308 and hi[0, 0] == np.inf       # truly beyond the double range


@settings(derandomize=True, max_examples=300, deadline=None)
@given(st.lists(st.sampled_from((1e308, -1e308, 1.7e308, -1.7e308, 8e307, 1.0, -3.0)),
                min_size=2, max_size=6),
       st.lists(st.sampled_from((1.0, -1.0, 0.5, 2.0, -0.75)), min_size=6, max_size=6))
def test_affine_near_overflow_encloses_the_exact_value(vals, coefs):
    from fractions import Fraction
    n = len(vals)
    x = ca.SX.sym("x", n)
    e = x[0] * coefs[0]
    for i in range(1, n):
        e = e + coefs[i] * x[i]
    f = ca.Function("f", [x], [e])
    v = np.array(vals, float)[:, None]
    (lo, hi), = compile_function(f).interval([v], [v])
    exact = sum(Fraction(c) * Fraction(a) for c, a in zip(coefs, vals))
    lo, hi = lo[0, 0], hi[0, 0]
    assert not (np.isnan(lo) or np.isnan(hi))
    if exact > Fraction(float(np.finfo(float).max)):
        assert hi == np.inf
    elif exact < -Fraction(float(np.finfo(float).max)):
        assert lo == -np.inf
    else:
        assert _encloses(lo, hi, exact)


def test_underflowing_products_are_enclosed():
    """Eight products that underflow to 0 (about 1.8e-323 in total) against the exact sum."""
    from fractions import Fraction
    x = ca.SX.sym("x", 8)
    coefs = [0.45, 0.3, 0.45, 0.2, 0.45, 0.49, 0.45, 0.4]
    e = sum((c * x[i] for i, c in enumerate(coefs)), ca.SX(0))
    f = ca.Function("f", [x], [e])
    v = np.full((8, 1), 5e-324)
    (lo, hi), = compile_function(f).interval([v], [v])
    exact = sum(Fraction(c) * Fraction(float(a)) for c, a in zip(coefs, v[:, 0]))
    assert _encloses(lo[0, 0], hi[0, 0], exact)
    assert hi[0, 0] - lo[0, 0] < 1e-320           # an absolute term, not a whole line


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_constant_nan_or_inf_outputs_are_cleaned(value):
    """A constant NaN is unknown (whole), inf is "overflowed": never (nan, nan)/(inf, inf)."""
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.SX(value), x * 0 + value])
    lo_in = [np.array([[0.0, -1.0]])]
    for lo, hi in compile_function(f).interval(lo_in, lo_in):
        assert not (np.isnan(lo).any() or np.isnan(hi).any())
        assert np.all(lo <= hi)
        if np.isnan(value):
            assert np.all(lo == -np.inf) and np.all(hi == np.inf)
        else:
            assert np.all(lo <= value) and np.all(value <= hi)


def test_constant_nan_band_prunes_nothing():
    """A band that is constantly NaN must not prune every box (which proved anything)."""
    from symbarrier.conditions.query import Query
    from symbarrier.model.spec import VerifierBudget
    from symbarrier.verdicts import Verdict
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune
    x = ca.SX.sym("x", 1)
    dom = ((np.array([-1.0]), np.array([1.0])),)
    q = Query("nanband", x, x[0] + 0.5, dom, band_sx=ca.SX(np.nan))
    r = BranchAndPrune().check(q, VerifierBudget(seconds=5, max_boxes=5000))
    assert r.verdict is not Verdict.PROVED
