"""The worker side of a batch: the job function and the outcomes of jobs that did not finish.

Both executors (``local.py``, ``dask_exec.py``) run a *job function* in their worker
processes: ``job_fn(job) -> outcome``, where ``job`` is ``Job.to_dict()`` and ``outcome`` the
dict :func:`run_job` documents.  The default is :func:`run_job`; an executor's ``job_fn``
parameter swaps it (tests use that to make a worker die or stall).  A job function must be
picklable by reference: a module-level function, or a ``functools.partial`` of one.

This module imports nothing heavy at import time; :func:`warm_up` does, in the worker.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable

__all__ = ["run_job", "JobFn", "OnResult", "died", "timed_out", "host", "warm_up",
           "worker_main", "WARM_UP_MODULES", "WORKER_DIED"]

#: ``job_fn(job) -> outcome``, run in a worker process
JobFn = Callable[[dict], dict]
#: ``on_result(job, outcome)``, called in the parent process once per finished job
OnResult = Callable[[dict, dict], None]
#: the ``reason`` of an ``error`` record whose worker process died (see runner.needs_run)
WORKER_DIED = "worker_died"


def host() -> str:
    return socket.gethostname()


def run_job(job: dict) -> dict:
    """Run one job (``Job.to_dict()``) with :func:`symbarrier.api.verify`; never raises.

    Returns the worker's outcome: ``status``, ``reason``, ``message``, ``certificate`` (the
    certificate dict, or None), ``host``, ``pid``, ``started``, ``wall_s`` and ``cpu_s``
    (the worker process's CPU time for the job).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    base = {"host": host(), "pid": os.getpid(), "started": round(time.time(), 3)}
    try:
        from ..api import verify
        cert = verify(job["model"], seed=int(job["seed"]), **dict(job["options"]))
        out = {"status": cert.status, "reason": cert.reason, "message": cert.message,
               "certificate": cert.to_dict()}
    except Exception as err:  # noqa: BLE001  (a failing job is a result, not a crash)
        out = {"status": "error", "reason": type(err).__name__,
               "message": str(err) or type(err).__name__, "certificate": None}
    return {**base, **out, "wall_s": round(time.perf_counter() - t0, 6),
            "cpu_s": round(time.process_time() - c0, 6)}


def died(detail: str, host=None, pid=None, wall=None) -> dict:
    """The outcome of a job whose worker process died under it (killed, crashed, lost)."""
    return {"status": "error", "reason": WORKER_DIED, "message": f"worker died ({detail})",
            "host": host, "pid": pid, "wall_s": wall, "certificate": None}


def timed_out(timeout: float, host=None, pid=None, wall=None) -> dict:
    """The outcome of a job stopped at its deadline."""
    return {"status": "timeout", "reason": "timeout",
            "message": f"job exceeded its timeout of {timeout:g} s and was stopped",
            "host": host, "pid": pid, "wall_s": wall, "certificate": None}


#: imported once per worker before its first job, so that its deadline and timings are fair
WARM_UP_MODULES = ("symbarrier.api", "symbarrier.verifiers.registry", "symbarrier.graph.program",
                   "symbarrier.export.printer", "scipy.sparse")


def warm_up() -> int:
    """Import the heavy modules of a job (best effort: a missing one fails in the job)."""
    import importlib
    for name in WARM_UP_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    return os.getpid()


def worker_main(conn, job_fn: JobFn = run_job) -> None:
    """Local worker loop: announce readiness, then run jobs from the pipe until ``None``."""
    import signal
    import threading
    signal.signal(signal.SIGINT, signal.SIG_IGN)       # the parent handles Ctrl-C
    parent = os.getppid()

    def orphan_watch() -> None:                        # the parent was killed: stop too
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(70)

    threading.Thread(target=orphan_watch, daemon=True, name="orphan-watch").start()
    warm_up()
    conn.send(("ready", os.getpid(), host()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            conn.send(("result", job_fn(job)))
        except (BrokenPipeError, OSError):
            return
