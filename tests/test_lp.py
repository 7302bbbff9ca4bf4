"""The LP module (symbarrier.synth.lp): statuses from HiGHS, regression solutions, failures.

The regression values were recorded on main at c9985ea (before the LP module got one result
type, one HiGHS setup and one active-set loop) by the same problems as below; the LP
solutions must not move (Table 1 depends on them).
"""

from __future__ import annotations

import functools

import highspy
import numpy as np
import pytest

import symbarrier
from symbarrier.synth import domain_loop, level_loop
from symbarrier.synth.dsos import dsos_block, gram_matrix
from symbarrier.synth.lp import (
    LPStatus,
    active_set,
    dense_rows,
    highs_solve,
    lp_status,
    solve_level_lp,
    solve_lp,
)
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.template.basis import build_template

from .conftest import MODELS

BALLS, VDP = "examples/polynomial_balls.yaml", "examples/vanderpol_roa.yaml"
DUBINS = "dubins/dubins_tanh_expr.yaml"


@functools.cache
def _setup(model: str):
    spec = symbarrier.load_model(MODELS / model)
    loop = build_closed_loop(spec)
    return spec, loop, build_template(spec, loop)


def _domain_points(model: str, n: int):
    """``n`` uniform points of the domain (seed 0), the scale, and the loop's decrease
    weights (``s_k`` outside ``X0 ∪ U``, 0 inside)."""
    spec, loop, template = _setup(model)
    D = spec.domain
    P = np.random.default_rng(0).uniform(D.lo, D.hi, size=(n, D.lo.size))
    scale = np.maximum(np.abs(D.lo), np.abs(D.hi))
    s = np.sum((P / scale) ** 2, axis=1)
    outside = ~spec.initial.contains(P) & ~spec.unsafe.contains(P)
    return template, P, scale, np.where(outside, s, 0.0), loop.network_factor()


def _domain_lp(model: str, n: int, epsilon: float = 1e-3, **kw):
    template, P, scale, w, factor = _domain_points(model, n)
    return solve_lp(template, P, scale, epsilon, w, factor=factor, **kw)


def _level_lp(model: str, n_in: int, n_out: int, n_pool: int, dsos: bool = False, **kw):
    """Inner points in the disc of radius 0.8, outer points beyond radius 2.5, pool points
    in between (seed 1), weights 1, margins ``|f / r|``."""
    spec, loop, template = _setup(model)
    D = spec.domain
    X = np.random.default_rng(1).uniform(D.lo, D.hi,
                                         size=(20 * (n_in + n_out + n_pool), D.lo.size))
    rad = np.linalg.norm(X, axis=1)
    inner, outer = X[rad < 0.8][:n_in], X[rad > 2.5][:n_out]
    pool = X[(rad > 1.0) & (rad < 2.3)][:n_pool]
    r = np.maximum(np.abs(D.lo), np.abs(D.hi))
    margins = np.linalg.norm(loop(pool) / r, axis=1)
    extra = dsos_block(template, D.lo, D.hi) if dsos else None
    return solve_level_lp(template, inner, outer, pool, np.ones(len(pool)), margins,
                          extra=extra, **kw)


# -- HiGHS model status -> LPStatus ---------------------------------------------------------
def test_every_highs_model_status_maps_and_only_proofs_are_optimal_or_infeasible():
    members = highspy.HighsModelStatus.__members__
    mapped = {name: lp_status(s) for name, s in members.items()}
    assert all(isinstance(v, LPStatus) for v in mapped.values())
    assert [k for k, v in mapped.items() if v is LPStatus.OPTIMAL] == ["kOptimal"]
    assert [k for k, v in mapped.items() if v is LPStatus.INFEASIBLE] == ["kInfeasible"]
    expect = {"kUnbounded": LPStatus.UNBOUNDED, "kTimeLimit": LPStatus.TIME_LIMIT,
              "kIterationLimit": LPStatus.ITERATION_LIMIT, "kSolveError": LPStatus.SOLVER_ERROR,
              "kUnboundedOrInfeasible": LPStatus.INFEASIBLE_OR_UNBOUNDED,
              "kModelEmpty": LPStatus.UNKNOWN}
    assert {k: mapped[k] for k in expect} == expect


