"""A team env whose reward is a frozen learned reward: any SB3 learner trains on ``r_hat``.

:class:`LearnedRewardWrapper` replaces the env reward of a
:class:`~sb3_teampref.envs.team_env.TeamEnv` (or any env whose ``info`` carries the step's
``"joint_action"``) with a fixed :class:`~sb3_teampref.rewards.reward_model.RewardEnsemble`'s
``r_hat(obs, joint_action)``, the reward the replay buffer would store for that transition, and
keeps the env's reward in ``info["true_reward"]``. It is imitation's ``RewardVecEnvWrapper`` for
one env: the reward model is never refitted, so SAC sees a stationary reward. The use it was
built for: telling a reward model's shape apart from PbRL's online loop (labels asked while the
policy changes, 32 relabelings), by training SAC from scratch on a finished run's final reward
model (``benchmarks/frozen_reward_sac.py``;
:func:`~sb3_teampref.algorithms.checkpoint.load_learned_reward` reads it from a saved run).
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from sb3_teampref.rewards.reward_model import RewardEnsemble

__all__ = ["LearnedRewardWrapper"]


class LearnedRewardWrapper(gym.Wrapper):
    """The env with its reward replaced by a frozen learned reward ``r_hat(s_t, a_t) + offset``.

    :param env: a team env (its ``info["joint_action"]`` is the reward model's action input).
    :param reward_model: the frozen reward ensemble (its mean is the reward).
    :param offset: added to ``r_hat``, as TeamPbrlSAC's ``learned_reward_offset`` adds it to
        SAC's reward.
    """

    def __init__(self, env: gym.Env, reward_model: RewardEnsemble, offset: float = 0.0):
        super().__init__(env)
        obs_dim = int(np.prod(env.observation_space.shape))
        if reward_model.obs_dim != obs_dim:
            raise ValueError(f"the reward model reads observations of size {reward_model.obs_dim}, the env's are {obs_dim}")
        self.reward_model = reward_model
        self.offset = float(offset)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = np.asarray(obs, dtype=np.float32)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("step() before reset()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "joint_action" not in info:
            raise KeyError("LearnedRewardWrapper needs info['joint_action'] (wrap a TeamEnv)")
        joint = np.asarray(info["joint_action"], dtype=np.float32)
        learned = float(self.reward_model.predict(self._obs[None], joint[None])[0]) + self.offset
        info["true_reward"] = float(reward)
        self._obs = np.asarray(obs, dtype=np.float32)
        return obs, learned, terminated, truncated, info
