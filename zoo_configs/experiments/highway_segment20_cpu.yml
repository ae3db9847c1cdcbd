# Issue 33's ablation on MAHighwayRight: highway_learning_cpu's PEBBLE cells (Specified
# Orchestration, the cpu profile's MA Highway default: 800 labels spread over training, exact ties
# labelled 0.5; 100k steps, 20-episode evaluations every 5 000 steps) with one change: RUNE's
# MA Highway segment length, 20 steps (Tables 7-8), instead of Table 6's 30. Why:
# highway_rune_cpu changed two settings at once (the exploration bonus and the segment length),
# and its seed 0 is the only Highway PbRL cell with success (30 % at 100k, against 0 % for
# PEBBLE's seed 0); this cell tells which of the two carries it. Seed 0 first, the same env
# resets as both. The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_segment20_cpu --out runs/highway_segment20_cpu --only seed=0
#   sb3-teampref experiment report highway_segment20_cpu --out runs/highway_segment20_cpu
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with RUNE's segment length (20)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {segment_length: 20}
