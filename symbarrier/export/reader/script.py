"""Run the commands of an SMT-LIB2 script and build its terms and formulas
(:mod:`.terms`); the accepted commands and words are listed in :mod:`symbarrier.export.reader`.
Literal arithmetic is folded exactly, so ``(/ p q)`` reads back the exact rational printed."""

from __future__ import annotations

from ..dialects import ARITH, READ_WORDS, RELATIONS
from .lexer import Smt2Error, Sym
from .terms import (FALSE, TRUE, App, Ite, Num, Var, combine, fold, in_double_range, is_formula,
                    number)


class Script:
    """Runs the commands of a script and builds its terms."""

    def __init__(self) -> None:
        self.vars: dict[str, Var] = {}
        self.defs: dict[str, object] = {}
        self.asserts: list[tuple] = []
        self.logic = ""
        self.check_sat = False

    def run(self, sexprs: list) -> None:
        for cmd in sexprs:
            if not isinstance(cmd, list) or not cmd or not isinstance(cmd[0], Sym):
                raise Smt2Error(f"expected a command like (assert ...), got {_show(cmd)}")
            head, line = cmd[0].name, cmd[0].line
            try:
                if self.run_command(head, cmd):
                    break
            except Smt2Error as err:
                if str(err).startswith("line "):
                    raise
                raise Smt2Error(f"line {line}: {err}") from None

    def run_command(self, head: str, cmd: list) -> bool:
        if head in ("set-logic", "set-info", "set-option", "get-model", "get-info",
                    "push", "pop", "echo"):
            if head == "set-logic" and len(cmd) > 1:
                self.logic = _sym(cmd[1])
            return False
        if head in ("declare-fun", "declare-const"):
            self.declare(head, cmd)
        elif head == "define-fun":
            if len(cmd) != 5 or not isinstance(cmd[2], list) or cmd[2]:
                raise Smt2Error("only define-fun without arguments is supported: "
                                "(define-fun name () Real term)")
            name = _sym(cmd[1])
            self.defs[name] = self.term_or_formula(cmd[4], ())
        elif head == "assert":
            if len(cmd) != 2:
                raise Smt2Error("assert takes one formula")
            f = self.term_or_formula(cmd[1], ())
            if not is_formula(f):
                raise Smt2Error("assert needs a formula, got a real-valued term")
            self.asserts.append(f)
        elif head == "check-sat":
            self.check_sat = True
        elif head == "exit":
            return True
        else:
            raise Smt2Error(f"unsupported command '{head}'; supported: set-logic, set-info, "
                            "declare-fun, declare-const, define-fun, assert, check-sat, exit")
        return False

    def declare(self, head: str, cmd: list) -> None:
        if head == "declare-fun":
            if len(cmd) != 4 or cmd[2] != []:
                raise Smt2Error("only constants are supported: (declare-fun x () Real)")
            sort = cmd[3]
        else:
            if len(cmd) != 3:
                raise Smt2Error("expected (declare-const x Real)")
            sort = cmd[2]
        name = _sym(cmd[1])
        if not isinstance(sort, Sym) or sort.name != "Real":
            raise Smt2Error(f"variable '{name}' has sort {_show(sort)}; only Real is supported")
        if name in self.vars:
            raise Smt2Error(f"variable '{name}' is declared twice")
        self.vars[name] = Var(name, len(self.vars))

    # terms ----------------------------------------------------------------------------
    def term_or_formula(self, e, env: tuple):
        """Build the term or formula of s-expression ``e``; ``env`` is the let scopes."""
        if isinstance(e, Sym):
            return self.symbol(e.name, env)
        if isinstance(e, tuple):
            raise Smt2Error("a string is not a term")
        if not e:
            raise Smt2Error("empty application ()")
        head = e[0]
        if not isinstance(head, Sym):
            raise Smt2Error(f"cannot apply {_show(head)}")
        word = head.name
        if word == "let":
            return self.let(e, env)
        if word == "!":                      # annotated term (! t :named n)
            return self.term_or_formula(e[1], env)
        args = [self.term_or_formula(a, env) for a in e[1:]]
        return self.apply(word, args)

    def symbol(self, name: str, env: tuple):
        for scope in reversed(env):
            if name in scope:
                return scope[name]
        if name in self.vars:
            return self.vars[name]
        if name in self.defs:
            return self.defs[name]
        if name == "true":
            return TRUE
        if name == "false":
            return FALSE
        num = number(name)
        if num is not None:
            return Num(num)
        raise Smt2Error(f"unknown symbol '{name}': declare it with (declare-fun {name} () Real)")

    def let(self, e: list, env: tuple):
        if len(e) != 3 or not isinstance(e[1], list):
            raise Smt2Error("expected (let ((name term) ...) body)")
        scope = {}
        for b in e[1]:
            if not isinstance(b, list) or len(b) != 2:
                raise Smt2Error(f"bad let binding {_show(b)}")
            scope[_sym(b[0])] = self.term_or_formula(b[1], env)
        return self.term_or_formula(e[2], (*env, scope))

    def apply(self, word: str, args: list):
        if word in ("and", "or"):
            return combine(word, [self.formula(a, word) for a in args])
        if word == "not":
            _arity(word, args, 1)
            return ("not", self.formula(args[0], word))
        if word == "=>":
            _arity(word, args, 2, more=True)
            f = self.formula(args[-1], word)
            for a in reversed(args[:-1]):
                f = combine("or", [("not", self.formula(a, word)), f])
            return f
        if word == "ite":
            _arity(word, args, 3)
            cond = self.formula(args[0], word)
            if is_formula(args[1]) and is_formula(args[2]):
                return combine("or", [combine("and", [cond, args[1]]),
                                     combine("and", [("not", cond), args[2]])])
            return Ite(cond, self.term(args[1], word), self.term(args[2], word))
        if word in RELATIONS:
            if word == "=" and all(is_formula(a) for a in args):
                _arity(word, args, 2)
                a, b = args
                return combine("or", [combine("and", [a, b]),
                                     combine("and", [("not", a), ("not", b)])])
            _arity(word, args, 2, more=True)
            terms = [self.term(a, word) for a in args]
            return combine("and", [("atom", word, terms[k], terms[k + 1])
                                  for k in range(len(terms) - 1)])
        if word in ARITH:
            _arity(word, args, 2 if word == "/" else 1, more=True)
            terms = [self.term(a, word) for a in args]
            if len(terms) == 1 and word != "-":
                return terms[0]
            if all(isinstance(t, Num) for t in terms):
                return Num(in_double_range(fold(word, [t.value for t in terms]),
                                           f"the value of the literal arithmetic ({word} ...)"))
            return App(word, tuple(terms))
        if word in READ_WORDS:
            name, arity = READ_WORDS[word]
            if arity is None:
                _arity(word, args, 1, more=True)
            else:
                _arity(word, args, arity)
            return App(name, tuple(self.term(a, word) for a in args))
        raise Smt2Error(f"unknown function '{word}'; supported: " + " ".join(
            ["and", "or", "not", "=>", "ite", *RELATIONS, *ARITH, *sorted(READ_WORDS)]))

    def term(self, v, where: str):
        if is_formula(v):
            raise Smt2Error(f"'{where}' needs a real-valued term, got a formula")
        return v

    def formula(self, v, where: str):
        if not is_formula(v):
            raise Smt2Error(f"'{where}' needs a formula, got a real-valued term")
        return v


def _sym(e) -> str:
    if not isinstance(e, Sym):
        raise Smt2Error(f"expected a symbol, got {_show(e)}")
    return e.name


def _show(e) -> str:
    if isinstance(e, Sym):
        return e.name
    if isinstance(e, list):
        return "(" + " ".join(_show(a) for a in e[:4]) + (" ..." if len(e) > 4 else "") + ")"
    return repr(e)


def _arity(word: str, args: list, n: int, more: bool = False) -> None:
    if len(args) < n or (not more and len(args) != n):
        raise Smt2Error(f"'{word}' takes {n}{' or more' if more else ''} argument(s), "
                        f"got {len(args)}")
