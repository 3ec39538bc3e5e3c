biooc: 1
name: pendulum3
description: >
  Three-body pendulum of Maas (2014) sec. 4.3: three cylinders (length 0.3 m, radius 0.02 m,
  density 1100 kg/m^3) chained by revolute joints about e1 and hung from the origin, released
  at rest from 30, 60 and 90 deg measured from the downward vertical (absolute), i.e. joint
  angles 30, 30, 30 deg. Gravity only; dt = 1e-2 s for 5 s.
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: link1, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
    - {name: link2, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
    - {name: link3, shape: {kind: cylinder, length: 0.3, radius: 0.02}}
  joints:
    - {name: pivot, type: revolute, parent: ground, child: link1,
       point_parent: [0, 0, 0], point_child: [0, 0, 0.15], axis: [1, 0, 0]}
    - {name: joint2, type: revolute, parent: link1, child: link2,
       point_parent: [0, 0, -0.15], point_child: [0, 0, 0.15], axis: [1, 0, 0]}
    - {name: joint3, type: revolute, parent: link2, child: link3,
       point_parent: [0, 0, -0.15], point_child: [0, 0, 0.15], axis: [1, 0, 0]}
simulation:
  integrator: variational
  dt: 1.0e-9
  duration: 5.0
  initial:
    angles_deg: {pivot: [30], joint2: [30], joint3: [30]}
variants:
  rk4: {simulation: {integrator: rk4}}
  dop853: {simulation: {integrator: dop853}}
  radau: {simulation: {integrator: radau}}
