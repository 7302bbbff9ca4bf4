"""The conditions layer: the region tests of a Query (points and boxes), the band projection,
the region of the Lie condition, and the layer's imports (downward only)."""

from __future__ import annotations

import ast
from pathlib import Path

import casadi as ca
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from symbarrier.conditions.band import band_and_gradient, project_to_band
from symbarrier.conditions.barrier import lie_query
from symbarrier.conditions.query import Query
from symbarrier.system.sets import Ball, Box, OutsideBox

SETTINGS = dict(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])
X = ca.SX.sym("x", 2)
ROOT = Path(__file__).resolve().parent.parent
coord = st.floats(-2.0, 2.0, allow_nan=False)
box = st.tuples(coord, coord, coord, coord).map(
    lambda t: (np.array([min(t[0], t[1]), min(t[2], t[3])]),
               np.array([max(t[0], t[1]), max(t[2], t[3])])))


def _query(search, center, radius, ex_lo, ex_hi, band: bool) -> Query:
    band_sx = X[0] ** 2 + X[1] ** 2 - 1.0 if band else None
    return Query("q", X, X[0] - X[1], tuple(search), (Ball(np.array(center), radius),),
                 (Box(ex_lo, ex_hi),), band_sx)


@settings(max_examples=60, **SETTINGS)
@given(search=st.lists(box, min_size=1, max_size=3), center=st.tuples(coord, coord),
       radius=st.floats(0.1, 2.0), ex=box, band=st.booleans(), tol=st.sampled_from([1e-9, 0.3]),
       seed=st.integers(0, 2**31 - 1))
def test_region_tests_follow_the_definition(search, center, radius, ex, band, tol, seed):
    """in_region = (in some search box) ∧ (in the ball) ∧ (not in the excluded box)
    ∧ (|x1^2 + x2^2 - 1| <= tol (1 + max|x_i|) |grad| when there is a band: within
    ``tol (1 + max|x_i|)`` of it to first order, :func:`near_band`), point by point."""
    q = _query(search, center, radius, *ex, band)
    P = np.random.default_rng(seed).uniform(-2.5, 2.5, size=(400, 2))
    P = np.concatenate([P, *(np.array(b) for b in search)])        # box corners too
    want = []
    for p in P:
        ok = any(lo[0] <= p[0] <= hi[0] and lo[1] <= p[1] <= hi[1] for lo, hi in search)
        ok &= (p[0] - center[0]) ** 2 + (p[1] - center[1]) ** 2 <= radius ** 2
        ok &= not (ex[0][0] <= p[0] <= ex[1][0] and ex[0][1] <= p[1] <= ex[1][1])
        if band:
            grad = 2.0 * np.hypot(p[0], p[1])
            ok &= abs(p[0] ** 2 + p[1] ** 2 - 1.0) <= tol * (1.0 + max(abs(p[0]),
                                                                     abs(p[1]))) * grad
        want.append(ok)
    np.testing.assert_array_equal(q.in_region(P, band_tol=tol), np.array(want))
    mask, g = q.violations(P, band_tol=tol)
    np.testing.assert_array_equal(mask, np.array(want) & (P[:, 0] - P[:, 1] >= 0))
    np.testing.assert_allclose(g, P[:, 0] - P[:, 1])


def test_violations_count_nan_and_ignore_points_outside():
    """A NaN goal in the region is a violation; goal >= 0 outside the search box is not."""
    q = Query("sqrt", X, ca.sqrt(X[0]) - 1.0, ((np.array([-2.0, -1.0]), np.array([5.0, 1.0])),))
    P = np.array([[-1.0, 0.0], [4.0, 0.0], [0.25, 0.0], [9.0, 0.0], [4.0, 2.0]])
    mask, g = q.violations(P)
    assert mask.tolist() == [True, True, False, False, False]
    assert np.isnan(g[0]) and g[1] == 1.0 and g[2] == -0.5
    assert q.violations(np.zeros((0, 2)))[0].shape == (0,)


@settings(max_examples=60, **SETTINGS)
@given(boxes=st.lists(box, min_size=1, max_size=8), center=st.tuples(coord, coord),
       radius=st.floats(0.1, 2.0), ex=box, seed=st.integers(0, 2**31 - 1))
