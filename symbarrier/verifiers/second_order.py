"""The second-order (concave-quadratic) box test with multipliers for the region constraints.

For a query "goal < 0 on the region" and a box ``B``, :class:`SecondOrder` bounds

    G(x) = goal(x) - sum_j tau_j c_j(x)

on ``B`` by :func:`symbarrier.interval.quadratic.quadratic_bound`: ``G(x0)`` and ``G'(x0)``
at an expansion point ``x0`` of ``B`` (intervals), and per-coordinate curvatures
``lam_i = lambda_max(S [G''](B) S) / s_i^2`` (``s``: the half widths) certified by an
interval LDL^T (:func:`~symbarrier.interval.quadratic.scaled_lambdas`).  The constraints
``c_j`` come from :meth:`Query.constraints`: the band ``W - l = 0`` (any real ``tau``) and
``c <= 0`` from the include sets and the complements of the exclude sets (``tau >= 0``), so
``G >= goal`` on the region and ``G < 0`` on ``B`` proves ``goal < 0`` on ``B ∩ region``,
whatever ``tau`` is (chosen by a cheap float search, :func:`choose_multipliers`; only its
sign class matters for soundness).  Affine constraints (the faces of box sets) are left
out: their Hessian is zero, and the search boxes already bound ``x``.

Expansion points: the centre, then (where that bound is not negative and the model is
concave) the float maximiser of the quadratic model on the box (clamped Newton step and
coordinate ascent, :func:`_newton`), with the same multipliers and the box terms reused;
both bounds are valid, the smaller counts.  At the model's maximiser on the box the slope
points out of the box, so a concave quadratic goal is bounded exactly whatever its
conditioning (the faces query ``l - W`` of hi_ord_6: 12 boxes, was 44 392 from the centre).

The Hessian, by query kind (``mode``):

* ``plain`` (no network factor): CasADi's ``hessian`` of ``goal_sx``;
* ``chain`` (a factored network whose activations have an ``act''`` rule, tanh/linear, and
  affine inputs): ``H = g_xx + g_xu Ju + (g_xu Ju)^T + Ju^T g_uu Ju + sum_k g_uk Tu_k`` with
  ``g = goal_xu`` over ``(B, U(B))`` and the network's ``u, Ju, Tu`` in matrix form
  (:mod:`.network_hessian`); the slope at ``x0`` is ``g_x + Ju(x0)^T g_u``;
* ``split`` (other factored networks, e.g. relu): second order in ``x`` at fixed
  ``u0 = u(x0)`` and first order in the network, ``goal(x) <= q(x) + sum_i
  [g_u](B, U(B)) [Ju_i](B) d_i`` (Lebourg's mean-value theorem, valid with Clarke
  Jacobians), which is still separable.

The test needs ``G`` to be C^2 on ``B`` (C^2 in ``x`` at fixed ``u`` in ``split`` mode): it
is skipped (bound ``+inf``) on a box where a point at which some op of the program (goal,
gradient, Hessian, constraints) is not C^1 may lie (:meth:`Program.interval_kinks`:
jumps, ``fabs`` at 0, ``fmin``/``fmax`` ties ...); every other op is analytic where it is
defined, and an unbounded derivative gives an infinite enclosure, hence no proof.  The
re-check runs the same forms in arb (:meth:`SecondOrder.proves_arb`,
:mod:`.second_order_arb`).

What was tried, and what each bought (the numbers are in ``docs/verifier.md``):

* first-order forms only: on the level-set band the number of boxes grows like
  ``(n cond)^(n-1)``: no benchmark of ``models/benchmarks/`` certified;
* with the band multiplier: a stable linear chain's band query ``L + gamma - tau (W - l)`` is
  a concave quadratic for a suitable ``tau``, so the whole domain is one box (hi_ord_4/6);
  the ``X0``-ball query ``W - l`` gets ``tau >= lambda_max(P)`` from the ball (one box);
* the Hessian of the expanded network graph (CasADi) was 15-34 times wider than the sampled
  Hessian range on the cart-pole; its mean-value form with third derivatives helped only on
  small boxes (5.8x at 1/64 of the domain) for 4.5x the program size (dropped); the ``split``
  and then the ``chain`` forms made the cart-pole's band query provable (49 163 boxes);
* a fixed multiplier grid missed ``tau ~ -gamma/l``; a golden-section search on a log-like
  scale spanning the value/gradient/Hessian ratios finds it and costs 3x less ``eigvalsh``;
* the separable maximum pays ``lambda_max`` in every coordinate: where it does not prove,
  the dual (Shor) bound of the same model (:mod:`symbarrier.interval.qp_bound`) is tried
  (the smooth quadrotor's band query: 212 297 boxes became 53 483);
* the box Hessian's interval width (4x its sampled range on the quadrotor, from the products
  of plant and network terms): :meth:`third_bound` uses the point Hessian at the centre and
  the cubic remainder of :mod:`.third_order` instead, where the second-order bound came
  close (53 483 boxes became 22 317; the cart-pole 26 896 became 12 087).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import interval as iv
from ..conditions.query import Query
from ..graph.program import Program, compile_function
from ..interval.qp_bound import default_shifts, qp_bound
from ..interval.quadratic import box_scales, quadratic_bound, scaled_lambdas
from . import network_hessian
from .multipliers import choose_multipliers
from .third_order import ThirdOrder

#: the test runs on queries with at least this many states (the 2-state Dubins models of
#: Table 1 are proved fast by the first-order forms)
MIN_STATES = 3
#: the float budget of one batch's largest per-box arrays (:meth:`SecondOrder.batch_hint`):
#: the cart-pole (4 states, 8 neurons) gets 2048 boxes a batch, the quadrotor (6 states, 64
#: neurons) keeps the default 512
BATCH_FLOATS = 2.7e5
#: the dual bound runs where the separable bound is above ``G(c) < 0`` by less than this many
#: times ``|G(c)|`` (:meth:`SecondOrder._finish`)
QP_GATE = 2.0
#: the re-check tries the third-order form on networks of at most this many hidden neurons
#: (:meth:`SecondOrder.third_arb`)
THIRD_ARB_NEURONS = 32
#: coordinate-ascent sweeps towards the model's maximiser on the box (the expansion point)
SWEEPS = 12


def _is_affine(c: ca.SX, x: ca.SX) -> bool:
    return ca.hessian(c, x)[0].nnz() == 0


class SecondOrder:
    """The second-order test of one query (module docstring); build with :meth:`of`.

    Program outputs: for the goal ``value, grad, vec(Hessian)`` (factored network: of
    ``goal_xu`` in ``x`` at fixed ``u``, then ``d goal_xu / du``), then the same three for each
    constraint; inputs ``x`` (and ``u`` for a factored query)."""

    def __init__(self, query: Query) -> None:
        x, n = query.x, query.n
        self.n, self.factor, self.query = n, query.factor, query
        cons = [(k, c) for k, c in query.constraints() if not _is_affine(c, x)]
        self.kinds = tuple(k for k, _ in cons)
        goal = query.goal_sx if self.factor is None else query.goal_xu_sx
        self.mode = "plain" if self.factor is None else \
            "chain" if network_hessian.supported(self.factor) else "split"
        outs = []
        for e in (goal, *(c for _, c in cons)):
            H, g = ca.hessian(e, x)
            outs += [e, g, ca.reshape(ca.densify(H), n * n, 1)]
        ins = [x]
        if self.factor is not None:
            u = query.u
            self.m = m = int(u.numel())
            gu = ca.gradient(goal, u)
            extra = [gu]
            if self.mode == "chain":
                extra += [ca.reshape(ca.densify(ca.jacobian(outs[1], u)), n * m, 1),
                          ca.reshape(ca.densify(ca.jacobian(gu, u)), m * m, 1)]
            outs[3:3] = extra
            ins.append(u)
        self.head = 3 + (0 if self.factor is None else 1 if self.mode == "split" else 3)
        self.program: Program = compile_function(ca.Function("second_order", ins, outs))

    @classmethod
    def of(cls, query: Query, min_states: int = MIN_STATES) -> SecondOrder | None:
        """The test, or ``None`` for a query with fewer than ``min_states`` states (there the
        first-order forms are fast and the test would only cost time)."""
        return cls(query) if query.n >= max(min_states, 1) else None

    def batch_hint(self) -> int:
        """Boxes per batch that keep the largest per-box arrays (``width x n x n`` floats of
        the network Hessian, ``width`` the widest layer, 1 without a network) near
        :data:`BATCH_FLOATS` floats in all."""
        width = 1
        if self.factor is not None:
            width = max(layer.weights.shape[0] for layer in self.factor.network.layers)
        return int(BATCH_FLOATS // (width * self.n * self.n))

    # -- float ------------------------------------------------------------------------------
    def _parts(self, outs, B: int, lo, hi, c, Ju):
        """Per function (goal, then the constraints): ``(value, grad, Hessian)`` intervals,
        value and gradient at the centres (columns ``[B, 2B)``), Hessian on the boxes
        (columns ``[0, B)``).  Factored: the goal's gradient gets the network's slope
        ``sum_k [d goal_xu/du_k](B, U(B)) [du_k/dx_i](B)`` (columns ``[2B, 3B)``)."""
        n, parts = self.n, []
        for f in range(len(self.kinds) + 1):
            k = 0 if f == 0 else self.head + 3 * (f - 1)
            (vlo, vhi), (glo, ghi), (hlo, hhi) = outs[k: k + 3]
            H = (hlo[:, :B].T.reshape(B, n, n), hhi[:, :B].T.reshape(B, n, n))
            parts.append([(vlo[0, B:2 * B], vhi[0, B:2 * B]),
                          (glo[:, B:2 * B].T, ghi[:, B:2 * B].T), H])
        if self.factor is not None:
            ulo, uhi = outs[3]
            gu = (ulo[:, 2 * B:].T[:, :, None], uhi[:, 2 * B:].T[:, :, None])  # (B, m, 1)
            slope = iv.mul(gu, Ju)                                             # (B, m, n)
            total = parts[0][1]
            for k in range(self.m):
                total = iv.add(total, (slope[0][:, k], slope[1][:, k]))
            parts[0][1] = total
        return parts

    def bound(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(B,)`` rigorous upper bounds of the goal on ``box ∩ region`` (``inf`` where
        the test does not apply): the bound expanded at the centre, and again (same
        multipliers) at the float Newton point of the model clamped into the box, where
        the model is concave; the smaller one (both are valid)."""
        c = 0.5 * (lo + hi)
        ub, tau, x1, (parts, lam) = self._bound_at(lo, hi, c, None)
        ub = self._again(lo, hi, c, ub, tau, x1, parts, lam)
        return np.fmin(ub, self._third_where(lo, hi, c, ub, tau, parts))

    def bound_first(self, lo: np.ndarray, hi: np.ndarray):
        """Chain mode: ``(ub1, sens, ub)`` from one evaluation of the network and the
        program: ``ub1`` the first-order bounds of :meth:`_Search.bound` (naive, and the
        mean-value form ``g(c) + J(B)(B - c)`` where no kink may lie in the box), ``sens``
        the bisection scores ``|J_i(B)| w_i``, and ``ub`` :meth:`bound` on the boxes ``ub1``
        does not prove (``inf`` elsewhere)."""
        c = 0.5 * (lo + hi)
        parts, bad, (naive, J) = self._chain_parts(lo, hi, c)
        dx = iv.sub((lo, hi), (c, c))
        t_lo, t_hi = iv.mul(J, dx)
        acc = parts[0][0]
        for i in range(self.n):
            acc = iv.add(acc, (t_lo[:, i], t_hi[:, i]))
        ub1 = np.where(bad, naive, np.fmin(naive, acc[1]))
        ub1 = np.where(np.isnan(naive) | (np.isnan(acc[1]) & ~bad), np.inf, ub1)
        sens = np.maximum(np.abs(J[0]), np.abs(J[1])) * (hi - lo)
        ub = np.full(len(lo), np.inf)
        k = np.flatnonzero(~(ub1 < 0) & ~bad)
        if len(k):
            sub = [[tuple(a[k] for a in pair) for pair in part] for part in parts]
            u, tau, x1, lam = self._finish(sub, lo[k], hi[k], c[k])
            ub[k] = self._again(lo[k], hi[k], c[k], u, tau, x1, sub, lam)
            ub[k] = np.fmin(ub[k], self._third_where(lo[k], hi[k], c[k], ub[k], tau, sub))
        return ub1, sens, ub

    def _third_where(self, lo, hi, c, ub, tau, parts) -> np.ndarray:
        """:meth:`third_bound` on the boxes where it may prove (``inf`` elsewhere): not
        proved yet, ``G(c) < 0`` and the second-order bound ``ub`` above ``G(c)`` by less
        than ``|G(c)|`` (measured on the quadrotor's band Lie query: 907 of the 912 boxes the
        third-order form proved, for half of its evaluations)."""
        out = np.full(len(lo), np.inf)
        if self.third() is None:
            return out
        v = self._value(parts, tau)
        t = np.flatnonzero(~(ub < 0) & (v[1] < 0) & (ub < -v[1]))
        if len(t):
            out[t] = self.third_bound(lo[t], hi[t], c[t], tau[t])
        return out

    def third(self) -> ThirdOrder | None:
        """The third-order remainder bound of the query (chain mode), built on first use."""
        if not hasattr(self, "_third"):
            self._third = ThirdOrder.of(self.query) if self.mode == "chain" else None
        return self._third

    def third_arb(self) -> bool:
        """Whether the re-check uses the third-order form: only for networks of at most
        :data:`THIRD_ARB_NEURONS` hidden neurons.  Measured per box: 1.7 ms for the
        cart-pole's 8, 34 ms for the quadrotor's 128 (against about 3 ms for the arb
        second-order form); allowed there, the quadrotor's re-check needed 67 723 boxes
        instead of 129 989 but took 988 s instead of 685 s: splitting is cheaper."""
        if self.third() is None:
            return False
        hidden = sum(layer.weights.shape[0] for layer in self.factor.network.layers[:-1])
        return hidden <= THIRD_ARB_NEURONS

    def third_bound(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
                    tau: np.ndarray) -> np.ndarray:
        """``(B,)`` upper bounds of ``G`` on the boxes by the third-order form: the quadratic
        model at ``c`` with the point Hessian ``G''(c)`` maximised over the box (separable and
        dual bounds), plus ``R3 >= sup G'''(xi)[d, d, d] / 6`` (:mod:`.third_order`);
        ``inf`` where it does not apply."""
        test = self.third()
        if test is None or not len(lo):
            return np.full(len(lo), np.inf)
        parts, bad, _ = self._chain_parts(c, c, c)
        v, g, H = self._combine(parts, tau)
        q = quadratic_bound(v[1], g[0], g[1], lo, hi, c,
                            scaled_lambdas(*H, box_scales(lo, hi)))
        q = np.fmin(q, qp_bound(v[1], g[0], g[1], H[0], H[1], lo, hi, c))
        with np.errstate(all="ignore"):
            ub = iv.add(iv.const(q), iv.const(test.remainder(lo, hi, c, tau)))[1]
        return np.where(bad | np.isnan(ub), np.inf, ub)

    @staticmethod
    def _value(parts, tau):
        """``G(c) = goal - sum_j tau_j c_j`` at the expansion points, from the parts."""
        v = parts[0][0]
        for j, part in enumerate(parts[1:]):
            v = iv.sub(v, iv.mul(iv.const(tau[:, j]), part[0]))
        return v

    def _combine(self, parts, tau):
        """``(v, g, H)`` of ``G = goal - sum_j tau_j c_j`` from the per-function parts."""
        v, (_, g, H) = self._value(parts, tau), parts[0]
        for j, (_, cg, cH) in enumerate(parts[1:]):
            t = iv.const(tau[:, j])
            g = iv.sub(g, iv.mul((t[0][:, None], t[1][:, None]), cg))
            H = iv.sub(H, iv.mul((t[0][:, None, None], t[1][:, None, None]), cH))
        return v, g, H

    def _again(self, lo, hi, c, ub, tau, x1, parts, lam):
        """``ub`` lowered by the bound at the second expansion point ``x1`` (same ``tau``)."""
        moved = np.any(x1 != c, axis=1) & ~(ub < 0)
        if moved.any():
            k = np.flatnonzero(moved)
            if self.mode == "split":    # its Hessian is taken at u(x0): redo it all
                ub2 = self._bound_at(lo[k], hi[k], x1[k], tau[k])[0]
            else:                       # the box terms (and lam) stay; value and slope at x1
                sub = [[tuple(a[k] for a in pair) for pair in part] for part in parts]
                ub2 = self._finish(self._at_points(x1[k], sub), lo[k], hi[k], x1[k],
                                   tau[k], lam[k])[0]
            ub[k] = np.where(np.isfinite(ub[k]), np.fmin(ub[k], ub2), ub[k])
        return ub

    def _at_points(self, x, parts):
        """``parts`` with the values and gradients of every function taken at the points
        ``x`` (plain and chain modes)."""
        out = [list(p) for p in parts]
        if self.mode == "plain":
            outs = self.program.interval([x.T], [x.T])
        else:
            (ulo, uhi), Jx = self.factor.enclose(x, x)
            outs = self.program.interval([x.T, ulo.T], [x.T, uhi.T])
        for f in range(len(self.kinds) + 1):
            k = 0 if f == 0 else self.head + 3 * (f - 1)
            out[f][0] = (outs[k][0][0], outs[k][1][0])
            out[f][1] = (outs[k + 1][0].T, outs[k + 1][1].T)
        if self.mode == "chain":
            gu = (outs[3][0].T, outs[3][1].T)
            for q in range(self.m):
                out[0][1] = iv.add(out[0][1], iv.mul((gu[0][:, q, None], gu[1][:, q, None]),
                                                     (Jx[0][:, q], Jx[1][:, q])))
        return out

    def _bound_at(self, lo, hi, c, tau, shifts=None):
        """``(ub, tau, x1, (parts, lam))`` of the expansion at the points ``c`` of the boxes
        (``x1``: the next expansion point, ``parts``: the function data, ``lam``: the
        certified curvatures of :meth:`_finish`, which depend on the box and ``tau`` only)."""
        B = len(lo)
        Ju, bad = None, np.zeros(B, bool)
        if self.mode == "chain":
            return self._bound_chain(lo, hi, c, tau, shifts)
        if self.factor is None:
            X = ([np.concatenate([lo, c]).T], [np.concatenate([hi, c]).T])
        else:   # columns: (box, u(c)) for the Hessian, (c, u(c)), (box, U(box)) for du
            (Ulo, Uhi), Ju, bad = self.factor.enclose(lo, hi, jumps=True)
            (uclo, uchi), _ = self.factor.enclose(c, c, jacobian=False)
            X = ([np.concatenate([lo, c, lo]).T, np.concatenate([uclo, uclo, Ulo]).T],
                 [np.concatenate([hi, c, hi]).T, np.concatenate([uchi, uchi, Uhi]).T])
        outs, kink = self.program.interval_kinks(*X)
        parts = self._parts(outs, B, lo, hi, c, Ju)
        ub, tau, x1, lam = self._finish(parts, lo, hi, c, tau, shifts=shifts)
        bad |= kink.reshape(-1, B).any(axis=0)
        return np.where(bad, np.inf, ub), tau, x1, (parts, lam)

    def _bound_chain(self, lo, hi, c, tau, shifts=None):
        """The factored goal ``g(x, u(x))`` with the network's Hessian in matrix form
        (:mod:`.network_hessian`): on the box ``H = g_xx + g_xu Ju + (g_xu Ju)^T +
        Ju^T g_uu Ju + sum_k g_uk Tu_k`` (every term over ``(box, U(box))``), and at the centre
        ``grad = g_x + Ju^T g_u``."""
        parts, bad, _ = self._chain_parts(lo, hi, c)
        ub, tau, x1, lam = self._finish(parts, lo, hi, c, tau, shifts=shifts)
        return np.where(bad, np.inf, ub), tau, x1, (parts, lam)

    def _chain_parts(self, lo, hi, c):
        """``(parts, kink, (naive, J))`` of :meth:`_bound_chain`, with the naive upper bound
        ``goal_xu(B, U(B))`` and the total gradient ``J = g_x + Ju^T g_u`` over the boxes."""
        B, n, m = len(lo), self.n, self.m
        U, Ju, Tu, y_kink = network_hessian.enclose2(self.factor, lo, hi)
        (uc_lo, uc_hi), Jc = self.factor.enclose(c, c)
        outs, kink = self.program.interval_kinks(
            [np.concatenate([lo, c]).T, np.concatenate([U[0], uc_lo]).T],
            [np.concatenate([hi, c]).T, np.concatenate([U[1], uc_hi]).T])
        parts = self._parts_plain(outs, B)
        col = lambda pair, a, b: (pair[0][:, a:b].T, pair[1][:, a:b].T)   # noqa: E731
        gu_c, gu_b = col(outs[3], B, 2 * B), col(outs[3], 0, B)            # (B, m)
        gxu = col(outs[4], 0, B)
        gxu = (gxu[0].reshape(B, m, n), gxu[1].reshape(B, m, n))            # [b, k, i]
        guu = col(outs[5], 0, B)
        guu = (guu[0].reshape(B, m, m), guu[1].reshape(B, m, m))
        grad = parts[0][1]
        H = parts[0][2]
        for k in range(m):
            gk = (gu_c[0][:, k, None], gu_c[1][:, k, None])
            grad = iv.add(grad, iv.mul(gk, (Jc[0][:, k], Jc[1][:, k])))
            # g_xu Ju + its transpose: entry (i, j) = sum_k gxu[k, i] Ju[k, j] + (i <-> j)
            a = (gxu[0][:, k, :, None], gxu[1][:, k, :, None])
            b = (Ju[0][:, k, None, :], Ju[1][:, k, None, :])
            P = iv.mul(a, b)
            H = iv.add(H, iv.add(P, (np.swapaxes(P[0], 1, 2), np.swapaxes(P[1], 1, 2))))
            for q in range(m):
                w = iv.mul((guu[0][:, k, q, None, None], guu[1][:, k, q, None, None]),
                           iv.mul((Ju[0][:, k, :, None], Ju[1][:, k, :, None]),
                                  (Ju[0][:, q, None, :], Ju[1][:, q, None, :])))
                H = iv.add(H, w)
            gb = (gu_b[0][:, k, None, None], gu_b[1][:, k, None, None])
            H = iv.add(H, iv.mul(gb, (Tu[0][:, k], Tu[1][:, k])))
        parts[0] = [parts[0][0], grad, H]
        J = col(outs[1], 0, B)
        for k in range(m):
            J = iv.add(J, iv.mul((gu_b[0][:, k, None], gu_b[1][:, k, None]),
                                 (Ju[0][:, k], Ju[1][:, k])))
        return parts, kink.reshape(-1, B).any(axis=0) | y_kink, (outs[0][1][0, :B], J)

    def _parts_plain(self, outs, B: int):
        """``(value, grad, Hessian)`` per function from 2B columns: the Hessian from the
        box columns ``[0, B)``, value and gradient from the centre columns ``[B, 2B)``."""
        n, parts = self.n, []
        for f in range(len(self.kinds) + 1):
            k = 0 if f == 0 else self.head + 3 * (f - 1)
            (vlo, vhi), (glo, ghi), (hlo, hhi) = outs[k: k + 3]
            parts.append([(vlo[0, B:], vhi[0, B:]), (glo[:, B:].T, ghi[:, B:].T),
                          (hlo[:, :B].T.reshape(B, n, n), hhi[:, :B].T.reshape(B, n, n))])
        return parts

    def _finish(self, parts, lo, hi, c, tau=None, lam=None, shifts=None):
        """``(ub, tau, x1, lam)``: the multipliers (chosen when ``tau`` is None), the quadratic
        bound of ``G = goal - sum tau_j c_j`` expanded at ``c`` with the curvatures ``lam``
        (:func:`scaled_lambdas` of ``G``'s box Hessian, computed when None), and the float
        Newton point ``x1 = c - Hc^-1 g`` of ``G``'s model clamped into the box (``c`` where
        the model's Hessian centre is not negative definite; only computed with ``lam``).
        ``shifts`` (``(B, n)``, optional) gets the dual bound's shifts where it ran (hints
        for the arb re-check)."""
        if tau is None:
            tau = choose_multipliers(self.kinds, parts, lo - c, hi - c)
        again = lam is not None
        v, g, H = self._combine(parts, tau)
        if not again:
            lam = scaled_lambdas(*H, box_scales(lo, hi))
        ub = quadratic_bound(v[1], g[0], g[1], lo, hi, c, lam)
        # the dual (Shor) bound of the same model where the separable one does not prove but
        # came close: G(c) < 0 and the bound above G(c) by less than 2 |G(c)| (measured on
        # the quadrotor's band query: all 5 319 boxes it proved, in 79 % of the evaluations)
        k = np.flatnonzero(~(ub < 0) & (v[1] < 0) & (ub < -QP_GATE * v[1]))
        if len(k):
            D = default_shifts(g[0][k], g[1][k], H[0][k], H[1][k], lo[k], hi[k], c[k])
            ub2 = qp_bound(v[1][k], g[0][k], g[1][k], H[0][k], H[1][k], lo[k], hi[k], c[k], D)
            ub[k] = np.fmin(ub[k], ub2)
            if shifts is not None:
                shifts[k] = D
        return ub, tau, (c if again else _newton(g, H, lo, hi, c)), lam

    # -- arb (the re-check) -----------------------------------------------------------------
    def triage(self, lo: np.ndarray, hi: np.ndarray, second: bool = True):
        """Float hints for the arb re-check, for many boxes at once: ``(ub_c, ub_x1, tau,
        x1, ub_3, D_c, D_x1)``, the float bounds expanded at the centre and at the second
        point ``x1`` (as in :meth:`bound`; ``inf`` where not computed; without ``second``,
        ``-inf`` wherever :meth:`bound` would compute it: "try it in arb"), the multipliers,
        ``x1``, the third-order bound (:meth:`_third_where`, where neither of the first two
        proves) and the dual bound's shifts at both points (NaN where it did not run)."""
        c = 0.5 * (lo + hi)
        shifts_c, shifts_x1 = np.full(lo.shape, np.nan), np.full(lo.shape, np.nan)
        with np.errstate(all="ignore"):
            ub, tau, x1, (parts, lam) = self._bound_at(lo, hi, c, None, shifts_c)
            ub2 = np.full(len(lo), np.inf)
            moved = np.any(x1 != c, axis=1) & ~(ub < 0) & np.isfinite(ub)
            if moved.any() and not second:
                ub2[moved] = -np.inf
            elif moved.any():
                k = np.flatnonzero(moved)
                D = np.full((len(k), lo.shape[1]), np.nan)
                if self.mode == "split":
                    ub2[k] = self._bound_at(lo[k], hi[k], x1[k], tau[k], D)[0]
                else:
                    sub = [[tuple(a[k] for a in pair) for pair in part] for part in parts]
                    ub2[k] = self._finish(self._at_points(x1[k], sub), lo[k], hi[k], x1[k],
                                          tau[k], lam[k], D)[0]
                shifts_x1[k] = D
            ub3 = np.full(len(lo), np.inf)
            if self.mode == "chain" and second and self.third_arb():
                ub3 = self._third_where(lo, hi, c, np.fmin(ub, ub2), tau, parts)
        return ub, ub2, tau, x1, ub3, shifts_c, shifts_x1

    def hints(self, lo: np.ndarray, hi: np.ndarray) -> list[tuple]:
        """Per box ``(tau, x1, D_c, D_x1)``: the float path's multipliers, second expansion
        point and dual shifts, for many boxes at once (see :meth:`triage`)."""
        _, _, tau, x1, _, Dc, Dx = self.triage(lo, hi, second=False)
        return list(zip(tau, x1, Dc, Dx))

    def arb(self):
        """The arb form of the test (:class:`.second_order_arb.SecondOrderArb`), built once."""
        if not hasattr(self, "_arb"):
            from .second_order_arb import SecondOrderArb
            self._arb = SecondOrderArb(self)
        return self._arb

    def proves_arb(self, lo: np.ndarray, hi: np.ndarray, hint=None,
                   points: tuple[str, ...] = ("c", "x1", "third")) -> bool:
        """Whether the test proves ``goal < 0`` on ``box ∩ region`` in arb arithmetic, at the
        centre and/or (``points``) at the float path's second expansion point, or by the
        third-order form (``"third"``), with the float path's multipliers (``hint = (tau,
        x1, D_c, D_x1)``, from :meth:`hints`; any multipliers are sound, only the arb bound
        decides)."""
        c = 0.5 * (lo + hi)
        hint = hint if hint is not None else self.hints(lo[None], hi[None])[0]
        tau, x1 = hint[:2]
        Dc, Dx = hint[2:] if len(hint) == 4 else (None, None)
        pts = [(c, Dc)] if "c" in points else []
        x1 = np.asarray(x1, float).reshape(-1)
        if "x1" in points and x1.shape == c.shape and np.any(x1 != c):
            pts.append((x1, Dx))            # checked to lie in the box by the arb test
        if pts and self.arb().proves(lo, hi, pts, tau):
            return True
        return "third" in points and self.third_arb() and self.arb().proves_third(lo, hi, tau)


