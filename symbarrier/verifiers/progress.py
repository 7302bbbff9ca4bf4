"""Progress reports of long verifier queries, through a hook (the library never prints).

A verifier calls ``hook(ProgressInfo(...))`` only once the query has run for ``after``
seconds, then at most every ``every`` seconds, and once more with ``done=True`` at the end
if it reported anything (so a front end can clear its line).  ``after`` and ``every`` are
read from the hook's attributes of those names when present (default 2.0 and 0.5 s).
``left`` is the fraction of the search region's volume still undecided: the summed volume
of the boxes not yet proved, pruned or refuted, over the volume of the search boxes (in
coordinates scaled by the search region's extent, so degenerate sides count as 1).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

AFTER_S = 2.0
EVERY_S = 0.5


@dataclass(frozen=True)
class ProgressInfo:
    """One progress report of one query."""

    query: str
    boxes: int
    left: float
    seconds: float
    done: bool = False
    workers: int = 1

    @property
    def rate(self) -> float:
        """Boxes per second so far."""
        return self.boxes / self.seconds if self.seconds > 0 else 0.0


ProgressHook = Callable[[ProgressInfo], None]


def scaled_volume(lo: np.ndarray, hi: np.ndarray, scale: np.ndarray,
                  flat: np.ndarray) -> float:
    """``sum_k prod_i w_ki`` with ``w = (hi - lo) / scale``, and ``w = 1`` on the ``flat``
    sides (where the whole search region has zero width)."""
    if not len(lo):
        return 0.0
    w = np.where(flat, 1.0, (hi - lo) / scale)
    return float(np.sum(np.prod(w, axis=1)))


class Ticker:
    """Rate-limited calls of a progress hook (does nothing when the hook is ``None``)."""

    def __init__(self, hook: ProgressHook | None, query: str, lo: np.ndarray, hi: np.ndarray,
                 scale: np.ndarray, t0: float, workers: int = 1) -> None:
        self.hook, self.query, self.t0, self.workers = hook, query, t0, workers
        self.after = float(getattr(hook, "after", AFTER_S))
        self.every = float(getattr(hook, "every", EVERY_S))
        self.scale = scale
        self.flat = np.max(hi - lo, axis=0) <= 0 if len(lo) else np.zeros(0, bool)
        self.total = self.volume(lo, hi) if hook is not None else 1.0
        self.last: float | None = None
        self.left = 1.0

    def due(self) -> bool:
        if self.hook is None:
            return False
        now = time.perf_counter()
        if now - self.t0 < self.after:
            return False
        return self.last is None or now - self.last >= self.every

    def tick(self, boxes: int, lo: np.ndarray, hi: np.ndarray, extra: float = 0.0) -> None:
        """Report ``boxes`` done and the undecided boxes ``lo, hi`` (plus ``extra`` scaled
        volume held elsewhere), if a report is due."""
        if self.due():
            self.emit(boxes, self.volume(lo, hi) + extra)

    def volume(self, lo: np.ndarray, hi: np.ndarray) -> float:
        """Scaled volume of the boxes ``lo, hi`` (see :func:`scaled_volume`)."""
        return scaled_volume(lo, hi, self.scale, self.flat)

    def emit(self, boxes: int, volume: float, done: bool = False) -> None:
        now = time.perf_counter()
        self.last = now
        left = volume / self.total if self.total > 0 else 0.0
        left = self.left if np.isnan(left) else min(max(left, 0.0), 1.0)
        self.left = left
        self.hook(ProgressInfo(self.query, int(boxes), left, now - self.t0, done,
                               self.workers))

    def finish(self, boxes: int, volume: float | None) -> None:
        """The closing report (only if an earlier one was made); ``volume`` ``None``: the
        query stopped undecided, with the last reported fraction left."""
        if self.hook is not None and self.last is not None:
            self.emit(boxes, float("nan") if volume is None else volume, done=True)
