"""SMT-LIB2 printer for verifier queries (dReal's dialect by default, see :mod:`.dialects`),
from the same expanded SX graph.

A :class:`~symbarrier.conditions.query.Query` says "goal(x) < 0 for every x in the region".
Its file asserts the negation, so the expected answer is ``unsat``::

    ∃x: x ∈ hull(search) ∧ x ∈ ⋃ search ∧ x ∈ ⋂ include ∧ x ∉ ⋃ exclude
        [∧ band(x) = 0] ∧ goal(x) >= 0

For the Lie query (paper query (4)) the goal is ``grad W · f + gamma``, so ``goal >= 0`` is
exactly the paper's ``grad W · f >= -gamma``.

Printing walks the SSA graph of one Function ``x -> (goal, band, set atoms...)`` (read by
:func:`symbarrier.graph.instructions.read`, never by the instruction API here):

* every instruction used more than once gets one ``let`` binding (``t<k>``); bindings are
  grouped by dependency level, so the nesting depth is the graph depth, not its size, and a
  1000-neuron layer stays linear in file size;
* single-use instructions are inlined, up to a nesting depth of :data:`MAX_INLINE_DEPTH`;
* the goal and the band are bound to the names ``goal`` and ``W_minus_l``;
* only the dialect's function words (for dReal :data:`~.dialects.DREAL_FUNCTIONS`, the
  words of the op table) and core SMT-LIB (:data:`~.dialects.CORE_WORDS`) are printed; an op
  without a word raises :class:`~symbarrier.errors.UnsupportedOperatorError`;
* every double is printed exactly, and every numeral in the file is at most
  :data:`NUMERAL_LIMIT` ``= 2^53`` in magnitude: dReal converts each numeral to a double and
  refuses larger ones (``convert_int64_to_double`` in dReal's ``dreal/util/math.cc``).  A
  double is ``m * 2^e`` with ``m < 2^53``; it is printed as ``m``, ``(* m 2^a 2^b ...)`` or
  ``(/ m 2^a 2^b ...)`` with every factor ``2^a <= 2^53`` (n-ary ``*``/``/`` fold left, so
  each step is an exact operation on doubles, also for subnormals), negatives as ``(- ...)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..conditions.from_certificate import certificate_queries
from ..conditions.query import Query
from ..graph.instructions import read
from .dialects import CORE_WORDS, CVC5_FUNCTIONS, DREAL, READ_WORDS, Dialect

#: commands and reserved words that must never be used as plain symbols (with every word a
#: dialect prints or the reader reads)
RESERVED = frozenset({
    "let", "forall", "exists", "par", "as", "_", "!", "true", "false", "assert", "check-sat",
    "declare-fun", "declare-const", "define-fun", "exit", "set-logic", "set-info",
    "set-option", "push", "pop", "get-model", "maximize", "minimize", "BINARY", "DECIMAL",
    "HEXADECIMAL", "NUMERAL", "STRING", *CORE_WORDS, "=>", "xor", "distinct", *READ_WORDS,
    *CVC5_FUNCTIONS})
#: deepest single-use chain printed inline before a binding is introduced
MAX_INLINE_DEPTH = 48
#: largest numeral magnitude dReal reads (``convert_int64_to_double``: 2^digits of a double)
NUMERAL_LIMIT = 2 ** 53
_POW_STEP = 53                                   # 2^53 is the largest power-of-two numeral
_SIMPLE_SYMBOL = re.compile(r"[A-Za-z~!@$%^&*_+=<>.?/-][0-9A-Za-z~!@$%^&*_+=<>.?/-]*")
_PLACEHOLDER = re.compile(r"\{(\d+)\}")
_NUMERAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


# -- numbers and names ---------------------------------------------------------------------
def smt_number(value: float) -> str:
    """The exact SMT-LIB term of a finite double, with numerals ``<= 2^53``.

    ``0.1`` -> ``(/ 3602879701896397 9007199254740992 4)``, ``-3.0`` -> ``(- 3)``,
    ``2.0**-60`` -> ``(/ 1 9007199254740992 128)``.
    """
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"cannot print the non-finite constant {v!r} in SMT-LIB")
    if v == 0.0:
        return "0"
    p, q = abs(v).as_integer_ratio()
    text = _ratio_text(p, q)
    return f"(- {text})" if v < 0 else text


def _powers(k: int) -> list[str]:
    """``2^k`` as numerals ``2^53, 2^53, ..., 2^r`` whose product is ``2^k``."""
    out = []
    while k > 0:
        step = min(k, _POW_STEP)
        out.append(str(2 ** step))
        k -= step
    return out


def _ratio_text(p: int, q: int) -> str:
    """``p / q`` (``q`` a power of two, from ``as_integer_ratio``) with numerals <= 2^53."""
    if q == 1:
        if p <= NUMERAL_LIMIT:
            return str(p)
        k = (p & -p).bit_length() - 1          # p = m * 2^k, m odd < 2^53
        return "(* " + " ".join([str(p >> k), *_powers(k)]) + ")"
    if q <= NUMERAL_LIMIT:
        return f"(/ {p} {q})"                  # p odd < 2^53
    return "(/ " + " ".join([str(p), *_powers(q.bit_length() - 1)]) + ")"


def numeral_tokens(text: str) -> list[str]:
    """Every numeral or decimal token of SMT-LIB ``text`` (comments, ``|quoted|`` symbols
    and ``"strings"`` skipped)."""
    out = []
    for line in text.splitlines():
        if line.lstrip().startswith(";"):
            continue
        code = re.sub(r"\|[^|]*\||\"[^\"]*\"", " ", line).split(";", 1)[0]
        out.extend(t for t in re.findall(r"[^\s()]+", code) if _NUMERAL.fullmatch(t))
    return out


def numerals_beyond(text: str, limit: int = NUMERAL_LIMIT) -> list[str]:
    """Integer numerals of ``text`` above ``limit`` in magnitude: dReal stops on those
    (``Fail to convert a int64_t value ... to double``)."""
    return [t for t in numeral_tokens(text)
            if t.lstrip("+-").isdigit() and abs(int(t)) > limit]


def smt_symbol(name: str) -> str:
    """``name`` as an SMT-LIB symbol: plain when it is a simple ASCII symbol and not a
    reserved or function word, else quoted ``|name|``."""
    if _SIMPLE_SYMBOL.fullmatch(name) and name not in RESERVED:
        return name
    if "|" in name or "\\" in name:
        raise ValueError(f"state name {name!r} cannot be written as an SMT-LIB symbol")
    return f"|{name}|"


def _ascii(text: str) -> str:
    for a, b in (("·", "."), ("∪", " U "), ("∩", " n "), ("∖", "\\"), ("∈", " in "),
                 ("≤", "<="), ("≥", ">="), ("→", "->"), ("−", "-")):
        text = text.replace(a, b)
    text = re.sub(r"  +", " ", text)
    return text.encode("ascii", "replace").decode("ascii")


# -- the printer --------------------------------------------------------------------------
@dataclass(frozen=True)
class Header:
    """What the comment lines at the top of an exported file say."""

    model: str = ""
    model_path: str = ""
    model_sha256: str = ""
    certificate: str = ""
    generator: str = ""
    level: float | None = None
    notes: tuple[str, ...] = ()


def _leaves(formula, out: list) -> tuple:
    """Replace the SX leaves of a sets-style formula by output indices (``out`` collects SX)."""
    kind = formula[0]
    if kind in ("le", "lt"):
        out.append(formula[1])
        return (kind, len(out) - 1)
    if kind in ("and", "or"):
        return (kind, tuple(_leaves(f, out) for f in formula[1]))
    raise ValueError(f"unknown set formula node {kind!r}")


class _Printer:
    def __init__(self, query: Query, states: Sequence[str], dialect: Dialect) -> None:
        self.query, self.dialect = query, dialect
        self.names = [smt_symbol(s) for s in states]
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"duplicate state names {list(states)}")
        self.goal_name = self._fresh("goal")
        self.band_name = self._fresh("W_minus_l")
        self.prefix = "t"
        while any(re.fullmatch(re.escape(self.prefix) + r"\d+", s) for s in states):
            self.prefix += "t"
        self.words: set[str] = set()

    def _fresh(self, base: str) -> str:
        taken = set(self.names)
        while base in taken:
            base += "_"
        return base

    # graph -> let levels -------------------------------------------------------------
    def walk(self, outputs: list[ca.SX], named: dict[int, str]) -> None:
        """Print the nodes of ``x -> outputs``; ``named[k]`` names output ``k``'s node."""
        x = self.query.x
        f = ca.Function("smt2_export", [x], [ca.SX(o) for o in outputs])
        g = self.graph = read(f)
        n = len(g.nodes)
        uses = np.zeros(n, int)
        for node in g.nodes:
            for a in node.args:
                uses[a] += 1
        self.out_nodes = [out[0] if out and out[0] is not None else None for out in g.outputs]
        self.name: dict[int, str] = {}
        for k, label in named.items():
            v = self.out_nodes[k]
            if v is not None and g.nodes[v].kind == "op" and v not in self.name:
                self.name[v] = label
        self.text: list[str] = [""] * n
        self.need = np.zeros(n, int)       # let level needed to reference the node
        self.level: dict[int, int] = {}    # bound node -> its let level
        depth = np.zeros(n, int)
        for i, node in enumerate(g.nodes):
            if node.kind == "input":
                self.text[i] = self.names[node.payload[1]]
                continue
            if node.kind == "const":
                self.text[i] = smt_number(node.payload)
                continue
            tmpl = self.dialect.template(node, g)
            self.words.update(re.findall(r"\(([^\s()]+)", tmpl))
            counts = [tmpl.count("{" + str(j) + "}") for j in range(len(node.args))]
            for a, c in zip(node.args, counts, strict=True):
                if c > 1 and g.nodes[a].kind == "op" and a not in self.level:
                    self._bind(a)           # a repeated argument is printed once, by name
            refs = [self.ref(a) for a in node.args]
            self.text[i] = _PLACEHOLDER.sub(lambda m, r=refs: r[int(m.group(1))], tmpl)
            self.need[i] = max((self.need[a] for a in node.args), default=0)
            depth[i] = 1 + max((depth[a] for a in node.args if a not in self.level),
                               default=0)
            if uses[i] > 1 or i in self.name or depth[i] > MAX_INLINE_DEPTH:
                self._bind(i)
        self.aliases: list[tuple[int, str, str]] = []    # (level, name, text)
        for k, label in named.items():
            v = self.out_nodes[k]
            if v is None or self.name.get(v) != label:
                lev = 1 if v is None or v not in self.level else self.level[v] + 1
                self.aliases.append((lev, label, self.ref(v)))

    def _bind(self, i: int) -> None:
        self.level[i] = int(self.need[i]) + 1
        self.need[i] = self.level[i]
        self.name.setdefault(i, f"{self.prefix}{i}")

    def ref(self, i: int | None) -> str:
        if i is None:
            return "0"
        return self.name[i] if i in self.level else self.text[i]

    def lets(self) -> tuple[list[str], int]:
        """Opening lines of the nested ``let`` levels, and how many to close."""
        by_level: dict[int, list[tuple[str, str]]] = {}
        for i in sorted(self.level):
            by_level.setdefault(self.level[i], []).append((self.name[i], self.text[i]))
        for lev, label, text in self.aliases:
            by_level.setdefault(lev, []).append((label, text))
        lines = []
        for lev in sorted(by_level):
            lines.append(" (let (")
            lines.extend(f"  ({name} {text})" for name, text in by_level[lev])
            lines.append(" )")
        return lines, len(by_level)

    # formulas -------------------------------------------------------------------------
    def atom(self, kind: str, k: int) -> str:
        """``("le", k)`` -> ``(<= e 0)``, or ``(<= c x)``/``(<= x c)`` for a plain bound."""
        rel = "<=" if kind == "le" else "<"
        v = self.out_nodes[k]
        if v is None:
            return f"({rel} 0 0)"
        nodes = self.graph.nodes
        node = nodes[v]
        if node.kind == "input":
            return f"({rel} {self.text[v]} 0)"
        if node.kind == "op" and v not in self.level:
            args = [nodes[a] for a in node.args]
            if node.code == ca.OP_SUB and args[0].kind == "const" and args[1].kind == "input":
                return f"({rel} {self.text[node.args[0]]} {self.text[node.args[1]]})"
            if node.code == ca.OP_SUB and args[0].kind == "input" and args[1].kind == "const":
                return f"({rel} {self.text[node.args[0]]} {self.text[node.args[1]]})"
            if node.code == ca.OP_NEG and args[0].kind == "input":
                return f"({rel} 0 {self.text[node.args[0]]})"
        return f"({rel} {self.ref(v)} 0)"

    def formula(self, tree: tuple) -> str:
        kind = tree[0]
        if kind in ("le", "lt"):
            return self.atom(kind, tree[1])
        parts = [self.formula(t) for t in tree[1]]
        if not parts:
            return "true" if kind == "and" else "false"
        if len(parts) == 1:
            return parts[0]
        return f"({kind} " + " ".join(parts) + ")"


