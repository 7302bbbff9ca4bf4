"""Dubins car, piecewise-linear target paths and a vectorized closed-loop simulation.

Conventions (paper §4.1, and the verification model ``models/dubins/*.yaml``):

* car state ``(x, y, theta_v)``; ``theta_v`` is measured **clockwise from +y**::

      x' = V sin(theta_v),   y' = V cos(theta_v),   theta_v' = u

* a path segment from ``a`` to ``b`` has direction angle ``theta_r = atan2(b_x - a_x, b_y - a_y)``
  (also clockwise from +y), unit direction ``(sin theta_r, cos theta_r)`` and left normal
  ``n = (-cos theta_r, sin theta_r)``;
* ``d_err`` is the signed distance to the closest point ``q`` of the closest segment,
  positive on the LEFT of the path direction: ``d_err = sign(n . (p - q)) |p - q|``, which is
  ``n . (p - q)`` whenever the foot of the perpendicular lies inside the segment
  (paper eq. (5): ``d_err = -x cos(theta_r) + y sin(theta_r)`` for a line through the origin);
* ``theta_err = wrap(theta_r - theta_v)`` in ``(-pi, pi]``.

On a straight path this gives exactly the verification model's error dynamics::

    d_err'     = -V sin(theta_r - theta_err) cos(theta_r) + V cos(theta_r - theta_err) sin(theta_r)
               =  V sin(theta_err)
    theta_err' = -u

The controller is a 2-N_h-1 tansig network ``u = tanh(w2 . tanh(W1 [d_err, theta_err] + b1) + b2)``
whose ``4 N_h + 1`` parameters are flattened as ``[W1 (row-major, N_h x 2), b1, w2, b2]``.

The simulation is discrete time with a zero-order hold on ``u`` (``u_k = h(d_k, theta_k)`` is
held for ``dt``) and integrates the car exactly over each step (circular arc). Every function
takes a whole CMA-ES population at once: parameters of shape ``[P, 4 N_h + 1]``, hidden
activations of shape ``[P, R, N_h]`` for ``R`` rollouts per individual; there is no Python
loop over individuals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "DEFAULT_PATH",
    "DEFAULT_STARTS",
    "V_DEFAULT",
    "THETA_R_VERIFICATION",
    "DOMAIN_D",
    "DOMAIN_THETA",
    "X0_D",
    "X0_THETA",
    "Path",
    "Network",
    "Scenario",
    "Rollout",
    "n_params",
    "unflatten",
    "flatten",
    "policy",
    "simulate",
    "car_step",
    "stage_cost",
    "PAPER_STAGE_WEIGHTS",
    "scenario_cost",
    "straight_path",
    "start_states",
    "wrap_angle",
    "error_dynamics",
    "simulate_error_dynamics",
    "random_path",
    "GridCheck",
    "grid_check",
    "lie_rows",
    "control",
    "LieCheck",
    "quadratic_lie_check",
    "PathValidation",
    "validate_random_paths",
]

V_DEFAULT = 1.0
#: path angle of the straight path used by the verification model (pi/4)
THETA_R_VERIFICATION = math.pi / 4
#: the verification domain and initial box (models/dubins/*.yaml)
DOMAIN_D = 5.0
DOMAIN_THETA = math.pi / 2 - 0.01
X0_D = 1.0
X0_THETA = math.pi / 16

#: the training path (waypoints in metres); five segments turning right and left
#: (segment angles 0, +36.9, 0, -45, 0 degrees clockwise from +y), length 23.66 m.
DEFAULT_PATH: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (0.0, 5.0),
    (3.0, 9.0),
    (3.0, 13.0),
    (-1.0, 17.0),
    (-1.0, 21.0),
)
#: (d_err, theta_err) of the start states on the training path (at the path start): 1 m to the
#: left or right of the path, heading pi/8 to either side of the path direction.
DEFAULT_STARTS: tuple[tuple[float, float], ...] = (
    (-1.0, math.pi / 8),
    (1.0, -math.pi / 8),
    (-1.0, -math.pi / 8),
    (1.0, math.pi / 8),
)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


@dataclass(frozen=True)
class Path:
    """A piecewise-linear target path through ``waypoints`` (shape ``[S+1, 2]``)."""

    waypoints: np.ndarray

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
            raise ValueError(
                f"a path needs at least two (x, y) waypoints, got an array of shape {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise ValueError("path waypoints must be finite numbers")
        seg = np.diff(w, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(lengths <= 1e-9):
            raise ValueError("consecutive path waypoints must differ (zero-length segment)")
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)

    @property
    def starts(self) -> np.ndarray:
        return self.waypoints[:-1]

    @property
    def ends(self) -> np.ndarray:
        return self.waypoints[1:]

    @property
    def lengths(self) -> np.ndarray:
        seg = np.diff(self.waypoints, axis=0)
        return np.hypot(seg[:, 0], seg[:, 1])

    @property
    def length(self) -> float:
        return float(self.lengths.sum())

    @property
    def angles(self) -> np.ndarray:
        """Segment direction ``theta_r`` (clockwise from +y) per segment."""
        seg = np.diff(self.waypoints, axis=0)
        return np.arctan2(seg[:, 0], seg[:, 1])

    @property
    def end(self) -> np.ndarray:
        return self.waypoints[-1]

    def errors(
        self, x: np.ndarray, y: np.ndarray, theta_v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance error and angle error of car states (any common shape).

        ``d_err = sign(n . (p - q)) |p - q|`` with ``q`` the closest point of the closest
        segment and ``n = (-cos theta_r, sin theta_r)``; ``theta_err = wrap(theta_r - theta_v)``.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        a = self.starts
        seg = self.ends - a
        lengths = self.lengths
        ux, uy = seg[:, 0] / lengths, seg[:, 1] / lengths  # (sin theta_r, cos theta_r)
        rx = x[..., None] - a[:, 0]
        ry = y[..., None] - a[:, 1]
        t = np.clip(rx * ux + ry * uy, 0.0, lengths)
        px = rx - t * ux  # p - q
        py = ry - t * uy
        dist2 = px * px + py * py
        k = np.argmin(dist2, axis=-1)[..., None]
        px_k = np.take_along_axis(px, k, axis=-1)[..., 0]
        py_k = np.take_along_axis(py, k, axis=-1)[..., 0]
        side = -uy[k[..., 0]] * px_k + ux[k[..., 0]] * py_k  # n . (p - q)
        dist = np.sqrt(np.take_along_axis(dist2, k, axis=-1)[..., 0])
        d_err = np.where(side >= 0.0, dist, -dist)
        theta_err = wrap_angle(self.angles[k[..., 0]] - np.asarray(theta_v, dtype=float))
        return d_err, theta_err


def straight_path(theta_r: float = THETA_R_VERIFICATION, length: float = 40.0) -> Path:
    """A straight path from the origin with direction ``theta_r`` (clockwise from +y)."""
    return Path(np.array([[0.0, 0.0], [length * math.sin(theta_r), length * math.cos(theta_r)]]))


def start_states(path: Path, errors: np.ndarray, along: float = 0.0) -> np.ndarray:
    """Car states ``[R, 3]`` at arc length ``along`` on the first segment with given
    ``(d_err, theta_err)`` pairs (shape ``[R, 2]``)."""
    errors = np.atleast_2d(np.asarray(errors, dtype=float))
    theta_r = float(path.angles[0])
    a = path.starts[0]
    ux, uy = math.sin(theta_r), math.cos(theta_r)
    nx, ny = -uy, ux
    d, th = errors[:, 0], errors[:, 1]
    x = a[0] + along * ux + d * nx
    y = a[1] + along * uy + d * ny
    return np.stack([x, y, theta_r - th], axis=1)


@dataclass(frozen=True)
class Network:
    """Population of 2-N_h-1 tansig networks: ``W1 [P,N,2], b1 [P,N], w2 [P,N], b2 [P]``."""

    W1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray

    @property
    def hidden(self) -> int:
        return int(self.b1.shape[-1])


def n_params(hidden: int) -> int:
    """Number of parameters of a 2-``hidden``-1 network: ``4 hidden + 1``."""
    return 4 * hidden + 1


def unflatten(params: np.ndarray, hidden: int) -> Network:
    """Split flat parameter vectors ``[P, 4N+1]`` (or ``[4N+1]``) into a :class:`Network`."""
    p = np.atleast_2d(np.asarray(params, dtype=float))
    n = hidden
    if p.shape[-1] != n_params(n):
        raise ValueError(
            f"expected {n_params(n)} parameters for {n} hidden neurons, got {p.shape[-1]}"
        )
    W1 = p[:, : 2 * n].reshape(-1, n, 2)
    b1 = p[:, 2 * n : 3 * n]
    w2 = p[:, 3 * n : 4 * n]
    b2 = p[:, 4 * n]
    return Network(W1, b1, w2, b2)


def flatten(W1: np.ndarray, b1: np.ndarray, w2: np.ndarray, b2: float) -> np.ndarray:
    """Inverse of :func:`unflatten` for one network (``W1`` is ``N x 2``)."""
    return np.concatenate(
        [np.asarray(W1, float).reshape(-1), np.ravel(b1), np.ravel(w2), np.ravel([b2])]
    )


def policy(net: Network, d_err: np.ndarray, theta_err: np.ndarray) -> np.ndarray:
    """``u = tanh(w2 . tanh(W1 [d, th] + b1) + b2)`` for inputs of shape ``[P, R]``."""
    W1 = net.W1[:, None, :, :]  # [P, 1, N, 2]
    z = d_err[..., None] * W1[..., 0] + theta_err[..., None] * W1[..., 1] + net.b1[:, None, :]
    h = np.tanh(z)  # [P, R, N]
    return np.tanh(np.einsum("prn,pn->pr", h, net.w2) + net.b2[:, None])


#: the paper's stage-cost weights (§4.2) on d_err^2, theta_err^2 and u^2
PAPER_STAGE_WEIGHTS: tuple[float, float, float] = (100.0, 1.0e5, 100.0)


def stage_cost(
    d_err: np.ndarray,
    theta_err: np.ndarray,
    u: np.ndarray,
    weights: tuple[float, float, float] = PAPER_STAGE_WEIGHTS,
) -> np.ndarray:
    """Per-step cost ``w_d d^2 + w_theta theta^2 + w_u u^2`` (paper: 100, 1e5, 100)."""
    wd, wt, wu = weights
    return wd * d_err**2 + wt * theta_err**2 + wu * u**2


@dataclass(frozen=True)
class Scenario:
    """One training task: a path, ``R`` start states, a horizon and the end-point weight.

    The cost of an individual on a scenario is (paper §4.2 with the default weights)::

        J = sum_{k=0..N} (100 d_k^2 + 1e5 theta_k^2 + 100 u_k^2 + w_exit [x_k outside domain])
            + w_end |(x_end, y_end) - (x_N, y_N)|^2

    summed over the ``R`` start states and multiplied by ``weight``; "outside domain" means
    ``|d| > 5`` or ``|theta| > pi/2 - 0.01`` (the verification domain).
    """

    path: Path
    starts: np.ndarray  # [R, 3] car states (x, y, theta_v)
    steps: int
    end_weight: float = 1.0e3
    weight: float = 1.0
    name: str = "path"
    stage_weights: tuple[float, float, float] = PAPER_STAGE_WEIGHTS
    exit_penalty: float = 0.0

    def __post_init__(self) -> None:
        s = np.atleast_2d(np.asarray(self.starts, dtype=float))
        if s.shape[1] != 3:
            raise ValueError(f"start states must have shape [R, 3], got {s.shape}")
        s.setflags(write=False)
        object.__setattr__(self, "starts", s)
        if int(self.steps) < 1:
            raise ValueError(f"a scenario needs at least one step, got {self.steps}")


@dataclass(frozen=True)
class Rollout:
    """Recorded closed-loop trajectories, arrays of shape ``[steps+1, P, R]``."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta_v: np.ndarray
    d_err: np.ndarray
    theta_err: np.ndarray
    u: np.ndarray


