"""One branch-and-prune query split over worker processes (``verify --workers N``, Dask).

The proof stays one proof.  The parent runs the ordinary search (:class:`_Search`) until the
query has run ``HANDOFF_S`` seconds and the stack holds at least ``CHUNKS_PER_WORKER * N``
boxes (a query decided before that never starts a worker).  Then the stack is cut into
chunks, and each chunk is a *task*: a worker rebuilds the compiled query from its pickled
:class:`~symbarrier.conditions.query.Query` (CasADi SX pickled in a
``casadi.global_pickle_context``; built once per worker and query) and runs the same
``_Search.step`` on the chunk for at most ``SLICE_S`` seconds or its box allowance.  A task
returns the boxes it did not decide, which go back on the parent's queue.  So at every
moment::

    search region = proved boxes ∪ pruned boxes ∪ queued chunks ∪ chunks out at workers

and the query is proved only when the queue is empty and no task is out.  A task lost with
its worker (a local process killed, a Dask worker gone) is queued again: its chunk is redone
from scratch.  The verdict follows the sequential rules: counterexamples (re-evaluated in the
parent at float precision: ``goal >= 0`` or NaN at a point of the region) win; then an
undecided box narrower than ``delta`` (``delta-sat``); the box budget (``unknown``, counted
over all workers) and the time budget (``timeout``) stop the query.  The order in which
boxes are searched differs from the sequential run, so box counts (and which counterexample
is found first) differ; the verdict can differ only between the undecided verdicts and
a decided one, never between ``proved`` and ``counterexample``.
"""

from __future__ import annotations

import logging
import os
import pickle
import tempfile
import time
from collections import deque
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from ..errors import UsageError
from ..model.spec import VerifierBudget
from ..verdicts import Verdict
from .base import QueryResult
from .search import _Compiled, _Search

log = logging.getLogger(__name__)

HANDOFF_S = 0.25          # parent-only search time before any worker is used
CHUNKS_PER_WORKER = 4     # chunks queued per worker at the hand-off
SLICE_S = 1.0             # longest run of one task before it returns its undecided boxes
MAX_LOSSES = 20           # lost tasks per query before giving up (unknown)
DIST_MISSING = ("Dask is not installed; verify --dask and --scheduler need it: "
                "pip install 'symbarrier[dist]'")


def dumps_query(query) -> bytes:
    with ca.global_pickle_context():
        return pickle.dumps(query)


_CACHE: dict[str, Any] = {}


def _compiled(key: str, source: bytes | str):
    """The worker's ``_Compiled`` of a query (``source``: pickle bytes, or a file of them)."""
    if key not in _CACHE:
        data = source if isinstance(source, bytes) else open(source, "rb").read()
        with ca.global_unpickle_context():
            query = pickle.loads(data)
        _CACHE.clear()                       # one query at a time per worker
        _CACHE[key] = _Compiled(query)
    return _CACHE[key]


def run_task(key: str, source: bytes | str, lo: np.ndarray, hi: np.ndarray, allowance: int,
             seconds: float, want: int, delta: float, batch: int, save_cover: bool) -> dict:
    """The worker side: the ordinary search on the boxes ``lo, hi`` until they are decided,
    ``allowance`` boxes or ``seconds`` are spent, ``want`` counterexamples are found or a
    ``delta``-box is undecided; returns the undecided boxes with the findings.

    It is :meth:`_Search.run` itself, with the task's allowance as the budget: its ``unknown``
    (``allowance`` spent) and ``timeout`` (``seconds`` spent) mean "return the rest"."""
    t0, c0 = time.perf_counter(), time.process_time()
    owner = SimpleNamespace(name="interval", batch=batch, save_cover=save_cover, progress=None)
    allowance_budget = VerifierBudget(max_boxes=allowance, seconds=seconds, delta=delta)
    s = _Search(owner, _compiled(key, source), allowance_budget, want, t0)
    s.LO, s.HI = lo, hi
    out = s.run()
    delta_box = out.box if out.verdict is Verdict.DELTA_SAT else None
    cex = np.concatenate(s.cex) if s.cex else np.zeros((0, lo.shape[1]))
    return {"lo": s.LO, "hi": s.HI, "boxes": s.boxes, "cex": cex,
            "delta_box": delta_box, "cover": s.cover, "seconds": time.perf_counter() - t0,
            "cpu": time.process_time() - c0, "pid": os.getpid()}


class _Lost(Exception):
    """A task's worker is gone; its chunk must be redone."""


BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _one_blas_thread() -> Iterator[None]:
    """``BLAS_THREADS`` set to 1 in ``os.environ`` (those the user did not set) for the
    duration: processes started meanwhile load numpy with single-threaded BLAS."""
    added = [k for k in BLAS_THREADS if k not in os.environ]
    for k in added:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


class LocalPool:
    """A pool of local worker processes (``concurrent.futures``, forkserver start).

    The workers use one BLAS thread each, as Dask's nanny sets for its workers (its
    ``pre-spawn-environ``), unless the environment sets the thread counts: N workers with
    numpy's default of one BLAS thread per core would run N x cores threads.  (On the 6-state
    quadrotor's network query, 2 shared cores, a process with one BLAS thread used about a
    third of the CPU per box of one with two.)  This applies when the forkserver is started
    here, i.e. not if the process started one before.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._start()
        self._files: dict[str, str] = {}

    def _start(self) -> None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import forkserver
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([__name__])
        with _one_blas_thread():
            forkserver.ensure_running()
        self.pool = ProcessPoolExecutor(self.workers, mp_context=ctx)

    def source(self, key: str, data: bytes) -> str:
        """The query's pickle, in a temporary file the workers read once."""
        fd, path = tempfile.mkstemp(prefix="symbarrier-query-", suffix=".pkl")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        self._files[key] = path
        return path

    def release(self, key: str) -> None:
        path = self._files.pop(key, None)
        if path is not None and os.path.exists(path):
            os.unlink(path)

    def submit(self, *args):
        return self.pool.submit(run_task, *args)

    def result(self, fut) -> dict:
        from concurrent.futures.process import BrokenProcessPool
        try:
            return fut.result()
        except BrokenProcessPool as err:
            raise _Lost(str(err)) from err

    def recover(self) -> None:
        """After a lost worker: the executor is broken as a whole; start a fresh one."""
        self.pool.shutdown(wait=False, cancel_futures=True)
        self._start()

    def pids(self) -> list[int]:
        """The worker processes' ids (diagnostics and tests)."""
        return list(getattr(self.pool, "_processes", None) or {})

    def cancel(self, futures) -> None:
        for f in futures:
            f.cancel()

    def close(self, kill: bool = False) -> None:
        """Stop the workers: after their running tasks, or at once with ``kill`` (a search
        that ended on its time limit with tasks still running does not wait for them)."""
        if kill:
            for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
                proc.kill()            # SIGKILL: also a stopped or stuck worker
        self.pool.shutdown(wait=not kill, cancel_futures=True)
        for key in list(self._files):
            self.release(key)


@contextmanager
def quiet_dask_logs(level: int = logging.WARNING) -> Iterator[None]:
    """Raise the Dask loggers (``distributed``, ``distributed.*``, ``bokeh``) that are below
    ``level`` to ``level`` for the duration, unless the application logs below WARNING (the
    CLI's ``-v``: root logger level).  distributed sets its own loggers to INFO on import,
    and its records (every worker start, task cancellation, closed connection) propagate to
    the application's handlers."""
    if logging.getLogger().getEffectiveLevel() < logging.WARNING:
        yield
        return
    names = ["distributed", "bokeh"] + [n for n in list(logging.root.manager.loggerDict)
                                        if n.startswith(("distributed.", "bokeh."))]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        if logging.getLogger(n).getEffectiveLevel() < level:
            logging.getLogger(n).setLevel(level)
    try:
        yield
    finally:
        for n, old in saved.items():
            logging.getLogger(n).setLevel(old)


