# Issue 33's next candidate on MAHighwayRight: highway_learning_cpu's cells (PEBBLE under
# Specified Orchestration, the cpu profile's MA Highway default: 800 labels spread over training,
# exact ties labelled 0.5; 100k steps, 20-episode evaluations every 5 000 steps) with one change:
# the reward model reads the observation only, r_hat(s) (state_only_reward), as Table 5's reward
# is a function of the state. Why (docs/guide/benchmarks.md):
#   * SAC from scratch on RUNE seed 0's frozen final r_hat (Spearman 0.85, +1 first) reached -69.6
#     and 0 % success at 100k (benchmarks/frozen_reward_sac.py); on that r_hat's class means
#     (the true reward passed through them, no error within a class) it reached -4.4 by 40k.
#   * Within a class, the RL-trained r_hat moves with the AI's action at a fixed state: max - min
#     over 64 random AI actions 0.34 (RUNE seed 0) to 0.79 (skip_absorbing_pairs seed 0), as large
#     as the gaps between classes. Offline (the probe), a state-only model ranks as well:
#     Spearman 0.85 against 0.84, +1 first, action spread 0 against 0.10.
# Seed 0 first: the default's best seed (57.9, 0 % success), RUNE's only successful one.
# The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_state_only_cpu --out runs/highway_state_only_cpu --only seed=0
#   sb3-teampref experiment report highway_state_only_cpu --out runs/highway_state_only_cpu
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells, a state-only reward model r_hat(s)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {state_only_reward: true}
