"""The model-file expression grammar: a whitelist over Python's ``ast``, built into CasADi SX.

Grammar (DESIGN.md): numbers, declared names, ``+ - * / ^ **``, unary minus, parentheses,
the constants ``pi`` and ``e``, and the functions in :data:`FUNCTIONS`.  ``^`` means power
(it is rewritten to ``**`` before parsing, so it binds like ``**``).  Nothing is ever
``eval``-ed: the parse tree is walked node by node and anything not listed is rejected.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping

import casadi as ca

from ..errors import ExpressionError, did_you_mean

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
_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
           ast.Pow: lambda a, b: a ** b}
RELATIONS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}


class _Builder:
    """Walks a parsed expression and builds SX, rejecting everything outside the grammar."""

    def __init__(self, names: Mapping[str, ca.SX], where: dict) -> None:
        self.names, self.where = names, where

    def fail(self, message: str) -> ExpressionError:
        return ExpressionError(message, **self.where)

    def build(self, node: ast.AST) -> ca.SX:
        if isinstance(node, ast.Expression):
            return self.build(node.body)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise self.fail(f"only numbers are allowed as literals, got {node.value!r}")
            return ca.SX(float(node.value))
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](self.build(node.left), self.build(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = self.build(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.Call):
            return self.call(node)
        raise self.fail(f"'{type(node).__name__}' syntax is not allowed in an expression; "
                        "use numbers, declared names, + - * / ^, parentheses and the functions "
                        + ", ".join(sorted(FUNCTIONS)))

    def name(self, ident: str) -> ca.SX:
        if ident in self.names:
            return self.names[ident]
        if ident in CONSTANTS:
            return ca.SX(CONSTANTS[ident])
        known = list(self.names) + list(CONSTANTS)
        raise self.fail(f"undeclared name '{ident}'{did_you_mean(ident, known)}; "
                        f"declared names are {', '.join(known)}")

    def call(self, node: ast.Call) -> ca.SX:
        if not isinstance(node.func, ast.Name):
            raise self.fail("only calls of the listed functions are allowed "
                            "(no attribute access or computed calls)")
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise self.fail(f"unknown function '{fname}'{did_you_mean(fname, FUNCTIONS)}; "
                            f"allowed: {', '.join(sorted(FUNCTIONS))}")
        arity, builder = FUNCTIONS[fname]
        if node.keywords or len(node.args) != arity:
            raise self.fail(f"{fname}() takes {arity} positional argument(s)")
        return builder(*(self.build(a) for a in node.args))


def _parse(text: object, mode_what: str, where: dict) -> ast.AST:
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ExpressionError(f"expected {mode_what} as a string or number, got "
                              f"{type(text).__name__}", **where)
    source = str(text).replace("^", "**")
    try:
        return ast.parse(source, mode="eval")
    except SyntaxError as err:
        raise ExpressionError(f"cannot parse {mode_what} '{text}': {err.msg}", **where) from err


def to_sx(text: object, names: Mapping[str, ca.SX], *, file: str | None = None,
          key: str | None = None, line: int | None = None) -> ca.SX:
    """Build the CasADi SX of a grammar expression.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"-V*sin(theta_r - theta_err)"``.
    names : mapping
        Declared names (states, inputs, parameters) to SX symbols or values.
    file, key, line : optional
        Where the expression came from, for error messages.
    """
    where = {"file": file, "key": key, "line": line}
    return _Builder(names, where).build(_parse(text, "an expression", where))


def to_relation(text: object, names: Mapping[str, ca.SX], *, file: str | None = None,
                key: str | None = None, line: int | None = None) -> tuple[ca.SX, bool]:
    """Parse ``"lhs REL rhs"`` into ``(g, strict)`` meaning ``g(x) < 0`` (strict) or ``<= 0``."""
    where = {"file": file, "key": key, "line": line}
    tree = _parse(text, "an inequality", where)
    body = tree.body  # type: ignore[attr-defined]
    if not (isinstance(body, ast.Compare) and len(body.ops) == 1
            and type(body.ops[0]) in RELATIONS):
        raise ExpressionError(f"expected one comparison 'lhs <= rhs' (with <, <=, > or >=), "
                              f"got '{text}'", **where)
    b = _Builder(names, where)
    lhs, rhs = b.build(body.left), b.build(body.comparators[0])
    op = RELATIONS[type(body.ops[0])]
    g = lhs - rhs if op in ("<", "<=") else rhs - lhs
    return g, op in ("<", ">")


def to_number(text: object, *, file: str | None = None, key: str | None = None,
              line: int | None = None) -> float:
    """Evaluate a constant expression (no names but ``pi``/``e``) to a float."""
    value = to_sx(text, {}, file=file, key=key, line=line)
    if not value.is_constant():
        raise ExpressionError(f"expected a constant, got '{text}'", file=file, key=key, line=line)
    number = float(ca.evalf(value))
    if not math.isfinite(number):
        raise ExpressionError(f"'{text}' is not a finite number", file=file, key=key, line=line)
    return number
