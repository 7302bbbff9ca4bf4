"""One options validator for every entry point (symbarrier/options.py).

The meta-test, in the style of python-control's ``kwargs_test.py``, walks the fields of
``SynthesisOptions`` (so a new option cannot be forgotten), derives a mistyped and an
out-of-range value from each field's rule, and sends each through the model file's
``synthesis:`` block, ``symbarrier.verify(**options)``, ``--set KEY=VALUE`` and a batch file's
``options:``; every one must end in a clean error that names the key (exit 2 from the CLI,
no traceback), while the field's good value passes the same entry point.  Then the
reproducers of issue 11 item 1, the rules between options, the trace-memory bound and the
whole-run time budget ``synthesis.seconds``.
"""

from __future__ import annotations

import contextlib
import io
import json
import time
import types
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

import symbarrier
from symbarrier.batch import load_batch
from symbarrier.batch.worker import run_job
from symbarrier.cli import _overrides, main
from symbarrier.errors import ModelFileError, SymbarrierError, UsageError
from symbarrier.model.loader import load_model
from symbarrier.options import (
    MAX_BASIS,
    MAX_TRACE_VALUES,
    Rule,
    SynthesisOptions,
    VerifierBudget,
    rules,
    validate_options,
)
from symbarrier.synth.context import RunClock
from symbarrier.verdicts import Verdict

from .conftest import ROOT

#: a small, safe linear model (certified in well under a second)
LINEAR = """\
symbarrier: 1
name: linear
states: [x1, x2]
dynamics:
  x1: -x1 + x2
  x2: -x1 - x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
"""
#: issue 11 item 1: x1 grows, so U = {x1 >= 2} is reached from X0
UNSTABLE = """\
symbarrier: 1
name: unstable
states: [x1, x2]
dynamics:
  x1: 0.05*x1
  x2: -x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {inequalities: ["x1 >= 2"]}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
"""
#: options a value needs beside it to be judged on its own (basis only with custom)
COMPANION = {"basis": {"template": "custom"}}
FAST = {"seed_traces": 10, "max_iterations": 2, "seconds": 20}


def _good(name: str, rule: Rule):
    """A valid, YAML-writable value of the option."""
    if rule.kind == "expressions":
        return ["x1^2", "x2^2"]
    if rule.kind == "budget":
        return {"seconds": 30.0, "max_boxes": 1000}
    return getattr(SynthesisOptions(), name)


def _bad(rule: Rule) -> list[tuple[str, object]]:
    """``(label, value)``: mistyped values, then values of the right type but not allowed."""
    typed = {
        "int": [("text", "abc"), ("fraction", 1.5), ("bool", True)],
        "float": [("text", "abc"), ("bool", True), ("list", [1.0])],
        "bool": [("int", 1), ("text", "maybe")],
        "name": [("number", 5), ("list", ["quadratic"])],
        "choice": [("number", 5)],
        "verifier": [("number", 5)],
        "expressions": [("string", "x1^2"), ("numbers", [1, 2])],
        "budget": [("number", 5), ("list", [1, 2])],
    }[rule.kind]
    ranged: list[tuple[str, object]] = []
    if rule.kind in ("int", "float"):
        if rule.lo is not None:
            below = rule.lo - 1 if rule.kind == "int" else rule.lo / 10 if rule.lo > 0 else -1
            ranged.append(("at lo", rule.lo) if rule.lo_open else ("below lo", below))
            ranged.append(("negative", -1))
        if rule.hi is not None:
            ranged.append(("above hi", rule.hi * 10))
        if rule.kind == "float":
            ranged += [("inf", float("inf")), ("text inf", "inf"), ("text nan", "nan")]
    elif rule.kind == "bool":
        ranged.append(("null", None))
    elif rule.kind == "name":
        ranged.append(("empty", ""))
    elif rule.kind in ("choice", "verifier"):
        ranged.append(("unknown", "no_such_value"))
    elif rule.kind == "expressions":
        ranged += [("empty expression", ["x1", " "]), ("too many", ["x1"] * (MAX_BASIS + 1))]
    else:
        ranged += [("negative seconds", {"seconds": -1}), ("zero boxes", {"max_boxes": 0}),
                   ("unknown key", {"secnds": 3}), ("inf delta", {"delta": float("inf")})]
    return typed + ranged


CASES = [(f.name, label, value) for f in fields(SynthesisOptions)
         for label, value in _bad(f.metadata["rule"])]
IDS = [f"{name}-{label}" for name, label, _ in CASES]


