# Issue 20's re-run: PEBBLE vs RUNE vs SURF on MAHalfCheetah-v0 under Specified Orchestration,
# at the budget of the methods benchmark (the retired benchmarks/pbrl_vs_sac.py: 100k steps, 950 labels from
# the oracle teacher, disagreement sampler; the cpu profile is that schedule), plus SB3 SAC on the
# true team reward. Its pebble cells are bc_cheetah_cpu's specified cells and its sac cells are
# fastsac_cheetah_cpu's: give the three specs one --out and no cell runs twice.
# 12 cells; SURF's took 1.8 core-hours each here (6 456 and 6 523 s, 4 700 s of them feedback
# sessions), PEBBLE's and RUNE's 23 to 25 core-minutes two at a time (31 for two paused for CI).
#   sb3-teampref experiment run methods_cheetah_cpu --workers 2 --out runs/cheetah_cpu
#   sb3-teampref experiment run methods_cheetah_cpu --only method=surf seed=0,1 --out runs/cheetah_cpu   # SURF, 2 seeds
#   sb3-teampref experiment report methods_cheetah_cpu --out runs/cheetah_cpu
description: "PEBBLE vs RUNE vs SURF (issue 20's re-run): MAHalfCheetah, Specified Orchestration, 100k steps, cpu profile"
envs: [MAHalfCheetah-v0]
conditions: [specified]
methods: [pebble, rune, surf]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 10000
eval_episodes: 5
profile: cpu
references: [sac]
