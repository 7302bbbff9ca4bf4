symbarrier: 1
name: smt2_linear_tanh
description: Double integrator with a hand-written tanh state feedback (SMT-LIB export fixture)
states: [x1, x2]
inputs: [u]
dynamics:
  x1: x2
  x2: u
controller:
  expression: {u: "-tanh(x1 + 2*x2)"}
sets:
  initial: {box: {x1: [-0.5, 0.5], x2: [-0.5, 0.5]}}
  unsafe:  {outside_box: {x1: [-2, 2], x2: [-2, 2]}}
  domain:  {box: {x1: [-2, 2], x2: [-2, 2]}}
