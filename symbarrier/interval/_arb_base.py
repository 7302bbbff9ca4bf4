"""Ball/interval conversion for the rigorous ``arb`` backend (see :mod:`.rigorous`).

Rules work on exact endpoints: ``ends(x)`` gives the exact lower/upper bounds of a ball
(``arb.lower()``/``arb.upper()``, rounded outward to ``ctx.prec`` bits), a rule computes
new bounds with arb (each bound taken as ``.lower()``/``.upper()`` of an arb result, so
it is rigorous whatever the rounding), and :func:`pack` turns them back into a ball.

An arb radius has a 30-bit mantissa, so a ball can rarely be exactly ``[L, U]``: ``pack``
inflates it by about ``2**-28 (U - L)`` on ONE side and keeps the other endpoint exact:
the side whose inflation would come closer to crossing a domain edge (``-1, 0, 1``), so
that e.g. ``sqrt`` of an exact ``[0, b]`` or ``asin`` of ``[a, 1]`` stays defined.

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

#: what the rules accept: a ball, or a double/int read as an exact point
BallLike = arb | float

_DBL_MAX = sys.float_info.max
MAX = arb(_DBL_MAX)
ZERO = arb(0)
ONE = arb(1)
#: working-precision cap of :func:`pack` (exact sums of any two doubles need < 2100 bits)
MAX_PACK_BITS = 1 << 16
#: the whole line (contains everything; also the result for undefined points)
WHOLE = arb(0, math.inf)


def is_whole(x: arb) -> bool:
    """True for a non-finite ball or one reaching beyond the double range."""
    return (not x.is_finite()) or x.lower() < -MAX or x.upper() > MAX


def as_arb(x: BallLike) -> arb:
    """``x`` itself if it is an arb, else :func:`const` of it."""
    return x if isinstance(x, arb) else const(x)


def ends(x: BallLike) -> tuple[arb, arb] | None:
    """Exact ``(lower, upper)`` of ``x`` as arbs, or ``None`` when ``x`` is whole."""
    if not isinstance(x, arb):
        x = const(x)
    if not x.is_finite():
        return None
    lo, hi = x.lower(), x.upper()                   # each computed once (see is_whole)
    if lo < -MAX or hi > MAX:
        return None
    return lo, hi


def _room(v: arb, below: bool) -> float:
    """Distance from ``v`` to the nearest domain edge (-1, 0, 1) at or below/above it."""
    f = float(v)
    return _room_below(f) if below else _room_above(f)


def _room_below(f: float) -> float:
    """``f - max{e in (-1, 0, 1) : e <= f}`` (inf if none): the same as :func:`_room`."""
    if f >= 1.0:
        return f - 1.0
    if f >= 0.0:
        return f
    return f + 1.0 if f >= -1.0 else math.inf


def _room_above(f: float) -> float:
    """``min{e in (-1, 0, 1) : e >= f} - f`` (inf if none)."""
    if f <= -1.0:
        return -1.0 - f
    if f <= 0.0:
        return -f
    return 1.0 - f if f <= 1.0 else math.inf


def _span(*xs: arb) -> int:
    """Bits needed to hold the exact sum of the exact arbs ``xs``."""
    tops, lows = [], []
    for x in xs:
        man, exp = x.man_exp()
        if man != 0:
            lows.append(int(exp))
            tops.append(int(exp) + int(man).bit_length())
    return max(tops) - min(lows) + 2 if tops else 2


def _span2(x: arb, y: arb) -> int:
    """:func:`_span` of two exact arbs, without the lists (``pack``'s hot path)."""
    mx, ex = x.man_exp()
    my, ey = y.man_exp()
    if mx == 0:
        return int(my).bit_length() + 2 if my != 0 else 2
    if my == 0:
        return int(mx).bit_length() + 2
    ex, ey = int(ex), int(ey)
    return max(ex + int(mx).bit_length(), ey + int(my).bit_length()) - min(ex, ey) + 2


#: extra bits of :func:`_exact_sum`'s first try (an exact sum of an exact 128-bit endpoint
#: and ``pack``'s radius rarely needs more than a few bits beyond ``ctx.prec``)
_TRY_BITS = 64


def _exact_sum(end: arb, r: arb, negate: bool) -> arb | None:
    """``end + r`` (``-(end + r)`` if ``negate``) at ``ctx.prec + _TRY_BITS`` bits if that
    is exact, else ``None``.

    ``end`` is exact, so arb's sum has radius ``rad(r)`` plus a rounding term that is
    positive exactly when the midpoint sum was rounded (radii round upward), and likewise
    for the negation (python-flint rounds ``-x`` to ``ctx.prec``): an unchanged radius
    proves the midpoint exact, i.e. the same ball as :func:`pack`'s sum at the precision
    :func:`_span` asks for.
    """
    old = ctx.prec
    ctx.prec = old + _TRY_BITS
    try:
        s = -(end + r) if negate else end + r
    finally:
        ctx.prec = old
    return s if s.rad() == r.rad() else None


def pack(lo: arb, hi: arb) -> arb:
    """A ball containing ``[lo, hi]`` (exact arbs, ``lo <= hi``); whole if not finite.

    ``arb(0, w).nonnegative_part()`` is ``[R +/- R]`` with ``2R >= w = hi - lo``; adding it
    to ``lo`` (or subtracting it from ``hi``) at a precision holding the exact sum keeps
    that endpoint exact.  If that needs more than :data:`MAX_PACK_BITS` bits (endpoints of
    astronomically different magnitudes), a nonnegative ``[lo, hi]`` becomes ``[0, hi']``
    (and a nonpositive one ``[lo', 0]``), which keeps the sign; otherwise the sum is rounded
    at ``ctx.prec`` (the rounding error goes into the radius).  The sum is first tried at
    ``ctx.prec + 64`` bits (:func:`_exact_sum`), which is the same ball whenever it is exact.
    """
    if not (lo.is_finite() and hi.is_finite()):
        return WHOLE
    return pack_exact(lo.lower(), hi.upper())       # no-ops for exact bounds


def pack_exact(lo: arb, hi: arb) -> arb:
    """:func:`pack` of bounds known to be finite exact arbs (e.g. ``.lower()``/``.upper()``
    results, or min/max of them): the same ball, without normalising them again."""
    if lo < -MAX or hi > MAX:
        return WHOLE
    if lo == hi:
        return lo
    r = arb(0, (hi - lo).upper()).nonnegative_part()
    keep_lo = _room_below(float(lo)) <= _room_above(float(hi))
    end = lo if keep_lo else -hi
    s = _exact_sum(end, r, not keep_lo)
    if s is not None:
        return s
    bits = _span2(end, r.mid())
    if bits > MAX_PACK_BITS:
        if lo >= 0:
            return arb(0, hi).nonnegative_part()
        if hi <= 0:
            return -arb(0, -lo).nonnegative_part()
        bits = ctx.prec
    with ctx.workprec(max(bits, ctx.prec)):
        return end + r if keep_lo else -(end + r)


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


def const(value: float) -> arb:
    """A double (or int) as an exact point ball; inf/NaN give the whole line."""
    f = float(value)
    return arb(f) if math.isfinite(f) else WHOLE


def to_arb(lo: float, hi: float) -> arb:
    """A ball containing the double interval ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : float
        Endpoints, ``lo <= hi``.

    Returns
    -------
    arb
        ``lo`` exactly when ``lo == hi``; otherwise a ball with one endpoint exact and the
        other at most ``~2**-28 (hi - lo)`` outside (see :func:`pack`).  An infinite
        endpoint gives :data:`WHOLE` (arb balls cannot be half-infinite).
    """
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


def from_arb(x: BallLike) -> tuple[float, float]:
    """Double bounds of a ball, rounded outward.

    Parameters
    ----------
    x : arb
        A ball (a float is read as an exact point).

    Returns
    -------
    (lo, hi) : tuple of float
        ``lo <= x.lower()`` and ``hi >= x.upper()`` as doubles (``-inf``/``+inf`` beyond
        the double range); ``(-inf, inf)`` for a non-finite ball.
    """
    if not isinstance(x, arb):
        x = const(x)
    if not x.is_finite():
        return -math.inf, math.inf
    return _to_double(x.lower(), True), _to_double(x.upper(), False)
