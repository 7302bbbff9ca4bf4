"""Shared machinery of the float64 interval rules: conversion, outward rounding, NaN policy.

An interval is a pair ``(lo, hi)`` of float64 arrays (broadcastable shapes).  The rules keep
three invariants, which is what the soundness argument of :mod:`symbarrier.interval.core`
rests on:

1. **Containment.**  For every real point ``x`` in the input box at which the operation is
   defined, the exact real result lies in ``[lo, hi]``.
2. **Undefined means the whole line.**  If the operation is undefined (NaN, or an infinite
   pole value) at some point of the input box, the result is ``(-inf, +inf)`` ("whole").
3. **Whole is absorbing.**  A whole input of a numeric rule gives a whole output, because a
   whole interval may stand for NaN and CasADi propagates NaN (``tanh(NaN)`` is NaN, not in
   ``[-1, 1]``).  Only the 0/1 rules (comparisons, logic) turn it into ``[0, 1]``.

Endpoints are cleaned on input: NaN becomes ``-inf`` / ``+inf``, and a lower endpoint
``+inf`` (or an upper ``-inf``) is clamped to ``+-DBL_MAX`` so that no interval is empty;
``[DBL_MAX, inf]`` then stands for "an overflowed value", and e.g. ``inf - inf`` or
``0 * inf`` produced from it are NaN, hence whole.
"""

from __future__ import annotations

import numpy as np

Interval = tuple[np.ndarray, np.ndarray]

INF = np.inf
MAX = np.finfo(np.float64).max
EPS = np.finfo(np.float64).eps          # 2**-52
#: relative margin for libm/SVML results: 8 eps = 8..16 ulps of the result (the worst
#: documented error of numpy's float64 SIMD kernels is 4 ulps; measured against mpmath on
#: ~2e4 points per function on the development machine: <= 1.4 ulps)
REL = 8.0 * EPS
#: absolute margin covering subnormal results (libm bounds are in ulps of 2**-1074 there)
TINY = 2.0 ** -1000
#: the smallest subnormal, one ulp of 0
SUBNORMAL = 2.0 ** -1074

#: pi and pi/2 rounded up (the nearest doubles are below the true values)
PI_UP = float(np.nextafter(np.pi, INF))
HALF_PI_UP = float(np.nextafter(np.pi / 2, INF))


def as_pair(a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clean an interval argument.

    Returns
    -------
    lo, hi : new float64 arrays with NaN replaced by -inf/+inf and ``lo <= DBL_MAX``,
        ``hi >= -DBL_MAX`` (no empty intervals).
    whole : bool array, True where the input is the whole line (possibly NaN).
    """
    lo = np.fmax(a[0], -INF, dtype=np.float64)                  # fmax drops NaN
    hi = np.fmin(a[1], INF, dtype=np.float64)
    lo = np.minimum(lo, MAX, out=np.asarray(lo))
    hi = np.maximum(hi, -MAX, out=np.asarray(hi))
    return lo, hi, (lo == -INF) & (hi == INF)


def finish(lo, hi, bad=None) -> Interval:
    """Apply the NaN policy: where ``bad`` or an endpoint is NaN, the whole line.

    ``lo`` and ``hi`` are overwritten when they are arrays of the result's shape (pass
    temporaries, never a caller's input).
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    nan = np.isnan(lo) | np.isnan(hi)
    if bad is not None:
        nan |= bad
    if lo.shape != nan.shape or hi.shape != nan.shape or nan.ndim == 0:
        return np.where(nan, -INF, lo), np.where(nan, INF, hi)
    np.putmask(lo, nan, -INF)
    np.putmask(hi, nan, INF)
    return lo, hi


def _down(x, rel: float, tiny: float):
    """``m - (|m| rel + tiny)`` with ``m = min(x, DBL_MAX)``; overwrites an array ``x``."""
    m = np.asarray(x, dtype=np.float64)
    m = np.minimum(m, MAX, out=m if m.ndim else None)
    c = np.abs(m)
    c *= rel
    c += tiny
    with quiet():
        return np.subtract(m, c, out=m if np.ndim(m) else None)


def _up(x, rel: float, tiny: float):
    """``m + (|m| rel + tiny)`` with ``m = max(x, -DBL_MAX)``; overwrites an array ``x``."""
    m = np.asarray(x, dtype=np.float64)
    m = np.maximum(m, -MAX, out=m if m.ndim else None)
    c = np.abs(m)
    c *= rel
    c += tiny
    with quiet():
        return np.add(m, c, out=m if np.ndim(m) else None)


def rd(x):
    """Lower bound for a correctly rounded result ``x`` (a temporary: it is overwritten).

    ``c = |x| eps + 2**-1074 >= ulp(x)`` (exact product by a power of two; the subnormal
    unit covers 0 and subnormals), so the exact ``x - c <= pred(x)`` and rounding it to
    nearest stays ``<= pred(x)``.  An overflowed ``+inf`` is first replaced by DBL_MAX.
    """
    return _down(x, EPS, SUBNORMAL)


def ru(x):
    """Upper bound for a correctly rounded result (see :func:`rd`)."""
    return _up(x, EPS, SUBNORMAL)


def td(x, rel: float = REL):
    """Lower bound for a libm result ``x`` (overwritten): ``x - (|x| rel + TINY)``.

    The margin is >= 8 ulps of ``x`` (rel = 8 eps, eps = 2 ulp(1)); the subtraction itself
    rounds by at most half an ulp, so at least 7.5 ulps remain against the libm error.
    An overflowed ``+inf`` is first replaced by DBL_MAX (the true value is at least about
    DBL_MAX minus a few ulps, which the margin covers).
    """
    return _down(x, rel, TINY)


def tu(x, rel: float = REL):
    """Upper bound for a libm result ``x``: ``x + (|x| rel + TINY)`` (see :func:`td`)."""
    return _up(x, rel, TINY)


def zero_one(sure_true, sure_false) -> Interval:
    """0/1 interval: ``[1, 1]`` where sure_true, ``[0, 0]`` where sure_false, else ``[0, 1]``."""
    lo = np.where(sure_true, 1.0, 0.0)
    hi = np.where(sure_false, 0.0, 1.0)
    return lo, hi


def quiet():
    """A fresh ``np.errstate`` that silences the expected inf/NaN warnings."""
    return np.errstate(all="ignore")
