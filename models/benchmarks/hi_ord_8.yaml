symbarrier: 1
name: hi_ord_8
description: FOSSIL's 8-state stiff stable linear chain hi_ord_8 (autonomous)
# Source: FOSSIL (Abate, Ahmed, Edwards, Giacobbe, Peruffo), repository oxford-oxcav/fossil,
#   dynamics: experiments/benchmarks/models.py, class HighOrd8;
#   sets: experiments/benchmarks/benchmarks_bc.py, function hi_ord_8:
#   XD = Sphere(0, 2), XI = Sphere([1]*8, 0.5), XU = Sphere([-2]*8, 0.4).
# Here X0 and U are FOSSIL's balls.  FOSSIL's domain (the ball of radius 2) is not
#   invariant: trajectories from X0 leave it (largest |x_i(t)| from 200 points of X0,
#   exact solutions, t <= 30 s: 6.91249, 3.21545, 3.20951, 5.04408, 9.33086, 23.1477, 86.7419, 593.98), so the domain
#   is a box around an invariant ellipsoid instead (scripts/make_benchmarks.py).
# Eigenvalues of A: -4, -4, -3, -3, -2, -2, -1, -1 (real parts; stiff for n = 4, 6).
# Why it is safe (evidence): V = x^T P x with A^T P + P A = -Q (Q = L L^T, L tuned
#   for a small ellipsoid), l = max V on X0 (secular equation) = 1;
#   min V on U / l = 2.12 (> 1), min V on the domain faces / l = 1.573 (> 1):
#   {V <= l} contains X0, misses U, lies inside the domain and is invariant (A is
#   Hurwitz), so no trajectory from X0 reaches U.
states: [x0, x1, x2, x3, x4, x5, x6, x7]
dynamics:
  x0: x1
  x1: x2
  x2: x3
  x3: x4
  x4: x5
  x5: x6
  x6: x7
  x7: -20*x7 - 170*x6 - 800*x5 - 2273*x4 - 3980*x3 - 4180*x2 - 2400*x1 - 576*x0
sets:
  initial: {ball: {center: [1, 1, 1, 1, 1, 1, 1, 1], radius: 0.5}}
  unsafe:  {ball: {center: [-2, -2, -2, -2, -2, -2, -2, -2], radius: 0.4}}
  domain:  {box: {x0: [-17, 17], x1: [-9, 9], x2: [-8.4, 8.4], x3: [-12, 12], x4: [-23, 23], x5: [-62, 62], x6: [-240, 240], x7: [-2000, 2000]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