def test_may_meet_sets_never_drops_a_box_with_region_points(boxes, center, radius, ex, seed):
    """A box marked ``False`` (certainly outside the sets) holds no point in the sets: 300
    random points and the corners of each such box are checked."""
    q = _query([(np.full(2, -3.0), np.full(2, 3.0))], center, radius, *ex, band=False)
    lo = np.array([b[0] for b in boxes])
    hi = np.array([b[1] for b in boxes])
    keep = q.may_meet_sets(lo, hi)
    rng = np.random.default_rng(seed)
    for k in np.flatnonzero(~keep):
        P = np.concatenate([rng.uniform(lo[k], hi[k], size=(300, 2)),
                            Box(lo[k], hi[k]).vertices()])
        assert not q.in_sets(P).any(), (lo[k], hi[k])


def test_may_meet_sets_keeps_boxes_inside_the_region_and_drops_outside_ones():
    q = _query([(np.full(2, -3.0), np.full(2, 3.0))], (0.0, 0.0), 1.0,
               np.array([0.5, 0.5]), np.array([2.0, 2.0]), band=False)
    lo = np.array([[-0.2, -0.2], [1.5, -0.1], [0.6, 0.6], [-3.0, -3.0]])
    hi = np.array([[0.1, 0.1], [2.0, 0.1], [0.7, 0.7], [-2.0, -2.0]])
    # inside the ball; outside it; inside the excluded box; outside it
    assert q.may_meet_sets(lo, hi).tolist() == [True, False, False, False]


def test_project_to_band_lands_on_the_band_inside_the_search_boxes():
    """Projected points flagged on the band satisfy ``|band| <= tol (1 + |x|_inf)`` and lie in
    a search box; points projected outside the search box are not flagged."""
    search = ((np.array([0.0, -2.0]), np.array([2.0, 2.0])),)
    q = Query("band", X, X[0], search, band_sx=X[0] ** 2 + X[1] ** 2 - 1.0)
    f = band_and_gradient(q.x, q.band_sx)
    P0 = np.random.default_rng(0).uniform(-2.0, 2.0, size=(500, 2))
    P, on = project_to_band(q, f, P0)
    assert 100 < on.sum() < len(P)                  # both answers occur
    b = np.asarray(f(P[on].T)[0]).ravel()
    assert np.all(np.abs(b) <= 1e-10 * (1.0 + np.max(np.abs(P[on]), axis=1)))
    assert q.in_search(P[on]).all()
    assert not on[(P[:, 0] < 0) & ~q.in_search(P)].any()


def test_lie_query_region_is_domain_minus_initial_and_unsafe():
    """Paper query (4): the region of the Lie condition is ``domain \\ (X0 ∪ U)``."""
    domain = Box(np.full(2, -2.0), np.full(2, 2.0))
    initial = Ball(np.zeros(2), 0.5)
    unsafe = OutsideBox(Box(np.full(2, -1.5), np.full(2, 1.5)))
    q = lie_query(X, X[0] * 0, 1e-6, domain, initial, unsafe)
    P = np.random.default_rng(1).uniform(-2.5, 2.5, size=(2000, 2))
    want = domain.contains(P) & ~initial.contains(P) & ~unsafe.contains(P)
    assert 0 < want.sum() < len(P)
    np.testing.assert_array_equal(q.in_region(P), want)
    assert q.violations(P)[0].tolist() == want.tolist()     # goal = gamma > 0 everywhere


#: top-level parts of symbarrier that sit above the conditions layer (DESIGN.md layering)
ABOVE = {"verifiers", "export", "synth", "api", "cli", "cli_pipes", "batch", "train", "plot"}


def _imported(path: Path) -> set[str]:
    """``symbarrier.<part>`` for every import in the file, at module level or in functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:             # relative to the package symbarrier.conditions
                anchor = ["symbarrier", "conditions"][: 3 - node.level]
                mod = ".".join(anchor + ([node.module] if node.module else []))
            out.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m.split(".")[1] for m in out if m.startswith("symbarrier.") and m.count(".")}


def test_conditions_import_only_downward():
    files = sorted((ROOT / "symbarrier" / "conditions").glob("*.py"))
    assert len(files) >= 4
    for path in files:
        assert not (_imported(path) & ABOVE), (path.name, _imported(path) & ABOVE)
    seen = set().union(*map(_imported, files))
    assert {"system", "template", "certificate"} <= seen   # the resolver sees the imports
