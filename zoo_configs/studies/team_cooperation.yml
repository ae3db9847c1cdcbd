# The paper's team cooperation human-subject study (section "Team Cooperation Human Subject
# Study", appendix "User Study Details"): a person and a Helper Agent cook an onion soup in
# TeamKitchen-v0, in the adaptive case and in the rigid case (Specified Orchestration).
#   sb3-teampref study run team_cooperation --participant P01
#   sb3-teampref study report team_cooperation
# Consent and ethics approval are the study owner's: replace `welcome` with the information
# sheet your review board approved (duration, payment, confidentiality, whom to contact).
title: Team cooperation study
layout: study
time_limit: 180          # seconds per treatment game (not given in the paper)
max_steps: 200           # env steps per game, TeamKitchen-v0's limit
order: counterbalanced   # P01 plays Case 1 first, P02 Case 2 first, and so on
welcome: |
  Thank you for your interest in this study. You will play a short cooperative kitchen game
  with a Helper Agent, twice, and then answer a few questions about how it felt. It takes
  about 15 minutes.

  What is recorded: every key you press in the game, when you press it, which page you are on
  and your answers to the questionnaire. Nothing else about you or your computer is recorded.
  The data is stored under a participant number, not your name, and used for research only.

  Taking part is voluntary; you may stop at any time by closing this page. By ticking the box
  and continuing you agree to take part and to the recording described above.
treatments:
  - name: adaptive
    title: Adaptive case
    helper: adaptive
    seed: 0
    instructions: >-
      The helper agent is executing certain actions and you are expected to adapt and perform
      actions accordingly. For example, in the game, suppose the helper agent moves left toward
      the pick-up counter: you need to deliver onion soup to the pick-up counter. The actions
      available to you at each step are provided in the interface below the grid. You can
      choose any action available to you.
  - name: rigid
    title: Specified Orchestration (rigid case)
    helper: rigid
    plan: rigid
    seed: 0
    instructions: >-
      The Helper Agent has a fixed policy (the agent has a fixed plan and will execute actions
      in a fixed predetermined order). You are given a plan that you can follow, and you are
      required to execute actions according to that plan. Please stick to your chosen policy
      when executing your actions at each step. The suggested action relating to your chosen
      policy will be highlighted in red color.
practice:
  helper: idle
  time_limit: 120
demos:
  - {title: "you take the helper's dish from the passing station", person: rigid_plan, helper: rigid}
  - {title: "you read the adaptive helper and use its dish", person: adapting, helper: adaptive, seed: 1}
  - {title: "you cook alone and fetch your own dish", person: solo_plan, helper: idle}
questionnaire: paper
