"""The one activation table: every activation a network file may name, with all its forms.

Each row is an :class:`Activation`: its canonical name and aliases (the MATLAB spellings
``tansig``, ``logsig``, ``purelin``), and the forms every consumer reads instead of its own
if-chain:

* ``sx``: the CasADi SX expression (the truth: it goes into ``f_sx``, the scalar-graph
  verifier and the SMT export);
* ``numpy``: the float point value, overflow-safe (``expit``, ``logaddexp``);
* ``interval``: an outward-rounded float enclosure over interval vectors ``z = (lo, hi)``,
  built from the :mod:`symbarrier.interval` rules;
* ``derivative``: an enclosure of ``act'(z)`` given ``z`` and ``a = interval(z)``: the
  Jacobian / mean-value bounds of :mod:`symbarrier.system.enclosures` use it (the SX
  derivative is CasADi's automatic differentiation of ``sx``);
* ``arb``: ``z -> (act(z), act'(z))`` as python-flint ``arb`` balls, for the rigorous
  re-check (:mod:`symbarrier.system.enclosures_arb`);
* ``monotone`` (``inc`` = nondecreasing, or ``none``) and ``smooth`` (``c1``; ``c0`` =
  continuous and locally Lipschitz but with kinks, like ``relu``; ``jump`` = discontinuous,
  which switches the mean-value form off), as in the op table :mod:`symbarrier.graph.ops`.

Where an activation is not differentiable (``relu`` at 0), ``derivative`` and ``arb`` give the
Clarke generalized gradient (``[0, 1]``), which keeps Lebourg's mean-value theorem valid.
Adding an activation is adding one row to :data:`TABLE`; ``tests/test_activations.py`` walks
the table and checks every form of every row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import special

from .. import interval as iv
from ..interval import Interval


@dataclass(frozen=True)
class Activation:
    """One row of the activation table (see the module docstring for each form)."""

    name: str
    aliases: tuple[str, ...]
    sx: Callable[[ca.SX], ca.SX]
    numpy: Callable[[np.ndarray], np.ndarray]
    interval: Callable[[Interval], Interval]
    derivative: Callable[[Interval, Interval], Interval]
    arb: Callable[[object], tuple[object, object]]
    monotone: str = "inc"
    smooth: str = "c1"

    @property
    def names(self) -> tuple[str, ...]:
        """Every spelling a network file may use: the aliases first, then the name."""
        return (*self.aliases, self.name)

    @property
    def continuous(self) -> bool:
        return self.smooth != "jump"


def _rg():
    """The arb rules, imported on first use (python-flint is only needed by the re-check)."""
    from ..interval import rigorous
    return rigorous


def _ones(z: Interval) -> Interval:
    return iv.const(np.ones_like(z[0]))


def _clip(a: Interval, lo: float, hi: float) -> Interval:
    return np.clip(a[0], lo, hi), np.clip(a[1], lo, hi)


# -- tanh: tanh' = 1 - tanh^2 in [0, 1] --------------------------------------------------
def _tanh_d(z: Interval, a: Interval) -> Interval:
    return _clip(iv.sub(_ones(z), iv.sq(a)), 0.0, 1.0)


def _fast():
    """The fast arb rules (:mod:`symbarrier.interval._arb_fast`), imported on first use."""
    global _FAST
    if _FAST is None:
        from ..interval import _arb_fast as _FAST
    return _FAST


_FAST = None


def _tanh_arb(z):
    """``(tanh z, 1 - tanh^2 z)`` by the fast endpoint rules (arb's own ``1 - a * a`` of a
    wide ball is up to twice as wide: ``a * a`` treats the two factors as independent)."""
    return (_FAST or _fast()).tanh_pair(z)


# -- sigmoid: s' = s (1 - s) in [0, 1/4] ------------------------------------------------
def _sigmoid_sx(z: ca.SX) -> ca.SX:
    return 1.0 / (1.0 + ca.exp(-z))


def _sigmoid_d(z: Interval, a: Interval) -> Interval:
    return _clip(iv.mul(a, iv.sub(_ones(z), a)), 0.0, 0.25)


def _sigmoid_arb(z):
    a = _rg().sigmoid(z)
    return a, a * (1 - a)


# -- relu = max(z, 0): relu' in {0, 1}, [0, 1] where z contains 0 (Clarke) ---------------
def _relu_sx(z: ca.SX) -> ca.SX:
    return ca.fmax(z, 0.0)


def _relu_np(z: np.ndarray) -> np.ndarray:
    return np.maximum(z, 0.0)


def _relu_iv(z: Interval) -> Interval:
    return iv.fmax(z, iv.const(np.zeros_like(z[0])))


def _relu_d(z: Interval, a: Interval) -> Interval:
    return np.where(z[0] > 0, 1.0, 0.0), np.where(z[1] < 0, 0.0, 1.0)


def _relu_arb(z):
    from flint import arb
    a = _rg().fmax(z, arb(0))
    return a, arb(1) if z > 0 else arb(0) if z < 0 else arb(0.5, 0.5)   # the ball [0, 1]


# -- linear: the identity, derivative 1 -------------------------------------------------
def _identity(z):
    return z


def _linear_d(z: Interval, a: Interval) -> Interval:
    return _ones(z)


def _linear_arb(z):
    from flint import arb
    return z, arb(1)


# -- softplus = log(1 + exp(z)): softplus' = sigmoid(z) in [0, 1] ------------------------
def _softplus_sx(z: ca.SX) -> ca.SX:
    return ca.log(1.0 + ca.exp(z))


def _softplus_np(z: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, z)                 # log(1 + exp(z)) without overflow


def _softplus_iv(z: Interval) -> Interval:
    return iv.log1p(iv.exp(z))


def _softplus_d(z: Interval, a: Interval) -> Interval:
    return iv.sigmoid(z)


def _softplus_arb(z):
    rg = _rg()
    return rg.log1p(rg.exp(z)), rg.sigmoid(z)


#: every activation, one row each
TABLE: tuple[Activation, ...] = (
    Activation("tanh", ("tansig",), ca.tanh, np.tanh, iv.tanh, _tanh_d, _tanh_arb),
    Activation("sigmoid", ("logsig",), _sigmoid_sx, special.expit, iv.sigmoid, _sigmoid_d,
               _sigmoid_arb),
    Activation("relu", (), _relu_sx, _relu_np, _relu_iv, _relu_d, _relu_arb, smooth="c0"),
    Activation("linear", ("purelin",), _identity, _identity, _identity, _linear_d, _linear_arb),
    Activation("softplus", (), _softplus_sx, _softplus_np, _softplus_iv, _softplus_d,
               _softplus_arb),
)

#: every accepted spelling -> its row (read at call time, so a row added here is seen by the
#: network code and both enclosures)
ACTIVATIONS: dict[str, Activation] = {n: row for row in TABLE for n in row.names}
