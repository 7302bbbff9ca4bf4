"""``check-model``: every independent error of a model file in one run (up to 20), ``--json``,
plain numbers; and the examples of docs/formats.md are complete files that work."""

from __future__ import annotations

import json
import re

import pytest

import symbarrier
from symbarrier.cli import main
from symbarrier.errors import ExpressionError, ModelFileError, ModelFileErrors
from symbarrier.model.loader import MAX_ERRORS, load_model

from .conftest import MODELS, ROOT
from .test_model_errors import GOOD

#: five independent mistakes, one per part of the file: (old, new, key of the error)
FIVE = [
    ("name: lin", "nmae: lin", "nmae"),
    ("x1: x2\n", "x1: x2 + c\n", "dynamics.x1"),
    ('{u: "-x2"}', '{u: "-x3"}', "controller.expression.u"),
    ("initial: {box: {x1: [-0.5, 0.5]", "initial: {box: {x1: [0.5, -0.5]", "sets.initial.box.x1"),
    ("domain: {box: {x1: [-3, 3], x2: [-3, 3]}}", "domain: {box: {x1: [-3, 3]}}",
     "sets.domain.box"),
]


def _five() -> str:
    text = GOOD
    for old, new, _ in FIVE:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def test_five_independent_mistakes_in_one_run(write_yaml, capsys):
    path = write_yaml(_five())
    with pytest.raises(ModelFileErrors) as info:
        load_model(path)
    err = info.value
    assert isinstance(err, ModelFileError) and not err.truncated
    assert [e.key for e in err.errors] == [key for _, _, key in FIVE]   # in file order
    assert all(e.line is not None and e.file == str(path) for e in err.errors)
    lines = [e.line for e in err.errors]
    assert lines == sorted(lines)
    assert main(["check-model", str(path)]) == 2
    out = capsys.readouterr()
    assert "5 errors:" in out.err and "Traceback" not in out.err
    for i, (_, _, key) in enumerate(FIVE, 1):      # numbered, each with file:line and key
        assert re.search(rf"\n  {i}\. {re.escape(str(path))}:\d+, key '{re.escape(key)}': ",
                         out.err), key
    assert "did you mean 'name'" in out.err and "undeclared name 'c'" in out.err


def test_one_mistake_is_still_the_error_itself(write_yaml):
    """A single error is raised as it was (its class, key and line), not wrapped in a list."""
    path = write_yaml(GOOD.replace("x2: -a*x1 + u", "x2: -b*x1 + u"))
    with pytest.raises(ExpressionError) as info:
        load_model(path)
    assert not isinstance(info.value, ModelFileErrors) and info.value.key == "dynamics.x2"


def test_each_of_the_five_alone_is_found(write_yaml):
    for old, new, key in FIVE:
        with pytest.raises(ModelFileError) as info:
            load_model(write_yaml(GOOD.replace(old, new)))
        assert not isinstance(info.value, ModelFileErrors) and info.value.key == key


def test_errors_that_stop_the_load(write_yaml):
    """YAML syntax and a missing ``states`` list stop at once: later checks mean nothing."""
    with pytest.raises(ModelFileError) as info:
        load_model(write_yaml(_five() + "synthesis: {gamma: [\n"))
    assert "malformed YAML" in str(info.value) and not isinstance(info.value, ModelFileErrors)
    no_states = _five().replace("states: [x1, x2]\n", "")
    with pytest.raises(ModelFileErrors) as info:
        load_model(write_yaml(no_states))
    keys = [e.key for e in info.value.errors]
    assert sorted(map(str, keys)) == ["None", "nmae"]
    assert "missing required key 'states'" in str(info.value)


def test_a_typo_of_a_required_key_is_one_error(write_yaml):
    with pytest.raises(ModelFileError) as info:
        load_model(write_yaml(GOOD.replace("dynamics:", "dynamcs:")))
    assert not isinstance(info.value, ModelFileErrors)
    assert "did you mean 'dynamics'" in str(info.value)


