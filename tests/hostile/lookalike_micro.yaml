# UNSAFE: parameters μ (U+03BC GREEK SMALL LETTER MU) and µ (U+00B5 MICRO SIGN) look identical;
#   NFKC maps µ to μ.  The dynamics use µ (micro sign), declared as +0.5.
# Mechanism (as written): x1' = 0.5 x1 (unstable), x2' = -x2; read through NFKC without
#   normalising the declarations it becomes x1' = -x1.
# Witness: x0 = (0.2, 0) in X0; x1 = 0.2 e^(t/2); at t = 6, x1 = 4.02 (in U).
symbarrier: 1
name: lookalike_micro
states: [x1, x2]
parameters: {μ: -1.0, µ: 0.5}
dynamics: {x1: µ*x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
