"""Synthesis options: each option stated once, and the one validator every entry point uses.

Every field of :class:`SynthesisOptions` and :class:`VerifierBudget` carries a :class:`Rule`
in its dataclass metadata (``field.metadata["rule"]``): its kind, its range or allowed
values and a one-line doc; the default is the field's default.  :func:`validate_options`
reads these rules for the model loader (``synthesis:``), ``symbarrier.verify(**options)``,
``--set KEY=VALUE`` and batch ``options:`` alike, and names the source in its errors:

* a file (model or batch): a :class:`~symbarrier.errors.ModelFileError` with file, key
  path and line (:class:`InFile`);
* keyword arguments and ``--set``: a :class:`~symbarrier.errors.UsageError` that starts
  with ``keyword argument 'gamma'`` or ``--set gamma``.

Numbers may be given as text (``"1e-6"``, which YAML 1.1 reads as a string, ``".5"`` or a
constant expression such as ``pi/4``); booleans are not numbers and numbers not booleans.
Integer options take integral values only.  Besides the ranges of single options, the
seed simulations are bounded: ``seed_traces * (horizon / time_step + 1) * states`` numbers
at most :data:`MAX_TRACE_VALUES`, and ``seed_traces * min(lp_points_per_trace,
horizon / time_step + 1)`` LP points at most :data:`MAX_LP_POINTS`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

from .errors import ModelFileError, ModelFileErrors, SymbarrierError, UsageError, did_you_mean

__all__ = ["Rule", "VerifierBudget", "SynthesisOptions", "validate_options", "check_values",
           "InFile",
           "Keywords", "CommandLine", "rules", "MAX_TRACE_VALUES", "MAX_LP_POINTS"]

MAX_DEGREE = 12                 # degree of template: polynomial
MAX_BASIS = 1000                # expressions in a custom basis
MAX_SEED_TRACES = 100_000
MAX_HORIZON = 1e6               # seconds of simulated time
MIN_TIME_STEP = 1e-6            # seconds; with the caps below, horizon / time_step is bounded
MAX_STEPS = 1_000_000           # horizon / time_step
MAX_TRACE_VALUES = 25_000_000   # seed_traces * (steps + 1) * states floats (200 MB)
MAX_LP_POINTS = 1_000_000       # seed_traces * min(lp_points_per_trace, steps + 1)
MAX_ITERATIONS = 100_000
MAX_COUNT = 100_000             # counterexamples_per_iteration, lp_points_per_trace
MAX_BOXES = 10**10
MAX_WORKERS = 256               # processes of one verifier query (verify --workers)
_MAX_TEXT = 200                 # characters of a number given as text

LIE_REGIONS = ("level_set", "domain")
POSITIVITY = ("samples", "dsos")
CANDIDATES = ("linearisation", "none")


@dataclass(frozen=True)
class Rule:
    """What one option accepts.

    ``kind`` is one of ``int``, ``float``, ``bool``, ``name`` (a non-empty string),
    ``choice`` (one of ``choices``), ``verifier`` (a name in the verifier registry),
    ``expressions`` (a list of expression strings) or ``budget`` (a :class:`VerifierBudget`
    mapping).  Numbers lie in ``[lo, hi]`` (``lo`` excluded when ``lo_open``) and are finite.
    """

    kind: str
    doc: str
    lo: float | None = None
    lo_open: bool = False
    hi: float | None = None
    choices: tuple[str, ...] = ()

    def allowed(self) -> str:
        """The accepted values in words, e.g. ``a number > 0 (finite)``."""
        if self.kind in ("int", "float"):
            what = "an integer" if self.kind == "int" else "a number"
            if self.kind == "int" and self.lo == 1 and not self.lo_open:
                what = "a positive integer"
                parts = []
            else:
                parts = [f"{'>' if self.lo_open else '>='} {self.lo:g}"] \
                    if self.lo is not None else []
            if self.hi is not None:
                parts.append(f"<= {self.hi:g}")
            return f"{what} {' and '.join(parts)}".rstrip() + \
                (" (finite)" if self.kind == "float" else "")
        return {"bool": "true or false", "name": "a non-empty name",
                "choice": f"one of {', '.join(self.choices)}",
                "verifier": "a verifier name (see 'symbarrier backends')",
                "expressions": "a list of expressions in the state names",
                "budget": "a mapping with keys max_boxes, seconds, delta"}[self.kind]


def _opt(default: Any, kind: str, doc: str, *, gt: float | None = None,
         ge: float | None = None, le: float | None = None, choices: tuple[str, ...] = ()):
    """A dataclass field carrying its :class:`Rule`."""
    rule = Rule(kind, doc, gt if gt is not None else ge, gt is not None, le, choices)
    if isinstance(default, type):
        return field(default_factory=default, metadata={"rule": rule})
    return field(default=default, metadata={"rule": rule})


@dataclass(frozen=True)
class VerifierBudget:
    """Limits of one verifier query: boxes processed, wall-clock seconds, smallest box width.

    Not checked on construction (a verifier may be called with ``seconds=0`` on purpose);
    :func:`validate_options` checks the budget of a ``synthesis:`` block.
    """

    # the same for every state dimension, on purpose: the cart-pole's candidate Lie query
    # (n = 4) still has half of its region undecided after 3 M boxes, so a budget growing
    # with n (e.g. 2^(n/2)) makes such queries fail later, not prove (docs/benchmarks.md)
    max_boxes: int = _opt(2_000_000, "int", "boxes one query may process (the same for every "
                          "dimension)", ge=1, le=MAX_BOXES)
    seconds: float = _opt(120.0, "float", "wall-clock seconds of one query (the same for every "
                          "dimension)", gt=0)
    delta: float = _opt(1e-9, "float", "smallest box width the verifier splits", gt=0)


@dataclass(frozen=True)
class SynthesisOptions:
    """The ``synthesis:`` block; every key has the default shown here (see README).

    Constructing one checks every field and the cross-field rules (:func:`validate_options`
    gives the same checks with the source named in the message).
    """

    template: str = _opt("auto", "name", "auto (the default: quadratic, then polynomial "
                         "degree 2 with constant and linear terms, then quartic; the first "
                         "that proves, recorded in the certificate), quadratic, polynomial (with "
                         "degree), custom "
                         "(with basis), a built-in template file (quartic, sextic) or a path "
                         "to a template file")
    degree: int = _opt(2, "int", "degree of template: polynomial", ge=1, le=MAX_DEGREE)
    basis: tuple[str, ...] = _opt((), "expressions", "the basis of template: custom")
    constant_and_linear: bool = _opt(True, "bool", "polynomial: include the constant and "
                                     "linear monomials (false: degrees 2..degree only)")
    seed_traces: int = _opt(100, "int", "random initial states of the seed simulations",
                            ge=1, le=MAX_SEED_TRACES)
    horizon: float = _opt(10.0, "float", "simulation horizon (s)", gt=0, le=MAX_HORIZON)
    time_step: float = _opt(0.1, "float", "simulation output grid (s)", ge=MIN_TIME_STEP)
    gamma: float = _opt(1e-6, "float", "Lie margin: grad W . f <= -gamma", gt=0)
    lp_epsilon: float = _opt(1e-6, "float", "positivity constant and smallest acceptable LP "
                             "decrease margin", gt=0)
    max_iterations: int = _opt(20, "int", "LP / Lie-check iterations before giving up", ge=1,
                               le=MAX_ITERATIONS)
    verifier: str = _opt("interval", "verifier", "the verifier back-end")
    verifier_budget: VerifierBudget = _opt(VerifierBudget, "budget", "limits of each query")
    lie_region: str = _opt("level_set", "choice", "level_set (condition (d)) or domain "
                           "(paper query (4))", choices=LIE_REGIONS)
    candidates: str = _opt("linearisation", "choice", "linearisation (Lyapunov quadratic of the "
                           "linearised loop, tried before the LP; level_set only) or none",
                           choices=CANDIDATES)
    positivity: str = _opt("samples", "choice", "samples (LP rows at sample points) or dsos "
                           "(level_set only)", choices=POSITIVITY)
    counterexamples_per_iteration: int = _opt(8, "int", "counterexamples fed back per "
                                              "iteration", ge=1, le=MAX_COUNT)
    lp_points_per_trace: int = _opt(25, "int", "trace points (evenly spaced in time) that "
                                    "give LP rows", ge=1, le=MAX_COUNT)
    seconds: float = _opt(600.0, "float", "wall-clock budget of the whole run (s)", gt=0)
    workers: int = _opt(1, "int", "processes one interval query is split over (1: in this "
                        "process; see verify --workers)", ge=1, le=MAX_WORKERS)

    def __post_init__(self) -> None:
        src = _Constructor()
        for f in fields(self):
            value = getattr(self, f.name)
            object.__setattr__(self, f.name, _parse(value, f.metadata["rule"], src,
                                                    (f.name,), None))
        problem = _cross_check({f.name: getattr(self, f.name) for f in fields(self)}, set(), 1)
        if problem:
            raise src.error(problem[1], problem[0])

    def with_overrides(self, **changes: Any) -> SynthesisOptions:
        """A copy with some options changed, validated (errors name the keyword argument)."""
        return validate_options(changes, source="keyword", base=self)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


def rules(cls: type = SynthesisOptions) -> dict[str, Rule]:
    """``name -> Rule`` of every field of ``cls`` (SynthesisOptions or VerifierBudget)."""
    return {f.name: f.metadata["rule"] for f in fields(cls)}


# ---------------------------------------------------------------------- sources of options
KeyPath = tuple[Any, ...]


class OptionSource(Protocol):
    def error(self, message: str, path: KeyPath) -> SymbarrierError: ...


def _dotted(path: KeyPath) -> str:
    return ".".join(str(p) for p in path)


class Keywords:
    """Options given as keyword arguments of the Python API."""

    def error(self, message: str, path: KeyPath) -> SymbarrierError:
        where = f"keyword argument '{path[0]}'" if path else "keyword arguments"
        if len(path) > 1:
            where += f", key '{_dotted(path[1:])}'"
        return UsageError(f"{where}: {message}", key=_dotted(path) or None)


class CommandLine:
    """Options given as ``--set KEY=VALUE`` on the command line."""

    def error(self, message: str, path: KeyPath) -> SymbarrierError:
        where = f"--set {_dotted(path)}" if path else "--set"
        return UsageError(f"{where}: {message}", key=_dotted(path) or None)


class _Constructor:
    def error(self, message: str, path: KeyPath) -> SymbarrierError:
        where = f"SynthesisOptions({_dotted(path)}=...)" if path else "SynthesisOptions"
        return UsageError(f"{where}: {message}", key=_dotted(path) or None)


class InFile:
    """Options read from a YAML file at ``prefix`` (e.g. ``("synthesis",)``); ``doc`` has an
    ``error(message, path)`` method (:class:`~symbarrier.model.yamlio.YamlDoc`)."""

    def __init__(self, doc: Any, prefix: KeyPath, note: str = "") -> None:
        self.doc, self.prefix, self.note = doc, tuple(prefix), note

    def error(self, message: str, path: KeyPath) -> SymbarrierError:
        return self.doc.error(message + self.note, (*self.prefix, *path))


def _source(source: OptionSource | str) -> OptionSource:
    if isinstance(source, str):
        table = {"keyword": Keywords, "cli": CommandLine, "--set": CommandLine}
        if source not in table:
            raise ValueError(f"unknown option source '{source}'; use keyword or cli")
        return table[source]()
    return source


# ---------------------------------------------------------------------- parsing one value
def _number_text(text: str) -> float | None:
    """A number written as text: ``1e-6``, ``.5``, ``inf`` or a constant expression."""
    text = text.strip()
    if not text or len(text) > _MAX_TEXT:
        return None
    try:
        return float(text)
    except ValueError:
        pass
    from .errors import ModelFileError
    from .model.expr import to_number
    try:
        return to_number(text)
    except (ModelFileError, RecursionError, MemoryError):
        return None


def _number(value: Any, rule: Rule, src: OptionSource, path: KeyPath) -> float | int:
    """``value`` as a finite int/float within ``rule``'s range."""
    bad = src.error(f"expected {rule.allowed()}, got {value!r}", path)
    if isinstance(value, bool):
        raise src.error(f"expected {rule.allowed()}, got {value!r} (a boolean is not a "
                        "number)", path)
    if isinstance(value, numbers.Integral):
        number: float | int = int(value)
    elif isinstance(value, numbers.Real):
        number = float(value)
    elif isinstance(value, str):
        parsed = _number_text(value)
        if parsed is None:
            raise bad
        number = parsed
    else:
        raise src.error(f"expected {rule.allowed()}, got {type(value).__name__} {value!r}",
                        path)
    if isinstance(number, float):
        if not math.isfinite(number):
            raise bad
        if rule.kind == "int":
            if number != int(number):
                raise bad
            number = int(number)
    if rule.kind == "float":
        try:
            number = float(number)
        except OverflowError:
            raise bad from None
    too_low = rule.lo is not None and (number <= rule.lo if rule.lo_open else number < rule.lo)
    if too_low or (rule.hi is not None and number > rule.hi):
        raise bad
    return number


