"""Trigonometric interval rules: ``sin cos tan asin acos atan atan2``.

Periodic functions.  Between two consecutive critical points (extrema of ``sin``/``cos``,
poles of ``tan``) the function is monotone, so the enclosure is the hull of the endpoint
values (libm, widened by the relative margin) plus ``+-1`` for every extremum that *may*
lie in ``[lo, hi]``, or the whole line for a pole that may lie in it.

Deciding "may lie in": a critical point is ``c + k P``.  With ``t = (x - c) / P`` evaluated
in floating point, ``|t - t_exact| <= 1.5 eps |t| + 4e-17`` (rounding of ``x - c``, the
representation errors of the doubles ``c`` and ``P``, and the division), so we declare a
hit when an integer lies in ``[t_lo - d, t_hi + d]`` with ``d = 8 eps max|t| + 1e-14``.
This is conservative: an extremum declared inside while actually outside is within
``P d`` of an endpoint, where ``+-1`` exceeds the true bound by at most ``(P d)^2 / 2``
(below 1e-16, i.e. invisible, for ``|x| < 1e6``); for ``|t| > 2^49`` (``|x| >~ 3.5e15``)
the tolerance exceeds 1 and every critical point is included, which is the safe answer.
Degenerate intervals skip the test (no double equals a critical point, which are
irrational).  An infinite endpoint gives the whole line, as ``sin(inf)`` is NaN.  For
``|x| >= HUGE = 2^30`` libm's values are not trusted at all (its argument reduction can be
off by ~1e5 ulp for ``|x| >~ 1.4e14``): ``sin``/``cos`` give ``[-1, 1]``, ``tan`` the whole
line.
"""

from __future__ import annotations

import numpy as np

from ._base import EPS, HALF_PI_UP, INF, PI_UP, REL, Interval, as_pair, finish, quiet, td, tu

TWO_PI = 2.0 * np.pi
HALF_PI = 0.5 * np.pi
_CRIT_REL = 8.0 * EPS
_CRIT_ABS = 1e-14


def _hits(lo, hi, c: float, period: float):
    """True where a point ``c + k period`` (k integer) may lie in ``[lo, hi]`` (conservative)."""
    with quiet():
        tlo = (lo - c) / period
        thi = (hi - c) / period
        d = np.maximum(np.abs(tlo), np.abs(thi)) * _CRIT_REL + _CRIT_ABS
        hit = np.floor(thi + d) >= np.ceil(tlo - d)
        wide = (hi - lo) >= 0.999 * period
    return (hit & (lo < hi)) | wide


#: beyond this magnitude libm's argument reduction is not trusted: glibc's sin/cos were
#: measured ~99 000 ulp off for |x| >~ 1.4e14 (issue 11), far beyond the 8-ulp margin, so
#: sin/cos give [-1, 1] and tan the whole line there (2^30: 5 orders of magnitude of margin;
#: a double near 2^30 is already 1.2e-7 from its neighbours, a useless angle anyway)
HUGE = 2.0 ** 30


def _bad_trig(lo, hi, w):
    return w | ~np.isfinite(lo) | ~np.isfinite(hi)


def _huge(lo, hi):
    return np.maximum(np.abs(lo), np.abs(hi)) >= HUGE


def _periodic(lo, hi, w, f, c_max: float, c_min: float) -> Interval:
    """Range of ``f`` = sin/cos: maxima at ``c_max + 2 k pi``, minima at ``c_min + 2 k pi``."""
    with quiet():
        f_lo, f_hi = f(lo), f(hi)
    rlo = np.maximum(td(np.minimum(f_lo, f_hi)), -1.0)
    rhi = np.minimum(tu(np.maximum(f_lo, f_hi)), 1.0)
    huge = _huge(lo, hi)
    rlo = np.where(_hits(lo, hi, c_min, TWO_PI) | huge, -1.0, rlo)
    rhi = np.where(_hits(lo, hi, c_max, TWO_PI) | huge, 1.0, rhi)
    return finish(rlo, rhi, _bad_trig(lo, hi, w))


def sin(a: Interval) -> Interval:
    """Maxima at ``pi/2 + 2k pi``, minima at ``-pi/2 + 2k pi``; range ``[-1, 1]``."""
    lo, hi, w = as_pair(a)
    return _periodic(lo, hi, w, np.sin, HALF_PI, -HALF_PI)


