# Issue 33's candidate "hybrid experience replay" alone (QPA, Hu et al., ICLR 2024, her_ratio=0.5):
# highway_learning_cpu's PEBBLE cells where half of each SAC batch comes from the last 1 500
# transitions (the last 10 episodes of MAHighwayRight's 150 steps) and the other half uniformly
# from the whole replay buffer. The queries keep the default's window (B-Pref's last 100
# episodes), since QPA's policy-aligned queries alone (highway_query_window_cpu, seed 0) kept the
# car crashing: -103.7, 0 % at 100k, against the default's 57.9. Everything else is the MA Highway
# default: 800 labels in sessions of 25 every 3 000 steps, exact ties 0.5. Why: SAC learns from
# a buffer whose older transitions are mostly the crashed car, relabelled by a reward model that
# separates crashed from not crashed best; drawing half of each batch from what the policy does
# now puts more of SAC's updates on driving and on the goal.
#   sb3-teampref experiment run highway_hybrid_replay_cpu --out runs/highway_hybrid_replay_cpu --only seed=0
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with QPA's hybrid experience replay alone (half of each SAC batch from the last 10 episodes)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {recent_batch_share: 0.5, recent_batch_window: 1500}
