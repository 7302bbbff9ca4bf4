"""Vectorized float64 interval arithmetic with outward rounding, one rule per CasADi op.

An interval is a pair ``(lo, hi)`` of float64 arrays of broadcastable shapes; every rule
takes and returns such pairs and is vectorized over any shape.  Rules are looked up by the
lower-case CasADi op name in :data:`RULES` (arities in :data:`ARITY`).

Soundness argument
------------------
*Containment.*  For every real point of the input box where the op is defined, the exact
real result lies in the output.  Each rule picks the points where the extrema are attained
(endpoints for monotone functions, ``mig``/``mag`` for even ones, the four corners for
``*``, ``/``, ``pow``, the critical points of ``sin``/``cos``/``tan``; see the rule
docstrings) and rounds the computed bounds outward:

* ``+ - * / sqrt`` are correctly rounded by IEEE 754 (error <= 1/2 ulp, also for
  subnormals), so moving one ulp with ``nextafter`` encloses the exact value.
* Transcendental kernels (numpy/libm/SVML, ``scipy.special.erf``) are only faithful to a
  few ulps: the documented worst case of numpy's float64 SIMD kernels is 4 ulps (measured
  on this code base's test machine: <= 1.4 ulps against mpmath over ~10^5 points).  Lower
  bounds are ``y - (|y| * 8 eps + 2**-1000)`` and upper bounds ``y + (...)``: 8 eps is at
  least 8 ulps of ``y``; the absolute ``2**-1000`` covers results in the subnormal range.
  ``sigmoid`` (a composition of ``exp``, ``+``, ``/``) gets ``16 eps``.
* Results are clamped to the true range where it is known (``exp >= 0``, ``tanh``, ``sin``,
  ``cos``, ``erf`` in ``[-1, 1]``, ``atan``/``asin`` in ``[-pi/2, pi/2]`` and ``acos`` in
  ``[0, pi]`` with ``pi`` rounded up, ``cosh >= 1``, even powers ``>= 0`` ...).
* An overflowed endpoint (``+inf`` as a lower bound) becomes ``DBL_MAX`` minus the margin:
  the true value is larger.

*Undefined means whole.*  If any point of the input lies outside the op's domain
(``log``/``sqrt`` of negatives, ``log 0``, ``asin``/``acos`` outside ``[-1, 1]``, division
by an interval containing 0, a ``tan`` pole, real power of a negative base, ``atanh`` /
``acosh`` / ``log1p`` out of domain, ``sin``/``cos``/``tan`` of an infinite endpoint), the
result is ``(-inf, +inf)``: CasADi yields NaN/inf there and no condition may be proved.

*NaN never escapes.*  A NaN endpoint produced inside a rule (``inf - inf``, ``0 * inf``,
``inf / inf``) turns the whole result into ``(-inf, +inf)``; NaN inputs are read as
``-inf``/``+inf``.  A whole input gives a whole output for all numeric rules (it may stand
for NaN, and ``tanh(NaN)`` is NaN); the 0/1 rules give ``[0, 1]``.  No interval is empty.
"""

from __future__ import annotations

from collections.abc import Callable

from ._base import Interval
from .arith import (
                    add,
                    ceil,
                    const,
                    constpow,
                    copysign,
                    div,
                    fabs,
                    floor,
                    fmax,
                    fmin,
                    hull,
                    hypot,
                    inv,
                    mul,
                    neg,
                    pow,
                    pow_int,
                    sign,
                    sq,
                    sqrt,
                    sub,
                    twice,
)
from .elementary import acosh, asinh, atanh, cosh, erf, exp, expm1, log, log1p, sigmoid, sinh, tanh
from .logic import and_, eq, if_else_zero, le, lt, ne, not_, or_
from .trig import acos, asin, atan, atan2, cos, sin, tan

_BINARY = (add, sub, mul, div, pow, constpow, atan2, fmin, fmax, hypot, copysign,
           lt, le, eq, ne, and_, or_, if_else_zero)
_UNARY = (neg, sq, twice, inv, sqrt, exp, log, sin, cos, tan, asin, acos, atan, sinh, cosh,
          tanh, asinh, acosh, atanh, fabs, sign, erf, log1p, expm1, not_, floor, ceil, sigmoid)

#: rule name (lower-case CasADi op name; ``and_``/``or_``/``not_`` for the keywords) -> rule
RULES: dict[str, Callable[..., Interval]] = {f.__name__: f for f in _UNARY + _BINARY}
#: rule name -> number of interval arguments
ARITY: dict[str, int] = {**{f.__name__: 1 for f in _UNARY}, **{f.__name__: 2 for f in _BINARY}}
#: the rule names by arity (the rigorous backend implements exactly these)
UNARY_NAMES = tuple(f.__name__ for f in _UNARY)
BINARY_NAMES = tuple(f.__name__ for f in _BINARY)

__all__ = ["ARITY", "Interval", "RULES", "const", "hull", "pow_int",
           *sorted(RULES)]
