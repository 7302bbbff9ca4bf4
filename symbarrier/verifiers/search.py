"""The state of one branch-and-prune run (:class:`_Search`) and the compiled programs of a
query (:class:`_Compiled`): the algorithm of :mod:`symbarrier.verifiers.branch_and_prune`,
shared with the workers of :mod:`symbarrier.verifiers.parallel`.

``_Search`` reads from its ``owner`` only ``name``, ``batch``, ``save_cover`` and
``progress`` (the :class:`~symbarrier.verifiers.branch_and_prune.BranchAndPrune` settings).
"""


from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .. import interval as iv
from ..conditions.band import band_and_gradient, project_to_band
from ..conditions.query import Query
from ..graph.program import Program, compile_function
from ..interval.boxes import bisect as bisect_boxes
from ..model.spec import VerifierBudget
from ..verdicts import Verdict
from .band_range import BandRange
from .base import QueryResult
from .progress import Ticker
from .second_order import MIN_STATES, SecondOrder


class _Compiled:
    """The programs and point functions of one query (network kept apart when factored)."""

    def __init__(self, query: Query) -> None:
        self.query = query
        self.factor = query.factor
        if self.factor is not None:
            self.program: Program = compile_function(query.goal_and_gradient_factored())
            self.goal = query.goal_xu()
        else:
            self.program = compile_function(query.goal_and_gradient())
            self.goal = query.goal()
        band = query.band()
        self.band_f = band
        self.band: Program | None = compile_function(band) if band is not None else None
        self._band_grad: ca.Function | None = None
        self._second: list = []
        self._band_range: list = []

    def second(self) -> SecondOrder | None:
        """The second-order test (:mod:`.second_order`), built on first use."""
        if not self._second:
            self._second.append(SecondOrder.of(self.query))
        return self._second[0]

    def band_range(self) -> BandRange | None:
        """The band's second-order range test (:mod:`.band_range`, on queries with at least
        :data:`~.second_order.MIN_STATES` states), built on first use."""
        if not self._band_range:
            self._band_range.append(BandRange.of(self.query, MIN_STATES))
        return self._band_range[0]

    def band_grad(self) -> ca.Function:
        """``x -> (band, grad band)`` for the Newton projection, built on first use."""
        if self._band_grad is None:
            self._band_grad = band_and_gradient(self.query.x, self.query.band_sx)
        return self._band_grad

    def point_goal(self, X: np.ndarray) -> np.ndarray:
        if self.factor is not None:
            return np.asarray(self.goal(X.T, self.factor.point(X).T)).reshape(-1)
        return np.asarray(self.goal(X.T)).reshape(-1)

    def enclose(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray):
        """``(goal, grad)`` intervals on the boxes, the goal interval at the centres, and per
        box whether a discontinuity of the goal may lie in it (no mean-value form there)."""
        b = len(lo)
        both_lo, both_hi = np.concatenate([lo, c]).T, np.concatenate([hi, c]).T
        if self.factor is None:
            ((g_lo, g_hi), (j_lo, j_hi)), jump = self.program.interval_jumps([both_lo],
                                                                            [both_hi])
        else:
            (ulo, uhi), (Jlo, Jhi), y_jump = self.factor.enclose(lo, hi, jumps=True)
            (uclo, uchi), _ = self.factor.enclose(c, c, jacobian=False)
            n, m = lo.shape[1], ulo.shape[1]
            zeros = np.zeros((m * n, b))
            ins_lo = [both_lo, np.concatenate([ulo, uclo]).T,
                      np.concatenate([Jlo.transpose(2, 1, 0).reshape(m * n, b), zeros], axis=1)]
            ins_hi = [both_hi, np.concatenate([uhi, uchi]).T,
                      np.concatenate([Jhi.transpose(2, 1, 0).reshape(m * n, b), zeros], axis=1)]
            ((g_lo, g_hi), (j_lo, j_hi)), jump = self.program.interval_jumps(ins_lo, ins_hi)
            jump[:b] |= y_jump
        return ((g_lo[0, :b], g_hi[0, :b]), (j_lo[:, :b], j_hi[:, :b]),
                (g_lo[0, b:], g_hi[0, b:]), jump[:b])


