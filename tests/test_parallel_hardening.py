"""The split query's bookkeeping (issue 14): a dropped worker counterexample never becomes a
proof, the workers' search is the sequential loop, every proved box is the sequential
proof's box, a lost Dask worker's boxes are redone, and Dask keeps quiet on stderr."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symbarrier.conditions.query import Query
from symbarrier.model.spec import VerifierBudget
from symbarrier.verdicts import Verdict
from symbarrier.verifiers import parallel
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.progress import ProgressInfo
from symbarrier.verifiers.search import _Compiled, _Search

from .test_parallel import BUDGET, SQUARE, X, eager, ridge  # noqa: F401  (eager: a fixture)
from .verifier_corpus import tanh_feedback

ROOT = Path(__file__).resolve().parents[1]


def _sorted_cover(res) -> np.ndarray:
    """The proved leaf boxes as rows ``lo | hi``, in lexicographic order."""
    rows = np.concatenate([res.cover["lo"], res.cover["hi"]], axis=1)
    return rows[np.lexsort(rows.T[::-1])]


def _positive() -> Query:
    """``goal = 1 + (x0 + x1)/1000 > 0`` on the square: every box centre is a counterexample."""
    return Query("positive", X, 1.0 + 1e-3 * (X[0] + X[1]), (SQUARE,))


def test_dropped_worker_counterexample_ends_unknown_not_proved(eager, monkeypatch):
    """The workers find real counterexamples (every centre), so they stop splitting their
    delta-boxes; the parent's re-check is made to reject them all.  Nothing of the square was
    proved, so the query must not end proved; with the guard switched off it would."""
    monkeypatch.setattr(_Compiled, "point_goal",       # the parent only: workers are
                        lambda self, X: -np.ones(len(X)))   # forkserver children
    budget = VerifierBudget(max_boxes=10_000, seconds=60, delta=0.5)

    def run() -> object:
        v = BranchAndPrune(batch=16, presample=0, workers=2)
        try:
            return v.check(_positive(), budget)
        finally:
            v.close()

    res = run()
    assert res.verdict is Verdict.UNKNOWN, (res.verdict, res.message)
    assert "did not hold in the parent" in res.message and len(res.counterexamples) == 0
    # the situation is the one the guard is for: without it the same run says proved
    monkeypatch.setattr(parallel.ParallelSearch, "undecided_dropped",
                        property(lambda self: False, lambda self, value: None), raising=False)
    assert run().verdict is Verdict.PROVED


def _old_worker_loop(s: _Search, allowance: int, seconds: float, want: int):
    """The worker loop as it was before it became ``_Search.run`` (for the comparison)."""
    import time
    delta_box = None
    while len(s.LO) and s.boxes < allowance and time.perf_counter() - s.t0 < seconds:
        k = min(s.batch, len(s.LO))
        blo, bhi = s.LO[-k:], s.HI[-k:]
        s.LO, s.HI = s.LO[:-k], s.HI[:-k]
        s.boxes += k
        out = s.step(blo, bhi)
        if out is not None:
            delta_box = out.box
            break
        if s.found() >= want:
            break
    return delta_box


@pytest.mark.parametrize("query,allowance,delta", [
    (ridge, 16 * 7, 1e-9),          # allowance spent, boxes left
    (ridge, 10**6, 1e-9),           # decided (proved)
    (tanh_feedback, 10**6, 1e-9),   # with sets
    (_positive, 10**6, 1e-9),       # a counterexample at once
    (lambda: ridge(-1e-6), 10**6, 0.05),   # a violation along the diagonal: cex or delta
])
def test_run_task_is_the_old_worker_loop(query, allowance, delta):
    """``run_task`` (``_Search.run`` with the task's allowance as budget) leaves the same
    undecided boxes, counts and findings as the loop it replaced."""
    q = query()
    comp = _Compiled(q)
    lo = np.array([b[0] for b in q.search], float)
    hi = np.array([b[1] for b in q.search], float)
    owner = type("O", (), {"name": "interval", "batch": 16, "save_cover": True,
                           "progress": None})()
    import time
    s = _Search(owner, comp, VerifierBudget(delta=delta), 1, time.perf_counter())
    s.LO, s.HI = lo, hi
    old_delta = _old_worker_loop(s, allowance, 600.0, 1)
    key = f"test-{q.name}-{allowance}-{delta}"
    parallel._CACHE.clear()
    parallel._CACHE[key] = comp
    new = parallel.run_task(key, b"", lo, hi, allowance, 600.0, 1, delta, 16, True)
    assert new["boxes"] == s.boxes
    assert np.array_equal(new["lo"], s.LO) and np.array_equal(new["hi"], s.HI)
    old_cex = np.concatenate(s.cex) if s.cex else np.zeros((0, 2))
    assert np.array_equal(new["cex"], old_cex)
    assert (new["delta_box"] is None) == (old_delta is None)
    assert sum(len(c[0]) for c in new["cover"]) == sum(len(c[0]) for c in s.cover)


@pytest.fixture(scope="module")
def seq_and_pool():
    seq = BranchAndPrune(batch=16, presample=0, save_cover=True)
    pool = BranchAndPrune(batch=16, presample=0, workers=2, save_cover=True)
    yield seq, pool
    pool.close()


@pytest.mark.parametrize("build", [ridge, tanh_feedback], ids=["no_sets", "lie_with_sets"])
def test_every_proved_box_is_accounted_for(build, eager, seq_and_pool):
    """A split proof proves exactly the sequential proof's leaf boxes (which boxes are
    leaves does not depend on the order of the search), none twice; with no sets to prune,
    their volumes add up to the search region's."""
    seq_v, pool_v = seq_and_pool
    q = build()
    seq, par = seq_v.check(q, BUDGET), pool_v.check(q, BUDGET)
    assert seq.proved and par.proved and "2 workers" in par.message
    a, b = _sorted_cover(seq), _sorted_cover(par)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert len(np.unique(b, axis=0)) == len(b)
    vol = float(np.prod(par.cover["hi"] - par.cover["lo"], axis=1).sum())
    total = sum(float(np.prod(hi - lo)) for lo, hi in q.search)
    if build is ridge:
        assert vol == pytest.approx(total, rel=1e-12)
    else:
        assert 0 < vol < total            # X0 and U were pruned, not proved


