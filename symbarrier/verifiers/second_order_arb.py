"""The second-order box test of :mod:`.second_order` in arb ball arithmetic (the re-check).

The same bound as the float path: for ``G = goal - sum_j tau_j c_j`` on a box ``B`` and an
expansion point ``x0`` in ``B``,

    G(x) <= G(x0) + G'(x0) . d + sum_i lam_i d_i^2 / 2,   d = x - x0,

with ``lam_i = lambda_max(S [G''](B) S) / s_i^2`` (``s``: the half widths).  Every quantity
is an arb ball: ``G(x0)`` and ``G'(x0)`` from the program at the point (the network's
value at the point by ``arb_mat`` products, its part of the gradient by the adjoint
:meth:`~symbarrier.system.enclosures_arb.NetworkArb.vjp`), ``[G''](B)`` from the program
over ``(B, U(B))`` and, in ``chain`` mode, the network's ``u, Ju`` over ``B`` and its
curvature ``sum_k g_uk u_k''`` (:func:`network_tape`, :func:`network_curvature`: each
output's second-order adjoint, ``arb_mat`` products for the sums over neurons).
``lambda_max`` is bounded by Weyl's inequality around a symmetric double matrix ``Hc`` (the
midpoints): ``lambda_max(H) <= mu + ||H - Hc||_F`` once an arb LDL^T shows ``mu I - Hc``
positive definite (``mu``: numpy's ``eigvalsh`` plus a margin, only a guess that arb checks).

What is a float hint and what decides: ``tau`` (the multipliers: any value is sound, only its
sign class matters, see :mod:`.multipliers`), the expansion point ``x0`` and ``mu`` come from
floats; the box is proved only when the arb bound is certainly negative.  The test needs
``G`` C^2 on ``B``: a box where a kink or jump of any op of the program (or of the network,
``split`` mode) may lie is not proved.

Speed (cart-pole Lie query, per box, one core): the first arb version took ~3 ms (endpoint
rules on every op, doubles in and out between the network and the program, the Hessian
recomputed for the second expansion point, ``tanh'`` and ``tanh''`` of wide balls by arb's
own ball arithmetic, which made the Hessian ~2.4x wider than the float one); this one takes
the fast rules of :mod:`symbarrier.interval._arb_fast`, only the program rows each part
needs (:class:`~symbarrier.graph.arb_eval.ArbEval`), and the box terms once per box.  On the
6-64-64-2 quadrotor's network the neuron-by-neuron Hessian recursion (21 upper-triangle
entries per neuron, ~9 000 endpoint products per box) took 10.7-12.3 ms per box; the adjoint
takes 2.4-2.8 ms with the same enclosure (total width ratio 1.000, at most 1.007, on 20 boxes
of h/4..h/32), and the re-check went from 130 to about 290 boxes per second.
"""

from __future__ import annotations

import numpy as np
from flint import arb, arb_mat

from ..graph.arb_eval import ArbEval
from ..interval import _arb_fast as fast
from ..interval import rigorous as rg
from ..interval.qp_bound import choose_shifts
from ..interval.quadratic import MARGINS, _ldl_positive_arb
from ..system.enclosures_arb import NetworkArb

#: above ``4 / (3 sqrt 3)``, the largest ``|tanh''|`` (at ``tanh = -+1/sqrt 3``)
_CRIT = 1 / arb(3).sqrt()
_TANH_DD_MAX = 4 / (3 * arb(3).sqrt())
_ZERO = arb(0)
#: Newton steps of the float shift search per box (one box at a time: numpy's fixed cost)
ARB_STEPS = 1


