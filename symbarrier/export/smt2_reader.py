"""Read SMT-LIB2 (the dialect :mod:`.smt2` prints, and plain dReal benchmark style) and
answer it with the built-in verifier.

Accepted: ``set-logic``, ``set-info``, ``set-option`` (ignored), ``declare-fun``/
``declare-const`` of sort Real, ``define-fun`` without arguments, ``assert``, ``check-sat``,
``exit``, ``get-model`` (ignored), comments; terms ``true false and or not => ite = < <= > >=``,
n-ary ``+ - * /``, ``let`` (parallel, nested, shadowing), numerals and decimals, and the
function words ``exp log sin cos tan asin acos atan atan2 sinh cosh tanh sqrt pow min max
abs`` (also ``arcsin arccos arctan arctan2 ^``).

Semantics.  Literal arithmetic is folded exactly (``(/ p q)`` reads back the exact double
that was printed); a decimal that is not a double is rounded to the nearest one (reported
in the answer's message).  Everything else is built as CasADi SX.

The question "is the conjunction of the asserts satisfiable?" becomes verifier queries
"goal(x) < 0 on a region" (``unsat`` iff every query is proved):

* top-level bounds ``(<= c x)``, ``(<= x c)``, ``(= x c)`` (any of ``< <= >= > =``, either
  side) form the search box (rounded outward when ``c`` is not a double); a variable used by
  the formula without both bounds is an error;
* the last top-level inequality atom that is not a bound is the goal: ``a >= b`` gives
  ``goal = a - b`` (and ``a <= b`` gives ``b - a``);
* the first top-level equality that is not a bound becomes the band;
* a top-level disjunction of bound-only cases (the faces of a box, the outside of a box)
  becomes the list of search boxes;
* every other conjunct becomes a :class:`FormulaSet` include (boxes are classified by
  interval evaluation of its atoms);
* with no top-level goal atom, a top-level disjunction is split into one case per
  disjunct (DNF on demand).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from fractions import Fraction

import casadi as ca
import numpy as np

from ..conditions.query import Query
from ..errors import ModelFileError
from ..model.spec import VerifierBudget
from ..system.sets import StateSet
from ..verdicts import Verdict
from ..verifiers.base import QueryResult, Verifier


class Smt2Error(ModelFileError):
    """Malformed or unsupported SMT-LIB2 input."""


# -- tokens and s-expressions ---------------------------------------------------------------
@dataclass(frozen=True)
class Sym:
    """A symbol token (quoted ``|x|`` symbols keep only the inner text)."""

    name: str
    line: int


def _tokens(text: str):
    i, n, line = 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == ";":
            while i < n and text[i] != "\n":
                i += 1
        elif c in "()":
            yield c, line
            i += 1
        elif c == "|":
            j = text.find("|", i + 1)
            if j < 0:
                raise Smt2Error(f"line {line}: unterminated quoted symbol")
            yield Sym(text[i + 1:j], line), line
            line += text.count("\n", i, j)
            i = j + 1
        elif c == '"':
            j = i + 1
            while True:
                j = text.find('"', j)
                if j < 0:
                    raise Smt2Error(f"line {line}: unterminated string")
                if j + 1 < n and text[j + 1] == '"':
                    j += 2
                    continue
                break
            yield ("str", text[i + 1:j]), line
            line += text.count("\n", i, j)
            i = j + 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in '();|"':
                j += 1
            yield Sym(text[i:j], line), line
            i = j


def parse_sexprs(text: str) -> list:
    """S-expressions of ``text`` as nested lists of :class:`Sym` / string tuples."""
    stack: list[list] = [[]]
    opened: list[int] = []
    for tok, line in _tokens(text):
        if tok == "(":
            stack.append([])
            opened.append(line)
        elif tok == ")":
            if len(stack) == 1:
                raise Smt2Error(f"line {line}: unbalanced ')'")
            done = stack.pop()
            opened.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1:
        raise Smt2Error(f"line {opened[-1]}: '(' is never closed")
    return stack[0]


# -- terms and formulas ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Num:
    value: Fraction


@dataclass(frozen=True, eq=False)
class Var:
    name: str
    index: int


@dataclass(frozen=True, eq=False)
class App:
    word: str
    args: tuple


@dataclass(frozen=True, eq=False)
class Ite:
    cond: tuple
    then: object
    other: object


Term = Num | Var | App | Ite
# formulas: ("atom", rel, a, b) rel in <= < >= > =; ("and", fs); ("or", fs); ("not", f);
# ("true",); ("false",)
TRUE, FALSE = ("true",), ("false",)

#: function words -> canonical name and arity (None = n-ary, at least 1)
FUNCTIONS = {
    "exp": ("exp", 1), "log": ("log", 1), "sin": ("sin", 1), "cos": ("cos", 1),
    "tan": ("tan", 1), "asin": ("asin", 1), "arcsin": ("asin", 1), "acos": ("acos", 1),
    "arccos": ("acos", 1), "atan": ("atan", 1), "arctan": ("atan", 1),
    "atan2": ("atan2", 2), "arctan2": ("atan2", 2), "sinh": ("sinh", 1),
    "cosh": ("cosh", 1), "tanh": ("tanh", 1), "sqrt": ("sqrt", 1), "abs": ("abs", 1),
    "pow": ("pow", 2), "^": ("pow", 2), "min": ("min", None), "max": ("max", None),
}
ARITH = ("+", "-", "*", "/")
RELATIONS = ("<=", "<", ">=", ">", "=")
NEGATED = {"<=": ">", "<": ">=", ">=": "<", ">": "<="}


def _is_formula(v) -> bool:
    return isinstance(v, tuple)


def _fold(word: str, vals: list[Fraction]) -> Fraction:
    if word == "-" and len(vals) == 1:
        return -vals[0]
    acc = vals[0]
    for v in vals[1:]:
        if word == "+":
            acc += v
        elif word == "-":
            acc -= v
        elif word == "*":
            acc *= v
        else:
            if v == 0:
                raise Smt2Error("division by the literal 0")
            acc /= v
    return acc


def _number(text: str) -> Fraction | None:
    try:
        if text[0].isdigit() or (len(text) > 1 and text[0] in "+-." and
                                 (text[1].isdigit() or text[1] == ".")):
            return Fraction(text)
    except (ValueError, ZeroDivisionError):
        return None
    return None


class _Script:
    """Runs the commands of a script and builds its terms."""

    def __init__(self) -> None:
        self.vars: dict[str, Var] = {}
        self.defs: dict[str, object] = {}
        self.asserts: list[tuple] = []
        self.logic = ""
        self.check_sat = False

    def run(self, sexprs: list) -> None:
        for cmd in sexprs:
            if not isinstance(cmd, list) or not cmd or not isinstance(cmd[0], Sym):
                raise Smt2Error(f"expected a command like (assert ...), got {_show(cmd)}")
            head, line = cmd[0].name, cmd[0].line
            try:
                if self.run_command(head, cmd):
                    break
            except Smt2Error as err:
                if str(err).startswith("line "):
                    raise
                raise Smt2Error(f"line {line}: {err}") from None

    def run_command(self, head: str, cmd: list) -> bool:
        if head in ("set-logic", "set-info", "set-option", "get-model", "get-info",
                    "push", "pop", "echo"):
            if head == "set-logic" and len(cmd) > 1:
                self.logic = _sym(cmd[1])
            return False
        if head in ("declare-fun", "declare-const"):
            self.declare(head, cmd)
        elif head == "define-fun":
            if len(cmd) != 5 or not isinstance(cmd[2], list) or cmd[2]:
                raise Smt2Error("only define-fun without arguments is supported: "
                                "(define-fun name () Real term)")
            name = _sym(cmd[1])
            self.defs[name] = self.term_or_formula(cmd[4], ())
        elif head == "assert":
            if len(cmd) != 2:
                raise Smt2Error("assert takes one formula")
            f = self.term_or_formula(cmd[1], ())
            if not _is_formula(f):
                raise Smt2Error("assert needs a formula, got a real-valued term")
            self.asserts.append(f)
        elif head == "check-sat":
            self.check_sat = True
        elif head == "exit":
            return True
        else:
            raise Smt2Error(f"unsupported command '{head}'; supported: set-logic, set-info, "
                            "declare-fun, declare-const, define-fun, assert, check-sat, exit")
        return False

    def declare(self, head: str, cmd: list) -> None:
        if head == "declare-fun":
            if len(cmd) != 4 or cmd[2] != []:
                raise Smt2Error("only constants are supported: (declare-fun x () Real)")
            sort = cmd[3]
        else:
            if len(cmd) != 3:
                raise Smt2Error("expected (declare-const x Real)")
            sort = cmd[2]
        name = _sym(cmd[1])
        if not isinstance(sort, Sym) or sort.name != "Real":
            raise Smt2Error(f"variable '{name}' has sort {_show(sort)}; only Real is supported")
        if name in self.vars:
            raise Smt2Error(f"variable '{name}' is declared twice")
        self.vars[name] = Var(name, len(self.vars))

    # terms ----------------------------------------------------------------------------
    def term_or_formula(self, e, env: tuple):
        """Build the term or formula of s-expression ``e``; ``env`` is the let scopes."""
        if isinstance(e, Sym):
            return self.symbol(e.name, env)
        if isinstance(e, tuple):
            raise Smt2Error("a string is not a term")
        if not e:
            raise Smt2Error("empty application ()")
        head = e[0]
        if not isinstance(head, Sym):
            raise Smt2Error(f"cannot apply {_show(head)}")
        word = head.name
        if word == "let":
            return self.let(e, env)
        if word == "!":                      # annotated term (! t :named n)
            return self.term_or_formula(e[1], env)
        args = [self.term_or_formula(a, env) for a in e[1:]]
        return self.apply(word, args)

    def symbol(self, name: str, env: tuple):
        for scope in reversed(env):
            if name in scope:
                return scope[name]
        if name in self.vars:
            return self.vars[name]
        if name in self.defs:
            return self.defs[name]
        if name == "true":
            return TRUE
        if name == "false":
            return FALSE
        num = _number(name)
        if num is not None:
            return Num(num)
        raise Smt2Error(f"unknown symbol '{name}': declare it with (declare-fun {name} () Real)")

    def let(self, e: list, env: tuple):
        if len(e) != 3 or not isinstance(e[1], list):
            raise Smt2Error("expected (let ((name term) ...) body)")
        scope = {}
        for b in e[1]:
            if not isinstance(b, list) or len(b) != 2:
                raise Smt2Error(f"bad let binding {_show(b)}")
            scope[_sym(b[0])] = self.term_or_formula(b[1], env)
        return self.term_or_formula(e[2], (*env, scope))

    def apply(self, word: str, args: list):
        if word in ("and", "or"):
            return _logic(word, [self.formula(a, word) for a in args])
        if word == "not":
            _arity(word, args, 1)
            return ("not", self.formula(args[0], word))
        if word == "=>":
            _arity(word, args, 2, more=True)
            f = self.formula(args[-1], word)
            for a in reversed(args[:-1]):
                f = _logic("or", [("not", self.formula(a, word)), f])
            return f
        if word == "ite":
            _arity(word, args, 3)
            cond = self.formula(args[0], word)
            if _is_formula(args[1]) and _is_formula(args[2]):
                return _logic("or", [_logic("and", [cond, args[1]]),
                                     _logic("and", [("not", cond), args[2]])])
            return Ite(cond, self.term(args[1], word), self.term(args[2], word))
        if word in RELATIONS:
            if word == "=" and all(_is_formula(a) for a in args):
                _arity(word, args, 2)
                a, b = args
                return _logic("or", [_logic("and", [a, b]),
                                     _logic("and", [("not", a), ("not", b)])])
            _arity(word, args, 2, more=True)
            terms = [self.term(a, word) for a in args]
            return _logic("and", [("atom", word, terms[k], terms[k + 1])
                                  for k in range(len(terms) - 1)])
        if word in ARITH:
            _arity(word, args, 2 if word == "/" else 1, more=True)
            terms = [self.term(a, word) for a in args]
            if len(terms) == 1 and word != "-":
                return terms[0]
            if all(isinstance(t, Num) for t in terms):
                return Num(_fold(word, [t.value for t in terms]))
            return App(word, tuple(terms))
        if word in FUNCTIONS:
            name, arity = FUNCTIONS[word]
            if arity is None:
                _arity(word, args, 1, more=True)
            else:
                _arity(word, args, arity)
            return App(name, tuple(self.term(a, word) for a in args))
        raise Smt2Error(f"unknown function '{word}'; supported: " + " ".join(
            ["and", "or", "not", "=>", "ite", *RELATIONS, *ARITH, *sorted(FUNCTIONS)]))

    def term(self, v, where: str):
        if _is_formula(v):
            raise Smt2Error(f"'{where}' needs a real-valued term, got a formula")
        return v

    def formula(self, v, where: str):
        if not _is_formula(v):
            raise Smt2Error(f"'{where}' needs a formula, got a real-valued term")
        return v


def _sym(e) -> str:
    if not isinstance(e, Sym):
        raise Smt2Error(f"expected a symbol, got {_show(e)}")
    return e.name


def _show(e) -> str:
    if isinstance(e, Sym):
        return e.name
    if isinstance(e, list):
        return "(" + " ".join(_show(a) for a in e[:4]) + (" ..." if len(e) > 4 else "") + ")"
    return repr(e)


def _arity(word: str, args: list, n: int, more: bool = False) -> None:
    if len(args) < n or (not more and len(args) != n):
        raise Smt2Error(f"'{word}' takes {n}{' or more' if more else ''} argument(s), "
                        f"got {len(args)}")


def _logic(kind: str, parts: list) -> tuple:
    """``and``/``or`` with constants folded and nested same-kind nodes flattened."""
    unit, zero = (TRUE, FALSE) if kind == "and" else (FALSE, TRUE)
    out = []
    for p in parts:
        if p is unit or p == unit:
            continue
        if p is zero or p == zero:
            return zero
        out.extend(p[1] if p[0] == kind else [p])
    if not out:
        return unit
    return out[0] if len(out) == 1 else (kind, tuple(out))


def nnf(f: tuple, negate: bool = False) -> tuple:
    """Negation normal form: ``not`` only on atoms, and there turned into the flipped atom."""
    kind = f[0]
    if kind == "not":
        return nnf(f[1], not negate)
    if kind == "true":
        return FALSE if negate else TRUE
    if kind == "false":
        return TRUE if negate else FALSE
    if kind == "atom":
        if not negate:
            return f
        _, rel, a, b = f
        if rel == "=":
            return ("or", (("atom", "<", a, b), ("atom", ">", a, b)))
        return ("atom", NEGATED[rel], a, b)
    if kind in ("and", "or"):
        new = kind if not negate else ("or" if kind == "and" else "and")
        return _logic(new, [nnf(p, negate) for p in f[1]])
    raise Smt2Error(f"internal: unknown formula node {kind!r}")


# -- lowering to CasADi ---------------------------------------------------------------------
_SX_FUN: dict[str, Callable] = {
    "exp": ca.exp, "log": ca.log, "sin": ca.sin, "cos": ca.cos, "tan": ca.tan,
    "asin": ca.asin, "acos": ca.acos, "atan": ca.atan, "atan2": ca.atan2, "sinh": ca.sinh,
    "cosh": ca.cosh, "tanh": ca.tanh, "sqrt": ca.sqrt, "abs": ca.fabs,
}


class _Lower:
    """Terms -> SX (memoized, so shared let-bound terms stay shared)."""

    def __init__(self, xs: list[ca.SX]) -> None:
        self.xs = xs
        self.memo: dict[int, ca.SX] = {}
        self.inexact = 0

    def num(self, value: Fraction) -> ca.SX:
        f = float(value)
        if Fraction(f) != value:
            self.inexact += 1
        return ca.SX(f)

    def sx(self, t) -> ca.SX:
        """Lower term ``t`` (iteratively: let-bound DAGs can be thousands of levels deep)."""
        memo = self.memo
        stack = [(t, False)]
        while stack:
            node, ready = stack.pop()
            key = id(node)
            if key in memo:
                continue
            if isinstance(node, Num):
                memo[key] = self.num(node.value)
            elif isinstance(node, Var):
                memo[key] = self.xs[node.index]
            elif isinstance(node, Ite):
                if ready:
                    memo[key] = ca.if_else(self.cond(node.cond), memo[id(node.then)],
                                           memo[id(node.other)])
                else:
                    stack.append((node, True))
                    stack.extend((a, False) for a in (node.then, node.other)
                                 if id(a) not in memo)
            elif ready:
                memo[key] = self.app(node.word, [memo[id(a)] for a in node.args])
            else:
                stack.append((node, True))
                stack.extend((a, False) for a in node.args if id(a) not in memo)
        return memo[id(t)]

    @staticmethod
    def app(word: str, a: list[ca.SX]) -> ca.SX:
        return apply_word(word, a, {"min": ca.fmin, "max": ca.fmax, **_SX_FUN})

    def cond(self, f: tuple) -> ca.SX:
        """A formula as a 0/1 SX expression (for ``ite`` conditions)."""
        kind = f[0]
        if kind == "true":
            return ca.SX(1)
        if kind == "false":
            return ca.SX(0)
        if kind == "not":
            return ca.logic_not(self.cond(f[1]))
        if kind in ("and", "or"):
            op = ca.logic_and if kind == "and" else ca.logic_or
            acc = self.cond(f[1][0])
            for p in f[1][1:]:
                acc = op(acc, self.cond(p))
            return acc
        _, rel, a, b = f
        a, b = self.sx(a), self.sx(b)
        return {"<=": a <= b, "<": a < b, ">=": a >= b, ">": a > b, "=": a == b}[rel]


def apply_word(word: str, a: list, funcs: dict):
    """Apply an SMT-LIB function word to built terms (SX, or another backend's expressions):
    n-ary ``+ - * /`` fold left, unary ``-`` negates, ``min``/``max`` fold, ``pow`` is
    ``**``, any other word is ``funcs[word](*a)``."""
    if word in ("+", "-", "*", "/"):
        if word == "-" and len(a) == 1:
            return -a[0]
        acc = a[0]
        for b in a[1:]:
            acc = acc + b if word == "+" else acc - b if word == "-" else \
                acc * b if word == "*" else acc / b
        return acc
    if word == "pow":
        return a[0] ** a[1]
    if word in ("min", "max"):
        acc = a[0]
        for b in a[1:]:
            acc = funcs[word](acc, b)
        return acc
    return funcs[word](*a)


# -- the formula set ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FormulaSet(StateSet):
    """``{x : tree(x)}`` for an and/or tree of atoms ``g_k(x) <= 0`` (``le``), ``< 0``
    (``lt``) or ``= 0`` (``eq``); ``tree`` nodes are ``("atom", k)``, ``("and"|"or", (...))``.

    Boxes are classified by one interval evaluation of all ``g_k`` (compiled program):
    ``le`` is inside when ``hi <= 0`` and outside when ``lo > 0``, and so on; ``and``/``or``
    combine these three-valued answers soundly.
    """

    x: ca.SX
    tree: tuple
    kinds: tuple[str, ...]
    g: ca.Function
    kind = "formula"
    _program: list = field(default_factory=list, repr=False)

    def _combine(self, tree, inside, outside):
        if tree[0] == "atom":
            return inside[tree[1]], outside[tree[1]]
        parts = [self._combine(t, inside, outside) for t in tree[1]]
        if tree[0] == "and":
            return (np.all([p[0] for p in parts], axis=0),
                    np.any([p[1] for p in parts], axis=0))
        return (np.any([p[0] for p in parts], axis=0), np.all([p[1] for p in parts], axis=0))

    def contains(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        G = np.asarray(self.g(X.T)).reshape(len(self.kinds), -1)
        with np.errstate(invalid="ignore"):
            sat = np.array([G[k] <= 0 if kd == "le" else G[k] < 0 if kd == "lt" else G[k] == 0
                            for k, kd in enumerate(self.kinds)])
        return self._combine(self.tree, sat, ~sat)[0]

    def classify(self, lo, hi):
        from ..graph.program import compile_function
        lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
        if not self._program:
            self._program.append(compile_function(self.g))
        glo, ghi = self._program[0].interval([lo.T], [hi.T])[0]
        ins, outs = [], []
        with np.errstate(invalid="ignore"):
            for k, kd in enumerate(self.kinds):
                a, b = glo[k], ghi[k]
                if kd == "le":
                    ins.append(b <= 0), outs.append(a > 0)
                elif kd == "lt":
                    ins.append(b < 0), outs.append(a >= 0)
                else:
                    ins.append((a == 0) & (b == 0)), outs.append((a > 0) | (b < 0))
        return self._combine(self.tree, np.array(ins), np.array(outs))

    def classify_rigorous(self, lo, hi):
        """The same atom tests on arb balls of every ``g_k`` (:meth:`Program.rigorous`)."""
        from ..graph.program import compile_function
        if not self._program:
            self._program.append(compile_function(self.g))
        g = self._program[0].rigorous([list(zip(lo, hi))])[0]
        ins = [gk <= 0 if kd == "le" else gk < 0 if kd == "lt" else gk == 0
               for gk, kd in zip(g, self.kinds)]
        outs = [gk > 0 if kd == "le" else gk >= 0 if kd == "lt" else (gk > 0) or (gk < 0)
                for gk, kd in zip(g, self.kinds)]
        inside, outside = self._combine(self.tree, np.array(ins), np.array(outs))
        return bool(inside), bool(outside)

    def formula(self, x):
        gx = self.g(x)

        def walk(t):
            if t[0] == "atom":
                k = t[1]
                if self.kinds[k] == "eq":
                    return ("and", [("le", gx[k]), ("le", -gx[k])])
                return (self.kinds[k], gx[k])
            return (t[0], [walk(p) for p in t[1]])
        return walk(self.tree)

    def describe(self, states):
        return f"formula with {len(self.kinds)} atoms"


# -- problem -> queries ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Problem:
    """A parsed script: variables (declaration order), the conjunction of its asserts."""

    names: tuple[str, ...]
    x: ca.SX
    formula: tuple
    logic: str = ""
    lower: _Lower | None = field(default=None, repr=False)

    def queries(self, max_cases: int = 4096) -> list[Query]:
        """Verifier queries whose joint proof means ``unsat`` (see the module docstring)."""
        out: list[Query] = []
        _Cases(self, max_cases).split(_conjuncts(nnf(self.formula)), out)
        return out


def _conjuncts(f: tuple) -> list[tuple]:
    if f[0] == "and":
        return list(f[1])
    return [] if f == TRUE else [f]


def _outward(value: Fraction) -> tuple[float, float]:
    """The doubles just below and just above (or at) a rational."""
    f = float(value)
    lo = f if Fraction(f) <= value else math.nextafter(f, -math.inf)
    hi = f if Fraction(f) >= value else math.nextafter(f, math.inf)
    return lo, hi


def _bound(atom: tuple):
    """``(index, lo, hi, strict)`` when the atom compares a variable with a literal; a
    literal that is not a double is rounded outward, so the box contains the real set."""
    _, rel, a, b = atom
    if isinstance(a, Var) and isinstance(b, Num):
        v, c, r = a, b.value, rel
    elif isinstance(a, Num) and isinstance(b, Var):
        v, c, r = b, a.value, {"<=": ">=", "<": ">", ">=": "<=", ">": "<", "=": "="}[rel]
    else:
        return None
    down, up = _outward(c)
    if r in ("<=", "<"):
        return v.index, -math.inf, up, r == "<"
    if r in (">=", ">"):
        return v.index, down, math.inf, r == ">"
    return v.index, down, up, False


def _is_bound_case(f: tuple) -> bool:
    if f[0] == "atom":
        return _bound(f) is not None
    return f[0] == "and" and all(p[0] == "atom" and _bound(p) is not None for p in f[1])


class _Cases:
    def __init__(self, problem: Problem, max_cases: int) -> None:
        self.p, self.max_cases = problem, max_cases
        self.lower = problem.lower
        self.n = len(problem.names)

    def split(self, conj: list[tuple], out: list[Query]) -> None:
        if any(c == FALSE for c in conj):
            return
        atoms = [c for c in conj if c[0] == "atom" and _bound(c) is None]
        goal = next((a for a in reversed(atoms) if a[1] != "="), None)
        if goal is None:
            ors = [c for c in conj if c[0] == "or" and not all(_is_bound_case(d) for d in c[1])]
            ors = ors or [c for c in conj if c[0] == "or"]
            if ors:
                rest = [c for c in conj if c is not ors[0]]
                for d in ors[0][1]:
                    if len(out) >= self.max_cases:
                        raise Smt2Error(f"the formula splits into more than {self.max_cases} "
                                        "cases; give it a top-level goal atom")
                    self.split(rest + _conjuncts(d), out)
                return
        q = self.query(conj, goal, len(out))
        if q is not None:
            out.append(q)

    def query(self, conj: list[tuple], goal: tuple | None, k: int) -> Query | None:
        lo, hi = np.full(self.n, -math.inf), np.full(self.n, math.inf)
        rest: list[tuple] = []
        search_or = None
        band = None
        for c in conj:
            b = _bound(c) if c[0] == "atom" else None
            if b is not None:
                i, a, z, strict = b
                lo[i], hi[i] = max(lo[i], a), min(hi[i], z)
                if strict:
                    rest.append(c)
            elif c is goal:
                continue
            elif c[0] == "atom" and c[1] == "=" and band is None:
                band = c
            elif search_or is None and c[0] == "or" and all(_is_bound_case(d) for d in c[1]):
                search_or = c
                if any(p[1] in ("<", ">") for d in c[1] for p in _conjuncts(d)):
                    rest.append(c)           # strictness decides membership exactly
            else:
                rest.append(c)
        boxes = self.boxes(lo, hi, search_or)
        if not boxes:
            return None                       # empty region: nothing to prove
        L = self.lower
        goal_sx = ca.SX(0.0) if goal is None else _atom_g(goal, L, goal=True)
        band_sx = None if band is None else L.sx(band[2]) - L.sx(band[3])
        include = ()
        if rest:
            include = (self.formula_set(_logic("and", rest)),)
        boxes = self.check_bounded(boxes, goal_sx, band_sx, include)
        return Query(f"smt2_case{k + 1}", self.p.x, goal_sx, tuple(boxes), include, (),
                     band_sx, "the negated assertions of an SMT-LIB2 file")

    def boxes(self, lo, hi, search_or):
        if search_or is None:
            cases = [(lo, hi)]
        else:
            cases = []
            for d in search_or[1]:
                a, b = lo.copy(), hi.copy()
                for p in _conjuncts(d):
                    i, u, z, _ = _bound(p)
                    a[i], b[i] = max(a[i], u), min(b[i], z)
                cases.append((a, b))
        return [(a, b) for a, b in cases if np.all(a <= b)]

    def check_bounded(self, boxes, goal_sx, band_sx, include):
        exprs = [goal_sx] + ([band_sx] if band_sx is not None else [])
        for s in include:
            exprs.append(s.g(self.p.x))
        allx = ca.vertcat(*[ca.vec(e) for e in exprs])
        out = []
        for a, b in boxes:
            a, b = a.copy(), b.copy()
            for i in range(self.n):
                if math.isfinite(a[i]) and math.isfinite(b[i]):
                    continue
                if ca.depends_on(allx, self.p.x[i]):
                    name = self.p.names[i]
                    raise Smt2Error(
                        f"variable '{name}' is unbounded ([{a[i]}, {b[i]}]); the built-in "
                        f"solver searches a bounded box: add top-level bounds such as "
                        f"(assert (<= -10 {name})) and (assert (<= {name} 10))")
                # an unused variable: any value within its bounds will do
                a[i] = b[i] = a[i] if math.isfinite(a[i]) else b[i] if math.isfinite(b[i]) else 0.0
            out.append((a, b))
        return out

    def formula_set(self, f: tuple) -> FormulaSet:
        L = self.lower
        exprs: list[ca.SX] = []
        kinds: list[str] = []

        def walk(t):
            if t[0] == "atom":
                _, rel, a, b = t
                if rel == "=":
                    exprs.append(L.sx(a) - L.sx(b))
                    kinds.append("eq")
                else:
                    exprs.append(_atom_g(t, L, goal=False))
                    kinds.append("le" if rel in ("<=", ">=") else "lt")
                return ("atom", len(exprs) - 1)
            if t[0] in ("and", "or"):
                return (t[0], tuple(walk(p) for p in t[1]))
            if t == TRUE:
                exprs.append(ca.SX(-1.0))
                kinds.append("le")
                return ("atom", len(exprs) - 1)
            raise Smt2Error(f"internal: unexpected formula node {t[0]!r}")
        tree = walk(f)
        g = ca.Function("formula_atoms", [self.p.x], [ca.vertcat(*exprs)], ["x"], ["g"])
        return FormulaSet(self.p.x, tree, tuple(kinds), g)


def _atom_g(atom: tuple, L: _Lower, goal: bool) -> ca.SX:
    """For a region atom: ``g`` with the atom meaning ``g <= 0`` (or ``< 0``).  For the goal
    atom: ``g`` with the atom meaning ``g >= 0`` (or ``> 0``), so the query proves ``g < 0``."""
    _, rel, a, b = atom
    a, b = L.sx(a), L.sx(b)
    small_side_first = rel in ("<=", "<")
    if goal:
        return b - a if small_side_first else a - b
    return a - b if small_side_first else b - a


# -- entry points ---------------------------------------------------------------------------
def read_smt2(text: str) -> Problem:
    """Parse a script (see the module docstring) into a :class:`Problem`."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 200_000))
    try:
        script = _Script()
        script.run(parse_sexprs(text))
    finally:
        sys.setrecursionlimit(old)
    if not script.vars:
        raise Smt2Error("the script declares no variables")
    names = tuple(script.vars)
    xs = [ca.SX.sym(n) for n in names]
    lower = _Lower(xs)
    formula = _logic("and", script.asserts)
    return Problem(names, ca.vertcat(*xs), formula, script.logic, lower)


def _queries(problem: Problem) -> list[Query]:
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 200_000))
    try:
        return problem.queries()
    finally:
        sys.setrecursionlimit(old)


