"""``symbarrier batch``: batch files -> jobs with stable ids, the local pool and Dask executors,
failures recorded per job (error, worker died, timeout), atomic results, --resume and the
retry flags (each re-run record replaces its line; every other line stays byte for byte), and
a closed stdout pipe (``| head -1``)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from symbarrier.batch import load_batch, read_results
from symbarrier.batch.results import ResultsFile, certs_dir, settled_lines
from symbarrier.batch.runner import needs_run, run_batch
from symbarrier.certificate import Certificate
from symbarrier.cli import main

from .batch_hooks import inject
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
     ["unknown key '_test_exit'"]),                  # test hooks are no batch options
    (f"symbarrier-batch: 1\nmodels: ['{POLY}']\ntimeout: -1\n",
     ["timeout must be a positive number"]),
]


@pytest.mark.parametrize("text, fragments", BAD, ids=[f[0] for _, f in BAD])
def test_bad_batch_file_exits_2(tmp_path, text, fragments):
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
        # jobs, safe, unsafe (issue 17), unknown, error, timeout, success
        assert re.search(rf"{name}\s+2\s+2\s+0\s+0\s+0\s+0\s+100%", stdout), stdout


def test_resume_of_a_finished_batch_runs_nothing(small_local):
    out, *_ = small_local
    before, inode = out.read_bytes(), out.stat().st_ino
    for flags in (["--resume"], ["--retry-failed"], ["--retry-timeouts"],
                  ["--retry-failed", "--retry-timeouts", "--resume"]):
        rc, stdout, err = _cli(SMALL, "--out", out, *flags, "--no-progress")
        assert rc == 0 and "0 run now" in stdout and "6 already in" in stdout, flags
        assert out.read_bytes() == before and out.stat().st_ino == inode   # not even rewritten
        note = "note: --retry-timeouts re-runs the timed-out jobs with the batch file's 300 s"
        assert (note in err) == ("--retry-timeouts" in flags)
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
  - {{seed_traces: 11}}                               # hook: the worker calls os._exit(9)
  - {{seed_traces: 12}}                               # hook: sleeps 6 s, passes --timeout 4
"""
#: test hooks (tests/batch_hooks.py), keyed by the option mapping of a job
HOOKS = [({"seed_traces": 11}, "exit", 9), ({"seed_traces": 12}, "sleep", 6.0)]


def _kind(record: dict) -> str:
    o = record["options"]
    return ("raise" if "template" in o else
            {10: "ok", 11: "exit", 12: "slow"}[o["seed_traces"]])


def _check_failing(out: Path, rc: int) -> dict:
    assert rc == 1
    lines = _lines(out)                                  # every line complete and valid JSON
    assert len(lines) == 8 and len({r["id"] for r in lines}) == 8
    by_kind: dict[str, list[dict]] = {}
    for r in lines:
        assert FIELDS <= set(r)
        by_kind.setdefault(_kind(r), []).append(r)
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
        inject(mp.setattr, HOOKS)
        rc, stdout, stderr = _cli(batch, "--out", folder / "r.jsonl", "--workers", "2",
                                  "--timeout", "4", "--no-progress")
    return batch, folder / "r.jsonl", rc, stdout, stderr


def test_error_worker_death_and_timeout_are_recorded(failing_batch):
    batch, out, rc, stdout, stderr = failing_batch
    by_kind = _check_failing(out, rc)
    exit_msgs = [r["message"] for r in by_kind["exit"]]
    assert all("exit code 9" in m for m in exit_msgs), exit_msgs
    assert "4 error, 2 timeout" in stdout


def _copy_results(out: Path, folder: Path) -> Path:
    """A copy of a results file and its certificate folder (a retry rewrites the file)."""
    shutil.copytree(out.with_suffix(".certs"), folder / "r.certs")
    return Path(shutil.copy(out, folder / "r.jsonl"))


