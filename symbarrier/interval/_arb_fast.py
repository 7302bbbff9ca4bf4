"""Fast rigorous rules on ``arb`` balls for the re-check's hot path (:mod:`.rigorous` twins).

The rules of :mod:`.rigorous` work on exact endpoints and re-pack every result so that one
endpoint stays exact (:func:`~._arb_base.pack`); that costs 2-5 microseconds per operation.
These take and return plain balls, with the same tightness where it matters:

* ``add``, ``sub``, ``neg``, ``twice``: arb's own ball operations (the sum of two balls is
  exactly the ball of the interval sum, up to the rounding of the radius);
* ``mul``: arb's product when one factor is exact or accurate (a point times a ball:
  ``|m| r``, tight); otherwise the extreme endpoint products joined by ``arb.union``; arb's
  own product of two wide balls is up to ``2 r_a r_b`` wider on one side (``[1, 3] * [1, 3]``
  is ``[-1, 9]`` as balls);
* ``div``: arb's quotient by an accurate divisor that is certainly not 0, else the
  :mod:`.rigorous` rule;
* ``sq``: ``[lo^2, hi^2]`` from the ends (arb's ``x * x`` of ``1 +/- 0.9`` reaches -1.6);
  the :mod:`.rigorous` rule (exact lower end 0) when the ball straddles 0;
* ``tanh``: increasing, from the ends (arb's ``tanh`` of a wide ball bounds the derivative
  over the ball and is wider).

Each result is an arb enclosure of the real-number result on every point of the input
balls, so a bound computed with them is as rigorous as one computed with :mod:`.rigorous`.
A non-finite input gives a non-finite result (arb propagates ``[+/- inf]`` and NaN, also
through ``0 * [+/- inf]``), which never proves a comparison.  Unlike :mod:`.rigorous`, a
finite ball beyond the double range is kept (the real arithmetic stays valid there).
"""

from __future__ import annotations

from flint import arb

from . import rigorous as rg


def add(a: arb, b: arb) -> arb:
    return a + b


def sub(a: arb, b: arb) -> arb:
    return a - b


def neg(a: arb) -> arb:
    return -a


def twice(a: arb) -> arb:
    return 2 * a


#: a factor this accurate (relative radius below ``2^-ACCURATE``) makes arb's product tight:
#: its extra width ``2 r_a r_b`` is below ``2^-(ACCURATE-1)`` of the product's own width
ACCURATE = 60
_ZERO = arb(0)


def _ends_product(al: arb, ah: arb, bl: arb, bh: arb) -> arb:
    """The ball of ``[al, ah] * [bl, bh]`` (exact ends) from the products that can be
    extreme (by signs, as :func:`._arb_arith._mul_ends`)."""
    Z = _ZERO
    if al >= Z:
        if bl >= Z:
            return (al * bl).lower().union((ah * bh).upper())
        if bh <= Z:
            return (ah * bl).lower().union((al * bh).upper())
        return (ah * bl).lower().union((ah * bh).upper())
    if ah <= Z:
        if bl >= Z:
            return (al * bh).lower().union((ah * bl).upper())
        if bh <= Z:
            return (ah * bh).lower().union((al * bl).upper())
        return (al * bh).lower().union((al * bl).upper())
    if bl >= Z:
        return (al * bh).lower().union((ah * bh).upper())
    if bh <= Z:
        return (ah * bl).lower().union((al * bl).upper())
    lo = (al * bh).lower().min((ah * bl).lower())
    return lo.union((al * bl).upper().max((ah * bh).upper()))


def mul(a: arb, b: arb) -> arb:
    """``a * b``: arb's product when a factor is exact or accurate to :data:`ACCURATE` bits
    (or not finite), else the hull of the extreme endpoint products."""
    if a.rel_accuracy_bits() > ACCURATE or b.rel_accuracy_bits() > ACCURATE \
            or not (a.is_finite() and b.is_finite()):
        return a * b
    return _ends_product(a.lower(), a.upper(), b.lower(), b.upper())


def sq(a: arb) -> arb:
    """``a^2``: from the ends when ``a`` has one sign; the exact-zero rule when it straddles."""
    if a.rel_accuracy_bits() > ACCURATE or not a.is_finite():
        return a * a
    lo, hi = a.lower(), a.upper()
    if lo >= _ZERO:
        return (lo * lo).lower().union((hi * hi).upper())
    if hi <= _ZERO:
        return (hi * hi).lower().union((lo * lo).upper())
    return rg.sq(a)


def tanh(a: arb) -> arb:
    """Increasing: ``[tanh(lo), tanh(hi)]`` (arb's own for an accurate ball, the
    :mod:`.rigorous` rule when not finite)."""
    if a.rel_accuracy_bits() > ACCURATE:
        return a.tanh()
    if not a.is_finite():
        return rg.tanh(a)
    return a.lower().tanh().lower().union(a.upper().tanh().upper())


_ONE = arb(1)


def tanh_pair(z: arb) -> tuple[arb, arb]:
    """``(tanh z, 1 - tanh^2 z)``: arb's own for an accurate ball; else from the ends,
    ``t = [tanh lo, tanh hi]`` (increasing) and ``1 - t^2`` decreasing in ``|t|`` (its top
    is 1 where ``t`` straddles 0): the same balls as :func:`tanh` and ``1 - sq``, ~3x faster."""
    if z.rel_accuracy_bits() > ACCURATE:
        a = z.tanh()
        return a, 1 - a * a
    if not z.is_finite():
        a = rg.tanh(z)
        return a, 1 - rg.sq(a)
    tl, th = z.lower().tanh(), z.upper().tanh()
    a = tl.lower().union(th.upper())
    if tl >= _ZERO:
        return a, (1 - th * th).lower().union((1 - tl * tl).upper())
    if th <= _ZERO:
        return a, (1 - tl * tl).lower().union((1 - th * th).upper())
    return a, (1 - (tl * tl).max(th * th)).lower().union(_ONE)


def div(a: arb, b: arb) -> arb:
    """``a / b``: arb's quotient when the divisor is accurate and certainly not 0 (an
    accurate ball over ``b`` is tight: ``1/b`` hardly varies on it), else the
    :mod:`.rigorous` rule (whole if ``0 in b``)."""
    if b.rel_accuracy_bits() > ACCURATE and a.is_finite() and (b > _ZERO or b < _ZERO):
        return a / b
    return rg.div(a, b)


#: rule name -> fast rule (the other names use :data:`.rigorous.RULES`)
FAST = {"add": add, "sub": sub, "neg": neg, "twice": twice, "mul": mul, "sq": sq,
        "tanh": tanh, "div": div}


def rule(name: str):
    """The fast rule of that name, else the :mod:`.rigorous` one."""
    return FAST.get(name) or rg.RULES[name]
