"""The ``symbarrier batch`` subcommand.

    symbarrier batch BATCH.yaml --out results.jsonl [--workers N] [--dask]
                     [--scheduler tcp://HOST:PORT] [--resume] [--retry-failed]
                     [--retry-timeouts] [--timeout S] [--no-progress]

Which jobs run is :func:`symbarrier.batch.runner.needs_run` (the rule is in ``RESUME_RULE``).

Exit codes: 0 every job ran and none is unsafe, 1 some job errored or timed out (or the
worker processes could not start), 2 bad input (one line on stderr naming file and key),
3 Dask requested but not installed, 4 every job ran and some job is unsafe (a confirmed
trajectory from X0 into U, as ``verify``'s exit 4).  :func:`run` raises;
:mod:`symbarrier.exitcodes` maps.
A progress line on stderr shows jobs done / total, the safe count and the ETA; at the end a
summary table grouped by model goes to stdout.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ..exitcodes import run_command

__all__ = ["register", "run", "main", "Progress", "summary_table", "make_executor", "seeds_text"]

RESUME_RULE = (
    "Which jobs run again: a job whose record is a verdict (safe, unsafe, unknown) is done and "
    "never re-run. --resume runs the jobs with no record, and those whose worker process died "
    "under them (error, reason worker_died: killed by the OOM killer, a user or a lost "
    "node); it keeps the other error records (the job raised) and the timeout records. "
    "--retry-failed also re-runs every error record, --retry-timeouts every timeout record "
    "(with --timeout S to give them a new limit); both imply --resume. A re-run job's new "
    "record replaces its old line in --out; every other line stays byte for byte.")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``batch`` subcommand (``func=run``) to ``subparsers``."""
    p = subparsers.add_parser(
        "batch", help="run a batch of verifications (models x seeds x options) in parallel",
        description="Run every job of a `symbarrier-batch: 1` file (models x seeds x option "
                    "overrides) on local worker processes or a Dask cluster, one JSON line "
                    "per finished job in --out, certificates in <out>.certs/.  Seeds given "
                    "as 'seeds: {range: [a, b]}' are half-open, as Python's range: a, a+1, "
                    "..., b-1 ({range: [0, 3]} is the seeds 0, 1, 2).",
        epilog=RESUME_RULE)
    p.add_argument("batch", metavar="BATCH.yaml", help="the batch file")
    p.add_argument("--out", required=True, metavar="RESULTS.jsonl",
                   help="results file (JSON lines, appended atomically); an existing one "
                        "is continued only with --resume or a --retry flag")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: the number of cores)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="submit the jobs to this Dask distributed scheduler (default: "
                        "none; local processes)")
    p.add_argument("--dask", action="store_true",
                   help="run on a Dask LocalCluster of --workers processes")
    p.add_argument("--resume", action="store_true",
                   help="continue the batch in --out: run the jobs that have no record or "
                        "whose worker died; keep the other records (see below)")
    p.add_argument("--retry-failed", action="store_true",
                   help="--resume, and also re-run the jobs whose record is `error`")
    p.add_argument("--retry-timeouts", action="store_true",
                   help="--resume, and also re-run the jobs whose record is `timeout` "
                        "(give them a new limit with --timeout)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="per-job limit in seconds for the jobs run now (default: the batch "
                        "file's `timeout`, else none)")
    p.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    p.set_defaults(func=run)


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  dask: bool = False):
    """The executor the options ask for (local processes unless Dask is requested)."""
    from .dask_exec import DaskExecutor
    from .local import LocalExecutor
    if scheduler:
        return DaskExecutor(address=scheduler)
    if dask:
        return DaskExecutor(workers=workers)
    return LocalExecutor(workers)


def _hms(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    return f"{h}:{rem // 60:02d}:{rem % 60:02d}" if h else f"{rem // 60}:{rem % 60:02d}"


class Progress:
    """A one-line ``\\r`` progress bar: done / total, safe, failures, elapsed, ETA."""

    def __init__(self, stream: TextIO = sys.stderr, enabled: bool = True,
                 width: int = 24) -> None:
        self.stream, self.enabled, self.width = stream, enabled, width
        self.total = self.done = self.safe = self.failed = self.todo = 0
        self.t0 = time.monotonic()
        self._last = 0.0
        self.started = False

    def start(self, todo: int, done: Sequence[dict] = ()) -> None:
        """``todo`` jobs to run; ``done``: the records of the jobs already finished."""
        self.todo, self.total, self.done = todo, todo + len(done), len(done)
        self.safe = sum(r["status"] == "safe" for r in done)
        self.failed = sum(r["status"] in ("error", "timeout") for r in done)
        self.t0 = time.monotonic()
        self.started = True
        self.render(force=True)

    def update(self, record: dict) -> None:
        self.done += 1
        self.safe += record["status"] == "safe"
        self.failed += record["status"] in ("error", "timeout")
        self.render(force=self.done == self.total)

    def render(self, force: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (not force and now - self._last < 0.1):
            return
        self._last = now
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(frac * self.width) + "." * (self.width - int(frac * self.width))
        ran = self.done - (self.total - self.todo)
        elapsed = now - self.t0
        eta = _hms(elapsed / ran * (self.total - self.done)) if ran > 0 else "?"
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} jobs, {self.safe} safe, "
                          f"{self.failed} failed, elapsed {_hms(elapsed)}, ETA {eta}  ")
        self.stream.flush()

    def finish(self) -> None:
        if self.enabled and self.started:
            if self.done != self.total:       # interrupted: show where it stopped
                self.render(force=True)
            self.stream.write("\n")
            self.stream.flush()


