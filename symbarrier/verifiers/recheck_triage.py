"""Float hints for the arb re-check (:mod:`.recheck`), a batch of boxes at a time.

The float bounds of the verifier (outward-rounded interval arithmetic over many boxes at
once: about 0.1 ms per box in batches of a few hundred) predict which arb test will prove a
box, so that arb runs that one test only: the naive form, the mean-value form, the
second-order form at the centre or at its second expansion point, or the third-order form.
A box that no float form proves is split without any arb work (in the cart-pole's Lie query
that is half of all boxes), and the float region test says which boxes are worth the arb
region test.

Nothing here decides anything: a box is proved only by an arb bound, and removed from the
region only by an arb region test (:class:`.recheck._Rigorous`).  A wrong prediction costs
time (the re-check then tries every arb form) or boxes (an arb form that would have proved
the box is not tried, and the box is split), never soundness.  The split coordinate is
chosen from the float ``|J_i| w_i`` (as the verifier does, so the re-check follows its
cover), and the centres of the boxes predicted unproved are tested as counterexamples in
one vectorised float call (:meth:`Triage.violations`).  The float region test is the
verifier's (:meth:`.search._Search.prune`: the sets, the naive band interval, then the band
range test :mod:`.band_range` on queries of at least ``MIN_STATES`` states); its arb twin
(:mod:`.band_range_arb`) runs only on the boxes it drops, with its expansion points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import interval as iv
from ..conditions.band import band_and_gradient, project_to_band
from ..conditions.query import Query

#: the float bound at the second expansion point is computed for at least this many boxes
#: at once; for fewer, the arb test at that point is tried instead (a float pass has a fixed
#: cost of ~10 ms: hi_ord_8's unsafe query re-checked in 0.65 s CPU, 1.06 s with it)
X1_FLOATS = 16
#: the arb tests, in the order the float bounds are looked at (cheapest first)
NAIVE, MEAN_VALUE, SECOND_C, SECOND_X1 = "naive", "mean-value", "second-c", "second-x1"
#: the third-order form (:meth:`.SecondOrder.third_bound`), tried after the others
THIRD = "third"
#: the second-order arb test at ``x1`` tried without a float prediction (see
#: :data:`X1_FLOATS`): when it fails, the other arb forms are not tried again
TRY_X1 = "second-x1-try"


@dataclass
class Plan:
    """Per box of a batch: ``outside`` (the float region test says it misses the region),
    ``test`` (the arb test predicted to prove it, ``None``: none), ``sens`` (``|J_i| w_i``,
    for the split), ``hint`` (the second-order ``(tau, x1, D_c, D_x1)``, or ``None``),
    ``band_y`` (the hint of the arb band range test, :meth:`Triage.outside_hints`)."""

    outside: np.ndarray
    test: list
    sens: np.ndarray
    hint: list
    #: per box, the float expansion point of the band range test's lower bound (or None)
    band_y: list | None = None


class Triage:
    """The float side of one query's re-check (programs shared with :class:`._Rigorous`)."""

    def __init__(self, query: Query, gg, band, second, band_range=None) -> None:
        """``second``: the :class:`~.second_order.SecondOrder` test, ``None``, or a
        no-argument callable that builds it on first use (a query the first-order forms
        decide never compiles its Hessian programs); ``band_range`` likewise for the float
        :class:`~.band_range.BandRange` of the band (the verifier's region test)."""
        self.q, self.gg, self.band, self._second = query, gg, band, second
        self._band_range = band_range
        self.goal = query.goal()
        self.band_grad = (band_and_gradient(query.x, query.band_sx)
                          if query.band_sx is not None else None)

    @property
    def second(self):
        if callable(self._second):
            self._second = self._second()
        return self._second

    def _first_order(self, lo, hi):
        """``(naive_ub, mean_value_ub, sens)`` on the boxes (float, as the verifier)."""
        b, n = lo.shape
        c = 0.5 * (lo + hi)
        both_lo, both_hi = np.concatenate([lo, c]).T, np.concatenate([hi, c]).T
        factor = self.q.factor
        with np.errstate(all="ignore"):
            if factor is None:
                ((g_lo, g_hi), (j_lo, j_hi)), jump = self.gg.interval_jumps([both_lo],
                                                                            [both_hi])
            else:
                (ulo, uhi), (Jlo, Jhi), y_jump = factor.enclose(lo, hi, jumps=True)
                (uclo, uchi), _ = factor.enclose(c, c, jacobian=False)
                m = ulo.shape[1]
                zeros = np.zeros((m * n, b))
                ins_lo = [both_lo, np.concatenate([ulo, uclo]).T,
                          np.concatenate([Jlo.transpose(2, 1, 0).reshape(m * n, b), zeros], 1)]
                ins_hi = [both_hi, np.concatenate([uhi, uchi]).T,
                          np.concatenate([Jhi.transpose(2, 1, 0).reshape(m * n, b), zeros], 1)]
                ((g_lo, g_hi), (j_lo, j_hi)), jump = self.gg.interval_jumps(ins_lo, ins_hi)
                jump[:b] |= y_jump
            naive = g_hi[0, :b]
            jl, jh = j_lo[:, :b], j_hi[:, :b]
            t_lo, t_hi = iv.mul((jl, jh), iv.sub((lo.T, hi.T), (c.T, c.T)))
            acc = (g_lo[0, b:], g_hi[0, b:])
            for i in range(n):
                acc = iv.add(acc, (t_lo[i], t_hi[i]))
            mv = np.where(jump[:b] | np.isnan(acc[1]), np.inf, acc[1])
            sens = np.maximum(np.abs(jl), np.abs(jh)).T * (hi - lo)
        return np.where(np.isnan(naive), np.inf, naive), mv, sens

    @property
    def band_range(self):
        if callable(self._band_range):
            self._band_range = self._band_range()
        return self._band_range

    def outside(self, lo, hi) -> np.ndarray:
        """The float region test: True where the box certainly misses the region."""
        return self.outside_hints(lo, hi)[0]

    def outside_hints(self, lo, hi) -> tuple[np.ndarray, list]:
        """``(outside, band_y)``: the float region test of the verifier (the sets, the naive
        band interval, then the band range test :meth:`.BandRange.misses_at` on the boxes
        still kept) and, per box that the range test alone drops, its expansion point (the
        hint of the arb test, :mod:`.band_range_arb`; ``None`` elsewhere)."""
        keep = self.q.may_meet_sets(lo, hi)
        band_y: list = [None] * len(lo)
        if self.band is not None and keep.any():
            with np.errstate(all="ignore"):
                blo, bhi = self.band.interval([lo.T], [hi.T])[0]
            keep &= ~((blo[0] > 0) | (bhi[0] < 0))
            test = self.band_range if keep.any() else None
            if test is not None:
                k = np.flatnonzero(keep)
                with np.errstate(all="ignore"):
                    miss, y = test.misses_at(lo[k], hi[k])
                keep[k[miss]] = False
                for i, yi in zip(k[miss], y[miss]):
                    band_y[i] = yi
        return ~keep, band_y

    def plan(self, lo: np.ndarray, hi: np.ndarray) -> Plan:
        """The predictions for the boxes ``(B, n)`` (module docstring)."""
        outside, band_y = self.outside_hints(lo, hi)
        naive, mv, sens = self._first_order(lo, hi)
        test: list = [NAIVE if a < 0 else MEAN_VALUE if b < 0 else None
                      for a, b in zip(naive, mv)]
        hint: list = [None] * len(lo)
        # the second-order floats only where needed: not on boxes the region test drops
        todo = np.flatnonzero([t is None and not out for t, out in zip(test, outside)])
        if self.second is not None and len(todo):
            ub_c, ub_x1, tau, x1, ub_3, Dc, Dx = self.second.triage(lo[todo], hi[todo],
                                                                    len(todo) >= X1_FLOATS)
            for k, i in enumerate(todo):
                hint[i] = (tau[k], x1[k], Dc[k], Dx[k])
                test[i] = (SECOND_C if ub_c[k] < 0 else TRY_X1 if ub_x1[k] == -np.inf
                           else SECOND_X1 if ub_x1[k] < 0 else THIRD if ub_3[k] < 0
                           else None)
        return Plan(outside, test, sens, hint, band_y)

    def violations(self, lo: np.ndarray, hi: np.ndarray) -> list:
        """Per box: ``(point, goal)`` when its centre (projected onto the band, if any, and
        still in the box) is in the region and ``goal >= 0`` (or NaN) there in floats, else
        ``None``."""
        out: list = [None] * len(lo)
        if not len(lo):
            return out
        c = 0.5 * (lo + hi)
        ok = np.ones(len(c), bool)
        if self.band_grad is not None:
            c, on = project_to_band(self.q, self.band_grad, c)
            ok = on & np.all((c >= lo) & (c <= hi), axis=1)
        ok &= self.q.in_search(c) & self.q.in_sets(c)
        idx = np.flatnonzero(ok)
        if len(idx):
            with np.errstate(all="ignore"):
                g = np.asarray(self.goal(c[idx].T)).reshape(-1)
            for k, i in enumerate(idx):
                if not g[k] < 0:
                    out[i] = (c[i], float(g[k]))
        return out
