"""Models built in Python: ``load_model``/``verify`` of a mapping in the model-file schema,
numpy weights, the same checks and messages as a file, and the canonical hash that pairs
a certificate with its model."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.conditions.from_certificate import check_pairing
from symbarrier.errors import CertificateError, ExpressionError, ModelFileError, UsageError
from symbarrier.model.inmemory import canonical_sha256, plain_document
from symbarrier.model.loader import load_model

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "dubins" / "dubins_small_net.yaml"
NETWORK = ROOT / "models" / "dubins" / "controllers" / "dubins_small_net.yaml"


def python_twin(dtype=np.float64) -> dict:
    """The shipped 2-state network model as a dict, its network inline with numpy weights."""
    d = yaml.safe_load(MODEL.read_text())
    net = yaml.safe_load(NETWORK.read_text())
    for layer in net["layers"]:
        layer["weights"] = np.array(layer["weights"], dtype=dtype)
        layer["bias"] = np.array(layer["bias"], dtype=dtype)
    del net["symbarrier-network"]                  # optional in a mapping
    d["controller"] = {"network": net}
    return d


def _without(cert: Certificate, *keys: str) -> dict:
    """The certificate's document without ``keys`` and without the conditions' seconds."""
    d = cert.to_dict()
    for k in keys:
        d.pop(k)
    d["conditions"] = {q: {k: v for k, v in c.items() if k != "seconds"}
                       for q, c in d["conditions"].items()}
    return d


@pytest.fixture(scope="module")
def twins():
    file_cert = symbarrier.verify(MODEL, seed=0)
    d = python_twin()
    return file_cert, symbarrier.verify(d, seed=0), d


def test_python_twin_gets_the_file_twins_certificate(twins):
    """The issue's "done when": every field equal but the model's name and hash and the
    timings (``timings`` and the conditions' ``seconds``); the coefficients bit for bit."""
    file_cert, dict_cert, d = twins
    assert file_cert.safe and dict_cert.safe
    assert _without(dict_cert, "model", "model_sha256", "timings") == \
        _without(file_cert, "model", "model_sha256", "timings")
    assert np.array(dict_cert.generator.coefficients).tobytes() == \
        np.array(file_cert.generator.coefficients).tobytes()
    assert dict_cert.level == file_cert.level and dict_cert.iterations == file_cert.iterations
    assert [c["verdict"] for c in dict_cert.conditions.values()] == ["proved"] * 3
    assert dict_cert.model == "<dict>" and file_cert.model == str(MODEL)
    assert dict_cert.model_sha256 == canonical_sha256(plain_document(d, "<dict>"))
    assert dict_cert.model_sha256 != file_cert.model_sha256


def test_certificates_pair_with_their_own_model_only(twins, tmp_path):
    file_cert, dict_cert, d = twins
    dict_spec, file_spec = load_model(d), load_model(MODEL)
    assert check_pairing(dict_spec, dict_cert) and check_pairing(file_spec, file_cert)
    dict_cert.save(tmp_path / "c.json")
    assert check_pairing(dict_spec, Certificate.load(tmp_path / "c.json"))
    with pytest.raises(CertificateError, match="belongs to the model <dict>"):
        check_pairing(file_spec, dict_cert)
    with pytest.raises(CertificateError, match="belongs to the model"):
        check_pairing(dict_spec, file_cert)
    edited = copy.deepcopy(d)
    edited["synthesis"]["gamma"] = 2e-6
    assert not check_pairing(load_model(edited), dict_cert)        # same name, edited
    named = load_model(d, source="dubins_in_python")        # pairs by the content's hash
    assert named.path == "dubins_in_python" and named.sha256 == dict_spec.sha256
    assert check_pairing(named, dict_cert)
    with pytest.raises(CertificateError, match="belongs to the model <dict>"):
        check_pairing(load_model(edited, source="dubins_in_python"), dict_cert)


def test_recheck_of_a_python_model(twins):
    _, dict_cert, d = twins
    assert symbarrier.recheck(d, dict_cert).ok


def test_canonical_hash_is_of_the_content():
    """Key order does not matter, values do; arrays hash as lists of float64 values."""
    d = python_twin()
    h = canonical_sha256(plain_document(d, "<dict>"))
    reordered = dict(reversed(list(copy.deepcopy(d).items())))
    assert canonical_sha256(plain_document(reordered, "<dict>")) == h
    lists = copy.deepcopy(d)
    for layer in lists["controller"]["network"]["layers"]:
        layer["weights"] = layer["weights"].tolist()
        layer["bias"] = layer["bias"].tolist()
    assert canonical_sha256(plain_document(lists, "<dict>")) == h
    changed = copy.deepcopy(d)
    changed["controller"]["network"]["layers"][0]["weights"][0, 0] += 1e-16 * 2
    assert canonical_sha256(plain_document(changed, "<dict>")) != h
    text = json.dumps(plain_document(d, "<dict>"), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=False)
    import hashlib
    assert hashlib.sha256(text.encode()).hexdigest() == h      # what the README says


def test_float32_weights_are_their_exact_doubles():
    w32 = load_model(python_twin(np.float32)).controller.network
    w64 = load_model(MODEL).controller.network
    for a, b in zip(w32.layers, w64.layers):
        assert a.weights.dtype == np.float64
        assert np.array_equal(a.weights, b.weights.astype(np.float32).astype(np.float64))


def test_network_path_in_a_mapping_is_relative_to_source():
    d = yaml.safe_load(MODEL.read_text())
    spec = load_model(d, source=str(MODEL.parent / "in_python"))
    assert spec.controller.network.layers[0].weights.shape == (8, 2)
    with pytest.raises(ModelFileError, match="referenced from controller.network") as info:
        load_model(d, source="/nonexistent/in_python")
    assert info.value.key == "controller.network"


def _set(d: dict, path: tuple, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


MUTATIONS = [
    # (key path to replace, value, fragment, error key)
    (("controller", "network", "layers", 0, "weights"), np.zeros((2, 8)),
     "layer 1 weights must be a ? x 2 matrix", "controller.network.layers.0.weights"),
    (("controller", "network", "layers", 1, "activation"), "tansgi",
     "did you mean 'tansig'", "controller.network.layers.1.activation"),
    (("dynamics", "theta_err"), "-u + w", "undeclared name 'w'", "dynamics.theta_err"),
    (("dynamcs",), {}, "did you mean 'dynamics'", "dynamcs"),
    (("sets", "initial", "box", "d_err"), [1, -1], "empty or inverted bounds",
     "sets.initial.box.d_err"),
    (("synthesis", "gamma"), -1.0, "expected a number > 0", "synthesis.gamma"),
    (("parameters", "d_err"), 1.0, "declared twice (in states and parameters", "parameters"),
    (("symbarrier",), 2, "unsupported format version 2", "symbarrier"),
]


@pytest.mark.parametrize("path, value, fragment, key", MUTATIONS)
def test_a_mapping_gets_the_files_message(tmp_path, path, value, fragment, key):
    """The same error from a mapping and from its YAML file (network inline in both): the
    same message and key path; the file's names its line, the mapping's has none."""
    bad = _set(python_twin(), path, value)
    file = tmp_path / "twin.yaml"
    file.write_text(yaml.safe_dump(plain_document(bad, "<dict>"), sort_keys=False))
    with pytest.raises(ModelFileError) as from_file:
        load_model(file)
    with pytest.raises(ModelFileError) as from_dict:
        symbarrier.verify(bad)
    f, m = from_file.value, from_dict.value
    assert fragment in m.detail and m.detail == f.detail
    assert m.key == f.key == key and type(m) is type(f)
    assert f.file == str(file) and isinstance(f.line, int)
    assert m.file == "<dict>" and m.line is None
    assert str(m) == f"<dict>, key '{key}': {m.detail}"
    with pytest.raises(ModelFileError) as named:
        load_model(bad, source="my_model")
    assert str(named.value).startswith(f"my_model, key '{key}': ")


def test_inline_network_in_a_yaml_file_names_its_line(write_yaml):
    text = MODEL.read_text().replace(
        "  network: controllers/dubins_small_net.yaml",
        "  network:\n    layers:\n      - {weights: [[1.0, 2.0, 3.0]], bias: [0.0]}")
    with pytest.raises(ModelFileError, match=r"1 x 2|\? x 2") as info:
        load_model(write_yaml(text))
    assert info.value.key == "controller.network.layers.0.weights" and info.value.line == 14


@pytest.mark.parametrize("value, key, fragment", [
    (object(), "parameters.V", "expected plain data"),
    ({1: 2}, "parameters.1", "mapping keys must be strings"),
    (np.array([object()]), "parameters.V", "dtype object"),
])
def test_values_that_are_not_plain_data_are_refused(value, key, fragment):
    d = _set(python_twin(), ("parameters", "V"), value) if key == "parameters.V" else \
        _set(python_twin(), ("parameters",), value)
    with pytest.raises(ModelFileError, match=fragment) as info:
        load_model(d)
    assert info.value.key == key and info.value.file == "<dict>"


def test_a_mapping_inside_itself_is_refused():
    d = python_twin()
    d["sets"]["initial"]["union"] = [d["sets"]]
    del d["sets"]["initial"]["box"]
    with pytest.raises(ModelFileError, match="contains itself"):
        load_model(d)


def test_numpy_scalars_and_tuples_are_plain_numbers_and_lists():
    d = python_twin()
    d["parameters"] = {"V": np.float64(1.0), "theta_r": np.float32(0.5)}
    d["states"] = ("d_err", "theta_err")
    d["sets"]["initial"] = {"ball": {"center": np.array([0, 0]), "radius": np.int64(1)}}
    spec = load_model(d)
    assert spec.parameters == (("V", 1.0), ("theta_r", float(np.float32(0.5))))
    assert spec.initial.radius == 1.0 and spec.states == ("d_err", "theta_err")


def test_load_model_refuses_what_is_no_model():
    with pytest.raises(UsageError, match="keyword argument 'source'"):
        load_model(MODEL, source="x")
    with pytest.raises(UsageError, match="got int"):
        load_model(42)
    with pytest.raises(ExpressionError):
        load_model(_set(python_twin(), ("controller",), {"expression": {"u": "k*d_err"}}))


def test_loading_leaves_the_callers_mapping_alone():
    d = python_twin()
    before = copy.deepcopy(d)
    load_model(d)
    w = d["controller"]["network"]["layers"][0]["weights"]
    assert isinstance(w, np.ndarray) and np.array_equal(w, before["controller"]["network"]
                                                        ["layers"][0]["weights"])
    assert d.keys() == before.keys() and d["sets"] == before["sets"]


_LEAF = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.text(max_size=5),
                  st.floats(allow_nan=False, allow_infinity=False))
_TREE = st.recursive(_LEAF, lambda kids: st.lists(kids, max_size=4) | st.dictionaries(
    st.text(max_size=4), kids, max_size=4), max_leaves=30)


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.dictionaries(st.text(max_size=4), _TREE, max_size=5))
def test_plain_data_is_what_yaml_reads_back(tree):
    """A plain mapping is its own plain document, as YAML round-trips it, and its hash does
    not depend on the order of its keys."""
    plain = plain_document(tree, "<dict>")
    assert plain == tree
    assert yaml.safe_load(yaml.safe_dump(plain)) == plain
    flipped = dict(reversed(list(tree.items())))
    assert canonical_sha256(plain_document(flipped, "<dict>")) == canonical_sha256(plain)
