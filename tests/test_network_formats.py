"""Network files in every format (issue 15): ONNX (cross-checked against onnxruntime), NNet,
MATLAB .mat, NPZ / YAML defaults and hints, content detection, and the in-memory mapping.

The ONNX files are built here with ``onnx.helper`` and the NNet / .mat files are written
here, so neither torch nor tensorflow nor MATLAB is needed.  Tests that need ``onnx`` or
``onnxruntime`` skip (with the reason) when it is not installed (``pip install .[test]``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from symbarrier import load_model
from symbarrier.cli import main
from symbarrier.errors import ModelFileError
from symbarrier.system.activations import ACTIVATIONS
from symbarrier.system.network import Layer, Network, load_network, network_from_mapping

ACTS = ("tanh", "sigmoid", "relu", "softplus", "linear")
ONNX_ACT = {"tanh": "Tanh", "sigmoid": "Sigmoid", "relu": "Relu", "softplus": "Softplus"}

MODEL = """\
symbarrier: 1
name: two_state
states: [x1, x2]
inputs: [u]
dynamics: {x1: x2, x2: -x1 + u}
controller: {network: NETFILE}
sets:
  initial: {box: {x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}
  unsafe: {outside_box: {x1: [-3, 3], x2: [-3, 3]}}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
"""


def random_layers(rng, sizes, acts):
    return [(rng.normal(0, 0.8, (sizes[k + 1], sizes[k])), rng.normal(0, 0.3, sizes[k + 1]),
             acts[k]) for k in range(len(sizes) - 1)]


def reference_forward(layers, Y):
    """A plain numpy forward pass, independent of symbarrier's."""
    f = {"tanh": np.tanh, "sigmoid": lambda z: 1 / (1 + np.exp(-z)),
         "relu": lambda z: np.maximum(z, 0), "softplus": lambda z: np.log1p(np.exp(z)),
         "linear": lambda z: z}
    v = np.asarray(Y, float)
    for W, b, a in layers:
        v = f[a](v @ W.T + b)
    return v


# -- ONNX writers (onnx.helper) ----------------------------------------------------------

def onnx_model(layers, dtype=np.float64, variant="gemm", mean=None, std=None, gain=None,
               offset=None, batch="N"):
    """A chain graph: optional Sub(mean)/Div(std), per layer Gemm (``gemm``: transB=1;
    ``gemm_t``: transB=0 with alpha/beta) or MatMul+Add, the activation, then optional
    Mul(gain)/Add(offset)."""
    onnx = pytest.importorskip("onnx")
    from onnx import TensorProto, helper, numpy_helper
    elem = TensorProto.DOUBLE if dtype == np.float64 else TensorProto.FLOAT
    inits, nodes = [], []

    def const(name, value):
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=dtype), name))
        return name

    cur, k = "x", 0

    def node(op, inputs, **attrs):
        nonlocal cur, k
        k += 1
        out = f"v{k}"
        nodes.append(helper.make_node(op, [cur, *inputs] if op != "GemmB" else inputs,
                                      [out], name=f"n{k}_{op}", **attrs))
        cur = out

    if mean is not None:
        node("Sub", [const("mean", mean)])
    if std is not None:
        node("Div", [const("std", std)])
    for i, (W, b, act) in enumerate(layers):
        if variant == "gemm":
            node("Gemm", [const(f"W{i}", W), const(f"b{i}", b)], transB=1)
        elif variant == "gemm_t":       # alpha * x @ B + beta * C with B = W.T / alpha
            node("Gemm", [const(f"W{i}", W.T / 2.0), const(f"b{i}", b / 4.0)],
                 alpha=2.0, beta=4.0)
        else:
            node("MatMul", [const(f"W{i}", W.T)])
            node("Add", [const(f"b{i}", b)])
        if ACTIVATIONS[act].name != "linear":
            node(ONNX_ACT[ACTIVATIONS[act].name], [])
    if gain is not None:
        node("Mul", [const("gain", gain)])
    if offset is not None:
        node("Add", [const("offset", offset)])
    n_in, n_out = layers[0][0].shape[1], layers[-1][0].shape[0]
    graph = helper.make_graph(
        nodes, "net", [helper.make_tensor_value_info("x", elem, [batch, n_in])],
        [helper.make_tensor_value_info(cur, elem, [batch, n_out])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model


def onnxruntime_forward(model, Y, dtype):
    ort = pytest.importorskip("onnxruntime")
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return sess.run(None, {"x": np.asarray(Y, dtype=dtype)})[0].astype(float)


def save_onnx(model, path):
    path.write_bytes(model.SerializeToString())
    return path


# -- NNet and MAT writers ----------------------------------------------------------------

def write_nnet(path, layers, lo, hi, means, ranges):
    """The NNet text format (sisl/NNet README), doubles written with repr (exact)."""
    sizes = [layers[0][0].shape[1]] + [W.shape[0] for W, _, _ in layers]
    row = lambda v: ",".join(repr(float(x)) for x in v) + ",\n"   # noqa: E731
    text = "// a test network\n// second header line\n"
    text += row([len(layers), sizes[0], sizes[-1], max(sizes)]).replace(".0", "")
    text += ",".join(str(s) for s in sizes) + ",\n0,\n"
    text += row(lo) + row(hi) + row(means) + row(ranges)
    for W, b, _ in layers:
        text += "".join(row(r) for r in W) + "".join(row([v]) for v in b)
    path.write_text(text)
    return path


def nnet_reference(layers, lo, hi, means, ranges, Y):
    """The NNet semantics: clip, normalise, ReLU hidden / linear output, un-normalise."""
    n = len(lo)
    v = (np.clip(Y, lo, hi) - means[:n]) / ranges[:n]
    for k, (W, b, _) in enumerate(layers):
        v = v @ W.T + b
        if k < len(layers) - 1:
            v = np.maximum(v, 0)
    return v * ranges[-1] + means[-1]


def cells(items):
    out = np.empty((1, len(items)), dtype=object)
    for i, item in enumerate(items):
        out[0, i] = item
    return out


def write_mat(path, layers, layout="top", act_key="act_fcns"):
    W = cells([w for w, _, _ in layers])
    b = cells([v.reshape(-1, 1) for _, v, _ in layers])
    acts = cells([{"linear": "purelin", "tanh": "tansig", "relu": "poslin"}.get(a, a)
                  for _, _, a in layers])
    if layout == "top":
        scipy.io.savemat(path, {"W": W, "b": b, act_key: acts})
    else:                            # NNV: a struct with weights / bias cells
        scipy.io.savemat(path, {"network": {"weights": W, "bias": b, act_key: acts}})
    return path


# -- ONNX --------------------------------------------------------------------------------

ONNX_CASES = [(variant, dtype) for variant in ("gemm", "gemm_t", "matmul")
              for dtype in (np.float64, np.float32)]


@pytest.mark.parametrize("variant,dtype", ONNX_CASES,
                         ids=[f"{v}-{d.__name__}" for v, d in ONNX_CASES])
def test_onnx_matches_onnxruntime(tmp_path, variant, dtype):
    """Gemm / MatMul+Add chains with Sub/Div input normalisation and Mul/Add output scaling,
    float32 and float64 initializers: symbarrier's network equals onnxruntime on 200 random
    inputs (float64: 1e-12; float32: 1e-6 relative, onnxruntime computing in float32), and
    for float32 equals the float64 evaluation of the same (exactly converted) weights."""
    rng = np.random.default_rng(7)
    acts = ["tanh", "sigmoid", "relu"] if dtype == np.float64 else \
        ["tanh", "softplus", "relu"]        # onnxruntime has no double Softplus kernel
    layers = random_layers(rng, [3, 6, 5, 2], acts + ["linear"])[:3] + \
        random_layers(rng, [2, 2], ["linear"])
    layers = [(W.astype(dtype).astype(float), b.astype(dtype).astype(float), a)
              for W, b, a in layers]
    mean, std = np.array([0.5, -1.0, 2.0]), np.array([2.0, 0.5, 4.0])
    gain, offset = np.array([3.0, -0.5]), np.array([0.25, 1.0])
    model = onnx_model(layers, dtype, variant, mean, std, gain, offset)
    net = load_network(save_onnx(model, tmp_path / "net.onnx"))
    Y = rng.uniform(-3, 3, (200, 3))
    ours = net.forward(Y)
    theirs = onnxruntime_forward(model, Y, dtype)
    rtol = 1e-12 if dtype == np.float64 else 1e-6
    np.testing.assert_allclose(ours, theirs, rtol=rtol, atol=rtol)
    exact = reference_forward(layers, (Y - mean) / std) * gain + offset
    np.testing.assert_allclose(ours, exact, rtol=1e-13, atol=1e-13)
    assert [L.activation for L in net.layers] == acts + ["linear"]


def test_onnx_scaling_after_the_last_activation_is_the_output_scaling(tmp_path):
    rng = np.random.default_rng(17)
    layers = random_layers(rng, [2, 3, 2], ["tanh", "tanh"])
    gain, offset = np.array([3.0, -0.5]), np.array([0.25, 1.0])
    model = onnx_model(layers, np.float64, "gemm", gain=gain, offset=offset)
    net = load_network(save_onnx(model, tmp_path / "net.onnx"))
    assert len(net.layers) == 2
    assert net.output_gain.tolist() == gain.tolist()
    assert net.output_offset.tolist() == offset.tolist()
    Y = rng.uniform(-3, 3, (50, 2))
    np.testing.assert_allclose(net.forward(Y), onnxruntime_forward(model, Y, np.float64),
                               rtol=1e-12, atol=1e-12)


def _graph(nodes, inits, inputs, outputs):
    onnx = pytest.importorskip("onnx")
    from onnx import helper
    model = helper.make_model(helper.make_graph(nodes, "g", inputs, outputs, inits),
                              opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    return onnx, model


def _bad_onnx_cases():
    pytest.importorskip("onnx")
    from onnx import TensorProto, helper, numpy_helper
    W = numpy_helper.from_array(np.ones((2, 2)), "W")
    c = numpy_helper.from_array(np.ones(2), "c")
    x = helper.make_tensor_value_info("x", TensorProto.DOUBLE, ["N", 2])
    y = helper.make_tensor_value_info("y", TensorProto.DOUBLE, ["N", 2])
    gemm = helper.make_node("Gemm", ["x", "W"], ["h"], name="dense")
    bad = TensorProto(name="T", data_type=TensorProto.DOUBLE, dims=[2, 2],
                      double_data=[1.0, 2.0, 3.0])            # 3 values for 4 entries
    return {
        "unsupported op": ([gemm, helper.make_node("LeakyRelu", ["h"], ["y"], name="lrelu")],
                           [W], [x], [y], "node 1 'lrelu' (LeakyRelu): the op type LeakyRelu"),
        "branch": ([gemm, helper.make_node("Tanh", ["x"], ["t"], name="side"),
                    helper.make_node("Add", ["h", "t"], ["y"], name="join")],
                   [W], [x], [y], "read by 2 nodes"),
        "two inputs": ([helper.make_node("Add", ["x", "z"], ["y"])], [], [
            x, helper.make_tensor_value_info("z", TensorProto.DOUBLE, ["N", 2])], [y],
            "2 inputs and 1 outputs"),
        "dynamic width": ([gemm, helper.make_node("Tanh", ["h"], ["y"])], [W], [
            helper.make_tensor_value_info("x", TensorProto.DOUBLE, ["N", "F"])], [y],
            "dynamic feature dimension"),
        "const / x": ([helper.make_node("Div", ["c", "x"], ["y"], name="inv")], [c], [x], [y],
                      "a constant divided by the vector"),
        "transA": ([helper.make_node("Gemm", ["x", "W"], ["y"], name="g", transA=1)], [W],
                   [x], [y], "transA = 0"),
        "gemm arity": ([helper.make_node("Gemm", ["x"], ["y"], name="g1")], [], [x], [y],
                       "expected 2 to 3 inputs"),
        "bad tensor": ([helper.make_node("MatMul", ["x", "T"], ["y"], name="mm")],
                       [bad],
                       [x], [y], "initializer 'T' cannot be read"),
        "reshape": ([helper.make_node("Reshape", ["x", "s"], ["y"], name="rs")],
                    [numpy_helper.from_array(np.array([2, 1], dtype=np.int64), "s")], [x], [y],
                    "Reshape to [2, 1] changes the vector"),
        "dead node": ([gemm, helper.make_node("Tanh", ["h"], ["y"]),
                       helper.make_node("Relu", ["W"], ["dead"], name="stray")], [W], [x],
                      [y], "'stray' (Relu) not on the chain"),
    }


@pytest.mark.parametrize("case", ["unsupported op", "branch", "two inputs", "dynamic width",
                                  "const / x", "transA", "gemm arity", "bad tensor",
                                  "reshape", "dead node"])
def test_onnx_refusals_are_exit_2(tmp_path, write_yaml, case, capsys):
    """Each graph symbarrier cannot read exactly is a ModelFileError naming the problem (the
    node and its op type for an unsupported op), and exit 2 from check-model."""
    nodes, inits, inputs, outputs, fragment = _bad_onnx_cases()[case]
    _, model = _graph(nodes, inits, inputs, outputs)
    save_onnx(model, tmp_path / "net.onnx")
    path = write_yaml(MODEL.replace("NETFILE", "net.onnx"))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert fragment in str(info.value) and "net.onnx" in str(info.value)
    assert main(["check-model", str(path)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_onnx_without_the_package_says_how_to_install(tmp_path, monkeypatch):
    import builtins

    from symbarrier.errors import BackendUnavailableError
    real = builtins.__import__

    def no_onnx(name, *args, **kwargs):
        if name == "onnx" or name.startswith("onnx."):
            raise ImportError("No module named 'onnx'")
        return real(name, *args, **kwargs)

    path = tmp_path / "net.onnx"
    path.write_bytes(b"\x08\x08\x12\x00")                 # looks like an ONNX ModelProto
    monkeypatch.setattr(builtins, "__import__", no_onnx)
    with pytest.raises(BackendUnavailableError, match=r"pip install symbarrier\[onnx\]"):
        load_network(path)


# -- NNet --------------------------------------------------------------------------------

def test_nnet_matches_its_definition_inside_and_outside_the_clip(tmp_path):
    """Clipping to [min, max], mean/range normalisation, ReLU hidden layers, linear output
    and output un-normalisation, on points inside and outside the clip box (1e-12)."""
    rng = np.random.default_rng(3)
    layers = random_layers(rng, [3, 5, 4, 2], ["relu", "relu", "linear"])
    lo, hi = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 0.5, 3.0])
    means, ranges = np.array([0.1, -0.2, 1.5, 0.3]), np.array([2.0, 2.5, 3.0, 4.0])
    path = write_nnet(tmp_path / "acas.nnet", layers, lo, hi, means, ranges)
    net = load_network(path)
    Y = rng.uniform(-4, 4, (500, 3))
    clipped = np.any((Y < lo) | (Y > hi), axis=1)
    assert clipped.sum() > 100 and (~clipped).sum() > 10
    np.testing.assert_allclose(net.forward(Y), nnet_reference(layers, lo, hi, means, ranges, Y),
                               rtol=1e-12, atol=1e-12)
    import casadi as ca
    y = ca.SX.sym("y", 3)
    f = ca.Function("f", [y], [net.sx(y)])
    np.testing.assert_allclose(np.asarray(f(Y.T)).T, net.forward(Y), rtol=1e-12, atol=1e-12)


NNET_BAD = [
    (lambda t: t.replace("\n0,\n", "\n1,\n", 1), "symmetric flag"),
    (lambda t: "\n".join(t.splitlines()[:-3]) + "\n", "need 17 more lines"),
    (lambda t: t + "1.0,\n", "unexpected lines after the last layer"),
    (lambda t: t.replace("2.0,2.5,3.0,4.0", "2.0,0.0,3.0,4.0"), "a range is 0"),
    (lambda t: t.replace("2.0,2.5,3.0,4.0", "2.0,nan,3.0,4.0"), "finite"),
]


@pytest.mark.parametrize("edit,fragment", NNET_BAD, ids=[c[1] for c in NNET_BAD])
def test_bad_nnet_files(tmp_path, edit, fragment):
    rng = np.random.default_rng(4)
    layers = random_layers(rng, [3, 4, 2], ["relu", "linear"])
    path = write_nnet(tmp_path / "n.nnet", layers, -np.ones(3), np.ones(3),
                      np.zeros(4), np.array([2.0, 2.5, 3.0, 4.0]))
    path.write_text(edit(path.read_text()))
    with pytest.raises(ModelFileError, match=fragment) as info:
        load_network(path)
    assert "n.nnet" in str(info.value)


# -- MATLAB .mat -------------------------------------------------------------------------

@pytest.mark.parametrize("layout,act_key", [("top", "act_fcns"), ("struct", "act_fcns"),
                                            ("top", "activation_fcns")])
def test_mat_layouts(tmp_path, layout, act_key):
    """ARCH-COMP W/b/act_fcns cells at the top level and the NNV struct layout, with the
    MATLAB activation names (poslin, tansig, purelin): equal to the numpy forward pass."""
    rng = np.random.default_rng(5)
    layers = random_layers(rng, [2, 6, 4, 1], ["relu", "tanh", "linear"])
    path = write_mat(tmp_path / "c.mat", layers, layout, act_key)
    net = load_network(path)
    Y = rng.uniform(-2, 2, (100, 2))
    np.testing.assert_allclose(net.forward(Y), reference_forward(layers, Y), rtol=1e-13,
                               atol=1e-13)


def test_mat_refusals(tmp_path):
    rng = np.random.default_rng(6)
    layers = random_layers(rng, [2, 3, 1], ["relu", "linear"])
    scipy.io.savemat(tmp_path / "noact.mat", {"W": cells([w for w, _, _ in layers]),
                                              "b": cells([b for _, b, _ in layers])})
    with pytest.raises(ModelFileError, match="no activation names: add a cell array act_fcns"):
        load_network(tmp_path / "noact.mat")
    scipy.io.savemat(tmp_path / "other.mat", {"K": np.eye(2)})
    with pytest.raises(ModelFileError, match="found the variables K"):
        load_network(tmp_path / "other.mat")
    v73 = tmp_path / "v73.mat"
    v73.write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(512, b" ") +
                    b"\x89HDF\r\n\x1a\n" + bytes(100))
    with pytest.raises(ModelFileError, match="'-v7'"):
        load_network(v73)


# -- content detection -------------------------------------------------------------------

def test_the_format_is_read_from_the_content_not_the_suffix(tmp_path):
    """ONNX, NNet, .mat and NPZ files under a neutral suffix load as their format; bytes of
    no known kind are an error naming the file and listing the formats."""
    rng = np.random.default_rng(8)
    layers = random_layers(rng, [2, 3, 1], ["relu", "linear"])
    Y = rng.uniform(-1, 1, (20, 2))
    ref = reference_forward(layers, Y)
    nnet = write_nnet(tmp_path / "a.txt", layers, -10 * np.ones(2), 10 * np.ones(2),
                      np.zeros(3), np.ones(3))
    mat = write_mat(tmp_path / "b.mat", layers)
    mat = mat.rename(tmp_path / "b.bin")
    npz = tmp_path / "c.npz"
    np.savez(npz, W1=layers[0][0], b1=layers[0][1], W2=layers[1][0], b2=layers[1][1],
             activations=np.array(["relu", "linear"]))
    npz = npz.rename(tmp_path / "c.dat")
    for path in (nnet, mat, npz):
        np.testing.assert_allclose(load_network(path).forward(Y), ref, rtol=1e-13, atol=1e-13)
    if pytest.importorskip("onnx"):
        onx = save_onnx(onnx_model(layers), tmp_path / "d.model")
        np.testing.assert_allclose(load_network(onx).forward(Y), ref, rtol=1e-13, atol=1e-13)
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ModelFileError, match="junk.bin.*ONNX, NNet .ACAS Xu., MATLAB"):
        load_network(junk)
    h5 = tmp_path / "keras.h5"
    h5.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(600))
    with pytest.raises(ModelFileError, match="tf2onnx"):
        load_network(h5)
    torch_zip = tmp_path / "model.pt"
    import zipfile
    with zipfile.ZipFile(torch_zip, "w") as z:
        z.writestr("archive/data.pkl", b"\x80\x02")
    with pytest.raises(ModelFileError, match="torch.onnx.export"):
        load_network(torch_zip)


