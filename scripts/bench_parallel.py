"""Speedup of one split interval query (``verify --workers N``, issue 14).

For each model it builds the band Lie query that the level loop asks of its first
linearisation candidate (``W`` from :func:`~symbarrier.synth.candidates.lyapunov_candidates`
on 2000 samples of X0 and of U and the faces, scaled to level 1; when those samples leave no
separating level, ``l = max W`` on the X0 samples: still a band query of the real loop, for
speed only), then runs the built-in verifier on it with a fixed box budget for each worker
count, ``--repeat`` times (interleaved), and prints per run: verdict, boxes, wall seconds,
boxes per wall second, and the CPU seconds: the parent's ``time.process_time`` and the
workers' task CPU (``time.process_time`` inside each task, as reported by the parallel
search), with boxes per CPU second, and ``cpu_bound_s``: the parent's CPU plus the CPU of
the busiest worker, an estimate of the wall time on free cores (each process on a core of
its own, no waiting; the parent mostly waits while the workers run).  With the budget spent
(verdict ``unknown``) every run does about the same work, so boxes/s compares the worker
counts.  The worker processes are started (by a 1000-box run of the same query) before the
timed run, as ``verify`` keeps them for the whole synthesis run; each query still pays its
compile in every worker.

    python scripts/bench_parallel.py [--models quadrotor2d_tanh hi_ord_6] [--workers 1 2]
                                     [--max-boxes 200000] [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier.conditions.barrier import lie_condition, w_function  # noqa: E402
from symbarrier.model.loader import load_model  # noqa: E402
from symbarrier.model.spec import VerifierBudget  # noqa: E402
from symbarrier.synth.candidates import lyapunov_candidates, scaled_candidate  # noqa: E402
from symbarrier.synth.samplers import initial_samples, outer_samples  # noqa: E402
from symbarrier.system.closed_loop import build_closed_loop  # noqa: E402
from symbarrier.template.basis import build_template  # noqa: E402
from symbarrier.verifiers.branch_and_prune import BranchAndPrune  # noqa: E402


class _WorkerCPU(logging.Handler):
    """Catches the parallel search's closing debug record (its tasks' CPU seconds)."""

    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.cpu = self.tasks = self.most = 0.0

    def emit(self, record: logging.LogRecord) -> None:
        if "worker-seconds" in record.msg:
            self.tasks, self.cpu, self.most = (int(record.args[1]), float(record.args[3]),
                                               float(record.args[4]))


def lie_query(path: Path, seed: int = 0):
    spec = load_model(path)
    loop = build_closed_loop(spec)
    template = build_template(spec, loop)
    rng = np.random.default_rng(seed)
    X0, outer = initial_samples(spec, 2000, rng), outer_samples(spec, 2000, rng)
    cands = lyapunov_candidates(loop, template, X0, outer)
    if not cands:
        raise SystemExit(f"{path}: no linearisation candidate")
    cand = cands[0]
    wv = _w(template, cand.coefficients)
    c = scaled_candidate(cand.coefficients, wv(X0), wv(outer))
    label = cand.label
    if c is None:                     # no separating level: the level set of X0 (a speed test)
        c, label = cand.coefficients / np.max(wv(X0)), f"{cand.label}, l = max W on X0"
    return lie_condition(loop, template, c, spec.synthesis.gamma, 1.0, "level_set"), label


def _w(template, c):
    """``X -> W(X)`` for rows ``X``."""
    f = w_function(template, c)
    return lambda X: np.asarray(f(X.T)).ravel()


def one_run(query, workers: int, max_boxes: int) -> dict:
    handler = _WorkerCPU()
    plog = logging.getLogger("symbarrier.verifiers.parallel")
    plog.addHandler(handler)
    old = plog.level
    plog.setLevel(logging.DEBUG)
    v = BranchAndPrune(workers=workers)
    try:
        if workers > 1:         # start the worker processes first (verify keeps them per run)
            v.check(query, VerifierBudget(max_boxes=1000, seconds=3600))
        handler.cpu = handler.tasks = handler.most = 0
        c0, t0 = time.process_time(), time.perf_counter()
        r = v.check(query, VerifierBudget(max_boxes=max_boxes, seconds=3600))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        v.close()
        plog.removeHandler(handler)
        plog.setLevel(old)
    return {"workers": workers, "verdict": r.verdict.value, "boxes": r.boxes,
            "tasks": handler.tasks, "wall_s": round(wall, 3), "parent_cpu_s": round(cpu, 3),
            "worker_cpu_s": round(handler.cpu, 3), "cpu_s": round(cpu + handler.cpu, 3),
            # the CPU-bound wall time on free cores: the parent, then the busiest worker
            "cpu_bound_s": round(cpu + handler.most if workers > 1 else cpu, 3),
            "boxes_per_s": round(r.boxes / wall),
            "boxes_per_cpu_s": round(r.boxes / (cpu + handler.cpu))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["quadrotor2d_tanh", "hi_ord_6"])
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--max-boxes", type=int, default=200_000)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    rows = []
    for name in a.models:
        path = Path(name) if name.endswith(".yaml") else ROOT / "models/benchmarks" / f"{name}.yaml"
        query, label = lie_query(path)
        for _ in range(a.repeat):          # interleaved, so that load changes hit both counts
            for n in a.workers:
                row = {"model": path.stem, "candidate": label, **one_run(query, n, a.max_boxes)}
                rows.append(row)
                if not a.json:
                    print("  ".join(f"{k}={v}" for k, v in row.items()), file=sys.stderr)
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"{'model':18} {'workers':>7} {'verdict':>8} {'boxes':>8} {'wall_s':>7} "
          f"{'boxes/s':>8} {'parent_cpu':>10} {'worker_cpu':>10} {'cpu_s':>7} "
          f"{'boxes/cpu_s':>11} {'cpu_bound_s':>11}   (medians of {a.repeat})")
    for name in dict.fromkeys(r["model"] for r in rows):
        for n in a.workers:
            rs = [r for r in rows if r["model"] == name and r["workers"] == n]
            med = {k: statistics.median(r[k] for r in rs)
                   for k in ("boxes", "wall_s", "boxes_per_s", "parent_cpu_s", "worker_cpu_s",
                             "cpu_s", "boxes_per_cpu_s", "cpu_bound_s")}
            verdicts = "/".join(sorted({r["verdict"] for r in rs}))
            print(f"{name:18} {n:>7} {verdicts:>8} {med['boxes']:>8.0f} {med['wall_s']:>7.2f} "
                  f"{med['boxes_per_s']:>8.0f} {med['parent_cpu_s']:>10.2f} "
                  f"{med['worker_cpu_s']:>10.2f} {med['cpu_s']:>7.2f} "
                  f"{med['boxes_per_cpu_s']:>11.0f} {med['cpu_bound_s']:>11.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
