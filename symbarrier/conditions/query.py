"""Queries: "for every x in the region, goal(x) < 0", and their region tests.

A region is the union of ``search`` boxes, intersected with every ``include`` set, minus
every ``exclude`` set, and (when ``band`` is given) restricted to ``band(x) = 0``.

The point tests of the region are written here once (:meth:`Query.in_search`,
:meth:`Query.in_sets`, :meth:`Query.on_band`, :meth:`Query.in_region`) with the float check
of a witness (:meth:`Query.violations`), and so is the float box test of the sets
(:meth:`Query.may_meet_sets`).  The builders of the barrier conditions are in
:mod:`symbarrier.conditions.barrier`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..system.sets import StateSet


def near_band(b: np.ndarray, g: np.ndarray, X: np.ndarray, tol: float) -> np.ndarray:
    """``|band(x)| <= tol (1 + |x|_inf) |grad band(x)|_2`` with finite values: the Newton step
    to ``{band = 0}`` is shorter than ``tol (1 + |x|_inf)``.  A distance in ``x``, so it does
    not depend on the scale of ``W`` (an absolute ``|band| <= tol`` calls ``x = 0`` "on the
    level set" of ``W = 1e-300 |x|^2``, ``l = 1e-300``)."""
    scale = tol * (1.0 + np.max(np.abs(np.where(np.isfinite(X), X, 0.0)), axis=1))
    with np.errstate(all="ignore"):
        m = np.max(np.abs(g), axis=1)               # |g|_2 without over- or underflow
        norm = m * np.sqrt(np.sum((g / np.where(m > 0, m, 1.0)[:, None]) ** 2, axis=1))
        ok = np.isfinite(b) & np.isfinite(norm) & np.all(np.isfinite(X), axis=1)
        return ok & (np.abs(b) <= scale * norm)


@dataclass(frozen=True, eq=False)
class Query:
    """Prove ``goal(x) < 0`` for every ``x`` in the region (see module docstring)."""

    name: str
    x: ca.SX
    goal_sx: ca.SX
    search: tuple[tuple[np.ndarray, np.ndarray], ...]
    include: tuple[StateSet, ...] = ()
    exclude: tuple[StateSet, ...] = ()
    band_sx: ca.SX | None = None
    math: str = ""
    #: optional structure: ``goal(x) = goal_xu(x, u(x))`` with the network ``u`` kept as
    #: matrices (see :mod:`symbarrier.system.enclosures`); ``goal_sx`` stays the truth
    factor: object | None = None
    u: ca.SX | None = None
    goal_xu_sx: ca.SX | None = None

    @property
    def n(self) -> int:
        return int(self.x.numel())

    def goal(self) -> ca.Function:
        return ca.Function(f"{self.name}_goal", [self.x], [self.goal_sx], ["x"], ["goal"])

    def goal_and_gradient(self) -> ca.Function:
        """``x -> (goal, d goal/dx)``; forward-mode derivatives keep network sums balanced."""
        n = self.n
        grads = [ca.jtimes(self.goal_sx, self.x, ca.DM.eye(n)[:, i]) for i in range(n)]
        return ca.Function(f"{self.name}_goal_grad", [self.x],
                           [self.goal_sx, ca.vertcat(*grads)], ["x"], ["goal", "grad"])

    def goal_xu(self) -> ca.Function:
        return ca.Function(f"{self.name}_goal_xu", [self.x, self.u], [self.goal_xu_sx],
                           ["x", "u"], ["goal"])

    def goal_and_gradient_factored(self) -> ca.Function:
        """``(x, u, Ju) -> (goal, d goal/dx)`` with the total derivative
        ``d goal/dx_i = ∂goal/∂x_i + sum_k ∂goal/∂u_k Ju[k, i]`` (``Ju`` stands for du/dx)."""
        n, m = self.n, int(self.u.numel())
        Ju = ca.SX.sym("Ju", m, n)
        gx = ca.gradient(self.goal_xu_sx, self.x)
        gu = ca.gradient(self.goal_xu_sx, self.u)
        total = gx + ca.mtimes(Ju.T, gu)
        return ca.Function(f"{self.name}_goal_grad_xu", [self.x, self.u, Ju],
                           [self.goal_xu_sx, total], ["x", "u", "Ju"], ["goal", "grad"])

    def band(self) -> ca.Function | None:
        if self.band_sx is None:
            return None
        return ca.Function(f"{self.name}_band", [self.x], [self.band_sx], ["x"], ["band"])

    def constraints(self) -> tuple[tuple[str, ca.SX], ...]:
        """Smooth ``(kind, c)`` with the region inside ``{c = 0}`` (``"eq"``: the band) or
        inside ``{c <= 0}`` (``"le"``: from the include sets and the complements of the
        exclude sets, :meth:`StateSet.smooth_constraints`).  Sound multipliers: any real
        ``tau`` for ``eq``, ``tau >= 0`` for ``le`` give ``goal - sum tau c >= goal`` on
        the region."""
        out: list[tuple[str, ca.SX]] = []
        if self.band_sx is not None:
            out.append(("eq", self.band_sx))
        for s in self.include:
            out.extend(("le", c) for c in s.smooth_constraints(self.x, True))
        for s in self.exclude:
            out.extend(("le", c) for c in s.smooth_constraints(self.x, False))
        return tuple(out)

    # -- the region, point by point (rows of an (N, n) array) and box by box --------------
    def in_search(self, X: np.ndarray) -> np.ndarray:
        """``x ∈ ⋃ search``: ``lo <= x <= hi`` in every coordinate for some search box."""
        X = np.atleast_2d(np.asarray(X, float))
        ok = np.zeros(len(X), bool)
        for lo, hi in self.search:
            ok |= np.all((X >= lo) & (X <= hi), axis=1)
        return ok

    def in_sets(self, X: np.ndarray) -> np.ndarray:
        """``x ∈ ⋂ include`` and ``x ∉ ⋃ exclude`` (the search boxes are not tested)."""
        X = np.atleast_2d(np.asarray(X, float))
        ok = np.ones(len(X), bool)
        for s in self.include:
            ok &= s.contains(X)
        for s in self.exclude:
            ok &= ~s.contains(X)
        return ok

    def on_band(self, X: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Points within ``tol (1 + max_i |x_i|)`` of the band, to first order (all true when
        the query has no band): :func:`near_band`."""
        X = np.atleast_2d(np.asarray(X, float))
        if self.band_sx is None or not len(X):
            return np.ones(len(X), bool)
        f = ca.Function(f"{self.name}_band_grad", [self.x],
                        [self.band_sx, ca.gradient(self.band_sx, self.x)])
        b, g = f(X.T)
        return near_band(np.asarray(b).reshape(-1), np.asarray(g).reshape(self.n, -1).T, X, tol)

    def in_region(self, X: np.ndarray, band_tol: float = 1e-9) -> np.ndarray:
        """Points of ``X`` in the region, by floating-point evaluation: in a search box, in
        the sets (:meth:`in_sets`) and, on a band, within ``band_tol`` of it (:meth:`on_band`)."""
        X = np.atleast_2d(np.asarray(X, float))
        return self.in_search(X) & self.in_sets(X) & self.on_band(X, band_tol)

    def violations(self, X: np.ndarray,
                   band_tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """``(mask, goal)``: which points of ``X`` are in the region with ``goal >= 0`` (or
        NaN), and the goal at every point, in floating point."""
        X = np.atleast_2d(np.asarray(X, float))
        g = np.asarray(self.goal()(X.T)).reshape(-1) if len(X) else np.zeros(0)
        return self.in_region(X, band_tol) & ~(g < 0), g

    def may_meet_sets(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Per box ``[lo_k, hi_k]`` (rows): ``False`` when the box certainly misses an
        ``include`` set or lies certainly inside an ``exclude`` set (float classification
        by :meth:`StateSet.classify`); ``True`` when it may meet ``⋂ include \\ ⋃ exclude``."""
        keep = np.ones(len(lo), bool)
        for s in self.include:
            keep &= ~s.classify(lo, hi)[1]
        for s in self.exclude:
            keep &= ~s.classify(lo, hi)[0]
        return keep