def test_json_content_is_read_as_json_whatever_the_suffix(tmp_path):
    """PyYAML (YAML 1.1) reads JSON's 1e-5 as a string; JSON content is parsed as JSON."""
    path = tmp_path / "net.yaml"
    path.write_text('{"symbarrier-network": 1, "layers": [{"weights": [[1e-5, 2]], '
                    '"bias": [0], "activation": "tanh"}]}')
    assert load_network(path).layers[0].weights[0, 0] == 1e-5


# -- friendly files ----------------------------------------------------------------------

def test_npz_with_only_weights_takes_the_model_names(tmp_path, write_yaml):
    """The README's minimal .npz (W1 b1 W2 b2 activations) drives the model's input 'u'."""
    rng = np.random.default_rng(9)
    layers = random_layers(rng, [2, 4, 1], ["tanh", "linear"])
    np.savez(tmp_path / "net.npz", W1=layers[0][0], b1=layers[0][1], W2=layers[1][0],
             b2=layers[1][1], activations=np.array(["tanh", "purelin"]))
    spec = load_model(write_yaml(MODEL.replace("NETFILE", "net.npz")))
    assert spec.controller.network.inputs == ("x1", "x2")
    assert spec.controller.network.outputs == ("u",)


def test_output_size_mismatch_names_both_sizes(tmp_path, write_yaml):
    rng = np.random.default_rng(10)
    layers = random_layers(rng, [2, 4, 2], ["tanh", "linear"])
    np.savez(tmp_path / "net.npz", W1=layers[0][0], b1=layers[0][1], W2=layers[1][0],
             b2=layers[1][1], activations=np.array(["tanh", "linear"]))
    with pytest.raises(ModelFileError, match=r"2 outputs .* model has 1 inputs \['u'\]"):
        load_model(write_yaml(MODEL.replace("NETFILE", "net.npz")))


