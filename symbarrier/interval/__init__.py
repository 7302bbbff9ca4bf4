"""Sound interval arithmetic for CasADi expressions.

:mod:`symbarrier.interval.core` is the vectorized float64 backend (re-exported here);
:mod:`symbarrier.interval.rigorous` is the scalar arbitrary-precision ``arb`` backend used to
re-prove saved proofs; :mod:`symbarrier.interval.pointwise` evaluates the same ops at a
point with mpmath (the reference the tests compare against).
"""

from .core import *  # noqa: F401,F403
from .core import __all__  # noqa: F401
