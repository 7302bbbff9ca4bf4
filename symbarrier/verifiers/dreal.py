"""dReal 4 backend (registered as ``dreal``, extra ``dreal``).

Each query is exported with :func:`symbarrier.export.printer.query_to_smt2` (the same text
``symbarrier export-smt2`` writes) and answered by dReal at precision ``delta``:

* with a ``dreal`` executable (on ``PATH``, or where dReal's Ubuntu install script puts it,
  ``/opt/dreal/<version>/bin/dreal``) through its SMT-LIB interface:
  ``dreal --precision D --model FILE.smt2`` (``--model`` makes dReal print its box after
  ``delta-sat``); the time budget is enforced by killing the process;
* else with the ``dreal`` Python module when it imports: the exported text is read back by
  :mod:`symbarrier.export.reader` and lowered to dReal's Python API (the module has no
  SMT-LIB entry point); the time budget cannot be enforced there.

``unsat`` -> ``proved``.  ``delta-sat`` -> the centre of dReal's box is evaluated in floating
point on the CasADi graph: a centre in the region with ``goal >= 0`` is a ``counterexample``;
otherwise the answer stays ``delta-sat`` (never called a counterexample).

Availability is probed for real (:func:`probe_module` imports the module inside
``try/except``), so a module that is installed but cannot load (``libibex.so`` missing) is
reported with the exact error and its fix instead of failing later.  Nothing here imports
dReal at module level.
"""

from __future__ import annotations

import builtins
import glob
import importlib
import importlib.util
import os
import shutil
import subprocess
import tempfile
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..conditions.query import Query
from ..errors import BackendUnavailableError, VerificationError
from ..export.dialects import DREAL_FUNCTIONS
from ..export.printer import query_to_smt2
from ..export.reader import FALSE, TRUE, Ite, Num, Var, apply_word, combine, nnf, read_smt2
from ..model.spec import VerifierBudget
from ..verdicts import Verdict
from .base import QueryResult, Verifier

HOW_TO_GET = (
    "dReal needs IBEX 2.7.4 (dReal's fork), which PyPI and Debian do not provide. Get it "
    "with dReal's Docker image (docker run --rm -v \"$PWD\":/w dreal/dreal4 dreal --model "
    "/w/lie.smt2), or on Ubuntu 22.04 with dReal's script setup/ubuntu/22.04/install.sh from "
    "github.com/dreal/dreal4 (it adds ppa:dreal/dreal, installs libibex-dev and the dreal "
    "executable as /opt/dreal/4.21.06.2/bin/dreal); after that 'pip install dreal' imports.")
INSTALL_HINT = ("dReal is not installed: neither the 'dreal' Python module nor a 'dreal' "
                "executable was found. " + HOW_TO_GET)
IBEX_FIX = ("the dreal module cannot load IBEX: install IBEX 2.7.4 from dReal's PPA "
            "(sudo add-apt-repository ppa:dreal/dreal && sudo apt-get install libibex-dev, as "
            "dReal's setup/ubuntu/22.04/install_prereqs.sh does), or use the Docker image "
            "dreal/dreal4")
#: where dReal's Ubuntu install script puts the executable (not on PATH by default)
OPT_GLOB_DEFAULT = "/opt/dreal/*/bin/dreal"
OPT_GLOB = OPT_GLOB_DEFAULT


