# The paper's Figure 5 (section 6.4): the other MA MuJoCo domains under Specified
# Orchestration, PEBBLE / RUNE / SURF, 3 seeds, 1M steps, Table 6's values (paper profile).
# 4 envs x 3 methods x 3 seeds = 36 cells (+ 12 SAC cells).
#   sb3-teampref experiment run figure5 --backend ray --address auto --out /shared/figure5
description: "Figure 5: PEBBLE, RUNE and SURF under Specified Orchestration (paper scale)"
envs: [MAWalker-v0, MAHopper-v0, MAAnt-v0, MASwimmer-v0]
conditions: [specified]
methods: [pebble, rune, surf]
seeds: [0, 1, 2]
n_timesteps: 1000000
eval_freq: 10000
eval_episodes: 10
profile: paper
references: [sac]
