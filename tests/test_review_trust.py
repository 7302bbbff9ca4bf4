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


# --- 3. recheck's default budgets: validated and capped ----------------------------------------

def _tampered(pinned, tmp_path, text_from: str, text_to: str) -> Path:
    _, cert = pinned
    doc = json.loads(cert.read_text())
    text = json.dumps(doc).replace(text_from, text_to)
    assert text != json.dumps(doc)
    out = tmp_path / "c.json"
    out.write_text(text)
    return out


@pytest.mark.parametrize("value", ["Infinity", "NaN", "-1", '"55"', "true", "1e999"])
@pytest.mark.parametrize("key", ["boxes", "seconds"])
def test_a_recorded_cost_that_is_not_finite_is_exit_2_naming_it(pinned, tmp_path, key, value):
    model, cert = pinned
    doc = json.loads(cert.read_text())
    doc["conditions"]["lie"][key] = 0
    text = json.dumps(doc).replace(f'"{key}": 0', f'"{key}": {value}', 1)
    (tmp_path / "c.json").write_text(text)
    rc, out, err = _run(["recheck", str(model), str(tmp_path / "c.json")])
    assert rc == 2, (out, err)
    assert f"conditions.lie.{key}" in err and "Traceback" not in err


def test_the_derived_defaults_are_capped(pinned):
    from symbarrier.certificate import Certificate
    from symbarrier.verifiers.recheck import (BOX_CAP, SECONDS_CAP, default_boxes,
                                              default_seconds)
    _, cert = pinned
    c = Certificate.load(cert)
    for cond in c.conditions.values():
        cond["boxes"], cond["seconds"] = 1e300, 1e300
    assert default_boxes(c, "lie") == BOX_CAP == 40_000_000
    assert default_seconds(c) == SECONDS_CAP == 86_400.0
    c.conditions["lie"]["boxes"] = 1000
    assert default_boxes(c, "lie") == 200_000            # the floor, below the cap


# --- 2. a witness is confirmed only when two integrators agree --------------------------------

SADDLE = """symbarrier: 1
name: saddle
states: [x1, x2]
dynamics:
  x1: -3*x2
  x2: -x1/3
sets:
  initial: {inequalities: ["x1 - 3*x2 <= 0", "x1 - 3*x2 >= 0", "x1 >= 1.4", "x1 <= 1.6"]}
  unsafe:  {outside_box: {x1: [-10, 10], x2: [-10, 10]}}
  domain:  {box: {x1: [-10, 10], x2: [-10, 10]}}
"""

GROWTH = """symbarrier: 1
name: growth
states: [x]
dynamics:
  x: x
sets:
  initial: {box: {x: [1, 1.1]}}
  unsafe:  {box: {x: [5, 100]}}
  domain:  {box: {x: [-200, 200]}}
"""


def _loop(tmp_path, text, name):
    from symbarrier.system.closed_loop import build_closed_loop
    (tmp_path / name).write_text(text)
    spec = load_model(tmp_path / name)
    return spec, build_closed_loop(spec)


def test_a_trajectory_on_a_saddles_stable_manifold_is_not_confirmed(tmp_path):
    """x0 = (1.5, 0.5) is on the stable manifold: x(t) = x0 e^-t never leaves the box, but
    one CVODES run diverges along the unstable direction and leaves it near t = 39."""
    import numpy as np

    from symbarrier import witness as W
    from symbarrier.certificate import Witness
    spec, loop = _loop(tmp_path, SADDLE, "saddle.yaml")
    x0 = np.array([1.5, 0.5])
    times = np.linspace(0.0, 60.0, 601)
    S = W.integrate(loop, x0, times)                 # one run: it "escapes"
    j = int(np.flatnonzero(np.max(np.abs(S), axis=1) > 10.5)[0])
    assert W.in_unsafe(spec, S[j], float(times[j]))
    forged = Witness(tuple(x0), float(times[j]), tuple(S[j]), tuple(times[: j + 1]),
                     tuple(map(tuple, S[: j + 1])), "one cvodes run")
    r = W.recheck(spec, loop, forged)
    assert not r.confirmed and "disagree" in r.message
    c = W.confirm(spec, loop, x0, float(times[j]), 0.1)
    assert not c.confirmed and "not confirmed" in c.message


def test_a_well_conditioned_exponential_escape_is_still_confirmed(tmp_path):
    import numpy as np

    from symbarrier import witness as W
    spec, loop = _loop(tmp_path, GROWTH, "growth.yaml")
    c = W.confirm(spec, loop, np.array([1.0]), 1.7, 0.01)
    assert c.confirmed, c.message
    assert "numerically confirmed (two integrators agree" in c.message
    assert abs(c.witness.time - np.log(5.0)) < 0.01         # x = e^t enters U at t = ln 5
    r = W.recheck(spec, loop, c.witness)                     # the same procedure, same times
    assert r.confirmed and r.message == c.message


