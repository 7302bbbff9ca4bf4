"""Tests of the CMA-ES controller training (symbarrier.train), paper §4.2."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from symbarrier.errors import BackendUnavailableError, UsageError
from symbarrier.train import cli, cmaes, dubins
from symbarrier.train.cmaes import TrainConfig, TrainingHistory, TrainResult

THETA_R = math.pi / 4


def _random_params(hidden: int, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.standard_normal((count, dubins.n_params(hidden)))


def _fake_result(hidden: int = 4, seed: int = 3) -> TrainResult:
    """A TrainResult built by hand (no cma needed), with awkward floats."""
    w = _random_params(hidden, 1, seed)[0]
    w[0], w[1], w[-1] = 1e-05, -3.0e16, 0.1  # exponent forms and a plain decimal
    snap = ((0, "random initial weights", 2.0, w),)
    hist = TrainingHistory((1.0,), (2.0,), (0.5,), (1.0,), (8,), snap)
    cfg = TrainConfig(hidden=hidden)
    return TrainResult(weights=w, cost=1.0, history=hist, seconds=0.1, config=cfg)


# --------------------------------------------------------------------------- conventions
def test_signed_distance_left_is_positive():
    # path along +y (theta_r = 0): the left normal is (-1, 0)
    path = dubins.Path(np.array([[0.0, 0.0], [0.0, 10.0]]))
    d, th = path.errors(np.array([-1.0, 2.0]), np.array([3.0, 4.0]), np.array([0.0, 0.3]))
    np.testing.assert_allclose(d, [1.0, -2.0])
    np.testing.assert_allclose(th, [0.0, -0.3])
    # paper eq. (5) for a line through the origin: d = -x cos(theta_r) + y sin(theta_r)
    line = dubins.straight_path(THETA_R, length=100.0)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(5, 30, 20), rng.uniform(5, 30, 20)
    d, _ = line.errors(x, y, np.zeros(20))
    np.testing.assert_allclose(d, -x * math.cos(THETA_R) + y * math.sin(THETA_R), atol=1e-12)


def test_start_states_reproduce_errors():
    path = dubins.Path(np.array(dubins.DEFAULT_PATH))
    e = np.array([[-1.0, 0.3], [0.5, -0.2]])
    s = dubins.start_states(path, e, along=1.0)
    d, th = path.errors(s[:, 0], s[:, 1], s[:, 2])
    np.testing.assert_allclose(np.stack([d, th], 1), e, atol=1e-12)


@pytest.mark.parametrize("theta_r", [THETA_R, -2.0, 0.3])
def test_simulator_matches_verification_error_dynamics(theta_r):
    """Finite differences of the simulated d_err, theta_err on a straight path equal
    d' = -V sin(theta_r - th) cos(theta_r) + V cos(theta_r - th) sin(theta_r), th' = -u."""
    hidden, dt, V = 6, 1e-6, 1.0
    line = dubins.straight_path(theta_r, length=1e3)
    rng = np.random.default_rng(2)
    errs = np.stack([rng.uniform(-5, 5, 25), rng.uniform(-1.5, 1.5, 25)], axis=1)
    starts = dubins.start_states(line, errs, along=500.0)
    sc = dubins.Scenario(line, starts, steps=1, end_weight=0.0)
    params = _random_params(hidden, 3, seed=4)
    _, r = dubins.simulate(params, hidden, sc, dt=dt, V=V, record=True)
    d0, th0, u0 = r.d_err[0], r.theta_err[0], r.u[0]
    np.testing.assert_allclose(d0, np.broadcast_to(errs[:, 0], d0.shape), atol=1e-9)
    d_dot = (-V * np.sin(theta_r - th0) * np.cos(theta_r)
             + V * np.cos(theta_r - th0) * np.sin(theta_r))
    np.testing.assert_allclose((r.d_err[1] - d0) / dt, d_dot, atol=1e-5)
    np.testing.assert_allclose((r.theta_err[1] - th0) / dt, -u0, atol=1e-5)
    np.testing.assert_allclose(d_dot, V * np.sin(th0), atol=1e-12)


def test_stabilizing_direction():
    """u = tanh(d + 2 theta) steers back: on the left (d > 0) the car turns right (u > 0),
    which makes theta_err decrease and then d_err decrease."""
    p = dubins.flatten(np.array([[1.0, 2.0]]), [0.0], [3.0], 0.0)
    d, th, _ = dubins.simulate_error_dynamics(p, 1, [2.0, -2.0], [0.0, 0.0], horizon=20.0)
    assert np.all(np.abs(d) < 0.2) and np.all(np.abs(th) < 0.1)


# --------------------------------------------------------------------------- cost
def _scalar_cost(
    w: np.ndarray, hidden: int, sc: dubins.Scenario, dt: float, V: float = 1.0
) -> float:
    """Independent per-individual reference: plain Python loops and math functions."""
    W1 = w[: 2 * hidden].reshape(hidden, 2)
    b1, w2, b2 = w[2 * hidden : 3 * hidden], w[3 * hidden : 4 * hidden], w[4 * hidden]
    pts = sc.path.waypoints
    total = 0.0
    for x, y, th in sc.starts:
        for k in range(sc.steps + 1):
            best = None
            for (ax, ay), (bx, by) in zip(pts[:-1], pts[1:]):
                L = math.hypot(bx - ax, by - ay)
                ux, uy = (bx - ax) / L, (by - ay) / L
                t = min(max((x - ax) * ux + (y - ay) * uy, 0.0), L)
                px, py = x - (ax + t * ux), y - (ay + t * uy)
                dist = math.hypot(px, py)
                if best is None or dist < best[0]:
                    side = -uy * px + ux * py
                    best = (dist, dist if side >= 0 else -dist, math.atan2(ux, uy))
            d = best[1]
            e = (best[2] - th + math.pi) % (2 * math.pi) - math.pi
            z = sum(w2[i] * math.tanh(W1[i, 0] * d + W1[i, 1] * e + b1[i]) for i in range(hidden))
            u = math.tanh(z + b2)
            wd, wt, wu = sc.stage_weights
            total += sc.weight * (wd * d * d + wt * e * e + wu * u * u)
            if abs(d) > dubins.DOMAIN_D or abs(e) > dubins.DOMAIN_THETA:
                total += sc.weight * sc.exit_penalty
            if k < sc.steps:
                dth = u * dt
                chord = V * dt * (math.sin(dth / 2) / (dth / 2) if dth else 1.0)
                x += chord * math.sin(th + dth / 2)
                y += chord * math.cos(th + dth / 2)
                th += dth
        ex, ey = sc.path.end
        total += sc.weight * sc.end_weight * ((x - ex) ** 2 + (y - ey) ** 2)
    return total


def test_population_cost_equals_per_individual_loop():
    hidden = 4
    cfg = TrainConfig(hidden=hidden, domain_horizon=3.0, domain_exit_penalty=7.0)
    scenarios = cmaes.build_scenarios(cfg)
    assert [s.name for s in scenarios] == ["path", "domain"]
    params = _random_params(hidden, 6, seed=5)
    vec = dubins.scenario_cost(params, hidden, scenarios, dt=cfg.dt)
    loop = np.array(
        [dubins.scenario_cost(p[None], hidden, scenarios, dt=cfg.dt)[0] for p in params]
    )
    np.testing.assert_allclose(vec, loop, rtol=1e-12)
    # an independent scalar implementation (on a shortened horizon to stay fast)
    short = [dubins.Scenario(s.path, s.starts, 40, s.end_weight, s.weight, s.name,
                             s.stage_weights, s.exit_penalty) for s in scenarios]
    vec = dubins.scenario_cost(params[:2], hidden, short, dt=cfg.dt)
    ref = [sum(_scalar_cost(p, hidden, s, cfg.dt) for s in short) for p in params[:2]]
    np.testing.assert_allclose(vec, ref, rtol=1e-9)


def test_paper_cost_terms():
    # zero network (u = 0) exactly on a straight path: only the end-point term is left
    line = dubins.Path(np.array([[0.0, 0.0], [0.0, 10.0]]))
    sc = dubins.Scenario(line, dubins.start_states(line, np.zeros((1, 2))), steps=50)
    c, _ = dubins.simulate(np.zeros((1, dubins.n_params(3))), 3, sc, dt=0.1)
    np.testing.assert_allclose(c, [1e3 * 5.0**2])


# --------------------------------------------------------------------------- training
@pytest.mark.train
def test_short_training_decreases_cost_and_is_reproducible():
    kw = dict(seed=7, iterations=3, population=8, progress=False)
    r1 = cmaes.train_controller(5, **kw)
    r2 = cmaes.train_controller(5, **kw)
    initial = r1.history.snapshots[0][2]
    assert r1.history.snapshots[0][0] == 0
    assert r1.cost < initial
    assert list(r1.history.best_so_far) == sorted(r1.history.best_so_far, reverse=True)
    assert len(r1.history.best_cost) == 3 and r1.history.evaluations[-1] == 24
    assert r1.weights.shape == (21,)
    np.testing.assert_array_equal(r1.weights, r2.weights)
    assert r1.cost == r2.cost and r1.history.best_cost == r2.history.best_cost
    # the reported cost is the cost of the returned weights
    sc = cmaes.build_scenarios(r1.config)
    np.testing.assert_allclose(dubins.scenario_cost(r1.weights, 5, sc, dt=r1.config.dt), [r1.cost])
    r3 = cmaes.train_controller(5, **{**kw, "seed": 8})
    assert not np.array_equal(r1.weights, r3.weights)


@pytest.mark.train
def test_training_does_not_touch_global_numpy_random_state():
    np.random.seed(123)
    expected = np.random.rand()
    np.random.seed(123)
    cmaes.train_controller(2, iterations=1, population=4, progress=False)
    assert np.random.rand() == expected


def test_bad_options_raise_value_error_naming_them():
    with pytest.raises(ValueError, match="--neurons"):
        cmaes.train_controller(0, progress=False)
    with pytest.raises(ValueError, match="--population"):
        cmaes.train_controller(3, population=1, progress=False)
    with pytest.raises(ValueError, match="waypoints"):
        cmaes.train_controller(3, path=[(0.0, 0.0)], progress=False)


# --------------------------------------------------------------------------- files
def _forward(layers, d, th):
    h = np.asarray(layers[0]["weights"]) @ np.array([d, th]) + np.asarray(layers[0]["bias"])
    return np.tanh(np.asarray(layers[1]["weights"]) @ np.tanh(h) + np.asarray(layers[1]["bias"]))


def test_network_yaml_round_trip(tmp_path: Path):
    res = _fake_result(hidden=4)
    out = cmaes.save_network_yaml(res, tmp_path / "net.yaml")
    doc = yaml.safe_load(out.read_text())
    assert doc["symbarrier-network"] == 1
    assert doc["inputs"] == ["d_err", "theta_err"] and doc["outputs"] == ["u"]
    l1, l2 = doc["layers"]
    assert l1["activation"] == "tansig" and l2["activation"] == "tansig"
    assert np.shape(l1["weights"]) == (4, 2) and np.shape(l1["bias"]) == (4,)
    assert np.shape(l2["weights"]) == (1, 4) and np.shape(l2["bias"]) == (1,)
    flat = dubins.flatten(l1["weights"], l1["bias"], l2["weights"], l2["bias"][0])
    assert all(isinstance(v, float) for v in flat.tolist())
    np.testing.assert_array_equal(flat, res.weights)  # exact: floats written with repr
    net = dubins.unflatten(res.weights, 4)
    for d, th in [(0.3, -0.2), (-4.0, 1.5), (5.0, -1.56)]:
        u = dubins.policy(net, np.array([[d]]), np.array([[th]]))[0, 0]
        np.testing.assert_allclose(_forward(doc["layers"], d, th), [u], rtol=1e-14)


@pytest.mark.parametrize("x", [1e-05, -3e16, 0.1, -0.0, 5e-324, 1.0, 123456789.0, 2.5e-300])
def test_format_float_reads_back_exactly(x):
    s = cmaes.format_float(x)
    assert yaml.safe_load(s) == x and isinstance(yaml.safe_load(s), float)


def test_model_yaml_and_history(tmp_path: Path):
    res = _fake_result(hidden=4)
    net = cmaes.save_network_yaml(res, tmp_path / "controllers" / "dubins_tansig_4.yaml")
    model = cmaes.save_model_yaml(res, tmp_path / "dubins_tansig_4.yaml", net)
    doc = yaml.safe_load(model.read_text())
    assert doc["symbarrier"] == 1 and doc["name"] == "dubins_tansig_4"
    assert doc["controller"]["network"] == "controllers/dubins_tansig_4.yaml"
    assert (model.parent / doc["controller"]["network"]).resolve() == net.resolve()
    assert doc["parameters"] == {"V": 1.0, "theta_r": math.pi / 4}
    assert doc["states"] == ["d_err", "theta_err"] and doc["synthesis"]["gamma"] == 1e-6
    assert "(seed 0)" in doc["description"]
    hist = cmaes.save_history_json(res, tmp_path / "h.history.json")
    import json

    h = json.loads(hist.read_text())
    assert h["snapshots"][0]["parameters"] == res.weights.tolist()
    assert h["iterations"][0]["sigma"] == 0.5


# --------------------------------------------------------------------------- CLI
def _parse(argv):
    parser = argparse.ArgumentParser(prog="symbarrier")
    sub = parser.add_subparsers(dest="command")
    cli.register(sub)
    return parser.parse_args(argv)


def test_cli_rejects_zero_neurons(capsys):
    args = _parse(["train", "--neurons", "0"])
    assert args.func is cli.run
    with pytest.raises(UsageError, match="--neurons"):   # run raises; main maps it to 2
        args.func(args)
    assert cli.main(["train", "--neurons", "0"]) == 2
    err = capsys.readouterr().err
    assert "--neurons" in err and "positive" in err and "Traceback" not in err
    assert err.count("\n") == 1


@pytest.mark.parametrize(
    "argv, option",
    [
        (["--path", "0,0;1"], "--path"),
        (["--iterations", "0"], "--iterations"),
        (["--dt", "-1"], "--dt"),
        (["--out", "net.txt"], "--out"),
    ],
)
def test_cli_bad_input_names_the_option(capsys, argv, option):
    assert cli.main(["train", "--neurons", "3", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert option in err and err.count("\n") == 1


def test_cli_missing_cma_returns_3(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)  # makes `import cma` raise ImportError
    args = _parse(["train", "--neurons", "3", "--no-progress"])
    with pytest.raises(BackendUnavailableError):
        cli.run(args)
    assert cli.main(["train", "--neurons", "3", "--no-progress"]) == 3
    assert "pip install 'symbarrier[train]'" in capsys.readouterr().err


@pytest.mark.train
def test_cli_writes_network_model_and_history(tmp_path: Path, capsys):
    out = tmp_path / "c" / "net.yaml"
    args = _parse(["train", "--neurons", "2", "--iterations", "2", "--population", "6",
                   "--out", str(out), "--model-out", str(tmp_path / "m.yaml"), "--no-progress"])
    assert cli.run(args) == 0
    assert out.exists() and (tmp_path / "c" / "net.history.json").exists()
    model = yaml.safe_load((tmp_path / "m.yaml").read_text())
    assert model["controller"]["network"] == "c/net.yaml"


def test_importing_train_does_not_import_cma():
    import subprocess

    code = "import sys, symbarrier.train, symbarrier.train.cli; print('cma' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    assert out.stdout.strip() == "False"
