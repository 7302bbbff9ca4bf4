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
    s.set_defaults(func=run_solve_smt2)

    s = subparsers.add_parser("backends", help="list the verifier backends and their status")
    s.set_defaults(func=run_backends)


def run_export_smt2(args: argparse.Namespace) -> int:
    from ..certificate import Certificate
    from ..model.loader import load_model
    from .dialects import CVC5, DREAL
    from .printer import export_certificate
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
    from ..model.spec import VerifierBudget
    from ..verifiers.registry import get_verifier
    from ..verifiers.smt2_solve import dreal_file_answer, solve_smt2_text
    try:
        text = Path(args.file).read_text()
    except OSError as err:
        raise ModelFileError(f"cannot read the SMT-LIB file: {err.strerror or err}",
                             file=args.file) from err
    if not (args.delta > 0):
        raise UsageError(f"--delta must be positive, got {args.delta}", key="delta")
    verifier = get_verifier(args.verifier)
    if verifier.name == "dreal":                 # dReal reads the file itself
        answer = dreal_file_answer(verifier, args.file, text, args.delta, args.seconds)
        print(answer)
        return 0 if answer == "unsat" else 1
    from .printer import NUMERAL_LIMIT, numerals_beyond
    big = numerals_beyond(text)
    if big:
        print(f"{PROG} solve-smt2: warning: {args.file} has {len(big)} numeral(s) above "
              f"2^53 = {NUMERAL_LIMIT} (e.g. {big[0]}), which dReal refuses to read",
              file=sys.stderr)
    try:
        answer, result = solve_smt2_text(text, args.delta, verifier=verifier,
                                         budget=VerifierBudget(seconds=args.seconds))
    except ModelFileError as err:              # the reader's errors do not name the file
        if err.file is not None:
            raise
        raise ModelFileError(str(err), file=args.file) from err
    except RecursionError as err:
        raise ModelFileError("the formulas are nested too deeply", file=args.file) from err
    print(answer)
    return 0 if result.proved else 1


def run_backends(args: argparse.Namespace) -> int:
    from ..verifiers.registry import backend_table
    rows = backend_table()
    width = max(len(name) for name, _, _ in rows)
    for name, ok, reason in rows:
        print(f"{name:<{width}}  {'available' if ok else 'unavailable':<11}  {reason}")
    return 0
