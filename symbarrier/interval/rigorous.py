"""Rigorous scalar interval rules on python-flint ``arb`` balls (re-proving saved proofs).

The same rules and names as :mod:`symbarrier.interval.core` (:data:`RULES`, :data:`ARITY`),
but each takes and returns one ``arb`` ball, so the result does not depend on the float
rounding of numpy/libm: every bound is an arb enclosure evaluated at exact endpoints, with
the working precision ``flint.ctx.prec`` raised to :data:`DEFAULT_PREC` = 128 bits on import
(if it was lower).  All functions python-flint 0.9 needs are native ``arb`` methods
(``tanh``, ``atan2``, ``erf``, ``log1p``, ``expm1`` ...), so no mpmath fallback is used;
``sigmoid`` and ``hypot`` are composed from them.

Semantics: real-number values, like the float core.  Undefined parts of the input
(domain violations, poles, division by a ball containing 0) give :data:`WHOLE`
(``[+/- inf]``), and any non-finite input ball, or one whose bounds leave the double range,
is treated as whole: numeric rules return :data:`WHOLE`, 0/1 rules return ``[0, 1]``.
Booleans are ``0``, ``1`` or ``[0, 1]`` (the latter inflated by ~1e-9 above 1, see
:func:`~._arb_base.pack`).  Use :func:`to_arb` / :func:`from_arb` to convert from/to
``(lo, hi)`` doubles and :func:`const` for constants.
"""

from __future__ import annotations

from collections.abc import Callable

from flint import arb

from ._arb_arith import (
                         add,
                         and_,
                         ceil,
                         constpow,
                         copysign,
                         div,
                         eq,
                         fabs,
                         floor,
                         fmax,
                         fmin,
                         hull,
                         hypot,
                         if_else_zero,
                         inv,
                         le,
                         lt,
                         mul,
                         ne,
                         neg,
                         not_,
                         or_,
                         pow,
                         pow_int,
                         sign,
                         sq,
                         sqrt,
                         sub,
                         twice,
)
from ._arb_base import DEFAULT_PREC, WHOLE, as_arb, const, from_arb, is_whole, pack, to_arb
from ._arb_func import (
                         acos,
                         acosh,
                         asin,
                         asinh,
                         atan,
                         atan2,
                         atanh,
                         cos,
                         cosh,
                         erf,
                         exp,
                         expm1,
                         log,
                         log1p,
                         sigmoid,
                         sin,
                         sinh,
                         tan,
                         tanh,
)

_BINARY = (add, sub, mul, div, pow, constpow, atan2, fmin, fmax, hypot, copysign,
           lt, le, eq, ne, and_, or_, if_else_zero)
_UNARY = (neg, sq, twice, inv, sqrt, exp, log, sin, cos, tan, asin, acos, atan, sinh, cosh,
          tanh, asinh, acosh, atanh, fabs, sign, erf, log1p, expm1, not_, floor, ceil, sigmoid)

#: rule name -> rule on arb balls (same keys as ``symbarrier.interval.RULES``)
RULES: dict[str, Callable[..., arb]] = {f.__name__: f for f in _UNARY + _BINARY}
#: rule name -> number of arguments
ARITY: dict[str, int] = {**{f.__name__: 1 for f in _UNARY}, **{f.__name__: 2 for f in _BINARY}}

__all__ = ["ARITY", "DEFAULT_PREC", "RULES", "WHOLE", "as_arb", "const", "from_arb", "hull",
           "is_whole", "pack", "pow_int", "to_arb", *sorted(RULES)]
