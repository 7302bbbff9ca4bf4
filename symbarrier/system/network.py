"""Feed-forward network controllers: the ``symbarrier-network: 1`` mapping and its checks.

``u = output_gain * sigma_L(W_L ... sigma_1(W_1 y' + b_1) ... + b_L) + output_offset`` with
``y' = (y - input_offset) * input_gain`` (MATLAB ``mapminmax`` style).  Weights are
``d_l x d_(l-1)`` (neurons x inputs) as in the paper.  :func:`load_network` reads a file in
any format of :mod:`symbarrier.system.netfiles` (YAML, JSON, NPZ, ONNX, NNet, MAT, told apart
by content); :func:`network_from_mapping` takes the mapping itself, numpy arrays allowed.
Both check it the same way.  Activation names are the spellings of
:data:`symbarrier.system.activations.ACTIVATIONS`.

Names: ``inputs`` (the model outputs the network reads) and ``outputs`` (the model inputs
it drives) may be left out when the model's lists have the sizes of the first layer's
columns and the last layer's neurons; they are then the model's names, in order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import yaml

from ..errors import did_you_mean
from ..model.yamlio import YamlDoc
from .activations import ACTIVATIONS
from .netfiles import read_network_file
from .netfiles.common import bare_doc, no_format


@dataclass(frozen=True, eq=False)
class Layer:
    weights: np.ndarray   # (d_l, d_(l-1))
    bias: np.ndarray      # (d_l,)
    activation: str       # a key of ACTIVATIONS (the file's spelling is kept)


@dataclass(frozen=True, eq=False)
class Network:
    """A dense feed-forward network with optional input/output scaling."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    layers: tuple[Layer, ...]
    input_offset: np.ndarray
    input_gain: np.ndarray
    output_gain: np.ndarray
    output_offset: np.ndarray
    source: str | None = None

    @property
    def hidden_neurons(self) -> int:
        return int(sum(layer.bias.size for layer in self.layers[:-1]))

    @property
    def parameter_count(self) -> int:
        return int(sum(layer.weights.size + layer.bias.size for layer in self.layers))

    def sx(self, y: ca.SX) -> ca.SX:
        """The network output as SX (or MX, for an MX ``y``) of the input vector ``y``."""
        v = (y - ca.DM(self.input_offset)) * ca.DM(self.input_gain)
        for layer in self.layers:
            act = ACTIVATIONS[layer.activation]
            v = act.sx(ca.mtimes(ca.DM(layer.weights), v) + ca.DM(layer.bias))
        return v * ca.DM(self.output_gain) + ca.DM(self.output_offset)

    def forward(self, Y: np.ndarray) -> np.ndarray:
        """Numpy forward pass: inputs ``Y`` ``(N, inputs)`` -> outputs ``(N, outputs)``."""
        v = (np.atleast_2d(Y) - self.input_offset) * self.input_gain
        for layer in self.layers:
            v = ACTIVATIONS[layer.activation].numpy(v @ layer.weights.T + layer.bias)
        return v * self.output_gain + self.output_offset

    def to_dict(self) -> dict:
        """The ``symbarrier-network: 1`` mapping (floats as Python floats, exact)."""
        return {"symbarrier-network": 1, "inputs": list(self.inputs),
                "outputs": list(self.outputs),
                "input_offset": self.input_offset.tolist(), "input_gain": self.input_gain.tolist(),
                "layers": [{"weights": layer.weights.tolist(), "bias": layer.bias.tolist(),
                            "activation": layer.activation} for layer in self.layers],
                "output_gain": self.output_gain.tolist(),
                "output_offset": self.output_offset.tolist()}

    def save(self, path: str | Path) -> None:
        """Write YAML (or JSON for ``.json``); doubles round-trip exactly."""
        path = Path(path)
        if path.suffix == ".json":
            import json
            path.write_text(json.dumps(self.to_dict()))
        else:
            path.write_text(yaml.safe_dump(self.to_dict(), sort_keys=False, width=1 << 30))


_KEYS = ("symbarrier-network", "inputs", "outputs", "input_offset", "input_gain", "layers",
         "output_gain", "output_offset")


