"""The closed loop ``dx/dt = f(x) = f_p(x, h(g(x)))`` as one expanded, named SX Function."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model.spec import ModelSpec
from .enclosures import NetworkFactor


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
        ``x -> df/dx``, named ``closed_loop_jacobian`` (built on first use).
    """

    spec: ModelSpec
    x: ca.SX
    f_sx: ca.SX
    f: ca.Function
    _batched: dict = field(default_factory=dict, repr=False)

    @property
    def jacobian(self) -> ca.Function:
        if "jacobian" not in self._batched:
            self._batched["jacobian"] = ca.Function(
                "closed_loop_jacobian", [self.x], [ca.jacobian(self.f_sx, self.x)],
                ["x"], ["dfdx"])
        return self._batched["jacobian"]

    @property
    def states(self) -> tuple[str, ...]:
        return self.spec.states

    @property
    def n(self) -> int:
        return len(self.spec.states)

    def ode(self, clip: tuple[np.ndarray, np.ndarray] | None = None) -> tuple:
        """``(x, xdot)`` symbols for the integrator.

        With a network controller the right-hand side is an MX graph with the layers as
        dense matrix products (same operations as ``f_sx``, evaluated by CasADi's dense
        kernels instead of one virtual-machine instruction per weight); otherwise ``f_sx``.
        With ``clip = (lo, hi)`` it is ``f(min(max(x, lo), hi))``: the same flow inside the box,
        bounded outside it, so trajectories that escape (finite-time blow-ups) stay cheap.
        """
        x, xdot = self._ode()
        if clip is None:
            return x, xdot
        rhs = ca.Function("closed_loop_rhs", [x], [xdot])
        return x, rhs(ca.fmax(ca.fmin(x, ca.DM(clip[1])), ca.DM(clip[0])))

    def _ode(self) -> tuple:
        if self.spec.controller.network is None:
            return self.x, self.f_sx
        if "ode" not in self._batched:
            spec = self.spec
            x = ca.MX.sym("x", self.n)
            g = ca.Function("outputs", [spec.x], [spec.outputs_sx])
            fp = ca.Function("plant", [spec.x, spec.u], [spec.dynamics_sx])
            self._batched["ode"] = (x, fp(x, spec.controller.network.sx(g(x))))
        return self._batched["ode"]

    def network_factor(self) -> NetworkFactor | None:
        """The network controller as a :class:`~symbarrier.system.enclosures.NetworkFactor`
        (cached), or ``None`` for expression controllers and autonomous systems."""
        if self.spec.controller.network is None:
            return None
        if "factor" not in self._batched:
            self._batched["factor"] = NetworkFactor(self.spec.controller.network, self.x,
                                                    self.spec.outputs_sx)
        return self._batched["factor"]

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
    return ClosedLoop(spec, spec.x, f_sx, f)
