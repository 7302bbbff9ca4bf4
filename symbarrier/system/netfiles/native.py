"""The ``symbarrier-network: 1`` files: YAML, JSON, and ``.npz`` arrays ``W1 b1 W2 b2 ...``
with ``activations`` (required: there is no default activation, as in the ``.mat`` reader);
a bias may be a vector or an ``(n, 1)``/``(1, n)`` matrix (read as a vector)."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from ...errors import ModelFileError
from ...fileio import MAX_BINARY_BYTES
from ...model.yamlio import YamlDoc, no_duplicate_keys
from .common import bare_doc

NPZ_KEYS = ("activations", "inputs", "outputs", "input_offset", "input_gain", "output_gain",
            "output_offset")


def read_json(path: Path, text: str) -> YamlDoc | None:
    """The JSON document in ``text``, or ``None`` when ``text`` is not JSON (then it is read as
    YAML: PyYAML, a YAML 1.1 reader, would take JSON's ``1e-5`` for a string)."""
    try:
        data = json.loads(text, object_pairs_hook=no_duplicate_keys)
    except (ValueError, RecursionError):
        return None
    return bare_doc(path, data)


def _npz_arrays(path: Path, data: bytes) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` (a zip of ``.npy`` files), read with bounded memory."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, ValueError, OSError) as err:
        raise ModelFileError(f"not a valid .npz file (numpy.savez writes a zip archive of .npy "
                             f"arrays): {err}", file=str(path)) from err
    names = [info.filename for info in infos]
    if any(n.endswith("data.pkl") for n in names) and not any(n.endswith(".npy") for n in names):
        raise ModelFileError("this is a PyTorch file (torch.save), which holds pickled Python "
                             "code and is not read; export the network with torch.onnx.export "
                             "and give the .onnx file", file=str(path))
    total = sum(info.file_size for info in infos)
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


def read_npz(path: Path, raw: bytes) -> YamlDoc:
    """The ``.npz`` arrays as a ``symbarrier-network: 1`` mapping (numpy arrays kept)."""
    doc = bare_doc(path, None)
    data = _npz_arrays(path, raw)
    for key in data:
        if key not in NPZ_KEYS and not (key[:1] in "Wb" and key[1:].isdigit()):
            raise doc.error(f"unknown array '{key}' in the .npz; expected W1 b1 W2 b2 ... and "
                            f"optionally {', '.join(sorted(NPZ_KEYS))}", (key,))
    acts = _strings(doc, data["activations"], "activations") if "activations" in data else None
    layers, k = [], 1
    while f"W{k}" in data or f"b{k}" in data:
        for name in (f"W{k}", f"b{k}"):
            if name not in data:
                raise doc.error(f"layer {k} needs both W{k} and b{k}; {name} is missing", (name,))
        bias = data[f"b{k}"]
        if bias.ndim == 2 and 1 in bias.shape:     # a column or row vector, as .mat allows
            bias = bias.ravel()
        layers.append({"weights": data[f"W{k}"], "bias": bias,
                       "activation": acts[k - 1] if acts and k <= len(acts) else None})
        k += 1
    extra = [key for key in data if key[:1] in "Wb" and key[1:].isdigit() and int(key[1:]) >= k]
    if extra:
        raise doc.error(f"arrays {', '.join(sorted(extra))} do not follow W1 b1 ... W{k - 1} "
                        f"b{k - 1} without a gap", (extra[0],))
    if acts is None:     # no default: a tanh network must not be read as a linear one
        names = ", ".join(f'"{a}"' for a in ["tansig"] * (len(layers) - 1) + ["purelin"])
        raise doc.error(f"no 'activations' array: the .npz must name each layer's activation;"
                        f" save it with activations=np.array([{names}]) (one per layer, e.g. "
                        "tanh, relu, linear)", ("activations",))
    if len(acts) != len(layers):
        raise doc.error(f"'activations' lists {len(acts)} names for {len(layers)} layers",
                        ("activations",))
    out: dict = {"symbarrier-network": 1, "layers": layers}
    for key in ("inputs", "outputs"):
        if key in data:
            out[key] = _strings(doc, data[key], key)
    for key in ("input_offset", "input_gain", "output_gain", "output_offset"):
        if key in data:
            out[key] = data[key]
    doc.data = out
    return doc