class DaskPool:
    """Dask futures: a LocalCluster of ``workers`` processes, or a scheduler ``address``.
    The Dask loggers stay at WARNING while the pool is open (:func:`quiet_dask_logs`)."""

    def __init__(self, workers: int, address: str | None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            raise UsageError(DIST_MISSING) from err
        self._quiet = ExitStack()
        self._quiet.enter_context(quiet_dask_logs())
        self.cluster = None
        try:
            if address is None:
                # ":0": a free port for the scheduler's HTTP server (8787 may be taken, and
                # distributed warns when it is); no dashboard
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                            processes=True, dashboard_address=":0",
                                            scheduler_kwargs={"dashboard": False},
                                            silence_logs=logging.WARNING)
                self.client = Client(self.cluster)
            else:
                try:
                    self.client = Client(address)
                except ValueError as err:                # e.g. "missing port number"
                    raise UsageError(f"scheduler {address!r}: {err}; give HOST:PORT or "
                                     "tcp://HOST:PORT", key="scheduler") from err
        except BaseException:
            if self.cluster is not None:
                self.cluster.close()
            self._quiet.close()
            raise
        self.workers = max(len(self.client.scheduler_info().get("workers", {})), 1)
        self._data: dict[str, Any] = {}

    def source(self, key: str, data: bytes):
        self._data[key] = self.client.scatter(data, broadcast=True)
        return self._data[key]

    def release(self, key: str) -> None:
        fut = self._data.pop(key, None)
        if fut is not None:
            fut.release()

    def submit(self, *args):
        return self.client.submit(run_task, *args, pure=False)

    def result(self, fut) -> dict:
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker
        try:
            return fut.result()
        except (KilledWorker, FutureCancelledError, OSError) as err:
            raise _Lost(repr(err)) from err

    def recover(self) -> None:
        pass                              # Dask replaces workers itself

    def pids(self) -> list[int]:
        """The worker processes' ids (diagnostics and tests; local workers only)."""
        return sorted(self.client.run(os.getpid).values())

    def busy_pids(self) -> list[int]:
        """The ids of the worker processes that are running a task now."""
        busy = [a for a, keys in self.client.processing().items() if keys]
        return list(self.client.run(os.getpid, workers=busy).values()) if busy else []

    def cancel(self, futures) -> None:
        self.client.cancel(list(futures))

    def close(self) -> None:
        try:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            self._quiet.close()


def make_pool(workers: int, scheduler: str | None):
    if scheduler is None:
        return LocalPool(workers)
    return DaskPool(workers, None if scheduler == "local" else scheduler)


def _chunks(lo: np.ndarray, hi: np.ndarray, pieces: int) -> list[tuple]:
    """The stack cut into at most ``pieces`` contiguous chunks (neighbouring boxes)."""
    idx = np.array_split(np.arange(len(lo)), max(1, min(pieces, len(lo))))
    return [(lo[i], hi[i]) for i in idx if len(i)]