# -- regression: the same solutions as before the refactoring -------------------------------
DOMAIN_CASES = {   # (model, points): (margin, coefficients, cuts)
    (BALLS, 400): (41.371456688732124, [
        1.0, 0.5193203625251239, 1.0, -1.0, 0.31891666938888985, 0.6589867022716618, -1.0,
        1.0, -1.0, 1.0, 0.4616421601949843, 1.0], 0),
    (BALLS, 3000): (30.05006670564585, [   # > 1200 rows: the active set
        1.0, 0.3883897028125264, 1.0, -0.3223846421516324, -0.23847419537103628,
        -0.08565803188156644, -0.32896213704744254, 1.0, -0.7484685263368207, 1.0,
        -0.1732549944052282, 1.0], 0),
    (DUBINS, 2000): (1.1102835397883257, [0.2664021259834935, 0.508139210286801, 1.0], 0),
    (DUBINS, 6): (1.8151626623549382, [   # P indefinite: cutting planes (up to max_cuts)
        0.0006798924339854645, 0.06971202935081773, 1.0], 20),
}
LEVEL_CASES = {   # (model, inner, outer, pool, dsos): (margin, penalty, coefficients)
    (VDP, 150, 200, 300, False): (-2.0598276850176607, 30.691276482536896, [
        0.22275640302609562, -0.23026348971474234, 0.18149349458379777, 0.0009496308148973858,
        -0.0027757223939047226, 0.0035628408827411, 0.008428360752936315,
        0.003937895272711927, 0.05754793588464261, -0.01396674864601645, 0.0,
        0.00693029913813876]),
    (VDP, 900, 900, 300, False): (-2.285865846159213, 34.493868051468056, [  # active set
        0.3315822279507399, -0.14810962876084055, 0.2761848037663039, -0.002543305212639227,
        -0.0016437147883437535, -0.0011775375948919128, 0.00033427560164302623,
        -0.011768061394643368, 0.03761589992248096, -0.03410184949494516,
        -0.013876501382184356, -0.002373820107410801]),
    (BALLS, 150, 200, 300, True): (0.8013701473307191, 0.0, [   # DSOS rows
        0.17572254322168165, 0.0, 0.175095558331659, 0.0, 0.0, 0.0, 0.0,
        1.8518518518518518e-05, 0.0, 0.0, 0.0, 1.8518518518518518e-05]),
}


@pytest.mark.parametrize("case", list(DOMAIN_CASES), ids=lambda c: f"{c[0]}-{c[1]}")
def test_domain_lp_solutions_are_unchanged(case):
    margin, coefficients, cuts = DOMAIN_CASES[case]
    res = _domain_lp(*case)
    assert res.ok and res.status is LPStatus.OPTIMAL and res.highs_status == "Optimal"
    np.testing.assert_allclose(res.coefficients, coefficients, rtol=1e-7, atol=1e-8)
    assert res.margin == pytest.approx(margin, rel=1e-7)
    assert res.cuts == cuts and res.rounds >= cuts + 1 and res.iterations > 0


@pytest.mark.parametrize("case", list(LEVEL_CASES), ids=lambda c: f"{c[0]}-{c[1]}-{c[4]}")
def test_level_lp_solutions_are_unchanged(case):
    margin, penalty, coefficients = LEVEL_CASES[case]
    res = _level_lp(*case)
    assert res.ok and res.status is LPStatus.OPTIMAL
    np.testing.assert_allclose(res.coefficients, coefficients, rtol=1e-7, atol=1e-8)
    assert res.margin == pytest.approx(margin, rel=1e-7)
    assert res.penalty == pytest.approx(penalty, rel=1e-7, abs=1e-9)
    assert res.slack.shape == (case[3],) and np.all(res.slack >= 0)


def test_dsos_gram_matrix_reproduces_w():
    spec, _, template = _setup(BALLS)
    D = spec.domain
    res = _level_lp(BALLS, 150, 200, 300, dsos=True)
    Q, z = gram_matrix(template, res.coefficients, D.lo, D.hi)
    X = np.random.default_rng(2).uniform(D.lo, D.hi, size=(50, 2))
    r = np.maximum(np.abs(D.lo), np.abs(D.hi))
    Z = np.stack([np.prod((X / r) ** np.array(b), axis=1) for b in z], axis=1)
    W = template.rows(X)[0] @ res.coefficients
    np.testing.assert_allclose(np.einsum("ki,ij,kj->k", Z, Q, Z), W, rtol=1e-6, atol=1e-9)
    off = np.sum(np.abs(Q), axis=1) - np.abs(np.diag(Q))
    assert np.all(np.diag(Q) - off >= -1e-9)          # diagonally dominant


