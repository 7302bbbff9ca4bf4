"""The counterexample-guided loop of the paper's Fig. 1.

1. Seed traces from ``seed_traces`` random initial states in ``domain \\ (X0 ∪ U)`` (seeded).
2. LP on the trace points inside the domain (decrease rows outside ``X0 ∪ U``, positivity rows
   everywhere) -> candidate ``W`` (infeasible: stop, no conclusion).
3. Lie check with the verifier.  Counterexamples ``x*`` (several per iteration) start new
   simulations whose points, and ``x*`` themselves, join the LP; back to 2.  A ``delta-sat``
   box contributes its centre the same way.  Stop after ``max_iterations``, or when the
   run's ``synthesis.seconds`` are spent (reason ``time_budget``; :class:`RunClock`).
4. Level set (``levelset.choose_level``) and its two proofs.

Timings follow the paper's Table 1: ``lp_s`` (all LP solves), ``query_s`` (all Lie queries),
``generator_s`` (steps 1-3), ``other_s`` (everything else: level set, bookkeeping), ``total_s``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..conditions.barrier import lie_condition
from ..conditions.query import Query
from ..model.spec import ModelSpec, SynthesisOptions, VerifierBudget
from ..simulate import Traces, simulate
from ..system.closed_loop import ClosedLoop, build_closed_loop
from ..system.sets import rejection_sample
from ..template.basis import Template, build_template
from ..verifiers.base import QueryResult, Verdict, Verifier
from .levelset import LevelResult, choose_level
from .lp import LPResult, LPStatus, solve_lp

log = logging.getLogger(__name__)


@dataclass
class LoopRecord:
    """What the loop did (mutable while running; frozen into the Certificate at the end)."""

    iterations: int = 0
    lp_s: float = 0.0
    query_s: float = 0.0
    generator_s: float = 0.0
    total_s: float = 0.0
    lp: list[LPResult] = field(default_factory=list)
    lie: list[QueryResult] = field(default_factory=list)
    traces: Traces | None = None


@dataclass(frozen=True, eq=False)
class LoopOutcome:
    status: str                      # "safe" or "unknown"
    reason: str | None
    template: Template
    coefficients: np.ndarray | None
    level: LevelResult | None
    lie: QueryResult | None
    record: LoopRecord
    loop: ClosedLoop
    message: str = ""


def seed_states(spec: ModelSpec, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` uniform points of ``domain \\ (X0 ∪ U)`` (rejection sampling)."""
    D = spec.domain
    return rejection_sample(rng, count, D.lo, D.hi,
                            lambda X: ~spec.initial.contains(X) & ~spec.unsafe.contains(X),
                            "domain \\ (X0 ∪ U) (for seed states)", 1000,
                            batch=4 * count + 16)


class RunClock(Verifier):
    """The verifier of one run under its whole-run budget ``synthesis.seconds``.

    Each query's ``seconds`` is capped by the time left before ``deadline`` (a
    ``time.perf_counter()`` value); once it is spent, queries return ``timeout`` at once.
    ``capped`` says whether the last query ran under the run's cap rather than its own
    budget, so that its ``timeout`` is the run's (reason ``time_budget``).
    """

    def __init__(self, inner: Verifier, deadline: float) -> None:
        self.inner, self.deadline, self.capped = inner, deadline, False
        self.name, self.capabilities = inner.name, inner.capabilities

    def left(self) -> float:
        return self.deadline - time.perf_counter()

    def check(self, query: Query, budget: VerifierBudget, *, want: int = 1) -> QueryResult:
        left = self.left()
        self.capped = left < budget.seconds
        if left <= 0:
            return QueryResult(query.name, Verdict.TIMEOUT, verifier=self.name,
                               message="the run's time budget (synthesis.seconds) is spent")
        if self.capped:
            budget = replace(budget, seconds=left)
        return self.inner.check(query, budget, want=want)


