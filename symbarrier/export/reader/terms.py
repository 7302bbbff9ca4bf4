"""The reader's terms and formulas, and the rules that hold for any backend they are
lowered to (CasADi SX here, dReal's Python API in :mod:`symbarrier.verifiers.dreal`).

Terms: :class:`Num` (an exact rational), :class:`Var`, :class:`App` (a word applied to
terms) and :class:`Ite`.  Formulas are tuples: ``("atom", rel, a, b)`` with ``rel`` in
``<= < >= > =``; ``("and", fs)``; ``("or", fs)``; ``("not", f)``; :data:`TRUE`;
:data:`FALSE`.  Terms are compared by identity, so let-shared subterms stay shared.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from fractions import Fraction

from ..dialects import ARITH
from .lexer import Smt2Error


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
TRUE, FALSE = ("true",), ("false",)
#: the relation an atom turns into under ``not``
NEGATED = {"<=": ">", "<": ">=", ">=": "<", ">": "<="}


def is_formula(v) -> bool:
    """Formulas are tuples, terms are not."""
    return isinstance(v, tuple)


def fold(word: str, vals: list[Fraction]) -> Fraction:
    """Exact value of ``+ - * /`` on literals (n-ary, left to right)."""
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


#: the largest finite double, exactly; a literal beyond it cannot be an interval bound
MAX_DOUBLE = Fraction(sys.float_info.max)
#: exponents of ``1e400``-style literals beyond this are refused before the exact value is
#: built (``Fraction("1e999999999")`` would build a billion-digit integer)
MAX_EXPONENT = 1000


def in_double_range(value: Fraction, what: str) -> Fraction:
    """``value`` when ``|value| <= MAX_DOUBLE``, else an :class:`Smt2Error` naming ``what``
    (the interval verifier works in doubles and cannot represent it: refused, not rounded
    to infinity)."""
    if abs(value) > MAX_DOUBLE:
        raise Smt2Error(f"{what} is beyond the range of a double (|x| <= "
                        f"{sys.float_info.max:.4g}); the interval verifier cannot represent it")
    return value


def number(text: str) -> Fraction | None:
    """The exact value of a numeral or decimal token (at most :data:`MAX_DOUBLE` in
    magnitude, else an :class:`Smt2Error`), else ``None``."""
    if not (text[0].isdigit() or (len(text) > 1 and text[0] in "+-." and
                                  (text[1].isdigit() or text[1] == "."))):
        return None
    exponent = re.search(r"[eE]([+-]?[0-9]+)$", text)
    if exponent and abs(int(exponent.group(1))) > MAX_EXPONENT:
        raise Smt2Error(f"the literal {text} is beyond the range of a double (exponent "
                        f"{exponent.group(1)}, at most {MAX_EXPONENT} in magnitude accepted)")
    try:
        value = Fraction(text)
    except (ValueError, ZeroDivisionError):
        return None
    return in_double_range(value, f"the literal {text}")


def combine(kind: str, parts: list) -> tuple:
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
        return combine(new, [nnf(p, negate) for p in f[1]])
    raise Smt2Error(f"internal: unknown formula node {kind!r}")


def apply_word(word: str, a: list, funcs: dict):
    """Apply an SMT-LIB word to built terms (SX, or another backend's expressions): n-ary
    ``+ - * /`` fold left, unary ``-`` negates, ``min``/``max`` fold, any other word is
    ``funcs[word](*a)``."""
    if word in ARITH:
        if word == "-" and len(a) == 1:
            return -a[0]
        acc = a[0]
        for b in a[1:]:
            acc = acc + b if word == "+" else acc - b if word == "-" else \
                acc * b if word == "*" else acc / b
        return acc
    if word in ("min", "max"):
        acc = a[0]
        for b in a[1:]:
            acc = funcs[word](acc, b)
        return acc
    return funcs[word](*a)
