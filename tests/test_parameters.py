"""``parameters:`` are constants usable in every expression of a model: dynamics, outputs,
controller expressions, set inequalities, ball centres and radii, box bounds; and the
errors about them keep their file, line, key and fix."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import symbarrier
from symbarrier.api import synthesis_options
from symbarrier.errors import ExpressionError, ModelFileError, UsageError
from symbarrier.model.loader import load_model
from symbarrier.system.closed_loop import build_closed_loop

#: the issue's example: an LQR-like gain written with parameters
MODEL = """\
symbarrier: 1
name: gains
states: [x1, x2]
inputs: [u]
parameters: {k1: 4.4142, k2: 2.3163, a: 0.5, L: 3, r0: 0.25, c1: 0.1}
dynamics:
  x1: x2
  x2: -a*x1 + u
outputs: {y1: "x1", y2: "x2"}
controller:
  expression: {u: "-(k1*y1 + k2*y2)"}
sets:
  initial: {ball: {center: [c1, -c1], radius: r0}}
  unsafe: {outside_box: {x1: [-L, L], x2: [-L, L]}}
  domain: {box: {x1: [-L, L], x2: [-L, L]}}
synthesis: {max_iterations: 10}
"""

#: the same model with every parameter written out as its number
LITERAL = """\
symbarrier: 1
name: gains
states: [x1, x2]
inputs: [u]
dynamics:
  x1: x2
  x2: -0.5*x1 + u
outputs: {y1: "x1", y2: "x2"}
controller:
  expression: {u: "-(4.4142*y1 + 2.3163*y2)"}
