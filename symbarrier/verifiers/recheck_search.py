"""The search of one re-checked condition (:mod:`.recheck`): the arb tests of a box
(:class:`Rigorous`), the stack of boxes left (:class:`Stack`) and the branch-and-prune loop
(:class:`Search`), shared by the sequential re-check and its workers
(:mod:`.recheck_parallel`).

Boxes are taken :data:`BATCH` at a time from the top of the stack and triaged in floats
(:mod:`.recheck_triage`); then box by box: the arb region test where the float one says the
box misses the region, the one arb test the floats predict to prove it (every arb form when
that one fails), else a split.  Only arb decides: a box is proved by an arb bound and
removed from the region by an arb region test.  The centre of a box that is not proved
(projected onto the band, if any) that is in the region and violates the goal in floats is
a counterexample; arb then evaluates the goal there (``rigorous``).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from flint import arb

from ..conditions.query import Query
from ..graph.arb_eval import ArbEval
from ..graph.program import compile_function
from ..interval import rigorous as rg
from ..system.enclosures_arb import NetworkArb
from . import recheck_triage as triage
from .band_range import BandRange
from .band_range_arb import BandRangeArb
from .second_order import MIN_STATES, SecondOrder

#: boxes taken from the stack at once for the float triage (:mod:`.recheck_triage`)
BATCH = 256


def _box_arb(lo, hi):
    return [rg.to_arb(a, b) for a, b in zip(lo, hi)]


class Rigorous:
    """Rigorous bounds of one query: the full scalar graph, or, for a network controller,
    the plant graph with the network enclosed by ``arb_mat`` products (much faster); every
    program is evaluated by :class:`~symbarrier.graph.arb_eval.ArbEval` (arb balls in and
    out, fast rules, only the rows needed)."""

    def __init__(self, query: Query) -> None:
        self.q = query
        self.net = None
        if query.factor is not None:
            self.net = NetworkArb(query.factor)
            self.gg = compile_function(query.goal_and_gradient_factored())
            self.g = compile_function(query.goal_xu())
        else:
            self.gg = compile_function(query.goal_and_gradient())
            self.g = compile_function(query.goal())
        band = query.band()
        self.band = compile_function(band) if band is not None else None
        self.gg_eval = ArbEval.of(self.gg, checks="jumps")
        self.g_eval = ArbEval.of(self.g)
        self.band_eval = ArbEval.of(self.band) if self.band is not None else None
        self._second: list = []
        self._band_range: list = []

    def second(self) -> SecondOrder | None:
        """The second-order test in arb (:meth:`SecondOrder.proves_arb`), built on first use."""
        if not self._second:
            self._second.append(SecondOrder.of(self.q))
        return self._second[0]

    def band_range(self) -> BandRange | None:
        """The float band range test (as the verifier's, :mod:`.band_range`: queries with a
        band and at least :data:`~.second_order.MIN_STATES` states), built on first use with
        its arb twin (:meth:`band_range_arb`, which shares its program)."""
        if not self._band_range:
            test = BandRange.of(self.q, MIN_STATES)
            self._band_range.append(test)
            self._band_range.append(None if test is None else BandRangeArb(test, self.q))
        return self._band_range[0]

    def band_range_arb(self) -> BandRangeArb | None:
        """The arb band range test (:mod:`.band_range_arb`), or ``None`` where there is none."""
        return None if self.band_range() is None else self._band_range[1]

    def outside_region(self, lo, hi, band_y=None) -> bool:
        """The arb region test: the box certainly misses a set, or the band is certainly
        nonzero on it (its naive ball, then the arb band range test, :mod:`.band_range_arb`,
        with the float hint ``band_y`` of its expansion point)."""
        for s in self.q.include:
            if s.classify_rigorous(lo, hi)[1]:
                return True
        for s in self.q.exclude:
            if s.classify_rigorous(lo, hi)[0]:
                return True
        if self.band_eval is not None:
            b = self.band_eval([_box_arb(lo, hi)])[0][0][0]
            if bool(b > 0) or bool(b < 0):
                return True
            test = self.band_range_arb()
            if test is not None:
                return test.misses(lo, hi, band_y)
        return False

    def _goal_and_gradient(self, box):
        """``(goal, grad, jump)``: balls over the box (arbs), and whether a discontinuity of
        the goal may lie in it (then the mean-value form is invalid)."""
        if self.net is None:
            (g, J), jump = self.gg_eval([box])
            return g[0], J, jump
        u, Ju, y_jump = self.net.enclose_balls(box)
        m, n = len(u), len(box)
        ju = [Ju[k][i] for i in range(n) for k in range(m)]   # column-major
        (g, J), jump = self.gg_eval([box, u, ju])
        return g[0], J, jump or y_jump

    def _goal(self, box):
        """The goal over the arb balls ``box``."""
        if self.net is None:
            return self.g_eval([box])[0][0][0]
        u, _, _ = self.net.enclose_balls(box, jacobian=False)
        return self.g_eval([box, u])[0][0][0]

    def naive(self, lo, hi) -> bool:
        """The naive form: ``goal < 0`` certain over the box."""
        return bool(self._goal(_box_arb(lo, hi)) < 0)

    def mean_value(self, lo, hi, box=None, got=None) -> bool:
        """``goal(c) + sum_i [d goal/dx_i](B) (x_i - c_i) < 0`` certain over the box (only
        where no discontinuity of the goal may lie in it)."""
        box = _box_arb(lo, hi) if box is None else box
        _, J, jump = self._goal_and_gradient(box) if got is None else got
        if jump:
            return False
        c = 0.5 * (lo + hi)
        acc = self._goal([arb(float(v)) for v in c])
        for j, x, ci in zip(J, box, c):
            acc = acc + j * (x - arb(float(ci)))
        return bool(acc < 0)

    def check(self, test: str, lo, hi, hint) -> bool:
        """The one arb test the float triage predicted (:mod:`.recheck_triage`)."""
        if test == triage.NAIVE:
            return self.naive(lo, hi)
        if test == triage.MEAN_VALUE:
            return self.mean_value(lo, hi)
        points = {triage.SECOND_C: ("c",), triage.THIRD: ("third",)}.get(test, ("x1",))
        so = self.second()
        return so is not None and so.proves_arb(lo, hi, hint, points)

    def proves(self, lo, hi, hint=None) -> bool:
        """Every arb form in turn: naive, mean-value, second-order at both points, third-order."""
        box = _box_arb(lo, hi)
        got = self._goal_and_gradient(box)
        if got[0] < 0 or self.mean_value(lo, hi, box, got):
            return True
        # the second-order test (with the region's multipliers) checks its own smoothness
        test = self.second()
        return test is not None and test.proves_arb(lo, hi, hint)

    def confirm(self, p: np.ndarray, value: float) -> tuple[tuple[float, ...], float, bool]:
        """``(point, value, rigorous)`` of a point that violates the goal in floats;
        ``rigorous``: arb says ``goal(p) >= 0`` too."""
        try:
            sure = bool(self._goal([arb(float(v)) for v in p]) >= 0)
        except (ArithmeticError, ValueError):
            sure = False
        return tuple(float(v) for v in p), value, sure


class Stack:
    """The boxes left to re-check, last in first out."""

    def __init__(self, boxes) -> None:
        self.boxes = [(np.array(lo, float), np.array(hi, float)) for lo, hi in boxes]

    def __len__(self) -> int:
        return len(self.boxes)

    def pop_batch(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        batch = [self.boxes.pop() for _ in range(min(k, len(self.boxes)))]
        return np.array([b[0] for b in batch]), np.array([b[1] for b in batch])

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if not self.boxes:
            return np.zeros((0, n)), np.zeros((0, n))
        return np.array([b[0] for b in self.boxes]), np.array([b[1] for b in self.boxes])

    def split(self, lo, hi, sens, scale) -> None:
        """Bisect along the largest ``|J_i| w_i`` (the largest relative width if none)."""
        width = hi - lo
        score = np.where(np.isfinite(sens) & (sens.max() > 0), sens, width / scale)
        score = np.where(width > 0, score, -1)
        d = int(np.argmax(score))
        mid = 0.5 * (lo[d] + hi[d])
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[d], right_lo[d] = mid, mid
        self.boxes.append((lo, left_hi))
        self.boxes.append((right_lo, hi))


class Search:
    """The branch-and-prune loop of one condition over a :class:`Stack` (module docstring).

    :meth:`run` returns ``("proved",)``, ``("counterexample", point, value, rigorous)``,
    ``("undecided", message)`` or, when ``until()`` holds before a batch, ``None`` (the
    boxes not yet decided stay on the stack).  ``boxes`` counts the boxes taken."""

    def __init__(self, rig: Rigorous, tri: triage.Triage, stack: Stack, scale: np.ndarray,
                 max_boxes: int, min_width: float, deadline: float | None,
                 seconds: float | None = None, ticker=None) -> None:
        self.rig, self.tri, self.stack, self.scale = rig, tri, stack, scale
        self.max_boxes, self.min_width = max_boxes, min_width
        self.deadline, self.seconds, self.ticker = deadline, seconds, ticker
        self.boxes = 0

    @classmethod
    def of(cls, query: Query, boxes, scale: np.ndarray, **kw) -> Search:
        rig = Rigorous(query)
        return cls(rig, triage.Triage(query, rig.gg, rig.band, rig.second, rig.band_range),
                   Stack(boxes), scale, **kw)

    def run(self, until: Callable[[], bool] | None = None):
        while len(self.stack):
            if until is not None and until():
                return None
            lo_b, hi_b = self.stack.pop_batch(BATCH)
            out = self._batch(lo_b, hi_b)
            if out is not None:
                return out
        return ("proved",)

    def _batch(self, lo_b: np.ndarray, hi_b: np.ndarray):
        """One batch, box by box; a box not reached (a budget ran out) is lost with the
        search, which then ends undecided."""
        rig, tri = self.rig, self.tri
        plan = tri.plan(lo_b, hi_b)
        guess = [t is None and not out for t, out in zip(plan.test, plan.outside)]
        bad_at = dict(zip(np.flatnonzero(guess).tolist(),
                          tri.violations(lo_b[guess], hi_b[guess])))
        for i in range(len(lo_b)):
            lo, hi = lo_b[i], hi_b[i]
            self.boxes += 1
            if self.ticker is not None and self.ticker.due():
                self.ticker.tick(self.boxes, *self.stack.arrays(lo.size))
            if self.boxes > self.max_boxes:
                self.boxes -= 1
                return ("undecided", f"box budget {self.max_boxes} spent (raise --max-boxes)")
            if self.deadline is not None and time.perf_counter() > self.deadline:
                return ("undecided", f"time limit {self.seconds:.3g} s reached (raise "
                        "--seconds)")
            band_y = plan.band_y[i] if plan.band_y is not None else None
            if plan.outside[i] and rig.outside_region(lo, hi, band_y):
                continue
            test, hint = plan.test[i], plan.hint[i]
            if test is not None and rig.check(test, lo, hi, hint):
                continue
            # a wrong prediction: every arb form, except after the third-order form (the
            # floats said that no other form proves; on the cart-pole 22 of 381 such
            # retries proved, for 3.1 s of a 43 s re-check)
            tried = (test is not None and test not in (triage.TRY_X1, triage.THIRD)) \
                or plan.outside[i]
            if tried and rig.proves(lo, hi, hint):
                continue
            point = bad_at[i] if i in bad_at else tri.violations(lo[None], hi[None])[0]
            if point is not None:
                return ("counterexample", *rig.confirm(*point))
            if np.max((hi - lo) / self.scale) < self.min_width:
                if not tried and rig.proves(lo, hi, hint):
                    continue
                return ("undecided", f"cannot prove the box {lo.tolist()}..{hi.tolist()} "
                        f"(narrower than {self.min_width:g})")
            self.stack.split(lo, hi, plan.sens[i], self.scale)
        return None
