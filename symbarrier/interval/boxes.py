"""Operations on batches of boxes ``[lo, hi]`` (arrays ``(B, n)``) shared by the searches."""

from __future__ import annotations

import numpy as np


def bisect(lo: np.ndarray, hi: np.ndarray, dim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split box ``k`` at the midpoint of its side ``dim[k]``: the ``B`` left halves, then
    the ``B`` right halves (their union is the input boxes exactly)."""
    rows = np.arange(len(lo))
    mid = 0.5 * (lo[rows, dim] + hi[rows, dim])
    left_hi, right_lo = hi.copy(), lo.copy()
    left_hi[rows, dim] = mid
    right_lo[rows, dim] = mid
    return np.concatenate([lo, right_lo]), np.concatenate([left_hi, hi])
