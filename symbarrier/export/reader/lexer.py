"""SMT-LIB2 tokens and s-expressions (comments, ``|quoted|`` symbols and ``"strings"``)."""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ModelFileError


class Smt2Error(ModelFileError):
    """Malformed or unsupported SMT-LIB2 input."""


@dataclass(frozen=True)
class Sym:
    """A symbol token (quoted ``|x|`` symbols keep only the inner text)."""

    name: str
    line: int


def tokens(text: str):
    """``(token, line)`` pairs: ``"("``, ``")"``, :class:`Sym` or ``("str", text)``."""
    i, n, line = 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == ";":
            while i < n and text[i] != "\n":
                i += 1
        elif c in "()":
            yield c, line
            i += 1
        elif c == "|":
            j = text.find("|", i + 1)
            if j < 0:
                raise Smt2Error(f"line {line}: unterminated quoted symbol")
            yield Sym(text[i + 1:j], line), line
            line += text.count("\n", i, j)
            i = j + 1
        elif c == '"':
            j = i + 1
            while True:
                j = text.find('"', j)
                if j < 0:
                    raise Smt2Error(f"line {line}: unterminated string")
                if j + 1 < n and text[j + 1] == '"':
                    j += 2
                    continue
                break
            yield ("str", text[i + 1:j]), line
            line += text.count("\n", i, j)
            i = j + 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in '();|"':
                j += 1
            yield Sym(text[i:j], line), line
            i = j


def parse_sexprs(text: str) -> list:
    """S-expressions of ``text`` as nested lists of :class:`Sym` / string tuples."""
    stack: list[list] = [[]]
    opened: list[int] = []
    for tok, line in tokens(text):
        if tok == "(":
            stack.append([])
            opened.append(line)
        elif tok == ")":
            if len(stack) == 1:
                raise Smt2Error(f"line {line}: unbalanced ')'")
            done = stack.pop()
            opened.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) != 1:
        raise Smt2Error(f"line {opened[-1]}: '(' is never closed")
    return stack[0]
