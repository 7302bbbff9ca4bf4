"""Direct policy search for the Dubins path-following controller with CMA-ES (paper §4.2).

``train_controller`` evolves the ``4 N_h + 1`` parameters of a 2-N_h-1 tansig network.
Every generation the whole population (default 152 individuals, as in the paper) is simulated
at once by :func:`symbarrier.train.dubins.scenario_cost`. The cost is the paper's::

    J_path = sum_k (100 d_k^2 + 1e5 theta_k^2 + 100 u_k^2) + 1e3 |(x_end, y_end) - (x_N, y_N)|^2

summed over four start states on the training path, plus (documented addition, see
``docs/training.md``) ``domain_weight`` times the cost of rollouts of the verification model's
straight-path error dynamics started on the edges of the verification domain::

    J_domain = sum_k (1e3 d_k^2 + 1e3 theta_k^2 + 100 u_k^2 + 1e6 [x_k outside the domain])

so that the learned controller is stabilizing on the whole box a barrier certificate has to
cover (with the paper's weights alone the optimum ignores ``d_err`` and the closed loop is not
certifiable).

``cma`` is an optional dependency: it is imported inside :func:`train_controller` only.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from symbarrier.errors import BackendUnavailableError, UsageError
from symbarrier.train import dubins
from symbarrier.train.dubins import DEFAULT_PATH, DEFAULT_STARTS, V_DEFAULT

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_SIGMA0",
    "DIAGONAL_THRESHOLD",
    "SNAPSHOT_ITERATIONS",
    "TrainConfig",
    "TrainingHistory",
    "TrainResult",
    "build_scenarios",
    "initial_parameters",
    "train_controller",
    "save_network_yaml",
    "save_model_yaml",
    "save_history_json",
    "format_float",
]

#: simulation time step of the discrete-time training simulation [s]
DEFAULT_DT = 0.1
#: CMA-ES initial step size (per-coordinate multipliers: see ``_coordinate_stds``)
DEFAULT_SIGMA0 = 0.5
#: above this many parameters CMA-ES runs with a diagonal covariance (sep-CMA-ES)
DIAGONAL_THRESHOLD = 400
#: iterations whose best individual is stored for the paper's Fig. 3
#: (plus iteration 0 = the initial weights, and the last)
SNAPSHOT_ITERATIONS = (5, 25)

#: (d_err, theta_err) starts of the straight-path error-dynamics rollouts: the corners and
#: edge midpoints of the verification domain [-5, 5] x [-(pi/2-0.01), pi/2-0.01], scaled by 0.98.
_S_D, _S_T = 0.98 * dubins.DOMAIN_D, 0.98 * dubins.DOMAIN_THETA
DOMAIN_STARTS: tuple[tuple[float, float], ...] = (
    (_S_D, _S_T), (_S_D, 0.0), (_S_D, -_S_T), (0.0, _S_T),
    (-_S_D, -_S_T), (-_S_D, 0.0), (-_S_D, _S_T), (0.0, -_S_T),
)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a training run (stored in the history file)."""

    hidden: int
    seed: int = 0
    iterations: int = 50
    population: int = 152
    sigma0: float = DEFAULT_SIGMA0
    dt: float = DEFAULT_DT
    path: tuple[tuple[float, float], ...] = DEFAULT_PATH
    starts: tuple[tuple[float, float], ...] = DEFAULT_STARTS
    V: float = V_DEFAULT
    #: horizon of the path rollout in steps; ``None``: ceil(path length / (V dt))
    steps: int | None = None
    #: weight of the domain-edge error-dynamics rollouts (0 disables them: the paper's setup)
    domain_weight: float = 3.0
    #: stage weights (d^2, theta^2, u^2) of the domain-edge rollouts
    domain_stage_weights: tuple[float, float, float] = (1.0e3, 1.0e3, 100.0)
    #: cost per step spent outside the verification domain in a domain-edge rollout
    domain_exit_penalty: float = 1.0e6
    #: horizon of the domain-edge rollouts [s]
    domain_horizon: float = 25.0
    #: covariance model: ``None`` = automatic (diagonal above DIAGONAL_THRESHOLD parameters)
    diagonal: bool | None = None

    def validate(self) -> None:
        """Raise :class:`UsageError` naming the offending option."""
        if not isinstance(self.hidden, (int, np.integer)) or self.hidden < 1:
            raise UsageError(f"--neurons must be a positive integer, got {self.hidden!r}")
        if self.seed < 0:
            raise UsageError(f"--seed must be >= 0, got {self.seed}")
        if self.iterations < 1:
            raise UsageError(f"--iterations must be >= 1, got {self.iterations}")
        if self.population < 2:
            raise UsageError(f"--population must be >= 2, got {self.population}")
        if not (math.isfinite(self.sigma0) and self.sigma0 > 0):
            raise UsageError(f"--sigma0 must be a positive number, got {self.sigma0}")
        if not (math.isfinite(self.dt) and 0 < self.dt <= 1.0):
            raise UsageError(f"--dt must be in (0, 1] seconds, got {self.dt}")
        if self.steps is not None and self.steps < 1:
            raise UsageError(f"steps must be >= 1, got {self.steps}")
        if self.domain_weight < 0:
            raise UsageError(f"--domain-weight must be >= 0, got {self.domain_weight}")
        try:
            dubins.Path(np.asarray(self.path, dtype=float))
        except ValueError as err:                   # a bad --path
            raise UsageError(f"--path: {err}", key="path") from err

    @property
    def n_params(self) -> int:
        return dubins.n_params(self.hidden)

    @property
    def use_diagonal(self) -> bool:
        if self.diagonal is None:
            return self.n_params > DIAGONAL_THRESHOLD
        return bool(self.diagonal)

    def path_steps(self) -> int:
        if self.steps is not None:
            return int(self.steps)
        length = dubins.Path(np.asarray(self.path, dtype=float)).length
        return int(math.ceil(length / (self.V * self.dt) - 1e-9))