def _box_bounds(names: list[str], lo: np.ndarray, hi: np.ndarray,
                hull: tuple[np.ndarray, np.ndarray] | None = None) -> list[str]:
    """Atoms of ``lo <= x <= hi``, skipping bounds the ``hull`` already asserts."""
    parts = []
    for i, s in enumerate(names):
        a, b = float(lo[i]), float(hi[i])
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ValueError(f"search box is unbounded in {s}: [{a}, {b}]; SMT export needs "
                             "a bounded search box")
        if a == b and (hull is None or not (hull[0][i] == a == hull[1][i])):
            parts.append(f"(= {s} {smt_number(a)})")
            continue
        if hull is None or a > hull[0][i]:
            parts.append(f"(<= {smt_number(a)} {s})")
        if hull is None or b < hull[1][i]:
            parts.append(f"(<= {s} {smt_number(b)})")
    return parts


def header_lines(query: Query, header: Header | None, dialect: Dialect) -> list[str]:
    h = header or Header()
    lines = [f"; symbarrier SMT-LIB2 export ({dialect.name} dialect)"]
    if h.model:
        lines.append(f"; model: {h.model}" + (f" ({h.model_path})" if h.model_path else ""))
    elif h.model_path:
        lines.append(f"; model: {h.model_path}")
    if h.model_sha256:
        lines.append(f"; model sha256: {h.model_sha256}")
    if h.certificate:
        lines.append(f"; certificate: {h.certificate}")
    if h.generator:
        lines.append(f"; W(x) = {h.generator}")
    if h.level is not None:
        lines.append(f"; level l = {float(h.level)!r}")
    lines.append(f"; query {query.name}: {query.math or 'goal(x) < 0 on the region'}")
    lines.append("; asserted: the negation, x in the region and goal(x) >= 0"
                 + (" on W(x) - l = 0" if query.band_sx is not None else ""))
    lines.extend(f"; {note}" for note in h.notes)
    lines.append("; expected: unsat")
    return [_ascii(line) for line in lines]


