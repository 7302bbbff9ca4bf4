"""Certificate JSON (``symbarrier-certificate: 1``): write, read, and the result object.

Floats are written with ``repr`` semantics (``json`` does this for Python floats), so every
number reads back to the same double.  ``generator.expression`` is in the model grammar.

A certificate is a document a third party may have edited, so :meth:`Certificate.load`
checks every field's type and allowed values (a :class:`CertificateError` naming the
certificate file, the key and the fix; exit 2).  The fields that change *what is proved*,
and where each is checked:

=======================  =====================================================================
``states``               list of distinct names; ``recheck``/``export-smt2``: equal to the
                         model's states, names and order (W's variables refer to them)
``generator.coefficients``  finite numbers (bool, strings, null rejected), one per basis element
``generator.monomials``  lists of ``len(states)`` non-negative integers (polynomial templates)
``generator.basis``      grammar expressions (``template: custom``); exactly one of the two
``generator.expression`` a string; ``recheck``/``export-smt2`` parse it with the model grammar
                         and compare it with ``coefficients · basis`` at sample points
``template``             a non-empty name; ``custom`` exactly when ``generator.basis`` is given
``level``                a finite number (``null`` only when not safe)
``gamma``                a finite number > 0 (the Lie margin ``grad W · f < -gamma``)
``lie_region``           ``domain`` or ``level_set`` (which Lie condition is re-proved)
``status``               ``safe``, ``unknown`` or ``unsafe``; a safe certificate must have a
                         generator and a level, and no reason; an unsafe one a ``witness``,
                         no generator and no level, and the reason
                         ``trajectory_reaches_unsafe`` or ``initial_set_meets_unsafe``
``witness``              only with ``unsafe``: ``initial``, ``point`` (``len(states)`` finite
                         numbers), ``time`` (finite, >= 0), ``times`` (finite, strictly
                         increasing from 0 to ``time``), ``states`` (one row of
                         ``len(states)`` finite numbers per time, the first equal to
                         ``initial``, the last to ``point``), ``integrator`` (a string);
                         ``recheck`` integrates it again (:mod:`symbarrier.witness`)
``model_sha256``, ``model``  64 hex digits / a path; ``recheck``: a different model (other
                         states or file name) is exit 2, and so is the same model edited.
                         The hash is of the model file's bytes, or, for a model given as a
                         Python mapping (``model`` is ``<dict>`` or its ``source=``), of the
                         mapping's canonical JSON (:mod:`symbarrier.model.inmemory`); when
                         the controller names a network file by path, it is the SHA-256 of
                         ``b"symbarrier-model+network-v1\\n" + H_model + b"\\n" +
                         H_network`` (hex digests), so an edited network file is exit 2 too
                         (:func:`symbarrier.model.loader.model_sha256`)
=======================  =====================================================================

The other fields are reports and are type-checked only: ``reason`` (``null`` or one of
:data:`symbarrier.verdicts.REASONS`; a safe certificate has none), ``message``,
``verifier`` (a registered verifier name), ``seed`` (an integer), ``iterations`` (an
integer >= 0), ``conditions`` (objects; their ``boxes`` and ``seconds``, from which
``recheck`` derives its default budgets, must be finite numbers >= 0), ``timings`` (finite
numbers), ``versions`` (strings).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .errors import CertificateError
from .verdicts import REASONS, STATUSES, UNSAFE_REASONS
from .verifiers.names import verifier_names

FORMAT_KEY = "symbarrier-certificate"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Generator:
    """``W(x)``: the grammar expression, the monomial exponents (or basis labels) and ``c``."""

    expression: str
    coefficients: tuple[float, ...]
    monomials: tuple[tuple[int, ...], ...] | None = None
    basis: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Witness:
    """A trajectory from ``X0`` into ``U``: ``x(0) = initial`` in ``X0``, ``x(time) = point``
    in ``U``, and the trajectory ``states[k] = x(times[k])`` up to and including the entry
    (re-checked by :mod:`symbarrier.witness`; ``integrator`` names how it was integrated)."""

    initial: tuple[float, ...]
    time: float
    point: tuple[float, ...]
    times: tuple[float, ...]
    states: tuple[tuple[float, ...], ...]
    integrator: str = ""


@dataclass(frozen=True)
class Certificate:
    """The outcome of ``symbarrier verify``: a certificate when ``status == "safe"``."""

    model: str
    model_sha256: str
    status: str                       # "safe", "unknown" or "unsafe" (then: a witness)
    reason: str | None
    states: tuple[str, ...]
    generator: Generator | None
    level: float | None
    gamma: float
    lie_region: str
    verifier: str
    seed: int
    iterations: int
    conditions: dict[str, dict] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    template: str = "quadratic"
    message: str | None = None        # why not certified, in words (format 1 extension)
    witness: Witness | None = None    # a trajectory from X0 into U (status "unsafe" only)
    #: the file it was read from (not written; used to name it in error messages)
    source: str | None = field(default=None, compare=False, repr=False)

    @property
    def safe(self) -> bool:
        return self.status == "safe"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        gen = d.pop("generator")
        if gen is not None:
            gen = {k: v for k, v in gen.items() if v is not None}
        if d["witness"] is None:
            d.pop("witness")
        return {FORMAT_KEY: FORMAT_VERSION, **{k: d[k] for k in
                ("model", "model_sha256", "status", "reason", "states")},
                "generator": gen, **{k: d[k] for k in d if k not in
                ("model", "model_sha256", "status", "reason", "states")}}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> Certificate:
        """Read and validate a certificate file (see the module docstring)."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError as err:
            raise CertificateError("certificate file not found", file=str(path)) from err
        except UnicodeDecodeError as err:
            raise CertificateError(f"not a UTF-8 text file: {err}", file=str(path)) from err
        except json.JSONDecodeError as err:
            raise CertificateError(f"malformed certificate JSON: {err}", file=str(path),
                                   line=err.lineno) from err
        except OSError as err:
            raise CertificateError(f"cannot read the certificate: {err.strerror or err}",
                                   file=str(path)) from err
        except RecursionError as err:
            raise CertificateError("certificate JSON nested too deeply",
                                   file=str(path)) from err
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "<certificate>") -> Certificate:
        """Validate a parsed certificate document and build the Certificate."""
        return _Reader(source).certificate(cls, data)


