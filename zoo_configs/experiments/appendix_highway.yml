# The appendix's MA Highway figure: the Left and Middle overtaking tasks, laid out as Figure 4
# (three of its four conditions, PEBBLE / RUNE / SURF, 3 seeds, paper profile, 100k steps).
#   sb3-teampref experiment run appendix_highway --backend ray --address auto --out /shared/appendix_highway
description: "Appendix: MA Highway Left and Middle, laid out as Figure 4 (paper scale)"
envs: [MAHighwayLeft-v0, MAHighwayMiddle-v0]
# No `flexible` yet: Left and Middle ship one centralised SAC expert each, and Human Flexibility
# needs three (issue 13); Right's set is in figure4.
conditions: [specified, no_access, partial_access]
methods: [pebble, rune, surf]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 2000
eval_episodes: 10
profile: paper
references: [sac]
