"""What the CLI reports about a model and a certificate, as data and text (no printing).

:func:`model_summary` and :func:`summary_lines` are ``check-model``'s report (JSON and
text), :func:`error_list` the errors of a ``ModelFileError`` as JSON objects;
:func:`plain_words` says what a certified run proved, and what that rests on.
"""

from __future__ import annotations

from pathlib import Path

from .errors import ModelFileErrors, SymbarrierError


def error_list(err: SymbarrierError) -> list[dict]:
    """The errors of ``err`` as JSON objects: ``file``, ``line``, ``key``, ``message``."""
    items = err.errors if isinstance(err, ModelFileErrors) else [err]
    return [{"file": getattr(e, "file", None), "line": getattr(e, "line", None),
             "key": getattr(e, "key", None), "message": getattr(e, "detail", str(e))}
            for e in items]


def model_summary(path) -> dict:
    """What check-model reports about a model file, as plain data (numbers as floats)."""
    from dataclasses import asdict

    from .graph.instructions import read
    from .system.closed_loop import build_closed_loop
    from .template.basis import build_template
    from .model.loader import load_model
    spec = load_model(path)
    loop = build_closed_loop(spec)
    template = build_template(spec, loop)   # reads a template file, checks a custom basis
    c = spec.controller
    controller: dict = {"kind": c.kind}
    if c.network is not None:
        net = c.network
        controller.update(file=str(net.source), sizes=[len(net.inputs)] + [
            int(L.bias.size) for L in net.layers], activations=[L.activation for L in net.layers],
            hidden_neurons=int(net.hidden_neurons), parameters=int(net.parameter_count))
    elif c.expressions:
        controller["expressions"] = dict(c.expressions)
    facts, problem, code = set_facts(spec)
    return {
        "model": spec.name, "path": spec.path, "sha256": spec.sha256,
        "description": spec.description.strip(), "states": list(spec.states),
        "inputs": list(spec.inputs), "parameters": {k: float(v) for k, v in spec.parameters},
        "dynamics": dict(zip(spec.states, spec.dynamics)), "outputs": list(spec.outputs),
        "controller": controller,
        "sets": {"initial": spec.initial.describe(spec.states),
                 "unsafe": spec.unsafe.describe(spec.states),
                 "domain": {s: [float(a), float(b)] for s, a, b in
                            zip(spec.states, spec.domain.lo, spec.domain.hi)}},
        "closed_loop_nodes": len(read(loop.f).nodes),
        "synthesis": asdict(spec.synthesis),
        "template": {"name": template.name, "size": int(template.size)},
        "set_facts": facts, "exit_code": code, "problem": problem}


def summary_lines(m: dict) -> list[str]:
    """The text form of :func:`model_summary` (without the final OK line)."""
    syn, c = m["synthesis"], m["controller"]
    lines = [f"model       {m['model']}  ({m['path']})", f"description {m['description']}",
             f"states      {', '.join(m['states'])}",
             f"inputs      {', '.join(m['inputs']) or '(none: autonomous)'}",
             "parameters  " + (", ".join(f"{k}={v:.6g}" for k, v in m["parameters"].items())
                               or "-")]
    lines += [f"  d{s}/dt = {text}" for s, text in m["dynamics"].items()]
    if c["kind"] == "network":
        lines.append(f"controller  network {Path(c['file']).name}: "
                     f"{' -> '.join(map(str, c['sizes']))} ({c['hidden_neurons']} hidden "
                     f"neurons, {c['parameters']} parameters; activations "
                     f"{', '.join(c['activations'])})")
    elif c["kind"] == "expression":
        lines.append("controller  " + "; ".join(f"{u} = {e}"
                                                for u, e in c["expressions"].items()))
    else:
        lines.append("controller  none")
    domain = " x ".join(f"{s} in [{a:.6g}, {b:.6g}]" for s, (a, b) in m["sets"]["domain"].items())
    lines += [f"initial     {m['sets']['initial']}", f"unsafe      {m['sets']['unsafe']}",
              f"domain      box {domain}",
              f"closed loop {m['closed_loop_nodes']} SSA nodes in the expanded graph",
              f"synthesis   template={syn['template']} verifier={syn['verifier']}"
              f" gamma={syn['gamma']:g} lie_region={syn['lie_region']}"
              f" seed_traces={syn['seed_traces']} horizon={syn['horizon']:g}"
              f" max_iterations={syn['max_iterations']}",
              f"template    {m['template']['name']}: {m['template']['size']} basis functions"]
    return lines + [f"{k}: {v}" for k, v in m["set_facts"].items()]


