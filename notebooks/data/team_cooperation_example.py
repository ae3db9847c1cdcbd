"""Make the shipped example of the team cooperation study: six SIMULATED participants.

    python notebooks/data/team_cooperation_example.py    # writes notebooks/data/team_cooperation_example/

Scripted persons (:mod:`sb3_teampref.study.simulate`) play the shipped protocol
``team_cooperation`` through its real server: four follow the highlighted plan in the rigid
case, two keep to their own strategy; their think times and questionnaire answers are drawn
from a seeded generator, longer in the adaptive case by construction. The folder is an example
of what ``sb3-teampref study run`` writes and ``study report`` reads, not data about people.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from sb3_teampref.study import load_protocol
from sb3_teampref.study.simulate import SimulatedParticipant, simulate_study

OUT = Path(__file__).parent / "team_cooperation_example"


def main() -> None:
    protocol = load_protocol("team_cooperation")
    rng = np.random.default_rng(0)
    people = []
    for k in range(6):
        base = float(rng.uniform(0.25, 0.6))
        slower = float(rng.uniform(1.2, 1.8))  # the adaptive case: reading the helper takes longer

        def think(game, step, base=base, slower=slower, seed=k):
            jitter = np.random.default_rng([seed, step, game == "rigid"]).uniform(0.8, 1.2)
            return base * jitter * (slower if game == "adaptive" else 1.0)

        answers = {}
        for q in protocol.questionnaire:
            if q.treatment is None:  # relative: 1 most in Case 1 (adaptive) .. 7 most in Case 2 (rigid)
                centre = 5.2 if q.factor == "Task Performance" else 2.8
                answers[q.id] = int(np.clip(round(rng.normal(centre, 1.4)), 1, 7))
            else:
                centre = 3.0 if q.treatment == "adaptive" else 2.3
                answers[q.id] = int(np.clip(round(rng.normal(centre, 1.1)), 1, 5))
        people.append(
            SimulatedParticipant(f"P{k + 1:02d}", follows_plan=k not in (2, 5), think=think, answers=answers, reading=0.3)
        )
    if OUT.exists():
        shutil.rmtree(OUT)
    simulate_study(protocol, people, OUT)
    print(f"{OUT}: {len(people)} simulated participants")


if __name__ == "__main__":
    main()
