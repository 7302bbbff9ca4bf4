"""An independent check of a certificate: W is rebuilt from ``generator.expression`` with a
small numpy evaluator written here (not symbarrier's grammar), then every condition is
tested at many random points."""

from __future__ import annotations

import ast

import numpy as np

FUNCS = {"sin": np.sin, "cos": np.cos, "tanh": np.tanh, "exp": np.exp, "sqrt": np.sqrt}


def evaluate(expression: str, env: dict[str, np.ndarray]) -> np.ndarray:
    """Evaluate a grammar expression with numpy (numbers, names, + - * / ^, calls)."""
    tree = ast.parse(expression.replace("^", "**"), mode="eval").body

    def ev(node):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return env[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -ev(node.operand)
        if isinstance(node, ast.BinOp):
            a, b = ev(node.left), ev(node.right)
            return {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
                    ast.Div: np.divide, ast.Pow: np.power}[type(node.op)](a, b)
        if isinstance(node, ast.Call):
            return FUNCS[node.func.id](*[ev(a) for a in node.args])
        raise ValueError(f"unexpected syntax {ast.dump(node)}")

    return ev(tree)


def w_and_gradient(cert, X: np.ndarray, h: float = 1e-6):
    env = {s: X[:, i] for i, s in enumerate(cert.states)}
    W = evaluate(cert.generator.expression, env)
    grad = []
    for i, s in enumerate(cert.states):
        up = dict(env, **{s: X[:, i] + h})
        dn = dict(env, **{s: X[:, i] - h})
        grad.append((evaluate(cert.generator.expression, up)
                     - evaluate(cert.generator.expression, dn)) / (2 * h))
    return W, np.array(grad).T


def sampled_violations(spec, loop, cert, points: int = 100_000, seed: int = 0) -> dict:
    """Counts of sampled points violating each condition (all should be 0)."""
    rng = np.random.default_rng(seed)
    D = spec.domain
    X = rng.uniform(D.lo, D.hi, size=(points, D.lo.size))
    W, gW = w_and_gradient(cert, X)
    region = ~spec.initial.contains(X) & ~spec.unsafe.contains(X)
    lie = np.sum(gW * loop(X), axis=1)
    out = {}
    if cert.lie_region == "domain":
        out["lie"] = int(np.sum(region & ~(lie < -cert.gamma * 0.5)))
    else:   # near the level set only: a band of half-width 1e-3 l
        band = region & (np.abs(W - cert.level) < 1e-3 * abs(cert.level))
        out["lie"] = int(np.sum(band & ~(lie < 0)))
    x0 = spec.initial.sample(rng, points // 4, D)
    out["initial"] = int(np.sum(~(evaluate(cert.generator.expression,
                                           {s: x0[:, i] for i, s in enumerate(cert.states)})
                                  < cert.level)))
    faces = np.concatenate([rng.uniform(lo, hi, size=(points // (2 * D.lo.size), D.lo.size))
                            for lo, hi in D.faces()])
    unsafe_pts = X[spec.unsafe.contains(X)]
    P = np.concatenate([faces, unsafe_pts])
    WP = evaluate(cert.generator.expression, {s: P[:, i] for i, s in enumerate(cert.states)})
    out["unsafe"] = int(np.sum(~(WP > cert.level)))
    return out
