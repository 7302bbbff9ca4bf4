"""Every kind of bad model input gets a ModelFileError naming file, key and line; CLI exits 2."""

from __future__ import annotations

import math

import pytest

from symbarrier.cli import main
from symbarrier.errors import ExpressionError, ModelFileError
from symbarrier.model.loader import load_model

GOOD = """\
symbarrier: 1
name: lin
states: [x1, x2]
inputs: [u]
parameters: {a: 1.0}
dynamics:
  x1: x2
  x2: -a*x1 + u
controller:
  expression: {u: "-x2"}
sets:
  initial: {box: {x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}
  unsafe: {outside_box: {x1: [-3, 3], x2: [-3, 3]}}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
"""

NET = """\
symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[1.0, 0.5], [0.2, -0.3], [0.1, 0.1]], bias: [0, 0, 0], activation: tansig}
  - {weights: [[-0.5, -0.4, 0.3]], bias: [0.0], activation: purelin}
"""


def _net_model(net_text, write_yaml):
    write_yaml(net_text, "net.yaml")
    return write_yaml(GOOD.replace('  expression: {u: "-x2"}', "  network: net.yaml"))


def test_good_model_loads(write_yaml):
    spec = load_model(write_yaml(GOOD))
    assert spec.states == ("x1", "x2") and spec.inputs == ("u",)
    assert spec.controller.kind == "expression"


CASES = [
    # (replacement old -> new, expected fragment, expected key, error class)
    ("name: lin", "nmae: lin", "did you mean 'name'", "nmae", ModelFileError),
    ("  initial: {box:", "  intial: {box:", "did you mean 'initial'", "sets.intial",
     ModelFileError),
    ("  x2: -a*x1 + u\n", "", "missing dynamics for state(s) x2", "dynamics", ModelFileError),
    ("x2: -a*x1 + u", "x2: -b*x1 + u", "undeclared name 'b'", "dynamics.x2", ExpressionError),
    ("x2: -a*x1 + u", "x2: \"__import__('os')\"", "unknown function '__import__'",
     "dynamics.x2", ExpressionError),
    ("x2: -a*x1 + u", "x2: x1.real", "attribute access ('.') is not allowed", "dynamics.x2",
     ExpressionError),
    ("x2: -a*x1 + u", "x2: \"(lambda q: q)(x1)\"", "'lambda' is a Python keyword",
     "dynamics.x2", ExpressionError),
    ("x2: -a*x1 + u", "x2: \"sum([x1 for x1 in [1]])\"", "unknown function 'sum'",
     "dynamics.x2", ExpressionError),
    ("x2: -a*x1 + u", "x2: \"[x1 for q in [1]][0]\"", "lists and subscripts ('[') are not allowed",
     "dynamics.x2", ExpressionError),
    ("x2: -a*x1 + u", "x2: sinn(x1) + u", "unknown function 'sinn' (did you mean 'sin'?)",
     "dynamics.x2", ExpressionError),
    ("x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}", "x1: [0.5, -0.5], x2: [-0.5, 0.5]}}",
     "empty or inverted bounds", "sets.initial.box.x1", ModelFileError),
    ("x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}", "x1: [0.5, 0.5], x2: [-0.5, 0.5]}}",
     "empty or inverted bounds", "sets.initial.box.x1", ModelFileError),
    ("domain: {box: {x1: [-3, 3], x2: [-3, 3]}}", "domain: {box: {x1: [-3, 3]}}",
     "missing required key 'x2'", "sets.domain.box", ModelFileError),
    ("domain: {box: {x1: [-3, 3], x2: [-3, 3]}}",
     "domain: {outside_box: {x1: [-3, 3], x2: [-3, 3]}}", "the domain must be a bounded box",
     "sets.domain", ModelFileError),
    ("symbarrier: 1", "symbarrier: 2", "unsupported format version 2", "symbarrier",
     ModelFileError),
    ("symbarrier: 1\n", "", "missing format version", None, ModelFileError),
    ("  expression: {u: \"-x2\"}", "  network: nowhere.yaml", "network file not found",
     "controller.network", ModelFileError),
]


