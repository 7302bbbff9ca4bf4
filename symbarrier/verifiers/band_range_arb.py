"""The band range test of :mod:`.band_range` in arb ball arithmetic (the re-check's region
test): a box is removed from the region of a band query only when ``b = W - l`` is proved
nonzero on all of it.

For a box ``B`` on which ``b`` is C^2 (no op of ``b``, ``b'`` or ``b''`` may fail to be C^1
in ``B``: the kink tests of :class:`~symbarrier.graph.arb_eval.ArbEval`), Taylor's theorem
with expansion points ``c`` (the centre) and ``y`` (any point of ``B``) gives on ``B``::

    b(x) <= b(c) + g(c) . d + sum_i lam_i / 2 d_i^2,     d = x - c,
    b(x) >= b(y) + g(y) . e - sum_i mu_i / 2 e_i^2,      e = x - y,

whenever ``d^T H d <= sum_i lam_i d_i^2`` and ``-e^T H e <= sum_i mu_i e_i^2`` for every
symmetric ``H`` in the arb enclosure ``[b''](B)``: the scaled Weyl bounds of
:func:`~.second_order_arb.scaled_lambdas` for ``[b'']`` and ``-[b'']``, and each side is
maximised over the box exactly per coordinate by :func:`~.second_order_arb.quadratic_bound`
(the lower bound is ``-quadratic_bound`` of ``-b`` at ``y``).  ``b > 0`` on ``B`` (the lower
bound certainly positive) or ``b < 0`` (the upper bound certainly negative) means ``B``
misses ``{b = 0}``.  Only one side can succeed, the one of the sign of ``b(c)``.

A band whose Hessian is structurally constant (``P``: the quadratic linearisation
candidates) is quadratic on every box where ``b`` is C^1, and then both bounds hold with
box-independent terms, computed ONCE per query over the hull of the search boxes: the kink
tests, the enclosure ``[P]``, the magnitudes ``|P|_ij`` (upper ends) and ``mu >= max(0,
lambda_max(-P'))`` for every symmetric ``P'`` in ``[P]`` (Weyl around the midpoints with an
arb LDL^T, :func:`~.second_order_arb.scaled_lambdas` with unit scales).  For positive
semidefinite ``P`` this certifies ``mu = 0`` when ``P`` is definite with a condition number
below ~1e9 (the margin of the Weyl centre; then the lower bound is the convexity bound
``b(x) >= b(y) + g(y) . (x - y)``, exact at the minimiser ``y``) and a tiny ``mu`` when it
is singular; no convexity is assumed, it only makes the bound tight.
The upper bound is ``b(c) + |g(c)| . r + r^T |P| r / 2`` with ``|d_i| <= r_i``.  A box
outside that hull takes the per-box path.

The derivative programs are CasADi's symbolic derivatives of the band, with constants folded
in doubles: ``ca.hessian(1e-150 (x / 1e150)^2, x)`` is exactly 0 (``2e-450`` underflows), so
``[b'']`` then encloses no Hessian of the band that arb evaluates, and the upper bound would
claim ``b < 0`` on boxes that cross the band.  :meth:`BandRangeArb.consistent` checks, once
per query at :data:`CHECKS` point pairs ``c, x`` of the hull (the centre with the corners,
then seeded random pairs), that ``b(x)`` meets ``b(c) + g(c) . d + d^T [b''](hull{c, x}) d /
2`` and ``g(x)`` meets ``g(c) + [b''] d`` (Taylor with the Lagrange remainder), up to
:data:`SLACK` times the size of the terms (the folded constants are rounded); if one does
not, the test never removes a box.  That catches a grossly wrong derivative program; an
error within rounding is covered by giving up :data:`FOLD` (2^-40) times the magnitude of
the derivative terms in both bounds (:func:`_fold_slack`): the folded constants may then be
off by that much relative to their terms.  (The mean-value and second-order forms of the
re-check and of verify trust CasADi's derivative programs without such a slack.)

What is a float hint and what decides: ``y`` (the float minimiser of the band's model, from
:meth:`.BandRange.misses_at`, clipped into the box) and the Weyl centres are floats; the box
is removed only when the arb bound is certainly of one sign.  Non-finite boxes and values
never prove (arb comparisons with NaN or infinite balls are false).
"""

from __future__ import annotations

import numpy as np
from flint import arb

from ..conditions.query import Query
from ..graph.arb_eval import ArbEval
from ..interval import rigorous as rg
from .band_range import BandRange
from .second_order_arb import quadratic_bound, scaled_lambdas