class _Search:
    """State of one branch-and-prune run."""

    def __init__(self, owner, comp: _Compiled, budget: VerifierBudget,
                 want: int, t0: float) -> None:
        self.owner, self.comp, self.budget, self.want, self.t0 = owner, comp, budget, want, t0
        q = comp.query
        self.LO = np.array([lo for lo, _ in q.search], float)
        self.HI = np.array([hi for _, hi in q.search], float)
        span = np.max(self.HI - self.LO, axis=0)
        self.scale = np.where(span > 0, span, 1.0)
        self.boxes = 0
        self.cex: list[np.ndarray] = []
        self.cex_values: list[np.ndarray] = []
        self.cover: list[tuple] = []
        rows = max(comp.program.n_rows, 1)
        self.batch = int(np.clip(2e7 / (rows * 2), 16, self._batch_cap(owner.batch)))
        self.ticker = Ticker(owner.progress, q.name, self.LO, self.HI, self.scale, t0)

    def _batch_cap(self, batch: int) -> int:
        """``batch``, raised up to ``4 batch`` for a query with the second-order test while its
        per-box arrays stay small (:meth:`SecondOrder.batch_hint`): its cost per batch is
        mostly numpy call overhead (cart-pole: 12 % less time with 1024 boxes a batch, 16 %
        with 2048; the same boxes, as the tree does not depend on the batch)."""
        test = self.comp.second()
        if test is None:
            return batch
        return max(batch, min(4 * batch, test.batch_hint()))

    def result(self, verdict: Verdict, box=None, message: str = "") -> QueryResult:
        cover = None
        if self.owner.save_cover and verdict is Verdict.PROVED and self.cover:
            cover = {k: np.concatenate([c[i] for c in self.cover])
                     for i, k in enumerate(("lo", "hi", "bound"))}
        cex = np.concatenate(self.cex)[: self.want] if self.cex else np.zeros((0, self.LO.shape[1]))
        vals = np.concatenate(self.cex_values)[: self.want] if self.cex else np.zeros(0)
        if len(cex):
            verdict = Verdict.COUNTEREXAMPLE
        self.ticker.finish(self.boxes, 0.0 if verdict is Verdict.PROVED else None)
        return QueryResult(self.comp.query.name, verdict, self.boxes,
                           time.perf_counter() - self.t0, cex, vals, box, message,
                           self.owner.name, cover)

    def run(self, until=None) -> QueryResult | None:
        """The search; with ``until`` (a no-argument predicate, checked before each batch)
        it returns ``None`` when ``until()`` holds, leaving the undecided boxes on the stack
        (the hand-off of :mod:`symbarrier.verifiers.parallel`)."""
        while len(self.LO):
            if until is not None and until():
                return None
            if time.perf_counter() - self.t0 > self.budget.seconds:
                return self.result(Verdict.TIMEOUT, message=f"{self.budget.seconds} s spent")
            if self.boxes >= self.budget.max_boxes:
                return self.result(Verdict.UNKNOWN, message=f"{self.boxes} boxes spent")
            k = min(self.batch, len(self.LO))
            lo, hi = self.LO[-k:], self.HI[-k:]
            self.LO, self.HI = self.LO[:-k], self.HI[:-k]
            self.boxes += k
            outcome = self.step(lo, hi)
            if outcome is not None:
                return outcome
            if len(self.cex) and sum(len(c) for c in self.cex) >= self.want:
                return self.result(Verdict.COUNTEREXAMPLE)
            self.ticker.tick(self.boxes, self.LO, self.HI)
        return self.result(Verdict.PROVED)

    def found(self) -> int:
        """Counterexamples recorded so far."""
        return sum(len(c) for c in self.cex)

    def prune(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Mask of boxes that may meet the region (False = certainly outside)."""
        keep = self.comp.query.may_meet_sets(lo, hi)
        if self.comp.band is not None and keep.any():
            blo, bhi = self.comp.band.interval([lo.T], [hi.T])[0]
            keep &= (blo[0] <= 0) & (bhi[0] >= 0)
            test = self.comp.band_range()
            if test is not None and keep.any():
                k = np.flatnonzero(keep)
                keep[k] = ~test.misses(lo[k], hi[k])
        return keep

    def bound(self, lo: np.ndarray, hi: np.ndarray):
        """Upper bound of the goal on each box (min of naive and mean-value forms; the naive
        form alone where a discontinuity may lie in the box), and J."""
        c = 0.5 * (lo + hi)
        (_, naive), (j_lo, j_hi), gc, jump = self.comp.enclose(lo, hi, c)
        dx = iv.sub((lo.T, hi.T), (c.T, c.T))
        t_lo, t_hi = iv.mul((j_lo, j_hi), dx)
        acc = gc
        for i in range(lo.shape[1]):
            acc = iv.add(acc, (t_lo[i], t_hi[i]))
        ub = np.where(jump, naive, np.fmin(naive, acc[1]))
        ub = np.where(np.isnan(naive) | (np.isnan(acc[1]) & ~jump), np.inf, ub)
        sens = np.maximum(np.abs(j_lo), np.abs(j_hi)).T * (hi - lo)
        return ub, sens, c

    def second_order(self, lo: np.ndarray, hi: np.ndarray, ub: np.ndarray,
                     proved: np.ndarray) -> np.ndarray:
        """``ub`` lowered by the second-order test (:mod:`.second_order`) on the boxes the
        first-order forms did not prove (both bounds are valid, so the min is)."""
        test = self.comp.second()
        if test is None:
            return ub
        todo = np.flatnonzero(~proved)
        out = ub.copy()
        out[todo] = np.fmin(ub[todo], test.bound(lo[todo], hi[todo]))
        return out

    def step(self, lo: np.ndarray, hi: np.ndarray) -> QueryResult | None:
        keep = self.prune(lo, hi)
        lo, hi = lo[keep], hi[keep]
        if not len(lo):
            return None
        test = self.comp.second()
        if test is not None and test.mode == "chain":   # both tests from one evaluation
            ub, sens, ub2 = test.bound_first(lo, hi)
            c, ub = 0.5 * (lo + hi), np.fmin(ub, ub2)
            proved = ub < 0
        else:
            ub, sens, c = self.bound(lo, hi)
            proved = ub < 0
            if not proved.all():
                ub = self.second_order(lo, hi, ub, proved)
                proved = ub < 0
        if self.owner.save_cover and proved.any():
            self.cover.append((lo[proved], hi[proved], ub[proved]))
        lo, hi, sens, c = lo[~proved], hi[~proved], sens[~proved], c[~proved]
        if not len(lo):
            return None
        self.check_points(c)
        width = hi - lo
        small = np.max(width, axis=1) <= self.budget.delta
        if small.any() and not self.cex:
            i = int(np.flatnonzero(small)[0])
            return self.result(Verdict.DELTA_SAT, (lo[i].copy(), hi[i].copy()),
                               f"undecided box of width <= {self.budget.delta}")
        lo, hi, sens, width = lo[~small], hi[~small], sens[~small], width[~small]
        self.bisect(lo, hi, sens, width)
        return None

    def check_points(self, c: np.ndarray) -> None:
        """Record box centres in the region that violate the goal in floating point."""
        if self.comp.band is not None:
            c, on = project_to_band(self.comp.query, self.comp.band_grad(), c)
        else:
            on = np.ones(len(c), bool)
        inside = on & self.comp.query.in_sets(c)   # centres are in a search box
        if not inside.any():
            return
        g = self.comp.point_goal(c[inside])
        bad = ~(g < 0)
        if bad.any():
            self.cex.append(c[inside][bad])
            self.cex_values.append(g[bad])

    def bisect(self, lo, hi, sens, width) -> None:
        score = np.where(np.isfinite(sens), sens, 0.0)
        fallback = width / self.scale
        score = np.where(score.max(axis=1, keepdims=True) > 0, score, fallback)
        score = np.where(width > 0, score, -1.0)
        halves_lo, halves_hi = bisect_boxes(lo, hi, np.argmax(score, axis=1))
        self.LO = np.concatenate([self.LO, halves_lo])
        self.HI = np.concatenate([self.HI, halves_hi])
