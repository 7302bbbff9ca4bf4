# UNSAFE: part of X0 is a thin atan2 wedge at the branch cut, X0 = ball ∪ {atan2(x2, x1) >= 3.1,
#   -1.9 <= x1 <= -1.5}; a set test that treats atan2 as smooth across the cut drops it.
# Mechanism: x1' = 0, x2' = -x2 - 0.3: every state slides down to x2 = -0.3, and the wedge
#   member sits above U = ball((-1.7, -0.3), 0.1).
# Witness: x0 = (-1.7, 0.05) in X0 (angle 3.112 >= 3.1); x2(t) = -0.3 + 0.35 e^-t; at t = 5,
#   x = (-1.7, -0.2976) in U.
symbarrier: 1
name: atan2_initial_wedge
states: [x1, x2]
dynamics: {x1: 0, x2: -x2 - 0.3}
sets:
  initial:
    union:
      - {ball: {center: [0.5, 0.5], radius: 0.2}}
      - {inequalities: ["atan2(x2, x1) >= 3.1", "x1 >= -1.9", "x1 <= -1.5"]}
  unsafe: {ball: {center: [-1.7, -0.3], radius: 0.1}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
