"""SMT-LIB dialects: which words an op prints as, derived from the one op table.

The words of the dReal dialect are those of :data:`symbarrier.graph.ops.OPS`'s ``smt``
templates; nothing here lists them again:

* :data:`CORE_WORDS` are plain SMT-LIB (arithmetic, relations, ``ite`` and the logic);
* a dialect's *function words* are the other head words of its templates
  (:func:`template_words`); for dReal (:data:`DREAL`) that is every word of the op table;
* :data:`WORD_OPS` inverts the table for the reader: a function word maps to the op whose
  template is that word applied to its arguments in order (``(exp {0})`` -> ``OP_EXP``,
  ``(pow {0} {1})`` -> ``OP_POW``); :data:`READ_WORDS`, what the reader accepts, adds
  dReal's extras: the aliases :data:`DREAL_ALIASES` (``arcsin`` ... ``^``) and n-ary
  ``min``/``max``.

cvc5 (:data:`CVC5`) differs from dReal in a few rows: its logic ``QF_NRAT`` (nonlinear real
arithmetic with transcendentals) when a transcendental word is used, else ``QF_NRA``; ``asin
acos atan`` become ``arcsin arccos arctan``; ``tanh(z)`` becomes ``(1 - exp(-2z)) / (1 +
exp(-2z))``, ``sinh``/``cosh`` their ``exp`` forms, ``min``/``max`` an ``ite``, integer powers
products; ``log``, ``atan2`` and non-integer powers have no cvc5 form and raise
:class:`~symbarrier.errors.UnsupportedOperatorError` naming the op.
"""

from __future__ import annotations

import re

import casadi as ca

from ..errors import UnsupportedOperatorError
from ..graph.instructions import Node, SSAGraph
from ..graph.ops import OP_NAMES, OPS, op_info

#: arithmetic words (n-ary, folded left; unary ``-`` negates)
ARITH = ("+", "-", "*", "/")
#: relation words (chainable)
RELATIONS = ("<=", "<", ">=", ">", "=")
#: core SMT-LIB words a printer may use besides the dialect's function words
CORE_WORDS = (*ARITH, "ite", "and", "or", "not", "=", "<", "<=", ">", ">=")
#: dReal's alternative spellings, read (never printed): word -> the word it stands for
DREAL_ALIASES = {"arcsin": "asin", "arccos": "acos", "arctan": "atan", "arctan2": "atan2",
                 "^": "pow"}
#: function words that take one or more arguments (folded left) when read
NARY = frozenset({"min", "max"})
_HEAD = re.compile(r"\(([^\s()]+)")


def template_words(template: str) -> list[str]:
    """Head words of an SMT template, in order of first use: ``"(- (exp {0}) 1)"`` ->
    ``["-", "exp"]``."""
    return list(dict.fromkeys(_HEAD.findall(template)))


def function_words(templates) -> tuple[str, ...]:
    """The non-core head words of ``templates``, in order of first use."""
    words = (w for t in templates for w in template_words(t) if w not in CORE_WORDS)
    return tuple(dict.fromkeys(words))


def _direct_word(template: str, arity: int) -> str | None:
    """``w`` when ``template`` is ``(w {0} ... {arity-1})``, else ``None``."""
    args = " ".join("{%d}" % k for k in range(arity))
    m = re.fullmatch(r"\(([^\s(){}]+) " + re.escape(args) + r"\)", template)
    return m.group(1) if m else None


def _word_ops() -> dict[str, tuple[int, int]]:
    """Function word -> ``(op code, arity)``: the op table inverted, first row wins (``pow``
    is ``OP_POW``; CasADi itself makes a constant exponent ``OP_CONSTPOW``)."""
    out: dict[str, tuple[int, int]] = {}
    for row in OPS.values():
        word = _direct_word(row.smt, row.arity) if row.smt else None
        if word is not None and word not in CORE_WORDS and word not in out:
            out[word] = (row.code, row.arity)
    return out


#: every function word the dReal dialect prints, from the op table (in table order)
DREAL_FUNCTIONS: tuple[str, ...] = function_words(r.smt for r in OPS.values() if r.smt)
#: function word -> (op code, arity) of the op it reads back as
WORD_OPS: dict[str, tuple[int, int]] = _word_ops()
#: every function word the reader accepts -> (the word it stands for, arity; None: n-ary)
READ_WORDS: dict[str, tuple[str, int | None]] = {
    **{w: (w, None if w in NARY else arity) for w, (_, arity) in WORD_OPS.items()},
    **{a: (w, None if w in NARY else WORD_OPS[w][1]) for a, w in DREAL_ALIASES.items()
       if w in WORD_OPS}}