#: point pairs of :meth:`BandRangeArb.consistent` (up to 8 corners, then random pairs)
CHECKS = 16
#: relative disagreement of :meth:`BandRangeArb.consistent` taken as rounding of constants
SLACK = 1e-8
#: relative error allowed to the constants CasADi folded in doubles in the derivative
#: programs (2^-40: about 8 000 rounded operations): both bounds give up ``FOLD`` times the
#: magnitude of their derivative terms (:func:`_fold_slack`)
FOLD = 2.0 ** -40


def _square(flat: list, n: int) -> list[list]:
    return [list(flat[i * n:(i + 1) * n]) for i in range(n)]


def _neg(H: list[list]) -> list[list]:
    return [[-e for e in row] for row in H]


def _fold_slack(g: list, Habs: list[list], lo, hi, x0) -> arb:
    """``FOLD (sum_i |g_i| r_i + r^T |H| r / 2)`` with ``r_i >= |x_i - x0_i|`` on the box: the
    most that derivative programs whose folded constants are off by a relative ``FOLD`` can
    move a second-order bound expanded at ``x0`` (found by review: ``(0.7 x)^2`` has the
    folded Hessian 0.98, 4.4e-18 below ``2 * 0.7^2``, and a box that the band crosses by
    1.1e-18 was removed)."""
    r = [(arb(float(h)) - arb(float(m))).abs_upper().max(
        (arb(float(m)) - arb(float(l))).abs_upper()) for l, h, m in zip(lo, hi, x0)]
    n = len(r)
    total = sum((g[i].abs_upper() * r[i] for i in range(n)), arb(0))
    for i in range(n):
        total = total + sum((Habs[i][j] * r[j] for j in range(n)), arb(0)) * r[i] / 2
    return (total * FOLD).abs_upper()