def _parse(value: Any, rule: Rule, src: OptionSource, path: KeyPath,
           base_budget: VerifierBudget | None) -> Any:
    """One option value, checked against its rule and normalised (ints, tuples)."""
    if rule.kind in ("int", "float"):
        return _number(value, rule, src, path)
    if rule.kind == "bool":
        if not isinstance(value, bool):
            raise src.error(f"expected true or false, got {value!r}", path)
        return value
    if rule.kind in ("name", "choice", "verifier"):
        if not isinstance(value, str) or not value.strip():
            raise src.error(f"expected {rule.allowed()}, got {value!r}", path)
        if rule.kind == "choice" and value not in rule.choices:
            raise src.error(f"unknown {path[-1]} '{value}'{did_you_mean(value, rule.choices)}; "
                            f"allowed: {', '.join(rule.choices)}", path)
        if rule.kind == "verifier":
            _check_verifier(value, src, path)
        return value
    if rule.kind == "expressions":
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or \
                not all(isinstance(v, str) and v.strip() for v in value):
            raise src.error(f"expected a list of expressions like [\"x1^2\", \"x1*x2\"], got "
                            f"{value!r}", path)
        if len(value) > MAX_BASIS:
            raise src.error(f"a basis of {len(value)} expressions; at most {MAX_BASIS}", path)
        return tuple(value)
    return _budget(value, src, path, base_budget)


