"""The closed vocabularies of results: what a verifier says (:class:`Verdict`) and why a run
ends without a certificate (:class:`Reason`).

A bottom-layer module (it imports nothing of symbarrier), so that verifiers, synthesis and the
certificate reader all name the same values.  The values are the strings written in
certificates (``"reason"``) and query summaries (``"verdict"``); do not rename them.
"""

from __future__ import annotations

import enum


class Verdict(str, enum.Enum):
    """What a verifier can say about one condition."""

    PROVED = "proved"                   # no point of the region violates the condition
    COUNTEREXAMPLE = "counterexample"   # a real point, re-evaluated in floats, violates it
    DELTA_SAT = "delta-sat"             # an undecided box of width <= delta (not a violation)
    UNKNOWN = "unknown"                 # box budget spent
    TIMEOUT = "timeout"                 # time budget spent


class Status(str, enum.Enum):
    """What a synthesis run concludes (a certificate's ``"status"``)."""

    SAFE = "safe"         # a barrier certificate is proved
    UNSAFE = "unsafe"     # a trajectory from X0 reaches U (a witness, numerically confirmed)
    UNKNOWN = "unknown"   # neither: the ``reason`` says why


class Reason(str, enum.Enum):
    """Why a synthesis run ended ``unknown`` or ``unsafe`` (a certificate's ``reason``;
    ``null`` if safe)."""

    # the two reasons an unsafe certificate gives (with a witness) or, when the re-check of
    # the witness did not confirm it, an unknown one
    INITIAL_SET_MEETS_UNSAFE = "initial_set_meets_unsafe"    # a point of X0 ∩ U (precheck)
    INITIAL_SET_UNDECIDED = "initial_set_undecided"          # X0 ⊂ domain, X0 ∩ U = ∅ unproved
    TRAJECTORY_REACHES_UNSAFE = "trajectory_reaches_unsafe"  # a trace from X0 enters U
    TRAJECTORY_LEAVES_DOMAIN = "trajectory_leaves_domain"    # a trace from X0 leaves the domain
    LP_INFEASIBLE = "lp_infeasible"                          # HiGHS proved the LP infeasible
    LP_FAILED = "lp_failed"                                  # the LP stopped otherwise
    VERIFIER_BUDGET = "verifier_budget"                      # a query ended unknown/timeout
    TIME_BUDGET = "time_budget"                              # synthesis.seconds spent
    MAX_ITERATIONS = "max_iterations"                        # synthesis.max_iterations spent
    LEVEL_SET_NOT_FOUND = "level_set_not_found"              # no level separates X0 from U


#: every reason a certificate may give, in declaration order
REASONS: tuple[str, ...] = tuple(r.value for r in Reason)
#: the statuses of a certificate
STATUSES: tuple[str, ...] = tuple(s.value for s in Status)
#: the reasons of an unsafe certificate (its witness starts in X0 and reaches U)
UNSAFE_REASONS: tuple[str, ...] = (Reason.TRAJECTORY_REACHES_UNSAFE.value,
                                   Reason.INITIAL_SET_MEETS_UNSAFE.value)
