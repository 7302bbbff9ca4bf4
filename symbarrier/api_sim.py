"""The Python API's ``simulate`` and ``plot`` (``symbarrier.simulate``, ``symbarrier.plot``).

>>> import symbarrier
>>> tr = symbarrier.simulate("models/dubins/dubins_tanh_expr.yaml", seed_traces=5)
>>> tr.states.shape                                             # doctest: +SKIP
(5, 2, 101)
>>> symbarrier.plot("models/dubins/dubins_tanh_expr.yaml", "cert.json", out="phase.png")
... # doctest: +SKIP

Keywords are checked as :func:`symbarrier.verify`'s are: a bad value or an unknown keyword
is a :class:`~symbarrier.errors.UsageError` naming the keyword (with "did you mean").
"""

from __future__ import annotations

import logging
import numbers
from pathlib import Path
from typing import Any

import numpy as np

from .api import Model, check_seed, model_spec
from .certificate import Certificate
from .errors import UsageError, did_you_mean
from .options import validate_options
from .simulation import Traces

log = logging.getLogger(__name__)
__all__ = ["simulate", "plot"]

#: the synthesis options ``simulate`` reads (defaults: the model's ``synthesis:`` block)
SIM_OPTIONS = ("seed_traces", "horizon", "time_step")
METHODS = ("cvodes", "rk4")


def _unknown(function: str, given: dict[str, Any], accepted: tuple[str, ...]) -> None:
    if given:
        key = next(iter(given))
        raise UsageError(f"keyword argument '{key}': {function}() has no such keyword"
                         f"{did_you_mean(key, accepted)}; it takes {', '.join(accepted)}",
                         key=key)


def _keyed(check, key: str, *args: Any) -> Any:
    """``check(*args)`` with its :class:`UsageError` given the keyword's name as key."""
    try:
        return check(*args)
    except UsageError as err:
        raise UsageError(str(err), key=key) from None


def _initial_states(spec, x0: Any) -> np.ndarray:
    """``x0`` as a finite ``(N, n)`` float array (one row per trace)."""
    try:
        X = np.array(x0, dtype=float, ndmin=2)
    except (TypeError, ValueError) as err:
        raise UsageError(f"keyword argument 'x0': expected an array of initial states, "
                         f"shape (N, {spec.n_states}): {err}", key="x0") from err
    if X.ndim != 2 or X.shape[1] != spec.n_states or X.shape[0] < 1:
        raise UsageError(f"keyword argument 'x0': expected shape (N, {spec.n_states}) (one row "
                         f"per trace, states {', '.join(spec.states)}), got {X.shape}",
                         key="x0")
    if not np.all(np.isfinite(X)):
        raise UsageError("keyword argument 'x0': the initial states must be finite", key="x0")
    return X


def simulate(model: Model, *, seed: int = 0, x0: Any = None, method: str = "cvodes",
             out: str | Path | None = None, **options: Any) -> Traces:
    """Simulate the closed loop, as ``symbarrier simulate`` does.

    Parameters
    ----------
    model : ModelSpec, path or mapping
    seed : int
        Seed of the random initial states: ``seed_traces`` uniform points of
        ``domain \\ (X0 ∪ U)`` (the command line's ``simulate``).
    x0 : array (N, n), optional
        The initial states instead (then ``seed_traces`` is not given).
    method : ``"cvodes"`` (adaptive, default) or ``"rk4"``
    out : path, optional
        Also save the traces (``.npz``: ``timepts``, ``states``, ``labels``, ``failed``); the
        name must end in ``.npz`` and its folder exist (checked before any work).
    **options
        ``seed_traces``, ``horizon``, ``time_step``: synthesis options, checked like
        :func:`symbarrier.verify`'s (default: the model's ``synthesis:`` block).

    Returns
    -------
    Traces
        ``states[trace, state, time]``, NaN after a trace escapes.
    """
    from .simulation import simulate as integrate
    from .synth.samplers import seed_states
    from .system.closed_loop import build_closed_loop
    _unknown("simulate", {k: v for k, v in options.items() if k not in SIM_OPTIONS},
             ("seed", "x0", "method", "out", *SIM_OPTIONS))
    check_seed(seed)
    if method not in METHODS:
        raise UsageError(f"keyword argument 'method': expected one of {', '.join(METHODS)}, "
                         f"got {method!r}{did_you_mean(str(method), METHODS)}", key="method")
    if out is not None:
        from .outpaths import check_output_file
        check_output_file(out, "keyword argument 'out'", ".npz", key="out")
    spec = model_spec(model)
    if x0 is not None and "seed_traces" in options:
        raise UsageError("keyword arguments 'x0' and 'seed_traces': give one of them (x0 "
                         "sets the number of traces)", key="x0")
    X = None if x0 is None else _initial_states(spec, x0)
    if X is not None:
        options = {**options, "seed_traces": len(X)}   # the trace-memory bound applies
    opts = validate_options(options, source="keyword", base=spec.synthesis,
                            n_states=spec.n_states)
    loop = build_closed_loop(spec)
    if X is None:
        X = seed_states(spec, opts.seed_traces, np.random.default_rng(seed))
    traces = integrate(loop, X, opts.horizon, opts.time_step, method)
    if out is not None:
        traces.save(str(out))
    return traces


