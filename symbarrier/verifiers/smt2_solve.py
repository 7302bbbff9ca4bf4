"""Answer SMT-LIB2 scripts with a verifier (``symbarrier solve-smt2``).

The script is read by :mod:`symbarrier.export.reader` into queries "goal(x) < 0 on a region"
whose joint proof means ``unsat``; each is checked by a verifier (default: the built-in
branch-and-prune), and the first that is not proved gives the answer, in dReal's format.
dReal itself reads the file (:func:`dreal_file_answer`).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..export.reader import Smt2Error, deep_recursion, read_smt2
from ..model.spec import VerifierBudget
from .base import QueryResult, Verdict, Verifier
from .branch_and_prune import BranchAndPrune
from .dreal import DRealVerifier


def _fmt(v: float) -> str:
    return repr(float(v))


def format_answer(verdict: Verdict, names, delta: float, box=None) -> str:
    """dReal's answer format: ``unsat``, ``delta-sat with delta = d`` + ``name : [lo, hi]``
    lines, or ``unknown``."""
    if verdict is Verdict.PROVED:
        return "unsat"
    if box is None:
        return "unknown"
    lines = [f"delta-sat with delta = {delta!r}"]
    lines.extend(f"{n} : [{_fmt(a)}, {_fmt(b)}]" for n, a, b in zip(names, *box, strict=True))
    return "\n".join(lines)


#: what each answer means, for an engineer (``solve-smt2`` prints it after the answer)
MEANINGS = {
    "unsat": "no point satisfies the query, so the condition holds (no counterexample)",
    "sat": "a counterexample: a real point satisfies the query (re-evaluated in floating "
           "point), so the condition is violated there",
    "delta-sat": "an undecided box of width <= delta; not a counterexample (the query may "
                 "still be unsat: lower --delta to look closer)",
    "unknown": "undecided: a budget ran out before an answer; not a counterexample",
}


def explain(result: QueryResult, max_boxes: int | None = None,
            seconds: float | None = None) -> dict:
    """The answer of :func:`solve_smt2_text`'s result in words: ``outcome`` (``unsat``,
    ``sat``, ``delta-sat``, ``unknown``), ``reason`` (``proved``, ``counterexample``,
    ``delta_box_undecided``, ``box_budget``, ``time_limit`` or ``other``), ``meaning`` and
    ``detail`` (which flag to change)."""
    v = result.verdict
    result = replace(result, message=result.message.strip().rstrip(":"))
    if v is Verdict.PROVED:
        return {"outcome": "unsat", "reason": "proved", "meaning": MEANINGS["unsat"],
                "detail": result.message}
    if v is Verdict.COUNTEREXAMPLE:
        return {"outcome": "sat", "reason": "counterexample", "meaning": MEANINGS["sat"],
                "detail": result.message}
    if v is Verdict.DELTA_SAT:
        return {"outcome": "delta-sat", "reason": "delta_box_undecided",
                "meaning": MEANINGS["delta-sat"], "detail": result.message}
    if v is Verdict.TIMEOUT:
        limit = f"{seconds:g} s" if seconds is not None else "the time limit"
        reason, detail = "time_limit", f"time limit spent ({limit} per case; raise --seconds)"
    elif "boxes spent" in result.message:
        limit = f" of {max_boxes} boxes" if max_boxes is not None else ""
        reason, detail = "box_budget", (f"box budget{limit} spent after {result.boxes} boxes "
                                        "(raise --max-boxes)")
    else:
        reason, detail = "other", result.message or "no answer"
    return {"outcome": "unknown", "reason": reason, "meaning": MEANINGS["unknown"],
            "detail": f"{detail}; {result.message}" if reason != "other" and result.message
            else detail}


def solve_smt2_text(text: str, delta: float = 1e-3, *, verifier: Verifier | None = None,
                    budget: VerifierBudget | None = None) -> tuple[str, QueryResult]:
    """Answer an SMT-LIB2 script with a verifier (default: the built-in branch-and-prune).

    Returns the answer in dReal's format and a :class:`QueryResult` whose verdict is
    ``proved`` (``unsat``), ``counterexample`` (a point satisfying the formula, printed as a
    degenerate delta-sat box), ``delta-sat`` (an undecided box of width <= delta), or
    ``unknown``/``timeout``.
    """
    t0 = time.perf_counter()
    problem = read_smt2(text)
    with deep_recursion():
        queries = problem.queries()
    verifier = verifier or BranchAndPrune()
    budget = replace(budget or VerifierBudget(), delta=float(delta))
    names = problem.names
    note = (f"; {problem.lower.inexact} decimal constant(s) rounded to the nearest double"
            if problem.lower.inexact else "")
    boxes = 0
    for q in queries:
        r = verifier.check(q, budget)
        boxes += r.boxes
        if r.verdict is Verdict.PROVED:
            continue
        box = None
        if r.verdict is Verdict.COUNTEREXAMPLE and len(r.counterexamples):
            p = np.asarray(r.counterexamples[0], float)
            box = (p, p)
        elif r.verdict is Verdict.DELTA_SAT and r.box is not None:
            box = r.box
        answer = format_answer(r.verdict, names, delta, box)
        return answer, QueryResult("smt2", r.verdict, boxes, time.perf_counter() - t0,
                                   r.counterexamples, r.values, r.box,
                                   (f"{q.name}: {r.message}" if r.message else q.name)
                                   + note, r.verifier)
    return "unsat", QueryResult("smt2", Verdict.PROVED, boxes, time.perf_counter() - t0,
                                message=f"{len(queries)} case(s) proved{note}",
                                verifier=verifier.name)


def dreal_file_answer(verifier: DRealVerifier, path: str | Path, text: str, delta: float,
                      seconds: float) -> str:
    """dReal's answer on the file (``dreal --precision D --model FILE``), in dReal's format:
    ``unsat``, ``unknown`` (time budget), or ``delta-sat with delta = D`` and the box, its
    variables in the script's declaration order when the reader can read it."""
    answer, box = verifier.solve_file(path, delta, seconds)
    if answer != "delta-sat":
        return "unsat" if answer == "unsat" else "unknown"
    try:
        names = [n for n in read_smt2(text).names if n in box] or list(box)
    except Smt2Error:                                # dReal read it; print its order
        names = list(box)
    lines = [f"delta-sat with delta = {delta!r}"]
    lines += [f"{n} : [{box[n][0]!r}, {box[n][1]!r}]" for n in names]
    return "\n".join(lines)
