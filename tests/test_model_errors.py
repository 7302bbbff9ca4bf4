"""Every kind of bad model input gets a ModelFileError naming file, key and line; CLI exits 2."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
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


# --- issue 12: every reproducer is exit 2 with a message, never a traceback or a hang ----------

def _exit2(path, fragment, capsys, seconds=20.0):
    """``check-model path`` exits 2 with ``fragment`` in the message, within ``seconds``
    (run in a daemon thread so that a regression that blocks fails instead of hanging)."""
    import threading
    import time
    box = {}
    thread = threading.Thread(target=lambda: box.update(rc=main(["check-model", str(path)])),
                              daemon=True)
    start = time.perf_counter()
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"check-model {path} still running after {seconds} s"
    err = capsys.readouterr().err
    assert box.get("rc") == 2, err
    assert fragment in err and "Traceback" not in err, err
    return time.perf_counter() - start


BIG_INT = "1" + "0" * 400
MODEL_CASES = [
    ("parameters: {a: 1.0}", "parameters: 5", "expected a mapping name: value, got int"),
    ("parameters: {a: 1.0}", "parameters: [1, 2]", "expected a mapping name: value, got list"),
    ("parameters: {a: 1.0}", "parameters: {1: 2.0}", "'1' is not a valid name"),
    ("parameters: {a: 1.0}", f"parameters: {{a: {BIG_INT}}}", "too large (above 1.8e308"),
    ("x2: -a*x1 + u", f"x2: -a*x1 + u + {BIG_INT}", "too large (above 1.8e308"),
    ("parameters: {a: 1.0}", "parameters: {a: 1.0e999}", "too large (above 1.8e308"),
    ("parameters: {a: 1.0}", "parameters: {a: .inf}", "not a finite number"),
    ("parameters: {a: 1.0}", "parameters: {a: .nan}", "not a finite number"),
    ("parameters: {a: 1.0}", "parameters: &p {a: 1.0, b: *p}", "recursive YAML alias"),
    ("parameters: {a: 1.0}", "parameters: {a: 1.0, a: 2.0}", "duplicate key 'a'"),
    ("symbarrier: 1", "symbarrier: true", "unsupported format version True"),
    ("symbarrier: 1", "symbarrier: 1.0", "unsupported format version 1.0"),
    ('{u: "-x2"}', '{u: "1/0"}', "'/' gives inf"),
    ('{u: "-x2"}', '{u: "x2 + log(0)"}', "log() gives -inf"),
    ("x2: -a*x1 + u", "x2: -a*x1 + u + 1e308*10", "gives inf"),
    ("x2: -a*x1 + u", "x2: \"" + "sin(" * 1500 + "x1" + ")" * 1500 + "\"",
     "nested more than 1000 operations"),
]


@pytest.mark.parametrize("old,new,fragment", MODEL_CASES, ids=[c[2][:30] for c in MODEL_CASES])
def test_hostile_model_values(write_yaml, old, new, fragment, capsys):
    assert old in GOOD
    path = write_yaml(GOOD.replace(old, new, 1))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert str(path) in str(info.value)
    _exit2(path, fragment, capsys)


def test_controller_division_by_zero_names_the_key(write_yaml):
    with pytest.raises(ExpressionError) as info:
        load_model(write_yaml(GOOD.replace('{u: "-x2"}', '{u: "1/0"}')))
    assert info.value.key == "controller.expression.u"


def test_alias_bomb_fails_fast(write_yaml, capsys):
    bomb = "bomb0: &b0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"bomb{i}: &b{i} [{', '.join([f'*b{i - 1}'] * 9)}]\n" for i in range(1, 9))
    text = GOOD.replace("name: lin\n", "name: lin\ndescription: *b8\n")
    path = write_yaml(bomb.replace("bomb", "x-bomb").replace("x-bomb0: &b0", "x-bomb0: &b0")
                      + text)
    seconds = _exit2(path, "alias bomb", capsys)
    assert seconds < 5.0


def test_long_sums_and_deep_minus_load(write_yaml, capsys):
    terms = " + ".join(f"{0.001 * k!r}*x1" for k in range(3000))
    path = write_yaml(GOOD.replace("x2: -a*x1 + u", f"x2: {terms} + u")
                      .replace("x1: x2", "x1: \"" + "-" * 3000 + "x2\""))
    spec = load_model(path)
    f = ca.Function("f", [spec.x, spec.u], [spec.dynamics_sx])
    value = np.asarray(f([1.0, 2.0], [0.5])).ravel()
    assert value[0] == 2.0   # 3000 minus signs: an even count
    assert value[1] == pytest.approx(sum(0.001 * k for k in range(3000)) + 0.5, rel=1e-12)
    assert main(["check-model", str(path)]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/stdin", "fifo", "directory"])
@pytest.mark.parametrize("role", ["model", "network", "template"])
def test_non_regular_files_are_refused(tmp_path, write_yaml, role, special, capsys):
    import os
    if special == "fifo":
        target = tmp_path / "pipe.yaml"
        os.mkfifo(target)
    elif special == "directory":
        target = tmp_path / "dir.yaml"
        target.mkdir()
    else:
        if not Path(special).exists() or Path(special).resolve().is_file():
            pytest.skip(f"{special} does not exist here, or is a regular file")
        target = Path(special)
    kind = {"/dev/zero": "character device", "/dev/stdin": "", "fifo": "FIFO",
            "directory": "directory"}[special]
    if role == "model":
        path = target
    elif role == "network":
        path = write_yaml(GOOD.replace('  expression: {u: "-x2"}', f"  network: {target}"))
    else:
        path = write_yaml(GOOD + f"synthesis: {{template: {target}}}\n")
        if special in ("/dev/zero", "/dev/stdin"):    # no suffix: read as a template name
            path = write_yaml(GOOD + f"synthesis: {{template: {tmp_path / 'link.yaml'}}}\n")
            (tmp_path / "link.yaml").symlink_to(target)
    _exit2(path, kind, capsys)


def test_template_dev_zero_literal(write_yaml, capsys):
    _exit2(write_yaml(GOOD + "synthesis: {template: /dev/zero}\n"), "unknown template", capsys)


def test_size_cap(tmp_path):
    from symbarrier.fileio import read_text_file
    path = tmp_path / "big.yaml"
    path.write_text("x" * 2000)
    assert read_text_file(path, "model file", 2000) == "x" * 2000
    with pytest.raises(ModelFileError, match="larger than the limit of 1000 bytes"):
        read_text_file(path, "model file", 1000)


NET_HOSTILE = [
    ("activation: tansig", "activation: [tansig]", "unknown activation list", "activation"),
    ("bias: [0, 0, 0]", "bias: [true, 0, 0]", "found bool", "layers.0.bias"),
    ("bias: [0, 0, 0]", "bias: [null, 0, 0]", "found NoneType", "layers.0.bias"),
    ("bias: [0, 0, 0]", f"bias: [{BIG_INT}, 0, 0]", "above 1.8e308", "layers.0.bias"),
    ("[[-0.5, -0.4, 0.3]]", "[[-0.5, -0.4], [0.3]]", "regular shape", "layers.1.weights"),
    ("[[-0.5, -0.4, 0.3]]", "[]", "must be a ? x 3 matrix", "layers.1.weights"),
    ("layers:\n", "layers: &l\n", "", ""),
    ("outputs: [u]", "outputs: [u, u]", "listed twice", "outputs"),
    ("inputs: [x1, x2]", "inputs: [x1, ｘ2]", "", ""),    # fullwidth x2 is x2: loads
    ("symbarrier-network: 1", "symbarrier-network: true", "unsupported format version",
     "symbarrier-network"),
]


@pytest.mark.parametrize("old,new,fragment,netkey", NET_HOSTILE,
                         ids=[c[1][:25] for c in NET_HOSTILE])
def test_hostile_network_values(write_yaml, old, new, fragment, netkey, capsys):
    assert old in NET
    path = _net_model(NET.replace(old, new, 1), write_yaml)
    if not fragment:
        assert load_model(path).controller.network is not None
        return
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert "net.yaml" in str(info.value) and netkey in str(info.value)
    _exit2(path, fragment, capsys)


def _npz_model(tmp_path, write_yaml, **arrays):
    path = tmp_path / "net.npz"
    if arrays.pop("raw", None) is not None:
        path.write_bytes(b"this is not a zip archive")
    else:
        np.savez(path, **arrays)
    return write_yaml(GOOD.replace('  expression: {u: "-x2"}', "  network: net.npz"))


W1, B1, W2, B2 = np.ones((3, 2)), np.zeros(3), np.ones((1, 3)), np.zeros(1)
NPZ_CASES = [
    ({"raw": True}, "not a valid .npz file"),
    ({"W1": W1, "W2": W2, "b2": B2}, "b1 is missing"),
    ({"W1": W1, "b1": B1, "W3": W2, "b3": B2}, "without a gap"),
    ({"W1": W1, "b1": B1, "W2": W2, "b2": B2, "activations": np.array(3.0)},
     "'activations' must be a 1-D array of strings"),
    ({"W1": W1, "b1": B1, "W2": W2, "b2": B2, "activations": np.array(["tansig"])},
     "lists 1 names for 2 layers"),
    ({"W1": W1.astype(complex), "b1": B1, "W2": W2, "b2": B2,
      "activations": np.array(["tansig", "purelin"])}, "numeric array"),
    ({"W1": np.full((3, 2), np.inf), "b1": B1, "W2": W2, "b2": B2,
      "activations": np.array(["tansig", "purelin"])}, "finite"),
    ({"W1": W1, "b1": B1, "W2": W2, "b2": B2, "junk": B1}, "unknown array 'junk'"),
    ({"W1": W1, "b1": B1, "W2": W2, "b2": B2}, "no 'activations' array"),
]


@pytest.mark.parametrize("arrays,fragment", NPZ_CASES, ids=[c[1][:25] for c in NPZ_CASES])
def test_hostile_npz(tmp_path, write_yaml, arrays, fragment, capsys):
    path = _npz_model(tmp_path, write_yaml, **arrays)
    with pytest.raises(ModelFileError, match="net.npz"):
        load_model(path)
    _exit2(path, fragment, capsys)


def test_npz_network_still_loads(tmp_path, write_yaml):
    path = _npz_model(tmp_path, write_yaml, W1=W1, b1=B1, W2=W2, b2=B2,
                      activations=np.array(["tansig", "purelin"]), inputs=np.array(["x1", "x2"]),
                      outputs=np.array(["u"]))
    net = load_model(path).controller.network
    assert [layer.activation for layer in net.layers] == ["tansig", "purelin"]


# --- issue 11 item 5: names compared as the parser sees them ------------------------------------

def test_fullwidth_parameter_collision_is_exit_2(write_yaml, capsys):
    text = GOOD.replace("parameters: {a: 1.0}", "parameters: {a: 1.0, k: -1.0, ｋ: 1.0}")
    path = write_yaml(text.replace("x1: x2", "x1: ｋ*x1 + x2"))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert "'k' and 'ｋ'" in str(info.value) and "NFKC" in str(info.value)
    _exit2(path, "same name after Unicode NFKC normalisation", capsys)


@pytest.mark.parametrize("declared,used", [("\u00b5", "\u03bc"), ("\u03bc", "\u00b5"),
                                           ("ｍ", "m"), ("m", "ｍ")])
def test_micro_sign_and_mu_are_one_name(write_yaml, declared, used):
    text = GOOD.replace("parameters: {a: 1.0}", f"parameters: {{{declared}: 3.0}}")
    spec = load_model(write_yaml(text.replace("-a*x1", f"-{used}*x1")))
    import unicodedata
    assert dict(spec.parameters) == {unicodedata.normalize("NFKC", declared): 3.0}
    f = ca.Function("f", [spec.x, spec.u], [spec.dynamics_sx])
    assert float(f([1.0, 0.0], [0.0])[1]) == -3.0


@pytest.mark.parametrize("old,new,fragment", [
    ("states: [x1, x2]", "states: [x1, x2, ｘ1]", "same name after Unicode NFKC"),
    ("inputs: [u]", "inputs: [ｕ, u]", "same name after Unicode NFKC"),
    ("parameters: {a: 1.0}", "parameters: {ｕ: 1.0}", "declared twice (in inputs and parameters"),
    ("x2: -a*x1 + u", "x2: -\u0430*x1 + u", "looks like the declared name 'a'"),
    ("x2: -a*x1 + u", "x2: -a*x1 + u\n  ｘ2: x1", "same name after Unicode NFKC"),
    ("parameters: {a: 1.0}", "parameters: {pi: 1.0}", "is the constant pi"),
])
def test_name_collisions_and_lookalikes(write_yaml, old, new, fragment, capsys):
    assert old in GOOD
    _exit2(write_yaml(GOOD.replace(old, new, 1)), fragment, capsys)


def test_declared_lookalikes_warn(write_yaml, caplog):
    text = GOOD.replace("parameters: {a: 1.0}", "parameters: {a: 1.0, \u0430: 2.0}")
    with caplog.at_level("WARNING"):
        load_model(write_yaml(text))
    assert "look alike" in caplog.text and "CYRILLIC SMALL LETTER A" in caplog.text


def test_fullwidth_keys_match_declared_states(write_yaml):
    text = GOOD.replace("  x1: x2\n", "  ｘ1: x2\n").replace("x1: [-3, 3], x2: [-3, 3]}}\n",
                                                            "ｘ1: [-3, 3], x2: [-3, 3]}}\n")
    spec = load_model(write_yaml(text))
    assert spec.states == ("x1", "x2") and spec.dynamics[0] == "x2"


@pytest.mark.parametrize("body, fragment", [
    ("name: !!timestamp foo\n", "YAML tag"),         # PyYAML's constructor crashed here
    ("name: 2024-01-01\n", "quote a date"),
    ("name: !!binary aGVsbG8=\n", "YAML tag"),
    ("name: !!set {a, b}\n", "YAML tag"),
    ("name: !custom x\n", "YAML tag"),
    ("? [a, b]\n: 1\n", "mapping key must be a plain"),   # an unhashable key crashed the walk
])
def test_yaml_tags_and_complex_keys_are_refused(tmp_path, body, fragment, capsys):
    """Found by the fuzz test: explicit tags and list keys end in exit 2, not a traceback."""
    path = tmp_path / "m.yaml"
    path.write_text("symbarrier: 1\n" + body)
    assert main(["check-model", str(path)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
