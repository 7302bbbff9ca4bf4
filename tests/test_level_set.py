"""``lie_region: level_set``: the loop of ``symbarrier/synth/level_loop.py``, the band queries
it relies on, and the examples whose safety paper query (4) cannot show.

Every certificate is checked three ways: the verifier's ``proved``, the rigorous ``recheck``
(arb), and an independent numpy check of ``generator.expression`` (``certificate_check``
plus a dense check on points projected onto ``{W = l}`` here).
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.conditions.barrier import lie_query
from symbarrier.model.spec import SynthesisOptions, VerifierBudget
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.system.sets import Box, OutsideBox
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.recheck import recheck_query

from .certificate_check import evaluate, sampled_violations, w_and_gradient
from .conftest import DATA, MODELS

EXAMPLES = ["examples/linear4_offset.yaml", "examples/vanderpol_cycle.yaml",
            "examples/vanderpol_roa.yaml"]


# -- an independent check on the level set ----------------------------------------------------
def level_set_points(cert, spec, count: int = 20000, seed: int = 1) -> np.ndarray:
    """Random domain points moved onto ``{W = l}`` by Newton steps, with ``W`` rebuilt from
    ``generator.expression`` by the numpy evaluator of ``certificate_check`` (finite
    differences for the gradient); those that converge inside the domain."""
    rng = np.random.default_rng(seed)
    D = spec.domain
    X = rng.uniform(D.lo, D.hi, size=(count, D.lo.size))
    for _ in range(30):
        W, g = w_and_gradient(cert, X)
        n2 = np.sum(g * g, axis=1)
        X = X - ((W - cert.level) / np.where(n2 > 0, n2, np.inf))[:, None] * g
    W, _ = w_and_gradient(cert, X)
    ok = (np.abs(W - cert.level) < 1e-9 * max(1.0, abs(cert.level))) & D.contains(X)
    return X[ok]


def assert_decreases_on_level_set(cert, spec) -> int:
    loop = build_closed_loop(spec)
    X = level_set_points(cert, spec)
    X = X[~spec.initial.contains(X) & ~spec.unsafe.contains(X)]
    _, g = w_and_gradient(cert, X)
    lie = np.sum(g * loop(X), axis=1)
    assert len(X) > 200, "too few points on the level set to check"
    assert np.all(lie < 0), f"grad W . f >= 0 at {X[~(lie < 0)][:3]}"
    return len(X)


# -- the three examples ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def certified(tmp_path_factory):
    """Certify each example once under level_set (shared by the tests below)."""
    out = {}
    folder = tmp_path_factory.mktemp("certs")
    for model in EXAMPLES:
        path = folder / (model.split("/")[-1] + ".json")
        cert = symbarrier.verify(MODELS / model, seed=0, lie_region="level_set",
                                 certificate=path)
        out[model] = (cert, path)
    return out


@pytest.mark.parametrize("model", EXAMPLES)
def test_example_is_certified_under_level_set(model, certified):
    cert, path = certified[model]
    assert cert.safe, cert.message
    assert cert.lie_region == "level_set" and cert.level == 1.0
    assert all(c["verdict"] == "proved" for c in cert.conditions.values())
    assert {"lie", "initial", "unsafe"} <= set(cert.conditions)
    assert {"lp_s", "query_s", "generator_s", "other_s", "total_s"} <= set(cert.timings)
    assert Certificate.load(path) == cert
    assert json.loads(path.read_text())["lie_region"] == "level_set"
    spec = symbarrier.load_model(MODELS / model)
    assert sampled_violations(spec, build_closed_loop(spec), cert) == \
        {"lie": 0, "initial": 0, "unsafe": 0}
    assert_decreases_on_level_set(cert, spec)


@pytest.mark.parametrize("model", EXAMPLES)
def test_example_certificate_passes_rigorous_recheck(model, certified):
    cert, path = certified[model]
    report = symbarrier.recheck(MODELS / model, path)
    assert report.ok, report.text()
    assert [r.query for r in report.results][0] == "lie"


@pytest.mark.parametrize("model", EXAMPLES)
def test_example_is_not_certified_under_domain(model):
    # rk4 for the time-reversed Van der Pol: it blows up in finite time outside its region
    # of attraction, which makes CVODES (the domain loop's integrator) very slow
    method = "rk4" if model.endswith("vanderpol_roa.yaml") else "cvodes"
    cert = symbarrier.verify(MODELS / model, seed=0, lie_region="domain", method=method)
    assert not cert.safe and cert.level is None
    # lp_failed: with the second-order test the domain query finds the same counterexamples
    # (the origin and points 5e-4 from it) in 13x fewer boxes, and after 9 such rows HiGHS
    # answers "Unknown" on linear4_offset: not certified either way
    assert cert.reason in ("lp_infeasible", "max_iterations", "lp_failed"), cert.reason
    if "lie" in cert.conditions and model.endswith("linear4_offset.yaml"):
        # the equilibrium lies in domain \ (X0 ∪ U): grad W . f = 0 > -gamma there
        np.testing.assert_allclose(cert.conditions["lie"]["counterexample"], 0, atol=1e-6)


def test_paper_query_fails_for_the_level_set_certificate(certified):
    """The certified W of linear4_offset satisfies (d) but not query (4): the verifier finds
    the equilibrium (the origin, outside X0) as a counterexample of the domain query."""
    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.conditions.from_certificate import certificate_queries, template_for_certificate
    cert, _ = certified["examples/linear4_offset.yaml"]
    spec = symbarrier.load_model(MODELS / "examples/linear4_offset.yaml")
    loop = build_closed_loop(spec)
    c = np.array(cert.generator.coefficients)
    q = lie_condition(loop, template_for_certificate(spec, loop, cert), c, cert.gamma)
    r = BranchAndPrune().check(q, VerifierBudget(seconds=30))
    assert r.verdict.value == "counterexample"
    np.testing.assert_allclose(r.counterexamples[0], 0, atol=1e-6)
    assert BranchAndPrune().check(certificate_queries(spec, cert, loop)[0]).proved


def test_limit_cycle_needs_a_non_ellipsoidal_level_set(certified, write_yaml):
    """For Van der Pol no quadratic W can work: on {W = 1} at x2 = 0, dW/dt = -b x1^2
    (needs b > 0), at x1 = 0, dW/dt = (b + 2c mu) x2^2 (needs b < -2c mu < 0)."""
    cert, _ = certified["examples/vanderpol_cycle.yaml"]
    quartic = [e for e, c in zip(cert.generator.monomials, cert.generator.coefficients,
                                 strict=True)
               if sum(e) == 4 and c != 0]
    assert quartic, "the certified level set should be a proper quartic"
    text = (MODELS / "examples/vanderpol_cycle.yaml").read_text()
    quad = write_yaml(text.replace("template: quartic", "template: quadratic")
                      .replace("max_iterations: 15", "max_iterations: 4"))
    assert not symbarrier.verify(quad, seed=0, lie_region="level_set").safe


@pytest.mark.parametrize("model", ["dubins/dubins_tanh_expr.yaml",
                                   "examples/polynomial_balls.yaml"])
@pytest.mark.parametrize("mode", ["level_set", "domain"])
def test_shipped_models_are_certified_in_both_modes(model, mode):
    cert = symbarrier.verify(MODELS / model, seed=0, lie_region=mode)
    assert cert.safe and cert.lie_region == mode, cert.message
    spec = symbarrier.load_model(MODELS / model)
    assert sampled_violations(spec, build_closed_loop(spec), cert) == \
        {"lie": 0, "initial": 0, "unsafe": 0}


def test_default_lie_region_is_level_set():
    assert SynthesisOptions().lie_region == "level_set"
    spec = symbarrier.load_model(MODELS / "dubins/dubins_tanh_expr.yaml")
    assert spec.synthesis.lie_region == "level_set"


# -- unsafe models: never certified, in either mode ---------------------------------------------
SPIRAL = """\
symbarrier: 1
name: spiral_excursion
description: >
  Lightly damped spiral (eigenvalues -0.05 +- i): stable, but the trajectory from the far end
  of X0 swings round through U (at t ~ 3.1) before it decays.  Unsafe.