def test_at_most_twenty_errors(write_yaml):
    """25 bad parameter values: the load stops at MAX_ERRORS and says there may be more."""
    params = ", ".join(f"p{i}: 1/0" for i in range(25))
    path = write_yaml(GOOD.replace("parameters: {a: 1.0}", f"parameters: {{a: 1.0, {params}}}"))
    with pytest.raises(ModelFileErrors) as info:
        load_model(path)
    assert MAX_ERRORS == 20 and len(info.value.errors) == 20 and info.value.truncated
    assert "run again for the rest" in str(info.value)


def test_bad_parameter_does_not_cascade(write_yaml):
    """A parameter whose value is bad is reported once; its uses are not 'undeclared'."""
    path = write_yaml(GOOD.replace("parameters: {a: 1.0}", "parameters: {a: log(0)}"))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert not isinstance(info.value, ModelFileErrors) and info.value.key == "parameters.a"


def test_check_model_json_summary(capsys):
    assert main(["check-model", "--json", str(MODELS / "examples" / "polynomial_balls.yaml")]) == 0
    out = capsys.readouterr().out
    data = json.loads(out)
    assert data["ok"] is True and data["errors"] == []
    assert data["states"] == ["x1", "x2"] and data["controller"] == {"kind": "none"}
    assert data["sets"]["initial"] == "ball center [0.2, 0.1] radius 0.6"
    assert data["sets"]["domain"] == {"x1": [-3.0, 3.0], "x2": [-3.0, 3.0]}
    assert data["set_facts"] == {"X0 inside domain": "proved", "X0 ∩ U": "empty (proved)"}
    assert data["synthesis"]["verifier_budget"]["max_boxes"] == 2000000
    assert data["template"]["name"] == "polynomial"


def test_check_model_json_errors(write_yaml, capsys):
    path = write_yaml(_five())
    assert main(["check-model", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["ok"] is False and "symbarrier check-model: error: " in captured.err
    assert [e["key"] for e in data["errors"]] == [key for _, _, key in FIVE]
    assert all(e["file"] == str(path) and isinstance(e["line"], int) for e in data["errors"])
    assert "undeclared name 'c'" in data["errors"][1]["message"]


def test_check_model_json_set_fact_violated(write_yaml, capsys):
    text = GOOD.replace("initial: {box: {x1: [-0.5, 0.5]", "initial: {box: {x1: [-0.5, 4]")
    assert main(["check-model", "--json", str(write_yaml(text))]) == 2
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is False and data["errors"][0]["key"] == "sets.initial"
    assert data["set_facts"]["X0 inside domain"].startswith("VIOLATED")


def test_check_model_prints_plain_numbers(capsys):
    assert main(["check-model", str(MODELS / "examples" / "polynomial_balls.yaml")]) == 0
    out = capsys.readouterr().out
    assert "np.float64" not in out and "ball center [0.2, 0.1] radius 0.6" in out
    assert "\n\n" not in out                      # no blank line after a description


def _blocks(lang: str) -> list[str]:
    text = (ROOT / "docs" / "formats.md").read_text()
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_formats_examples_are_complete_files(tmp_path, capsys):
    """The model, network, certificate and batch of docs/formats.md work as written: the
    model loads with its network, the certificate belongs to it and re-checks, the batch
    has the seeds the page says."""
    from symbarrier.batch.spec import load_batch
    from symbarrier.certificate import Certificate
    yaml_blocks = {b.split(":", 1)[0]: b for b in _blocks("yaml")}
    (tmp_path / "pendulum.yaml").write_text(yaml_blocks["symbarrier"])
    (tmp_path / "net.yaml").write_text(yaml_blocks["symbarrier-network"])
    (tmp_path / "cert.json").write_text(_blocks("json")[0])
    (tmp_path / "batch.yaml").write_text(yaml_blocks["symbarrier-batch"])
    spec = load_model(tmp_path / "pendulum.yaml")
    assert spec.controller.kind == "network" and spec.states == ("theta", "omega")
    cert = Certificate.load(tmp_path / "cert.json")
    assert cert.safe and cert.model_sha256 == spec.sha256
    assert symbarrier.recheck(spec, cert).ok
    batch = load_batch(tmp_path / "batch.yaml")
    assert batch.seeds == (0, 1, 2) and len(batch.jobs) == 6
