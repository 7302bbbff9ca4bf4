"""Feasibility of a quadratic-form (anchored mean-value) proof of the band Lie query (issue 14).

For the first linearisation candidate ``W = (x - x*)^T Ps (x - x*)`` at level 1 (as the level
loop builds it, :mod:`symbarrier.synth.candidates`), prints, with ``S = Ps^(1/2)`` (Cholesky)
and ``lam(J) = lambda_max(S J S^-1 + (S J S^-1)^T)`` (so that ``dW/dt <= lam(Jbar)`` on
``{W = 1}`` when ``f(x) = f(x*) + Jbar (x - x*)``, ``f(x*) = 0``):

1. ``mu = -lam(A)``, ``A = df/dx(x*)``: the decrease margin of the linearisation;
2. over the boxes ``H * frac`` (``H`` the bounding box of ``{W <= 1}``) centred at ``x*``: the
   centre's ``lam(Jc)`` and the radius term ``lambda_max(E + E^T)``, ``E = |S| Jr |S^-1|``, of
   the interval Jacobian ``[Jc - Jr, Jc + Jr]`` (``f_x + f_u [Ju]``), and of the sampled
   half range of ``J`` on the box (no interval overestimation at all);
3. on ``{W = 1}``: the largest sampled ``lam(J(x))``, ``lam`` of the ray mean
   ``Jbar = int_0^1 J(x* + s e) ds`` and ``dW/dt``;
4. the ideal cone test: on surface boxes of half width ``frac * h``, ``lam`` of the centre of
   the sampled ``Jbar`` plus their spread (the best any enclosure of ``Jbar`` could give);
5. the verifier's first- and second-order bounds of the band goal on surface boxes against
   the sampled maximum of the goal on the box and the band (and, option 3 of the docs, the
   second-order bound on the boxes ``H * frac`` centred at ``x*``);
6. the network value ``u`` over surface boxes: sampled range, interval enclosure, and a float
   (not rigorous) zonotope estimate;
7. the network's cancellation at ``x = 0``: the entry sum of ``|W3| D2 |W2| D1 |W1|`` (what
   interval arithmetic propagates in the linear regime) over that of ``|du/dx|``.

Everything here is measurement (floats and samples), not proof.

    python scripts/feasibility_quadratic_form.py [--model models/benchmarks/M.yaml] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from symbarrier import interval as iv  # noqa: E402
from symbarrier.conditions.barrier import lie_condition  # noqa: E402
from symbarrier.graph.program import compile_function  # noqa: E402
from symbarrier.model.loader import load_model  # noqa: E402
from symbarrier.model.spec import VerifierBudget  # noqa: E402
from symbarrier.synth.candidates import face_minima, lyapunov_candidates  # noqa: E402
from symbarrier.synth.samplers import initial_samples, outer_samples  # noqa: E402
from symbarrier.system.closed_loop import build_closed_loop  # noqa: E402
from symbarrier.template.basis import build_template  # noqa: E402
from symbarrier.verifiers.search import _Compiled, _Search  # noqa: E402

FRACS = (1.0, 0.5, 0.25, 0.125, 1 / 16)
SURFACE_FRACS = (0.25, 0.125, 1 / 16, 1 / 32, 1 / 64)


def candidate(spec, loop, rng):
    """``(Ps, x*, c, template)`` of the first candidate at level 1 (geometric-mean level)."""
    template = build_template(spec, loop, None)
    X0 = initial_samples(spec, 2000, rng)
    outer = outer_samples(spec, 2000, rng)
    cand = lyapunov_candidates(loop, template, X0, outer)[0]
    w = lambda X: np.einsum("bi,ij,bj->b", X - cand.x_star, cand.P, X - cand.x_star)  # noqa
    D = spec.domain
    w_out = np.concatenate([w(outer), face_minima(cand.P, cand.x_star, D.lo, D.hi)])
    level = np.sqrt(np.max(w(X0)) * np.min(w_out))
    print(f"candidate {cand.label}: max W(X0) / l = {np.max(w(X0)) / level:.4g}, "
          f"min W(outer) / l = {np.min(w_out) / level:.4g}")
    return cand.P / level, cand.x_star, cand.coefficients / level, template


class Metric:
    """``lam(J)`` of the module docstring, for ``Ps``."""

    def __init__(self, Ps: np.ndarray) -> None:
        self.S = np.linalg.cholesky(Ps).T
        self.Si = np.linalg.inv(self.S)

    def sym(self, J):
        M = self.S @ J @ self.Si
        return M + np.swapaxes(M, -1, -2)

    def lam(self, J):
        return np.linalg.eigvalsh(self.sym(J))[..., -1]

    def radius(self, Jr):
        E = np.abs(self.S) @ Jr @ np.abs(self.Si)
        return float(np.linalg.eigvalsh(E + E.T)[-1])


def jacobian_boxes(spec, loop, lo, hi):
    """Interval closed-loop Jacobian ``f_x + f_u [Ju]`` over the boxes ``(B, n, n)``."""
    fac, n, m = loop.network_factor(), loop.n, int(spec.u.numel())
    F = ca.Function("F", [spec.x, spec.u], [ca.jacobian(spec.dynamics_sx, spec.x),
                                            ca.jacobian(spec.dynamics_sx, spec.u)])
    (ulo, uhi), (Jlo, Jhi) = fac.enclose(lo, hi)
    (fxl, fxh), (ful, fuh) = compile_function(F).interval([lo.T, ulo.T], [hi.T, uhi.T])
    B = len(lo)
    J = (fxl.T.reshape(B, n, n).transpose(0, 2, 1), fxh.T.reshape(B, n, n).transpose(0, 2, 1))
    Fu = (ful.T.reshape(B, m, n).transpose(0, 2, 1), fuh.T.reshape(B, m, n).transpose(0, 2, 1))
    for k in range(m):
        J = iv.add(J, iv.mul((Fu[0][:, :, k, None], Fu[1][:, :, k, None]),
                             (Jlo[:, None, k, :], Jhi[:, None, k, :])))
    return J


def point_jacobians(loop, X):
    Js = np.asarray(loop.jacobian.map(len(X))(X.T))
    return Js.reshape(loop.n, len(X), loop.n).transpose(1, 0, 2)


def ray_mean(loop, xs, E, k: int = 12):
    """``Jbar(e) = int_0^1 J(x* + s e) ds`` by the midpoint rule with ``k`` points."""
    return sum(point_jacobians(loop, xs + (i + 0.5) / k * E) for i in range(k)) / k


def on_surface(Ps, E):
    return E / np.sqrt(np.einsum("bi,ij,bj->b", E, Ps, E))[:, None]


def surface_boxes(Ps, xs, h, frac, rng, count, samples=2000):
    """``count`` surface boxes (centre on ``{W = 1}``, half width ``frac h``) with samples of
    the band in each (rows ``x``)."""
    for _ in range(count):
        c = on_surface(Ps, rng.normal(size=(1, len(xs))))[0]
        Z = xs + on_surface(Ps, c + rng.uniform(-frac * h, frac * h, size=(samples, len(xs))))
        inside = np.all(np.abs(Z - xs - c) <= frac * h, axis=1)
        yield xs + c, Z[inside]


def zonotope(net, c, r):
    """Float zonotope (affine-arithmetic) half widths of the network over ``c +- r``, with
    the min-range tanh linearisation; not rigorous (a measurement of what it would give)."""
    g0 = (c - net.input_offset) * net.input_gain
    G = np.diag(r * net.input_gain)
    for layer in net.layers:
        z0, Z = layer.weights @ g0 + layer.bias, layer.weights @ G
        if layer.activation in ("linear", "purelin"):
            g0, G = z0, Z
            continue
        rad = np.abs(Z).sum(1)
        tl, th = np.tanh(z0 - rad), np.tanh(z0 + rad)
        lam = np.minimum(1 - tl ** 2, 1 - th ** 2)
        m_lo, m_hi = tl - lam * (z0 - rad), th - lam * (z0 + rad)
        g0 = lam * z0 + 0.5 * (m_lo + m_hi)
        G = np.hstack([lam[:, None] * Z, np.diag(0.5 * np.abs(m_hi - m_lo))])
    return np.abs(G * net.output_gain[:, None]).sum(1)


def cancellation(net, x) -> float:
    """Item 7 of the module docstring (gains included)."""
    act = lambda L: L.activation not in ("linear", "purelin")  # noqa: E731
    v = (x - net.input_offset) * net.input_gain
    J = np.diag(net.input_gain)
    Ja = np.abs(J)
    for layer in net.layers:
        z = layer.weights @ v + layer.bias
        d = 1 - np.tanh(z) ** 2 if act(layer) else np.ones_like(z)
        v = np.tanh(z) if act(layer) else z
        J, Ja = d[:, None] * (layer.weights @ J), d[:, None] * (np.abs(layer.weights) @ Ja)
    return float(Ja.sum() / np.abs(J).sum())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "models/benchmarks/quadrotor2d_tanh.yaml"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    spec = load_model(args.model)
    loop = build_closed_loop(spec)
    Ps, xs, c, template = candidate(spec, loop, rng)
    n, met = loop.n, Metric(Ps)
    A = point_jacobians(loop, xs[None])[0]
    h = np.sqrt(np.diag(np.linalg.inv(Ps)))
    print(f"x* = {xs.tolist()}, |f(x*)| = {np.max(np.abs(loop(xs[None]))):.3g}")
    print(f"mu = -lam(A) = {-met.lam(A):.4g};  half widths of H = bbox{{W <= 1}}: "
          f"{np.round(h, 4).tolist()}")
    print("1. Jacobian over H * frac centred at x*: lam(Jc), interval radius term, sampled")
    for frac in FRACS:
        lo, hi = xs - frac * h, xs + frac * h
        J = jacobian_boxes(spec, loop, lo[None], hi[None])
        Jc, Jr = 0.5 * (J[0] + J[1])[0], 0.5 * (J[1] - J[0])[0]
        Js = point_jacobians(loop, rng.uniform(lo, hi, size=(400, n)))
        sr = 0.5 * (Js.max(0) - Js.min(0))
        print(f"   {frac:7.4g}: lam(Jc) {met.lam(Jc):8.4g}  radius {met.radius(Jr):9.4g}  "
              f"sampled radius {met.radius(sr):8.4g}  max sampled lam(J) {met.lam(Js).max():.4g}")
    E = on_surface(Ps, rng.normal(size=(3000, n)))
    dW = 2 * np.einsum("bi,ij,bj->b", E, Ps, loop(xs + E))
    print(f"2. on {{W = 1}}: max lam(J(x)) {met.lam(point_jacobians(loop, xs + E[:500])).max():.4g}"
          f", max lam(ray mean Jbar) {met.lam(ray_mean(loop, xs, E[:500])).max():.4g}, "
          f"max dW/dt {dW.max():.4g} (3000 samples)")
    print("3. ideal cone test on surface boxes (sampled Jbar, no overestimation): worst of 20 "
          "boxes of lam(centre) + spread (< 0 needed)")
    for frac in SURFACE_FRACS:
        worst = -np.inf
        for _, Z in surface_boxes(Ps, xs, h, frac, rng, 20, 300):
            if len(Z) < 5:
                continue
            Mb = met.sym(ray_mean(loop, xs, Z - xs))
            Mc = 0.5 * (Mb.max(0) + Mb.min(0))
            spread = np.max(np.abs(np.linalg.eigvalsh(Mb - Mc)))
            worst = max(worst, np.linalg.eigvalsh(Mc)[-1] + spread)
        print(f"   half width {frac:7.4g} h: {worst:.4g}")
    query = lie_condition(loop, template, c, 1e-6, 1.0, "level_set")
    comp = _Compiled(query)

    class Owner:
        name, batch, save_cover, progress = "feasibility", 4096, False, None
    search = _Search(Owner(), comp, VerifierBudget(), 1, time.perf_counter())
    print("option 3, second-order bound on H * frac centred at x*: " + ", ".join(
        f"{frac:.4g}: {comp.second().bound((xs - frac * h)[None], (xs + frac * h)[None])[0]:.4g}"
        for frac in FRACS[:3]))
    print("7. network cancellation at x = 0: "
          f"{cancellation(loop.network_factor().network, np.zeros(n)):.3g}")
    print("4. band Lie goal on surface boxes (median of 10): sampled max, first-order ub, "
          "second-order ub;  5. network u: sampled / interval / zonotope half widths (max)")
    fac = loop.network_factor()
    for frac in SURFACE_FRACS:
        rows = []
        for centre, Z in surface_boxes(Ps, xs, h, frac, rng, 10):
            lo, hi = centre - frac * h, centre + frac * h
            smax = comp.point_goal(Z).max() if len(Z) else np.nan
            U = fac.point(rng.uniform(lo, hi, size=(4000, n)))
            (ulo, uhi), _ = fac.enclose(lo[None], hi[None], jacobian=False)
            rows.append((smax, search.bound(lo[None], hi[None])[0][0],
                         comp.second().bound(lo[None], hi[None])[0],
                         np.max(0.5 * (U.max(0) - U.min(0))), np.max(0.5 * (uhi - ulo)),
                         np.max(zonotope(fac.network, centre, frac * h))))
        r = np.nanmedian(np.array(rows), axis=0)
        print(f"   half width {frac:7.4g} h: goal {r[0]:8.4g} / {r[1]:9.4g} / {r[2]:9.4g};"
              f"  u {r[3]:.4g} / {r[4]:.4g} / {r[5]:.4g}")


if __name__ == "__main__":
    main()
