symbarrier: 1
name: hi_ord_4
description: FOSSIL's 4-state stiff stable linear chain hi_ord_4 (autonomous)
# Source: FOSSIL (Abate, Ahmed, Edwards, Giacobbe, Peruffo), repository oxford-oxcav/fossil,
#   dynamics: experiments/benchmarks/models.py, class HighOrd4;
#   sets: experiments/benchmarks/benchmarks_bc.py, function hi_ord_4:
#   XD = Sphere(0, 2), XI = Sphere([1]*4, 0.5), XU = Sphere([-2]*4, 0.4).
# Here X0 and U are FOSSIL's balls.  FOSSIL's domain (the ball of radius 2) is not
#   invariant: trajectories from X0 leave it (largest |x_i(t)| from 200 points of X0,
#   exact solutions, t <= 30 s: 4.59302, 1.81337, 1.47502, 2.34289), so the domain
#   is a box around an invariant ellipsoid instead (scripts/make_benchmarks.py).
# Eigenvalues of A: -3978.95, -0.430472, -0.309952, -0.309952 (real parts; stiff for n = 4, 6).
# Why it is safe (evidence): V = x^T P x with A^T P + P A = -Q (Q = L L^T, L tuned
#   for a small ellipsoid), l = max V on X0 (secular equation) = 1;
#   min V on U / l = 1.905 (> 1), min V on the domain faces / l = 1.581 (> 1):
#   {V <= l} contains X0, misses U, lies inside the domain and is invariant (A is
#   Hurwitz), so no trajectory from X0 reaches U.
states: [x0, x1, x2, x3]
dynamics:
  x0: x1
  x1: x2
  x2: x3
  x3: -3980*x3 - 4180*x2 - 2400*x1 - 576*x0
sets:
  initial: {ball: {center: [1, 1, 1, 1], radius: 0.5}}
  unsafe:  {ball: {center: [-2, -2, -2, -2], radius: 0.4}}
  domain:  {box: {x0: [-12, 12], x1: [-4, 4], x2: [-3.7, 3.7], x3: [-7.4, 7.4]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
