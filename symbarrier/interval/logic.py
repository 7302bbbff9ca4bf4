"""Comparison and logic rules (0/1 intervals) and CasADi's ``if_else_zero``.

A boolean is ``[1, 1]`` (surely true), ``[0, 0]`` (surely false) or ``[0, 1]``.  A value is
"true" in CasADi when it is nonzero: surely so when ``0`` is outside ``[lo, hi]``, surely
not when ``lo = hi = 0``.  Whole (possibly NaN) inputs give ``[0, 1]``, which contains what
C gives for NaN (comparisons false, ``NaN != 0`` true).  All results are exact.
"""

from __future__ import annotations

import numpy as np

from ._base import Interval, as_pair, finish, zero_one


def lt(a: Interval, b: Interval) -> Interval:
    """``a < b``: 1 if ``a.hi < b.lo``, 0 if ``a.lo >= b.hi``, else ``[0, 1]``."""
    alo, ahi, _ = as_pair(a)
    blo, bhi, _ = as_pair(b)
    return zero_one(ahi < blo, alo >= bhi)


def le(a: Interval, b: Interval) -> Interval:
    """``a <= b``: 1 if ``a.hi <= b.lo``, 0 if ``a.lo > b.hi``, else ``[0, 1]``."""
    alo, ahi, _ = as_pair(a)
    blo, bhi, _ = as_pair(b)
    return zero_one(ahi <= blo, alo > bhi)


def _eq_parts(a, b):
    alo, ahi, _ = as_pair(a)
    blo, bhi, _ = as_pair(b)
    sure = (alo == ahi) & (blo == bhi) & (alo == blo)
    never = (ahi < blo) | (bhi < alo)
    return sure, never


def eq(a: Interval, b: Interval) -> Interval:
    """``a == b``: 1 if both are the same point, 0 if disjoint, else ``[0, 1]``."""
    sure, never = _eq_parts(a, b)
    return zero_one(sure, never)


def ne(a: Interval, b: Interval) -> Interval:
    """``a != b``: the negation of :func:`eq`."""
    sure, never = _eq_parts(a, b)
    return zero_one(never, sure)


def _truth(a):
    """``(surely nonzero, surely zero)``."""
    lo, hi, _ = as_pair(a)
    return (lo > 0) | (hi < 0), (lo == 0) & (hi == 0)


def not_(a: Interval) -> Interval:
    """``!a``: 1 if ``a`` is surely 0, 0 if surely nonzero."""
    t, f = _truth(a)
    return zero_one(f, t)


def and_(a: Interval, b: Interval) -> Interval:
    """``a && b``: true iff both are nonzero."""
    ta, fa = _truth(a)
    tb, fb = _truth(b)
    return zero_one(ta & tb, fa | fb)


def or_(a: Interval, b: Interval) -> Interval:
    """``a || b``: true iff one of them is nonzero."""
    ta, fa = _truth(a)
    tb, fb = _truth(b)
    return zero_one(ta | tb, fa & fb)


def if_else_zero(c: Interval, x: Interval) -> Interval:
    """CasADi's ``c != 0 ? x : 0``: ``x`` if ``c`` surely nonzero, 0 if surely zero, else hull."""
    t, f = _truth(c)
    xlo, xhi, xw = as_pair(x)
    lo = np.where(t, xlo, np.where(f, 0.0, np.minimum(xlo, 0.0)))
    hi = np.where(t, xhi, np.where(f, 0.0, np.maximum(xhi, 0.0)))
    return finish(lo, hi, xw & ~f)
