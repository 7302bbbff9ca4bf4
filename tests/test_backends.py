"""Verifier registry and the optional backends dReal and cvc5.

cvc5 tests carry ``@pytest.mark.smt`` and dReal tests ``@pytest.mark.dreal``; both become
skips with a reason when the backend is missing.  The dReal wrapper itself (output parsing,
witness checks, lowering to dReal's Python API, the SMT-LIB runs of the ``dreal`` program,
the availability probe) is tested with the fakes of ``tests/fake_dreal.py``, which mirror
dReal's real Python API and program (the names checked, and where, are listed there), so it
is covered on machines without dReal.
"""

from __future__ import annotations

import glob
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symbarrier.conditions.query import Query
from symbarrier.errors import BackendUnavailableError, UnsupportedOperatorError, VerificationError
from symbarrier.export.dialects import CVC5
from symbarrier.export.printer import export_queries, numerals_beyond, query_to_smt2
from symbarrier.export.reader import read_smt2
from symbarrier.model.spec import VerifierBudget
from symbarrier.verdicts import Verdict
from symbarrier.verifiers import dreal as dreal_backend
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.cvc5 import Cvc5Verifier
from symbarrier.verifiers.dreal import DRealVerifier, _to_dreal, parse_dreal_output
from symbarrier.verifiers.registry import (
    VERIFIERS,
    UnknownVerifierError,
    backend_table,
    get_verifier,
    verifier_class,
)

from . import fake_dreal
from .test_smt2 import MODELS, ROOT, SMT_OPS, _cli, _layer_query, _op_box, _op_expr, model_queries
from .verifier_corpus import CORPUS

DREAL_MISSING = DRealVerifier.unavailable_reason()
CVC5_MISSING = Cvc5Verifier.unavailable_reason()
needs_dreal = pytest.mark.skipif(
    DREAL_MISSING is not None,
    reason="dReal not installed (needs IBEX 2.7.4; `symbarrier backends` says how to get it)")
needs_cvc5 = pytest.mark.skipif(CVC5_MISSING is not None, reason=str(CVC5_MISSING))


def model_cases():
    """(label, query, None) for the fixture models at their good and broken levels."""
    out = []
    for key, (_, _, _, good, broken) in MODELS.items():
        for level in (good, broken):
            for band in (False, True):
                _, qs, _ = model_queries(key, level, band)
                out.extend((f"{key}-l{level}{'-band' if band else ''}-{q.name}", q)
                           for q in qs if not band or q.name == "lie")
    return out


# -- registry ---------------------------------------------------------------------------------
def test_registry_order_and_lookup():
    assert [v.name for v in VERIFIERS] == ["interval", "dreal", "cvc5"]
    from symbarrier.verifiers.names import NAMES
    assert tuple(v.name for v in VERIFIERS) == NAMES    # the data table and the classes agree
    assert VERIFIERS[0] is BranchAndPrune
    assert verifier_class("INTERVAL") is BranchAndPrune
    assert verifier_class("branch_and_prune") is BranchAndPrune
    assert verifier_class(Cvc5Verifier) is Cvc5Verifier
    v = get_verifier("interval", seed=3)
    assert isinstance(v, BranchAndPrune) and v.seed == 3
    assert get_verifier(v) is v
    with pytest.raises(UnknownVerifierError, match="did you mean 'dreal'"):
        get_verifier("dreel")
    with pytest.raises(ValueError):
        get_verifier("z3")


def test_backend_table_says_why():
    rows = {name: (ok, reason) for name, ok, reason in backend_table()}
    assert set(rows) == {"interval", "dreal", "cvc5"}
    assert rows["interval"][0]
    if not rows["dreal"][0]:
        reason = rows["dreal"][1]
        assert "IBEX 2.7.4" in reason and "dreal/dreal4" in reason and "install" in reason
        with pytest.raises(BackendUnavailableError, match="IBEX 2.7.4"):
            get_verifier("dreal")
    if not rows["cvc5"][0]:
        assert "pip install" in rows["cvc5"][1]


