"""Batch verification: a ``symbarrier-batch: 1`` file crosses models x seeds x option
overrides; every job runs :func:`symbarrier.api.verify` in a worker process (local pool or
Dask) and finishes as one JSON line of the results file.

>>> from symbarrier.batch import load_batch, run_batch, LocalExecutor     # doctest: +SKIP
>>> batch = load_batch("tests/data/batch_small.yaml")
>>> run = run_batch(batch, "results.jsonl", LocalExecutor(2))
>>> run.counts
{'safe': 6, 'unsafe': 0, 'unknown': 0, 'error': 0, 'timeout': 0}

Command line: ``symbarrier batch BATCH.yaml --out results.jsonl`` (see :mod:`.cli`).
Modules, bottom up: ``spec`` (batch files -> jobs), ``worker`` (the job function),
``results`` (the results file), ``local`` and ``dask_exec`` (executors), ``runner``
(:func:`run_batch`: which jobs run, and the results they leave), ``cli``.
This package imports neither CasADi nor Dask until a job runs.
"""

from .dask_exec import DaskExecutor
from .local import LocalExecutor
from .results import ResultsFile, certs_dir, read_results
from .runner import BatchRun, needs_run, run_batch
from .spec import Batch, Job, job_id, load_batch, model_fingerprint
from .worker import run_job

__all__ = ["Batch", "Job", "load_batch", "job_id", "model_fingerprint", "run_batch", "run_job",
           "read_results", "ResultsFile", "certs_dir", "LocalExecutor", "DaskExecutor",
           "BatchRun", "needs_run"]
