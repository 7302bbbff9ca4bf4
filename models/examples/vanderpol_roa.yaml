symbarrier: 1
name: vanderpol_roa
description: >
  Time-reversed Van der Pol oscillator (mu = 1): the origin is stable, its region of
  attraction is bounded by an unstable limit cycle, and trajectories outside it diverge
  (in finite time) through the faces of the domain.
# Why it is safe (evidence):
#   Reversing time maps the orbits of Van der Pol onto themselves, so the Van der Pol limit
#   cycle (period 6.663, x1 in [-2.0086, 2.0086], x2 in [-2.6784, 2.6784], >= 1.53 from
#   the origin; scipy solve_ivp, rtol 1e-10) is an unstable periodic orbit here, and its
#   inside is the region of attraction of the origin (linearisation [[0, -1], [1, -1]],
#   eigenvalues -0.5 +- 0.866i).  X0 (the ball of radius 0.3 about (0.4, 0.2)) lies inside
#   the cycle, at distance >= 1.13 from it, so every trajectory from X0 stays inside the
#   cycle and never reaches the outside of the box |x1| < 3, |x2| < 3.5 (= U).
# Why paper query (4) fails for every W: the unstable cycle lies in domain \ (X0 ∪ U), and W
#   cannot strictly decrease all along a periodic orbit.  (The domain is larger than the
#   region of attraction: a certificate needs its level set inside the cycle.)
states: [x1, x2]
parameters: {mu: 1.0}
dynamics:
  x1: -x2
  x2: x1 - mu*(1 - x1^2)*x2
sets:
  initial: {ball: {center: [0.4, 0.2], radius: 0.3}}
  unsafe:  {outside_box: {x1: [-3, 3], x2: [-3.5, 3.5]}}
  domain:  {box: {x1: [-3, 3], x2: [-3.5, 3.5]}}
synthesis:
  template: quartic
  seed_traces: 100
  horizon: 10.0
  max_iterations: 15
