"""The ordered registry of verifier back-ends; a name or a class is accepted."""

from __future__ import annotations

from ..errors import BackendUnavailableError, ModelFileError, did_you_mean
from .base import Verifier
from .branch_and_prune import BranchAndPrune

#: in order of preference; optional back-ends are appended by their own modules' classes
VERIFIERS: list[type[Verifier]] = [BranchAndPrune]


def _optional() -> list[type[Verifier]]:
    out = []
    for mod, cls in (("dreal", "DRealVerifier"), ("cvc5", "Cvc5Verifier")):
        try:
            module = __import__(f"symbarrier.verify.{mod}", fromlist=[cls])
        except ModuleNotFoundError:
            continue
        out.append(getattr(module, cls))
    return out


def all_verifiers() -> list[type[Verifier]]:
    return VERIFIERS + [v for v in _optional() if v not in VERIFIERS]


def get_verifier(name: str | type[Verifier], **kw) -> Verifier:
    """Instantiate a verifier by name (``interval``, ``dreal``, ``cvc5``) or class."""
    if isinstance(name, type):
        cls = name
    else:
        table = {v.name: v for v in all_verifiers()}
        if name not in table:
            raise ModelFileError(f"unknown verifier '{name}'{did_you_mean(name, table)}; "
                                 f"available: {', '.join(table)}", key="synthesis.verifier")
        cls = table[name]
    reason = cls.unavailable_reason()
    if reason is not None:
        raise BackendUnavailableError(f"verifier '{cls.name}' is not available: {reason}")
    if cls is BranchAndPrune:
        return cls(**{k: v for k, v in kw.items() if k in ("seed", "batch", "presample",
                                                           "save_cover")})
    return cls()


def backend_table() -> list[tuple[str, bool, str]]:
    """``(name, available, reason or description)`` for every verifier."""
    rows = []
    for v in all_verifiers():
        reason = v.unavailable_reason()
        rows.append((v.name, reason is None, reason or v.description))
    return rows