def query_to_smt2(query: Query, states: Sequence[str] | None = None,
                  header: Header | None = None, dialect: Dialect = DREAL) -> str:
    """The SMT-LIB2 text whose ``unsat`` proves ``query`` (see the module docstring)."""
    n = query.n
    states = list(states) if states is not None else [f"x{i + 1}" for i in range(n)]
    if len(states) != n:
        raise ValueError(f"{len(states)} state names for a query over {n} states")
    pr = _Printer(query, states, dialect)
    outputs: list[ca.SX] = [query.goal_sx]
    named = {0: pr.goal_name}
    if query.band_sx is not None:
        outputs.append(query.band_sx)
        named[1] = pr.band_name
    include = [_leaves(s.formula(query.x), outputs) for s in query.include]
    exclude = [_leaves(s.formula(query.x), outputs) for s in query.exclude]
    pr.walk(outputs, named)

    boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in query.search]
    if not boxes:
        raise ValueError(f"query '{query.name}' has no search box")
    hull = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))
    body: list[str] = []
    for tree in include:
        body.append(pr.formula(tree))
    for tree in exclude:
        body.append(f"(not {pr.formula(tree)})")
    if query.band_sx is not None:
        body.append(f"(= {pr.band_name} 0)")
    body.append(f"(>= {pr.goal_name} 0)")

    words = set(pr.words)
    lines = header_lines(query, header, dialect)
    lines.append(f"(set-logic {dialect.logic_for(words)})")
    lines.extend(f"(declare-fun {s} () Real)" for s in pr.names)
    lines.extend(f"(assert {a})" for a in _box_bounds(pr.names, *hull))
    if len(boxes) > 1:
        cases = [_box_bounds(pr.names, lo, hi, hull) for lo, hi in boxes]
        if all(cases):
            alts = [c[0] if len(c) == 1 else "(and " + " ".join(c) + ")" for c in cases]
            lines.append("; x lies in one of the search boxes")
            lines.append("(assert (or " + " ".join(alts) + "))")
    let_lines, depth = pr.lets()
    lines.append("(assert")
    lines.extend(let_lines)
    lines.append(" (and" if len(body) > 1 else "")
    lines.extend(f"  {b}" for b in body)
    lines.append(" " + ")" * (depth + (1 if len(body) > 1 else 0)) + ")")
    lines.extend(["(check-sat)", "(exit)"])
    return "\n".join(line for line in lines if line) + "\n"