def _check_verifier(name: str, src: OptionSource, path: KeyPath) -> None:
    from .verifiers.names import UnknownVerifierError, canonical_name
    try:
        canonical_name(name)
    except UnknownVerifierError as err:
        raise src.error(str(err), path) from None


def _budget(value: Any, src: OptionSource, path: KeyPath,
            base: VerifierBudget | None) -> VerifierBudget:
    """A :class:`VerifierBudget` or a mapping of some of its keys (merged onto ``base``)."""
    table = rules(VerifierBudget)
    if isinstance(value, VerifierBudget):
        value = {k: getattr(value, k) for k in table}
    if not isinstance(value, Mapping):
        raise src.error(f"expected a mapping with keys {', '.join(table)}, got {value!r}",
                        path)
    out = {k: getattr(base or VerifierBudget(), k) for k in table}
    for key, v in value.items():
        if key not in table:
            raise src.error(f"unknown key '{key}'{did_you_mean(str(key), table)}; allowed "
                            f"keys: {', '.join(table)}", (*path, key))
        out[key] = _number(v, table[key], src, (*path, key))
    return VerifierBudget(**out)


# ---------------------------------------------------------------------- whole-block rules
def trace_values(opts: Mapping[str, Any], n_states: int) -> tuple[int, int]:
    """``(numbers held by the seed traces, LP points)`` for these options."""
    steps = int(round(opts["horizon"] / opts["time_step"])) + 1
    return (opts["seed_traces"] * steps * max(int(n_states), 1),
            opts["seed_traces"] * min(opts["lp_points_per_trace"], steps))


