"""Networks, closed loop, sets and simulation against independent references."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from symbarrier.model.loader import load_model
from symbarrier.simulation import simulate
from symbarrier.system.activations import ACTIVATIONS
from symbarrier.system.closed_loop import build_closed_loop
from symbarrier.system.network import Layer, Network, load_network
from symbarrier.system.sets import Ball, Box, Inequalities, OutsideBox, Union

from .conftest import MODELS

REF = {"tanh": np.tanh, "sigmoid": lambda z: 1 / (1 + np.exp(-z)),
       "relu": lambda z: np.maximum(z, 0), "linear": lambda z: z,
       "softplus": lambda z: np.log1p(np.exp(z))}


def _random_net(rng, acts, sizes=(2, 7, 5, 1)):
    layers = tuple(Layer(rng.normal(size=(sizes[k + 1], sizes[k])), rng.normal(size=sizes[k + 1]),
                         acts[k]) for k in range(len(sizes) - 1))
    return Network(("y1", "y2"), ("u",), layers, rng.normal(size=2), rng.uniform(0.5, 2, 2),
                   np.array([1.7]), np.array([-0.2]))


def _numpy_forward(net, Y):
    v = (Y - net.input_offset) * net.input_gain
    for L in net.layers:
        v = REF[ACTIVATIONS[L.activation].name](v @ L.weights.T + L.bias)
    return v * net.output_gain + net.output_offset


@pytest.mark.parametrize("act", sorted(ACTIVATIONS))
def test_network_sx_matches_numpy(act):
    rng = np.random.default_rng(1)
    net = _random_net(rng, [act, act, "purelin"])
    y = ca.SX.sym("y", 2)
    f = ca.Function("h", [y], [net.sx(y)])
    Y = rng.uniform(-3, 3, size=(200, 2))
    got = np.asarray(f(Y.T)).T
    np.testing.assert_allclose(got, _numpy_forward(net, Y), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(net.forward(Y), _numpy_forward(net, Y), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("suffix", [".yaml", ".json", ".npz"])
def test_network_file_round_trip(tmp_path, suffix):
    rng = np.random.default_rng(2)
    net = _random_net(rng, ["tansig", "logsig", "purelin"])
    path = tmp_path / f"net{suffix}"
    if suffix == ".npz":
        arrays = {f"W{k + 1}": L.weights for k, L in enumerate(net.layers)}
        arrays.update({f"b{k + 1}": L.bias for k, L in enumerate(net.layers)})
        np.savez(path, activations=np.array([L.activation for L in net.layers]),
                 inputs=np.array(net.inputs), input_offset=net.input_offset,
                 input_gain=net.input_gain, output_gain=net.output_gain,
                 output_offset=net.output_offset, **arrays)
    else:
        net.save(path)
    back = load_network(path)
    Y = rng.uniform(-2, 2, size=(50, 2))
    assert np.array_equal(back.forward(Y), net.forward(Y))   # exact: doubles round-trip


def test_closed_loop_values_and_jacobian():
    spec = load_model(MODELS / "dubins/dubins_tanh_expr.yaml")
    loop = build_closed_loop(spec)
    rng = np.random.default_rng(3)
    X = rng.uniform([-5, -1.5], [5, 1.5], size=(100, 2))
    d, th = X[:, 0], X[:, 1]
    tr = np.pi / 4
    want = np.c_[-np.sin(tr - th) * np.cos(tr) + np.cos(tr - th) * np.sin(tr),
                 -np.tanh(0.5 * d + 2 * th)]
    np.testing.assert_allclose(loop(X), want, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(want[:, 0], np.sin(th), atol=1e-12)  # V sin(theta_err)
    for x in X[:5]:
        J = np.asarray(loop.jacobian(x))
        s = 1 - np.tanh(0.5 * x[0] + 2 * x[1]) ** 2
        np.testing.assert_allclose(J, [[0, np.cos(x[1])], [-0.5 * s, -2 * s]], atol=1e-12)
    from symbarrier.graph.instructions import op_codes
    assert "OP_CALL" not in op_codes(loop.f)


def test_network_closed_loop_has_no_calls():
    spec = load_model(MODELS / "dubins/dubins_small_net.yaml")
    loop = build_closed_loop(spec)
    from symbarrier.graph.instructions import op_codes
    assert "OP_CALL" not in op_codes(loop.f) and "OP_TANH" in op_codes(loop.f)
    X = np.array([[1.0, 0.2], [-3.0, 1.0]])
    net = spec.controller.network
    np.testing.assert_allclose(loop(X)[:, 1], -net.forward(X)[:, 0], rtol=1e-12)


def _boxes(rng, n=400):
    c = rng.uniform(-3, 3, size=(n, 2))
    w = rng.uniform(0, 1.5, size=(n, 2)) * (rng.uniform(size=(n, 1)) > 0.1)
    return c - w, c + w


def _ineq():
    x = ca.SX.sym("x", 2)
    g = ca.Function("g", [x], [ca.vertcat(x[0] ** 2 + x[1] ** 2 - 4, x[1] - x[0])])
    return Inequalities(("x1^2 + x2^2 <= 4", "x2 <= x1"), g, (False, False))


SETS = [Box(np.array([-1.0, -0.5]), np.array([1.0, 2.0])),
        OutsideBox(Box(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))),
        Ball(np.array([0.5, -0.5]), 1.3), _ineq()]
SETS.append(Union((SETS[0], SETS[2])))


@pytest.mark.parametrize("s", SETS, ids=lambda s: s.kind)
def test_set_classify_is_sound(s):
    rng = np.random.default_rng(4)
    lo, hi = _boxes(rng)
    inside, outside = s.classify(lo, hi)
    assert not np.any(inside & outside)
    for b in range(len(lo)):
        P = rng.uniform(lo[b], hi[b], size=(200, 2))
        P = np.r_[P, [lo[b], hi[b]]]
        member = s.contains(P)
        if inside[b]:
            assert member.all()
        if outside[b]:
            assert not member.any()
    assert inside.any() and outside.any()   # the test can fail on a useless classifier


def _formula_set():
    """An SMT-reader set: ``x1^2 + x2^2 - 4 <= 0 or (x2 - x1 < 0 and x1 - 1 = 0)``."""
    from symbarrier.system.sets import FormulaSet
    x = ca.SX.sym("x", 2)
    g = ca.Function("g", [x], [ca.vertcat(x[0] ** 2 + x[1] ** 2 - 4, x[1] - x[0], x[0] - 1)])
    tree = ("or", (("atom", 0), ("and", (("atom", 1), ("atom", 2)))))
    return FormulaSet(x, tree, ("le", "lt", "eq"), g)


@pytest.mark.parametrize("s", [*SETS, _formula_set()], ids=lambda s: s.kind)
def test_set_classify_rigorous_is_sound(s):
    """The arb (or exact) one-box classification every set kind has for the re-check is sound
    on sampled points and decides some boxes each way (it may decide fewer boxes than the
    float ``classify``: the arb ball of ``(x - c)^2`` is wider where ``x - c`` straddles 0)."""
    rng = np.random.default_rng(7)
    lo, hi = _boxes(rng, 150)
    found = np.zeros(2, bool)
    for b in range(len(lo)):
        r_in, r_out = s.classify_rigorous(lo[b], hi[b])
        assert isinstance(r_in, bool) and isinstance(r_out, bool) and not (r_in and r_out)
        member = s.contains(np.r_[rng.uniform(lo[b], hi[b], size=(100, 2)), [lo[b], hi[b]]])
        assert (not r_in or member.all()) and (not r_out or not member.any())
        found |= (r_in, r_out)
    assert found.all()   # the test can fail on a classifier that never decides


def test_a_set_kind_without_a_rigorous_classification_cannot_exist():
    from symbarrier.system.sets import StateSet

    class Half(StateSet):   # float methods only
        def contains(self, X):
            return X[:, 0] <= 0

        def classify(self, lo, hi):
            return hi[:, 0] <= 0, lo[:, 0] > 0

        def formula(self, x):
            return ("le", x[0])

    with pytest.raises(TypeError, match="classify_rigorous"):
        Half()


@pytest.mark.parametrize("s", SETS, ids=lambda s: s.kind)
def test_set_sampling(s):
    dom = Box(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    X = s.sample(np.random.default_rng(5), 300, dom)
    assert X.shape == (300, 2) and s.contains(X).all() and dom.contains(X).all()


def test_set_formulas_match_membership():
    x = ca.SX.sym("x", 2)
    rng = np.random.default_rng(6)
    P = rng.uniform(-3, 3, size=(300, 2))

    def holds(formula, p):
        kind = formula[0]
        if kind in ("and", "or"):
            parts = [holds(f, p) for f in formula[1]]
            return all(parts) if kind == "and" else any(parts)
        v = float(ca.Function("v", [x], [formula[1]])(p))
        return v < 0 if kind == "lt" else v <= 0

    for s in SETS:
        f = s.formula(x)
        assert [holds(f, p) for p in P] == list(s.contains(P))


def test_simulation_matches_linear_solution(write_yaml):
    path = write_yaml("""\
