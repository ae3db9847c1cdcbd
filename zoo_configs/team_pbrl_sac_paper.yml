# TeamPbrlSAC with the paper's exact values (Table 6): SAC with 2 x 1024 units, batch 1024,
# initial temperature 0.1, critic target update every 2 steps. Slow on a CPU: about 10x the
# cost of the practical profile in team_pbrl_sac.yml.
MAHalfCheetah-v0: &mujoco
  n_timesteps: !!float 1e6
  policy: "MlpPolicy"
  learning_rate: !!float 3e-4
  batch_size: 1024
  tau: 0.005
  gamma: 0.99
  ent_coef: "auto_0.1"
  target_update_interval: 2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[1024, 1024])"
  segment_length: 50
  feedback_freq: 10000
  queries_per_session: 14
  max_labels: 1400
  unsupervised_steps: 5000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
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
  learning_rate: !!float 0.0003
  batch_size: 1024
  tau: !!float 0.005
  gamma: !!float 0.99
  ent_coef: "auto_0.1"
  target_update_interval: 2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[1024, 1024])"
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
