# Figure 4's MAHalfCheetah row at the scale this 2-core CPU machine runs: PEBBLE under the four
# conditions, 3 seeds, 100k steps with the cpu profile's schedule (950 labels: 19 sessions of
# 50, the first after 1k seed + 5k pre-training steps, then every 5 000 steps; max_labels 1 000
# is not reached), plus SB3 SAC on
# the true team reward. 15 cells: 13.0 core-hours measured (31 to 67 minutes a cell, two at a time).
#   sb3-teampref experiment run figure4_cheetah_cpu --workers 2
description: "Figure 4, MAHalfCheetah row, CPU scale (PEBBLE, 100k steps, cpu profile)"
envs: [MAHalfCheetah-v0]
conditions: [specified, flexible, no_access, partial_access]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 10000
eval_episodes: 5
profile: cpu
references: [sac]