symbarrier: 1
states: [x1, x2]
dynamics: {x1: x2, x2: -2*x1 - 0.5*x2}
sets:
  initial: {box: {x1: [-1, 1], x2: [-1, 1]}}
  unsafe: {outside_box: {x1: [-4, 4], x2: [-4, 4]}}
  domain: {box: {x1: [-4, 4], x2: [-4, 4]}}
""")
    loop = build_closed_loop(load_model(path))
    A = np.array([[0, 1], [-2, -0.5]])
    x0 = np.random.default_rng(7).uniform(-1, 1, size=(6, 2))
    for method, tol in (("cvodes", 1e-6), ("rk4", 1e-5)):
        tr = simulate(loop, x0, 5.0, 0.25, method=method, rtol=1e-10, atol=1e-12)
        assert tr.states.shape == (6, 2, 21)
        for k, t in enumerate(tr.timepts):
            want = x0 @ expm(A * t).T
            np.testing.assert_allclose(tr.states[:, :, k], want, atol=tol)


def test_simulation_is_reproducible_and_masks_blowups(write_yaml):
    path = write_yaml("""\
symbarrier: 1
states: [x]
dynamics: {x: x^2}
sets:
  initial: {box: {x: [-1, 1]}}
  unsafe: {outside_box: {x: [-4, 4]}}
  domain: {box: {x: [-4, 4]}}
