"""Interval enclosures of a network controller's value, Jacobian and Hessian over boxes, in
matrix form (for the second-order test of :mod:`symbarrier.verifiers.second_order`).

For ``u = g_out * net(g_in * (y(x) - y_off)) + u_off`` with ``y`` affine in ``x``, each layer
``z = W v + b``, ``v' = act(z)`` propagates (``J = dv/dx``, ``T = d^2 v/dx^2``)::

    Jz = W J,  Tz = W T,  J' = act'(z) Jz,
    T'_{k,ij} = act''(z_k) Jz_{k,i} Jz_{k,j} + act'(z_k) Tz_{k,ij}

in outward-rounded interval arithmetic (``affine`` / ``affine_jacobian`` of
:mod:`symbarrier.system.enclosures`).  Per neuron the curvature ``act''(z_k)`` is one interval
and the weights stay exact, so this is much tighter than the interval evaluation of CasADi's
Hessian graph of the expanded network (measured on the cart-pole's Lie query: that one is
15-34 times wider than the sampled range of the Hessian).  Supported activations (smooth,
with an ``act''`` rule): ``tanh`` and ``linear``; :func:`supported` says when it applies.
The arb form (the re-check) is :func:`symbarrier.verifiers.second_order_arb.enclose2`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import interval as iv
from ..system.activations import ACTIVATIONS
from ..system.enclosures import affine, affine_jacobian

#: above ``4 / (3 sqrt 3) = 0.7698003589...`` (the largest ``|tanh''|``, at
#: ``tanh = -+1/sqrt 3``), with a margin far above the few ulps of its float evaluation
_TANH_DD_MAX = 4.0 / (3.0 * np.sqrt(3.0)) * (1.0 + 1e-12)
_CRIT = 1.0 / np.sqrt(3.0)


def _tanh_dd(t):
    """``tanh''(z) = h(t) = 2 t^3 - 2 t`` over ``t = tanh(z) in [lo, hi]``: the hull of ``h`` at
    the ends (interval arithmetic), with ``-+4/(3 sqrt 3)`` where ``t = +-1/sqrt 3`` (where
    ``h`` turns) may lie in ``[lo, hi]``."""
    lo, hi = t
    vals = []
    for e in (lo, hi):
        E = iv.const(e)
        vals.append(iv.sub(iv.twice(iv.pow_int(E, 3)), iv.twice(E)))
    out_lo = np.minimum(vals[0][0], vals[1][0])
    out_hi = np.maximum(vals[0][1], vals[1][1])
    near = 1e-9
    out_lo = np.where((lo <= _CRIT + near) & (hi >= _CRIT - near), -_TANH_DD_MAX, out_lo)
    out_hi = np.where((lo <= -_CRIT + near) & (hi >= -_CRIT - near), _TANH_DD_MAX, out_hi)
    return out_lo, out_hi


def _zero(t):
    return np.zeros_like(t[0]), np.zeros_like(t[0])


#: activation -> ``act''`` enclosure from the interval of ``act(z)``
SECOND = {"tanh": _tanh_dd, "linear": _zero}


def supported(factor) -> bool:
    """Every layer's activation has an ``act''`` rule and the network inputs ``y(x)`` are
    affine in ``x`` (their Hessian is structurally zero)."""
    if not all(ACTIVATIONS[layer.activation].name in SECOND
               for layer in factor.network.layers):
        return False
    y = factor.y_sx
    return all(ca.hessian(y[i], factor.x)[0].nnz() == 0 for i in range(int(y.numel())))


def _pairs(n: int):
    """The upper triangle ``(I, J)`` (``i <= j``, row by row) and the index of each square
    entry ``(i, j)`` in it."""
    I, J = np.triu_indices(n)
    where = np.empty((n, n), dtype=int)
    where[I, J] = where[J, I] = np.arange(len(I))
    return I, J, where


def _outer(Jz, I, J):
    """``Jz_{k,i} Jz_{k,j}`` for the pairs ``i <= j`` ``(B, q, p)`` (squares where
    ``i = j``)."""
    lo, hi = Jz
    P = iv.mul((lo[..., I], hi[..., I]), (lo[..., J], hi[..., J]))
    d = iv.sq((lo[..., I], hi[..., I]))
    diag = I == J
    return np.where(diag, d[0], P[0]), np.where(diag, d[1], P[1])


def enclose2(factor, lo: np.ndarray, hi: np.ndarray):
    """``(u, Ju, Tu, kink)``: intervals ``(B, m)``, ``(B, m, n)``, ``(B, m, n, n)`` of the
    network output, its Jacobian and Hessian (in ``x``) over the boxes (module docstring),
    and ``(B,)`` "a point where an op of ``y(x)`` is not C^1 may lie in the box" (a
    structurally zero Hessian does not make ``y`` smooth: ``floor``, ``fabs``; there the
    enclosures are not derivatives and the second-order test must not use them).  The
    Hessians are symmetric: the recursion keeps the upper triangle only."""
    ((ylo, yhi), (jlo, jhi)), kink = factor._y_program().interval_kinks([lo.T], [hi.T])
    B, n = lo.shape
    net = factor.network
    q = len(net.inputs)
    I, J, where = _pairs(n)
    v = iv.mul(iv.sub((ylo.T, yhi.T), iv.const(net.input_offset)), iv.const(net.input_gain))
    Jm = (jlo.reshape(n, q, B).transpose(2, 1, 0), jhi.reshape(n, q, B).transpose(2, 1, 0))
    Jm = iv.mul(Jm, iv.const(net.input_gain[None, :, None]))
    T = None    # exactly zero: the inputs y(x) are affine (:func:`supported`)
    for layer in net.layers:
        act = ACTIVATIONS[layer.activation]
        z = affine(layer.weights, layer.bias, v)
        Jz = affine_jacobian(layer.weights, Jm)
        v = act.interval(z)
        d1 = act.derivative(z, v)
        d2 = SECOND[act.name](v)
        Jm = iv.mul((d1[0][:, :, None], d1[1][:, :, None]), Jz)
        curv = iv.mul((d2[0][:, :, None], d2[1][:, :, None]), _outer(Jz, I, J))
        if T is None:       # Tz = W T = 0
            T = curv
            continue
        Tz = affine_jacobian(layer.weights, T)
        T = iv.add(curv, iv.mul((d1[0][:, :, None], d1[1][:, :, None]), Tz))
    if T is None:
        T = (np.zeros((B, q, len(I))), np.zeros((B, q, len(I))))
    og = net.output_gain
    u = iv.add(iv.mul(v, iv.const(og)), iv.const(net.output_offset))
    Jm = iv.mul(Jm, iv.const(og[None, :, None]))
    T = iv.mul(T, iv.const(og[None, :, None]))
    return u, Jm, (T[0][..., where], T[1][..., where]), kink
