# Issue 33's candidate QPA (Hu et al., ICLR 2024, "Query-Policy Misalignment in Preference-Based
# RL"): highway_learning_cpu's PEBBLE cells with both of QPA's parts that keep the queries and SAC
# on what the policy does now. (1) Its policy-aligned query selection: query_window 1 500
# transitions, the last 10 episodes of MAHighwayRight's 150 steps (QPA's
# max_reward_buffer_size=10), where the default keeps B-Pref's 100 episodes (15 000); as
# highway_query_window_cpu. (2) Its hybrid experience replay: recent_batch_share 0.5 (QPA's
# her_ratio=0.5), half of each SAC batch drawn from those same last 1 500 transitions
# (recent_batch_window defaults to the query window), the other half uniformly from the whole
# replay buffer. Not QPA's x20 sub-segment data augmentation nor its 1-member reward ensemble
# (here 3 members, PEBBLE's). Everything else is the MA Highway default: 800 labels in sessions
# of 25 every 3 000 steps, exact ties 0.5. Unlike QPA's code, the hybrid batches are used in every
# SAC update from learning_starts on (the state-entropy pre-training, the updates after the
# critic reset and those after the last label included), not only in the learned phase while
# labels are left. Not run yet; part (1) alone (highway_query_window_cpu, seed 0) kept the car
# crashing: -103.7, 0 % success at 100k, against the default's 57.9 (docs/guide/benchmarks.md).
#   sb3-teampref experiment run highway_qpa_cpu --out runs/highway_qpa_cpu --only seed=0
description: "MAHighwayRight (issue 33): highway_learning_cpu's PEBBLE cells with QPA's policy-aligned queries (last 10 episodes) and hybrid experience replay (half of each SAC batch from them)"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
params: {query_window: 1500, recent_batch_share: 0.5}
