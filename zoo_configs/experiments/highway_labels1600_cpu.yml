# Issue 33's next candidate on MAHighwayRight: highway_learning_cpu's cells (PEBBLE under
# Specified Orchestration, the cpu profile's MA Highway default: labels spread over training,
# a session every 3 000 steps, exact ties labelled 0.5; 100k steps, 20-episode evaluations every
# 5 000 steps) with one change: twice the labels, 1 600 in sessions of 50 (Table 6: 800 in
# sessions of 25). Why (docs/guide/benchmarks.md):
#   * SAC from scratch on RUNE seed 0's frozen final r_hat reached -69.6 and 0 % success at 100k,
#     on that r_hat's class means -4.4 by 40k: the learned reward's error within a class holds
#     SAC back, not its ranking.
#   * The probe's share of r_hat's variance outside the crash that Table 5's class explains
#     (driving_class_r2; 0.71 for RUNE seed 0, 0.12 to 0.42 for the other RL-trained models)
#     rises from 0.43 to 0.64 with 1 600 labels offline (2 fit seeds); weight decay (0.44) and 7
#     members (0.48) barely move it.
# Seed 0 first: the default's best seed (57.9, 0 % success). The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_labels1600_cpu --out runs/highway_labels1600_cpu --only seed=0
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with 1 600 labels in sessions of 50"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {max_labels: 1600, queries_per_session: 50}
