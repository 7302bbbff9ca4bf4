"""Build the dimension benchmarks in ``models/benchmarks/`` (issue 14): models and controllers.

Seeded and reproducible (numpy/scipy only for the fits; symbarrier only to write and load the
files).  Run from the repository root::

    python scripts/make_benchmarks.py            # writes models/benchmarks/*.yaml + controllers/

What it makes (numbers: see the header comment of each model file and docs/benchmarks.md):

* ``hi_ord_4``, ``hi_ord_6``, ``hi_ord_8``: FOSSIL's stiff stable linear chains
  ``x_i' = x_(i+1)``, ``x_(n-1)' = -sum a_i x_i`` (oxford-oxcav/fossil,
  ``experiments/benchmarks/models.py`` classes HighOrd4/6/8; sets in
  ``experiments/benchmarks/benchmarks_bc.py`` hi_ord_4/6/8).  X0 and U are FOSSIL's balls.
  FOSSIL's domain (the ball of radius 2) is not invariant (trajectories from X0 leave it), so
  the domain here is a box around an invariant ellipsoid: ``V = x^T P x`` with
  ``A^T P + P A = -Q``, ``Q = L L^T`` chosen (Nelder-Mead/L-BFGS on the entries of ``L``)
  to make the ellipsoid ``{V <= l}``, ``l = max V on X0``, small; the domain box is that
  ellipsoid's bounding box times 1.25, rounded up.
* ``cartpole_tanh``: the linearised (frictionless) cart-pole of Barto, Sutton & Anderson
  1983 with a 4-8-1 tanh network fitted by least squares (L-BFGS, 20000 uniform domain
  points, seeded start along K) to the saturated LQR law ``F = clip(-K x, -10, 10)``
  (LQR: scipy.linalg.solve_continuous_are, Q = diag(1, 1, 10, 1), R = 1).  Fit error on
  100000 fresh domain points (seed 0): max 0.52 N, RMS 0.112 N.
* ``quadrotor2d_tanh``: the planar quadrotor (Tedrake, Underactuated Robotics, ch. 3;
  parameters of Bouadi et al. 2007 as in FOSSIL's Quadrotor2d; nonlinear plant) with a
  6-64-64-2 tanh network fitted the same way (8000 points, 1500 L-BFGS iterations, ridge
  ``--smooth-ridge``, default 1e-4) to a smoothly saturated gentle LQR law around hover,
  ``u_i = m g/2 + (m g/2) tanh((-K x)_i / (m g/2))`` with ``Q = I``, ``R = --smooth-r`` I
  (default 10), so that each rotor thrust stays in ``(0, m g)``.  Other ``--smooth-r`` /
  ``--smooth-ridge`` values write a measurement to ``build/measurements/`` instead.
* ``--only quadrotor_clipped`` (not in the default list; a measurement, not a benchmark):
  the same plant and sets with the network fitted to the clipped LQR law ``Q = I, R = I``,
  ``u_i = m g/2 + clip(-K x, -m g/2, m g/2)_i`` (the shipped quadrotor before the smooth law;
  max fit error 0.292 N, RMS 0.0451 N per rotor); written to ``build/measurements/``.  It is
  not certified (docs/verifier.md, "A smooth controller").

For the networks the output bias is shifted after the fit so that the network gives exactly
0 N (cart-pole) or the hover thrust (quadrotor) at the origin, which stays the equilibrium.
Every model's header reports the evidence that a quadratic certificate plausibly exists:
with ``P`` from the Lyapunov equation of the closed-loop linearisation, ``l = max V`` on X0,
the ratios ``min V on U / l`` and ``min V on the domain faces / l`` (> 1 means the ellipsoid
separates X0 from U inside the domain), and the largest ``dV/dt`` sampled on ``{V = l}``
with the real (nonlinear, network) closed loop (< 0 means it decreases there). Last, 200
traces from X0 per model (symbarrier's CVODES integrator, 20 s) are checked to stay out of U
and inside the domain. The numbers of seed 0 are in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "models/benchmarks"
sys.path.insert(0, str(ROOT))

FOSSIL = "oxford-oxcav/fossil"
FOSSIL_MODELS = "experiments/benchmarks/models.py"
FOSSIL_SETS = "experiments/benchmarks/benchmarks_bc.py"
CHAINS = {4: [576, 2400, 4180, 3980],
          6: [576, 2400, 4180, 3980, 2273, 800],
          8: [576, 2400, 4180, 3980, 2273, 800, 170, 20]}


# ---------------------------------------------------------------------- quadratic geometry
def lyapunov(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """``P`` with ``A^T P + P A = -Q`` (A Hurwitz, Q > 0 gives P > 0)."""
    P = sla.solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


def ball_extreme(P: np.ndarray, c: np.ndarray, r: float, largest: bool) -> float:
    """``max`` (or ``min``) of ``x^T P x`` over the ball ``|x - c| <= r`` (P > 0).

    On the sphere ``x = c + r d``: ``e = V^T d`` solves ``e_i = b_i / (mu - r^2 lam_i)``
    with ``b = r V^T P c`` and ``|e| = 1`` (secular equation, bisection on ``mu``); for the
    max ``mu > r^2 lam_max``, for the min ``mu < r^2 lam_min``.  The min is 0 when the ball
    holds the origin.
    """
    if not largest and np.linalg.norm(c) <= r:
        return 0.0
    lam, V = np.linalg.eigh(P)
    b = r * V.T @ (P @ c)
    s = r * r * lam

    def norm2(mu):
        return float(np.sum((b / (mu - s)) ** 2))
    if largest:
        lo, step = s[-1] + 1e-300, max(abs(s[-1]), 1.0)
        hi = s[-1] + step
        while norm2(hi) > 1:
            hi += step
            step *= 2
    else:
        hi, step = s[0] - 1e-300, max(abs(s[0]), 1.0)
        lo = s[0] - step
        while norm2(lo) > 1:
            lo -= step
            step *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (norm2(mid) > 1) == largest:
            lo = mid
        else:
            hi = mid
    e = b / (0.5 * (lo + hi) - s)
    e /= np.linalg.norm(e)
    x = c + r * (V @ e)
    return float(x @ P @ x)


def box_max(P: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """``max x^T P x`` over a box: a convex function peaks at a vertex."""
    return max(float(v @ P @ v) for v in map(np.array, itertools.product(*zip(lo, hi))))


def face_min(P: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """A lower bound of ``min x^T P x`` over the faces of the box: the minimum over the
    hyperplane ``x_i = b`` is ``b^2 / (P^-1)_ii``."""
    d = np.diag(np.linalg.inv(P))
    return float(min(np.min(lo ** 2 / d), np.min(hi ** 2 / d)))


def halfwidths(P: np.ndarray, level: float) -> np.ndarray:
    """Half-widths of the bounding box of ``{x^T P x <= level}``: ``sqrt(level (P^-1)_ii)``."""
    return np.sqrt(level * np.diag(np.linalg.inv(P)))


def level_set_vdot(loop, P: np.ndarray, level: float, count: int = 20000,
                   seed: int = 0) -> float:
    """Largest sampled ``dV/dt = 2 x^T P f(x)`` on ``{x^T P x = level}``, divided by
    ``level`` (the real closed loop ``f``)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(count, P.shape[0]))
    d *= np.sqrt(level / np.einsum("ij,jk,ik->i", d, P, d))[:, None]
    F = loop(d)
    return float(np.max(2 * np.einsum("ij,jk,ik->i", d, P, F)) / level)


