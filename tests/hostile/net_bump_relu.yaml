# UNSAFE: a network controller with a narrow bad bump (three relu neurons: a tent of
#   height 4 on [0.299, 0.301]).
# Mechanism: x1' = -x1 + u, x2' = 0.  Off the band u ~ 0 and x1 decays; on the band x1 tends
#   to u = 4 > 2 and crosses the face x1 = 2 (U is outside the box).  The band is 1/2000 of
#   the x2 range, so random seed traces miss it.
# Witness: x0 = (0, 0.3) in X0; x1 = u (1 - e^-t); at t = 3, x1 = 3.80 (in U).
symbarrier: 1
name: net_bump_relu
states: [x1, x2]
inputs: [u]
dynamics: {x1: -x1 + u, x2: 0}
controller: {network: nets/bump_relu.yaml}
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
