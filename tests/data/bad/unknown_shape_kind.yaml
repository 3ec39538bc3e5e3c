biooc: 1
name: reach
description: >
  Benchmark: the reference arm (models-and-scenarios.md) reaches rest-to-rest from hanging to
  a hand centre of mass at (0.05, 0.40, -0.15) m in T = 0.52 s (N = 26), joint torques bounded
  (shoulder 50, elbow 20, wrist 5 N m), anatomical limits on elbow and wrist, shoulder free;
  minimal control effort (7.2).
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: upper_arm, shape: {kind: cylinder, length: 0.30, radius: 0.045}}
    - {name: forearm, shape: {kind: cylinder, length: 0.26, radius: 0.035}}
    - {name: hand, shape: {kind: cubiod, size: [0.03, 0.08, 0.18]}}
  joints:
    - {name: shoulder, type: spherical, parent: ground, child: upper_arm,
       point_parent: [0, 0, 0], point_child: [0, 0, 0.15]}
    - {name: elbow, type: cardan, parent: upper_arm, child: forearm,
       point_parent: [0, 0, -0.15], point_child: [0, 0, 0.13], axes: [[1, 0, 0], [0, 0, 1]]}
    - {name: wrist, type: cardan, parent: forearm, child: hand,
       point_parent: [0, 0, -0.13], point_child: [0, 0, 0.09], axes: [[0, 1, 0], [1, 0, 0]]}
problem:
  steps: 26
  duration: 0.52
  final:
    rest: true
    points:
      - {body: hand, point: [0, 0, 0], target: [0.05, 0.40, -0.15]}
  actuation: {shoulder: 50, elbow: 20, wrist: 5}
  joint_limits:
    elbow: {min_deg: [0, -90], max_deg: [150, 90]}
    wrist: {min_deg: [-80, -40], max_deg: [80, 40]}
  criteria: {effort: 1.0}
solver:
  tol: 1.0e-8
