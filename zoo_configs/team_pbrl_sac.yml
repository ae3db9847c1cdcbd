# TeamPbrlSAC hyperparameters in RL Zoo's format: one entry per env id.
# Practical CPU profile: SAC keeps SB3's default networks (2 x 256) and batch size, the PbRL
# schedule is the paper's Table 6 (MA MuJoCo). The paper's exact SAC values are in
# team_pbrl_sac_paper.yml. Keys that RL Zoo consumes itself: n_timesteps, env_kwargs.
MAHalfCheetah-v0: &mujoco
  n_timesteps: !!float 1e6
  policy: "MlpPolicy"
  learning_starts: 1000
  # PEBBLE schedule (Table 6, MA MuJoCo)
  segment_length: 50
  feedback_freq: 10000
  queries_per_session: 14
  max_labels: 1400
  unsupervised_steps: 5000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
  # Human settings: Specified Orchestration (one oracle human, full access)
  env_kwargs:
    access_budget: 1.0

# The other MA MuJoCo domains share the schedule (Table 6 is per domain family).
MAHopper-v0: *mujoco
MAWalker-v0: *mujoco
MAAnt-v0: *mujoco
MASwimmer-v0: *mujoco

# MA Highway: Table 6's MA Highway schedule. The paper does not state the Highway step count.
MAHighwayRight-v0: &highway
  policy: "MlpPolicy"
  learning_starts: 1000
  ensemble_size: 3
  reward_learning_rate: !!float 0.0003
  reward_batch_size: 128
  query_sampler: "disagreement"
  n_timesteps: !!float 1e5
  segment_length: 30
  feedback_freq: 500
  queries_per_session: 25
  max_labels: 800
  unsupervised_steps: 1000
  env_kwargs:
    access_budget: 1.0
MAHighwayLeft-v0: *highway
MAHighwayMiddle-v0: *highway