HEX64 = re.compile(r"^[0-9a-fA-F]{64}$")

LIE_REGIONS = ("domain", "level_set")
REQUIRED = ("model", "model_sha256", "status", "states", "generator", "level", "gamma",
            "lie_region")


class _Reader:
    """Type and value checks of one certificate document; every error names the file."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> CertificateError:
        return CertificateError(message, file=self.source, key=key)

    def number(self, key: str, v: Any, positive: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(key, f"expected a number, got {type(v).__name__} {v!r}; write it "
                            "as a JSON number (no quotes, not true/false/null)")
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.fail(key, f"expected a finite number, got {v!r}")
        if positive and not x > 0:
            raise self.fail(key, f"must be > 0, got {x!r}: a gamma <= 0 would weaken the Lie "
                            "condition grad W · f < -gamma; use the value verify wrote (1e-06)")
        return x

    def budget(self, key: str, v: Any) -> float | int:
        """A recorded proof cost (boxes, seconds): a finite number >= 0."""
        x = self.number(key, v)
        if x < 0:
            raise self.fail(key, f"must be >= 0, got {v!r}: it records what verify's proof "
                            "used; use the value verify wrote")
        return v if isinstance(v, int) else x

    def integer(self, key: str, v: Any, minimum: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(key, f"expected an integer, got {type(v).__name__} {v!r}")
        if minimum is not None and v < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {v}")
        return v

    def string(self, key: str, v: Any, optional: bool = False, pattern=None) -> str | None:
        if v is None and optional:
            return None
        if not isinstance(v, str) or not v:
            raise self.fail(key, f"expected a non-empty string, got {v!r}")
        if pattern is not None and not pattern.match(v):
            raise self.fail(key, f"malformed value {v!r}")
        return v

    def choice(self, key: str, v: Any, allowed) -> str:
        from .errors import did_you_mean
        if not isinstance(v, str) or v not in allowed:
            hint = did_you_mean(v, allowed) if isinstance(v, str) else ""
            raise self.fail(key, f"unknown value {v!r}{hint}; allowed: {', '.join(allowed)}")
        return v

    def mapping(self, key: str, v: Any) -> dict:
        if not isinstance(v, dict):
            raise self.fail(key, f"expected a JSON object, got {type(v).__name__}")
        return v

    def listing(self, key: str, v: Any) -> list:
        if not isinstance(v, list):
            raise self.fail(key, f"expected a JSON list, got {type(v).__name__} {v!r}")
        return v

    def states(self, v: Any) -> tuple[str, ...]:
        names = tuple(self.string(f"states.{i}", s) for i, s in enumerate(self.listing(
            "states", v)))
        if not names or len(set(names)) != len(names):
            raise self.fail("states", f"expected distinct state names, got {list(names)}")
        return names

    def generator(self, v: Any, n: int) -> Generator | None:
        if v is None:
            return None
        g = self.mapping("generator", v)
        extra = set(g) - {"expression", "coefficients", "monomials", "basis"}
        if extra:
            raise self.fail("generator", f"unknown key(s) {sorted(extra)}; allowed: "
                            "expression, coefficients, monomials, basis")
        for k in ("expression", "coefficients"):
            if k not in g:
                raise self.fail(f"generator.{k}", "missing")
        expression = self.string("generator.expression", g["expression"])
        c = tuple(self.number(f"generator.coefficients.{i}", x) for i, x in
                  enumerate(self.listing("generator.coefficients", g["coefficients"])))
        mons, basis = g.get("monomials"), g.get("basis")
        if (mons is None) == (basis is None):
            raise self.fail("generator", "give exactly one of 'monomials' (polynomial "
                            "templates) and 'basis' (custom templates)")
        if mons is not None:
            rows = []
            for i, m in enumerate(self.listing("generator.monomials", mons)):
                m = self.listing(f"generator.monomials.{i}", m)
                if len(m) != n:
                    raise self.fail(f"generator.monomials.{i}", f"expected {n} exponents (one "
                                    f"per state), got {m!r}")
                rows.append(tuple(self.integer(f"generator.monomials.{i}.{j}", e, 0)
                                  for j, e in enumerate(m)))
            size, mons = len(rows), tuple(rows)
            if len(set(mons)) != size:
                raise self.fail("generator.monomials", "a monomial is listed twice")
        else:
            basis = tuple(self.string(f"generator.basis.{i}", b) for i, b in
                          enumerate(self.listing("generator.basis", basis)))
            size = len(basis)
        if size == 0 or len(c) != size:
            raise self.fail("generator.coefficients", f"expected one coefficient per basis "
                            f"element ({size}), got {len(c)}")
        return Generator(expression, c, mons, basis)

    def certificate(self, cls, data: Any) -> Certificate:
        if not isinstance(data, dict):
            raise self.fail(FORMAT_KEY, "a certificate is a JSON object")
        version = data.get(FORMAT_KEY)
        if isinstance(version, bool) or version != FORMAT_VERSION:
            raise self.fail(FORMAT_KEY, f"not a '{FORMAT_KEY}: {FORMAT_VERSION}' certificate "
                            f"(got {version!r})")
        known = set(cls.__dataclass_fields__) - {"source"}
        extra = set(data) - known - {FORMAT_KEY}
        if extra:
            raise self.fail(sorted(extra)[0], f"unknown certificate key(s) {sorted(extra)}")
        for k in REQUIRED:
            if k not in data:
                raise self.fail(k, "missing (incomplete certificate)")
        d = dict(data)
        d.pop(FORMAT_KEY)
        d["model"] = self.string("model", d["model"])
        d["model_sha256"] = self.string("model_sha256", d["model_sha256"], pattern=HEX64)
        d["status"] = self.choice("status", d["status"], STATUSES)
        d["reason"] = None if d.get("reason") is None else \
            self.choice("reason", d["reason"], REASONS)
        d["states"] = self.states(d["states"])
        d["generator"] = self.generator(d["generator"], len(d["states"]))
        d["level"] = None if d["level"] is None else self.number("level", d["level"])
        d["gamma"] = self.number("gamma", d["gamma"], positive=True)
        d["lie_region"] = self.choice("lie_region", d["lie_region"], LIE_REGIONS)
        self.reports(d)
        gen = d["generator"]
        if gen is not None and (d["template"] == "custom") != (gen.basis is not None):
            raise self.fail("template", f"template {d['template']!r} does not match the "
                            "generator (custom templates list 'basis', others 'monomials')")
        if d["status"] == "safe" and (gen is None or d["level"] is None or d["reason"]):
            raise self.fail("status", "a safe certificate needs a generator and a level, "
                            "and no reason")
        d["witness"] = self.witness(d.get("witness"), len(d["states"]))
        if (d["status"] == "unsafe") != (d["witness"] is not None):
            raise self.fail("witness", "an unsafe certificate needs a witness, and only an "
                            "unsafe certificate has one")
        if d["status"] == "unsafe" and (gen is not None or d["level"] is not None
                                        or d["reason"] not in UNSAFE_REASONS):
            raise self.fail("status", "an unsafe certificate has no generator and no level, "
                            f"and its reason is one of {', '.join(UNSAFE_REASONS)}")
        return cls(**d, source=self.source)

    def vector(self, key: str, v: Any, n: int) -> tuple[float, ...]:
        row = self.listing(key, v)
        if len(row) != n:
            raise self.fail(key, f"expected {n} numbers (one per state), got {len(row)}")
        return tuple(self.number(f"{key}.{i}", x) for i, x in enumerate(row))

    def witness(self, v: Any, n: int) -> Witness | None:
        """A trajectory from X0 into U: shapes, finiteness, and the times consistent."""
        if v is None:
            return None
        w = self.mapping("witness", v)
        keys = ("initial", "time", "point", "times", "states", "integrator")
        extra = set(w) - set(keys)
        if extra:
            raise self.fail("witness", f"unknown key(s) {sorted(extra)}; allowed: "
                            f"{', '.join(keys)}")
        for k in keys[:5]:
            if k not in w:
                raise self.fail(f"witness.{k}", "missing")
        initial = self.vector("witness.initial", w["initial"], n)
        point = self.vector("witness.point", w["point"], n)
        time = self.number("witness.time", w["time"])
        times = tuple(self.number(f"witness.times.{i}", t) for i, t in
                      enumerate(self.listing("witness.times", w["times"])))
        rows = self.listing("witness.states", w["states"])
        states = tuple(self.vector(f"witness.states.{i}", r, n) for i, r in enumerate(rows))
        if not times or times[0] != 0 or any(b <= a for a, b in zip(times, times[1:])):
            raise self.fail("witness.times", "expected times strictly increasing from 0")
        if time < 0 or times[-1] != time:
            raise self.fail("witness.time", f"expected the last of witness.times "
                            f"({times[-1]!r}), got {time!r}")
        if len(states) != len(times):
            raise self.fail("witness.states", f"expected one state per time ({len(times)}), "
                            f"got {len(states)}")
        if states[0] != initial or states[-1] != point:
            raise self.fail("witness.states", "the first state must equal witness.initial "
                            "and the last witness.point")
        integrator = self.string("witness.integrator", w.get("integrator", "-"))
        return Witness(initial, time, point, times, states, integrator)

    def reports(self, d: dict) -> None:
        """The fields that do not change what is proved: types only."""
        d["verifier"] = self.choice("verifier", d.get("verifier", "interval"),
                                    verifier_names())
        d["seed"] = self.integer("seed", d.get("seed", 0))
        d["iterations"] = self.integer("iterations", d.get("iterations", 0), 0)
        d["template"] = self.string("template", d.get("template", "quadratic"))
        d["message"] = self.string("message", d.get("message"), True)
        for k in ("conditions", "timings", "versions"):
            self.mapping(k, d.setdefault(k, {}))
        for k, v in d["conditions"].items():
            self.mapping(f"conditions.{k}", v)
            for budget in ("boxes", "seconds"):      # recheck's default budgets come from these
                if budget in v:
                    v[budget] = self.budget(f"conditions.{k}.{budget}", v[budget])
        for k, v in d["timings"].items():
            self.number(f"timings.{k}", v)
        for k, v in d["versions"].items():
            self.string(f"versions.{k}", v)
