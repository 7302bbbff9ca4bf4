"""Read SMT-LIB2 (the dialects :mod:`symbarrier.export.printer` prints, and plain dReal
benchmark style) back into verifier queries; :mod:`symbarrier.verifiers.smt2_solve` answers
them.

Modules: :mod:`.lexer` (tokens, s-expressions), :mod:`.script` (commands -> terms and
formulas of :mod:`.terms`), :mod:`.lower` (terms -> CasADi SX through the op table),
:mod:`.cases` (the formula -> queries).

Accepted: ``set-logic``, ``set-info``, ``set-option`` (ignored), ``declare-fun``/
``declare-const`` of sort Real, ``define-fun`` without arguments, ``assert``, ``check-sat``,
``exit``, ``get-model`` (ignored), comments; terms ``true false and or not => ite = < <= > >=``,
n-ary ``+ - * /``, ``let`` (parallel, nested, shadowing), numerals and decimals, and the
function words of :data:`~symbarrier.export.dialects.READ_WORDS` (the words of the op table:
``exp log sin cos tan asin acos atan atan2 sinh cosh tanh sqrt pow min max abs``, and dReal's
``arcsin arccos arctan arctan2 ^``).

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
* every other conjunct becomes a :class:`~symbarrier.system.sets.FormulaSet` include
  (boxes are classified by interval evaluation of its atoms);
* with no top-level goal atom, a top-level disjunction is split into one case per
  disjunct (DNF on demand).
"""

from .cases import Problem, deep_recursion, read_smt2
from .lexer import Smt2Error, Sym, parse_sexprs
from .lower import SX_FUNCTIONS, Lower
from .terms import FALSE, TRUE, App, Ite, Num, Term, Var, apply_word, combine, nnf

__all__ = ["FALSE", "SX_FUNCTIONS", "TRUE", "App", "Ite", "Lower", "Num", "Problem",
           "Smt2Error", "Sym", "Term", "Var", "apply_word", "combine", "deep_recursion", "nnf",
           "parse_sexprs", "read_smt2"]
