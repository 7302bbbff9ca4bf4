"""The command line explains itself: a user-facing description, help for every option of
every command with its default, and the plain-words summary of a certified run."""

from __future__ import annotations

import argparse
import re

import pytest

import symbarrier
from symbarrier.cli import build_parser, jump_ops, main, plain_words

from .conftest import MODELS


def _commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _takes_value(action: argparse.Action) -> bool:
    return action.nargs != 0 and bool(action.option_strings)


def test_every_command_is_walked():
    names = set(_commands(build_parser()))
    assert {"check-model", "simulate", "verify", "recheck", "plot", "export-smt2",
            "solve-smt2", "backends", "batch"} <= names
    if "train" in names:       # registered when the package imports (cma is imported lazily)
        assert _commands(build_parser())["train"].description


def test_every_option_has_help_and_its_default():
    """Every argument of every command has help; an optional one that takes a value says its
    default (``%(default)s`` or the word), and a written-out default matches the real one."""
    missing, no_default, wrong = [], [], []
    parser = build_parser()
    groups = [("symbarrier", parser), *_commands(parser).items()]
    for name, p in groups:
        for a in p._actions:
            if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            label = f"{name} {'/'.join(a.option_strings) or a.dest}"
            if not a.help or a.help == argparse.SUPPRESS:
                missing.append(label)
                continue
            if _takes_value(a) and not a.required:
                if "default" not in a.help:
                    no_default.append(label)
                elif "%(default)" not in a.help and a.default is not None:
                    shown = re.search(r"default:? ([^;),]+)", a.help)
                    if shown is None or shown.group(1).strip() not in (str(a.default),
                                                                       f"{a.default:g}"):
                        wrong.append(f"{label}: help says {a.help!r}, default {a.default!r}")
    assert not missing, f"options without help: {missing}"
    assert not no_default, f"options whose help does not state the default: {no_default}"
    assert not wrong, wrong


def test_help_renders_for_every_command(capsys):
    """``%(default)s`` and the descriptions format (a bad ``%`` would raise here)."""
    parser = build_parser()
    recheck = " ".join(_commands(parser)["recheck"].format_help().split())
    assert "(default: 20x the boxes verify used for it, at least 200000;" in recheck
    for name, p in _commands(parser).items():
        text = p.format_help()
        assert "usage:" in text and "%(" not in text, name


def test_top_level_description_is_for_users():
    text = build_parser().format_help()
    assert "The only module that configures logging" not in text
    assert "barrier certificate" in text and "exit codes:" in text
    assert "symbarrier verify MODEL.yaml" in text


def test_batch_help_says_ranges_are_half_open():
    text = " ".join(_commands(build_parser())["batch"].format_help().split())
    assert "half-open" in text and "{range: [0, 3]} is the seeds 0, 1, 2" in text


def test_batch_seeds_in_words():
    from symbarrier.batch.cli import seeds_text
    assert seeds_text(range(0, 30)) == "30 seeds (0 to 29, both included)"
    assert seeds_text([0, 1, 2]) == "3 seeds (0, 1, 2)"
    assert seeds_text([7]) == "1 seed (7)"


def test_readme_usage_brackets_optional_flags():
    """In the README's command-line block, every optional flag of a command is in brackets
    (required ones, like ``--out`` of plot, are not)."""
    from .conftest import ROOT
    text = (ROOT / "README.md").read_text()
    block = text.split("## Command line", 1)[1].split("```", 2)[1]
    commands = _commands(build_parser())
    line_cmd, flags = None, 0
    for line in block.splitlines():
        words = line.split("#")[0].split()
        if words[:1] == ["symbarrier"]:
            line_cmd = words[1]
        bare = re.sub(r"\[[^\]]*\]", "", line.split("#")[0])
        for flag in re.findall(r"--[a-z0-9-]+", bare):
            action = commands[line_cmd]._option_string_actions[flag]
            assert action.required, f"README: {line_cmd} {flag} is optional but not in []"
            flags += 1
        for flag in re.findall(r"--[a-z0-9-]+", line.split("#")[0]):
            assert flag in commands[line_cmd]._option_string_actions, f"{line_cmd} {flag}"
    assert flags >= 3          # --out of plot, export-smt2 and batch are required


@pytest.fixture(scope="module")
def certified():
    spec = symbarrier.load_model(MODELS / "dubins" / "dubins_tanh_expr.yaml")
    return spec, symbarrier.verify(spec, seed=0)


def test_plain_words_of_a_certified_run(certified):
    spec, cert = certified
    assert cert.safe
    text = "\n".join(plain_words(cert, spec, jump_ops(spec)))
    assert "every trajectory that starts in X0 stays in {W <= l} ∩ domain," in text
    assert "which does not meet U" in text
    assert cert.generator.expression in text and repr(cert.level) in text
    assert "B(x) = W(x) - l" in text and "B < 0 on X0, B > 0 on U ∩ domain" in text
    assert "continuous feedback: no operation of f can jump" in text
    assert f"gamma = {cert.gamma:g}" in text and "lie region level_set" in text
    assert "domain box" in text and "d_err in [-5, 5]" in text
    for name in cert.conditions:
        assert f"  {name} " in text


def test_plain_words_name_operations_that_jump(certified):
    spec, cert = certified
    text = "\n".join(plain_words(cert, spec, ["sign"]))
    assert "NOT CHECKED" in text and "(sign)" in text
    assert "continuous feedback" not in text


def test_jump_ops_reads_the_op_table(write_yaml):
    from .test_model_errors import GOOD
    assert jump_ops(symbarrier.load_model(write_yaml(GOOD))) == []
    spec = symbarrier.load_model(write_yaml(GOOD.replace('{u: "-x2"}',
                                                         '{u: "-atan2(x2, x1)"}')))
    assert jump_ops(spec) == ["atan2"]


def test_verify_prints_the_plain_words(capsys):
    assert main(["verify", str(MODELS / "dubins" / "dubins_tanh_expr.yaml")]) == 0
    out = capsys.readouterr().out
    assert "In words: every trajectory that starts in X0" in out and "Assumptions:" in out


def test_readme_glossary_defines_the_output_terms():
    """The words of the verify / check-model output are defined in the README's Glossary."""
    from .conftest import ROOT
    text = (ROOT / "README.md").read_text()
    glossary = text.split("## Glossary", 1)[1].split("\n## ", 1)[0]
    entries = " ".join(re.findall(r"^- \*\*(.+?)\*\*", glossary, flags=re.M)
                       + re.findall(r"`([^`]+)` \(", glossary)).lower()
    for term in ("lie region", "level set", "query", "iteration", "generator", "boxes",
                 "delta-sat", "gamma", "template", "ssa nodes", "b(x) = w(x) - l",
                 "continuous feedback", "time (s)", "verdicts"):
        assert term in entries, term
    assert "`level_set`" in glossary and "`domain`" in glossary
    for doc in ("docs/method.md", "docs/soundness.md", "docs/formats.md"):
        assert f"]({doc})" in text and (ROOT / doc).is_file()
    assert "../shared" not in text and "DESIGN.md" not in text
