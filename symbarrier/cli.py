"""The ``symbarrier`` command.  The only module that configures logging.

Exit codes (the one map is :mod:`symbarrier.exitcodes`): 0 success / certified safe, 1 ran
but not certified (recheck: a counterexample), 2 bad input or usage, 3 requested backend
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

from .cli_report import error_list, jump_ops, model_summary, plain_words, summary_lines
from .errors import ModelFileError, SymbarrierError, UsageError
from .exitcodes import run_command

#: modules that add their own subcommands with ``register(subparsers)``
PLUGIN_COMMANDS = ("symbarrier.export.cli", "symbarrier.train.cli", "symbarrier.batch.cli")


def _load_model(path):
    from .model.loader import load_model
    return load_model(path)


def cmd_check_model(args) -> int:
    """Load a model, build its closed loop and template, prove the two set facts; print a
    summary (text, or one JSON object with ``--json``: the summary, or ``errors``)."""
    as_json = getattr(args, "json", False)
    try:
        summary = model_summary(args.model)
    except SymbarrierError as err:
        if as_json:              # the errors as JSON on stdout; the message and code as always
            print(json.dumps({"model": str(args.model), "ok": False,
                              "errors": error_list(err)}))
        raise
    code, problem = summary.pop("exit_code"), summary.pop("problem")
    bad = ModelFileError(problem, file=summary["path"], key="sets.initial") if code == 2 else None
    if as_json:
        summary.update(ok=code == 0, errors=error_list(bad) if bad else [])
        if code == 1:
            summary["problem"] = problem
        print(json.dumps(summary))
    else:
        print("\n".join(summary_lines(summary)))
    if bad is not None:
        raise bad
    if not as_json:
        print(f"NOT OK: {problem}" if code else "OK")
    return code


def cmd_simulate(args) -> int:
    import numpy as np

    from .options import check_run_length
    from .outpaths import check_output_file
    from .simulation import simulate
    from .synth.samplers import seed_states
    from .system.closed_loop import build_closed_loop
    spec = _load_model(args.model)
    check_run_length(args.traces, args.horizon, args.time_step, spec.n_states,
                     {"traces": "--traces", "horizon": "--horizon", "time_step": "--time-step"})
    if args.out is not None:
        check_output_file(args.out, "--out", ".npz")
    dims = _plot_request(spec, args.plot, "--plot", args.axes)
    loop = build_closed_loop(spec)
    x0 = seed_states(spec, args.traces, np.random.default_rng(args.seed))
    tr = simulate(loop, x0, args.horizon, args.time_step, args.method)
    final = tr.states[~tr.escaped(), :, -1]
    norm = np.linalg.norm(final, axis=1)
    if args.out:
        tr.save(args.out)
    plot = None
    if args.plot:
        from .plotting import plot_phase
        plot = str(plot_phase(spec, tr, args.plot, dims=dims))
    if args.json:
        print(json.dumps({
            "model": spec.path, "name": spec.name, "traces": len(x0), "horizon": args.horizon,
            "time_step": args.time_step, "time_points": len(tr.timepts), "method": tr.method,
            "left_domain": int(tr.left_box(spec.domain.lo, spec.domain.hi).sum()),
            "escaped": int(tr.escaped().sum()),
            "final_norm_median": float(np.median(norm)) if len(norm) else None,
            "final_norm_max": float(np.max(norm)) if len(norm) else None,
            "out": args.out, "plot": plot}))
        return 0
    print(f"simulated {len(x0)} trajectories of {spec.name} for {args.horizon:g} s "
          f"({len(tr.timepts)} time points, {tr.method})")
    if len(final):
        print(f"Euclidean norm of the final state over the {len(final)} trajectories that "
              f"stayed finite: median {np.median(norm):.4g}, max {np.max(norm):.4g}")
    print(escape_summary(tr, spec.domain))
    if args.out:
        print(f"trajectories written to {args.out}")
    if plot:
        print(f"plot written to {plot}")
    return 0


def escape_summary(tr, domain) -> str:
    """How many trajectories left the domain box, and how many of them escaped to infinity
    (see :meth:`~symbarrier.simulation.Traces.escaped`), in words."""
    n = len(tr.states)
    left, escaped = int(tr.left_box(domain.lo, domain.hi).sum()), int(tr.escaped().sum())
    text = f"{left} of {n} trajectories left the domain box"
    if not escaped:
        return text + "; none escaped to infinity"
    return (f"{text}; {escaped} of them escaped to infinity before t = {tr.timepts[-1]:g} "
            "(a state grew beyond 1e12 in magnitude or the integrator could not follow it) "
            "and are kept up to that point")


def _plot_request(spec, path, option: str, axes: str | None,
                  method: str | None = None) -> tuple[int, int] | None:
    """The checked ``--axes`` of a plot to ``path`` (``None`` when no plot is asked for),
    before any work: a bad file suffix or state name is exit 2, and so are ``--axes`` or
    ``--method`` (verify's, which only draws) without a plot."""
    if path is None:
        for flag, value in (("--axes", axes), ("--method", method)):
            if value is not None:
                raise UsageError(f"{flag} is only used with {option}", key=flag.lstrip("-"))
        return None
    from .plotting import check_output, parse_axes
    check_output(path, option)
    if len(spec.states) < 2:
        raise UsageError(f"{option}: a phase portrait needs two states; {spec.name} has one "
                         f"({spec.states[0]})", key=option.lstrip("-"))
    return parse_axes(spec.states, axes)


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


def print_certificate(cert, spec=None) -> None:
    """The text summary of ``verify``; with ``spec``, a certified run also gets the
    plain-words block (:func:`plain_words`)."""
    t = cert.timings
    verdict = ("SAFE: barrier certificate proved" if cert.safe else
               f"UNSAFE ({cert.reason}): a trajectory from X0 reaches U, numerically "
               "confirmed (two integrators agree)" if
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
    if cert.safe and spec is not None and cert.generator is not None:
        print("\n".join("  " + line for line in plain_words(cert, spec, jump_ops(spec))))


def verify_exit_code(cert) -> int:
    """0 safe, 4 unsafe (a confirmed witness), 1 otherwise (:mod:`symbarrier.exitcodes`)."""
    from .exitcodes import FALSIFIED, NOT_CERTIFIED, SUCCESS
    return SUCCESS if cert.safe else FALSIFIED if cert.status == "unsafe" else NOT_CERTIFIED


def cmd_verify(args) -> int:
    from .api import verify
    spec = _load_model(args.model)
    dims = _plot_request(spec, args.plot, "--plot", args.axes, args.method)
    from .outpaths import check_distinct, check_output_dir, check_output_file
    check_distinct([(o, o.lstrip("-").replace("-", "_"), v) for o, v in
                    (("--certificate", args.certificate), ("--cover", args.cover),
                     ("--smt2-dir", args.smt2_dir), ("--plot", args.plot))],
                   inputs=(args.model,))
    if args.certificate is not None:
        check_output_file(args.certificate, "--certificate")
    if args.cover is not None:
        check_output_file(args.cover, "--cover", ".npz")
    if args.smt2_dir is not None:
        check_output_dir(args.smt2_dir, "--smt2-dir")
    options = _verify_options(spec, args)
    scheduler = args.scheduler or ("local" if args.dask else None)
    cert = verify(spec, seed=args.seed, certificate=args.certificate,
                  smt2_dir=args.smt2_dir, cover=args.cover, scheduler=scheduler,
                  progress=_progress_hook(args), **options)
    if args.json:
        print(json.dumps(cert.to_dict()))
    else:
        print_certificate(cert, spec)
        if args.certificate:
            print(f"  certificate written to {args.certificate}")
        if args.smt2_dir and cert.safe:
            print(f"  dReal queries written to {args.smt2_dir}/")
    if args.plot:
        _plot_certificate(spec, cert, args.plot, args.seed, args.method or "cvodes", dims)
        if not args.json:
            print(f"  plot written to {args.plot}")
    return verify_exit_code(cert)


def _plot_certificate(spec, cert, out, seed, method="cvodes", dims=(0, 1), traces=40) -> None:
    """The certificate's phase portrait (:func:`symbarrier.plotting.portrait.plot_certificate`:
    seed trajectories, the sets, ``{W <= l}`` and a falsified run's witness)."""
    from .plotting.portrait import plot_certificate
    plot_certificate(spec, cert, out, seed, method, dims, traces)


def _witness_pair(cert):
    """``(times, states (T, n))`` of the certificate's witness, or ``None`` (see
    :func:`symbarrier.plotting.portrait.witness_pair`)."""
    from .plotting.portrait import witness_pair
    return witness_pair(cert)


def cmd_plot(args) -> int:
    from .certificate import Certificate
    from .conditions.from_certificate import require_same_model
    spec = _load_model(args.model)
    dims = _plot_request(spec, args.out, "--out", args.axes)
    cert = Certificate.load(args.certificate)
    require_same_model(spec, cert)      # an edited model or network file: exit 2
    _plot_certificate(spec, cert, args.out, args.seed, args.method or "cvodes", dims)
    print(f"plot written to {args.out}")
    return 0


def _plot_arguments(commands: dict) -> None:
    """``--axes`` of the commands that draw a phase portrait, and ``--method`` of those that
    lack it (``simulate`` has its own)."""
    for name in ("simulate", "verify", "plot"):
        s = commands[name]
        s.add_argument("--axes", metavar="A,B", default=None,
                       help="the two states the plot shows, by name or 0-based index "
                            "(default: the first two); the other states are sliced through a "
                            "point of X0 (the centre of X0 when it lies in X0; the caption "
                            "says which)")
        if name != "simulate":
            s.add_argument("--method", choices=("cvodes", "rk4"), default=None,
                           help="integrator of the plotted trajectories (default: cvodes)")


def cmd_recheck(args) -> int:
    from .api import check_recheck_limits, recheck
    from .certificate import Certificate
    from .exitcodes import NOT_CERTIFIED, SUCCESS, UNDECIDED
    check_recheck_limits(args.seconds, args.max_boxes, args.workers, {
        "seconds": "--seconds", "max_boxes": "--max-boxes", "workers": "--workers"})
    spec = _load_model(args.model)
    cert = Certificate.load(args.certificate)
    report = recheck(spec, cert, max_boxes=args.max_boxes, seconds=args.seconds,
                     progress=_progress_hook(args), workers=args.workers)
    if args.json:
        print(json.dumps({"model": spec.path, "certificate": args.certificate,
                          **report.to_dict()}))
    else:
        print(report.text())
    return {"proved": SUCCESS, "counterexample": NOT_CERTIFIED}.get(report.outcome, UNDECIDED)


VERIFY_EPILOG = """\
exit codes: 0 safe (a barrier certificate was proved), 1 not certified (a budget ran out or
no certificate was found: nothing is claimed), 2 bad input, 3 backend unavailable,
4 UNSAFE: a trajectory from X0 reaches U, numerically confirmed (two integrators agree:
CVODES at rtol 1e-10 and 1e-12; a numerical argument, not a proof: the vector field is
evaluated in floats); the certificate has "status": "unsafe" and a "witness" with the
trajectory; also with --json."""

RECHECK_EPILOG = """\
exit codes: 0 every condition re-proved, 1 a counterexample (a point that violates a
condition; for an unsafe certificate: its witness numerically confirmed (two integrators
agree), a numerical argument, not a proof), 2 bad input (another model's certificate, or
the model file or its network file changed since), 5 undecided within the budget (not a
counterexample: raise --max-boxes or --seconds; an unsafe certificate's witness not
confirmed)."""


DESCRIPTION = """\
Prove that a closed-loop control system (a plant with a controller, for example a neural
network) never reaches an unsafe set: symbarrier finds a barrier certificate from
simulations with a linear program and proves it with a sound interval verifier.

A typical session:
  symbarrier check-model MODEL.yaml                     check the model file
  symbarrier verify MODEL.yaml --certificate CERT.json  find and prove a certificate
  symbarrier recheck MODEL.yaml CERT.json               re-prove it independently
"""

EPILOG = """\
exit codes: 0 certified / success, 1 ran but not certified, 2 bad input or usage,
3 backend unavailable, 4 falsified (a trajectory from X0 reaches U), 5 recheck undecided
within its budget, 70 internal error (a bug), 130 interrupted.  Run 'symbarrier COMMAND --help' for a command's options.
The README explains the terms used in the output (its Glossary) and the file formats
(docs/formats.md).
"""

#: help text of the MODEL argument of every command
MODEL_HELP = "the model file (YAML, 'symbarrier: 1'; see docs/formats.md)"


def _command(sub, name: str, help: str, description: str) -> argparse.ArgumentParser:
    return sub.add_parser(name, help=help, description=description)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="symbarrier", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="more log output on stderr (-v: info, -vv: debug; default: warnings "
                        "only)")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = _command(sub, "check-model", "validate a model file and print a summary",
                 "Read a model file, report every error found in it (up to 20, each with "
                 "file:line, key and fix; exit 2), build its closed loop and template, and "
                 "prove that X0 lies inside the domain and does not meet U.")
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("--json", action="store_true",
                   help="print one JSON object: the model summary, or 'errors' (a list of "
                        "file, line, key, message) with exit code 2")
    s.set_defaults(func=cmd_check_model)
    s = _command(sub, "simulate", "simulate random initial states of the closed loop",
                 "Simulate the closed loop from random initial states of the domain outside "
                 "X0 and U (the seed traces of verify), print a summary, and optionally save "
                 "the traces and a phase-portrait plot.")
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("--traces", type=int, default=20, metavar="N",
                   help="number of random initial states (default: %(default)s)")
    s.add_argument("--horizon", type=float, default=10.0, metavar="T",
                   help="simulated time in seconds (default: %(default)s)")
    s.add_argument("--time-step", type=float, default=0.1, metavar="DT",
                   help="spacing of the saved time points in seconds (default: %(default)s)")
    s.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the random initial states (default: %(default)s)")
    s.add_argument("--method", choices=("cvodes", "rk4"), default="cvodes",
                   help="integrator: cvodes (adaptive, CasADi's CVODES) or rk4 (fixed step) "
                        "(default: %(default)s)")
    s.add_argument("--plot", metavar="PNG",
                   help="also draw the traces with X0, U and the domain into this image "
                        "(default: no plot)")
    s.add_argument("--out", metavar="NPZ",
                   help="also save the traces (times and states) as a numpy .npz file; the "
                        "name must end in .npz (default: not saved)")
    s.add_argument("--json", action="store_true",
                   help="print the summary as one JSON object (counts of traces that left "
                        "the domain or escaped, final-state norms, files written)")
    s.set_defaults(func=cmd_simulate)
    s = sub.add_parser("verify", help="synthesize and prove a barrier certificate",
                       description="Search for a barrier certificate B(x) = W(x) - l of the "
                       "model and prove it, or find a trajectory from X0 into U.  The synthesis "
                       "options come from the model file's 'synthesis:' block, changed with "
                       "--set.", epilog=VERIFY_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the random simulations (default: %(default)s)")
    s.add_argument("--verifier", default=None, metavar="NAME",
                   help="verifier of the proofs: interval, dreal or cvc5 (see 'symbarrier "
                        "backends') (default: the model's synthesis.verifier, else interval)")
    s.add_argument("--certificate", metavar="OUT.json",
                   help="write the certificate (JSON, also when not certified) to this file "
                        "(default: not written)")
    s.add_argument("--plot", metavar="PNG",
                   help="also draw a phase portrait with the certified level set "
                        "(default: no plot)")
    s.add_argument("--json", action="store_true",
                   help="print the certificate JSON instead of the text summary")
    s.add_argument("--smt2-dir", metavar="DIR",
                   help="when certified, also export the proof obligations as dReal .smt2 "
                        "files into DIR (default: not exported)")
    s.add_argument("--cover", metavar="NPZ",
                   help="when certified, save the proofs' box covers with a bound per box "
                        "(default: not saved)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a synthesis option, e.g. --set max_iterations=5 or --set "
                        "verifier_budget.seconds=30; repeat for several (default: the model "
                        "file's values)")
    s.add_argument("--workers", type=int, default=None, metavar="N",
                   help="split each interval query over N processes (synthesis.workers) "
                        "(default: 1; with --dask: the number of cores)")
    s.add_argument("--dask", action="store_true",
                   help="run the split queries on a Dask LocalCluster of --workers processes")
    s.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the split queries on the workers of this Dask scheduler "
                        "(default: none)")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress of long queries on stderr (default: on when stderr is a "
                        "terminal and --json is not given)")
    s.set_defaults(func=cmd_verify)
    s = sub.add_parser("recheck", help="re-prove a certificate with rigorous arb intervals",
                       description="Check a certificate file against its model and prove its "
                       "conditions again from scratch with 128-bit arb ball arithmetic; for an "
                       "unsafe certificate, integrate its witness again.", epilog=RECHECK_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("certificate", metavar="CERT.json",
                   help="the certificate file written by verify --certificate")
    s.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="box budget of each condition (default: 20x the boxes verify used "
                        "for it, at least 200000; 2000000 when the certificate does not "
                        "record them)")
    s.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="time limit of the whole re-check in seconds (default: 300x the "
                        "seconds of the certificate's own proofs, at least 60)")
    s.add_argument("--workers", type=int, default=1, metavar="N",
                   help="split each condition over N local processes (default: 1)")
    s.add_argument("--json", action="store_true",
                   help="print the report as one JSON object (default: text)")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress of long conditions on stderr (default: on when stderr is a "
                        "terminal and --json is not given)")
    s.set_defaults(func=cmd_recheck)
    s = _command(sub, "plot", "phase portrait with X0, U, traces and the level set",
                 "Draw the phase portrait of a certificate: the domain, X0, U, simulated "
                 "traces and the certified level set {W <= l}.")
    s.add_argument("model", help=MODEL_HELP)
    s.add_argument("certificate", metavar="CERT.json",
                   help="the certificate file written by verify --certificate")
    s.add_argument("--out", required=True, metavar="PNG", help="the image file to write")
    s.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the random traces drawn (default: %(default)s)")
    s.set_defaults(func=cmd_plot)
    _plot_arguments(sub.choices)
    for name in PLUGIN_COMMANDS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if not (err.name and name.startswith(err.name)):
                raise
            continue
        module.register(sub)
    return p


