"""Rigorous (arb) twin of :mod:`symbarrier.system.enclosures`, for ``symbarrier recheck``.

The same layer-by-layer enclosure of ``u = h(y(x))`` and of ``du/dx``, but every quantity is
an ``arb`` ball and every layer product is python-flint's rigorous ``arb_mat``
multiplication, so nothing depends on float rounding.  Each activation and its derivative
come from the ``arb`` form of its row in :mod:`symbarrier.system.activations`
(``tanh' = 1 - tanh^2``, ``relu' ∈ [0, 1]`` where ``z`` contains 0, ...).
"""

from __future__ import annotations

from flint import arb_mat

from ..interval import rigorous as rg
from .activations import ACTIVATIONS
from .enclosures import NetworkFactor


def _column(values: list) -> arb_mat:
    return arb_mat([[v] for v in values])


class NetworkArb:
    """Rigorous enclosures of a :class:`NetworkFactor`'s controller over one box."""

    def __init__(self, factor: NetworkFactor) -> None:
        net = factor.network
        self.factor, self.net = factor, net
        self.y_program = factor._y_program()
        self.layers = [(arb_mat(L.weights.tolist()), [rg.const(b) for b in L.bias],
                        ACTIVATIONS[L.activation]) for L in net.layers]

    def enclose(self, box: list[tuple[float, float]], jacobian: bool = True,
                jumps: bool = False):
        """``(u, Ju)``: lists of balls ``u[k]`` and ``Ju[k][i]`` (``du_k/dx_i``) over the box;
        with ``jumps`` also whether a discontinuity of ``u`` may lie in the box (in the
        network inputs ``y(x)``, or anywhere for an activation marked discontinuous)."""
        net, n = self.net, len(box)
        (y, dy), jump = self.y_program.rigorous_jumps([box])
        q = len(net.inputs)
        gain = [rg.const(g) for g in net.input_gain]
        v = [(y[j] - rg.const(net.input_offset[j])) * gain[j] for j in range(q)]
        J = None
        if jacobian:   # dy rows are stacked per state: dy[i*q + j] = dy_j/dx_i
            J = arb_mat([[dy[i * q + j] * gain[j] for i in range(n)] for j in range(q)])
        for W, b, act in self.layers:
            zc = W * _column(v)
            pairs = [act.arb(zc[k, 0] + b[k]) for k in range(len(b))]
            v = [a for a, _ in pairs]
            if jacobian:
                Jz = W * J
                J = arb_mat([[pairs[k][1] * Jz[k, i] for i in range(n)]
                             for k in range(len(b))])
            jump = jump or not act.continuous
        og = [rg.const(g) for g in net.output_gain]
        u = [v[k] * og[k] + rg.const(net.output_offset[k]) for k in range(len(v))]
        Ju = None if J is None else [[J[k, i] * og[k] for i in range(n)] for k in range(len(v))]
        return (u, Ju, jump) if jumps else (u, Ju)
