"""The counterexample-guided loop of the paper's Fig. 1 (``lie_region: domain``).

1. Seed traces from ``seed_traces`` random initial states in ``domain \\ (X0 ∪ U)`` (seeded).
2. LP on the trace points inside the domain (decrease rows outside ``X0 ∪ U``, positivity rows
   everywhere) -> candidate ``W`` (infeasible: stop, no conclusion).
3. Lie check with the verifier.  Counterexamples ``x*`` (several per iteration) start new
   simulations whose points, and ``x*`` themselves, join the LP; back to 2.  A ``delta-sat``
   box contributes its centre the same way.  Stop after ``max_iterations``, or when the
   run's ``synthesis.seconds`` are spent (reason ``time_budget``;
   :class:`~symbarrier.synth.context.RunClock`).
4. Level set (``levelset.choose_level``) and its two proofs.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..conditions.barrier import lie_condition
from ..simulation import Traces
from ..verdicts import Reason, Verdict
from .context import LoopContext, LoopOutcome
from .levelset import choose_level
from .lp import LPStatus, solve_lp
from .samplers import seed_states

log = logging.getLogger(__name__)


def scale(ctx: LoopContext) -> np.ndarray:
    """The domain's half-widths about 0, ``r = max(|lo|, |hi|)``."""
    D = ctx.spec.domain
    return np.maximum(np.abs(D.lo), np.abs(D.hi))


def lp_points(ctx: LoopContext, traces: Traces, extra: np.ndarray) -> np.ndarray:
    """The trace points (``lp_points_per_trace`` per trace) and ``extra``, inside the domain."""
    P = traces.points(per_trace=ctx.opts.lp_points_per_trace)
    P = np.concatenate([P, extra]) if len(extra) else P
    return P[ctx.spec.domain.contains(P)]


def decrease_weights(ctx: LoopContext, points: np.ndarray) -> np.ndarray:
    """Decrease rows only where the Lie condition is checked: outside ``X0 ∪ U``
    (``s_k = |x_k / r|^2``, 0 inside, so an equilibrium inside ``X0`` is no obstacle)."""
    s = np.sum((points / scale(ctx)) ** 2, axis=1)
    inside = ctx.spec.initial.contains(points) | ctx.spec.unsafe.contains(points)
    return np.where(inside, 0.0, s)


def run(ctx: LoopContext) -> LoopOutcome:
    """Steps 1-4 of the module docstring; the outcome says ``safe`` or why not."""
    o, rec = ctx.opts, ctx.record
    traces = ctx.simulate(seed_states(ctx.spec, o.seed_traces, ctx.rng))
    extra = np.zeros((0, ctx.loop.n))
    c, lie = None, None
    for it in range(1, o.max_iterations + 1):
        if ctx.out_of_time():
            return ctx.time_up(traces, c, lie)
        rec.iterations = it
        points = lp_points(ctx, traces, extra)
        lp = solve_lp(ctx.template, points, scale(ctx), o.lp_epsilon,
                      decrease_weights(ctx, points), factor=ctx.loop.network_factor())
        rec.lp.append(lp)
        rec.lp_s += lp.seconds
        if not lp.ok:
            reason = (Reason.LP_INFEASIBLE if lp.status is LPStatus.INFEASIBLE
                      else Reason.LP_FAILED)
            return ctx.finish(traces, reason, None, None, lp.message)
        c = lp.coefficients
        lie = ctx.lie_check(lie_condition(ctx.loop, ctx.template, c, o.gamma))
        log.info("iteration %d: LP margin %.3g, lie %s (%d boxes, %.3f s)", it, lp.margin,
                 lie.verdict.value, lie.boxes, lie.seconds)
        if lie.proved:
            break
        if lie.verdict is Verdict.COUNTEREXAMPLE:
            new = lie.counterexamples
        elif lie.verdict is Verdict.DELTA_SAT:
            new = (0.5 * (lie.box[0] + lie.box[1]))[None, :]
        elif ctx.out_of_time(lie):
            return ctx.time_up(traces, c, lie)
        else:
            return ctx.finish(traces, Reason.VERIFIER_BUDGET, c, lie, lie.message)
        extra = np.concatenate([extra, new])
        traces = traces.concat(ctx.simulate(new))
    else:
        return ctx.finish(traces, Reason.MAX_ITERATIONS, c, lie,
                          f"the Lie condition still fails after {o.max_iterations} iterations")
    rec.generator_s = time.perf_counter() - ctx.t0
    level = choose_level(ctx.loop, ctx.template, c, ctx.verifier, o.verifier_budget, ctx.rng)
    if not level.ok and ctx.out_of_time():
        return ctx.time_up(traces, c, lie, level)
    return ctx.finish(traces, None if level.ok else Reason.LEVEL_SET_NOT_FOUND, c, lie,
                      level=level)
