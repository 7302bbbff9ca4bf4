"""The one map from errors to exit codes (symbarrier.exitcodes), and that no command module
keeps a mapping of its own."""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import pkgutil
import sys
from pathlib import Path

import pytest

import symbarrier
from symbarrier import cli, errors
from symbarrier.exitcodes import (
    BACKEND_UNAVAILABLE,
    BAD_INPUT,
    EXIT_CODES,
    FALSIFIED,
    INTERNAL_ERROR,
    INTERRUPTED,
    NOT_CERTIFIED,
    UNDECIDED,
    exit_code,
    run_command,
)

ROOT = Path(__file__).resolve().parents[1]

TABLE = [
    (errors.ModelFileError("m"), BAD_INPUT),
    (errors.CertificateError("c"), BAD_INPUT),
    (errors.ExpressionError("e"), BAD_INPUT),
    (errors.UsageError("u"), BAD_INPUT),
    (errors.SamplingError("s"), BAD_INPUT),
    (errors.UnsupportedOperatorError("op"), BAD_INPUT),
    (errors.VerificationError("v"), BAD_INPUT),
    (errors.SymbarrierError("base"), BAD_INPUT),
    (FileNotFoundError(2, "No such file or directory", "x.yaml"), BAD_INPUT),
    (PermissionError(13, "Permission denied", "out.json"), BAD_INPUT),
    (errors.BackendUnavailableError("b"), BACKEND_UNAVAILABLE),
    (errors.ExecutionError("workers die"), NOT_CERTIFIED),
    (KeyboardInterrupt(), INTERRUPTED),
    # programming errors are never passed off as bad input
    (ValueError("numpy says no"), INTERNAL_ERROR),
    (KeyError("k"), INTERNAL_ERROR),
    (TypeError("t"), INTERNAL_ERROR),
    (RuntimeError("r"), INTERNAL_ERROR),
    (ZeroDivisionError(), INTERNAL_ERROR),
    (RecursionError(), INTERNAL_ERROR),
]


@pytest.mark.parametrize("err, code", TABLE, ids=lambda v: type(v).__name__)
def test_each_error_maps_to_its_code(err, code):
    assert exit_code(err) == code


def test_codes_are_distinct_and_as_designed():
    assert (NOT_CERTIFIED, BAD_INPUT, BACKEND_UNAVAILABLE, FALSIFIED, UNDECIDED,
            INTERRUPTED) == (1, 2, 3, 4, 5, 130)
    assert INTERNAL_ERROR not in (0, 1, 2, 3, 4, 5, 130)
    # first match wins: no row may be shadowed by an earlier row of a base class
    for i, (cls, _) in enumerate(EXIT_CODES):
        assert not any(issubclass(cls, base) for base, _ in EXIT_CODES[:i]), cls