def nice_up(v: float) -> float:
    """``v`` rounded up to two significant digits."""
    e = 10.0 ** (np.floor(np.log10(v)) - 1)
    return float(f"{np.ceil(v / e - 1e-9) * e:.12g}")


def fmt(v: float) -> str:
    return f"{v:.6g}"


# ---------------------------------------------------------------------- the linear chains
def chain_matrix(coeffs: list[int]) -> np.ndarray:
    n = len(coeffs)
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -np.asarray(coeffs, float)
    return A


def tight_lyapunov(A: np.ndarray, level_of, scale: np.ndarray, loop=None,
                   samples: int = 2000, iters: tuple[int, int] = (400, 3000)) -> np.ndarray:
    """A Lyapunov ``P`` (``A^T P + P A = -L L^T``) whose ellipsoid ``{V <= level_of(P)}``
    has a small bounding box relative to ``scale``: L-BFGS then Nelder-Mead on the entries
    of ``L`` (from ``L = I``), minimising ``max_i log(halfwidth_i / scale_i)`` (smoothed).
    With the real closed loop ``loop``, the size term is floored at ``log 0.7`` (every
    half-width at most 0.7 of the domain's: face ratio >= 2 is enough) and a penalty
    ``100 max(0, max dV/dt / l + 0.05)`` on ``samples`` fixed samples of ``{V = l}`` makes
    V decrease on the level set of the real loop.  ``iters``: L-BFGS and Nelder-Mead
    iteration limits.
    Returned scaled so that ``level_of(P) = 1``."""
    n = A.shape[0]
    tri = np.tril_indices(n)

    def unpack(p):
        L = np.zeros((n, n))
        L[tri] = p
        return L @ L.T + 1e-9 * np.eye(n)

    def cost(p):
        try:
            P = lyapunov(A, unpack(p))
            z = np.log(halfwidths(P, level_of(P)) / scale)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            return 1e6
        if not np.all(np.isfinite(z)):
            return 1e6
        size = float(np.log(np.sum(np.exp(8 * z))) / 8)
        if loop is None:
            return size
        return max(size, np.log(0.7)) + 100 * max(
            0.0, level_set_vdot(loop, P, level_of(P), samples) + 0.05)
    best = minimize(cost, np.eye(n)[tri], method="L-BFGS-B", options={"maxiter": iters[0]})
    best = minimize(cost, best.x, method="Nelder-Mead",
                    options={"maxiter": iters[1], "xatol": 1e-6, "fatol": 1e-9})
    P = lyapunov(A, unpack(best.x))
    return P / level_of(P)


