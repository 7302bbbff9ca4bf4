"""The ``symbarrier train`` subcommand.

``register(subparsers)`` is called by the main ``symbarrier`` command; ``python -m
symbarrier.train.cli train ...`` runs the same subcommand stand-alone. Exit codes: 0 ok,
2 bad input (one line on stderr naming the option), 3 the optional dependency ``cma`` is missing.
:func:`run` raises :class:`~symbarrier.errors.UsageError` /
:class:`~symbarrier.errors.BackendUnavailableError`; :mod:`symbarrier.exitcodes` maps them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from symbarrier.errors import UsageError
from symbarrier.exitcodes import run_command

__all__ = ["register", "run", "main", "parse_path"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``train`` subcommand (``func=run``) to ``subparsers``."""
    from symbarrier.train.cmaes import DEFAULT_DT, DEFAULT_SIGMA0  # noqa: PLC0415

    p = subparsers.add_parser(
        "train",
        help="train a Dubins path-following NN controller with CMA-ES (paper §4.2)",
        description=(
            "Train a 2-N-1 tansig network (inputs d_err, theta_err; output u) for the Dubins "
            "car with CMA-ES and write it as a symbarrier network file, with its training "
            "history next to it (<out>.history.json) and, with --model-out, a verification model."
        ),
    )
    p.add_argument("--neurons", type=int, required=True, metavar="N",
                   help="number of hidden neurons of the 2-N-1 network")
    p.add_argument("--seed", type=int, default=0,
                   help="random seed of CMA-ES (default: %(default)s)")
    p.add_argument("--iterations", type=int, default=50,
                   help="CMA-ES generations (default: %(default)s)")
    p.add_argument("--population", type=int, default=152,
                   help="CMA-ES population size (default: %(default)s)")
    p.add_argument("--sigma0", type=float, default=DEFAULT_SIGMA0,
                   help="CMA-ES initial step size (default: %(default)s)")
    p.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help="simulation time step in seconds (default: %(default)s)")
    p.add_argument("--path", default=None, metavar="X,Y;X,Y;...",
                   help="training path waypoints (default: the built-in five-segment path)")
    p.add_argument("--domain-weight", type=float, default=None, metavar="W",
                   help="weight of the domain-edge error-dynamics rollouts; 0: the paper's "
                        "cost only (default: 3)")
    p.add_argument("--out", default=None, metavar="NETWORK.yaml",
                   help="network file to write (default: dubins_tansig_<N>.yaml)")
    p.add_argument("--model-out", default=None, metavar="MODEL.yaml",
                   help="also write a verification model file that uses the network "
                        "(default: none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def parse_path(text: str) -> tuple[tuple[float, float], ...]:
    """``"0,0; 0,5; 3,9"`` -> ``((0.0, 0.0), (0.0, 5.0), (3.0, 9.0))``."""
    points = []
    for item in text.replace(" ", "").strip(";").split(";"):
        xy = item.split(",")
        if len(xy) != 2:
            raise UsageError(f"--path: waypoint {item!r} is not of the form X,Y", key="path")
        try:
            points.append((float(xy[0]), float(xy[1])))
        except ValueError as err:
            raise UsageError(f"--path: waypoint {item!r} is not two numbers",
                             key="path") from err
    if len(points) < 2:
        raise UsageError(f"--path needs at least two waypoints X,Y;X,Y, got {text!r}",
                         key="path")
    return tuple(points)


def run(args: argparse.Namespace) -> int:
    """Run ``symbarrier train``; returns 0, raises on bad input or a missing ``cma``."""
    from symbarrier.train import cmaes  # noqa: PLC0415
    from symbarrier.train.dubins import DEFAULT_PATH  # noqa: PLC0415

    if args.neurons is None or args.neurons < 1:
        raise UsageError(f"--neurons must be a positive integer, got {args.neurons}",
                         key="neurons")
    path = DEFAULT_PATH if args.path is None else parse_path(args.path)
    options = {}
    if args.domain_weight is not None:
        options["domain_weight"] = args.domain_weight
    out = Path(args.out) if args.out else Path(f"dubins_tansig_{args.neurons}.yaml")
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise UsageError(f"--out must name a .yaml file, got {str(out)!r}", key="out")
    model_out = Path(args.model_out) if args.model_out else None
    if model_out is not None and model_out.suffix.lower() not in (".yaml", ".yml"):
        raise UsageError(f"--model-out must name a .yaml file, got {str(model_out)!r}",
                         key="model-out")
    result = cmaes.train_controller(
        args.neurons, seed=args.seed, iterations=args.iterations,
        population=args.population, path=path, dt=args.dt, sigma0=args.sigma0,
        progress=not args.no_progress, **options,
    )
    history = out.with_suffix(".history.json")
    cmaes.save_network_yaml(result, out)      # an OSError names the file (exit 2)
    cmaes.save_history_json(result, history)
    if model_out is not None:
        cmaes.save_model_yaml(result, model_out, out)
    written = ", ".join(str(p) for p in (out, history, model_out) if p is not None)
    print(
        f"trained {args.neurons}-neuron controller (seed {args.seed}): cost {result.cost:.6g}, "
        f"{result.seconds:.1f} s; wrote {written}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m symbarrier.train.cli train --neurons 10``."""
    parser = argparse.ArgumentParser(prog="symbarrier")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    return run_command(lambda: args.func(args), f"symbarrier {args.command}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
