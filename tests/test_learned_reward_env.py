"""``LearnedRewardWrapper``: a team env whose reward is a saved run's frozen learned reward, the
reward the run's replay buffer stored for the same transitions (issue 33's frozen-reward check)."""

import numpy as np
import pytest

from sb3_teampref import TeamPbrlSAC
from sb3_teampref.algorithms.checkpoint import load_learned_reward
from sb3_teampref.envs.registry import make_env
from sb3_teampref.rewards.learned_reward_env import LearnedRewardWrapper


def test_the_wrapper_pays_the_buffers_r_hat_plus_the_offset_and_keeps_the_true_reward(tiny_schedule, tmp_path):
    model = TeamPbrlSAC("MAHopper-v0", method="pebble", seed=0, **tiny_schedule)
    model.learn(700)
    model.save(tmp_path / "model.zip")
    reward_model, offset = load_learned_reward(tmp_path / "model.zip")
    assert offset == model.learned_reward_offset == 1.0, "MAHopper ends when the body falls: SAC's r_hat + 1"
    # the buffer's stored transitions, replayed through the wrapper: the same r_hat
    buffer = model.replay_buffer
    n = buffer.n_stored
    stored = buffer.rewards[:n, 0]
    replayed = reward_model.predict(buffer.observations[:n, 0], buffer.joint_actions(np.arange(n))[:, 0])
    np.testing.assert_allclose(replayed, stored, rtol=1e-5, atol=1e-6)

    env = LearnedRewardWrapper(make_env("MAHopper-v0"), reward_model, offset=offset)
    twin = make_env("MAHopper-v0")
    obs, _ = env.reset(seed=3)
    twin.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        next_obs, reward, terminated, truncated, info = env.step(action)
        _, true_reward, *_ = twin.step(action)
        expected = reward_model.predict(np.asarray(obs, np.float32)[None], np.asarray(info["joint_action"], np.float32)[None])[0]
        assert reward == pytest.approx(float(expected) + 1.0, rel=1e-6)
        assert info["true_reward"] == pytest.approx(float(true_reward)), "the env's reward is kept in info"
        assert reward != pytest.approx(float(true_reward))
        obs = next_obs
        if terminated or truncated:
            break


def test_bad_input_is_named(tmp_path):
    model = TeamPbrlSAC("MAHopper-v0", buffer_size=100)
    model.save(tmp_path / "model.zip")
    model.policy.save(tmp_path / "policy.zip")
    with pytest.raises(FileNotFoundError, match="no saved TeamPbrlSAC at"):
        load_learned_reward(tmp_path / "missing.zip")
    with pytest.raises(ValueError, match="is not a saved TeamPbrlSAC"):
        load_learned_reward(tmp_path / "policy.zip")
    reward_model, _ = load_learned_reward(tmp_path / "model.zip")
    with pytest.raises(ValueError, match="observations of size 11, the env's are 17"):
        LearnedRewardWrapper(make_env("MAHalfCheetah-v0"), reward_model)
    with pytest.raises(RuntimeError, match="before reset"):
        LearnedRewardWrapper(make_env("MAHopper-v0"), reward_model).step(np.zeros(2, np.float32))