def _fmt(v: float) -> str:
    return repr(float(v))


def format_answer(verdict: Verdict, names, delta: float, box=None) -> str:
    """dReal's answer format: ``unsat``, ``delta-sat with delta = d`` + ``name : [lo, hi]``
    lines, or ``unknown``."""
    if verdict is Verdict.PROVED:
        return "unsat"
    if box is None:
        return "unknown"
    lines = [f"delta-sat with delta = {delta!r}"]
    lines.extend(f"{n} : [{_fmt(a)}, {_fmt(b)}]" for n, a, b in zip(names, *box, strict=True))
    return "\n".join(lines)


def solve_smt2_text(text: str, delta: float = 1e-3, *, verifier: Verifier | None = None,
                    budget: VerifierBudget | None = None) -> tuple[str, QueryResult]:
    """Answer an SMT-LIB2 script with a verifier (default: the built-in branch-and-prune).

    Returns the answer in dReal's format and a :class:`QueryResult` whose verdict is
    ``proved`` (``unsat``), ``counterexample`` (a point satisfying the formula, printed as a
    degenerate delta-sat box), ``delta-sat`` (an undecided box of width <= delta), or
    ``unknown``/``timeout``.
    """
    from ..verifiers.branch_and_prune import BranchAndPrune
    t0 = time.perf_counter()
    problem = read_smt2(text)
    queries = _queries(problem)
    verifier = verifier or BranchAndPrune()
    budget = replace(budget or VerifierBudget(), delta=float(delta))
    names = problem.names
    note = (f"; {problem.lower.inexact} decimal constant(s) rounded to the nearest double"
            if problem.lower.inexact else "")
    boxes = 0
    for q in queries:
        r = verifier.check(q, budget)
        boxes += r.boxes
        if r.verdict is Verdict.PROVED:
            continue
        box = None
        if r.verdict is Verdict.COUNTEREXAMPLE and len(r.counterexamples):
            p = np.asarray(r.counterexamples[0], float)
            box = (p, p)
        elif r.verdict is Verdict.DELTA_SAT and r.box is not None:
            box = r.box
        answer = format_answer(r.verdict, names, delta, box)
        return answer, QueryResult("smt2", r.verdict, boxes, time.perf_counter() - t0,
                                   r.counterexamples, r.values, r.box,
                                   f"{q.name}: {r.message}{note}", r.verifier)
    return "unsat", QueryResult("smt2", Verdict.PROVED, boxes, time.perf_counter() - t0,
                                message=f"{len(queries)} case(s) proved{note}",
                                verifier=verifier.name)
