"""The activation table, walked row by row, and a row added in the test reaching every consumer.

Reference: the row's SX form (the truth of the closed loop) evaluated on its SSA graph with
mpmath (:data:`symbarrier.interval.pointwise.POINT`, without the double overflow cap, so
``softplus(800) = 800``) at ``60 + |z| / ln 10`` digits (``1 + exp(-|z|)`` needs that many to
keep 60 of ``exp(-|z|)``); its derivative is CasADi's SX Jacobian evaluated the same way.
"""

from __future__ import annotations

import math

import casadi as ca
import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import symbarrier.interval as iv
from symbarrier.graph.instructions import read
from symbarrier.graph.ops import op_info
from symbarrier.graph.program import compile_function
from symbarrier.interval.pointwise import POINT
from symbarrier.system.activations import ACTIVATIONS, TABLE, Activation
from symbarrier.system.enclosures import NetworkFactor
from symbarrier.system.enclosures_arb import NetworkArb
from symbarrier.system.network import Layer, Network, load_network

SETTINGS = settings(derandomize=True, max_examples=40, deadline=None)


# -- two rows that exist only in this test ---------------------------------------------------
def _softsign_arb(z):
    from symbarrier.interval import rigorous as rg
    d = 1 + rg.fabs(z)
    return z / d, 1 / (d * d)


def _one_plus_abs(z):
    return iv.add(iv.const(np.ones_like(z[0])), iv.fabs(z))


SOFTSIGN = Activation(   # z / (1 + |z|): C1, increasing, derivative 1 / (1 + |z|)^2
    "softsign", ("fake_softsign",), lambda z: z / (1 + ca.fabs(z)),
    lambda z: z / (1 + np.abs(z)), lambda z: iv.div(z, _one_plus_abs(z)),
    lambda z, a: iv.inv(iv.sq(_one_plus_abs(z))), _softsign_arb)


def _step_arb(z):
    from flint import arb

    from symbarrier.interval import rigorous as rg
    return rg.lt(arb(0), z), arb(0)


STEP = Activation(       # 1 where z > 0: a jump at 0 (switches the mean-value form off)
    "step", (), lambda z: z > 0, lambda z: (z > 0).astype(float),
    lambda z: iv.lt(iv.const(np.zeros_like(z[0])), z), lambda z, a: iv.const(np.zeros_like(z[0])),
    _step_arb, smooth="jump")

ROWS = [*TABLE, SOFTSIGN, STEP]


@pytest.fixture
def fake_rows(monkeypatch):
    """SOFTSIGN and STEP in the table, for this test only (nothing else is edited)."""
    for row in (SOFTSIGN, STEP):
        for name in row.names:
            monkeypatch.setitem(ACTIVATIONS, name, row)


# -- the mpmath reference ------------------------------------------------------------------
def _mp_eval(f: ca.Function, z: float):
    """The SX Function ``f(z)`` (one scalar output) at ``z``, in mpmath, uncapped."""
    g = read(f)
    vals = []
    with mp.workdps(60 + int(abs(z) / math.log(10))):
        for node in g.nodes:
            if node.kind == "input":
                vals.append(mp.mpf(z))
            elif node.kind == "const":
                vals.append(mp.mpf(node.payload))
            else:
                vals.append(POINT[op_info(node.code).rule](*[vals[a] for a in node.args]))
        out = g.outputs[0][0]
        return mp.mpf(0) if out is None else +vals[out]


_FUNCS: dict[str, tuple[ca.Function, ca.Function]] = {}


def _functions(row: Activation) -> tuple[ca.Function, ca.Function]:
    """``(act, act')`` as SX Functions of a scalar ``z`` (derivative by CasADi AD)."""
    if row.name not in _FUNCS:
        z = ca.SX.sym("z")
        a = row.sx(z)
        _FUNCS[row.name] = (ca.Function("a", [z], [a]), ca.Function("d", [z], [ca.jacobian(a, z)]))
    return _FUNCS[row.name]


def reference(row: Activation, z: float):
    f, d = _functions(row)
    return _mp_eval(f, z), _mp_eval(d, z)


def _in(lo: float, value, hi: float) -> bool:
    """``lo <= value <= hi`` up to the reference's own error (1e-50 relative: a bound off by
    one double ulp, ~1e-16 relative, still fails)."""
    with mp.workdps(80):
        tol = mp.mpf(10) ** -50 * abs(value)
        return mp.mpf(lo) - tol <= value <= mp.mpf(hi) + tol


