"""Verifier registry and the optional backends dReal and cvc5.

cvc5 tests carry ``@pytest.mark.smt`` and dReal tests ``@pytest.mark.dreal``; both become
skips with a reason when the backend is missing.  The dReal wrapper itself (output parsing,
witness checks, lowering to dReal's Python API) is tested with a fake executable and a fake
module, so it is covered on machines without dReal.
"""

from __future__ import annotations

import importlib.machinery
import subprocess
import sys
import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symbarrier.errors import BackendUnavailableError, UnsupportedOperatorError
from symbarrier.export.smt2 import query_to_smt2, region_mask
from symbarrier.export.smt2_reader import read_smt2
from symbarrier.model.spec import VerifierBudget
from symbarrier.verify.base import Verdict
from symbarrier.verify.branch_and_prune import BranchAndPrune
from symbarrier.verify.cvc5 import CVC5, Cvc5Verifier
from symbarrier.verify.dreal import DRealVerifier, _to_dreal, parse_dreal_output
from symbarrier.verify.query import Query
from symbarrier.verify.registry import (
    VERIFIERS,
    UnknownVerifierError,
    backend_table,
    get_verifier,
    verifier_class,
)

from .test_smt2 import MODELS, _cli, model_queries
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


def test_availability_check_imports_nothing():
    code = ("import sys; from symbarrier.verify.registry import backend_table; backend_table();"
            "print(sorted(m for m in ('dreal', 'cvc5') if m in sys.modules))")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=root).stdout.strip()
    assert out == "[]"


# -- dReal wrapper without dReal -----------------------------------------------------------------
def test_parse_dreal_output():
    assert parse_dreal_output("unsat\n") == ("unsat", {})
    status, box = parse_dreal_output("delta-sat with delta = 0.001\nx1 : [0.5, 0.75]\n"
                                     "|x 2| : [-1, -1]\n")
    assert status == "delta-sat" and box == {"x1": (0.5, 0.75), "x 2": (-1.0, -1.0)}
    assert parse_dreal_output("")[0] == "unknown"


def _fake_dreal(tmp_path, stdout: str):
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


class _E:
    """A fake dReal expression: a function of a dict of point arrays."""

    def __init__(self, f):
        self.f = f

    @staticmethod
    def of(v):
        return v if isinstance(v, _E) else _E(lambda env, v=float(v): v)

    def _bin(self, other, op, swap=False):
        a, b = (self.of(other), self) if swap else (self, self.of(other))
        return _E(lambda env: op(a.f(env), b.f(env)))

    def __add__(self, o): return self._bin(o, np.add)
    def __radd__(self, o): return self._bin(o, np.add, True)
    def __sub__(self, o): return self._bin(o, np.subtract)
    def __rsub__(self, o): return self._bin(o, np.subtract, True)
    def __mul__(self, o): return self._bin(o, np.multiply)
    def __rmul__(self, o): return self._bin(o, np.multiply, True)
    def __truediv__(self, o): return self._bin(o, np.divide)
    def __rtruediv__(self, o): return self._bin(o, np.divide, True)
    def __pow__(self, o): return self._bin(o, np.power)
    def __neg__(self): return _E(lambda env: -self.f(env))
    def __le__(self, o): return _F(self._bin(o, np.less_equal).f)
    def __lt__(self, o): return _F(self._bin(o, np.less).f)
    def __ge__(self, o): return _F(self._bin(o, np.greater_equal).f)
    def __gt__(self, o): return _F(self._bin(o, np.greater).f)
    def __eq__(self, o): return _F(self._bin(o, np.equal).f)
    __hash__ = object.__hash__


class _F:
    def __init__(self, f):
        self.f = f


