"""An iterative parser for the expression grammar: text -> CasADi SX, no recursion, no eval.

The grammar is a subset of Python's expression syntax with Python's precedence
(``**``/``^`` > unary ``-``/``+`` > ``* /`` > ``+ -`` > one comparison) and Python's NFKC
normalisation of names.  It is parsed here, not by :mod:`ast`, because CPython's own parser
fails on long but legitimate input (a 3000-term sum raises ``RecursionError`` on Python 3.12)
with limits that change between versions.  This parser uses explicit stacks, so only the
stated limits apply:

* :data:`MAX_CHARS` characters per expression;
* :data:`MAX_DEPTH` levels of nested operations in the built graph.  Sums and products longer
  than :data:`CHAIN` terms are added/multiplied as a balanced tree (depth ``log2 n``), so their
  length does not count against the depth; ``- -x`` is ``x``.

Every constant that folding produces must be finite: ``1/0``, ``x/0``, ``10^400`` or
``log(0)`` are errors at the operator that made them.
"""

from __future__ import annotations

import keyword
import math
import operator
import re
import unicodedata
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import casadi as ca

MAX_CHARS = 1_000_000
MAX_DEPTH = 1000
CHAIN = 64
_SPACE = " \t\n\r\f\v"
_NUMBER = re.compile(r"0[xX](?:_?[0-9a-fA-F])+|0[oO](?:_?[0-7])+|0[bB](?:_?[01])+|"
                     r"(?:[0-9](?:_?[0-9])*(?:\.(?:[0-9](?:_?[0-9])*)?)?|\.[0-9](?:_?[0-9])*)"
                     r"(?:[eE][+-]?[0-9](?:_?[0-9])*)?")
_OPS = ("**", "<=", ">=", "==", "!=", "//", "+", "-", "*", "/", "^", "(", ")", ",", "<", ">")
_BAD = {".": "attribute access ('.') is not allowed",
        "[": "lists and subscripts ('[') are not allowed",
        "{": "'{' is not allowed", "'": "only numbers are allowed as literals (no strings)",
        '"': "only numbers are allowed as literals (no strings)",
        "==": "'==' is not allowed; comparisons in set inequalities use <=, >=, < or >",
        "!=": "'!=' is not allowed; comparisons in set inequalities use <=, >=, < or >",
        "=": "'=' is not allowed (comparisons in set inequalities use <=, >=, < or >)",
        "//": "'//' is not allowed; use / for division",
        "%": "'%' is not allowed", "@": "'@' is not allowed", ":": "':' is not allowed"}
#: binary operator -> (precedence, right associative)
_BINARY = {"<": (0, False), "<=": (0, False), ">": (0, False), ">=": (0, False),
           "+": (1, False), "-": (1, False), "*": (2, False), "/": (2, False),
           "**": (4, True), "^": (4, True)}
_UNARY_PREC = 3
_ARITH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}
RELATIONS = ("<", "<=", ">", ">=")


class GrammarError(Exception):
    """A syntax error at ``column`` (1-based); :mod:`.expr` adds file, key and line."""

    def __init__(self, message: str, column: int | None = None, syntax: bool = True) -> None:
        super().__init__(message)
        self.column, self.syntax = column, syntax


@dataclass
class _Tok:
    kind: str       # num, name, op, end
    text: str
    pos: int        # 0-based
    value: float = 0.0


