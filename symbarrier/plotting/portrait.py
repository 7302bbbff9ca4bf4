"""A certificate's phase portrait, shared by the command line (``verify --plot``, ``plot``)
and the API (:func:`symbarrier.plot`): seed trajectories, the sets, ``{W <= l}`` and, for a
falsified run, the witness trajectory."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..model.spec import ModelSpec
from ..simulation import Traces


def witness_pair(cert: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(times, states (T, n))`` of the certificate's witness trajectory, or ``None``.

    The hook for falsified runs: a ``witness`` attribute with ``times`` and ``states``
    (or ``trajectory``) fields, as an object or a mapping."""
    w = getattr(cert, "witness", None)
    if w is None:
        return None
    get = w.get if isinstance(w, dict) else lambda k, d=None: getattr(w, k, d)
    times, states = get("times"), get("states", get("trajectory"))
    if times is None or states is None:
        return None
    return np.asarray(times, float), np.atleast_2d(np.asarray(states, float))


def verdict(cert: Any) -> str:
    """``safe``, ``UNSAFE`` (a confirmed witness) or ``not certified``."""
    return "safe" if cert.safe else "UNSAFE" if getattr(cert, "status", None) == "unsafe" \
        else "not certified"


def plot_certificate(spec: ModelSpec, cert: Any, out: str | Path, seed: int = 0,
                     method: str = "cvodes", dims: tuple[int, int] = (0, 1),
                     traces: int | Traces = 40, title: str | None = None) -> Path:
    """Draw ``cert``'s portrait (``cert`` may be ``None``: the sets and traces only) to
    ``out``: ``traces`` seed trajectories from ``seed`` with the model's horizon and time
    step (``method``), or the given :class:`Traces`; returns the file's path."""
    from ..conditions.barrier import w_function
    from ..conditions.from_certificate import template_for_certificate
    from ..simulation import simulate
    from ..synth.samplers import seed_states
    from ..system.closed_loop import build_closed_loop
    loop = build_closed_loop(spec)
    if not isinstance(traces, Traces):
        x0 = seed_states(spec, traces, np.random.default_rng(seed))
        traces = simulate(loop, x0, spec.synthesis.horizon, spec.synthesis.time_step, method)
    W = level = witness = None
    if cert is not None:
        if cert.generator is not None:
            W = w_function(template_for_certificate(spec, loop, cert),
                           np.array(cert.generator.coefficients))
        level, witness = cert.level, witness_pair(cert)
        if title is None:
            title = f"{spec.name}: {verdict(cert)}"
    from .. import plotting          # looked up at call time (a test may wrap plot_phase)
    return plotting.plot_phase(spec, traces, out, w_function=W, level=level, dims=dims,
                               title=title, witness=witness)