def _cross_check(o: Mapping[str, Any], given: set[str],
                 n_states: int) -> tuple[KeyPath, str] | None:
    """The first ``(key path, message)`` that breaks a rule between options, or None."""
    if o["template"] == "custom" and not o["basis"]:
        return ("template",), "template 'custom' needs 'basis: [expr, ...]'"
    if o["basis"] and o["template"] != "custom":
        return ("basis",), (f"'basis' is used only with 'template: custom' (template is "
                            f"'{o['template']}'); add 'template: custom' or remove 'basis'")
    if o["positivity"] == "dsos" and o["lie_region"] != "level_set":
        return ("positivity",), ("positivity: dsos is implemented by the level-set loop only;"
                                 " add 'lie_region: level_set' or use 'positivity: samples'")
    if o["positivity"] == "dsos" and o["template"] == "custom":
        return ("positivity",), "positivity: dsos needs a polynomial template, not a custom basis"
    if o["time_step"] > o["horizon"]:
        key = "time_step" if "time_step" in given or "horizon" not in given else "horizon"
        return (key,), (f"time_step {o['time_step']:g} is longer than the horizon "
                        f"{o['horizon']:g}")
    steps = o["horizon"] / o["time_step"]
    if steps > MAX_STEPS:
        key = "time_step" if "time_step" in given or "horizon" not in given else "horizon"
        return (key,), (f"horizon / time_step = {steps:.3g} time points per trace; at most "
                        f"{MAX_STEPS:g}: raise time_step or lower horizon")
    values, points = trace_values(o, n_states)
    if values > MAX_TRACE_VALUES:
        key = next((k for k in ("seed_traces", "horizon", "time_step") if k in given),
                   "seed_traces")
        return (key,), (f"the seed traces would hold seed_traces x (horizon/time_step + 1) x "
                        f"states = {values:.3g} numbers, over the limit of "
                        f"{MAX_TRACE_VALUES:g} ({8 * MAX_TRACE_VALUES / 1e6:g} MB): lower "
                        "seed_traces or horizon, or raise time_step")
    if points > MAX_LP_POINTS:
        key = next((k for k in ("seed_traces", "lp_points_per_trace") if k in given),
                   "seed_traces")
        return (key,), (f"seed_traces x lp_points_per_trace = {points:.3g} LP points, over "
                        f"the limit of {MAX_LP_POINTS:g}: lower seed_traces or "
                        "lp_points_per_trace")
    return None


