"""``recheck --workers N``: one re-checked condition split over local worker processes.

The proof stays one proof, by the accounting of ``verify --workers``
(:mod:`.parallel`): the parent runs the ordinary re-check search
(:class:`~.recheck_search.Search`) until it has run ``HANDOFF_S`` seconds and its stack
holds at least ``CHUNKS_PER_WORKER * N`` boxes (a condition decided before that never starts
a worker).  Then the stack is cut into chunks, and each chunk is a task: a worker rebuilds
the search of the condition from its pickled :class:`~symbarrier.conditions.query.Query`
(once per worker) and runs the same search on the chunk for at most ``SLICE_S`` seconds
(checked between batches, so no box of a batch is dropped).  A task returns the boxes it did
not decide, which go back on the parent's queue.  At every moment::

    search region = proved boxes ∪ boxes outside the region ∪ queued chunks ∪ chunks out

and the condition is proved only when the queue is empty and no task is out.  A task lost
with its worker is queued again (a broken local pool loses every running task: they are all
redone).  A worker's counterexample is evaluated again in the parent (floats, then arb for
``rigorous``); the box budget counts the boxes of every task, the time limit is the parent's.
"""

from __future__ import annotations

import logging
import os
import pickle
import time
from collections import deque

import casadi as ca
import numpy as np

from .parallel import LocalPool, _chunks, _Lost, dumps_query
from .recheck_search import Rigorous, Search, Stack
from .recheck_triage import Triage

log = logging.getLogger(__name__)

HANDOFF_S = 0.25          # parent-only search time before any worker is used
CHUNKS_PER_WORKER = 4     # chunks queued per worker at the hand-off
SLICE_S = 2.0             # longest run of one task before it returns its undecided boxes
MAX_LOSSES = 20           # lost tasks per condition before giving up (undecided)

_CACHE: dict = {}


def _parts(key: str, source: str) -> tuple[Rigorous, Triage]:
    """The worker's arb tests and float triage of a condition (built once per worker)."""
    if key not in _CACHE:
        with open(source, "rb") as f, ca.global_unpickle_context():
            query = pickle.load(f)
        _CACHE.clear()                       # one condition at a time per worker
        rig = Rigorous(query)
        _CACHE[key] = (rig, Triage(query, rig.gg, rig.band, rig.second, rig.band_range))
    return _CACHE[key]


def run_task(key: str, source: str, lo: np.ndarray, hi: np.ndarray, scale: np.ndarray,
             allowance: int, seconds: float, min_width: float) -> dict:
    """The worker side: the re-check search on the boxes ``lo, hi`` until they are decided,
    ``allowance`` boxes are spent or ``seconds`` have passed (then the undecided boxes are
    returned); ``out`` is the search's outcome, ``None`` when the time slice ended."""
    t0, c0 = time.perf_counter(), time.process_time()
    rig, tri = _parts(key, source)
    s = Search(rig, tri, Stack(zip(lo, hi)), scale, allowance, min_width, None)
    out = s.run(until=lambda: time.perf_counter() - t0 > seconds)
    rest_lo, rest_hi = s.stack.arrays(lo.shape[1])
    return {"out": out, "boxes": s.boxes, "lo": rest_lo, "hi": rest_hi, "pid": os.getpid(),
            "cpu": time.process_time() - c0}


class _Pool(LocalPool):
    """:class:`.parallel.LocalPool` running :func:`run_task`."""

    def submit(self, *args):
        return self.pool.submit(run_task, *args)