def _tokens(text: str, normalize: Callable[[str], str]) -> Iterator[_Tok]:
    i, n = 0, len(text)
    while True:
        while i < n and text[i] in _SPACE:
            i += 1
        if i >= n:
            yield _Tok("end", "", i)
            return
        ch = text[i]
        m = _NUMBER.match(text, i) if ch.isascii() and (ch.isdigit() or ch == ".") else None
        if m and m.end() > i:
            j = m.end()
            if j < n and (text[j].isalnum() or text[j] in "_."):
                end = j
                while end < n and (text[end].isalnum() or text[end] in "_."):
                    end += 1
                raise GrammarError(f"invalid number '{text[i:end]}' (write 2*x, not 2x)", i + 1)
            yield _Tok("num", m.group(), i, _number(m.group(), i))
            i = j
            continue
        if ch == "_" or ch.isalpha() or (ord(ch) > 127 and not ch.isspace()
                                         and not ch.isdigit()):
            j = i + 1
            while j < n and (text[j] == "_" or text[j].isalnum()
                             or (ord(text[j]) > 127 and not text[j].isspace())):
                j += 1
            raw = text[i:j]
            if not raw.isidentifier():
                bad = next(c for k, c in enumerate(raw) if not ("a" + raw[:k + 1]).isidentifier())
                raise GrammarError(f"character '{bad}' (U+{ord(bad):04X} "
                                   f"{unicodedata.name(bad, '?')}) is not allowed here", i + 1)
            name = normalize(raw)
            if keyword.iskeyword(name):
                raise GrammarError(f"'{name}' is a Python keyword; it is not allowed in an "
                                   "expression", i + 1)
            yield _Tok("name", name, i)
            i = j
            continue
        op = next((o for o in _OPS if text.startswith(o, i)), None)
        if op is None or op in _BAD:
            word = op or ch
            raise GrammarError(_BAD.get(word, f"character '{word}' (U+{ord(word[0]):04X}) is "
                                             "not allowed"), i + 1)
        yield _Tok("op", op, i)
        i += len(op)


def _number(tok: str, pos: int) -> float:
    try:
        value = float(int(tok, 0)) if tok[:2].lower() in ("0x", "0o", "0b") else float(tok)
    except OverflowError:
        value = math.inf
    except ValueError as err:
        raise GrammarError(f"invalid number '{tok}'", pos + 1) from err
    if not math.isfinite(value):
        raise GrammarError(f"the number '{tok[:40]}' is too large (above 1.8e308, the largest "
                           "double)", pos + 1)
    if len(tok) > 1 and tok[0] == "0" and tok.replace("_", "").isdigit() and tok.strip("0_"):
        raise GrammarError(f"leading zeros are not allowed in '{tok}'", pos + 1)
    return value


@dataclass
class _Val:
    sx: ca.SX
    depth: int
    negated: _Val | None = None      # set when sx == -negated.sx


@dataclass
class _Chain:
    """A run ``t0 op1 t1 op2 t2 ...`` of one group (``+ -`` or ``* /``), folded when used."""
    group: str
    items: list          # [(op, _Val, pos)], the first op is "+" or "*"


