"""Lower the reader's terms to CasADi SX, through the op table.

A function word becomes the CasADi operation it was printed from
(:data:`~symbarrier.export.dialects.WORD_OPS`, ``SX.unary``/``SX.binary`` on the op code), so
reading inverts printing op for op; literals become doubles (a decimal that is not a double
is rounded to the nearest one and counted in :attr:`Lower.inexact`).
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

import casadi as ca

from ..dialects import WORD_OPS
from .terms import Ite, Num, Var, apply_word


def _sx_function(code: int, arity: int) -> Callable:
    if arity == 1:
        return lambda a: ca.SX.unary(code, a)
    return lambda a, b: ca.SX.binary(code, a, b)


#: function word -> its CasADi operation on SX
SX_FUNCTIONS: dict[str, Callable] = {w: _sx_function(c, n) for w, (c, n) in WORD_OPS.items()}


class Lower:
    """Terms -> SX (memoized, so shared let-bound terms stay shared)."""

    def __init__(self, xs: list[ca.SX]) -> None:
        self.xs = xs
        self.memo: dict[int, ca.SX] = {}
        self.inexact = 0

    def num(self, value: Fraction) -> ca.SX:
        f = float(value)
        if Fraction(f) != value:
            self.inexact += 1
        return ca.SX(f)

    def sx(self, t) -> ca.SX:
        """Lower term ``t`` (iteratively: let-bound DAGs can be thousands of levels deep)."""
        memo = self.memo
        stack = [(t, False)]
        while stack:
            node, ready = stack.pop()
            key = id(node)
            if key in memo:
                continue
            if isinstance(node, Num):
                memo[key] = self.num(node.value)
            elif isinstance(node, Var):
                memo[key] = self.xs[node.index]
            elif isinstance(node, Ite):
                if ready:
                    memo[key] = ca.if_else(self.cond(node.cond), memo[id(node.then)],
                                           memo[id(node.other)])
                else:
                    stack.append((node, True))
                    stack.extend((a, False) for a in (node.then, node.other)
                                 if id(a) not in memo)
            elif ready:
                memo[key] = self.app(node.word, [memo[id(a)] for a in node.args])
            else:
                stack.append((node, True))
                stack.extend((a, False) for a in node.args if id(a) not in memo)
        return memo[id(t)]

    @staticmethod
    def app(word: str, a: list[ca.SX]) -> ca.SX:
        return apply_word(word, a, SX_FUNCTIONS)

    def cond(self, f: tuple) -> ca.SX:
        """A formula as a 0/1 SX expression (for ``ite`` conditions)."""
        kind = f[0]
        if kind == "true":
            return ca.SX(1)
        if kind == "false":
            return ca.SX(0)
        if kind == "not":
            return ca.logic_not(self.cond(f[1]))
        if kind in ("and", "or"):
            op = ca.logic_and if kind == "and" else ca.logic_or
            acc = self.cond(f[1][0])
            for p in f[1][1:]:
                acc = op(acc, self.cond(p))
            return acc
        _, rel, a, b = f
        a, b = self.sx(a), self.sx(b)
        return {"<=": a <= b, "<": a < b, ">=": a >= b, ">": a > b, "=": a == b}[rel]
