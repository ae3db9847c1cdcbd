kind: labelling
title: Labelling study (example)
domain: MAHalfCheetah-v0
conditions:
- specified
- flexible
participants:
- P01
- P02
- P03
- P04
assignment: counterbalanced
n_timesteps: 200
seed: 0
hyperparams:
  learning_starts: 50
  unsupervised_steps: 0
  segment_length: 10
  feedback_freq: 100
  queries_per_session: 10
  max_labels: 20
  buffer_size: 1000
  batch_size: 32
  reward_epochs: 2
  reset_critic_updates: 1
repeated_pairs: 1
n_eval_episodes: 1
welcome: 'Thank you for your interest in this study. A simulated robot (a two-legged
  "cheetah") learns

  to run, its front leg moved by a human partner and its back leg by an AI. From time
  to time

  you will see two short clips of it side by side and say which one runs better. It
  takes

  about 5 minutes.


  What is recorded: each answer you give and when you give it. Nothing else about
  you or your

  computer is recorded. The data is stored under a participant number, not your name,
  and used

  for research only.


  Taking part is voluntary; you may stop at any time by closing this page. By ticking
  the box

  and continuing you agree to take part and to the recording described above.

  '
instructions: 'The labelling page shows two clips of the same robot side by side,
  playing in a loop. Choose

  the clip in which the robot runs forward (to the right) faster: Left or Right (keys
  1 and 2).

  If they look equally good, choose Equal (key 3); if you cannot tell, Skip (key 0).


  Your answers teach the AI what a good run looks like. Some clips may come back later:
  answer

  them as you see them then.

  '
