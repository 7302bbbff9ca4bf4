"""Falsification witnesses: a trajectory from ``X0`` that reaches ``U``, re-checked before it
is reported (``"status": "unsafe"`` in a certificate, exit code 4).

The synthesis loops only *suggest* a witness: an initial state ``x0`` and a time at which
their cheap simulation (CVODES at rtol 1e-5, the vector field clipped outside the domain)
was in ``U``.  :func:`confirm` locates the first entry on a fine grid (CVODES, unclipped,
rtol = atol = :data:`RTOL`), keeps the trajectory up to it at :data:`STORED` intervals, and
then applies :func:`check_stored` to those stored times -- the same procedure, on the same
times, that :func:`recheck` applies to a recorded witness, so ``verify`` and ``recheck``
agree by construction.  :func:`check_stored` integrates the unclipped closed loop **twice**:

* (A) CVODES Adams (BDF when the loop is stiff) at rtol = atol = :data:`RTOL` = 1e-10, and
* (B) CVODES BDF at rtol = atol = :data:`RTOL_B` = 1e-12 (another method and a tolerance
  100x tighter; for a stiff loop only the tolerance differs),

and confirms only when

* ``x0`` lies in ``X0``: the degenerate box ``[x0, x0]`` is classified inside ``X0`` by
  :meth:`StateSet.classify_rigorous` (arb, independent of float rounding);
* the two integrations agree at every stored time to ``AGREE * (1 + |x|_inf)``, and their
  end points to the margin ``eps`` below (a trajectory that is exponentially sensitive, such
  as one riding the stable manifold of a saddle, moves when the tolerance changes and is
  not confirmed);
* both end points ``p`` lie in ``U`` *with a margin*: the box ``p ± eps`` with
  ``eps = MARGIN * (1 + |p|_inf)`` is classified inside ``U`` by ``classify_rigorous``.
  At ``t = 0`` (a point of ``X0 ∩ U``, nothing is integrated) ``eps = 0``: the point
  itself must be certainly inside both sets.

A confirmed witness is **numerically confirmed (two integrators agree)**: a numerical
argument, not a proof.  There is no validated integration, and the vector field is evaluated
in floating point: a term that is 0 over the reals but 4e-13 in floats can push a trajectory
that is exactly safe over the reals out of the domain, and both integrators see the same
float vector field.  A trajectory that only grazes ``U`` (a set thinner than the margin, an
entry through a corner) is not confirmed, and the run stays ``unknown`` with the reason.

:func:`recheck` applies :func:`check_stored` to a recorded
:class:`~symbarrier.certificate.Witness` and also requires every recorded state to agree
with integration (A) to ``AGREE * (1 + |x|_inf)``.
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

RTOL = 1e-10            # CVODES tolerances of integration (A)
ATOL = 1e-10
RTOL_B = 1e-12          # CVODES BDF tolerances of integration (B), the independent one
ATOL_B = 1e-12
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


def _is_stiff(loop: ClosedLoop, x0: np.ndarray, t_end: float) -> bool:
    return stiffness(loop, np.asarray(x0, float)[None, :], t_end) > STIFF_LIMIT


def integrate(loop: ClosedLoop, x0: np.ndarray, times: np.ndarray,
              second: bool = False) -> np.ndarray:
    """States ``(len(times), n)`` of the unclipped closed loop from ``x0`` at ``times``
    (``times[0] == 0``, increasing): integration (A), CVODES at :data:`RTOL`/:data:`ATOL`
    (BDF when :func:`~symbarrier.simulate.stiffness` says the loop is stiff, else Adams),
    or with ``second`` integration (B), CVODES BDF at :data:`RTOL_B`/:data:`ATOL_B`.
    Raises ``RuntimeError`` when CVODES fails."""
    x0 = np.asarray(x0, float)
    if len(times) == 1:
        return x0[None, :]
    x, xdot = loop.ode()
    bdf = second or _is_stiff(loop, x0, float(times[-1]))
    method, iteration = ("bdf", "newton") if bdf else ("adams", "functional")
    tol = (ATOL_B, RTOL_B) if second else (ATOL, RTOL)
    opts = {"abstol": tol[0], "reltol": tol[1], "max_num_steps": 2_000_000,
            "linear_multistep_method": method, "nonlinear_solver_iteration": iteration,
            "disable_internal_warnings": True, "show_eval_warnings": False,
            "print_stats": False, "verbose": False}
    integ = ca.integrator("witness", "cvodes", {"x": x, "ode": xdot}, 0.0,
                          [float(t) for t in times[1:]], opts)
    out = np.asarray(integ(x0=x0)["xf"]).reshape(loop.n, len(times) - 1).T
    return np.concatenate([x0[None, :], out])


def describe(loop: ClosedLoop, x0: np.ndarray, t_end: float) -> str:
    """The integrators of :func:`check_stored`, as recorded in ``witness.integrator``."""
    a = "bdf" if _is_stiff(loop, x0, t_end) else "adams"
    return (f"cvodes-{a} rtol={RTOL:g} atol={ATOL:g} and cvodes-bdf rtol={RTOL_B:g} "
            f"atol={ATOL_B:g} agree")


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row: ``|a - b|_inf / (1 + max(|a|_inf, |b|_inf))``; NaN rows count as inf."""
    scale = 1.0 + np.maximum(np.max(np.abs(a), axis=1), np.max(np.abs(b), axis=1))
    err = np.max(np.abs(a - b), axis=1) / scale
    return np.where(np.isfinite(err), err, np.inf)


