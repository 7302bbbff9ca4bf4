"""Sets of states: initial set ``X0``, unsafe set ``U`` and the search ``domain``.

Every set answers, for many points or boxes at once:

* ``contains(X)``: point membership, ``X`` of shape ``(N, n)``;
* ``classify(lo, hi)``: sound box tests ``(all_inside, all_outside)`` for boxes of shape
  ``(B, n)``; ``all_inside[b]`` is True only if every point of box ``b`` is in the set, and
  ``all_outside[b]`` only if no point is (outward-rounded interval arithmetic);
* ``formula(x)``: membership as a formula over CasADi SX, for SMT export:
  ``("le", g)`` means ``g <= 0``, ``("lt", g)`` means ``g < 0``, ``("and"|"or", [...])``;
* ``bounding_box()``: ``(lo, hi)`` arrays, or ``None`` if unbounded.

``outside_box`` is the *closed* complement of the open box, ``{x : some x_i <= lo_i or
x_i >= hi_i}``, so the faces of the box count as unsafe: that is the conservative reading.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import interval as iv
from ..errors import SamplingError

Formula = tuple


def _as_boxes(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))


def rejection_sample(rng: np.random.Generator, count: int, lo: np.ndarray, hi: np.ndarray,
                     accept, what: str, max_rounds: int = 200,
                     batch: int | None = None) -> np.ndarray:
    """``count`` uniform points of the box ``[lo, hi]`` for which ``accept(X)`` is True,
    drawn ``batch`` (default ``max(4 count, 64)``) at a time."""
    found: list[np.ndarray] = []
    total = total_draws = 0
    for _ in range(max_rounds):
        X = rng.uniform(lo, hi, size=(batch or max(4 * count, 64), lo.size))
        total_draws += len(X)
        X = X[accept(X)]
        found.append(X)
        total += len(X)
        if total >= count:
            break
    X = np.concatenate(found)[:count]
    if len(X) < count:
        raise SamplingError(f"could not sample {count} points of {what} (found {len(X)} in "
                            f"{total_draws} uniform draws of its bounding box): is it empty or "
                            "very thin? Widen the set, or the domain box")
    return X


class StateSet(ABC):
    """Base class; see the module docstring for the interface."""

    kind = "set"

    @abstractmethod
    def contains(self, X: np.ndarray) -> np.ndarray:
        """Membership of the points ``X`` ``(N, n)``."""

    @abstractmethod
    def classify(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sound ``(all_inside, all_outside)`` for the boxes ``(B, n)``."""

    @abstractmethod
    def formula(self, x: ca.SX) -> Formula:
        """Membership as a formula over ``x`` (for SMT export)."""

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        return None

    def sample(self, rng: np.random.Generator, count: int, domain: Box,
               max_rounds: int = 200) -> np.ndarray:
        """``count`` points uniformly distributed in ``self ∩ domain`` (rejection sampling)."""
        box = self.bounding_box()
        lo, hi = domain.lo, domain.hi
        if box is not None:
            lo, hi = np.maximum(lo, box[0]), np.minimum(hi, box[1])
        return rejection_sample(rng, count, lo, hi, self.contains,
                                f"the {self.kind} set inside the domain", max_rounds)

    def describe(self, states: tuple[str, ...]) -> str:
        return self.kind