# -- finding dReal ------------------------------------------------------------------------
def probe_module():
    """``(module, None)`` when ``import dreal`` works, else ``(None, reason)``; ``reason`` is
    ``None`` when no module is installed, else the exact import failure and its fix.

    The import runs inside ``try/except`` catching everything an extension module can raise
    on load (``ImportError`` for a missing ``libibex.so``, ``OSError``, any ``Exception``)."""
    if importlib.util.find_spec("dreal") is None:
        return None, None
    try:
        module = importlib.import_module("dreal")
    except Exception as err:  # noqa: BLE001 (a broken optional backend must not crash us)
        text = f"{type(err).__name__}: {err}"
        fix = IBEX_FIX if "ibex" in text.lower() else (
            "reinstall it (pip install --force-reinstall dreal) on a machine with IBEX 2.7.4; "
            + HOW_TO_GET)
        return None, (f"the 'dreal' Python module is installed but importing it failed "
                      f"({text}); fix: {fix}")
    missing = [n for n in ("Variable", "CheckSatisfiability", "And", "Not") if
               not hasattr(module, n)]
    if missing:
        return None, (f"the 'dreal' module at {getattr(module, '__file__', '?')} is not dReal 4's "
                      f"Python API (it lacks {', '.join(missing)}); " + HOW_TO_GET)
    return module, None


def find_executable() -> str | None:
    """The ``dreal`` executable: on ``PATH``, else the newest ``/opt/dreal/*/bin/dreal``."""
    exe = shutil.which("dreal")
    if exe:
        return exe
    found = [p for p in sorted(glob.glob(OPT_GLOB)) if os.access(p, os.X_OK)]
    return found[-1] if found else None


class DRealVerifier(Verifier):
    """dReal on the exported SMT-LIB2 text (see module docstring).

    Parameters
    ----------
    precision : float, optional
        dReal's delta; default: the budget's ``delta`` raised to at least ``1e-6``
        (dReal's own default is ``1e-3``).
    executable : str, optional
        Path of the ``dreal`` binary; default: :func:`find_executable`.
    use_module : bool
        Use the Python module when no executable is found (default True).
    seed : int
        Accepted for a uniform constructor; dReal is deterministic.
    """

    name = "dreal"
    description = "dReal 4 delta-complete SMT solver on the exported .smt2 (executable or module)"
    capabilities = frozenset({"band", "counterexample", "delta-sat", "export"})

    def __init__(self, precision: float | None = None, executable: str | None = None,
                 use_module: bool = True, seed: int = 0) -> None:
        self.precision, self.executable, self.use_module = precision, executable, use_module

    @classmethod
    def unavailable_reason(cls) -> str | None:
        if find_executable():
            return None
        module, why = probe_module()
        if module is not None:
            return None
        if why is None:
            return INSTALL_HINT
        return why + "; and no 'dreal' executable is on PATH"

    @classmethod
    def status(cls) -> str:
        """What ``symbarrier backends`` prints for an available dReal: which one is used."""
        exe = find_executable()
        module, why = probe_module()
        if exe:
            note = f"executable {exe} (dreal --precision D --model FILE.smt2)"
            if why:
                note += f"; Python module unusable: {why}"
            return f"{cls.description}: {note}"
        version = getattr(module, "__version__", "?")
        return (f"{cls.description}: Python module dreal {version} at "
                f"{getattr(module, '__file__', '?')} (no executable found; time budgets are "
                "not enforced)")

    def _backend(self):
        """``("exe", path)`` or ``("module", dreal)``; raises BackendUnavailableError."""
        if self.executable is not None:
            return "exe", self.executable
        exe = find_executable()
        if exe:
            return "exe", exe
        if self.use_module:
            module, _ = probe_module()
            if module is not None:
                return "module", module
        raise BackendUnavailableError(self.unavailable_reason() or INSTALL_HINT)

    # -- running dReal on text ---------------------------------------------------------
    def solve_text(self, text: str, precision: float, seconds: float = 120.0):
        """Run dReal on SMT-LIB2 ``text``: ``(answer, box)``, answer ``unsat``/``delta-sat``/
        ``timeout``, ``box`` a dict name -> ``(lo, hi)`` (empty unless delta-sat)."""
        kind, how = self._backend()
        if kind == "module":
            return _run_module(how, text, precision)
        with tempfile.TemporaryDirectory(prefix="symbarrier-dreal-") as tmp:
            path = Path(tmp) / "query.smt2"
            path.write_text(text)
            return run_executable(how, path, precision, seconds)

    def solve_file(self, path: str | Path, precision: float, seconds: float = 120.0):
        """:meth:`solve_text` on a file; an executable reads the file itself."""
        kind, how = self._backend()
        if kind == "module":
            return _run_module(how, Path(path).read_text(), precision)
        return run_executable(how, Path(path), precision, seconds)

    # -- the Verifier interface ----------------------------------------------------------
    def check(self, query: Query, budget: VerifierBudget | None = None, *,
              want: int = 1) -> QueryResult:
        budget = budget or VerifierBudget()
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
        if not box or any(n not in box for n in names):
            return QueryResult(query.name, Verdict.DELTA_SAT, seconds=dt, verifier=self.name,
                               message=f"dreal: delta-sat at precision {precision}, no box")
        lo = np.array([box[n][0] for n in names])
        hi = np.array([box[n][1] for n in names])
        centre = 0.5 * (lo + hi)
        bad, g = query.violations(centre[None, :])
        if bad[0]:
            return QueryResult(query.name, Verdict.COUNTEREXAMPLE, seconds=dt,
                               counterexamples=centre[None, :], values=g[:1], box=(lo, hi),
                               verifier=self.name,
                               message="centre of dReal's delta-sat box re-evaluated")
        return QueryResult(query.name, Verdict.DELTA_SAT, seconds=dt, box=(lo, hi),
                           verifier=self.name,
                           message=f"dreal: delta-sat at precision {precision}; the box centre "
                                   "does not violate the condition in floating point")