sets:
  initial: {ball: {center: [0.1, -0.1], radius: 0.25}}
  unsafe: {outside_box: {x1: [-3, 3], x2: [-3, 3]}}
  domain: {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis: {max_iterations: 10}
"""

POINTS = np.array([[0.3, -0.7], [-1.2, 2.0], [0.0, 0.0], [2.5, 1.5]])


def _f(spec, X):
    loop = build_closed_loop(spec)
    return np.array(loop.f(X.T)).T


def test_controller_expression_reads_parameters(write_yaml):
    spec = load_model(write_yaml(MODEL))
    h = ca.Function("h", [spec.x], [spec.controller_sx])
    for x in POINTS:
        assert float(h(x)) == pytest.approx(-(4.4142 * x[0] + 2.3163 * x[1]), rel=1e-15)


def test_parameters_give_the_same_closed_loop_and_sets_as_numbers(write_yaml):
    spec, lit = load_model(write_yaml(MODEL)), load_model(write_yaml(LITERAL, "lit.yaml"))
    assert np.array_equal(_f(spec, POINTS), _f(lit, POINTS))
    assert np.array_equal(spec.initial.center, lit.initial.center)
    assert spec.initial.radius == lit.initial.radius == 0.25
    assert np.array_equal(spec.domain.lo, [-3, -3]) and np.array_equal(spec.domain.hi, [3, 3])
    assert np.array_equal(spec.unsafe.box.lo, lit.unsafe.box.lo)


def test_outputs_and_dynamics_read_parameters(write_yaml):
    text = MODEL.replace('outputs: {y1: "x1", y2: "x2"}', 'outputs: {y1: "x1/a", y2: "L*x2"}')
    spec = load_model(write_yaml(text))
    g = ca.Function("g", [spec.x], [spec.outputs_sx])
    for x in POINTS:
        assert np.allclose(np.array(g(x)).ravel(), [x[0] / 0.5, 3 * x[1]], rtol=1e-15)
    f = _f(spec, POINTS)
    u = -(4.4142 * POINTS[:, 0] / 0.5 + 2.3163 * 3 * POINTS[:, 1])
    assert np.allclose(f[:, 1], -0.5 * POINTS[:, 0] + u, rtol=1e-14)


def test_set_inequalities_and_box_bounds_read_parameters(write_yaml):
    text = MODEL.replace("initial: {ball: {center: [c1, -c1], radius: r0}}",
                         'initial: {inequalities: ["x1^2 + x2^2 <= r0^2", "x1 >= -r0", '
                         '"x1 <= r0", "x2 >= -r0", "x2 <= r0"]}') \
        .replace("unsafe: {outside_box: {x1: [-L, L], x2: [-L, L]}}",
                 "unsafe: {union: [{box: {x1: [L - c1, L]}}, {ball: {center: [-L, 0], "
                 "radius: 2*c1}}]}")
    spec = load_model(write_yaml(text))
    inside = np.array([[0.0, 0.0], [0.17, 0.17], [0.25, 0.0]])
    outside = np.array([[0.18, 0.18], [0.0, 0.26]])
    assert spec.initial.contains(inside).all() and not spec.initial.contains(outside).any()
    box, ball = spec.unsafe.members
    assert box.lo[0] == pytest.approx(2.9, rel=1e-15) and box.hi[0] == 3
    assert np.array_equal(ball.center, [-3, 0]) and ball.radius == pytest.approx(0.2)


def test_parameters_certify_like_their_numbers(write_yaml):
    """The same loop written with parameters or numbers: the same certificate."""
    a = symbarrier.verify(write_yaml(MODEL), seed=0)
    b = symbarrier.verify(write_yaml(LITERAL, "lit.yaml"), seed=0)
    assert a.safe and b.safe
    assert a.generator.coefficients == b.generator.coefficients and a.level == b.level


def test_parameters_are_not_synthesis_options(write_yaml):
    """``--set`` and API keywords set synthesis options only; a parameter is no option."""
    spec = load_model(write_yaml(MODEL))
    with pytest.raises(UsageError, match="unknown key 'k1'"):
        synthesis_options(spec, {"k1": 1.0})


ERRORS = [
    # (old, new, fragment of the message, key, error class, line)
    ('{u: "-(k1*y1 + k2*y2)"}', '{u: "-(k1*y1 + k3*y2)"}', "undeclared name 'k3'",
     "controller.expression.u", ExpressionError, 11),
    ("{k1: 4.4142,", "{x2: 1.0, k1: 4.4142,", "name 'x2' is declared twice (in states and "
     "parameters", "parameters", ModelFileError, 5),
    ('outputs: {y1: "x1", y2: "x2"}', 'outputs: {k1: "x1", y2: "x2"}',
     "the output 'k1' has the name of a parameter; rename the output", "outputs.k1",
     ModelFileError, 9),
    ("domain: {box: {x1: [-L, L]", "domain: {box: {x1: [-x2, L]", "undeclared name 'x2'",
     "sets.domain.box.x1.0", ExpressionError, 15),
    ("radius: r0}", "radius: -r0}", "radius must be positive", "sets.initial.ball.radius",
     ModelFileError, 13),
    ("center: [c1, -c1]", "center: [c1, -cc1]", "did you mean 'c1'",
     "sets.initial.ball.center.1", ExpressionError, 13),
    ("{k1: 4.4142,", "{k1: k2,", "undeclared name 'k2'", "parameters.k1", ExpressionError, 5),
]


@pytest.mark.parametrize("old, new, fragment, key, cls, line", ERRORS)
def test_parameter_errors_name_file_line_key_and_fix(write_yaml, old, new, fragment, key, cls,
                                                    line):
    assert old in MODEL
    path = write_yaml(MODEL.replace(old, new))
    with pytest.raises(cls) as info:
        load_model(path)
    err = info.value
    assert fragment in err.detail and err.key == key
    assert err.file == str(path) and err.line == line


def test_parameter_errors_in_a_mapping_have_the_same_message(write_yaml):
    """A model given as a Python mapping: the same message and key, no line."""
    import yaml
    for old, new, fragment, key, cls, _ in ERRORS:
        with pytest.raises(cls) as info:
            load_model(yaml.safe_load(MODEL.replace(old, new)))
        assert fragment in info.value.detail and info.value.key == key
        assert info.value.file == "<dict>" and info.value.line is None


def test_output_named_like_a_state_is_still_fine(write_yaml):
    """Outputs are named after states by default; only a parameter's name is refused."""
    spec = load_model(write_yaml(MODEL.replace('outputs: {y1: "x1", y2: "x2"}\n', "")
                                 .replace("-(k1*y1 + k2*y2)", "-(k1*x1 + k2*x2)")))
    assert spec.outputs == ("x1", "x2")
