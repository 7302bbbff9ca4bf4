"""Feed-forward network controllers: the ``symbarrier-network: 1`` file format.

``u = output_gain * sigma_L(W_L ... sigma_1(W_1 y' + b_1) ... + b_L) + output_offset`` with
``y' = (y - input_offset) * input_gain`` (MATLAB ``mapminmax`` style).  Weights are
``d_l x d_(l-1)`` as in the paper.  Files are YAML, JSON, or ``.npz`` with arrays
``W1 b1 W2 b2 ...`` and a string array ``activations`` (plus optional ``inputs``, ``outputs``,
``input_offset``, ``input_gain``, ``output_gain``, ``output_offset``).  Activation names are
the spellings of :data:`symbarrier.system.activations.ACTIVATIONS`.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import yaml

from ..errors import ModelFileError, did_you_mean
from ..fileio import MAX_BINARY_BYTES, MAX_NETWORK_TEXT_BYTES, read_file_bytes
from ..model.yamlio import YamlDoc
from .activations import ACTIVATIONS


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


def _layers(doc: YamlDoc, raw, n_in: int) -> tuple[Layer, ...]:
    if not isinstance(raw, list) or not raw:
        raise doc.error("expected a non-empty list of layers", ("layers",))
    layers, width = [], n_in
    for i, item in enumerate(raw):
        path = ("layers", i)
        doc.mapping(item, path, ("weights", "bias", "activation"), ("weights", "bias"))
        W = _finite_array(doc, item["weights"], (*path, "weights"))
        if W.ndim != 2 or W.shape[1] != width or W.shape[0] < 1:
            cols = "inputs" if i == 0 else "previous layer"
            raise doc.error(f"layer {i + 1} weights must be a ? x {width} matrix "
                            f"(rows = neurons, at least one; columns = {cols} size {width}), "
                            f"got shape {W.shape}", (*path, "weights"))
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


def _npz_arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` (a zip of ``.npy`` files), read with bounded memory."""
    data = read_file_bytes(path, "network file", MAX_BINARY_BYTES)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            total = sum(info.file_size for info in archive.infolist())
    except (zipfile.BadZipFile, ValueError, OSError) as err:
        raise ModelFileError(f"not a valid .npz file (numpy.savez writes a zip archive of .npy "
                             f"arrays): {err}", file=str(path)) from err
    if total > MAX_BINARY_BYTES:
        raise ModelFileError(f"the .npz arrays unpack to {total} bytes, more than the limit of "
                             f"{MAX_BINARY_BYTES}", file=str(path))
    arrays = {}
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            for key in npz.files:
                arrays[key] = npz[key]
    except Exception as err:    # numpy raises many types for a damaged member
        raise ModelFileError(f"cannot read the .npz arrays ({type(err).__name__}: "
                             f"{str(err)[:200]}); write them with numpy.savez",
                             file=str(path)) from err
    return arrays


def _strings(doc: YamlDoc, arr: np.ndarray, key: str) -> list[str]:
    if arr.dtype.kind not in "US" or arr.ndim > 1:
        raise doc.error(f"'{key}' must be a 1-D array of strings, got dtype {arr.dtype} "
                        f"shape {arr.shape}", (key,))
    return [str(v) for v in np.atleast_1d(arr)]


