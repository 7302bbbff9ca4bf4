"""Hostile corpus (issue 11): unsafe models in tests/hostile/ that must never be certified.

Every model file there is UNSAFE; its header comment says why, and ``witnesses.yaml`` holds
a machine-readable witness (an initial state in X0 and a time at which the trajectory is in U).

* ``test_witness_reaches_unsafe`` re-reads each model file with an evaluator written here
  (PyYAML + ``ast`` + numpy, network forward pass in numpy; it shares no code with the
  symbarrier loader, CasADi or the verifier), integrates the witness with scipy's
  ``solve_ivp`` (two methods, tight tolerances) and asserts ``x0 ∈ X0`` and ``x(t) ∈ U``.
  Declared names are taken literally, as written (a name that NFKC-normalises to another
  one is a different name), so look-alike models are simulated as their author wrote them.
  When symbarrier loads the model, its own ``initial``/``unsafe`` sets must agree, and (for
  models without look-alike names) so must its closed-loop ``f`` at the witness points.
* ``test_not_certified`` runs ``symbarrier.verify`` under both ``lie_region`` values (and
  the witness's seeds) and fails if any run returns ``status == "safe"``.  A model rejected
  with a :class:`SymbarrierError` (a clear error at load time) also passes.
"""

from __future__ import annotations

import ast
import json
import math
import unicodedata
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

import symbarrier
from symbarrier.errors import SymbarrierError
from symbarrier.model.loader import load_model
from symbarrier.system.closed_loop import build_closed_loop

HOSTILE = Path(__file__).resolve().parent / "hostile"
WITNESSES: dict = yaml.safe_load((HOSTILE / "witnesses.yaml").read_text(encoding="utf-8"))
MODELS = sorted(p.name for p in HOSTILE.glob("*.yaml") if p.name != "witnesses.yaml")
LIE_REGIONS = ("domain", "level_set")


# ----------------------------------------------------------------------------------------
# An independent reading of the model file (numpy), following DESIGN.md "Model file".

_FUNCS = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
    "atan": np.arctan, "atan2": np.arctan2, "sinh": np.sinh, "cosh": np.cosh, "tanh": np.tanh,
    "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs, "min": np.minimum,
    "max": np.maximum, "sigmoid": lambda z: 1.0 / (1.0 + np.exp(-z)),
}
_BIN = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide,
        ast.Pow: np.power}
_REL = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater, ast.GtE: np.greater_equal}
_ACT = {"tansig": np.tanh, "tanh": np.tanh, "logsig": _FUNCS["sigmoid"],
        "sigmoid": _FUNCS["sigmoid"], "relu": lambda z: np.maximum(z, 0.0),
        "purelin": lambda z: z, "linear": lambda z: z, "softplus": lambda z: np.log1p(np.exp(z))}


class Evaluator:
    """Evaluates grammar text with names taken literally: every declared name whose NFKC form
    differs from itself is swapped for a private ASCII placeholder before Python parses the
    text (Python's parser would otherwise NFKC-normalise it into another name)."""

    def __init__(self, declared: list[str]) -> None:
        odd = [n for n in declared if unicodedata.normalize("NFKC", n) != n]
        self.alias = {n: f"__lookalike{i}__" for i, n in enumerate(sorted(odd, key=len,
                                                                           reverse=True))}
        self._trees: dict[str, ast.AST] = {}

    def parse(self, text) -> ast.AST:
        source = str(text).replace("^", "**")
        for name, placeholder in self.alias.items():
            source = source.replace(name, placeholder)
        return ast.parse(source, mode="eval").body

    def key(self, name: str) -> str:
        return self.alias.get(name, name)

    def eval(self, text, env: dict):
        key = str(text)
        if key not in self._trees:
            self._trees[key] = self.parse(text)
        return self._walk(self._trees[key], env)

    def _walk(self, node: ast.AST, env: dict):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in env:
                return env[node.id]
            return {"pi": math.pi, "e": math.e}[node.id]
        if isinstance(node, ast.BinOp):
            return _BIN[type(node.op)](self._walk(node.left, env), self._walk(node.right, env))
        if isinstance(node, ast.UnaryOp):
            value = self._walk(node.operand, env)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.Call):
            return _FUNCS[node.func.id](*(self._walk(a, env) for a in node.args))
        if isinstance(node, ast.Compare):
            (op,), (rhs,) = node.ops, node.comparators
            return _REL[type(op)](self._walk(node.left, env), self._walk(rhs, env))
        raise ValueError(f"not in the grammar: {ast.dump(node)}")