def car_step(x, y, th, u, V, dt):
    """Exact Dubins step with ``u`` held constant: chord of a circular arc."""
    dth = u * dt
    mid = th + 0.5 * dth
    chord = V * dt * np.sinc(dth / (2.0 * np.pi))  # V dt sin(dth/2)/(dth/2)
    return x + chord * np.sin(mid), y + chord * np.cos(mid), th + dth


def simulate(
    params: np.ndarray,
    hidden: int,
    scenario: Scenario,
    *,
    dt: float,
    V: float = V_DEFAULT,
    record: bool = False,
) -> tuple[np.ndarray, Rollout | None]:
    """Simulate a whole population on ``scenario``.

    Returns ``(cost [P], rollout)``; ``rollout`` is ``None`` unless ``record``. The cost is the
    scenario cost (see :class:`Scenario`) summed over the start states and scaled by ``weight``.
    """
    net = unflatten(params, hidden)
    P = net.b1.shape[0]
    R = scenario.starts.shape[0]
    x = np.broadcast_to(scenario.starts[:, 0], (P, R)).copy()
    y = np.broadcast_to(scenario.starts[:, 1], (P, R)).copy()
    th = np.broadcast_to(scenario.starts[:, 2], (P, R)).copy()
    path = scenario.path
    cost = np.zeros((P, R))
    rec: dict[str, list[np.ndarray]] | None = (
        {k: [] for k in ("x", "y", "theta_v", "d_err", "theta_err", "u")} if record else None
    )
    for k in range(scenario.steps + 1):
        d, e = path.errors(x, y, th)
        u = policy(net, d, e)
        cost += stage_cost(d, e, u, scenario.stage_weights)
        if scenario.exit_penalty:
            outside = (np.abs(d) > DOMAIN_D) | (np.abs(e) > DOMAIN_THETA)
            cost += scenario.exit_penalty * outside
        if rec is not None:
            for name, val in zip(rec, (x, y, th, d, e, u)):
                rec[name].append(val.copy())
        if k < scenario.steps:
            x, y, th = car_step(x, y, th, u, V, dt)
    end = path.end
    cost += scenario.end_weight * ((x - end[0]) ** 2 + (y - end[1]) ** 2)
    total = scenario.weight * cost.sum(axis=1)
    rollout = None
    if rec is not None:
        t = dt * np.arange(scenario.steps + 1)
        rollout = Rollout(t=t, **{k: np.stack(v) for k, v in rec.items()})
    return total, rollout


