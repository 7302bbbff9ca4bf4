"""Rigorous arithmetic, power, rounding and logic rules on ``arb`` balls.

Same mathematics as :mod:`.arith` and :mod:`.logic` (see their docstrings), evaluated on
exact endpoints with arb; every bound is the ``lower()``/``upper()`` of an arb result.
"""

from __future__ import annotations

from flint import arb

from ._arb_base import (ONE, WHOLE, ZERO, BallLike, amax, amin, as_arb, ends, pack,
                         pack_exact)


def _mig_mag(lo: arb, hi: arb) -> tuple[arb, arb]:
    mag = abs(lo).max(abs(hi))
    mig = lo if lo > 0 else (-hi if hi < 0 else ZERO)
    return mig, mag


def hull(a: BallLike, b: BallLike) -> arb:
    """``[min(a.lo, b.lo), max(a.hi, b.hi)]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack(ea[0].min(eb[0]), ea[1].max(eb[1]))


def add(a: BallLike, b: BallLike) -> arb:
    """``[a.lo + b.lo, a.hi + b.hi]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack_exact((ea[0] + eb[0]).lower(), (ea[1] + eb[1]).upper())


def sub(a: BallLike, b: BallLike) -> arb:
    """``[a.lo - b.hi, a.hi - b.lo]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack_exact((ea[0] - eb[1]).lower(), (ea[1] - eb[0]).upper())


def _corners(ea, eb, op) -> arb:
    ps = [op(x, y) for x in ea for y in eb]
    if not all(p.is_finite() for p in ps):
        return WHOLE
    return pack(amin(*[p.lower() for p in ps]), amax(*[p.upper() for p in ps]))


def _mul_ref(a: BallLike, b: BallLike) -> arb:
    """Min/max of the four endpoint products (the reference :func:`mul` is tested against)."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return _corners(ea, eb, lambda x, y: x * y)


def _mul_ends(al: arb, ah: arb, bl: arb, bh: arb) -> tuple[arb, arb]:
    """Exact bounds of ``[al, ah] * [bl, bh]`` from the products that can be extreme.

    By signs: the min and max of ``x y`` over the box are attained at corners, and when
    ``a >= 0`` the min is ``al * bl`` if ``bl >= 0`` else ``ah * bl`` (the largest ``x``
    times the most negative ``y``), and so on; only when both straddle 0 are all four
    products needed (min of the cross products, max of the same-sign ones).
    """
    if al >= 0:
        if bl >= 0:
            return (al * bl).lower(), (ah * bh).upper()
        if bh <= 0:
            return (ah * bl).lower(), (al * bh).upper()
        return (ah * bl).lower(), (ah * bh).upper()
    if ah <= 0:
        if bl >= 0:
            return (al * bh).lower(), (ah * bl).upper()
        if bh <= 0:
            return (ah * bh).lower(), (al * bl).upper()
        return (al * bh).lower(), (al * bl).upper()
    if bl >= 0:
        return (al * bh).lower(), (ah * bh).upper()
    if bh <= 0:
        return (ah * bl).lower(), (al * bl).upper()
    lo = (al * bh).lower().min((ah * bl).lower())
    return lo, (al * bl).upper().max((ah * bh).upper())


def mul(a: BallLike, b: BallLike) -> arb:
    """``[a.lo, a.hi] * [b.lo, b.hi]`` by sign cases (two products unless both straddle 0)."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack_exact(*_mul_ends(ea[0], ea[1], eb[0], eb[1]))


def div(a: BallLike, b: BallLike) -> arb:
    """Four endpoint quotients; whole if ``0 in b``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None or (eb[0] <= 0 and eb[1] >= 0):
        return WHOLE
    return _corners(ea, eb, lambda x, y: x / y)


def inv(a: BallLike) -> arb:
    """``[1/a.hi, 1/a.lo]``; whole if ``0 in a``."""
    e = ends(a)
    if e is None or (e[0] <= 0 and e[1] >= 0):
        return WHOLE
    return pack((1 / e[1]).lower(), (1 / e[0]).upper())


def neg(a: BallLike) -> arb:
    """``-a`` (exact)."""
    return WHOLE if ends(a) is None else -as_arb(a)


def twice(a: BallLike) -> arb:
    """``2 a`` (exact)."""
    return WHOLE if ends(a) is None else 2 * as_arb(a)


def sq(a: BallLike) -> arb:
    """``[mig**2, mag**2]``."""
    e = ends(a)
    if e is None:
        return WHOLE
    mig, mag = _mig_mag(*e)
    return pack_exact((mig * mig).lower().max(ZERO), (mag * mag).upper())


def pow_int(a: BallLike, n: int) -> arb:
    """``a**n`` for an integer ``n`` (odd: monotone; even: via ``|a|``; pole at 0 if n < 0)."""
    n = int(n)
    e = ends(a)
    if e is None:
        return WHOLE
    lo, hi = e
    if n == 0:
        return ONE
    if n == 1:
        return as_arb(a)
    if n < 0 and lo <= 0 and hi >= 0:
        return WHOLE
    if n % 2:
        pl, ph = lo ** n, hi ** n
        r_lo, r_hi = (pl, ph) if n > 0 else (ph, pl)
        return pack(r_lo.lower(), r_hi.upper())
    mig, mag = _mig_mag(lo, hi)
    qm, qM = mig ** n, mag ** n
    r_lo, r_hi = (qm, qM) if n > 0 else (qM, qm)
    return pack(r_lo.lower().max(ZERO), r_hi.upper())


def _rpow(x: arb, y: arb) -> arb:
    """``x**y`` for exact ``x >= 0`` (``0**0 = 1``, ``0**y = 0`` for ``y > 0``)."""
    if x == 0:
        return ONE if y == 0 else ZERO
    return x ** y


