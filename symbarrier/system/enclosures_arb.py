"""Rigorous (arb) twin of :mod:`symbarrier.system.enclosures`, for ``symbarrier recheck``.

The same layer-by-layer enclosure of ``u = h(y(x))`` and of ``du/dx``, but every quantity is
an ``arb`` ball and every layer product is python-flint's rigorous ``arb_mat``
multiplication, so nothing depends on float rounding.  Each activation and its derivative
come from the ``arb`` form of its row in :mod:`symbarrier.system.activations`
(``tanh' = 1 - tanh^2``, ``relu' ∈ [0, 1]`` where ``z`` contains 0, ...).  The network
inputs ``y(x)`` are evaluated by :class:`~symbarrier.graph.arb_eval.ArbEval` (fast rules,
arb balls in and out); the weights, biases and gains are converted to arb once.
"""

from __future__ import annotations

from flint import arb_mat

from ..graph.arb_eval import ArbEval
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
        self.y_eval = ArbEval.of(self.y_program, checks="jumps")
        self.layers = [(arb_mat(L.weights.tolist()), [rg.const(b) for b in L.bias],
                        ACTIVATIONS[L.activation]) for L in net.layers]
        self.transposed = [W.transpose() for W, _, _ in self.layers]     # for adjoints
        self.bias_cols = [_column(b) for _, b, _ in self.layers]
        self.continuous = all(act.continuous for _, _, act in self.layers)
        self.in_offset = [rg.const(v) for v in net.input_offset]
        self.in_gain = [rg.const(g) for g in net.input_gain]
        self.out_gain = [rg.const(g) for g in net.output_gain]
        self.out_offset = [rg.const(v) for v in net.output_offset]

    def inputs(self, x: list, kinks: bool = False):
        """``(v, dv/dx, jump)``: the scaled network inputs ``(y(x) - offset) * gain`` over
        the balls ``x``, their Jacobian as a ``q x n`` ``arb_mat`` (dy rows are stacked per
        state: ``dy[i*q + j] = dy_j/dx_i``), and whether a jump of ``y`` (with ``kinks``: a
        point where an op of ``y`` is not C^1) may lie in ``x``."""
        if kinks and not hasattr(self, "y_kinks"):
            self.y_kinks = ArbEval.of(self.y_program, checks="kinks")
        (y, dy), jump = (self.y_kinks if kinks else self.y_eval)([x])
        q, n, gain = len(self.in_gain), len(x), self.in_gain
        v = [(y[j] - self.in_offset[j]) * gain[j] for j in range(q)]
        J = arb_mat([[dy[i * q + j] * gain[j] for i in range(n)] for j in range(q)])
        return v, J, jump

    def outputs(self, v: list, J: arb_mat | None, n: int):
        """``u = v * gain + offset`` and ``Ju[k][i] = J[k, i] * gain_k`` (lists of balls)."""
        og = self.out_gain
        u = [v[k] * og[k] + self.out_offset[k] for k in range(len(v))]
        Ju = None if J is None else [[J[k, i] * og[k] for i in range(n)]
                                     for k in range(len(v))]
        return u, Ju

    def forward(self, x: list, jacobian: bool = True, kinks: bool = False):
        """``(v, J, J0, layers, jump)`` over the arb balls ``x``: the last layer's outputs
        (before the output gain and offset), their Jacobian ``J`` (an ``arb_mat``, ``None``
        without ``jacobian``), the inputs' Jacobian ``J0``, per layer ``(Jz, rows, pairs)``
        (``Jz = W J`` as an ``arb_mat`` and as rows, ``None`` without ``jacobian``; ``pairs``
        the balls ``(act(z), act'(z))`` of its neurons) and the inputs' jump flag
        (:meth:`inputs`)."""
        v, J0, jump = self.inputs(x, kinks=kinks)
        J, layers = J0, []
        for (W, _, act), b in zip(self.layers, self.bias_cols):
            pairs = [act.arb(z) for z in (W * _column(v) + b).entries()]
            v = [a for a, _ in pairs]
            Jz = rows = None
            # J' = act'(z) Jz by arb's ball product: wider than the interval product by
            # rad(act') rad(Jz) per entry (0.15 % on the benchmarks' h/8 boxes), 12x faster
            # per product
            if jacobian:
                Jz = W * J
                rows = Jz.tolist()
                J = arb_mat([[d * e for e in row] for (_, d), row in zip(pairs, rows)])
            layers.append((Jz, rows, pairs))
        return v, (J if jacobian else None), J0, layers, jump

    def enclose_balls(self, x: list, jacobian: bool = True):
        """``(u, Ju, jump)`` over the arb balls ``x`` (see :meth:`enclose`)."""
        v, J, _, _, jump = self.forward(x, jacobian)
        u, Ju = self.outputs(v, J, len(x))
        return u, Ju, jump or not self.continuous

    def value_tape(self, x: list):
        """``(u, tape)``: the output over the balls ``x`` and, for :meth:`vjp`, the inputs'
        Jacobian (an ``arb_mat``) and every layer's ``act'(z)`` balls."""
        v, _, J0, layers, _ = self.forward(x, jacobian=False)
        u, _ = self.outputs(v, None, len(x))
        return u, [J0] + [[d for _, d in pairs] for _, _, pairs in layers]

    def vjp(self, tape: list, w: list) -> list:
        """``sum_k w_k du_k/dx`` (``n`` balls) from :meth:`value_tape`, by the adjoint:
        ``abar = w * gain``, then per layer from the last ``abar <- W^T (act'(z) abar)``,
        and ``J0^T abar`` (``n + neurons`` products instead of ``n`` per neuron)."""
        abar = [a * g for a, g in zip(w, self.out_gain)]
        for WT, d1 in zip(reversed(self.transposed), reversed(tape[1:])):
            abar = (WT * _column([d * a for d, a in zip(d1, abar)])).entries()
        return (tape[0].transpose() * _column(abar)).entries()

    def enclose(self, box: list[tuple[float, float]], jacobian: bool = True,
                jumps: bool = False):
        """``(u, Ju)``: lists of balls ``u[k]`` and ``Ju[k][i]`` (``du_k/dx_i``) over the box;
        with ``jumps`` also whether a discontinuity of ``u`` may lie in the box (in the
        network inputs ``y(x)``, or anywhere for an activation marked discontinuous)."""
        u, Ju, jump = self.enclose_balls([rg.to_arb(lo, hi) for lo, hi in box], jacobian)
        return (u, Ju, jump) if jumps else (u, Ju)
