"""Subcommands ``export-smt2``, ``solve-smt2`` and ``backends`` (added by :func:`register`).

Exit codes: ``0`` ok (``unsat`` for solve-smt2), ``1`` not unsat / not proved, ``2`` bad input
(one-line message, no traceback), ``3`` requested backend unavailable.  The commands raise;
:mod:`symbarrier.exitcodes` maps the errors to codes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import CertificateError, ModelFileError, UsageError
from ..options import VerifierBudget

PROG = "symbarrier"


def register(subparsers) -> None:
    """Add the three subcommands to an ``argparse`` subparsers object."""
    s = subparsers.add_parser(
        "export-smt2", help="write the certificate's conditions as dReal .smt2 files",
        description="Rebuild the queries of a certificate from its model and write "
                    "lie.smt2, initial.smt2, unsafe.smt2 (and faces.smt2) into DIR; each is "
                    "expected to be unsat.")
    s.add_argument("model", help="the model file (YAML, 'symbarrier: 1')")
    s.add_argument("certificate", metavar="CERT.json",
                   help="the certificate file written by verify --certificate")
    s.add_argument("--out", required=True, metavar="DIR",
                   help="directory to write the .smt2 files into (created if needed)")
    s.add_argument("--dialect", choices=("dreal", "cvc5"), default="dreal",
                   help="SMT-LIB dialect; cvc5 uses its transcendental logic "
                        "(default: %(default)s)")
    s.set_defaults(func=run_export_smt2)

    s = subparsers.add_parser(
        "solve-smt2", help="answer an .smt2 file (unsat / delta-sat / unknown)",
        description="Read an SMT-LIB2 file (the exported dialect or plain dReal benchmarks) "
                    "and answer it in dReal's format with a verifier.")
    s.add_argument("file", metavar="FILE.smt2", help="the SMT-LIB2 file to answer")
    s.add_argument("--delta", type=float, default=1e-3,
                   help="precision: the narrowest box left undecided, as dReal's --precision "
                        "(default: %(default)s)")
    s.add_argument("--verifier", default="interval",
                   help="interval (built in), dreal or cvc5 (default: %(default)s)")
    s.add_argument("--seconds", type=float, default=120.0,
                   help="time budget per query in seconds (default: %(default)s)")
    s.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="box budget of each case of the script (interval verifier; default "
                        f"{VerifierBudget().max_boxes}, as verify)")
    s.add_argument("--json", action="store_true",
                   help="print the answer, its reason and meaning as one JSON object "
                        "(default: dReal's text format and a '; ' line in words)")
    s.set_defaults(func=run_solve_smt2)

    s = subparsers.add_parser("backends", help="list the verifier backends and their status")
    s.add_argument("--json", action="store_true",
                   help="print the table as a JSON list (default: text)")
    s.set_defaults(func=run_backends)


def run_export_smt2(args: argparse.Namespace) -> int:
    from ..certificate import Certificate
    from ..model.loader import load_model
    from ..outpaths import check_output_dir
    from .dialects import CVC5, DREAL
    from .printer import export_certificate
    check_output_dir(args.out, "--out")
    spec = load_model(args.model)
    cert = Certificate.load(args.certificate)
    if cert.generator is None or cert.level is None:
        raise CertificateError(f"the certificate has status {cert.status!r} and no "
                               "generator/level: nothing to export", file=args.certificate)
    from ..conditions.from_certificate import check_pairing
    if not check_pairing(spec, cert):     # another model: CertificateError (exit 2)
        print(f"{PROG} export-smt2: warning: the certificate was made for a different "
              f"version of {args.model} (sha256 differs)", file=sys.stderr)
    dialect = DREAL
    if args.dialect == "cvc5":
        dialect = CVC5
    paths = export_certificate(spec, cert, args.out, certificate_path=args.certificate,
                               dialect=dialect)
    for p in paths:
        print(p)
    return 0


def run_solve_smt2(args: argparse.Namespace) -> int:
    from ..verifiers.registry import get_verifier
    from ..verifiers.smt2_solve import MEANINGS, dreal_file_answer, explain, solve_smt2_text
    try:
        text = Path(args.file).read_text()
    except OSError as err:
        raise ModelFileError(f"cannot read the SMT-LIB file: {err.strerror or err}",
                             file=args.file) from err
    if not (args.delta > 0):
        raise UsageError(f"--delta must be positive, got {args.delta}", key="delta")
    if not (args.seconds > 0):
        raise UsageError(f"--seconds must be positive, got {args.seconds}", key="seconds")
    if args.max_boxes is not None and args.max_boxes < 1:
        raise UsageError(f"--max-boxes must be >= 1, got {args.max_boxes}", key="max-boxes")
    verifier = get_verifier(args.verifier)
    if verifier.name == "dreal":                 # dReal reads the file itself
        if args.max_boxes is not None:
            raise UsageError("--max-boxes: dReal has no box budget; limit it with --seconds",
                             key="max-boxes")
        answer = dreal_file_answer(verifier, args.file, text, args.delta, args.seconds)
        outcome = answer.split()[0]
        info = {"outcome": outcome, "reason": {"unsat": "proved", "delta-sat":
                                               "delta_box_undecided"}.get(outcome, "time_limit"),
                "meaning": MEANINGS[outcome],
                "detail": "" if outcome != "unknown" else
                f"dReal gave no answer within {args.seconds:g} s (raise --seconds)"}
        _print_answer(args, answer, info, {"verifier": "dreal"})
        return 0 if answer == "unsat" else 1
    from .printer import NUMERAL_LIMIT, numerals_beyond
    big = numerals_beyond(text)
    if big:
        print(f"{PROG} solve-smt2: warning: {args.file} has {len(big)} numeral(s) above "
              f"2^53 = {NUMERAL_LIMIT} (e.g. {big[0]}), which dReal refuses to read",
              file=sys.stderr)
    budget = VerifierBudget(seconds=args.seconds, **({} if args.max_boxes is None else
                                                      {"max_boxes": args.max_boxes}))
    try:
        answer, result = solve_smt2_text(text, args.delta, verifier=verifier, budget=budget)
    except ModelFileError as err:              # the reader's errors do not name the file
        if err.file is not None:
            raise
        raise ModelFileError(str(err), file=args.file) from err
    except RecursionError as err:
        raise ModelFileError("the formulas are nested too deeply", file=args.file) from err
    info = explain(result, budget.max_boxes, budget.seconds)
    extra = {"verifier": result.verifier or verifier.name, "boxes": int(result.boxes),
             "seconds": round(float(result.seconds), 6), "max_boxes": budget.max_boxes}
    if result.box is not None:
        extra["box"] = [[float(a), float(b)] for a, b in zip(*result.box)]
    if info["outcome"] == "sat" and len(result.counterexamples):
        extra["point"] = [float(v) for v in result.counterexamples[0]]
    _print_answer(args, answer, info, extra)
    return 0 if result.proved else 1


def _print_answer(args: argparse.Namespace, answer: str, info: dict, extra: dict) -> None:
    """dReal's answer and a ``; outcome: meaning (detail)`` line, or one JSON object."""
    if args.json:
        import json
        print(json.dumps({"file": args.file, "answer": answer, **info, "delta": args.delta,
                          **extra}))
        return
    print(answer)
    detail = f" ({info['detail']})" if info.get("detail") else ""
    point = ""
    if "point" in extra:
        point = " at the point " + ", ".join(f"{n} = {v!r}" for n, v in zip(
            [line.split(" : ")[0] for line in answer.splitlines()[1:]], extra["point"]))
    print(f"; {info['outcome']}: {info['meaning']}{point}{detail}")


def run_backends(args: argparse.Namespace) -> int:
    from ..verifiers.registry import backend_table
    rows = backend_table()
    if args.json:
        import json
        print(json.dumps([{"name": name, "available": ok, "detail": reason}
                          for name, ok, reason in rows]))
        return 0
    width = max(len(name) for name, _, _ in rows)
    for name, ok, reason in rows:
        print(f"{name:<{width}}  {'available' if ok else 'unavailable':<11}  {reason}")
    return 0
