"""What every network-file reader shares: the error document and the list of formats."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ...errors import ModelFileError
from ...model.yamlio import YamlDoc

#: the formats :func:`symbarrier.system.network.load_network` tells apart by content
FORMATS = ("symbarrier-network YAML or JSON", "NPZ (numpy.savez)", "ONNX", "NNet (ACAS Xu)",
           "MATLAB .mat (v5 / -v7)")


def bare_doc(source: str | Path, data: Any, what: str = "network file") -> YamlDoc:
    """A :class:`YamlDoc` for ``data`` that did not come from YAML text (no key lines): its
    ``error`` names ``source`` and the key path, as for a YAML file."""
    doc = YamlDoc.__new__(YamlDoc)
    doc.path, doc.file, doc.what, doc.lines, doc.data = Path(source), str(source), what, {}, data
    return doc


def no_format(path: str | Path, detail: str) -> ModelFileError:
    """The error for a file whose content matches none of :data:`FORMATS`."""
    return ModelFileError(f"not a network file symbarrier can read: {detail}; the formats read "
                          f"(told apart by content) are {', '.join(FORMATS)}", file=str(path))