class Dialect:
    """Which SMT-LIB words an op prints as.  The base is dReal's: the op table's templates;
    ``functions`` are the function words the dialect may print."""

    name = "dreal"
    logic = "QF_NRA"
    functions: tuple[str, ...] = DREAL_FUNCTIONS

    def template(self, node: Node, graph: SSAGraph) -> str:
        """Template of op ``node`` with ``{0}``, ``{1}`` for its printed arguments."""
        info = op_info(node.code)
        if info.smt is None:
            raise UnsupportedOperatorError(
                f"CasADi operation {OP_NAMES.get(node.code, node.code)} ({info.name}) has no "
                f"{self.name} function, so this query cannot be exported; dReal knows "
                + ", ".join(DREAL_FUNCTIONS))
        return info.smt

    def logic_for(self, words: set[str]) -> str:
        """The ``set-logic`` of a file that uses ``words``."""
        return self.logic


DREAL = Dialect()

# -- cvc5 ---------------------------------------------------------------------------------
#: cvc5's templates where they differ from the op table's
CVC5_TEMPLATES = {
    ca.OP_ASIN: "(arcsin {0})",
    ca.OP_ACOS: "(arccos {0})",
    ca.OP_ATAN: "(arctan {0})",
    ca.OP_FMIN: "(ite (<= {0} {1}) {0} {1})",
    ca.OP_FMAX: "(ite (>= {0} {1}) {0} {1})",
    ca.OP_SINH: "(/ (- (exp {0}) (exp (- {0}))) 2)",
    ca.OP_COSH: "(/ (+ (exp {0}) (exp (- {0}))) 2)",
    ca.OP_TANH: "(/ (- 1 (exp (* (- 2) {0}))) (+ 1 (exp (* (- 2) {0}))))",
}
#: ops with no form in cvc5's logic -> what to call them in the error
CVC5_UNSUPPORTED = {ca.OP_LOG: "log", ca.OP_ATAN2: "atan2",
                    ca.OP_POW: "pow with a variable exponent", ca.OP_LOG1P: "log1p (needs log)"}
#: cvc5's templates of ``x^k`` (``OP_CONSTPOW``): ``(sqrt {0})`` and products
_CONSTPOW_WORDS = ("(sqrt {0})", "(* {0} {0})", "(/ 1 {0})")
#: every function word the cvc5 dialect prints: the op table with cvc5's rows
CVC5_FUNCTIONS: tuple[str, ...] = function_words(
    [CVC5_TEMPLATES.get(r.code, r.smt) for r in OPS.values()
     if r.smt and r.code not in CVC5_UNSUPPORTED and r.code != ca.OP_CONSTPOW]
    + list(_CONSTPOW_WORDS))
#: cvc5 words that need the transcendental logic (all but ``abs``, which is plain arithmetic)
TRANSCENDENTAL = frozenset(CVC5_FUNCTIONS) - {"abs"}


class Cvc5Dialect(Dialect):
    """cvc5's transcendental arithmetic vocabulary (see the module docstring)."""

    name = "cvc5"
    logic = "QF_NRAT"
    functions = CVC5_FUNCTIONS

    def template(self, node: Node, graph: SSAGraph) -> str:
        code = node.code
        if code in CVC5_UNSUPPORTED:
            raise UnsupportedOperatorError(
                f"CasADi operation {OP_NAMES.get(code, code)} ({CVC5_UNSUPPORTED[code]}) has "
                "no form in cvc5's transcendental logic; use the interval or dreal verifier")
        if code in CVC5_TEMPLATES:
            return CVC5_TEMPLATES[code]
        if code == ca.OP_CONSTPOW:
            return self._constpow(node, graph)
        return super().template(node, graph)

    @staticmethod
    def _constpow(node: Node, graph: SSAGraph) -> str:
        """``x^k``: ``(sqrt x)`` for ``k = 0.5``, products for integers ``|k| <= 64``."""
        e = graph.nodes[node.args[1]]
        k = e.payload if e.kind == "const" else None
        if k == 0.5:
            return "(sqrt {0})"
        if k is None or k != int(k) or abs(k) > 64:
            raise UnsupportedOperatorError(
                f"CasADi operation OP_CONSTPOW with exponent {k!r} has no form in cvc5's "
                "logic (only integer powers up to 64 and 0.5)")
        k = int(k)
        if k == 0:
            return "1"
        prod = "{0}" if abs(k) == 1 else "(* " + " ".join(["{0}"] * abs(k)) + ")"
        return prod if k > 0 else f"(/ 1 {prod})"

    def logic_for(self, words: set[str]) -> str:
        return "QF_NRAT" if words & TRANSCENDENTAL else "QF_NRA"


CVC5 = Cvc5Dialect()
#: every dialect by its ``--dialect`` name
DIALECTS = {d.name: d for d in (DREAL, CVC5)}
