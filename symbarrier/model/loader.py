"""Load a ``symbarrier: 1`` model file, or a Python mapping in the same schema, into a frozen
:class:`ModelSpec`.

Names in scope: parameters are constants usable in every expression (dynamics, outputs,
controller expressions, set inequalities, ball centres and radii, box bounds, a custom
basis); states in the dynamics, outputs and sets; inputs only in the dynamics; the outputs
(and parameters) in controller expressions.  A name may be declared once.
"""

from __future__ import annotations

import difflib
import hashlib
import logging
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..errors import ModelFileError, ModelFileErrors, UsageError
from ..options import InFile, validate_options
from ..system.network import load_network, network_from_doc
from ..system.sets import Ball, Box, Inequalities, OutsideBox, StateSet, Union
from .expr import FUNCTIONS, to_number, to_relation, to_sx
from .inmemory import canonical_sha256, plain_document
from .names import describe, lookalike_pairs, normalize
from .spec import ControllerSpec, ModelSpec, SynthesisOptions
from .yamlio import KeyPath, YamlDoc

TOP_KEYS = ("symbarrier", "name", "description", "states", "inputs", "parameters", "dynamics",
            "outputs", "controller", "sets", "synthesis")
SET_KINDS = ("box", "outside_box", "ball", "inequalities", "union")
#: independent errors one load reports at most (then it stops)
MAX_ERRORS = 20
logger = logging.getLogger(__name__)

MAX_BALL = 1e150   # |x - c|^2 <= r^2 in floats: r^2 and |c|^2 stay far below 1.8e308


class _Errors:
    """The independent errors of one model file, collected so that one run reports them all.

    :meth:`attempt` runs one check and records its :class:`ModelFileError` instead of
    stopping; :meth:`collected` raises what was recorded at the end (the error itself when
    there is one, else a :class:`ModelFileErrors` listing them in file order).  An error
    raised outside :meth:`attempt` (one that makes later checks meaningless: no states) ends
    the load at once, together with those recorded before it.  At :data:`MAX_ERRORS` the
    load stops too.
    """

    def __init__(self, file: str) -> None:
        self.file = file
        self.items: list[ModelFileError] = []

    def add(self, err: ModelFileError) -> None:
        if isinstance(err, ModelFileErrors):
            raise err
        if getattr(err, "follow_on", False) and self.items:   # caused by a reported error
            return
        if any(str(e) == str(err) for e in self.items):
            return
        self.items.append(err)
        if len(self.items) >= MAX_ERRORS:
            raise self._combined(truncated=True)

    def attempt(self, check: Callable[..., Any], *args: Any, default: Any = None,
                **kwargs: Any) -> Any:
        """``check(*args, **kwargs)``, or ``default`` after recording its error."""
        try:
            return check(*args, **kwargs)
        except ModelFileErrors:
            raise
        except ModelFileError as err:
            self.add(err)
            return default

    @contextmanager
    def collected(self) -> Iterator[None]:
        try:
            yield
        except ModelFileErrors:
            raise
        except ModelFileError as err:
            self.add(err)
            raise self._combined() from err
        if self.items:
            raise self._combined()

    def _combined(self, truncated: bool = False) -> ModelFileError:
        if len(self.items) == 1 and not truncated:
            return self.items[0]
        order = sorted(self.items, key=lambda e: (e.file != self.file, e.line is None,
                                                   e.line or 0))
        return ModelFileErrors(order, file=self.file, truncated=truncated)


