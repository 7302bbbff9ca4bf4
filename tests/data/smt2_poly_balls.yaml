symbarrier: 1
name: smt2_poly_balls
description: Polynomial autonomous system with ball-shaped initial and unsafe sets (SMT-LIB export fixture)
states: [x1, x2]
dynamics:
  x1: -x1 + x2
  x2: -x1 - x2 - x2^3
sets:
  initial: {ball: {center: [0, 0], radius: 0.5}}
  unsafe:  {ball: {center: [1.5, 1.5], radius: 0.5}}
  domain:  {box: {x1: [-2.5, 2.5], x2: [-2.5, 2.5]}}
