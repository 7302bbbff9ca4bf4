#!/usr/bin/env python
"""The paper's Fig. 3: evolution of the 10-neuron controller during the CMA-ES policy search.

Four panels -- (a) random initial weights, (b) iteration 5, (c) iteration 25, (d) end of
training -- each with the x-y traces of the car on the training path from the training start
states, simulated with the parameter snapshots stored in the training history.

    python scripts/figures_training.py \
        [--history models/dubins/controllers/dubins_tansig_10.history.json] \
        [--out docs/fig3_training.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier.train import dubins  # noqa: E402

PANELS = ((0, "(a) random initial weights"), (5, "(b) at iteration 5"),
          (25, "(c) at iteration 25"), (None, "(d) end of the training"))
COLORS = ("tab:red", "tab:orange", "tab:green", "tab:purple")


def _angle_label(th: float) -> str:
    k = th / (math.pi / 8)
    if abs(k - round(k)) < 1e-9 and round(k) != 0:
        k = int(round(k))
        sign = "-" if k < 0 else ""
        return f"{sign}{'' if abs(k) == 1 else abs(k)}π/8"
    return f"{th:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--history",
                    default=str(ROOT / "models/dubins/controllers/dubins_tansig_10.history.json"))
    ap.add_argument("--out", default=str(ROOT / "docs/fig3_training.png"))
    args = ap.parse_args(argv)

    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    h = json.loads(Path(args.history).read_text())
    cfg = h["config"]
    hidden = h["hidden"]
    path = dubins.Path(np.array(cfg["path"]))
    starts = np.array(cfg["starts"])
    sc = dubins.Scenario(path, dubins.start_states(path, starts), cfg["path_steps"])
    snaps = {s["iteration"]: s for s in h["snapshots"]}

    fig, axes = plt.subplots(1, 4, figsize=(11, 9.2), sharex=True, sharey=True)
    wp = path.waypoints
    extent = []  # per panel: (min xy, max xy) of the traces
    for ax, (it, title) in zip(axes, PANELS):
        snap = h["snapshots"][-1] if it is None else snaps[it]
        params = np.array(snap["parameters"])[None, :]
        path_cost, r = dubins.simulate(params, hidden, sc, dt=cfg["dt"], V=cfg["V"], record=True)
        ax.plot(wp[:, 0], wp[:, 1], "-", color="tab:blue", lw=3, alpha=0.6, label="target path")
        ax.plot(wp[:, 0], wp[:, 1], "o", color="tab:blue", ms=4)
        ax.plot(*path.end, "*", color="tab:blue", ms=14, label="path end")
        for j, (d0, th0) in enumerate(starts):
            ax.plot(r.x[:, 0, j], r.y[:, 0, j], "-", color=COLORS[j % 4], lw=1.4,
                    label=f"car from d_err={d0:+g} m, θ_err={_angle_label(th0)}")
            ax.plot(r.x[0, 0, j], r.y[0, 0, j], "o", color=COLORS[j % 4], ms=5)
            ax.plot(r.x[-1, 0, j], r.y[-1, 0, j], "x", color=COLORS[j % 4], ms=7, mew=2)
        xy = np.stack([r.x[:, 0, :].ravel(), r.y[:, 0, :].ravel()], axis=1)
        extent.append((xy.min(axis=0), xy.max(axis=0)))
        it_label = snap["iteration"]
        ax.set_title(f"{title}\ngeneration {it_label}, cost {snap['cost']:.3g}\n"
                     f"(path part {path_cost[0]:.3g})", fontsize=9.5)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    for ax in axes:
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    lo = np.minimum(wp.min(axis=0), np.min(extent, axis=0)[0]) - 1.0
    hi = np.maximum(wp.max(axis=0), np.max(extent, axis=0)[1]) + 1.0
    lo, hi = np.maximum(lo, wp.min(axis=0) - 10), np.minimum(hi, wp.max(axis=0) + 10)
    axes[0].set_xlim(lo[0], hi[0])
    axes[0].set_ylim(lo[1], hi[1])
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=10, frameon=False)
    fig.suptitle(
        f"Evolution of the {hidden}-neuron tansig controller during the CMA-ES policy search\n"
        f"(population {cfg['population']}, {cfg['iterations']} iterations, seed {cfg['seed']}, "
        f"dt = {cfg['dt']} s, {cfg['path_steps']} steps; o start, x end of the simulation)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 0.94))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