@dataclass(frozen=True)
class TrainingHistory:
    """Per-generation statistics and parameter snapshots for Fig. 3."""

    best_cost: tuple[float, ...]  # best cost of each generation
    median_cost: tuple[float, ...]
    sigma: tuple[float, ...]  # CMA-ES step size after each generation
    best_so_far: tuple[float, ...]
    evaluations: tuple[int, ...]
    #: (iteration, label, cost, parameters); iteration 0 = the random initial weights
    snapshots: tuple[tuple[int, str, float, np.ndarray], ...] = field(default=())

    def snapshot(self, iteration: int) -> np.ndarray:
        for it, _, _, p in self.snapshots:
            if it == iteration:
                return p
        raise KeyError(f"no snapshot at iteration {iteration}")


@dataclass(frozen=True)
class TrainResult:
    """Outcome of :func:`train_controller`. ``weights`` is the flat parameter vector
    ``[W1 (N x 2, row-major), b1, w2, b2]`` of the best individual ever evaluated."""

    weights: np.ndarray
    cost: float
    history: TrainingHistory
    seconds: float
    config: TrainConfig

    @property
    def hidden(self) -> int:
        return self.config.hidden

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """``[(W1 [N,2], b1 [N]), (W2 [1,N], b2 [1])]``, as in the network file."""
        net = dubins.unflatten(self.weights, self.hidden)
        return [(net.W1[0], net.b1[0]), (net.w2[0][None, :], np.array([net.b2[0]]))]


