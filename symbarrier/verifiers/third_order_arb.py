"""The third-order remainder bound of :mod:`.third_order` in arb balls, one box (the re-check).

The same math: the degree-3 Taylor polynomial in ``dx`` of the network output with ball
coefficients valid for every ``xi`` of the box (per-neuron rules ``a1 = s1 L``, ``a2 = s1 Q
+ s2 L^2``, ``a3 = s1 C + 2 s2 L Q + s3 L^3`` with ``s_k = tanh^(k) / k!`` as exact ranges
of polynomials in ``t = tanh z0``: ends and turning points), the plant's and the
constraints' third derivatives from their programs
(:class:`~symbarrier.graph.arb_eval.ArbEval`, with the kink tests of every output), the
plant's box enclosure met with its centred form around the box midpoint (the network's
``u0, c1, c2`` at the point, the slope program on the box), and ``R3 = sum_t C_t d^t`` over
the cubic monomials of ``d in box - c``.  Nothing is taken from floats but the box, its
midpoint, the expansion point and the multipliers (exact doubles).

The network's ``c2, c3`` are summed over the neurons by each output's adjoint
(:meth:`ThirdOrderArb.network_taylor`, ``arb_mat`` products) instead of carried neuron by
neuron as the float path does: the same sums in another order, so the two bounds differ by
rounding and dependency only (measured arb / float R3 on random networks: 0.99-1.01 on
boxes of half width 1e-3, 0.84-1.44 at 0.1; 1.000-1.007 on the benchmarks' boxes).  Cost
per box, measured on a shared machine: 1.7 ms on the cart-pole's network (1.8 ms neuron by
neuron; its re-check 16.5 -> 15.6 s, mean of two runs each), 34 ms on the 6-64-64-2
quadrotor's (108 ms), of which the plant's programs take about half; so the re-check uses
it up to :data:`~.second_order.THIRD_ARB_NEURONS` hidden neurons only.
"""

from __future__ import annotations

import numpy as np
from flint import arb, arb_mat

from ..graph.arb_eval import ArbEval
from ..interval import _arb_fast as fast
from ..interval import rigorous as rg
from ..system.enclosures_arb import NetworkArb
from .second_order_arb import _tanh_dd

_ZERO = arb(0)
_S3_TURN = (arb(2) / 3).sqrt()


def _cube(a: arb) -> arb:
    """``a^3`` from the ends (increasing)."""
    if a.rel_accuracy_bits() > fast.ACCURATE or not a.is_finite():
        return a * a * a
    lo, hi = a.lower(), a.upper()
    return (lo * lo * lo).lower().union((hi * hi * hi).upper())


def _s3x6(t: arb) -> arb:
    """``6 s3 = -6 t^4 + 8 t^2 - 2`` over the ball ``t``: the hull at the ends, with -2
    where ``t = 0`` and 2/3 where ``t = +-sqrt(2/3)`` (its turning points) may lie in it."""
    if not t.is_finite():
        return arb(-2).union(arb(2) / 3)   # its range over [-1, 1], where tanh lies
    lo, hi = t.lower(), t.upper()
    p = lambda s: (-6 * s * s + 8) * s * s - 2     # noqa: E731
    out = p(lo).union(p(hi))
    if lo <= 0 <= hi:
        out = out.union(arb(-2))
    if (lo <= _S3_TURN.upper() and hi >= _S3_TURN.lower()) or \
            (lo <= (-_S3_TURN).upper() and hi >= (-_S3_TURN).lower()):
        out = out.union(arb(2) / 3)
    return out


def _meet(a: arb, b: arb) -> arb:
    """The intersection of two enclosures of the same value (``nan`` if they are disjoint,
    which two valid enclosures never are)."""
    if not a.is_finite():
        return b
    if not b.is_finite():
        return a
    return a.intersection(b) if a.overlaps(b) else arb("nan")


def tanh_taylor_arb(t: arb) -> tuple[arb, arb]:
    """``(s2, s3) = (tanh'' / 2, tanh''' / 6)`` over the ball ``t`` of ``tanh z``."""
    return _tanh_dd(t) / 2, _s3x6(t) / 6