def _exact(v) -> mp.mpf:
    """An exact arb (a midpoint or radius) as an mpf."""
    man, exp = v.man_exp()
    with mp.workprec(max(64, int(man).bit_length() + 8)):
        return mp.mpf((int(man), int(exp)))


def _ball_has(ball, value) -> bool:
    """``value`` lies in the arb ``ball`` (up to 1e-50 relative, as :func:`_in`)."""
    from symbarrier.interval import rigorous as rg
    if rg.is_whole(ball):
        return True
    with mp.workdps(80):
        mid, rad = _exact(ball.mid()), _exact(ball.rad())
        tol = mp.mpf(10) ** -50 * abs(value)
        return mid - rad - tol <= value <= mid + rad + tol


ZS = st.one_of(st.floats(-6, 6), st.floats(-800, 800), st.sampled_from(
    [0.0, -0.0, 1e-300, -1e-300, 5e-324, 36.0, -36.0, 709.0, -745.0, 1e5, -1e5]))


# -- every row -------------------------------------------------------------------------------
def test_names_are_unique_and_the_table_is_the_lookup():
    canonical = [row.name for row in TABLE]
    assert len(set(canonical)) == len(canonical)
    assert list(ACTIVATIONS) == ["tansig", "tanh", "logsig", "sigmoid", "relu", "purelin",
                                 "linear", "softplus"]   # the order error messages list
    for row in TABLE:
        assert row.monotone in ("inc", "none") and row.smooth in ("c1", "c0", "jump")
        for name in row.names:
            assert ACTIVATIONS[name] is row


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.name)
@SETTINGS
@given(z=ZS)
def test_point_forms_agree_with_mpmath(row, z):
    """numpy, arb (value and derivative) and the float SX form against the mpmath SX value."""
    value, slope = reference(row, z)
    with np.errstate(all="ignore"):
        got = float(row.numpy(np.array([z]))[0])
    assert abs(mp.mpf(got) - value) <= 1e-15 * abs(value) + 1e-300, (got, value)
    if abs(z) <= 30:   # SX in doubles: log(1 + exp(z)) cancels for z < 0, overflows past 709
        sx = float(_functions(row)[0](z))
        assert abs(mp.mpf(sx) - value) <= 1e-15 * (1 + abs(value)), (sx, value)
    from symbarrier.interval import rigorous as rg
    a, d = row.arb(rg.const(z))
    assert _ball_has(a, value)
    if row.smooth == "c1" or z != 0:
        assert _ball_has(d, slope)
    elif row.smooth == "c0":    # at the kink: the Clarke gradient [0, 1]
        assert _ball_has(d, mp.mpf(0)) and _ball_has(d, mp.mpf(1))


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.name)
@SETTINGS
@given(a=ZS, b=ZS, ts=st.lists(st.floats(0, 1), min_size=1, max_size=6))
def test_interval_forms_enclose_the_values(row, a, b, ts):
    """Over ``[lo, hi]``: ``interval`` contains act(z) and ``derivative`` act'(z) (Clarke
    gradient where act is not differentiable) for points z of the box; monotone rows are
    ordered at the ends."""
    lo, hi = min(a, b), max(a, b)
    box = (np.array([lo]), np.array([hi]))
    vlo, vhi = (float(e[0]) for e in row.interval(box))
    dlo, dhi = (float(np.asarray(e).ravel()[0]) for e in
                row.derivative(box, row.interval(box)))
    for t in [0.0, 1.0, *ts]:
        z = min(max(lo + t * (hi - lo), lo), hi)
        value, slope = reference(row, z)
        assert _in(vlo, value, vhi), (z, value, vlo, vhi)
        if row.smooth == "c1" or z != 0:
            assert _in(dlo, slope, dhi), (z, slope, dlo, dhi)
        elif row.smooth == "c0":
            assert dlo <= 0 and dhi >= 1   # the generalized gradient at the kink
    if row.monotone == "inc":
        assert reference(row, lo)[0] <= reference(row, hi)[0]


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.name)
def test_declared_continuity_matches_the_sx_form(row):
    """A row whose SX form has a discontinuous op must say so (the enclosures then switch the
    mean-value form off); ``c1`` rows have only ``c1`` ops or ``fabs`` / ``fmax`` kinks that
    the formula smooths out (checked: the derivative is continuous at 0)."""
    f, d = _functions(row)
    assert compile_function(f).continuous == row.continuous
    if row.smooth == "c1":
        left, right = (_mp_eval(d, z) for z in (-1e-12, 1e-12))
        assert abs(left - right) < 1e-6


