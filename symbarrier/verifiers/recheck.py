"""``symbarrier recheck``: re-prove a certificate with rigorous arbitrary-precision intervals.

Independent of the float verifier's rounding: a fresh branch-and-prune in which every bound
is an ``arb`` ball (python-flint, 128-bit working precision) computed by
:class:`~symbarrier.graph.arb_eval.ArbEval` (network controllers: by ``arb_mat`` layer
products, see :mod:`symbarrier.system.enclosures_arb`), every region test is exact (box
comparisons of doubles) or done in ``arb`` (balls, inequality sets, the band), and a box
counts as proved only when the arb comparison ``goal < 0`` is certain, in the naive or the
mean-value form (the latter only where no discontinuity of the goal may lie in the box, see
:mod:`symbarrier.graph.continuity`), or in the second-order form with the region's
multipliers (:mod:`symbarrier.verifiers.second_order_arb`, only where the goal is C^2, on
queries of 3 or more states).  Float bounds are used as hints only
(:mod:`.recheck_triage`: which arb test to run on a box, where to split, which multipliers
and expansion point); the search is :mod:`.recheck_search`, split over local processes
with ``workers`` (:mod:`.recheck_parallel`).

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

from ..certificate import Certificate
from ..conditions.from_certificate import certificate_queries, require_same_model
from ..conditions.query import Query
from ..errors import CertificateError
from ..model.spec import ModelSpec
from ..system.relations import inside_domain
from .progress import ProgressHook, Ticker
from .recheck_search import Search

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


#: the message of a condition the time limit left no time for (0 boxes, never started)
NOT_STARTED = "not started"


def recheck_query(query: Query, max_boxes: int = BOX_FALLBACK, min_width: float = 1e-12,
                  seconds: float | None = None, progress: ProgressHook | None = None,
                  workers: int = 1) -> RecheckResult:
    """Fresh rigorous branch-and-prune of one query (see module docstring and
    :mod:`.recheck_search`), in this process or split over ``workers`` local processes
    (:mod:`.recheck_parallel`).

    Outcomes: ``proved``; ``counterexample`` when the centre of a box that is not proved
    (projected onto the band, if any) is in the region and violates the goal in floats (the
    search stops there); ``undecided`` when ``max_boxes`` or ``seconds`` run out, or a box
    narrower than ``min_width`` (relative) is not proved by any arb form.  ``progress``
    gets :class:`~symbarrier.verifiers.progress.ProgressInfo` reports."""
    t0 = time.perf_counter()
    deadline = None if seconds is None else t0 + seconds
    LO = np.array([lo for lo, _ in query.search], float)
    HI = np.array([hi for _, hi in query.search], float)
    span = np.max(HI - LO, axis=0)
    scale = np.where(span > 0, span, 1.0)
    ticker = Ticker(progress, query.name, LO, HI, scale, t0)
    kw = dict(max_boxes=max_boxes, min_width=min_width, deadline=deadline, seconds=seconds)
    if workers > 1:
        from .recheck_parallel import run_parallel
        out, boxes = run_parallel(query, scale, workers, ticker=ticker, **kw)
    else:
        search = Search.of(query, query.search, scale, ticker=ticker, **kw)
        out, boxes = search.run(), search.boxes
    kind, data = out[0], out[1:]
    elapsed = time.perf_counter() - t0
    if kind == PROVED:
        result = RecheckResult(query.name, PROVED, boxes, elapsed, max_boxes=max_boxes)
    elif kind == COUNTEREXAMPLE:
        point, value, sure = data
        result = RecheckResult(query.name, COUNTEREXAMPLE, boxes, elapsed,
                               "a point of the region violates the condition", point, value,
                               sure, max_boxes)
    else:
        result = RecheckResult(query.name, UNDECIDED, boxes, elapsed, data[0],
                               max_boxes=max_boxes)
    ticker.finish(result.boxes, 0.0 if result.ok else None)
    return result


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
                        seconds: float | None = None, progress: ProgressHook | None = None,
                        workers: int = 1) -> RecheckReport:
    """Re-check ``cert`` for ``spec`` (see module docstring).

    Before any proof: the certificate must belong to this model (another model, or this
    model file edited since, is a :class:`CertificateError`, exit 2), pass the document
    checks of :func:`~symbarrier.conditions.from_certificate.certificate_queries`, and
    ``X0 ⊂ domain`` must be proved.  A safe certificate's conditions are re-proved, each
    under ``max_boxes`` (default :func:`default_boxes`); ``seconds`` (default
    :func:`default_seconds`) bounds the whole re-check; ``workers`` > 1 splits each
    condition over that many local processes (:mod:`.recheck_parallel`).  An unsafe
    certificate's witness is integrated again by two integrators
    (:func:`symbarrier.witness.recheck`, the procedure verify confirmed it with):
    ``counterexample`` when it is numerically confirmed (a numerical argument, not a
    proof), else ``undecided``.  A certificate with status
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
        r = recheck_query(q, budget, seconds=left, progress=progress, workers=workers)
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