class _Loader:
    def __init__(self, path: str | Path, doc: YamlDoc | None = None) -> None:
        self.doc = YamlDoc(path, "model file") if doc is None else doc
        self.errors = _Errors(self.doc.file)
        self.network_bytes: bytes | None = None   # a network file's bytes, once read
        self.doc.version("symbarrier", 1)

    def top(self) -> None:
        """The top-level keys; without ``states`` nothing else can be checked."""
        self.data = self._mapping(self.doc.data, (), TOP_KEYS, ("states", "dynamics", "sets"))
        if "states" not in self.data:       # reported (or a typo of it was): stop
            raise (self.errors.items[-1] if self.errors.items
                   else self.doc.error("missing required key 'states'"))

    def _mapping(self, value: Any, path: KeyPath, allowed: Iterable[str],
                 required: Iterable[str] = ()) -> Mapping[str, Any]:
        """:meth:`YamlDoc.mapping`, recording every unknown and missing key rather than the
        first; returns the known keys (a missing key that an unknown one is a typo of is not
        reported twice).  Not a mapping at all: raised."""
        allowed, d = [str(a) for a in allowed], self.doc
        if not isinstance(value, Mapping):
            return d.mapping(value, path, allowed, required)
        for key in value:
            if key not in allowed:
                self.errors.attempt(d.mapping, {key: None}, path, allowed)
        typos = {m for k in value if k not in allowed
                 for m in difflib.get_close_matches(str(k), allowed, n=1, cutoff=0.6)}
        for key in required:
            if key not in value and key not in typos:
                self.errors.add(d.error(f"missing required key '{key}'", path))
        return {k: v for k, v in value.items() if k in allowed}

    def _name_keys(self, value: Any, path: KeyPath, allowed: Iterable[str] | None = None,
                   required: Iterable[str] = ()) -> dict[str, Any]:
        """:meth:`YamlDoc.name_keys`, recording every bad key rather than the first and going
        on with the good ones.  Not a mapping at all: raised."""
        d = self.doc
        try:
            return d.name_keys(value, path, allowed, required)
        except ModelFileError:
            if not isinstance(value, Mapping):
                raise
        out: dict[str, Any] = {}
        original: dict[str, str] = {}
        for key, item in value.items():
            one = self.errors.attempt(d.name_keys, {key: item}, path, allowed)
            if not one:
                continue
            norm = next(iter(one))
            if norm in out:
                self.errors.add(d.error(YamlDoc._collision(original[norm], key), (*path, key)))
            else:
                out[norm], original[norm] = item, key
        for key in required:
            if key not in out:
                self.errors.add(d.error(f"missing required key '{key}'", path))
        return out

    def names(self) -> None:
        """States, inputs and parameters, NFKC-normalised as the expression parser reads
        names: two that normalise alike are one name declared twice (exit 2, naming both)."""
        d = self.doc
        self.states = d.name_list(self.data["states"], ("states",))
        if not self.states:
            raise d.error("declare at least one state", ("states",))
        self.inputs = d.name_list(self.data.get("inputs") or [], ("inputs",))
        raw = self.data.get("parameters")
        raw = self._name_keys({} if raw is None else raw, ("parameters",))
        values = {k: self.errors.attempt(to_number, v, **d.where(("parameters", k)))
                  for k, v in raw.items()}
        self.parameters = tuple((k, v) for k, v in values.items() if v is not None)
        where = {**{s: "states" for s in self.states}, **{s: "inputs" for s in self.inputs}}
        for name in (*self.states, *self.inputs, *values):
            if name in ("pi", "e"):
                self.errors.add(d.error(f"the name '{name}' is the constant {name}; choose "
                                        "another name", (where.get(name, "parameters"),)))
            elif name in FUNCTIONS:      # 'sin(x1)' would call the function, not use it
                self.errors.add(d.error(f"the name '{name}' is a function of the expression "
                                        "language; choose another name",
                                        (where.get(name, "parameters"),)))
        self.errors.attempt(self._distinct, [("states", self.states), ("inputs", self.inputs),
                                             ("parameters", tuple(values))])
        self.x = ca.SX.sym("x", len(self.states))
        self.u = ca.SX.sym("u", len(self.inputs))
        self.symbols = {s: self.x[i] for i, s in enumerate(self.states)}
        self.symbols.update({s: self.u[i] for i, s in enumerate(self.inputs)})
        # a parameter whose value is bad stays a name (a symbol), so its uses are no errors
        self.constants = {p: ca.SX(v) if v is not None else ca.SX.sym(p)
                          for p, v in values.items()}
        self.symbols.update(self.constants)

    def _number(self, value: Any, path: KeyPath) -> float:
        """``value`` as a constant (:func:`to_number` with the parameters).  When it is not a
        constant only because it uses parameters whose own values were already reported as
        errors, its error is marked ``follow_on`` (not reported again; the load fails)."""
        where = self.doc.where(path)
        try:
            return to_number(value, self.constants, **where)
        except ModelFileError as err:
            try:
                free = {str(v) for v in ca.symvar(to_sx(value, self.constants, **where))}
            except ModelFileError:
                raise err from None
            bad = {p for p, v in self.constants.items() if not v.is_constant()}
            if free and free <= bad:
                err.follow_on = True
            raise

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
        raw = self._name_keys(self.data.get("dynamics", {s: 0 for s in self.states}),
                              ("dynamics",), self.states)
        missing = [s for s in self.states if s not in raw]
        if missing:
            self.errors.add(d.error(f"missing dynamics for state(s) {', '.join(missing)}: give "
                                    "dx/dt for every declared state", ("dynamics",)))
        texts = tuple(str(raw.get(s, 0)) for s in self.states)
        sx = [self.errors.attempt(to_sx, raw[s], self.symbols, **d.where(("dynamics", s)),
                                  default=ca.SX(0)) if s in raw else ca.SX(0)
              for s in self.states]
        return texts, ca.vertcat(*sx)

    def outputs(self) -> tuple[tuple[str, ...], ca.SX]:
        """``y = g(x)``: a list of expressions (named by the expression when it is a name,
        else ``y1, y2, ...``) or a mapping name: expression; names NFKC-normalised."""
        d, raw = self.doc, self.data.get("outputs", list(self.states))
        state_syms = {k: v for k, v in self.symbols.items() if k not in self.inputs}
        if isinstance(raw, dict):
            items = [(k, e, ("outputs", k)) for k, e in self._name_keys(raw, ("outputs",)).items()]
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
            if name in self.constants and name not in self.states:   # (a state: reported)
                raise d.error(f"the output '{name}' has the name of a parameter; rename the "
                              "output with the mapping form {name: expression}", items[i][2])
        sx = [self.errors.attempt(to_sx, e, state_syms, **d.where(path), default=ca.SX(0))
              for _, e, path in items]
        return tuple(names), ca.vertcat(*sx)

    def attempt_outputs(self) -> tuple[tuple[str, ...] | None, ca.SX | None]:
        """:meth:`outputs`, or ``(None, None)`` after recording why they cannot be read."""
        return self.errors.attempt(self.outputs, default=(None, None))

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
        raw = self._mapping(raw, ("controller",), ("network", "expression"))
        if ("network" in raw) == ("expression" in raw):
            raise d.error("give exactly one of 'network' or 'expression'", ("controller",))
        if "network" in raw:
            net = self.network(raw["network"], output_names)
            if net.outputs != self.inputs:
                raise d.error(f"the network outputs {list(net.outputs)} but the model inputs are "
                              f"{list(self.inputs)}", ("controller", "network"))
            return ControllerSpec(network=net), net.sx(y_sx)
        exprs = self._name_keys(raw["expression"], ("controller", "expression"), self.inputs,
                                self.inputs)
        ysyms = ca.SX.sym("y", y_sx.numel())
        # a parameter with a bad value (already reported) reads as 0 here: h needs no free name
        consts = {p: v if v.is_constant() else ca.SX(0) for p, v in self.constants.items()}
        names = {**{n: ysyms[i] for i, n in enumerate(output_names)}, **consts}
        sx = [self.errors.attempt(to_sx, exprs[u], names,
                                  **d.where(("controller", "expression", u)), default=ca.SX(0))
              if u in exprs else ca.SX(0) for u in self.inputs]
        h = ca.Function("h", [ysyms], [ca.vertcat(*sx)])
        return (ControllerSpec(expressions=tuple((u, str(exprs.get(u))) for u in self.inputs)),
                h(y_sx))

    def network(self, raw: Any, output_names: tuple[str, ...]):
        """``controller.network``: a network file's path (relative to this model file), or
        the network mapping itself (``layers``, ...; numpy arrays allowed in Python)."""
        path = ("controller", "network")
        if isinstance(raw, dict):
            return network_from_doc(self.doc.sub(raw, path, "network mapping"), output_names,
                                    f"{self.doc.file} (controller.network)", self.inputs)
        if not isinstance(raw, str) or not raw:
            raise self.doc.error("expected the network file's path (relative to this model "
                                 "file) or a network mapping {layers: [...], ...}", path)
        file = Path(self.doc.file).parent / raw
        try:
            net = load_network(file, output_names, self.inputs)
            self.network_bytes = file.read_bytes()  # pinned by the model's sha256
            return net
        except OSError as err:
            raise ModelFileError(f"cannot read the network file {str(file)!r} to hash it: "
                                 f"{err}", **self.doc.where(path)) from err
        except ModelFileError as err:
            raise ModelFileError(f"{err} (referenced from controller.network)",
                                 **self.doc.where(path)) from err

    def bounds(self, raw: Any, path: KeyPath, need_all: bool) -> Box:
        raw = self._name_keys(raw, path, self.states, self.states if need_all else ())
        lo, hi = np.full(len(self.states), -np.inf), np.full(len(self.states), np.inf)
        for i, s in enumerate(self.states):
            if s in raw:
                self.errors.attempt(self._pair, raw[s], (*path, s), lo, hi, i)
        return Box(lo, hi)

    def _pair(self, pair: Any, path: KeyPath, lo: np.ndarray, hi: np.ndarray, i: int) -> None:
        """``[lower, upper]`` of state ``i`` into ``lo[i]``, ``hi[i]``."""
        d = self.doc
        if not isinstance(pair, list) or len(pair) != 2:
            raise d.error("expected [lower, upper]", path)
        a, b = (self._number(v, (*path, j)) for j, v in enumerate(pair))
        if not a < b:
            raise d.error(f"empty or inverted bounds [{pair[0]}, {pair[1]}]: the lower bound "
                          "must be smaller than the upper bound", path)
        lo[i], hi[i] = a, b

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
        members = [self.errors.attempt(self.set_spec, m, (*sub, i)) for i, m in enumerate(body)]
        return Union(tuple(m for m in members if m is not None))

    def ball(self, body: Any, path: KeyPath) -> Ball:
        d = self.doc
        d.mapping(body, path, ("center", "radius"), ("center", "radius"))
        center = body["center"]
        if not isinstance(center, list) or len(center) != len(self.states):
            raise d.error(f"center must list {len(self.states)} numbers, one per state",
                          (*path, "center"))
        c = np.array([self._number(v, (*path, "center", i))
                      for i, v in enumerate(center)])
        r = self._number(body["radius"], (*path, "radius"))
        if not r > 0:
            raise d.error("radius must be positive", (*path, "radius"))
        if not (r <= MAX_BALL and np.all(np.abs(c) <= MAX_BALL)):
            raise d.error(f"a ball's radius and centre must be at most {MAX_BALL:g} in size "
                          "(the square of the distance must fit in a float); for an unbounded "
                          "set use 'outside_box' or a box", (*path, "radius" if r > MAX_BALL
                                                              else "center"))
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
        if "sets" not in self.data:
            return None, None, None
        names = ("initial", "unsafe", "domain")
        raw = self._mapping(self.data["sets"], ("sets",), names, names)
        one = self.errors.attempt
        return (one(self.set_spec, raw["initial"], ("sets", "initial")) if "initial" in raw
                else None,
                one(self.set_spec, raw["unsafe"], ("sets", "unsafe")) if "unsafe" in raw
                else None,
                one(self._domain, raw["domain"]) if "domain" in raw else None)

    def _domain(self, dom: Any) -> Box:
        d = self.doc
        d.mapping(dom, ("sets", "domain"), SET_KINDS)
        if not isinstance(dom, dict) or list(dom) != ["box"]:
            raise d.error("the domain must be a bounded box: {box: {x1: [lo, hi], ...}} "
                          "giving bounds for every state", ("sets", "domain"))
        return self.bounds(dom["box"], ("sets", "domain", "box"), need_all=True)

    def synthesis(self) -> SynthesisOptions:
        """The ``synthesis:`` block, checked by :func:`symbarrier.options.validate_options`
        (its several independent errors are recorded one by one; then ``None``)."""
        try:
            return validate_options(self.data.get("synthesis"),
                                    source=InFile(self.doc, ("synthesis",)),
                                    n_states=len(self.states))
        except ModelFileErrors as errs:
            for err in errs.errors:
                self.errors.add(err)
            return None


