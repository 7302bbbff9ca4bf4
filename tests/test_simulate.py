"""Seed-trace simulation: stiff loops switch to BDF/Newton and stay accurate, non-stiff loops
keep Adams, CVODES is quiet, and escaping trajectories keep their points before the escape."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from symbarrier.cli import main
from symbarrier.model.loader import load_model
from symbarrier.simulation import STIFF_LIMIT, Traces, simulate, stiffness
from symbarrier.synth.samplers import seed_states
from symbarrier.system.closed_loop import build_closed_loop

from .conftest import DATA, MODELS, ROOT

ESCAPE = DATA / "finite_escape.yaml"   # x' = x^2: x(t) = c / (1 - c t), escapes at t = 1/c
DUFFING = DATA / "duffing_escape.yaml"  # Duffing with a destabilising controller: escapes
QUIET = 2000                           # bytes of stderr a run on an escaping model may write
NON_STIFF = sorted((MODELS / "dubins").glob("*.yaml")) \
    + sorted((MODELS / "examples").glob("*.yaml"))


def _seed_loop(path, count):
    spec = load_model(path)
    return spec, build_closed_loop(spec), seed_states(spec, count, np.random.default_rng(0))


@pytest.mark.parametrize("path", NON_STIFF, ids=lambda p: p.stem)
def test_non_stiff_models_keep_adams(path):
    """Table 1 and the examples are below the switch, so their traces are unchanged."""
    spec, loop, x0 = _seed_loop(path, 100)
    assert stiffness(loop, x0, spec.synthesis.horizon) < STIFF_LIMIT


@pytest.mark.parametrize("name", ["hi_ord_4", "hi_ord_6"])
def test_stiff_chains_use_bdf_and_match_exact_solution(name):
    """x(t) = expm(A t) x0 (exact for these linear chains); the documented tolerance
    ``1e-3 * max(1, |x|)`` holds at every grid point of 20 seed traces of 10 s."""
    spec, loop, x0 = _seed_loop(MODELS / "benchmarks" / f"{name}.yaml", 20)
    assert stiffness(loop, x0, 10.0) > STIFF_LIMIT
    tr = simulate(loop, x0, 10.0, 0.1)
    assert tr.method == "cvodes-bdf" and not tr.failures.any()
    A = np.asarray(loop.jacobian(np.zeros(loop.n)))
    ref = np.stack([x0 @ expm(A * t).T for t in tr.timepts], axis=2)
    err = np.abs(tr.states - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() < 1e-3


def test_nonlinear_stiff_loop_matches_radau_reference(write_yaml):
    """A nonlinear stiff loop (fast mode -2000) against scipy Radau at rtol 1e-10."""
    path = write_yaml("""\
symbarrier: 1
states: [x1, x2]
dynamics: {x1: -2000*(x1 - sin(x2)), x2: -x2 + 0.5*x1^2 - x1*x2}
sets:
  initial: {box: {x1: [-1, 1], x2: [-1, 1]}}
  unsafe: {outside_box: {x1: [-3, 3], x2: [-3, 3]}}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