def _fake_module(sample_box=(-3.0, 3.0), samples=200_000):
    m = types.ModuleType("dreal")
    m.__spec__ = importlib.machinery.ModuleSpec("dreal", None)

    class Variable(_E):
        def __init__(self, name):
            super().__init__(lambda env: env[name])
            self.name = name

    class Interval:
        def __init__(self, v):
            self.v = v

        def lb(self):
            return self.v

        def ub(self):
            return self.v

    def unary(fn):
        return lambda a: _E(lambda env: fn(_E.of(a).f(env)))

    for name, fn in (("exp", np.exp), ("log", np.log), ("sin", np.sin), ("cos", np.cos),
                     ("tan", np.tan), ("asin", np.arcsin), ("acos", np.arccos),
                     ("atan", np.arctan), ("sinh", np.sinh), ("cosh", np.cosh),
                     ("tanh", np.tanh), ("sqrt", np.sqrt), ("abs", np.abs)):
        setattr(m, name, unary(fn))
    m.atan2 = lambda a, b: _E(lambda env: np.arctan2(_E.of(a).f(env), _E.of(b).f(env)))
    m.min = lambda a, b: _E(lambda env: np.minimum(_E.of(a).f(env), _E.of(b).f(env)))
    m.max = lambda a, b: _E(lambda env: np.maximum(_E.of(a).f(env), _E.of(b).f(env)))
    m.And = lambda *fs: _F(lambda env: np.all([f.f(env) for f in fs], axis=0))
    m.Or = lambda *fs: _F(lambda env: np.any([f.f(env) for f in fs], axis=0))
    m.Not = lambda f: _F(lambda env: ~f.f(env))
    m.if_then_else = lambda c, a, b: _E(lambda env: np.where(c.f(env), _E.of(a).f(env),
                                                             _E.of(b).f(env)))
    m.Variable = Variable
    m.variables = {}

    def check(formula, delta):
        rng = np.random.default_rng(0)
        names = m.last_names
        P = rng.uniform(*sample_box, size=(samples, len(names)))
        env = {n: P[:, i] for i, n in enumerate(names)}
        ok = np.flatnonzero(formula.f(env))
        if not len(ok):
            return None
        return {v: Interval(P[ok[0], i]) for i, v in enumerate(m.last_vars)}

    m.CheckSatisfiability = check
    return m


def test_dreal_lowering_matches_casadi():
    fake = _fake_module()
    rng = np.random.default_rng(1)
    for name, build, _ in CORPUS:
        q = build()
        problem = read_smt2(query_to_smt2(q))
        formula, variables = _to_dreal(problem, fake)
        P = rng.uniform(-2, 2, size=(2000, q.n))
        got = formula.f({v.name: P[:, i] for i, v in enumerate(variables)})
        g = np.asarray(q.goal()(P.T)).ravel()
        want = region_mask(q, P) & (g >= 0)
        np.testing.assert_array_equal(got, want, err_msg=name)


def test_dreal_module_path_agrees_with_corpus(monkeypatch):
    fake = _fake_module(sample_box=(-2.0, 2.0))
    monkeypatch.setitem(sys.modules, "dreal", fake)
    orig = _to_dreal

    def spy(problem, dreal):
        formula, variables = orig(problem, dreal)
        fake.last_names, fake.last_vars = problem.names, variables
        return formula, variables

    monkeypatch.setattr("symbarrier.verify.dreal._to_dreal", spy)
    for name, build, expected in CORPUS:
        if name == "tiny_corner":
            continue                            # a 5e-4 triangle: sampling cannot hit it
        r = DRealVerifier().check(build())
        assert r.verdict.value == expected, name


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
        assert region_mask(q, r.counterexamples)[0]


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
    assert capsys.readouterr().out.strip() == "unsat"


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
    assert capsys.readouterr().out.strip() == "unsat"
    _fake_dreal(bindir, "delta-sat with delta = 0.001\nx2 : [0.25, 0.5]\nx1 : [0, 0.125]")
    assert _cli(["solve-smt2", str(f), "--verifier", "dreal"]) == 1
    assert capsys.readouterr().out.splitlines() == [
        "delta-sat with delta = 0.001", "x1 : [0.0, 0.125]", "x2 : [0.25, 0.5]"]
