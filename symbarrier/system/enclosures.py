"""Structure-aware enclosures of a dense network controller and of its Jacobian.

A network ``u = h(y)`` with ``y = g(x)`` is bounded layer by layer in matrix form instead of
through its scalar SX graph: for a layer ``z = W v + b`` over interval vectors ``v``,

    lo_z = W+ lo_v + W- hi_v + b,   hi_z = W+ hi_v + W- lo_v + b,

widened by ``2 (q + 2) u (|W| max(|lo_v|, |hi_v|) + |b|)`` (``u = 2^-53``, ``q`` the row
length: the floating-point dot-product bound, doubled to cover the rounding of the bound),
plus ``2 (q + 1) 2^-1074`` for products that underflow, and one ulp outward.  Activations
and their derivatives are enclosed by the ``interval`` and ``derivative`` forms of their row
in :mod:`symbarrier.system.activations` (e.g. ``tanh' = 1 - tanh^2 ∈ [0, 1]``,
``relu' ∈ [0, 1]`` where ``z`` straddles 0, the generalised gradient).  The Jacobian
follows the chain rule ``dz/dx = W dv/dx`` with the same affine rule (no offset) and
``da/dx = act'(z) * dz/dx`` elementwise.  Every enclosure contains the real values, so a
query bounded through it is as sound as the scalar-graph evaluation, and much faster for
wide layers (one BLAS product per layer instead of one graph node per weight).

Mean-value form.  The verifiers use ``du/dx`` in ``g(c) + J(X) (X - c)``, which needs ``u``
continuous on the box.  Every activation of the table is continuous and locally Lipschitz
(relu = ``fmax(z, 0)`` has a kink at 0, not a jump), and the enclosure above contains the
Clarke generalized Jacobian there (``relu' ∈ [0, 1]``, products of enclosures by the chain
rule), so by Lebourg's mean value theorem the form stays valid through the network.  The
network inputs ``y(x)`` are arbitrary model expressions: :meth:`NetworkFactor.enclose` with
``jumps=True`` reports per box whether a discontinuity of ``y`` may lie in it (the jump
tests of :mod:`symbarrier.graph.continuity`), and the verifiers then use the naive bound.
A row marked ``smooth="jump"`` (none is today) makes every box report a possible jump.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import interval as iv
from ..graph.program import compile_function
from ..interval._base import SUBNORMAL, rd, ru
from .activations import ACTIVATIONS
from .network import Network

U = 2.0 ** -53


@dataclass(frozen=True, eq=False)
class NetworkFactor:
    """``u = network(y(x))``: the controller part of a closed loop, kept as matrices."""

    network: Network
    x: ca.SX
    y_sx: ca.SX
    _cache: dict = field(default_factory=dict, repr=False)

    def _y_program(self):
        if "y" not in self._cache:
            n = int(self.x.numel())
            jac = ca.vertcat(*[ca.jtimes(self.y_sx, self.x, ca.DM.eye(n)[:, i])
                               for i in range(n)])
            self._cache["y"] = compile_function(ca.Function("y", [self.x], [self.y_sx, jac]))
            self._cache["y_point"] = ca.Function("y_point", [self.x], [self.y_sx])
        return self._cache["y"]

    def point(self, X: np.ndarray) -> np.ndarray:
        """``u`` at points ``X`` ``(B, n)`` in floating point; returns ``(B, m)``."""
        self._y_program()
        Y = np.asarray(self._cache["y_point"](X.T)).reshape(-1, len(X)).T
        return self.network.forward(Y)

    def enclose(self, lo: np.ndarray, hi: np.ndarray, jacobian: bool = True,
                jumps: bool = False):
        """Intervals of ``u`` ``(B, m)`` and, if asked, ``du/dx`` ``(B, m, n)`` over boxes;
        with ``jumps`` also ``(B,)`` "a discontinuity of ``u`` may lie in the box" (in the
        network inputs ``y(x)``, or anywhere for an activation marked discontinuous)."""
        ((ylo, yhi), (jlo, jhi)), jump = self._y_program().interval_jumps([lo.T], [hi.T])
        B, n = lo.shape
        net = self.network
        v = iv.mul(iv.sub((ylo.T, yhi.T), iv.const(net.input_offset)),
                   iv.const(net.input_gain))
        J = None
        if jacobian:   # dy/dx rows are stacked per state: (n*q, B) -> (B, q, n)
            q = len(net.inputs)
            J = (jlo.reshape(n, q, B).transpose(2, 1, 0), jhi.reshape(n, q, B).transpose(2, 1, 0))
            J = iv.mul(J, iv.const(net.input_gain[None, :, None]))
        for layer in net.layers:
            act = ACTIVATIONS[layer.activation]
            z = affine(layer.weights, layer.bias, v)
            v = act.interval(z)
            if jacobian:
                Jz = affine_jacobian(layer.weights, J)
                d = act.derivative(z, v)
                J = iv.mul((d[0][:, :, None], d[1][:, :, None]), Jz)
            if jumps and not act.continuous:
                jump = np.ones(B, bool)
        u = iv.add(iv.mul(v, iv.const(net.output_gain)), iv.const(net.output_offset))
        if jacobian:
            J = iv.mul(J, iv.const(net.output_gain[None, :, None]))
        return (u, J, jump) if jumps else (u, J)


_SPLITS: dict[int, tuple] = {}


def _split(W: np.ndarray):
    """``(W^T, |W|^T, row sums of |W|)``, cached per weight matrix (reused every pass)."""
    key = id(W)
    hit = _SPLITS.get(key)
    if hit is None or hit[0] is not W:
        A = np.abs(W)
        hit = (W, np.ascontiguousarray(W.T), np.ascontiguousarray(A.T), A.sum(axis=1))
        if len(_SPLITS) > 64:
            _SPLITS.clear()
        _SPLITS[key] = hit
    return hit[1:]


def affine(W: np.ndarray, b: np.ndarray, v) -> tuple[np.ndarray, np.ndarray]:
    """Enclosure of ``W v + b`` for interval rows ``v`` ``(B, q)``, in midpoint-radius form.

    ``c = fl((lo + hi) / 2)``, ``r = max(hi - c, c - lo)`` rounded up, so ``[c - r, c + r]``
    contains ``[lo, hi]``; then ``W v + b ⊂ W c + b ± |W| r``.  The two products and the sum
    with ``b`` carry at most ``gamma (|W| (|c| + r) + |b|)`` rounding error with
    ``gamma = 2 (q + 2) u``, bounded by ``gamma (max_j (|c_j| + r_j) rowsum|W| + |b|)``.
    """
    lo_v, hi_v = v
    WT, AT, rowsum = _split(W)
    with np.errstate(invalid="ignore", over="ignore"):
        c = 0.5 * (lo_v + hi_v)
        r = np.maximum(ru(hi_v - c), ru(c - lo_v))
        zc = c @ WT + b
        zr = r @ AT
        big = np.max(np.abs(c) + r, axis=1, keepdims=True)
        # + an absolute term for products/sums that underflow (< 2^-1074 each)
        err = 2 * (W.shape[1] + 2) * U * (big * rowsum + np.abs(b)) \
            + 2 * (W.shape[1] + 1) * SUBNORMAL
        lo = zc - zr - err
        hi = zc + zr + err
    bad = ~np.isfinite(c).all(axis=1, keepdims=True) | ~np.isfinite(r).all(axis=1, keepdims=True)
    lo = np.where(np.isnan(lo) | bad, -np.inf, lo)
    hi = np.where(np.isnan(hi) | bad, np.inf, hi)
    return rd(lo), ru(hi)   # the last subtraction/addition rounded: one ulp outward


def affine_jacobian(W: np.ndarray, J):
    """Enclosure of ``W J`` for interval matrices ``J`` ``(B, q, n)`` -> ``(B, k, n)``."""
    lo, hi = J
    B, q, n = lo.shape
    flat = (lo.transpose(0, 2, 1).reshape(B * n, q), hi.transpose(0, 2, 1).reshape(B * n, q))
    zl, zh = affine(W, np.zeros(W.shape[0]), flat)
    k = W.shape[0]
    return zl.reshape(B, n, k).transpose(0, 2, 1), zh.reshape(B, n, k).transpose(0, 2, 1)