# --------------------------------------------------------------------------- set-up
def build_scenarios(config: TrainConfig) -> list[dubins.Scenario]:
    """The training path rollout (paper) and the domain-edge error-dynamics rollouts."""
    path = dubins.Path(np.asarray(config.path, dtype=float))
    scenarios = [
        dubins.Scenario(
            path=path,
            starts=dubins.start_states(path, np.array(config.starts)),
            steps=config.path_steps(),
            end_weight=1.0e3,
            name="path",
        )
    ]
    if config.domain_weight > 0:
        steps = int(math.ceil(config.domain_horizon / config.dt - 1e-9))
        line = dubins.straight_path(dubins.THETA_R_VERIFICATION, length=1e3)
        starts = dubins.start_states(line, np.array(DOMAIN_STARTS), along=500.0)
        scenarios.append(
            dubins.Scenario(
                path=line, starts=starts, steps=steps, end_weight=0.0,
                weight=config.domain_weight, name="domain",
                stage_weights=tuple(config.domain_stage_weights),
                exit_penalty=config.domain_exit_penalty,
            )
        )
    return scenarios


def _coordinate_stds(hidden: int) -> np.ndarray:
    """Per-coordinate scale of the search: 1 for the hidden layer and the output bias,
    ``1/sqrt(N_h)`` for the output weights (so the output pre-activation has O(1) spread
    whatever the width)."""
    s = np.ones(dubins.n_params(hidden))
    s[3 * hidden : 4 * hidden] = 1.0 / math.sqrt(hidden)
    return s


def initial_parameters(hidden: int, seed: int) -> np.ndarray:
    """Random initial weights: standard normal, output weights scaled by ``1/sqrt(N_h)``."""
    rng = np.random.default_rng([seed, hidden])
    return rng.standard_normal(dubins.n_params(hidden)) * _coordinate_stds(hidden)


