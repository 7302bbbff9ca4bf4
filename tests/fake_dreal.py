"""Fakes of dReal 4 for machines without it: its Python module and its ``dreal`` program.

Both mirror dReal's real interfaces, read from dReal's sources (github.com/dreal/dreal4,
through the search tool; v4.20.07 - v4.21.06.2):

The Python module (:func:`make_module`) has exactly these names of ``dreal``:

* ``dreal/dreal_py.cc`` (pybind11 module ``_dreal_py``): classes ``Variable`` (``__abs__``,
  ``+ - * /`` with Variable/Expression/double both ways, ``__pow__``, unary ``+``/``-``,
  ``< <= > >= == !=`` giving a Formula, ``get_id``, ``get_type``, ``__hash__``),
  ``Expression`` (``__abs__``, the same arithmetic and comparisons, ``__pow__``, unary ``-``
  only: unary ``+`` is commented out there, ``Evaluate``), ``Formula`` (``TRUE``, ``FALSE``,
  ``GetFreeVariables``, ``EqualTo``), ``Interval`` (``lb``, ``ub``, ``mid``, ``diam``),
  ``Box`` (``__getitem__`` by Variable or index, ``has_key``, ``keys``, ``values``, ``items``,
  ``size``),
  ``Config`` (``precision``); functions ``log exp sqrt pow sin cos tan asin acos atan atan2
  sinh cosh tanh``, ``Min`` and ``Max`` (the source: '"Min" not "min" to avoid conflicts with
  python built-in function'), ``if_then_else`` (Formula, Expression, Expression) and
  (Formula, Formula, Formula), ``logical_not``, ``logical_imply``, ``logical_iff``,
  ``__logical_and``, ``__logical_or``, ``CheckSatisfiability(formula, delta)`` returning a
  Box or ``None`` (``optional<Box>``), ``Minimize``;
* ``dreal/__init__.py``: ``logical_and``/``logical_or`` (``reduce`` over
  ``__logical_and``/``__logical_or``, asserting at least one operand) and the aliases
  ``And``, ``Or``, ``Not``, ``Iff``, ``Implies``; ``__version__``.

Names dReal does **not** have are absent, so using them fails as with the real module:
``dreal.abs``, ``dreal.min``, ``dreal.max`` (AttributeError), ``Expression.__rpow__`` (so
``2.0 ** x`` is a TypeError), unary ``+`` on an Expression.  Deliberately stricter than
dReal: arithmetic accepts only Variable/Expression/int/float, ``And``/``Or``/``Not`` only
Formulas, and ``bool(formula)`` raises (pybind's ``__nonzero__`` does nothing in Python 3,
so real dReal would silently treat every Formula as true).

Expressions are DAG nodes evaluated iteratively (no recursion), on numpy arrays of points.
``CheckSatisfiability`` samples points uniformly in ``sample_box`` and returns a degenerate
box at the first point satisfying the formula: it can miss, so tests use it only where a
violation is found with certainty or the formula is unsatisfiable.

The program (:func:`write_executable`) follows ``dreal/dreal_main.cc`` (options
``--precision D`` with D > 0, ``--model``/``--produce-models``, ``--format``; one input file,
``File not found: F``; exit 1 on bad options), ``dreal/smt2/scanner.ll`` + ``parser.yy`` +
``dreal/util/math.cc`` (an integer numeral is read with ``std::stol`` and converted by
``convert_int64_to_double``, which throws for |n| > 2^53: the uncaught ``runtime_error``
aborts the program, exit status 134 from a shell), ``dreal/smt2/driver.cc`` (``unsat``, or
``delta-sat with delta = D`` and, with ``--model``, the Box) and ``dreal/util/box.cc`` (one
``name : [lo, hi]`` line per variable, precision ``max_digits10 + 2`` = 19).  A syntax error
is reported on stderr with exit status 0 and nothing on stdout (``RunSmt2`` ignores the
parse result).  The answer itself comes from symbarrier's own interval solver on the file.
With ``FAKE_DREAL_LOG`` set, each command line is appended to that file.
"""

from __future__ import annotations

import importlib.machinery
import itertools
import sys
import types
from functools import reduce
from pathlib import Path

import numpy as np

_REAL = (int, float, np.floating, np.integer)
_ids = itertools.count(1)


class _Node:
    """A node of the expression/formula DAG: ``op`` and ``args`` (nodes or floats)."""

    __slots__ = ("op", "args")

    def __init__(self, op: str, args: tuple):
        self.op, self.args = op, args


