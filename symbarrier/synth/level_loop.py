"""The counterexample loop for ``lie_region: level_set``: choose ``W`` and its level together.

The soundness argument (:mod:`symbarrier.conditions.barrier`) needs, for ``L = {W <= l}``:
(a) ``W < l`` on ``X0``, (b) ``W > l`` on ``U ∩ domain``, (c) ``W > l`` on the domain faces,
(d) ``grad W · f < 0`` on ``{W = l}`` inside ``domain \\ (X0 ∪ U)``.  Unlike paper query
(4), (d) says nothing about the inside of ``L`` (an equilibrium or a limit cycle may sit
there) nor about its outside (trajectories may diverge there).  So the level is fixed first,
``l = 1`` (``W`` is scaled to it), and the LP is asked for a level set that separates what
must be inside from what must be outside, with ``W`` decreasing where it crosses
``{W = 1}``.

Point sets (all inside the domain box):

* **inner** ``R``: the reach tube of ``X0``: trajectories from random points of ``X0`` (and the
  corners of its bounding box when ``X0`` is a box).  Every point of it must lie in ``L``.  A
  trajectory of ``X0`` that enters ``U`` or leaves the domain ends the run (no barrier
  certificate exists for this domain; reasons ``trajectory_reaches_unsafe`` /
  ``trajectory_leaves_domain``).
* **outer** ``O``: samples of ``U ∩ domain`` and of the domain faces, and every point of a
  trajectory that later enters ``U`` or leaves the domain ("escapes"): ``L ∩ domain`` is
  invariant, so such a point cannot be in ``L``.
* **pool** ``P``: candidate decrease points: the seed traces from ``domain \\ (X0 ∪ U)``
  that do not escape, points sampled on the current level set, counterexamples and their
  (non-escaping) forward trajectories.

The LP (:func:`~symbarrier.synth.lp.solve_level_lp`)::

    minimise  sum_k w_k v_k + lambda sum_i sigma_i |c_i|
    s.t.      W(x) <= 1 - delta on R,    W(x) >= 1 + delta on O                  (hard)
              grad W(x_k) . f(x_k) + epsilon m_k <= v_k,  v_k >= 0   on P         (soft)

with ``m_k = |f(x_k) / r|`` (``r`` the domain half-widths), ``delta = 0.1``,
``epsilon = 0.05``.  The margins are fixed rather than maximised: with the level pinned at 1,
a larger decrease margin is always available to steeper, indefinite ``W``, and maximising it
made the candidates erratic; the small L1 term instead picks the simplest ``W`` (often
sparse: a quadratic ``W`` when one suffices) among those with the least violation.
The weights concentrate the decrease rows on the candidate level set:
``w_k = max(0, 1 - ((W_prev(x_k) - 1) / delta)^2)`` outside ``X0 ∪ U`` (0 inside), with
``W_prev`` the previous candidate, so no point of ``R`` or ``O`` ever carries a decrease row
(the reach tube may circle a limit cycle, the escaping points may diverge); the first LP of
a run, which has no ``W_prev``, weighs every pool point by 1.  Each iteration re-solves up
to :data:`REWEIGHT_ROUNDS` times, re-weighting with the new ``W``, until no row near the new
level set is violated.  When the separation rows are infeasible ``delta`` is halved (down to
:data:`DELTA_MIN`) before the run gives up with ``lp_infeasible``; an LP that ends otherwise
(e.g. at a HiGHS limit) stops the run with ``lp_failed``, HiGHS's model status in the message.

Simulations use the closed loop with ``f(x)`` replaced by ``f(clip(x))`` outside the domain
box (widened by 5 %): identical up to a trajectory's escape, which is all the loop looks at,
and it keeps finite-time blow-ups (e.g. the time-reversed Van der Pol) cheap to integrate.

Before the first simulation, with ``candidates: linearisation`` (the default), the Lyapunov
candidates of :mod:`~symbarrier.synth.candidates` are tried (:meth:`_LevelLoop.try_candidates`):
each is scaled to ``l = 1``, sampled like an LP candidate, and proved by the same band Lie
query and level queries (under a quarter of the verifier budget); the first that proves is
the result (0 iterations), otherwise the loop below runs unchanged.

Each iteration then looks for counterexamples, cheapest first:

1. **sampling** (:mod:`symbarrier.synth.samplers`): random points projected onto ``{W = 1}``
   (:func:`~symbarrier.synth.samplers.level_set_samples`) where ``grad W · f >= -gamma``;
   random points of ``X0`` with ``W >= 1``; random points of ``U ∩ domain`` and of the faces
   with ``W <= 1``;
2. **the verifier**: the band Lie query (``lie_condition(..., level=1, region="level_set")``)
   and, once it is proved, the level queries (``level_conditions``: (a), (b), (c)).

Counterexamples feed back: a Lie counterexample ``x*`` is simulated; if its trajectory escapes,
``x*`` and the trajectory join ``O`` (the level set must move inwards there), otherwise they
join ``P`` (``W`` must turn so that the flow crosses inwards: we do not move them into ``R``,
which would only ever grow ``L`` and can make the separation infeasible; the re-weighting
lets the level set move either way); an ``X0`` counterexample and
its trajectory join ``R``; a ``U``/face counterexample joins ``O``.  Non-violating level-set
samples join ``P`` too, so that the next candidate keeps what this one got right.  The run
stops with ``safe`` when the band Lie query and all level queries are ``proved`` for the
same ``W`` and ``l = 1``; with ``max_iterations`` after that many iterations; with
``verifier_budget`` when a query ends ``unknown``/``timeout``; with ``time_budget`` when the
run's ``synthesis.seconds`` are spent (checked before each iteration; the time left caps
every query, see :class:`~symbarrier.synth.context.RunClock`).

Timings (``rec``): ``lp_s`` all LP solves, ``query_s`` all Lie (band) queries,
``generator_s`` everything up to the proof of the final Lie query (sampling, simulation, the
level queries of earlier iterations included); the final level queries are ``other_s``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np

from ..conditions.barrier import level_conditions, lie_condition, w_function
from ..errors import ModelFileError
from ..verdicts import Reason, Verdict
from ..verifiers.base import QueryResult
from .candidates import face_minima, lyapunov_candidates, scaled_candidate
from .context import LoopContext, LoopOutcome
from .dsos import dsos_block
from .levelset import LevelResult
from .lp import LPResult, LPStatus, solve_level_lp
from .samplers import initial_samples, level_set_samples, outer_samples, seed_states

log = logging.getLogger(__name__)

LEVEL = 1.0            # the level l; W is scaled so that the LP's level set is {W = 1}
DELTA = 0.1            # separation margin: W <= 1 - delta on R, W >= 1 + delta on O
DELTA_MIN = 1e-3
REWEIGHT_ROUNDS = 4    # LP solves per iteration (re-weighting towards the new level set)
BAND_SAMPLES = 4000    # random points projected onto {W = 1} per iteration
KEEP_GOOD = 300        # non-violating level-set samples kept as decrease rows per iteration
SET_SAMPLES = 2000     # samples of X0 / of U ∩ domain and the faces per falsification round


@dataclass
class _Points:
    """The growing point sets of the loop (see module docstring)."""

    inner: np.ndarray
    outer: np.ndarray
    pool: np.ndarray
    delta: float = DELTA

    def add(self, which: str, X: np.ndarray) -> None:
        if len(X):
            setattr(self, which, np.concatenate([getattr(self, which), X]))


def _escape_index(spec, states: np.ndarray) -> np.ndarray:
    """Per trace (``states[trace, state, time]``), the first time index at which it is
    outside the domain, in ``U`` or not finite; ``T`` (the number of times) when never."""
    N, n, T = states.shape
    P = np.transpose(states, (0, 2, 1)).reshape(-1, n)
    finite = np.all(np.isfinite(P), axis=1)
    bad = ~finite
    Pf = np.where(finite[:, None], P, 0.0)
    bad |= ~spec.domain.contains(Pf) | spec.unsafe.contains(Pf)
    bad = bad.reshape(N, T)
    return np.where(bad.any(axis=1), bad.argmax(axis=1), T)


def _trace_points(traces, per_trace: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(points, trace_id, time_index)`` of ``per_trace`` evenly spaced times per trace."""
    S = traces.states
    T = S.shape[2]
    idx = np.unique(np.linspace(0, T - 1, min(per_trace, T)).round().astype(int))
    P = np.transpose(S[:, :, idx], (0, 2, 1)).reshape(-1, S.shape[1])
    tid = np.repeat(np.arange(S.shape[0]), len(idx))
    tix = np.tile(idx, S.shape[0])
    return P, tid, tix