def _tanh_dd(t: arb) -> arb:
    """``tanh''(z) = h(t) = 2 t^3 - 2 t`` over the ball ``t = tanh(z)``: the hull of ``h`` at
    the ends, with ``-+4/(3 sqrt 3)`` where ``t = +-1/sqrt 3`` (where ``h`` turns) may lie in
    the ball (the extremes of ``h`` on an interval are at its ends or its turning points)."""
    if not t.is_finite():
        return arb(0, _TANH_DD_MAX.upper())
    lo, hi = t.lower(), t.upper()
    hl, hh = 2 * lo * lo * lo - 2 * lo, 2 * hi * hi * hi - 2 * hi
    bot, top = hl.lower().min(hh.lower()), hl.upper().max(hh.upper())
    if lo <= _CRIT.upper() and hi >= _CRIT.lower():
        bot = (-_TANH_DD_MAX).lower()
    if lo <= (-_CRIT).upper() and hi >= (-_CRIT).lower():
        top = _TANH_DD_MAX.upper()
    return bot.union(top)


#: activation -> ``act''`` from the ball of ``act(z)`` (``None``: zero)
SECOND = {"tanh": _tanh_dd, "linear": None}


def network_tape(net: NetworkArb, x: list):
    """``(u, Ju, tape, kink)`` over the balls ``x``: the network output and its Jacobian
    (lists ``u[k]``, ``Ju[k][i]``), the ``tape`` that :func:`network_curvature` reads (per
    layer: ``W^T``, ``Jz = dz/dx`` as an ``arb_mat``, the balls of ``act'(z)`` and
    ``act''(z)``, ``None`` for a linear layer), and ``kink``: a point where an op of the
    network inputs ``y(x)`` is not C^1 may lie in ``x`` (they must be affine in ``x``, zero
    Hessian, where it is False), from :meth:`.NetworkArb.forward`."""
    n = len(x)
    v, J, _, layers, kink = net.forward(x, kinks=True)
    tape = []
    for (_, _, act), WT, (Jz, rows, pairs) in zip(net.layers, net.transposed, layers):
        if act.name == "linear":               # act' = 1, act'' = 0
            tape.append((WT, (Jz, None), None, None))
            continue
        second = SECOND[act.name]
        d2 = None if second is None else [second(a) for a, _ in pairs]
        tape.append((WT, (Jz, rows), [d for _, d in pairs], d2))
    u, Ju = net.outputs(v, J, n)
    return u, Ju, tape, kink


def network_curvature(net: NetworkArb, tape: list, weights: list, n: int) -> list[list]:
    """``sum_k w_k u_k''`` over the box of the ``tape`` (:func:`network_tape`), ``n x n``
    balls, for balls ``w`` (``d goal/du`` over the box): ``sum_k w_k [u_k'']`` with each
    ``[u_k'']`` from :func:`_output_curvature`.  Each output's Hessian is enclosed on its
    own and the balls ``w_k`` enter only at the end: carried through the layers (one
    adjoint of ``w``), a ``w_k`` that straddles 0 met every sign of the cancelling
    weights, 1.5-5.9x wider on the cart-pole."""
    Cs = [_output_curvature(net, tape, k, n) for k in range(len(weights))]
    return [[sum((fast.mul(w, C[i][j]) for w, C in zip(weights, Cs)), _ZERO)
             for j in range(n)] for i in range(n)]


def _output_curvature(net: NetworkArb, tape: list, k: int, n: int) -> list[list]:
    """``u_k''`` over the box, by the second-order adjoint of ``u_k``: with ``abar_L =
    gain_k e_k``, ``zbar_l = act'(z_l) abar_l`` and ``abar_{l-1} = W_l^T zbar_l``,

        u_k'' = sum_l Jz_l^T diag(act''(z_l) abar_l) Jz_l

    (``d^2 a_l = act''(z_l) Jz_l Jz_l^T + act'(z_l) W_l d^2 a_{l-1}`` row by row; the inputs
    ``y(x)`` are affine).  ``Jz^T M`` is an ``arb_mat`` product; the rows of ``M`` are arb's
    ball products (as tight as the endpoint rule here, measured on the benchmarks)."""
    og = net.out_gain
    abar = [og[j] if j == k else _ZERO for j in range(len(og))]
    H = None
    for WT, (Jz, rows), d1, d2 in reversed(tape):
        if d1 is not None:
            if d2 is not None:
                M = arb_mat([[c * e for e in row] for c, row in
                             zip((s * a for s, a in zip(d2, abar)), rows)])
                term = Jz.transpose() * M
                H = term if H is None else H + term
            abar = [d * a for d, a in zip(d1, abar)]
        abar = (WT * arb_mat([[a] for a in abar])).entries()
    return [[_ZERO] * n for _ in range(n)] if H is None else H.tolist()


