"""Where a jump or a kink may lie: per-op tests on interval arguments, vectorized over boxes.

The mean-value form ``g(c) + J(X) (X - c)`` is only valid on a box where ``g`` is continuous
(and locally Lipschitz): CasADi differentiates ``floor``, ``sign``, comparisons, logic ops and
``if_else`` conditions as 0, and ``atan2``'s derivative does not see its 2 pi jump.  For
every rule whose op is discontinuous (``smooth = "jump"`` in :mod:`symbarrier.graph.ops`)
:data:`JUMP_TESTS` gives a test ``(args, result) -> may_jump`` on the interval arguments and
result of one node over many boxes (arrays of any shape); True means "a discontinuity of
this op may lie in the box" and is the safe answer (NaN bounds give True):

* integer-valued ops (``floor``, ``ceil``, ``sign``, comparisons, ``not/and/or``): a jump may
  lie in the box unless the result interval is one point (the op is then constant there);
* ``if_else_zero(c, x)``: unless the condition is decided (``0`` outside ``c``, or
  ``c = [0, 0]``);
* ``atan2(y, x)``: the branch cut ``{y = 0, x <= 0}`` (with the origin) may meet the box
  when ``y.lo <= 0 <= y.hi`` and ``x.lo <= 0``.

:data:`KINK_TESTS` does the same for "may fail to be C^1 in the box", for every rule that is
not ``c1`` (the jump tests, plus ``fabs`` at 0, ``fmin``/``fmax`` where the arguments may be
equal, ``hypot`` at the origin, ``sqrt`` and real powers at a base 0, ``asin``/``acos`` at
+-1, ``acosh`` at 1); the generator check of :mod:`symbarrier.template.basis` uses it.

Continuous ops that are not C^1 (``fabs``, ``fmin``, ``fmax``, ``hypot``, relu = ``fmax(z,
0)``) do not switch the mean-value form off: they are locally Lipschitz, and CasADi's
derivative formulas (``sign(x)`` for ``fabs``, comparisons for ``fmin``/``fmax``) evaluated
in interval arithmetic give ``[0, 1]`` / ``[-1, 1]`` weights on a box where the branch is
undecided, i.e. an enclosure of the convex hull of the one-sided derivatives, which contains
Clarke's generalized gradient.  Lebourg's mean value theorem ``g(x) - g(c) in <dg(xi),
x - c>`` for some ``xi`` on the segment then makes the form valid.  Points where a
derivative is unbounded (``sqrt`` at 0) give an infinite ``J`` and hence a useless, but
sound, bound.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .ops import _ROWS

Pair = tuple[np.ndarray, np.ndarray]


def _result_not_point(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """An integer-valued op is constant on the box iff its result interval is one point."""
    return ~(res[0] == res[1])


def _condition_undecided(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """``if_else_zero(c, x)`` switches inside the box unless ``c`` is decided."""
    lo, hi = args[0]
    return ~((lo > 0) | (hi < 0) | ((lo == 0) & (hi == 0)))


def _atan2_cut(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """``atan2(y, x)`` jumps on ``{y = 0, x <= 0}``: may meet the box unless ``0`` is outside
    ``y`` or ``x > 0`` on the box."""
    (ylo, yhi), (xlo, _) = args
    return ~((ylo > 0) | (yhi < 0) | (xlo > 0))


def _contains_zero(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    lo, hi = args[0]
    return ~((lo > 0) | (hi < 0))


def _may_be_equal(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """``fmin``/``fmax`` have a kink where ``a = b``."""
    (alo, ahi), (blo, bhi) = args
    return ~((ahi < blo) | (bhi < alo))


def _both_zero(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    return _contains_zero(args[:1], res) & _contains_zero(args[1:], res)


def _base_zero(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """``x^y`` is C^1 at a base 0 only for a point integer exponent."""
    (blo, bhi), (elo, ehi) = args
    point_int = (elo == ehi) & (np.floor(elo) == elo)
    return ~((blo > 0) | (bhi < 0) | point_int)


def _sqrt_zero(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    return ~(args[0][0] > 0)


def _unit_edge(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    """``asin``/``acos`` have unbounded derivatives at +-1."""
    lo, hi = args[0]
    return ~((lo > -1) & (hi < 1))


def _acosh_edge(args: tuple[Pair, ...], res: Pair) -> np.ndarray:
    return ~(args[0][0] > 1)


Test = Callable[[tuple[Pair, ...], Pair], np.ndarray]

#: rule -> "a discontinuity may lie in the box" (every ``jump`` rule of the op table)
JUMP_TESTS: dict[str, Test] = {
    **{r: _result_not_point for r in ("floor", "ceil", "sign", "lt", "le", "eq", "ne",
                                      "not_", "and_", "or_")},
    "if_else_zero": _condition_undecided,
    "atan2": _atan2_cut,
}

#: rule -> "the op may fail to be C^1 in the box" (every non-``c1`` rule of the op table)
KINK_TESTS: dict[str, Test] = {
    **JUMP_TESTS,
    "fabs": _contains_zero,
    "fmin": _may_be_equal,
    "fmax": _may_be_equal,
    "hypot": _both_zero,
    "pow": _base_zero,
    "constpow": _base_zero,
    "sqrt": _sqrt_zero,
    "asin": _unit_edge,
    "acos": _unit_edge,
    "acosh": _acosh_edge,
}

#: the rules whose op is discontinuous / not C^1, read from the op table
JUMP_RULES = frozenset(r.rule for r in _ROWS if not r.continuous)
KINK_RULES = frozenset(r.rule for r in _ROWS if not r.c1)
