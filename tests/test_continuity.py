"""Continuity: the op table's smoothness flags, the jump detector, no mean-value form across
jumps (float verifier and rigorous re-check), and C^1 generators only (issue 11, items 2, 4)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.conditions.query import Query
from symbarrier.errors import ModelFileError
from symbarrier.graph.continuity import JUMP_RULES, JUMP_TESTS, KINK_RULES, KINK_TESTS
from symbarrier.graph.ops import _ROWS
from symbarrier.graph.program import compile_function
from symbarrier.model.spec import VerifierBudget
from symbarrier.verdicts import Verdict
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.recheck import recheck_query

# -- the op table ----------------------------------------------------------------------------

#: written down by hand: c1 = C^1 wherever defined, c0 = continuous but with kinks (or
#: unbounded derivatives) inside the domain, jump = discontinuous somewhere
EXPECTED = {
    "add": "c1", "sub": "c1", "mul": "c1", "div": "c1", "neg": "c1", "exp": "c1", "log": "c1",
    "pow": "c0", "constpow": "c0", "sqrt": "c0", "sq": "c1", "twice": "c1", "sin": "c1",
    "cos": "c1", "tan": "c1", "asin": "c0", "acos": "c0", "atan": "c1",
    "lt": "jump", "le": "jump", "eq": "jump", "ne": "jump", "not": "jump", "and": "jump",
    "or": "jump", "floor": "jump", "ceil": "jump", "fabs": "c0", "sign": "jump",
    "if_else_zero": "jump", "erf": "c1", "fmin": "c0", "fmax": "c0", "inv": "c1",
    "sinh": "c1", "cosh": "c1", "tanh": "c1", "asinh": "c1", "acosh": "c0", "atanh": "c1",
    "atan2": "jump", "log1p": "c1", "expm1": "c1", "hypot": "c0",
}


def test_every_op_has_the_expected_smoothness():
    table = {r.name: r.smooth for r in _ROWS}
    assert set(table) == set(EXPECTED), "op table and expectation list differ"
    wrong = {k: (table[k], EXPECTED[k]) for k in table if table[k] != EXPECTED[k]}
    assert not wrong
    for r in _ROWS:
        assert r.continuous == (EXPECTED[r.name] != "jump")
        assert r.c1 == (EXPECTED[r.name] == "c1")


def test_every_jump_and_kink_rule_has_a_test():
    assert set(JUMP_TESTS) == JUMP_RULES
    assert set(KINK_TESTS) == KINK_RULES


# -- the jump detector -------------------------------------------------------------------------

Y = ca.SX.sym("y")
Z = ca.SX.sym("z")


def _jumps(expr, lo, hi, x=(Y,)):
    f = ca.Function("f", [ca.vertcat(*x)], [expr, ca.gradient(expr, ca.vertcat(*x))])
    p = compile_function(f)
    lo, hi = np.array(lo, float), np.array(hi, float)
    return p.interval_jumps([lo.T], [hi.T])[1]


@pytest.mark.parametrize("expr, boxes, expected", [
    (ca.floor(Y), ([[0.5], [0.5], [1.0], [-0.2]], [[0.9], [1.0], [1.9], [0.0]]),
     [False, True, False, True]),
    (ca.ceil(Y), ([[0.5], [0.0]], [[0.9], [0.5]]), [False, True]),
    (ca.sign(Y), ([[0.1], [0.0], [-1.0]], [[1.0], [1.0], [-0.5]]), [False, True, False]),
    (Y == 0.3, ([[0.0], [0.31]], [[1.0], [1.0]]), [True, False]),
    (ca.if_else(Y > 0.5, ca.sin(Y), 2.0), ([[0.0], [0.6], [0.4]], [[0.4], [1.0], [0.6]]),
     [False, False, True]),
    (ca.logic_and(Y > 0, Y < 1), ([[0.2], [-1.0]], [[0.8], [0.5]]), [False, True]),
    (ca.fabs(Y) + ca.fmax(Y, 0.0), ([[-1.0]], [[1.0]]), [False]),     # continuous
    (ca.sin(Y) + ca.tan(Y), ([[-1.0]], [[1.0]]), [False]),
])
def test_jump_detector_1d(expr, boxes, expected):
    assert _jumps(expr, *boxes).tolist() == expected


def test_jump_detector_atan2_cut():
    expr = ca.atan2(Z, Y)      # y-argument Z, x-argument Y
    lo = [[-1.0, -0.1], [0.1, -0.1], [-1.0, 0.01], [-1.0, -0.1], [0.0, -0.1]]
    hi = [[-0.5, 0.1], [1.0, 0.1], [-0.5, 0.1], [-0.5, 0.0], [1.0, 0.1]]
    assert _jumps(expr, lo, hi, (Y, Z)).tolist() == [True, False, False, True, True]


def test_jump_only_counts_for_the_goal_output():
    """A sign() in the gradient of fabs (CasADi's d|y| = sign(y)) is not a jump of the goal."""
    assert _jumps(ca.fabs(Y), [[-1.0]], [[1.0]]).tolist() == [False]
    assert _jumps(ca.fabs(Y) + 1e-3 * ca.sign(Y), [[-1.0]], [[1.0]]).tolist() == [True]


def test_rigorous_jump_detector_agrees():
    f = ca.Function("f", [Y], [ca.floor(Y) - 0.5, 0 * Y])
    p = compile_function(f)
    assert p.rigorous_jumps([[(0.5, 1.0)]])[1] is True
    assert p.rigorous_jumps([[(0.5, 0.9)]])[1] is False


# -- prove-routine reproducers (issue 11, item 2) ---------------------------------------------

X2 = ca.SX.sym("x", 2)
Y1 = ca.SX.sym("y", 1)
GOALS = [
    ("atan2", X2, lambda x: ca.atan2(x[1], x[0]) - 3.14159, [-1.1, -0.1], [-0.9, 0.05]),
    ("if_else", Y1, lambda y: ca.if_else(y > 0.999999, 1, -1), [0.0], [1.0]),
    ("floor", Y1, lambda y: ca.floor(y) - 0.5, [-0.5], [1 + 1e-9]),
    ("sign", Y1, lambda y: -0.5 - ca.sign(y - 1e-9) * ca.sign(y + 1e-9), [-1.0], [1.1]),
    ("eq", Y1, lambda y: -1 + 2 * (y == 0.3), [0.0], [1.0]),
]


def _query(name, x, goal, lo, hi):
    return Query(name, x, goal(x), ((np.array(lo, float), np.array(hi, float)),))


@pytest.mark.parametrize("name, x, goal, lo, hi", GOALS, ids=[g[0] for g in GOALS])
def test_goals_across_jumps_are_not_proved(name, x, goal, lo, hi):
    q = _query(name, x, goal, lo, hi)
    r = BranchAndPrune(presample=0).check(q, VerifierBudget(seconds=20, max_boxes=20_000))
    assert r.verdict is not Verdict.PROVED
    assert not recheck_query(q, max_boxes=5_000).ok


# -- property: whatever is proved survives dense sampling at the jumps ------------------------

SLOPES = (-2.0, -1.0, 0.5, 1.0, 3.0)
OFFSETS = (-1.0, -0.5, -0.3, 0.0, 0.25, 0.3, 1.0)


@st.composite
def _atoms(draw, n):
    i = draw(st.integers(0, n - 1))
    return i, draw(st.sampled_from(SLOPES)), draw(st.sampled_from(OFFSETS))


@st.composite
def _terms(draw, n):
    """A term, and the affine atoms ``s x_i + a`` whose integer / zero crossings are its jumps."""
    a = draw(_atoms(n))
    b = draw(_atoms(n))
    kind = draw(st.sampled_from(["floor", "ceil", "sign", "gt", "eq", "le", "if_else", "atan2",
                                 "fabs", "fmin", "smooth", "not"]))
    return kind, a, b, draw(st.sampled_from((-2.0, -0.7, 0.4, 1.0, 3.0)))


def _build(x, terms):
    def atom(t):
        i, s, a = t
        return s * x[i] + a
    out = 0
    for kind, a, b, c in terms:
        u, v = atom(a), atom(b)
        e = {"floor": lambda: ca.floor(u), "ceil": lambda: ca.ceil(u),
             "sign": lambda: ca.sign(u) * ca.sin(v), "gt": lambda: (u > 0) * ca.exp(0.3 * v),
             "eq": lambda: u == 0, "le": lambda: u <= v,
             "if_else": lambda: ca.if_else(u > 0, ca.sin(v), v * v),
             "atan2": lambda: ca.atan2(u, v), "fabs": lambda: ca.fabs(u) * v,
             "fmin": lambda: ca.fmin(u, v), "smooth": lambda: ca.sin(u) * v,
             "not": lambda: ca.logic_not(u)}[kind]()
        out = out + c * e
    return out


def _critical(terms, i, lo, hi):
    """Coordinates along axis ``i`` where some atom crosses an integer (0 included), with
    their neighbouring doubles."""
    vals = [lo, hi]
    for _, *atoms, _ in terms:
        for j, s, a in atoms:
            if j != i:
                continue
            for n in range(-12, 13):
                vals.append((n - a) / s)
    vals = np.array([v for v in vals if lo <= v <= hi])
    near = np.concatenate([vals, np.nextafter(vals, -np.inf), np.nextafter(vals, np.inf)])
    return np.unique(np.clip(near, lo, hi))


def _dense_max(f, terms, lo, hi):
    axes = [np.unique(np.concatenate([np.linspace(lo[i], hi[i], 61),
                                      _critical(terms, i, lo[i], hi[i])]))
            for i in range(len(lo))]
    P = np.stack([g.ravel() for g in np.meshgrid(*axes)], axis=1)
    v = np.asarray(f(P.T)).ravel()
    return np.max(np.where(np.isnan(v), np.inf, v))


@st.composite
def _problems(draw):
    n = draw(st.integers(1, 2))
    terms = draw(st.lists(_terms(n), min_size=1, max_size=3))
    lo = np.array([draw(st.sampled_from((-2.0, -1.0, -0.5, 0.0))) for _ in range(n)])
    hi = lo + np.array([draw(st.sampled_from((0.5, 1.0, 2.5))) for _ in range(n)])
    # threshold: the max over a few interior random points, nudged either way, so that
    # "goal < 0" is often true on the samples but false at a jump
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 16)))
    return n, terms, lo, hi, rng.uniform(lo, hi, size=(16, n)), draw(
        st.sampled_from((-0.05, 0.0, 0.05, 0.5)))