def _reach(A: np.ndarray, c: np.ndarray, r: float, seed: int) -> np.ndarray:
    """Largest ``|x_i(t)|`` over 200 exact solutions ``expm(A t) x0`` from X0, t in [0, 30]."""
    rng = np.random.default_rng(seed)
    n = A.shape[0]
    d = rng.normal(size=(200, n))
    x0 = c + r * d / np.linalg.norm(d, axis=1)[:, None]
    ts = np.r_[np.linspace(0, 0.05, 200), np.linspace(0.05, 30, 2000)]
    reach = np.zeros(n)
    for t in ts:
        reach = np.maximum(reach, np.max(np.abs(x0 @ sla.expm(A * t).T), axis=0))
    return reach


@dataclass
class ChainDesign:
    n: int
    A: np.ndarray
    P: np.ndarray
    level: float
    domain: np.ndarray
    reach: np.ndarray
    u_ratio: float
    face_ratio: float


def design_chain(n: int) -> ChainDesign:
    A = chain_matrix(CHAINS[n])
    c, r = np.ones(n), 0.5
    reach = _reach(A, c, r, 0)
    P = tight_lyapunov(A, lambda P: ball_extreme(P, c, r, True), reach)
    level = ball_extreme(P, c, r, True)
    dom = np.array([nice_up(1.25 * h) for h in halfwidths(P, level)])
    u_min = ball_extreme(P, -2 * np.ones(n), 0.4, False)
    return ChainDesign(n, A, P, level, dom, reach, u_min / level,
                       face_min(P, -dom, dom) / level)


def write_chain(d: ChainDesign) -> Path:
    n, names = d.n, [f"x{i}" for i in range(d.n)]
    co = CHAINS[n]
    rhs = " - ".join(f"{a}*x{n - 1 - k}" for k, a in enumerate(reversed(co)))
    eig = np.sort(np.linalg.eigvals(d.A).real)
    lines = [
        "symbarrier: 1",
        f"name: hi_ord_{n}",
        f"description: FOSSIL's {n}-state stiff stable linear chain hi_ord_{n} (autonomous)",
        f"# Source: FOSSIL (Abate, Ahmed, Edwards, Giacobbe, Peruffo), repository {FOSSIL},",
        f"#   dynamics: {FOSSIL_MODELS}, class HighOrd{n};",
        f"#   sets: {FOSSIL_SETS}, function hi_ord_{n}:",
        f"#   XD = Sphere(0, 2), XI = Sphere([1]*{n}, 0.5), XU = Sphere([-2]*{n}, 0.4).",
        "# Here X0 and U are FOSSIL's balls.  FOSSIL's domain (the ball of radius 2) is not",
        "#   invariant: trajectories from X0 leave it (largest |x_i(t)| from 200 points of X0,",
        f"#   exact solutions, t <= 30 s: {', '.join(fmt(v) for v in d.reach)}), so the domain",
        "#   is a box around an invariant ellipsoid instead (scripts/make_benchmarks.py).",
        f"# Eigenvalues of A: {', '.join(fmt(v) for v in eig)} (real parts; stiff for n = 4, 6).",
        "# Why it is safe (evidence): V = x^T P x with A^T P + P A = -Q (Q = L L^T, L tuned",
        "#   for a small ellipsoid), l = max V on X0 (secular equation) = "
        f"{fmt(d.level)};",
        f"#   min V on U / l = {d.u_ratio:.4g} (> 1), min V on the domain faces / l = "
        f"{d.face_ratio:.4g} (> 1):",
        "#   {V <= l} contains X0, misses U, lies inside the domain and is invariant (A is",
        "#   Hurwitz), so no trajectory from X0 reaches U.",
        f"states: [{', '.join(names)}]",
        "dynamics:",
        *[f"  x{i}: x{i + 1}" for i in range(n - 1)],
        f"  x{n - 1}: -{rhs}",
        "sets:",
        f"  initial: {{ball: {{center: [{', '.join(['1'] * n)}], radius: 0.5}}}}",
        f"  unsafe:  {{ball: {{center: [{', '.join(['-2'] * n)}], radius: 0.4}}}}",
        "  domain:  {box: {" + ", ".join(f"x{i}: [{-v:g}, {v:g}]"
                                        for i, v in enumerate(d.domain)) + "}}",
        "synthesis:",
        "  template: quadratic",
        "  seed_traces: 100",
        "  horizon: 10.0",
    ]
    path = OUT / f"hi_ord_{n}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------- network fits
def mlp_forward(params: list[np.ndarray], X: np.ndarray):
    """tanh hidden layers, linear output; returns the output and the activations."""
    acts = [X]
    for k in range(0, len(params) - 2, 2):
        acts.append(np.tanh(acts[-1] @ params[k].T + params[k + 1]))
    return acts[-1] @ params[-2].T + params[-1], acts