states: [x1, x2]
dynamics:
  x1: -0.05*x1 - x2
  x2: x1 - 0.05*x2
sets:
  initial: {box: {x1: [-0.2, 2.6], x2: [-0.1, 0.1]}}
  unsafe:  {ball: {center: [-2.2, 0.0], radius: 0.3}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis: {template: TEMPLATE, seed_traces: 40, horizon: HORIZON, max_iterations: 4}
"""


def spiral(write_yaml, horizon=10.0, template="quadratic"):
    return write_yaml(SPIRAL.replace("HORIZON", str(horizon)).replace("TEMPLATE", template),
                      f"spiral_{horizon}_{template}.yaml")


def test_spiral_really_enters_the_unsafe_set(write_yaml):
    from symbarrier.simulation import simulate
    spec = symbarrier.load_model(spiral(write_yaml))
    tr = simulate(build_closed_loop(spec), np.array([[2.6, 0.0]]), 5.0, 0.01)
    assert spec.unsafe.contains(tr.states[0].T).any()


@pytest.mark.parametrize("mode", ["level_set", "domain"])
def test_unsafe_models_are_never_certified(mode, write_yaml, monkeypatch):
    reasons = {}
    for name, path in [("overlap", DATA / "overlap.yaml"),
                       ("destabilizing", DATA / "dubins_destabilizing.yaml"),
                       ("spiral", spiral(write_yaml))]:
        cert = symbarrier.verify(path, seed=0, lie_region=mode, method="rk4")
        assert not cert.safe, name
        reasons[name] = cert.reason
    assert reasons["overlap"] == "initial_set_meets_unsafe"
    if mode == "level_set":   # the reach tube of X0 already shows these two
        # (U is the closed outside of the domain box: leaving the domain is entering U)
        assert reasons["destabilizing"] == "trajectory_reaches_unsafe"
        assert reasons["spiral"] == "trajectory_reaches_unsafe"
    # without the precheck the loop itself must refuse the overlapping sets
    from symbarrier.synth.cegis import Synthesizer
    monkeypatch.setattr(Synthesizer, "precheck", lambda self: None)
    assert not symbarrier.verify(DATA / "overlap.yaml", lie_region=mode).safe


@pytest.mark.parametrize("template", ["quadratic", "quartic"])
@pytest.mark.parametrize("mode", ["level_set", "domain"])
def test_spiral_with_a_horizon_too_short_to_see_the_excursion(mode, template, write_yaml):
    """The traces (0.5 s) never reach U, so only the proofs can refuse."""
    cert = symbarrier.verify(spiral(write_yaml, 0.5, template), seed=0, lie_region=mode)
    assert not cert.safe
    assert cert.reason in ("lp_infeasible", "max_iterations", "level_set_not_found")


# -- the band queries ---------------------------------------------------------------------------
def circle_query(level, region="level_set"):
    """dx/dt with the stable limit cycle r = 1; W = r^2, dW/dt = 2 r^2 (1 - r^2)."""
    x = ca.SX.sym("x", 2)
    r2 = x[0] ** 2 + x[1] ** 2
    f = ca.vertcat(x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0])
    W = r2
    lie = ca.dot(ca.gradient(W, x), f)
    D = Box(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    X0 = Box(np.array([-0.1, -0.1]), np.array([0.1, 0.1]))
    U = OutsideBox(D)
    band = W - level if region == "level_set" else None
    return lie_query(x, lie, 1e-6, D, X0, U, band)


@pytest.mark.parametrize("level,proved", [(2.25, True), (1.44, True), (0.25, False),
                                          (0.81, False)])
def test_band_query_verdicts(level, proved):
    q = circle_query(level)
    r = BranchAndPrune().check(q, VerifierBudget(seconds=30))
    assert r.proved == proved, r.message
    if not proved:
        X = r.counterexamples
        W = np.sum(X ** 2, axis=1)
        np.testing.assert_allclose(W, level, atol=1e-9)       # on the band
        assert np.all(~(np.asarray(q.goal()(X.T)).ravel() < 0))   # really violating
    assert recheck_query(q, max_boxes=50_000 if proved else 2_000).ok == proved


def test_domain_query_fails_where_the_band_query_holds():
    assert not BranchAndPrune().check(circle_query(2.25, "domain")).proved


def test_band_query_smt2_round_trip():
    from symbarrier.export.printer import query_to_smt2
    from symbarrier.verifiers.smt2_solve import solve_smt2_text
    for level, answer in [(2.25, "unsat"), (0.25, "sat")]:
        text = query_to_smt2(circle_query(level), ["x1", "x2"])
        assert "(= W_minus_l 0)" in text
        out, result = solve_smt2_text(text, 1e-3)
        assert (out.strip() == "unsat") == (answer == "unsat"), out


def test_band_sampling_and_projection():
    from symbarrier.conditions.band import band_and_gradient, newton_project, sample_band
    x = ca.SX.sym("x", 2)
    f = band_and_gradient(x, x[0] ** 2 + 4 * x[1] ** 2 + x[0] * x[1] ** 3 - 1.0)
    rng = np.random.default_rng(0)
    P = sample_band(f, np.array([-2.0, -2.0]), np.array([2.0, 2.0]), rng, 2000)
    assert len(P) > 1000
    b = np.asarray(f(P.T)[0]).ravel()
    assert np.max(np.abs(b)) < 1e-8
    Q, ok = newton_project(f, np.zeros((1, 2)))      # zero gradient: stays, not converged
    assert not ok[0] and np.all(Q == 0)


def test_level_set_certificate_exports_and_reads_back(certified, tmp_path):
    from symbarrier.export.printer import export_certificate
    from symbarrier.verifiers.smt2_solve import solve_smt2_text
    cert, path = certified["examples/vanderpol_cycle.yaml"]
    spec = symbarrier.load_model(MODELS / "examples/vanderpol_cycle.yaml")
    files = {p.name: p for p in export_certificate(spec, cert, tmp_path)}
    lie = files["lie.smt2"].read_text()
    assert "(= W_minus_l 0)" in lie
    out, _ = solve_smt2_text(lie, 1e-3)
    assert out.strip() == "unsat"


def test_tampered_level_fails_recheck(certified, tmp_path):
    cert, path = certified["examples/vanderpol_roa.yaml"]
    data = json.loads(path.read_text())
    data["level"] = 3.0          # a level set that reaches outside the region of attraction
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    report = symbarrier.recheck(MODELS / "examples/vanderpol_roa.yaml", bad,
                                max_boxes=20_000)
    assert not report.ok


# -- options and DSOS -------------------------------------------------------------------------
def test_options_are_validated(write_yaml):
    base = (MODELS / "examples/polynomial_balls.yaml").read_text()
    with pytest.raises(symbarrier.ModelFileError, match="did you mean 'dsos'"):
        symbarrier.load_model(write_yaml(base + "  positivity: dsso\n"))
    with pytest.raises(symbarrier.ModelFileError, match="level-set loop only"):
        symbarrier.load_model(write_yaml(base + "  positivity: dsos\n  lie_region: domain\n"))
    spec = symbarrier.load_model(write_yaml(base + "  positivity: dsos\n"))
    assert spec.synthesis.positivity == "dsos" and spec.synthesis.lie_region == "level_set"


@pytest.mark.parametrize("model", ["examples/polynomial_balls.yaml",
                                   "examples/linear4_offset.yaml"])
def test_dsos_certificates_are_positive_definite(model):
    from symbarrier.synth.dsos import gram_matrix
    from symbarrier.template.basis import build_template
    cert = symbarrier.verify(MODELS / model, seed=0, positivity="dsos")
    assert cert.safe, cert.message
    spec = symbarrier.load_model(MODELS / model)
    template = build_template(spec, build_closed_loop(spec))
    D = spec.domain
    Q, z = gram_matrix(template, np.array(cert.generator.coefficients), D.lo, D.hi)
    off = np.sum(np.abs(Q), axis=1) - 2 * np.abs(np.diag(Q))
    assert np.all(off <= 1e-9)                               # diagonally dominant
    rng = np.random.default_rng(0)
    X = rng.uniform(D.lo, D.hi, size=(2000, D.lo.size))
    r = np.maximum(np.abs(D.lo), np.abs(D.hi))
    Z = np.stack([np.prod((X / r) ** np.array(b), axis=1) for b in z], axis=1)
    W = evaluate(cert.generator.expression, {s: X[:, i] for i, s in enumerate(spec.states)})
    np.testing.assert_allclose(W, np.einsum("ki,ij,kj->k", Z, Q, Z), rtol=1e-6, atol=1e-9)
    assert np.all(W > 0)


def test_sextic_dsos_level_set_hugs_the_limit_cycle(write_yaml):
    text = (MODELS / "examples/vanderpol_cycle.yaml").read_text()
    path = write_yaml(text.replace("template: quartic", "template: sextic\n  positivity: dsos"))
    cert = symbarrier.verify(path, seed=0)
    assert cert.safe, cert.message
    assert cert.template == "sextic" and len(cert.generator.coefficients) == 25
    spec = symbarrier.load_model(path)
    assert_decreases_on_level_set(cert, spec)
    rng = np.random.default_rng(0)
    X = rng.uniform(spec.domain.lo, spec.domain.hi, size=(20000, 2))
    W = evaluate(cert.generator.expression, {"x1": X[:, 0], "x2": X[:, 1]})
    assert np.all(W > 0)                                     # positive, as DSOS promises