def check_stored(spec: ModelSpec, loop: ClosedLoop, x0: np.ndarray, times: np.ndarray
                 ) -> tuple[np.ndarray | None, str]:
    """The two-integrator check of the module docstring on the stored ``times``
    (``times[-1] > 0``): ``(states of integration A, message)`` when confirmed, else
    ``(None, why not)``."""
    try:
        A = integrate(loop, x0, times)
        B = integrate(loop, x0, times, second=True)
    except RuntimeError as err:
        return None, f"a re-integration failed ({str(err).splitlines()[0][:120]})"
    t = float(times[-1])
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        return None, "a re-integration is not finite along the trajectory"
    err = _relative(A, B)
    if not np.all(err <= AGREE):
        k = int(np.argmax(~(err <= AGREE)))
        return None, (f"the two integrators (rtol {RTOL:g} and {RTOL_B:g}) disagree at "
                      f"t = {times[k]:.6g} by {err[k]:.3g} (relative; at most {AGREE:g}): "
                      "the trajectory is too sensitive to be confirmed numerically")
    eps = max(margin(A[-1], t), margin(B[-1], t))
    if float(np.max(np.abs(A[-1] - B[-1]))) > eps:
        return None, (f"the end point moves by {float(np.max(np.abs(A[-1] - B[-1]))):.3g} "
                      f"between rtol {RTOL:g} and {RTOL_B:g}, more than the margin {eps:.3g}")
    for name, p in (("A", A[-1]), ("B", B[-1])):
        if not in_unsafe(spec, p, t):
            return None, (f"x(t = {t:.6g}) = {np.round(p, 9).tolist()} (integration {name}) "
                          f"is not in U with margin {MARGIN:g} (relative)")
    return A, (f"numerically confirmed (two integrators agree: {describe(loop, x0, t)}, to "
               f"{float(np.max(err)):.2g}): x(t = {t:.6g}) = {np.round(A[-1], 9).tolist()} "
               f"is in U with margin {MARGIN:g} (relative)")


def _stored(times: np.ndarray, states: np.ndarray, j: int) -> tuple[np.ndarray, np.ndarray]:
    """The trajectory up to and including index ``j``, at most :data:`STORED` intervals
    (evenly spaced indices, always the first and the last)."""
    idx = np.unique(np.linspace(0, j, min(j, STORED) + 1).round().astype(int))
    return times[idx], states[idx]


