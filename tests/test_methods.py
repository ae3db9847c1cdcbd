"""PbRL methods on PEBBLE's backbone: RUNE's exploration bonus."""

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from sb3_teampref import TeamPbrlSAC


def test_rune_bonus_is_beta_t_times_the_ensemble_std(tiny_schedule, tmp_path):
    vec = make_vec_env("MAHalfCheetah-v0", n_envs=2, seed=0)
    model = TeamPbrlSAC(vec, seed=0, method="rune", rune_decay=1e-3, **tiny_schedule)
    assert model.exploration_bonus and model.rune_beta0 == 0.05
    model.learn(800)
    buf = model.replay_buffer
    # beta_t = beta_0 (1 - rho)^t at the global step of the last gradient phase
    assert buf.exploration_beta == pytest.approx(0.05 * (1 - 1e-3) ** model.num_timesteps)
    assert buf.exploration_beta < 0.05 * 0.5  # decayed on schedule: (1 - 1e-3)^800 = 0.45
    # The stored std is the ensemble's, relabeled with the mean.
    n = buf.n_stored
    mean, std = model.reward_model.predict_mean_std(buf.observations[:n], buf.joint_actions(slice(0, n)))
    np.testing.assert_allclose(buf.rewards[:n], mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(buf.reward_stds[:n], std, rtol=1e-5, atol=1e-6)
    assert std.mean() > 0
    # What SAC samples is mean + beta_t * std, at the env index SB3 drew for each sample.
    inds = np.arange(0, n, 7)
    np.random.seed(123)
    samples = buf._get_samples(inds)
    np.random.seed(123)
    env_indices = np.random.randint(0, high=2, size=len(inds))
    expected = buf.rewards[inds, env_indices] + buf.exploration_beta * buf.reward_stds[inds, env_indices]
    np.testing.assert_allclose(samples.rewards.numpy().ravel(), expected, rtol=1e-5, atol=1e-7)
    assert buf.last_exploration_bonus == pytest.approx(float((buf.exploration_beta * buf.reward_stds[inds, env_indices]).mean()))
    # Save / load keeps the method and its settings.
    model.save(tmp_path / "rune.zip")
    loaded = TeamPbrlSAC.load(tmp_path / "rune.zip", env=make_vec_env("MAHalfCheetah-v0", n_envs=2, seed=0))
    assert (loaded.method, loaded.exploration_bonus, loaded.rune_beta0, loaded.rune_decay) == ("rune", True, 0.05, 1e-3)


def test_pebble_has_no_bonus_and_methods_set_segment_defaults():
    pebble = TeamPbrlSAC("MAHalfCheetah", buffer_size=1000)
    assert not pebble.exploration_bonus and pebble.replay_buffer.exploration_beta == 0.0
    assert TeamPbrlSAC("MAHighwayRight", method="rune", buffer_size=1000).segment_length == 20  # Table 8
    assert TeamPbrlSAC("MAHalfCheetah", method="rune", buffer_size=1000).segment_length == 50
    assert TeamPbrlSAC("MAHalfCheetah", method="pebble", exploration_bonus=True, buffer_size=1000).exploration_bonus
    with pytest.raises(ValueError, match="pebbel"):
        TeamPbrlSAC("MAHalfCheetah", method="pebbel")
    with pytest.raises(ValueError, match=r"-0\.1"):
        TeamPbrlSAC("MAHalfCheetah", rune_beta0=-0.1)
