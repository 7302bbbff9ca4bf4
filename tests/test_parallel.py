"""One interval query split over worker processes (verify --workers, Dask) and the progress
hook: same decided verdicts as the sequential verifier, every box accounted for, a killed
worker's boxes redone, workers=1 untouched."""

from __future__ import annotations

import io
import json
import os
import signal

import casadi as ca
import numpy as np
import pytest

from symbarrier import cli
from symbarrier.api import verify
from symbarrier.conditions.query import Query
from symbarrier.errors import UsageError
from symbarrier.model.spec import VerifierBudget
from symbarrier.verdicts import Verdict
from symbarrier.verifiers import parallel
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.progress import ProgressInfo

from .conftest import MODELS
from .verifier_corpus import CORPUS, violations

BUDGET = VerifierBudget(max_boxes=400_000, seconds=60)
X = ca.SX.sym("x", 2)
SQUARE = (np.array([-2.0, -2.0]), np.array([2.0, 2.0]))


def ridge(margin: float = 1e-3) -> Query:
    """``-(x0 - x1)^2 - margin`` plus a wiggle vanishing on the diagonal: proved, but only
    after thousands of boxes along the diagonal (no sets: the cover is the whole square)."""
    g = (2 * X[0] * X[1] - X[0] ** 2 - X[1] ** 2 - margin
         + 0.1 * ca.sin(5 * X[0]) * ca.sin(5 * X[1]) * (X[0] - X[1]) ** 2)
    return Query("ridge", X, g, (SQUARE,))


@pytest.fixture
def eager(monkeypatch):
    """Hand the query to the workers at once, in short tasks (many rounds of chunks)."""
    monkeypatch.setattr(parallel, "HANDOFF_S", 0.0)
    monkeypatch.setattr(parallel, "CHUNKS_PER_WORKER", 1)
    monkeypatch.setattr(parallel, "SLICE_S", 0.05)


@pytest.fixture(scope="module")
def pool_verifier():
    v = BranchAndPrune(batch=16, presample=0, workers=2, save_cover=True)
    yield v
    v.close()


def _cover_is_partition(res, lo: np.ndarray, hi: np.ndarray) -> None:
    """The proved leaf boxes fill ``[lo, hi]``: volumes add up and random points are covered
    (together: a partition up to measure zero), and each box's bound is negative."""
    c = res.cover
    assert c is not None and np.all(c["bound"] < 0)
    vol = np.prod(c["hi"] - c["lo"], axis=1).sum()
    assert vol == pytest.approx(np.prod(hi - lo), rel=1e-12)
    P = np.random.default_rng(0).uniform(lo, hi, size=(2000, lo.size))
    inside = np.all((P[:, None, :] >= c["lo"][None]) & (P[:, None, :] <= c["hi"][None]), axis=2)
    assert inside.any(axis=1).all()


@pytest.mark.parametrize("name,build,expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_workers_2_agrees_with_sequential_on_the_corpus(name, build, expected, eager,
                                                       pool_verifier):
    q = build()
    seq = BranchAndPrune(batch=16, presample=0).check(q, BUDGET)
    par = pool_verifier.check(q, BUDGET)
    assert seq.verdict.value == expected
    assert par.verdict.value == expected, par.message
    if seq.boxes > 16:        # decided after the parent's first batch: it was split
        assert "2 workers" in par.message
    if par.verdict is Verdict.COUNTEREXAMPLE:
        g = np.asarray(q.goal()(par.counterexamples.T)).ravel()
        assert np.all(~(g < 0)) and q.in_region(par.counterexamples).all()
    else:
        assert len(violations(q, 20_000)) == 0


def test_split_proof_covers_the_region_exactly(eager, pool_verifier):
    q = ridge()
    seq = BranchAndPrune(batch=16, presample=0).check(q, BUDGET)
    par = pool_verifier.check(q, BUDGET)
    assert seq.proved and par.proved and "2 workers" in par.message
    # the same partition of the square is found in another order: same box count
    assert par.boxes == seq.boxes
    _cover_is_partition(par, *SQUARE)


def test_killed_worker_boxes_are_redone(eager, monkeypatch):
    monkeypatch.setattr(parallel, "SLICE_S", 0.2)
    killed: list[int] = []

    def kill_one(info: ProgressInfo) -> None:
        pids = v._pool.pids() if v._pool is not None else []
        if not killed and pids and info.boxes > 0:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    kill_one.after, kill_one.every = 0.0, 0.0
    v = BranchAndPrune(batch=16, presample=0, workers=2, save_cover=True, progress=kill_one)
    try:
        res = v.check(ridge(), BUDGET)
    finally:
        v.close()
    assert killed, "the query ended before a worker could be killed"
    assert res.proved and "lost tasks redone" in res.message
    _cover_is_partition(res, *SQUARE)


