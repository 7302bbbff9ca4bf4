"""Phase portraits in the style of the paper's Fig. 4: the domain, ``X0`` (green), ``U``
(red), ``{W <= l}`` (shaded) with its edge ``{W = l}``, the simulated trajectories (blue,
a dot at the start) and a falsifying witness trajectory (orange).  The legend and a caption
that says what the picture shows sit outside the data.  The file format follows the suffix
(``.png``, or vector ``.svg`` / ``.pdf``)."""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch, Rectangle

from ..model.spec import ModelSpec
from ..simulation import Traces
from .axes import check_output, equal_aspect, slice_point, view
from .shapes import margin, slice_path

GREEN, RED, BLUE, ORANGE, SHADE = "#2ca02c", "#d62728", "#1f77b4", "#ff7f0e", "#9ecae1"
#: a trace is drawn until it leaves the view widened by this many view spans on each side
#: (cut exactly on its segment, so the drawn line is the same straight piece)
FAR = 10.0


def plot_phase(spec: ModelSpec, traces: Traces | None, out: str | Path, *,
               w_function: Callable | None = None, level: float | None = None,
               dims: tuple[int, int] = (0, 1), title: str | None = None, grid: int = 300,
               witness: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """Draw :func:`phase_figure` and save it to ``out`` (format by suffix); returns the path."""
    check_output(out, "plot file")
    fig = phase_figure(spec, traces, w_function=w_function, level=level, dims=dims,
                       title=title, grid=grid, witness=witness)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    return out


def phase_figure(spec: ModelSpec, traces: Traces | None, *,
                 w_function: Callable | None = None, level: float | None = None,
                 dims: tuple[int, int] = (0, 1), title: str | None = None, grid: int = 300,
                 witness: tuple[np.ndarray, np.ndarray] | None = None) -> Figure:
    """The phase portrait of the states ``dims`` as a matplotlib ``Figure``.

    With more than two states the sets and ``{W <= l}`` are the slice through
    :func:`~symbarrier.plotting.axes.slice_point` (its values are written in the caption) and
    the trajectories are projected.  ``w_function`` maps points ``(n, N)`` to ``W``.
    ``witness`` is ``(times (T,), states (T, n))`` of a trajectory from ``X0`` into ``U``.
    """
    fig = Figure(figsize=(9.0, 5.8))
    ax = fig.add_axes((0.08, 0.22, 0.60, 0.70))
    point, where = slice_point(spec)
    lo, hi = view(spec, dims)
    A, B, X = _grid(point, dims, lo, hi, grid)
    handles = _sets(ax, spec, dims, point, (lo, hi), A, B, X)
    if w_function is not None and level is not None:
        handles += _level_set(ax, w_function, level, A, B, X)
    if traces is not None and len(traces.states):
        handles += _traces(ax, traces.states[:, list(dims), :], lo, hi)
    if witness is not None:
        handles += _witness(ax, np.asarray(witness[1], float)[:, list(dims)], lo, hi)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(spec.states[dims[0]])
    ax.set_ylabel(spec.states[dims[1]])
    ax.set_title(title or spec.name)
    ax.set_aspect("equal" if equal_aspect(spec, dims) else "auto", adjustable="box")
    ax.grid(alpha=0.3)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.03, 1.0),
              borderaxespad=0.0, fontsize=8)
    text = caption(spec, dims, point, traces, level if w_function is not None else None,
                   witness is not None, where)
    fig.text(0.02, 0.02, text, fontsize=7.5, ha="left", va="bottom")
    return fig


def caption(spec: ModelSpec, dims: tuple[int, int], point: np.ndarray,
            traces: Traces | None, level: float | None, witness: bool,
            where: str = "the centre of X0") -> str:
    """What the figure shows, in words, wrapped to lines of at most 120 characters."""
    names = spec.states
    parts = []
    others = [k for k in range(len(names)) if k not in dims]
    if others:
        values = ", ".join(f"{names[k]} = {point[k]:.4g}" for k in others)
        parts.append(f"Slice at {values} ({where}): the sets"
                     + (" and {W ≤ l}" if level is not None else "")
                     + f" are cut there; the trajectories move in all {len(names)} states "
                     f"and are projected onto ({names[dims[0]]}, {names[dims[1]]}).")
    if traces is not None and len(traces.states):
        parts.append(f"Blue: {len(traces.states)} simulated trajectories ({traces.method or '?'}"
                     f", {traces.timepts[-1]:g} s) from random points of the domain outside X0 "
                     "and U (dot: start), drawn up to where they escape to infinity, if they "
                     "do.")
        if level is not None:
            parts.append("A trajectory that starts outside {W ≤ l} may enter U: the "
                         "certificate is about X0 only, and says that every trajectory "
                         "starting in X0 stays in {W ≤ l}, which does not meet U.")
    if witness:
        parts.append("Orange: a trajectory from X0 that reaches U (the witness that the "
                     "system is unsafe).")
    return "\n".join(textwrap.fill(p, 120) for p in parts)


def _grid(point, dims, lo, hi, grid):
    """Mesh ``A, B`` over the view and the full states ``X (grid^2, n)`` of the slice."""
    A, B = np.meshgrid(np.linspace(lo[0], hi[0], grid), np.linspace(lo[1], hi[1], grid))
    X = np.tile(point, (A.size, 1))
    X[:, dims[0]], X[:, dims[1]] = A.ravel(), B.ravel()
    return A, B, X