""")
    loop = build_closed_loop(load_model(path))
    tr = simulate(loop, np.array([[2.0], [-1.0]]), 2.0, 0.1, method="rk4")
    assert np.isnan(tr.states[0, 0, -1])            # x' = x^2 from 2 blows up at t = 0.5
    assert np.isfinite(tr.states[1]).all()
    np.testing.assert_allclose(tr.states[1, 0, -1], -1 / (1 + 2.0), rtol=1e-6)


def test_network_simulation_uses_matrix_graph_with_same_values():
    """The MX right-hand side of a network loop gives the SX loop's trajectories."""
    import casadi as ca
    spec = load_model(MODELS / "dubins/dubins_small_net.yaml")
    loop = build_closed_loop(spec)
    x, xdot = loop.ode()
    assert isinstance(x, ca.MX)
    x0 = np.array([[3.0, -1.0], [-4.0, 1.2]])
    tr = simulate(loop, x0, 4.0, 0.5, rtol=1e-10, atol=1e-12)
    ref = ca.integrator("ref", "cvodes", {"x": loop.x, "ode": loop.f_sx}, 0.0,
                        tr.timepts[1:], {"abstol": 1e-12, "reltol": 1e-10})
    for k in range(2):
        want = np.asarray(ref(x0=x0[k])["xf"])
        np.testing.assert_allclose(tr.states[k, :, 1:], want, atol=1e-7)