def _goal_query(problem):
    n, terms, lo, hi, pts, nudge = problem
    x = ca.SX.sym("x", n)
    e = _build(x, terms)
    f = ca.Function("e", [x], [e])
    t = float(np.nanmax(np.asarray(f(pts.T)).ravel())) + nudge
    if not np.isfinite(t):
        t = 0.0
    q = Query("p", x, e - t, ((lo, hi),))
    return q, ca.Function("g", [x], [e - t]), terms, lo, hi


@settings(derandomize=True, max_examples=300, deadline=None)
@given(_problems())
def test_float_verifier_proofs_survive_sampling_at_jumps(problem):
    q, g, terms, lo, hi = _goal_query(problem)
    r = BranchAndPrune(presample=0).check(q, VerifierBudget(seconds=2, max_boxes=3000))
    if r.verdict is Verdict.PROVED:
        assert _dense_max(g, terms, lo, hi) < 0


@settings(derandomize=True, max_examples=60, deadline=None)
@given(_problems())
def test_rigorous_proofs_survive_sampling_at_jumps(problem):
    q, g, terms, lo, hi = _goal_query(problem)
    if recheck_query(q, max_boxes=1000).ok:
        assert _dense_max(g, terms, lo, hi) < 0


def test_the_property_is_not_vacuous():
    """Fixed problems of the generator's kind, both verdicts (a check that can fail)."""
    x = ca.SX.sym("x", 1)
    dom = ((np.array([-1.0]), np.array([1.0])),)
    ok = Query("ok", x, ca.floor(x[0]) + 0.5 * ca.sin(x[0]) - 1.5, dom)    # max 1 + sin(1)/2
    bad = Query("bad", x, ca.floor(x[0]) - 0.5, dom)                      # floor(1) = 1
    v = BranchAndPrune(presample=0)
    assert v.check(ok, VerifierBudget(seconds=5)).verdict is Verdict.PROVED
    assert v.check(bad, VerifierBudget(seconds=5)).verdict is not Verdict.PROVED
    assert recheck_query(ok, max_boxes=2000).ok


