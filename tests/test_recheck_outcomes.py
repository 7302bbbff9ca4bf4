"""Issue 17 item 4: ``recheck`` has three outcomes with distinct exit codes (0 re-proved,
1 a real counterexample, 5 undecided within the budget), a default box budget derived from
the proof it re-checks, progress reports and ``--json``.

The counterexample ``recheck`` reports is checked here independently: ``W`` from the
certificate's expression with the evaluator of ``certificate_check.py``, the sets with the
numpy reader of ``test_hostile.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

import symbarrier
from symbarrier.certificate import Certificate
from symbarrier.cli import main
from symbarrier.errors import CertificateError
from symbarrier.exitcodes import UNDECIDED
from symbarrier.verifiers.recheck import (
    BOX_FACTOR,
    BOX_FALLBACK,
    BOX_FLOOR,
    default_boxes,
    recheck_query,
)

from .certificate_check import evaluate
from .conftest import MODELS
from .test_hostile import NumpyModel

BALLS = MODELS / "examples/polynomial_balls.yaml"


def _run(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def balls(tmp_path_factory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("recheck") / "balls.json"
    assert symbarrier.verify(BALLS, certificate=path).safe
    return path, json.loads(path.read_text())


def _write(tmp_path, data, name="c.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_re_proved_is_exit_0_and_json(balls):
    path, data = balls
    rc, out, err = _run(["recheck", str(BALLS), str(path)])
    assert rc == 0 and out.startswith("recheck: all conditions re-proved"), out
    rc, out, err = _run(["recheck", str(BALLS), str(path), "--json"])
    report = json.loads(out)
    assert rc == 0 and report["outcome"] == "proved" and err == ""
    names = [c["query"] for c in report["conditions"]]
    assert names == ["lie", "initial", "unsafe", "faces"]
    for c in report["conditions"]:          # the default budget: from verify's own boxes
        assert c["outcome"] == "proved"
        assert c["max_boxes"] == max(BOX_FLOOR, BOX_FACTOR * data["conditions"][c["query"]]
                                     ["boxes"])


def test_a_tiny_budget_is_undecided_exit_5_and_names_the_flag(balls):
    path, _ = balls
    rc, out, _ = _run(["recheck", str(BALLS), str(path), "--max-boxes", "2"])
    assert rc == UNDECIDED == 5
    assert "undecided within the budget (not a counterexample)" in out
    assert "raise --max-boxes" in out and "FAILED" not in out
    rc, out, _ = _run(["recheck", str(BALLS), str(path), "--max-boxes", "2", "--json"])
    report = json.loads(out)
    assert rc == 5 and report["outcome"] == "undecided"
    assert {c["outcome"] for c in report["conditions"]} == {"proved", "undecided"}
    rc, out, _ = _run(["recheck", str(BALLS), str(path), "--seconds", "1e-9"])
    assert rc == 5 and "raise --seconds" in out


def test_a_wrong_level_is_a_real_counterexample_exit_1(balls, tmp_path):
    path, data = balls
    bad = _write(tmp_path, dict(data, level=30 * data["level"]))     # reaches into U
    rc, out, _ = _run(["recheck", str(BALLS), str(bad), "--json"])
    report = json.loads(out)
    assert rc == 1 and report["outcome"] == "counterexample"
    (cex,) = [c for c in report["conditions"] if c["outcome"] == "counterexample"]
    assert cex["query"] == "unsafe" and cex["rigorous"] and cex["value"] >= 0
    p = np.array(cex["point"])
    # independent: the point is in U and W(p) <= l, so (b) "W > l on U" is violated there
    assert NumpyModel(BALLS).in_unsafe(p)
    W = evaluate(data["generator"]["expression"], {"x1": p[0], "x2": p[1]})
    assert W <= 30 * data["level"]
    rc, out, _ = _run(["recheck", str(BALLS), str(bad)])
    assert rc == 1 and "a counterexample, confirmed in arb" in out and "COUNTEREXAMPLE" in out


def test_a_float_only_counterexample_does_not_claim_arb():
    """The headline says "confirmed in arb" only when arb confirms every counterexample."""
    from symbarrier.verifiers.recheck import COUNTEREXAMPLE, RecheckReport, RecheckResult
    sure = RecheckResult("lie", COUNTEREXAMPLE, 3, 0.1, "", (0.0,), 0.5, True)
    float_only = RecheckResult("unsafe", COUNTEREXAMPLE, 3, 0.1, "", (1.0,), 0.0, False)
    assert "confirmed in arb" in RecheckReport(COUNTEREXAMPLE, (sure,)).headline()
    text = RecheckReport(COUNTEREXAMPLE, (sure, float_only)).text()
    assert "confirmed in arb" not in text.splitlines()[0]
    assert "in floating point (arb could not confirm" in text
    assert "(in floats)" in text and "(in arb and in floats)" in text


def test_nothing_to_recheck_is_bad_input(balls, tmp_path):
    _, data = balls
    unknown = _write(tmp_path, dict(data, status="unknown", reason="max_iterations"))
    rc, _, err = _run(["recheck", str(BALLS), str(unknown)])
    assert rc == 2 and "nothing to re-check" in err


def test_default_boxes_from_the_recorded_proof(balls):
    _, data = balls
    cert = Certificate.from_dict(data)
    for boxes, want in [(10, BOX_FLOOR), (50_000, 50_000 * BOX_FACTOR)]:
        c = Certificate.from_dict(dict(data, conditions={"lie": {"boxes": boxes}}))
        assert default_boxes(c, "lie") == want
    assert default_boxes(Certificate.from_dict(dict(data, conditions={})), "lie") == \
        BOX_FALLBACK
    assert default_boxes(cert, "no such condition") == BOX_FALLBACK


class _Hook:
    """A progress hook that reports at once (``after = every = 0``)."""

    after = 0.0
    every = 0.0

    def __init__(self) -> None:
        self.calls = []

    def __call__(self, info) -> None:
        self.calls.append(info)


def test_progress_reports_of_a_long_condition(balls):
    from symbarrier.conditions.from_certificate import certificate_queries
    spec = symbarrier.load_model(BALLS)
    lie = certificate_queries(spec, Certificate.load(balls[0]))[0]
    hook = _Hook()
    r = recheck_query(lie, progress=hook)
    assert r.ok and len(hook.calls) >= 2 and hook.calls[-1].done
    assert [c.boxes for c in hook.calls] == sorted(c.boxes for c in hook.calls)
    assert all(c.query == "lie" and 0 <= c.left <= 1 for c in hook.calls)
    assert hook.calls[-1].left == 0 and hook.calls[-1].boxes == r.boxes


def test_progress_goes_to_stderr_and_never_under_json(balls):
    path, _ = balls
    from symbarrier import cli
    old = cli.ProgressLine.after
    cli.ProgressLine.after = 0.0
    try:
        rc, _, err = _run(["recheck", str(BALLS), str(path), "--progress"])
        assert rc == 0 and "boxes" in err and "of the region left" in err
        rc, out, err = _run(["recheck", str(BALLS), str(path), "--json"])
        assert rc == 0 and err == "" and json.loads(out)["outcome"] == "proved"
    finally:
        cli.ProgressLine.after = old


def test_the_api_raises_for_an_edited_model(balls, tmp_path):
    path, _ = balls
    edited = tmp_path / "polynomial_balls.yaml"
    edited.write_text(BALLS.read_text().replace("seed_traces: 60", "seed_traces: 61"))
    with pytest.raises(CertificateError, match="model file or its network file changed") as info:
        symbarrier.recheck(edited, path)
    assert info.value.key == "model_sha256"
