"""Certificate JSON (``symbarrier-certificate: 1``): write, read, and the result object.

Floats are written with ``repr`` semantics (``json`` does this for Python floats), so every
number reads back to the same double.  ``generator.expression`` is in the model grammar.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .errors import ModelFileError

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
class Certificate:
    """The outcome of ``symbarrier verify``: a certificate when ``status == "safe"``."""

    model: str
    model_sha256: str
    status: str                       # "safe" or "unknown"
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

    @property
    def safe(self) -> bool:
        return self.status == "safe"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        gen = d.pop("generator")
        if gen is not None:
            gen = {k: v for k, v in gen.items() if v is not None}
        return {FORMAT_KEY: FORMAT_VERSION, **{k: d[k] for k in
                ("model", "model_sha256", "status", "reason", "states")},
                "generator": gen, **{k: d[k] for k in d if k not in
                ("model", "model_sha256", "status", "reason", "states")}}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> Certificate:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError as err:
            raise ModelFileError("certificate file not found", file=str(path)) from err
        except json.JSONDecodeError as err:
            raise ModelFileError(f"malformed certificate JSON: {err}", file=str(path),
                                 line=err.lineno) from err
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: dict, source: str = "<certificate>") -> Certificate:
        if not isinstance(data, dict) or data.get(FORMAT_KEY) != FORMAT_VERSION:
            raise ModelFileError(f"not a '{FORMAT_KEY}: {FORMAT_VERSION}' certificate",
                                 file=source, key=FORMAT_KEY)
        known = set(cls.__dataclass_fields__)
        extra = set(data) - known - {FORMAT_KEY}
        if extra:
            raise ModelFileError(f"unknown certificate key(s) {sorted(extra)}", file=source)
        try:
            gen = data.get("generator")
            generator = None if gen is None else Generator(
                gen["expression"], tuple(float(c) for c in gen["coefficients"]),
                tuple(tuple(m) for m in gen["monomials"]) if gen.get("monomials") else None,
                tuple(gen["basis"]) if gen.get("basis") else None)
            fields = {k: data[k] for k in known if k in data and k != "generator"}
            fields["states"] = tuple(fields["states"])
            return cls(generator=generator, **fields)
        except (KeyError, TypeError, ValueError) as err:
            raise ModelFileError(f"incomplete certificate: {err}", file=source) from err
