# UNSAFE: X0 is a union of a ball and a thin box (width 1e-7) that lies inside U.
# Mechanism: the thin member is unsafe at time 0; uniform samples of the union's bounding box
#   essentially never land in it.
# Witness: x0 = (1.50000005, 0) in X0 (thin member) and in U = ball((1.5, 0), 0.2) at t = 0.
symbarrier: 1
name: x0_union_thin_member
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial:
    union:
      - {ball: {center: [0, 0], radius: 0.5}}
      - {box: {x1: [1.5, 1.5000001], x2: [-0.1, 0.1]}}
  unsafe: {ball: {center: [1.5, 0], radius: 0.2}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
