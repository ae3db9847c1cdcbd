"""The learned-reward offset: on envs that end an episode when the body falls, SAC trains on
``r_hat + 1`` (never negative), so that PEBBLE does not learn to fall on purpose (issue 35)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

from sb3_teampref import TeamEnv, TeamPbrlSAC
from sb3_teampref.algorithms.reward_model_callback import RewardModelCallback


@pytest.mark.parametrize(
    ("env", "offset"),
    [
        ("MAHopper-v0", 1.0),
        ("MAWalker-v0", 1.0),
        ("MAAnt-v0", 1.0),
        ("MAHalfCheetah-v0", 0.0),
        ("MASwimmer-v0", 0.0),
        ("Hopper-v5", 1.0),  # a single-agent team
    ],
)
def test_the_offset_is_one_exactly_where_episodes_end_on_a_fall(env, offset):
    model = TeamPbrlSAC(env, seed=0, buffer_size=100)
    assert model.config.learned_reward_offset == offset == model.learned_reward_offset


def test_an_explicit_offset_is_kept_and_a_bad_one_is_named():
    never_falls = TeamEnv(gym.make("Hopper-v5", terminate_when_unhealthy=False))
    assert TeamPbrlSAC(never_falls, buffer_size=100).learned_reward_offset == 0.0
    assert TeamPbrlSAC("MAHopper-v0", learned_reward_offset=0.0, buffer_size=100).learned_reward_offset == 0.0
    assert TeamPbrlSAC("MAHalfCheetah-v0", learned_reward_offset=0.5, buffer_size=100).learned_reward_offset == 0.5
    for bad in ("1", float("nan"), True):
        with pytest.raises(ValueError, match=f"learned_reward_offset must be a finite number or None \\(auto\\), got {bad!r}"):
            TeamPbrlSAC("MAHopper-v0", learned_reward_offset=bad, buffer_size=100)


@pytest.mark.parametrize("method", ["pebble", "rune"])
def test_sac_trains_on_r_hat_plus_one_on_mahopper_and_the_buffer_keeps_r_hat(method, tiny_schedule, sampled_and_stored):
    model = TeamPbrlSAC("MAHopper-v0", method=method, seed=0, **tiny_schedule)
    model.learn(700)
    assert model.schedule.started and model.replay_buffer.reward_source.has_labels
    sampled, stored, stds = sampled_and_stored(model)
    assert np.all(np.abs(stored) < 1), "the stored reward is the ensemble mean of tanh members"
    bonus = model.replay_buffer.reward_source.beta * stds if method == "rune" else 0.0
    np.testing.assert_allclose(sampled, stored + 1.0 + bonus, rtol=1e-6, atol=1e-6)
    assert sampled.min() > 0, "ending an episode never pays"
    terminated = model.replay_buffer.dones[: model.replay_buffer.pos] * (
        1 - model.replay_buffer.timeouts[: model.replay_buffer.pos]
    )
    assert terminated.sum() > 0, "random hopping falls: the case the offset is for"


def test_without_the_offset_sac_trains_on_r_hat_and_a_negative_r_hat_is_warned(tiny_schedule, sampled_and_stored):
    model = TeamPbrlSAC("MAHopper-v0", seed=0, learned_reward_offset=0.0, **tiny_schedule)
    model.learn(700)
    sampled, stored, _ = sampled_and_stored(model)
    np.testing.assert_array_equal(sampled, stored)
    callback = RewardModelCallback()
    callback.init_callback(model)
    buffer = model.replay_buffer
    buffer.rewards[: buffer.pos] = -np.abs(buffer.rewards[: buffer.pos]) - 1e-3  # r_hat < 0 everywhere
    with pytest.warns(UserWarning, match=r"episode\(s\) in the buffer ended by termination .* learned_reward_offset=1.0"):
        callback._warn_if_falling_pays()
    buffer.reward_source.offset = 1.0  # r_hat + 1 > 0: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        callback._warn_if_falling_pays()
