# Issue 33's learning check on the other two MA Highway tasks, one seed each: highway_learning_cpu's
# cells (PEBBLE under Specified Orchestration, the cpu profile's MA Highway default: 800 labels
# spread over training, exact ties labelled 0.5; 100k steps, 20-episode evaluations every 5 000
# steps) on MAHighwayLeft-v0 and MAHighwayMiddle-v0, with SB3 SAC on the true team reward beside.
#   sb3-teampref experiment run highway_tasks_cpu --workers 2 --out runs/highway_tasks_cpu
#   sb3-teampref experiment report highway_tasks_cpu --out runs/highway_tasks_cpu
description: "MAHighwayLeft and MAHighwayMiddle learning check (issue 33): PEBBLE with spread labels and equal ties vs SAC, 100k steps, 1 seed"
envs: [MAHighwayLeft-v0, MAHighwayMiddle-v0]
conditions: [specified]
methods: [pebble]
seeds: [0]
n_timesteps: 100000
eval_freq: 5000
eval_episodes: 20
profile: cpu
references: [sac]