def _all_error_classes() -> set[type]:
    for info in pkgutil.walk_packages(symbarrier.__path__, "symbarrier."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    out, todo = set(), [errors.SymbarrierError]
    while todo:
        cls = todo.pop()
        out.add(cls)
        todo.extend(cls.__subclasses__())
    return out


def test_every_symbarrier_error_class_has_a_user_code():
    """Every error class in the package (also those defined outside errors.py, such as the
    SMT reader's and the registry's) maps to 1, 2 or 3, never to the internal-error code."""
    classes = _all_error_classes()
    assert len(classes) >= 10
    for cls in classes:
        want = (BACKEND_UNAVAILABLE if issubclass(cls, errors.BackendUnavailableError) else
                NOT_CERTIFIED if issubclass(cls, errors.ExecutionError) else BAD_INPUT)
        assert exit_code(cls.__new__(cls)) == want, cls


def test_run_command_user_error_is_one_line(capsys):
    def bad():
        raise errors.ModelFileError("expected a number", file="m.yaml", key="sets.initial")
    assert run_command(bad, "symbarrier verify") == BAD_INPUT
    err = capsys.readouterr().err
    assert err == "symbarrier verify: error: m.yaml, key 'sets.initial': expected a number\n"


def test_run_command_os_error_names_the_file(capsys):
    def missing():
        open("/nonexistent/dir/out.json", "w")
    assert run_command(missing, "symbarrier x") == BAD_INPUT
    assert capsys.readouterr().err == \
        "symbarrier x: error: /nonexistent/dir/out.json: No such file or directory\n"


def test_run_command_internal_error_prints_traceback(capsys):
    def bug():
        raise ValueError("operands could not be broadcast together")
    assert run_command(bug, "symbarrier verify") == INTERNAL_ERROR
    err = capsys.readouterr().err
    assert "Traceback" in err and "operands could not be broadcast" in err
    assert err.rstrip().splitlines()[-1].startswith("symbarrier verify: internal error "
                                                    "(ValueError): this is a bug")


def test_run_command_interrupt_and_exit(capsys):
    def interrupted():
        raise KeyboardInterrupt
    assert run_command(interrupted, "p") == INTERRUPTED
    assert capsys.readouterr().err == "p: interrupted\n"
    with pytest.raises(SystemExit):
        run_command(lambda: sys.exit(5), "p")
    assert run_command(lambda: None, "p") == 0 and run_command(lambda: 1, "p") == 1


def test_main_maps_a_bug_in_a_command_to_70(monkeypatch, capsys, tmp_path):
    def broken(args):
        raise IndexError("index 3 is out of bounds")
    monkeypatch.setattr(cli, "cmd_check_model", broken)
    assert cli.main(["check-model", str(tmp_path / "m.yaml")]) == INTERNAL_ERROR
    err = capsys.readouterr().err
    assert "Traceback" in err and "symbarrier check-model: internal error (IndexError)" in err


def test_plugin_command_errors_go_through_the_map(capsys, tmp_path):
    """The plug-in commands raise; main (and their stand-alone entry points) map."""
    from symbarrier.batch import cli as batch_cli
    from symbarrier.export import cli as export_cli
    with pytest.raises(errors.UsageError, match="--delta"):
        export_cli.run_solve_smt2(argparse.Namespace(file=__file__, delta=0.0,
                                                     verifier="interval", seconds=1.0))
    assert cli.main(["solve-smt2", str(tmp_path / "none.smt2")]) == BAD_INPUT
    assert "symbarrier solve-smt2: error:" in capsys.readouterr().err
    assert batch_cli.main([str(tmp_path / "b.yaml"), "--out", "r.jsonl",
                           "--workers", "0"]) == BAD_INPUT
    assert "symbarrier batch: error: --workers must be >= 1" in capsys.readouterr().err


def _command_modules() -> list[Path]:
    names = ["symbarrier.cli", *cli.PLUGIN_COMMANDS]
    return [Path(inspect.getfile(importlib.import_module(n))) for n in names]


def test_no_command_module_maps_errors_itself():
    """No ``except`` in a command module returns (an exit code) or calls sys.exit; the only
    error -> code table is exitcodes.EXIT_CODES, and every entry point calls run_command."""
    paths = _command_modules()
    assert len(paths) == 4
    for path in paths:
        tree = ast.parse(path.read_text())
        for handler in (n for n in ast.walk(tree) if isinstance(n, ast.ExceptHandler)):
            for node in ast.walk(handler):
                assert not isinstance(node, ast.Return), \
                    f"{path.name}:{node.lineno}: an except block returns (an exit code?)"
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                    assert node.func.attr != "exit", f"{path.name}:{node.lineno}: sys.exit"
        mains = [f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "main"]
        for f in mains:           # symbarrier.cli.main and the stand-alone entry points
            calls = {n.func.id for n in ast.walk(f) if isinstance(n, ast.Call)
                     and isinstance(n.func, ast.Name)}
            assert "run_command" in calls, f"{path.name}: main() does not use run_command"


def test_cma_missing_error_is_gone():
    from symbarrier.train import cmaes
    assert not hasattr(cmaes, "CmaMissingError")
    hits = [p for p in (ROOT / "symbarrier").rglob("*.py") if "CmaMissing" in p.read_text()]
    assert hits == []