def validate_options(raw: Mapping[str, Any] | None, *, source: OptionSource | str = "keyword",
                     base: SynthesisOptions | None = None,
                     n_states: int | None = None) -> SynthesisOptions:
    """``base`` (default: the defaults) with the options of ``raw`` applied, all checked.

    Checks names (with "did you mean"), types, ranges and allowed values of each option,
    then the rules between options: ``template: custom`` needs ``basis`` and ``basis`` needs
    ``template: custom``; ``positivity: dsos`` needs ``lie_region: level_set`` and a
    polynomial template; ``time_step <= horizon``; the trace-memory bound for ``n_states``
    states (1 when not known).  A ``basis`` inherited from ``base`` is dropped when ``raw``
    changes the template away from ``custom``.  ``source`` is ``"keyword"``, ``"cli"`` or an
    :class:`InFile`; errors are :class:`~symbarrier.errors.UsageError` or
    :class:`~symbarrier.errors.ModelFileError` naming it.
    """
    src = _source(source)
    base = base if base is not None else SynthesisOptions()
    raw = {} if raw is None else raw
    values = {f.name: getattr(base, f.name) for f in fields(base)}
    values.update(check_values(raw, source=src, base=base))
    if "template" in raw and values["template"] != "custom" and "basis" not in raw:
        values["basis"] = ()
    problem = _cross_check(values, set(raw), n_states or 1)
    if problem:
        raise src.error(problem[1], problem[0])
    return SynthesisOptions(**values)


