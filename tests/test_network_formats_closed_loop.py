"""Issue 15 "Done when": one controller saved as YAML, NPZ, ONNX (float64 and float32), NNet
and .mat gives the same closed loop.

The Dubins model of ``models/dubins/dubins_small_net.yaml`` (2 states) is run with its own
8-neuron tanh controller written in every format that holds tanh (YAML, NPZ, ONNX float64,
ONNX float32, .mat), and with a small ReLU controller written as NNet and as its YAML twin.
``simulate --out`` traces are compared (float64 formats: to 1e-12, in fact bit for bit;
float32 ONNX: equal to the YAML of its float32-rounded weights, and within float32
accuracy of the float64 loop), and ``verify`` must certify each with the same certificate.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import symbarrier
from symbarrier.cli import main
from symbarrier.system.network import Layer, Network, load_network

from .conftest import MODELS
from .test_network_formats import onnx_model, save_onnx, write_mat, write_nnet

MODEL = (MODELS / "dubins/dubins_small_net.yaml").read_text()
NET = load_network(MODELS / "dubins/controllers/dubins_small_net.yaml")
assert "network: controllers/dubins_small_net.yaml" in MODEL


def _layers(net: Network):
    return [(L.weights, L.bias, L.activation) for L in net.layers]


def _relu_controller() -> tuple[list, np.ndarray, np.ndarray, Network]:
    """A ReLU controller, saturating u = z for |z| < 0.5 with z = 0.5 d + 2 theta, written in
    NNet's normalised coordinates (means, ranges); returns the NNet pieces and its twin."""
    means, ranges = np.array([0.125, -0.0625, 0.0]), np.array([2.0, 4.0, 0.5])
    z = np.array([[0.5, 2.0], [-0.5, -2.0], [0.5, 2.0], [-0.5, -2.0]])
    W1, b1 = z * ranges[:2], z @ means[:2] + np.array([0.0, 0.0, -0.5, 0.5])   # on y'
    W2, b2 = np.array([[1.0, -1.0, -0.5, 0.5]]) / ranges[-1], np.zeros(1)
    layers = [(W1, b1, "relu"), (W2, b2, "linear")]
    twin = Network(("d_err", "theta_err"), ("u",), tuple(Layer(*L) for L in layers),
                   means[:2], 1.0 / ranges[:2], np.full(1, ranges[-1]), np.zeros(1))
    return layers, means, ranges, twin


def _write_all(tmp_path) -> dict[str, object]:
    """Every format's network file and its model file; the model paths by format."""
    paths = {}
    NET.save(tmp_path / "net.yaml")
    paths["yaml"] = "net.yaml"
    arrays = {f"{k}{i + 1}": getattr(L, attr) for i, L in enumerate(NET.layers)
              for k, attr in (("W", "weights"), ("b", "bias"))}
    np.savez(tmp_path / "net.npz", activations=np.array([L.activation for L in NET.layers]),
             **arrays)                             # no names: the model's are used
    paths["npz"] = "net.npz"
    write_mat(tmp_path / "net.mat", _layers(NET))
    paths["mat"] = "net.mat"
    save_onnx(onnx_model(_layers(NET), np.float64), tmp_path / "net64.onnx")
    paths["onnx64"] = "net64.onnx"
    save_onnx(onnx_model(_layers(NET), np.float32), tmp_path / "net32.onnx")
    paths["onnx32"] = "net32.onnx"
    rounded = Network(NET.inputs, NET.outputs, tuple(
        Layer(L.weights.astype(np.float32).astype(float), L.bias.astype(np.float32)
              .astype(float), L.activation) for L in NET.layers),
        NET.input_offset, NET.input_gain, NET.output_gain, NET.output_offset)
    rounded.save(tmp_path / "net32.yaml")
    paths["yaml32"] = "net32.yaml"
    layers, means, ranges, twin = _relu_controller()
    write_nnet(tmp_path / "relu.nnet", layers, np.full(2, -10.0), np.full(2, 10.0), means,
               ranges)
    paths["nnet"] = "relu.nnet"
    twin.save(tmp_path / "relu.yaml")
    paths["relu_yaml"] = "relu.yaml"
    models = {}
    for fmt, net in paths.items():
        models[fmt] = tmp_path / f"model_{fmt}.yaml"
        models[fmt].write_text(MODEL.replace("controllers/dubins_small_net.yaml", net))
    return models


def _traces(model, out) -> np.ndarray:
    assert main(["simulate", str(model), "--traces", "8", "--horizon", "5", "--method", "rk4",
                 "--out", str(out)]) == 0
    with np.load(out) as data:
        return data["states"]


def test_every_format_gives_the_same_closed_loop(tmp_path, capsys):
    pytest.importorskip("onnx")
    models = _write_all(tmp_path)
    tr = {fmt: _traces(m, tmp_path / f"{fmt}.npz") for fmt, m in models.items()}
    capsys.readouterr()
    assert np.all(np.isfinite(tr["yaml"])) and np.ptp(tr["yaml"]) > 0.5
    for fmt in ("npz", "mat", "onnx64"):
        np.testing.assert_allclose(tr[fmt], tr["yaml"], rtol=0, atol=1e-12, err_msg=fmt)
    assert np.array_equal(tr["onnx32"], tr["yaml32"])          # float32 -> float64 is exact
    np.testing.assert_allclose(tr["onnx32"], tr["yaml"], rtol=0, atol=1e-6)   # 5e-8 measured
    assert np.abs(tr["onnx32"] - tr["yaml"]).max() > 0          # the float32 rounding shows
    np.testing.assert_allclose(tr["nnet"], tr["relu_yaml"], rtol=0, atol=1e-12)


def _certificate(model, tmp_path, fmt) -> dict:
    out = tmp_path / f"cert_{fmt}.json"
    cert = symbarrier.verify(model, seed=0, certificate=out)
    assert cert.safe, f"{fmt}: {cert.message}"
    doc = json.loads(out.read_text())
    return {"coefficients": doc["generator"]["coefficients"], "level": doc["level"],
            "verdicts": {k: v["verdict"] for k, v in doc["conditions"].items()}}


def test_every_format_certifies_the_same_way(tmp_path):
    """verify on every format: certified, and the float64 formats with the same certificate
    (the same coefficients and level, bit for bit), float32 ONNX with the certificate of the
    YAML file of its float32-rounded weights; float32 ONNX and NNet with a certificate close
    to their float64 / YAML twins'."""
    pytest.importorskip("onnx")
    models = _write_all(tmp_path)
    certs = {fmt: _certificate(m, tmp_path, fmt) for fmt, m in models.items()}
    for fmt in ("npz", "mat", "onnx64"):
        assert certs[fmt] == certs["yaml"], fmt
    assert certs["onnx32"] == certs["yaml32"]
    for fmt, twin in (("onnx32", "yaml"), ("nnet", "relu_yaml")):
        assert certs[fmt]["verdicts"] == certs[twin]["verdicts"]
        np.testing.assert_allclose(certs[fmt]["coefficients"], certs[twin]["coefficients"],
                                   rtol=1e-6, atol=1e-9)    # measured: 1.3e-9 and 4e-16
