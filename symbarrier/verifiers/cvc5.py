"""cvc5 backend (registered as ``cvc5``, extra ``smt``: ``pip install cvc5``): a second
opinion, not the default.

Each query is printed by :func:`symbarrier.export.printer.query_to_smt2` in cvc5's dialect
(:data:`symbarrier.export.dialects.CVC5`): logic ``QF_NRAT`` (nonlinear real arithmetic with
transcendentals) when a transcendental word is used, else ``QF_NRA``; ``asin acos atan``
become ``arcsin arccos arctan``; ``tanh``, ``sinh``, ``cosh`` their ``exp`` forms, ``min``/
``max`` an ``ite``, integer powers products; ``log``, ``atan2`` and non-integer powers have no
cvc5 form and raise :class:`~symbarrier.errors.UnsupportedOperatorError` naming the op.

The text is parsed by cvc5's own ``InputParser`` and decided with a per-query time limit
(``tlimit-per``), in a child process that is killed shortly after the limit (cvc5's
coverings procedure does not always honour ``tlimit-per``).  ``unsat`` -> ``proved``;
``sat`` -> the model point is evaluated in floating point on the CasADi graph: a point in
the region with ``goal >= 0`` is a ``counterexample``, else ``unknown``; ``unknown`` ->
``timeout`` (time/resource limit) or ``unknown``.  cvc5 is imported only by that child
process, never by symbarrier itself.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time
from fractions import Fraction

import numpy as np

from ..conditions.query import Query
from ..errors import BackendUnavailableError, VerificationError
from ..export.dialects import CVC5
from ..export.printer import query_to_smt2
from ..model.spec import VerifierBudget
from ..verdicts import Verdict
from .base import QueryResult, Verifier

INSTALL_HINT = "cvc5 is not installed: pip install 'symbarrier[smt]' (or pip install cvc5)"


#: runs in a child process (cvc5's own time limit is not honoured by every procedure, e.g.
#: cylindrical algebraic coverings, so the parent enforces a hard limit by killing the child)
_WORKER = r"""
import json, sys
from fractions import Fraction
import cvc5

def value(t):
    try:
        if t.isRealValue():
            return str(Fraction(t.getRealValue()))
    except Exception:
        pass
    try:
        if t.isRealAlgebraicNumber():
            lo = Fraction(t.getRealAlgebraicNumberLowerBound().getRealValue())
            hi = Fraction(t.getRealAlgebraicNumberUpperBound().getRealValue())
            return str((lo + hi) / 2)
    except Exception:
        pass
    try:
        return str(Fraction(str(t)))
    except Exception:
        return None

job = json.load(sys.stdin)
tm = cvc5.TermManager()
solver = cvc5.Solver(tm)
solver.setOption("produce-models", "true")
solver.setOption("tlimit-per", str(job["ms"]))
for k, v in job["options"].items():
    solver.setOption(k, v)
sm = cvc5.SymbolManager(tm)
parser = cvc5.InputParser(solver, sm)
parser.setStringInput(cvc5.InputLanguage.SMT_LIB_2_6, job["text"], job["name"])
out = {"error": "no (check-sat) in the query"}
try:
    while True:
        cmd = parser.nextCommand()
        if cmd.isNull():
            break
        if str(cmd).startswith("(check-sat"):
            r = solver.checkSat()
            if r.isUnsat():
                out = {"status": "unsat"}
            elif r.isSat():
                out = {"status": "sat",
                       "values": [value(solver.getValue(t)) for t in sm.getDeclaredTerms()]}
            else:
                out = {"status": "unknown",
                       "why": str(r.getUnknownExplanation()).split(".")[-1]}
            break
        cmd.invoke(solver, sm)
except Exception as err:
    out = {"error": str(err).strip().splitlines()[0] if str(err).strip() else repr(err)}
