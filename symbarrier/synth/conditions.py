"""The barrier conditions of a candidate ``(W, l)`` as verifier queries (DESIGN.md (a)-(d))."""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..certificate import Certificate
from ..errors import ModelFileError
from ..model.spec import ModelSpec
from ..system.closed_loop import ClosedLoop, build_closed_loop
from ..template.basis import Template, custom_template, polynomial_template
from ..verify.query import Query, initial_query, lie_query, unsafe_query


def lie_condition(loop: ClosedLoop, template: Template, c: np.ndarray, gamma: float,
                  level: float | None = None, region: str = "domain") -> Query:
    """(d) / paper (4): ``grad W . f < -gamma`` on ``domain \\ (X0 ∪ U)`` (``region="domain"``)
    or only on ``{W = l}`` there (``region="level_set"``)."""
    spec = loop.spec
    band = None
    if region == "level_set":
        band = template.w_sx(c) - level
    factor = None
    if spec.controller.network is not None:   # bound the network in matrix form
        factor = loop.network_factor()
    return lie_query(loop.x, template.lie_sx(c), gamma, spec.domain, spec.initial,
                     spec.unsafe, band, factor, template.u, template.lie_xu_sx(c))


def level_conditions(loop: ClosedLoop, template: Template, c: np.ndarray,
                     level: float) -> tuple[Query, ...]:
    """(a) ``W < l`` on ``X0``; (b)+(c) ``W > l`` on ``U ∩ domain`` and the domain faces."""
    spec, w = loop.spec, template.w_sx(c)
    return (initial_query(loop.x, w, level, spec.domain, spec.initial),
            *unsafe_query(loop.x, w, level, spec.domain, spec.unsafe))


def template_for_certificate(spec: ModelSpec, loop: ClosedLoop, cert: Certificate) -> Template:
    """The template the certificate's coefficients refer to, rebuilt from the certificate's
    own monomials (or basis expressions), so it does not depend on the model's options."""
    gen = cert.generator
    if gen is None:
        raise ModelFileError("the certificate has no generator (status unknown)",
                             file=cert.model, key="generator")
    if gen.monomials:
        if any(len(e) != loop.n for e in gen.monomials):
            raise ModelFileError(f"the certificate's monomials are not in {loop.n} states; "
                                 "was it made for another model?", file=cert.model,
                                 key="generator.monomials")
        template = polynomial_template(spec, loop, gen.monomials, cert.template)
    elif gen.basis:
        template = custom_template(spec, loop, gen.basis, file=cert.model, key="generator.basis")
    else:
        raise ModelFileError("the certificate's generator lists neither monomials nor basis",
                             file=cert.model, key="generator")
    if len(gen.coefficients) != template.size:
        raise ModelFileError(f"the certificate has {len(gen.coefficients)} coefficients for "
                             f"{template.size} basis functions", file=cert.model,
                             key="generator.coefficients")
    return template


def certificate_queries(spec: ModelSpec, cert: Certificate,
                        loop: ClosedLoop | None = None) -> list[Query]:
    """All queries whose ``proved`` makes ``cert`` a barrier certificate of ``spec``."""
    loop = loop or build_closed_loop(spec)
    template = template_for_certificate(spec, loop, cert)
    c = np.array(cert.generator.coefficients)
    return [lie_condition(loop, template, c, cert.gamma, cert.level, cert.lie_region),
            *level_conditions(loop, template, c, cert.level)]


def w_function(template: Template, c: np.ndarray) -> ca.Function:
    return ca.Function("W", [template.x], [template.w_sx(c)], ["x"], ["W"])
