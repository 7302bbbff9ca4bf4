"""The synthesis package's shared vocabulary (issue 13 item 2): reasons are :class:`Reason`
members end to end, the certificate reader accepts exactly those, and the samplers return
points of the sets they are named after."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.errors import CertificateError
from symbarrier.model.loader import load_model
from symbarrier.synth import samplers
from symbarrier.synth.cegis import Synthesizer
from symbarrier.verdicts import REASONS, Reason
from symbarrier.verifiers.branch_and_prune import BranchAndPrune

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
SYNTH = ROOT / "symbarrier" / "synth"


def _string_constants(path: Path) -> list[tuple[int, str]]:
    """``(line, text)`` of every string literal of a module, docstrings left out."""
    tree = ast.parse(path.read_text())
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef)
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_reason_values_are_distinct_snake_case_words():
    assert len(set(REASONS)) == len(Reason) == len(REASONS) >= 10
    for r in Reason:
        assert r.value.replace("_", "").isalpha() and r.value == r.value.lower(), r
        assert Reason(r.value) is r


@pytest.mark.parametrize("module", sorted(p.name for p in SYNTH.glob("*.py")))
def test_no_bare_reason_strings_in_synth(module):
    """A reason is written as ``Reason.X``, never as its text, and never recovered from a
    message (the old ``"unsafe" in msg``)."""
    found = [(line, text) for line, text in _string_constants(SYNTH / module)
             if text in REASONS or text == "unsafe"]
    assert not found, found


@pytest.fixture(scope="module")
def overlap_cert(tmp_path_factory) -> tuple[Certificate, dict, Path]:
    path = tmp_path_factory.mktemp("reason") / "overlap.json"
    cert = symbarrier.verify(DATA / "overlap.yaml", certificate=path)
    return cert, json.loads(path.read_text()), path


def test_reason_is_written_as_its_plain_value(overlap_cert):
    cert, data, path = overlap_cert
    # issue 17: a confirmed point of X0 ∩ U is a falsified verdict (was status "unknown")
    assert (cert.status, cert.reason) == ("unsafe", "initial_set_meets_unsafe")
    assert type(cert.reason) is str and data["reason"] == "initial_set_meets_unsafe"
    assert Certificate.load(path).reason == "initial_set_meets_unsafe"


@pytest.mark.parametrize("reason", [*REASONS, None])
def test_every_reason_loads(overlap_cert, reason):
    _, data, _ = overlap_cert
    unknown = {k: v for k, v in data.items() if k != "witness"}     # an unknown certificate
    assert Certificate.from_dict(dict(unknown, status="unknown", reason=reason)).reason == reason


@pytest.mark.parametrize("bad, hint", [("lp_infeasable", "did you mean 'lp_infeasible'"),
                                       ("gave_up", "allowed: initial_set_meets_unsafe"),
                                       ("LP_FAILED", "allowed:"), (7, "allowed:"),
                                       ("", "allowed:")])
def test_unknown_reason_is_a_certificate_error(overlap_cert, tmp_path, bad, hint):
    _, data, _ = overlap_cert
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(dict(data, reason=bad)))
    with pytest.raises(CertificateError, match="unknown value") as info:
        Certificate.load(path)
    assert info.value.key == "reason" and info.value.file == str(path)
    assert hint in str(info.value)


def test_outcome_reason_is_the_enum():
    spec = load_model(DATA / "overlap.yaml")
    out = Synthesizer(spec, BranchAndPrune(), 0).run()
    assert out.reason is Reason.INITIAL_SET_MEETS_UNSAFE and out.status == "unsafe"
    assert out.witness is not None and out.witness.time == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        out.reason = None


# -- samplers -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def vdp():
    return load_model(ROOT / "models/examples/vanderpol_roa.yaml")


def test_seed_states_avoid_both_sets(vdp):
    X = samplers.seed_states(vdp, 500, np.random.default_rng(3))
    assert X.shape == (500, 2) and np.all(vdp.domain.contains(X))
    assert not np.any(vdp.initial.contains(X) | vdp.unsafe.contains(X))


def test_initial_samples_lie_in_x0(vdp):
    X = samplers.initial_samples(vdp, 300, np.random.default_rng(4))
    assert len(X) >= 300 and np.all(vdp.initial.contains(X))


def test_outer_samples_are_on_faces_or_in_u(vdp):
    D = vdp.domain
    X = samplers.outer_samples(vdp, 400, np.random.default_rng(5))
    on_face = np.any(np.isclose(X, D.lo) | np.isclose(X, D.hi), axis=1)
    assert np.all(on_face | vdp.unsafe.contains(X)) and on_face.sum() >= 8 * len(D.faces())
    assert np.all(D.contains(X))


def test_samplers_are_reproducible(vdp):
    for f in (samplers.seed_states, samplers.initial_samples, samplers.outer_samples):
        a, b = (f(vdp, 200, np.random.default_rng(9)) for _ in range(2))
        assert np.array_equal(a, b), f.__name__
