"""Load a ``symbarrier: 1`` model file into a frozen :class:`ModelSpec`."""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..errors import ModelFileError
from ..options import InFile, validate_options
from ..system.network import load_network
from ..system.sets import Ball, Box, Inequalities, OutsideBox, StateSet, Union
from .expr import to_number, to_relation, to_sx
from .names import describe, lookalike_pairs, normalize
from .spec import ControllerSpec, ModelSpec, SynthesisOptions
from .yamlio import KeyPath, YamlDoc

TOP_KEYS = ("symbarrier", "name", "description", "states", "inputs", "parameters", "dynamics",
            "outputs", "controller", "sets", "synthesis")
SET_KINDS = ("box", "outside_box", "ball", "inequalities", "union")
logger = logging.getLogger(__name__)


class _Loader:
    def __init__(self, path: str | Path) -> None:
        self.doc = YamlDoc(path, "model file")
        self.doc.version("symbarrier", 1)
        self.data = self.doc.mapping(self.doc.data, (), TOP_KEYS, ("states", "dynamics", "sets"))

    def names(self) -> None:
        """States, inputs and parameters, NFKC-normalised as the expression parser reads
        names: two that normalise alike are one name declared twice (exit 2, naming both)."""
        d = self.doc
        self.states = d.name_list(self.data["states"], ("states",))
        if not self.states:
            raise d.error("declare at least one state", ("states",))
        self.inputs = d.name_list(self.data.get("inputs") or [], ("inputs",))
        raw = self.data.get("parameters")
        raw = d.name_keys({} if raw is None else raw, ("parameters",))
        self.parameters = tuple((k, to_number(v, **d.where(("parameters", k))))
                                for k, v in raw.items())
        where = {**{s: "states" for s in self.states}, **{s: "inputs" for s in self.inputs}}
        for name in (*self.states, *self.inputs, *(p for p, _ in self.parameters)):
            if name in ("pi", "e"):
                raise d.error(f"the name '{name}' is the constant {name}; choose another name",
                              (where.get(name, "parameters"),))
        self._distinct([("states", self.states), ("inputs", self.inputs),
                        ("parameters", tuple(p for p, _ in self.parameters))])
        self.x = ca.SX.sym("x", len(self.states))
        self.u = ca.SX.sym("u", len(self.inputs))
        self.symbols = {s: self.x[i] for i, s in enumerate(self.states)}
        self.symbols.update({s: self.u[i] for i, s in enumerate(self.inputs)})
        self.symbols.update({p: ca.SX(v) for p, v in self.parameters})

    def _distinct(self, groups: list[tuple[str, tuple[str, ...]]]) -> None:
        """No name in two groups; warn about declared names that only look alike."""
        seen: dict[str, str] = {}
        for group, names in groups:
            for name in names:
                if name in seen:
                    raise self.doc.error(f"name '{name}' is declared twice (in {seen[name]} and "
                                         f"{group}; names are compared after Unicode NFKC "
                                         "normalisation)", (group,))
                seen[name] = group
        for a, b in lookalike_pairs(seen):
            logger.warning("%s: the declared names %s and %s look alike but are different "
                           "names; consider renaming one", self.doc.file, describe(a),
                           describe(b))

    def dynamics(self) -> tuple[tuple[str, ...], ca.SX]:
        d = self.doc
        raw = d.name_keys(self.data["dynamics"], ("dynamics",), self.states)
        missing = [s for s in self.states if s not in raw]
        if missing:
            raise d.error(f"missing dynamics for state(s) {', '.join(missing)}: give dx/dt for "
                          "every declared state", ("dynamics",))
        texts = tuple(str(raw[s]) for s in self.states)
        sx = [to_sx(raw[s], self.symbols, **d.where(("dynamics", s))) for s in self.states]
        return texts, ca.vertcat(*sx)

    def outputs(self) -> tuple[tuple[str, ...], ca.SX]:
        """``y = g(x)``: a list of expressions (named by the expression when it is a name,
        else ``y1, y2, ...``) or a mapping name: expression; names NFKC-normalised."""
        d, raw = self.doc, self.data.get("outputs", list(self.states))
        state_syms = {k: v for k, v in self.symbols.items() if k not in self.inputs}
        if isinstance(raw, dict):
            items = [(k, e, ("outputs", k)) for k, e in d.name_keys(raw, ("outputs",)).items()]
        elif isinstance(raw, list):
            items = [(normalize(e) if isinstance(e, str) and e.isidentifier() else f"y{i + 1}",
                      e, ("outputs", i)) for i, e in enumerate(raw)]
        else:
            raise d.error("expected a list of output expressions or a mapping name: expression",
                          ("outputs",))
        if not items:
            raise d.error("declare at least one output (or omit 'outputs' to use the states)",
                          ("outputs",))
        names = [n for n, _, _ in items]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise d.error(f"two outputs are named '{name}'; give distinct names with the "
                              "mapping form {name: expression}", items[i][2])
        sx = [to_sx(e, state_syms, **d.where(path)) for _, e, path in items]
        return tuple(names), ca.vertcat(*sx)

    def controller(self, output_names, y_sx) -> tuple[ControllerSpec, ca.SX | None]:
        d, raw = self.doc, self.data.get("controller")
        if not self.inputs:
            if raw:
                raise d.error("a controller is given but the model declares no inputs; "
                              "add 'inputs: [u]' or remove the controller", ("controller",))
            return ControllerSpec(), None
        if raw is None:
            raise d.error(f"the model declares inputs {list(self.inputs)} but no controller; "
                          "add 'controller: {network: FILE}' or 'controller: {expression: ...}'")
        d.mapping(raw, ("controller",), ("network", "expression"))
        if ("network" in raw) == ("expression" in raw):
            raise d.error("give exactly one of 'network' or 'expression'", ("controller",))
        if "network" in raw:
            if not isinstance(raw["network"], str) or not raw["network"]:
                raise d.error("expected the network file's path (relative to this model file)",
                              ("controller", "network"))
            path = Path(self.doc.file).parent / raw["network"]
            try:
                net = load_network(path, output_names, self.inputs)
            except ModelFileError as err:
                raise ModelFileError(f"{err} (referenced from controller.network)",
                                     **self.doc.where(("controller", "network"))) from err
            if net.outputs != self.inputs:
                raise d.error(f"the network outputs {list(net.outputs)} but the model inputs are "
                              f"{list(self.inputs)}", ("controller", "network"))
            return ControllerSpec(network=net), net.sx(y_sx)
        exprs = d.name_keys(raw["expression"], ("controller", "expression"), self.inputs,
                            self.inputs)
        ysyms = ca.SX.sym("y", y_sx.numel())
        names = {n: ysyms[i] for i, n in enumerate(output_names)}
        sx = [to_sx(exprs[u], names, **d.where(("controller", "expression", u)))
              for u in self.inputs]
        h = ca.Function("h", [ysyms], [ca.vertcat(*sx)])
        return (ControllerSpec(expressions=tuple((u, str(exprs[u])) for u in self.inputs)),
                h(y_sx))

    def bounds(self, raw: Any, path: KeyPath, need_all: bool) -> Box:
        d = self.doc
        raw = d.name_keys(raw, path, self.states, self.states if need_all else ())
        lo, hi = np.full(len(self.states), -np.inf), np.full(len(self.states), np.inf)
        for i, s in enumerate(self.states):
            if s not in raw:
                continue
            pair = raw[s]
            if not isinstance(pair, list) or len(pair) != 2:
                raise d.error("expected [lower, upper]", (*path, s))
            lo[i], hi[i] = (to_number(v, **d.where((*path, s, j))) for j, v in enumerate(pair))
            if not lo[i] < hi[i]:
                raise d.error(f"empty or inverted bounds [{pair[0]}, {pair[1]}]: the lower bound "
                              "must be smaller than the upper bound", (*path, s))
        return Box(lo, hi)

    def set_spec(self, raw: Any, path: KeyPath) -> StateSet:
        d = self.doc
        d.mapping(raw, path, SET_KINDS)
        if len(raw) != 1:
            raise d.error(f"a set is one of {', '.join(SET_KINDS)}, e.g. "
                          "{box: {x: [-1, 1]}}; use 'union' to combine sets", path)
        kind, body = next(iter(raw.items()))
        sub = (*path, kind)
        if kind == "box":
            return self.bounds(body, sub, need_all=False)
        if kind == "outside_box":
            return OutsideBox(self.bounds(body, sub, need_all=False))
        if kind == "ball":
            return self.ball(body, sub)
        if kind == "inequalities":
            return self.inequalities(body, sub)
        if not isinstance(body, list) or not body:
            raise d.error("expected a non-empty list of sets", sub)
        return Union(tuple(self.set_spec(m, (*sub, i)) for i, m in enumerate(body)))

    def ball(self, body: Any, path: KeyPath) -> Ball:
        d = self.doc
        d.mapping(body, path, ("center", "radius"), ("center", "radius"))
        center = body["center"]
        if not isinstance(center, list) or len(center) != len(self.states):
            raise d.error(f"center must list {len(self.states)} numbers, one per state",
                          (*path, "center"))
        c = np.array([to_number(v, **d.where((*path, "center", i))) for i, v in enumerate(center)])
        r = to_number(body["radius"], **d.where((*path, "radius")))
        if not r > 0:
            raise d.error("radius must be positive", (*path, "radius"))
        return Ball(c, r)

    def inequalities(self, body: Any, path: KeyPath) -> Inequalities:
        d = self.doc
        if not isinstance(body, list) or not body:
            raise d.error("expected a non-empty list like [\"x1^2 + x2^2 <= 1\"]", path)
        names = {k: v for k, v in self.symbols.items() if k not in self.inputs}
        rel = [to_relation(t, names, **d.where((*path, i))) for i, t in enumerate(body)]
        g = ca.Function("set_constraints", [self.x], [ca.vertcat(*[r[0] for r in rel])],
                        ["x"], ["g"])
        return Inequalities(tuple(str(t) for t in body), g, tuple(r[1] for r in rel))

    def sets(self) -> tuple[StateSet, StateSet, Box]:
        d, raw = self.doc, self.data["sets"]
        d.mapping(raw, ("sets",), ("initial", "unsafe", "domain"), ("initial", "unsafe", "domain"))
        dom = raw["domain"]
        d.mapping(dom, ("sets", "domain"), SET_KINDS)
        if not isinstance(dom, dict) or list(dom) != ["box"]:
            raise d.error("the domain must be a bounded box: {box: {x1: [lo, hi], ...}} "
                          "giving bounds for every state", ("sets", "domain"))
        domain = self.bounds(dom["box"], ("sets", "domain", "box"), need_all=True)
        return (self.set_spec(raw["initial"], ("sets", "initial")),
                self.set_spec(raw["unsafe"], ("sets", "unsafe")), domain)

    def synthesis(self) -> SynthesisOptions:
        """The ``synthesis:`` block, checked by :func:`symbarrier.options.validate_options`."""
        return validate_options(self.data.get("synthesis"),
                                source=InFile(self.doc, ("synthesis",)),
                                n_states=len(self.states))


def load_model(path: str | Path) -> ModelSpec:
    """Read and validate a model file; raises :class:`ModelFileError` on bad input."""
    ld = _Loader(path)
    ld.names()
    texts, f_sx = ld.dynamics()
    out_names, y_sx = ld.outputs()
    controller, h_sx = ld.controller(out_names, y_sx)
    initial, unsafe, domain = ld.sets()
    raw_name = ld.data.get("name", Path(path).stem)
    return ModelSpec(
        path=str(path), sha256=hashlib.sha256(ld.doc.text.encode()).hexdigest(),
        name=str(raw_name), description=str(ld.data.get("description", "")),
        states=ld.states, inputs=ld.inputs, parameters=ld.parameters, dynamics=texts,
        outputs=out_names, controller=controller, initial=initial, unsafe=unsafe,
        domain=domain, synthesis=ld.synthesis(), x=ld.x, u=ld.u, dynamics_sx=f_sx,
        outputs_sx=y_sx, controller_sx=h_sx)
