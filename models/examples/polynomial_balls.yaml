symbarrier: 1
name: polynomial_balls
description: >
  Autonomous cubic system (no controller) with ball-shaped initial and unsafe sets.
  V = x1^2 + x2^2 gives dV/dt = -2 x1^2 - 0.5 x1^4 - 2 x2^2 - x2^4, so it is safe.
states: [x1, x2]
dynamics:
  x1: -x1 + x2 - 0.25*x1^3
  x2: -x1 - x2 - 0.5*x2^3
sets:
  initial: {ball: {center: [0.2, 0.1], radius: 0.6}}
  unsafe:  {ball: {center: [2.2, 2.2], radius: 0.5}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis:
  template: polynomial
  degree: 4
  constant_and_linear: false
  seed_traces: 60
  horizon: 5.0