def _sets(ax, spec, dims, point, lims, A, B, X) -> list:
    """``U``, ``X0`` (exact paths where the set kind allows, else contoured) and the domain."""
    handles = []
    for s, color, label in ((spec.unsafe, RED, "unsafe set $U$"),
                            (spec.initial, GREEN, "initial set $X_0$")):
        path = slice_path(s, dims, point, lims)
        if path is None:
            _contour_set(ax, s, A, B, X, color)
        elif len(path.vertices):
            ax.add_patch(PathPatch(path, fc=color, ec=color, alpha=0.4, lw=1.0))
        handles.append(Patch(fc=color, ec=color, alpha=0.4, label=label))
    D = spec.domain
    i, j = dims
    ax.add_patch(Rectangle((D.lo[i], D.lo[j]), D.hi[i] - D.lo[i], D.hi[j] - D.lo[j],
                           fill=False, ls="--", lw=1.2, ec="k"))
    handles.append(Patch(fill=False, ls="--", ec="k", label="domain"))
    return handles


def _contour_set(ax, s, A, B, X, color) -> None:
    """A set without an exact slice: its :func:`~symbarrier.plotting.shapes.margin` contoured at
    0 (interpolated edges), else its membership mask."""
    m = margin(s, X)
    if m is None or not np.isfinite(m).any():
        m = np.where(s.contains(X), -1.0, 1.0)
    m = np.where(np.isfinite(m), m, 1.0).reshape(A.shape)
    if m.min() <= 0:
        ax.contourf(A, B, m, levels=[min(m.min(), -1e-300), 0.0], colors=[color], alpha=0.4)
        ax.contour(A, B, m, levels=[0.0], colors=[color], linewidths=1.0)


def _level_set(ax, w_function, level, A, B, X) -> list:
    """``{W <= l}`` shaded and its edge ``{W = l}`` drawn (contour paths, vector output)."""
    Wv = np.asarray(w_function(X.T), float).reshape(A.shape)
    low = np.nanmin(Wv) if np.isfinite(Wv).any() else np.inf
    if low < level:
        ax.contourf(A, B, Wv, levels=[low, level], colors=[SHADE], alpha=0.5, zorder=0.8)
        ax.contour(A, B, Wv, levels=[level], colors=["k"], linewidths=1.8)
    return [Patch(fc=SHADE, alpha=0.5, ec="k", label=f"$\\{{W \\leq l\\}}$, l = {level:.4g}")]


def _traces(ax, S: np.ndarray, lo, hi) -> list:
    """All trajectories ``S (N, 2, T)`` as one line (NaN between them), a dot at each start."""
    pieces = [_cut_far(S[k, 0], S[k, 1], lo, hi) for k in range(len(S))]
    xs = np.concatenate([np.append(p[0], np.nan) for p in pieces])
    ys = np.concatenate([np.append(p[1], np.nan) for p in pieces])
    ax.plot(xs, ys, color=BLUE, lw=0.7, alpha=0.8)
    ax.plot(S[:, 0, 0], S[:, 1, 0], ".", color=BLUE, ms=3)
    return [Line2D([], [], color=BLUE, lw=0.7, marker=".", ms=4,
                   label="trajectories (dot: start)")]


def _witness(ax, P: np.ndarray, lo, hi) -> list:
    """The witness ``P (T, 2)``: a thick line, a star at its start in ``X0``, a cross at its
    end in ``U``."""
    x, y = _cut_far(P[:, 0], P[:, 1], lo, hi)
    ax.plot(x, y, color=ORANGE, lw=2.4, zorder=5)
    ax.plot(P[0, 0], P[0, 1], "*", color=ORANGE, ms=11, mec="k", zorder=6)
    ax.plot(P[-1, 0], P[-1, 1], "X", color=ORANGE, ms=9, mec="k", zorder=6)
    return [Line2D([], [], color=ORANGE, lw=2.4, marker="*", ms=9, mec="k",
                   label="witness: X0 to U (* start, X end)")]


def _cut_far(x: np.ndarray, y: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The finite prefix of one trajectory, ending where it first leaves the view widened by
    :data:`FAR` spans (that last point moved back along its segment onto the widened box, so
    the drawn line is unchanged on screen and no huge coordinate reaches the renderer)."""
    ok = np.isfinite(x) & np.isfinite(y)
    stop = int(np.argmin(ok)) if not ok.all() else len(x)
    x, y = x[:stop], y[:stop]
    span = np.asarray(hi) - np.asarray(lo)
    flo, fhi = np.asarray(lo) - FAR * span, np.asarray(hi) + FAR * span
    out = (x < flo[0]) | (x > fhi[0]) | (y < flo[1]) | (y > fhi[1])
    if not out.any():
        return x, y
    k = int(np.argmax(out))
    if k == 0:
        return x[:0], y[:0]
    p, q = np.array([x[k - 1], y[k - 1]]), np.array([x[k], y[k]])
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.nanmin(np.where(d > 0, (fhi - p) / d, np.where(d < 0, (flo - p) / d, np.inf)))
    end = p + min(max(float(t), 0.0), 1.0) * d
    return np.append(x[:k], end[0]), np.append(y[:k], end[1])