class _Progress:
    """A one-line ``\\r`` progress bar on stderr."""

    def __init__(self, total: int, label: str, enabled: bool, width: int = 30) -> None:
        self.total, self.label, self.enabled, self.width = total, label, enabled, width
        self.t0 = time.perf_counter()

    def update(self, done: int, best: float, sigma: float) -> None:
        if not self.enabled:
            return
        filled = int(self.width * done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        sys.stderr.write(
            f"\r{self.label} [{bar}] {done}/{self.total} best {best:.4g} "
            f"sigma {sigma:.3g} {time.perf_counter() - self.t0:.1f}s"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# --------------------------------------------------------------------------- training
def train_controller(
    hidden: int,
    *,
    seed: int = 0,
    iterations: int = 50,
    population: int = 152,
    path: Sequence[Sequence[float]] = DEFAULT_PATH,
    dt: float = DEFAULT_DT,
    sigma0: float = DEFAULT_SIGMA0,
    progress: bool = True,
    **options: Any,
) -> TrainResult:
    """Train a 2-``hidden``-1 tansig controller with CMA-ES.

    Parameters
    ----------
    hidden : number of hidden neurons ``N_h`` (the network has ``4 N_h + 1`` parameters).
    seed : seeds the random initial weights and CMA-ES (``cma`` option ``seed = seed + 1``,
        since ``cma`` treats 0 as "seed from the clock"). Same seed, same result.
    iterations, population : CMA-ES generations and population size (paper: 50 and 152).
    path : waypoints of the training path.
    dt : time step of the discrete-time simulation [s].
    sigma0 : CMA-ES initial step size.
    progress : draw a progress bar on stderr.
    options : further :class:`TrainConfig` fields (``start``, ``steps``, ``domain_weight``,
        ``domain_horizon``, ``diagonal``, ``V``).

    Raises
    ------
    UsageError : a bad option (the message names it); a subclass of ``ValueError``.
    BackendUnavailableError : ``cma`` is not installed.
    """
    config = TrainConfig(
        hidden=hidden, seed=seed, iterations=iterations, population=population,
        sigma0=sigma0, dt=dt, path=tuple(tuple(float(c) for c in p) for p in path), **options,
    )
    config.validate()
    try:
        import cma  # noqa: PLC0415  (optional dependency, imported lazily)
    except ImportError as err:
        raise BackendUnavailableError(
            "the `train` command needs the optional dependency cma: pip install 'symbarrier[train]'"
        ) from err

    scenarios = build_scenarios(config)

    def cost(pop: np.ndarray) -> np.ndarray:
        c = dubins.scenario_cost(pop, config.hidden, scenarios, dt=config.dt, V=config.V)
        return np.where(np.isfinite(c), c, np.inf)

    x0 = initial_parameters(config.hidden, config.seed)
    opts = {
        "popsize": config.population,
        "seed": config.seed + 1,
        "maxiter": config.iterations,
        "CMA_stds": _coordinate_stds(config.hidden),
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolflatfitness": 10**9,
        "tolstagnation": 10**9,
    }
    if config.use_diagonal:
        opts["CMA_diagonal"] = True

    rng_state = np.random.get_state()  # cma seeds numpy's global generator; restore it after
    t0 = time.perf_counter()
    bar = _Progress(config.iterations, f"train N={config.hidden}", progress)
    try:
        es = cma.CMAEvolutionStrategy(x0, config.sigma0, opts)
        c0 = float(cost(x0[None, :])[0])
        snapshots = [(0, "random initial weights", c0, x0.copy())]
        best_x, best_c = x0.copy(), c0
        stats: dict[str, list] = {k: [] for k in ("best", "median", "sigma", "so_far", "evals")}
        for it in range(1, config.iterations + 1):
            X = np.asarray(es.ask())
            f = cost(X)
            es.tell(list(X), f.tolist())
            i = int(np.argmin(f))
            if f[i] < best_c:
                best_c, best_x = float(f[i]), X[i].copy()
            stats["best"].append(float(f[i]))
            stats["median"].append(float(np.median(f)))
            stats["sigma"].append(float(es.sigma))
            stats["so_far"].append(best_c)
            stats["evals"].append(int(es.countevals))
            if it in SNAPSHOT_ITERATIONS and it < config.iterations:
                snapshots.append((it, f"iteration {it}", float(f[i]), X[i].copy()))
            bar.update(it, best_c, float(es.sigma))
    finally:
        bar.close()
        np.random.set_state(rng_state)
    seconds = time.perf_counter() - t0
    snapshots.append((config.iterations, "end of training", best_c, best_x.copy()))
    history = TrainingHistory(
        best_cost=tuple(stats["best"]), median_cost=tuple(stats["median"]),
        sigma=tuple(stats["sigma"]), best_so_far=tuple(stats["so_far"]),
        evaluations=tuple(stats["evals"]), snapshots=tuple(snapshots),
    )
    best_x.setflags(write=False)
    return TrainResult(weights=best_x, cost=best_c, history=history, seconds=seconds, config=config)


# --------------------------------------------------------------------------- files
def format_float(x: float) -> str:
    """``repr`` of a float, spelled so that YAML 1.1 (PyYAML) reads it back as the same
    double: ``1e-05`` becomes ``1.0e-05`` (PyYAML's float pattern needs a dot)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write non-finite weight {x!r}")
    s = repr(x)
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            mant += ".0"
        if exp[0] not in "+-":
            exp = "+" + exp
        s = f"{mant}e{exp}"
    elif "." not in s:
        s += ".0"
    return s


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(format_float(a) for a in np.ravel(v)) + "]"


def network_yaml_text(result: TrainResult) -> str:
    """The network file (README, ``symbarrier-network: 1``) as text."""
    (W1, b1), (W2, b2) = result.layers()
    c = result.config
    lines = [
        "# 2-%d-1 tansig controller for Dubins path following, trained with CMA-ES" % c.hidden,
        "# (seed %d, %d iterations, population %d, final cost %s); see docs/training.md"
        % (c.seed, c.iterations, c.population, format_float(result.cost)),
        "symbarrier-network: 1",
        "inputs: [d_err, theta_err]",
        "outputs: [u]",
        "layers:",
        "  - weights: [" + ", ".join(_vec(row) for row in W1) + "]",
        "    bias: " + _vec(b1),
        "    activation: tansig",
        "  - weights: [" + ", ".join(_vec(row) for row in W2) + "]",
        "    bias: " + _vec(b2),
        "    activation: tansig",
    ]
    return "\n".join(lines) + "\n"


def save_network_yaml(result: TrainResult, path: str | FsPath) -> FsPath:
    """Write the trained network in the network file format (``symbarrier-network: 1``)."""
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(network_yaml_text(result), encoding="utf-8")
    return path


_MODEL_TEMPLATE = """\
symbarrier: 1
name: {name}
description: Dubins car path following, {n}-neuron tansig controller trained with CMA-ES \
(seed {seed})
states: [d_err, theta_err]
inputs: [u]
parameters: {{V: 1.0, theta_r: 0.7853981633974483}}
dynamics:
  d_err: -V*sin(theta_r - theta_err)*cos(theta_r) + V*cos(theta_r - theta_err)*sin(theta_r)
  theta_err: -u
outputs: [d_err, theta_err]
controller:
  network: {network}
sets:
  initial: {{box: {{d_err: [-1, 1], theta_err: [-pi/16, pi/16]}}}}
  unsafe:  {{outside_box: {{d_err: [-5, 5], theta_err: [-(pi/2 - 0.01), pi/2 - 0.01]}}}}
  domain:  {{box: {{d_err: [-5, 5], theta_err: [-(pi/2 - 0.01), pi/2 - 0.01]}}}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
  gamma: 1.0e-6
  max_iterations: 20
  verifier: interval
"""


def save_model_yaml(
    result: TrainResult, model_path: str | FsPath, network_path: str | FsPath
) -> FsPath:
    """Write the verification model file; ``controller.network`` is relative to it."""
    import os  # noqa: PLC0415

    model_path = FsPath(model_path)
    model_path.parent.mkdir(parents=True, exist_ok=True)
    rel = os.path.relpath(FsPath(network_path).resolve(), model_path.parent.resolve())
    n = result.config.hidden
    text = _MODEL_TEMPLATE.format(
        name=model_path.stem, n=n, seed=result.config.seed, network=FsPath(rel).as_posix()
    )
    model_path.write_text(text, encoding="utf-8")
    return model_path


def history_dict(result: TrainResult) -> dict[str, Any]:
    h = result.history
    cfg = asdict(result.config)
    cfg["path"] = [list(p) for p in result.config.path]
    cfg["starts"] = [list(s) for s in result.config.starts]
    cfg["path_steps"] = result.config.path_steps()
    cfg["use_diagonal"] = result.config.use_diagonal
    try:
        import cma  # noqa: PLC0415

        cma_version = cma.__version__
    except ImportError:  # pragma: no cover
        cma_version = None
    return {
        "symbarrier-training-history": 1,
        "hidden": result.config.hidden,
        "seed": result.config.seed,
        "config": cfg,
        "cost": result.cost,
        "seconds": result.seconds,
        "iterations": [
            {"iteration": i + 1, "best_cost": b, "median_cost": m, "sigma": s,
             "best_so_far": bsf, "evaluations": ev}
            for i, (b, m, s, bsf, ev) in enumerate(
                zip(h.best_cost, h.median_cost, h.sigma, h.best_so_far, h.evaluations)
            )
        ],
        "snapshots": [
            {"iteration": it, "label": label, "cost": c, "parameters": [float(v) for v in p]}
            for it, label, c, p in h.snapshots
        ],
        "versions": {"cma": cma_version, "numpy": np.__version__},
    }


def save_history_json(result: TrainResult, path: str | FsPath) -> FsPath:
    """Write the training history (floats as JSON numbers, which round-trip exactly)."""
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(history_dict(result), indent=1)
    # keep lists of numbers on one line: [1.0, 2.0] instead of one number per line
    text = re.sub(
        r"\[\s*([-+0-9.eE]+(?:,\s*[-+0-9.eE]+)*)\s*\]",
        lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]",
        text,
    )
    path.write_text(text + "\n", encoding="utf-8")
    return path
