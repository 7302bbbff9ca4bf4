"""Choose the level ``l`` so that ``X0 ⊂ {W < l}`` and ``{W <= l} ∩ U ∩ domain = ∅``.

Closed form (paper §3) for ``W = x^T P x`` with ``P`` positive definite, box ``X0`` and ``U``
the outside of a box: ``W`` is convex, so its maximum on ``X0`` is at a vertex
(``l_lo = max_v W(v)``); the ellipsoid ``{W <= l}`` has ``max x_i = sqrt(l (P^-1)_ii)``, so it
stays inside the half-spaces ``lo_i < x_i < hi_i`` iff ``l < min_i b_i^2 / (P^-1)_ii``
(``l_hi``).  Otherwise the window is estimated by sampling (``max W`` on ``X0``,
``min W`` on ``U ∩ domain`` and the faces).  Candidates are then proved with the verifier,
bisecting as in §3: a failed ``initial`` raises ``l``, a failed ``unsafe`` lowers it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..conditions.barrier import level_conditions, w_function
from ..model.spec import VerifierBudget
from ..system.closed_loop import ClosedLoop
from ..system.sets import Box, OutsideBox
from ..template.basis import Template
from ..verifiers.base import QueryResult, Verifier
from .samplers import face_samples


@dataclass(frozen=True, eq=False)
class LevelResult:
    level: float | None
    window: tuple[float, float]
    results: tuple[QueryResult, ...]
    rounds: int
    seconds: float
    method: str

    @property
    def ok(self) -> bool:
        return self.level is not None


def level_window(loop: ClosedLoop, template: Template, c: np.ndarray,
                 rng: np.random.Generator, samples: int = 20000) -> tuple[float, float, str]:
    """``(l_lo, l_hi, method)``: ``l`` must lie strictly between the two."""
    spec = loop.spec
    P = template.quadratic_matrix(c)
    X0, U, D = spec.initial, spec.unsafe, spec.domain
    if (P is not None and np.all(np.linalg.eigvalsh(P) > 0) and isinstance(X0, Box)
            and X0.is_bounded and isinstance(U, OutsideBox)):
        W = w_function(template, c)
        lo = float(np.max(np.asarray(W(X0.vertices().T))))
        Pinv = np.diag(np.linalg.inv(P))
        b = np.minimum(np.minimum(np.abs(U.box.lo), np.abs(U.box.hi)),
                       np.minimum(np.abs(D.lo), np.abs(D.hi)))
        hi = float(np.min(b ** 2 / Pinv))
        return lo, hi, "closed form"
    W = w_function(template, c)
    x0 = X0.sample(rng, samples, D)
    lo = float(np.max(np.asarray(W(x0.T))))
    pts = [np.concatenate(face_samples(D, samples // len(D.faces()), rng))]
    try:
        pts.append(U.sample(rng, samples, D))
    except ValueError:
        pass  # U ∩ domain is empty or too thin to sample: the faces bound it
    hi = float(np.min(np.asarray(W(np.concatenate(pts).T))))
    return lo, hi, "sampled"


def choose_level(loop: ClosedLoop, template: Template, c: np.ndarray, verifier: Verifier,
                 budget: VerifierBudget, rng: np.random.Generator,
                 max_rounds: int = 12) -> LevelResult:
    """Pick ``l`` in the window and prove (a), (b), (c); bisect on failure."""
    t0 = time.perf_counter()
    lo, hi, method = level_window(loop, template, c, rng)
    results: tuple[QueryResult, ...] = ()
    if not lo < hi:
        return LevelResult(None, (lo, hi), results, 0, time.perf_counter() - t0, method)
    a, b = lo, hi
    for rounds in range(1, max_rounds + 1):
        level = 0.5 * (a + b)
        results = tuple(verifier.check(q, budget) for q in
                        level_conditions(loop, template, c, level))
        if all(r.proved for r in results):
            return LevelResult(level, (lo, hi), results, rounds, time.perf_counter() - t0,
                               method)
        if not results[0].proved:
            a = level
        if not all(r.proved for r in results[1:]):
            b = level
        if not a < b:
            break
    return LevelResult(None, (lo, hi), results, max_rounds, time.perf_counter() - t0, method)