def test_cli_backends(capsys):
    assert _cli(["backends"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == ["interval", "dreal", "cvc5"]
    assert out[0].split()[1] == "available"


def test_cli_unavailable_backend_exit_3(tmp_path, capsys):
    if DREAL_MISSING is None:
        pytest.skip("dReal is installed here")
    f = tmp_path / "q.smt2"
    f.write_text("(declare-fun x () Real)(assert (<= 0 x))(assert (<= x 1))(check-sat)")
    assert _cli(["solve-smt2", str(f), "--verifier", "dreal"]) == 3
    assert "IBEX 2.7.4" in capsys.readouterr().err


def test_availability_check_imports_only_installed_dreal():
    """cvc5 is checked without importing it; dReal's module is imported only when it is
    installed (that import is the check: a wheel without libibex.so fails there)."""
    code = ("import sys, importlib.util; from symbarrier.verifiers.registry import backend_table;"
            "backend_table(); print(sorted(m for m in ('dreal', 'cvc5') if m in sys.modules),"
            " importlib.util.find_spec('dreal') is not None)")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=root).stdout.strip()
    imported, installed = out.rsplit(" ", 1)
    assert imported == ("['dreal']" if installed == "True" else "[]")


# -- dReal wrapper without dReal -----------------------------------------------------------------
def test_parse_dreal_output():
    assert parse_dreal_output("unsat\n") == ("unsat", {})
    status, box = parse_dreal_output("delta-sat with delta = 0.001\nx1 : [0.5, 0.75]\n"
                                     "|x 2| : [-1, -1]\n")
    assert status == "delta-sat" and box == {"x1": (0.5, 0.75), "x 2": (-1.0, -1.0)}
    # dReal's Box printer: 19 significant digits; IBEX builds print [lo, hi] or [lo,hi]
    status, box = parse_dreal_output("delta-sat with delta = 0.0001\n"
                                     "x1 : [0.4999000000000000110,0.5]\n"
                                     "x2 : [-inf, 1.000000000000000000]")
    assert box == {"x1": (0.4999, 0.5), "x2": (-math.inf, 1.0)}
    assert parse_dreal_output("")[0] == "unknown"
    assert parse_dreal_output("(error \"line 1: syntax error\")")[0] == "unknown"


def _fake_dreal(tmp_path, stdout: str):
    """A scripted ``dreal``: prints ``stdout`` whatever the file (for answers the realistic
    fake of tests/fake_dreal.py would not give, like a box that misses)."""
    exe = tmp_path / "dreal"
    exe.write_text("#!/bin/sh\n" + "".join(f"echo '{ln}'\n" for ln in stdout.splitlines()))
    exe.chmod(0o755)
    return str(exe)


def test_dreal_executable_counterexample_and_delta_sat(tmp_path):
    q = dict((n, b) for n, b, _ in CORPUS)["level_too_low"]()   # W(0.5, 0.5) = 0.5 > 0.45
    hit = _fake_dreal(tmp_path, "delta-sat with delta = 0.001\nx1 : [0.4999, 0.5]\n"
                                "x2 : [0.4999, 0.5]")
    r = DRealVerifier(executable=hit).check(q)
    assert r.verdict is Verdict.COUNTEREXAMPLE
    assert float(q.goal()(r.counterexamples[0])) >= 0
    miss = _fake_dreal(tmp_path, "delta-sat with delta = 0.001\nx1 : [0, 0.001]\n"
                                 "x2 : [0, 0.001]")
    r = DRealVerifier(executable=miss).check(q)
    assert r.verdict is Verdict.DELTA_SAT and r.box is not None    # never a counterexample
    ok = _fake_dreal(tmp_path, "unsat")
    assert DRealVerifier(executable=ok).check(q).verdict is Verdict.PROVED


# -- the fake dReal module: dReal's real Python API -------------------------------------------
@pytest.fixture
def fake_module(monkeypatch, tmp_path):
    """The fake module installed as ``dreal``, with no dReal executable to be found."""
    fake = fake_dreal.make_module(sample_box=(-2.0, 2.0))
    monkeypatch.setitem(sys.modules, "dreal", fake)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(dreal_backend, "OPT_GLOB", str(tmp_path / "none" / "dreal"))
    return fake


def test_fake_module_has_dreal_names_only():
    """The fake has dReal's names (dreal/dreal_py.cc, dreal/__init__.py; listed in
    tests/fake_dreal.py) and lacks the ones dReal lacks: abs, min, max, __rpow__."""
    m = fake_dreal.make_module()
    for name in ("Variable", "Expression", "Formula", "Interval", "Box", "Config", "exp",
                 "log", "sqrt", "pow", "sin", "cos", "tan", "asin", "acos", "atan", "atan2",
                 "sinh", "cosh", "tanh", "Min", "Max", "if_then_else", "logical_and",
                 "logical_or", "logical_not", "And", "Or", "Not", "Implies", "Iff",
                 "CheckSatisfiability", "Minimize", "__version__"):
        assert hasattr(m, name), name
    for name in ("abs", "min", "max", "logical_xor", "CheckSat"):
        with pytest.raises(AttributeError):
            getattr(m, name)
    x = m.Variable("x")
    assert isinstance(abs(x), m.Expression) and isinstance(abs(x + 1), m.Expression)
    with pytest.raises(TypeError):
        2.0 ** x                                        # Expression has no __rpow__
    with pytest.raises(TypeError):
        m.And(x <= 1, True)                             # only Formulas
    with pytest.raises(AssertionError):
        m.And()
    f = m.And(x <= 1, 0 <= x)
    assert m.CheckSatisfiability(f, 1e-3) is not None
    assert m.CheckSatisfiability(m.And(x <= 1, x >= 2), 1e-3) is None


def _abs_min_max_query() -> Query:
    """abs, min, max, a constant-base pow and an ite: the words dReal spells differently."""
    x = ca.SX.sym("x", 2)
    box = ((np.array([-1.0, -1.0]), np.array([1.0, 1.0])),)
    g = (ca.fabs(x[0]) + ca.fmin(x[0], x[1]) - ca.fmax(x[1], 0.3) + 2 ** x[0] + x[1] ** 3
         + ca.sqrt(x[0] + 2) + ca.if_else(x[0] > 0, x[1], -x[1]) - 2.5)
    return Query("abs_min_max", x, g, box)


def _lowered_values(fake, q: Query, P: np.ndarray) -> np.ndarray:
    formula, variables = _to_dreal(read_smt2(query_to_smt2(q)), fake)
    env = {v: P[:, i] for i, v in enumerate(variables)}
    return np.broadcast_to(fake_dreal._evaluate(formula, env), (len(P),))


def test_dreal_lowering_matches_casadi():
    fake = fake_dreal.make_module()
    rng = np.random.default_rng(1)
    cases = [(name, build()) for name, build, _ in CORPUS]
    cases.append(("abs_min_max", _abs_min_max_query()))
    for name, q in cases:
        P = rng.uniform(-2, 2, size=(2000, q.n))
        got = _lowered_values(fake, q, P)
        g = np.asarray(q.goal()(P.T)).ravel()
        want = q.in_region(P) & (g >= 0)
        np.testing.assert_array_equal(got, want, err_msg=name)
    assert 0 < want.sum() < len(P)                      # abs_min_max: both answers occur


@pytest.mark.parametrize("row", SMT_OPS, ids=lambda r: r.name)
def test_every_dreal_word_lowers_to_dreals_api(row):
    """Each op with a dReal word, printed, read and lowered to dReal's Python API (the fake's
    names are dReal's), decides ``op(x) >= c`` as CasADi does at random points of its box."""
    x = ca.SX.sym("x", 2)
    expr = _op_expr(row, x)
    lo, hi = _op_box(row.rule)
    P = np.random.default_rng(row.code).uniform(lo, hi, size=(500, 2))
    v = np.asarray(ca.Function("f", [x], [expr])(P.T)).ravel()
    c = 0.5 * (v.min() + v.max()) if v.max() > v.min() else v.min() - 0.5
    got = _lowered_values(fake_dreal.make_module(), Query(row.name, x, expr - c, ((lo, hi),)), P)
    clear = np.abs(v - c) > 1e-9 * (1 + np.abs(v))       # not decided by rounding
    assert clear.sum() > 450
    np.testing.assert_array_equal(got[clear], (v >= c)[clear])


def test_dreal_module_path_agrees_with_corpus(fake_module):
    for name, build, expected in CORPUS:
        if name == "tiny_corner":
            continue                            # a 5e-4 triangle: sampling cannot hit it
        r = DRealVerifier().check(build())
        assert r.verdict.value == expected, name
    assert len(fake_module.calls) == len(CORPUS) - 1   # every query went to the module


def test_dreal_module_converts_10000_neurons_iteratively(fake_module):
    """A 10 000-neuron tanh layer in closed loop: read back and lowered with no
    RecursionError, in bounded time, to the same function as the CasADi graph."""
    q = _layer_query(10_000)
    t0 = time.perf_counter()
    text = query_to_smt2(q)
    problem = read_smt2(text)
    t1 = time.perf_counter()
    formula, variables = _to_dreal(problem, fake_module)
    t2 = time.perf_counter()
    assert t2 - t1 < 20, f"lowering took {t2 - t1:.1f} s"
    rng = np.random.default_rng(3)
    P = rng.uniform(-1, 1, size=(64, 2))
    got = np.broadcast_to(fake_dreal._evaluate(formula, {v: P[:, i] for i, v in
                                                        enumerate(variables)}), (64,))
    g = np.asarray(q.goal()(P.T)).ravel()
    np.testing.assert_array_equal(got, q.in_region(P) & (g >= 0))
    print(f"10k neurons: export+read {t1 - t0:.2f} s, lowering {t2 - t1:.2f} s")


# -- availability: the import is tried for real -------------------------------------------------
LIBIBEX = "libibex.so: cannot open shared object file: No such file or directory"


@pytest.fixture
def broken_module(monkeypatch, tmp_path):
    """A ``dreal`` package on sys.path whose import fails like a wheel without IBEX."""
    pkg = tmp_path / "site" / "dreal"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(f"raise ImportError({LIBIBEX!r})\n")
    monkeypatch.delitem(sys.modules, "dreal", raising=False)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(dreal_backend, "OPT_GLOB", str(tmp_path / "none" / "dreal"))
    return tmp_path / "site"


def test_backends_reports_a_module_that_fails_to_import(broken_module, capsys):
    module, why = dreal_backend.probe_module()
    assert module is None and LIBIBEX in why and "libibex-dev" in why
    rows = {name: (ok, reason) for name, ok, reason in backend_table()}
    ok, reason = rows["dreal"]
    assert not ok and LIBIBEX in reason and "ppa:dreal/dreal" in reason
    assert "dreal/dreal4" in reason
    assert _cli(["backends"]) == 0
    line = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("dreal")][0]
    assert "unavailable" in line and LIBIBEX in line
    with pytest.raises(BackendUnavailableError, match="libibex"):
        get_verifier("dreal")


