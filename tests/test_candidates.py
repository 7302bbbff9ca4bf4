"""Linearisation candidates (symbarrier.synth.candidates), template: auto, polynomial defaults."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier
from symbarrier.model.loader import load_model
from symbarrier.synth import candidates as C
from symbarrier.synth.cegis import Synthesizer
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.template.basis import build_template
from symbarrier.verifiers.registry import get_verifier

from .certificate_check import sampled_violations
from .conftest import MODELS

# a stable linear loop whose equilibrium (1, -0.5) is not the origin
SHIFTED = """symbarrier: 1
name: shifted
states: [x1, x2]
dynamics:
  x1: x2 + 0.5
  x2: -(x1 - 1) - {damp}*(x2 + 0.5)
sets:
  initial: {{box: {{x1: [0.8, 1.2], x2: [-0.7, -0.3]}}}}
  unsafe:  {{outside_box: {{x1: [-2, 4], x2: [-3.5, 2.5]}}}}
  domain:  {{box: {{x1: [-2, 4], x2: [-3.5, 2.5]}}}}
synthesis:
  template: {template}
  seed_traces: 20
  horizon: 5.0
"""


def _model(tmp_path, damp="1.0", template="polynomial"):
    path = tmp_path / "shifted.yaml"
    path.write_text(SHIFTED.format(damp=damp, template=template))
    return load_model(path)


def test_equilibrium_off_the_origin(tmp_path):
    loop = build_closed_loop(_model(tmp_path))
    x = C.equilibrium(loop)
    assert x is not None and np.allclose(x, [1.0, -0.5], atol=1e-9)
    assert np.max(np.abs(loop(x[None, :]))) < 1e-9


def test_lyapunov_matrices_solve_the_equation_and_refuse_unstable():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    r = np.array([2.0, 3.0])
    out = C.lyapunov_matrices(A, r)
    assert [label for label, _ in out] == ["Q = diag(1/r^2)", "Q = I"]
    for (_, P), Q in zip(out, (np.diag(1 / r ** 2), np.eye(2))):
        assert np.allclose(A.T @ P + P @ A, -Q, atol=1e-12)
        assert np.min(np.linalg.eigvalsh(P)) > 0
    assert C.lyapunov_matrices(np.array([[0.1, 1.0], [0.0, -1.0]]), r) == []


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       st.lists(st.floats(-4, 4), min_size=6, max_size=6))
def test_template_coefficients_reproduce_w(x_star, pts):
    """c . phi(x) == (x - x*)^T P (x - x*) at random points, for the full degree-2 template."""
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        spec = _model(Path(d))
    loop = build_closed_loop(spec)
    t = build_template(spec, loop)                       # polynomial degree 2: 6 monomials
    P = np.array([[2.0, 0.3], [0.3, 0.5]])
    xs = np.array(x_star)
    c = C.template_coefficients(t, P, xs)
    X = np.array(pts).reshape(3, 2)
    phi, _ = t.rows(X)
    want = np.einsum("ni,ij,nj->n", X - xs, P, X - xs)
    assert np.allclose(phi @ c, want, rtol=1e-9, atol=1e-9)


def test_quadratic_template_has_no_shifted_candidate(tmp_path):
    spec = _model(tmp_path, template="quadratic")
    t = build_template(spec, build_closed_loop(spec))
    P = np.eye(2)
    assert C.template_coefficients(t, P, np.array([1.0, -0.5])) is None
    assert C.template_coefficients(t, P, np.zeros(2)) is not None


def test_sdp_gives_a_lyapunov_matrix_that_separates():
    spec = load_model(MODELS / "examples/linear4_offset.yaml")
    loop = build_closed_loop(spec)
    from symbarrier.synth.samplers import initial_samples, outer_samples
    from symbarrier.synth.sdp import Constraints, lyapunov_sdp
    rng = np.random.default_rng(0)
    inner, outer = initial_samples(spec, 1000, rng), outer_samples(spec, 1000, rng)
    A = np.asarray(loop.jacobian(np.zeros(4))).reshape(4, 4)
    r = np.full(4, 4.0)
    box = (spec.domain.lo, spec.domain.hi)
    P, ratio = lyapunov_sdp(A, np.zeros(4), r, Constraints(inner, outer), (inner, outer), box,
                            C.MIN_RATIO)
    assert np.max(np.linalg.eigvalsh(A.T @ P + P @ A)) < 0 < np.min(np.linalg.eigvalsh(P))
    W = lambda X: np.einsum("ni,ij,nj->n", X, P, X)     # noqa: E731
    assert ratio > 1 and np.min(W(outer)) / np.max(W(inner)) >= ratio * (1 - 1e-9)
    # no separating ellipsoid: an outer point inside X0 makes the ratio < 1
    bad = np.concatenate([outer, inner[:1]])
    assert lyapunov_sdp(A, np.zeros(4), r, Constraints(inner, bad), (inner, bad), box,
                        C.MIN_RATIO) is None


def test_candidate_certificate_is_proved_rechecked_and_sampled(tmp_path):
    spec = load_model(MODELS / "examples/linear4_offset.yaml")
    out = tmp_path / "c.json"
    cert = symbarrier.verify(spec.path, certificate=out)
    assert cert.safe and cert.iterations == 0          # the candidate won before any LP
    assert cert.timings["lp_s"] == 0.0
    assert symbarrier.recheck(spec.path, out).ok
    v = sampled_violations(spec, build_closed_loop(spec), cert, points=20000)
    assert all(k == 0 for k in v.values()), v


def test_candidates_none_keeps_the_trace_lp(tmp_path):
    spec = load_model(MODELS / "examples/linear4_offset.yaml")
    cert = symbarrier.verify(spec.path, candidates="none")
    assert cert.safe and cert.iterations >= 1 and cert.timings["lp_s"] > 0


def test_shifted_equilibrium_certified_with_constant_and_linear_terms(tmp_path):
    spec = _model(tmp_path)
    cert = symbarrier.verify(spec.path, certificate=tmp_path / "c.json")
    assert cert.safe and cert.iterations == 0 and len(cert.generator.coefficients) == 6
    assert symbarrier.recheck(spec.path, tmp_path / "c.json").ok


def test_polynomial_default_includes_constant_and_linear(tmp_path):
    spec = _model(tmp_path)
    loop = build_closed_loop(spec)
    assert build_template(spec, loop).size == 6           # 1, x1, x2, x1^2, x1 x2, x2^2
    opts = symbarrier.api.synthesis_options(spec, {"constant_and_linear": False})
    assert build_template(spec, loop, opts).size == 3


def test_auto_stages(tmp_path):
    spec = _model(tmp_path, template="auto")
    syn = Synthesizer(spec, get_verifier("interval"))
    names = [build_template(spec, syn.loop, o).name for o in syn.stages]
    sizes = [build_template(spec, syn.loop, o).size for o in syn.stages]
    assert names == ["quadratic", "polynomial", "quartic"] and sizes == [3, 6, 12]
    out = tmp_path / "c.json"
    cert = symbarrier.verify(spec.path, certificate=out)
    assert cert.safe and cert.template == "quadratic"      # the first stage proves: stop
    assert symbarrier.recheck(spec.path, out).ok


def test_auto_escalates_past_a_stage_that_fails(tmp_path, monkeypatch):
    """A first stage that cannot prove (a linear W has no bounded level set) hands over to
    the next; the certificate records the stage that won and recheck rebuilds it."""
    from symbarrier.synth import cegis
    monkeypatch.setattr(cegis, "AUTO_STAGES", (
        {"template": "custom", "basis": ("x1",), "max_iterations": 2},
        {"template": "polynomial", "degree": 2, "constant_and_linear": True}))
    spec = _model(tmp_path, template="auto")
    out = tmp_path / "c.json"
    cert = symbarrier.verify(spec.path, certificate=out)
    assert cert.safe and cert.template == "polynomial"
    assert len(cert.generator.coefficients) == 6
    assert symbarrier.recheck(spec.path, out).ok


@pytest.mark.parametrize("bad", ["sometimes", 1, True])
def test_candidates_option_rejects_bad_values(tmp_path, bad):
    spec = _model(tmp_path)
    with pytest.raises(symbarrier.errors.SymbarrierError, match="candidates"):
        symbarrier.api.synthesis_options(spec, {"candidates": bad})
