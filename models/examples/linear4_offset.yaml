symbarrier: 1
name: linear4_offset
description: >
  Two spring-coupled carts (positions x1, x3; velocities x2, x4) under linear state feedback.
  The equilibrium (the origin) lies outside X0, so paper query (4) cannot hold there.
# Why it is safe (evidence):
#   The closed loop is dx/dt = A x with
#     A = [[0, 1, 0, 0], [-1.5, -1.2, 0.5, 0], [0, 0, 0, 1], [0.5, 0, -1.5, -1.2]],
#   eigenvalues -0.6 +- 1.2806i and -0.6 +- 0.8i (Hurwitz).  V = x^T P x with
#   A^T P + P A = -I (scipy.linalg.solve_continuous_lyapunov) decreases everywhere but at
#   the origin.  max V over the 16 corners of the X0 box (V is convex) is 7.4026, and
#   min V over the faces of the box |x_i| <= 4 is min_i 16 / (P^-1)_ii = 9.9133.  So the
#   ellipsoid {V <= 8.5} contains X0, stays strictly inside the box, and is invariant:
#   no trajectory from X0 reaches U.  (Trajectories from the corners of X0 stay within
#   |x_i| <= 2.01 over 20 s.)
# Why paper query (4) fails for every W: f(0) = 0, so grad W . f = 0 > -gamma at the origin,
#   which lies in domain \ (X0 ∪ U).
states: [x1, x2, x3, x4]
inputs: [u1, u2]
parameters: {k: 0.5}
dynamics:
  x1: x2
  x2: u1 + k*(x3 - x1)
  x3: x4
  x4: u2 + k*(x1 - x3)
controller:
  expression: {u1: "-x1 - 1.2*x2", u2: "-x3 - 1.2*x4"}
sets:
  initial: {box: {x1: [1.5, 2.0], x2: [-0.25, 0.25], x3: [-0.75, -0.25], x4: [-0.25, 0.25]}}
  unsafe:  {outside_box: {x1: [-4, 4], x2: [-4, 4], x3: [-4, 4], x4: [-4, 4]}}
  domain:  {box: {x1: [-4, 4], x2: [-4, 4], x3: [-4, 4], x4: [-4, 4]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
  max_iterations: 10
