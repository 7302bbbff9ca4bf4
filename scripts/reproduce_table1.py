"""Reproduce Table 1 of Tuncali et al. (DAC 2018) with the batch runner.

For every network size N with a model ``models/dubins/dubins_tansig_<N>.yaml`` this runs
``symbarrier.api.verify`` once per seed with ``lie_region: domain`` (the paper's query (4) on
all of ``domain \\ (X0 ∪ U)``), as one batch (``symbarrier batch``), then averages over the
seeds the paper's columns: iterations, LP time per iteration, query time per iteration,
generator time, time in other steps, total time; plus the success rate and the min / median /
max total time.  Sizes without a model file are skipped with a note.

    python scripts/reproduce_table1.py [--seeds 30] [--sizes 10 20 ...] [--workers N]
                                       [--scheduler tcp://HOST:PORT | --dask]
                                       [--out docs/table1] [--work-dir DIR [--resume]]

Writes ``<out>.csv`` (columns: neurons, seeds, success_rate, avg_iterations, lp_s, query_s,
generator_s, other_s, total_s, total_min_s, total_median_s, total_max_s) and ``<out>.md``,
which puts the paper's own Table 1 next to ours with the ratio paper total / our total.
Averages are over the certified (safe) runs, as in the paper; ``success_rate`` counts them.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier.batch.cli import Progress, make_executor  # noqa: E402
from symbarrier.batch.runner import run_batch  # noqa: E402
from symbarrier.batch.spec import load_batch, model_fingerprint, network_path  # noqa: E402

SIZES = (10, 20, 40, 50, 70, 80, 90, 100, 300, 500, 700, 1000)
MODEL = "models/dubins/dubins_tansig_{n}.yaml"
COLUMNS = ("neurons", "seeds", "success_rate", "avg_iterations", "lp_s", "query_s",
           "generator_s", "other_s", "total_s", "total_min_s", "total_median_s",
           "total_max_s")
#: the paper's Table 1 (reference/tuncali2018-dac-barrier-nn.tex): neurons -> (avg
#: iterations, LP s per iteration, query s per iteration, generator total s, other s, total s)
PAPER = {10: (3.0, 1.1, 4.25, 43, 12, 55), 20: (1.8, 1.1, 2.6, 21, 11, 32),
         40: (1.7, 1.2, 5.3, 26, 14, 40), 50: (1.5, 1.6, 4.8, 35, 14, 49),
         70: (2.8, 1.8, 15.6, 106, 16, 122), 80: (1.2, 1.7, 4.3, 28, 15, 43),
         90: (1.0, 2.0, 4.7, 27, 16, 43), 100: (1.7, 1.1, 4.1, 21, 14, 35),
         300: (1.7, 1.8, 379.8, 698, 48, 746), 500: (1.3, 1.9, 379.4, 536, 107, 643),
         700: (1.0, 2.0, 19.1, 41, 35, 76), 1000: (1.0, 2.0, 50.4, 74, 79, 153)}


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=30, help="seeds 0..S-1 per size (default 30)")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), metavar="N",
                   help="hidden-layer sizes (default: the paper's 12)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDR", help="Dask scheduler address")
    p.add_argument("--dask", action="store_true", help="run on a Dask LocalCluster")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="per-job limit")
    p.add_argument("--out", default="docs/table1", metavar="PREFIX",
                   help="write PREFIX.csv and PREFIX.md (default docs/table1)")
    p.add_argument("--work-dir", default=None, metavar="DIR",
                   help="keep the batch file and results there (default: a temporary folder)")
    p.add_argument("--resume", action="store_true", help="resume the results in --work-dir")
    p.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    p.add_argument("--template", default=None, metavar="NAME",
                   help="synthesis template of every job (default: the model files' own)")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error("--seeds must be >= 1")
    if args.resume and not args.work_dir:
        p.error("--resume needs --work-dir")
    return args


def snapshot(model: Path, folder: Path) -> Path:
    """Copy a model file and its network file into ``folder`` (same relative layout), so that
    a model retrained while the batch runs cannot mix two versions into one row."""
    target = folder / "models" / model.name
    target.parent.mkdir(parents=True, exist_ok=True)
    if not target.exists():
        shutil.copy2(model, target)
        net = network_path(model)
        if net is not None and net.is_file():
            rel = os.path.relpath(net, model.parent)
            (target.parent / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(net, target.parent / rel)
    return target


def write_batch(folder: Path, models: list[Path], seeds: int,
                template: str | None = None) -> Path:
    lines = ["symbarrier-batch: 1", "name: table1",
             "description: Tuncali et al. 2018 Table 1 (lie_region domain = query (4))",
             "models:"]
    lines += [f"  - '{m.resolve()}'" for m in models]
    extra = f", template: '{template}'" if template else ""
    lines += [f"seeds: {{range: [0, {seeds}]}}", "options:",
              f"  - {{lie_region: domain{extra}}}", ""]
    path = folder / "table1_batch.yaml"
    path.write_text("\n".join(lines))
    return path


def _mean(values) -> float:
    values = list(values)
    return statistics.fmean(values) if values else math.nan


def aggregate(records: list[dict], neurons: int) -> dict:
    """One CSV row: averages over the safe runs of one size."""
    safe = [r for r in records if r["status"] == "safe"]
    it = [max(r["iterations"] or 0, 1) for r in safe]
    t = [r["timings"] for r in safe]
    totals = [x["total_s"] for x in t]
    return {
        "neurons": neurons, "seeds": len(records),
        "success_rate": len(safe) / len(records) if records else math.nan,
        "avg_iterations": _mean(r["iterations"] for r in safe),
        "lp_s": _mean(x["lp_s"] / i for x, i in zip(t, it)),
        "query_s": _mean(x["query_s"] / i for x, i in zip(t, it)),
        "generator_s": _mean(x["generator_s"] for x in t),
        "other_s": _mean(x["other_s"] for x in t),
        "total_s": _mean(totals),
        "total_min_s": min(totals) if totals else math.nan,
        "total_median_s": statistics.median(totals) if totals else math.nan,
        "total_max_s": max(totals) if totals else math.nan,
    }


def _g(v: float, digits: int = 4) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def _ratio(v: float) -> str:
    if math.isnan(v):
        return "–"
    return f"{v:,.0f}×" if v >= 100 else f"{v:.3g}×"


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r[c] if c in ("neurons", "seeds") else _g(r[c], 6) for c in COLUMNS])


def console_table(rows: list[dict]) -> str:
    head = ("neurons", "seeds", "success", "iter", "LP/iter s", "query/iter s",
            "generator s", "other s", "total s", "min s", "median s", "max s")
    body = [(str(r["neurons"]), str(r["seeds"]), f"{r['success_rate']:.0%}",
             _g(r["avg_iterations"], 3), _g(r["lp_s"]), _g(r["query_s"]), _g(r["generator_s"]),
             _g(r["other_s"]), _g(r["total_s"]), _g(r["total_min_s"]), _g(r["total_median_s"]),
             _g(r["total_max_s"])) for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:>{w}}}" for w in widths)
    return "\n".join([fmt.format(*head), fmt.format(*("-" * w for w in widths))]
                     + [fmt.format(*b) for b in body])


def markdown(rows: list[dict], info: dict) -> str:
    out = [
        "# Table 1 of Tuncali et al. (DAC 2018), reproduced",
        "",
        f"Generated by `{info['command']}` on {info['date']} ({info['machine']}); "
        f"{info['jobs']} jobs on {info['executor']} in {info['wall']:.1f} s wall time "
        f"(sum of the jobs' wall times {info['job_wall']:.1f} s, of their CPU times "
        f"{info['cpu']:.1f} s).",
        "",
        "Each row: the Dubins car with a 2-N-1 tansig controller "
        "(`models/dubins/dubins_tansig_<N>.yaml`), `symbarrier.api.verify` with "
        "`lie_region: domain` (the paper's query (4) on all of `domain \\ (X0 ∪ U)`) and the "
        "built-in interval verifier, one run per seed. Our columns are averages over the "
        "certified runs (`success` of them); LP and query times are per iteration, as in the "
        "paper; generator is the whole synthesis loop, other is everything else (model load, "
        "level set, queries (5)-(6)). The paper's numbers are MATLAB + dReal, averaged over "
        "30 seeds, on the authors' 2018 machine. The model files were copied before the run; "
        "`model sha256` is the first 12 hex digits of the SHA-256 over the model and network "
        "file bytes (as in the batch job ids).",
        "",
        "| neurons | seeds | success | iter ours | iter paper | LP/iter ours (s) | "
        "LP/iter paper (s) | query/iter ours (s) | query/iter paper (s) | generator ours (s) "
        "| generator paper (s) | other ours (s) | other paper (s) | total ours (s) | "
        "total paper (s) | paper / ours | total min / median / max ours (s) | model sha256 |",
        "|" + "---:|" * 17 + "---|",
    ]
    for r in rows:
        p = PAPER.get(r["neurons"])
        pp = [_g(v) for v in p] if p else ["–"] * 6
        ratio = (p[5] / r["total_s"]) if p and r["total_s"] and not math.isnan(r["total_s"]) \
            else math.nan
        out.append(
            f"| {r['neurons']} | {r['seeds']} | {r['success_rate']:.0%} | "
            f"{_g(r['avg_iterations'], 3)} | {pp[0]} | {_g(r['lp_s'], 3)} | {pp[1]} | "
            f"{_g(r['query_s'], 3)} | {pp[2]} | {_g(r['generator_s'], 3)} | {pp[3]} | "
            f"{_g(r['other_s'], 3)} | {pp[4]} | {_g(r['total_s'], 3)} | {pp[5]} | "
            f"{_ratio(ratio)} | {_g(r['total_min_s'], 3)} / {_g(r['total_median_s'], 3)} / "
            f"{_g(r['total_max_s'], 3)} | `{r.get('fingerprint', '')}` |")
    if info["skipped"]:
        out += ["", "Sizes without a model file (skipped): "
                + ", ".join(map(str, info["skipped"])) + "."]
    if info["failed"]:
        out += ["", f"{info['failed']} job(s) ended in error or timeout; see the results file."]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    args = parse_args(argv)
    models, sizes, skipped = [], [], []
    for n in args.sizes:
        path = ROOT / MODEL.format(n=n)
        if path.is_file():
            models.append(path)
            sizes.append(n)
        else:
            skipped.append(n)
            print(f"note: no model for {n} neurons ({MODEL.format(n=n)}); skipped")
    if not models:
        print("error: none of the requested sizes has a model file", file=sys.stderr)
        return 2
    temporary = tempfile.TemporaryDirectory(prefix="table1_") if not args.work_dir else None
    folder = Path(temporary.name if temporary else args.work_dir)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        return _run(args, folder, models, sizes, skipped)
    finally:
        if temporary is not None:
            temporary.cleanup()


def _run(args, folder: Path, models: list[Path], sizes: list[int], skipped: list[int]) -> int:
    models = [snapshot(m, folder) for m in models]
    batch = load_batch(write_batch(folder, models, args.seeds, args.template))
    results = folder / "table1_results.jsonl"
    executor = make_executor(args.workers, args.scheduler, args.dask)
    progress = Progress(sys.stderr, enabled=not args.no_progress)
    try:
        run = run_batch(batch, results, executor, timeout=args.timeout, resume=args.resume,
                        on_record=progress.update, on_start=progress.start)
    finally:
        progress.finish()
    model_of = {j.id: j.model for j in batch.jobs}
    by_model: dict[str, list[dict]] = {}
    for rec in run.records:
        by_model.setdefault(model_of[rec["id"]], []).append(rec)
    rows = [aggregate(by_model.get(str(m.resolve()), []), n) for m, n in zip(models, sizes)]
    for row, m in zip(rows, models):
        row["fingerprint"] = model_fingerprint(m)[:12]
    job_wall = sum(r.get("wall_s") or 0.0 for r in run.records)
    cpu = sum(r.get("cpu_s") or 0.0 for r in run.records)
    print(f"batch: {len(batch.jobs)} jobs ({run.new} run now) on {run.executor}: "
          f"wall time {run.wall_s:.2f} s, sum of job wall times {job_wall:.2f} s, "
          f"sum of job CPU times {cpu:.2f} s; "
          f"{run.counts['safe']} safe, {run.counts['unknown']} unknown, "
          f"{run.counts['error']} error, {run.counts['timeout']} timeout")
    if args.work_dir:
        print(f"results: {results}")
    print(console_table(rows))
    prefix = Path(args.out)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    csv_path = prefix.with_name(prefix.name + ".csv")
    md_path = prefix.with_name(prefix.name + ".md")
    write_csv(csv_path, rows)
    info = {"command": "python scripts/reproduce_table1.py " + " ".join(sys.argv[1:]),
            "date": time.strftime("%Y-%m-%d"),
            "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python "
                       f"{platform.python_version()}",
            "jobs": len(batch.jobs), "executor": run.executor, "wall": run.wall_s,
            "job_wall": job_wall, "cpu": cpu,
            "skipped": skipped, "failed": run.failed}
    md_path.write_text(markdown(rows, info))
    print(f"wrote {csv_path} and {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
