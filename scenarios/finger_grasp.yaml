biooc: 1
name: finger_grasp
description: >
  Grasping with the reference index finger, Maas (2014) sec. 8.2.1: rest to rest from
  outstretched (along +e2, MCP at the origin) to the fingertip at (0, 0.050, -0.040) m in
  T = 0.5 s, N = 20, joint torques in MCP (spherical), PIP and DIP (revolute about -e1, a
  positive angle flexes), joint limits of Table 8.1 (MCP flexion, i.e. its rotation about e1,
  -45..45 deg; PIP 0..100 deg; DIP 0..70 deg); the MCP's axial rotation and abduction are
  held at zero (a planar grasp, see joint_limits). The jerk criterion is that of the fingertip
  (7.9); compare reports the fingertip path's RMS distance from the logarithmic spiral about
  the MCP joint through its start and end points (Kamper et al. 2003).
model:
  gravity: [0, 0, -9.81]
  reference_point: [0, 0, 0]
  bodies:
    - {name: proximal, shape: {kind: cylinder, length: 0.045, radius: 0.010, axis: 2}}
    - {name: medial, shape: {kind: cylinder, length: 0.026, radius: 0.009, axis: 2}}
    - {name: distal, shape: {kind: cone, length: 0.018, radius: 0.008, axis: 2}}
  joints:
    # cone: base at the DIP joint, apex at the fingertip; centre of mass L/4 = 0.0045 m
    # from the base, so the fingertip is at +0.0135 m along d2
    - {name: mcp, type: spherical, parent: ground, child: proximal,
       point_parent: [0, 0, 0], point_child: [0, -0.0225, 0]}
    - {name: pip, type: revolute, parent: proximal, child: medial,
       point_parent: [0, 0.0225, 0], point_child: [0, -0.013, 0], axis: [-1, 0, 0]}
    - {name: dip, type: revolute, parent: medial, child: distal,
       point_parent: [0, 0.013, 0], point_child: [0, -0.0045, 0], axis: [-1, 0, 0]}
problem:
  steps: 20
  duration: 0.5
  final:
    rest: true
    points:
      - {body: distal, point: [0, 0.0135, 0], target: [0, 0.050, -0.040]}
  actuation: {mcp: null, pip: null, dip: null}
  joint_limits:
    # MCP angles: X (about e1, flexion is negative) limited by Table 8.1; the axial rotation
    # (Y) and abduction (Z) are held at zero: the grasp is planar as in Fig. 8.2 (left free,
    # the unconstrained spherical MCP rolls and abducts out of the plane for a third of the
    # effort: the planar motion is a saddle of the effort criterion)
    mcp: {min_deg: [-45, 0, 0], max_deg: [45, 0, 0]}
    pip: {min_deg: [0], max_deg: [100]}
    dip: {min_deg: [0], max_deg: [70]}
  criteria: {effort: 1.0}
  criterion_options:
    # the fingertip's jerk leaves the planar three-joint finger's self-motion free (a 2-D
    # tip path, three flexion angles): its optimum is not unique and Ipopt's multipliers
    # diverge (Restoration_Failed on some CPUs). effort_weight 1 / (N^2 s^6) picks the
    # least-effort motion among the minimal-jerk ones; it adds ~2e-5 to a jerk of ~22.6
    jerk: {body: distal, point: [0, 0.0135, 0], effort_weight: 1.0}
  log_spiral: {body: distal, point: [0, 0.0135, 0], center: [0, 0, 0], normal: [1, 0, 0]}
solver:
  tol: 1.0e-8