def scenario_cost(
    params: np.ndarray,
    hidden: int,
    scenarios: Sequence[Scenario],
    *,
    dt: float,
    V: float = V_DEFAULT,
) -> np.ndarray:
    """Total cost ``[P]`` of a population over all scenarios."""
    params = np.atleast_2d(params)
    total = np.zeros(params.shape[0])
    for sc in scenarios:
        c, _ = simulate(params, hidden, sc, dt=dt, V=V)
        total += c
    return total


# --------------------------------------------------------------------------- error dynamics
def error_dynamics(
    net: Network, d_err: np.ndarray, theta_err: np.ndarray, V: float = V_DEFAULT
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-loop error dynamics of the verification model (straight path):
    ``d' = V sin(theta)``, ``theta' = -u(d, theta)``. Inputs of shape ``[P, R]``."""
    u = policy(net, d_err, theta_err)
    return V * np.sin(theta_err), -u, u


def simulate_error_dynamics(
    params: np.ndarray,
    hidden: int,
    d0: np.ndarray,
    theta0: np.ndarray,
    *,
    horizon: float,
    dt: float = 0.05,
    V: float = V_DEFAULT,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RK4 simulation of the continuous closed-loop error dynamics for one network from many
    initial states. Returns ``(d, theta, max_abs_ratio)``: final states and, per start, the
    largest ``max(|d|/5, |theta|/(pi/2-0.01))`` along the trajectory (> 1 means it left the
    verification domain)."""
    net = unflatten(np.atleast_2d(params)[:1], hidden)
    d = np.asarray(d0, float).reshape(1, -1).copy()
    th = np.asarray(theta0, float).reshape(1, -1).copy()

    def f(d, th):
        dd, dth, _ = error_dynamics(net, d, th, V)
        return dd, dth

    worst = np.maximum(np.abs(d) / DOMAIN_D, np.abs(th) / DOMAIN_THETA)
    for _ in range(int(round(horizon / dt))):
        k1 = f(d, th)
        k2 = f(d + 0.5 * dt * k1[0], th + 0.5 * dt * k1[1])
        k3 = f(d + 0.5 * dt * k2[0], th + 0.5 * dt * k2[1])
        k4 = f(d + dt * k3[0], th + dt * k3[1])
        d = d + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        th = th + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        worst = np.maximum(worst, np.maximum(np.abs(d) / DOMAIN_D, np.abs(th) / DOMAIN_THETA))
    return d[0], th[0], worst[0]


def random_path(
    rng: np.random.Generator,
    *,
    segments: int = 6,
    length_range: tuple[float, float] = (3.0, 8.0),
    max_turn: float = math.pi / 3,
) -> Path:
    """A random piecewise-linear path from the origin: initial direction uniform in
    ``[-pi, pi)``, segment lengths uniform in ``length_range``, turns uniform in
    ``[-max_turn, max_turn]`` at every waypoint."""
    heading = rng.uniform(-math.pi, math.pi)
    pts = [np.zeros(2)]
    for i in range(segments):
        if i:
            heading += rng.uniform(-max_turn, max_turn)
        L = rng.uniform(*length_range)
        pts.append(pts[-1] + L * np.array([math.sin(heading), math.cos(heading)]))
    return Path(np.array(pts))


# --------------------------------------------------------------------------- checks
@dataclass(frozen=True)
class GridCheck:
    """Closed-loop error dynamics simulated from a grid of the verification domain."""

    starts: int
    converged: float  # fraction of starts inside X0 at the end of the horizon
    stayed: float  # fraction of starts whose trajectory never left the domain
    left_avoidably: int  # starts that left the domain although staying was physically possible
    final_max_abs_d: float
    final_max_abs_theta: float


def grid_check(
    params: np.ndarray, hidden: int, *, n: int = 41, horizon: float = 30.0, dt: float = 0.05
) -> GridCheck:
    """Simulate ``d' = V sin(theta), theta' = -u`` from an ``n x n`` grid of the domain box.

    With ``|u| <= 1`` a start moving outward, ``d0 theta0 > 0``, cannot avoid an overshoot of
    ``1 - cos(theta0)`` in ``|d|`` (turning at the maximal rate), so starts with
    ``|d0| + 1 - cos(theta0) > 5`` leave the box whatever the controller; ``left_avoidably``
    counts the other starts that left.
    """
    d0 = np.linspace(-DOMAIN_D, DOMAIN_D, n)
    t0 = np.linspace(-DOMAIN_THETA, DOMAIN_THETA, n)
    D, T = (a.ravel() for a in np.meshgrid(d0, t0))
    d, th, worst = simulate_error_dynamics(params, hidden, D, T, horizon=horizon, dt=dt)
    converged = (np.abs(d) <= X0_D) & (np.abs(th) <= X0_THETA)
    left = worst > 1.0 + 1e-9
    outward = D * T > 0
    unavoidable = outward & (np.abs(D) + 1.0 - np.cos(T) > DOMAIN_D)
    return GridCheck(
        starts=int(D.size),
        converged=float(converged.mean()),
        stayed=float(1.0 - left.mean()),
        left_avoidably=int(np.sum(left & ~unavoidable)),
        final_max_abs_d=float(np.abs(d).max()),
        final_max_abs_theta=float(np.abs(th).max()),
    )


def _domain_grid(n: int, exclude_x0: bool = True) -> tuple[np.ndarray, np.ndarray]:
    d = np.linspace(-DOMAIN_D, DOMAIN_D, n)
    t = np.linspace(-DOMAIN_THETA, DOMAIN_THETA, n)
    D, T = (a.ravel() for a in np.meshgrid(d, t))
    if exclude_x0:
        keep = ~((np.abs(D) <= X0_D) & (np.abs(T) <= X0_THETA))
        D, T = D[keep], T[keep]
    return D, T


def control(
    params: np.ndarray, hidden: int, d: np.ndarray, theta: np.ndarray, chunk: int = 20000
) -> np.ndarray:
    """``u = h(d, theta)`` of one network at many points (1-D arrays), in chunks."""
    net = unflatten(np.atleast_2d(params)[:1], hidden)
    d, theta = np.ravel(d), np.ravel(theta)
    parts = [policy(net, d[None, i : i + chunk], theta[None, i : i + chunk])[0]
             for i in range(0, d.size, chunk)]
    return np.concatenate(parts) if parts else np.zeros(0)


def lie_rows(
    params: np.ndarray, hidden: int, d: np.ndarray, theta: np.ndarray, V: float = V_DEFAULT,
    chunk: int = 20000,
) -> np.ndarray:
    """Rows ``[2 d s, theta s - d u, -2 theta u]`` (``s = V sin(theta)``), so that for
    ``W = a d^2 + b d theta + c theta^2``: ``dW/dt = rows @ [a, b, c]``."""
    d, theta = np.ravel(d), np.ravel(theta)
    u = control(params, hidden, d, theta, chunk=chunk)
    s = V * np.sin(theta)
    return np.stack([2 * d * s, theta * s - d * u, -2 * theta * u], axis=1)


def _x0_perimeter(n: int = 2001) -> tuple[np.ndarray, np.ndarray]:
    """Points on the boundary of X0 (the infimum of |x| over domain minus X0 is reached there)."""
    s = np.linspace(-1.0, 1.0, n)
    one = np.ones_like(s)
    d = np.concatenate([s * X0_D, s * X0_D, one * X0_D, -one * X0_D])
    t = np.concatenate([one * X0_THETA, -one * X0_THETA, s * X0_THETA, s * X0_THETA])
    return d, t


@dataclass(frozen=True)
class LieCheck:
    """A quadratic ``W = a d^2 + b d theta + c theta^2`` fitted by LP and its worst
    ``dW/dt`` on a fine grid of ``domain \\ X0``."""

    found: bool
    coefficients: tuple[float, float, float]  # (a, b, c), normalised a + c = 1
    worst_lie: float  # max dW/dt over the check grid (must be < -1e-6)
    worst_point: tuple[float, float]
    positive_definite: bool
    message: str = ""


def quadratic_lie_check(
    params: np.ndarray, hidden: int, *, fit_n: int = 101, check_n: int = 400
) -> LieCheck:
    """Fit ``W`` by the LP ``max t`` s.t. ``dW/dt(x_i) + t (d_i^2/25 + theta_i^2/theta_max^2)
    <= 0`` on a ``fit_n^2`` grid of ``domain \\ X0``, ``W >= 1e-3`` on the unit circle
    (positive definite), ``a + c = 1``; then evaluate ``max dW/dt`` on a ``check_n^2`` grid of
    ``domain \\ X0`` together with 8000 points on the boundary of ``X0`` (``dW/dt`` must stay
    negative up to that boundary, since ``domain \\ X0`` comes arbitrarily close to it)."""
    from scipy.optimize import linprog  # noqa: PLC0415  (only needed for this check)

    D, T = _domain_grid(fit_n)
    A = lie_rows(params, hidden, D, T)
    scale = D**2 / DOMAIN_D**2 + T**2 / DOMAIN_THETA**2
    phi = np.linspace(0.0, np.pi, 180)
    circle = -np.stack([np.cos(phi) ** 2, np.cos(phi) * np.sin(phi), np.sin(phi) ** 2], axis=1)
    A_ub = np.vstack(
        [np.hstack([A, scale[:, None]]), np.hstack([circle, np.zeros((phi.size, 1))])]
    )
    b_ub = np.concatenate([np.zeros(D.size), np.full(phi.size, -1e-3)])
    res = linprog(
        c=[0.0, 0.0, 0.0, -1.0], A_ub=A_ub, b_ub=b_ub, A_eq=[[1.0, 0.0, 1.0, 0.0]], b_eq=[1.0],
        bounds=[(0, None), (None, None), (0, None), (None, 1.0)], method="highs",
    )
    if res.status != 0:
        return LieCheck(False, (math.nan,) * 3, math.inf, (math.nan, math.nan), False, res.message)
    a, b, c = (float(v) for v in res.x[:3])
    D4, T4 = _domain_grid(check_n)
    Dp, Tp = _x0_perimeter()
    D4, T4 = np.concatenate([D4, Dp]), np.concatenate([T4, Tp])
    lie = lie_rows(params, hidden, D4, T4) @ np.array([a, b, c])
    i = int(np.argmax(lie))
    return LieCheck(
        found=True,
        coefficients=(a, b, c),
        worst_lie=float(lie[i]),
        worst_point=(float(D4[i]), float(T4[i])),
        positive_definite=bool(a > 0 and 4 * a * c - b * b > 0),
        message=f"LP margin {res.x[3]:.4g}",
    )


@dataclass(frozen=True)
class PathValidation:
    """Tracking statistics on random piecewise-linear reference paths."""

    paths: int
    rms_d: float  # mean over paths of the RMS distance error [m]
    max_d_p95: float  # 95th percentile over paths of max |d_err| after the first 5 s [m]
    rms_theta: float  # mean over paths of the RMS angle error [rad]
    end_distance: float  # mean distance between the car and the path end at the horizon [m]
    mean_abs_du: float  # mean |u_{k+1} - u_k| (chattering of the discrete-time loop)


def validate_random_paths(
    params: np.ndarray, hidden: int, *, paths: int = 100, seed: int = 12345, dt: float = 0.1,
    V: float = V_DEFAULT,
) -> PathValidation:
    """Simulate the car on ``paths`` random paths (:func:`random_path`, six segments),
    starting at the path start with ``(d_err, theta_err)`` uniform in ``X0``, for
    ``ceil(path length / (V dt))`` steps."""
    rng = np.random.default_rng(seed)
    stats = []
    for _ in range(paths):
        path = random_path(rng)
        e0 = np.array([[rng.uniform(-X0_D, X0_D), rng.uniform(-X0_THETA, X0_THETA)]])
        sc = Scenario(path, start_states(path, e0), int(math.ceil(path.length / (V * dt))))
        _, r = simulate(params, hidden, sc, dt=dt, V=V, record=True)
        d, th, u = r.d_err[:, 0, 0], r.theta_err[:, 0, 0], r.u[:, 0, 0]
        late = r.t >= 5.0
        end = float(np.hypot(r.x[-1, 0, 0] - path.end[0], r.y[-1, 0, 0] - path.end[1]))
        stats.append((
            np.sqrt(np.mean(d**2)), np.abs(d[late]).max(), np.sqrt(np.mean(th**2)), end,
            np.mean(np.abs(np.diff(u))),
        ))
    s = np.array(stats)
    return PathValidation(
        paths=paths, rms_d=float(s[:, 0].mean()), max_d_p95=float(np.percentile(s[:, 1], 95)),
        rms_theta=float(s[:, 2].mean()), end_distance=float(s[:, 3].mean()),
        mean_abs_du=float(s[:, 4].mean()),
    )
