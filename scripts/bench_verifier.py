"""Benchmark the built-in verifier on the Lie condition of Dubins tanh controllers.

Rows: tanh networks of 10, 100, 1000 and 10000 hidden neurons (one hidden layer) and 2x1000
(two hidden layers).  The networks are stabilizing by construction: every hidden neuron is
``tanh(k_j (0.5 d + 2 theta) + noise)`` with moderate random gains and perturbations, and the
output is their mean (for 2x1000 the second layer is ``tanh(h1 + small noise)``).  ``W`` comes
from the LP on 3000 uniform samples of the domain.  Each row times ``verifier.check`` of the Lie
condition on the Dubins domain (compile + search), median of ``--repeat`` runs.

    python scripts/bench_verifier.py [--sizes 10 100 1000 10000 2x1000] [--repeat 5] [--json]
    python scripts/bench_verifier.py --model MODEL.yaml --certificate CERT.json
    python scripts/bench_verifier.py --lie-region level_set     # the band (issue 8) rows
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier.model.loader import load_model  # noqa: E402
from symbarrier.system.network import Layer, Network  # noqa: E402

DUBINS = ROOT / "models/dubins/dubins_tanh_expr.yaml"


def make_network(hidden: int, layers: int = 1, seed: int = 0) -> Network:
    """A stabilizing tanh network (see module docstring)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.5, 2.0, hidden)
    W1 = k[:, None] * np.array([0.5, 2.0]) + rng.normal(0, 0.15, (hidden, 2))
    b1 = rng.normal(0, 0.2, hidden)
    net_layers = [Layer(W1, b1, "tansig")]
    for _ in range(layers - 1):
        W = np.eye(hidden) * 1.5 + rng.normal(0, 0.2 / np.sqrt(hidden), (hidden, hidden))
        net_layers.append(Layer(W, rng.normal(0, 0.05, hidden), "tansig"))
    net_layers.append(Layer(np.full((1, hidden), 1.0 / hidden), np.zeros(1), "purelin"))
    return Network(("d_err", "theta_err"), ("u",), tuple(net_layers), np.zeros(2), np.ones(2),
                   np.ones(1), np.zeros(1))


def model_with_network(net: Network, folder: Path, name: str) -> Path:
    net_path = folder / f"{name}.npz"     # npz: a 10^6-weight layer loads in milliseconds
    arrays = {f"W{k + 1}": L.weights for k, L in enumerate(net.layers)}
    arrays.update({f"b{k + 1}": L.bias for k, L in enumerate(net.layers)})
    np.savez(net_path, activations=np.array([L.activation for L in net.layers]),
             inputs=np.array(net.inputs), outputs=np.array(net.outputs), **arrays)
    text = DUBINS.read_text().replace('  expression: {u: "tanh(0.5*d_err + 2*theta_err)"}',
                                      f"  network: {net_path.name}")
    path = folder / f"model_{name}.yaml"
    path.write_text(text.replace("name: dubins_tanh_expr", f"name: {name}"))
    return path


def lie_query_for(spec, coefficients=None, level=None, region="domain"):
    from symbarrier.conditions.barrier import lie_condition
    from symbarrier.synth.lp import solve_lp
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.template.basis import build_template
    loop = build_closed_loop(spec)
    template = build_template(spec, loop)
    if coefficients is None:   # W from the LP on uniform samples of domain \ X0 (no traces)
        rng = np.random.default_rng(0)
        P = rng.uniform(spec.domain.lo, spec.domain.hi, size=(3000, spec.domain.lo.size))
        scale = np.maximum(np.abs(spec.domain.lo), np.abs(spec.domain.hi))
        s = np.sum((P / scale) ** 2, axis=1)
        outside = ~spec.initial.contains(P) & ~spec.unsafe.contains(P)
        lp = solve_lp(template, P, scale, 1e-6, np.where(outside, s, 0.0),
                      factor=loop.network_factor())
        if not lp.ok:
            raise RuntimeError(f"LP failed: {lp.message}")
        coefficients = lp.coefficients
    if region == "level_set" and level is None:
        from symbarrier.synth.levelset import level_window
        lo, hi, _ = level_window(loop, template, coefficients, np.random.default_rng(0))
        level = 0.5 * (lo + hi)
    return lie_condition(loop, template, np.asarray(coefficients), 1e-6, level, region)


def time_query(query, repeat: int):
    from symbarrier.model.spec import VerifierBudget
    from symbarrier.verifiers.branch_and_prune import BranchAndPrune
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = BranchAndPrune().check(query, VerifierBudget(seconds=600))
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times)


def parse_size(text: str) -> tuple[int, int]:
    if "x" in text:
        layers, neurons = text.split("x")
        return int(neurons), int(layers)
    return int(text), 1


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", default=["10", "100", "1000", "10000", "2x1000"])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--json", action="store_true", help="one JSON object per row")
    p.add_argument("--model")
    p.add_argument("--certificate")
    p.add_argument("--lie-region", choices=("domain", "level_set"), default="domain")
    args = p.parse_args()
    rows = []
    if args.model:
        from symbarrier.certificate import Certificate
        spec = load_model(args.model)
        cert = Certificate.load(args.certificate) if args.certificate else None
        q = lie_query_for(spec, cert.generator.coefficients if cert else None,
                          cert.level if cert else None, args.lie_region)
        net = spec.controller.network
        res, sec = time_query(q, args.repeat)
        rows.append({"neurons": net.hidden_neurons if net else 0,
                     "layers": len(net.layers) - 1 if net else 0, "verdict": res.verdict.value,
                     "boxes": res.boxes, "seconds": round(sec, 4)})
    else:
        with tempfile.TemporaryDirectory() as tmp:
            for size in args.sizes:
                neurons, layers = parse_size(size)
                path = model_with_network(make_network(neurons, layers), Path(tmp),
                                          f"bench_{layers}x{neurons}")
                q = lie_query_for(load_model(path), region=args.lie_region)
                res, sec = time_query(q, args.repeat)
                rows.append({"neurons": neurons, "layers": layers,
                             "verdict": res.verdict.value, "boxes": res.boxes,
                             "seconds": round(sec, 4)})
                if args.json:
                    print(json.dumps(rows[-1]), flush=True)
    if args.json:
        if args.model:
            print(json.dumps(rows[0]))
        return 0
    print(f"Lie condition ({args.lie_region}), Dubins domain, median of {args.repeat}")
    print(f"{'neurons':>8} {'layers':>6} {'verdict':>14} {'boxes':>8} {'seconds':>9}")
    for r in rows:
        print(f"{r['neurons']:>8} {r['layers']:>6} {r['verdict']:>14} {r['boxes']:>8} "
              f"{r['seconds']:>9.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
