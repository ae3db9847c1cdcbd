"""The team's evaluation, as a grid cell evaluates itself: the true team return and success rate.

:func:`evaluate_team` reseeds a vectorized evaluation env with one reset seed and runs SB3's
``evaluate_policy`` over ``n_eval_episodes`` episodes with ``deterministic=True``; the success
rate is the share of episodes whose last ``info`` says ``is_success`` true, ``None`` where the
env reports no ``is_success``. A cell (:mod:`sb3_teampref.experiments.cell`) calls it before
each of its evaluations with reset seed ``EVAL_SEED_OFFSET + seed``, so every evaluation of a
cell starts from the same states; the re-evaluation of kept policies
(:mod:`sb3_teampref.experiments.evaluate`) and ``benchmarks/frozen_reward_sac.py`` call it the
same way, so their numbers pair with the cells'.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.type_aliases import PolicyPredictor
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["evaluate_team"]


def evaluate_team(model: PolicyPredictor, eval_env: VecEnv, n_eval_episodes: int, reset_seed: int) -> dict[str, Any]:
    """Evaluate ``model`` on ``eval_env`` deterministically from reset seed ``reset_seed``.

    :param model: what acts: an SB3 model or policy (anything with SB3's ``predict``).
    :param eval_env: the evaluation env, vectorized (the cells use a ``DummyVecEnv`` of one env);
        reseeded here, left open.
    :param n_eval_episodes: how many episodes (a positive integer).
    :param reset_seed: the seed ``eval_env`` is reseeded with once, before the first episode.
    :return: ``return_mean`` and ``return_std`` (of the team return over the episodes, as
        ``evaluate_policy`` gives them), ``success_rate`` (the share of episodes that ended with
        ``info["is_success"]`` true; ``None`` where the env reports no ``is_success``), and the
        per-episode ``returns`` and ``lengths``.
    :raises ValueError: for ``n_eval_episodes`` that is no positive integer, before any episode.
    """
    if isinstance(n_eval_episodes, bool) or not isinstance(n_eval_episodes, (int, np.integer)) or n_eval_episodes < 1:
        raise ValueError(f"n_eval_episodes must be a positive integer, got {n_eval_episodes!r}")
    ends: list[bool] = []

    def record_success(local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
        if local_vars["done"] and "is_success" in local_vars["info"]:
            ends.append(bool(local_vars["info"]["is_success"]))

    eval_env.seed(int(reset_seed))
    returns, lengths = evaluate_policy(
        model,
        eval_env,
        n_eval_episodes=int(n_eval_episodes),
        deterministic=True,
        return_episode_rewards=True,
        warn=False,
        callback=record_success,
    )
    return {
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "success_rate": float(np.mean(ends)) if ends else None,
        "returns": [float(r) for r in returns],
        "lengths": [int(n) for n in lengths],
    }
