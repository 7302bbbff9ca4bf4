"""The shipped dimension benchmarks (models/benchmarks/, scripts/make_benchmarks.py) load,
have the documented shapes, and no simulated trajectory from X0 reaches U.

These are SAFE systems meant for scripts/bench_dimension.py; certifying them, the re-check
and a sampling check of their certificates are tested in tests/test_second_order_benchmarks.py
(slow).
"""

from __future__ import annotations

import numpy as np
import pytest

import symbarrier
from symbarrier.cli import main as cli_main
from symbarrier.simulation import simulate
from symbarrier.system.closed_loop import build_closed_loop

from .conftest import MODELS

BENCH = MODELS / "benchmarks"
#: name -> (states, network layer sizes (inputs, hidden..., outputs) or None)
SHAPES = {
    "hi_ord_4": (4, None),
    "hi_ord_6": (6, None),
    "hi_ord_8": (8, None),
    "cartpole_tanh": (4, (4, 8, 1)),
    "quadrotor2d_tanh": (6, (6, 64, 64, 2)),
}


def test_the_five_benchmarks_are_shipped():
    assert sorted(p.stem for p in BENCH.glob("*.yaml")) == sorted(SHAPES)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_check_model_passes(name, capsys):
    assert cli_main(["check-model", str(BENCH / f"{name}.yaml")]) == 0
    assert name in capsys.readouterr().out


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_shapes_and_header(name):
    spec = symbarrier.load_model(BENCH / f"{name}.yaml")
    n, layers = SHAPES[name]
    assert spec.n_states == n
    assert "# Source:" in (BENCH / f"{name}.yaml").read_text()
    net = spec.controller.network if spec.controller is not None else None
    if layers is None:
        assert net is None and not spec.inputs
        return
    sizes = (net.layers[0].weights.shape[1], *(L.bias.size for L in net.layers))
    assert sizes == layers
    assert [L.activation for L in net.layers] == ["tansig"] * (len(layers) - 2) + ["purelin"]
    for a, b in zip(net.layers, net.layers[1:]):
        assert b.weights.shape[1] == a.weights.shape[0]


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_origin_is_the_equilibrium(name):
    """The closed loop evaluates to finite values, is 0 at the origin (the networks are
    shifted to hover / zero force there) and its linearisation is Hurwitz."""
    spec = symbarrier.load_model(BENCH / f"{name}.yaml")
    loop = build_closed_loop(spec)
    rng = np.random.default_rng(0)
    X = rng.uniform(spec.domain.lo, spec.domain.hi, (200, spec.n_states))
    assert np.all(np.isfinite(loop(X)))
    assert np.max(np.abs(loop(np.zeros((1, spec.n_states))))) < 1e-9
    J = np.asarray(loop.jacobian(np.zeros(spec.n_states)))
    assert np.max(np.linalg.eigvals(J).real) < 0


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_traces_from_x0_never_reach_unsafe(name):
    """30 seeded initial states of X0 simulated 10 s (RK4 with a step h of
    |lambda_max| h <= 1, so the stiff chains stay stable): every point stays out of U and
    inside the domain, and the states decay."""
    spec = symbarrier.load_model(BENCH / f"{name}.yaml")
    loop = build_closed_loop(spec)
    rng = np.random.default_rng(1)
    x0 = spec.initial.sample(rng, 30, spec.domain)
    rho = np.max(np.abs(np.linalg.eigvals(np.asarray(loop.jacobian(np.zeros(spec.n_states))))))
    tr = simulate(loop, x0, horizon=10.0, time_step=0.05, method="rk4",
                  substeps=int(np.ceil(0.05 * rho)))
    pts = tr.states.transpose(0, 2, 1).reshape(-1, spec.n_states)
    assert np.all(np.isfinite(pts))
    assert not np.any(spec.unsafe.contains(pts))
    assert np.all(spec.domain.contains(pts))
    start = np.max(np.abs(tr.states[:, :, 0]))
    assert np.max(np.abs(tr.states[:, :, -1])) < 0.5 * start
