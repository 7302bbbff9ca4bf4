symbarrier: 1
name: overlap
description: X0 overlaps U, so it must never be certified
states: [x1, x2]
dynamics: {x1: -x1 + x2, x2: -x1 - x2}
sets:
  initial: {ball: {center: [1.0, 1.0], radius: 0.6}}
  unsafe:  {ball: {center: [1.5, 1.5], radius: 0.4}}
  domain:  {box: {x1: [-3, 3], x2: [-3, 3]}}
synthesis: {seed_traces: 30, horizon: 5.0}