def test_transposed_weights_get_a_hint(tmp_path, write_yaml):
    rng = np.random.default_rng(11)
    layers = random_layers(rng, [2, 4, 1], ["tanh", "linear"])
    np.savez(tmp_path / "net.npz", W1=layers[0][0].T, b1=layers[0][1], W2=layers[1][0].T,
             b2=layers[1][1], activations=np.array(["tanh", "linear"]))
    with pytest.raises(ModelFileError, match=r"transposed \(Keras layout: inputs x neurons\)"):
        load_model(write_yaml(MODEL.replace("NETFILE", "net.npz")))
    square = {"layers": [{"weights": np.ones((3, 3)), "bias": np.zeros(3)}]}   # W.T: no fit
    with pytest.raises(ModelFileError) as info:
        network_from_mapping(square, expected_inputs=["a", "b"])
    assert "transposed" not in str(info.value)


def test_network_from_mapping_takes_numpy_and_checks_like_a_file():
    rng = np.random.default_rng(12)
    layers = random_layers(rng, [2, 3, 1], ["tanh", "linear"])
    mapping = {"inputs": ("x1", "x2"), "outputs": np.array(["u"]),
               "layers": tuple({"weights": W, "bias": b, "activation": a}
                               for W, b, a in layers)}
    net = network_from_mapping(mapping, source="my dict")
    assert net.inputs == ("x1", "x2") and net.outputs == ("u",)
    Y = rng.uniform(-1, 1, (10, 2))
    np.testing.assert_allclose(net.forward(Y), reference_forward(layers, Y), rtol=1e-14)
    bad = dict(mapping, layers=[{"weights": np.full((3, 2), np.nan), "bias": np.zeros(3)}])
    with pytest.raises(ModelFileError, match="my dict, key 'layers.0.weights': weights must be "
                                             "finite"):
        network_from_mapping(bad, source="my dict")
    with pytest.raises(ModelFileError, match="unsupported format version"):
        network_from_mapping(dict(mapping, **{"symbarrier-network": 2}))


