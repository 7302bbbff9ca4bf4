"""Rigorous elementary and trigonometric rules on ``arb`` balls.

Monotone functions are evaluated at the exact endpoints (arb's enclosure of ``f`` at an
exact point is tight to ~``ctx.prec`` bits, much tighter than ``f`` of a wide ball), then
clamped to the known range.  ``sin``/``cos``/``tan`` decide whether a critical point
``c + k P`` lies in ``[lo, hi]`` exactly in arb: with ``t = (x - c) / P`` computed at a
precision covering the exponent of ``x``, a hit is declared when
``floor(upper(t_hi)) >= lower(t_lo)`` (a superset of the true condition).
"""

from __future__ import annotations

from collections.abc import Callable

from flint import arb, ctx

from ._arb_arith import _mig_mag
from ._arb_base import ONE, WHOLE, ZERO, BallLike, ends, pack


def _mono(a: BallLike, f: Callable[[arb], arb], decreasing: bool = False,
          domain: Callable[[arb, arb], bool] | None = None,
          floor_: arb | None = None, ceil_: arb | None = None) -> arb:
    """Monotone ``f`` on ``[lo, hi]``: ``[f(lo), f(hi)]`` (swapped if decreasing), clamped."""
    e = ends(a)
    if e is None or (domain is not None and not domain(*e)):
        return WHOLE
    fl, fh = f(e[0]), f(e[1])
    if decreasing:
        fl, fh = fh, fl
    if not (fl.is_finite() and fh.is_finite()):
        return WHOLE
    lo, hi = fl.lower(), fh.upper()
    if floor_ is not None:
        lo = lo.max(floor_)
    if ceil_ is not None:
        hi = hi.min(ceil_)
    return pack(lo, hi)


def exp(a: BallLike) -> arb:
    """Increasing, ``>= 0``."""
    return _mono(a, arb.exp, floor_=ZERO)


def expm1(a: BallLike) -> arb:
    """Increasing, ``>= -1``."""
    return _mono(a, arb.expm1, floor_=-ONE)


def log(a: BallLike) -> arb:
    """Increasing on ``(0, inf)``."""
    return _mono(a, arb.log, domain=lambda lo, hi: lo > 0)


def log1p(a: BallLike) -> arb:
    """Increasing on ``(-1, inf)``."""
    return _mono(a, arb.log1p, domain=lambda lo, hi: lo > -1)


def sinh(a: BallLike) -> arb:
    """Increasing."""
    return _mono(a, arb.sinh)


def cosh(a: BallLike) -> arb:
    """``[cosh(mig), cosh(mag)]``, ``>= 1``."""
    e = ends(a)
    if e is None:
        return WHOLE
    mig, mag = _mig_mag(*e)
    return pack(mig.cosh().lower().max(ONE), mag.cosh().upper())


def tanh(a: BallLike) -> arb:
    """Increasing, in ``[-1, 1]``."""
    return _mono(a, arb.tanh, floor_=-ONE, ceil_=ONE)


def asinh(a: BallLike) -> arb:
    """Increasing."""
    return _mono(a, arb.asinh)


def acosh(a: BallLike) -> arb:
    """Increasing on ``[1, inf)``, ``>= 0``."""
    return _mono(a, arb.acosh, domain=lambda lo, hi: lo >= 1, floor_=ZERO)


def atanh(a: BallLike) -> arb:
    """Increasing on ``(-1, 1)``."""
    return _mono(a, arb.atanh, domain=lambda lo, hi: lo > -1 and hi < 1)


def erf(a: BallLike) -> arb:
    """Increasing, in ``[-1, 1]``."""
    return _mono(a, arb.erf, floor_=-ONE, ceil_=ONE)


def _sigmoid(x: arb) -> arb:
    return 1 / (1 + (-x).exp())


def sigmoid(a: BallLike) -> arb:
    """``1 / (1 + exp(-a))``, increasing, in ``[0, 1]``."""
    return _mono(a, _sigmoid, floor_=ZERO, ceil_=ONE)


