"""Build the small network controller ``models/dubins/controllers/dubins_small_net.yaml``.

An 8-neuron tanh hidden layer and a linear output, all weights fitted by ridge-regularised
least squares (from a seeded random start) to the saturated linear feedback
``clip(0.5 d + 2 theta, -1, 1)`` on random points of the Dubins domain.  Run:

    python scripts/make_small_network.py [--hidden 8] [--seed 1]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def fit(hidden: int, seed: int):
    """Least-squares fit of all weights (scipy), from a seeded random start."""
    from scipy.optimize import least_squares
    rng = np.random.default_rng(seed)
    d = rng.uniform(-5, 5, 3000)
    th = rng.uniform(-(np.pi / 2 - 0.01), np.pi / 2 - 0.01, 3000)
    Y = np.c_[d, th]
    target = np.clip(0.5 * d + 2 * th, -1.0, 1.0)

    def unpack(p):
        W1 = p[: 2 * hidden].reshape(hidden, 2)
        b1 = p[2 * hidden: 3 * hidden]
        return W1, b1, p[3 * hidden: 4 * hidden][None, :], p[4 * hidden:]

    def fit_error(p):
        W1, b1, W2, b2 = unpack(p)
        return (np.tanh(Y @ W1.T + b1) @ W2.T + b2)[:, 0] - target

    def residual(p):  # ridge penalty keeps the weights moderate (no cancelling giants)
        return np.r_[fit_error(p), 0.5 * p]

    p0 = rng.normal(0, 0.5, 4 * hidden + 1)
    sol = least_squares(residual, p0, method="lm", max_nfev=20000)
    W1, b1, W2, b2 = unpack(sol.x)
    return W1, b1, W2, b2, float(np.max(np.abs(fit_error(sol.x))))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hidden", type=int, default=8)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    import sys
    sys.path.insert(0, str(ROOT))
    from symbarrier.system.network import Layer, Network
    W1, b1, W2, b2, err = fit(args.hidden, args.seed)
    net = Network(("d_err", "theta_err"), ("u",),
                  (Layer(W1, b1, "tansig"), Layer(W2, b2, "purelin")),
                  np.zeros(2), np.ones(2), np.ones(1), np.zeros(1))
    out = ROOT / "models/dubins/controllers/dubins_small_net.yaml"
    net.save(out)
    print(f"wrote {out} (max fit error {err:.3g})")


if __name__ == "__main__":
    main()
