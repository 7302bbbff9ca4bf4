"""The ``symbarrier`` command.  The only module that configures logging.

Exit codes (the one map is :mod:`symbarrier.exitcodes`): 0 success / certified safe, 1 ran
but not certified (recheck: a real counterexample), 2 bad input or usage, 3 requested backend
unavailable, 4 unsafe (verify: a confirmed witness), 5 undecided (recheck), 70 internal
error (a bug: the traceback is printed), 130 interrupted.  Commands
raise on bad input; only :func:`main` turns an exception into a code.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import os
import sys
from pathlib import Path

from .errors import ModelFileError, UsageError
from .exitcodes import run_command

#: modules that add their own subcommands with ``register(subparsers)``
PLUGIN_COMMANDS = ("symbarrier.export.cli", "symbarrier.train.cli", "symbarrier.batch.cli")


def _load_model(path):
    from .model.loader import load_model
    return load_model(path)


def cmd_check_model(args) -> int:
    from .graph.instructions import read
    from .system.closed_loop import build_closed_loop
    spec = _load_model(args.model)
    from .template.basis import build_template
    loop = build_closed_loop(spec)
    n_instr = len(read(loop.f).nodes)
    template = build_template(spec, loop)   # reads a template file, checks a custom basis
    lines = [f"model       {spec.name}  ({spec.path})", f"description {spec.description}",
             f"states      {', '.join(spec.states)}",
             f"inputs      {', '.join(spec.inputs) or '(none: autonomous)'}",
             "parameters  " + (", ".join(f"{k}={v:.6g}" for k, v in spec.parameters) or "-")]
    for s, text in zip(spec.states, spec.dynamics):
        lines.append(f"  d{s}/dt = {text}")
    c = spec.controller
    if c.network is not None:
        net = c.network
        sizes = " -> ".join([str(len(net.inputs))] + [str(L.bias.size) for L in net.layers])
        acts = ", ".join(L.activation for L in net.layers)
        lines.append(f"controller  network {Path(net.source).name}: {sizes} "
                     f"({net.hidden_neurons} hidden neurons, {net.parameter_count} parameters; "
                     f"activations {acts})")
    elif c.expressions:
        lines.append("controller  " + "; ".join(f"{u} = {e}" for u, e in c.expressions))
    else:
        lines.append("controller  none")
    lines += [f"initial     {spec.initial.describe(spec.states)}",
              f"unsafe      {spec.unsafe.describe(spec.states)}",
              f"domain      {spec.domain.describe(spec.states)}",
              f"closed loop {n_instr} SSA nodes in the expanded graph",
              f"synthesis   template={spec.synthesis.template} verifier={spec.synthesis.verifier}"
              f" gamma={spec.synthesis.gamma:g} lie_region={spec.synthesis.lie_region}"
              f" seed_traces={spec.synthesis.seed_traces} horizon={spec.synthesis.horizon:g}"
              f" max_iterations={spec.synthesis.max_iterations}",
              f"template    {template.name}: {template.size} basis functions", "OK"]
    facts, problem, code = _set_facts(spec)
    lines[-1:-1] = facts
    if code:
        print("\n".join(lines[:-1]))
        if code == 2:
            raise ModelFileError(problem, file=spec.path, key="sets.initial")
        print(f"NOT OK: {problem}")
        return code
    print("\n".join(lines))
    return 0


def _set_facts(spec) -> tuple[list[str], str, int]:
    """The two proved set facts for check-model: ``(lines, problem, exit code)``; code 2
    when ``X0`` pokes out of the domain or meets ``U`` (a real point is named), 1 when a
    proof is undecided (the model cannot be certified as it stands), 0 when both hold."""
    from .system.relations import VIOLATED, inside_domain, meets_unsafe
    inside = inside_domain(spec.initial, spec.domain)
    lines = ["X0 inside domain: " + ("proved" if inside.proved else
                                     f"{inside.status.upper()}: {inside.message}")]
    if inside.status == VIOLATED:
        return lines, inside.message + "; the initial set must lie inside the domain box", 2
    meet = meets_unsafe(spec.initial, spec.unsafe, spec.domain)
    lines.append("X0 ∩ U: " + ("empty (proved)" if meet.proved else
                               f"{meet.status.upper()}: {meet.message}"))
    if meet.status == VIOLATED:
        return lines, meet.message + "; the initial and unsafe sets must be disjoint", 2
    if not (inside.proved and meet.proved):
        return lines, "the set facts above could not be proved", 1
    return lines, "", 0


def cmd_simulate(args) -> int:
    import numpy as np

    from .simulate import simulate
    from .synth.samplers import seed_states
    from .system.closed_loop import build_closed_loop
    spec = _load_model(args.model)
    if args.traces < 1 or args.horizon <= 0 or args.time_step <= 0:
        raise UsageError("--traces must be >= 1, --horizon and --time-step > 0")
    loop = build_closed_loop(spec)
    x0 = seed_states(spec, args.traces, np.random.default_rng(args.seed))
    tr = simulate(loop, x0, args.horizon, args.time_step, args.method)
    D = spec.domain
    left, escaped, failed = tr.left_box(D.lo, D.hi), tr.escaped(), tr.failures
    final = tr.states[~escaped, :, -1]
    print(f"simulated {len(x0)} traces of {spec.name} for {args.horizon:g} s "
          f"({len(tr.timepts)} time points, {tr.method})")
    if len(final):
        norm = np.linalg.norm(final, axis=1)
        print(f"Euclidean norm of the final state over the {len(final)} traces that stayed "
              f"finite: median {np.median(norm):.4g}, max {np.max(norm):.4g}")
    print(f"{int(left.sum())} of {len(x0)} traces left the domain; {int(escaped.sum())} "
          f"escaped (non-finite, |state| > 1e12 or integration failed: {int(failed.sum())}), "
          "kept up to the escape, NaN after")
    if args.out:
        tr.save(args.out)
        print(f"traces written to {args.out}")
    if args.plot:
        from .plot import plot_phase
        print(f"plot written to {plot_phase(spec, tr, args.plot)}")
    return 0


def _overrides(pairs: list[str] | None) -> dict:
    """``--set KEY=VALUE`` pairs as a mapping (values read as YAML; numbers written as text,
    such as ``1e-6``, are parsed by the options validator).  ``KEY.SUB=VALUE`` sets one key of
    a nested option: ``--set verifier_budget.seconds=30``."""
    import yaml
    out: dict = {}
    for p in pairs or []:
        if "=" not in p:
            raise UsageError(f"--set expects KEY=VALUE, got '{p}'")
        k, v = (part.strip() for part in p.split("=", 1))
        try:
            value = yaml.safe_load(v) if v else v
        except yaml.YAMLError as err:
            raise UsageError(f"--set {k}: cannot read '{v}': {str(err).splitlines()[0]}",
                             key=k) from err
        head, _, sub = k.partition(".")
        if not head:
            raise UsageError(f"--set expects KEY=VALUE, got '{p}'")
        if sub:
            nested = out.setdefault(head, {})
            if not isinstance(nested, dict):
                raise UsageError(f"--set {k}: '{head}' is also set as a whole", key=k)
            if sub in nested:
                raise UsageError(f"--set {k} is given twice", key=k)
            nested[sub] = value
        else:
            if head in out:
                raise UsageError(f"--set {head} is given twice", key=head)
            out[head] = value
    return out


class _Flag:
    """Errors about a command-line flag (an options source for the validator)."""

    def __init__(self, flag: str) -> None:
        self.flag = flag

    def error(self, message: str, path: tuple = ()):
        return UsageError(f"{self.flag}: {message}", key=self.flag.lstrip("-"))


def _verify_options(spec, args) -> dict:
    """The ``--set`` overrides, checked (exit 2 names ``--set KEY``), and ``--verifier``:
    the flag and ``--set verifier=`` may both be given only when they name the same
    verifier."""
    from .api import synthesis_options
    from .options import validate_options
    from .verifiers.registry import verifier_class
    raw = _overrides(args.set)
    opts = synthesis_options(spec, raw, "cli")
    out = {k: getattr(opts, k) for k in raw}
    if args.verifier is not None:
        flag = validate_options({"verifier": args.verifier}, source=_Flag("--verifier"),
                                base=opts).verifier
        if "verifier" in raw and verifier_class(flag).name != verifier_class(opts.verifier).name:
            raise _Flag("--verifier").error(f"'{args.verifier}' disagrees with --set verifier="
                                            f"{raw['verifier']}; give one of them")
        out["verifier"] = flag
    if args.workers is not None:
        if "workers" in raw and raw["workers"] != args.workers:
            raise _Flag("--workers").error(f"{args.workers} disagrees with --set workers="
                                           f"{raw['workers']}; give one of them")
        out["workers"] = validate_options({"workers": args.workers},
                                          source=_Flag("--workers"), base=opts).workers
    if args.dask and args.scheduler:
        raise _Flag("--dask").error("give --dask (a LocalCluster) or --scheduler ADDRESS, "
                                    "not both")
    if args.dask and args.workers is None and "workers" not in raw:
        from .options import MAX_WORKERS
        out["workers"] = min(max(os.cpu_count() or 1, 1), MAX_WORKERS)
    return out


class ProgressLine:
    """The progress of long verifier queries on stderr: boxes done, volume left, rate.

    On a terminal one line rewritten in place (at most every 0.5 s, after a query has run
    2 s) and cleared when the query ends; forced onto a non-terminal (``--progress``), one
    line every 5 s.  Installed by ``verify`` unless ``--json`` or stderr is not a terminal
    (``--progress`` forces it, ``--no-progress`` turns it off).
    """

    after = 2.0

    def __init__(self, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = 0.5 if self.tty else 5.0
        self.width = 0

    def __call__(self, info) -> None:
        left = "?" if info.left != info.left else f"{100 * info.left:.3g} %"
        text = (f"  {info.query}: {info.boxes:,} boxes, {left} of the region left, "
                f"{info.rate:,.0f} boxes/s" + (f", {info.workers} workers"
                                               if info.workers > 1 else ""))
        if self.tty:
            pad = " " * max(self.width - len(text), 0)
            self.stream.write("\r" + ("" if info.done else text + pad)
                              + ("\r" + " " * self.width + "\r" if info.done else ""))
            self.width = 0 if info.done else len(text)
        else:
            self.stream.write(text + (" (done)" if info.done else "") + "\n")
        self.stream.flush()


def _progress_hook(args):
    """The progress printer ``verify`` installs, or ``None`` (see :class:`ProgressLine`)."""
    if args.progress is False:
        return None
    if args.progress is None and (args.json or not sys.stderr.isatty()):
        return None
    return ProgressLine()


def print_certificate(cert) -> None:
    t = cert.timings
    verdict = ("SAFE: barrier certificate proved" if cert.safe else
               f"UNSAFE ({cert.reason}): a trajectory from X0 reaches U" if
               cert.status == "unsafe" else f"NOT CERTIFIED ({cert.reason})")
    print(f"{Path(cert.model).name}: {verdict}")
    if cert.message:
        print(f"  {cert.message}")
    w = cert.witness
    if w is not None:
        print(f"  witness: x(0) = {list(w.initial)} in X0, x({w.time!r}) = {list(w.point)} "
              f"in U ({len(w.times)} trajectory points, {w.integrator})")
    if cert.generator is not None:
        print(f"  W(x) = {cert.generator.expression}")
    if cert.level is not None:
        print(f"  level l = {cert.level!r}   B(x) = W(x) - l")
    print(f"  iterations {cert.iterations}, verifier {cert.verifier}, seed {cert.seed}, "
          f"lie region {cert.lie_region}")
    for name, c in cert.conditions.items():
        extra = f", {c['boxes']} boxes, {c['seconds']:.3f} s" if "boxes" in c else ""
        print(f"  {name:8s} {c['verdict']}{extra}")
    it = max(cert.iterations, 1)
    print(f"  time (s): LP/iter {t['lp_s'] / it:.4f}  query/iter {t['query_s'] / it:.4f}  "
          f"generator {t['generator_s']:.3f}  other {t['other_s']:.3f}  total {t['total_s']:.3f}")


def verify_exit_code(cert) -> int:
    """0 safe, 4 unsafe (a confirmed witness), 1 otherwise (:mod:`symbarrier.exitcodes`)."""
    from .exitcodes import FALSIFIED, NOT_CERTIFIED, SUCCESS
    return SUCCESS if cert.safe else FALSIFIED if cert.status == "unsafe" else NOT_CERTIFIED


def cmd_verify(args) -> int:
    from .api import verify
    spec = _load_model(args.model)
    options = _verify_options(spec, args)
    scheduler = args.scheduler or ("local" if args.dask else None)
    cert = verify(spec, seed=args.seed, certificate=args.certificate,
                  smt2_dir=args.smt2_dir, cover=args.cover, scheduler=scheduler,
                  progress=_progress_hook(args), **options)
    if args.json:
        print(json.dumps(cert.to_dict()))
    else:
        print_certificate(cert)
        if args.certificate:
            print(f"  certificate written to {args.certificate}")
        if args.smt2_dir and cert.safe:
            print(f"  dReal queries written to {args.smt2_dir}/")
    if args.plot:
        _plot_certificate(spec, cert, args.plot, args.seed)
        if not args.json:
            print(f"  plot written to {args.plot}")
    return verify_exit_code(cert)


def _plot_certificate(spec, cert, out, seed, traces=40) -> None:
    import numpy as np

    from .conditions.barrier import w_function
    from .conditions.from_certificate import template_for_certificate
    from .plot import plot_phase
    from .simulate import simulate
    from .synth.samplers import seed_states
    from .system.closed_loop import build_closed_loop
    loop = build_closed_loop(spec)
    x0 = seed_states(spec, traces, np.random.default_rng(seed))
    tr = simulate(loop, x0, spec.synthesis.horizon, spec.synthesis.time_step)
    W = None
    if cert.generator is not None:
        W = w_function(template_for_certificate(spec, loop, cert),
                       np.array(cert.generator.coefficients))
    if cert.witness is not None:          # the falsifying trajectory, drawn as one more trace
        tr = tr.concat(_witness_on_grid(cert.witness, tr))
    title = f"{spec.name}: " + ("safe" if cert.safe else "UNSAFE (witness trajectory drawn)"
                                if cert.witness is not None else "not certified")
    plot_phase(spec, tr, out, w_function=W, level=cert.level, title=title)


def _witness_on_grid(w, tr):
    """The witness trajectory interpolated onto the time grid of ``tr`` (NaN after its end)."""
    import numpy as np
    times, states = np.array(w.times), np.array(w.states)
    S = np.stack([np.interp(tr.timepts, times, states[:, i], right=np.nan)
                  for i in range(states.shape[1])])[None]
    return type(tr)(tr.timepts, S, tr.labels, None, tr.method)


def cmd_plot(args) -> int:
    from .certificate import Certificate
    spec = _load_model(args.model)
    _plot_certificate(spec, Certificate.load(args.certificate), args.out, args.seed)
    print(f"plot written to {args.out}")
    return 0


def cmd_recheck(args) -> int:
    from .api import recheck
    from .certificate import Certificate
    from .exitcodes import NOT_CERTIFIED, SUCCESS, UNDECIDED
    spec = _load_model(args.model)
    cert = Certificate.load(args.certificate)
    report = recheck(spec, cert, max_boxes=args.max_boxes, seconds=args.seconds,
                     progress=_progress_hook(args))
    if args.json:
        print(json.dumps({"model": spec.path, "certificate": args.certificate,
                          **report.to_dict()}))
    else:
        print(report.text())
    return {"proved": SUCCESS, "counterexample": NOT_CERTIFIED}.get(report.outcome, UNDECIDED)


VERIFY_EPILOG = """\
exit codes: 0 safe (a barrier certificate was proved), 1 not certified (a budget ran out or
no certificate was found: nothing is claimed), 2 bad input, 3 backend unavailable,
4 UNSAFE: a trajectory from X0 reaches U (confirmed by a re-integration at rtol 1e-10; the
certificate has "status": "unsafe" and a "witness" with the trajectory); also with --json."""

RECHECK_EPILOG = """\
exit codes: 0 every condition re-proved, 1 a real counterexample (a point that violates a
condition; for an unsafe certificate: its witness re-integrated and confirmed), 2 bad input
(another model's certificate, or this model file edited since), 5 undecided within the
budget (not a counterexample: raise --max-boxes or --seconds)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="symbarrier", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser("check-model", help="validate a model file and print a summary")
    s.add_argument("model")
    s.set_defaults(func=cmd_check_model)
    s = sub.add_parser("simulate", help="simulate random initial states of the closed loop")
    s.add_argument("model")
    s.add_argument("--traces", type=int, default=20)
    s.add_argument("--horizon", type=float, default=10.0)
    s.add_argument("--time-step", type=float, default=0.1)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--method", choices=("cvodes", "rk4"), default="cvodes")
    s.add_argument("--plot", metavar="PNG")
    s.add_argument("--out", metavar="NPZ")
    s.set_defaults(func=cmd_simulate)
    s = sub.add_parser("verify", help="synthesize and prove a barrier certificate",
                       epilog=VERIFY_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("model")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--verifier", default=None)
    s.add_argument("--certificate", metavar="OUT.json")
    s.add_argument("--plot", metavar="PNG")
    s.add_argument("--json", action="store_true", help="print the certificate JSON")
    s.add_argument("--smt2-dir", metavar="DIR", help="also export the dReal queries there")
    s.add_argument("--cover", metavar="NPZ",
                   help="save the proofs' box covers with a bound per box")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a synthesis option, e.g. --set max_iterations=5")
    s.add_argument("--workers", type=int, default=None, metavar="N",
                   help="split each interval query over N processes (synthesis.workers; "
                        "default 1; with --dask: the cores)")
    s.add_argument("--dask", action="store_true",
                   help="run the split queries on a Dask LocalCluster of --workers processes")
    s.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the split queries on this Dask distributed scheduler")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress of long queries on stderr (default: on a terminal and "
                        "not with --json)")
    s.set_defaults(func=cmd_verify)
    s = sub.add_parser("recheck", help="re-prove a certificate with rigorous arb intervals",
                       epilog=RECHECK_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("model")
    s.add_argument("certificate")
    s.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="box budget of each condition (default: 20x the boxes verify used "
                        "for it, at least 200000; 2000000 when the certificate does not "
                        "record them)")
    s.add_argument("--seconds", type=float, default=None,
                   help="time limit of the whole re-check (default: 300x the seconds of the "
                        "certificate's own proofs, at least 60)")
    s.add_argument("--json", action="store_true",
                   help="print the report as one JSON object (default: text)")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress of long conditions on stderr (default: on a terminal and "
                        "not with --json)")
    s.set_defaults(func=cmd_recheck)
    s = sub.add_parser("plot", help="phase portrait with X0, U, traces and the level set")
    s.add_argument("model")
    s.add_argument("certificate")
    s.add_argument("--out", required=True, metavar="PNG")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=cmd_plot)
    for name in PLUGIN_COMMANDS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if not (err.name and name.startswith(err.name)):
                raise
            continue
        module.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    # A reader that closes the pipe early (`symbarrier verify M.yaml | head -1`) is not an
    # error of ours: quiet_pipes() drops the output it no longer wants, with no message, and
    # the command still writes its files (certificate, plot, ...) and returns its own exit
    # code, because our codes carry the verdict (0 proved, 1 not certified).  We do not die
    # by SIGPIPE (status 141) nor exit 1 as the Python signal docs suggest: 1 would claim
    # "not certified" for a proved model.
    from .cli_pipes import quiet_pipes
    with quiet_pipes():
        parser = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                            format="%(levelname)s %(name)s: %(message)s")
        return run_command(lambda: args.func(args), f"symbarrier {args.command}")


if __name__ == "__main__":
    sys.exit(main())
