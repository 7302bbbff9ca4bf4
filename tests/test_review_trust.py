"""Defects a hostile review found in what a certificate pins and how far a witness is trusted:
the network file's bytes are in ``model_sha256``; a witness is confirmed only by two
integrators that agree; recheck's default budgets are validated and capped; messages of an
unconfirmed escape do not claim it enters U; conditions never started are reported so."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
from pathlib import Path

import pytest

from symbarrier.cli import main
from symbarrier.model.loader import load_model

NET = """symbarrier-network: 1
inputs: [x1, x2]
outputs: [u]
layers:
  - {weights: [[-1.0, -1.5]], bias: [0.0], activation: purelin}
"""

MODEL = """symbarrier: 1
name: pinned
states: [x1, x2]
inputs: [u]
dynamics:
  x1: x2
  x2: u
controller:
  network: net.yaml
sets:
  initial: {box: {x1: [-0.1, 0.1], x2: [-0.1, 0.1]}}
  unsafe:  {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2]}}
"""


def _run(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def pinned(tmp_path_factory) -> tuple[Path, Path]:
    """A model whose controller is a network file, verified safe: (model, certificate)."""
    d = tmp_path_factory.mktemp("pinned")
    (d / "net.yaml").write_text(NET)
    (d / "m.yaml").write_text(MODEL)
    rc, _, err = _run(["verify", str(d / "m.yaml"), "--certificate", str(d / "c.json")])
    assert rc == 0, err
    return d / "m.yaml", d / "c.json"


# --- 1. the network file is pinned by model_sha256 ---------------------------------------------

def test_the_hash_covers_the_network_file(tmp_path):
    (tmp_path / "net.yaml").write_text(NET)
    (tmp_path / "m.yaml").write_text(MODEL)
    before = load_model(tmp_path / "m.yaml").sha256
    assert before != hashlib.sha256(MODEL.encode()).hexdigest()
    (tmp_path / "net.yaml").write_text(NET.replace("-1.5", "-1.6"))
    assert load_model(tmp_path / "m.yaml").sha256 != before
    (tmp_path / "net.yaml").write_text(NET)
    assert load_model(tmp_path / "m.yaml").sha256 == before


def test_a_dict_model_naming_a_network_file_pins_it(tmp_path):
    import yaml
    (tmp_path / "net.yaml").write_text(NET)
    doc = yaml.safe_load(MODEL)
    before = load_model(doc, source=str(tmp_path / "m.yaml")).sha256
    (tmp_path / "net.yaml").write_text(NET.replace("-1.0", "-0.9"))
    assert load_model(doc, source=str(tmp_path / "m.yaml")).sha256 != before


def test_a_model_without_a_network_file_keeps_the_plain_hash():
    path = Path("models/examples/polynomial_balls.yaml")
    assert load_model(path).sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("command", ["recheck", "plot"])
def test_an_edited_network_file_is_exit_2_for_recheck_and_plot(pinned, command, tmp_path):
    model, cert = pinned
    net = model.parent / "net.yaml"
    assert _run(["recheck", str(model), str(cert)])[0] == 0
    try:
        net.write_text(NET.replace("-1.5", "+1.5"))        # now unstable: not the proved system
        extra = ["--out", str(tmp_path / "p.png")] if command == "plot" else []
        rc, out, err = _run([command, str(model), str(cert), *extra])
        assert rc == 2, (out, err)
        assert "the model file or its network file changed" in err
        assert "counterexample" not in out + err
        assert not (tmp_path / "p.png").exists()
    finally:
        net.write_text(NET)


def test_batch_resume_and_recheck_use_the_same_hash(pinned):
    model, cert = pinned
    assert json.loads(cert.read_text())["model_sha256"] == load_model(model).sha256
