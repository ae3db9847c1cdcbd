# Issue 33's candidate "policy-aligned queries" (QPA, Hu et al., ICLR 2024: queries only from the
# most recent ~10 trajectories, max_reward_buffer_size=10): highway_learning_cpu's PEBBLE cells
# with query_window 1 500 transitions, i.e. the last 10 episodes of MAHighwayRight's 150 steps,
# where the default keeps B-Pref's 100 episodes (15 000). Everything else is the MA Highway
# default: 800 labels in sessions of 25 every 3 000 steps, exact ties 0.5. Only QPA's query
# selection: not its hybrid experience replay (half of each SAC batch from recent data), its
# x20 sub-segment augmentation or its single-member ensemble. Why: the default's seed 0 stops
# crashing but seldom reaches the goal, and labels drawn from the last 100 episodes are mostly
# about the older, worse driving; labels on what the policy does now can reach the goal sooner.
#   sb3-teampref experiment run highway_query_window_cpu --out runs/highway_query_window_cpu --only seed=0
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with QPA's policy-aligned queries (last 10 episodes)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {query_window: 1500}