def _arg(v):
    if isinstance(v, (Variable, Expression)):
        return v
    if isinstance(v, _REAL) and not isinstance(v, bool):
        return float(v)
    raise TypeError(f"incompatible function arguments: {type(v).__name__} is not a dReal "
                    "Variable, Expression or float")


def _expr(op: str, *args) -> Expression:
    return Expression._make(op, tuple(_arg(a) for a in args))


def _formula(op: str, *args) -> Formula:
    return Formula._make(op, tuple(args))


class _Arith:
    """Arithmetic and comparisons shared by Variable and Expression (both ways with floats)."""

    def __add__(self, o): return _expr("+", self, o)
    def __radd__(self, o): return _expr("+", o, self)
    def __sub__(self, o): return _expr("-", self, o)
    def __rsub__(self, o): return _expr("-", o, self)
    def __mul__(self, o): return _expr("*", self, o)
    def __rmul__(self, o): return _expr("*", o, self)
    def __truediv__(self, o): return _expr("/", self, o)
    def __rtruediv__(self, o): return _expr("/", o, self)
    def __pow__(self, o): return _expr("pow", self, o)
    def __neg__(self): return _expr("neg", self)
    def __abs__(self): return _expr("abs", self)
    def __lt__(self, o): return _formula("<", self, _arg(o))
    def __le__(self, o): return _formula("<=", self, _arg(o))
    def __gt__(self, o): return _formula(">", self, _arg(o))
    def __ge__(self, o): return _formula(">=", self, _arg(o))
    def __eq__(self, o): return _formula("=", self, _arg(o))
    def __ne__(self, o): return _formula("!=", self, _arg(o))


class Variable(_Arith):
    Real, Int, Bool, Binary = "Real", "Int", "Bool", "Binary"

    def __init__(self, name: str, type_: str = "Real"):
        if not isinstance(name, str):
            raise TypeError("Variable(name: str)")
        self.name, self.type, self.id = name, type_, next(_ids)

    def get_id(self): return self.id
    def get_type(self): return self.type
    def __pos__(self): return self
    def __hash__(self): return hash(self.id)
    def __str__(self): return self.name
    def __repr__(self): return f"Variable('{self.name}')"


class Expression(_Arith):
    __hash__ = None                      # pybind11: __eq__ without __hash__

    def __init__(self, v=0.0):
        self.node = _Node("const", (float(v),)) if not isinstance(v, Variable) else \
            _Node("var", (v,))

    @classmethod
    def _make(cls, op, args):
        e = cls.__new__(cls)
        e.node = _Node(op, args)
        return e

    def Evaluate(self, env: dict | None = None):
        env = {v: np.asarray(x, float) for v, x in (env or {}).items()}
        return float(_evaluate(self, env))


class Formula:
    __hash__ = object.__hash__

    @classmethod
    def _make(cls, op, args):
        f = cls.__new__(cls)
        f.node = _Node(op, args)
        return f

    @staticmethod
    def TRUE(): return Formula._make("true", ())
    @staticmethod
    def FALSE(): return Formula._make("false", ())

    def EqualTo(self, other): return self is other

    def GetFreeVariables(self):
        return _free_variables(self)

    def __bool__(self):
        raise TypeError("fake dReal: a Formula has no truth value (real dReal would silently "
                        "say True here)")


class Interval:
    def __init__(self, lb: float, ub: float | None = None):
        self._lb, self._ub = float(lb), float(lb if ub is None else ub)

    def lb(self): return self._lb
    def ub(self): return self._ub
    def mid(self): return 0.5 * (self._lb + self._ub)
    def diam(self): return self._ub - self._lb
    def __repr__(self): return f"Interval({self._lb}, {self._ub})"


class Box:
    def __init__(self, variables: list):
        self._vars = list(variables)
        self._iv = {v: Interval(-np.inf, np.inf) for v in self._vars}

    def __getitem__(self, key):
        if isinstance(key, int):
            return self._iv[self._vars[key]]
        if not isinstance(key, Variable):
            raise TypeError("Box.__getitem__ takes a Variable or an int")
        return self._iv[key]

    def __setitem__(self, key, iv):
        self._iv[self._vars[key] if isinstance(key, int) else key] = iv

    def has_key(self, var): return var in self._iv
    def keys(self): return list(self._vars)
    def values(self): return [self._iv[v] for v in self._vars]
    def items(self): return [(v, self._iv[v]) for v in self._vars]
    def size(self): return len(self._vars)
    def __len__(self): return len(self._vars)


class Config:
    def __init__(self):
        self.precision = 0.001


