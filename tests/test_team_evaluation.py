"""evaluate_team, the one evaluation of the cells, the re-evaluation and the frozen-reward benchmark:
its numbers are SAC's evaluate_policy's from the same reset seed, to the last bit."""

import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_teampref.envs.registry import make_env
from sb3_teampref.experiments.cell import EVAL_SEED_OFFSET
from sb3_teampref.experiments.team_evaluation import evaluate_team


def direct(model, env_id, n_eval_episodes, reset_seed):
    """What the cells ran before evaluate_team: evaluate_policy with its own success callback."""
    env = DummyVecEnv([lambda: make_env(env_id)])
    ends = []

    def record(local_vars, _globals):
        if local_vars["done"] and "is_success" in local_vars["info"]:
            ends.append(bool(local_vars["info"]["is_success"]))

    env.seed(reset_seed)
    mean, std = evaluate_policy(model, env, n_eval_episodes=n_eval_episodes, deterministic=True, warn=False, callback=record)
    env.close()
    return float(mean), float(std), (float(np.mean(ends)) if ends else None)


def tiny_sac(env_id):
    env = DummyVecEnv([lambda: make_env(env_id)])
    return SAC("MlpPolicy", env, seed=0, buffer_size=1000, policy_kwargs=dict(net_arch=[16]), device="cpu")


@pytest.mark.parametrize("env_id, episodes", [("MAHopper-v0", 3), ("MAHighwayRight-v0", 1)])
def test_evaluate_team_gives_evaluate_policys_numbers_from_the_same_reset_seed(env_id, episodes):
    model = tiny_sac(env_id)
    seed = EVAL_SEED_OFFSET + 3
    eval_env = DummyVecEnv([lambda: make_env(env_id)])
    scores = evaluate_team(model, eval_env, episodes, seed)
    assert (scores["return_mean"], scores["return_std"], scores["success_rate"]) == direct(model, env_id, episodes, seed)
    assert len(scores["returns"]) == len(scores["lengths"]) == episodes
    assert scores["return_mean"] == np.mean(scores["returns"])
    if env_id.startswith("MAHighway"):  # the highway reports is_success: a rate
        assert scores["success_rate"] in (0.0, 1.0)
    else:  # MuJoCo's team envs report none
        assert scores["success_rate"] is None
    # reseeded each time: the same env evaluated again gives the same episodes
    assert evaluate_team(model, eval_env, episodes, seed) == scores
    if env_id == "MAHopper-v0":  # and another reset seed other start states
        assert evaluate_team(model, eval_env, episodes, seed + 1)["returns"] != scores["returns"]


@pytest.mark.parametrize("episodes", [0, -1, 2.0, True])
def test_evaluate_team_refuses_a_bad_episode_count_before_any_episode(episodes):
    with pytest.raises(ValueError, match=rf"n_eval_episodes must be a positive integer, got {episodes!r}"):
        evaluate_team(None, None, episodes, 0)
