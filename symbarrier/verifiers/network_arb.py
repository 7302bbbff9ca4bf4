"""Rigorous (arb) twin of :mod:`symbarrier.verifiers.network_bound`, for ``symbarrier recheck``.

The same layer-by-layer enclosure of ``u = h(y(x))`` and of ``du/dx``, but every quantity is
an ``arb`` ball and every layer product is python-flint's rigorous ``arb_mat``
multiplication, so nothing depends on float rounding.  Derivatives of the activations:
``tanh' = 1 - tanh^2``, ``sigmoid' = s (1 - s)``, ``relu' ∈ {0, 1}`` (``[0, 1]`` where ``z``
contains 0), ``1`` for linear and ``sigmoid(z)`` for softplus.
"""

from __future__ import annotations

from flint import arb, arb_mat

from ..interval import rigorous as rg
from ..system.network import ACTIVATIONS

_UNIT = arb(0.5, 0.5)   # the ball [0, 1]


def _column(values: list) -> arb_mat:
    return arb_mat([[v] for v in values])


def _activation(kind: str, z: arb):
    """``(act(z), act'(z))`` as balls."""
    if kind == "tanh":
        a = rg.tanh(z)
        return a, 1 - a * a
    if kind == "sigmoid":
        a = rg.sigmoid(z)
        return a, a * (1 - a)
    if kind == "relu":
        a = rg.fmax(z, arb(0))
        return a, arb(1) if z > 0 else arb(0) if z < 0 else _UNIT
    if kind == "softplus":
        return rg.log1p(rg.exp(z)), rg.sigmoid(z)
    return z, arb(1)


class NetworkArb:
    """Rigorous enclosures of a :class:`NetworkFactor`'s controller over one box."""

    def __init__(self, factor) -> None:
        net = factor.network
        self.factor, self.net = factor, net
        self.y_program = factor._y_program()
        self.layers = [(arb_mat(L.weights.tolist()), [rg.const(b) for b in L.bias],
                        ACTIVATIONS[L.activation]) for L in net.layers]

    def enclose(self, box: list[tuple[float, float]], jacobian: bool = True,
                jumps: bool = False):
        """``(u, Ju)``: lists of balls ``u[k]`` and ``Ju[k][i]`` (``du_k/dx_i``) over the box;
        with ``jumps`` also whether a discontinuity of ``u`` may lie in the box (only in the
        network inputs ``y(x)``: the activations are continuous)."""
        net, n = self.net, len(box)
        (y, dy), jump = self.y_program.rigorous_jumps([box])
        q = len(net.inputs)
        gain = [rg.const(g) for g in net.input_gain]
        v = [(y[j] - rg.const(net.input_offset[j])) * gain[j] for j in range(q)]
        J = None
        if jacobian:   # dy rows are stacked per state: dy[i*q + j] = dy_j/dx_i
            J = arb_mat([[dy[i * q + j] * gain[j] for i in range(n)] for j in range(q)])
        for W, b, kind in self.layers:
            zc = W * _column(v)
            pairs = [_activation(kind, zc[k, 0] + b[k]) for k in range(len(b))]
            v = [a for a, _ in pairs]
            if jacobian:
                Jz = W * J
                J = arb_mat([[pairs[k][1] * Jz[k, i] for i in range(n)]
                             for k in range(len(b))])
        og = [rg.const(g) for g in net.output_gain]
        u = [v[k] * og[k] + rg.const(net.output_offset[k]) for k in range(len(v))]
        Ju = None if J is None else [[J[k, i] * og[k] for i in range(n)] for k in range(len(v))]
        return (u, Ju, jump) if jumps else (u, Ju)
