"""A parsed script as verifier queries: the search box from top-level bounds, the goal, the
band, the included region, and the split into cases (the rules are listed in
:mod:`symbarrier.export.reader`)."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from ...conditions.query import Query
from ...system.sets import FormulaSet
from .lexer import Smt2Error, parse_sexprs
from .lower import Lower
from .script import Script
from .terms import FALSE, TRUE, Num, Var, combine, nnf


@dataclass(frozen=True, eq=False)
class Problem:
    """A parsed script: variables (declaration order), the conjunction of its asserts."""

    names: tuple[str, ...]
    x: ca.SX
    formula: tuple
    logic: str = ""
    lower: Lower | None = field(default=None, repr=False)

    def queries(self, max_cases: int = 4096) -> list[Query]:
        """Verifier queries whose joint proof means ``unsat`` (the rules are listed in
        :mod:`symbarrier.export.reader`)."""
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
            include = (self.formula_set(combine("and", rest)),)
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


def _atom_g(atom: tuple, L: Lower, goal: bool) -> ca.SX:
    """For a region atom: ``g`` with the atom meaning ``g <= 0`` (or ``< 0``).  For the goal
    atom: ``g`` with the atom meaning ``g >= 0`` (or ``> 0``), so the query proves ``g < 0``."""
    _, rel, a, b = atom
    a, b = L.sx(a), L.sx(b)
    small_side_first = rel in ("<=", "<")
    if goal:
        return b - a if small_side_first else a - b
    return a - b if small_side_first else b - a


# -- entry points ---------------------------------------------------------------------------
@contextmanager
def deep_recursion(limit: int = 200_000) -> Iterator[None]:
    """Raise the recursion limit for the nested parts of parsing and case splitting (deep
    ``let`` nesting, long ``and``/``or`` chains); restored afterwards."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, limit))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def read_smt2(text: str) -> Problem:
    """Parse a script (see :mod:`symbarrier.export.reader`) into a :class:`Problem`."""
    with deep_recursion():
        script = Script()
        script.run(parse_sexprs(text))
    if not script.vars:
        raise Smt2Error("the script declares no variables")
    names = tuple(script.vars)
    xs = [ca.SX.sym(n) for n in names]
    lower = Lower(xs)
    formula = combine("and", script.asserts)
    return Problem(names, ca.vertcat(*xs), formula, script.logic, lower)