def _from_npz(doc: YamlDoc, path: Path) -> dict:
    data = _npz_arrays(path)
    known = {"activations", "inputs", "outputs", "input_offset", "input_gain", "output_gain",
             "output_offset"}
    for key in data:
        if key not in known and not (key[:1] in "Wb" and key[1:].isdigit()):
            raise doc.error(f"unknown array '{key}' in the .npz; expected W1 b1 W2 b2 ... and "
                            f"optionally {', '.join(sorted(known))}", (key,))
    acts = _strings(doc, data["activations"], "activations") if "activations" in data else None
    layers, k = [], 1
    while f"W{k}" in data or f"b{k}" in data:
        for name in (f"W{k}", f"b{k}"):
            if name not in data:
                raise doc.error(f"layer {k} needs both W{k} and b{k}; {name} is missing", (name,))
        layers.append({"weights": data[f"W{k}"], "bias": data[f"b{k}"],
                       "activation": acts[k - 1] if acts and k <= len(acts) else "purelin"})
        k += 1
    extra = [key for key in data if key[:1] in "Wb" and key[1:].isdigit() and int(key[1:]) >= k]
    if extra:
        raise doc.error(f"arrays {', '.join(sorted(extra))} do not follow W1 b1 ... W{k - 1} "
                        f"b{k - 1} without a gap", (extra[0],))
    if acts is not None and len(acts) != len(layers):
        raise doc.error(f"'activations' lists {len(acts)} names for {len(layers)} layers",
                        ("activations",))
    out = {"symbarrier-network": 1, "layers": layers}
    for key in ("inputs", "outputs"):
        if key in data:
            out[key] = _strings(doc, data[key], key)
    for key in ("input_offset", "input_gain", "output_gain", "output_offset"):
        if key in data:
            out[key] = data[key]
    return out


def load_network(path: str | Path, expected_inputs: Sequence[str] | None = None) -> Network:
    """Read a network file (YAML, JSON or NPZ) and check its shapes.

    Parameters
    ----------
    path : path
        The network file.
    expected_inputs : sequence of str, optional
        The model outputs the controller reads; used as ``inputs`` when the file has none,
        and checked against the file's ``inputs`` otherwise.
    """
    path = Path(path)
    hint = " (the path is relative to the model file)"
    if path.suffix == ".npz":
        doc = YamlDoc.from_data(None, str(path), "network file")
        doc.data = _from_npz(doc, path)
    else:
        doc = YamlDoc(path, "network file", MAX_NETWORK_TEXT_BYTES, hint)
    doc.version("symbarrier-network", 1)
    return network_from_doc(doc, expected_inputs, str(path))


def network_from_mapping(mapping, expected_inputs: Sequence[str] | None = None, *,
                         source: str = "<network>") -> Network:
    """A network from an in-memory ``symbarrier-network: 1`` mapping (``layers`` of
    ``weights``/``bias``/``activation``; lists or numpy arrays), checked as a file is;
    ``source`` names it in messages.  The version key may be left out."""
    return network_from_doc(YamlDoc.from_data(mapping, source, "network mapping"),
                            expected_inputs, source)


def network_from_doc(doc: YamlDoc, expected_inputs: Sequence[str] | None = None,
                     source: str | None = None) -> Network:
    """The checks of a parsed network document, and its :class:`Network`.  A document in
    memory or inline in a model file (:meth:`YamlDoc.sub`) may omit the version key."""
    if isinstance(doc.data, dict) and "symbarrier-network" in doc.data:
        doc.version("symbarrier-network", 1)     # load_network has required it of a file
    data = doc.mapping(doc.data, (), _KEYS, ("layers",))
    inputs = data.get("inputs", list(expected_inputs) if expected_inputs else None)
    if inputs is None:
        raise doc.error("missing 'inputs' (the model outputs the network reads, in order)")
    inputs = doc.name_list(inputs, ("inputs",))
    if expected_inputs is not None and tuple(expected_inputs) != inputs:
        raise doc.error(f"the network reads {list(inputs)} but the model's outputs are "
                        f"{list(expected_inputs)}; make them the same, in the same order",
                        ("inputs",))
    layers = _layers(doc, data["layers"], len(inputs))
    n_out = layers[-1].bias.size
    outputs = doc.name_list(data.get("outputs", [f"u{i + 1}" for i in range(n_out)]),
                            ("outputs",))
    if len(outputs) != n_out:
        raise doc.error(f"'outputs' lists {len(outputs)} names but the last layer has "
                        f"{n_out} neurons", ("outputs",))
    return Network(inputs, outputs, layers,
                   _vector(doc, data.get("input_offset"), ("input_offset",), len(inputs), 0.0),
                   _vector(doc, data.get("input_gain"), ("input_gain",), len(inputs), 1.0),
                   _vector(doc, data.get("output_gain"), ("output_gain",), n_out, 1.0),
                   _vector(doc, data.get("output_offset"), ("output_offset",), n_out, 0.0),
                   source=source)
