"""The barrier conditions of a candidate ``(W, l)`` as queries (conditions (a)-(d) below).

With ``L = {W <= l}``, the conditions are

* (a) ``W(x) < l`` on ``X0`` (paper query (5)), :func:`initial_query`;
* (b) ``W(x) > l`` on ``U ∩ domain`` (paper query (6)) and
  (c) ``W(x) > l`` on the faces of the domain box, :func:`unsafe_query` (one query over the
  faces when ``U`` is the outside of a box containing the domain, else two);
* (d) ``grad W(x) · f(x) < 0`` on ``{W = l}`` inside ``domain \\ (X0 ∪ U)``, checked as
  ``grad W · f < -gamma`` either there (``lie_region = "level_set"``) or on the whole of
  ``domain \\ (X0 ∪ U)`` (paper query (4), which implies it), :func:`lie_query`.

Together they keep every trajectory from ``X0`` inside ``L ∩ domain``, so none reaches ``U``.
:func:`lie_condition` and :func:`level_conditions` build them from a closed loop, a template
and its coefficients; :mod:`symbarrier.conditions.from_certificate` builds them from a
certificate file.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..system.closed_loop import ClosedLoop
from ..system.relations import enclosure
from ..system.sets import Box, OutsideBox, StateSet
from ..template.basis import Template
from .query import Query


def lie_query(x: ca.SX, lie_sx: ca.SX, gamma: float, domain: Box, initial: StateSet,
              unsafe: StateSet, band_sx: ca.SX | None = None, factor=None,
              u: ca.SX | None = None, lie_xu_sx: ca.SX | None = None) -> Query:
    """(d), paper query (4): ``grad W(x) . f(x) + gamma < 0`` on ``domain \\ (X0 ∪ U)``;
    with ``band_sx = W - l`` only on ``{W = l}`` there.  ``factor``/``u``/``lie_xu_sx``
    optionally give the same Lie derivative with the network kept apart."""
    where = "domain \\ (X0 ∪ U)" + (" ∩ {W = l}" if band_sx is not None else "")
    return Query("lie", x, lie_sx + gamma, ((domain.lo, domain.hi),), (),
                 (initial, unsafe), band_sx, f"grad W · f + gamma < 0 on {where}",
                 factor, u, None if lie_xu_sx is None else lie_xu_sx + gamma)


def initial_query(x: ca.SX, w_sx: ca.SX, level: float, domain: Box,
                  initial: StateSet) -> Query:
    """(a), paper query (5): ``W(x) - l < 0`` on all of ``X0``: the search box is a sure
    enclosure of ``X0``, not clipped to the domain (only an ``X0`` without a known
    enclosure uses the domain box; such an ``X0`` is refused by the precheck and recheck)."""
    lo, hi = enclosure(initial, domain.lo.size) or (domain.lo, domain.hi)
    return Query("initial", x, w_sx - level, ((lo, hi),), (initial,), (), None,
                 "W - l < 0 on X0")


def unsafe_query(x: ca.SX, w_sx: ca.SX, level: float, domain: Box,
                 unsafe: StateSet) -> tuple[Query, ...]:
    """(b), paper query (6), and (c): ``l - W(x) < 0`` on ``U ∩ domain`` and on the faces of
    the domain box.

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


def lie_condition(loop: ClosedLoop, template: Template, c: np.ndarray, gamma: float,
                  level: float | None = None, region: str = "domain") -> Query:
    """(d) for ``W = c · phi``: ``grad W . f < -gamma`` on ``domain \\ (X0 ∪ U)``
    (``region="domain"``) or only on ``{W = l}`` there (``region="level_set"``)."""
    spec = loop.spec
    band = None
    if region == "level_set":
        band = template.w_sx(c) - level
    factor = None
    if spec.controller.network is not None:   # bound the network in matrix form
        factor = loop.network_factor()
    return lie_query(loop.x, template.lie_sx(c), gamma, spec.domain, spec.initial,
                     spec.unsafe, band, factor, template.u, template.lie_xu_sx(c))


def level_conditions(loop: ClosedLoop, template: Template, c: np.ndarray,
                     level: float) -> tuple[Query, ...]:
    """(a) ``W < l`` on ``X0``; (b)+(c) ``W > l`` on ``U ∩ domain`` and the domain faces,
    for ``W = c · phi``."""
    spec, w = loop.spec, template.w_sx(c)
    return (initial_query(loop.x, w, level, spec.domain, spec.initial),
            *unsafe_query(loop.x, w, level, spec.domain, spec.unsafe))


def w_function(template: Template, c: np.ndarray) -> ca.Function:
    """``x -> W(x) = sum_i c_i phi_i(x)`` as a CasADi Function."""
    return ca.Function("W", [template.x], [template.w_sx(c)], ["x"], ["W"])
