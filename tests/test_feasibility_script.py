"""The helpers of scripts/feasibility_quadratic_form.py (the measurements of docs/verifier.md,
"The quadrotor's band Lie query") compute what their docstrings say."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

PATH = Path(__file__).resolve().parents[1] / "scripts/feasibility_quadratic_form.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("feasibility_quadratic_form", PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _net(layers, n_in):
    return SimpleNamespace(
        input_offset=np.zeros(n_in), input_gain=np.ones(n_in),
        layers=[SimpleNamespace(weights=np.asarray(W, float), bias=np.asarray(b, float),
                                activation=a) for W, b, a in layers],
        output_gain=np.ones(len(layers[-1][1])), output_offset=np.zeros(len(layers[-1][1])))


def test_lam_is_the_largest_dW_dt_on_the_level_set(script):
    """lam(A) = max of 2 e^T Ps A e over e^T Ps e = 1 (samples reach it from below)."""
    rng = np.random.default_rng(0)
    L = rng.normal(size=(3, 3))
    Ps = L @ L.T + 3 * np.eye(3)
    A = rng.normal(size=(3, 3)) - 2 * np.eye(3)
    met = script.Metric(Ps)
    E = script.on_surface(Ps, rng.normal(size=(20000, 3)))
    dW = 2 * np.einsum("bi,ij,bj->b", E, Ps, E @ A.T)
    lam = met.lam(A)
    assert dW.max() <= lam + 1e-9
    assert dW.max() >= lam - 0.05 * abs(lam)
    assert met.lam(-np.eye(3)) == pytest.approx(-2.0)


def test_cancellation_counts_the_lost_signs(script):
    """u = 2 x - x through two linear neurons: |W| paths give 3, |du/dx| = 1."""
    net = _net([([[1.0], [1.0]], [0.0, 0.0], "purelin"), ([[2.0, -1.0]], [0.0], "purelin")], 1)
    assert script.cancellation(net, np.zeros(1)) == pytest.approx(3.0)
    pos = _net([([[1.0], [2.0]], [0.0, 0.0], "tansig"), ([[1.0, 0.5]], [0.0], "purelin")], 1)
    assert script.cancellation(pos, np.array([0.3])) == pytest.approx(1.0)


def test_zonotope_contains_the_sampled_outputs(script):
    rng = np.random.default_rng(1)
    net = _net([(rng.normal(size=(8, 3)), rng.normal(size=8), "tansig"),
                (rng.normal(size=(8, 8)), rng.normal(size=8), "tansig"),
                (rng.normal(size=(2, 8)), rng.normal(size=2), "purelin")], 3)
    c, r = rng.normal(size=3), np.array([0.2, 0.5, 0.1])
    X = rng.uniform(c - r, c + r, size=(5000, 3))

    def forward(x):
        v = x
        for layer in net.layers:
            z = v @ layer.weights.T + layer.bias
            v = z if layer.activation == "purelin" else np.tanh(z)
        return v
    U = forward(X)
    mid = forward(c[None])[0]   # the zonotope's centre differs: test the half width only
    half = script.zonotope(net, c, r)
    assert np.all(0.5 * (U.max(0) - U.min(0)) <= half + 1e-9)
    assert np.all(np.abs(U - mid) <= 2 * half + 1e-9)