def pow(a: BallLike, b: BallLike) -> arb:  # noqa: A001 - CasADi op name
    """Real power; integer rule for an exact integer exponent, else corners on ``a >= 0``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    if eb[0] == eb[1] and eb[0].is_integer():
        return pow_int(a, int(eb[0].unique_fmpz()))
    if ea[0] < 0 or (ea[0] == 0 and eb[0] < 0):
        return WHOLE
    ps = [_rpow(x, y) for x in ea for y in eb]
    if not all(p.is_finite() for p in ps):
        return WHOLE
    return pack(amin(*[p.lower() for p in ps]).max(ZERO), amax(*[p.upper() for p in ps]))


def constpow(a: BallLike, b: BallLike) -> arb:
    """Same as :func:`pow`."""
    return pow(a, b)


def sqrt(a: BallLike) -> arb:
    """``[sqrt(lo), sqrt(hi)]``; whole if ``lo < 0``."""
    e = ends(a)
    if e is None or e[0] < 0:
        return WHOLE
    return pack(e[0].sqrt().lower().max(ZERO), e[1].sqrt().upper())


def hypot(a: BallLike, b: BallLike) -> arb:
    """``[hypot(migs), hypot(mags)]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    (am, aM), (bm, bM) = _mig_mag(*ea), _mig_mag(*eb)
    lo = (am * am + bm * bm).sqrt().lower().max(ZERO)
    return pack(lo, (aM * aM + bM * bM).sqrt().upper())


def fabs(a: BallLike) -> arb:
    """``[mig, mag]``."""
    e = ends(a)
    return WHOLE if e is None else pack(*_mig_mag(*e))


def copysign(a: BallLike, b: BallLike) -> arb:
    """``|a|`` with the sign of ``b``, both signs if ``b`` touches 0."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    mig, mag = _mig_mag(*ea)
    return pack(mig if eb[0] > 0 else -mag, -mig if eb[1] < 0 else mag)


def sign(a: BallLike) -> arb:
    """``[sign(lo), sign(hi)]``."""
    e = ends(a)
    return WHOLE if e is None else pack(e[0].sgn(), e[1].sgn())


def floor(a: BallLike) -> arb:
    """``[floor(lo), floor(hi)]``."""
    e = ends(a)
    return WHOLE if e is None else pack(e[0].floor(), e[1].floor())


def ceil(a: BallLike) -> arb:
    """``[ceil(lo), ceil(hi)]``."""
    e = ends(a)
    return WHOLE if e is None else pack(e[0].ceil(), e[1].ceil())


def fmin(a: BallLike, b: BallLike) -> arb:
    """``[min(lo), min(hi)]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack(ea[0].min(eb[0]), ea[1].min(eb[1]))


def fmax(a: BallLike, b: BallLike) -> arb:
    """``[max(lo), max(hi)]``."""
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return WHOLE
    return pack(ea[0].max(eb[0]), ea[1].max(eb[1]))


# -- 0/1 rules -----------------------------------------------------------------------------
MAYBE = pack(ZERO, ONE)


def _zero_one(sure_true: bool, sure_false: bool) -> arb:
    return ONE if sure_true else (ZERO if sure_false else MAYBE)


def _cmp(a: BallLike, b: BallLike, true_if, false_if) -> arb:
    ea, eb = ends(a), ends(b)
    if ea is None or eb is None:
        return MAYBE
    return _zero_one(true_if(ea, eb), false_if(ea, eb))


def lt(a: BallLike, b: BallLike) -> arb:
    """1 if ``a.hi < b.lo``, 0 if ``a.lo >= b.hi``."""
    return _cmp(a, b, lambda x, y: x[1] < y[0], lambda x, y: x[0] >= y[1])


def le(a: BallLike, b: BallLike) -> arb:
    """1 if ``a.hi <= b.lo``, 0 if ``a.lo > b.hi``."""
    return _cmp(a, b, lambda x, y: x[1] <= y[0], lambda x, y: x[0] > y[1])


def _same_point(x, y) -> bool:
    return x[0] == x[1] and y[0] == y[1] and x[0] == y[0]


def _disjoint(x, y) -> bool:
    return x[1] < y[0] or y[1] < x[0]


def eq(a: BallLike, b: BallLike) -> arb:
    """1 if the same point, 0 if disjoint."""
    return _cmp(a, b, _same_point, _disjoint)


def ne(a: BallLike, b: BallLike) -> arb:
    """Negation of :func:`eq`."""
    return _cmp(a, b, _disjoint, _same_point)


def _truth(a) -> tuple[bool, bool]:
    """``(surely nonzero, surely zero)``."""
    e = ends(a)
    if e is None:
        return False, False
    return bool(e[0] > 0 or e[1] < 0), bool(e[0] == 0 and e[1] == 0)


def not_(a: BallLike) -> arb:
    """1 if surely 0, 0 if surely nonzero."""
    t, f = _truth(a)
    return _zero_one(f, t)


def and_(a: BallLike, b: BallLike) -> arb:
    """True iff both nonzero."""
    (ta, fa), (tb, fb) = _truth(a), _truth(b)
    return _zero_one(ta and tb, fa or fb)


def or_(a: BallLike, b: BallLike) -> arb:
    """True iff one nonzero."""
    (ta, fa), (tb, fb) = _truth(a), _truth(b)
    return _zero_one(ta or tb, fa and fb)


def if_else_zero(c: BallLike, x: BallLike) -> arb:
    """``c != 0 ? x : 0``: ``x``, ``0``, or their hull."""
    t, f = _truth(c)
    if f:
        return ZERO
    e = ends(x)
    if e is None:
        return WHOLE
    if t:
        return as_arb(x)
    return pack(e[0].min(ZERO), e[1].max(ZERO))
