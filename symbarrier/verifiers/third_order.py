"""A rigorous bound of the third-order Taylor remainder of the factored goal over boxes.

For ``G(x) = goal_xu(x, u(x)) - sum_j tau_j c_j(x)`` on a box ``B``, an expansion point
``c`` in ``B`` and ``d`` in ``D = B - c`` (Lagrange's remainder along the segment ``c -> c +
d``, which stays in ``B``)::

    G(c + d) = G(c) + G'(c) d + d^T G''(c) d / 2 + G'''(xi)[d, d, d] / 6,  xi in B.

:meth:`ThirdOrder.remainder` bounds ``R3 >= sup_{xi in B, d in D} G'''(xi)[d, d, d] / 6``.
Method: a multivariate Taylor polynomial of degree 3 in ``dx`` around every ``xi`` of the
box, with interval coefficients (valid for all ``xi in B`` at once), so ``d`` enters only at
the very end and every product of its coordinates is exact:

* the network: ``u(xi + dx) = u0 + c1 . dx + c2 . dx^2 + c3 . dx^3 + O(dx^4)`` (``c2``,
  ``c3``: the monomial coefficients over the 21 pairs ``i <= j`` and 56 triples ``i <= j <=
  k``).  A layer ``z = W v + b`` maps the coefficients linearly (:func:`affine`, outward
  rounded), and ``a = act(z)`` with ``z = z0 + L + Q + C`` (degree 1, 2, 3 parts) is, to
  degree 3, ``act(z0) + s1 (L + Q + C) + s2 (L + Q)^2 + s3 L^3`` with ``s_k = act^(k)(z0)
  / k!``: ``a1 = s1 L``, ``a2 = s1 Q + s2 L^2``, ``a3 = s1 C + 2 s2 L Q + s3 L^3``.  For
  tanh, with ``t = tanh z0``: ``s1 = 1 - t^2``, ``s2 = t^3 - t``, ``s3 = -t^4 + 4/3 t^2 -
  1/3``, exact ranges over the interval of ``t`` (ends and turning points, rounded
  outward: :func:`tanh_taylor`);
* the plant: CasADi's third derivatives of ``goal_xu(xi + dx, u(dx))`` with ``u(dx)`` the
  polynomial above, at ``dx = 0`` (a :class:`Program` of ``xi, u0, c1, c2, c3``, outward
  rounded, with the kink tests of :meth:`Program.interval_kinks`); the constraints alike
  (those whose third derivative is structurally zero, e.g. a quadratic band, are skipped);
* ``R3 = sup_D sum_t C_t d^t`` over the 56 cubic monomials ``d^t`` (exact interval ranges:
  ``d_i^3``, ``d_i^2 d_j``, ``d_i d_j d_k`` of independent coordinates).

Applies (:meth:`ThirdOrder.of`) to factored queries whose activations are tanh or linear and
whose network inputs ``y(x)`` have a structurally zero Hessian; a box where a point at which
an op of the plant, the constraints or ``y`` is not C^1 may lie gets ``inf`` (every other op
is analytic where defined, so ``G`` is C^3 on the box).

The plant's third derivatives are enclosed twice, and the two enclosures met: over the box,
and centred at the box midpoint ``m``: ``D(m, a(m), c3(B)) + S(B) (B - m)`` with ``a = (u0,
c1, c2)`` at the point and ``S_k`` the derivative of ``D`` in ``xi_k`` along ``a`` (``du0 =
c1``, ``dc1`` from ``c2``, ``dc2`` from ``c3``; CasADi ``jtimes``) with ``c3`` held in
``c3(B)`` (the mean value theorem for ``xi -> D(xi, a(xi), gamma)``, each ``gamma`` in
``c3(B)``; the ``c3`` inside ``S`` is a separate program input, so no affine form couples
the two).  It removes most of the dependency between the network's curvature ``c2`` and
the plant's other factors, the main loss of the box form.

Measured on the band Lie query of ``quadrotor2d_smooth`` (6 states, 6-64-64-2 tanh), the
prototype's hardest boxes of the band (half widths ``h/4, h/8, h/16`` of the ellipsoid's,
median of 6 boxes), against the sampled supremum (``G'''`` by CasADi AD at 100 ``xi`` of the
box, ``d`` at the 64 vertices of ``D`` and 300 inside): the prototype's direction-wise form
(``d`` an interval through the network and the plant) is 3.8x / 3.6x / 3.4x above it, this
polynomial form with the box enclosure alone 2.4x / 2.1x / 1.7x, met with the centred form
1.9x / 1.5x / 1.24x.  About 1.2-1.7 s per 512 boxes there (2-3x the second-order bound).
The arb twin is :mod:`.third_order_arb`.
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np

from .. import interval as iv
from ..conditions.query import Query
from ..graph.program import Program, compile_function
from ..interval._base import rd, ru
from ..system.activations import ACTIVATIONS
from ..system.enclosures import affine

#: turning points of the tanh Taylor factors (as functions of ``t = tanh z``), bracketed
#: ``[crit - _NEAR, crit + _NEAR]``: far above the few ulps of the float ``sqrt``
_NEAR = 1e-9


def index_sets(n: int):
    """``(pairs, triples)``: the sorted index pairs ``i <= j`` and triples ``i <= j <= k``."""
    pairs = list(itertools.combinations_with_replacement(range(n), 2))
    triples = list(itertools.combinations_with_replacement(range(n), 3))
    return pairs, triples


def mul(a, b):
    """``a * b`` of intervals produced by the :mod:`symbarrier.interval` rules (no NaN,
    ``lo <= hi``, broadcastable): the four endpoint products, one ulp outward; a NaN
    product (``0 * inf``) or end makes the result whole.  ``iv.mul`` without its input
    cleaning (the hot path of the network's coefficients)."""
    al, ah = a
    bl, bh = b
    with np.errstate(all="ignore"):
        p, q = al * bl, al * bh
        lo = np.minimum(p, q)
        hi = np.maximum(p, q, out=p)
        np.multiply(ah, bl, out=q)
        np.minimum(lo, q, out=lo)
        np.maximum(hi, q, out=hi)
        np.multiply(ah, bh, out=q)
        np.minimum(lo, q, out=lo)
        np.maximum(hi, q, out=hi)
        return _whole_nan(rd(lo), ru(hi))


def mul_nonneg(a, b):
    """``a * b`` as :func:`mul` for ``a >= 0``: ``[min(al bl, ah bl), max(al bh, ah bh)]``
    (for ``a >= 0`` the product increases in ``b`` and is linear in ``a``)."""
    al, ah = a
    bl, bh = b
    with np.errstate(all="ignore"):
        lo = np.minimum(al * bl, ah * bl)
        hi = np.maximum(al * bh, ah * bh)
        return _whole_nan(rd(lo), ru(hi))


def add(a, b):
    """``a + b`` of such intervals, one ulp outward (``inf - inf`` makes it whole)."""
    with np.errstate(all="ignore"):
        return _whole_nan(rd(a[0] + b[0]), ru(a[1] + b[1]))


def _whole_nan(lo, hi):
    nan = np.isnan(lo) | np.isnan(hi)
    if nan.any():
        lo, hi = np.where(nan, -np.inf, lo), np.where(nan, np.inf, hi)
    return lo, hi


def _take(a, idx):
    """Entries ``idx`` of the last axis."""
    return a[0][..., idx], a[1][..., idx]


def _rows(a, idx):
    """Entries ``idx`` of the monomial axis (the next to last) of network coefficients."""
    return a[0][..., idx, :], a[1][..., idx, :]


def _scatter(shape, parts, axis=-1):
    """An interval array of ``shape`` with ``parts`` ``(positions, interval)`` along ``axis``
    (the last, or -2: the monomial axis) filled in (every position covered once)."""
    lo, hi = np.empty(shape), np.empty(shape)
    for pos, (a, b) in parts:
        if axis == -1:
            lo[..., pos], hi[..., pos] = a, b
        else:
            lo[..., pos, :], hi[..., pos, :] = a, b
    return lo, hi


class Monomials:
    """Index plans of degree-2 and degree-3 monomial products in ``n`` variables: the pairs
    ``i <= j`` (diagonal ``ii`` / off-diagonal) and the triples ``i <= j <= k`` of the kinds
    ``iii`` (0), two equal (1: ``rep, rep, oth``) and distinct (2)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.pairs, self.triples = index_sets(n)
        pos = {p: k for k, p in enumerate(self.pairs)}
        P = np.array(self.pairs)
        self.diag = np.flatnonzero(P[:, 0] == P[:, 1])
        self.off = np.flatnonzero(P[:, 0] != P[:, 1])
        self.off_i, self.off_j = P[self.off, 0], P[self.off, 1]
        off_pos = {tuple(P[k]): s for s, k in enumerate(self.off)}
        T = np.array(self.triples)
        same01, same12 = T[:, 0] == T[:, 1], T[:, 1] == T[:, 2]
        self.kind = np.where(same01 & same12, 0, np.where(same01 | same12, 1, 2))
        self.k0, self.k1, self.k2 = (np.flatnonzero(self.kind == k) for k in range(3))
        self.cube_i = T[self.k0, 0]
        self.rep = np.where(same01, T[:, 0], T[:, 2])[self.k1]
        self.oth = np.where(same01, T[:, 2], T[:, 0])[self.k1]
        #: distinct triples as (position of the off-diagonal pair (i, j), k)
        self.d_pair = np.array([off_pos[(i, j)] for i, j, _ in T[self.k2]], int)
        self.d_k = T[self.k2, 2]
        # L Q coefficient of triple t: sum over the distinct e in t of L_e Q_{t - e}
        self.splits = []                   # per slot: (triples with that many, e, pair)
        for slot in range(3):
            ts, es, ps = [], [], []
            for t, tri in enumerate(self.triples):
                distinct = sorted(set(tri))
                if slot < len(distinct):
                    rest = list(tri)
                    rest.remove(distinct[slot])
                    ts.append(t)
                    es.append(distinct[slot])
                    ps.append(pos[tuple(rest)])
            self.splits.append((np.array(ts, int), np.array(es, int), np.array(ps, int)))
        #: the Taylor coefficient of ``d^t`` is ``G_t / fact_t`` (``G_t`` the derivative)
        self.fact = np.where(self.kind == 0, 6.0, np.where(self.kind == 1, 2.0, 1.0))

    def powers(self, L, s2, s3):
        """``s2 (L . dx)^2`` and ``s3 (L . dx)^3`` as monomial coefficients (``L`` ``(B, n,
        k)`` -> pairs / triples on the axis -2, neurons last): ``s2 L_i^2``, ``(2 s2) L_i
        L_j``; ``s3 L_i^3``, ``(3 s3) L_i^2 L_j``, ``(6 s3) L_i L_j L_k`` (one coordinate's
        powers by the tight power rules; the integer factors go on the per-neuron ``s``)."""
        sq = iv.sq(L)
        prod = mul(_rows(L, self.off_i), _rows(L, self.off_j))
        lead = np.broadcast_shapes(L[0].shape[:-2], s2[0].shape[:-2])
        k = L[0].shape[-1]
        square = _scatter(lead + (len(self.pairs), k),
                          [(self.diag, mul(s2, sq)), (self.off, mul(iv.twice(s2), prod))], -2)
        if s3 is None:
            return square, None
        two = mul(_rows(sq, self.rep), _rows(L, self.oth))
        six = mul(_rows(prod, self.d_pair), _rows(L, self.d_k))
        cube = _scatter(lead + (len(self.triples), k),
                        [(self.k0, mul(s3, iv.pow_int(_rows(L, self.cube_i), 3))),
                         (self.k1, mul(iv.mul(s3, iv.const(3.0)), two)),
                         (self.k2, mul(iv.mul(s3, iv.const(6.0)), six))], -2)
        return square, cube

    def linear_times_quadratic(self, L, Q):
        """Monomial coefficients of ``(sum_i L_i dx_i)(sum_p Q_p dx^p)`` over the triples."""
        ts, es, ps = self.splits[0]            # every triple has a first distinct element
        acc = mul(_rows(L, es), _rows(Q, ps))
        for ts, es, ps in self.splits[1:]:
            part = add(_rows(acc, ts), mul(_rows(L, es), _rows(Q, ps)))
            acc[0][..., ts, :], acc[1][..., ts, :] = part
        return acc

    def cubic_range(self, D):
        """Intervals of the monomials ``d^t`` over the box ``D`` ``(B, n)`` -> ``(B, 56)``
        (exact ranges up to rounding: the coordinates are independent)."""
        prod = iv.mul(_take(D, self.off_i), _take(D, self.off_j))
        return _scatter((len(D[0]), len(self.triples)),
                        [(self.k0, iv.pow_int(_take(D, self.cube_i), 3)),
                         (self.k1, iv.mul(iv.sq(_take(D, self.rep)), _take(D, self.oth))),
                         (self.k2, iv.mul(_take(prod, self.d_pair), _take(D, self.d_k)))])


def _poly_at(coeffs, t):
    """``sum_k coeffs[k] t^k`` at thin points ``t`` in interval arithmetic (rigorous)."""
    T = iv.const(t)
    acc = iv.const(np.full_like(t, coeffs[-1]))
    for a in coeffs[-2::-1]:            # Horner
        acc = iv.add(iv.mul(acc, T), iv.const(np.full_like(t, a)))
    return acc


#: ``s2(t) = t^3 - t`` and ``6 s3(t) = -6 t^4 + 8 t^2 - 2`` (coefficients, low to high)
_S2 = (0.0, -1.0, 0.0, 1.0)
_S3x6 = (-2.0, 0.0, 8.0, 0.0, -6.0)
#: turning points (floats near them) and the exact extreme values there (as intervals)
_S2_TURN = ((1 / np.sqrt(3.0), "min"), (-1 / np.sqrt(3.0), "max"))
_S3_TURN = ((0.0, "min"), (np.sqrt(2.0 / 3.0), "max"), (-np.sqrt(2.0 / 3.0), "max"))


def _range(coeffs, t, turns, values):
    """The range of a polynomial over ``t = [lo, hi]``: the hull of its enclosures at the
    ends and of its extreme values ``values[kind]`` at the turning points that may lie in
    ``t`` (the extremes of a polynomial on an interval are at ends or turning points)."""
    lo, hi = t
    a, b = _poly_at(coeffs, lo), _poly_at(coeffs, hi)
    out_lo, out_hi = np.minimum(a[0], b[0]), np.maximum(a[1], b[1])
    for p, kind in turns:
        inside = (lo <= p + _NEAR) & (hi >= p - _NEAR)
        if kind == "min":
            out_lo = np.where(inside, np.minimum(out_lo, values["min"]), out_lo)
        else:
            out_hi = np.where(inside, np.maximum(out_hi, values["max"]), out_hi)
    return out_lo, out_hi


#: ``s2`` at ``t = -+1/sqrt 3``: ``-+2 / (3 sqrt 3)`` (upper end of its outward enclosure)
_S2_TOP = float(iv.div(iv.const(2.0), iv.mul(iv.const(3.0), iv.sqrt(iv.const(3.0))))[1])
_S2_EXT = {"min": -_S2_TOP, "max": _S2_TOP}
#: ``6 s3`` at ``t = 0``: -2 (exact); at ``t^2 = 2/3``: 2/3 (upper end of its enclosure)
_S3x6_EXT = {"min": -2.0, "max": float(iv.div(iv.const(2.0), iv.const(3.0))[1])}


def tanh_taylor(t):
    """``(s1, s2, s3)`` intervals: ``tanh^(k)(z) / k!`` over ``tanh z in t``, as polynomials
    in ``t``: ``1 - t^2``, ``t^3 - t``, ``(-6 t^4 + 8 t^2 - 2) / 6`` (exact ranges, outward;
    the tanh interval is clipped to ``[-1, 1]``, where it lies)."""
    t = (np.clip(t[0], -1.0, 1.0), np.clip(t[1], -1.0, 1.0))
    s1 = iv.sub(iv.const(np.ones_like(t[0])), iv.sq(t))
    s1 = (np.maximum(s1[0], 0.0), np.minimum(s1[1], 1.0))
    s2 = _range(_S2, t, _S2_TURN, _S2_EXT)
    s3 = iv.div(_range(_S3x6, t, _S3_TURN, _S3x6_EXT), iv.const(6.0))
    return s1, s2, s3


def _bcast(s):
    return s[0][:, None, :], s[1][:, None, :]


def _layer_map(W, v):
    """``W v`` for coefficient arrays ``(B, r, q)`` -> ``(B, r, k)`` (``affine``, outward)."""
    lo, hi = v
    B, r, q = lo.shape
    zl, zh = affine(W, np.zeros(W.shape[0]), (lo.reshape(B * r, q), hi.reshape(B * r, q)))
    return zl.reshape(B, r, -1), zh.reshape(B, r, -1)


def network_taylor(factor, mono: Monomials, lo: np.ndarray, hi: np.ndarray, third: bool = True):
    """``((u0, c1, c2, c3), bad)``: intervals ``(B, m)``, ``(B, m, n)``, ``(B, m, 21)``, ``(B,
    m, 56)`` of the Taylor coefficients of ``u(xi + dx)`` valid for every ``xi`` in the boxes
    (module docstring), and ``(B,)`` "a kink of ``y(x)`` may lie in the box"; without
    ``third``, ``c3`` is ``None`` (not computed)."""
    ((ylo, yhi), (jlo, jhi)), bad = factor._y_program().interval_kinks([lo.T], [hi.T])
    B, n = lo.shape
    net = factor.network
    q = len(net.inputs)
    v = iv.mul(iv.sub((ylo.T, yhi.T), iv.const(net.input_offset)), iv.const(net.input_gain))
    # coefficient arrays are (B, monomials, neurons); dy/dx rows are stacked per state
    c1 = (jlo.reshape(n, q, B).transpose(2, 0, 1), jhi.reshape(n, q, B).transpose(2, 0, 1))
    c1 = iv.mul(c1, iv.const(net.input_gain[None, None, :]))
    if np.all(c1[0] == c1[0][:1]) and np.all(c1[1] == c1[1][:1]):
        c1 = (c1[0][:1], c1[1][:1])     # the same on every box: one row, broadcast later
    c2 = c3 = None      # zero: y is affine
    for layer in net.layers:
        act = ACTIVATIONS[layer.activation]
        W = layer.weights
        z = affine(W, layer.bias, v)
        L = _layer_map(W, c1)
        Q = None if c2 is None else _layer_map(W, c2)
        C = None if c3 is None else _layer_map(W, c3)
        v = act.interval(z)
        if act.name == "linear":        # s1 = 1, s2 = s3 = 0
            c1, c2, c3 = L, Q, C
            continue
        if act.name != "tanh":
            raise ValueError(f"no Taylor rules for the activation {act.name!r}")
        s1, s2, s3 = (_bcast(s) for s in tanh_taylor(v))
        c1 = mul_nonneg(s1, L)          # s1 = 1 - t^2 in [0, 1]
        c2, c3 = mono.powers(L, s2, s3 if third else None)
        if Q is not None:
            c2 = add(c2, mul_nonneg(s1, Q))
            if third:
                c3 = add(c3, mul(iv.twice(s2), mono.linear_times_quadratic(L, Q)))
        if C is not None:
            c3 = add(c3, mul_nonneg(s1, C))
    c1 = tuple(np.broadcast_to(e, (B,) + e.shape[1:]) for e in c1)
    zero = lambda r: (np.zeros((B, r, v[0].shape[1])),) * 2    # noqa: E731
    c2 = zero(len(mono.pairs)) if c2 is None else c2
    c3 = zero(len(mono.triples)) if c3 is None and third else c3
    og = net.output_gain
    u0 = iv.add(iv.mul(v, iv.const(og)), iv.const(net.output_offset))
    g = iv.const(og[None, None, :])
    out = lambda c: tuple(np.ascontiguousarray(e.transpose(0, 2, 1))    # noqa: E731
                          for e in iv.mul(c, g))                       # (B, m, monomials)
    return (u0, out(c1), out(c2), None if c3 is None else out(c3)), bad


def third_derivatives(expr: ca.SX, dx: ca.SX, triples) -> list[ca.SX]:
    """``d^3 expr / dx_i dx_j dx_k`` for the triples (CasADi SX, symbolic)."""
    n = int(dx.numel())
    pairs, _ = index_sets(n)
    H = ca.jacobian(ca.gradient(expr, dx), dx)
    rows = ca.jacobian(ca.vertcat(*[H[i, j] for i, j in pairs]), dx)
    pos = {p: k for k, p in enumerate(pairs)}
    return [rows[pos[(i, j)], k] for i, j, k in triples]


def _affine_in(y: ca.SX, x: ca.SX) -> bool:
    return all(ca.hessian(y[i], x)[0].nnz() == 0 for i in range(int(y.numel())))


class ThirdOrder:
    """The third-order remainder bound of one factored query (module docstring); build with
    :meth:`of`.  ``kinds`` are the non-affine constraints of ``query.constraints()``, in the
    order of :class:`~.second_order.SecondOrder` (the columns of ``tau``)."""

    def __init__(self, query: Query) -> None:
        x, u, n = query.x, query.u, query.n
        self.n, self.m, self.factor = n, int(u.numel()), query.factor
        self.mono = mono = Monomials(n)
        m = self.m
        cons = [(k, c) for k, c in query.constraints() if ca.hessian(c, x)[0].nnz()]
        self.kinds = tuple(k for k, _ in cons)
        dx = ca.SX.sym("dx", n)
        c1, c2, c3 = (ca.SX.sym(f"c{d}", m * w) for d, w in
                      ((1, n), (2, len(mono.pairs)), (3, len(mono.triples))))
        poly = []
        for k in range(m):
            e = u[k] + ca.dot(c1[k * n:(k + 1) * n], dx)
            e += sum((c2[k * len(mono.pairs) + p] * dx[i] * dx[j]
                      for p, (i, j) in enumerate(mono.pairs)), ca.SX(0))
            e += sum((c3[k * len(mono.triples) + t] * dx[i] * dx[j] * dx[kk]
                      for t, (i, j, kk) in enumerate(mono.triples)), ca.SX(0))
            poly.append(e)
        g = ca.substitute(query.goal_xu_sx, ca.vertcat(x, u), ca.vertcat(x + dx, *poly))
        D = ca.substitute(ca.vertcat(*third_derivatives(g, dx, mono.triples)), dx,
                          ca.DM.zeros(n))
        ins = [x, u, c1, c2, c3]
        self.plant: Program = compile_function(
            ca.Function("third_plant", ins, [query.goal_xu_sx, D]))
        # the tangent's c3 (d c2 / dx at the mean-value point) is its own input: it is not
        # the c3 of D's argument, so the affine forms must not merge the two
        c3t = ca.SX.sym("c3t", m * len(mono.triples))
        S = [ca.jtimes(D, ca.vertcat(*ins), ca.vertcat(*self._tangent(k, c1, c2, c3t)))
             for k in range(n)]
        self.plant_slope: Program = compile_function(ca.Function(
            "third_plant_slope", [*ins, c3t], [query.goal_xu_sx, D, ca.vertcat(*S)]))
        #: constraints with a structurally nonzero third derivative: (column of tau, D)
        outs, self.active = [], []
        for j, (_, c) in enumerate(cons):
            Dc = ca.vertcat(*third_derivatives(c, x, mono.triples))
            if Dc.nnz():
                self.active.append(j)
                outs += [c, ca.densify(Dc)]
        self.cons: Program | None = None
        if outs:
            self.cons = compile_function(ca.Function("third_cons", [x], outs))

    def _tangent(self, k: int, c1, c2, c3) -> list:
        """``d/dxi_k`` of the plant's inputs ``(x, u0, c1, c2)`` along the network (``c3`` held
        fixed): ``e_k``, ``du/dx_k = c1[:, k]``, ``dc1_i/dx_k = H_ik`` (``c2_ik``, ``2 c2_kk``)
        and ``dc2_ij/dx_k = T_ijk / (2 if i == j)`` with ``T_t = fact_t c3_t``."""
        n, m, mono = self.n, self.m, self.mono
        P, T = len(mono.pairs), len(mono.triples)
        pos = {p: q for q, p in enumerate(mono.pairs)}
        tpos = {t: q for q, t in enumerate(mono.triples)}
        key = lambda *idx: tuple(sorted(idx))      # noqa: E731
        tx = [ca.SX(1.0 if i == k else 0.0) for i in range(n)]
        tu = [c1[kk * n + k] for kk in range(m)]
        t1 = [c2[kk * P + pos[key(i, k)]] * (2.0 if i == k else 1.0)
              for kk in range(m) for i in range(n)]
        t2 = []
        for kk in range(m):
            for i, j in mono.pairs:
                t = tpos[key(i, j, k)]
                t2.append(c3[kk * T + t] * float(mono.fact[t]) / (2.0 if i == j else 1.0))
        return [*tx, *tu, *t1, *t2, ca.SX.zeros(m * T)]

    @classmethod
    def of(cls, query: Query) -> ThirdOrder | None:
        """The bound, or ``None`` when it does not apply: no network factor, an activation
        other than tanh / linear, or network inputs ``y(x)`` that are not affine."""
        fac = query.factor
        if fac is None or query.goal_xu_sx is None:
            return None
        if not all(ACTIVATIONS[layer.activation].name in ("tanh", "linear")
                   for layer in fac.network.layers):
            return None
        return cls(query) if _affine_in(fac.y_sx, fac.x) else None

    def plant_forms(self, lo: np.ndarray, hi: np.ndarray):
        """``(box, centred, bad)``: two enclosures ``(B, 56)`` of the plant's third
        derivatives ``D_t`` of ``goal_xu(x, u(x))`` for all ``xi`` in the boxes: over the box,
        and centred at the midpoints ``m``, ``D(m, a(m), c3(B)) + S(B) (B - m)`` (``a = (u0,
        c1, c2)``, ``S_k = dD/dxi_k`` along ``a`` with ``c3`` held in ``c3(B)``: the mean
        value theorem for ``xi -> D(xi, a(xi), gamma)``, each ``gamma`` in ``c3(B)``)."""
        B, n = lo.shape
        (u0, c1, c2, c3), bad = network_taylor(self.factor, self.mono, lo, hi)
        flat = lambda a: a.reshape(B, -1).T     # noqa: E731
        outs, kink = self.plant_slope.interval_kinks(
            [lo.T, u0[0].T, flat(c1[0]), flat(c2[0]), flat(c3[0]), flat(c3[0])],
            [hi.T, u0[1].T, flat(c1[1]), flat(c2[1]), flat(c3[1]), flat(c3[1])])
        m = 0.5 * (lo + hi)
        (v0, d1, d2, _), _ = network_taylor(self.factor, self.mono, m, m, third=False)
        (Dm,) = self.plant.interval([m.T, v0[0].T, flat(d1[0]), flat(d2[0]), flat(c3[0])],
                                    [m.T, v0[1].T, flat(d1[1]), flat(d2[1]), flat(c3[1])])[1:]
        S = (outs[2][0].T.reshape(B, n, -1), outs[2][1].T.reshape(B, n, -1))
        dm = iv.sub((lo, hi), (m, m))
        slope = mul(S, (dm[0][:, :, None], dm[1][:, :, None]))
        cen = (Dm[0].T, Dm[1].T)
        for k in range(n):
            cen = add(cen, (slope[0][:, k], slope[1][:, k]))
        return (outs[1][0].T, outs[1][1].T), cen, bad | kink

    def coefficients(self, lo: np.ndarray, hi: np.ndarray, tau: np.ndarray):
        """``(C, bad)``: intervals ``(B, 56)`` of the cubic Taylor coefficients of ``G``
        (``G'''_t / fact_t`` per triple ``t``) valid for every ``xi`` in the boxes (the plant's
        two forms met, :meth:`plant_forms`), and ``(B,)`` "a kink may lie in the box"."""
        B = len(lo)
        box, cen, bad = self.plant_forms(lo, hi)
        total = (np.maximum(box[0], cen[0]), np.minimum(box[1], cen[1]))
        if self.cons is not None:
            cout, ckink = self.cons.interval_kinks([lo.T], [hi.T])
            bad = bad | ckink
            for slot, j in enumerate(self.active):
                Dc = cout[2 * slot + 1]
                t = iv.const(np.asarray(tau, float).reshape(B, -1)[:, j:j + 1])
                total = iv.sub(total, iv.mul(t, (Dc[0].T, Dc[1].T)))
        return iv.div(total, iv.const(self.mono.fact)), bad

    def arb(self):
        """The arb form (:class:`.third_order_arb.ThirdOrderArb`), built once."""
        if not hasattr(self, "_arb"):
            from .third_order_arb import ThirdOrderArb
            self._arb = ThirdOrderArb(self)
        return self._arb

    def remainder_arb(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray, tau):
        """The arb twin of :meth:`remainder` for ONE box (``lo, hi, c`` of shape ``(n,)``,
        ``tau`` ``(len(kinds),)``): an arb ball whose upper end bounds ``R3``, ``arb("nan")``
        where the bound does not apply (:meth:`.ThirdOrderArb.remainder_arb`)."""
        return self.arb().remainder_arb(lo, hi, c, tau)

    def remainder(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
                  tau: np.ndarray) -> np.ndarray:
        """``(B,)`` upper bounds of ``sup G'''(xi)[d, d, d] / 6`` over ``xi`` in ``[lo, hi]``
        and ``d`` in ``[lo - c, hi - c]`` (``inf`` where a kink may lie in the box or a
        value is not finite, and where ``c`` is not in the box); ``tau`` ``(B, len(kinds))``
        the multipliers of ``G`` (``None``: zeros)."""
        lo, hi, c = (np.atleast_2d(np.asarray(a, float)) for a in (lo, hi, c))
        B = len(lo)
        tau = np.zeros((B, len(self.kinds))) if tau is None else \
            np.asarray(tau, float).reshape(B, len(self.kinds))
        if B == 0:
            return np.zeros(0)
        # Lagrange's point lies on the segment c -> c + d only if c is in the box
        bad = ~(np.all((lo <= c) & (c <= hi), axis=1) & np.all(np.isfinite(tau), axis=1))
        with np.errstate(all="ignore"):
            coef, kink = self.coefficients(lo, hi, tau)
            terms = iv.mul(coef, self.mono.cubic_range(iv.sub((lo, hi), (c, c))))
            acc = (terms[0][:, 0], terms[1][:, 0])
            for t in range(1, terms[0].shape[1]):
                acc = iv.add(acc, (terms[0][:, t], terms[1][:, t]))
        r3 = acc[1]
        bad |= kink
        return np.where(bad | ~np.isfinite(r3), np.inf, r3)
