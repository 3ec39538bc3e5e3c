biooc: 1
name: e2b
description: >
  Maas (2014) example E2b, Fig. 6.14: the arm of E2a under a periodic contraction-relaxation
  (square-wave stimulus of period 1 s) over 100 s: 1e6 steps, several minutes.
example: {kind: arm_lift, stimulus: square, period: 1.0}
simulation: {integrator: variational, dt: 1.0e-4, duration: 100.0}
