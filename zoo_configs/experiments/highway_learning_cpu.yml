# Issue 33's learning check on MAHighwayRight: PEBBLE under Specified Orchestration, 3 seeds,
# 100k steps, 20-episode evaluations every 5 000 steps, plus SB3 SAC on the true team reward,
# with the cpu profile's MA Highway default, i.e. the two changes the offline probe
# (benchmarks/highway_reward_probe.py) chose:
#   * the same 800 labels spread over training: 25 queries every 3 000 steps from step 2 000
#     (32 sessions, the last at 95 000), where Table 6's every 500 steps spends them by 17 500,
#     while the random AI car crashes in 93 % of steps;
#   * the scripted teacher labels exact ties 0.5 ("equally good"), not by a coin flip.
# Probe (held out, 1 fit seed): Spearman 0.84 and the goal (+1) ranked first, against 0.74
# and +1 below -0.25 with Table 6's schedule and coin-flip ties.
#   sb3-teampref experiment run highway_learning_cpu --workers 2 --out runs/highway_learning_cpu
#   sb3-teampref experiment report highway_learning_cpu --out runs/highway_learning_cpu
description: "MAHighwayRight learning check (issue 33): PEBBLE with spread labels and equal ties vs SAC, 100k steps"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
references: [sac]
