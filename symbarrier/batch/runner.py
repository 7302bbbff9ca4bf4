"""Run the jobs of a batch on an executor and keep its results file (see results.py).

Executors share one interface, ``describe()`` and ``run(jobs, timeout, on_result)``, and run
a job function (worker.py) in their worker processes:

* :class:`~symbarrier.batch.local.LocalExecutor` (default): N spawned worker processes, each
  with its own pipe.  The parent knows which job every worker runs and since when; a worker
  past its deadline is killed and replaced (``timeout``), a worker that dies (``os._exit``,
  segfault, the OOM killer) is recorded as ``error`` / ``worker_died`` and replaced; the other
  jobs go on.
* :class:`~symbarrier.batch.dask_exec.DaskExecutor`: ``dask.distributed`` futures, on
  ``Client(address)`` or on a ``LocalCluster``; Dask is imported only when it runs.

Which jobs a run starts (:func:`needs_run`).  A record whose status is a verdict (``safe``,
``unsafe``, ``unknown``, or any status other than ``error`` and ``timeout``) is *done* and
never re-run.
With ``resume``, a job runs again when it has no record (or only a malformed line), or when
its record is ``error`` with reason ``worker_died``: its worker process was killed (OOM
killer, a user, a lost node) before the job could finish, which says nothing about the job.
Other ``error`` records (the job raised) and ``timeout`` records are kept, unless
``retry_failed`` (every ``error``) or ``retry_timeouts`` (every ``timeout``) asks for them;
both imply ``resume``.  A re-run job's new record replaces its old line (results.py).

A ``safe`` or ``unsafe`` record is a claim, so resume keeps it only when its certificate
backs it (:func:`certificate_backs`): the file it names is there, reads as a certificate
with that status, and was made from the job's model file as it is now (its sha256) with the
job's seed.  Otherwise (an edited or forged results line, a deleted or edited certificate,
an edited model file) the job runs again, with a warning.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UsageError
from .results import ResultsFile, certs_dir, make_record, write_certificate
from .spec import Batch
from .worker import WORKER_DIED

__all__ = ["run_batch", "BatchRun", "needs_run", "certificate_backs", "STATUSES", "FAILED"]
log = logging.getLogger(__name__)

STATUSES = ("safe", "unsafe", "unknown", "error", "timeout")
#: statuses of a job that ran but reached no verdict
FAILED = ("error", "timeout")


def needs_run(record: dict | None, *, retry_failed: bool = False,
              retry_timeouts: bool = False) -> bool:
    """Whether ``--resume`` (with the given retry flags) runs a job whose latest record is
    ``record`` (None: no record).  The rule is in this module's docstring."""
    if record is None:
        return True
    status = record.get("status")
    if status == "error":
        return retry_failed or record.get("reason") == WORKER_DIED
    if status == "timeout":
        return retry_timeouts
    return not (isinstance(status, str) and status)        # a record without a verdict


def certificate_backs(record: dict, job, out: str | Path, model_sha: Callable[[str], str]) -> str:
    """Why a ``safe``/``unsafe`` ``record`` of ``job`` is not backed by its certificate, or
    ``""`` when it is (see the module docstring); ``model_sha(path)`` is the model's sha256
    as :func:`~symbarrier.model.loader.load_model` computes it."""
    from ..certificate import Certificate
    from ..errors import SymbarrierError
    name = record.get("certificate")
    if not isinstance(name, str) or not name:
        return "the record names no certificate file"
    path = Path(out).parent / name
    try:
        cert = Certificate.load(path)
    except (SymbarrierError, OSError) as err:
        return f"its certificate {path} cannot be read ({err})"
    if cert.status != record.get("status"):
        return f"its certificate {path} has status {cert.status!r}"
    if cert.seed != job.seed:
        return f"its certificate {path} was made with seed {cert.seed}, not {job.seed}"
    try:
        sha = model_sha(job.model)
    except (SymbarrierError, OSError) as err:
        return f"the model {job.display} cannot be read ({err})"
    if cert.model_sha256 != sha:
        return f"its certificate {path} was made from another version of {job.display}"
    return ""


def _model_sha_cache() -> Callable[[str], str]:
    from ..model.loader import load_model
    cache: dict[str, str] = {}

    def sha(path: str) -> str:
        if path not in cache:
            cache[path] = load_model(path).sha256
        return cache[path]
    return sha


