biooc: 1
name: e1b_mass
description: >
  Maas (2014) example E1b, Figs. 6.9-6.10 left: as E1a with the mass increased to 0.2 kg
  (G = 1), 0.4 s.
example: {kind: point_mass, mass: 0.2, gearing: 1.0}
simulation: {integrator: variational, dt: 1.0e-3, duration: 0.4}
