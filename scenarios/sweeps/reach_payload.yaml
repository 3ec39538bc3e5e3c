# A parameter grid: the reach with a load in the hand (0, 0.5 and 1 kg at the hand's centre
# of mass) under two criteria, two starts each: 3 x 2 x 2 = 12 tasks, 6 cells.
#   biooc sweep scenarios/sweeps/reach_payload.yaml
biooc_sweep: 1
name: reach_payload
scenarios: [../reach.yaml]
criteria: [effort, torque_change]
parameters:
  model.bodies[hand].payload: [0.0, 0.5, 1.0]
seeds: 2
