biooc: 1
name: steering
description: >
  Steering, Maas (2014) sec. 9.2.1: the reference arm turns a steering wheel (radius 0.19 m,
  centre (-0.18, 0.45, -0.25) m, in the plane normal to e2) a quarter turn, rest to rest: the
  hand centre of mass starts at angle 0, (0.01, 0.45, -0.25) m, stays on the rim at every node
  and ends at 90 deg, (-0.18, 0.45, -0.06) m; T = 1.04 s, dt = 0.04 s; palm (-d1 of the
  hand) kept facing the wheel centre; anatomical elbow and wrist limits; joint torques
  unbounded, except +-20 N m for the joint_reaction criterion as in the thesis. The start
  posture is the one closest to hanging that puts the hand on the rim (inverse kinematics).
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: upper_arm, shape: {kind: cylinder, length: 0.30, radius: 0.045}}
    - {name: forearm, shape: {kind: cylinder, length: 0.26, radius: 0.035}}
    - {name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}}
  joints:
    - {name: shoulder, type: spherical, parent: ground, child: upper_arm,
       point_parent: [0, 0, 0], point_child: [0, 0, 0.15]}
    - {name: elbow, type: cardan, parent: upper_arm, child: forearm,
       point_parent: [0, 0, -0.15], point_child: [0, 0, 0.13], axes: [[1, 0, 0], [0, 0, 1]]}
    - {name: wrist, type: cardan, parent: forearm, child: hand,
       point_parent: [0, 0, -0.13], point_child: [0, 0, 0.09], axes: [[0, 1, 0], [1, 0, 0]]}
problem:
  steps: 26
  dt: 0.04
  initial:
    point: {body: hand, target: [0.01, 0.45, -0.25]}
    directors:
      - {body: hand, director: 1, toward: [-0.18, 0.45, -0.25], max: 0.0}
  final:
    rest: true
    points:
      - {body: hand, point: [0, 0, 0], target: [-0.18, 0.45, -0.06]}
  circle: {body: hand, center: [-0.18, 0.45, -0.25], radius: 0.19, normal: [0, 1, 0]}
  directors:
    - {body: hand, director: 1, toward: [-0.18, 0.45, -0.25], max: 0.0}
  actuation: {shoulder: null, elbow: null, wrist: null}
  joint_limits:
    elbow: {min_deg: [0, -90], max_deg: [150, 90]}
    wrist: {min_deg: [-80, -40], max_deg: [80, 40]}
  criteria: {effort: 1.0}
solver:
  tol: 1.0e-8
criterion_overrides:
  joint_reaction:
    problem: {actuation: {shoulder: 20, elbow: 20, wrist: 20}}
