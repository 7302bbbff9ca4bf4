"""DSOS positivity for polynomial templates (``synthesis.positivity: dsos``), as LP rows.

``W(x) = sum_a c_a x^a`` is asked to be ``z(x)^T Q z(x)`` for the Gram basis ``z`` of
monomials of degree ``ceil(d_min / 2) .. d_max / 2`` (each scaled by its largest value on the
domain box, ``z_i = x^{b_i} / sigma_i``), with ``Q`` symmetric and **diagonally dominant**
with a margin::

    Q_ii - sum_{j != i} |Q_ij| >= epsilon        for every i
    c_a = sum_{i <= j, b_i + b_j = a} m_ij Q_ij / (sigma_i sigma_j)   (m_ij = 1 if i = j, else 2)
    0   = the same sum for every product monomial that is not in the template

Then ``z^T Q z >= epsilon |z|^2`` (Gershgorin), so ``W`` is positive definite on all of
``R^n`` when ``z`` contains the linear monomials: a certificate of positivity that needs no
sampling (Ahmadi and Majumdar's DSOS, a linear-programming inner approximation of SOS).
``|Q_ij|`` is carried by auxiliary columns ``s_ij >= |Q_ij|``.

:func:`dsos_block` returns the rows in the ``extra`` form of
:func:`symbarrier.synth.lp.solve_level_lp`.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..template.basis import Template, monomials
from .lp import dense_rows, highs_solve


def gram_basis(template: Template) -> list[tuple[int, ...]]:
    """Exponents of ``z``: all monomials of degree ``ceil(d_min/2) .. floor(d_max/2)``."""
    if template.exponents is None:
        raise ValueError("positivity: dsos needs a polynomial template (monomials), not a "
                         "custom basis")
    degrees = [sum(e) for e in template.exponents]
    d_min, d_max = min(degrees), max(degrees)
    if d_max % 2:
        raise ValueError(f"positivity: dsos needs an even top degree (the template's is {d_max})")
    lo = (d_min + 1) // 2
    return monomials(len(template.states), d_max // 2, lo)


def dsos_block(template: Template, domain_lo: np.ndarray, domain_hi: np.ndarray,
               epsilon: float = 1e-3) -> tuple:
    """``(A, lo, hi, n_aux, aux_lo, aux_hi)``: rows over ``[c; q; s]`` (see module docstring),
    ``q`` the upper triangle of ``Q`` (row-major), ``s`` the off-diagonal bounds."""
    z = gram_basis(template)
    N, m = len(z), template.size
    r = np.maximum(np.abs(domain_lo), np.abs(domain_hi))
    r = np.where(r > 0, r, 1.0)
    sigma = np.array([float(np.prod(r ** np.array(b))) for b in z])
    pairs = [(i, j) for i in range(N) for j in range(i, N)]
    offd = [(i, j) for i, j in pairs if i != j]
    n_q, n_s = len(pairs), len(offd)
    n_aux = n_q + n_s
    q_col = {p: m + k for k, p in enumerate(pairs)}
    s_col = {p: m + n_q + k for k, p in enumerate(offd)}
    width = m + n_aux
    index = {tuple(e): k for k, e in enumerate(template.exponents)}
    products: dict[tuple[int, ...], list[tuple[int, float]]] = {}
    for (i, j) in pairs:
        a = tuple(int(u + v) for u, v in zip(z[i], z[j], strict=True))
        products.setdefault(a, []).append((q_col[(i, j)],
                                           (1.0 if i == j else 2.0) / (sigma[i] * sigma[j])))
    rows, lo, hi = [], [], []

    def row() -> np.ndarray:
        return np.zeros(width)

    for a in sorted(set(products) | set(index)):
        R = row()
        if a in index:
            R[index[a]] = 1.0
        for col, w in products.get(a, ()):
            R[col] -= w
        rows.append(R)
        lo.append(0.0)
        hi.append(0.0)
    for i in range(N):       # Q_ii - sum_j s_ij >= epsilon
        R = row()
        R[q_col[(i, i)]] = 1.0
        for j in range(N):
            if j != i:
                R[s_col[(min(i, j), max(i, j))]] = -1.0
        rows.append(R)
        lo.append(epsilon)
        hi.append(np.inf)
    for p in offd:           # s_ij >= |Q_ij|
        for sign in (1.0, -1.0):
            R = row()
            R[s_col[p]] = 1.0
            R[q_col[p]] = -sign
            rows.append(R)
            lo.append(0.0)
            hi.append(np.inf)
    aux_lo = np.r_[np.full(n_q, -np.inf), np.zeros(n_s)]
    aux_hi = np.full(n_aux, np.inf)
    return np.array(rows), np.array(lo), np.array(hi), n_aux, aux_lo, aux_hi


def gram_matrix(template: Template, c: np.ndarray, domain_lo: np.ndarray,
                domain_hi: np.ndarray) -> tuple[np.ndarray, list[tuple[int, ...]]] | None:
    """A diagonally dominant scaled Gram matrix of ``W = c . phi`` if the LP finds one
    (``None`` otherwise): for tests and reports, ``W = z^T Q z`` is checked by evaluation."""
    A, lo, hi, n_aux, aux_lo, aux_hi = dsos_block(template, domain_lo, domain_hi, 0.0)
    m = template.size
    # fix c: the rows become constraints on the auxiliary columns only
    b = A[:, :m] @ np.asarray(c, float)
    sol = highs_solve(np.zeros(n_aux), aux_lo, aux_hi, dense_rows(A[:, m:]), lo - b, hi - b)
    if not sol.ok:
        return None
    q = sol.x
    z = gram_basis(template)
    N = len(z)
    Q = np.zeros((N, N))
    for k, (i, j) in enumerate(itertools.combinations_with_replacement(range(N), 2)):
        Q[i, j] = Q[j, i] = q[k]
    return Q, z