def _check_replaced(before: bytes, after: bytes, kinds: set[str]) -> list[dict]:
    """``after`` is ``before`` with exactly the lines of the jobs of ``kinds`` replaced by
    new records of the same ids, in place; every other line byte for byte."""
    old, new = before.splitlines(keepends=True), after.splitlines(keepends=True)
    assert len(new) == len(old) and after.endswith(b"\n")
    replaced = []
    for a, b in zip(old, new):
        ra, rb = json.loads(a), json.loads(b)
        assert ra["id"] == rb["id"]                     # same order
        if _kind(ra) in kinds:
            assert a != b and rb["finished"] > ra["finished"]
            replaced.append(rb)
        else:
            assert a == b
    assert len(replaced) == 2 * len(kinds)
    return replaced


def test_resume_retries_worker_deaths_only(failing_batch, tmp_path):
    """--resume re-runs a job whose worker died (here it now succeeds), and keeps the job
    errors and timeouts."""
    batch, src, *_ = failing_batch
    out = _copy_results(src, tmp_path)
    before = out.read_bytes()
    rc, stdout, _ = _cli(batch, "--out", out, "--resume", "--no-progress", "--timeout", "4")
    assert rc == 1 and re.search(r"2 run now on .*, 2 of them replacing a record, "
                                 r"6 already in", stdout), stdout
    for r in _check_replaced(before, out.read_bytes(), {"exit"}):
        assert r["status"] == "safe" and (out.parent / r["certificate"]).is_file()
    rc, stdout, _ = _cli(batch, "--out", out, "--resume", "--no-progress")    # nothing left
    assert rc == 1 and "0 run now" in stdout


def test_retry_failed_replaces_only_the_error_lines(failing_batch, tmp_path):
    batch, src, *_ = failing_batch
    out = _copy_results(src, tmp_path)
    before = out.read_bytes()
    rc, stdout, _ = _cli(batch, "--out", out, "--retry-failed", "--no-progress")
    assert rc == 1 and re.search(r"4 run now on .*, 4 of them replacing a record, "
                                 r"4 already in", stdout), stdout
    for r in _check_replaced(before, out.read_bytes(), {"exit", "raise"}):
        assert r["status"] == ("safe" if _kind(r) == "exit" else "error")
    assert "2 error, 2 timeout" in stdout


def test_retry_timeouts_with_a_new_timeout(failing_batch, tmp_path, monkeypatch):
    """The jobs that take 6 s against a 4 s limit finish under --timeout 30; the workers
    that die die again (--retry-timeouts implies --resume), and replace their lines too."""
    batch, src, *_ = failing_batch
    out = _copy_results(src, tmp_path)
    before = out.read_bytes()
    inject(monkeypatch.setattr, HOOKS)
    rc, stdout, stderr = _cli(batch, "--out", out, "--retry-timeouts", "--timeout", "30",
                              "--workers", "2", "--no-progress")
    assert rc == 1 and "4 run now" in stdout and "note:" not in stderr
    for r in _check_replaced(before, out.read_bytes(), {"slow", "exit"}):
        if _kind(r) == "slow":
            assert r["status"] == "safe" and r["level"] > 0
        else:
            assert (r["status"], r["reason"]) == ("error", "worker_died")
    assert "4 error, 0 timeout" in stdout


