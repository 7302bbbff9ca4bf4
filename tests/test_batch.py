"""``symbarrier batch``: batch files -> jobs with stable ids, the local pool and Dask executors,
failures recorded per job (error, worker died, timeout), atomic results and --resume."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from symbarrier.batch import load_batch, read_results
from symbarrier.batch.runner import ResultsFile
from symbarrier.batch.spec import TEST_HOOKS_ENV
from symbarrier.certificate import Certificate
from symbarrier.cli import main

from .conftest import DATA, MODELS, ROOT

SMALL = DATA / "batch_small.yaml"
POLY = MODELS / "examples" / "polynomial_balls.yaml"
TANH = MODELS / "dubins" / "dubins_tanh_expr.yaml"
FIELDS = {"id", "model", "seed", "options", "status", "reason", "message", "level",
          "iterations", "timings", "certificate", "versions", "worker", "wall_s"}


def _cli(*argv) -> tuple[int, str, str]:
    """Run ``symbarrier batch ...`` in this process; (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["batch", *map(str, argv)])
    return rc, out.getvalue(), err.getvalue()


def _lines(path: Path) -> list[dict]:
    """Every line of a results file, each required to be complete JSON."""
    raw = path.read_bytes()
    assert raw.endswith(b"\n")
    return [json.loads(line) for line in raw.splitlines()]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------ batch files and ids
def test_cross_product_and_stable_ids(tmp_path):
    batch = load_batch(SMALL)
    assert len(batch.jobs) == 3 * 2 and batch.seeds == (0, 1) and batch.timeout == 300
    ids = [j.id for j in batch.jobs]
    assert len(set(ids)) == len(ids) and all(re.fullmatch(r"[0-9a-f]{12}", i) for i in ids)
    assert ids == [j.id for j in load_batch(SMALL).jobs]
    # the id depends on the model bytes, options and seed, not on the batch file or order
    moved = tmp_path / "elsewhere" / "b.yaml"
    moved.parent.mkdir()
    _write(moved, f"symbarrier-batch: 1\nmodels: ['{MODELS}/examples/polynomial_balls.yaml',"
                  f" '{MODELS}/dubins/dubins_*_*.yaml']\nseeds: [1, 0]\n"
                  f"options: [{{seed_traces: 12}}, {{seed_traces: 13}}]\n")
    other = load_batch(moved)
    assert set(ids) < {j.id for j in other.jobs}
    assert len({j.model for j in other.jobs}) >= 3          # the glob found several files


BAD = [
    # (batch text, fragments expected in the one-line message)
    ("symbarrier-batch: 1\nmodel: [a.yaml]\n", ["did you mean 'models'", "key 'model'", ":2"]),
    ("symbarrier-batch: 1\nmodels: ['nothing_here_*.yaml']\n",
     ["matches no file", "key 'models.0'"]),
    ("symbarrier-batch: 2\nmodels: [x.yaml]\n",
     ["unsupported format version 2", "key 'symbarrier-batch'"]),
    ("models: [x.yaml]\n", ["missing format version", "symbarrier-batch: 1"]),
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\noptions: [{{seed_trace: 3}}]\n",
     ["did you mean 'seed_traces'", "key 'options.0.seed_trace'"]),
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\noptions:\n  - verifier_budget: {{max_box: 3}}\n",
     ["did you mean 'max_boxes'", "options.0.verifier_budget.max_box", ":4"]),
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\nseeds: {{range: [3, 3]}}\n",
     ["is empty", "key 'seeds.range'"]),
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\nseeds: [0, 1, 1]\n", ["seed 1 is listed twice"]),
    ("symbarrier-batch: 1\nmodels: [missing.yaml]\n", ["'missing.yaml' not found"]),
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\noptions: [{{_test_exit: 3}}]\n",
     ["unknown key '_test_exit'"]),                  # test hooks need the environment variable
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\ntimeout: -1\n",
     ["timeout must be a positive number"]),
]


@pytest.mark.parametrize("text, fragments", BAD, ids=[f[0] for _, f in BAD])
def test_bad_batch_file_exits_2(tmp_path, text, fragments, monkeypatch):
    monkeypatch.delenv(TEST_HOOKS_ENV, raising=False)
    path = _write(tmp_path / "bad_batch.yaml", text)
    rc, out, err = _cli(path, "--out", tmp_path / "r.jsonl")
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "bad_batch.yaml" in err
    for fragment in fragments:
        assert fragment in err
    assert not (tmp_path / "r.jsonl").exists()


