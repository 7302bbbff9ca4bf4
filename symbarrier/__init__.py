"""symbarrier: barrier certificates for closed-loop systems with neural-network controllers.

Synthesizes a generator ``W`` from simulation traces with an LP (HiGHS), proves the barrier
conditions with a sound interval verifier over the same CasADi graph, and exports the
queries to dReal's SMT-LIB2 dialect.  See README.md and DESIGN.md.
"""

__version__ = "0.1.0"

from .errors import ModelFileError, SymbarrierError  # noqa: E402


def load_model(path):
    """Read and validate a model file (see :func:`symbarrier.model.loader.load_model`)."""
    from .model.loader import load_model as _load
    return _load(path)


from . import verify  # noqa: E402  (a callable package: symbarrier.verify(model, ...))


def recheck(model, certificate, **options):
    """Re-prove a certificate rigorously (see :func:`symbarrier.api.recheck`)."""
    from .api import recheck as _recheck
    return _recheck(model, certificate, **options)


__all__ = ["load_model", "verify", "recheck", "ModelFileError", "SymbarrierError",
           "__version__"]
