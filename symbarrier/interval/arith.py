"""Arithmetic interval rules: ``+ - * /``, inverse, powers, roots, abs/sign/rounding, min/max.

``+ - * / sqrt`` are correctly rounded in IEEE 754, so their endpoints are moved one ulp
outward (:func:`~._base.rd` / :func:`~._base.ru`).  ``pow`` and ``hypot`` come from libm and
get the relative margin of :func:`~._base.td` / :func:`~._base.tu`.  ``neg``, ``twice``,
``fabs``, ``sign``, ``floor``, ``ceil``, ``fmin``, ``fmax`` and ``copysign`` are exact.
"""

from __future__ import annotations

import numpy as np

from ._base import INF, MAX, Interval, as_pair, finish, quiet, rd, ru, td, tu


def mig_mag(lo, hi):
    """``(min |x|, max |x|)`` over ``[lo, hi]`` (exact)."""
    mag = np.maximum(np.abs(lo), np.abs(hi))
    mig = np.where(lo > 0, lo, np.where(hi < 0, -hi, 0.0))
    return mig, mag


def const(value) -> Interval:
    """A double constant as a degenerate interval ``[v, v]``.

    Parameters
    ----------
    value : float or array_like
        Doubles (exactly representable, so no rounding is needed).

    Returns
    -------
    (lo, hi) : tuple of float64 arrays of the shape of ``value``
        ``lo = hi = value``; ``+inf`` becomes ``[DBL_MAX, inf]``, ``-inf`` becomes
        ``[-inf, -DBL_MAX]`` (no empty intervals) and NaN the whole line.
    """
    v = np.array(value, dtype=np.float64)
    nan = np.isnan(v)
    lo = np.where(nan, -INF, np.minimum(v, MAX))
    hi = np.where(nan, INF, np.maximum(v, -MAX))
    return lo, hi


def hull(a: Interval, b: Interval) -> Interval:
    """Smallest interval containing both: ``[min(a.lo, b.lo), max(a.hi, b.hi)]``."""
    alo, ahi, _ = as_pair(a)
    blo, bhi, _ = as_pair(b)
    return finish(np.minimum(alo, blo), np.maximum(ahi, bhi))


def add(a: Interval, b: Interval) -> Interval:
    """``a + b = [a.lo + b.lo, a.hi + b.hi]``, one ulp outward."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    with quiet():
        return finish(rd(alo + blo), ru(ahi + bhi), aw | bw)


def sub(a: Interval, b: Interval) -> Interval:
    """``a - b = [a.lo - b.hi, a.hi - b.lo]``, one ulp outward."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    with quiet():
        return finish(rd(alo - bhi), ru(ahi - blo), aw | bw)


def _minmax4(p1, p2, p3, p4):
    """Min and max of four temporaries (``p1`` is reused for the max).

    np.minimum/np.maximum propagate NaN (0*inf, inf/inf), which finish() makes whole.
    """
    lo = np.minimum(p1, p2)
    hi = np.maximum(p1, p2, out=p1) if np.ndim(p1) else np.maximum(p1, p2)
    for p in (p3, p4):
        lo = np.minimum(lo, p, out=lo) if np.ndim(lo) else np.minimum(lo, p)
        hi = np.maximum(hi, p, out=hi) if np.ndim(hi) else np.maximum(hi, p)
    return lo, hi


def mul(a: Interval, b: Interval) -> Interval:
    """``a * b``: min/max of the four endpoint products, one ulp outward.

    A NaN product (``0 * inf``) makes the result whole, as CasADi's ``0 * inf`` is NaN.
    """
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    with quiet():
        lo, hi = _minmax4(alo * blo, alo * bhi, ahi * blo, ahi * bhi)
        return finish(rd(lo), ru(hi), aw | bw)


