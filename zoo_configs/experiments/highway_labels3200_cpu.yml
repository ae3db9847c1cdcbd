# Issue 33's next candidate on MAHighwayRight: highway_learning_cpu's cells (PEBBLE under
# Specified Orchestration, the cpu profile's MA Highway default: labels spread over training,
# a session every 3 000 steps, exact ties labelled 0.5; 100k steps, 20-episode evaluations every
# 5 000 steps) with one change: four times the labels, 3 200 in sessions of 100 (Table 6: 800 in
# sessions of 25). Why (docs/guide/benchmarks.md, "Twice the labels"):
#   * highway_labels1600_cpu seed 0 (1 600 labels) reached 20 to 30 % success from 90k, against
#     0 % in every evaluation with 800; SAC on the true reward reached 75 % (highway_learning_cpu).
#   * Offline (the Highway probe, 2 fit seeds), the share of r_hat's variance outside the crash
#     that Table 5's class explains (driving_class_r2) rises from 0.43 (800 labels) to 0.64
#     (1 600) and 0.75 (3 200), the 3 200-label models ranking all six classes in true order.
#   sb3-teampref experiment run highway_labels3200_cpu --out runs/highway_labels3200_cpu --only seed=0
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with 3 200 labels in sessions of 100"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {max_labels: 3200, queries_per_session: 100}