print(json.dumps(out))
"""


class Cvc5Verifier(Verifier):
    """cvc5 on the query in its transcendental logic (see module docstring).

    Parameters
    ----------
    seconds : float, optional
        Time limit per query; default: the budget's ``seconds``.
    options : dict, optional
        Extra cvc5 options (``name -> value`` strings).
    seed : int
        cvc5's random seed (``seed`` option).
    """

    name = "cvc5"
    description = "cvc5 SMT solver, nonlinear real arithmetic with transcendentals (second opinion)"
    capabilities = frozenset({"band", "counterexample", "export"})

    def __init__(self, seconds: float | None = None, options: dict | None = None,
                 seed: int = 0) -> None:
        self.seconds, self.options = seconds, {"seed": str(int(seed)), **(options or {})}

    @classmethod
    def unavailable_reason(cls) -> str | None:
        return None if importlib.util.find_spec("cvc5") is not None else INSTALL_HINT

    def smt2(self, query: Query, states=None) -> str:
        """The cvc5-dialect text of ``query`` (raises UnsupportedOperatorError)."""
        return query_to_smt2(query, states, dialect=CVC5)

    def solve_text(self, text: str, seconds: float, name: str = "query"):
        """Run cvc5 on ``text`` in a child process with a hard time limit: ``(status,
        values, explanation)``, status ``unsat``, ``sat`` (values: floats or None, in
        declaration order) or ``unknown`` (explanation ``TIMEOUT``, ``INCOMPLETE``, ...)."""
        job = json.dumps({"text": text, "ms": max(1, int(1000 * seconds)), "name": name,
                          "options": {k: str(v) for k, v in self.options.items()}})
        try:
            proc = subprocess.run([sys.executable, "-c", _WORKER], input=job, text=True,
                                  capture_output=True, timeout=1.1 * seconds + 1.0,
                                  check=False)
        except subprocess.TimeoutExpired:
            return "unknown", None, "TIMEOUT"
        try:
            out = json.loads(proc.stdout.strip().splitlines()[-1])
        except (IndexError, json.JSONDecodeError):
            raise VerificationError(f"cvc5 failed on the query '{name}' (exit status "
                                    f"{proc.returncode}): {proc.stderr.strip()[-500:]}") from None
        if "error" in out:
            raise VerificationError(f"cvc5 rejected the query '{name}': {out['error']}")
        values = out.get("values")
        if values is not None:
            values = [None if v is None else float(Fraction(v)) for v in values]
        return out["status"], values, out.get("why", "")

    def check(self, query: Query, budget: VerifierBudget | None = None, *,
              want: int = 1) -> QueryResult:
        budget = budget or VerifierBudget()
        reason = self.unavailable_reason()
        if reason:
            raise BackendUnavailableError(reason)
        t0 = time.perf_counter()
        text = self.smt2(query)
        seconds = self.seconds if self.seconds is not None else budget.seconds
        status, values, why = self.solve_text(text, seconds, query.name)
        dt = time.perf_counter() - t0
        if status == "unsat":
            return QueryResult(query.name, Verdict.PROVED, seconds=dt, verifier=self.name)
        if status == "unknown":
            verdict = Verdict.TIMEOUT if why in ("TIMEOUT", "RESOURCEOUT") else Verdict.UNKNOWN
            return QueryResult(query.name, verdict, seconds=dt, verifier=self.name,
                               message=f"cvc5: unknown ({why or 'incomplete'})")
        if values is None or any(v is None for v in values) or len(values) != query.n:
            return QueryResult(query.name, Verdict.UNKNOWN, seconds=dt, verifier=self.name,
                               message="cvc5: sat, but its model is not a point of floats")
        point = np.array(values, float)[None, :]
        bad, g = query.violations(point)
        if bad[0]:
            return QueryResult(query.name, Verdict.COUNTEREXAMPLE, seconds=dt,
                               counterexamples=point, values=g[:1], verifier=self.name,
                               message="cvc5 model re-evaluated in floating point")
        return QueryResult(query.name, Verdict.UNKNOWN, seconds=dt, verifier=self.name,
                           message=f"cvc5: sat at {point[0].tolist()}, but the point does not "
                                   "violate the condition in floating point")
