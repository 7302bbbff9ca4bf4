"""Compile an SSA graph into a vectorized interval program.

Two rewrites make naive interval evaluation of neural-network graphs fast and tight:

* **Affine nodes.** Chains of ``+ - neg twice`` and multiplications by constants are merged
  into n-ary affine nodes ``sum_j a_j v_j + a_0``; linear cancellation (``x - x``) is then
  exact, and the dense layers of a network become sparse matrices.  Merged coefficients are
  products/sums of doubles; when such a product is not exact, its exact rounding error
  ``e_j`` is kept and added to the enclosure as ``sum_j e_j |v_j|``.
* **Levels.** Nodes are grouped by depth and op, so a level of 1000 ``tanh`` neurons is one
  numpy call over ``(1000, boxes)`` and a layer is one sparse matrix product.

Affine enclosure (outward): with ``A = A+ + A-``, ``lo = A+ lo_v + A- hi_v + a_0`` and
``hi = A+ hi_v + A- lo_v + a_0``, widened by ``2 (k + 2) u (|A| m + |a_0|) + E m`` where
``m = max(|lo_v|, |hi_v|)``, ``k`` the row length, ``u = 2^-53`` (the classic bound
``gamma_k sum |a_j v_j|`` on floating-point dot products, doubled to cover the rounding
of ``|A| m`` itself), plus ``2 (k + 1) 2^-1074`` for products and sums that underflow (each
loses less than one subnormal unit), then one more ulp outward (``rd``/``ru`` of the
interval core).  The coefficient error bounds ``E`` and the widening terms are summed with
upward rounding (``fsum`` and one ulp up).  A non-finite result from finite inputs is an
overflowed partial sum and is redone on scaled inputs (:func:`_rescue_overflow`).  Constants
and outputs are cleaned like rule results: NaN is the whole line.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .. import interval as iv
from ..interval._base import MAX, SUBNORMAL, rd, ru
from .continuity import JUMP_RULES, JUMP_TESTS, KINK_RULES, KINK_TESTS
from .instructions import SSAGraph, read
from .ops import OPS

U = 2.0 ** -53
_AFFINE_CODES = {ca.OP_ADD, ca.OP_SUB, ca.OP_NEG, ca.OP_TWICE, ca.OP_MUL}
_INLINE_TERMS = 4


_SPLIT = 134217729.0   # 2^27 + 1 (Veltkamp splitting)


def _two_sum_err(a: float, b: float, s: float) -> float:
    """Exact ``a + b - s`` for ``s = fl(a + b)`` (Knuth's TwoSum, no overflow)."""
    bb = s - a
    return (a - (s - bb)) + (b - bb)


def _two_prod_err(a: float, b: float, p: float) -> float:
    """Exact ``a * b - p`` for ``p = fl(a * b)`` (Dekker's TwoProduct with Veltkamp splits)."""
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _safe(x: float) -> bool:
    """Magnitudes where TwoSum/TwoProduct are exact (no overflow, no underflow)."""
    return x == 0.0 or 1e-250 < abs(x) < 1e250


def _exact_mul(a: float, b: float) -> tuple[float, float]:
    """``(fl(a*b), e)`` with ``|a*b - fl(a*b)| <= e``."""
    p = a * b
    if a in (1.0, -1.0) or b in (1.0, -1.0) or a == 0.0 or b == 0.0:
        return p, 0.0
    if _safe(a) and _safe(b) and 1e-250 < abs(p) < 1e250:
        return p, abs(_two_prod_err(a, b, p))
    err = abs(Fraction(a) * Fraction(b) - Fraction(p)) if np.isfinite(p) else np.inf
    return p, (np.nextafter(float(err), np.inf) if err else 0.0)


def _exact_add(a: float, b: float) -> tuple[float, float]:
    """``(fl(a+b), e)`` with ``|a+b - fl(a+b)| <= e``."""
    s = a + b
    if a == 0.0 or b == 0.0:
        return s, 0.0
    if _safe(a) and _safe(b) and (s == 0.0 or 1e-250 < abs(s) < 1e250):
        return s, abs(_two_sum_err(a, b, s))
    err = abs(Fraction(a) + Fraction(b) - Fraction(s)) if np.isfinite(s) else np.inf
    return s, (np.nextafter(float(err), np.inf) if err else 0.0)


def _up_sum(*xs: float) -> float:
    """An upper bound of the exact sum of nonnegative ``xs`` (fsum is correctly rounded,
    then one ulp up; round-to-nearest sums can be half an ulp short)."""
    t = math.fsum(xs)
    return math.nextafter(t, math.inf) if t else 0.0


def _up_mul(a: float, b: float) -> float:
    """An upper bound of the exact product of nonnegative ``a``, ``b`` (one ulp up)."""
    p = a * b
    return math.nextafter(p, math.inf) if (a and b) else 0.0


class _Affine:
    """``sum terms[v] * v + c0`` with accumulated coefficient errors ``errs[v]``, ``e0``."""

    __slots__ = ("terms", "errs", "c0", "e0")

    def __init__(self, terms=None, c0=0.0):
        self.terms: dict[int, float] = terms or {}
        self.errs: dict[int, float] = {}
        self.c0, self.e0 = c0, 0.0

    def scale(self, c: float) -> _Affine:
        for v, a in self.terms.items():
            self.terms[v], e = _exact_mul(a, c)
            self.errs[v] = _up_sum(_up_mul(self.errs.get(v, 0.0), abs(c)), e)
        self.c0, e = _exact_mul(self.c0, c)
        self.e0 = _up_sum(_up_mul(self.e0, abs(c)), e)
        return self

    def absorb(self, other: _Affine) -> _Affine:
        for v, a in other.terms.items():
            if v in self.terms:
                self.terms[v], e = _exact_add(self.terms[v], a)
                self.errs[v] = _up_sum(self.errs.get(v, 0.0), other.errs.get(v, 0.0), e)
            else:
                self.terms[v] = a
                if v in other.errs:
                    self.errs[v] = other.errs[v]
        self.c0, e = _exact_add(self.c0, other.c0)
        self.e0 = _up_sum(self.e0, other.e0, e)
        return self


@dataclass(frozen=True, eq=False)
class _OpGroup:
    rule: str
    out: np.ndarray        # (k,)
    args: np.ndarray       # (arity, k)


@dataclass(frozen=True, eq=False)
class _AffineGroup:
    out: np.ndarray
    cols: np.ndarray       # the rows of the value arrays this group reads
    pos: sp.csr_matrix     # A+ (k, len(cols))
    neg: sp.csr_matrix     # A-
    mag: sp.csr_matrix     # 2 (k+2) u |A| + E
    c0: np.ndarray         # (k,)
    c0_err: np.ndarray     # 2 (k+2) u |c0| + e0


class Program:
    """A compiled SX Function, evaluable over many boxes at once (see module docstring)."""

    def __init__(self, graph: SSAGraph) -> None:
        self.graph = graph
        self._build(graph)

    # -- compilation -------------------------------------------------------------------
    def _affine_forms(self, graph: SSAGraph) -> dict[int, _Affine]:
        uses = np.zeros(len(graph.nodes), int)
        for node in graph.nodes:
            for a in node.args:
                uses[a] += 1
        for out in graph.outputs:
            for v in out:
                if v is not None:
                    uses[v] += 1
        forms: dict[int, _Affine] = {}

        def term(v: int) -> _Affine:
            node = graph.nodes[v]
            if node.kind == "const":
                return _Affine({}, node.payload)
            f = forms.get(v)
            if f is not None and uses[v] == 1:
                return f                       # single use: steal it (linear chains stay O(n))
            if f is not None and len(f.terms) <= _INLINE_TERMS:
                g = _Affine(dict(f.terms), f.c0)
                g.errs, g.e0 = dict(f.errs), f.e0
                return g
            return _Affine({v: 1.0})

        for i, node in enumerate(graph.nodes):
            if node.kind != "op" or node.code not in _AFFINE_CODES:
                continue
            a = node.args
            if node.code == ca.OP_MUL:
                consts = [graph.nodes[x].payload for x in a if graph.nodes[x].kind == "const"]
                if not consts:
                    continue
                other = a[1] if graph.nodes[a[0]].kind == "const" else a[0]
                forms[i] = term(other).scale(consts[0]) if len(consts) == 1 else \
                    _Affine({}, 0.0).absorb(_Affine({}, consts[0])).scale(consts[1])
            elif node.code == ca.OP_ADD:
                forms[i] = term(a[0]).absorb(term(a[1]))
            elif node.code == ca.OP_SUB:
                forms[i] = term(a[0]).absorb(term(a[1]).scale(-1.0))
            elif node.code == ca.OP_NEG:
                forms[i] = term(a[0]).scale(-1.0)
            else:  # TWICE
                forms[i] = term(a[0]).scale(2.0)
        return forms

    def _build(self, graph: SSAGraph) -> None:
        forms = self._affine_forms(graph)
        needed = np.zeros(len(graph.nodes), bool)
        stack = [v for out in graph.outputs for v in out if v is not None]
        while stack:
            v = stack.pop()
            if needed[v]:
                continue
            needed[v] = True
            deps = forms[v].terms if v in forms else graph.nodes[v].args
            stack.extend(d for d in deps if not needed[d])
        order = np.flatnonzero(needed)
        self.index = {int(v): k for k, v in enumerate(order)}   # graph node -> row
        self.n_rows = len(order)
        level = np.zeros(len(graph.nodes), int)
        groups: dict[tuple[int, str], list[int]] = {}
        self.inputs: list[tuple[int, int, int]] = []   # (row, input, element)
        self.consts: list[tuple[int, float]] = []
        for v in order:
            node = graph.nodes[v]
            deps = list(forms[v].terms) if v in forms else list(node.args)
            level[v] = 1 + max((level[d] for d in deps), default=-1) if deps else 0
            if node.kind == "input":
                self.inputs.append((self.index[v], *node.payload))
            elif node.kind == "const":
                self.consts.append((self.index[v], node.payload))
            else:
                key = "affine" if v in forms else OPS[node.code].rule
                groups.setdefault((level[v], key), []).append(int(v))
        self.steps = [self._group(key, members, forms, graph)
                      for (_, key), members in sorted(groups.items(), key=lambda kv: kv[0][0])]
        self.forms = {self.index[v]: f for v, f in forms.items() if needed[v]}
        self.outputs = [[None if v is None else self.index[v] for v in out]
                        for out in graph.outputs]
        # nodes of ops that are not C^1 (jumps and kinks), for the continuity tests
        self._special = {self.index[v]: OPS[graph.nodes[v].code].rule for v in order
                         if v not in forms and graph.nodes[v].kind == "op"
                         and OPS[graph.nodes[v].code].rule in KINK_RULES}
        self._deps = {} if not self._special else {
            self.index[v]: [self.index[d] for d in
                            (forms[v].terms if v in forms else graph.nodes[v].args)]
            for v in order}
        self._checks: dict[tuple[int, bool], list[tuple[str, np.ndarray, np.ndarray]]] = {}

    def _group(self, key, members, forms, graph):
        out = np.array([self.index[v] for v in members])
        if key != "affine":
            args = np.array([[self.index[a] for a in graph.nodes[v].args] for v in members]).T
            return _OpGroup(key, out, args)
        rows, cols, vals, errs, c0, e0 = [], [], [], [], [], []
        for r, v in enumerate(members):
            f = forms[v]
            k = len(f.terms) + 1
            gamma = 2 * (k + 2) * U                 # exact: a small integer times 2^-53
            for d, a in f.terms.items():
                rows.append(r)
                cols.append(self.index[d])
                vals.append(a)
                errs.append(_up_sum(_up_mul(gamma, abs(a)), f.errs.get(d, 0.0)))
            c0.append(f.c0)
            # + the absolute term for products that underflow (each loses < 2^-1074), for
            # the value sums and for the error sum itself
            e0.append(_up_sum(_up_mul(gamma, abs(f.c0)), f.e0, 2 * (k + 1) * SUBNORMAL))
        used, local = np.unique(np.array(cols, dtype=np.int64), return_inverse=True)
        shape = (len(members), len(used))
        A = sp.csr_matrix((vals, (rows, local)), shape=shape)
        pos, neg = A.maximum(0), A.minimum(0)
        pos.eliminate_zeros()
        neg.eliminate_zeros()
        mag = sp.csr_matrix((errs, (rows, local)), shape=shape)
        return _AffineGroup(out, used, pos.tocsr(), neg.tocsr(), mag, np.array(c0),
                            np.array(e0))

    def jump_checks(self, output: int = 0,
                    kinks: bool = False) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """``(rule, rows, arg_rows)`` per discontinuous rule (with ``kinks``: per rule that is
        not C^1) that output ``output`` depends on; empty for a smooth graph."""
        key = (output, kinks)
        if key in self._checks:
            return self._checks[key]
        rules = KINK_RULES if kinks else JUMP_RULES
        checks: list[tuple[str, np.ndarray, np.ndarray]] = []
        if any(r in rules for r in self._special.values()):
            seen: set[int] = set()
            stack = [r for r in self.outputs[output] if r is not None]
            while stack:
                r = stack.pop()
                if r not in seen:
                    seen.add(r)
                    stack.extend(d for d in self._deps[r] if d not in seen)
            by_rule: dict[str, list[int]] = {}
            for r in sorted(seen & set(self._special)):
                if self._special[r] in rules:
                    by_rule.setdefault(self._special[r], []).append(r)
            for rule, rows in sorted(by_rule.items()):
                args = np.array([self._deps[r] for r in rows]).T
                checks.append((rule, np.array(rows), args))
        self._checks[key] = checks
        return checks

    @property
    def continuous(self) -> bool:
        """True when no op of the graph is discontinuous (see :mod:`.continuity`)."""
        return not any(r in JUMP_RULES for r in self._special.values())

    def kinks(self, lo_in: list[np.ndarray], hi_in: list[np.ndarray],
              output: int = 0) -> dict[str, np.ndarray]:
        """Per rule of output ``output`` that is not C^1: ``(B,)`` "a point where that op is
        not C^1 may lie in the box"; rules clear on every box are left out, so ``{}``
        proves the output C^1 on the boxes."""
        LO, HI, _ = self._evaluate(lo_in, hi_in)
        bad = {}
        for rule, rows, args in self.jump_checks(output, kinks=True):
            with np.errstate(invalid="ignore"):
                hit = KINK_TESTS[rule](tuple((LO[a], HI[a]) for a in args),
                                       (LO[rows], HI[rows])).any(axis=0)
            if hit.any():
                bad[rule] = hit
        return bad

    # -- evaluation --------------------------------------------------------------------
    def interval_jumps(self, lo_in: list[np.ndarray], hi_in: list[np.ndarray],
                       output: int = 0) -> tuple[list[tuple], np.ndarray]:
        """:meth:`interval` and, per box, whether a discontinuity of output ``output`` may lie
        in the box (``(B,)`` bool; the mean-value form must not be used where True)."""
        LO, HI, B = self._evaluate(lo_in, hi_in)
        jump = np.zeros(B, bool)
        for rule, rows, args in self.jump_checks(output):
            test = JUMP_TESTS[rule]
            with np.errstate(invalid="ignore"):
                flags = test(tuple((LO[a], HI[a]) for a in args), (LO[rows], HI[rows]))
            jump |= flags.any(axis=0)
        return [self._collect(out, LO, HI, B) for out in self.outputs], jump

    def interval_kinks(self, lo_in: list[np.ndarray],
                       hi_in: list[np.ndarray]) -> tuple[list[tuple], np.ndarray]:
        """:meth:`interval` and, per box, whether a point where some op of ANY output is not
        C^1 may lie in the box (``(B,)`` bool).  False on a box means every output is C^1
        there, so e.g. a Hessian output is the true derivative of a gradient output."""
        LO, HI, B = self._evaluate(lo_in, hi_in)
        bad = np.zeros(B, bool)
        for out in range(len(self.outputs)):
            for rule, rows, args in self.jump_checks(out, kinks=True):
                with np.errstate(invalid="ignore"):
                    bad |= KINK_TESTS[rule](tuple((LO[a], HI[a]) for a in args),
                                            (LO[rows], HI[rows])).any(axis=0)
        return [self._collect(out, LO, HI, B) for out in self.outputs], bad

    def interval(self, lo_in: list[np.ndarray], hi_in: list[np.ndarray]) -> list[tuple]:
        """Enclose every output over boxes.

        Parameters
        ----------
        lo_in, hi_in : list of arrays, one per Function input, each ``(numel, B)``
            (or ``(numel, 1)`` to broadcast one value over all boxes).

        Returns
        -------
        list of ``(lo, hi)``, one per output, each ``(numel, B)``.
        """
        LO, HI, B = self._evaluate(lo_in, hi_in)
        return [self._collect(out, LO, HI, B) for out in self.outputs]

    def _evaluate(self, lo_in, hi_in) -> tuple[np.ndarray, np.ndarray, int]:
        """The ``(rows, B)`` value arrays of every node."""
        B = max(np.shape(a)[1] for a in lo_in) if lo_in else 1
        LO = np.empty((self.n_rows, B))
        HI = np.empty((self.n_rows, B))
        for row, i, e in self.inputs:
            LO[row], HI[row] = lo_in[i][e], hi_in[i][e]
        for row, value in self.consts:     # cleaned: NaN is unknown, inf "overflowed"
            LO[row] = -np.inf if np.isnan(value) else min(value, MAX)
            HI[row] = np.inf if np.isnan(value) else max(value, -MAX)
        for step in self.steps:
            if isinstance(step, _OpGroup):
                rule = iv.RULES[step.rule]
                lo, hi = rule(*[(LO[a], HI[a]) for a in step.args])
            else:
                lo, hi = _affine_eval(step, LO, HI)
            LO[step.out], HI[step.out] = lo, hi
        return LO, HI, B

    def _affine_arb(self, f: _Affine, vals: list, rg):
        """``sum a_j v_j + c0`` in arb, plus the exact coefficient errors as balls."""
        return _affine_plan_eval(_affine_plan(self, f, rg), vals)

    @staticmethod
    def _collect(out, LO, HI, B):
        """The output rows, cleaned like every rule's result: NaN means unknown (the whole
        line), and ``lo = +inf`` / ``hi = -inf`` (a constant inf output) become
        ``[DBL_MAX, inf]`` / ``[-inf, -DBL_MAX]``."""
        lo, hi = np.zeros((len(out), B)), np.zeros((len(out), B))
        for k, row in enumerate(out):
            if row is not None:
                lo[k], hi[k] = LO[row], HI[row]
        nan = np.isnan(lo) | np.isnan(hi)
        lo = np.where(nan, -np.inf, np.minimum(lo, MAX))
        hi = np.where(nan, np.inf, np.maximum(hi, -MAX))
        return lo, hi

    def rigorous(self, boxes: list[list[tuple[float, float]]]) -> list[list]:
        """Enclose the outputs over ONE box with arbitrary-precision ``arb`` balls.

        ``boxes[i][e]`` is the ``(lo, hi)`` of element ``e`` of input ``i``.
        Returns per output a list of ``arb`` balls.
        """
        from ..interval import rigorous as rg
        vals = self._rigorous_values(boxes)
        return [[rg.const(0.0) if row is None else vals[row] for row in out]
                for out in self.outputs]

    def rigorous_jumps(self, boxes: list[list[tuple[float, float]]],
                       output: int = 0) -> tuple[list[list], bool]:
        """:meth:`rigorous` and whether a discontinuity of output ``output`` may lie in the
        box (the jump tests applied to the balls' outward double bounds)."""
        from ..interval import rigorous as rg
        vals = self._rigorous_values(boxes)
        jump = False
        for rule, rows, args in self.jump_checks(output):
            def pair(r):
                lo, hi = zip(*(rg.from_arb(vals[k]) for k in r))
                return np.array(lo), np.array(hi)
            with np.errstate(invalid="ignore"):
                jump |= bool(JUMP_TESTS[rule](tuple(pair(a) for a in args), pair(rows)).any())
        outs = [[rg.const(0.0) if row is None else vals[row] for row in out]
                for out in self.outputs]
        return outs, jump

    def rigorous_kinks(self, boxes: list[list[tuple[float, float]]]) -> tuple[list[list], bool]:
        """:meth:`rigorous` and whether a point where some op of any output is not C^1 may
        lie in the box (the kink tests on the balls' outward double bounds)."""
        from ..interval import rigorous as rg
        vals = self._rigorous_values(boxes)
        bad = False
        for out in range(len(self.outputs)):
            for rule, rows, args in self.jump_checks(out, kinks=True):
                def pair(r):
                    lo, hi = zip(*(rg.from_arb(vals[k]) for k in r))
                    return np.array(lo), np.array(hi)
                with np.errstate(invalid="ignore"):
                    bad |= bool(KINK_TESTS[rule](tuple(pair(a) for a in args),
                                                 pair(rows)).any())
        outs = [[rg.const(0.0) if row is None else vals[row] for row in out]
                for out in self.outputs]
        return outs, bad

    def _rigorous_values(self, boxes) -> list:
        """Every row's arb ball over ONE box (the steps of :func:`_arb_plan`, in order)."""
        from ..interval import rigorous as rg
        consts, steps = _arb_plan(self)
        vals: list = list(consts)
        for row, i, e in self.inputs:
            vals[row] = rg.to_arb(*boxes[i][e])
        for rule, items in steps:
            if rule is None:
                for row, plan in items:
                    vals[row] = _affine_plan_eval(plan, vals)
            elif len(items[0][1]) == 2:
                for row, (a, b) in items:
                    vals[row] = rule(vals[a], vals[b])
            else:
                for row, args in items:
                    vals[row] = rule(*[vals[a] for a in args])
        return vals


#: Program -> its compiled arb steps (arbs do not pickle, so they are kept out of Program)
_ARB_PLANS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _affine_plan(prog: Program, f: _Affine, rg) -> tuple:
    """``(c0 + [+/- e0], [(row, a_j, e_j ball or None)])``: the arb constants of one form."""
    from flint import arb
    terms = []
    for d, a in f.terms.items():
        e = f.errs.get(d, 0.0)
        terms.append((prog.index[d], rg.const(a), arb(0, e) if e else None))
    return rg.const(f.c0) + arb(0, f.e0), terms


def _affine_plan_eval(plan: tuple, vals: list):
    """``c0 + sum_j (a_j v_j + [+/- e_j] v_j)`` in arb ball arithmetic (rigorous)."""
    acc, terms = plan
    for row, a, e in terms:
        v = vals[row]
        acc = acc + a * v
        if e is not None:
            acc = acc + e * v
    return acc


def _arb_plan(prog: Program) -> tuple[list, list]:
    """Compiled once per Program: the row values with constants filled in, and per step
    ``(rule, [(row, arg rows)])`` or ``(None, [(row, affine plan)])``."""
    plan = _ARB_PLANS.get(prog)
    if plan is not None:
        return plan
    from ..interval import rigorous as rg
    consts: list = [None] * prog.n_rows
    for row, value in prog.consts:
        consts[row] = rg.const(value)
    steps: list = []
    for step in prog.steps:
        if isinstance(step, _OpGroup):
            args = step.args.T.tolist()
            steps.append((rg.RULES[step.rule], list(zip(step.out.tolist(), args))))
        else:
            steps.append((None, [(int(row), _affine_plan(prog, prog.forms[row], rg))
                                 for row in step.out]))
    _ARB_PLANS[prog] = plan = (consts, steps)
    return plan


#: inputs are scaled by 2^-600 when a sum overflowed: values up to DBL_MAX become ~4e127
_SCALE = 2.0 ** -600


def _affine_raw(step: _AffineGroup, lo_v, hi_v, c0, c0_err):
    """Unrounded ``[lo, hi]`` of the group's rows (see the module docstring)."""
    with np.errstate(invalid="ignore", over="ignore"):
        lo = step.pos @ lo_v + step.neg @ hi_v
        hi = step.pos @ hi_v + step.neg @ lo_v
        m = np.maximum(np.abs(lo_v), np.abs(hi_v))
        err = step.mag @ m + c0_err[:, None]
        return lo + c0[:, None] - err, hi + c0[:, None] + err


def _affine_eval(step: _AffineGroup, LO: np.ndarray, HI: np.ndarray):
    lo_v, hi_v = LO[step.cols], HI[step.cols]
    lo, hi = _affine_raw(step, lo_v, hi_v, step.c0, step.c0_err)
    lo, hi = rd(lo), ru(hi)
    over = ~(np.isfinite(lo) & np.isfinite(hi))
    if over.any():
        _rescue_overflow(step, lo_v, hi_v, lo, hi, over)
    lo = np.where(np.isnan(lo), -np.inf, lo)
    hi = np.where(np.isnan(hi), np.inf, hi)
    return lo, hi


def _rescue_overflow(step: _AffineGroup, lo_v, hi_v, lo, hi, over) -> None:
    """Redo, in place, the non-finite entries whose row reads only finite inputs: a partial
    sum overflowed (``1e308 + 1e308 - 1e308``), so the result may be finite or even
    ``lo = +inf``, which would exclude the true value.  The inputs are scaled by
    ``S = 2^-600`` (exact, except that values below ``2^-422`` may lose up to ``2^-1075``:
    the scaled endpoints are widened by ``2^-1074`` and the underflowed products, constants
    and error terms are covered by ``2 (k + 3) 2^-1074`` per row), the sums redone, rounded
    outward and scaled back exactly (a bound beyond the double range is clamped to
    ``+-DBL_MAX`` on the inner side; NaN gives the whole line)."""
    finite_in = np.isfinite(lo_v) & np.isfinite(hi_v)
    absA = abs(step.pos) + abs(step.neg) + (step.mag != 0)
    rows_ok = (absA @ (~finite_in).astype(float)) == 0          # (k, B)
    fix = over & rows_ok
    cols = np.flatnonzero(fix.any(axis=0))
    if not len(cols):
        return
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        slo_v = lo_v[:, cols] * _SCALE - SUBNORMAL
        shi_v = hi_v[:, cols] * _SCALE + SUBNORMAL
        k = np.asarray(absA.getnnz(axis=1), float)
        tiny = 2 * (k + 3) * SUBNORMAL
        slo, shi = _affine_raw(step, slo_v, shi_v, step.c0 * _SCALE,
                               step.c0_err * _SCALE + tiny)
        slo, shi = rd(slo) / _SCALE, ru(shi) / _SCALE
    nan = np.isnan(slo) | np.isnan(shi)
    # a lower bound beyond DBL_MAX: the true value is > DBL_MAX ("overflowed", [MAX, inf])
    slo = np.where(nan, -np.inf, np.minimum(slo, MAX))
    shi = np.where(nan, np.inf, np.maximum(shi, -MAX))
    sub = fix[:, cols]
    lo[:, cols] = np.where(sub, slo, lo[:, cols])
    hi[:, cols] = np.where(sub, shi, hi[:, cols])


def compile_function(f: ca.Function) -> Program:
    """Read and compile an SX Function (see :class:`Program`)."""
    return Program(read(f))
