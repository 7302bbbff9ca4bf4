"""The separation SDP of the Lyapunov candidate (symbarrier.synth.sdp): what it returns is
checked independently of the module's own checks (numpy eigvalsh, W on the samples, on
sampled ball surfaces and the exact hyperplane minima), and a failure gives ``None``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.model.loader import load_model
from symbarrier.synth import sdp
from symbarrier.synth.sdp import Constraints, from_spec, lyapunov_sdp, svec

from .conftest import MODELS

SETTINGS = settings(derandomize=True, max_examples=12, deadline=None)


def _w(X, P, x_star):
    Z = X - x_star
    return np.einsum("ni,ij,nj->n", Z, P, Z)


def _sphere(rng, c, rho, count):
    v = rng.normal(size=(count, len(c)))
    return np.asarray(c, float) + rho * v / np.linalg.norm(v, axis=1, keepdims=True)


def _hurwitz(rng, n):
    """A random Hurwitz matrix: a random matrix shifted left of the imaginary axis."""
    M = rng.normal(size=(n, n))
    return M - (np.max(np.linalg.eigvals(M).real) + rng.uniform(0.1, 1.0)) * np.eye(n)


def test_svec_is_clarabels_triangle_with_the_trace_inner_product():
    rng = np.random.default_rng(0)
    X, Y = rng.normal(size=(2, 4, 4))
    X, Y = X + X.T, Y + Y.T
    assert np.isclose(svec(X) @ svec(Y), np.trace(X @ Y))
    E = np.zeros((3, 3))
    E[0, 2] = E[2, 0] = 1.0                 # column-major upper triangle: (0,0) (0,1) (1,1)
    assert np.allclose(svec(E), [0, 0, 0, np.sqrt(2), 0, 0])   # (0,2) (1,2) (2,2)


@SETTINGS
@given(n=st.integers(2, 6), seed=st.integers(0, 2 ** 16))
def test_random_hurwitz_gives_a_separating_lyapunov_matrix(n, seed):
    rng = np.random.default_rng(seed)
    A = _hurwitz(rng, n)
    x_star = rng.uniform(-0.5, 0.5, n)
    inner = x_star + rng.uniform(-0.3, 0.3, (400, n))
    outer = _sphere(rng, x_star, 8.0, 400)
    lo, hi = x_star - 10.0, x_star + 10.0
    planes = tuple((i, float(b)) for i in range(n) for b in (lo[i], hi[i]))
    got = lyapunov_sdp(A, x_star, np.full(n, 10.0), Constraints(inner, outer, planes),
                       (inner, outer), (lo, hi), 1.0)
    assert got is not None
    P, ratio = got
    assert np.allclose(P, P.T)
    assert np.min(np.linalg.eigvalsh(P)) > 0
    assert np.max(np.linalg.eigvalsh(A.T @ P + P @ A)) < 0
    w_in = np.max(_w(inner, P, x_star))
    assert ratio > 1.0
    assert np.min(_w(outer, P, x_star)) / w_in >= ratio * (1 - 1e-9)
    inv = np.diag(np.linalg.inv(P))        # min W on {x_i = b} is (b - x*_i)^2 / (P^-1)_ii
    assert np.min(np.concatenate([(lo - x_star) ** 2, (hi - x_star) ** 2]) / np.tile(inv, 2)
                  ) / w_in >= ratio * (1 - 1e-9)


@SETTINGS
@given(seed=st.integers(0, 2 ** 16))
def test_non_hurwitz_gives_none(seed):
    rng = np.random.default_rng(seed)
    A = _hurwitz(rng, 3) + rng.uniform(1.5, 3.0) * np.eye(3)   # shifted right
    if np.max(np.linalg.eigvals(A).real) < 0:
        A = A + 2 * abs(np.max(np.linalg.eigvals(A).real)) * np.eye(3)
    assert np.max(np.linalg.eigvals(A).real) >= 0
    inner = rng.uniform(-0.3, 0.3, (200, 3))
    outer = _sphere(rng, np.zeros(3), 8.0, 200)
    box = (np.full(3, -10.0), np.full(3, 10.0))
    assert lyapunov_sdp(A, np.zeros(3), np.full(3, 10.0), Constraints(inner, outer),
                        (inner, outer), box, 1.0) is None


def test_no_separation_gives_none():
    rng = np.random.default_rng(1)
    A = -np.eye(3) + np.diag([0.5, 0.5], 1)
    inner = _sphere(rng, np.zeros(3), 2.0, 300)
    outer = _sphere(rng, np.zeros(3), 0.5, 300)     # inside the inner samples: no level set
    box = (np.full(3, -20.0), np.full(3, 20.0))
    assert lyapunov_sdp(A, np.zeros(3), np.full(3, 20.0), Constraints(inner, outer),
                        (inner, outer), box, 1.0) is None


def test_ball_constraints_hold_on_the_whole_balls():
    """The S-lemma LMIs: W <= 1 on the X0 ball and W >= t on the U ball, checked on 20 000
    points of each sphere (the extremes of a quadratic on a ball lie on its sphere when the
    centre of W is outside the ball, as here)."""
    rng = np.random.default_rng(2)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-6.0, -11.0, -6.0]])
    balls = (("inner", np.array([0.5, 0.5, 0.5]), 0.2), ("outer", np.full(3, -3.0), 0.3))
    box = (np.full(3, -20.0), np.full(3, 20.0))
    planes = tuple((i, float(b)) for i in range(3) for b in (-20.0, 20.0))
    con = Constraints(np.zeros((0, 3)), np.zeros((0, 3)), planes, balls)
    probe_in = _sphere(rng, balls[0][1], 0.2, 20000)
    probe_out = _sphere(rng, balls[1][1], 0.3, 20000)
    got = lyapunov_sdp(A, np.zeros(3), np.full(3, 20.0), con, (probe_in, probe_out), box, 1.0)
    assert got is not None
    P, ratio = got
    assert np.max(_w(probe_in, P, 0.0)) <= 1 + 1e-6          # the SDP's normalisation
    assert np.min(_w(probe_out, P, 0.0)) > 1.0
    assert np.min(_w(probe_out, P, 0.0)) / np.max(_w(probe_in, P, 0.0)) >= ratio * (1 - 1e-9)


def test_solver_failure_and_bad_status_give_none(monkeypatch):
    A = -np.eye(2)
    inner = np.array([[0.1, 0.0], [0.0, 0.1]])
    outer = np.array([[3.0, 0.0], [0.0, 3.0]])
    box = (np.full(2, -5.0), np.full(2, 5.0))
    args = (A, np.zeros(2), np.full(2, 5.0), Constraints(inner, outer), (inner, outer), box,
            1.0)
    assert lyapunov_sdp(*args) is not None

    def boom(*a, **k):
        raise RuntimeError("no")
    monkeypatch.setattr(sdp.clarabel, "DefaultSolver", boom)
    assert lyapunov_sdp(*args) is None

    class Unsolved:
        def __init__(self, *a, **k):
            pass

        def solve(self):
            class Sol:
                status = "SolverStatus.MaxIterations"
                x = [0.0] * 5
            return Sol()
    monkeypatch.setattr(sdp.clarabel, "DefaultSolver", Unsolved)
    assert lyapunov_sdp(*args) is None


def test_left_out_samples_join_until_none_violates(monkeypatch):
    """With 20 of 2000 rows per solve, the final P still separates all 2000 samples."""
    monkeypatch.setattr(sdp, "POINTS", 20)
    monkeypatch.setattr(sdp, "ROUNDS", 30)
    rng = np.random.default_rng(3)
    A = np.array([[0.0, 1.0], [-2.0, -0.5]])
    inner = rng.uniform(-0.5, 0.5, (2000, 2))
    outer = _sphere(rng, np.zeros(2), 4.0, 2000)
    box = (np.full(2, -10.0), np.full(2, 10.0))
    got = lyapunov_sdp(A, np.zeros(2), np.full(2, 10.0), Constraints(inner, outer),
                       (inner, outer), box, 1.0)
    assert got is not None
    P, ratio = got
    assert np.max(_w(inner, P, 0.0)) <= 1 + 1e-6
    assert np.min(_w(outer, P, 0.0)) / np.max(_w(inner, P, 0.0)) >= ratio * (1 - 1e-9) > 1


@pytest.mark.parametrize("name, inner_rows, balls, outer_rows, planes", [
    ("benchmarks/hi_ord_8.yaml", 0, 2, 0, 16),        # balls X0 and U, the 16 domain faces
    ("benchmarks/cartpole_tanh.yaml", 16, 0, 0, 8),   # box X0: vertices; U = outside the box
])
def test_from_spec_is_exact_for_boxes_balls_and_outside_boxes(name, inner_rows, balls,
                                                               outer_rows, planes):
    spec = load_model(MODELS / name)
    n = spec.n_states
    rng = np.random.default_rng(0)
    con = from_spec(spec, np.zeros(n), rng.normal(size=(50, n)), rng.normal(size=(60, n)))
    assert (len(con.inner), len(con.balls), len(con.outer), len(con.planes)) == (
        inner_rows, balls, outer_rows, planes)
    if inner_rows:
        assert np.all(spec.initial.contains(con.inner))
    # x* outside U's box: the hyperplanes would not bound W on U, so the samples stay
    if spec.unsafe.kind == "outside_box":
        far = spec.unsafe.box.hi + 1.0
        con = from_spec(spec, far, np.zeros((5, n)), np.ones((7, n)))
        assert len(con.outer) == 7 and len(con.planes) == 2 * n
