"""Proved relations between sets: ``X0 ⊂ domain`` and ``X0 ∩ U = ∅``.

The barrier argument (:mod:`symbarrier.conditions.barrier`) needs both facts, and neither
may be sampled:

* ``X0 ⊂ domain``: (a) is proved on ``X0`` and the invariance argument lives in the domain;
  a point of ``X0`` outside the domain is covered by nothing.
* ``X0 ∩ U = ∅``: otherwise an initial state is already unsafe.

Both are emptiness questions ``S_1 ∩ ... ∩ S_k ∩ R = ∅`` over a finite union of boxes ``R``,
answered by branch-and-prune with each set's own sound box classification
(:meth:`StateSet.classify`, outward-rounded): a box is pruned when some set is certainly
absent from it.  A point ``p`` counts as a witness only when every set's classification of
the degenerate box ``[p, p]`` says *inside* (sound too), so a reported point is a real one.
Boxes narrower than ``min_width`` (relative) are left undecided; sets that merely touch (a
ball tangent to a face, ``X0`` sharing a face with the domain) end ``undecided``, which is
never ``proved`` — and no barrier certificate can separate touching closed sets anyway.

Every search needs a finite box around ``X0`` (:func:`enclosure`).  Boxes, balls and unions
of them have one; an ``inequalities`` set has one only when, for every state, it has rows of
the form ``x_i <= c`` and ``x_i >= c`` (any of ``x - c``, ``c - x`` shapes, ``<`` or ``<=``);
an ``outside_box`` set is never bounded.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..interval.boxes import bisect
from .sets import Box, StateSet

PROVED, VIOLATED, UNDECIDED = "proved", "violated", "undecided"


@dataclass(frozen=True, eq=False)
class SetRelation:
    """The outcome of one emptiness search: ``status`` is ``proved`` (the intersection is
    empty), ``violated`` (``point`` lies in it, checked soundly) or ``undecided``."""

    status: str
    point: np.ndarray | None
    boxes: int
    message: str = ""

    @property
    def proved(self) -> bool:
        return self.status == PROVED


def enclosure(s: StateSet, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A finite box that contains ``s`` for sure, or ``None`` when none is known (each set
    kind gives its own: :meth:`StateSet.enclosure`)."""
    return s.enclosure(n)


def _witness(sets: Sequence[StateSet], P: np.ndarray,
             accept: Callable[[np.ndarray], np.ndarray] | None) -> np.ndarray | None:
    """The first point of ``P`` that every set classifies as inside (sound) and ``accept``
    (an exact test) admits."""
    ok = np.ones(len(P), bool) if accept is None else np.asarray(accept(P), bool)
    for s in sets:
        if not ok.any():
            return None
        ok &= s.classify(P, P)[0]
    return P[np.argmax(ok)] if ok.any() else None


def prove_empty(sets: Sequence[StateSet], boxes: Sequence[tuple[np.ndarray, np.ndarray]],
                accept: Callable[[np.ndarray], np.ndarray] | None = None,
                max_boxes: int = 200_000, min_width: float = 1e-9) -> SetRelation:
    """Prove ``sets[0] ∩ sets[1] ∩ ... ∩ (union of boxes) = ∅`` (see module docstring).

    ``accept(P)`` restricts the witnesses (exact test, e.g. "strictly outside the domain").
    """
    if not boxes:
        return SetRelation(PROVED, None, 0)
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    scale = np.max(hi - lo, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    count, narrow = 0, 0
    while len(lo):
        count += len(lo)
        keep = np.ones(len(lo), bool)
        for s in sets:
            keep &= ~s.classify(lo, hi)[1]
        lo, hi = lo[keep], hi[keep]
        if not len(lo):
            break
        p = _witness(sets, np.concatenate([0.5 * (lo + hi), lo, hi]), accept)
        if p is not None:
            return SetRelation(VIOLATED, p, count)
        width = (hi - lo) / scale
        split = np.max(width, axis=1) >= min_width
        narrow += int(np.sum(~split))
        lo, hi, width = lo[split], hi[split], width[split]
        if count + 2 * len(lo) > max_boxes:
            return SetRelation(UNDECIDED, None, count,
                               f"undecided: box budget {max_boxes} spent")
        lo, hi = bisect(lo, hi, np.argmax(width, axis=1))
    if narrow:
        return SetRelation(UNDECIDED, None, count,
                           f"undecided: {narrow} boxes narrower than {min_width:g} (relative "
                           "width) could not be classified (do the sets touch?)")
    return SetRelation(PROVED, None, count)


def _outside_slabs(E: tuple[np.ndarray, np.ndarray],
                   D: Box) -> list[tuple[np.ndarray, np.ndarray]]:
    """Closed boxes covering ``E \\ D``: per state, the parts of ``E`` below and above ``D``."""
    out = []
    for i in range(D.lo.size):
        if E[0][i] < D.lo[i]:
            lo, hi = E[0].copy(), E[1].copy()
            hi[i] = min(hi[i], D.lo[i])
            out.append((lo, hi))
        if E[1][i] > D.hi[i]:
            lo, hi = E[0].copy(), E[1].copy()
            lo[i] = max(lo[i], D.hi[i])
            out.append((lo, hi))
    return out


def inside_domain(initial: StateSet, domain: Box, max_boxes: int = 200_000) -> SetRelation:
    """``X0 ⊂ domain``: ``X0 ∩ (E \\ domain) = ∅`` with ``E`` the enclosure of ``X0``."""
    n = domain.lo.size
    E = enclosure(initial, n)
    if E is None:
        hint = ("boxes need finite bounds for every state, an outside_box set is never "
                "bounded, and an inequalities set needs rows such as 'x1 >= -1' and 'x1 <= 1' "
                "for every state")
        return SetRelation(VIOLATED, None, 0, "the initial set is not bounded (or its "
                           f"bounds are not known), so it cannot lie in the domain box: {hint}")
    r = prove_empty([initial], _outside_slabs(E, domain),
                    accept=lambda P: ~domain.contains(P), max_boxes=max_boxes)
    if r.status == VIOLATED:
        return SetRelation(VIOLATED, r.point, r.boxes,
                           f"the initial state {r.point.tolist()} lies outside the domain")
    return r


def meets_unsafe(initial: StateSet, unsafe: StateSet, domain: Box,
                 max_boxes: int = 200_000) -> SetRelation:
    """``X0 ∩ U = ∅``, searched over the enclosure of ``X0`` (or the domain box)."""
    E = enclosure(initial, domain.lo.size) or (domain.lo, domain.hi)
    r = prove_empty([initial, unsafe], [E], max_boxes=max_boxes)
    if r.status == VIOLATED:
        return SetRelation(VIOLATED, r.point, r.boxes,
                           f"the initial state {r.point.tolist()} is in the unsafe set")
    return r
