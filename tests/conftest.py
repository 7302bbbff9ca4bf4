"""Shared fixtures, and markers that turn a missing optional backend into a skip with a reason."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
DATA = Path(__file__).resolve().parent / "data"


def _have(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


_OPTIONAL = {
    "train": (_have("cma"), "needs the optional dependency cma: pip install 'symbarrier[train]'"),
    "smt": (_have("cvc5"), "needs the optional dependency cvc5: pip install 'symbarrier[smt]'"),
    "dist": (_have("distributed"),
             "needs dask.distributed: pip install 'symbarrier[dist]'"),
    "dreal": (_have("dreal") or shutil.which("dreal") is not None,
              "dReal is not installed (its wheel needs IBEX 2.7.4, not on PyPI/Debian here)"),
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        for marker, (ok, reason) in _OPTIONAL.items():
            # the marker itself, not a keyword: a checkout directory named "dreal" is one
            if item.get_closest_marker(marker) is not None and not ok:
                item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture
def write_yaml(tmp_path):
    """Write text to a YAML file in a temporary folder and return its path."""

    def _write(text: str, name: str = "model.yaml") -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path

    return _write
