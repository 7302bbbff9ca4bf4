"""Soundness and strength of the dual (Shor) bound of a quadratic model over a box
(symbarrier/interval/qp_bound.py, and its arb form in verifiers/second_order_arb.py).

The bound must hold for every gradient in ``[glo, ghi]`` and every symmetric Hessian in
``[Mlo, Mhi]``: the reference maximum is taken over random members of both (and their
vertices), at dense uniform points, the box's corners and the ends of projected gradient
ascent from the best of them, so it is a lower estimate of the true maximum, and a bound
below it is a real violation."""

from __future__ import annotations

import numpy as np
from flint import arb
from hypothesis import given, settings
from hypothesis import strategies as st

from symbarrier.interval.qp_bound import choose_shifts, qp_bound
from symbarrier.interval.quadratic import box_scales, quadratic_bound, scaled_lambdas
from symbarrier.verifiers.second_order_arb import ARB_STEPS, qp_bound_arb

SETTINGS = dict(derandomize=True, deadline=None)


def _problem(rng, B: int, n: int, scale: float, curvature: str):
    """Random boxes, expansion points (some at corners), gradients and Hessian intervals."""
    lo = rng.uniform(-2, 0, size=(B, n)) * scale
    hi = lo + rng.uniform(0.01, 2, size=(B, n)) * scale
    t = rng.uniform(0, 1, size=(B, n))
    t[:, 0] = np.where(rng.uniform(size=B) < 0.3, 0.0, t[:, 0])     # x0 on a face
    x0 = lo + t * (hi - lo)
    A = rng.normal(size=(B, n, n))
    M = A + np.swapaxes(A, 1, 2)
    if curvature == "concave":       # anisotropic concave: one strong, one weak direction
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        M = -(Q @ np.diag(np.geomspace(1e-2, 1e2, n)) @ Q.T)[None].repeat(B, 0)
    elif curvature == "shifted":
        M = M - rng.uniform(0, 6, size=(B, 1, 1)) * np.eye(n)
    M = M / scale ** 2
    R = rng.uniform(0, 0.05, size=(B, n, n)) / scale ** 2
    R = R + np.swapaxes(R, 1, 2)
    g = rng.normal(size=(B, n)) / scale
    gr = rng.uniform(0, 0.1, size=(B, n)) / scale
    v = rng.normal(size=B)
    return lo, hi, x0, g, gr, M, R, v


def _sampled_max(rng, lo, hi, x0, g, gr, M, R, v) -> float:
    """A lower estimate of ``max`` of the model over the box and the intervals."""
    n = len(lo)
    corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
    X = np.vstack([rng.uniform(lo, hi, size=(4000, n)), np.where(corners == 0, lo, hi)])
    best = -np.inf
    for trial in range(4):
        E = rng.uniform(-1, 1, size=(n, n)) * R
        Mt = M + 0.5 * (E + E.T)
        gt = g + (rng.choice([-1.0, 1.0], n) if trial % 2 else rng.uniform(-1, 1, n)) * gr
        d = X - x0
        q = d @ gt + 0.5 * np.einsum("ki,ij,kj->k", d, Mt, d)
        step = 1.0 / (np.abs(np.linalg.eigvalsh(Mt)).max() + 1e-300)
        for k in np.argsort(q)[-5:]:
            y = d[k]
            for _ in range(200):
                y = np.clip(y + step * (gt + Mt @ y), lo - x0, hi - x0)
            q = np.append(q, y @ gt + 0.5 * y @ Mt @ y)
        best = max(best, float(q.max()))
    return v + best


@settings(max_examples=30, **SETTINGS)
@given(seed=st.integers(0, 10 ** 6), n=st.integers(1, 6),
       scale=st.sampled_from([1.0, 1e-6, 1e5]),
       curvature=st.sampled_from(["indefinite", "shifted", "concave"]))