# -- C^1 generators (issue 11, item 4) --------------------------------------------------------

BEARING = """symbarrier: 1
name: bearing
states: [x1, x2]
dynamics: {{x1: 0, x2: -0.01}}
sets:
  initial: {{box: {{x1: [-0.2, 0.2], x2: [0.8, 1]}}}}
  unsafe:  {{box: {{x1: [-0.2, 0.2], x2: [-1, -0.8]}}}}
  domain:  {{box: {{x1: [-2, 2], x2: [-2, 2]}}}}
synthesis:
  template: custom
  basis: ["{phi}", "x1^2", "x2^2", "1"]
  max_iterations: 2
"""


def _template(tmp_path, phi):
    from symbarrier.model.loader import load_model
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    path = tmp_path / "m.yaml"
    path.write_text(BEARING.format(phi=phi))
    spec = load_model(path)
    return build_template(spec, build_closed_loop(spec))


@pytest.mark.parametrize("phi, op", [
    ("atan2(x2, x1 - 5)", "atan2"), ("abs(x1)", "fabs"), ("min(x1, x2)", "fmin"),
    ("max(x1, 0)", "fmax"), ("sqrt(x1^2 + x2^2)", "sqrt"), ("x1 + abs(x2 - 1.5)", "fabs"),
])
def test_non_c1_basis_is_rejected(tmp_path, phi, op):
    with pytest.raises(ModelFileError) as err:
        _template(tmp_path, phi)
    msg = str(err.value)
    assert "synthesis.basis.0" in msg and phi in msg and op in msg


