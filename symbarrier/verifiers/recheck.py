"""``symbarrier recheck``: re-prove a certificate with rigorous arbitrary-precision intervals.

Independent of the float verifier's rounding: a fresh branch-and-prune in which every bound
is an ``arb`` ball (python-flint, 128-bit working precision) computed by
:meth:`Program.rigorous` (network controllers: by ``arb_mat`` layer products, see
:mod:`symbarrier.system.enclosures_arb`), every region test is exact (box comparisons of
doubles) or done in ``arb`` (balls, inequality sets, the band), and a box counts as
proved only when the arb comparison ``goal < 0`` is certain, in the naive or the
mean-value form (the latter only where no discontinuity of the goal may lie in the box, see
:mod:`symbarrier.graph.continuity`), or in the second-order form with the region's
multipliers (:mod:`symbarrier.verifiers.second_order`, only where the goal is C^2, on
queries of 3 or more states).  It is slower than
the float verifier, and that is fine.

Three outcomes, per condition and for the whole re-check (``symbarrier recheck`` exit
codes 0, 1 and 5, :mod:`symbarrier.exitcodes`): ``proved``; ``counterexample``, a real point
of the region that violates the condition (the centre of a box that is not proved,
evaluated in floats, and in arb when that is conclusive: ``rigorous``), or for an unsafe
certificate its witness confirmed by a new integration; ``undecided``, a budget ran out
(``--max-boxes`` per condition, ``--seconds`` for the whole re-check), which says nothing
against the certificate.  The default box budget is derived from the proof being
re-checked (:func:`default_boxes`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from flint import arb

from ..certificate import Certificate
from ..conditions.from_certificate import certificate_queries, require_same_model
from ..conditions.query import Query
from ..errors import CertificateError
from ..graph.arb_eval import ArbEval
from ..graph.program import compile_function
from ..interval import rigorous as rg
from ..model.spec import ModelSpec
from ..system.enclosures_arb import NetworkArb
from ..system.relations import inside_domain
from . import recheck_triage as triage
from .progress import ProgressHook, Ticker
from .second_order import SecondOrder

#: the three outcomes of a re-check, and of each of its conditions
PROVED, COUNTEREXAMPLE, UNDECIDED = "proved", "counterexample", "undecided"
#: default box budget of one condition: ``BOX_FACTOR`` times the boxes verify used for it,
#: at least ``BOX_FLOOR`` (see :func:`default_boxes`); ``BOX_FALLBACK`` when not recorded
BOX_FACTOR = 20
BOX_FLOOR = 200_000
BOX_FALLBACK = 2_000_000
#: the derived defaults never exceed these (a certificate's recorded costs are reports, not
#: trusted): ``BOX_FACTOR`` times verify's own default budget, and one day
BOX_CAP = BOX_FACTOR * BOX_FALLBACK
SECONDS_CAP = 86_400.0


@dataclass(frozen=True)
class RecheckResult:
    """One condition re-checked: ``outcome`` is ``proved``, ``counterexample`` (``point``
    is in the region and violates the goal: ``value = goal(point) >= 0`` in floating point;
    ``rigorous`` says whether arb confirms ``goal(point) >= 0`` too) or ``undecided``
    (``message`` says which budget ran out)."""

    query: str
    outcome: str
    boxes: int
    seconds: float
    message: str = ""
    point: tuple[float, ...] | None = None
    value: float | None = None
    rigorous: bool = False
    max_boxes: int | None = None

    @property
    def ok(self) -> bool:
        return self.outcome == PROVED

    def to_dict(self) -> dict:
        return {"query": self.query, "outcome": self.outcome, "boxes": self.boxes,
                "max_boxes": self.max_boxes, "seconds": round(self.seconds, 6),
                "message": self.message, "point": None if self.point is None else
                list(self.point), "rigorous": self.rigorous,
                # a NaN goal is a violation too; JSON has no NaN: written as a string
                "value": self.value if self.value is None or math.isfinite(self.value)
                else str(self.value)}


@dataclass(frozen=True)
class RecheckReport:
    """The whole re-check: ``outcome`` is ``proved`` (every condition), ``counterexample``
    (some condition has one; for an unsafe certificate: its witness is confirmed) or
    ``undecided`` (a budget ran out, or a fact could not be established)."""

    outcome: str
    results: tuple[RecheckResult, ...]
    message: str = ""
    status: str = "safe"             # the status of the certificate re-checked

    @property
    def ok(self) -> bool:
        return self.outcome == PROVED

    def headline(self) -> str:
        if self.status == "unsafe":
            return ("the witness is numerically confirmed (two integrators agree): a "
                    "trajectory from X0 reaches U; a numerical argument, not a proof"
                    if self.outcome == COUNTEREXAMPLE else
                    "the witness is NOT confirmed (undecided)")
        if self.outcome == COUNTEREXAMPLE:
            sure = all(r.rigorous for r in self.results if r.outcome == COUNTEREXAMPLE)
            return ("a counterexample, confirmed in arb: the certificate is wrong" if sure else
                    "a counterexample in floating point (arb could not confirm the sign at "
                    "the point): the certificate does not hold as computed")
        return {PROVED: "all conditions re-proved",
                UNDECIDED: "undecided within the budget (not a counterexample)"}[self.outcome]

    def text(self) -> str:
        lines = [f"recheck: {self.headline()}" + (f" ({self.message})" if self.message else "")]
        for r in self.results:
            if r.message == NOT_STARTED:
                lines.append(f"  {r.query:8s} not started (0 boxes): no time left")
                continue
            note = f" {r.message}" if r.message else ""
            word = {PROVED: "proved", COUNTEREXAMPLE: "COUNTEREXAMPLE",
                    UNDECIDED: "undecided"}[r.outcome]
            budget = f" of {r.max_boxes}" if r.max_boxes is not None else ""
            lines.append(f"  {r.query:8s} {word} ({r.boxes}{budget} boxes, {r.seconds:.2f} s)"
                         f"{note}")
            if r.point is not None and r.value is not None:
                how = "in arb and in floats" if r.rigorous else "in floats"
                lines.append(f"           at x = {list(r.point)}: goal = {r.value!r} >= 0 "
                             f"({how})")
        if self.status != "unsafe" and self.outcome == UNDECIDED and any(
                r.outcome == UNDECIDED for r in self.results):
            lines.append("  undecided is not a counterexample: raise --max-boxes (boxes per "
                         "condition) or --seconds (the whole re-check) and run it again")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"outcome": self.outcome, "status": self.status, "message": self.message,
                "conditions": [r.to_dict() for r in self.results]}


def _box_arb(lo, hi):
    return [rg.to_arb(a, b) for a, b in zip(lo, hi)]


class _Rigorous:
    """Rigorous bounds of one query: the full scalar graph, or, for a network controller,
    the plant graph with the network enclosed by ``arb_mat`` products (much faster); every
    program is evaluated by :class:`~symbarrier.graph.arb_eval.ArbEval` (arb balls in and
    out, fast rules, only the rows needed)."""

    def __init__(self, query: Query) -> None:
        self.q = query
        self.net = None
        if query.factor is not None:
            self.net = NetworkArb(query.factor)
            self.gg = compile_function(query.goal_and_gradient_factored())
            self.g = compile_function(query.goal_xu())
        else:
            self.gg = compile_function(query.goal_and_gradient())
            self.g = compile_function(query.goal())
        band = query.band()
        self.band = compile_function(band) if band is not None else None
        self.gg_eval = ArbEval.of(self.gg, checks="jumps")
        self.g_eval = ArbEval.of(self.g)
        self.band_eval = ArbEval.of(self.band) if self.band is not None else None
        self._second: list = []

    def second(self) -> SecondOrder | None:
        """The second-order test in arb (:meth:`SecondOrder.proves_arb`), built on first use."""
        if not self._second:
            self._second.append(SecondOrder.of(self.q))
        return self._second[0]

    def outside_region(self, lo, hi) -> bool:
        for s in self.q.include:
            if s.classify_rigorous(lo, hi)[1]:
                return True
        for s in self.q.exclude:
            if s.classify_rigorous(lo, hi)[0]:
                return True
        if self.band_eval is not None:
            b = self.band_eval([_box_arb(lo, hi)])[0][0][0]
            return bool(b > 0) or bool(b < 0)
        return False

    def _goal_and_gradient(self, box):
        """``(goal, grad, jump)``: balls over the box (arbs), and whether a discontinuity of
        the goal may lie in it (then the mean-value form is invalid)."""
        if self.net is None:
            (g, J), jump = self.gg_eval([box])
            return g[0], J, jump
        u, Ju, y_jump = self.net.enclose_balls(box)
        m, n = len(u), len(box)
        ju = [Ju[k][i] for i in range(n) for k in range(m)]   # column-major
        (g, J), jump = self.gg_eval([box, u, ju])
        return g[0], J, jump or y_jump

    def _goal(self, box):
        """The goal over the arb balls ``box``."""
        if self.net is None:
            return self.g_eval([box])[0][0][0]
        u, _, _ = self.net.enclose_balls(box, jacobian=False)
        return self.g_eval([box, u])[0][0][0]

    def naive(self, lo, hi) -> bool:
        """The naive form: ``goal < 0`` certain over the box."""
        return bool(self._goal(_box_arb(lo, hi)) < 0)

    def mean_value(self, lo, hi, box=None, got=None) -> bool:
        """``goal(c) + sum_i [d goal/dx_i](B) (x_i - c_i) < 0`` certain over the box (only
        where no discontinuity of the goal may lie in it)."""
        box = _box_arb(lo, hi) if box is None else box
        _, J, jump = self._goal_and_gradient(box) if got is None else got
        if jump:
            return False
        c = 0.5 * (lo + hi)
        acc = self._goal([arb(float(v)) for v in c])
        for j, x, ci in zip(J, box, c):
            acc = acc + j * (x - arb(float(ci)))
        return bool(acc < 0)

    def check(self, test: str, lo, hi, hint) -> bool:
        """The one arb test the float triage predicted (:mod:`.recheck_triage`)."""
        if test == triage.NAIVE:
            return self.naive(lo, hi)
        if test == triage.MEAN_VALUE:
            return self.mean_value(lo, hi)
        points = ("c",) if test == triage.SECOND_C else ("x1",)
        so = self.second()
        return so is not None and so.proves_arb(lo, hi, hint, points)

    def proves(self, lo, hi, hint=None) -> bool:
        """Every arb form in turn: naive, mean-value, second-order at both points."""
        box = _box_arb(lo, hi)
        got = self._goal_and_gradient(box)
        if got[0] < 0 or self.mean_value(lo, hi, box, got):
            return True
        # the second-order test (with the region's multipliers) checks its own smoothness
        test = self.second()
        return test is not None and test.proves_arb(lo, hi, hint)


#: boxes taken from the stack at once for the float triage (:mod:`.recheck_triage`)
BATCH = 256
#: the message of a condition the time limit left no time for (0 boxes, never started)
NOT_STARTED = "not started"


def _undecided(name, boxes, t0, max_boxes, why) -> RecheckResult:
    return RecheckResult(name, UNDECIDED, boxes, time.perf_counter() - t0, why,
                         max_boxes=max_boxes)


class _Stack:
    """The boxes left to re-check, last in first out."""

    def __init__(self, boxes) -> None:
        self.boxes = [(np.array(lo, float), np.array(hi, float)) for lo, hi in boxes]

    def __len__(self) -> int:
        return len(self.boxes)

    def pop_batch(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        batch = [self.boxes.pop() for _ in range(min(k, len(self.boxes)))]
        return np.array([b[0] for b in batch]), np.array([b[1] for b in batch])

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if not self.boxes:
            return np.zeros((0, n)), np.zeros((0, n))
        return np.array([b[0] for b in self.boxes]), np.array([b[1] for b in self.boxes])

    def split(self, lo, hi, sens, scale) -> None:
        """Bisect along the largest ``|J_i| w_i`` (the largest relative width if none)."""
        width = hi - lo
        score = np.where(np.isfinite(sens) & (sens.max() > 0), sens, width / scale)
        score = np.where(width > 0, score, -1)
        d = int(np.argmax(score))
        mid = 0.5 * (lo[d] + hi[d])
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[d], right_lo[d] = mid, mid
        self.boxes.append((lo, left_hi))
        self.boxes.append((right_lo, hi))


def recheck_query(query: Query, max_boxes: int = BOX_FALLBACK, min_width: float = 1e-12,
                  seconds: float | None = None,
                  progress: ProgressHook | None = None) -> RecheckResult:
    """Fresh rigorous branch-and-prune of one query (see module docstring).

    Boxes are taken :data:`BATCH` at a time from the top of the stack and triaged in floats
    (:mod:`.recheck_triage`); then box by box: the arb region test where the float one says
    the box misses the region, the one arb test the floats predict to prove it (every arb
    form when that one fails), else a split.  Outcomes: ``proved``; ``counterexample`` when
    the centre of a box that is not proved (projected onto the band, if any) is in the
    region and violates the goal in floats (the search stops there); ``undecided`` when
    ``max_boxes`` or ``seconds`` run out, or a box narrower than ``min_width`` (relative)
    is not proved by any arb form.  ``progress`` gets
    :class:`~symbarrier.verifiers.progress.ProgressInfo` reports."""
    t0 = time.perf_counter()
    deadline = None if seconds is None else t0 + seconds
    rig = _Rigorous(query)
    tri = triage.Triage(query, rig.gg, rig.band, rig.second())
    stack = _Stack(query.search)
    LO, HI = stack.arrays(query.n)
    span = np.max(HI - LO, axis=0)
    scale = np.where(span > 0, span, 1.0)
    ticker = Ticker(progress, query.name, LO, HI, scale, t0)
    boxes = 0
    result = None
    while len(stack) and result is None:
        lo_b, hi_b = stack.pop_batch(BATCH)
        plan = tri.plan(lo_b, hi_b)
        guess = [t is None and not out for t, out in zip(plan.test, plan.outside)]
        bad = tri.violations(lo_b[guess], hi_b[guess])
        bad_at = dict(zip(np.flatnonzero(guess).tolist(), bad))
        for i in range(len(lo_b)):
            lo, hi = lo_b[i], hi_b[i]
            boxes += 1
            if ticker.due():
                ticker.tick(boxes, *stack.arrays(query.n))
            if boxes > max_boxes:
                result = _undecided(query.name, boxes - 1, t0, max_boxes,
                                    f"box budget {max_boxes} spent (raise --max-boxes)")
                break
            if deadline is not None and time.perf_counter() > deadline:
                result = _undecided(query.name, boxes, t0, max_boxes, f"time limit "
                                    f"{seconds:.3g} s reached (raise --seconds)")
                break
            if plan.outside[i] and rig.outside_region(lo, hi):
                continue
            test, hint = plan.test[i], plan.hint[i]
            if test is not None and rig.check(test, lo, hi, hint):
                continue
            tried = test is not None or plan.outside[i]
            if tried and rig.proves(lo, hi, hint):    # a wrong prediction: every arb form
                continue
            point = bad_at.get(i) if i in bad_at else tri.violations(lo[None], hi[None])[0]
            if point is not None:
                result = _counterexample(query.name, rig, point, boxes, t0, max_boxes)
                break
            if np.max((hi - lo) / scale) < min_width:
                if not tried and rig.proves(lo, hi, hint):
                    continue
                result = _undecided(query.name, boxes, t0, max_boxes, f"cannot prove the box "
                                    f"{lo.tolist()}..{hi.tolist()} (narrower than "
                                    f"{min_width:g})")
                break
            stack.split(lo, hi, plan.sens[i], scale)
    if result is None:
        result = RecheckResult(query.name, PROVED, boxes, time.perf_counter() - t0,
                               max_boxes=max_boxes)
    ticker.finish(result.boxes, 0.0 if result.ok else None)
    return result


def _counterexample(name, rig: _Rigorous, bad, boxes, t0, max_boxes) -> RecheckResult:
    """A point that violates the goal in floats; ``rigorous``: arb says ``goal >= 0`` too."""
    p, g = bad
    try:
        ball = rig._goal([arb(float(v)) for v in p])
        sure = bool(ball >= 0)
    except (ArithmeticError, ValueError):
        sure = False
    return RecheckResult(name, COUNTEREXAMPLE, boxes, time.perf_counter() - t0,
                         "a point of the region violates the condition",
                         tuple(float(v) for v in p), g, sure, max_boxes)


def default_seconds(cert: Certificate, factor: float = 300.0, floor: float = 60.0) -> float:
    """The default time limit of a recheck: ``factor`` times the seconds the certificate's
    own proofs took (its ``conditions.*.seconds``), and at least ``floor``.  The arb
    re-check is much slower than the float proofs: measured 3.5x (dubins_tansig_10), 13x
    (dubins_tansig_100), 62x-94x (vanderpol_roa), 78x (linear4_offset's Lie condition) and
    101x (vanderpol_cycle's), so a factor of 100 could cut a re-check that would succeed.
    Capped at :data:`SECONDS_CAP` (one day); a recorded value that is not a finite number
    >= 0 counts as 0 (the certificate reader already refuses one)."""
    recorded = sum(float(c["seconds"]) for c in cert.conditions.values()
                   if isinstance(c, dict) and _finite_cost(c.get("seconds")))
    return min(SECONDS_CAP, max(floor, factor * recorded))


def _finite_cost(v) -> bool:
    """``v`` is a finite number >= 0 (not a bool)."""
    return (not isinstance(v, bool) and isinstance(v, int | float)
            and 0 <= v < float("inf"))


def _overflow(spec: ModelSpec, queries: list[Query], points: int = 2000) -> str | None:
    """A message when a goal is not finite in double precision at random domain points
    (such a certificate, e.g. with a coefficient of 1e308, is refused quickly)."""
    D = spec.domain
    X = np.random.default_rng(0).uniform(D.lo, D.hi, size=(points, D.lo.size))
    for q in queries:
        with np.errstate(all="ignore"):
            g = np.asarray(q.goal()(X.T)).ravel()
        if not np.all(np.isfinite(g)):
            k = int(np.argmin(np.isfinite(g)))
            return (f"the {q.name} condition is not finite in double precision at x = "
                    f"{X[k].tolist()} ({g[k]!r}): not re-proved")
    return None


def default_boxes(cert: Certificate, query: str) -> int:
    """The default box budget of one condition: ``BOX_FACTOR`` times the boxes the
    certificate's own proof of it used (``conditions.<query>.boxes``), at least
    ``BOX_FLOOR``; ``BOX_FALLBACK`` (verify's default) when the certificate does not record
    it.  Measured ratio of recheck boxes to verify boxes: 1.0 on 20 of 22 conditions of
    7 shipped runs, 1.1 and 3.3 on the others (README "recheck").  Capped at
    :data:`BOX_CAP` (``BOX_FACTOR * BOX_FALLBACK``, 40 million boxes)."""
    c = cert.conditions.get(query)
    boxes = c.get("boxes") if isinstance(c, dict) else None
    if not _finite_cost(boxes) or not boxes > 0:
        return BOX_FALLBACK
    return int(min(BOX_CAP, max(BOX_FLOOR, BOX_FACTOR * float(boxes))))


def recheck_certificate(spec: ModelSpec, cert: Certificate, max_boxes: int | None = None,
                        seconds: float | None = None,
                        progress: ProgressHook | None = None) -> RecheckReport:
    """Re-check ``cert`` for ``spec`` (see module docstring).

    Before any proof: the certificate must belong to this model (another model, or this
    model file edited since, is a :class:`CertificateError`, exit 2), pass the document
    checks of :func:`~symbarrier.conditions.from_certificate.certificate_queries`, and
    ``X0 ⊂ domain`` must be proved.  A safe certificate's conditions are re-proved, each
    under ``max_boxes`` (default :func:`default_boxes`); ``seconds`` (default
    :func:`default_seconds`) bounds the whole re-check.  An unsafe certificate's witness is
    integrated again by two integrators (:func:`symbarrier.witness.recheck`, the procedure
    verify confirmed it with): ``counterexample`` when it is numerically confirmed (a
    numerical argument, not a proof), else ``undecided``.  A certificate with status
    ``unknown`` holds nothing to re-check: :class:`CertificateError`.  A condition that the
    time limit leaves no time for is not started (:data:`NOT_STARTED`, 0 boxes), and the
    report's message names the whole re-check's limit once.
    """
    t0 = time.perf_counter()
    seconds = default_seconds(cert) if seconds is None else seconds
    require_same_model(spec, cert)     # edited model or network file: exit 2
    if cert.status == "unsafe" and cert.witness is not None:
        return _recheck_witness(spec, cert, t0)
    if not cert.safe or cert.generator is None or cert.level is None:
        raise CertificateError(f"the certificate's status is {cert.status} ({cert.reason}): "
                               "it holds neither a proof nor a witness, so there is nothing "
                               "to re-check", file=cert.source or cert.model, key="status")
    queries = certificate_queries(spec, cert)
    inside = inside_domain(spec.initial, spec.domain)
    if not inside.proved:
        return RecheckReport(UNDECIDED, (), f"X0 ⊂ domain is not proved: {inside.message}")
    problem = _overflow(spec, queries)
    if problem is not None:
        return RecheckReport(UNDECIDED, (), problem)
    results = []
    for q in queries:
        left = seconds - (time.perf_counter() - t0)
        budget = default_boxes(cert, q.name) if max_boxes is None else max_boxes
        if left <= 0:
            results.append(RecheckResult(q.name, UNDECIDED, 0, 0.0, NOT_STARTED,
                                         max_boxes=budget))
            continue
        r = recheck_query(q, budget, seconds=left, progress=progress)
        if r.outcome == UNDECIDED and time.perf_counter() - t0 >= seconds \
                and r.message.startswith("time limit"):
            r = replace(r, message="stopped by the time limit")   # said once, in the report
        results.append(r)
        if r.outcome == COUNTEREXAMPLE:
            break
    outcome = (COUNTEREXAMPLE if any(r.outcome == COUNTEREXAMPLE for r in results) else
               PROVED if all(r.ok for r in results) else UNDECIDED)
    timed_out = sum(r.message in (NOT_STARTED, "stopped by the time limit") for r in results)
    message = "" if not timed_out else (
        f"the re-check's time limit of {seconds:.3g} s was reached (raise --seconds); "
        f"{sum(r.message == NOT_STARTED for r in results)} of {len(queries)} conditions "
        "not started")
    return RecheckReport(outcome, tuple(results), message)


def _recheck_witness(spec: ModelSpec, cert: Certificate, t0: float) -> RecheckReport:
    from ..system.closed_loop import build_closed_loop
    from ..witness import recheck
    check = recheck(spec, build_closed_loop(spec), cert.witness)
    r = RecheckResult("witness", COUNTEREXAMPLE if check.confirmed else UNDECIDED, 0,
                      time.perf_counter() - t0, check.message,
                      cert.witness.point if check.confirmed else None)
    return RecheckReport(r.outcome, (r,), status="unsafe")
