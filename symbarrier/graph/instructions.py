"""The ONLY code that touches CasADi's instruction API.

:func:`read` turns an SX Function into SSA form: a list of nodes in topological order,
each ``(kind, code, args, payload)``, plus, for every output, the node of each element.
CasADi reuses work-vector slots; SSA gives every instruction result its own node.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..errors import UnsupportedOperatorError
from .ops import OP_NAMES, op_info


@dataclass(frozen=True)
class Node:
    """One SSA node: ``kind`` is ``input`` (payload ``(input, element)``), ``const``
    (payload the float value) or ``op`` (``code`` the CasADi op, ``args`` node ids)."""

    kind: str
    code: int
    args: tuple[int, ...]
    payload: object = None


@dataclass(frozen=True)
class SSAGraph:
    nodes: tuple[Node, ...]
    outputs: tuple[tuple[int | None, ...], ...]   # per output, per dense element: node or None
    input_sizes: tuple[int, ...]
    output_shapes: tuple[tuple[int, int], ...]


def _dense_positions(sp: ca.Sparsity) -> list[int]:
    """Column-major dense position of each structural nonzero."""
    rows, cols = sp.get_triplet()
    return [r + c * sp.size1() for r, c in zip(rows, cols)]


def read(f: ca.Function) -> SSAGraph:
    """Read an SX Function's algorithm into an :class:`SSAGraph`.

    Raises :class:`UnsupportedOperatorError` for a left-over ``OP_CALL`` or any op missing
    from the op table, and ``TypeError`` for a non-SX Function.
    """
    if not f.is_a("SXFunction"):
        raise TypeError(f"expected an SX Function, got {f.class_name()} '{f.name()}'; "
                        "expand it first (Function.expand())")
    in_pos = [_dense_positions(f.sparsity_in(i)) for i in range(f.n_in())]
    out_pos = [_dense_positions(f.sparsity_out(i)) for i in range(f.n_out())]
    outputs: list[list[int | None]] = [[None] * f.sparsity_out(i).numel()
                                       for i in range(f.n_out())]
    nodes: list[Node] = []
    work: dict[int, int] = {}
    ident, inputs, outputs_of = f.instruction_id, f.instruction_input, f.instruction_output
    arity = {}
    append = nodes.append
    for k in range(f.n_instructions()):
        code = ident(k)
        ins, outs = inputs(k), outputs_of(k)
        if code == ca.OP_INPUT:
            append(Node("input", code, (), (ins[0], in_pos[ins[0]][ins[1]])))
        elif code == ca.OP_CONST:
            append(Node("const", code, (), float(f.instruction_constant(k))))
        elif code == ca.OP_OUTPUT:
            outputs[outs[0]][out_pos[outs[0]][outs[1]]] = work[ins[0]]
            continue
        elif code == ca.OP_ASSIGN:
            work[outs[0]] = work[ins[0]]
            continue
        elif code == ca.OP_PARAMETER:
            raise UnsupportedOperatorError(f"free parameter in Function '{f.name()}': "
                                           "every symbol must be an input")
        else:
            a = arity.get(code)
            if a is None:
                a = arity[code] = op_info(code).arity
            append(Node("op", code, (work[ins[0]],) if a == 1 else (work[ins[0]], work[ins[1]])))
        work[outs[0]] = len(nodes) - 1
    return SSAGraph(tuple(nodes), tuple(tuple(o) for o in outputs),
                    tuple(f.sparsity_in(i).numel() for i in range(f.n_in())),
                    tuple(f.sparsity_out(i).shape for i in range(f.n_out())))


def op_codes(f: ca.Function) -> set[str]:
    """Names of the CasADi ops a Function uses (for tests and diagnostics)."""
    return {OP_NAMES.get(f.instruction_id(k), "?") for k in range(f.n_instructions())}
