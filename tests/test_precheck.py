"""``X0 ⊂ domain`` and ``X0 ∩ U = ∅`` are proved (issue 11 item 3), for every set kind.

A point of ``X0`` outside the domain, or an unbounded ``X0``, is a model error (exit 2); a
point of ``X0 ∩ U`` ends not certified (``initial_set_meets_unsafe``) with the point named;
an undecided search (touching sets) ends not certified, never safe.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier
from symbarrier.cli import main
from symbarrier.errors import ModelFileError
from symbarrier.system.relations import (
    PROVED,
    UNDECIDED,
    VIOLATED,
    enclosure,
    inside_domain,
    meets_unsafe,
    prove_empty,
)
from symbarrier.system.sets import Ball, Box

MODEL = """symbarrier: 1
name: {name}
states: [x1, x2]
dynamics: {{x1: -x1, x2: -x2}}
sets:
  initial: {initial}
  unsafe:  {unsafe}
  domain:  {{box: {{x1: [-2, 2], x2: [-2, 2]}}}}
synthesis: {{seed_traces: 20, max_iterations: 3}}
"""
BALL = "{ball: {center: [0, 0], radius: 0.5}}"
FAR = "{ball: {center: [1.5, 1.5], radius: 0.2}}"


@pytest.fixture
def model(tmp_path):
    def make(initial, unsafe=FAR, name="m"):
        path = tmp_path / f"{name}.yaml"
        path.write_text(MODEL.format(name=name, initial=initial, unsafe=unsafe))
        return path
    return make


def facts(path):
    spec = symbarrier.load_model(path)
    return (inside_domain(spec.initial, spec.domain),
            meets_unsafe(spec.initial, spec.unsafe, spec.domain), spec)


def test_issue_reproducer_x0_outside_is_refused(model, capsys):
    """Issue 11: X0 = ball ∪ {x1 in [5, 6]} (x2 free), U around (5.5, 0): was certified."""
    path = model("{union: [{ball: {center: [0, 0], radius: 0.5}}, {box: {x1: [5, 6]}}]}",
                 "{ball: {center: [5.5, 0], radius: 0.2}}", "x0_outside")
    with pytest.raises(ModelFileError, match="not bounded") as info:
        symbarrier.verify(path, seed=0)
    assert info.value.key == "sets.initial" and info.value.file == str(path)
    assert main(["verify", str(path)]) == 2
    assert main(["check-model", str(path)]) == 2
    assert "OK" not in capsys.readouterr().out.split("\n")[-2:]


def test_bounded_x0_poking_out_names_a_real_point(model, capsys):
    path = model("{union: [{ball: {center: [0, 0], radius: 0.5}}, "
                 "{box: {x1: [1.5, 2.5], x2: [-0.1, 0.1]}}]}")
    inside, _, spec = facts(path)
    assert inside.status == VIOLATED
    assert spec.initial.contains(inside.point[None])[0]
    assert not spec.domain.contains(inside.point[None])[0]
    with pytest.raises(ModelFileError, match="lies outside the domain"):
        symbarrier.verify(path)
    assert main(["check-model", str(path)]) == 2
    out = capsys.readouterr()
    assert "X0 inside domain: VIOLATED" in out.out and "OK" not in out.out
    assert "lies outside the domain" in out.err


@pytest.mark.parametrize("initial,status", [
    ("{box: {x1: [-1, 1], x2: [-1, 1]}}", PROVED),
    ("{box: {x1: [-2, 2], x2: [-2, 2]}}", PROVED),             # equal to the domain: exact
    ("{box: {x1: [-1, 2.01], x2: [-1, 1]}}", VIOLATED),
    ("{box: {x1: [-1, 1]}}", VIOLATED),                          # x2 unbounded
    (BALL, PROVED),
    ("{ball: {center: [1.9, 0], radius: 0.2}}", VIOLATED),
    ("{ball: {center: [0, 0], radius: 2}}", PROVED),             # tangent, inside: exact
    ("{outside_box: {x1: [-1, 1], x2: [-1, 1]}}", VIOLATED),     # never bounded
    ("{inequalities: ['x1^2 + x2^2 <= 1']}", VIOLATED),          # no bound rows: unknown
    ("{inequalities: ['x1^2 + x2^2 <= 1', 'x1 <= 3', 'x1 >= -3', 'x2 < 3', '-3 <= x2']}",
     PROVED),                                                    # rows + the disc: inside
    ("{inequalities: ['x1 + x2 <= 3.5', 'x1 <= 3', 'x1 >= 0', 'x2 <= 3', 'x2 >= 0']}",
     VIOLATED),
    ("{union: [{box: {x1: [-1, 1], x2: [-1, 1]}}, {ball: {center: [1, 1], radius: 0.5}}]}",
     PROVED),
    ("{union: [{box: {x1: [-1, 1], x2: [-1, 1]}}, {ball: {center: [1.8, 1], radius: 0.5}}]}",
     VIOLATED),
])
def test_inside_domain_for_every_set_kind(model, initial, status):
    inside, _, spec = facts(model(initial))
    assert inside.status == status, inside.message
    if inside.point is not None:
        assert spec.initial.contains(inside.point[None])[0]
        assert not spec.domain.contains(inside.point[None])[0]


@pytest.mark.parametrize("unsafe,status", [
    ("{box: {x1: [0.3, 1], x2: [0.3, 1]}}", VIOLATED),
    ("{box: {x1: [0.36, 1], x2: [0.36, 1]}}", PROVED),          # corner just off the disc
    ("{outside_box: {x1: [-0.45, 0.45], x2: [-3, 3]}}", VIOLATED),
    ("{outside_box: {x1: [-0.55, 0.55], x2: [-0.55, 0.55]}}", PROVED),
    ("{ball: {center: [0.9, 0], radius: 0.41}}", VIOLATED),
    ("{ball: {center: [0.9, 0], radius: 0.39}}", PROVED),
    ("{ball: {center: [1, 0], radius: 0.5}}", UNDECIDED),        # tangent balls
    ("{inequalities: ['x1 >= 0.4999']}", VIOLATED),              # a cap sampling misses
    ("{inequalities: ['x1 + x2 >= 0.8']}", PROVED),
    ("{union: [{ball: {center: [1.5, 1.5], radius: 0.2}}, {inequalities: ['x2 <= -0.49']}]}",
     VIOLATED),
])
def test_x0_meets_unsafe_for_every_set_kind(model, unsafe, status):
    _, meet, spec = facts(model(BALL, unsafe))
    assert meet.status == status, meet.message
    if meet.point is not None:
        p = meet.point[None]
        assert spec.initial.contains(p)[0] and spec.unsafe.contains(p)[0]


def test_thin_overlap_missed_by_sampling_is_not_certified(model):
    path = model(BALL, "{inequalities: ['x1 >= 0.4999']}")
    spec = symbarrier.load_model(path)
    X = spec.initial.sample(np.random.default_rng(0), 20000, spec.domain)
    assert not spec.unsafe.contains(X).any()      # the old sampled precheck saw nothing
    for region in ("level_set", "domain"):
        cert = symbarrier.verify(path, seed=0, lie_region=region)
        assert not cert.safe and cert.reason == "initial_set_meets_unsafe"
        assert "is in the unsafe set" in cert.message


def test_touching_sets_end_undecided_never_safe(model, capsys):
    path = model(BALL, "{ball: {center: [1, 0], radius: 0.5}}")
    cert = symbarrier.verify(path, seed=0)
    assert not cert.safe and cert.reason == "initial_set_undecided"
    assert main(["check-model", str(path)]) == 1
    out = capsys.readouterr().out
    assert "X0 ∩ U: UNDECIDED" in out and "NOT OK" in out


def test_check_model_reports_both_facts(model, capsys):
    assert main(["check-model", str(model(BALL))]) == 0
    out = capsys.readouterr().out
    assert "X0 inside domain: proved" in out and "X0 ∩ U: empty (proved)" in out
    assert out.rstrip().endswith("OK")
    assert main(["check-model", str(model(BALL, "{ball: {center: [0.5, 0], radius: 0.2}}",
                                          "overlap"))]) == 2
    captured = capsys.readouterr()
    assert "X0 ∩ U: VIOLATED" in captured.out and "is in the unsafe set" in captured.err


def test_initial_condition_is_posed_on_all_of_x0():
    """(a) is searched over a sure enclosure of X0, never clipped to the domain."""
    import casadi as ca

    from symbarrier.conditions.barrier import initial_query
    x = ca.SX.sym("x", 2)
    D = Box(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    X0 = Box(np.array([1.0, -1.0]), np.array([3.0, 1.0]))
    (lo, hi), = initial_query(x, x[0], 0.0, D, X0).search
    assert hi[0] == 3.0 and lo[0] == 1.0
    ball = Ball(np.array([0.1, 0.0]), 0.3)
    (lo, hi), = initial_query(x, x[0], 0.0, D, ball).search
    assert lo[0] <= 0.1 - 0.3 and hi[0] >= 0.1 + 0.3 and lo[1] == -0.3


@settings(max_examples=150, derandomize=True, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4), st.floats(0.01, 1),
       st.lists(st.floats(0.01, 1), min_size=2, max_size=2))
def test_prove_empty_agrees_with_sampling(centre, radius, half):
    """Ball ∩ box: ``proved`` means no sampled point is in both; ``violated`` names one."""
    A = Ball(np.array(centre[:2]), radius)
    c, h = np.array(centre[2:]), np.array(half)
    B = Box(c - h, c + h)
    r = prove_empty([A, B], [enclosure(A, 2)], max_boxes=20_000)
    X = np.random.default_rng(0).uniform(A.center - radius, A.center + radius, (4000, 2))
    both = A.contains(X) & B.contains(X)
    if r.status == PROVED:
        assert not both.any()
    elif r.status == VIOLATED:
        assert A.contains(r.point[None])[0] and B.contains(r.point[None])[0]
    gap = np.linalg.norm(np.maximum(np.abs(A.center - c) - h, 0)) - radius
    if abs(gap) > 1e-6:                   # clearly apart or clearly overlapping: decided
        assert r.status == (PROVED if gap > 0 else VIOLATED)
