"""Run batch jobs on local worker processes or a Dask cluster, and write the results.

Results are a JSON-lines file, one line per finished job (see :func:`make_record`).  Only the
parent process writes it: every line is one ``os.write`` on a descriptor opened with
``O_APPEND``, followed by ``fsync``, so a crash never leaves half a line behind a complete
one; :func:`read_results` skips (and reports) a malformed line, e.g. the last line of a file
whose disk filled up.  Certificates go next to the results: ``results.certs/<id>.json``.

Executors share one job function, :func:`run_job`, and one interface,
``run(jobs, timeout, on_result)``:

* :class:`LocalExecutor` (default): N spawned worker processes, each with its own pipe.  The
  parent knows which job every worker runs and since when; a worker past its deadline is
  killed and replaced (``timeout``), a worker that dies (``os._exit``, segfault, the OOM
  killer) is recorded as ``error`` / "worker died" and replaced; the other jobs go on.
* :class:`DaskExecutor`: ``dask.distributed`` futures, on ``Client(address)`` or on a
  ``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)``.  Submissions are
  throttled to the cluster's thread count; a job's deadline starts when its task tells the
  client (a worker event) that it started; a future past its deadline is cancelled and its
  worker process ended, for its nanny to start a fresh one (a thread cannot be stopped).
  Dask is imported only inside :meth:`DaskExecutor.run` (``dask_exec.py``; the local pool is
  in ``local.py``).

Test hooks (for tests/test_batch.py only): when the environment variable
``SYMBARRIER_BATCH_TEST_HOOKS=1`` is set, batch option mappings may contain
``_test_exit: CODE`` (the worker calls ``os._exit(CODE)`` before the job: a worker that dies)
and ``_test_sleep: SECONDS`` (the worker sleeps first: a slow job).  Without the variable the
batch loader rejects these keys and :func:`run_job` refuses them.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .spec import TEST_HOOKS_ENV, TEST_OPTIONS, Batch

log = logging.getLogger(__name__)
__all__ = ["run_job", "make_record", "ResultsFile", "read_results", "certs_dir",
           "LocalExecutor", "DaskExecutor", "run_batch", "BatchRun", "DIST_MISSING"]

DIST_MISSING = ("Dask is not installed; the --dask and --scheduler executors need it: "
                "pip install 'symbarrier[dist]'")
STATUSES = ("safe", "unknown", "error", "timeout")
OnResult = Callable[[dict, dict], None]


# --------------------------------------------------------------------------- worker side
def _host() -> str:
    return socket.gethostname()


def _apply_test_hooks(options: dict) -> dict:
    hooks = {k: options[k] for k in TEST_OPTIONS if k in options}
    if not hooks:
        return options
    if not os.environ.get(TEST_HOOKS_ENV):
        raise ValueError(f"options {sorted(hooks)} are test hooks; they need "
                         f"{TEST_HOOKS_ENV}=1 in the environment")
    if "_test_sleep" in hooks:
        time.sleep(float(hooks["_test_sleep"]))
    if "_test_exit" in hooks:
        os._exit(int(hooks["_test_exit"]))
    return {k: v for k, v in options.items() if k not in TEST_OPTIONS}


def run_job(job: dict) -> dict:
    """Run one job (``Job.to_dict()``) with :func:`symbarrier.api.verify`; never raises.

    Returns the worker's outcome: ``status``, ``reason``, ``message``, ``certificate`` (the
    certificate dict, or None), ``host``, ``pid``, ``wall_s`` and ``cpu_s`` (the worker
    process's CPU time for the job).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    base = {"host": _host(), "pid": os.getpid(), "started": round(time.time(), 3)}
    try:
        options = _apply_test_hooks(dict(job["options"]))
        from ..api import verify
        cert = verify(job["model"], seed=int(job["seed"]), **options)
        out = {"status": cert.status, "reason": cert.reason, "message": cert.message,
               "certificate": cert.to_dict()}
    except Exception as err:  # noqa: BLE001  (a failing job is a result, not a crash)
        out = {"status": "error", "reason": type(err).__name__,
               "message": str(err) or type(err).__name__, "certificate": None}
    return {**base, **out, "wall_s": round(time.perf_counter() - t0, 6),
            "cpu_s": round(time.process_time() - c0, 6)}


#: imported once per worker before its first job, so that its deadline and timings are fair
WARM_UP_MODULES = ("symbarrier.api", "symbarrier.verify.registry", "symbarrier.graph.program",
                   "symbarrier.export.smt2", "scipy.sparse")


def _warm_up() -> int:
    """Import the heavy modules of a job (best effort: a missing one fails in the job)."""
    import importlib
    for name in WARM_UP_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    return os.getpid()


def _worker_main(conn) -> None:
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
    _warm_up()
    conn.send(("ready", os.getpid(), _host()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            conn.send(("result", run_job(job)))
        except (BrokenPipeError, OSError):
            return


# --------------------------------------------------------------------------- records
def certs_dir(out: str | Path) -> Path:
    """The certificate folder next to a results file: ``results.jsonl -> results.certs``."""
    out = Path(out)
    return out.with_name(out.stem + ".certs") if out.suffix else out.with_name(out.name + ".certs")


def make_record(job: dict, outcome: dict, certificate: str | None) -> dict:
    """The JSON line of one finished job."""
    cert = outcome.get("certificate") or {}
    versions = cert.get("versions")
    if not versions:
        from .. import __version__
        versions = {"symbarrier": __version__}
    return {
        "id": job["id"], "model": job["display"], "seed": job["seed"],
        "options": job["options"], "status": outcome["status"],
        "reason": outcome.get("reason"), "message": outcome.get("message"),
        "level": cert.get("level"), "iterations": cert.get("iterations"),
        "timings": cert.get("timings"), "certificate": certificate,
        "versions": versions,
        "worker": {"host": outcome.get("host"), "pid": outcome.get("pid")},
        "wall_s": outcome.get("wall_s"), "cpu_s": outcome.get("cpu_s"),
        "started": outcome.get("started"), "finished": round(time.time(), 3),
    }


def _died(detail: str, host=None, pid=None, wall=None) -> dict:
    return {"status": "error", "reason": "worker_died", "message": f"worker died ({detail})",
            "host": host, "pid": pid, "wall_s": wall, "certificate": None}


def _timed_out(timeout: float, host=None, pid=None, wall=None) -> dict:
    return {"status": "timeout", "reason": "timeout",
            "message": f"job exceeded its timeout of {timeout:g} s and was stopped",
            "host": host, "pid": pid, "wall_s": wall, "certificate": None}


class ResultsFile:
    """The results JSON-lines file: atomic appends, tolerant reads."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fd: int | None = None

    def read(self) -> tuple[list[dict], list[int]]:
        """``(records, malformed_line_numbers)``; a missing file is empty."""
        return read_results(self.path)

    def open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        size = os.fstat(self._fd).st_size
        if size:                      # a torn last line: terminate it so ours starts clean
            with open(self.path, "rb") as fh:
                fh.seek(size - 1)
                if fh.read(1) != b"\n":
                    os.write(self._fd, b"\n")

    def append(self, record: dict) -> None:
        """Write one record as one line with a single ``os.write``, then ``fsync``."""
        if self._fd is None:
            self.open()
        data = (json.dumps(record, allow_nan=True, separators=(", ", ": ")) + "\n").encode()
        written = os.write(self._fd, data)
        if written != len(data):      # never seen on a regular file; keep the line whole
            raise OSError(f"short write to {self.path} ({written} of {len(data)} bytes)")
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def read_results(path: str | Path) -> tuple[list[dict], list[int]]:
    """Read a results file: ``(records, malformed line numbers)`` (1-based)."""
    path = Path(path)
    if not path.exists():
        return [], []
    records, bad = [], []
    with open(path, "rb") as fh:
        for n, raw in enumerate(fh, 1):
            if not raw.strip():
                continue
            try:
                rec = json.loads(raw)
            except (json.JSONDecodeError, UnicodeDecodeError):
                bad.append(n)
                continue
            if isinstance(rec, dict) and isinstance(rec.get("id"), str):
                records.append(rec)
            else:
                bad.append(n)
    return records, bad


def _write_certificate(folder: Path, job_id: str, cert: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{job_id}.json"
    tmp = folder / f".{job_id}.json.tmp{os.getpid()}"
    tmp.write_text(json.dumps(cert, indent=1) + "\n")
    os.replace(tmp, target)
    return target


# --------------------------------------------------------------------------- the batch
@dataclass
class BatchRun:
    """What :func:`run_batch` did."""

    records: list[dict]               # the batch's results, in job order (old and new)
    new: int                          # jobs run now
    skipped: int                      # jobs found in the results file (--resume)
    malformed: list[int]              # malformed line numbers in the results file
    foreign: int                      # records in the file that are not jobs of this batch
    wall_s: float
    executor: str
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        return self.counts.get("error", 0) + self.counts.get("timeout", 0)


def run_batch(batch: Batch, out: str | Path, executor, *, timeout: float | None = None,
              resume: bool = False,
              on_record: Callable[[dict], None] | None = None,
              on_start: Callable[[int, list[dict]], None] | None = None) -> BatchRun:
    """Run the jobs of ``batch`` not yet in ``out`` (with ``resume``) on ``executor``.

    ``on_start(to_run, done_records)`` is called once, ``on_record(record)`` per finished job.
    Without ``resume`` a results file that already holds results is refused (ValueError).
    """
    results = ResultsFile(out)
    old, malformed = results.read()
    if old and not resume:
        raise ValueError(f"{out} already holds {len(old)} result(s); pass --resume to "
                         f"continue that batch, or choose another --out")
    ids = {j.id for j in batch.jobs}
    done = {r["id"]: r for r in old if r.get("status") in STATUSES and r["id"] in ids}
    todo = [j for j in batch.jobs if j.id not in done]
    folder = certs_dir(out)
    fresh: dict[str, dict] = {}

    def handle(job: dict, outcome: dict) -> None:
        cert_path = None
        if outcome.get("certificate"):
            target = _write_certificate(folder, job["id"], outcome["certificate"])
            cert_path = os.path.relpath(target, Path(out).parent)
        record = make_record(job, outcome, cert_path)
        results.append(record)
        fresh[job["id"]] = record
        if on_record is not None:
            on_record(record)

    if on_start is not None:
        on_start(len(todo), [done[j.id] for j in batch.jobs if j.id in done])
    t0 = time.perf_counter()
    results.open()
    try:
        executor.run([j.to_dict() for j in todo], timeout, handle)
    finally:
        results.close()
    records = [fresh.get(j.id) or done.get(j.id) for j in batch.jobs]
    records = [r for r in records if r is not None]
    counts = {s: sum(r["status"] == s for r in records) for s in STATUSES}
    return BatchRun(records=records, new=len(fresh), skipped=len(batch.jobs) - len(todo),
                    malformed=malformed, foreign=sum(r["id"] not in ids for r in old),
                    wall_s=time.perf_counter() - t0, executor=executor.describe(),
                    counts=counts)


# the executors live in their own modules; re-exported here (they import from this module)
from .dask_exec import DaskExecutor  # noqa: E402
from .local import LocalExecutor  # noqa: E402