def check_values(raw: Mapping[str, Any], *, source: OptionSource | str = "keyword",
                 base: SynthesisOptions | None = None) -> dict[str, Any]:
    """Each option of ``raw`` on its own (name, type, range, allowed values), normalised;
    no rule between options (:func:`validate_options` adds those).  A partial
    ``verifier_budget`` mapping is completed from ``base``."""
    src = _source(source)
    if not isinstance(raw, Mapping):
        raise src.error(f"expected a mapping of synthesis options, got {type(raw).__name__}",
                        ())
    table = rules()
    budget = base.verifier_budget if base is not None else None
    out, errors = {}, []
    for key, value in raw.items():
        try:
            if key not in table:
                raise src.error(f"unknown key '{key}'{did_you_mean(str(key), table)}; "
                                f"synthesis options are {', '.join(table)}", (key,))
            out[key] = _parse(value, table[key], src, (key,), budget)
        except SymbarrierError as err:
            errors.append(err)
    if errors:
        raise _together(errors)
    return out


class UsageErrors(UsageError):
    """Several options wrong at once (``errors``, each a :class:`UsageError` with its
    ``key``); ``key`` is the first one's, the message lists them all."""

    def __init__(self, errors: list[UsageError]) -> None:
        self.errors = list(errors)
        super().__init__("\n".join([f"{len(errors)} errors:",
                                     *(f"  {i}. {e}" for i, e in enumerate(errors, 1))]),
                         key=errors[0].key)


def _together(errors: list[SymbarrierError]) -> SymbarrierError:
    """One error for the independent errors of :func:`check_values`: the error itself, a
    :class:`~symbarrier.errors.ModelFileErrors` for a file's, else :class:`UsageErrors`."""
    if len(errors) == 1:
        return errors[0]
    if all(isinstance(e, ModelFileError) for e in errors):
        return ModelFileErrors(errors, file=errors[0].file)
    return UsageErrors(errors)


def check_run_length(traces: Any, horizon: Any, time_step: Any, n_states: int,
                     names: Mapping[str, str]) -> None:
    """The simulation bounds of :func:`validate_options` for a run that is not given as
    synthesis options (``symbarrier simulate --traces --horizon --time-step``): ``traces``
    an integer >= 1, ``horizon`` and ``time_step`` finite and > 0, ``time_step <= horizon``,
    ``horizon / time_step <= MAX_STEPS`` and ``traces * (steps + 1) * states <=
    MAX_TRACE_VALUES``.  ``names`` maps ``traces``, ``horizon``, ``time_step`` to the names the
    user wrote (``--time-step``); a break is a :class:`UsageError` naming one of them."""
    def fail(which: str, text: str) -> None:
        raise UsageError(f"{names[which]}: {text}", key=names[which].lstrip("-"))
    if isinstance(traces, bool) or not isinstance(traces, int) or traces < 1:
        fail("traces", f"expected an integer >= 1, got {traces!r}")
    for which, value in (("horizon", horizon), ("time_step", time_step)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value <= 0:
            fail(which, f"expected a finite number > 0, got {value!r}")
    if time_step > horizon:
        fail("time_step", f"{time_step:g} is longer than the horizon {horizon:g}")
    steps = horizon / time_step
    if steps > MAX_STEPS:
        fail("time_step", f"{names['horizon']} / {names['time_step']} = {steps:.3g} time "
                          f"points per trace; at most {MAX_STEPS:g}: raise "
                          f"{names['time_step']} or lower {names['horizon']}")
    values = traces * (int(round(steps)) + 1) * max(int(n_states), 1)
    if values > MAX_TRACE_VALUES:
        fail("traces", f"the traces would hold traces x (horizon/time_step + 1) x states = "
                       f"{values:.3g} numbers, over the limit of {MAX_TRACE_VALUES:g} "
                       f"({8 * MAX_TRACE_VALUES / 1e6:g} MB): lower {names['traces']} or "
                       f"{names['horizon']}, or raise {names['time_step']}")
