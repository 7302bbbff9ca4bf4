"""The twelve CMA-ES-trained Dubins controllers: certified, independently sampled, re-proved."""

from __future__ import annotations

import pytest

import symbarrier
from symbarrier.system.closed_loop import build_closed_loop

from .certificate_check import sampled_violations
from .conftest import MODELS

SIZES = (10, 20, 40, 50, 70, 80, 90, 100, 300, 500, 700, 1000)


def _check(size: int, mode: str, tmp_path) -> None:
    path = MODELS / f"dubins/dubins_tansig_{size}.yaml"
    out = tmp_path / f"c{size}_{mode}.json"
    cert = symbarrier.verify(path, seed=0, lie_region=mode, certificate=out)
    assert cert.safe, cert.message
    spec = symbarrier.load_model(path)
    assert sampled_violations(spec, build_closed_loop(spec), cert, points=50_000) == \
        {"lie": 0, "initial": 0, "unsafe": 0}
    report = symbarrier.recheck(spec, out)
    assert report.ok, report.text()


@pytest.mark.parametrize("mode", ["level_set", "domain"])
def test_smallest_controller(mode, tmp_path):
    _check(10, mode, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("size", SIZES[1:])
def test_every_trained_controller(size, tmp_path):
    _check(size, "level_set", tmp_path)


def test_all_twelve_models_are_shipped():
    for size in SIZES:
        spec = symbarrier.load_model(MODELS / f"dubins/dubins_tansig_{size}.yaml")
        assert spec.controller.network.hidden_neurons == size
