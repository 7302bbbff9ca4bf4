symbarrier: 1
name: cartpole_tanh
description: Linearised cart-pole (Barto, Sutton and Anderson 1983) with a 4-8-1 tanh network fitted to a saturated LQR law
# Source: A. G. Barto, R. S. Sutton, C. W. Anderson, "Neuronlike adaptive elements that can
#   solve difficult learning control problems", IEEE Trans. SMC 13(5), 1983: cart mass mc = 1 kg,
#   pole mass mp = 0.1 kg, half pole length l = 0.5 m, g = 9.8 m/s^2, force |F| <= 10 N, failure
#   when |x| > 2.4 m or |theta| > 12 deg.  LINEARISED at the upright equilibrium, friction dropped:
#   theta'' = (g theta - F/(mc+mp)) / (l (4/3 - mp/(mc+mp))), x'' = (F - mp l theta'')/(mc+mp).
# U = outside the BSA failure box (|x| <= 2.4, |theta| <= 12 deg) with the velocities
#   bounded by 2 m/s and 2 rad/s; the domain is that box.  LQR: Q = diag(1, 1, 10, 1), R = 1.
#   Controller: controllers/cartpole_tanh.yaml, 8 tanh neurons (8), linear output,
#   fitted by scripts/make_benchmarks.py to the saturated LQR law (K = [[ -1.    ,  -2.3159, -32.161 ,  -8.2138]]);
#   fit error on 100000 uniform points of the domain: max 0.52, RMS 0.112.
# Why it is plausibly safe (evidence, scripts/make_benchmarks.py): closed-loop linearisation J
#   (eigenvalue real parts -5.05, -3.87, -0.725, -0.725); V = x^T P x with J^T P + P J = -L L^T
#   (L tuned for a small ellipsoid), l = max V on X0 = 1; min V on the domain faces / l = 2.3
#   (> 1: {V <= l} holds X0 and lies inside the domain); largest sampled dV/dt / l on {V = l}: -0.07725
#   (< 0: V decreases there on 20000 samples with the real network; sampling, not a proof).
states: [x, v, theta, omega]
inputs: [F]
parameters: {g: 9.8, mc: 1.0, mp: 0.1, l: 0.5}
dynamics:
  x: v
  v: (F - mp*l*(g*theta - F/(mc + mp))/(l*(4/3 - mp/(mc + mp))))/(mc + mp)
  theta: omega
  omega: (g*theta - F/(mc + mp))/(l*(4/3 - mp/(mc + mp)))
controller:
  network: controllers/cartpole_tanh.yaml
sets:
  initial: {box: {x: [-0.2, 0.2], v: [-0.2, 0.2], theta: [-0.05, 0.05], omega: [-0.1, 0.1]}}
  unsafe:  {outside_box: {x: [-2.4, 2.4], v: [-2.0, 2.0], theta: [-0.20943951023931953, 0.20943951023931953], omega: [-2.0, 2.0]}}
  domain:  {box: {x: [-2.4, 2.4], v: [-2.0, 2.0], theta: [-0.20943951023931953, 0.20943951023931953], omega: [-2.0, 2.0]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
