# Figure 4's MAHighwayRight row at the scale this 2-core CPU machine runs: PEBBLE under the four
# conditions, 3 seeds, 100k steps (SB3 SAC on the true team reward first reaches 60 % success at
# 80k steps with the expert human) with the cpu profile's schedule (Table 6's 800 labels in
# sessions of 25 from step 2 000, spread: every 3 000 steps; ties labelled 0.5; issue 33), plus
# SB3 SAC on the true team reward. 20-episode
# evaluations every 5 000 steps give the success rate to about +-10 points. 15 cells of about
# 65 core-minutes each (MA Highway trains at about 26 steps/s beside one other training).
#   sb3-teampref experiment run figure4_highway_cpu --workers 2
description: "Figure 4, MAHighwayRight row, CPU scale (PEBBLE, 100k steps, cpu profile)"
envs: [MAHighwayRight-v0]
conditions: [specified, flexible, no_access, partial_access]
methods: [pebble]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
references: [sac]
