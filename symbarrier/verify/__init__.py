"""Verifiers: the plug-in base class, the built-in branch-and-prune, optional back-ends.

``symbarrier.verify`` is both this package and the user-facing function of the README
(``symbarrier.verify("model.yaml", seed=0)``): the package object is callable and forwards
to :func:`symbarrier.api.verify`, so importing a submodule never shadows the function.
"""

import sys
import types


class _CallablePackage(types.ModuleType):
    def __call__(self, model, **options):
        """Synthesize and prove a barrier certificate (see :func:`symbarrier.api.verify`)."""
        from ..api import verify
        return verify(model, **options)


sys.modules[__name__].__class__ = _CallablePackage
