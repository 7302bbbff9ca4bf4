"""Frozen description of a model file (``symbarrier: 1``) after validation."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from ..options import SynthesisOptions, VerifierBudget
from ..system.network import Network
from ..system.sets import Box, StateSet

__all__ = ["ControllerSpec", "ModelSpec", "SynthesisOptions", "VerifierBudget"]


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
    """A validated model file, or a Python mapping in its schema.

    ``path`` is the file's path, or the mapping's name (``<dict>`` or its ``source=``);
    ``sha256`` pins the model (:func:`symbarrier.model.loader.model_sha256`): the SHA-256 of
    the file's bytes, or of the mapping's canonical JSON
    (:func:`symbarrier.model.inmemory.canonical_sha256`), extended over the bytes of a
    network file that the controller names by path.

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