def fit_mlp(X: np.ndarray, T: np.ndarray, hidden: list[int], seed: int, maxiter: int,
            directions: np.ndarray, ridge: float = 1e-6) -> list[np.ndarray]:
    """Least squares ``mean |net(X) - T|^2 + ridge |w|^2`` by L-BFGS (analytic gradient).

    Seeded start: the first layer's rows are random multiples (gains in [0.3, 3], signs
    random) of the rows of ``directions`` (the LQR gain in scaled coordinates) plus noise,
    later layers near the identity map through tanh, the output layer by linear least
    squares.  X, T already scaled to O(1).
    """
    rng = np.random.default_rng(seed)
    sizes = [X.shape[1], *hidden, T.shape[1]]
    shapes = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        shapes += [(b, a), (b,)]
    init = []
    for k, (b, a) in enumerate(zip(sizes[1:-1], sizes[:-2])):
        if k == 0:
            rows = directions[rng.integers(0, len(directions), b)]
            gain = rng.uniform(0.3, 3, b) * rng.choice([-1, 1], b)
            W = gain[:, None] * rows + rng.normal(0, 0.1, (b, a))
        else:
            W = np.eye(b, a) + rng.normal(0, 0.3 / np.sqrt(a), (b, a))
        init += [W, rng.normal(0, 0.1, b)]
    H = mlp_forward(init + [np.zeros((T.shape[1], sizes[-2])), np.zeros(T.shape[1])], X)[1][-1]
    Hb = np.c_[H, np.ones(len(H))]
    C = np.linalg.lstsq(Hb.T @ Hb + 1e-6 * np.eye(Hb.shape[1]), Hb.T @ T, rcond=None)[0]
    init += [C[:-1].T, C[-1]]
    p0 = np.concatenate([w.ravel() for w in init])

    def unpack(p):
        out, i = [], 0
        for s in shapes:
            k = int(np.prod(s))
            out.append(p[i:i + k].reshape(s))
            i += k
        return out

    def loss(p):
        params = unpack(p)
        Y, acts = mlp_forward(params, X)
        E = (Y - T) / len(X)
        grads = []
        delta = 2 * E
        for k in range(len(params) - 2, -1, -2):
            grads = [delta.T @ acts[k // 2], delta.sum(0)] + grads
            if k:
                delta = (delta @ params[k]) * (1 - acts[k // 2] ** 2)
        g = np.concatenate([gi.ravel() for gi in grads]) + 2 * ridge * p
        return float(np.sum((Y - T) ** 2) / len(X) + ridge * p @ p), g
    res = minimize(loss, p0, jac=True, method="L-BFGS-B",
                   options={"maxiter": maxiter, "maxfun": 2 * maxiter})
    return unpack(res.x)


def to_network(params, names_in, names_out, in_scale, out_scale, out_offset):
    """The fitted ``params`` (on inputs ``y / in_scale``, outputs ``u / out_scale``) as a
    :class:`Network`, with the last bias shifted so that ``net(0) = out_offset`` exactly
    (to rounding)."""
    from symbarrier.system.network import Layer, Network
    params = [p.copy() for p in params]
    params[-1] = params[-1] - mlp_forward(params, np.zeros((1, len(names_in))))[0][0]
    layers = [Layer(params[k], params[k + 1], "tansig") for k in range(0, len(params) - 2, 2)]
    layers.append(Layer(params[-2], params[-1], "purelin"))
    return Network(tuple(names_in), tuple(names_out), tuple(layers),
                   np.zeros(len(names_in)), 1.0 / np.asarray(in_scale, float),
                   np.asarray(out_scale, float), np.asarray(out_offset, float))


def fit_report(net, X: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """``(max, RMS)`` of ``|net(x) - target(x)|`` (per output, the worst) on points X."""
    err = net.forward(X) - target
    return float(np.max(np.abs(err))), float(np.max(np.sqrt(np.mean(err ** 2, axis=0))))


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray):
    """``K = R^-1 B^T S`` with the CARE solution ``S`` (scipy.linalg.solve_continuous_are)."""
    S = sla.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ S), S


@dataclass
class NetDesign:
    """A network benchmark: controller, fit quality and the level-set evidence."""

    name: str
    net: object
    K: np.ndarray
    fit_max: float
    fit_rms: float
    fit_points: int
    P: np.ndarray | None = None
    level: float = 0.0
    face_ratio: float = 0.0
    vdot: float = 0.0
    eig: np.ndarray | None = None
    law: str = "saturated"
    cancellation: float = 0.0


def add_evidence(d: NetDesign, path: Path, x0: np.ndarray, dom: np.ndarray,
                 **tight) -> None:
    """Closed-loop linearisation ``J`` (CasADi Jacobian at 0 of the model's real loop), a
    tight Lyapunov ``P`` for it, ``l = max V`` on the X0 box (at a vertex), the face ratio
    and the largest sampled ``dV/dt / l`` on ``{V = l}`` with the real loop."""
    import symbarrier
    from symbarrier.system.closed_loop import build_closed_loop
    loop = build_closed_loop(symbarrier.load_model(path))
    J = np.asarray(loop.jacobian(np.zeros(loop.n)))
    d.P = tight_lyapunov(J, lambda P: box_max(P, -x0, x0), dom, loop, **tight)
    d.level = box_max(d.P, -x0, x0)
    d.face_ratio = face_min(d.P, -dom, dom) / d.level
    d.vdot = level_set_vdot(loop, d.P, d.level)
    d.eig = np.sort(np.linalg.eigvals(J).real)


def clipped(K: np.ndarray, umax: float):
    """The saturated linear law ``x -> clip(-K x, -umax, umax)`` (rows of ``x``)."""
    return lambda X: np.clip(-X @ K.T, -umax, umax)


def smooth_saturated(K: np.ndarray, umax: float):
    """The smoothly saturated linear law ``x -> umax tanh(-K x / umax)`` (rows of ``x``):
    slope ``-K`` at 0, no kink, values in ``(-umax, umax)``."""
    return lambda X: umax * np.tanh(-X @ K.T / umax)


def fit_controller(name, K, umax, dom, hidden, names_in, names_out, offset, seed, maxiter,
                   points=20000, law=None, ridge=1e-6):
    """Fit ``law(x)`` (default ``clip(-K x, -umax, umax)``) on ``points`` uniform points of
    the domain box, with ``ridge`` (see :func:`fit_mlp`); report max/RMS error on 100000
    fresh points."""
    law = clipped(K, umax) if law is None else law
    rng = np.random.default_rng(seed)
    X = rng.uniform(-dom, dom, (points, len(dom)))
    T = law(X)
    dirs = -K * dom / umax
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    params = fit_mlp(X / dom, T / umax, hidden, seed, maxiter, dirs, ridge=ridge)
    net = to_network(params, names_in, names_out, dom, [umax] * len(names_out), offset)
    Xt = np.random.default_rng(seed + 1).uniform(-dom, dom, (100000, len(dom)))
    fmax, frms = fit_report(net, Xt, law(Xt) + np.asarray(offset))
    return NetDesign(name, net, K, fmax, frms, len(Xt))


def box_text(names, half) -> str:
    return "{" + ", ".join(f"{k}: [{-float(v)!r}, {float(v)!r}]" for k, v in zip(names, half)) + "}"


def net_header(d: NetDesign) -> list[str]:
    return [
        f"#   Controller: controllers/{d.name}.yaml, {d.net.hidden_neurons} tanh neurons "
        f"({' x '.join(str(L.bias.size) for L in d.net.layers[:-1])}), linear output,",
        f"#   fitted by scripts/make_benchmarks.py to the {d.law} LQR law "
        f"(K = {np.array2string(d.K, precision=4, separator=', ', max_line_width=10**4)});"
        .replace("\n", ""),
        f"#   fit error on {d.fit_points} uniform points of the domain: max {d.fit_max:.3g}, "
        f"RMS {d.fit_rms:.3g}.",
        "# Why it is plausibly safe (evidence, scripts/make_benchmarks.py): closed-loop "
        "linearisation J",
        f"#   (eigenvalue real parts {', '.join(f'{v:.3g}' for v in d.eig)}); V = x^T P x "
        "with J^T P + P J = -L L^T",
        f"#   (L tuned for a small ellipsoid), l = max V on X0 = {d.level:.6g}; "
        f"min V on the domain faces / l = {d.face_ratio:.4g}",
        f"#   (> 1: {{V <= l}} holds X0 and lies inside the domain); largest sampled dV/dt / l "
        f"on {{V = l}}: {d.vdot:.4g}",
        "#   (< 0: V decreases there on 20000 samples with the real network; sampling, not "
        "a proof).",
    ]


# ---------------------------------------------------------------------- cart-pole
CARTPOLE = {"g": 9.8, "mc": 1.0, "mp": 0.1, "l": 0.5, "Fmax": 10.0}
CP_STATES = ["x", "v", "theta", "omega"]
CP_DOMAIN = np.array([2.4, 2.0, 12 * np.pi / 180, 2.0])
CP_X0 = np.array([0.2, 0.2, 0.05, 0.1])
CP_HIDDEN = 8


def cartpole_ab() -> tuple[np.ndarray, np.ndarray]:
    """Linearisation at the upright equilibrium of Barto-Sutton-Anderson's (frictionless)
    cart-pole: ``theta'' = (g theta - F/(mc+mp)) / (l (4/3 - mp/(mc+mp)))``,
    ``x'' = (F - mp l theta'') / (mc+mp)``; states ``(x, v, theta, omega)``."""
    p = CARTPOLE
    M = p["mc"] + p["mp"]
    den = p["l"] * (4 / 3 - p["mp"] / M)
    a_tt, b_t = p["g"] / den, -1 / (M * den)
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1
    A[3, 2] = a_tt
    A[1, 2] = -p["mp"] * p["l"] * a_tt / M
    B = np.array([[0], [(1 - p["mp"] * p["l"] * b_t) / M], [0], [b_t]])
    return A, B


def make_cartpole(seed: int = 0) -> NetDesign:
    A, B = cartpole_ab()
    K, _ = lqr(A, B, np.diag([1.0, 1.0, 10.0, 1.0]), np.array([[1.0]]))
    d = fit_controller("cartpole_tanh", K, CARTPOLE["Fmax"], CP_DOMAIN, [CP_HIDDEN],
                       CP_STATES, ["F"], [0.0], seed, 4000)
    d.net.save(OUT / "controllers/cartpole_tanh.yaml")
    path = OUT / "cartpole_tanh.yaml"
    for final in (False, True):
        path.write_text(cartpole_text(d, final))
        if not final:
            add_evidence(d, path, CP_X0, CP_DOMAIN)
    return d


def cartpole_text(d: NetDesign, final: bool) -> str:
    p = CARTPOLE
    head = net_header(d) if final else []
    theta_dd = "(g*theta - F/(mc + mp))/(l*(4/3 - mp/(mc + mp)))"
    lines = [
        "symbarrier: 1",
        "name: cartpole_tanh",
        "description: Linearised cart-pole (Barto, Sutton and Anderson 1983) with a "
        f"4-{CP_HIDDEN}-1 tanh network fitted to a saturated LQR law",
        "# Source: A. G. Barto, R. S. Sutton, C. W. Anderson, \"Neuronlike adaptive elements "
        "that can",
        "#   solve difficult learning control problems\", IEEE Trans. SMC 13(5), 1983: cart "
        "mass mc = 1 kg,",
        "#   pole mass mp = 0.1 kg, half pole length l = 0.5 m, g = 9.8 m/s^2, force |F| <= 10 "
        "N, failure",
        "#   when |x| > 2.4 m or |theta| > 12 deg.  LINEARISED at the upright equilibrium, "
        "friction dropped:",
        "#   theta'' = (g theta - F/(mc+mp)) / (l (4/3 - mp/(mc+mp))), "
        "x'' = (F - mp l theta'')/(mc+mp).",
        "# U = outside the BSA failure box (|x| <= 2.4, |theta| <= 12 deg) with the velocities",
        f"#   bounded by {CP_DOMAIN[1]:g} m/s and {CP_DOMAIN[3]:g} rad/s; "
        "the domain is that box.  LQR: Q = diag(1, 1, 10, 1), R = 1.",
        *head,
        f"states: [{', '.join(CP_STATES)}]",
        "inputs: [F]",
        f"parameters: {{g: {p['g']}, mc: {p['mc']}, mp: {p['mp']}, l: {p['l']}}}",
        "dynamics:",
        "  x: v",
        f"  v: (F - mp*l*{theta_dd})/(mc + mp)",
        "  theta: omega",
        f"  omega: {theta_dd}",
        "controller:",
        "  network: controllers/cartpole_tanh.yaml",
        "sets:",
        f"  initial: {{box: {box_text(CP_STATES, CP_X0)}}}",
        f"  unsafe:  {{outside_box: {box_text(CP_STATES, CP_DOMAIN)}}}",
        f"  domain:  {{box: {box_text(CP_STATES, CP_DOMAIN)}}}",
        "synthesis:",
        "  template: quadratic",
        "  seed_traces: 100",
        "  horizon: 10.0",
    ]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- planar quadrotor
QUAD = {"m": 0.486, "L": 0.25, "I": 0.00383, "g": 9.81}
Q_STATES = ["px", "pz", "theta", "vx", "vz", "omega"]
Q_DOMAIN = np.array([1.0, 1.0, np.pi / 4, 1.5, 1.5, 4.0])
Q_X0 = np.array([0.1, 0.1, 0.05, 0.1, 0.1, 0.1])
Q_HIDDEN = [64, 64]


def quad_ab() -> tuple[np.ndarray, np.ndarray]:
    """Linearisation at hover (rotor thrusts u1 = u2 = m g / 2) of
    ``vx' = -(u1+u2) sin(theta)/m``, ``vz' = (u1+u2) cos(theta)/m - g``,
    ``omega' = L (u1-u2)/I``."""
    q = QUAD
    A = np.zeros((6, 6))
    A[0, 3] = A[1, 4] = A[2, 5] = 1
    A[3, 2] = -q["g"]
    B = np.zeros((6, 2))
    B[4] = [1 / q["m"], 1 / q["m"]]
    B[5] = [q["L"] / q["I"], -q["L"] / q["I"]]
    return A, B


QUAD_SOURCE = [
    "#   quadrotor: x'' = -(u1+u2) sin(theta)/m, z'' = (u1+u2) cos(theta)/m - g, "
    "theta'' = L (u1-u2)/I,",
    "#   u1, u2 the rotor thrusts; parameters m = 0.486 kg, L = 0.25 m, I = 0.00383 kg m^2,",
    "#   g = 9.81 (Bouadi, Bouchoucha, Tadjine 2007, as used by FOSSIL's Quadrotor2d in "
    f"{FOSSIL},",
]
SMOOTH_R = 10.0
SMOOTH_RIDGE = 1e-4
MEASURE_OUT = ROOT / "build/measurements"


def make_quadrotor(seed: int = 0, r: float = SMOOTH_R, ridge: float = SMOOTH_RIDGE,
                   out: Path = OUT, name: str = "quadrotor2d_tanh") -> NetDesign:
    """The shipped quadrotor: a gentle LQR (``R = r I``) smoothly saturated,
    ``u_i = m g/2 + (m g/2) tanh((-K x)_i / (m g/2))`` (no kink; thrusts in ``(0, m g)``),
    fitted with ``ridge`` (low cancellation: the interval-propagated gain
    ``|W3| D2 |W2| D1 |W1|`` stays close to ``|du/dx|``).  Why this law and not the clipped
    ``R = I`` one (:func:`make_quadrotor_clipped`): docs/verifier.md, "A smooth controller"."""
    from feasibility_quadratic_form import cancellation
    A, B = quad_ab()
    K, _ = lqr(A, B, np.eye(6), r * np.eye(2))
    hover = QUAD["m"] * QUAD["g"] / 2
    d = fit_controller(name, K, hover, Q_DOMAIN, Q_HIDDEN, Q_STATES,
                       ["u1", "u2"], [hover, hover], seed, 1500, points=8000,
                       law=smooth_saturated(K, hover), ridge=ridge)
    d.law = "smoothly saturated"
    d.cancellation = cancellation(d.net, np.zeros(len(Q_STATES)))
    source = QUAD_SOURCE + [
        f"#   {FOSSIL_MODELS}).  NONLINEAR plant (sin, cos of theta).  LQR at hover: Q = I, "
        f"R = {r:g} I;",
        "#   the law u_i = m g/2 + (m g/2) tanh((-K x)_i / (m g/2)) keeps each thrust in "
        "(0, m g).",
        "#   The controller is chosen so that it can be verified: a gentle LQR, a smooth "
        "saturation",
        f"#   instead of a kink, ridge {ridge:g} in the fit; cancellation of the network at "
        "x = 0 (entry",
        f"#   sum of |W3| D2 |W2| D1 |W1| over |du/dx|): {d.cancellation:.3g}.",
    ]
    return write_quadrotor(d, "a smoothly saturated gentle LQR law around hover", source, out)


def make_quadrotor_clipped(seed: int = 0, out: Path = MEASURE_OUT) -> NetDesign:
    """The same plant and sets with the network fitted to the clipped ``R = I`` LQR law
    ``u_i = m g/2 + clip(-K x, -m g/2, m g/2)_i`` (the shipped quadrotor until the smooth law
    replaced it).  A measurement, not a benchmark: not certified (docs/verifier.md); written
    to ``out`` (default ``build/measurements/``, git-ignored)."""
    A, B = quad_ab()
    K, _ = lqr(A, B, np.eye(6), np.eye(2))
    hover = QUAD["m"] * QUAD["g"] / 2
    d = fit_controller("quadrotor2d_clipped", K, hover, Q_DOMAIN, Q_HIDDEN, Q_STATES,
                       ["u1", "u2"], [hover, hover], seed, 1500, points=8000)
    source = QUAD_SOURCE + [
        f"#   {FOSSIL_MODELS}).  NONLINEAR plant (sin, cos of theta).  LQR at hover: Q = I, "
        "R = I;",
        "#   the law u_i = m g/2 + clip(-K x, -m g/2, m g/2)_i keeps each thrust in [0, m g].",
    ]
    return write_quadrotor(d, "a saturated LQR law around hover", source, out)


def write_quadrotor(d: NetDesign, law: str, source: list[str], out: Path = OUT) -> NetDesign:
    (out / "controllers").mkdir(parents=True, exist_ok=True)
    d.net.save(out / f"controllers/{d.name}.yaml")
    path = out / f"{d.name}.yaml"
    for final in (False, True):
        path.write_text(quad_text(d, final, law, source))
        if not final:
            add_evidence(d, path, Q_X0, Q_DOMAIN, samples=500, iters=(60, 1500))
    return d


def quad_text(d: NetDesign, final: bool, law: str, source: list[str]) -> str:
    q = QUAD
    head = net_header(d) if final else []
    lines = [
        "symbarrier: 1",
        f"name: {d.name}",
        f"description: Planar quadrotor (nonlinear) with a 6-64-64-2 tanh network fitted to "
        f"{law}",
        "# Source: dynamics of R. Tedrake, Underactuated Robotics (MIT course notes), ch. 3, "
        "the planar",
        *source,
        "# U = outside the box |px|, |pz| <= 1 m, |theta| <= pi/4, |vx|, |vz| <= 1.5 m/s,",
        "#   |omega| <= 4 rad/s; the domain is that box.",
        *head,
        f"states: [{', '.join(Q_STATES)}]",
        "inputs: [u1, u2]",
        f"parameters: {{m: {q['m']}, L: {q['L']}, I: {q['I']}, g: {q['g']}}}",
        "dynamics:",
        "  px: vx",
        "  pz: vz",
        "  theta: omega",
        "  vx: -(u1 + u2)*sin(theta)/m",
        "  vz: (u1 + u2)*cos(theta)/m - g",
        "  omega: L*(u1 - u2)/I",
        "controller:",
        f"  network: controllers/{d.name}.yaml",
        "sets:",
        f"  initial: {{box: {box_text(Q_STATES, Q_X0)}}}",
        f"  unsafe:  {{outside_box: {box_text(Q_STATES, Q_DOMAIN)}}}",
        f"  domain:  {{box: {box_text(Q_STATES, Q_DOMAIN)}}}",
        "synthesis:",
        "  template: quadratic",
        "  seed_traces: 100",
        "  horizon: 10.0",
        "  # each linearisation candidate gets a quarter (100 s): the first one's band Lie "
        "query takes",
        "  # 40-50 s on a 2-core machine (docs/benchmarks.md), over the default's 30 s",
        "  verifier_budget: {seconds: 400}",
    ]
    return "\n".join(lines) + "\n"


def simulation_check(path: Path, count: int = 200, horizon: float = 20.0) -> str:
    """Simulate ``count`` seeded points of X0 (for a box X0 its vertices first) with
    symbarrier's own integrator (CVODES) and count the traces that reach U or leave the
    domain; also the largest final ``|x|``."""
    import symbarrier
    from symbarrier.simulation import simulate
    from symbarrier.system.closed_loop import build_closed_loop
    from symbarrier.system.sets import Box
    spec = symbarrier.load_model(path)
    rng = np.random.default_rng(0)
    x0 = spec.initial.sample(rng, count, spec.domain)
    if isinstance(spec.initial, Box):
        corners = np.array(list(itertools.product(*zip(spec.initial.lo, spec.initial.hi))))
        x0 = np.r_[corners, x0][:count]
    tr = simulate(build_closed_loop(spec), x0, horizon, 0.01)
    pts = tr.states.transpose(0, 2, 1)
    in_u = sum(bool(np.any(spec.unsafe.contains(p))) for p in pts)
    out = sum(not bool(np.all(spec.domain.contains(p))) for p in pts)
    bad = int(np.sum(~np.all(np.isfinite(pts), axis=(1, 2))))
    final = float(np.nanmax(np.linalg.norm(tr.states[:, :, -1], axis=1)))
    return (f"{len(x0)} traces from X0, {horizon:g} s: {in_u} reach U, {out} leave the "
            f"domain, {bad} failed to integrate; largest final |x| {final:.3g}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="*", default=["chains", "cartpole", "quadrotor"],
                   choices=["chains", "cartpole", "quadrotor", "quadrotor_clipped"])
    p.add_argument("--seed", type=int, default=0, help="seed of the fits (default 0)")
    p.add_argument("--smooth-r", type=float, default=SMOOTH_R,
                   help=f"quadrotor: LQR R = r I (default {SMOOTH_R:g}); another value writes "
                        "quadrotor2d_smooth_r<r> to build/measurements/")
    p.add_argument("--smooth-ridge", type=float, default=SMOOTH_RIDGE,
                   help=f"quadrotor: ridge of the fit (default {SMOOTH_RIDGE:g})")
    args = p.parse_args()
    (OUT / "controllers").mkdir(parents=True, exist_ok=True)
    if "chains" in args.only:
        for n in CHAINS:
            d = design_chain(n)
            print(f"{write_chain(d).relative_to(ROOT)}: l = {d.level:.6g}, U ratio "
                  f"{d.u_ratio:.4g}, face ratio {d.face_ratio:.4g}, domain {d.domain.tolist()}")
    default = args.smooth_r == SMOOTH_R and args.smooth_ridge == SMOOTH_RIDGE
    quad_out = OUT if default else MEASURE_OUT
    quad_name = "quadrotor2d_tanh" if default else \
        f"quadrotor2d_smooth_r{args.smooth_r:g}_ridge{args.smooth_ridge:g}"
    for key, make, where in (
            ("cartpole", make_cartpole, OUT),
            ("quadrotor", lambda seed: make_quadrotor(seed, args.smooth_r, args.smooth_ridge,
                                                      quad_out, quad_name), quad_out),
            ("quadrotor_clipped", make_quadrotor_clipped, MEASURE_OUT)):
        if key in args.only:
            d = make(args.seed)
            print(f"{(where / d.name).relative_to(ROOT)}.yaml: fit max {d.fit_max:.3g} RMS "
                  f"{d.fit_rms:.3g}; l = {d.level:.6g}, face ratio {d.face_ratio:.4g}, "
                  f"max dV/dt / l on the level set {d.vdot:.4g}"
                  + (f", cancellation {d.cancellation:.3g}" if d.cancellation else ""))
    for path in sorted(OUT.glob("*.yaml")):
        print(f"{path.relative_to(ROOT)}: {simulation_check(path)}")


if __name__ == "__main__":
    main()
