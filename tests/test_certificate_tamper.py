"""Tampered certificates: ``recheck`` must reject every mutation that is actually invalid.

Certificates of three shipped model runs are mutated one field at a time (coefficients
scaled, sign-flipped, perturbed, with the expression kept stale or rewritten to match; level,
gamma, states, lie_region, monomials, template, expression text, types).  For each mutation
an independent check written here decides whether the mutated document is invalid: its own
type rules, then dense random sampling of conditions (a)-(d) with numpy (``W`` evaluated
from the monomials *and* from the expression text with the small evaluator of
``certificate_check.py``, ``f`` from the model's closed loop).  ``recheck`` must reject every
mutation found invalid, with a clean :class:`CertificateError` naming the certificate file
or a report that is not ok; it may also reject valid ones (it is allowed to be
conservative), and the counts are printed.
"""

from __future__ import annotations

import copy
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier.errors import CertificateError
from symbarrier.system.closed_loop import build_closed_loop

from .certificate_check import evaluate

MODELS = Path(__file__).resolve().parents[1] / "models"
RUNS = {"tanh_level": ("dubins/dubins_tanh_expr.yaml", {}),
        "tanh_domain": ("dubins/dubins_tanh_expr.yaml", {"lie_region": "domain"}),
        "balls": ("examples/polynomial_balls.yaml", {})}
BUDGET = {"max_boxes": 20_000, "seconds": 5.0}


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    out = {}
    d = tmp_path_factory.mktemp("tamper")
    for key, (model, kw) in RUNS.items():
        path = d / f"{key}.json"
        cert = symbarrier.verify(MODELS / model, seed=0, certificate=path, **kw)
        assert cert.safe, key
        spec = symbarrier.load_model(MODELS / model)
        out[key] = (spec, build_closed_loop(spec), json.loads(path.read_text()), d)
    return out


# -- the independent check --------------------------------------------------------------------
def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def document_problem(spec, data: dict) -> str | None:
    """The type rules a certificate of ``spec`` must satisfy (written independently)."""
    g = data.get("generator")
    if not isinstance(g, dict) or not isinstance(g.get("expression"), str):
        return "generator"
    c, mons = g.get("coefficients"), g.get("monomials")
    n = len(spec.states)
    if data.get("states") != list(spec.states):
        return "states"
    if not (isinstance(c, list) and c and all(_num(x) for x in c)):
        return "coefficients"
    if not (isinstance(mons, list) and len(mons) == len(c) and "basis" not in g
            and all(isinstance(m, list) and len(m) == n and all(
                isinstance(e, int) and not isinstance(e, bool) and e >= 0 for e in m)
                for m in mons)) or len({tuple(m) for m in mons}) != len(mons):
        return "monomials"
    if data.get("template") == "custom":
        return "template"
    if not _num(data.get("level")):
        return "level"
    if not (_num(data.get("gamma")) and data["gamma"] > 0):
        return "gamma"
    if data.get("lie_region") not in ("domain", "level_set"):
        return "lie_region"
    if data.get("status") != "safe" or data.get("model_sha256") != spec.sha256:
        return "status/model"
    if not isinstance(data.get("seed"), int) or isinstance(data.get("seed"), bool):
        return "seed"
    return None


