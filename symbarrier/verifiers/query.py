"""Queries: "for every x in the region, goal(x) < 0", and the three barrier conditions.

A region is the union of ``search`` boxes, intersected with every ``include`` set, minus
every ``exclude`` set, and (when ``band`` is given) restricted to ``band(x) = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..system.sets import Box, OutsideBox, StateSet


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


def lie_query(x: ca.SX, lie_sx: ca.SX, gamma: float, domain: Box, initial: StateSet,
              unsafe: StateSet, band_sx: ca.SX | None = None, factor=None,
              u: ca.SX | None = None, lie_xu_sx: ca.SX | None = None) -> Query:
    """Paper query (4): ``grad W(x) . f(x) < -gamma`` on ``domain \\ (X0 ∪ U)``;
    with ``band_sx = W - l`` only on ``{W = l}`` (condition (d)).  ``factor``/``u``/
    ``lie_xu_sx`` optionally give the same Lie derivative with the network kept apart."""
    where = "domain \\ (X0 ∪ U)" + (" ∩ {W = l}" if band_sx is not None else "")
    return Query("lie", x, lie_sx + gamma, ((domain.lo, domain.hi),), (),
                 (initial, unsafe), band_sx, f"grad W · f + gamma < 0 on {where}",
                 factor, u, None if lie_xu_sx is None else lie_xu_sx + gamma)


def initial_query(x: ca.SX, w_sx: ca.SX, level: float, domain: Box,
                  initial: StateSet) -> Query:
    """Paper query (5): ``W(x) - l < 0`` on all of ``X0``: the search box is a sure
    enclosure of ``X0``, not clipped to the domain (only an ``X0`` without a known
    enclosure uses the domain box; such an ``X0`` is refused by the precheck and recheck)."""
    from ..system.relations import enclosure
    lo, hi = enclosure(initial, domain.lo.size) or (domain.lo, domain.hi)
    return Query("initial", x, w_sx - level, ((lo, hi),), (initial,), (), None,
                 "W - l < 0 on X0")


def unsafe_query(x: ca.SX, w_sx: ca.SX, level: float, domain: Box,
                 unsafe: StateSet) -> tuple[Query, ...]:
    """Paper query (6) plus condition (c): ``l - W(x) < 0`` on ``U ∩ domain`` and on the
    faces of the domain box.

    When ``U`` is the outside of a box that contains the domain box, ``U ∩ domain`` lies in
    the faces, so one query over the ``2n`` faces is both checks.  Otherwise two queries are
    returned: ``unsafe`` (the domain box with ``U`` as an include constraint) and ``faces``.
    """
    faces = tuple(domain.faces())
    if (isinstance(unsafe, OutsideBox) and np.all(unsafe.box.lo <= domain.lo)
            and np.all(unsafe.box.hi >= domain.hi)):
        return (Query("unsafe", x, level - w_sx, faces, (), (), None,
                      "l - W < 0 on U ∩ domain (within the faces of the domain box)"),)
    return (Query("unsafe", x, level - w_sx, ((domain.lo, domain.hi),), (unsafe,), (), None,
                  "l - W < 0 on U ∩ domain"),
            Query("faces", x, level - w_sx, faces, (), (), None,
                  "l - W < 0 on the faces of the domain box"))
