"""The one op table: every CasADi operation symbarrier understands.

Each entry gives the op's arity, the name of its interval rule (a key of
``symbarrier.interval.RULES`` and ``symbarrier.interval.rigorous.RULES``), its SMT-LIB word
in dReal's dialect (``None`` when dReal has no such function, so export refuses it; the
dialects' word sets are derived from these, :mod:`symbarrier.export.dialects`), its
monotonicity (``inc``, ``dec`` or ``none``, informational for bisection heuristics) and its
smoothness class ``smooth``:

* ``c1``: continuously differentiable at every point where it is defined and finite (the
  natural domain is open: ``div``, ``log``, ``tan`` ... are smooth on it);
* ``c0``: continuous and locally Lipschitz where finite, but not differentiable at some points
  of its domain (``fabs`` at 0, ``fmin``/``fmax`` where the arguments are equal, ``hypot`` at
  the origin, ``sqrt``/real powers at 0, ``asin``/``acos`` at +-1, ``acosh`` at 1; the last
  have unbounded derivatives there, which the derivative's interval rule reports as inf);
* ``jump``: discontinuous somewhere (integer-valued ops, comparisons, logic, ``if_else_zero``
  in its condition, ``atan2`` on its branch cut ``y = 0, x <= 0``).

:mod:`symbarrier.graph.continuity` holds, per non-``c1`` rule, the test that decides on a box
whether a jump (or a kink) may lie in it.
An op that is not in this table, or a left-over ``OP_CALL``, raises
:class:`~symbarrier.errors.UnsupportedOperatorError` naming the op.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..errors import UnsupportedOperatorError


@dataclass(frozen=True)
class OpInfo:
    """One row of the op table.

    ``smt`` is a template: ``{0}``, ``{1}`` are the printed arguments.
    """

    code: int
    name: str
    arity: int
    rule: str
    smt: str | None
    monotone: str = "none"
    smooth: str = "c1"

    @property
    def continuous(self) -> bool:
        """Continuous wherever defined (``c1`` or ``c0``)."""
        return self.smooth != "jump"

    @property
    def c1(self) -> bool:
        """Continuously differentiable wherever defined."""
        return self.smooth == "c1"


def _row(op: str, arity: int, rule: str, smt: str | None, mono: str = "none",
         smooth: str = "c1") -> OpInfo:
    return OpInfo(getattr(ca, "OP_" + op), op.lower(), arity, rule, smt, mono, smooth)


_ROWS = [
    _row("ADD", 2, "add", "(+ {0} {1})", "inc"),
    _row("SUB", 2, "sub", "(- {0} {1})"),
    _row("MUL", 2, "mul", "(* {0} {1})"),
    _row("DIV", 2, "div", "(/ {0} {1})"),
    _row("NEG", 1, "neg", "(- {0})", "dec"),
    _row("EXP", 1, "exp", "(exp {0})", "inc"),
    _row("LOG", 1, "log", "(log {0})", "inc"),
    _row("POW", 2, "pow", "(pow {0} {1})", "none", "c0"),
    _row("CONSTPOW", 2, "constpow", "(pow {0} {1})", "none", "c0"),
    _row("SQRT", 1, "sqrt", "(sqrt {0})", "inc", "c0"),
    _row("SQ", 1, "sq", "(* {0} {0})"),
    _row("TWICE", 1, "twice", "(* 2 {0})", "inc"),
    _row("SIN", 1, "sin", "(sin {0})"),
    _row("COS", 1, "cos", "(cos {0})"),
    _row("TAN", 1, "tan", "(tan {0})"),
    _row("ASIN", 1, "asin", "(asin {0})", "inc", "c0"),
    _row("ACOS", 1, "acos", "(acos {0})", "dec", "c0"),
    _row("ATAN", 1, "atan", "(atan {0})", "inc"),
    _row("LT", 2, "lt", "(ite (< {0} {1}) 1 0)", "none", "jump"),
    _row("LE", 2, "le", "(ite (<= {0} {1}) 1 0)", "none", "jump"),
    _row("EQ", 2, "eq", "(ite (= {0} {1}) 1 0)", "none", "jump"),
    _row("NE", 2, "ne", "(ite (= {0} {1}) 0 1)", "none", "jump"),
    _row("NOT", 1, "not_", "(ite (= {0} 0) 1 0)", "none", "jump"),
    _row("AND", 2, "and_", "(ite (and (not (= {0} 0)) (not (= {1} 0))) 1 0)", "none", "jump"),
    _row("OR", 2, "or_", "(ite (or (not (= {0} 0)) (not (= {1} 0))) 1 0)", "none", "jump"),
    _row("FLOOR", 1, "floor", None, "inc", "jump"),
    _row("CEIL", 1, "ceil", None, "inc", "jump"),
    _row("FABS", 1, "fabs", "(abs {0})", "none", "c0"),
    _row("SIGN", 1, "sign", "(ite (> {0} 0) 1 (ite (< {0} 0) (- 1) 0))", "inc", "jump"),
    _row("IF_ELSE_ZERO", 2, "if_else_zero", "(ite (= {0} 0) 0 {1})", "none", "jump"),
    _row("ERF", 1, "erf", None, "inc"),
    _row("FMIN", 2, "fmin", "(min {0} {1})", "inc", "c0"),
    _row("FMAX", 2, "fmax", "(max {0} {1})", "inc", "c0"),
    _row("INV", 1, "inv", "(/ 1 {0})"),
    _row("SINH", 1, "sinh", "(sinh {0})", "inc"),
    _row("COSH", 1, "cosh", "(cosh {0})"),
    _row("TANH", 1, "tanh", "(tanh {0})", "inc"),
    _row("ASINH", 1, "asinh", None, "inc"),
    _row("ACOSH", 1, "acosh", None, "inc", "c0"),
    _row("ATANH", 1, "atanh", None, "inc"),
    _row("ATAN2", 2, "atan2", "(atan2 {0} {1})", "none", "jump"),
    _row("LOG1P", 1, "log1p", "(log (+ 1 {0}))", "inc"),
    _row("EXPM1", 1, "expm1", "(- (exp {0}) 1)", "inc"),
    _row("HYPOT", 2, "hypot", "(sqrt (+ (* {0} {0}) (* {1} {1})))", "none", "c0"),
]

#: op code -> OpInfo, for the elementwise ops
OPS: dict[int, OpInfo] = {row.code: row for row in _ROWS}
#: structural instructions handled by the instruction reader itself
STRUCTURAL = {ca.OP_INPUT: "input", ca.OP_OUTPUT: "output", ca.OP_CONST: "const",
              ca.OP_ASSIGN: "assign", ca.OP_PARAMETER: "parameter"}
#: op code -> CasADi name, for messages
OP_NAMES = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}


def op_info(code: int) -> OpInfo:
    """The table row of ``code``; raises :class:`UnsupportedOperatorError` when missing."""
    try:
        return OPS[code]
    except KeyError:
        name = OP_NAMES.get(code, f"#{code}")
        hint = (" (a nested Function call: build the expression with expand=True / SX only)"
                if code == ca.OP_CALL else "")
        raise UnsupportedOperatorError(
            f"CasADi operation {name} has no rule in symbarrier's op table{hint}; supported: "
            + ", ".join(sorted(r.name for r in _ROWS))) from None
