"""Network-file readers: each turns one format into a ``symbarrier-network: 1`` mapping.

:func:`read_network_file` reads the file once (bounded, :mod:`symbarrier.fileio`) and picks
the reader by content, not by suffix: a zip archive is NPZ, ``MATLAB 5.0 MAT-file`` a
MAT-file (an HDF5 signature is refused with a hint), a protobuf starting with field 1
(``ir_version``) ONNX, text whose first non-``//`` line is four integers NNet, text that
parses as JSON JSON, and other text YAML.  Formats without names (ONNX, NNet, MAT) leave
``inputs`` and ``outputs`` out; :mod:`symbarrier.system.network` fills them in from the model.
"""

from __future__ import annotations

from pathlib import Path

from ...errors import ModelFileError
from ...fileio import MAX_BINARY_BYTES, MAX_NETWORK_TEXT_BYTES, read_file_bytes
from ...model.yamlio import YamlDoc
from .common import FORMATS, no_format
from .matlab import HDF5, V5, V73, read_mat
from .native import read_json, read_npz
from .nnet import looks_like_nnet, read_nnet
from .onnxfile import read_onnx

__all__ = ["FORMATS", "detect", "read_network_file"]
#: what a file's suffix promises, for the error when its content is something else
_BINARY = {".npz": "not a valid .npz file (numpy.savez writes a zip archive of .npy arrays)",
           ".mat": "not a MATLAB MAT-file (it must start with 'MATLAB 5.0 MAT-file'; save it "
                   "with save(FILE, ..., '-v7'))",
           ".onnx": "not a valid ONNX model (a protobuf ModelProto; export with "
                    "torch.onnx.export or tf2onnx)"}


def _hint(path: Path) -> str:
    """Where the file was looked for (a relative path in a model file is read from the model
    file's folder; in a mapping without ``source``, from the current folder)."""
    return f" (looked for {path.absolute()})"


def detect(raw: bytes, suffix: str = "") -> str:
    """The format of the file content ``raw``: ``npz``, ``mat``, ``hdf5``, ``onnx``, ``nnet``,
    ``text`` (JSON or YAML) or ``unknown``; ``suffix`` decides only when content does not."""
    if raw[:4] in (b"PK\x03\x04", b"PK\x05\x06"):
        return "npz"
    if raw.startswith(V5):
        return "mat"
    if raw.startswith(V73) or raw.startswith(HDF5) or raw[512:520] == HDF5:
        return "hdf5"
    if raw[:1] == b"\x08":                    # protobuf field 1, varint: ModelProto.ir_version
        return "onnx"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return "onnx" if suffix == ".onnx" else "unknown"
    return "nnet" if looks_like_nnet(text) else "text"


def read_network_file(path: str | Path) -> tuple[YamlDoc, str]:
    """The network file ``path`` as a document holding a ``symbarrier-network: 1`` mapping,
    and its format name."""
    path = Path(path)
    raw = read_file_bytes(path, "network file", MAX_BINARY_BYTES, _hint(path))
    kind = detect(raw, path.suffix.lower())
    if kind == "npz":
        return read_npz(path, raw), "NPZ"
    if kind in ("mat", "hdf5"):
        return read_mat(path, raw), "MAT"
    if kind == "onnx":
        return read_onnx(path, raw), "ONNX"
    suffix = path.suffix.lower()
    if kind in ("text", "unknown") and suffix in _BINARY:
        what = "text" if kind == "text" else "binary data"
        raise ModelFileError(f"{_BINARY[suffix]}: its content is {what} of no known kind, not "
                             "the format its name says", file=str(path))
    if kind == "unknown":
        raise no_format(path, "it is binary data of no known kind")
    if len(raw) > MAX_NETWORK_TEXT_BYTES:
        raise ModelFileError(f"network file is {len(raw)} bytes of text, larger than the limit "
                             f"of {MAX_NETWORK_TEXT_BYTES >> 20} MiB for YAML, JSON and NNet "
                             "networks", file=str(path))
    text = raw.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    if kind == "nnet":
        return read_nnet(path, text), "NNet"
    if text.lstrip()[:1] in ("{", "[") and path.suffix.lower() != ".json":
        doc = read_json(path, text)
        if doc is not None:
            return doc, "JSON"
    return YamlDoc(path, "network file", MAX_NETWORK_TEXT_BYTES, _hint(path)), "YAML"