def confirm(spec: ModelSpec, loop: ClosedLoop, x0: np.ndarray, t_hit: float,
            time_step: float) -> WitnessCheck:
    """Re-check the suggested witness ``(x0, t_hit)`` (see the module docstring): locate the
    first grid point that satisfies the margin rule with integration (A) on
    ``[0, t_hit + 2 time_step]`` (at most :data:`GRID` intervals, at most ``time_step / 10``
    apart), store the trajectory up to it (:data:`STORED` intervals) and confirm it with
    :func:`check_stored` on the stored times, as :func:`recheck` will."""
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
        return WitnessCheck(False, None, f"the re-integration at rtol {RTOL:g} failed "
                            f"({str(err).splitlines()[0][:120]})")
    finite = np.all(np.isfinite(states), axis=1)
    cand = np.flatnonzero(finite & spec.unsafe.contains(np.where(finite[:, None], states, 0)))
    for j in cand[:200]:
        if in_unsafe(spec, states[j], float(times[j])) and finite[: j + 1].all():
            T, _ = _stored(times, states, int(j))
            S, why = check_stored(spec, loop, x0, T)
            if S is None:
                return WitnessCheck(False, None, f"the re-integrated trajectory reaches U at "
                                    f"t = {T[-1]:.6g} but is not confirmed: {why}")
            w = Witness(tuple(float(v) for v in x0), float(T[-1]),
                        tuple(float(v) for v in S[-1]), tuple(float(t) for t in T),
                        tuple(tuple(float(v) for v in row) for row in S),
                        describe(loop, x0, float(T[-1])))
            return WitnessCheck(True, w, why)
    if len(cand):
        return WitnessCheck(False, None, f"the re-integrated trajectory (rtol {RTOL:g}) "
                            f"touches U but never lies in it with margin {MARGIN:g}")
    return WitnessCheck(False, None, f"no point of the re-integrated trajectory (rtol "
                        f"{RTOL:g}) sampled every {t_end / k:.3g} s up to t = {t_end:.6g} is "
                        "in U; a set thinner than that step can lie in between")


def recheck(spec: ModelSpec, loop: ClosedLoop, w: Witness) -> WitnessCheck:
    """Re-check a recorded witness: :func:`check_stored` on ``w.times`` from ``w.initial``
    (two integrators that agree, the margin rule at the end), and every recorded state
    equal to integration (A) to :data:`AGREE` (relative)."""
    x0 = np.asarray(w.initial, float)
    if len(x0) != spec.n_states:
        return WitnessCheck(False, None, f"the witness has {len(x0)} states, the model "
                            f"{spec.n_states}")
    if not in_initial(spec, x0):
        return WitnessCheck(False, None, f"the witness's initial state {x0.tolist()} is not "
                            "certainly in X0")
    times = np.asarray(w.times, float)
    if len(times) == 1:
        if not in_unsafe(spec, x0, 0.0):
            return WitnessCheck(False, None, f"the initial state {x0.tolist()} is not "
                                "certainly in U (arb classification)")
        return WitnessCheck(True, w, f"the initial state {x0.tolist()} is in X0 ∩ U (arb)")
    states, why = check_stored(spec, loop, x0, times)
    if states is None:
        return WitnessCheck(False, None, f"not confirmed: {why}")
    err = _relative(states, np.asarray(w.states, float))
    if not np.all(err <= AGREE):
        k = int(np.argmax(~(err <= AGREE)))
        return WitnessCheck(False, None, f"the recorded state at t = {times[k]:.6g} "
                            f"differs from the re-integration by {err[k]:.3g} (relative; at "
                            f"most {AGREE:g} allowed): the trajectory is not a solution")
    return WitnessCheck(True, w, why)
