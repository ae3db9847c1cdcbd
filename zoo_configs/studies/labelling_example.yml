# A labelling study (kind: labelling): each participant labels segment pairs of a team of
# MAHalfCheetah-v0 in a browser while it trains, under the condition the assignment gives them.
# The budgets are tiny, for a dry run and the test (tests/test_labelling_study.py): a real study
# takes the zoo profile's schedule (zoo_configs/team_pbrl_sac.yml) or Table 6's.
#   sb3-teampref study run labelling_example --participant P01
#   sb3-teampref study run labelling_example --participant P01 --resume   # after a crash
# Consent and ethics approval are the study owner's: replace `welcome` with the information
# sheet your review board approved (duration, payment, confidentiality, whom to contact).
kind: labelling
title: Labelling study (example)
domain: MAHalfCheetah-v0
conditions: [specified, flexible]
participants: [P01, P02, P03, P04]
assignment: counterbalanced   # P01 specified, P02 flexible, P03 specified, P04 flexible
n_timesteps: 200              # env steps of each participant's run
seed: 0
hyperparams:                  # TeamPbrlSAC's arguments: the zoo's names and checks
  learning_starts: 50
  unsupervised_steps: 0
  segment_length: 10
  feedback_freq: 100          # sessions at steps 50 and 150
  queries_per_session: 3
  max_labels: 6
  buffer_size: 1000
  batch_size: 32
  reward_epochs: 2
  reset_critic_updates: 1
repeated_pairs: 1             # one pair of the first session is asked again in the second
n_eval_episodes: 1
welcome: |
  Thank you for your interest in this study. A simulated robot (a two-legged "cheetah") learns
  to run, its front leg moved by a human partner and its back leg by an AI. From time to time
  you will see two short clips of it side by side and say which one runs better. It takes
  about 5 minutes.

  What is recorded: each answer you give and when you give it. Nothing else about you or your
  computer is recorded. The data is stored under a participant number, not your name, and used
  for research only.

  Taking part is voluntary; you may stop at any time by closing this page. By ticking the box
  and continuing you agree to take part and to the recording described above.
instructions: |
  The labelling page shows two clips of the same robot side by side, playing in a loop. Choose
  the clip in which the robot runs forward (to the right) faster: Left or Right (keys 1 and 2).
  If they look equally good, choose Equal (key 3); if you cannot tell, Skip (key 0).

  Your answers teach the AI what a good run looks like. Some clips may come back later: answer
  them as you see them then.
