"""The random point sets of synthesis, in one place (every one draws from the run's ``rng``).

* :func:`seed_states`: uniform points of ``domain \\ (X0 ∪ U)``, the starts of the seed traces
  of both loops;
* :func:`initial_samples`: points of ``X0`` (and the corners of a bounded box ``X0``), the
  starts of the level-set loop's reach tube and its sampled check of ``W < 1`` on ``X0``;
* :func:`face_samples` and :func:`outer_samples`: points of the domain faces and of
  ``U ∩ domain``, where ``W > l`` must hold;
* :func:`level_set_samples`: points projected onto ``{W = l}``, where the Lie condition of
  ``lie_region: level_set`` is checked.

Rejection sampling of a set itself (``StateSet.sample``,
:func:`symbarrier.system.sets.rejection_sample`) stays with the sets in ``system/``: the sets
sample themselves (the precheck and the level window use it too), and ``system`` is below
``synth``.
"""

from __future__ import annotations

import numpy as np

from ..conditions.band import band_and_gradient, sample_band
from ..model.spec import ModelSpec
from ..system.sets import Box, rejection_sample
from ..template.basis import Template


def seed_states(spec: ModelSpec, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` uniform points of ``domain \\ (X0 ∪ U)`` (rejection sampling)."""
    D = spec.domain
    return rejection_sample(rng, count, D.lo, D.hi,
                            lambda X: ~spec.initial.contains(X) & ~spec.unsafe.contains(X),
                            "domain \\ (X0 ∪ U) (for seed states)", 1000,
                            batch=4 * count + 16)


def initial_samples(spec: ModelSpec, count: int, rng: np.random.Generator) -> np.ndarray:
    """The vertices of ``X0`` when it is a bounded box of at most 10 states, then ``count``
    random points of ``X0 ∩ domain``."""
    X0 = spec.initial
    X = X0.sample(rng, count, spec.domain)
    if isinstance(X0, Box) and X0.is_bounded and X0.lo.size <= 10:
        X = np.concatenate([X0.vertices(), X])
    return X


def face_samples(domain: Box, per: int, rng: np.random.Generator) -> list[np.ndarray]:
    """``per`` uniform points on each face of the domain box (one array per face)."""
    return [rng.uniform(lo, hi, size=(per, domain.lo.size)) for lo, hi in domain.faces()]


def outer_samples(spec: ModelSpec, count: int, rng: np.random.Generator) -> np.ndarray:
    """About ``count / 2`` points on the domain faces (at least 8 per face) and ``count / 2``
    of ``U ∩ domain`` (none when ``U ∩ domain`` is too thin to sample: the faces bound it)."""
    D = spec.domain
    pts = face_samples(D, max(count // (2 * len(D.faces())), 8), rng)
    try:
        pts.append(spec.unsafe.sample(rng, count // 2, D, max_rounds=20))
    except ValueError:
        pass  # U ∩ domain is empty or too thin to sample: the faces bound it
    return np.concatenate(pts)


def level_set_samples(template: Template, c: np.ndarray, level: float, domain: Box,
                      rng: np.random.Generator, count: int) -> np.ndarray:
    """Up to ``count`` random points of the domain projected onto ``{W = level}``
    (:func:`~symbarrier.conditions.band.sample_band`)."""
    f = band_and_gradient(template.x, template.w_sx(c) - level)
    return sample_band(f, domain.lo, domain.hi, rng, count)