# -- a new row reaches the network code and both enclosures ----------------------------------
def _network(rng, act):
    sizes = (2, 5, 3, 1)
    acts = [act, "tansig", "purelin"]
    layers = tuple(Layer(rng.normal(0, 1.0, (sizes[k + 1], sizes[k])),
                         rng.normal(0, 1.0, sizes[k + 1]), acts[k]) for k in range(3))
    return Network(("y1", "y2"), ("u",), layers, np.zeros(2), np.ones(2), np.ones(1),
                   np.zeros(1))


@pytest.mark.parametrize("name", ["softsign", "fake_softsign"])
def test_a_row_added_in_the_test_is_picked_up_everywhere(fake_rows, tmp_path, name):
    rng = np.random.default_rng(3)
    net = _network(rng, name)
    path = tmp_path / "net.yaml"
    net.save(path)
    assert load_network(path).layers[0].activation == name      # the reader accepts it
    x = ca.SX.sym("x", 2)
    y = ca.vertcat(x[0] + 0.5 * ca.sin(x[1]), x[1] * x[0])
    u_sx = net.sx(y)
    assert "OP_FABS" in {f for f in _ops(ca.Function("u", [x], [u_sx]))}   # SX form used
    u_f = ca.Function("u", [x], [u_sx, ca.jacobian(u_sx, x)])
    c = rng.uniform(-2, 2, (6, 2))
    Y = np.asarray(ca.Function("y", [x], [y])(c.T)).T
    np.testing.assert_allclose(net.forward(Y)[:, 0], [float(u_f(ci)[0]) for ci in c],
                               rtol=1e-12, atol=1e-12)                  # numpy form used
    factor = NetworkFactor(net, x, y)
    lo, hi = c - 0.05, c + 0.05
    (ulo, uhi), (Jlo, Jhi), jump = factor.enclose(lo, hi, jumps=True)
    assert not jump.any()
    rigorous = NetworkArb(factor)
    from symbarrier.interval import rigorous as rg
    for b in range(len(c)):
        ua, Ja, jump_arb = rigorous.enclose(list(zip(lo[b], hi[b])), jumps=True)
        assert jump_arb is False
        for p in lo[b] + (hi[b] - lo[b]) * rng.uniform(size=(20, 2)):
            u, J = (np.asarray(v) for v in u_f(p))
            assert ulo[b, 0] <= u[0, 0] <= uhi[b, 0]
            assert np.all(Jlo[b] <= J) and np.all(J <= Jhi[b])
            tol = 64 * np.finfo(float).eps * (1 + abs(u[0, 0]))
            alo, ahi = rg.from_arb(ua[0])
            assert alo - tol <= u[0, 0] <= ahi + tol
            for i in range(2):
                jlo, jhi = rg.from_arb(Ja[0][i])
                assert jlo - tol <= J[0, i] <= jhi + tol


def test_a_discontinuous_row_reports_jumps_in_both_enclosures(fake_rows):
    net = _network(np.random.default_rng(4), "step")
    x = ca.SX.sym("x", 2)
    factor = NetworkFactor(net, x, x)
    lo, hi = np.array([[0.1, 0.1], [2.0, -3.0]]), np.array([[0.2, 0.2], [2.5, -2.0]])
    *_, jump = factor.enclose(lo, hi, jumps=True)
    assert jump.tolist() == [True, True]
    assert NetworkArb(factor).enclose([(0.1, 0.2), (0.1, 0.2)], jumps=True)[2] is True
    tanh_net = _network(np.random.default_rng(4), "tanh")     # the control: no jump
    assert not NetworkFactor(tanh_net, x, x).enclose(lo, hi, jumps=True)[2].any()


def test_an_unknown_name_lists_the_table(tmp_path):
    from symbarrier.errors import ModelFileError
    path = tmp_path / "net.yaml"
    _network(np.random.default_rng(5), "softsign").save(path)    # softsign is not a row
    with pytest.raises(ModelFileError, match="unknown activation 'softsign'.*tansig, tanh"):
        load_network(path)


def _ops(f: ca.Function) -> set[str]:
    from symbarrier.graph.instructions import op_codes
    return op_codes(f)


def test_the_table_module_has_no_other_lookup():
    """Consumers read the table only: no name -> form if-chain is left in the network code."""
    import inspect

    import symbarrier.system.enclosures as enc
    import symbarrier.system.enclosures_arb as enc_arb
    import symbarrier.system.network as network
    for module in (network, enc, enc_arb):
        source = inspect.getsource(module)
        for row in TABLE:
            assert f'"{row.name}"' not in source, (module.__name__, row.name)
