"""``template: auto`` is the default (issue 14): a model that quadratic certifies takes the
same path, a model that needs quartic gets it, the certificate names the winner, escalation
stops on reasons no template changes; ``polynomial, degree: 2`` means every monomial of
degree <= 2."""

from __future__ import annotations

import pytest

import symbarrier
from symbarrier.model.loader import load_model
from symbarrier.options import SynthesisOptions
from symbarrier.synth import cegis
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.template.basis import build_template
from symbarrier.verdicts import Reason

from .conftest import MODELS

MODEL = """symbarrier: 1
name: {name}
states: [x1, x2, x3]
dynamics:
  x1: -x1 + x2
  x2: -x2 + x3
  x3: -x3{extra}
sets:
  initial: {{box: {{x1: [-0.2, 0.2], x2: [-0.2, 0.2], x3: [-0.2, 0.2]}}}}
  unsafe:  {{outside_box: {{x1: [-2, 2], x2: [-2, 2], x3: [-2, 2]}}}}
  domain:  {{box: {{x1: [-2, 2], x2: [-2, 2], x3: [-2, 2]}}}}
synthesis:
{synthesis}"""


def _write(tmp_path, name="chain3", extra="", synthesis="  seed_traces: 20\n"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(MODEL.format(name=name, extra=extra, synthesis=synthesis))
    return path


def test_the_default_template_is_auto():
    assert SynthesisOptions().template == "auto"


def test_polynomial_degree_2_has_every_monomial_up_to_degree_2(tmp_path):
    spec = load_model(_write(tmp_path, synthesis="  template: polynomial\n  degree: 2\n"))
    t = build_template(spec, build_closed_loop(spec))
    monomials = sorted(tuple(m) for m in t.exponents)
    expected = sorted({(a, b, c) for a in range(3) for b in range(3) for c in range(3)
                       if a + b + c <= 2})
    assert monomials == expected and len(expected) == 10    # 1, 3 linear, 6 quadratic


def _stages(monkeypatch) -> list[str]:
    """Record the template of every stage the synthesizer runs."""
    seen: list[str] = []
    for module in (cegis.level_loop, cegis.domain_loop):
        real = module.run

        def run(ctx, real=real):
            seen.append(ctx.template.name)
            return real(ctx)
        monkeypatch.setattr(module, "run", run)
    return seen


def test_a_quadratic_model_runs_one_stage_and_gives_the_same_certificate(tmp_path,
                                                                         monkeypatch):
    path = _write(tmp_path)
    seen = _stages(monkeypatch)
    auto = symbarrier.verify(path, certificate=tmp_path / "auto.json")
    assert seen == ["quadratic"]
    quad = symbarrier.verify(path, template="quadratic")
    assert auto.safe and auto.template == "quadratic"
    assert auto.generator.coefficients == quad.generator.coefficients
    assert auto.iterations == quad.iterations and auto.level == quad.level
    assert symbarrier.recheck(path, tmp_path / "auto.json").ok


@pytest.mark.slow          # 19 s on the shared machine (three stages of the loop)
def test_a_model_that_needs_quartic_is_certified_by_default(monkeypatch):
    """vanderpol_roa names quartic; without a template it is certified by the third stage
    (quadratic ends max_iterations on it), and the certificate says quartic."""
    spec = load_model(MODELS / "examples" / "vanderpol_roa.yaml")
    assert spec.synthesis.template == "quartic"
    seen = _stages(monkeypatch)
    cert = symbarrier.verify(spec.path, template="auto", max_iterations=6)
    assert cert.safe and cert.template == "quartic"
    assert seen == ["quadratic", "polynomial", "quartic"]


def test_escalation_stops_when_a_trace_reaches_the_unsafe_set(tmp_path, monkeypatch):
    """x3 grows: a trace from X0 leaves the domain; no template can help, so one stage."""
    path = _write(tmp_path, name="unstable", extra=" + 2*x3")
    seen = _stages(monkeypatch)
    cert = symbarrier.verify(path)
    assert not cert.safe
    assert cert.reason in (Reason.TRAJECTORY_LEAVES_DOMAIN.value,
                           Reason.TRAJECTORY_REACHES_UNSAFE.value)
    assert seen == ["quadratic"]