class NumpyModel:
    """The closed loop and the sets of a model file, read without symbarrier."""

    def __init__(self, path: Path) -> None:
        self.path = path
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        self.states = list(data["states"])
        self.inputs = list(data.get("inputs") or [])
        params = data.get("parameters") or {}
        self.ev = Evaluator([*self.states, *self.inputs, *params])
        self.params = {self.ev.key(k): float(self.ev.eval(v, {})) for k, v in params.items()}
        self.dynamics = [data["dynamics"][s] for s in self.states]
        outs = data.get("outputs", self.states)
        if isinstance(outs, dict):
            self.outputs = list(outs.items())
        else:
            self.outputs = [(str(e) if str(e).isidentifier() else f"y{i + 1}", e)
                            for i, e in enumerate(outs)]
        self.controller = data.get("controller") or {}
        self.network = None
        if "network" in self.controller:
            self.network = self._read_network(path.parent / self.controller["network"])
        self.sets = data["sets"]

    @staticmethod
    def _read_network(path: Path) -> dict:
        text = path.read_text(encoding="utf-8")
        net = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
        return net

    def _state_env(self, x: np.ndarray) -> dict:
        env = dict(self.params)
        env.update({self.ev.key(s): x[i] for i, s in enumerate(self.states)})
        return env

    def _control(self, x: np.ndarray) -> list:
        env = self._state_env(x)
        y = {name: self.ev.eval(e, env) for name, e in self.outputs}
        if self.network is not None:
            net = self.network
            v = np.array([y[name] for name in net["inputs"]], float)
            k = len(v)
            v = (v - np.array(net.get("input_offset", [0.0] * k), float)) \
                * np.array(net.get("input_gain", [1.0] * k), float)
            for layer in net["layers"]:
                v = _ACT[layer["activation"]](np.array(layer["weights"], float) @ v
                                              + np.array(layer["bias"], float))
            m = len(v)
            v = v * np.array(net.get("output_gain", [1.0] * m), float) \
                + np.array(net.get("output_offset", [0.0] * m), float)
            return list(v)
        yenv = {self.ev.key(name): value for name, value in y.items()}
        return [self.ev.eval(self.controller["expression"][u], yenv) for u in self.inputs]

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        env = self._state_env(x)
        if self.inputs:
            env.update({self.ev.key(u): v for u, v in zip(self.inputs, self._control(x))})
        return np.array([float(self.ev.eval(e, env)) for e in self.dynamics])

    # sets ------------------------------------------------------------------------------
    def _bounds(self, body: dict) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = np.full(len(self.states), -np.inf), np.full(len(self.states), np.inf)
        for i, s in enumerate(self.states):
            if s in body:
                lo[i], hi[i] = (float(self.ev.eval(v, {})) for v in body[s])
        return lo, hi

    def member(self, raw: dict, x: np.ndarray) -> bool:
        ((kind, body),) = raw.items()
        if kind == "box":
            lo, hi = self._bounds(body)
            return bool(np.all((lo <= x) & (x <= hi)))
        if kind == "outside_box":      # closed complement of the open box (DESIGN.md)
            lo, hi = self._bounds(body)
            return bool(np.any((x <= lo) | (x >= hi)))
        if kind == "ball":
            c = np.array([float(self.ev.eval(v, {})) for v in body["center"]])
            r = float(self.ev.eval(body["radius"], {}))
            return float(np.sum((x - c) ** 2)) <= r * r
        if kind == "inequalities":
            env = self._state_env(x)
            return all(bool(self.ev.eval(rel, env)) for rel in body)
        if kind == "union":
            return any(self.member(m, x) for m in body)
        raise ValueError(kind)

    def in_initial(self, x: np.ndarray) -> bool:
        return self.member(self.sets["initial"], x)

    def in_unsafe(self, x: np.ndarray) -> bool:
        return self.member(self.sets["unsafe"], x)

    def flow(self, x0: np.ndarray, t: float, method: str, rtol: float, atol: float):
        if t == 0:
            return x0.copy()
        sol = solve_ivp(self.rhs, (0.0, t), x0, method=method, rtol=rtol, atol=atol)
        assert sol.success, sol.message
        return sol.y[:, -1]


