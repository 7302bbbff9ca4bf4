"""High-precision point semantics of every interval rule, with mpmath (reference for tests).

``evaluate(name, *args)`` computes the exact real value of the op at a point, to ``dps``
digits, with CasADi's conventions: undefined points (``log`` of a nonpositive number,
``1/0``, ``atanh(1)``, ``pow`` of a negative base with a non-integer exponent, ...) give
NaN, NaN propagates as in C (comparisons are false, ``NaN != 0`` is true, ``fmin`` ignores
a NaN argument, ``if_else_zero(0, NaN) = 0``), and values beyond ``DBL_MAX`` in magnitude
are reported as ``+-inf`` (what double evaluation would overflow to).  Arguments may be
Python floats (their sign of zero is honoured by ``copysign``/``atan2``) or ``mpf``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mpmath as mp

_MAX = mp.mpf(1.7976931348623157e308)
NAN = mp.mpf("nan")


def _isnan(x) -> bool:
    return mp.isnan(x)


def _cap(v):
    """Overflow like a double: ``|v| > DBL_MAX`` -> ``+-inf``; complex/None -> NaN."""
    if isinstance(v, (float, int)) or type(v).__name__ == "constant":
        v = mp.mpf(v)                                # floats, ints and e.g. mp.pi
    if not isinstance(v, mp.mpf) or mp.isnan(v):
        return NAN
    if v > _MAX:
        return mp.inf
    if v < -_MAX:
        return -mp.inf
    return v


def _strict(f: Callable, raw: bool = False) -> Callable:
    """Wrap a real function: NaN in -> NaN out; mpmath errors -> NaN.

    Arguments are converted to ``mpf`` unless ``raw`` (for the sign of a float zero).
    """
    def g(*args):
        if any(_isnan(a) for a in args):
            return NAN
        try:
            return f(*(args if raw else [mp.mpf(a) for a in args]))
        except (ZeroDivisionError, ValueError, OverflowError):
            return NAN
    g.__name__ = f.__name__
    return g


def _div(x, y):
    return NAN if y == 0 else x / y


def _is_int(y) -> bool:
    return mp.isfinite(y) and y == mp.floor(y)


def _pow(x, y):
    if _is_int(y):
        if x == 0:
            return NAN if y < 0 else (mp.mpf(1) if y == 0 else mp.mpf(0))
    elif x < 0 or (x == 0 and y <= 0):
        return NAN
    elif x == 0:
        return mp.mpf(0)
    if mp.isinf(x) or mp.isinf(y) or abs(x) == 1:
        return mp.power(x, y)
    mag = y * mp.log(abs(x), 2)                      # log2 |x**y|, guards huge exponents
    if mag > 1100:
        sign = -1 if (x < 0 and int(mp.fmod(y, 2)) != 0) else 1
        return sign * mp.inf
    if abs(y) > 2 ** 20:
        r = mp.exp(y * mp.log(abs(x)))
        return -r if (x < 0 and int(mp.fmod(y, 2)) != 0) else r
    return mp.power(x, y)


def _negative(v) -> bool:
    """Sign bit of a float (so ``-0.0`` counts), or ``v < 0`` for an mpf."""
    return math.copysign(1.0, v) < 0 if isinstance(v, float) else v < 0


def _atan2(y, x):
    if y == 0 and (x < 0 or (x == 0 and _negative(x))):      # C: atan2(+-0, -0) = +-pi
        return -mp.pi if _negative(y) else +mp.pi
    return mp.atan2(mp.mpf(y), mp.mpf(x))


def _copysign(x, y):
    return -abs(mp.mpf(x)) if _negative(y) else abs(mp.mpf(x))


def _fminmax(pick):
    def f(x, y):
        if _isnan(x):
            return y
        if _isnan(y):
            return x
        return pick(x, y)
    return f


def _truth(x) -> bool:
    return _isnan(x) or x != 0                      # C: NaN is "true"


def _b(v: bool):
    return mp.mpf(1) if v else mp.mpf(0)


def _dom(pred, f):
    """``f`` where ``pred`` holds, NaN elsewhere."""
    return lambda x: f(x) if pred(x) else NAN


_REAL: dict[str, Callable] = {
    "add": lambda x, y: x + y, "sub": lambda x, y: x - y, "mul": lambda x, y: x * y,
    "div": _div, "pow": _pow, "constpow": _pow,
    "hypot": lambda x, y: mp.sqrt(x * x + y * y),
    "neg": lambda x: -x, "sq": lambda x: x * x, "twice": lambda x: 2 * x,
    "inv": lambda x: _div(mp.mpf(1), x),
    "sqrt": _dom(lambda x: x >= 0, mp.sqrt), "exp": mp.exp,
    "log": _dom(lambda x: x > 0, mp.log), "sin": mp.sin, "cos": mp.cos, "tan": mp.tan,
    "asin": _dom(lambda x: abs(x) <= 1, mp.asin), "acos": _dom(lambda x: abs(x) <= 1, mp.acos),
    "atan": mp.atan, "sinh": mp.sinh, "cosh": mp.cosh, "tanh": mp.tanh, "asinh": mp.asinh,
    "acosh": _dom(lambda x: x >= 1, mp.acosh), "atanh": _dom(lambda x: abs(x) < 1, mp.atanh),
    "fabs": abs, "sign": mp.sign, "erf": mp.erf,
    "log1p": _dom(lambda x: x > -1, mp.log1p), "expm1": mp.expm1,
    "floor": mp.floor, "ceil": mp.ceil,
    "sigmoid": lambda x: 1 / (1 + mp.exp(-x)),
}
_NAN_AWARE: dict[str, Callable] = {
    "fmin": _fminmax(min), "fmax": _fminmax(max),
    "lt": lambda x, y: _b(x < y), "le": lambda x, y: _b(x <= y),
    "eq": lambda x, y: _b(x == y), "ne": lambda x, y: _b(not (x == y)),
    "and_": lambda x, y: _b(_truth(x) and _truth(y)),
    "or_": lambda x, y: _b(_truth(x) or _truth(y)),
    "not_": lambda x: _b(not _truth(x)),
    "if_else_zero": lambda c, x: x if _truth(c) else mp.mpf(0),
}
POINT: dict[str, Callable] = {**{k: _strict(f) for k, f in _REAL.items()},
                              "atan2": _strict(_atan2, raw=True),
                              "copysign": _strict(_copysign, raw=True), **_NAN_AWARE}


def _arg(a):
    return a if isinstance(a, float) else mp.mpf(a)


def evaluate(name: str, *args, dps: int = 60):
    """Value of a rule at a point, with mpmath.

    Parameters
    ----------
    name : str
        A key of ``symbarrier.interval.RULES``.
    *args : float or mpf
        The point (floats are exact; their sign of zero is used by atan2/copysign).
    dps : int
        Decimal digits of the working precision.

    Returns
    -------
    mpf
        The real value rounded to ``dps`` digits; NaN where the op is undefined, ``+-inf``
        beyond the double range.
    """
    with mp.workdps(dps):
        return _cap(POINT[name](*[_arg(a) for a in args]))
