"""Inputs a hostile review found mishandled: each is refused with exit 2 (or a
:class:`~symbarrier.errors.SymbarrierError`) naming the option, before any work."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import symbarrier
from symbarrier.cli import main
from symbarrier.errors import UsageError
from symbarrier.options import MAX_STEPS, MAX_TRACE_VALUES

from .conftest import ROOT

GOLDEN = ROOT / "tests" / "golden"

DRIFT = """\
symbarrier: 1
name: drift
states: [x1, x2]
dynamics:
  x1: 1
  x2: 0
sets:
  initial: {box: {x1: [-0.5, -0.4], x2: [-0.1, 0.1]}}
  unsafe:  {box: {x1: [0.5, 0.6], x2: [-1, 1]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2]}}
"""


@pytest.fixture
def drift(tmp_path):
    path = tmp_path / "drift.yaml"
    path.write_text(DRIFT)
    return path


# --- simulate: run length bounded as verify's seed traces are ---------------------------

@pytest.mark.parametrize("flags, option", [
    (["--horizon", "1e6", "--time-step", "1e-6", "--traces", "1"], "--time-step"),
    (["--horizon", "1e5", "--time-step", "1e-3", "--traces", "100000"], "--time-step"),
    (["--horizon", "100", "--time-step", "1e-3", "--traces", "100000"], "--traces"),
    (["--horizon", "nan"], "--horizon"),
    (["--horizon", "inf"], "--horizon"),
    (["--time-step", "-0.1"], "--time-step"),
    (["--time-step", "nan"], "--time-step"),
    (["--traces", "0"], "--traces"),
    (["--horizon", "1", "--time-step", "2"], "--time-step"),
])
def test_simulate_run_length_is_bounded(drift, capsys, flags, option):
    """Too many time points or numbers (the MemoryError / 10-minute runs) and non-finite or
    non-positive values are exit 2 naming the flag, before any integration."""
    assert main(["simulate", str(drift), *flags]) == 2
    err = capsys.readouterr().err
    assert f"error: {option}:" in err and "Traceback" not in err
    if "--traces" in flags and option == "--traces" and flags[flags.index("--traces") + 1] != "0":
        assert f"{MAX_TRACE_VALUES:g}" in err
    if flags[:2] == ["--horizon", "1e6"]:
        assert f"{MAX_STEPS:g}" in err


def test_api_simulate_run_length_is_bounded(drift):
    """The API already routes these through the synthesis options' bounds."""
    for kw, key in ((dict(horizon=1e6, time_step=1e-6, seed_traces=1), "time_step"),
                    (dict(horizon=float("inf")), "horizon"),
                    (dict(seed_traces=0), "seed_traces")):
        with pytest.raises(UsageError) as info:
            symbarrier.simulate(drift, **kw)
        assert info.value.key == key


# --- simulate --out / simulate(out=) / verify --certificate: the file really written ------

@pytest.mark.parametrize("name, words", [
    ("x.txt", "must end in .npz"), ("x.NPZ", "must end in .npz"), ("", "folder"),
    ("sub/", "folder"), ("missing/x.npz", "does not exist"),
])
def test_simulate_out_names_the_file_written(drift, tmp_path, capsys, name, words):
    (tmp_path / "sub").mkdir()
    target = str(tmp_path / name) if name else str(tmp_path)
    if name.endswith("/"):
        target += "/"
    assert main(["simulate", str(drift), "--traces", "2", "--out", target]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and words in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]   # no work


def test_simulate_out_npz_is_written_where_said(drift, tmp_path, capsys):
    out = tmp_path / "t.npz"
    assert main(["simulate", str(drift), "--traces", "2", "--horizon", "1", "--out",
                 str(out)]) == 0
    assert f"trajectories written to {out}" in capsys.readouterr().out
    assert np.load(out)["states"].shape == (2, 2, 11)