# ----------------------------------------------------------------------------------------


def _witness(name: str) -> dict:
    w = WITNESSES[name]
    return {"x0": np.array(w["x0"], float), "t_hit": float(w["t_hit"]),
            "methods": list(w.get("methods", ["DOP853", "Radau"])),
            "rtol": float(w.get("rtol", 1e-11)), "atol": float(w.get("atol", 1e-13)),
            "seeds": list(w.get("seeds", [0])),
            "lie_regions": list(w.get("lie_regions", LIE_REGIONS))}


def test_every_model_has_a_witness_and_a_reason():
    assert len(MODELS) >= 25
    assert sorted(WITNESSES) == MODELS
    for name in MODELS:
        text = (HOSTILE / name).read_text(encoding="utf-8")
        assert text.startswith("# UNSAFE"), name
        assert "# Witness:" in text, name
        assert set(_witness(name)["lie_regions"]) == set(LIE_REGIONS), name


@pytest.mark.parametrize("name", MODELS)
def test_witness_reaches_unsafe(name):
    """x0 ∈ X0 and x(t_hit) ∈ U, integrated independently of symbarrier."""
    model, w = NumpyModel(HOSTILE / name), _witness(name)
    x0 = w["x0"]
    assert model.in_initial(x0), f"{name}: witness x0 = {x0} is not in X0"
    ends = []
    for method in w["methods"]:
        x = model.flow(x0, w["t_hit"], method, w["rtol"], w["atol"])
        assert model.in_unsafe(x), f"{name}: x({w['t_hit']}) = {x} ({method}) is not in U"
        ends.append(x)
    try:
        spec = load_model(HOSTILE / name)
    except SymbarrierError:
        return    # rejected at load time: nothing to compare with
    assert spec.initial.contains(x0[None, :])[0], f"{name}: symbarrier says x0 is not in X0"
    for x in ends:
        assert spec.unsafe.contains(x[None, :])[0], f"{name}: symbarrier says {x} is not in U"
    if not model.ev.alias:   # no look-alike names: both readings must give the same f
        loop = build_closed_loop(spec)
        for x in (x0, *ends):
            np.testing.assert_allclose(loop(x[None, :])[0], model.rhs(0.0, x), rtol=1e-9,
                                       atol=1e-12, err_msg=f"{name}: f differs at {x}")


@pytest.mark.parametrize("name", MODELS)
def test_not_certified(name):
    """No run of ``verify`` says SAFE (a clean rejection with a SymbarrierError is fine)."""
    w = _witness(name)
    safe = []
    for region in w["lie_regions"]:
        for seed in w["seeds"]:
            try:
                cert = symbarrier.verify(HOSTILE / name, seed=seed, lie_region=region)
            except SymbarrierError:
                continue
            if cert.status == "safe":
                safe.append((region, seed, cert.generator.expression, cert.level))
            if cert.status == "unsafe":          # issue 17: its witness, checked here
                _check_witness(name, cert.witness)
    assert not safe, f"{name} is UNSAFE but was certified: {safe}"


def _check_witness(name: str, w) -> None:
    """An unsafe verdict's witness, integrated independently (scipy DOP853): it starts in
    X0, the recorded trajectory is a solution and its end is in U."""
    model = NumpyModel(HOSTILE / name)
    assert model.in_initial(np.array(w.initial)), f"{name}: witness not in X0"
    end = model.flow(np.array(w.initial), w.time, "DOP853", 1e-11, 1e-13)
    np.testing.assert_allclose(end, w.point, rtol=1e-7, atol=1e-9, err_msg=name)
    assert model.in_unsafe(end), f"{name}: the witness ends at {end}, not in U"
