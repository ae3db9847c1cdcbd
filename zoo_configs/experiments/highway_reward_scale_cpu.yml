# Issue 33's next candidate on MAHighwayRight: highway_learning_cpu's cells (PEBBLE under
# Specified Orchestration, the cpu profile's MA Highway default: 800 labels spread over training,
# exact ties labelled 0.5; 100k steps, 20-episode evaluations every 5 000 steps) with one change:
# SAC trains on the learned reward divided by its std over the buffer, recomputed at each
# relabeling (normalize_learned_reward; Christiano et al. 2017). Why: the learned rewards of the
# runs that failed are flat. On the probe's held-out steps (benchmarks/highway_reward_probe.py
# --models), std(r_hat) / std(r) is 0.07 and 0.13 for the two worst runs (RUNE seed 2, PEBBLE
# seed 2: -95.2 and -79.3 at 100k) against 0.43 to 0.57 for the others; SAC's entropy
# coefficient starts at 1 and needs ~25k steps to fall to the ~0.001 such a reward calls for.
# Seed 2 first: the default's seed whose reward ranks the crash last but whose car still crashes.
# The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_reward_scale_cpu --out runs/highway_reward_scale_cpu --only seed=2
#   sb3-teampref experiment report highway_reward_scale_cpu --out runs/highway_reward_scale_cpu
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells, SAC on r_hat / std(r_hat)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {normalize_learned_reward: true}
