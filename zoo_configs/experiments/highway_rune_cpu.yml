# Issue 33's next candidate on MAHighwayRight: RUNE (Liang et al., 2022) in place of PEBBLE,
# everything else as highway_learning_cpu's cells (Specified Orchestration, the cpu profile's
# MA Highway default: 800 labels spread over training, exact ties labelled 0.5; 100k steps,
# 20-episode evaluations every 5 000 steps; RUNE's Highway segment length, 20, from Tables 7-8).
# Why: highway_learning_cpu's seed 0 stops crashing and drives in the preferred lane, but its
# car seldom passes the human and merges ahead (42 goal steps in its first 44 000), so no label
# is about the goal until late. RUNE adds the reward ensemble's disagreement as an exploration
# bonus (beta_0 = 0.05, decay 1e-5), which pays for visiting the states the labels have not
# covered yet. The offline probe cannot judge this: the bonus acts on the data RL collects.
# The SAC reference is highway_learning_cpu's.
#   sb3-teampref experiment run highway_rune_cpu --out runs/highway_rune_cpu --only seed=0
#   sb3-teampref experiment report highway_rune_cpu --out runs/highway_rune_cpu
description: "MAHighwayRight (issue 33): highway_learning_cpu's cells with RUNE's exploration bonus"
envs: [MAHighwayRight-v0]
conditions: [specified]
methods: [rune]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