# -- evaluation (iterative) ---------------------------------------------------------------
_UNARY = {"exp": np.exp, "log": np.log, "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos,
          "tan": np.tan, "asin": np.arcsin, "acos": np.arccos, "atan": np.arctan,
          "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh, "abs": np.abs, "neg": np.negative}
_BINARY = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide, "pow": np.power,
           "atan2": np.arctan2, "Min": np.minimum, "Max": np.maximum, "<": np.less,
           "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal, "=": np.equal,
           "!=": np.not_equal, "and": np.logical_and, "or": np.logical_or}


def _children(x) -> tuple:
    if isinstance(x, (Expression, Formula)):
        return tuple(a for a in x.node.args if not isinstance(a, float))
    return ()


def _evaluate(root, env: dict):
    """Value of an Expression/Formula at the points ``env`` (Variable -> array)."""
    memo: dict[int, object] = {}
    stack = [(root, False)]
    while stack:
        x, ready = stack.pop()
        if id(x) in memo:
            continue
        if isinstance(x, Variable):
            memo[id(x)] = env[x]
            continue
        if not ready:
            stack.append((x, True))
            stack.extend((c, False) for c in _children(x) if id(c) not in memo)
            continue
        op = x.node.op
        vals = [a if isinstance(a, float) else memo[id(a)] for a in x.node.args]
        if op == "const":
            out = vals[0]
        elif op == "var":
            out = vals[0]
        elif op in ("true", "false"):
            out = op == "true"
        elif op == "not":
            out = np.logical_not(vals[0])
        elif op == "ite":
            out = np.where(vals[0], vals[1], vals[2])
        elif op in _UNARY:
            out = _UNARY[op](vals[0])
        else:
            out = _BINARY[op](vals[0], vals[1])
        memo[id(x)] = out
    return memo[id(root)]


def _free_variables(root) -> list:
    seen, out, stack = set(), [], [root]
    while stack:
        x = stack.pop()
        if id(x) in seen:
            continue
        seen.add(id(x))
        if isinstance(x, Variable):
            out.append(x)
        else:
            stack.extend(_children(x))
    return sorted(out, key=lambda v: v.id)


# -- module functions -----------------------------------------------------------------------
def _need_formula(*fs):
    for f in fs:
        if not isinstance(f, Formula):
            raise TypeError(f"incompatible function arguments: {type(f).__name__} is not a "
                            "dReal Formula")


def _logical_and(a, b):
    _need_formula(a, b)
    return _formula("and", a, b)


def _logical_or(a, b):
    _need_formula(a, b)
    return _formula("or", a, b)


def logical_and(*formulas):
    assert len(formulas) >= 1, "Must supply at least one operand"
    return reduce(_logical_and, formulas) if len(formulas) > 1 else formulas[0]


def logical_or(*formulas):
    assert len(formulas) >= 1, "Must supply at least one operand"
    return reduce(_logical_or, formulas) if len(formulas) > 1 else formulas[0]


def logical_not(f):
    _need_formula(f)
    return _formula("not", f)


def logical_imply(a, b):
    return logical_or(logical_not(a), b)


def logical_iff(a, b):
    return logical_and(logical_imply(a, b), logical_imply(b, a))


def if_then_else(cond, a, b):
    _need_formula(cond)
    if isinstance(a, Formula) and isinstance(b, Formula):
        return logical_and(logical_imply(cond, a), logical_imply(logical_not(cond), b))
    return Expression._make("ite", (cond, _arg(a), _arg(b)))


def make_module(sample_box=(-3.0, 3.0), samples: int = 200_000) -> types.ModuleType:
    """A fresh fake ``dreal`` module (see the module docstring for the names it has)."""
    m = types.ModuleType("dreal")
    m.__spec__ = importlib.machinery.ModuleSpec("dreal", None)
    m.__file__ = __file__
    m.__version__ = "4.21.6.2"
    for cls in (Variable, Expression, Formula, Interval, Box, Config):
        setattr(m, cls.__name__, cls)
    for name in ("exp", "log", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "sinh",
                 "cosh", "tanh"):
        setattr(m, name, lambda a, _n=name: _expr(_n, a))
    m.pow = lambda a, b: _expr("pow", a, b)
    m.atan2 = lambda a, b: _expr("atan2", a, b)
    m.Min = lambda a, b: _expr("Min", a, b)
    m.Max = lambda a, b: _expr("Max", a, b)
    m.if_then_else = if_then_else
    m.logical_and, m.logical_or, m.logical_not = logical_and, logical_or, logical_not
    m.logical_imply, m.logical_iff = logical_imply, logical_iff
    setattr(m, "__logical_and", _logical_and)
    setattr(m, "__logical_or", _logical_or)
    m.And, m.Or, m.Not, m.Iff, m.Implies = (logical_and, logical_or, logical_not,
                                            logical_iff, logical_imply)
    m.calls = []                                   # (formula, delta) of each check, for tests

    def check_satisfiability(formula, delta):
        _need_formula(formula)
        if not isinstance(delta, (float, Config)):
            raise TypeError("CheckSatisfiability(formula, delta: float)")
        m.calls.append((formula, delta))
        names = _free_variables(formula)
        rng = np.random.default_rng(0)
        P = rng.uniform(*sample_box, size=(samples, len(names)))
        ok = np.flatnonzero(np.broadcast_to(
            _evaluate(formula, {v: P[:, i] for i, v in enumerate(names)}), (samples,)))
        if not len(ok):
            return None
        box = Box(names)
        for i, v in enumerate(names):
            box[v] = Interval(P[ok[0], i])
        return box

    m.CheckSatisfiability = check_satisfiability
    m.Minimize = lambda objective, constraint, delta: None
    return m


