"""The Python API: ``load_model``, ``verify``, ``recheck`` (``simulate`` and ``plot`` are in
:mod:`symbarrier.api_sim`).  A model is a :class:`ModelSpec`, a model file's path, or a
mapping in the model-file schema (:func:`~symbarrier.model.loader.load_model`).

>>> import symbarrier
>>> cert = symbarrier.verify("models/dubins/dubins_tanh_expr.yaml", seed=0)
>>> cert.status, cert.level, cert.generator.expression        # doctest: +SKIP
"""

from __future__ import annotations

import logging
import math
import numbers
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .certificate import Certificate, Generator
from .errors import UsageError
from .model.loader import load_model
from .model.spec import ModelSpec
from .options import OptionSource, SynthesisOptions, validate_options
from .synth.cegis import Synthesizer
from .synth.context import LoopOutcome
from .verifiers.base import Verifier
from .verifiers.progress import ProgressHook

log = logging.getLogger(__name__)
__all__ = ["load_model", "verify", "recheck", "synthesis_options", "model_spec", "check_seed"]
Model = ModelSpec | str | Path | Mapping[str, Any]


def model_spec(model: Model) -> ModelSpec:
    """``model`` itself when it is a :class:`ModelSpec`, else :func:`load_model` of it."""
    return model if isinstance(model, ModelSpec) else load_model(model)