def run_executable(exe: str, path: Path, precision: float, seconds: float):
    """``exe --precision D --model FILE`` (``--format smt2`` unless FILE ends in .smt2):
    ``(answer, box)``.  A non-zero exit (dReal aborts on a numeral it cannot read) or an
    output with no answer (a syntax error) raises VerificationError with dReal's stderr."""
    cmd = [exe, "--precision", repr(float(precision)), "--model"]
    if path.suffix != ".smt2":
        cmd += ["--format", "smt2"]
    try:
        proc = subprocess.run([*cmd, str(path)], capture_output=True, text=True,
                              timeout=seconds, check=False)
    except subprocess.TimeoutExpired:
        return "timeout", {}
    except OSError as err:
        raise BackendUnavailableError(f"cannot run {exe}: {err}") from None
    stderr = " ".join(proc.stderr.split())[-600:] or "(nothing on stderr)"
    if proc.returncode != 0:
        how = (f"was killed by signal {-proc.returncode}" if proc.returncode < 0
               else f"exited with status {proc.returncode}")
        raise VerificationError(f"dreal {how} on {path}: {stderr}")
    answer, box = parse_dreal_output(proc.stdout)
    if answer == "unknown":
        raise VerificationError(f"dreal gave no answer on {path} (stdout: "
                                f"{proc.stdout.strip()[:200]!r}): {stderr}")
    return answer, box


def parse_dreal_output(stdout: str):
    """``(answer, box)`` from dReal's output: ``unsat``, or ``delta-sat with delta = d``
    followed (with ``--model``) by one ``name : [lo, hi]`` line per variable (dReal's
    ``Box`` printer; IBEX prints ``[lo, hi]`` or ``[lo,hi]``, ``[ empty ]``)."""
    lines = [ln.strip() for ln in stdout.splitlines() if ln.strip()]
    if not lines:
        return "unknown", {}
    head = lines[0]
    if head == "unsat":
        return "unsat", {}
    if not (head.startswith("delta-sat") or head == "sat"):
        return "unknown", {}
    box = {}
    for ln in lines[1:]:
        name, sep, rest = ln.rpartition(" : ")
        rest = rest.strip()
        if not sep or not (rest.startswith("[") and rest.endswith("]")):
            continue
        a, _, b = rest[1:-1].partition(",")
        try:
            box[name.strip().strip("|")] = (float(a), float(b))
        except ValueError:
            continue
    return "delta-sat", box


