"""Team sanity band: what a learned AI agent can be compared against.

Two reference AI agents, both teamed with the domain's default human under full access:

* a uniformly **random** AI agent: the floor, what the human achieves with no help;
* the **expert's own half**: the AI agent plays the AI dimensions of the same centralised SAC
  expert (full body, or both cars) the default human oracle comes from; the ceiling of
  Specified Orchestration. A scripted default human (an MA Highway IDM driver passed as
  ``human_policies``) has no such expert.

Where the env reports ``info["is_success"]`` (MA Highway), the band also gives each team's
success rate: ``python -m sb3_teampref.evaluation --env MAHalfCheetah-v0 --episodes 5`` prints it
(:mod:`sb3_teampref.cli.evaluation`).
"""

from __future__ import annotations

import runpy
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from sb3_teampref.common.moved import moved_names
from sb3_teampref.envs.registry import DOMAINS, resolve_env_id
from sb3_teampref.humans.policies import MLPActorHuman, oracle_path, scripted_humans

__all__ = ["rollout_team_return", "team_sanity_band"]

# ``main`` moved to the CLI layer; ``sb3_teampref.evaluation.main`` gives the same function,
# imported by name on first use (a library module may not import the CLI layer).
__getattr__, __dir__ = moved_names(__name__, {"main": "sb3_teampref.cli.evaluation"})


def rollout_team_return(
    env: gym.Env, agent: Callable[[np.ndarray], np.ndarray], n_episodes: int, seed: int, successes: list[bool] | None = None
) -> list[float]:
    """True team returns of ``agent`` (obs -> AI action) over ``n_episodes`` seeded episodes.

    :param successes: if given, each episode's final ``info["is_success"]`` is appended to it,
        where the env reports one.
    """
    returns = []
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(agent(obs))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        if successes is not None and "is_success" in info:
            successes.append(bool(info["is_success"]))
    return returns


def team_sanity_band(env_id: str, n_episodes: int = 5, seed: int = 100) -> dict[str, dict[str, float]]:
    """Team return with a random AI agent and with the expert's own AI half.

    :param env_id: a registered team env id (short or versioned).
    :param n_episodes: episodes per reference agent.
    :param seed: seed of the first episode.
    :return: ``{"random_ai": {...}, "expert_ai": {...}}``, each with the team return's
        ``"mean"`` and ``"std"`` and, where the env reports ``is_success``, ``"success_rate"``
        (no ``"expert_ai"`` for a scripted default human).
    """
    env_id = resolve_env_id(env_id)
    domain = DOMAINS[env_id]
    env = gym.make(env_id)
    env.action_space.seed(seed)
    agents = {"random_ai": lambda obs: env.action_space.sample()}
    if domain.oracles[0] not in scripted_humans():
        agents["expert_ai"] = MLPActorHuman(oracle_path(domain.oracles[0]), dims=domain.agent_dims)
    band = {}
    try:
        for name, agent in agents.items():
            successes: list[bool] = []
            returns = rollout_team_return(env, agent, n_episodes, seed, successes)
            band[name] = {"mean": float(np.mean(returns)), "std": float(np.std(returns))}
            if successes:
                band[name]["success_rate"] = float(np.mean(successes))
    finally:
        env.close()
    return band


if __name__ == "__main__":
    # ``python -m sb3_teampref.evaluation``: the command line lives in the CLI layer, run by name
    # so that this library module never imports it (setup.cfg's import contract).
    runpy.run_module("sb3_teampref.cli.evaluation", run_name="__main__", alter_sys=True)
