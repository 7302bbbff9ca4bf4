"""The names of the verifier back-ends, in order of preference, as data.

This table is all that the options validator and the certificate reader need to check a
``verifier:`` name, so it imports nothing of the verifiers themselves (it sits at the bottom
of the layering, beside ``symbarrier.options``).  ``symbarrier.verifiers.registry`` resolves
a name to its class; a test checks that both agree.
"""

from __future__ import annotations

from ..errors import SymbarrierError, did_you_mean

#: every verifier name, in order of preference (the first is the default)
NAMES: tuple[str, ...] = ("interval", "dreal", "cvc5")
#: other accepted spellings
ALIASES = {"branch_and_prune": "interval", "builtin": "interval", "dreal4": "dreal",
           "smt": "cvc5"}


class UnknownVerifierError(SymbarrierError, ValueError):
    """A verifier name that is not in the registry."""


def verifier_names() -> list[str]:
    return list(NAMES)


def canonical_name(name: str) -> str:
    """The registered name for ``name`` (case-insensitive, aliases allowed)."""
    key = name.strip().lower()
    key = ALIASES.get(key, key)
    if key not in NAMES:
        raise UnknownVerifierError(
            f"unknown verifier '{name}'{did_you_mean(key, NAMES)}; "
            f"available names: {', '.join(NAMES)}")
    return key
