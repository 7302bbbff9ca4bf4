"""SMT-LIB2 export (dReal dialect) and its reader: golden files, round trips, vocabulary,
size, and solve-smt2 answers.

Regenerate the golden files with ``SYMBARRIER_REGEN_GOLDEN=1 pytest tests/test_smt2.py``;
without the flag a difference fails the test.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.cli import main as cli_main
from symbarrier.conditions.barrier import initial_query, lie_query, unsafe_query
from symbarrier.conditions.query import Query
from symbarrier.errors import UnsupportedOperatorError
from symbarrier.export.dialects import (
    CORE_WORDS,
    CVC5,
    CVC5_TEMPLATES,
    CVC5_UNSUPPORTED,
    DREAL,
    DREAL_FUNCTIONS,
    READ_WORDS,
    WORD_OPS,
)
from symbarrier.export.printer import (
    NUMERAL_LIMIT,
    RESERVED,
    Header,
    export_queries,
    numeral_tokens,
    numerals_beyond,
    query_to_smt2,
    smt_number,
)
from symbarrier.export.reader import SX_FUNCTIONS, Smt2Error, Sym, parse_sexprs, read_smt2
from symbarrier.graph.instructions import read as read_graph
from symbarrier.graph.ops import OPS
from symbarrier.model.loader import load_model
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.system.sets import Box
from symbarrier.verifiers.smt2_solve import solve_smt2_text

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GOLDEN = HERE / "golden"
REGEN = os.environ.get("SYMBARRIER_REGEN_GOLDEN") == "1"
COMMANDS = ("let", "assert", "declare-fun", "set-logic", "check-sat", "exit")

#: two fixture models with a fixed, hand-chosen quadratic W and level (no synthesis):
#: name -> (model file, W(x), good level, broken level: above min W on U ∩ domain)
MODELS = {
    "linear_tanh": ("tests/data/smt2_linear_tanh.yaml",
                    lambda x: 0.3 * x[0] ** 2 + 0.7 * x[0] * x[1] + x[1] ** 2,
                    "0.3*x1^2 + 0.7*x1*x2 + x2^2", 0.6, 0.8),
    "poly_balls": ("tests/data/smt2_poly_balls.yaml", lambda x: x[0] ** 2 + x[1] ** 2,
                   "x1^2 + x2^2", 1.0, 3.0),
}


def model_queries(key: str, level: float | None = None, band: bool = False):
    """``(spec, queries, header)`` of a fixture model: lie, initial, unsafe (, faces)."""
    path, w, text, good, _ = MODELS[key]
    level = good if level is None else level
    spec = load_model(ROOT / path)
    loop = build_closed_loop(spec)
    x = loop.x
    W = w(x)
    lie = ca.dot(ca.gradient(W, x), loop.f_sx)
    queries = [lie_query(x, lie, 1e-6, spec.domain, spec.initial, spec.unsafe,
                         W - level if band else None),
               initial_query(x, W, level, spec.domain, spec.initial),
               *unsafe_query(x, W, level, spec.domain, spec.unsafe)]
    header = Header(model=spec.name, model_path=path, model_sha256=spec.sha256,
                    certificate="hand-chosen W and level (test fixture)", generator=text,
                    level=level)
    return spec, queries, header


def all_cases():
    """Every (label, spec, query) the round-trip tests run on."""
    out = []
    for key, (_, _, _, good, broken) in MODELS.items():
        for level, band in ((good, False), (broken, False), (good, True)):
            spec, qs, _ = model_queries(key, level, band)
            out.extend((f"{key}-{level}-{'band' if band else 'domain'}-{q.name}", spec, q)
                       for q in qs)
    return out


CASES = all_cases()


def _words(text: str) -> set[str]:
    """Words in head position of an application (let binding lists skipped)."""
    out: set[str] = set()
    stack = list(parse_sexprs(text))
    while stack:
        e = stack.pop()
        if not isinstance(e, list) or not e:
            continue
        if isinstance(e[0], Sym):
            out.add(e[0].name)
            if e[0].name == "let":
                stack.extend(b[1] for b in e[1])
                stack.append(e[2])
                continue
        stack.extend(e[1:] if isinstance(e[0], Sym) else e)
    return out


# -- golden files -----------------------------------------------------------------------------
@pytest.mark.parametrize("key", sorted(MODELS))
def test_golden_files(key, tmp_path):
    spec, queries, header = model_queries(key)
    paths = export_queries(queries, tmp_path, spec.states, header)
    expected_names = {"lie.smt2", "initial.smt2", "unsafe.smt2"} | (
        {"faces.smt2"} if len(queries) == 4 else set())
    assert {p.name for p in paths} == expected_names
    golden_dir = GOLDEN / key
    stale = []
    for p in paths:
        gold = golden_dir / p.name
        text = p.read_text()
        if REGEN:
            golden_dir.mkdir(parents=True, exist_ok=True)
            gold.write_text(text)
        elif not gold.exists() or gold.read_text() != text:
            stale.append(p.name)
    assert not stale, (f"exported {stale} differ from tests/golden/{key}/; if the change is "
                       "intended, rerun with SYMBARRIER_REGEN_GOLDEN=1 and review the diff")


def test_golden_headers_and_structure():
    for key in MODELS:
        for path in sorted((GOLDEN / key).glob("*.smt2")):
            text = path.read_text()
            lines = text.splitlines()
            assert lines[0].startswith("; symbarrier SMT-LIB2 export")
            head = "\n".join(ln for ln in lines if ln.startswith(";"))
            assert "; model: smt2_" in head and "; model sha256: " in head
            assert "; certificate: " in head and "; query " in head
            assert "; expected: unsat" in head
            assert text.rstrip().endswith("(check-sat)\n(exit)")
            assert text.count("(") == text.count(")")
            assert "(>= goal 0)" in text
    faces = (GOLDEN / "poly_balls" / "faces.smt2").read_text()
    assert "(assert (or (= x1 (- (/ 5 2))) (= x1 (/ 5 2)) (= x2 (- (/ 5 2))) (= x2 (/ 5 2))))" \
        in faces
    unsafe = (GOLDEN / "linear_tanh" / "unsafe.smt2").read_text()
    assert "(= x1 (- 2))" in unsafe                     # outside_box: one query on the faces
    assert not (GOLDEN / "linear_tanh" / "faces.smt2").exists()


def test_band_asserts_w_minus_l():
    _, qs, header = model_queries("poly_balls", band=True)
    text = query_to_smt2(qs[0], ("x1", "x2"), header)
    assert "(W_minus_l " in text and "(= W_minus_l 0)" in text
    assert "on W(x) - l = 0" in text


def test_state_names_are_quoted_when_needed():
    x = ca.SX.sym("x", 2)
    q = Query("q", x, x[0] ** 2 + x[1] - 5, ((np.array([-1.0, -1.0]), np.array([1.0, 1.0])),))
    text = query_to_smt2(q, ["min", "theta err"])
    assert "(declare-fun |min| () Real)" in text and "|theta err|" in text
    assert read_smt2(text).names == ("min", "theta err")
    assert solve_smt2_text(text)[0] == "unsat"


# -- round trip ---------------------------------------------------------------------------------
def _points(q: Query, rng, count: int = 1000) -> np.ndarray:
    """Random points of the search boxes (on the faces for degenerate boxes)."""
    per = count // len(q.search) + 1
    X = np.concatenate([rng.uniform(lo, hi, size=(per, q.n)) for lo, hi in q.search])
    return X[:count]


@pytest.mark.parametrize("label,spec,query", CASES, ids=[c[0] for c in CASES])
def test_round_trip(label, spec, query):
    text = query_to_smt2(query, spec.states)
    problem = read_smt2(text)
    assert problem.names == spec.states
    rq = problem.queries()
    assert rq, "the reader found no case to prove"
    rng = np.random.default_rng(0)
    X = _points(query, rng)
    # hull points too, to compare region membership off the search boxes
    lo = np.min([b[0] for b in query.search], axis=0)
    hi = np.max([b[1] for b in query.search], axis=0)
    H = rng.uniform(lo, hi, size=(1000, query.n))
    g0 = np.asarray(query.goal()(X.T)).ravel()
    for r in rq:
        g1 = np.asarray(r.goal()(X.T)).ravel()
        np.testing.assert_allclose(g1, g0, rtol=1e-12, atol=1e-300)
        if query.band_sx is not None:
            b0 = np.asarray(query.band()(X.T)).ravel()
            b1 = np.asarray(r.band()(X.T)).ravel()
            np.testing.assert_allclose(b1, b0, rtol=1e-12, atol=1e-300)
    for P in (X, H):
        orig = query.in_region(P, band_tol=math.inf)
        back = np.any([r.in_region(P, band_tol=math.inf) for r in rq], axis=0)
        np.testing.assert_array_equal(back, orig)


# -- vocabulary -------------------------------------------------------------------------------
def test_vocabulary_of_exported_files(tmp_path):
    allowed = set(DREAL_FUNCTIONS) | set(CORE_WORDS) | set(COMMANDS)
    texts = [p.read_text() for p in GOLDEN.glob("*/*.smt2")]
    texts += [query_to_smt2(q, s.states) for _, s, q in CASES]
    assert len(texts) > 10
    for text in texts:
        words = _words(text)
        # let-bound names never appear in head position; everything else must be allowed
        assert words <= allowed, words - allowed


#: function words of dReal 4's SMT-LIB scanner (dreal/smt2/scanner.ll: TK_EXP ... TK_POW,
#: with its aliases arcsin arccos arctan arctan2 ^), the oracle for the derived word sets
DREAL_SCANNER_WORDS = frozenset({
    "exp", "log", "abs", "sin", "cos", "tan", "asin", "arcsin", "acos", "arccos", "atan",
    "arctan", "atan2", "arctan2", "sinh", "cosh", "tanh", "min", "max", "sqrt", "^", "pow"})


def test_dialect_words_are_derived_from_the_op_table():
    table_words = {w for row in OPS.values() if row.smt
                   for w in re.findall(r"\(\s*([^\s()]+)", row.smt)} - set(CORE_WORDS)
    assert set(DREAL.functions) == table_words == set(DREAL_FUNCTIONS)
    assert table_words <= DREAL_SCANNER_WORDS, table_words - DREAL_SCANNER_WORDS
    # the reader accepts exactly dReal's words, and lowers each through the op it came from
    assert set(READ_WORDS) == DREAL_SCANNER_WORDS
    assert set(SX_FUNCTIONS) == set(WORD_OPS) == table_words
    for word, (code, arity) in WORD_OPS.items():
        args = " ".join("{%d}" % k for k in range(arity))
        assert OPS[code].smt == f"({word} {args})", (word, OPS[code])
    # cvc5's words are the table's with its own rows (x^k: sqrt and products), all readable
    cvc5_words = {w for row in OPS.values()
                  if row.smt and row.code not in CVC5_UNSUPPORTED and row.code != ca.OP_CONSTPOW
                  for w in re.findall(r"\(\s*([^\s()]+)",
                                      CVC5_TEMPLATES.get(row.code, row.smt))}
    assert set(CVC5.functions) == (cvc5_words | {"sqrt"}) - set(CORE_WORDS)
    assert set(CVC5.functions) <= set(READ_WORDS)
    assert set(READ_WORDS) | set(CVC5.functions) | set(CORE_WORDS) <= RESERVED


def _op_expr(row, x: ca.SX) -> ca.SX:
    """The op of ``row`` on ``x[0]`` (and ``x[1]``); CONSTPOW gets the exponent 2.5 (CasADi
    turns integer exponents into products)."""
    if row.code == ca.OP_CONSTPOW:
        return ca.SX.binary(row.code, x[0], ca.SX(2.5))
    if row.arity == 1:
        return ca.SX.unary(row.code, x[0])
    return ca.SX.binary(row.code, x[0], x[1])


def _op_box(rule: str) -> tuple[np.ndarray, np.ndarray]:
    """A box inside the natural domain of op ``rule`` (the arguments are ``x1``, ``x2``)."""
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    if rule in ("log", "sqrt", "pow", "constpow"):
        lo[0] = 0.25
    elif rule in ("asin", "acos"):
        lo[0], hi[0] = -0.9, 0.9
    elif rule == "tan":
        lo[0], hi[0] = -1.2, 1.2
    elif rule == "inv":
        lo[0] = 0.5
    elif rule == "div":
        lo[1] = 0.5
    elif rule == "log1p":
        lo[0] = -0.5
    return lo, hi


SMT_OPS = [row for row in OPS.values() if row.smt is not None]


@pytest.mark.parametrize("dialect", [DREAL, CVC5], ids=lambda d: d.name)
@pytest.mark.parametrize("row", SMT_OPS, ids=lambda r: r.name)
def test_every_op_round_trips(row, dialect):
    """print -> read -> evaluate equals CasADi's value of the op, at random points of a box in
    its domain and on a grid (where comparisons, ``sign`` and logic switch)."""
    x = ca.SX.sym("x", 2)
    expr = _op_expr(row, x)
    f = ca.Function("op", [x], [expr])
    assert row.code in {n.code for n in read_graph(f).nodes if n.kind == "op"}
    lo, hi = _op_box(row.rule)
    q = Query(row.name, x, expr, ((lo, hi),))
    if dialect is CVC5 and (row.code in CVC5_UNSUPPORTED or row.code == ca.OP_CONSTPOW):
        with pytest.raises(UnsupportedOperatorError, match="cvc5"):
            query_to_smt2(q, dialect=dialect)
        return
    text = query_to_smt2(q, dialect=dialect)
    assert _words(text) <= set(dialect.functions) | set(CORE_WORDS) | set(COMMANDS)
    (back,) = read_smt2(text).queries()
    np.testing.assert_array_equal(back.search[0][0], lo)
    np.testing.assert_array_equal(back.search[0][1], hi)
    rng = np.random.default_rng(row.code)
    grid = np.array(np.meshgrid(*[np.linspace(-1, 1, 5)] * 2)).reshape(2, -1).T
    X = np.concatenate([rng.uniform(lo, hi, size=(300, 2)),
                        grid[np.all((grid >= lo) & (grid <= hi), axis=1)]])
    want = np.asarray(f(X.T)).ravel()
    got = np.asarray(back.goal()(X.T)).ravel()
    assert np.all(np.isfinite(want))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_op_without_dreal_word_raises():
    x = ca.SX.sym("x", 1)
    q = Query("floor", x, ca.floor(x[0]) - 3, ((np.array([0.0]), np.array([1.0])),))
    with pytest.raises(UnsupportedOperatorError, match="OP_FLOOR"):
        query_to_smt2(q)


# -- numbers --------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_numbers_are_exact(v):
    text = smt_number(v)
    problem = read_smt2(f"(declare-fun x () Real)(assert (= x {text}))")
    (q,) = problem.queries()
    lo, hi = q.search[0]
    assert lo[0] == hi[0] == v or (v == 0 and lo[0] == 0)


def test_number_forms():
    assert smt_number(0.5) == "(/ 1 2)"
    assert smt_number(-3.0) == "(- 3)"
    assert smt_number(0.0) == smt_number(-0.0) == "0"
    assert smt_number(2.0 ** 53) == "9007199254740992"
    assert smt_number(0.1) == "(/ 3602879701896397 9007199254740992 4)"     # 0.1 = p / 2^55
    assert smt_number(2.0 ** 70) == "(* 1 9007199254740992 131072)"
    assert smt_number(-(2.0 ** 53 + 2)) == "(- (* 4503599627370497 2))"
    for v in (1e-300, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 2.0 ** 70):
        assert not numerals_beyond(smt_number(v)), v
    with pytest.raises(ValueError):
        smt_number(math.inf)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_numeral_of_a_number_is_within_dreal_limit(v):
    """dReal reads an integer numeral only if |n| <= 2^53 (dreal/util/math.cc,
    convert_int64_to_double); every double is still printed exactly (read back above)."""
    text = smt_number(v)
    tokens = numeral_tokens(text)
    assert tokens and all(t.isdigit() and int(t) <= NUMERAL_LIMIT for t in tokens), text


def test_numeral_scanner():
    text = ("; comment 72057594037927936\n(declare-fun |x 99999999999999999999| () Real)\n"
            "(assert (<= (/ 1 72057594037927936) x t123 -9007199254740993 1.5 9007199254740992))")
    assert numeral_tokens(text) == ["1", "72057594037927936", "-9007199254740993", "1.5",
                                    "9007199254740992"]
    assert numerals_beyond(text) == ["72057594037927936", "-9007199254740993"]


def _exported_texts() -> list[tuple[str, str]]:
    """(label, text) of every golden file and of every file the exporter writes in tests."""
    out = [(str(p.relative_to(HERE)), p.read_text()) for p in sorted(GOLDEN.glob("**/*.smt2"))]
    out += [(label, query_to_smt2(q, s.states)) for label, s, q in CASES]
    out.append(("layer-250", query_to_smt2(_layer_query(250))))
    return out


def test_no_numeral_beyond_dreal_limit_in_exported_and_golden_files():
    texts = _exported_texts()
    assert len([t for t in texts if t[0].startswith("golden")]) == 7
    counts = 0
    for label, text in texts:
        tokens = numeral_tokens(text)
        counts += len(tokens)
        assert not numerals_beyond(text), (label, numerals_beyond(text)[:5])
        assert all(t.isdigit() for t in tokens), (label, "decimal or signed numeral")
    assert counts > 1000


# -- size -----------------------------------------------------------------------------------
def _layer_query(neurons: int, seed: int = 0) -> Query:
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", 2)
    Wi, b, v = rng.normal(size=(neurons, 2)), rng.normal(size=neurons), rng.normal(size=neurons)
    u = ca.dot(ca.DM(v), ca.tanh(ca.mtimes(ca.DM(Wi), x) + ca.DM(b))) / neurons
    f = ca.vertcat(x[1], u)
    W = x[0] ** 2 + x[0] * x[1] + x[1] ** 2
    dom = Box(np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    x0 = Box(np.array([-0.1, -0.1]), np.array([0.1, 0.1]))
    from symbarrier.system.sets import OutsideBox
    return lie_query(x, ca.dot(ca.gradient(W, x), f), 1e-6, dom, x0, OutsideBox(dom))


def test_size_is_linear_in_neurons():
    small = len(query_to_smt2(_layer_query(250)))
    big = len(query_to_smt2(_layer_query(1000)))
    assert big < 300 * 1000                     # ~4 exact constants per neuron
    assert big / small < 4.4                    # linear, not quadratic
    text = query_to_smt2(_layer_query(1000))
    assert text.count("(tanh ") == 1000         # every neuron printed once
    problem = read_smt2(text)                   # and the reader copes with it
    assert len(problem.queries()) == 1


# -- the reader on hand-written scripts ----------------------------------------------------------
PLAIN = """; a dReal benchmark-style script
(set-logic QF_NRA)
(set-info :status unsat)
(declare-fun x () Real)
(declare-const y Real)
(define-fun r2 () Real (+ (* x x) (* y y)))
(assert (<= -1 x))
(assert (<= x 1.0))   ; decimal
(assert (and (>= y (- 1)) (<= y 1)))
(assert (=> (> x 2) (< y -5)))
(assert (let ((a x)) (let ((a (* a 2)) (b a)) (> (- a b (- 0) 0) {c}))))
(assert (<= r2 (ite (< x 0) 4 (/ 9 2))))
(check-sat)
(exit)
"""


def test_reader_plain_dreal_style():
    answer, r = solve_smt2_text(PLAIN.replace("{c}", "3"))
    assert answer == "unsat" and r.proved
    answer, r = solve_smt2_text(PLAIN.replace("{c}", "0.5"))
    assert answer.startswith("delta-sat with delta = 0.001")
    lines = answer.splitlines()
    assert lines[1].startswith("x : [") and lines[2].startswith("y : [")
    lo = float(lines[1].split("[")[1].split(",")[0])
    assert lo >= 0.5 - 1e-3                    # a - b = x > 0.5 on the witness


def test_reader_disjunction_splits_into_cases():
    text = """(declare-fun x () Real)
    (assert (<= 0 x)) (assert (<= x 1))
    (assert (or (>= (* x x) 2) (<= (sin x) (- 1))))
    (check-sat)"""
    problem = read_smt2(text)
    assert len(problem.queries()) == 2
    assert solve_smt2_text(text)[0] == "unsat"


@pytest.mark.parametrize("text,match", [
    ("(declare-fun x () Real)(assert (>= (* x x) 2))", "unbounded"),
    ("(declare-fun x () Real)(assert (>= z 2))", "unknown symbol 'z'"),
    ("(declare-fun x () Int)(assert (>= x 2))", "only Real"),
    ("(declare-fun x () Real)(assert (>= x 2)", "never closed"),
    ("(declare-fun x () Real)(get-proof)", "unsupported command"),
    ("(declare-fun x () Real)(assert (+ x 1))", "needs a formula"),
    ("(declare-fun x () Real)(assert (>= (frobnicate x) 1))", "unknown function"),
])
def test_reader_errors(text, match):
    with pytest.raises(Smt2Error, match=match):
        read_smt2(text).queries()


# -- solve-smt2 answers ----------------------------------------------------------------------
def _parse_box(answer: str) -> np.ndarray:
    lines = answer.splitlines()[1:]
    lo = [float(ln.split("[")[1].split(",")[0]) for ln in lines]
    hi = [float(ln.split(",")[1].rstrip("]")) for ln in lines]
    return np.array(lo), np.array(hi)


@pytest.mark.parametrize("key", sorted(MODELS))
def test_solve_valid_and_broken(key):
    spec, qs, header = model_queries(key)
    for q in qs:
        answer, r = solve_smt2_text(query_to_smt2(q, spec.states, header))
        assert answer == "unsat", (q.name, r.message)
    level = MODELS[key][4]
    _, broken, _ = model_queries(key, level)
    unsafe = broken[2]
    answer, r = solve_smt2_text(query_to_smt2(unsafe, spec.states))
    assert answer.startswith("delta-sat with delta = "), answer
    lo, hi = _parse_box(answer)
    assert np.all(hi - lo <= 1e-3)
    centre = 0.5 * (lo + hi)
    goal = float(unsafe.goal()(centre))             # CasADi point evaluation
    assert goal >= 0 and unsafe.in_region(centre[None, :])[0]


# -- command line ----------------------------------------------------------------------------------
def _cli(argv: list[str]) -> int:
    """The exit code of ``symbarrier ARGV`` (the commands raise; cli.main maps errors)."""
    return cli_main(argv)


def test_cli_solve_smt2(tmp_path, capsys):
    spec, qs, header = model_queries("linear_tanh")
    good = export_queries(qs, tmp_path / "good", spec.states, header)
    assert all(_cli(["solve-smt2", str(p)]) == 0 for p in good)
    lines = capsys.readouterr().out.splitlines()
    # issue 17: each answer is followed by a '; ' line that spells out its meaning
    assert [ln for ln in lines if not ln.startswith("; ")] == ["unsat"] * len(good)
    assert [ln.split(" (")[0] for ln in lines if ln.startswith("; ")] == \
        ["; unsat: no point satisfies the query, so the condition holds"] * len(good)
    _, broken, _ = model_queries("linear_tanh", 0.8)
    (bad,) = [p for p in export_queries(broken, tmp_path / "bad", spec.states)
              if p.name == "unsafe.smt2"]
    assert _cli(["solve-smt2", str(bad), "--delta", "1e-4"]) == 1
    assert capsys.readouterr().out.startswith("delta-sat with delta = 0.0001\nx1 : [")


def test_cli_solve_smt2_warns_of_numerals_dreal_refuses(tmp_path, capsys):
    f = tmp_path / "old.smt2"
    f.write_text("(declare-fun x () Real)(assert (<= 0 x))(assert (<= x 1))\n"
                 "(assert (>= x (/ 4166924400529135 72057594037927936)))(check-sat)\n")
    assert _cli(["solve-smt2", str(f)]) == 1                  # still answered: delta-sat
    err = capsys.readouterr().err
    assert "1 numeral(s) above 2^53" in err and "72057594037927936" in err


def test_cli_bad_input(tmp_path, capsys):
    junk = tmp_path / "junk.smt2"
    junk.write_text("(declare-fun x () Real)\n(assert (>= (* x x) 2))\n(check-sat)\n")
    assert _cli(["solve-smt2", str(junk)]) == 2
    err = capsys.readouterr().err
    assert "unbounded" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert _cli(["solve-smt2", str(tmp_path / "missing.smt2")]) == 2
    assert "cannot read" in capsys.readouterr().err
    junk.write_text("(assert (>= x")
    assert _cli(["solve-smt2", str(junk)]) == 2
    assert _cli(["solve-smt2", str(junk), "--delta", "0"]) == 2


def test_cli_export_smt2_rejects_bad_certificate(tmp_path, capsys):
    cert = tmp_path / "cert.json"
    cert.write_text("{not json")
    code = _cli(["export-smt2", str(ROOT / MODELS["linear_tanh"][0]), str(cert),
                 "--out", str(tmp_path / "out")])
    assert code == 2 and "malformed certificate" in capsys.readouterr().err


# -- the shipped models, end to end --------------------------------------------------------------
@pytest.mark.parametrize("model", ["models/dubins/dubins_tanh_expr.yaml",
                                   "models/examples/polynomial_balls.yaml"])
def test_shipped_model_verify_export_solve(model, tmp_path, capsys):
    from symbarrier.api import verify
    model = ROOT / model
    cert_path = tmp_path / "cert.json"
    cert = verify(model, seed=0, certificate=cert_path)
    assert cert.safe, cert.reason
    out = tmp_path / "smt2"
    assert _cli(["export-smt2", str(model), str(cert_path), "--out", str(out)]) == 0
    files = sorted(out.glob("*.smt2"))
    assert {p.name for p in files} >= {"lie.smt2", "initial.smt2", "unsafe.smt2"}
    capsys.readouterr()
    for p in files:
        head = [ln for ln in p.read_text().splitlines() if ln.startswith(";")]
        assert any(ln.startswith("; certificate: " + str(cert_path)) for ln in head)
        assert f"; model sha256: {cert.model_sha256}" in head
        assert not numerals_beyond(p.read_text()), p.name          # dReal reads it
        assert _cli(["solve-smt2", str(p)]) == 0, p.name
        assert capsys.readouterr().out.splitlines()[0] == "unsat"     # then its meaning


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-ra"]))


# -- solve-smt2: reasons, --max-boxes, --json (issue 17) ---------------------------------------
_BOX2 = ("(declare-fun x1 () Real)\n(declare-fun x2 () Real)\n(assert (<= -1 x1))\n"
         "(assert (<= x1 1))\n(assert (<= -1 x2))\n(assert (<= x2 1))\n")
# (x1 - x2)^2 + sin(7 x1)/2 <= 4 + 0.33 < 4.4 on the box: unsat, after some splitting
HARD = _BOX2 + "(assert (>= (+ (* x1 x1) (* -2 x1 x2) (* x2 x2) (* 0.5 (sin (* 7 x1)))) 4.4))\n"
# x1^2 + x2^2 > 2 is unsat, but only the corners come close: undecided boxes of width delta
TOUCH = _BOX2 + "(assert (> (+ (* x1 x1) (* x2 x2)) 2))\n"
# x1^2 + x2^2 >= 0.5 holds at many points: a counterexample
SAT = _BOX2 + "(assert (>= (+ (* x1 x1) (* x2 x2)) 0.5))\n"


def _solve(tmp_path, capsys, text: str, *flags: str) -> tuple[int, str]:
    f = tmp_path / "q.smt2"
    f.write_text(text + "(check-sat)\n")
    code = _cli(["solve-smt2", str(f), *flags])
    return code, capsys.readouterr().out


def test_solve_smt2_unknown_names_the_box_budget(tmp_path, capsys):
    code, out = _solve(tmp_path, capsys, HARD)
    assert code == 0 and out.splitlines()[0] == "unsat"
    code, out = _solve(tmp_path, capsys, HARD, "--max-boxes", "10")
    assert code == 1 and out.splitlines()[0] == "unknown"
    assert "; unknown: undecided: a budget ran out before an answer; not a counterexample" \
        in out and "box budget of 10 boxes spent" in out and "raise --max-boxes" in out
    code, out = _solve(tmp_path, capsys, HARD, "--max-boxes", "10", "--json")
    data = json.loads(out)
    assert code == 1 and (data["outcome"], data["reason"]) == ("unknown", "box_budget")
    assert data["max_boxes"] == 10 and data["boxes"] >= 10 and data["answer"] == "unknown"
    assert _cli(["solve-smt2", str(tmp_path / "q.smt2"), "--max-boxes", "0"]) == 2


def test_solve_smt2_unknown_names_the_time_limit(tmp_path, capsys):
    code, out = _solve(tmp_path, capsys, HARD, "--seconds", "1e-9", "--json")
    data = json.loads(out)
    assert code == 1 and (data["outcome"], data["reason"]) == ("unknown", "time_limit")
    assert "raise --seconds" in data["detail"]


def test_solve_smt2_spells_out_delta_sat_and_sat(tmp_path, capsys):
    code, out = _solve(tmp_path, capsys, TOUCH, "--delta", "0.01")
    assert code == 1 and out.startswith("delta-sat with delta = 0.01\nx1 : [")
    assert "; delta-sat: an undecided box of width <= delta; not a counterexample" in out
    data = json.loads(_solve(tmp_path, capsys, TOUCH, "--delta", "0.01", "--json")[1])
    assert data["reason"] == "delta_box_undecided" and "point" not in data
    lo, hi = np.array(data["box"]).T
    assert np.all(hi - lo <= 0.01) and np.all(np.abs(lo) > 0.9)       # near a corner
    code, out = _solve(tmp_path, capsys, SAT)
    assert code == 1 and "; sat: a counterexample" in out and "at the point x1 = " in out
    data = json.loads(_solve(tmp_path, capsys, SAT, "--json")[1])
    assert (data["outcome"], data["reason"]) == ("sat", "counterexample")
    p = np.array(data["point"])
    assert np.all(np.abs(p) <= 1) and p @ p >= 0.5                     # really satisfies it


def test_backends_json(capsys):
    assert _cli(["backends", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows][0] == "interval" and rows[0]["available"] is True
    assert all(set(r) == {"name", "available", "detail"} for r in rows)
