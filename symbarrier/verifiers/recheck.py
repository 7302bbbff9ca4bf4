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
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..certificate import Certificate
from ..conditions.from_certificate import certificate_queries, check_pairing
from ..conditions.query import Query
from ..graph.program import compile_function
from ..interval import rigorous as rg
from ..model.spec import ModelSpec
from ..system.enclosures_arb import NetworkArb
from ..system.relations import inside_domain
from .second_order import SecondOrder


@dataclass(frozen=True)
class RecheckResult:
    query: str
    ok: bool
    boxes: int
    seconds: float
    message: str = ""


@dataclass(frozen=True)
class RecheckReport:
    ok: bool
    results: tuple[RecheckResult, ...]
    message: str = ""

    def text(self) -> str:
        lines = [f"recheck: {'all conditions re-proved' if self.ok else 'FAILED'}"
                 + (f" ({self.message})" if self.message else "")]
        for r in self.results:
            note = f" {r.message}" if r.message else ""
            lines.append(f"  {r.query:8s} {'proved' if r.ok else 'NOT proved'} "
                         f"({r.boxes} boxes, {r.seconds:.2f} s){note}")
        return "\n".join(lines)


def _box_arb(lo, hi):
    return [rg.to_arb(a, b) for a, b in zip(lo, hi)]


class _Rigorous:
    """Rigorous bounds of one query: the full scalar graph, or, for a network controller,
    the plant graph with the network enclosed by ``arb_mat`` products (much faster)."""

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
        if self.band is not None:
            b = self.band.rigorous([list(zip(lo, hi))])[0][0]
            return bool(b > 0) or bool(b < 0)
        return False

    def _goal_and_gradient(self, box):
        """``(goal, grad, jump)``: balls over the box, and whether a discontinuity of the
        goal may lie in it (then the mean-value form is invalid)."""
        if self.net is None:
            ((g,), J), jump = self.gg.rigorous_jumps([box])
            return g, J, jump
        u, Ju, y_jump = self.net.enclose(box, jumps=True)
        m, n = len(u), len(box)
        ju = [rg.from_arb(Ju[k][i]) for i in range(n) for k in range(m)]   # column-major
        ((g,), J), jump = self.gg.rigorous_jumps([box, [rg.from_arb(x) for x in u], ju])
        return g, J, jump or y_jump

    def _goal(self, box):
        if self.net is None:
            return self.g.rigorous([box])[0][0]
        u, _ = self.net.enclose(box, jacobian=False)
        return self.g.rigorous([box, [rg.from_arb(x) for x in u]])[0][0]

    def hints(self, batch: list[tuple[np.ndarray, np.ndarray]]) -> list:
        """The second-order test's float hints for a batch of boxes (``None`` each without
        the test): computed a batch at a time, the float overhead per box is small."""
        test = self.second()
        if test is None or not batch:
            return [None] * len(batch)
        return test.hints(np.array([b[0] for b in batch]), np.array([b[1] for b in batch]))

    def proves(self, lo, hi, hint=None) -> tuple[bool, np.ndarray]:
        """Whether ``goal < 0`` is certain on the box; also ``|J_i| * width_i`` for bisection."""
        g, J, jump = self._goal_and_gradient(list(zip(lo, hi)))
        sens = np.array([max(abs(a), abs(b)) for a, b in (rg.from_arb(j) for j in J)]) * (hi - lo)
        if g < 0:
            return True, sens
        if not jump:   # a jump may lie in the box: only the naive form is valid
            c = 0.5 * (lo + hi)
            acc = self._goal(list(zip(c, c)))
            for j, x, ci in zip(J, _box_arb(lo, hi), c):
                acc = acc + j * (x - rg.const(ci))
            if acc < 0:
                return True, sens
        # the second-order test (with the region's multipliers) checks its own smoothness
        test = self.second()
        return (test is not None and test.proves_arb(lo, hi, hint)), sens


#: boxes taken from the stack at once for the second-order test's float hints
HINT_BATCH = 64


