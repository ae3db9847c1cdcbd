"""How differently the oracles of a Human Flexibility set behave: the measures.

A flexibility set is only meaningful if its human policies really differ. :func:`shared_states`
pools the states each oracle visits in its own full-body rollouts; :func:`pairwise_action_distance`
compares the policies' human actions on them. A domain's report, and the command that writes it
into the oracles' provenance files (``python -m sb3_teampref.humans.diversity``), are in
:mod:`sb3_teampref.cli.diversity`.
"""

from __future__ import annotations

import runpy
from collections.abc import Sequence
from itertools import combinations

import gymnasium as gym
import numpy as np

from sb3_teampref.common.moved import moved_names
from sb3_teampref.humans.policies import MLPActorHuman

__all__ = ["pairwise_action_distance", "shared_states"]

# ``flexibility_report`` and ``main`` moved to the CLI layer; the old import paths give the same
# objects, imported by name on first use (a library module may not import the CLI layer).
__getattr__, __dir__ = moved_names(
    __name__, {"flexibility_report": "sb3_teampref.cli.diversity", "main": "sb3_teampref.cli.diversity"}
)


def shared_states(base_env_id: str, actors: Sequence[MLPActorHuman], steps_per_actor: int = 1000, seed: int = 0) -> np.ndarray:
    """States visited by each full-body actor in its own rollouts, pooled.

    :param base_env_id: the single-agent env, e.g. ``"HalfCheetah-v5"``.
    :param actors: full-body deterministic actors.
    :param steps_per_actor: states collected per actor (episodes restart on termination).
    :param seed: seed of the first episode.
    """
    env = gym.make(base_env_id)
    states = []
    try:
        for i, actor in enumerate(actors):
            obs, _ = env.reset(seed=seed + 1000 * i)
            for _ in range(steps_per_actor):
                states.append(obs)
                obs, _, terminated, truncated, _ = env.step(actor.full_action(obs))
                if terminated or truncated:
                    obs, _ = env.reset()
    finally:
        env.close()
    return np.asarray(states, dtype=np.float32)


def pairwise_action_distance(actions: Sequence[np.ndarray]) -> np.ndarray:
    """``D[i, j]``: mean over states of ``||actions[i] - actions[j]||_2``.

    :param actions: one ``(n_states, action_dim)`` array per policy, on the same states.
    """
    n = len(actions)
    distance = np.zeros((n, n))
    for i, j in combinations(range(n), 2):
        distance[i, j] = distance[j, i] = float(np.linalg.norm(actions[i] - actions[j], axis=-1).mean())
    return distance


if __name__ == "__main__":
    # ``python -m sb3_teampref.humans.diversity``: the command line lives in the CLI layer, run
    # by name so that this library module never imports it (setup.cfg's import contract).
    runpy.run_module("sb3_teampref.cli.diversity", run_name="__main__", alter_sys=True)
