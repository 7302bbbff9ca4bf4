"""symbarrier: barrier certificates for closed-loop systems with neural-network controllers.

Synthesizes a generator ``W`` from simulation traces with an LP (HiGHS), proves the barrier
conditions with a sound interval verifier over the same CasADi graph, and exports the
queries to dReal's SMT-LIB2 dialect.  See README.md.

>>> import symbarrier
>>> cert = symbarrier.verify("models/dubins/dubins_tanh_expr.yaml", seed=0)  # doctest: +SKIP

``verify``, ``recheck`` and ``load_model`` are the plain functions of :mod:`symbarrier.api`,
``simulate`` and ``plot`` those of :mod:`symbarrier.api_sim` (full signatures for ``help()``
and IDEs; the modules behind them are :mod:`symbarrier.simulation` and
:mod:`symbarrier.plotting`); they are imported on first use (PEP 562), so that ``import symbarrier`` and the
command line's start do not pay for CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .errors import (
    BackendUnavailableError,
    CertificateError,
    ModelFileError,
    SymbarrierError,
    UsageError,
)

__version__ = "0.1.0"

if TYPE_CHECKING:
    from .api import load_model, recheck, verify  # noqa: F401
    from .api_sim import plot, simulate  # noqa: F401

_API = ("load_model", "verify", "recheck")
_API_SIM = ("simulate", "plot")

__all__ = [*_API, *_API_SIM, "ModelFileError", "CertificateError", "UsageError",
           "BackendUnavailableError", "SymbarrierError", "__version__"]


def __getattr__(name: str):
    if name in _API:
        from . import api
        return getattr(api, name)
    if name in _API_SIM:
        from . import api_sim
        return getattr(api_sim, name)
    raise AttributeError(f"module 'symbarrier' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API) | set(_API_SIM))
