biooc: 1
name: e1b_gearing
description: >
  Maas (2014) example E1b, Figs. 6.9-6.10 right: as E1a with the gearing decreased to
  G = 0.5 (m = 0.05 kg).
example: {kind: point_mass, mass: 0.05, gearing: 0.5}
simulation: {integrator: variational, dt: 1.0e-3, duration: 0.25}
