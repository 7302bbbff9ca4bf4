"""The default batch executor: N spawned worker processes, one pipe each (see runner.py)."""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from collections import deque
from collections.abc import Iterable
from contextlib import contextmanager
from multiprocessing.connection import wait as mp_wait

from ..errors import ExecutionError
from .worker import JobFn, OnResult, died, host, run_job, timed_out, worker_main

log = logging.getLogger(__name__)


@contextmanager
def _single_thread_env():
    """Spawned workers inherit os.environ at start: one BLAS/OpenMP thread each."""
    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in keys}
    for k in keys:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _Worker:
    def __init__(self, ctx, job_fn: JobFn) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=worker_main, args=(child, job_fn), daemon=True,
                                name="symbarrier-batch-worker")
        with _single_thread_env():
            self.proc.start()
        child.close()
        self.ready = False
        self.pid: int | None = self.proc.pid
        self.host = host()
        self.job: dict | None = None
        self.job_done: dict | None = None
        self.broken = False
        self.sent = 0.0
        self.deadline: float | None = None

    def give(self, job: dict, timeout: float | None) -> None:
        self.conn.send(job)
        self.job, self.sent = job, time.monotonic()
        self.deadline = self.sent + timeout if timeout else None

    def take(self) -> dict:
        """Mark the current job finished; it stays readable as ``job_done``."""
        self.job_done, self.job, self.deadline = self.job, None, None
        return self.job_done

    def elapsed(self) -> float:
        return round(time.monotonic() - self.sent, 6)

    def stop(self, kill: bool = False) -> None:
        if self.proc.is_alive():
            if kill:
                self.proc.kill()
            else:
                try:
                    self.conn.send(None)
                except OSError:
                    self.proc.kill()
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(5)
        self.conn.close()


class LocalExecutor:
    """N spawned worker processes that run one job at a time; broken workers are replaced.

    Parameters
    ----------
    workers : int
        Number of worker processes (default: the number of cores).
    job_fn : callable, optional
        What a worker runs per job (default :func:`~symbarrier.batch.worker.run_job`); it
        must be picklable by reference (see worker.py).  Tests inject failing jobs here.
    """

    def __init__(self, workers: int | None = None, job_fn: JobFn = run_job) -> None:
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.job_fn = job_fn

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers > 1 else ''}"

    def run(self, jobs: Iterable[dict], timeout: float | None, on_result: OnResult) -> None:
        """Run every job; ``on_result(job, outcome)`` is called in this process per job."""
        pending = deque(jobs)
        if not pending:
            return
        ctx = mp.get_context("spawn")
        pool = [_Worker(ctx, self.job_fn) for _ in range(min(self.workers, len(pending)))]
        start_failures = 0
        try:
            while pending or any(w.job is not None for w in pool):
                for w in pool:
                    if w.ready and w.job is None and pending and not w.broken:
                        job = pending.popleft()
                        try:
                            w.give(job, timeout)
                        except OSError:       # it died since it said ready: job goes back
                            pending.appendleft(job)
                            w.job, w.deadline, w.broken = None, None, True
                deadlines = [w.deadline for w in pool if w.deadline is not None]
                wait_s = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
                mp_wait([w.conn for w in pool] + [w.proc.sentinel for w in pool], wait_s)
                survivors = []
                for w in pool:
                    broken = self._poll(w, on_result) or w.broken
                    if not broken and w.deadline is not None and time.monotonic() >= w.deadline:
                        wall = w.elapsed()
                        w.stop(kill=True)
                        w.take()
                        on_result(w.job_done, timed_out(timeout, w.host, w.pid, wall))
                        broken = True
                    if not broken:
                        survivors.append(w)
                        continue
                    if not w.ready:
                        start_failures += 1
                        if start_failures >= 3:
                            raise ExecutionError(
                                f"batch worker processes die at start-up (exit code "
                                f"{w.proc.exitcode}); run `python -c 'import symbarrier.api'`"
                                f" to see why")
                    w.stop(kill=True)
                    if pending:
                        survivors.append(_Worker(ctx, self.job_fn))
                pool = survivors
        finally:
            for w in pool:
                w.stop(kill=w.job is not None or not w.ready)

    @staticmethod
    def _poll(w: _Worker, on_result: OnResult) -> bool:
        """Read the worker's messages; True when it is dead and must be replaced."""
        try:
            while w.conn.poll():
                msg = w.conn.recv()
                if msg[0] == "ready":
                    w.ready, w.pid, w.host = True, msg[1], msg[2]
                elif msg[0] == "result" and w.job is not None:
                    on_result(w.take(), msg[1])
        except (EOFError, OSError):
            pass
        if w.proc.is_alive():
            return False
        w.proc.join(1)
        if w.job is not None:
            code = w.proc.exitcode
            how = (f"killed by signal {-code}: out of memory, or a crash" if code is not None
                   and code < 0 else f"exit code {code}")
            wall = w.elapsed()
            w.take()
            on_result(w.job_done, died(f"pid {w.pid}, {how}", w.host, w.pid, wall))
        return True