@pytest.mark.dist
def test_dask_worker_killed_mid_query_boxes_redone(eager, monkeypatch):
    """A Dask LocalCluster worker killed while it runs a task: the task is lost
    (``allowed-failures: 0`` so that symbarrier, not Dask, redoes it), its chunk is queued
    again, and the proof is the sequential one, box for box."""
    import dask
    import distributed  # noqa: F401  (its config defaults first: set() restores to them)
    monkeypatch.setattr(parallel, "SLICE_S", 0.3)
    killed: list[int] = []

    def kill_busy(info: ProgressInfo) -> None:
        pool = v._pool
        if killed or pool is None or info.boxes == 0:
            return
        busy = pool.busy_pids()
        if busy:
            os.kill(busy[0], signal.SIGKILL)
            killed.append(busy[0])

    kill_busy.after, kill_busy.every = 0.0, 0.0
    q = ridge()
    seq = BranchAndPrune(batch=16, presample=0, save_cover=True).check(q, BUDGET)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        v = BranchAndPrune(batch=16, presample=0, workers=2, scheduler="local",
                           save_cover=True, progress=kill_busy)
        try:
            res = v.check(q, BUDGET)
        finally:
            v.close()
    assert killed, "the query ended before a busy worker could be killed"
    assert res.proved and "lost tasks redone" in res.message, res.message
    assert np.array_equal(_sorted_cover(res), _sorted_cover(seq))


QUIET_RUN = textwrap.dedent("""
    import sys
    from symbarrier import cli
    from symbarrier.verifiers import parallel
    parallel.HANDOFF_S, parallel.CHUNKS_PER_WORKER = 0.0, 1   # split even a quick query
    tasks = []
    submit = parallel.DaskPool.submit
    parallel.DaskPool.submit = lambda self, *a: (tasks.append(1), submit(self, *a))[1]
    code = cli.main(sys.argv[1:])
    print("dask tasks:", len(tasks))
    sys.exit(code)
""")


@pytest.mark.dist
def test_verify_dask_has_no_distributed_info_on_stderr():
    """``verify --dask`` logs nothing of distributed's below WARNING (it logs every worker
    start, connection and cancellation at INFO, and a closed connection with a traceback)."""
    model = ROOT / "models" / "dubins" / "dubins_tansig_10.yaml"
    out = subprocess.run([sys.executable, "-c", QUIET_RUN, "verify", str(model), "--dask",
                          "--workers", "2"], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    tasks = int(out.stdout.rsplit("dask tasks:", 1)[1])
    assert "SAFE" in out.stdout and tasks > 0            # the queries were split over Dask
    assert "distributed" not in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_the_box_budget_is_shared_between_the_workers(eager, monkeypatch):
    """At the hand-off both workers are free: each task gets half of the boxes left (before
    the fix the first got all of them and the second one batch, so one worker did the
    query); the query still ends on the budget, counted over all workers."""
    given: list[int] = []
    submit = parallel.LocalPool.submit

    def record(self, key, source, lo, hi, allowance, *rest):
        given.append(allowance)
        return submit(self, key, source, lo, hi, allowance, *rest)

    monkeypatch.setattr(parallel.LocalPool, "submit", record)
    boxes_at_handoff: list[int] = []
    handoff = parallel.ParallelSearch._handoff

    def spy(self) -> bool:
        ready = handoff(self)
        if ready:
            boxes_at_handoff.append(self.s.boxes)
        return ready

    monkeypatch.setattr(parallel.ParallelSearch, "_handoff", spy)
    v = BranchAndPrune(batch=16, presample=0, workers=2)
    try:
        res = v.check(ridge(1e-9), VerifierBudget(max_boxes=3000, seconds=60))
    finally:
        v.close()
    assert res.verdict is Verdict.UNKNOWN and res.boxes >= 3000
    left = 3000 - boxes_at_handoff[0]
    assert given[:2] == [left // 2, left - left // 2]


def test_local_workers_use_one_blas_thread_and_the_parent_env_is_kept():
    """N local workers with numpy's default BLAS threads would oversubscribe the cores; the
    forkserver is started with the thread counts at 1 unless the user set them."""
    before = {k: os.environ.get(k) for k in parallel.BLAS_THREADS}
    pool = parallel.LocalPool(2)
    try:
        seen = {k: pool.pool.submit(os.getenv, k).result() for k in parallel.BLAS_THREADS}
    finally:
        pool.close()
    assert seen == {k: before[k] or "1" for k in parallel.BLAS_THREADS}
    assert {k: os.environ.get(k) for k in parallel.BLAS_THREADS} == before
