# Multi-start of the long throw (scenarios/throw.yaml): 8 seeds, seed 0 is the scenario's own
# initial guess, seeds 1-7 perturb it (joint paths by 10 % of the joint ranges, activations
# by 10 % of their range, the free time step by 10 %). The best seed is kept in best/.
#   biooc sweep scenarios/sweeps/throw_seeds.yaml --workers 2
biooc_sweep: 1
name: throw_seeds
description: Long throw, 8 starts; the objective is minus the final hand speed (m/s).
scenarios: [../throw.yaml]
seeds: 8
perturbation: 0.1