NETWORK_HASH_TAG = b"symbarrier-model+network-v1\n"


def model_sha256(own: str, network_bytes: bytes | None) -> str:
    """The hash a certificate pins a model by (``model_sha256``).

    Without a network file it is ``own`` (the SHA-256 of the model file's bytes, or of a
    mapping's canonical JSON), unchanged, so certificates of such models still pair.  With a
    network file referenced by path it is SHA-256 of the tagged concatenation
    ``NETWORK_HASH_TAG + own (64 hex ASCII) + b"\\n" + SHA-256 hex of the network file's
    bytes``, so an edit to either file changes it.
    """
    if network_bytes is None:
        return own
    net = hashlib.sha256(network_bytes).hexdigest()
    return hashlib.sha256(NETWORK_HASH_TAG + own.encode() + b"\n" + net.encode()).hexdigest()


def load_model(model: str | Path | Mapping[str, Any], *, source: str | None = None) -> ModelSpec:
    """Read and validate a model file, or a mapping in the model-file schema; raises
    :class:`ModelFileError` on bad input.

    A mapping (``{"symbarrier": 1, "states": [...], ...}``, numpy arrays allowed for numbers
    and network weights, see :mod:`.inmemory`) gets the checks and messages of a file, named
    ``source`` (default ``<dict>``) with the same key paths and no line numbers.  Paths in it
    (a network or template file) are relative to the folder of ``source`` (default: the
    current folder).  ``sha256`` is :func:`model_sha256`: the SHA-256 of a file's bytes, or
    of a mapping's canonical JSON (:func:`.inmemory.canonical_sha256`), extended to cover the
    bytes of a network file that ``controller.network`` names by path.

    Independent errors are all reported (up to :data:`MAX_ERRORS`): several of them raise one
    :class:`~symbarrier.errors.ModelFileErrors` (a ``ModelFileError``) listing them.
    """
    if source is not None and not isinstance(source, str | Path):
        raise UsageError(f"keyword argument 'source': expected a file name (str or Path), got "
                         f"{type(source).__name__}", key="source")
    if isinstance(model, Mapping):
        path = "<dict>" if source is None else str(source)
        plain = plain_document(model, path)
        ld = _Loader(path, YamlDoc.from_data(plain, path, "model"))
    elif source is not None:
        raise UsageError("keyword argument 'source': names a model given as a mapping; a "
                         "model file is named by its path", key="source")
    elif not isinstance(model, str | Path):
        raise UsageError(f"load_model: expected a model file's path or a mapping in the "
                         f"model-file schema, got {type(model).__name__}", key="model")
    else:
        path, ld = str(model), _Loader(model)
    with ld.errors.collected():
        ld.top()
        ld.names()
        texts, f_sx = ld.errors.attempt(ld.dynamics, default=((), ca.SX.zeros(len(ld.states))))
        out_names, y_sx = ld.attempt_outputs()
        controller, h_sx = (ControllerSpec(), None) if out_names is None else \
            ld.errors.attempt(ld.controller, out_names, y_sx, default=(ControllerSpec(), None))
        initial, unsafe, domain = ld.sets()
        synthesis = ld.errors.attempt(ld.synthesis)
    raw_name = ld.data.get("name", Path(path).stem)
    own = (hashlib.sha256(ld.doc.text.encode()).hexdigest() if ld.doc.text is not None
           else canonical_sha256(ld.doc.data))
    sha256 = model_sha256(own, ld.network_bytes)
    return ModelSpec(
        path=path, sha256=sha256,
        name=str(raw_name), description=str(ld.data.get("description", "")),
        states=ld.states, inputs=ld.inputs, parameters=ld.parameters, dynamics=texts,
        outputs=out_names, controller=controller, initial=initial, unsafe=unsafe,
        domain=domain, synthesis=synthesis, x=ld.x, u=ld.u, dynamics_sx=f_sx,
        outputs_sx=y_sx, controller_sx=h_sx)