# -- the program ----------------------------------------------------------------------------
_PROGRAM = r'''#!{python}
import sys
sys.path.insert(0, {root!r})
args = sys.argv[1:]
opts, files = {{"--precision": "0.001", "--format": "auto"}}, []
flags = set()
i = 0
while i < len(args):
    a = args[i]
    if a in ("--precision", "--format"):
        if i + 1 >= len(args):
            sys.stderr.write(f"ERROR: Got unexpected number of arguments for option {{a}}.\n\n")
            sys.exit(1)
        opts[a] = args[i + 1]
        i += 2
        continue
    if a in ("--model", "--produce-models"):
        flags.add("--model")
    elif a.startswith("--"):
        pass                                  # other dReal options: accepted, ignored
    else:
        files.append(a)
    i += 1
try:
    delta = float(opts["--precision"])
    assert delta > 0
except (ValueError, AssertionError):
    sys.stderr.write(f'ERROR: Got invalid argument "{{opts["--precision"]}}" for option '
                     "--precision.\n\n")
    sys.exit(1)
if len(files) != 1:
    sys.stderr.write("dreal [OPTIONS] <input file> (.smt2 or .dr)\n")
    sys.exit(1)
import os
if os.environ.get("FAKE_DREAL_LOG"):
    with open(os.environ["FAKE_DREAL_LOG"], "a") as log:
        log.write(" ".join(["dreal", *args]) + "\n")
path = files[0]
if not os.path.isfile(path):
    sys.stderr.write(f"File not found: {{path}}\n\n")
    sys.exit(1)
if opts["--format"] != "smt2" and not path.endswith(".smt2"):
    sys.stderr.write(f"Unknown extension: {{path}}\n\n")
    sys.exit(1)
text = open(path).read()
from symbarrier.export.printer import numeral_tokens
for tok in numeral_tokens(text):
    if not tok.lstrip("+-").isdigit():
        continue
    n = int(tok)
    if abs(n) >= 2 ** 63:
        sys.stderr.write("At line 1 the following value would fall out of the range of the "
                         f"result type (long):\n{{tok}}\nterminate called after throwing an "
                         "instance of 'std::out_of_range'\n  what():  stol\n")
        sys.exit(134)
    if abs(n) > 2 ** 53:
        sys.stderr.write("terminate called after throwing an instance of "
                         "'std::runtime_error'\n  what():  dreal/util/math.cc:53 Fail to "
                         f"convert a int64_t value {{n}} to double\n")
        sys.exit(134)
from symbarrier.export.reader import Smt2Error
from symbarrier.verifiers.smt2_solve import solve_smt2_text
try:
    answer, result = solve_smt2_text(text, delta)
except Smt2Error as err:
    sys.stderr.write(f"{{path}}:1.1: syntax error, {{err}}\n")
    sys.exit(0)
if answer == "unsat":
    print("unsat")
    sys.exit(0)
lines = answer.splitlines()
print(f"delta-sat with delta = {{delta:g}}")
if "--model" in flags:
    for ln in lines[1:]:
        name, _, rest = ln.partition(" : ")
        lo, _, hi = rest.strip("[]").partition(", ")
        print(f"{{name}} : [{{float(lo):.19g}}, {{float(hi):.19g}}]")
'''


def write_executable(bindir: Path, root: Path) -> Path:
    """Write the fake ``dreal`` program into ``bindir`` (it imports symbarrier from
    ``root``); returns its path."""
    exe = Path(bindir) / "dreal"
    exe.write_text(_PROGRAM.format(python=sys.executable, root=str(root)))
    exe.chmod(0o755)
    return exe
