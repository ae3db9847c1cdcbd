# TeamPbrlSAC with the paper's values (`-conf paper`): Table 6's SAC (2 x 1024 units, batch
# 1024, initial temperature 0.1, critic target update every 2 steps) and PEBBLE schedule, and
# the full 1M MuJoCo steps. Slow on a CPU: about 10x the cost per step of the CPU profile in
# team_pbrl_sac.yml, whose header lists the one-flag experimental conditions (they work the
# same here).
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
  method: "pebble"
  segment_length: 50
  feedback_freq: 10000
  queries_per_session: 14
  max_labels: 1400
  unsupervised_steps: 5000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {}
  env_kwargs:
    access_budget: 1.0

# On the domains whose episodes end when the body falls, SAC trains on r_hat + 1, never
# negative, so that falling never pays (TeamPbrlSAC's default there, written out so that each
# run's config records it; docs/guide/deviations.md).
MAHopper-v0: &mujoco_falls
  <<: *mujoco
  learned_reward_offset: 1.0
MAWalker-v0: *mujoco_falls
MAAnt-v0: *mujoco_falls
MASwimmer-v0: *mujoco

# MA Highway: Table 6's MA Highway schedule. The paper does not state the Highway step count;
# 1e5 is ours.
MAHighwayRight-v0: &highway
  n_timesteps: !!float 1e5
  policy: "MlpPolicy"
  learning_rate: !!float 3e-4
  batch_size: 1024
  tau: 0.005
  gamma: 0.99
  ent_coef: "auto_0.1"
  target_update_interval: 2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[1024, 1024])"
  method: "pebble"
  segment_length: 30
  feedback_freq: 500
  queries_per_session: 25
  max_labels: 800
  unsupervised_steps: 1000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {ties: "random"}  # the paper: exact ties broken uniformly (appendix C.4)
  env_kwargs:
    access_budget: 1.0
MAHighwayLeft-v0: *highway
MAHighwayMiddle-v0: *highway

# Any other Gymnasium id (`--env Hopper-v5`, a Box action space) is a single-agent team with no
# human: the MA MuJoCo schedule above, and no human settings (env_kwargs are the base env's).
default:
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
  method: "pebble"
  segment_length: 50
  feedback_freq: 10000
  queries_per_session: 14
  max_labels: 1400
  unsupervised_steps: 5000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {}