@pytest.mark.parametrize("name", ["x.txt", "sub", "missing/x.npz"])
def test_api_simulate_out_checked_first(drift, tmp_path, name):
    (tmp_path / "sub").mkdir()
    with pytest.raises(UsageError) as info:
        symbarrier.simulate(drift, seed_traces=2, out=tmp_path / name)
    assert info.value.key == "out"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]


@pytest.mark.parametrize("name", ["sub", "sub/", "missing/c.json"])
def test_verify_certificate_path_checked_first(drift, tmp_path, capsys, name):
    (tmp_path / "sub").mkdir()
    assert main(["verify", str(drift), "--certificate", str(tmp_path / name)
                 + ("/" if name.endswith("/") else "")]) == 2
    assert "--certificate" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drift.yaml", "sub"]
    assert not any((tmp_path / "sub").iterdir())


# --- SMT-LIB literals beyond the double range ----------------------------------------------

SMT_MIN = ("(set-logic QF_NRA)\n(declare-fun x () Real)\n(assert (<= x {}))\n"
           "(assert (>= x 0))\n(check-sat)\n")


@pytest.mark.parametrize("literal, words", [
    ("1e400", "the literal 1e400"), ("-1e400", "the literal -1e400"),
    ("1e99999999999", "exponent"), ("1e-99999999", "exponent"),
    ("(* 1e300 1e300)", "literal arithmetic (*"), ("(/ 1 1e-320)", "literal arithmetic (/"),
    ("(- 1e308 (- 1e308))", "literal arithmetic (-"),
])
def test_smt2_literal_beyond_double_is_refused(tmp_path, capsys, literal, words):
    """Was an OverflowError (exit 70) in the reader; now exit 2 naming the literal and line."""
    path = tmp_path / "min.smt2"
    path.write_text(SMT_MIN.format(literal))
    assert main(["solve-smt2", str(path)]) == 2
    err = capsys.readouterr().err
    assert "line 3:" in err and words in err and "range of a double" in err


def test_smt2_largest_double_literal_is_read():
    from symbarrier.export.reader import read_smt2
    big = f"{np.finfo(float).max:.17g}"           # exactly the largest double (round trip)
    problem = read_smt2(SMT_MIN.format(big))
    assert problem.queries()                     # reads and splits without error


ODD_NUMERALS = ["1e400", "-1e400", "1e-400", "0x1F", "#x1F", "#b101", "1/0", "(/ 1 0)",
                "(/ 1 1e-400)", "(* 1e200 1e200)", "1e-99999", "1e1001", "1.", ".5", "-0",
                "(- (- (- (- (- (- (- (- 1))))))))", "00012", "1e+3", "(/ 0 0.0)"]


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_smt2_odd_numerals_in_exported_queries_never_crash(data):
    """Numerals of an exported lie.smt2 replaced by huge, tiny and malformed ones: reading
    and splitting into queries gives a Problem or an Smt2Error, never another exception."""
    import re

    from symbarrier.export.reader import Smt2Error, read_smt2
    text = (GOLDEN / data.draw(st.sampled_from(["poly_balls", "linear_tanh"])) /
            "lie.smt2").read_text()
    spots = [m.span() for m in re.finditer(r"(?<![\w.])-?[0-9][0-9.e+-]*", text)]
    picks = data.draw(st.lists(st.sampled_from(range(len(spots))), min_size=1, max_size=4,
                               unique=True))
    for k in sorted(picks, reverse=True):
        a, b = spots[k]
        text = text[:a] + data.draw(st.sampled_from(ODD_NUMERALS)) + text[b:]
    try:
        read_smt2(text).queries()
    except Smt2Error:
        pass


# --- NPZ networks: no default activation; (n, 1) biases as in .mat ------------------------

def _npz(tmp_path, **arrays):
    from symbarrier.system.network import load_network
    path = tmp_path / "net.npz"
    np.savez(path, **arrays)
    return lambda: load_network(path)


NPZ_W = dict(W1=np.arange(8.0).reshape(4, 2) / 8, b1=np.linspace(-1, 1, 4),
             W2=np.ones((1, 4)), b2=np.array([0.25]))


