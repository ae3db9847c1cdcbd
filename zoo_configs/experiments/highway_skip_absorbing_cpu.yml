# Issue 33's next candidate on MAHighwayRight: highway_learning_cpu's cells (PEBBLE under
# Specified Orchestration, the cpu profile's MA Highway default: 800 labels spread over training,
# exact ties labelled 0.5; 100k steps, 20-episode evaluations every 5 000 steps) with one change:
# no query is a pair of two segments that both lie wholly in the crash state
# (skip_absorbing_pairs). Why: highway_learning_cpu's seed 1 kept crashing, most of its queried
# pairs were two crashed segments labelled equal, and its reward model never ranked the classes.
# The offline probe (benchmarks/highway_reward_probe.py, spread_equal_no_crashed_pairs): tie share
# 0.71 -> 0.19 at the same Spearman (0.84). The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_skip_absorbing_cpu --out runs/highway_skip_absorbing_cpu --only seed=1
#   sb3-teampref experiment report highway_skip_absorbing_cpu --out runs/highway_skip_absorbing_cpu
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells, no query of two wholly-crashed segments"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {skip_absorbing_pairs: true}
