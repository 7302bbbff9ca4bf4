"""The paper's figures: Fig. 3 (CMA-ES training) and Fig. 4 (phase portrait with the barrier).

    python scripts/figures.py [--size 100] [--seed 0] [--out-dir docs]

Fig. 3 is drawn by ``scripts/figures_training.py`` from the 10-neuron training history.
Fig. 4 verifies ``models/dubins/dubins_tansig_<size>.yaml`` with the paper's query (4)
(``lie_region: domain``) and draws the domain, X0 (green), U (red), 40 traces (blue, a dot
at the start) and the certified ``{W <= l}`` (shaded, its edge ``{W = l}`` black).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))


def figure4(size: int, seed: int, out: Path) -> Path:
    import symbarrier
    from symbarrier.conditions.barrier import w_function
    from symbarrier.conditions.from_certificate import template_for_certificate
    from symbarrier.plotting import plot_phase
    from symbarrier.simulation import simulate
    from symbarrier.synth.samplers import seed_states
    from symbarrier.system.closed_loop import build_closed_loop
    model = ROOT / f"models/dubins/dubins_tansig_{size}.yaml"
    spec = symbarrier.load_model(model)
    cert = symbarrier.verify(spec, seed=seed, lie_region="domain")
    if not cert.safe:
        raise SystemExit(f"{model.name} was not certified ({cert.reason}); no Fig. 4")
    loop = build_closed_loop(spec)
    traces = simulate(loop, seed_states(spec, 40, np.random.default_rng(seed)), 10.0, 0.05)
    template = template_for_certificate(spec, loop, cert)
    W = w_function(template, np.array(cert.generator.coefficients))
    title = f"Fig. 4: {size}-neuron tansig controller, certified level set (queries 4-6 proved)"
    return plot_phase(spec, traces, out, w_function=W, level=cert.level, title=title)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out-dir", default=str(ROOT / "docs"))
    args = p.parse_args()
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    import figures_training
    figures_training.main(["--out", str(out / "fig3_training.png")])
    print(f"wrote {out / 'fig3_training.png'}")
    print(f"wrote {figure4(args.size, args.seed, out / 'fig4_phase_portrait.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
