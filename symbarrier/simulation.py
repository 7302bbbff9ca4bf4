"""Simulation of many initial states at once on a fixed time grid.

Two integrators, both driven by the closed loop's own CasADi Function:

* ``cvodes`` (default): CasADi's SUNDIALS integrator, mapped over the batch.  Non-stiff
  loops use Adams with functional iteration (no Jacobian per step); stiff ones (see
  :func:`stiffness`) use BDF with Newton iteration on CasADi's exact Jacobian, because
  Adams' step is bounded by stability to about ``1/|lambda|`` of the fastest mode (hi_ord_4,
  ``lambda = -3979``: 100 seed traces of 10 s took 14.7 s with Adams and take about 0.1 s
  with BDF on this 2-core machine);
* ``rk4``: fixed-step classical Runge-Kutta written in SX and mapped with ``Function.map``,
  much faster for large batches and exact-same graph semantics.

Every CVODES call is quiet: SUNDIALS' and CasADi's warnings (``disable_internal_warnings``,
``show_eval_warnings``) are off and whatever is still written to stderr (CasADi's Function
dump on a failed mapped call) is captured and logged at DEBUG.  When the batched call fails
(a finite escape, ``CV_TOO_MUCH_WORK``), each trace is integrated again alone, and a trace
that fails alone is integrated one grid step at a time, so it keeps every grid point before
the failure; it is NaN after it and flagged in :attr:`Traces.failed`.  The retries have a
budget of :data:`RETRY_STEPS` CVODES steps per call, because a failing call spends its whole
budget (40 Duffing traces that escape: 5 s with 20000 steps per call, 0.4 s with 2000).
"""

from __future__ import annotations

import io
import logging
import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .system.closed_loop import ClosedLoop

log = logging.getLogger(__name__)
METHODS = ("cvodes", "rk4")
# BDF/Newton above this stiffness (the horizon in units of the fastest decay time constant):
# all shipped non-stiff models are <= 928 (quadrotor2d), hi_ord_6 8e3, hi_ord_4 4e4
STIFF_LIMIT = 2000.0
STIFF_SAMPLES = 8


