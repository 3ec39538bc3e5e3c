biooc: 1
name: shotput
description: >
  Shot put, Maas (2014) sec. 9.2.4.2: as throw with a 7.257 kg shot at the hand's centre of
  mass, wrist torques +-10 N m and a torque effort bound of 400 N^2 m^2 s.
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: upper_arm, bone_radius: 0.012, shape: {kind: cylinder, length: 0.30, radius: 0.045}}
    - {name: forearm, bone_radius: 0.009, shape: {kind: cylinder, length: 0.26, radius: 0.035}}
    - {name: hand, shape: {kind: cuboid, size: [0.03, 0.08, 0.18]}, payload: 7.257}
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
  steps: 15
  dt_range: [0.0175, 0.0225]
  # at most 20 deg per step in every joint coordinate: left free, the optimum flails the arm
  # through 100 deg per step at the end, where the integrator's error supplies energy
  max_increment_deg: 20
  initial:
    angles_deg: {elbow: [90, 0]}
  final:
    rest: false
    directors:
      - {body: hand, director: 1, direction: [0, 1, 0], max: -0.7}
  half_spaces:
    - {body: hand, normal: [0, 1, 0], offset: 0.2, nodes: final}
    - {body: hand, normal: [0, 0, 1], offset: 0.2, nodes: final}
    - {body: upper_arm, normal: [1, 0, 0], offset: 0.0, nodes: all}
    - {body: forearm, normal: [1, 0, 0], offset: 0.0, nodes: all}
    - {body: hand, normal: [1, 0, 0], offset: 0.0, nodes: all}
  actuation: {shoulder: 50, wrist: 10}
  activation_bounds: [0.0, 1.0]
  joint_limits:
    elbow: {min_deg: [0, -90], max_deg: [180, 90]}
    wrist: {min_deg: [-90, -90], max_deg: [90, 90]}
  effort_max: 400
  criteria:
    throw_distance: {weight: 1.0, body: hand, point: [0, 0, 0], direction: [0, 1, 1]}
solver:
  tol: 1.0e-8
  # 3 starts: the best of 16 starts (seed 2; seed 0 within 0.41 %, so K = 1 by the 0.5 %
  # rule; 2026-12-24, wrapping paths) (tests/data/starts_table.json, `python -m biooc.bench --starts-table 16`)
  starts: 3
criterion_overrides:
  # effort for this muscle-driven arm is the thesis' (7.3), the activations with the joint
  # torques (weight 100, as the lifting scenarios): the torques alone leave the muscles'
  # co-contraction free, an optimum that is not unique (throw's did not converge in 3000
  # Ipopt iterations; with the activations 139)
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
  # The same task on a mesh four times finer (N = 60 over the same range of durations) with
  # the joint speed bound at 2571 deg/s (11.25 deg per 4.4-5.6 ms step, i.e. 45 deg per step
  # of the N = 15 mesh). At N = 15 only 20 deg per step keeps every step accurate; on this
  # mesh the faster release is resolved (one interval of the continuous dynamics from each
  # node stays within 1 mm of the next node; README "How fast does the reference arm throw").
  fine:
    problem: {steps: 60, dt_range: [0.004375, 0.005625], max_increment_deg: 11.25}
  # Excitation-driven muscles (issue 17): the excitations are the controls and the
  # activations follow first-order dynamics with the time constants of OpenSim Moco's
  # DeGroote-Fregly muscle, 15 ms to activate and 60 ms to deactivate, from the lower
  # activation bound (README "Activation dynamics").
  activation_dynamics:
    model: {activation_dynamics: {tau_act: 0.015, tau_deact: 0.060}}
  fine_activation_dynamics:
    model: {activation_dynamics: {tau_act: 0.015, tau_deact: 0.060}}
    problem: {steps: 60, dt_range: [0.004375, 0.005625], max_increment_deg: 11.25}
  # Halfway to `fine` (issue 17): N = 30 over the same range of durations with the joint speed
  # bound at 22.5 deg per 8.75-11.25 ms step (45 deg per step of the N = 15 mesh, as `fine`).
  refined:
    problem: {steps: 30, dt_range: [0.00875, 0.01125], max_increment_deg: 22.5}
  # Start it from the `refined` result (`biooc solve ... --starts 1 --init REFINED.h5`):
  # from it 213 (shot put) to 290 (throw) iterations; from the plain guess the throw takes
  # 1588 to a slower optimum (README "Activation dynamics").
  refined_activation_dynamics:
    model: {activation_dynamics: {tau_act: 0.015, tau_deact: 0.060}}
    problem: {steps: 30, dt_range: [0.00875, 0.01125], max_increment_deg: 22.5}