class BandRangeArb:
    """The arb twin of one query's :class:`~.band_range.BandRange` (module docstring)."""

    def __init__(self, test: BandRange, query: Query) -> None:
        self.t, self.n = test, test.n
        self.point = ArbEval.of(test.program, [0, 1])                # b, b' at a point
        self.box = ArbEval.of(test.program, [2], checks="kinks")     # b'' over a box
        lo = np.min([a for a, _ in query.search], axis=0).astype(float)
        hi = np.max([b for _, b in query.search], axis=0).astype(float)
        self.ok = self.consistent(lo, hi)
        self.constant = self._constant(lo, hi) if (test.constant and self.ok) else None

    def consistent(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Whether the derivative programs agree with the band at :data:`CHECKS` point pairs
        of the box ``[lo, hi]`` (module docstring); pairs whose hull may hold a kink or gives
        non-finite balls are skipped.  False for a box with a non-finite end."""
        n = self.n
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return False
        rng = np.random.default_rng(0)
        c = np.clip(0.5 * lo + 0.5 * hi, lo, hi)
        corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T[:8]
        pairs = [(c, np.where(k == 0, lo, hi)) for k in corners]
        while len(pairs) < CHECKS:
            pairs.append(tuple(np.clip(rng.uniform(lo, hi, (2, n)), lo, hi)))
        for a, b in pairs:
            H = self._box_hessian(np.minimum(a, b), np.maximum(a, b))
            (ba, ga), _ = self.point([[arb(float(v)) for v in a]])
            (bb, gb), _ = self.point([[arb(float(v)) for v in b]])
            if H is None:
                continue
            d = [arb(float(v)) - arb(float(u)) for u, v in zip(a, b)]
            Hd = [sum((H[i][j] * d[j] for j in range(n)), arb(0)) for i in range(n)]
            Hd_abs = [sum((H[i][j].abs_upper() * d[j].abs_upper() for j in range(n)), arb(0))
                      for i in range(n)]
            value = ba[0] + sum((ga[i] * d[i] + Hd[i] * d[i] / 2 for i in range(n)), arb(0))
            size = ba[0].abs_upper() + sum((ga[i].abs_upper() * d[i].abs_upper() + Hd_abs[i]
                                            * d[i].abs_upper() / 2 for i in range(n)), arb(0))
            # the folded constants are rounded: agreement within SLACK of the terms' size
            tests = [(value, bb[0], size)] + [(ga[i] + Hd[i], gb[i], ga[i].abs_upper()
                                               + Hd_abs[i]) for i in range(n)]
            if not all(u.is_finite() and v.is_finite() and w.is_finite() for u, v, w in tests):
                continue
            if not all((u - v).abs_lower() <= SLACK * w for u, v, w in tests):
                return False
        return True

    def _constant(self, lo: np.ndarray, hi: np.ndarray):
        """``(lo, hi, mu, |P|)`` for a structurally constant band Hessian on the hull
        ``[lo, hi]`` of the search boxes, or ``None`` (a kink may lie in the hull, an entry
        is not finite, or ``mu`` is not certified); ``mu`` and ``|P|`` are exact arbs."""
        n = self.n
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return None
        outs, bad = self.box([[rg.to_arb(a, b) for a, b in zip(lo, hi)]])
        P = _square(outs[0], n)
        if bad or not all(e.is_finite() for row in P for e in row):
            return None
        unit = np.ones(n)
        with np.errstate(all="ignore"):                # huge entries: not certified
            mu = scaled_lambdas(_neg(P), -unit, unit)    # s = 1: mu >= lambda_max(-P')
        if mu is None:
            return None
        mu0 = mu[0].max(arb(0))
        Pabs = [[e.abs_upper() for e in row] for row in P]
        return lo, hi, mu0, Pabs

    def misses(self, lo: np.ndarray, hi: np.ndarray, y: np.ndarray | None = None) -> bool:
        """True only when ``b`` is proved nonzero on the whole box ``[lo, hi]`` (1-D double
        arrays); ``y``: the float hint of the lower bound's expansion point (any value, or
        ``None``: computed here by the float test)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        finite = np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)
        if not (self.ok and finite):
            return False
        c = np.clip(0.5 * lo + 0.5 * hi, lo, hi)
        (bc, gc), _ = self.point([[arb(float(v)) for v in c]])
        bc = bc[0]
        if not bc.is_finite():
            return False
        if bc > 0:                      # only the lower bound can prove
            if y is None:
                with np.errstate(all="ignore"):
                    y = self.t.misses_at(lo[None], hi[None])[1][0]
            y = np.asarray(y, float).reshape(-1)
            if y.shape != lo.shape or not np.all(np.isfinite(y)):
                y = c
            return bool(self._lower(lo, hi, np.clip(y, lo, hi)) > 0)
        if bc < 0:
            return bool(self._upper(lo, hi, c, bc, gc) < 0)
        return False

    def _inside_hull(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        k = self.constant
        return k is not None and bool(np.all(lo >= k[0]) and np.all(hi <= k[1]))

    def _box_hessian(self, lo: np.ndarray, hi: np.ndarray) -> list[list] | None:
        """``[b''](B)`` as a ball matrix, or ``None`` when a kink may lie in the box."""
        outs, bad = self.box([[rg.to_arb(a, b) for a, b in zip(lo, hi)]])
        return None if bad else _square(outs[0], self.n)

    def _lower(self, lo: np.ndarray, hi: np.ndarray, y: np.ndarray) -> arb:
        """A ball whose lower end bounds ``b`` below on the box (NaN where the test does not
        apply): ``-quadratic_bound`` of ``-b`` expanded at ``y`` (in the box)."""
        n = self.n
        if self._inside_hull(lo, hi):
            mu, Habs = [self.constant[2]] * n, self.constant[3]
        else:
            H = self._box_hessian(lo, hi)
            with np.errstate(all="ignore"):
                mu = None if H is None else scaled_lambdas(_neg(H), lo, hi)
            if mu is None:
                return arb("nan")
            Habs = [[e.abs_upper() for e in row] for row in H]
        (by, gy), _ = self.point([[arb(float(v)) for v in y]])
        lower = -quadratic_bound(-by[0], [-g for g in gy], lo, hi, y, mu)
        return lower - _fold_slack(gy, Habs, lo, hi, y)

    def _upper(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray, bc: arb, gc: list) -> arb:
        """A ball whose upper end bounds ``b`` above on the box (NaN where the test does not
        apply), expanded at the centre ``c``."""
        n = self.n
        if not self._inside_hull(lo, hi):
            H = self._box_hessian(lo, hi)
            with np.errstate(all="ignore"):
                lam = None if H is None else scaled_lambdas(H, lo, hi)
            if lam is None:
                return arb("nan")
            Habs = [[e.abs_upper() for e in row] for row in H]
            return quadratic_bound(bc, gc, lo, hi, c, lam) + _fold_slack(gc, Habs, lo, hi, c)
        Pabs = self.constant[3]
        # |d_i| <= r_i on the box, d = x - c
        r = [(arb(float(h)) - arb(float(m))).abs_upper().max(
            (arb(float(m)) - arb(float(l))).abs_upper()) for l, h, m in zip(lo, hi, c)]
        total = bc
        for i in range(n):
            total = total + gc[i].abs_upper() * r[i]
            row = sum((Pabs[i][j] * r[j] for j in range(n)), arb(0))
            total = total + row * r[i] / 2
        return total + _fold_slack(gc, Pabs, lo, hi, c)