def test_native_and_mapping_twins_are_equal():
    """A Network saved by to_dict and read back through network_from_mapping is the same."""
    rng = np.random.default_rng(13)
    net = Network(("a", "b"), ("u",), tuple(Layer(W, b, a) for W, b, a in random_layers(
        rng, [2, 3, 1], ["tanh", "linear"])), np.zeros(2), np.ones(2), np.ones(1), np.zeros(1))
    back = network_from_mapping(net.to_dict())
    Y = rng.uniform(-1, 1, (10, 2))
    assert np.array_equal(back.forward(Y), net.forward(Y))


def test_the_readme_network_example_loads(tmp_path, write_yaml):
    """The complete YAML example of README "Network files" is a valid network file."""
    from .conftest import MODELS
    readme = (MODELS.parent / "README.md").read_text()
    section = readme[readme.index("### Network files"):]
    block = section[section.index("```yaml\n") + 8:]
    path = tmp_path / "net.yaml"
    path.write_text(block[:block.index("```")])
    net = load_network(path)
    assert net.inputs == ("d_err", "theta_err") and net.outputs == ("u",)
    assert [L.weights.shape for L in net.layers] == [(3, 2), (1, 3)]
    assert net.input_gain.tolist() == [0.2, 0.6366] and net.output_gain.tolist() == [1.5]


