"""Test-only job functions for the batch executors, injected with ``job_fn=`` (no test hook
lives in symbarrier itself).

``hooked(hooks)`` is a picklable job function: a job whose option mapping equals one in
``hooks`` first does what the hook says (``("exit", CODE)``: ``os._exit(CODE)``, a worker that
dies under its job; ``("sleep", SECONDS)``: a slow job), then runs as usual.

``python -m tests.batch_hooks HOOKS_JSON ARGS...`` runs ``symbarrier ARGS...`` with the
hooks in every executor (for tests that must kill a whole batch process).
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time

from symbarrier.batch.worker import run_job

Hooks = list[tuple[dict, str, float]]      # (option mapping, "exit" | "sleep", value)


def _key(options: dict) -> str:
    return json.dumps(options, sort_keys=True)


def hooked_job(job: dict, table: dict[str, tuple[str, float]]) -> dict:
    action = table.get(_key(job["options"]))
    if action is not None:
        kind, value = action
        if kind == "exit":
            os._exit(int(value))
        if kind == "sleep":
            time.sleep(float(value))
    return run_job(job)


def hooked(hooks: Hooks) -> functools.partial:
    """The job function for ``hooks``: [(options, "exit" | "sleep", value), ...]."""
    return functools.partial(hooked_job, table={_key(o): (k, v) for o, k, v in hooks})


def inject(setattr_, hooks: Hooks) -> None:
    """Make ``symbarrier batch`` build executors that run ``hooked(hooks)``.

    ``setattr_``: ``monkeypatch.setattr`` (undone after the test) or ``setattr``.
    """
    import symbarrier.batch.cli as batch_cli
    make = batch_cli.make_executor

    def make_hooked(*args, **kwargs):
        executor = make(*args, **kwargs)
        executor.job_fn = hooked(hooks)
        return executor

    setattr_(batch_cli, "make_executor", make_hooked)


if __name__ == "__main__":
    from symbarrier.cli import main
    inject(setattr, [tuple(h) for h in json.loads(sys.argv[1])])
    sys.exit(main(sys.argv[2:]))
