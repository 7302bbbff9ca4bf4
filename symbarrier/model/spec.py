"""Frozen description of a model file (``symbarrier: 1``) after validation."""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import casadi as ca

from ..system.network import Network
from ..system.sets import Box, StateSet


@dataclass(frozen=True)
class VerifierBudget:
    """Limits of one verifier query: boxes processed, wall-clock seconds, smallest box width."""

    max_boxes: int = 2_000_000
    seconds: float = 120.0
    delta: float = 1e-9


@dataclass(frozen=True)
class SynthesisOptions:
    """The ``synthesis:`` block; every key has the default shown here (see README)."""

    template: str = "quadratic"       # name in templates/, a path, or "polynomial"
    degree: int = 2                   # for template: polynomial
    basis: tuple[str, ...] = ()       # user-defined basis expressions (template: custom)
    constant_and_linear: bool = False  # polynomial: include the constant and linear monomials
    seed_traces: int = 100
    horizon: float = 10.0
    time_step: float = 0.1
    gamma: float = 1e-6
    lp_epsilon: float = 1e-6
    max_iterations: int = 20
    verifier: str = "interval"
    verifier_budget: VerifierBudget = field(default_factory=VerifierBudget)
    lie_region: str = "level_set"     # "level_set" (condition (d)) or "domain" (paper query (4))
    positivity: str = "samples"       # "samples" (LP rows at sample points) or "dsos" (level_set)
    counterexamples_per_iteration: int = 8
    lp_points_per_trace: int = 25     # trace points (evenly spaced in time) that give LP rows

    def with_overrides(self, **changes: Any) -> SynthesisOptions:
        """A copy with some options changed (unknown names raise ``TypeError``)."""
        budget = changes.pop("verifier_budget", None)
        out = replace(self, **changes)
        if isinstance(budget, dict):
            out = replace(out, verifier_budget=replace(out.verifier_budget, **budget))
        elif budget is not None:
            out = replace(out, verifier_budget=budget)
        return out

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@dataclass(frozen=True)
class ControllerSpec:
    """``network`` (a loaded :class:`Network`), ``expressions`` (input -> text), or neither."""

    network: Network | None = None
    expressions: tuple[tuple[str, str], ...] = ()

    @property
    def kind(self) -> str:
        if self.network is not None:
            return "network"
        return "expression" if self.expressions else "none"


@dataclass(frozen=True, eq=False)
class ModelSpec:
    """A validated model file.

    ``symbols`` maps every declared name to its SX (states and inputs are symbols,
    parameters are their constant values), so that the closed loop, the templates and the
    set constraints all share one set of symbols.
    """

    path: str
    sha256: str
    name: str
    description: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: tuple[tuple[str, float], ...]
    dynamics: tuple[str, ...]
    outputs: tuple[str, ...]
    controller: ControllerSpec
    initial: StateSet
    unsafe: StateSet
    domain: Box
    synthesis: SynthesisOptions
    x: ca.SX = field(repr=False, default=None)
    u: ca.SX = field(repr=False, default=None)
    dynamics_sx: ca.SX = field(repr=False, default=None)
    outputs_sx: ca.SX = field(repr=False, default=None)
    controller_sx: ca.SX | None = field(repr=False, default=None)

    @property
    def n_states(self) -> int:
        return len(self.states)
