"""The import graph of the package: no cycles, and imports point downward only.

Edges are read from the source, as ``../shared/tools/importcycles.py`` reads them: every
``import`` / ``from ... import`` of the package, at module level or inside a function, is an
edge from the importing module to the imported one (a name imported from a package resolves
to its submodule when one exists); edges into a package's ``__init__`` are left out.

The layering (README "Layout"; the lowest layer first).  A module belongs to the layer of
the longest prefix that names it; a module may import from its own layer and the layers
below, never from a layer above.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "symbarrier"

#: (module prefix, layer): 0 is the bottom
LAYERS: dict[str, int] = {
    # leaves: errors, verdicts, bounded file reading, output-path checks, the verifier names
    "errors": 0, "verdicts": 0, "fileio": 0, "outpaths": 0, "cli_pipes": 0, "verifiers.names": 0,
    # the one options validator and the model-file text layer (YAML, grammar, names)
    "options": 1, "model.yamlio": 1, "model.grammar": 1, "model.expr": 1, "model.names": 1,
    # numerics: the CasADi graph walker and the op table; interval arithmetic
    "graph": 2, "interval": 2,
    # the pieces of a plant: activations, networks and their enclosures, sets
    "system.activations": 3, "system.network": 3, "system.enclosures": 3,
    "system.enclosures_arb": 3, "system.sets": 3, "system.netfiles": 3,
    # the model file as a frozen spec (it holds networks and sets)
    "model": 4,
    # what is built from a spec: the closed loop, set relations, traces, templates; the
    # certificate document
    "system": 5, "simulation": 5, "template": 5, "certificate": 5,
    # the re-check of a falsification witness (integrates the closed loop)
    "witness": 5,
    # the barrier conditions and their queries
    "conditions": 6,
    # the verifiers and the SMT-LIB layer
    "verifiers": 7, "export": 7,
    # the synthesis loops
    "synth": 8,
    # front ends
    "api": 9, "api_sim": 9, "plotting": 9, "train": 9, "batch": 9, "cli": 9, "cli_report": 9,
    "exitcodes": 9,
}


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _edges(mods: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    anchor = base[: len(base) - node.level + 1]
                    mod = ".".join(anchor + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod
                           for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != name and mods[t].name != "__init__.py":
                    graph[name].add(t)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected groups of two or more modules (iterative Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        u = stack.pop()
                        on.discard(u)
                        comp.append(u)
                        if u == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def layer(module: str) -> int:
    """The layer of ``symbarrier.<module>`` (longest matching prefix)."""
    rel = module.removeprefix("symbarrier").lstrip(".")
    parts = rel.split(".")
    for k in range(len(parts), 0, -1):
        key = ".".join(parts[:k])
        if key in LAYERS:
            return LAYERS[key]
    raise KeyError(module)


GRAPH = _edges(_modules())


def test_no_import_cycles():
    assert _cycles(GRAPH) == []


def test_every_module_has_a_layer():
    missing = [m for m in GRAPH if m != "symbarrier" and not _has_layer(m)]
    assert not missing, f"add these modules to LAYERS: {missing}"


def _has_layer(module: str) -> bool:
    try:
        layer(module)
    except KeyError:
        return False
    return True


def test_imports_point_downward():
    upward = sorted(f"{a} (layer {layer(a)}) imports {b} (layer {layer(b)})"
                    for a, bs in GRAPH.items() if a != "symbarrier"
                    for b in bs if layer(b) > layer(a))
    assert not upward, "\n".join(upward)


@pytest.mark.parametrize("source, expected", [
    ("from .b import x\n", {"p.b"}),
    ("def f():\n    from . import b\n", {"p.b"}),          # function-level imports count
    ("import p.b.c\n", {"p.b"}),                           # a submodule that is not a file
])
def test_edges_are_read_as_the_cycle_tool_reads_them(tmp_path, source, expected):
    """The reader itself: relative, absolute and function-level imports are edges."""
    pkg = tmp_path / "p"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(source)
    (pkg / "b.py").write_text("x = 1\n")
    mods = {"p": pkg / "__init__.py", "p.a": pkg / "a.py", "p.b": pkg / "b.py"}
    assert _edges(mods)["p.a"] == expected


def test_a_cycle_is_found():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
