biooc: 1
name: pyramids_cardan
description: >
  Two equal square pyramids (base 0.2 m, height 0.3 m, density 1100 kg/m^3) joined at their
  apexes by a cardan joint, Maas (2014) sec. 5.2.4. Pyramid 1 (apex up) is free in space,
  pyramid 2 (apex down) sits on it; cardan axes d1 of pyramid 1 and d2 of pyramid 2. No
  gravity. The base case is the joint-torque case of Figs. 5.14-5.17 (25 s, dt 0.05 s): a body
  torque on pyramid 1 and torques about both cardan axes, relative velocity formulation.
  Variants: torque_independent (same loads, independent formulation), velocity_relative and
  velocity_independent (Figs. 5.6-5.13: no loads, initial angular velocity of pyramid 1 about
  the first cardan axis, 2.5 s), velocity_relative_compensated (Fig. 5.8: the relative
  formulation with the opposite initial rate on the first cardan axis).
  The apex lies 3/4 of the height (0.225 m) from the centre of mass. The loads are small
  enough that the motion is not chaotic over 25 s (with twice these loads round-off grows
  to 1e-5 m between the two formulations, which are identical in exact arithmetic).
model:
  gravity: [0, 0, 0]
  formulation: relative
  reference_point: [0, 0, 0]
  bodies:
    - {name: pyramid1, shape: {kind: pyramid, base: 0.2, height: 0.3}}
    - {name: pyramid2, shape: {kind: pyramid, base: 0.2, height: 0.3}}
  joints:
    - {name: float, type: free, parent: ground, child: pyramid1}
    - {name: cardan, type: cardan, parent: pyramid1, child: pyramid2,
       point_parent: [0, 0, 0.225], point_child: [0, 0, -0.225],
       axes: [[1, 0, 0], [0, 1, 0]]}
simulation:
  integrator: variational
  dt: 0.05
  duration: 25.0
  initial:
    position: {float: [0, 0, 0]}
  loads:
    - joint: float
      torque: [0, 0, 0, 0.002, 0.001, 0.003]
    - joint: cardan
      torque: {amplitude: [0.003, 0.002], frequency_hz: 0.1}
variants:
  torque_independent:
    model: {formulation: independent}
  velocity_relative:
    simulation: {dt: 0.01, duration: 2.5, loads: [],
                 initial: {velocity: {float: [0, 0, 0, 2.0, 0, 0]}}}
  velocity_independent:
    model: {formulation: independent}
    simulation: {dt: 0.01, duration: 2.5, loads: [],
                 initial: {velocity: {float: [0, 0, 0, 2.0, 0, 0]}}}
  velocity_relative_compensated:
    simulation: {dt: 0.01, duration: 2.5, loads: [],
                 initial: {velocity: {float: [0, 0, 0, 2.0, 0, 0], cardan: [-2.0, 0]}}}