def test_every_option_has_a_rule_and_bad_values():
    """Each field states kind, doc and default once; each gets mistyped and ranged values."""
    for f in fields(SynthesisOptions):
        rule = f.metadata.get("rule")
        assert isinstance(rule, Rule) and rule.doc, f.name
        names = {n for n, _, _ in CASES if n == f.name}
        assert names and sum(1 for n, _, _ in CASES if n == f.name) >= 2, f.name
    for f in fields(VerifierBudget):
        assert isinstance(f.metadata.get("rule"), Rule), f.name
    assert len(CASES) >= 3 * len(fields(SynthesisOptions))


def test_readme_documents_every_option():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### `synthesis:` options"):text.index("## Command line")]
    for f in fields(SynthesisOptions):
        assert f"`{f.name}`" in section, f.name


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("options") / "linear.yaml"
    path.write_text(LINEAR)
    return path


@pytest.fixture(scope="module")
def spec(model):
    return load_model(model)


def _model_with(folder: Path, options: dict) -> Path:
    path = folder / "model.yaml"
    path.write_text(LINEAR + yaml.safe_dump({"synthesis": options}, default_flow_style=False))
    return path


def _cli(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def _clean(message: str, *fragments: str, about_value: bool = True) -> None:
    """One line, no traceback, every fragment; ``about_value``: it says what is allowed."""
    assert "Traceback" not in message and message.count("\n") <= 1, message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    if about_value:
        assert any(w in message for w in ("expected", "unknown", "at most")), message


# ------------------------------------------------------------------ the meta-test
@pytest.mark.parametrize("name, label, value", CASES, ids=IDS)
def test_model_file_rejects(tmp_path, name, label, value):
    path = _model_with(tmp_path, {**COMPANION.get(name, {}), name: value})
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    err = info.value
    assert err.file == str(path) and err.line is not None
    assert err.key.startswith(f"synthesis.{name}"), err.key
    _clean(str(err), "model.yaml")


@pytest.mark.parametrize("name, label, value", CASES, ids=IDS)
def test_api_keyword_rejects(spec, name, label, value):
    with pytest.raises(UsageError) as info:
        symbarrier.verify(spec, **{**COMPANION.get(name, {}), name: value})
    _clean(str(info.value), f"keyword argument '{name}'")


@pytest.mark.parametrize("name, label, value", CASES, ids=IDS)
def test_cli_set_rejects(model, name, label, value):
    sets = [f"{k}={json.dumps(v)}" for k, v in {**COMPANION.get(name, {}), name: value}.items()]
    rc, out, err = _cli(["verify", model, *[a for s in sets for a in ("--set", s)]])
    assert rc == 2 and out == ""
    _clean(err, f"--set {name}")


@pytest.mark.parametrize("name, label, value", CASES, ids=IDS)
def test_batch_options_reject(tmp_path, model, name, label, value):
    batch = tmp_path / "batch.yaml"
    options = {**COMPANION.get(name, {}), name: value}
    batch.write_text(yaml.safe_dump({"symbarrier-batch": 1, "models": [str(model)],
                                     "options": [{"seed_traces": 10}, options]}))
    rc, out, err = _cli(["batch", batch, "--out", tmp_path / "r.jsonl"])
    assert rc == 2 and out == "" and not (tmp_path / "r.jsonl").exists()
    _clean(err, "batch.yaml", f"key 'options.1.{name}")


@pytest.mark.parametrize("name", [f.name for f in fields(SynthesisOptions)])
def test_good_value_passes_every_entry_point(tmp_path, spec, model, name):
    """The control of the meta-test: the same entry points accept the option's good value."""
    rule = rules()[name]
    raw = {**COMPANION.get(name, {}), name: _good(name, rule)}
    assert load_model(_model_with(tmp_path, raw)).synthesis is not None
    opts = validate_options(raw, source="keyword", base=spec.synthesis, n_states=2)
    cli = _overrides([f"{k}={json.dumps(v)}" for k, v in raw.items()])
    assert validate_options(cli, source="cli", base=spec.synthesis, n_states=2) == opts
    batch = tmp_path / "batch.yaml"
    batch.write_text(yaml.safe_dump({"symbarrier-batch": 1, "models": [str(model)],
                                     "options": [raw]}))
    assert len(load_batch(batch).jobs) == 1


# ------------------------------------------------------------------ numbers and types
@pytest.mark.parametrize("text, value", [("1e-6", 1e-6), ("1E-6", 1e-6), (".5", 0.5),
                                         ("pi/4", 0.7853981633974483), (" 2 ", 2.0)])
def test_numbers_written_as_text(text, value):
    assert validate_options({"gamma": text}).gamma == value
    assert validate_options({"gamma": value}).gamma == value


def test_integers_accept_integral_values_only():
    assert validate_options({"seed_traces": "1e3"}).seed_traces == 1000
    assert validate_options({"seed_traces": 12.0}).seed_traces == 12
    assert isinstance(validate_options({"degree": 3.0}).degree, int)
    for bad in (12.5, "12.5", True, "12 traces"):
        with pytest.raises(UsageError, match="positive integer"):
            validate_options({"seed_traces": bad})


def test_direct_construction_is_checked():
    with pytest.raises(UsageError, match=r"SynthesisOptions\(gamma=...\)"):
        SynthesisOptions(gamma=-1.0)
    with pytest.raises(UsageError, match="needs 'basis"):
        SynthesisOptions(template="custom")
    assert SynthesisOptions(basis=["x1^2"], template="custom").basis == ("x1^2",)
    with pytest.raises(UsageError, match="keyword argument 'max_iterations'"):
        SynthesisOptions().with_overrides(max_iterations=-3)


# ------------------------------------------------------------------ rules between options
def test_basis_without_custom_template_is_an_error(tmp_path):
    with pytest.raises(ModelFileError, match="used only with 'template: custom'") as info:
        load_model(_model_with(tmp_path, {"basis": ["x1^2", "x2^2"]}))
    assert info.value.key == "synthesis.basis"
    spec = load_model(_model_with(tmp_path, {"template": "custom", "basis": ["x1^2", "x2^2"]}))
    # overriding the template drops the model's basis instead of failing
    assert validate_options({"template": "quadratic"}, base=spec.synthesis).basis == ()
    with pytest.raises(UsageError, match="used only with"):
        validate_options({"template": "quadratic", "basis": ["x1^2"]}, base=spec.synthesis)


@pytest.mark.parametrize("raw, fragment", [
    ({"positivity": "dsos", "lie_region": "domain"}, "level-set loop only"),
    ({"positivity": "dsos", "template": "custom", "basis": ["x1^2"]}, "polynomial template"),
    ({"template": "custom"}, "needs 'basis"),
    ({"time_step": 2.0, "horizon": 1.0}, "longer than the horizon"),
    ({"horizon": 1e5, "time_step": 1e-5}, "time points per trace"),
    ({"seed_traces": 100000, "lp_points_per_trace": 100}, "LP points"),
])
def test_cross_field_rules(raw, fragment):
    with pytest.raises(UsageError, match=fragment):
        validate_options(raw)


def test_trace_memory_bound_names_the_keys(tmp_path):
    # 20000 traces x 1001 points x 2 states = 4e7 numbers > MAX_TRACE_VALUES
    raw = {"seed_traces": 20000, "horizon": 100.0}
    assert 20000 * 1001 * 2 > MAX_TRACE_VALUES
    with pytest.raises(ModelFileError, match="lower seed_traces or horizon, or raise time_step"):
        load_model(_model_with(tmp_path, raw))
    with pytest.raises(UsageError, match="seed traces would hold"):
        validate_options(raw, n_states=2)
    assert validate_options({"seed_traces": 20000, "horizon": 10.0}, n_states=2)


# ------------------------------------------------------------------ issue 11 item 1
@pytest.fixture(scope="module")
def unstable(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("unstable") / "unstable.yaml"
    path.write_text(UNSTABLE)
    return path


def test_unstable_gamma_minus_one_is_exit_2(unstable, tmp_path):
    cert = tmp_path / "cert.json"
    rc, out, err = _cli(["verify", unstable, "--set", "gamma=-1", "--certificate", cert])
    assert rc == 2 and "SAFE" not in out and not cert.exists()
    _clean(err, "--set gamma", "> 0")
    with pytest.raises(UsageError, match="keyword argument 'gamma'"):
        symbarrier.verify(load_model(unstable), gamma=-1.0)


def test_unstable_gamma_text_runs(unstable):
    argv = ["verify", unstable, "--set", "gamma=1e-6"]
    for k, v in FAST.items():
        argv += ["--set", f"{k}={v}"]
    rc, out, err = _cli(argv)
    assert rc == 1 and "NOT CERTIFIED" in out and err == ""


def test_batch_gamma_text_runs(tmp_path, model):
    batch = tmp_path / "b.yaml"
    batch.write_text(f"symbarrier-batch: 1\nmodels: ['{model}']\n"
                     "options: [{gamma: 1e-4, seed_traces: 10}]\n")
    (job,) = load_batch(batch).jobs
    assert job.options["gamma"] == "1e-4"            # YAML 1.1 reads it as text
    result = run_job(job.to_dict())
    assert result["status"] == "safe", result["message"]
    assert result["certificate"]["gamma"] == 1e-4


def test_batch_option_clashing_with_a_model_is_exit_2(tmp_path):
    custom = tmp_path / "custom.yaml"
    custom.write_text(LINEAR + "synthesis: {template: custom, basis: [x1^2, x2^2]}\n")
    batch = tmp_path / "b.yaml"
    batch.write_text(f"symbarrier-batch: 1\nmodels: ['{custom}']\n"
                     "options: [{}, {positivity: dsos}]\n")
    rc, out, err = _cli(["batch", batch, "--out", tmp_path / "r.jsonl"])
    assert rc == 2 and not (tmp_path / "r.jsonl").exists()
    _clean(err, "b.yaml", "options.1.positivity", "custom.yaml", about_value=False)


# ------------------------------------------------------------------ --verifier and --set
def test_verifier_flag_and_set(model):
    rc, _, err = _cli(["verify", model, "--set", "verifier=cvc5", "--verifier", "interval"])
    assert rc == 2 and "disagrees" in err and "Traceback" not in err
    rc, out, err = _cli(["verify", model, "--set", "verifier=interval", "--verifier", "builtin",
                         "--set", "seed_traces=10", "--set", "max_iterations=2"])
    assert rc in (0, 1) and "verifier interval" in out and err == ""
    rc, _, err = _cli(["verify", model, "--verifier", "intervall"])
    assert rc == 2 and "--verifier" in err and "did you mean 'interval'" in err
    rc, _, err = _cli(["verify", model, "--set", "gamma=1", "--set", "gamma=2"])
    assert rc == 2 and "given twice" in err


def test_set_nested_budget_key(spec):
    raw = _overrides(["verifier_budget.seconds=5", "verifier_budget.max_boxes=1e4"])
    opts = validate_options(raw, source="cli", base=spec.synthesis)
    assert opts.verifier_budget == VerifierBudget(max_boxes=10000, seconds=5.0, delta=1e-9)


def test_check_model_rejects_unknown_verifier(tmp_path):
    path = _model_with(tmp_path, {"verifier": "cvc6"})
    rc, out, err = _cli(["check-model", path])
    assert rc == 2 and "OK" not in out
    _clean(err, "synthesis.verifier", "did you mean 'cvc5'")


def test_seed_keyword_is_checked(spec):
    for bad in (-1, 1.5, True):
        with pytest.raises(UsageError, match="keyword argument 'seed'"):
            symbarrier.verify(spec, seed=bad)


# ------------------------------------------------------------------ synthesis.seconds
class _Recorder:
    name, capabilities = "fake", frozenset()

    def __init__(self):
        self.budgets = []

    def check(self, query, budget, *, want=1):
        self.budgets.append(budget)
        from symbarrier.verifiers.base import QueryResult
        return QueryResult(query.name, Verdict.PROVED)


def test_run_clock_caps_each_query():
    inner = _Recorder()
    clock = RunClock(inner, time.perf_counter() + 5.0)
    q = types.SimpleNamespace(name="lie")
    clock.check(q, VerifierBudget(seconds=120.0))
    assert 0 < inner.budgets[-1].seconds <= 5.0 and clock.capped
    clock.check(q, VerifierBudget(seconds=1.0))
    assert inner.budgets[-1].seconds == 1.0 and not clock.capped
    spent = RunClock(inner, time.perf_counter() - 1.0)
    r = spent.check(q, VerifierBudget())
    assert r.verdict is Verdict.TIMEOUT and len(inner.budgets) == 2


@pytest.mark.parametrize("lie_region", ["level_set", "domain"])
def test_time_budget_ends_the_run(spec, lie_region):
    t0 = time.perf_counter()
    cert = symbarrier.verify(spec, seconds=1e-3, lie_region=lie_region)
    assert time.perf_counter() - t0 < 10
    assert (cert.status, cert.reason) == ("unknown", "time_budget")
    assert "synthesis.seconds" in cert.message


def test_default_time_budget_is_documented():
    assert SynthesisOptions().seconds == 600.0
    assert "`seconds` | `600`" in (ROOT / "README.md").read_text()


def test_errors_are_symbarrier_errors():
    assert issubclass(UsageError, SymbarrierError) and issubclass(UsageError, ValueError)