def div(a: Interval, b: Interval) -> Interval:
    """``a / b``: four endpoint quotients, one ulp outward; whole if ``0 in b``."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    zero = (blo <= 0) & (bhi >= 0)
    with quiet():
        lo, hi = _minmax4(alo / blo, alo / bhi, ahi / blo, ahi / bhi)
        return finish(rd(lo), ru(hi), aw | bw | zero)


def inv(a: Interval) -> Interval:
    """``1 / a = [1/a.hi, 1/a.lo]`` (decreasing on each side of 0); whole if ``0 in a``."""
    lo, hi, w = as_pair(a)
    zero = (lo <= 0) & (hi >= 0)
    with quiet():
        return finish(rd(1.0 / hi), ru(1.0 / lo), w | zero)


def neg(a: Interval) -> Interval:
    """``-a = [-a.hi, -a.lo]`` (exact)."""
    lo, hi, _ = as_pair(a)
    return finish(-hi, -lo)


def twice(a: Interval) -> Interval:
    """``2 a`` (exact unless it overflows; an overflowed endpoint is kept at +-DBL_MAX)."""
    lo, hi, w = as_pair(a)
    with quiet():
        return finish(np.minimum(2.0 * lo, MAX), np.maximum(2.0 * hi, -MAX), w)


def sq(a: Interval) -> Interval:
    """``a**2 = [mig(a)**2, mag(a)**2]`` (lower bound 0 when ``0 in a``), one ulp outward."""
    lo, hi, w = as_pair(a)
    mig, mag = mig_mag(lo, hi)
    with quiet():
        return finish(np.maximum(rd(mig * mig), 0.0), ru(mag * mag), w)


def _pow_int(lo, hi, w, n) -> Interval:
    """``x**n`` for integer-valued float ``n`` (array or scalar), any sign of ``x``.

    Odd n: monotone (increasing for n > 0; for n < 0 decreasing on each side of 0).
    Even n: a function of ``|x|``, ``[mig**n, mag**n]`` for n > 0, reversed for n < 0.
    n < 0 with ``0 in a`` is a pole: whole.  n == 0 gives exactly 1 (C's ``pow(x, 0)``).
    """
    n = np.asarray(n, dtype=np.float64)
    pole = (n < 0) & (lo <= 0) & (hi >= 0)
    if n.ndim == 0:                                  # one exponent: only the needed branch
        if n == 0:
            return finish(np.ones_like(lo), np.ones_like(hi), w)
        if n == 1:
            return finish(lo, hi, w)
        rlo, rhi = (_pow_odd if np.fmod(n, 2.0) else _pow_even)(lo, hi, n)
        return finish(rlo, rhi, w | pole)
    olo, ohi = _pow_odd(lo, hi, n)
    elo, ehi = _pow_even(lo, hi, n)
    odd = np.fmod(n, 2.0) != 0
    rlo = np.where(n == 0, 1.0, np.where(n == 1, lo, np.where(odd, olo, elo)))
    rhi = np.where(n == 0, 1.0, np.where(n == 1, hi, np.where(odd, ohi, ehi)))
    return finish(rlo, rhi, w | pole)


def _pow_odd(lo, hi, n):
    """Odd ``n``: monotone, increasing for n > 0, decreasing (on each side of 0) for n < 0."""
    with quiet():
        pl, ph = np.power(lo, n), np.power(hi, n)
    pos = n > 0
    return td(np.where(pos, pl, ph)), tu(np.where(pos, ph, pl))


def _pow_even(lo, hi, n):
    """Even ``n``: ``|x|**n`` from ``mig``/``mag``, lower bound >= 0."""
    mig, mag = mig_mag(lo, hi)
    with quiet():
        qm, qM = np.power(mig, n), np.power(mag, n)
    pos = n > 0
    return np.maximum(td(np.where(pos, qm, qM)), 0.0), tu(np.where(pos, qM, qm))


def pow_int(a: Interval, n: int) -> Interval:
    """Integer power ``a**n`` (negative bases allowed).

    Parameters
    ----------
    a : (lo, hi)
        Base interval (arrays of any broadcastable shape).
    n : int
        Exponent.

    Returns
    -------
    (lo, hi)
        Enclosure of ``x**n``: odd ``n`` monotone, even ``n`` via ``mig``/``mag`` (lower
        bound 0 when ``0 in a``), whole for ``n < 0`` when ``0 in a``; ``a**0 = 1``.
    """
    lo, hi, w = as_pair(a)
    return _pow_int(lo, hi, w, float(n))


def pow(a: Interval, b: Interval) -> Interval:  # noqa: A001 - CasADi op name
    """Real power ``a**b``.

    Where ``b`` is a single integer value the integer rule applies (negative bases allowed).
    Otherwise the base must be ``>= 0`` (and ``> 0`` if ``b`` has negative parts), else
    whole.  On ``x >= 0``, ``x**y = exp(y log x)`` with ``y log x`` bilinear in
    ``(y, log x)``, so the extrema are at the four corners (C conventions ``0**0 = 1``).
    """
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    integer = (blo == bhi) & (np.floor(blo) == blo) & np.isfinite(blo)
    if np.all(integer):
        return _pow_int(alo, ahi, aw | bw, _one_exponent(blo, alo.shape))
    rlo, rhi = _pow_real(alo, ahi, blo, bhi)
    bad = aw | bw | (alo < 0) | ((alo == 0) & (blo < 0))
    if np.any(integer):
        ilo, ihi = _pow_int(alo, ahi, aw | bw, np.where(integer, blo, 1.0))
        rlo, rhi = np.where(integer, ilo, rlo), np.where(integer, ihi, rhi)
        bad = bad & ~integer
    return finish(rlo, rhi, bad)


def _one_exponent(n, shape):
    """``n`` as a scalar when all its entries are equal and it broadcasts into ``shape``."""
    if n.size and np.broadcast_shapes(n.shape, shape) == shape and np.all(n == n.flat[0]):
        return float(n.flat[0])
    return n


def _pow_real(alo, ahi, blo, bhi):
    """Corners of ``x**y`` on ``x >= 0`` (NaN/garbage where ``x < 0``, masked by the caller)."""
    with quiet():
        lo, hi = _minmax4(np.power(alo, blo), np.power(alo, bhi),
                          np.power(ahi, blo), np.power(ahi, bhi))
    return np.maximum(td(lo), 0.0), tu(hi)


def constpow(a: Interval, b: Interval) -> Interval:
    """CasADi's ``constpow`` (power with a constant exponent): same rule as :func:`pow`."""
    return pow(a, b)


def sqrt(a: Interval) -> Interval:
    """``[sqrt(a.lo), sqrt(a.hi)]`` (correctly rounded, one ulp out); whole if ``a.lo < 0``."""
    lo, hi, w = as_pair(a)
    with quiet():
        rlo = np.maximum(rd(np.sqrt(np.maximum(lo, 0.0))), 0.0)
        return finish(rlo, ru(np.sqrt(hi)), w | (lo < 0))


def hypot(a: Interval, b: Interval) -> Interval:
    """``sqrt(a**2 + b**2)``, increasing in ``|a|`` and ``|b|``: ``[hypot(migs), hypot(mags)]``."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    amig, amag = mig_mag(alo, ahi)
    bmig, bmag = mig_mag(blo, bhi)
    with quiet():
        rlo = np.maximum(td(np.hypot(amig, bmig)), 0.0)
        return finish(rlo, tu(np.hypot(amag, bmag)), aw | bw)


def fabs(a: Interval) -> Interval:
    """``|a| = [mig(a), mag(a)]`` (exact)."""
    lo, hi, w = as_pair(a)
    mig, mag = mig_mag(lo, hi)
    return finish(mig, mag, w)


def copysign(a: Interval, b: Interval) -> Interval:
    """``|a|`` with the sign of ``b``; both signs when ``b`` touches 0 (``+-0`` ambiguity)."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    mig, mag = mig_mag(alo, ahi)
    lo = np.where(blo > 0, mig, -mag)
    hi = np.where(bhi < 0, -mig, mag)
    return finish(lo, hi, aw | bw)


def sign(a: Interval) -> Interval:
    """``sign`` is non-decreasing: ``[sign(a.lo), sign(a.hi)]`` (``sign(0) = 0``, exact)."""
    lo, hi, w = as_pair(a)
    return finish(np.sign(lo), np.sign(hi), w)


def floor(a: Interval) -> Interval:
    """Non-decreasing: ``[floor(a.lo), floor(a.hi)]`` (exact)."""
    lo, hi, w = as_pair(a)
    return finish(np.floor(lo), np.floor(hi), w)


def ceil(a: Interval) -> Interval:
    """Non-decreasing: ``[ceil(a.lo), ceil(a.hi)]`` (exact)."""
    lo, hi, w = as_pair(a)
    return finish(np.ceil(lo), np.ceil(hi), w)


def fmin(a: Interval, b: Interval) -> Interval:
    """``min`` is increasing in both arguments: ``[min(lo), min(hi)]`` (exact)."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    return finish(np.minimum(alo, blo), np.minimum(ahi, bhi), aw | bw)


def fmax(a: Interval, b: Interval) -> Interval:
    """``max`` is increasing in both arguments: ``[max(lo), max(hi)]`` (exact)."""
    alo, ahi, aw = as_pair(a)
    blo, bhi, bw = as_pair(b)
    return finish(np.maximum(alo, blo), np.maximum(ahi, bhi), aw | bw)
