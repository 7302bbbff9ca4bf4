symbarrier: 1
name: dubins_tansig_700
description: Dubins car path following, 700-neuron tansig controller trained with CMA-ES (seed 0)
states: [d_err, theta_err]
inputs: [u]
parameters: {V: 1.0, theta_r: 0.7853981633974483}
dynamics:
  d_err: -V*sin(theta_r - theta_err)*cos(theta_r) + V*cos(theta_r - theta_err)*sin(theta_r)
  theta_err: -u
outputs: [d_err, theta_err]
controller:
  network: controllers/dubins_tansig_700.yaml
sets:
  initial: {box: {d_err: [-1, 1], theta_err: [-pi/16, pi/16]}}
  unsafe:  {outside_box: {d_err: [-5, 5], theta_err: [-(pi/2 - 0.01), pi/2 - 0.01]}}
  domain:  {box: {d_err: [-5, 5], theta_err: [-(pi/2 - 0.01), pi/2 - 0.01]}}
synthesis:
  template: quadratic
  seed_traces: 100
  horizon: 10.0
  gamma: 1.0e-6
  max_iterations: 20
  verifier: interval
