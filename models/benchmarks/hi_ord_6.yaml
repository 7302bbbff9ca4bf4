symbarrier: 1
name: hi_ord_6
description: FOSSIL's 6-state stiff stable linear chain hi_ord_6 (autonomous)
# Source: FOSSIL (Abate, Ahmed, Edwards, Giacobbe, Peruffo), repository oxford-oxcav/fossil,
#   dynamics: experiments/benchmarks/models.py, class HighOrd6;
#   sets: experiments/benchmarks/benchmarks_bc.py, function hi_ord_6:
#   XD = Sphere(0, 2), XI = Sphere([1]*6, 0.5), XU = Sphere([-2]*6, 0.4).
# Here X0 and U are FOSSIL's balls.  FOSSIL's domain (the ball of radius 2) is not
#   invariant: trajectories from X0 leave it (largest |x_i(t)| from 200 points of X0,
#   exact solutions, t <= 30 s: 7.09541, 3.02038, 2.97225, 3.36176, 4.86949, 20.2511), so the domain
#   is a box around an invariant ellipsoid instead (scripts/make_benchmarks.py).
# Eigenvalues of A: -797.155, -0.662795, -0.662795, -0.658971, -0.430287, -0.430287 (real parts; stiff for n = 4, 6).
# Why it is safe (evidence): V = x^T P x with A^T P + P A = -Q (Q = L L^T, L tuned
#   for a small ellipsoid), l = max V on X0 (secular equation) = 1;
#   min V on U / l = 2.099 (> 1), min V on the domain faces / l = 1.566 (> 1):
#   {V <= l} contains X0, misses U, lies inside the domain and is invariant (A is
#   Hurwitz), so no trajectory from X0 reaches U.
states: [x0, x1, x2, x3, x4, x5]
dynamics:
  x0: x1
  x1: x2
  x2: x3
  x3: x4
  x4: x5
  x5: -800*x5 - 2273*x4 - 3980*x3 - 4180*x2 - 2400*x1 - 576*x0
sets:
  initial: {ball: {center: [1, 1, 1, 1, 1, 1], radius: 0.5}}
  unsafe:  {ball: {center: [-2, -2, -2, -2, -2, -2], radius: 0.4}}
  domain:  {box: {x0: [-17, 17], x1: [-7.4, 7.4], x2: [-6.1, 6.1], x3: [-7, 7], x4: [-13, 13], x5: [-58, 58]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
