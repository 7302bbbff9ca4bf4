"""``symbarrier.simulate`` and ``symbarrier.plot``: what they return, and their keywords
checked as ``verify``'s are (a UsageError naming the keyword)."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier.errors import CertificateError, UsageError
from symbarrier.model.loader import load_model
from symbarrier.simulation import Traces
from symbarrier.simulation import simulate as integrate
from symbarrier.system.closed_loop import build_closed_loop

ROOT = Path(__file__).resolve().parents[1]
EXPR = ROOT / "models" / "dubins" / "dubins_tanh_expr.yaml"
NET = ROOT / "models" / "dubins" / "dubins_small_net.yaml"


def test_names_stay_the_functions_after_the_modules_are_imported():
    importlib.import_module("symbarrier.simulation")
    importlib.import_module("symbarrier.plotting")
    from symbarrier import plot, simulate
    assert callable(symbarrier.simulate) and symbarrier.simulate is simulate
    assert symbarrier.simulate.__module__ == "symbarrier.api_sim"
    assert plot.__module__ == "symbarrier.api_sim"
    assert {"simulate", "plot"} <= set(dir(symbarrier)) and "plot" in symbarrier.__all__


def test_simulate_from_x0_equals_the_integrator(tmp_path):
    x0 = np.array([[0.5, 0.1], [-0.8, -0.2], [2.0, 0.3]])
    tr = symbarrier.simulate(EXPR, x0=x0, horizon=2.0, time_step=0.1, out=tmp_path / "t.npz")
    ref = integrate(build_closed_loop(load_model(EXPR)), x0, 2.0, 0.1)
    assert isinstance(tr, Traces) and tr.states.shape == (3, 2, 21)
    assert np.array_equal(tr.states, ref.states) and np.array_equal(tr.initial, x0)
    with np.load(tmp_path / "t.npz") as saved:
        assert np.array_equal(saved["states"], tr.states)


def test_simulate_random_states_follow_seed_and_model_options():
    spec = load_model(EXPR)
    a = symbarrier.simulate(spec, seed=3, seed_traces=4, method="rk4", horizon=1.0)
    b = symbarrier.simulate(spec, seed=3, seed_traces=4, method="rk4", horizon=1.0)
    c = symbarrier.simulate(spec, seed=4, seed_traces=4, method="rk4", horizon=1.0)
    assert a.states.shape == (4, 2, int(round(1.0 / spec.synthesis.time_step)) + 1)
    assert np.array_equal(a.states, b.states) and not np.array_equal(a.initial, c.initial)
    assert not (spec.initial.contains(a.initial) | spec.unsafe.contains(a.initial)).any()
    default = symbarrier.simulate(spec, method="rk4", horizon=0.5)
    assert len(default.states) == spec.synthesis.seed_traces


@pytest.mark.parametrize("kwargs, key, fragment", [
    ({"seed_trace": 3}, "seed_trace", "did you mean 'seed_traces'"),
    ({"gamma": 1.0}, "gamma", "simulate() has no such keyword"),
    ({"method": "rk5"}, "method", "expected one of cvodes, rk4"),
    ({"horizon": -1}, "horizon", "expected a number > 0"),
    ({"time_step": 5.0, "horizon": 1.0}, "time_step", "longer than the horizon"),
    ({"seed": -1}, "seed", "integer >= 0"),
    ({"seed_traces": 0}, "seed_traces", "positive integer"),
    ({"x0": [[1.0, 2.0, 3.0]]}, "x0", "expected shape (N, 2)"),
    ({"x0": [[np.nan, 0.0]]}, "x0", "finite"),
    ({"x0": [[0.0, 0.0]], "seed_traces": 2}, "x0", "give one of them"),
])
def test_simulate_keywords_are_checked(kwargs, key, fragment):
    with pytest.raises(UsageError) as info:
        symbarrier.simulate(EXPR, **kwargs)
    assert fragment in str(info.value) and info.value.key == key
    both = "x0" in kwargs and "seed_traces" in kwargs
    assert str(info.value).startswith(f"keyword argument{'s' if both else ''} '{key}")


def test_plot_with_and_without_a_certificate(tmp_path):
    cert = symbarrier.verify(EXPR, seed=0, certificate=tmp_path / "c.json")
    assert cert.safe
    out = symbarrier.plot(EXPR, tmp_path / "c.json", out=tmp_path / "a.png", traces=5)
    assert Path(out) == tmp_path / "a.png" and out.stat().st_size > 1000
    tr = symbarrier.simulate(EXPR, seed_traces=3, method="rk4", horizon=1.0)
    out = symbarrier.plot(EXPR, out=tmp_path / "b.png", traces=tr)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_refuses_another_models_certificate_and_bad_keywords(tmp_path):
    cert = symbarrier.verify(EXPR, seed=0)
    with pytest.raises(CertificateError, match="belongs to the model"):
        symbarrier.plot(NET, cert, out=tmp_path / "x.png", traces=2)
    with pytest.raises(UsageError, match="did you mean 'traces'") as info:
        symbarrier.plot(EXPR, out=tmp_path / "x.png", trace=2)
    assert info.value.key == "trace"
    with pytest.raises(UsageError, match="keyword argument 'traces'"):
        symbarrier.plot(EXPR, out=tmp_path / "x.png", traces=0)
    assert not (tmp_path / "x.png").exists()
