"""The built-in sound verifier: vectorized interval branch-and-prune (registered as ``interval``).

For a :class:`~symbarrier.conditions.query.Query` "goal(x) < 0 on the region" it keeps a stack
of boxes and, a batch at a time:

1. prunes boxes that lie entirely outside the region (``include`` sets certainly missed,
   an ``exclude`` set certainly containing the box, or ``0`` outside the interval of the band);
2. bounds the goal on each box twice, by the compiled interval program (naive form) and by
   the mean-value form ``g(c) + sum_i J_i(X) (X_i - c_i)`` with the interval Jacobian
   ``J(X)``, and keeps the tighter upper bound; ``ub < 0`` proves the box.  Where a
   discontinuity of the goal may lie in the box (:mod:`symbarrier.graph.continuity`: an
   undecided comparison, ``floor`` argument spanning an integer, ``atan2`` cut ...), the
   mean-value form is invalid and only the naive bound is used;
3. evaluates the goal in floating point at the centre of every undecided box; a centre in
   the region with ``goal >= 0`` (or NaN) is a counterexample;
4. stops with ``delta-sat`` on an undecided box narrower than ``delta``, else bisects the
   side with the largest bound sensitivity ``width_i * |J_i(X)|``.

Before the search it evaluates the goal at random points of the region: a violation there is
a real counterexample found for the price of one vectorized evaluation.
"""

from __future__ import annotations

import time

import numpy as np

from ..conditions.query import Query
from ..model.spec import VerifierBudget
from ..verdicts import Verdict
from .base import QueryResult, Verifier
from .progress import ProgressHook
from .search import _Compiled, _Search


class BranchAndPrune(Verifier):
    """Sound interval branch-and-prune over the CasADi graph (see module docstring)."""

    name = "interval"
    description = "built-in vectorized interval branch-and-prune (sound, outward rounded)"
    capabilities = frozenset({"band", "counterexample", "cover", "delta-sat"})

    def __init__(self, batch: int = 512, presample: int = 2048, save_cover: bool = False,
                 seed: int = 0, workers: int = 1, scheduler: str | None = None,
                 progress: ProgressHook | None = None) -> None:
        """``workers > 1`` splits each query's cover over that many local processes, or over
        Dask with ``scheduler`` (``"local"``: a LocalCluster of ``workers`` processes, else a
        scheduler address); see :mod:`symbarrier.verifiers.parallel`.  ``progress`` is
        called with a :class:`~symbarrier.verifiers.progress.ProgressInfo` on long queries
        (the library never prints)."""
        self.batch, self.presample, self.save_cover, self.seed = batch, presample, save_cover, seed
        self.workers, self.scheduler, self.progress = workers, scheduler, progress
        self._pool = None

    def close(self) -> None:
        """Stop the worker processes (or Dask client) of a parallel verifier, if started."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def check(self, query: Query, budget: VerifierBudget = VerifierBudget(), *,
              want: int = 1) -> QueryResult:
        t0 = time.perf_counter()
        comp = _Compiled(query)
        hit = self._presample(comp, want)
        if hit is not None:
            return QueryResult(query.name, Verdict.COUNTEREXAMPLE, 0, time.perf_counter() - t0,
                               hit[0], hit[1], verifier=self.name,
                               message="found by sampling the region")
        if self.workers > 1 or self.scheduler is not None:
            from .parallel import ParallelSearch
            return ParallelSearch(self, comp, budget, want, t0).run()
        return _Search(self, comp, budget, want, t0).run()

    def _presample(self, comp: _Compiled, want: int):
        if self.presample <= 0 or comp.band is not None:
            return None
        rng = np.random.default_rng(self.seed)
        # fewer points for huge graphs: the presample should cost less than a search step
        size = comp.program.n_rows if comp.factor is not None else comp.goal.n_instructions()
        count = int(min(self.presample, max(128, 4e8 / max(size, 1))))
        pts = []
        for lo, hi in comp.query.search:
            pts.append(rng.uniform(lo, hi, size=(count // len(comp.query.search) + 1,
                                                 lo.size)))
        X = np.concatenate(pts)
        X = X[comp.query.in_sets(X)]   # the points are in the search boxes
        if not len(X):
            return None
        g = comp.point_goal(X)
        bad = ~(g < 0)
        if not bad.any():
            return None
        order = np.argsort(-np.nan_to_num(g[bad], nan=np.inf))[:want]
        return X[bad][order], g[bad][order]