def test_crash_mid_batch_then_resume(tmp_path, monkeypatch):
    """Kill the whole batch (parent and worker) mid-run, tear its last line, and resume."""
    batch = _write(tmp_path / "crash.yaml", f"symbarrier-batch: 1\nmodels: ['{TANH}']\n"
                   "seeds: {range: [0, 6]}\noptions: [{seed_traces: 10}]\n")
    out = tmp_path / "r.jsonl"
    hooks = [({"seed_traces": 10}, "sleep", 0.6)]
    proc = subprocess.Popen([sys.executable, "-m", "tests.batch_hooks", json.dumps(hooks),
                             "batch", str(batch), "--out", str(out), "--workers", "1",
                             "--no-progress"],
                            cwd=ROOT, start_new_session=True,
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
    inject(monkeypatch.setattr, hooks)
    rc, stdout, stderr = _cli(batch, "--out", out, "--resume", "--workers", "2")
    assert rc == 0, stderr
    assert re.search(rf"{6 - len(first)} run now on .*, {len(first)} already in", stdout)
    assert f"malformed line(s) in {out} (line {len(first) + 1})" in stderr
    records, bad = read_results(out)
    assert bad == [len(first) + 1] and len(records) == 6
    assert sorted(r["id"] for r in records) == sorted(j.id for j in load_batch(batch).jobs)
    assert out.read_bytes().startswith(done)                 # earlier lines kept, not redone
    assert all(r["status"] == "safe" for r in records)


# ------------------------------------------------------------------ which jobs run, settling
def test_needs_run_rule():
    rec = lambda status, reason=None: {"id": "x", "status": status, "reason": reason}  # noqa
    cases = [  # (record, runs with --resume, with --retry-failed, with --retry-timeouts)
        (None, True, True, True),
        (rec("safe"), False, False, False),
        (rec("unknown", "max_iterations"), False, False, False),
        (rec("unsafe", "trajectory_reaches_unsafe"), False, False, False),   # a verdict too
        (rec("error", "worker_died"), True, True, True),
        (rec("error", "UnknownVerifierError"), False, True, False),
        (rec("timeout", "timeout"), False, False, True),
        ({"id": "x"}, True, True, True),                                  # no status at all
    ]
    for record, resume, failed, timeouts in cases:
        assert needs_run(record) is resume, record
        assert needs_run(record, retry_failed=True) is failed, record
        assert needs_run(record, retry_timeouts=True) is timeouts, record


def test_settled_lines_keep_every_other_line_byte_for_byte():
    lines = [b'{"id": "a", "status": "safe"}\n', b'{"id": "b", "status": "error"}\n',
             b'\n', b'{"id": "c", "sta\n', b'{"id":"d","status":"timeout"}\n',
             b'[1, 2]\n', b'{"id": "e", "status": "safe", "x": 1e400}\n',
             b'{"id": "b", "status": "error", "n": 2}\n', b'{"id": "d", "status": "safe"}\n',
             b'{"id": "b", "status": "safe", "n": 3}']           # last line: no newline
    assert settled_lines(lines[:7]) is None                       # no repeated id
    assert settled_lines(lines) == [
        lines[0], b'{"id": "b", "status": "safe", "n": 3}\n', *lines[2:4],
        b'{"id": "d", "status": "safe"}\n', *lines[5:7]]


class FakeExecutor:
    """Runs in this process: every job ends as ``outcome(job)``; optionally interrupts."""

    def __init__(self, outcome, interrupt_after: int | None = None) -> None:
        self.outcome, self.interrupt_after, self.ran = outcome, interrupt_after, []

    def describe(self) -> str:
        return "a fake executor"

    def run(self, jobs, timeout, on_result) -> None:
        for job in jobs:
            if len(self.ran) == self.interrupt_after:
                raise KeyboardInterrupt
            self.ran.append(job["id"])
            on_result(job, self.outcome(job))


def _safe(job: dict) -> dict:
    return {"status": "safe", "reason": None, "message": "", "certificate": None,
            "host": "h", "pid": 1, "wall_s": 0.0}


@pytest.fixture
def trust_records(monkeypatch):
    """The retry tests' hand-written safe records have no certificate files: take them as
    backed (certificate_backs itself is tested on a real batch below)."""
    monkeypatch.setattr("symbarrier.batch.runner.certificate_backs", lambda *a: "")


def _old_results(tmp_path: Path) -> tuple[Path, list[str], bytes]:
    """A results file of the small batch with one record per status, a malformed line and a
    record of another batch; returns (path, the 6 job ids, the file's bytes)."""
    ids = [j.id for j in load_batch(SMALL).jobs]
    kinds = [("safe", None), ("error", "worker_died"), ("error", "ValueError"),
             ("timeout", "timeout"), ("unknown", "max_iterations"), ("safe", None)]
    lines = [json.dumps({"id": i, "status": s, "reason": r, "model": "m"}) + "\n"
             for i, (s, r) in zip(ids, kinds)]
    lines.insert(3, '{"id": "torn\n')
    lines.append('{"id": "00000000other", "status": "error"}\n')
    out = tmp_path / "r.jsonl"
    out.write_text("".join(lines))
    return out, ids, out.read_bytes()


@pytest.mark.parametrize("flags, retried", [
    ({"resume": True}, [1]),
    ({"retry_failed": True}, [1, 2]),
    ({"retry_timeouts": True}, [1, 3]),
    ({"retry_failed": True, "retry_timeouts": True}, [1, 2, 3])])
def test_run_batch_replaces_exactly_the_retried_records(tmp_path, flags, retried,
                                                       trust_records):
    out, ids, before = _old_results(tmp_path)
    ex = FakeExecutor(_safe)
    run = run_batch(load_batch(SMALL), out, ex, **flags)
    assert ex.ran == [ids[k] for k in retried] and run.retried == len(retried)
    assert run.skipped == 6 - len(retried) and run.malformed == [4] and run.foreign == 1
    old, new = before.splitlines(keepends=True), out.read_bytes().splitlines(keepends=True)
    assert len(new) == len(old) == 8
    positions = {k + (k >= 3) for k in retried}                  # the torn line is line 4
    for n, (a, b) in enumerate(zip(old, new)):
        if n in positions:
            assert json.loads(b)["id"] == json.loads(a)["id"] and json.loads(b)["status"] == \
                "safe" and a != b
        else:
            assert a == b, n


def test_interrupted_retry_keeps_what_finished(tmp_path, trust_records):
    """Ctrl-C after one of three retries: that one replaces its line, the others stay."""
    out, ids, before = _old_results(tmp_path)
    ex = FakeExecutor(_safe, interrupt_after=1)
    with pytest.raises(KeyboardInterrupt):
        run_batch(load_batch(SMALL), out, ex, retry_failed=True, retry_timeouts=True)
    old, new = before.splitlines(keepends=True), out.read_bytes().splitlines(keepends=True)
    assert ex.ran == [ids[1]] and len(new) == 8
    assert [n for n, (a, b) in enumerate(zip(old, new)) if a != b] == [1]
    # a crash before settling leaves the new record appended: the last record counts
    crashed = tmp_path / "crashed.jsonl"
    crashed.write_bytes(before + new[1])
    ex = FakeExecutor(_safe)
    run_batch(load_batch(SMALL), crashed, ex, resume=True)
    assert ex.ran == [] and crashed.read_bytes() == out.read_bytes()


def test_settle_keeps_a_symlinked_results_file_a_link(tmp_path, trust_records):
    real, ids, before = _old_results(tmp_path)
    link = tmp_path / "link.jsonl"
    link.symlink_to(real)
    run_batch(load_batch(SMALL), link, FakeExecutor(_safe), resume=True)
    assert link.is_symlink() and real.read_bytes() != before
    rec = read_results(real)[0][1]                 # the worker death, re-run in place
    assert (rec["id"], rec["status"]) == (ids[1], "safe")


def test_a_second_batch_on_the_same_results_is_refused(tmp_path):
    out, _, before = _old_results(tmp_path)
    holder = ResultsFile(out)
    holder.lock()
    try:
        rc, stdout, err = _cli(SMALL, "--out", out, "--resume", "--no-progress")
    finally:
        holder.unlock()
    assert rc == 2 and "another `symbarrier batch` is writing to" in err and stdout == ""
    assert out.read_bytes() == before


def _copy_batch(small_local, tmp_path: Path) -> tuple[Path, list[dict]]:
    out = small_local[0]
    shutil.copytree(certs_dir(out), certs_dir(tmp_path / out.name))
    (tmp_path / out.name).write_bytes(out.read_bytes())
    return tmp_path / out.name, read_results(tmp_path / out.name)[0]


def _edit_certificate(path: Path, key: str, value) -> None:
    doc = json.loads(path.read_text())
    doc[key] = value
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize("attack", ["forged_line", "no_certificate", "other_seed",
                                    "other_model", "unsafe_claim"])
def test_resume_reruns_a_verdict_its_certificate_does_not_back(small_local, tmp_path, attack,
                                                               caplog):
    """A safe/unsafe record is kept by --resume only with its own certificate: a results
    line turned from unknown to safe, a deleted certificate, one of another seed or another
    model file, and a status the certificate does not have are all run again."""
    out, records = _copy_batch(small_local, tmp_path)
    rec = records[0]
    cert = out.parent / rec["certificate"]
    lines = out.read_bytes().splitlines(keepends=True)
    if attack == "forged_line":
        forged = dict(rec, certificate="results.certs/nothing.json")
        lines[0] = (json.dumps(forged) + "\n").encode()
        out.write_bytes(b"".join(lines))
    elif attack == "no_certificate":
        cert.unlink()
    elif attack == "other_seed":
        _edit_certificate(cert, "seed", rec["seed"] + 7)
    elif attack == "other_model":
        _edit_certificate(cert, "model_sha256", "0" * 64)
    else:
        lines[0] = (json.dumps(dict(rec, status="unsafe")) + "\n").encode()
        out.write_bytes(b"".join(lines))
    ex = FakeExecutor(_safe)
    with caplog.at_level("WARNING", logger="symbarrier.batch.runner"):
        run = run_batch(load_batch(SMALL), out, ex, resume=True)
    assert ex.ran == [rec["id"]] and run.skipped == 5, attack
    assert "is not kept" in caplog.text and rec["id"] in caplog.text


def test_resume_keeps_the_backed_verdicts(small_local, tmp_path):
    out, records = _copy_batch(small_local, tmp_path)
    ex = FakeExecutor(_safe)
    run = run_batch(load_batch(SMALL), out, ex, resume=True)
    assert ex.ran == [] and run.skipped == len(records) == 6


# ------------------------------------------------------------------ Dask failures
@pytest.mark.dist
def test_scheduler_records_failures_and_timeouts(tmp_path, monkeypatch):
    import dask
    import distributed
    inject(monkeypatch.setattr, HOOKS)               # the workers import tests.batch_hooks
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           dashboard_address=":0")
    try:
        batch = _write(tmp_path / "failing.yaml", FAILING)
        rc, stdout, stderr = _cli(batch, "--out", tmp_path / "r.jsonl", "--timeout", "4",
                                  "--scheduler", cluster.scheduler_address, "--no-progress")
    finally:
        cluster.close()
    assert f"Dask scheduler {cluster.scheduler_address}" in stdout
    _check_failing(tmp_path / "r.jsonl", rc)


