"""What the two synthesis loops share: the run's typed context, its record and its outcome.

:class:`LoopContext` is built once per run by :class:`~symbarrier.synth.cegis.Synthesizer`
and passed to ``domain_loop.run`` or ``level_loop.run``; the loops read it and never reach
back into the synthesizer.  Its ``verifier`` is the run's :class:`RunClock`; its ``record`` is
the only mutable part (timings, LP results, Lie results while the loop runs).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..certificate import Witness
from ..model.spec import ModelSpec, SynthesisOptions, VerifierBudget
from ..simulation import Traces, simulate
from ..system.closed_loop import ClosedLoop
from ..template.basis import Template
from ..verdicts import Reason, Verdict
from ..verifiers.base import Query, QueryResult, Verifier
from .levelset import LevelResult
from .lp import LPResult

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
    #: a suggested falsification ``(x0, t)``: the cheap simulation from ``x0`` in ``X0`` was
    #: in ``U`` at ``t`` (0: ``x0`` is in ``X0 ∩ U``); confirmed or not by the synthesizer
    falsifier: tuple[np.ndarray, float] | None = None


@dataclass(frozen=True, eq=False)
class LoopOutcome:
    status: str                      # "safe", "unknown" or "unsafe" (a confirmed witness)
    reason: Reason | None
    template: Template
    coefficients: np.ndarray | None
    level: LevelResult | None
    lie: QueryResult | None
    record: LoopRecord
    loop: ClosedLoop
    message: str = ""
    witness: Witness | None = None   # with status "unsafe": the re-checked trajectory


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


@dataclass(frozen=True, eq=False)
class LoopContext:
    """One run of one model: everything a loop reads (``t0`` is the run's
    ``time.perf_counter()`` start; ``method`` the CasADi integrator of the simulations)."""

    spec: ModelSpec
    opts: SynthesisOptions
    loop: ClosedLoop
    template: Template
    verifier: RunClock
    rng: np.random.Generator
    method: str
    record: LoopRecord
    t0: float

    @property
    def clip(self) -> tuple[np.ndarray, np.ndarray]:
        """The domain box widened by 5 % on each side (where simulations clip ``f``)."""
        D = self.spec.domain
        w = 0.05 * (D.hi - D.lo)
        return D.lo - w, D.hi + w

    def simulate(self, x0: np.ndarray) -> Traces:
        """Traces with the vector field clipped to :attr:`clip` (the same flow while inside
        it, which is all the LP reads; escaping trajectories stay cheap)."""
        o = self.opts
        return simulate(self.loop, x0, o.horizon, o.time_step, self.method, clip=self.clip)

    def lie_check(self, query: Query, budget: VerifierBudget | None = None) -> QueryResult:
        """One Lie query (recorded in ``record.lie``, its time in ``record.query_s``), under
        ``budget`` (default ``verifier_budget``)."""
        o = self.opts
        t_q = time.perf_counter()
        lie = self.verifier.check(query, budget or o.verifier_budget,
                                  want=o.counterexamples_per_iteration)
        self.record.query_s += time.perf_counter() - t_q
        self.record.lie.append(lie)
        return lie

    def out_of_time(self, result: QueryResult | None = None) -> bool:
        """The run's budget is spent (or ``result`` timed out under the run's cap)."""
        if result is not None:
            return result.verdict is Verdict.TIMEOUT and self.verifier.capped
        return self.verifier.left() <= 0

    def time_up(self, traces: Traces | None, c: np.ndarray | None, lie: QueryResult | None,
                level: LevelResult | None = None) -> LoopOutcome:
        """The outcome of a run whose ``synthesis.seconds`` are spent."""
        return self.finish(traces, Reason.TIME_BUDGET, c, lie,
                           f"the run's time budget synthesis.seconds = {self.opts.seconds:g} s"
                           f" was spent after {self.record.iterations} iteration(s); raise "
                           "it, e.g. --set seconds=1200", level)

    def finish(self, traces: Traces | None, reason: Reason | None, c: np.ndarray | None,
               lie: QueryResult | None, message: str = "",
               level: LevelResult | None = None) -> LoopOutcome:
        """The run's outcome: ``safe`` when ``reason`` is ``None``, else ``unknown``."""
        rec = self.record
        rec.traces = traces
        rec.total_s = time.perf_counter() - self.t0
        if not rec.generator_s:
            rec.generator_s = rec.total_s
        if message:
            log.info("not certified (%s): %s", reason and reason.value, message)
        status = "safe" if reason is None else "unknown"
        if reason is Reason.LEVEL_SET_NOT_FOUND and level is not None and not message:
            message = (f"no level separates X0 from U: window ({level.window[0]:.6g}, "
                       f"{level.window[1]:.6g}) [{level.method}]")
        return LoopOutcome(status, reason, self.template, c, level, lie, self.record,
                           self.loop, message)
