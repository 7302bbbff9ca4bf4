"""Benchmark symbarrier on the dimension benchmarks of ``models/benchmarks/`` (issue 14).

Per model: ``symbarrier.verify(model, seed=..., seconds=...)`` (the median of ``--repeat``
runs; the row shows the median run's verdict and boxes), then, when the median run is safe,
``symbarrier recheck`` of its certificate in a subprocess that is stopped after
``--recheck-seconds`` (recheck itself only has a box budget, ``--max-boxes``).  Prints::

    model  states  neurons  template  verdict  boxes  verify_s  recheck_s

``verdict`` is ``safe`` or ``unknown (<reason>)``; ``boxes`` is the total of the verifier's
boxes over the certificate's conditions (the last Lie query for an uncertified run);
``recheck_s`` is ``-`` when there was nothing to re-check, and says ``ok``, ``FAILED`` or
``timeout`` beside the seconds.  ``--json`` prints one JSON document instead.

    python scripts/bench_dimension.py [--models M.yaml ...] [--seed 0] [--repeat 1]
                                      [--verify-seconds 120] [--recheck-seconds 300] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier.cli import single_blas_thread  # noqa: E402

single_blas_thread()    # as the CLI does (one BLAS thread unless set), before numpy loads
import symbarrier  # noqa: E402

BENCHMARKS = ("hi_ord_4", "hi_ord_6", "hi_ord_8", "cartpole_tanh", "quadrotor2d_tanh")
COLUMNS = ("model", "states", "neurons", "template", "verdict", "boxes", "verify_s",
           "recheck_s")


def default_models() -> list[Path]:
    return [ROOT / "models/benchmarks" / f"{name}.yaml" for name in BENCHMARKS]


def run_verify(path: Path, seed: int, seconds: float, certificate: Path) -> dict:
    """One timed ``symbarrier.verify`` run; the certificate is written to ``certificate``."""
    t0 = time.perf_counter()
    cert = symbarrier.verify(path, seed=seed, seconds=seconds, certificate=certificate)
    wall = time.perf_counter() - t0
    boxes = sum(int(c.get("boxes") or 0) for c in cert.conditions.values())
    verdict = "safe" if cert.safe else f"{cert.status} ({cert.reason})"
    return {"verdict": verdict, "safe": cert.safe, "boxes": boxes, "verify_s": wall,
            "template": cert.template, "iterations": cert.iterations,
            "message": cert.message, "certificate": str(certificate)}


def run_recheck(path: Path, certificate: str, seconds: float, max_boxes: int) -> dict:
    """``symbarrier recheck`` in a subprocess, stopped (by its pid) after ``seconds``."""
    cmd = [sys.executable, "-m", "symbarrier.cli", "recheck", str(path), certificate,
           "--max-boxes", str(max_boxes)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        out, _ = proc.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return {"recheck": "timeout", "recheck_s": time.perf_counter() - t0,
                "recheck_output": ""}
    status = "ok" if proc.returncode == 0 else "FAILED"
    return {"recheck": status, "recheck_s": time.perf_counter() - t0,
            "recheck_output": out.strip()}


def bench_model(path: Path, args, folder: Path) -> dict:
    spec = symbarrier.load_model(path)
    net = spec.controller.network if spec.controller is not None else None
    row = {"model": spec.name, "path": str(path), "states": spec.n_states,
           "neurons": net.hidden_neurons if net is not None else 0, "seed": args.seed}
    runs = []
    for k in range(args.repeat):
        runs.append(run_verify(path, args.seed, args.verify_seconds,
                               folder / f"{spec.name}_{k}.json"))
        print(f"# {spec.name} run {k + 1}/{args.repeat}: {runs[-1]['verdict']} in "
              f"{runs[-1]['verify_s']:.1f} s", file=sys.stderr)
    times = [r["verify_s"] for r in runs]
    median = sorted(runs, key=lambda r: r["verify_s"])[(len(runs) - 1) // 2]
    row.update(median)
    row["verify_s"] = statistics.median(times)
    row["verify_runs_s"] = times
    if median["safe"]:
        row.update(run_recheck(path, median["certificate"], args.recheck_seconds,
                               args.max_boxes))
    else:
        row.update({"recheck": None, "recheck_s": None})
    return row


def table(rows: list[dict]) -> str:
    def cell(r, c):
        v = r[c]
        if c == "verify_s":
            return f"{v:.1f}"
        if c == "recheck_s":
            return "-" if v is None else f"{v:.1f} {r['recheck']}"
        return str(v)
    cells = [list(COLUMNS)] + [[cell(r, c) for c in COLUMNS] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(COLUMNS))]
    return "\n".join("  ".join(s.ljust(w) for s, w in zip(row, widths)).rstrip()
                     for row in cells)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", type=Path, help="model files (default: the five "
                   "benchmarks of models/benchmarks/)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeat", type=int, default=1, help="verify runs per model (median)")
    p.add_argument("--verify-seconds", type=float, default=120.0,
                   help="synthesis time budget of one verify run (seconds=)")
    p.add_argument("--recheck-seconds", type=float, default=300.0,
                   help="wall-clock limit of one recheck")
    p.add_argument("--max-boxes", type=int, default=200_000, help="recheck box budget")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    args = p.parse_args()
    if args.repeat < 1:
        p.error("--repeat must be >= 1")
    models = args.models or default_models()
    with tempfile.TemporaryDirectory(prefix="bench_dimension_") as tmp:
        rows = [bench_model(m, args, Path(tmp)) for m in models]
    for r in rows:
        r.pop("certificate", None)
    if args.json:
        print(json.dumps({"benchmark": "bench_dimension", "seed": args.seed,
                          "repeat": args.repeat, "verify_seconds": args.verify_seconds,
                          "recheck_seconds": args.recheck_seconds,
                          "max_boxes": args.max_boxes, "rows": rows}, indent=1))
    else:
        print(table(rows))
        for r in rows:
            if not r["safe"] and r.get("message"):
                print(f"# {r['model']}: {r['message']}")


if __name__ == "__main__":
    main()
