symbarrier: 1
name: finite_escape
description: >
  x' = x^2: the solution from x(0) = c > 0 is c / (1 - c t), which escapes to infinity at
  t = 1/c (from x(0) = 1 at t = 1).  Test model for quiet integrators and for traces that
  keep their points before an escape (tests/test_simulate.py).
states: [x]
dynamics:
  x: x^2
sets:
  initial: {box: {x: [-1.5, -1]}}
  unsafe:  {box: {x: [1.8, 2]}}
  domain:  {box: {x: [-2, 2]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