def test_solve_smt2_with_broken_module_is_exit_3(broken_module, tmp_path, capsys):
    f = tmp_path / "q.smt2"
    f.write_text("(declare-fun x () Real)(assert (<= 0 x))(assert (<= x 1))(check-sat)")
    assert _cli(["solve-smt2", str(f), "--verifier", "dreal"]) == 3
    err = capsys.readouterr().err
    assert LIBIBEX in err and "Traceback" not in err


def test_verify_with_broken_module_is_exit_3(broken_module):
    if glob.glob(dreal_backend.OPT_GLOB_DEFAULT):
        pytest.skip("a dreal executable is installed under /opt/dreal: dReal is available")
    env = {**os.environ, "PYTHONPATH": f"{broken_module}{os.pathsep}{ROOT}"}
    proc = subprocess.run([sys.executable, "-m", "symbarrier.cli", "verify",
                           str(ROOT / MODELS["poly_balls"][0]), "--verifier", "dreal"],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert LIBIBEX in proc.stderr and "Traceback" not in proc.stderr


# -- the dreal program through SMT-LIB ------------------------------------------------------------
@pytest.fixture
def dreal_on_path(monkeypatch, tmp_path):
    """The realistic fake ``dreal`` program, alone on PATH (no module)."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_dreal.write_executable(bindir, ROOT)
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}/usr/bin{os.pathsep}/bin")
    monkeypatch.setattr(dreal_backend, "OPT_GLOB", str(tmp_path / "none" / "dreal"))
    monkeypatch.setitem(sys.modules, "dreal", None)      # import dreal -> ImportError
    return bindir / "dreal"


def test_dreal_program_is_used_through_smt2(dreal_on_path, tmp_path, capsys):
    assert DRealVerifier.unavailable_reason() is None
    assert "dreal --precision D --model FILE.smt2" in DRealVerifier.status()
    spec, qs, header = model_queries("poly_balls")
    good = export_queries(qs, tmp_path / "good", spec.states, header)
    for p in good:
        assert _cli(["solve-smt2", str(p), "--verifier", "dreal"]) == 0, p.name
    lines = capsys.readouterr().out.splitlines()      # each answer, then its meaning
    assert [ln for ln in lines if not ln.startswith("; ")] == ["unsat"] * len(good)
    _, broken, _ = model_queries("poly_balls", MODELS["poly_balls"][4])
    unsafe = export_queries(broken, tmp_path / "bad", spec.states)[2]
    assert _cli(["solve-smt2", str(unsafe), "--verifier", "dreal", "--delta", "1e-4"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "delta-sat with delta = 0.0001"
    assert [ln.split(" : ")[0] for ln in out[1:3]] == ["x1", "x2"]
    assert out[3].startswith("; delta-sat: an undecided box of width <= delta; not a counter")
    r = DRealVerifier().check(broken[2])                 # the centre is a real violation
    assert r.verdict is Verdict.COUNTEREXAMPLE and broken[2].in_region(r.counterexamples)[0]


def test_dubins_tansig_10_with_the_dreal_program(dreal_on_path, tmp_path, monkeypatch):
    """What a user with dReal runs on dubins_tansig_10 (here with the fake program):
    verify --verifier dreal, export-smt2, solve-smt2 --verifier dreal on each file."""
    from symbarrier.cli import main
    log = tmp_path / "calls.log"
    monkeypatch.setenv("FAKE_DREAL_LOG", str(log))
    model = ROOT / "models" / "dubins" / "dubins_tansig_10.yaml"
    cert = tmp_path / "cert.json"
    assert main(["verify", str(model), "--verifier", "dreal", "--certificate", str(cert)]) == 0
    calls = log.read_text().splitlines()
    assert len(calls) >= 3 and all(c.startswith("dreal --precision ") and " --model " in c
                                   and c.endswith(".smt2") for c in calls)
    out = tmp_path / "smt2"
    assert _cli(["export-smt2", str(model), str(cert), "--out", str(out)]) == 0
    files = sorted(out.glob("*.smt2"))
    assert [p.name for p in files] == ["initial.smt2", "lie.smt2", "unsafe.smt2"]
    for p in files:
        assert not numerals_beyond(p.read_text()), p.name
        assert _cli(["solve-smt2", str(p), "--verifier", "dreal"]) == 0, p.name
    assert log.read_text().splitlines()[-1] == f"dreal --precision 0.001 --model {files[-1]}"


def test_dreal_program_refusals_are_errors(dreal_on_path, tmp_path, capsys):
    big = tmp_path / "big.smt2"
    big.write_text("(declare-fun x () Real)(assert (<= 0 x))(assert (<= x 1))\n"
                   "(assert (>= x (/ 4166924400529135 72057594037927936)))(check-sat)\n")
    assert _cli(["solve-smt2", str(big), "--verifier", "dreal"]) == 2
    err = capsys.readouterr().err
    assert "exited with status 134" in err and "Fail to convert a int64_t value" in err
    junk = tmp_path / "junk.smt2"
    junk.write_text("(declare-fun x () Real)(assert (>= (frobnicate x) 1))(check-sat)\n")
    with pytest.raises(VerificationError, match="gave no answer"):
        DRealVerifier().solve_file(junk, 1e-3)


# -- real dReal --------------------------------------------------------------------------------
@pytest.mark.dreal
@needs_dreal
@pytest.mark.parametrize("name,build,expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_dreal_corpus(name, build, expected):
    r = DRealVerifier().check(build(), VerifierBudget(seconds=60, delta=1e-4))
    assert r.verdict.value in (expected, "delta-sat", "unknown", "timeout"), r.message
    if r.verdict is Verdict.COUNTEREXAMPLE:
        assert float(build().goal()(r.counterexamples[0])) >= 0


@pytest.mark.dreal
@needs_dreal
@pytest.mark.parametrize("key", sorted(MODELS))
def test_dreal_exported_files_unsat(key):
    spec, qs, header = model_queries(key)
    for q in qs:
        answer, _ = DRealVerifier().solve_text(query_to_smt2(q, spec.states, header), 1e-3)
        assert answer == "unsat", q.name


# -- cvc5 ---------------------------------------------------------------------------------------
def test_cvc5_dialect_text():
    x = ca.SX.sym("x", 1)
    box = ((np.array([-1.0]), np.array([1.0])),)
    t = CVC5
    q = Query("t", x, ca.tanh(x[0]) + ca.atan(x[0]) + ca.fmax(x[0], 0) + x[0] ** 3 - 5, box)
    text = query_to_smt2(q, dialect=t)
    assert "(set-logic QF_NRAT)" in text
    assert "tanh" not in text.split("(set-logic")[1] and "(exp (* (- 2) " in text
    assert "(arctan " in text and "(ite (>= " in text
    poly = query_to_smt2(Query("p", x, x[0] ** 2 - 5, box), dialect=t)
    assert "(set-logic QF_NRA)" in poly
    for bad, op in ((ca.log(x[0] + 2), "OP_LOG"), (ca.atan2(x[0], 2), "OP_ATAN2"),
                    (x[0] ** 0.3, "OP_CONSTPOW")):
        with pytest.raises(UnsupportedOperatorError, match=op):
            query_to_smt2(Query("b", x, bad, box), dialect=t)


@pytest.mark.smt
@needs_cvc5
@pytest.mark.parametrize("name,build,expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_cvc5_corpus_never_disagrees(name, build, expected):
    q = build()
    r = Cvc5Verifier(seconds=1.0).check(q)
    assert r.verdict.value in (expected, "unknown", "timeout"), (name, r.verdict, r.message)
    if r.verdict is Verdict.COUNTEREXAMPLE:
        assert float(q.goal()(r.counterexamples[0])) >= 0
        assert q.in_region(r.counterexamples)[0]


MODEL_CASES = model_cases()


@pytest.mark.smt
@needs_cvc5
@pytest.mark.parametrize("label,query", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_cvc5_agrees_with_builtin(label, query):
    built = BranchAndPrune().check(query)
    assert built.verdict in (Verdict.PROVED, Verdict.COUNTEREXAMPLE)
    r = Cvc5Verifier(seconds=1.0).check(query)
    if r.verdict in (Verdict.PROVED, Verdict.COUNTEREXAMPLE):
        assert r.verdict is built.verdict, (label, r.message)
    else:
        assert r.verdict in (Verdict.TIMEOUT, Verdict.UNKNOWN)
    if label.startswith("poly_balls"):           # polynomial: cvc5 decides these
        assert r.verdict is built.verdict, (label, r.verdict, r.message)


@pytest.mark.smt
@needs_cvc5
def test_cvc5_through_solve_smt2(tmp_path, capsys):
    spec, qs, header = model_queries("poly_balls")
    f = tmp_path / "lie.smt2"
    f.write_text(query_to_smt2(qs[0], spec.states, header))
    assert _cli(["solve-smt2", str(f), "--verifier", "cvc5", "--seconds", "5"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "unsat"      # then its meaning


@pytest.mark.smt
@needs_cvc5
def test_cvc5_rejects_garbage_cleanly():
    from symbarrier.errors import VerificationError
    with pytest.raises(VerificationError, match="cvc5 rejected"):
        Cvc5Verifier().solve_text("(declare-fun x () Real)(assert (>= (tanh x) 2))(check-sat)",
                                  1.0)


def test_cli_solve_smt2_with_dreal_on_path(tmp_path, monkeypatch, capsys):
    spec, qs, header = model_queries("linear_tanh")
    f = tmp_path / "initial.smt2"
    f.write_text(query_to_smt2(qs[1], spec.states, header))
    bindir = tmp_path / "bin"
    bindir.mkdir()
    monkeypatch.setenv("PATH", f"{bindir}:/usr/bin:/bin")
    _fake_dreal(bindir, "unsat")
    assert _cli(["solve-smt2", str(f), "--verifier", "dreal"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "unsat"      # then its meaning
    _fake_dreal(bindir, "delta-sat with delta = 0.001\nx2 : [0.25, 0.5]\nx1 : [0, 0.125]")
    assert _cli(["solve-smt2", str(f), "--verifier", "dreal"]) == 1
    assert capsys.readouterr().out.splitlines()[:3] == [
        "delta-sat with delta = 0.001", "x1 : [0.0, 0.125]", "x2 : [0.25, 0.5]"]
