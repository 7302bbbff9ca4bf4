"""dReal 4 backend (registered as ``dreal``, extra ``dreal``).

Each query is exported with :func:`symbarrier.export.smt2.query_to_smt2` (the same text
``symbarrier export-smt2`` writes) and answered by dReal at precision ``delta``:

* with the ``dreal`` Python module when it imports: the exported text is read back by
  :mod:`symbarrier.export.smt2_reader` and lowered to dReal expressions (the module has no
  SMT-LIB entry point); the time budget cannot be enforced there;
* else with a ``dreal`` executable on ``PATH``: ``dreal --precision D --model FILE``.

``unsat`` -> ``proved``.  ``delta-sat`` -> the centre of dReal's box is evaluated in floating
point on the CasADi graph: a centre in the region with ``goal >= 0`` is a ``counterexample``;
otherwise the answer stays ``delta-sat`` (never called a counterexample).

Nothing here imports dReal at module level.
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import BackendUnavailableError, VerificationError
from ..model.spec import VerifierBudget
from .base import QueryResult, Verdict, Verifier
from .query import Query

INSTALL_HINT = (
    "dReal is not installed: neither the 'dreal' Python module nor a 'dreal' executable on "
    "PATH was found. dReal needs IBEX 2.7.4, which PyPI and Debian here do not provide. "
    "dReal's own install instructions provide it: on Ubuntu run their script "
    "setup/ubuntu/<release>/install.sh (it installs IBEX 2.7.4 and the dreal executable; "
    "install_prereqs.sh installs IBEX alone, after which 'pip install dreal' works), or use "
    "their Docker image dreal/dreal4 (docker run --rm -v \"$PWD\":/w dreal/dreal4 dreal "
    "/w/lie.smt2).")


def _have_module() -> bool:
    return importlib.util.find_spec("dreal") is not None


class DRealVerifier(Verifier):
    """dReal on the exported SMT-LIB2 text (see module docstring).

    Parameters
    ----------
    precision : float, optional
        dReal's delta; default: the budget's ``delta`` raised to at least ``1e-6``
        (dReal's own default is ``1e-3``).
    executable : str, optional
        Path of the ``dreal`` binary; default: ``dreal`` on ``PATH``.
    use_module : bool
        Prefer the Python module when it is importable (default True).
    seed : int
        Accepted for a uniform constructor; dReal is deterministic.
    """

    name = "dreal"
    description = "dReal 4 delta-complete SMT solver on the exported .smt2 (module or executable)"
    capabilities = frozenset({"band", "counterexample", "delta-sat", "export"})

    def __init__(self, precision: float | None = None, executable: str | None = None,
                 use_module: bool = True, seed: int = 0) -> None:
        self.precision, self.executable, self.use_module = precision, executable, use_module

    @classmethod
    def unavailable_reason(cls) -> str | None:
        if _have_module() or shutil.which("dreal"):
            return None
        return INSTALL_HINT

    # -- running dReal on text ---------------------------------------------------------
    def solve_text(self, text: str, precision: float, seconds: float = 120.0):
        """Run dReal on SMT-LIB2 ``text``: ``(answer, box)``, answer ``unsat``/``delta-sat``/
        ``unknown``, ``box`` a dict name -> ``(lo, hi)`` (empty unless delta-sat)."""
        if self.use_module and _have_module() and self.executable is None:
            return self._run_module(text, precision)
        exe = self.executable or shutil.which("dreal")
        if exe is None:
            raise BackendUnavailableError(INSTALL_HINT)
        return self._run_executable(exe, text, precision, seconds)

    @staticmethod
    def _run_executable(exe: str, text: str, precision: float, seconds: float):
        with tempfile.TemporaryDirectory(prefix="symbarrier-dreal-") as tmp:
            path = Path(tmp) / "query.smt2"
            path.write_text(text)
            try:
                proc = subprocess.run([exe, "--precision", repr(float(precision)), "--model",
                                       str(path)], capture_output=True, text=True,
                                      timeout=seconds, check=False)
            except subprocess.TimeoutExpired:
                return "timeout", {}
        if proc.returncode != 0 and not proc.stdout.strip():
            raise VerificationError(f"dreal exited with status {proc.returncode}: "
                                    f"{proc.stderr.strip()[:500]}")
        return parse_dreal_output(proc.stdout)

    @staticmethod
    def _run_module(text: str, precision: float):
        import dreal  # noqa: PLC0415 (optional backend, imported only here)

        from ..export.smt2_reader import read_smt2
        problem = read_smt2(text)
        formula, variables = _to_dreal(problem, dreal)
        if formula is True:
            return "delta-sat", {n: (0.0, 0.0) for n in problem.names}
        if formula is False:
            return "unsat", {}
        box = dreal.CheckSatisfiability(formula, float(precision))
        if box is None:
            return "unsat", {}
        out = {}
        for name, var in zip(problem.names, variables, strict=True):
            iv = box[var]
            out[name] = (float(iv.lb()), float(iv.ub()))
        return "delta-sat", out

    # -- the Verifier interface ----------------------------------------------------------
    def check(self, query: Query, budget: VerifierBudget | None = None, *,
              want: int = 1) -> QueryResult:
        budget = budget or VerifierBudget()
        from ..export.smt2 import query_to_smt2, violations
        reason = self.unavailable_reason() if self.executable is None else None
        if reason:
            raise BackendUnavailableError(reason)
        t0 = time.perf_counter()
        precision = self.precision or max(float(budget.delta), 1e-6)
        names = [f"x{i + 1}" for i in range(query.n)]
        answer, box = self.solve_text(query_to_smt2(query, names), precision, budget.seconds)
        dt = time.perf_counter() - t0
        if answer == "unsat":
            return QueryResult(query.name, Verdict.PROVED, seconds=dt, verifier=self.name)
        if answer == "timeout":
            return QueryResult(query.name, Verdict.TIMEOUT, seconds=dt, verifier=self.name,
                               message=f"dreal ran longer than {budget.seconds} s")
        if answer != "delta-sat" or not box:
            return QueryResult(query.name, Verdict.UNKNOWN, seconds=dt, verifier=self.name,
                               message=f"dreal answered {answer!r}")
        lo = np.array([box.get(n, (np.nan, np.nan))[0] for n in names])
        hi = np.array([box.get(n, (np.nan, np.nan))[1] for n in names])
        centre = 0.5 * (lo + hi)
        bad, g = violations(query, centre[None, :])
        if bad[0]:
            return QueryResult(query.name, Verdict.COUNTEREXAMPLE, seconds=dt,
                               counterexamples=centre[None, :], values=g[:1], box=(lo, hi),
                               verifier=self.name,
                               message="centre of dReal's delta-sat box re-evaluated")
        return QueryResult(query.name, Verdict.DELTA_SAT, seconds=dt, box=(lo, hi),
                           verifier=self.name,
                           message=f"dreal: delta-sat at precision {precision}; the box centre "
                                   "does not violate the condition in floating point")


def parse_dreal_output(stdout: str):
    """``(answer, box)`` from dReal's output (``unsat`` or ``delta-sat with delta = d`` and
    ``name : [lo, hi]`` lines)."""
    lines = [ln.strip() for ln in stdout.splitlines() if ln.strip()]
    if not lines:
        return "unknown", {}
    head = lines[0]
    if head.startswith("unsat"):
        return "unsat", {}
    if not (head.startswith("delta-sat") or head == "sat"):
        return "unknown", {}
    box = {}
    for ln in lines[1:]:
        name, _, rest = ln.partition(" : ")
        rest = rest.strip()
        if not (rest.startswith("[") and rest.endswith("]")):
            continue
        a, _, b = rest[1:-1].partition(",")
        try:
            box[name.strip().strip("|")] = (float(a), float(b))
        except ValueError:
            continue
    return "delta-sat", box


def _to_dreal(problem, dreal):
    """Lower a parsed problem to a dReal Formula (or True/False when constant)."""
    from fractions import Fraction

    from ..export.smt2_reader import FALSE, TRUE, Ite, Num, Var, _logic, apply_word, nnf
    variables = [dreal.Variable(n) for n in problem.names]
    funcs = {w: getattr(dreal, w) for w in ("exp", "log", "sin", "cos", "tan", "asin",
                                             "acos", "atan", "atan2", "sinh", "cosh", "tanh",
                                             "sqrt", "abs", "min", "max")}
    both = {"and": getattr(dreal, "And", None) or dreal.logical_and,
            "or": getattr(dreal, "Or", None) or dreal.logical_or}
    memo: dict[int, object] = {}

    def term(t):
        hit = memo.get(id(t))
        if hit is not None:
            return hit
        if isinstance(t, Num):
            out = float(t.value)
        elif isinstance(t, Var):
            out = variables[t.index]
        elif isinstance(t, Ite):
            cond = fold(nnf(t.cond))
            out = term(t.then) if cond == TRUE else term(t.other) if cond == FALSE else \
                dreal.if_then_else(formula(cond), term(t.then), term(t.other))
        else:
            out = _apply(t.word, [term(a) for a in t.args])
        memo[id(t)] = out
        return out

    def _apply(word, a):
        return apply_word(word, a, funcs)

    def fold(f):
        if f[0] == "atom":
            _, rel, a, b = f
            if isinstance(a, Num) and isinstance(b, Num):
                x, y = Fraction(a.value), Fraction(b.value)
                ok = {"<=": x <= y, "<": x < y, ">=": x >= y, ">": x > y, "=": x == y}[rel]
                return TRUE if ok else FALSE
            return f
        if f[0] in ("and", "or"):
            return _logic(f[0], [fold(p) for p in f[1]])
        return f

    def formula(f):
        kind = f[0]
        if kind == "atom":
            _, rel, a, b = f
            x, y = term(a), term(b)
            if rel == "<=":
                return x <= y
            if rel == "<":
                return x < y
            if rel == ">=":
                return x >= y
            return x > y if rel == ">" else x == y
        if kind == "not":
            return dreal.Not(formula(f[1])) if hasattr(dreal, "Not") else \
                dreal.logical_not(formula(f[1]))
        if kind in ("and", "or"):
            return both[kind](*[formula(p) for p in f[1]])
        raise VerificationError(f"cannot lower formula node {kind!r} to dReal")

    f = fold(nnf(problem.formula))
    if f == TRUE:
        return True, variables
    if f == FALSE:
        return False, variables
    return formula(f), variables
