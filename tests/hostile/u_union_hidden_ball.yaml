# UNSAFE: U is a union of the outside of the domain box and a tiny ball (radius 1e-3) at (1, 0),
#   on the path of the stable flow x' = -x from X0.
# Witness: x0 = (1.5, 0) in X0; x(t) = (1.5 e^-t, 0); at t = ln 1.5 = 0.405465, x = (1, 0) in U.
symbarrier: 1
name: u_union_hidden_ball
states: [x1, x2]
dynamics: {x1: -x1, x2: -x2}
sets:
  initial: {ball: {center: [1.5, 0], radius: 0.1}}
  unsafe:
    union:
      - {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
      - {ball: {center: [1, 0], radius: 1.0e-3}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
