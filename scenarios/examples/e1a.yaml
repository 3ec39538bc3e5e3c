biooc: 1
name: e1a
description: >
  Maas (2014) example E1a (6.11)-(6.16), Figs. 6.3-6.8: a point mass of 0.05 kg hangs on the
  three-component rat muscle (Table C.1) with gearing G = 1, at rest in equilibrium on the
  pre-activated muscle; the stimulus (6.4) starts at t = 0 and the muscle lifts the mass.
  Run with --integrator rk4 (or dop853, radau) to compare the energy error (6.14)/(6.16).
example: {kind: point_mass, mass: 0.05, gearing: 1.0}
simulation: {integrator: variational, dt: 1.0e-3, duration: 0.25}
