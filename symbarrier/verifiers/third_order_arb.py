"""The third-order remainder bound of :mod:`.third_order` in arb balls, one box (the re-check).

The same math: the degree-3 Taylor polynomial in ``dx`` of the network output with ball
coefficients valid for every ``xi`` of the box (``arb_mat`` layer products, per-neuron
rules ``a1 = s1 L``, ``a2 = s1 Q + s2 L^2``, ``a3 = s1 C + 2 s2 L Q + s3 L^3`` with ``s_k =
tanh^(k) / k!`` as exact ranges of polynomials in ``t = tanh z0``: ends and turning
points), the plant's and the constraints' third derivatives from their programs
(:class:`~symbarrier.graph.arb_eval.ArbEval`, with the kink tests of every output), the
plant's box enclosure met with its centred form around the box midpoint (the network's
``u0, c1, c2`` at the point, the slope program on the box), and ``R3 = sum_t C_t d^t`` over
the cubic monomials of ``d in box - c``.  Nothing is taken from floats but the box, its
midpoint, the expansion point and the multipliers (exact doubles).  About 0.1 s per box on
the 6-64-64-2 quadrotor network; the upper end agrees with the float bound to ~1e-7.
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
        self.y_eval = ArbEval.of(test.factor._y_program(), checks="kinks")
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

    def _powers(self, L: list):
        """The monomial coefficients of ``(L . dx)^2`` and ``(L . dx)^3``."""
        sq = [fast.sq(L[i]) if i == j else 2 * fast.mul(L[i], L[j]) for i, j in self.pairs]
        cube = []
        for t, (i, j, k) in enumerate(self.triples):
            kind = self.kind[t]
            if kind == 0:
                cube.append(_cube(L[i]))
            elif kind == 1:
                cube.append(3 * fast.mul(fast.sq(L[self.rep[t]]), L[self.oth[t]]))
            else:
                cube.append(6 * fast.mul(fast.mul(L[i], L[j]), L[k]))
        return sq, cube

    def network_taylor(self, x: list):
        """``(u0, c1, c2, c3, bad)``: lists of balls (per output) of the Taylor coefficients of
        ``u(xi + dx)`` for every ``xi`` in the balls ``x``; ``bad``: a kink of ``y`` may lie
        there."""
        n, net = len(x), self.net
        (y, dy), bad = self.y_eval([x])
        q, gain = len(net.in_gain), net.in_gain
        v = [(y[j] - net.in_offset[j]) * gain[j] for j in range(q)]
        c1 = arb_mat([[dy[i * q + j] * gain[j] for i in range(n)] for j in range(q)])
        c2 = c3 = None
        for W, b, act in net.layers:
            zc = W * arb_mat([[a] for a in v])
            L, Q = W * c1, None if c2 is None else W * c2
            C = None if c3 is None else W * c3
            v, r1, r2, r3 = [], [], [], []
            for r in range(len(b)):
                a, s1 = act.arb(zc[r, 0] + b[r])
                v.append(a)
                Lr = [L[r, i] for i in range(n)]
                r1.append([fast.mul(s1, e) for e in Lr])
                row2 = [_ZERO] * len(self.pairs)
                row3 = [_ZERO] * len(self.triples)
                if act.name == "tanh":
                    s2, s3 = tanh_taylor_arb(a)
                    sq, cube = self._powers(Lr)
                    row2 = [fast.mul(s2, e) for e in sq]
                    row3 = [fast.mul(s3, e) for e in cube]
                    if Q is not None:
                        for t, split in enumerate(self.splits):
                            lq = sum((fast.mul(Lr[e], Q[r, p]) for e, p in split), _ZERO)
                            row3[t] = row3[t] + 2 * fast.mul(s2, lq)
                if Q is not None:
                    row2 = [row2[p] + fast.mul(s1, Q[r, p]) for p in range(len(row2))]
                if C is not None:
                    row3 = [row3[t] + fast.mul(s1, C[r, t]) for t in range(len(row3))]
                r2.append(row2)
                r3.append(row3)
            c1, c2, c3 = arb_mat(r1), arb_mat(r2), arb_mat(r3)
        og, oo = net.out_gain, net.out_offset
        rows = lambda M, k: [M[k, i] * og[k] for i in range(M.ncols())]   # noqa: E731
        u0 = [v[k] * og[k] + oo[k] for k in range(len(v))]
        return (u0, [rows(c1, k) for k in range(len(v))], [rows(c2, k) for k in range(len(v))],
                [rows(c3, k) for k in range(len(v))], bad)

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
