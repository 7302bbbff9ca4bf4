"""Generator templates ``W(x) = sum_i c_i phi_i(x)``.

Built-in: ``quadratic`` (all degree-2 monomials), ``polynomial`` (all monomials of degree
``0..degree``; ``constant_and_linear: false`` leaves out degrees 0 and 1), ``custom`` (a
list of expressions), ``auto`` (the stages :data:`AUTO_STAGES`, tried in order by
:class:`~symbarrier.synth.cegis.Synthesizer`; :func:`build_template` gives the first).
A template file, shipped in the package (``symbarrier/template/data/``: ``quartic``,
``sextic``; found by name) or at any path (``NAME.yaml``), has the form::

    symbarrier-template: 1
    kind: polynomial      # or custom
    degree: 4
    min_degree: 2
    basis: []             # custom only: expressions in the state names

``W``, ``grad W`` and ``grad W · f`` are named CasADi Functions of the closed loop's own
graph: :meth:`Template.lie_basis` is the Function the LP rows evaluate, and
:meth:`Template.lie_sx` the expression the verifier proves, built from the same SX.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import ModelFileError
from ..interval.boxes import bisect
from ..model.expr import to_sx
from ..model.spec import ModelSpec
from ..model.yamlio import YamlDoc
from ..system.closed_loop import ClosedLoop

#: the template names built in code; any other name without a suffix is a package data file
CODE_TEMPLATES = ("quadratic", "polynomial", "custom", "auto")

#: ``template: auto`` tries these in order (option overrides of each stage): the quadratic
#: monomials, all monomials up to degree 2, then the quartic template file
AUTO_STAGES: tuple[dict, ...] = (
    {"template": "quadratic"},
    {"template": "polynomial", "degree": 2, "constant_and_linear": True},
    {"template": "quartic"},
)


def monomials(n: int, degree: int, min_degree: int = 0) -> list[tuple[int, ...]]:
    """Exponent tuples of all monomials in ``n`` variables with ``min_degree <= deg <= degree``,
    ordered by degree then lexicographically descending (``x1^2, x1 x2, x2^2``)."""
    out = []
    for d in range(min_degree, degree + 1):
        combos = [c for c in itertools.product(range(d, -1, -1), repeat=n) if sum(c) == d]
        out.extend(combos)
    return out


def monomial_text(exps: tuple[int, ...], states: tuple[str, ...]) -> str:
    parts = [s if e == 1 else f"{s}^{e}" for s, e in zip(states, exps) if e]
    return "*".join(parts) or "1"


@dataclass(frozen=True, eq=False)
class Template:
    """A basis ``phi`` over the states of one closed loop."""

    name: str
    states: tuple[str, ...]
    x: ca.SX
    phi_sx: ca.SX                 # (m,)
    lie_basis_sx: ca.SX           # (m,)  grad phi_i . f
    labels: tuple[str, ...]       # grammar text of each phi_i
    exponents: tuple[tuple[int, ...], ...] | None
    u: ca.SX | None = None        # plant input symbols (models with a controller)
    lie_basis_xu_sx: ca.SX | None = None   # grad phi_i . f_p(x, u): the same, u kept free

    @property
    def size(self) -> int:
        return int(self.phi_sx.numel())

    def basis(self) -> ca.Function:
        return ca.Function("template_basis", [self.x], [self.phi_sx], ["x"], ["phi"])

    def lie_basis(self) -> ca.Function:
        return ca.Function("template_lie_basis", [self.x], [self.lie_basis_sx], ["x"],
                           ["dphi_f"])

    def lie_xu_sx(self, c: np.ndarray) -> ca.SX | None:
        """``grad W(x) . f_p(x, u)`` with the controller output ``u`` as a free symbol."""
        if self.lie_basis_xu_sx is None:
            return None
        return ca.dot(ca.DM(c), self.lie_basis_xu_sx)

    def w_sx(self, c: np.ndarray) -> ca.SX:
        """``W(x) = c . phi(x)``."""
        return ca.dot(ca.DM(c), self.phi_sx)

    def lie_sx(self, c: np.ndarray) -> ca.SX:
        """``grad W(x) . f(x) = c . (grad phi(x) f(x))``."""
        return ca.dot(ca.DM(c), self.lie_basis_sx)

    def rows(self, X: np.ndarray, factor=None) -> tuple[np.ndarray, np.ndarray]:
        """``(phi(X), lie_basis(X))``, each ``(N, m)``, evaluated on the CasADi graph.

        With a network ``factor`` the controller output ``u(X)`` is computed by the network's
        matrix forward pass and ``grad phi . f_p(x, u)`` by the plant graph: the same function.
        """
        X = np.atleast_2d(X)
        phi = np.asarray(self.basis()(X.T)).reshape(self.size, -1).T
        if factor is not None and self.lie_basis_xu_sx is not None:
            f = ca.Function("template_lie_basis_xu", [self.x, self.u], [self.lie_basis_xu_sx])
            lie = np.asarray(f(X.T, factor.point(X).T)).reshape(self.size, -1).T
        else:
            lie = np.asarray(self.lie_basis()(X.T)).reshape(self.size, -1).T
        return phi, lie

    def expression(self, c: np.ndarray) -> str:
        """``W`` in the model grammar; floats printed with ``repr`` (exact round trip)."""
        terms = []
        for ci, label in zip(c, self.labels):
            if ci == 0:
                continue
            terms.append(f"{float(ci)!r}" if label == "1" else f"{float(ci)!r}*({label})"
                         if not _is_product(label) else f"{float(ci)!r}*{label}")
        return " + ".join(terms).replace("+ -", "- ") or "0"

    def quadratic_matrix(self, c: np.ndarray) -> np.ndarray | None:
        """``P`` with ``W = x^T P x`` when the template is exactly the quadratic monomials."""
        if self.exponents is None or any(sum(e) != 2 for e in self.exponents):
            return None
        n = len(self.states)
        P = np.zeros((n, n))
        for ci, e in zip(c, self.exponents):
            idx = [i for i, k in enumerate(e) for _ in range(k)]
            i, j = idx
            if i == j:
                P[i, i] += ci
            else:
                P[i, j] += ci / 2
                P[j, i] += ci / 2
        return P


def _monomial_sx(x: ca.SX, exps: tuple[int, ...]) -> ca.SX:
    out = ca.SX(1.0)
    for i, k in enumerate(exps):
        if k:
            out = out * (x[i] if k == 1 else x[i] ** k)
    return out


def _is_product(label: str) -> bool:
    return all(ch.isalnum() or ch in "_*^" for ch in label)


def _template_spec(spec: ModelSpec, opts) -> tuple[str, int, int, tuple[str, ...]]:
    """Resolve the template option to ``(kind, degree, min_degree, basis)``."""
    name = opts.template
    if name in ("quadratic", "auto"):   # auto: its first stage (see AUTO_STAGES)
        return "polynomial", 2, 2, ()
    if name == "polynomial":
        return "polynomial", opts.degree, 0 if opts.constant_and_linear else 2, ()
    if name == "custom":
        return "custom", 0, 0, opts.basis
    if not Path(name).suffix:
        if name not in template_files():
            raise ModelFileError(f"unknown template '{name}': use {_template_choices()}",
                                 file=spec.path, key="synthesis.template")
        with resources.as_file(_data_dir() / f"{name}.yaml") as path:
            return _read_template_file(path)
    path = Path(name)
    if not path.is_absolute():
        path = Path(spec.path).parent / path
    if not path.exists():
        raise ModelFileError(f"template file {str(path)!r} not found; use "
                             f"{_template_choices()}", file=spec.path, key="synthesis.template")
    return _read_template_file(path)


def _data_dir():
    """The package data folder of the template files (an ``importlib.resources`` Traversable)."""
    return resources.files(__package__) / "data"


def template_files() -> tuple[str, ...]:
    """The names of the template files shipped with the package (``quartic``, ``sextic``, ...)."""
    names = (p.name[: -len(".yaml")] for p in _data_dir().iterdir() if p.name.endswith(".yaml"))
    return tuple(sorted(n for n in names if n not in CODE_TEMPLATES))


def _template_choices() -> str:
    return (f"{', '.join(CODE_TEMPLATES)}, a built-in template file "
            f"({', '.join(template_files())}) or the path of a template file (NAME.yaml)")


def _read_template_file(path: Path) -> tuple[str, int, int, tuple[str, ...]]:
    """``(kind, degree, min_degree, basis)`` of a ``symbarrier-template: 1`` file."""
    doc = YamlDoc(path, "template file")
    doc.version("symbarrier-template", 1)
    data = doc.mapping(doc.data, (), ("symbarrier-template", "kind", "degree", "min_degree",
                                      "basis", "description"), ("kind",))
    if data["kind"] not in ("polynomial", "custom"):
        raise doc.error("kind must be 'polynomial' or 'custom'", ("kind",))
    degrees = []
    for key, default in (("degree", 2), ("min_degree", 2)):
        value = data.get(key, default)
        if type(value) is not int or not 0 <= value <= 100:
            raise doc.error(f"expected an integer from 0 to 100, got {value!r}", (key,))
        degrees.append(value)
    basis = data.get("basis")
    basis = [] if basis is None else basis
    if not isinstance(basis, list) or not all(isinstance(b, str) for b in basis):
        raise doc.error("expected a list of expressions (strings)", ("basis",))
    if data["kind"] == "custom" and not basis:
        raise doc.error("a custom template needs 'basis: [expr, ...]'", ("basis",))
    return data["kind"], degrees[0], degrees[1], tuple(basis)


def build_template(spec: ModelSpec, loop: ClosedLoop, options=None) -> Template:
    """Build the template of ``options`` (default: the model's ``synthesis:``) over the
    closed loop's state symbols."""
    opts = options or spec.synthesis
    kind, degree, min_degree, basis = _template_spec(spec, opts)
    if kind == "polynomial":
        name = opts.template if degree != 2 or min_degree != 2 else "quadratic"
        return polynomial_template(spec, loop, monomials(loop.n, degree, min_degree), name)
    return custom_template(spec, loop, basis)


def polynomial_template(spec: ModelSpec, loop: ClosedLoop, exps, name: str) -> Template:
    """The template whose basis is the monomials with exponent tuples ``exps``."""
    exps = tuple(tuple(int(k) for k in e) for e in exps)
    phis = [_monomial_sx(loop.x, e) for e in exps]
    labels = tuple(monomial_text(e, spec.states) for e in exps)
    return _finish(spec, loop, name, phis, labels, exps)


def custom_template(spec: ModelSpec, loop: ClosedLoop, basis, *, file: str | None = None,
                    key: str = "synthesis.basis") -> Template:
    """The template whose basis is a list of grammar expressions in the states.

    Every basis function must be C^1 on the domain box (:func:`check_c1`); ``file`` and
    ``key`` name where the basis comes from in error messages (default: the model file).
    """
    file = spec.path if file is None else file
    names = {s: loop.x[i] for i, s in enumerate(spec.states)}
    names.update({p: ca.SX(v) for p, v in spec.parameters})
    phis = [to_sx(b, names, file=file, key=f"{key}.{i}") for i, b in enumerate(basis)]
    for i, (phi, text) in enumerate(zip(phis, basis)):
        check_c1(loop.x, phi, spec.domain.lo, spec.domain.hi, text, file, f"{key}.{i}")
    return _finish(spec, loop, "custom", phis, tuple(basis), None)


def check_c1(x: ca.SX, phi: ca.SX, lo: np.ndarray, hi: np.ndarray, text: str,
             file: str | None, key: str, max_boxes: int = 4096) -> None:
    """Raise :class:`ModelFileError` unless ``phi`` is proved C^1 on the box ``[lo, hi]``.

    The barrier argument needs a continuously differentiable ``W``.  An op that is not C^1
    everywhere (``atan2``, ``floor``, ``sign``, comparisons, ``if_else``, ``fabs``, ``fmin``,
    ``fmax``, ``sqrt`` ...) is accepted only when interval enclosures of its arguments
    exclude its bad points on every box of a cover of ``[lo, hi]`` (``atan2`` whose cut
    misses the box, ``fabs`` of a nonzero argument, a decided ``fmin``; see
    :mod:`symbarrier.graph.continuity`).  The cover is refined by bisecting the undecided
    boxes while fewer than ``max_boxes`` remain; a kink that really lies in the box keeps
    its boxes undecided and is reported.
    """
    from ..graph.program import compile_function
    prog = compile_function(ca.Function("phi", [x], [phi]))
    LO, HI = np.asarray(lo, float)[None, :], np.asarray(hi, float)[None, :]
    span = np.where(HI[0] > LO[0], HI[0] - LO[0], 1.0)
    while True:
        bad = prog.kinks([LO.T], [HI.T])
        if not bad:
            return
        undecided = np.any(list(bad.values()), axis=0)
        LO, HI = LO[undecided], HI[undecided]
        if 2 * len(LO) > max_boxes:
            break
        LO, HI = bisect(LO, HI, np.argmax((HI - LO) / span, axis=1))   # the widest side
    ops = ", ".join(b.rstrip("_") for b in bad)
    where = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in zip(LO[0], HI[0]))
    raise ModelFileError(
        f"basis function '{text}' uses {ops}, which may fail to be continuously "
        f"differentiable on the domain box (for example in {where}); a barrier generator "
        "must be C^1: use a smooth expression, or one whose non-smooth points (atan2's branch "
        "cut y = 0, x <= 0; abs/sqrt at 0; min/max where the arguments are equal; "
        "floor/sign/comparison switches) lie outside the domain", file=file, key=key)


def _finish(spec, loop, name, phis, labels, exps) -> Template:
    phi = ca.vertcat(*phis)
    jphi = ca.jacobian(phi, loop.x)
    lie = ca.mtimes(jphi, loop.f_sx)
    lie_xu = ca.mtimes(jphi, spec.dynamics_sx) if spec.inputs else None
    return Template(name, spec.states, loop.x, phi, lie, labels, exps,
                    spec.u if spec.inputs else None, lie_xu)
