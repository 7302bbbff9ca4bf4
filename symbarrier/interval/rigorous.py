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

from . import _arb_arith, _arb_func
from ._arb_arith import hull, pow_int
from ._arb_base import DEFAULT_PREC, WHOLE, as_arb, const, from_arb, is_whole, pack, to_arb
from .core import BINARY_NAMES, UNARY_NAMES


def _rule(name: str) -> Callable[..., arb]:
    """The arb rule of that name (every name of the float core must have one)."""
    return getattr(_arb_arith, name, None) or getattr(_arb_func, name)


#: rule name -> rule on arb balls (the same keys as ``symbarrier.interval.RULES``)
RULES: dict[str, Callable[..., arb]] = {n: _rule(n) for n in UNARY_NAMES + BINARY_NAMES}
#: rule name -> number of arguments
ARITY: dict[str, int] = {**{n: 1 for n in UNARY_NAMES}, **{n: 2 for n in BINARY_NAMES}}


def __getattr__(name: str):
    """``rigorous.tanh`` etc.: the rules as module attributes."""
    try:
        return RULES[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


__all__ = ["ARITY", "DEFAULT_PREC", "RULES", "WHOLE", "as_arb", "const", "from_arb", "hull",
           "is_whole", "pack", "pow_int", "to_arb", *sorted(RULES)]
