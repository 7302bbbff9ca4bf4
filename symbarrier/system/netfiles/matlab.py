"""MATLAB ``.mat`` networks (v5 / ``-v7`` files, read with :func:`scipy.io.loadmat`).

Read fields, at the top level of the file or inside one struct variable (``network``,
``controller``, ... as NNV saves them):

* weights: ``W`` or ``weights``, a cell array of ``neurons x inputs`` matrices (one per layer);
* biases: ``b`` or ``bias``, a cell array of vectors;
* activations: ``act_fcns``, ``activation_fcns``, ``activations`` or ``activation``, a cell
  array of names or a char matrix with one name per row (``relu``/``poslin``,
  ``tanh``/``tansig``, ``sigmoid``/``logsig``, ``linear``/``purelin``/``identity``,
  ``softplus``);
* optional scaling vectors ``input_offset``, ``input_gain``, ``output_gain``,
  ``output_offset`` (as in the YAML format).

There is no default for the activations: a file without them is an error saying what to add.
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np

from ...fileio import MAX_BINARY_BYTES
from ...model.yamlio import YamlDoc
from .common import bare_doc

WEIGHT_KEYS, BIAS_KEYS = ("W", "weights"), ("b", "bias")
ACT_KEYS = ("act_fcns", "activation_fcns", "activations", "activation")
SCALING_KEYS = ("input_offset", "input_gain", "output_gain", "output_offset")
_NAMES = {"poslin": "relu", "identity": "linear"}

V5 = b"MATLAB 5.0 MAT-file"
V73 = b"MATLAB 7.3 MAT-file"
HDF5 = b"\x89HDF\r\n\x1a\n"


def _cells(value) -> list:
    """A cell array (object ndarray, one row or column) as a list, in MATLAB's order; a
    plain array is one cell."""
    if isinstance(value, np.ndarray) and value.dtype == object:
        return list(value.ravel(order="F"))
    return [value]


def _string(value) -> str | None:
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, np.ndarray) and value.dtype.kind == "U" and value.size == 1:
        return str(value.ravel()[0]).strip()
    return None


def _activations(doc: YamlDoc, value, key: str) -> list[str]:
    if isinstance(value, np.ndarray) and value.dtype.kind == "U":
        names = [str(v).strip() for v in value.ravel()]       # a char matrix: one name a row
    else:
        names = [_string(v) for v in _cells(value)]
    if any(n is None for n in names):
        raise doc.error(f"'{key}' must be a cell array of activation names or a char matrix",
                        (key,))
    return [_NAMES.get(n.lower(), n.lower()) for n in names]


def _struct_fields(value) -> dict | None:
    """A 1 x 1 MATLAB struct as a dict of its fields, else ``None``."""
    if isinstance(value, np.ndarray) and value.dtype.names and value.size == 1:
        item = value.ravel()[0]
        return {name: item[name] for name in value.dtype.names}
    return None


def _container(doc: YamlDoc, top: dict) -> tuple[dict, str]:
    def has(fields: dict) -> bool:
        return any(k in fields for k in WEIGHT_KEYS) and any(k in fields for k in BIAS_KEYS)
    if has(top):
        return top, ""
    found = [(k, f) for k, v in top.items() if (f := _struct_fields(v)) is not None and has(f)]
    if len(found) != 1:
        raise doc.error(
            f"found the variables {', '.join(sorted(top)) or '(none)'}; a network .mat holds "
            f"weights ({' or '.join(WEIGHT_KEYS)}) and biases ({' or '.join(BIAS_KEYS)}) cell "
            "arrays and activation names (" + ", ".join(ACT_KEYS) + "), at the top level or in "
            "one struct" + (f" (several structs have them: {[k for k, _ in found]})"
                            if found else ""))
    return found[0][1], found[0][0] + "."


def _first(fields: dict, keys: tuple[str, ...]) -> tuple[str | None, object]:
    for k in keys:
        if k in fields:
            return k, fields[k]
    return None, None


def _expanded_size(raw: bytes, budget: int) -> int:
    """The bytes the v5 file's variables take once decompressed, counted up to ``budget``
    (``-v7`` compresses each variable with zlib: a small file may expand without bound)."""
    endian = "<" if raw[126:128] == b"IM" else ">"
    pos, total = 128, 0
    while pos + 8 <= len(raw) and total <= budget:
        kind, size = struct.unpack(endian + "II", raw[pos:pos + 8])
        body = raw[pos + 8:pos + 8 + size]
        if kind == 15:                             # miCOMPRESSED: one zlib stream
            inflate, data = zlib.decompressobj(), body
            while total <= budget:
                try:
                    out = inflate.decompress(data, 1 << 20)
                except zlib.error:
                    break                          # damaged: loadmat says so
                total += len(out)
                data = inflate.unconsumed_tail
                if not data and len(out) < 1 << 20:
                    break
            pos += 8 + size
        else:
            total += size
            pos += 8 + size + (-size % 8)          # uncompressed elements are 8-byte aligned
    return total


def read_mat(path: Path, raw: bytes) -> YamlDoc:
    """The MAT-file ``raw`` as a ``symbarrier-network: 1`` mapping."""
    doc = bare_doc(path, None)
    if raw.startswith(V73) or raw.startswith(HDF5) or raw[512:520] == HDF5:
        raise doc.error("this is an HDF5 file (MATLAB -v7.3, or Keras .h5), which is not read; "
                        "in MATLAB save it with save(FILE, ..., '-v7'); convert a Keras model "
                        "to ONNX with tf2onnx")
    if _expanded_size(raw, MAX_BINARY_BYTES) > MAX_BINARY_BYTES:
        raise doc.error(f"the MAT-file's variables decompress to more than "
                        f"{MAX_BINARY_BYTES >> 20} MiB, the limit for network files")
    from scipy.io import loadmat
    try:
        top = loadmat(io.BytesIO(raw), squeeze_me=False, chars_as_strings=True)
    except Exception as err:      # scipy raises many types for a damaged file
        raise doc.error(f"cannot read the MAT-file ({type(err).__name__}: {str(err)[:200]}); "
                        "save it with save(FILE, ..., '-v7')") from err
    top = {k: v for k, v in top.items() if not k.startswith("__")}
    fields, prefix = _container(doc, top)
    wkey, W = _first(fields, WEIGHT_KEYS)
    bkey, b = _first(fields, BIAS_KEYS)
    akey, acts = _first(fields, ACT_KEYS)
    if akey is None:
        raise doc.error(f"no activation names: add a cell array {prefix}act_fcns with one name "
                        "per layer, e.g. {'relu', 'relu', 'linear'} (NNV's examples use ReLU "
                        "hidden layers and a linear output)")
    weights, biases = _cells(W), _cells(b)
    names = _activations(doc, acts, prefix + akey)
    if not len(weights) == len(biases) == len(names):
        raise doc.error(f"{prefix}{wkey} has {len(weights)} matrices, {prefix}{bkey} "
                        f"{len(biases)} vectors and {prefix}{akey} {len(names)} names; give "
                        "one of each per layer")
    layers = []
    for k, (w, v, a) in enumerate(zip(weights, biases, names)):
        for what, arr in ((f"{prefix}{wkey}{{{k + 1}}}", w), (f"{prefix}{bkey}{{{k + 1}}}", v)):
            if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
                raise doc.error(f"{what} must be a real numeric array", (what,))
        if v.ndim > 2 or (v.ndim == 2 and min(v.shape) > 1):
            raise doc.error(f"{prefix}{bkey}{{{k + 1}}} must be a vector, got shape "
                            f"{list(v.shape)}", (f"{prefix}{bkey}{{{k + 1}}}",))
        layers.append({"weights": np.asarray(w, float), "bias": np.asarray(v, float).ravel(),
                       "activation": a})
    out: dict = {"symbarrier-network": 1, "layers": layers}
    for key in SCALING_KEYS:
        if key in fields:
            out[key] = np.asarray(fields[key]).ravel() if isinstance(fields[key], np.ndarray) \
                else fields[key]
    doc.data = out
    return doc
