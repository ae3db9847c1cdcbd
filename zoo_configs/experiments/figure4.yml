# The paper's Figure 4 (section 6.3-6.4): MA Highway (Right) and MAHalfCheetah, the four
# conditions, PEBBLE / RUNE / SURF, 3 seeds, Table 6's values (paper profile), with SB3 SAC on
# the true team reward as the reference line. 2 envs x 4 conditions x 3 methods x 3 seeds
# = 72 cells (+ 6 SAC cells).
#   sb3-teampref experiment run figure4 --backend ray --address auto --out /shared/figure4
description: "Figure 4: Human Flexibility and access to the human policy (paper scale)"
envs: [MAHighwayRight-v0, MAHalfCheetah-v0]
conditions: [specified, flexible, no_access, partial_access]
methods: [pebble, rune, surf]
seeds: [0, 1, 2]
n_timesteps: {MAHighwayRight-v0: 100000, MAHalfCheetah-v0: 1000000}
eval_freq: 10000
eval_episodes: 10
profile: paper
references: [sac]
