"""Helpers of the quadratic candidates (:mod:`.candidates`, :mod:`.sdp`): thinning of sample
rows, and ``W = (x - x*)^T P (x - x*)`` on the faces of a box."""

from __future__ import annotations

import numpy as np


def thin(N: int, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` of ``N`` rows: the first half as given (vertices come
    first in ``initial_samples``), the rest evenly spaced."""
    if N <= limit:
        return np.arange(N)
    h = limit // 2
    return np.concatenate([np.arange(h), h + np.linspace(0, N - h - 1, h).astype(int)])


def face_points(P: np.ndarray, x_star: np.ndarray, lo: np.ndarray,
                hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(points, minima)`` of ``W`` on the hyperplanes ``x_i = b`` of the box's finite faces:
    the minimiser ``x* + (b - x*_i) P^-1 e_i / (P^-1)_ii`` clipped into the box (a face
    point), and the minimum ``(b - x*_i)^2 / (P^-1)_ii`` (a lower bound of ``W`` on the face,
    which lies in the hyperplane)."""
    inv = np.linalg.inv(P)
    pts, mins = [], []
    for i in range(len(lo)):
        for b in (lo[i], hi[i]):
            if np.isfinite(b) and inv[i, i] > 0:
                pts.append(np.clip(x_star + (b - x_star[i]) * inv[:, i] / inv[i, i], lo, hi))
                mins.append((b - x_star[i]) ** 2 / inv[i, i])
    return np.array(pts).reshape(-1, len(lo)), np.array(mins, float)
