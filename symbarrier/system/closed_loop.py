"""The closed loop ``dx/dt = f(x) = f_p(x, h(g(x)))`` as one expanded, named SX Function."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model.spec import ModelSpec


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """Closed-loop vector field of a model.

    Attributes
    ----------
    x : SX
        The state symbol vector (shared with templates and set constraints).
    f_sx : SX
        ``f(x)``, the plant with the controller substituted (no ``OP_CALL`` inside).
    f : casadi.Function
        ``f(x) -> xdot``, named ``closed_loop``.
    jacobian : casadi.Function
        ``x -> df/dx``, named ``closed_loop_jacobian``.
    """

    spec: ModelSpec
    x: ca.SX
    f_sx: ca.SX
    f: ca.Function
    jacobian: ca.Function
    _batched: dict = field(default_factory=dict, repr=False)

    @property
    def states(self) -> tuple[str, ...]:
        return self.spec.states

    @property
    def n(self) -> int:
        return len(self.spec.states)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """``f`` at points ``X`` of shape ``(N, n)``; returns ``(N, n)``."""
        X = np.atleast_2d(np.asarray(X, float))
        return np.asarray(self.f(X.T)).reshape(self.n, -1).T


def build_closed_loop(spec: ModelSpec) -> ClosedLoop:
    """Substitute the controller into the plant and wrap it as named CasADi Functions."""
    f_sx = spec.dynamics_sx
    if spec.inputs:
        f_sx = ca.substitute(f_sx, spec.u, spec.controller_sx)
    f = ca.Function("closed_loop", [spec.x], [f_sx], ["x"], ["xdot"])
    jac = ca.Function("closed_loop_jacobian", [spec.x], [ca.jacobian(f_sx, spec.x)],
                      ["x"], ["dfdx"])
    return ClosedLoop(spec, spec.x, f_sx, f, jac)
