# TeamPbrlSAC hyperparameters in RL Zoo's format, practical CPU profile (`-conf cpu`, the
# default of `sb3-teampref train`). One entry per registered team env id.
#
# * SAC keeps SB3's defaults (2 x 256 networks, batch 256); the paper's SAC values are in
#   team_pbrl_sac_paper.yml (`-conf paper`).
# * MA MuJoCo: 100k steps with 1 000 labels (first session after 1k seed + 5k pre-training
#   steps, then 50 queries every 5 000 steps: 19 sessions, 950 labels), the schedule of the
#   grid figure4_cheetah_cpu (and of the retired benchmarks/pbrl_vs_sac.py). MA Highway:
#   Table 6's 800 labels in sessions of 25, spread over 100k steps (every 3 000 steps, not
#   500), and exact ties labelled 0.5 (issue 33; the paper's Table 6 schedule and coin-flip
#   ties are `-conf paper`).
# * Keys RL Zoo consumes itself: n_timesteps, env_kwargs. Everything else is a TeamPbrlSAC
#   argument; the human side of the experimental condition is in env_kwargs:
#     Specified Orchestration   (this file)
#     Human Flexibility         --env-kwargs human_policies:"'flexible'"
#     access budget 0 / 0.5     --env-kwargs access_budget:0.0   (or 0.5, 0.1, ...)
#   Evaluation always uses the training human policies with full access (the real human).
# * `--algo team_surf` / `team_rune` set method (and, on Highway, Tables 7-8's segment length)
#   on top of these entries; `-params key:value` overrides any key.
MAHalfCheetah-v0: &mujoco
  n_timesteps: !!float 1e5
  policy: "MlpPolicy"
  learning_starts: 1000
  method: "pebble"
  # feedback schedule
  segment_length: 50
  feedback_freq: 5000
  queries_per_session: 50
  max_labels: 1000
  unsupervised_steps: 5000
  # reward model
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  # queries and teacher
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {}
  # human: one oracle human policy, full access (Specified Orchestration)
  env_kwargs:
    access_budget: 1.0

# The other MA MuJoCo domains share the schedule.
# On the domains whose episodes end when the body falls, SAC trains on r_hat + 1, never
# negative, so that falling never pays (TeamPbrlSAC's default there, written out so that each
# run's config records it; docs/guide/deviations.md).
MAHopper-v0: &mujoco_falls
  <<: *mujoco
  learned_reward_offset: 1.0
MAWalker-v0: *mujoco_falls
MAAnt-v0: *mujoco_falls
MASwimmer-v0: *mujoco

# MA Highway: Table 6's MA Highway schedule with its labels spread over training, and ties
# labelled equal (docs/guide/deviations.md).
MAHighwayRight-v0: &highway
  n_timesteps: !!float 1e5
  policy: "MlpPolicy"
  learning_starts: 1000
  method: "pebble"
  segment_length: 30
  feedback_freq: 3000
  queries_per_session: 25
  max_labels: 800
  unsupervised_steps: 1000
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {ties: "equal"}
  env_kwargs:
    access_budget: 1.0
MAHighwayLeft-v0: *highway
MAHighwayMiddle-v0: *highway

# Any other Gymnasium id (`--env Hopper-v5`, a Box action space) is a single-agent team with no
# human: the MA MuJoCo schedule above, and no human settings (env_kwargs are the base env's).
default:
  n_timesteps: !!float 1e5
  policy: "MlpPolicy"
  learning_starts: 1000
  method: "pebble"
  # feedback schedule
  segment_length: 50
  feedback_freq: 5000
  queries_per_session: 50
  max_labels: 1000
  unsupervised_steps: 5000
  # reward model
  ensemble_size: 3
  reward_learning_rate: !!float 3e-4
  reward_batch_size: 128
  # queries and teacher
  query_sampler: "disagreement"
  teacher: "oracle"
  teacher_kwargs: {}
