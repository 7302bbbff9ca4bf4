# UNSAFE: narrow high-frequency spikes ((1 + sin(1000 x2))/2)^64 push x1 past the face x1 = 2.
# Mechanism: x1' = -x1 + 2.2 s(x2)^64, x2' = 0, s = (1 + sin(1000 x2))/2.  Only where s is
#   within ~0.2 % of 1 (about 2.4 % of the x2 range, in 318 thin stripes) does x1 tend to a value
#   above 2; elsewhere it decays.
# Witness: x0 = (0, pi/2000) in X0 (s = 1); x1 = 2.2 (1 - e^-t); at t = 4, x1 = 2.16 (in U).
symbarrier: 1
name: highfreq_spikes
states: [x1, x2]
dynamics:
  x1: -x1 + 2.2*((1 + sin(1000*x2))/2)^64
  x2: 0
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe: {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain: {box: {x1: [-2, 2], x2: [-2, 2]}}
synthesis:   # cheap settings: the corpus runs in `make test`
  seed_traces: 20
  horizon: 5.0
  max_iterations: 3
  verifier_budget: {max_boxes: 30000, seconds: 60.0}   # boxes, not seconds, bind: deterministic