class _LevelLoop:
    """The loop's state for one run: the context, the recorded traces, the DSOS rows."""

    def __init__(self, ctx: LoopContext) -> None:
        self.ctx, self.rec, self.t0 = ctx, ctx.record, ctx.t0
        self.spec, self.o, self.rng = ctx.spec, ctx.opts, ctx.rng
        self.traces = None
        self.extra = None
        if self.o.positivity == "dsos":
            try:
                self.extra = dsos_block(ctx.template, self.spec.domain.lo, self.spec.domain.hi)
            except ValueError as err:
                raise ModelFileError(str(err), file=self.spec.path,
                                     key="synthesis.positivity") from err
        D = self.spec.domain
        self.r = np.maximum(np.abs(D.lo), np.abs(D.hi))
        self.r = np.where(self.r > 0, self.r, 1.0)

    # -- simulation and classification ------------------------------------------------------
    def simulate(self, x0: np.ndarray):
        """Traces of ``x0`` with the vector field clipped to the domain widened by 5 %
        (``simulate(..., clip=...)``: same flow until escape); the recorded copy is NaN
        after each trace's escape."""
        tr = self.ctx.simulate(x0)
        esc = _escape_index(self.spec, tr.states)
        shown = tr.states.copy()
        T = shown.shape[2]
        shown[(np.arange(T)[None, :] > esc[:, None])[:, None, :].repeat(shown.shape[1], 1)] \
            = np.nan
        kept = type(tr)(tr.timepts, shown, tr.labels)
        self.traces = kept if self.traces is None else self.traces.concat(kept)
        return tr, esc

    def split(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Simulate from ``x0``; ``(safe_points, escaping_points, escaped_mask_of_x0)``:
        points of non-escaping traces, and the in-domain points before the escape of the
        others."""
        tr, esc = self.simulate(x0)
        P, tid, tix = _trace_points(tr, self.o.lp_points_per_trace)
        T = tr.states.shape[2]
        escaped = esc < T
        before = tix < esc[tid]
        finite = np.all(np.isfinite(P), axis=1)
        safe = P[~escaped[tid] & finite]
        gone = P[escaped[tid] & before & finite]
        return safe, gone, escaped

    def outside_sets(self, X: np.ndarray) -> np.ndarray:
        return ~self.spec.initial.contains(X) & ~self.spec.unsafe.contains(X)

    # -- LP ---------------------------------------------------------------------------------
    def weights(self, W: np.ndarray | None, pool: np.ndarray, delta: float) -> np.ndarray:
        out = self.outside_sets(pool).astype(float)
        if W is None:
            return out
        u = (W - LEVEL) / delta
        return out * np.clip(1.0 - u * u, 0.0, None)

    def w_values(self, c: np.ndarray, X: np.ndarray) -> np.ndarray:
        if not len(X):
            return np.zeros(0)
        return np.asarray(w_function(self.ctx.template, c)(X.T)).ravel()

    def lp(self, pts: _Points, c_prev: np.ndarray | None) -> LPResult:
        """Solve, re-weighting towards the new level set (see module docstring)."""
        t = self.ctx.template
        margins = np.linalg.norm(self.ctx.loop(pts.pool) / self.r, axis=1) \
            if len(pts.pool) else np.zeros(0)
        W = None if c_prev is None else self.w_values(c_prev, pts.pool)
        best = None
        for _ in range(REWEIGHT_ROUNDS):
            w = self.weights(W, pts.pool, pts.delta)
            res = solve_level_lp(t, pts.inner, pts.outer, pts.pool, w, margins,
                                 level=LEVEL, delta=pts.delta, extra=self.extra)
            self.rec.lp.append(res)
            self.rec.lp_s += res.seconds
            if not res.ok:
                return res
            best = res
            W = self.w_values(res.coefficients, pts.pool)
            w_new = self.weights(W, pts.pool, pts.delta)
            bad = np.nan_to_num(res.slack, nan=0.0) > 0
            lie = t.rows(pts.pool[w_new > 0])[1] @ res.coefficients \
                if np.any(w_new > 0) else np.zeros(0)
            if not np.any(lie >= -self.o.gamma) and not np.any(bad & (w_new > 0)):
                break
        return best

    # -- falsification by sampling -----------------------------------------------------------
    def lie_values(self, c: np.ndarray, X: np.ndarray) -> np.ndarray:
        if not len(X):
            return np.zeros(0)
        return self.ctx.template.rows(X)[1] @ c

    def sample_falsify(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
        """``(lie_cex, good_band_points, x0_cex, outer_cex)`` found by sampling."""
        P = level_set_samples(self.ctx.template, c, LEVEL, self.spec.domain, self.rng,
                              BAND_SAMPLES)
        P = P[self.outside_sets(P)]
        g = self.lie_values(c, P)
        bad = ~(g < -self.o.gamma)
        order = np.argsort(-np.nan_to_num(g[bad], nan=np.inf))
        lie_cex = _spread(P[bad][order], self.o.counterexamples_per_iteration * 2, self.r)
        good = P[~bad]
        if len(good) > KEEP_GOOD:
            good = good[self.rng.choice(len(good), KEEP_GOOD, replace=False)]
        X0 = initial_samples(self.spec, SET_SAMPLES, self.rng)
        x0_cex = X0[~(self.w_values(c, X0) < LEVEL)]
        outer = outer_samples(self.spec, SET_SAMPLES, self.rng)
        out_cex = outer[~(self.w_values(c, outer) > LEVEL)]
        return lie_cex, good, x0_cex[:50], out_cex[:200]

    # -- feedback ---------------------------------------------------------------------------
    def feed_lie(self, pts: _Points, X: np.ndarray) -> None:
        safe, gone, escaped = self.split(X)
        pts.add("outer", np.concatenate([X[escaped], gone]))
        pts.add("pool", np.concatenate([X[~escaped], safe]))

    def feed_initial(self, pts: _Points, X: np.ndarray) -> tuple[Reason, str] | None:
        """Add the reach tube of ``X`` (points of ``X0``) to ``inner``; ``(reason, message)``
        when one of its trajectories escapes (see :meth:`reach_failure`)."""
        safe, gone, escaped = self.split(X)
        if escaped.any():
            return self.reach_failure(X[escaped][0])
        pts.add("inner", safe)
        return None

    def reach_failure(self, x0: np.ndarray) -> tuple[Reason, str]:
        """Why the trajectory from ``x0`` (in ``X0``) rules out a certificate on this domain:
        ``trajectory_reaches_unsafe`` or ``trajectory_leaves_domain``, and the message."""
        tr = self.ctx.simulate(x0[None, :])
        k = int(_escape_index(self.spec, tr.states)[0])
        xk = tr.states[0, :, min(k, tr.states.shape[2] - 1)]
        unsafe = bool(np.all(np.isfinite(xk)) and self.spec.unsafe.contains(xk[None, :])[0])
        what = "enters the unsafe set" if unsafe else "leaves the domain"
        reason = Reason.TRAJECTORY_REACHES_UNSAFE if unsafe else Reason.TRAJECTORY_LEAVES_DOMAIN
        t_hit = float(tr.timepts[min(k, len(tr.timepts) - 1)])
        if unsafe:          # a suggested witness; the synthesizer re-checks it and words it
            self.rec.falsifier = (np.array(x0, float), t_hit)
            return reason, (f"the simulated trajectory from the initial state "
                            f"{np.round(x0, 6).tolist()} has a sample in the unsafe set at "
                            f"t = {t_hit:.3g}")
        return reason, (f"the trajectory from the initial state {np.round(x0, 6).tolist()} "
                        f"{what} at t = {t_hit:.3g}: no barrier certificate exists on this "
                        "domain")

    # -- the run ----------------------------------------------------------------------------
    def start(self) -> tuple[_Points, tuple[Reason, str] | None]:
        """The first point sets: the reach tube of ``X0`` (``inner``), samples of ``U`` and
        the faces (``outer``), the seed traces (``pool``/``outer``); or why the run ends."""
        o, spec = self.o, self.spec
        x0 = initial_samples(spec, max(o.seed_traces // 2, 20), self.rng)
        safe, gone, escaped = self.split(x0)
        if escaped.any():
            return None, self.reach_failure(x0[escaped][0])
        try:
            seeds = seed_states(spec, o.seed_traces, self.rng)
        except ValueError:
            seeds = np.zeros((0, spec.n_states))
        pts = _Points(inner=np.concatenate([x0, safe]),
                      outer=outer_samples(spec, SET_SAMPLES, self.rng),
                      pool=np.zeros((0, spec.n_states)))
        if len(seeds):
            self.feed_lie(pts, seeds)
        return pts, None

    def try_candidates(self) -> LoopOutcome | None:
        """The linearisation candidates (:mod:`~symbarrier.synth.candidates`), each scaled to
        level 1, sampled, then proved by the band Lie query and the level queries under a
        quarter of the verifier budget; the ``safe`` outcome of the first that proves.  Not with
        ``positivity: dsos``, whose ``W`` must come from the LP with its DSOS rows."""
        ctx, o = self.ctx, self.o
        if o.candidates != "linearisation" or self.extra is not None:
            return None        # positivity: dsos asks for an LP-made W with a DD Gram matrix
        b = o.verifier_budget
        budget = replace(b, max_boxes=max(1, b.max_boxes // 4), seconds=b.seconds / 4)
        X0 = initial_samples(self.spec, SET_SAMPLES, self.rng)
        outer = outer_samples(self.spec, SET_SAMPLES, self.rng)
        for cand in lyapunov_candidates(ctx.loop, ctx.template, X0, outer):
            D = self.spec.domain
            w_out = np.concatenate([self.w_values(cand.coefficients, outer),
                                    face_minima(cand.P, cand.x_star, D.lo, D.hi)])
            c = scaled_candidate(cand.coefficients, self.w_values(cand.coefficients, X0), w_out)
            if c is None or ctx.out_of_time():
                log.info("candidate %s: no level separates the X0 and U/face samples",
                         cand.label)
                continue
            lie_cex, _, x0_cex, out_cex = self.sample_falsify(c)
            log.info("candidate %s: sampled counterexamples lie %d, X0 %d, U/faces %d",
                     cand.label, len(lie_cex), len(x0_cex), len(out_cex))
            if len(lie_cex) or len(x0_cex) or len(out_cex):
                continue
            lie = ctx.lie_check(lie_condition(ctx.loop, ctx.template, c, o.gamma, LEVEL,
                                              "level_set"), budget)
            log.info("candidate %s: lie %s (%d boxes)", cand.label, lie.verdict.value,
                     lie.boxes)
            if not lie.proved:
                continue
            self.rec.generator_s = time.perf_counter() - self.t0
            t_l = time.perf_counter()
            results = tuple(ctx.verifier.check(q, budget)
                            for q in level_conditions(ctx.loop, ctx.template, c, LEVEL))
            if all(r.proved for r in results):
                level = LevelResult(LEVEL, self.window(c), results, 0,
                                    time.perf_counter() - t_l,
                                    f"linearisation candidate ({cand.label}, l = 1)")
                return ctx.finish(self.traces, None, c, lie, level=level)
            self.rec.generator_s = 0.0
        return None

    def run(self) -> LoopOutcome:
        ctx, o, rec = self.ctx, self.o, self.rec
        main_rng, self.rng = self.rng, self.rng.spawn(1)[0]   # keep the LP path's stream
        try:
            done = self.try_candidates()
        finally:
            self.rng = main_rng
        if done is not None:
            return done
        pts, failure = self.start()
        if failure:
            return ctx.finish(self.traces, failure[0], None, None, failure[1])
        c, lie, level_results = None, None, ()
        for it in range(1, o.max_iterations + 1):
            if ctx.out_of_time():
                return ctx.time_up(self.traces, c, lie)
            rec.iterations = it
            lp = self.lp(pts, c)
            while lp.status is LPStatus.INFEASIBLE and pts.delta > DELTA_MIN:
                pts.delta /= 2
                log.info("iteration %d: separation infeasible, delta -> %.3g", it, pts.delta)
                lp = self.lp(pts, c)
            if not lp.ok:
                reason = (Reason.LP_INFEASIBLE if lp.status is LPStatus.INFEASIBLE
                          else Reason.LP_FAILED)
                return ctx.finish(self.traces, reason, c, lie, lp.message)
            c = lp.coefficients
            lie_cex, good, x0_cex, out_cex = self.sample_falsify(c)
            log.info("iteration %d: LP margin %.3g penalty %.3g (%d inner, %d outer, %d pool),"
                     " sampled counterexamples: lie %d, X0 %d, U/faces %d", it, lp.margin,
                     lp.penalty, len(pts.inner), len(pts.outer), len(pts.pool), len(lie_cex),
                     len(x0_cex), len(out_cex))
            pts.add("pool", good)
            if len(x0_cex):
                failure = self.feed_initial(pts, x0_cex)
                if failure:
                    return ctx.finish(self.traces, failure[0], c, lie, failure[1])
            pts.add("outer", out_cex)
            if len(lie_cex):
                self.feed_lie(pts, lie_cex)
            if len(lie_cex) or len(x0_cex) or len(out_cex):
                continue
            lie = ctx.lie_check(lie_condition(ctx.loop, ctx.template, c, o.gamma, LEVEL,
                                              "level_set"))
            log.info("iteration %d: lie (level set) %s (%d boxes, %.3f s)", it,
                     lie.verdict.value, lie.boxes, lie.seconds)
            if not lie.proved:
                new = counterexample_points(lie)
                if new is None and ctx.out_of_time(lie):
                    return ctx.time_up(self.traces, c, lie)
                if new is None:
                    return ctx.finish(self.traces, Reason.VERIFIER_BUDGET, c, lie, lie.message)
                self.feed_lie(pts, new)
                continue
            rec.generator_s = time.perf_counter() - self.t0
            t_l = time.perf_counter()
            level_results = tuple(ctx.verifier.check(qq, o.verifier_budget)
                                  for qq in level_conditions(ctx.loop, ctx.template, c, LEVEL))
            if all(r.proved for r in level_results):
                level = LevelResult(LEVEL, self.window(c), level_results, it,
                                    time.perf_counter() - t_l, "level_set loop (l = 1)")
                return ctx.finish(self.traces, None, c, lie, level=level)
            rec.generator_s = 0.0
            end = self.feed_levels(pts, level_results, c, lie)
            if end is not None:
                return end
        level = None
        if level_results:
            level = LevelResult(None, self.window(c), level_results, o.max_iterations, 0.0,
                                "level_set loop (l = 1)")
        return ctx.finish(self.traces, Reason.MAX_ITERATIONS, c, lie,
                          f"no level set certified after {o.max_iterations} iterations", level)

    def feed_levels(self, pts: _Points, results: tuple[QueryResult, ...], c: np.ndarray,
                    lie: QueryResult) -> LoopOutcome | None:
        """Feed the counterexamples of the failed level queries back; the run's outcome
        when one of them ends it (no counterexample, or a trajectory of ``X0`` escapes)."""
        ctx = self.ctx
        for r in results:
            if r.proved:
                continue
            new = counterexample_points(r)
            if new is None and ctx.out_of_time(r):
                return ctx.time_up(self.traces, c, lie)
            if new is None:
                return ctx.finish(self.traces, Reason.VERIFIER_BUDGET, c, lie,
                                  f"{r.query}: {r.message}")
            if r.query == "initial":
                failure = self.feed_initial(pts, new)
                if failure:
                    return ctx.finish(self.traces, failure[0], c, lie, failure[1])
            else:
                pts.add("outer", new)
        return None

    def window(self, c: np.ndarray) -> tuple[float, float]:
        """Sampled ``(max W on X0, min W on U ∩ domain and the faces)``: ``l = 1`` is inside."""
        X0 = initial_samples(self.spec, SET_SAMPLES, self.rng)
        outer = outer_samples(self.spec, SET_SAMPLES, self.rng)
        return float(np.max(self.w_values(c, X0))), float(np.min(self.w_values(c, outer)))


def counterexample_points(r: QueryResult) -> np.ndarray | None:
    """The points a failed query feeds back: its counterexamples, or the centre of its
    ``delta-sat`` box; ``None`` when it has none (``unknown``, ``timeout``)."""
    if r.verdict is Verdict.COUNTEREXAMPLE:
        return r.counterexamples
    if r.verdict is Verdict.DELTA_SAT:
        return (0.5 * (r.box[0] + r.box[1]))[None, :]
    return None


def _spread(X: np.ndarray, count: int, scale: np.ndarray) -> np.ndarray:
    """Up to ``count`` rows of ``X`` (in order of priority) at least a little apart."""
    if len(X) <= count:
        return X
    keep = [0]
    min_d = 0.02 * np.linalg.norm(np.ones_like(scale))
    for i in range(1, len(X)):
        d = np.min(np.linalg.norm((X[keep] - X[i]) / scale, axis=1))
        if d > min_d:
            keep.append(i)
            if len(keep) >= count:
                break
    return X[keep]


def run(ctx: LoopContext) -> LoopOutcome:
    """Run the level-set loop (see the module docstring for the algorithm)."""
    return _LevelLoop(ctx).run()