class ThirdOrderArb:
    """The arb form of one :class:`~.third_order.ThirdOrder` bound (module docstring)."""

    def __init__(self, test) -> None:          # a third_order.ThirdOrder
        self.t = test
        self.net = NetworkArb(test.factor)
        self.plant = ArbEval.of(test.plant, [1])                  # at the midpoint
        self.slope = ArbEval.of(test.plant_slope, [1, 2], checks="kinks")   # on the box
        self.cons = None if test.cons is None else ArbEval.of(
            test.cons, [2 * s + 1 for s in range(len(test.active))], checks="kinks")
        mono = test.mono
        self.pairs, self.triples = mono.pairs, mono.triples
        pos = {p: k for k, p in enumerate(self.pairs)}
        self.kind = mono.kind.tolist()
        self.rep, self.oth, self.splits = [], [], []
        for i, j, k in self.triples:            # (repeated, other) of two equal; L Q splits
            self.rep.append(i if i == j else k)
            self.oth.append(k if i == j else i)
            split = []
            for e in sorted({i, j, k}):
                rest = [i, j, k]
                rest.remove(e)
                split.append((e, pos[tuple(rest)]))
            self.splits.append(split)
        self.fact = [arb(float(f)) for f in mono.fact]
        self.pos = pos
        self.pf = [1 if i == j else 2 for i, j in self.pairs]      # (L dx)^2: L_i^2, 2 L_i L_j
        self.mult = [(1, 3, 6)[k] for k in self.kind]               # (L dx)^3 by the kind

    def network_taylor(self, x: list):
        """``(u0, c1, c2, c3, bad)``: lists of balls (per output) of the Taylor coefficients of
        ``u(xi + dx)`` for every ``xi`` in the balls ``x``; ``bad``: a kink of ``y`` may lie
        there.  Forward: per layer the linear and quadratic coefficients ``L = W J``, ``Q =
        W a2`` of ``z`` and the products ``P_r = L_ri L_rj``; backward, per output ``k``,
        its adjoint ``abar`` (``gain_k e_k`` at the top, ``W^T (s1 abar)`` below) collects

            c2 = sum_l (abar s2)^T P f,    c3_t = sum_l m_t (V3^T P)[i, jk] + sum_{e, p in t}
            (V2^T Q)[e, p],    V3 = diag(abar s3) L,  V2 = diag(2 abar s2) L

        (``f``: 1 on squares, 2 off them; ``m_t``: 1, 3, 6 by the triple's kind): the same
        sums as the forward recursion ``a3 = s1 C + 2 s2 L Q + s3 L^3`` taken neuron by
        neuron, with ``arb_mat`` products for the sums over neurons."""
        n, net = len(x), self.net
        v, J, bad = net.inputs(x, kinks=True)
        a2, tape, last = None, [], len(net.layers) - 1
        for depth, ((W, _, act), bias, WT) in enumerate(zip(net.layers, net.bias_cols,
                                                            net.transposed)):
            zs = (W * arb_mat([[a] for a in v]) + bias).entries()
            Lm = W * J
            Qm = None if a2 is None else W * a2
            if act.name == "linear":
                v, J, a2 = zs, Lm, Qm
                tape.append((WT, None))
                continue
            L = Lm.tolist()
            pairs = [act.arb(z) for z in zs]
            v, s1 = [a for a, _ in pairs], [d for _, d in pairs]
            s23 = [tanh_taylor_arb(a) for a in v]
            P = [[fast.sq(row[i]) if i == j else row[i] * row[j] for i, j in self.pairs]
                 for row in L]
            J = arb_mat([[fast.mul(d, e) for e in row] for d, row in zip(s1, L)])
            if depth < last:        # a2 = s1 Q + s2 (L dx)^2, for the next layer's Q
                Qr = Qm.tolist() if Qm is not None else [[_ZERO] * len(self.pairs)] * len(L)
                a2 = arb_mat([[s2 * (p * f) + d * qq for p, f, qq in zip(Prow, self.pf, Qrow)]
                              for d, (s2, _), Prow, Qrow in zip(s1, s23, P, Qr)])
            tape.append((WT, (Lm, L, arb_mat(P), Qm, s1, s23)))
        og, oo = net.out_gain, net.out_offset
        m = len(v)
        u0 = [v[k] * og[k] + oo[k] for k in range(m)]
        Jt = J.tolist()
        c1 = [[e * og[k] for e in Jt[k]] for k in range(m)]
        c2, c3 = zip(*(self._output_taylor(tape, k, n) for k in range(m)))
        return u0, c1, list(c2), list(c3), bad

    def _output_taylor(self, tape: list, k: int, n: int):
        """``(c2, c3)`` of output ``k`` by its adjoint (:meth:`network_taylor`; the output
        gain is in ``abar``)."""
        og = self.net.out_gain
        abar = [og[j] if j == k else _ZERO for j in range(len(og))]
        A2 = A3 = B3 = None
        add = lambda acc, M: M if acc is None else acc + M     # noqa: E731
        for WT, data in reversed(tape):
            if data is not None:
                Lm, L, P, Qm, s1, s23 = data
                w2 = [a * s2 for a, (s2, _) in zip(abar, s23)]
                w3 = [a * s3 for a, (_, s3) in zip(abar, s23)]
                A2 = add(A2, arb_mat([w2]) * P)
                V3 = arb_mat([[fast.mul(w, e) for e in row] for w, row in zip(w3, L)])
                A3 = add(A3, V3.transpose() * P)
                if Qm is not None:
                    V2 = arb_mat([[2 * fast.mul(w, e) for e in row] for w, row in zip(w2, L)])
                    B3 = add(B3, V2.transpose() * Qm)
                abar = [d * a for d, a in zip(s1, abar)]
            abar = (WT * arb_mat([[a] for a in abar])).entries()
        npairs = len(self.pairs)
        if A2 is None:
            return [_ZERO] * npairs, [_ZERO] * len(self.triples)
        a2 = A2.entries()
        c2 = [a2[p] * f for p, f in enumerate(self.pf)]
        a3 = A3.tolist()
        b3 = B3.tolist() if B3 is not None else None
        c3 = []
        for t, (i, j, kk) in enumerate(self.triples):
            e = self.mult[t] * a3[i][self.pos[(j, kk)]]
            if b3 is not None:
                e = e + sum((b3[r][p] for r, p in self.splits[t]), _ZERO)
            c3.append(e)
        return c2, c3

    def coefficients(self, box: list, mid: list, tau,
                     meet: bool = True) -> tuple[list, bool]:
        """``(C, bad)``: the 56 cubic Taylor coefficients of ``G`` over the box (balls): the
        plant's third derivatives on the box met with their centred form around the point
        ``mid`` in the box (:meth:`.ThirdOrder.plant_forms`; without ``meet``, the centred
        form alone)."""
        u0, c1, c2, c3, bad = self.network_taylor(box)
        flat = lambda rows: [e for row in rows for e in row]    # noqa: E731
        (D, S), kink = self.slope([box, u0, flat(c1), flat(c2), flat(c3), flat(c3)])
        v0, d1, d2, _, _ = self.network_taylor(mid)
        (Dm,), _ = self.plant([mid, v0, flat(d1), flat(d2), flat(c3)])
        bad = bad or kink
        T, n = len(self.triples), len(box)
        dm = [b - p for b, p in zip(box, mid)]
        cen = [Dm[t] + sum((fast.mul(S[k * T + t], dm[k]) for k in range(n)), _ZERO)
               for t in range(T)]
        D = [_meet(a, b) for a, b in zip(D, cen)] if meet else cen
        if self.cons is not None:
            outs, ckink = self.cons([box])
            bad = bad or ckink
            for slot, j in enumerate(self.t.active):
                t = arb(float(tau[j]))
                D = [g - t * c for g, c in zip(D, outs[slot])]
        return [g / f for g, f in zip(D, self.fact)], bad

    def remainder_arb(self, lo: np.ndarray, hi: np.ndarray, c: np.ndarray, tau) -> arb:
        """An arb ball whose upper end bounds ``sup G'''(xi)[d, d, d] / 6`` over ``xi`` in
        the box ``[lo, hi]`` and ``d`` in ``[lo - c, hi - c]``; ``arb("nan")`` where a kink
        may lie in the box, ``c`` is not in the box, the multipliers are not finite or a
        value is not finite."""
        tau = np.asarray(tau, float).reshape(-1)
        if len(tau) != len(self.t.kinds) or not np.all(np.isfinite(tau)):
            return arb("nan")
        lo, hi, c = (np.asarray(a, float).reshape(-1) for a in (lo, hi, c))
        if not np.all((lo <= c) & (c <= hi)):      # Lagrange's point must stay in the box
            return arb("nan")
        box = [rg.to_arb(a, b) for a, b in zip(lo, hi)]
        mid = [arb(float(v)) for v in 0.5 * (lo + hi)]       # a point of the box
        C, bad = self.coefficients(box, mid, tau)
        if bad:
            return arb("nan")
        d = [(arb(float(a)) - arb(float(m))).union(arb(float(b)) - arb(float(m)))
             for a, b, m in zip(lo, hi, c)]
        total = _ZERO
        for t, (i, j, k) in enumerate(self.triples):
            kind = self.kind[t]
            if kind == 0:
                mono = _cube(d[i])
            elif kind == 1:
                mono = fast.mul(fast.sq(d[self.rep[t]]), d[self.oth[t]])
            else:
                mono = fast.mul(fast.mul(d[i], d[j]), d[k])
            total = total + fast.mul(C[t], mono)
        return total if total.is_finite() else arb("nan")
