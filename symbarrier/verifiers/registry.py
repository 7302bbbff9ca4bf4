"""The ordered registry of verifier back-ends.

``interval`` (built-in, always available) comes first and is the default; ``dreal`` and
``cvc5`` are optional and say why they are unavailable and how to get them.  ``cvc5`` is
checked without importing it; ``dreal`` is imported for real when installed (inside
``try/except``), because an installed module that cannot load its ``libibex.so`` is the
common failure.
"""

from __future__ import annotations

from ..errors import BackendUnavailableError
from .base import Verifier
from .branch_and_prune import BranchAndPrune
from .cvc5 import Cvc5Verifier
from .dreal import DRealVerifier
from .names import ALIASES, NAMES, UnknownVerifierError, canonical_name, verifier_names

#: every verifier, in the order of :data:`symbarrier.verifiers.names.NAMES`
VERIFIERS: list[type[Verifier]] = [BranchAndPrune, DRealVerifier, Cvc5Verifier]

__all__ = ["VERIFIERS", "ALIASES", "NAMES", "UnknownVerifierError", "verifier_names",
           "verifier_class", "get_verifier", "backend_table"]


def verifier_class(name_or_class: str | type[Verifier]) -> type[Verifier]:
    """The registered class for a name (case-insensitive, aliases allowed) or a class."""
    if isinstance(name_or_class, type) and issubclass(name_or_class, Verifier):
        return name_or_class
    if not isinstance(name_or_class, str):
        raise TypeError(f"expected a verifier name or Verifier subclass, got {name_or_class!r}")
    key = canonical_name(name_or_class)
    return next(cls for cls in VERIFIERS if cls.name == key)


def get_verifier(name_or_class: str | type[Verifier] | Verifier, **kw) -> Verifier:
    """An instance of the named verifier (``kw`` go to its constructor).

    Raises :class:`~symbarrier.errors.BackendUnavailableError` with the install hint when
    the backend is missing, and :class:`UnknownVerifierError` for an unknown name.
    """
    if isinstance(name_or_class, Verifier):
        if kw:
            raise TypeError("options cannot be given together with a Verifier instance")
        return name_or_class
    cls = verifier_class(name_or_class)
    reason = cls.unavailable_reason()
    if reason:
        raise BackendUnavailableError(f"verifier '{cls.name}' is unavailable: {reason}")
    return cls(**kw)


def backend_table() -> list[tuple[str, bool, str]]:
    """``(name, available, reason)`` for every registered verifier; ``reason`` is the
    description (or the class's ``status()``: which installation is used) when available,
    else why not and how to install it."""
    rows = []
    for cls in VERIFIERS:
        reason = cls.unavailable_reason()
        if reason is None:
            status = getattr(cls, "status", None)
            rows.append((cls.name, True, status() if callable(status) else cls.description))
        else:
            rows.append((cls.name, False, reason))
    return rows
