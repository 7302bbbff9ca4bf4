"""Issue 17 item 1: a falsified system gets ``"status": "unsafe"``, a witness and exit code 4.

The witness is checked here independently of symbarrier: the model file is read by the numpy
evaluator of ``test_hostile.py`` and the trajectory integrated by scipy (DOP853, rtol 1e-11).
Forged witnesses are refused when the document is inconsistent, and not confirmed by
``recheck`` (exit 5, undecided) when the document is consistent but the trajectory is not a
solution, does not start in X0 or does not end in U.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier import witness as witness_module
from symbarrier.certificate import Certificate
from symbarrier.cli import main
from symbarrier.errors import CertificateError
from symbarrier.model.loader import load_model

from .test_hostile import HOSTILE, NumpyModel

SPIKES = HOSTILE / "highfreq_spikes.yaml"        # a trajectory from X0 crosses x1 = 2 (U)
FACES = HOSTILE / "touch_faces.yaml"             # X0 and U share a face: unsafe at t = 0
LEVEL = ["--set", "lie_region=level_set"]


@pytest.fixture(scope="module")
def spikes(tmp_path_factory) -> tuple[Path, dict, str]:
    path = tmp_path_factory.mktemp("falsified") / "spikes.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["verify", str(SPIKES), *LEVEL, "--certificate", str(path)]) == 4
    return path, json.loads(path.read_text()), out.getvalue()


def _independent_flow(model: NumpyModel, x0, times) -> np.ndarray:
    from scipy.integrate import solve_ivp
    if len(times) == 1:
        return np.array([x0], float)
    sol = solve_ivp(model.rhs, (0.0, times[-1]), np.array(x0, float), method="DOP853",
                    t_eval=times, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    return sol.y.T


def test_verify_reports_unsafe_with_exit_4_and_a_witness(spikes):
    path, data, out = spikes
    assert "UNSAFE (trajectory_reaches_unsafe)" in out and "witness: x(0) = " in out
    assert data["status"] == "unsafe" and data["reason"] == "trajectory_reaches_unsafe"
    assert data["generator"] is None and data["level"] is None
    w = data["witness"]
    assert set(w) == {"initial", "time", "point", "times", "states", "integrator"}
    assert w["times"][0] == 0 and w["times"][-1] == w["time"] > 0
    assert w["states"][0] == w["initial"] and w["states"][-1] == w["point"]
    assert "rtol=1e-10" in w["integrator"]
    # independent: x0 in X0, the recorded trajectory is a solution, and its end is in U
    model = NumpyModel(SPIKES)
    assert model.in_initial(np.array(w["initial"]))
    ref = _independent_flow(model, w["initial"], np.array(w["times"]))
    np.testing.assert_allclose(np.array(w["states"]), ref, rtol=1e-7, atol=1e-9)
    assert model.in_unsafe(ref[-1]) and model.in_unsafe(np.array(w["point"]))
    assert not model.in_unsafe(ref[-2])       # stored up to and including the entry into U
    cert = Certificate.load(path)             # the reader accepts what verify wrote
    assert cert.status == "unsafe" and cert.witness.time == w["time"]


def test_verify_json_exits_4_too(capsys):
    assert main(["verify", str(SPIKES), *LEVEL, "--json"]) == 4
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "unsafe" and len(data["witness"]["times"]) >= 2


def test_a_point_of_x0_and_u_is_unsafe_at_time_0(tmp_path):
    cert = symbarrier.verify(FACES, lie_region="level_set", certificate=tmp_path / "c.json")
    assert (cert.status, cert.reason) == ("unsafe", "initial_set_meets_unsafe")
    w = cert.witness
    assert w.time == 0 and w.times == (0.0,) and w.point == w.initial
    model = NumpyModel(FACES)
    assert model.in_initial(np.array(w.point)) and model.in_unsafe(np.array(w.point))
    assert main(["recheck", str(FACES), str(tmp_path / "c.json")]) == 1


def test_a_witness_the_re_check_does_not_confirm_stays_unknown(monkeypatch, capsys):
    """With a margin no point of U can have, the suggested witness is not confirmed: the run
    keeps today's outcome (unknown, exit 1) and the message says why."""
    monkeypatch.setattr(witness_module, "MARGIN", 10.0)
    assert main(["verify", str(SPIKES), *LEVEL]) == 1
    out = capsys.readouterr().out
    assert "NOT CERTIFIED (trajectory_reaches_unsafe)" in out
    assert "not reported as unsafe" in out and "never lies in it with margin 10" in out