@pytest.mark.parametrize("phi", [
    "atan2(x2, x1 + 5)", "abs(x1 - 5)", "min(x1, x2 + 10)", "sqrt(x1^2 + 1)",
    "sin(x1)*x2 + tanh(x2)", "max(x1^2, -1)",
])
def test_basis_proved_smooth_on_the_domain_is_accepted(tmp_path, phi):
    assert _template(tmp_path, phi).size == 4


X1 = ca.SX.sym("x", 2)


@pytest.mark.parametrize("phi, smooth", [
    (ca.floor(X1[0]), False), (ca.floor(X1[0] / 10 + 0.5), True), (ca.sign(X1[1]), False),
    (ca.sign(X1[1] + 3), True), (ca.if_else(X1[0] > 0, X1[0], 0), False),
    (ca.if_else(X1[0] > -3, X1[0], 0), True), (X1[0] == 0.5, False),
    (ca.atan2(X1[1], X1[0] - 5), False), (ca.hypot(X1[0], X1[1]), False),
    (X1[0] ** 0.5, False), (X1[0] ** 3, True), (ca.asin(X1[0] / 2), False),
    (ca.asin(X1[0] / 3), True), (ca.exp(X1[0]) * ca.log(X1[1] + 3), True),
])
def test_check_c1_on_casadi_ops(phi, smooth):
    """Ops the model grammar does not offer, reached from the Python API."""
    from symbarrier.template.basis import check_c1
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    if smooth:
        check_c1(X1, phi, lo, hi, "phi", None, "basis.0")
    else:
        with pytest.raises(ModelFileError, match="basis.0"):
            check_c1(X1, phi, lo, hi, "phi", None, "basis.0")


def test_bearing_model_is_exit_2(tmp_path):
    from symbarrier.cli import main
    path = tmp_path / "m.yaml"
    path.write_text(BEARING.format(phi="atan2(x2, x1 - 5)"))
    assert main(["verify", str(path)]) == 2


def test_certificate_with_non_c1_basis_is_rejected(tmp_path):
    """recheck and export-smt2 rebuild the template through the same check."""
    import dataclasses

    from symbarrier.certificate import Certificate, Generator
    from symbarrier.conditions.from_certificate import certificate_queries
    from symbarrier.model.loader import load_model
    path = tmp_path / "m.yaml"
    path.write_text(BEARING.format(phi="x1*x2"))
    spec = load_model(path)
    basis = ("atan2(x2, x1 - 5)", "x1^2", "x2^2", "1")   # the cut y = 0, x1 < 5 in the domain
    cert = Certificate(str(path), spec.sha256, "safe", None, spec.states,
                       Generator("-0.5*atan2(x2, x1 - 5) + 0.1*x1^2 + 0.1*x2^2 + 2.5",
                                 (-0.5, 0.1, 0.1, 2.5), None, basis), 1.0, 1e-6,
                       "level_set", "interval", 0, 1, template="custom")
    with pytest.raises(ModelFileError, match="generator.basis.0"):
        certificate_queries(spec, cert)
    ok = dataclasses.replace(cert, generator=Generator("0.1*x1^2 + 0.1*x2^2 + 0.5",
                                                       (0.0, 0.1, 0.1, 0.5), None,
                                                       ("x1*x2", *basis[1:])))
    assert len(certificate_queries(spec, ok)) >= 3


