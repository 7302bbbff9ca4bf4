"""The built-in verifier on the corpus, soundness properties, and the rigorous re-check."""

from __future__ import annotations

import numpy as np
import pytest

from symbarrier.model.spec import VerifierBudget
from symbarrier.verifiers.branch_and_prune import BranchAndPrune
from symbarrier.verifiers.recheck import recheck_query

from .verifier_corpus import CORPUS, violations


@pytest.mark.parametrize("presample", [0, 2048], ids=["search-only", "presample"])
@pytest.mark.parametrize("name,build,expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_corpus(name, build, expected, presample):
    q = build()
    r = BranchAndPrune(presample=presample).check(q, VerifierBudget(seconds=60))
    assert r.verdict.value == expected, r.message
    if expected == "proved":
        assert len(violations(q)) == 0          # dense sampling agrees
    else:
        g = np.asarray(q.goal()(r.counterexamples.T)).ravel()
        assert np.all(~(g < 0))                 # every counterexample really violates
        np.testing.assert_array_equal(g, r.values)


@pytest.mark.parametrize("name,build,expected", CORPUS, ids=[c[0] for c in CORPUS])
def test_rigorous_recheck_agrees(name, build, expected):
    r = recheck_query(build(), max_boxes=20000)
    assert r.ok == (expected == "proved")


def test_delta_sat_is_not_a_counterexample():
    import casadi as ca

    from symbarrier.conditions.query import Query
    x = ca.SX.sym("x", 1)
    # goal = -(x - a)^2 with a irrational-ish: violated only at the single point x = a,
    # which no box centre hits: the search must end in delta-sat, never "proved"
    a = 0.1234567890123
    q = Query("point", x, -(x[0] - a) ** 2, ((np.array([0.0]), np.array([1.0])),))
    r = BranchAndPrune(presample=0).check(q, VerifierBudget(delta=1e-6))
    assert r.verdict.value in ("delta-sat", "counterexample")
    if r.verdict.value == "delta-sat":
        lo, hi = r.box
        assert lo[0] <= a <= hi[0] and hi[0] - lo[0] <= 1e-6


def test_budgets_give_unknown_and_timeout():
    q = CORPUS[2][1]()
    assert BranchAndPrune(presample=0).check(q, VerifierBudget(max_boxes=10)).verdict.value \
        == "unknown"
    assert BranchAndPrune(presample=0).check(q, VerifierBudget(seconds=0.0)).verdict.value \
        == "timeout"


def test_cover_is_saved_and_bounds_hold():
    q = CORPUS[0][1]()
    r = BranchAndPrune(save_cover=True).check(q)
    assert r.proved and r.cover is not None
    lo, hi, bound = r.cover["lo"], r.cover["hi"], r.cover["bound"]
    assert np.all(bound < 0)
    rng = np.random.default_rng(0)
    P = lo + (hi - lo) * rng.uniform(size=lo.shape)
    g = np.asarray(q.goal()(P.T)).ravel()
    assert np.all(g <= bound)
