"""Exponential, logarithmic, hyperbolic, ``erf`` and ``sigmoid`` interval rules.

All are monotone on their domain except ``cosh`` (minimum 1 at 0), so each maps endpoints
through numpy's libm-class kernel and widens by the relative margin of :func:`~._base.td`
/ :func:`~._base.tu`, then clamps to the known range of the function.  ``erf`` uses
``scipy.special.erf`` (measured <= 1.4 ulps, inside the same margin).
"""

from __future__ import annotations

import numpy as np
from scipy import special as _special

from ._base import REL, Interval, as_pair, finish, quiet, td, tu
from .arith import mig_mag


def _inc(lo, hi, f, rel: float = REL):
    """Increasing ``f``: ``[f(lo), f(hi)]`` widened outward."""
    with quiet():
        return td(f(lo), rel), tu(f(hi), rel)


def exp(a: Interval) -> Interval:
    """Increasing; ``exp >= 0``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.exp)
    return finish(np.maximum(rlo, 0.0), rhi, w)


def expm1(a: Interval) -> Interval:
    """Increasing; ``expm1 >= -1``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.expm1)
    return finish(np.maximum(rlo, -1.0), rhi, w)


def log(a: Interval) -> Interval:
    """Increasing on ``(0, inf)``; whole if ``a.lo <= 0`` (``log 0 = -inf``)."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.log)
    return finish(rlo, rhi, w | (lo <= 0))


def log1p(a: Interval) -> Interval:
    """Increasing on ``(-1, inf)``; whole if ``a.lo <= -1``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.log1p)
    return finish(rlo, rhi, w | (lo <= -1))


def sinh(a: Interval) -> Interval:
    """Increasing."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.sinh)
    return finish(rlo, rhi, w)


def cosh(a: Interval) -> Interval:
    """Even, increasing in ``|x|``: ``[cosh(mig), cosh(mag)]``; ``cosh >= 1``."""
    lo, hi, w = as_pair(a)
    mig, mag = mig_mag(lo, hi)
    rlo, rhi = _inc(mig, mag, np.cosh)
    return finish(np.maximum(rlo, 1.0), rhi, w)


def tanh(a: Interval) -> Interval:
    """Increasing, range ``[-1, 1]`` (``tanh(+-inf) = +-1``)."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.tanh)
    return finish(np.maximum(rlo, -1.0), np.minimum(rhi, 1.0), w)


def asinh(a: Interval) -> Interval:
    """Increasing."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.arcsinh)
    return finish(rlo, rhi, w)


def acosh(a: Interval) -> Interval:
    """Increasing on ``[1, inf)``, ``>= 0``; whole if ``a.lo < 1``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.arccosh)
    return finish(np.maximum(rlo, 0.0), rhi, w | (lo < 1))


def atanh(a: Interval) -> Interval:
    """Increasing on ``(-1, 1)``; whole unless ``-1 < a.lo`` and ``a.hi < 1``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, np.arctanh)
    return finish(rlo, rhi, w | (lo <= -1) | (hi >= 1))


def erf(a: Interval) -> Interval:
    """Increasing, range ``[-1, 1]``."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, _special.erf)
    return finish(np.maximum(rlo, -1.0), np.minimum(rhi, 1.0), w)


def _sigmoid(x):
    # 1/(1+e), e = exp(-x) within 4 ulps: relative error <= 4 ulps + 2 roundings
    return 1.0 / (1.0 + np.exp(-x))


def sigmoid(a: Interval) -> Interval:
    """``1 / (1 + exp(-a))``, increasing, range ``[0, 1]``; margin ``2 REL`` (composite)."""
    lo, hi, w = as_pair(a)
    rlo, rhi = _inc(lo, hi, _sigmoid, 2.0 * REL)
    return finish(np.maximum(rlo, 0.0), np.minimum(rhi, 1.0), w)