def check_seed(seed: Any) -> int:
    """The ``seed`` keyword: an integer >= 0 (a :class:`UsageError` naming it otherwise)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise UsageError(f"keyword argument 'seed': expected an integer >= 0, got {seed!r}",
                         key="seed")
    return int(seed)


def synthesis_options(spec: ModelSpec, overrides: Mapping[str, Any],
                      source: OptionSource | str = "keyword") -> SynthesisOptions:
    """The model's ``synthesis:`` options with ``overrides`` applied, every value checked
    (:func:`symbarrier.options.validate_options`; errors name the keyword argument, or the
    ``--set`` option with ``source="cli"``)."""
    return validate_options(overrides, source=source, base=spec.synthesis,
                            n_states=spec.n_states)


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
        model=spec.path, model_sha256=spec.sha256, status=out.status,
        reason=None if out.reason is None else out.reason.value,
        states=spec.states, generator=generator, level=level, gamma=opts.gamma,
        lie_region=opts.lie_region, verifier=verifier, seed=seed, iterations=rec.iterations,
        conditions=conditions, timings={k: round(v, 6) for k, v in timings.items()},
        versions=_versions(), template=out.template.name, message=out.message or None,
        witness=out.witness)


def _save_cover(out: LoopOutcome, path: str | Path) -> None:
    """The final box cover of every proved condition, as one ``.npz`` file."""
    arrays = {}
    for r in (out.lie, *(out.level.results if out.level is not None else ())):
        if r is not None and r.cover is not None:
            for key, value in r.cover.items():
                arrays[f"{r.query}_{key}"] = value
    np.savez(path, **arrays)


def _check_outputs(certificate, smt2_dir, cover, inputs: tuple = ()) -> None:
    """The output paths, checked before any work (:mod:`symbarrier.outpaths`)."""
    from .outpaths import check_distinct, check_output_dir, check_output_file
    check_distinct([(f"keyword argument '{k}'", k, v) for k, v in
                    (("certificate", certificate), ("cover", cover), ("smt2_dir", smt2_dir))],
                   inputs=inputs)
    if certificate is not None:
        check_output_file(certificate, "keyword argument 'certificate'", key="certificate")
    if cover is not None:
        check_output_file(cover, "keyword argument 'cover'", ".npz", key="cover")
    if smt2_dir is not None:
        check_output_dir(smt2_dir, "keyword argument 'smt2_dir'", key="smt2_dir")


def _plugin_class(plugin: type[Verifier] | Verifier | None) -> type[Verifier] | None:
    return plugin if plugin is None or isinstance(plugin, type) else type(plugin)


def _parallel_options(verifier: str | type[Verifier] | Verifier, workers: int,
                      scheduler: str | None, progress: ProgressHook | None) -> dict:
    """Constructor options of the interval verifier: ``workers``, ``scheduler``,
    ``progress``; other verifiers take none of them (a request for workers is an error)."""
    from .verifiers.registry import verifier_class
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise UsageError(f"keyword argument 'scheduler': expected 'local' or a scheduler "
                         f"address such as tcp://HOST:8786, got {scheduler!r}", key="scheduler")
    instance = isinstance(verifier, Verifier)
    name = type(verifier).name if instance else verifier_class(verifier).name
    if name != "interval" or instance:
        if workers > 1 or scheduler is not None:
            why = ("a Verifier instance is used as given (construct it with workers=N)"
                   if instance else f"the '{name}' verifier runs each query in one process; "
                   "use the interval verifier (or workers: 1)")
            raise UsageError(f"workers / scheduler: {why}", key="workers")
        return {}
    out: dict = {"progress": progress} if progress is not None else {}
    if workers > 1 or scheduler is not None:
        out.update(workers=workers, scheduler=scheduler)
    return out


def verify(model: Model, *, seed: int = 0,
           verifier: str | type[Verifier] | Verifier | None = None,
           certificate: str | Path | None = None, smt2_dir: str | Path | None = None,
           cover: str | Path | None = None, method: str = "cvodes",
           scheduler: str | None = None, progress: ProgressHook | None = None,
           **overrides: Any) -> Certificate:
    """Synthesize and prove a barrier certificate (the paper's Fig. 1).

    Parameters
    ----------
    model : ModelSpec, path or mapping
        A model file, or a mapping in its schema (numpy arrays allowed for numbers and
        network weights); the certificate's ``model_sha256`` is the SHA-256 of the file's
        bytes or of the mapping's canonical JSON (:mod:`symbarrier.model.inmemory`),
        extended over a network file named by path (:func:`.model.loader.model_sha256`).
    seed : int
        Seed of the random initial states of the seed traces.
    verifier : str, Verifier subclass or instance, optional
        Verifier name (default: the model's ``synthesis.verifier``); a name is the same as
        the ``verifier=`` synthesis option and is checked like it.  A plug-in class or
        instance (a :class:`~symbarrier.verifiers.base.Verifier`) is used as given.
    certificate : path, optional
        Where to write the certificate JSON.
    smt2_dir : path, optional
        Also export the dReal ``.smt2`` queries of a safe certificate there.
    cover : path, optional
        Save the proofs' final box covers (``.npz``: ``<condition>_lo``, ``_hi`` and
        ``_bound``, an upper bound of the condition's goal on each box) of a safe certificate.
    scheduler : str, optional
        Run the interval verifier's split queries on Dask: ``"local"`` (a LocalCluster of
        ``workers`` processes) or a scheduler address ``tcp://HOST:PORT``.  Without it,
        ``workers=N`` (a ``synthesis:`` option) uses N local processes; a script that does
        so needs the ``if __name__ == "__main__":`` guard of :mod:`multiprocessing`.
    progress : callable, optional
        Called with a :class:`~symbarrier.verifiers.progress.ProgressInfo` during long
        interval queries (after 2 s, at most every 0.5 s); the CLI's progress line.
    **overrides
        Any ``synthesis:`` option, e.g. ``max_iterations=5`` or ``seconds=60`` (the whole
        run's time budget); checked like the model file's (a bad value raises
        :class:`~symbarrier.errors.UsageError` naming the keyword).

    Returns
    -------
    Certificate
        ``status == "safe"`` only when every condition was proved; ``"unsafe"`` when a
        trajectory from ``X0`` reaches ``U`` and the re-integration confirmed it (the
        certificate's ``witness``, see :mod:`symbarrier.witness`); else ``"unknown"``.
    """
    t0 = time.perf_counter()
    check_seed(seed)
    _check_outputs(certificate, smt2_dir, cover,
                   (model,) if isinstance(model, (str, os.PathLike)) else ())
    spec = model_spec(model)
    from .verifiers.registry import get_verifier, verifier_class
    plugin = verifier if isinstance(verifier, Verifier) or (
        isinstance(verifier, type) and issubclass(verifier, Verifier)) else None
    if verifier is not None and plugin is None:
        overrides = {**overrides, "verifier": verifier}
    opts = synthesis_options(spec, overrides)
    extra = {}
    if cover is not None:
        if "cover" not in verifier_class(_plugin_class(plugin) or opts.verifier).capabilities:
            raise UsageError(f"keyword argument 'cover': the '{opts.verifier}' verifier cannot "
                             "save box covers; use the interval verifier", key="cover")
        extra["save_cover"] = True
    extra.update(_parallel_options(plugin or opts.verifier, opts.workers, scheduler, progress))
    engine = (plugin if isinstance(plugin, Verifier) else
              get_verifier(plugin or opts.verifier, seed=seed, **extra))
    try:
        out = Synthesizer(spec, engine, seed, opts, method).run()
    finally:
        if not isinstance(plugin, Verifier):     # an instance given by the caller stays open
            engine.close()
    cert = _certificate(spec, out, opts, seed, engine.name, t0)
    if cover is not None and cert.safe:
        _save_cover(out, cover)
    if certificate is not None:
        cert.save(certificate)
    if smt2_dir is not None and cert.safe:
        from .export.printer import export_certificate
        export_certificate(spec, cert, smt2_dir, certificate_path=certificate)
    return cert


def check_recheck_limits(seconds: Any, max_boxes: Any, workers: Any,
                         names: dict[str, str] | None = None) -> None:
    """:func:`recheck`'s limits, each a :class:`~symbarrier.errors.UsageError` naming the
    keyword argument (or the CLI option in ``names``)."""
    from .options import MAX_WORKERS
    names = names or {}

    def bad(key: str, want: str, got: Any) -> UsageError:
        return UsageError(f"{names.get(key, f'keyword argument {key!r}')}: expected {want}, "
                          f"got {got!r}", key=key)

    if seconds is not None and (isinstance(seconds, bool) or not isinstance(
            seconds, int | float) or not 0 < seconds < math.inf):
        raise bad("seconds", "a positive number", seconds)
    if max_boxes is not None and (isinstance(max_boxes, bool) or not isinstance(
            max_boxes, numbers.Integral) or max_boxes < 1):
        raise bad("max_boxes", "an integer >= 1", max_boxes)
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) \
            or not 1 <= workers <= MAX_WORKERS:
        raise bad("workers", f"an integer from 1 to {MAX_WORKERS}", workers)


def recheck(model: Model, cert: Certificate | str | Path, *,
            max_boxes: int | None = None, seconds: float | None = None,
            progress: ProgressHook | None = None, workers: int = 1):
    """Re-check ``cert``: re-prove every condition of a safe certificate with rigorous arb
    interval arithmetic, or integrate an unsafe certificate's witness again.

    ``cert`` is checked as a document first (:meth:`Certificate.load`) and against the model
    (states, sha256, ``generator.expression``; a certificate of another model, or of this
    model file edited since, raises :class:`~symbarrier.errors.CertificateError`).
    ``max_boxes`` is the box budget of each condition (default: derived from the boxes the
    certificate's own proofs used, :func:`~symbarrier.verifiers.recheck.default_boxes`);
    ``seconds`` bounds the whole re-check (default:
    :func:`~symbarrier.verifiers.recheck.default_seconds`).  The report's ``outcome`` is
    ``proved``, ``counterexample`` or ``undecided`` (a budget ran out: not a
    counterexample).  ``progress`` gets reports of long conditions, as in :func:`verify`.
    ``workers`` (default 1) splits each condition over that many local processes.
    """
    from .verifiers.recheck import recheck_certificate
    spec = model_spec(model)
    cert = cert if isinstance(cert, Certificate) else Certificate.load(cert)
    check_recheck_limits(seconds, max_boxes, workers)
    return recheck_certificate(spec, cert, max_boxes=max_boxes, seconds=seconds,
                               progress=progress, workers=int(workers))
