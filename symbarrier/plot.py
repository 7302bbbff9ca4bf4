"""Phase portraits in the style of the paper's Fig. 4: domain, X0 (green), U (red),
traces (blue, ``*`` at the start, ``o`` at the end) and the level set ``{W = l}``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .model.spec import ModelSpec
from .simulate import Traces


def _slice_points(spec: ModelSpec, dims: tuple[int, int], grid: int, pad: float = 0.08):
    D = spec.domain
    i, j = dims
    span = D.hi - D.lo
    a = np.linspace(D.lo[i] - pad * span[i], D.hi[i] + pad * span[i], grid)
    b = np.linspace(D.lo[j] - pad * span[j], D.hi[j] + pad * span[j], grid)
    A, B = np.meshgrid(a, b)
    X = np.zeros((A.size, D.lo.size))
    X[:, i], X[:, j] = A.ravel(), B.ravel()
    return A, B, X


def plot_phase(spec: ModelSpec, traces: Traces | None, out: str | Path, *,
               w_function=None, level: float | None = None, dims: tuple[int, int] = (0, 1),
               title: str | None = None, grid: int = 400) -> Path:
    """Draw the phase portrait and save it as PNG; returns the path.

    For models with more than two states the picture is the slice through the other
    states at 0, and the traces are projected.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    i, j = dims
    fig, ax = plt.subplots(figsize=(7.5, 6))
    A, B, X = _slice_points(spec, dims, grid)
    for s, color in ((spec.unsafe, "#d62728"), (spec.initial, "#2ca02c")):
        mask = s.contains(X).reshape(A.shape).astype(float)
        ax.contourf(A, B, mask, levels=[0.5, 1.5], colors=[color], alpha=0.45)
    D = spec.domain
    ax.add_patch(Rectangle((D.lo[i], D.lo[j]), D.hi[i] - D.lo[i], D.hi[j] - D.lo[j],
                           fill=False, ls="--", lw=1.2, ec="k"))
    handles = [Patch(color="#2ca02c", alpha=0.45, label="initial set $X_0$"),
               Patch(color="#d62728", alpha=0.45, label="unsafe set $U$"),
               Patch(fill=False, ls="--", ec="k", label="domain")]
    if traces is not None and len(traces.states):
        S = traces.states
        for k in range(S.shape[0]):
            ax.plot(S[k, i], S[k, j], color="#1f77b4", lw=0.7, alpha=0.8)
        ok = np.isfinite(S[:, i, :])
        last = np.array([np.flatnonzero(r)[-1] if r.any() else 0 for r in ok])
        ax.plot(S[:, i, 0], S[:, j, 0], "*", color="#1f77b4", ms=6)
        ax.plot(S[np.arange(len(S)), i, last], S[np.arange(len(S)), j, last], "o",
                color="#1f77b4", mfc="none", ms=5)
        handles.append(plt.Line2D([], [], color="#1f77b4", marker="*",
                                  label="traces ($*$ start, o end)"))
    if w_function is not None and level is not None:
        Wv = np.asarray(w_function(X.T)).reshape(A.shape)
        ax.contour(A, B, Wv, levels=[level], colors=["k"], linewidths=2.0)
        handles.append(plt.Line2D([], [], color="k", lw=2, label=f"level set W = {level:.4g}"))
    span = D.hi - D.lo
    ax.set_xlim(D.lo[i] - 0.08 * span[i], D.hi[i] + 0.08 * span[i])
    ax.set_ylim(D.lo[j] - 0.08 * span[j], D.hi[j] + 0.08 * span[j])
    ax.set_xlabel(spec.states[i])
    ax.set_ylabel(spec.states[j])
    ax.set_title(title or spec.name)
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
