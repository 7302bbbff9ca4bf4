"""The Dask executor of batch jobs (``--dask`` / ``--scheduler``; see runner.py).

Dask is imported only inside :meth:`DaskExecutor.run`.
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Iterable
from typing import Any

from ..errors import UsageError
from .worker import JobFn, OnResult, died, run_job, timed_out, warm_up

log = logging.getLogger(__name__)


START_TOPIC = "symbarrier-batch-start"
DIST_MISSING = ("Dask is not installed; the --dask and --scheduler executors need it: "
                "pip install 'symbarrier[dist]'")


def _dask_job(job: dict, job_fn: JobFn = run_job) -> dict:
    """The Dask task: warm up, tell the client the job starts now, run it."""
    warm_up()                        # a no-op once done; a restarted worker pays it here
    try:
        from distributed import get_worker
        get_worker().log_event(START_TOPIC, {"id": job["id"], "attempt": job["attempt"]})
    except Exception:  # noqa: BLE001  (no start event: the client's fallback deadline applies)
        pass
    return job_fn(job)


async def _exit_worker() -> None:
    """Run on a Dask worker's event loop (not its busy task thread): end the process, so
    that its nanny starts a fresh one.  A coroutine, as ``Client.run(wait=False)`` needs."""
    os._exit(75)


def _quiet_dask_logs():
    """Dask logs every worker start, restart and cancellation at INFO/WARNING: keep them out
    of the progress line unless symbarrier runs with -v (root logger below WARNING)."""
    from ..verifiers.parallel import quiet_dask_logs
    return quiet_dask_logs(logging.CRITICAL)


class DaskExecutor:
    """Dask distributed futures: an existing scheduler, or a LocalCluster of N processes.

    Parameters
    ----------
    address : str, optional
        ``tcp://HOST:PORT`` of a running scheduler; its workers must be able to import
        symbarrier and read the model files at the same (absolute) paths.
    workers : int, optional
        Worker processes of the LocalCluster when no address is given (default: cores).
    job_fn : callable, optional
        What a task runs per job (default :func:`~symbarrier.batch.worker.run_job`); it must
        be picklable by reference and importable on the workers (see worker.py).

    A job's deadline starts when its task starts on a worker (the task sends an event);
    if that event never arrives, ``START_GRACE_S`` after submission.  A task lost with its
    worker before its start event arrived (it was queued there) is resubmitted, at most
    ``MAX_RESUBMITS`` times.  A job that kills its
    worker is ``error``/"worker died" at once on the LocalCluster (``allowed-failures: 0``);
    on an external scheduler after that scheduler's retries.
    """

    START_GRACE_S = 60.0

    def __init__(self, address: str | None = None, workers: int | None = None,
                 job_fn: JobFn = run_job) -> None:
        self.address = address
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.job_fn = job_fn

    def describe(self) -> str:
        if self.address:
            return f"Dask scheduler {self.address}"
        return f"a Dask LocalCluster of {self.workers} worker process(es)"

    def run(self, jobs: Iterable[dict], timeout: float | None, on_result: OnResult) -> None:
        from ..errors import BackendUnavailableError
        try:
            import dask
            import distributed
        except ImportError as err:
            raise BackendUnavailableError(DIST_MISSING) from err
        pending = deque(jobs)
        if not pending:
            return
        with _quiet_dask_logs():
            cluster = None
            if self.address:
                try:
                    client = distributed.Client(self.address, timeout=30)
                except ValueError as err:            # e.g. "missing port number"
                    raise UsageError(f"--scheduler {self.address!r}: {err}; give HOST:PORT "
                                     "or tcp://HOST:PORT", key="scheduler") from err
            else:
                with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                    cluster = distributed.LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.ERROR)
                client = distributed.Client(cluster)
            try:
                client.wait_for_workers(1, timeout=120)
                try:
                    client.run(warm_up)
                except Exception as err:  # noqa: BLE001
                    raise BackendUnavailableError(
                        f"the Dask workers cannot run symbarrier jobs ({type(err).__name__}: "
                        f"{err}); install symbarrier (and its dependencies) on every "
                        f"worker") from err
                self._loop(client, distributed, pending, timeout, on_result)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()

    def _loop(self, client, distributed, pending, timeout, on_result) -> None:
        started: dict[tuple[str, int], float] = {}     # (id, attempt) -> monotonic start

        def on_start(event) -> None:                  # runs on the client's event loop
            msg = event[1] if isinstance(event, tuple) else event
            started[(msg["id"], msg["attempt"])] = time.monotonic()

        client.subscribe_topic(START_TOPIC, on_start)
        running: dict[Any, tuple[dict, float]] = {}    # future -> (job, submitted)
        retries: dict[str, int] = {}                   # id -> resubmissions after a lost worker
        attempt = 0
        while pending or running:
            capacity = max(1, sum(client.nthreads().values()))
            while pending and len(running) < capacity:
                attempt += 1
                job = {**pending.popleft(), "attempt": attempt}
                fut = client.submit(_dask_job, job, self.job_fn, pure=False,
                                    key=f"symbarrier-job-{job['id']}-{attempt}")
                running[fut] = (job, time.monotonic())

            def deadline(job, submitted):
                t = started.get((job["id"], job["attempt"]))
                return (t if t is not None else submitted + self.START_GRACE_S) + timeout

            wait_s = None
            if timeout:                   # wake up at the next deadline, or soon after a start
                wait_s = min(deadline(*v) for v in running.values()) - time.monotonic()
                if any((j["id"], j["attempt"]) not in started for j, _ in running.values()):
                    wait_s = min(wait_s, 0.2)
                wait_s = max(wait_s, 0.02)
            try:
                distributed.wait(list(running), timeout=wait_s, return_when="FIRST_COMPLETED")
            except TimeoutError:
                pass
            for fut in [f for f in running if f.done()]:
                job, t0 = running.pop(fut)
                if self._lost_before_start(fut, distributed, job, started, retries):
                    retries[job["id"]] = retries.get(job["id"], 0) + 1
                    pending.appendleft(self._strip(job))   # it never ran: not its fault
                    continue
                on_result(self._strip(job), self._outcome(fut, distributed,
                                                          time.monotonic() - t0))
            if not timeout:
                continue
            now = time.monotonic()
            for fut in [f for f, v in running.items() if now >= deadline(*v)]:
                job, t0 = running.pop(fut)
                where = self._worker_of(client, fut)
                fut.cancel()
                t_start = started.get((job["id"], job["attempt"]), t0)
                on_result(self._strip(job), timed_out(timeout, where, None,
                                                       round(now - t_start, 6)))
                if where:                 # the task's thread cannot be stopped: restart it
                    self._restart(client, where)

    @staticmethod
    def _restart(client, address: str) -> None:
        """Stop a worker that is stuck in a timed-out task; its nanny starts a fresh one."""
        try:
            info = client.scheduler_info(n_workers=-1)["workers"].get(address, {})
            if not info.get("nanny"):
                log.warning("Dask worker %s has no nanny to restart it; it finishes the "
                            "timed-out job in the background", address)
                return
            client.run(_exit_worker, workers=[address], wait=False)
            t0 = time.monotonic()         # no new task may land on it before it is gone
            while address in client.scheduler_info(n_workers=-1)["workers"] \
                    and time.monotonic() - t0 < 30:
                time.sleep(0.05)
        except Exception as err:  # noqa: BLE001
            log.warning("could not restart Dask worker %s after a timeout (%s)", address, err)

    MAX_RESUBMITS = 3

    @classmethod
    def _lost_before_start(cls, fut, distributed, job, started, retries) -> bool:
        """A task that failed with ``KilledWorker`` without ever starting was only queued on
        a worker that another job killed (a worker may hold a queued task besides the running
        one): resubmit it, up to ``MAX_RESUBMITS`` times, instead of blaming it."""
        if fut.status != "error" or (job["id"], job["attempt"]) in started:
            return False
        if retries.get(job["id"], 0) >= cls.MAX_RESUBMITS:
            return False
        return isinstance(fut.exception(), distributed.KilledWorker)

    @staticmethod
    def _strip(job: dict) -> dict:
        return {k: v for k, v in job.items() if k != "attempt"}

    @staticmethod
    def _worker_of(client, fut) -> str | None:
        try:
            for addr, keys in client.processing().items():
                if fut.key in keys:
                    return addr
        except Exception:  # noqa: BLE001
            return None
        return None

    @staticmethod
    def _outcome(fut, distributed, wall: float) -> dict:
        if fut.status == "finished":
            return fut.result()
        if fut.status == "error":
            err = fut.exception()
            if isinstance(err, distributed.KilledWorker):
                last = getattr(err, "last_worker", None)
                where = getattr(last, "address", None) or str(last or "")
                return died(f"the Dask worker {where} died while running it; out of memory,"
                             f" or a crash".replace("worker  died", "worker died"),
                             where or None, None, round(wall, 6))
            return {"status": "error", "reason": type(err).__name__, "message": str(err),
                    "certificate": None, "host": None, "pid": None, "wall_s": round(wall, 6)}
        return died(f"the Dask future ended as '{fut.status}'", wall=round(wall, 6))