def test_dual_bound_is_an_upper_bound(seed, n, scale, curvature):
    rng = np.random.default_rng(seed)
    lo, hi, x0, g, gr, M, R, v = _problem(rng, 4, n, scale, curvature)
    ub = qp_bound(v, g - gr, g + gr, M - R, M + R, lo, hi, x0)
    assert np.isfinite(ub).all()
    for k in range(len(lo)):
        ref = _sampled_max(rng, lo[k], hi[k], x0[k], g[k], gr[k], M[k], R[k], v[k])
        assert ub[k] >= ref, (k, ub[k], ref)
        H = [[arb(float(M[k, i, j]), float(R[k, i, j])) for j in range(n)] for i in range(n)]
        grad = [arb(float(g[k, i]), float(gr[k, i])) for i in range(n)]
        ua = qp_bound_arb(arb(float(v[k])), grad, H, lo[k], hi[k], x0[k])
        assert ua.is_finite() and float(ua.upper()) >= ref
        # the same shifts (the arb path's step count) give the same bound in floats
        s = np.where(hi[k] > lo[k], 0.5 * (hi[k] - lo[k]), 1.0)
        D = choose_shifts(g[k][None], M[k][None], (lo[k] - x0[k])[None],
                          (hi[k] - x0[k])[None], s[None], ARB_STEPS)
        same = qp_bound(v[k:k + 1], (g - gr)[k:k + 1], (g + gr)[k:k + 1], (M - R)[k:k + 1],
                        (M + R)[k:k + 1], lo[k:k + 1], hi[k:k + 1], x0[k:k + 1], D=D)[0]
        assert abs(float(ua.upper()) - same) <= 1e-5 * (abs(same) + abs(v[k]) + 1)


def test_dual_bound_beats_the_separable_bound_on_anisotropic_models():
    """Where the model is strongly concave in some directions, the separable bound pays the
    weakest curvature in every direction; the dual bound follows the shape.  Not smaller on
    every box (it pays the Hessian's radius at the corners, the separable bound through
    Weyl), hence the second-order test takes the smaller of the two."""
    rng = np.random.default_rng(3)
    lo, hi, x0, g, gr, M, R, v = _problem(rng, 200, 6, 1.0, "concave")
    ub = qp_bound(v, g - gr, g + gr, M - R, M + R, lo, hi, x0)
    sep = quadratic_bound(v, g - gr, g + gr, lo, hi, x0,
                          scaled_lambdas(M - R, M + R, box_scales(lo, hi)))
    assert np.mean(ub < sep) > 0.85          # measured: 0.895
    assert np.median((sep - v) / (ub - v)) > 1.2   # measured: 1.32


def test_dual_bound_refuses_what_it_cannot_certify():
    """Non-finite data, or shifts that leave ``D - M`` indefinite, give ``inf``; a
    zero-width coordinate is handled (its ``d`` is 0)."""
    rng = np.random.default_rng(4)
    lo, hi, x0, g, gr, M, R, v = _problem(rng, 3, 3, 1.0, "indefinite")
    Mlo, Mhi = M - R, M + R
    Mhi[0, 1, 1] = np.inf
    Mlo[1, 0, 2] = np.nan
    ub = qp_bound(v, g - gr, g + gr, Mlo, Mhi, lo, hi, x0)
    assert ub[0] == np.inf and ub[1] == np.inf and np.isfinite(ub[2])
    bad_D = np.zeros((3, 3))                     # D = 0 with an indefinite M: not certified
    ub = qp_bound(v, g - gr, g + gr, M - R, M + R, lo, hi, x0, D=bad_D)
    assert np.all(ub == np.inf)
    lo2, hi2 = lo.copy(), hi.copy()
    hi2[:, 1] = lo2[:, 1]
    x02 = x0.copy()
    x02[:, 1] = lo2[:, 1]
    ub = qp_bound(v, g - gr, g + gr, M - R, M + R, lo2, hi2, x02)
    assert np.isfinite(ub).all()
    for k in range(3):
        assert ub[k] >= _sampled_max(rng, lo2[k], hi2[k], x02[k], g[k], gr[k], M[k], R[k],
                                     v[k])


def test_shifts_are_a_hint_only():
    """Any ``D >= 0`` that certifies gives a valid (if weaker) bound: random shifts above
    ``lambda_max`` never undercut the sampled maximum."""
    rng = np.random.default_rng(5)
    lo, hi, x0, g, gr, M, R, v = _problem(rng, 20, 4, 1.0, "indefinite")
    top = np.linalg.eigvalsh(M)[:, -1] + np.abs(R).sum(axis=(1, 2))
    D = np.maximum(top, 0)[:, None] * rng.uniform(1.01, 5, size=(20, 4))
    ub = qp_bound(v, g - gr, g + gr, M - R, M + R, lo, hi, x0, D=D)
    best = qp_bound(v, g - gr, g + gr, M - R, M + R, lo, hi, x0)
    s = box_scales(lo, hi)
    D0 = choose_shifts(g, M, lo - x0, hi - x0, s)
    assert np.all(D0 >= 0)
    for k in range(20):
        ref = _sampled_max(rng, lo[k], hi[k], x0[k], g[k], gr[k], M[k], R[k], v[k])
        assert ub[k] >= ref and best[k] >= ref