def run_parallel(query, scale: np.ndarray, workers: int, *, max_boxes: int,
                 min_width: float, deadline: float | None, seconds: float | None,
                 ticker=None) -> tuple[tuple, int]:
    """``(outcome, boxes)`` of the condition split over ``workers`` processes (module
    docstring); the outcome as :meth:`.recheck_search.Search.run` gives it."""
    t0 = time.perf_counter()
    search = Search.of(query, query.search, scale, max_boxes=max_boxes, min_width=min_width,
                       deadline=deadline, seconds=seconds, ticker=ticker)
    out = search.run(until=lambda: time.perf_counter() - t0 >= HANDOFF_S
                     and len(search.stack) >= CHUNKS_PER_WORKER * workers)
    if out is not None:
        return out, search.boxes
    lo, hi = search.stack.arrays(query.n)
    if ticker is not None:
        ticker.workers = workers
    queue = deque(_chunks(lo, hi, CHUNKS_PER_WORKER * workers))
    pool = _Pool(workers)
    key = f"{os.getpid()}-{id(search)}-{time.time_ns()}"
    source = pool.source(key, dumps_query(query))
    state = {"boxes": search.boxes, "losses": 0, "cpu": 0.0, "tasks": 0}
    try:
        return _loop(search, pool, key, source, queue, state, workers, scale, max_boxes,
                     min_width, deadline, seconds, ticker), state["boxes"]
    finally:
        log.debug("%s: %d tasks, %.3f CPU seconds in the workers, %.3f s in all",
                  query.name, state["tasks"], state["cpu"], time.perf_counter() - t0)
        pool.close(kill=bool(state.get("running")))   # the limit is not waited out


def _loop(search: Search, pool: _Pool, key, source, queue: deque, state: dict, workers: int,
          scale, max_boxes, min_width, deadline, seconds, ticker) -> tuple:
    running: dict = {}
    state["running"] = running           # still running when the loop returns: killed
    while queue or running:
        late = deadline is not None and time.perf_counter() > deadline
        if late and not any(f.done() for f in running):     # finished tasks count first
            return ("undecided", f"time limit {seconds:.3g} s reached (raise --seconds)")
        if state["boxes"] >= max_boxes:
            return ("undecided", f"box budget {max_boxes} spent (raise --max-boxes)")
        if state["losses"] > MAX_LOSSES:
            return ("undecided", f"{state['losses']} tasks lost with their workers")
        while queue and len(running) < workers and not late:
            lo, hi = queue.popleft()
            left = max(max_boxes - state["boxes"], 1)
            running[pool.submit(key, source, lo, hi, scale, left, SLICE_S, min_width)] = (lo, hi)
        done = [f for f in running if f.done()]
        if not done:
            if ticker is not None and ticker.due():
                ticker.emit(state["boxes"], sum(ticker.volume(a, b) for a, b in
                                                [*queue, *running.values()]))
            time.sleep(0.005)
            continue
        for f in done:
            if f not in running:
                continue                      # requeued after a lost worker
            chunk = running.pop(f)
            try:
                r = pool.result(f)
            except _Lost as err:
                state["losses"] += 1
                log.warning("a recheck worker was lost (%s); its boxes are redone", err)
                queue.appendleft(chunk)
                queue.extendleft(running.values())
                running.clear()
                pool.recover()
                break
            state["boxes"] += r["boxes"]
            state["cpu"] += r["cpu"]
            state["tasks"] += 1
            out = r["out"]
            if out is not None and out[0] == "counterexample":
                return _parent_check(search, out)
            if out is not None and out[0] == "undecided":     # a narrow box, or the budget
                return (("undecided", f"box budget {max_boxes} spent (raise --max-boxes)")
                        if out[1].startswith("box budget") else out)
            if len(r["lo"]):
                pieces = max(1, min(workers, len(r["lo"]) // 64))
                queue.extend(_chunks(r["lo"], r["hi"], pieces))
    return ("proved",)


def _parent_check(search: Search, out: tuple) -> tuple:
    """A worker's counterexample, evaluated again here: in the region and ``goal >= 0``
    (or NaN) in floats, then arb for ``rigorous``; else undecided."""
    p = np.array(out[1], float)
    q = search.tri.q
    with np.errstate(all="ignore"):
        g = float(np.asarray(search.tri.goal(p)).ravel()[0])
    if not (q.in_search(p[None])[0] and q.in_sets(p[None])[0]) or g < 0:
        return ("undecided", "a worker's counterexample did not hold in the parent")
    return ("counterexample", *search.rig.confirm(p, g))
