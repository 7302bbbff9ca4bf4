symbarrier: 1
name: vanderpol_cycle
description: >
  Van der Pol oscillator (mu = 1): every trajectory but the equilibrium at the origin
  converges to a stable limit cycle, which runs through domain \ (X0 ∪ U).
# Why it is safe (evidence):
#   Van der Pol is a Lienard system; by Lienard's theorem it has exactly one periodic orbit
#   (the limit cycle), which attracts every trajectory except the unstable equilibrium at
#   the origin.  Numerically (scipy solve_ivp, rtol 1e-10) the cycle has period 6.663 and
#   spans x1 in [-2.0086, 2.0086], x2 in [-2.6784, 2.6784]; it stays >= 1.53 from the
#   origin.  X0 (the ball of radius 0.25 about (1, 0.5)) lies inside the closed cycle, at
#   distance >= 0.70 from it.  Orbits cannot cross, so every trajectory from X0 stays inside
#   the cycle, i.e. within |x1| <= 2.01, |x2| <= 2.68, strictly inside the box |x1| < 3,
#   |x2| < 4 whose outside is U.
# Why paper query (4) fails for every W: grad W . f = 0 at the equilibrium (0, 0), which lies
#   in domain \ (X0 ∪ U); and W cannot strictly decrease all along a periodic orbit.
# Why a quadratic level set cannot work: for W = a x1^2 + b x1 x2 + c x2^2 with {W <= 1} a
#   bounded ellipse (a, c > 0), on {W = 1}: at x2 = 0, dW/dt = -b x1^2 (needs b > 0); at
#   x1 = 0, dW/dt = (b + 2 c mu) x2^2 (needs b < -2 c mu < 0).  The quartic template finds
#   a level set that hugs the cycle (tests/test_level_set.py checks both).
states: [x1, x2]
parameters: {mu: 1.0}
dynamics:
  x1: x2
  x2: mu*(1 - x1^2)*x2 - x1
sets:
  initial: {ball: {center: [1.0, 0.5], radius: 0.25}}
  unsafe:  {outside_box: {x1: [-3, 3], x2: [-4, 4]}}
  domain:  {box: {x1: [-3, 3], x2: [-4, 4]}}
synthesis:
  template: quartic
  seed_traces: 100
  horizon: 10.0
  max_iterations: 15
