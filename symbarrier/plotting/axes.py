"""Which two states a phase portrait shows, where the other states are sliced, whether the
two axes are drawn to the same scale, and which files a plot can be written to."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SymbarrierError, UsageError
from ..model.spec import ModelSpec
from ..system.sets import rejection_sample

#: the output formats, chosen by the suffix of the file name (vector: .svg, .pdf)
FORMATS = (".png", ".svg", ".pdf")
#: equal aspect when the two axis spans differ by at most this factor (the model file has no
#: units per state, so comparable ranges stand in for "same units")
EQUAL_ASPECT_RATIO = 3.0


def parse_axes(states: tuple[str, ...], text: str | None, option: str = "--axes") \
        -> tuple[int, int]:
    """``"a,b"`` (state names or 0-based indices) as two distinct state indices; ``None``
    means the first two states.  Bad text is a :class:`UsageError` naming ``option`` and the
    valid names."""
    valid = ", ".join(states)
    if len(states) < 2:
        raise UsageError(f"{option}: a phase portrait needs two states; the model has "
                         f"{len(states)} ({valid})", key=option.lstrip("-"))
    if text is None:
        return 0, 1
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise UsageError(f"{option} expects two states separated by a comma (A,B), got "
                         f"'{text}'; the states are {valid}", key=option.lstrip("-"))
    dims = tuple(_state_index(states, p, option) for p in parts)
    if dims[0] == dims[1]:
        raise UsageError(f"{option}: give two different states, got '{text}'; the states "
                         f"are {valid}", key=option.lstrip("-"))
    return dims  # type: ignore[return-value]


def _state_index(states: tuple[str, ...], word: str, option: str) -> int:
    if word in states:
        return states.index(word)
    if word.isdigit() and int(word) < len(states):
        return int(word)
    raise UsageError(f"{option}: unknown state '{word}'; the states are {', '.join(states)} "
                     f"(or their indices 0..{len(states) - 1})", key=option.lstrip("-"))


def check_output(path: str | Path | None, option: str) -> None:
    """A plot file name must end in one of :data:`FORMATS` (checked before any work)."""
    if path is not None and Path(path).suffix.lower() not in FORMATS:
        raise UsageError(f"{option} {path}: the suffix chooses the format; use one of "
                         f"{', '.join(FORMATS)}", key=option.lstrip("-"))


def slice_point(spec: ModelSpec) -> tuple[np.ndarray, str]:
    """``(point, what it is)``: the full state at which the other states are fixed, a point of
    ``X0`` when one is found, so that the slice cuts ``X0``: the centre of ``X0``'s enclosing
    box when it lies in ``X0``, else the first union member's centre that does, else a
    random point of ``X0`` (seed 0), else the domain's centre."""
    D = spec.domain
    n = D.lo.size
    X0 = spec.initial

    def inside(p: np.ndarray) -> bool:
        return bool(np.all(p >= D.lo) and np.all(p <= D.hi) and X0.contains(p[None, :])[0])
    box = X0.enclosure(n)
    if box is not None and inside(0.5 * (box[0] + box[1])):
        return 0.5 * (box[0] + box[1]), "the centre of X0"
    for k, member in enumerate(getattr(X0, "members", ())):
        sub = member.enclosure(n)
        if sub is not None and inside(0.5 * (sub[0] + sub[1])):
            return 0.5 * (sub[0] + sub[1]), f"the centre of X0's member {k + 1}"
    lo, hi = (D.lo, D.hi) if box is None else (np.maximum(D.lo, box[0]),
                                                np.minimum(D.hi, box[1]))
    try:                                           # at most 100 000 tries
        return rejection_sample(np.random.default_rng(0), 1, lo, hi, X0.contains, "X0", 25,
                                batch=4096)[0], "a random point of X0"
    except SymbarrierError:
        return 0.5 * (D.lo + D.hi), "the centre of the domain (no point of X0 found)"


def view(spec: ModelSpec, dims: tuple[int, int], pad: float = 0.08) \
        -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of the two axes: the domain box widened by ``pad`` of its span."""
    D = spec.domain
    idx = list(dims)
    span = D.hi[idx] - D.lo[idx]
    return D.lo[idx] - pad * span, D.hi[idx] + pad * span


def equal_aspect(spec: ModelSpec, dims: tuple[int, int]) -> bool:
    """Same scale on both axes when the domain spans differ by at most
    :data:`EQUAL_ASPECT_RATIO` (then a ball is drawn as a circle)."""
    D = spec.domain
    a, b = (float(D.hi[i] - D.lo[i]) for i in dims)
    return max(a, b) <= EQUAL_ASPECT_RATIO * min(a, b)