def test_npz_without_activations_is_refused(tmp_path):
    """Was read as purelin, purelin: a tanh network saved without the array would be
    certified as a different (linear) controller."""
    from symbarrier.errors import ModelFileError
    with pytest.raises(ModelFileError) as info:
        _npz(tmp_path, **NPZ_W)()
    assert info.value.key == "activations"
    assert 'activations=np.array(["tansig", "purelin"])' in str(info.value)


@pytest.mark.parametrize("shape", [(4, 1), (1, 4)])
def test_npz_column_or_row_bias_reads_as_the_vector(tmp_path, shape):
    acts = np.array(["tansig", "purelin"])
    ref = _npz(tmp_path, **NPZ_W, activations=acts)()
    got = _npz(tmp_path, **{**NPZ_W, "b1": NPZ_W["b1"].reshape(shape),
                            "b2": NPZ_W["b2"].reshape(1, 1)}, activations=acts)()
    Y = np.random.default_rng(0).uniform(-1, 1, (7, 2))
    np.testing.assert_array_equal(got.forward(Y), ref.forward(Y))
    assert np.tanh(NPZ_W["W1"] @ Y[0] + NPZ_W["b1"]).sum() + 0.25 == pytest.approx(
        float(ref.forward(Y[:1])[0, 0]), rel=1e-12)


def test_npz_bias_of_other_shapes_is_refused(tmp_path):
    from symbarrier.errors import ModelFileError
    with pytest.raises(ModelFileError, match="b1|bias"):
        _npz(tmp_path, **{**NPZ_W, "b1": np.zeros((2, 2))},
             activations=np.array(["tansig", "purelin"]))()


# --- synthesis: every independent field error at once; no follow-on errors ---------------

MANY = DRIFT + """\
synthesis:
  templat: quadratic
  horizon: -1
  seed_traces: x
  time_step: 0
  gamma: -1
  degree: 100
  max_iterations: -3
  lie_region: foo
  verifier: bar
"""


def test_synthesis_block_reports_every_field_error(tmp_path):
    from symbarrier.errors import ModelFileErrors
    from symbarrier.model.loader import load_model
    path = tmp_path / "many.yaml"
    path.write_text(MANY.replace("  x2: 0\n", "  x2: q\n"))      # and one dynamics error
    with pytest.raises(ModelFileErrors) as info:
        load_model(path)
    keys = [e.key for e in info.value.errors]
    assert keys == ["dynamics.x2", *(f"synthesis.{k}" for k in (
        "templat", "horizon", "seed_traces", "time_step", "gamma", "degree",
        "max_iterations", "lie_region", "verifier"))]
    assert [e.line for e in info.value.errors] == [6, *range(12, 21)]