# -- the Python module -------------------------------------------------------------------
def _run_module(dreal, text: str, precision: float):
    problem = read_smt2(text)
    formula, variables = _to_dreal(problem, dreal)
    if formula is True:
        return "delta-sat", {}
    if formula is False:
        return "unsat", {}
    box = dreal.CheckSatisfiability(formula, float(precision))
    if box is None:
        return "unsat", {}
    out = {}
    for name, var in zip(problem.names, variables, strict=True):
        if box.has_key(var):               # Box[var] of a missing var reads another one
            iv = box[var]
            out[name] = (float(iv.lb()), float(iv.ub()))
    return "delta-sat", out


def _functions(dreal) -> dict:
    """SMT-LIB word -> callable of dReal's Python API (``dreal/dreal_py.cc``): ``abs`` is
    the builtin (``Expression.__abs__``), ``min``/``max`` are ``Min``/``Max``, ``pow`` is
    ``dreal.pow`` (a float base has no ``__rpow__`` with an Expression)."""
    special = {"abs": builtins.abs, "min": dreal.Min, "max": dreal.Max}
    return {w: special[w] if w in special else getattr(dreal, w) for w in DREAL_FUNCTIONS}


def _atom_terms(f, out: list) -> None:
    """Append the terms of formula ``f``'s atoms to ``out``."""
    stack = [f]
    while stack:
        g = stack.pop()
        if g[0] == "atom":
            out.extend((g[2], g[3]))
        elif g[0] in ("and", "or"):
            stack.extend(g[1])
        elif g[0] == "not":
            stack.append(g[1])


def _to_dreal(problem, dreal):
    """Lower a parsed problem to a dReal Formula (or True/False when constant).

    Terms are lowered bottom-up with an explicit stack over the reader's term DAG (memoized
    by identity, so let-shared subterms are built once); no recursion on the term depth, so
    a 10 000-neuron graph is fine.  Formulas (and/or/not trees) are shallow."""
    variables = [dreal.Variable(n) for n in problem.names]
    funcs = _functions(dreal)
    memo: dict[int, object] = {}

    def fold(f):
        if f[0] == "atom":
            _, rel, a, b = f
            if isinstance(a, Num) and isinstance(b, Num):
                x, y = Fraction(a.value), Fraction(b.value)
                ok = {"<=": x <= y, "<": x < y, ">=": x >= y, ">": x > y, "=": x == y}[rel]
                return TRUE if ok else FALSE
            return f
        if f[0] in ("and", "or"):
            return combine(f[0], [fold(p) for p in f[1]])
        return f

    def term(root):
        stack = [(root, False)]
        while stack:
            t, ready = stack.pop()
            if id(t) in memo:
                continue
            if isinstance(t, Num):
                memo[id(t)] = float(t.value)
                continue
            if isinstance(t, Var):
                memo[id(t)] = variables[t.index]
                continue
            kids: list = []
            if isinstance(t, Ite):
                cond = fold(nnf(t.cond))
                kids = [t.then, t.other]
                _atom_terms(cond, kids)
            else:
                kids = list(t.args)
            if not ready:
                stack.append((t, True))
                stack.extend((k, False) for k in kids if id(k) not in memo)
                continue
            if isinstance(t, Ite):
                memo[id(t)] = (memo[id(t.then)] if cond == TRUE else memo[id(t.other)]
                               if cond == FALSE else dreal.if_then_else(
                                   formula(cond), memo[id(t.then)], memo[id(t.other)]))
            else:
                memo[id(t)] = apply_word(t.word, [memo[id(a)] for a in t.args], funcs)
        return memo[id(root)]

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
            return dreal.Not(formula(f[1]))
        if kind in ("and", "or"):
            return (dreal.And if kind == "and" else dreal.Or)(*[formula(p) for p in f[1]])
        raise VerificationError(f"cannot lower formula node {kind!r} to dReal")

    f = fold(nnf(problem.formula))
    if f == TRUE:
        return True, variables
    if f == FALSE:
        return False, variables
    return formula(f), variables
