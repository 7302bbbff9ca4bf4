# UNSAFE: a long excursion.  The flow is contracting except on a thin strip |x2| << 0.01 around
#   x2 = 0, where it is unstable with rate 1e-3; x2' = -x2 pulls every trajectory into the strip.
# Mechanism: x1' = -x1 + 1.001 x1 exp(-(x2/0.01)^2).  On x2 = 0, x1' = 1e-3 x1, so x1 creeps
#   away from the origin for ~1600 s before it reaches the face x1 = 2 (U is outside the box).
#   Traces of 5 s see a near-stable system.
# Witness: x0 = (0.4, 0.05) in X0; x1 first shrinks (about 0.04 while |x2| > 0.01) and then grows;
#   at t = 4000 the state is at x1 > 2 (in U).  (See witnesses.yaml.)
symbarrier: 1
name: long_excursion_gauss
states: [x1, x2]
dynamics:
  x1: -x1 + 1.001*x1*exp(-(x2/0.01)^2)
  x2: -x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
