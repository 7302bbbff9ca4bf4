"""The exit codes of every ``symbarrier`` command, and the one map from errors to them.

Commands return ``SUCCESS`` or ``NOT_CERTIFIED`` and *raise* on bad input; only
:func:`run_command` (used by ``symbarrier.cli.main`` and the stand-alone entry points of the
plug-in command modules) turns an exception into a code and a message on stderr.

=====  ==============================================================================
code   meaning
=====  ==============================================================================
0      success / certified safe (``recheck``: every condition re-proved)
1      ran but not certified, or a batch job failed; ``recheck``: a counterexample (a
       point that violates a condition), or an unsafe certificate's witness numerically
       confirmed (two integrators agree; a numerical argument, not a proof)
2      bad input or usage: every :class:`~symbarrier.errors.SymbarrierError` not listed
       below (ModelFileError, CertificateError, ExpressionError, UsageError,
       SamplingError, ...) and ``OSError`` (a file that cannot be read or written)
3      the requested backend is unavailable (:class:`BackendUnavailableError`)
4      falsified: a trajectory from X0 reaches U, numerically confirmed (two integrators
       agree, :mod:`symbarrier.witness`; a numerical argument, not a proof: the vector
       field is evaluated in floating point)
       (``verify``, also with ``--json``; the certificate has ``"status": "unsafe"`` and a
       ``witness``); ``batch``: every job ran and some job is unsafe
5      undecided within the budget (``recheck``): neither re-proved nor a counterexample;
       the message names the flag to raise (``--max-boxes``, ``--seconds``)
70     internal error: any other exception is a bug in symbarrier.  It is never passed
       off as bad input: the traceback is printed, with a line asking to report it
       (70 is ``EX_SOFTWARE`` of BSD ``sysexits.h``)
130    interrupted (Ctrl-C)
=====  ==============================================================================

A bare ``ValueError`` (from numpy, say) is an internal error: our own user errors subclass
``ValueError`` *and* :class:`SymbarrierError`, and only the latter is matched here.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable
from typing import TextIO

from .errors import BackendUnavailableError, ExecutionError, SymbarrierError

SUCCESS = 0
NOT_CERTIFIED = 1
BAD_INPUT = 2
BACKEND_UNAVAILABLE = 3
FALSIFIED = 4            # a trajectory from X0 reaches U (confirmed witness)
UNDECIDED = 5            # recheck: undecided within its budget
INTERNAL_ERROR = 70
INTERRUPTED = 130

#: (exception class, exit code); the first row whose class matches wins, so subclasses
#: come before their bases.  Anything not matched is an internal error.
EXIT_CODES: tuple[tuple[type[BaseException], int], ...] = (
    (KeyboardInterrupt, INTERRUPTED),
    (BackendUnavailableError, BACKEND_UNAVAILABLE),
    (ExecutionError, NOT_CERTIFIED),
    (SymbarrierError, BAD_INPUT),
    (OSError, BAD_INPUT),
)


def exit_code(err: BaseException) -> int:
    """The exit code of the command that raised ``err`` (``INTERNAL_ERROR`` when unlisted)."""
    for cls, code in EXIT_CODES:
        if isinstance(err, cls):
            return code
    return INTERNAL_ERROR


def error_message(err: BaseException) -> str:
    """The message for the user: the error's own text; for ``OSError`` the file and the
    reason (``results.jsonl: Permission denied``) instead of ``[Errno 13] ...``."""
    if isinstance(err, OSError) and not isinstance(err, SymbarrierError) and err.strerror:
        names = [str(n) for n in (err.filename, err.filename2) if n is not None]
        return f"{' -> '.join(names)}: {err.strerror}" if names else err.strerror
    return str(err).strip() or type(err).__name__


def error_json(err: BaseException, code: int) -> dict:
    """The error as the one JSON object a ``--json`` command prints on stdout:
    ``{"ok": false, "exit_code", "error": {"file", "line", "key", "message"}}``, and
    ``errors`` (the same fields for each) when ``err`` lists several."""
    def fields(e: BaseException) -> dict:
        message = error_message(e) if code != INTERNAL_ERROR else \
            f"internal error ({type(e).__name__}): {e}"
        return {"file": getattr(e, "file", None), "line": getattr(e, "line", None),
                "key": getattr(e, "key", None),
                "message": getattr(e, "detail", None) or message}
    out = {"ok": False, "exit_code": code, "error": fields(err)}
    if getattr(err, "errors", None):
        out["errors"] = [fields(e) for e in err.errors]
    return out


def run_command(func: Callable[[], int | None], prog: str = "symbarrier",
                stderr: TextIO | None = None, json_out: TextIO | None = None) -> int:
    """Run ``func()`` and return its exit code; an exception becomes the code of
    :func:`exit_code` and a message on ``stderr`` prefixed with ``prog`` (the command name,
    such as ``symbarrier verify``).  User errors get their message, internal errors the
    traceback.  With ``json_out`` (a ``--json`` command's stdout) the error is also written
    there as one JSON line (:func:`error_json`)."""
    try:
        return int(func() or 0)
    except BaseException as err:      # noqa: BLE001  (SystemExit is re-raised below)
        if isinstance(err, SystemExit):
            raise
        code = exit_code(err)
        if json_out is not None:
            import json
            print(json.dumps(error_json(err, code), default=str), file=json_out, flush=True)
        stream = stderr if stderr is not None else sys.stderr
        if code == INTERRUPTED:
            print(f"{prog}: interrupted", file=stream)
        elif code == INTERNAL_ERROR:
            traceback.print_exception(err, file=stream)
            print(f"{prog}: internal error ({type(err).__name__}): this is a bug in "
                  "symbarrier; please report it with the traceback above", file=stream)
        else:
            print(f"{prog}: error: {error_message(err)}", file=stream)
        return code