def _unbacked(batch, latest: dict, out) -> set[str]:
    """Ids of jobs whose latest record claims a verdict its certificate does not back."""
    sha, bad = _model_sha_cache(), set()
    for job in batch.jobs:
        rec = latest.get(job.id)
        if rec is None or rec.get("status") not in ("safe", "unsafe"):
            continue
        why = certificate_backs(rec, job, out, sha)
        if why:
            log.warning("job %s (%s, seed %d): the %s record is not kept, %s; running it "
                        "again", job.id, job.display, job.seed, rec["status"], why)
            bad.add(job.id)
    return bad


@dataclass
class BatchRun:
    """What :func:`run_batch` did."""

    records: list[dict]               # the batch's results, in job order (old and new)
    new: int                          # jobs run now
    skipped: int                      # jobs whose record was kept (resume)
    retried: int                      # jobs run now that replaced an earlier record
    malformed: list[int]              # malformed line numbers in the results file
    foreign: int                      # records in the file that are not jobs of this batch
    wall_s: float
    executor: str
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        return sum(self.counts.get(s, 0) for s in FAILED)


def run_batch(batch: Batch, out: str | Path, executor, *, timeout: float | None = None,
              resume: bool = False, retry_failed: bool = False, retry_timeouts: bool = False,
              on_record: Callable[[dict], None] | None = None,
              on_start: Callable[[int, list[dict]], None] | None = None) -> BatchRun:
    """Run the jobs of ``batch`` that :func:`needs_run` selects on ``executor``.

    ``on_start(to_run, kept_records)`` is called once, ``on_record(record)`` per finished job.
    Without ``resume`` (or a retry flag, which implies it) a results file that already holds
    results is refused (UsageError).  When the run ends, even by an exception, the records of
    re-run jobs replace their old lines (:meth:`ResultsFile.settle`).
    """
    resume = resume or retry_failed or retry_timeouts
    results = ResultsFile(out)
    _refuse_to_mix(results, resume)   # before the lock, which creates the certificate folder
    results.lock()
    try:
        return _run_locked(batch, out, results, executor, timeout, resume, retry_failed,
                           retry_timeouts, on_record, on_start)
    finally:
        results.unlock()


def _refuse_to_mix(results: ResultsFile, resume: bool) -> None:
    if not resume:
        old, _ = results.read()
        if old:
            raise UsageError(f"{results.path} already holds {len(old)} result(s); pass "
                             f"--resume to continue that batch, or choose another --out")


def _run_locked(batch, out, results, executor, timeout, resume, retry_failed, retry_timeouts,
                on_record, on_start) -> BatchRun:
    _refuse_to_mix(results, resume)
    old, malformed = results.read()
    ids = {j.id for j in batch.jobs}
    latest = {r["id"]: r for r in old if r["id"] in ids}       # the last record of an id counts
    unbacked = _unbacked(batch, latest, out) if latest else set()
    todo = [j for j in batch.jobs if j.id in unbacked or needs_run(
        latest.get(j.id), retry_failed=retry_failed, retry_timeouts=retry_timeouts)]
    run_ids = {j.id for j in todo}
    kept = {i: r for i, r in latest.items() if i not in run_ids}
    folder = certs_dir(out)
    fresh: dict[str, dict] = {}

    def handle(job: dict, outcome: dict) -> None:
        cert_path = None
        if outcome.get("certificate"):
            target = write_certificate(folder, job["id"], outcome["certificate"])
            cert_path = os.path.relpath(target, Path(out).parent)
        record = make_record(job, outcome, cert_path)
        results.append(record)
        fresh[job["id"]] = record
        if on_record is not None:
            on_record(record)

    if on_start is not None:
        on_start(len(todo), [kept[j.id] for j in batch.jobs if j.id in kept])
    t0 = time.perf_counter()
    results.open()
    try:
        executor.run([j.to_dict() for j in todo], timeout, handle)
    finally:
        results.close()
        results.settle()              # also after Ctrl-C: the records so far are in place
    records = [fresh.get(j.id) or latest.get(j.id) for j in batch.jobs]
    records = [r for r in records if r is not None]
    counts = {s: sum(r["status"] == s for r in records) for s in STATUSES}
    return BatchRun(records=records, new=len(fresh), skipped=len(batch.jobs) - len(todo),
                    retried=sum(i in latest for i in fresh), malformed=malformed,
                    foreign=sum(r["id"] not in ids for r in old),
                    wall_s=time.perf_counter() - t0, executor=executor.describe(),
                    counts=counts)
