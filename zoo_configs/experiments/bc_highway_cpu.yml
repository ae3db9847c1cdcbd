# Issue 15's Highway half: a behaviour-cloned human after the access budget on Figure 4's
# MAHighwayRight row at the scale this 2-core CPU machine runs (figure4_highway_cpu's settings:
# the cpu profile, 100k steps, 20-episode evaluations every 5 000 steps; H_B = 0.5: access for
# the first 50 000 steps). partial_access_bc against partial_access (random actions after the
# budget, the paper) and specified (full access). Its specified and partial_access cells are
# figure4_highway_cpu's: give both specs one --out and no cell runs twice. 9 cells of 45 to
# 68 core-minutes each, two at a time (measured: 2 712 to 4 069 training s, 8.1 core-hours).
# The shipped cells (benchmarks/results/experiments/bc_highway_cpu) ran before issue 33 changed
# the MA Highway default: Table 6's schedule (every 500 steps) with coin-flip ties. To make them
# again, add params: {feedback_freq: 500, teacher_kwargs: {ties: random}}.
#   sb3-teampref experiment run bc_highway_cpu --workers 2 --out runs/highway_cpu
#   sb3-teampref experiment report bc_highway_cpu --out runs/highway_cpu
description: "Behaviour-cloned human after the budget (issue 15): MAHighwayRight, H_B = 0.5, PEBBLE, 100k steps, cpu profile"
envs: [MAHighwayRight-v0]
conditions: [specified, partial_access, partial_access_bc]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