def _total_s(record: dict) -> float | None:
    t = record.get("timings") or {}
    return t.get("total_s", record.get("wall_s"))


def summary_table(records: Sequence[dict]) -> str:
    """Jobs, safe, success rate and min/median/max total time, grouped by model."""
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(str(r.get("model") or "(no model in the record)"), []).append(r)
    head = ("model", "jobs", "safe", "unsafe", "unknown", "error", "timeout", "success",
            "min s", "median s", "max s")
    rows = []
    for model, recs in groups.items():
        times = [t for t in (_total_s(r) for r in recs
                             if r["status"] in ("safe", "unsafe", "unknown"))
                 if t is not None]
        n = len(recs)
        count = {s: sum(r["status"] == s for r in recs)
                 for s in ("safe", "unsafe", "unknown", "error", "timeout")}
        stats = (f"{min(times):.3f}", f"{statistics.median(times):.3f}",
                 f"{max(times):.3f}") if times else ("-", "-", "-")
        rows.append((Path(model).name, str(n), *(str(count[s]) for s in count),
                     f"{count['safe'] / n:.0%}", *stats))
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
    lines = [fmt.format(*head), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*r) for r in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``symbarrier batch``; returns 0 (every job ran), 1 (some job failed) or 4 (every
    job ran and some job is unsafe); raises on bad input, a missing backend, or worker
    processes that cannot start."""
    from ..errors import UsageError
    from .runner import run_batch
    from .spec import load_batch

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}", key="workers")
    if args.timeout is not None and not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise UsageError(f"--timeout must be a positive number of seconds, got "
                         f"{args.timeout:g}", key="timeout")
    batch = load_batch(args.batch)
    if Path(args.out).resolve() == Path(args.batch).resolve():
        raise UsageError("--out would overwrite the batch file", key="out")
    if not args.out or args.out.endswith(("/", os.sep)) or Path(args.out).is_dir():
        raise UsageError(f"--out {args.out}: names a folder; give the results file "
                         "(RESULTS.jsonl; the certificates go to RESULTS.certs/)", key="out")
    timeout = args.timeout if args.timeout is not None else batch.timeout
    if args.retry_timeouts and args.timeout is None:
        limit = f"the batch file's {timeout:g} s" if timeout else "no limit"
        sys.stderr.write(f"symbarrier batch: note: --retry-timeouts re-runs the timed-out "
                         f"jobs with {limit}; pass --timeout S to give them longer\n")
    executor = make_executor(args.workers, args.scheduler, args.dask)
    progress = Progress(sys.stderr, enabled=not args.no_progress)
    try:
        result = run_batch(batch, args.out, executor, timeout=timeout, resume=args.resume,
                           retry_failed=args.retry_failed,
                           retry_timeouts=args.retry_timeouts,
                           on_record=progress.update, on_start=progress.start)
    finally:
        progress.finish()
    _report(batch, result, args.out)
    from ..exitcodes import FALSIFIED, NOT_CERTIFIED, SUCCESS
    if result.failed:
        return NOT_CERTIFIED
    return FALSIFIED if result.counts.get("unsafe") else SUCCESS


def seeds_text(seeds: Sequence[int]) -> str:
    """The seeds a batch ran, in words: ``{range: [0, 3]}`` is ``3 seeds (0, 1, 2)``; a
    range's stop is excluded, so the last seed is written out."""
    seeds = list(seeds)
    if len(seeds) > 4 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        listed = f"{seeds[0]} to {seeds[-1]}, both included"
    else:
        listed = ", ".join(map(str, seeds[:8])) + (", ..." if len(seeds) > 8 else "")
    return f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} ({listed})"


def _report(batch, result, out: str) -> None:
    """The warning about malformed lines (stderr), the summary line and table (stdout)."""
    from .results import certs_dir
    if result.malformed:
        sys.stderr.write(f"symbarrier batch: warning: skipped {len(result.malformed)} "
                         f"malformed line(s) in {out} (line "
                         f"{', '.join(map(str, result.malformed))}); their jobs, if any, "
                         f"ran again\n")
    c = result.counts
    retried = f", {result.retried} of them replacing a record" if result.retried else ""
    print(f"batch {batch.name}: {len(batch.jobs)} jobs ({result.new} run now on "
          f"{result.executor}{retried}, {result.skipped} already in {out}) in "
          f"{result.wall_s:.1f} s: {c['safe']} safe, {c['unsafe']} unsafe, "
          f"{c['unknown']} unknown, "
          f"{c['error']} error, {c['timeout']} timeout")
    print(f"jobs: {len(batch.models)} model(s) x {len(batch.options)} option set(s) x "
          f"{seeds_text(batch.seeds)}")
    print(f"results: {out}   certificates: {certs_dir(out)}/")
    if result.records:
        print(summary_table(result.records))


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m symbarrier.batch.cli BATCH.yaml --out ...``."""
    parser = argparse.ArgumentParser(prog="symbarrier")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["batch", *(sys.argv[1:] if argv is None else argv)])
    return run_command(lambda: run(args), "symbarrier batch")


if __name__ == "__main__":
    sys.exit(main())
