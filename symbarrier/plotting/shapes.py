"""Exact 2-D slices of the sets as vector paths (a box is a rectangle, a ball a circle,
``outside_box`` the view minus a rectangle, a union the members' paths), so the edges of
``X0``, ``U`` and the domain are drawn as lines, not traced on a grid.  Sets without a
known slice (inequalities, formulas) return ``None``; the caller contours their membership
on a grid instead."""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path as MplPath

from ..system.sets import Ball, Box, Inequalities, OutsideBox, StateSet, Union


def slice_path(s: StateSet, dims: tuple[int, int], point: np.ndarray,
               view: tuple[np.ndarray, np.ndarray]) -> MplPath | None:
    """The set ``s`` cut by the plane through ``point`` spanned by the states ``dims``,
    clipped to the rectangle ``view``: a path (outer contours counter-clockwise, holes
    clockwise, so the nonzero fill rule fills it), an empty path when the cut is empty, or
    ``None`` when this set kind has no exact slice."""
    others = [k for k in range(point.size) if k not in dims]
    if isinstance(s, Box):
        return _box(s.lo, s.hi, dims, others, point, view)
    if isinstance(s, OutsideBox):
        inner = _box(s.box.lo, s.box.hi, dims, others, point, view)
        outer = _rect(view[0], view[1])
        if not len(inner.vertices):
            return outer
        return MplPath.make_compound_path(outer, _reverse(inner))
    if isinstance(s, Ball):
        c = np.asarray(s.center, float)
        r2 = float(s.radius) ** 2 - float(np.sum((point[others] - c[others]) ** 2))
        if r2 < 0:
            return _empty()
        circle = MplPath.circle((c[dims[0]], c[dims[1]]), np.sqrt(r2), readonly=False)
        return circle
    if isinstance(s, Union):
        parts = [slice_path(m, dims, point, view) for m in s.members]
        if any(p is None for p in parts):
            return None
        parts = [p for p in parts if len(p.vertices)]
        return MplPath.make_compound_path(*parts) if parts else _empty()
    return None


def _box(lo, hi, dims, others, point, view) -> MplPath:
    """``[lo, hi]`` cut at ``point`` (empty unless every other state is within its bounds),
    clipped to the view (infinite bounds end at the view's edge)."""
    if np.any(point[others] < lo[others]) or np.any(point[others] > hi[others]):
        return _empty()
    idx = list(dims)
    a = np.maximum(lo[idx], view[0])
    b = np.minimum(hi[idx], view[1])
    if np.any(a > b):
        return _empty()
    return _rect(a, b)


def _rect(a: np.ndarray, b: np.ndarray) -> MplPath:
    """The rectangle ``[a, b]``, counter-clockwise."""
    return MplPath([(a[0], a[1]), (b[0], a[1]), (b[0], b[1]), (a[0], b[1]), (a[0], a[1])],
                   closed=True)


def _reverse(p: MplPath) -> MplPath:
    """The closed polygon ``p`` traversed the other way round (a hole)."""
    return MplPath(p.vertices[::-1].copy(), closed=True)


def _empty() -> MplPath:
    return MplPath(np.zeros((0, 2)))


def margin(s: StateSet, X: np.ndarray) -> np.ndarray | None:
    """A continuous function of the points ``X (N, n)`` that is ``<= 0`` on ``s`` and ``> 0``
    off it (up to the set's boundary), for contouring sets without an exact slice with
    interpolated, smooth edges; ``None`` for set kinds without one (then the membership mask
    is contoured)."""
    if isinstance(s, Box):
        return np.max(np.maximum(s.lo - X, X - s.hi), axis=1)
    if isinstance(s, OutsideBox):
        inner = margin(s.box, X)
        return None if inner is None else -inner
    if isinstance(s, Ball):
        return np.linalg.norm(X - np.asarray(s.center, float), axis=1) - float(s.radius)
    if isinstance(s, Inequalities):
        return np.max(np.asarray(s.g(X.T), float).reshape(len(s.strict), -1), axis=0)
    if isinstance(s, Union):
        parts = [margin(m, X) for m in s.members]
        return None if any(p is None for p in parts) else np.min(parts, axis=0)
    return None
