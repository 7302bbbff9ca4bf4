"""Inputs a hostile review found mishandled: each is refused with exit 2 (or a
:class:`~symbarrier.errors.SymbarrierError`) naming the option, before any work."""

from __future__ import annotations

import numpy as np
import pytest

import symbarrier
from symbarrier.cli import main
from symbarrier.errors import UsageError
from symbarrier.options import MAX_STEPS, MAX_TRACE_VALUES

DRIFT = """\
symbarrier: 1
name: drift
states: [x1, x2]
dynamics:
  x1: 1
  x2: 0
sets:
  initial: {box: {x1: [-0.5, -0.4], x2: [-0.1, 0.1]}}
  unsafe:  {box: {x1: [0.5, 0.6], x2: [-1, 1]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2]}}
"""


@pytest.fixture
def drift(tmp_path):
    path = tmp_path / "drift.yaml"
    path.write_text(DRIFT)
    return path


# --- simulate: run length bounded as verify's seed traces are ---------------------------

@pytest.mark.parametrize("flags, option", [
    (["--horizon", "1e6", "--time-step", "1e-6", "--traces", "1"], "--time-step"),
    (["--horizon", "1e5", "--time-step", "1e-3", "--traces", "100000"], "--time-step"),
    (["--horizon", "100", "--time-step", "1e-3", "--traces", "100000"], "--traces"),
    (["--horizon", "nan"], "--horizon"),
    (["--horizon", "inf"], "--horizon"),
    (["--time-step", "-0.1"], "--time-step"),
    (["--time-step", "nan"], "--time-step"),
    (["--traces", "0"], "--traces"),
    (["--horizon", "1", "--time-step", "2"], "--time-step"),
])
def test_simulate_run_length_is_bounded(drift, capsys, flags, option):
    """Too many time points or numbers (the MemoryError / 10-minute runs) and non-finite or
    non-positive values are exit 2 naming the flag, before any integration."""
    assert main(["simulate", str(drift), *flags]) == 2
    err = capsys.readouterr().err
    assert f"error: {option}:" in err and "Traceback" not in err
    if "--traces" in flags and option == "--traces" and flags[flags.index("--traces") + 1] != "0":
        assert f"{MAX_TRACE_VALUES:g}" in err
    if flags[:2] == ["--horizon", "1e6"]:
        assert f"{MAX_STEPS:g}" in err


def test_api_simulate_run_length_is_bounded(drift):
    """The API already routes these through the synthesis options' bounds."""
    for kw, key in ((dict(horizon=1e6, time_step=1e-6, seed_traces=1), "time_step"),
                    (dict(horizon=float("inf")), "horizon"),
                    (dict(seed_traces=0), "seed_traces")):
        with pytest.raises(UsageError) as info:
            symbarrier.simulate(drift, **kw)
        assert info.value.key == key


# --- simulate --out / simulate(out=) / verify --certificate: the file really written ------

@pytest.mark.parametrize("name, words", [
    ("x.txt", "must end in .npz"), ("x.NPZ", "must end in .npz"), ("", "folder"),
    ("sub/", "folder"), ("missing/x.npz", "does not exist"),
])
def test_simulate_out_names_the_file_written(drift, tmp_path, capsys, name, words):
    (tmp_path / "sub").mkdir()
    target = str(tmp_path / name) if name else str(tmp_path)
    if name.endswith("/"):
        target += "/"
    assert main(["simulate", str(drift), "--traces", "2", "--out", target]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and words in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]   # no work


def test_simulate_out_npz_is_written_where_said(drift, tmp_path, capsys):
    out = tmp_path / "t.npz"
    assert main(["simulate", str(drift), "--traces", "2", "--horizon", "1", "--out",
                 str(out)]) == 0
    assert f"trajectories written to {out}" in capsys.readouterr().out
    assert np.load(out)["states"].shape == (2, 2, 11)


@pytest.mark.parametrize("name", ["x.txt", "sub", "missing/x.npz"])
def test_api_simulate_out_checked_first(drift, tmp_path, name):
    (tmp_path / "sub").mkdir()
    with pytest.raises(UsageError) as info:
        symbarrier.simulate(drift, seed_traces=2, out=tmp_path / name)
    assert info.value.key == "out"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]


@pytest.mark.parametrize("name", ["sub", "sub/", "missing/c.json"])
def test_verify_certificate_path_checked_first(drift, tmp_path, capsys, name):
    (tmp_path / "sub").mkdir()
    assert main(["verify", str(drift), "--certificate", str(tmp_path / name)
                 + ("/" if name.endswith("/") else "")]) == 2
    assert "--certificate" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]
    assert not any((tmp_path / "sub").iterdir())