def test_active_set_reaches_the_full_optimum():
    """The subset optimum equals the optimum with every row at once (the optimal margin is
    unique even where the coefficients are not)."""
    from symbarrier.synth.lp import _decrease_lp
    template, P, scale, w, factor = _domain_points(BALLS, 3000)
    phi, lie = template.rows(P, factor)
    s = np.sum((P / scale) ** 2, axis=1)
    A = np.vstack([np.c_[lie[w > 0], w[w > 0]], np.c_[-phi, np.zeros(len(P))]])
    b = np.r_[np.zeros(int(np.sum(w > 0))), -1e-3 * s]
    solve = _decrease_lp(A, b, template.size, np.inf, None)
    sub, mask, rounds, _ = active_set(solve, A, b)
    full, all_rows, one, _ = active_set(solve, A, b, start=len(b))
    assert rounds >= 2 and mask.sum() < len(b) and one == 1 and all_rows.all()
    assert sub.x[-1] == pytest.approx(full.x[-1], rel=1e-9)
    assert np.all(A @ sub.x - b <= 1e-9 * (1 + np.abs(b)))


# -- failures are named by HiGHS's status ---------------------------------------------------
def test_margin_below_epsilon_is_infeasible():
    res = _domain_lp(VDP, 500)      # a limit cycle in the domain: no W decreases everywhere
    assert res.status is LPStatus.INFEASIBLE and not res.ok and res.coefficients is None
    assert res.highs_status == "Optimal" and res.margin == pytest.approx(-0.0027817627204480225)
    assert "best decrease margin" in res.message


def test_highs_infeasible_is_infeasible():
    res = _domain_lp(BALLS, 400, epsilon=1e6)      # phi . c >= 1e6 s with |c_i| <= 1
    assert res.status is LPStatus.INFEASIBLE and res.highs_status == "Infeasible"
    assert "infeasible" in res.message
    spec, _, template = _setup(VDP)
    X = np.random.default_rng(1).uniform(spec.domain.lo, spec.domain.hi, size=(50, 2))
    res = solve_level_lp(template, X, X, X, np.ones(50), np.ones(50))   # inner = outer
    assert res.status is LPStatus.INFEASIBLE and res.highs_status == "Infeasible"


@pytest.mark.parametrize("solve", [lambda: _domain_lp(BALLS, 400, time_limit=0.0),
                                   lambda: _level_lp(VDP, 150, 200, 300, time_limit=0.0)],
                         ids=["domain", "level"])
def test_time_limit_is_not_infeasible(solve):
    res = solve()
    assert res.status is LPStatus.TIME_LIMIT and not res.ok and res.coefficients is None
    assert "Time limit reached" in res.message and "infeasible" not in res.message


def test_iteration_limit_is_not_infeasible():
    A = np.array([[1.0, 1.0], [1.0, -1.0]])
    args = (np.array([-1.0, -2.0]), np.zeros(2), np.full(2, 10.0), dense_rows(A),
            np.full(2, -np.inf), np.array([4.0, 1.0]))
    assert highs_solve(*args).ok                                  # min -x - 2y: (0, 4)
    sol = highs_solve(*args, options={"presolve": "off", "simplex_iteration_limit": 0})
    assert sol.status is LPStatus.ITERATION_LIMIT and sol.text == "Iteration limit reached"
    assert len(sol.x) == 0


def test_no_decrease_rows_is_unbounded():
    template, P, scale, w, factor = _domain_points(BALLS, 400)
    res = solve_lp(template, P, scale, 1e-3, np.zeros(len(P)), factor=factor)
    assert res.status is LPStatus.UNBOUNDED and res.highs_status == "Unbounded"
    assert "infeasible" not in res.message


def test_domain_loop_reports_a_solver_stop_as_lp_failed(monkeypatch):
    monkeypatch.setattr(domain_loop, "solve_lp", functools.partial(solve_lp, time_limit=0.0))
    cert = symbarrier.verify(MODELS / BALLS, seed=0, lie_region="domain")
    assert (cert.status, cert.reason) == ("unknown", "lp_failed")
    assert "Time limit reached" in cert.message


def test_level_loop_reports_a_solver_stop_as_lp_failed(monkeypatch):
    calls = []

    def limited(*args, **kw):
        calls.append(kw["delta"])
        return solve_level_lp(*args, **kw, time_limit=0.0)

    monkeypatch.setattr(level_loop, "solve_level_lp", limited)
    cert = symbarrier.verify(MODELS / VDP, seed=0)
    assert (cert.status, cert.reason) == ("unknown", "lp_failed")
    assert "Time limit reached" in cert.message
    assert calls == [level_loop.DELTA]         # no delta halving: that is for infeasibility
