"""One synthesis run: check the model's sets, then run the loop its ``lie_region`` names.

:class:`Synthesizer` builds the run's :class:`~symbarrier.synth.context.LoopContext` (closed
loop, template, seeded ``rng``, the verifier under the run's clock), does the precheck of
``X0`` against the domain and ``U``, and dispatches to :func:`symbarrier.synth.domain_loop.run`
(``lie_region: domain``, the paper's Fig. 1) or :func:`symbarrier.synth.level_loop.run`
(``lie_region: level_set``).

Timings follow the paper's Table 1: ``lp_s`` (all LP solves), ``query_s`` (all Lie queries),
``generator_s`` (the loop up to its last Lie proof: steps 1-3 of
:mod:`~symbarrier.synth.domain_loop`), ``other_s`` (everything else: level set,
bookkeeping), ``total_s``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from ..errors import ModelFileError
from ..model.spec import ModelSpec, SynthesisOptions
from ..system.closed_loop import build_closed_loop
from ..system.relations import VIOLATED, inside_domain, meets_unsafe
from ..template.basis import AUTO_STAGES, build_template
from ..verdicts import Reason, Status
from ..verifiers.base import Verifier
from . import domain_loop, level_loop
from .context import LoopContext, LoopOutcome, LoopRecord, RunClock

log = logging.getLogger(__name__)

#: reasons that no template can change (a trace from X0 that enters U or leaves the domain,
#: or the run's clock): ``template: auto`` stops escalating on them
FINAL_REASONS = frozenset({Reason.TRAJECTORY_REACHES_UNSAFE, Reason.TRAJECTORY_LEAVES_DOMAIN,
                           Reason.TIME_BUDGET})


def near_unsafe_message(x0: list, t: float, time_step: float, why: str) -> str:
    """The message of a run whose simulation met ``U`` at ``t > 0`` but whose witness was
    not confirmed: it does not claim the trajectory enters ``U``.  The run still stops
    (``unknown``, nothing claimed): a trace from X0 that ends in or within the tolerance of
    U leaves no room the synthesis can use for a barrier, which would have to separate the
    trajectory from U by less than that tolerance."""
    return (f"the simulated trajectory from the initial state {x0} (the synthesis "
            f"simulation, sampled every {time_step:g} s) came within the sampling/integration "
            f"tolerance of the unsafe set at t = {t:.3g}; that it enters U was not confirmed "
            f"({why}), so it is not reported as unsafe. A barrier would have to separate this "
            "trajectory from U by less than that tolerance, so the search stops here on this "
            "domain: nothing is claimed")


class Synthesizer:
    """Runs the loop for one model with one verifier and seed.

    ``run`` keeps to ``synthesis.seconds`` of wall-clock time: the time left caps every
    verifier query (:class:`~symbarrier.synth.context.RunClock`), and the loops stop with
    reason ``time_budget`` between steps once it is spent (a simulation or LP solve that has
    started finishes).
    """

    def __init__(self, spec: ModelSpec, verifier: Verifier, seed: int = 0,
                 options: SynthesisOptions | None = None, method: str = "cvodes") -> None:
        self.spec, self.engine, self.seed = spec, verifier, seed
        self.opts = options or spec.synthesis
        self.rng = np.random.default_rng(seed)
        self.loop = build_closed_loop(spec)
        self.method = method
        self.stages = ([replace(self.opts, **kw) for kw in AUTO_STAGES]
                       if self.opts.template == "auto" else [self.opts])
        self.template = build_template(spec, self.loop, self.stages[0])
        self.falsifier: tuple[np.ndarray, float] | None = None    # set by precheck()

    def precheck(self, samples: int = 20000) -> tuple[Reason, str] | None:
        """``(reason, message)`` when this model cannot be certified because of its sets.

        ``X0 ⊂ domain`` and ``X0 ∩ U = ∅`` are proved by branch-and-prune
        (:mod:`symbarrier.system.relations`), not sampled.  A point of ``X0`` outside the
        domain (or an unbounded ``X0``) is a modelling error: :class:`ModelFileError`
        (exit 2), because the domain is where the proof lives.  A point of ``X0 ∩ U`` means
        the system is unsafe at ``t = 0`` (reason ``initial_set_meets_unsafe``, the point in
        the message); an undecided search ends not certified (``initial_set_undecided``),
        never safe.  The sampled look comes first (same random stream as before).
        """
        spec, D = self.spec, self.spec.domain
        inside = inside_domain(spec.initial, D)
        if inside.status == VIOLATED:
            raise ModelFileError(f"{inside.message}; the initial set must lie inside the "
                                 "domain box: shrink sets.initial or widen sets.domain",
                                 file=spec.path, key="sets.initial")
        if not inside.proved:
            return (Reason.INITIAL_SET_UNDECIDED, "could not prove that the initial set lies "
                    f"inside the domain ({inside.message})")
        try:
            X = spec.initial.sample(self.rng, samples, D)
        except ValueError:
            X = np.zeros((0, D.lo.size))
        bad = X[spec.unsafe.contains(X)]
        if len(bad):
            self.falsifier = (bad[0].copy(), 0.0)
            return (Reason.INITIAL_SET_MEETS_UNSAFE,
                    f"the initial state {bad[0].tolist()} is in the unsafe set")
        meet = meets_unsafe(spec.initial, spec.unsafe, D)
        if meet.status == VIOLATED:
            if meet.point is not None:
                self.falsifier = (np.array(meet.point, float), 0.0)
            return Reason.INITIAL_SET_MEETS_UNSAFE, meet.message
        if not meet.proved:
            return (Reason.INITIAL_SET_UNDECIDED, "could not prove that the initial set and "
                    f"the unsafe set are disjoint ({meet.message})")
        return None

    def run(self) -> LoopOutcome:
        """Precheck, then the loop of ``lie_region``; the run's clock starts here.

        With ``template: auto`` the loop runs once per stage (:data:`AUTO_STAGES`: quadratic,
        polynomial degree 2 with constant and linear terms, quartic) under the one clock of
        ``synthesis.seconds``, stopping at the first ``safe`` outcome; the outcome's template
        (recorded in the certificate's ``template`` field) is the stage that won, and its
        record holds that stage's iterations, LPs and queries (``total_s`` counts from the
        start of the first stage).  A stage that ends for a reason no template changes
        (:data:`FINAL_REASONS`: a trace from ``X0`` reaches ``U`` or leaves the domain, the
        run's time is spent) ends the escalation.  When none proves, the outcome of the last
        stage run is returned.
        """
        t0 = time.perf_counter()
        clock = RunClock(self.engine, t0 + self.opts.seconds)
        problem = self.precheck()
        out = None
        for k, opts in enumerate(self.stages):
            template = (self.template if k == 0 else
                        build_template(self.spec, self.loop, opts))
            ctx = LoopContext(spec=self.spec, opts=opts, loop=self.loop, template=template,
                              verifier=clock, rng=self.rng, method=self.method,
                              record=LoopRecord(), t0=t0)
            if problem is not None:
                ctx.record.falsifier = self.falsifier
                return self.falsify(ctx.finish(None, problem[0], None, None, problem[1]))
            run = level_loop.run if opts.lie_region == "level_set" else domain_loop.run
            out = self.falsify(run(ctx))
            if out.status in (Status.SAFE, Status.UNSAFE) or out.reason in FINAL_REASONS:
                break
            if len(self.stages) > 1:
                log.info("template %s: not certified (%s); next template", template.name,
                         out.reason and out.reason.value)
        return out

    def falsify(self, out: LoopOutcome) -> LoopOutcome:
        """An outcome whose loop suggested a witness (``record.falsifier``, reasons
        ``trajectory_reaches_unsafe`` / ``initial_set_meets_unsafe``) becomes ``unsafe``
        when :func:`symbarrier.witness.confirm` numerically confirms it (two integrators
        agree, the margin rule); otherwise it stays ``unknown`` and the message says why."""
        found = out.record.falsifier
        if found is None or out.reason not in (Reason.TRAJECTORY_REACHES_UNSAFE,
                                               Reason.INITIAL_SET_MEETS_UNSAFE):
            return out
        from ..witness import confirm
        check = confirm(self.spec, self.loop, found[0], found[1], self.opts.time_step)
        x0, t = np.round(np.asarray(found[0], float), 6).tolist(), float(found[1])
        if not check.confirmed:
            log.info("witness not confirmed: %s", check.message)
            if t == 0:
                return replace(out, message=f"{out.message}; not reported as unsafe: the "
                               f"re-check of this witness did not confirm it ({check.message})")
            return replace(out, message=near_unsafe_message(x0, t, self.opts.time_step,
                                                            check.message))
        log.info("witness confirmed: %s", check.message)
        what = (out.message.split(': no barrier')[0] if t == 0 else
                f"the trajectory from the initial state {x0} enters the unsafe set at "
                f"t = {check.witness.time:.3g}")
        return replace(out, status=Status.UNSAFE.value, witness=check.witness,
                       message=f"FALSIFIED: {what}; {check.message}; a numerical argument, "
                       "not a proof")