def test_results_reader_skips_a_torn_last_line(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"id": "a", "status": "safe"}\n{"id": "b", "status": "error"}\n{"id": "c')
    records, bad = read_results(path)
    assert [r["id"] for r in records] == ["a", "b"] and bad == [3]
    results = ResultsFile(path)
    results.open()
    results.append({"id": "d", "status": "safe"})
    results.close()
    records, bad = read_results(path)
    assert [r["id"] for r in records] == ["a", "b", "d"] and bad == [3]


def test_dask_missing_exits_3(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)          # import dask -> ImportError
    monkeypatch.setitem(sys.modules, "distributed", None)
    rc, _, err = _cli(SMALL, "--out", tmp_path / "r.jsonl", "--dask", "--no-progress")
    assert rc == 3 and "pip install 'symbarrier[dist]'" in err


# ------------------------------------------------------------------ the small batch
@pytest.fixture(scope="module")
def small_local(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "results.jsonl"
    rc, stdout, stderr = _cli(SMALL, "--out", out, "--workers", "2")
    return out, rc, stdout, stderr


def test_local_pool_runs_the_small_batch(small_local):
    out, rc, stdout, stderr = small_local
    assert rc == 0, stderr
    lines = _lines(out)
    assert len(lines) == 6 and {r["id"] for r in lines} == {j.id for j in load_batch(SMALL).jobs}
    for r in lines:
        assert FIELDS <= set(r) and r["status"] == "safe" and r["level"] > 0
        assert set(r["timings"]) == {"lp_s", "query_s", "generator_s", "other_s", "total_s"}
        assert r["worker"]["pid"] != os.getpid() and r["versions"]["casadi"]
        cert = Certificate.load(out.parent / r["certificate"])
        assert r["certificate"] == f"results.certs/{r['id']}.json"
        assert cert.safe and cert.level == r["level"] and cert.seed == r["seed"]
    assert len({r["worker"]["pid"] for r in lines}) == 2                 # two workers ran
    assert "6/6 jobs, 6 safe" in stderr and "ETA" in stderr              # the progress line
    for name in ("dubins_tanh_expr.yaml", "dubins_small_net.yaml", "polynomial_balls.yaml"):
        assert re.search(rf"{name}\s+2\s+2\s+0\s+0\s+0\s+100%", stdout), stdout


def test_resume_of_a_finished_batch_runs_nothing(small_local):
    out, *_ = small_local
    before = out.read_bytes()
    rc, stdout, _ = _cli(SMALL, "--out", out, "--resume", "--no-progress")
    assert rc == 0 and "0 run now" in stdout and out.read_bytes() == before
    rc, _, err = _cli(SMALL, "--out", out, "--no-progress")           # refuses to mix runs
    assert rc == 2 and "--resume" in err and out.read_bytes() == before


@pytest.mark.dist
def test_local_cluster_gives_the_same_results(small_local, tmp_path):
    out, *_ = small_local
    dask_out = tmp_path / "dask.jsonl"
    rc, stdout, stderr = _cli(SMALL, "--out", dask_out, "--dask", "--workers", "2",
                              "--no-progress")
    assert rc == 0, stderr
    assert "Dask LocalCluster of 2" in stdout
    local = {r["id"]: r for r in _lines(out)}
    dask = {r["id"]: r for r in _lines(dask_out)}
    assert set(local) == set(dask)
    for i, r in dask.items():
        assert (r["status"], r["level"], r["iterations"]) == \
            (local[i]["status"], local[i]["level"], local[i]["iterations"])


# ------------------------------------------------------------------ failing jobs
FAILING = f"""\
symbarrier-batch: 1
models: ['{POLY}']
seeds: [0, 1]
options:
  - {{seed_traces: 10}}
  - {{seed_traces: 10, template: no_such_template}}   # loads, raises when the job runs
  - {{seed_traces: 10, _test_exit: 9}}                # test hook: the worker calls os._exit(9)
  - {{seed_traces: 20000}}                            # slow: passes the 1 s timeout
"""


def _check_failing(out: Path, rc: int) -> dict:
    assert rc == 1
    lines = _lines(out)                                  # every line complete and valid JSON
    assert len(lines) == 8 and len({r["id"] for r in lines}) == 8
    by_kind: dict[str, list[dict]] = {}
    for r in lines:
        assert FIELDS <= set(r)
        o = r["options"]
        kind = ("raise" if "template" in o else "exit" if "_test_exit" in o else
                "slow" if o["seed_traces"] > 10 else "ok")
        by_kind.setdefault(kind, []).append(r)
    assert all(len(v) == 2 for v in by_kind.values())
    for r in by_kind["ok"]:
        assert r["status"] == "safe" and (out.parent / r["certificate"]).is_file()
    for r in by_kind["raise"]:
        assert (r["status"], r["reason"]) == ("error", "ModelFileError")
        assert "no_such_template" in r["message"] and r["certificate"] is None
    for r in by_kind["exit"]:
        assert (r["status"], r["reason"]) == ("error", "worker_died")
        assert "worker died" in r["message"]
    for r in by_kind["slow"]:
        assert (r["status"], r["reason"]) == ("timeout", "timeout") and r["level"] is None
    return by_kind


@pytest.fixture(scope="module")
def failing_batch(tmp_path_factory):
    folder = tmp_path_factory.mktemp("failing")
    batch = _write(folder / "failing.yaml", FAILING)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(TEST_HOOKS_ENV, "1")
        rc, stdout, stderr = _cli(batch, "--out", folder / "r.jsonl", "--workers", "2",
                                  "--timeout", "1", "--no-progress")
    return batch, folder / "r.jsonl", rc, stdout, stderr


def test_error_worker_death_and_timeout_are_recorded(failing_batch):
    batch, out, rc, stdout, stderr = failing_batch
    by_kind = _check_failing(out, rc)
    exit_msgs = [r["message"] for r in by_kind["exit"]]
    assert all("exit code 9" in m for m in exit_msgs), exit_msgs
    assert "4 error, 2 timeout" in stdout


def test_resume_does_not_redo_recorded_failures(failing_batch, monkeypatch):
    batch, out, *_ = failing_batch
    monkeypatch.setenv(TEST_HOOKS_ENV, "1")
    before = out.read_bytes()
    rc, stdout, _ = _cli(batch, "--out", out, "--resume", "--no-progress", "--timeout", "1")
    assert rc == 1 and re.search(r"0 run now on .*, 8 already in", stdout)
    assert out.read_bytes() == before


def test_crash_mid_batch_then_resume(tmp_path, monkeypatch):
    """Kill the whole batch (parent and worker) mid-run, tear its last line, and resume."""
    batch = _write(tmp_path / "crash.yaml", f"symbarrier-batch: 1\nmodels: ['{TANH}']\n"
                   "seeds: {range: [0, 6]}\noptions: [{seed_traces: 10, _test_sleep: 0.6}]\n")
    out = tmp_path / "r.jsonl"
    env = {**os.environ, TEST_HOOKS_ENV: "1"}
    proc = subprocess.Popen([sys.executable, "-m", "symbarrier.cli", "batch", str(batch),
                             "--out", str(out), "--workers", "1", "--no-progress"],
                            env=env, cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not (out.exists() and out.read_bytes().count(b"\n") >= 2):
            assert proc.poll() is None and time.monotonic() - t0 < 120
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)                  # the group we started
        proc.wait()
    done = out.read_bytes()
    first = _lines(out)
    assert 2 <= len(first) < 6
    with open(out, "ab") as fh:
        fh.write(b'{"id": "0123456789ab", "stat')             # a torn line, as after a crash
    monkeypatch.setenv(TEST_HOOKS_ENV, "1")
    rc, stdout, stderr = _cli(batch, "--out", out, "--resume", "--workers", "2")
    assert rc == 0, stderr
    assert re.search(rf"{6 - len(first)} run now on .*, {len(first)} already in", stdout)
    assert f"malformed line(s) in {out} (line {len(first) + 1})" in stderr
    records, bad = read_results(out)
    assert bad == [len(first) + 1] and len(records) == 6
    assert sorted(r["id"] for r in records) == sorted(j.id for j in load_batch(batch).jobs)
    assert out.read_bytes().startswith(done)                 # earlier lines kept, not redone
    assert all(r["status"] == "safe" for r in records)


# ------------------------------------------------------------------ Dask failures
@pytest.mark.dist
def test_scheduler_records_failures_and_timeouts(tmp_path, monkeypatch):
    import dask
    import distributed
    monkeypatch.setenv(TEST_HOOKS_ENV, "1")           # before the workers are spawned
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=":0")
    try:
        batch = _write(tmp_path / "failing.yaml", FAILING)
        rc, stdout, stderr = _cli(batch, "--out", tmp_path / "r.jsonl", "--timeout", "1",
                                  "--scheduler", cluster.scheduler_address, "--no-progress")
    finally:
        cluster.close()
    assert f"Dask scheduler {cluster.scheduler_address}" in stdout
    _check_failing(tmp_path / "r.jsonl", rc)


# ------------------------------------------------------------------ the Table 1 script
def test_reproduce_table1_writes_csv_and_markdown(tmp_path):
    if not (MODELS / "dubins" / "dubins_tansig_10.yaml").exists():
        pytest.skip("models/dubins/dubins_tansig_10.yaml is not there")
    prefix = tmp_path / "table1"
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "reproduce_table1.py"),
                          "--sizes", "10", "7", "--seeds", "1", "--workers", "1",
                          "--out", str(prefix)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "no model for 7 neurons" in res.stdout + res.stderr
    csv = (tmp_path / "table1.csv").read_text().splitlines()
    assert csv[0] == ("neurons,seeds,success_rate,avg_iterations,lp_s,query_s,generator_s,"
                      "other_s,total_s,total_min_s,total_median_s,total_max_s")
    assert len(csv) == 2 and csv[1].startswith("10,1,")
    md = (tmp_path / "table1.md").read_text()
    assert "paper" in md and "| 10 |" in md


def test_no_stray_dask_import():
    code = ("import sys, symbarrier.batch, symbarrier.batch.cli; "
            "sys.exit(any(m in sys.modules for m in ('dask', 'distributed', 'casadi')))")
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0
