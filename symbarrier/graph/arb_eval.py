"""Fast rigorous evaluation of a :class:`~.program.Program` in ``arb`` balls (the re-check).

:meth:`Program.rigorous` takes double boxes and evaluates every row with the endpoint rules
of :mod:`symbarrier.interval.rigorous`.  :class:`ArbEval` is the re-check's hot path: it
takes ``arb`` balls as inputs (a network's output enclosure goes in as it is, without a
round trip through doubles), evaluates only the rows that the chosen outputs (and the
continuity tests) depend on, and uses the fast rules of
:mod:`symbarrier.interval._arb_fast` for ``add``, ``sub``, ``mul``, ``sq``, ``tanh`` ...
(every other op keeps its :mod:`~symbarrier.interval.rigorous` rule).  Affine forms are
evaluated as in :meth:`Program.rigorous` (``c0 + sum a_j v_j`` plus the balls of the
coefficient errors).  Every value is an arb enclosure of the real-number value, so a
comparison proved on the result is proved for every point of the input balls.

The continuity tests (jumps, or kinks: points where an op is not C^1) are those of
:meth:`Program.rigorous_jumps` / :meth:`Program.rigorous_kinks`, applied to the outward
double bounds of the balls; with ``checks="kinks"`` they cover every output of the program
(the second-order test needs all of them C^2), with ``checks="jumps"`` the jump tests of
output 0.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import numpy as np

from ..interval import _arb_fast
from ..interval import rigorous as rg
from .continuity import JUMP_TESTS, KINK_TESTS
from .program import Program, _affine_plan, _affine_plan_eval, _OpGroup

_PLANS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _row_deps(prog: Program) -> dict[int, list[int]]:
    """Row -> the rows it reads (op arguments, or the terms of its affine form)."""
    deps: dict[int, list[int]] = {}
    for step in prog.steps:
        if isinstance(step, _OpGroup):
            for row, args in zip(step.out.tolist(), step.args.T.tolist()):
                deps[row] = args
        else:
            for row in step.out.tolist():
                deps[row] = [prog.index[d] for d in prog.forms[row].terms]
    return deps


class ArbEval:
    """Evaluate ``prog``'s outputs ``outputs`` (all by default) on arb balls (module
    docstring); ``checks``: ``None``, ``"jumps"`` (output 0) or ``"kinks"`` (every output)."""

    def __init__(self, prog: Program, outputs: Sequence[int] | None = None,
                 checks: str | None = None) -> None:
        self.prog = prog
        self.outputs = list(range(len(prog.outputs))) if outputs is None else list(outputs)
        if checks == "kinks":
            found = [c for o in range(len(prog.outputs)) for c in prog.jump_checks(o, True)]
            self.tests = KINK_TESTS
        elif checks == "jumps":
            found, self.tests = prog.jump_checks(0, False), JUMP_TESTS
        else:
            found, self.tests = [], {}
        self.checks = [(rule, rows.tolist(), args.tolist()) for rule, rows, args in found]
        need = {r for o in self.outputs for r in prog.outputs[o] if r is not None}
        for _, rows, args in self.checks:
            need.update(rows)
            need.update(r for a in args for r in a)
        deps = _row_deps(prog)
        stack = list(need)
        while stack:
            for d in deps.get(stack.pop(), ()):
                if d not in need:
                    need.add(d)
                    stack.append(d)
        self._build(need)

    def _build(self, need: set[int]) -> None:
        prog = self.prog
        self.consts = [(row, rg.const(v)) for row, v in prog.consts if row in need]
        self.inputs = [(row, i, e) for row, i, e in prog.inputs if row in need]
        self.steps: list = []
        for step in prog.steps:
            if isinstance(step, _OpGroup):
                items = [(row, args) for row, args in zip(step.out.tolist(),
                                                          step.args.T.tolist()) if row in need]
                if items:
                    self.steps.append((_arb_fast.rule(step.rule), len(items[0][1]), items))
            else:
                items = [(row, _affine_plan(prog, prog.forms[row], rg))
                         for row in step.out.tolist() if row in need]
                if items:
                    self.steps.append((None, 0, items))
        self.out_rows = [list(prog.outputs[o]) for o in self.outputs]

    @classmethod
    def of(cls, prog: Program, outputs: Sequence[int] | None = None,
           checks: str | None = None) -> ArbEval:
        """One cached evaluator per ``(prog, outputs, checks)``."""
        table = _PLANS.setdefault(prog, {})
        key = (None if outputs is None else tuple(outputs), checks)
        if key not in table:
            table[key] = cls(prog, outputs, checks)
        return table[key]

    def values(self, inputs: Sequence[Sequence]) -> list:
        """Every needed row's ball; ``inputs[i][e]`` is the ball of element ``e`` of input
        ``i``."""
        vals: list = [None] * self.prog.n_rows
        for row, v in self.consts:
            vals[row] = v
        for row, i, e in self.inputs:
            vals[row] = inputs[i][e]
        for fn, arity, items in self.steps:
            if fn is None:
                for row, plan in items:
                    vals[row] = _affine_plan_eval(plan, vals)
            elif arity == 2:
                for row, (a, b) in items:
                    vals[row] = fn(vals[a], vals[b])
            elif arity == 1:
                for row, (a,) in items:
                    vals[row] = fn(vals[a])
            else:
                for row, args in items:
                    vals[row] = fn(*[vals[a] for a in args])
        return vals

    def flagged(self, vals: list) -> bool:
        """Whether a point failing a continuity test may lie in the input balls."""
        for rule, rows, args in self.checks:
            def pair(rs):
                lo, hi = zip(*(rg.from_arb(vals[r]) for r in rs))
                return np.array(lo), np.array(hi)
            with np.errstate(invalid="ignore"):
                if bool(self.tests[rule](tuple(pair(a) for a in args), pair(rows)).any()):
                    return True
        return False

    def __call__(self, inputs: Sequence[Sequence]) -> tuple[list[list], bool]:
        """``(outs, flagged)``: per chosen output its balls (exact 0 for a structural zero),
        and :meth:`flagged`."""
        vals = self.values(inputs)
        zero = rg.const(0.0)
        outs = [[zero if r is None else vals[r] for r in rows] for rows in self.out_rows]
        return outs, (self.flagged(vals) if self.checks else False)
