biooc: 1
name: arm_lift
description: >
  Lifting the arm with muscles, Maas (2014) sec. 9.2.2: the reference arm from hanging
  (neutral pronation) to the hand centre of mass at (0.0, 0.33, -0.30) m, rest to rest,
  T = 0.52 s, dt = 0.02 s. The elbow is driven by its seven muscles (activations in [0, 1]),
  shoulder and wrist by torques (+-10 and +-5 N m); anatomical elbow and wrist limits.
  Minimal activations and joint torques, (7.3), with weights 1 (torques) and 100
  (activations) so both parts count.
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: upper_arm, bone_radius: 0.012, shape: {kind: cylinder, length: 0.30, radius: 0.045}}
    - {name: forearm, bone_radius: 0.009, shape: {kind: cylinder, length: 0.26, radius: 0.035}}
    - {name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}}
  joints:
    - {name: shoulder, type: spherical, parent: ground, child: upper_arm,
       point_parent: [0, 0, 0], point_child: [0, 0, 0.15]}
    - {name: elbow, type: cardan, parent: upper_arm, child: forearm,
       point_parent: [0, 0, -0.15], point_child: [0, 0, 0.13], axes: [[1, 0, 0], [0, 0, 1]]}
    - {name: wrist, type: cardan, parent: forearm, child: hand,
       point_parent: [0, 0, -0.13], point_child: [0, 0, 0.09], axes: [[0, 1, 0], [1, 0, 0]]}
  # Seven elbow muscles (Table C.2). Attachment points are this project's modelling choice,
  # placed from anatomy atlases on the reference arm and tuned so that the moment arms have
  # the right signs and magnitudes within a factor of two of Murray et al. (1995) (see
  # `biooc muscles scenarios/arm_lift.yaml`). Points in the body's directors from its centre
  # of mass (upper arm: elbow at z = -0.15; forearm: elbow at z = +0.13); BRA and TRI insert
  # on the ulna, so their insertions use the elbow's pronation-independent frame (9.9).
  # l_min / l_opt = 0.25 for all muscles: with the l_opt of Table C.2 it keeps every muscle
  # in the parabolic part of (6.21) over the anatomical range (BRA is the shortest path).
  # Paths wrap (`path: smooth`, the straight line plus each surface's excess; the `line`
  # variant keeps straight lines). Wrapping surfaces: bone cylinders of 12 mm
  # (humerus) and 9 mm (forearm), which every attachment lies outside, and a 20 mm elbow
  # sphere. TRI's olecranon insertion sits 12 mm behind and 21 mm above the elbow centre,
  # so that its path wraps the back of the sphere up to about 150 deg flexion.
  muscles:
    - {name: BIC, l_opt: 0.331, pcsa_cm2: 5.1, f_max: 435.6, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.0, 0.020, 0.140]},
       insertion: {body: forearm, point: [-0.006, 0.012, 0.085]},
       source: "origin near the coracoid/supraglenoid region, insertion radial tuberosity"}
    - {name: BRD, l_opt: 0.274, pcsa_cm2: 1.2, f_max: 261.3, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.012, 0.016, -0.080]},
       insertion: {body: forearm, point: [0.012, 0.008, -0.120]},
       source: "lateral supracondylar ridge to the radial styloid"}
    - {name: ECRL, l_opt: 0.315, pcsa_cm2: 1.5, f_max: 304.9, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.022, 0.008, -0.115]},
       insertion: {body: forearm, point: [0.014, 0.004, -0.120]},
       source: "distal lateral supracondylar ridge to the distal radius (elbow part only)"}
    - {name: BRA, l_opt: 0.263, pcsa_cm2: 5.4, f_max: 987.3, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.0, 0.018, -0.020]},
       insertion: {body: forearm, point: [0.0, 0.010, 0.100], joint: elbow},
       source: "distal anterior humerus to the coronoid process of the ulna"}
    - {name: PT, l_opt: 0.150, pcsa_cm2: 2.8, f_max: 566.2, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [-0.022, 0.012, -0.140]},
       insertion: {body: forearm, point: [0.018, 0.026, -0.010]},
       source: "medial epicondyle to the lateral mid-shaft of the radius"}
    - {name: SUP, l_opt: 0.150, pcsa_cm2: 2.8, f_max: 476.0, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.022, -0.006, -0.145]},
       insertion: {body: forearm, point: [-0.020, 0.018, 0.030]},
       source: "lateral epicondyle around the radius to its anterior proximal shaft"}
    - {name: TRI, l_opt: 0.365, pcsa_cm2: 14.9, f_max: 624.3, path: smooth, l_min_ratio: 0.25, sphere_radius: 0.02,
       origin: {body: upper_arm, point: [0.0, -0.020, 0.120]},
       insertion: {body: forearm, point: [0.0, -0.012, 0.151], joint: elbow},
       source: "posterior humerus (long head simplified) to the olecranon"}
problem:
  steps: 26
  dt: 0.02
  final:
    rest: true
    points:
      - {body: hand, point: [0, 0, 0], target: [0.0, 0.33, -0.30]}
  actuation: {shoulder: 10, wrist: 5}
  activation_bounds: [0.0, 1.0]
  joint_limits:
    elbow: {min_deg: [0, -90], max_deg: [150, 90]}
    wrist: {min_deg: [-80, -40], max_deg: [80, 40]}
  criteria: {effort: 1.0, activation: 100.0}
solver:
  tol: 1.0e-8
  # 1 start: seed 0 reaches the best of 16 starts (13 of 16 within 1 %; 2026-12-24,
  # wrapping paths) (tests/data/starts_table.json, `python -m biooc.bench --starts-table 16`)
  starts: 1
criterion_overrides:
  # effort for this muscle-driven arm is the thesis' (7.3), the activations with the joint
  # torques, as the objective: the torques alone leave the muscles' co-contraction free, an
  # optimum that is not unique
  effort: {problem: {criteria: {effort: 1.0, activation: 100.0}}}
  # torque_change likewise is (7.7), the change of the activations with that of the
  # torques: alone it lets the muscles change at no cost (shotput: 6.56 alone, the
  # muscles doing the work; 246.9 with the activations' change)
  torque_change: {problem: {criteria: {torque_change: 1.0, activation_change: 100.0}}}
variants:
  # Straight muscle paths through the bones instead of wrapping ones (the default before
  # 2026-12-24; README "Muscles").
  line:
    model: {muscle_path: line}
    # 2 starts, as measured for straight paths (2026-12-17: seed 0 is 14 % above the best of
    # 16; on 2026-12-24 seed 0 ends at 0.621723 and seed 1 at the best, 0.539749)
    solver: {starts: 2}
  # Excitation-driven muscles (issue 17): the excitations are the controls and the
  # activations follow first-order dynamics with the time constants of OpenSim Moco's
  # DeGroote-Fregly muscle, 15 ms to activate and 60 ms to deactivate, from the lower
  # activation bound (README "Activation dynamics").
  activation_dynamics:
    model: {activation_dynamics: {tau_act: 0.015, tau_deact: 0.060}}
