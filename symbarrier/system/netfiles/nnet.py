"""NNet (the ACAS Xu text format of sisl/NNet) as a ``symbarrier-network: 1`` mapping.

The file: header lines starting with ``//``; ``L, n_in, n_out, max_size``; the ``L + 1``
layer sizes; the unused "symmetric" flag; the ``n_in`` input minima and maxima; the
``n_in + 1`` means and ranges (inputs, then one value for every output); then per layer its
weight rows (one line each) and its biases (one per line).  Hidden layers are ReLU, the last
is linear.  The network computes

    u = range_out * N((clip(y, min, max) - mean) / range) + mean_out.

The clip is written exactly with ReLUs, ``clip(y, a, b) = a + relu(y - a) - relu(y - b)``
(``a <= b``): a first ReLU layer ``[I; I] y - [a; b]`` of ``2 n_in`` neurons, whose
``[I, -I]`` recombination, the normalisation and the first weight layer are folded into one
affine map ``W1 D [I, -I] r + b1 + W1 D (a - mean)`` with ``D = diag(1 / range)`` (each
coefficient rounded once or twice in float64).  The clip is kept even where the model's
domain lies inside ``[min, max]`` (there it is the identity and costs the verifier little),
so the network symbarrier proves is the one the file defines, everywhere.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ...errors import ModelFileError
from ...model.yamlio import YamlDoc
from .common import bare_doc

_SIZES = re.compile(r"^\s*\d+\s*(,\s*\d+\s*){3},?\s*$")


def looks_like_nnet(text: str) -> bool:
    """Header comments (``//``) and then a line of four integers."""
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("//"):
            return bool(_SIZES.match(line))
    return False


class _Lines:
    """The data lines of the file (comments and blank lines skipped), with line numbers."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = str(path)
        self.rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
                     if line.strip() and not line.lstrip().startswith("//")]
        self.pos = 0

    def error(self, message: str, line: int | None = None) -> ModelFileError:
        return ModelFileError(f"NNet file: {message}", file=self.path, line=line)

    def numbers(self, count: int, what: str, integer: bool = False) -> list[float]:
        """The next line as ``count`` comma-separated numbers (a trailing comma is allowed)."""
        if self.pos >= len(self.rows):
            raise self.error(f"the file ends before {what} ({count} numbers expected)")
        line_no, line = self.rows[self.pos]
        self.pos += 1
        fields = [f.strip() for f in line.strip().rstrip(",").split(",")]
        if len(fields) != count:
            raise self.error(f"{what}: expected {count} comma-separated numbers, found "
                             f"{len(fields)}", line_no)
        try:
            values = [int(f) if integer else float(f) for f in fields]
        except ValueError as err:
            raise self.error(f"{what}: {err}", line_no) from err
        if not all(math.isfinite(v) for v in values):
            raise self.error(f"{what}: values must be finite numbers", line_no)
        return values

    def block(self, rows: int, cols: int, what: str) -> np.ndarray:
        if len(self.rows) - self.pos < rows:
            raise self.error(f"the file ends inside {what} ({rows} lines expected, "
                             f"{len(self.rows) - self.pos} left)")
        return np.array([self.numbers(cols, f"{what}, row {i + 1}") for i in range(rows)],
                        dtype=float).reshape(rows, cols)


def read_nnet(path: Path, text: str) -> YamlDoc:
    """The NNet file ``text`` as a ``symbarrier-network: 1`` mapping (see the module doc)."""
    lines = _Lines(path, text)
    n_layers, n_in, n_out, _ = (int(v) for v in lines.numbers(4, "the sizes line", True))
    if n_layers < 1 or n_in < 1 or n_out < 1:
        raise lines.error("the sizes line needs at least one layer, input and output")
    sizes = [int(v) for v in lines.numbers(n_layers + 1, "the layer sizes", True)]
    if sizes[0] != n_in or sizes[-1] != n_out or min(sizes) < 1:
        raise lines.error(f"the layer sizes {sizes} must start with the {n_in} inputs, end "
                          f"with the {n_out} outputs, and be positive")
    needed = sum(2 * s for s in sizes[1:]) + 5
    if len(lines.rows) - lines.pos < needed:
        raise lines.error(f"the layer sizes {sizes} need {needed} more lines; the file has "
                          f"{len(lines.rows) - lines.pos}")
    symmetric = lines.numbers(1, "the symmetric flag", True)[0]
    if symmetric != 0:
        raise lines.error("the symmetric flag is set: symbarrier does not implement the old "
                          "ACAS Xu input flip; write 0 on that line if the network does not "
                          "need it")
    lo = np.array(lines.numbers(n_in, "the input minima"))
    hi = np.array(lines.numbers(n_in, "the input maxima"))
    means = np.array(lines.numbers(n_in + 1, "the means (inputs, then the outputs)"))
    ranges = np.array(lines.numbers(n_in + 1, "the ranges (inputs, then the outputs)"))
    if np.any(lo > hi):
        raise lines.error(f"an input minimum is above its maximum: minima {lo.tolist()}, "
                          f"maxima {hi.tolist()}")
    if np.any(ranges == 0):
        raise lines.error("a range is 0 (the inputs are divided by their ranges)")
    weights, biases = [], []
    for k in range(n_layers):
        weights.append(lines.block(sizes[k + 1], sizes[k], f"layer {k + 1} weights"))
        biases.append(lines.block(sizes[k + 1], 1, f"layer {k + 1} biases").ravel())
    if lines.pos != len(lines.rows):
        raise lines.error("unexpected lines after the last layer", lines.rows[lines.pos][0])
    eye = np.eye(n_in)
    clip = {"weights": np.vstack([eye, eye]), "bias": np.concatenate([-lo, -hi]),
            "activation": "relu"}
    scaled = weights[0] / ranges[:n_in]               # W1 D
    first_w = np.hstack([scaled, -scaled])            # W1 D [I, -I]
    first_b = biases[0] + scaled @ (lo - means[:n_in])
    acts = ["relu"] * (n_layers - 1) + ["linear"]
    layers = [clip, {"weights": first_w, "bias": first_b, "activation": acts[0]}]
    layers += [{"weights": w, "bias": b, "activation": a}
               for w, b, a in zip(weights[1:], biases[1:], acts[1:])]
    return bare_doc(path, {"symbarrier-network": 1, "layers": layers,
                           "output_gain": np.full(n_out, ranges[-1]),
                           "output_offset": np.full(n_out, means[-1])})