def _atan2_cut_model(tmp_path, lie_region):
    path = tmp_path / "atan2_cut.yaml"
    path.write_text("""symbarrier: 1
name: atan2_cut
states: [x1, x2]
dynamics:
  x1: -x1 + 1.0001*x1*exp(atan2(x2, x1) - pi)
  x2: -x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe:  {outside_box: {x1: [-2, 2], x2: [-2, 2.1]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2.1]}}
synthesis: {template: quadratic, seed_traces: 40, horizon: 5.0, max_iterations: 10, """
                    f"lie_region: {lie_region}}}\n")
    return path


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow),
                                  pytest.param(2, marks=pytest.mark.slow)])
@pytest.mark.parametrize("lie_region", ["level_set", "domain"])
def test_atan2_cut_model_is_not_certified(tmp_path, seed, lie_region):
    """On x2 = 0, x1 < 0: x1' = 1e-4 x1, so (-0.4, 0) in X0 reaches x1 = -2 (issue 11)."""
    from symbarrier.api import verify
    cert = verify(_atan2_cut_model(tmp_path, lie_region), seed=seed)
    assert not cert.safe


def test_network_inputs_with_a_jump_switch_the_mean_value_form_off():
    """The network's activations are continuous; its inputs y(x) may not be."""
    from symbarrier.system.enclosures import NetworkFactor
    from symbarrier.system.enclosures_arb import NetworkArb
    from symbarrier.system.network import Layer, Network
    rng = np.random.default_rng(0)
    net = Network(("y1", "y2"), ("u",), (Layer(rng.normal(0, 1, (4, 2)), np.zeros(4), "relu"),
                                         Layer(rng.normal(0, 1, (1, 4)), np.zeros(1), "purelin")),
                  np.zeros(2), np.ones(2), np.ones(1), np.zeros(1))
    x = ca.SX.sym("x", 2)
    for y, jumpy in [(ca.vertcat(ca.floor(x[0]), x[1]), True),
                     (ca.vertcat(ca.fmax(x[0], 0), ca.fabs(x[1])), False)]:
        factor = NetworkFactor(net, x, y)
        lo, hi = np.array([[0.5, -1.0], [0.2, -1.0]]), np.array([[1.0, 1.0], [0.8, 1.0]])
        *_, jump = factor.enclose(lo, hi, jumps=True)
        assert jump.tolist() == [jumpy, False]
        arb = NetworkArb(factor)
        assert arb.enclose([(0.5, 1.0), (-1.0, 1.0)], jumps=True)[2] is jumpy
        assert arb.enclose([(0.2, 0.8), (-1.0, 1.0)], jumps=True)[2] is False


def test_recheck_rejects_the_old_atan2_cut_certificate(tmp_path):
    """The certificate the old verifier issued for atan2_cut (W = 0.275 (x1^2 + x2^2), l = 1;
    its Lie condition fails on the cut x2 = 0, x1 < 0) is not re-proved any more."""
    from symbarrier.certificate import Certificate, Generator
    from symbarrier.model.loader import load_model
    from symbarrier.verifiers.recheck import recheck_certificate
    spec = load_model(_atan2_cut_model(tmp_path, "level_set"))
    c = (0.2749972267263912, -0.0, 0.2749989317456326)
    cert = Certificate(str(spec.path), spec.sha256, "safe", None, spec.states,
                       Generator(f"{c[0]!r}*x1^2 + {c[2]!r}*x2^2", c, ((2, 0), (1, 1), (0, 2))),
                       1.0, 1e-6, "level_set",
                       "interval", 0, 1)
    report = recheck_certificate(spec, cert, max_boxes=20_000)
    assert not report.ok
    assert [r.query for r in report.results if not r.ok] == ["lie"]


def test_c1_check_refines_the_domain_before_rejecting(tmp_path):
    """|x1^2 - x1 + 1| is smooth (the argument is >= 3/4), though its natural enclosure over
    the whole domain, [-1, 7], contains 0: the check bisects before it rejects."""
    assert _template(tmp_path, "abs(x1^2 - x1 + 1)").size == 4
    with pytest.raises(ModelFileError, match="abs"):
        _template(tmp_path, "abs(x1^2 - x1 - 1)")          # roots at (1 +- sqrt 5) / 2
