# Issue 14, item 7: does FastSAC learn as SB3's SAC does? Both on MAHalfCheetah-v0's true team
# reward, with the default human and full access, the cpu profile's SAC values, 100k steps and
# 3 seeds: the reference cells of the CPU grids, with FastSAC beside SB3 SAC. 6 cells of about
# 30 to 55 core-minutes each (figure4_cheetah_cpu's SAC cells). The sac cells are the same cells as methods_cheetah_cpu's (and
# figure4_cheetah_cpu's): with one --out they are not run again.
#   sb3-teampref experiment run fastsac_cheetah_cpu --workers 2 --out runs/cheetah_cpu
#   sb3-teampref experiment report fastsac_cheetah_cpu --out runs/cheetah_cpu
description: "FastSAC against SB3 SAC on the true team reward (issue 14): MAHalfCheetah, 100k steps, cpu profile"
envs: [MAHalfCheetah-v0]
conditions: []
methods: []
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 10000
eval_episodes: 5
profile: cpu
references: [sac, fastsac]
