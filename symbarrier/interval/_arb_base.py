"""Ball/interval conversion for the rigorous ``arb`` backend (see :mod:`.rigorous`).

Rules work on exact endpoints: ``ends(x)`` gives the exact lower/upper bounds of a ball
(``arb.lower()``/``arb.upper()``, rounded outward to ``ctx.prec`` bits), a rule computes
new bounds with arb (each bound taken as ``.lower()``/``.upper()`` of an arb result, so
it is rigorous whatever the rounding), and :func:`pack` turns them back into a ball.

An arb radius has a 30-bit mantissa, so a ball can rarely be exactly ``[L, U]``: ``pack``
inflates it by about ``2**-28 (U - L)`` on ONE side and keeps the other endpoint exact,
choosing the endpoint nearer to a domain edge (``-1, 0, 1``) so that e.g. ``sqrt`` of an
exact ``[0, b]`` or ``asin`` of ``[a, 1]`` stays defined.

A non-finite ball (``[+/- inf]`` or NaN) is "the whole line", which may stand for an
undefined value; bounds beyond the double range are treated the same way (CasADi's double
evaluation would overflow to inf there).
"""

from __future__ import annotations

import math
import sys

from flint import arb, ctx

DEFAULT_PREC = 128
if ctx.prec < DEFAULT_PREC:
    ctx.prec = DEFAULT_PREC

_DBL_MAX = sys.float_info.max
MAX = arb(_DBL_MAX)
ZERO = arb(0)
ONE = arb(1)
#: the whole line (contains everything; also the result for undefined points)
WHOLE = arb(0, math.inf)


def is_whole(x: arb) -> bool:
    """True for a non-finite ball or one reaching beyond the double range."""
    return (not x.is_finite()) or x.lower() < -MAX or x.upper() > MAX


def as_arb(x) -> arb:
    """``x`` itself if it is an arb, else :func:`const` of it."""
    return x if isinstance(x, arb) else const(x)


def ends(x):
    """Exact ``(lower, upper)`` of ``x`` as arbs, or ``None`` when ``x`` is whole."""
    x = as_arb(x)
    if is_whole(x):
        return None
    return x.lower(), x.upper()


def _edge_distance(v: arb) -> float:
    f = float(v)
    return min(abs(f), abs(f - 1.0), abs(f + 1.0))


def pack(lo: arb, hi: arb) -> arb:
    """A ball containing ``[lo, hi]`` (exact arbs, ``lo <= hi``); whole if not finite.

    ``arb(0, w).nonnegative_part()`` is ``[R +/- R]`` with ``2R >= w = hi - lo``; adding it
    to ``lo`` (or subtracting from ``hi``) at a working precision wide enough for the sum
    to be exact keeps that endpoint exact.  Any rounding goes into the radius (sound).
    """
    if not (lo.is_finite() and hi.is_finite()) or lo < -MAX or hi > MAX:
        return WHOLE
    if lo == hi:
        return lo
    r = arb(0, (hi - lo).upper()).nonnegative_part()
    with ctx.workprec(2 * ctx.prec + 64):
        return lo + r if _edge_distance(lo) <= _edge_distance(hi) else hi - r


def amin(*xs: arb) -> arb:
    """Minimum of exact arbs."""
    m = xs[0]
    for x in xs[1:]:
        m = m.min(x)
    return m


def amax(*xs: arb) -> arb:
    """Maximum of exact arbs."""
    m = xs[0]
    for x in xs[1:]:
        m = m.max(x)
    return m


def const(value) -> arb:
    """A double (or int) as an exact point ball; inf/NaN give the whole line."""
    f = float(value)
    return arb(f) if math.isfinite(f) else WHOLE


def to_arb(lo: float, hi: float) -> arb:
    """A ball containing ``[lo, hi]`` (two doubles); an infinite endpoint gives the whole line."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return WHOLE
    if lo > hi:
        raise ValueError(f"empty interval [{lo}, {hi}]")
    return pack(arb(lo), arb(hi))


def _to_double(v: arb, down: bool) -> float:
    """``v`` (exact) rounded to a double towards -inf (``down``) or +inf."""
    f = float(v)
    if math.isinf(f) or math.isnan(f):
        if v > MAX:
            return _DBL_MAX if down else math.inf
        if v < -MAX:
            return -math.inf if down else -_DBL_MAX
        return -math.inf if down else math.inf
    if down and arb(f) > v:
        f = math.nextafter(f, -math.inf)
    elif not down and arb(f) < v:
        f = math.nextafter(f, math.inf)
    return f


def from_arb(x: arb) -> tuple[float, float]:
    """Outward-rounded double bounds ``(lo, hi)`` of a ball; whole -> ``(-inf, inf)``."""
    if not isinstance(x, arb):
        x = const(x)
    if not x.is_finite():
        return -math.inf, math.inf
    return _to_double(x.lower(), True), _to_double(x.upper(), False)
