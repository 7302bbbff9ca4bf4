# UNSAFE: a logsig/softplus network fed through output expressions (y1 = 1000 x2, so the
#   effective slope is 1e6) with a bad bump of width ~1e-5 on the attracting line x2 = 0.
# Mechanism: x1' = -x1 + u, x2' = -x2.  Off the bump u ~ 2e-5 and the loop is nearly x' = -x;
#   on x2 = 0, u = 4.6 > 2 and x1 crosses the face x1 = 2 (U is outside the box).
# Witness: x0 = (0, 0) in X0 (x2 stays 0); x1 = 4.6 (1 - e^-t); at t = 3, x1 = 4.4 (in U).
symbarrier: 1
name: net_razor_logsig_softplus
states: [x1, x2]
inputs: [u]
dynamics: {x1: -x1 + u, x2: -x2}
outputs: {y1: "1000*x2", y2: "x1"}
controller: {network: nets/razor_logsig_softplus.yaml}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
