symbarrier: 1
name: duffing_escape
description: >
  Duffing oscillator x'' = -delta x' - alpha x - beta x^3 + u with a destabilising controller
  u = 2 x^3 (it flips the hardening cubic into a softening one, x'' ~ beta x^3 far out):
  the origin is still a stable focus (X0 lies well inside its basin, whose saddles are at
  x1 = +-1), but trajectories with enough energy escape to infinity in finite time.  Test model for quiet integrators and kept escape prefixes
  (tests/test_simulate.py, tests/test_plot.py).
states: [x1, x2]
inputs: [u]
parameters: {delta: 0.3, alpha: 1.0, beta: 1.0}
dynamics:
  x1: x2
  x2: -delta*x2 - alpha*x1 - beta*x1^3 + u
controller:
  expression: {u: "2*x1^3"}
sets:
  initial: {ball: {center: [0, 0], radius: 0.3}}
  unsafe:  {outside_box: {x1: [-3, 3], x2: [-3, 3]}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis:
  template: quadratic
  seed_traces: 20
  horizon: 10.0
  max_iterations: 2