def asin(a: BallLike) -> arb:
    """Increasing on ``[-1, 1]``."""
    return _mono(a, arb.asin, domain=lambda lo, hi: lo >= -1 and hi <= 1)


def acos(a: BallLike) -> arb:
    """Decreasing on ``[-1, 1]``, in ``[0, pi]``."""
    return _mono(a, arb.acos, decreasing=True, domain=lambda lo, hi: lo >= -1 and hi <= 1,
                 floor_=ZERO)


def atan(a: BallLike) -> arb:
    """Increasing."""
    return _mono(a, arb.atan)


# -- periodic ------------------------------------------------------------------------------
def _bits(x: arb) -> int:
    """Number of integer bits of an exact ``x`` (0 for ``|x| < 1``)."""
    man, exp = x.man_exp()
    return max(0, int(exp) + int(man).bit_length())


def _hit(lo: arb, hi: arb, c: Callable[[arb], arb], period: Callable[[arb], arb]) -> bool:
    """Whether some ``c(pi) + k period(pi)`` may lie in ``[lo, hi]``."""
    if lo == hi:
        return False
    with ctx.workprec(ctx.prec + max(_bits(lo), _bits(hi)) + 32):
        pi = arb.pi()
        p = period(pi)
        if hi - lo >= p:
            return True
        t_lo, t_hi = (lo - c(pi)) / p, (hi - c(pi)) / p
        return bool(t_hi.upper().floor() >= t_lo.lower())


def _two_pi(pi):
    return 2 * pi


def _periodic(a: BallLike, f, c_max, c_min) -> arb:
    e = ends(a)
    if e is None:
        return WHOLE
    lo, hi = e
    fl, fh = f(lo), f(hi)
    r_lo = -ONE if _hit(lo, hi, c_min, _two_pi) else fl.lower().min(fh.lower())
    r_hi = ONE if _hit(lo, hi, c_max, _two_pi) else fl.upper().max(fh.upper())
    return pack(r_lo.max(-ONE), r_hi.min(ONE))


def sin(a: BallLike) -> arb:
    """Maxima at ``pi/2 + 2k pi``, minima at ``-pi/2 + 2k pi``."""
    return _periodic(a, arb.sin, lambda pi: pi / 2, lambda pi: -pi / 2)


def cos(a: BallLike) -> arb:
    """Maxima at ``2k pi``, minima at ``pi + 2k pi``."""
    return _periodic(a, arb.cos, lambda pi: 0 * pi, lambda pi: pi)


def tan(a: BallLike) -> arb:
    """Increasing between the poles ``pi/2 + k pi``; whole if one may lie inside."""
    e = ends(a)
    if e is None or _hit(e[0], e[1], lambda pi: pi / 2, lambda pi: pi):
        return WHOLE
    fl, fh = e[0].tan(), e[1].tan()
    if not (fl.is_finite() and fh.is_finite()):
        return WHOLE
    return pack(fl.lower(), fh.upper())


def _upper_half(ylo, yhi, xlo, xhi) -> tuple[arb, arb]:
    """``atan2`` range on ``y > 0`` (see :func:`.trig._upper_half`)."""
    mn = arb.atan2(ylo if xhi >= 0 else yhi, xhi)
    mx = arb.atan2(ylo if xlo < 0 else yhi, xlo)
    return mn.lower(), mx.upper()


def atan2(a: BallLike, b: BallLike) -> arb:
    """``atan2(y=a, x=b)`` (cases as in :func:`.trig.atan2`)."""
    ey, ex = ends(a), ends(b)
    if ey is None or ex is None:
        return WHOLE
    (ylo, yhi), (xlo, xhi) = ey, ex
    if ylo > 0:
        return pack(*_upper_half(ylo, yhi, xlo, xhi))
    if yhi < 0:
        lo, hi = _upper_half(-yhi, -ylo, xlo, xhi)
        return pack(-hi, -lo)
    if xlo > 0:
        return pack(arb.atan2(ylo, xlo).lower(), arb.atan2(yhi, xlo).upper())
    pi = arb.pi()
    return pack((-pi).lower(), pi.upper())