class SecondOrderArb:
    """The arb form of one :class:`~.second_order.SecondOrder` test (module docstring)."""

    def __init__(self, test) -> None:
        self.t = test
        self.net = NetworkArb(test.factor) if test.factor is not None else None
        self._evals: dict = {}

    # -- program slices ------------------------------------------------------------------
    def _eval(self, key: str) -> ArbEval:
        """The program evaluators: ``box`` (the Hessians, with the kink tests of every
        output), ``gu`` (split mode: ``d goal/du`` over ``(B, U(B))``, kink tests), ``point``
        (values and gradients)."""
        t = self.t
        if (key, t.mode) not in self._evals:      # the outputs depend on the mode
            cons = [t.head + 3 * j for j in range(len(t.kinds))]
            if key == "box":
                outs = [2] + ([3, 4, 5] if t.mode == "chain" else []) + [k + 2 for k in cons]
                ev = ArbEval.of(t.program, outs, checks="kinks")
            elif key == "gu":
                ev = ArbEval.of(t.program, [3], checks="kinks")
            else:
                outs = [0, 1] + ([3] if t.mode == "chain" else []) \
                    + [i for k in cons for i in (k, k + 1)]
                ev = ArbEval.of(t.program, outs)
            self._evals[(key, t.mode)] = ev
        return self._evals[(key, t.mode)]

    def box_terms(self, lo: np.ndarray, hi: np.ndarray):
        """The box part of the test: ``(box, H, cons_H, network data)`` or ``None`` when a
        kink or jump may lie in the box.  Chain mode: ``H`` is the total Hessian of the goal
        (``g_xx + g_xu Ju + (g_xu Ju)^T + Ju^T g_uu Ju + sum_k g_uk Tu_k``, upper triangle
        mirrored); split mode: ``g_xx`` at fixed ``u(x0)`` is left to :meth:`bound`."""
        self._mode = mode = self.t.mode
        n = self.t.n
        box = [rg.to_arb(a, b) for a, b in zip(lo, hi)]
        if mode == "plain":
            outs, bad = self._eval("box")([box])
            if bad:
                return None
            return box, _square(outs[0], n), [_square(o, n) for o in outs[1:]], None
        if mode == "split":
            U, Ju, jump = self.net.enclose_balls(box)
            gu, bad = self._eval("gu")([box, U])
            return None if (jump or bad) else (box, None, None, (gu[0], Ju))
        U, Ju, tape, y_kink = network_tape(self.net, box)
        outs, bad = self._eval("box")([box, U])
        if bad or y_kink:
            return None
        (gxx, gu, gxu, guu), cons = outs[:4], outs[4:]
        m = len(U)
        H = _square(gxx, n)
        C = network_curvature(self.net, tape, gu, n)        # sum_k g_uk Tu_k
        for i in range(n):
            for j in range(i, n):
                h = H[i][j] + C[i][j]
                for k in range(m):
                    h = h + fast.mul(gxu[i + n * k], Ju[k][j]) \
                        + fast.mul(gxu[j + n * k], Ju[k][i])
                    for q in range(m):
                        h = h + fast.mul(guu[k + m * q], fast.mul(Ju[k][i], Ju[q][j]))
                H[i][j] = H[j][i] = h
        return box, H, [_square(o, n) for o in cons], None

    def bound(self, terms, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray, tau,
              shifts=None) -> arb:
        """The arb upper bound of ``G`` on the box expanded at the double point ``x0`` (in
        the box), from :meth:`box_terms`; a non-finite ball where the test does not apply.
        ``shifts``: a float hint for the dual bound (:func:`qp_bound_arb`)."""
        n, nc = self.t.n, len(self.t.kinds)
        box, H, cons_H, extra = terms
        p = [arb(float(v)) for v in x0]
        mode = self._mode
        if mode == "plain":
            outs, _ = self._eval("point")([p])
        elif mode == "chain":
            up, tape = self.net.value_tape(p)
            outs, _ = self._eval("point")([p, up])
        else:                       # split: second order in x at fixed u(x0), H taken there
            up, _, _ = self.net.enclose_balls(p, jacobian=False)
            hb, bad = self._eval("box")([box, up])
            if bad:
                return arb("nan")
            H, cons_H = _square(hb[0], n), [_square(o, n) for o in hb[1:]]
            outs, _ = self._eval("point")([p, up])
        value, grad = outs[0][0], list(outs[1])
        if mode == "chain":         # + u'(x0)^T d goal/du (x0), by the adjoint
            grad = [g + e for g, e in zip(grad, self.net.vjp(tape, outs[2]))]
        elif mode == "split":       # the network's slope over the box (Lebourg)
            gu, Ju = extra
            grad = [grad[i] + sum((fast.mul(gu[k], Ju[k][i]) for k in range(len(gu))),
                                  arb(0)) for i in range(n)]
        cons = outs[-2 * nc:] if nc else []
        H = [row[:] for row in H]
        for j in range(nc):
            t = arb(float(tau[j]))
            value = value - t * cons[2 * j][0]
            grad = [g - t * c for g, c in zip(grad, cons[2 * j + 1])]
            cH = cons_H[j]
            for i in range(n):
                for q in range(n):
                    H[i][q] = H[i][q] - t * cH[i][q]
        if not (value.is_finite() and all(g.is_finite() for g in grad)):
            return arb("nan")
        lam = scaled_lambdas(H, lo, hi)
        ub = arb("nan") if lam is None else quadratic_bound(value, grad, lo, hi, x0, lam)
        if ub < 0:
            return ub
        dual = qp_bound_arb(value, grad, H, lo, hi, x0, shifts)
        return dual if (dual < 0 or not ub.is_finite()) else ub

    def proves(self, lo: np.ndarray, hi: np.ndarray, points, tau) -> bool:
        """Whether the bound is certainly negative at one of the expansion ``points``
        (``(x0, shifts)`` pairs: a point and the float dual shifts there, or ``None``).

        ``tau`` is a float hint and is not trusted: ``G = goal - sum_j tau_j c_j >= goal`` on
        the region needs ``tau_j >= 0`` for every ``c_j <= 0`` ("le") constraint (any real
        for the band, "eq"), so a hint of the wrong shape, not finite, or negative on an
        "le" constraint proves nothing."""
        tau = self._trusted(tau)
        if tau is None or not points:
            return False
        terms = self.box_terms(lo, hi)
        if terms is None:
            return False
        return any(_in_box(x0, lo, hi) and bool(self.bound(terms, lo, hi, x0, tau, D) < 0)
                   for x0, D in points)

    def _trusted(self, tau):
        """``tau`` as a float vector, or ``None`` for a hint of the wrong shape, not finite,
        or negative on an "le" constraint (:meth:`proves`)."""
        tau = np.asarray(tau, float).reshape(-1)
        kinds = self.t.kinds
        if (len(tau) != len(kinds) or not np.all(np.isfinite(tau))
                or any(k != "eq" and not v >= 0 for k, v in zip(kinds, tau))):
            return None
        return tau

    def proves_third(self, lo: np.ndarray, hi: np.ndarray, tau) -> bool:
        """The third-order form in arb (:meth:`.SecondOrder.third_bound`): ``G <= max over
        the box of G(c) + G'(c) d + d^T G''(c) d / 2`` (the point Hessian at the centre ``c``,
        :meth:`bound` on the box with the terms of the point) ``+ R3``
        (:meth:`.ThirdOrder.remainder_arb`, which checks the box for kinks)."""
        tau = self._trusted(tau)
        third = self.t.third()
        if tau is None or third is None:
            return False
        c = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
        terms = self.box_terms(c, c)
        if terms is None:
            return False
        total = self.bound(terms, lo, hi, c, tau) + third.remainder_arb(lo, hi, c, tau)
        return bool(total < 0)


