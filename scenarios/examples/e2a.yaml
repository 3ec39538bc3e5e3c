biooc: 1
name: e2a
description: >
  Maas (2014) example E2a (6.18), Figs. 6.11-6.13: an arm (one homogeneous cylinder) on a
  spherical shoulder joint, lifted against gravity by the rat muscle scaled in force on a
  straight line from the trunk; one contraction over 1 s. Reports the energy error and the
  angular momentum error (6.18) about the shoulder.
example: {kind: arm_lift, stimulus: single}
simulation: {integrator: variational, dt: 1.0e-4, duration: 1.0}
