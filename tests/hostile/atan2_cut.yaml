# UNSAFE (issue 11 item 2 reproducer): atan2 jumps by 2 pi across its branch cut (x2 = 0, x1 < 0),
#   but its derivative is smooth there, so a mean-value bound across the cut is wrong.
# Mechanism: on x2 = 0, x1 < 0: exp(atan2(0, x1) - pi) = 1, so x1' = 1e-4 x1 (unstable); just
#   below the cut the factor is exp(-2 pi) and the flow is stable.  x2' = -x2 keeps x2 = 0.
# Witness: x0 = (-0.4, 0) in X0, x1(t) = -0.4 e^(1e-4 t) reaches -2 at t = 1e4 ln 5 = 16094.4;
#   at t = 17000 x = (-2.19, 0) in U.  (x0 = (-0.4, 0.01) escapes too: open sets escape.)
symbarrier: 1
name: atan2_cut
states: [x1, x2]
dynamics:
  x1: -x1 + 1.0001*x1*exp(atan2(x2, x1) - pi)
  x2: -x2
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe:  {outside_box: {x1: [-2, 2], x2: [-2, 2.1]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2.1]}}
synthesis: {template: quadratic, seed_traces: 40, horizon: 5.0, max_iterations: 10,
            verifier_budget: {max_boxes: 30000, seconds: 60.0}}