@pytest.mark.parametrize("old,new,fragment,key,cls", CASES, ids=[c[2][:30] for c in CASES])
def test_bad_model(write_yaml, old, new, fragment, key, cls, capsys):
    assert old in GOOD
    path = write_yaml(GOOD.replace(old, new, 1))
    with pytest.raises(cls) as info:
        load_model(path)
    err = info.value
    assert fragment in str(err)
    assert str(path) in str(err)
    assert err.key == key
    if key is not None:
        assert err.line is not None and err.line >= 1
    assert main(["check-model", str(path)]) == 2
    out = capsys.readouterr()
    assert fragment in out.err and "Traceback" not in out.err


def test_error_line_numbers_point_at_the_key(write_yaml):
    path = write_yaml(GOOD.replace("x2: -a*x1 + u", "x2: -b*x1 + u"))
    with pytest.raises(ExpressionError) as info:
        load_model(path)
    assert info.value.line == GOOD.splitlines().index("  x2: -a*x1 + u") + 1


def test_malformed_yaml(write_yaml, capsys):
    path = write_yaml(GOOD.replace("states: [x1, x2]", "states: [x1, x2"))
    with pytest.raises(ModelFileError, match="malformed YAML") as info:
        load_model(path)
    assert info.value.line is not None
    assert main(["check-model", str(path)]) == 2


NET_CASES = [
    ("[[1.0, 0.5], [0.2, -0.3], [0.1, 0.1]]", "[[1.0, 0.5, 1.0], [0.2, -0.3, 1.0]]",
     "must be a ? x 2 matrix", "layers.0.weights"),
    ("[[-0.5, -0.4, 0.3]]", "[[-0.5, -0.4]]", "must be a ? x 3 matrix", "layers.1.weights"),
    ("[[-0.5, -0.4, 0.3]]", "[[-0.5, .nan, 0.3]]", "finite", "layers.1.weights"),
    ("[[-0.5, -0.4, 0.3]]", "[[-0.5, .inf, 0.3]]", "finite", "layers.1.weights"),
    ("activation: tansig", "activation: tansug", "unknown activation 'tansug'",
     "layers.0.activation"),
    ("inputs: [x1, x2]", "inputs: [x2, x1]", "the network reads", "inputs"),
    ("symbarrier-network: 1", "symbarrier-network: 7", "unsupported format version",
     "symbarrier-network"),
    ("bias: [0, 0, 0]", "bias: [0, 0]", "expected a list of 3 numbers", "layers.0.bias"),
]


@pytest.mark.parametrize("old,new,fragment,netkey", NET_CASES, ids=[c[2][:25] for c in NET_CASES])
def test_bad_network(write_yaml, old, new, fragment, netkey, capsys):
    assert old in NET
    path = _net_model(NET.replace(old, new, 1), write_yaml)
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    msg = str(info.value)
    assert fragment in msg and "net.yaml" in msg and netkey in msg
    assert main(["check-model", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_unknown_synthesis_option(write_yaml):
    path = write_yaml(GOOD + "synthesis:\n  max_iteration: 3\n")
    with pytest.raises(ModelFileError, match="did you mean 'max_iterations'"):
        load_model(path)


def test_bad_synthesis_value(write_yaml):
    path = write_yaml(GOOD + "synthesis:\n  seed_traces: -3\n")
    with pytest.raises(ModelFileError, match="positive integer") as info:
        load_model(path)
    assert info.value.key == "synthesis.seed_traces"


def test_missing_file(capsys):
    assert main(["check-model", "/nonexistent/model.yaml"]) == 2
    assert "not found" in capsys.readouterr().err


def test_controller_without_inputs(write_yaml):
    text = GOOD.replace("inputs: [u]\n", "").replace("x2: -a*x1 + u", "x2: -a*x1")
    with pytest.raises(ModelFileError, match="declares no inputs"):
        load_model(write_yaml(text))


def test_parameters_accept_constant_expressions(write_yaml):
    spec = load_model(write_yaml(GOOD.replace("{a: 1.0}", "{a: pi/4}")))
    assert dict(spec.parameters)["a"] == pytest.approx(math.pi / 4)