# ------------------------------------------------------------------ a closed stdout pipe
def _verify(tmp_path: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "symbarrier.cli", "verify", str(POLY), "--set",
            "seed_traces=10", "--certificate", str(tmp_path / "c.json"), *extra]


def _unbuffered() -> dict:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}      # every print is a write to the pipe


def test_verify_into_head_exits_quietly(tmp_path):
    """``symbarrier verify M.yaml | head -1``: one line out, the certificate written, exit 0
    (the model is proved), nothing on stderr."""
    first = subprocess.Popen(_verify(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             cwd=ROOT, env=_unbuffered())
    head = subprocess.run(["head", "-1"], stdin=first.stdout, capture_output=True, timeout=120)
    first.stdout.close()
    err = first.stderr.read()
    assert first.wait(timeout=120) == 0 and err == b""
    assert head.stdout == b"polynomial_balls.yaml: SAFE: barrier certificate proved\n"
    assert Certificate.load(tmp_path / "c.json").safe


@pytest.mark.parametrize("env, extra", [(None, ("--json",)), (_unbuffered(), ("--plot",))],
                         ids=["buffered-json", "unbuffered-plot"])
def test_verify_into_a_closed_pipe_exits_quietly(tmp_path, env, extra):
    """A reader that is gone before the first write (deterministic EPIPE): with buffered
    output the failure comes at the final flush, unbuffered at the first print, before the
    plot is written; either way exit 0, no message, every file written."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    if extra == ("--plot",):
        extra = ("--plot", str(tmp_path / "p.png"))
    try:
        res = subprocess.run(_verify(tmp_path, *extra), stdout=write_end,
                             stderr=subprocess.PIPE, cwd=ROOT, env=env, timeout=120)
    finally:
        os.close(write_end)
    assert res.returncode == 0 and res.stderr == b""
    assert Certificate.load(tmp_path / "c.json").safe
    if "--plot" in extra:
        assert (tmp_path / "p.png").stat().st_size > 0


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


def test_a_record_with_an_unknown_status_is_malformed(tmp_path):
    """Found by review: such a job vanished from every column of the summary; the line is
    malformed now (kept byte for byte, the job re-runs)."""
    from symbarrier.batch.results import read_results
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"id": "abc123abc123", "status": "SAFE", "model": "m"}\n')
    records, bad = read_results(path)
    assert records == [] and bad == [1]


def test_summary_of_a_record_without_a_model_does_not_crash():
    """Found by review: a kept record without 'model' ended the run in a KeyError."""
    from symbarrier.batch.cli import summary_table
    table = summary_table([{"id": "x", "status": "safe"}])
    assert "no model in the record" in table


def test_scheduler_address_without_a_port_is_a_usage_error(tmp_path):
    """Found by review: distributed's ValueError escaped as an internal error (exit 70)."""
    rc, _, stderr = _cli(SMALL, "--out", tmp_path / "r.jsonl", "--scheduler", "garbage",
                         "--no-progress")
    assert rc == 2 and "HOST:PORT" in stderr and "Traceback" not in stderr


def test_an_unsafe_job_is_a_known_status_and_exit_4(tmp_path):
    """Issue 17: a falsified job (status unsafe) is a verdict: not a malformed line, never
    re-run, counted in the summary, and the batch exits 4 (as verify does)."""
    from symbarrier.batch.cli import summary_table
    from symbarrier.batch.results import read_results
    from symbarrier.batch.runner import needs_run
    hostile = Path(__file__).resolve().parent / "hostile" / "highfreq_spikes.yaml"
    batch = _write(tmp_path / "b.yaml", "symbarrier-batch: 1\nname: falsified\n"
                   f"models: [{hostile}]\nseeds: [0]\noptions: [{{lie_region: level_set}}]\n")
    out = tmp_path / "r.jsonl"
    rc, stdout, stderr = _cli(batch, "--out", out, "--workers", "1", "--no-progress")
    assert rc == 4, stderr
    (rec,) = _lines(out)
    assert rec["status"] == "unsafe" and rec["reason"] == "trajectory_reaches_unsafe"
    records, bad = read_results(out)
    assert records == [rec] and bad == [] and not needs_run(rec, retry_failed=True)
    assert "0 safe, 1 unsafe, 0 unknown" in stdout
    assert re.search(r"highfreq_spikes.yaml\s+1\s+0\s+1\s+0\s+0\s+0\s+0%", summary_table([rec]))
    cert = Certificate.load(out.parent / rec["certificate"])
    assert cert.status == "unsafe" and cert.witness is not None
