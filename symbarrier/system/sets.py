"""Sets of states: initial set ``X0``, unsafe set ``U`` and the search ``domain``.

Every set answers, for many points or boxes at once:

* ``contains(X)``: point membership, ``X`` of shape ``(N, n)``;
* ``classify(lo, hi)``: sound box tests ``(all_inside, all_outside)`` for boxes of shape
  ``(B, n)``; ``all_inside[b]`` is True only if every point of box ``b`` is in the set, and
  ``all_outside[b]`` only if no point is (outward-rounded interval arithmetic);
* ``classify_rigorous(lo, hi)``: the same two answers for one box ``(n,)``, independent of
  float rounding (exact comparisons of doubles, or python-flint ``arb`` balls), for
  ``symbarrier recheck``;
* ``formula(x)``: membership as a formula over CasADi SX, for SMT export:
  ``("le", g)`` means ``g <= 0``, ``("lt", g)`` means ``g < 0``, ``("and"|"or", [...])``;
* ``bounding_box()``: ``(lo, hi)`` arrays, or ``None`` if unbounded;
* ``enclosure(n)``: a finite box that surely contains the set (rounded outward where needed),
  or ``None`` when none is known (:mod:`symbarrier.system.relations` searches it);
* ``smooth_constraints(x, inside)``: SX expressions ``c_j`` with ``c_j(x) <= 0`` at every
  point of the set (``inside=True``) or of its complement (``inside=False``); ``[]`` when
  none is known (always sound).  The second-order verifier test uses them as multiplier
  terms (:mod:`symbarrier.verifiers.second_order`).

``outside_box`` is the *closed* complement of the open box, ``{x : some x_i <= lo_i or
x_i >= hi_i}``, so the faces of the box count as unsafe: that is the conservative reading.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from .. import interval as iv
from ..errors import SamplingError
from ..graph.program import compile_function

Formula = tuple


def _as_boxes(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.atleast_2d(np.asarray(lo, float)), np.atleast_2d(np.asarray(hi, float))


def _rg():
    """The arb rules, imported on first use (python-flint is only needed by the re-check)."""
    from ..interval import rigorous
    return rigorous


def _exact(s: StateSet, lo: np.ndarray, hi: np.ndarray) -> tuple[bool, bool]:
    """One box through the float ``classify`` of a set that only compares doubles (exact)."""
    inside, outside = s.classify(np.asarray(lo, float)[None, :], np.asarray(hi, float)[None, :])
    return bool(inside[0]), bool(outside[0])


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
    def classify_rigorous(self, lo: np.ndarray, hi: np.ndarray) -> tuple[bool, bool]:
        """``(all_inside, all_outside)`` for one box ``(n,)``, independent of float rounding."""

    @abstractmethod
    def formula(self, x: ca.SX) -> Formula:
        """Membership as a formula over ``x`` (for SMT export)."""

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        return None

    def enclosure(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """A finite box that contains the set for sure, or ``None`` when none is known."""
        return None

    def smooth_constraints(self, x: ca.SX, inside: bool = True) -> list[ca.SX]:
        """Expressions ``c`` with ``c(x) <= 0`` on the set (``inside``) or on its complement;
        an empty list (no constraint known) is always a sound answer."""
        return []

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

    def classify_rigorous(self, lo, hi):
        return _exact(self, lo, hi)

    def formula(self, x):
        parts = []
        for i in range(self.lo.size):
            if np.isfinite(self.lo[i]):
                parts.append(("le", self.lo[i] - x[i]))
            if np.isfinite(self.hi[i]):
                parts.append(("le", x[i] - self.hi[i]))
        return ("and", parts)

    def smooth_constraints(self, x, inside=True):
        """Inside: ``lo_i - x_i <= 0`` and ``x_i - hi_i <= 0`` (finite bounds); the
        complement is a union, so none is given for it."""
        return _bound_rows(x, self.lo, self.hi) if inside else []

    def bounding_box(self):
        if np.all(np.isfinite(self.lo)) and np.all(np.isfinite(self.hi)):
            return self.lo.copy(), self.hi.copy()
        return None

    def enclosure(self, n):
        return self.bounding_box()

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

    def classify_rigorous(self, lo, hi):
        return _exact(self, lo, hi)

    def formula(self, x):
        parts = []
        for i in range(self.box.lo.size):
            if np.isfinite(self.box.lo[i]):
                parts.append(("le", x[i] - self.box.lo[i]))
            if np.isfinite(self.box.hi[i]):
                parts.append(("le", self.box.hi[i] - x[i]))
        return ("or", parts)

    def smooth_constraints(self, x, inside=True):
        """The complement is the open box: ``lo_i - x_i < 0`` and ``x_i - hi_i < 0``."""
        return [] if inside else _bound_rows(x, self.box.lo, self.box.hi)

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
        with np.errstate(over="ignore"):     # a huge ball (built in Python): r^2 = inf
            return np.sum((X - self.center) ** 2, axis=1) <= np.float64(self.radius) ** 2

    def classify(self, lo, hi):
        lo, hi = _as_boxes(lo, hi)
        d = iv.sq(iv.sub((lo, hi), iv.const(self.center)))
        s = (d[0][:, 0], d[1][:, 0])
        for i in range(1, lo.shape[1]):
            s = iv.add(s, (d[0][:, i], d[1][:, i]))
        r2 = iv.sq(iv.const(np.float64(self.radius)))
        return s[1] <= r2[0], s[0] > r2[1]

    def classify_rigorous(self, lo, hi):
        """``sum (x_i - c_i)^2`` against ``r^2`` in arb (``rg.sq``: a square is ``>= 0`` even
        where ``x_i - c_i`` straddles 0; arb's ``**`` of a ball gives a negative lower end)."""
        rg = _rg()
        d = rg.const(0.0)
        for a, b, c in zip(lo, hi, self.center):
            d = d + rg.sq(rg.to_arb(a, b) - rg.const(c))
        r2 = rg.const(self.radius) ** 2
        return bool(d <= r2), bool(d > r2)

    def formula(self, x):
        with np.errstate(over="ignore"):
            return ("le", ca.sumsqr(x - ca.DM(self.center)) - float(np.float64(self.radius) ** 2))

    def smooth_constraints(self, x, inside=True):
        """``|x - c|^2 - R_up <= 0`` inside and ``R_down - |x - c|^2 < 0`` on the complement,
        with doubles ``R_down <= r^2 <= R_up`` (``r^2`` itself may not be a double)."""
        if not (np.all(np.isfinite(self.center)) and np.isfinite(self.radius)):
            return []
        r2 = Fraction(float(self.radius)) ** 2
        near = float(r2)
        down = near if Fraction(near) <= r2 else float(np.nextafter(near, -np.inf))
        up = near if Fraction(near) >= r2 else float(np.nextafter(near, np.inf))
        d = ca.sumsqr(x - ca.DM(self.center))
        return [d - up] if inside else [down - d]

    def bounding_box(self):
        return self.center - self.radius, self.center + self.radius

    def enclosure(self, n):
        if not (np.all(np.isfinite(self.center)) and np.isfinite(self.radius)):
            return None
        return _ball_box(np.asarray(self.center, float), float(self.radius))

    def describe(self, states):
        center = ", ".join(f"{float(c):.6g}" for c in self.center)
        return f"ball center [{center}] radius {float(self.radius):.6g}"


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

    def _compiled(self):
        if not self._program:
            self._program.append(compile_function(self.g))
        return self._program[0]

    def classify(self, lo, hi):
        lo, hi = _as_boxes(lo, hi)
        glo, ghi = self._compiled().interval([lo.T], [hi.T])[0]
        strict = np.array(self.strict)[:, None]
        inside = np.all(np.where(strict, ghi < 0, ghi <= 0), axis=0)
        outside = np.any(np.where(strict, glo >= 0, glo > 0), axis=0)
        return inside, outside

    def classify_rigorous(self, lo, hi):
        """Each ``g_k`` as an arb ball over the box (:meth:`Program.rigorous`)."""
        g = self._compiled().rigorous([list(zip(lo, hi))])[0]
        inside = all((gk < 0) if strict else (gk <= 0) for gk, strict in zip(g, self.strict))
        outside = any((gk >= 0) if strict else (gk > 0) for gk, strict in zip(g, self.strict))
        return inside, outside

    def smooth_constraints(self, x, inside=True):
        """Inside: every ``g_k`` (``g_k <= 0`` or ``< 0``); the complement of one relation
        ``g <= 0`` (``< 0``) is ``-g < 0`` (``<= 0``); of several, a union (none given)."""
        gx = self.g(x)
        if inside:
            return [gx[k] for k in range(len(self.strict))]
        return [-gx[0]] if len(self.strict) == 1 else []

    def enclosure(self, n):
        lo, hi = _inequality_box(self, n)
        return (lo, hi) if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) else None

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

    def classify_rigorous(self, lo, hi):
        parts = [m.classify_rigorous(lo, hi) for m in self.members]
        return any(p[0] for p in parts), all(p[1] for p in parts)

    def smooth_constraints(self, x, inside=True):
        """The complement of a union is the intersection of the complements (all their
        constraints); inside, only a union of one member has constraints."""
        if inside:
            return self.members[0].smooth_constraints(x, True) if len(self.members) == 1 else []
        return [c for m in self.members for c in m.smooth_constraints(x, False)]

    def formula(self, x):
        return ("or", [m.formula(x) for m in self.members])

    def bounding_box(self):
        boxes = [m.bounding_box() for m in self.members]
        if any(b is None for b in boxes):
            return None
        return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))

    def enclosure(self, n):
        boxes = [m.enclosure(n) for m in self.members]
        if any(b is None for b in boxes):
            return None
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def describe(self, states):
        return "union of " + "; ".join(m.describe(states) for m in self.members)