def test_recheck_of_the_forged_saddle_certificate_is_undecided(tmp_path):
    """The review's repro: a certificate whose witness is one CVODES run on the saddle."""
    import numpy as np

    from symbarrier import witness as W
    spec, loop = _loop(tmp_path, SADDLE, "saddle.yaml")
    times = np.linspace(0.0, 60.0, 601)
    S = W.integrate(loop, np.array([1.5, 0.5]), times)
    j = int(np.flatnonzero(np.max(np.abs(S), axis=1) > 10.5)[0])
    cert = {"symbarrier-certificate": 1, "model": str(tmp_path / "saddle.yaml"),
            "model_sha256": spec.sha256, "status": "unsafe",
            "reason": "trajectory_reaches_unsafe", "states": ["x1", "x2"],
            "generator": None, "level": None, "gamma": 1e-6, "lie_region": "level_set",
            "witness": {"initial": [1.5, 0.5], "time": float(times[j]),
                        "point": S[j].tolist(), "times": times[: j + 1].tolist(),
                        "states": S[: j + 1].tolist(), "integrator": "forged"}}
    (tmp_path / "c.json").write_text(json.dumps(cert))
    rc, out, err = _run(["recheck", str(tmp_path / "saddle.yaml"), str(tmp_path / "c.json")])
    assert rc == 5, (out, err)
    assert "NOT confirmed" in out and "counterexample" not in out


def test_the_wording_says_numerically_confirmed_not_a_real_counterexample():
    from symbarrier import cli, exitcodes
    for text in (cli.VERIFY_EPILOG, cli.RECHECK_EPILOG, exitcodes.__doc__,
                 Path("README.md").read_text()):
        assert "real counterexample" not in text
    for text in (cli.VERIFY_EPILOG, cli.RECHECK_EPILOG, exitcodes.__doc__):
        assert "numerically confirmed (two integrators" in " ".join(text.split())
        assert "not a proof" in text


# --- 7. an unconfirmed escape is not reported as entering U ------------------------------------

GRAZE = """symbarrier: 1
name: graze
states: [x1, x2]
dynamics:
  x1: -x1 + 1.0000001
  x2: 0
sets:
  initial: {box: {x1: [0, 1], x2: [-0.1, 0.1]}}
  unsafe:  {inequalities: ["x1 > 1.0000001", "x1 <= 2", "x2 >= -1", "x2 <= 1"]}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
"""

THIN = """symbarrier: 1
name: thin
states: [x1, x2]
dynamics:
  x1: 1
  x2: 0
sets:
  initial: {box: {x1: [0, 1], x2: [-0.1, 0.1]}}
  unsafe:  {box: {x1: [1.5, 1.5000000001], x2: [-1, 1]}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
"""


@pytest.mark.parametrize("text", [GRAZE, THIN], ids=["graze", "thin"])
def test_an_unconfirmed_escape_does_not_claim_the_trajectory_enters_u(tmp_path, text):
    (tmp_path / "m.yaml").write_text(text)
    rc, out, err = _run(["verify", str(tmp_path / "m.yaml")])
    assert rc == 1, (out, err)
    assert "NOT CERTIFIED" in out
    assert "enters the unsafe set" not in out and "does not reach U" not in out
    assert "came within the sampling/integration tolerance of the unsafe set at t = " in out
    assert "was not confirmed" in out and "nothing is claimed" in out


def test_a_confirmed_escape_still_says_it_enters_u(tmp_path):
    (tmp_path / "m.yaml").write_text(THIN.replace("1.5000000001", "1.6"))
    rc, out, _ = _run(["verify", str(tmp_path / "m.yaml")])
    assert rc == 4
    assert "enters the unsafe set at t = " in out and "numerically confirmed" in out


# --- 11. conditions the time limit never reached ----------------------------------------------

def test_conditions_never_started_are_reported_as_not_started(pinned):
    model, cert = pinned
    rc, out, _ = _run(["recheck", str(model), str(cert), "--seconds", "1e-9"])
    assert rc == 5
    assert out.count("time limit") == 1 and "time limit 0 s" not in out
    rows = [line for line in out.splitlines() if line.startswith("  ") and "(0 boxes)" in line]
    n = len(json.loads(cert.read_text())["conditions"])
    assert n >= 3 and len(rows) == n and all("not started" in row for row in rows)
    assert "1 of " not in out
    rc, out, _ = _run(["recheck", str(model), str(cert), "--seconds", "1e-9", "--json"])
    doc = json.loads(out)
    assert rc == 5 and doc["outcome"] == "undecided"
    assert f"{n} of {n} conditions not started" in doc["message"]
    assert [c["boxes"] for c in doc["conditions"]] == [0] * n
    assert {c["message"] for c in doc["conditions"]} == {"not started"}
