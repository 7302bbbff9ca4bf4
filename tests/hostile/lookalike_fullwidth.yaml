# UNSAFE (issue 11 item 5 reproducer): two parameters k and ｋ (U+FF4B FULLWIDTH LATIN SMALL
#   LETTER K).  Python's parser NFKC-normalises ｋ to k, so a parser that does not normalise the
#   declared names reads x1' = ｋ*x1 as x1' = -x1; the system as written is x1' = +x1.
# Mechanism (as written): x1' = x1 (unstable), x2' = -x2.
# Witness: x0 = (0.1, 0) in X0; x1 = 0.1 e^t; at t = 4, x1 = 5.46 (in U).
symbarrier: 1
name: lookalike_fullwidth
states: [x1, x2]
parameters: {k: -1.0, ｋ: 1.0}
dynamics: {x1: ｋ*x1, x2: -x2}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