class Synthesizer:
    """Runs the loop for one model with one verifier and seed.

    ``run`` keeps to ``synthesis.seconds`` of wall-clock time: the time left caps every
    verifier query (:class:`RunClock`), and the loops stop with reason ``time_budget``
    between steps once it is spent (a simulation or LP solve that has started finishes).
    """

    def __init__(self, spec: ModelSpec, verifier: Verifier, seed: int = 0,
                 options: SynthesisOptions | None = None, method: str = "cvodes") -> None:
        self.spec, self.verifier, self.seed = spec, verifier, seed
        self.engine = verifier                # the verifier without the run's clock
        self.opts = options or spec.synthesis
        self.rng = np.random.default_rng(seed)
        self.loop = build_closed_loop(spec)
        self.template = build_template(spec, self.loop, self.opts)
        self.method = method
        D = spec.domain
        self.scale = np.maximum(np.abs(D.lo), np.abs(D.hi))

    def simulate(self, x0: np.ndarray) -> Traces:
        """Traces with the vector field clipped to the domain widened by 5 % (the same flow
        while inside it, which is all the LP reads; escaping trajectories stay cheap)."""
        w = 0.05 * (self.spec.domain.hi - self.spec.domain.lo)
        clip = (self.spec.domain.lo - w, self.spec.domain.hi + w)
        return simulate(self.loop, x0, self.opts.horizon, self.opts.time_step, self.method,
                        clip=clip)

    def lp_points(self, traces: Traces, extra: np.ndarray) -> np.ndarray:
        P = traces.points(per_trace=self.opts.lp_points_per_trace)
        P = np.concatenate([P, extra]) if len(extra) else P
        return P[self.spec.domain.contains(P)]

    def decrease_weights(self, points: np.ndarray) -> np.ndarray:
        """Decrease rows only where the Lie condition is checked: outside ``X0 ∪ U``
        (``s_k = |x_k / r|^2``, 0 inside, so an equilibrium inside ``X0`` is no obstacle)."""
        s = np.sum((points / self.scale) ** 2, axis=1)
        inside = self.spec.initial.contains(points) | self.spec.unsafe.contains(points)
        return np.where(inside, 0.0, s)

    def precheck(self, samples: int = 20000) -> tuple[str, str] | None:
        """``(reason, message)`` when this model cannot be certified because of its sets.

        ``X0 ⊂ domain`` and ``X0 ∩ U = ∅`` are proved by branch-and-prune
        (:mod:`symbarrier.system.relations`), not sampled.  A point of ``X0`` outside the
        domain (or an unbounded ``X0``) is a modelling error: :class:`ModelFileError`
        (exit 2), because the domain is where the proof lives.  A point of ``X0 ∩ U`` means
        the system is unsafe at ``t = 0`` (reason ``initial_set_meets_unsafe``, the point in
        the message); an undecided search ends not certified (``initial_set_undecided``),
        never safe.  The sampled look comes first (same random stream as before).
        """
        from ..errors import ModelFileError
        from ..system.relations import VIOLATED, inside_domain, meets_unsafe
        spec, D = self.spec, self.spec.domain
        inside = inside_domain(spec.initial, D)
        if inside.status == VIOLATED:
            raise ModelFileError(f"{inside.message}; the initial set must lie inside the "
                                 "domain box: shrink sets.initial or widen sets.domain",
                                 file=spec.path, key="sets.initial")
        if not inside.proved:
            return ("initial_set_undecided", "could not prove that the initial set lies "
                    f"inside the domain ({inside.message})")
        try:
            X = spec.initial.sample(self.rng, samples, D)
        except ValueError:
            X = np.zeros((0, D.lo.size))
        bad = X[spec.unsafe.contains(X)]
        if len(bad):
            return ("initial_set_meets_unsafe",
                    f"the initial state {bad[0].tolist()} is in the unsafe set")
        meet = meets_unsafe(spec.initial, spec.unsafe, D)
        if meet.status == VIOLATED:
            return "initial_set_meets_unsafe", meet.message
        if not meet.proved:
            return ("initial_set_undecided", "could not prove that the initial set and the "
                    f"unsafe set are disjoint ({meet.message})")
        return None

    def out_of_time(self, result: QueryResult | None = None) -> bool:
        """The run's budget is spent (or ``result`` timed out under the run's cap)."""
        clock = self.verifier
        if not isinstance(clock, RunClock):
            return False
        if result is not None:
            return result.verdict is Verdict.TIMEOUT and clock.capped
        return clock.left() <= 0

    def time_up(self, rec: LoopRecord, traces: Traces | None, t0: float,
                c: np.ndarray | None, lie: QueryResult | None,
                level: LevelResult | None = None) -> LoopOutcome:
        """The outcome of a run whose ``synthesis.seconds`` are spent."""
        return self.finish(rec, traces, t0, "time_budget", c, lie,
                           f"the run's time budget synthesis.seconds = {self.opts.seconds:g} s"
                           f" was spent after {rec.iterations} iteration(s); raise it, e.g. "
                           "--set seconds=1200", level)

    def run(self) -> LoopOutcome:
        t0 = time.perf_counter()
        rec = LoopRecord()
        o = self.opts
        self.verifier = RunClock(self.engine, t0 + o.seconds)
        problem = self.precheck()
        if problem is not None:
            return self.finish(rec, None, t0, problem[0], None, None, problem[1])
        if o.lie_region == "level_set":
            from .level_loop import run_level_set
            return run_level_set(self, rec, t0)
        traces = self.simulate(seed_states(self.spec, o.seed_traces, self.rng))
        extra = np.zeros((0, self.loop.n))
        c, lie = None, None
        for it in range(1, o.max_iterations + 1):
            if self.out_of_time():
                return self.time_up(rec, traces, t0, c, lie)
            rec.iterations = it
            points = self.lp_points(traces, extra)
            lp = solve_lp(self.template, points, self.scale, o.lp_epsilon,
                          self.decrease_weights(points), factor=self.loop.network_factor())
            rec.lp.append(lp)
            rec.lp_s += lp.seconds
            if not lp.ok:
                reason = "lp_infeasible" if lp.status is LPStatus.INFEASIBLE else "lp_failed"
                return self.finish(rec, traces, t0, reason, None, None, lp.message)
            c = lp.coefficients
            q = lie_condition(self.loop, self.template, c, o.gamma)
            t_q = time.perf_counter()
            lie = self.verifier.check(q, o.verifier_budget, want=o.counterexamples_per_iteration)
            rec.query_s += time.perf_counter() - t_q
            rec.lie.append(lie)
            log.info("iteration %d: LP margin %.3g, lie %s (%d boxes, %.3f s)", it, lp.margin,
                     lie.verdict.value, lie.boxes, lie.seconds)
            if lie.proved:
                break
            if lie.verdict is Verdict.COUNTEREXAMPLE:
                new = lie.counterexamples
            elif lie.verdict is Verdict.DELTA_SAT:
                new = (0.5 * (lie.box[0] + lie.box[1]))[None, :]
            elif self.out_of_time(lie):
                return self.time_up(rec, traces, t0, c, lie)
            else:
                return self.finish(rec, traces, t0, "verifier_budget", c, lie, lie.message)
            extra = np.concatenate([extra, new])
            traces = traces.concat(self.simulate(new))
        else:
            return self.finish(rec, traces, t0, "max_iterations", c, lie,
                               f"the Lie condition still fails after {o.max_iterations} "
                               "iterations")
        rec.generator_s = time.perf_counter() - t0
        level = choose_level(self.loop, self.template, c, self.verifier, o.verifier_budget,
                             self.rng)
        if not level.ok and self.out_of_time():
            return self.time_up(rec, traces, t0, c, lie, level)
        reason = None if level.ok else "level_set_not_found"
        return self.finish(rec, traces, t0, reason, c, lie, level=level)

    def finish(self, rec: LoopRecord, traces: Traces, t0: float, reason: str | None,
               c: np.ndarray | None, lie: QueryResult | None, message: str = "",
               level: LevelResult | None = None) -> LoopOutcome:
        rec.traces = traces
        rec.total_s = time.perf_counter() - t0
        if not rec.generator_s:
            rec.generator_s = rec.total_s
        if message:
            log.info("not certified (%s): %s", reason, message)
        status = "safe" if reason is None else "unknown"
        if reason == "level_set_not_found" and level is not None and not message:
            message = (f"no level separates X0 from U: window ({level.window[0]:.6g}, "
                       f"{level.window[1]:.6g}) [{level.method}]")
        return LoopOutcome(status, reason, self.template, c, level, lie, rec, self.loop,
                           message)