def w_grad(data: dict, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``W`` and ``grad W`` from the coefficients and monomials, with numpy."""
    g = data["generator"]
    c, M = np.array(g["coefficients"], float), np.array(g["monomials"], int)
    with np.errstate(all="ignore"):
        pows = [np.ones_like(X)]
        for _ in range(int(M.max())):
            pows.append(pows[-1] * X)
        Pw = np.array(pows)                                   # P[k, :, j] = x_j^k

        def terms(E):
            return np.prod([Pw[E[:, j], :, j] for j in range(X.shape[1])], axis=0)   # (m, N)

        W = c @ terms(M)
        grad = [(c * M[:, j]) @ terms(M - np.eye(X.shape[1], dtype=int)[j] * (M[:, [j]] > 0))
                for j in range(X.shape[1])]
    return W, np.array(grad).T


def lie_points(spec, data: dict, X: np.ndarray) -> np.ndarray:
    """The sample points where the Lie condition is claimed: ``domain \\ (X0 ∪ U)``, and for
    ``lie_region: level_set`` only their Newton projections onto ``{W = l}``."""
    D, level = spec.domain, float(data["level"])
    P = X[~spec.initial.contains(X) & ~spec.unsafe.contains(X)]
    if data["lie_region"] == "level_set":
        P = P[:10_000]
        for _ in range(12):
            w, g = w_grad(data, P)
            with np.errstate(all="ignore"):
                P = P - ((w - level) / np.sum(g * g, axis=1))[:, None] * g
        w, _ = w_grad(data, P)
        keep = np.isfinite(w) & (np.abs(w - level) < 1e-9 * (1 + abs(level)))
        P = P[keep & D.contains(P)]
        P = P[~spec.initial.contains(P) & ~spec.unsafe.contains(P)]
    return P


def sampled_problem(spec, loop, data: dict, points: int = 30_000, seed: int = 1) -> str | None:
    """The first condition that dense random sampling finds violated, or None."""
    problem = document_problem(spec, data)
    if problem:
        return problem
    rng = np.random.default_rng(seed)
    D, states = spec.domain, spec.states
    X = rng.uniform(D.lo, D.hi, size=(points, D.lo.size))
    W, _ = w_grad(data, X)
    try:
        with np.errstate(all="ignore"):
            text = evaluate(data["generator"]["expression"],
                            {s: X[:, i] for i, s in enumerate(states)})
    except (KeyError, AttributeError, ValueError, SyntaxError):
        return "expression unreadable"
    with np.errstate(all="ignore"):
        if not np.all(np.abs(text - W) <= 1e-9 * (np.abs(W) + 1)):
            return "expression"
    level, gamma = float(data["level"]), float(data["gamma"])
    x0 = spec.initial.sample(rng, points // 4, D)
    if not np.all(w_grad(data, x0)[0] < level):
        return "a: W < l on X0"
    faces = np.concatenate([rng.uniform(lo, hi, size=(points // 8, D.lo.size))
                            for lo, hi in D.faces()])
    outer = np.concatenate([faces, X[spec.unsafe.contains(X)]])
    if not np.all(w_grad(data, outer)[0] > level):
        return "b/c: W > l on U ∩ domain and the faces"
    P = lie_points(spec, data, X)
    _, g = w_grad(data, P)
    f = loop(P)
    lie = np.sum(g * f, axis=1)
    tol = 1e-9 * (np.linalg.norm(g, axis=1) * np.linalg.norm(f, axis=1) + 1)
    if not np.all(lie + gamma < tol):
        return "d: grad W · f < -gamma"
    return None


# -- the mutations ----------------------------------------------------------------------------
def _monomial(m, states) -> str:
    parts = [s if k == 1 else f"{s}^{k}" for s, k in zip(states, m) if k]
    return "*".join(parts)


def rewrite(data: dict) -> dict:
    """Make ``generator.expression`` match the (mutated) coefficients and monomials."""
    g = data["generator"]
    terms = [f"{float(c)!r}" + (f"*{_monomial(m, data['states'])}" if any(m) else "")
             for c, m in zip(g["coefficients"], g["monomials"])]
    g["expression"] = " + ".join(terms)
    return data


def _set(path, value, consistent=False):
    def f(d):
        *head, last = path
        t = d
        for k in head:
            t = t[k]
        t[last] = value(t[last]) if callable(value) else value
        return rewrite(d) if consistent else d
    return f


def mutations(data: dict) -> dict:
    m = len(data["generator"]["coefficients"])
    out = {
        "level x30": _set(["level"], lambda v: v * 30),
        "level /100": _set(["level"], lambda v: v / 100),
        "level +tiny": _set(["level"], lambda v: math.nextafter(v, math.inf)),
        "level string": _set(["level"], lambda v: str(v)),
        "level true": _set(["level"], True),
        "level null": _set(["level"], None),
        "gamma -1": _set(["gamma"], -1.0),
        "gamma 0": _set(["gamma"], 0.0),
        "gamma string": _set(["gamma"], "1e-6"),
        "gamma huge": _set(["gamma"], 1e6),
        "states swapped": _set(["states"], lambda v: v[::-1]),
        "states renamed": _set(["states"], lambda v: [v[0] + "_", *v[1:]]),
        "lie_region bogus": _set(["lie_region"], "bogus"),
        "lie_region switched": _set(["lie_region"],
                                    lambda v: "domain" if v == "level_set" else "level_set"),
        "template custom": _set(["template"], "custom"),
        "expression text": _set(["generator", "expression"],
                                lambda v: v.replace("*", "*1.5*", 1)),
        "expression garbage": _set(["generator", "expression"], "__import__('os').getcwd()"),
        "monomials permuted": _set(["generator", "monomials"], lambda v: v[1:] + v[:1]),
        "monomials permuted, consistent": _set(["generator", "monomials"],
                                               lambda v: v[1:] + v[:1], True),
        "exponent negative": _set(["generator", "monomials", 0, 0], -1),
        "exponent 1.5": _set(["generator", "monomials", 0, 0], 1.5),
        "coefficient string": _set(["generator", "coefficients", 0], lambda v: str(v)),
        "coefficient true": _set(["generator", "coefficients", 0], True),
        "coefficient null": _set(["generator", "coefficients", 0], None),
        "coefficient 1e308": _set(["generator", "coefficients", 0], 1e308),
        "coefficient 1e308, consistent": _set(["generator", "coefficients", 0], 1e308, True),
        "coefficients dropped": _set(["generator", "coefficients"], lambda v: v[:-1]),
        "status bogus": _set(["status"], "certified"),
        "seed string": _set(["seed"], "0"),
        "sha256 edited": _set(["model_sha256"], "0" * 64),
    }
    c = data["generator"]["coefficients"]
    scale = max(abs(v) for v in c)
    for k in [k for k in range(m) if c[k] == 0][:3]:     # sparse W: a new term
        for sign in (1, -1):
            out[f"c{k} (zero) set to {sign * 0.1:+g} max|c|"] = _set(
                ["generator", "coefficients", k], sign * 0.1 * scale, True)
    for k in [k for k in range(m) if c[k] != 0]:
        out[f"c{k} sign flipped"] = _set(["generator", "coefficients", k], lambda v: -v, True)
        out[f"c{k} x3"] = _set(["generator", "coefficients", k], lambda v: 3 * v, True)
        out[f"c{k} x0.3"] = _set(["generator", "coefficients", k], lambda v: 0.3 * v, True)
        out[f"c{k} +1e-12 rel"] = _set(["generator", "coefficients", k],
                                       lambda v: v * (1 + 1e-12), True)
        out[f"c{k} stale expression"] = _set(["generator", "coefficients", k],
                                             lambda v: v * 1.01)
    return out


def run_recheck(spec, path: Path) -> tuple[str, str]:
    try:
        report = symbarrier.recheck(spec, path, **BUDGET)
    except CertificateError as err:
        assert str(path) in str(err), err          # names the certificate file
        return "error", str(err)
    return ("accepted" if report.ok else "rejected"), report.text()


@pytest.mark.parametrize("key", sorted(RUNS))
def test_tampered_certificates_are_rejected(certs, key, capsys):
    spec, loop, data, d = certs[key]
    assert sampled_problem(spec, loop, data) is None      # the check accepts the original
    X = np.random.default_rng(1).uniform(spec.domain.lo, spec.domain.hi, (30_000, 2))
    assert len(lie_points(spec, data, X)) > 3000         # ... and is not vacuous
    original = d / f"{key}_original.json"
    original.write_text(json.dumps(data))
    assert run_recheck(spec, original)[0] == "accepted"
    counts = {"mutations": 0, "invalid": 0, "rejected": 0, "valid_accepted": 0,
              "valid_rejected": 0}
    missed = []
    for name, mutate in mutations(data).items():
        bad = mutate(copy.deepcopy(data))
        path = d / f"{key}_mut.json"
        path.write_text(json.dumps(bad))
        problem = sampled_problem(spec, loop, bad)
        outcome, text = run_recheck(spec, path)
        counts["mutations"] += 1
        if problem is not None:
            counts["invalid"] += 1
            counts["rejected"] += outcome != "accepted"
            if outcome == "accepted":
                missed.append((name, problem, text))
        else:
            counts["valid_" + ("accepted" if outcome == "accepted" else "rejected")] += 1
    with capsys.disabled():
        print(f"\n{key}: {counts}")
    assert not missed, missed
    assert counts["mutations"] >= 30 and counts["invalid"] >= 20
    assert counts["rejected"] == counts["invalid"]


def test_certificate_errors_name_the_certificate_file(certs, tmp_path):
    spec, _, data, _ = certs["tanh_level"]
    for key, value, words in [("level", "1.0", "expected a number"),
                              ("gamma", -1, "must be > 0"),
                              ("lie_region", "bogus", "allowed: domain, level_set")]:
        bad = dict(data, **{key: value})
        path = tmp_path / f"bad_{key}.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(CertificateError, match=words) as info:
            symbarrier.recheck(spec, path)
        assert info.value.file == str(path) and info.value.key == key
        assert spec.path not in str(info.value)
    from symbarrier.cli import main
    assert main(["recheck", str(MODELS / "dubins/dubins_tanh_expr.yaml"),
                 str(tmp_path / "bad_gamma.json")]) == 2


def test_certificate_of_another_model_is_a_wrong_pairing(certs, tmp_path, capsys):
    """Issue 17: another model's certificate is exit 2; so is the same model file edited since
    (its own message; it was exit 1, which now means "a real counterexample")."""
    from symbarrier.cli import main
    _, _, data, _ = certs["tanh_level"]
    path = tmp_path / "tanh.json"
    path.write_text(json.dumps(data))
    assert main(["recheck", str(MODELS / "dubins/dubins_tansig_10.yaml"), str(path)]) == 2
    assert "belongs to the model" in capsys.readouterr().err
    assert main(["recheck", str(MODELS / "examples/polynomial_balls.yaml"), str(path)]) == 2
    assert "belongs to the model" in capsys.readouterr().err
    edited = tmp_path / "dubins_tanh_expr.yaml"
    edited.write_text((MODELS / "dubins/dubins_tanh_expr.yaml").read_text()
                      .replace("seed_traces: 100", "seed_traces: 101"))
    assert main(["recheck", str(edited), str(path)]) == 2
    err = capsys.readouterr().err
    assert "model file or its network file changed" in err and "belongs to" not in err


def test_huge_coefficient_ends_within_the_time_limit(certs, tmp_path):
    """A coefficient of 1e308 (expression rewritten to match) once made recheck run > 300 s."""
    spec, _, data, _ = certs["balls"]
    for k in (0, 5):
        bad = rewrite(_set(["generator", "coefficients", k], 1e308)(copy.deepcopy(data)))
        path = tmp_path / f"huge{k}.json"
        path.write_text(json.dumps(bad))
        t0 = time.perf_counter()
        try:
            report = symbarrier.recheck(spec, path, seconds=3.0)
            assert not report.ok and "not finite in double precision" in report.message
        except CertificateError as err:      # the expression text overflows differently
            assert "not finite in double precision" in str(err)
        assert time.perf_counter() - t0 < 10.0
    # a time limit that runs out is reported as undecided, not as a counterexample
    _, _, good, _ = certs["tanh_domain"]
    path = tmp_path / "good.json"
    path.write_text(json.dumps(good))
    t0 = time.perf_counter()
    report = symbarrier.recheck(spec.path.replace("examples/polynomial_balls",
                                                  "dubins/dubins_tanh_expr"), path,
                                seconds=1e-3)
    assert not report.ok and "time limit" in report.text()
    assert time.perf_counter() - t0 < 5.0


def test_export_smt2_checks_the_certificate(certs, tmp_path, capsys):
    from symbarrier.cli import main
    _, _, data, _ = certs["tanh_level"]
    model = str(MODELS / "dubins/dubins_tanh_expr.yaml")
    for name, bad in [("gamma", dict(data, gamma=-1)),
                      ("expression", dict(data, generator=dict(data["generator"],
                                                               expression="x1 + d_err")))]:
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(bad))
        assert main(["export-smt2", model, str(path), "--out", str(tmp_path / name)]) == 2
        assert str(path) in capsys.readouterr().err
    good = tmp_path / "good.json"
    good.write_text(json.dumps(data))
    assert main(["export-smt2", str(MODELS / "dubins/dubins_tansig_10.yaml"), str(good),
                 "--out", str(tmp_path / "other")]) == 2
    assert "belongs to the model" in capsys.readouterr().err
    assert main(["export-smt2", model, str(good), "--out", str(tmp_path / "ok")]) == 0