""")
    loop = build_closed_loop(load_model(path))
    x0 = np.random.default_rng(3).uniform(-1, 1, size=(2, 2))
    tr = simulate(loop, x0, 5.0, 0.1)
    assert tr.method == "cvodes-bdf"
    f = lambda t, x: np.asarray(loop.f(x)).ravel()  # noqa: E731
    jac = lambda t, x: np.asarray(loop.jacobian(x))  # noqa: E731
    for k in range(len(x0)):
        ref = solve_ivp(f, (0.0, 5.0), x0[k], method="Radau", t_eval=tr.timepts, jac=jac,
                        rtol=1e-10, atol=1e-12)
        err = np.abs(tr.states[k] - ref.y) / np.maximum(1.0, np.abs(ref.y))
        assert err.max() < 1e-3


def test_forced_method_gives_the_same_flow():
    """``stiff=False`` (Adams) on a short horizon agrees with the automatic BDF choice."""
    _, loop, x0 = _seed_loop(MODELS / "benchmarks/hi_ord_4.yaml", 3)
    a = simulate(loop, x0, 1.0, 0.1, stiff=False)
    b = simulate(loop, x0, 1.0, 0.1)
    assert (a.method, b.method) == ("cvodes-adams", "cvodes-bdf")
    np.testing.assert_allclose(a.states, b.states, atol=5e-3)


def _escape_check(tr: Traces, c: np.ndarray) -> None:
    """Points before the escape at 1/c follow c/(1-ct) (checked up to x = 5c, where the
    rtol 1e-5 integration is still within 1e-3); the grid points after it are NaN."""
    for k, ck in enumerate(c):
        t_esc = 1 / ck if ck > 0 else np.inf
        before = tr.timepts <= 0.8 * t_esc
        want = ck / (1 - ck * tr.timepts[before])
        np.testing.assert_allclose(tr.states[k, 0, before], want, rtol=1e-3)
        assert np.isnan(tr.states[k, 0, tr.timepts >= t_esc]).all()
        assert tr.escaped()[k] == (t_esc <= tr.timepts[-1])


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(c=st.lists(st.floats(-2.0, 3.0), min_size=1, max_size=4))
def test_escaping_traces_keep_points_before_escape(c, capfd):
    """Any mix of escaping and bounded traces of x' = x^2 (escape at 1/c for c > 0 within
    the 2 s horizon when c >= 0.5), with fd 2 empty afterwards."""
    loop = build_closed_loop(load_model(ESCAPE))
    c = np.array(c)
    tr = simulate(loop, c[:, None], 2.0, 0.1)
    _escape_check(tr, c)
    assert (tr.failures <= tr.escaped()).all()
    assert capfd.readouterr().err == ""


def test_simulate_cli_is_quiet_and_saves_escaping_prefixes(tmp_path):
    """The CLI on a finite-escape model: stderr (fd 2 of the subprocess) stays empty, the
    summary counts the traces that left the domain, and the .npz keeps each trace's points
    before its escape, NaN after, with the failed flags."""
    out = tmp_path / "tr.npz"
    run = subprocess.run([sys.executable, "-m", "symbarrier.cli", "simulate", str(ESCAPE),
                          "--traces", "20", "--out", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert len(run.stderr.splitlines()) <= 2, run.stderr[:2000]
    with np.load(out) as d:
        tr = Traces(d["timepts"], d["states"], tuple(d["labels"]), d["failed"])
    c = tr.initial[:, 0]
    _escape_check(tr, c)
    n_esc = int(np.sum(c * tr.timepts[-1] >= 1))
    assert 0 < n_esc < 20 and int(tr.failures.sum()) == n_esc
    assert f"{int(tr.left_box([-2], [2]).sum())} of 20 trajectories left the domain box; " \
        f"{n_esc} of them escaped to infinity before t = 10" in run.stdout
    assert "blew up" not in run.stdout and "|x|" not in run.stdout


def test_concat_and_save_keep_failed_flags(tmp_path):
    T = np.linspace(0, 1, 3)
    a = Traces(T, np.zeros((2, 1, 3)), ("x",))
    b = Traces(T, np.full((1, 1, 3), np.nan), ("x",), np.array([True]))
    j = a.concat(b)
    assert j.failures.tolist() == [False, False, True]
    assert j.escaped().tolist() == [False, False, True]
    j.save(str(tmp_path / "j.npz"))
    with np.load(tmp_path / "j.npz") as d:
        assert d["failed"].tolist() == [False, False, True]


def test_duffing_simulate_is_quiet_fast_and_keeps_prefixes(tmp_path, capfd):
    """40 Duffing trajectories, most escaping in finite time, through the CLI in this
    process (simulate --out --plot): fd 2 gets less than QUIET bytes, the run takes well under the 9 s that the
    unquiet CVODES (20000-step failing calls, a 30 MB dump) took for them, and the .npz keeps
    every trace up to its escape: a finite prefix, NaN after, the same escapes as rk4."""
    out = {m: tmp_path / f"{m}.npz" for m in ("cvodes", "rk4")}
    t0 = time.perf_counter()
    assert main(["simulate", str(DUFFING), "--traces", "40", "--out", str(out["cvodes"]),
                 "--plot", str(tmp_path / "s.svg")]) == 0
    seconds = time.perf_counter() - t0
    cap = capfd.readouterr()
    assert len(cap.err.encode()) < QUIET, cap.err[:2000]
    assert seconds < 4.0, seconds
    assert main(["simulate", str(DUFFING), "--traces", "40", "--method", "rk4",
                 "--out", str(out["rk4"])]) == 0
    assert len(capfd.readouterr().err.encode()) < QUIET
    tr = {}
    for m, path in out.items():
        with np.load(path) as d:
            tr[m] = Traces(d["timepts"], d["states"], tuple(d["labels"]), d["failed"])
    finite = {m: np.all(np.isfinite(t.states), axis=1) for m, t in tr.items()}   # (N, T)
    for f in finite.values():
        kept = f.sum(axis=1)
        assert (f == (np.arange(f.shape[1])[None, :] < kept[:, None])).all()   # a prefix
    esc = tr["cvodes"].escaped()
    assert 10 <= esc.sum() < 40 and (esc == tr["rk4"].escaped()).all()
    assert (finite["cvodes"].sum(axis=1)[esc] > 1).sum() >= 5       # more than the start
    assert np.abs(finite["cvodes"].sum(axis=1) - finite["rk4"].sum(axis=1)).max() <= 1
    assert f"{int(esc.sum())} of them escaped to infinity" in cap.out


def test_verify_plot_and_plot_are_quiet_on_escaping_model(tmp_path, capfd):
    """The synthesis' trace sampling (domain points that escape), verify --plot and plot
    (40 unclipped seed trajectories, cvodes) write less than QUIET bytes to fd 2."""
    cert, png = tmp_path / "c.json", tmp_path / "v.png"
    assert main(["verify", str(DUFFING), "--certificate", str(cert), "--plot", str(png)]) \
        in (0, 1)
    assert len(capfd.readouterr().err.encode()) < QUIET
    assert main(["plot", str(DUFFING), str(cert), "--out", str(tmp_path / "p.pdf")]) == 0
    assert len(capfd.readouterr().err.encode()) < QUIET
    assert png.stat().st_size > 10_000


def test_batch_on_escaping_model_is_quiet(tmp_path):
    """A batch job (a worker process verifying the Duffing model): the whole run's stderr is
    the progress line and the summary, far below QUIET bytes.  (Synthesis clips the vector
    field outside the domain, so its traces do not escape; this guards that path.)"""
    batch = tmp_path / "b.yaml"
    batch.write_text(f"symbarrier-batch: 1\nname: quiet\nmodels: [{DUFFING}]\nseeds: [0]\n")
    run = subprocess.run([sys.executable, "-m", "symbarrier.cli", "batch", str(batch),
                          "--out", str(tmp_path / "r.jsonl"), "--workers", "1"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode in (0, 1), run.stderr[-2000:]
    assert (tmp_path / "r.jsonl").read_text().count("\n") == 1
    assert len(run.stderr.encode()) < QUIET, run.stderr[:2000]