def test_recheck_confirms_the_witness(spikes, capsys):
    path, _, _ = spikes
    assert main(["recheck", str(SPIKES), str(path)]) == 1
    assert "numerically confirmed (two integrators agree)" in capsys.readouterr().out
    assert main(["recheck", str(SPIKES), str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["outcome"] == "counterexample" and report["status"] == "unsafe"
    assert report["conditions"][0]["query"] == "witness"


def _mutate(data: dict, fn) -> dict:
    d = copy.deepcopy(data)
    fn(d)
    return d


def _set(key, value):
    def fn(d):
        d["witness"][key] = value
    return fn


BAD_DOCUMENTS = {
    "one state short": (_set("initial", [0.1]), "witness.initial"),
    "not finite": (_set("time", float("nan")), "witness.time"),
    "time not the last of times": (lambda d: d["witness"].update(time=d["witness"]["time"]
                                                                 + 1), "witness.time"),
    "times not increasing": (lambda d: d["witness"]["times"].reverse(), "witness.times"),
    "a row missing": (lambda d: d["witness"]["states"].pop(1), "witness.states"),
    "point not the last state": (lambda d: d["witness"].update(point=[3.0, 0.0]),
                                 "witness.states"),
    "unknown key": (_set("margin", 0.0), "witness"),
    "unsafe without a witness": (lambda d: d.pop("witness"), "witness"),
    "unsafe with a level": (lambda d: d.update(level=1.0), "status"),
    "unsafe for another reason": (lambda d: d.update(reason="max_iterations"), "status"),
    "unknown with a witness": (lambda d: d.update(status="unknown"), "witness"),
}


@pytest.mark.parametrize("name", sorted(BAD_DOCUMENTS))
def test_an_inconsistent_witness_is_refused(spikes, tmp_path, name):
    _, data, _ = spikes
    fn, key = BAD_DOCUMENTS[name]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_mutate(data, fn)))
    with pytest.raises(CertificateError) as info:
        Certificate.load(path)
    assert info.value.key == key and info.value.file == str(path)
    assert main(["recheck", str(SPIKES), str(path)]) == 2


def _shift_trajectory(d):        # a consistent document whose trajectory is not a solution
    w = d["witness"]
    w["states"] = [[x + 0.01, y] for x, y in w["states"]]
    w["initial"], w["point"] = w["states"][0], w["states"][-1]


def _outside_x0(d):              # the same trajectory, started outside X0 (x1 = 0.6)
    w = d["witness"]
    w["initial"] = w["states"][0] = [0.6, w["initial"][1]]


def _short(d):                   # cut before the entry into U: ends inside the domain
    w = d["witness"]
    for k in ("times", "states"):
        w[k] = w[k][:-5]
    w["time"], w["point"] = w["times"][-1], w["states"][-1]


@pytest.mark.parametrize("forge", [_shift_trajectory, _outside_x0, _short],
                         ids=lambda f: f.__name__)
def test_a_forged_witness_is_not_confirmed(spikes, tmp_path, capsys, forge):
    _, data, _ = spikes
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(_mutate(data, forge)))
    Certificate.load(path)                               # well-formed ...
    assert main(["recheck", str(SPIKES), str(path)]) == 5    # ... but undecided, not exit 1
    assert "NOT confirmed" in capsys.readouterr().out


def test_the_plot_of_a_falsified_run_draws_the_witness(spikes, tmp_path):
    """The certificate's witness reaches the plot as (times, states) and is drawn as its own
    line through the recorded states."""
    import matplotlib.colors as mcolors

    from symbarrier.cli import _witness_pair
    from symbarrier.plotting import phase_figure
    from symbarrier.plotting.phase import ORANGE
    path, data, _ = spikes
    w = Certificate.load(path).witness
    t, S = _witness_pair(Certificate.load(path))
    np.testing.assert_array_equal(t, w.times)
    np.testing.assert_array_equal(S, w.states)
    np.testing.assert_allclose(S[0], w.initial)
    fig = phase_figure(load_model(SPIKES), None, witness=(t, S))
    lines = [ln for ln in fig.axes[0].get_lines()
             if mcolors.same_color(ln.get_color(), ORANGE) and len(ln.get_xdata()) == len(t)]
    assert lines, "the witness trajectory is not drawn"
    np.testing.assert_allclose(lines[0].get_xdata(), S[:, 0])
    np.testing.assert_allclose(lines[0].get_ydata(), S[:, 1])
    assert main(["plot", str(SPIKES), str(path), "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 1000