def set_facts(spec) -> tuple[dict[str, str], str, int]:
    """The two proved set facts for check-model: ``(facts, problem, exit code)``; code 2
    when ``X0`` pokes out of the domain or meets ``U`` (a real point is named), 1 when a
    proof is undecided (the model cannot be certified as it stands), 0 when both hold."""
    from .system.relations import VIOLATED, inside_domain, meets_unsafe
    inside = inside_domain(spec.initial, spec.domain)
    facts = {"X0 inside domain": "proved" if inside.proved else
             f"{inside.status.upper()}: {inside.message}"}
    if inside.status == VIOLATED:
        return facts, inside.message + "; the initial set must lie inside the domain box", 2
    meet = meets_unsafe(spec.initial, spec.unsafe, spec.domain)
    facts["X0 ∩ U"] = ("empty (proved)" if meet.proved else
                       f"{meet.status.upper()}: {meet.message}")
    if meet.status == VIOLATED:
        return facts, meet.message + "; the initial and unsafe sets must be disjoint", 2
    if not (inside.proved and meet.proved):
        return facts, "the set facts above could not be proved", 1
    return facts, "", 0


def jump_ops(spec) -> list[str]:
    """The operations of the closed loop ``f`` that can jump (``smooth = "jump"`` in the op
    table, :mod:`symbarrier.graph.ops`), sorted; ``[]``: ``f`` is continuous."""
    from .graph.instructions import read
    from .graph.ops import op_info
    from .system.closed_loop import build_closed_loop
    nodes = read(build_closed_loop(spec).f).nodes
    return sorted({op_info(n.code).name for n in nodes
                   if n.kind == "op" and not op_info(n.code).continuous})


#: what each proved condition says, in words (keys of ``certificate.conditions``)
CONDITION_WORDS = {
    "initial": "W < l at every point of X0",
    "unsafe": "W > l at every point of U inside the domain",
    "faces": "W > l on the faces (the boundary) of the domain box",
}


def plain_words(cert, spec, jumps: list[str] | None = None) -> list[str]:
    """What a certified run proved, in words, and what that rests on (lines to print).

    The claim: every trajectory from ``X0`` stays in ``{W <= l} ∩ domain``, which does not
    meet ``U``.  ``jumps`` are the closed loop's operations that can jump (:func:`jump_ops`).
    """
    where = ("on the level set {W = l} inside domain \\ (X0 ∪ U)"
             if cert.lie_region == "level_set" else "on all of domain \\ (X0 ∪ U)")
    said = dict(CONDITION_WORDS, lie=f"dW/dt = grad W · f < -gamma {where}")
    if "faces" not in cert.conditions:
        said["unsafe"] += " (here: on the faces of the domain box, which are in U)"
    sets = [("X0", spec.initial), ("U", spec.unsafe), ("domain", spec.domain)]
    lines = ["In words: every trajectory that starts in X0 stays in {W <= l} ∩ domain,",
             "  which does not meet U: no trajectory from X0 ever reaches U, for all t >= 0.",
             *(f"  {name:<7s} {s.describe(spec.states)}" for name, s in sets),
             f"  W(x) = {cert.generator.expression}",
             f"  l = {cert.level!r}, and B(x) = W(x) - l is the barrier: B < 0 on X0, B > 0 on "
             "U ∩ domain,",
             "  and every trajectory from X0 keeps B(x) <= 0 (B <= 0 is the safe side).",
             "Proved, each at every point (not only at samples):"]
    lines += [f"  {name:<8s} {said.get(name, name)}" for name in cert.conditions]
    lines += ["Assumptions:",
              f"  - the system is the model {Path(spec.path).name} as written: dx/dt = f(x) = "
              "f_p(x, h(g(x)))",
              "    with its dynamics, parameters and controller (the certificate records a "
              "sha256 of the",
              "    model file and of the network file it names, if any);"]
    if jumps:
        lines += [f"  - NOT CHECKED: the closed loop uses operations that can jump "
                  f"({', '.join(jumps)}); the",
                  "    argument assumes trajectories are ordinary solutions of dx/dt = f(x), "
                  "which a jump can break;"]
    elif jumps is not None:
        lines += ["  - continuous feedback: no operation of f can jump (checked against the op "
                  "table), so",
                  "    trajectories are the ordinary solutions of dx/dt = f(x);"]
    lines += ["  - the domain box: every proof covers the box only; trajectories from X0 are "
              "shown never",
              "    to leave it, so the part of U outside the box is never reached either;",
              f"  - gamma = {cert.gamma:g}: the Lie condition is proved with this margin; with "
              f"lie region {cert.lie_region}",
              f"    it is checked {where}."]
    return lines
