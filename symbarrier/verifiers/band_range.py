"""A second-order range test for the band ``b(x) = W(x) - l``: prunes the boxes that cannot
meet the level set ``{b = 0}`` although the naive interval of ``b`` contains 0.

For a box ``B`` and a C^2 band (no op of the program may fail to be C^1 in ``B``,
:meth:`Program.interval_kinks`), Taylor's theorem gives on ``B``::

    b(x) <= b(c) + g(c) . d + sum_i lam_i / 2 d_i^2,       d = x - c,
    b(x) >= b(y) + g(y) . e - sum_i mu_i / 2 e_i^2,        e = x - y,

with ``lam_i >= lambda_max(S [b''](B) S) / s_i^2`` and ``mu_i >= lambda_max(-S [b''](B) S) /
s_i^2`` (:func:`~symbarrier.interval.quadratic.scaled_lambdas`), both maximised per
coordinate by :func:`~symbarrier.interval.quadratic.quadratic_bound` (the lower bound is
``-quadratic_bound`` of ``-b``).  The lower bound is expanded at ``y``, the float minimiser
of ``b``'s quadratic model on the box (:func:`~.second_order._newton` on the concave model of
``-b``): for a convex quadratic ``W`` (the linearisation candidates) the slope there points
into the box, so the bound is the exact minimum up to rounding, where the naive interval of
``x^T P x`` loses the correlations of the cross terms.  The upper bound is expanded at the
centre.  ``b > 0`` or ``b < 0`` on the whole box means the box misses the band.  The
re-check's arb twin is :mod:`.band_range_arb` (its hints: :meth:`BandRange.misses_at`).

Measured on the cart-pole's band Lie query (seed 0): the naive band interval keeps 47 597
of the 48 523 boxes the search pops, of which 15 195 cannot meet the band (exact float range:
12 880 with ``min W > l``, 2 315 with ``max W < l``); see ``docs/verifier.md``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import interval as iv
from ..conditions.query import Query
from ..graph.program import Program, compile_function
from ..interval._base import EPS, ru
from ..interval.quadratic import box_scales, lambda_upper, quadratic_bound, scaled_lambdas

#: coordinate-descent sweeps towards the band's minimiser on a box (only an expansion point)
SWEEPS = 12


class BandRange:
    """The range test of one query's band (module docstring); build with :meth:`of`."""

    def __init__(self, query: Query) -> None:
        x, n = query.x, query.n
        self.n = n
        H, g = ca.hessian(query.band_sx, x)
        Hv = ca.reshape(ca.densify(H), n * n, 1)
        self.program: Program = compile_function(ca.Function(
            "band_range", [x], [query.band_sx, g, Hv]))
        self.convex: tuple[np.ndarray, np.ndarray] | None = None
        #: the band's Hessian is structurally constant (it reads no ``x``)
        self.constant = ca.jacobian(Hv, x).nnz() == 0
        if self.constant:
            self.convex = self._constant_convex(query)

    def _constant_convex(self, query: Query):
        """``(P, |P|)`` (float centre, upper magnitudes) of the band's constant Hessian when it
        is certainly positive semidefinite (``lambda_max(-[P]) <= 0``, certified by
        :func:`lambda_upper`) and no op of the band may fail to be C^1 on the hull of the
        search boxes (a structurally constant Hessian could hide a ``fabs``), else ``None``."""
        n = self.n
        lo = np.min([a for a, _ in query.search], axis=0)
        hi = np.max([b for _, b in query.search], axis=0)
        (_, _, (hlo, hhi)), kink = self.program.interval_kinks([lo[:, None]], [hi[:, None]])
        Hlo, Hhi = hlo[:, 0].reshape(1, n, n), hhi[:, 0].reshape(1, n, n)
        if kink.any() or not (np.all(np.isfinite(Hlo)) and np.all(np.isfinite(Hhi))):
            return None
        with np.errstate(all="ignore"):
            psd = lambda_upper(-Hhi, -Hlo)[0] <= 0
        if not psd:
            return None
        return 0.5 * (Hlo[0] + Hhi[0]), np.maximum(np.abs(Hlo[0]), np.abs(Hhi[0]))

    @classmethod
    def of(cls, query: Query, min_states: int) -> BandRange | None:
        """The test for a query with a band and at least ``min_states`` states, else None."""
        if query.band_sx is None or query.n < max(min_states, 1):
            return None
        return cls(query)

    def misses(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """``(B,)``: True where the band is certainly nonzero on the whole box ``[lo, hi]``
        (``B ∩ {b = 0}`` is empty); False where it may meet it or the test does not apply."""
        return self.misses_at(lo, hi)[0]

    def misses_at(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(misses, y)``: :meth:`misses` and the expansion points ``y`` ``(B, n)`` of the
        lower bound (in the boxes; the hints of the arb twin, :mod:`.band_range_arb`)."""
        if self.convex is not None:
            return self._misses_convex(lo, hi)
        from .second_order import _newton
        B, n = lo.shape
        c = 0.5 * (lo + hi)
        outs, kink = self.program.interval_kinks([np.concatenate([lo, c]).T],
                                                 [np.concatenate([hi, c]).T])
        (vlo, vhi), (glo, ghi), (hlo, hhi) = outs
        H = (hlo[:, :B].T.reshape(B, n, n), hhi[:, :B].T.reshape(B, n, n))
        g = (glo[:, B:].T, ghi[:, B:].T)
        s = box_scales(lo, hi)
        with np.errstate(all="ignore"):
            upper = quadratic_bound(vhi[0, B:], g[0], g[1], lo, hi, c, scaled_lambdas(*H, s))
            negH = iv.neg(H)
            mu = scaled_lambdas(*negH, s)
            y = _newton(iv.neg(g), negH, lo, hi, c)
            y = np.where(np.all(np.isfinite(y), axis=1)[:, None], np.clip(y, lo, hi), c)
            (ylo, yhi), (gylo, gyhi), _ = self.program.interval([y.T], [y.T])
            # -b(x) <= -b(y) + (-g(y)) . e + sum mu_i / 2 e_i^2
            lower = -quadratic_bound(-ylo[0], -gyhi.T, -gylo.T, lo, hi, y, mu)
        bad = kink.reshape(-1, B).any(axis=0)
        return ~bad & ((lower > 0) | (upper < 0)), y

    def _misses_convex(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`misses` for a band with a constant positive semidefinite Hessian ``P``:
        ``b(x) = b(c) + g(c) . d + d^T P d / 2 <= b(c) + |g(c)| . r + r^T |P| r / 2`` with
        ``|d| <= r``, and by convexity ``b(x) >= b(y) + g(y) . (x - y)`` at the float minimiser
        ``y`` of ``b`` on the box (projected coordinate descent), minimised over the box."""
        P, Pabs = self.convex
        B, n = lo.shape
        c = 0.5 * (lo + hi)
        with np.errstate(all="ignore"):
            r = np.maximum(iv.sub(iv.const(hi), iv.const(c))[1],
                           -iv.sub(iv.const(lo), iv.const(c))[0])        # |d_i| <= r_i
            # y: minimiser of the model b(c) + gc . d + d^T P d / 2 on the box (float)
            (_, vc), (gclo, gchi), _ = self.program.interval([c.T], [c.T])
            gc = 0.5 * (gclo.T + gchi.T)
            y, diag = c.copy(), np.where(np.diag(P) > 0, np.diag(P), 1.0)
            for _ in range(SWEEPS):
                for i in range(n):
                    slope = gc[:, i] + (y - c) @ P[i]
                    y[:, i] = np.clip(y[:, i] - slope / diag[i], lo[:, i], hi[:, i])
            y = np.where(np.all(np.isfinite(y), axis=1)[:, None], y, c)
            (ylo, _), (gylo, gyhi), _ = self.program.interval([y.T], [y.T])
            e = (iv.sub(iv.const(lo), iv.const(y))[0], iv.sub(iv.const(hi), iv.const(y))[1])
            lin = iv.mul((gylo.T, gyhi.T), e)                  # g(y)_i (x_i - y_i) over the box
            quad = np.sum(iv.mul(iv.mul(iv.const(Pabs), (r[:, :, None], r[:, :, None])),
                                 (r[:, None, :], r[:, None, :]))[1], axis=(1, 2))
            grow = iv.mul(iv.fabs((gclo.T, gchi.T)), (r, r))[1]
            lower, upper = (ylo[0], ylo[0]), (vc[0], vc[0])
            for i in range(n):
                lower = iv.add(lower, (lin[0][:, i], lin[0][:, i]))
                upper = iv.add(upper, (grow[:, i], grow[:, i]))
            # the float sum of the n^2 nonnegative terms errs by at most (n^2 - 1) u of it
            half = ru(0.5 * ru(quad * (1.0 + 2.0 * n * n * EPS)))
            upper = iv.add(upper, (half, half))[1]
            lower = lower[0]
        miss = (np.nan_to_num(lower, nan=-np.inf) > 0) | (np.nan_to_num(upper, nan=np.inf) < 0)
        return miss, y