@dataclass(frozen=True, eq=False)
class Traces:
    """Simulated trajectories.

    Attributes
    ----------
    timepts : ndarray, shape (T,)
    states : ndarray, shape (traces, n, T)  -- ``[trace, state, time]``; NaN from the first
        time a trace is non-finite, above ``1e12`` in magnitude or failed to integrate
    labels : tuple of str, the state names
    failed : ndarray of bool, shape (traces,) -- the integrator failed on this trace (its
        points before the failure are kept); ``None`` means none failed
    method : str, the integrator used (``rk4``, ``cvodes-adams``, ``cvodes-bdf``)
    """

    timepts: np.ndarray
    states: np.ndarray
    labels: tuple[str, ...]
    failed: np.ndarray | None = field(default=None)
    method: str = ""

    @property
    def initial(self) -> np.ndarray:
        return self.states[:, :, 0]

    @property
    def failures(self) -> np.ndarray:
        """``(traces,)`` bool: the integrator failed on the trace."""
        if self.failed is None:
            return np.zeros(len(self.states), bool)
        return np.asarray(self.failed, bool)

    def escaped(self) -> np.ndarray:
        """``(traces,)`` bool: the trace escaped to infinity before the horizon: it has a NaN
        point (a state grew beyond ``1e12`` in magnitude, or the integrator stopped)."""
        return ~np.all(np.isfinite(self.states), axis=(1, 2))

    def left_box(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(traces,)`` bool: some point of the trace is outside ``[lo, hi]`` or NaN."""
        S = self.states
        inside = (S >= np.asarray(lo, float)[None, :, None]) \
            & (S <= np.asarray(hi, float)[None, :, None])
        return ~np.all(inside, axis=(1, 2))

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
        failed = None
        if self.failed is not None or other.failed is not None:
            failed = np.concatenate([self.failures, other.failures])
        method = self.method if self.method == other.method else f"{self.method}+{other.method}"
        return Traces(self.timepts, np.concatenate([self.states, other.states]), self.labels,
                      failed, method)

    def save(self, path: str) -> None:
        """``.npz`` with ``timepts``, ``states`` (NaN after an escape), ``labels`` and
        ``failed`` (bool per trace)."""
        np.savez(path, timepts=self.timepts, states=self.states, labels=np.array(self.labels),
                 failed=self.failures)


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
             atol: float = 1e-7, clip: tuple[np.ndarray, np.ndarray] | None = None,
             stiff: bool | None = None) -> Traces:
    """Simulate from each row of ``x0`` (shape ``(N, n)``) on ``t = 0, dt, ..., horizon``.

    ``rtol``/``atol`` are CVODES tolerances (traces only guide the LP; the proof does not
    depend on their accuracy).  With the defaults the points stay within ``2e-4`` of a 1e-10
    reference on the 1000-neuron Dubins loop (Adams, 0.52 s for 100 traces of 10 s), and
    within ``1e-3 * max(1, |x|)`` of the exact solution on the stiff hi_ord_4/hi_ord_6 chains
    (BDF; measured 3.3e-4 and 7.2e-4 over 100 seed traces, Adams 8.2e-4 and 5.6e-4) and of
    scipy Radau at rtol 1e-10 on a nonlinear stiff loop (tests/test_simulate.py).
    ``stiff``: ``None`` decides by :func:`stiffness` at a few of the ``x0``; ``True``/``False``
    force BDF/Newton or Adams/functional.
    A trajectory that escapes (integrator failure or a state beyond 1e12) is padded with NaN
    from that time on; callers use :meth:`Traces.points` to keep the finite points.
    """
    if method not in METHODS:
        raise ValueError(f"unknown integration method '{method}'; use one of {METHODS}")
    x0 = np.atleast_2d(np.asarray(x0, float))
    steps = max(1, int(round(horizon / time_step)))
    timepts = np.linspace(0.0, steps * time_step, steps + 1)
    failed = None
    if method == "rk4":
        grid = _rk4_grid_step(loop, time_step / substeps, substeps, clip).mapaccum(steps)
        out = np.asarray(grid.map(len(x0))(x0.T))  # (n, N*steps)
        X = out.reshape(loop.n, len(x0), steps)
        used = "rk4"
    else:
        if stiff is None:
            stiff = stiffness(loop, x0, horizon, clip) > STIFF_LIMIT
        used = "cvodes-bdf" if stiff else "cvodes-adams"
        X, failed = _cvodes(loop, x0, timepts, rtol, atol, clip, stiff)
    states = np.concatenate([x0[:, :, None], np.transpose(X, (1, 0, 2))], axis=2)
    states = _mask_blowups(states)
    return Traces(timepts, states, loop.states, failed, used)


def stiffness(loop: ClosedLoop, x0: np.ndarray, horizon: float,
              clip: tuple[np.ndarray, np.ndarray] | None = None,
              samples: int = STIFF_SAMPLES) -> float:
    """``horizon * max(-Re lambda)`` over the eigenvalues of the closed-loop Jacobian at up to
    ``samples`` evenly chosen rows of ``x0`` (clipped to ``clip``): how many time constants
    of the fastest decaying mode fit in the horizon, i.e. roughly how many steps an explicit
    (Adams) method needs for stability alone.  Non-finite Jacobians are skipped (0 if none)."""
    x0 = np.atleast_2d(np.asarray(x0, float))
    idx = np.unique(np.linspace(0, len(x0) - 1, min(samples, len(x0))).round().astype(int))
    P = x0[idx]
    if clip is not None:
        P = np.clip(P, clip[0], clip[1])
    n = loop.n
    J = np.asarray(loop.jacobian.map(len(P))(P.T)).reshape(n, len(P), n)  # [i, k, j]
    worst = 0.0
    for k in range(len(P)):
        Jk = J[:, k, :]
        if np.all(np.isfinite(Jk)):
            worst = max(worst, float(np.max(-np.linalg.eigvals(Jk).real)))
    return horizon * worst


def _options(rtol: float, atol: float, stiff: bool, max_steps: int = 20000) -> dict:
    """CVODES options: Adams/functional (no Jacobian) or BDF/Newton; quiet in both."""
    method, iteration = ("bdf", "newton") if stiff else ("adams", "functional")
    return {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps,
            "linear_multistep_method": method, "nonlinear_solver_iteration": iteration,
            "disable_internal_warnings": True, "show_eval_warnings": False,
            "print_stats": False, "verbose": False}


#: CVODES step budget of one trace's retry and of one grid step of the stepwise retry.  A
#: failing call spends its whole budget (a finite escape: 45 ms at 20000 steps, 5 ms at 2000,
#: on the Duffing test model), and a trace that needs more than this over the horizon is
#: still integrated in full by the stepwise retry, which has this budget per grid step.
RETRY_STEPS = 2000


def _cvodes(loop: ClosedLoop, x0: np.ndarray, timepts: np.ndarray, rtol: float,
            atol: float, clip=None, stiff: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(X, failed)``: states ``(n, N, T-1)`` at ``timepts[1:]`` and a bool per trace (the
    integrator stopped before the horizon; the points before are kept, NaN after).

    One batched call first; if any trace fails, each trace again alone, and a trace that
    fails alone again one grid step at a time."""
    x, xdot = loop.ode(clip)
    dae = {"x": x, "ode": xdot}
    integ = ca.integrator("closed_loop_sim", "cvodes", dae, 0.0, timepts[1:],
                          _options(rtol, atol, stiff))
    T = len(timepts) - 1
    failed = np.zeros(len(x0), bool)
    try:
        with _quiet("batched cvodes"):
            res = integ.map(len(x0))(x0=x0.T)["xf"]
        return np.asarray(res).reshape(loop.n, len(x0), T), failed
    except RuntimeError:
        log.debug("batched cvodes failed; simulating traces one by one")
    opts = _options(rtol, atol, stiff, RETRY_STEPS)
    alone = ca.integrator("closed_loop_trace", "cvodes", dae, 0.0, timepts[1:], opts)
    out = np.full((loop.n, len(x0), T), np.nan)
    step = None
    for k, row in enumerate(x0):
        try:
            with _quiet(f"cvodes trace {k}"):
                out[:, k, :] = np.asarray(alone(x0=row)["xf"])
            continue
        except RuntimeError:
            pass
        if step is None:  # the loop is autonomous: one grid interval, restarted per step
            step = ca.integrator("closed_loop_step", "cvodes", dae, 0.0,
                                 float(timepts[1] - timepts[0]), opts)
        out[:, k, :] = _stepwise(step, row, T)
        failed[k] = not np.all(np.isfinite(out[:, k, -1]))
    if failed.any():
        log.info("%d of %d traces failed to integrate; kept up to the failure, NaN after",
                 int(failed.sum()), len(x0))
    return out, failed


def _stepwise(step: ca.Function, row: np.ndarray, T: int) -> np.ndarray:
    """``(n, T)``: ``row`` advanced one grid step at a time until the first failure."""
    out = np.full((len(row), T), np.nan)
    x = row
    for j in range(T):
        try:
            with _quiet("cvodes step"):
                x = np.asarray(step(x0=x)["xf"]).ravel()
        except RuntimeError:
            break
        out[:, j] = x
        if not np.all(np.isfinite(x)):
            break
    return out


@contextmanager
def _quiet(what: str) -> Iterator[None]:
    """Capture everything written to file descriptor 2 and ``sys.stderr`` (CasADi writes its
    Function dumps and warnings there) and log it at DEBUG.  Process-wide while it lasts:
    another thread's stderr in that time is captured too."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        yield
        return
    old_stderr = sys.stderr
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        sys.stderr = io.StringIO()
        try:
            yield
        finally:
            text = sys.stderr.getvalue()
            sys.stderr = old_stderr
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode(errors="replace") + text
            if text:
                lines = text.splitlines()
                log.debug("%s wrote %d lines to stderr (captured), first: %s", what,
                          len(lines), lines[0][:200])


def _mask_blowups(states: np.ndarray, limit: float = 1e12) -> np.ndarray:
    bad = ~np.all(np.isfinite(states) & (np.abs(states) < limit), axis=1)  # (N, T)
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), states.shape[2])
    mask = np.arange(states.shape[2])[None, :] >= first[:, None]
    states = states.copy()
    states[np.repeat(mask[:, None, :], states.shape[1], axis=1)] = np.nan
    return states