#: the thread counts of numpy's BLAS (OpenBLAS, MKL) and OpenMP
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def single_blas_thread() -> None:
    """One BLAS thread, unless the user set the counts: the verifier's products are small
    (a batch of boxes through one layer), and threaded BLAS cost about 3x the CPU per box on
    the 6-state quadrotor's network query on 2 cores (docs/benchmarks.md).  Set before numpy
    is imported; batch and verifier workers inherit it."""
    for key in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(key, "1")


def main(argv: list[str] | None = None) -> int:
    # A reader that closes the pipe early (`symbarrier verify M.yaml | head -1`) is not an
    # error of ours: quiet_pipes() drops the output it no longer wants, with no message, and
    # the command still writes its files (certificate, plot, ...) and returns its own exit
    # code, because our codes carry the verdict (0 proved, 1 not certified).  We do not die
    # by SIGPIPE (status 141) nor exit 1 as the Python signal docs suggest: 1 would claim
    # "not certified" for a proved model.
    from .cli_pipes import quiet_pipes
    single_blas_thread()
    with quiet_pipes():
        parser = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                            format="%(levelname)s %(name)s: %(message)s")
        # --json commands also print an error as JSON on stdout (check-model prints its own)
        as_json = getattr(args, "json", False) and args.command != "check-model"
        return run_command(lambda: args.func(args), f"symbarrier {args.command}",
                           json_out=sys.stdout if as_json else None)


if __name__ == "__main__":
    sys.exit(main())
