biooc: 1
name: arm26_reach
description: >
  OpenSim's arm26 (models/arm26.osim, imported; credit in models/README.md) reaches rest to
  rest from r_shoulder_elev = 0, r_elbow_flex = 15 deg until the point (0, -0.24, 0) of
  r_ulna_radius_hand (OpenSim body frame) is where it is at r_shoulder_elev = 45 deg,
  r_elbow_flex = 90 deg; T = 0.4 s, N = 40 steps. Six muscles (Hill, rigid tendon,
  activations in [0.01, 1]) and a reserve torque of +-5 N m per coordinate; coordinates within
  their ranges (joint limits from the model). Objective sum over steps of
  dt (sum_m a_m^2 + sum_j tau_j^2): the criteria activation and effort are 1/2 dt sum, so both
  weigh 2. Frames: biooc's e1, e2, e3 are OpenSim's z, x, y.
model:
  osim: ../models/arm26.osim
problem:
  steps: 40
  duration: 0.4
  initial:
    angles_deg: {r_shoulder: [0], r_elbow: [15]}
  final:
    rest: true
    points:
      # (0, -0.24, 0) in the OpenSim body frame, whose mass centre is at (0, -0.181479, 0);
      # directors (z, x, y) from the mass centre. The target is its position at 45 / 90 deg,
      # (0.144401, 0.361834, 0.759115) m to the digits of the reference page, here in full:
      # a 2-dof arm reaches only the points of a surface, so a rounded target is missed
      - {body: r_ulna_radius_hand, point: [0, 0, -0.058521],
         target: [0.14440078618251, 0.361833932165215, 0.759115011012725]}
  actuation: {r_shoulder: 5, r_elbow: 5}
  activation_bounds: [0.01, 1.0]
  criteria: {effort: 2.0, activation: 2.0}
solver:
  tol: 1.0e-8
  # 4 starts (tests/data/starts_table.json, `python -m biooc.bench --starts-table 16`): all 16
  # succeed, seeds 1, 3 and 12 at the best, 0.531521, 7 at 0.540265 (1.6 % higher), 6 at
  # 0.80-1.01. K = 2 is the smallest whose best is within 0.5 % of the best of 16; 4 holds
  # two of the three seeds that reach it, against another machine's round-off
  starts: 4
criterion_overrides:
  # effort for this muscle-driven arm is (7.3), the activations with the joint torques, as
  # the objective: the torques alone leave the muscles' co-contraction free, an optimum that
  # is not unique
  effort: {problem: {criteria: {effort: 2.0, activation: 2.0}}}
  # torque_change likewise is (7.7), the change of the activations with that of the
  # torques: alone it lets the muscles change at no cost (shotput: 6.56 alone, the
  # muscles doing the work; 246.9 with the activations' change)
  torque_change: {problem: {criteria: {torque_change: 2.0, activation_change: 2.0}}}
variants:
  # Excitation-driven muscles (issue 17): the excitations are the controls and the
  # activations follow first-order dynamics with the time constants of OpenSim Moco's
  # DeGroote-Fregly muscle, as in every muscle scenario (arm26.osim gives its Thelen2003 muscles
  # 10 ms and 40 ms, not used: biooc reads no activation dynamics from a model), from
  # the lower activation bound (README "Activation dynamics"). From the plain guess, as every
  # muscle scenario: seeds 0-3 all Solve_Succeeded at 0.846941 (7 of seeds 0-7; seed 4
  # Restoration_Failed); a continuation (solver.continuation: activation_dynamics) ended
  # higher before TRIlongglen's quadrant, at 0.862536 from 11 of 12 seeds.
  activation_dynamics:
    model: {activation_dynamics: {tau_act: 0.015, tau_deact: 0.060}}