def export_queries(queries: Sequence[Query], out_dir: str | Path,
                   states: Sequence[str] | None = None, header: Header | None = None,
                   dialect: Dialect = DREAL) -> list[Path]:
    """Write ``<query.name>.smt2`` for each query into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for q in queries:
        path = out / f"{q.name}.smt2"
        path.write_text(query_to_smt2(q, states, header, dialect))
        paths.append(path)
    return paths


def export_certificate(spec, cert, out_dir: str | Path, *,
                       certificate_path: str | Path | None = None,
                       dialect: Dialect = DREAL) -> list[Path]:
    """Write ``lie.smt2``, ``initial.smt2``, ``unsafe.smt2`` (and ``faces.smt2``) of a
    certificate, rebuilt from the model by ``certificate_queries``; returns the paths."""
    queries = certificate_queries(spec, cert)
    return export_queries(queries, out_dir, spec.states,
                          header_for(spec, cert, certificate_path), dialect)


def header_for(spec=None, cert=None, cert_path: str | Path | None = None) -> Header:
    """A :class:`Header` from a ModelSpec and a Certificate (both optional)."""
    kw: dict = {}
    if spec is not None:
        kw.update(model=spec.name, model_path=str(spec.path), model_sha256=spec.sha256)
    if cert is not None:
        desc = f"status {cert.status}, verifier {cert.verifier}, lie_region {cert.lie_region}"
        kw["certificate"] = (f"{cert_path} ({desc})" if cert_path else desc)
        if cert.generator is not None:
            kw["generator"] = cert.generator.expression
        kw["level"] = cert.level
        if not kw.get("model_sha256"):
            kw["model_sha256"] = cert.model_sha256
    return Header(**kw)
