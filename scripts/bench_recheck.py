"""Time ``symbarrier recheck`` of a few shipped models' certificates (median of N runs).

Usage::

    python scripts/bench_recheck.py [--runs 3] [--certs DIR] [--save AFTER.json]
                                    [--before BEFORE.json] [--dimension] [--workers N]

The certificates are written once by ``symbarrier verify --certificate`` into ``--certs``
(kept between runs, so a before/after comparison re-checks the same proofs). Each recheck
runs as ``python -m symbarrier.cli recheck --json`` from the current directory, so the
``symbarrier`` package of the cwd is timed. Prints ``model, condition, boxes, before_s,
after_s`` (``before_s`` only with ``--before``, a file written by an earlier ``--save``):
the wall seconds each condition reports, and in the row ``process_cpu`` the CPU seconds of
the whole ``recheck`` process (start-up included; less sensitive to a busy machine).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
from pathlib import Path

MODELS = [
    ("linear4_offset", "models/examples/linear4_offset.yaml", []),
    ("vanderpol_roa", "models/examples/vanderpol_roa.yaml", []),
    ("dubins_tansig_10", "models/dubins/dubins_tansig_10.yaml", []),
    ("polynomial_balls", "models/examples/polynomial_balls.yaml", []),
]
#: ``--dimension``: the issue-14 benchmarks (and two Dubins cars, which must not get slower)
DIMENSION = [
    ("cartpole_tanh", "models/benchmarks/cartpole_tanh.yaml", []),
    ("hi_ord_4", "models/benchmarks/hi_ord_4.yaml", []),
    ("hi_ord_6", "models/benchmarks/hi_ord_6.yaml", []),
    ("hi_ord_8", "models/benchmarks/hi_ord_8.yaml", []),
    ("dubins_tansig_10", "models/dubins/dubins_tansig_10.yaml", []),
    ("dubins_tansig_100", "models/dubins/dubins_tansig_100.yaml", []),
]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "symbarrier.cli", *args],
                          capture_output=True, text=True, check=False)


def _certificate(name: str, model: str, extra: list[str], certs: Path) -> Path:
    cert = certs / f"{name}.json"
    if not cert.exists():
        r = _cli("verify", model, "--certificate", str(cert), "--no-progress", *extra)
        if r.returncode != 0:
            raise SystemExit(f"verify {model} failed ({r.returncode}): {r.stderr[-2000:]}")
    return cert


def _cpu() -> float:
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def _recheck(model: str, cert: Path, workers: int = 1) -> dict[str, tuple[int, float]]:
    """Per condition ``(boxes, wall seconds)``, and ``"cpu"``: the process's CPU seconds."""
    t0 = _cpu()
    extra = ["--workers", str(workers)] if workers != 1 else []
    r = _cli("recheck", model, str(cert), "--json", "--no-progress", *extra)
    cpu = _cpu() - t0
    if r.returncode != 0:
        raise SystemExit(f"recheck {model} failed ({r.returncode}): {r.stdout[-2000:]}"
                         f"{r.stderr[-2000:]}")
    rep = json.loads(r.stdout)
    out = {c["query"]: (c["boxes"], c["seconds"]) for c in rep["conditions"]}
    out["process_cpu"] = (0, cpu)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--certs", type=Path, default=Path("/tmp/bench_recheck_certs"))
    ap.add_argument("--save", type=Path, help="write the medians to this JSON file")
    ap.add_argument("--before", type=Path, help="medians of an earlier --save to compare")
    ap.add_argument("--dimension", action="store_true",
                    help="the issue-14 benchmarks (cart-pole, hi_ord_4/6/8) and two Dubins cars")
    ap.add_argument("--workers", type=int, default=1, help="recheck --workers (default: 1)")
    a = ap.parse_args()
    a.certs.mkdir(parents=True, exist_ok=True)
    before = json.loads(a.before.read_text()) if a.before else {}
    rows: dict[str, list] = {}
    for name, model, extra in (DIMENSION if a.dimension else MODELS):
        cert = _certificate(name, model, extra, a.certs)
        runs = [_recheck(model, cert, a.workers) for _ in range(a.runs)]
        for q in runs[0]:
            key = f"{name}/{q}"
            rows[key] = [runs[0][q][0], statistics.median(r[q][1] for r in runs)]
    print(f"{'model':18} {'condition':10} {'boxes':>7} {'before_s':>9} {'after_s':>9} "
          f"{'speedup':>7}")
    for key, (boxes, sec) in rows.items():
        name, q = key.split("/")
        b = before.get(key, [None, None])[1]
        bs = f"{b:9.3f}" if b is not None else f"{'-':>9}"
        sp = f"{b / sec:7.1f}" if b is not None and sec > 0 else f"{'-':>7}"
        print(f"{name:18} {q:10} {boxes:7d} {bs} {sec:9.3f} {sp}")
    if a.save:
        a.save.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