def recheck_query(query: Query, max_boxes: int = 200_000, min_width: float = 1e-12,
                  seconds: float | None = None) -> RecheckResult:
    """Fresh rigorous branch-and-prune of one query (see module docstring); ``seconds``
    bounds its time (then: not proved, "undecided within the time limit")."""
    t0 = time.perf_counter()
    deadline = None if seconds is None else t0 + seconds
    rig = _Rigorous(query)
    stack = [(np.array(lo, float), np.array(hi, float)) for lo, hi in query.search]
    span = np.max([hi - lo for lo, hi in stack], axis=0)
    scale = np.where(span > 0, span, 1.0)
    boxes = 0
    pending: list = []
    while stack or pending:
        if not pending:   # a batch from the top of the stack, with the float hints
            batch = [stack.pop() for _ in range(min(len(stack), HINT_BATCH))]
            pending = list(zip(batch, rig.hints(batch)))[::-1]
        (lo, hi), hint = pending.pop()
        boxes += 1
        if boxes > max_boxes:
            return RecheckResult(query.name, False, boxes, time.perf_counter() - t0,
                                 f"box budget {max_boxes} spent")
        if deadline is not None and time.perf_counter() > deadline:
            return RecheckResult(query.name, False, boxes, time.perf_counter() - t0,
                                 f"undecided: time limit {seconds:.3g} s reached (raise "
                                 "--seconds)")
        if rig.outside_region(lo, hi):
            continue
        ok, sens = rig.proves(lo, hi, hint)
        if ok:
            continue
        width = hi - lo
        if np.max(width / scale) < min_width:
            return RecheckResult(query.name, False, boxes, time.perf_counter() - t0,
                                 f"cannot prove the box {lo.tolist()}..{hi.tolist()}")
        score = np.where(np.isfinite(sens) & (sens.max() > 0), sens, width / scale)
        score = np.where(width > 0, score, -1)
        d = int(np.argmax(score))
        mid = 0.5 * (lo[d] + hi[d])
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[d], right_lo[d] = mid, mid
        stack.append((lo, left_hi))
        stack.append((right_lo, hi))
    return RecheckResult(query.name, True, boxes, time.perf_counter() - t0)


def default_seconds(cert: Certificate, factor: float = 100.0, floor: float = 60.0) -> float:
    """The default time limit of a recheck: ``factor`` times the seconds the certificate's
    own proofs took (its ``conditions.*.seconds``), and at least ``floor``.  The arb
    re-check is much slower than the float proofs: measured 3.5x (dubins_tansig_10), 13x
    (dubins_tansig_100) and 62x (vanderpol_roa, 25 s against 0.4 s)."""
    recorded = sum(float(c.get("seconds", 0.0)) for c in cert.conditions.values()
                   if isinstance(c, dict) and isinstance(c.get("seconds"), int | float))
    return max(floor, factor * recorded)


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


def recheck_certificate(spec: ModelSpec, cert: Certificate, max_boxes: int = 200_000,
                        seconds: float | None = None) -> RecheckReport:
    """Re-prove every condition of ``cert`` for ``spec`` (see module docstring).

    Before any proof: the certificate must belong to this model (a different model is a
    :class:`CertificateError`, exit 2; the same model edited is a failed report), be safe,
    pass the document checks of :func:`~symbarrier.conditions.from_certificate.certificate_queries`,
    and ``X0 ⊂ domain`` must be proved.  ``seconds`` (default :func:`default_seconds`)
    bounds the whole re-check.
    """
    t0 = time.perf_counter()
    seconds = default_seconds(cert) if seconds is None else seconds
    if not check_pairing(spec, cert):
        return RecheckReport(False, (), "the model file changed since the certificate was "
                             f"made (same file name and states, but sha256 {spec.sha256[:12]}… "
                             f"!= {cert.model_sha256[:12]}…): run verify again")
    if not cert.safe or cert.generator is None or cert.level is None:
        return RecheckReport(False, (), f"the certificate's status is {cert.status} "
                             f"({cert.reason}); there is nothing to re-prove")
    queries = certificate_queries(spec, cert)
    inside = inside_domain(spec.initial, spec.domain)
    if not inside.proved:
        return RecheckReport(False, (), f"X0 ⊂ domain is not proved: {inside.message}")
    problem = _overflow(spec, queries)
    if problem is not None:
        return RecheckReport(False, (), problem)
    results = []
    for q in queries:
        left = seconds - (time.perf_counter() - t0)
        results.append(recheck_query(q, max_boxes, seconds=max(left, 0.0)))
    return RecheckReport(all(r.ok for r in results), tuple(results))
