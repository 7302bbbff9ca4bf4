"""Verifier plug-in base class, and typed query results (the
verdicts are :class:`symbarrier.verdicts.Verdict`)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..conditions.query import Query
from ..model.spec import VerifierBudget
from ..verdicts import Verdict


@dataclass(frozen=True, eq=False)
class QueryResult:
    """The answer to one :class:`Query`.

    ``counterexamples`` has shape ``(k, n)`` and ``values`` the goal at each (``>= 0``);
    ``box`` is the undecided box ``(lo, hi)`` for ``delta-sat``; ``cover`` (optional) holds
    the proof's leaf boxes ``lo, hi`` and an upper bound ``bound`` of the goal on each,
    or ``kind = "outside"`` for boxes pruned as outside the region.
    """

    query: str
    verdict: Verdict
    boxes: int = 0
    seconds: float = 0.0
    counterexamples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    box: tuple[np.ndarray, np.ndarray] | None = None
    message: str = ""
    verifier: str = ""
    cover: dict | None = field(default=None, repr=False)

    @property
    def proved(self) -> bool:
        return self.verdict is Verdict.PROVED

    def summary(self) -> dict:
        out = {"verdict": self.verdict.value, "boxes": int(self.boxes),
               "seconds": round(float(self.seconds), 6)}
        if self.verdict is Verdict.COUNTEREXAMPLE and len(self.counterexamples):
            out["counterexample"] = self.counterexamples[0].tolist()
            out["value"] = float(self.values[0])
        if self.box is not None:
            out["box"] = [self.box[0].tolist(), self.box[1].tolist()]
        if self.message:
            out["message"] = self.message
        return out


class Verifier(ABC):
    """Base class of verifier back-ends.

    Subclasses set ``name``, ``description`` and ``capabilities`` and implement
    :meth:`check`.  :meth:`is_available` must never import an optional backend at module
    level; it may try an import inside the method.
    """

    name: ClassVar[str] = "base"
    description: ClassVar[str] = ""
    #: subset of {"band", "counterexample", "cover", "delta-sat", "export"}
    capabilities: ClassVar[frozenset[str]] = frozenset()

    @classmethod
    def is_available(cls) -> bool:
        return cls.unavailable_reason() is None

    @classmethod
    def unavailable_reason(cls) -> str | None:
        """``None`` when usable, else one sentence saying what is missing and how to get it."""
        return None

    def close(self) -> None:
        """Release what the verifier holds between queries (worker processes); a no-op
        unless overridden."""
        return None

    @abstractmethod
    def check(self, query: Query, budget: VerifierBudget, *, want: int = 1) -> QueryResult:
        """Decide ``query.goal(x) < 0`` on the query region.

        ``want`` is how many counterexamples to collect before stopping (CEGIS asks for
        several at once).
        """
