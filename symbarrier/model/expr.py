"""The model-file expression grammar, built into CasADi SX.

Grammar (README, "Model files"): numbers, declared names, ``+ - * / ^ **``, unary minus,
parentheses, the constants ``pi`` and ``e``, and the functions in :data:`FUNCTIONS`.  ``^``
means power (it binds like ``**``).  It is a subset of Python's expression syntax with
Python's precedence and Python's NFKC normalisation of names, parsed by the iterative parser
in :mod:`.grammar` (limits: :data:`~.grammar.MAX_CHARS` characters,
:data:`~.grammar.MAX_DEPTH` levels of nesting).  Nothing is ever ``eval``-ed, and a constant
that folds to inf or NaN is an error. """

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import casadi as ca

from ..errors import ExpressionError, did_you_mean
from .grammar import RELATIONS, GrammarError, Parser
from .names import describe, lookalike_hint, normalize

Builder = Callable[..., ca.SX]


def _sigmoid(x: ca.SX) -> ca.SX:
    return 1.0 / (1.0 + ca.exp(-x))


#: function name -> (number of arguments, SX builder)
FUNCTIONS: dict[str, tuple[int, Builder]] = {
    "sin": (1, ca.sin), "cos": (1, ca.cos), "tan": (1, ca.tan),
    "asin": (1, ca.asin), "acos": (1, ca.acos), "atan": (1, ca.atan),
    "atan2": (2, ca.atan2), "sinh": (1, ca.sinh), "cosh": (1, ca.cosh),
    "tanh": (1, ca.tanh), "exp": (1, ca.exp), "log": (1, ca.log), "sqrt": (1, ca.sqrt),
    "abs": (1, ca.fabs), "min": (2, ca.fmin), "max": (2, ca.fmax), "sigmoid": (1, _sigmoid),
}
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}
__all__ = ["FUNCTIONS", "CONSTANTS", "RELATIONS", "to_sx", "to_relation", "to_number"]


def _short(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


def _source(text: object, what: str, where: dict) -> str:
    """The expression text of a YAML value: a string, or a finite int/float (not a bool)."""
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ExpressionError(f"expected {what} as a string or number, got "
                              f"{type(text).__name__}", **where)
    if isinstance(text, float) and not math.isfinite(text):
        raise ExpressionError(f"'{text}' is not a finite number", **where)
    if isinstance(text, int) and abs(text) > 1.7976931348623157e308:
        raise ExpressionError("the integer is too large (above 1.8e308, the largest double)",
                              **where)
    return text if isinstance(text, str) else repr(float(text)) if isinstance(text, float) \
        else str(float(text)) if abs(text) >= 2 ** 53 else str(text)


def _parse(text: object, names: Mapping[str, ca.SX], what: str, where: dict,
           relation: bool = False):
    source = _source(text, what, where)
    table = {normalize(k): v for k, v in names.items()}
    known = list(table) + [c for c in CONSTANTS if c not in table]

    def lookup(ident: str, column: int) -> ca.SX:
        if ident in table:
            return table[ident]
        if ident in CONSTANTS:
            return ca.SX(CONSTANTS[ident])
        raise GrammarError(f"undeclared name {describe(ident)}{lookalike_hint(ident, known)}"
                           f"{did_you_mean(ident, known)}; declared names are "
                           f"{', '.join(known)}", column)

    def unknown(fname: str) -> str:
        return (f"unknown function '{fname}'{did_you_mean(fname, FUNCTIONS)}; "
                f"allowed: {', '.join(sorted(FUNCTIONS))}")

    try:
        return Parser(lookup, FUNCTIONS, unknown, normalize).parse(source, relation)
    except GrammarError as err:
        at = f" (column {err.column})" if err.column else ""
        head = "cannot parse" if err.syntax else "cannot use"
        raise ExpressionError(f"{head} {what} '{_short(source)}'{at}: {err}",
                              **where) from None


def to_sx(text: object, names: Mapping[str, ca.SX], *, file: str | None = None,
          key: str | None = None, line: int | None = None) -> ca.SX:
    """Build the CasADi SX of a grammar expression.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"-V*sin(theta_r - theta_err)"``.
    names : mapping
        Declared names (states, inputs, parameters) to SX symbols or values; the keys are
        compared after NFKC normalisation, as the names in ``text`` are.
    file, key, line : optional
        Where the expression came from, for error messages.
    """
    return _parse(text, names, "an expression", {"file": file, "key": key, "line": line})


def to_relation(text: object, names: Mapping[str, ca.SX], *, file: str | None = None,
                key: str | None = None, line: int | None = None) -> tuple[ca.SX, bool]:
    """Parse ``"lhs REL rhs"`` into ``(g, strict)`` meaning ``g(x) < 0`` (strict) or ``<= 0``."""
    where = {"file": file, "key": key, "line": line}
    if not isinstance(text, str):
        raise ExpressionError(f"expected an inequality 'lhs <= rhs' as a string, got "
                              f"{type(text).__name__}", **where)
    lhs, op, rhs = _parse(text, names, "an inequality", where, relation=True)
    g = lhs - rhs if op in ("<", "<=") else rhs - lhs
    return g, op in ("<", ">")


def to_number(text: object, names: Mapping[str, ca.SX] | None = None, *,
              file: str | None = None, key: str | None = None,
              line: int | None = None) -> float:
    """Evaluate a constant expression to a finite float: numbers, ``pi``, ``e`` and the
    constant ``names`` (the model's parameters, where the loader allows them)."""
    value = to_sx(text, names or {}, file=file, key=key, line=line)
    if not value.is_constant():
        raise ExpressionError(f"expected a constant, got '{_short(str(text))}'", file=file,
                              key=key, line=line)
    number = float(ca.evalf(value))
    if not math.isfinite(number):
        raise ExpressionError(f"'{_short(str(text))}' is not a finite number", file=file,
                              key=key, line=line)
    return number