def _in_box(x0, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the expansion point hint ``x0`` is a finite point of the box (Taylor's
    expansion is valid on the box only around a point of it; found by review: a point
    outside proved a box where ``x0^3 - 0.5`` reaches 0.5)."""
    x0 = np.asarray(x0, float).reshape(-1)
    return x0.shape == np.shape(lo) and bool(np.all((lo <= x0) & (x0 <= hi)))


def _square(flat: list, n: int) -> list[list]:
    return [list(flat[i * n:(i + 1) * n]) for i in range(n)]


def _symmetric(H: list[list]) -> list[list] | None:
    """The ball matrix ``H`` met with its transpose (both enclose the same symmetric
    Hessian), or ``None`` when an entry is not finite or the two do not overlap."""
    n = len(H)
    S = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            e = H[i][j]
            if j != i:
                if not e.overlaps(H[j][i]):
                    return None
                e = e.intersection(H[j][i])
            if not e.is_finite():
                return None
            S[i][j] = S[j][i] = e
    return S


def scaled_lambdas(H: list[list], lo: np.ndarray, hi: np.ndarray) -> list[arb] | None:
    """Exact arbs ``lam_i`` with ``d^T H' d <= sum_i lam_i d_i^2`` for every symmetric ``H'``
    in the ball matrix ``H`` (``None`` when not certified): with ``S = diag(s)`` (the half
    widths), ``lam_s >= lambda_max(S H' S)`` by Weyl around the double midpoint ``Hc``,
    ``lam_i = lam_s / s_i^2``."""
    n = len(H)
    w = 0.5 * (np.asarray(hi, float) - np.asarray(lo, float))
    s = [arb(float(v)) if v > 0 else arb(1) for v in w]
    sym = _symmetric(H)
    if sym is None:
        return None
    Hc = np.empty((n, n))
    E = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            e = sym[i][j] * s[i] * s[j]
            if not e.is_finite():
                return None
            Hc[i, j] = Hc[j, i] = float(e.mid())
            E[i][j] = E[j][i] = e
    fro2 = arb(0)
    for i in range(n):
        for j in range(n):
            r = (E[i][j] - arb(Hc[i, j])).abs_upper()
            fro2 = fro2 + r * r
    mu = _certified_mu(Hc)
    if mu is None:
        return None
    lam = (mu + fro2.sqrt()).upper()
    return [(lam / (si * si)).upper() for si in s]


def _certified_mu(Hc: np.ndarray) -> arb | None:
    """An exact ``mu`` with ``mu I - Hc`` positive definite (arb LDL^T), or ``None``."""
    n = len(Hc)
    with np.errstate(all="ignore"):
        top = float(np.linalg.eigvalsh(Hc)[-1])
    scale = float(np.sqrt(np.sum(Hc * Hc))) + 1e-300
    if not (np.isfinite(top) and np.isfinite(scale)):
        return None
    for margin in MARGINS:
        mu = float(np.nextafter(top + margin * scale, np.inf))
        M = [[arb(mu if i == j else 0.0) - arb(float(Hc[i, j])) for j in range(n)]
             for i in range(n)]
        if _ldl_positive_arb(M):
            return arb(mu)
    return None


def quadratic_bound(value: arb, grad: list, lo, hi, x0, lam: list) -> arb:
    """An arb ball whose upper end bounds ``G`` on the box, from ``G(x0) in value``,
    ``G'(x0) in grad`` and ``d^T G'' d <= sum_i lam_i d_i^2`` (exact arbs ``lam_i``): per
    coordinate the exact maximum of ``g d + lam/2 d^2`` over ``d in [lo - x0, hi - x0]`` and
    the ends of ``g`` (as :func:`symbarrier.interval.quadratic.separable_max`)."""
    total = value
    for g, l, h, c, L in zip(grad, lo, hi, x0, lam):
        a, b = arb(float(l)) - arb(float(c)), arb(float(h)) - arb(float(c))
        half = L / 2
        best = None
        for ge in (g.lower(), g.upper()):
            e = (ge * a + half * a * a).max(ge * b + half * b * b)
            if L < 0:
                vert = ge / (-L)
                if not (vert < a or vert > b):
                    e = ge * ge / (-2 * L)
            best = e if best is None else best.max(e)
        total = total + best
    return total


def qp_bound_arb(value: arb, grad: list, H: list[list], lo, hi, x0, shifts=None) -> arb:
    """The dual (Shor) bound of :mod:`symbarrier.interval.qp_bound` in arb: ``G <= G(x0) +
    gt . y - y^T K y / 2 + |gt - K y|^2 / (2 mu) - sum D_i a_i b_i / 2 + sb^T Mr sb / 2`` with
    ``K = D - Mc``, ``gt = g + D (a + b) / 2``, ``Mc`` the double midpoints of ``H`` and
    ``|H - Mc| <= Mr``; ``D`` (shifts), ``y`` and ``mu`` are float hints, and ``mu`` is
    certified by an arb LDL^T of ``K - mu I`` (``K`` exact); a non-finite ball where not.
    ``shifts``: the float path's ``D`` for this box and point (a hint: any ``D >= 0`` with
    ``K`` positive definite is valid, so one that is not finite and ``>= 0`` everywhere is
    ignored and ``D`` is chosen here)."""
    n = len(H)
    a = [arb(float(l)) - arb(float(c)) for l, c in zip(lo, x0)]
    b = [arb(float(h)) - arb(float(c)) for h, c in zip(hi, x0)]
    H = _symmetric(H)
    if H is None:
        return arb("nan")
    Mc = np.array([[float(e.mid()) for e in row] for row in H])
    if not (value.is_finite() and all(g.is_finite() for g in grad)):
        return arb("nan")
    gm = np.array([float(g.mid()) for g in grad])
    af = np.array([float(v.mid()) for v in a])
    bf = np.array([float(v.mid()) for v in b])
    w = 0.5 * (np.asarray(hi, float) - np.asarray(lo, float))
    w = np.where(w > 0, w, 1.0)
    try:
        D = None if shifts is None else np.asarray(shifts, float).reshape(-1)
    except (TypeError, ValueError):      # not numbers: a hint is never trusted
        D = None
    if D is None or len(D) != n or not np.all(np.isfinite(D) & (D >= 0)):
        D = choose_shifts(gm[None], Mc[None], af[None], bf[None], w[None], ARB_STEPS)[0]
    K = [[arb(float(D[i]) if i == j else 0.0) - arb(Mc[i, j]) for j in range(n)]
         for i in range(n)]
    Kf = np.diag(D) - Mc
    with np.errstate(all="ignore"):
        ev = float(np.linalg.eigvalsh(Kf)[0])
    if not (np.isfinite(ev) and ev > 0):
        return arb("nan")
    mu = None
    for frac in (0.5, 0.9):
        m0 = arb(frac * ev)
        if _ldl_positive_arb([[K[i][j] - (m0 if i == j else 0) for j in range(n)]
                              for i in range(n)]):
            mu = m0
            break
    if mu is None:
        return arb("nan")
    gt = [grad[i] + arb(float(D[i])) * (a[i] + b[i]) / 2 for i in range(n)]
    y = np.linalg.solve(Kf, np.array([float(g.mid()) for g in gt]))
    if not np.all(np.isfinite(y)):
        return arb("nan")
    ya = [arb(float(v)) for v in y]
    Ky = [sum((K[i][j] * ya[j] for j in range(n)), arb(0)) for i in range(n)]
    total = value
    for i in range(n):
        r = gt[i] - Ky[i]
        total = total + gt[i] * ya[i] - ya[i] * Ky[i] / 2 + r * r / (2 * mu) \
            - arb(float(D[i])) * a[i] * b[i] / 2
    sb = [a[i].abs_upper().max(b[i].abs_upper()) for i in range(n)]
    for i in range(n):
        for j in range(n):
            r = (H[i][j] - arb(Mc[i, j])).abs_upper()
            total = total + r * sb[i] * sb[j] / 2
    return total