class Parser:
    """Parse one expression into SX.

    ``lookup(name, column)`` returns the SX of a name; ``functions`` maps a function name to
    ``(arity, builder)``; ``relation`` allows exactly one top-level comparison.
    """

    def __init__(self, lookup: Callable[[str, int], ca.SX],
                 functions: Mapping[str, tuple[int, Callable[..., ca.SX]]],
                 unknown_function: Callable[[str], str],
                 normalize: Callable[[str], str]) -> None:
        self.lookup, self.functions = lookup, functions
        self.unknown_function, self.normalize = unknown_function, normalize

    def parse(self, text: str, relation: bool = False):
        """SX of ``text``; with ``relation``, ``(lhs_sx, op, rhs_sx)``."""
        if len(text) > MAX_CHARS:
            raise GrammarError(f"the expression has {len(text)} characters; the limit is "
                               f"{MAX_CHARS}", syntax=False)
        self.lhs: tuple[_Val, str] | None = None
        self.relation = relation
        vals: list = []    # _Val | _Chain | ("name", tok) until the next token says "call"
        ops: list = []     # ("bin", op, pos) | ("neg", pos) | ("(", pos) | ("call", f, pos, args)
        expect_operand, prev = True, None
        for tok in _tokens(text, self.normalize):
            if expect_operand:
                expect_operand = self._operand(tok, prev, ops, vals)
            elif isinstance(vals[-1], tuple) and tok.text == "(":    # a call: name(
                name_tok = vals.pop()[1]
                if name_tok.text not in self.functions:
                    raise GrammarError(self.unknown_function(name_tok.text), name_tok.pos + 1)
                ops.append(("call", name_tok.text, name_tok.pos, []))
                expect_operand = True
            else:
                if isinstance(vals[-1], tuple):
                    name_tok = vals.pop()[1]
                    vals.append(_Val(self.lookup(name_tok.text, name_tok.pos + 1), 0))
                if tok.kind == "end":
                    break
                expect_operand = self._operator(tok, ops, vals)
            prev = tok
        self._reduce(ops, vals, -1, False, stop_at_marker=True)
        if ops:
            raise GrammarError("unclosed '('", ops[-1][2 if ops[-1][0] == "call" else 1] + 1)
        value = self._finish(vals[0])
        if not relation:
            return value.sx
        if self.lhs is None:
            raise GrammarError("expected one comparison 'lhs <= rhs' (with <, <=, > or >=)")
        return self.lhs[0].sx, self.lhs[1], value.sx

    def _operand(self, tok: _Tok, prev: _Tok | None, ops: list, vals: list) -> bool:
        """Read a token where an operand must start; return whether one is still expected."""
        if tok.kind == "num":
            vals.append(_Val(ca.SX(tok.value), 0))
            return False
        if tok.kind == "name":
            vals.append(("name", tok))
            return False
        if tok.text == "(":
            ops.append(("(", tok.pos))
            return True
        if tok.text in ("-", "+"):       # unary; '+' changes nothing
            if tok.text == "-":
                ops.append(("neg", tok.pos))
            return True
        if tok.text == ")" and prev is not None and prev.text == "(" and ops \
                and ops[-1][0] == "call":    # f(): no arguments
            self._close_call(ops.pop(), vals, empty=True)
            return False
        what = "the end" if tok.kind == "end" else f"'{tok.text}'"
        raise GrammarError(f"expected a number, a name or '(' but found {what}", tok.pos + 1)

    def _operator(self, tok: _Tok, ops: list, vals: list) -> bool:
        """Read a token after a complete operand; return whether an operand is expected next."""
        if tok.kind != "op" or tok.text == "(":
            raise GrammarError(f"expected an operator before '{tok.text}'"
                               + (" (only the listed functions can be called)"
                                  if tok.text == "(" else ""), tok.pos + 1)
        if tok.text in RELATIONS:
            self._relation(tok, ops, vals, self.relation)
            return True
        if tok.text in _BINARY:
            prec, right = _BINARY[tok.text]
            self._reduce(ops, vals, prec, right)
            ops.append(("bin", tok.text, tok.pos))
            return True
        if tok.text not in (")", ","):
            raise GrammarError(f"'{tok.text}' is not allowed", tok.pos + 1)
        self._reduce(ops, vals, -1, False, stop_at_marker=True)
        if tok.text == ",":
            if not ops or ops[-1][0] != "call":
                raise GrammarError("',' outside a function call", tok.pos + 1)
            ops[-1][3].append(self._finish(vals.pop()))
            return True
        if not ops:
            raise GrammarError("unmatched ')'", tok.pos + 1)
        if ops[-1][0] == "call":
            self._close_call(ops.pop(), vals)
        else:
            ops.pop()
        return False

    def _relation(self, tok: _Tok, ops: list, vals: list, relation: bool) -> None:
        """``lhs REL``: only one, only at the top level, only where ``relation`` allows."""
        if not relation:
            raise GrammarError(f"a comparison ('{tok.text}') is not allowed here; comparisons "
                               "belong in set inequalities", tok.pos + 1)
        self._reduce(ops, vals, -1, False, stop_at_marker=True)
        if ops or self.lhs is not None:
            raise GrammarError("expected one comparison 'lhs <= rhs' at the top level (not "
                               "inside parentheses, and not chained)", tok.pos + 1)
        self.lhs = (self._finish(vals.pop()), tok.text)

    def _close_call(self, marker, vals: list, empty: bool = False) -> None:
        _, fname, pos, args = marker
        if not empty:
            args.append(self._finish(vals.pop()))
        arity, builder = self.functions[fname]
        if len(args) != arity:
            raise GrammarError(f"{fname}() takes {arity} positional argument(s), "
                               f"got {len(args)}", pos + 1)
        vals.append(self._make(builder(*(a.sx for a in args)), args, pos, f"{fname}()"))

    def _reduce(self, ops: list, vals: list, prec: int, right: bool,
                stop_at_marker: bool = False) -> None:
        """Apply stacked operators that bind at least as tightly as ``prec``."""
        while ops and ops[-1][0] in ("bin", "neg"):
            kind = ops[-1][0]
            top_prec = _UNARY_PREC if kind == "neg" else _BINARY[ops[-1][1]][0]
            if not stop_at_marker and (top_prec < prec or (top_prec == prec and right)):
                break
            op = ops.pop()
            if kind == "neg":
                vals.append(self._negate(self._finish(vals.pop()), op[1]))
            else:
                rhs, lhs = vals.pop(), vals.pop()
                vals.append(self._binary(op[1], lhs, rhs, op[2]))

    def _binary(self, op: str, lhs, rhs, pos: int):
        if op in ("**", "^"):
            a, b = self._finish(lhs), self._finish(rhs)
            return self._make(a.sx ** b.sx, (a, b), pos, f"'{op}'")
        group = "+" if op in "+-" else "*"
        rhs = self._finish(rhs)
        if isinstance(lhs, _Chain) and lhs.group == group:
            lhs.items.append((op, rhs, pos))
            return lhs
        return _Chain(group, [(group, self._finish(lhs), pos), (op, rhs, pos)])

    def _negate(self, v: _Val, pos: int) -> _Val:
        if v.negated is not None:
            return v.negated
        out = self._make(-v.sx, (v,), pos, "unary '-'")
        out.negated = v
        return out

    def _finish(self, v) -> _Val:
        """Fold a chain: left to right when short (exactly Python's order), else balanced."""
        if not isinstance(v, _Chain):
            return v
        items = v.items
        if len(items) <= CHAIN:
            acc = items[0][1]
            for op, term, pos in items[1:]:
                acc = self._apply(op, acc, term, pos)
            return acc
        # signed pairs (s, t) meaning "s t": combine neighbours until one is left
        inverse = "-" if v.group == "+" else "/"
        level = [(op == inverse, term, pos) for op, term, pos in items]
        while len(level) > 1:
            nxt = []
            for k in range(0, len(level) - 1, 2):
                (inv_a, a, pos_a), (inv_b, b, pos_b) = level[k], level[k + 1]
                if inv_a == inv_b:    # (+a)+(+b) = +(a+b);  (-a)+(-b) = -(a+b)
                    nxt.append((inv_a, self._apply(v.group, a, b, pos_b), pos_a))
                elif inv_b:           # (+a)+(-b) = +(a-b)
                    nxt.append((False, self._apply(inverse, a, b, pos_b), pos_a))
                else:                 # (-a)+(+b) = +(b-a)
                    nxt.append((False, self._apply(inverse, b, a, pos_a), pos_b))
            if len(level) % 2:
                nxt.append(level[-1])
            level = nxt
        return level[0][1]    # the first item is never inverted, so the result is not either

    def _apply(self, op: str, a: _Val, b: _Val, pos: int) -> _Val:
        sx = _ARITH[op](a.sx, b.sx)
        return self._make(sx, (a, b), pos, f"'{op}'")

    @staticmethod
    def _make(sx: ca.SX, args, pos: int, what: str) -> _Val:
        if sx.is_constant():
            value = float(sx)
            if not math.isfinite(value):
                raise GrammarError(f"{what} gives {value} here (a division by zero, an overflow "
                                   "or a value outside the function's domain in constant "
                                   "arithmetic)", pos + 1, syntax=False)
            return _Val(sx, 0)
        depth = 1 + max((a.depth for a in args), default=0)
        if depth > MAX_DEPTH:
            raise GrammarError(f"the expression is nested more than {MAX_DEPTH} operations "
                               "deep (the limit; sums and products of any length are fine)",
                               pos + 1, syntax=False)
        return _Val(sx, depth)
