# The paper's Figure 5 (section 6.4, claim 4) at the scale this 2-core CPU machine runs: PEBBLE,
# RUNE and SURF under Specified Orchestration on the other four MA MuJoCo domains, 3 seeds, 100k
# steps, with methods_cheetah_cpu's profile and label budget (cpu profile: 950 labels from the
# oracle teacher, disagreement sampler, 50 queries every 5 000 steps after 1k seed + 5k
# pre-training steps) and its evaluation steps (every 10 000), plus SB3 SAC on the true team
# reward. MAHalfCheetah joins the figure as its fifth domain from methods_cheetah_cpu's cells as
# shipped (5 evaluation episodes there; 20 here, as the statistics issue asks).
# On MAHopper, MAWalker and MAAnt, whose episodes end at a fall, the PbRL learners train SAC on
# r_hat + 1 (the profile's learned_reward_offset: 1.0), so that falling never pays; the cells
# that ran without it are in benchmarks/results/experiments/figure5_cpu_no_offset/.
# 4 envs x (3 methods + SAC) x 3 seeds = 48 cells. Measured costs on MAHalfCheetah: PEBBLE and
# RUNE 23 to 55 core-minutes a cell, SURF about 108 (its feedback sessions are most of it).
# Measured here: PEBBLE on MAHopper 2 030 training s, on MAWalker 3 278 (beside one to three
# other processes). The 20-episode evaluations with their checkpoints took 44 s (Hopper) and
# 85 s (Walker) of wall time a cell, 2 to 3 %, against 29 to 31 s for 5 episodes on MAHalfCheetah.
#   sb3-teampref experiment run figure5_cpu --workers 1 --out runs/figure5_cpu
#   sb3-teampref experiment run figure5_cpu --only env=MAHopper-v0 method=pebble --out runs/figure5_cpu
#   sb3-teampref experiment report figure5_cpu --out runs/figure5_cpu
description: "Figure 5, CPU scale: PEBBLE, RUNE and SURF under Specified Orchestration, 100k steps, cpu profile"
envs: [MAWalker-v0, MAHopper-v0, MAAnt-v0, MASwimmer-v0]
conditions: [specified]
methods: [pebble, rune, surf]
seeds: [0, 1, 2]
n_timesteps: 100000
eval_freq: 10000
eval_episodes: 20
profile: cpu
references: [sac]