class ParallelSearch:
    """The parent side of a split query (see module docstring)."""

    def __init__(self, owner, comp, budget: VerifierBudget, want: int, t0: float) -> None:
        self.owner, self.comp, self.budget, self.want, self.t0 = owner, comp, budget, want, t0
        self.s = _Search(owner, comp, budget, want, t0)
        self.losses = 0
        # a worker that holds a counterexample stops splitting its boxes of width <= delta
        # (as the sequential search does); if the parent then drops that counterexample,
        # those boxes were never decided, so the query can no longer be proved
        self.undecided_dropped = False
        self.n = max(owner.workers, 1)
        self.busy, self.cpu, self.tasks = 0.0, 0.0, 0   # of the finished tasks
        self.cpu_by_worker: dict[int, float] = {}      # process id -> CPU seconds in tasks

    def _handoff(self) -> bool:
        return (time.perf_counter() - self.t0 >= HANDOFF_S
                and len(self.s.LO) >= CHUNKS_PER_WORKER * self.n)

    def run(self) -> QueryResult:
        out = self.s.run(until=self._handoff)
        if out is not None:
            return out
        if self.owner._pool is None:
            self.owner._pool = make_pool(self.n, self.owner.scheduler)
        pool = self.owner._pool
        self.n = pool.workers
        key = f"{os.getpid()}-{id(self)}-{time.time_ns()}"
        source = pool.source(key, dumps_query(self.comp.query))
        running: dict = {}
        try:
            return self._loop(pool, key, source, running)
        finally:
            pool.cancel(running)
            pool.release(key)

    def _loop(self, pool, key: str, source, running: dict) -> QueryResult:
        s, budget = self.s, self.budget
        queue = deque(_chunks(s.LO, s.HI, CHUNKS_PER_WORKER * self.n))
        s.LO, s.HI = s.LO[:0], s.HI[:0]
        s.ticker.workers = self.n
        delta_box = None
        while True:
            elapsed = time.perf_counter() - self.t0
            if s.found() >= self.want:
                return self._result(Verdict.COUNTEREXAMPLE)
            if delta_box is not None:
                return self._result(Verdict.DELTA_SAT, delta_box,
                                    f"undecided box of width <= {budget.delta}")
            if not queue and not running and self.undecided_dropped and not s.cex:
                return self._result(Verdict.UNKNOWN, message="a worker's counterexample did "
                                    "not hold in the parent, and the boxes it left undecided "
                                    "were not searched")
            if not queue and not running:
                return self._result(Verdict.PROVED)
            if elapsed > budget.seconds:
                return self._result(Verdict.TIMEOUT, message=f"{budget.seconds} s spent")
            if s.boxes >= budget.max_boxes:
                return self._result(Verdict.UNKNOWN, message=f"{s.boxes} boxes spent")
            if self.losses > MAX_LOSSES:
                return self._result(Verdict.UNKNOWN, message=f"{self.losses} tasks lost "
                                    "with their workers")
            self._submit(pool, key, source, queue, running, budget.seconds - elapsed)
            done = [f for f in running if f.done()]
            if not done:
                if s.ticker.due():
                    vol = sum(s.ticker.volume(lo, hi) for lo, hi in
                              [*queue, *((c[0], c[1]) for c in running.values())])
                    s.ticker.emit(s.boxes, vol)
                time.sleep(0.005)
                continue
            for f in done:
                if f not in running:
                    continue                  # requeued after a lost worker
                lo, hi, _ = running.pop(f)
                try:
                    r = pool.result(f)
                except _Lost as err:
                    self._lost(pool, err, (lo, hi), queue, running)
                    continue
                delta_box = self._absorb(r, queue) or delta_box

    def _submit(self, pool, key, source, queue: deque, running: dict, seconds: float) -> None:
        """Start tasks on the free workers.  Each gets an equal share of the boxes the budget
        has left, less those promised to the running tasks (at least one batch): a task given
        all of it would leave the other workers one-batch tasks."""
        s, o = self.s, self.owner
        committed = s.boxes + sum(c[2] for c in running.values())
        while queue and len(running) < self.n:
            share = (self.budget.max_boxes - committed) // (self.n - len(running))
            allowance = max(share, s.batch)
            lo, hi = queue.popleft()
            fut = pool.submit(key, source, lo, hi, allowance, max(min(SLICE_S, seconds), 0.0),
                              max(self.want - s.found(), 1), self.budget.delta, o.batch,
                              o.save_cover)
            running[fut] = (lo, hi, allowance)
            committed += allowance

    def _lost(self, pool, err: Exception, chunk: tuple, queue: deque, running: dict) -> None:
        """A worker died: redo its chunk (a broken local pool loses every running task)."""
        self.losses += 1
        log.warning("a verifier worker was lost (%s); its boxes are redone", err)
        queue.appendleft(chunk)
        if isinstance(pool, LocalPool):
            for lo, hi, _ in running.values():
                queue.appendleft((lo, hi))
            running.clear()
            pool.recover()

    def _absorb(self, r: dict, queue: deque):
        """Count a finished task's boxes, queue its undecided ones, keep its counterexamples
        that hold in the parent (``goal >= 0`` or NaN at a point of the sets)."""
        s = self.s
        s.boxes += r["boxes"]
        self.busy += r["seconds"]
        self.cpu += r["cpu"]
        self.cpu_by_worker[r["pid"]] = self.cpu_by_worker.get(r["pid"], 0.0) + r["cpu"]
        self.tasks += 1
        if self.owner.save_cover:
            s.cover.extend(r["cover"])
        if len(r["lo"]):
            pieces = max(1, min(self.n, len(r["lo"]) // max(s.batch, 1)))
            queue.extend(_chunks(r["lo"], r["hi"], pieces))
        c = r["cex"]
        if len(c):
            g = self.comp.point_goal(c)
            ok = ~(g < 0) & self.comp.query.in_sets(c) & self.comp.query.in_search(c)
            if (~ok).any():
                self.undecided_dropped = True
                log.warning("%d worker counterexample(s) did not hold in the parent; dropped",
                            int((~ok).sum()))
            if ok.any():
                s.cex.append(c[ok])
                s.cex_values.append(g[ok])
        return r["delta_box"]

    def _result(self, verdict: Verdict, box=None, message: str = "") -> QueryResult:
        log.debug("%s: %d tasks, %.3f worker-seconds (%.3f CPU; most in one worker %.3f) "
                  "in %.3f s on %d workers", self.comp.query.name, self.tasks, self.busy,
                  self.cpu, max(self.cpu_by_worker.values(), default=0.0),
                  time.perf_counter() - self.t0, self.n)
        note = f"{self.n} workers" + (f", {self.losses} lost tasks redone" if self.losses
                                      else "")
        return self.s.result(verdict, box, f"{message}; {note}" if message else note)