def test_cross_field_rule_still_reported_alone(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(DRIFT + "synthesis: {horizon: 1, time_step: 2}\n")
    assert main(["check-model", str(path)]) == 2
    assert "key 'synthesis.time_step': time_step 2 is longer" in capsys.readouterr().err


@pytest.mark.parametrize("how", ["keyword", "cli"])
def test_several_bad_options_one_message_naming_each(drift, capsys, how):
    from symbarrier.options import UsageErrors, validate_options
    with pytest.raises(UsageErrors) as info:
        validate_options({"horizon": -1, "gama": 3, "degree": 2}, source=how)
    assert [e.key for e in info.value.errors] == ["horizon", "gama"]
    assert info.value.key == "horizon" and "2 errors" in str(info.value)
    with pytest.raises(UsageError) as one:                    # one error: itself, as before
        validate_options({"horizon": -1}, source=how)
    assert type(one.value) is UsageError and one.value.key == "horizon"
    if how == "cli":
        assert main(["verify", str(drift), "--set", "horizon=-1", "--set", "gama=3"]) == 2
        err = capsys.readouterr().err
        assert "--set horizon:" in err and "--set gama:" in err


def test_bad_parameter_is_reported_once(tmp_path):
    """'c: 1/0' is reported; its uses (a ball centre) are not reported again."""
    from symbarrier.errors import ModelFileError
    from symbarrier.model.loader import load_model
    path = tmp_path / "p.yaml"
    path.write_text(DRIFT.replace("name: drift\n", "name: drift\nparameters: {c: 1/0, r: 0.5}\n")
                    .replace("unsafe:  {box: {x1: [0.5, 0.6], x2: [-1, 1]}}",
                             "unsafe:  {ball: {center: [c, c], radius: r}}"))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert info.value.key == "parameters.c" and "expected a constant" not in str(info.value)
    path.write_text(path.read_text().replace("x1: [-2, 2]", "x1: [-2, zz]"))
    with pytest.raises(ModelFileError) as info:          # an unrelated error is still reported
        load_model(path)
    assert [e.key for e in info.value.errors] == ["parameters.c", "sets.domain.box.x1.1"]


# --- small ones: names, load_model(source=), network path hint ------------------------------

@pytest.mark.parametrize("name", ["sin", "sigmoid", "atan2", "max"])
def test_parameter_named_like_a_function_is_refused(tmp_path, name):
    from symbarrier.errors import ModelFileError
    from symbarrier.model.loader import load_model
    path = tmp_path / "m.yaml"
    path.write_text(DRIFT.replace("name: drift\n", f"name: drift\nparameters: {{{name}: 2}}\n"))
    with pytest.raises(ModelFileError, match=f"'{name}' is a function"):
        load_model(path)


def test_load_model_source_must_be_a_name():
    import yaml

    from symbarrier.model.loader import load_model
    with pytest.raises(UsageError) as info:
        load_model(yaml.safe_load(DRIFT), source=5)
    assert info.value.key == "source"


def test_missing_network_of_a_mapping_says_where_it_looked(tmp_path, monkeypatch):
    import yaml

    from symbarrier.errors import ModelFileError
    from symbarrier.model.loader import load_model
    monkeypatch.chdir(tmp_path)
    model = yaml.safe_load(DRIFT.replace("  x2: 0\n", "  x2: u\n")
                           .replace("states: [x1, x2]\n", "states: [x1, x2]\ninputs: [u]\n"))
    model["controller"] = {"network": "nets/none.npz"}
    with pytest.raises(ModelFileError) as info:
        load_model(model)
    assert f"looked for {tmp_path / 'nets' / 'none.npz'}" in str(info.value)
    assert "relative to the model file" not in str(info.value)


# --- --json commands print an error as JSON on stdout too ---------------------------------

def _json_run(capsys, *argv):
    import json
    rc = main(list(argv))
    out, err = capsys.readouterr()
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return rc, json.loads(lines[0]), err


def test_verify_json_bad_model_prints_json_error(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(DRIFT + "synthesis: {horizon: -1, gamma: x}\n")
    rc, obj, err = _json_run(capsys, "verify", str(path), "--json")
    assert rc == 2 and obj["ok"] is False and obj["exit_code"] == 2
    assert [e["key"] for e in obj["errors"]] == ["synthesis.horizon", "synthesis.gamma"]
    assert obj["errors"][0]["line"] == 11 and obj["error"]["file"] == str(path)
    assert "2 errors" in err                                  # stderr keeps its message


def test_recheck_json_missing_certificate_prints_json_error(drift, tmp_path, capsys):
    rc, obj, err = _json_run(capsys, "recheck", str(drift), str(tmp_path / "none.json"),
                             "--json")
    assert rc == 2 and obj["exit_code"] == 2
    assert obj["error"]["file"] == str(tmp_path / "none.json") and "not found" in err


def test_simulate_json_summary_and_error(drift, capsys):
    rc, obj, _ = _json_run(capsys, "simulate", str(drift), "--traces", "3", "--json")
    assert rc == 0 and obj["traces"] == 3 and obj["time_points"] == 101
    assert obj["left_domain"] == 3 and obj["escaped"] == 0        # x1' = 1 for 10 s
    rc, obj, _ = _json_run(capsys, "simulate", str(drift), "--traces", "0", "--json")
    assert rc == 2 and obj["error"]["key"] == "traces"


# --- plots: slice through a point of X0; the API draws as the CLI does ---------------------

THREE = """\
symbarrier: 1
name: three
states: [x1, x2, x3]
dynamics: {x1: -x1 + x2, x2: -x2, x3: -2*x3}
sets:
  initial: INITIAL
  unsafe:  {ball: {center: [2, -2, 2], radius: 0.3}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3], x3: [-3, 3]}}
"""


@pytest.mark.parametrize("initial, where", [
    ("{union: [{ball: {center: [-1, -1, -1], radius: 0.1}}, "
     "{ball: {center: [1, 1, 1], radius: 0.1}}]}", "the centre of X0's member 1"),
    ("{union: [{inequalities: ['x1^2 + x2^2 + x3^2 <= 0.04', 'x3 >= 0.5']}, "
     "{ball: {center: [1, 1, 1], radius: 0.1}}]}", "the centre of X0's member 2"),
    ("{inequalities: ['(x1 - 1)^2 + x2^2 + x3^2 <= 0.04', '(x1 + 1)^2 + x2^2 <= 9']}",
     "a random point of X0"),
    ("{box: {x1: [0, 1], x2: [0, 1], x3: [0, 1]}}", "the centre of X0"),
])
def test_slice_point_lies_in_x0(tmp_path, initial, where):
    """The centre of a union's bounding box (0, 0, 0) misses both balls: the slice goes
    through a point of X0 instead, and says which."""
    from symbarrier.model.loader import load_model
    from symbarrier.plotting.axes import slice_point
    path = tmp_path / "m.yaml"
    path.write_text(THREE.replace("INITIAL", initial))
    spec = load_model(path)
    point, text = slice_point(spec)
    assert text == where and spec.initial.contains(point[None, :])[0]


def test_plot_caption_names_the_slice(tmp_path):
    from symbarrier.model.loader import load_model
    from symbarrier.plotting import phase_figure
    path = tmp_path / "m.yaml"
    path.write_text(THREE.replace("INITIAL", "{union: [{ball: {center: [-1, -1, -1], "
                                  "radius: 0.1}}, {ball: {center: [1, 1, 1], radius: 0.1}}]}"))
    fig = phase_figure(load_model(path), None, dims=(0, 2), grid=40)
    text = " ".join(t.get_text() for t in fig.texts)
    assert "Slice at x2 = -1 (the centre of X0's member 1)" in text


def test_api_plot_of_unsafe_certificate_draws_the_witness(drift, tmp_path, monkeypatch):
    from symbarrier import plotting
    cert = tmp_path / "u.json"
    assert main(["verify", str(drift), "--certificate", str(cert)]) == 4
    seen = {}
    real = plotting.plot_phase
    monkeypatch.setattr(plotting, "plot_phase",
                        lambda spec, tr, out, **kw: seen.update(kw, method=tr.method)
                        or real(spec, tr, out, **kw))
    out = symbarrier.plot(drift, cert, out=tmp_path / "u.png", traces=3, axes=("x2", "x1"),
                          method="rk4")
    assert out.stat().st_size > 1000
    assert seen["title"] == "drift: UNSAFE" and seen["dims"] == (1, 0)
    assert seen["method"] == "rk4" and seen["witness"][1].shape[1] == 2


@pytest.mark.parametrize("kw, key", [({"axes": "x1,zz"}, "axes"), ({"axes": 3}, "axes"),
                                     ({"method": "euler"}, "method"),
                                     ({"out_": 1}, "out_")])
def test_api_plot_checks_its_keywords(drift, tmp_path, kw, key):
    with pytest.raises(UsageError) as info:
        symbarrier.plot(drift, **{"out": tmp_path / "p.png", **kw})
    assert info.value.key == key
    assert not (tmp_path / "p.png").exists()


# --- verify --cover / --smt2-dir, export-smt2 --out, verify(certificate=, cover=, smt2_dir=):
# --- checked before any work (a name numpy would extend, a file where a folder is wanted) --

@pytest.mark.parametrize("args, words", [
    (["--cover", "c.txt"], "--cover"), (["--cover", "sub"], "--cover"),
    (["--smt2-dir", "afile"], "--smt2-dir"),
])
def test_verify_outputs_checked_first(drift, tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "afile").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["verify", str(drift), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before     # nothing written


@pytest.mark.parametrize("kw, key", [
    (dict(certificate="missing/c.json"), "certificate"), (dict(cover="c.foo"), "cover"),
    (dict(smt2_dir="afile"), "smt2_dir"), (dict(smt2_dir="afile/sub"), "smt2_dir"),
    (dict(smt2_dir=b"bytes"), "smt2_dir"),
])
def test_api_verify_outputs_checked_first(drift, tmp_path, monkeypatch, kw, key):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(UsageError) as info:
        symbarrier.verify(drift, **kw)
    assert info.value.key == key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "drift.yaml"]


SAFE_MODEL = ROOT / "models" / "benchmarks" / "hi_ord_4.yaml"


def test_smt2_dir_new_nested_folder_is_created(tmp_path):
    out = tmp_path / "a" / "b"
    cert = symbarrier.verify(SAFE_MODEL, smt2_dir=out)
    assert cert.safe
    assert (out / "lie.smt2").is_file()


def test_export_smt2_out_must_be_a_folder(tmp_path, capsys):
    cert = tmp_path / "c.json"
    assert main(["verify", str(SAFE_MODEL), "--certificate", str(cert)]) == 0
    (tmp_path / "afile").write_text("x")
    capsys.readouterr()
    assert main(["export-smt2", str(SAFE_MODEL), str(cert), "--out",
                 str(tmp_path / "afile")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a folder" in err
    assert (tmp_path / "afile").read_text() == "x"


@pytest.mark.parametrize("name", ["", "sub", "sub/"])
def test_batch_out_folder_is_refused_naming_out(tmp_path, capsys, name):
    (tmp_path / "sub").mkdir()
    target = str(tmp_path / name) if name else str(tmp_path)
    if name.endswith("/"):
        target += "/"
    batch = ROOT / "tests" / "data" / "batch_small.yaml"
    assert main(["batch", str(batch), "--out", target, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "names a folder" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


@pytest.mark.parametrize("ball, key", [
    ("{center: [0, 0], radius: 1e200}", "sets.unsafe.ball.radius"),
    ("{center: [1e200, 0], radius: 1}", "sets.unsafe.ball.center"),
])
def test_ball_too_large_for_floats_is_a_model_error(tmp_path, capsys, ball, key):
    """``|x - c|^2 <= r^2`` overflows for r > 1.3e154: refused at load, naming the key (a
    huge radius crashed verify with OverflowError; hostile review)."""
    path = tmp_path / "big.yaml"
    path.write_text(DRIFT.replace("unsafe:  {box: {x1: [0.5, 0.6], x2: [-1, 1]}}",
                                  f"unsafe:  {{ball: {ball}}}"))
    assert main(["check-model", str(path)]) == 2
    err = capsys.readouterr().err
    assert key in err and "outside_box" in err and "Traceback" not in err


def test_sdp_never_raises_on_huge_balls():
    from symbarrier.synth.sdp import Constraints, lyapunov_sdp
    A = -np.eye(2)
    inner = np.array([[0.1, 0.0], [0.0, 0.1]])
    outer = np.array([[1.0, 0.0], [0.0, 1.0]])
    con = Constraints(inner, outer, (), (("outer", np.array([0.0, 0.0]), 1e300),))
    assert lyapunov_sdp(A, np.zeros(2), np.array([1e-10, 1e-10]), con, (inner, outer),
                        (np.array([-1e-10] * 2), np.array([1e-10] * 2)), 1.0) is None


@pytest.mark.parametrize("args, words", [
    (["--certificate", "P.npz", "--cover", "P.npz"], "--certificate and --cover name the same"),
    (["--cover", "X.npz", "--smt2-dir", "X.npz"], "--cover and --smt2-dir name the same"),
    (["--cover", ""], "--cover: empty file name"),
    (["--cover", "afile/c.npz"], "afile is a file, not a folder"),
    (["--certificate", "a\0b.json"], "NUL byte"),
])
def test_verify_output_clashes_refused_before_work(drift, tmp_path, capsys, monkeypatch,
                                                   args, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    assert main(["verify", str(drift), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "drift.yaml"]


@pytest.mark.parametrize("kw, key", [
    (dict(certificate="a\0b.json"), "certificate"), (dict(smt2_dir="d\0"), "smt2_dir"),
    (dict(certificate="same.npz", cover="same.npz"), "cover"),
])
def test_api_verify_nul_bytes_and_clashes(drift, tmp_path, monkeypatch, kw, key):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UsageError) as info:
        symbarrier.verify(drift, **kw)
    assert info.value.key == key


@pytest.mark.parametrize("args, option", [
    (["--workers", "0"], "--workers"), (["--max-boxes", "0"], "--max-boxes"),
    (["--seconds", "-1"], "--seconds"),
])
def test_recheck_limits_name_the_cli_option(tmp_path, capsys, args, option):
    """Checked before the model and certificate are read, named as the user typed them."""
    assert main(["recheck", str(tmp_path / "no.yaml"), str(tmp_path / "no.json"), *args]) == 2
    err = capsys.readouterr().err
    assert f"error: {option}:" in err and "keyword argument" not in err


def test_output_clashes_through_dotdot_symlinks_smt2_files_and_the_model(tmp_path, capsys,
                                                                          monkeypatch):
    """Second hostile review: ``sub/../x.npz`` and a symbolic link name the same file, a
    certificate named ``DIR/lie.smt2`` would be overwritten by ``--smt2-dir DIR``, and
    ``--certificate MODEL`` would destroy the model; a 300-character name is a usage error
    naming the option."""
    monkeypatch.chdir(tmp_path)
    model = tmp_path / "m.yaml"
    model.write_text(DRIFT)
    (tmp_path / "sub").mkdir()
    (tmp_path / "d").mkdir()
    (tmp_path / "link.npz").symlink_to(tmp_path / "z.npz")
    cases = [(["--certificate", "x.npz", "--cover", "sub/../x.npz"], "name the same path"),
             (["--certificate", "z.npz", "--cover", "link.npz"], "name the same path"),
             (["--certificate", "d/lie.smt2", "--smt2-dir", "d"], "--smt2-dir writes a file"),
             (["--certificate", "m.yaml"], "is an input file"),
             (["--certificate", "a" * 300 + ".json"], "--certificate")]
    for args, words in cases:
        assert main(["verify", "m.yaml", *args]) == 2, args
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, (args, err)
    assert model.read_text() == DRIFT
    with pytest.raises(UsageError) as info:
        symbarrier.verify(model, certificate=model)
    assert info.value.key == "certificate"


def test_a_huge_ball_built_in_python_does_not_overflow():
    from symbarrier.system.sets import Ball
    b = Ball(np.array([0.0, 0.0]), 1e200)
    assert b.contains(np.array([[1e100, 0.0], [0.0, 0.0]])).all()


@pytest.mark.parametrize("s", [1e-12, 1e-150, 1.0, 1e100, 1e160])
def test_band_samples_at_any_scale(s):
    """``sample_band`` on ``s (x^2 + y^2 - 1)``: Newton steps and the convergence test do
    not depend on the scale (points lie on the circle), and no overflow warnings."""
    import warnings

    import casadi as ca

    from symbarrier.conditions.band import band_and_gradient, sample_band
    x = ca.SX.sym("x", 2)
    f = band_and_gradient(x, s * (x[0] ** 2 + x[1] ** 2) - s)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P = sample_band(f, np.array([-2.0, -2.0]), np.array([2.0, 2.0]),
                        np.random.default_rng(0), 500)
    assert len(P) >= 450
    assert np.max(np.abs(np.hypot(P[:, 0], P[:, 1]) - 1.0)) < 1e-8
