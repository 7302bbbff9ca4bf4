"""The template files are package data, found by name through importlib.resources."""

from __future__ import annotations

import fnmatch
import tomllib
from importlib import resources
from pathlib import Path

import pytest

from symbarrier.cli import main
from symbarrier.errors import ModelFileError
from symbarrier.model.loader import load_model
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.template.basis import build_template, monomials, template_files

ROOT = Path(__file__).resolve().parents[1]
MODEL = """\
symbarrier: 1
name: balls
states: [x1, x2]
dynamics:
  x1: -x1 + x2 - 0.25*x1^3
  x2: -x1 - x2 - 0.5*x2^3
sets:
  initial: {ball: {center: [0.2, 0.1], radius: 0.6}}
  unsafe:  {ball: {center: [2.2, 2.2], radius: 0.5}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis:
  template: TEMPLATE
"""


def test_template_files_are_package_data():
    data = resources.files("symbarrier.template") / "data"
    assert template_files() == ("quartic", "sextic")
    for name in template_files():
        assert (data / f"{name}.yaml").is_file()
    assert not (ROOT / "templates").exists()       # no copy outside the package


def test_pyproject_ships_every_template_file():
    """The package-data globs of pyproject.toml cover each file in the data folder (else a
    built wheel lacks it, as it lacked templates/ before)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"]["symbarrier.template"]
    files = sorted(p.name for p in (ROOT / "symbarrier/template/data").iterdir())
    assert files and "quartic.yaml" in files
    for name in files:
        assert any(fnmatch.fnmatch(f"data/{name}", g) for g in globs), name
    assert "dreal" not in config["project"]["optional-dependencies"]
    extras = config["project"]["optional-dependencies"]
    assert any(d.startswith("onnx") for d in extras["onnx"])     # a real extra, not empty
    assert {"onnx", "onnxruntime"} <= {d.split(">")[0] for d in extras["test"]}


@pytest.mark.parametrize("name, degree", [("quartic", 4), ("sextic", 6)])
def test_named_template_builds_from_package_data(write_yaml, name, degree):
    spec = load_model(write_yaml(MODEL.replace("TEMPLATE", name)))
    t = build_template(spec, build_closed_loop(spec))
    assert t.exponents == tuple(monomials(2, degree, 2))


@pytest.mark.parametrize("name", ["quartix", "../data/quartic", "data/quartic", "templates"])
def test_unknown_template_names_the_builtins(write_yaml, capsys, name):
    path = write_yaml(MODEL.replace("TEMPLATE", name))
    spec = load_model(path)
    with pytest.raises(ModelFileError, match="built-in template file \\(quartic, sextic\\)"):
        build_template(spec, build_closed_loop(spec))
    assert main(["check-model", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"unknown template '{name}'" in err and "synthesis.template" in err
    assert "templates/" not in err and "Traceback" not in err


def test_template_path_is_relative_to_the_model(write_yaml, capsys):
    write_yaml("symbarrier-template: 1\nkind: polynomial\ndegree: 3\n", "mine/cubic.yaml")
    spec = load_model(write_yaml(MODEL.replace("TEMPLATE", "mine/cubic.yaml")))
    assert build_template(spec, build_closed_loop(spec)).exponents == tuple(monomials(2, 3, 2))
    path = write_yaml(MODEL.replace("TEMPLATE", "mine/missing.yaml"))
    assert main(["check-model", str(path)]) == 2
    assert "missing.yaml' not found" in capsys.readouterr().err