@dataclass(frozen=True, eq=False)
class Box(StateSet):
    """``{x : lo <= x <= hi}``; infinite bounds mean unconstrained coordinates."""

    lo: np.ndarray
    hi: np.ndarray
    kind = "box"

    def contains(self, X):
        X = np.atleast_2d(X)
        return np.all((X >= self.lo) & (X <= self.hi), axis=1)

    def classify(self, lo, hi):
        lo, hi = _as_boxes(lo, hi)
        inside = np.all((lo >= self.lo) & (hi <= self.hi), axis=1)
        outside = np.any((hi < self.lo) | (lo > self.hi), axis=1)
        return inside, outside

    def formula(self, x):
        parts = []
        for i in range(self.lo.size):
            if np.isfinite(self.lo[i]):
                parts.append(("le", self.lo[i] - x[i]))
            if np.isfinite(self.hi[i]):
                parts.append(("le", x[i] - self.hi[i]))
        return ("and", parts)

    def bounding_box(self):
        if np.all(np.isfinite(self.lo)) and np.all(np.isfinite(self.hi)):
            return self.lo.copy(), self.hi.copy()
        return None

    @property
    def is_bounded(self) -> bool:
        return self.bounding_box() is not None

    def vertices(self) -> np.ndarray:
        """All ``2^n`` corners, shape ``(2^n, n)``."""
        n = self.lo.size
        corners = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
        return np.where(corners == 0, self.lo, self.hi)

    def faces(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The ``2n`` faces as degenerate boxes ``(lo, hi)``."""
        out = []
        for i in range(self.lo.size):
            for value in (self.lo[i], self.hi[i]):
                lo, hi = self.lo.copy(), self.hi.copy()
                lo[i] = hi[i] = value
                out.append((lo, hi))
        return out

    def describe(self, states):
        return "box " + " x ".join(f"{s} in [{a:.6g}, {b:.6g}]"
                                   for s, a, b in zip(states, self.lo, self.hi))


@dataclass(frozen=True, eq=False)
class OutsideBox(StateSet):
    """``{x : some x_i <= lo_i or x_i >= hi_i}``: the closed complement of the open box."""

    box: Box
    kind = "outside_box"

    def contains(self, X):
        X = np.atleast_2d(X)
        return np.any((X <= self.box.lo) | (X >= self.box.hi), axis=1)

    def classify(self, lo, hi):
        lo, hi = _as_boxes(lo, hi)
        inside = np.any((hi <= self.box.lo) | (lo >= self.box.hi), axis=1)
        outside = np.all((lo > self.box.lo) & (hi < self.box.hi), axis=1)
        return inside, outside

    def formula(self, x):
        parts = []
        for i in range(self.box.lo.size):
            if np.isfinite(self.box.lo[i]):
                parts.append(("le", x[i] - self.box.lo[i]))
            if np.isfinite(self.box.hi[i]):
                parts.append(("le", self.box.hi[i] - x[i]))
        return ("or", parts)

    def describe(self, states):
        return "outside " + self.box.describe(states)


@dataclass(frozen=True, eq=False)
class Ball(StateSet):
    """``{x : |x - center|^2 <= radius^2}``."""

    center: np.ndarray
    radius: float
    kind = "ball"

    def contains(self, X):
        X = np.atleast_2d(X)
        return np.sum((X - self.center) ** 2, axis=1) <= self.radius ** 2

    def classify(self, lo, hi):
        lo, hi = _as_boxes(lo, hi)
        d = iv.sq(iv.sub((lo, hi), iv.const(self.center)))
        s = (d[0][:, 0], d[1][:, 0])
        for i in range(1, lo.shape[1]):
            s = iv.add(s, (d[0][:, i], d[1][:, i]))
        r2 = iv.sq(iv.const(np.float64(self.radius)))
        return s[1] <= r2[0], s[0] > r2[1]

    def formula(self, x):
        return ("le", ca.sumsqr(x - ca.DM(self.center)) - self.radius ** 2)

    def bounding_box(self):
        return self.center - self.radius, self.center + self.radius

    def describe(self, states):
        return f"ball center {list(np.round(self.center, 6))} radius {self.radius:.6g}"


@dataclass(frozen=True, eq=False)
class Inequalities(StateSet):
    """``{x : g_k(x) <= 0 (or < 0) for all k}``, from relations like ``"x1^2 + x2 <= 1"``."""

    relations: tuple[str, ...]
    g: ca.Function            # x -> vector of g_k(x)
    strict: tuple[bool, ...]
    kind = "inequalities"
    _program: list = field(default_factory=list, repr=False)

    def _values(self, X):
        return np.asarray(self.g(np.atleast_2d(X).T)).reshape(len(self.strict), -1)

    def contains(self, X):
        G = self._values(X)
        strict = np.array(self.strict)[:, None]
        return np.all(np.where(strict, G < 0, G <= 0), axis=0)

    def classify(self, lo, hi):
        from ..graph.program import compile_function
        lo, hi = _as_boxes(lo, hi)
        if not self._program:
            self._program.append(compile_function(self.g))
        glo, ghi = self._program[0].interval([lo.T], [hi.T])[0]
        strict = np.array(self.strict)[:, None]
        inside = np.all(np.where(strict, ghi < 0, ghi <= 0), axis=0)
        outside = np.any(np.where(strict, glo >= 0, glo > 0), axis=0)
        return inside, outside

    def formula(self, x):
        gx = self.g(x)
        return ("and", [("lt" if s else "le", gx[k]) for k, s in enumerate(self.strict)])

    def describe(self, states):
        return "inequalities " + " and ".join(self.relations)


@dataclass(frozen=True, eq=False)
class Union(StateSet):
    """The union of member sets."""

    members: tuple[StateSet, ...]
    kind = "union"

    def contains(self, X):
        return np.any([m.contains(X) for m in self.members], axis=0)

    def classify(self, lo, hi):
        parts = [m.classify(lo, hi) for m in self.members]
        inside = np.any([p[0] for p in parts], axis=0)   # sound: inside one member
        outside = np.all([p[1] for p in parts], axis=0)
        return inside, outside

    def formula(self, x):
        return ("or", [m.formula(x) for m in self.members])

    def bounding_box(self):
        boxes = [m.bounding_box() for m in self.members]
        if any(b is None for b in boxes):
            return None
        return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))

    def describe(self, states):
        return "union of " + "; ".join(m.describe(states) for m in self.members)


@dataclass(frozen=True, eq=False)
class FormulaSet(StateSet):
    """``{x : tree(x)}`` for an and/or tree of atoms ``g_k(x) <= 0`` (``le``), ``< 0``
    (``lt``) or ``= 0`` (``eq``); ``tree`` nodes are ``("atom", k)``, ``("and"|"or", (...))``.

    Boxes are classified by one interval evaluation of all ``g_k`` (compiled program):
    ``le`` is inside when ``hi <= 0`` and outside when ``lo > 0``, and so on; ``and``/``or``
    combine these three-valued answers soundly.  The SMT-LIB reader
    (:mod:`symbarrier.export.reader`) builds one for the conjuncts of a script that are not
    bounds, the goal or the band.
    """

    x: ca.SX
    tree: tuple
    kinds: tuple[str, ...]
    g: ca.Function
    kind = "formula"
    _program: list = field(default_factory=list, repr=False)

    def _combine(self, tree, inside, outside):
        if tree[0] == "atom":
            return inside[tree[1]], outside[tree[1]]
        parts = [self._combine(t, inside, outside) for t in tree[1]]
        if tree[0] == "and":
            return (np.all([p[0] for p in parts], axis=0),
                    np.any([p[1] for p in parts], axis=0))
        return (np.any([p[0] for p in parts], axis=0), np.all([p[1] for p in parts], axis=0))

    def contains(self, X):
        X = np.atleast_2d(np.asarray(X, float))
        G = np.asarray(self.g(X.T)).reshape(len(self.kinds), -1)
        with np.errstate(invalid="ignore"):
            sat = np.array([G[k] <= 0 if kd == "le" else G[k] < 0 if kd == "lt" else G[k] == 0
                            for k, kd in enumerate(self.kinds)])
        return self._combine(self.tree, sat, ~sat)[0]

    def classify(self, lo, hi):
        from ..graph.program import compile_function
        lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
        if not self._program:
            self._program.append(compile_function(self.g))
        glo, ghi = self._program[0].interval([lo.T], [hi.T])[0]
        ins, outs = [], []
        with np.errstate(invalid="ignore"):
            for k, kd in enumerate(self.kinds):
                a, b = glo[k], ghi[k]
                if kd == "le":
                    ins.append(b <= 0), outs.append(a > 0)
                elif kd == "lt":
                    ins.append(b < 0), outs.append(a >= 0)
                else:
                    ins.append((a == 0) & (b == 0)), outs.append((a > 0) | (b < 0))
        return self._combine(self.tree, np.array(ins), np.array(outs))

    def formula(self, x):
        gx = self.g(x)

        def walk(t):
            if t[0] == "atom":
                k = t[1]
                if self.kinds[k] == "eq":
                    return ("and", [("le", gx[k]), ("le", -gx[k])])
                return (self.kinds[k], gx[k])
            return (t[0], [walk(p) for p in t[1]])
        return walk(self.tree)

    def describe(self, states):
        return f"formula with {len(self.kinds)} atoms"
