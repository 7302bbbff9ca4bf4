"""The paper's loop end to end on the shipped models, with independent checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

import symbarrier
from symbarrier.cli import main
from symbarrier.errors import CertificateError, UsageError
from symbarrier.system.closed_loop import build_closed_loop

from .certificate_check import sampled_violations
from .conftest import DATA, MODELS

SHIPPED = ["dubins/dubins_tanh_expr.yaml", "dubins/dubins_small_net.yaml",
           "examples/polynomial_balls.yaml"]


@pytest.mark.parametrize("model", SHIPPED)
def test_shipped_models_are_certified(model, tmp_path):
    path = MODELS / model
    out = tmp_path / "cert.json"
    cert = symbarrier.verify(path, seed=0, certificate=out)
    assert cert.safe, cert.message
    assert all(c["verdict"] == "proved" for c in cert.conditions.values())
    assert {"lie", "initial", "unsafe"} <= set(cert.conditions)
    spec = symbarrier.load_model(path)
    assert sampled_violations(spec, build_closed_loop(spec), cert) == \
        {"lie": 0, "initial": 0, "unsafe": 0}
    report = symbarrier.recheck(spec, out)
    assert report.ok, report.text()
    back = symbarrier.certificate.Certificate.load(out)
    assert back == cert                          # JSON round trip is exact


def test_polynomial_example_uses_degree_four():
    cert = symbarrier.verify(MODELS / "examples/polynomial_balls.yaml", seed=1)
    assert cert.safe and len(cert.generator.coefficients) == 12   # monomials of degree 2..4
    assert (4, 0) in cert.generator.monomials and (0, 4) in cert.generator.monomials


def test_cli_verify_summary_and_json(tmp_path, capsys):
    model = str(MODELS / "dubins/dubins_tanh_expr.yaml")
    cert = tmp_path / "c.json"
    assert main(["verify", model, "--certificate", str(cert), "--plot",
                 str(tmp_path / "p.png")]) == 0
    out = capsys.readouterr().out
    assert "SAFE" in out and "W(x) =" in out and "level l =" in out and "LP/iter" in out
    assert (tmp_path / "p.png").stat().st_size > 10_000
    assert main(["verify", model, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)          # stdout is exactly one JSON object
    assert data["symbarrier-certificate"] == 1 and data["status"] == "safe"
    assert main(["recheck", model, str(cert)]) == 0
    assert main(["plot", model, str(cert), "--out", str(tmp_path / "q.png")]) == 0


def test_overlapping_sets_are_never_certified(capsys):
    # issue 17: a point of X0 ∩ U is a falsified verdict, exit 4 (was 1, not certified)
    assert main(["verify", str(DATA / "overlap.yaml")]) == 4
    out = capsys.readouterr().out
    assert "UNSAFE (initial_set_meets_unsafe)" in out and "witness: x(0) = " in out


def test_overlap_without_the_precheck_still_fails(monkeypatch):
    from symbarrier.synth.cegis import Synthesizer
    monkeypatch.setattr(Synthesizer, "precheck", lambda self: None)
    cert = symbarrier.verify(DATA / "overlap.yaml")
    # with the default template: auto, quadratic ends lp_infeasible and the next stage finds
    # that a trace from X0 (which meets U) is in U
    assert not cert.safe and cert.reason in ("level_set_not_found", "max_iterations",
                                             "lp_infeasible", "trajectory_reaches_unsafe")


def test_destabilizing_controller_is_never_certified(capsys):
    # issue 17: its trajectory into U is re-checked and reported as unsafe, exit 4 (was 1)
    assert main(["verify", str(DATA / "dubins_destabilizing.yaml")]) == 4
    out = capsys.readouterr().out
    assert "UNSAFE (trajectory_reaches_unsafe)" in out and "SAFE:" not in out


def test_tampered_certificate_fails_recheck(tmp_path):
    model = MODELS / "dubins/dubins_tanh_expr.yaml"
    out = tmp_path / "c.json"
    cert = symbarrier.verify(model, certificate=out)
    data = json.loads(out.read_text())
    data["level"] = 50.0                   # far above the unsafe bound
    out.write_text(json.dumps(data))
    report = symbarrier.recheck(model, out)
    assert not report.ok and any(not r.ok for r in report.results)
    assert main(["recheck", str(model), str(out)]) == 1
    data["level"] = cert.level
    data["model_sha256"] = "0" * 64
    out.write_text(json.dumps(data))
    # issue 17: exit 2
    with pytest.raises(CertificateError, match="model file or its network file changed"):
        symbarrier.recheck(model, out)


def test_unknown_override_is_a_clear_error():
    # a keyword mistake is a UsageError naming the keyword (not a model-file error)
    with pytest.raises(UsageError, match="keyword argument 'max_iteration'.*did you mean "
                       "'max_iterations'"):
        symbarrier.verify(MODELS / "dubins/dubins_tanh_expr.yaml", max_iteration=3)


def test_verify_is_reproducible():
    a = symbarrier.verify(MODELS / "dubins/dubins_small_net.yaml", seed=3)
    b = symbarrier.verify(MODELS / "dubins/dubins_small_net.yaml", seed=3)
    assert a.generator == b.generator and a.level == b.level
    assert np.isfinite(a.level)


def test_template_override_is_honoured_and_rechecked(tmp_path):
    model = MODELS / "dubins/dubins_tanh_expr.yaml"
    out = tmp_path / "c.json"
    cert = symbarrier.verify(model, template="polynomial", degree=4, lie_region="domain",
                             constant_and_linear=False, certificate=out)
    assert cert.safe and len(cert.generator.coefficients) == 12 and cert.template == "polynomial"
    assert symbarrier.recheck(model, out).ok      # rebuilt from the certificate's monomials


def test_bad_override_values_are_clear_errors():
    model = MODELS / "dubins/dubins_tanh_expr.yaml"
    with pytest.raises(UsageError, match="did you mean 'level_set'"):
        symbarrier.verify(model, lie_region="level_sets")
    with pytest.raises(UsageError, match="level-set loop only"):
        symbarrier.verify(model, lie_region="domain", positivity="dsos")


def test_saved_cover_bounds_hold(tmp_path):
    model = MODELS / "dubins/dubins_tanh_expr.yaml"
    npz = tmp_path / "cover.npz"
    assert main(["verify", str(model), "--cover", str(npz)]) == 0
    data = np.load(npz)
    assert {"lie_lo", "lie_hi", "lie_bound", "initial_bound"} <= set(data.files)
    assert np.all(data["lie_bound"] < 0) and len(data["lie_lo"]) > 10
    assert np.all(data["lie_lo"] <= data["lie_hi"])


def test_verifier_plugin_class_or_instance_is_accepted():
    """The registry's contract: a name, a Verifier subclass or an instance (DESIGN)."""
    from symbarrier.verifiers.registry import verifier_class
    cls = verifier_class("interval")
    model = MODELS / "dubins" / "dubins_tanh_expr.yaml"
    for given in (cls, cls(seed=0)):
        cert = symbarrier.verify(model, seed=0, verifier=given)
        assert cert.safe and cert.verifier == "interval"
    with pytest.raises(UsageError, match="verifier"):
        symbarrier.verify(model, seed=0, verifier=object())


def test_api_functions_are_plain_with_their_signatures():
    """symbarrier.verify / recheck are the functions of symbarrier.api, not a callable
    package: help() and IDEs see the documented keywords (issue 13)."""
    import inspect

    from symbarrier import api
    assert symbarrier.verify is api.verify and symbarrier.recheck is api.recheck
    params = inspect.signature(symbarrier.verify).parameters
    for key in ("seed", "verifier", "certificate", "smt2_dir", "cover", "method"):
        assert params[key].kind is inspect.Parameter.KEYWORD_ONLY
    assert {"max_boxes", "seconds"} <= set(inspect.signature(symbarrier.recheck).parameters)
    with pytest.raises(AttributeError):
        symbarrier.no_such_function   # noqa: B018
