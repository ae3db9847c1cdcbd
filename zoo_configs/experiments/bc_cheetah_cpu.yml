# Issue 15: a behaviour-cloned human after the access budget, on Figure 4's MAHalfCheetah row at
# the scale this 2-core CPU machine runs (the cpu profile, 100k steps, H_B = 0.1: access for the
# first 10 000 steps). partial_access_bc against partial_access (random actions after the budget,
# the paper) and specified (full access); 9 cells of about 55 core-minutes each (figure4_cheetah_cpu's PEBBLE cells: 40 to 67).
# The share of the gap closed is (bc - random) / (specified - random) of the final returns.
#   sb3-teampref experiment run bc_cheetah_cpu --workers 2
#   sb3-teampref experiment report bc_cheetah_cpu
description: "Behaviour-cloned human after the budget (issue 15): MAHalfCheetah, H_B = 0.1, PEBBLE, 100k steps, cpu profile"
envs: [MAHalfCheetah-v0]
conditions: [specified, partial_access, partial_access_bc]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 10000
eval_episodes: 5
profile: cpu
