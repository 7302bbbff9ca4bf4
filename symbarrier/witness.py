"""Falsification witnesses: a trajectory from ``X0`` that reaches ``U``, re-checked before it
is reported (``"status": "unsafe"`` in a certificate, exit code 4).

The synthesis loops only *suggest* a witness: an initial state ``x0`` and a time at which
their cheap simulation (CVODES at rtol 1e-5, the vector field clipped outside the domain)
was in ``U``.  :func:`confirm` integrates it again, unclipped, with tight tolerances
(CVODES rtol = atol = :data:`RTOL`) and accepts it only under the **margin rule**:

* ``x0`` lies in ``X0``: the degenerate box ``[x0, x0]`` is classified inside ``X0`` by
  :meth:`StateSet.classify_rigorous` (arb, independent of float rounding);
* some grid point ``p = x(t)`` lies in ``U`` *with a margin*: the whole box
  ``p ± eps`` with ``eps = MARGIN * (1 + |p|_inf)`` is classified inside ``U`` by
  ``classify_rigorous``.  At ``t = 0`` (a point of ``X0 ∩ U``, nothing is integrated)
  ``eps = 0``: the point itself must be certainly inside both sets.

``MARGIN = 1e-6`` is four orders of magnitude above the tolerances, so a point accepted is
not in ``U`` "by rounding" or by integration error on well-conditioned trajectories; it is a
numerical argument, not a proof (no validated integration).  A trajectory that only grazes
``U`` (a set thinner than the margin, an entry through a corner) is not confirmed, and the
run stays ``unknown`` with the reason why.

:func:`recheck` repeats the check on a recorded :class:`~symbarrier.certificate.Witness`:
the trajectory is integrated again from its initial state at its recorded times, every
recorded state must agree with the new integration to ``AGREE * (1 + |x|_inf)``, and the
final one must satisfy the margin rule.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .certificate import Witness
from .model.spec import ModelSpec
from .simulation import STIFF_LIMIT, stiffness
from .system.closed_loop import ClosedLoop

log = logging.getLogger(__name__)

RTOL = 1e-10            # CVODES tolerances of the re-integration
ATOL = 1e-10
MARGIN = 1e-6           # relative half-width of the box around x(t) that must lie in U
AGREE = 1e-6            # recorded states must agree with the re-integration to this (relative)
GRID = 20_000           # at most this many grid intervals on [0, t_end] when confirming
STORED = 400            # at most this many intervals of the stored trajectory


@dataclass(frozen=True)
class WitnessCheck:
    """The outcome of :func:`confirm` or :func:`recheck`: ``witness`` when confirmed."""

    confirmed: bool
    witness: Witness | None
    message: str


def margin(point: np.ndarray, time: float) -> float:
    """``eps`` of the margin rule: 0 at ``t = 0``, else ``MARGIN * (1 + |p|_inf)``."""
    return 0.0 if time == 0 else MARGIN * (1.0 + float(np.max(np.abs(point))))


def in_unsafe(spec: ModelSpec, point: np.ndarray, time: float) -> bool:
    """The margin rule for ``U``: the box ``point ± eps`` is certainly inside ``U``."""
    eps = margin(point, time)
    return bool(spec.unsafe.classify_rigorous(point - eps, point + eps)[0])


def in_initial(spec: ModelSpec, x0: np.ndarray) -> bool:
    """``x0`` is certainly in ``X0`` (arb classification of the degenerate box)."""
    return bool(spec.initial.classify_rigorous(x0, x0)[0])


def integrate(loop: ClosedLoop, x0: np.ndarray, times: np.ndarray) -> np.ndarray:
    """States ``(len(times), n)`` of the unclipped closed loop from ``x0`` at ``times``
    (``times[0] == 0``, increasing), CVODES at rtol/atol :data:`RTOL`/:data:`ATOL` (BDF
    when :func:`~symbarrier.simulate.stiffness` says the loop is stiff).  Raises
    ``RuntimeError`` when CVODES fails."""
    x0 = np.asarray(x0, float)
    if len(times) == 1:
        return x0[None, :]
    x, xdot = loop.ode()
    stiff = stiffness(loop, x0[None, :], float(times[-1])) > STIFF_LIMIT
    method, iteration = ("bdf", "newton") if stiff else ("adams", "functional")
    opts = {"abstol": ATOL, "reltol": RTOL, "max_num_steps": 500_000,
            "linear_multistep_method": method, "nonlinear_solver_iteration": iteration,
            "disable_internal_warnings": True, "show_eval_warnings": False,
            "print_stats": False, "verbose": False}
    integ = ca.integrator("witness", "cvodes", {"x": x, "ode": xdot}, 0.0,
                          [float(t) for t in times[1:]], opts)
    out = np.asarray(integ(x0=x0)["xf"]).reshape(loop.n, len(times) - 1).T
    return np.concatenate([x0[None, :], out])


def describe(loop: ClosedLoop, x0: np.ndarray, t_end: float) -> str:
    stiff = stiffness(loop, np.asarray(x0, float)[None, :], t_end) > STIFF_LIMIT
    return f"cvodes-{'bdf' if stiff else 'adams'} rtol={RTOL:g} atol={ATOL:g}"


def _stored(times: np.ndarray, states: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray]:
    """The trajectory up to and including index ``j``, at most :data:`STORED` intervals
    (evenly spaced indices, always the first and the last)."""
    idx = np.unique(np.linspace(0, j, min(j, STORED) + 1).round().astype(int))
    return times[idx], states[idx]


def confirm(spec: ModelSpec, loop: ClosedLoop, x0: np.ndarray, t_hit: float,
            time_step: float) -> WitnessCheck:
    """Re-check the suggested witness ``(x0, t_hit)`` (see the module docstring): integrate
    on ``[0, t_hit + 2 time_step]`` (at most :data:`GRID` intervals, at most ``time_step / 10``
    apart) and take the first grid point that satisfies the margin rule."""
    x0 = np.asarray(x0, float)
    if not in_initial(spec, x0):
        return WitnessCheck(False, None, f"the initial state {x0.tolist()} is not certainly "
                            "in X0")
    if t_hit == 0:
        if not in_unsafe(spec, x0, 0.0):
            return WitnessCheck(False, None, f"the initial state {x0.tolist()} is not "
                                "certainly in U (arb classification)")
        p = tuple(float(v) for v in x0)
        return WitnessCheck(True, Witness(p, 0.0, p, (0.0,), (p,), "none (t = 0)"),
                            f"the initial state {x0.tolist()} is in X0 ∩ U (arb)")
    t_end = float(t_hit) + 2.0 * time_step
    k = int(min(GRID, max(1, math.ceil(t_end / (time_step / 10.0)))))
    times = np.linspace(0.0, t_end, k + 1)
    try:
        states = integrate(loop, x0, times)
    except RuntimeError as err:
        return WitnessCheck(False, None, "the re-integration at rtol 1e-10 failed "
                            f"({str(err).splitlines()[0][:120]})")
    finite = np.all(np.isfinite(states), axis=1)
    cand = np.flatnonzero(finite & spec.unsafe.contains(np.where(finite[:, None], states, 0)))
    for j in cand[:200]:
        if in_unsafe(spec, states[j], float(times[j])) and finite[: j + 1].all():
            T, S = _stored(times, states, int(j))
            w = Witness(tuple(float(v) for v in x0), float(T[-1]),
                        tuple(float(v) for v in S[-1]), tuple(float(t) for t in T),
                        tuple(tuple(float(v) for v in row) for row in S),
                        describe(loop, x0, t_end))
            return WitnessCheck(True, w, f"re-integrated ({w.integrator}): x(t = "
                                f"{w.time:.6g}) is in U with margin {MARGIN:g} (relative)")
    if len(cand):
        return WitnessCheck(False, None, f"the re-integrated trajectory (rtol {RTOL:g}) "
                            f"touches U but never lies in it with margin {MARGIN:g}")
    return WitnessCheck(False, None, f"the re-integrated trajectory (rtol {RTOL:g}) does not "
                        f"reach U by t = {t_end:.6g}")


def recheck(spec: ModelSpec, loop: ClosedLoop, w: Witness) -> WitnessCheck:
    """Re-check a recorded witness: integrate from ``w.initial`` at ``w.times``, compare
    every recorded state (:data:`AGREE`), and apply the margin rule to the final one."""
    x0 = np.asarray(w.initial, float)
    if len(x0) != spec.n_states:
        return WitnessCheck(False, None, f"the witness has {len(x0)} states, the model "
                            f"{spec.n_states}")
    if not in_initial(spec, x0):
        return WitnessCheck(False, None, f"the witness's initial state {x0.tolist()} is not "
                            "certainly in X0")
    times = np.asarray(w.times, float)
    try:
        states = integrate(loop, x0, times)
    except RuntimeError as err:
        return WitnessCheck(False, None, "the re-integration at rtol 1e-10 failed "
                            f"({str(err).splitlines()[0][:120]})")
    rec = np.asarray(w.states, float)
    scale = 1.0 + np.max(np.abs(states), axis=1)
    err = np.max(np.abs(states - rec), axis=1) / scale
    if not np.all(err <= AGREE):
        k = int(np.argmax(~(err <= AGREE)))
        return WitnessCheck(False, None, f"the recorded state at t = {times[k]:.6g} "
                            f"differs from the re-integration by {err[k]:.3g} (relative; at "
                            f"most {AGREE:g} allowed): the trajectory is not a solution")
    p = states[-1]
    if not in_unsafe(spec, p, float(times[-1])):
        return WitnessCheck(False, None, f"x(t = {times[-1]:.6g}) = {p.tolist()} is not in U "
                            f"with margin {MARGIN:g} (relative)")
    return WitnessCheck(True, w, f"re-integrated ({describe(loop, x0, times[-1])}): x(t = "
                        f"{times[-1]:.6g}) = {np.round(p, 9).tolist()} is in U with margin "
                        f"{MARGIN:g}; the trajectory agrees to {float(np.max(err)):.2g}")