def test_workers_1_is_the_sequential_code_path():
    hits: list[ProgressInfo] = []

    def hook(info: ProgressInfo) -> None:
        hits.append(info)

    hook.after, hook.every = 0.0, 0.0
    for _, build, _ in CORPUS + [("ridge", ridge, "proved")]:
        q = build()
        a = BranchAndPrune().check(q, BUDGET)
        b = BranchAndPrune(workers=1, progress=hook).check(q, BUDGET)
        assert (a.verdict, a.boxes, a.message) == (b.verdict, b.boxes, b.message)
        assert np.array_equal(a.counterexamples, b.counterexamples)
    # the hook saw the ridge query: boxes grow, the volume left shrinks to 0 when proved
    ridge_hits = [h for h in hits if h.query == "ridge"]
    assert len(ridge_hits) >= 2 and ridge_hits[-1].done and ridge_hits[-1].left == 0.0
    assert all(0.0 <= h.left <= 1.0 for h in ridge_hits)
    assert [h.boxes for h in ridge_hits] == sorted(h.boxes for h in ridge_hits)


def test_progress_is_quiet_before_after_seconds():
    hits: list[ProgressInfo] = []
    BranchAndPrune(progress=hits.append).check(ridge(), BUDGET)   # default: after 2 s
    assert hits == []


def test_split_counterexample_and_timeout(eager, pool_verifier):
    q = Query("corner", X, 1e-3 * (X[0] + X[1] - 3.9995), (SQUARE,))
    res = pool_verifier.check(q, BUDGET)
    assert res.verdict is Verdict.COUNTEREXAMPLE and q.in_region(res.counterexamples).all()
    res = pool_verifier.check(ridge(1e-9), VerifierBudget(max_boxes=10**7, seconds=0.5))
    assert res.verdict is Verdict.TIMEOUT
    res = pool_verifier.check(ridge(1e-9), VerifierBudget(max_boxes=3000, seconds=60))
    assert res.verdict is Verdict.UNKNOWN and res.boxes >= 3000


@pytest.mark.dist
def test_dask_local_cluster_splits_one_query(eager):
    v = BranchAndPrune(batch=16, presample=0, workers=2, scheduler="local", save_cover=True)
    try:
        res = v.check(ridge(), BUDGET)
        bad = v.check(CORPUS[1][1](), BUDGET)
    finally:
        v.close()
    assert res.proved and "2 workers" in res.message
    _cover_is_partition(res, *SQUARE)
    assert bad.verdict is Verdict.COUNTEREXAMPLE


def test_workers_need_the_interval_verifier():
    model = MODELS / "dubins" / "dubins_tanh_expr.yaml"
    with pytest.raises(UsageError, match="cvc5"):
        verify(model, verifier="cvc5", workers=2)
    with pytest.raises(UsageError, match="workers"):
        verify(model, workers=0)
    with pytest.raises(UsageError, match="scheduler"):
        verify(model, scheduler="")


def test_cli_verify_workers(capsys):
    model = str(MODELS / "dubins" / "dubins_tanh_expr.yaml")
    assert cli.main(["verify", model, "--workers", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "safe"
    assert cli.main(["verify", model, "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert cli.main(["verify", model, "--workers", "2", "--set", "workers=3"]) == 2
    assert cli.main(["verify", model, "--dask", "--scheduler", "tcp://x:1"]) == 2


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_line_on_a_terminal_and_off_it():
    tty, plain = _Tty(), io.StringIO()
    for stream in (tty, plain):
        line = cli.ProgressLine(stream)
        line(ProgressInfo("lie", 12345, 0.25, 2.0, workers=2))
        line(ProgressInfo("lie", 20000, 0.0, 3.0, done=True))
    assert tty.getvalue().startswith("\r  lie: 12,345 boxes, 25 % of the region left, "
                                     "6,172 boxes/s, 2 workers")
    assert tty.getvalue().endswith("\r")                 # the line is cleared at the end
    assert plain.getvalue().splitlines()[0].startswith("  lie: 12,345 boxes")
    assert cli.ProgressLine(plain).every == 5.0 and cli.ProgressLine(tty).every == 0.5
    args = cli.build_parser().parse_args(["verify", "m.yaml", "--json"])
    assert cli._progress_hook(args) is None
    args = cli.build_parser().parse_args(["verify", "m.yaml", "--json", "--progress"])
    assert isinstance(cli._progress_hook(args), cli.ProgressLine)