def plot(model: Model, certificate: Certificate | str | Path | None = None, *,
         out: str | Path, seed: int = 0, traces: int | Traces = 40, title: str | None = None,
         axes: str | tuple[str | int, str | int] | None = None, method: str = "cvodes",
         **unknown: Any) -> Path:
    """Draw the phase portrait (domain, X0, U, traces, the certificate's level set
    ``{W = level}`` and, for an unsafe certificate, its witness trajectory) as ``symbarrier
    plot`` does; returns the image's path (its suffix chooses the format: ``.png``,
    ``.pdf``, ``.svg``).

    ``certificate`` (a :class:`Certificate` or its file) must belong to the model (a
    certificate of another model is a :class:`~symbarrier.errors.CertificateError`; of
    the same model edited, a warning).  The title says ``safe``, ``UNSAFE`` (a confirmed
    witness) or ``not certified``.  ``traces`` is the number of simulated traces (from
    ``seed``, with the model's horizon and time step, integrated with ``method``:
    ``"cvodes"`` or ``"rk4"``) or a :class:`Traces` to draw, e.g. from :func:`simulate`.
    ``axes`` picks the two states drawn (``"x1,x3"`` or a pair of names or 0-based indices;
    default the first two); the other states are sliced through a point of ``X0`` (the
    centre of ``X0`` when it lies in ``X0``, else a member's centre or a random point of
    ``X0``; the caption says which) and the trajectories are projected.
    """
    from .conditions.from_certificate import check_pairing
    from .plotting import check_output, parse_axes
    from .plotting.portrait import plot_certificate
    _unknown("plot", unknown, ("certificate", "out", "seed", "traces", "title", "axes",
                               "method"))
    check_seed(seed)
    if not isinstance(traces, Traces) and (isinstance(traces, bool) or not isinstance(
            traces, numbers.Integral) or traces < 1):
        raise UsageError(f"keyword argument 'traces': expected an integer >= 1 or a Traces, "
                         f"got {traces!r}", key="traces")
    if method not in METHODS:
        raise UsageError(f"keyword argument 'method': expected one of {', '.join(METHODS)}, "
                         f"got {method!r}{did_you_mean(str(method), METHODS)}", key="method")
    if not isinstance(out, (str, Path)):
        raise UsageError(f"keyword argument 'out': expected a file path, got "
                         f"{type(out).__name__}", key="out")
    _keyed(check_output, "out", out, "keyword argument 'out'")
    spec = model_spec(model)
    if axes is not None and not isinstance(axes, str):
        if not isinstance(axes, (tuple, list)) or len(axes) != 2:
            raise UsageError(f"keyword argument 'axes': expected 'a,b' or a pair of state "
                             f"names or indices, got {axes!r}", key="axes")
        axes = ",".join(str(a) for a in axes)
    dims = _keyed(parse_axes, "axes", spec.states, axes, "keyword argument 'axes'")
    cert = certificate if certificate is None or isinstance(certificate, Certificate) \
        else Certificate.load(certificate)
    if isinstance(traces, Traces):
        if traces.states.ndim != 3 or traces.states.shape[1] != spec.n_states:
            raise UsageError(f"keyword argument 'traces': these traces have "
                             f"{traces.states.shape[1:2]} states, the model {spec.n_states}",
                             key="traces")
    else:
        traces = int(traces)
    if cert is not None and not check_pairing(spec, cert):
        log.warning("the certificate was made for a different version of %s (sha256 "
                    "differs)", spec.path)
    return plot_certificate(spec, cert, out, seed, method, dims, traces, title)
