"""A certificate file's barrier conditions, after the checks that it belongs to the model.

:func:`certificate_queries` rebuilds the queries (a)-(d) of :mod:`symbarrier.conditions.barrier`
from a :class:`~symbarrier.certificate.Certificate` and its model: the states must match
(:func:`check_pairing`), the template is rebuilt from the certificate's own monomials or basis
(:func:`template_for_certificate`) and the printed expression must equal coefficients · basis
(:func:`check_expression`).  ``recheck``, ``export`` and ``plot`` start here.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..certificate import Certificate
from ..errors import CertificateError, ModelFileError
from ..model.expr import to_sx
from ..model.spec import ModelSpec
from ..system.closed_loop import ClosedLoop, build_closed_loop
from ..template.basis import Template, custom_template, polynomial_template
from .barrier import level_conditions, lie_condition
from .query import Query


def check_pairing(spec: ModelSpec, cert: Certificate) -> bool:
    """Whether ``cert`` was made from exactly this model (equal ``model_sha256``: the SHA-256
    of a model file's bytes, or of the canonical JSON of a model given as a Python mapping,
    :mod:`symbarrier.model.inmemory`, extended over the bytes of a network file the
    controller names by path, :func:`symbarrier.model.loader.model_sha256`; a mapping pairs
    with a mapping of the same content whatever its ``source`` name, not with its file twin).

    Raises :class:`CertificateError` (exit 2) when it belongs to a *different* model: other
    ``states`` (names or order), or another model name (file name, ``<dict>`` or the
    mapping's ``source``) with different content.  The same name and states with other
    content is an edited model: ``False``, not an error.
    """
    if tuple(cert.states) != tuple(spec.states):
        raise CertificateError(f"this certificate belongs to the model {cert.model} with states "
                               f"{list(cert.states)}, not to {spec.path} with states "
                               f"{list(spec.states)}; use the certificate verify wrote for "
                               "this model", file=cert.source, key="states")
    if cert.model_sha256 == spec.sha256:
        return True
    if Path(cert.model).name != Path(spec.path).name:
        raise CertificateError(f"this certificate belongs to the model {cert.model}, not to "
                               f"{spec.path} (the model names and sha256 differ); use the "
                               "certificate verify wrote for this model", file=cert.source,
                               key="model")
    return False


def require_same_model(spec: ModelSpec, cert: Certificate) -> None:
    """:func:`check_pairing`, with an edited model (or an edited network file it names) also
    a :class:`CertificateError` (exit 2): a certificate describes only the exact bytes it
    was made from."""
    if check_pairing(spec, cert):
        return
    where = ("" if Path(cert.model).resolve() == Path(spec.path).resolve() else
             f"; it was made from {cert.model}, this is {spec.path}")
    raise CertificateError(
        f"the model changed since the certificate was made: the model file or its network "
        f"file changed (same file name and states, but sha256 {spec.sha256[:12]}… != "
        f"{cert.model_sha256[:12]}…{where}); the certificate does not describe this model; "
        "run verify again", file=cert.source or cert.model, key="model_sha256")


def template_for_certificate(spec: ModelSpec, loop: ClosedLoop, cert: Certificate) -> Template:
    """The template the certificate's coefficients refer to, rebuilt from the certificate's
    own monomials (or basis expressions), so it does not depend on the model's options."""
    gen = cert.generator
    where = {"file": cert.source or cert.model}
    if gen is None:
        raise CertificateError("the certificate has no generator (status unknown)",
                               key="generator", **where)
    if gen.monomials:
        if any(len(e) != loop.n for e in gen.monomials):
            raise CertificateError(f"the certificate's monomials are not in {loop.n} states; "
                                   "was it made for another model?", key="generator.monomials",
                                   **where)
        template = polynomial_template(spec, loop, gen.monomials, cert.template)
    elif gen.basis:
        try:
            template = custom_template(spec, loop, gen.basis, file=where["file"],
                                       key="generator.basis")
        except CertificateError:
            raise
        except ModelFileError as err:
            raise CertificateError(f"cannot use the custom basis: {err.detail}",
                                   key=err.key or "generator.basis", **where) from err
    else:
        raise CertificateError("the certificate's generator lists neither monomials nor basis",
                               key="generator", **where)
    if len(gen.coefficients) != template.size:
        raise CertificateError(f"the certificate has {len(gen.coefficients)} coefficients for "
                               f"{template.size} basis functions", key="generator.coefficients",
                               **where)
    return template


def check_expression(spec: ModelSpec, loop: ClosedLoop, cert: Certificate, template: Template,
                     points: int = 2000, rtol: float = 1e-9, seed: int = 0) -> None:
    """``generator.expression``, parsed with the model grammar, must equal
    ``sum_i c_i phi_i(x)`` at ``points`` random points of the domain (and its corners):
    ``|e(x) - W(x)| <= rtol * sum_i |c_i phi_i(x)|``.  Raises :class:`CertificateError`
    (key ``generator.expression``) otherwise."""
    names = {s: loop.x[i] for i, s in enumerate(spec.states)}
    names.update({p: ca.SX(v) for p, v in spec.parameters})
    where = {"file": cert.source or cert.model, "key": "generator.expression"}
    try:
        e = to_sx(cert.generator.expression, names, **where)
    except ModelFileError as err:
        raise CertificateError(f"cannot read the expression: {err.detail}", **where) from err
    c = np.array(cert.generator.coefficients)
    f = ca.Function("check", [loop.x], [e, ca.dot(ca.DM(c), template.phi_sx),
                                        ca.dot(ca.DM(np.abs(c)), ca.fabs(template.phi_sx))])
    D = spec.domain
    X = np.random.default_rng(seed).uniform(D.lo, D.hi, size=(points, loop.n))
    X = np.concatenate([X, D.vertices(), 0.5 * (D.lo + D.hi)[None, :]])
    with np.errstate(all="ignore"):
        ev, w, mag = (np.asarray(v).ravel() for v in f(X.T))
        same = (ev == w) | (np.abs(ev - w) <= rtol * mag)
    if not same.all():
        k = int(np.argmin(same))
        why = ("the certificate was edited (re-run verify to get a consistent one)"
               if np.isfinite(ev[k]) and np.isfinite(w[k]) else
               "W is not finite in double precision there")
        raise CertificateError(
            f"the expression does not match coefficients · basis: at x = {X[k].tolist()} it "
            f"gives {float(ev[k])!r}, the coefficients give {float(w[k])!r}; {why}", **where)


def certificate_queries(spec: ModelSpec, cert: Certificate,
                        loop: ClosedLoop | None = None) -> list[Query]:
    """All queries whose ``proved`` makes ``cert`` a barrier certificate of ``spec``, after
    the document checks against the model: the states (:func:`check_pairing`) and the
    expression (:func:`check_expression`).  ``gamma > 0``, a finite ``level`` and the
    ``lie_region`` were checked by :meth:`Certificate.load`, and again here for
    certificates built in code."""
    loop = loop or build_closed_loop(spec)
    check_pairing(spec, cert)
    where = {"file": cert.source or cert.model}
    if not (isinstance(cert.gamma, float | int) and np.isfinite(cert.gamma) and cert.gamma > 0):
        raise CertificateError(f"gamma must be > 0, got {cert.gamma!r}", key="gamma", **where)
    if not (isinstance(cert.level, float | int) and np.isfinite(cert.level)):
        raise CertificateError(f"the level must be a finite number, got {cert.level!r}",
                               key="level", **where)
    if cert.lie_region not in ("domain", "level_set"):
        raise CertificateError(f"lie_region must be domain or level_set, got "
                               f"{cert.lie_region!r}", key="lie_region", **where)
    template = template_for_certificate(spec, loop, cert)
    check_expression(spec, loop, cert, template)
    c = np.array(cert.generator.coefficients)
    return [lie_condition(loop, template, c, cert.gamma, cert.level, cert.lie_region),
            *level_conditions(loop, template, c, cert.level)]