def _newton(g, H, lo, hi, c) -> np.ndarray:
    """``clip(c - Hc^-1 gc, lo, hi)`` improved by :data:`SWEEPS` sweeps of coordinate ascent
    on the model ``gc d + d^T Hc d / 2`` over the box, where the float centre ``Hc`` of ``H``
    is negative definite (else ``c``); only an expansion point, so float is fine."""
    with np.errstate(all="ignore"):
        Hc = 0.5 * (H[0] + H[1])
        gc = 0.5 * (g[0] + g[1])
        ok = np.all(np.isfinite(Hc), axis=(1, 2)) & np.all(np.isfinite(gc), axis=1)
        Hc = np.where(ok[:, None, None], 0.5 * (Hc + np.swapaxes(Hc, 1, 2)), -np.eye(Hc.shape[1]))
        # negative definite with a condition number below ~1e12 (found by review: a
        # rank-1 -Hc whose top eigenvalue came out as a tiny negative number made the
        # solve below raise "Singular matrix")
        size = np.sqrt(np.sum(Hc * Hc, axis=(1, 2)))
        ok &= np.linalg.eigvalsh(Hc)[:, -1] < -1e-12 * size
        Hc = np.where(ok[:, None, None], Hc, -np.eye(Hc.shape[1]))
        gc = np.where(ok[:, None], gc, 0.0)
        try:
            step = np.linalg.solve(Hc, gc[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:       # only an expansion point: the centres then
            return c.copy()
        x1 = np.clip(c - step, lo, hi)
        # then coordinate ascent on the concave model, towards its maximiser on the box
        # (where the bound is tight: there the model's slope points out of the box)
        diag = np.einsum("bii->bi", Hc)
        for _ in range(SWEEPS):
            for i in range(x1.shape[1]):
                slope = gc[:, i] + np.einsum("bj,bj->b", Hc[:, i], x1 - c)
                x1[:, i] = np.clip(x1[:, i] - slope / diag[:, i], lo[:, i], hi[:, i])
    return np.where(ok[:, None] & np.all(np.isfinite(x1), axis=1)[:, None], x1, c)
