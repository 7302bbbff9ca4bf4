"""ONNX networks as a ``symbarrier-network: 1`` mapping (the ``onnx`` package, extra ``onnx``).

The graph must be one chain from its one input vector to its one output: each node reads the
previous node's value and constants (initializers or ``Constant`` nodes) only.  Read ops:
``Gemm`` (``transA = 0``, any ``transB``, ``alpha``, ``beta``), ``MatMul`` and ``Add`` /
``Sub`` / ``Mul`` / ``Div`` with a constant (the input normalisation and output scaling that
exporters emit), the activations ``Tanh Sigmoid Relu Softplus``, and ``Identity``,
``Flatten`` and ``Reshape`` where they leave the vector as it is.  The affine ops between two
activations are composed into one layer ``W v + b`` in float64 (float32 initializers are
converted to float64 exactly first; each composed coefficient is then rounded to the nearest
double, a relative change of about 1e-16); elementwise scaling after the last activation
becomes ``output_gain`` / ``output_offset``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import BackendUnavailableError
from ...model.yamlio import YamlDoc
from .common import bare_doc

ACTIVATION_OPS = {"Tanh": "tanh", "Sigmoid": "sigmoid", "Relu": "relu", "Softplus": "softplus"}
ELEMENTWISE_OPS = ("Add", "Sub", "Mul", "Div")
SUPPORTED = ("Gemm", "MatMul", *ELEMENTWISE_OPS, *ACTIVATION_OPS, "Identity", "Flatten",
             "Reshape", "Constant")


def _onnx(path: Path):
    try:
        import onnx
        from onnx import numpy_helper
    except ImportError as err:
        raise BackendUnavailableError(
            f"{path}: reading an ONNX network needs the onnx package; install it with "
            "'pip install symbarrier[onnx]' (or 'pip install onnx')") from err
    return onnx, numpy_helper


class _Chain:
    """The layers read so far and the pending affine map: ``None`` (the identity), a diagonal
    one ``d * v + b`` (elementwise ops only), or a full one ``A v + b``.  Two full maps in a
    row are kept as two layers (a linear one first), never multiplied out."""

    def __init__(self, doc: YamlDoc, width: int) -> None:
        self.doc, self.width = doc, width
        self.layers: list[dict] = []
        self.kind: str | None = None          # None, "diag" or "full"
        self.A: np.ndarray = np.ones(width)   # d for "diag", the matrix for "full"
        self.b = np.zeros(width)

    def _diag(self) -> None:
        if self.kind is None:
            self.kind, self.A = "diag", np.ones(self.width)

    def affine(self, M: np.ndarray, c: np.ndarray) -> None:
        """``v -> M v + c`` after the pending map."""
        if self.kind == "full":
            self.layers.append({"weights": self.A, "bias": self.b, "activation": "linear"})
        elif self.kind == "diag":
            M, c = M * self.A[None, :], M @ self.b + c     # M (d v + b) + c
        self.kind, self.A, self.b, self.width = "full", M, c, M.shape[0]

    def scale(self, s: np.ndarray, divide: bool = False) -> None:
        """``v -> v * s`` (or ``v / s``) elementwise."""
        self._diag()
        A = self.A if self.kind == "diag" else self.A.T
        A = A / s if divide else A * s
        self.A = A if self.kind == "diag" else A.T
        self.b = self.b / s if divide else self.b * s

    def shift(self, c: np.ndarray) -> None:
        self._diag()
        self.b = self.b + c

    def _weights(self) -> np.ndarray:
        return np.eye(self.width) if self.kind is None else \
            np.diag(self.A) if self.kind == "diag" else self.A

    def activation(self, name: str) -> None:
        self.layers.append({"weights": self._weights(), "bias": self.b, "activation": name})
        self.kind, self.A, self.b = None, np.ones(self.width), np.zeros(self.width)

    def finish(self) -> dict:
        out: dict = {"symbarrier-network": 1}
        if self.kind == "diag" and self.layers:
            out["output_gain"], out["output_offset"] = self.A, self.b
        elif self.kind is not None:
            self.layers.append({"weights": self._weights(), "bias": self.b,
                                "activation": "linear"})
        if not self.layers:
            raise self.doc.error("the ONNX graph has no Gemm, MatMul or activation: it is not a "
                                 "network")
        out["layers"] = self.layers
        return out


def _name(node, index: int) -> str:
    return f"node {index} '{node.name}' ({node.op_type})" if node.name else \
        f"node {index} ({node.op_type})"


def _attrs(onnx, node) -> dict:
    return {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}


def _tensor(doc: YamlDoc, onnx, numpy_helper, tensor, what: str) -> np.ndarray:
    if tensor.data_location == onnx.TensorProto.EXTERNAL:
        raise doc.error(f"{what} '{tensor.name}' is stored in an external data file, which is "
                        "not read; save the model with its weights inside "
                        "(onnx.save_model(..., save_as_external_data=False))")
    try:
        arr = numpy_helper.to_array(tensor)
    except Exception as err:      # inconsistent dims and data, unknown types
        raise doc.error(f"{what} '{tensor.name}' cannot be read ({type(err).__name__}: "
                        f"{str(err)[:200]})") from err
    if arr.dtype.kind == "f" and arr.dtype not in (np.float32, np.float64):
        raise doc.error(f"{what} '{tensor.name}' is {arr.dtype}; export float32 or float64")
    if arr.dtype.kind not in "fiu":
        raise doc.error(f"{what} '{tensor.name}' has element type {arr.dtype}; expected numbers")
    return arr.astype(np.float64) if arr.dtype.kind == "f" else arr   # float32 -> 64: exact


def _constants(doc, onnx, numpy_helper, graph) -> dict[str, np.ndarray]:
    consts = {t.name: _tensor(doc, onnx, numpy_helper, t, "initializer")
              for t in graph.initializer}
    for i, node in enumerate(graph.node):
        if node.op_type != "Constant":
            continue
        attrs = _attrs(onnx, node)
        if "value" in attrs:
            consts[node.output[0]] = _tensor(doc, onnx, numpy_helper, attrs["value"],
                                             _name(node, i))
        elif "value_float" in attrs or "value_floats" in attrs:
            consts[node.output[0]] = np.asarray(attrs.get("value_float",
                                                          attrs.get("value_floats")), float)
        elif "value_int" in attrs or "value_ints" in attrs:
            consts[node.output[0]] = np.asarray(attrs.get("value_int", attrs.get("value_ints")))
        else:
            raise doc.error(f"{_name(node, i)}: only numeric constants are read")
    return consts


def _input_width(doc: YamlDoc, onnx, value) -> int:
    ttype = value.type.tensor_type
    if ttype.elem_type not in (onnx.TensorProto.FLOAT, onnx.TensorProto.DOUBLE):
        raise doc.error(f"the graph input '{value.name}' is not a float or double tensor")
    dims = [d.dim_value if d.HasField("dim_value") else None for d in ttype.shape.dim]
    shape = [str(d) if d is not None else "?" for d in dims]
    if not ttype.HasField("shape") or len(dims) not in (1, 2):
        raise doc.error(f"the graph input '{value.name}' has shape [{', '.join(shape)}]; "
                        "symbarrier reads one vector input, [n] or [batch, n]")
    if not dims[-1]:
        raise doc.error(f"the graph input '{value.name}' has a dynamic feature dimension "
                        f"(shape [{', '.join(shape)}]); export with a fixed input size "
                        "(only the batch dimension may be dynamic)")
    return int(dims[-1])


def _broadcast(doc: YamlDoc, c: np.ndarray, width: int, where: str) -> np.ndarray:
    """A constant of shape ``()``, ``(width,)`` or ``(1, width)`` as a ``(width,)`` vector."""
    if c.size == 1 and c.ndim <= 2:
        return np.full(width, float(c.reshape(())))
    if c.shape in ((width,), (1, width)):
        return c.reshape(width).astype(float)
    raise doc.error(f"{where}: the constant has shape {list(c.shape)}, which does not act "
                    f"elementwise on the vector of {width} values")


def _gemm(doc, chain: _Chain, node, attrs, x_pos: int, consts, where: str) -> None:
    if x_pos != 0 or attrs.get("transA", 0):
        raise doc.error(f"{where}: the vector must be Gemm's first input A with transA = 0 "
                        "(Y = alpha * x * B' + beta * C); export the layer as x @ W^T + b")
    if node.input[1] not in consts:
        raise doc.error(f"{where}: the weight input B must be a constant (initializer)")
    B = consts[node.input[1]].astype(float)
    if B.ndim != 2:
        raise doc.error(f"{where}: the weights have shape {list(B.shape)}; expected a matrix")
    M = (B if attrs.get("transB", 0) else B.T) * float(attrs.get("alpha", 1.0))
    if M.shape[1] != chain.width:
        raise doc.error(f"{where}: the weights have shape {list(B.shape)} (transB = "
                        f"{attrs.get('transB', 0)}), which does not take {chain.width} inputs")
    c = np.zeros(M.shape[0])
    if len(node.input) > 2 and node.input[2]:
        c = _broadcast(doc, consts[node.input[2]], M.shape[0], where) * \
            float(attrs.get("beta", 1.0))
    chain.affine(M, c)


def _reshape_keeps(doc, node, consts, width: int, where: str) -> None:
    shape = consts.get(node.input[1]) if len(node.input) > 1 else None
    if shape is None:
        raise doc.error(f"{where}: the target shape must be a constant")
    s = [int(v) for v in np.ravel(shape)]
    if not s or s[-1] not in (width, -1) or any(v not in (1, -1, 0) for v in s[:-1]) \
            or s.count(-1) > 1:
        raise doc.error(f"{where}: Reshape to {s} changes the vector of {width} values; only "
                        "reshapes that keep it ([n], [1, n], [-1, n]) are read")


#: ops whose second input is a constant operand: (fewest, most) inputs
_ARITY = {"Gemm": (2, 3), "MatMul": (2, 2), "Add": (2, 2), "Sub": (2, 2), "Mul": (2, 2),
          "Div": (2, 2), "Reshape": (2, 2)}


def _apply(doc, onnx, chain: _Chain, node, where: str, x_pos: int, consts) -> None:
    op, attrs = node.op_type, _attrs(onnx, node)
    lo, hi = _ARITY.get(op, (1, 1))
    if op in SUPPORTED and not (lo <= len(node.input) <= hi and all(node.input[:lo])):
        raise doc.error(f"{where}: expected {lo}{'' if lo == hi else f' to {hi}'} inputs, "
                        f"found {list(node.input)}")
    if op in ACTIVATION_OPS:
        chain.activation(ACTIVATION_OPS[op])
    elif op == "Gemm":
        _gemm(doc, chain, node, attrs, x_pos, consts, where)
    elif op == "MatMul":
        B = consts[node.input[1]] if x_pos == 0 else None
        if B is None or B.ndim != 2 or B.shape[0] != chain.width:
            raise doc.error(f"{where}: MatMul must be x @ W with a constant matrix W of "
                            f"{chain.width} rows" + ("" if B is None else
                                                     f" (found shape {list(B.shape)})"))
        chain.affine(B.T.astype(float), np.zeros(B.shape[1]))
    elif op in ELEMENTWISE_OPS:
        c = _broadcast(doc, consts[node.input[1 - x_pos]], chain.width, where)
        if op == "Add":
            chain.shift(c)
        elif op == "Sub":
            if x_pos == 1:
                chain.scale(-np.ones(chain.width))   # c - x = -x + c
                chain.shift(c)
            else:
                chain.shift(-c)
        elif op == "Mul":
            chain.scale(c)
        elif x_pos == 1:
            raise doc.error(f"{where}: a constant divided by the vector is not an affine map")
        elif np.any(c == 0):
            raise doc.error(f"{where}: division by a constant 0")
        else:
            chain.scale(c, divide=True)
    elif op == "Flatten" and attrs.get("axis", 1) not in (1, -1):
        raise doc.error(f"{where}: Flatten with axis {attrs['axis']} changes the vector")
    elif op == "Reshape":
        _reshape_keeps(doc, node, consts, chain.width, where)
    elif op not in ("Identity", "Flatten"):
        raise doc.error(f"{where}: the op type {op} is not supported; symbarrier reads "
                        f"{', '.join(s for s in SUPPORTED if s != 'Constant')}")


def read_onnx(path: Path, raw: bytes) -> YamlDoc:
    """The ONNX model in ``raw`` as a ``symbarrier-network: 1`` mapping."""
    onnx, numpy_helper = _onnx(path)
    doc = bare_doc(path, None)
    try:
        model = onnx.load_model_from_string(raw)
    except Exception as err:      # protobuf's DecodeError and friends
        raise doc.error(f"not a valid ONNX model ({type(err).__name__}: {str(err)[:200]})") \
            from err
    graph = model.graph
    consts = _constants(doc, onnx, numpy_helper, graph)
    inputs = [v for v in graph.input if v.name not in consts]
    if len(inputs) != 1 or len(graph.output) != 1:
        raise doc.error(f"the ONNX graph has {len(inputs)} inputs and {len(graph.output)} "
                        "outputs; symbarrier reads a network with one input vector and one "
                        "output vector")
    chain = _Chain(doc, _input_width(doc, onnx, inputs[0]))
    nodes = [(i, n) for i, n in enumerate(graph.node) if n.op_type != "Constant"]
    for i, node in nodes:
        if node.domain not in ("", "ai.onnx"):
            raise doc.error(f"{_name(node, i)}: op domain '{node.domain}' is not supported")
    readers: dict[str, list] = {}
    for i, node in nodes:
        for v in dict.fromkeys(node.input):
            readers.setdefault(v, []).append((i, node))
    current, target, used = inputs[0].name, graph.output[0].name, set()
    while current != target:
        users = readers.get(current, [])
        if len(users) != 1:
            raise doc.error(
                f"the value '{current}' is read by {len(users)} nodes"
                + (f" ({', '.join(_name(n, i) for i, n in users)})" if users else "") +
                f"; symbarrier reads a chain of nodes from the input to the output '{target}' "
                "(no branches)")
        i, node = users[0]
        where = _name(node, i)
        if i in used:
            raise doc.error(f"{where}: the graph has a cycle")
        used.add(i)
        others = [v for v in node.input if v and v != current and v not in consts]
        if others or list(node.input).count(current) != 1:
            raise doc.error(f"{where}: it reads {list(node.input)}; in a chain a node reads the "
                            "previous value once and otherwise constants only")
        _apply(doc, onnx, chain, node, where, list(node.input).index(current), consts)
        current = node.output[0]
    unused = [_name(n, i) for i, n in nodes if i not in used]
    if unused:
        raise doc.error(f"{', '.join(unused[:5])} not on the chain from the input to the output; "
                        "symbarrier reads a chain of nodes (no branches)")
    doc.data = chain.finish()
    return doc
