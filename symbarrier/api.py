"""The Python API: ``load_model``, ``verify``, ``recheck``.

>>> import symbarrier
>>> cert = symbarrier.verify("models/dubins/dubins_tanh_expr.yaml", seed=0)
>>> cert.status, cert.level, cert.generator.expression        # doctest: +SKIP
"""

from __future__ import annotations

import logging
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .certificate import Certificate, Generator
from .errors import ModelFileError, did_you_mean
from .model.loader import load_model
from .model.spec import ModelSpec, SynthesisOptions
from .synth.cegis import LoopOutcome, Synthesizer

log = logging.getLogger(__name__)
__all__ = ["load_model", "verify", "recheck", "synthesis_options"]


def synthesis_options(spec: ModelSpec, overrides: dict[str, Any]) -> SynthesisOptions:
    """The model's ``synthesis:`` options with keyword overrides applied (checked by name)."""
    allowed = [f.name for f in fields(SynthesisOptions)]
    for key in overrides:
        if key not in allowed:
            raise ModelFileError(f"unknown synthesis option '{key}'{did_you_mean(key, allowed)};"
                                 f" allowed: {', '.join(allowed)}", key=key)
    opts = spec.synthesis.with_overrides(**overrides)
    checks = (("lie_region", ("domain", "level_set")), ("positivity", ("samples", "dsos")))
    for key, allowed_values in checks:
        value = getattr(opts, key)
        if value not in allowed_values:
            hint = did_you_mean(str(value), allowed_values)
            raise ModelFileError(f"unknown {key} '{value}'{hint}; allowed: "
                                 f"{', '.join(allowed_values)}", key=key)
    if opts.positivity == "dsos" and opts.lie_region != "level_set":
        raise ModelFileError("positivity: dsos is implemented by the level-set loop only",
                             key="positivity")
    return opts


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    import casadi
    import highspy  # noqa: F401
    return {"symbarrier": __version__, "casadi": casadi.__version__,
            "highspy": version("highspy"), "numpy": np.__version__}


def _certificate(spec: ModelSpec, out: LoopOutcome, opts: SynthesisOptions, seed: int,
                 verifier: str, t0: float) -> Certificate:
    rec = out.record
    conditions: dict[str, dict] = {}
    if out.lie is not None:
        conditions["lie"] = out.lie.summary()
    if out.level is not None:
        for r in out.level.results:
            conditions[r.query] = r.summary()
    generator = None
    if out.coefficients is not None:
        t = out.template
        generator = Generator(t.expression(out.coefficients),
                              tuple(float(v) for v in out.coefficients),
                              t.exponents, None if t.exponents else t.labels)
    total = time.perf_counter() - t0
    timings = {"lp_s": rec.lp_s, "query_s": rec.query_s, "generator_s": rec.generator_s,
               "other_s": max(total - rec.generator_s, 0.0), "total_s": total}
    level = out.level.level if out.level is not None and out.level.ok else None
    return Certificate(
        model=spec.path, model_sha256=spec.sha256, status=out.status, reason=out.reason,
        states=spec.states, generator=generator, level=level, gamma=opts.gamma,
        lie_region=opts.lie_region, verifier=verifier, seed=seed, iterations=rec.iterations,
        conditions=conditions, timings={k: round(v, 6) for k, v in timings.items()},
        versions=_versions(), template=out.template.name, message=out.message or None)


def _save_cover(out: LoopOutcome, path: str | Path) -> None:
    """The final box cover of every proved condition, as one ``.npz`` file."""
    arrays = {}
    for r in (out.lie, *(out.level.results if out.level is not None else ())):
        if r is not None and r.cover is not None:
            for key, value in r.cover.items():
                arrays[f"{r.query}_{key}"] = value
    np.savez(path, **arrays)


def verify(model: ModelSpec | str | Path, *, seed: int = 0, verifier: str | None = None,
           certificate: str | Path | None = None, smt2_dir: str | Path | None = None,
           cover: str | Path | None = None, method: str = "cvodes",
           **overrides: Any) -> Certificate:
    """Synthesize and prove a barrier certificate (the paper's Fig. 1).

    Parameters
    ----------
    model : ModelSpec or path
    seed : int
        Seed of the random initial states of the seed traces.
    verifier : str, optional
        Verifier name (default: the model's ``synthesis.verifier``).
    certificate : path, optional
        Where to write the certificate JSON.
    smt2_dir : path, optional
        Also export the dReal ``.smt2`` queries of a safe certificate there.
    cover : path, optional
        Save the proofs' final box covers (``.npz``: ``<condition>_lo``, ``_hi`` and
        ``_bound``, an upper bound of the condition's goal on each box) of a safe certificate.
    **overrides
        Any ``synthesis:`` option, e.g. ``max_iterations=5``.

    Returns
    -------
    Certificate
        ``status == "safe"`` only when every condition was proved.
    """
    t0 = time.perf_counter()
    spec = model if isinstance(model, ModelSpec) else load_model(model)
    opts = synthesis_options(spec, overrides)
    if verifier is not None:
        opts = opts.with_overrides(verifier=verifier)
    from .verify.registry import get_verifier
    extra = {}
    if cover is not None:
        from .verify.registry import verifier_class
        if "cover" not in verifier_class(opts.verifier).capabilities:
            raise ModelFileError(f"the '{opts.verifier}' verifier cannot save box covers; "
                                 "use --verifier interval", key="cover")
        extra["save_cover"] = True
    engine = get_verifier(opts.verifier, seed=seed, **extra)
    out = Synthesizer(spec, engine, seed, opts, method).run()
    cert = _certificate(spec, out, opts, seed, engine.name, t0)
    if cover is not None and cert.safe:
        _save_cover(out, cover)
    if certificate is not None:
        cert.save(certificate)
    if smt2_dir is not None and cert.safe:
        from .export.smt2 import export_certificate
        export_certificate(spec, cert, smt2_dir, certificate_path=certificate)
    return cert


def recheck(model: ModelSpec | str | Path, cert: Certificate | str | Path, *,
            max_boxes: int = 200_000, seconds: float | None = None):
    """Re-prove every condition of ``cert`` with rigorous arb interval arithmetic.

    ``cert`` is checked as a document first (:meth:`Certificate.load`) and against the model
    (states, sha256, ``generator.expression``; a certificate of another model raises
    :class:`~symbarrier.errors.CertificateError`).  ``seconds`` bounds the whole re-check
    (default: 100 times the seconds of the certificate's own proofs, at least 60 s); when it
    runs out the report is not ok and says "undecided".
    """
    from .verify.recheck import recheck_certificate
    spec = model if isinstance(model, ModelSpec) else load_model(model)
    cert = cert if isinstance(cert, Certificate) else Certificate.load(cert)
    if seconds is not None and not (isinstance(seconds, int | float) and seconds > 0):
        raise ModelFileError(f"seconds must be a positive number, got {seconds!r}",
                             key="seconds")
    return recheck_certificate(spec, cert, max_boxes=max_boxes, seconds=seconds)