def test_a_mat_file_that_decompresses_without_bound_is_refused(tmp_path, monkeypatch):
    """-v7 MAT-files compress each variable: the expanded size is counted before loadmat
    (here against a 1 MiB limit, with a 16 MiB zero matrix that compresses to ~16 KiB)."""
    from symbarrier.system.netfiles import matlab
    layers = [(np.zeros((2048, 1024)), np.zeros(2048), "relu"), (np.zeros((1, 2048)),
                                                                  np.zeros(1), "linear")]
    path = write_mat(tmp_path / "big.mat", layers)
    scipy.io.savemat(path, {"W": cells([w for w, _, _ in layers]),
                            "b": cells([b for _, b, _ in layers]),
                            "act_fcns": cells(["relu", "linear"])}, do_compression=True)
    assert path.stat().st_size < 1 << 20
    assert load_network(path).layers[0].weights.shape == (2048, 1024)     # within 1 GiB
    monkeypatch.setattr(matlab, "MAX_BINARY_BYTES", 1 << 20)
    with pytest.raises(ModelFileError, match="decompress to more than 1 MiB"):
        load_network(path)


def test_onnx_noop_ops_and_constant_nodes(tmp_path):
    """Flatten, Reshape to [-1, n], Identity, weights in Constant nodes, Sub(c, x), Mul and
    a 1-D Relu-then-Gemm tail: the same values as onnxruntime."""
    pytest.importorskip("onnx")
    from onnx import TensorProto, helper, numpy_helper
    rng = np.random.default_rng(21)
    W1, b1, W2 = rng.normal(size=(4, 3)), rng.normal(size=4), rng.normal(size=(2, 4))
    c, g = rng.normal(size=3), np.array([0.5, -2.0, 1.5])
    const = [helper.make_node("Constant", [], [name], value=numpy_helper.from_array(v, name))
             for name, v in (("W1", W1), ("b1", b1), ("W2t", W2.T.copy()), ("c", c), ("g", g),
                             ("shape", np.array([-1, 3], dtype=np.int64)))]
    nodes = const + [
        helper.make_node("Flatten", ["x"], ["f"], axis=1),
        helper.make_node("Reshape", ["f", "shape"], ["r"]),
        helper.make_node("Sub", ["c", "r"], ["s"]),          # c - x
        helper.make_node("Mul", ["s", "g"], ["m"]),
        helper.make_node("Gemm", ["m", "W1", "b1"], ["h"], transB=1),
        helper.make_node("Identity", ["h"], ["i"]),
        helper.make_node("Relu", ["i"], ["a"]),
        helper.make_node("MatMul", ["a", "W2t"], ["y"]),
    ]
    graph = helper.make_graph(nodes, "g", [helper.make_tensor_value_info(
        "x", TensorProto.DOUBLE, [1, 3])], [helper.make_tensor_value_info(
            "y", TensorProto.DOUBLE, [1, 2])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    net = load_network(save_onnx(model, tmp_path / "n.onnx"))
    assert [L.activation for L in net.layers] == ["relu", "linear"]
    Y = rng.uniform(-2, 2, (30, 3))
    theirs = np.vstack([onnxruntime_forward(model, y[None, :], np.float64) for y in Y])
    np.testing.assert_allclose(net.forward(Y), theirs, rtol=1e-12, atol=1e-12)
