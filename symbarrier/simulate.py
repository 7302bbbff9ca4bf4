"""Simulation of many initial states at once on a fixed time grid.

Two integrators, both driven by the closed loop's own CasADi Function:

* ``cvodes`` (default): CasADi's SUNDIALS integrator (Adams, functional iteration), mapped
  over the batch;
* ``rk4``: fixed-step classical Runge-Kutta written in SX and mapped with ``Function.map``,
  much faster for large batches and exact-same graph semantics.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .system.closed_loop import ClosedLoop

log = logging.getLogger(__name__)
METHODS = ("cvodes", "rk4")


@dataclass(frozen=True, eq=False)
class Traces:
    """Simulated trajectories.

    Attributes
    ----------
    timepts : ndarray, shape (T,)
    states : ndarray, shape (traces, n, T)  -- ``[trace, state, time]``
    labels : tuple of str, the state names
    """

    timepts: np.ndarray
    states: np.ndarray
    labels: tuple[str, ...]

    @property
    def initial(self) -> np.ndarray:
        return self.states[:, :, 0]

    def points(self, finite_only: bool = True, per_trace: int | None = None) -> np.ndarray:
        """Trace points as ``(N, n)``: all, or ``per_trace`` evenly spaced times per trace."""
        S = self.states
        if per_trace is not None and per_trace < S.shape[2]:
            S = S[:, :, np.unique(np.linspace(0, S.shape[2] - 1, per_trace).round().astype(int))]
        P = np.transpose(S, (0, 2, 1)).reshape(-1, S.shape[1])
        return P[np.all(np.isfinite(P), axis=1)] if finite_only else P

    def concat(self, other: Traces) -> Traces:
        if other.states.shape[2] != self.states.shape[2]:
            raise ValueError("cannot join traces on different time grids")
        return Traces(self.timepts, np.concatenate([self.states, other.states]), self.labels)

    def save(self, path: str) -> None:
        np.savez(path, timepts=self.timepts, states=self.states, labels=np.array(self.labels))


def _rk4_grid_step(loop: ClosedLoop, dt: float, substeps: int, clip=None) -> ca.Function:
    """One grid step ``x(t) -> x(t + substeps*dt)`` of classical RK4, unrolled."""
    x0, xdot = loop.ode(clip)
    f = ca.Function("f", [x0], [xdot])
    x = x0
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_grid_step", [x0], [x], ["x"], ["x_next"])


def simulate(loop: ClosedLoop, x0: np.ndarray, horizon: float, time_step: float = 0.1,
             method: str = "cvodes", substeps: int = 4, rtol: float = 1e-5,
             atol: float = 1e-7, clip: tuple[np.ndarray, np.ndarray] | None = None) -> Traces:
    """Simulate from each row of ``x0`` (shape ``(N, n)``) on ``t = 0, dt, ..., horizon``.

    ``rtol``/``atol`` are CVODES tolerances (traces only guide the LP; the proof does not
    depend on their accuracy; on the 1000-neuron Dubins loop the defaults stay within 2e-4
    of a 1e-10 reference and take 0.52 s for 100 traces of 10 s, against 0.71 s at 1e-6).
    A trajectory that blows up (integrator failure or non-finite state) is padded with NaN
    from that time on; callers use :meth:`Traces.points` to keep the finite points.
    """
    if method not in METHODS:
        raise ValueError(f"unknown integration method '{method}'; use one of {METHODS}")
    x0 = np.atleast_2d(np.asarray(x0, float))
    steps = max(1, int(round(horizon / time_step)))
    timepts = np.linspace(0.0, steps * time_step, steps + 1)
    if method == "rk4":
        grid = _rk4_grid_step(loop, time_step / substeps, substeps, clip).mapaccum(steps)
        out = np.asarray(grid.map(len(x0))(x0.T))  # (n, N*steps)
        X = out.reshape(loop.n, len(x0), steps)
    else:
        X = _cvodes(loop, x0, timepts, rtol, atol, clip)
    states = np.concatenate([x0[:, :, None], np.transpose(X, (1, 0, 2))], axis=2)
    states = _mask_blowups(states)
    return Traces(timepts, states, loop.states)


def _cvodes(loop: ClosedLoop, x0: np.ndarray, timepts: np.ndarray, rtol: float,
            atol: float, clip=None) -> np.ndarray:
    x, xdot = loop.ode(clip)
    dae = {"x": x, "ode": xdot}
    # Adams with functional iteration: no Jacobian of the network per Newton step (the
    # closed loops here are not stiff; CVODES reports failure if they are, see below)
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 20000,
            "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
    integ = ca.integrator("closed_loop_sim", "cvodes", dae, 0.0, timepts[1:], opts)
    try:
        res = integ.map(len(x0))(x0=x0.T)["xf"]
        return np.asarray(res).reshape(loop.n, len(x0), len(timepts) - 1)
    except RuntimeError:
        log.info("batched cvodes failed; simulating traces one by one")
    out = np.full((loop.n, len(x0), len(timepts) - 1), np.nan)
    for k, row in enumerate(x0):
        try:
            out[:, k, :] = np.asarray(integ(x0=row)["xf"])
        except RuntimeError:
            log.info("trace %d from %s failed to integrate; padded with NaN", k, row)
    return out


def _mask_blowups(states: np.ndarray, limit: float = 1e12) -> np.ndarray:
    bad = ~np.all(np.isfinite(states) & (np.abs(states) < limit), axis=1)  # (N, T)
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), states.shape[2])
    mask = np.arange(states.shape[2])[None, :] >= first[:, None]
    states = states.copy()
    states[np.repeat(mask[:, None, :], states.shape[1], axis=1)] = np.nan
    return states