def test_an_empty_batch_gives_an_empty_result():
    z = np.zeros((0, 3))
    assert qp_bound(np.zeros(0), z, z, np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), z, z,
                    z).shape == (0,)


def test_arb_shift_hints_are_checked_and_any_valid_one_is_sound():
    """``qp_bound_arb(shifts=...)`` takes the float path's ``D`` as a hint only: a hint with
    a negative, NaN or infinite entry, or of the wrong length, is replaced by its own
    choice (the same bound as without a hint); a valid random ``D >= 0`` gives a bound above
    the sampled maximum or none (a negative ``D_i`` would not be sound: the bound uses
    ``D_i (d_i - a_i)(d_i - b_i) <= 0``)."""
    rng = np.random.default_rng(6)
    lo, hi, x0, g, gr, M, R, v = _problem(rng, 12, 4, 1.0, "indefinite")
    top = np.linalg.eigvalsh(M)[:, -1] + np.abs(R).sum(axis=(1, 2))
    for k in range(len(lo)):
        H = [[arb(float(M[k, i, j]), float(R[k, i, j])) for j in range(4)] for i in range(4)]
        grad = [arb(float(g[k, i]), float(gr[k, i])) for i in range(4)]
        val = arb(float(v[k]))
        own = qp_bound_arb(val, grad, H, lo[k], hi[k], x0[k])
        for bad in ([-1.0, 5, 5, 5], [np.nan, 5, 5, 5], [np.inf, 5, 5, 5], [5, 5, 5]):
            got = qp_bound_arb(val, grad, H, lo[k], hi[k], x0[k], np.array(bad))
            assert got.is_finite() and float(got.upper()) == float(own.upper())
        ref = _sampled_max(rng, lo[k], hi[k], x0[k], g[k], gr[k], M[k], R[k], v[k])
        D = max(top[k], 0) * rng.uniform(1.01, 5, size=4)
        got = qp_bound_arb(val, grad, H, lo[k], hi[k], x0[k], D)
        assert not got.is_finite() or float(got.upper()) >= ref
        assert float(own.upper()) >= ref


def test_arb_expansion_points_outside_the_box_and_non_numeric_shifts_prove_nothing():
    """Review findings: ``SecondOrderArb.proves`` took an expansion point outside the box
    (``x0 = (10, 0, 0)`` proved ``x0^3 - 0.5 < 0`` on ``[0.9, 1] x [0, 0.1]^2``, where it
    reaches 0.5), and a non-numeric shift hint raised ``ValueError``."""
    import casadi as ca

    from symbarrier.conditions.query import Query
    from symbarrier.verifiers.second_order import SecondOrder
    x = ca.SX.sym("x", 3)
    q = Query("q", x, x[0] ** 3 - 0.5 + 0 * x[1] + 0 * x[2],
              ((-20 * np.ones(3), 20 * np.ones(3)),))
    so = SecondOrder.of(q)
    lo, hi = np.array([0.9, 0.0, 0.0]), np.array([1.0, 0.1, 0.1])
    for bad in (np.array([10.0, 0, 0]), np.array([np.nan, 0, 0]), np.array([0.95, 0.05])):
        assert not so.arb().proves(lo, hi, [(bad, None)], np.zeros(0))
        assert not so.proves_arb(lo, hi, (np.zeros(0), bad, None, None))
    assert not so.proves_arb(lo, hi)
    H = [[arb(-1.0), arb(0.0)], [arb(0.0), arb(-1.0)]]
    grad = [arb(0.1), arb(-0.2)]
    lo2, hi2, x02 = np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.zeros(2)
    own = qp_bound_arb(arb(-1.0), grad, H, lo2, hi2, x02)
    for hint in ("ab", [None, None], object()):
        got = qp_bound_arb(arb(-1.0), grad, H, lo2, hi2, x02, hint)
        assert float(got.upper()) == float(own.upper())
