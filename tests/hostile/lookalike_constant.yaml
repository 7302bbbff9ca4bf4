# UNSAFE: a parameter ｅ (U+FF45 FULLWIDTH LATIN SMALL LETTER E) = 1; Python's parser reads it
#   as e, and e is the built-in constant 2.71828..., so a parser that does not normalise the
#   declared names silently uses Euler's number.
# Mechanism (as written): x1' = -ｅ x1 + 2.5 x1 = 1.5 x1 (unstable), x2' = -x2; read with
#   e = 2.718 it is x1' = -0.218 x1 (stable).
# Witness: x0 = (0.1, 0) in X0; x1 = 0.1 e^(1.5 t); at t = 3, x1 = 9.0 (in U).
symbarrier: 1
name: lookalike_constant
states: [x1, x2]
parameters: {ｅ: 1.0}
dynamics: {x1: -ｅ*x1 + 2.5*x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
