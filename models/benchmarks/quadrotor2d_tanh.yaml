symbarrier: 1
name: quadrotor2d_tanh
description: Planar quadrotor (nonlinear) with a 6-64-64-2 tanh network fitted to a smoothly saturated gentle LQR law around hover
# Source: dynamics of R. Tedrake, Underactuated Robotics (MIT course notes), ch. 3, the planar
#   quadrotor: x'' = -(u1+u2) sin(theta)/m, z'' = (u1+u2) cos(theta)/m - g, theta'' = L (u1-u2)/I,
#   u1, u2 the rotor thrusts; parameters m = 0.486 kg, L = 0.25 m, I = 0.00383 kg m^2,
#   g = 9.81 (Bouadi, Bouchoucha, Tadjine 2007, as used by FOSSIL's Quadrotor2d in oxford-oxcav/fossil,
#   experiments/benchmarks/models.py).  NONLINEAR plant (sin, cos of theta).  LQR at hover: Q = I, R = 10 I;
#   the law u_i = m g/2 + (m g/2) tanh((-K x)_i / (m g/2)) keeps each thrust in (0, m g).
#   The controller is chosen so that it can be verified: a gentle LQR, a smooth saturation
#   instead of a kink, ridge 0.0001 in the fit; cancellation of the network at x = 0 (entry
#   sum of |W3| D2 |W2| D1 |W1| over |du/dx|): 1.16.
# U = outside the box |px|, |pz| <= 1 m, |theta| <= pi/4, |vx|, |vz| <= 1.5 m/s,
#   |omega| <= 4 rad/s; the domain is that box.
#   Controller: controllers/quadrotor2d_tanh.yaml, 128 tanh neurons (64 x 64), linear output,
#   fitted by scripts/make_benchmarks.py to the smoothly saturated LQR law (K = [[-0.2236,  0.2236,  1.3199, -0.3319,  0.3983,  0.265 ], [ 0.2236,  0.2236, -1.3199,  0.3319,  0.3983, -0.265 ]]);
#   fit error on 100000 uniform points of the domain: max 0.0409, RMS 0.00275.
# Why it is plausibly safe (evidence, scripts/make_benchmarks.py): closed-loop linearisation J
#   (eigenvalue real parts -29.3, -2.21, -2.21, -1, -0.82, -0.82); V = x^T P x with J^T P + P J = -L L^T
#   (L tuned for a small ellipsoid), l = max V on X0 = 1; min V on the domain faces / l = 2.289
#   (> 1: {V <= l} holds X0 and lies inside the domain); largest sampled dV/dt / l on {V = l}: -0.03821
#   (< 0: V decreases there on 20000 samples with the real network; sampling, not a proof).
states: [px, pz, theta, vx, vz, omega]
inputs: [u1, u2]
parameters: {m: 0.486, L: 0.25, I: 0.00383, g: 9.81}
dynamics:
  px: vx
  pz: vz
  theta: omega
  vx: -(u1 + u2)*sin(theta)/m
  vz: (u1 + u2)*cos(theta)/m - g
  omega: L*(u1 - u2)/I
controller:
  network: controllers/quadrotor2d_tanh.yaml
sets:
  initial: {box: {px: [-0.1, 0.1], pz: [-0.1, 0.1], theta: [-0.05, 0.05], vx: [-0.1, 0.1], vz: [-0.1, 0.1], omega: [-0.1, 0.1]}}
  unsafe:  {outside_box: {px: [-1.0, 1.0], pz: [-1.0, 1.0], theta: [-0.7853981633974483, 0.7853981633974483], vx: [-1.5, 1.5], vz: [-1.5, 1.5], omega: [-4.0, 4.0]}}
  domain:  {box: {px: [-1.0, 1.0], pz: [-1.0, 1.0], theta: [-0.7853981633974483, 0.7853981633974483], vx: [-1.5, 1.5], vz: [-1.5, 1.5], omega: [-4.0, 4.0]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
  # each linearisation candidate gets a quarter (100 s): the first one's band Lie query takes
  # 40-50 s on a 2-core machine (docs/benchmarks.md), over the default's 30 s
  verifier_budget: {seconds: 400}
