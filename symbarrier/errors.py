"""Exceptions raised by symbarrier.

Every user-facing error derives from :class:`SymbarrierError` and also from the builtin
exception it specialises, so ``except ValueError`` keeps working for callers who do not
know symbarrier.  Messages say what was given, what is allowed, and what to do.  The exit
code of each class is in :mod:`symbarrier.exitcodes` (the one map, used by every command).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class SymbarrierError(Exception):
    """Base class of every error symbarrier raises on purpose."""


class ModelFileError(SymbarrierError, ValueError):
    """A model, network, template, batch or certificate file is malformed.

    Parameters
    ----------
    message : str
        What is wrong and how to fix it.
    file : str, optional
        The file the problem is in.
    key : str, optional
        The YAML key path, for example ``sets.initial.box.d_err``.
    line : int, optional
        1-based line number in ``file`` when known.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None,
                 line: int | None = None) -> None:
        self.file, self.key, self.line, self.detail = file, key, line, message
        where = []
        if file:
            where.append(f"{file}" + (f":{line}" if line else ""))
        if key:
            where.append(f"key '{key}'")
        prefix = (", ".join(where) + ": ") if where else ""
        super().__init__(prefix + message)


class ModelFileErrors(ModelFileError):
    """Several independent errors found in one file in one run (``errors``, in file order).

    The message lists them numbered, each with its own file, line and key; ``truncated``
    says the reader stopped at its limit and more errors may follow.
    """

    def __init__(self, errors: list[ModelFileError], *, file: str | None = None,
                 truncated: bool = False) -> None:
        self.errors, self.truncated = list(errors), truncated
        head = f"{len(self.errors)} errors" + (
            " (the first ones found; fix them and run again for the rest)" if truncated
            else "") + ":"
        items = [f"  {i}. {err}" for i, err in enumerate(self.errors, 1)]
        super().__init__("\n".join([head, *items]), file=file)


class UsageError(SymbarrierError, ValueError):
    """Bad input that does not come from a file: a keyword argument, a ``--set`` option.

    ``key`` names the option (``gamma``, ``verifier_budget.seconds``); the message already
    says where it came from ("keyword argument 'gamma'", "--set gamma").
    """

    def __init__(self, message: str, *, key: str | None = None) -> None:
        self.key, self.detail = key, message
        super().__init__(message)


class CertificateError(ModelFileError):
    """A certificate file is malformed, or does not belong to the model it is used with.

    ``file`` is the certificate file and ``key`` its JSON key path (``generator.monomials``).
    """


class SamplingError(SymbarrierError, ValueError):
    """A set could not be sampled: it is empty, or too thin for rejection sampling."""


class ExpressionError(ModelFileError):
    """An expression uses syntax, a name or a function outside the grammar."""


class UnsupportedOperatorError(SymbarrierError, NotImplementedError):
    """A CasADi graph contains an operation that has no rule in the op table."""


class BackendUnavailableError(SymbarrierError, RuntimeError):
    """An optional verifier/engine backend is not installed; the message says how to get it."""


class ExecutionError(SymbarrierError, RuntimeError):
    """A command could not run to the end for a reason outside its input (batch worker
    processes that die at start-up); exit code 1, as for a run that certified nothing."""


class VerificationError(SymbarrierError, RuntimeError):
    """A verifier failed in a way that is not a verdict (bad query, solver crash)."""


def did_you_mean(given: str, allowed: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest allowed word, or ``""``."""
    close = difflib.get_close_matches(given, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