def _bound_rows(x: ca.SX, lo: np.ndarray, hi: np.ndarray) -> list[ca.SX]:
    """``lo_i - x_i`` and ``x_i - hi_i`` for the finite bounds (each ``<= 0`` in the box)."""
    rows = []
    for i in range(lo.size):
        if np.isfinite(lo[i]):
            rows.append(float(lo[i]) - x[i])
        if np.isfinite(hi[i]):
            rows.append(x[i] - float(hi[i]))
    return rows


# -- enclosures: finite boxes around a set, for the relation searches ------------------------
def _ball_box(center: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``[c - r, c + r]`` rounded outward only where the double result is not exact."""
    lo, hi = center - radius, center + radius
    for i, c in enumerate(center):
        exact_lo, exact_hi = Fraction(c) - Fraction(radius), Fraction(c) + Fraction(radius)
        if Fraction(lo[i]) > exact_lo:
            lo[i] = np.nextafter(lo[i], -np.inf)
        if Fraction(hi[i]) < exact_hi:
            hi[i] = np.nextafter(hi[i], np.inf)
    return lo, hi


def _row_bound(expr: ca.SX, xs: ca.SX) -> tuple[int, str, float] | None:
    """``(i, "hi"|"lo", c)`` when the row ``expr <= 0`` reads ``x_i <= c`` or ``x_i >= c``
    exactly (the SX is ``x_i``, ``x_i - c``, ``c - x_i``, ``x_i + c`` or ``c + x_i``)."""
    def state(e):
        for i in range(xs.numel()):
            if ca.is_equal(e, xs[i]):
                return i
        return None
    i = state(expr)
    if i is not None:
        return i, "hi", 0.0
    if not (expr.is_op(ca.OP_SUB) or expr.is_op(ca.OP_ADD)):
        return None
    a, b = expr.dep(0), expr.dep(1)
    ia, ib = state(a), state(b)
    if ia is not None and b.is_constant():
        c = float(b)
        return (ia, "hi", c) if expr.is_op(ca.OP_SUB) else (ia, "hi", -c)
    if ib is not None and a.is_constant():
        c = float(a)
        return (ib, "lo", c) if expr.is_op(ca.OP_SUB) else (ib, "hi", -c)
    return None


def _inequality_box(s: Inequalities, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The box given by the set's own bound rows (infinite where a state has none)."""
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    xs = ca.SX.sym("x", n)
    g = s.g(xs)
    for k in range(g.numel()):
        b = _row_bound(g[k], xs)
        if b is None:
            continue
        i, side, c = b
        if side == "hi":
            hi[i] = min(hi[i], c)
        else:
            lo[i] = max(lo[i], c)
    return lo, hi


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

    def classify_rigorous(self, lo, hi):
        """The same atom tests on arb balls of every ``g_k`` (:meth:`Program.rigorous`)."""
        if not self._program:
            self._program.append(compile_function(self.g))
        g = self._program[0].rigorous([list(zip(lo, hi))])[0]
        ins = [gk <= 0 if kd == "le" else gk < 0 if kd == "lt" else gk == 0
               for gk, kd in zip(g, self.kinds)]
        outs = [gk > 0 if kd == "le" else gk >= 0 if kd == "lt" else (gk > 0) or (gk < 0)
                for gk, kd in zip(g, self.kinds)]
        inside, outside = self._combine(self.tree, np.array(ins), np.array(outs))
        return bool(inside), bool(outside)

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