def cos(a: Interval) -> Interval:
    """Maxima at ``2k pi``, minima at ``pi + 2k pi``; range ``[-1, 1]``."""
    lo, hi, w = as_pair(a)
    return _periodic(lo, hi, w, np.cos, 0.0, np.pi)


def tan(a: Interval) -> Interval:
    """Increasing between the poles ``pi/2 + k pi``; whole if a pole may lie in ``a``."""
    lo, hi, w = as_pair(a)
    with quiet():
        rlo, rhi = td(np.tan(lo)), tu(np.tan(hi))
    pole = _hits(lo, hi, HALF_PI, np.pi) | _huge(lo, hi)
    return finish(rlo, rhi, _bad_trig(lo, hi, w) | pole)


def asin(a: Interval) -> Interval:
    """Increasing on ``[-1, 1]`` (whole outside), range ``[-pi/2, pi/2]`` (pi/2 rounded up)."""
    lo, hi, w = as_pair(a)
    with quiet():
        rlo, rhi = td(np.arcsin(lo)), tu(np.arcsin(hi))
    rlo, rhi = np.maximum(rlo, -HALF_PI_UP), np.minimum(rhi, HALF_PI_UP)
    return finish(rlo, rhi, w | (lo < -1) | (hi > 1))


def acos(a: Interval) -> Interval:
    """Decreasing on ``[-1, 1]`` (whole outside): ``[acos(hi), acos(lo)]`` within ``[0, pi]``."""
    lo, hi, w = as_pair(a)
    with quiet():
        rlo, rhi = td(np.arccos(hi)), tu(np.arccos(lo))
    rlo, rhi = np.maximum(rlo, 0.0), np.minimum(rhi, PI_UP)
    return finish(rlo, rhi, w | (lo < -1) | (hi > 1))


def atan(a: Interval) -> Interval:
    """Increasing, range ``(-pi/2, pi/2)`` (``atan(+-inf) = +-pi/2``)."""
    lo, hi, w = as_pair(a)
    with quiet():
        rlo, rhi = td(np.arctan(lo)), tu(np.arctan(hi))
    rlo, rhi = np.maximum(rlo, -HALF_PI_UP), np.minimum(rhi, HALF_PI_UP)
    return finish(rlo, rhi, w)


def _upper_half(ylo, yhi, xlo, xhi):
    """Range of ``atan2(y, x)`` on a box with ``y > 0``.

    ``d/dx = -y/r^2 < 0``, ``d/dy = x/r^2``: the minimum is at ``x = xhi`` (then ``y = ylo``
    if ``xhi >= 0`` else ``yhi``), the maximum at ``x = xlo`` (``y = ylo`` if ``xlo < 0``
    else ``yhi``).
    """
    mn = np.arctan2(np.where(xhi >= 0, ylo, yhi), xhi)
    mx = np.arctan2(np.where(xlo < 0, ylo, yhi), xlo)
    return mn, mx


def atan2(a: Interval, b: Interval) -> Interval:
    """``atan2(y=a, x=b)`` in ``[-pi, pi]``.

    Cases: ``y > 0`` (see :func:`_upper_half`); ``y < 0`` by ``atan2(y, x) = -atan2(-y, x)``;
    ``0 in y`` with ``x > 0``: increasing in ``y`` and extremal at ``x = xlo``; otherwise the
    box touches the branch cut or the origin (where ``+-0`` decides between ``+-pi``), so
    ``[-pi, pi]``.  ``atan2`` is defined everywhere (``atan2(0, 0) = 0``), never whole
    unless an input is.
    """
    ylo, yhi, yw = as_pair(a)
    xlo, xhi, xw = as_pair(b)
    with quiet():
        up_lo, up_hi = _upper_half(ylo, yhi, xlo, xhi)
        m_lo, m_hi = _upper_half(-yhi, -ylo, xlo, xhi)
        r_lo, r_hi = np.arctan2(ylo, xlo), np.arctan2(yhi, xlo)
    cases = [ylo > 0, yhi < 0, xlo > 0]
    lo = np.select(cases, [up_lo, -m_hi, r_lo], -INF)
    hi = np.select(cases, [up_hi, -m_lo, r_hi], INF)
    lo = np.maximum(td(lo, REL), -PI_UP)
    hi = np.minimum(tu(hi, REL), PI_UP)
    return finish(lo, hi, yw | xw)