def _vector(doc: YamlDoc, value, path, size: int, default: float) -> np.ndarray:
    if value is None:
        return np.full(size, default)
    arr = _finite_array(doc, value, path)
    if arr.shape != (size,):
        raise doc.error(f"expected a list of {size} numbers, got shape {arr.shape}", path)
    return arr


def _check_numbers(doc: YamlDoc, value, path) -> None:
    """Every leaf of nested lists is an int or float (not a bool, string or null)."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, bool) or not isinstance(item, (int, float, np.number)):
            raise doc.error(f"expected numbers (a list, or a list of rows), found "
                            f"{type(item).__name__} {str(item)[:40]!r}", path)
        elif isinstance(item, int) and abs(item) > 1.7976931348623157e308:
            raise doc.error("found an integer above 1.8e308, the largest double", path)


def _finite_array(doc: YamlDoc, value, path) -> np.ndarray:
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise doc.error(f"expected a numeric array, got dtype {value.dtype}", path)
        arr = value.astype(float)
    else:
        _check_numbers(doc, value, path)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError) as err:
            raise doc.error("expected numbers in a regular shape (a list, or a list of rows of "
                            "equal length)", path) from err
    if not np.all(np.isfinite(arr)):
        raise doc.error("weights must be finite numbers (found NaN, inf, or a number above "
                        "1.8e308)", path)
    return arr


def _layers(doc: YamlDoc, raw, n_in: int | None, read: str) -> tuple[Layer, ...]:
    """The checked layers; ``n_in`` is the input size (``None``: the first layer's columns),
    ``read`` says what the first layer's columns are, for messages."""
    if not isinstance(raw, list) or not raw:
        raise doc.error("expected a non-empty list of layers", ("layers",))
    layers, width = [], n_in
    for i, item in enumerate(raw):
        path = ("layers", i)
        doc.mapping(item, path, ("weights", "bias", "activation"), ("weights", "bias"))
        W = _finite_array(doc, item["weights"], (*path, "weights"))
        if width is None and W.ndim == 2:
            width = W.shape[1]
        if W.ndim != 2 or W.shape[1] != width or W.shape[0] < 1:
            cols = read if i == 0 else "the previous layer's neurons"
            flipped = (W.ndim == 2 and W.shape[0] == width and W.shape[1] >= 1)
            raise doc.error(f"layer {i + 1} weights must be a ? x {width} matrix "
                            f"(rows = neurons, at least one; columns = {cols}, {width}), "
                            f"got shape {W.shape}" +
                            ("; did you store it transposed (Keras layout: inputs x neurons)? "
                             "symbarrier reads neurons x inputs: write W.T" if flipped else ""),
                            (*path, "weights"))
        b = _vector(doc, item["bias"], (*path, "bias"), W.shape[0], 0.0)
        act = item.get("activation", "purelin")
        if not isinstance(act, str) or act not in ACTIVATIONS:
            shown = f"'{act}'" if isinstance(act, str) else f"{type(act).__name__} {act!r:.40}"
            raise doc.error(f"unknown activation {shown}{did_you_mean(str(act), ACTIVATIONS)}; "
                            f"expected one name of {', '.join(ACTIVATIONS)}",
                            (*path, "activation"))
        layers.append(Layer(W, b, act))
        width = W.shape[0]
    return tuple(layers)


def _outputs(doc: YamlDoc, data: Mapping, expected: Sequence[str] | None,
             n_layers: int, size: int) -> tuple[str, ...]:
    """The file's ``outputs``, else the model's inputs ``expected`` when ``size`` (the last
    layer's neurons) fits, else ``u1 u2 ...``."""
    if "outputs" in data:
        return doc.name_list(data["outputs"], ("outputs",))
    if expected is None:
        return tuple(f"u{i + 1}" for i in range(size))
    if len(expected) != size:
        raise doc.error(f"the network has {size} outputs (the last layer's neurons) but the "
                        f"model has {len(expected)} inputs {list(expected)}; make the sizes "
                        "equal", ("layers", n_layers - 1))
    return tuple(expected)


def _build(doc: YamlDoc, expected_inputs: Sequence[str] | None,
           expected_outputs: Sequence[str] | None, source: str) -> Network:
    data = doc.mapping(doc.data, (), _KEYS, ("layers",))
    inputs = doc.name_list(data["inputs"], ("inputs",)) if "inputs" in data else \
        (tuple(expected_inputs) if expected_inputs is not None else None)
    if "inputs" in data and expected_inputs is not None and tuple(expected_inputs) != inputs:
        raise doc.error(f"the network reads {list(inputs)} but the model's outputs are "
                        f"{list(expected_inputs)}; make them the same, in the same order",
                        ("inputs",))
    read = (f"the inputs {list(inputs)}" if inputs is not None else "the inputs")
    layers = _layers(doc, data["layers"], len(inputs) if inputs is not None else None, read)
    if inputs is None:
        inputs = tuple(f"y{i + 1}" for i in range(layers[0].weights.shape[1]))
    n_out = layers[-1].bias.size
    outputs = _outputs(doc, data, expected_outputs, len(layers), n_out)
    if len(outputs) != n_out:
        raise doc.error(f"'outputs' lists {len(outputs)} names but the last layer has "
                        f"{n_out} neurons", ("outputs",))
    return Network(inputs, outputs, layers,
                   _vector(doc, data.get("input_offset"), ("input_offset",), len(inputs), 0.0),
                   _vector(doc, data.get("input_gain"), ("input_gain",), len(inputs), 1.0),
                   _vector(doc, data.get("output_gain"), ("output_gain",), n_out, 1.0),
                   _vector(doc, data.get("output_offset"), ("output_offset",), n_out, 0.0),
                   source=source)


def load_network(path: str | Path, expected_inputs: Sequence[str] | None = None,
                 expected_outputs: Sequence[str] | None = None) -> Network:
    """Read a network file (YAML, JSON, NPZ, ONNX, NNet or MAT, told apart by content) and
    check its shapes.

    Parameters
    ----------
    path : path
        The network file.
    expected_inputs : sequence of str, optional
        The model outputs the controller reads; used as ``inputs`` when the file has none
        (and the first layer has that many columns), and checked against the file's
        ``inputs`` otherwise.
    expected_outputs : sequence of str, optional
        The model inputs the controller drives; used as ``outputs`` when the file has none
        (and the last layer has that many neurons).
    """
    doc, _ = read_network_file(path)
    if not isinstance(doc.data, Mapping):
        raise no_format(path, "it is empty" if doc.data is None else
                        f"its content is a YAML {type(doc.data).__name__}, not a mapping "
                        "starting with 'symbarrier-network: 1'")
    doc.version("symbarrier-network", 1)
    return _build(doc, expected_inputs, expected_outputs, str(path))


def network_from_mapping(mapping: Mapping, source: str = "<network mapping>",
                         expected_inputs: Sequence[str] | None = None,
                         expected_outputs: Sequence[str] | None = None) -> Network:
    """A :class:`Network` from a ``symbarrier-network: 1`` mapping held in memory, checked as
    a file is (errors name ``source`` and the key).  Arrays may be numpy arrays, name lists
    tuples or numpy string arrays; the ``symbarrier-network`` key may be left out."""
    doc = bare_doc(source, mapping)
    if not isinstance(mapping, Mapping):
        raise doc.error(f"expected a mapping with keys {', '.join(_KEYS)}, got "
                        f"{type(mapping).__name__}")
    data = dict(mapping)
    data.setdefault("symbarrier-network", 1)
    for key in ("inputs", "outputs"):
        if isinstance(data.get(key), (tuple, np.ndarray)):
            data[key] = [str(v) if isinstance(v, np.str_) else v for v in data[key]]
    if isinstance(data.get("layers"), tuple):
        data["layers"] = list(data["layers"])
    doc.data = data
    doc.version("symbarrier-network", 1)
    return _build(doc, expected_inputs, expected_outputs, source)


def network_from_doc(doc: YamlDoc, expected_inputs: Sequence[str] | None = None,
                     source: str | None = None,
                     expected_outputs: Sequence[str] | None = None) -> Network:
    """The checks of a network document already parsed, e.g. inline in a model file
    (:meth:`YamlDoc.sub`, so errors keep the model file's lines); the version key may be
    left out there."""
    if isinstance(doc.data, Mapping) and "symbarrier-network" in doc.data:
        doc.version("symbarrier-network", 1)
    return _build(doc, expected_inputs, expected_outputs, source or doc.file)
